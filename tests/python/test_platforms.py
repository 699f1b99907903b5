"""Every FMU on every platform it ships for gives the x86-64 Linux binary's results to the bit.

One C harness (tests/cross/harness.c) drives the binaries through the plain FMI 2.0 and 3.0 C
API. It is compiled three times: with the native gcc, with mingw-w64 for Windows and with the
aarch64 gcc, and run natively, under Wine and under qemu-aarch64. It prints every value as a C99
hex float, so the runs compare as text. The jobs are each FMU's FMI-LS-REF input (its
`extra/org.fmi-standard.fmi-ls-ref/<Model>_in.csv`) and two closed loops, PrnnAbc with CartPole
and with CartPoleRapier, in which the controller's model is off by half and the plant sees a
sinusoidal disturbance, so that the estimator and the law's every branch run.

The native run is also checked against the reference results recorded at packaging by the
master (`<Model>_out.csv`, a second importer), so the harness is not the only witness. That
recording interpolates the input table at t = k h as fmpy does, which is not always the CSV's
decimal time; the rapier plant carries such an ulp of the input on to 1.6e-9, so the check is
to 1e-6, which still tells a wrong variable, row or order.

The module also checks what the binaries export and import: each Windows DLL exports exactly the
FMI functions of its version, the same ones as the Linux library, and imports only DLLs that a
bare Windows 7 has; the aarch64 libraries need nothing newer than glibc 2.17. And it checks the
panic guard through a Windows DLL built with the `fault-injection` feature (cargo xtask
fault-dll), under Wine: a panic in fmi2DoStep comes back as fmi2Error with its message.
"""

import csv
import io
import math
import os
import pathlib
import re
import shutil
import subprocess
import zipfile

import pytest
from fmpy import read_model_description

from conftest import ROOT

MODELS = ["PrnnAbc", "CartPole", "CartPoleRapier"]
FMU_DIRS = {"2.0": ROOT / "target" / "fmu", "3.0": ROOT / "target" / "fmu" / "fmi3"}
# (platform folder, library suffix, how it runs) of every binary an FMU carries, per version.
PLATFORMS = {
    "2.0": [("linux64", "so", "native"), ("win64", "dll", "wine"),
            ("aarch64-linux", "so", "qemu")],
    "3.0": [("x86_64-linux", "so", "native"), ("x86_64-windows", "dll", "wine"),
            ("aarch64-linux", "so", "qemu")],
}
HARNESS = ROOT / "tests" / "cross" / "harness.c"
COMPILERS = {
    "native": ["gcc", "-ldl"],
    "wine": ["x86_64-w64-mingw32-gcc", "-static"],
    "qemu": ["aarch64-linux-gnu-gcc", "-ldl"],
}
# The DLLs a Windows 7 installation has, in lower case; a DLL may import nothing else.
WINDOWS_7_DLLS = {"kernel32.dll", "advapi32.dll", "msvcrt.dll", "ntdll.dll", "userenv.dll",
                  "ws2_32.dll", "bcrypt.dll", "user32.dll", "shell32.dll", "ole32.dll"}
OLDEST_GLIBC = (2, 17)
H = 1e-3


def work_dir():
    d = ROOT / "target" / "platform-tests"
    d.mkdir(parents=True, exist_ok=True)
    return d


@pytest.fixture(scope="session")
def harnesses():
    """The harness built for each way of running, in target/platform-tests."""
    out = {}
    for kind, (cc, *libs) in COMPILERS.items():
        exe = work_dir() / ("harness.exe" if kind == "wine" else f"harness-{kind}")
        subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                        str(HARNESS), *libs], check=True)
        out[kind] = exe
    return out


def wine_env():
    env = dict(os.environ)
    env["WINEPREFIX"] = str(work_dir() / "wine-prefix")
    env["WINEDEBUG"] = "-all"
    env["WINEDLLOVERRIDES"] = "mscoree,mshtml="
    return env


