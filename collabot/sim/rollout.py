"""Execute a plan in robosuite physics and record what the success checks need.

Nothing is welded: the object moves only through contact and friction with the fingers.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from collabot.geometry import angle_between_rotations, invert_transform, tilt_angle
from collabot.robots.assembly import GRIPPER_KP, GRIPPER_RELEASE_KP
from collabot.robots.geoms import OBJECT, GeomOwners
from collabot.robots.kinematics import RobotKinematics
from collabot.robots.trajectory import JointTrajectory
from collabot.sim.compliance import ChainAdmittance
from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.interaction import interaction_wrenches
from collabot.sim.options import ComplianceOptions, RecoveryOptions
from collabot.sim.tracking import JointTracker

MONITOR_EVERY = 10  # physics steps between monitoring samples (50 Hz at 2 ms)
CONTACT_EVERY = 5  # monitoring samples between contact-force scans (10 Hz)
CARRY_PHASES = ("lift", "move", "lower")

ControlObserver = Callable[[float, np.ndarray, np.ndarray], None]
"""Called with (simulated time [s], (N, n) joint commands, (N,) gripper commands)."""


@dataclass(frozen=True)
class RolloutRecord:
    """What happened in simulation.

    Attributes:
        final_T_w_o: (4, 4) object pose after the final settle.
        max_slip_m: largest gripper displacement relative to the object while carried [m].
        object_touched_floor: the object's legs touched the floor during the ``move`` phase.
        max_tilt_deg: largest tilt of the object while carried.
        chain_position_drift_m / chain_rotation_drift_deg: largest deviation of any gripper's pose
            relative to robot 0's gripper from the planned relative pose while carried. The
            relative position is expressed in robot 0's *planned* frame, so a small rotation of
            gripper 0 is reported as rotation, not amplified by the grippers' separation.
        max_contact_force_n / contact_pair: strongest robot contact with the room or another robot.
        lift_height_m: highest object rise above its start.
        sim_time_s / wall_time_s: simulated and wall-clock duration.
        grip_force_n: mean squeeze of a gripper on the object during the ``move`` phase (half the
            normal force of its contacts with the object, so one finger's push) [N]; NaN if never held.
        load_shares: each robot's share of the upward force the grippers put on the object during
            the ``move`` phase (mean over the phase; they sum to 1); empty if never held.
        interaction_force_n / interaction_torque_nm: median and maximum over the carry (lift, move,
            lower) of the largest robot's interaction wrench (``collabot.sim.interaction``, the torque
            about its grip site): the part of the grippers' wrenches on the object that does no work
            on it, what the closed chain squeezes and twists it with [N, N·m]; NaN if never held.
    """

    final_T_w_o: np.ndarray
    max_slip_m: float
    object_touched_floor: bool
    max_tilt_deg: float
    chain_position_drift_m: float
    chain_rotation_drift_deg: float
    max_contact_force_n: float
    contact_pair: str
    lift_height_m: float
    sim_time_s: float
    wall_time_s: float
    grip_force_n: float = float("nan")
    load_shares: tuple[float, ...] = ()
    interaction_force_n: tuple[float, float] = (float("nan"), float("nan"))
    interaction_torque_nm: tuple[float, float] = (float("nan"), float("nan"))
    stop: CarryStop | None = None
    recoveries: tuple[str, ...] = ()


@dataclass(frozen=True)
class CarryStop:
    """Where a watched rollout stopped the carry (``RecoveryOptions``): the simulated time [s],
    why, the robot whose gripper slid (-1 for a drift of the whole chain) and the (N, n) joints
    commanded at that moment."""

    time_s: float
    reason: str
    robot: int
    q: np.ndarray


def rollout(
    env: CollaborativeCarryEnv, trajectory: JointTrajectory, on_frame: Callable[[float], None] | None = None,
    frame_every_s: float = 0.1, on_control: ControlObserver | None = None,
    compliance: ComplianceOptions | None = None, watch: RecoveryOptions | None = None,
) -> RolloutRecord:
    """Track ``trajectory`` with physics from the environment's current state (a reset one, or
    where a stopped carry left it).

    Args:
        env: a freshly reset environment of the scene the plan was made for.
        trajectory: the plan's joint trajectory.
        on_frame: called with the simulated time every ``frame_every_s`` (video capture).
        on_control: called at every monitoring sample (50 Hz), before the step's commands are
            written, with the simulated time and the (N, n) joint and (N,) gripper commands
            (demonstration recording). It only reads, so the rollout is the same with or without it.
        compliance: the compliant closed-chain layer's options (off when unset or not enabled):
            while the object is held, each arm's command gives way to its interaction wrench.
        watch: stop the carry (lift or move) when a gripper slides or the chain drifts past its
            triggers; the record's ``stop`` says where (None: not watched, or it never tripped).
    """
    started = time.perf_counter()
    model, data = env.mj_model, env.mj_data
    dt = model.opt.timestep
    tracker = JointTracker(env)
    admittance = (ChainAdmittance(model, data, env.robot_indices, tracker.arm_v, compliance, dt)
                  if compliance is not None and compliance.enabled else None)
    n = tracker.arm_dofs
    owners = env.geom_owners
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in env.robot_indices]
    carry_phase = {trajectory.phase_names.index(name) for name in CARRY_PHASES}
    move_phase = trajectory.phase_names.index("move")
    watched = {trajectory.phase_names.index(name) for name in ("lift", "move")}
    held_phase = {trajectory.phase_names.index(name) for name in ("settle", *CARRY_PHASES)}
    settle_start, settle_end = trajectory.phase_span("settle")
    num = len(env.robot_indices)
    weight = env.object_model.mass * -model.opt.gravity[2]
    share = np.tile([0.0, 0.0, weight / num], (num, 1))
    z0 = env.object_pose()[2, 3]
    velocity = np.gradient(trajectory.q, trajectory.times, axis=0)
    state = Monitor(num)
    planned = PlannedSites(env)
    steps = int(np.ceil(trajectory.duration / dt))
    # a trajectory cut before the release (a hold in the air) never lets go
    releases = "release" in trajectory.phase_names and bool(np.any(
        trajectory.phase == trajectory.phase_names.index("release")))
    release = trajectory.phase_span("release") if releases else None
    next_frame = 0.0
    segments, q_commands, grip_commands = interpolated_commands(trajectory, steps, dt)
    for step in range(steps):
        t = step * dt
        k, q_des, grip = int(segments[step]), q_commands[step], grip_commands[step]
        if step % MONITOR_EVERY == 0:
            phase = int(trajectory.phase[k + 1])
            # the payload feed-forward ramps in over the settle phase and out over the release (a
            # step would jolt the wrists), as the fingers' stiffness eases to the release setting
            ramp_out = _ramp(t, *release) if release else 0.0
            if phase in held_phase or (release and t >= release[0]):
                settled = _ramp(t, settle_start, settle_end)
                tracker.update_dynamics(share * settled * (1.0 - ramp_out))
                yielding = settled * (1.0 - ramp_out)  # the compliant layer eases in and out with it
            else:
                tracker.update_dynamics(np.zeros_like(share))
                yielding = 0.0
            if admittance is not None:
                admittance.relinearize()
            if release and release[0] <= t <= release[1] + MONITOR_EVERY * dt:
                env.set_gripper_gain(GRIPPER_KP + ramp_out * (GRIPPER_RELEASE_KP - GRIPPER_KP))
            T_w_o = env.object_pose()
            site_poses = [site_pose(data, sid) for sid in sites]
            carrying = phase in carry_phase
            state.observe(carrying, T_w_o, site_poses, planned.poses(q_des) if carrying else [], z0)
            if watch is not None and phase in watched:
                stop = incipient_failure(state, watch)
                if stop is not None:
                    return state.record(env, t, started, CarryStop(t, stop[1], stop[0], q_des.copy()))
            if (step // MONITOR_EVERY) % CONTACT_EVERY == 0:
                state.observe_contacts(model, data, owners, phase == move_phase, carrying, data.site_xpos[sites])
            if on_control is not None:
                on_control(t, q_des, grip)
        if admittance is not None:
            admittance.step(yielding)
            q_des = q_des.copy()
            q_des[:, 3:3 + n] += admittance.offsets
        tracker.apply(q_des, velocity[k + 1], grip, dt)
        mujoco.mj_step(model, data)
        if on_frame is not None and t >= next_frame:
            on_frame(t)
            next_frame += frame_every_s
    return state.record(env, steps * dt, started)


def incipient_failure(state: Monitor, watch: RecoveryOptions) -> tuple[int, str] | None:
    """(robot, reason) when the carry's latest sample passes a recovery trigger (robot -1: the
    chain as a whole), else None."""
    worst = int(np.argmax(state.slip_now)) if state.slip_now else -1
    if worst >= 0 and state.slip_now[worst] > watch.slip_trigger_m:
        return worst, f"robot {worst}'s gripper slid {100 * state.slip_now[worst]:.1f} cm on the object"
    position, rotation = state.chain_now
    if position > watch.drift_trigger_m or np.rad2deg(rotation) > watch.drift_trigger_deg:
        return -1, f"the grippers drifted {100 * position:.1f} cm / {np.rad2deg(rotation):.1f}° from their plan"
    return None


def interpolated_commands(trajectory: JointTrajectory, steps: int,
                          dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The segment index (steps,), joint commands (steps, N, n) and gripper commands (steps, N) of
    every physics step: the trajectory interpolated linearly, all steps at once instead of a search
    and two interpolations per step (the same arithmetic, element by element)."""
    t = np.arange(steps) * dt
    k = np.minimum(np.searchsorted(trajectory.times, t, side="right") - 1, len(trajectory.times) - 2)
    s = (t - trajectory.times[k]) / (trajectory.times[k + 1] - trajectory.times[k])
    q = (1 - s)[:, None, None] * trajectory.q[k] + s[:, None, None] * trajectory.q[k + 1]
    grip = (1 - s)[:, None] * trajectory.grip[k] + s[:, None] * trajectory.grip[k + 1]
    return k, q, grip


