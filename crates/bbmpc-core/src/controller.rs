//! The bang-bang MPC: re-plans every tick and composes the plan, the minimum-effort axis,
//! the braking re-optimisation, transition compensation and the hold PID.

use crate::bisection::Solver;
use crate::error::{bounded, finite, positive, Error, Result};
use crate::min_effort::{min_effort_accel, min_effort_profile_near};
use crate::plan::{brake_accel_near, plan_axis_near, PlanStatus};
use crate::prediction::{propagate, AxisState};
use crate::transition::{LinearLoss, Rls2, Transition};
use crate::vehicle::Vehicle;
use crate::{c, Real};

/// Phase of the maneuver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    /// Full tilt toward the target along the critical axis.
    Accelerate = 0,
    /// Braking along the critical axis (full tilt during the transition, then re-optimised).
    Brake = 1,
    /// Target and desired speed crossed: the low-gain hold PID flies (paper §6.3).
    Hold = 2,
}

/// Horizontal axis of the heading frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum AxisId {
    /// Longitudinal (pitch) axis.
    X = 0,
    /// Lateral (roll) axis.
    Y = 1,
}

/// Gains of the low-gain position hold that takes over after the target is crossed.
/// Acceleration command per horizontal axis: `kp·e − kd·v + ki·∫e` [m/s²].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldGains<T> {
    /// Position gain [1/s²].
    pub kp: T,
    /// Velocity gain [1/s].
    pub kd: T,
    /// Integral gain [1/s³].
    pub ki: T,
    /// Bound on |∫e| [m·s] (anti-windup).
    pub integral_limit: T,
}

/// Controller settings (everything but the vehicle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig<T> {
    /// Control period [s] (the paper ran at 512 Hz).
    pub dt: T,
    /// Switching-time solver: tolerance [s] and iteration bound.
    pub solver: Solver<T>,
    /// The critical axis changes only when the other error exceeds it by this ratio
    /// (plus 5 cm), so near-diagonal moves do not chatter between axes.
    pub axis_hysteresis: T,
    /// If the speed drops to the desired speed within this distance of the target [m],
    /// the hold PID takes over; farther out the controller plans a new move.
    pub capture_radius: T,
    /// For stop targets (target speed 0) the bang-bang plan aims this far short of the
    /// target [m] and the hold PID flies the rest. Full-tilt braking turns any residual
    /// prediction error δ into a crossing speed of √(2·a·δ) — 0.5 m/s for 2 cm — so a small
    /// aim-short margin is what makes the arrival as gentle as a PID's. 0 disables.
    pub arrival_margin: T,
    /// The hold PID (paper §6.3: "a low-gain PID").
    pub hold: HoldGains<T>,
    /// Altitude hold: vertical acceleration `kp_z·e_z − kd_z·v_z` [1/s², 1/s].
    pub altitude_kp: T,
    /// See `altitude_kp`.
    pub altitude_kd: T,
    /// Altitude integral gain [1/s³] on ∫e_z (bounded to ±1 m·s): removes the steady offset
    /// left by a mass or thrust mismatch. Integrates only in quasi-steady flight (|e_z| ≤ 1 m, |v_z| ≤ 0.25 m/s).
    pub altitude_ki: T,
    /// Maximum collective thrust [N]; 0 = unlimited.
    pub max_thrust: T,
    /// Transition compensation (paper §5).
    pub transition: Transition<T>,
    /// Known delay [s] between a command and its effect (estimation plus transport). The
    /// measured state is first predicted that far ahead with the last command's acceleration,
    /// so the plan starts where the vehicle will be when this command acts. 0 disables.
    pub latency: T,
}

impl<T: Real> Default for ControllerConfig<T> {
    fn default() -> Self {
        ControllerConfig {
            dt: c(1.0 / 512.0),
            solver: Solver::default(),
            axis_hysteresis: c(0.2),
            capture_radius: c(0.2),
            arrival_margin: c(0.03),
            hold: HoldGains {
                kp: c(2.0),
                kd: c(2.5),
                ki: c(0.2),
                integral_limit: c(1.0),
            },
            altitude_kp: c(6.0),
            altitude_kd: c(4.0),
            altitude_ki: c(3.0),
            max_thrust: T::zero(),
            transition: Transition::None,
            latency: T::zero(),
        }
    }
}

