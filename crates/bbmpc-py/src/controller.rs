//! `Controller`, `Command`: the bang-bang MPC, one `update` per tick.

use crate::errors::{core, err, vec2, vec3};
use crate::transition;
use crate::vehicle::Vehicle;
use bbmpc_core as core_;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub fn method(name: &str) -> PyResult<core_::Method> {
    match name {
        "newton" => Ok(core_::Method::Newton),
        "illinois" => Ok(core_::Method::Illinois),
        "bisection" => Ok(core_::Method::Bisection),
        _ => Err(err(format!(
            "root_finder: expected 'newton', 'illinois' or 'bisection', got {name:?}"
        ))),
    }
}

pub fn status_name(s: core_::PlanStatus) -> &'static str {
    match s {
        core_::PlanStatus::Nominal => "nominal",
        core_::PlanStatus::BrakeNow => "brake_now",
        core_::PlanStatus::SpeedUnreachable => "speed_unreachable",
        core_::PlanStatus::AtTarget => "at_target",
    }
}

fn phase_name(p: core_::Phase) -> &'static str {
    match p {
        core_::Phase::Accelerate => "accelerate",
        core_::Phase::Brake => "brake",
        core_::Phase::Hold => "hold",
    }
}

fn axis_name(a: core_::AxisId) -> &'static str {
    match a {
        core_::AxisId::X => "x",
        core_::AxisId::Y => "y",
    }
}

