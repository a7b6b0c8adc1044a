"""Convergence-analysis helpers and calibration residuals, on values worked out by hand."""

import json
import math

import numpy as np
import pytest

from analysis import calibrate
from analysis.calibrate import PROG, Measured, get, main, residuals, with_parameters
from analysis.shared.convergence import linear_fit, observed_rate
from diagrams.throw.scenario import default_scenario, load_scenario


def test_linear_fit_recovers_a_line_and_skips_misses():
    c = [0.130, 0.140, 0.150, 0.160]
    p = [0.5, 0.2, np.nan, -0.4]  # p = 0.5 − 30 (c − 0.130), with a miss at 150 ms
    slope, intercept = linear_fit(c, p)
    assert slope == pytest.approx(-30.0)
    assert intercept == pytest.approx(0.5 + 30 * 0.130)
    with pytest.raises(ValueError):
        linear_fit([0.1, 0.2], [np.nan, 1.0])


def test_observed_rate_is_the_geometric_mean_ratio_above_the_floor():
    # 0.28, 0.28·0.7, 0.28·0.49 and then a throw inside the 1 cm floor: the rate is 0.7.
    e = [0.28, 0.196, 0.1372, 0.005, 0.0001]
    assert observed_rate(e, floor=0.01) == pytest.approx(0.7)
    # Alternating signs (λ < 0): ratios −0.5, −0.5.
    assert observed_rate([0.4, -0.2, 0.1], floor=0.0) == pytest.approx(-0.5)
    assert math.isnan(observed_rate([0.001], floor=0.01))


def test_calibration_residuals_by_hand():
    m = Measured(commands=[0.138, 0.148], heights=[-0.62, -0.95], first_error=0.30,
                 slope=-33.0, J_hat=-100.0)
    # paper: e0 is 2 cm high; the slope should be 0.31·Ĵ = −31 m/s, it is −33: −2 m/s.
    assert residuals(m, "paper") == pytest.approx([2.0, -2.0])
    # paper-system: the slope should be −1.70 cm/ms = −17 m/s: −33 + 17 = −16 m/s.
    assert residuals(m, "paper-system") == pytest.approx([2.0, -16.0])


def test_calibration_parameters_round_trip_through_a_scenario():
    s = with_parameters(default_scenario(), [25.0, 0.035, 1 / 60.0])
    assert s.servo.kp == 25.0 and s.truth.link_inertia == 0.035
    assert s.truth.motor_no_load_speed == pytest.approx(60.0)
    assert get(s, "truth.inverse_no_load_speed") == pytest.approx(1 / 60.0)
    assert math.isinf(with_parameters(default_scenario(), [25.0, 0.035, 0.0]).truth.motor_no_load_speed)
    assert default_scenario().servo.kp != 25.0  # the base scenario is not modified


def test_the_calibration_script_fits_and_writes_a_loadable_scenario(tmp_path, capsys):
    out = tmp_path / "fitted.yaml"
    assert main(["--target", "paper", "--quick", "--start",
                 "analysis/calibration/start-paper.yaml", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary["written"] == str(out)
    assert math.isfinite(summary["first_error_cm"]) and summary["slope_cm_per_ms"] < 0
    evaluations = [json.loads(line) for line in lines[:-1]]
    assert len(evaluations) >= 4  # a start point and a finite-difference Jacobian at least
    # The fit's x is one of the evaluations, and its measurement is that evaluation's.
    at_fit = [e for e in evaluations if e["x"] == summary["x"]]
    assert at_fit, (summary["x"], [e["x"] for e in evaluations])
    for e in at_fit:
        assert e["first_error_cm"] == summary["first_error_cm"]
        assert e["slope_cm_per_ms"] == summary["slope_cm_per_ms"]
    text = out.read_text()
    assert text.startswith("# The `paper` scenario, fitted by")
    assert "--target paper --quick" in text
    fitted = load_scenario(out)
    assert fitted.name == "paper"
    assert fitted.servo.kp == pytest.approx(summary["x"][0])
    assert fitted.truth.link_inertia == pytest.approx(summary["x"][1])
    assert fitted.simulation.time_step == default_scenario().simulation.time_step  # not the quick step
    assert fitted.truth.camera_noise_sigma == default_scenario().truth.camera_noise_sigma


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith(f"{PROG}: error: ") and "Traceback" not in captured.err
    return line


def test_the_calibration_script_rejects_a_missing_start(capsys):
    assert main(["--target", "paper", "--start", "/nonexistent.yaml"]) == 2
    assert "not found" in _one_error_line(capsys)


def test_the_calibration_script_reports_bad_arguments_in_one_line(capsys):
    assert main(["--target", "nonsense"]) == 2
    assert "target" in _one_error_line(capsys)


def test_the_calibration_script_refuses_an_unwritable_out_before_fitting(capsys, tmp_path,
                                                                         monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("measured before --out was checked")
    monkeypatch.setattr(calibrate, "measure", refuse)
    regular = tmp_path / "a-file"
    regular.write_text("x\n")
    assert calibrate.main(["--target", "paper", "--quick", "--out", str(regular / "fit.yaml")]) == 2
    assert "--out" in _one_error_line(capsys)
    assert regular.read_text() == "x\n"
