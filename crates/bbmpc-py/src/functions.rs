//! Free functions: prediction, the axis plan, the minimum-effort tilt, and a private timing
//! helper for the benchmarks.

use crate::controller::{method, status_name, Controller};
use crate::errors::{axis, core, err, vec3};
use crate::transition;
use crate::vehicle::Vehicle;
use bbmpc_core as core_;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// The critical-axis plan of Algorithm 1.
#[pyclass(module = "bbmpc._bbmpc", frozen, get_all)]
pub struct AxisPlan {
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

/// Closed-form prediction (Eq. 4, or Eq. 5 when `pitch` is given and `tilt` is a roll).
/// `t` is a float or a 1-D array of times [s] ≥ 0; returns (position, velocity) likewise.
#[pyfunction]
#[pyo3(signature = (p0, v0, tilt, t, vehicle, *, pitch=None))]
pub fn predict<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::errors::real)] p0: f64,
    #[pyo3(from_py_with = crate::errors::real)] v0: f64,
    #[pyo3(from_py_with = crate::errors::real)] tilt: f64,
    t: &Bound<'py, PyAny>,
    vehicle: &Vehicle,
    #[pyo3(from_py_with = crate::errors::real_or_none)] pitch: Option<f64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let veh = &vehicle.inner;
    let accel = match pitch {
        None => veh.pitch_accel(tilt),
        Some(th) => veh.roll_accel(tilt, th),
    };
    if !(tilt.is_finite() && pitch.is_none_or(f64::is_finite)) {
        return Err(err("tilt/pitch: value is NaN or infinite"));
    }
    let start = core_::AxisState::new(p0, v0);
    let run = |ti: f64| core(core_::predict(start, accel, veh.drag_rate(), ti));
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
        .map_err(|_| err("t: expected a float or a 1-D float64 array"))?;
    let s = run(ti)?;
    Ok((
        s.position.into_pyobject(py)?.into_any(),
        s.velocity.into_pyobject(py)?.into_any(),
    ))
}

