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
//!   which is done once, at construction, by fixed 8-point Gauss–Legendre quadrature;
//! - [`Transition::Online`] learns them in flight ([`OnlineEstimator`]).
//!
//! A [`Transition`] is what a user configures; [`Transition::compile`] turns it, for one
//! vehicle, into the [`Compensation`] the planner and the controller use.

mod online;
mod rate_limited;
mod regression;
mod second_order;

pub use online::{OnlineEstimator, Rls2, SwitchSnapshot, TransitionMeasurement};
pub use rate_limited::RateLimitedTransition;
pub use regression::RegressionSet;
pub use second_order::SecondOrderTransition;

use crate::axis::{AxisId, PerAxis};
use crate::error::{finite, Error, Result};
use crate::vehicle::Vehicle;
use crate::{c, max, Real};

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
            dt: max(self.dt[0] + self.dt[1] * v_i, T::zero()),
            dx: self.dx[0] + self.dx[1] * v_i,
            dv: self.dv[0] + self.dv[1] * v_i,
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
    /// Losses derived from a second-order inner loop (natural frequency, damping, rate
    /// limit, delay): RotorPy's and the Crazyflie's attitude loops.
    SecondOrder(SecondOrderTransition<T>),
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

impl<T: Real> Transition<T> {
    /// The thesis code's coefficients fitted on a Parrot Bebop. Documented as a preset for
    /// that vehicle; they are not right for other vehicles or for bbmpc's simulator.
    pub fn bebop() -> Self {
        let [forward, backward, sideways] = regression::bebop_sets();
        Transition::Regression {
            forward,
            backward,
            sideways,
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
            Transition::SecondOrder(m) => m.validate(),
            Transition::Online {
                duration,
                forgetting,
            } => {
                crate::error::in_range("duration", *duration, 0.0, 2.0, "0 <= duration <= 2 s")?;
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

    /// The compensation for `vehicle`: losses per axis and direction, the forced-braking
    /// time after a switch, and (for [`Transition::Online`]) the estimator. The transition
    /// is a full flip, from `+θmax` to `−θmax` of the axis' tilt limit.
    ///
    /// ```
    /// use bbmpc_core::{AxisId, RateLimitedTransition, Transition, Vehicle};
    /// let v = Vehicle::new(0.42_f64, 0.56, 0.5, 9.81).unwrap();
    /// let m = RateLimitedTransition { max_rate: 6.0, time_constant: 0.04 };
    /// let comp = Transition::RateLimited(m).compile(&v);
    /// assert_eq!(comp.for_axis(AxisId::X).positive, m.loss(0.5, 0.5, 9.81, v.drag_rate()));
    /// assert_eq!(comp.transition_time(AxisId::Y), m.duration(1.0));
    /// assert!(Transition::None.compile(&v).for_axis(AxisId::X).positive.is_zero());
    /// ```
    pub fn compile(&self, vehicle: &Vehicle<T>) -> Compensation<T> {
        let tilt = PerAxis::new(vehicle.max_pitch, vehicle.max_roll);
        let two: T = c(2.0);
        let full_flip = tilt.map(|t| t * two);
        // Modelled loops: the losses of a full flip and its duration, from the loop's response.
        let from_model = |m: AttitudeModel<T>| {
            let k = vehicle.drag_rate();
            let l = tilt.map(|t| m.loss(t, t, vehicle.g, k));
            (
                l.map(|l| AxisLosses::new(l, l)),
                full_flip.map(|s| m.duration(s)),
            )
        };
        let (losses, transition_time) = match *self {
            Transition::None => (
                PerAxis::splat(AxisLosses::none()),
                PerAxis::splat(T::zero()),
            ),
            Transition::Regression {
                forward,
                backward,
                sideways,
            } => {
                let fx = forward.at_angle(full_flip.x);
                let bx = backward.at_angle(full_flip.x);
                let sy = sideways.at_angle(full_flip.y);
                (
                    PerAxis::new(AxisLosses::new(fx, bx), AxisLosses::new(sy, sy)),
                    PerAxis::new(fx.dt[0].max(T::zero()), sy.dt[0].max(T::zero())),
                )
            }
            Transition::Online { duration, .. } => {
                // Start uncompensated but force braking for `duration`; the RLS fills in Δx, Δv.
                let l = LinearLoss {
                    dt: [duration, T::zero()],
                    ..LinearLoss::zero()
                };
                (
                    PerAxis::splat(AxisLosses::new(l, l)),
                    PerAxis::splat(duration),
                )
            }
            Transition::RateLimited(m) => from_model(AttitudeModel::RateLimited(m)),
            Transition::SecondOrder(m) => from_model(AttitudeModel::SecondOrder(m)),
        };
        Compensation {
            losses,
            transition_time,
            full_flip,
            attitude: self.attitude_model(),
            drag_rate: vehicle.drag_rate(),
            shared: self
                .attitude_model()
                .and_then(|m| shared_flips(&m, vehicle)),
            online: match *self {
                Transition::Online {
                    duration,
                    forgetting,
                } => Some(OnlineEstimator::new(duration, forgetting)),
                _ => None,
            },
        }
    }
}

/// A modelled loop's full flips at [`SHARE_NODES`] of its rate limit, per axis (`None`
/// without a rate limit: a lag alone is the same on every axis).
// Out of line: init-time quadratures, unrolled they cost the firmware flash.
#[inline(never)]
fn shared_flips<T: Real>(
    m: &AttitudeModel<T>,
    vehicle: &Vehicle<T>,
) -> Option<PerAxis<SharedFlips<T>>> {
    let (fast, slow) = (
        m.with_rate_scaled(c(SHARE_NODES[0]))?,
        m.with_rate_scaled(c(SHARE_NODES[1]))?,
    );
    let k = vehicle.drag_rate();
    let tilt = PerAxis::new(vehicle.max_pitch, vehicle.max_roll);
    Some(tilt.map(|t| {
        let flip = t * c(2.0);
        [fast, slow].map(|n| (n.loss(t, t, vehicle.g, k), n.duration(flip)))
    }))
}

/// Direction of a move along an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Direction {
    /// Toward +axis.
    Positive = 0,
    /// Toward −axis.
    Negative = 1,
}

impl Direction {
    /// The direction of a sign (+1 or −1; zero counts as negative, like a non-positive sign).
    pub fn of<T: Real>(sign: T) -> Self {
        if sign > T::zero() {
            Direction::Positive
        } else {
            Direction::Negative
        }
    }
}

/// The losses of one axis, for moves toward +axis and toward −axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisLosses<T> {
    /// Moves toward +axis.
    pub positive: LinearLoss<T>,
    /// Moves toward −axis.
    pub negative: LinearLoss<T>,
}

impl<T: Real> AxisLosses<T> {
    /// From the losses of each direction.
    pub fn new(positive: LinearLoss<T>, negative: LinearLoss<T>) -> Self {
        AxisLosses { positive, negative }
    }

