//! An FMI 2.0 and FMI 3.0 Co-Simulation importer: unzips a `.fmu`, reads the version from its
//! modelDescription.xml, parses it (FMI 2.0 with fmi-schema; FMI 3.0 with serde, see
//! [`fmi3_description`]), loads the binary with libloading and drives instances through one
//! interface whatever the version. The FMU's messages reach the user through a logger; an error
//! status becomes an `Err` carrying the FMU's message.

use anyhow::{anyhow, bail, Context, Result};
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::types as t3;
use fmi_schema::fmi2::{Causality, Fmi2ModelDescription, ScalarVariableElement};
use libloading::Library;
use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;

/// An FMI version.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

impl FmiVersion {
    /// "2.0" or "3.0".
    pub fn name(self) -> &'static str {
        match self {
            Self::V2 => "2.0",
            Self::V3 => "3.0",
        }
    }
}

/// The platform folder of `binaries/` for this machine in FMI `version`, and the library's
/// file suffix. On aarch64 Linux, which FMI 2.0 names no folder for, both versions use FMI
/// 3.0's `aarch64-linux` (the packaged FMUs carry their ARM binaries there).
pub fn platform_of(version: FmiVersion) -> Result<(&'static str, &'static str)> {
    let v2 = version == FmiVersion::V2;
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok((if v2 { "linux64" } else { "x86_64-linux" }, "so")),
        ("linux", "x86") => Ok((if v2 { "linux32" } else { "x86-linux" }, "so")),
        ("linux", "aarch64") => Ok(("aarch64-linux", "so")),
        ("macos", "aarch64") if !v2 => Ok(("aarch64-darwin", "dylib")),
        ("macos", _) => Ok((if v2 { "darwin64" } else { "x86_64-darwin" }, "dylib")),
        ("windows", "x86_64") => Ok((if v2 { "win64" } else { "x86_64-windows" }, "dll")),
        (os, arch) => bail!("no FMI platform folder for {os}/{arch}"),
    }
}

/// A message the FMU sent to the logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    /// The instance name.
    pub instance: String,
    /// The fmi2Status of the message.
    pub status: fmi2Status,
    /// The log category.
    pub category: String,
    /// The formatted text.
    pub message: String,
}

/// Where an instance's messages go: kept for error reports and passed on to stderr: warnings
/// always, every message when `echo` is set. An error message is not printed when it arrives:
/// the failed call's error carries it, so it appears once.
#[derive(Debug, Default)]
pub struct LogSink {
    /// The instance's name (FMI 3.0 loggers are not told it).
    instance: String,
    messages: Mutex<Vec<LogMessage>>,
    /// Print every message to stderr as it arrives, not only warnings and errors.
    pub echo: bool,
}

impl LogSink {
    /// All messages received so far.
    pub fn messages(&self) -> Vec<LogMessage> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

fn text(ptr: *const c_char) -> String {
    if ptr.is_null() {
        String::new()
    } else {
        // SAFETY: the FMU passes NUL-terminated strings.
        unsafe { CStr::from_ptr(ptr) }
            .to_string_lossy()
            .into_owned()
    }
}

/// Receives the formatted messages from the C shim `prnn_master_logger`.
///
/// # Safety
/// `env` is the `LogSink` this importer registered as component environment.
#[no_mangle]
pub unsafe extern "C" fn prnn_master_log_sink(
    env: *mut c_void,
    instance: *const c_char,
    status: fmi2Status,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: see the function's contract.
    let sink = unsafe { &*(env as *const LogSink) };
    sink.receive(LogMessage {
        instance: text(instance),
        status,
        category: text(category),
        message: text(message),
    });
}

/// The FMI 3.0 logger: plain text, no format directives.
///
/// # Safety
/// `env` is the `LogSink` this importer registered as instance environment.
unsafe extern "C" fn log_message3(
    env: *mut c_void,
    status: t3::fmi3Status,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: see the function's contract.
    let sink = unsafe { &*(env as *const LogSink) };
    sink.receive(LogMessage {
        instance: sink.instance.clone(),
        status,
        category: text(category),
        message: text(message),
    });
}

impl LogSink {
    fn receive(&self, msg: LogMessage) {
        let status = msg.status;
        let sink = self;
        if sink.echo || status == FMI2_WARNING || status == FMI2_DISCARD {
            eprintln!(
                "[{}] {} {}: {}",
                msg.instance,
                status_name(status),
                msg.category,
                msg.message
            );
        }
        if let Ok(mut m) = sink.messages.lock() {
            m.push(msg);
        }
    }
}

extern "C" {
    fn prnn_master_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

/// The name of an fmi2Status value.
pub fn status_name(status: fmi2Status) -> &'static str {
    match status {
        FMI2_OK => "OK",
        FMI2_WARNING => "Warning",
        FMI2_DISCARD => "Discard",
        FMI2_ERROR => "Error",
        FMI2_FATAL => "Fatal",
        FMI2_PENDING => "Pending",
        _ => "unknown status",
    }
}

type Instantiate = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
type Free = unsafe extern "C" fn(fmi2Component);
type Setup = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    fmi2Real,
    fmi2Real,
    fmi2Boolean,
    fmi2Real,
) -> fmi2Status;
type Plain = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
type Get<T> = unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut T) -> fmi2Status;
type Set<T> = unsafe extern "C" fn(fmi2Component, *const u32, usize, *const T) -> fmi2Status;
type DoStep = unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;

