"""The payload's motion law: a planned object path made one the physics follows (spec §15.2–§15.3, issue 17).

The local planner's executed trajectory (IDWA: positions every 0.1 s, the speed changed step-wise) asks
for accelerations that jump every sample. A rigid payload hanging from its attachment is a pendulum
(spec §15.2); every jump starts a swing nothing damps, and under a steady acceleration the centre lags
the attachment by d·sin θ. :func:`shape_motion` turns the trajectory into one the payload follows:

1. **Reconstruction**: the samples on a fine grid (``fine_step_s``, default 2 ms), linear between the
   samples, held before the first and after the last (a plan starts and ends at rest).
2. **A causal FIR filter**, the same on each axis: the input shaper at the payload's pendulum frequency
   (:func:`pendulum_omega_radps`; undamped: ZV = ½, ½ at 0 and T/2, ZVD = ¼, ½, ¼ at 0, T/2 and T, T the
   period; Singer & Seering 1990, spec §15.3), then ``n_boxes`` moving averages of ``box_width_periods``
   × T each. Each average makes the path one derivative smoother: the piecewise-linear input becomes
   C^n_boxes; with the default 4 the jerk is continuous (C³, what the lead needs) and the snap bounded.
   A box as wide as k periods also has a zero at the pendulum frequency, so the shaper's zero there is
   doubled (robust to a frequency error like ZVD). All weights are non-negative with unit sum: every
   output position is a weighted mean of input positions of the last :attr:`MotionLawParams.kernel_s`
   (never beyond them, the motion ends at rest exactly one kernel length after the input), and the path
   is delayed by the kernel's mean (:attr:`ShapedMotion.delay_s`) and cut at corners by about its spread
   (the shaped path is re-checked against the obstacles where it is used).
3. **Derivatives** ċ, c̈, c⃛ by central differences on the fine grid.
4. **The attachment lead** (spec §15.3, flatness): the cables' resultant on the payload is
   F = m (c̈ − g⃗) through the attachment A = c + d·b, b the unit axis from the centre of mass to the
   attachment (d = |B'|, the lumped offset). The torque about the centre of mass, d b × F, turns the
   body: for an axisymmetric body without spin it equals I⊥ b × b̈, so b ∥ (c̈ − g⃗) − (I⊥/(m d)) b̈
   (exact, implicit in b). :func:`shape_motion` starts from b = (c̈ − g⃗)/|c̈ − g⃗| and corrects it
   ``lead_iterations`` times (default once: b̈ of the first b by differences on the fine grid; the
   correction is I⊥ b̈/(m d g), under 1 % of the tilt at the default smoothing, and a second pass would
   differentiate c six times). At rest b is vertical
   and A = c + B'. Placing the attachment on A(t) makes the centre follow c(t) (no lag, no swing) for the
   model's rigid body; the robot ends are then solved for A(t) with the dynamic load F.

Pure numpy. Parameters: :class:`MotionLawParams` ([DESIGN CHOICE] defaults, measured in the issue-17
note and ``mcss bench motion``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from . import validation as val

__all__ = ["SHAPERS", "MotionLawParams", "ShapedMotion", "pendulum_omega_radps", "shaper_impulses",
           "attachment_lead", "shape_motion", "retime", "ShapedState", "shaped_state_at", "state_horizon_s"]

#: input shapers by name (undamped pendulum): impulse amplitudes and times in half periods
SHAPERS = {"none": ((1.0,), (0.0,)), "zv": ((0.5, 0.5), (0.0, 1.0)), "zvd": ((0.25, 0.5, 0.25), (0.0, 1.0, 2.0))}


def pendulum_omega_radps(rig) -> float:
    """Small-swing angular frequency of the payload about its attachment (spec §15.2):
    ω² = m g d / I_A, I_A = I⊥ + m d², d = |B'| the lumped attachment offset, I⊥ the principal inertia
    about a horizontal axis through the centre of mass (1.02 Hz for paper_sim, 1.59 Hz for the lab rig)."""
    obj = rig.object
    d = float(np.linalg.norm(np.asarray(rig.attachment_offsets_m, dtype=float)[0]))
    if d <= 0.0:
        raise ValueError("rig.object: the attachment coincides with the centre of mass: no pendulum")
    i_a = float(obj.inertia_kgm2[0]) + obj.mass_kg * d * d
    return math.sqrt(obj.mass_kg * rig.gravity_mps2 * d / i_a)


def shaper_impulses(kind: str, period_s: float) -> Tuple[np.ndarray, np.ndarray]:
    """(amplitudes, times_s) of the named input shaper (:data:`SHAPERS`) for an undamped pendulum of
    ``period_s``."""
    val.one_of(kind, "shaper", tuple(SHAPERS))
    amp, halves = SHAPERS[kind]
    return np.array(amp, dtype=float), 0.5 * val.positive(period_s, "period_s") * np.array(halves, dtype=float)


@dataclass(frozen=True)
class MotionLawParams:
    """Settings of :func:`shape_motion` (module docstring) [DESIGN CHOICE defaults].

    shaper: 'zv' (default), 'zvd' or 'none'; n_boxes: moving averages after the shaper (≥ 0; 4 makes the
    jerk continuous); box_width_periods: each average's width in pendulum periods; fine_step_s: the
    reconstruction grid; lead: place the attachment ahead of the centre (step 4) or keep the static
    offset B'; lead_iterations: passes of the rotational correction (0: b along F only; each pass differentiates
    b twice, so it needs two more averages: n_boxes ≥ 2 + 2·lead_iterations);
    frequency_scale: the shaper designed for this multiple of the model's pendulum frequency (1; tests and
    the mismatch figures set it)."""

    shaper: str = "zv"
    n_boxes: int = 4
    box_width_periods: float = 0.5
    fine_step_s: float = 0.002
    lead: bool = True
    lead_iterations: int = 1
    frequency_scale: float = 1.0

    def __post_init__(self) -> None:
        val.one_of(self.shaper, "MotionLawParams.shaper", tuple(SHAPERS))
        val.integer(self.n_boxes, "MotionLawParams.n_boxes", ge=0)
        val.positive(self.box_width_periods, "MotionLawParams.box_width_periods")
        val.number(self.fine_step_s, "MotionLawParams.fine_step_s", gt=0.0, le=0.01)
        val.integer(self.lead_iterations, "MotionLawParams.lead_iterations", ge=0)
        if self.lead and self.n_boxes < 2 + 2 * self.lead_iterations:
            # b needs c̈ continuous, each pass of the correction two more derivatives (b̈ of the last b)
            raise ValueError(f"MotionLawParams.n_boxes: the lead with {self.lead_iterations} correction pass(es) "
                             f"needs at least {2 + 2 * self.lead_iterations} moving averages, got {self.n_boxes}")
        val.positive(self.frequency_scale, "MotionLawParams.frequency_scale")

    def kernel(self, omega_radps: float) -> np.ndarray:
        """The filter's weights on the fine grid (non-negative, unit sum): shaper ∗ boxes."""
        period = 2.0 * math.pi / (val.positive(omega_radps, "omega_radps") * self.frequency_scale)
        h = self.fine_step_s
        amp, halves = SHAPERS[self.shaper]
        n_half = int(round(0.5 * period / h))  # one rounding for every impulse: the shaper stays symmetric
        idx = np.array(halves, dtype=int) * n_half
        k = np.zeros(int(idx[-1]) + 1)
        np.add.at(k, idx, amp)
        width = max(1, int(round(self.box_width_periods * period / h)))
        box = np.full(width, 1.0 / width)
        for _ in range(self.n_boxes):
            k = np.convolve(k, box)
        return k / k.sum()

    def kernel_s(self, omega_radps: float) -> float:
        """Length of the filter (s): the shaped motion comes to rest this long after the input does."""
        return (len(self.kernel(omega_radps)) - 1) * self.fine_step_s


