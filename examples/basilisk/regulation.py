"""The paper's regulation flown in Basilisk: the hub and two 7-body spinning chains built from
models/sms20.urdf, the finite-time SDRE controller (sms_sdre) as a Basilisk Python module at
1 kHz, its command to the hub as a force and a torque (extForceTorque) and to the joints as
motor torques; then the comparison with the same scenario in the project's own simulator.

    python examples/basilisk/regulation.py [--duration S] [--out DIR]

Prints the final errors per joint group beside sms-sim's, the largest trajectory differences,
the accelerations of the two plants at sampled states, and writes DIR/basilisk.json and
DIR/trajectory.npz. Needs `pip install ./python bsk==2.12.1`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

import sms_sdre as sms  # noqa: E402
from state_mapping import basilisk_from_state, command_to_basilisk, state_from_basilisk  # noqa: E402
from urdf_chains import load  # noqa: E402

from Basilisk.architecture import messaging, sysModel  # noqa: E402
from Basilisk.simulation import extForceTorque, spacecraft, spinningBodyNDOFStateEffector  # noqa: E402
from Basilisk.utilities import SimulationBaseClass, macros  # noqa: E402

DT = 1e-3  # the control period and Basilisk's task period, s


def col(v) -> list[list[float]]:
    return [[float(x)] for x in v]


class SdreModule(sysModel.SysModel):
    """The controller as a Basilisk module: reads the hub state and the 14 joint states, steps
    the single-task regulator (gain solve and command in the same tick), writes the force, the
    body torque and the two arms' motor torques. Records every state and command."""

    def __init__(self, controller: sms.Controller, x0: np.ndarray):
        super().__init__()
        self.controller = controller
        self.x0 = x0
        self.scStateInMsg = messaging.SCStatesMsgReader()
        self.jointInMsgs = [messaging.HingedRigidBodyMsgReader() for _ in range(14)]
        self.forceOutMsg = messaging.CmdForceInertialMsg()
        self.torqueOutMsg = messaging.CmdTorqueBodyMsg()
        self.armTorqueOutMsgs = [messaging.ArrayMotorTorqueMsg(), messaging.ArrayMotorTorqueMsg()]
        self.t, self.x, self.u, self.health = [], [], [], []

    def Reset(self, CurrentSimNanos):
        # The cold start on the initial state, as sms-sim run does before its clock starts.
        self.controller.step(0.0, self.x0)

    def UpdateState(self, CurrentSimNanos):
        sc = self.scStateInMsg()
        joints = [m() for m in self.jointInMsgs]
        x = state_from_basilisk(
            np.array(sc.r_BN_N), np.array(sc.v_BN_N), np.array(sc.sigma_BN), np.array(sc.omega_BN_B),
            np.array([j.theta for j in joints]), np.array([j.thetaDot for j in joints]),
        )
        k = round(CurrentSimNanos / macros.sec2nano(DT))
        t = k * DT  # the simulator's clock: t_k = k dt
        u, h = self.controller.step(t, x)
        force, torque, arms = command_to_basilisk(u, x[3:6])
        f = messaging.CmdForceInertialMsgPayload()
        f.forceRequestInertial = force.tolist()
        self.forceOutMsg.write(f, CurrentSimNanos, self.moduleID)
        tq = messaging.CmdTorqueBodyMsgPayload()
        tq.torqueRequestBody = torque.tolist()
        self.torqueOutMsg.write(tq, CurrentSimNanos, self.moduleID)
        for side, msg in enumerate(self.armTorqueOutMsgs):
            p = messaging.ArrayMotorTorqueMsgPayload()
            p.motorTorque = arms[7 * side : 7 * side + 7].tolist()
            msg.write(p, CurrentSimNanos, self.moduleID)
        self.t.append(t)
        self.x.append(x)
        self.u.append(np.array(u))
        self.health.append(h.ok)


def build(urdf: Path, x0: np.ndarray):
    """The Basilisk spacecraft of the URDF at state x0: (sim parts, the two arm effectors)."""
    mb = load(urdf)
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "sms20"
    sc.hub.mHub = mb.base_mass
    sc.hub.r_BcB_B = col(mb.base_com)
    sc.hub.IHubPntBc_B = mb.base_inertia.tolist()
    r, v, sigma, omega, theta, theta_dot = basilisk_from_state(x0)
    sc.hub.sigma_BNInit = col(sigma)
    sc.hub.omega_BN_BInit = col(omega)
    arms = []
    for side, chain in enumerate(mb.chains):
        eff = spinningBodyNDOFStateEffector.SpinningBodyNDOFStateEffector()
        eff.ModelTag = f"arm{side}"
        for i, b in enumerate(chain):
            s = spinningBodyNDOFStateEffector.SpinningBody()
            s.setMass(b.mass)
            s.setISPntSc_S(b.inertia.tolist())
            s.setDCM_S0P(b.dcm_s0p.tolist())
            s.setR_ScS_S(col(b.r_scs_s))
            s.setR_SP_P(col(b.r_sp_p))
            s.setSHat_S(col(b.s_hat))
            s.setThetaInit(float(theta[7 * side + i]))
            s.setThetaDotInit(float(theta_dot[7 * side + i]))
            s.setK(0.0)
            s.setC(0.0)
            eff.addSpinningBody(s)
        sc.addStateEffector(eff)
        arms.append(eff)
    names = [b.joint for chain in mb.chains for b in chain]
    return sc, arms, names, mb, (r, v)


