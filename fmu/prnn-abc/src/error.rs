//! Errors of the pure controller modules. They hold no heap data, so that the core works without
//! an allocator (`no_std`).

use core::fmt;

/// An invalid parameter: its name, its value and the rule it breaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamError {
    /// The parameter's name, as in the FMU's variable table (e.g. `c1`, `u_min`).
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// The rule the value breaks.
    pub rule: Rule,
}

/// A rule that a parameter's value must follow; shown as the text the FMU's messages use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// "must be finite": no NaN, no infinity.
    Finite,
    /// "must be in [lo, hi]".
    Range {
        /// The smallest value allowed.
        lo: f64,
        /// The largest value allowed.
        hi: f64,
    },
    /// "must be > 0".
    Positive,
    /// "must be < other = value": a lower bound at or above its upper bound.
    Below {
        /// The upper bound's name.
        other: &'static str,
        /// The upper bound's value.
        value: f64,
    },
    /// "must be > other = value": an upper bound at or below its lower bound.
    Above {
        /// The lower bound's name.
        other: &'static str,
        /// The lower bound's value.
        value: f64,
    },
    /// "gives an initial estimate v outside the projection box [lo, hi]".
    EstimateOutsideBox {
        /// The initial estimate the parameter gives.
        estimate: f64,
        /// The box's lower bound.
        lo: f64,
        /// The box's upper bound.
        hi: f64,
    },
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Rule::Finite => f.write_str("must be finite"),
            Rule::Range { lo, hi } => write!(f, "must be in [{lo:e}, {hi:e}]"),
            Rule::Positive => f.write_str("must be > 0"),
            Rule::Below { other, value } => write!(f, "must be < {other} = {value}"),
            Rule::Above { other, value } => write!(f, "must be > {other} = {value}"),
            Rule::EstimateOutsideBox { estimate, lo, hi } => write!(
                f,
                "gives an initial estimate {estimate} outside the projection box [{lo}, {hi}]"
            ),
        }
    }
}

impl ParamError {
    /// A new error for parameter `name` with value `value` breaking `rule`.
    pub fn new(name: &'static str, value: f64, rule: Rule) -> Self {
        Self { name, value, rule }
    }

    /// Rejects a value that is NaN or infinite.
    pub fn check_finite(name: &'static str, value: f64) -> Result<(), Self> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(Self::new(name, value, Rule::Finite))
        }
    }

    /// Rejects a value outside `[lo, hi]` (NaN included).
    pub fn check_range(name: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), Self> {
        Self::check_finite(name, value)?;
        if (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(Self::new(name, value, Rule::Range { lo, hi }))
        }
    }

    /// Rejects a value that is not finite or not strictly positive.
    pub fn check_positive(name: &'static str, value: f64) -> Result<(), Self> {
        Self::check_finite(name, value)?;
        if value > 0.0 {
            Ok(())
        } else {
            Err(Self::new(name, value, Rule::Positive))
        }
    }
}

/// The error for a lower bound `lo` that is not below its upper bound `hi`: it names the bound
/// that `was_set` says was set (the lower one if only it was, the upper one otherwise).
pub fn blame_crossed(
    lo: (&'static str, f64),
    hi: (&'static str, f64),
    was_set: &dyn Fn(&str) -> bool,
) -> ParamError {
    if was_set(lo.0) && !was_set(hi.0) {
        ParamError::new(
            lo.0,
            lo.1,
            Rule::Below {
                other: hi.0,
                value: hi.1,
            },
        )
    } else {
        ParamError::new(
            hi.0,
            hi.1,
            Rule::Above {
                other: lo.0,
                value: lo.1,
            },
        )
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid parameter {} = {}: {}",
            self.name, self.value, self.rule
        )
    }
}

impl core::error::Error for ParamError {}
