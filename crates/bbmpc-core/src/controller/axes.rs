//! Per-tick decisions about the two axes: which one is critical, when the hold takes over,
//! and the acceleration each axis flies (the bang-bang plan or its braking re-optimisation on
//! the critical axis, the minimum-effort profile on the other).

use super::config::ControllerConfig;
use super::state::{Phase, State};
use super::Controller;
use crate::axis::{AxisId, PerAxis};
use crate::brake::brake_accel;
use crate::error::Result;
use crate::min_effort::{min_effort_accel, min_effort_profile, synchronised_profile};
use crate::plan::{plan_with_valid_losses, AxisModel, AxisPlan, AxisProblem, PlanStatus};
use crate::transition::SwitchSnapshot;
use crate::{c, max, min, Real};

/// The critical axis changes only if the other error is larger by the hysteresis ratio plus
/// this much [m], so near-diagonal moves do not chatter.
const AXIS_SWITCH_MARGIN: f64 = 0.05;
/// "Desired speed crossed" with this slack [m/s]: an exact stop only approaches 0.
const SLOWED_SLACK: f64 = 0.02;
/// The switch is commanded when it is due within this fraction of a tick.
const SWITCH_WITHIN_TICKS: f64 = 0.5;
/// A level-out's speed stays below this fraction of the terminal speed.
const LEVEL_OUT_TERMINAL_FRACTION: f64 = 0.5;
/// The aim-short margin never takes more than this fraction of the remaining error.
const MAX_AIM_SHORT_FRACTION: f64 = 0.5;

/// What a tick measured, in the heading frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tick<T> {
    /// Target − position per axis [m] (predicted across the latency).
    pub e: PerAxis<T>,
    /// Velocity per axis [m/s] (likewise).
    pub v: PerAxis<T>,
    /// The user's desired speed at the target [m/s] (0: stop there).
    pub target_speed: T,
    /// The same, capped below the critical axis' terminal speed [m/s].
    pub vd: T,
    /// The arrival margin's component along each axis [m]: the margin is measured along the
    /// way to the target (a per-axis margin stopped a diagonal move 3 cm short on both axes,
    /// 4.2 cm from the target, and the hold took a second for the rest).
    pub margin: PerAxis<T>,
}

impl<T: Real> Tick<T> {
    /// This tick's measurement, with `arrival_margin` [m] split along the way to the target.
    /// The distance is the octagonal norm max + (√2 − 1)·min, within 8 % of the Euclidean
    /// one and without a square root (libm's costs a few hundred Cortex-M4F instructions): the
    /// margin along the way is 0.92–1 of `arrival_margin`.
    pub fn new(e: PerAxis<T>, v: PerAxis<T>, target_speed: T, vd: T, arrival_margin: T) -> Self {
        let (a, b) = (e.x.abs(), e.y.abs());
        let distance = max(a, b) + c::<T>(core::f64::consts::SQRT_2 - 1.0) * min(a, b);
        let margin = if distance > T::zero() {
            e.map(|x| arrival_margin * x.abs() / distance)
        } else {
            PerAxis::splat(T::zero())
        };
        Tick {
            e,
            v,
            target_speed,
            vd,
            margin,
        }
    }
}

/// What levelling out costs at the end of a stop. The attitude loop does not drop a braking
/// tilt at once: commanded level from a deceleration `a`, the vehicle still loses `a·∫ê` of
/// speed and covers `a·∫t·ê` after its speed is gone ([`crate::AttitudeModel::step_moments`]).
/// A stop that brakes until the speed is zero therefore ends short and backing up (Crazyflow:
/// 8 cm back at 0.44 m/s, then the hold rang for half a second). So the braking plan aims at
/// this speed, this far short of the target, and hands over there to the hold, which knows
/// the tilt is still on its way (see [`super::hold::hold_accel`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LevelOut<T> {
    /// Speed toward the target at which to level out [m/s].
    pub speed: T,
    /// Distance covered while levelling out [m].
    pub distance: T,
}

