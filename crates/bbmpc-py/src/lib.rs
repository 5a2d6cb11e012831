//! Thin pyo3 layer over `bbmpc-core`: converts arguments, calls the core, converts back.
//! All logic and its tests live in the core crate; this module is tested through pytest.

use bbmpc_core as core_;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _bbmpc,
    BbmpcError,
    PyValueError,
    "Invalid input or parameter for the bang-bang controller (a ValueError)."
);

/// Rust errors reach Python through this one newtype (the orphan rule forbids a direct impl).
struct CoreError(core_::Error);

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        BbmpcError::new_err(e.0.to_string())
    }
}

fn core<T>(r: core_::Result<T>) -> Result<T, CoreError> {
    r.map_err(CoreError)
}

fn vec3(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let arr: Vec<f64> = v
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{name}: expected a sequence of 3 floats")))?;
    <[f64; 3]>::try_from(arr.as_slice()).map_err(|_| {
        PyValueError::new_err(format!("{name}: expected 3 components, got {}", arr.len()))
    })
}

/// The controller's model of the vehicle: mass [kg], linear drag coefficient Cd [N·s/m],
/// gravity [m/s²] and tilt limits [rad].
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
struct Vehicle {
    inner: core_::Vehicle<f64>,
}

#[pymethods]
impl Vehicle {
    #[new]
    #[pyo3(signature = (mass, drag_coefficient, max_tilt=None, g=9.80665, *, max_pitch=None, max_roll=None))]
    fn new(
        mass: f64,
        drag_coefficient: f64,
        max_tilt: Option<f64>,
        g: f64,
        max_pitch: Option<f64>,
        max_roll: Option<f64>,
    ) -> PyResult<Self> {
        let pitch = max_pitch.or(max_tilt);
        let roll = max_roll.or(max_tilt);
        let (Some(pitch), Some(roll)) = (pitch, roll) else {
            return Err(BbmpcError::new_err(
                "max_tilt (or both max_pitch and max_roll) is required",
            ));
        };
        Ok(Vehicle {
            inner: core(core_::Vehicle::with_limits(
                mass,
                drag_coefficient,
                pitch,
                roll,
                g,
            ))?,
        })
    }

    /// Tilt limit derived from the thrust-to-weight ratio with a control margin (paper §2.1).
    #[staticmethod]
    #[pyo3(signature = (mass, drag_coefficient, thrust_to_weight, margin=0.0, g=9.80665))]
    fn from_thrust_to_weight(
        mass: f64,
        drag_coefficient: f64,
        thrust_to_weight: f64,
        margin: f64,
        g: f64,
    ) -> PyResult<Self> {
        Ok(Vehicle {
            inner: core(core_::Vehicle::from_thrust_to_weight(
                mass,
                drag_coefficient,
                thrust_to_weight,
                margin,
                g,
            ))?,
        })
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
        self.inner.pitch_accel(self.inner.max_pitch) / self.inner.drag_rate()
    }

    fn __repr__(&self) -> String {
        let v = &self.inner;
        format!(
            "Vehicle(mass={}, drag_coefficient={}, max_pitch={}, max_roll={}, g={})",
            v.mass, v.drag_coefficient, v.max_pitch, v.max_roll, v.g
        )
    }
}

/// Compensation from the inner loop's rate limit [rad/s] and time constant [s] (0 disables each).
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
struct RateLimitedTransition {
    inner: core_::RateLimitedTransition<f64>,
}

