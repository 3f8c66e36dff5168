"""3-D kinematics: skew matrices, attitude quaternion, gimbal direction cosines C12, R, R-dot.

Frames (docs/3d-formulation.md):

* inertial N: X downrange, Y up, Z = X x Y.  The planar model is the X-Y plane.
* frame 1 (body, at O): x1 along the undeformed axis to the nose; in the plane y1 is x1
  turned +90 deg and z1 = Z.  Attitude: unit quaternion ``(q0, q1, q2, q3)`` with
  ``r_N = C(q) r_1``; kinematics ``qdot = 1/2 q (x) (0, w^1)``.
* Euler angles (output only): ``C = Rz(pitch) Ry(yaw) Rx(roll)``: pitch about Z (the planar
  theta1), then yaw about the turned y axis, then roll about x1; singular only at
  yaw = +-90 deg, so a vertical rocket (pitch = 90 deg) is regular.
* frame 2 (nozzle, at O): the paper's 2-3 sequence (Eq. 38): delta_1 about y1 (yaw gimbal),
  then delta_2 about the new z (pitch gimbal, the planar theta2).  ``C12 = Ry(d1) Rz(d2)``
  maps frame-2 components to frame 1 (``v_1 = C12 v_2``); ``W = diag(C12^t, C12^t)``
  (Eq. 44) and ``w^(2) = C12^t w^1 + R (d1dot, d2dot)`` with R of Eq. (38).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = [
    "skew",
    "quat_to_dcm",
    "quat_to_dcm_into",
    "quat_rate",
    "quat_from_euler",
    "euler_from_dcm",
    "gimbal_dcm",
    "gimbal_dcm_into",
    "gimbal_R",
    "gimbal_Rdot",
]


@njit
def skew(a: np.ndarray) -> np.ndarray:
    """The tilde matrix of Eq. (20): ``skew(a) @ b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@njit
def quat_to_dcm_into(q: np.ndarray, C: np.ndarray) -> None:
    """Direction cosines C (frame 1 -> inertial) of the quaternion ``q`` (normalised here),
    into ``C`` (3, 3); a zero quaternion (a wrecked state) gives NaN, not an exception."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n == 0.0:
        n = math.nan
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    C[0, 0] = 1 - 2 * (y * y + z * z)
    C[0, 1] = 2 * (x * y - w * z)
    C[0, 2] = 2 * (x * z + w * y)
    C[1, 0] = 2 * (x * y + w * z)
    C[1, 1] = 1 - 2 * (x * x + z * z)
    C[1, 2] = 2 * (y * z - w * x)
    C[2, 0] = 2 * (x * z - w * y)
    C[2, 1] = 2 * (y * z + w * x)
    C[2, 2] = 1 - 2 * (x * x + y * y)


@njit
def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """Direction cosines C (frame 1 -> inertial) of the quaternion ``q`` (normalised here)."""
    C = np.empty((3, 3))
    quat_to_dcm_into(q, C)
    return C


@njit
def quat_rate(q: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """``out = 1/2 q (x) (0, w)``, w the body rate in frame 1 (rad/s)."""
    out[0] = 0.5 * (-q[1] * w[0] - q[2] * w[1] - q[3] * w[2])
    out[1] = 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1])
    out[2] = 0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2])
    out[3] = 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0])


def quat_from_euler(pitch: float, yaw: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """Quaternion of ``C = Rz(pitch) Ry(yaw) Rx(roll)`` (rad)."""

    def axis(k: int, a: float) -> np.ndarray:
        q = np.zeros(4)
        q[0] = math.cos(a / 2)
        q[1 + k] = math.sin(a / 2)
        return q

    def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
        return np.concatenate(([w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)))

    return mul(mul(axis(2, pitch), axis(1, yaw)), axis(0, roll))


def euler_from_dcm(C: np.ndarray) -> tuple[float, float, float]:
    """(pitch, yaw, roll) of ``C = Rz(pitch) Ry(yaw) Rx(roll)`` (rad)."""
    yaw = -math.asin(max(-1.0, min(1.0, C[2, 0])))
    pitch = math.atan2(C[1, 0], C[0, 0])
    roll = math.atan2(C[2, 1], C[2, 2])
    return pitch, yaw, roll


@njit
def gimbal_dcm_into(d1: float, d2: float, C12: np.ndarray) -> None:
    """C12 = Ry(d1) Rz(d2) (frame-2 components to frame 1), into ``C12`` (3, 3)."""
    c1, s1, c2, s2 = math.cos(d1), math.sin(d1), math.cos(d2), math.sin(d2)
    C12[0, 0], C12[0, 1], C12[0, 2] = c1 * c2, -c1 * s2, s1
    C12[1, 0], C12[1, 1], C12[1, 2] = s2, c2, 0.0
    C12[2, 0], C12[2, 1], C12[2, 2] = -s1 * c2, s1 * s2, c1


@njit
def gimbal_dcm(d1: float, d2: float) -> np.ndarray:
    """C12 = Ry(d1) Rz(d2): frame-2 components to frame 1."""
    C12 = np.empty((3, 3))
    gimbal_dcm_into(d1, d2, C12)
    return C12


@njit
def gimbal_R(d2: float) -> np.ndarray:
    """Eq. (38): R, the partial angular velocities of frame 2 (in frame 2) of (d1dot, d2dot)."""
    return np.array([[math.sin(d2), 0.0], [math.cos(d2), 0.0], [0.0, 1.0]])


@njit
def gimbal_Rdot(d2: float, d2dot: float) -> np.ndarray:
    """Time derivative of R (Eq. 41)."""
    return np.array([[math.cos(d2) * d2dot, 0.0], [-math.sin(d2) * d2dot, 0.0], [0.0, 0.0]])
