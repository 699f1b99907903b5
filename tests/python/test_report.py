"""The report's numbers against the data they cite, and its statistics recomputed independently.

The test command writes the quick report into target/report-check (`prnn-cosim report --quick`);
PRNN_REPORT_DIR points elsewhere. Every number of the headline's and the claims' prose is listed
in citations.json with the datum it shows; here each datum is looked up in its file and printed
again with the report's rule, every measured-looking number of that prose must be one of them,
and the sign tests, Wilson intervals and the ordering of the region maps are recomputed from the
raw rows with SciPy and NumPy.
"""

import csv
import json
import math
import os
import pathlib
import re

import numpy as np
import pytest
from scipy.stats import binomtest, bootstrap

import reference as ref

ROOT = pathlib.Path(__file__).resolve().parents[2]
REPORT = pathlib.Path(os.environ.get("PRNN_REPORT_DIR", ROOT / "target" / "report-check"))

pytestmark = pytest.mark.skipif(
    not (REPORT / "REPORT.md").is_file(),
    reason=f"{REPORT}/REPORT.md is missing: run `prnn-cosim report --quick --out {REPORT}`",
)


def sig3(v):
    """The report's number format: 3 significant digits, 2-digit mantissa exponent form below
    1e-3 and from 1e4, `inf`, `-` for NaN."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "inf"
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        mantissa, exponent = f"{v:.2e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    digits = max(0, 2 - math.floor(math.log10(abs(v))))
    return f"{v:.{digits}f}"


def lookup(data, path):
    """Resolves `/`-separated parts: consecutive `key=value` selectors pick the one entry of a
    list that matches them all; other parts are list indices or field names."""
    parts = path.split("/")
    i = 0
    while i < len(parts):
        if "=" in parts[i]:
            matches = data
            while i < len(parts) and "=" in parts[i]:
                key, value = parts[i].split("=", 1)
                matches = [x for x in matches if same(x.get(key), value)]
                i += 1
            assert len(matches) == 1, f"{path}: selects {len(matches)} entries"
            data = matches[0]
            continue
        data = data[int(parts[i])] if isinstance(data, list) else data[parts[i]]
        i += 1
    return data


def same(field, text):
    if isinstance(field, (int, float)) and not isinstance(field, bool):
        return float(text) == float(field)
    return str(field) == text


def printed(value, fmt):
    if fmt == "sig3":
        return sig3(value)
    if fmt == "pct0":
        return f"{100 * value:.0f}"
    if fmt == "pct1":
        return f"{100 * value:.1f}"
    if fmt == "int":
        return str(int(value))
    raise AssertionError(f"unknown format {fmt}")


def prose(md):
    """The paragraphs of the headline and of the claims section that start with a bold title."""
    paragraphs = []
    for section in ["## Headline", "## The paper's claims against the numbers"]:
        start = md.index(section)
        end = md.find("\n## ", start + 3)
        body = md[start:end if end >= 0 else len(md)]
        paragraphs += [p for p in body.split("\n\n") if p.startswith("**")]
    return paragraphs


@pytest.fixture(scope="module")
def report():
    md = (REPORT / "REPORT.md").read_text()
    citations = json.loads((REPORT / "citations.json").read_text())
    return md, citations


CONTROLLERS = ["prnn-abc-no-rls", "exact-qp", "saturated-backstepping", "lqr", "mpc",
               "prnn-abc-dob", "exact-qp-dob", "lqr-dob", "mpc-dob", "prnn-abc",
               "prnn-abc-disturbance-rls", "prnn-abc-robust", "prnn-abc-paper-rls", "lqr-adaptive"]


def test_every_section_file_and_row_is_there(report):
    md, _ = report
    for section in ["## Controllers", "## Headline", "## Settling time against effort",
                    "## Every shipped scenario", "## Regions of attraction",
                    "## The cost of the network's lag", "## Robustness over Monte-Carlo samples",
                    "### nominal", "### noise", "### delay", "### nominal-prnn-abc-speed",
                    "### delay-lqr-speed", "## Tracking against effort over the gain",
                    "## Measurement delay from 1 to 50 ms", "## The network rate of `prnn-abc`",
                    "**Asymptotic stability", "**Optimal control effort",
                    "**Constraint satisfaction", "**Fast convergence of the network",
                    "**Adaptation", "## Reproducing"]:
        assert section in md, section
    for name in ["headline.md", "results.json", "roa.json", "lag.json", "robustness.json",
                 "tuning.json", "tuning-pareto.png", "sensitivity.json", "cost.json",
                 "network-lag.png", "controllers-regulation-0.5.png",
                 "region-of-attraction-prnn-abc.png",
                 "region-of-attraction-prnn-abc-model-error--50.png",
                 "region-of-attraction-lqr-dob-model-error-+50.png",
                 "region-of-attraction-mpc-disturbance-2.png",
                 "robustness/nominal/runs.csv", "robustness/noise/summary.json",
                 "robustness/delay/runs.csv", "robustness/nominal-prnn-abc-speed/runs.csv",
                 "robustness/noise-lqr-speed/runs.csv", "front.json", "effort-front.png",
                 "delay.json"]:
        assert (REPORT / name).is_file(), name
    results = json.loads((REPORT / "results.json").read_text())
    scenarios = sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml"))
    keys = {(r["scenario"], r["controller"], r["plant"]) for r in results}
    assert len(results) == len(keys) == len(scenarios) * len(CONTROLLERS) * 2
    assert keys == {(s, c, p) for s in scenarios for c in CONTROLLERS for p in ["analytic", "rapier"]}
    for r in results:
        # The MPC's bound is a constraint of its QP: its raw command never leaves it.
        if r["controller"].startswith("mpc"):
            assert r["time_outside_bound"] == 0.0, r
    # A table that would repeat another is replaced by a sentence saying so.
    tables = [t for t in md.split("### ") if "| controller | plant | fell |" in t]
    bodies = ["\n".join(line for line in t.splitlines() if line.startswith("| `")) for t in tables]
    assert len(bodies) == len(set(bodies))
    costs = json.loads((REPORT / "cost.json").read_text())
    assert [c["controller"] for c in costs] == CONTROLLERS
    assert all(c["ns_per_period"] > 0 for c in costs)


def test_every_cited_number_is_its_datum(report):
    md, citations = report
    assert len(citations) >= 15
    text = "\n\n".join(prose(md))
    files = {}
    for c in citations:
        data = files.setdefault(c["file"], json.loads((REPORT / c["file"]).read_text()))
        value = lookup(data, c["path"])
        assert printed(value, c["format"]) == c["text"], c
        assert c["text"] in text, c


def test_every_measured_number_of_the_prose_is_cited(report):
    md, citations = report
    cited = {c["text"] for c in citations}
    # Numbers with a decimal point or an exponent, not part of a name (regulation-0.2, B.2).
    pattern = re.compile(r"(?<![\w.\-])-?\d+\.\d+(?:e-?\d+)?(?![\w.])|(?<![\w.\-])\d+e-?\d+")
    for paragraph in prose(md):
        for number in pattern.findall(paragraph):
            assert number in cited, f"{number} in: {paragraph[:120]}..."


# The statistics are checked on the quick report and on the shipped full one (docs/report), whose
# samples are large enough for the bootstrap comparison with SciPy.
FOLDERS = [REPORT, ROOT / "docs" / "report"]


def rows(sample, folder=REPORT):
    with open(folder / "robustness" / sample / "runs.csv") as f:
        return list(csv.DictReader(f))


FALL_PENALTY = math.pi / 2  # rad: a fallen run's error in the means over every run


@pytest.mark.parametrize("folder", FOLDERS, ids=["quick", "docs"])
def test_paired_counts_and_intervals_from_the_raw_rows(folder):
    summary = json.loads((folder / "robustness.json").read_text())
    assert {s["tuning"]["name"] for s in summary} == {"defaults", "prnn-abc-speed", "lqr-speed"}
    for sample in summary:
        runs = rows(sample["name"], folder)
        by = {}
        # A sample's runs come in draws of one run per controller, in run-id order.
        controllers = [c["controller"] for c in sample["controllers"]]
        for r in runs:
            draw = int(r["id"]) // len(controllers)
            err = FALL_PENALTY if r["fell"] == "true" or r["rms_error_after_5s"] in ("NaN", "") \
                else float(r["rms_error_after_5s"])
            by.setdefault(r["controller"], {})[draw] = (err, r)
        ours = by["prnn-abc"]
        for c in sample["controllers"]:
            mine = by[c["controller"]]
            n = len(mine)
            assert c["runs"] == n
            ok = sum(1 for e, r in mine.values()
                     if r["fell"] == "false" and float(r["balance_time"]) <= 5.0)
            assert c["balanced"] == ok
            fell = sum(1 for _, r in mine.values() if r["fell"] == "true")
            assert c["fell"] == fell
            for k, (lo, hi) in [(ok, c["balanced_ci"]), (fell, c["fell_ci"])]:
                ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
                assert abs(lo - ci.low) < 1e-9 and abs(hi - ci.high) < 1e-9, c
            standing = [float(r["rms_error_after_5s"]) for _, r in mine.values()
                        if r["fell"] == "false" and math.isfinite(float(r["rms_error_after_5s"]))]
            if standing:
                assert abs(c["mean_rms"] - np.mean(standing)) <= 1e-12 * abs(np.mean(standing))
                assert c["mean_rms_ci"][0] <= c["mean_rms"] <= c["mean_rms_ci"][1]
            every = [e for e, _ in mine.values()]
            assert abs(c["mean_rms_all"] - np.mean(every)) <= 1e-12 * np.mean(every), c
            assert c["mean_rms_all_ci"][0] <= c["mean_rms_all"] <= c["mean_rms_all_ci"][1]
            if c["controller"] == "prnn-abc":
                assert c["versus_prnn_abc"] is None
                continue
            better = sum(1 for d, (e, _) in mine.items() if ours[d][0] < e)
            worse = sum(1 for d, (e, _) in mine.items() if e < ours[d][0])
            v = c["versus_prnn_abc"]
            assert (v["prnn_abc_better"], v["other_better"]) == (better, worse), c
            if better + worse:
                p = binomtest(better, better + worse, 0.5).pvalue
                assert abs(v["p_value"] - p) <= 1e-9 * max(p, 1e-300), (v, p)
            # The effect size: the median of the paired ratios, and its percentile-bootstrap
            # interval against SciPy's (another generator: agreement to a share of the width).
            ratios = np.array([1.0 if e == ours[d][0] else e / ours[d][0]
                               for d, (e, _) in mine.items()])
            assert v["median_ratio"] == pytest.approx(np.median(ratios), rel=1e-12), c
            lo, hi = v["median_ratio_ci"]
            assert lo <= v["median_ratio"] <= hi
            if len(ratios) >= 100 and hi > lo:
                ref_ci = bootstrap((ratios,), np.median, n_resamples=2000, method="percentile",
                                   random_state=np.random.default_rng(1)).confidence_interval
                width = hi - lo
                assert abs(lo - ref_ci.low) <= 0.25 * width, (c["controller"], lo, ref_ci)
                assert abs(hi - ref_ci.high) <= 0.25 * width, (c["controller"], hi, ref_ci)


@pytest.mark.parametrize("folder", FOLDERS, ids=["quick", "docs"])
def test_matched_samples_run_at_the_matched_gains(folder):
    """Each matched sample's runs use the gain its tuning found, and at least one controller's
    gain differs from the default (a matched sample at the default gains fails here)."""
    tuning = json.loads((folder / "tuning.json").read_text())
    summary = json.loads((folder / "robustness.json").read_text())
    found = {"prnn-abc-speed": {p["controller"]: p for p in tuning["matched"]},
             "lqr-speed": {p["controller"]: p for p in tuning["matched_fast"]}}
    for target, key in [("prnn-abc-speed", "target_settling_time"),
                        ("lqr-speed", "fast_target_settling_time")]:
        for p in found[target].values():
            assert abs(p["settling_time"] - tuning[key]) <= 0.02 * tuning[key], p
    for sample in summary:
        name = sample["tuning"]["name"]
        for c in sample["controllers"]:
            column = "lqr_r" if c["gain_name"] == "r" else "c1"
            default = 0.01 if column == "lqr_r" else 5.0
            gains = {float(r[column]) for r in rows(sample["name"], folder)
                     if r["controller"] == c["controller"]}
            assert gains == {c["gain"]}, (sample["name"], c["controller"], gains)
            if column == "c1":
                assert {float(r["c2"]) for r in rows(sample["name"], folder)
                        if r["controller"] == c["controller"]} == {c["gain"]}
            if name == "defaults":
                assert c["gain"] == default, c
            else:
                assert c["gain"] == found[name][c["controller"]]["gain"], (name, c)
        if name != "defaults":
            assert any(c["gain"] != (0.01 if c["gain_name"] == "r" else 5.0)
                       for c in sample["controllers"]), sample["name"]
    # The LQR-speed tuning is faster than prnn-abc's: every backstepping gain is higher there.
    for c, p in found["lqr-speed"].items():
        if p["gain_name"] == "c1 = c2" and c in found["prnn-abc-speed"]:
            assert p["gain"] > found["prnn-abc-speed"][c]["gain"], c


def saved_by_full_force(x1, x2, side, u_max=10.0, h=1e-3):
    """Whether the full force that opposes a fall to `side` (+1: positive angles) turns the pole
    back before it passes that side's saturated equilibrium: the pole alone (eq. 1-3, the cart
    free), RK4 at 1 ms, the plant's parameters."""
    p = dict(g=9.8, m_c=1.0, m=0.1, l=0.5)
    u = -side * u_max  # B > 0: a negative force opposes a positive lean
    x1e = side * math.atan(u_max / (p["g"] * (p["m_c"] + p["m"])))

    def f(z):
        a, b = ref.model_ab(z[0], z[1], **p)
        return np.array([z[1], a + b * u])

    z = np.array([x1, x2], dtype=float)
    for _ in range(20000):
        if side * z[1] < 0 and side * (z[0] - x1e) < 0:
            return True
        if abs(z[0]) >= math.pi / 2:
            return False
        k1 = f(z)
        k2 = f(z + 0.5 * h * k1)
        k3 = f(z + 0.5 * h * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return False


def test_region_maps_are_oriented_and_bounded_by_the_physics():
    """Cell [row][column] of a map is the run from (x1[column], x2[row]). The recoverable set is
    recomputed here cell by cell by full-force runs of the pole (neither side's full opposing
    force loses it), and no controller balances a cell outside it: a transposed map would put
    balanced cells where the pole cannot be saved."""
    maps = json.loads((REPORT / "roa.json").read_text())
    x1, x2 = maps[0]["x1"], maps[0]["x2"]
    expected = [[abs(a) < math.pi / 2 and saved_by_full_force(a, b, +1)
                 and saved_by_full_force(a, b, -1) for a in x1] for b in x2]
    assert any(map(any, expected)) and not all(map(all, expected))
    for m in maps:
        assert len(m["balanced"]) == len(m["x2"])
        assert all(len(r) == len(m["x1"]) for r in m["balanced"])
        if m["disturbance"] != 0:
            continue
        assert (m["x1"], m["x2"]) == (x1, x2)
        assert m["recoverable"] == expected, m["controller"]
        outside = [(x1[c], x2[r]) for r in range(len(x2)) for c in range(len(x1))
                   if m["balanced"][r][c] and not expected[r][c]]
        assert not outside, (m["controller"], outside)
