//! An FMI 2.0 and FMI 3.0 Co-Simulation importer: unzips a `.fmu`, reads the version from its
//! modelDescription.xml, parses it (FMI 2.0 with fmi-schema; FMI 3.0 with serde, see
//! [`fmi3_description`]), loads the binary with libloading and drives instances through one
//! interface whatever the version. The FMU's messages reach the user through a logger; an error
//! status becomes an `Err` carrying the FMU's message.

pub mod archive;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod logger;
pub mod model_description;

pub use instance::*;
pub use logger::{status_name, LogMessage, LogSink};
pub use model_description::*;

use anyhow::{anyhow, bail, Context, Result};
use fmi2::{load_api2, parse2};
use fmi3::{load_api3, parse3};
use libloading::Library;
use std::path::{Path, PathBuf};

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
    /// of this platform. An FMU of a version or kind this importer cannot run (FMI 1.0, Model
    /// Exchange only) is refused with a one-line reason.
    pub fn load(path: &Path) -> Result<Self> {
        let dir = tempfile::Builder::new().prefix("fmu-").tempdir()?;
        let file =
            std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
        zip::ZipArchive::new(file)
            .and_then(|mut z| z.extract(dir.path()))
            .map_err(|e| crate::import::archive::unzip_error(path, e))?;
        let xml = std::fs::read_to_string(dir.path().join("modelDescription.xml"))
            .with_context(|| format!("{}: reading modelDescription.xml", path.display()))?;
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
        let binary = binary_path(dir.path(), version, &model_identifier)?;
        // SAFETY: loading a shared library runs its initialisers; an FMU is trusted code.
        let library = unsafe { Library::new(&binary) }
            .with_context(|| format!("loading {}", binary.display()))?;
        let api = match version {
            FmiVersion::V2 => Api::V2(load_api2(&library)?),
            FmiVersion::V3 => Api::V3(load_api3(&library)?),
        };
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
        })
    }
}

fn binary_path(dir: &Path, version: FmiVersion, id: &str) -> Result<PathBuf> {
    let (platform, suffix) = platform_of(version)?;
    let path = dir
        .join("binaries")
        .join(platform)
        .join(format!("{id}.{suffix}"));
    if !path.is_file() {
        bail!("the FMU has no binary binaries/{platform}/{id}.{suffix}");
    }
    Ok(path)
}
