//! Online estimation of what the vehicle really flies: a horizontal disturbance acceleration
//! per world axis (wind k·w, a tilt-gain bias, a CoG offset) and the drag rate k.
//!
//! An extended Kalman filter on the state `[v_x, v_y, d_x, d_y, k]` (world frame, z up):
//!
//! ```text
//! v⁺ = v + Δ·(u + d − k·v),   d⁺ = d + w_d,   k⁺ = k + w_k
//! ```
//!
//! measured through the velocity. `u` is the acceleration the attitude loop is expected to
//! deliver: the commanded tilt passed through the configured attitude model (the rate-limited
//! lag of [`crate::RateLimitedTransition`], or instantaneous), so the flip's own transient is not
//! mistaken for a disturbance. While the expected attitude is still moving toward its command,
//! and for `settle_time` after, only the velocity is corrected: d and k are frozen (the lesson
//! of the online transition fit — learn only from data that excite what is learnt). Estimates
//! are bounded: |d| by a fraction of the full-tilt acceleration, k within a factor of four of
//! the vehicle's.
//!
//! Fixed size, no allocation, no loops beyond the fixed 5×5 algebra.

use crate::error::{finite, Error, Result};
use crate::transition::RateLimitedTransition;
use crate::vehicle::Vehicle;
use crate::{c, Real};
use nalgebra::{SMatrix, SVector};

type Vec5<T> = SVector<T, 5>;
type Mat5<T> = SMatrix<T, 5, 5>;

/// Estimator settings (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig<T> {
    /// Whether the controller estimates and uses d and k at all.
    pub enabled: bool,
    /// Standard deviation of the measured velocity [m/s].
    pub velocity_noise: T,
    /// Standard deviation of the unmodelled acceleration [m/s²] (gusts, attitude-model error).
    pub accel_noise: T,
    /// Random walk of the disturbance [m/s²/√s]: how fast the wind may change.
    pub disturbance_walk: T,
    /// Prior standard deviation of the disturbance [m/s²].
    pub disturbance_prior: T,
    /// Random walk of the drag rate [1/s/√s]; 0 keeps k at the vehicle's (d only).
    pub drag_walk: T,
    /// Prior standard deviation of the drag rate, relative to the vehicle's (0.3 = 30 %).
    pub drag_prior: T,
    /// Bound on |d| as a fraction of the full-tilt acceleration, in (0, 0.9].
    pub disturbance_limit: T,
    /// How long the expected attitude must have settled before d and k learn [s].
    pub settle_time: T,
}

impl<T: Real> Default for EstimatorConfig<T> {
    fn default() -> Self {
        EstimatorConfig {
            enabled: true,
            velocity_noise: c(0.02),
            accel_noise: c(0.3),
            disturbance_walk: c(0.3),
            disturbance_prior: c(1.0),
            drag_walk: c(0.05),
            drag_prior: c(0.3),
            disturbance_limit: c(0.6),
            settle_time: c(0.1),
        }
    }
}

impl<T: Real> EstimatorConfig<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("estimator.velocity_noise", self.velocity_noise),
            ("estimator.accel_noise", self.accel_noise),
            ("estimator.disturbance_prior", self.disturbance_prior),
        ] {
            if finite(field, v)? <= T::zero() {
                return Err(Error::NotPositive { field });
            }
        }
        for (field, v) in [
            ("estimator.disturbance_walk", self.disturbance_walk),
            ("estimator.drag_walk", self.drag_walk),
            ("estimator.drag_prior", self.drag_prior),
            ("estimator.settle_time", self.settle_time),
        ] {
            if finite(field, v)? < T::zero() {
                return Err(Error::OutOfRange {
                    field,
                    expected: ">= 0",
                });
            }
        }
        let lim = finite("estimator.disturbance_limit", self.disturbance_limit)?;
        if !(lim > T::zero() && lim <= c(0.9)) {
            return Err(Error::OutOfRange {
                field: "estimator.disturbance_limit",
                expected: "0 < disturbance_limit <= 0.9",
            });
        }
        Ok(())
    }
}

/// What the estimator believes now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimates<T> {
    /// Disturbance acceleration per world axis (x, y) [m/s²].
    pub disturbance: [T; 2],
    /// Drag rate k [1/s].
    pub drag_rate: T,
    /// Standard deviation of each disturbance estimate [m/s²].
    pub disturbance_std: [T; 2],
    /// Ticks on which d and k learnt (not frozen).
    pub updates: u32,
}

/// The expected attitude counts as settled while it moves slower than this [rad/s] (a flip
/// runs at the rate limit, several rad/s; noise-driven hold commands move it ~0.3 rad/s) ...
const SETTLED_RATE: f64 = 1.0;
/// ... and lags its command by less than this [rad].
const SETTLED_TILT: f64 = 0.05;
/// The drag rate stays within this factor of the vehicle's.
const DRAG_FACTOR: f64 = 4.0;

