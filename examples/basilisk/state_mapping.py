"""The state and command mapping between Basilisk's spacecraft and the controller's coordinates.

Basilisk describes the base (the hub, body frame B at the base's centre of mass, principal axes)
by its position r_BN_N and velocity v_BN_N in the inertial frame N, its attitude by the MRP
sigma_BN and its angular velocity by omega_BN_B (body components). The controller's base
coordinates are the position q[0:3] = r_BN_N and the XYZ Euler angles q[3:6] = (a, b, c) of
three virtual revolute joints about x, then the new y, then the newest z:

    R_NB = Rx(a) Ry(b) Rz(c)            (body axes in N; [BN] = R_NB^T is Basilisk's DCM)

MRP -> DCM (Schaub & Junkins, Analytical Mechanics of Space Systems, Eq. 3.152):

    [BN] = I + (8 [s x]^2 - 4 (1 - s^2) [s x]) / (1 + s^2)^2,   s = sigma_BN, s^2 = s's

DCM -> XYZ Euler angles, from R = R_NB:

    b = asin(R[0, 2]),  a = atan2(-R[1, 2], R[2, 2]),  c = atan2(-R[0, 1], R[0, 0])

Body rates <-> Euler rates: the angular velocity of the base is the sum of the three joint
rates about their axes, omega_N = e_x a' + Rx(a) e_y b' + Rx(a) Ry(b) e_z c'; in body components
omega_B = R_NB^T omega_N = J(b, c) (a', b', c') with

    J(b, c) = [[ cos b cos c,  sin c, 0],
               [-cos b sin c,  cos c, 0],
               [ sin b,        0,     1]],     det J = cos b

so (a', b', c') = J^-1 omega_B, singular only at b = +-90 deg (the virtual joints' gimbal lock,
which the controller's model has too).

Torques: the controller's u[3:6] are generalized forces on the Euler-angle coordinates. The
virtual power of a torque T_B about B (body components) is T_B . omega_B = T_B . J theta' =
(J^T T_B) . theta', so tau_euler = J^T T_B and the body torque that realises a command is

    T_B = J^-T tau_euler

The base force u[0:3] is the generalized force on the position coordinates, the inertial force
F_N applied at B (the virtual prismatic joints act at the base frame's origin): Basilisk's
extForceTorque takes it as cmdForceInertialInMsg and the torque as cmdTorqueInMsg (about B,
body components). Arm joints: each URDF joint is one spinning body with the same axis, zero
angle and sign, so theta_i = q_i, theta_i' = qd_i and the motor torque is u_i.
"""

from __future__ import annotations

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def r_nb_from_euler(euler: np.ndarray) -> np.ndarray:
    """R_NB = Rx(a) Ry(b) Rz(c): the base's axes in N."""
    a, b, c = euler
    return rot_x(a) @ rot_y(b) @ rot_z(c)


def euler_from_r_nb(r: np.ndarray) -> np.ndarray:
    """(a, b, c) of R_NB = Rx(a) Ry(b) Rz(c), b in [-90, 90] deg."""
    b = np.arcsin(np.clip(r[0, 2], -1.0, 1.0))
    a = np.arctan2(-r[1, 2], r[2, 2])
    c = np.arctan2(-r[0, 1], r[0, 0])
    return np.array([a, b, c])


def dcm_bn_from_mrp(sigma: np.ndarray) -> np.ndarray:
    """[BN] of the MRP sigma_BN (Schaub & Junkins Eq. 3.152)."""
    s = np.asarray(sigma, dtype=float)
    s2 = float(s @ s)
    k = skew(s)
    return np.eye(3) + (8.0 * k @ k - 4.0 * (1.0 - s2) * k) / (1.0 + s2) ** 2


def mrp_from_dcm_bn(c: np.ndarray) -> np.ndarray:
    """The MRP of [BN] with |sigma| <= 1, through the quaternion (Sheppard's method)."""
    tr = np.trace(c)
    b2 = np.array([1 + tr, 1 + 2 * c[0, 0] - tr, 1 + 2 * c[1, 1] - tr, 1 + 2 * c[2, 2] - tr]) / 4
    i = int(np.argmax(b2))
    q = np.empty(4)
    q[i] = np.sqrt(b2[i])
    if i == 0:
        q[1] = (c[1, 2] - c[2, 1]) / (4 * q[0])
        q[2] = (c[2, 0] - c[0, 2]) / (4 * q[0])
        q[3] = (c[0, 1] - c[1, 0]) / (4 * q[0])
    elif i == 1:
        q[0] = (c[1, 2] - c[2, 1]) / (4 * q[1])
        q[2] = (c[0, 1] + c[1, 0]) / (4 * q[1])
        q[3] = (c[2, 0] + c[0, 2]) / (4 * q[1])
    elif i == 2:
        q[0] = (c[2, 0] - c[0, 2]) / (4 * q[2])
        q[1] = (c[0, 1] + c[1, 0]) / (4 * q[2])
        q[3] = (c[1, 2] + c[2, 1]) / (4 * q[2])
    else:
        q[0] = (c[0, 1] - c[1, 0]) / (4 * q[3])
        q[1] = (c[2, 0] + c[0, 2]) / (4 * q[3])
        q[2] = (c[1, 2] + c[2, 1]) / (4 * q[3])
    if q[0] < 0:
        q = -q
    return q[1:] / (1 + q[0])


def rates_matrix(euler: np.ndarray) -> np.ndarray:
    """J(b, c): omega_B = J (a', b', c')."""
    _, b, c = euler
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.array([[cb * cc, sc, 0.0], [-cb * sc, cc, 0.0], [sb, 0.0, 1.0]])


def euler_rates_from_body(euler: np.ndarray, omega_b: np.ndarray) -> np.ndarray:
    return np.linalg.solve(rates_matrix(euler), omega_b)


def body_rates_from_euler(euler: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    return rates_matrix(euler) @ euler_rates


def body_torque_from_euler_torque(euler: np.ndarray, tau_euler: np.ndarray) -> np.ndarray:
    """T_B = J^-T tau_euler (equal virtual power)."""
    return np.linalg.solve(rates_matrix(euler).T, tau_euler)


def state_from_basilisk(r_bn_n, v_bn_n, sigma_bn, omega_bn_b, theta, theta_dot) -> np.ndarray:
    """x = [q; qd] (40) of Basilisk's hub state and the 14 spinning bodies (right arm, then
    left, each from the shoulder)."""
    euler = euler_from_r_nb(dcm_bn_from_mrp(sigma_bn).T)
    q = np.concatenate([r_bn_n, euler, theta])
    qd = np.concatenate([v_bn_n, euler_rates_from_body(euler, np.asarray(omega_bn_b, float)), theta_dot])
    return np.concatenate([q, qd])


def basilisk_from_state(x: np.ndarray):
    """(r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta (14), theta_dot (14)) of x = [q; qd]."""
    q, qd = x[:20], x[20:]
    euler = q[3:6]
    sigma = mrp_from_dcm_bn(r_nb_from_euler(euler).T)
    return q[0:3], qd[0:3], sigma, body_rates_from_euler(euler, qd[3:6]), q[6:], qd[6:]


def command_to_basilisk(u: np.ndarray, euler: np.ndarray):
    """(F_N, T_B, arm torques (14)) of a command u (20) at the base attitude `euler`."""
    return u[0:3], body_torque_from_euler_torque(euler, u[3:6]), u[6:]
