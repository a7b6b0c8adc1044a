"""analysis.aim_2d in quick mode: a full m = 2 session of each learner for three model errors,
J against Ĵ, the eigenvalues of I − Ĵ⁻¹J against the observed contraction."""

import json

import numpy as np
import pytest

from analysis import aim_2d
from diagrams.logs import attempt_log_lines
from systems.learners.memo import fixed_model_eigenvalues


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("aim_2d")
    assert aim_2d.main(["--quick", "--quiet", "--out", str(out)]) == 0
    assert (out / "aim_2d.png").stat().st_size > 10_000
    lines = attempt_log_lines(out / "aim_2d.throws.jsonl.xz")
    return json.loads((out / "aim_2d.json").read_text()), lines


def test_three_model_errors_and_their_eigenvalues(data):
    data, lines = data
    cases = data["cases"]
    assert len(cases) >= 3 and data["quick"] is True
    budget = data["throw_budget"]
    # per case: 4 central-difference throws at c0, 4 more at c* unless c* is c0 (the refined
    # session did not converge), and both sessions' throws, those they share (the same
    # command and seed: the refined learner's first m + 1 = 3 are fixed-model steps) once
    for c in cases:
        f, r = c["sessions"]["fixed"], c["sessions"]["refined"]
        shared = [a for a in zip(f["n"], f["command_ms"], f["azimuth_deg"])
                  if a in zip(r["n"], r["command_ms"], r["azimuth_deg"])]
        assert [n for n, *_ in shared] == [0, 1, 2]
        assert c["throws_simulated"] == (4 * (1 + c["c_star_converged"]) + len(f["n"]) + len(r["n"])
                                         - len(shared))
        if not c["c_star_converged"]:
            assert c["at"]["c_star"] == c["at"]["c0"]
    assert len(lines) == data["throws_simulated"] == sum(c["throws_simulated"] for c in cases)
    for c in cases:
        for where in ("c0", "c_star"):
            local = c["at"][where]
            lam = fixed_model_eigenvalues(local["J"], local["J_hat"])
            assert np.allclose(sorted(np.abs(lam)), sorted(abs(complex(*z))
                                                           for z in local["eigenvalues"]))
            # Ĵ's lateral row is (0, X_p / cos² ψ); the real one nearly so
            assert local["J_hat"][1][0] == 0.0
    stable, unstable = cases[:2], cases[2]
    for c in stable:
        assert c["spectral_radius"] < 1
        assert abs(c["observed_contraction"] - c["spectral_radius"]) < 0.15
        assert c["sessions"]["refined"]["stop_reason"] == "converged"
        assert len(c["sessions"]["fixed"]["n"]) <= budget
    assert unstable["spectral_radius"] > 1 and unstable["observed_contraction"] > 1
    assert unstable["sessions"]["fixed"]["stop_reason"] == "diverged"  # it stops itself
    # the real lateral slope is 1/k = 2.5 times the model's with an encoder scale k = 0.4
    J, J_hat = unstable["at"]["c0"]["J"], unstable["at"]["c0"]["J_hat"]
    assert J[1][1] / J_hat[1][1] == pytest.approx(2.5, rel=0.05)


def test_paths_on_the_plate_face(data):
    data, _ = data
    for c in data["cases"]:
        for s in c["sessions"].values():
            assert len(s["hit_cm"]) == len(s["n"]) == len(s["azimuth_deg"])
            for hit, e in zip(s["hit_cm"], s["error_cm"]):
                assert np.allclose(np.subtract(hit, data["target_cm"]), e, atol=1e-9)


def test_the_seed_study(tmp_path, monkeypatch):
    monkeypatch.setattr(aim_2d, "QUICK_CASES", aim_2d.CASES[:1])
    assert aim_2d.main(["--quick", "--quiet", "--out", str(tmp_path), "--seeds", "2",
                        "--throws", "3", "--camera-noise-cm", "1"]) == 0
    data = json.loads((tmp_path / "aim_2d.json").read_text())
    study = data["seed_study"]
    assert study["seeds"] == [0, 1000] and data["camera_noise_cm"] == 1.0
    for method, ks in study["throws_to_success"].items():
        assert len(ks) == 2
        assert study["median"][method] == np.median([4 if k is None else k for k in ks])
        # seed 0's session is the case's own (the same task and seed), made once
        assert ks[0] == data["cases"][0]["sessions"][method]["throws_to_success"]
    assert len(attempt_log_lines(tmp_path / "aim_2d.throws.jsonl.xz")) == data["throws_simulated"]


def test_the_tolerance_drawn_is_the_success_tests_square():
    # success is ‖e‖∞ ≤ tol: the region is the square |Δy|, |Δz| ≤ tol, corner (x − tol, y − tol)
    square = aim_2d._square(30.0, -90.0, 2.0)
    assert (square.get_x(), square.get_y(), square.get_width(), square.get_height()) == (
        28.0, -92.0, 4.0, 4.0)
