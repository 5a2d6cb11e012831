//! The transition-compensation modes, and their conversion to the core's `Transition`.

use crate::errors::{core, err};
use crate::vehicle::Vehicle;
use bbmpc_core as core_;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Compensation from the inner loop's rate limit [rad/s] and time constant [s] (0 disables each).
/// `coupled=True`: the loop turns the tilt as one rotation, the rate limit bounding the whole
/// rotation (SO(3)/quaternion attitude controllers).
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct RateLimitedTransition {
    inner: core_::RateLimitedTransition<f64>,
    coupled: bool,
}

/// A flip's losses from +tilt to −tilt at `speed` as Python's (dt, dx, dv).
fn flip_losses(
    m: core_::transition::AttitudeModel<f64>,
    tilt: f64,
    speed: f64,
    vehicle: &Vehicle,
) -> PyResult<(f64, f64, f64)> {
    if !(tilt.is_finite() && tilt > 0.0 && tilt < std::f64::consts::FRAC_PI_2) {
        return Err(err(format!(
            "tilt: expected 0 < tilt < pi/2 rad, got {tilt}"
        )));
    }
    if !(speed.is_finite() && speed.abs() <= 1e4) {
        return Err(err(format!(
            "speed: expected |speed| <= 1e4 m/s, got {speed}"
        )));
    }
    let v = &vehicle.inner;
    let l = m.loss(tilt, tilt, v.g, v.drag_rate()).at(speed);
    if [l.dt, l.dx, l.dv].iter().all(|x| x.is_finite()) {
        Ok((l.dt, l.dx, l.dv))
    } else {
        Err(err("losses: not finite for this tilt and speed"))
    }
}

impl RateLimitedTransition {
    fn model(&self) -> core_::transition::AttitudeModel<f64> {
        core_::transition::AttitudeModel::RateLimited(self.inner)
    }
}

impl SecondOrderTransition {
    fn model(&self) -> core_::transition::AttitudeModel<f64> {
        core_::transition::AttitudeModel::SecondOrder(self.inner)
    }
}

#[pymethods]
impl RateLimitedTransition {
    #[new]
    #[pyo3(signature = (max_rate, time_constant=0.0, coupled=false))]
    fn new(
        max_rate: f64,
        time_constant: f64,
        #[pyo3(from_py_with = crate::errors::flag)] coupled: bool,
    ) -> PyResult<Self> {
        let inner = core_::RateLimitedTransition {
            max_rate,
            time_constant,
        };
        core(inner.validate())?;
        Ok(RateLimitedTransition { inner, coupled })
    }
    /// Whether the loop turns the tilt as one rotation.
    #[getter]
    fn coupled(&self) -> bool {
        self.coupled
    }
    #[getter]
    fn max_rate(&self) -> f64 {
        self.inner.max_rate
    }
    #[getter]
    fn time_constant(&self) -> f64 {
        self.inner.time_constant
    }
    /// Losses (dt [s], dx [m], dv [m/s]) of a flip from +tilt to −tilt at switch speed `speed`.
    #[pyo3(signature = (tilt, speed, vehicle))]
    fn losses(
        &self,
        #[pyo3(from_py_with = crate::errors::real)] tilt: f64,
        #[pyo3(from_py_with = crate::errors::real)] speed: f64,
        vehicle: &Vehicle,
    ) -> PyResult<(f64, f64, f64)> {
        flip_losses(self.model(), tilt, speed, vehicle)
    }
    fn __repr__(&self) -> String {
        format!(
            "RateLimitedTransition(max_rate={}, time_constant={}{})",
            self.inner.max_rate,
            self.inner.time_constant,
            coupled_repr(self.coupled)
        )
    }
}

/// Compensation from a second-order inner loop: natural frequency [rad/s], damping ratio,
/// rate limit [rad/s] (0 = none) and pure delay [s]; `coupled` as for `RateLimitedTransition`.
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct SecondOrderTransition {
    inner: core_::transition::SecondOrderTransition<f64>,
    coupled: bool,
}

fn coupled_repr(coupled: bool) -> &'static str {
    if coupled {
        ", coupled=True"
    } else {
        ""
    }
}

#[pymethods]
impl SecondOrderTransition {
    #[new]
    #[pyo3(signature = (natural_frequency, damping, max_rate=0.0, delay=0.0, coupled=false))]
    fn new(
        natural_frequency: f64,
        damping: f64,
        max_rate: f64,
        delay: f64,
        #[pyo3(from_py_with = crate::errors::flag)] coupled: bool,
    ) -> PyResult<Self> {
        let inner = core_::transition::SecondOrderTransition {
            natural_frequency,
            damping,
            max_rate,
            delay,
        };
        core(inner.validate())?;
        Ok(SecondOrderTransition { inner, coupled })
    }
    /// Whether the loop turns the tilt as one rotation.
    #[getter]
    fn coupled(&self) -> bool {
        self.coupled
    }
    #[getter]
    fn natural_frequency(&self) -> f64 {
        self.inner.natural_frequency
    }
    #[getter]
    fn damping(&self) -> f64 {
        self.inner.damping
    }
    #[getter]
    fn max_rate(&self) -> f64 {
        self.inner.max_rate
    }
    #[getter]
    fn delay(&self) -> f64 {
        self.inner.delay
    }
    /// Losses (dt [s], dx [m], dv [m/s]) of a flip from +tilt to −tilt at switch speed `speed`.
    #[pyo3(signature = (tilt, speed, vehicle))]
    fn losses(
        &self,
        #[pyo3(from_py_with = crate::errors::real)] tilt: f64,
        #[pyo3(from_py_with = crate::errors::real)] speed: f64,
        vehicle: &Vehicle,
    ) -> PyResult<(f64, f64, f64)> {
        flip_losses(self.model(), tilt, speed, vehicle)
    }
    fn __repr__(&self) -> String {
        let m = &self.inner;
        format!(
            "SecondOrderTransition(natural_frequency={}, damping={}, max_rate={}, delay={}{})",
            m.natural_frequency,
            m.damping,
            m.max_rate,
            m.delay,
            coupled_repr(self.coupled)
        )
    }
}