impl<T: Real> LevelOut<T> {
    /// The braking problem that levels out here: down to this speed (beyond the desired
    /// `vd`), this far short of `problem`'s target. The speed stays below `model`'s terminal
    /// speed (a plan cannot aim at more; a heavily damped vehicle can have a level-out speed
    /// above it).
    pub fn short_of(&self, problem: AxisProblem<T>, vd: T, model: &AxisModel<T>) -> AxisProblem<T> {
        let left = short_by(problem.error, self.distance);
        let terminal = (model.accel_max - model.disturbance.abs()) / model.drag_rate;
        let most = terminal * c(LEVEL_OUT_TERMINAL_FRACTION);
        let speed = max(vd, min(vd + self.speed, most));
        AxisProblem::new(left, problem.velocity, speed)
    }

    /// No level-out (no attitude model, a fly-through target, or not braking).
    pub fn none() -> Self {
        LevelOut {
            speed: T::zero(),
            distance: T::zero(),
        }
    }
}

/// The error `err` [m] shortened by `by` [m], by at most `MAX_AIM_SHORT_FRACTION` of it.
fn short_by<T: Real>(err: T, by: T) -> T {
    let short = max(err.abs() - by, err.abs() * c(MAX_AIM_SHORT_FRACTION));
    if err >= T::zero() {
        short
    } else {
        -short
    }
}

/// What a tick's plan reports besides the acceleration.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TickPlan<T> {
    pub eta: T,
    pub status: PlanStatus,
    pub iterations: u32,
    /// The critical axis' braking cannot stop in time even at the model's full deceleration:
    /// its tilt goes to the limit, whatever the tick's vertical force.
    pub braking_saturated: bool,
}

impl<T: Real> TickPlan<T> {
    pub fn hold() -> Self {
        TickPlan {
            eta: T::zero(),
            status: PlanStatus::AtTarget,
            iterations: 0,
            braking_saturated: false,
        }
    }
}

/// Critical-axis choice (the larger error), with hysteresis, changed only while
/// accelerating; a new critical axis starts a new move.
pub(crate) fn select_critical_axis<T: Real>(
    st: &mut State<T>,
    e: &PerAxis<T>,
    hysteresis: T,
) -> AxisId {
    let larger = if e.y.abs() > e.x.abs() {
        AxisId::Y
    } else {
        AxisId::X
    };
    let crit = match (st.phase, st.critical) {
        (_, None) => larger,
        (Phase::Accelerate, Some(cur)) => {
            let margin = e[cur].abs() * (T::one() + hysteresis) + c(AXIS_SWITCH_MARGIN);
            if e[cur.other()].abs() > margin {
                larger
            } else {
                cur
            }
        }
        (_, Some(cur)) => cur,
    };
    if st.critical != Some(crit) {
        st.critical = Some(crit);
        st.warm_switch = PerAxis::splat(None);
        st.warm_brake = PerAxis::splat(None);
        st.start_move(e[crit]);
        st.phase = Phase::Accelerate;
    }
    crit
}

/// Hand-over (paper §6.3): once the target position or the desired speed is crossed the hold
/// takes over; a vehicle that slowed down well short plans a fresh move instead.
pub(crate) fn hand_over<T: Real>(
    st: &mut State<T>,
    crit: AxisId,
    e: &PerAxis<T>,
    v: &PerAxis<T>,
    vd: T,
    level_out_speed: T,
    cfg: &ControllerConfig<T>,
) {
    let capture_radius = cfg.capture_radius;
    if st.phase == Phase::Hold {
        return;
    }
    let crossed = e[crit] * st.direction <= T::zero();
    // Crossed too fast while braking: keep braking at full tilt (see `overspeed_brake`).
    let overspeed = cfg.overspeed_brake > T::zero()
        && st.phase == Phase::Brake
        && crossed
        && v[crit] * st.direction > vd + cfg.overspeed_brake;
    st.overspeed = overspeed;
    if overspeed {
        return;
    }
    let slowed = st.phase == Phase::Brake
        && v[crit] * st.direction <= vd + level_out_speed + c(SLOWED_SLACK);
    if crossed || (slowed && e[crit].abs() <= capture_radius) {
        st.phase = Phase::Hold;
        st.integral = PerAxis::splat(T::zero());
    } else if slowed {
        st.phase = Phase::Accelerate;
        st.start_move(e[crit]);
    }
}