    /// The same losses in both directions.
    pub fn symmetric(loss: LinearLoss<T>) -> Self {
        Self::new(loss, loss)
    }

    /// No compensation.
    pub fn none() -> Self {
        Self::symmetric(LinearLoss::zero())
    }

    /// The losses for a move of sign `dir` (> 0 toward +axis).
    pub fn toward(&self, dir: T) -> &LinearLoss<T> {
        match Direction::of(dir) {
            Direction::Positive => &self.positive,
            Direction::Negative => &self.negative,
        }
    }

    /// The losses of one direction, mutable.
    pub fn toward_mut(&mut self, direction: Direction) -> &mut LinearLoss<T> {
        match direction {
            Direction::Positive => &mut self.positive,
            Direction::Negative => &mut self.negative,
        }
    }

    /// Checks that every coefficient is finite.
    pub fn validate(&self) -> Result<()> {
        for l in [&self.positive, &self.negative] {
            for x in l.dt.iter().chain(l.dx.iter()).chain(l.dv.iter()) {
                finite("transition loss", *x)?;
            }
        }
        Ok(())
    }
}

/// The attitude rate limit of either attitude model: 0 (unlimited) or 0.1…1e4 rad/s.
fn validate_max_rate<T: Real>(max_rate: T) -> Result<()> {
    crate::error::off_or_in_range(
        "max_rate",
        max_rate,
        0.1,
        1e4,
        "0 (unlimited) or 0.1 <= max_rate <= 1e4 rad/s",
    )
    .map(|_| ())
}

/// A model of the inner attitude loop's response, where the transition mode has one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AttitudeModel<T> {
    /// Rate limit and first-order lag.
    RateLimited(RateLimitedTransition<T>),
    /// Second order with rate limit and delay.
    SecondOrder(SecondOrderTransition<T>),
}

