"""Shipped weights (float32 NPZ state dicts) and JSON model cards of the learned reference
baselines, written by :func:`photohoi_bench.training.baselines.train_baselines` (a package so that
setuptools ships the files)."""
