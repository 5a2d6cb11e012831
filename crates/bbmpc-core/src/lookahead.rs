//! Look-ahead passing speed: how fast to fly through a gate, chosen from the leg after it.
//!
//! A fly-through target is planned by the critical axis with a desired speed at the target
//! (the bang-bang plan of [`crate::plan_axis`]); the other axis flies the minimum-effort
//! constant angle that arrives at the same ETA. Flying each gate greedily at a fixed speed
//! arrives in the wrong direction for the next leg. Here the speed is the one that minimises
//! this leg's time plus the next leg's, both predicted with the same closed-form plans the
//! controller flies:
//!
//! 1. this leg: the critical axis' plan with desired speed `s` gives the ETA `T₁`; the other
//!    axis' minimum-effort angle over `T₁` gives its velocity at the gate and how far from the
//!    gate centre it passes (more than the radius: the gate is missed, `s` is not a choice);
//! 2. the next leg, from the gate with that velocity: the controller's own choice (the axis
//!    with the larger error is critical, planned with the next gate's desired speed) gives
//!    `T₂`, and the other axis' minimum-effort angle must bring it within the next gate's
//!    radius at `T₂` — otherwise the next gate is unreachable in the model and `s` is not a
//!    choice either.
//!
//! The search, cold (no choice from the last tick): a fixed grid over `[0, 0.95·terminal
//! speed]` refined by a golden-section search around the best grid point, [`GRID`] +
//! [`REFINE`] evaluations of two plans each. Warm (last tick's choice given), the problem has
//! moved by one tick and its optimum with it, so a golden-section search over one grid step
//! either side of last tick's choice ([`LOCAL`] evaluations) finds it; a coarse grid
//! ([`COARSE`] points) guards against another basin becoming the best. Last tick's choice is
//! kept unless beaten by [`HYSTERESIS`]: [`COARSE`] + [`LOCAL`] + 1 evaluations, half
//! the cold search, and the cold search on top when the warm one finds no speed that passes
//! both gates (a narrow window can hide between coarse points). No allocation, no unbounded
//! loop.
//!
//! ```
//! use bbmpc_core::lookahead::{passing_speed, PassingProblem};
//! use bbmpc_core::{AxisLosses, AxisModel, PerAxis, Solver, Vehicle};
//! let veh = Vehicle::new(0.42_f64, 0.56, 0.5236, 9.80665).unwrap();
//! let models = PerAxis::new(AxisModel::pitch(&veh), AxisModel::roll(&veh, 0.0));
//! let (losses, solver) = (PerAxis::splat(AxisLosses::none()), Solver::new(1e-6, 100));
//! // Straight on through the next gate: pass fast.
//! let straight = PassingProblem::new(PerAxis::new(3.0, 0.0), PerAxis::splat(0.0),
//!     PerAxis::new(3.0, 0.0), 0.0, 0.5);
//! // A hairpin: the next gate is back where we came from: pass slowly.
//! let hairpin = PassingProblem { to_next: PerAxis::new(-3.0, 0.5), ..straight };
//! let fast = passing_speed(&straight, &models, &losses, &solver).unwrap();
//! let slow = passing_speed(&hairpin, &models, &losses, &solver).unwrap();
//! assert!(fast.feasible && slow.feasible);
//! assert!(fast.speed > 2.0 * slow.speed);
//! ```

use crate::axis::{AxisId, PerAxis};
use crate::error::{bounded, finite, positive, Result};
use crate::min_effort::min_effort_accel;
use crate::plan::{plan_with_valid_losses, AxisModel, AxisProblem, PlanStatus};
use crate::prediction::{propagate, AxisState};
use crate::solver::Solver;
use crate::transition::AxisLosses;
use crate::{c, max, Real};

/// Grid points over the speed range (the first is 0, the last the top speed).
pub const GRID: u32 = 16;
/// Golden-section steps around the best grid point.
pub const REFINE: u32 = 16;
/// Warm ticks: golden-section evaluations around last tick's choice.
pub const LOCAL: u32 = 9;
/// Warm ticks: points of the coarse grid over the whole range (the first 0, the last the top).
pub const COARSE: u32 = 5;
/// The top passing speed as a fraction of the critical axis' terminal speed (the
/// controller caps its desired speed the same way).
pub const TOP_SPEED_FRACTION: f64 = 0.95;
/// Last tick's choice stays unless another speed saves more than this [s].
pub const HYSTERESIS: f64 = 0.01;
/// Largest gate distance accepted [m] (beyond any track; keeps every plan in its budget).
pub const MAX_GATE_DISTANCE: f64 = 1.0e4;