impl<T: Real> AttitudeModel<T> {
    /// Losses of a flip from `+from_tilt` to `−to_tilt` (see [`RateLimitedTransition::loss`]).
    pub fn loss(&self, from_tilt: T, to_tilt: T, accel_scale: T, k: T) -> LinearLoss<T> {
        match self {
            AttitudeModel::RateLimited(m) => m.loss(from_tilt, to_tilt, accel_scale, k),
            AttitudeModel::SecondOrder(m) => m.loss(from_tilt, to_tilt, accel_scale, k),
        }
    }

    /// The same loop with its rate limit scaled by `share` in (0, 1) (one axis' part of a
    /// rotation shared with the other); `None` without a rate limit or for a share of 1.
    pub fn with_rate_scaled(&self, share: T) -> Option<Self> {
        let ok = |r: T| r > T::zero() && share > T::zero() && share < T::one();
        match *self {
            AttitudeModel::RateLimited(m) if ok(m.max_rate) => {
                Some(AttitudeModel::RateLimited(RateLimitedTransition {
                    max_rate: m.max_rate * share,
                    ..m
                }))
            }
            AttitudeModel::SecondOrder(m) if ok(m.max_rate) => {
                Some(AttitudeModel::SecondOrder(SecondOrderTransition {
                    max_rate: m.max_rate * share,
                    ..m
                }))
            }
            _ => None,
        }
    }

    /// Modelled duration of a transition of size `step` [rad].
    pub fn duration(&self, step: T) -> T {
        match self {
            AttitudeModel::RateLimited(m) => m.duration(step),
            AttitudeModel::SecondOrder(m) => m.duration(step),
        }
    }

    /// The first two moments of the tilt error's decay after a step of `step` [rad] toward
    /// a held command, per radian of step: `(∫ê dt, ∫t·ê dt)` [s, s²], ê = error / step.
    ///
    /// They are what a level-out costs (see [`crate::Controller`]'s stop): commanding level
    /// from a braking acceleration `a`, the vehicle still loses `a·∫ê` of speed and covers
    /// `a·∫t·ê` of distance after its speed is gone, to first order in the tilt. Read as
    /// the response's delay distribution, the moments of loops in series add (mean and
    /// variance): a pure delay `D` gives `(D, D²/2)`, a first-order lag `τ` gives `(τ, τ²)`,
    /// a ramp of `R` seconds `(R/2, R²/6)`, the linear second-order loop
    /// `(2ζ/ωn, (4ζ² − 1)/ωn²)`.
    ///
    /// ```
    /// use bbmpc_core::{AttitudeModel, RateLimitedTransition};
    /// let lag = AttitudeModel::RateLimited(RateLimitedTransition { max_rate: 0.0_f64, time_constant: 0.05 });
    /// let (m0, m1) = lag.step_moments(0.5);
    /// assert!((m0 - 0.05).abs() < 1e-12 && (m1 - 0.0025).abs() < 1e-12);
    /// ```
    pub fn step_moments(&self, step: T) -> (T, T) {
        let step = step.max(T::zero());
        match self {
            AttitudeModel::RateLimited(m) => m.step_moments(step),
            AttitudeModel::SecondOrder(m) => m.step_moments(step),
        }
    }

