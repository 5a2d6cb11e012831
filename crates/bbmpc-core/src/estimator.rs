//! Online estimation of what the vehicle really flies: a horizontal disturbance acceleration
//! per world axis (wind k·w, a tilt-gain bias, a CoG offset), the drag rate k, and vertically
//! the hover thrust (mass × thrust scale, as an acceleration error of the altitude command).
//!
//! An extended Kalman filter on the state `[v_x, v_y, d_x, d_y, k]` (world frame, z up):
//!
//! ```text
//! v⁺ = v + Δ·(u + d − k·v),   d⁺ = d + w_d,   k⁺ = k + w_k
//! ```
//!
//! measured through the velocity. `u` is the acceleration the attitude loop is expected to
//! deliver: the commanded tilt passed through the configured attitude model (the rate-limited
//! lag of [`crate::RateLimitedTransition`], the second-order loop of
//! [`crate::transition::SecondOrderTransition`], or instantaneous), so the flip's own transient
//! is not mistaken for a disturbance. While the expected attitude is still moving toward its command,
//! and for `settle_time` after, only the velocity is corrected: d and k are frozen (the lesson
//! of the online transition fit — learn only from data that excite what is learnt). Estimates
//! are bounded: |d| by a fraction of the full-tilt acceleration, k within a factor of four of
//! the vehicle's.
//!
//! Vertically a separate two-state filter `[v_z, d_z]` (`v_z⁺ = v_z + Δ·(a_z + d_z)`, `a_z` the
//! altitude hold's command) learns the hover-thrust error d_z; the horizontal model uses the
//! vertical acceleration it implies, `(g + a_z + d_z)·tanθ` (climbs and a heavy vehicle alike).
//!
//! Fixed size, no allocation, no loops beyond the fixed 5×5 algebra.

use crate::attitude_delay::AttitudeDelay;
use crate::error::{finite, Error, Result};
use crate::tilt::{Heading, Tilt};
use crate::transition::AttitudeModel;
use crate::vehicle::Vehicle;
use crate::{c, Real};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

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
    /// Bound on the learnt attitude delay beyond the model [s] ([`crate::attitude_delay`]);
    /// 0 = not learnt.
    pub delay_limit: T,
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
            delay_limit: c(0.1),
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
            crate::error::in_range(field, v, 0.0, 1e3, "0 < value <= 1e3")?;
        }
        for (field, v) in [
            ("estimator.disturbance_walk", self.disturbance_walk),
            ("estimator.drag_walk", self.drag_walk),
            ("estimator.drag_prior", self.drag_prior),
            ("estimator.settle_time", self.settle_time),
        ] {
            crate::error::in_range(field, v, 0.0, 1e3, "0 <= value <= 1e3")?;
        }
        crate::error::in_range(
            "estimator.delay_limit",
            self.delay_limit,
            0.0,
            0.5,
            "0 <= delay_limit <= 0.5 s",
        )?;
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
    /// Vertical acceleration error of the altitude command [m/s²] (negative: the vehicle is
    /// heavier, or its thrust weaker, than the model).
    pub vertical_disturbance: T,
    /// Standard deviation of the vertical error estimate [m/s²].
    pub vertical_disturbance_std: T,
    /// The collective thrust that hovers this vehicle [N], from the vertical error.
    pub hover_thrust: T,
    /// How much later than its model the attitude loop acts [s] (negative: earlier).
    pub attitude_delay: T,
    /// Ticks on which d and k learnt (not frozen).
    pub updates: u32,
}

/// The part of [`Estimates`] a control tick uses (see [`Estimator::tick_estimates`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TickEstimates<T> {
    pub disturbance: [T; 2],
    pub drag_rate: T,
    pub vertical_disturbance: T,
    /// The variance of `vertical_disturbance` [m²/s⁴].
    pub vertical_variance: T,
    pub attitude_delay: T,
}

/// A transient the attitude model may get wrong: the expected attitude lags its command by
/// more than this [rad], or jumps by more than this in one tick (instantaneous model). Noisy
/// commands (a few hundredths of a radian) are not transients; flips (0.5–1 rad) are.
const TRANSIENT_TILT: f64 = 0.15;
/// ... or the expected attitude is running at (nearly) the rate limit, i.e. flipping.
const RATE_LIMITED_FRACTION: f64 = 0.9;
/// A typical thrust lag of small multirotors [s] (Crazyflow's Crazyflie: 88 ms).
const THRUST_LAG: f64 = 0.1;
/// Learning pauses while the thrust command is this fraction of g away from its lagged value.
const THRUST_TRANSIENT: f64 = 0.1;
/// Per-tick constants of the second-order attitude model.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SecondOrderStep<T> {
    wn2: T,
    two_zeta_wn: T,
    max_rate: T,
}

