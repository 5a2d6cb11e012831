//! How much later than its model the attitude loop really acts: an effective delay δ [s],
//! learnt from the measured attitude over each transient (a flip, a move's first tilt).
//!
//! If the attitude lags the expected one by δ, `θ(t) = θ_model(t − δ)`, then over a transient
//! in which the expected attitude changes by Δθ the measured one falls behind by
//! `∫((θ − θ₀) − (θ_model − θ_model,0)) dt = −δ·Δθ`, both counted from where they were when
//! it began (so a steady bias of the attitude estimate is no delay). Each transient is one
//! least-squares sample over both axes,
//!
//! ```text
//! δ_i = −Σ_axes Δθ·∫((θ − θ₀) − (θ_model − θ_model,0)) dt / Σ_axes Δθ²
//! ```
//!
//! and samples are averaged with their weights Σ Δθ² against a prior of δ = 0, with bounded
//! memory. The delay seen this way holds the transport latency, a slower or faster loop and
//! a rate limit, whatever the model got wrong about them. (From the velocity alone δ is
//! confounded with the wind and drag the estimator has not learnt yet at a move's first tilt:
//! tried, its error was ~10 ms, as large as the delays.)
//!
//! The controller predicts its measured state across δ beside the configured latency, so a
//! flip that will start late is commanded early: a slower attitude loop plus unknown latency
//! made the braking flip ~50 ms late off-model and overshot by 0.2 m.

use crate::{c, Real};

/// Transients whose Σ Δθ² is below this fraction of the full tilt squared carry too little
/// signal (hold corrections, noise).
const MIN_WEIGHT: f64 = 0.1;
/// Weight of the prior δ = 0, in full tilts (a little: the first sample decides).
const PRIOR_WEIGHT: f64 = 0.02;
/// A transient longer than this [s] is not a flip (commands that keep changing): dropped.
const MAX_WINDOW: f64 = 1.0;
/// Memory: the accumulated weight is capped at this many full tilts, so a changed vehicle (a
/// new battery, a payload) is relearnt within a few moves.
const MAX_WEIGHT: f64 = 8.0;

/// A transient being recorded (heading frame, pitch then roll).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Window<T> {
    /// Whether a transient is being recorded.
    open: bool,
    /// The expected attitude when it began [rad].
    start: [T; 2],
    /// Measured minus expected attitude when it began [rad].
    offset: [T; 2],
    /// ∫(θ − θ_model) dt since [rad·s].
    residual: [T; 2],
    /// How long the transient has lasted [s].
    age: T,
}

/// The delay learner (see the module docs). Fixed size; no loops beyond the two axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeDelay<T> {
    /// Bound on |δ| [s]; 0 disables learning (δ stays 0).
    limit: T,
    /// Full tilt squared [rad²]: the unit of the weights.
    unit: T,
    /// The delay the model already has but the expected attitude leaves out [s].
    known: T,
    /// The learnt delay beyond `known` [s].
    delay: T,
    weight: T,
    window: Window<T>,
    /// The expected and measured attitude of the previous tick (a window's starting point).
    last_expected: [T; 2],
    last_measured: [T; 2],
    /// Whether `last_*` hold a tick yet.
    primed: bool,
}

impl<T: Real> AttitudeDelay<T> {
    /// A learner bounded to |δ| ≤ `limit` [s] (0: off) for a vehicle tilting at most
    /// `max_tilt` [rad], whose expected attitudes leave out a pure delay `known` [s] that the
    /// model has (and the compensation counts): δ is what the loop lags beyond it.
    pub fn new(limit: T, max_tilt: T, known: T) -> Self {
        let unit = max_tilt * max_tilt;
        AttitudeDelay {
            limit,
            unit,
            known,
            delay: T::zero(),
            weight: unit * c(PRIOR_WEIGHT),
            window: Window {
                open: false,
                start: [T::zero(); 2],
                offset: [T::zero(); 2],
                residual: [T::zero(); 2],
                age: T::zero(),
            },
            last_expected: [T::zero(); 2],
            last_measured: [T::zero(); 2],
            primed: false,
        }
    }

    /// The current estimate [s].
    pub fn delay(&self) -> T {
        self.delay
    }

    /// What `src`, a copy of the same learner, has learnt: the learner's state without its
    /// settings (the estimator's double buffer copies only that each tick). Field by field:
    /// a whole-struct copy is a 72 B `memcpy` on a Cortex-M4F (~100 instructions).
    pub(crate) fn copy_state_from(&mut self, src: &Self) {
        self.delay = src.delay;
        self.weight = src.weight;
        self.window = src.window;
        self.last_expected = src.last_expected;
        self.last_measured = src.last_measured;
        self.primed = src.primed;
    }

    /// One tick: `transient` whether the expected attitude is moving (or just settled),
    /// `expected` the model's attitude for this tick and `measured` the vehicle's [rad]
    /// (pitch, roll in the heading frame), `dt` the tick [s]. A transient's sample is taken
    /// when the model's attitude has settled (the estimator's settle time after it): a slower
    /// loop's last, slow approach is left out, as it matters less the larger the flip (the
    /// lag term r·τ²/(2Δθ) of a rate-limited loop's mean delay halves from a move's first
    /// tilt to a full reversal; `bbmpc offmodel -n 50`: overshoot max 0.056 m, 0.13 m when
    /// that tail was waited for).
    pub fn observe(&mut self, transient: bool, expected: [T; 2], measured: [T; 2], dt: T) {
        let previous = core::mem::replace(&mut self.last_expected, expected);
        let previous_measured = core::mem::replace(&mut self.last_measured, measured);
        // The first tick only records where the attitudes are (a window's starting point).
        if self.limit <= T::zero() || !core::mem::replace(&mut self.primed, true) {
            return;
        }
        let w = &mut self.window;
        if !transient {
            if w.open && w.age <= c(MAX_WINDOW) {
                let done = *w;
                self.learn(&done, previous);
            }
            self.window.open = false;
            return;
        }
        if !w.open {
            w.open = true;
            w.start = previous;
            w.offset = [
                previous_measured[0] - previous[0],
                previous_measured[1] - previous[1],
            ];
            w.residual = [T::zero(); 2];
            w.age = T::zero();
        }
        for (r, (m, e)) in w.residual.iter_mut().zip(measured.iter().zip(&expected)) {
            *r += dt * (*m - *e);
        }
        w.age += dt;
    }