def host_path(path, kind):
    """The path as the harness of `kind` opens it (Wine sees the file system as drive Z:)."""
    return "Z:" + str(path).replace("/", "\\") if kind == "wine" else str(path)


def run_harness(harnesses, kind, job):
    exe = harnesses[kind]
    if kind == "native":
        cmd, env = [str(exe), str(job)], None
    elif kind == "wine":
        cmd, env = ["wine", str(exe), host_path(job, kind)], wine_env()
    else:
        cmd, env = ["qemu-aarch64-static", "-L", "/usr/aarch64-linux-gnu", str(exe), str(job)], None
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, f"{kind} harness failed ({r.returncode}):\n{r.stderr[-3000:]}"
    return r.stdout


def fmu_path(model, version):
    return FMU_DIRS[version] / f"{model}.fmu"


@pytest.fixture(scope="session")
def binaries():
    """Every binary of every FMU, extracted: {(model, version, platform): path}."""
    out = {}
    for version, platforms in PLATFORMS.items():
        for model in MODELS:
            fmu = fmu_path(model, version)
            assert fmu.is_file(), f"{fmu} is missing: run `cargo xtask fmu` first"
            with zipfile.ZipFile(fmu) as z:
                names = set(z.namelist())
                for platform, suffix, _ in platforms:
                    member = f"binaries/{platform}/{model}.{suffix}"
                    assert member in names, f"{fmu.name} (FMI {version}) has no {member}"
                    dest = work_dir() / "bin" / version / platform
                    out[(model, version, platform)] = pathlib.Path(z.extract(member, dest))
    return out


def variables(model, version):
    md = read_model_description(str(fmu_path(model, version)))
    return md, {v.name: v.valueReference for v in md.modelVariables}


def instance_line(binary, kind, version, name, token):
    return f"instance {version[0]} {host_path(binary, kind)} {name} {token}\n"


def reference_job(model, version, binary, kind, path):
    """The FMI-LS-REF input of `model` as a job: every input from the CSV at every row."""
    md, vr = variables(model, version)
    with zipfile.ZipFile(fmu_path(model, version)) as z:
        rows = list(csv.reader(io.StringIO(
            z.read(f"extra/org.fmi-standard.fmi-ls-ref/{model}_in.csv").decode())))
        outputs = next(csv.reader(io.StringIO(
            z.read(f"extra/org.fmi-standard.fmi-ls-ref/{model}_out.csv").decode())))
    header, data = rows[0], rows[1:]
    with open(path, "w") as f:
        f.write(instance_line(binary, kind, version, model, md.guid))
        f.write("table 0 " + " ".join(str(vr[n]) for n in header[1:]) + "\n")
        for n in outputs[1:]:
            f.write(f"output 0 {vr[n]}\n")
        # The last row is the end time: every row before it starts a step.
        f.write(f"steps {len(data) - 1} {H.hex()}\n")
        for row in data[:-1]:
            f.write("row " + " ".join(float(v).hex() for v in row[1:]) + "\n")
    return outputs[1:]


CONTROLLER_MODEL = {"m_c": 1.5, "m": 0.15, "l": 0.75}
LOOP_STEPS = 5000


def closed_loop_job(plant, version, binaries_of, kind, path):
    """PrnnAbc with `plant`, 5 s at 1 ms from 0.2 rad, the controller's model 1.5 times the
    plant's, and d = 0.1 sin 2t rad/s^2 on the plant (the master's default coupling: the
    plant's outputs reach the controller before it steps)."""
    cmd, cvr = variables("PrnnAbc", version)
    pmd, pvr = variables(plant, version)
    with open(path, "w") as f:
        f.write(instance_line(binaries_of["PrnnAbc"], kind, version, "controller", cmd.guid))
        f.write(instance_line(binaries_of[plant], kind, version, "plant", pmd.guid))
        for name, value in CONTROLLER_MODEL.items():
            f.write(f"start 0 {cvr[name]} {value.hex()}\n")
        f.write(f"start 1 {pvr['x1_0']} {0.2.hex()}\n")
        for n in ["x1", "x2", "x2_dot"]:
            f.write(f"connect 1 {pvr[n]} 0 {cvr[n]}\n")
        f.write(f"connect 0 {cvr['u']} 1 {pvr['u']}\n")
        f.write(f"table 1 {pvr['d']}\n")
        for n in ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V", "theta1_hat", "theta2_hat",
                  "theta3_hat", "d_hat"]:
            f.write(f"output 0 {cvr[n]}\n")
        for n in ["x1", "x2", "x2_dot", "x", "v"]:
            f.write(f"output 1 {pvr[n]}\n")
        f.write(f"steps {LOOP_STEPS} {H.hex()}\n")
        for k in range(LOOP_STEPS):
            f.write(f"row {(0.1 * math.sin(2.0 * k * H)).hex()}\n")


