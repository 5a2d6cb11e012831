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
