//! Transition compensation (paper §5, §6.2).
//!
//! The planner assumes the tilt flips from +θmax to −θmax instantly at the switching time.
//! A real vehicle rotates at a finite rate, so braking really starts later. Compensation
//! starts the predicted braking phase from shifted initial conditions (Fig. 7):
//! `t_s + Δt`, `x_s + Δx`, `v_s + Δv`, where (Δt, Δx, Δv) are the elapsed time, distance and
//! speed change during the rotation, expressed along the direction of motion.
//!
//! All losses here are *linear in the switch speed* `v_i` (a [`LinearLoss`]):
//! - [`RegressionSet`] is the paper's Eq. 6, `Δ = ξ0 + ξΔΘ·ΔΘ + ξvi·v_i`, with ΔΘ fixed by the
//!   maneuver (a full flip, ΔΘ = 2·θmax);
//! - [`RateLimitedTransition`] derives the same linear form from the inner loop's response
//!   (a rate limit and a first-order lag). Because the translational model is linear, the
//!   speed enters the losses exactly linearly and only the tilt profile needs integrating,
//!   which is done once, at construction, by fixed 8-point Gauss–Legendre quadrature.

use crate::error::{finite, Error, Result};
use crate::prediction::phi1;
use crate::{c, Real};

/// Losses of one transition at a given switch speed (along the direction of motion).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TransitionLoss<T> {
    /// Duration of the rotation [s].
    pub dt: T,
    /// Distance flown during the rotation [m].
    pub dx: T,
    /// Speed change during the rotation [m/s].
    pub dv: T,
}

/// Losses linear in the switch speed: each field is `[c0, cv]`, meaning `c0 + cv·v_i`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinearLoss<T> {
    /// Δt coefficients [s, s²/m].
    pub dt: [T; 2],
    /// Δx coefficients [m, s].
    pub dx: [T; 2],
    /// Δv coefficients [m/s, 1].
    pub dv: [T; 2],
}

impl<T: Real> LinearLoss<T> {
    /// No compensation: every loss is exactly zero.
    pub fn zero() -> Self {
        LinearLoss {
            dt: [T::zero(); 2],
            dx: [T::zero(); 2],
            dv: [T::zero(); 2],
        }
    }

    /// True when this is exactly [`LinearLoss::zero`].
    pub fn is_zero(&self) -> bool {
        *self == Self::zero()
    }

    /// The losses at switch speed `v_i` [m/s]; Δt is clamped to be non-negative.
    #[inline]
    pub fn at(&self, v_i: T) -> TransitionLoss<T> {
        TransitionLoss {
            dt: (self.dt[0] + self.dt[1] * v_i).max(T::zero()),
            dx: self.dx[0] + self.dx[1] * v_i,
            dv: self.dv[0] + self.dv[1] * v_i,
        }
    }
}

/// One set of the paper's Eq. 6 estimators, each `[ξ0, ξΔΘ, ξvi]` (ΔΘ in rad, v_i in m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegressionSet<T> {
    /// Δt [s] coefficients.
    pub dt: [T; 3],
    /// Δy [m] coefficients (distance along the direction of motion).
    pub dy: [T; 3],
    /// Δv [m/s] coefficients.
    pub dv: [T; 3],
}

impl<T: Real> RegressionSet<T> {
    /// All-zero coefficients.
    pub fn zero() -> Self {
        RegressionSet {
            dt: [T::zero(); 3],
            dy: [T::zero(); 3],
            dv: [T::zero(); 3],
        }
    }

    /// Folds a rotation angle ΔΘ [rad] into the constant term.
    pub fn at_angle(&self, delta_angle: T) -> LinearLoss<T> {
        let fold = |x: [T; 3]| [x[0] + x[1] * delta_angle, x[2]];
        LinearLoss {
            dt: fold(self.dt),
            dx: fold(self.dy),
            dv: fold(self.dv),
        }
    }

    fn validate(&self) -> Result<()> {
        for x in self.dt.iter().chain(self.dy.iter()).chain(self.dv.iter()) {
            finite("transition coefficient", *x)?;
        }
        Ok(())
    }
}

/// The inner loop's attitude response: `θ̇ = clamp((θ_cmd − θ)/τ, −r, r)`.
///
/// `max_rate` r [rad/s] of 0 means unlimited; `time_constant` τ [s] of 0 means no lag.
/// Both zero is the instantaneous-attitude model (no compensation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimitedTransition<T> {
    /// Attitude rate limit [rad/s]; 0 = unlimited.
    pub max_rate: T,
    /// First-order time constant of the attitude response [s]; 0 = none.
    pub time_constant: T,
}