    /// Folds a finished transient, whose expected attitude settled at `end`, into the
    /// estimate if it excited the delay enough. Both responses count from where they were
    /// when it began, so a steady bias of the attitude estimate is not taken for a delay.
    fn learn(&mut self, w: &Window<T>, end: [T; 2]) {
        let (mut num, mut weight) = (T::zero(), T::zero());
        for (i, e) in end.iter().enumerate() {
            let change = *e - w.start[i];
            // ∫((θ − θ₀) − (θ_model − θ_model,0)) dt.
            let residual = w.residual[i] - w.offset[i] * w.age;
            num -= change * residual;
            weight += change * change;
        }
        // Too little signal, or not a number: nothing learnt.
        if !weight.is_finite() || weight < self.unit * c(MIN_WEIGHT) {
            return;
        }
        let sample = (num / weight - self.known).clamp(-self.limit, self.limit);
        let total = self.weight + weight;
        let delay = (self.delay * self.weight + sample * weight) / total;
        if delay.is_finite() {
            self.delay = delay.clamp(-self.limit, self.limit);
            self.weight = total.min(self.unit * c(MAX_WEIGHT));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps the expected attitude through a first-order law toward `cmd` and the "measured"
    /// one through the same law `lag` seconds later; returns the learner after `ticks`.
    fn fly(learner: &mut AttitudeDelay<f64>, cmd: [f64; 2], lag: f64, ticks: usize) {
        let dt = 1.0 / 512.0;
        let shift = (lag / dt).round() as usize;
        // The last 64 expected attitudes, newest at `n % 64` (no_std: no Vec).
        let mut history = [learner.last_expected; 64];
        let mut expected = learner.last_expected;
        for n in 0..ticks {
            // Level for the first 8 ticks, then the step.
            let cmd = if n < 8 { [0.0; 2] } else { cmd };
            for i in 0..2 {
                expected[i] += (cmd[i] - expected[i]) * (dt / 0.04);
            }
            history[n % 64] = expected;
            let measured = history[(n + 64 - shift.min(63)) % 64];
            let transient = (0..2).any(|i| (cmd[i] - expected[i]).abs() > 0.01);
            learner.observe(transient, expected, measured, dt);
        }
    }

    #[test]
    fn learns_a_pure_delay_from_one_tilt() {
        let mut d = AttitudeDelay::new(0.1, 0.52, 0.0);
        fly(&mut d, [0.5, 0.2], 0.02, 512);
        assert!((d.delay() - 0.02).abs() < 0.002, "{}", d.delay());
    }

    #[test]
    fn a_delay_the_model_knows_is_not_learnt_again() {
        let mut d = AttitudeDelay::new(0.1, 0.52, 0.015);
        fly(&mut d, [0.5, 0.2], 0.02, 512);
        assert!((d.delay() - 0.005).abs() < 0.002, "{}", d.delay());
    }

    #[test]
    fn a_bias_of_the_attitude_estimate_is_not_a_delay() {
        let dt = 1.0 / 512.0;
        let mut d = AttitudeDelay::new(0.1, 0.52, 0.0);
        let mut expected = [0.0f64; 2];
        for n in 0..512 {
            let cmd = if n < 8 { 0.0 } else { 0.5 };
            for e in expected.iter_mut() {
                *e += (cmd - *e) * (dt / 0.04);
            }
            let measured = expected.map(|e| e + 0.02);
            d.observe(
                n >= 8 && (0.5 - expected[0]).abs() > 0.01,
                expected,
                measured,
                dt,
            );
        }
        assert!(d.delay().abs() < 1e-9, "{}", d.delay());
    }

    #[test]
    fn off_learns_nothing_and_bounds_hold() {
        let mut off = AttitudeDelay::new(0.0, 0.52, 0.0);
        fly(&mut off, [0.5, 0.0], 0.03, 512);
        assert_eq!(off.delay(), 0.0);
        let mut bounded = AttitudeDelay::new(0.01, 0.52, 0.0);
        fly(&mut bounded, [0.5, 0.0], 0.05, 512);
        assert!(bounded.delay() <= 0.01 + 1e-12, "{}", bounded.delay());
    }

    #[test]
    fn small_transients_carry_no_weight() {
        let mut d = AttitudeDelay::new(0.1, 0.52, 0.0);
        fly(&mut d, [0.05, 0.0], 0.05, 512);
        assert_eq!(d.delay(), 0.0);
    }

    #[test]
    fn non_finite_measurements_leave_the_estimate() {
        let mut d = AttitudeDelay::new(0.1, 0.52, 0.0);
        fly(&mut d, [0.5, 0.0], 0.02, 512);
        let before = d.delay();
        d.observe(true, [0.0, 0.0], [f64::NAN, 0.0], 1.0 / 512.0);
        d.observe(false, [0.5, 0.0], [0.5, 0.0], 1.0 / 512.0);
        assert_eq!(d.delay(), before);
    }
}
