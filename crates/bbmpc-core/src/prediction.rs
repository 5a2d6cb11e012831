//! Closed-form path prediction of the first-order linear-drag model (paper Eq. 3–5).
//!
//! Along one axis, with constant acceleration command `a` (g·tanθ for pitch, Eq. 3;
//! g·tanφ/cosθ for roll, Eq. 5) and drag rate `k = Cd/m`:
//!
//! ```text
//! ẍ = a − k·ẋ
//! v(t) = v0·e^{−kt} + a·φ1(t),            φ1(t) = (1 − e^{−kt})/k
//! x(t) = x0 + v0·φ1(t) + a·φ2(t),         φ2(t) = (kt − 1 + e^{−kt})/k²
//! ```
//!
//! This is Eq. 4 with the constants c1, c2 solved from (x0, v0). Written with φ1, φ2 (and
//! `exp_m1`, `ln_1p` and short series near zero) it stays accurate for small `k·t`, where the
//! textbook form `c1·e^{−kt} + c2 + (a/k)·t` cancels catastrophically.

use crate::error::{finite, Error, Result};
use crate::{c, Real};

/// Position [m] and velocity [m/s] along one axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisState<T> {
    /// Position [m].
    pub position: T,
    /// Velocity [m/s].
    pub velocity: T,
}

impl<T: Real> AxisState<T> {
    /// A state from position [m] and velocity [m/s].
    pub fn new(position: T, velocity: T) -> Self {
        AxisState { position, velocity }
    }
}

/// φ1(t)/t = (1 − e^{−z})/z with z = k·t ≥ 0; equals 1 at z = 0.
#[inline]
fn e1<T: Real>(z: T) -> T {
    if z == T::zero() {
        T::one()
    } else {
        -(-z).exp_m1_native() / z
    }
}

/// φ2(t)/t² = (z − 1 + e^{−z})/z² with z = k·t ≥ 0; equals 1/2 at z = 0.
#[inline]
fn e2<T: Real>(z: T) -> T {
    if z < c(0.5) {
        // Σ (−z)^n/(n+2)!, n = 0..11: truncation error < 3e−15 relative for z < 0.5.
        const COEF: [f64; 12] = [
            1.0 / 2.0,
            -1.0 / 6.0,
            1.0 / 24.0,
            -1.0 / 120.0,
            1.0 / 720.0,
            -1.0 / 5040.0,
            1.0 / 40320.0,
            -1.0 / 362880.0,
            1.0 / 3628800.0,
            -1.0 / 39916800.0,
            1.0 / 479001600.0,
            -1.0 / 6227020800.0,
        ];
        // In f32 the first eight terms: the ninth is < 3e-9 relative.
        let terms = if T::SINGLE_PRECISION { 8 } else { COEF.len() };
        let mut acc = T::zero();
        for &k in COEF.iter().take(terms).rev() {
            acc = acc * z + c(k);
        }
        acc
    } else {
        (z + (-z).exp_m1_native()) / (z * z)
    }
}

/// φ1(t) = (1 − e^{−kt})/k [s]: the velocity gained per unit of acceleration after `t`.
#[inline]
pub fn phi1<T: Real>(k: T, t: T) -> T {
    t * e1(k * t)
}

/// φ2(t) = (kt − 1 + e^{−kt})/k² [s²]: the distance gained per unit of acceleration after `t`.
#[inline]
pub fn phi2<T: Real>(k: T, t: T) -> T {
    t * t * e2(k * t)
}

/// The state after `duration` [s] (clamped to ≥ 0) of constant acceleration `accel` [m/s²]
/// under drag rate `k` [1/s], from `state` (Eq. 4 / Eq. 5).
///
/// ```
/// use bbmpc_core::{propagate, AxisState};
/// // No thrust: the speed decays by e^{-1} after one drag time constant.
/// let s = propagate(AxisState::new(0.0_f64, 2.0), 0.0, 0.5, 2.0);
/// assert!((s.velocity - 2.0 * (-1.0_f64).exp()).abs() < 1e-12);
/// assert!((s.position - 2.0 * (1.0 - (-1.0_f64).exp()) / 0.5).abs() < 1e-12);
/// ```
#[inline]
pub fn propagate<T: Real>(state: AxisState<T>, accel: T, k: T, duration: T) -> AxisState<T> {
    Propagator::new(k, duration).apply(state, accel)
}

