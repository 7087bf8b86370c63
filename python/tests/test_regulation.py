"""The paper's regulation through Python equals `sms-sim run`'s trajectory, bit for bit.

Two paths: a Python loop of `Controller.step` and `Plant.step` (every state and command
crossing the binding each control period), and `simulate()` (the run loop in Rust). Both are
compared with the `trajectory.csv` the CLI wrote: the CLI prints each number in its shortest
round-trip form, so equal floats parse back to equal bits."""

from __future__ import annotations

import numpy as np
import pytest

import sms_sdre as sms
from conftest import PAPER, SCENARIOS, shortened


def python_loop(scenario, steps=None):
    """`sms-sim run`'s per-tick loop, one binding call at a time: arming with one step at the
    initial state at t = 0 (the cold start), then at each tick k the step at t = k dt and the
    plant held over the period."""
    ctrl = sms.Controller.from_scenario(scenario)
    plant = sms.Plant.from_scenario(scenario)
    q, qd = plant.initial_state()
    dt = plant.dt
    n = steps if steps is not None else round(plant.duration / dt)
    ctrl.step(0.0, np.concatenate([q, qd]))
    t_hist, q_hist, qd_hist, u_hist = [], [], [], []
    x = np.empty(40)
    for k in range(n):
        t = k * dt
        x[:20], x[20:] = q, qd
        u, health = ctrl.step(t, x)
        assert health.ok, health
        t_hist.append(t)
        q_hist.append(q)
        qd_hist.append(qd)
        u_hist.append(u)
        q, qd = plant.step(q, qd, u)
    return np.array(t_hist), np.array(q_hist), np.array(qd_hist), np.array(u_hist), q


def test_python_loop_equals_sms_sim_run_bit_for_bit(paper_run_dir):
    cli = sms.read_run(paper_run_dir)
    t, q, qd, u, q_end = python_loop(PAPER)
    assert len(t) == len(cli.t) == 10_000
    np.testing.assert_array_equal(t, cli.t)
    np.testing.assert_array_equal(q, cli.q)
    np.testing.assert_array_equal(qd, cli.qd)
    np.testing.assert_array_equal(u, cli.u)
    # The summary's final state (target + final error) is the state after the last period.
    np.testing.assert_allclose(q_end, cli.final_q, rtol=0, atol=1e-15)


def test_simulate_equals_sms_sim_run_bit_for_bit(paper_run_dir):
    cli = sms.read_run(paper_run_dir)
    run = sms.simulate(PAPER)
    assert run.failure is None
    for name in ("t", "q", "qd", "u", "qdd"):
        np.testing.assert_array_equal(getattr(run, name), getattr(cli, name), err_msg=name)
    assert run.joint_names == list(sms.JOINT_NAMES) == cli.joint_names
    # The final-error table of the README (Table 3 weights): 0.0241 m, 0.348 deg, 0.073 deg,
    # 0.089 deg.
    e = run.final_errors()
    assert round(e["base_position"], 4) == 0.0241
    assert round(e["base_attitude"], 3) == 0.348
    assert round(e["right_arm"], 3) == 0.073
    assert round(e["left_arm"], 3) == 0.089
    # Health of every step: the finite-time mode until Tf, the fresh gain of the tick.
    assert np.all(run.health["mode"] == int(sms.Mode.FINITE_TIME))
    assert np.all(run.health["source"] == int(sms.GainSource.FRESH))
    assert np.all(run.health["gain_age_ticks"] == 0)
    assert all(e is None for e in run.health["error"])


def test_two_task_pair_equals_the_two_rate_law(tmp_path):
    """`TwoTask` on the schedule of `paper_regulation_two_rate.toml` (a gain solve from every
    5th tick's state, published 5 ticks later; a command every tick) flies `simulate()`'s
    two-rate trajectory bit for bit: the hand-over copies the gain's bits."""
    scenario = shortened(SCENARIOS / "paper_regulation_two_rate.toml", tmp_path, 1.0)
    reference = sms.simulate(scenario)
    period, latency = 5, 5
    pair = sms.TwoTask.from_scenario(scenario)
    plant = sms.Plant.from_scenario(scenario)
    q, qd = plant.initial_state()
    x0 = np.concatenate([q, qd])
    # Arming designs the fallback and solves the first gain (cold), which the command flies
    # until the first scheduled gain is published (serial 1).
    pair.arm(0, 0.0, x0)
    pending, ages = [], []
    for k in range(len(reference.t)):
        t = k * plant.dt
        x = np.concatenate([q, qd])
        if k % period == 0:
            pending.append((k, t, x))
        if pending and pending[0][0] + latency == k:
            gh = pair.gain_solve(*pending.pop(0))
            assert gh.ok and gh.mode == sms.Mode.FINITE_TIME, gh
        u, h = pair.command(k, t, x)
        assert h.source == sms.GainSource.FRESH, h
        ages.append(h.gain_age_ticks)
        np.testing.assert_array_equal(u, reference.u[k], err_msg=f"tick {k}")
        q, qd = plant.step(q, qd, u)
    np.testing.assert_array_equal(np.array(ages), reference.health["gain_age_ticks"])
    # The hand-over's gain age runs L .. L + P - 1 once the schedule is under way.
    assert set(ages[latency:]) == set(range(latency, latency + period))


def test_two_task_pair_with_every_compensation_equals_the_two_rate_law(tmp_path):
    """The compensated two-rate law (`[controller.compensation]`: K(t) for the expected use,
    the state predicted through the SDC model, X extrapolated) flown by `TwoTask` on the same
    schedule equals `simulate()`'s run bit for bit: the latency the gain task leads by comes
    back through the hand-over's first-use reports, as on the flight processor. The same
    choice by `set_compensation` on the uncompensated scenario flies the same commands."""
    base = shortened(SCENARIOS / "paper_regulation_two_rate.toml", tmp_path, 0.5)
    text = base.read_text() + (
        '\n[controller.compensation]\nsolve_time = "expected_use"\nstate = "sdc_model"\n'
        'interpolation = "extrapolate"\n'
    )
    scenario = tmp_path / "compensated.toml"
    scenario.write_text(text)
    reference = sms.simulate(scenario)
    uncompensated = sms.simulate(base)
    period, latency = 5, 5
    by_method = sms.TwoTask.from_scenario(base)
    by_method.set_compensation(solve_time="expected_use", state="sdc_model", interpolation="extrapolate")
    for pair in (sms.TwoTask.from_scenario(scenario), by_method):
        plant = sms.Plant.from_scenario(scenario)
        q, qd = plant.initial_state()
        pair.arm(0, 0.0, np.concatenate([q, qd]))
        pending = []
        for k in range(len(reference.t)):
            t = k * plant.dt
            x = np.concatenate([q, qd])
            if k % period == 0:
                pending.append((k, t, x))
            if pending and pending[0][0] + latency == k:
                assert pair.gain_solve(*pending.pop(0)).ok
            u, _ = pair.command(k, t, x)
            np.testing.assert_array_equal(u, reference.u[k], err_msg=f"tick {k}")
            q, qd = plant.step(q, qd, u)
    # The compensation changes the commands (the test compares something).
    assert not np.array_equal(reference.u, uncompensated.u)


def test_a_bad_compensation_is_named():
    pair = sms.TwoTask.paper()
    with pytest.raises(sms.ConfigError, match='solve_time = "later": must be'):
        pair.set_compensation(solve_time="later")
    with pytest.raises(sms.ConfigError, match="latency_window = 0: must be 1 to 32"):
        pair.set_compensation(latency_window=0)
