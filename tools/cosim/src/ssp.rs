//! SSP 1.0 closed loops: writes `target/ssp/ClosedLoop-<Plant>.ssp` (a `SystemStructure.ssd`
//! and the FMI 2.0 FMUs under `resources/`) and runs any such SSP file with the master's
//! importer.
//!
//! The written system: a plant component `plant` (CartPole or CartPoleRapier) and a controller
//! component `controller` (PrnnAbc); connections plant `x1`, `x2`, `x2_dot` to the controller's
//! inputs of the same names and controller `u` to plant `u`; parameter bindings for a regulation
//! from 0.2 rad with a 10 N bound (plant `x1_0` = 0.2 rad, controller `u_min` = -10 N,
//! `u_max` = 10 N); the unconnected inputs (the reference `x1d`, `x1d_dot`, `x1d_ddot` and the
//! plant's disturbance `d`) keep their start values 0 (upright, no disturbance). The default
//! experiment runs from 0 to 10 s; the communication step of 1 ms is given in the
//! Open Simulation Platform annotation (`osp:FixedStepMaster stepSize`) that libcosim reads, as
//! SSP 1.0 itself has no step size.
//!
//! The variant `target/ssp/ClosedLoop-<Plant>-MeasuredForce.ssp` ([`Variant::MeasuredForce`])
//! is the same system plus the connection plant `u_applied` (the force held over the last step,
//! a state without dependencies: no algebraic loop) to the controller's input `u_applied`, and
//! the controller binding `force_source` = 1 (the item `input`, as an `ssv:Integer`): the
//! estimator regresses on the force the plant measured instead of the controller's own last
//! command.
//!
//! The master's SSP run ([`run`]) is a fixed-step Jacobi scheme: at each communication point
//! `t = t0 + k h` it reads every connected output of every component, then sets every connected
//! input, then steps every component from `t` by `h`. A controller output with direct
//! feedthrough (`u` depends on `x1`, `x2` at the same instant) therefore sees the inputs set at
//! `t - h`: one step of delay on the plant-to-controller-to-plant path, as in libcosim.
//!
//! Because of that delay the force the plant applies over `[t, t + h]` (the `u` read at `t`,
//! computed from the inputs of `t - h`) is not the command the controller remembers for its
//! estimator (its `u` at the inputs of `t`): in this scheme the two variants differ slightly,
//! and the measured-force one regresses on the force that actually acted. In the master's
//! scenario loop ([`crate::master`]), which reads `u` after setting the inputs, they are equal
//! and the two settings give the same bits.

use crate::fmi_import::{BaseType, Fmu};
use anyhow::{anyhow, bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The SSP 1.0 namespaces and the OSP annotation's.
const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const NS_OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";

/// Initial pole angle of the closed loop in rad.
pub const X1_0: f64 = 0.2;
/// The force bound of the closed loop in N (`u_min = -U_BOUND`, `u_max = U_BOUND`).
pub const U_BOUND: f64 = 10.0;
/// Stop time of the default experiment in s.
pub const STOP_TIME: f64 = 10.0;
/// Communication step in s.
pub const STEP_SIZE: f64 = 1e-3;

// ---------------------------------------------------------------- writing (serde Serialize)

#[derive(Serialize)]
#[serde(rename = "ssd:SystemStructureDescription")]
struct SsdOut {
    #[serde(rename = "@xmlns:ssd")]
    ns_ssd: &'static str,
    #[serde(rename = "@xmlns:ssc")]
    ns_ssc: &'static str,
    #[serde(rename = "@xmlns:ssv")]
    ns_ssv: &'static str,
    #[serde(rename = "@xmlns:osp")]
    ns_osp: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "ssd:System")]
    system: SystemOut,
    #[serde(rename = "ssd:DefaultExperiment")]
    default_experiment: DefaultExperimentOut,
}

#[derive(Serialize)]
struct SystemOut {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "ssd:Elements")]
    elements: ElementsOut,
    #[serde(rename = "ssd:Connections")]
    connections: ConnectionsOut,
    #[serde(rename = "ssd:Annotations")]
    annotations: AnnotationsOut,
}

#[derive(Serialize)]
struct ElementsOut {
    #[serde(rename = "ssd:Component")]
    components: Vec<ComponentOut>,
}

#[derive(Serialize)]
struct ComponentOut {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@type")]
    kind: &'static str,
    #[serde(rename = "@source")]
    source: String,
    #[serde(rename = "ssd:Connectors")]
    connectors: ConnectorsOut,
    #[serde(rename = "ssd:ParameterBindings")]
    bindings: BindingsOut,
}

