//! The native simulator: `Pid` (the PID baseline) and `_fly`, the flight loop behind
//! `bbmpc.sim.Simulator.fly`. A `Controller` or `Pid` flies with no Python per tick and the
//! GIL released; any other object with `update`/`reset` is called back every tick.

use crate::controller::Controller;
use crate::errors::{err, vec3};
use crate::vehicle::Vehicle;
use bbmpc_sim as sim;
use numpy::ndarray::{Array1, Array2};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The cascaded PID baseline, native (see `bbmpc.pid.PidController`, which wraps it).
#[pyclass(module = "bbmpc._bbmpc")]
pub struct Pid {
    pub inner: sim::Pid,
}

#[pymethods]
impl Pid {
    #[new]
    #[pyo3(signature = (vehicle, *, kp_pos, kp_vel, ki_vel, max_speed, kp_z, kd_z, ki_z, dt))]
    #[allow(clippy::too_many_arguments)] // one keyword per gain, as in PidGains
    fn new(
        vehicle: &Vehicle,
        #[pyo3(from_py_with = crate::errors::real)] kp_pos: f64,
        #[pyo3(from_py_with = crate::errors::real)] kp_vel: f64,
        #[pyo3(from_py_with = crate::errors::real)] ki_vel: f64,
        #[pyo3(from_py_with = crate::errors::real)] max_speed: f64,
        #[pyo3(from_py_with = crate::errors::real)] kp_z: f64,
        #[pyo3(from_py_with = crate::errors::real)] kd_z: f64,
        #[pyo3(from_py_with = crate::errors::real)] ki_z: f64,
        #[pyo3(from_py_with = crate::errors::real)] dt: f64,
    ) -> PyResult<Self> {
        let gains = sim::PidGains {
            kp_pos,
            kp_vel,
            ki_vel,
            max_speed,
            kp_z,
            kd_z,
            ki_z,
        };
        let inner = sim::Pid::new(vehicle.inner, gains, dt).map_err(|e| err(e.to_string()))?;
        Ok(Pid { inner })
    }

    /// One tick: (pitch, roll, thrust) [rad, rad, N].
    #[pyo3(signature = (position, velocity, target, target_speed=0.0, yaw=0.0))]
    fn update(
        &mut self,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::errors::real)] target_speed: f64,
        #[pyo3(from_py_with = crate::errors::real)] yaw: f64,
    ) -> PyResult<(f64, f64, f64)> {
        let (p, v, t) = (
            vec3("position", position)?,
            vec3("velocity", velocity)?,
            vec3("target", target)?,
        );
        let c = self
            .inner
            .update(p, v, t, target_speed, yaw)
            .map_err(|e| err(e.to_string()))?;
        Ok((c.pitch, c.roll, c.thrust))
    }

    /// Forget the integrators.
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
}

/// A Python controller, called back every tick; its first exception is kept to re-raise.
struct PyController<'a, 'py> {
    obj: &'a Bound<'py, PyAny>,
    error: Option<PyErr>,
}

impl PyController<'_, '_> {
    fn call(
        &self,
        p: [f64; 3],
        v: [f64; 3],
        t: [f64; 3],
        s: f64,
        yaw: f64,
    ) -> PyResult<sim::Output> {
        let py = self.obj.py();
        let out = self.obj.call_method1(
            "update",
            (
                PyList::new(py, p)?,
                PyList::new(py, v)?,
                (t[0], t[1], t[2]),
                s,
                yaw,
            ),
        )?;
        let f = |name: &str| -> PyResult<f64> { out.getattr(name)?.extract::<f64>() };
        let eta = match out.getattr_opt("eta")? {
            Some(e) if !e.is_none() => e.extract::<f64>()?,
            _ => f64::NAN,
        };
        let phase = match out.getattr_opt("phase")? {
            Some(p) => match p.extract::<String>().as_deref() {
                Ok("accelerate") => 0,
                Ok("brake") => 1,
                Ok("hold") => 2,
                _ => -1,
            },
            None => -1,
        };
        Ok(sim::Output {
            pitch: f("pitch")?,
            roll: f("roll")?,
            thrust: f("thrust")?,
            eta,
            phase,
        })
    }
}

