"""Step location and timing: the outer loop that gives the MJMPC its final CoM state ``x_f``.

The paper uses a non-linear step optimiser (its ref. [13]) running at 100 Hz within 3 ms. We build
it on the divergent component of motion (DCM, also called the capture point) of the linear inverted
pendulum, as in the step-timing adaptation of Khadiv et al. (Humanoids 2016):

    xi = c + cdot / omega,   omega = sqrt(g / z_0),
    xi(t) = u_0 + (xi_0 - u_0) exp(omega t)       (CoP held at u_0 on the stance sole,
                                                    as close to the DCM as the sole allows).

With ``tau = exp(omega T)`` the DCM at touch-down is linear in ``tau``, so choosing the step location
``u_T``, the step time ``T`` and the DCM offset ``b = xi(T) - u_T`` is a small QP (5 variables):

    min  a_u |u_T - u_nom|^2 + a_tau (tau - tau_nom)^2 + a_b |b + (u_T - s) / 2|^2
    s.t. u_T + b - (xi_0 - u_0) tau = u_0,
         |u_T - u_0| <= step_max (per axis),  exp(omega T_min) <= tau <= exp(omega T_max),

solved with DAQP (``s``: the stance sole's centre). The last term asks the DCM to land in the middle
of the new double support, ``u_T + b = (u_T + s) / 2``, so that the CoM can come to rest there
(``x_f = (u_T + s) / 2``). No step is taken while the DCM
stays inside the support polygon shrunk by ``margin``: the ankle strategy can then stop the CoM.
The step velocity bound ``|u_T - u_swing| / T <= v_max`` is met by raising ``T_min`` and re-solving.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, StepInfeasible
from ..sim.constants import GRAVITY

__all__ = ["StepParams", "StepPlan", "dcm", "inside_support", "plan_step"]



@dataclass(frozen=True)
class StepParams:
    """Parameters (SI units). Foot half-size from Valkyrie's sole box (0.27 x 0.16 m)."""

    com_height: float = 1.03
    foot_half_length: float = 0.135
    foot_half_width: float = 0.08
    margin: float = 0.02
    step_max: tuple[float, float] = (0.6, 0.45)
    width_min: float = 0.15
    t_min: float = 0.25
    t_max: float = 0.8
    t_nom: float = 0.4
    v_max: float = 2.5
    w_u: float = 1.0
    w_tau: float = 0.1
    w_b: float = 100.0
    dcm_target: str = "mid"

    def __post_init__(self) -> None:
        if not (0.1 <= self.com_height <= 3.0):
            raise ParameterError(f"com_height={self.com_height} m out of range [0.1, 3] m")
        if not (0 < self.t_min <= self.t_nom <= self.t_max):
            raise ParameterError(f"need 0 < t_min <= t_nom <= t_max, got {self.t_min}, {self.t_nom}, {self.t_max}")
        if self.dcm_target not in ("mid", "foot"):
            raise ParameterError(f"dcm_target must be 'mid' or 'foot', got {self.dcm_target!r}")
        if self.v_max <= 0:
            raise ParameterError(f"v_max={self.v_max} m/s must be > 0")

    @property
    def omega(self) -> float:
        return math.sqrt(GRAVITY / self.com_height)


@dataclass
class StepPlan:
    """The optimiser's answer. ``x_f`` is the final CoM position (horizontal, m) for the MJMPC."""

    step: bool
    dcm: np.ndarray
    location: np.ndarray | None = None
    time_s: float | None = None
    swing_foot: str | None = None
    x_f: np.ndarray | None = None


def dcm(com_xy, com_vel_xy, params: StepParams = StepParams()) -> np.ndarray:
    """Divergent component of motion ``xi = c + cdot / omega`` (m)."""
    return np.asarray(com_xy, dtype=float) + np.asarray(com_vel_xy, dtype=float) / params.omega


def inside_support(xi, left, right, params: StepParams) -> bool:
    """Whether ``xi`` lies in the (axis-aligned) convex hull of both soles shrunk by the margin."""
    lo = np.minimum(left, right) - [params.foot_half_length - params.margin, params.foot_half_width - params.margin]
    hi = np.maximum(left, right) + [params.foot_half_length - params.margin, params.foot_half_width - params.margin]
    return bool(np.all(xi >= lo) and np.all(xi <= hi))


