//! Transition losses learnt in flight (the paper's future work): after each accelerate →
//! brake switch the controller measures the distance and speed change over the transition
//! and fits `Δx = c0 + cv·v_i`, `Δv = c0 + cv·v_i` by recursive least squares, per axis and
//! direction.

use crate::axis::{AxisId, PerAxis};
use crate::transition::{AxisLosses, Direction};
use crate::{c, Real};

/// Prior variance of the intercepts: weak, the data pin them quickly.
const INTERCEPT_PRIOR: f64 = 1.0e4;
/// Prior variance of the slopes: firm. Every transition of one direction comes at nearly the
/// same switch speed, so the data hardly constrain the slope; a weak prior let a noisy slope
/// make one flight never take off.
const SLOPE_PRIOR: f64 = 1.0e-2;

/// The state at an accelerate → brake switch, kept until the rotation is over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchSnapshot<T> {
    /// The axis of the move.
    pub axis: AxisId,
    /// Sign of the move (+1 toward +axis).
    pub direction: T,
    /// Position error along the axis at the switch [m].
    pub error: T,
    /// Speed toward the target at the switch [m/s].
    pub speed: T,
    /// Time since the switch [s].
    pub elapsed: T,
}

/// What one finished transition cost, along the direction of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionMeasurement<T> {
    /// The axis of the move.
    pub axis: AxisId,
    /// Its direction.
    pub direction: Direction,
    /// Speed toward the target at the switch, v_i [m/s].
    pub switch_speed: T,
    /// Distance flown during the transition [m].
    pub dx: T,
    /// Speed change during the transition [m/s].
    pub dv: T,
}

impl<T: Real> SwitchSnapshot<T> {
    /// Advances the snapshot by one tick of `dt` [s]. Once `duration` [s] has passed, returns
    /// the measurement from the current heading-frame error `e` and velocity `v`.
    pub fn advance(
        self,
        dt: T,
        duration: T,
        e: &PerAxis<T>,
        v: &PerAxis<T>,
    ) -> Result<TransitionMeasurement<T>, SwitchSnapshot<T>> {
        let elapsed = self.elapsed + dt;
        if elapsed < duration {
            return Err(SwitchSnapshot { elapsed, ..self });
        }
        let dir = self.direction;
        Ok(TransitionMeasurement {
            axis: self.axis,
            direction: Direction::of(dir),
            switch_speed: self.speed,
            dx: (self.error - e[self.axis]) * dir,
            dv: v[self.axis] * dir - self.speed,
        })
    }
}

/// Per axis and direction, one [`Rls2`] for Δx and one for Δv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineEstimator<T> {
    fits: PerAxis<[[Rls2<T>; 2]; 2]>,
}

impl<T: Real> OnlineEstimator<T> {
    /// Priors: coasting through the flip (Δx ≈ v·Δt, Δv ≈ 0) over `duration` [s].
    pub fn new(duration: T, forgetting: T) -> Self {
        let (p0, p1) = (c(INTERCEPT_PRIOR), c(SLOPE_PRIOR));
        let dx = Rls2::new([T::zero(), duration], p0, p1, forgetting);
        let dv = Rls2::new([T::zero(), T::zero()], p0, p1, forgetting);
        OnlineEstimator {
            fits: PerAxis::splat([[dx, dv]; 2]),
        }
    }

    /// Adds a measurement and writes the new fit into `losses`.
    pub fn learn(&mut self, m: &TransitionMeasurement<T>, losses: &mut PerAxis<AxisLosses<T>>) {
        let i = m.direction as usize;
        let Some([fit_dx, fit_dv]) = self.fits[m.axis].get_mut(i) else {
            return;
        };
        fit_dx.update(m.switch_speed, m.dx);
        fit_dv.update(m.switch_speed, m.dv);
        let loss = losses[m.axis].toward_mut(m.direction);
        loss.dx = fit_dx.theta;
        loss.dv = fit_dv.theta;
    }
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