/// The FMI 2.0 functions the importer calls.
struct Api2 {
    instantiate: Instantiate,
    free_instance: Free,
    setup_experiment: Setup,
    enter_initialization_mode: Plain,
    exit_initialization_mode: Plain,
    terminate: Plain,
    get_real: Get<f64>,
    set_real: Set<f64>,
    get_integer: Get<i32>,
    set_integer: Set<i32>,
    get_boolean: Get<i32>,
    set_boolean: Set<i32>,
    do_step: DoStep,
}

type Instantiate3 = unsafe extern "C" fn(
    t3::fmi3String,
    t3::fmi3String,
    t3::fmi3String,
    t3::fmi3Boolean,
    t3::fmi3Boolean,
    t3::fmi3Boolean,
    t3::fmi3Boolean,
    *const u32,
    usize,
    t3::fmi3InstanceEnvironment,
    t3::fmi3LogMessageCallback,
    t3::fmi3IntermediateUpdateCallback,
) -> t3::fmi3Instance;
type EnterInit3 = unsafe extern "C" fn(
    t3::fmi3Instance,
    t3::fmi3Boolean,
    f64,
    f64,
    t3::fmi3Boolean,
    f64,
) -> t3::fmi3Status;
type Get3<T> =
    unsafe extern "C" fn(t3::fmi3Instance, *const u32, usize, *mut T, usize) -> t3::fmi3Status;
type Set3<T> =
    unsafe extern "C" fn(t3::fmi3Instance, *const u32, usize, *const T, usize) -> t3::fmi3Status;
type DoStep3 = unsafe extern "C" fn(
    t3::fmi3Instance,
    f64,
    f64,
    t3::fmi3Boolean,
    *mut t3::fmi3Boolean,
    *mut t3::fmi3Boolean,
    *mut t3::fmi3Boolean,
    *mut f64,
) -> t3::fmi3Status;

/// The FMI 3.0 functions the importer calls.
struct Api3 {
    instantiate: Instantiate3,
    free_instance: Free,
    enter_initialization_mode: EnterInit3,
    exit_initialization_mode: Plain,
    terminate: Plain,
    get_float64: Get3<f64>,
    set_float64: Set3<f64>,
    get_int32: Get3<i32>,
    set_int32: Set3<i32>,
    get_int64: Get3<i64>,
    set_int64: Set3<i64>,
    get_boolean: Get3<u8>,
    set_boolean: Set3<u8>,
    do_step: DoStep3,
}

enum Api {
    V2(Api2),
    V3(Api3),
}

/// The base type of a variable of an imported FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseType {
    /// FMI 2.0 Real, FMI 3.0 Float64.
    Real,
    /// FMI 2.0 Integer, FMI 3.0 Int32.
    Integer,
    /// An enumeration (FMI 2.0: set as Integer; FMI 3.0: as Int64).
    Enumeration,
    /// FMI 3.0 Int64.
    Int64,
    /// Boolean.
    Boolean,
    /// String (read and written by no part of this importer).
    String,
    /// Another FMI 3.0 type (Float32, the small integers, Binary, Clock), not read or written.
    Other,
}

/// A variable of an imported FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedVariable {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Causality as in the XML (`input`, `output`, `parameter`, ...).
    pub causality: String,
    /// Variability as in the XML, with the standard's default where it is absent
    /// (`continuous` for Real / Float variables, `discrete` for the others).
    pub variability: String,
    /// Base type.
    pub base_type: BaseType,
}

/// The parts of an FMI 3.0 modelDescription.xml the importer reads; everything else is
/// ignored, so every valid FMI 3.0 description parses.
pub mod fmi3_description {
    use serde::Deserialize;

    /// The root element.
    #[derive(Debug, Deserialize)]
    pub struct ModelDescription {
        /// `fmiVersion`.
        #[serde(rename = "@fmiVersion")]
        pub fmi_version: String,
        /// `modelName`.
        #[serde(rename = "@modelName")]
        pub model_name: String,
        /// `instantiationToken`.
        #[serde(rename = "@instantiationToken")]
        pub instantiation_token: String,
        /// The Co-Simulation interface, if provided.
        #[serde(rename = "CoSimulation")]
        pub co_simulation: Option<Interface>,
        /// The variables.
        #[serde(rename = "ModelVariables", default)]
        pub model_variables: ModelVariables,
    }

    /// An interface element (`CoSimulation`).
    #[derive(Debug, Deserialize)]
    pub struct Interface {
        /// `modelIdentifier`: the binary's file stem.
        #[serde(rename = "@modelIdentifier")]
        pub model_identifier: String,
    }

    /// `ModelVariables`.
    #[derive(Debug, Default, Deserialize)]
    pub struct ModelVariables {
        /// The variables, in XML order.
        #[serde(rename = "$value", default)]
        pub variables: Vec<Variable>,
    }