@dataclass(frozen=True, eq=False)
class ShapedMotion:
    """The shaped payload motion at ``t_s`` (K,) (uniform, every ``dt_s``, from the input's start to its
    end + the kernel's length + the rest asked for, see :func:`shape_motion`): centre ``position_m``, ``velocity_mps``,
    ``acceleration_mps2``, ``jerk_mps3`` (K, 3), the attachment point ``attachment_m`` (K, 3) and the
    payload's axis ``axis`` (K, 3) (unit, centre → attachment). ``delay_s``: the filter's mean delay;
    ``kernel_s``: its length; ``omega_radps``: the pendulum frequency it was designed for;
    ``deviation_max_m``: the largest distance of a shaped position from the input path (the corner cut:
    each shaped sample against the input polyline's nearest point); ``centred``: see :func:`shape_motion`."""

    t_s: np.ndarray
    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    jerk_mps3: np.ndarray
    attachment_m: np.ndarray
    axis: np.ndarray
    delay_s: float
    kernel_s: float
    omega_radps: float
    deviation_max_m: float
    params: MotionLawParams
    centred: bool = False

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])


def _diff(x: np.ndarray, h: float) -> np.ndarray:
    """Central differences along axis 0 (one-sided at the ends)."""
    return np.gradient(x, h, axis=0)


