"""Physical grasps in robosuite: a good grasp holds the table in the air, a fingertip grasp slips.

Nothing is welded: the table hangs from the fingers by friction alone, so these tests exercise
the gripper force, the friction of the object library and the contact solver together.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from fingertip import fingertip_grasp

from collabot.geometry import invert_transform
from collabot.perception.options import PerceptionOptions
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.planning.context import PlanningContext
from collabot.planning.plan import plan_set_down
from collabot.robots.geoms import OBJECT
from collabot.robots.trajectory import SAMPLE_RATE_HZ, JointTrajectory
from collabot.scene import sample_scene
from collabot.scene.options import Motion, TaskConfig
from collabot.sim.compliance import WristSensors
from collabot.sim.env import make_env
from collabot.sim.options import ComplianceOptions, RecoveryOptions
from collabot.sim.outcome import judge_rollout
from collabot.sim.rollout import force_on_object, rollout

pytestmark = pytest.mark.slow

HOLD_S = 5.0


@pytest.fixture(scope="module")
def lift_in_place():
    """A TABLE-2 table lifted 10 cm in place (no move, no turn): the plan and what it was made from."""
    task = TaskConfig(name="hold", instruction="Lift the table.", motion=Motion(translate_m=0.0, yaw_deg=0.0))
    stages = StageOptions(perception=PerceptionOptions(source="mesh"))
    scene = sample_scene(task, seed=3)
    perception = steps.perceive(scene, task.object, task.start, task.robot, stages.perception, stages.sim)
    candidates = steps.propose_candidates(scene, perception.cloud, stages.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, perception.center_of_mass_o, candidates, stages.selection)
    grasps = steps.refine(scene, perception.cloud, perception.center_of_mass_o, candidates, selection.labels,
                            stages.grasping)
    return task, stages, scene, selection, grasps


def held_in_the_air(trajectory: JointTrajectory, seconds: float) -> JointTrajectory:
    """The plan up to the end of the lift, then ``seconds`` of holding still (as the carry phase,
    so the rollout monitors slip and floor contact throughout)."""
    _, lift_end = trajectory.phase_span("lift")
    keep = trajectory.times <= lift_end + 1e-9
    hold = np.arange(1, int(seconds * SAMPLE_RATE_HZ) + 1) / SAMPLE_RATE_HZ + lift_end
    move = trajectory.phase_names.index("move")
    return JointTrajectory(
        times=np.concatenate([trajectory.times[keep], hold]),
        q=np.concatenate([trajectory.q[keep], np.repeat(trajectory.q[keep][-1:], len(hold), axis=0)]),
        grip=np.concatenate([trajectory.grip[keep], np.repeat(trajectory.grip[keep][-1:], len(hold), axis=0)]),
        phase=np.concatenate([trajectory.phase[keep], np.full(len(hold), move)]),
        phase_names=trajectory.phase_names,
    )


def _hold(task, stages, scene, selection, grasps, compliance=None, on_control=None, watch=None):
    """Roll out lift-and-hold; also return each gripper's position in the object frame over time."""
    motion = steps.plan(scene, [steps.GraspSet(selection.labels, tuple(grasps))],
                        task.robot, stages.planning, stages.sim)
    trajectory = held_in_the_air(motion.plan.trajectory, HOLD_S)
    env = make_env(scene, task.robot, stages.sim)
    sites = [mujoco.mj_name2id(env.mj_model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in env.robot_indices]
    samples: list[tuple[float, np.ndarray]] = []

    def sample(t: float) -> None:
        T_o_w = invert_transform(env.object_pose())
        samples.append((t, np.array([T_o_w[:3, :3] @ env.mj_data.site_xpos[k] + T_o_w[:3, 3] for k in sites])))

    observer = on_control(env) if on_control is not None else None
    record = rollout(env, trajectory, on_frame=sample, frame_every_s=0.1, on_control=observer, compliance=compliance,
                     watch=watch)
    return record, env, samples, trajectory.phase_span("lift")[1], motion


def test_a_good_grasp_holds_the_table_in_the_air_without_slipping(lift_in_place):
    task, stages, scene, selection, grasps = lift_in_place
    record, env, samples, hold_start, _ = _hold(task, stages, scene, selection, grasps)
    # still up after the hold, and the fingers did not creep along the edge while it hung there
    assert record.final_T_w_o[2, 3] - scene.T_w_init[2, 3] > 0.07
    assert record.max_slip_m < stages.success.slip_limit_m
    assert not record.object_touched_floor
    at_start = next(p for t, p in samples if t >= hold_start)
    creep = np.linalg.norm(samples[-1][1] - at_start, axis=1)
    assert samples[-1][0] - hold_start > HOLD_S - 0.2
    assert np.all(creep < 0.005), creep
    assert env.object_model.friction > 0 and env.object_model.mass >= 6.0
    # the grippers squeeze the table between them: an interaction force, below the weight it holds
    median, peak = record.interaction_force_n
    weight = env.object_model.mass * 9.81
    assert 0.0 < median <= peak and median < 2.0 * weight, (record.interaction_force_n, weight)
    assert np.isfinite(record.interaction_torque_nm).all()


def test_a_fingertip_grasp_slips_and_is_classified_as_slip_or_drop(lift_in_place):
    task, stages, scene, selection, grasps = lift_in_place
    # 4 mm short of the edge: the pads' tips alone (at 6 mm short, without the no-slip solver, the
    # table slid out before it rose 1 cm)
    bad = [fingertip_grasp(g, stages.grasping.finger_depth_m, -0.004) for g in grasps]
    record, *_ = _hold(task, stages, scene, selection, bad)
    assert record.stop is None  # not watched: the carry runs to its end
    verdict = judge_rollout(record, scene.T_w_init, stages.success, tilt_limit_deg=10.0)
    assert not verdict.success
    assert verdict.category == "slip_or_drop" and "slipped" in verdict.reason, verdict.reason
    # it was a grasp: the fingers pressed on the edge and lifted the table before it slid out
    assert record.lift_height_m > 0.01 and record.grip_force_n > 5.0


def test_a_watched_carry_stops_when_a_grasp_starts_to_slip_and_is_set_down(lift_in_place):
    """Slip recovery's first half on the fingertip grasp: the watch stops the carry while the
    slide is still below the slip check's limit, and the set-down puts the table back on the floor
    and lets go; with no carry after it, the stop is the episode's failure."""
    task, stages, scene, selection, grasps = lift_in_place
    bad = [fingertip_grasp(g, stages.grasping.finger_depth_m, -0.004) for g in grasps]
    watch = RecoveryOptions(enabled=True)
    record, env, _, _, motion = _hold(task, stages, scene, selection, bad, watch=watch)
    stop = record.stop
    assert stop is not None and stop.robot in (0, 1) and "slid" in stop.reason
    assert record.max_slip_m < stages.success.slip_limit_m  # caught before the check would fail it
    set_down = plan_set_down(PlanningContext.from_env(env), list(motion.configs), stop.q, scene.T_w_init[2, 3],
                             stages.planning, stages.sim.grip_close_s, stages.sim.settle_s)
    rollout(env, set_down)
    assert abs(env.object_pose()[2, 3] - scene.T_w_init[2, 3]) < 0.01  # resting on its legs again
    owners = env.geom_owners
    touching = [k for k in range(env.mj_data.ncon) if OBJECT in (owners.owner[env.mj_data.contact[k].geom1],
                                                                owners.owner[env.mj_data.contact[k].geom2])
                and max(owners.owner[env.mj_data.contact[k].geom1], owners.owner[env.mj_data.contact[k].geom2]) >= 0]
    assert not touching  # the fingers let go and backed off
    verdict = judge_rollout(record, scene.T_w_init, stages.success, tilt_limit_deg=10.0)
    assert verdict.category == "slip_or_drop" and verdict.reason.startswith("the carry was stopped")


def _contact_wrenches(env) -> np.ndarray:
    """(N, 6) each robot's fingers' wrench on the object from the contact forces, torques about its grip site."""
    model, data = env.mj_model, env.mj_data
    owners = env.geom_owners
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in env.robot_indices]
    wrenches, force = np.zeros((len(sites), 6)), np.zeros(6)
    for k in range(data.ncon):
        contact = data.contact[k]
        a, b = owners.owner[contact.geom1], owners.owner[contact.geom2]
        if OBJECT in (a, b) and max(a, b) >= 0:
            on_object = force_on_object(model, data, k, force, b == OBJECT)
            robot = max(a, b)
            wrenches[robot] += np.r_[on_object, np.cross(contact.pos - data.site_xpos[sites[robot]], on_object)]
    return wrenches


