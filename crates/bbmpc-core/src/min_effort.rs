//! Minimum-effort angle of the non-critical axis (paper §2.2, §3.2.2).
//!
//! The non-critical axis flies one constant tilt chosen so that its target is reached at
//! the critical axis' ETA. Position after `T` is linear in the acceleration,
//! `x(T) = v0·φ1(T) + a·φ2(T)` (see [`crate::prediction`]), so the paper's second bisection
//! has a closed form: `a = (e − v0·φ1(T)) / φ2(T)`.

use crate::error::{finite, Error, Result};
use crate::plan::{check, AxisModel, AxisProblem};
use crate::prediction::{phi1, phi2, propagate, AxisState};
use crate::solver::{Bracket, Root, Solver};
use crate::{c, max, min, Real};

/// The constant acceleration command [m/s²] (clamped to ±`accel_max`) that covers
/// `problem.error` [m] in exactly `eta` [s] from `problem.velocity` [m/s] under the model's
/// disturbance (the paper's constant angle; the target speed and hint are not used:
/// position only).
///
/// ```
/// use bbmpc_core::{min_effort_accel, propagate, AxisModel, AxisProblem, AxisState};
/// let model = AxisModel::new(10.0_f64, 1.3);
/// let a = min_effort_accel(&AxisProblem::new(1.0, 0.0, 0.0), 1.5, &model).unwrap();
/// let s = propagate(AxisState::new(0.0, 0.0), a, 1.3, 1.5);
/// assert!((s.position - 1.0).abs() < 1e-12);
/// ```
pub fn min_effort_accel<T: Real>(
    problem: &AxisProblem<T>,
    eta: T,
    model: &AxisModel<T>,
) -> Result<T> {
    let x = check(problem, model)?;
    let (k, accel_max) = (x.k, x.accel_max);
    let t = eta_floor(eta)?;
    let a = (x.error - x.velocity * phi1(k, t)) / phi2(k, t) - x.disturbance;
    finite("min_effort", a).map(|a| a.clamp(-accel_max, accel_max))
}

/// An ETA of (almost) zero would demand infinite acceleration; a millisecond floor keeps
/// the division finite and the result saturates anyway. Beyond 1e6 s (11 days) φ2 would
/// overflow; the effort is ~0 there anyway, so the ETA is capped.
fn eta_floor<T: Real>(eta: T) -> Result<T> {
    let eta = finite("eta", eta)?;
    if eta < T::zero() {
        return Err(Error::OutOfRange {
            field: "eta",
            expected: "eta >= 0 s",
        });
    }
    Ok(max(eta, c(1e-3)).min(c(1e6)))
}

/// A minimum-effort two-segment profile for the non-critical axis (see [`min_effort_profile`]).
/// The commands are `bias + accel` for `switch_time`, then `bias − accel`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffortProfile<T> {
    /// Signed net acceleration of the first segment [m/s²]; the second segment is its negative.
    pub accel: T,
    /// The command that cancels the disturbance [m/s²] (−d; 0 without one).
    pub bias: T,
    /// Duration of the first segment [s], in `[0, eta]`.
    pub switch_time: T,
    /// True if |accel| had to be clamped to the limit (the axis cannot make the ETA).
    pub saturated: bool,
    /// Solver iterations.
    pub iterations: u32,
}