impl sim::PositionController for PyController<'_, '_> {
    fn update(
        &mut self,
        p: [f64; 3],
        v: [f64; 3],
        _attitude: [f64; 2],
        t: [f64; 3],
        s: f64,
        yaw: f64,
    ) -> Result<sim::Output, sim::SimError> {
        // Python controllers keep the documented five-argument `update`.
        self.call(p, v, t, s, yaw).map_err(|e| {
            let msg = e.to_string();
            self.error.get_or_insert(e);
            sim::SimError::External(msg)
        })
    }

    fn reset(&mut self) {
        if let Err(e) = self.obj.call_method0("reset") {
            self.error.get_or_insert(e);
        }
    }
}

fn field(d: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    d.get_item(key)?
        .ok_or_else(|| err(format!("plant: missing {key}")))?
        .extract::<f64>()
        .map_err(|_| err(format!("plant: {key} must be a float")))
}

fn count(d: &Bound<'_, PyDict>, key: &str) -> PyResult<usize> {
    d.get_item(key)?
        .ok_or_else(|| err(format!("plant: missing {key}")))?
        .extract::<usize>()
        .map_err(|_| err(format!("plant: {key} must be a count")))
}

fn plant_config(d: &Bound<'_, PyDict>) -> PyResult<sim::PlantConfig> {
    let wind = d
        .get_item("wind")?
        .ok_or_else(|| err("plant: missing wind"))?;
    Ok(sim::PlantConfig {
        physics_dt: field(d, "physics_dt")?,
        substeps: count(d, "substeps")?,
        mass: field(d, "mass")?,
        drag: field(d, "drag")?,
        g: field(d, "g")?,
        max_thrust: field(d, "max_thrust")?,
        thrust_time_constant: match d.get_item("thrust_time_constant")? {
            Some(v) => v
                .extract::<f64>()
                .map_err(|_| err("plant: thrust_time_constant must be a number"))?,
            None => 0.0,
        },
        attitude_time_constant: field(d, "attitude_time_constant")?,
        attitude_rate_limit: field(d, "attitude_rate_limit")?,
        attitude_natural_frequency: field(d, "attitude_natural_frequency")?,
        attitude_damping: field(d, "attitude_damping")?,
        attitude_coupled: d
            .get_item("attitude_coupled")?
            .map(|v| v.extract::<bool>())
            .transpose()
            .map_err(|_| err("plant: attitude_coupled must be a bool"))?
            .unwrap_or(false),
        latency_steps: count(d, "latency_steps")?,
        wind: vec3("wind", &wind)?,
        gust_amplitude: field(d, "gust_amplitude")?,
        gust_frequency: field(d, "gust_frequency")?,
        gust_direction: field(d, "gust_direction")?,
        gust_phase: field(d, "gust_phase")?,
    })
}

fn rows3<'py>(py: Python<'py>, v: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len() / 3;
    let a = Array2::from_shape_vec((n, 3), v).map_err(|e| err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}

fn ints<'py, T: Into<i64> + Copy>(py: Python<'py>, v: &[T]) -> Bound<'py, PyArray1<i64>> {
    PyArray1::from_owned_array(py, Array1::from_iter(v.iter().map(|&x| x.into())))
}

/// Flies one flight natively; returns the record's arrays as a dict. Private: called by
/// `bbmpc.sim.Simulator.fly`, which validates and resolves its `SimConfig` into `plant`.
#[pyfunction]
#[pyo3(signature = (plant, start, waypoints, threshold, controller, ticks, control_rate, yaw,
    initial_velocity, noise_std, noise_seed, race=None))]
