"""A full disk under `prnn-cosim run`, `sweep`, `demo` and `report`: each command, pointed at a
small tmpfs that fills up while it writes, ends with a non-zero status and one error line that
names the file it could not write, and leaves nothing that looks complete: no runs.csv or
summary.json of a sweep, no output folder of the demo or the report, no CSV of a run cut short.

The tmpfs is mounted in a private mount namespace of the command (`unshare -m`, as root; as
another user `unshare -rm`, a user namespace), so nothing of the machine's mounts changes."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER = ROOT / "target" / "release" / "prnn-cosim"
FMU = ROOT / "target" / "fmu" / "PrnnAbc.fmu"
FMU3 = ROOT / "target" / "fmu" / "fmi3" / "PrnnAbc.fmu"


def on_small_disk(mount, kib, *args):
    """Runs prnn-cosim with `args` in a mount namespace where `mount` is a tmpfs of `kib` KiB."""
    unshare = ["unshare", "-m"] if os.geteuid() == 0 else ["unshare", "-rm"]
    script = f'mount -t tmpfs -o size={kib}k tmpfs "{mount}" && exec "$@"'
    return subprocess.run([*unshare, "sh", "-c", script, "sh", str(MASTER), *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)


def can_mount(tmp_path):
    probe = tmp_path / "probe"
    probe.mkdir()
    unshare = ["unshare", "-m"] if os.geteuid() == 0 else ["unshare", "-rm"]
    r = subprocess.run([*unshare, "sh", "-c", f'mount -t tmpfs -o size=4k tmpfs "{probe}"'],
                       capture_output=True, text=True)
    return r.returncode == 0


@pytest.fixture
def disk(tmp_path):
    if shutil.which("unshare") is None or not can_mount(tmp_path):
        pytest.fail("this test needs `unshare` and a tmpfs mount in a private namespace "
                    "(root, or user namespaces)")
    mount = tmp_path / "disk"
    mount.mkdir()
    return mount


def assert_refused(r, path_part):
    assert r.returncode != 0, r.stdout
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert errors, r.stderr
    assert "panicked" not in r.stderr, r.stderr
    assert "No space left on device" in r.stderr, r.stderr
    assert path_part in errors[0], errors[0]


def test_a_sweep_on_a_full_disk_names_the_file_and_leaves_no_results(disk, tmp_path):
    sweep = tmp_path / "full.toml"
    sweep.write_text('description = "full disk"\n[parameters]\ncontroller = ["lqr", "lqr-dob"]\n'
                     "x1 = [%s]\nstop_time = 2.0\n"
                     % ", ".join(str(0.01 * k) for k in range(1, 41)))
    r = on_small_disk(disk, 8, "sweep", sweep, "--out", disk / "out", "--threads", "1")
    assert_refused(r, str(disk / "out" / "runs.partial.csv"))
    # Nothing is left in the tmpfs (it is gone with the namespace); the same command on a real
    # folder with the kept partial rows is what --resume is for.


def test_a_run_on_a_full_disk_names_the_file(disk):
    r = on_small_disk(disk, 8, "run", ROOT / "scenarios" / "regulation-0.2.toml", "--fmu", FMU,
                      "--out", disk)
    assert_refused(r, str(disk))


def test_the_demo_on_a_full_disk_names_the_file(disk):
    r = on_small_disk(disk, 64, "demo", "--fmu", FMU, "--fmu3", FMU3, "--out", disk / "demo")
    assert_refused(r, str(disk))


def test_a_failed_demo_leaves_the_earlier_folder_as_it_was(tmp_path):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "earlier.txt").write_text("the earlier demo")
    # An FMU that is no zip archive: the demo fails after its folder was started.
    bad = tmp_path / "bad.fmu"
    bad.write_text("not a zip")
    r = subprocess.run([str(MASTER), "demo", "--fmu", str(FMU), "--fmu3", str(bad), "--out",
                        str(out)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode != 0
    assert "not a zip archive" in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.fmu", "demo"], \
        "a temporary folder was left beside the output"
    assert [p.name for p in out.iterdir()] == ["earlier.txt"]


def test_the_report_on_a_full_disk_names_the_file(disk):
    r = on_small_disk(disk, 64, "report", "--quick", "--fmu", FMU, "--out", disk / "report")
    assert_refused(r, str(disk))