    /// Effective delay [s] of the response to a tilt step of `step` [rad].
    pub fn effective_delay(&self, step: T) -> T {
        match self {
            AttitudeModel::RateLimited(m) => {
                let ramp = if m.max_rate > T::zero() {
                    step / (m.max_rate * c(2.0))
                } else {
                    T::zero()
                };
                ramp + m.time_constant
            }
            AttitudeModel::SecondOrder(m) => m.effective_delay(step),
        }
    }
}

impl<T: Real> Transition<T> {
    /// The attitude model this mode carries, if any (the estimator predicts with it).
    pub fn attitude_model(&self) -> Option<AttitudeModel<T>> {
        match *self {
            Transition::RateLimited(m) => Some(AttitudeModel::RateLimited(m)),
            Transition::SecondOrder(m) => Some(AttitudeModel::SecondOrder(m)),
            _ => None,
        }
    }
}

/// The rate shares, besides 1, at which a modelled loop's shared-flip losses are compiled
/// (see [`Compensation::for_shared_flip`]).
const SHARE_NODES: [f64; 2] = [2.0 / 3.0, 0.5];

/// The losses and duration of a full flip at each of [`SHARE_NODES`].
type SharedFlips<T> = [(LinearLoss<T>, T); 2];

/// The band of drag rates, relative to the model's, in which a modelled loop's compiled
/// losses stand (see [`Compensation::for_axis_at`]).
const DRAG_BAND: f64 = 0.1;

/// A [`Transition`] compiled for one vehicle (see [`Transition::compile`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensation<T> {
    losses: PerAxis<AxisLosses<T>>,
    /// How long braking is forced at full tilt after the switch, per axis [s].
    transition_time: PerAxis<T>,
    /// Size of a full flip, ±θmax, per axis [rad].
    full_flip: PerAxis<T>,
    /// The attitude model, where one is known.
    attitude: Option<AttitudeModel<T>>,
    /// The drag rate the losses were compiled at [1/s].
    drag_rate: T,
    /// A modelled, rate-limited loop's full flips at [`SHARE_NODES`] of its rate, per axis.
    shared: Option<PerAxis<SharedFlips<T>>>,
    online: Option<OnlineEstimator<T>>,
}

impl<T: Real> Compensation<T> {
    /// The losses of `axis` (with [`Transition::Online`], the current estimates).
    pub fn for_axis(&self, axis: AxisId) -> &AxisLosses<T> {
        &self.losses[axis]
    }

    /// The losses of `axis` for a vehicle whose drag rate is `k` [1/s] (the estimate), if
    /// they differ from [`Compensation::for_axis`]'s. A modelled loop's losses are compiled at
    /// the vehicle's drag rate; what the switch speed v loses to drag over the rotation,
    /// φ1(k, Δt)·v of distance and (e^{−kΔt} − 1)·v of speed, is most of the loss at speed,
    /// so those terms follow `k` (off-model with 25 % less drag a 4 m/s switch otherwise kept
    /// 0.3 m/s the plan did not expect and overshot by 8 cm). Measured losses (regression,
    /// online) do not change.
    pub fn for_axis_at(&self, axis: AxisId, k: T) -> Option<AxisLosses<T>> {
        // Within the estimator's usual error of the model's drag rate (in an independent
        // simulator whose drag is not linear, 5 %) the model's losses stand; beyond it the
        // estimate counts, less that band (continuous in k).
        let band = self.drag_rate * c(DRAG_BAND);
        let off = k - self.drag_rate;
        if self.attitude.is_none() || off.abs() <= band {
            return None;
        }
        let k = if off > T::zero() { k - band } else { k + band };
        let mut losses = self.losses[axis];
        // One flip duration for both directions (a modelled loop is symmetric).
        let decay = -(-(k * losses.positive.dt[0])).exp_m1_native();
        for l in [&mut losses.positive, &mut losses.negative] {
            l.dx[1] = decay / k;
            l.dv[1] = -decay;
        }
        Some(losses)
    }