#[allow(clippy::too_many_arguments)] // the flight's parts, passed once by Simulator.fly
pub fn _fly<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyDict>,
    start: &Bound<'py, PyAny>,
    waypoints: Vec<(f64, f64, f64, f64)>,
    #[pyo3(from_py_with = crate::errors::real)] threshold: f64,
    controller: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::errors::size)] ticks: usize,
    #[pyo3(from_py_with = crate::errors::real)] control_rate: f64,
    #[pyo3(from_py_with = crate::errors::real)] yaw: f64,
    initial_velocity: &Bound<'py, PyAny>,
    noise_std: (f64, f64),
    noise_seed: u64,
    race: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let race = race.map(race_spec).transpose()?;
    let cfg = plant_config(plant)?;
    let wps = waypoints
        .into_iter()
        .map(|(x, y, z, speed)| sim::Waypoint {
            position: [x, y, z],
            speed,
        })
        .collect();
    let maneuver = sim::Maneuver::new(vec3("start", start)?, wps, threshold)
        .map_err(|e| err(e.to_string()))?;
    let spec = sim::FlightSpec {
        ticks,
        control_rate,
        yaw,
        initial_velocity: vec3("initial_velocity", initial_velocity)?,
        noise_std: [noise_std.0, noise_std.1],
        noise_seed,
    };
    let (result, switch_ticks, speeds) = if let Ok(c) = controller.cast::<Controller>() {
        // Fly a copy without the GIL, then keep its state (as a Python loop would).
        let mut inner = c.borrow().inner.clone();
        let out = py.detach(|| fly_native(&cfg, &maneuver, &mut inner, &spec, race));
        c.borrow_mut().inner = inner;
        out
    } else if let Ok(p) = controller.cast::<Pid>() {
        let mut inner = p.borrow().inner.clone();
        let out = py.detach(|| fly_native(&cfg, &maneuver, &mut inner, &spec, race));
        p.borrow_mut().inner = inner;
        out
    } else {
        if race.is_some() {
            return Err(err(
                "race: the native gate runner flies a Controller or a Pid",
            ));
        }
        let mut pc = PyController {
            obj: controller,
            error: None,
        };
        let r = sim::fly(&cfg, &maneuver, &mut pc, &spec);
        if let Some(e) = pc.error {
            return Err(e);
        }
        (r, Vec::new(), Vec::new())
    };
    let rec = result.map_err(|e| err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("position", rows3(py, rec.position)?)?;
    d.set_item("velocity", rows3(py, rec.velocity)?)?;
    d.set_item("attitude", rows3(py, rec.attitude)?)?;
    d.set_item("command", rows3(py, rec.command)?)?;
    d.set_item("target", rows3(py, rec.target)?)?;
    d.set_item("eta", PyArray1::from_vec(py, rec.eta))?;
    d.set_item("phase", ints(py, &rec.phase))?;
    d.set_item("waypoint", ints(py, &rec.waypoint))?;
    d.set_item("lap_switches", rec.switches)?;
    d.set_item("gate_switch_ticks", switch_ticks)?;
    d.set_item("gate_speeds", PyArray1::from_vec(py, speeds))?;
    Ok(d)
}

/// Flies `controller` natively, through the gates of `race` if given; with the runner's
/// switch ticks and commanded speeds (empty without a race).
fn fly_native<C: sim::RaceController>(
    cfg: &sim::PlantConfig,
    maneuver: &sim::Maneuver,
    controller: &mut C,
    spec: &sim::FlightSpec,
    race: Option<sim::RaceSpec>,
) -> (Result<sim::Record, sim::SimError>, Vec<usize>, Vec<f64>) {
    let Some(race) = race else {
        return (
            sim::fly(cfg, maneuver, controller, spec),
            Vec::new(),
            Vec::new(),
        );
    };
    match sim::GateRunner::new(controller, race) {
        Ok(mut runner) => {
            let rec = sim::fly(cfg, maneuver, &mut runner, spec);
            (rec, runner.switch_ticks, runner.speeds)
        }
        Err(e) => (Err(e), Vec::new(), Vec::new()),
    }
}

/// The race of `bbmpc.race.GateRunner.native_race()`: {"gates": [(position, normal, radius,
/// aim)], "sequence": [int], "run_out": (x, y, z), "speed": "lookahead" or m/s,
/// "next_speed", "inside", "switch_distance": m or None, "turn_share": share or None (absent:
/// None), "crossing_window"}.
fn race_spec(d: &Bound<'_, PyDict>) -> PyResult<sim::RaceSpec> {
    type GateTuple = ([f64; 3], [f64; 3], f64, [f64; 3]);
    let item = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(key)?
            .ok_or_else(|| err(format!("race: missing {key}")))
    };
    let gates: Vec<GateTuple> = item("gates")?
        .extract()
        .map_err(|_| err("race: gates must be (position, normal, radius, aim) tuples"))?;
    let sequence: Vec<usize> = item("sequence")?
        .extract()
        .map_err(|_| err("race: sequence must be gate indices"))?;
    let speed = item("speed")?;
    let speed = if speed.extract::<String>().is_ok_and(|s| s == "lookahead") {
        sim::GateSpeed::Lookahead {
            next_speed: crate::errors::real(&item("next_speed")?)?,
            inside: crate::errors::real(&item("inside")?)?,
        }
    } else {
        sim::GateSpeed::Fixed(crate::errors::real(&speed)?)
    };
    let switch = item("switch_distance")?;
    let spec = sim::RaceSpec {
        gates: gates
            .into_iter()
            .map(|(position, normal, radius, aim)| sim::RaceGate {
                position,
                normal,
                radius,
                aim,
            })
            .collect(),
        sequence,
        run_out: vec3("run_out", &item("run_out")?)?,
        speed,
        switch_distance: crate::errors::real_or_none(&switch)?,
        turn_share: match d.get_item("turn_share")? {
            Some(v) => crate::errors::real_or_none(&v)?,
            None => None,
        },
        crossing_window: crate::errors::real(&item("crossing_window")?)?,
    };
    spec.validate().map_err(|e| err(format!("race: {e}")))?;
    Ok(spec)
}