    /// A variable element, by type.
    #[derive(Debug, Deserialize)]
    #[allow(missing_docs)]
    pub enum Variable {
        Float32(Attributes),
        Float64(Attributes),
        Int8(Attributes),
        UInt8(Attributes),
        Int16(Attributes),
        UInt16(Attributes),
        Int32(Attributes),
        UInt32(Attributes),
        Int64(Attributes),
        UInt64(Attributes),
        Boolean(Attributes),
        String(Attributes),
        Binary(Attributes),
        Clock(Attributes),
        Enumeration(Attributes),
    }

    /// The attributes of a variable the importer reads.
    #[derive(Debug, Deserialize)]
    pub struct Attributes {
        /// `name`.
        #[serde(rename = "@name")]
        pub name: String,
        /// `valueReference`.
        #[serde(rename = "@valueReference")]
        pub value_reference: u32,
        /// `causality` (default `local`).
        #[serde(rename = "@causality")]
        pub causality: Option<String>,
        /// `variability`.
        #[serde(rename = "@variability")]
        pub variability: Option<String>,
    }
}

/// The enumeration types of a model description and the variables that declare them, the same
/// for both versions: FMI 2.0 `SimpleType/Enumeration/Item` and `ScalarVariable/Enumeration
/// @declaredType`, FMI 3.0 `EnumerationType/Item` and `Enumeration @declaredType`.
mod enumerations {
    use super::FmiVersion;
    use anyhow::{anyhow, Result};
    use serde::Deserialize;
    use std::collections::BTreeMap;

    #[derive(Deserialize)]
    struct Root {
        #[serde(rename = "TypeDefinitions", default)]
        types: Types,
        #[serde(rename = "ModelVariables", default)]
        variables: Variables,
    }

    #[derive(Deserialize, Default)]
    struct Types {
        #[serde(rename = "$value", default)]
        types: Vec<TypeDef>,
    }

    #[derive(Deserialize)]
    enum TypeDef {
        SimpleType(SimpleType),
        EnumerationType(Enumeration3),
        #[serde(other)]
        Other,
    }

    #[derive(Deserialize)]
    struct SimpleType {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "Enumeration")]
        enumeration: Option<Items>,
    }

    #[derive(Deserialize)]
    struct Enumeration3 {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "Item", default)]
        items: Vec<Item>,
    }

    #[derive(Deserialize)]
    struct Items {
        #[serde(rename = "Item", default)]
        items: Vec<Item>,
    }

    #[derive(Deserialize)]
    struct Item {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "@value")]
        value: i64,
    }

    #[derive(Deserialize, Default)]
    struct Variables {
        #[serde(rename = "$value", default)]
        variables: Vec<Var>,
    }

    #[derive(Deserialize)]
    enum Var {
        ScalarVariable(Scalar2),
        Enumeration(Declared),
        #[serde(other)]
        Other,
    }

    #[derive(Deserialize)]
    struct Scalar2 {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "Enumeration")]
        enumeration: Option<Declared2>,
    }

    #[derive(Deserialize)]
    struct Declared2 {
        #[serde(rename = "@declaredType")]
        declared_type: String,
    }

    #[derive(Deserialize)]
    struct Declared {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "@declaredType")]
        declared_type: String,
    }

    /// `{variable name: [(item name, value)]}` for every enumeration variable of `xml`.
    pub fn items_by_variable(
        xml: &str,
        version: FmiVersion,
    ) -> Result<BTreeMap<String, Vec<(String, i64)>>> {
        let root: Root = quick_xml::de::from_str(xml).map_err(|e| anyhow!("{e}"))?;
        let mut types = BTreeMap::new();
        for t in root.types.types {
            match t {
                TypeDef::SimpleType(SimpleType {
                    name,
                    enumeration: Some(e),
                }) if version == FmiVersion::V2 => {
                    types.insert(name, e.items);
                }
                TypeDef::EnumerationType(e) if version == FmiVersion::V3 => {
                    types.insert(e.name, e.items);
                }
                _ => {}
            }
        }
        let mut out = BTreeMap::new();
        for v in root.variables.variables {
            let (name, declared) = match v {
                Var::ScalarVariable(Scalar2 {
                    name,
                    enumeration: Some(d),
                }) => (name, d.declared_type),
                Var::Enumeration(d) => (d.name, d.declared_type),
                _ => continue,
            };
            let items = types
                .get(&declared)
                .ok_or_else(|| anyhow!("{name}: no enumeration type {declared}"))?;
            out.insert(
                name,
                items.iter().map(|i| (i.name.clone(), i.value)).collect(),
            );
        }
        Ok(out)
    }
}

/// The unit of each real variable, the same for both versions: FMI 2.0 `ScalarVariable/Real @unit`
/// (or its `declaredType`'s `SimpleType/Real @unit`), FMI 3.0 `Float64 @unit` (or its
/// `declaredType`'s `Float64Type @unit`).
mod units {
    use anyhow::{anyhow, Result};
    use serde::Deserialize;
    use std::collections::BTreeMap;

