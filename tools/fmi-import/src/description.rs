//! What an FMU's model description declares ([`Description`]), read from its text, and the
//! check of an FMU from its archive's bytes ([`inspect`]) that comes before anything of it is
//! written or loaded.

use crate::archive::{self, ImportLimits};
use crate::fmi2::parse2;
use crate::fmi3::parse3;
use crate::model_description::*;
use crate::{binary, xml_check};
use anyhow::{anyhow, bail, Context, Result};

/// The root element's `fmiVersion`, read before the version's own parser runs.
#[derive(serde::Deserialize)]
struct Root {
    #[serde(rename = "@fmiVersion")]
    fmi_version: Option<String>,
    #[serde(rename = "CoSimulation")]
    co_simulation: Option<serde::de::IgnoredAny>,
    #[serde(rename = "ModelExchange")]
    model_exchange: Option<serde::de::IgnoredAny>,
}

/// What an FMU's model description declares, read and checked: its version, names, variables,
/// enumerations and units. The part of an FMU that needs no binary.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    /// The FMI version of the FMU.
    pub version: FmiVersion,
    /// `modelName`.
    pub model_name: String,
    /// The GUID (FMI 2.0) or instantiation token (FMI 3.0).
    pub token: String,
    /// The Co-Simulation `modelIdentifier`: the name of its binary.
    pub model_identifier: String,
    /// Its variables in XML order.
    pub variables: Vec<ImportedVariable>,
    /// The items (name, value) of each enumeration variable's declared type, by variable name.
    pub enumerations: std::collections::BTreeMap<String, Vec<(String, i64)>>,
    /// The unit of each real variable that has one, by variable name.
    pub units: std::collections::BTreeMap<String, String>,
}

impl Description {
    /// Reads the model description `xml` (text that passed [`xml_check::check_text`]) of the
    /// FMU shown as `shown`. A version or kind this importer cannot run (FMI 1.0, Model
    /// Exchange only), and variables that share a name or a value reference where the standard
    /// forbids it, are refused with a one-line reason naming `shown`.
    pub fn read(xml: &str, shown: &str) -> Result<Self> {
        Self::read_checked(xml, shown).map_err(archive::one_line)
    }

    fn read_checked(xml: &str, shown: &str) -> Result<Self> {
        let root: Root = quick_xml::de::from_str(xml).map_err(|e| {
            anyhow!("{shown}: modelDescription.xml is not an FMI model description: {e}")
        })?;
        let version = match root.fmi_version.as_deref() {
            Some("2.0") => FmiVersion::V2,
            Some(v) if v.starts_with("3.") => FmiVersion::V3,
            Some(v) => bail!(
                "{shown} is an FMI {v} FMU: this importer runs FMI 2.0 and 3.0 Co-Simulation FMUs"
            ),
            None => bail!("{shown}: modelDescription.xml has no fmiVersion"),
        };
        if root.co_simulation.is_none() {
            let kind = if root.model_exchange.is_some() {
                "a Model Exchange FMU"
            } else {
                "no Co-Simulation FMU"
            };
            bail!(
                "{shown} is {kind} (no CoSimulation element): this importer runs Co-Simulation FMUs"
            );
        }
        let (model_name, token, model_identifier, variables) = match version {
            FmiVersion::V2 => parse2(xml),
            FmiVersion::V3 => parse3(xml),
        }
        .with_context(|| format!("{shown}: reading modelDescription.xml"))?;
        let enumerations = enumerations::items_by_variable(xml, version)
            .with_context(|| format!("{shown}: reading the enumeration types"))?;
        let units =
            units::unit_by_variable(xml).with_context(|| format!("{shown}: reading the units"))?;
        distinct(&variables, version)
            .map_err(|why| anyhow!("{shown}: modelDescription.xml {why}"))?;
        Ok(Self {
            version,
            model_name,
            token,
            model_identifier,
            variables,
            enumerations,
            units,
        })
    }

    /// The path inside the FMU of the binary this machine loads.
    pub fn binary_path(&self) -> Result<String> {
        let (platform, suffix) = platform_of(self.version)?;
        Ok(format!(
            "binaries/{platform}/{}.{suffix}",
            self.model_identifier
        ))
    }
}

/// Checks the FMU archive `bytes` (shown as `shown` in every message, e.g. its path) as
/// [`Fmu::load_with`] does before it writes or loads anything: the archive
/// ([`archive::Archive::open`]), its model description ([`xml_check`], [`Description::read`])
/// and the header of this platform's binary ([`binary::check`]); what it declares.
pub fn inspect(bytes: &[u8], shown: &str, limits: &ImportLimits) -> Result<Description> {
    let mut archive = archive::Archive::open(bytes, shown, limits)?;
    inspect_archive(&mut archive, limits)
}

/// [`inspect`] of an archive already opened; every refusal one line ([`archive::one_line`]).
pub(crate) fn inspect_archive(
    archive: &mut archive::Archive<'_>,
    limits: &ImportLimits,
) -> Result<Description> {
    checked(archive, limits).map_err(archive::one_line)
}

fn checked(archive: &mut archive::Archive<'_>, limits: &ImportLimits) -> Result<Description> {
    let xml = xml_check::read_from(archive, "modelDescription.xml", limits)?;
    let description = Description::read(&xml, archive.shown())?;
    let binary = description.binary_path()?;
    binary::check(archive, &binary, limits).map_err(|why| anyhow!("{}: {why}", archive.shown()))?;
    Ok(description)
}

/// Refuses variables that share a name, or a value reference where the standard forbids it: in
/// FMI 3.0 every value reference is one variable's; in FMI 2.0 an alias shares its value
/// reference with variables of the same base type only.
fn distinct(variables: &[ImportedVariable], version: FmiVersion) -> Result<()> {
    let mut names = std::collections::BTreeSet::new();
    let mut by_vr = std::collections::BTreeMap::new();
    for v in variables {
        if !names.insert(v.name.as_str()) {
            bail!("declares the variable {} twice", v.name);
        }
        if let Some(first) = by_vr.insert(v.vr, v) {
            let alias = version == FmiVersion::V2 && first.base_type == v.base_type;
            if !alias {
                bail!(
                    "gives the value reference {} to both {} and {}{}",
                    v.vr,
                    first.name,
                    v.name,
                    if version == FmiVersion::V2 {
                        " of different types (an FMI 2.0 alias has its variable's type)"
                    } else {
                        " (FMI 3.0 value references are unique)"
                    }
                );
            }
        }
    }
    Ok(())
}
