//! The critical-axis plan (paper §3.2.1, Algorithm 1), and the one problem type that every
//! per-axis search shares: [`AxisProblem`] (where the axis is) and [`AxisModel`] (what it
//! can do).
//!
//! The plan is solved in a *normalised* frame where the target lies ahead (+) of the
//! vehicle: accelerate at `+A` until the switching time `t_s`, then brake at `−A` until the
//! speed equals the desired target speed `v_d`; `t_s` is chosen so that this happens exactly
//! at the target. The braking stop point is monotone in `t_s` once the vehicle is at least
//! as fast as `v_d`, which makes a bracketing search safe.

use crate::brake::time_to_position;
use crate::error::{bounded, finite, positive, Error, Result};
use crate::prediction::{braking_distance, phi1, phi2, propagate, time_to_speed, AxisState};
use crate::solver::{Bracket, Solver};
use crate::transition::{AxisLosses, LinearLoss, TransitionLoss};
use crate::vehicle::Vehicle;
use crate::{c, max, min, Real};

/// Where one axis is relative to its target: the input of every per-axis search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisProblem<T> {
    /// Target − position [m].
    pub error: T,
    /// Velocity along the axis [m/s].
    pub velocity: T,
    /// Desired speed *toward* the target when it is reached [m/s], ≥ 0 (0 stops there).
    pub target_speed: T,
    /// Warm start (an MPC passes last tick's answer): for [`plan_axis`] and
    /// [`crate::min_effort_profile`] an expected switching time [s] (last tick's minus one
    /// tick), for [`crate::brake_accel`] an expected deceleration magnitude [m/s²]. A narrow
    /// bracket around it is tried first; `None` always runs the cold search.
    pub hint: Option<T>,
}

impl<T: Real> AxisProblem<T> {
    /// A problem without a warm start.
    pub fn new(error: T, velocity: T, target_speed: T) -> Self {
        AxisProblem {
            error,
            velocity,
            target_speed,
            hint: None,
        }
    }

    /// The same problem with a warm-start hint.
    pub fn with_hint(self, hint: Option<T>) -> Self {
        AxisProblem { hint, ..self }
    }
}

/// What one axis can do: `ẍ = u − k·ẋ + d` with `|u| ≤ accel_max` and a constant
/// disturbance acceleration `d` (wind k·w, a tilt-gain bias, a CoG offset).
///
/// With `d ≠ 0` the closed form still holds with the acceleration shifted by `d`, so a move
/// becomes asymmetric: it accelerates at `accel_max + d` and brakes at `accel_max − d` (in the
/// direction of motion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisModel<T> {
    /// Acceleration at full tilt [m/s²] (g·tanθmax for pitch, Eq. 3).
    pub accel_max: T,
    /// Drag rate k = Cd/m [1/s].
    pub drag_rate: T,
    /// Disturbance acceleration d along the axis [m/s²], |d| < `accel_max`.
    pub disturbance: T,
}

impl<T: Real> AxisModel<T> {
    /// An axis without disturbance.
    pub fn new(accel_max: T, drag_rate: T) -> Self {
        AxisModel {
            accel_max,
            drag_rate,
            disturbance: T::zero(),
        }
    }

    /// The longitudinal (pitch) axis of `vehicle` at full pitch.
    pub fn pitch(vehicle: &Vehicle<T>) -> Self {
        Self::new(vehicle.pitch_accel(vehicle.max_pitch), vehicle.drag_rate())
    }

    /// The lateral (roll) axis of `vehicle` at full roll, flown at `pitch` [rad] (Eq. 5).
    pub fn roll(vehicle: &Vehicle<T>, pitch: T) -> Self {
        Self::new(
            vehicle.roll_accel(vehicle.max_roll, pitch),
            vehicle.drag_rate(),
        )
    }

    /// The same axis under a disturbance acceleration `d` [m/s²].
    pub fn with_disturbance(self, d: T) -> Self {
        AxisModel {
            disturbance: d,
            ..self
        }
    }

    /// The same axis with another drag rate [1/s].
    pub fn with_drag_rate(self, k: T) -> Self {
        AxisModel {
            drag_rate: k,
            ..self
        }
    }
}

/// A problem and model whose every field has been checked.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Checked<T> {
    pub error: T,
    pub velocity: T,
    pub target_speed: T,
    pub accel_max: T,
    pub k: T,
    pub disturbance: T,
}

