"""Runs the importers installable from the registries against the packaged FMUs
(target/fmu, target/fmu/fmi3) and writes a Markdown compatibility table.

    python tools/scripts/compat.py [--slow] [--out target/compat/compat.md]

Fast part (the test command runs it): fmpy (open loop from each FMU's FMI-LS-REF input file
against its reference result, closed loop PrnnAbc + plant, FMU state save/restore),
FMU Manipulation Toolbox's `fmutool -check` and `fmucontainer` (the closed loop as one container
FMU, run by fmpy), fmuloader (which binds every function of the headers), and the SSP closed loops target/ssp/ClosedLoop-*.ssp in fmpy.ssp (with the
docs/ssp.md's two lines for the parameter bindings), libcosim (libcosimpy) and ecos (ecospy), each
against the master's own SSP run. `--slow` adds fmi-sim (compiled from crates.io by compat-slow.sh into
target/compat/fmi-sim/bin)."""

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import zipfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "target" / "fmu"
MODELS = ["PrnnAbc", "CartPole", "CartPoleRapier"]
PLANTS = ["CartPole", "CartPoleRapier"]
LS = "extra/org.fmi-standard.fmi-ls-ref"
H, STOP = 1e-3, 10.0
# The FMUs' default experiment (the FMI-LS-REF reference results): 1 s at 1 ms.
REF_STOP = 1.0


def max_rel_diff(res, reference):
    """The largest difference of any output column from the reference, relative to the column's
    largest magnitude; inf when the time columns differ."""
    if len(res) != len(reference) or not np.array_equal(res["time"], reference["time"]):
        return float("inf")
    worst = 0.0
    for name in reference.dtype.names[1:]:
        a, b = np.asarray(res[name], float), np.asarray(reference[name], float)
        scale = max(np.max(np.abs(b)), 1e-300)
        worst = max(worst, float(np.max(np.abs(a - b))) / scale)
    return worst


def fmu(model, version):
    return FMU_DIR / (f"{model}.fmu" if version == "2.0" else f"fmi3/{model}.fmu")


def refs(path, tmp):
    with zipfile.ZipFile(path) as z:
        return [z.extract(f"{LS}/{path.stem}_{k}.csv", tmp) for k in ("in", "out")]


def row(importer, version, fmi, run, ok, quirks=""):
    return {"importer": importer, "version": version, "fmi": fmi, "run": run,
            "result": "pass" if ok else "FAIL", "quirks": quirks}


def fmpy_rows():
    import fmpy
    from fmpy import simulate_fmu
    from fmpy.util import read_csv
    out = []
    v = fmpy.__version__
    for fmi in ("2.0", "3.0"):
        # Open loop: the FMI-LS-REF input file, compared with the reference result.
        for m in MODELS:
            with tempfile.TemporaryDirectory() as tmp:
                inp, ref = refs(fmu(m, fmi), tmp)
                reference = read_csv(ref)
                # fmpy's defaults: the default experiment and its step, nothing passed.
                res = simulate_fmu(str(fmu(m, fmi)), input=read_csv(inp),
                                   output=list(reference.dtype.names[1:]))
                d = max_rel_diff(res, reference)
            out.append(row("fmpy", v, fmi, f"open loop {m} (FMI-LS-REF input, vs result to 1e-12)",
                           d <= 1e-12, f"max rel. difference {d:.1e}"))
        # Closed loop: regulation from 0.2 rad with each plant, fmpy's low-level slaves.
        for p in PLANTS:
            x1 = closed_loop_fmpy(fmi, p)
            out.append(row("fmpy", v, fmi, f"closed loop PrnnAbc + {p}, 0.2 rad, 10 s",
                           np.isfinite(x1).all() and abs(x1[-1]) < 1e-3 and abs(x1).max() <= 0.2 + 1e-9,
                           f"final x1 = {x1[-1]:.1e} rad"))
        for m in MODELS:
            ok, note = state_restore_fmpy(fmi, m)
            out.append(row("fmpy", v, fmi, f"state save/restore + serialize {m}", ok, note))
    return out


