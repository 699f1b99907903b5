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


@pytest.mark.parametrize("fmu", [FMU, FMU.parent / "fmi3" / "PrnnAbc.fmu"], ids=["fmi2", "fmi3"])
def test_enumeration_items_by_name_equal_their_values(tmp_path, fmu):
    """`--start rls_mode=robust` sets the item's value (2) in both FMI versions, the same run as
    `--start rls_mode=2`; a name that is no item is refused with the items listed."""
    def csv_of(start, out):
        r = subprocess.run([str(MASTER), "run", str(SCENARIO), "--fmu", str(fmu), "--out",
                            str(out), "--start", start], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return (out / "regulation-0.5-analytic.csv").read_text()
    by_name = csv_of("rls_mode=robust", tmp_path / "a")
    assert by_name == csv_of("rls_mode=2", tmp_path / "b")
    assert by_name != csv_of("rls_mode=0", tmp_path / "c")
    r = subprocess.run([str(MASTER), "run", str(SCENARIO), "--fmu", str(fmu), "--out",
                        str(tmp_path / "d"), "--start", "rls_mode=robst"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "off (0), paper (1), robust (2), disturbance (3)" in r.stderr, r.stderr


def test_a_scenario_file_names_an_enumeration_item(tmp_path):
    """`rls_mode = "off"` in a scenario's [controller] table is the item off (0): the same run
    as `rls_mode = 0`."""
    text = SCENARIO.read_text()
    assert "rls_mode = 0" in text
    runs = []
    for value in ['"off"', "0"]:
        scenario = tmp_path / f"named-{len(runs)}.toml"
        scenario.write_text(text.replace("rls_mode = 0", f"rls_mode = {value}"))
        out = tmp_path / f"out-{len(runs)}"
        r = subprocess.run([str(MASTER), "run", str(scenario), "--fmu", str(FMU), "--out",
                            str(out)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        runs.append((out / f"{scenario.stem}-analytic.csv").read_text())
    assert runs[0] == runs[1]


def test_without_fmu_it_finds_the_packaged_one_or_says_what_to_pass(tmp_path):
    """prnn-cosim never builds: without --fmu it takes $PRNN_COSIM_FMU_DIR, else target/fmu of
    the working directory, and if neither holds the FMU it says in one line what to pass."""
    import os
    env = {k: v for k, v in os.environ.items() if k != "PRNN_COSIM_FMU_DIR"}
    args = [str(MASTER), "run", str(SCENARIO), "--out", "out"]
    r = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 1
    message = r.stderr.strip()
    assert len(message.splitlines()) == 1, message
    assert "--fmu" in message and "PRNN_COSIM_FMU_DIR" in message and "cargo xtask fmu" in message
    assert not (tmp_path / "out").exists()
    r = subprocess.run(args, cwd=tmp_path, env={**env, "PRNN_COSIM_FMU_DIR": str(FMU.parent)},
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "regulation-0.5-analytic.csv").is_file()


def peak_kib(args):
    """The peak resident memory in KiB of the command `args`, run in a process of its own."""
    probe = ("import resource, subprocess, sys\n"
             "r = subprocess.run(sys.argv[1:], capture_output=True)\n"
             "assert r.returncode == 0, r.stderr\n"
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
    out = subprocess.run(["python3", "-c", probe, *args], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return int(out.stdout)


def test_a_long_run_streams_its_rows_in_bounded_memory(tmp_path):
    """Rows go to the CSV as they are made: ten times the points cost no more memory. Kept in
    memory, 180,000 more rows of 26 numbers would take about 45 MB."""
    peaks = {}
    for stop in (20, 200):
        scenario = tmp_path / f"long-{stop}.toml"
        scenario.write_text(SCENARIO.read_text().replace("stop_time = 5.0", f"stop_time = {stop}.0"))
        assert f"stop_time = {stop}.0" in scenario.read_text()
        out = tmp_path / f"out-{stop}"
        peaks[stop] = peak_kib([str(MASTER), "run", str(scenario), "--fmu", str(FMU),
                                "--out", str(out)])
        with open(out / f"long-{stop}-analytic.csv") as f:
            assert sum(1 for _ in f) == 1 + stop * 1000 + 1
        assert (out / f"long-{stop}.png").is_file()
    assert peaks[200] - peaks[20] < 8 * 1024, peaks
