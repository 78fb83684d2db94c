"""fake_rig: the hardware emulator as a process on loopback UDP (architecture §3). Not a ROS node.

``fake_rig --params FILE [--scenario S] [--rig R] [--plant mujoco|quasi-static] [--udp-base-port P] [--seed N]
[--log FILE]``
(a trailing ``--ros-args ...`` tail is ignored, so a launch file can start it like a node).
Settings come from the params file's ``/**`` and ``fake_rig`` sections
(``mcss_core.graph.load_params`` / ``node_params``: scenario, rig, plant, udp_base_port, device_host, seed,
physics_rate_hz, obstacle_clock, motion_threshold_m and the device stream rates joint_state_rate_hz,
tension_rate_hz, object_rate_hz, obstacle_rate_hz); command-line flags override them.

It builds :class:`mcss_drivers.fake.FakeRig` for the scenario (``rng =
numpy.random.default_rng(seed)``) on the plant ``plant`` ('mujoco', the default: rigid-body physics with a
step of at most 1 ms, :mod:`mcss_drivers.fake.mujoco_plant`; 'quasi-static': the statics of spec §2.4), binds one :class:`~mcss_drivers.transport.UdpEndpoint` per motion
card at ``UdpPorts.motion_card(k)`` and one sensor source at ``UdpPorts.sensor_source()`` (host
``device_host``, loopback only) and runs at ``physics_rate_hz`` on the monotonic wall clock, one
wake-up per tick (:meth:`FakeRigProcess.pump`): it sleeps until the tick, hands every datagram that
came meanwhile on card k's socket to ``rig.handle(data, DeviceRef(MOTION_CARD, k − 1))`` (replies back
to its sender), advances the emulator by the wall time elapsed in fixed steps of 1/physics_rate_hz
(``rig.advance`` with a constant dt: the emulator's object acceleration is a finite difference over
its steps, and steps of uneven length, as a loaded machine's scheduler gives, would put spurious
spikes into the accelerations and so into the tensions) and sends every frame due at the tick; a
backlog of more than :data:`MAX_STEP_S` (the process was not scheduled) is dropped, so the emulator
time then lags the wall clock (``slipped_s`` in the statistics). The frames of ``rig.outgoing()`` go
to the drivers on 127.0.0.1 (motion card k from its own socket to ``motion_card_driver(k)``; tension
channel k, the object tracker and the obstacle tracker from the sensor source to
``tension_sensor_driver(k)``, ``object_tracker()``, ``obstacle_tracker()``).

CPU (2-core VM, default params): a wake-up costs ~100 us, a woken loop iteration ~0.3 ms, a physics
step in motion ~2 ms once per wake (cold caches; ~0.65 ms in a hot loop); hence one wake per tick and
no work at rest (exact skips: :meth:`FakeMotionCard.step`, :meth:`QuasiStaticPlant.advance`). Idle:
23-26 % of a core before, ~8 % after. 100 Hz is the lowest step rate on which the 50 Hz and the 20 Hz
streams all fall on ticks (at 50 Hz the 20 Hz frames would leave 40/60 ms apart), so it is kept.

Output: ``fake_rig: ready scenario=<name> robots=<n> udp_base_port=<p>`` on stdout once bound; on
SIGTERM/SIGINT (or after ``--duration-s``) one JSON line of final statistics (see
:meth:`FakeRigProcess.stats`), exit 0. A bad parameter or file: one line on stderr, exit 2.
``--log FILE``: JSON lines of the ground truth at 10 Hz of emulator time: a ``header`` record (scenario,
rig, plant, its version and physics step, limits, obstacles), ``state`` records (time, object centre and
orientation, robot ends, joints, physical tensions, taut cables, obstacle time and true obstacle
positions, and with the mujoco plant ``contacts``: every part of the system inside an obstacle) and a
``final`` record (the statistics).
Pure: no rclpy (it is hardware).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import select
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence

import numpy as np

from mcss_core import validation as val
from mcss_core.config import shape_to_dict
from mcss_core.geometry import ObstacleSet
from mcss_core.graph import ParamsError, UdpPorts, load_params, node_params
from mcss_core.params import field_spec

from ..driver_core import (COMMON_PARAMS, MOTION_CARD_KEY_FILE, DriverConfigError, ParamSpec, load_graph_scenario,
                           motion_card_key)
from ..transport import TransportError, UdpEndpoint, is_loopback
from .faults import OBSTACLE_CLOCKS, FakeRigOptions, FaultSwitches, fault_switches_from_json
from .rig import PLANTS, DeviceKind, DeviceRef, FakeRig, OutgoingFrame

__all__ = ["FAKE_RIG_PARAMS", "MAX_STEP_S", "LOG_PERIOD_S", "FakeRigSettings", "parse_args", "settings_from",
           "driver_port", "FakeRigProcess", "main"]

MAX_STEP_S = 0.1  # s; largest wall-time backlog caught up at once (10 steps, about 20 ms of CPU)
RTF_WINDOW_S = 10.0  # s of wall time per real-time-factor window (issue 16's benchmark)
LOG_PERIOD_S = 0.1
DRIVER_HOST = "127.0.0.1"

_O = FakeRigOptions
#: the fake rig's parameters: the emulator options take their defaults from FakeRigOptions (one definition)
FAKE_RIG_PARAMS = COMMON_PARAMS + (  # COMMON_PARAMS carry the device stream rates (mcss_core.freshness)
    ParamSpec("seed", "int", 1, "seed of the emulator's random generator (sensor noise)", 0, 2 ** 31 - 1),
    ParamSpec("physics_rate_hz", "float", 100.0, "Hz; emulator step rate (wall clock; ~2 ms a step)", 10.0, 2000.0),
    ParamSpec("plant", "string", "mujoco", "the physics behind the devices: 'mujoco' (rigid-body dynamics, steps "
              "of at most 1 ms) or 'quasi-static' (statics, for fast tests)"),
    field_spec(_O, "obstacle_clock", "'motion': dynamic obstacles start when the object first moves "
               "motion_threshold_m (the scenario's t = 0 is the start of the motion); 'boot': at start"),
    field_spec(_O, "motion_threshold_m", "m; object displacement that starts the obstacle clock", 0.0, 1.0),
    field_spec(_O, "servo_natural_frequency_radps", "rad/s; ω_n of the emulated joint servos", 0.1, 1000.0),
    field_spec(_O, "card_max_accel_radps2", "rad/s²; the emulated cards' joint acceleration limit", 1e-3, 1000.0,
               kind="float"),
    MOTION_CARD_KEY_FILE,
)
_SPECS = {s.name: s for s in FAKE_RIG_PARAMS}
_KNOWN_COMMON = {s.name for s in COMMON_PARAMS}


@dataclass(frozen=True)
class FakeRigSettings:
    """Everything the fake rig process needs (checked); the defaults are those of :data:`FAKE_RIG_PARAMS`."""

    scenario: str = _SPECS["scenario"].default
    rig: str = _SPECS["rig"].default
    udp_base_port: int = _SPECS["udp_base_port"].default
    device_host: str = _SPECS["device_host"].default
    seed: int = _SPECS["seed"].default
    physics_rate_hz: float = _SPECS["physics_rate_hz"].default
    plant: str = _SPECS["plant"].default
    obstacle_clock: str = _SPECS["obstacle_clock"].default
    motion_threshold_m: float = _SPECS["motion_threshold_m"].default
    joint_state_rate_hz: float = _SPECS["joint_state_rate_hz"].default
    tension_rate_hz: float = _SPECS["tension_rate_hz"].default
    object_rate_hz: float = _SPECS["object_rate_hz"].default
    obstacle_rate_hz: float = _SPECS["obstacle_rate_hz"].default
    servo_natural_frequency_radps: float = _SPECS["servo_natural_frequency_radps"].default
    card_max_accel_radps2: float = _SPECS["card_max_accel_radps2"].default
    motion_card_key_file: str = _SPECS["motion_card_key_file"].default
    log_path: Optional[str] = None
    duration_s: float = 0.0


def settings_from(values: Mapping[str, Any], own_section: Sequence[str] = (), *, log_path: Optional[str] = None,
                  duration_s: float = 0.0) -> FakeRigSettings:
    """Checked settings from parameter values (missing ones take their defaults). ``own_section``: the
    names written in the file's ``fake_rig`` section (an unknown one is an error; ``/**`` may carry
    other nodes' parameters). Raises :class:`DriverConfigError` naming the parameter."""
    for name in own_section:
        if name not in _SPECS and name not in _KNOWN_COMMON:
            raise DriverConfigError(f"parameter {name}: unknown fake_rig parameter (known: {', '.join(_SPECS)})")
    v = {name: spec.check(values[name]) if name in values else spec.default for name, spec in _SPECS.items()}
    try:
        val.one_of(v["obstacle_clock"], "parameter obstacle_clock", OBSTACLE_CLOCKS)
        val.one_of(v["plant"], "parameter plant", PLANTS)
        d = val.non_negative(duration_s, "--duration-s")
    except ValueError as exc:
        raise DriverConfigError(str(exc)) from None
    if not is_loopback(v["device_host"]):
        raise DriverConfigError(f"parameter device_host: {v['device_host']!r} is not a loopback address")
    return FakeRigSettings(log_path=log_path, duration_s=d, **v)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="fake_rig",
        description="MCSS hardware emulator on loopback UDP: motion cards, tension DAQ, object and obstacle "
                    "trackers of one scenario (not a ROS node; a trailing --ros-args tail is ignored).",
        epilog="parameters (params file /** and fake_rig sections): "
               + "; ".join(f"{s.name} ({s.kind}, default {s.default!r})" for s in FAKE_RIG_PARAMS))
    ap.add_argument("--params", metavar="FILE", help="ROS 2 params file (e.g. mcss_control/config/mcss.yaml)")
    ap.add_argument("--scenario", help="shipped scenario name or file (overrides the params file)")
    ap.add_argument("--rig", help="shipped rig name or file; '' = the scenario's rig")
    ap.add_argument("--udp-base-port", type=int, help="UDP port plan base (mcss_core.graph.UdpPorts)")
    ap.add_argument("--seed", type=int, help="seed of the emulator's noise")
    ap.add_argument("--obstacle-clock", choices=OBSTACLE_CLOCKS, help="'motion' or 'boot'")
    ap.add_argument("--physics-rate-hz", type=float, help="emulator step rate, Hz")
    ap.add_argument("--plant", choices=PLANTS, help="'mujoco' (default) or 'quasi-static'")
    ap.add_argument("--log", metavar="FILE", help="write the ground truth as JSON lines at 10 Hz")
    ap.add_argument("--duration-s", type=float, default=0.0, help="stop after this many seconds (0 = on a signal)")
    return ap


