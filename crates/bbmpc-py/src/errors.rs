//! One Python exception for everything: `BbmpcError`, a `ValueError`.

use bbmpc_core as core_;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyOverflowError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyComplex, PyFloat, PyInt, PyList, PyString, PyTuple};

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
    vector(name, v)
}

/// A sequence of 2 floats (e.g. pitch and roll), with a message naming `name`.
pub fn vec2(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    vector(name, v)
}

fn vector<const N: usize>(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    match fast_vector(v) {
        Some(out) => Ok(out),
        None => checked_vector(name, v),
    }
}

/// The common cases without a single allocation: a 1-D float64 numpy array, or a
/// tuple or list of floats (numpy's float64 scalars are floats), of length `N`. Anything
/// else — including every bad input — is `None`, and [`checked_vector`] takes it and names
/// what is wrong. (The per-item checks of the slow path made a tick from Python 10× the
/// core's own update.)
fn fast_vector<const N: usize>(v: &Bound<'_, PyAny>) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    if let Ok(a) = v.cast::<PyArray1<f64>>() {
        // Element copies (strided views too), without the borrow checker's bookkeeping that
        // a read-only view takes (a third of the tick): nothing is held across Python code.
        if a.len() != N {
            return None;
        }
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = a.get_owned([i])?;
        }
        return Some(out);
    }
    if let Ok(t) = v.cast_exact::<PyTuple>() {
        if t.len() != N {
            return None;
        }
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = t.get_borrowed_item(i).ok()?.cast::<PyFloat>().ok()?.value();
        }
        return Some(out);
    }
    if let Ok(l) = v.cast_exact::<PyList>() {
        if l.len() != N {
            return None;
        }
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = l.get_item(i).ok()?.cast::<PyFloat>().ok()?.value();
        }
        return Some(out);
    }
    None
}

/// The general path: any sequence of `N` real numbers, each checked by [`real`], with a
/// message naming the argument and the component.
fn checked_vector<const N: usize>(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let items: Vec<Bound<'_, PyAny>> = v
        .try_iter()
        .and_then(|it| it.collect())
        .map_err(|_| err(format!("{name}: expected a sequence of {N} floats")))?;
    if items.len() != N {
        return Err(err(format!(
            "{name}: expected {N} components, got {}",
            items.len()
        )));
    }
    let mut out = [0.0; N];
    for (i, (slot, item)) in out.iter_mut().zip(&items).enumerate() {
        *slot = real(item).map_err(|e| err(format!("{name}[{i}]: {}", e.value(v.py()))))?;
    }
    Ok(out)
}

/// `"x"` or `"y"` as an axis.
pub fn axis(name: &str) -> PyResult<core_::AxisId> {
    match name {
        "x" => Ok(core_::AxisId::X),
        "y" => Ok(core_::AxisId::Y),
        _ => Err(err(format!("axis: expected 'x' or 'y', got {name:?}"))),
    }
}

/// The name of `obj`'s type, for messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A real-number argument (`#[pyo3(from_py_with = real)]`): an int, a float or a numpy real
/// scalar. A bool, a complex (Python or numpy), a string or an int too large for a float is
/// a `BbmpcError` (pyo3 notes the argument's name on it; `BbmpcError.__str__` shows it), not
/// a silent 1.0, a truncation or an `OverflowError`.
pub fn real(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    // Floats and numpy float64 scalars (a float subclass) first, without building the type
    // name the checks below need.
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Ok(f.value());
    }
    let name = type_name(obj);
    if obj.is_instance_of::<PyBool>() || name == "bool" || name == "bool_" {
        return Err(err("expected a real number, got a bool"));
    }
    if obj.is_instance_of::<PyComplex>() || name.contains("complex") {
        return Err(err(format!(
            "expected a real number, got a complex ({name})"
        )));
    }
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(err(format!("expected a real number, got a {name}")));
    }
    obj.extract::<f64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(obj.py()) {
            err("the number is too large for a float")
        } else {
            err(format!("expected a real number, got a {name}"))
        }
    })
}

/// `parse(obj)` unless `obj` is None.
fn or_none<T>(
    obj: &Bound<'_, PyAny>,
    parse: fn(&Bound<'_, PyAny>) -> PyResult<T>,
) -> PyResult<Option<T>> {
    if obj.is_none() {
        Ok(None)
    } else {
        parse(obj).map(Some)
    }
}

/// [`real`] for an argument that may be None.
pub fn real_or_none(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    or_none(obj, real)
}

/// A count argument (`#[pyo3(from_py_with = count)]`): a non-negative int up to 2^32 − 1 (the
/// core then applies its own range); a bool, a float or a negative or huge int is a
/// `BbmpcError`.
pub fn count(obj: &Bound<'_, PyAny>) -> PyResult<u32> {
    size(obj).and_then(|n| {
        u32::try_from(n).map_err(|_| err(format!("expected a count up to {}, got {n}", u32::MAX)))
    })
}

/// [`count`] for an argument that may be None.
pub fn count_or_none(obj: &Bound<'_, PyAny>) -> PyResult<Option<u32>> {
    or_none(obj, count)
}

/// A size argument: a non-negative int that fits a `usize`.
pub fn size(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let name = type_name(obj);
    if obj.is_instance_of::<PyBool>() || name == "bool" || name == "bool_" {
        return Err(err("expected a non-negative integer, got a bool"));
    }
    if !obj.is_instance_of::<PyInt>() && !name.starts_with("int") && !name.starts_with("uint") {
        return Err(err(format!(
            "expected a non-negative integer, got a {name}"
        )));
    }
    obj.extract::<usize>()
        .map_err(|_| err("expected a non-negative integer that fits in 64 bits"))
}

/// A flag argument that may be None: True or False (Python or numpy), not 1 or 1.0.
pub fn flag_or_none(obj: &Bound<'_, PyAny>) -> PyResult<Option<bool>> {
    or_none(obj, flag)
}

/// True or False (Python or numpy).
pub fn flag(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    let name = type_name(obj);
    if obj.is_instance_of::<PyBool>() || name == "bool" || name == "bool_" {
        obj.is_truthy()
    } else {
        Err(err(format!("expected True or False, got a {name}")))
    }
}