/// The extended Kalman filter (see the module docs). Part of the controller's per-tick
/// state: copied, updated and committed with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimator<T> {
    x: Vec5<T>,
    p: Mat5<T>,
    started: bool,
    /// Expected (pitch, roll) [rad] delivered by the attitude loop.
    attitude: [T; 2],
    /// Expected acceleration in the world frame over the next tick [m/s²].
    accel: [T; 2],
    /// How long the expected attitude has been settled [s].
    settled_for: T,
    updates: u32,
    /// Per-tick attitude model: the lag's fraction (1 − e^{−Δ/τ}) and the rate bound (r·Δ).
    lag: T,
    max_step: T,
    config: EstimatorConfig<T>,
    k0: T,
    accel_limit: T,
}

impl<T: Real> Estimator<T> {
    /// An estimator for `vehicle` at control period `dt` [s]; `attitude` is the inner loop's
    /// model, if known.
    pub fn new(
        vehicle: &Vehicle<T>,
        dt: T,
        attitude: Option<RateLimitedTransition<T>>,
        config: EstimatorConfig<T>,
    ) -> Self {
        let (lag, max_step) = match attitude {
            Some(m) => (
                if m.time_constant > T::zero() {
                    -(-(dt / m.time_constant)).exp_m1()
                } else {
                    T::one()
                },
                if m.max_rate > T::zero() {
                    m.max_rate * dt
                } else {
                    T::zero()
                },
            ),
            None => (T::one(), T::zero()),
        };
        let k0 = vehicle.drag_rate();
        let a_max = vehicle.pitch_accel(vehicle.max_pitch);
        Estimator {
            x: Vec5::from([T::zero(), T::zero(), T::zero(), T::zero(), k0]),
            p: Mat5::zeros(),
            started: false,
            attitude: [T::zero(); 2],
            accel: [T::zero(); 2],
            settled_for: T::zero(),
            updates: 0,
            lag,
            max_step,
            config,
            k0,
            accel_limit: a_max * config.disturbance_limit,
        }
    }

    /// The current estimates.
    pub fn estimates(&self) -> Estimates<T> {
        Estimates {
            disturbance: [self.x[2], self.x[3]],
            drag_rate: self.x[4],
            disturbance_std: [self.p[(2, 2)].sqrt(), self.p[(3, 3)].sqrt()],
            updates: self.updates,
        }
    }

    /// Whether d and k may learn on this tick.
    fn learning(&self) -> bool {
        self.settled_for >= self.config.settle_time
    }

    /// One tick: predicts across `dt` [s] with the expected acceleration, then corrects with
    /// the measured world-frame horizontal velocity `v` [m/s].
    pub fn observe(&mut self, v: [T; 2], dt: T) {
        let cfg = self.config;
        let r = cfg.velocity_noise * cfg.velocity_noise;
        if !self.started {
            let (sd, sk) = (cfg.disturbance_prior, cfg.drag_prior * self.k0);
            self.x = Vec5::from([v[0], v[1], T::zero(), T::zero(), self.k0]);
            self.p = Mat5::from_diagonal(&Vec5::from([r, r, sd * sd, sd * sd, sk * sk]));
            self.started = true;
            return;
        }
        let before = (self.x, self.p);
        self.predict(dt);
        self.correct(v, r);
        self.bound();
        if !(self.x.iter().all(|x| x.is_finite()) && self.p.iter().all(|x| x.is_finite())) {
            // Numerically lost (never seen): keep the last good belief.
            (self.x, self.p) = before;
        }
    }

    fn predict(&mut self, dt: T) {
        let cfg = self.config;
        let k = self.x[4];
        let mut f = Mat5::<T>::identity();
        for i in 0..2 {
            let v = self.x[i];
            self.x[i] = v + dt * (self.accel[i] + self.x[2 + i] - k * v);
            f[(i, i)] = T::one() - k * dt;
            f[(i, 2 + i)] = dt;
            f[(i, 4)] = -v * dt;
        }
        let qa = cfg.accel_noise * cfg.accel_noise * dt * dt;
        let qd = cfg.disturbance_walk * cfg.disturbance_walk * dt;
        let qk = cfg.drag_walk * cfg.drag_walk * dt;
        let q = Mat5::from_diagonal(&Vec5::from([qa, qa, qd, qd, qk]));
        self.p = f * self.p * f.transpose() + q;
    }

