"""The dynamics of any URDF the CLI accepts, against invariants and closed forms."""

from __future__ import annotations

import numpy as np
import pytest

import sms_sdre as sms

RNG = np.random.default_rng(26)


@pytest.fixture(scope="module")
def dyn():
    return sms.Dynamics()


def test_joint_names_are_the_controller_order(dyn):
    assert dyn.dof == 20
    assert dyn.joint_names == list(sms.JOINT_NAMES)
    assert dyn.joint_names[:6] == ["base_px", "base_py", "base_pz", "base_rx", "base_ry", "base_rz"]


def test_mass_matrix_is_symmetric_positive_definite_with_the_total_mass(dyn):
    q = RNG.uniform(-1, 1, 20)
    m = dyn.mass_matrix(q)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    # The translational block of a free base is the total mass times I (any configuration).
    total = m[0, 0]
    np.testing.assert_allclose(m[:3, :3], total * np.eye(3), rtol=0, atol=1e-9)


def test_coriolis_matrices_reproduce_c_and_the_christoffel_one_is_skew_consistent(dyn):
    q, qd = RNG.uniform(-1, 1, 20), RNG.uniform(-0.5, 0.5, 20)
    c = dyn.coriolis_vector(q, qd)
    for christoffel in (False, True):
        np.testing.assert_allclose(dyn.coriolis_matrix(q, qd, christoffel) @ qd, c, rtol=0, atol=1e-9)
    # Mdot = C + C^T for the Christoffel matrix (Mdot by central differences along qd).
    h = 1e-6
    mdot = (dyn.mass_matrix(q + h * qd) - dyn.mass_matrix(q - h * qd)) / (2 * h)
    cc = dyn.coriolis_matrix(q, qd, christoffel=True)
    np.testing.assert_allclose(cc + cc.T, mdot, rtol=0, atol=1e-6 * np.max(np.abs(mdot)))


def test_sdc_pair_has_the_structure_of_eq_12(dyn):
    q, qd = RNG.uniform(-1, 1, 20), RNG.uniform(-0.5, 0.5, 20)
    a, b = dyn.sdc(q, qd)
    m_inv = np.linalg.inv(dyn.mass_matrix(q))
    c_mat = dyn.coriolis_matrix(q, qd)
    assert a.shape == (40, 40) and b.shape == (40, 20)
    np.testing.assert_array_equal(a[:20, :20], 0)
    np.testing.assert_array_equal(a[:20, 20:], np.eye(20))
    np.testing.assert_allclose(a[20:, 20:], -m_inv @ c_mat, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(b[:20], 0)
    np.testing.assert_allclose(b[20:], m_inv, rtol=1e-9, atol=1e-12)
    # x' = A x + B u is the dynamics: qdd = M^-1 (u - C qd) = M^-1 (u - c).
    u = RNG.normal(size=20)
    xdot = a @ np.r_[q, qd] + b @ u
    np.testing.assert_allclose(xdot[20:], dyn.aba(q, qd, u), rtol=1e-8, atol=1e-10)


def test_aba_inverts_the_equations_of_motion(dyn):
    q, qd, tau = RNG.uniform(-1, 1, 20), RNG.uniform(-0.5, 0.5, 20), RNG.normal(size=20)
    qdd = dyn.aba(q, qd, tau)
    np.testing.assert_allclose(dyn.mass_matrix(q) @ qdd + dyn.coriolis_vector(q, qd), tau, rtol=0, atol=1e-9)


PENDULUM = """<robot name="pendulum">
  <link name="world"/>
  <link name="rod">
    <inertial><origin xyz="{l} 0 0"/><mass value="{m}"/>
      <inertia ixx="0.03" iyy="0.04" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="slider">
    <inertial><origin xyz="0 0 0"/><mass value="{ms}"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="hinge" type="revolute"><parent link="world"/><child link="rod"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="rail" type="prismatic"><parent link="rod"/><child link="slider"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def test_any_urdf_a_rotating_slider_against_its_closed_form(tmp_path):
    """A rod on a hinge about z carrying a slider along the rod: M = [[Izz + m l^2 + Izz_s +
    ms r^2, 0], [0, ms]], c = [2 ms r rd thd, -ms r thd^2] (polar coordinates)."""
    m, l, izz, ms = 2.0, 0.3, 0.05, 0.7
    path = tmp_path / "pendulum.urdf"
    path.write_text(PENDULUM.format(m=m, l=l, izz=izz, ms=ms))
    d = sms.Dynamics(path)
    assert d.dof == 2 and d.joint_names == ["hinge", "rail"]
    th, r, thd, rd = 0.4, 0.25, 0.8, -0.3
    q, qd = np.array([th, r]), np.array([thd, rd])
    m_expected = np.array([[izz + m * l**2 + 0.001 + ms * r**2, 0.0], [0.0, ms]])
    np.testing.assert_allclose(d.mass_matrix(q), m_expected, rtol=1e-12, atol=1e-14)
    c_expected = np.array([2 * ms * r * rd * thd, -ms * r * thd**2])
    np.testing.assert_allclose(d.coriolis_vector(q, qd), c_expected, rtol=1e-12, atol=1e-14)
    a, b = d.sdc(q, qd)
    assert a.shape == (4, 4) and b.shape == (4, 2)
    # Gravity along -y: the rod's torque -(m l + ms r) g cos(th) about z, the slider's pull
    # -ms g sin(th) along the rod.
    g = 9.81
    qdd = d.aba(q, qd, np.zeros(2), gravity=(0.0, -g, 0.0))
    tau_g = np.array([-(m * l + ms * r) * g * np.cos(th), -ms * g * np.sin(th)])
    np.testing.assert_allclose(m_expected @ qdd + c_expected, tau_g, rtol=1e-12, atol=1e-12)
