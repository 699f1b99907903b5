"""The law on a microcontroller equals the law in the FMU, sample for sample, to the bit.

The firmware (`firmware/`, built for a Cortex-M4F, `thumbv7em-none-eabihf`, by the test command)
runs the closed loops of `prnn_abc::sil` with the `no_std` controller core and the analytic plant,
both in f64, on QEMU's `mps2-an386` board (a Cortex-M4), and prints every sample through
semihosting in C99 hex floats. Three witnesses of the same loops must agree in every value:
- the firmware in QEMU;
- the same core built for the host with its standard library (`examples/sil.rs`);
- the master driving the packaged x86-64 FMU, FMI 2.0 and FMI 3.0 (`prnn-cosim run`), with the
  same scenario: `scenarios/regulation-0.2.toml`, and for the adaptive case a scenario file
  written here with the controller's model at 1.5 times the plant's and d = 0.1 sin 2t.

QEMU runs with `-icount shift=0`: its virtual clock advances 1 ns per instruction, so the
firmware's SysTick counts become instruction counts, calibrated against a loop of known length.
The figures (instructions per period, stack, flash and RAM) are written to
target/firmware/figures.json for firmware/README.md.
"""

import csv
import json
import subprocess

import pytest

from conftest import ROOT

FIRMWARE = ROOT / "firmware" / "target" / "thumbv7em-none-eabihf" / "release" / "prnn-abc-firmware"
HOST = ROOT / "target" / "release" / "examples" / "sil"
COSIM = ROOT / "target" / "release" / "prnn-cosim"
QEMU = ["qemu-system-arm", "-M", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor",
        "none", "-semihosting-config", "enable=on,target=native",
        "-icount", "shift=0,align=off,sleep=off", "-kernel"]
COLUMNS = ["time", "u", "u_prnn", "u_qp", "phi", "S1", "S2", "V", "theta1_hat", "theta2_hat",
           "theta3_hat", "d_hat", "plant.x1", "plant.x2", "plant.xc", "plant.vc"]
ADAPTIVE_SCENARIO = """description = "The adaptive case of prnn_abc::sil"
stop_time = 5.0
step_size = 0.001

[initial]
x1 = 0.2

[controller]
u_min = -10.0
u_max = 10.0
m_c = 1.5
m = 0.15
l = 0.75

[disturbance]
kind = "sine"
amplitude = 0.1
omega = 2.0
"""


def parse(text):
    """{case: (sample lines, other lines)} of a firmware or host printout."""
    cases, other, current = {}, [], None
    for line in text.splitlines():
        if line.startswith("case "):
            current = line.split()[1]
            cases[current] = []
        elif current is not None and line.startswith(("0x", "-0x")):
            cases[current].append(line)
        else:
            other.append(line)
    return cases, other


