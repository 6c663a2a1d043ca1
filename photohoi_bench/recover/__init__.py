"""recover stage: photo -> Scene (contract.py, rgbd.py, models.py), support-aware optimisation (support.py), scene files.

>>> from photohoi_bench.recover import Photo, recover_from_photo
>>> scene, task = recover_from_photo(Photo.load("rgb.png", depth="depth.npy", intrinsics="K.json", masks="masks.npz"),
...                                  "put the banana on the plate")
"""

_LAZY = {
    "Photo": "photohoi_bench.recover.contract",
    "SceneRecovery": "photohoi_bench.recover.contract",
    "RECOVERY_BACKENDS": "photohoi_bench.recover.contract",
    "get_backend": "photohoi_bench.recover.contract",
    "recover_from_photo": "photohoi_bench.recover.pipeline",
    "recover_from_photo_with_report": "photohoi_bench.recover.pipeline",
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(name)
