"""The FMI-LS-REF reference results inside each FMU (as the Modelica Reference FMUs ship them):
the manifest names `<Model>_in.csv` and `<Model>_out.csv`, and fmpy, run with its defaults on the
input file, reproduces the result to round-off (1e-12 of each column's range), in both FMI
versions. The references were written by the project's own master; fmpy is the second importer.

fmpy's order at a communication point t (simulation.py, simulateCS): the inputs of t are
applied, the step is taken, the outputs are recorded at t + h; the first row is recorded after
exitInitializationMode with the inputs of the start time. fmusim (the Reference FMUs' importer)
does the same."""

import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv
from lxml import etree

from conftest import FMU_PATH

LS = "extra/org.fmi-standard.fmi-ls-ref"
NS = "http://fmi-standard.org/fmi-ls-manifest"
MODELS = ["PrnnAbc", "CartPole", "CartPoleRapier"]
FMUS = [FMU_PATH.parent / f"{m}.fmu" for m in MODELS] + [
    FMU_PATH.parent / "fmi3" / f"{m}.fmu" for m in MODELS]
IDS = [f"{f.parent.name}/{f.stem}" for f in FMUS]


def references(fmu, tmp_path):
    """(input file, result file) named by the manifest, extracted to tmp_path."""
    with zipfile.ZipFile(fmu) as z:
        doc = etree.fromstring(z.read(f"{LS}/fmi-ls-manifest.xml"))
        assert doc.tag == "fmiReferences"
        assert doc.get(f"{{{NS}}}fmi-ls-name") == "org.fmi-standard.fmi-ls-ref"
        related = {r.get("role"): r.get("source") for r in doc.findall("Related")}
        assert set(related) == {"testcase", "result"}, related
        model = fmu.stem
        assert related == {"testcase": f"{model}_in.csv", "result": f"{model}_out.csv"}
        files = [z.extract(f"{LS}/{related[r]}", tmp_path) for r in ("testcase", "result")]
    return files


def max_rel_diff(result, reference):
    """The largest difference of any output column, relative to the column's largest magnitude."""
    assert np.array_equal(result["time"], reference["time"])
    worst = {}
    for name in reference.dtype.names[1:]:
        a, b = np.asarray(result[name], float), np.asarray(reference[name], float)
        worst[name] = np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)
    return max(worst.values()), worst


@pytest.mark.parametrize("fmu", FMUS, ids=IDS)
def test_fmpy_with_its_defaults_reproduces_the_reference_result_to_round_off(fmu, tmp_path):
    inp, out = references(fmu, tmp_path)
    signals, reference = read_csv(inp), read_csv(out)
    md = read_model_description(str(fmu))
    de = md.defaultExperiment
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert set(signals.dtype.names[1:]) <= inputs
    assert list(reference.dtype.names[1:]) == outputs
    # They move: recorded from a closed loop, not constants.
    for name in reference.dtype.names[1:3]:
        assert np.ptp(reference[name]) > 1e-3, name
    # The default experiment keeps fmpy's default output interval at its step (at most 1000
    # steps), so nothing is passed but the input.
    steps = (float(de.stopTime) - float(de.startTime)) / float(de.stepSize)
    assert steps <= 1000
    result = simulate_fmu(str(fmu), input=signals, output=outputs)
    assert len(result) == len(reference) == round(steps) + 1
    worst, per_column = max_rel_diff(result, reference)
    assert worst <= 1e-12, per_column


@pytest.mark.parametrize("fmu", FMUS[:1], ids=IDS[:1])
def test_the_comparison_rejects_a_column_scaled_by_1_001(fmu, tmp_path):
    """The comparison is not vacuous: a reference with one column scaled by 1.001 (which fmpy's
    validate_result accepts), or shifted by one row, fails it."""
    inp, out = references(fmu, tmp_path)
    signals, reference = read_csv(inp), read_csv(out)
    result = simulate_fmu(str(fmu), input=signals, output=list(reference.dtype.names[1:]))
    scaled = reference.copy()
    scaled["u"] *= 1.001
    assert max_rel_diff(result, scaled)[0] > 1e-4
    shifted = reference.copy()
    shifted["u"][1:] = reference["u"][:-1]
    assert max_rel_diff(result, shifted)[0] > 1e-4


def test_the_controllers_inputs_are_the_analytic_plant_driven_by_its_force(tmp_path):
    """The input files are one closed loop: the CartPole FMU started at x1 = 0.2 rad and driven
    by the force of CartPole's input file moves as PrnnAbc's input file's x1, x2 (the same RK4
    model, through fmpy)."""
    loop = read_csv(references(FMU_PATH, tmp_path)[0])
    force = read_csv(references(FMU_PATH.parent / "CartPole.fmu", tmp_path)[0])
    plant = simulate_fmu(str(FMU_PATH.parent / "CartPole.fmu"), input=force,
                         start_values={"x1_0": 0.2}, output=["x1", "x2"])
    assert np.array_equal(plant["time"], loop["time"])
    # Open loop the upright pole is unstable (time constant about 0.25 s): rounding differences
    # grow like exp(4 t), from 1e-16 to about 1e-14 over the second.
    for name in ("x1", "x2"):
        assert np.max(np.abs(plant[name] - loop[name])) < 1e-12, name