#[derive(Serialize)]
struct ConnectorsOut {
    #[serde(rename = "ssd:Connector")]
    connectors: Vec<ConnectorOut>,
}

#[derive(Serialize)]
struct ConnectorOut {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@kind")]
    kind: &'static str,
    #[serde(rename = "ssc:Real")]
    real: Empty,
}

#[derive(Serialize)]
struct Empty {}

#[derive(Serialize)]
struct BindingsOut {
    #[serde(rename = "ssd:ParameterBinding")]
    binding: BindingOut,
}

#[derive(Serialize)]
struct BindingOut {
    #[serde(rename = "ssd:ParameterValues")]
    values: ParameterValuesOut,
}

#[derive(Serialize)]
struct ParameterValuesOut {
    #[serde(rename = "ssv:ParameterSet")]
    set: ParameterSetOut,
}

#[derive(Serialize)]
struct ParameterSetOut {
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "ssv:Parameters")]
    parameters: ParametersOut,
}

#[derive(Serialize)]
struct ParametersOut {
    #[serde(rename = "ssv:Parameter")]
    parameters: Vec<ParameterOut>,
}

#[derive(Serialize)]
struct ParameterOut {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "ssv:Real", skip_serializing_if = "Option::is_none")]
    real: Option<RealValueOut>,
    #[serde(rename = "ssv:Integer", skip_serializing_if = "Option::is_none")]
    integer: Option<IntegerValueOut>,
}

#[derive(Serialize)]
struct RealValueOut {
    #[serde(rename = "@value")]
    value: f64,
}

#[derive(Serialize)]
struct IntegerValueOut {
    #[serde(rename = "@value")]
    value: i64,
}

/// A parameter binding's value.
#[derive(Debug, Clone, Copy)]
enum Value {
    /// `ssv:Real`.
    Real(f64),
    /// `ssv:Integer` (also an FMI Enumeration's item value).
    Integer(i64),
}

#[derive(Serialize)]
struct ConnectionsOut {
    #[serde(rename = "ssd:Connection")]
    connections: Vec<ConnectionOut>,
}

#[derive(Serialize)]
struct ConnectionOut {
    #[serde(rename = "@startElement")]
    start_element: String,
    #[serde(rename = "@startConnector")]
    start_connector: String,
    #[serde(rename = "@endElement")]
    end_element: String,
    #[serde(rename = "@endConnector")]
    end_connector: String,
}

#[derive(Serialize)]
struct AnnotationsOut {
    #[serde(rename = "ssc:Annotation")]
    annotation: AnnotationOut,
}

#[derive(Serialize)]
struct AnnotationOut {
    #[serde(rename = "@type")]
    kind: &'static str,
    #[serde(rename = "osp:SimulationInformation")]
    information: SimulationInformationOut,
}

#[derive(Serialize)]
struct SimulationInformationOut {
    #[serde(rename = "osp:FixedStepMaster")]
    master: FixedStepMasterOut,
}

#[derive(Serialize)]
struct FixedStepMasterOut {
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@stepSize")]
    step_size: f64,
}

#[derive(Serialize)]
struct DefaultExperimentOut {
    #[serde(rename = "@startTime")]
    start_time: f64,
    #[serde(rename = "@stopTime")]
    stop_time: f64,
}

/// The connections of the closed loop: (start element, start connector, end element, end
/// connector).
pub const CONNECTIONS: [(&str, &str, &str, &str); 4] = [
    ("plant", "x1", "controller", "x1"),
    ("plant", "x2", "controller", "x2"),
    ("plant", "x2_dot", "controller", "x2_dot"),
    ("controller", "u", "plant", "u"),
];

/// The connection the measured-force variant adds to [`CONNECTIONS`].
pub const MEASURED_FORCE_CONNECTION: (&str, &str, &str, &str) =
    ("plant", "u_applied", "controller", "u_applied");

/// Which closed loop [`system_structure_of`] and [`write_ssp`] write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The controller's estimator takes its own last command (`force_source` at its default):
    /// `ClosedLoop-<Plant>.ssp`.
    Command,
    /// Also [`MEASURED_FORCE_CONNECTION`] and the controller's `force_source` = 1 (input): the
    /// estimator takes the plant's measured force. `ClosedLoop-<Plant>-MeasuredForce.ssp`.
    MeasuredForce,
}