/// 8-point Gauss–Legendre nodes and weights on [−1, 1] (positive half).
#[allow(clippy::excessive_precision)] // the published 16-digit values
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// How many time constants of the exponential tail count as "transition".
const TAIL_TIME_CONSTANTS: f64 = 5.0;

impl<T: Real> RateLimitedTransition<T> {
    /// Checks the parameters (finite, non-negative).
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("max_rate", self.max_rate),
            ("time_constant", self.time_constant),
        ] {
            if finite(field, v)? < T::zero() {
                return Err(Error::OutOfRange {
                    field,
                    expected: ">= 0 (0 disables)",
                });
            }
        }
        Ok(())
    }

    /// Tilt error θ − θ_cmd at time `s` after a step of size `step` (> 0) in the command.
    fn error_at(&self, step: T, s: T) -> T {
        let (r, tau) = (self.max_rate, self.time_constant);
        let (t1, e1) = self.ramp(step);
        if s <= t1 {
            step - r * s
        } else if tau > T::zero() {
            e1 * (-(s - t1) / tau).exp()
        } else {
            T::zero()
        }
    }

    /// Duration of the rate-limited ramp and the error left when it ends.
    fn ramp(&self, step: T) -> (T, T) {
        let (r, tau) = (self.max_rate, self.time_constant);
        if r <= T::zero() {
            return (T::zero(), step);
        }
        let linear_until = r * tau; // below this error the lag, not the rate limit, governs
        if step > linear_until {
            ((step - linear_until) / r, linear_until)
        } else {
            (T::zero(), step)
        }
    }

    /// Total modelled duration of a transition of size `step` [rad].
    pub fn duration(&self, step: T) -> T {
        let (t1, _) = self.ramp(step);
        t1 + self.time_constant * c(TAIL_TIME_CONSTANTS)
    }

    /// Losses of a flip from `+from_tilt` to `−to_tilt` [rad] (the accelerate → brake switch
    /// in the direction of motion) for acceleration `accel_scale·tan(θ)` [m/s²] and drag
    /// rate `k` [1/s].
    ///
    /// ```
    /// use bbmpc_core::RateLimitedTransition;
    /// let m = RateLimitedTransition { max_rate: 6.0_f64, time_constant: 0.0 };
    /// let loss = m.loss(0.5, 0.5, 9.81, 1e-9).at(3.0);
    /// // A symmetric ramp lasts 1/6 s; its acceleration integrates to ~zero, so speed is kept.
    /// assert!((loss.dt - 1.0 / 6.0).abs() < 1e-12);
    /// assert!(loss.dv.abs() < 1e-6);
    /// // It covers v·dt = 0.5 m plus a little: the vehicle still accelerates in the first half.
    /// assert!(loss.dx > 0.5 && loss.dx < 0.55);
    /// ```
    pub fn loss(&self, from_tilt: T, to_tilt: T, accel_scale: T, k: T) -> LinearLoss<T> {
        let step = from_tilt + to_tilt;
        if step <= T::zero() || (self.max_rate <= T::zero() && self.time_constant <= T::zero()) {
            return LinearLoss::zero();
        }
        let (t1, _) = self.ramp(step);
        let total = self.duration(step);
        let accel = |s: T| accel_scale * (self.error_at(step, s) - to_tilt).tan();
        // V = ∫ e^{−k(T−s)} a(s) ds, X = ∫ φ1(T−s) a(s) ds over [0, T], piecewise.
        let mut v_a = T::zero();
        let mut x_a = T::zero();
        for (a, b) in [(T::zero(), t1), (t1, total)] {
            if b <= a {
                continue;
            }
            let half = (b - a) * c(0.5);
            let mid = (a + b) * c(0.5);
            for &(node, weight) in GL8.iter() {
                for sign in [-1.0, 1.0] {
                    let s = mid + half * c(sign * node);
                    let w = half * c(weight);
                    let acc = accel(s);
                    v_a += w * (-(k * (total - s))).exp() * acc;
                    x_a += w * phi1(k, total - s) * acc;
                }
            }
        }
        LinearLoss {
            dt: [total, T::zero()],
            dx: [x_a, phi1(k, total)],
            dv: [v_a, (-(k * total)).exp() - T::one()],
        }
    }
}