/// [`propagate`] over a fixed step: φ1, φ2 and the decay of one drag rate and duration,
/// computed once, applied to any state and acceleration with the same arithmetic (a
/// simulator's physics step calls it millions of times with one `k` and one `h`).
///
/// ```
/// use bbmpc_core::{propagate, AxisState, Propagator};
/// let step = Propagator::new(1.3_f64, 1.0 / 2048.0);
/// let s = AxisState::new(0.5, -2.0);
/// assert_eq!(step.apply(s, 4.0), propagate(s, 4.0, 1.3, 1.0 / 2048.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Propagator<T> {
    /// φ1 [s].
    p1: T,
    /// φ2 [s²].
    p2: T,
    /// e^{−kt} − 1.
    em: T,
}

impl<T: Real> Propagator<T> {
    /// The step of `duration` [s] (clamped to ≥ 0) under drag rate `k` [1/s].
    #[inline]
    pub fn new(k: T, duration: T) -> Self {
        // A plain comparison (NaN → 0 like `max`): `max` costs ~18 instructions on a Cortex-M4.
        let t = if duration > T::zero() {
            duration
        } else {
            T::zero()
        };
        let z = k * t;
        // One transcendental call serves φ1, φ2 and the decay: e^{−z} = 1 + expm1(−z).
        let em = (-z).exp_m1_native();
        let p1 = if z == T::zero() { t } else { -em / k };
        let p2 = if z < c(0.5) {
            t * t * e2(z)
        } else {
            (z + em) / (k * k)
        };
        Propagator { p1, p2, em }
    }

    /// The state after the step from `state` under constant `accel` [m/s²].
    #[inline]
    pub fn apply(&self, state: AxisState<T>, accel: T) -> AxisState<T> {
        AxisState {
            position: state.position + state.velocity * self.p1 + accel * self.p2,
            velocity: state.velocity * (T::one() + self.em) + accel * self.p1,
        }
    }
}

/// [`propagate`] for user input: `duration` [s] must be finite and ≥ 0, and a result that
/// overflows (finite inputs can: t ≈ 1e308) is an error instead of NaN or ∞.
///
/// ```
/// use bbmpc_core::{predict, AxisState, Error};
/// let s = predict(AxisState::new(0.0_f64, 1.0), 0.0, 0.5, 2.0).unwrap();
/// assert!((s.velocity - (-1.0_f64).exp()).abs() < 1e-12);
/// assert!(matches!(predict(AxisState::new(0.0_f64, 1.0), 0.0, 0.5, -1.0), Err(Error::OutOfRange { field: "t", .. })));
/// assert_eq!(predict(AxisState::new(0.0_f64, 1.0), 1.0, 0.5, 1e308), Err(Error::NonFinite { field: "prediction" }));
/// ```
pub fn predict<T: Real>(start: AxisState<T>, accel: T, k: T, duration: T) -> Result<AxisState<T>> {
    finite("position", start.position)?;
    finite("velocity", start.velocity)?;
    finite("accel", accel)?;
    finite("drag_rate", k)?;
    if !(duration.is_finite() && duration >= T::zero()) {
        return Err(Error::OutOfRange {
            field: "t",
            expected: "finite and >= 0 s",
        });
    }
    let s = propagate(start, accel, k, duration);
    if s.position.is_finite() && s.velocity.is_finite() {
        Ok(s)
    } else {
        Err(Error::NonFinite {
            field: "prediction",
        })
    }
}

/// ln(1+w)/w, equal to 1 at w = 0.
#[inline]
fn log1p_ratio<T: Real>(w: T) -> T {
    if w.abs() < c(1e-8) {
        T::one() - w * c(0.5)
    } else {
        w.ln_1p_native() / w
    }
}

/// Time [s] for the speed to go from `v0` to `v_target` [m/s] under constant acceleration
/// `accel` [m/s²] and drag rate `k` [1/s]; `None` if it never gets there (the target speed
/// lies beyond the terminal speed `accel/k`, or on the wrong side of `v0`).
///
/// ```
/// // From rest toward a terminal speed of 4 m/s: half of it after ln(2)/k.
/// let t = bbmpc_core::time_to_speed(0.0_f64, 2.0, 2.0, 0.5).unwrap();
/// assert!((t - 2.0_f64.ln() / 0.5).abs() < 1e-12);
/// assert!(bbmpc_core::time_to_speed(0.0_f64, 5.0, 2.0, 0.5).is_none());
/// ```
pub fn time_to_speed<T: Real>(v0: T, v_target: T, accel: T, k: T) -> Option<T> {
    let dv = v_target - v0;
    if dv == T::zero() {
        return Some(T::zero());
    }
    // Speed relative to terminal, before and after: p = a − k·v0, q = a − k·v_target.
    let q = accel - k * v_target;
    // Moving toward v_target requires the net acceleration at v0 (= p) to share dv's sign,
    // and the terminal speed not to be passed: q must share it too.
    if q == T::zero() || (q > T::zero()) != (dv > T::zero()) {
        return None;
    }
    let w = k * dv / q;
    if w <= -T::one() {
        return None;
    }
    let t = dv / q * log1p_ratio(w);
    if t.is_finite() && t >= T::zero() {
        Some(t)
    } else {
        None
    }
}