/// Largest |error| a per-axis search accepts [m] (beyond any flight; keeps every bounded
/// search inside its iteration budget).
pub const MAX_AXIS_ERROR: f64 = 1.0e6;
/// Largest |velocity| a per-axis search accepts [m/s].
pub const MAX_AXIS_VELOCITY: f64 = 1.0e4;

/// Validates a problem and model as every search needs them: |error| ≤ 1e6 m, |velocity| ≤
/// 1e4 m/s, a target speed in `[0, terminal speed)`, positive limits.
pub(crate) fn check<T: Real>(p: &AxisProblem<T>, m: &AxisModel<T>) -> Result<Checked<T>> {
    let error = bounded("error", p.error, c(MAX_AXIS_ERROR), "|error| <= 1e6 m")?;
    let velocity = bounded(
        "velocity",
        p.velocity,
        c(MAX_AXIS_VELOCITY),
        "|velocity| <= 1e4 m/s",
    )?;
    let target_speed = finite("target_speed", p.target_speed)?;
    if target_speed < T::zero() {
        return Err(Error::OutOfRange {
            field: "target_speed",
            expected: ">= 0",
        });
    }
    let accel_max = positive("accel_max", m.accel_max)?;
    let k = positive("drag_rate", m.drag_rate)?;
    let disturbance = finite("disturbance", m.disturbance)?;
    if disturbance.abs() >= accel_max {
        return Err(Error::OutOfRange {
            field: "disturbance",
            expected: "|disturbance| < accel_max",
        });
    }
    // Toward the target the net acceleration at full tilt is accel_max ± d: the desired speed
    // must stay below the terminal speed in the harder direction.
    if target_speed * k >= accel_max - disturbance.abs() {
        return Err(Error::TargetSpeedUnreachable);
    }
    Ok(Checked {
        error,
        velocity,
        target_speed,
        accel_max,
        k,
        disturbance,
    })
}

/// What kind of plan came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PlanStatus {
    /// A proper double step: accelerate, switch, brake, arrive with the desired speed.
    Nominal = 0,
    /// Braking at full tilt right now already passes the target: brake now, expect overshoot.
    BrakeNow = 1,
    /// Even full acceleration arrives slower than the desired speed: never brake.
    SpeedUnreachable = 2,
    /// Already at the target with the desired speed.
    AtTarget = 3,
}

/// The outcome of [`plan_axis`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisPlan<T> {
    /// +1 if the target lies toward +axis, −1 otherwise.
    pub direction: T,
    /// Time from now to command the switch to braking [s]; 0 = brake now.
    pub switch_time: T,
    /// Predicted time of arrival at the target [s].
    pub eta: T,
    /// Signed acceleration of the accelerate phase [m/s²] (braking is its negative).
    pub accel: T,
    /// Which case applied.
    pub status: PlanStatus,
    /// Function evaluations spent (bracket search plus root finder).
    pub iterations: u32,
}

/// Bound on the doublings that search for the upper end of the switching-time bracket.
const MAX_DOUBLINGS: u32 = 48;

/// Plans the bang-bang move along one axis (Algorithm 1): the switching time that brings
/// the speed down to `problem.target_speed` exactly at the target, and the ETA.
///
/// `losses` are the transition losses for moves toward +axis / −axis
/// ([`AxisLosses::none`] for the uncompensated plan); `solver` sets the switching-time
/// tolerance and iteration bound.
///
/// ```
/// use bbmpc_core::{plan_axis, propagate, braking_distance, AxisLosses, AxisModel, AxisProblem,
///     AxisState, PlanStatus, Solver};
/// let model = AxisModel::new(9.81 * 0.5f64.tan(), 1.3);
/// let p = plan_axis(&AxisProblem::new(4.5, 0.0, 0.0), &model, &AxisLosses::none(),
///     &Solver::new(1e-9, 100)).unwrap();
/// assert_eq!(p.status, PlanStatus::Nominal);
/// // Chain the segments: accelerate for t_s, then the braking distance lands on the target.
/// let (a, k) = (model.accel_max, model.drag_rate);
/// let s = propagate(AxisState::new(0.0, 0.0), a, k, p.switch_time);
/// let stop = s.position + braking_distance(s.velocity, 0.0, a, k).unwrap();
/// assert!((stop - 4.5).abs() < 1e-6);
/// assert!(p.eta > p.switch_time);
/// ```
pub fn plan_axis<T: Real>(
    problem: &AxisProblem<T>,
    model: &AxisModel<T>,
    losses: &AxisLosses<T>,
    solver: &Solver<T>,
) -> Result<AxisPlan<T>> {
    solver.validate()?;
    losses.validate()?;
    plan_with_valid_losses(problem, model, losses, solver)
}