def place_hub(sc, mb, x0, r, v):
    """Basilisk's hub is placed by its system centre of mass C: r_CN = r_BN + c, c = the mass-
    weighted CoM of hub and arms at x0 relative to B (home: every link frame along N)."""
    # c from the controller's own model: the linear momentum of a rotation at zero attitude
    # (Euler rates = omega_N there) is m_total (omega x c), so M[0:3, 3:6] = -m_total [c x].
    total = mb.base_mass + sum(b.mass for ch in mb.chains for b in ch)
    m = sms.Dynamics().mass_matrix(x0[:20])
    assert abs(m[0, 0] - total) < 1e-9 * total, (m[0, 0], total)
    minus_c_cross = m[0:3, 3:6] / total
    c = np.array([minus_c_cross[1, 2], minus_c_cross[2, 0], minus_c_cross[0, 1]])
    sc.hub.r_CN_NInit = col(np.asarray(r) + c)
    sc.hub.v_CN_NInit = col(np.asarray(v))
    return c


def fly(scenario: Path, duration: float):
    ctrl = sms.Controller.from_scenario(scenario)
    plant = sms.Plant.from_scenario(scenario)
    q0, qd0 = plant.initial_state()
    x0 = np.concatenate([q0, qd0])
    assert not np.any(qd0), "the hub is placed from a state at rest"
    assert not np.any(q0[3:6]), "the CoM offset is taken at zero attitude"
    sc, arms, names, mb, (r, v) = build(ROOT / "models" / "sms20.urdf", x0)
    assert names == list(sms.JOINT_NAMES[6:]), names
    place_hub(sc, mb, x0, r, v)

    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("dynamics")
    proc.addTask(sim.CreateNewTask("task", macros.sec2nano(DT)))
    ext = extForceTorque.ExtForceTorque()
    ext.ModelTag = "thrusters"
    sc.addDynamicEffector(ext)
    module = SdreModule(ctrl, x0)
    module.ModelTag = "sdre"
    module.scStateInMsg.subscribeTo(sc.scStateOutMsg)
    for side, eff in enumerate(arms):
        for i in range(7):
            module.jointInMsgs[7 * side + i].subscribeTo(eff.spinningBodyOutMsgs[i])
        eff.motorTorqueInMsg.subscribeTo(module.armTorqueOutMsgs[side])
    ext.cmdForceInertialInMsg.subscribeTo(module.forceOutMsg)
    ext.cmdTorqueInMsg.subscribeTo(module.torqueOutMsg)
    # Order within a tick (higher priority first): the spacecraft integrates to t_k and
    # publishes x_k; the controller reads x_k and commands u_k; the effectors read u_k, held
    # over [t_k, t_k+1) (the zero-order hold of sms-sim).
    sim.AddModelToTask("task", sc, 300)
    sim.AddModelToTask("task", module, 200)
    sim.AddModelToTask("task", ext, 100)
    for eff in arms:
        sim.AddModelToTask("task", eff, 100)
    sim.InitializeSimulation()
    steps = round(duration / DT)
    # To t = steps dt: the module's last call reads the final state (its command is not flown).
    sim.ConfigureStopTime(macros.sec2nano(steps * DT))
    started = time.perf_counter()
    sim.ExecuteSimulation()
    wall = time.perf_counter() - started
    return module, wall


def rk4_body_torque_held(dyn, q, qd, u):
    """One control period of M(q) qdd = tau - c(q, qd) by RK4 with the base torque held in
    body axes (T_B = J(theta_k)^-T u[3:6]) and the Euler-angle torques J(theta)^T T_B of each
    stage, the force and joint torques held as they are."""
    from state_mapping import body_torque_from_euler_torque, rates_matrix

    t_b = body_torque_from_euler_torque(q[3:6], u[3:6])

    def qdd(q, qd):
        tau = u.copy()
        tau[3:6] = rates_matrix(q[3:6]).T @ t_b
        return np.linalg.solve(dyn.mass_matrix(q), tau - dyn.coriolis_vector(q, qd))

    h = DT
    k1q, k1v = qd, qdd(q, qd)
    k2q, k2v = qd + h / 2 * k1v, qdd(q + h / 2 * k1q, qd + h / 2 * k1v)
    k3q, k3v = qd + h / 2 * k2v, qdd(q + h / 2 * k2q, qd + h / 2 * k2v)
    k4q, k4v = qd + h * k3v, qdd(q + h * k3q, qd + h * k3v)
    return q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)


