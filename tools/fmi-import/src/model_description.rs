//! What the importer reads of a modelDescription.xml of either version: the FMI version, the
//! variables (base type, causality, variability), the enumerations' items and the units.

use anyhow::{bail, Result};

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
pub(crate) mod enumerations {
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
pub(crate) mod units {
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

/// The standard's default variability of a variable without the attribute.
pub(crate) fn default_variability(base_type: BaseType) -> &'static str {
    if base_type == BaseType::Real {
        "continuous"
    } else {
        "discrete"
    }
}

pub(crate) type Parsed = (String, String, String, Vec<ImportedVariable>);
