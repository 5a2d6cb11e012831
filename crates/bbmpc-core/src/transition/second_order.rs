//! Transition losses of a second-order attitude loop (RotorPy's and the Crazyflie's PD
//! loops): `θ̈ = ωn²·(θ_cmd − θ) − 2ζωn·θ̇`, the rate bounded, after a pure delay.
//!
//! The response has no closed form once the rate limit bites, so the tilt profile of a flip is
//! integrated once, at construction, by a fixed number of RK4 steps (a bounded loop), and the
//! losses are accumulated along it exactly as for [`crate::RateLimitedTransition`]: linear in
//! the switch speed, with the tilt profile's effect in the constant terms.

use crate::error::{in_range, Result};
use crate::prediction::{phi1, phi2};
use crate::transition::LinearLoss;
use crate::{c, Real};

/// The inner loop's attitude response as a second-order system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderTransition<T> {
    /// Natural frequency ωn [rad/s], > 0.
    pub natural_frequency: T,
    /// Damping ratio ζ, > 0.
    pub damping: T,
    /// Attitude rate limit [rad/s]; 0 = unlimited.
    pub max_rate: T,
    /// Pure delay before the loop reacts [s] (≥ 0).
    pub delay: T,
}

/// RK4 steps over a transition (its duration is at most a few hundred milliseconds: ~0.5 ms
/// steps, accurate to ~1e-6 of the step).
const STEPS: usize = 512;
/// The transition ends when the tilt is within this fraction of the step of the new command
/// and the rate has decayed likewise (per second of 1/ωn).
const SETTLED_FRACTION: f64 = 0.02;
/// Bound on the modelled transition [s] (a loop slower than this is not a quadcopter's).
const MAX_DURATION: f64 = 2.0;