def parse_args(argv: Sequence[str]) -> FakeRigSettings:
    """Settings from the command line (``argv`` without the program name). Raises
    :class:`DriverConfigError` (or ``SystemExit`` from argparse for ``--help`` and malformed flags)."""
    args = list(argv)
    if "--ros-args" in args:
        args = args[:args.index("--ros-args")]
    ns = _parser().parse_args(args)
    values: Dict[str, Any] = {}
    own: List[str] = []
    if ns.params:
        try:
            params = load_params(ns.params)
        except ParamsError as exc:
            raise DriverConfigError(f"--params: {exc}") from None
        values = node_params(params, "fake_rig")
        for key, body in params.items():
            if key != "/**" and key.rstrip("/").split("/")[-1] == "fake_rig":
                own += list(body)
    for flag, name in (("scenario", "scenario"), ("rig", "rig"), ("udp_base_port", "udp_base_port"),
                       ("seed", "seed"), ("obstacle_clock", "obstacle_clock"), ("physics_rate_hz", "physics_rate_hz"),
                       ("plant", "plant")):
        val = getattr(ns, flag)
        if val is not None:
            values[name] = val
    return settings_from(values, own, log_path=ns.log, duration_s=ns.duration_s)


def driver_port(ports: UdpPorts, device: DeviceRef) -> int:
    """The driver port a frame of ``device`` goes to (robot index k − 1 -> driver k)."""
    if device.kind == DeviceKind.MOTION_CARD:
        return ports.motion_card_driver(device.index + 1)
    if device.kind == DeviceKind.TENSION_SENSOR:
        return ports.tension_sensor_driver(device.index + 1)
    if device.kind == DeviceKind.OBJECT_TRACKER:
        return ports.object_tracker()
    return ports.obstacle_tracker()


