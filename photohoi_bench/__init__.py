"""photohoi-bench: PhotoHOI and a simulation-validated benchmark harness for hand-object interaction."""

__version__ = "0.1.0"
