"""The command line's help, its behaviour and the master's guide (tools/cosim/README.md) say the
same: the controllers that `run --controller` accepts (the program's own list, from its error for
an unknown name) are the ones its --help lists and the guide's Controllers section names; the
plants `--plant` accepts are the ones help and guide give; `open-loop` says FMI 2.0 and 3.0 in
both places."""

import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER = ROOT / "target" / "release" / "prnn-cosim"
README = (ROOT / "tools" / "cosim" / "README.md").read_text()
SCENARIO = ROOT / "scenarios" / "regulation-0.5.toml"


def stderr_of(*args):
    r = subprocess.run([str(MASTER), *args], capture_output=True, text=True)
    assert r.returncode != 0
    return r.stderr


def help_of(command):
    r = subprocess.run([str(MASTER), command, "--help"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return " ".join(r.stdout.split())


def names(listing):
    """'a, b, c or d' -> ['a', 'b', 'c', 'd']."""
    return [n.strip() for n in re.split(r",| or ", listing) if n.strip()]


def section(title):
    start = README.index(title)
    end = README.index("\n#", start + len(title))
    return README[start:end]


def test_the_controllers_in_help_and_readme_are_the_ones_run_accepts():
    error = stderr_of("run", str(SCENARIO), "--controller", "bogus")
    accepted = names(re.search(r"use one of ([a-z, -]+)", error).group(1))
    assert len(accepted) >= 8 and "prnn-abc-robust" in accepted
    listed = re.search(r"--controller <CONTROLLER>.*?as the scenario sets it: ([a-z, -]+?) \(",
                       help_of("run")).group(1)
    assert names(listed) == accepted
    controllers = section("## Controllers")
    for name in accepted:
        assert f"`{name}`" in controllers, name


def test_the_plants_in_help_and_readme_are_the_ones_run_accepts():
    error = stderr_of("run", str(SCENARIO), "--plant", "rapeir", "--fmu",
                      str(ROOT / "target" / "fmu" / "PrnnAbc.fmu"))
    accepted = names(re.search(r"use ([a-z, ]+)$", error.strip()).group(1))
    assert accepted == ["analytic", "rapier", "both"]
    assert "The plant: analytic, rapier or both" in help_of("run")
    assert "(`analytic`, `rapier` or `both`)" in section("## Running one scenario")


def test_open_loop_says_both_fmi_versions_in_help_and_readme():
    assert "Runs any FMI 2.0 or 3.0 Co-Simulation FMU in open loop" in help_of("open-loop")
    assert "runs any FMI 2.0 or 3.0\nCo-Simulation FMU in open loop" in README
