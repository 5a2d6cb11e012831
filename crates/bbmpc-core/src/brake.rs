//! The braking re-optimisation (paper §3.2.2, last paragraph): once braking, the constant
//! deceleration that arrives with the desired speed exactly at the target.

use crate::error::{Error, Result};
use crate::plan::{check, AxisModel, AxisProblem};
use crate::prediction::{
    braking_distance, braking_distance_and_slope, propagate, time_to_speed, AxisState,
};
use crate::solver::{Bracket, Solver};
use crate::{c, Real};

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

/// The constant deceleration command in `[0, accel_max]` that brings the speed toward the
/// target down to `problem.target_speed` exactly at the target; under a disturbance `d` the
/// vehicle decelerates at the command minus `d` along the motion. `problem.hint` is an
/// expected deceleration magnitude [m/s²] (the previous tick's).
///
/// ```
/// use bbmpc_core::{brake_accel, braking_distance, AxisModel, AxisProblem, Solver};
/// let model = AxisModel::new(8.0_f64, 1.0);
/// let b = brake_accel(&AxisProblem::new(1.0, 3.0, 0.0), &model, &Solver::new(1e-10, 100)).unwrap();
/// assert!(b.exact && b.accel < 0.0);
/// assert!((braking_distance(3.0, 0.0, -b.accel, 1.0).unwrap() - 1.0).abs() < 1e-6);
/// ```
pub fn brake_accel<T: Real>(
    problem: &AxisProblem<T>,
    model: &AxisModel<T>,
    solver: &Solver<T>,
) -> Result<BrakePlan<T>> {
    let b = brake_checked(problem, model, solver)?;
    if b.accel.is_finite() && b.eta.is_finite() {
        Ok(b)
    } else {
        Err(Error::NonFinite {
            field: "brake plan",
        })
    }
}