impl<T: Real> ControllerConfig<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        positive("dt", self.dt)?;
        positive("solver.tolerance", self.solver.tolerance)?;
        if self.solver.max_iterations == 0 {
            return Err(Error::OutOfRange {
                field: "solver.max_iterations",
                expected: ">= 1",
            });
        }
        for (field, v) in [
            ("axis_hysteresis", self.axis_hysteresis),
            ("capture_radius", self.capture_radius),
            ("arrival_margin", self.arrival_margin),
            ("hold.kp", self.hold.kp),
            ("hold.kd", self.hold.kd),
            ("hold.ki", self.hold.ki),
            ("hold.integral_limit", self.hold.integral_limit),
            ("altitude_kp", self.altitude_kp),
            ("altitude_kd", self.altitude_kd),
            ("altitude_ki", self.altitude_ki),
            ("max_thrust", self.max_thrust),
            ("latency", self.latency),
        ] {
            if finite(field, v)? < T::zero() {
                return Err(Error::OutOfRange {
                    field,
                    expected: ">= 0",
                });
            }
        }
        self.transition.validate()
    }
}

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<T> {
    /// Pitch [rad] in the heading frame; positive accelerates toward +x.
    pub pitch: T,
    /// Roll [rad] in the heading frame; positive accelerates toward +y.
    pub roll: T,
    /// Collective thrust [N].
    pub thrust: T,
    /// Predicted time to arrival [s] (0 in hold).
    pub eta: T,
    /// Maneuver phase.
    pub phase: Phase,
    /// Which axis flies bang-bang.
    pub critical: AxisId,
    /// Status of this tick's critical-axis plan.
    pub status: PlanStatus,
    /// Root-finder evaluations spent this tick.
    pub iterations: u32,
}

/// The maneuver memory kept between ticks. Copied, updated, and committed only when a tick
/// succeeds, so a bad input leaves it untouched.
#[derive(Debug, Clone, Copy, PartialEq)]
struct State<T> {
    target: [T; 3],
    has_target: bool,
    phase: Phase,
    critical: Option<AxisId>,
    /// Sign of the critical error when the current move started.
    direction: T,
    /// Time since the brake command [s].
    brake_elapsed: T,
    /// The compensated ETA predicted at the switch [s], counted down while rotating.
    brake_eta: T,
    /// The non-critical axis has flipped into its braking segment.
    nc_braking: bool,
    /// Last tick's switching times (critical, non-critical) [s]: warm starts for the MPC.
    warm: [Option<T>; 2],
    /// Last tick's braking decelerations (critical, non-critical) [m/s²]: warm starts.
    warm_brake: [Option<T>; 2],
    /// At the switch, for the online estimator: (axis, direction, critical error, speed
    /// toward the target, time since the switch [s]).
    switch_snapshot: Option<(usize, T, T, T, T)>,
    /// A finished transition measurement: (axis, direction index, v_i, Δx, Δv).
    measured: Option<(usize, usize, T, T, T)>,
    integral: [T; 2],
    /// ∫ e_z dt of the altitude hold [m·s].
    z_integral: T,
    last_pitch: T,
    /// Horizontal acceleration of the last command in the heading frame [m/s²].
    last_accel: [T; 2],
}

impl<T: Real> State<T> {
    fn new() -> Self {
        State {
            target: [T::zero(); 3],
            has_target: false,
            phase: Phase::Accelerate,
            critical: None,
            direction: T::one(),
            brake_elapsed: T::zero(),
            brake_eta: T::zero(),
            nc_braking: false,
            warm: [None; 2],
            warm_brake: [None; 2],
            switch_snapshot: None,
            measured: None,
            integral: [T::zero(); 2],
            z_integral: T::zero(),
            last_pitch: T::zero(),
            last_accel: [T::zero(); 2],
        }
    }
}