def attachment_lead(acceleration_mps2, axis_second_derivative, offset_m: float, mass_kg: float,
                    inertia_perp_kgm2: float, gravity_mps2: float) -> np.ndarray:
    """The payload axis b (…, 3) of step 4 of the module docstring: b ∥ (c̈ − g⃗) − (I⊥/(m d)) b̈."""
    a = np.asarray(acceleration_mps2, dtype=float)
    f = a + np.array([0.0, 0.0, float(gravity_mps2)])
    f = f - (float(inertia_perp_kgm2) / (float(mass_kg) * float(offset_m))) * np.asarray(axis_second_derivative)
    return f / np.linalg.norm(f, axis=-1, keepdims=True)


def _axis(a: np.ndarray, rig, params: MotionLawParams):
    """(b (K, 3), d): the payload's axis along accelerations ``a`` (K, 3) on the fine grid (step 4 of the
    module docstring; the lumped offset's direction without the lead) and the offset's length d."""
    h = params.fine_step_s
    g = float(rig.gravity_mps2)
    obj = rig.object
    off = np.asarray(rig.attachment_offsets_m, dtype=float)[0]
    d = float(np.linalg.norm(off))
    if not params.lead:
        return np.broadcast_to(off / d, a.shape), d
    b = attachment_lead(a, np.zeros_like(a), d, obj.mass_kg, 0.0, g)
    for _ in range(params.lead_iterations):
        b = attachment_lead(a, _diff(_diff(b, h), h), d, obj.mass_kg, float(obj.inertia_kgm2[0]), g)
    return b, d