fn brake_checked<T: Real>(
    problem: &AxisProblem<T>,
    model: &AxisModel<T>,
    solver: &Solver<T>,
) -> Result<BrakePlan<T>> {
    let x = check(problem, model)?;
    let (vd, a_max, k) = (x.target_speed, x.accel_max, x.k);
    let dir = if x.error >= T::zero() {
        T::one()
    } else {
        -T::one()
    };
    // The disturbance along the motion: it shortens (d < 0) or lengthens the braking.
    let dn = x.disturbance * dir;
    let d = x.error.abs();
    let u = x.velocity * dir;
    let done = |accel: T, eta: T, exact, iterations| BrakePlan {
        accel: -accel * dir,
        eta,
        exact,
        iterations,
    };
    if u < -c::<T>(AWAY_SPEED) {
        // Moving away from the target (it was crossed, or the axis was pushed back): the
        // least overshoot is full tilt toward it until the motion reverses; the next ticks
        // brake onto the target again. (Coasting here let a non-critical axis that crossed
        // its target at 3 m/s drift 2 m on in RotorPy's wind.)
        let stop = time_to_speed(-u, T::zero(), -(a_max + dn), k).unwrap_or(T::zero());
        let back = braking_distance(-u, T::zero(), a_max + dn, k).unwrap_or(T::zero()) + d;
        let eta = stop + (c::<T>(2.0) * back / a_max).sqrt_native();
        return Ok(done(-a_max, eta, false, 0));
    }
    if u <= vd {
        // Already at or below the desired speed: no braking needed; just cancel the
        // disturbance along the motion.
        let eta = if u > T::zero() {
            coast(d, u)
        } else {
            T::zero()
        };
        let cancel = if x.disturbance == T::zero() {
            T::zero()
        } else {
            dn
        };
        return Ok(done(cancel, eta, false, 0));
    }
    // Stop-point error for a deceleration command. Below `lo` a tailwind overpowers the
    // command and the vehicle never stops (counted as far past the target); at `lo` it coasts
    // on drag alone.
    let never: T = c(NEVER_STOPS);
    let stop = |decel: T| braking_distance(u, vd, decel - dn, k).map_or(never, |x| x - d);
    let lo = if dn > T::zero() {
        dn.min(a_max)
    } else {
        T::zero()
    };
    // The searched variable is a deceleration: scale the time tolerance by the limit.
    let tol = solver.with_tolerance(solver.tolerance * a_max);
    // The stop point falls as the deceleration grows, so one evaluation tells on which side
    // of it the root lies. The search bracket starts as the whole range [lo, a_max] and,
    // warm-started, as the narrow window around the hint; a window that misses still halves
    // the range (the hint's ends are kept, not thrown away).
    let mut evaluations = 0;
    let hint = problem
        .hint
        .filter(|h| h.is_finite() && *h > lo && *h < a_max);
    if let Some(h) = hint {
        // Newton from last tick's answer, which is close: the stop point falls with the
        // deceleration and is convex in it, so from below the root the steps climb to it
        // monotonically (from above, the first lands below). A step leaving (lo, a_max), or
        // no convergence within `WARM_NEWTON_STEPS`, falls back to the bracketed search.
        let mut x = h;
        for _ in 0..WARM_NEWTON_STEPS {
            let Some((s, slope)) = braking_distance_and_slope(u, vd, x - dn, k) else {
                break;
            };
            evaluations += 1;
            // The slope is negative where the stop point is defined.
            if !slope.is_finite() || slope >= T::zero() {
                break;
            }
            let step = (s - d) / slope;
            let next = x - step;
            if !(next > lo && next < a_max) {
                break;
            }
            if step.abs() <= tol.tolerance * c(0.5) {
                let eta = time_to_speed(u, vd, dn - next, k).unwrap_or_else(|| coast(d, u));
                return Ok(done(next, eta, true, evaluations));
            }
            x = next;
        }
    }
    let (mut a, mut fa) = (lo, None);
    let (mut b, mut fb) = (a_max, None);
    if let Some(h) = hint {
        let w = tol.tolerance * c(4.0) + h * c(0.01);
        let (a0, b0) = ((h - w).max(lo), (h + w).min(a_max));
        let f0 = stop(a0);
        evaluations += 1;
        if f0 > T::zero() {
            (a, fa) = (a0, Some(f0));
            let f1 = stop(b0);
            evaluations += 1;
            if f1 <= T::zero() {
                (b, fb) = (b0, Some(f1));
            } else {
                (a, fa) = (b0, Some(f1));
            }
        } else {
            (b, fb) = (a0, Some(f0));
        }
    }
    let f_hi = match fb {
        Some(f) => f,
        None => {
            let f_max = stop(a_max);
            evaluations += 1;
            if f_max >= T::zero() {
                // Even full braking stops past the target.
                let start = AxisState::new(T::zero(), u);
                let (eta, it) = time_to_position(start, dn - a_max, k, d, vd, solver);
                return Ok(done(a_max, eta, false, it + evaluations));
            }
            f_max
        }
    };
    let f_lo = match fa {
        Some(f) => f,
        None => {
            let f_lo = stop(lo);
            evaluations += 1;
            if f_lo <= T::zero() {
                // Coasting (or just cancelling the disturbance) already stops short of it.
                return Ok(done(lo, coast(d, u), false, evaluations));
            }
            f_lo
        }
    };
    let r = tol.solve(stop, Bracket::new(a, f_lo, b, f_hi)?)?;
    let eta = time_to_speed(u, vd, dn - r.x, k).unwrap_or_else(|| coast(d, u));
    Ok(done(r.x, eta, true, r.iterations + evaluations))
}

/// Time [s] to cover `d` at speed `u` > 0, at most 1e6 s: a subnormal speed (a velocity
/// error of 1e-322 m/s is a valid input) would overflow `d / u` to infinity.
fn coast<T: Real>(d: T, u: T) -> T {
    (d / u).min(c(1e6))
}

/// Moving away from the target faster than this [m/s] is reversed at full tilt. Slower is a
/// stop's noise or a crosswind's push on an axis at its target, left to the normal braking
/// (at 0.1 m/s a non-critical axis held against RotorPy's 1 m/s crosswind chattered and ended
/// 5.7 cm off instead of 1.4 cm).
const AWAY_SPEED: f64 = 0.5;

/// Stop-point error [m] of a braking command that never stops the vehicle: far enough past
/// any target to order correctly, small enough for f32.
const NEVER_STOPS: f64 = 1.0e12;

/// Newton steps from the warm start before the bracketed search takes over.
const WARM_NEWTON_STEPS: u32 = 3;

/// Bound on the Newton steps of [`time_to_position`].
const MAX_POSITION_STEPS: u32 = 16;

/// First time [s] the position reaches `d` under constant `accel` from `start` (`d` must be
/// reached before the speed drops to `vd`), with the evaluations spent.
pub(crate) fn time_to_position<T: Real>(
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
    while n < solver.max_iterations.min(MAX_POSITION_STEPS) {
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