/// Beyond the paper: the smallest-amplitude profile that reaches both `problem.error` [m]
/// *and* the speed `problem.target_speed` toward the target at `eta` [s]. Under a disturbance
/// `d` the effort is counted from the command that cancels it: `−d ± accel`, with |accel|
/// bounded by what the tilt leaves, `accel_max − |d|`. The paper's
/// constant angle matches only the position, so the non-critical axis arrives moving and
/// overshoots once the critical axis has stopped. With a fixed arrival time, the minimum-peak
/// control of this second-order system is itself a bang-bang `+α` then `−α`; the end state is
/// linear in α for a given switch, so eliminating α leaves one equation in the switch time,
/// `g(t_s) = 0`, with `g(0) = −g(T)`: a bracket always exists and one root search solves it.
/// `problem.hint` is an expected switch time [s] (the previous tick's minus one tick).
///
/// ```
/// use bbmpc_core::{min_effort_profile, propagate, AxisModel, AxisProblem, AxisState, Solver};
/// let model = AxisModel::new(10.0_f64, 1.33);
/// let p = min_effort_profile(&AxisProblem::new(3.0, 0.0, 0.0), 1.9, &model,
///     &Solver::new(1e-10, 100)).unwrap();
/// let s1 = propagate(AxisState::new(0.0, 0.0), p.accel, 1.33, p.switch_time);
/// let s2 = propagate(s1, -p.accel, 1.33, 1.9 - p.switch_time);
/// assert!((s2.position - 3.0).abs() < 1e-8 && s2.velocity.abs() < 1e-8);
/// ```
pub fn min_effort_profile<T: Real>(
    problem: &AxisProblem<T>,
    eta: T,
    model: &AxisModel<T>,
    solver: &Solver<T>,
) -> Result<EffortProfile<T>> {
    let x = check(problem, model)?;
    let (k, accel_max) = (x.k, x.accel_max);
    let t = eta_floor(eta)?;
    // Signed end velocity (an exact zero for a stop, whatever the direction).
    let vt = if x.target_speed > T::zero() {
        x.target_speed * x.error.signum()
    } else {
        T::zero()
    };
    // Where the axis drifts with the disturbance cancelled.
    let free = propagate(AxisState::new(T::zero(), x.velocity), T::zero(), k, t);
    let (dx, dv) = (x.error - free.position, vt - free.velocity);
    // End state per unit α for a switch after `ts`.
    let unit = |ts: T| {
        let s1 = propagate(AxisState::new(T::zero(), T::zero()), T::one(), k, ts);
        propagate(s1, -T::one(), k, t - ts)
    };
    let g = |ts: T| {
        let u = unit(ts);
        dx * u.velocity - dv * u.position
    };
    let tol = solver.with_tolerance(solver.tolerance.min(t * c(1e-3)));
    let r = match warm_switch(g, problem.hint, t, solver, &tol)? {
        Some(r) => r,
        None => tol.solve(g, Bracket::evaluate(g, T::zero(), t)?)?,
    };
    let u = unit(r.x);
    // Divide by the better-conditioned of the two equations (their units differ by 1/T).
    let alpha = if u.position.abs() >= u.velocity.abs() * t * c(0.25) {
        dx / u.position
    } else {
        dv / u.velocity
    };
    let alpha = if alpha.is_finite() { alpha } else { T::zero() };
    let room = accel_max - x.disturbance.abs();
    Ok(EffortProfile {
        accel: alpha.clamp(-room, room),
        bias: -x.disturbance,
        switch_time: r.x,
        saturated: alpha.abs() > room,
        iterations: r.iterations,
    })
}

/// The switch from a narrow bracket around `hint`, if it brackets one.
fn warm_switch<T: Real, F: FnMut(T) -> T>(
    mut g: F,
    hint: Option<T>,
    t: T,
    solver: &Solver<T>,
    tol: &Solver<T>,
) -> Result<Option<Root<T>>> {
    let Some(h) = hint.filter(|h| h.is_finite() && *h > T::zero() && *h < t) else {
        return Ok(None);
    };
    let w = max(solver.tolerance * c(4.0), c(1e-3));
    let (a0, b0) = (max(h - w, T::zero()), min(h + w, t));
    let (fa, fb) = (g(a0), g(b0));
    if (fa > T::zero()) != (fb > T::zero()) || fa == T::zero() || fb == T::zero() {
        let r = tol.solve(g, Bracket::new(a0, fa, b0, fb)?)?;
        return Ok(Some(Root {
            iterations: r.iterations + 2,
            ..r
        }));
    }
    Ok(None)
}

