"""`prnn-cosim run` tells the truth about a run: a table of the figures, a fallen pole is a
failure (exit status 1, one line that names the scenario, the plant and the time) unless
`--allow-fall`, and `--json` gives the same figures to scripts. The time of the fall is checked
against the run's own CSV (the first row where |plant.x1| reaches pi/2)."""

import csv
import json
import math
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER = ROOT / "target" / "release" / "prnn-cosim"
FMU = ROOT / "target" / "fmu" / "PrnnAbc.fmu"
SCENARIO = ROOT / "scenarios" / "regulation-0.5.toml"
# A bound the wrong way round for the pole: the force can only push towards -x.
FALLING = ["--start", "u_max=-5", "--start", "u_min=-20"]


def run(tmp_path, *args):
    return subprocess.run([str(MASTER), "run", str(SCENARIO), "--fmu", str(FMU), "--out",
                           str(tmp_path), *args], capture_output=True, text=True)


def first_fall(csv_path):
    with open(csv_path) as f:
        for row in csv.DictReader(f):
            if not abs(float(row["plant.x1"])) < math.pi / 2:
                return float(row["time"])
    return None


def test_a_balanced_run_succeeds_and_prints_a_table(tmp_path):
    r = run(tmp_path, "--plant", "both")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].split()[:2] == ["scenario", "plant"]
    assert len(lines) == 3 and all(line.endswith("balanced") for line in lines[1:])
    assert "RunMetrics" not in r.stdout
    for plant in ("analytic", "rapier"):
        assert first_fall(tmp_path / f"regulation-0.5-{plant}.csv") is None


def test_a_fallen_run_fails_and_says_when(tmp_path):
    r = run(tmp_path, *FALLING)
    assert r.returncode == 1
    t = first_fall(tmp_path / "regulation-0.5-analytic.csv")
    assert t is not None and 0.0 < t < 10.0
    error = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert len(error) == 1, r.stderr
    assert "regulation-0.5" in error[0] and "analytic" in error[0] and "fell" in error[0]
    assert f"t = {t} s" in error[0] and "--allow-fall" in error[0]
    assert f"FELL at t = {t} s" in r.stdout


@pytest.mark.parametrize("flags", [["--allow-fall"], ["--allow-fall", "--json"]])
def test_allow_fall_accepts_it_and_json_reports_it(tmp_path, flags):
    r = run(tmp_path, *FALLING, *flags)
    assert r.returncode == 0, r.stderr
    t = first_fall(tmp_path / "regulation-0.5-analytic.csv")
    if "--json" in flags:
        (obj,) = json.loads(r.stdout)
        assert obj["scenario"] == "regulation-0.5" and obj["plant"] == "analytic"
        assert obj["fell_at_s"] == t
        assert obj["metrics"]["max_abs_x1"] >= math.pi / 2
    else:
        assert f"FELL at t = {t} s" in r.stdout