/// [`plan_axis`] for losses known to be finite (the controller's compiled compensation,
/// validated when built and learnt): it skips their check, ~160 instructions a tick on a
/// Cortex-M4. Non-finite losses would still surface, as a non-finite plan error.
pub(crate) fn plan_with_valid_losses<T: Real>(
    problem: &AxisProblem<T>,
    model: &AxisModel<T>,
    losses: &AxisLosses<T>,
    solver: &Solver<T>,
) -> Result<AxisPlan<T>> {
    let p = plan_checked(check(problem, model)?, problem.hint, losses, solver)?;
    // Extreme inputs (found by fuzzing: 1e101 m/s with 1e178 s losses) can overflow even
    // when every input is finite; the caller gets an error, never an infinite plan.
    if p.switch_time.is_finite()
        && p.eta.is_finite()
        && p.switch_time >= T::zero()
        && p.eta >= T::zero()
    {
        Ok(p)
    } else {
        Err(Error::NonFinite { field: "plan" })
    }
}

fn plan_checked<T: Real>(
    x: Checked<T>,
    hint: Option<T>,
    losses: &AxisLosses<T>,
    solver: &Solver<T>,
) -> Result<AxisPlan<T>> {
    let mv = Move::new(x, losses);
    if mv.d == T::zero() && mv.u == mv.vd {
        return Ok(mv.plan(T::zero(), T::zero(), PlanStatus::AtTarget, 0));
    }
    // Below t_lo the vehicle is slower than v_d and cannot be braking yet.
    let t_lo = if mv.u < mv.vd {
        time_to_speed(mv.u, mv.vd, mv.a(), mv.k).ok_or(Error::TargetSpeedUnreachable)?
    } else {
        T::zero()
    };
    let f_lo = mv.stop_error(t_lo);
    if f_lo >= T::zero() {
        return mv.lower_end_case(t_lo, solver);
    }
    if let Some(p) = mv.warm_start(hint, t_lo, f_lo, solver)? {
        return Ok(p);
    }
    let (bracket, doublings) = mv.bracket_switch(t_lo, f_lo)?;
    let root = solver.solve_with_derivative(|t| mv.stop_error_and_slope(t), bracket)?;
    Ok(mv.plan(
        root.x,
        mv.arrival(root.x),
        PlanStatus::Nominal,
        doublings + root.iterations,
    ))
}

/// (d·φ2, d·φ1) over a rotation of `dt` [s]: what the disturbance `d` adds to its losses.
/// Out of line, so the compensated and racing ticks, whose moves have no disturbance, do not
/// carry it (inlined, their Cortex-M4F means were 3,801 and 66,124 instructions, 3,797 and
/// 65,950 so).
#[inline(never)]
fn rotation_disturbance<T: Real>(d: T, k: T, dt: T) -> (T, T) {
    (d * phi2(k, dt), d * phi1(k, dt))
}

/// One move in the normalised frame: the target `d` ahead, speed `u` toward it; full tilt
/// accelerates at [`Move::a`] and brakes at [`Move::decel`] (both net of the disturbance `dn`
/// along the move).
struct Move<T> {
    dir: T,
    d: T,
    u: T,
    vd: T,
    dn: T,
    k: T,
    loss: LinearLoss<T>,
    /// What the disturbance adds over the rotation, (d·φ2, d·φ1), if Δt does not depend on
    /// the switch speed (every model-based loss; `loss.dt[1] == 0`): computed once a plan
    /// instead of at each of the search's evaluations (an adaptive Cortex-M4F tick evaluated
    /// it ~3.6 times). Kept in the place of the accelerations, which are one addition away:
    /// the racing tick's stack has no byte to spare.
    disturbance_loss: (T, T),
    /// The command's own acceleration (±accel_max), reported in the plan.
    accel_max: T,
}

impl<T: Real> Move<T> {
    fn new(x: Checked<T>, losses: &AxisLosses<T>) -> Self {
        let dir = if x.error > T::zero() || (x.error == T::zero() && x.velocity >= T::zero()) {
            T::one()
        } else {
            -T::one()
        };
        let dn = x.disturbance * dir;
        let loss = *losses.toward(dir);
        let disturbance_loss = if dn != T::zero() && loss.dt[1] == T::zero() {
            rotation_disturbance(dn, x.k, loss.at(T::zero()).dt)
        } else {
            (T::zero(), T::zero())
        };
        Move {
            dir,
            d: x.error.abs(),
            u: x.velocity * dir,
            vd: x.target_speed,
            dn,
            k: x.k,
            loss,
            disturbance_loss,
            accel_max: x.accel_max,
        }
    }

