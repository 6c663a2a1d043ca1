"""The method under test never consults the judge nor reads datasets (ARCHITECTURE.md): no module
of ``methods/`` or ``baselines/`` imports ``sim/``, ``envs/``, ``datagen/``, ``metrics.task`` or the
training stage, at top level or inside a function."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = ("photohoi_bench.sim", "photohoi_bench.envs", "photohoi_bench.datagen", "photohoi_bench.metrics.task",
             "photohoi_bench.training")


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_methods_and_baselines_import_no_judge_nor_dataset_code():
    files = sorted((ROOT / "photohoi_bench" / "methods").rglob("*.py")) + sorted((ROOT / "baselines").rglob("*.py"))
    assert len(files) > 10
    bad = {str(f.relative_to(ROOT)): sorted(n for n in _imports(f) if n.startswith(FORBIDDEN)) for f in files}
    assert {k: v for k, v in bad.items() if v} == {}


def test_the_checker_sees_a_forbidden_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from photohoi_bench.datagen import load_shard\n")
    assert "photohoi_bench.datagen" in _imports(f)