def _num(x: float) -> Optional[float]:
    x = float(x)
    return x if math.isfinite(x) else None


def _arr(a) -> Any:
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return _num(a)
    return [_arr(r) for r in a] if a.ndim > 1 else [_num(v) for v in a]


class FakeRigProcess:
    """The emulator and its sockets. :meth:`run` pumps until ``should_stop()``; :meth:`pump` is one
    iteration (receive, and step when a tick is due); :meth:`stats` the final statistics."""

    def __init__(self, settings: FakeRigSettings, *, clock: Callable[[], float] = time.monotonic,
                 environ: Optional[Mapping[str, str]] = None):
        self.settings = settings
        # the emulated cards check every command's HMAC like real ones: same key sources as the drivers
        key = motion_card_key(settings.motion_card_key_file, os.environ if environ is None else environ)
        self._clock = clock
        self.scenario = load_graph_scenario(settings.scenario, settings.rig)
        options = FakeRigOptions(obstacle_clock=settings.obstacle_clock,
                                 motion_threshold_m=settings.motion_threshold_m,
                                 joint_state_rate_hz=settings.joint_state_rate_hz,
                                 tension_rate_hz=settings.tension_rate_hz, object_rate_hz=settings.object_rate_hz,
                                 obstacle_rate_hz=settings.obstacle_rate_hz,
                                 servo_natural_frequency_radps=settings.servo_natural_frequency_radps,
                                 card_max_accel_radps2=settings.card_max_accel_radps2)
        period = 1.0 / settings.physics_rate_hz
        # the physics step: the tick in whole steps of at most 1 ms (the mujoco plant; issue 16)
        self.physics_step_s = period / math.ceil(period / 1e-3 - 1e-9)
        try:
            self.rig = FakeRig.from_scenario(self.scenario, np.random.default_rng(settings.seed), options=options,
                                             motion_card_key=key, plant=settings.plant,
                                             physics_step_s=self.physics_step_s)
        except ValueError as exc:
            raise DriverConfigError(f"parameter scenario: the fake rig cannot start {self.scenario.name!r} on rig "
                                    f"{self.scenario.rig.name!r}: {exc}") from None
        self.ports = UdpPorts(settings.udp_base_port)
        self.n = self.scenario.rig.n_robots
        self.cards: List[UdpEndpoint] = []
        self.sensor: Optional[UdpEndpoint] = None
        self.control: Optional[UdpEndpoint] = None
        self.fault_changes = 0
        self._log = None
        host = settings.device_host
        try:
            for k in range(1, self.n + 1):
                self.cards.append(self._bind(host, self.ports.motion_card(k)))
            self.sensor = self._bind(host, self.ports.sensor_source())
            self.control = self._bind(host, self.ports.fault_control())
        except BaseException:
            self.close()
            raise
        self.period_s = period
        self.contact_records = 0
        self.frames_sent = {k.value: 0 for k in DeviceKind}
        self.send_dropped = {k.value: 0 for k in DeviceKind}
        self.datagrams_received = 0
        self.replies_sent = 0
        self.steps = 0
        self.ticks = 0
        self.slipped_s = 0.0
        self.max_catch_up_steps = 0
        self.step_times_s: List[float] = []  # wall time of each emulator step (devices + plant)
        self.rtf_windows: List[float] = []  # emulator time / wall time over each RTF_WINDOW_S of wall time
        tmin, tmax = self.scenario.rig.tension_limits_n
        self.tension_limits_n = (float(tmin), float(tmax))
        self._tmin_per_cable = np.full(self.n, np.inf)
        self._tmax_per_cable = np.full(self.n, -np.inf)
        self.tension_undefined_steps = 0
        self._t0 = clock()
        self._t_sim = self._t0  # wall time up to which the emulator has been stepped
        self._window = (self._t0, 0.0)  # (wall, emulator time) at the start of the current RTF window
        self._next_tick = self._t0 + self.period_s
        self._next_log_s = 0.0
        self._last_logged_s = -math.inf
        self._record_tensions()
        if settings.log_path:
            try:
                self._log = open(settings.log_path, "w", buffering=1)
            except OSError as exc:
                self.close()
                raise DriverConfigError(f"--log: cannot write {settings.log_path}: {exc.strerror or exc}") from None
            self._write({"kind": "header", **self._header()})
            self._log_state()

    @staticmethod
    def _bind(host: str, port: int) -> UdpEndpoint:
        try:
            return UdpEndpoint((host, port))
        except OSError as exc:
            raise DriverConfigError(f"parameter udp_base_port: cannot bind {host}:{port}: "
                                    f"{exc.strerror or exc}") from None
        except TransportError as exc:
            raise DriverConfigError(f"parameter device_host: {exc}") from None

    # -- ground truth --
    def _header(self) -> Dict[str, Any]:
        sc, rig = self.scenario, self.scenario.rig
        plant = self.rig.plant
        if plant.name == "mujoco":
            from .mujoco_plant import mujoco_version
            version, step = mujoco_version(), plant.timestep_s
        else:
            version, step = None, self.period_s
        return {"scenario": sc.name, "rig": rig.name, "n_robots": self.n, "seed": self.settings.seed,
                "plant": plant.name, "plant_version": version, "physics_step_s": step,
                "cable_stiffness_n_per_m": rig.cable.stiffness_n_per_m,
                "cable_damping_ns_per_m": rig.cable.damping_ns_per_m,
                "udp_base_port": self.settings.udp_base_port, "obstacle_clock": self.settings.obstacle_clock,
                "motion_threshold_m": self.settings.motion_threshold_m,
                "tension_limits_n": list(self.tension_limits_n), "cable_length_m": rig.cable.length_m,
                "start_m": list(sc.start_m), "goal_m": list(sc.goal_m),
                "static_obstacles": [shape_to_dict(s) for s in sc.static_obstacles],
                "dynamic_obstacle_ids": [d.id for d in sc.dynamic_obstacles],
                "unix_time_s": time.time()}

    def _state_record(self) -> Dict[str, Any]:
        st = self.rig.state
        ids = [d.id for d in self.scenario.dynamic_obstacles]
        return {"kind": "state", "t_s": st.time_s, "unix_time_s": time.time(),
                "object_m": _arr(st.object_m), "object_velocity_mps": _arr(st.object_velocity_mps),
                "ends_m": _arr(st.ends_m), "joints_rad": _arr(st.joints_rad), "tensions_n": _arr(st.tensions_n),
                "taut": [bool(t) for t in st.taut], "physics_ok": bool(st.physics_ok),
                "obstacle_time_s": st.obstacle_time_s,
                "obstacles_m": {i: _arr(p) for i, p in zip(ids, st.obstacle_positions_m)},
                "object_quat_wxyz": _arr(st.object_quat_wxyz), **self._contacts(st)}

    def _contacts(self, st) -> Dict[str, Any]:
        """``contacts``: every part of the system inside an obstacle now (a plant that reports them)."""
        contacts = getattr(self.rig.plant, "contacts", None)
        if contacts is None:
            return {}
        sc = self.scenario
        ids = [f"static_{i}" for i in range(len(sc.static_obstacles))] + [d.id for d in sc.dynamic_obstacles]
        shapes = list(sc.static_obstacles) + [d.shape.moved_to(p) for d, p in zip(sc.dynamic_obstacles,
                                                                                   st.obstacle_positions_m)]
        found = contacts(ObstacleSet.from_shapes(shapes), ids) if shapes else []
        self.contact_records += bool(found)
        return {"contacts": found}

    def _write(self, record: Dict[str, Any]) -> None:
        if self._log is not None:
            self._log.write(json.dumps(record, allow_nan=False) + "\n")

    def _log_state(self) -> None:
        self._write(self._state_record())
        self._last_logged_s = self.rig.time_s
        self._next_log_s = self.rig.time_s + LOG_PERIOD_S

    def _record_tensions(self) -> None:
        ct = self.rig.tensions
        if not ct.defined:
            self.tension_undefined_steps += 1
            return
        t = ct.tensions_n
        self._tmin_per_cable = np.minimum(self._tmin_per_cable, t)
        self._tmax_per_cable = np.maximum(self._tmax_per_cable, t)

    # -- datagrams --
    def _send(self, of: OutgoingFrame) -> None:
        ep = self.cards[of.device.index] if of.device.kind == DeviceKind.MOTION_CARD else self.sensor
        if ep.send(of.data, (DRIVER_HOST, driver_port(self.ports, of.device))):
            self.frames_sent[of.device.kind.value] += 1
        else:
            self.send_dropped[of.device.kind.value] += 1

    def receive_commands(self, ready: Optional[Sequence[UdpEndpoint]] = None) -> int:
        """Hand every waiting datagram of the card sockets (those in ``ready``; default all) to the rig;
        replies go back to the sender."""
        n = 0
        for k, ep in enumerate(self.cards):
            if ready is not None and ep not in ready:
                continue
            for dg in ep.recv_many(256):
                n += 1
                for reply in self.rig.handle(dg.data, DeviceRef(DeviceKind.MOTION_CARD, k)):
                    if ep.send(reply.data, dg.source):
                        self.replies_sent += 1
                    else:
                        self.send_dropped[DeviceKind.MOTION_CARD.value] += 1
        self.datagrams_received += n
        return n

    def receive_faults(self) -> int:
        """Fault switches from the control port (base + 98): a JSON datagram ``{"faults": {field: value}}``
        (fields of :class:`mcss_drivers.fake.FaultSwitches`; ``{}`` clears every fault) replaces the
        active switches. The reply is ``{"ok": true, "faults": {...}}`` or ``{"ok": false, "error": "..."}``
        naming the field; each change is a ``fault`` record in the ground-truth log."""
        if self.control is None:
            return 0
        n = 0
        for dg in self.control.recv_many(16):
            n += 1
            try:
                faults = fault_switches_from_json(dg.data)
                self.rig.set_faults(faults)
            except ValueError as exc:
                reply = {"ok": False, "error": str(exc)}
            else:
                self.fault_changes += 1
                active = {k: v for k, v in dataclasses.asdict(faults).items()
                          if v != getattr(FaultSwitches(), k)}
                reply = {"ok": True, "faults": active}
                self._write({"kind": "fault", "t_s": self.rig.time_s, "unix_time_s": time.time(), "faults": active})
            self.control.send(json.dumps(reply).encode(), dg.source)
        return n

    def step(self, n_steps: int = 1) -> None:
        """Advance the emulator by ``n_steps`` fixed steps of 1/physics_rate_hz, then send the frames due
        (a device's missed emission slots are skipped, not burst)."""
        for _ in range(int(n_steps)):
            t = time.perf_counter()
            self.rig.advance(self.period_s)
            if len(self.step_times_s) < 1_000_000:
                self.step_times_s.append(time.perf_counter() - t)
            self.steps += 1
            self._record_tensions()
            if self._log is not None and self.rig.time_s >= self._next_log_s - 1e-9:
                self._log_state()
        self.ticks += 1
        self.rig.set_stamp_epoch(time.time_ns() - int(round(self.rig.time_s * 1e9)))  # stamps = wall time
        for of in self.rig.outgoing():
            self._send(of)

    def pump(self) -> None:
        """One tick, one wake-up: sleep until it is due (not watching the sockets), hand the datagrams
        that came meanwhile to the rig, step, send the frames. A command thus takes effect before the
        same step as when every arrival woke the process (the servo reads its target only in a step);
        only a HEARTBEAT reply leaves up to one tick later (see the module docstring for the costs)."""
        wait = self._next_tick - self._clock()
        if wait > 0.0:
            time.sleep(wait)
        socks = self.cards + [self.control]
        ready = select.select(socks, [], [], 0.0)[0]
        if ready:
            self.receive_commands(ready)
            if self.control in ready:
                self.receive_faults()
        now = self._clock()
        if now >= self._next_tick:
            n = int((now - self._t_sim) / self.period_s + 1e-9)
            cap = max(1, int(round(MAX_STEP_S / self.period_s)))
            if n > cap:
                self.slipped_s += (n - cap) * self.period_s
                self._t_sim += (n - cap) * self.period_s
                n = cap
            if n > 0:
                self.max_catch_up_steps = max(self.max_catch_up_steps, n)
                self.step(n)
                self._t_sim += n * self.period_s
            self._next_tick = self._t_sim + self.period_s
            w0, e0 = self._window
            if now - w0 >= RTF_WINDOW_S:
                self.rtf_windows.append((self.rig.time_s - e0) / (now - w0))
                self._window = (now, self.rig.time_s)

    def run(self, should_stop: Callable[[], bool]) -> None:
        end = self._t0 + self.settings.duration_s if self.settings.duration_s > 0.0 else math.inf
        while not should_stop() and self._clock() < end:
            self.pump()

    # -- results --
    def stats(self) -> Dict[str, Any]:
        """Final statistics: per card the out-of-limit commands it received (a driver never sends one),
        accepted commands and rejected frames; frames sent per device kind; the min and max physical
        tension over the run (overall and per cable) and whether any left [Tmin, Tmax] (a step without
        equilibrium, where no tension is defined, counts as leaving them)."""
        tmin_c, tmax_c = self._tmin_per_cable, self._tmax_per_cable
        have = np.isfinite(tmin_c)
        tmin = float(tmin_c[have].min()) if have.any() else None
        tmax = float(tmax_c[have].max()) if have.any() else None
        lo, hi = self.tension_limits_n
        left = self.tension_undefined_steps > 0 or (tmin is not None and (tmin < lo or tmax > hi))
        cards = [{"robot": k + 1, "out_of_limit_commands": c.out_of_limit_commands,
                  "commands_accepted": c.commands_accepted, "rejected": c.rejected,
                  "target_rad": _arr(c.target_rad), "sender": c.sender_stats}
                 for k, c in enumerate(self.rig.motion_cards)]
        return {"event": "final", "scenario": self.scenario.name, "rig": self.scenario.rig.name,
                "udp_base_port": self.settings.udp_base_port, "seed": self.settings.seed,
                "wall_s": self._clock() - self._t0, "rig_time_s": self.rig.time_s, "step_s": self.period_s,
                "steps": self.steps, "ticks": self.ticks, "max_catch_up_steps": self.max_catch_up_steps,
                "slipped_s": self.slipped_s,
                "cards": cards, "frames_sent": dict(self.frames_sent), "send_dropped": dict(self.send_dropped),
                "datagrams_received": self.datagrams_received, "replies_sent": self.replies_sent,
                "rig_rejected": self.rig.rejected, "tension_limits_n": list(self.tension_limits_n),
                "tension_min_n": tmin, "tension_max_n": tmax,
                "tension_min_per_cable_n": _arr(np.where(have, tmin_c, np.nan)),
                "tension_max_per_cable_n": _arr(np.where(have, tmax_c, np.nan)),
                "tension_undefined_steps": self.tension_undefined_steps, "tension_left_limits": bool(left),
                "plant": self.rig.plant.name, "contact_records": self.contact_records,
                "realtime": self.realtime_stats(),
                "obstacle_clock": self.settings.obstacle_clock, "motion_started_s": self.rig.motion_started_s,
                "obstacle_time_s": self.rig.obstacle_time_s}

    def realtime_stats(self) -> Dict[str, Any]:
        """The emulator against the wall clock: the real-time factor (emulator time / wall time) of every
        full :data:`RTF_WINDOW_S` window of the run and its minimum (1.0 = on time; a window with slip is
        below), and the wall time of one emulator step (all devices and the plant's ``period_s`` of
        physics) as percentiles, ms."""
        st = np.asarray(self.step_times_s) * 1e3
        pct = {f"p{q}": float(np.percentile(st, q)) for q in (50, 90, 99)} if st.size else {}
        return {"window_s": RTF_WINDOW_S, "rtf_windows": [round(r, 5) for r in self.rtf_windows],
                "rtf_min": min(self.rtf_windows) if self.rtf_windows else None,
                "step_ms": {**pct, "max": float(st.max()) if st.size else None, "mean": float(st.mean()) if st.size else None,
                            "n": int(st.size)}}

    def finish(self) -> Dict[str, Any]:
        """Stats, written as the log's final record; closes the log and the sockets."""
        s = self.stats()
        if self._log is not None:
            if self.rig.time_s > self._last_logged_s:
                self._log_state()  # the state at the end
            self._write({"kind": "final", **s})
        self.close()
        return s

    def close(self) -> None:
        for ep in self.cards:
            ep.close()
        if self.sensor is not None:
            self.sensor.close()
        if self.control is not None:
            self.control.close()
        if self._log is not None:
            self._log.close()
            self._log = None


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        settings = parse_args(args)
        proc = FakeRigProcess(settings)
    except DriverConfigError as exc:
        print(f"fake_rig: {exc}", file=sys.stderr, flush=True)
        return 2
    stop = {"flag": False}

    def _on_signal(signum, frame):  # noqa: ARG001
        stop["flag"] = True

    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        print(f"fake_rig: ready scenario={proc.scenario.name} robots={proc.n} "
              f"udp_base_port={settings.udp_base_port}", flush=True)
        proc.run(lambda: stop["flag"])
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        stats = proc.finish()
    print(json.dumps(stats, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
