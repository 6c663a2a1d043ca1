"""The reference re-implementations of the baselines (issue #8, part 2): graspd-ref, diffh2o-ref,
text2hoi-ref, openhoi-ref, their naive object path, training, and the judge-isolation rule."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from photohoi_bench.core.types import ACTIONS
from photohoi_bench.recover.scene_files import load_scene

REFERENCE_DIR = Path(__file__).resolve().parents[1] / "baselines" / "reference"
# every module of the package (training moved to photohoi_bench/training/, which may read datasets)
MODULES = tuple(sorted(p.stem for p in REFERENCE_DIR.glob("*.py") if p.stem != "__init__"))
SCENES = ("kitchen-01", "cans-25")


def _write_shard(path: Path, rng: np.random.Generator, k: int, m: int = 300) -> None:
    """A small shard in the data engine's layout (datagen.dataset docstring): a cylinder-ish cloud
    and k grasps beside it."""
    theta = rng.uniform(0, 2 * np.pi, m)
    z = rng.uniform(0.0, 0.12, m)
    points = np.stack([0.1 + 0.035 * np.cos(theta), 0.035 * np.sin(theta), z], 1)
    normals = np.stack([np.cos(theta), np.sin(theta), np.zeros(m)], 1)
    np.savez(path, points=points.astype(np.float32), normals=normals.astype(np.float32),
             affordance=rng.integers(0, 3, (len(ACTIONS), m)).astype(np.int8),
             global_orient=rng.normal(0, 0.3, (k, 3)), hand_pose=rng.normal(0, 0.2, (k, 45)),
             transl=np.array([0.1, -0.09, 0.06]) + rng.normal(0, 0.01, (k, 3)), scale=np.ones(k),
             action=rng.integers(0, 2, k), contact_prob=rng.uniform(0, 1, (k, m)).astype(np.float32))


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("grasps") / "shards"
    d.mkdir()
    rng = np.random.default_rng(0)
    for i in range(3):
        _write_shard(d / f"{i:05d}-fake.npz", rng, k=8)
    return d.parent


@pytest.fixture(scope="module")
def tiny_weights(tiny_dataset, tmp_path_factory) -> str:
    """Weights of a tiny training run (the tests do not depend on the shipped weights)."""
    from photohoi_bench.training.baselines import TrainConfig, train_baselines

    out = tmp_path_factory.mktemp("weights")
    summary = train_baselines(tiny_dataset, out, seed=0, config=TrainConfig(diffusion_steps=20, contact_steps=10,
                                                                            regressor_steps=10, batch=8))
    assert summary["data"]["num_grasps"] == 24 and summary["data"]["num_shapes"] == 3
    for name in ("diffh2o", "openhoi", "text2hoi"):
        assert (out / f"{name}.npz").exists() and (out / f"{name}.json").exists()
    return str(out)


@pytest.fixture(scope="module")
def scenes_and_plans():
    from photohoi_bench.plan.planner import plan_task

    out = {}
    for sid in SCENES:
        scene = load_scene(sid)
        task = scene.instructions[0].task
        out[sid] = (scene, task, plan_task(scene, task).trajectory)
    return out


def _method(name: str, weights: str):
    from baselines.reference.diffh2o import DiffH2ORef
    from baselines.reference.graspd import GraspDRef
    from baselines.reference.openhoi import OpenHOIRef
    from baselines.reference.text2hoi import Text2HOIRef

    return {"graspd-ref": lambda: GraspDRef(n_inits=3, steps=15), "diffh2o-ref": lambda: DiffH2ORef(weights),
            "text2hoi-ref": lambda: Text2HOIRef(weights), "openhoi-ref": lambda: OpenHOIRef(weights, refine_steps=5)}[name]()


def _assert_valid(seq, scene, task) -> None:
    n = seq.hand.transl.shape[0]
    assert seq.hand.hand_pose.shape == (n, 45) and seq.hand.global_orient.shape == (n, 3)
    assert seq.object_trajectory.positions.shape == (n, 3)
    assert seq.object_trajectory.rotation_matrices.shape == (n, 3, 3)
    assert seq.phases[0].start == 0 and seq.phases[-1].end == n
    assert all(a.end == b.start for a, b in zip(seq.phases, seq.phases[1:]))
    assert all(p.end > p.start for p in seq.phases)
    for arr in (seq.hand.transl, seq.hand.hand_pose, seq.hand.global_orient, seq.object_trajectory.positions):
        assert np.all(np.isfinite(arr))
    assert seq.task.interaction_object == task.interaction_object and seq.scene_id == scene.scene_id
    # the object starts where the scene has it
    np.testing.assert_allclose(seq.object_trajectory.positions[0], scene.object(task.interaction_object).pose.translation,
                               atol=1e-6)


@pytest.mark.parametrize("name", ["graspd-ref", "diffh2o-ref", "text2hoi-ref", "openhoi-ref"])
def test_reference_method_deterministic_and_valid(name, tiny_weights, scenes_and_plans):
    m = _method(name, tiny_weights)
    for sid, (scene, task, plan) in scenes_and_plans.items():
        traj = None if m.plans_own_trajectory else plan
        a = m.synthesize(scene, task, traj, seed=7)
        b = m.synthesize(scene, task, traj, seed=7)
        _assert_valid(a, scene, task)
        assert a.method == name and a.metadata["reference_reimplementation"] is True
        for f in ("transl", "hand_pose", "global_orient"):
            np.testing.assert_array_equal(getattr(a.hand, f), getattr(b.hand, f))
        np.testing.assert_array_equal(a.object_trajectory.positions, b.object_trajectory.positions)
        if not m.plans_own_trajectory:  # openhoi-ref carries the object along the planner's trajectory
            np.testing.assert_allclose(a.object_trajectory.positions[-1], plan.positions[-1])


def test_seed_changes_the_sampled_grasp(tiny_weights, scenes_and_plans):
    scene, task, _ = scenes_and_plans["kitchen-01"]
    m = _method("diffh2o-ref", tiny_weights)
    a, b = m.synthesize(scene, task, None, seed=1), m.synthesize(scene, task, None, seed=2)
    assert not np.allclose(a.hand.transl, b.hand.transl)


def test_naive_path_starts_at_object_ends_at_goal_and_lifts(scenes_and_plans):
    from baselines.reference.naive_path import NAIVE_LIFT_M, naive_object_path
    from photohoi_bench.plan.collision import PlanningScene
    from photohoi_bench.plan.target import target_pose

    for scene, task, _ in scenes_and_plans.values():
        traj = naive_object_path(scene, task)
        obj = scene.object(task.interaction_object)
        goal = target_pose(PlanningScene.from_scene(scene), task, scene.camera)
        assert traj.fps == 30.0 and traj.instance_id == task.interaction_object
        np.testing.assert_allclose(traj.positions[0], obj.pose.translation, atol=1e-9)
        np.testing.assert_allclose(traj.rotation_matrices[0], obj.pose.rotation_matrix, atol=1e-9)
        np.testing.assert_allclose(traj.positions[-1], goal.translation, atol=1e-9)
        top = max(traj.positions[0, 2], traj.positions[-1, 2])
        assert traj.positions[:, 2].max() == pytest.approx(top + NAIVE_LIFT_M, abs=1e-3)
        # straight segments: up first (x, y unchanged while rising), min-jerk timed (at rest at both ends)
        k = int(np.argmax(traj.positions[:, 2] > traj.positions[0, 2] + 0.5 * NAIVE_LIFT_M))
        np.testing.assert_allclose(traj.positions[:k, :2], traj.positions[:1, :2].repeat(k, 0), atol=1e-9)
        steps = np.linalg.norm(np.diff(traj.positions, axis=0), axis=1)
        assert steps[0] < 0.2 * steps.max() and steps[-1] < 0.2 * steps.max()


def test_diffusion_loss_falls_on_a_tiny_run(tiny_dataset):
    from photohoi_bench.training.baselines import load_grasp_data, train_diffusion

    data = load_grasp_data(tiny_dataset)
    _, info = train_diffusion(data, extra=None, steps=120, batch=16, lr=2e-3, seed=0)
    assert info["steps_run"] == 120
    assert info["loss_last"] < 0.8 * info["loss_first"]


def test_training_is_deterministic(tiny_dataset):
    from photohoi_bench.training.baselines import load_grasp_data, train_diffusion

    data = load_grasp_data(tiny_dataset)
    a, _ = train_diffusion(data, extra="affordance", steps=5, batch=8, lr=1e-3, seed=3)
    b, _ = train_diffusion(data, extra="affordance", steps=5, batch=8, lr=1e-3, seed=3)
    for (k, va), vb in zip(a.state_dict().items(), b.state_dict().values()):
        assert np.array_equal(va.numpy(), vb.numpy()), k


def test_registered_lazily_as_unpublished_references():
    from photohoi_bench.methods.contract import Method
    from photohoi_bench.methods.registry import METHODS

    for name in ("graspd-ref", "diffh2o-ref", "text2hoi-ref", "openhoi-ref"):
        cls = METHODS.get(name)
        assert issubclass(cls, Method) and cls.name == name
        doc = " ".join((sys.modules[cls.__module__].__doc__ or "").replace("*", "").split())
        assert "reference re-implementation of the core idea" in doc and "not the published model" in doc


def test_no_module_imports_the_judge():
    # static: no import statement names sim/ or metrics/
    for path in REFERENCE_DIR.glob("*.py"):
        text = path.read_text()
        for bad in ("photohoi_bench.sim", "photohoi_bench.metrics", "from photohoi_bench import sim",
                    "from photohoi_bench import metrics"):
            assert bad not in text.replace("``photohoi_bench.sim``", "").replace("``photohoi_bench.metrics``", ""), (path, bad)
    # dynamic: importing every module and the registry entries loads neither
    code = ("import sys\n" + "".join(f"import baselines.reference.{m}\n" for m in MODULES)
            + "from photohoi_bench.methods.registry import METHODS\n"
            + "[METHODS.get(n) for n in ('graspd-ref', 'diffh2o-ref', 'text2hoi-ref', 'openhoi-ref')]\n"
            + "from photohoi_bench.recover.scene_files import load_scene\n"
            + "from baselines.reference.graspd import GraspDRef\n"
            + "s = load_scene('kitchen-01')\n"
            + "GraspDRef(n_inits=2, steps=2).synthesize(s, s.instructions[0].task, None, seed=0)\n"
            + "bad = [k for k in sys.modules if k.startswith(('photohoi_bench.sim', 'photohoi_bench.metrics'))]\n"
            + "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
