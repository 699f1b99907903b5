//! An FMI 2.0 and FMI 3.0 Co-Simulation importer: unzips a `.fmu`, reads the version from its
//! modelDescription.xml, parses it (FMI 2.0 with fmi-schema; FMI 3.0 with serde, see
//! [`fmi3_description`]), loads the binary with libloading and drives instances through one
//! interface whatever the version. The FMU's messages reach the user through a logger; an error
//! status becomes an `Err` carrying the FMU's message.

pub mod archive;
pub mod binary;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod logger;
pub mod model_description;
pub mod xml_check;

pub use archive::ImportLimits;

pub use instance::*;
pub use logger::{status_name, LogMessage, LogSink};
pub use model_description::*;

use anyhow::{anyhow, bail, Context, Result};
use fmi2::{load_api2, parse2};
use fmi3::{load_api3, parse3};
use libloading::Library;
use std::path::Path;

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

impl Fmu {
    /// Unzips `path` into a temporary folder, reads the model description and loads the binary
    /// of this platform, within the default [`ImportLimits`]. An FMU of a version or kind this
    /// importer cannot run (FMI 1.0, Model Exchange only) is refused with a one-line reason.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &ImportLimits::DEFAULT)
    }

    /// [`Fmu::load`] within `limits`. Nothing of the FMU is trusted before it is loaded: the
    /// archive is unpacked by [`archive::unpack`], its model description checked by
    /// [`xml_check`] and its variables for names and value references given twice, and the
    /// binary by [`binary::check`]; each refusal is one line naming the FMU.
    pub fn load_with(path: &Path, limits: &ImportLimits) -> Result<Self> {
        let dir = tempfile::Builder::new().prefix("fmu-").tempdir()?;
        let registered = crate::cleanup::register(dir.path());
        archive::unpack(path, dir.path(), limits)?;
        let xml = xml_check::read_checked(path, dir.path(), "modelDescription.xml", limits)?;
        let root: Root = quick_xml::de::from_str(&xml).map_err(|e| {
            anyhow!(
                "{}: modelDescription.xml is not an FMI model description: {e}",
                path.display()
            )
        })?;
        let version = match root.fmi_version.as_deref() {
            Some("2.0") => FmiVersion::V2,
            Some(v) if v.starts_with("3.") => FmiVersion::V3,
            Some(v) => bail!(
                "{} is an FMI {v} FMU: this importer runs FMI 2.0 and 3.0 Co-Simulation FMUs",
                path.display()
            ),
            None => bail!("{}: modelDescription.xml has no fmiVersion", path.display()),
        };
        if root.co_simulation.is_none() {
            let kind = if root.model_exchange.is_some() {
                "a Model Exchange FMU"
            } else {
                "no Co-Simulation FMU"
            };
            bail!(
                "{} is {kind} (no CoSimulation element): this importer runs Co-Simulation FMUs",
                path.display()
            );
        }
        let (model_name, token, model_identifier, variables) = match version {
            FmiVersion::V2 => parse2(&xml),
            FmiVersion::V3 => parse3(&xml),
        }
        .with_context(|| format!("{}: reading modelDescription.xml", path.display()))?;
        let enumerations = enumerations::items_by_variable(&xml, version)
            .with_context(|| format!("{}: reading the enumeration types", path.display()))?;
        let units = units::unit_by_variable(&xml)
            .with_context(|| format!("{}: reading the units", path.display()))?;
        distinct(&variables, version)
            .map_err(|why| anyhow!("{}: modelDescription.xml {why}", path.display()))?;
        let (platform, suffix) = platform_of(version)?;
        let shown = format!("binaries/{platform}/{model_identifier}.{suffix}");
        let binary = dir.path().join(&shown);
        binary::check(&binary, &shown).map_err(|why| anyhow!("{}: {why}", path.display()))?;
        // SAFETY: loading a shared library runs its initialisers; an FMU is trusted code once
        // its archive, description and binary have passed the checks above.
        let library = unsafe { Library::new(&binary) }
            .map_err(|e| anyhow!("{}: loading {shown}: {e}", path.display()))?;
        let api = match version {
            FmiVersion::V2 => load_api2(&library).map(Api::V2),
            FmiVersion::V3 => load_api3(&library).map(Api::V3),
        }
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        Ok(Self {
            version,
            model_name,
            token,
            variables,
            enumerations,
            units,
            api,
            _library: library,
            dir,
            _registered: registered,
        })
    }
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
