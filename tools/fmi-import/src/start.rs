//! Start values of FMU variables as a user writes them (a scenario's `[controller]` table, a
//! `--start NAME=VALUE`): a literal, typed by the variable's declared type when it is set.

use anyhow::Result;
use serde::Deserialize;

/// A start value: a number, a boolean, or the name of an enumeration item
/// (`rls_mode = "off"`), set by the variable's type.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum StartValue {
    /// An integer literal (also accepted for Real variables).
    Integer(i64),
    /// A float literal.
    Real(f64),
    /// A boolean literal.
    Boolean(bool),
    /// An enumeration item by name.
    Item(String),
}

impl std::fmt::Display for StartValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Integer(v) => write!(f, "{v}"),
            Self::Real(v) => write!(f, "{v:?}"),
            Self::Boolean(v) => write!(f, "{v}"),
            Self::Item(v) => f.write_str(v),
        }
    }
}

/// The declared type of a variable that a start value is typed by: how the text of a
/// `--start NAME=VALUE` is read ([`StartValue::parse`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// A real number (FMI 2.0 Real, FMI 3.0 Float64).
    Real,
    /// An integer.
    Integer,
    /// A boolean.
    Boolean,
    /// An enumeration: an item's name or its value.
    Enumeration,
}

impl StartValue {
    /// The start value of the text `text` for a variable of type `kind`: the value a scenario
    /// file's `[controller]` table gives for the same literal (`4` for a Real variable is
    /// `Real(4.0)`, an enumeration takes an item's name or its value). `name` is the variable's,
    /// for the message.
    pub fn parse(name: &str, text: &str, kind: ValueKind) -> Result<Self> {
        let text = text.trim();
        let bad = || anyhow::anyhow!("start value {name}={text}: not a valid {kind:?}");
        Ok(match kind {
            ValueKind::Real => Self::Real(text.parse().map_err(|_| bad())?),
            ValueKind::Integer => Self::Integer(text.parse().map_err(|_| bad())?),
            ValueKind::Boolean => match text {
                "true" | "1" => Self::Boolean(true),
                "false" | "0" => Self::Boolean(false),
                _ => return Err(bad()),
            },
            ValueKind::Enumeration => match text.parse::<i64>() {
                Ok(v) => Self::Integer(v),
                Err(_) if !text.is_empty() => Self::Item(text.to_string()),
                Err(_) => return Err(bad()),
            },
        })
    }

    /// The number this value holds, for a Real variable (an integer literal is accepted).
    pub fn as_real(&self) -> Option<f64> {
        match self {
            Self::Real(v) => Some(*v),
            Self::Integer(v) => Some(*v as f64),
            Self::Boolean(_) | Self::Item(_) => None,
        }
    }
}