    fn start(&self) -> AxisState<T> {
        AxisState::new(T::zero(), self.u)
    }

    /// Full tilt's acceleration toward the target, the disturbance included.
    #[inline]
    fn a(&self) -> T {
        self.accel_max + self.dn
    }

    /// Full tilt's deceleration, the disturbance included.
    #[inline]
    fn decel(&self) -> T {
        self.accel_max - self.dn
    }

    fn plan(&self, switch_time: T, eta: T, status: PlanStatus, iterations: u32) -> AxisPlan<T> {
        AxisPlan {
            direction: self.dir,
            switch_time,
            eta,
            accel: self.accel_max * self.dir,
            status,
            iterations,
        }
    }

    /// Stop-point error if the switch is commanded after `ts` (the searched function).
    fn stop_error(&self, ts: T) -> T {
        let s1 = propagate(self.start(), self.a(), self.k, ts);
        let l = self.transition_loss(s1.velocity);
        // A rotation slows the vehicle but cannot reverse it: clamp bad loss models there.
        let (xt, vt) = (
            s1.position + l.dx,
            max(s1.velocity + l.dv, min(s1.velocity, T::zero())),
        );
        match braking_distance(vt, self.vd, self.decel(), self.k) {
            Some(dist) => xt + dist - self.d,
            None => xt - self.d,
        }
    }

    /// The stop-point error and its derivative in `ts`, for Newton. With v1 the speed at the
    /// switch and a1 = a − k·v1 its rate, the loss terms are linear in v1 and the braking
    /// distance has dD/dv = v/(a + k·v), so f' = v1 + cvx·a1 + D'(v_T)·(1 + cvv)·a1 — no
    /// extra transcendental.
    fn stop_error_and_slope(&self, ts: T) -> (T, T) {
        let (a, k) = (self.a(), self.k);
        let s1 = propagate(self.start(), a, k, ts);
        let (v1, a1) = (s1.velocity, a - k * s1.velocity);
        let l = self.transition_loss(v1);
        let floor = v1.min(T::zero());
        let (xt, raw_vt) = (s1.position + l.dx, v1 + l.dv);
        let (vt, dvt) = if raw_vt >= floor {
            (raw_vt, (T::one() + self.loss.dv[1]) * a1)
        } else {
            (floor, T::zero())
        };
        let dxt = v1 + self.loss.dx[1] * a1;
        let b = self.decel();
        match braking_distance(vt, self.vd, b, k) {
            Some(dist) => (xt + dist - self.d, dxt + vt / (b + k * vt) * dvt),
            None => (xt - self.d, dxt),
        }
    }

    /// Arrival time for a switch after `ts`: accelerate, rotate, brake down to v_d.
    fn arrival(&self, ts: T) -> T {
        let s1 = propagate(self.start(), self.a(), self.k, ts);
        let l = self.transition_loss(s1.velocity);
        let braking = time_to_speed(s1.velocity + l.dv, self.vd, -self.decel(), self.k);
        ts + l.dt + braking.unwrap_or(T::zero())
    }

    /// The transition losses at switch speed `v1`, with what the disturbance adds over the
    /// rotation (d·φ2, d·φ1: the losses are measured or modelled without it).
    fn transition_loss(&self, v1: T) -> TransitionLoss<T> {
        let l = self.loss.at(v1);
        if self.dn == T::zero() {
            return l;
        }
        if self.loss.dt[1] == T::zero() {
            let (dx, dv) = self.disturbance_loss;
            return TransitionLoss {
                dx: l.dx + dx,
                dv: l.dv + dv,
                ..l
            };
        }
        TransitionLoss {
            dx: l.dx + self.dn * phi2(self.k, l.dt),
            dv: l.dv + self.dn * phi1(self.k, l.dt),
            ..l
        }
    }

