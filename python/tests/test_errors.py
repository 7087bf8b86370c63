"""Bad shapes and bad values raise named errors carrying the Rust message (argument or field,
entry, value); a bad state at run time is the flight code's safe command, with the reason in
the health."""

from __future__ import annotations

import numpy as np
import pytest

import sms_sdre as sms
from conftest import PAPER


@pytest.fixture(scope="module")
def ctrl():
    return sms.Controller.paper()


@pytest.mark.parametrize(
    "x, got",
    [(np.zeros(39), "(39,)"), (np.zeros((40, 1)), "(40, 1)"), (np.zeros((2, 20)), "(2, 20)"), (0.0, "()")],
)
def test_a_state_of_the_wrong_shape_names_the_argument_and_both_shapes(ctrl, x, got):
    with pytest.raises(sms.ShapeError, match=rf"^x: expected shape \(40,\), got {re_escape(got)}$"):
        ctrl.step(0.0, x)


def re_escape(s):
    import re

    return re.escape(s)


def test_a_state_that_is_not_numbers_is_a_shape_error(ctrl):
    with pytest.raises(sms.ShapeError, match=r"^x: not an array of numbers"):
        ctrl.step(0.0, ["a"] * 40)


def test_lists_and_other_dtypes_are_converted(ctrl):
    u1, _ = ctrl.step(0.0, [0.0] * 40)
    u2, _ = ctrl.step(0.0, np.zeros(40, dtype=np.float32))
    u3, _ = ctrl.step(0.0, np.zeros(80)[::2])  # not contiguous
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(u1, u3)


def test_out_must_be_a_float64_vector_of_the_command_size(ctrl):
    out = np.empty(20)
    u, _ = ctrl.step(0.0, np.zeros(40), out=out)
    assert u is out
    with pytest.raises(sms.ShapeError, match=r"^out: expected shape \(20,\), got \(19,\)$"):
        ctrl.step(0.0, np.zeros(40), out=np.empty(19))
    with pytest.raises(sms.ShapeError, match=r"^out: must be a float64 numpy array"):
        ctrl.step(0.0, np.zeros(40), out=np.empty(20, dtype=np.float32))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"r": np.r_[np.ones(5), -1.0, np.ones(14)]}, r"^r\[5\] = -1: must be finite and > 0$"),
        ({"q": np.r_[np.ones(39), np.nan]}, r"^q\[39\] = NaN: must be finite and >= 0$"),
        ({"f": np.r_[-2.0, np.ones(39)]}, r"^f\[0\] = -2: must be finite and >= 0$"),
        ({"tf": 0.0}, r"^tf = 0: must be finite and > 0$"),
        ({"q_ref": np.r_[np.zeros(7), np.inf, np.zeros(12)]}, r"^q_ref\[7\] = inf: must be finite$"),
        ({"max_gain_age_s": -0.5}, r"^max_gain_age_s = -0.5: must be finite and > 0$"),
        ({"law": "pid"}, r'^law = "pid": must be'),
        ({"coriolis": "exact"}, r'^coriolis = "exact": must be'),
    ],
)
@pytest.mark.parametrize("cls", [sms.Controller, sms.TwoTask])
def test_a_configuration_that_cannot_be_flown_names_field_entry_and_value(cls, kwargs, message):
    with pytest.raises(sms.ConfigError, match=message) as e:
        cls(**kwargs)
    assert isinstance(e.value, ValueError)


def test_a_weight_of_the_wrong_shape_is_a_shape_error():
    with pytest.raises(sms.ShapeError, match=r"^r: expected shape \(20,\), got \(40,\)$"):
        sms.Controller(r=np.ones(40))


def test_a_scenario_error_names_the_file_and_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text().replace("tf = 10.0", "tf = -3.0"))
    with pytest.raises(sms.ScenarioError, match=r"bad\.toml: controller\.tf = -3: must be a positive number"):
        sms.Controller.from_scenario(bad)
    with pytest.raises(sms.ScenarioError, match=r"missing\.toml: cannot read"):
        sms.simulate(tmp_path / "missing.toml")
    with pytest.raises(sms.ScenarioError, match="not a regulator"):
        sms.Controller.from_scenario(PAPER.parent / "open_loop_fl.toml")


def test_a_non_finite_state_gives_the_safe_command_and_names_the_entry(ctrl):
    x = np.zeros(40)
    x[23] = np.nan
    u, h = ctrl.step(0.0, x)
    np.testing.assert_array_equal(u, np.zeros(20))
    assert h.mode == sms.Mode.SAFE and h.source is None and not h.ok
    assert (h.error.kind, h.error.index) == ("non_finite_state", 23)
    with pytest.raises(sms.StepFailed, match=r"non_finite_state: x\[23\] is NaN or infinite"):
        h.raise_for_error()
    # The next good state flies again (the last good gain, then a fresh solve).
    u, h = ctrl.step(0.001, np.zeros(40))
    assert h.ok and h.mode == sms.Mode.FINITE_TIME and np.all(np.isfinite(u))


def test_a_command_before_any_gain_is_the_safe_command_no_gain():
    pair = sms.TwoTask.paper()
    u, h = pair.command(0, 0.0, np.zeros(40))
    assert h.mode == sms.Mode.SAFE and h.error.kind == "no_gain" and h.gain_age_ticks is None
    np.testing.assert_array_equal(u, np.zeros(20))


def test_dynamics_refuses_bad_urdfs_and_shapes(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='r'><link name='a'/><joint name='j' type='revolute'></joint></robot>")
    with pytest.raises(sms.ScenarioError, match=r"bad\.urdf"):
        sms.Dynamics(bad)
    d = sms.Dynamics()
    with pytest.raises(sms.ShapeError, match=r"^qd: expected shape \(20,\), got \(21,\)$"):
        d.coriolis_vector(np.zeros(20), np.zeros(21))
    with pytest.raises(sms.ModelError, match=r"non-finite"):
        d.mass_matrix(np.r_[np.nan, np.zeros(19)])