impl<T: Real> Controller<T> {
    /// The error the bang-bang plans of `axis` aim at: short of a stop target by the arrival
    /// margin's component along this axis ([`Tick::margin`]).
    pub(crate) fn aim(&self, err: T, tick: &Tick<T>, axis: AxisId) -> T {
        if tick.target_speed != T::zero() {
            return err;
        }
        short_by(err, tick.margin[axis])
    }

    /// A full flip of `axis`, from +tilt limit to −tilt limit [rad].
    fn full_flip(&self, axis: AxisId) -> T {
        c::<T>(2.0)
            * match axis {
                AxisId::X => self.vehicle.max_pitch,
                AxisId::Y => self.vehicle.max_roll,
            }
    }

    /// With a coupled attitude loop, the losses and duration of the critical flip when the
    /// non-critical axis flips with it (its synchronised profile): the rotation is the
    /// hypotenuse of the two flips, and the critical axis gets its share of the rate limit.
    /// The non-critical flip ends at the braking its re-optimisation will choose at the
    /// switch (predicted from where the axis will be then), not at the synchronised
    /// profile's second command: near a diagonal that one saturates, and a rotation planned to
    /// full tilt on both axes made the switch early and the move stop 8 cm short.
    // Inlined: called out of line, its frame and its braking search's stacked on the tick's
    // own as the deepest chain of an adaptive tick (Cortex-M4F, `scripts/mcu.sh`: 1,060 B of
    // stack, 1,000 B inlined; both flights' ticks also 2-4 % fewer instructions, flash
    // +0.9 KB).
    #[inline(always)]
    fn shared_flip(
        &self,
        st: &mut State<T>,
        crit: AxisId,
        tick: &Tick<T>,
        k: T,
        nc_model: &AxisModel<T>,
    ) -> Option<(crate::transition::AxisLosses<T>, T)> {
        if !(self.config.coupled_tilt && st.nc_synced) {
            return None;
        }
        let veh = &self.vehicle;
        let own = self.full_flip(crit);
        let nc = crit.other();
        let first = st.last_accel[nc];
        let ts = st.warm_switch[crit].unwrap_or(T::zero()).max(T::zero());
        let at_switch = crate::prediction::propagate(
            crate::prediction::AxisState::new(T::zero(), tick.v[nc]),
            first + nc_model.disturbance,
            nc_model.drag_rate,
            ts,
        );
        let problem = AxisProblem::new(
            self.aim(tick.e[nc] - at_switch.position, tick, nc),
            at_switch.velocity,
            T::zero(),
        )
        .with_hint(st.warm_brake[nc]);
        // Warm-started from last tick's answer, which moves little from tick to tick (the
        // cold search was a quarter of a coupled loop's accelerating tick). The synchronised
        // axis does not brake yet, so its braking warm start is free; at the switch it is
        // the prediction its first braking tick re-solves.
        let braking = match brake_accel(&problem, nc_model, &self.config.solver) {
            Ok(b) => {
                st.warm_brake[nc] = b.exact.then_some(b.accel.abs());
                b.accel
            }
            Err(_) => {
                st.warm_brake[nc] = None;
                st.nc_brake_accel
            }
        };
        let other = veh.pitch_for_accel(first) - veh.pitch_for_accel(braking);
        let share = own / (own * own + other * other).sqrt_native();
        self.compensation.for_shared_flip(crit, k, share)
    }