/// Where the vehicle is relative to this gate and the next, per heading-frame axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassingProblem<T> {
    /// This gate − position [m].
    pub to_gate: PerAxis<T>,
    /// Velocity [m/s].
    pub velocity: PerAxis<T>,
    /// Next gate − this gate [m].
    pub to_next: PerAxis<T>,
    /// Desired speed at the next gate [m/s] (0: the next gate is a stop).
    pub next_speed: T,
    /// Pass radius of both gates [m]: a gate counts if the path passes within it.
    pub radius: T,
    /// The speed chosen on the previous tick for this gate, if any: kept unless another is
    /// faster by more than [`HYSTERESIS`] (two speeds of almost the same time would otherwise
    /// alternate from tick to tick), and the warm search starts from it (module docs).
    pub previous: Option<T>,
}

impl<T: Real> PassingProblem<T> {
    /// A problem from its fields (see the field docs).
    pub fn new(
        to_gate: PerAxis<T>,
        velocity: PerAxis<T>,
        to_next: PerAxis<T>,
        next_speed: T,
        radius: T,
    ) -> Self {
        PassingProblem {
            to_gate,
            velocity,
            to_next,
            next_speed,
            radius,
            previous: None,
        }
    }

    /// The same problem, keeping `previous` (last tick's choice) unless clearly beaten.
    pub fn with_previous(self, previous: Option<T>) -> Self {
        PassingProblem { previous, ..self }
    }

    fn validate(&self) -> Result<()> {
        let d: T = c(MAX_GATE_DISTANCE);
        for (field, v) in [
            ("to_gate.x", self.to_gate.x),
            ("to_gate.y", self.to_gate.y),
            ("to_next.x", self.to_next.x),
            ("to_next.y", self.to_next.y),
        ] {
            bounded(field, v, d, "|distance| <= 1e4 m")?;
        }
        for (field, v) in [
            ("velocity.x", self.velocity.x),
            ("velocity.y", self.velocity.y),
        ] {
            bounded(
                field,
                v,
                c(crate::plan::MAX_AXIS_VELOCITY),
                "|velocity| <= 1e4 m/s",
            )?;
        }
        let s = finite("next_speed", self.next_speed)?;
        if s < T::zero() {
            return Err(crate::Error::OutOfRange {
                field: "next_speed",
                expected: "next_speed >= 0 m/s",
            });
        }
        positive("radius", self.radius)?;
        crate::error::in_range("radius", self.radius, 0.0, 1e3, "0 < radius <= 1e3 m")?;
        Ok(())
    }
}

/// One passing speed, evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate<T> {
    /// The critical axis' desired speed at this gate [m/s].
    pub speed: T,
    /// This leg's predicted time [s].
    pub leg_time: T,
    /// The next leg's predicted time from the gate [s].
    pub next_leg_time: T,
    /// The predicted velocity when passing this gate [m/s].
    pub passing_velocity: PerAxis<T>,
    /// Whether both gates are passed within the radius in the model.
    pub feasible: bool,
}

impl<T: Real> Candidate<T> {
    /// Both legs [s].
    pub fn time(&self) -> T {
        self.leg_time + self.next_leg_time
    }

    /// What the search minimises: the time, with infeasible speeds last.
    fn cost(&self) -> T {
        if self.feasible {
            self.time()
        } else {
            // Any feasible speed beats any infeasible one; among infeasible ones the faster.
            self.time() + c(1e9)
        }
    }
}

/// The chosen passing speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passing<T> {
    /// Desired speed at this gate [m/s], for [`crate::Controller::update`]'s `target_speed`.
    pub speed: T,
    /// Predicted time of both legs with it [s].
    pub time: T,
    /// Predicted velocity when passing the gate [m/s].
    pub passing_velocity: PerAxis<T>,
    /// False if no speed passes both gates within the radius in the model (the least bad
    /// one is returned).
    pub feasible: bool,
    /// Candidates evaluated: cold [`GRID`] + [`REFINE`]; warm [`COARSE`] + [`LOCAL`] + 1, and
    /// the cold search's on top if the warm one finds no feasible speed.
    pub evaluations: u32,
}

impl<T: Real> Passing<T> {
    fn chosen(best: Candidate<T>, evaluations: u32) -> Self {
        Passing {
            speed: best.speed,
            time: best.time(),
            passing_velocity: best.passing_velocity,
            feasible: best.feasible,
            evaluations,
        }
    }
}

