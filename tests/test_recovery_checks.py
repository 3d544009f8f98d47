"""Slip recovery's triggers and how a stopped carry is judged (the physics is in test_physical_grasp
and test_recovery)."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.errors import StageFailure
from collabot.pipeline.steps import GraspSet, plan_first_feasible
from collabot.sim.options import RecoveryOptions, SuccessOptions
from collabot.sim.outcome import judge_rollout
from collabot.sim.rollout import CarryStop, Monitor, RolloutRecord, incipient_failure

WATCH = RecoveryOptions(enabled=True)


def _record(stop: CarryStop | None = None) -> RolloutRecord:
    """A carry that passed every check, ending on its goal (the identity)."""
    return RolloutRecord(final_T_w_o=np.eye(4), max_slip_m=0.01, object_touched_floor=False, max_tilt_deg=1.0,
                         chain_position_drift_m=0.005, chain_rotation_drift_deg=1.0, max_contact_force_n=0.0,
                         contact_pair="", lift_height_m=0.08, sim_time_s=10.0, wall_time_s=1.0, stop=stop)


def test_the_triggers_fire_on_the_latest_sample_and_name_the_slipping_robot():
    state = Monitor(3)
    state.slip_now, state.chain_now = [0.004, 0.012, 0.019], (0.01, np.deg2rad(2.0))
    assert incipient_failure(state, WATCH) is None
    state.slip_now[1] = 0.021
    robot, reason = incipient_failure(state, WATCH)
    assert robot == 1 and "robot 1's gripper slid 2.1 cm" in reason
    state.slip_now[1], state.chain_now = 0.0, (0.01, np.deg2rad(4.5))
    assert incipient_failure(state, WATCH)[0] == -1  # the chain as a whole
    assert incipient_failure(Monitor(2), WATCH) is None  # nothing carried yet


def test_a_stopped_carry_fails_as_slip_or_chain_drift_and_an_unstopped_one_is_judged_as_before():
    options = SuccessOptions()
    assert judge_rollout(_record(), np.eye(4), options, 10.0).success
    slid = judge_rollout(_record(CarryStop(3.0, "robot 0's gripper slid 2.2 cm on the object", 0, np.zeros((2, 10)))),
                         np.eye(4), options, 10.0)
    assert not slid.success and slid.category == "slip_or_drop" and "slid 2.2 cm" in slid.reason
    drift = judge_rollout(_record(CarryStop(3.0, "the grippers drifted", -1, np.zeros((2, 10)))), np.eye(4),
                          options, 10.0)
    assert drift.category == "closed_chain"


def test_a_recovery_with_every_set_holding_the_slipping_grasp_fails_cleanly():
    """The replan skips every set that holds the slipping grasp; when that is every set, it says so
    (a stage failure the recovery reports), without planning anything."""
    sets = [GraspSet((1, 2)), GraspSet((1, 3)), GraspSet((2, 1))]
    with pytest.raises(StageFailure, match="each of the 3 grasp sets holds a grasp that failed"):
        plan_first_feasible(None, None, sets, None, None, 0.0, None, 8, None, (frozenset({1}),))