/// How the controller accounts for the finite rotation at the switch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transition<T> {
    /// Instantaneous attitude (the paper's uncompensated controller).
    None,
    /// The paper's regression (Eq. 6), one set per planned direction.
    Regression {
        /// Pitch maneuvers toward +x of the heading frame.
        forward: RegressionSet<T>,
        /// Pitch maneuvers toward −x.
        backward: RegressionSet<T>,
        /// Roll maneuvers (either side).
        sideways: RegressionSet<T>,
    },
    /// Losses derived from the inner loop's rate limit and time constant.
    RateLimited(RateLimitedTransition<T>),
    /// Losses learnt in flight (the paper's future work): after each accelerate → brake
    /// switch the controller measures the distance and speed change over `duration` and
    /// updates a recursive-least-squares fit of `Δx = c0 + cv·v_i`, `Δv = c0 + cv·v_i`
    /// per axis and direction. Starts from zero losses (uncompensated).
    Online {
        /// Transition duration Δt [s] (forced braking time), e.g. read off a step response.
        duration: T,
        /// RLS forgetting factor in (0, 1]; 1 = ordinary least squares.
        forgetting: T,
    },
}

/// Recursive least squares for `y = θ0 + θ1·x`, fixed size and allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rls2<T> {
    /// Current estimate [θ0, θ1].
    pub theta: [T; 2],
    /// Covariance (scaled).
    p: [[T; 2]; 2],
    /// Forgetting factor λ ∈ (0, 1].
    pub forgetting: T,
    /// Number of updates so far.
    pub updates: u32,
}

impl<T: Real> Rls2<T> {
    /// A fresh estimator at `theta` with prior variances `p0` (intercept) and `p1` (slope);
    /// large = weak prior. A firm slope prior keeps the fit sane when every observation comes
    /// at nearly the same regressor (the data then pin only the intercept).
    pub fn new(theta: [T; 2], p0: T, p1: T, forgetting: T) -> Self {
        Rls2 {
            theta,
            p: [[p0, T::zero()], [T::zero(), p1]],
            forgetting,
            updates: 0,
        }
    }

    /// Adds one observation `y` at regressor `x`; non-finite observations are ignored.
    ///
    /// ```
    /// use bbmpc_core::transition::Rls2;
    /// let mut r = Rls2::new([0.0_f64, 0.0], 1e6, 1e6, 1.0);
    /// for x in [0.0, 1.0, 2.0, 3.0] { r.update(x, 0.5 + 2.0 * x); }
    /// assert!((r.theta[0] - 0.5).abs() < 1e-4 && (r.theta[1] - 2.0).abs() < 1e-4);
    /// ```
    pub fn update(&mut self, x: T, y: T) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let phi = [T::one(), x];
        let pphi = [
            self.p[0][0] + self.p[0][1] * x,
            self.p[1][0] + self.p[1][1] * x,
        ];
        let denom = self.forgetting + phi[0] * pphi[0] + phi[1] * pphi[1];
        if denom <= T::zero() || !denom.is_finite() {
            return;
        }
        let gain = [pphi[0] / denom, pphi[1] / denom];
        let err = y - (self.theta[0] + self.theta[1] * x);
        let theta = [self.theta[0] + gain[0] * err, self.theta[1] + gain[1] * err];
        let mut p = self.p;
        for (i, row) in p.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (self.p[i][j] - gain[i] * pphi[j]) / self.forgetting;
            }
        }
        if theta
            .iter()
            .chain(p.iter().flatten())
            .all(|v| v.is_finite())
        {
            self.theta = theta;
            self.p = p;
            self.updates = self.updates.saturating_add(1);
        }
    }
}

