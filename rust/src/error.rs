//! The one error type of the core. Every message names the offending field and value.

use std::fmt;

/// Errors returned by the core. `field` always names the input that was wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A value was NaN or infinite.
    NonFinite { field: &'static str, value: f64 },
    /// An element of an array field was NaN or infinite.
    NonFiniteAt {
        field: &'static str,
        index: usize,
        value: f64,
    },
    /// A value lay outside its allowed range.
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    /// A slice had the wrong length.
    BadLength {
        field: &'static str,
        got: usize,
        expected: usize,
    },
    /// A configuration value was inconsistent; `reason` says what was expected.
    InvalidConfig {
        field: &'static str,
        reason: &'static str,
    },
    /// A configuration key that the schema does not have; `expected` lists the valid ones.
    UnknownKey { path: String, expected: String },
    /// A name (of an enum-like configuration value) that is not one of `expected`.
    UnknownName {
        field: &'static str,
        got: String,
        expected: String,
    },
    /// A configuration value of the wrong kind (a string for a number, ...).
    WrongType {
        field: &'static str,
        expected: &'static str,
        got: String,
    },
    /// A configuration value outside its schema bounds; `bounds` is written as an interval,
    /// e.g. `(0, 3]` (round bracket: open end).
    OutOfBounds {
        field: &'static str,
        value: f64,
        bounds: String,
    },
    /// The QP solver failed to set up or to return a usable solution.
    Solver { stage: &'static str, detail: String },
}

/// The three families of errors, one Python exception class each (`proprio_safe.errors`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The configuration was unknown, of the wrong kind, out of range or inconsistent.
    Config,
    /// A per-tick input (sensor reading, command, base state) was missing, mis-shaped or bad.
    Input,
    /// The QP solver failed.
    Solver,
}

impl Error {
    /// The family of this error. Range and finiteness errors are input errors here; a
    /// configuration path reports every error of its own as [`ErrorKind::Config`].
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::InvalidConfig { .. }
            | Error::UnknownKey { .. }
            | Error::UnknownName { .. }
            | Error::WrongType { .. }
            | Error::OutOfBounds { .. } => ErrorKind::Config,
            Error::Solver { .. } => ErrorKind::Solver,
            Error::NonFinite { .. }
            | Error::NonFiniteAt { .. }
            | Error::OutOfRange { .. }
            | Error::BadLength { .. } => ErrorKind::Input,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite { field, value } => {
                write!(
                    f,
                    "{field}: value {value} is not finite (expected a finite number)"
                )
            }
            Error::NonFiniteAt {
                field,
                index,
                value,
            } => write!(
                f,
                "{field}[{index}]: value {value} is not finite (expected a finite number)"
            ),
            Error::OutOfRange {
                field,
                value,
                min,
                max,
            } => write!(
                f,
                "{field}: value {value} is outside the allowed range [{min}, {max}]"
            ),
            Error::BadLength {
                field,
                got,
                expected,
            } => write!(f, "{field}: got {got} values, expected {expected}"),
            Error::InvalidConfig { field, reason } => write!(f, "{field}: {reason}"),
            Error::UnknownKey { path, expected } => {
                write!(f, "{path}: unknown key (expected one of {expected})")
            }
            Error::UnknownName {
                field,
                got,
                expected,
            } => write!(f, "{field}: {got:?} is not one of {expected}"),
            Error::WrongType {
                field,
                expected,
                got,
            } => write!(f, "{field}: expected {expected}, got {got}"),
            Error::OutOfBounds {
                field,
                value,
                bounds,
            } => write!(f, "{field}: value {value} is outside {bounds}"),
            Error::Solver { stage, detail } => {
                write!(f, "QP solver failed during {stage}: {detail}")
            }
        }
    }
}

impl std::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that `value` is finite; the error names `field`.
pub fn check_finite(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite { field, value })
    }
}

/// Checks that `value` is finite and in `[min, max]`; the error names `field`.
pub fn check_range(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64> {
    check_finite(field, value)?;
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(Error::OutOfRange {
            field,
            value,
            min,
            max,
        })
    }
}

/// Checks every element of `values` is finite; the error names `field`, the index and the bad
/// value.
pub fn check_all_finite(field: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFiniteAt {
            field,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Checks `got == expected`; the error names `field`.
pub fn check_len(field: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(Error::BadLength {
            field,
            got,
            expected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_error_names_field_and_value() {
        let e = check_all_finite("state.q", &[0.0, f64::NAN]).unwrap_err();
        assert!(e.to_string().starts_with("state.q[1]: value NaN"), "{e}");
    }

    #[test]
    fn bad_length_error_names_expected_count() {
        let e = check_len("cmd.tau", 3, 12).unwrap_err();
        assert_eq!(e.to_string(), "cmd.tau: got 3 values, expected 12");
    }
}