def first_difference(a, b):
    for i, (x, y) in enumerate(zip(a.splitlines(), b.splitlines())):
        if x != y:
            return f"row {i}:\n  x86-64 Linux: {x}\n  this one:     {y}"
    return f"{len(a.splitlines())} rows against {len(b.splitlines())}"


def run_everywhere(harnesses, make_job, tag):
    """The job's output on each platform of each version: {(version, kind): text}."""
    out = {}
    for version, platforms in PLATFORMS.items():
        for platform, _, kind in platforms:
            job = work_dir() / "jobs" / f"{tag}-{version}-{platform}.job"
            job.parent.mkdir(parents=True, exist_ok=True)
            make_job(version, platform, kind, job)
            out[(version, kind)] = run_harness(harnesses, kind, job)
    return out


def assert_all_equal(results, what):
    for version in PLATFORMS:
        native = results[(version, "native")]
        assert len(native.splitlines()) > 100
        for kind in ["wine", "qemu"]:
            assert results[(version, kind)] == native, (
                f"{what}, FMI {version}, {kind}: {first_difference(native, results[(version, kind)])}")


@pytest.mark.parametrize("model", MODELS)
def test_the_reference_input_gives_the_same_bits_on_every_platform(model, harnesses, binaries):
    def make(version, platform, kind, job):
        reference_job(model, version, binaries[(model, version, platform)], kind, job)

    results = run_everywhere(harnesses, make, model)
    assert_all_equal(results, model)
    # The native harness agrees with the master's recording of the same input.
    for version in PLATFORMS:
        with zipfile.ZipFile(fmu_path(model, version)) as z:
            recorded = list(csv.reader(io.StringIO(
                z.read(f"extra/org.fmi-standard.fmi-ls-ref/{model}_out.csv").decode())))[1:]
        lines = results[(version, "native")].splitlines()
        assert len(lines) == len(recorded)
        for line, row in zip(lines, recorded):
            got = [float.fromhex(v) for v in line.split()]
            want = [float(v) for v in row]
            assert got[1:] == pytest.approx(want[1:], rel=1e-6, abs=1e-9), (
                f"{model} FMI {version} at t = {row[0]}")


@pytest.mark.parametrize("plant", ["CartPole", "CartPoleRapier"])
def test_the_closed_loop_gives_the_same_bits_on_every_platform(plant, harnesses, binaries):
    def make(version, platform, kind, job):
        closed_loop_job(plant, version,
                        {m: binaries[(m, version, platform)] for m in ["PrnnAbc", plant]},
                        kind, job)

    results = run_everywhere(harnesses, make, f"loop-{plant}")
    assert_all_equal(results, f"PrnnAbc + {plant}")
    # The loop did something worth comparing: the pole came up and the estimates moved.
    last = [float.fromhex(v) for v in results[("2.0", "native")].splitlines()[-1].split()]
    first = [float.fromhex(v) for v in results[("2.0", "native")].splitlines()[0].split()]
    x1 = last[12]
    assert abs(x1) < 0.02 and first[12] == 0.2
    assert abs(last[9] - first[9]) > 1e-3, "theta2_hat never moved"