impl Variant {
    /// Both variants, in the order they are written.
    pub const ALL: [Variant; 2] = [Variant::Command, Variant::MeasuredForce];

    /// The system's name for the plant FMU `plant_model`, also the SSP file's stem:
    /// `ClosedLoop-<Plant>` or `ClosedLoop-<Plant>-MeasuredForce`.
    pub fn name(self, plant_model: &str) -> String {
        match self {
            Self::Command => format!("ClosedLoop-{plant_model}"),
            Self::MeasuredForce => format!("ClosedLoop-{plant_model}-MeasuredForce"),
        }
    }
}

/// The name of the parameter set of both components' bindings: importers that apply a named set
/// (ecos: `init(parameter_set="regulation")`) get the whole regulation case with one name, and
/// those that apply every binding (the master, fmpy's reader, libcosim) are unaffected.
pub const PARAMETER_SET: &str = "regulation";

/// The `SystemStructure.ssd` of the closed loop of the plant FMU `plant_model` (its model
/// identifier, e.g. `CartPole`) with PrnnAbc ([`Variant::Command`]).
pub fn system_structure(plant_model: &str) -> String {
    system_structure_of(plant_model, Variant::Command)
}

/// The `SystemStructure.ssd` of the closed loop `variant` of the plant FMU `plant_model` (its
/// model identifier, e.g. `CartPole`) with PrnnAbc.
pub fn system_structure_of(plant_model: &str, variant: Variant) -> String {
    let measured = variant == Variant::MeasuredForce;
    let connector = |name: &str, kind| ConnectorOut {
        name: name.into(),
        kind,
        real: Empty {},
    };
    let bindings = |set: &str, parameters: &[(&str, Value)]| BindingsOut {
        binding: BindingOut {
            values: ParameterValuesOut {
                set: ParameterSetOut {
                    version: "1.0",
                    name: set.into(),
                    parameters: ParametersOut {
                        parameters: parameters
                            .iter()
                            .map(|&(name, value)| ParameterOut {
                                name: name.into(),
                                real: match value {
                                    Value::Real(value) => Some(RealValueOut { value }),
                                    Value::Integer(_) => None,
                                },
                                integer: match value {
                                    Value::Integer(value) => Some(IntegerValueOut { value }),
                                    Value::Real(_) => None,
                                },
                            })
                            .collect(),
                    },
                },
            },
        },
    };
    let mut controller_parameters = vec![
        ("u_min", Value::Real(-U_BOUND)),
        ("u_max", Value::Real(U_BOUND)),
    ];
    if measured {
        // The item `input` of the enumeration ForceSource, by its value.
        controller_parameters.push(("force_source", Value::Integer(1)));
    }
    let ssd = SsdOut {
        ns_ssd: NS_SSD,
        ns_ssc: NS_SSC,
        ns_ssv: NS_SSV,
        ns_osp: NS_OSP,
        version: "1.0",
        name: variant.name(plant_model),
        generation_tool: format!("prnn-abc {}", env!("CARGO_PKG_VERSION")),
        system: SystemOut {
            name: "ClosedLoop".into(),
            description: match variant {
                Variant::Command => format!(
                    "PRNN-ABC regulating the {plant_model} plant to upright from {X1_0} rad with a \
                     {U_BOUND} N bound"
                ),
                Variant::MeasuredForce => format!(
                    "PRNN-ABC regulating the {plant_model} plant to upright from {X1_0} rad with a \
                     {U_BOUND} N bound, its estimator taking the force the plant measured \
                     (plant.u_applied, force_source = input) instead of its own last command"
                ),
            },
            elements: ElementsOut {
                components: vec![
                    ComponentOut {
                        name: "plant".into(),
                        kind: "application/x-fmu-sharedlibrary",
                        source: format!("resources/{plant_model}.fmu"),
                        connectors: ConnectorsOut {
                            connectors: [
                                connector("u", "input"),
                                connector("x1", "output"),
                                connector("x2", "output"),
                                connector("x2_dot", "output"),
                            ]
                            .into_iter()
                            .chain(measured.then(|| connector("u_applied", "output")))
                            .collect(),
                        },
                        bindings: bindings(PARAMETER_SET, &[("x1_0", Value::Real(X1_0))]),
                    },
                    ComponentOut {
                        name: "controller".into(),
                        kind: "application/x-fmu-sharedlibrary",
                        source: "resources/PrnnAbc.fmu".into(),
                        connectors: ConnectorsOut {
                            connectors: [
                                connector("x1", "input"),
                                connector("x2", "input"),
                                connector("x2_dot", "input"),
                            ]
                            .into_iter()
                            .chain(measured.then(|| connector("u_applied", "input")))
                            .chain([connector("u", "output")])
                            .collect(),
                        },
                        bindings: bindings(PARAMETER_SET, &controller_parameters),
                    },
                ],
            },
            connections: ConnectionsOut {
                connections: CONNECTIONS
                    .iter()
                    .chain(measured.then_some(&MEASURED_FORCE_CONNECTION))
                    .map(|&(a, b, c, d)| ConnectionOut {
                        start_element: a.into(),
                        start_connector: b.into(),
                        end_element: c.into(),
                        end_connector: d.into(),
                    })
                    .collect(),
            },
            annotations: AnnotationsOut {
                annotation: AnnotationOut {
                    kind: "org.open-simulation-platform",
                    information: SimulationInformationOut {
                        master: FixedStepMasterOut {
                            description: "FixedStepAlgorithm",
                            step_size: STEP_SIZE,
                        },
                    },
                },
            },
        },
        default_experiment: DefaultExperimentOut {
            start_time: 0.0,
            stop_time: STOP_TIME,
        },
    };
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut ser = quick_xml::se::Serializer::new(&mut xml);
    ser.indent(' ', 2);
    ssd.serialize(ser)
        .expect("the SSD structs serialize to XML");
    xml.push('\n');
    xml
}