/// The drag rate stays within this factor of the vehicle's.
const DRAG_FACTOR: f64 = 4.0;

/// The extended Kalman filter (see the module docs). Part of the controller's per-tick
/// state: copied, updated and committed with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimator<T> {
    x: Vec5<T>,
    p: Mat5<T>,
    /// Vertical filter: [v_z, d_z] and its covariance.
    z: Vector2<T>,
    pz: Matrix2<T>,
    /// The vertical acceleration the last command applies at the expected tilt [m/s²].
    az: T,
    /// The altitude hold's command, low-passed with a typical thrust lag (see `command`).
    az_slow: T,
    started: bool,
    /// Expected (pitch, roll) [rad] delivered by the attitude loop, and their rates [rad/s]
    /// (second-order model only).
    attitude: [T; 2],
    attitude_rate: [T; 2],
    /// The second-order model, if that is the attitude model.
    second_order: Option<SecondOrderStep<T>>,
    /// Expected acceleration in the world frame over the next tick [m/s²].
    accel: [T; 2],
    /// How long the expected attitude has been settled [s].
    settled_for: T,
    updates: u32,
    /// The attitude loop's delay beyond the model, learnt from each transient.
    delay: AttitudeDelay<T>,
    /// Per-tick attitude model: the lag's fraction (1 − e^{−Δ/τ}) and the rate bound (r·Δ).
    lag: T,
    max_step: T,
    config: EstimatorConfig<T>,
    k0: T,
    accel_limit: T,
    mass: T,
    g: T,
}