/// The first `n` standard normals of the simulator's noise generator for `seed` (what a
/// flight with that `noise_seed` draws: 3 position then 3 velocity normals a tick). Private:
/// for the test oracle.
#[pyfunction]
pub fn _normals(py: Python<'_>, seed: u64, n: usize) -> PyResult<Bound<'_, PyArray1<f64>>> {
    if n > 100_000_000 {
        return Err(err(format!("n must be at most 1e8, got {n}")));
    }
    Ok(PyArray1::from_vec(py, sim::normals(seed, n)))
}

/// Private: the campaign's stop bound (`bbmpc_sim::StopBound`; see
/// `bbmpc.experiments.campaign.rest_overshoot_bound`, which prepares the arguments).
/// `queued`: (N, 2) commands still in the latency pipeline, oldest first, NaN rows for none.
#[pyfunction]
#[pyo3(signature = (*, dt, g, drag_rate, lag, max_step, approach, along, velocity, attitude,
    brake, queued, gust, time, max_ticks))]
#[allow(clippy::too_many_arguments)] // one keyword per part of the stop, passed once
pub fn _rest_overshoot_bound(
    py: Python<'_>,
    dt: f64,
    g: f64,
    drag_rate: f64,
    lag: f64,
    max_step: f64,
    approach: (f64, f64),
    along: f64,
    velocity: (f64, f64),
    attitude: (f64, f64),
    brake: (f64, f64),
    queued: numpy::PyReadonlyArray2<'_, f64>,
    gust: (f64, f64, (f64, f64), f64),
    time: f64,
    max_ticks: usize,
) -> PyResult<f64> {
    let q = queued.as_array();
    if q.ncols() != 2 && q.nrows() > 0 {
        return Err(err(format!("queued must be (N, 2), got {:?}", q.shape())));
    }
    let finite = [dt, g, drag_rate, lag, along, time]
        .iter()
        .all(|x| x.is_finite());
    if !finite || dt <= 0.0 || max_step.is_nan() || max_step <= 0.0 || max_ticks > 10_000_000 {
        return Err(err(
            "stop bound: finite dt > 0, g, drag, lag, position and time; max_step > 0; max_ticks <= 1e7",
        ));
    }
    let bound = sim::StopBound {
        dt,
        g,
        drag_rate,
        lag,
        max_step,
        approach: [approach.0, approach.1],
        along,
        velocity: [velocity.0, velocity.1],
        attitude: [attitude.0, attitude.1],
        brake: [brake.0, brake.1],
        queued: q.rows().into_iter().map(|r| [r[0], r[1]]).collect(),
        gust: (gust.0, gust.1, [gust.2 .0, gust.2 .1], gust.3),
        time,
        max_ticks,
    };
    Ok(py.detach(|| bound.overshoot()))
}

/// `_campaign_summary`'s tuple (see there).
type SummaryRow = (f64, f64, f64, f64, bool, f64, i64, f64, f64);

/// The campaign row's figures of one record in one native pass (`bbmpc_sim::summarise`;
/// called by `bbmpc.experiments.campaign.fly`): (arrival, last-window max, final error, max
/// tilt, all commands finite, overshoot, rest tick or −1, rest overshoot, settle time).
#[pyfunction]
#[pyo3(signature = (*, time, position, command, waypoint, start, target, rest_waypoint,
    arrival_radius, settle_radius, window))]