#[pymethods]
impl RateLimitedTransition {
    #[new]
    #[pyo3(signature = (max_rate, time_constant=0.0))]
    fn new(max_rate: f64, time_constant: f64) -> PyResult<Self> {
        let inner = core_::RateLimitedTransition {
            max_rate,
            time_constant,
        };
        core(inner.validate())?;
        Ok(RateLimitedTransition { inner })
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
    fn losses(&self, tilt: f64, speed: f64, vehicle: &Vehicle) -> (f64, f64, f64) {
        let l = self
            .inner
            .loss(tilt, tilt, vehicle.inner.g, vehicle.inner.drag_rate())
            .at(speed);
        (l.dt, l.dx, l.dv)
    }
    fn __repr__(&self) -> String {
        format!(
            "RateLimitedTransition(max_rate={}, time_constant={})",
            self.inner.max_rate, self.inner.time_constant
        )
    }
}

/// Losses learnt in flight by recursive least squares (the paper's future work): braking is
/// forced for `duration` [s] after each switch, and the distance and speed change over it
/// are fitted as linear in the switch speed, per axis and direction.
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
struct OnlineTransition {
    duration: f64,
    forgetting: f64,
}

#[pymethods]
impl OnlineTransition {
    #[new]
    #[pyo3(signature = (duration, forgetting=1.0))]
    fn new(duration: f64, forgetting: f64) -> PyResult<Self> {
        core(
            core_::Transition::Online {
                duration,
                forgetting,
            }
            .validate(),
        )?;
        Ok(OnlineTransition {
            duration,
            forgetting,
        })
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

type Set = [[f64; 3]; 3];

/// The paper's regression (Eq. 6): for each of forward, backward, sideways, three rows
/// `[ξ0, ξΔΘ, ξvi]` for Δt [s], Δy [m], Δv [m/s].
#[pyclass(module = "bbmpc._bbmpc", frozen, from_py_object)]
#[derive(Clone, Copy)]
struct RegressionTransition {
    forward: Set,
    backward: Set,
    sideways: Set,
}

fn to_set(s: &Set) -> core_::RegressionSet<f64> {
    core_::RegressionSet {
        dt: s[0],
        dy: s[1],
        dv: s[2],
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
        if name != "bebop" {
            return Err(BbmpcError::new_err(format!(
                "unknown transition preset {name:?}; known: 'bebop'"
            )));
        }
        let core_::Transition::Regression {
            forward,
            backward,
            sideways,
        } = core_::Transition::<f64>::bebop()
        else {
            return Err(BbmpcError::new_err("bebop preset is not a regression"));
        };
        let from = |s: core_::RegressionSet<f64>| [s.dt, s.dy, s.dv];
        Ok(RegressionTransition {
            forward: from(forward),
            backward: from(backward),
            sideways: from(sideways),
        })
    }

    /// Loads coefficients from a TOML or JSON file (see `bbmpc.transition_io`).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let d = py
            .import("bbmpc.transition_io")?
            .call_method1("load_regression", (path,))?;
        let get = |k: &str| -> PyResult<Set> { d.get_item(k)?.extract() };
        Self::new(get("forward")?, get("backward")?, get("sideways")?)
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

impl RegressionTransition {
    fn to_core(self) -> core_::Transition<f64> {
        core_::Transition::Regression {
            forward: to_set(&self.forward),
            backward: to_set(&self.backward),
            sideways: to_set(&self.sideways),
        }
    }
}

fn method(name: &str) -> PyResult<core_::Method> {
    match name {
        "newton" => Ok(core_::Method::Newton),
        "illinois" => Ok(core_::Method::Illinois),
        "bisection" => Ok(core_::Method::Bisection),
        _ => Err(BbmpcError::new_err(format!(
            "root_finder: expected 'newton', 'illinois' or 'bisection', got {name:?}"
        ))),
    }
}

fn status_name(s: core_::PlanStatus) -> &'static str {
    match s {
        core_::PlanStatus::Nominal => "nominal",
        core_::PlanStatus::BrakeNow => "brake_now",
        core_::PlanStatus::SpeedUnreachable => "speed_unreachable",
        core_::PlanStatus::AtTarget => "at_target",
    }
}

/// The critical-axis plan of Algorithm 1.
#[pyclass(module = "bbmpc._bbmpc", frozen, get_all)]
struct AxisPlan {
    /// Time from now until the switch to braking [s].
    switch_time: f64,
    /// Predicted time of arrival [s].
    eta: f64,
    /// Signed tilt of the acceleration phase [rad].
    accel_tilt: f64,
    /// Signed tilt of the braking phase [rad].
    brake_tilt: f64,
    /// "nominal", "brake_now", "speed_unreachable" or "at_target".
    status: &'static str,
    /// Root-finder evaluations.
    iterations: u32,
}

#[pymethods]
impl AxisPlan {
    fn __repr__(&self) -> String {
        format!(
            "AxisPlan(switch_time={:.6}, eta={:.6}, accel_tilt={:.6}, brake_tilt={:.6}, status='{}')",
            self.switch_time, self.eta, self.accel_tilt, self.brake_tilt, self.status
        )
    }
}

/// One controller tick's output.
#[pyclass(module = "bbmpc._bbmpc", frozen, get_all)]
struct Command {
    pitch: f64,
    roll: f64,
    thrust: f64,
    eta: f64,
    /// "accelerate", "brake" or "hold".
    phase: &'static str,
    /// "x" or "y": the bang-bang axis of the heading frame.
    critical: &'static str,
    status: &'static str,
    iterations: u32,
}

#[pymethods]
impl Command {
    fn __repr__(&self) -> String {
        format!(
            "Command(pitch={:.6}, roll={:.6}, thrust={:.6}, eta={:.6}, phase='{}', critical='{}')",
            self.pitch, self.roll, self.thrust, self.eta, self.phase, self.critical
        )
    }
}

fn phase_name(p: core_::Phase) -> &'static str {
    match p {
        core_::Phase::Accelerate => "accelerate",
        core_::Phase::Brake => "brake",
        core_::Phase::Hold => "hold",
    }
}

/// The bang-bang MPC. `update` once per control tick (`dt` [s], default 1/512).
#[pyclass(module = "bbmpc._bbmpc")]
struct Controller {
    inner: core_::Controller<f64>,
    transition: Option<Py<PyAny>>,
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (vehicle, *, transition=None, dt=1.0/512.0, tolerance=1e-4, max_iterations=64,
        axis_hysteresis=0.2, capture_radius=0.2, arrival_margin=0.03, hold_gains=(2.0, 2.5, 0.2), altitude_gains=(6.0, 4.0), altitude_ki=3.0,
        max_thrust=0.0, root_finder="newton", latency=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        vehicle: &Vehicle,
        transition: Option<&Bound<'_, PyAny>>,
        dt: f64,
        tolerance: f64,
        max_iterations: u32,
        axis_hysteresis: f64,
        capture_radius: f64,
        arrival_margin: f64,
        hold_gains: (f64, f64, f64),
        altitude_gains: (f64, f64),
        altitude_ki: f64,
        max_thrust: f64,
        root_finder: &str,
        latency: f64,
    ) -> PyResult<Self> {
        let tr = match transition {
            None => core_::Transition::None,
            Some(t) => {
                if let Ok(r) = t.extract::<RateLimitedTransition>() {
                    core_::Transition::RateLimited(r.inner)
                } else if let Ok(r) = t.extract::<RegressionTransition>() {
                    r.to_core()
                } else if let Ok(o) = t.extract::<OnlineTransition>() {
                    core_::Transition::Online {
                        duration: o.duration,
                        forgetting: o.forgetting,
                    }
                } else {
                    return Err(BbmpcError::new_err(
                        "transition: expected None, RateLimitedTransition, RegressionTransition or OnlineTransition",
                    ));
                }
            }
        };
        let config = core_::ControllerConfig {
            dt,
            solver: core_::Solver {
                tolerance,
                max_iterations,
                method: method(root_finder)?,
            },
            axis_hysteresis,
            capture_radius,
            arrival_margin,
            hold: core_::HoldGains {
                kp: hold_gains.0,
                kd: hold_gains.1,
                ki: hold_gains.2,
                integral_limit: 1.0,
            },
            altitude_kp: altitude_gains.0,
            altitude_kd: altitude_gains.1,
            altitude_ki,
            max_thrust,
            transition: tr,
            latency,
        };
        Ok(Controller {
            inner: core(core_::Controller::new(vehicle.inner, config))?,
            transition: transition.map(|t| t.clone().unbind()),
        })
    }

