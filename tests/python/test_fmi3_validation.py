"""The FMI 3.0 FMU against the FMI 3.0 standard's rules (the XSD, the functions of
fmi3Functions.h, the ModelStructure) and against the FMI 2.0 FMU's model description, read
independently of each other with lxml. fmpy's own validator is in test_fmi3_conformance.py."""

import ctypes
import re
import subprocess
import zipfile

import fmpy
import pytest
from lxml import etree

from conftest import FMU_PATH
from fmi3_support import *  # noqa: F401,F403  (the fixtures, LIBRARY, OK)

# Every function of fmi3Functions.h (FMI 3.0), in the header's order: inquire version, logging,
# instantiate/free, enter/exit initialization, event mode, terminate, reset, the getters and
# setters of the 14 types, variable dependencies, FMU state, directional and adjoint
# derivatives, configuration mode, clocks, discrete states, Model Exchange, Co-Simulation,
# Scheduled Execution.
TYPES = ["Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
         "UInt64", "Boolean", "String", "Binary", "Clock"]
FMI3_FUNCTIONS = (
    ["fmi3GetVersion", "fmi3SetDebugLogging",
     "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
     "fmi3InstantiateScheduledExecution", "fmi3FreeInstance",
     "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3EnterEventMode",
     "fmi3Terminate", "fmi3Reset"]
    + [f"fmi3Get{t}" for t in TYPES] + [f"fmi3Set{t}" for t in TYPES]
    + ["fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies",
       "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
       "fmi3SerializeFMUState", "fmi3DeserializeFMUState",
       "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative",
       "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode",
       "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
       "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction",
       "fmi3SetShiftDecimal", "fmi3SetShiftFraction",
       "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates",
       # Model Exchange
       "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime",
       "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
       "fmi3GetEventIndicators", "fmi3GetContinuousStates",
       "fmi3GetNominalsOfContinuousStates", "fmi3GetNumberOfEventIndicators",
       "fmi3GetNumberOfContinuousStates",
       # Co-Simulation
       "fmi3EnterStepMode", "fmi3GetOutputDerivatives", "fmi3DoStep",
       # Scheduled Execution
       "fmi3ActivateModelPartition"]
)
assert len(FMI3_FUNCTIONS) == len(set(FMI3_FUNCTIONS)) == 75


def xml3(path):
    with zipfile.ZipFile(path) as z:
        return etree.fromstring(z.read("modelDescription.xml"))


def xml2():
    with zipfile.ZipFile(FMU_PATH) as z:
        return etree.fromstring(z.read("modelDescription.xml"))


def variables2(doc):
    """FMI 2.0 ScalarVariables: name -> dict of the attributes and those of the type element."""
    out = {}
    for sv in doc.find("ModelVariables"):
        (typ,) = list(sv)
        out[sv.get("name")] = dict(sv.attrib, type=typ.tag, **typ.attrib)
    return out


def variables3(doc):
    """The FMI 3.0 variables by name, each with its element name as its type."""
    return {v.get("name"): dict(v.attrib, type=v.tag) for v in doc.find("ModelVariables")}


def test_the_list_of_functions_is_the_one_of_fmpys_copy_of_the_standard_header():
    header = open(fmpy.__path__[0] + "/c-code/fmi3Functions.h").read()
    declared = re.findall(r"^#define (fmi3\w+)\s+fmi3FullName\(\1\)", header, re.M)
    assert declared == FMI3_FUNCTIONS


@pytest.mark.parametrize("model", ["PrnnAbc", "CartPole", "CartPoleRapier"])
def test_binary_exports_exactly_the_fmi3_functions(model, tmp_path):
    with zipfile.ZipFile(FMU_PATH.parent / "fmi3" / f"{model}.fmu") as z:
        so = z.extract(f"binaries/x86_64-linux/{model}.so", tmp_path)
    out = subprocess.run(["nm", "-D", "--defined-only", so],
                         capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines()
                if len(line.split()) == 3 and line.split()[1] in "TDBRVWi"}
    assert exported == set(FMI3_FUNCTIONS)


def test_model_description_validates_against_the_fmi3_xsd(fmu3_path):
    schema = etree.XMLSchema(etree.parse(fmpy.__path__[0] + "/schema/fmi3/fmi3ModelDescription.xsd"))
    doc = xml3(fmu3_path)
    assert schema.validate(doc), schema.error_log