/// One controller tick's output.
#[pyclass(module = "bbmpc._bbmpc", frozen, get_all)]
pub struct Command {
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

/// The bang-bang MPC. `update` once per control tick. Every keyword left at `None` takes the
/// core's default (`ControllerConfig::default()`, see `bbmpc.default_config()`).
#[pyclass(module = "bbmpc._bbmpc")]
pub struct Controller {
    pub inner: core_::Controller<f64>,
    transition: Option<Py<PyAny>>,
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (vehicle, *, transition=None, dt=None, tolerance=None, max_iterations=None,
        axis_hysteresis=None, capture_radius=None, arrival_margin=None, hold_gains=None,
        altitude_gains=None, altitude_ki=None, max_thrust=None, root_finder=None, latency=None,
        estimation=None, velocity_noise=None, estimate_drag=None, overspeed_brake=None,
        delay_limit=None, brake_reserve=None, plan_vertical=None, plan_climbs=None))]
    #[allow(clippy::too_many_arguments)] // one keyword per setting, as Python users expect
    fn new(
        vehicle: &Vehicle,
        transition: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] dt: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] tolerance: Option<f64>,
        #[pyo3(from_py_with = crate::errors::count_or_none)] max_iterations: Option<u32>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] axis_hysteresis: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] capture_radius: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] arrival_margin: Option<f64>,
        hold_gains: Option<(f64, f64, f64)>,
        altitude_gains: Option<(f64, f64)>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] altitude_ki: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] max_thrust: Option<f64>,
        root_finder: Option<&str>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] latency: Option<f64>,
        #[pyo3(from_py_with = crate::errors::flag_or_none)] estimation: Option<bool>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] velocity_noise: Option<f64>,
        #[pyo3(from_py_with = crate::errors::flag_or_none)] estimate_drag: Option<bool>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] overspeed_brake: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] delay_limit: Option<f64>,
        #[pyo3(from_py_with = crate::errors::real_or_none)] brake_reserve: Option<f64>,
        #[pyo3(from_py_with = crate::errors::flag_or_none)] plan_vertical: Option<bool>,
        #[pyo3(from_py_with = crate::errors::flag_or_none)] plan_climbs: Option<bool>,
    ) -> PyResult<Self> {
        let d = core_::ControllerConfig::<f64>::default();
        let hold = hold_gains.map_or(d.hold, |(kp, kd, ki)| core_::HoldGains {
            kp,
            kd,
            ki,
            ..d.hold
        });
        let (altitude_kp, altitude_kd) = altitude_gains.unwrap_or((d.altitude_kp, d.altitude_kd));
        let (transition_mode, coupled_tilt) = transition::from_py(transition)?;
        let config = core_::ControllerConfig {
            dt: dt.unwrap_or(d.dt),
            solver: core_::Solver {
                tolerance: tolerance.unwrap_or(d.solver.tolerance),
                max_iterations: max_iterations.unwrap_or(d.solver.max_iterations),
                method: root_finder.map_or(Ok(d.solver.method), method)?,
            },
            axis_hysteresis: axis_hysteresis.unwrap_or(d.axis_hysteresis),
            capture_radius: capture_radius.unwrap_or(d.capture_radius),
            overspeed_brake: overspeed_brake.unwrap_or(d.overspeed_brake),
            arrival_margin: arrival_margin.unwrap_or(d.arrival_margin),
            brake_reserve: brake_reserve.unwrap_or(d.brake_reserve),
            hold,
            altitude_kp,
            altitude_kd,
            altitude_ki: altitude_ki.unwrap_or(d.altitude_ki),
            max_thrust: max_thrust.unwrap_or(d.max_thrust),
            transition: transition_mode,
            coupled_tilt,
            plan_vertical: plan_vertical.unwrap_or(d.plan_vertical),
            plan_climbs: plan_climbs.unwrap_or(d.plan_climbs),
            latency: latency.unwrap_or(d.latency),
            estimator: {
                let e = core_::EstimatorConfig {
                    enabled: estimation.unwrap_or(d.estimator.enabled),
                    velocity_noise: velocity_noise.unwrap_or(d.estimator.velocity_noise),
                    delay_limit: delay_limit.unwrap_or(d.estimator.delay_limit),
                    ..d.estimator
                };
                match estimate_drag {
                    // k fixed at the vehicle's: no prior uncertainty, no random walk.
                    Some(false) => core_::EstimatorConfig {
                        drag_walk: 0.0,
                        drag_prior: 0.0,
                        ..e
                    },
                    _ => e,
                }
            },
        };
        Ok(Controller {
            inner: core(core_::Controller::new(vehicle.inner, config))?,
            transition: transition.map(|t| t.clone().unbind()),
        })
    }

    /// One tick: world-frame position [m], velocity [m/s], target [m] (z up), desired speed
    /// toward the target on arrival [m/s], heading yaw [rad]; optionally the measured
    /// `attitude` (pitch, roll) [rad] in the heading frame, from which the estimator learns the
    /// attitude loop's delay.
    #[pyo3(signature = (position, velocity, target, target_speed=0.0, yaw=0.0, attitude=None))]
    fn update(
        &mut self,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::errors::real)] target_speed: f64,
        #[pyo3(from_py_with = crate::errors::real)] yaw: f64,
        attitude: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Command> {
        let p = vec3("position", position)?;
        let v = vec3("velocity", velocity)?;
        let t = vec3("target", target)?;
        let c = match attitude {
            None => core(self.inner.update(p, v, t, target_speed, yaw))?,
            Some(a) => {
                let a = vec2("attitude", a)?;
                core(
                    self.inner
                        .update_with_attitude(p, v, a, t, target_speed, yaw),
                )?
            }
        };
        Ok(Command {
            pitch: c.pitch,
            roll: c.roll,
            thrust: c.thrust,
            eta: c.eta,
            phase: phase_name(c.phase),
            critical: axis_name(c.critical),
            status: status_name(c.status),
            iterations: c.iterations,
        })
    }

    /// The look-ahead passing speed for the fly-through target `gate` (world frame, z up):
    /// the desired speed [m/s] to pass as `update`'s `target_speed` that minimises this leg's
    /// and the next leg's predicted time to `next_gate` (desired speed `next_speed` there,
    /// 0 = stop), passing both within `radius` [m]; `previous` (last tick's speed for this
    /// gate) is kept unless another saves more than 10 ms, and the search starts from it (half
    /// the work of a search without it). Returns {"speed": m/s, "time": s (both
    /// legs), "passing_velocity": (x, y) m/s in the heading frame, "feasible": bool,
    /// "evaluations": int}. Changes nothing.
    #[pyo3(signature = (position, velocity, gate, next_gate, next_speed=0.0, radius=0.5, yaw=0.0, previous=None))]
    #[allow(clippy::too_many_arguments)]
    fn passing_speed<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        gate: &Bound<'_, PyAny>,
        next_gate: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::errors::real)] next_speed: f64,
        #[pyo3(from_py_with = crate::errors::real)] radius: f64,
        #[pyo3(from_py_with = crate::errors::real)] yaw: f64,
        #[pyo3(from_py_with = crate::errors::real_or_none)] previous: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = vec3("position", position)?;
        let v = vec3("velocity", velocity)?;
        let g = vec3("gate", gate)?;
        let n = vec3("next_gate", next_gate)?;
        let r = core(
            self.inner
                .passing_speed(p, v, g, n, next_speed, radius, yaw, previous),
        )?;
        let d = PyDict::new(py);
        d.set_item("speed", r.speed)?;
        d.set_item("time", r.time)?;
        d.set_item(
            "passing_velocity",
            (r.passing_velocity.x, r.passing_velocity.y),
        )?;
        d.set_item("feasible", r.feasible)?;
        d.set_item("evaluations", r.evaluations)?;
        Ok(d)
    }

    /// Where turning toward `next_gate` now, before `gate` is passed, would cross `gate`'s
    /// plane (passed along the unit `normal`): the distance from `gate` [m], or None if the
    /// predicted path does not cross it — the controller's own model of the turn: per axis the
    /// acceleration its attitude loop delivers now for the loop's effective delay of the tilt
    /// change, then the next leg as it plans it, to `next_speed` [m/s] at the next gate. World
    /// frame, z up. Changes nothing.
    #[pyo3(signature = (position, velocity, gate, normal, next_gate, next_speed=0.0, yaw=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn turn_crossing(
        &self,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        gate: &Bound<'_, PyAny>,
        normal: &Bound<'_, PyAny>,
        next_gate: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::errors::real)] next_speed: f64,
        #[pyo3(from_py_with = crate::errors::real)] yaw: f64,
    ) -> PyResult<Option<f64>> {
        let p = vec3("position", position)?;
        let v = vec3("velocity", velocity)?;
        let g = vec3("gate", gate)?;
        let n = vec3("normal", normal)?;
        let x = vec3("next_gate", next_gate)?;
        Ok(core(
            self.inner.turn_crossing(p, v, g, n, x, next_speed, yaw),
        )?)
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

    /// The estimator's belief, or None with estimation off: {"disturbance": (dx, dy) [m/s²]
    /// in the world frame, "disturbance_std": (σx, σy), "drag_rate": k [1/s],
    /// "vertical_disturbance": d_z [m/s²], "vertical_disturbance_std": σz,
    /// "hover_thrust" [N], "attitude_delay": how much
    /// later than its model the attitude loop acts [s], "updates": n}.
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(e) = self.inner.estimates() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("disturbance", (e.disturbance[0], e.disturbance[1]))?;
        d.set_item(
            "disturbance_std",
            (e.disturbance_std[0], e.disturbance_std[1]),
        )?;
        d.set_item("drag_rate", e.drag_rate)?;
        d.set_item("vertical_disturbance", e.vertical_disturbance)?;
        d.set_item("vertical_disturbance_std", e.vertical_disturbance_std)?;
        d.set_item("hover_thrust", e.hover_thrust)?;
        d.set_item("attitude_delay", e.attitude_delay)?;
        d.set_item("updates", e.updates)?;
        Ok(Some(d))
    }

    /// Losses in use: {"x+": {"dt": [c0, cv], "dx": [...], "dv": [...]}, "x-": ..., "y+", "y-"}
    /// (each `c0 + cv·v_i`). With OnlineTransition these are the current RLS estimates.
    fn transition_losses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for axis in core_::AxisId::ALL {
            let losses = self.inner.transition_losses()[axis];
            for (sign, l) in [("+", losses.positive), ("-", losses.negative)] {
                let d = PyDict::new(py);
                d.set_item("dt", l.dt)?;
                d.set_item("dx", l.dx)?;
                d.set_item("dv", l.dv)?;
                out.set_item(format!("{}{sign}", axis_name(axis)), d)?;
            }
        }
        Ok(out)
    }
}