    #[derive(Deserialize)]
    struct Root {
        #[serde(rename = "TypeDefinitions", default)]
        types: Types,
        #[serde(rename = "ModelVariables", default)]
        variables: Variables,
    }

    #[derive(Deserialize, Default)]
    struct Types {
        #[serde(rename = "$value", default)]
        types: Vec<TypeDef>,
    }

    #[derive(Deserialize)]
    enum TypeDef {
        SimpleType(SimpleType),
        Float64Type(Unit3),
        #[serde(other)]
        Other,
    }

    #[derive(Deserialize)]
    struct SimpleType {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "Real")]
        real: Option<Real2>,
    }

    #[derive(Deserialize)]
    struct Real2 {
        #[serde(rename = "@unit")]
        unit: Option<String>,
        #[serde(rename = "@declaredType")]
        declared_type: Option<String>,
    }

    #[derive(Deserialize)]
    struct Unit3 {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "@unit")]
        unit: Option<String>,
        #[serde(rename = "@declaredType")]
        declared_type: Option<String>,
    }

    #[derive(Deserialize, Default)]
    struct Variables {
        #[serde(rename = "$value", default)]
        variables: Vec<Var>,
    }

    #[derive(Deserialize)]
    enum Var {
        ScalarVariable(Scalar2),
        Float64(Unit3),
        #[serde(other)]
        Other,
    }

    #[derive(Deserialize)]
    struct Scalar2 {
        #[serde(rename = "@name")]
        name: String,
        #[serde(rename = "Real")]
        real: Option<Real2>,
    }

    /// `{variable name: unit}` for every real variable of `xml` that has a unit.
    pub fn unit_by_variable(xml: &str) -> Result<BTreeMap<String, String>> {
        let root: Root = quick_xml::de::from_str(xml).map_err(|e| anyhow!("{e}"))?;
        let mut declared = BTreeMap::new();
        for t in root.types.types {
            match t {
                TypeDef::SimpleType(SimpleType {
                    name,
                    real: Some(Real2 { unit: Some(u), .. }),
                }) => {
                    declared.insert(name, u);
                }
                TypeDef::Float64Type(Unit3 {
                    name,
                    unit: Some(u),
                    ..
                }) => {
                    declared.insert(name, u);
                }
                _ => {}
            }
        }
        let mut out = BTreeMap::new();
        for v in root.variables.variables {
            let (name, unit, declared_type) = match v {
                Var::ScalarVariable(Scalar2 {
                    name,
                    real: Some(r),
                }) => (name, r.unit, r.declared_type),
                Var::Float64(f) => (f.name, f.unit, f.declared_type),
                _ => continue,
            };
            if let Some(unit) =
                unit.or_else(|| declared_type.and_then(|d| declared.get(&d).cloned()))
            {
                out.insert(name, unit);
            }
        }
        Ok(out)
    }
}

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

/// An unpacked and loaded FMU (one binary, any number of instances).
pub struct Fmu {
    /// The FMI version of the FMU.
    pub version: FmiVersion,
    /// `modelName`.
    pub model_name: String,
    /// The GUID (FMI 2.0) or instantiation token (FMI 3.0).
    pub token: String,
    /// Its variables in XML order.
    pub variables: Vec<ImportedVariable>,
    /// The items (name, value) of each enumeration variable's declared type, by variable name.
    pub enumerations: std::collections::BTreeMap<String, Vec<(String, i64)>>,
    /// The unit of each real variable that has one, by variable name.
    pub units: std::collections::BTreeMap<String, String>,
    api: Api,
    _library: Library,
    dir: tempfile::TempDir,
}

impl Fmu {
    /// The folder the FMU was unpacked into (it lives as long as the `Fmu`).
    pub fn unpacked_dir(&self) -> &Path {
        self.dir.path()
    }