    /// One tick: world-frame position [m], velocity [m/s], target [m] (z up), desired speed
    /// toward the target on arrival [m/s], heading yaw [rad].
    #[pyo3(signature = (position, velocity, target, target_speed=0.0, yaw=0.0))]
    fn update(
        &mut self,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        target_speed: f64,
        yaw: f64,
    ) -> PyResult<Command> {
        let p = vec3("position", position)?;
        let v = vec3("velocity", velocity)?;
        let t = vec3("target", target)?;
        let c = core(self.inner.update(p, v, t, target_speed, yaw))?;
        Ok(Command {
            pitch: c.pitch,
            roll: c.roll,
            thrust: c.thrust,
            eta: c.eta,
            phase: phase_name(c.phase),
            critical: if c.critical == core_::AxisId::X {
                "x"
            } else {
                "y"
            },
            status: status_name(c.status),
            iterations: c.iterations,
        })
    }

    /// Forget the current maneuver.
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[getter]
    fn vehicle(&self) -> Vehicle {
        Vehicle {
            inner: *self.inner.vehicle(),
        }
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.config().dt
    }
    #[getter]
    fn transition(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.transition.as_ref().map(|t| t.clone_ref(py))
    }
    #[getter]
    fn phase(&self) -> &'static str {
        phase_name(self.inner.phase())
    }

