"""Supervisor core: limits, sensor freshness, separation, clearance; faults, hold and reset.

The ``supervisor`` node's logic (architecture §3), pure and clocked by the caller (times in s of any
monotonic clock). Inputs: measured tensions (with per-cable validity), joint states per robot, the
object state, the tracked moving obstacles, and whether a motion is commanded. Each :meth:`evaluate`
runs every check and returns the state and the per-check results (for ``/diagnostics``).

Checks and fault names (``active_faults`` of mcss_msgs/SystemStatus):

* ``tension_out_of_range:robot_k`` — the measured tension of cable k outside [T_min, T_max] on
  ``tension_debounce`` consecutive fresh readings (noise of one reading does not trip it) or flagged
  invalid by the driver (saturated / sensor fault).
* ``tension_stuck:robot_k`` — the same value, to the last bit, for ``stuck_window`` fresh readings
  (default 50, 1 s of the aggregate at 50 Hz; a live sensor's noise never repeats that long).
* ``tension_noisy:robot_k`` — the spread of successive changes over the last ``noise_window`` readings
  (default 25) above ``noise_limit_n`` (default 2 N; the fake rig's sensor noise of 0.2 N gives about
  0.3 N). The spread is estimated from the second differences of the readings, 1.4826 × their median
  absolute deviation / √3, which equals the first differences' spread for white noise (robust: a
  physical transient moves a few readings, noise moves all of them) but does not see a smooth
  oscillation: on the MuJoCo plant a payload swinging at rest (1-2 Hz) moved the first differences by
  over 2 N and latched this fault after a stop, with the sensors' noise at 0.2 N (CI, 2026-12-22). Judged at rest only: no motion commanded, and every measured
  joint still (its range over the window's time span below ``rest_joint_tolerance_rad``, default
  2 mrad). During a motion the emulated tensions carry ripple of several N from the servos, and both a
  plain standard deviation and this spread tripped on it; the "no motion commanded" flag alone was not
  enough (a graph test saw 2.17 N as a motion started, the setpoint reaching the supervisor after the
  arms had begun to move). A noisy sensor in motion is still caught when a reading leaves the limits.
* ``tension_stale:robot_k``, ``joint_states_stale:robot_k``, ``object_state_stale``, ``obstacles_stale``
  — no message for the stream's window (``SupervisorParams.windows``, derived from the stream's rate in
  :mod:`mcss_core.freshness`), or never; the fault says the age seen and the window. Message times are
  when they arrived (the node passes the DDS receive time), so an evaluation that comes late judges
  every stream by its true age: it never skips a check and never calls a live stream stale. Judged only once the supervisor is armed,
  ``startup_grace_s`` after it started: while a graph of 15 Python processes starts on two cores, a
  driver that is already up can be starved for over 0.5 s (a CI run latched joint_states_stale of one
  robot that way, 3 s after the supervisor started, before any goal), and a latched fault from the
  start-up is noise, not a hardware fault. Until then the state is STARTING, the diagnostics still show
  STALE, every other check (limits, separation, clearance) faults as usual, and the mission makes goals
  wait.
* ``motion_link_lossy:robot_k``, ``motion_link_late:robot_k`` — the motion-card driver's LinkStatus
  (frames lost over its 2 s window from their sequence numbers; extra delay of the card's frames from
  their stamps) above ``max_link_loss`` (default 0.1) or ``max_link_delay_s`` (default 0.25 s) on
  ``link_debounce`` (2) consecutive reports, judged once armed (a starved driver reads its own lateness
  as the link's: that is still data arriving late, but the start-up storm is not a link fault).
* ``object_lost`` — the object tracker reports the object invalid.
* ``setpoints_stale`` — a motion is commanded (the last setpoint was not HOLD) but no setpoint came for
  the setpoints' window: the local planner died or hangs. A fault or a stop ends the commanded motion.
* ``supervisor_late`` — two evaluations more than ``max_evaluation_gap_s`` apart (default 0.5 s): the
  supervisor itself was not scheduled, so for that long nothing was watched. Every evaluation more than
  twice the period after the previous one is counted (``late_evaluations``, the worst gap, in the
  ``supervisor`` diagnostic with the largest inter-arrival gap seen per stream).
* ``robot_separation:robot_i-robot_j`` — measured robot ends closer than d_safe (spec §2.5).
* ``coordination_infeasible`` — the coordinator found no feasible robot-end placement for a setpoint
  (its expected tensions arrive marked invalid): the arms keep their last targets, so the motion must
  stop.
* ``collision:<element>`` — Eq. 7 clearance (spec §3.2, exact geometry with the safety margin s_th)
  of the payload, a cable or a robot end against the static and the tracked moving obstacles below
  ``-clearance_tolerance_m`` (default 0.02 m: 3 cm from contact with the 5 cm margin of paper_sim; the arms
  lag the reference by up to ~0.1 m) [DESIGN CHOICE].

Faults latch: once raised a fault stays active until :meth:`reset` succeeds, which needs every check to
pass at that moment. State: FAULT while a fault is active, else STARTING during the startup grace, else
HOLDING after :meth:`stop` (until reset), else EXECUTING while a motion is commanded, else IDLE. Any fault or stop means "hold": the
local planner brakes to rest and the coordinator keeps the arms where they are.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from mcss_core import collision as col
from mcss_core import kinematics as kin
from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.freshness import StreamWindows
from mcss_core.geometry import ObstacleSet, rotation_from_quaternion

__all__ = ["SupervisorParams", "Check", "Assessment", "Supervisor", "STATES"]

CLEARANCE_REFRESH_S = 1.0  # s; a full clearance computation at least this often (see Supervisor._clearance)
STATES = ("IDLE", "PLANNING", "EXECUTING", "HOLDING", "FAULT", "STARTING")  # mcss_msgs/SystemStatus order


@dataclass(frozen=True)
class SupervisorParams:
    windows: StreamWindows = StreamWindows()
    startup_grace_s: float = 10.0
    tension_debounce: int = 2
    check_clearance: bool = True
    clearance_tolerance_m: float = 0.02
    stuck_window: int = 50
    noise_window: int = 25
    noise_limit_n: float = 2.0
    rest_joint_tolerance_rad: float = 2e-3
    max_link_loss: float = 0.1
    max_link_delay_s: float = 0.25
    link_debounce: int = 2
    max_evaluation_gap_s: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.windows, StreamWindows):
            raise ValueError(f"windows: expected StreamWindows, got {type(self.windows).__name__}")
        for name, check in (("max_evaluation_gap_s", val.positive), ("startup_grace_s", val.non_negative),
                            ("clearance_tolerance_m", val.non_negative), ("noise_limit_n", val.positive),
                            ("rest_joint_tolerance_rad", val.positive), ("max_link_loss", val.positive),
                            ("max_link_delay_s", val.positive)):
            object.__setattr__(self, name, check(getattr(self, name), name))
        for name, lo in (("tension_debounce", 1), ("stuck_window", 2), ("noise_window", 3), ("link_debounce", 1)):
            object.__setattr__(self, name, val.integer(getattr(self, name), name, ge=lo))


@dataclass(frozen=True)
class Check:
    """One diagnostic: name, level ('OK' | 'WARN' | 'ERROR' | 'STALE'), message, values."""

    name: str
    level: str
    message: str
    values: Tuple[Tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Assessment:
    time_s: float
    state: str
    active_faults: Tuple[str, ...]
    new_faults: Tuple[str, ...]
    checks: Tuple[Check, ...]
    min_clearance_m: float
    message: str


@dataclass
class _Stream:
    """Arrival times of one stream: the latest and the largest gap between two arrivals."""

    window_s: float
    last_s: Optional[float] = None
    max_gap_s: float = 0.0

    def arrived(self, t_s: float) -> None:
        t = float(t_s)
        if self.last_s is not None:
            self.max_gap_s = max(self.max_gap_s, t - self.last_s)
        self.last_s = t if self.last_s is None else max(self.last_s, t)

    def stale(self, t: float, started: float, p: SupervisorParams) -> bool:
        if self.last_s is None:
            return t - started > p.startup_grace_s
        return t - self.last_s > self.window_s

    def why(self, t: float, what: str) -> str:
        if self.last_s is None:
            return f"no {what} since the start"
        return f"no {what} for {t - self.last_s:.2f} s (window {self.window_s:.2f} s)"


def _median(values) -> float:
    """numpy.median of a short 1-D array, bit for bit (the mean of the two middle values for an even
    count), without its per-call overhead (it was a quarter of the supervisor's tick)."""
    v = sorted(float(x) for x in values)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2.0


class Supervisor:
    """Stateful supervisor (see the module docstring). Feed it with the ``update_*`` methods, call
    :meth:`evaluate` at its rate."""

    def __init__(self, rig: RigConfig, static_obstacles: ObstacleSet, params: Optional[SupervisorParams] = None,
                 start_s: float = 0.0, watch_obstacles: bool = True, period_s: float = 0.05):
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
        self.rig = rig
        self.params = SupervisorParams() if params is None else params
        self.static = static_obstacles
        self.geometry = col.SystemGeometry.from_rig(rig)
        self.start_s = float(start_s)
        self.watch_obstacles = bool(watch_obstacles)
        self.period_s = val.positive(period_s, "period_s")
        n = rig.n_robots
        w = self.params.windows
        self._tension = [_Stream(w.tensions_s) for _ in range(n)]
        self._tension_value = np.full(n, np.nan)
        self._tension_bad_count = np.zeros(n, dtype=int)
        self._tension_invalid = np.zeros(n, dtype=bool)
        keep = max(self.params.stuck_window, self.params.noise_window)
        self._tension_history = [deque(maxlen=keep) for _ in range(n)]
        self._tension_times = [deque(maxlen=keep) for _ in range(n)]
        self._joint_history = [deque(maxlen=200) for _ in range(n)]  # (t, q): 10 s at 20 Hz
        self._link = np.full((n, 2), np.nan)  # latest (loss fraction, extra delay s) per card
        self._link_bad = np.zeros((n, 2), dtype=int)  # consecutive reports above the limits
        self._joints = [_Stream(w.joint_states_s) for _ in range(n)]
        self._q = np.full((n, 3), np.nan)
        self._object = _Stream(w.object_state_s)
        self._object_valid = True
        self._H = np.full(3, np.nan)
        self._R = np.eye(3)  # the payload's orientation (body to world) as the tracker reports it
        self._obstacles = _Stream(w.obstacles_s)
        self._dynamic = ObstacleSet.empty()
        self.latched: Dict[str, str] = {}
        self.hold_requested = False
        self.motion_active = False
        self.last_message = "started"
        self._last_eval_s: Optional[float] = None
        self._coordination_failed_s: Optional[float] = None
        self._setpoints = _Stream(w.setpoints_s)
        self.late_evaluations = 0
        self.worst_evaluation_gap_s = 0.0
        self._last_clearance = None  # (obstacle signature, t, H, P, moving centres, min clearance)
        self.clearance_skipped = 0

    # -- inputs --
    def update_tensions(self, t_s: float, tensions_n, valid) -> None:
        T = np.asarray(tensions_n, dtype=float).reshape(-1)
        ok = np.asarray(valid, dtype=bool).reshape(-1)
        n = self.rig.n_robots
        if T.shape != (n,) or ok.shape != (n,):
            raise ValueError(f"tensions: expected {n} values and {n} valid flags, got {T.size} and {ok.size}")
        lo, hi = self.rig.tension_limits_n
        for k in range(n):
            if not math.isfinite(T[k]) and not ok[k]:
                continue  # no reading from this sensor in the aggregate: freshness decides
            self._tension[k].arrived(t_s)
            self._tension_value[k] = T[k]
            if math.isfinite(T[k]):
                self._tension_history[k].append(float(T[k]))
                self._tension_times[k].append(float(t_s))
            self._tension_invalid[k] = not ok[k]
            out = (not math.isfinite(T[k])) or T[k] < lo or T[k] > hi
            self._tension_bad_count[k] = self._tension_bad_count[k] + 1 if out else 0

    def update_joints(self, k: int, t_s: float, joints_rad) -> None:
        q = val.vector3(np.asarray(joints_rad, dtype=float).reshape(-1), f"joint_states of robot_{k + 1}")
        self._joints[k].arrived(t_s)
        self._q[k] = q
        hist = self._joint_history[k]
        if hist and float(t_s) < hist[-1][0]:  # out of order (never from the node, which feeds in arrival
            items = sorted(list(hist) + [(float(t_s), q.copy())], key=lambda e: e[0])  # order): keep it sorted
            hist.clear()
            hist.extend(items[-hist.maxlen:])
        else:
            hist.append((float(t_s), q.copy()))

    def update_link(self, k: int, t_s: float, loss_fraction: float, delay_s: float) -> None:
        """Robot k's (0-based) motion-card LinkStatus; NaN = not measured yet (no verdict)."""
        p = self.params
        vals = (float(loss_fraction), float(delay_s))
        self._link[k] = vals
        for i, (v, lim) in enumerate(zip(vals, (p.max_link_loss, p.max_link_delay_s))):
            self._link_bad[k, i] = self._link_bad[k, i] + 1 if math.isfinite(v) and v > lim else 0

    def update_object(self, t_s: float, position_m, valid: bool, orientation_wxyz=None) -> None:
        """The tracked payload: centre and (default upright) orientation, a unit quaternion w, x, y, z;
        the cables' attachment points are placed with it."""
        self._object.arrived(t_s)
        self._object_valid = bool(valid)
        if valid:
            self._H = np.asarray(position_m, dtype=float).reshape(3)
            if orientation_wxyz is not None:
                self._R = rotation_from_quaternion(orientation_wxyz)

    @property
    def attachments_m(self) -> np.ndarray:
        """(n, 3) the cables' attachment points on the tracked payload: H + R B'_k."""
        return self._H + self.rig.attachment_offsets_m @ self._R.T

    def update_obstacles(self, t_s: float, obstacles: ObstacleSet) -> None:
        self._obstacles.arrived(t_s)
        self._dynamic = obstacles

    def update_expected(self, t_s: float, feasible: bool) -> None:
        """The coordinator's verdict on its latest setpoint (expected tensions valid or not)."""
        if not feasible:
            self._coordination_failed_s = float(t_s)

    def set_motion(self, active: bool, t_s: Optional[float] = None) -> None:
        """A setpoint arrived (at ``t_s``): a motion is commanded unless it was a HOLD."""
        self.motion_active = bool(active)
        if t_s is not None:
            self._setpoints.arrived(t_s)

    # -- commands --
    def stop(self, reason: str = "stop requested") -> None:
        self.hold_requested = True
        self.motion_active = False  # the hold ends the commanded motion
        self.last_message = reason

    def reset(self, t_s: float) -> Tuple[bool, str]:
        """Clear the latched faults and the hold if every check passes now."""
        current = self._faults_now(float(t_s))[0]
        current.pop("coordination_infeasible", None)  # a past verdict; the next setpoint is solved anew
        if current:
            names = ", ".join(sorted(current))
            self.last_message = f"reset refused: still failing: {names}"
            return False, self.last_message
        self.latched.clear()
        self._coordination_failed_s = None
        self.hold_requested = False
        self.last_message = "reset"
        return True, "reset: every check passes"

    def joints_still_since(self, t0_s: float) -> bool:
        """Every robot's measured joints stayed within ``rest_joint_tolerance_rad`` from the last joint
        state at or before ``t0_s`` until now (False without joint states covering t0_s)."""
        tol = self.params.rest_joint_tolerance_rad
        for hist in self._joint_history:  # time-ordered (update_joints keeps it so): scan back to t0 only
            qs = []
            before = None
            for t, q in reversed(hist):
                if t >= t0_s:
                    qs.append(q)
                else:
                    before = q
                    break
            if before is None:
                return False
            qs.append(before)
            Q = np.asarray(qs)
            if float(np.max(Q.max(axis=0) - Q.min(axis=0))) > tol:
                return False
        return True

    # -- evaluation --
    def armed(self, t_s: float) -> bool:
        """Freshness is judged from ``startup_grace_s`` after the start on (see the module docstring)."""
        return float(t_s) - self.start_s >= self.params.startup_grace_s

    def _clearance(self, t: float, P: np.ndarray, faults: Dict[str, str], checks: List[Check]) -> float:
        """The Eq. 7 clearance check of the measured system (faults into ``faults``); returns the minimum.

        Cost: about 3 ms of Python per evaluation, most of the supervisor's tick. Every clearance is a
        distance (minus radii) between a moving element (payload, cable segment, robot end) and an
        obstacle, so it changes by at most how far the element and the obstacle moved: a cable segment by
        at most the larger displacement of its end and its attachment (which moves with the payload). So
        when the last full evaluation's minimum, less the largest displacement of the object and the ends
        since then, less the largest obstacle displacement, is still above the fault threshold, no
        clearance can be below it now and the full computation is skipped (reported as a lower bound).
        A full one runs at least every :data:`CLEARANCE_REFRESH_S` and whenever the obstacle set changes
        shape (count, kinds or sizes)."""
        p, n = self.params, self.rig.n_robots
        obs = ObstacleSet.concatenate([self.static, self._dynamic]) if self._dynamic.n_obstacles else self.static
        if not obs.n_obstacles:
            return math.inf
        tol = -p.clearance_tolerance_m
        last = self._last_clearance
        dyn = self._dynamic
        sig = (dyn.n_obstacles, dyn.kinds.tobytes(), dyn.half_xy_m.tobytes(), dyn.radius_xy_m.tobytes(),
               dyn.half_z_m.tobytes(), dyn.rounding_m.tobytes()) if dyn.n_obstacles else (0,)
        A = self.attachments_m
        if last is not None and last[0] == sig and t - last[1] < CLEARANCE_REFRESH_S:
            moved = max(float(np.linalg.norm(self._H - last[2])), float(np.max(np.linalg.norm(P - last[3], axis=1))),
                        float(np.max(np.linalg.norm(A - last[6], axis=1))))
            if dyn.n_obstacles:
                moved += float(np.max(np.linalg.norm(dyn.centers_m - last[4], axis=1)))
            bound = last[5] - moved
            if bound >= tol:
                checks.append(Check("clearance", "OK", f"minimum Eq. 7 clearance >= {bound:.3f} m (bound)",
                                    (("min_clearance_m", f"{last[5]:.4f}"), ("lower_bound_m", f"{bound:.4f}"))))
                self.clearance_skipped += 1
                return bound
        c = col.system_clearances(self._H[None], P[None], A[None], obs, self.geometry, "exact")
        min_clear = float(c.min_clearance_m[0])
        self._last_clearance = (sig, t, self._H.copy(), P.copy(),
                                dyn.centers_m.copy() if dyn.n_obstacles else None, min_clear, A.copy())
        if c.object_clearance_m[0] < tol:
            faults["collision:object"] = f"payload clearance {c.object_clearance_m[0]:.3f} m"
        for k in range(n):
            if c.cable_clearance_m[0, k] < tol:
                faults[f"collision:cable_{k + 1}"] = f"cable clearance {c.cable_clearance_m[0, k]:.3f} m"
            if c.end_clearance_m[0, k] < tol:
                faults[f"collision:end_{k + 1}"] = f"robot-end clearance {c.end_clearance_m[0, k]:.3f} m"
        checks.append(Check("clearance", "ERROR" if min_clear < tol else "OK",
                            f"minimum Eq. 7 clearance {min_clear:.3f} m",
                            (("min_clearance_m", f"{min_clear:.4f}"),)))
        return min_clear

    def stream_gaps(self) -> Dict[str, float]:
        """The largest inter-arrival gap seen per stream (s), for the diagnostics and the stress test."""
        out = {f"tensions/robot_{k + 1}": s.max_gap_s for k, s in enumerate(self._tension)}
        out.update({f"joint_states/robot_{k + 1}": s.max_gap_s for k, s in enumerate(self._joints)})
        out.update(object_state=self._object.max_gap_s, obstacles=self._obstacles.max_gap_s,
                   object_setpoint=self._setpoints.max_gap_s)
        return out

    def _self_check(self, gap: Optional[float]) -> Check:
        values = (("late_evaluations", str(self.late_evaluations)),
                  ("worst_evaluation_gap_s", f"{self.worst_evaluation_gap_s:.3f}")) + \
            tuple((f"max_gap_s/{k}", f"{v:.3f}") for k, v in self.stream_gaps().items())
        late = gap is not None and gap > self.params.max_evaluation_gap_s
        return Check("supervisor", "ERROR" if late else "OK",
                     f"{self.late_evaluations} late evaluation(s), worst gap {self.worst_evaluation_gap_s:.3f} s",
                     values)

    def _faults_now(self, t: float, freshness: bool = True) -> Tuple[Dict[str, str], List[Check], float]:
        p, n = self.params, self.rig.n_robots

        def stale(stream: _Stream) -> bool:  # every stream counts as fresh when freshness is off
            return freshness and stream.stale(t, self.start_s, p)
        armed = self.armed(t)
        faults: Dict[str, str] = {}

        def stale_fault(name: str, why: str) -> None:  # freshness faults wait for the startup grace
            if armed:
                faults[name] = why
        checks: List[Check] = []
        lo, hi = self.rig.tension_limits_n
        still: Dict[float, bool] = {}  # joints_still_since per window start, once per evaluation (the
        # cables' readings arrive in one aggregate message, so their windows start at the same time)

        def still_since(t0: float) -> bool:
            if t0 not in still:
                still[t0] = self.joints_still_since(t0)
            return still[t0]
        for k in range(n):
            name = f"robot_{k + 1}"
            if stale(self._tension[k]):
                stale_fault(f"tension_stale:{name}", self._tension[k].why(t, "tension reading"))
                checks.append(Check(f"tension/{name}", "STALE", "no fresh tension reading"))
            else:
                v = self._tension_value[k]
                bad = self._tension_bad_count[k] >= p.tension_debounce or self._tension_invalid[k]
                if bad:
                    faults[f"tension_out_of_range:{name}"] = f"{v:.2f} N outside [{lo}, {hi}] N or invalid"
                hist = list(self._tension_history[k])
                if len(hist) >= p.stuck_window and len(set(hist[-p.stuck_window:])) == 1:
                    faults[f"tension_stuck:{name}"] = f"{v:.3f} N unchanged for {p.stuck_window} readings"
                    bad = True
                if len(hist) >= p.noise_window and not self.motion_active \
                        and still_since(self._tension_times[k][-p.noise_window]):  # at rest only
                    d = np.diff(np.asarray(hist[-p.noise_window:]))
                    d = np.diff(d[d != 0.0])  # the aggregate can repeat a reading: not a change
                    spread = 1.4826 * _median(np.abs(d - _median(d))) / math.sqrt(3.0) if d.size >= 3 else 0.0
                    if spread > p.noise_limit_n:
                        faults[f"tension_noisy:{name}"] = f"reading-to-reading spread {spread:.2f} N"
                        bad = True
                checks.append(Check(f"tension/{name}", "ERROR" if bad else "OK",
                                    f"{v:.2f} N" + (" outside the limits" if bad else ""),
                                    (("tension_n", f"{v:.3f}"),)))
            if stale(self._joints[k]):
                stale_fault(f"joint_states_stale:{name}", self._joints[k].why(t, "joint state"))
                checks.append(Check(f"motion_card/{name}", "STALE", "no fresh joint state"))
            else:
                checks.append(Check(f"motion_card/{name}", "OK", "joint states fresh",
                                    tuple((f"joint_{j + 1}_rad", f"{self._q[k, j]:.4f}") for j in range(3))))
        for k in range(n):
            name = f"robot_{k + 1}"
            loss, delay = self._link[k]
            bad = []
            if armed and self._link_bad[k, 0] >= p.link_debounce:
                faults[f"motion_link_lossy:{name}"] = f"{loss:.0%} of the card's frames lost"
                bad.append("lossy")
            if armed and self._link_bad[k, 1] >= p.link_debounce:
                faults[f"motion_link_late:{name}"] = f"the card's frames {delay * 1e3:.0f} ms late"
                bad.append("late")
            checks.append(Check(f"motion_link/{name}", "ERROR" if bad else "OK",
                                f"loss {loss:.2f}, extra delay {delay * 1e3:.0f} ms"
                                + (f" ({', '.join(bad)})" if bad else ""),
                                (("loss_fraction", f"{loss:.3f}"), ("delay_s", f"{delay:.4f}"))))
        if stale(self._object):
            stale_fault("object_state_stale", self._object.why(t, "object state"))
            checks.append(Check("object_tracker", "STALE", "no fresh object state"))
        elif not self._object_valid:
            faults["object_lost"] = "the tracker lost the object"
            checks.append(Check("object_tracker", "ERROR", "object invalid"))
        else:
            checks.append(Check("object_tracker", "OK", "object state fresh"))
        if self.watch_obstacles:
            if stale(self._obstacles):
                stale_fault("obstacles_stale", self._obstacles.why(t, "obstacle list"))
                checks.append(Check("obstacle_tracker", "STALE", "no fresh obstacle list"))
            else:
                checks.append(Check("obstacle_tracker", "OK", f"{self._dynamic.n_obstacles} moving obstacle(s)"))
        if self.motion_active and self._setpoints.last_s is not None and freshness \
                and t - self._setpoints.last_s > self._setpoints.window_s:
            faults["setpoints_stale"] = "a motion is commanded but " + self._setpoints.why(t, "object setpoint")
            checks.append(Check("local_planner", "STALE", "no object setpoint during a motion"))
        if self._coordination_failed_s is not None:
            faults["coordination_infeasible"] = "no feasible robot-end placement for a setpoint"
            checks.append(Check("coordination", "ERROR", "the coordinator could not solve a setpoint"))
        min_clear = math.inf
        if np.all(np.isfinite(self._q)):
            P = kin.forward_kinematics_rig(self.rig, self._q)
            d = np.linalg.norm(P[:, None] - P[None], axis=-1)
            dsafe = self.rig.min_robot_separation_m
            worst = math.inf
            for i in range(n):
                for j in range(i + 1, n):
                    worst = min(worst, float(d[i, j]))
                    if d[i, j] < dsafe:
                        faults[f"robot_separation:robot_{i + 1}-robot_{j + 1}"] = f"{d[i, j]:.3f} m < {dsafe} m"
            checks.append(Check("robot_separation", "ERROR" if worst < dsafe else "OK",
                                f"closest robot ends {worst:.3f} m (d_safe {dsafe} m)"))
            if p.check_clearance and np.all(np.isfinite(self._H)):
                min_clear = self._clearance(t, P, faults, checks)
        return faults, checks, min_clear

    def evaluate(self, t_s: float) -> Assessment:
        """Run every check at ``t_s`` (every freshness check too, however late the call: the inputs carry
        their arrival times). A call more than twice ``period_s`` after the previous one is counted in
        ``late_evaluations``; more than ``max_evaluation_gap_s`` is the ``supervisor_late`` fault."""
        t = float(t_s)
        gap = None if self._last_eval_s is None else t - self._last_eval_s
        self._last_eval_s = t
        if gap is not None and self.armed(t) and not self.armed(t - gap):  # the start-up storm is over:
            for stream in self._tension + self._joints + [self._object, self._obstacles, self._setpoints]:
                stream.max_gap_s = 0.0  # the gaps reported are those of the armed graph
        faults, checks, min_clear = self._faults_now(t)
        if gap is not None:
            self.worst_evaluation_gap_s = max(self.worst_evaluation_gap_s, gap)
            if gap > 2.0 * self.period_s:
                self.late_evaluations += 1
            if gap > self.params.max_evaluation_gap_s and self.armed(t):
                faults["supervisor_late"] = (f"evaluation {gap:.2f} s after the previous one "
                                             f"(limit {self.params.max_evaluation_gap_s:.2f} s)")
        checks.append(self._self_check(gap))
        new = tuple(sorted(f for f in faults if f not in self.latched))
        for f in new:
            self.latched[f] = faults[f]
        if new:
            self.last_message = "fault: " + "; ".join(f"{f} ({faults[f]})" for f in new)
        if self.latched:
            self.motion_active = False  # a fault ends the commanded motion (the hold)
            state = "FAULT"
        elif not self.armed(t):
            state = "STARTING"
        elif self.hold_requested:
            state = "HOLDING"
        elif self.motion_active:
            state = "EXECUTING"
        else:
            state = "IDLE"
        return Assessment(t, state, tuple(sorted(self.latched)), new, tuple(checks), min_clear, self.last_message)
