"""Every stage's options of an episode together: the ``stages`` section of an experiment."""

from __future__ import annotations

from collabot.grasping.options import GraspOptions, RefinementOptions, SelectionOptions
from collabot.options import StrictModel
from collabot.perception.options import PerceptionOptions
from collabot.planning.options import PlanningOptions
from collabot.sim.options import ComplianceOptions, PerturbationOptions, RecoveryOptions, SimOptions, SuccessOptions


class StageOptions(StrictModel):
    """Options of every pipeline stage; each stage's cache key includes only its own part."""

    perception: PerceptionOptions = PerceptionOptions()
    grasping: GraspOptions = GraspOptions()
    selection: SelectionOptions = SelectionOptions()
    refinement: RefinementOptions = RefinementOptions()
    planning: PlanningOptions = PlanningOptions()
    sim: SimOptions = SimOptions()
    compliance: ComplianceOptions = ComplianceOptions()
    recovery: RecoveryOptions = RecoveryOptions()
    success: SuccessOptions = SuccessOptions()
    perturbation: PerturbationOptions = PerturbationOptions()
