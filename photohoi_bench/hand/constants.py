"""MANO joint order, parents and the 21-keypoint convention (facts, no model data).

Joint order and parents as in MANO (lixiny/manotorch ``manotorch/manolayer.py``,
hassony2/manopth): 0 wrist, 1-3 index, 4-6 middle, 7-9 pinky, 10-12 ring, 13-15 thumb
(pinky before ring). The 21 keypoints follow the MediaPipe / OpenPose order: wrist, then
thumb CMC/MCP/IP/tip, index MCP/PIP/DIP/tip, middle, ring, pinky.
"""

from __future__ import annotations

NUM_JOINTS = 16
NUM_KEYPOINTS = 21
NUM_TIPS = 5

PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)

JOINT_NAMES: tuple[str, ...] = (
    "wrist",
    "index1", "index2", "index3",
    "middle1", "middle2", "middle3",
    "pinky1", "pinky2", "pinky3",
    "ring1", "ring2", "ring3",
    "thumb1", "thumb2", "thumb3",
)

# Anatomical names of the same joints (thumb1 = CMC, thumb2 = MCP, thumb3 = IP).
JOINT_ANATOMICAL_NAMES: tuple[str, ...] = (
    "wrist",
    "index_mcp", "index_pip", "index_dip",
    "middle_mcp", "middle_pip", "middle_dip",
    "pinky_mcp", "pinky_pip", "pinky_dip",
    "ring_mcp", "ring_pip", "ring_dip",
    "thumb_cmc", "thumb_mcp", "thumb_ip",
)

# Fingers in MANO order; value = the three joint ids, proximal to distal.
FINGER_JOINTS: dict[str, tuple[int, int, int]] = {
    "index": (1, 2, 3),
    "middle": (4, 5, 6),
    "pinky": (7, 8, 9),
    "ring": (10, 11, 12),
    "thumb": (13, 14, 15),
}

# Fingertips, in the order of the 5 tip points the rig carries (thumb first, as in the keypoints).
TIP_NAMES: tuple[str, ...] = ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip")
# The joint that carries each tip (its last joint).
TIP_PARENT_JOINTS: tuple[int, ...] = (15, 3, 6, 12, 9)

KEYPOINT_NAMES: tuple[str, ...] = (
    "wrist",
    "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
    "index_mcp", "index_pip", "index_dip", "index_tip",
    "middle_mcp", "middle_pip", "middle_dip", "middle_tip",
    "ring_mcp", "ring_pip", "ring_dip", "ring_tip",
    "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_tip",
)

# Index into concat([16 joints, 5 tips in TIP_NAMES order]) for each of the 21 keypoints.
KEYPOINT_FROM_JOINTS_AND_TIPS: tuple[int, ...] = (
    0,
    13, 14, 15, 16,
    1, 2, 3, 17,
    4, 5, 6, 18,
    10, 11, 12, 19,
    7, 8, 9, 20,
)

# Child of every joint along its own bone (the tip index 16+k for last joints).
BONE_END: tuple[int, ...] = (4, 2, 3, 17, 5, 6, 18, 8, 9, 20, 11, 12, 19, 14, 15, 16)

SIDES = ("right", "left")
