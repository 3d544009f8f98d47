"""Options of the rollout: physics and timing, and the success checks that judge it."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from collabot.options import FiniteFloat, PositiveFloat, StrictModel


class SimOptions(StrictModel):
    """Physics and the grasp/settle timing of the rollout."""

    timestep_s: PositiveFloat = 0.002
    # MuJoCo's no-slip solver, off: it cost 40 % of a physics step while carrying (Tbl-3), and over
    # Table III's 50 episodes the closed chain failed more with it (README, "the contact model")
    noslip_iterations: Annotated[int, Field(ge=0)] = 0
    # whether each robot's arm and base links collide with one another (never observed, a quarter
    # of the physics step: ``exclude_rigid_self_contacts``); grippers keep all their own contacts
    arm_self_contacts: bool = False
    grip_close_s: PositiveFloat = 1.5
    settle_s: PositiveFloat = 1.0


class ComplianceOptions(StrictModel):
    """The compliant closed-chain layer (``collabot.sim.compliance``): each arm's admittance to its
    part of the interaction wrench, read at its wrist, while the object is held."""

    enabled: bool = False
    stiffness_n_per_m: PositiveFloat = 1000.0
    damping_ns_per_m: PositiveFloat = 300.0
    rotational_stiffness_nm_per_rad: PositiveFloat = 100.0
    rotational_damping_nms_per_rad: PositiveFloat = 10.0
    # bounds on how far a setpoint may give way (a runaway admittance must not carry the arm off)
    max_offset_m: PositiveFloat = 0.03
    max_offset_deg: PositiveFloat = 5.0


class RecoveryOptions(StrictModel):
    """Slip recovery (``collabot.pipeline.recovery``): while the object is lifted or carried, a
    gripper sliding ``slip_trigger_m`` on it, or the grippers drifting ``drift_trigger_m`` /
    ``drift_trigger_deg`` from their planned relative poses, stops the carry; the team sets the
    object down where it is, lets go, backs off and plans the next grasp set from there (the
    slipping robot's grasp left out), at most ``max_recoveries`` times. The episode is judged on the
    carry that ends it, by the same checks."""

    enabled: bool = False
    # below the slip check's 3 cm and before a drop (a crate that fell slid 2.1 cm by the end of its
    # lift, 8.7 cm two seconds later), just above the successful carries' largest slides (1.4 cm on
    # Table III, 1.95 cm on the generalisation benchmark)
    slip_trigger_m: PositiveFloat = 0.02
    drift_trigger_m: PositiveFloat = 0.025  # of the closed-chain check's 3 cm
    drift_trigger_deg: PositiveFloat = 4.0  # of its 5°
    max_recoveries: Annotated[int, Field(ge=1)] = 2


class PerturbationOptions(StrictModel):
    """How the simulated object differs from the one every earlier stage knows (robustness studies).

    Applied to the rollout's physics only: perception, grasp selection and planning keep the
    nominal object, as a real team plans with a model that is off by this much. ``mass_scale``
    scales mass and inertia; ``com_offset_m`` moves the centre of mass in the object frame;
    ``friction`` (unset: as modelled, MuJoCo's larger of the object's 0.8 and the pads' 1.0) is
    the sliding friction of the fingers on the object (set on both sides of those contacts; their
    stiffness is left as it was).
    """

    mass_scale: PositiveFloat = 1.0
    com_offset_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 0.0, 0.0)
    friction: PositiveFloat | None = None

    @property
    def nominal(self) -> bool:
        return self.mass_scale == 1.0 and not any(self.com_offset_m) and self.friction is None


class SuccessOptions(StrictModel):
    """Tolerances of the success checks (PROTOCOL.md); they only affect the judgement, not the rollout."""

    position_tolerance_m: PositiveFloat = 0.05
    angle_tolerance_deg: PositiveFloat = 10.0
    slip_limit_m: PositiveFloat = 0.03