/// The top passing speed of the critical axis of `models` for `to_gate` [m/s].
pub fn top_speed<T: Real>(to_gate: &PerAxis<T>, models: &PerAxis<AxisModel<T>>) -> T {
    let m = &models[critical(to_gate)];
    (m.accel_max - m.disturbance.abs()).max(T::zero()) / m.drag_rate * c(TOP_SPEED_FRACTION)
}

/// The axis the controller would plan as critical: the larger error (ties: x).
fn critical<T: Real>(e: &PerAxis<T>) -> AxisId {
    if e.y.abs() > e.x.abs() {
        AxisId::Y
    } else {
        AxisId::X
    }
}

/// Evaluates one passing speed `speed` (see the module docs).
pub fn evaluate<T: Real>(
    problem: &PassingProblem<T>,
    speed: T,
    models: &PerAxis<AxisModel<T>>,
    losses: &PerAxis<AxisLosses<T>>,
    solver: &Solver<T>,
) -> Result<Candidate<T>> {
    problem.validate()?;
    solver.validate()?;
    losses.x.validate()?;
    losses.y.validate()?;
    candidate(problem, speed, models, losses, solver)
}

fn candidate<T: Real>(
    p: &PassingProblem<T>,
    speed: T,
    models: &PerAxis<AxisModel<T>>,
    losses: &PerAxis<AxisLosses<T>>,
    solver: &Solver<T>,
) -> Result<Candidate<T>> {
    // This leg.
    let crit = critical(&p.to_gate);
    let nc = crit.other();
    let m = &models[crit];
    let plan = plan_with_valid_losses(
        &AxisProblem::new(p.to_gate[crit], p.velocity[crit], speed),
        m,
        &losses[crit],
        solver,
    )?;
    let leg_time = plan.eta;
    let crit_speed = match plan.status {
        // Full acceleration does not reach `speed`: it passes at what it reaches.
        PlanStatus::SpeedUnreachable => {
            propagate(
                AxisState::new(T::zero(), p.velocity[crit]),
                plan.accel + m.disturbance,
                m.drag_rate,
                leg_time,
            )
            .velocity
        }
        _ => plan.direction * speed,
    };
    let (nc_velocity, nc_miss) =
        min_effort_arrival(p.to_gate[nc], p.velocity[nc], leg_time, &models[nc])?;
    let mut passing_velocity = PerAxis::splat(T::zero());
    passing_velocity[crit] = crit_speed;
    passing_velocity[nc] = nc_velocity;
    // The next leg, flown as the controller will: its larger error is critical.
    let crit2 = critical(&p.to_next);
    let nc2 = crit2.other();
    let m2 = &models[crit2];
    let next_speed = p.next_speed.min(top_speed(&p.to_next, models));
    let plan2 = plan_with_valid_losses(
        &AxisProblem::new(p.to_next[crit2], passing_velocity[crit2], next_speed),
        m2,
        &losses[crit2],
        solver,
    )?;
    let next_leg_time = plan2.eta;
    let (_, nc2_miss) = min_effort_arrival(
        p.to_next[nc2],
        passing_velocity[nc2],
        next_leg_time,
        &models[nc2],
    )?;
    Ok(Candidate {
        speed,
        leg_time,
        next_leg_time,
        passing_velocity,
        feasible: nc_miss <= p.radius && nc2_miss <= p.radius,
    })
}

/// The non-critical axis' minimum-effort angle over `eta`: its velocity at the end and how
/// far from its target it ends (0 unless the angle saturates).
fn min_effort_arrival<T: Real>(error: T, velocity: T, eta: T, m: &AxisModel<T>) -> Result<(T, T)> {
    let a = min_effort_accel(&AxisProblem::new(error, velocity, T::zero()), eta, m)?;
    let end = propagate(
        AxisState::new(T::zero(), velocity),
        a + m.disturbance,
        m.drag_rate,
        eta,
    );
    Ok((end.velocity, (error - end.position).abs()))
}

