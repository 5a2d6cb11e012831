//! Minimum-effort angle of the non-critical axis (paper §2.2, §3.2.2).
//!
//! The non-critical axis flies one constant tilt chosen so that its target is reached at
//! the critical axis' ETA. Position after `T` is linear in the acceleration,
//! `x(T) = v0·φ1(T) + a·φ2(T)` (see [`crate::prediction`]), so the paper's second bisection
//! has a closed form: `a = (e − v0·φ1(T)) / φ2(T)`.

use crate::error::{finite, positive, Result};
use crate::prediction::{phi1, phi2};
use crate::{c, Real};

/// The constant acceleration [m/s²] (clamped to ±`accel_max`) that covers `error` [m] in
/// exactly `eta` [s] from `velocity` [m/s] under drag rate `k` [1/s].
///
/// ```
/// use bbmpc_core::{min_effort_accel, propagate, AxisState};
/// let a = min_effort_accel(1.0_f64, 0.0, 1.5, 1.3, 10.0).unwrap();
/// let s = propagate(AxisState::new(0.0, 0.0), a, 1.3, 1.5);
/// assert!((s.position - 1.0).abs() < 1e-12);
/// ```
pub fn min_effort_accel<T: Real>(error: T, velocity: T, eta: T, k: T, accel_max: T) -> Result<T> {
    let error = finite("error", error)?;
    let velocity = finite("velocity", velocity)?;
    let k = positive("drag_rate", k)?;
    let accel_max = positive("accel_max", accel_max)?;
    // An ETA of (almost) zero would demand infinite acceleration; a millisecond floor keeps
    // the division finite and the result saturates anyway.
    let t = finite("eta", eta)?.max(c(1e-3));
    let a = (error - velocity * phi1(k, t)) / phi2(k, t);
    Ok(a.clamp(-accel_max, accel_max))
}

/// A minimum-effort two-segment profile for the non-critical axis (see [`min_effort_profile`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffortProfile<T> {
    /// Signed acceleration of the first segment [m/s²]; the second segment is its negative.
    pub accel: T,
    /// Duration of the first segment [s], in `[0, eta]`.
    pub switch_time: T,
    /// True if |accel| had to be clamped to the limit (the axis cannot make the ETA).
    pub saturated: bool,
    /// Solver iterations.
    pub iterations: u32,
}

/// Beyond the paper: the smallest-amplitude profile that reaches both `error` [m] *and* the
/// speed `target_velocity` [m/s] at `eta` [s]. The paper's constant angle matches only the
/// position, so the non-critical axis arrives moving and overshoots once the critical axis
/// has stopped. With a fixed arrival time, the minimum-peak control of this second-order
/// system is itself a bang-bang `+α` then `−α`; the end state is linear in α for a given
/// switch, so eliminating α leaves one equation in the switch time, `g(t_s) = 0`, with
/// `g(0) = −g(T)`: a bracket always exists and one bisection solves it.
///
/// ```
/// use bbmpc_core::{min_effort_profile, propagate, AxisState, Solver};
/// let solver = Solver::new(1e-10_f64, 100);
/// let p = min_effort_profile(3.0, 0.0, 0.0, 1.9, 1.33, 10.0, &solver).unwrap();
/// let s1 = propagate(AxisState::new(0.0, 0.0), p.accel, 1.33, p.switch_time);
/// let s2 = propagate(s1, -p.accel, 1.33, 1.9 - p.switch_time);
/// assert!((s2.position - 3.0).abs() < 1e-8 && s2.velocity.abs() < 1e-8);
/// ```
pub fn min_effort_profile<T: Real>(
    error: T,
    velocity: T,
    target_velocity: T,
    eta: T,
    k: T,
    accel_max: T,
    solver: &crate::Solver<T>,
) -> Result<EffortProfile<T>> {
    min_effort_profile_near(
        error,
        velocity,
        target_velocity,
        eta,
        k,
        accel_max,
        solver,
        None,
    )
}

/// [`min_effort_profile`] with a warm start: `hint` is an expected switch time [s] (the
/// previous tick's minus one tick); a narrow bracket around it is tried first.
#[allow(clippy::too_many_arguments)]
pub fn min_effort_profile_near<T: Real>(
    error: T,
    velocity: T,
    target_velocity: T,
    eta: T,
    k: T,
    accel_max: T,
    solver: &crate::Solver<T>,
    hint: Option<T>,
) -> Result<EffortProfile<T>> {
    use crate::prediction::{propagate, AxisState};
    let error = finite("error", error)?;
    let velocity = finite("velocity", velocity)?;
    let vt = finite("target_velocity", target_velocity)?;
    let k = positive("drag_rate", k)?;
    let accel_max = positive("accel_max", accel_max)?;
    let t = finite("eta", eta)?.max(c(1e-3));
    let free = propagate(AxisState::new(T::zero(), velocity), T::zero(), k, t);
    let (dx, dv) = (error - free.position, vt - free.velocity);
    // End state per unit α for a switch after `ts`.
    let unit = |ts: T| {
        let s1 = propagate(AxisState::new(T::zero(), T::zero()), T::one(), k, ts);
        propagate(s1, -T::one(), k, t - ts)
    };
    let g = |ts: T| {
        let u = unit(ts);
        dx * u.velocity - dv * u.position
    };
    let tol = crate::Solver {
        tolerance: solver.tolerance.min(t * c(1e-3)),
        ..*solver
    };
    let mut warm = None;
    if let Some(h) = hint.filter(|h| h.is_finite() && *h > T::zero() && *h < t) {
        let w = (solver.tolerance * c(4.0)).max(c(1e-3));
        let (a0, b0) = ((h - w).max(T::zero()), (h + w).min(t));
        let (fa, fb) = (g(a0), g(b0));
        if (fa > T::zero()) != (fb > T::zero()) || fa == T::zero() || fb == T::zero() {
            let r = tol.solve_known(g, a0, fa, b0, fb)?;
            warm = Some(crate::Root {
                iterations: r.iterations + 2,
                ..r
            });
        }
    }
    let r = match warm {
        Some(r) => r,
        None => tol.solve(g, T::zero(), t)?,
    };
    let u = unit(r.x);
    // Divide by the better-conditioned of the two equations (their units differ by 1/T).
    let alpha = if u.position.abs() >= u.velocity.abs() * t * c(0.25) {
        dx / u.position
    } else {
        dv / u.velocity
    };
    let alpha = if alpha.is_finite() { alpha } else { T::zero() };
    Ok(EffortProfile {
        accel: alpha.clamp(-accel_max, accel_max),
        switch_time: r.x,
        saturated: alpha.abs() > accel_max,
        iterations: r.iterations,
    })
}
