//! `Vehicle`: the controller's model of the quadcopter.

use crate::errors::{core, err};
use bbmpc_core as core_;
use pyo3::prelude::*;

/// The controller's model of the vehicle: mass [kg], linear drag coefficient Cd [N·s/m],
/// gravity [m/s²] and tilt limits [rad].
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct Vehicle {
    pub inner: core_::Vehicle<f64>,
}

#[pymethods]
impl Vehicle {
    #[new]
    #[pyo3(signature = (mass, drag_coefficient, max_tilt=None, g=9.80665, *, max_pitch=None, max_roll=None))]
    fn new(
        #[pyo3(from_py_with = crate::errors::real)] mass: f64,
        #[pyo3(from_py_with = crate::errors::real)] drag_coefficient: f64,
        #[pyo3(from_py_with = crate::errors::real_or_none)] max_tilt: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real)] g: f64,
        #[pyo3(from_py_with = crate::errors::real_or_none)] max_pitch: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] max_roll: Option<f64>,
    ) -> PyResult<Self> {
        let (Some(pitch), Some(roll)) = (max_pitch.or(max_tilt), max_roll.or(max_tilt)) else {
            return Err(err("max_tilt (or both max_pitch and max_roll) is required"));
        };
        let inner = core(core_::Vehicle::with_limits(
            mass,
            drag_coefficient,
            pitch,
            roll,
            g,
        ))?;
        Ok(Vehicle { inner })
    }

    /// Tilt limit derived from the thrust-to-weight ratio with a control margin (paper §2.1).
    #[staticmethod]
    #[pyo3(signature = (mass, drag_coefficient, thrust_to_weight, margin=0.0, g=9.80665))]
    fn from_thrust_to_weight(
        #[pyo3(from_py_with = crate::errors::real)] mass: f64,
        #[pyo3(from_py_with = crate::errors::real)] drag_coefficient: f64,
        #[pyo3(from_py_with = crate::errors::real)] thrust_to_weight: f64,
        #[pyo3(from_py_with = crate::errors::real)] margin: f64,
        #[pyo3(from_py_with = crate::errors::real)] g: f64,
    ) -> PyResult<Self> {
        let inner = core(core_::Vehicle::from_thrust_to_weight(
            mass,
            drag_coefficient,
            thrust_to_weight,
            margin,
            g,
        ))?;
        Ok(Vehicle { inner })
    }

    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }
    #[getter]
    fn drag_coefficient(&self) -> f64 {
        self.inner.drag_coefficient
    }
    #[getter]
    fn g(&self) -> f64 {
        self.inner.g
    }
    #[getter]
    fn max_pitch(&self) -> f64 {
        self.inner.max_pitch
    }
    #[getter]
    fn max_roll(&self) -> f64 {
        self.inner.max_roll
    }
    #[getter]
    fn max_tilt(&self) -> f64 {
        self.inner.max_pitch.min(self.inner.max_roll)
    }
    /// Cd/m [1/s].
    #[getter]
    fn drag_rate(&self) -> f64 {
        self.inner.drag_rate()
    }
    /// Terminal speed at full pitch [m/s].
    #[getter]
    fn terminal_speed(&self) -> f64 {
        self.inner.terminal_speed()
    }

    fn __repr__(&self) -> String {
        let v = &self.inner;
        format!(
            "Vehicle(mass={}, drag_coefficient={}, max_pitch={}, max_roll={}, g={})",
            v.mass, v.drag_coefficient, v.max_pitch, v.max_roll, v.g
        )
    }
}
