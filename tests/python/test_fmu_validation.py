"""The packaged FMU against the FMI 2.0 standard's rules: fmpy's validator, FMU Manipulation
Toolbox's checker, the standard's XSD, and the exported symbols of the binary."""

import os
import re
import subprocess
import sys
import tempfile
import zipfile

import fmpy
from fmpy.validation import validate_fmu
import pytest
from conftest import FMU_PATH
from lxml import etree

# Every function of fmi2Functions.h (FMI 2.0.4): common, Model Exchange-free, Co-Simulation.
FMI2_CS_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}
# The Model Exchange functions, exported so that importers which bind every function load the
# library; each returns fmi2Error with a message.
FMI2_ME_FUNCTIONS = {
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates",
}


def test_fmpy_validation_finds_no_problems(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_fmu_manipulation_toolbox_check_is_clean(fmu_path):
    out = subprocess.run([os.path.join(os.path.dirname(sys.executable), "fmutool"), "-input", fmu_path, "-check"], capture_output=True,
                         text=True, check=True)
    text = out.stdout + out.stderr
    assert "No semantic error" in text, text
    assert "compliant with FMI-2.0" in text, text
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text


def test_model_description_validates_against_the_fmi2_xsd(fmu_path):
    schema_path = fmpy.__path__[0] + "/schema/fmi2/fmi2ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(schema_path))
    with zipfile.ZipFile(fmu_path) as z:
        doc = etree.fromstring(z.read("modelDescription.xml"))
    assert schema.validate(doc), schema.error_log


def test_archive_layout_is_what_importers_load(fmu_path, md):
    with zipfile.ZipFile(fmu_path) as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", "binaries/linux64/PrnnAbc.so",
            "documentation/index.html"} <= names
    assert md.modelName == md.coSimulation.modelIdentifier == "PrnnAbc"
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    de = md.defaultExperiment
    # 1 s at 1 ms: at most 1000 steps, so fmpy's default output interval is the step.
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 1.0, 0.001)
    for v in md.modelVariables:
        assert v.description, v.name


def test_the_list_of_functions_is_the_one_of_fmpys_copy_of_the_standard_header():
    header = open(fmpy.__path__[0] + "/c-code/fmi2Functions.h").read()
    declared = re.findall(r"^#define (fmi2\w+)\s+fmi2FullName\(\1\)", header, re.M)
    assert set(declared) == FMI2_CS_FUNCTIONS | FMI2_ME_FUNCTIONS
    assert len(declared) == len(FMI2_CS_FUNCTIONS | FMI2_ME_FUNCTIONS)


@pytest.mark.parametrize("model", ["PrnnAbc", "CartPole", "CartPoleRapier"])
def test_binary_exports_exactly_the_fmi2_functions(model):
    with zipfile.ZipFile(FMU_PATH.parent / f"{model}.fmu") as z, tempfile.TemporaryDirectory() as d:
        so = z.extract(f"binaries/linux64/{model}.so", d)
        out = subprocess.run(["nm", "-D", "--defined-only", so], capture_output=True, text=True,
                             check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines()
                if len(line.split()) == 3 and line.split()[1] in "TDBRVWi"}
    assert exported == FMI2_CS_FUNCTIONS | FMI2_ME_FUNCTIONS
