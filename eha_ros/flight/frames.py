"""JSBSim's frames (NED world, FRD body) to ROS's (ENU world, FLU body: REP 103 and 105).

JSBSim gives the attitude as Euler angles phi, theta, psi (roll, pitch, true heading:
a body FRD -- x forward, y right, z down -- in the local NED frame) and body vectors in
FRD. ROS wants the orientation of ``base_link`` (FLU: x forward, y left, z up) in a
world ENU frame (x east, y north, z up), and body vectors in FLU.

- a body vector: FLU = (x, -y, -z) of FRD; so a positive JSBSim roll rate p (right wing
  going down) is a positive ``angular_velocity.x``, and the pitch and yaw rates change
  sign (nose up is a negative rotation about the FLU y axis, which points left);
- a world vector: ENU = (north -> y, east -> x, down -> -z);
- the orientation: R_enu_flu = M * R_ned_frd * D, M the NED-to-ENU swap, D = diag(1, -1,
  -1); level flight heading north (psi = 0) is a yaw of +90 deg in ENU.

``aerospace_angles`` inverts the orientation back to phi, theta, psi: what a
flight-control law computes from an ``Imu`` message.
"""

import math
from typing import Sequence, Tuple

import numpy as np

__all__ = ['aerospace_angles', 'frd_to_flu', 'ned_to_enu', 'orientation_enu_flu',
           'quaternion_from_matrix', 'rotation_ned_frd']


def frd_to_flu(vector: Sequence[float]) -> Tuple[float, float, float]:
    """Return a body vector given in FRD in FLU: (x, -y, -z)."""
    return (float(vector[0]), -float(vector[1]), -float(vector[2]))


def ned_to_enu(vector: Sequence[float]) -> Tuple[float, float, float]:
    """Return a world vector given in NED (north, east, down) in ENU (east, north, up)."""
    return (float(vector[1]), float(vector[0]), -float(vector[2]))


def rotation_ned_frd(phi: float, theta: float, psi: float) -> np.ndarray:
    """Return the rotation matrix of FRD body vectors into NED (Euler z-y-x: psi, theta, phi)."""
    return np.array(_rotation_ned_frd(phi, theta, psi))


def _rotation_ned_frd(phi, theta, psi):
    """Return ``rotation_ned_frd``'s rows as tuples of floats."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return ((ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
            (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
            (-st, sf * ct, cf * ct))


def _enu_flu(m):
    """Return M m D (the NED-to-ENU swap M, D = diag(1, -1, -1)) of rows ``m``, as rows.

    M and D only permute and negate: M = M^T, so the same turns ENU/FLU back to NED/FRD.
    """
    return ((m[1][0], -m[1][1], -m[1][2]), (m[0][0], -m[0][1], -m[0][2]),
            (-m[2][0], m[2][1], m[2][2]))


def quaternion_from_matrix(matrix: np.ndarray) -> Tuple[float, float, float, float]:
    """Return the unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (or its rows)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = matrix
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        w, x = 0.25 * s, (m21 - m12) / s
        y, z = (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        w, x = (m21 - m12) / s, 0.25 * s
        y, z = (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        w, x = (m02 - m20) / s, (m01 + m10) / s
        y, z = 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        w, x = (m10 - m01) / s, (m02 + m20) / s
        y, z = (m12 + m21) / s, 0.25 * s
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    return (x / norm, y / norm, z / norm, w / norm)


def orientation_enu_flu(phi: float, theta: float, psi: float
                        ) -> Tuple[float, float, float, float]:
    """Return the quaternion (x, y, z, w) of base_link (FLU) in ENU from JSBSim's Euler angles."""
    return quaternion_from_matrix(_enu_flu(_rotation_ned_frd(phi, theta, psi)))


def aerospace_angles(quaternion: Sequence[float]) -> Tuple[float, float, float]:
    """Return (phi, theta, psi) [rad] (bank, pitch, heading) of an ENU/FLU quaternion (x, y, z, w).

    The inverse of ``orientation_enu_flu`` (psi in (-pi, pi]).
    """
    x, y, z, w = (float(v) for v in quaternion)
    r_enu_flu = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))
    m = _enu_flu(r_enu_flu)  # R_ned_frd
    theta = math.asin(max(-1.0, min(1.0, -m[2][0])))
    return math.atan2(m[2][1], m[2][2]), theta, math.atan2(m[1][0], m[0][0])