/// The core's default controller settings (what `Controller`'s `None` keywords mean).
#[pyfunction]
pub fn default_config<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let d = core_::ControllerConfig::<f64>::default();
    let out = PyDict::new(py);
    out.set_item("dt", d.dt)?;
    out.set_item("tolerance", d.solver.tolerance)?;
    out.set_item("max_iterations", d.solver.max_iterations)?;
    out.set_item("axis_hysteresis", d.axis_hysteresis)?;
    out.set_item("capture_radius", d.capture_radius)?;
    out.set_item("overspeed_brake", d.overspeed_brake)?;
    out.set_item("arrival_margin", d.arrival_margin)?;
    out.set_item("brake_reserve", d.brake_reserve)?;
    out.set_item("hold_gains", (d.hold.kp, d.hold.kd, d.hold.ki))?;
    out.set_item("altitude_gains", (d.altitude_kp, d.altitude_kd))?;
    out.set_item("altitude_ki", d.altitude_ki)?;
    out.set_item("max_thrust", d.max_thrust)?;
    out.set_item(
        "root_finder",
        match d.solver.method {
            core_::Method::Newton => "newton",
            core_::Method::Illinois => "illinois",
            core_::Method::Bisection => "bisection",
        },
    )?;
    out.set_item("latency", d.latency)?;
    out.set_item("estimation", d.estimator.enabled)?;
    out.set_item("plan_vertical", d.plan_vertical)?;
    out.set_item("plan_climbs", d.plan_climbs)?;
    out.set_item("velocity_noise", d.estimator.velocity_noise)?;
    Ok(out)
}
