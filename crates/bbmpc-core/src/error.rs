//! Typed errors: every fallible public function returns [`Result`].

use core::fmt;

/// Everything that can go wrong in the core. Each variant names the offending field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error {
    /// A value was NaN or infinite.
    NonFinite {
        /// Name of the parameter or input.
        field: &'static str,
    },
    /// A value that must be strictly positive was zero or negative.
    NotPositive {
        /// Name of the parameter or input.
        field: &'static str,
    },
    /// A value was finite but outside its documented range.
    OutOfRange {
        /// Name of the parameter or input.
        field: &'static str,
        /// Human-readable description of the valid range.
        expected: &'static str,
    },
    /// The thrust-to-weight ratio (after the control margin) cannot hold altitude at any tilt.
    InsufficientThrust,
    /// A root finder was given an interval on which the function does not change sign.
    NoBracket,
    /// A desired target speed at or above the terminal speed under full tilt.
    TargetSpeedUnreachable,
}

impl Error {
    /// A short static description (used by the C ABI and as the Python message prefix).
    pub const fn message(&self) -> &'static str {
        match self {
            Error::NonFinite { .. } => "value is NaN or infinite",
            Error::NotPositive { .. } => "value must be strictly positive",
            Error::OutOfRange { .. } => "value is out of range",
            Error::InsufficientThrust => {
                "thrust-to-weight ratio after the margin cannot hold altitude"
            }
            Error::NoBracket => "root finder interval does not bracket a sign change",
            Error::TargetSpeedUnreachable => {
                "target speed is at or above the terminal speed at maximum tilt"
            }
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite { field } => write!(f, "{field}: {}", self.message()),
            Error::NotPositive { field } => write!(f, "{field}: {}", self.message()),
            Error::OutOfRange { field, expected } => {
                write!(f, "{field}: {} (expected {expected})", self.message())
            }
            _ => f.write_str(self.message()),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}

/// Convenience alias used throughout the crate.
pub type Result<T> = core::result::Result<T, Error>;

/// Checks that `value` is finite.
pub(crate) fn finite<T: crate::Real>(field: &'static str, value: T) -> Result<T> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite { field })
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive<T: crate::Real>(field: &'static str, value: T) -> Result<T> {
    let v = finite(field, value)?;
    if v > T::zero() {
        Ok(v)
    } else {
        Err(Error::NotPositive { field })
    }
}

/// Checks that `value` is finite and `lo <= value <= hi`.
pub(crate) fn in_range<T: crate::Real>(
    field: &'static str,
    value: T,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<T> {
    let v = finite(field, value)?;
    if v >= crate::c(lo) && v <= crate::c(hi) {
        Ok(v)
    } else {
        Err(Error::OutOfRange { field, expected })
    }
}

/// Checks that `value` is 0 (a setting's "off") or finite with `lo <= value <= hi`.
pub(crate) fn off_or_in_range<T: crate::Real>(
    field: &'static str,
    value: T,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<T> {
    if value == T::zero() {
        Ok(value)
    } else {
        in_range(field, value, lo, hi, expected)
    }
}

/// Checks that `value` is finite and `|value| <= limit`.
pub(crate) fn bounded<T: crate::Real>(
    field: &'static str,
    value: T,
    limit: T,
    expected: &'static str,
) -> Result<T> {
    let v = finite(field, value)?;
    if v.abs() <= limit {
        Ok(v)
    } else {
        Err(Error::OutOfRange { field, expected })
    }
}