    /// The critical axis' acceleration: the bang-bang plan while accelerating (switching to
    /// braking when due), full braking while the attitude rotates, then the re-optimised
    /// braking (paper §3.2.2).
    pub(crate) fn critical_accel(
        &self,
        st: &mut State<T>,
        crit: AxisId,
        tick: &Tick<T>,
        model: &AxisModel<T>,
        nc_model: &AxisModel<T>,
        out: &mut TickPlan<T>,
    ) -> Result<T> {
        let cfg = &self.config;
        let aimed = self.aim(tick.e[crit], tick, crit);
        let problem = AxisProblem::new(aimed, tick.v[crit], tick.vd);
        let full_brake = -model.accel_max * st.direction;
        if st.phase == Phase::Accelerate {
            let hint = st.warm_switch[crit].map(|t| t - cfg.dt);
            let shared = self.shared_flip(st, crit, tick, model.drag_rate, nc_model);
            let adjusted = match shared {
                Some((l, _)) => Some(l),
                None => self.compensation.for_axis_at(crit, model.drag_rate),
            };
            let losses = adjusted
                .as_ref()
                .unwrap_or(self.compensation.for_axis(crit));
            // Roll brakes at the pitch the non-critical axis will brake at (Eq. 5: a diagonal
            // move against a crosswind accelerates at 29° of pitch and brakes at 10°, 10 %
            // less roll authority). For stops: a fly-through keeps its speed and its pitch.
            let planned = match (crit, tick.vd == T::zero()) {
                (AxisId::Y, true) => {
                    // Full roll at zero pitch (with the lift), then at the braking pitch.
                    let level = model.accel_max / st.last_sec_pitch;
                    let lift = level / self.tilts.full_accel(AxisId::Y);
                    let sec = self.tilts.sec_for(AxisId::X, st.nc_brake_accel / lift);
                    let braking = level * sec * (T::one() - cfg.brake_reserve);
                    braking_model(model, braking, aimed)
                }
                (AxisId::X, true) if cfg.brake_reserve > T::zero() => {
                    let braking = model.accel_max * (T::one() - cfg.brake_reserve);
                    braking_model(model, braking, aimed)
                }
                _ => *model,
            };
            let plan =
                plan_with_valid_losses(&problem.with_hint(hint), &planned, losses, &cfg.solver)?;
            st.warm_switch[crit] = (plan.status == PlanStatus::Nominal).then_some(plan.switch_time);
            *out = TickPlan {
                eta: plan.eta,
                status: plan.status,
                iterations: out.iterations + plan.iterations,
                braking_saturated: false,
            };
            if !switches_now(&plan, cfg.dt) {
                return Ok(plan.accel);
            }
            st.phase = Phase::Brake;
            st.flip_time = match shared {
                Some((_, time)) => time,
                None => self.compensation.transition_time(crit),
            };
            st.brake_elapsed = cfg.dt;
            st.brake_eta = plan.eta;
            if self.compensation.is_online() {
                st.switch_snapshot = Some(SwitchSnapshot {
                    axis: crit,
                    direction: st.direction,
                    error: tick.e[crit],
                    speed: tick.v[crit] * st.direction,
                    elapsed: T::zero(),
                });
            }
            return Ok(full_brake);
        }
        if st.overspeed || st.brake_elapsed < st.flip_time {
            // Rotating into the brake: hold full braking until the rotation is done (the
            // paper's forced braking period, Fig. 8).
            out.status = PlanStatus::BrakeNow;
            out.eta = (st.brake_eta - st.brake_elapsed).max(T::zero());
            st.brake_elapsed += cfg.dt;
            return Ok(full_brake);
        }
        st.brake_elapsed += cfg.dt;
        let problem = if tick.target_speed == T::zero() && !st.overspeed {
            // Stops level out where the lag's last braking ends at the target.
            self.level_out_at(crit, st.last_accel[crit], model.accel_max)
                .short_of(problem, tick.vd, model)
        } else {
            problem
        };
        let b = brake_accel(&problem.with_hint(st.warm_brake[crit]), model, &cfg.solver)?;
        st.warm_brake[crit] = b.exact.then_some(b.accel.abs());
        out.braking_saturated = !b.exact;
        out.status = if b.exact {
            PlanStatus::Nominal
        } else {
            PlanStatus::BrakeNow
        };
        out.iterations += b.iterations;
        out.eta = b.eta;
        Ok(b.accel)
    }