impl<T: Real> Transition<T> {
    /// The thesis code's coefficients fitted on a Parrot Bebop. Documented as a preset for
    /// that vehicle; they are not right for other vehicles or for bbmpc's simulator.
    pub fn bebop() -> Self {
        let set = |a: [f64; 3], b: [f64; 3], d: [f64; 3]| RegressionSet {
            dt: a.map(c),
            dy: b.map(c),
            dv: d.map(c),
        };
        Transition::Regression {
            forward: set(
                [0.29214, -0.029929, -0.011755],
                [0.18533, 0.11240, 0.15589],
                [-0.13115, 0.58683, -0.094136],
            ),
            backward: set(
                [0.28162, 0.021950, 0.0064251],
                [-0.049065, 0.15575, 0.19982],
                [0.21017, 0.64337, -0.098452],
            ),
            sideways: set(
                [0.27521, 0.0070686, 0.0026711],
                [-0.0077151, 0.078312, 0.29351],
                [0.064811, -0.27669, -0.10613],
            ),
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            Transition::None => Ok(()),
            Transition::Regression {
                forward,
                backward,
                sideways,
            } => {
                forward.validate()?;
                backward.validate()?;
                sideways.validate()
            }
            Transition::RateLimited(m) => m.validate(),
            Transition::Online {
                duration,
                forgetting,
            } => {
                if finite("duration", *duration)? < T::zero() {
                    return Err(Error::OutOfRange {
                        field: "duration",
                        expected: ">= 0",
                    });
                }
                let f = finite("forgetting", *forgetting)?;
                if !(f > T::zero() && f <= T::one()) {
                    return Err(Error::OutOfRange {
                        field: "forgetting",
                        expected: "0 < forgetting <= 1",
                    });
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fine explicit (Euler, 10⁶ steps) integration of the tilt response and ẍ = G·tanθ − k·ẋ.
    fn simulate(
        m: &RateLimitedTransition<f64>,
        th: f64,
        g: f64,
        k: f64,
        v0: f64,
    ) -> (f64, f64, f64) {
        let total = m.duration(2.0 * th);
        let n = 1_000_000;
        let h = total / n as f64;
        let (mut theta, mut x, mut v) = (th, 0.0, v0);
        for _ in 0..n {
            let a = g * theta.tan() - k * v;
            x += h * v;
            v += h * a;
            let e = -th - theta;
            let mut rate = if m.time_constant > 0.0 {
                e / m.time_constant
            } else {
                e.signum() * 1e12
            };
            if m.max_rate > 0.0 {
                rate = rate.clamp(-m.max_rate, m.max_rate);
            }
            theta = (theta + h * rate).max(-th);
        }
        (total, x, v - v0)
    }

    #[test]
    fn quadrature_matches_integration() {
        for m in [
            RateLimitedTransition {
                max_rate: 6.0,
                time_constant: 0.04,
            },
            RateLimitedTransition {
                max_rate: 6.0,
                time_constant: 0.0,
            },
            RateLimitedTransition {
                max_rate: 0.0,
                time_constant: 0.05,
            },
            RateLimitedTransition {
                max_rate: 2.0,
                time_constant: 0.1,
            },
        ] {
            for &v0 in &[0.0, 2.5, 4.0] {
                let (dt, dx, dv) = simulate(&m, 0.52, 9.81, 1.3, v0);
                let got = m.loss(0.52, 0.52, 9.81, 1.3).at(v0);
                assert!((got.dt - dt).abs() < 1e-12);
                assert!(
                    (got.dx - dx).abs() < 2e-4,
                    "{m:?} v0={v0}: dx {} vs {dx}",
                    got.dx
                );
                assert!(
                    (got.dv - dv).abs() < 2e-4,
                    "{m:?} v0={v0}: dv {} vs {dv}",
                    got.dv
                );
            }
        }
    }

    #[test]
    fn off_is_exactly_zero() {
        let m = RateLimitedTransition {
            max_rate: 0.0_f64,
            time_constant: 0.0,
        };
        assert!(m.loss(0.5, 0.5, 9.81, 1.0).is_zero());
        assert_eq!(LinearLoss::<f64>::zero().at(3.0), TransitionLoss::default());
    }

    #[test]
    fn regression_folds_angle() {
        let Transition::Regression { forward, .. } = Transition::<f64>::bebop() else {
            panic!("bebop preset is a regression")
        };
        let l = forward.at_angle(1.2).at(3.0);
        assert!((l.dt - (0.29214 - 0.029929 * 1.2 - 0.011755 * 3.0)).abs() < 1e-12);
    }
}

#[cfg(test)]
mod rls_tests {
    use super::Rls2;

    /// Ordinary least squares for y = a + b·x (the batch fit).
    fn batch(xs: &[f64], ys: &[f64]) -> [f64; 2] {
        let n = xs.len() as f64;
        let (sx, sy) = (xs.iter().sum::<f64>(), ys.iter().sum::<f64>());
        let sxx = xs.iter().map(|x| x * x).sum::<f64>();
        let sxy = xs.iter().zip(ys).map(|(x, y)| x * y).sum::<f64>();
        let b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
        [(sy - b * sx) / n, b]
    }

    #[test]
    fn rls_converges_to_batch_fit() {
        // Deterministic pseudo-noise.
        // Fixed arrays: these tests also run without `std` (no Vec).
        let xs: [f64; 40] = core::array::from_fn(|i| 1.0 + 0.1 * i as f64);
        let ys: [f64; 40] =
            core::array::from_fn(|i| 0.3 + 0.25 * xs[i] + 0.01 * ((i * 7 % 11) as f64 - 5.0));
        let mut r = Rls2::new([0.0, 0.0], 1e8, 1e8, 1.0);
        for (x, y) in xs.iter().zip(&ys) {
            r.update(*x, *y);
        }
        let b = batch(&xs, &ys);
        assert!(
            (r.theta[0] - b[0]).abs() < 1e-5 && (r.theta[1] - b[1]).abs() < 1e-5,
            "{:?} vs {b:?}",
            r.theta
        );
        assert_eq!(r.updates, 40);
        r.update(f64::NAN, 1.0);
        assert_eq!(r.updates, 40);
    }
}
