//! The critical-axis plan (paper §3.2.1, Algorithm 1) and the braking-angle
//! re-optimisation (§3.2.2, last paragraph).
//!
//! Everything is solved in a *normalised* frame where the target lies ahead (+) of the
//! vehicle: accelerate at `+A` until the switching time `t_s`, then brake at `−A` until the
//! speed equals the desired target speed `v_d`; `t_s` is chosen so that this happens exactly
//! at the target. The braking stop point is monotone in `t_s` once the vehicle is at least
//! as fast as `v_d`, which makes bisection safe.

use crate::bisection::Solver;
use crate::error::{bounded, finite, positive, Error, Result};
use crate::prediction::{braking_distance, propagate, time_to_speed, AxisState};
use crate::transition::LinearLoss;
use crate::{c, Real};

/// What kind of plan came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PlanStatus {
    /// A proper double step: accelerate, switch, brake, arrive with the desired speed.
    Nominal = 0,
    /// Braking at full tilt right now already passes the target: brake now, expect overshoot.
    BrakeNow = 1,
    /// Even full acceleration arrives slower than the desired speed: never brake.
    SpeedUnreachable = 2,
    /// Already at the target with the desired speed.
    AtTarget = 3,
}

/// The outcome of [`plan_axis`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisPlan<T> {
    /// +1 if the target lies toward +axis, −1 otherwise.
    pub direction: T,
    /// Time from now to command the switch to braking [s]; 0 = brake now.
    pub switch_time: T,
    /// Predicted time of arrival at the target [s].
    pub eta: T,
    /// Signed acceleration of the accelerate phase [m/s²] (braking is its negative).
    pub accel: T,
    /// Which case applied.
    pub status: PlanStatus,
    /// Function evaluations spent (bracket search plus bisection).
    pub iterations: u32,
}

/// Bound on the doublings that search for the upper end of the switching-time bracket.
const MAX_DOUBLINGS: u32 = 48;

/// Plans the bang-bang move along one axis.
///
/// - `error` = target − position [m], `velocity` [m/s] along the axis;
/// - `target_speed` ≥ 0 [m/s]: the desired speed *toward* the target when it is reached
///   (0 stops there; > 0 flies through);
/// - `accel_max` > 0 [m/s²]: the acceleration at full tilt (g·tanθmax for pitch, Eq. 3);
/// - `k` = Cd/m > 0 [1/s];
/// - `loss_positive` / `loss_negative`: transition losses for moves toward +axis / −axis
///   ([`LinearLoss::zero`] for none);
/// - `solver`: the switching-time tolerance and iteration bound.
///
/// ```
/// use bbmpc_core::{plan_axis, propagate, braking_distance, AxisState, Solver, LinearLoss, PlanStatus};
/// let (a, k) = (9.81 * 0.5f64.tan(), 1.3);
/// let solver = Solver::new(1e-9, 100);
/// let zero = LinearLoss::zero();
/// let p = plan_axis(4.5, 0.0, 0.0, a, k, &zero, &zero, &solver).unwrap();
/// assert_eq!(p.status, PlanStatus::Nominal);
/// // Chain the segments: accelerate for t_s, then the braking distance lands on the target.
/// let s = propagate(AxisState::new(0.0, 0.0), a, k, p.switch_time);
/// let stop = s.position + braking_distance(s.velocity, 0.0, a, k).unwrap();
/// assert!((stop - 4.5).abs() < 1e-6);
/// assert!(p.eta > p.switch_time);
/// ```
#[allow(clippy::too_many_arguments)]
pub fn plan_axis<T: Real>(
    error: T,
    velocity: T,
    target_speed: T,
    accel_max: T,
    k: T,
    loss_positive: &LinearLoss<T>,
    loss_negative: &LinearLoss<T>,
    solver: &Solver<T>,
) -> Result<AxisPlan<T>> {
    plan_axis_near(
        error,
        velocity,
        target_speed,
        accel_max,
        k,
        loss_positive,
        loss_negative,
        solver,
        None,
    )
}