/// Losses learnt in flight by recursive least squares (the paper's future work): braking is
/// forced for `duration` [s] after each switch, and the distance and speed change over it
/// are fitted as linear in the switch speed, per axis and direction.
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct OnlineTransition {
    duration: f64,
    forgetting: f64,
}

impl OnlineTransition {
    fn to_core(self) -> core_::Transition<f64> {
        core_::Transition::Online {
            duration: self.duration,
            forgetting: self.forgetting,
        }
    }
}

#[pymethods]
impl OnlineTransition {
    #[new]
    #[pyo3(signature = (duration, forgetting=1.0))]
    fn new(duration: f64, forgetting: f64) -> PyResult<Self> {
        let t = OnlineTransition {
            duration,
            forgetting,
        };
        core(t.to_core().validate())?;
        Ok(t)
    }
    #[getter]
    fn duration(&self) -> f64 {
        self.duration
    }
    #[getter]
    fn forgetting(&self) -> f64 {
        self.forgetting
    }
    fn __repr__(&self) -> String {
        format!(
            "OnlineTransition(duration={}, forgetting={})",
            self.duration, self.forgetting
        )
    }
}

/// Rows `[ξ0, ξΔΘ, ξvi]` for Δt [s], Δy [m], Δv [m/s].
type Set = [[f64; 3]; 3];

fn to_set(s: &Set) -> core_::RegressionSet<f64> {
    core_::RegressionSet {
        dt: s[0],
        dy: s[1],
        dv: s[2],
    }
}

fn from_set(s: core_::RegressionSet<f64>) -> Set {
    [s.dt, s.dy, s.dv]
}

/// The paper's regression (Eq. 6): for each of forward, backward, sideways, three rows
/// `[ξ0, ξΔΘ, ξvi]` for Δt [s], Δy [m], Δv [m/s]. (`bbmpc.RegressionTransition` subclasses
/// it with `from_file`.)
#[pyclass(module = "bbmpc._bbmpc", frozen, subclass, from_py_object)]
#[derive(Clone, Copy)]
pub struct RegressionTransition {
    forward: Set,
    backward: Set,
    sideways: Set,
}

impl RegressionTransition {
    fn to_core(self) -> core_::Transition<f64> {
        core_::Transition::Regression {
            forward: to_set(&self.forward),
            backward: to_set(&self.backward),
            sideways: to_set(&self.sideways),
        }
    }
}

#[pymethods]
impl RegressionTransition {
    #[new]
    fn new(forward: Set, backward: Set, sideways: Set) -> PyResult<Self> {
        let r = RegressionTransition {
            forward,
            backward,
            sideways,
        };
        core(r.to_core().validate())?;
        Ok(r)
    }

    /// A named coefficient set. Only "bebop" (the thesis code's Parrot Bebop fit) exists.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        let unknown = || {
            err(format!(
                "unknown transition preset {name:?}; known: 'bebop'"
            ))
        };
        if name != "bebop" {
            return Err(unknown());
        }
        let core_::Transition::Regression {
            forward,
            backward,
            sideways,
        } = core_::Transition::<f64>::bebop()
        else {
            return Err(unknown());
        };
        Ok(RegressionTransition {
            forward: from_set(forward),
            backward: from_set(backward),
            sideways: from_set(sideways),
        })
    }

    /// The coefficients as a dict of 3×3 nested lists.
    #[allow(clippy::wrong_self_convention)] // pymethods take &self
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("forward", self.forward)?;
        d.set_item("backward", self.backward)?;
        d.set_item("sideways", self.sideways)?;
        Ok(d)
    }
    #[getter]
    fn forward(&self) -> Set {
        self.forward
    }
    #[getter]
    fn backward(&self) -> Set {
        self.backward
    }
    #[getter]
    fn sideways(&self) -> Set {
        self.sideways
    }
}

/// A Python transition argument (None or one of the modes) as the core's `Transition`, and
/// whether its loop turns the tilt as one rotation.
pub fn from_py(transition: Option<&Bound<'_, PyAny>>) -> PyResult<(core_::Transition<f64>, bool)> {
    let Some(t) = transition else {
        return Ok((core_::Transition::None, false));
    };
    if let Ok(r) = t.extract::<RateLimitedTransition>() {
        Ok((core_::Transition::RateLimited(r.inner), r.coupled))
    } else if let Ok(r) = t.extract::<SecondOrderTransition>() {
        Ok((core_::Transition::SecondOrder(r.inner), r.coupled))
    } else if let Ok(r) = t.extract::<RegressionTransition>() {
        Ok((r.to_core(), false))
    } else if let Ok(o) = t.extract::<OnlineTransition>() {
        Ok((o.to_core(), false))
    } else {
        Err(err(
            "transition: expected None, RateLimitedTransition, SecondOrderTransition, RegressionTransition or OnlineTransition",
        ))
    }
}
