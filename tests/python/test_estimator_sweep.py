"""The estimator's robustness sweep (`prnn-cosim estimator-sweep`, 1,000 draws, written by the
test command into target/estimator-sweep-check; PRNN_ESTIMATOR_SWEEP_DIR points elsewhere),
recomputed from its rows: the prior errors from the drawn model errors, the share of runs whose
final estimates of 1/l and 1/(l (m_c + m)) are closer to the truth than the prior, and its
Wilson interval with SciPy. The informed estimator (rls_mode 5) must reach 95 % on it; the
disturbance RLS it replaced (rls_mode 3) does not, so the target is a new one."""

import csv
import json
import math
import os
import pathlib

import numpy as np
import pytest
from scipy.stats import binomtest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SWEEP = pathlib.Path(os.environ.get("PRNN_ESTIMATOR_SWEEP_DIR",
                                    ROOT / "target" / "estimator-sweep-check"))

pytestmark = pytest.mark.skipif(
    not (SWEEP / "runs.csv").is_file(),
    reason=f"{SWEEP}/runs.csv is missing: run `prnn-cosim estimator-sweep --out {SWEEP}`",
)


def theta(m_c, m, l):
    """theta2 = 1/l and theta3 = 1/(l (m_c + m)) of the paper's regression."""
    return np.array([1.0 / l, 1.0 / (l * (m_c + m))])


TRUTH = theta(1.0, 0.1, 0.5)


@pytest.fixture(scope="module")
def rows():
    with open(SWEEP / "runs.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def summary():
    return json.loads((SWEEP / "summary.json").read_text())


def by_mode(rows, mode):
    return [r for r in rows if r["rls_mode"] == mode]


def test_every_draw_runs_both_estimators_on_the_same_draw(rows):
    a, b = by_mode(rows, "disturbance"), by_mode(rows, "informed")
    assert len(a) == len(b) >= 1000
    keys = ["draw", "model_error_m_c", "model_error_m", "model_error_l", "disturbance",
            "disturbance_value", "disturbance_time_or_omega", "noise", "x1"]
    for x, y in zip(a, b):
        assert [x[k] for k in keys] == [y[k] for k in keys]
    kinds = {r["disturbance"] for r in a}
    assert kinds == {"none", "constant", "step", "sine"}
    assert any(float(r["noise"]) > 0 for r in a) and any(float(r["noise"]) == 0 for r in a)


def test_the_prior_errors_follow_from_the_drawn_model_errors(rows):
    for r in rows:
        e = [float(r[k]) for k in ["model_error_m_c", "model_error_m", "model_error_l"]]
        assert all(-0.5 <= v <= 0.5 for v in e)
        prior = theta(1.0 * (1 + e[0]), 0.1 * (1 + e[1]), 0.5 * (1 + e[2]))
        expected = np.abs(prior - TRUTH) / TRUTH
        got = [float(r["prior_error_theta2"]), float(r["prior_error_theta3"])]
        np.testing.assert_allclose(got, expected, rtol=1e-12)


def share_closer(rows):
    closer = 0
    for r in rows:
        final = np.hypot(float(r["final_error_theta2"]), float(r["final_error_theta3"]))
        prior = np.hypot(float(r["prior_error_theta2"]), float(r["prior_error_theta3"]))
        ok = final < prior and r["fell"] == "false"
        assert ok == (r["closer"] == "true")
        closer += ok
    return closer, len(rows)


def test_the_informed_estimator_improves_on_the_prior_in_95_percent_of_the_runs(rows, summary):
    k, n = share_closer(by_mode(rows, "informed"))
    assert k / n >= 0.95, f"{k} / {n}"
    # The summary's interval is the Wilson score interval.
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    (informed,) = [m for m in summary["modes"] if m["mode"] == "informed"]
    assert informed["closer"]["count"] == k
    assert math.isclose(informed["closer"]["ci"][0], ci.low, rel_tol=1e-9)
    assert math.isclose(informed["closer"]["ci"][1], ci.high, rel_tol=1e-9)
    assert informed["fell"] == 0


def test_the_disturbance_rls_does_not_reach_the_target(rows):
    k3, n = share_closer(by_mode(rows, "disturbance"))
    k5, _ = share_closer(by_mode(rows, "informed"))
    assert k3 / n < 0.95, f"mode 3: {k3} / {n}"
    assert k5 > k3