    /// Unzips `path` into a temporary folder, reads the model description and loads the binary
    /// of this platform. An FMU of a version or kind this importer cannot run (FMI 1.0, Model
    /// Exchange only) is refused with a one-line reason.
    pub fn load(path: &Path) -> Result<Self> {
        let dir = tempfile::Builder::new().prefix("fmu-").tempdir()?;
        let file =
            std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
        zip::ZipArchive::new(file)
            .and_then(|mut z| z.extract(dir.path()))
            .map_err(|e| crate::archive::unzip_error(path, e))?;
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

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Result<&ImportedVariable> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| anyhow!("{} has no variable called {name}", self.model_name))
    }

    /// The variable of value reference `vr`.
    fn by_vr(&self, vr: u32) -> Result<&ImportedVariable> {
        self.variables
            .iter()
            .find(|v| v.vr == vr)
            .ok_or_else(|| anyhow!("{} has no value reference {vr}", self.model_name))
    }

    /// The variables of a causality, in XML order.
    pub fn with_causality<'a>(
        &'a self,
        causality: &'a str,
    ) -> impl Iterator<Item = &'a ImportedVariable> {
        self.variables
            .iter()
            .filter(move |v| v.causality == causality)
    }

    /// A new instance called `name`; its warnings and errors are passed on to stderr, and every
    /// other message too if `echo`.
    pub fn instantiate(&self, name: &str, echo: bool) -> Result<Instance<'_>> {
        let sink = Box::new(LogSink {
            instance: name.to_string(),
            messages: Mutex::new(Vec::new()),
            echo,
        });
        let env: *mut c_void = (&*sink as *const LogSink).cast_mut().cast();
        let cname = CString::new(name)?;
        let token = CString::new(self.token.as_str())?;
        let resources = self.dir.path().join("resources");
        let (component, callbacks) = match &self.api {
            Api::V2(api) => {
                let callbacks = Box::new(fmi2CallbackFunctions {
                    logger: Some(prnn_master_logger),
                    allocateMemory: Some(calloc_cb),
                    freeMemory: Some(free_cb),
                    stepFinished: None,
                    componentEnvironment: env,
                });
                let uri = CString::new(format!("file://{}", resources.display()))?;
                // SAFETY: valid strings and callbacks that outlive the instance (boxed in it).
                let c = unsafe {
                    (api.instantiate)(
                        cname.as_ptr(),
                        FMI2_CO_SIMULATION,
                        token.as_ptr(),
                        uri.as_ptr(),
                        &*callbacks,
                        0,
                        0,
                    )
                };
                (c, Some(callbacks))
            }
            Api::V3(api) => {
                // FMI 3.0 takes a path with a trailing separator.
                let path = CString::new(format!("{}/", resources.display()))?;
                // SAFETY: valid strings; the sink outlives the instance (boxed in it).
                let c = unsafe {
                    (api.instantiate)(
                        cname.as_ptr(),
                        token.as_ptr(),
                        path.as_ptr(),
                        0,
                        0,
                        0,
                        0,
                        std::ptr::null(),
                        0,
                        env,
                        Some(log_message3),
                        None,
                    )
                };
                (c, None)
            }
        };
        if component.is_null() {
            let why = sink
                .messages()
                .last()
                .map(|m| m.message.clone())
                .unwrap_or_else(|| "no message".into());
            bail!("instantiating {name} failed: {why}");
        }
        Ok(Instance {
            fmu: self,
            component,
            name: name.to_string(),
            sink,
            _callbacks: callbacks,
            initialized: false,
        })
    }
}

/// The standard's default variability of a variable without the attribute.
fn default_variability(base_type: BaseType) -> &'static str {
    if base_type == BaseType::Real {
        "continuous"
    } else {
        "discrete"
    }
}

type Parsed = (String, String, String, Vec<ImportedVariable>);

fn parse2(xml: &str) -> Result<Parsed> {
    let md = Fmi2ModelDescription::from_str(xml).map_err(|e| anyhow!("{e:?}"))?;
    let cs = md
        .co_simulation
        .as_ref()
        .ok_or_else(|| anyhow!("no CoSimulation element"))?;
    let variables = md
        .get_model_variables()
        .map(|v| {
            let base_type = match v.elem {
                ScalarVariableElement::Real(_) => BaseType::Real,
                ScalarVariableElement::Integer(_) => BaseType::Integer,
                ScalarVariableElement::Enumeration => BaseType::Enumeration,
                ScalarVariableElement::Boolean(_) => BaseType::Boolean,
                ScalarVariableElement::String => BaseType::String,
            };
            ImportedVariable {
                name: v.name.clone(),
                vr: v.value_reference,
                causality: match v.causality {
                    Causality::Parameter => "parameter",
                    Causality::CalculatedParameter => "calculatedParameter",
                    Causality::Input => "input",
                    Causality::Output => "output",
                    Causality::Local => "local",
                    Causality::Independent => "independent",
                }
                .to_string(),
                variability: v
                    .variability
                    .map(|x| format!("{x:?}").to_lowercase())
                    .unwrap_or_else(|| default_variability(base_type).to_string()),
                base_type,
            }
        })
        .collect();
    Ok((
        md.model_name.clone(),
        md.guid.clone(),
        cs.model_identifier.clone(),
        variables,
    ))
}

fn parse3(xml: &str) -> Result<Parsed> {
    use fmi3_description::Variable as V;
    let md: fmi3_description::ModelDescription =
        quick_xml::de::from_str(xml).map_err(|e| anyhow!("{e}"))?;
    let cs = md
        .co_simulation
        .ok_or_else(|| anyhow!("no CoSimulation element"))?;
    let variables = md
        .model_variables
        .variables
        .into_iter()
        .map(|v| {
            let (base_type, a) = match v {
                V::Float64(a) => (BaseType::Real, a),
                V::Int32(a) => (BaseType::Integer, a),
                V::Int64(a) => (BaseType::Int64, a),
                V::Enumeration(a) => (BaseType::Enumeration, a),
                V::Boolean(a) => (BaseType::Boolean, a),
                V::String(a) => (BaseType::String, a),
                V::Float32(a)
                | V::Int8(a)
                | V::UInt8(a)
                | V::Int16(a)
                | V::UInt16(a)
                | V::UInt32(a)
                | V::UInt64(a)
                | V::Binary(a)
                | V::Clock(a) => (BaseType::Other, a),
            };
            ImportedVariable {
                name: a.name,
                vr: a.value_reference,
                causality: a.causality.unwrap_or_else(|| "local".into()),
                variability: a
                    .variability
                    .unwrap_or_else(|| default_variability(base_type).into()),
                base_type,
            }
        })
        .collect();
    Ok((
        md.model_name,
        md.instantiation_token,
        cs.model_identifier,
        variables,
    ))
}