    /// After a stop's hand-over, the non-critical axis' braking while it is still on its way
    /// down to its own level-out speed: the critical axis hands over at its level-out speed,
    /// which can come while the other still brakes (a soft hold let that axis coast 2 cm past
    /// its target). It keeps the braking its re-optimisation chose last (re-solving it on
    /// each hold tick cost the Cortex-M4F's hold ticks 1,221 → 2,890 instructions); `None`
    /// once it is at its level-out speed, and from then on.
    /// `e`, `v` are the axis' error and velocity, `accel_max` its full tilt's acceleration.
    pub(crate) fn finish_non_critical(
        &self,
        st: &mut State<T>,
        axis: AxisId,
        (e, v): (T, T),
        target_speed: T,
        accel_max: T,
    ) -> Option<T> {
        if !st.nc_braking || target_speed != T::zero() {
            return None;
        }
        let lo = self.level_out_at(axis, st.nc_brake_accel, accel_max);
        // Braking still opposes the motion toward the target, and the speed is above the
        // level-out's.
        let braking = st.nc_brake_accel * v < T::zero();
        if !braking || e * v <= T::zero() || v.abs() <= lo.speed + c(SLOWED_SLACK) {
            st.nc_braking = false;
            return None;
        }
        Some(st.nc_brake_accel)
    }

    /// The non-critical axis' acceleration: for stop targets a minimum-effort profile that
    /// arrives at rest at the critical ETA (flipped early by the attitude delay, then its
    /// braking re-optimised); for fly-through targets the paper's constant angle.
    pub(crate) fn non_critical_accel(
        &self,
        st: &mut State<T>,
        axis: AxisId,
        tick: &Tick<T>,
        model: &AxisModel<T>,
        out: &mut TickPlan<T>,
    ) -> Result<T> {
        let cfg = &self.config;
        if tick.target_speed != T::zero() {
            let position_only = AxisProblem::new(tick.e[axis], tick.v[axis], T::zero());
            let accel = min_effort_accel(&position_only, out.eta, model)?;
            st.nc_brake_accel = accel;
            return Ok(accel);
        }
        // Arrive at rest (beyond the paper's position-only constant angle).
        let problem = AxisProblem::new(self.aim(tick.e[axis], tick, axis), tick.v[axis], T::zero());
        // A synchronised profile flips when the critical axis does.
        if st.nc_synced && st.phase != Phase::Accelerate {
            st.nc_braking = true;
        }
        st.nc_synced = false;
        // With a coupled loop the tilt flips once, both axes together (a one-axis flip made
        // while the other is tilted is a yaw-heavy rotation for an SO(3) loop); independent
        // loops keep the minimum-effort profile's own switch (the synchronised one settled
        // the circle's last stop 43 ms later there).
        if self.config.coupled_tilt && !st.nc_braking && st.phase == Phase::Accelerate {
            if let Some(ts) = st.warm_switch[axis.other()] {
                // Commanded with the critical switch, the flip takes effect a delay later:
                // that of the whole rotation, which this axis moves through in proportion.
                let own = (self.vehicle.pitch_for_accel(st.last_accel[axis])
                    - self.vehicle.pitch_for_accel(st.nc_brake_accel))
                .abs();
                let critical = self.full_flip(axis.other());
                let rotation = (own * own + critical * critical).sqrt_native();
                let lead = self.compensation.flip_delay(rotation, axis);
                if let Some(p) = synchronised_profile(&problem, ts + lead, out.eta, model)? {
                    st.nc_synced = true;
                    st.nc_brake_accel = p.second;
                    return Ok(p.first);
                }
            }
        }
        if st.nc_braking {
            // Levelling out with the critical axis: this one's braking tilt returns to level
            // at the same time (see `LevelOut`).
            let problem = if st.phase == Phase::Brake {
                self.level_out_at(axis, st.last_accel[axis], model.accel_max)
                    .short_of(problem, tick.vd, model)
            } else {
                problem
            };
            // Re-optimised from where the lag still takes it: during its flip the axis still
            // accelerates, which a braking planned as if the tilt were there at once did not
            // see (Crazyflow, a 2.1 m diagonal descent: it chose 19° while the pitch still
            // flipped from +28°, and the axis passed its target by 8 cm).
            let problem = self.through_the_lag(st, axis, problem);
            let b = brake_accel(&problem.with_hint(st.warm_brake[axis]), model, &cfg.solver)?;
            st.warm_brake[axis] = b.exact.then_some(b.accel.abs());
            out.iterations += b.iterations;
            st.nc_brake_accel = b.accel;
            return Ok(b.accel);
        }
        let hint = st.warm_switch[axis].map(|t| t - cfg.dt);
        let prof = min_effort_profile(&problem.with_hint(hint), out.eta, model, &cfg.solver)?;
        st.warm_switch[axis] = Some(prof.switch_time);
        out.iterations += prof.iterations;
        // Flip early by the attitude loop's effective delay for this flip, then latch.
        let step = self.vehicle.pitch_for_accel(prof.accel).abs() * c(2.0);
        let lead = self.compensation.flip_delay(step, axis);
        st.nc_brake_accel = prof.bias - prof.accel;
        let switch_now = if prof.saturated {
            // This axis cannot make the critical ETA (it has less speed for about the same
            // distance): it flies its own time-optimal stop, switched as a critical axis is,
            // with its transition losses. The saturated profile's switch receded with the
            // ETA, so the axis kept accelerating to catch up and braked late (Crazyflow, a
            // 2.2 m diagonal climb: 0.20 m past the target).
            let adjusted = self.compensation.for_axis_at(axis, model.drag_rate);
            let losses = adjusted
                .as_ref()
                .unwrap_or(self.compensation.for_axis(axis));
            let own = plan_with_valid_losses(&problem, model, losses, &cfg.solver)?;
            out.iterations += own.iterations;
            switches_now(&own, cfg.dt)
        } else {
            prof.switch_time <= cfg.dt * c(SWITCH_WITHIN_TICKS) + lead
        };
        if switch_now {
            st.nc_braking = true;
            Ok(prof.bias - prof.accel)
        } else {
            Ok(prof.bias + prof.accel)
        }
    }

