"""The Basilisk state and command mapping (state_mapping.py) and the multibody read from the
URDF (urdf_chains.py), against independent truths; no Basilisk needed (its own kinematics
functions are compared too where it is installed)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import state_mapping as sm  # noqa: E402
from urdf_chains import load  # noqa: E402

RNG = np.random.default_rng(26)
URDF = HERE.parents[1] / "models" / "sms20.urdf"


def random_euler():
    return np.array([RNG.uniform(-np.pi, np.pi), RNG.uniform(-1.4, 1.4), RNG.uniform(-np.pi, np.pi)])


def quaternion_dcm_bn(axis, angle):
    """[BN] of a body rotated by `angle` about `axis` (Euler parameters, Schaub & Junkins
    Eq. 3.98): an independent route to the DCM."""
    e = np.asarray(axis) / np.linalg.norm(axis)
    b0, b = np.cos(angle / 2), e * np.sin(angle / 2)
    return (b0**2 - b @ b) * np.eye(3) + 2 * np.outer(b, b) - 2 * b0 * sm.skew(b)


def test_mrp_dcm_agrees_with_the_euler_parameters_and_round_trips():
    for _ in range(200):
        axis, angle = RNG.normal(size=3), RNG.uniform(-np.pi, np.pi)
        c = quaternion_dcm_bn(axis, angle)
        sigma = np.asarray(axis) / np.linalg.norm(axis) * np.tan(angle / 4)
        np.testing.assert_allclose(sm.dcm_bn_from_mrp(sigma), c, atol=1e-14)
        s = sm.mrp_from_dcm_bn(c)
        assert np.linalg.norm(s) <= 1 + 1e-12
        np.testing.assert_allclose(sm.dcm_bn_from_mrp(s), c, atol=1e-14)


def test_euler_angles_round_trip_and_compose_as_the_virtual_joints():
    for _ in range(200):
        e = random_euler()
        r = sm.r_nb_from_euler(e)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(sm.euler_from_r_nb(r), e, atol=1e-12)
    # x, then the new y, then the newest z: a quarter turn about x takes the later y axis to z.
    r = sm.r_nb_from_euler(np.array([np.pi / 2, 0.3, 0.0]))
    axis_of_b = sm.rot_x(np.pi / 2) @ np.array([0, 1, 0])
    np.testing.assert_allclose(axis_of_b, [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(r @ np.array([0, 1, 0]), [0, 0, 1], atol=1e-15)


def test_body_rates_are_the_derivative_of_the_attitude():
    """omega_B = R' omega_N with [omega_N x] = dR/dt R' (central differences), against
    J(b, c) (a', b', c')."""
    h = 1e-6
    for _ in range(100):
        e, ed = random_euler(), RNG.normal(size=3)
        rp, rm = sm.r_nb_from_euler(e + h * ed), sm.r_nb_from_euler(e - h * ed)
        r = sm.r_nb_from_euler(e)
        w = (rp - rm) / (2 * h) @ r.T
        omega_n = np.array([w[2, 1], w[0, 2], w[1, 0]])
        np.testing.assert_allclose(sm.body_rates_from_euler(e, ed), r.T @ omega_n, atol=1e-8)
        np.testing.assert_allclose(sm.euler_rates_from_body(e, r.T @ omega_n), ed, atol=1e-7)


def test_body_torque_does_the_virtual_work_of_the_euler_torque():
    for _ in range(100):
        e, ed, tau = random_euler(), RNG.normal(size=3), RNG.normal(size=3)
        t_b = sm.body_torque_from_euler_torque(e, tau)
        assert np.isclose(t_b @ sm.body_rates_from_euler(e, ed), tau @ ed, rtol=1e-12, atol=1e-12)


def test_state_round_trips_through_basilisk_coordinates():
    for _ in range(50):
        x = np.concatenate([RNG.normal(size=3), random_euler(), RNG.normal(size=14), RNG.normal(size=20)])
        back = sm.state_from_basilisk(*sm.basilisk_from_state(x))
        np.testing.assert_allclose(back, x, atol=1e-12)


def test_urdf_chains_are_the_controllers_arms():
    mb = load(URDF)
    names = [b.joint for chain in mb.chains for b in chain]
    assert names == [f"r_joint{i}" for i in range(1, 8)] + [f"l_joint{i}" for i in range(1, 8)]
    assert mb.base_mass == 890.0 and np.all(mb.base_com == 0)
    np.testing.assert_array_equal(np.diag(mb.base_inertia), [98, 130, 179])
    try:
        import sms_sdre as sms
    except ImportError:
        return
    total = mb.base_mass + sum(b.mass for chain in mb.chains for b in chain)
    m = sms.Dynamics(URDF).mass_matrix(np.zeros(20))
    assert abs(m[0, 0] - total) < 1e-9 * total
    assert sms.Dynamics(URDF).joint_names[6:] == names


def test_against_basilisk_kinematics_where_installed():
    rbk = pytest.importorskip("Basilisk.utilities.RigidBodyKinematics")
    for _ in range(50):
        e = random_euler()
        c = sm.r_nb_from_euler(e).T
        np.testing.assert_allclose(np.array(rbk.euler1232C(e)), c, atol=1e-14)
        sigma = sm.mrp_from_dcm_bn(c)
        np.testing.assert_allclose(np.array(rbk.MRP2C(sigma)), c, atol=1e-14)
        np.testing.assert_allclose(np.array(rbk.C2Euler123(c)), e, atol=1e-12)
        w = RNG.normal(size=3)
        np.testing.assert_allclose(np.array(rbk.BmatEuler123(e)) @ w, sm.euler_rates_from_body(e, w), atol=1e-10)