/// The passing speed that minimises this leg's and the next leg's predicted time (see the
/// module docs). `models` are the two heading-frame axes at full tilt (roll at zero pitch, as
/// the non-critical axis is planned), with the disturbance and drag the controller believes;
/// `losses` the transition compensation of each axis ([`AxisLosses::none`] without one).
pub fn passing_speed<T: Real>(
    problem: &PassingProblem<T>,
    models: &PerAxis<AxisModel<T>>,
    losses: &PerAxis<AxisLosses<T>>,
    solver: &Solver<T>,
) -> Result<Passing<T>> {
    problem.validate()?;
    solver.validate()?;
    losses.x.validate()?;
    losses.y.validate()?;
    let top = top_speed(&problem.to_gate, models);
    let eval = |s: T| candidate(problem, s, models, losses, solver);
    let Some(prev) = problem.previous.filter(|v| v.is_finite()) else {
        let best = cold_search(top, eval)?;
        return Ok(Passing::chosen(best, GRID + REFINE));
    };
    let kept = eval(prev.clamp(T::zero(), top))?;
    let mut best = warm_search(top, &kept, eval)?;
    let mut evaluations = 1 + COARSE + LOCAL;
    if !best.feasible {
        // A narrow feasible window can hide between the coarse points: search it all.
        best = cold_search(top, eval)?;
        evaluations += GRID + REFINE;
    }
    if kept.feasible == best.feasible && kept.cost() <= best.cost() + c(HYSTERESIS) {
        best = kept;
    }
    Ok(Passing::chosen(best, evaluations))
}

/// The cold search: the best of a [`GRID`]-point grid, refined by [`REFINE`] golden-section
/// evaluations between its neighbours.
fn cold_search<T: Real, F: Fn(T) -> Result<Candidate<T>> + Copy>(
    top: T,
    eval: F,
) -> Result<Candidate<T>> {
    let step = top / c(f64::from(GRID - 1));
    let (best, best_i) = best_of_grid(top, GRID, eval)?;
    let lo = (step * c(f64::from(best_i.saturating_sub(1)))).min(top);
    let hi = (step * c(f64::from((best_i + 1).min(GRID - 1)))).min(top);
    let refined = golden_section((lo, hi), REFINE, eval)?;
    Ok(if refined.cost() < best.cost() {
        refined
    } else {
        best
    })
}

/// The warm search from last tick's choice `kept`: a [`COARSE`]-point grid, and [`LOCAL`]
/// golden-section evaluations one cold grid step either side of `kept`, or around the coarse
/// point that clearly beats it (another basin, or the only feasible speeds).
fn warm_search<T: Real, F: Fn(T) -> Result<Candidate<T>> + Copy>(
    top: T,
    kept: &Candidate<T>,
    eval: F,
) -> Result<Candidate<T>> {
    let (coarse, _) = best_of_grid(top, COARSE, eval)?;
    let (centre, half) = if coarse.cost() < kept.cost() - c(HYSTERESIS) {
        (coarse.speed, top / c(f64::from(COARSE - 1)))
    } else {
        (kept.speed, top / c(f64::from(GRID - 1)))
    };
    let bracket = ((centre - half).max(T::zero()), (centre + half).min(top));
    let refined = golden_section(bracket, LOCAL, eval)?;
    Ok(if refined.cost() < coarse.cost() {
        refined
    } else {
        coarse
    })
}

/// The best of `n` (≥ 2) evenly spaced speeds over `[0, top]`, and its index.
fn best_of_grid<T: Real, F: Fn(T) -> Result<Candidate<T>>>(
    top: T,
    n: u32,
    eval: F,
) -> Result<(Candidate<T>, u32)> {
    let step = top / c(f64::from(n - 1));
    let mut best = eval(T::zero())?;
    let mut best_i = 0u32;
    for i in 1..n {
        // (`min`: in subnormal arithmetic `top / 15 · 15` can round above `top`.)
        let cand = eval((step * c(f64::from(i))).min(top))?;
        if cand.cost() < best.cost() {
            best = cand;
            best_i = i;
        }
    }
    Ok((best, best_i))
}

/// Golden-section search over `(lo, hi)` with `n` (≥ 2) evaluations: the better of the
/// last two.
fn golden_section<T: Real, F: Fn(T) -> Result<Candidate<T>>>(
    (mut lo, mut hi): (T, T),
    n: u32,
    eval: F,
) -> Result<Candidate<T>> {
    let r: T = c(0.618_033_988_749_894_9);
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let mut c1 = eval(x1)?;
    let mut c2 = eval(x2)?;
    for _ in 2..n {
        if c1.cost() <= c2.cost() {
            hi = x2;
            x2 = x1;
            c2 = c1;
            x1 = hi - r * (hi - lo);
            c1 = eval(x1)?;
        } else {
            lo = x1;
            x1 = x2;
            c1 = c2;
            x2 = lo + r * (hi - lo);
            c2 = eval(x2)?;
        }
    }
    Ok(if c2.cost() < c1.cost() { c2 } else { c1 })
}