    /// `problem` as a plan whose acceleration acts at once must see it for `axis` to arrive
    /// where the attitude loop's lag takes it. Through the first-order lag τ the hold models
    /// (`hold_lag`), the axis accelerates at `lagged_accel` now and reaches the last command
    /// only later: their difference d decays as e^(−t/τ), which adds the speed d·τ and, over
    /// the rest of the move, the distance d·τ·t − d·τ². The plan therefore starts d·τ faster
    /// and d·τ² further back. No change without an attitude model (τ = 0).
    pub(crate) fn through_the_lag(
        &self,
        st: &State<T>,
        axis: AxisId,
        problem: AxisProblem<T>,
    ) -> AxisProblem<T> {
        let tau = self.hold_lag;
        let speed = (st.lagged_accel[axis] - st.last_accel[axis]) * tau;
        AxisProblem {
            error: problem.error + speed * tau,
            velocity: problem.velocity + speed,
            ..problem
        }
    }
}

/// Whether `plan` brakes this tick: it says so, or its switch falls within this tick.
fn switches_now<T: Real>(plan: &AxisPlan<T>, dt: T) -> bool {
    plan.status == PlanStatus::BrakeNow
        || (plan.status == PlanStatus::Nominal && plan.switch_time <= dt * c(SWITCH_WITHIN_TICKS))
}

/// The model a switch is planned with when the axis accelerates at `model.accel_max` toward
/// `error`'s sign and brakes at `braking` [m/s²]. The plan is symmetric (±a' + d'), so that is
/// a' = (a + braking)/2 with the disturbance shifted by (a − braking)/2 toward the target.
fn braking_model<T: Real>(model: &AxisModel<T>, braking: T, error: T) -> AxisModel<T> {
    let half = (model.accel_max - braking) * c(0.5);
    if half == T::zero() {
        return *model;
    }
    let accel_max = model.accel_max - half;
    let toward = if error >= T::zero() { half } else { -half };
    let bound = accel_max * c(super::MAX_DISTURBANCE_FRACTION);
    AxisModel {
        accel_max,
        disturbance: (model.disturbance + toward).clamp(-bound, bound),
        ..*model
    }
}