    /// Losses in use: {"x+": {"dt": [c0, cv], "dx": [...], "dv": [...]}, "x-": ..., "y+", "y-"}
    /// (each `c0 + cv·v_i`). With OnlineTransition these are the current RLS estimates.
    fn transition_losses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (ai, axis) in ["x", "y"].iter().enumerate() {
            for (di, sign) in ["+", "-"].iter().enumerate() {
                let l = self.inner.transition_losses()[ai][di];
                let d = PyDict::new(py);
                d.set_item("dt", l.dt)?;
                d.set_item("dx", l.dx)?;
                d.set_item("dv", l.dv)?;
                out.set_item(format!("{axis}{sign}"), d)?;
            }
        }
        Ok(out)
    }
}

/// Closed-form prediction (Eq. 4, or Eq. 5 when `pitch` is given and `tilt` is a roll).
/// `t` is a float or a 1-D array of times [s] ≥ 0; returns (position, velocity) likewise.
#[pyfunction]
#[pyo3(signature = (p0, v0, tilt, t, vehicle, *, pitch=None))]
fn predict<'py>(
    py: Python<'py>,
    p0: f64,
    v0: f64,
    tilt: f64,
    t: &Bound<'py, PyAny>,
    vehicle: &Vehicle,
    pitch: Option<f64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let veh = &vehicle.inner;
    for (name, x) in [
        ("p0", p0),
        ("v0", v0),
        ("tilt", tilt),
        ("pitch", pitch.unwrap_or(0.0)),
    ] {
        if !x.is_finite() {
            return Err(BbmpcError::new_err(format!(
                "{name}: value is NaN or infinite ({x})"
            )));
        }
    }
    let accel = match pitch {
        None => veh.pitch_accel(tilt),
        Some(th) => veh.roll_accel(tilt, th),
    };
    let k = veh.drag_rate();
    let start = core_::AxisState::new(p0, v0);
    let check = |ti: f64| -> PyResult<f64> {
        if ti.is_finite() && ti >= 0.0 {
            Ok(ti)
        } else {
            Err(BbmpcError::new_err(format!(
                "t: times must be finite and >= 0, got {ti}"
            )))
        }
    };
    // Finite inputs can still overflow (t near 1e308): report it instead of returning NaN.
    let run = |ti: f64| -> PyResult<core_::AxisState<f64>> {
        let s = core_::propagate(start, accel, k, check(ti)?);
        if s.position.is_finite() && s.velocity.is_finite() {
            Ok(s)
        } else {
            Err(BbmpcError::new_err(format!(
                "t: the prediction overflows at t = {ti} s"
            )))
        }
    };
    if let Ok(arr) = t.extract::<PyReadonlyArray1<'py, f64>>() {
        let ts = arr.as_array();
        let mut pos = Vec::with_capacity(ts.len());
        let mut vel = Vec::with_capacity(ts.len());
        for &ti in ts.iter() {
            let s = run(ti)?;
            pos.push(s.position);
            vel.push(s.velocity);
        }
        return Ok((
            PyArray1::from_vec(py, pos).into_any(),
            PyArray1::from_vec(py, vel).into_any(),
        ));
    }
    let ti: f64 = t
        .extract()
        .map_err(|_| PyValueError::new_err("t: expected a float or a 1-D float64 array"))?;
    let s = run(ti)?;
    Ok((
        s.position.into_pyobject(py)?.into_any(),
        s.velocity.into_pyobject(py)?.into_any(),
    ))
}

