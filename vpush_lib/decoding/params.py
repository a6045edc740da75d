"""The decoded controller's fixed settings (:class:`DecoderParams`): everything but ``t_f``."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ParameterError
from ..origins import origins
from ..sim.constants import VALKYRIE_MASS
from .step_optimizer import StepParams

__all__ = ["X_STARTS", "X_F_SOURCES", "READINGS", "DecoderParams"]


#: Where the horizontal model starts (:class:`DecoderParams`).
X_STARTS = ("push", "end", "measured")
#: Where ``x_f`` comes from: the step optimiser (the paper's model; cross-validated), or the trial's
#: own recorded rest position (``"oracle"``: it reads the held-out trial's future, so its scores are
#: never cross-validated, whatever the t_f law; the old fit, now :mod:`vpush_lib.experiments.a0_fitted`, did this).
X_F_SOURCES = ("step_optimiser", "oracle")
#: The two readings of eq. (5)'s ``t_f`` (:class:`DecoderParams`): a horizon every re-plan looks ahead,
#: or the time after the start sample at which the robot should come to rest.
READINGS = ("fixed_horizon", "arrival_time")


@origins(
    paper=("mass_kg", "z_nominal_m", "x_f_source"),  # a point mass of the robot's mass; "the CoM height to its nominal position"; the step optimiser
    study=("control_dt", "z_bounds", "step", "t_f_grid", "x_start", "decision_resolution_m", "reading"),
    addition=("cop_half_m", "arrival_floor_steps"),
)
@dataclass(frozen=True)
class DecoderParams:
    """The decoded controller's fixed settings (SI units); ``t_f`` per axis is all that is fitted.

    ``reading`` (see :data:`READINGS`): how eq. (5)'s ``t_f`` is read. ``"fixed_horizon"`` (the
    engineered controller's scheme): every ``control_dt`` a plan to ``x_f`` of length ``t_f``, so the
    closed loop comes to rest exponentially, never at ``t_f``. ``"arrival_time"`` (the paper's words,
    "the final time at which the robot should come to a rest"): every ``control_dt`` a plan to ``x_f``
    that arrives at ``t_start + t_f`` (the start sample's time plus ``t_f``), its remaining horizon
    never below ``arrival_floor_steps`` control periods; unperturbed it is the open-loop quintic.

    ``control_dt`` and ``z_bounds`` are the engineered controller's ``ControllerParams.plan_dt``
    and ``z_bounds`` (a test keeps them equal); ``step`` its step optimiser. ``t_f`` is searched on
    a grid ``t_f_grid = (lo, hi, step)`` and refined to ``control_dt`` around the best point.

    ``x_start`` (see :data:`X_STARTS`): ``"measured"`` starts the horizontal model at the measured
    state after the push, the step optimiser having watched the recorded push (:func:`push_step`);
    ``"push"`` runs it from the pre-push rest with the push as a known force ``J / duration`` on
    the point mass of ``mass_kg``; ``"end"`` starts at the measured state after the push with no
    step decided during it (the module docstring says when each is right). ``x_f_source`` (see :data:`X_F_SOURCES`): with ``"oracle"`` both axes plan from the
    measured state after the push to the trial's recorded rest (mean of its last 0.2 s). The height always starts from the measured state after the push, towards
    ``z_nominal_m``: the nominal pose's CoM height (``ValkyriePushEnv.nominal_com_height``; the
    engineered controller's target), or with ``None`` the trial's mean height over the 0.2 s
    before the push (the policy has no height target of its own).

    ``decision_resolution_m``: with ``x_start="measured"``, a trial whose DCM passes the step
    threshold closer than this during the push (:func:`decision_margin`) is *undecidable* in x: the
    25 Hz record cannot say whether, or at which 50 Hz instant, the step optimiser began a step. It
    is left out of the fit and the t_f law like a trial under the noise floor, and counted
    (``below_decision_resolution``). 2 mm is above the largest error of the DCM that
    :func:`push_window` rebuilds between samples of the synthetic closed loop
    (:func:`dcm_reconstruction_error`, in ``controller_decoding.json``; a test keeps it below).
    0 keeps every trial.

    ``cop_half_m`` (m; ``None``: unbounded, the paper's point mass): half length and half width of
    the rectangle around each sole centre that the centre of pressure must stay in. The point mass
    is then an inverted pendulum on its support in double support: at the QP's rate (:data:`QP_DT`)
    its horizontal acceleration is ``omega^2 (x - p)`` with ``p`` the CoP nearest to the plan's
    within the support, the convex hull of both soles' rectangles (what the ground can push; their
    bounding box, used before, holds corners of a diagonal stance that no CoP reaches, where the
    robot rested off its target and the model did not), while the plan's own acceleration carries
    on into the next re-plan (:func:`saturated_step`). During a swing it is left free: the swinging leg and the torso
    change the angular momentum, which a point mass does not have, and bounded by the stance sole
    two of the engineered controller's recoveries from a step ran away in the model (R^2 of -4e4
    and -7e4 on CoM paths the robot held within 0.3 m). The engineered controller's QP
    bounds its CoP so (``WBCParams.half_length``, ``half_width``), and its decoding uses them.
    """

    control_dt: float = 0.02
    z_bounds: tuple[float, float] = (0.85, 1.2)
    step: StepParams = field(default_factory=StepParams)
    t_f_grid: tuple[float, float, float] = (0.12, 2.4, 0.08)
    x_start: str = "measured"
    mass_kg: float = VALKYRIE_MASS
    z_nominal_m: float | None = None
    x_f_source: str = "step_optimiser"
    decision_resolution_m: float = 2e-3
    cop_half_m: tuple[float, float] | None = None
    reading: str = "fixed_horizon"
    arrival_floor_steps: int = 3

    def __post_init__(self) -> None:
        if self.reading not in READINGS:
            raise ParameterError(f"DecoderParams.reading={self.reading!r}: allowed {READINGS}")
        if not (3 <= int(self.arrival_floor_steps) <= 50):
            raise ParameterError(f"DecoderParams.arrival_floor_steps={self.arrival_floor_steps} out of range: "
                                 "allowed 3 to 50 control periods (a plan to rest needs 3 jerks)")
        if self.x_f_source not in X_F_SOURCES:
            raise ParameterError(f"DecoderParams.x_f_source={self.x_f_source!r}: allowed {X_F_SOURCES}")
        if self.x_start not in X_STARTS:
            raise ParameterError(f"DecoderParams.x_start={self.x_start!r}: allowed {X_STARTS}")
        lo, hi, st = self.t_f_grid
        if not (0 < self.control_dt <= 0.1):
            raise ParameterError(f"DecoderParams.control_dt={self.control_dt} s out of range: allowed (0, 0.1] s")
        if not (self.control_dt * 3 <= lo < hi and st > 0):
            raise ParameterError(f"DecoderParams.t_f_grid={self.t_f_grid}: allowed 3 control_dt <= lo < hi, step > 0")
        if not self.z_bounds[0] < self.z_bounds[1]:
            raise ParameterError(f"DecoderParams.z_bounds={self.z_bounds}: lower must be < upper (m)")
        if self.cop_half_m is not None and not all(0.0 < float(c) <= 5.0 for c in self.cop_half_m):
            raise ParameterError(f"DecoderParams.cop_half_m={self.cop_half_m} m: allowed None or two values in (0, 5] m")
        if not (0.0 <= self.decision_resolution_m <= 0.05):
            raise ParameterError(f"DecoderParams.decision_resolution_m={self.decision_resolution_m} m out of range: "
                                 "allowed [0, 0.05] m")