unsafe extern "C" fn calloc_cb(n: usize, size: usize) -> *mut c_void {
    // SAFETY: plain libc allocation.
    unsafe { libc_calloc(n, size) }
}

unsafe extern "C" fn free_cb(ptr: *mut c_void) {
    // SAFETY: memory from calloc_cb.
    unsafe { libc_free(ptr) }
}

extern "C" {
    #[link_name = "calloc"]
    fn libc_calloc(n: usize, size: usize) -> *mut c_void;
    #[link_name = "free"]
    fn libc_free(ptr: *mut c_void);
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

macro_rules! sym {
    ($lib:expr, $name:literal) => {
        // SAFETY: the symbol has the FMI signature of its name.
        *unsafe { $lib.get(concat!($name, "\0").as_bytes()) }
            .with_context(|| format!("the FMU does not export {}", $name))?
    };
}

fn load_api2(lib: &Library) -> Result<Api2> {
    Ok(Api2 {
        instantiate: sym!(lib, "fmi2Instantiate"),
        free_instance: sym!(lib, "fmi2FreeInstance"),
        setup_experiment: sym!(lib, "fmi2SetupExperiment"),
        enter_initialization_mode: sym!(lib, "fmi2EnterInitializationMode"),
        exit_initialization_mode: sym!(lib, "fmi2ExitInitializationMode"),
        terminate: sym!(lib, "fmi2Terminate"),
        get_real: sym!(lib, "fmi2GetReal"),
        set_real: sym!(lib, "fmi2SetReal"),
        get_integer: sym!(lib, "fmi2GetInteger"),
        set_integer: sym!(lib, "fmi2SetInteger"),
        get_boolean: sym!(lib, "fmi2GetBoolean"),
        set_boolean: sym!(lib, "fmi2SetBoolean"),
        do_step: sym!(lib, "fmi2DoStep"),
    })
}

fn load_api3(lib: &Library) -> Result<Api3> {
    Ok(Api3 {
        instantiate: sym!(lib, "fmi3InstantiateCoSimulation"),
        free_instance: sym!(lib, "fmi3FreeInstance"),
        enter_initialization_mode: sym!(lib, "fmi3EnterInitializationMode"),
        exit_initialization_mode: sym!(lib, "fmi3ExitInitializationMode"),
        terminate: sym!(lib, "fmi3Terminate"),
        get_float64: sym!(lib, "fmi3GetFloat64"),
        set_float64: sym!(lib, "fmi3SetFloat64"),
        get_int32: sym!(lib, "fmi3GetInt32"),
        set_int32: sym!(lib, "fmi3SetInt32"),
        get_int64: sym!(lib, "fmi3GetInt64"),
        set_int64: sym!(lib, "fmi3SetInt64"),
        get_boolean: sym!(lib, "fmi3GetBoolean"),
        set_boolean: sym!(lib, "fmi3SetBoolean"),
        do_step: sym!(lib, "fmi3DoStep"),
    })
}

/// One instance of an imported FMU. Freed when dropped.
pub struct Instance<'a> {
    fmu: &'a Fmu,
    component: fmi2Component,
    name: String,
    sink: Box<LogSink>,
    _callbacks: Option<Box<fmi2CallbackFunctions>>,
    initialized: bool,
}