@pytest.fixture(scope="module")
def firmware_run():
    assert FIRMWARE.is_file(), f"{FIRMWARE} is missing: the test command builds it"
    r = subprocess.run(QEMU + [str(FIRMWARE)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"QEMU exit {r.returncode}:\n{r.stderr[-2000:]}"
    return parse(r.stdout)


@pytest.fixture(scope="module")
def host_run():
    assert HOST.is_file(), f"{HOST} is missing: cargo build --release -p prnn-abc --example sil"
    r = subprocess.run([str(HOST)], capture_output=True, text=True, check=True)
    return parse(r.stdout)


def test_the_firmware_prints_the_host_trajectory_to_the_bit(firmware_run, host_run):
    fw, _ = firmware_run
    host, _ = host_run
    assert sorted(fw) == sorted(host) == ["adaptive", "regulation-0.2"]
    for case in host:
        assert len(host[case]) == 5001
        for k, (a, b) in enumerate(zip(host[case], fw[case])):
            assert a == b, f"{case}, sample {k}:\n  host:     {a}\n  firmware: {b}"
        assert len(fw[case]) == len(host[case])
    # The comparison is of loops that did something: the pole came up, the estimates moved.
    last = [float.fromhex(v) for v in host["adaptive"][-1].split()]
    assert abs(last[12]) < 0.01 and float.fromhex(host["adaptive"][0].split()[12]) == 0.2
    assert last[9] != float.fromhex(host["adaptive"][0].split()[9])


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("case", ["regulation-0.2", "adaptive"])
def test_the_fmu_through_the_master_gives_the_same_trajectory(case, version, host_run, tmp_path):
    host, _ = host_run
    if case == "regulation-0.2":
        scenario = ROOT / "scenarios" / "regulation-0.2.toml"
    else:
        scenario = tmp_path / "adaptive.toml"
        scenario.write_text(ADAPTIVE_SCENARIO)
    fmu = ROOT / "target" / "fmu" / ("PrnnAbc.fmu" if version == "2.0" else "fmi3/PrnnAbc.fmu")
    out = tmp_path / "run"
    subprocess.run([str(COSIM), "run", str(scenario), "--plant", "analytic", "--fmu", str(fmu),
                    "--out", str(out)], check=True, capture_output=True, text=True)
    (csv_file,) = out.glob("*-analytic.csv")
    rows = list(csv.DictReader(open(csv_file)))
    assert len(rows) == len(host[case])
    for k, (row, line) in enumerate(zip(rows, host[case])):
        want = [float.fromhex(v) for v in line.split()]
        got = [float(row[c]) for c in COLUMNS]
        assert got == want, f"{case}, FMI {version}, sample {k}"


def test_the_plant_replay_of_the_law_figure_follows_the_closed_loop(firmware_run):
    """The law's instruction count is the closed loop's less a loop of the plant alone that replays
    the closed loop's forces: that subtraction is the law's only if the replayed plant ends where
    the closed loop's did, to the bit (a plant run without force, or on other forces, falls)."""
    samples, other = firmware_run
    replays = {w[1]: [float.fromhex(v) for v in w[2:]] for w in (l.split() for l in other)
               if w and w[0] == "replay"}
    assert sorted(replays) == ["adaptive", "regulation-0.2"]
    for case, end in replays.items():
        last = [float.fromhex(v) for v in samples[case][-1].split()]
        assert end == last[12:16], f"{case}: replay ended at {end}, the closed loop at {last[12:16]}"


def test_figures_of_the_firmware(firmware_run):
    """Instructions per period (calibrated), stack per period and the image's size; written to
    target/firmware/figures.json. The calibration must find the 40 instructions per SysTick tick
    that -icount shift=0 and the board's 25 MHz clock imply, or the counts mean nothing."""
    _, other = firmware_run
    ticks = {}
    calibration = None
    for line in other:
        w = line.split()
        if w and w[0] == "ticks":
            ticks[w[1]] = dict(loop=int(w[2]), plant=int(w[3]), periods=int(w[4]), stack=int(w[6]))
        elif w and w[0] == "calibration":
            calibration = int(w[1]) / int(w[2])
    assert calibration == pytest.approx(40.0, rel=1e-3), calibration
    size = subprocess.run(["size", "-A", str(FIRMWARE)], capture_output=True, text=True,
                          check=True).stdout
    sections = {w[0]: int(w[1]) for w in (l.split() for l in size.splitlines()) if len(w) >= 3
                and w[1].isdigit()}
    flash = sum(sections.get(s, 0) for s in [".vector_table", ".text", ".rodata", ".data"])
    ram = sum(sections.get(s, 0) for s in [".data", ".bss", ".uninit"])
    figures = {"instructions_per_tick": calibration, "flash_bytes": flash, "static_ram_bytes": ram}
    for case, t in ticks.items():
        steps = t["periods"] - 1
        loop = t["loop"] * calibration / steps
        plant = t["plant"] * calibration / steps
        figures[case] = {
            "instructions_per_period_law_and_plant": round(loop),
            "instructions_per_plant_step": round(plant),
            "instructions_per_period_law": round(loop - plant),
            "stack_bytes": t["stack"],
        }
        assert 0 < t["stack"] < 8 * 1024, t
        assert loop > plant > 0
    out = ROOT / "target" / "firmware"
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures.json").write_text(json.dumps(figures, indent=2) + "\n")