/// Transition losses per axis ([x, y]) and direction ([+, −]).
type Losses<T> = [[LinearLoss<T>; 2]; 2];

/// The bang-bang model predictive controller. Call [`Controller::update`] once per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller<T> {
    vehicle: Vehicle<T>,
    config: ControllerConfig<T>,
    losses: Losses<T>,
    /// How long braking is forced at full tilt after the switch, per axis [s].
    transition_time: [T; 2],
    /// Online transition estimators per axis, direction and quantity ([Δx, Δv]).
    online: Option<[[[Rls2<T>; 2]; 2]; 2]>,
    state: State<T>,
}

/// Vertical acceleration demanded by the altitude hold [m/s²].
fn cfg_az<T: Real>(cfg: &ControllerConfig<T>, ez: T, vz: T, integral: T) -> T {
    cfg.altitude_kp * ez - cfg.altitude_kd * vz + cfg.altitude_ki * integral
}

/// Largest accepted |position| or |target| component [m]: beyond this the model is meaningless.
const MAX_POSITION: f64 = 1.0e5;
/// Largest accepted |velocity| component [m/s].
const MAX_VELOCITY: f64 = 1.0e3;

impl<T: Real> Controller<T> {
    /// A controller for `vehicle`, validating both arguments.
    pub fn new(vehicle: Vehicle<T>, config: ControllerConfig<T>) -> Result<Self> {
        vehicle.validate()?;
        config.validate()?;
        let k = vehicle.drag_rate();
        let tilts = [vehicle.max_pitch, vehicle.max_roll];
        let zero = LinearLoss::zero();
        let (losses, transition_time) = match config.transition {
            Transition::None => ([[zero; 2]; 2], [T::zero(); 2]),
            Transition::Regression {
                forward,
                backward,
                sideways,
            } => {
                let two: T = c(2.0);
                let fx = forward.at_angle(two * tilts[0]);
                let bx = backward.at_angle(two * tilts[0]);
                let sy = sideways.at_angle(two * tilts[1]);
                (
                    [[fx, bx], [sy, sy]],
                    [fx.dt[0].max(T::zero()), sy.dt[0].max(T::zero())],
                )
            }
            Transition::Online { duration, .. } => {
                // Start uncompensated but force braking for `duration`; the RLS fills in Δx, Δv.
                let l = LinearLoss {
                    dt: [duration, T::zero()],
                    ..zero
                };
                ([[l; 2]; 2], [duration; 2])
            }
            Transition::RateLimited(m) => {
                let lx = m.loss(tilts[0], tilts[0], vehicle.g, k);
                let ly = m.loss(tilts[1], tilts[1], vehicle.g, k);
                let two: T = c(2.0);
                (
                    [[lx, lx], [ly, ly]],
                    [m.duration(two * tilts[0]), m.duration(two * tilts[1])],
                )
            }
        };
        Ok(Controller {
            vehicle,
            config,
            losses,
            transition_time,
            online: match config.transition {
                Transition::Online {
                    duration,
                    forgetting,
                } => {
                    // Priors: coasting through the flip (Δx ≈ v·Δt, Δv ≈ 0), with a weak
                    // intercept and a slope held within ~0.1 of it until data spread in speed.
                    let dx = Rls2::new([T::zero(), duration], c(1.0e4), c(1.0e-2), forgetting);
                    let dv = Rls2::new([T::zero(), T::zero()], c(1.0e4), c(1.0e-2), forgetting);
                    Some([[[dx, dv]; 2]; 2])
                }
                _ => None,
            },
            state: State::new(),
        })
    }

