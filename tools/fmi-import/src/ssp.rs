//! Reading an SSP 1.0 file as hostile: its system structure (components, parameter bindings,
//! connections and the default experiment, [`parse_system_structure`]), the components' FMUs
//! inside it, and the connections checked against what those FMUs declare ([`validate`]), all
//! from the archive's bytes ([`inspect`]) before anything is written or loaded.

use crate::archive::{check_name, Archive, EntryKind, ImportLimits};
use crate::description::Description;
use crate::model_description::BaseType;
use anyhow::{anyhow, bail, ensure, Context, Result};
use serde::Deserialize;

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

/// Parses a `SystemStructure.ssd`. Nested systems, connections to the system's own connectors,
/// a connection from a component to itself and parameter bindings in separate `.ssv` files are
/// refused with a message.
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
    for c in &connections {
        let name = &components[c.from].name;
        ensure!(
            c.from != c.to,
            "connection {name}.{} <- {name}.{}: connects the component {name} to itself (refused: its own output would reach its input a step late)",
            c.input,
            c.output
        );
    }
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

/// Checks the SSP archive `bytes` (shown as `shown` in every message, e.g. its path) before
/// anything of it is written or loaded: the archive ([`Archive::open`]), its
/// `SystemStructure.ssd` ([`crate::xml_check`], [`parse_system_structure`]), each component's
/// source (a file of the archive, by the archive's own entry-name rule), each component's FMU
/// ([`crate::inspect`], within the same limits) and the connections ([`validate`]). The
/// system structure and, in component order, what each component's FMU declares.
pub fn inspect(
    bytes: &[u8],
    shown: &str,
    limits: &ImportLimits,
) -> Result<(SystemStructure, Vec<Description>)> {
    checked(bytes, shown, limits).map_err(crate::archive::one_line)
}

fn checked(
    bytes: &[u8],
    shown: &str,
    limits: &ImportLimits,
) -> Result<(SystemStructure, Vec<Description>)> {
    let mut archive = Archive::open(bytes, shown, limits)?;
    let xml = crate::xml_check::read_from(&mut archive, "SystemStructure.ssd", limits)?;
    let ssd =
        parse_system_structure(&xml).with_context(|| format!("{shown}: SystemStructure.ssd"))?;
    let mut fmus = Vec::with_capacity(ssd.components.len());
    for c in &ssd.components {
        let source = &c.source;
        let what = format!("{shown}: component {}: its source {source}", c.name);
        if let Err(why) = check_name(source) {
            bail!("{what} {why}");
        }
        ensure!(
            archive.kind(source) == Some(EntryKind::File),
            "{what} is not in the archive"
        );
        let fmu = archive
            .read(source, limits.max_unpacked_bytes)
            .map_err(|why| anyhow!("{shown}: {why}"))?;
        let inner = format!("{shown}: component {} ({source})", c.name);
        fmus.push(crate::description::inspect(&fmu, &inner, limits)?);
    }
    validate(&ssd, &fmus.iter().collect::<Vec<_>>()).with_context(|| shown.to_string())?;
    Ok((ssd, fmus))
}

/// Checks the connections of `ssd` against what the components' FMUs declare (`fmus`, in component order) before anything runs:
/// each end names a variable of its component, a connection runs from an output to an input,
/// both ends are Real (the master exchanges Real values) with the same unit where both declare
/// one, and an input has one source. The message names the connection as `to.input <- from.output`.
pub fn validate(ssd: &SystemStructure, fmus: &[&Description]) -> Result<()> {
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