def slave(path, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    md = read_model_description(str(path))
    d = extract(str(path))
    if md.fmiVersion == "2.0":
        s = FMU2Slave(guid=md.guid, unzipDirectory=d,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    else:
        s = FMU3Slave(guid=md.guid, unzipDirectory=d,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr, md.fmiVersion, d


def _get(s, fmi, vrs):
    return s.getReal(vrs) if fmi == "2.0" else s.getFloat64(vrs)


def _set(s, fmi, vrs, vals):
    return s.setReal(vrs, vals) if fmi == "2.0" else s.setFloat64(vrs, vals)


def _init(s, fmi, start=None):
    if fmi == "2.0":
        s.setupExperiment(startTime=0.0, stopTime=STOP)
        s.enterInitializationMode()
    else:
        s.enterInitializationMode(startTime=0.0, stopTime=STOP)
    if start:
        _set(s, fmi, *start)
    s.exitInitializationMode()


def closed_loop_fmpy(fmi, plant):
    c, cvr, _, cd = slave(fmu("PrnnAbc", fmi), "controller")
    p, pvr, _, pd = slave(fmu(plant, fmi), "plant")
    _init(c, fmi)
    _init(p, fmi, ([pvr["x1_0"]], [0.2]))
    xs = [pvr[n] for n in ("x1", "x2", "x2_dot")]
    cin = [cvr[n] for n in ("x1", "x2", "x2_dot")]
    x1 = []
    steps = int(round(STOP / H))
    for k in range(steps + 1):
        t = k * H
        x = _get(p, fmi, xs)
        x1.append(x[0])
        _set(c, fmi, cin, x)
        u = _get(c, fmi, [cvr["u"]])
        if k == steps:
            break
        _set(p, fmi, [pvr["u"]], u)
        p.doStep(t, H)
        c.doStep(t, H)
    for s, d in ((c, cd), (p, pd)):
        s.terminate()
        s.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    return np.array(x1)


def state_restore_fmpy(fmi, model):
    s, vr, _, d = slave(fmu(model, fmi), "state")
    _init(s, fmi, ([vr["x1_0"]], [0.2]) if model != "PrnnAbc" else ([vr["x1"]], [0.2]))
    outs = [vr[n] for n in (("u", "phi") if model == "PrnnAbc" else ("x1", "x2", "x"))]
    drive = vr["u"] if model != "PrnnAbc" else vr["x1"]
    t = 0.0

    def run(n, t):
        rec = []
        for k in range(n):
            _set(s, fmi, [drive], [0.1 * np.sin(3 * t)])
            s.doStep(t, H)
            t += H
            rec.append(_get(s, fmi, outs))
        return rec, t

    _, t = run(500, t)
    get = s.getFMUstate if fmi == "2.0" else s.getFMUState
    put = s.setFMUstate if fmi == "2.0" else s.setFMUState
    state = get()
    ser = s.serializeFMUstate(state) if fmi == "2.0" else s.serializeFMUState(state)
    first, t1 = run(500, t)
    put(state)
    second, _ = run(500, t)
    state2 = s.deSerializeFMUstate(ser) if fmi == "2.0" else s.deserializeFMUState(ser)
    put(state2)
    third, _ = run(500, t)
    s.terminate()
    s.freeInstance()
    shutil.rmtree(d, ignore_errors=True)
    ok = first == second == third
    return ok, f"bit-identical after restore and after deserialize ({len(ser)} bytes)" if ok else "differs"


def tool_version(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    for line in (out.stdout + out.stderr).splitlines():
        if "version" in line:
            return line.split("version")[-1].strip()
    return "?"


def fmutool_rows():
    exe = os.path.join(os.path.dirname(sys.executable), "fmutool")
    v = tool_version([exe, "-h"])
    out = []
    for fmi in ("2.0", "3.0"):
        for m in MODELS:
            r = subprocess.run([exe, "-input", str(fmu(m, fmi)), "-check"], capture_output=True, text=True)
            text = r.stdout + r.stderr
            ok = r.returncode == 0 and "No semantic error" in text and f"compliant with FMI-{fmi}" in text
            out.append(row("fmutool -check (FMU Manipulation Toolbox)", v, fmi, f"check {m}", ok,
                           "" if ok else text.strip().splitlines()[-1][:120]))
    return out


def fmucontainer_rows():
    from fmpy import simulate_fmu
    exe = os.path.join(os.path.dirname(sys.executable), "fmucontainer")
    v = tool_version([exe, "-h"])
    out = []
    for fmi in ("2.0", "3.0"):
        for p in PLANTS:
            with tempfile.TemporaryDirectory() as tmp:
                shutil.copy(fmu("PrnnAbc", fmi), tmp)
                shutil.copy(fmu(p, fmi), tmp)
                lines = ["rule;from_fmu;from_port;to_fmu;to_port", "FMU;PrnnAbc.fmu;;;", f"FMU;{p}.fmu;;;"]
                lines += [f"LINK;{p}.fmu;{n};PrnnAbc.fmu;{n}" for n in ("x1", "x2", "x2_dot")]
                lines += [f"LINK;PrnnAbc.fmu;u;{p}.fmu;u", f"OUTPUT;{p}.fmu;x1;;x1",
                          f"START;{p}.fmu;x1_0;0.2;"]
                pathlib.Path(tmp, "loop.csv").write_text("\n".join(lines) + "\n")
                r = subprocess.run([exe, "-container", "loop.csv:0.001", "-fmu-directory", tmp,
                                    "-fmi", fmi[0]], capture_output=True, text=True, cwd=tmp)
                built = pathlib.Path(tmp, "loop.fmu")
                if not built.exists():
                    out.append(row("fmucontainer (FMU Manipulation Toolbox)", v, fmi,
                                   f"closed loop PrnnAbc + {p} in a container FMU", False,
                                   (r.stdout + r.stderr).strip().splitlines()[-1][:120]))
                    continue
                res = simulate_fmu(str(built), output=["x1"], stop_time=STOP, step_size=H,
                                   output_interval=H)
                x1 = res["x1"]
                ok = abs(x1[-1]) < 1e-3 and abs(x1).max() <= 0.2 + 1e-9
                out.append(row("fmucontainer (FMU Manipulation Toolbox)", v, fmi,
                               f"closed loop PrnnAbc + {p} in a container FMU (run by fmpy)", ok,
                               f"final x1 = {x1[-1]:.1e} rad; the container's own binary needs the "
                               "toolbox build machine's glibc (GLIBC_2.34); warns that PrnnAbc is initialized "
                               "without the loop's values"))
    return out


def fmi_sim_rows():
    exe = ROOT / "target" / "compat" / "fmi-sim" / "bin" / "fmi-sim"
    if not exe.exists():
        return [row("fmi-sim (crates.io)", "-", "2.0/3.0", "open loop", False,
                    "not built: run tools/scripts/compat-slow.sh")]
    v = (subprocess.run([str(exe), "--version"], capture_output=True, text=True).stdout.split()
         or ["0.7.0"])[-1]
    from fmpy.cross_check import validate_result
    from fmpy.util import read_csv
    out = []
    for fmi in ("2.0", "3.0"):
        for m in MODELS:
            with tempfile.TemporaryDirectory() as tmp:
                inp, ref = refs(fmu(m, fmi), tmp)
                res_path = os.path.join(tmp, "out.csv")
                r = subprocess.run([str(exe), "--model", str(fmu(m, fmi)), "--input-file", inp,
                                    "--output-file", res_path, "co-simulation", "--step", str(H),
                                    "-n", "0"],
                                   capture_output=True, text=True,
                                   env=dict(os.environ, RUST_BACKTRACE="0"))
                if r.returncode != 0 or not os.path.exists(res_path):
                    out.append(row("fmi-sim (crates.io)", v, fmi, f"open loop {m}", False,
                                   (r.stdout + r.stderr).strip()[-120:]))
                    continue
                problem = validate_result(read_csv(res_path), read_csv(ref), t_start=0.0,
                                          t_stop=REF_STOP)
                out.append(row("fmi-sim (crates.io)", v, fmi, f"open loop {m} (FMI-LS-REF input)",
                               problem is None, problem or ""))
    return out


def master_ssp(ssp, *flags):
    """The master's run of an SSP file (`prnn-cosim ssp`), as a structured array."""
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([str(ROOT / "target" / "release" / "prnn-cosim"), "ssp", str(ssp),
                        "--out", out, *flags], check=True, capture_output=True)
        return np.genfromtxt(pathlib.Path(out) / f"{ssp.stem}.csv", delimiter=",", names=True,
                             deletechars="")


def upright(x1, t):
    return bool(np.all(np.abs(np.asarray(x1)[np.asarray(t) >= 5.0]) < 0.01))


def ssp_rows():
    """The SSP closed loops in other tools, each compared with the master's run of the same file
    with the tool's coupling (see docs/ssp.md)."""
    import importlib.metadata as md
    out = []
    n = round(STOP / H)
    for plant in PLANTS:
        ssp = ROOT / "target" / "ssp" / f"ClosedLoop-{plant}.ssp"
        tol = 1e-12 if plant == "CartPole" else 1e-9
        m = master_ssp(ssp)
        # fmpy.ssp: no exchange before the first step, rows one step later.
        from fmpy.ssp.simulation import simulate_ssp
        from fmpy.ssp.ssd import read_ssd, find_components, ParameterSet, Parameter
        bindings = ParameterSet(parameters=[Parameter(name=f"{c.name}.{p.name}", value=p.value) for c in find_components(read_ssd(str(ssp)).system) for b in c.parameterBindings for s in b.parameterValues for p in s.parameters])
        r = simulate_ssp(str(ssp), stop_time=STOP, step_size=H, parameter_set=bindings)
        m2 = master_ssp(ssp, "--no-initial-exchange")
        ok = (np.max(np.abs(r["plant.x1"][:n] - m2["plant.x1"][1:])) <= tol
              and upright(r["plant.x1"], r["time"]))
        out.append(row("fmpy.ssp", md.version("fmpy"), "2.0 (SSP 1.0)", f"SSP closed loop {plant}", ok,
                       "parameter bindings passed by two lines; no exchange before the first step"))
        # libcosim.
        from libcosimpy.CosimExecution import CosimExecution
        with tempfile.TemporaryDirectory() as tmp:
            with zipfile.ZipFile(ssp) as z:
                z.extractall(tmp)
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
            from libcosimpy.CosimObserver import CosimObserver
            log_output_level(CosimLogLevel.ERROR)
            ex = CosimExecution.from_ssp_file(tmp, step_size=int(round(H * 1e9)))
            obs = CosimObserver.create_last_value()
            ex.add_observer(obs)
            p = ex.slave_index_from_instance_name("plant")
            vrs = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
            x1 = []
            for _ in range(n):
                ex.step()
                x1.append(obs.last_real_values(p, [vrs["x1"]])[0])
        ok = np.max(np.abs(np.array(x1) - m["plant.x1"][1:n + 1])) <= tol and upright(x1, m["time"][1:n + 1])
        out.append(row("libcosim (libcosimpy)", md.version("libcosimpy"), "2.0 (SSP 1.0)",
                       f"SSP closed loop {plant}", ok,
                       "needs libtbb12 and an explicit step size; ignores FMI 2.0 Enumeration variables"))
        # ecos.
        from ecospy import EcosSimulation
        x1 = []
        with EcosSimulation(step_size=H, ssp_path=str(ssp)) as sim:
            sim.init(parameter_set="regulation")
            for _ in range(n + 1):
                x1.append(sim.get_real("plant::x1"))
                sim.step()
        ok = np.max(np.abs(np.array(x1) - m["plant.x1"])) <= tol and upright(x1, m["time"])
        out.append(row("ecos (ecospy)", md.version("ecospy"), "2.0 (SSP 1.0)",
                       f"SSP closed loop {plant}", ok, "applies the named parameter set \"regulation\""))
    return out


def fmuloader_rows():
    """fmuloader binds every function of the standard's header when it loads an FMU (it fails on
    a binary that lacks one, such as fmi2EnterEventMode): each FMU is loaded, run for 1 s in open
    loop (PrnnAbc with x1 = 0.1 held, the plants from their start) and its outputs compared with
    fmpy's run of the same; a Model Exchange call must fail."""
    import importlib.metadata as md
    from fmpy import read_model_description, simulate_fmu
    from fmuloader.fmi2 import Fmi2Slave, Fmi2Type
    from fmuloader.fmi3 import Fmi3Slave
    v = md.version("fmuloader")
    out = []
    n = 1000
    for fmi in ("2.0", "3.0"):
        for m in MODELS:
            path = fmu(m, fmi)
            desc = read_model_description(str(path))
            vr = {x.name: x.valueReference for x in desc.modelVariables}
            probe = "u" if m == "PrnnAbc" else "x1"
            starts = {"x1": 0.1} if m == "PrnnAbc" else {"x1_0": 0.1}
            ok, quirk = True, ""
            try:
                if fmi == "2.0":
                    s = Fmi2Slave(path, model_identifier=m)
                    s.instantiate("compat", Fmi2Type.CO_SIMULATION, guid=desc.guid)
                    s.setup_experiment(0.0)
                    s.enter_initialization_mode()
                    for k, x in starts.items():
                        s.set_real([vr[k]], [x])
                    s.exit_initialization_mode()
                    for k in range(n):
                        s.do_step(k * H, H)
                    y = s.get_real([vr[probe]])[0]
                    try:
                        s.enter_event_mode()
                        ok, quirk = False, "fmi2EnterEventMode did not fail"
                    except Exception:
                        quirk = "binds all 44 functions; Model Exchange calls fail with a message"
                    s.terminate()
                    s.free_instance()
                else:
                    s = Fmi3Slave(path, model_identifier=m)
                    s.instantiate_co_simulation("compat", instantiation_token=desc.instantiationToken)
                    s.enter_initialization_mode(0.0)
                    for k, x in starts.items():
                        s.set_float64([vr[k]], [x])
                    s.exit_initialization_mode()
                    for k in range(n):
                        s.do_step(k * H, H)
                    y = s.get_float64([vr[probe]])[0]
                    quirk = "binds all 75 functions"
                    s.terminate()
                    s.free_instance()
                ref = simulate_fmu(str(path), stop_time=n * H, step_size=H, output_interval=H,
                                   start_values=starts, output=[probe])
                ok = ok and abs(y - ref[probe][-1]) <= 1e-12
            except Exception as e:  # a failure is a row, not a crash of the table
                ok, quirk = False, f"{type(e).__name__}: {e}"
            out.append(row("fmuloader", v, fmi, f"load, 1 s open loop {m} (vs fmpy)", ok, quirk))
    return out


def markdown(rows):
    head = "| importer | version | FMI | what was run | result | quirks |\n|---|---|---|---|---|---|\n"
    return head + "".join(
        f"| {r['importer']} | {r['version']} | {r['fmi']} | {r['run']} | {r['result']} | {r['quirks']} |\n"
        for r in rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--slow", action="store_true", help="also fmi-sim (built by compat-slow.sh)")
    ap.add_argument("--out", default=str(ROOT / "target" / "compat" / "compat.md"))
    a = ap.parse_args()
    rows = fmpy_rows() + fmutool_rows() + fmucontainer_rows() + fmuloader_rows() + ssp_rows()
    if a.slow:
        rows += fmi_sim_rows()
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(rows))
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    print(markdown(rows))
    sys.exit(0 if all(r["result"] == "pass" for r in rows) else 1)


if __name__ == "__main__":
    main()
