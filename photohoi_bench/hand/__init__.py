"""The MANO-like hand rig: procedural watertight skinned surface, kinematics, joint limits,
self-collision capsules, inverse kinematics, MJCF/URDF export, and an optional loader for a
user's own MANO model file.

Naming: ``foo`` works on numpy arrays, ``foo_torch`` on torch tensors (batched, differentiable).
Frame (right hand): wrist at the origin, fingers along +x, palm facing -y, thumb towards -z;
the left hand is its mirror image across x = 0. SI units.
"""

from photohoi_bench.hand.collision import collision_pairs, self_penetration, self_penetration_torch
from photohoi_bench.hand.constants import JOINT_NAMES, KEYPOINT_NAMES, PARENTS
from photohoi_bench.hand.export import MjcfParts, euler_to_qpos, hinge_names, mjcf_parts, to_mjcf, to_urdf
from photohoi_bench.hand.ik import FitResult, fit_to_keypoints
from photohoi_bench.hand.info import rig_info
from photohoi_bench.hand.kinematics import HandOutput, forward, forward_torch
from photohoi_bench.hand.mano_loader import ManoModel, load_mano_model, mano_forward, mano_forward_torch
from photohoi_bench.hand.params import (
    HandParams,
    clamp,
    euler_to_hand_pose,
    euler_to_hand_pose_torch,
    hand_pose_to_euler,
    hand_pose_to_euler_torch,
    limit_penalty,
    limit_penalty_torch,
    make_params,
    mirror_params,
    params_to_rot6d,
    params_to_rot6d_torch,
    rot6d_to_params,
    rot6d_to_params_torch,
    sample_pose_within_limits,
)
from photohoi_bench.hand.rig import Capsule, HandRig, default_rig

__all__ = [
    "Capsule", "FitResult", "HandOutput", "HandParams", "HandRig", "JOINT_NAMES", "KEYPOINT_NAMES",
    "ManoModel", "MjcfParts", "PARENTS", "clamp", "collision_pairs", "default_rig", "euler_to_hand_pose",
    "euler_to_hand_pose_torch", "euler_to_qpos", "fit_to_keypoints", "forward", "forward_torch",
    "hand_pose_to_euler", "hand_pose_to_euler_torch", "hinge_names", "limit_penalty", "limit_penalty_torch",
    "load_mano_model", "make_params", "mano_forward", "mano_forward_torch", "mirror_params", "mjcf_parts",
    "params_to_rot6d", "params_to_rot6d_torch", "rig_info", "rot6d_to_params", "rot6d_to_params_torch",
    "sample_pose_within_limits", "self_penetration", "self_penetration_torch", "to_mjcf", "to_urdf",
]