impl<T: Real> SecondOrderTransition<T> {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        in_range(
            "natural_frequency",
            self.natural_frequency,
            0.5,
            1e4,
            "0.5 <= natural_frequency <= 1e4 rad/s",
        )?;
        in_range("damping", self.damping, 0.05, 20.0, "0.05 <= damping <= 20")?;
        super::validate_max_rate(self.max_rate)?;
        in_range("delay", self.delay, 0.0, MAX_DURATION, "0 <= delay <= 2 s")?;
        Ok(())
    }

    /// θ̇ and θ̈ for tilt error `e` = θ − θ_cmd and rate `w`.
    fn derivative(&self, e: T, w: T) -> (T, T) {
        let wn = self.natural_frequency;
        let mut acc = -(wn * wn) * e - c::<T>(2.0) * self.damping * wn * w;
        // At the rate limit the loop cannot rotate faster: no acceleration beyond it.
        if self.max_rate > T::zero() && w.abs() >= self.max_rate && acc * w > T::zero() {
            acc = T::zero();
        }
        (w, acc)
    }

    /// One RK4 step of `h` [s] of the error dynamics from (e, w).
    fn step(&self, e: T, w: T, h: T) -> (T, T) {
        let half: T = c(0.5);
        let (k1e, k1w) = self.derivative(e, w);
        let (k2e, k2w) = self.derivative(e + half * h * k1e, w + half * h * k1w);
        let (k3e, k3w) = self.derivative(e + half * h * k2e, w + half * h * k2w);
        let (k4e, k4w) = self.derivative(e + h * k3e, w + h * k3w);
        let sixth = h / c(6.0);
        let e = e + sixth * (k1e + c::<T>(2.0) * (k2e + k3e) + k4e);
        let mut w = w + sixth * (k1w + c::<T>(2.0) * (k2w + k3w) + k4w);
        if self.max_rate > T::zero() {
            w = w.clamp(-self.max_rate, self.max_rate);
        }
        (e, w)
    }

    /// The response horizon used to find the end of a transition [s].
    fn horizon(&self) -> T {
        let decay = self.damping.min(T::one()) * self.natural_frequency;
        (self.delay + c::<T>(8.0) / decay).min(c(MAX_DURATION))
    }

    /// Total modelled duration of a transition of size `step` [rad]: the delay plus the time
    /// until the tilt has settled within 2 % of the step.
    pub fn duration(&self, step: T) -> T {
        if step <= T::zero() {
            return self.delay;
        }
        let horizon = self.horizon() - self.delay;
        let h = horizon / c(STEPS as f64);
        let tol = step * c(SETTLED_FRACTION);
        let (mut e, mut w) = (step, T::zero());
        let mut last_unsettled = T::zero();
        for i in 0..STEPS {
            (e, w) = self.step(e, w, h);
            if e.abs() > tol || w.abs() * self.natural_frequency.recip() > tol {
                last_unsettled = h * c((i + 1) as f64);
            }
        }
        self.delay + last_unsettled
    }

    /// Losses of a flip from `+from_tilt` to `−to_tilt` [rad] for acceleration
    /// `accel_scale·tan(θ)` [m/s²] and drag rate `k` [1/s] (the same contract as
    /// [`crate::RateLimitedTransition::loss`]).
    ///
    /// ```
    /// use bbmpc_core::transition::SecondOrderTransition;
    /// let m = SecondOrderTransition { natural_frequency: 12.5_f64, damping: 0.65, max_rate: 0.0, delay: 0.0 };
    /// let loss = m.loss(0.5, 0.5, 9.81, 1e-9).at(3.0);
    /// // Under-damped: it settles within a few 1/(ζωn); most of that time it already brakes,
    /// // so the vehicle slows down and covers less than 3 m/s × dt.
    /// assert!(loss.dt > 0.2 && loss.dt < 0.8);
    /// assert!(loss.dv < 0.0 && loss.dx < 3.0 * loss.dt);
    /// ```
    pub fn loss(&self, from_tilt: T, to_tilt: T, accel_scale: T, k: T) -> LinearLoss<T> {
        let step = from_tilt + to_tilt;
        if step <= T::zero() {
            return LinearLoss::zero();
        }
        let total = self.duration(step);
        let moving = total - self.delay;
        let h = moving / c(STEPS as f64);
        let tilt = |e: T| e - to_tilt;
        // During the delay the old tilt holds; then the error decays from `step`.
        let a_hold = accel_scale * from_tilt.tan_native();
        let (mut v_a, mut x_a) = (T::zero(), T::zero());
        if self.delay > T::zero() {
            // Over [0, delay] the acceleration is constant: ∫ e^{−k(T−s)} ds = φ1(T) − φ1(T−D)
            // and ∫ φ1(T−s) ds = φ2(T) − φ2(T−D).
            v_a += a_hold * (phi1(k, total) - phi1(k, moving));
            x_a += a_hold * (phi2(k, total) - phi2(k, moving));
        }
        let (mut e, mut w) = (step, T::zero());
        let mut a_prev = accel_scale * tilt(e).tan_native();
        let mut s = self.delay;
        for _ in 0..STEPS {
            (e, w) = self.step(e, w, h);
            let a = accel_scale * tilt(e).tan_native();
            // Midpoint weights of the step [s, s + h] (trapezoid in a).
            let mid = total - (s + h * c(0.5));
            let a_mid = (a + a_prev) * c(0.5);
            v_a += h * (-(k * mid)).exp() * a_mid;
            x_a += h * phi1(k, mid) * a_mid;
            a_prev = a;
            s += h;
        }
        LinearLoss {
            dt: [total, T::zero()],
            dx: [x_a, phi1(k, total)],
            dv: [v_a, (-(k * total)).exp() - T::one()],
        }
    }

    /// See [`crate::AttitudeModel::step_moments`]: the pure delay in series with the loop.
    /// Where the rate limit binds, the error first ramps down at the limit until the linear
    /// loop's own pace (error / (2ζ/ωn)) is slower, then decays as the linear loop (as
    /// [`crate::RateLimitedTransition`]'s law, with the linear loop's moments for its lag:
    /// within 25 % of the integrated loop, see the tests). An under-damped loop's second
    /// moment below zero (ζ < ½: the tilt swings past level) counts as zero.
    pub fn step_moments(&self, step: T) -> (T, T) {
        if step <= T::zero() {
            return (self.delay, self.delay * self.delay * c(0.5));
        }
        let w = self.natural_frequency;
        let tau = c::<T>(2.0) * self.damping / w;
        let second =
            ((c::<T>(4.0) * self.damping * self.damping - T::one()) / (w * w)).max(T::zero());
        let (knee, ramp) = if self.max_rate > T::zero() {
            let knee = (self.max_rate * tau).min(step);
            (knee, (step - knee) / self.max_rate)
        } else {
            (step, T::zero())
        };
        let half = c::<T>(0.5);
        let m0 = (ramp * (step + knee) * half + knee * tau) / step;
        let m1 = (step * ramp * ramp * half - self.max_rate * ramp * ramp * ramp / c(3.0)
            + knee * (ramp * tau + second))
            / step;
        let d = self.delay;
        (d + m0, d * d * half + d * m0 + m1)
    }

    /// Effective delay [s] of the response to a tilt step of `step` [rad]: the pure delay plus
    /// the centroid of the error's decay (2ζ/ωn for the linear loop, at least half a
    /// rate-limited ramp).
    pub fn effective_delay(&self, step: T) -> T {
        let linear = c::<T>(2.0) * self.damping / self.natural_frequency;
        let ramp = if self.max_rate > T::zero() {
            step / (self.max_rate * c(2.0))
        } else {
            T::zero()
        };
        self.delay + linear.max(ramp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fine explicit Euler (10⁶ steps) of the loop, its delay and ẍ = G·tanθ − k·ẋ.
    fn simulate(
        m: &SecondOrderTransition<f64>,
        th: f64,
        g: f64,
        k: f64,
        v0: f64,
    ) -> (f64, f64, f64) {
        let total = m.duration(2.0 * th);
        let n = 1_000_000;
        let h = total / n as f64;
        let (mut theta, mut w, mut x, mut v) = (th, 0.0, 0.0, v0);
        for i in 0..n {
            let a = g * theta.tan_native() - k * v;
            x += h * v;
            v += h * a;
            if (i as f64 + 0.5) * h >= m.delay {
                let mut acc = m.natural_frequency.powi(2) * (-th - theta)
                    - 2.0 * m.damping * m.natural_frequency * w;
                if m.max_rate > 0.0 && w.abs() >= m.max_rate && acc * w > 0.0 {
                    acc = 0.0;
                }
                w += h * acc;
                if m.max_rate > 0.0 {
                    w = w.clamp(-m.max_rate, m.max_rate);
                }
                theta += h * w;
            }
        }
        (total, x, v - v0)
    }

    #[test]
    fn losses_match_a_fine_integration() {
        for m in [
            SecondOrderTransition {
                natural_frequency: 12.5,
                damping: 0.65,
                max_rate: 0.0,
                delay: 0.0,
            },
            SecondOrderTransition {
                natural_frequency: 20.0,
                damping: 0.9,
                max_rate: 6.0,
                delay: 0.02,
            },
            SecondOrderTransition {
                natural_frequency: 8.0,
                damping: 1.2,
                max_rate: 4.0,
                delay: 0.089,
            },
        ] {
            for &v0 in &[0.0, 3.0] {
                let (dt, dx, dv) = simulate(&m, 0.52, 9.81, 1.3, v0);
                let got = m.loss(0.52, 0.52, 9.81, 1.3).at(v0);
                assert!((got.dt - dt).abs() < 1e-12);
                assert!(
                    (got.dx - dx).abs() < 2e-3,
                    "{m:?} v0={v0}: dx {} vs {dx}",
                    got.dx
                );
                assert!(
                    (got.dv - dv).abs() < 2e-3,
                    "{m:?} v0={v0}: dv {} vs {dv}",
                    got.dv
                );
            }
        }
    }

    #[test]
    fn duration_and_validation() {
        let m = SecondOrderTransition {
            natural_frequency: 12.5_f64,
            damping: 0.65,
            max_rate: 0.0,
            delay: 0.05,
        };
        // Settles in roughly 4/(ζωn) ≈ 0.5 s (2 %), after the delay.
        let d = m.duration(1.0);
        assert!(d > 0.3 && d < 0.8, "{d}");
        assert!(m.effective_delay(1.0) > 0.05 + 0.1);
        assert!(SecondOrderTransition { damping: 0.0, ..m }
            .validate()
            .is_err());
        assert!(SecondOrderTransition { delay: -1.0, ..m }
            .validate()
            .is_err());
        assert!(m.validate().is_ok());
    }

    /// (∫ê dt, ∫t·ê dt) of the loop flown by its own integrator from `step` toward level.
    fn simulated_moments(m: &SecondOrderTransition<f64>, step: f64) -> (f64, f64) {
        let h = 1e-5;
        let (mut e, mut w, mut t) = (step, 0.0, m.delay);
        // During the delay the error stays the whole step.
        let (mut m0, mut m1) = (m.delay, m.delay * m.delay / 2.0);
        while t < 5.0 {
            let (e1, w1) = m.step(e, w, h);
            let mid = (e + e1) / (2.0 * step);
            m0 += h * mid;
            m1 += h * (t + h / 2.0) * mid;
            (e, w, t) = (e1, w1, t + h);
        }
        (m0, m1)
    }

    #[test]
    fn step_moments_of_the_linear_loop_equal_its_integration() {
        for (wn, zeta, delay) in [(12.6, 0.64, 0.0013), (29.3, 1.2, 0.0), (20.0, 0.8, 0.01)] {
            let m = SecondOrderTransition {
                natural_frequency: wn,
                damping: zeta,
                max_rate: 0.0,
                delay,
            };
            let (m0, m1) = m.step_moments(0.5);
            let (s0, s1) = simulated_moments(&m, 0.5);
            assert!((m0 - s0).abs() < 1e-6, "{wn} {zeta}: {m0} vs {s0}");
            assert!((m1 - s1).abs() < 1e-7, "{wn} {zeta}: {m1} vs {s1}");
        }
    }

    #[test]
    fn step_moments_with_a_rate_limit_stay_near_the_integration() {
        // The ramp is an approximation of the rate-limited loop: within 25 % of its flight.
        let m = SecondOrderTransition {
            natural_frequency: 25.0,
            damping: 0.9,
            max_rate: 3.0,
            delay: 0.0,
        };
        let (m0, m1) = m.step_moments(0.5);
        let (s0, s1) = simulated_moments(&m, 0.5);
        assert!((m0 / s0 - 1.0).abs() < 0.25, "{m0} vs {s0}");
        assert!((m1 / s1 - 1.0).abs() < 0.25, "{m1} vs {s1}");
    }
}
