"""`prnn-cosim run` treats every controller alike: the FMU as the scenario sets it and each of
`--controller`'s (the PRNN-ABC variants through the FMU, the baselines) print the same table
columns, give the same JSON keys with `--json`, fail (exit status 1) when the pole falls, take
`--start` the same way, and refuse a bad `--start` (an unknown name, a value out of its range,
u_min >= u_max) with the same message, which names the variable."""

import json
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER = ROOT / "target" / "release" / "prnn-cosim"
FMU = ROOT / "target" / "fmu" / "PrnnAbc.fmu"

# None: the FMU's own run; the rest are `--controller`'s names.
CONTROLLERS = [None, "prnn-abc-no-rls", "exact-qp", "saturated-backstepping", "lqr", "mpc",
               "prnn-abc-dob", "exact-qp-dob", "lqr-dob", "mpc-dob", "prnn-abc",
               "prnn-abc-disturbance-rls", "prnn-abc-robust", "prnn-abc-paper-rls",
               "lqr-adaptive"]
IDS = ["fmu" if c is None else c for c in CONTROLLERS]

BALANCED = """description = "Regulation from 0.2 rad"
stop_time = 1.0
step_size = 0.001

[initial]
x1 = 0.2

[controller]
u_min = -10.0
u_max = 10.0
"""

# From 1.4 rad with a 2 N bound no controller can hold the pole.
FALLING = """description = "A pole no controller can hold"
stop_time = 1.0
step_size = 0.001

[initial]
x1 = 1.4

[controller]
u_min = -2.0
u_max = 2.0
"""


def scenario(tmp_path, name, text):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def run(tmp_path, controller, scenario_path, *args):
    out = tmp_path / ("out-" + (controller or "fmu"))
    command = [str(MASTER), "run", str(scenario_path), "--fmu", str(FMU), "--out", str(out)]
    if controller is not None:
        command += ["--controller", controller]
    return subprocess.run(command + list(args), capture_output=True, text=True)


def table(stdout):
    """The header's columns and each row's number of fields."""
    lines = [line for line in stdout.splitlines() if line.strip()]
    header = lines[0].split()
    return header, [len(line.split()) for line in lines[1:]]


@pytest.fixture(scope="module")
def fmu_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fmu")
    balanced = run(tmp, None, scenario(tmp, "balanced", BALANCED))
    assert balanced.returncode == 0, balanced.stderr
    as_json = run(tmp, None, scenario(tmp, "balanced", BALANCED), "--json")
    assert as_json.returncode == 0, as_json.stderr
    return table(balanced.stdout), json.loads(as_json.stdout)


@pytest.mark.parametrize("controller", CONTROLLERS, ids=IDS)
def test_every_controller_prints_the_same_table_and_json(tmp_path, controller, fmu_run):
    (header, widths), objects = fmu_run
    r = run(tmp_path, controller, scenario(tmp_path, "balanced", BALANCED))
    assert r.returncode == 0, r.stderr
    assert "Outcome" not in r.stdout
    got_header, got_widths = table(r.stdout)
    assert got_header == header
    assert got_widths == widths and r.stdout.rstrip().endswith("balanced")
    r = run(tmp_path, controller, scenario(tmp_path, "balanced", BALANCED), "--json")
    assert r.returncode == 0, r.stderr
    (obj,) = json.loads(r.stdout)
    assert obj.keys() == objects[0].keys()
    assert obj["metrics"].keys() == objects[0]["metrics"].keys()
    assert obj["scenario"] == "balanced" and obj["plant"] == "analytic"
    assert obj["fell_at_s"] is None
    assert "wrote" in r.stderr and ".csv" in r.stderr


@pytest.mark.parametrize("controller", CONTROLLERS, ids=IDS)
def test_every_controller_fails_when_the_pole_falls(tmp_path, controller):
    falling = scenario(tmp_path, "falling", FALLING)
    r = run(tmp_path, controller, falling)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "FELL at t = " in r.stdout
    assert "falling: the pole fell (analytic at t = " in r.stderr, r.stderr
    r = run(tmp_path, controller, falling, "--json")
    assert r.returncode == 1
    (obj,) = json.loads(r.stdout)
    assert obj["fell_at_s"] is not None and obj["fell_at_s"] > 0.0
    assert obj["metrics"]["max_abs_x1"] >= 1.5707963267948966
    r = run(tmp_path, controller, falling, "--allow-fall")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("controller", CONTROLLERS, ids=IDS)
def test_every_controller_takes_a_start_value(tmp_path, controller):
    """`--start u_min=-3 --start u_max=3` (integer literals for Real variables) bound every
    controller's force; the scenario alone lets it reach 10 N."""
    balanced = scenario(tmp_path, "balanced", BALANCED)
    free = json.loads(run(tmp_path, controller, balanced, "--json").stdout)[0]["metrics"]
    r = run(tmp_path, controller, balanced, "--json", "--start", "u_min=-3", "--start", "u_max=3")
    assert r.returncode == 0, r.stderr
    bounded = json.loads(r.stdout)[0]["metrics"]
    assert free["max_abs_u"] > 3.0
    assert bounded["max_abs_u"] <= 3.0


@pytest.mark.parametrize("start, names", [
    ("c9=4", "c9"),
    ("c1=-1", "c1 = -1: must be in [1e-6, 1e6]"),
    ("u_min=20", "u_max = 10: must be > u_min = 20"),
    ("rls_mode=robst", "off (0), paper (1), robust (2)"),
    ("phi_start=2", "phi_start"),
], ids=["unknown", "out-of-range", "crossed-bounds", "no-item", "no-item-value"])
def test_a_bad_start_is_refused_alike_by_every_controller(tmp_path, start, names):
    balanced = scenario(tmp_path, "balanced", BALANCED)
    messages = set()
    for controller in CONTROLLERS:
        r = run(tmp_path, controller, balanced, "--start", start)
        assert r.returncode == 1, (controller, r.stdout)
        assert names in r.stderr, (controller, r.stderr)
        assert not (tmp_path / ("out-" + (controller or "fmu"))).exists()
        messages.add(r.stderr)
    assert len(messages) == 1, messages
