"""The physics plant of the emulator: the rig as a MuJoCo model (issue 16; spec §15.2, §15.4). Pure: numpy,
mujoco and mcss_core only, no ROS import.

Model (built from the rig, :func:`model_xml`):

* **Arms**: per robot a base body at O_k, joint 1 a hinge about z at the base, a column a1, joints 2 and
  3 hinges about −y (positive angles lift the end, as ``mcss_core.kinematics``), links along the local
  x axis, the end site at the tip: the joint angles map to the ends exactly as the FK of spec §2.1.
  Each joint has a large armature J (rotor inertia) so that the cables' pull, T_max (a2 + a3) at most,
  moves it by less than :data:`LOAD_ERROR_RAD` against the servo's stiffness; the links themselves are
  light and gravity-compensated. The servo is a position actuator with kp = J ω_n² and kv = 2 ζ ω_n J
  (so the joint follows q̈ = ω_n²(q* − q) − 2ζω_n q̇, the card model of
  :mod:`mcss_drivers.fake.motion_card`), its force limited to ±J a_max (the card's acceleration limit)
  and its control range the joint limits. The speed limit acts on the control: at each device tick the
  set point is the target, but no further from the joint than 2ζ v_lim / ω_n, the servo's lag at the
  speed v_lim, so the joint's speed settles at v_lim and never beyond it. The fast loop (1 ms steps)
  runs inside MuJoCo; Python touches the model once per device tick (:meth:`MujocoPlant.advance_servos`).
* **Cables**: per robot a spatial tendon from the end site to the payload's attachment site with an
  upper length limit L: the limit constraint is the cable, so it pulls only when stretched beyond L
  and a slack cable carries nothing (no passive tendon stiffness or damping exists). The cable's
  stiffness K and damping C (rig fields ``cable.stiffness_n_per_m``, ``cable.damping_ns_per_m``) map
  onto the limit's direct solref (−d K/m_c, −C/m_c), m_c = m / n the payload's share per cable, and a
  constant solimp d = :data:`SOLIMP_D`: the limit then obeys r̈ = −(K/m_c) r − (C/m_c) ṙ, the axial mode
  of a physical cable holding its share of the payload, while its static stretch is (1 − d) times the
  physical one (MuJoCo's soft constraint; measured in the tests, micrometres). The cable's force is
  the limit's constraint force (``tendonlimitfrc``), never negative; the plant reports it averaged
  over the device tick (a load cell's sample window), not its value at one step.
* **Payload**: a free body with the rig's mass and principal inertia (``ObjectConfig.inertia_kgm2``: the
  solid shape's, or the rig file's override), the attachment site at the lumped attachment offset B'
  (spec §1.2); gravity (0, 0, −g). Its geom has no contacts.
* **Obstacles**: static ones as fixed geoms, moving ones as mocap bodies set at every tick to the
  positions the rig gives (:meth:`MujocoPlant.set_obstacle_positions`). None has contacts: obstacles do
  not push the payload; :meth:`MujocoPlant.contacts` reports every part of the system inside one.

Start: the arms at the initial joints, the payload at rest where the quasi-static plant hangs it
(:func:`mcss_drivers.fake.quasi_static.hanging_point`), upright; then :data:`SETTLE_S` of simulation
with the arms held so that the cables take their stretch, and every velocity zeroed.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

from mcss_core import kinematics as kin
from mcss_core import validation as val
from mcss_core.collision import SystemGeometry, system_clearances
from mcss_core.config import RigConfig
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Shape, Sphere

from .plant import CableTensions, PlantState, frozen_array
from .quasi_static import hanging_point

try:  # the plant is optional for the pure modules; its absence is an error only when one is built
    import mujoco
except ImportError as _exc:  # pragma: no cover - mujoco is a pinned dependency
    mujoco = None
    _IMPORT_ERROR = _exc
else:
    _IMPORT_ERROR = None

__all__ = ["MujocoPlant", "model_xml", "PLANT_NAME", "TIMESTEP_S", "SOLIMP_D", "LOAD_ERROR_RAD", "SETTLE_S",
           "mujoco_version"]

PLANT_NAME = "mujoco"
TIMESTEP_S = 1e-3  # s; physics step (issue 16: <= 1 ms)
SOLIMP_D = 0.9  # constant impedance of the cable limits: static stretch (1 - d) x the physical one. Measured
#   (translation of the paper_sim formation at 0.5 m/s², the ends exact): tension error 0.5 % at d = 0.9 and
#   0.95, 10 % at 0.97-0.99 (the limit then leaves the cable slack for single steps at speed)
LOAD_ERROR_RAD = 1e-5  # rad; joint deflection under T_max (a2 + a3) against the servo stiffness
SETTLE_S = 3.0  # s; simulated at start (the arms take the load: their servo settles in ~2 s), then every velocity zeroed
SOLVER_TOLERANCE = 1e-12  # Newton: the default 1e-8 is relative to a cost dominated by the arms' armature and
#                           stopped early enough to pump energy into the swing (+30 % in 20 s, measured)
MAX_CABLE_DAMPING_PER_STEP = 1.0  # (C / m_c) dt at most: more damping is refused (see model_xml)
MAX_CABLE_MODE_RAD_PER_STEP = 0.3  # sqrt(K / m_c) dt at most: a stiffer cable is refused (see model_xml)
LINK_MASS_KG = 1e-3  # the arm links' own mass (gravity-compensated; the armature carries the inertia)


def mujoco_version() -> str:
    _require()
    return str(mujoco.__version__)


def _require() -> None:
    if mujoco is None:
        raise RuntimeError(f"the MuJoCo plant needs the mujoco package ({_IMPORT_ERROR})")


def _f(x: float) -> str:
    return repr(float(x))


def _v(a) -> str:
    return " ".join(_f(x) for x in np.asarray(a, dtype=float).ravel())


def _shape_geom(shape: Shape, name: str, local: bool) -> str:
    """A MuJoCo geom for an obstacle shape: at its place (``local`` False) or about its mocap body's
    origin, which is the shape's reference point (``local`` True)."""
    ref = np.asarray(shape.reference_point_m, dtype=float)
    if isinstance(shape, Sphere):
        c = np.asarray(shape.center_m, dtype=float)
        body = f'type="sphere" size="{_f(shape.radius_m)}"'
    elif isinstance(shape, Cylinder):
        c = np.asarray(shape.base_center_m, dtype=float) + np.array([0.0, 0.0, 0.5 * shape.height_m])
        body = f'type="cylinder" size="{_f(shape.radius_m)} {_f(0.5 * shape.height_m)}"'
    elif isinstance(shape, Cuboid):
        c = np.asarray(shape.center_m, dtype=float)
        body = f'type="box" size="{_v(0.5 * np.asarray(shape.size_m, dtype=float))}"'
    else:  # pragma: no cover - the scenario loader admits these three only
        raise ValueError(f"obstacle {name}: unsupported shape {type(shape).__name__}")
    pos = c - ref if local else c
    return (f'<geom name="{name}" {body} pos="{_v(pos)}" contype="0" conaffinity="0" group="3" '
            f'rgba="0.8 0.3 0.3 0.4"/>')