/// Samples of the path searched for a plane crossing by [`turn_crossing`].
pub const TURN_SAMPLES: u32 = 24;
/// Bisection steps that refine a crossing bracketed by two samples.
pub const TURN_BISECTIONS: u32 = 24;
/// The longest path [`turn_crossing`] looks along [s] (a gate's plane is crossed within a
/// fraction of a second of any early turn worth making).
pub const TURN_HORIZON: f64 = 1.5;

/// A turn toward the next gate made now, before this gate is passed: where it would cross
/// this gate's plane (see [`turn_crossing`]). Horizontal vectors in the heading frame; the
/// third components of `to_gate` and `normal` are vertical (z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnProblem<T> {
    /// The next gate's aim point − position [m].
    pub to_next: PerAxis<T>,
    /// Horizontal velocity [m/s].
    pub velocity: PerAxis<T>,
    /// The desired speed at the next gate [m/s] (what the look-ahead chose for it).
    pub next_speed: T,
    /// This gate's centre − position [m].
    pub to_gate: [T; 3],
    /// This gate's passing direction (unit).
    pub normal: [T; 3],
    /// Vertical velocity [m/s]: the altitude hold flies the vertical on its own, so the path
    /// extrapolates it.
    pub climb_rate: T,
    /// The horizontal acceleration the attitude loop delivers now [m/s²], kept per axis for
    /// the delay of its turn to the new command.
    pub accel_now: PerAxis<T>,
}

impl<T: Real> TurnProblem<T> {
    fn validate(&self) -> Result<()> {
        let d: T = c(MAX_GATE_DISTANCE);
        let vmax: T = c(crate::plan::MAX_AXIS_VELOCITY);
        for (field, v, limit) in [
            ("to_next.x", self.to_next.x, d),
            ("to_next.y", self.to_next.y, d),
            ("to_gate.x", self.to_gate[0], d),
            ("to_gate.y", self.to_gate[1], d),
            ("to_gate.z", self.to_gate[2], d),
            ("velocity.x", self.velocity.x, vmax),
            ("velocity.y", self.velocity.y, vmax),
            ("climb_rate", self.climb_rate, vmax),
            ("accel_now.x", self.accel_now.x, c(1e4)),
            ("accel_now.y", self.accel_now.y, c(1e4)),
        ] {
            bounded(field, v, limit, "within the documented range")?;
        }
        let n = self.normal;
        for v in n {
            finite("normal", v)?;
        }
        let norm2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
        if (norm2 - T::one()).abs() > c(1e-6) {
            return Err(crate::Error::OutOfRange {
                field: "normal",
                expected: "a unit vector",
            });
        }
        let s = finite("next_speed", self.next_speed)?;
        if s < T::zero() {
            return Err(crate::Error::OutOfRange {
                field: "next_speed",
                expected: "next_speed >= 0 m/s",
            });
        }
        Ok(())
    }
}