    /// Effective delay [s] of the attitude response to a tilt step of `step` [rad]: the
    /// centroid of a rate-limited ramp (step/2r) plus the first-order lag τ with the rate-limited
    /// model; otherwise estimated from the flip duration (none without compensation).
    fn flip_delay(&self, step: T, axis: usize) -> T {
        match self.config.transition {
            Transition::RateLimited(m) => {
                let ramp = if m.max_rate > T::zero() {
                    step / (m.max_rate * c(2.0))
                } else {
                    T::zero()
                };
                ramp + m.time_constant
            }
            // Data-driven modes know only the duration of a full flip: take the centroid of a
            // ramp of that duration, scaled to this flip's size.
            _ => {
                let full = self.transition_time.get(axis).copied().unwrap_or(T::zero());
                let max_step = [self.vehicle.max_pitch, self.vehicle.max_roll]
                    .get(axis)
                    .map_or(T::one(), |t| *t * c(2.0));
                full * c(0.5) * (step / max_step).min(T::one())
            }
        }
    }

    /// The vehicle model.
    pub fn vehicle(&self) -> &Vehicle<T> {
        &self.vehicle
    }

    /// The settings.
    pub fn config(&self) -> &ControllerConfig<T> {
        &self.config
    }

    /// Transition losses in use, per axis (x, y) and direction (+, −). With
    /// [`Transition::Online`] these are the current RLS estimates.
    pub fn transition_losses(&self) -> [[LinearLoss<T>; 2]; 2] {
        self.losses
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.state.phase
    }

    /// Forgets the current maneuver (the next update starts a new one).
    pub fn reset(&mut self) {
        self.state = State::new();
    }

    /// One control tick.
    ///
    /// `position`, `velocity`, `target` are world-frame [m], [m/s] (z up); `target_speed`
    /// ≥ 0 [m/s] is the desired speed toward the target when reaching it; `yaw` [rad] is the
    /// heading. Returns pitch and roll in the heading frame, collective thrust, ETA and phase.
    /// On error the controller's memory is unchanged.
    pub fn update(
        &mut self,
        position: [T; 3],
        velocity: [T; 3],
        target: [T; 3],
        target_speed: T,
        yaw: T,
    ) -> Result<Command<T>> {
        const P: [&str; 3] = ["position[0]", "position[1]", "position[2]"];
        const V: [&str; 3] = ["velocity[0]", "velocity[1]", "velocity[2]"];
        const G: [&str; 3] = ["target[0]", "target[1]", "target[2]"];
        let pmax: T = c(MAX_POSITION);
        let vmax: T = c(MAX_VELOCITY);
        for i in 0..3 {
            bounded(P[i], position[i], pmax, "|position| <= 1e5 m")?;
            bounded(V[i], velocity[i], vmax, "|velocity| <= 1e3 m/s")?;
            bounded(G[i], target[i], pmax, "|target| <= 1e5 m")?;
        }
        let target_speed = bounded(
            "target_speed",
            target_speed,
            vmax,
            "0 <= target_speed <= 1e3 m/s",
        )?;
        if target_speed < T::zero() {
            return Err(Error::OutOfRange {
                field: "target_speed",
                expected: ">= 0",
            });
        }
        let yaw = bounded("yaw", yaw, c(1.0e3), "|yaw| <= 1e3 rad")?;

        let mut st = self.state;
        if !st.has_target || target != st.target {
            st = State::new();
            st.target = target;
            st.has_target = true;
            st.last_pitch = self.state.last_pitch;
            st.z_integral = self.state.z_integral;
            st.last_accel = self.state.last_accel;
        }
        let cmd = self.step(&mut st, position, velocity, target_speed, yaw)?;
        for v in [cmd.pitch, cmd.roll, cmd.thrust, cmd.eta] {
            finite("command", v)?;
        }
        st.last_pitch = cmd.pitch;
        st.last_accel = [
            self.vehicle.pitch_accel(cmd.pitch),
            self.vehicle.roll_accel(cmd.roll, cmd.pitch),
        ];
        if let (Some((axis, dir, v_i, dx, dv)), Some(online)) =
            (st.measured.take(), self.online.as_mut())
        {
            if let (Some(est), Some(loss)) = (
                online.get_mut(axis).and_then(|a| a.get_mut(dir)),
                self.losses.get_mut(axis).and_then(|a| a.get_mut(dir)),
            ) {
                est[0].update(v_i, dx);
                est[1].update(v_i, dv);
                loss.dx = est[0].theta;
                loss.dv = est[1].theta;
            }
        }
        self.state = st;
        Ok(cmd)
    }