/// (u − ln(1+u))/u², equal to 1/2 at u = 0.
#[inline]
fn h<T: Real>(u: T) -> T {
    if u.abs() < c(0.05) {
        // Σ (−u)^n/(n+2), n = 0..13 (n = 0..5 in f32: the next term is < 4e-9 relative).
        let mut acc = T::zero();
        let mut n = if T::SINGLE_PRECISION { 5i32 } else { 13 };
        while n >= 0 {
            let term: T = c(if n % 2 == 0 { 1.0 } else { -1.0 } / (n as f64 + 2.0));
            acc = acc * u + term;
            n -= 1;
        }
        acc
    } else {
        (u - u.ln_1p_native()) / (u * u)
    }
}

/// Signed distance [m] flown while the speed goes from `v` to `v_target` [m/s] under a
/// constant deceleration `decel` ≥ 0 [m/s²] (acceleration −decel) and drag rate `k` [1/s].
///
/// For `v < v_target` the same formula continues smoothly to negative values; the
/// bisection in [`crate::plan`] relies on that monotone extension. `None` when the model
/// has no answer (the speed never reaches `v_target`).
///
/// ```
/// // Without drag it is the kinematic (v² − v_t²)/(2a).
/// let d = bbmpc_core::braking_distance(4.0_f64, 0.0, 2.0, 1e-12).unwrap();
/// assert!((d - 4.0).abs() < 1e-9);
/// ```
pub fn braking_distance<T: Real>(v: T, v_target: T, decel: T, k: T) -> Option<T> {
    let cc = decel + k * v_target;
    let dv = v - v_target;
    if cc <= T::zero() {
        // Drag alone down to rest: the exponential decay covers v/k.
        return if decel == T::zero() && v_target == T::zero() && k > T::zero() {
            Some(v / k)
        } else {
            None
        };
    }
    let u = k * dv / cc;
    if u <= -T::one() {
        return None;
    }
    let d = v_target * dv / cc + decel * dv * dv * h(u) / (cc * cc);
    if d.is_finite() {
        Some(d)
    } else {
        None
    }
}