def group_errors(q: np.ndarray, q_ref: np.ndarray) -> dict[str, float]:
    e = np.abs(q - q_ref)
    return {
        name: float(np.max(e[sl])) * (1.0 if name == "base_position" else 180 / np.pi)
        for name, sl in sms.GROUPS.items()
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper_regulation.toml")
    ap.add_argument("--duration", type=float, default=None, help="s (default: the scenario's)")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "basilisk")
    args = ap.parse_args()
    plant = sms.Plant.from_scenario(args.scenario)
    duration = args.duration or plant.duration
    module, wall = fly(args.scenario, duration)
    ref = sms.simulate(args.scenario)
    # The module's records: the state and command of every control period, then the final
    # state at t = duration (the simulator's final_q).
    k = len(module.t) - 1
    t, xb, ub = np.array(module.t[:k]), np.array(module.x[:k]), np.array(module.u[:k])
    x_end = module.x[k]
    np.testing.assert_array_equal(t, ref.t[:k], err_msg="the two clocks differ")
    qs, us = ref.q[:k], ref.u[:k]
    eb = group_errors(x_end[:20], ref.q_ref)
    es = group_errors(ref.final_q if k == len(ref.t) else ref.q[k], ref.q_ref)
    dq = np.abs(xb[:, :20] - qs)
    du = np.abs(ub - us)
    # The plants at sampled states of Basilisk's trajectory, over one control period from the
    # same state under the same command: the velocity change of Basilisk's recorded rates,
    # of the simulator's plant (Plant.step: ABA + RK4, the Euler-angle torques held), and of
    # the controller's model with the body torque held instead (RK4 over M^-1 (tau - c), the
    # Euler torques J(theta)^T T_B re-evaluated at each stage, as Basilisk holds T_B).
    samples = np.linspace(0, k - 2, 6).astype(int)
    dyn = sms.Dynamics()
    acc_held_euler, acc_held_body = [], []
    for i in samples:
        theirs = xb[i + 1, 20:] - xb[i, 20:]
        scale = max(float(np.max(np.abs(theirs))), 1e-300)
        _, qd1 = plant.step(xb[i, :20], xb[i, 20:], ub[i])
        acc_held_euler.append(float(np.max(np.abs(qd1 - xb[i + 1, 20:])) / scale))
        _, qd2 = rk4_body_torque_held(dyn, xb[i, :20], xb[i, 20:], ub[i])
        acc_held_body.append(float(np.max(np.abs(qd2 - xb[i + 1, 20:])) / scale))
    result = {
        "duration_s": duration,
        "steps": k,
        "wall_s": wall,
        "all_steps_healthy": bool(all(module.health)),
        "final_error_basilisk": eb,
        "final_error_sms_sim": es,
        "final_error_relative_difference": {g: abs(eb[g] - es[g]) / es[g] for g in eb},
        "max_abs_q_difference": {
            g: float(np.max(dq[:, sl])) * (1.0 if g == "base_position" else 180 / np.pi)
            for g, sl in sms.GROUPS.items()
        },
        "max_abs_u_difference_over_max_abs_u": float(np.max(du) / np.max(np.abs(us))),
        "period_velocity_change_vs_basilisk_euler_torque_held": dict(zip(map(int, samples), acc_held_euler)),
        "period_velocity_change_vs_basilisk_body_torque_held": dict(zip(map(int, samples), acc_held_body)),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "basilisk.json").write_text(json.dumps(result, indent=2))
    np.savez(args.out / "trajectory.npz", t=t, x_basilisk=xb, u_basilisk=ub, q_sms_sim=qs, u_sms_sim=us)
    units = {"base_position": "m", "base_attitude": "deg", "right_arm": "deg", "left_arm": "deg"}
    print(f"Basilisk: {k} steps of {args.scenario.name} ({duration} s) in {wall:.1f} s wall, healthy: {result['all_steps_healthy']}")
    print(f"final errors at t = {duration} s, max |q - q_ref| per group; max |dq| over the run:")
    print(f"{'group':<15} {'Basilisk':>12} {'sms-sim':>12} {'rel. diff':>10} {'max |dq|':>10}")
    for g in eb:
        print(f"{g:<15} {eb[g]:12.6g} {es[g]:12.6g} {result['final_error_relative_difference'][g]:10.2e} {result['max_abs_q_difference'][g]:10.2e}  {units[g]}")
    print(f"max |u_B - u_sms| / max |u|: {result['max_abs_u_difference_over_max_abs_u']:.2e}")
    print("one-period velocity change, max |ours - Basilisk| / max |Basilisk|, at sampled steps:")
    print("  Euler-angle torques held (sms-sim's plant):",
          ", ".join(f"{s}: {a:.1e}" for s, a in zip(samples, acc_held_euler)))
    print("  body torque held (as Basilisk):           ",
          ", ".join(f"{s}: {a:.1e}" for s, a in zip(samples, acc_held_body)))
    print(f"wrote {args.out / 'basilisk.json'}")


if __name__ == "__main__":
    main()