    /// The losses and the duration [s] of a full flip of `axis` made together with a flip of
    /// the other axis, when the attitude loop turns the tilt as one rotation (see
    /// [`crate::ControllerConfig::coupled_tilt`]): the rotation is then `full/share` for this
    /// axis' full flip, and the loop's rate limit bounds it, so this axis flips with
    /// `share`·r (the lag is the same on every axis). `share` is taken within [0.5, 1) (the
    /// other flip at most √3 times this one). `k` [1/s] is the drag rate, within the band of
    /// [`Compensation::for_axis_at`]. `None` if nothing changes: no modelled loop, no rate
    /// limit, or a share of 1.
    ///
    /// No quadrature per tick: the losses are compiled at shares 1, 2/3 and 1/2 and
    /// interpolated quadratically in 1/share (the ramp's duration is linear in it; within
    /// 1 mm and 1 mm/s of the integrated loss, `tests/coupled.rs`); the terms in the switch
    /// speed are exact functions of the interpolated duration.
    pub fn for_shared_flip(&self, axis: AxisId, k: T, share: T) -> Option<(AxisLosses<T>, T)> {
        let [(n1, d1), (n2, d2)] = self.shared.as_ref()?[axis];
        // A share of 1 (or not a number) changes nothing.
        if share.partial_cmp(&T::one()) != Some(core::cmp::Ordering::Less) {
            return None;
        }
        let u = T::one() / share.max(c(SHARE_NODES[1]));
        let (one, three_halves, two): (T, T, T) = (T::one(), c(1.5), c(2.0));
        // Lagrange weights through u = 1, 3/2, 2.
        let w0 = two * (u - three_halves) * (u - two);
        let w1 = -c::<T>(4.0) * (u - one) * (u - two);
        let w2 = two * (u - one) * (u - three_halves);
        let base = self.losses[axis].positive;
        let at = |a: T, b: T, d: T| w0 * a + w1 * b + w2 * d;
        let total = at(base.dt[0], n1.dt[0], n2.dt[0]);
        let band = self.drag_rate * c(DRAG_BAND);
        let off = k - self.drag_rate;
        let k = self.drag_rate + off - off.clamp(-band, band);
        let decay = -(-(k * total)).exp_m1_native();
        let loss = LinearLoss {
            dt: [total, T::zero()],
            dx: [at(base.dx[0], n1.dx[0], n2.dx[0]), decay / k],
            dv: [at(base.dv[0], n1.dv[0], n2.dv[0]), -decay],
        };
        let duration = at(self.transition_time[axis], d1, d2);
        Some((AxisLosses::symmetric(loss), duration))
    }

    /// The losses of both axes.
    pub fn losses(&self) -> &PerAxis<AxisLosses<T>> {
        &self.losses
    }

    /// How long braking is forced at full tilt after a switch along `axis` [s].
    pub fn transition_time(&self, axis: AxisId) -> T {
        self.transition_time[axis]
    }

    /// Whether the losses are learnt in flight.
    pub fn is_online(&self) -> bool {
        self.online.is_some()
    }

    /// Effective delay [s] of the attitude response to a tilt step of `step` [rad] along
    /// `axis`: with the rate-limited model, the centroid of the ramp (step/2r) plus the lag
    /// τ; otherwise the centroid of a ramp lasting the full flip's transition time, scaled to
    /// this step (none without compensation).
    pub fn flip_delay(&self, step: T, axis: AxisId) -> T {
        match self.attitude {
            Some(m) => m.effective_delay(step),
            None => {
                self.transition_time[axis] * c(0.5) * (step / self.full_flip[axis]).min(T::one())
            }
        }
    }

    /// Feeds one measured transition to the online estimator (no-op in the other modes).
    pub fn learn(&mut self, measurement: &TransitionMeasurement<T>) {
        if let Some(online) = self.online.as_mut() {
            online.learn(measurement, &mut self.losses);
        }
    }
}