/// Algorithm 1 along the pitch axis (or the roll axis with `axis="y"`, at zero pitch).
#[pyfunction]
#[pyo3(signature = (p0, v0, target, target_speed, vehicle, *, axis="x", transition=None, tolerance=1e-6, max_iterations=100, root_finder="newton"))]
#[allow(clippy::too_many_arguments)]
fn plan_axis(
    p0: f64,
    v0: f64,
    target: f64,
    target_speed: f64,
    vehicle: &Vehicle,
    axis: &str,
    transition: Option<&Bound<'_, PyAny>>,
    tolerance: f64,
    max_iterations: u32,
    root_finder: &str,
) -> PyResult<AxisPlan> {
    let veh = &vehicle.inner;
    let tilt = match axis {
        "x" => veh.max_pitch,
        "y" => veh.max_roll,
        _ => {
            return Err(BbmpcError::new_err(format!(
                "axis: expected 'x' or 'y', got {axis:?}"
            )))
        }
    };
    let a = veh.pitch_accel(tilt);
    let k = veh.drag_rate();
    let (pos_loss, neg_loss) = match transition {
        None => (core_::LinearLoss::zero(), core_::LinearLoss::zero()),
        Some(t) => {
            if let Ok(r) = t.extract::<RateLimitedTransition>() {
                let l = r.inner.loss(tilt, tilt, veh.g, k);
                (l, l)
            } else if let Ok(r) = t.extract::<RegressionTransition>() {
                let (f, b) = if axis == "x" {
                    (r.forward, r.backward)
                } else {
                    (r.sideways, r.sideways)
                };
                (
                    to_set(&f).at_angle(2.0 * tilt),
                    to_set(&b).at_angle(2.0 * tilt),
                )
            } else {
                return Err(BbmpcError::new_err(
                    "transition: expected None, RateLimitedTransition or RegressionTransition",
                ));
            }
        }
    };
    let solver = core_::Solver {
        tolerance,
        max_iterations,
        method: method(root_finder)?,
    };
    if !(p0.is_finite() && target.is_finite()) {
        return Err(BbmpcError::new_err("p0/target: value is NaN or infinite"));
    }
    let p = core(core_::plan_axis(
        target - p0,
        v0,
        target_speed,
        a,
        k,
        &pos_loss,
        &neg_loss,
        &solver,
    ))?;
    let accel_tilt = tilt * p.direction;
    Ok(AxisPlan {
        switch_time: p.switch_time,
        eta: p.eta,
        accel_tilt,
        brake_tilt: -accel_tilt,
        status: status_name(p.status),
        iterations: p.iterations,
    })
}