/// Writes the SSP archive `out` of the closed loop `variant` of the FMI 2.0 plant FMU
/// `plant_fmu` (model identifier `plant_model`) with the FMI 2.0 controller FMU
/// `controller_fmu`.
pub fn write_ssp(
    out: &Path,
    plant_model: &str,
    variant: Variant,
    plant_fmu: &Path,
    controller_fmu: &Path,
) -> Result<()> {
    let read = |p: &Path| std::fs::read(p).with_context(|| format!("reading {}", p.display()));
    let files = vec![
        (
            "SystemStructure.ssd".to_string(),
            system_structure_of(plant_model, variant).into_bytes(),
        ),
        (format!("resources/{plant_model}.fmu"), read(plant_fmu)?),
        ("resources/PrnnAbc.fmu".to_string(), read(controller_fmu)?),
    ];
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    crate::archive::write_zip(out, &files)
}

// ---------------------------------------------------------------- reading (serde Deserialize)

// quick-xml's deserializer matches element and attribute names without their namespace prefix.

#[derive(Deserialize)]
struct SsdIn {
    #[serde(rename = "System")]
    system: SystemIn,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<DefaultExperimentIn>,
}

#[derive(Deserialize)]
struct DefaultExperimentIn {
    #[serde(rename = "@startTime")]
    start_time: Option<f64>,
    #[serde(rename = "@stopTime")]
    stop_time: Option<f64>,
}

#[derive(Deserialize)]
struct SystemIn {
    #[serde(rename = "Elements", default)]
    elements: ElementsIn,
    #[serde(rename = "Connections", default)]
    connections: ConnectionsIn,
    #[serde(rename = "Annotations", default)]
    annotations: AnnotationsIn,
}

#[derive(Deserialize, Default)]
struct ElementsIn {
    #[serde(rename = "Component", default)]
    components: Vec<ComponentIn>,
    #[serde(rename = "System", default)]
    systems: Vec<serde::de::IgnoredAny>,
}

#[derive(Deserialize)]
struct ComponentIn {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@source")]
    source: String,
    #[serde(rename = "ParameterBindings", default)]
    bindings: BindingsIn,
}

#[derive(Deserialize, Default)]
struct BindingsIn {
    #[serde(rename = "ParameterBinding", default)]
    bindings: Vec<BindingIn>,
}

#[derive(Deserialize)]
struct BindingIn {
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "ParameterValues")]
    values: Option<ParameterValuesIn>,
}

#[derive(Deserialize)]
struct ParameterValuesIn {
    #[serde(rename = "ParameterSet")]
    set: ParameterSetIn,
}

#[derive(Deserialize)]
struct ParameterSetIn {
    #[serde(rename = "Parameters", default)]
    parameters: ParametersIn,
}

#[derive(Deserialize, Default)]
struct ParametersIn {
    #[serde(rename = "Parameter", default)]
    parameters: Vec<ParameterIn>,
}