def _ramp(t: float, start: float, end: float) -> float:
    """0 before ``start``, 1 after ``end``, linear between."""
    return float(np.clip((t - start) / max(end - start, 1e-6), 0.0, 1.0))


class PlannedSites:
    """Grip-site poses of the commanded joints, by forward kinematics on a scratch copy of the model."""

    def __init__(self, env: CollaborativeCarryEnv) -> None:
        self.data = mujoco.MjData(env.mj_model)
        self.data.qpos[:] = env.mj_data.qpos
        self.robots = [RobotKinematics(env.mj_model, index) for index in env.robot_indices]

    def poses(self, q: np.ndarray) -> list[np.ndarray]:
        out = []
        for kin, q_i in zip(self.robots, q, strict=True):
            kin.set(self.data, q_i)
            out.append(kin.site_pose(self.data))
        return out


def site_pose(data: mujoco.MjData, site: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[site].reshape(3, 3)
    T[:3, 3] = data.site_xpos[site]
    return T


class Monitor:
    """Running maxima of the quantities the success checks read."""

    def __init__(self, num_robots: int) -> None:
        self.num_robots = num_robots
        self.reference_in_object: list[np.ndarray] | None = None
        self.max_slip = self.max_tilt = self.chain_p = self.chain_r = self.max_force = self.max_lift = 0.0
        self.floor_contact = False
        self.force_pair = ""
        self.grip_forces: list[float] = []
        self.lift_sums: dict[int, float] = {}  # robot -> summed upward force on the object while moving
        self.interaction: list[tuple[float, float]] = []  # (force, torque) of the largest interaction wrench
        self.slip_now: list[float] = []  # each gripper's slide on the object at the latest carried sample
        self.chain_now = (0.0, 0.0)  # the chain's largest position [m] and rotation [rad] drift then

    def observe(self, carrying: bool, T_w_o: np.ndarray, sites: list[np.ndarray], planned: list[np.ndarray],
                z0: float) -> None:
        self.max_lift = max(self.max_lift, float(T_w_o[2, 3] - z0))
        if not carrying:
            return
        T_o_w = invert_transform(T_w_o)
        in_object = [T_o_w @ T for T in sites]
        if self.reference_in_object is None:
            self.reference_in_object = in_object
        self.slip_now = [float(np.linalg.norm(now[:3, 3] - ref[:3, 3]))
                         for now, ref in zip(in_object, self.reference_in_object, strict=True)]
        self.max_slip = max(self.max_slip, *self.slip_now)
        R0 = planned[0][:3, :3]
        position = rotation = 0.0
        for actual, plan in zip(sites[1:], planned[1:], strict=True):
            offset_actual = R0.T @ (actual[:3, 3] - sites[0][:3, 3])
            offset_plan = R0.T @ (plan[:3, 3] - planned[0][:3, 3])
            position = max(position, float(np.linalg.norm(offset_actual - offset_plan)))
            relative_actual = sites[0][:3, :3].T @ actual[:3, :3]
            relative_plan = R0.T @ plan[:3, :3]
            rotation = max(rotation, angle_between_rotations(relative_actual, relative_plan))
        self.chain_now = (position, rotation)
        self.chain_p, self.chain_r = max(self.chain_p, position), max(self.chain_r, rotation)
        self.max_tilt = max(self.max_tilt, tilt_angle(T_w_o[:3, :3]))

    def observe_contacts(self, model: mujoco.MjModel, data: mujoco.MjData, owners: GeomOwners, moving: bool,
                         carrying: bool, grip_points: np.ndarray) -> None:
        force = np.zeros(6)
        squeeze: dict[int, float] = {}
        lift: dict[int, float] = {}
        wrenches = np.zeros((self.num_robots, 6))  # each robot's fingers' wrench on the object, about its grip site
        for k in range(data.ncon):
            contact = data.contact[k]
            g1, g2 = int(contact.geom1), int(contact.geom2)
            a, b = owners.owner[g1], owners.owner[g2]
            if moving and OBJECT in (a, b) and owners.floor in (g1, g2):
                self.floor_contact = True
            if (a < 0 and b < 0) or a == b:
                continue
            if OBJECT in (a, b) and max(a, b) >= 0:  # a robot (its fingers) on the object
                on_object = force_on_object(model, data, k, force, b == OBJECT)
                robot = max(a, b)
                squeeze[robot] = squeeze.get(robot, 0.0) + 0.5 * float(force[0])
                lift[robot] = lift.get(robot, 0.0) + float(on_object[2])
                wrenches[robot] += np.r_[on_object, np.cross(contact.pos - grip_points[robot], on_object)]
                continue
            if OBJECT in (a, b) or (owners.floor in (g1, g2) and (owners.wheel[g1] or owners.wheel[g2])):
                continue
            mujoco.mj_contactForce(model, data, k, force)
            if force[0] > self.max_force:
                self.max_force = float(force[0])
                n1 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g1) or str(g1)
                n2 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g2) or str(g2)
                self.force_pair = f"{n1}–{n2}"
        if carrying and lift:
            internal = interaction_wrenches(wrenches, grip_points)
            self.interaction.append((float(np.linalg.norm(internal[:, :3], axis=1).max()),
                                     float(np.linalg.norm(internal[:, 3:], axis=1).max())))
        if moving:
            self.grip_forces.extend(squeeze.values())
            for robot, up in lift.items():
                self.lift_sums[robot] = self.lift_sums.get(robot, 0.0) + up

    def load_shares(self, num_robots: int) -> tuple[float, ...]:
        """Each robot's share of the summed upward force while moving (empty if never held)."""
        total = sum(self.lift_sums.values())
        if not self.lift_sums or total <= 0:
            return ()
        return tuple(self.lift_sums.get(robot, 0.0) / total for robot in range(num_robots))

    def record(self, env: CollaborativeCarryEnv, sim_time_s: float, started: float,
               stop: CarryStop | None = None) -> RolloutRecord:
        """The rollout's record: these maxima, the object's final pose and the durations."""
        return RolloutRecord(
            final_T_w_o=env.object_pose(),
            max_slip_m=self.max_slip,
            object_touched_floor=self.floor_contact,
            max_tilt_deg=float(np.rad2deg(self.max_tilt)),
            chain_position_drift_m=self.chain_p,
            chain_rotation_drift_deg=float(np.rad2deg(self.chain_r)),
            max_contact_force_n=self.max_force,
            contact_pair=self.force_pair,
            lift_height_m=self.max_lift,
            sim_time_s=sim_time_s,
            wall_time_s=time.perf_counter() - started,
            grip_force_n=float(np.mean(self.grip_forces)) if self.grip_forces else float("nan"),
            load_shares=self.load_shares(len(env.robot_indices)),
            interaction_force_n=_median_and_max([f for f, _ in self.interaction]),
            interaction_torque_nm=_median_and_max([t for _, t in self.interaction]),
            stop=stop,
        )


def force_on_object(model: mujoco.MjModel, data: mujoco.MjData, k: int, force: np.ndarray,
                    object_is_geom2: bool) -> np.ndarray:
    """(3,) world force of contact ``k`` on the object; ``force`` receives MuJoCo's contact-frame
    force (its first entry the normal push). The contact frame's rows are the normal (geom1 ->
    geom2) and the tangents, so the force is on geom2, with its sign flipped when the object is geom1."""
    mujoco.mj_contactForce(model, data, k, force)
    return data.contact[k].frame.reshape(3, 3).T @ force[:3] * (1.0 if object_is_geom2 else -1.0)


def _median_and_max(values: list[float]) -> tuple[float, float]:
    return (float(np.median(values)), float(np.max(values))) if values else (float("nan"), float("nan"))