def model_xml(rig: RigConfig, *, natural_frequency_radps: float, damping_ratio: float, max_accel_radps2: float,
              timestep_s: float = TIMESTEP_S, cable_stiffness_n_per_m: Optional[float] = None,
              cable_damping_ns_per_m: Optional[float] = None, static_obstacles: Sequence[Shape] = (),
              dynamic_shapes: Sequence[Shape] = ()) -> str:
    """The MJCF of the rig (see the module docstring). ``cable_*`` override the rig's cable stiffness and
    damping (the plant's tests set the damping to 0; a rig file refuses that)."""
    if not isinstance(rig, RigConfig):
        raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
    w = val.positive(natural_frequency_radps, "natural_frequency_radps")
    z = val.positive(damping_ratio, "damping_ratio")
    a_max = val.positive(max_accel_radps2, "max_accel_radps2")
    dt = val.positive(timestep_s, "timestep_s")
    if dt > 1e-3 + 1e-12:
        raise ValueError(f"timestep_s: the physics step must be <= 1 ms, got {dt!r}")
    K = rig.cable.stiffness_n_per_m if cable_stiffness_n_per_m is None else val.positive(
        cable_stiffness_n_per_m, "cable_stiffness_n_per_m")
    C = rig.cable.damping_ns_per_m if cable_damping_ns_per_m is None else val.non_negative(
        cable_damping_ns_per_m, "cable_damping_ns_per_m")
    obj = rig.object
    n = rig.n_robots
    offs = obj.attachment_offsets_m(n)
    if not np.allclose(offs, offs[0]):
        raise ValueError("rig.object.attachment: the plant supports the lumped attachment only")
    m_c = obj.mass_kg / n
    # the limit's own mode r'' = -(K/m_c) r must be resolved by the step (explicit in MuJoCo's solver)
    k_max = (MAX_CABLE_MODE_RAD_PER_STEP / dt) ** 2 * m_c
    if K > k_max:
        raise ValueError(f"cable.stiffness_n_per_m: {K!r} N/m makes the cable's axial mode too fast for a "
                         f"{dt * 1e3:g} ms physics step; at most {k_max:.4g} N/m for this payload "
                         f"(omega dt <= {MAX_CABLE_MODE_RAD_PER_STEP})")
    c_max = MAX_CABLE_DAMPING_PER_STEP * m_c / dt  # the damping term is explicit too (lab, 1500 N s/m: diverged)
    if C > c_max:
        raise ValueError(f"cable.damping_ns_per_m: {C!r} N s/m is too much damping for a {dt * 1e3:g} ms physics "
                         f"step; at most {c_max:.4g} N s/m for this payload")
    solref = f"{_f(-SOLIMP_D * K / m_c)} {_f(-C / m_c)}"
    solimp = f"{_f(SOLIMP_D)} {_f(SOLIMP_D)} 0.001 0.5 2"
    tmax = rig.tension_limits_n[1]
    L = rig.cable.length_m
    inertia = obj.inertia_kgm2
    parts: List[str] = [
        f'<mujoco model="mcss_{rig.name}">',
        '<compiler angle="radian" autolimits="true"/>',
        f'<option timestep="{_f(dt)}" gravity="0 0 {_f(-rig.gravity_mps2)}" integrator="Euler" solver="Newton" '
        f'tolerance="{SOLVER_TOLERANCE!r}" iterations="50" '
        f'cone="pyramidal" jacobian="dense"><flag contact="disable"/></option>',
        '<worldbody>',
    ]
    actuators: List[str] = []
    for k, robot in enumerate(rig.robots):
        a1, a2, a3 = robot.links_m
        lim = robot.joint_limits_rad
        J = tmax * (a2 + a3) / (w * w * LOAD_ERROR_RAD)  # the cables move a joint <= LOAD_ERROR_RAD
        kp, kv, frc = J * w * w, 2.0 * z * w * J, J * a_max
        rad = 0.02 * (a2 + a3)

        def joint(j: int, axis: str) -> str:
            return (f'<joint name="r{k}_j{j + 1}" type="hinge" axis="{axis}" range="{_f(lim[j][0])} {_f(lim[j][1])}" '
                    f'armature="{_f(J)}" damping="0" frictionloss="0"/>')

        def geom(length: float, axis: str) -> str:
            return (f'<geom type="capsule" fromto="0 0 0 {axis}" size="{_f(rad)}" mass="{_f(LINK_MASS_KG)}" '
                    f'contype="0" conaffinity="0" rgba="0.5 0.5 0.6 1"/>')

        parts += [
            f'<body name="r{k}_base" pos="{_v(robot.base_m)}" gravcomp="1">', joint(0, "0 0 1"),
            geom(a1, f"0 0 {_f(a1)}"),
            f'<body name="r{k}_upper" pos="0 0 {_f(a1)}" gravcomp="1">', joint(1, "0 -1 0"),
            geom(a2, f"{_f(a2)} 0 0"),
            f'<body name="r{k}_fore" pos="{_f(a2)} 0 0" gravcomp="1">', joint(2, "0 -1 0"),
            geom(a3, f"{_f(a3)} 0 0"),
            f'<site name="r{k}_end" pos="{_f(a3)} 0 0" size="{_f(rig.robot_end_radius_m)}"/>',
            '</body></body></body>',
        ]
        for j in range(3):
            actuators.append(
                f'<general name="r{k}_servo{j + 1}" joint="r{k}_j{j + 1}" gainprm="{_f(kp)}" '
                f'biastype="affine" biasprm="0 {_f(-kp)} {_f(-kv)}" ctrlrange="{_f(lim[j][0])} {_f(lim[j][1])}" '
                f'forcerange="{_f(-frc)} {_f(frc)}"/>')
    if obj.shape == "cylinder":
        pgeom = f'type="cylinder" size="{_f(obj.radius_m)} {_f(0.5 * obj.height_m)}"'
    else:
        pgeom = f'type="sphere" size="{_f(obj.radius_m)}"'
    parts += [
        '<body name="payload" pos="0 0 0">',
        '<freejoint name="payload"/>',
        f'<inertial pos="0 0 0" mass="{_f(obj.mass_kg)}" diaginertia="{_v(inertia)}"/>',
        f'<geom name="payload" {pgeom} contype="0" conaffinity="0" mass="0" rgba="0.2 0.6 0.9 1"/>',
        f'<site name="attach" pos="{_v(offs[0])}" size="{_f(rig.cable.radius_m)}"/>',
        '</body>',
    ]
    for i, s in enumerate(static_obstacles):
        parts.append(_shape_geom(s, f"static{i}", local=False))
    for i, s in enumerate(dynamic_shapes):
        parts += [f'<body name="dyn{i}" mocap="true" pos="{_v(s.reference_point_m)}">',
                  _shape_geom(s, f"dyn{i}", local=True), '</body>']
    parts.append('</worldbody>')
    parts.append('<tendon>')
    for k in range(n):
        parts.append(f'<spatial name="cable{k}" limited="true" range="0 {_f(L)}" width="{_f(rig.cable.radius_m)}" '
                     f'solreflimit="{solref}" solimplimit="{solimp}" stiffness="0" damping="0">'
                     f'<site site="r{k}_end"/><site site="attach"/></spatial>')
    parts.append('</tendon>')
    parts.append('<actuator>' + "".join(actuators) + '</actuator>')
    parts.append('<sensor>' + "".join(f'<tendonlimitfrc name="cable{k}_force" tendon="cable{k}"/>' for k in range(n))
                 + '</sensor>')
    parts.append('</mujoco>')
    return "\n".join(parts)


