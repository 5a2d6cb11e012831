//! One Python exception for everything: `BbmpcError`, a `ValueError`.

use bbmpc_core as core_;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _bbmpc,
    BbmpcError,
    PyValueError,
    "Invalid input or parameter for the bang-bang controller (a ValueError)."
);

/// Rust errors reach Python through this one newtype (the orphan rule forbids a direct impl).
pub struct CoreError(pub core_::Error);

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        BbmpcError::new_err(e.0.to_string())
    }
}

/// A core result as a Python result.
pub fn core<T>(r: core_::Result<T>) -> Result<T, CoreError> {
    r.map_err(CoreError)
}

/// A `BbmpcError` with `message`.
pub fn err(message: impl Into<String>) -> PyErr {
    BbmpcError::new_err(message.into())
}

/// A 3-vector argument (any sequence of 3 floats).
pub fn vec3(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let arr: Vec<f64> = v
        .extract()
        .map_err(|_| err(format!("{name}: expected a sequence of 3 floats")))?;
    <[f64; 3]>::try_from(arr.as_slice())
        .map_err(|_| err(format!("{name}: expected 3 components, got {}", arr.len())))
}

/// `"x"` or `"y"` as an axis.
pub fn axis(name: &str) -> PyResult<core_::AxisId> {
    match name {
        "x" => Ok(core_::AxisId::X),
        "y" => Ok(core_::AxisId::Y),
        _ => Err(err(format!("axis: expected 'x' or 'y', got {name:?}"))),
    }
}
