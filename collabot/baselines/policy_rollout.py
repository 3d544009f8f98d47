"""Closed-loop rollout of a learned policy through the expert's low-level controller.

Every control period (``CONTROL_HZ`` unless set) the policy sees the state (``collabot.baselines.demonstrations``) and,
when its queue of actions is empty, returns a chunk of actions; each action is a set of joint
targets and gripper commands for every robot. Between control steps the joint targets move
linearly from the previous action to the current one (a first-order hold with that slope as the
velocity feed-forward), as the expert's trajectory is interpolated between its samples; the same
``JointTracker`` then runs at the physics rate.

Nothing tells the controller which phase the policy is in, so what the expert's rollout derives
from its plan is derived from the commands and the object here: the payload feed-forward follows
the commanded grip (each gripper's share of the weight once every gripper is commanded closed,
ramping in and out over ``PAYLOAD_RAMP_S``), the fingers' stiffness eases to the release setting
while the grip command opens (and is the stock setting otherwise), and "carried" (for the slip,
chain and tilt checks) means the object is more than ``CARRIED_ABOVE_M`` above its start.
The same checks then judge the record (``collabot.sim.outcome``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import mujoco
import numpy as np

from collabot.baselines.demonstrations import CONTROL_HZ, StateReader, split_action
from collabot.robots.assembly import GRIPPER_KP, GRIPPER_RELEASE_KP
from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.outcome import CLOSED_CHAIN_LIMIT_DEG, CLOSED_CHAIN_LIMIT_M, COLLISION_FORCE_LIMIT_N
from collabot.sim.rollout import CONTACT_EVERY, MONITOR_EVERY, Monitor, PlannedSites, RolloutRecord, site_pose
from collabot.sim.tracking import JointTracker

CARRIED_ABOVE_M = 0.02  # the lift check's height: closing fingers can nudge the object up a centimetre
PAYLOAD_RAMP_S = 0.5  # the expert's settle phase
CLOSED_COMMAND = 0.99  # every gripper commanded (all but) fully closed counts as holding

Policy = Callable[[np.ndarray], np.ndarray]
"""(obs_horizon, S) state history, oldest first → (k, A) actions to execute from now on."""


def policy_rollout(env: CollaborativeCarryEnv, policy: Policy, T_w_goal: np.ndarray, duration_s: float,
                   obs_horizon: int, slip_limit_m: float = float("inf"),
                   control_hz: float = CONTROL_HZ) -> tuple[RolloutRecord, bool]:
    """Run ``policy`` in closed loop for ``duration_s`` simulated seconds from the reset state.

    The rollout stops early once a check is certain to fail whatever comes next (a slip beyond
    ``slip_limit_m``, the object on the floor while carried, closed-chain drift or a collision
    beyond its limit), so a policy that has driven into a wall does not burn minutes of physics.
    Such an episode is judged by the check that stopped it (``judged_record``), not by the lift
    it never had the time to make.

    Returns:
        The record and whether a certain failure stopped the rollout early.

    Args:
        env: a freshly reset environment of the episode's scene.
        policy: maps the state history to a chunk of actions (see ``Policy``).
        T_w_goal: (4, 4) goal pose of the object (part of the state).
        duration_s: the time limit.
        obs_horizon: states per query (the first query repeats the first state).
        slip_limit_m: the success check's slip limit, for the early stop.
        control_hz: the policy's rate (the demonstrations').
    """
    started = time.perf_counter()
    model, data = env.mj_model, env.mj_data
    dt = model.opt.timestep
    reader = StateReader(env, T_w_goal)
    tracker = JointTracker(env)
    owners = env.geom_owners
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in env.robot_indices]
    planned = PlannedSites(env)
    num = len(env.robot_indices)
    monitor = Monitor(num)
    share = np.tile([0.0, 0.0, env.object_model.mass * -model.opt.gravity[2] / num], (num, 1))
    z0 = env.object_pose()[2, 3]
    control_steps = round(1.0 / (control_hz * dt))
    steps = int(np.ceil(duration_s / dt))
    history: list[np.ndarray] = []
    queue: list[np.ndarray] = []
    q_prev = np.array([kin.get(data) for kin in reader.robots])
    grip_prev = np.zeros(num)
    q_target, grip_target = q_prev, grip_prev
    payload, gain = 0.0, 1.0  # the reset's stiffness is the stock one
    step = 0
    while step < steps:
        if step % control_steps == 0:
            history.append(reader.read())
            if not queue:
                window = [history[max(0, len(history) - obs_horizon + k)] for k in range(obs_horizon)]
                queue = list(policy(np.array(window)))
            q_prev, grip_prev = q_target, grip_target
            q_target, grip_target = split_action(queue.pop(0), num)
            velocity = (q_target - q_prev) * control_hz
        s = (step % control_steps + 1) / control_steps
        q_des = (1 - s) * q_prev + s * q_target
        grip = (1 - s) * grip_prev + s * grip_target
        if step % MONITOR_EVERY == 0:
            holding = bool(np.all(grip > CLOSED_COMMAND))
            payload = float(np.clip(payload + (1 if holding else -1) * MONITOR_EVERY * dt / PAYLOAD_RAMP_S, 0, 1))
            tracker.update_dynamics(share * payload)
            opening = bool(np.any(grip_target < grip_prev))
            closure = float(np.clip(np.min(grip), 0.0, 1.0)) if opening else 1.0
            if closure != gain:
                gain = closure
                env.set_gripper_gain(GRIPPER_RELEASE_KP + closure * (GRIPPER_KP - GRIPPER_RELEASE_KP))
            T_w_o = env.object_pose()
            carried = T_w_o[2, 3] - z0 > CARRIED_ABOVE_M
            monitor.observe(carried, T_w_o, [site_pose(data, sid) for sid in sites],
                            planned.poses(q_des) if carried else [], z0)
            if (step // MONITOR_EVERY) % CONTACT_EVERY == 0:
                monitor.observe_contacts(model, data, owners, carried, carried, data.xipos[env.object_body_id])
            if _certain_failure(monitor, slip_limit_m):
                return monitor.record(env, (step + 1) * dt, started), True
        tracker.apply(q_des, velocity, grip, dt)
        mujoco.mj_step(model, data)
        step += 1
    return monitor.record(env, step * dt, started), False


def judged_record(record: RolloutRecord, stopped_early: bool) -> RolloutRecord:
    """What the success checks read: a rollout stopped early counts as lifted, so that its first
    failing check is the one that stopped it rather than the lift check PROTOCOL.md puts first."""
    return replace(record, lift_height_m=math.inf) if stopped_early else record


def _certain_failure(monitor: Monitor, slip_limit_m: float) -> bool:
    return (monitor.max_slip > slip_limit_m or monitor.floor_contact or monitor.chain_p > CLOSED_CHAIN_LIMIT_M
            or np.rad2deg(monitor.chain_r) > CLOSED_CHAIN_LIMIT_DEG or monitor.max_force > COLLISION_FORCE_LIMIT_N)