def test_the_wrist_sensors_read_what_the_fingers_put_on_the_table(lift_in_place):
    """The compliant layer's only measurement: each wrist sensor, less its gripper's weight, is
    the fingers' contact wrench on the object (and zero while they hold nothing)."""
    readings: list[tuple[np.ndarray, np.ndarray]] = []

    def observer(env):
        sensors = WristSensors(env.mj_model, env.mj_data, env.robot_indices)
        sites = [mujoco.mj_name2id(env.mj_model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in env.robot_indices]
        return lambda t, q, grip: readings.append((sensors.wrenches(env.mj_data.site_xpos[sites]),
                                                   _contact_wrenches(env)))

    _hold(*lift_in_place, on_control=observer)
    free = [sensed for sensed, touched in readings if not touched.any()]
    held = [(sensed, touched) for sensed, touched in readings if np.abs(touched[:, 2]).min() > 5.0]
    assert len(free) > 100 and len(held) > 100
    # free: the gripper's weight is compensated; what is left is its inertia as the arm accelerates
    free_force = np.linalg.norm(np.array(free)[:, :, :3], axis=2)
    assert np.median(free_force) < 0.5 and np.percentile(free_force, 99) < 5.0, np.percentile(free_force, [50, 99])
    error = np.abs(np.array([sensed - touched for sensed, touched in held]))
    # held (30-130 N and 0.2-1.4 N·m a gripper here), they agree to a small fraction of a newton; the
    # rare larger differences (0.3 N, 0.3 N·m) are the gripper's own inertia as the lift starts
    force_error, torque_error = error[..., :3], error[..., 3:]
    assert np.median(force_error) < 0.05 and np.percentile(force_error, 99) < 1.0, np.percentile(force_error, 99)
    assert np.median(torque_error) < 0.005 and np.percentile(torque_error, 99) < 0.05, np.percentile(torque_error, 99)


def test_the_compliant_chain_holds_the_table_with_a_fraction_of_the_interaction_force(lift_in_place):
    _, stages, scene, *_ = lift_in_place
    rigid, *_ = _hold(*lift_in_place)
    compliant, _, samples, hold_start, _ = _hold(*lift_in_place, compliance=ComplianceOptions(enabled=True))
    assert compliant.interaction_force_n[0] < 0.5 * rigid.interaction_force_n[0], (
        compliant.interaction_force_n, rigid.interaction_force_n)
    # it is still held up, without slipping or creeping
    assert compliant.final_T_w_o[2, 3] - scene.T_w_init[2, 3] > 0.07
    assert compliant.max_slip_m < stages.success.slip_limit_m
    at_start = next(p for t, p in samples if t >= hold_start)
    assert np.all(np.linalg.norm(samples[-1][1] - at_start, axis=1) < 0.005)
