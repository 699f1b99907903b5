//! A loaded FMU ([`Fmu`]: its variables, its API) and its instances ([`Instance`]), one
//! interface whatever the version, and the [`Slave`] trait an instance implements.

use super::fmi2::*;
use super::fmi3::*;
use super::logger::*;
use super::model_description::*;
use crate::archive::{self, ImportLimits};
use crate::description::{inspect_archive, Description};
use crate::fmi2::load_api2;
use crate::fmi3::load_api3;
use crate::start::{StartValue, ValueKind};
use anyhow::{anyhow, bail, Context, Result};
use fmi_export::fmi2::types::*;
use libloading::Library;
use std::ffi::{c_void, CString};
use std::path::Path;
use std::sync::Mutex;

pub(crate) enum Api {
    V2(Api2),
    V3(Api3),
}

/// An unpacked and loaded FMU (one binary, any number of instances). What it declares is its
/// [`Description`], which it dereferences to (`fmu.variables`, `fmu.variable(name)`).
pub struct Fmu {
    /// What its model description declares.
    pub description: Description,
    pub(crate) api: Api,
    pub(crate) _library: Library,
    /// The folder it was unpacked into, removed with it (and on an interrupt).
    pub(crate) dir: crate::cleanup::TempFolder,
}

impl std::ops::Deref for Fmu {
    type Target = Description;

    fn deref(&self) -> &Description {
        &self.description
    }
}

impl Description {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Result<&ImportedVariable> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| anyhow!("{} has no variable called {name}", self.model_name))
    }

    /// The type a start value of the variable called `name` is read as ([`StartValue::parse`]).
    pub fn value_kind(&self, name: &str) -> Result<ValueKind> {
        let var = self.variable(name)?;
        Ok(match var.base_type {
            BaseType::Real => ValueKind::Real,
            BaseType::Integer | BaseType::Int64 => ValueKind::Integer,
            BaseType::Enumeration => ValueKind::Enumeration,
            BaseType::Boolean => ValueKind::Boolean,
            BaseType::String | BaseType::Other => bail!(
                "start value {name}: {:?} variables are not supported",
                var.base_type
            ),
        })
    }

    /// The start value of the text `text` (e.g. of `--start NAME=VALUE`) for the variable
    /// called `name`, typed by its declared type.
    pub fn parse_start(&self, name: &str, text: &str) -> Result<StartValue> {
        StartValue::parse(name, text, self.value_kind(name)?)
    }

    /// The value of the enumeration variable `name` that `value` (an item's name or its value)
    /// stands for; refused, with the items listed, if it is none of its items.
    pub fn enumeration_value(&self, name: &str, value: &StartValue) -> Result<i64> {
        let items = self.enumerations.get(name).cloned().unwrap_or_default();
        let refuse = || {
            let listed: Vec<String> = items.iter().map(|(n, v)| format!("{n} ({v})")).collect();
            anyhow!(
                "start value {name}={value}: not an item of {name}: use one of {}",
                listed.join(", ")
            )
        };
        let v = match value {
            StartValue::Item(text) => match items.iter().find(|(n, _)| n == text) {
                Some(&(_, v)) => v,
                None => return Err(refuse()),
            },
            StartValue::Integer(v) => *v,
            StartValue::Real(_) | StartValue::Boolean(_) => return Err(refuse()),
        };
        if !items.is_empty() && !items.iter().any(|&(_, x)| x == v) {
            return Err(refuse());
        }
        Ok(v)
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
}

impl Fmu {
    /// The folder the FMU was unpacked into (it lives as long as the `Fmu`).
    pub fn unpacked_dir(&self) -> &Path {
        self.dir.path()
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

    /// Sets the start value `value` of the variable called `name` by its declared type: a
    /// Real takes a number (an integer literal too), an enumeration an item's name or its
    /// value, an Integer an integer, a Boolean a boolean (or 0, 1).
    pub fn set_start(&mut self, name: &str, value: &StartValue) -> Result<()> {
        let var = self.fmu.variable(name)?.clone();
        let bad = || {
            anyhow!(
                "start value {name}={value}: not a valid {:?}",
                var.base_type
            )
        };
        match var.base_type {
            BaseType::Real => {
                let v = value.as_real().ok_or_else(bad)?;
                self.set_real(&[var.vr], &[v])
            }
            BaseType::Enumeration => {
                let v = self.fmu.enumeration_value(name, value)?;
                let v = i32::try_from(v).map_err(|_| bad())?;
                self.set_integer(&[var.vr], &[v])
            }
            BaseType::Integer | BaseType::Int64 => {
                let StartValue::Integer(v) = value else {
                    return Err(bad());
                };
                let v = i32::try_from(*v).map_err(|_| bad())?;
                self.set_integer(&[var.vr], &[v])
            }
            BaseType::Boolean => {
                let v = match value {
                    StartValue::Boolean(b) => *b,
                    StartValue::Integer(1) => true,
                    StartValue::Integer(0) => false,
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

/// What a closed loop needs of a co-simulation slave (an FMU instance or a mock).
pub trait Slave {
    /// Sets Real variables.
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()>;
    /// Reads Real variables.
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()>;
    /// Advances from communication point `t` by `h` seconds.
    fn do_step(&mut self, t: f64, h: f64) -> Result<()>;
}

impl Slave for Instance<'_> {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        Instance::set_real(self, vrs, values)
    }
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        Instance::get_real(self, vrs, values)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        Instance::do_step(self, t, h)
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

impl Fmu {
    /// Unzips `path` into a temporary folder, reads the model description and loads the binary
    /// of this platform, within the program's limits ([`ImportLimits::configured`]). An FMU of a
    /// version or kind this importer cannot run (FMI 1.0, Model Exchange only) is refused with a
    /// one-line reason.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &ImportLimits::configured())
    }

    /// [`Fmu::load`] within `limits`. Nothing of the FMU is trusted before it is loaded: the
    /// archive, its model description and the header of its binary pass [`crate::inspect`] before
    /// anything is written; the archive is then unpacked into a temporary folder (each entry
    /// held to its stated size) and the binary loaded. Each refusal is one line naming the FMU.
    pub fn load_with(path: &Path, limits: &ImportLimits) -> Result<Self> {
        Self::checked_load(path, limits).map_err(archive::one_line)
    }

    fn checked_load(path: &Path, limits: &ImportLimits) -> Result<Self> {
        let bytes = archive::read_file(path, limits)?;
        let shown = path.display().to_string();
        let mut archive = archive::Archive::open(&bytes, &shown, limits)?;
        let description = inspect_archive(&mut archive, limits)?;
        let dir = crate::cleanup::TempFolder::new("fmu-")?;
        archive.unpack(dir.path())?;
        let binary_path = description.binary_path()?;
        let binary = dir.path().join(&binary_path);
        // SAFETY: loading a shared library runs its initialisers; an FMU is trusted code once
        // its archive, description and binary have passed the checks above.
        let library = unsafe { Library::new(&binary) }
            .map_err(|e| anyhow!("{shown}: loading {binary_path}: {e}"))?;
        let api = match description.version {
            FmiVersion::V2 => load_api2(&library).map(Api::V2),
            FmiVersion::V3 => load_api3(&library).map(Api::V3),
        }
        .map_err(|e| anyhow!("{shown}: {e}"))?;
        Ok(Self {
            description,
            api,
            _library: library,
            dir,
        })
    }
}