class MujocoPlant:
    """The rig in MuJoCo (see the module docstring); the emulator's physics when the fake rig's
    ``plant`` is 'mujoco'.

    Servo-driven (``drives_joints`` True): :meth:`advance_servos` takes the cards' joint targets and speed
    limits and integrates ``dt`` of physics; the cards then report the joints the plant gives. The
    :class:`~mcss_drivers.fake.plant.Plant` method :meth:`advance` (joints given) is refused: the arms'
    motion is the plant's.
    """

    drives_joints = True
    name = PLANT_NAME

    def __init__(self, rig: RigConfig, initial_joints_rad, *, natural_frequency_radps: float = 4.0,
                 damping_ratio: float = 1.0, max_accel_radps2: Optional[float] = 1.0, timestep_s: float = TIMESTEP_S,
                 cable_stiffness_n_per_m: Optional[float] = None, cable_damping_ns_per_m: Optional[float] = None,
                 static_obstacles: Sequence[Shape] = (), dynamic_shapes: Sequence[Shape] = (),
                 settle_s: float = SETTLE_S):
        _require()
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
        self.rig = rig
        n = self.n_cables = rig.n_robots
        q0 = val.array(initial_joints_rad, "initial_joints_rad", (n, 3))
        lim = rig.joint_limits_rad
        if np.any(q0 < lim[..., 0]) or np.any(q0 > lim[..., 1]):
            raise ValueError("initial_joints_rad: a joint is outside its limits")
        self.natural_frequency_radps = val.positive(natural_frequency_radps, "natural_frequency_radps")
        self.damping_ratio = val.positive(damping_ratio, "damping_ratio")
        # no acceleration limit (None) = a force range no load reaches
        a_max = 1e6 if max_accel_radps2 is None else val.positive(max_accel_radps2, "max_accel_radps2")
        self._static_shapes = tuple(static_obstacles)
        self._dynamic_shapes = tuple(dynamic_shapes)
        self.xml = model_xml(rig, natural_frequency_radps=self.natural_frequency_radps,
                             damping_ratio=self.damping_ratio, max_accel_radps2=a_max, timestep_s=timestep_s,
                             cable_stiffness_n_per_m=cable_stiffness_n_per_m,
                             cable_damping_ns_per_m=cable_damping_ns_per_m, static_obstacles=self._static_shapes,
                             dynamic_shapes=self._dynamic_shapes)
        self.model = m = mujoco.MjModel.from_xml_string(self.xml)
        self.data = d = mujoco.MjData(m)
        self.timestep_s = float(m.opt.timestep)
        self.cable_length_m = float(rig.cable.length_m)
        self._lag_per_speed_s = 2.0 * self.damping_ratio / self.natural_frequency_radps
        jn = [[f"r{k}_j{j + 1}" for j in range(3)] for k in range(n)]
        self._qadr = np.array([[m.joint(x).qposadr[0] for x in row] for row in jn])
        self._vadr = np.array([[m.joint(x).dofadr[0] for x in row] for row in jn])
        self._act = np.array([[m.actuator(f"r{k}_servo{j + 1}").id for j in range(3)] for k in range(n)])
        self._lo, self._hi = lim[..., 0], lim[..., 1]
        pj = m.joint("payload")
        self._pq, self._pv = int(pj.qposadr[0]), int(pj.dofadr[0])
        self._body = m.body("payload").id
        self._attach = m.site("attach").id
        self._ends = np.array([m.site(f"r{k}_end").id for k in range(n)])
        self._cables = np.array([m.tendon(f"cable{k}").id for k in range(n)])
        self._force_adr = np.array([m.sensor(f"cable{k}_force").adr[0] for k in range(n)])
        if not np.array_equal(self._force_adr, self._force_adr[0] + np.arange(n)):  # pragma: no cover
            raise RuntimeError("the cable force sensors are not contiguous")
        self._force_slice = (int(self._force_adr[0]), int(self._force_adr[0]) + n)
        self._mocap = np.array([m.body(f"dyn{i}").mocapid[0] for i in range(len(self._dynamic_shapes))], dtype=int)
        self.extension_m = np.zeros(n)
        # start: the arms at q0, the payload hanging at rest, just taut; settle the cables' stretch
        d.qpos[self._qadr.ravel()] = q0.ravel()
        mujoco.mj_kinematics(m, d)
        ends = d.site_xpos[self._ends].copy()
        hp = hanging_point(ends, self.cable_length_m)
        if not hp.ok:
            raise ValueError("initial_joints_rad: the robot ends admit no hanging point of the payload "
                             "(ends too far apart for the cables)")
        self._offset = np.asarray(rig.object.attachment_offsets_m(n)[0], dtype=float)
        d.qpos[self._pq:self._pq + 3] = hp.attachment_m - self._offset
        d.qpos[self._pq + 3:self._pq + 7] = (1.0, 0.0, 0.0, 0.0)
        d.ctrl[self._act.ravel()] = q0.ravel()
        self._targets = q0.copy()
        settle = int(round(val.non_negative(settle_s, "settle_s") / self.timestep_s))
        for _ in range(settle):
            mujoco.mj_step(m, d)
        # the arms' deflection under the load moved the ends, and with them swung the payload a little:
        # hang it upright straight below the settled attachment point, at rest, and let the cables take
        # their stretch again (a short settle that excites no swing)
        mujoco.mj_kinematics(m, d)
        d.qpos[self._pq:self._pq + 3] = d.site_xpos[self._attach] - self._offset - (
            d.qpos[self._pq:self._pq + 3] - d.xpos[self._body])
        d.qpos[self._pq + 3:self._pq + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[:] = 0.0
        for _ in range(min(settle, int(round(0.2 / self.timestep_s)))):
            mujoco.mj_step(m, d)
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.time = 0.0
        mujoco.mj_forward(m, d)
        self._check("start")
        self._force = d.sensordata[self._force_adr].copy()
        #: per cable, the least force at any physics step of the last advance (N; slack: 0)
        self.force_min_n = self._force.copy()
        self._prev_velocity = d.qvel[self._pv:self._pv + 3].copy()
        self.steps = 0
        self._state = self._make_state(np.zeros(3))

    # -- inputs --
    def set_cable_extensions(self, extension_m) -> None:
        """Lengthen cable k by ``extension_m[k]`` >= 0 (the fault switch that slackens one cable)."""
        e = val.array(extension_m, "extension_m", (self.n_cables,))
        if np.any(e < 0.0):
            raise ValueError("extension_m: a cable can only be lengthened (>= 0)")
        self.extension_m = e.copy()
        self.model.tendon_range[self._cables, 1] = self.cable_length_m + e

    def set_obstacle_positions(self, positions_m) -> None:
        """The moving obstacles' reference points (m, 3) now (their mocap bodies)."""
        if len(self._mocap) == 0:
            return
        p = val.array(positions_m, "positions_m", (len(self._mocap), 3))
        self.data.mocap_pos[self._mocap] = p

    # -- stepping --
    def advance(self, joints_rad, dt_s: float) -> PlantState:  # the Plant protocol (joints given)
        raise ValueError("the MuJoCo plant drives the joints itself: use advance_servos(targets, speeds, dt)")

    def advance_servos(self, targets_rad, speed_limits_radps, dt_s: float) -> PlantState:
        """``dt_s`` of physics (a whole number of steps, at least one) with the servos tracking
        ``targets_rad`` (n, 3) within the joint limits at no more than ``speed_limits_radps`` (n, 3); the
        cable forces of the returned state are their means over the interval."""
        m, d = self.model, self.data
        dt = float(dt_s)
        tgt, vlim = np.asarray(targets_rad, dtype=float), np.asarray(speed_limits_radps, dtype=float)
        shape = (self.n_cables, 3)
        if tgt.shape != shape or vlim.shape != shape or not dt > 0.0:  # the fake rig's own arrays: cheap checks
            raise ValueError(f"targets_rad, speed_limits_radps: expected shape {shape} and dt_s > 0, got "
                             f"{tgt.shape}, {vlim.shape}, {dt_s!r}")
        if not (vlim > 0.0).all() or not np.isfinite(tgt).all():
            raise ValueError("speed_limits_radps: must be positive; targets_rad: must be finite")
        tgt = np.clip(tgt, self._lo, self._hi)
        q = d.qpos[self._qadr]
        reach = self._lag_per_speed_s * vlim
        d.ctrl[self._act] = np.clip(q + np.clip(tgt - q, -reach, reach), self._lo, self._hi)
        self._targets = tgt
        n_steps = max(1, int(round(dt / self.timestep_s)))
        force = np.zeros(self.n_cables)
        fmin = np.full(self.n_cables, np.inf)
        a, b = self._force_slice
        sensor = d.sensordata
        step = mujoco.mj_step
        for _ in range(n_steps):
            step(m, d)
            np.add(force, sensor[a:b], out=force)
            np.minimum(fmin, sensor[a:b], out=fmin)
        self.steps += n_steps
        self._check("step")
        self._force = force / n_steps
        self.force_min_n = fmin
        v = d.qvel[self._pv:self._pv + 3].copy()
        acc = (v - self._prev_velocity) / (n_steps * self.timestep_s)
        self._prev_velocity = v
        self._state = self._make_state(acc)
        return self._state

    def advance_prescribed(self, joints_rad, joint_velocities_radps, joint_accelerations_radps2) -> PlantState:
        """One physics step per row of ``joints_rad`` (N, n, 3) with the arms moved exactly along it: at
        the start of step i the arm joints are set to ``joints_rad[i]`` moving at
        ``joint_velocities_radps[i]``, and the servos' set points are those that give the joints
        ``joint_accelerations_radps2[i]`` (force limits lifted), so MuJoCo's own integration of the arms
        stays on the motion and the cables see no jump between the steps. The ends then follow the motion
        exactly, not through the servos (the plant's tests, ``mcss replay --ideal-ends``); the cable
        forces are the means over the N steps."""
        m, d = self.model, self.data
        n = self.n_cables
        q = val.array(joints_rad, "joints_rad", (None, n, 3))
        qd = val.array(joint_velocities_radps, "joint_velocities_radps", (len(q), n, 3))
        qdd = val.array(joint_accelerations_radps2, "joint_accelerations_radps2", (len(q), n, 3))
        if len(q) == 0:
            raise ValueError("joints_rad: at least one step")
        qa, va, act = self._qadr.ravel(), self._vadr.ravel(), self._act.ravel()
        h = self.timestep_s
        w2 = self.natural_frequency_radps ** 2
        two_zw = 2.0 * self.damping_ratio * self.natural_frequency_radps
        limited = m.actuator_forcelimited.copy()
        ctrl_limited = m.actuator_ctrllimited.copy()
        m.actuator_forcelimited[act] = 0
        m.actuator_ctrllimited[act] = 0
        force = np.zeros(n)
        fmin = np.full(n, np.inf)
        try:
            for i in range(len(q)):
                # semi-implicit Euler: q' = q + h (v + h a); with v = qd - h a / 2 it lands on the motion's
                # q + h qd + h² a / 2 (a jump of h² a / 2 otherwise: micrometres at the ends, newtons in a cable)
                v = qd[i] - 0.5 * h * qdd[i]
                d.qpos[qa] = q[i].ravel()
                d.qvel[va] = v.ravel()
                d.ctrl[act] = (q[i] + (qdd[i] + two_zw * v) / w2).ravel()
                mujoco.mj_step(m, d)
                force += d.sensordata[self._force_adr]
                np.minimum(fmin, d.sensordata[self._force_adr], out=fmin)
        finally:
            m.actuator_forcelimited[:] = limited
            m.actuator_ctrllimited[:] = ctrl_limited
        self.steps += len(q)
        self._check("step")
        self._force = force / len(q)
        self.force_min_n = fmin
        v = d.qvel[self._pv:self._pv + 3].copy()
        acc = (v - self._prev_velocity) / (len(q) * self.timestep_s)
        self._prev_velocity = v
        self._state = self._make_state(acc)
        return self._state

    def _check(self, when: str) -> None:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise RuntimeError(f"MuJoCo plant diverged at {when} (t = {d.time:.3f} s)")

    # -- outputs --
    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def joints_rad(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    @property
    def joint_velocities_radps(self) -> np.ndarray:
        return self.data.qvel[self._vadr].copy()

    @property
    def object_quat_wxyz(self) -> np.ndarray:
        return self.data.xquat[self._body].copy()

    @property
    def cable_lengths_m(self) -> np.ndarray:
        return self.data.ten_length[self._cables].copy()

    @property
    def state(self) -> PlantState:
        return self._state

    def _make_state(self, acc: np.ndarray) -> PlantState:
        d = self.data
        f = self._force
        lengths = d.ten_length[self._cables]
        taut = (f > 0.0) | (lengths >= self.cable_length_m + self.extension_m)
        ct = CableTensions(frozen_array(f), frozen_array(taut, bool), True, "ok")
        return PlantState(ends_m=frozen_array(d.site_xpos[self._ends]), attachment_m=frozen_array(d.site_xpos[self._attach]),
                          object_m=frozen_array(d.xpos[self._body]),
                          object_velocity_mps=frozen_array(d.qvel[self._pv:self._pv + 3]),
                          object_accel_mps2=frozen_array(acc), tensions=ct, object_ok=True,
                          object_quat_wxyz=frozen_array(d.xquat[self._body]),
                          joints_rad=frozen_array(d.qpos[self._qadr]),
                          joint_velocities_radps=frozen_array(d.qvel[self._vadr]))

    def swing_energy_j(self) -> float:
        """The payload's swing energy now: its kinetic energy (translation + rotation) plus the potential
        energy of its centre's height below the attachment point, m g (d + (c − A)_z), zero at rest
        (hanging straight down, d = ‖B'‖). The height of the attachment itself (the cables' micrometre
        stretch, whose elastic energy the model does not expose) is left out, so this is the pendulum's
        energy, not the cables'."""
        m, d = self.model, self.data
        mass = float(m.body_mass[self._body])
        v = d.qvel[self._pv:self._pv + 3]
        w = d.qvel[self._pv + 3:self._pv + 6]  # body frame
        kin_e = 0.5 * mass * float(v @ v) + 0.5 * float(w @ (m.body_inertia[self._body] * w))
        drop = float(d.xpos[self._body][2] - d.site_xpos[self._attach][2])
        return kin_e + mass * self.rig.gravity_mps2 * (float(np.linalg.norm(self._offset)) + drop)

    def contacts(self, obstacles: ObstacleSet, ids: Sequence[str]) -> List[Dict[str, object]]:
        """Every part of the system inside an obstacle now: the payload (its shape at its pose, MuJoCo's
        geometry), each cable (the segment end → attachment, radius r_c) and each robot end (radius
        r_e), against ``obstacles`` (an unbatched set, ``ids`` their names). Each item: part, obstacle,
        depth_m (> 0)."""
        out: List[Dict[str, object]] = []
        if obstacles.n_obstacles == 0:
            return out
        st = self._state
        geo = SystemGeometry.from_rig(self.rig)
        geo = SystemGeometry(object_shape=geo.object_shape, object_radius_m=geo.object_radius_m,
                             object_height_m=geo.object_height_m, cable_radius_m=geo.cable_radius_m,
                             robot_end_radius_m=geo.robot_end_radius_m, safety_margin_m=0.0)
        n = self.n_cables
        res = system_clearances(np.asarray(st.object_m)[None], np.asarray(st.ends_m)[None],
                                np.tile(np.asarray(st.attachment_m), (n, 1))[None], obstacles, geo)
        for k in range(n):
            if res.cable_clearance_m[0, k] < 0.0:
                out.append({"part": f"cable_{k + 1}", "obstacle": ids[int(res.cable_nearest[0, k])],
                            "depth_m": float(-res.cable_clearance_m[0, k])})
            if res.end_clearance_m[0, k] < 0.0:
                out.append({"part": f"end_{k + 1}", "obstacle": ids[int(res.end_nearest[0, k])],
                            "depth_m": float(-res.end_clearance_m[0, k])})
        # the payload at its real pose: MuJoCo's distance between the payload geom and each obstacle geom
        m, d = self.model, self.data
        names = [f"static{i}" for i in range(len(self._static_shapes))] + \
                [f"dyn{i}" for i in range(len(self._dynamic_shapes))]
        if len(names) == len(ids):
            mujoco.mj_kinematics(m, d)
            pg = m.geom("payload").id
            for name, oid in zip(names, ids):
                dist = mujoco.mj_geomDistance(m, d, pg, m.geom(name).id, 1.0, None)
                if dist < 0.0:
                    out.append({"part": "payload", "obstacle": oid, "depth_m": float(-dist)})
        elif res.object_clearance_m[0] < 0.0:  # obstacles other than the model's: the upright payload
            out.append({"part": "payload", "obstacle": ids[int(res.object_nearest[0])],
                        "depth_m": float(-res.object_clearance_m[0])})
        return out