/// Minimum-effort tilt [rad] of the non-critical axis: reaches `error` [m] at `eta` [s].
#[pyfunction]
#[pyo3(signature = (error, velocity, eta, vehicle, *, axis="y", pitch=0.0))]
fn min_effort_tilt(
    error: f64,
    velocity: f64,
    eta: f64,
    vehicle: &Vehicle,
    axis: &str,
    pitch: f64,
) -> PyResult<f64> {
    let veh = &vehicle.inner;
    let k = veh.drag_rate();
    match axis {
        "x" => {
            let a = core(core_::min_effort_accel(
                error,
                velocity,
                eta,
                k,
                veh.pitch_accel(veh.max_pitch),
            ))?;
            Ok(veh.pitch_for_accel(a))
        }
        "y" => {
            let a = core(core_::min_effort_accel(
                error,
                velocity,
                eta,
                k,
                veh.roll_accel(veh.max_roll, pitch),
            ))?;
            Ok(veh
                .roll_for_accel(a, pitch)
                .clamp(-veh.max_roll, veh.max_roll))
        }
        _ => Err(BbmpcError::new_err(format!(
            "axis: expected 'x' or 'y', got {axis:?}"
        ))),
    }
}

/// Times `Controller::update` in Rust (no Python in the loop) over recorded states: for each
/// of `repeat` passes a fresh controller replays the `(N, 3)` positions and velocities
/// toward `target`; returns the `(repeat, N)` nanoseconds of each update.
#[pyfunction]
#[pyo3(signature = (controller, positions, velocities, target, target_speed=0.0, repeat=5))]
fn bench_update<'py>(
    py: Python<'py>,
    controller: &Controller,
    positions: numpy::PyReadonlyArray2<'py, f64>,
    velocities: numpy::PyReadonlyArray2<'py, f64>,
    target: &Bound<'py, PyAny>,
    target_speed: f64,
    repeat: usize,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let p = positions.as_array();
    let v = velocities.as_array();
    if p.ncols() != 3 || v.ncols() != 3 || p.nrows() != v.nrows() {
        return Err(PyValueError::new_err(format!(
            "positions and velocities must both be (N, 3); got {:?} and {:?}",
            p.shape(),
            v.shape()
        )));
    }
    let t = vec3("target", target)?;
    let n = p.nrows();
    let repeat = repeat.max(1);
    let states: Vec<([f64; 3], [f64; 3])> = (0..n)
        .map(|i| {
            (
                [p[[i, 0]], p[[i, 1]], p[[i, 2]]],
                [v[[i, 0]], v[[i, 1]], v[[i, 2]]],
            )
        })
        .collect();
    let template = controller.inner.clone();
    let mut out = vec![0.0; repeat * n];
    py.detach(|| {
        for r in 0..repeat {
            let mut c = template.clone();
            c.reset();
            for (i, (pi, vi)) in states.iter().enumerate() {
                let t0 = std::time::Instant::now();
                let cmd = c.update(*pi, *vi, t, target_speed, 0.0);
                let dt = t0.elapsed();
                std::hint::black_box(&cmd);
                out[r * n + i] = dt.as_nanos() as f64;
            }
        }
    });
    let arr = numpy::ndarray::Array2::from_shape_vec((repeat, n), out)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(numpy::PyArray2::from_owned_array(py, arr))
}

#[pymodule]
fn _bbmpc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("BbmpcError", m.py().get_type::<BbmpcError>())?;
    m.add_class::<Vehicle>()?;
    m.add_class::<RateLimitedTransition>()?;
    m.add_class::<RegressionTransition>()?;
    m.add_class::<OnlineTransition>()?;
    m.add_class::<AxisPlan>()?;
    m.add_class::<Command>()?;
    m.add_class::<Controller>()?;
    m.add_function(wrap_pyfunction!(predict, m)?)?;
    m.add_function(wrap_pyfunction!(plan_axis, m)?)?;
    m.add_function(wrap_pyfunction!(min_effort_tilt, m)?)?;
    m.add_function(wrap_pyfunction!(bench_update, m)?)?;
    Ok(())
}
