"""The MANO-like hand rig: procedural watertight skinned surface, kinematics, joint limits,
self-collision capsules, inverse kinematics, MJCF/URDF export, and an optional loader for a
user's own MANO model file.

Naming: ``foo`` works on numpy arrays, ``foo_torch`` on torch tensors (batched, differentiable).
Frame (right hand): wrist at the origin, fingers along +x, palm facing -y, thumb towards -z;
the left hand is its mirror image across x = 0. SI units.

The names below are imported on first use (PEP 562): ``hand info`` needs the rig and not torch,
which the kinematics, IK and collision modules import (3.5 s of the command's 4.4 s).
"""

from __future__ import annotations

import importlib

#: public name -> submodule that defines it
_SOURCES = {
    "collision_pairs": "collision", "self_penetration": "collision", "self_penetration_torch": "collision",
    "JOINT_NAMES": "constants", "KEYPOINT_NAMES": "constants", "PARENTS": "constants",
    "RIG_MODEL_NAME": "export", "attach_rig": "export", "euler_to_qpos": "export", "qpos_to_euler": "export", "hinge_names": "export",
    "rig_body_name": "export", "rig_model": "export", "to_mjcf": "export", "to_urdf": "export",
    "FitResult": "ik", "fit_to_keypoints": "ik",
    "KeypointFit": "fit", "fit_keypoints": "fit",
    "HAND_SHAPE_NAMES": "shape", "NUM_SHAPE": "shape",
    "rig_info": "info",
    "HandOutput": "kinematics", "forward": "kinematics", "forward_torch": "kinematics",
    "ManoModel": "mano_loader", "load_mano_model": "mano_loader", "mano_forward": "mano_loader",
    "mano_forward_torch": "mano_loader",
    **{n: "params" for n in ("HandParams", "clamp", "euler_to_hand_pose", "euler_to_hand_pose_torch", "hand_pose_to_euler",
                             "hand_pose_to_euler_torch", "limit_penalty", "limit_penalty_torch", "make_params",
                             "mirror_params", "params_to_rot6d", "params_to_rot6d_torch", "rot6d_to_params",
                             "rot6d_to_params_torch", "sample_pose_within_limits")},
    "Capsule": "rig", "HandRig": "rig", "default_rig": "rig", "rig_for": "rig",
}

__all__ = sorted(_SOURCES)


def __getattr__(name: str):
    module = _SOURCES.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
