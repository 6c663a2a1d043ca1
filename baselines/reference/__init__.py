"""Reference re-implementations of the paper's baselines (issue #8, part 2).

Each is a re-implementation of the *core idea* of a published method, trained (where it learns)
on this project's grasp data (``out/grasps-v1``, :mod:`photohoi_bench.datagen`), and **never the
published model**: ``graspd-ref`` (:mod:`.graspd`), ``diffh2o-ref`` (:mod:`.diffh2o`),
``text2hoi-ref`` (:mod:`.text2hoi`), ``openhoi-ref`` (:mod:`.openhoi`). They are registered in
``photohoi_bench.methods.registry`` (kind ``baseline-reference``, ``published=False``).
:func:`photohoi_bench.training.baselines.train_baselines` trains the three learned ones and writes
``weights/``. None of these modules imports ``photohoi_bench.sim`` or ``photohoi_bench.metrics``.
"""