def pe_imports_and_exports(dll):
    out = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True,
                         text=True, check=True).stdout
    imports = {m.lower() for m in re.findall(r"DLL Name: (\S+)", out)}
    table = out.split("[Ordinal/Name Pointer] Table", 1)
    assert len(table) == 2, "objdump printed no export name table"
    exports = set(re.findall(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", table[1], flags=re.M))
    return imports, exports


def elf_exports(so, objdump="objdump"):
    out = subprocess.run([objdump, "-T", str(so)], capture_output=True, text=True,
                         check=True).stdout
    return {line.split()[-1] for line in out.splitlines()
            if " DF .text" in line and line.split()[-1].startswith("fmi")}


@pytest.mark.parametrize("version", list(PLATFORMS))
@pytest.mark.parametrize("model", MODELS)
def test_a_windows_dll_exports_the_fmi_functions_and_imports_only_windows_7(model, version,
                                                                           binaries):
    linux, windows, _ = [binaries[(model, version, p)] for p, _, _ in PLATFORMS[version]]
    imports, exports = pe_imports_and_exports(windows)
    prefix = "fmi2" if version == "2.0" else "fmi3"
    # FMI 2.0 has 44 functions, FMI 3.0 has 84: the reader saw the whole table.
    assert len(exports) >= 44
    assert exports == elf_exports(linux), "the DLL's exports differ from the Linux library's"
    assert all(re.fullmatch(prefix + r"[A-Z]\w+", e) for e in exports), sorted(exports)
    assert imports <= WINDOWS_7_DLLS, f"imports beyond Windows 7: {sorted(imports - WINDOWS_7_DLLS)}"
    assert "kernel32.dll" in imports


@pytest.mark.parametrize("version", list(PLATFORMS))
@pytest.mark.parametrize("model", MODELS)
def test_an_aarch64_library_needs_nothing_newer_than_glibc_2_17(model, version, binaries):
    linux, _, arm = [binaries[(model, version, p)] for p, _, _ in PLATFORMS[version]]
    head = arm.read_bytes()[:20]
    assert head[:4] == b"\x7fELF" and int.from_bytes(head[18:20], "little") == 183, "not aarch64"
    out = subprocess.run(["aarch64-linux-gnu-objdump", "-T", str(arm)], capture_output=True,
                         text=True, check=True).stdout
    versions = {tuple(map(int, v.split("."))) for v in re.findall(r"\bGLIBC_(\d+(?:\.\d+)+)", out)}
    assert versions and max(versions) <= OLDEST_GLIBC, sorted(versions)
    assert elf_exports(arm, "aarch64-linux-gnu-objdump") == elf_exports(linux)


FAULT_DLL = ROOT / "target" / "fault-injection" / "prnn_abc_fmu.dll"


def test_the_panic_guard_works_in_a_windows_dll(harnesses):
    """A DLL of PrnnAbc built with the `fault-injection` feature panics in fmi2DoStep for an
    instance named `panic:fmi2DoStep`; under Wine the call returns fmi2Error with the panic's
    message, later steps are refused, the instance frees, and the process lives on."""
    assert FAULT_DLL.is_file(), f"{FAULT_DLL} is missing: run `cargo xtask fault-dll`"
    md, vr = variables("PrnnAbc", "2.0")
    job = work_dir() / "jobs" / "panic.job"
    dll = work_dir() / "fault" / "PrnnAbc.dll"
    dll.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(FAULT_DLL, dll)
    job.write_text(instance_line(dll, "wine", "2.0", "panic:fmi2DoStep", md.guid)
                   + f"output 0 {vr['u']}\nsteps 2 {H.hex()}\nexpect-step-error\n")
    r = subprocess.run(["wine", str(harnesses["wine"]), host_path(job, "wine")],
                       capture_output=True, text=True, env=wine_env(), timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "panic caught" in r.stdout
    assert "fmi2DoStep: internal error: fault injected into fmi2DoStep" in r.stderr
