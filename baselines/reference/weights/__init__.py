"""Shipped weights (float32 NPZ state dicts) and JSON model cards of the learned reference
baselines, written by :func:`baselines.reference.train.train_baselines` (a package so that
setuptools ships the files)."""