#[derive(Deserialize)]
struct ParameterIn {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "Real")]
    real: Option<ValueIn>,
    #[serde(rename = "Integer")]
    integer: Option<ValueIn>,
    #[serde(rename = "Boolean")]
    boolean: Option<ValueIn>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<ValueIn>,
}

#[derive(Deserialize)]
struct ValueIn {
    #[serde(rename = "@value")]
    value: String,
}

#[derive(Deserialize, Default)]
struct ConnectionsIn {
    #[serde(rename = "Connection", default)]
    connections: Vec<ConnectionIn>,
}

#[derive(Deserialize)]
struct ConnectionIn {
    #[serde(rename = "@startElement")]
    start_element: Option<String>,
    #[serde(rename = "@startConnector")]
    start_connector: String,
    #[serde(rename = "@endElement")]
    end_element: Option<String>,
    #[serde(rename = "@endConnector")]
    end_connector: String,
}

#[derive(Deserialize, Default)]
struct AnnotationsIn {
    #[serde(rename = "Annotation", default)]
    annotations: Vec<AnnotationIn>,
}

#[derive(Deserialize)]
struct AnnotationIn {
    #[serde(rename = "@type")]
    kind: String,
    #[serde(rename = "SimulationInformation")]
    information: Option<SimulationInformationIn>,
}

#[derive(Deserialize)]
struct SimulationInformationIn {
    #[serde(rename = "FixedStepMaster")]
    master: Option<FixedStepMasterIn>,
}

#[derive(Deserialize)]
struct FixedStepMasterIn {
    #[serde(rename = "@stepSize")]
    step_size: f64,
}

/// A component of an SSP system: an FMU with its parameter bindings.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// The component's name in the system.
    pub name: String,
    /// The FMU's path inside the archive (e.g. `resources/CartPole.fmu`).
    pub source: String,
    /// Parameter bindings (variable name, value as text), in file order.
    pub parameters: Vec<(String, String)>,
}

/// A connection from an output of one component to an input of another.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// Index of the start component in [`SystemStructure::components`].
    pub from: usize,
    /// The start component's output.
    pub output: String,
    /// Index of the end component.
    pub to: usize,
    /// The end component's input.
    pub input: String,
}

/// What the master reads of a `SystemStructure.ssd`: one flat system of FMU components.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemStructure {
    /// The components.
    pub components: Vec<Component>,
    /// The connections.
    pub connections: Vec<Connection>,
    /// Default experiment start time in s (0 if not given).
    pub start_time: f64,
    /// Default experiment stop time in s, if given.
    pub stop_time: Option<f64>,
    /// The OSP annotation's fixed step in s, if given.
    pub step_size: Option<f64>,
}