/// [`plan_axis`] with a warm start: `hint` is an expected switching time [s] (an MPC passes
/// the previous tick's, minus one tick). A narrow bracket around it is tried first, which
/// usually leaves the root finder one or two steps; otherwise the cold search runs.
#[allow(clippy::too_many_arguments)]
pub fn plan_axis_near<T: Real>(
    error: T,
    velocity: T,
    target_speed: T,
    accel_max: T,
    k: T,
    loss_positive: &LinearLoss<T>,
    loss_negative: &LinearLoss<T>,
    solver: &Solver<T>,
    hint: Option<T>,
) -> Result<AxisPlan<T>> {
    for l in [loss_positive, loss_negative] {
        for x in l.dt.iter().chain(l.dx.iter()).chain(l.dv.iter()) {
            finite("transition loss", *x)?;
        }
    }
    let p = plan_unchecked(
        error,
        velocity,
        target_speed,
        accel_max,
        k,
        loss_positive,
        loss_negative,
        solver,
        hint,
    )?;
    // Extreme inputs (found by fuzzing: 1e101 m/s with 1e178 s losses) can overflow even
    // when every input is finite; the caller gets an error, never an infinite plan.
    if p.switch_time.is_finite()
        && p.eta.is_finite()
        && p.switch_time >= T::zero()
        && p.eta >= T::zero()
    {
        Ok(p)
    } else {
        Err(Error::NonFinite { field: "plan" })
    }
}

#[allow(clippy::too_many_arguments)]
fn plan_unchecked<T: Real>(
    error: T,
    velocity: T,
    target_speed: T,
    accel_max: T,
    k: T,
    loss_positive: &LinearLoss<T>,
    loss_negative: &LinearLoss<T>,
    solver: &Solver<T>,
    hint: Option<T>,
) -> Result<AxisPlan<T>> {
    let error = finite("error", error)?;
    let velocity = finite("velocity", velocity)?;
    let vd = finite("target_speed", target_speed)?;
    if vd < T::zero() {
        return Err(Error::OutOfRange {
            field: "target_speed",
            expected: ">= 0",
        });
    }
    let a = positive("accel_max", accel_max)?;
    let k = positive("drag_rate", k)?;
    if vd * k >= a {
        return Err(Error::TargetSpeedUnreachable);
    }

    let dir = if error > T::zero() || (error == T::zero() && velocity >= T::zero()) {
        T::one()
    } else {
        -T::one()
    };
    let loss = if dir > T::zero() {
        loss_positive
    } else {
        loss_negative
    };
    let d = error.abs();
    let u = velocity * dir;
    let start = AxisState::new(T::zero(), u);
    let plan = |switch_time: T, eta: T, status, iterations| AxisPlan {
        direction: dir,
        switch_time,
        eta,
        accel: a * dir,
        status,
        iterations,
    };

    if d == T::zero() && u == vd {
        return Ok(plan(T::zero(), T::zero(), PlanStatus::AtTarget, 0));
    }

    // Stop-point error if the switch is commanded after `ts` (the searched function).
    let stop_error = |ts: T| -> T {
        let s1 = propagate(start, a, k, ts);
        let l = loss.at(s1.velocity);
        // A rotation slows the vehicle but cannot reverse it: clamp bad loss models there.
        let (xt, vt) = (
            s1.position + l.dx,
            (s1.velocity + l.dv).max(s1.velocity.min(T::zero())),
        );
        match braking_distance(vt, vd, a, k) {
            Some(dist) => xt + dist - d,
            None => xt - d,
        }
    };
    // The same with its derivative in `ts`, for Newton. With v1 the speed at the switch and
    // a1 = a − k·v1 its rate, the loss terms are linear in v1 and the braking distance has
    // dD/dv = v/(a + k·v), so f' = v1 + cvx·a1 + D'(v_T)·(1 + cvv)·a1 — no extra transcendental.
    let stop_error_d = |ts: T| -> (T, T) {
        let s1 = propagate(start, a, k, ts);
        let (v1, a1) = (s1.velocity, a - k * s1.velocity);
        let l = loss.at(v1);
        let floor = v1.min(T::zero());
        let (xt, raw_vt) = (s1.position + l.dx, v1 + l.dv);
        let (vt, dvt) = if raw_vt >= floor {
            (raw_vt, (T::one() + loss.dv[1]) * a1)
        } else {
            (floor, T::zero())
        };
        let dxt = v1 + loss.dx[1] * a1;
        match braking_distance(vt, vd, a, k) {
            Some(dist) => (xt + dist - d, dxt + vt / (a + k * vt) * dvt),
            None => (xt - d, dxt),
        }
    };
    // Arrival time for a switch after `ts`: accelerate, rotate, brake down to v_d.
    let arrival = |ts: T| -> T {
        let s1 = propagate(start, a, k, ts);
        let l = loss.at(s1.velocity);
        ts + l.dt + time_to_speed(s1.velocity + l.dv, vd, -a, k).unwrap_or(T::zero())
    };

    // Below t_lo the vehicle is slower than v_d and cannot be braking yet.
    let t_lo = if u < vd {
        time_to_speed(u, vd, a, k).ok_or(Error::TargetSpeedUnreachable)?
    } else {
        T::zero()
    };
    let f_lo = stop_error(t_lo);
    if f_lo >= T::zero() {
        if t_lo == T::zero() {
            // Too fast already: braking right now passes the target before reaching v_d.
            let (eta, it) = time_to_position(start, -a, k, d, vd, solver);
            return Ok(plan(T::zero(), eta, PlanStatus::BrakeNow, it));
        }
        let at_lo = propagate(start, a, k, t_lo);
        if at_lo.position >= d {
            // Accelerating all the way arrives before reaching v_d.
            let g = |t: T| propagate(start, a, k, t).position - d;
            let r = solver.solve(g, T::zero(), t_lo)?;
            return Ok(plan(r.x, r.x, PlanStatus::SpeedUnreachable, r.iterations));
        }
        return Ok(plan(t_lo, arrival(t_lo), PlanStatus::Nominal, 0));
    }

    // Warm start: a bracket of a few tolerances (at least 1 ms) around the hint.
    if let Some(h) = hint.filter(|h| h.is_finite()) {
        let w = (solver.tolerance * c(4.0)).max(c(1e-3));
        let (a0, b0) = ((h - w).max(t_lo), (h + w).max(t_lo + w));
        let (fa, fb) = if a0 == t_lo {
            (f_lo, stop_error(b0))
        } else {
            (stop_error(a0), stop_error(b0))
        };
        if fa < T::zero() && fb >= T::zero() {
            let root = solver.solve_known_with_derivative(stop_error_d, a0, fa, b0, fb)?;
            let evals = if a0 == t_lo { 1 } else { 2 };
            return Ok(plan(
                root.x,
                arrival(root.x),
                PlanStatus::Nominal,
                evals + root.iterations,
            ));
        }
    }

    // Bracket the switching time by doubling from the no-drag estimate.
    let mut lo = t_lo;
    let mut f_lo_b = f_lo;
    let f_hi_b;
    let mut span = ((d / a).sqrt() * c(1.5) + u.abs() / a).max(c(1e-3));
    let mut hi = t_lo + span;
    let mut doublings = 0;
    loop {
        let f_hi = stop_error(hi);
        doublings += 1;
        if f_hi >= T::zero() {
            f_hi_b = f_hi;
            break;
        }
        if doublings >= MAX_DOUBLINGS {
            return Err(Error::NoBracket);
        }
        lo = hi;
        f_lo_b = f_hi;
        span += span;
        hi = t_lo + span;
    }
    let root = solver.solve_known_with_derivative(stop_error_d, lo, f_lo_b, hi, f_hi_b)?;
    let eta = arrival(root.x);
    Ok(plan(
        root.x,
        eta,
        PlanStatus::Nominal,
        doublings + root.iterations,
    ))
}