/// Where a turn toward the next gate made now would cross this gate's plane: the distance
/// from the gate's centre at the crossing [m], or `None` if the predicted path does not cross
/// the plane (in the passing direction) within [`TURN_HORIZON`] — or is past it already.
///
/// The path is the controller's own model of the turn: per axis the acceleration it has now
/// for `flip_delay(axis, now, new)` [s] (the attitude loop's effective delay for that change
/// of acceleration), then the next leg as the controller plans it (the larger error critical,
/// planned with its transition losses to `next_speed`; the other axis at its minimum-effort
/// angle for that ETA), with the drag and disturbance of `models`; the vertical straight on
/// (delays beyond 2 s are taken as 2 s). A gate runner
/// that starts on the next gate early (a racing line) can check with it that the early turn
/// still passes this gate. At most [`TURN_SAMPLES`] + [`TURN_BISECTIONS`] path evaluations
/// after two plans; no allocation.
///
/// ```
/// use bbmpc_core::lookahead::{turn_crossing, TurnProblem};
/// use bbmpc_core::{AxisLosses, AxisModel, PerAxis, Solver, Vehicle};
/// let veh = Vehicle::new(0.42_f64, 0.56, 0.5236, 9.80665).unwrap();
/// let models = PerAxis::new(AxisModel::pitch(&veh), AxisModel::roll(&veh, 0.0));
/// let (losses, solver) = (PerAxis::splat(AxisLosses::none()), Solver::new(1e-6, 100));
/// // 1 m before a gate at 3 m/s along x; the next gate 1.5 m on, straight or 3 m aside.
/// let turn = |side: f64| TurnProblem {
///     to_next: PerAxis::new(2.5, side),
///     velocity: PerAxis::new(3.0, 0.0),
///     next_speed: 2.0,
///     to_gate: [1.0, 0.0, 0.0],
///     normal: [1.0, 0.0, 0.0],
///     climb_rate: 0.0,
///     accel_now: PerAxis::splat(0.0),
/// };
/// let delay = |_, _, _| 0.1; // [s], whatever the axis and the change
/// let straight = turn_crossing(&turn(0.0), &models, &losses, &solver, delay).unwrap().unwrap();
/// let sharp = turn_crossing(&turn(3.0), &models, &losses, &solver, delay).unwrap().unwrap();
/// // Straight on it passes the centre; turning early it passes the gate 10-30 cm aside.
/// assert!(straight < 1e-6 && sharp > 0.1 && sharp < 0.3);
/// ```
pub fn turn_crossing<T: Real, F: Fn(AxisId, T, T) -> T>(
    problem: &TurnProblem<T>,
    models: &PerAxis<AxisModel<T>>,
    losses: &PerAxis<AxisLosses<T>>,
    solver: &Solver<T>,
    flip_delay: F,
) -> Result<Option<T>> {
    problem.validate()?;
    solver.validate()?;
    losses.x.validate()?;
    losses.y.validate()?;
    let p = problem;
    let crit = critical(&p.to_next);
    let nc = crit.other();
    let speed = p.next_speed.min(top_speed(&p.to_next, models));
    let plan = plan_with_valid_losses(
        &AxisProblem::new(p.to_next[crit], p.velocity[crit], speed),
        &models[crit],
        &losses[crit],
        solver,
    )?;
    let mut accel = PerAxis::splat(T::zero());
    accel[crit] = plan.accel;
    accel[nc] = min_effort_accel(
        &AxisProblem::new(p.to_next[nc], p.velocity[nc], T::zero()),
        plan.eta,
        &models[nc],
    )?;
    // The planned accelerate phase, or the whole leg when it brakes at once.
    let planned = match plan.status {
        PlanStatus::Nominal => plan.switch_time,
        _ => plan.eta,
    };
    let delay = PerAxis::from_fn(|axis| {
        let d = flip_delay(axis, p.accel_now[axis], accel[axis]);
        if d.is_finite() {
            d.clamp(T::zero(), c(2.0))
        } else {
            T::zero()
        }
    });
    let horizon = (max(delay.x, delay.y) + planned).min(c(TURN_HORIZON));
    // Displacement after `t` [s]: per axis the current acceleration for its delay, then the
    // new one.
    let at = |t: T| -> [T; 3] {
        let along = |axis: AxisId| {
            let m = &models[axis];
            let first = t.min(delay[axis]);
            let s = propagate(
                AxisState::new(T::zero(), p.velocity[axis]),
                p.accel_now[axis] + m.disturbance,
                m.drag_rate,
                first,
            );
            if t <= delay[axis] {
                s.position
            } else {
                propagate(s, accel[axis] + m.disturbance, m.drag_rate, t - delay[axis]).position
            }
        };
        [along(AxisId::X), along(AxisId::Y), p.climb_rate * t]
    };
    let n = p.normal;
    let side = |d: [T; 3]| {
        (d[0] - p.to_gate[0]) * n[0] + (d[1] - p.to_gate[1]) * n[1] + (d[2] - p.to_gate[2]) * n[2]
    };
    if side([T::zero(); 3]) >= T::zero() || horizon <= T::zero() {
        return Ok(None);
    }
    let step = horizon / c(f64::from(TURN_SAMPLES));
    let mut lo = T::zero();
    let mut found = None;
    for i in 1..=TURN_SAMPLES {
        let t = (step * c(f64::from(i))).min(horizon);
        if side(at(t)) >= T::zero() {
            found = Some(t);
            break;
        }
        lo = t;
    }
    let Some(mut hi) = found else {
        return Ok(None);
    };
    for _ in 0..TURN_BISECTIONS {
        let mid = (lo + hi) * c(0.5);
        if side(at(mid)) >= T::zero() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let d = at(hi);
    let (dx, dy, dz) = (
        d[0] - p.to_gate[0],
        d[1] - p.to_gate[1],
        d[2] - p.to_gate[2],
    );
    let offset = (dx * dx + dy * dy + dz * dz).sqrt_native();
    finite("turn_crossing", offset).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vehicle;

    fn models() -> PerAxis<AxisModel<f64>> {
        let veh = Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap();
        PerAxis::new(AxisModel::pitch(&veh), AxisModel::roll(&veh, 0.0))
    }

    fn solver() -> Solver<f64> {
        Solver::new(1e-7, 200)
    }

    fn none() -> PerAxis<AxisLosses<f64>> {
        PerAxis::splat(AxisLosses::none())
    }

    /// Brute force: the best of 2,000 speeds.
    fn brute(p: &PassingProblem<f64>) -> Candidate<f64> {
        let m = models();
        let top = top_speed(&p.to_gate, &m);
        (0..=2000)
            .map(|i| evaluate(p, top * f64::from(i) / 2000.0, &m, &none(), &solver()).unwrap())
            .min_by(|a, b| a.cost().total_cmp(&b.cost()))
            .unwrap()
    }

    fn problems() -> impl Iterator<Item = PassingProblem<f64>> {
        // Deterministic spread: gate 1–8 m ahead at any angle, the next leg any direction.
        (0..60).map(|i| {
            let f = f64::from(i);
            let (a1, a2) = (f * 2.399, f * 1.7 + 0.3);
            let (d1, d2) = (1.0 + (f * 0.37) % 7.0, 1.5 + (f * 0.61) % 5.0);
            PassingProblem::new(
                PerAxis::new(d1 * a1.cos(), d1 * a1.sin()),
                PerAxis::new((f * 0.13) % 2.0 - 1.0, (f * 0.29) % 2.0 - 1.0),
                PerAxis::new(d2 * a2.cos(), d2 * a2.sin()),
                if i % 3 == 0 { 0.0 } else { 1.5 },
                0.5,
            )
        })
    }

    #[test]
    fn the_choice_matches_a_brute_force_search() {
        for p in problems() {
            let chosen = passing_speed(&p, &models(), &none(), &solver()).unwrap();
            let best = brute(&p);
            assert_eq!(chosen.feasible, best.feasible, "{p:?}");
            // Within 0.5 % (and 5 ms) of the best of 2,000 speeds.
            assert!(
                chosen.time <= best.time() * 1.005 + 0.005,
                "{p:?}: chose {} s at {} m/s, brute force {} s at {} m/s",
                chosen.time,
                chosen.speed,
                best.time(),
                best.speed
            );
            assert!(chosen.evaluations <= GRID + REFINE);
        }
    }

    #[test]
    fn never_chooses_a_speed_that_misses_the_next_gate() {
        let m = models();
        for p in problems() {
            let chosen = passing_speed(&p, &m, &none(), &solver()).unwrap();
            let again = evaluate(&p, chosen.speed, &m, &none(), &solver()).unwrap();
            let any_feasible = (0..=200).any(|i| {
                let s = top_speed(&p.to_gate, &m) * f64::from(i) / 200.0;
                evaluate(&p, s, &m, &none(), &solver()).unwrap().feasible
            });
            if any_feasible {
                assert!(chosen.feasible && again.feasible, "{p:?}");
            }
        }
    }

    #[test]
    fn a_hairpin_is_passed_slower_than_a_straight() {
        let m = models();
        let straight = PassingProblem::new(
            PerAxis::new(4.0, 0.0),
            PerAxis::splat(0.0),
            PerAxis::new(4.0, 0.0),
            0.0,
            0.5,
        );
        let hairpin = PassingProblem {
            to_next: PerAxis::new(-4.0, 1.0),
            ..straight
        };
        let fast = passing_speed(&straight, &m, &none(), &solver()).unwrap();
        let slow = passing_speed(&hairpin, &m, &none(), &solver()).unwrap();
        assert!(fast.speed > 3.0 && slow.speed < 1.5, "{fast:?} {slow:?}");
        assert!(fast.passing_velocity.x > 0.0);
    }

    #[test]
    fn last_ticks_choice_is_kept_unless_clearly_beaten() {
        let m = models();
        for p in problems() {
            let top = top_speed(&p.to_gate, &m);
            for prev in [0.0, 0.5 * top, top] {
                let warm =
                    passing_speed(&p.with_previous(Some(prev)), &m, &none(), &solver()).unwrap();
                let kept = evaluate(&p, prev, &m, &none(), &solver()).unwrap();
                assert!(warm.evaluations <= COARSE + LOCAL + 1 + GRID + REFINE);
                assert!(
                    warm.time <= kept.time() + 1e-12 || !kept.feasible,
                    "{p:?} {prev}"
                );
                if warm.speed != prev && warm.feasible == kept.feasible {
                    assert!(warm.time < kept.time() - HYSTERESIS, "{p:?} {prev}");
                }
            }
        }
    }

    #[test]
    fn warm_ticks_find_the_best_speed_from_any_start() {
        // A few ticks from any start reach what the cold search (and brute force) finds: a
        // start far from the best walks by at least a grid step a tick (the local bracket),
        // or jumps to a coarse point that clearly beats it.
        let m = models();
        for p in problems() {
            let best = brute(&p);
            let top = top_speed(&p.to_gate, &m);
            for start in [0.0, 0.5 * top, top] {
                let mut speed = start;
                let mut warm = None;
                for _ in 0..6 {
                    let w = passing_speed(&p.with_previous(Some(speed)), &m, &none(), &solver())
                        .unwrap();
                    speed = w.speed;
                    warm = Some(w);
                }
                let warm = warm.unwrap();
                assert_eq!(warm.feasible, best.feasible, "{p:?} from {start}");
                // Within 1 % (and the hysteresis) of the best of 2,000 speeds.
                assert!(
                    warm.time <= best.time() * 1.01 + HYSTERESIS,
                    "{p:?} from {start}: {} s at {} m/s, brute force {} s at {} m/s",
                    warm.time,
                    warm.speed,
                    best.time(),
                    best.speed
                );
            }
        }
    }

    #[test]
    fn warm_ticks_keep_the_time_within_10_ms_of_a_cold_search_along_a_flight() {
        // Fly each problem's first leg at its velocity, one 512 Hz tick at a time, choosing
        // warm from the last tick: every tick's time within 10 ms of a cold search there.
        let m = models();
        let dt = 1.0 / 512.0;
        for p in problems().step_by(3) {
            let mut here = p;
            let mut speed = None;
            for _ in 0..256 {
                let warm =
                    passing_speed(&here.with_previous(speed), &m, &none(), &solver()).unwrap();
                let cold = passing_speed(&here, &m, &none(), &solver()).unwrap();
                assert_eq!(warm.feasible, cold.feasible, "{here:?}");
                assert!(
                    warm.time <= cold.time + 0.010,
                    "{here:?}: {warm:?} vs {cold:?}"
                );
                speed = Some(warm.speed);
                let step = PerAxis::new(here.velocity.x * dt, here.velocity.y * dt);
                here.to_gate = PerAxis::new(here.to_gate.x - step.x, here.to_gate.y - step.y);
            }
        }
    }

    #[test]
    fn subnormal_models_stay_within_the_top_speed() {
        // Found by the fuzz target: in subnormal arithmetic the last grid speed, top/15·15,
        // rounded above the top speed.
        let p = PassingProblem::new(
            PerAxis::new(1.874554693e-314, 7.746817145780123e-304),
            PerAxis::new(0.0, 7.46014145e-316),
            PerAxis::new(6.63123685e-316, 2.481040258324024e-265),
            3.785766995733679e-270,
            1.0410273767365e-42,
        )
        .with_previous(Some(1.112536931041434e-308));
        let m = PerAxis::new(
            AxisModel::new(2.1925054874527865e-52, 1.95893733e-316),
            AxisModel::new(6.67e-322, 0.011719688773155212).with_disturbance(3.16e-322),
        );
        let loss = crate::LinearLoss {
            dt: [1.0410273767365e-42, 2.99948681906607e-310],
            dx: [7.41841230137653e-68, 1.0410273767909543e-42],
            dv: [2.089117015449847e-53, 2.4238309771327874e-52],
        };
        let losses = PerAxis::splat(AxisLosses::symmetric(loss));
        let chosen = passing_speed(&p, &m, &losses, &Solver::default()).unwrap();
        assert!(chosen.speed <= top_speed(&p.to_gate, &m));
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let m = models();
        let ok = PassingProblem::new(
            PerAxis::new(4.0, 0.0),
            PerAxis::splat(0.0),
            PerAxis::new(4.0, 0.0),
            0.0,
            0.5,
        );
        for bad in [
            PassingProblem { radius: 0.0, ..ok },
            PassingProblem {
                radius: f64::NAN,
                ..ok
            },
            PassingProblem {
                next_speed: -1.0,
                ..ok
            },
            PassingProblem {
                to_next: PerAxis::new(f64::INFINITY, 0.0),
                ..ok
            },
            PassingProblem {
                to_gate: PerAxis::new(1e9, 0.0),
                ..ok
            },
            PassingProblem {
                velocity: PerAxis::new(0.0, f64::NAN),
                ..ok
            },
        ] {
            assert!(
                passing_speed(&bad, &m, &none(), &solver()).is_err(),
                "{bad:?}"
            );
        }
        assert!(passing_speed(&ok, &m, &none(), &solver()).is_ok());
    }
}
