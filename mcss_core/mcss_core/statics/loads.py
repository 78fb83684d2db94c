"""What every statics solver starts from (spec §1.1, §2.3–§2.4): the load vector, the Z-Y-X rotation,
the Eq. 3 cable directions and the checked inputs (payload points, tension limits).

Sign convention (spec §2.4): the cable forces on the object are Σ T_k u_k with u_k the unit vector from the
attachment B_k toward the robot end P_k; Newton gives Σ T_k u_k + m g = m v̇, so the force rows read

    U T = m (v̇ − g),   g = [0, 0, −g],  U = [u_1 … u_n]  (3 × n)
"""
from __future__ import annotations

import numpy as np

from .. import validation

__all__ = ["DEFAULT_GRAVITY_MPS2", "as_points", "tension_limits", "load_vector", "rotation_zyx",
           "cable_directions", "lumped_attachment", "cylinder_inertia"]

DEFAULT_GRAVITY_MPS2 = 9.81


def as_points(position_m, name="position_m"):
    """``position_m`` as a finite float array of shape (..., 3)."""
    H = validation.array(position_m, name)
    if H.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected shape (..., 3), got {H.shape}")
    return H


def tension_limits(tension_limits_n):
    """(T_min, T_max) as floats with 0 < T_min < T_max."""
    t = validation.array(tension_limits_n, "tension_limits_n", (2,))
    tmin, tmax = float(t[0]), float(t[1])
    if not (0.0 < tmin < tmax):
        raise ValueError(f"tension_limits_n: need 0 < T_min < T_max, got ({tmin}, {tmax})")
    return tmin, tmax


def load_vector(mass_kg: float, accel_mps2=None, gravity_mps2: float = DEFAULT_GRAVITY_MPS2,
                batch_shape=()) -> np.ndarray:
    """f = m (v̇ − g) with g = [0, 0, −gravity] (spec §2.4, top block of Eq. 6); shape batch + (3,)."""
    m = validation.positive(mass_kg, "mass_kg")
    g = validation.positive(gravity_mps2, "gravity_mps2")
    a = np.zeros(3) if accel_mps2 is None else validation.array(accel_mps2, "accel_mps2")
    if a.shape[-1:] != (3,):
        raise ValueError(f"accel_mps2: expected shape (..., 3), got {a.shape}")
    f = m * (a + np.array([0.0, 0.0, g]))
    return np.broadcast_to(f, np.broadcast_shapes(f.shape, tuple(batch_shape) + (3,)))


def rotation_zyx(euler_rad) -> np.ndarray:
    """R = Rz(α3) Ry(α2) Rx(α1) for euler (..., 3) = (α1, α2, α3) (spec §1.1 [DESIGN CHOICE])."""
    e = validation.array(euler_rad, "euler_rad")
    if e.shape[-1:] != (3,):
        raise ValueError(f"euler_rad: expected (..., 3), got {e.shape}")
    c1, c2, c3 = np.cos(e[..., 0]), np.cos(e[..., 1]), np.cos(e[..., 2])
    s1, s2, s3 = np.sin(e[..., 0]), np.sin(e[..., 1]), np.sin(e[..., 2])
    R = np.empty(e.shape[:-1] + (3, 3))
    R[..., 0, 0] = c3 * c2
    R[..., 0, 1] = c3 * s2 * s1 - s3 * c1
    R[..., 0, 2] = c3 * s2 * c1 + s3 * s1
    R[..., 1, 0] = s3 * c2
    R[..., 1, 1] = s3 * s2 * s1 + c3 * c1
    R[..., 1, 2] = s3 * s2 * c1 - c3 * s1
    R[..., 2, 0] = -s2
    R[..., 2, 1] = c2 * s1
    R[..., 2, 2] = c2 * c1
    return R


def cable_directions(attachments, ends):
    """Unit cable directions u_k = (P_k − B_k)/‖P_k − B_k‖ and lengths (spec Eq. 3).

    attachments: broadcastable to ends (…, n, 3) — for the lumped model pass A[..., None, :];
    ends: (…, n, 3). Returns (u (…, n, 3), lengths (…, n)).
    """
    P = validation.array(ends, "ends")
    B = validation.array(attachments, "attachments")
    if P.ndim < 2 or P.shape[-1] != 3:
        raise ValueError(f"ends: expected shape (..., n, 3), got {P.shape}")
    try:
        B = np.broadcast_to(B, P.shape)
    except ValueError as exc:
        raise ValueError(f"attachments: shape {B.shape} does not broadcast to ends {P.shape} "
                         "(lumped model: pass A[..., None, :])") from exc
    d = P - B
    length = np.linalg.norm(d, axis=-1)
    if np.any(length <= 1e-12):
        raise ValueError("ends: a robot end coincides with its attachment point (zero cable length)")
    return d / length[..., None], length


def lumped_attachment(position_m, attachment_offset_m=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A = H + B' for the lumped model at zero orientation (Eq. 2 with R = I); (…, 3)."""
    return validation.array(position_m, "position_m") + validation.array(attachment_offset_m, "attachment_offset_m")


def cylinder_inertia(mass_kg: float, radius_m: float, height_m: float) -> np.ndarray:
    """Principal moments of a solid cylinder (spec §1.2): I_x = I_y = m(3r² + h²)/12, I_z = m r²/2."""
    m, r, h = float(mass_kg), float(radius_m), float(height_m)
    return np.array([m * (3 * r * r + h * h) / 12.0, m * (3 * r * r + h * h) / 12.0, 0.5 * m * r * r])