    fn step(
        &self,
        st: &mut State<T>,
        p: [T; 3],
        v: [T; 3],
        target_speed: T,
        yaw: T,
    ) -> Result<Command<T>> {
        // The plan assumes constant altitude (paper §2): horizontal acceleration g·tanθ. Using
        // (g + a_z)·tanθ with the altitude hold's a_z was tried and measured slightly slower.
        let veh = &self.vehicle;
        let g0 = veh.g;
        let ez = st.target[2] - p[2];
        // Conditional integration: only in quasi-steady flight near the altitude (within 1 m,
        // climbing slower than 0.25 m/s), so climbs do not wind it up but a 30 % mass error
        // is still trimmed out.
        if ez.abs() <= T::one() && v[2].abs() <= c(0.25) {
            st.z_integral = (st.z_integral + ez * self.config.dt).clamp(-T::one(), T::one());
        }
        let az = cfg_az(&self.config, ez, v[2], st.z_integral).clamp(-g0 * c(0.8), g0);
        let cfg = &self.config;
        let k = veh.drag_rate();
        let (s, co) = yaw.sin_cos();
        let ew = [st.target[0] - p[0], st.target[1] - p[1]];
        // World → heading frame (rotate by −yaw).
        let e = [co * ew[0] + s * ew[1], -s * ew[0] + co * ew[1]];
        let vh = [co * v[0] + s * v[1], -s * v[0] + co * v[1]];
        // Latency compensation: plan from the state the vehicle will have when this command
        // takes effect, assuming the last command's acceleration until then.
        let (e, vh) = if cfg.latency > T::zero() {
            let mut e2 = e;
            let mut v2 = vh;
            for i in 0..2 {
                let ahead = propagate(
                    AxisState::new(T::zero(), vh[i]),
                    st.last_accel[i],
                    k,
                    cfg.latency,
                );
                e2[i] = e[i] - ahead.position;
                v2[i] = ahead.velocity;
            }
            (e2, v2)
        } else {
            (e, vh)
        };
        let max_tilt = [veh.max_pitch, veh.max_roll];
        // Acceleration at full tilt per axis: Eq. 3 for pitch, Eq. 5 (with the current pitch) for roll.
        let a_max = [
            veh.pitch_accel(max_tilt[0]),
            veh.roll_accel(max_tilt[1], st.last_pitch),
        ];

        // Critical-axis choice, with hysteresis, only while accelerating.
        let larger = if e[1].abs() > e[0].abs() {
            AxisId::Y
        } else {
            AxisId::X
        };
        let crit = match (st.phase, st.critical) {
            (_, None) => larger,
            (Phase::Accelerate, Some(cur)) => {
                let (ci, oi) = (cur as usize, 1 - cur as usize);
                let switch = e[oi].abs() > e[ci].abs() * (T::one() + cfg.axis_hysteresis) + c(0.05);
                if switch {
                    larger
                } else {
                    cur
                }
            }
            (_, Some(cur)) => cur,
        };
        let ci = crit as usize;
        let ni = 1 - ci;
        if st.critical != Some(crit) {
            st.critical = Some(crit);
            st.warm = [None; 2];
            st.warm_brake = [None; 2];
            st.direction = if e[ci] >= T::zero() {
                T::one()
            } else {
                -T::one()
            };
            st.phase = Phase::Accelerate;
        }
        // The desired speed must stay below the terminal speed at full tilt.
        let vd = target_speed.min(a_max[ci] / k * c(0.95));

        // Online estimator: once the rotation after a switch is over (whatever the phase by
        // then), measure what it really cost along the axis of that move.
        if let Some((axis, dir, e_s, u_s, since)) = st.switch_snapshot {
            let since = since + cfg.dt;
            let done = self.transition_time.get(axis).is_none_or(|t| since >= *t);
            if let (true, Some(e_now), Some(v_now)) = (done, e.get(axis), vh.get(axis)) {
                let dir_index = if dir > T::zero() { 0 } else { 1 };
                st.measured = Some((
                    axis,
                    dir_index,
                    u_s,
                    (e_s - *e_now) * dir,
                    *v_now * dir - u_s,
                ));
                st.switch_snapshot = None;
            } else {
                st.switch_snapshot = Some((axis, dir, e_s, u_s, since));
            }
        }

        // Handover (paper §6.3): target position or desired speed crossed.
        if st.phase != Phase::Hold {
            let crossed = e[ci] * st.direction <= T::zero();
            // "Desired speed crossed", with 2 cm/s of slack: an exact stop only approaches 0.
            let slowed = st.phase == Phase::Brake && vh[ci] * st.direction <= vd + c(0.02);
            if crossed || (slowed && e[ci].abs() <= cfg.capture_radius) {
                st.phase = Phase::Hold;
                st.integral = [T::zero(); 2];
            } else if slowed {
                // Stopped well short: plan a fresh move from here.
                st.phase = Phase::Accelerate;
                st.direction = if e[ci] >= T::zero() {
                    T::one()
                } else {
                    -T::one()
                };
            }
        }

        let tilt;
        let mut eta = T::zero();
        let mut status = PlanStatus::AtTarget;
        let mut iterations = 0;
        if st.phase == Phase::Hold {
            let h = &cfg.hold;
            let mut acc = [T::zero(); 2];
            for i in 0..2 {
                let lim = h.integral_limit;
                // Conditional integration: only near the target, so a large handover error
                // cannot wind the integrator up.
                if e[i].abs() <= cfg.capture_radius {
                    st.integral[i] = (st.integral[i] + e[i] * cfg.dt).clamp(-lim, lim);
                }
                acc[i] = h.kp * e[i] - h.kd * vh[i] + h.ki * st.integral[i];
            }
            let pitch = veh.pitch_for_accel(acc[0]).clamp(-max_tilt[0], max_tilt[0]);
            let roll = veh
                .roll_for_accel(acc[1], pitch)
                .clamp(-max_tilt[1], max_tilt[1]);
            tilt = [pitch, roll];
        } else {
            let [pos_loss, neg_loss] = &self.losses[ci];
            // Aim short of a stop target (see `arrival_margin`).
            let aim = |err: T| {
                if target_speed == T::zero() {
                    let short = (err.abs() - cfg.arrival_margin).max(err.abs() * c(0.5));
                    if err >= T::zero() {
                        short
                    } else {
                        -short
                    }
                } else {
                    err
                }
            };
            let ec = aim(e[ci]);
            // Re-plan the switch only while accelerating; once braking, the braking tilt is
            // re-optimised instead (paper §3.2.2), which is all the MPC needs.
            let crit_accel = if st.phase == Phase::Accelerate {
                let hint = st.warm[0].map(|t| t - cfg.dt);
                let plan = plan_axis_near(
                    ec,
                    vh[ci],
                    vd,
                    a_max[ci],
                    k,
                    pos_loss,
                    neg_loss,
                    &cfg.solver,
                    hint,
                )?;
                st.warm[0] = (plan.status == PlanStatus::Nominal).then_some(plan.switch_time);
                status = plan.status;
                iterations += plan.iterations;
                eta = plan.eta;
                let switch_now = plan.status == PlanStatus::BrakeNow
                    || (plan.status == PlanStatus::Nominal && plan.switch_time <= cfg.dt * c(0.5));
                if switch_now {
                    st.phase = Phase::Brake;
                    st.brake_elapsed = cfg.dt;
                    st.brake_eta = plan.eta;
                    if self.online.is_some() {
                        st.switch_snapshot =
                            Some((ci, st.direction, e[ci], vh[ci] * st.direction, T::zero()));
                    }
                    -a_max[ci] * st.direction
                } else {
                    plan.accel
                }
            } else if st.brake_elapsed < self.transition_time[ci] {
                // Rotating into the brake: hold full braking until the rotation is done
                // (the paper's forced braking period, Fig. 8).
                status = PlanStatus::BrakeNow;
                eta = (st.brake_eta - st.brake_elapsed).max(T::zero());
                st.brake_elapsed += cfg.dt;
                -a_max[ci] * st.direction
            } else {
                st.brake_elapsed += cfg.dt;
                let b =
                    brake_accel_near(ec, vh[ci], vd, a_max[ci], k, &cfg.solver, st.warm_brake[0])?;
                st.warm_brake[0] = b.exact.then_some(b.accel.abs());
                status = if b.exact {
                    PlanStatus::Nominal
                } else {
                    PlanStatus::BrakeNow
                };
                iterations += b.iterations;
                eta = b.eta;
                b.accel
            };
            let a_nc_max = if ni == 0 {
                a_max[0]
            } else {
                veh.roll_accel(max_tilt[1], T::zero())
            };
            let nc_accel = if target_speed == T::zero() && st.nc_braking {
                // Second segment: re-optimise the braking like the critical axis does.
                let b = brake_accel_near(
                    aim(e[ni]),
                    vh[ni],
                    T::zero(),
                    a_nc_max,
                    k,
                    &cfg.solver,
                    st.warm_brake[1],
                )?;
                st.warm_brake[1] = b.exact.then_some(b.accel.abs());
                iterations += b.iterations;
                b.accel
            } else if target_speed == T::zero() {
                // Arrive at rest on both axes (beyond the paper's position-only constant angle).
                let hint = st.warm[1].map(|t| t - cfg.dt);
                let prof = min_effort_profile_near(
                    aim(e[ni]),
                    vh[ni],
                    T::zero(),
                    eta,
                    k,
                    a_nc_max,
                    &cfg.solver,
                    hint,
                )?;
                st.warm[1] = Some(prof.switch_time);
                iterations += prof.iterations;
                // Flip early by the attitude loop's effective delay for this flip, then latch.
                let lead = self.flip_delay(veh.pitch_for_accel(prof.accel).abs() * c(2.0), ni);
                if prof.switch_time > cfg.dt * c(0.5) + lead {
                    prof.accel
                } else {
                    st.nc_braking = true;
                    -prof.accel
                }
            } else {
                // Fly-through: the paper's constant minimum-effort angle (position only).
                min_effort_accel(e[ni], vh[ni], eta, k, a_nc_max)?
            };
            let mut acc = [T::zero(); 2];
            acc[ci] = crit_accel;
            acc[ni] = nc_accel;
            let pitch = veh.pitch_for_accel(acc[0]).clamp(-max_tilt[0], max_tilt[0]);
            let roll = veh
                .roll_for_accel(acc[1], pitch)
                .clamp(-max_tilt[1], max_tilt[1]);
            tilt = [pitch, roll];
        }

        // Collective thrust: W/(cosθ cosφ) plus the altitude-hold term, bounded by the limit.
        let mut thrust = veh.mass * (g0 + az) / (tilt[0].cos() * tilt[1].cos());
        if cfg.max_thrust > T::zero() {
            thrust = thrust.min(cfg.max_thrust);
        }
        Ok(Command {
            pitch: tilt[0],
            roll: tilt[1],
            thrust,
            eta,
            phase: st.phase,
            critical: crit,
            status,
            iterations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prediction::{propagate, AxisState};

    fn vehicle() -> Vehicle<f64> {
        Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap()
    }

    /// Flies the instantaneous-attitude model (Eq. 3–5) exactly, tick by tick.
    fn fly(
        ctrl: &mut Controller<f64>,
        p0: [f64; 3],
        target: [f64; 3],
        vd: f64,
        yaw: f64,
        secs: f64,
    ) -> ([f64; 3], [f64; 3], f64, f64) {
        let veh = *ctrl.vehicle();
        let k = veh.drag_rate();
        let dt = ctrl.config().dt;
        let (mut p, mut v) = (p0, [0.0; 3]);
        let mut overshoot: f64 = 0.0;
        let mut arrival = f64::NAN;
        let dir = [target[0] - p0[0], target[1] - p0[1]];
        let len = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
        let n = (secs / dt) as usize;
        for i in 0..n {
            let cmd = ctrl.update(p, v, target, vd, yaw).unwrap();
            assert!(
                cmd.pitch.abs() <= veh.max_pitch + 1e-12 && cmd.roll.abs() <= veh.max_roll + 1e-12
            );
            let ah = [
                veh.pitch_accel(cmd.pitch),
                veh.roll_accel(cmd.roll, cmd.pitch),
            ];
            let (s, c) = yaw.sin_cos();
            let aw = [c * ah[0] - s * ah[1], s * ah[0] + c * ah[1]];
            for j in 0..2 {
                let st = propagate(AxisState::new(p[j], v[j]), aw[j], k, dt);
                p[j] = st.position;
                v[j] = st.velocity;
            }
            let along = ((p[0] - p0[0]) * dir[0] + (p[1] - p0[1]) * dir[1]) / len;
            overshoot = overshoot.max(along - len);
            if arrival.is_nan() && along >= len - 0.05 {
                arrival = (i + 1) as f64 * dt;
            }
        }
        (p, v, overshoot, arrival)
    }

    #[test]
    fn forward_maneuver_arrives_and_holds() {
        let mut ctrl = Controller::new(vehicle(), ControllerConfig::default()).unwrap();
        let (p, v, overshoot, arrival) =
            fly(&mut ctrl, [-2.0, 0.0, 1.5], [2.5, 0.0, 1.5], 0.0, 0.0, 6.0);
        assert!((p[0] - 2.5).abs() < 0.02 && p[1].abs() < 1e-9, "{p:?}");
        assert!(v[0].abs() < 0.02);
        assert!(overshoot < 0.02, "overshoot {overshoot}");
        // The analytic optimum for 4.5 m is ~1.96 s with this vehicle (see plan tests).
        assert!(arrival < 2.1, "arrival {arrival}");
        assert_eq!(ctrl.phase(), Phase::Hold);
    }

    #[test]
    fn diagonal_under_yaw_matches_unrotated() {
        let mut a = Controller::new(vehicle(), ControllerConfig::default()).unwrap();
        let mut b = Controller::new(vehicle(), ControllerConfig::default()).unwrap();
        let (pa, ..) = fly(&mut a, [-2.0, -2.0, 1.5], [2.0, 1.0, 1.5], 0.0, 0.0, 5.0);
        let (pb, ..) = fly(&mut b, [-2.0, -2.0, 1.5], [2.0, 1.0, 1.5], 0.0, 0.7, 5.0);
        for (pi, t) in pa.iter().zip([2.0, 1.0]) {
            assert!((pi - t).abs() < 0.03, "{pa:?}");
        }
        for (pi, t) in pb.iter().zip([2.0, 1.0]) {
            assert!((pi - t).abs() < 0.03, "{pb:?}");
        }
    }

    #[test]
    fn bad_input_leaves_state_untouched() {
        let mut ctrl = Controller::new(vehicle(), ControllerConfig::default()).unwrap();
        ctrl.update([0.0; 3], [0.0; 3], [3.0, 0.0, 0.0], 0.0, 0.0)
            .unwrap();
        let before = ctrl.clone();
        assert_eq!(
            ctrl.update([f64::NAN, 0.0, 0.0], [0.0; 3], [3.0, 0.0, 0.0], 0.0, 0.0),
            Err(Error::NonFinite {
                field: "position[0]"
            })
        );
        assert!(ctrl
            .update([0.0; 3], [0.0; 3], [3.0, 0.0, 0.0], -1.0, 0.0)
            .is_err());
        assert!(ctrl
            .update([0.0; 3], [0.0; 3], [3.0e6, 0.0, 0.0], 0.0, 0.0)
            .is_err());
        assert_eq!(ctrl, before);
    }

    #[test]
    fn config_validation() {
        let cfg = ControllerConfig::<f64> {
            dt: 0.0,
            ..Default::default()
        };
        assert!(Controller::new(vehicle(), cfg).is_err());
        let mut cfg = ControllerConfig::<f64>::default();
        cfg.hold = HoldGains {
            kp: f64::NAN,
            ..cfg.hold
        };
        assert!(Controller::new(vehicle(), cfg).is_err());
    }
}
