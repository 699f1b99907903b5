//! Writing the shipped SSP closed loops: the system structure of each variant and the archive
//! with its FMUs.

use anyhow::{Context, Result};
use serde::Serialize;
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
    crate::import::archive::write_zip(out, &files)
}

// ---------------------------------------------------------------- reading (serde Deserialize)

// quick-xml's deserializer matches element and attribute names without their namespace prefix.