def _polyline_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point (K, 3) to the polyline ``path`` (N, 3)."""
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=-1)
    a, b = path[:-1], path[1:]
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    best = np.full(len(points), np.inf)
    for lo in range(0, len(points), 512):  # (chunk, N-1) at a time
        p = points[lo:lo + 512, None, :]
        s = np.clip(np.einsum("kij,ij->ki", p - a, ab) / den, 0.0, 1.0)
        d = np.linalg.norm(p - (a + s[..., None] * ab), axis=-1)
        best[lo:lo + 512] = d.min(axis=1)
    return best


def shape_motion(t_s, positions_m, rig, params: MotionLawParams = MotionLawParams(),
                 dt_s: float = 0.1, *, centred: bool = False, rest_s: float = 0.0) -> ShapedMotion:
    """The shaped motion of the trajectory (``t_s`` (N,), increasing; ``positions_m`` (N, 3)) for ``rig``'s
    payload, sampled every ``dt_s`` (module docstring). ``centred``: the output is moved back by the
    kernel's mean (its half length: the kernel is symmetric), a zero-phase filter for a trajectory known
    in advance (a plan): the payload passes each point when the input does, give or take the kernel's
    spread (what matters among moving obstacles), so the motion starts half a kernel before the input's
    first time and ends half a kernel after its last; otherwise causal (the motion starts with the input
    and lags it by the delay). The samples are uniform, every ``dt_s`` to the first at or after the
    motion's end + ``rest_s`` (samples at rest there, for what is planned along the motion to settle)."""
    t = val.array(t_s, "t_s", (None,))
    H = val.array(positions_m, "positions_m", (len(t), 3))
    if len(t) < 2 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t_s: need at least 2 strictly increasing times")
    if not isinstance(params, MotionLawParams):
        raise ValueError(f"params: expected MotionLawParams, got {type(params).__name__}")
    dt = val.positive(dt_s, "dt_s")
    omega = pendulum_omega_radps(rig)
    kernel = params.kernel(omega)
    h = params.fine_step_s
    n_k = len(kernel)
    t0, t1 = float(t[0]), float(t[-1])
    n_in = int(math.ceil((t1 - t0) / h - 1e-9)) + 1
    rest = val.non_negative(rest_s, "rest_s")
    n_rest = int(math.ceil(rest / h)) + int(math.ceil(dt / h))
    tf = t0 + h * np.arange(n_in + n_k - 1 + n_rest + 4)  # + 4: room for the differences at the end
    x = np.stack([np.interp(tf, t, H[:, c]) for c in range(3)], axis=1)  # held outside [t0, t1]
    # causal filter y[i] = Σ_j k[j] x[i − j], x held at x[0] before the start
    pad = np.concatenate([np.repeat(x[:1], n_k - 1, axis=0), x])
    y = np.stack([np.convolve(pad[:, c], kernel, mode="valid") for c in range(3)], axis=1)
    v = _diff(y, h)
    a = _diff(v, h)
    j = _diff(a, h)
    b, d = _axis(a, rig, params)
    att = y + d * b
    delay = float(np.dot(kernel, np.arange(n_k)) * h)
    shift = round(delay / h) * h if centred else 0.0  # on the fine grid
    start, t_end = t0 - shift, t1 + (n_k - 1) * h - shift + rest
    n_out = int(math.ceil((t_end - start) / dt - 1e-9))
    to = start + dt * np.arange(n_out + 1)  # uniform, the last sample at or after the rest begins
    idx = np.clip(np.round((to - start) / h).astype(int), 0, len(tf) - 1)
    # the corner cut: the shaped path against the input path (positions only, the delay is a time shift)
    dev = float(np.max(_polyline_distance(y[idx], H)))
    return ShapedMotion(t_s=to, position_m=y[idx], velocity_mps=v[idx], acceleration_mps2=a[idx],
                        jerk_mps3=j[idx], attachment_m=att[idx], axis=np.ascontiguousarray(b[idx]),
                        delay_s=delay, kernel_s=float((n_k - 1) * h), omega_radps=omega, deviation_max_m=dev,
                        params=params, centred=bool(centred))


