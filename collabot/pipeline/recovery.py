"""Slip recovery: stop a carry that starts to fail, set the object down, let go, and carry it
again with another grasp set, planned from where everything is now.

A friction grasp that is going to drop the object slides first: a crate that fell slid 2.1 cm by
the end of its lift and 8.7 cm two seconds later, while successful carries slide at most 1.4 cm on
Table III and 1.95 cm on the generalisation benchmark. The
rollout watches each gripper's slide on the object and the chain's drift while lifting and
carrying (``RecoveryOptions``); when one passes its trigger the carry stops where it is. The
team lowers the object straight down (the arms following it as in stage 2), opens, backs off,
and plans the next grasp set from the robots' joints and the object's pose at that moment,
leaving out the slipping robot's grasp (every set holding it, as the planner's fallback skips a
failure's culprits). The object's pose is the simulator's: a real team would look again.

The episode is judged on the carry that ends it, with every check of PROTOCOL.md; contact forces
count over the whole episode. The last allowed carry runs unwatched, so a recovery never turns a
carry that would have passed into a failure.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from collabot.errors import StageFailure
from collabot.planning.context import PlanningContext
from collabot.planning.options import PlanningOptions
from collabot.planning.plan import plan_set_down
from collabot.robots.trajectory import JointTrajectory
from collabot.scene import Scene
from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.options import RecoveryOptions, SimOptions
from collabot.sim.rollout import RolloutRecord

if TYPE_CHECKING:
    from collabot.pipeline.steps import PlannedMotion

Run = Callable[[JointTrajectory, RecoveryOptions | None], RolloutRecord]
"""Runs one trajectory in the episode's environment from its current state (watched or not)."""
Replan = Callable[[PlanningContext, Scene, tuple[frozenset[int], ...]], "PlannedMotion"]
"""Plans the episode's next grasp set from the context's joints and the scene's (current) object
pose, skipping every set that holds all the labels of one of the given sets (the planner's
fallback loop)."""


@dataclass(frozen=True)
class Recovery:
    """A recovery's options, how it plans again, and the planning and timing options of its set-down."""

    options: RecoveryOptions
    replan: Replan
    planning: PlanningOptions
    sim: SimOptions


def carry_with_recovery(env: CollaborativeCarryEnv, scene: Scene, motion: PlannedMotion, recovery: Recovery,
                        run: Run) -> RolloutRecord:
    """Run ``motion``'s plan, recovering from incipient slip or drift up to the configured number
    of times; the record of the carry that ends the episode, with the recoveries it took."""
    options = recovery.options
    carries = [run(motion.plan.trajectory, options)]
    set_downs: list[RolloutRecord] = []
    reasons: list[str] = []
    slipped: list[frozenset[int]] = []  # every grasp that has slipped (or set that drifted) so far
    while carries[-1].stop is not None:
        stop = carries[-1].stop
        reasons.append(f"{stop.reason} at {stop.time_s:.1f} s")
        try:
            set_down = plan_set_down(PlanningContext.from_env(env), list(motion.configs), stop.q,
                                     scene.T_w_init[2, 3], recovery.planning, recovery.sim.grip_close_s,
                                     recovery.sim.settle_s)
        except StageFailure as failure:
            carries[-1] = _unrecovered(carries[-1], f"it could not be set down ({failure.reason})")
            break
        set_downs.append(run(set_down, None))
        label_of = {c.robot: c.label for c in motion.configs}
        slipped.append(frozenset([label_of[stop.robot]] if stop.robot in label_of else motion.labels))
        started = time.perf_counter()
        try:
            motion = recovery.replan(PlanningContext.from_env(env), replace(scene, T_w_init=env.object_pose()),
                                     tuple(slipped))
        except StageFailure as failure:
            carries[-1] = _unrecovered(carries[-1], f"no other grasp set could be planned in "
                                                    f"{time.perf_counter() - started:.1f} s ({failure.reason})")
            break
        carries.append(run(motion.plan.trajectory, options if len(carries) < options.max_recoveries else None))
    return _episode_record(carries, set_downs, tuple(reasons))


def _unrecovered(carry: RolloutRecord, why: str) -> RolloutRecord:
    """The stopped carry, its stop saying why the recovery went no further."""
    return replace(carry, stop=replace(carry.stop, reason=f"{carry.stop.reason}; {why}"))


def _episode_record(carries: list[RolloutRecord], set_downs: list[RolloutRecord],
                    reasons: tuple[str, ...]) -> RolloutRecord:
    """The last carry's record, with the episode's strongest contact, its total simulated and wall
    time and the recoveries; a carry stopped with no recovery after it keeps its ``stop``."""
    last = carries[-1]
    everything = carries + set_downs
    strongest = max(everything, key=lambda r: r.max_contact_force_n)
    return replace(last, max_contact_force_n=strongest.max_contact_force_n, contact_pair=strongest.contact_pair,
                   sim_time_s=float(np.sum([r.sim_time_s for r in everything])),
                   wall_time_s=float(np.sum([r.wall_time_s for r in everything])), recoveries=reasons)
