# The two commands of the README quick start: `make demo` and `make test`.
# Each sets up the virtual environment first (idempotent: it reinstalls only when
# pyproject.toml changed), so a fresh clone needs nothing installed by hand.
PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CORE_STAMP := $(VENV)/.installed-core
OUT    ?= out/demo
export MUJOCO_GL ?= egl
export RERUN_ANALYTICS ?= false

.PHONY: setup demo test lint clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (Python >= 3.11 is required)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev,ray,photo]"
	@touch $(STAMP) $(CORE_STAMP)

# the demo needs no extra (Ray, the photo models, the test tools: ~0.5 of 3.1 GB to unpack on a
# fresh machine); `make test` adds them later. --no-compile: Python compiles only the modules the
# demo imports, on first import, instead of pip byte-compiling every installed file (measured on
# the shared machine: 24 s of CPU for the install against 65 s)
$(CORE_STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (Python >= 3.11 is required)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -e .
	@touch $(CORE_STAMP)

demo: $(CORE_STAMP)
	$(BIN)/photohoi-bench demo --out $(OUT)

test: setup
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) out .pytest_cache

lint: setup
	$(BIN)/ruff check photohoi_bench baselines tests scenes