/// Algorithm 1 along the pitch axis (or the roll axis with `axis="y"`, at zero pitch), under
/// a constant `disturbance` acceleration along the axis [m/s²].
#[pyfunction]
#[pyo3(signature = (p0, v0, target, target_speed, vehicle, *, axis="x", transition=None, tolerance=1e-6, max_iterations=100, root_finder="newton", disturbance=0.0))]
#[allow(clippy::too_many_arguments)] // one keyword per setting, as Python users expect
pub fn plan_axis(
    #[pyo3(from_py_with = crate::errors::real)] p0: f64,
    #[pyo3(from_py_with = crate::errors::real)] v0: f64,
    #[pyo3(from_py_with = crate::errors::real)] target: f64,
    #[pyo3(from_py_with = crate::errors::real)] target_speed: f64,
    vehicle: &Vehicle,
    axis: &str,
    transition: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::errors::real)] tolerance: f64,
    #[pyo3(from_py_with = crate::errors::count)] max_iterations: u32,
    root_finder: &str,
    #[pyo3(from_py_with = crate::errors::real)] disturbance: f64,
) -> PyResult<AxisPlan> {
    let veh = &vehicle.inner;
    let id = self::axis(axis)?;
    let model = match id {
        core_::AxisId::X => core_::AxisModel::pitch(veh),
        core_::AxisId::Y => core_::AxisModel::roll(veh, 0.0),
    }
    .with_disturbance(disturbance);
    let compensation = transition::from_py(transition)?.0.compile(veh);
    let solver = core_::Solver {
        tolerance,
        max_iterations,
        method: method(root_finder)?,
    };
    if !(p0.is_finite() && target.is_finite()) {
        return Err(err("p0/target: value is NaN or infinite"));
    }
    let problem = core_::AxisProblem::new(target - p0, v0, target_speed);
    let p = core(core_::plan_axis(
        &problem,
        &model,
        compensation.for_axis(id),
        &solver,
    ))?;
    let tilt = match id {
        core_::AxisId::X => veh.max_pitch,
        core_::AxisId::Y => veh.max_roll,
    };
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
pub fn min_effort_tilt(
    #[pyo3(from_py_with = crate::errors::real)] error: f64,
    #[pyo3(from_py_with = crate::errors::real)] velocity: f64,
    #[pyo3(from_py_with = crate::errors::real)] eta: f64,
    vehicle: &Vehicle,
    axis: &str,
    #[pyo3(from_py_with = crate::errors::real)] pitch: f64,
) -> PyResult<f64> {
    let veh = &vehicle.inner;
    let problem = core_::AxisProblem::new(error, velocity, 0.0);
    match self::axis(axis)? {
        core_::AxisId::X => {
            let model = core_::AxisModel::pitch(veh);
            let a = core(core_::min_effort_accel(&problem, eta, &model))?;
            Ok(veh.pitch_for_accel(a))
        }
        core_::AxisId::Y => {
            let model = core_::AxisModel::roll(veh, pitch);
            let a = core(core_::min_effort_accel(&problem, eta, &model))?;
            Ok(veh
                .roll_for_accel(a, pitch)
                .clamp(-veh.max_roll, veh.max_roll))
        }
    }
}

/// Most updates `_bench_update` times in one call (repeat × N).
const MAX_BENCH_UPDATES: usize = 50_000_000;

/// Private (for `benches/side_by_side.py`): times `Controller::update` in Rust over recorded
/// states. For each of `repeat` passes a fresh copy of `controller` replays the `(N, 3)`
/// positions and velocities toward `target`; returns the `(repeat, N)` nanoseconds. With
/// `per_pass` each pass is timed as a whole (no clock read per update, which costs ~0.2 µs on
/// some virtual machines) and the `(repeat, 1)` mean nanoseconds per update are returned.
#[pyfunction]
#[pyo3(signature = (controller, positions, velocities, target, target_speed=0.0, repeat=5, per_pass=false))]
#[allow(clippy::too_many_arguments)]
pub fn _bench_update<'py>(
    py: Python<'py>,
    controller: &Controller,
    positions: PyReadonlyArray2<'py, f64>,
    velocities: PyReadonlyArray2<'py, f64>,
    target: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::errors::real)] target_speed: f64,
    #[pyo3(from_py_with = crate::errors::size)] repeat: usize,
    #[pyo3(from_py_with = crate::errors::flag)] per_pass: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = positions.as_array();
    let v = velocities.as_array();
    if p.ncols() != 3 || v.ncols() != 3 || p.nrows() != v.nrows() {
        return Err(err(format!(
            "positions and velocities must both be (N, 3); got {:?} and {:?}",
            p.shape(),
            v.shape()
        )));
    }
    let t = vec3("target", target)?;
    let n = p.nrows();
    let repeat = repeat.max(1);
    if repeat.saturating_mul(n) > MAX_BENCH_UPDATES {
        return Err(err(format!(
            "repeat × N must be at most {MAX_BENCH_UPDATES}, got {repeat} × {n}"
        )));
    }
    let states: Vec<([f64; 3], [f64; 3])> = p
        .rows()
        .into_iter()
        .zip(v.rows())
        .map(|(pi, vi)| ([pi[0], pi[1], pi[2]], [vi[0], vi[1], vi[2]]))
        .collect();
    let template = controller.inner.clone();
    let cols = if per_pass { 1 } else { n };
    let mut out = vec![0.0; repeat * cols];
    py.detach(|| {
        for row in out.chunks_mut(cols.max(1)) {
            let mut c = template.clone();
            c.reset();
            if per_pass {
                let t0 = std::time::Instant::now();
                for (pi, vi) in &states {
                    std::hint::black_box(c.update(*pi, *vi, t, target_speed, 0.0)).ok();
                }
                row[0] = t0.elapsed().as_nanos() as f64 / n.max(1) as f64;
                continue;
            }
            for (slot, (pi, vi)) in row.iter_mut().zip(&states) {
                let t0 = std::time::Instant::now();
                let cmd = c.update(*pi, *vi, t, target_speed, 0.0);
                let dt = t0.elapsed();
                std::hint::black_box(&cmd);
                *slot = dt.as_nanos() as f64;
            }
        }
    });
    let arr = numpy::ndarray::Array2::from_shape_vec((repeat, cols), out)
        .map_err(|e| err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, arr))
}

/// The closed-form state after `t` [s] of constant `accel` [m/s²] under drag rate
/// `drag_rate` [1/s] (Eq. 4 per axis): `(position, velocity)`. The simulator's translation
/// step, so the plant and the controller share one prediction.
#[pyfunction]
pub fn propagate(
    #[pyo3(from_py_with = crate::errors::real)] position: f64,
    #[pyo3(from_py_with = crate::errors::real)] velocity: f64,
    #[pyo3(from_py_with = crate::errors::real)] accel: f64,
    #[pyo3(from_py_with = crate::errors::real)] drag_rate: f64,
    #[pyo3(from_py_with = crate::errors::real)] t: f64,
) -> PyResult<(f64, f64)> {
    let s = core(core_::predict(
        core_::AxisState::new(position, velocity),
        accel,
        drag_rate,
        t,
    ))?;
    Ok((s.position, s.velocity))
}
