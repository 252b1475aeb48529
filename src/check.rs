//! The range checks of input values (files, keys, options), one error shape for all:
//! `KEY = VALUE: expected WHAT` (a command-line option: `--KEY VALUE: expected WHAT`). Each
//! layer wraps [`BadValue`] into its own error with the file or table it knows (`SceneError`,
//! `GeometryError`, `MixError`).

use crate::sph::Real;

/// A value outside its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}{}{value}: expected {expected}", if *.option { " " } else { " = " })]
pub struct BadValue {
    /// The key (or option) at fault, e.g. `solid[2].radius_m`.
    pub key: String,
    /// The value as given.
    pub value: String,
    /// What was expected, e.g. `a finite value > 0`.
    pub expected: String,
    /// A command-line option (`--dx -1`) rather than a key (`dx_m = -1`).
    pub option: bool,
}

impl BadValue {
    /// The same, said of a command-line option: `--dx -1: expected ...`.
    pub fn option(self) -> BadValue {
        BadValue {
            option: true,
            ..self
        }
    }

    /// The same with the unit after what was expected: `expected a finite value > 0 (m)`.
    pub fn unit(self, unit: &str) -> BadValue {
        BadValue {
            expected: format!("{} ({unit})", self.expected),
            ..self
        }
    }

    /// What follows the key where a message names the key first (`dx_m: = -1: expected ...`).
    pub fn detail(&self) -> String {
        format!("= {}: expected {}", self.value, self.expected)
    }

    /// The same in other words for what was expected (e.g. `a finite spacing > 0 (m)`).
    pub fn expecting(self, expected: &str) -> BadValue {
        BadValue {
            expected: expected.to_string(),
            ..self
        }
    }
}

fn check(key: &str, v: Real, ok: bool, expected: &str) -> Result<Real, BadValue> {
    if ok {
        Ok(v)
    } else {
        Err(BadValue {
            key: key.to_string(),
            value: v.to_string(),
            expected: expected.to_string(),
            option: false,
        })
    }
}

/// `v` finite and > `min`.
pub fn greater_than(key: &str, v: Real, min: Real) -> Result<Real, BadValue> {
    check(
        key,
        v,
        v.is_finite() && v > min,
        &format!("a finite value > {min}"),
    )
}

/// A count `n` >= 1 (threads, shards, CPUs).
pub fn count(key: &str, n: u64) -> Result<u64, BadValue> {
    if n >= 1 {
        return Ok(n);
    }
    Err(BadValue {
        key: key.to_string(),
        value: n.to_string(),
        expected: "at least 1".to_string(),
        option: false,
    })
}

/// `v` finite and >= `min`.
pub fn at_least(key: &str, v: Real, min: Real) -> Result<Real, BadValue> {
    check(
        key,
        v,
        v.is_finite() && v >= min,
        &format!("a finite value >= {min}"),
    )
}

/// `v` below `limit`; `limit_is` says what the limit is (`tower_height_m = 0.6`).
pub fn less_than(key: &str, v: Real, limit: Real, limit_is: &str) -> Result<Real, BadValue> {
    check(key, v, v < limit, &format!("less than {limit_is}"))
}

/// `v` at most `limit`; `limit_is` says what the limit is.
pub fn at_most(key: &str, v: Real, limit: Real, limit_is: &str) -> Result<Real, BadValue> {
    check(key, v, v <= limit, &format!("at most {limit_is}"))
}

/// `v` in (0, 1].
pub fn fraction(key: &str, v: Real) -> Result<Real, BadValue> {
    check(key, v, v > 0.0 && v <= 1.0, "a fraction in (0, 1]")
}

/// `text` read as a number, finite and > 0 (the value shown as written).
pub fn positive_text(key: &str, text: &str) -> Result<Real, BadValue> {
    let v = text.trim().parse::<Real>().unwrap_or(Real::NAN);
    positive(key, v).map_err(|e| BadValue {
        value: text.to_string(),
        ..e
    })
}

/// `v` finite and > 0.
pub fn positive(key: &str, v: Real) -> Result<Real, BadValue> {
    check(key, v, v.is_finite() && v > 0.0, "a finite value > 0")
}

/// `v` finite and >= 0.
pub fn non_negative(key: &str, v: Real) -> Result<Real, BadValue> {
    check(key, v, v.is_finite() && v >= 0.0, "a finite value >= 0")
}

/// `v` finite.
pub fn finite(key: &str, v: Real) -> Result<Real, BadValue> {
    check(key, v, v.is_finite(), "a finite number")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_key_the_value_and_the_range() {
        assert_eq!(
            positive("dx_m", 0.0).unwrap_err().to_string(),
            "dx_m = 0: expected a finite value > 0"
        );
        assert_eq!(
            non_negative("a", -1.5).unwrap_err().expected,
            "a finite value >= 0"
        );
        assert!(finite("t", Real::NAN).is_err());
        assert_eq!(positive("x", 2.0), Ok(2.0));
        assert_eq!(
            greater_than("--vertex", 0.4, 0.5)
                .unwrap_err()
                .option()
                .unit("b / (2 a gamma_f)")
                .to_string(),
            "--vertex 0.4: expected a finite value > 0.5 (b / (2 a gamma_f))"
        );
    }
}