def test_archive_and_header_are_fmi3(fmu3_path):
    with zipfile.ZipFile(fmu3_path) as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", LIBRARY, "documentation/index.html"} <= names
    assert not any(n.startswith("binaries/linux64") for n in names)
    doc = xml3(fmu3_path)
    assert doc.get("fmiVersion") == "3.0"
    assert "guid" not in doc.attrib
    # The token is the FMI 2.0 FMU's GUID (one model, one table).
    assert doc.get("instantiationToken") == xml2().get("guid")
    assert re.fullmatch(r"\{[0-9a-f]{8}-([0-9a-f]{4}-){3}[0-9a-f]{12}\}",
                        doc.get("instantiationToken"))
    cs = doc.find("CoSimulation")
    assert cs.get("modelIdentifier") == "PrnnAbc"
    assert doc.find("ModelExchange") is None and doc.find("ScheduledExecution") is None
    for flag in ["canGetAndSetFMUState", "canSerializeFMUState",
                 "canHandleVariableCommunicationStepSize"]:
        assert cs.get(flag) == "true", flag
    for flag in ["hasEventMode", "providesIntermediateUpdate", "mightReturnEarlyFromDoStep",
                 "providesDirectionalDerivatives", "providesAdjointDerivatives"]:
        assert cs.get(flag, "false") == "false", flag
    assert dict(doc.find("DefaultExperiment").attrib) == dict(xml2().find("DefaultExperiment").attrib)


def test_variables_match_the_fmi2_model_description(fmu3_path):
    v2, v3 = variables2(xml2()), variables3(xml3(fmu3_path))
    assert list(v2) == list(v3)
    type_map = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration"}
    for name, a in v2.items():
        b = v3[name]
        assert b["type"] == type_map[a["type"]], name
        for key in ["valueReference", "description", "causality", "variability", "unit",
                    "declaredType", "initial"]:
            assert b.get(key) == a.get(key), (name, key)
        for key in ["start", "min", "max"]:
            if a.get(key) is None:
                assert b.get(key) is None, (name, key)
            else:
                assert float(b[key]) == float(a[key]), (name, key)


def test_units_and_enumerations_match_the_fmi2_model_description(fmu3_path):
    d2, d3 = xml2(), xml3(fmu3_path)

    def units(doc):
        return {u.get("name"): [dict(b.attrib) for b in u] for u in doc.find("UnitDefinitions")}

    assert units(d3) == units(d2)
    # FMI 2.0: <SimpleType name><Enumeration><Item/>; FMI 3.0: <EnumerationType name><Item/>.
    enums2 = {t.get("name"): [dict(i.attrib) for i in t.find("Enumeration")]
              for t in d2.find("TypeDefinitions")}
    enums3 = {t.get("name"): [dict(i.attrib) for i in t]
              for t in d3.find("TypeDefinitions") if t.tag == "EnumerationType"}
    assert enums3 == enums2
    assert [c.get("name") for c in d3.find("LogCategories")] == \
        [c.get("name") for c in d2.find("LogCategories")]


def fmi2_dependencies():
    """The FMI 2.0 ModelStructure's outputs, from indices to names."""
    doc = xml2()
    names = [sv.get("name") for sv in doc.find("ModelVariables")]
    return {names[int(u.get("index")) - 1]: [names[int(i) - 1] for i in u.get("dependencies").split()]
            for u in doc.find("ModelStructure").find("Outputs")}


def test_model_structure_outputs_name_input_and_parameter_value_references(fmu3_path):
    doc = xml3(fmu3_path)
    by_vr = {int(v.get("valueReference")): v for v in doc.find("ModelVariables")}
    structure = doc.find("ModelStructure")
    outputs = [e for e in structure if e.tag == "Output"]
    # Every output, in the order of ModelVariables (FMI 3.0, 2.4.8), and nothing else.
    assert [int(e.get("valueReference")) for e in outputs] == \
        [int(v.get("valueReference")) for v in doc.find("ModelVariables")
         if v.get("causality") == "output"]
    deps2 = fmi2_dependencies()
    direct = 0
    for e in outputs:
        name = by_vr[int(e.get("valueReference"))].get("name")
        deps = [int(x) for x in e.get("dependencies").split()]
        for d in deps:
            assert by_vr[d].get("causality") in ("input", "parameter"), (name, d)
        assert deps == sorted(deps)
        kinds = e.get("dependenciesKind")
        assert (kinds.split() if kinds else []) == ["dependent"] * len(deps)
        # The inputs among them are FMI 2.0's list (which counts only inputs as knowns).
        assert [by_vr[d].get("name") for d in deps
                if by_vr[d].get("causality") == "input"] == deps2[name], name
        direct += bool(deps)
    # u, u_prnn, u_qp, S1, S2, V feed through; u never on x2_dot.
    assert direct == 6
    u = next(e for e in outputs if by_vr[int(e.get("valueReference"))].get("name") == "u")
    assert 2 not in [int(x) for x in u.get("dependencies").split()]
    assert sorted(int(e.get("valueReference")) for e in structure if e.tag == "InitialUnknown") \
        == sorted(int(e.get("valueReference")) for e in outputs)