    fn correct(&mut self, v: [T; 2], r: T) {
        // Two scalar updates (x then y): the measurement noise is diagonal, so this equals
        // the joint update and needs no matrix inverse.
        let learning = self.learning();
        for (i, z) in v.iter().enumerate() {
            let s = self.p[(i, i)] + r;
            let mut gain = self.p.column(i) / s;
            if !learning {
                // Frozen: only the velocities take the measurement.
                gain[2] = T::zero();
                gain[3] = T::zero();
                gain[4] = T::zero();
            }
            let innovation = *z - self.x[i];
            self.x += gain * innovation;
            // Joseph form: valid for the frozen (suboptimal) gain too, and keeps P symmetric.
            let mut a = Mat5::<T>::identity();
            for row in 0..5 {
                a[(row, i)] -= gain[row];
            }
            self.p = a * self.p * a.transpose() + gain * gain.transpose() * r;
        }
        if learning {
            self.updates = self.updates.saturating_add(1);
        } else {
            // Frozen: d and k stay as they are, so the velocities carry no information about
            // them. Dropping the correlation the prediction built lets learning resume gently
            // (kept, it turns the first noisy residuals into large jumps of d).
            for i in 0..2 {
                for j in 2..5 {
                    self.p[(i, j)] = T::zero();
                    self.p[(j, i)] = T::zero();
                }
            }
        }
    }

    fn bound(&mut self) {
        let lim = self.accel_limit;
        for i in 2..4 {
            self.x[i] = self.x[i].clamp(-lim, lim);
        }
        let f: T = c(DRAG_FACTOR);
        self.x[4] = self.x[4].clamp(self.k0 / f, self.k0 * f);
    }

    /// Records the command of this tick (pitch and roll [rad] in the heading frame at `yaw`):
    /// advances the expected attitude one tick through the attitude model and derives the
    /// acceleration the next [`Estimator::observe`] predicts with.
    pub fn command(&mut self, vehicle: &Vehicle<T>, pitch: T, roll: T, yaw: T, dt: T) {
        let mut settled = true;
        for (angle, cmd) in self.attitude.iter_mut().zip([pitch, roll]) {
            let mut step = (cmd - *angle) * self.lag;
            if self.max_step > T::zero() {
                step = step.clamp(-self.max_step, self.max_step);
            }
            *angle += step;
            settled &=
                (cmd - *angle).abs() <= c(SETTLED_TILT) && step.abs() <= c::<T>(SETTLED_RATE) * dt;
        }
        self.settled_for = if settled {
            self.settled_for + dt
        } else {
            T::zero()
        };
        let [th, ph] = self.attitude;
        let ah = [vehicle.pitch_accel(th), vehicle.roll_accel(ph, th)];
        let (s, co) = yaw.sin_cos();
        // Heading → world frame (rotate by +yaw).
        self.accel = [co * ah[0] - s * ah[1], s * ah[0] + co * ah[1]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prediction::{propagate, AxisState};

    fn vehicle() -> Vehicle<f64> {
        Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap()
    }

    /// Deterministic pseudo-noise in [−1, 1] (no_std tests: no rand).
    fn noise(i: u64) -> f64 {
        let x = (i
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407)
            >> 11) as f64;
        2.0 * (x / (1u64 << 53) as f64) - 1.0
    }

    /// Flies the expected-attitude plant exactly (the same attitude law) under a constant
    /// disturbance `d` and drag `k`, with a pitch command that steps at 0.3 s and 1.2 s,
    /// feeding the estimator; returns it after `secs`.
    fn run(d: [f64; 2], k: f64, vel_noise: f64, secs: f64) -> Estimator<f64> {
        let veh = vehicle();
        let dt = 1.0 / 512.0;
        let m = RateLimitedTransition {
            max_rate: 6.0,
            time_constant: 0.04,
        };
        let mut est = Estimator::new(&veh, dt, Some(m), EstimatorConfig::default());
        let mut plant = Estimator::new(&veh, dt, Some(m), EstimatorConfig::default());
        let mut v = [0.0f64; 2];
        let n = (secs / dt) as usize;
        for i in 0..n {
            let t = i as f64 * dt;
            let z = [
                v[0] + vel_noise * noise(2 * i as u64),
                v[1] + vel_noise * noise(2 * i as u64 + 1),
            ];
            est.observe(z, dt);
            let pitch = if t < 0.3 {
                0.0
            } else if t < 1.2 {
                0.5
            } else {
                -0.3
            };
            est.command(&veh, pitch, 0.1, 0.0, dt);
            plant.command(&veh, pitch, 0.1, 0.0, dt);
            for j in 0..2 {
                v[j] = propagate(AxisState::new(0.0, v[j]), plant.accel[j] + d[j], k, dt).velocity;
            }
        }
        est
    }

    #[test]
    fn converges_to_a_constant_disturbance() {
        let e = run([1.2, -0.7], 0.56 / 0.42, 0.0, 3.0).estimates();
        assert!((e.disturbance[0] - 1.2).abs() < 0.05, "{e:?}");
        assert!((e.disturbance[1] + 0.7).abs() < 0.05, "{e:?}");
        assert!((e.drag_rate - 0.56 / 0.42).abs() < 0.1, "{e:?}");
    }
}