/// [`braking_distance`] and its derivative with respect to `decel` [m/(m/s²)]: the distance
/// is `∫ w/(decel + k·w) dw` from `v_target` to `v`, so the derivative is
/// `−∫ w/(decel + k·w)² dw`, in closed form `(Δv/c)²·(h(u) − decel/(c·(1 + u))) − v_target·Δv/c²`
/// with `c = decel + k·v_target` and `u = k·Δv/c` (the same h(u) as the distance: no second
/// logarithm). `None` where [`braking_distance`] has none or on its drag-only branch.
pub fn braking_distance_and_slope<T: Real>(v: T, v_target: T, decel: T, k: T) -> Option<(T, T)> {
    let cc = decel + k * v_target;
    let dv = v - v_target;
    if cc <= T::zero() {
        return None;
    }
    let u = k * dv / cc;
    if u <= -T::one() {
        return None;
    }
    let hu = h(u);
    // The distance as `braking_distance` writes it (the same bits).
    let d = v_target * dv / cc + decel * dv * dv * hu / (cc * cc);
    let r = dv / cc;
    let slope = r * r * (hu - decel / (cc * (T::one() + u))) - v_target * r / cc;
    if d.is_finite() && slope.is_finite() {
        Some((d, slope))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RK4 of ẍ = a − k ẋ, many small steps.
    fn rk4(s: AxisState<f64>, a: f64, k: f64, t: f64, n: usize) -> AxisState<f64> {
        let h = t / n as f64;
        let (mut x, mut v) = (s.position, s.velocity);
        let f = |v: f64| a - k * v;
        for _ in 0..n {
            let k1v = f(v);
            let k1x = v;
            let k2v = f(v + 0.5 * h * k1v);
            let k2x = v + 0.5 * h * k1v;
            let k3v = f(v + 0.5 * h * k2v);
            let k3x = v + 0.5 * h * k2v;
            let k4v = f(v + h * k3v);
            let k4x = v + h * k3v;
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        AxisState::new(x, v)
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1.0)
    }

    #[test]
    fn matches_rk4_f64_and_f32() {
        for &k in &[1e-6, 0.05, 0.4, 1.33, 3.0] {
            for &a in &[-6.0, -1.0, 0.0, 2.5, 5.66] {
                for &v0 in &[-5.0, 0.0, 3.0] {
                    for &t in &[0.0, 1e-3, 0.1, 0.7, 2.5, 6.0] {
                        let s0 = AxisState::new(0.3, v0);
                        let exact = rk4(s0, a, k, t, 4000);
                        let got = propagate(s0, a, k, t);
                        assert!(
                            rel(got.position, exact.position) < 1e-9,
                            "x k={k} a={a} t={t}"
                        );
                        assert!(
                            rel(got.velocity, exact.velocity) < 1e-9,
                            "v k={k} a={a} t={t}"
                        );
                        let g32 = propagate(
                            AxisState::new(0.3f32, v0 as f32),
                            a as f32,
                            k as f32,
                            t as f32,
                        );
                        assert!(rel(g32.position as f64, exact.position) < 1e-4, "f32 x");
                        assert!(rel(g32.velocity as f64, exact.velocity) < 1e-4, "f32 v");
                    }
                }
            }
        }
    }

    #[test]
    fn time_to_speed_round_trips() {
        for &k in &[1e-7f64, 0.3, 1.3] {
            for &(v0, vt, a) in &[(0.0f64, 2.0f64, 5.0f64), (4.0, 0.0, -5.0), (-3.0, 1.0, 5.0)] {
                let t = time_to_speed(v0, vt, a, k).unwrap();
                let s = propagate(AxisState::new(0.0, v0), a, k, t);
                assert!((s.velocity - vt).abs() < 1e-9, "k={k} v0={v0} vt={vt}");
            }
        }
        // Above terminal speed (4/1.3 m/s) the drag slows the vehicle even at full thrust.
        let t = time_to_speed(6.0f64, 5.0, 4.0, 1.3).unwrap();
        assert!(
            (propagate(AxisState::new(0.0f64, 6.0), 4.0, 1.3, t).velocity - 5.0f64).abs() < 1e-12
        );
        assert!(time_to_speed(0.0, 2.0, -1.0, 0.5).is_none());
        assert!(time_to_speed(0.0, 2.0, 1.0, 0.5).is_none()); // terminal 2 m/s never reached
    }

    #[test]
    fn braking_distance_matches_propagation() {
        for &k in &[1e-7f64, 0.05, 0.4, 1.3] {
            for &(v, vt, a) in &[
                (4.0f64, 0.0f64, 5.6f64),
                (3.0, 2.0, 5.6),
                (1.0, 0.0, 0.3),
                (5.0, 0.5, 10.0),
            ] {
                let t = time_to_speed(v, vt, -a, k).unwrap();
                let s = propagate(AxisState::new(0.0, v), -a, k, t);
                let d = braking_distance(v, vt, a, k).unwrap();
                assert!(
                    rel(d, s.position) < 1e-9,
                    "k={k} v={v} vt={vt} a={a}: {d} vs {}",
                    s.position
                );
            }
        }
        assert_eq!(braking_distance(2.0, 0.0, 0.0, 0.5), Some(4.0));
    }

    #[test]
    fn braking_slope_is_the_derivative_of_the_distance() {
        // Central differences of the distance itself, across the series' switch (|u| = 0.05)
        // and the drag-free limit; the distance equals braking_distance's bit for bit.
        for &k in &[1e-7f64, 0.05, 0.4, 1.3, 3.0] {
            for &(v, vt, a) in &[
                (4.0f64, 0.0f64, 5.6f64),
                (3.0, 2.0, 5.6),
                (1.0, 0.0, 0.3),
                (5.0, 0.5, 10.0),
                (0.2, 0.19, 2.0),
                (1.0, 1.5, 4.0), // below the target speed: the monotone extension
            ] {
                let (d, slope) = braking_distance_and_slope(v, vt, a, k).unwrap();
                assert_eq!(Some(d), braking_distance(v, vt, a, k));
                let eps = 1e-5 * a;
                let numeric = (braking_distance(v, vt, a + eps, k).unwrap()
                    - braking_distance(v, vt, a - eps, k).unwrap())
                    / (2.0 * eps);
                assert!(
                    (slope - numeric).abs() < 1e-6 * numeric.abs().max(1e-3),
                    "k={k} v={v} vt={vt} a={a}: {slope} vs {numeric}"
                );
            }
        }
        assert!(braking_distance_and_slope(2.0, 0.0, 0.0, 0.5).is_none());
        assert!(braking_distance_and_slope(2.0, 0.0, -1.0, 0.5).is_none());
    }
}
