"""Timing of the measures: ``python -m photohoi_bench.metrics.benchmark``.

Prints the time of one 15-frame geometric measurement (IV, ID, CR, SP with the object's SDF
grid cached and its voxels prepared), of the 1 mm IV option, of one simulation displacement and
of the kinematic collision check. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np

logger = logging.getLogger(__name__)


def _grasp_sequence(n: int = 60):
    """A hand closing around a mug and carrying it (phases tile the frames)."""
    from photohoi_bench.core.types import HandSequence, HOISequence, ObjectTrajectory, Phase, TaskSpec
    from photohoi_bench.geometry.rotations import matrix_to_axis_angle
    from photohoi_bench.hand import default_rig, euler_to_hand_pose

    rig = default_rig()
    closure = np.clip(np.linspace(-0.5, 1.5, n), 0.0, 1.0) * 0.6
    euler = np.zeros((n, 15, 3))
    euler[:, :, 2] = closure[:, None] * rig.limits[1:, 2, 1]
    orient = matrix_to_axis_angle(np.array([[0.0, 0, 1], [0, -1, 0], [1, 0, 0]]))
    transl = np.tile([-0.02, -0.06, 0.0], (n, 1))
    lift = np.clip(np.linspace(-1.0, 2.0, n), 0.0, 1.0)[:, None] * [0.0, 0.0, 0.15]
    task = TaskSpec("pick_up", "mug-1", "lifted", task_objects=("mug-1",))
    hand = HandSequence(np.tile(orient, (n, 1)), euler_to_hand_pose(rig, euler), transl + lift)
    traj = ObjectTrajectory("mug-1", lift, np.tile(np.eye(3), (n, 1, 1)))
    third = n // 3
    phases = (Phase("approach", 0, third), Phase("grasp", third, 2 * third), Phase("manipulation", 2 * third, n))
    return HOISequence("bench", "bench", task, hand, traj, phases)


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="mug", help="library object id (default: mug)")
    ap.add_argument("--repeats", type=int, default=10)
    args = ap.parse_args(argv)

    from photohoi_bench.geometry.convex import convex_decomposition
    from photohoi_bench.hand import default_rig, make_params
    from photohoi_bench.metrics.geometric import interpenetration_volume, measure_sequence, prepare_object
    from photohoi_bench.metrics.simulation_displacement import grasp_simulation_displacement
    from photohoi_bench.objects import build_object

    mesh = build_object(args.object).mesh
    t0 = time.perf_counter()
    obj = prepare_object(mesh, name=args.object)
    prep = time.perf_counter() - t0
    seq = _grasp_sequence()
    m = measure_sequence(seq, obj)
    t_geo = _best(lambda: measure_sequence(seq, obj), args.repeats)
    from photohoi_bench.metrics.geometric import contact_frames, hand_surface, object_poses_at

    frames = contact_frames(seq)
    verts, faces, _ = hand_surface(seq, frames)
    poses = object_poses_at(seq, frames)
    t_fine = _best(lambda: interpenetration_volume(verts, faces, obj, poses, method="grid1mm"), 1)
    hulls = convex_decomposition(mesh, name=args.object)
    rig = default_rig()
    k = int(frames[-1])
    params = make_params(seq.hand.hand_pose[k], seq.hand.global_orient[k], seq.hand.transl[k])
    t_sim = _best(lambda: grasp_simulation_displacement(rig, params, mesh, object_pose=poses[-1], object_hulls=hulls), 3)
    disp = grasp_simulation_displacement(rig, params, mesh, object_pose=poses[-1], object_hulls=hulls).displacement_cm

    lines = [
        f"object {args.object}: prepare (SDF load/build + 5 mm voxels) {prep * 1e3:.0f} ms, {len(obj.voxel_centres)} voxels",
        f"geometric measures, {len(m.frames)} frames (IV 5 mm, ID, CR, SP incl. forward kinematics): {t_geo * 1e3:.1f} ms (best of {args.repeats})",
        "  values: " + ", ".join(f"{k} {v:.3g}" for k, v in m.reported().items()),
        f"IV grid1mm option, {len(frames)} frames: {t_fine * 1e3:.0f} ms",
        f"simulation displacement ({len(hulls)} hulls, 35 steps): {t_sim * 1e3:.1f} ms, {disp:.2f} cm",
    ]
    for line in lines:
        logger.info(line)
    return 0


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the figures are the script's output
    raise SystemExit(main())