/// First time [s] the position reaches `d` under constant `accel` from `start` (`d` must be
/// reached before the speed drops to `vd`), with the evaluations spent.
fn time_to_position<T: Real>(
    start: AxisState<T>,
    accel: T,
    k: T,
    d: T,
    vd: T,
    solver: &Solver<T>,
) -> (T, u32) {
    let t_end = time_to_speed(start.velocity, vd, accel, k).unwrap_or(T::zero());
    // Newton from t = 0: while braking, x(t) is increasing and concave, so every tangent
    // step lands short of the root and the iteration climbs to it monotonically.
    let mut t = T::zero();
    let mut n = 0;
    while n < solver.max_iterations.min(16) {
        let s = propagate(start, accel, k, t);
        n += 1;
        let gap = d - s.position;
        if s.velocity <= T::zero() || gap <= T::zero() {
            break;
        }
        let step = gap / s.velocity;
        t = (t + step).min(t_end);
        if step <= solver.tolerance || t >= t_end {
            break;
        }
    }
    (t, n)
}

/// The outcome of [`brake_accel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakePlan<T> {
    /// Signed acceleration to command along the axis [m/s²] (opposes the motion).
    pub accel: T,
    /// Predicted time of arrival [s].
    pub eta: T,
    /// Whether the exact solution was within limits (false: clamped to 0 or full braking).
    pub exact: bool,
    /// Solver iterations.
    pub iterations: u32,
}