def plan_step(com_xy, com_vel_xy, left_foot, right_foot, params: StepParams = StepParams()) -> StepPlan:
    """Decide whether to step and, if so, where and when (see the module docstring).

    Args:
        com_xy, com_vel_xy: horizontal CoM position (m) and velocity (m/s).
        left_foot, right_foot: horizontal sole centres (m).
    """
    c = np.asarray(com_xy, dtype=float)[:2]
    v = np.asarray(com_vel_xy, dtype=float)[:2]
    left = np.asarray(left_foot, dtype=float)[:2]
    right = np.asarray(right_foot, dtype=float)[:2]
    for name, arr in (("com_xy", c), ("com_vel_xy", v), ("left_foot", left), ("right_foot", right)):
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name}={arr.tolist()} is not finite")
    xi = dcm(c, v, params)
    if inside_support(xi, left, right, params):
        mid = (left + right) / 2
        return StepPlan(step=False, dcm=xi, x_f=mid + (c - mid) * 0.0)
    # Swing the foot on the side the DCM leaves towards (the other foot is the stance, CoP u_0).
    lateral = xi[1] - (left[1] + right[1]) / 2
    swing = "left" if lateral > 0 else "right"
    stance = right if swing == "left" else left
    u_swing = left if swing == "left" else right
    # The stance ankle pushes its CoP as far towards the DCM as the sole allows (ankle strategy).
    half = np.array([params.foot_half_length - params.margin, params.foot_half_width - params.margin])
    u0 = np.clip(xi, stance - half, stance + half)
    side = 1.0 if swing == "left" else -1.0
    t_min = params.t_min
    for _ in range(3):
        u_T, T, b = _solve(xi, u0, stance, side, t_min, params)
        needed = float(np.linalg.norm(u_T - u_swing)) / params.v_max
        if T >= needed - 1e-9 or needed > params.t_max:
            break
        t_min = min(needed, params.t_max)
    x_f = (u_T + stance) / 2 if params.dcm_target == "mid" else u_T + 0.0 * stance
    return StepPlan(step=True, dcm=xi, location=u_T, time_s=T, swing_foot=swing, x_f=x_f)


def _solve(xi, u0, stance, side: float, t_min: float, p: StepParams):
    import daqp

    w = p.omega
    tau_lo, tau_hi, tau_nom = math.exp(w * t_min), math.exp(w * p.t_max), math.exp(w * p.t_nom)
    d = xi - u0
    # nominal step: twice the DCM travel at the nominal time (DCM mid-support), nominal width
    u_nom = u0 + 2 * (d * tau_nom)
    u_nom[1] = u0[1] + side * max(2 * p.foot_half_width + p.width_min, side * (u_nom[1] - u0[1]))
    # variables z = [u_x, u_y, tau, b_x, b_y]
    # DCM at touch-down: in the middle of the new double support, r = b + (u_T - stance) / 2 -> 0,
    # or on the new foot (capture), r = b -> 0
    k = 0.5 if p.dcm_target == "mid" else 0.0
    M = np.array([[k, 0.0, 0.0, 1.0, 0.0], [0.0, k, 0.0, 0.0, 1.0]])
    H = 2 * np.diag([p.w_u, p.w_u, p.w_tau, 0.0, 0.0]) + 2 * p.w_b * M.T @ M
    f = -2 * np.array([p.w_u * u_nom[0], p.w_u * u_nom[1], p.w_tau * tau_nom, 0.0, 0.0]) - 2 * p.w_b * M.T @ (k * stance)
    A = np.array([[1.0, 0.0, -d[0], 1.0, 0.0], [0.0, 1.0, -d[1], 0.0, 1.0]])
    y_lo = stance[1] + (p.width_min if side > 0 else -p.step_max[1])
    y_hi = stance[1] + (p.step_max[1] if side > 0 else -p.width_min)
    lower = np.array([stance[0] - p.step_max[0], y_lo, tau_lo, -1e9, -1e9, u0[0], u0[1]])
    upper = np.array([stance[0] + p.step_max[0], y_hi, tau_hi, 1e9, 1e9, u0[0], u0[1]])
    sense = np.array([0, 0, 0, 0, 0, 5, 5], dtype=np.int32)
    z, _, flag, _ = daqp.solve(H, f, A, upper, lower, sense)
    if flag < 1:
        raise StepInfeasible(f"step QP failed (DAQP exit flag {flag}) for DCM {xi.tolist()}")
    z = np.asarray(z)
    return z[:2], math.log(z[2]) / w, z[3:]
