"""protocol stage: trial randomisation (spec), one trial end to end (trial), the results store
(store), executors (local processes, Ray), the runner with resume (runner), command logic
(commands).

>>> from photohoi_bench.protocol.runner import run
>>> run_id = run("real-photo-v1", ["heuristic-grasp-v1"], trials_per_object=2, workers=2)
>>> from photohoi_bench.protocol.store import ResultsStore
>>> df = ResultsStore("out/runs/results.sqlite").to_dataframe(run_id)
"""
