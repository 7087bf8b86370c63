"""Closed loops with a plant written here in numpy: M(q) qdd = u - c(q, qd) solved with
numpy's LU (the controller's CRBA and Coriolis vector, through `Dynamics`), integrated by a
classical RK4 written here. The simulator's plant is the articulated-body algorithm (no mass
matrix at all) with its own RK4: two formulations of the same physics."""

from __future__ import annotations

import threading
import time

import numpy as np

import sms_sdre as sms


class NumpyPlant:
    def __init__(self, dt):
        self.dyn = sms.Dynamics()
        self.dt = dt

    def qdd(self, q, qd, u):
        m = self.dyn.mass_matrix(q)
        c = self.dyn.coriolis_vector(q, qd)
        return np.linalg.solve(m, u - c)

    def step(self, q, qd, u):
        """RK4 over one control period with u held."""
        h = self.dt
        k1q, k1v = qd, self.qdd(q, qd, u)
        k2q, k2v = qd + h / 2 * k1v, self.qdd(q + h / 2 * k1q, qd + h / 2 * k1v, u)
        k3q, k3v = qd + h / 2 * k2v, self.qdd(q + h / 2 * k2q, qd + h / 2 * k2v, u)
        k4q, k4v = qd + h * k3v, self.qdd(q + h * k3q, qd + h * k3v, u)
        return (
            q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v),
        )


def test_regulation_on_a_numpy_plant_follows_the_simulator(paper_run_dir):
    """The first second of the paper's regulation on the numpy plant stays on `sms-sim run`'s
    trajectory: the two plants differ by rounding (LU of M vs the ABA's recursion), which the
    closed loop keeps at the 1e-12 level (the tolerance below leaves a factor of about 100)."""
    cli = sms.read_run(paper_run_dir)
    ctrl = sms.Controller.paper()
    plant = NumpyPlant(0.001)
    q, qd = np.zeros(20), np.zeros(20)
    ctrl.step(0.0, np.zeros(40))
    worst = 0.0
    for k in range(1000):
        u, h = ctrl.step(k * 0.001, np.concatenate([q, qd]))
        assert h.ok, h
        worst = max(worst, float(np.max(np.abs(q - cli.q[k]))))
        q, qd = plant.step(q, qd, u)
    assert worst < 1e-10, worst
    # And it moved: the arms are on their way to the target.
    assert np.max(np.abs(cli.q[1000 - 1])) > 1e-2


MAX_AGE = 20  # ticks


def test_two_task_law_with_a_gain_thread_regulates_and_releases_the_gil(paper_run_dir):
    """A gain thread solves as fast as it can while the control loop commands every tick on
    the main thread (the flight code's two tasks): every command is the regulator's and the
    trajectory stays near the per-tick law's.

    The loop runs in simulated time, faster or slower than the solver by the machine's load:
    like a lock-step rehearsal, a tick whose gain is more than MAX_AGE ticks old waits for the
    next publication (and is commanded again with it), so that the law flies the gain ages
    of a real-time loop and never its 0.1 s LQR fallback."""
    cli = sms.read_run(paper_run_dir)
    pair = sms.TwoTask.paper()
    plant = NumpyPlant(0.001)
    q, qd = np.zeros(20), np.zeros(20)
    x0 = np.zeros(40)
    pair.arm(0, 0.0, x0)
    snapshot = {"tick": 0, "t": 0.0, "x": x0}
    lock = threading.Lock()
    stop = threading.Event()
    solves = []

    def gain_task():
        while not stop.is_set():
            with lock:
                s = dict(snapshot)
            solves.append(pair.gain_solve(s["tick"], s["t"], s["x"]))

    thread = threading.Thread(target=gain_task)
    thread.start()
    ages = []
    try:
        for k in range(400):
            t = k * 0.001
            x = np.concatenate([q, qd])
            with lock:
                snapshot.update(tick=k, t=t, x=x)
            u, h = pair.command(k, t, x)
            deadline = time.monotonic() + 60.0
            while h.gain_age_ticks > MAX_AGE:
                assert time.monotonic() < deadline, "no gain published for 60 s"
                time.sleep(1e-4)
                u, h = pair.command(k, t, x)
            assert h.source is not None and h.mode == sms.Mode.FINITE_TIME, h
            ages.append(h.gain_age_ticks)
            q, qd = plant.step(q, qd, u)
    finally:
        stop.set()
        thread.join()
    assert solves and all(g.ok for g in solves)
    assert max(ages) <= MAX_AGE
    # Gains a few ticks old move the state by far less than the motion itself (at 0.4 s the
    # arms have moved about MOVED rad; the limit is 2 % of it).
    moved = float(np.max(np.abs(cli.q[400])))
    off = float(np.max(np.abs(q - cli.q[400])))
    print(f"two-task vs per-tick at 0.4 s: {off:.3e} rad of {moved:.3e} moved, ages {min(ages)}..{max(ages)}")
    assert off < 0.02 * moved, (off, moved)


def test_a_controller_made_on_one_thread_steps_on_another():
    """Basilisk calls its modules from a worker thread: a controller built on the main thread
    steps there (no unsendable class), with the commands of the same steps on the main thread."""
    states = [np.r_[np.full(20, 1e-3 * k), np.zeros(20)] for k in range(20)]
    here, there = sms.Controller.paper(), sms.Controller.paper()
    expected = [here.step(k * 1e-3, x)[0] for k, x in enumerate(states)]
    got, errors = [], []

    def worker():
        try:
            got.extend(there.step(k * 1e-3, x)[0] for k, x in enumerate(states))
        except Exception as e:  # surfaced below: a thread's exception does not fail the test
            errors.append(e)

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert not errors, errors
    np.testing.assert_array_equal(np.array(got), np.array(expected))


def test_a_gain_solve_releases_the_gil_and_commands_run_during_it():
    """Commands on the main thread complete inside the time windows of gain solves on another
    thread. With the interpreter's switch interval at 10 s, a thread gives up the GIL only when
    it releases it (the main loop's sleep(0), the binding's release around a solve): were the
    solve to hold it, no command could run between the solve's start and end stamps."""
    import sys

    pair = sms.TwoTask.paper()
    x0 = np.zeros(40)
    pair.arm(0, 0.0, x0)
    windows, stamps, done = [], [], threading.Event()

    def gain_task():
        for k in range(10):
            t0 = time.perf_counter()
            pair.gain_solve(k, k * 1e-3, x0).raise_for_error()
            windows.append((t0, time.perf_counter()))
        done.set()

    old = sys.getswitchinterval()
    sys.setswitchinterval(10.0)
    try:
        thread = threading.Thread(target=gain_task)
        thread.start()
        k = 0
        while not done.is_set():
            pair.command(k, k * 1e-3, x0)
            stamps.append(time.perf_counter())
            k += 1
            time.sleep(0)
        thread.join()
    finally:
        sys.setswitchinterval(old)
    inside = sum(any(a < s < b for a, b in windows) for s in stamps)
    assert len(windows) == 10 and inside > 0, (inside, len(stamps))