#[allow(clippy::too_many_arguments)] // one keyword per part of the record and the move
pub fn _campaign_summary(
    time: numpy::PyReadonlyArray1<'_, f64>,
    position: numpy::PyReadonlyArray2<'_, f64>,
    command: numpy::PyReadonlyArray2<'_, f64>,
    waypoint: numpy::PyReadonlyArray1<'_, i64>,
    start: [f64; 3],
    target: [f64; 3],
    rest_waypoint: i64,
    arrival_radius: f64,
    settle_radius: f64,
    window: f64,
) -> PyResult<SummaryRow> {
    fn contiguous<'a>(name: &str, s: Option<&'a [f64]>) -> PyResult<&'a [f64]> {
        s.ok_or_else(|| err(format!("{name} must be a C-contiguous float64 array")))
    }
    let rec = sim::RecordView {
        time: contiguous("time", time.as_slice().ok())?,
        position: contiguous("position", position.as_slice().ok())?,
        command: contiguous("command", command.as_slice().ok())?,
        waypoint: waypoint
            .as_slice()
            .map_err(|_| err("waypoint must be a C-contiguous int64 array"))?,
    };
    let spec = sim::SummarySpec {
        start,
        target,
        rest_waypoint,
        arrival_radius,
        settle_radius,
        window,
    };
    let s = sim::summarise(&rec, &spec).ok_or_else(|| {
        err("summary: time (N,), position and command (N, 3) and waypoint (N,), N >= 1")
    })?;
    let rest = s
        .rest_tick
        .map_or(-1, |i| i64::try_from(i).unwrap_or(i64::MAX));
    Ok((
        s.arrival,
        s.last_window_max,
        s.final_error,
        s.max_tilt,
        s.finite,
        s.overshoot,
        rest,
        s.rest_overshoot,
        s.settle_time,
    ))
}

/// The record's (time, command) as the native laws take them: `time` (N,), `command` (N, 2).
fn tilt_record(
    time: &numpy::PyReadonlyArray1<'_, f64>,
    command: &numpy::PyReadonlyArray2<'_, f64>,
) -> PyResult<(Vec<f64>, Vec<[f64; 2]>)> {
    let (t, c) = (time.as_array(), command.as_array());
    if c.ncols() != 2 || c.nrows() != t.len() {
        return Err(err(format!(
            "command must be (N, 2) for N = {} samples, got {:?}",
            t.len(),
            c.shape()
        )));
    }
    let rows = c.rows().into_iter().map(|r| [r[0], r[1]]).collect();
    Ok((t.to_vec(), rows))
}

fn rows2<'py>(py: Python<'py>, v: Vec<[f64; 2]>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len();
    let flat: Vec<f64> = v.into_iter().flatten().collect();
    let a = Array2::from_shape_vec((n, 2), flat).map_err(|e| err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}

/// Private: the second-order loop law of `bbmpc.identification.simulate_tilt` over a record
/// (`bbmpc_sim::tilt_response::second_order`; `command` already delayed).
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the law's parameters, as the fit varies them
pub fn _tilt_second_order<'py>(
    py: Python<'py>,
    time: numpy::PyReadonlyArray1<'py, f64>,
    command: numpy::PyReadonlyArray2<'py, f64>,
    start: (f64, f64),
    natural_frequency: f64,
    damping: f64,
    max_rate: f64,
    gain: f64,
    coupled: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (t, c) = tilt_record(&time, &command)?;
    let out = py.detach(|| {
        sim::tilt_response::second_order(
            &t,
            &c,
            [start.0, start.1],
            natural_frequency,
            damping,
            max_rate,
            gain,
            coupled,
        )
    });
    rows2(py, out)
}

/// Private: the first-order loop law of `bbmpc.identification.simulate_first_order` over a
/// record (`bbmpc_sim::tilt_response::first_order`).
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the law's parameters, as the fit varies them
pub fn _tilt_first_order<'py>(
    py: Python<'py>,
    time: numpy::PyReadonlyArray1<'py, f64>,
    command: numpy::PyReadonlyArray2<'py, f64>,
    start: (f64, f64),
    time_constant: f64,
    max_rate: f64,
    gain: f64,
    coupled: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (t, c) = tilt_record(&time, &command)?;
    let out = py.detach(|| {
        sim::tilt_response::first_order(
            &t,
            &c,
            [start.0, start.1],
            time_constant,
            max_rate,
            gain,
            coupled,
        )
    });
    rows2(py, out)
}