/// A non-critical profile that flips together with the critical axis (see
/// [`synchronised_profile`]): the command `first` until the switch, then `second` [m/s²].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyncedProfile<T> {
    /// Command before the switch [m/s²] (within ±`accel_max`).
    pub first: T,
    /// Command after the switch [m/s²] (within ±`accel_max`).
    pub second: T,
    /// True if either command had to be clamped to the limit.
    pub saturated: bool,
}

/// Beyond the paper: the non-critical profile that switches at the critical axis' switch
/// `switch_time` [s] and arrives with the target speed (0: at rest) at `problem.error` [m] at
/// `eta` [s]. The tilt vector then flips once, as one rotation, instead of in two rotations
/// of the two axes at different times: an SO(3) attitude loop turns a one-axis flip made
/// while the other axis is tilted through a yaw-heavy rotation (RotorPy: the roll rises from
/// 20° to 32° during a pitch flip), while a flip of both axes at once turns about a level axis.
/// For a given switch the end state is linear in the two commands, so they come from one 2×2
/// solve (no search). From rest and without a disturbance the two commands are the critical
/// axis' ±a scaled by the ratio of the errors: the move is a straight line.
/// `None` when the switch is (almost) now or at the arrival: the system is singular there and
/// [`min_effort_profile`] applies.
///
/// ```
/// use bbmpc_core::{propagate, synchronised_profile, AxisModel, AxisProblem, AxisState};
/// let model = AxisModel::new(10.0_f64, 1.33);
/// let p = synchronised_profile(&AxisProblem::new(2.0, 0.0, 0.0), 1.1, 1.9, &model)
///     .unwrap()
///     .unwrap();
/// let s1 = propagate(AxisState::new(0.0, 0.0), p.first, 1.33, 1.1);
/// let s2 = propagate(s1, p.second, 1.33, 0.8);
/// assert!((s2.position - 2.0).abs() < 1e-9 && s2.velocity.abs() < 1e-9);
/// ```
pub fn synchronised_profile<T: Real>(
    problem: &AxisProblem<T>,
    switch_time: T,
    eta: T,
    model: &AxisModel<T>,
) -> Result<Option<SyncedProfile<T>>> {
    let x = check(problem, model)?;
    let (k, accel_max) = (x.k, x.accel_max);
    let t = eta_floor(eta)?;
    let ts = finite("switch_time", switch_time)?;
    // Within a millisecond of either end one command has no time to act.
    let edge: T = c(1e-3);
    if !(ts > edge && ts < t - edge) {
        return Ok(None);
    }
    let vt = if x.target_speed > T::zero() {
        x.target_speed * x.error.signum()
    } else {
        T::zero()
    };
    let zero = AxisState::new(T::zero(), T::zero());
    let free = propagate(AxisState::new(T::zero(), x.velocity), T::zero(), k, t);
    let (dx, dv) = (x.error - free.position, vt - free.velocity);
    // End state per unit net acceleration before and after the switch.
    let u1 = propagate(propagate(zero, T::one(), k, ts), T::zero(), k, t - ts);
    let u2 = propagate(zero, T::one(), k, t - ts);
    let det = u1.position * u2.velocity - u2.position * u1.velocity;
    let n1 = (dx * u2.velocity - u2.position * dv) / det;
    let n2 = (u1.position * dv - u1.velocity * dx) / det;
    if !(n1.is_finite() && n2.is_finite()) {
        return Ok(None);
    }
    let (first, second) = (n1 - x.disturbance, n2 - x.disturbance);
    Ok(Some(SyncedProfile {
        first: first.clamp(-accel_max, accel_max),
        second: second.clamp(-accel_max, accel_max),
        saturated: first.abs() > accel_max || second.abs() > accel_max,
    }))
}
