"""The judge's grip controller (sim/grip.py): it holds a known-good grasp, it does not rescue
broken ones, and the judge's version travels with every replay."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.objects import build_object
from photohoi_bench.sim.contract import SimConfig
from photohoi_bench.sim.controls import control_scene, scripted_grasp_and_carry
from photohoi_bench.sim.grasp_tests import hold_test, pickup_test, state_params
from photohoi_bench.sim.grip import CHAINS, JUDGE_UNRECORDED, JUDGE_VERSION, chain_of_name, open_loop_bias

pytest.importorskip("mujoco")

TARGET = np.array([0.30, 0.0, 0.75])


def _grasp(variant: str):
    """(rig, params, geometry, pose) of the scripted can grasp of ``variant`` at the end of its
    grasp phase (fingers closed, the object on the table)."""
    scene = control_scene("can")
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, variant=variant)
    rig, params = state_params(seq.hand.state(seq.phase("grasp").end - 1))
    return rig, params, build_object("can"), scene.object("obj").pose.rigid.matrix


@pytest.fixture(scope="module")
def good():
    return _grasp("good")


def test_chain_names_of_the_rig():
    from photohoi_bench.hand import default_rig, hinge_names

    names = hinge_names(default_rig())
    chains = [chain_of_name(n) for n in names]
    assert set(chains) == set(range(len(CHAINS)))  # every hinge belongs to a finger
    assert chain_of_name("hand/thumb2_bend") == CHAINS.index("thumb")
    assert chain_of_name("hand/") == -1  # the palm
    bias = open_loop_bias(names, 0.12)
    assert np.allclose(bias[[n.endswith("_bend") for n in names]], 0.12) and bias.sum() == pytest.approx(0.12 * sum(
        n.endswith("_bend") for n in names))


def test_default_grip_is_the_closed_loop_one():
    c = SimConfig()
    assert c.grip_mode == "contact"
    assert c.to_dict()["judge_version"] == JUDGE_VERSION


def test_contact_grip_holds_and_picks_up_the_good_grasp(good):
    rig, params, geom, pose = good
    hold = hold_test(rig, params, geom, pose)
    assert hold.passed, hold.to_dict()
    pick = pickup_test(rig, params, geom, pose)
    assert pick.passed, pick.to_dict()
    assert pick.rise_m > pick.min_rise_m and not pick.table_contact_at_end


@pytest.mark.parametrize("variant", ["offset", "loose"])
def test_contact_grip_does_not_rescue_a_broken_grasp(variant):
    rig, params, geom, pose = _grasp(variant)
    hold = hold_test(rig, params, geom, pose, fail_fast=True)
    assert not hold.passed, hold.to_dict()
    for preshape, closing in (("fixed", "full"), ("clear", "contact")):  # nor do the measured pick-up variants
        pick = pickup_test(rig, params, geom, pose, preshape=preshape, closing=closing)
        assert not pick.passed, (preshape, closing, pick.to_dict())


def test_closing_stops_at_the_bound(good):
    """With no object to stop them (the hand's grasp far from the can), the chains close by at
    most ``grip_max_extra``: the judge never closes a hand further than that."""
    rig, params, geom, pose = good
    far = pose.copy()
    far[:3, 3] += np.array([0.5, 0.5, 0.0])
    cfg = replace(SimConfig(), grip_max_extra=0.2)
    res = hold_test(rig, params, geom, far, config=cfg, fail_fast=True)
    assert not res.passed and res.squeeze_contacts == 0


def test_replay_records_the_judge_version():
    from photohoi_bench.core.types import TrialConditions
    from photohoi_bench.sim.controls import static_hand_sequence
    from photohoi_bench.sim.replay import replay

    scene = control_scene("can")
    res = replay(scene, static_hand_sequence(scene, frames=3), conditions=TrialConditions(),
                 config=SimConfig(settle_time=0.0))
    assert res.config["judge_version"] == JUDGE_VERSION


def test_store_and_report_carry_the_judge_version(tmp_path):
    from photohoi_bench.protocol.store import ResultsStore, judge_version
    from photohoi_bench.report.build import judge_version_of

    with ResultsStore(tmp_path / "r.sqlite") as store:
        store.create_run("r1", protocol="p", methods=["m"], seed=0, trials_per_object=1, objects=["can"],
                         config={"workers": 1}, versions={}, git_commit=None)
        run = store.run("r1")
    assert run["config"]["judge_version"] == JUDGE_VERSION and run["judge_version"] == JUDGE_VERSION
    assert judge_version_of(run) == JUDGE_VERSION
    # a run stored before the judge was versioned stays readable and says so
    assert judge_version({"workers": 1}) == JUDGE_UNRECORDED
    assert judge_version_of({"run_id": "old", "config": {}}) == JUDGE_UNRECORDED


def test_rig_kinematics_give_mujocos_closing_directions():
    """PyBullet's grip weights the thumb from the rig's own kinematics; at the same hinge angles
    they are MuJoCo's Jacobian weights (the thumb's distal body towards the finger tips)."""
    from photohoi_bench.sim.grip import _closing_directions, fk_closing_directions, mj_hand
    from photohoi_bench.sim.mujoco_backend import MujocoBackend

    scene = control_scene("can")
    seq = scripted_grasp_and_carry(scene, "obj", np.array([0.3, 0.0, 0.75]), obstacle_id="obstacle")
    sim = MujocoBackend.build(scene, seq, TrialConditions(), SimConfig())
    hand = mj_hand(sim)
    rig = sim.physics_scene.rig
    for opposition in (False, True):
        jac = _closing_directions(sim.model, sim.data, hand, sim.hinge_names, opposition)
        fk = fk_closing_directions(rig, sim.hinge_names, sim.data.qpos[hand.hinge_qadr], opposition)
        assert np.abs(jac - fk).max() < 1e-6
    thumb = fk[CHAINS.index("thumb")]
    assert np.count_nonzero((thumb > 0) & (thumb < 1)) >= 1  # a weighted non-flexion thumb hinge


class _NoContacts:
    """A contact reader of a hand that touches nothing: every chain reads 0 N."""

    lo, hi = np.full(2, -10.0), np.full(2, 10.0)

    def chain_forces(self):
        return np.zeros(len(CHAINS) + 1)

    def closing_directions(self, thumb_opposition):
        return np.ones((len(CHAINS), 2))


def _untouching_controller(config):
    from photohoi_bench.sim.grip import GripController

    grip = GripController.__new__(GripController)  # the loop alone, without a simulation
    grip.reader, grip.config, grip.hinge_names = _NoContacts(), config, ("a_bend", "b_bend")
    grip.force_target, grip.extra, grip.dirs = 1.0, np.zeros(len(CHAINS)), None
    grip.lo, grip.hi, grip.last_force = _NoContacts.lo, _NoContacts.hi, np.zeros(len(CHAINS))
    return grip


@pytest.mark.parametrize("close_in_ramp", [True, False])
def test_chains_close_during_the_ramp_only_by_default(close_in_ramp):
    """The judge's loop integrates while the engagement still ramps up (so untouched chains reach
    the bound before the grip is fully on); ``grip_close_in_ramp=False`` holds them at the floor
    until the ramp is complete, then closes at the same rate."""
    cfg = replace(SimConfig(), grip_close_in_ramp=close_in_ramp)
    grip = _untouching_controller(cfg)
    tick = cfg.grip_tick_steps
    ramp_chunks = int(round(cfg.grip_ramp_time / (cfg.timestep * tick)))
    posed = np.zeros((tick, 2))
    for k in range(ramp_chunks):
        grip.chunk(posed, np.full(tick, (k + 1) / (ramp_chunks + 1)))
    if close_in_ramp:
        assert np.allclose(grip.extra, cfg.grip_max_extra)
    else:
        assert np.allclose(grip.extra, cfg.grip_contact_floor)
    out = grip.chunk(posed, np.ones(tick))
    step = cfg.grip_rate * cfg.timestep * tick
    expected = cfg.grip_max_extra if close_in_ramp else cfg.grip_contact_floor + step
    assert np.allclose(grip.extra, expected)
    assert np.allclose(out, expected * len(CHAINS))  # every chain's extra along its (unit) direction


def test_clear_preshape_opens_only_the_digits_that_would_touch(good):
    """The "clear" pick-up pre-shape keeps every digit at PICKUP_PRESHAPE of its grasp where the
    approach leaves it clear, opens the others (the can's thumb), and the good grasp still picks
    the can up with it; a clearance any pose meets keeps every digit at PICKUP_PRESHAPE."""
    from photohoi_bench.sim.grasp_tests import PICKUP_PRESHAPE, PICKUP_PRESHAPES, _hand_targets, clear_preshape
    from photohoi_bench.sim.mujoco_backend import MujocoBackend
    from photohoi_bench.sim.scene_model import PhysicsScene, geometry_body_spec

    rig, params, geom, pose = good
    pick = pickup_test(rig, params, geom, pose, preshape="clear")
    assert pick.passed, pick.to_dict()
    shares = np.array(pick.preshape_shares)
    assert shares.shape == (len(CHAINS),) and np.all((shares >= 0) & (shares <= PICKUP_PRESHAPE))
    assert shares[CHAINS.index("thumb")] < PICKUP_PRESHAPE  # the thumb's 0.8 sweeps into the can
    assert pickup_test(rig, params, geom, pose).preshape_shares == ()  # "fixed": every hinge at 0.8
    assert set(PICKUP_PRESHAPES) == {"fixed", "clear"}
    with pytest.raises(Exception, match="preshape"):
        pickup_test(rig, params, geom, pose, preshape="wide")
    touch = pickup_test(rig, params, geom, pose, closing="contact")  # digits stopped at their first touch
    assert touch.passed, touch.to_dict()
    with pytest.raises(Exception, match="closing"):
        pickup_test(rig, params, geom, pose, closing="fast")

    # the rule on the grasp pose itself (a path of one position)
    rig_s, wpos, wquat, fingers = _hand_targets(rig, params)
    body = geometry_body_spec("object", geom.mesh, geom.density_kg_m3, pose[:3, :3], pose[:3, 3], SimConfig(), None)
    sim = MujocoBackend(PhysicsScene(None, body, (), rig_s, wpos, wquat, fingers, 1.0), SimConfig())
    try:
        q0 = sim.data.qpos.copy()
        pre, loose = clear_preshape(sim, fingers, wpos[None], clearance=-1.0)  # anything "clears"
        assert np.array_equal(sim.data.qpos, q0)  # a scratch copy: the simulation is untouched
    finally:
        sim.close()
    assert np.all(loose == PICKUP_PRESHAPE) and np.allclose(pre, PICKUP_PRESHAPE * fingers)