def retime(t_s, positions_m, rate_t_s, rate, smoothing_s: float, dt_s: float = 0.1) -> Tuple[np.ndarray, np.ndarray]:
    """The trajectory (``t_s``, ``positions_m``) run slower where ``rate`` < 1: its path unchanged, its time
    law warped so that it advances ``rate`` (0 < rate ≤ 1, given at ``rate_t_s``, taken at the nearest
    input time) seconds of the original per second. The rate is smoothed first (its minimum over
    ``smoothing_s`` around each time, then a moving average of the same width: a slow-down starts before
    it is needed and ends after, and the warp adds no jerk of its own) and the result is resampled every
    ``dt_s``, the last sample at the end. Returns (times, positions); the first time is unchanged."""
    t = val.array(t_s, "t_s", (None,))
    H = val.array(positions_m, "positions_m", (len(t), 3))
    rt = val.array(rate_t_s, "rate_t_s", (None,))
    r = val.array(rate, "rate", (len(rt),))
    if np.any(~(r > 0.0)) or np.any(r > 1.0 + 1e-12):
        raise ValueError("rate: expected values in (0, 1]")
    dt = val.positive(dt_s, "dt_s")
    h = float(np.median(np.diff(t))) if len(t) > 1 else dt
    w = max(1, int(round(val.non_negative(smoothing_s, "smoothing_s") / h)))
    ri = np.interp(t, rt, r)
    pad = np.concatenate([np.full(w, ri[0]), ri, np.full(w, ri[-1])])
    from numpy.lib.stride_tricks import sliding_window_view
    lo = sliding_window_view(pad, 2 * w + 1).min(axis=1)
    pad = np.concatenate([np.full(w, lo[0]), lo, np.full(w, lo[-1])])
    sm = np.convolve(pad, np.full(2 * w + 1, 1.0 / (2 * w + 1)), mode="valid")
    # new time of each input sample: t'(τ) = t0 + ∫ dτ / r(τ) (trapezoid)
    inv = 1.0 / np.minimum(sm, 1.0)
    tn = float(t[0]) + np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(t))])
    n = int(math.floor((tn[-1] - tn[0]) / dt + 1e-9))
    to = tn[0] + dt * np.arange(n + 1)
    if to[-1] < tn[-1] - 1e-9:
        to = np.append(to, tn[-1])
    tau = np.interp(to, tn, t)
    return to, np.stack([np.interp(tau, t, H[:, c]) for c in range(3)], axis=1)


@dataclass(frozen=True, eq=False)
class ShapedState:
    """The shaped motion at one instant (:func:`shaped_state_at`): centre ``position_m``,
    ``velocity_mps``, ``acceleration_mps2`` (3,), the payload ``axis`` and the ``attachment_m`` (3,)."""

    t_s: float
    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    axis: np.ndarray
    attachment_m: np.ndarray


#: fine-grid points on each side of the query that :func:`shaped_state_at` evaluates (the lead's b̈ of
#: the first b needs c̈ one point either side, c̈ needs c one more)
_STATE_HALF_WIDTH = 4


def state_horizon_s(params: MotionLawParams) -> float:
    """How far before the newest input a causal :func:`shaped_state_at` query must stay (s)."""
    return _STATE_HALF_WIDTH * params.fine_step_s


def shaped_state_at(t_query: float, t_s, positions_m, rig, params: MotionLawParams = MotionLawParams(),
                    omega_radps: float = None) -> ShapedState:
    """The causal shaped motion of the input (``t_s``, ``positions_m``; linear between the samples, held
    before the first and after the last) at ``t_query``, as :func:`shape_motion` computes it, from the
    input alone (the online form: the coordinator shapes the local planner's stream as it comes). Exact
    when the input is known up to ``t_query`` + :func:`state_horizon_s` and reaches back the kernel's
    length before ``t_query`` (older samples do not matter)."""
    t = val.array(t_s, "t_s", (None,))
    H = val.array(positions_m, "positions_m", (len(t), 3))
    if len(t) < 1 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t_s: need strictly increasing times")
    omega = pendulum_omega_radps(rig) if omega_radps is None else float(omega_radps)
    k = params.kernel(omega)
    h = params.fine_step_s
    w = _STATE_HALF_WIDTH
    tau = float(t_query) + h * np.arange(-w, w + 1)  # (2w+1,)
    times = tau[:, None] - h * np.arange(len(k))[None, :]  # (2w+1, n_k)
    y = np.stack([np.interp(times, t, H[:, c]) @ k for c in range(3)], axis=1)  # (2w+1, 3)
    v = _diff(y, h)
    a = _diff(v, h)
    b, d = _axis(a, rig, params)
    i = w
    return ShapedState(float(t_query), y[i].copy(), v[i].copy(), a[i].copy(), np.array(b[i]), y[i] + d * b[i])