/// Braking re-optimisation: the constant deceleration in `[0, accel_max]` that brings the
/// speed toward the target down to `target_speed` exactly at the target.
///
/// ```
/// use bbmpc_core::{brake_accel, braking_distance, Solver};
/// let solver = Solver::new(1e-10_f64, 100);
/// let b = brake_accel(1.0, 3.0, 0.0, 8.0, 1.0, &solver).unwrap();
/// assert!(b.exact && b.accel < 0.0);
/// assert!((braking_distance(3.0, 0.0, -b.accel, 1.0).unwrap() - 1.0).abs() < 1e-6);
/// ```
pub fn brake_accel<T: Real>(
    error: T,
    velocity: T,
    target_speed: T,
    accel_max: T,
    k: T,
    solver: &Solver<T>,
) -> Result<BrakePlan<T>> {
    brake_accel_near(error, velocity, target_speed, accel_max, k, solver, None)
}

/// [`brake_accel`] with a warm start: `hint` is an expected deceleration magnitude [m/s²]
/// (the previous tick's); a narrow bracket around it is tried first.
pub fn brake_accel_near<T: Real>(
    error: T,
    velocity: T,
    target_speed: T,
    accel_max: T,
    k: T,
    solver: &Solver<T>,
    hint: Option<T>,
) -> Result<BrakePlan<T>> {
    let b = brake_unchecked(error, velocity, target_speed, accel_max, k, solver, hint)?;
    if b.accel.is_finite() && b.eta.is_finite() {
        Ok(b)
    } else {
        Err(Error::NonFinite {
            field: "brake plan",
        })
    }
}

fn brake_unchecked<T: Real>(
    error: T,
    velocity: T,
    target_speed: T,
    accel_max: T,
    k: T,
    solver: &Solver<T>,
    hint: Option<T>,
) -> Result<BrakePlan<T>> {
    let error = finite("error", error)?;
    let velocity = finite("velocity", velocity)?;
    let vd = finite("target_speed", target_speed)?;
    let a_max = positive("accel_max", accel_max)?;
    let k = positive("drag_rate", k)?;
    bounded(
        "target_speed",
        vd,
        a_max / k,
        "0 <= target_speed < terminal speed",
    )?;
    let dir = if error >= T::zero() {
        T::one()
    } else {
        -T::one()
    };
    let d = error.abs();
    let u = velocity * dir;
    let done = |accel: T, eta: T, exact, iterations| BrakePlan {
        accel: -accel * dir,
        eta,
        exact,
        iterations,
    };
    if u <= vd {
        // Already at or below the desired speed: no braking needed.
        let eta = if u > T::zero() { d / u } else { T::zero() };
        return Ok(done(T::zero(), eta, false, 0));
    }
    let stop = |decel: T| braking_distance(u, vd, decel, k).unwrap_or(T::zero()) - d;
    let start = AxisState::new(T::zero(), u);
    let tol = Solver {
        tolerance: solver.tolerance * a_max,
        ..*solver
    };
    if let Some(h) = hint.filter(|h| h.is_finite() && *h > T::zero() && *h < a_max) {
        let w = tol.tolerance * c(4.0) + h * c(0.01);
        let (a0, b0) = ((h - w).max(T::zero()), (h + w).min(a_max));
        let (fa, fb) = (stop(a0), stop(b0));
        // The stop point falls as the deceleration grows: f(a0) > 0 ≥ f(b0) brackets it.
        if fa > T::zero() && fb <= T::zero() {
            let r = tol.solve_known(stop, a0, fa, b0, fb)?;
            let eta = time_to_speed(u, vd, -r.x, k).unwrap_or(d / u);
            return Ok(done(r.x, eta, true, r.iterations + 2));
        }
    }
    let f_max = stop(a_max);
    if f_max >= T::zero() {
        let (eta, it) = time_to_position(start, -a_max, k, d, vd, solver);
        return Ok(done(a_max, eta, false, it + 1));
    }
    let f_zero = stop(T::zero());
    if f_zero <= T::zero() {
        return Ok(done(T::zero(), d / u, false, 2));
    }
    let r = tol.solve_known(stop, T::zero(), f_zero, a_max, f_max)?;
    let eta = time_to_speed(u, vd, -r.x, k).unwrap_or(d / u);
    Ok(done(r.x, eta, true, r.iterations + 2))
}