/// Parses a `SystemStructure.ssd`. Nested systems, connections to the system's own connectors
/// and parameter bindings in separate `.ssv` files are refused with a message.
pub fn parse_system_structure(xml: &str) -> Result<SystemStructure> {
    let ssd: SsdIn = quick_xml::de::from_str(xml).context("not an SSP 1.0 system structure")?;
    ensure!(
        ssd.system.elements.systems.is_empty(),
        "nested systems are not supported"
    );
    let mut components = Vec::new();
    for c in ssd.system.elements.components {
        let mut parameters = Vec::new();
        for b in c.bindings.bindings {
            if let Some(source) = b.source {
                bail!(
                    "component {}: parameter bindings from a file ({source}) are not supported",
                    c.name
                );
            }
            for p in b
                .values
                .map(|v| v.set.parameters.parameters)
                .unwrap_or_default()
            {
                let value = [p.real, p.integer, p.boolean, p.enumeration]
                    .into_iter()
                    .flatten()
                    .next()
                    .with_context(|| {
                        format!("component {}: parameter {} has no value", c.name, p.name)
                    })?;
                parameters.push((p.name, value.value));
            }
        }
        components.push(Component {
            name: c.name,
            source: c.source,
            parameters,
        });
    }
    let index = |name: &Option<String>, connector: &str| -> Result<usize> {
        let name = name.as_deref().with_context(|| {
            format!("connection of {connector}: connections to the system's own connectors are not supported")
        })?;
        components
            .iter()
            .position(|c| c.name == name)
            .with_context(|| format!("a connection names the unknown element {name}"))
    };
    let connections = ssd
        .system
        .connections
        .connections
        .iter()
        .map(|c| {
            Ok(Connection {
                from: index(&c.start_element, &c.start_connector)?,
                output: c.start_connector.clone(),
                to: index(&c.end_element, &c.end_connector)?,
                input: c.end_connector.clone(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let step_size = ssd
        .system
        .annotations
        .annotations
        .iter()
        .filter(|a| a.kind == "org.open-simulation-platform")
        .filter_map(|a| a.information.as_ref()?.master.as_ref())
        .map(|m| m.step_size)
        .next();
    let (start_time, stop_time) = match ssd.default_experiment {
        Some(e) => (e.start_time.unwrap_or(0.0), e.stop_time),
        None => (0.0, None),
    };
    Ok(SystemStructure {
        components,
        connections,
        start_time,
        stop_time,
        step_size,
    })
}

/// Checks the connections of `ssd` against the components' FMUs `fmus` before anything runs:
/// each end names a variable of its component, a connection runs from an output to an input,
/// both ends are Real (the master exchanges Real values) with the same unit where both declare
/// one, and an input has one source. The message names the connection as `to.input <- from.output`.
pub fn validate(ssd: &SystemStructure, fmus: &[Fmu]) -> Result<()> {
    let name = |i: usize, v: &str| format!("{}.{v}", ssd.components[i].name);
    for c in &ssd.connections {
        let what = format!(
            "connection {} <- {}",
            name(c.to, &c.input),
            name(c.from, &c.output)
        );
        let out = fmus[c.from].variable(&c.output).map_err(|_| {
            anyhow!(
                "{what}: {} has no variable {}",
                ssd.components[c.from].name,
                c.output
            )
        })?;
        let inp = fmus[c.to].variable(&c.input).map_err(|_| {
            anyhow!(
                "{what}: {} has no variable {}",
                ssd.components[c.to].name,
                c.input
            )
        })?;
        ensure!(
            out.causality == "output",
            "{what}: {} is an {}, not an output (a connection runs from an output to an input)",
            name(c.from, &c.output),
            out.causality
        );
        ensure!(
            inp.causality == "input",
            "{what}: {} is an {}, not an input (a connection runs from an output to an input)",
            name(c.to, &c.input),
            inp.causality
        );
        ensure!(
            out.base_type == BaseType::Real && inp.base_type == BaseType::Real,
            "{what}: both ends must be Real (Float64) variables; they are {:?} and {:?}",
            out.base_type,
            inp.base_type
        );
    }
    for (k, c) in ssd.connections.iter().enumerate() {
        let sources: Vec<String> = ssd.connections[..=k]
            .iter()
            .chain(&ssd.connections[k + 1..])
            .filter(|d| d.to == c.to && d.input == c.input)
            .map(|d| name(d.from, &d.output))
            .collect();
        ensure!(
            sources.len() == 1,
            "{} <- {}: an input has exactly one source",
            name(c.to, &c.input),
            sources.join(" and ")
        );
    }
    // The master converts no units (the SSD declares no unit conversions): where both ends
    // declare one, they must be the same.
    for c in &ssd.connections {
        if let (Some(a), Some(b)) = (
            fmus[c.from].units.get(&c.output),
            fmus[c.to].units.get(&c.input),
        ) {
            ensure!(
                a == b,
                "connection {} <- {}: the units differ: {} is in {a}, {} in {b}",
                name(c.to, &c.input),
                name(c.from, &c.output),
                name(c.from, &c.output),
                name(c.to, &c.input)
            );
        }
    }
    Ok(())
}

/// How the master runs an SSP file.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// Stop time in s (default: the SSD's default experiment, else an error).
    pub stop_time: Option<f64>,
    /// Communication step in s (default: the SSD's OSP annotation, else an error).
    pub step_size: Option<f64>,
    /// No exchange before the first step: the connected inputs keep their start values during
    /// initialization and over the first step, and the first exchange happens at `t0 + h` (what
    /// fmpy.ssp does). Without it, the connections are propagated in initialization mode (each
    /// connection once per connection, in file order, so that chains settle) and at `t0`.
    pub no_initial_exchange: bool,
}

/// The record of an SSP run.
#[derive(Debug, Clone)]
pub struct SspRun {
    /// `time`, then `component.variable` of every connected variable: each connection's output
    /// and input, in connection order, without repeats.
    pub columns: Vec<String>,
    /// One row per communication point, `t0` to the stop time.
    pub rows: Vec<Vec<f64>>,
}

/// Runs the SSP archive `path` with the master's importer: unpacks it, loads each component's
/// FMU (FMI 2.0 or 3.0), enters initialization, applies the parameter bindings, exchanges the
/// connections (see [`Options::no_initial_exchange`]), exits initialization, then runs the
/// fixed-step Jacobi scheme of the module's documentation and records every connected variable
/// at every communication point (inputs as set at that point, outputs as read).
pub fn run(path: &Path, options: &Options) -> Result<SspRun> {
    let dir = tempfile::Builder::new().prefix("ssp-").tempdir()?;
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    zip::ZipArchive::new(file)
        .and_then(|mut z| z.extract(dir.path()))
        .map_err(|e| crate::archive::unzip_error(path, e))?;
    let xml = std::fs::read_to_string(dir.path().join("SystemStructure.ssd"))
        .with_context(|| format!("{}: reading SystemStructure.ssd", path.display()))?;
    let ssd = parse_system_structure(&xml)
        .with_context(|| format!("{}: SystemStructure.ssd", path.display()))?;
    let t0 = ssd.start_time;
    let stop = options
        .stop_time
        .or(ssd.stop_time)
        .context("no stop time: the SSD has no DefaultExperiment stopTime; pass --stop-time")?;
    let h = options.step_size.or(ssd.step_size).context(
        "no step size: the SSD has no osp:FixedStepMaster stepSize annotation; pass --step-size",
    )?;
    ensure!(
        h > 0.0 && h.is_finite(),
        "step size {h} s: must be positive"
    );
    ensure!(
        stop >= t0,
        "stop time {stop} s lies before the start time {t0} s"
    );
    let steps = if stop > t0 {
        crate::scenario::whole_steps(stop - t0, h).with_context(|| format!("{}", path.display()))?
    } else {
        0
    };

    let fmus = ssd
        .components
        .iter()
        .map(|c| {
            Fmu::load(&dir.path().join(&c.source))
                .with_context(|| format!("component {} ({})", c.name, c.source))
        })
        .collect::<Result<Vec<_>>>()?;
    validate(&ssd, &fmus).with_context(|| format!("{}", path.display()))?;
    let mut instances = Vec::new();
    for (c, fmu) in ssd.components.iter().zip(&fmus) {
        let mut i = fmu.instantiate(&c.name, false)?;
        i.enter_initialization(t0, Some(stop))?;
        for (name, value) in &c.parameters {
            i.set_start_value(name, value)
                .with_context(|| format!("component {}: parameter binding {name}", c.name))?;
        }
        instances.push(i);
    }
    // Value references of each connection's ends.
    let links = ssd
        .connections
        .iter()
        .map(|c| {
            let out = fmus[c.from].variable(&c.output).with_context(|| {
                format!(
                    "connection from {}.{}",
                    ssd.components[c.from].name, c.output
                )
            })?;
            let inp = fmus[c.to].variable(&c.input).with_context(|| {
                format!("connection to {}.{}", ssd.components[c.to].name, c.input)
            })?;
            Ok((out.vr, inp.vr))
        })
        .collect::<Result<Vec<_>>>()?;
    let read = |instances: &mut Vec<crate::fmi_import::Instance<'_>>| -> Result<Vec<f64>> {
        ssd.connections
            .iter()
            .zip(&links)
            .map(|(c, &(vr, _))| {
                let mut v = [0.0];
                instances[c.from].get_real(&[vr], &mut v)?;
                Ok(v[0])
            })
            .collect()
    };
    let write = |instances: &mut Vec<crate::fmi_import::Instance<'_>>, values: &[f64]| {
        for ((c, &(_, vr)), &v) in ssd.connections.iter().zip(&links).zip(values) {
            instances[c.to].set_real(&[vr], &[v])?;
        }
        anyhow::Ok(())
    };
    if !options.no_initial_exchange {
        for _ in 0..ssd.connections.len() {
            let values = read(&mut instances).context("exchange in initialization mode")?;
            write(&mut instances, &values)?;
        }
    }
    for i in &mut instances {
        i.exit_initialization()?;
    }

    // Columns: each connection's output and input, without repeats.
    let mut columns = vec!["time".to_string()];
    let mut sources = Vec::new(); // for each column after time: (connection index)
    for (k, c) in ssd.connections.iter().enumerate() {
        for name in [
            format!("{}.{}", ssd.components[c.from].name, c.output),
            format!("{}.{}", ssd.components[c.to].name, c.input),
        ] {
            if !columns.contains(&name) {
                columns.push(name);
                sources.push(k);
            }
        }
    }
    let inputs_of = |instances: &mut Vec<crate::fmi_import::Instance<'_>>| -> Result<Vec<f64>> {
        ssd.connections
            .iter()
            .zip(&links)
            .map(|(c, &(_, vr))| {
                let mut v = [0.0];
                instances[c.to].get_real(&[vr], &mut v)?;
                Ok(v[0])
            })
            .collect()
    };
    let mut rows = Vec::with_capacity(steps as usize + 1);
    for k in 0..=steps {
        let t = t0 + k as f64 * h;
        let outputs = read(&mut instances).with_context(|| format!("at t = {t} s"))?;
        let exchange = k > 0 || !options.no_initial_exchange;
        if exchange {
            write(&mut instances, &outputs).with_context(|| format!("at t = {t} s"))?;
        }
        let inputs = inputs_of(&mut instances).with_context(|| format!("at t = {t} s"))?;
        let mut row = vec![t];
        for (col, &conn) in columns[1..].iter().zip(&sources) {
            let c = &ssd.connections[conn];
            let is_output = *col == format!("{}.{}", ssd.components[c.from].name, c.output);
            row.push(if is_output {
                outputs[conn]
            } else {
                inputs[conn]
            });
        }
        rows.push(row);
        if k == steps {
            break;
        }
        for (i, c) in instances.iter_mut().zip(&ssd.components) {
            i.do_step(t, h)
                .with_context(|| format!("component {} at t = {t} s", c.name))?;
        }
    }
    Ok(SspRun { columns, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_structure_reads_back() {
        let s = parse_system_structure(&system_structure("CartPole")).unwrap();
        assert_eq!(s.components.len(), 2);
        assert_eq!(s.components[0].source, "resources/CartPole.fmu");
        assert_eq!(
            s.components[0].parameters,
            vec![("x1_0".to_string(), "0.2".to_string())]
        );
        assert_eq!(
            s.components[1].parameters,
            vec![
                ("u_min".to_string(), "-10".to_string()),
                ("u_max".to_string(), "10".to_string())
            ]
        );
        assert_eq!(s.connections.len(), 4);
        assert_eq!(
            s.connections[3],
            Connection {
                from: 1,
                output: "u".into(),
                to: 0,
                input: "u".into()
            }
        );
        assert_eq!(s.stop_time, Some(10.0));
        assert_eq!(s.step_size, Some(1e-3));
    }

    #[test]
    fn the_measured_force_variant_adds_one_connection_and_one_binding() {
        for plant in ["CartPole", "CartPoleRapier"] {
            let command = parse_system_structure(&system_structure(plant)).unwrap();
            let xml = system_structure_of(plant, Variant::MeasuredForce);
            assert!(xml.contains(&format!("name=\"ClosedLoop-{plant}-MeasuredForce\"")));
            assert!(xml.contains("<ssv:Integer value=\"1\"/>"), "{xml}");
            let measured = parse_system_structure(&xml).unwrap();
            assert_eq!(measured.components[0], command.components[0]);
            let mut parameters = command.components[1].parameters.clone();
            parameters.push(("force_source".into(), "1".into()));
            assert_eq!(measured.components[1].parameters, parameters);
            assert_eq!(measured.connections[..4], command.connections[..]);
            assert_eq!(
                measured.connections[4..],
                [Connection {
                    from: 0,
                    output: "u_applied".into(),
                    to: 1,
                    input: "u_applied".into()
                }]
            );
            assert_eq!(
                (measured.start_time, measured.stop_time, measured.step_size),
                (command.start_time, command.stop_time, command.step_size)
            );
            // Exactly the connectors of the new connection are new.
            let connectors = |xml: &str| xml.matches("<ssd:Connector ").count();
            assert_eq!(connectors(&xml), connectors(&system_structure(plant)) + 2);
        }
    }

    #[test]
    fn unsupported_structures_are_refused() {
        let xml = system_structure("CartPole").replace(
            "<ssd:ParameterBinding>",
            "<ssd:ParameterBinding source=\"resources/p.ssv\">",
        );
        let e = parse_system_structure(&xml).unwrap_err();
        assert!(format!("{e:#}").contains("from a file"), "{e:#}");
        let xml =
            system_structure("CartPole").replace("endElement=\"plant\"", "endElement=\"nowhere\"");
        let e = parse_system_structure(&xml).unwrap_err();
        assert!(
            format!("{e:#}").contains("unknown element nowhere"),
            "{e:#}"
        );
    }
}