impl Instance<'_> {
    /// Turns an error status into an `Err` with the FMU's last error message.
    fn check(&self, function: &str, status: fmi2Status) -> Result<()> {
        if status == FMI2_OK || status == FMI2_WARNING {
            return Ok(());
        }
        let detail = self
            .sink
            .messages()
            .into_iter()
            .rev()
            .find(|m| m.status >= FMI2_WARNING)
            .map(|m| format!(": {}", m.message))
            .unwrap_or_default();
        bail!(
            "{function} of {} returned {}{detail}",
            self.name,
            status_name(status)
        )
    }

    /// The function's name in the FMU's version: `fmi2{v2}` or `fmi3{v3}`.
    fn name_of(&self, v2: &str, v3: &str) -> String {
        match self.fmu.version {
            FmiVersion::V2 => format!("fmi2{v2}"),
            FmiVersion::V3 => format!("fmi3{v3}"),
        }
    }

    /// The messages the FMU logged.
    pub fn messages(&self) -> Vec<LogMessage> {
        self.sink.messages()
    }

    /// Enters initialization mode with the experiment's start and stop time (FMI 2.0:
    /// `fmi2SetupExperiment` and `fmi2EnterInitializationMode`).
    pub fn enter_initialization(&mut self, start: f64, stop: Option<f64>) -> Result<()> {
        let (defined, stop) = (stop.is_some(), stop.unwrap_or(0.0));
        match &self.fmu.api {
            Api::V2(api) => {
                // SAFETY: a live component.
                let s = unsafe {
                    (api.setup_experiment)(self.component, 0, 0.0, start, defined.into(), stop)
                };
                self.check("fmi2SetupExperiment", s)?;
                let s = unsafe { (api.enter_initialization_mode)(self.component) };
                self.check("fmi2EnterInitializationMode", s)
            }
            Api::V3(api) => {
                // SAFETY: a live instance.
                let s = unsafe {
                    (api.enter_initialization_mode)(
                        self.component,
                        0,
                        0.0,
                        start,
                        defined.into(),
                        stop,
                    )
                };
                self.check("fmi3EnterInitializationMode", s)
            }
        }
    }

    /// Exits initialization mode.
    pub fn exit_initialization(&mut self) -> Result<()> {
        let f = match &self.fmu.api {
            Api::V2(api) => api.exit_initialization_mode,
            Api::V3(api) => api.exit_initialization_mode,
        };
        // SAFETY: a live component.
        let s = unsafe { f(self.component) };
        self.check(
            &self.name_of("ExitInitializationMode", "ExitInitializationMode"),
            s,
        )?;
        self.initialized = true;
        Ok(())
    }

    /// Sets Real (FMI 3.0: Float64) variables.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        assert_eq!(vrs.len(), values.len());
        let (n, c) = (vrs.len(), self.component);
        // SAFETY: arrays of length n and a live component.
        let (s, f) = unsafe {
            match &self.fmu.api {
                Api::V2(api) => (
                    (api.set_real)(c, vrs.as_ptr(), n, values.as_ptr()),
                    "fmi2SetReal",
                ),
                Api::V3(api) => (
                    (api.set_float64)(c, vrs.as_ptr(), n, values.as_ptr(), n),
                    "fmi3SetFloat64",
                ),
            }
        };
        self.check(f, s)
    }

    /// Gets Real (FMI 3.0: Float64) variables.
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        assert_eq!(vrs.len(), values.len());
        let (n, c) = (vrs.len(), self.component);
        // SAFETY: arrays of length n and a live component.
        let (s, f) = unsafe {
            match &self.fmu.api {
                Api::V2(api) => (
                    (api.get_real)(c, vrs.as_ptr(), n, values.as_mut_ptr()),
                    "fmi2GetReal",
                ),
                Api::V3(api) => (
                    (api.get_float64)(c, vrs.as_ptr(), n, values.as_mut_ptr(), n),
                    "fmi3GetFloat64",
                ),
            }
        };
        self.check(f, s)
    }

    /// Sets integer-valued variables: Integer and Enumeration (FMI 3.0: Int32 one by one
    /// through `fmi3SetInt32`, Enumeration and Int64 through `fmi3SetInt64`).
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        assert_eq!(vrs.len(), values.len());
        let c = self.component;
        match &self.fmu.api {
            Api::V2(api) => {
                // SAFETY: arrays of the given length and a live component.
                let s = unsafe { (api.set_integer)(c, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
                self.check("fmi2SetInteger", s)
            }
            Api::V3(api) => {
                for (&vr, &v) in vrs.iter().zip(values) {
                    let (s, f) = match self.fmu.by_vr(vr)?.base_type {
                        // SAFETY: one-element arrays and a live instance.
                        BaseType::Integer => {
                            (unsafe { (api.set_int32)(c, &vr, 1, &v, 1) }, "fmi3SetInt32")
                        }
                        BaseType::Enumeration | BaseType::Int64 => {
                            let v = i64::from(v);
                            (unsafe { (api.set_int64)(c, &vr, 1, &v, 1) }, "fmi3SetInt64")
                        }
                        other => bail!("value reference {vr} is a {other:?}, not an integer"),
                    };
                    self.check(f, s)?;
                }
                Ok(())
            }
        }
    }

    /// Gets integer-valued variables (see [`Instance::set_integer`]).
    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<()> {
        assert_eq!(vrs.len(), values.len());
        let c = self.component;
        match &self.fmu.api {
            Api::V2(api) => {
                // SAFETY: arrays of the given length and a live component.
                let s =
                    unsafe { (api.get_integer)(c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
                self.check("fmi2GetInteger", s)
            }
            Api::V3(api) => {
                for (&vr, out) in vrs.iter().zip(values) {
                    match self.fmu.by_vr(vr)?.base_type {
                        BaseType::Integer => {
                            // SAFETY: one-element arrays and a live instance.
                            let s = unsafe { (api.get_int32)(c, &vr, 1, out, 1) };
                            self.check("fmi3GetInt32", s)?;
                        }
                        BaseType::Enumeration | BaseType::Int64 => {
                            let mut v = 0i64;
                            // SAFETY: one-element arrays and a live instance.
                            let s = unsafe { (api.get_int64)(c, &vr, 1, &mut v, 1) };
                            self.check("fmi3GetInt64", s)?;
                            *out = i32::try_from(v)
                                .map_err(|_| anyhow!("value reference {vr} = {v} exceeds i32"))?;
                        }
                        other => bail!("value reference {vr} is a {other:?}, not an integer"),
                    }
                }
                Ok(())
            }
        }
    }

    /// Sets Boolean variables.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        let (n, c) = (vrs.len(), self.component);
        match &self.fmu.api {
            Api::V2(api) => {
                let ints: Vec<i32> = values.iter().map(|&b| i32::from(b)).collect();
                // SAFETY: arrays of length n and a live component.
                let s = unsafe { (api.set_boolean)(c, vrs.as_ptr(), n, ints.as_ptr()) };
                self.check("fmi2SetBoolean", s)
            }
            Api::V3(api) => {
                let bytes: Vec<u8> = values.iter().map(|&b| u8::from(b)).collect();
                // SAFETY: arrays of length n and a live instance.
                let s = unsafe { (api.set_boolean)(c, vrs.as_ptr(), n, bytes.as_ptr(), n) };
                self.check("fmi3SetBoolean", s)
            }
        }
    }

    /// Gets Boolean variables.
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<()> {
        let (n, c) = (vrs.len(), self.component);
        let raw: Vec<i32> = match &self.fmu.api {
            Api::V2(api) => {
                let mut ints = vec![0; n];
                // SAFETY: arrays of length n and a live component.
                let s = unsafe { (api.get_boolean)(c, vrs.as_ptr(), n, ints.as_mut_ptr()) };
                self.check("fmi2GetBoolean", s)?;
                ints
            }
            Api::V3(api) => {
                let mut bytes = vec![0u8; n];
                // SAFETY: arrays of length n and a live instance.
                let s = unsafe { (api.get_boolean)(c, vrs.as_ptr(), n, bytes.as_mut_ptr(), n) };
                self.check("fmi3GetBoolean", s)?;
                bytes.into_iter().map(i32::from).collect()
            }
        };
        for (v, i) in values.iter_mut().zip(raw) {
            *v = i != 0;
        }
        Ok(())
    }

    /// One communication step from `t` by `h`. An FMI 3.0 FMU that asks for an event, to
    /// terminate, or returns early is an error: the master has no event handling.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        match &self.fmu.api {
            Api::V2(api) => {
                // SAFETY: a live component.
                let s = unsafe { (api.do_step)(self.component, t, h, 1) };
                self.check("fmi2DoStep", s)
            }
            Api::V3(api) => {
                let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, t);
                // SAFETY: a live instance and valid output pointers.
                let s = unsafe {
                    (api.do_step)(
                        self.component,
                        t,
                        h,
                        1,
                        &mut event,
                        &mut terminate,
                        &mut early,
                        &mut last,
                    )
                };
                self.check("fmi3DoStep", s)?;
                if terminate != 0 {
                    bail!(
                        "fmi3DoStep of {} at t = {t}: the FMU asks to terminate",
                        self.name
                    );
                }
                if event != 0 || early != 0 {
                    bail!(
                        "fmi3DoStep of {} at t = {t}: the FMU needs event handling or returned early at {last}, which this master does not do",
                        self.name
                    );
                }
                Ok(())
            }
        }
    }

    /// Sets a start value given as text (e.g. from `--start c1=4`) by variable name, parsed by
    /// the variable's type.
    pub fn set_start_value(&mut self, name: &str, value: &str) -> Result<()> {
        let var = self.fmu.variable(name)?.clone();
        let bad = || {
            anyhow!(
                "start value {name}={value}: not a valid {:?}",
                var.base_type
            )
        };
        match var.base_type {
            BaseType::Real => {
                let v: f64 = value.trim().parse().map_err(|_| bad())?;
                self.set_real(&[var.vr], &[v])
            }
            BaseType::Enumeration => {
                let items = self.fmu.enumerations.get(name).cloned().unwrap_or_default();
                let listed = || {
                    items
                        .iter()
                        .map(|(n, v)| format!("{n} ({v})"))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                let text = value.trim();
                let v = match items.iter().find(|(n, _)| n == text) {
                    Some(&(_, v)) => v,
                    None => text.parse::<i64>().map_err(|_| {
                        anyhow!(
                            "start value {name}={value}: not an item of {name}: use one of {}",
                            listed()
                        )
                    })?,
                };
                if !items.is_empty() && !items.iter().any(|&(_, x)| x == v) {
                    bail!(
                        "start value {name}={value}: not an item of {name}: use one of {}",
                        listed()
                    );
                }
                let v = i32::try_from(v).map_err(|_| bad())?;
                self.set_integer(&[var.vr], &[v])
            }
            BaseType::Integer | BaseType::Int64 => {
                let v: i32 = value.trim().parse().map_err(|_| bad())?;
                self.set_integer(&[var.vr], &[v])
            }
            BaseType::Boolean => {
                let v = match value.trim() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    _ => return Err(bad()),
                };
                self.set_boolean(&[var.vr], &[v])
            }
            BaseType::String | BaseType::Other => {
                bail!(
                    "start value {name}: {:?} variables are not supported",
                    var.base_type
                )
            }
        }
        .with_context(|| format!("setting {name} = {value}"))
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        let (terminate, free) = match &self.fmu.api {
            Api::V2(api) => (api.terminate, api.free_instance),
            Api::V3(api) => (api.terminate, api.free_instance),
        };
        // SAFETY: a live component, freed exactly once.
        unsafe {
            if self.initialized {
                terminate(self.component);
            }
            free(self.component);
        }
    }
}