    /// Switching at the earliest possible time `t_lo` already reaches the target.
    fn lower_end_case(&self, t_lo: T, solver: &Solver<T>) -> Result<AxisPlan<T>> {
        let (a, k, d) = (self.a(), self.k, self.d);
        if t_lo == T::zero() {
            // Too fast already: braking right now passes the target before reaching v_d.
            let (eta, it) = time_to_position(self.start(), -self.decel(), k, d, self.vd, solver);
            return Ok(self.plan(T::zero(), eta, PlanStatus::BrakeNow, it));
        }
        if propagate(self.start(), a, k, t_lo).position >= d {
            // Accelerating all the way arrives before reaching v_d.
            let g = |t: T| propagate(self.start(), a, k, t).position - d;
            let r = solver.solve(g, Bracket::evaluate(g, T::zero(), t_lo)?)?;
            return Ok(self.plan(r.x, r.x, PlanStatus::SpeedUnreachable, r.iterations));
        }
        Ok(self.plan(t_lo, self.arrival(t_lo), PlanStatus::Nominal, 0))
    }

    /// Warm start: a bracket of a few tolerances (at least 1 ms) around the hint; `None` if
    /// it does not bracket the switch.
    fn warm_start(
        &self,
        hint: Option<T>,
        t_lo: T,
        f_lo: T,
        solver: &Solver<T>,
    ) -> Result<Option<AxisPlan<T>>> {
        let Some(h) = hint.filter(|h| h.is_finite()) else {
            return Ok(None);
        };
        let w = max(solver.tolerance * c(4.0), c(1e-3));
        let (a0, b0) = (max(h - w, t_lo), max(h + w, t_lo + w));
        let (fa, fb) = if a0 == t_lo {
            (f_lo, self.stop_error(b0))
        } else {
            (self.stop_error(a0), self.stop_error(b0))
        };
        if !(fa < T::zero() && fb >= T::zero()) {
            return Ok(None);
        }
        let bracket = Bracket::new(a0, fa, b0, fb)?;
        let root = solver.solve_with_derivative(|t| self.stop_error_and_slope(t), bracket)?;
        let evals = if a0 == t_lo { 1 } else { 2 };
        Ok(Some(self.plan(
            root.x,
            self.arrival(root.x),
            PlanStatus::Nominal,
            evals + root.iterations,
        )))
    }

    /// Brackets the switching time by doubling from the no-drag estimate; also returns the
    /// evaluations spent.
    fn bracket_switch(&self, t_lo: T, f_lo: T) -> Result<(Bracket<T>, u32)> {
        let mut lo = t_lo;
        let mut f_lo_b = f_lo;
        let mut span =
            ((self.d / self.a()).sqrt_native() * c(1.5) + self.u.abs() / self.a()).max(c(1e-3));
        let mut hi = t_lo + span;
        let mut doublings = 0;
        loop {
            let f_hi = self.stop_error(hi);
            doublings += 1;
            if f_hi >= T::zero() {
                return Ok((Bracket::new(lo, f_lo_b, hi, f_hi)?, doublings));
            }
            if doublings >= MAX_DOUBLINGS {
                return Err(Error::NoBracket);
            }
            lo = hi;
            f_lo_b = f_hi;
            span += span;
            hi = t_lo + span;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checked(disturbance: f64) -> Checked<f64> {
        Checked {
            error: 3.0,
            velocity: 0.5,
            target_speed: 0.0,
            accel_max: 5.66,
            k: 1.33,
            disturbance,
        }
    }

    /// What `transition_loss` computed at every evaluation before the disturbance's share was
    /// kept once a plan.
    fn per_call(m: &Move<f64>, v1: f64) -> TransitionLoss<f64> {
        let l = m.loss.at(v1);
        if m.dn == 0.0 {
            return l;
        }
        TransitionLoss {
            dx: l.dx + m.dn * phi2(m.k, l.dt),
            dv: l.dv + m.dn * phi1(m.k, l.dt),
            ..l
        }
    }

    #[test]
    fn the_disturbance_loss_kept_once_a_plan_is_the_one_computed_each_time() {
        let model_based = LinearLoss {
            dt: [0.17, 0.0],
            dx: [-0.05, 0.08],
            dv: [-0.3, -0.02],
        };
        let regression = LinearLoss {
            dt: [0.12, 0.01],
            ..model_based
        };
        for loss in [model_based, regression, LinearLoss::zero()] {
            for d in [0.0, 0.4, -0.7] {
                let m = Move::new(checked(d), &AxisLosses::symmetric(loss));
                for v1 in [0.0, 0.8, 2.5, 4.1, -0.3] {
                    // Bit for bit: the same function of the same arguments.
                    assert_eq!(
                        m.transition_loss(v1),
                        per_call(&m, v1),
                        "{loss:?} d {d} v {v1}"
                    );
                }
            }
        }
    }
}