impl<T: Real> Estimator<T> {
    /// An estimator for `vehicle` at control period `dt` [s]; `attitude` is the inner loop's
    /// model, if known.
    pub fn new(
        vehicle: &Vehicle<T>,
        dt: T,
        attitude: Option<AttitudeModel<T>>,
        config: EstimatorConfig<T>,
    ) -> Self {
        let (first, second_order) = match attitude {
            Some(AttitudeModel::RateLimited(m)) => (Some(m), None),
            Some(AttitudeModel::SecondOrder(m)) => (
                None,
                Some(SecondOrderStep {
                    wn2: m.natural_frequency * m.natural_frequency,
                    two_zeta_wn: c::<T>(2.0) * m.damping * m.natural_frequency,
                    max_rate: m.max_rate,
                }),
            ),
            None => (None, None),
        };
        let (lag, max_step) = match first {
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
        // The expected attitude below leaves out the second-order model's pure delay, which
        // the compensation already counts: the delay learner starts from it.
        let model_delay = match attitude {
            Some(AttitudeModel::SecondOrder(m)) => m.delay,
            _ => T::zero(),
        };
        Estimator {
            x: Vec5::from([T::zero(), T::zero(), T::zero(), T::zero(), k0]),
            p: Mat5::zeros(),
            z: Vector2::zeros(),
            pz: Matrix2::zeros(),
            az: T::zero(),
            az_slow: T::zero(),
            started: false,
            attitude: [T::zero(); 2],
            attitude_rate: [T::zero(); 2],
            second_order,
            accel: [T::zero(); 2],
            settled_for: T::zero(),
            updates: 0,
            delay: AttitudeDelay::new(config.delay_limit, vehicle.max_pitch, model_delay),
            lag,
            max_step,
            config,
            k0,
            accel_limit: a_max * config.disturbance_limit,
            mass: vehicle.mass,
            g: vehicle.g,
        }
    }

    /// The current estimates.
    pub fn estimates(&self) -> Estimates<T> {
        Estimates {
            disturbance: [self.x[2], self.x[3]],
            drag_rate: self.x[4],
            disturbance_std: [self.p[(2, 2)].sqrt_native(), self.p[(3, 3)].sqrt_native()],
            vertical_disturbance: self.z[1],
            vertical_disturbance_std: self.pz[(1, 1)].sqrt_native(),
            hover_thrust: self.hover_thrust(),
            attitude_delay: self.delay.delay(),
            updates: self.updates,
        }
    }

    /// What a control tick plans with: [`Estimator::estimates`] without the standard
    /// deviations (three square roots a tick, software on a Cortex-M4F) and with the
    /// vertical error's variance instead.
    pub(crate) fn tick_estimates(&self) -> TickEstimates<T> {
        TickEstimates {
            disturbance: [self.x[2], self.x[3]],
            drag_rate: self.x[4],
            vertical_disturbance: self.z[1],
            vertical_variance: self.pz[(1, 1)],
            attitude_delay: self.delay.delay(),
        }
    }

    /// m·g²/(g + d_z): in hover the model's thrust m·g yields g + d_z, so the vehicle's
    /// weight is m·g·g/(g + d_z).
    fn hover_thrust(&self) -> T {
        let g = self.g;
        self.mass * g * g / (g + self.z[1])
    }

    /// Whether d and k may learn on this tick.
    fn learning(&self) -> bool {
        self.settled_for >= self.config.settle_time
    }

    /// One tick: predicts across `dt` [s] with the expected acceleration, then corrects with
    /// the measured world-frame velocity `v` [m/s] (z up). With the measured `attitude`
    /// (pitch, roll [rad] in the heading frame of the last command) it also learns the
    /// attitude loop's delay beyond the model ([`crate::attitude_delay`]).
    /// Numerically lost (never seen: a NaN or an infinity anywhere), it keeps the last good
    /// belief.
    pub fn observe(&mut self, v: [T; 3], attitude: Option<[T; 2]>, dt: T) {
        let before = *self;
        if !self.advance_from(&before, v, attitude, dt) {
            *self = before;
        }
    }

    /// [`Estimator::observe`] of `src`'s belief, written into `self`, which must be a copy of
    /// the same estimator (its settings, which no tick changes, are not copied): whether the
    /// belief stayed finite; if not, the caller restores it (the controller's double buffer
    /// has it already). Out of place, the tick copies only what it does not recompute — the
    /// covariance is propagated from `src` straight into `self` — instead of the whole 340 B
    /// (f32) estimator before an update in place (~430 Cortex-M4F instructions a tick).
    // Kept out of line: its 5×5 temporaries would otherwise enlarge the caller's stack frame
    // (the controller's update) by ~800 B whether or not estimation is on.
    #[inline(never)]
    pub(crate) fn advance_from(
        &mut self,
        src: &Self,
        v: [T; 3],
        attitude: Option<[T; 2]>,
        dt: T,
    ) -> bool {
        debug_assert!(self.config == src.config && self.k0 == src.k0 && self.lag == src.lag);
        self.x = src.x;
        self.z = src.z;
        self.pz = src.pz;
        self.az = src.az;
        self.az_slow = src.az_slow;
        self.started = src.started;
        self.attitude = src.attitude;
        self.attitude_rate = src.attitude_rate;
        self.accel = src.accel;
        self.settled_for = src.settled_for;
        self.updates = src.updates;
        self.delay.copy_state_from(&src.delay);
        let cfg = self.config;
        let r = cfg.velocity_noise * cfg.velocity_noise;
        let [vx, vy, vz] = v;
        if !self.started {
            let (sd, sk) = (cfg.disturbance_prior, cfg.drag_prior * self.k0);
            self.x = Vec5::from([vx, vy, T::zero(), T::zero(), self.k0]);
            self.p = Mat5::from_diagonal(&Vec5::from([r, r, sd * sd, sd * sd, sk * sk]));
            self.z = Vector2::new(vz, T::zero());
            self.pz = Matrix2::new(r, T::zero(), T::zero(), sd * sd);
            self.started = true;
            if let Some(measured) = attitude {
                self.delay.observe(false, self.attitude, measured, dt);
            }
            return true;
        }
        let learning = self.learning();
        self.predict(&src.p, dt);
        self.correct([vx, vy], r);
        self.vertical(vz, r, dt);
        self.bound();
        if let Some(measured) = attitude {
            self.delay.observe(!learning, self.attitude, measured, dt);
        }
        // One sum instead of 36 tests: a NaN or an infinity anywhere makes it non-finite
        // (an overflow of finite entries too, which no bounded estimate reaches). Summed over
        // the contiguous storage, in nalgebra's (column-major) order: its `sum()` walks a
        // strided iterator, ~300 Cortex-M4F instructions a tick for these 36 numbers.
        let total = [
            self.x.as_slice(),
            self.p.as_slice(),
            self.z.as_slice(),
            self.pz.as_slice(),
        ]
        .iter()
        .fold(T::zero(), |acc, part| part.iter().fold(acc, |a, &v| a + v))
            + self.delay.delay();
        total.is_finite()
    }

    /// The vertical filter: predict with the altitude command, correct with v_z.
    fn vertical(&mut self, vz: T, r: T, dt: T) {
        let cfg = self.config;
        let k = self.x[4];
        let v = self.z[0];
        self.z[0] = v + dt * (self.az + self.z[1] - k * v);
        let qa = cfg.accel_noise * cfg.accel_noise * dt * dt;
        let qd = cfg.disturbance_walk * cfg.disturbance_walk * dt;
        // P ← F·P·Fᵀ + Q with F = [[1 − kΔ, Δ], [0, 1]], written out (P symmetric).
        let f = T::one() - k * dt;
        let (a, b, d) = (self.pz[(0, 0)], self.pz[(0, 1)], self.pz[(1, 1)]);
        let b1 = f * b + dt * d;
        let a1 = f * (f * a + dt * b) + dt * b1 + qa;
        let d1 = d + qd;
        let s = a1 + r;
        let mut gain = Vector2::new(a1 / s, b1 / s);
        if !self.learning() {
            gain[1] = T::zero();
        }
        self.z += gain * (vz - self.z[0]);
        // Joseph form of the scalar update (as `joseph_update`): M = P − g·P₀ᵀ, then
        // P ← M + (r·g − M₀)·gᵀ.
        let (m00, m01, m11) = (a1 - gain[0] * a1, b1 - gain[0] * b1, d1 - gain[1] * b1);
        let m10 = b1 - gain[1] * a1;
        let u = [r * gain[0] - m00, r * gain[1] - m10];
        let p00 = m00 + u[0] * gain[0];
        let p01 = m01 + u[0] * gain[1];
        let p11 = m11 + u[1] * gain[1];
        self.pz = Matrix2::new(p00, p01, p01, p11);
        if !self.learning() {
            // Frozen, as horizontally: no correlation left to turn into a jump later.
            self.pz[(0, 1)] = T::zero();
            self.pz[(1, 0)] = T::zero();
        }
    }

    /// The prediction across `dt`, the covariance from `p` (the belief it starts from).
    fn predict(&mut self, p: &Mat5<T>, dt: T) {
        let cfg = self.config;
        let k = self.x[4];
        // F = I except rows 0 and 1: ∂v⁺/∂v = 1 − kΔ, ∂v⁺/∂d = Δ, ∂v⁺/∂k = −vΔ.
        let a = T::one() - k * dt;
        let b = [-self.x[0] * dt, -self.x[1] * dt];
        for i in 0..2 {
            let v = self.x[i];
            self.x[i] = v + dt * (self.accel[i] + self.x[2 + i] - k * v);
        }
        let qa = cfg.accel_noise * cfg.accel_noise * dt * dt;
        let qd = cfg.disturbance_walk * cfg.disturbance_walk * dt;
        let qk = cfg.drag_walk * cfg.drag_walk * dt;
        propagate_covariance(p, &mut self.p, a, dt, b, [qa, qa, qd, qd, qk]);
    }

    fn correct(&mut self, v: [T; 2], r: T) {
        // Two scalar updates (x then y): the measurement noise is diagonal, so this equals
        // the joint update and needs no matrix inverse.
        let learning = self.learning();
        if !learning {
            // Frozen: d and k stay as they are, so the velocities carry no information about
            // them. Dropping the correlation the prediction built lets learning resume gently
            // (kept, it turns the first noisy residuals into large jumps of d). Dropped
            // first, the updates below touch only the velocity block.
            for i in 0..2 {
                for j in 2..5 {
                    self.p[(i, j)] = T::zero();
                    self.p[(j, i)] = T::zero();
                }
            }
        }
        for (i, z) in v.iter().enumerate() {
            let s = self.p[(i, i)] + r;
            let mut gain = self.p.column(i) / s;
            if !learning {
                // Frozen: only the velocities take the measurement. (With the correlation
                // dropped above these gains are already 0; written out, the Cortex-M4F tick
                // is 27 instructions cheaper than without.)
                gain[2] = T::zero();
                gain[3] = T::zero();
                gain[4] = T::zero();
            }
            let innovation = *z - self.x[i];
            self.x += gain * innovation;
            if learning {
                joseph_update::<T, 5>(&mut self.p, i, &gain, r);
            } else {
                joseph_update::<T, 2>(&mut self.p, i, &gain, r);
            }
        }
        if learning {
            self.updates = self.updates.saturating_add(1);
        }
    }

    fn bound(&mut self) {
        let lim = self.accel_limit;
        for i in 2..4 {
            self.x[i] = self.x[i].clamp(-lim, lim);
        }
        let f: T = c(DRAG_FACTOR);
        self.x[4] = self.x[4].clamp(self.k0 / f, self.k0 * f);
        // The thrust can be off by at most half the weight either way.
        let half_g = self.g * c(0.5);
        self.z[1] = self.z[1].clamp(-half_g, half_g);
    }

    /// Records the command of this tick — `tilt` in the frame `heading`, with the altitude hold's vertical acceleration `az` [m/s²] — advances the expected
    /// attitude one tick through the attitude model, and derives the acceleration the next
    /// [`Estimator::observe`] predicts with. The thrust yields `g + az + d_z` vertically, so
    /// the horizontal acceleration is `(g + az + d_z)·tanθ` (Eq. 3 with the climb).
    #[inline(never)]
    pub fn command(
        &mut self,
        vehicle: &Vehicle<T>,
        tilt: &Tilt<T>,
        az: T,
        heading: &Heading<T>,
        dt: T,
    ) {
        let mut settled = true;
        let big: T = c(TRANSIENT_TILT);
        let fast = if self.max_step > T::zero() {
            (self.max_step * c(RATE_LIMITED_FRACTION)).min(big)
        } else {
            big
        };
        let cmds = [tilt.pitch, tilt.roll];
        for ((angle, rate), cmd) in self
            .attitude
            .iter_mut()
            .zip(&mut self.attitude_rate)
            .zip(cmds)
        {
            let step = match self.second_order {
                Some(m) => {
                    // Semi-implicit Euler of θ̈ = ωn²(θc − θ) − 2ζωn·θ̇ (ωn·Δ ≪ 1).
                    let acc = m.wn2 * (cmd - *angle) - m.two_zeta_wn * *rate;
                    *rate += acc * dt;
                    if m.max_rate > T::zero() {
                        *rate = rate.clamp(-m.max_rate, m.max_rate);
                    }
                    *rate * dt
                }
                None => {
                    let mut step = (cmd - *angle) * self.lag;
                    if self.max_step > T::zero() {
                        step = step.clamp(-self.max_step, self.max_step);
                    }
                    step
                }
            };
            *angle += step;
            settled &= (cmd - *angle).abs() <= big && step.abs() < fast;
        }
        // A changing thrust command passes through the rotors' lag, which the model does not
        // know: during a climb's start and stop its horizontal effect would be learnt as a
        // disturbance (Crazyflow's forward-up learnt a tailwind and arrived 10 % late). Learn
        // only while the command is steady (a steady offset, e.g. a heavier plant, is fine).
        let lagged = dt / (dt + c(THRUST_LAG));
        self.az_slow += (az - self.az_slow) * lagged;
        settled &= (az - self.az_slow).abs() <= vehicle.g * c(THRUST_TRANSIENT);
        self.settled_for = if settled {
            self.settled_for + dt
        } else {
            T::zero()
        };
        let expected = Tilt::from_angles(self.attitude[0], self.attitude[1]);
        let g = vehicle.g;
        // The thrust is sized for the commanded tilt; at the expected tilt its vertical part
        // differs (a flip from level briefly climbs): the applied vertical acceleration.
        let tilt_ratio = tilt.thrust_factor() / expected.thrust_factor();
        self.az = (g + az) * tilt_ratio - g;
        // What the thrust really does vertically (the hover error included), per g.
        let lift = (g + self.az + self.z[1]) / g;
        let [ax, ay] = expected.accel(g);
        self.accel = heading.to_world([ax * lift, ay * lift]);
    }
}

/// `P ← F·P·Fᵀ + diag(q)` for the filter's F, from `src` into `p`: F is the identity
/// except rows 0 and 1, which are `a·e_i + Δ·e_{2+i} + b_i·e_4`. Written out with P's
/// symmetry, it is ~65 multiply-adds instead of the 250 of two dense 5×5 products (the
/// Cortex-M4F's adaptive tick was dominated by them).
fn propagate_covariance<T: Real>(
    src: &Mat5<T>,
    p: &mut Mat5<T>,
    a: T,
    dt: T,
    b: [T; 2],
    q: [T; 5],
) {
    // The block of d and k (rows and columns 2..5) is unchanged.
    for j in 2..5 {
        for i in 2..5 {
            p[(i, j)] = src[(i, j)];
        }
    }
    // Q = F·P: rows 0 and 1 only (rows 2..5 of F are the identity); each reads only its own
    // row and the unchanged rows 2+i and 4.
    for i in 0..2 {
        for j in 0..5 {
            p[(i, j)] = a * src[(i, j)] + dt * src[(2 + i, j)] + b[i] * src[(4, j)];
        }
    }
    // Q·Fᵀ changes columns 0 and 1. Below row 1 they are Q's rows 0 and 1 transposed (P is
    // symmetric); the top 2×2 block is written out.
    let block = |i: usize, j: usize| a * p[(i, j)] + dt * p[(i, 2 + j)] + b[j] * p[(i, 4)];
    let (p00, p01, p11) = (block(0, 0), block(0, 1), block(1, 1));
    for j in 0..2 {
        for i in 2..5 {
            p[(i, j)] = p[(j, i)];
        }
    }
    p[(0, 0)] = p00;
    p[(0, 1)] = p01;
    p[(1, 0)] = p01;
    p[(1, 1)] = p11;
    for (i, qi) in q.iter().enumerate() {
        p[(i, i)] += *qi;
    }
}

/// The Joseph-form covariance update of a scalar measurement of state `i` with noise `r` and
/// the (possibly frozen, so suboptimal) `gain`: `P ← A·P·Aᵀ + r·g·gᵀ`, `A = I − g·e_iᵀ`.
/// With `M = P − g·P_iᵀ` (P_i its column i, P symmetric) that is `M + (r·g − M_i)·gᵀ`:
/// two rank-one updates of the upper triangle (30 multiply-adds) and its mirror, instead of two
/// dense products (250) and an outer one. Only the leading `N × N` block is updated: the rest
/// is unchanged when the gain is zero beyond `N` and P couples nothing below `N` with beyond
/// it (the frozen filter's velocity block, `N = 2`).
fn joseph_update<T: Real, const N: usize>(p: &mut Mat5<T>, i: usize, gain: &Vec5<T>, r: T) {
    let pi: Vec5<T> = p.column(i).into_owned();
    // M_i = P_i − g·P_ii; the result is symmetric: the upper triangle, then its mirror.
    let pii = pi[i];
    let u: Vec5<T> = Vec5::from_fn(|row, _| r * gain[row] - (pi[row] - gain[row] * pii));
    for row in 0..N {
        for col in row..N {
            p[(row, col)] += u[row] * gain[col] - gain[row] * pi[col];
        }
    }
    for row in 1..N {
        for col in 0..row {
            p[(row, col)] = p[(col, row)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prediction::{propagate, AxisState};
    use crate::transition::RateLimitedTransition;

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
        let model = Some(AttitudeModel::RateLimited(m));
        let mut est = Estimator::new(&veh, dt, model, EstimatorConfig::default());
        let mut plant = Estimator::new(&veh, dt, model, EstimatorConfig::default());
        let mut v = [0.0f64; 2];
        let n = (secs / dt) as usize;
        for i in 0..n {
            let t = i as f64 * dt;
            let z = [
                v[0] + vel_noise * noise(2 * i as u64),
                v[1] + vel_noise * noise(2 * i as u64 + 1),
                0.0,
            ];
            est.observe(z, None, dt);
            let pitch = if t < 0.3 {
                0.0
            } else if t < 1.2 {
                0.5
            } else {
                -0.3
            };
            let (tilt, heading) = (Tilt::from_angles(pitch, 0.1), Heading::new(0.0));
            est.command(&veh, &tilt, 0.0, &heading, dt);
            plant.command(&veh, &tilt, 0.0, &heading, dt);
            for j in 0..2 {
                v[j] = propagate(AxisState::new(0.0, v[j]), plant.accel[j] + d[j], k, dt).velocity;
            }
        }
        est
    }

    /// A symmetric positive definite 5×5 matrix from pseudo-noise.
    fn spd(seed: u64) -> Mat5<f64> {
        let l = Mat5::from_fn(|i, j| noise(seed * 31 + (5 * i + j) as u64));
        l * l.transpose() + Mat5::identity() * 0.1
    }

    #[test]
    fn structured_algebra_equals_the_dense_products() {
        // The written-out covariance steps against the textbook dense formulas, on random
        // covariances, frozen and free gains: equal to 1e-12 (f64 rounding).
        for seed in 0..20u64 {
            let p = spd(seed);
            let (a, dt) = (1.0 - 0.9 / 512.0, 1.0 / 512.0);
            let b = [-3.0 * noise(seed) * dt, 2.0 * noise(seed + 7) * dt];
            let q = [1e-4, 1e-4, 2e-3, 2e-3, 5e-6];
            let mut f = Mat5::<f64>::identity();
            for i in 0..2 {
                f[(i, i)] = a;
                f[(i, 2 + i)] = dt;
                f[(i, 4)] = b[i];
            }
            let dense = f * p * f.transpose() + Mat5::from_diagonal(&Vec5::from(q));
            let mut fast = Mat5::from_element(f64::NAN);
            propagate_covariance(&p, &mut fast, a, dt, b, q);
            assert!((fast - dense).amax() < 1e-12, "predict, seed {seed}");
            for i in 0..2 {
                let r = 4e-4;
                let mut gain = p.column(i) / (p[(i, i)] + r);
                if seed % 2 == 1 {
                    gain[2] = 0.0;
                    gain[3] = 0.0;
                    gain[4] = 0.0;
                }
                let mut a_mat = Mat5::<f64>::identity();
                for row in 0..5 {
                    a_mat[(row, i)] -= gain[row];
                }
                let dense = a_mat * p * a_mat.transpose() + gain * gain.transpose() * r;
                let mut fast = p;
                joseph_update::<f64, 5>(&mut fast, i, &gain, r);
                assert!((fast - dense).amax() < 1e-12, "correct {i}, seed {seed}");
                if seed % 2 == 1 {
                    // Frozen, as `correct` does it: the velocity/rest correlation dropped
                    // first, then only the velocity block updated — the dense result with
                    // that correlation dropped after.
                    let drop = |m: &mut Mat5<f64>| {
                        for v in 0..2 {
                            for j in 2..5 {
                                m[(v, j)] = 0.0;
                                m[(j, v)] = 0.0;
                            }
                        }
                    };
                    let (mut fast, mut dense) = (p, dense);
                    drop(&mut fast);
                    drop(&mut dense);
                    joseph_update::<f64, 2>(&mut fast, i, &gain, r);
                    assert!((fast - dense).amax() < 1e-12, "frozen {i}, seed {seed}");
                }
            }
        }
    }

    #[test]
    fn vertical_filter_equals_the_dense_products() {
        // The written-out 2-state filter against the dense formulas it replaced.
        let veh = vehicle();
        let dt = 1.0 / 512.0;
        for seed in 0..20u64 {
            let mut est = Estimator::new(&veh, dt, None, EstimatorConfig::default());
            est.x[4] = 1.3 + 0.2 * noise(seed);
            est.z = Vector2::new(noise(seed + 1), 0.5 * noise(seed + 2));
            let l = Matrix2::new(
                noise(seed + 3),
                noise(seed + 4),
                noise(seed + 5),
                noise(seed + 6),
            );
            est.pz = l * l.transpose() + Matrix2::identity() * 0.01;
            est.az = noise(seed + 7);
            est.settled_for = if seed % 2 == 0 { 1.0 } else { 0.0 };
            let (r, vz) = (4e-4, 0.3 * noise(seed + 8));
            // Reference: the dense form.
            let cfg = est.config;
            let (k, learning) = (est.x[4], est.learning());
            let mut z = est.z;
            z[0] += dt * (est.az + z[1] - k * z[0]);
            let f = Matrix2::new(1.0 - k * dt, dt, 0.0, 1.0);
            let q = Matrix2::new(
                cfg.accel_noise.powi(2) * dt * dt,
                0.0,
                0.0,
                cfg.disturbance_walk.powi(2) * dt,
            );
            let mut pz = f * est.pz * f.transpose() + q;
            let mut gain = pz.column(0) / (pz[(0, 0)] + r);
            if !learning {
                gain[1] = 0.0;
            }
            z += gain * (vz - z[0]);
            let a = Matrix2::identity() - gain * Vector2::new(1.0, 0.0).transpose();
            pz = a * pz * a.transpose() + gain * gain.transpose() * r;
            if !learning {
                pz[(0, 1)] = 0.0;
                pz[(1, 0)] = 0.0;
            }
            est.vertical(vz, r, dt);
            assert!((est.z - z).amax() < 1e-12, "state, seed {seed}");
            assert!((est.pz - pz).amax() < 1e-12, "covariance, seed {seed}");
        }
    }

    #[test]
    fn converges_to_a_constant_disturbance() {
        let e = run([1.2, -0.7], 0.56 / 0.42, 0.0, 3.0).estimates();
        assert!((e.disturbance[0] - 1.2).abs() < 0.05, "{e:?}");
        assert!((e.disturbance[1] + 0.7).abs() < 0.05, "{e:?}");
        assert!((e.drag_rate - 0.56 / 0.42).abs() < 0.1, "{e:?}");
    }

    #[test]
    fn converges_within_a_second_of_steady_flight_under_noise() {
        // σ = 0.02 m/s velocity noise, a 1.1 m/s wind on a 30 % lighter-drag plant: 512 ticks
        // (1 s) after the flip at 1.2 s settles, d is within 0.15 m/s² and k within 25 %.
        let k = 0.7 * 0.56 / 0.42;
        let d = [k * 1.1, 0.0];
        let e = run(d, k, 0.02, 2.4).estimates();
        assert!((e.disturbance[0] - d[0]).abs() < 0.15, "{e:?} vs {d:?}");
        assert!(e.disturbance[1].abs() < 0.15, "{e:?}");
        assert!((e.drag_rate - k).abs() < 0.25 * k, "{e:?} vs {k}");
        assert!(e.updates > 500, "{e:?}");
    }

    #[test]
    fn frozen_through_flips() {
        // Before the expected attitude settles (the first 0.1 s and each flip) nothing learns.
        let e = run([1.0, 0.0], 0.56 / 0.42, 0.0, 0.05).estimates();
        assert_eq!((e.updates, e.disturbance), (0, [0.0, 0.0]), "{e:?}");
    }

    #[test]
    fn pauses_while_the_thrust_command_changes_and_learns_at_a_steady_offset() {
        // Level flight at rest; the altitude hold steps its command to +0.3 g at 0.5 s and
        // holds it (a heavier plant needs that for the whole flight).
        let veh = vehicle();
        let dt = 1.0 / 512.0;
        let mut est = Estimator::new(&veh, dt, None, EstimatorConfig::default());
        let level = Tilt::from_angles(0.0, 0.0);
        let heading = Heading::new(0.0);
        let updates_at = |est: &mut Estimator<f64>, ticks: u32, az: f64| {
            for _ in 0..ticks {
                est.observe([0.0; 3], None, dt);
                est.command(&veh, &level, az, &heading, dt);
            }
            est.estimates().updates
        };
        let before = updates_at(&mut est, 256, 0.0);
        assert!(before > 100, "learns in steady level flight: {before}");
        // Right after the step the command is far from its lagged value: no learning.
        let just_after = updates_at(&mut est, 40, 0.3 * veh.g);
        assert_eq!(
            just_after,
            before + 1,
            "paused through the thrust transient"
        );
        // Once the lagged command has caught up (and the settle time passed), it learns again.
        let later = updates_at(&mut est, 512, 0.3 * veh.g);
        assert!(later > just_after + 300, "{later} vs {just_after}");
    }

    #[test]
    fn a_numerically_lost_tick_keeps_the_last_good_belief() {
        let veh = vehicle();
        let dt = 1.0 / 512.0;
        let mut est = Estimator::new(&veh, dt, None, EstimatorConfig::default());
        let level = Tilt::from_angles(0.0, 0.0);
        for _ in 0..300 {
            est.observe([0.1, 0.0, 0.0], None, dt);
            est.command(&veh, &level, 0.0, &Heading::new(0.0), dt);
        }
        let good = est;
        // A velocity whose square overflows: the covariance goes infinite.
        est.observe([1.0e300, 0.0, 0.0], None, dt);
        assert_eq!(est, good);
        // The in-place step reports it (the controller then restores from its active copy).
        assert!(!est.advance_from(&est.clone(), [1.0e300, 0.0, 0.0], None, dt));
        let mut fine = good;
        assert!(fine.advance_from(&fine.clone(), [0.1, 0.0, 0.0], None, dt));
    }

    #[test]
    fn bounded_on_adversarial_input() {
        let veh = vehicle();
        let dt = 1.0 / 512.0;
        let mut est = Estimator::new(&veh, dt, None, EstimatorConfig::default());
        let a_max = veh.pitch_accel(veh.max_pitch);
        for i in 0..5000u64 {
            // Velocities jumping by ±1000 m/s, alternating, with a steady command.
            let v = if i % 2 == 0 { 1.0e3 } else { -1.0e3 };
            est.observe([v, -v, v], None, dt);
            est.command(
                &veh,
                &Tilt::from_angles(0.1, -0.1),
                0.0,
                &Heading::new(0.3),
                dt,
            );
            let e = est.estimates();
            assert!(e
                .disturbance
                .iter()
                .all(|d| d.is_finite() && d.abs() <= 0.6 * a_max + 1e-9));
            assert!(e.drag_rate >= veh.drag_rate() / 4.0 && e.drag_rate <= veh.drag_rate() * 4.0);
            assert!(e.vertical_disturbance.abs() <= veh.g / 2.0 + 1e-9);
            assert!(e.hover_thrust.is_finite() && e.hover_thrust > 0.0);
        }
    }

    #[test]
    fn config_is_validated() {
        let bad = [
            EstimatorConfig {
                velocity_noise: 0.0,
                ..EstimatorConfig::default()
            },
            EstimatorConfig {
                drag_walk: f64::NAN,
                ..EstimatorConfig::default()
            },
            EstimatorConfig {
                disturbance_limit: 0.95,
                ..EstimatorConfig::default()
            },
        ];
        let fields: [&str; 3] = [
            "estimator.velocity_noise",
            "estimator.drag_walk",
            "estimator.disturbance_limit",
        ];
        for (cfg, field) in bad.iter().zip(fields) {
            let got = cfg.validate();
            let named = matches!(got, Err(Error::NotPositive { field: f }) | Err(Error::NonFinite { field: f }) | Err(Error::OutOfRange { field: f, .. }) if f == field);
            assert!(named, "{got:?} should name {field}");
        }
        assert_eq!(EstimatorConfig::<f64>::default().validate(), Ok(()));
    }
}
