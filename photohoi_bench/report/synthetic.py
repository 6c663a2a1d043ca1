"""A synthetic results frame with the protocol store's columns, for tests and report previews.

It is clearly fake data (``protocol = "synthetic"``): success rates and metric levels per method
are drawn from a seeded generator; failed trials get a failure category, and trials failing
before synthesis (parse, plan, synthesis) have NaN geometric metrics, as the runner writes them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from photohoi_bench.report.aggregate import RESULT_COLUMNS

__all__ = ["synthetic_meta", "synthetic_results"]

_EARLY = ("parse", "plan", "synthesis")
_LATE = ("dropped", "relation_not_met", "collision", "unstable", "sim_error")


def synthetic_results(methods: Sequence[str] = ("graspd", "openhoi", "photohoi-v1", "photohoi-no-contact-prior"),
                      objects: Sequence[str] = ("banana", "mug", "bowl"), trials_per_object: int = 10,
                      seed: int = 0, run_id: str = "synthetic-run", recorded: bool = True) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for mi, method in enumerate(methods):
        p_tsr = 0.25 + 0.1 * mi
        level = 1.0 + mi
        for obj in objects:
            for k in range(trials_per_object):
                trial_id = f"{obj}-{k:03d}"
                u = rng.random()
                early = u < 0.1
                tsr = (not early) and rng.random() < p_tsr
                scr = (not early) and (tsr or rng.random() < 0.3) and rng.random() < 0.9
                cat = None
                if not (tsr and scr):
                    cat = str(rng.choice(_EARLY)) if early else str(rng.choice(_LATE))
                geo = (lambda x: np.nan) if early else (lambda x: float(x))
                rows.append({
                    "run_id": run_id, "method": method, "trial_id": trial_id, "protocol": "synthetic",
                    "object_id": obj, "scene_id": f"scene-{k % 3:02d}", "instruction_id": f"i{k % 2}",
                    "trial_index": k, "seed": int(rng.integers(0, 2**31)), "tsr": bool(tsr), "scr": bool(scr),
                    "iv_cm3": geo(rng.gamma(2.0, 2.0 * level)), "id_mm": geo(rng.gamma(2.0, 5.0 * level)),
                    "cr_percent": geo(rng.uniform(5, 30)), "cr_coupled_percent": geo(rng.uniform(0, 10)),
                    "sp_mm": geo(rng.gamma(2.0, 0.5 * level)),
                    "sim_displacement_cm": np.nan if early or rng.random() < 0.2 else float(rng.gamma(1.5, 1.0)),
                    "failure_category": cat, "failure_message": "" if cat is None else f"synthetic {cat} failure",
                    "duration_s": float(rng.uniform(0.5, 3.0)),
                    "recording_path": f"recordings/{method}/{trial_id}.rrd" if recorded and (cat is not None or k == 0) else None,
                })
    return pd.DataFrame(rows, columns=list(RESULT_COLUMNS))


def synthetic_meta(run_id: str = "synthetic-run") -> dict:
    return {"run_id": run_id, "protocol": "synthetic", "config": {"trials_per_object": 10, "workers": 2, "record": "failures"},
            "versions": {"photohoi_bench": "0.0.0", "mujoco": "test", "numpy": np.__version__, "pandas": pd.__version__},
            "git_commit": "0123456789abcdef0123456789abcdef01234567", "seed": 1234,
            "started": "2026-01-01T00:00:00+00:00", "finished": "2026-01-01T00:10:00+00:00"}
