//! The bang-bang MPC: re-plans every tick and composes the plan, the minimum-effort axis,
//! the braking re-optimisation, transition compensation and the hold PID.
//!
//! One tick ([`Controller::update`]) is the paper's loop: predict the state across the
//! latency → select the critical axis → hand over to the hold, or plan → the critical axis'
//! acceleration → the non-critical profile → tilt and thrust.

mod axes;
mod config;
mod hold;
mod state;

pub use config::{ControllerConfig, HoldGains};
pub use state::Phase;

use crate::axis::{AxisId, PerAxis};
use crate::error::{bounded, finite, Error, Result};
use crate::estimator::{Estimates, Estimator, TickEstimates};
use crate::lookahead::{passing_speed, Passing, PassingProblem};
use crate::plan::{AxisModel, PlanStatus};
use crate::prediction::{AxisState, Propagator};
use crate::tilt::{Heading, Tilt, TiltMap};
use crate::transition::{AxisLosses, Compensation, LinearLoss};
use crate::vehicle::Vehicle;
use crate::{c, Real};
use axes::{hand_over, select_critical_axis, LevelOut, Tick, TickPlan};
use hold::Vertical;
use state::State;

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<T> {
    /// Pitch [rad] in the heading frame; positive accelerates toward +x.
    pub pitch: T,
    /// Roll [rad] in the heading frame; positive accelerates toward +y.
    pub roll: T,
    /// Collective thrust [N].
    pub thrust: T,
    /// Vertical acceleration the altitude hold asked for [m/s²] (the thrust is sized for it).
    pub vertical_accel: T,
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

/// The bang-bang model predictive controller. Call [`Controller::update`] once per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller<T> {
    vehicle: Vehicle<T>,
    config: ControllerConfig<T>,
    compensation: Compensation<T>,
    state: State<T>,
    /// What the vehicle flies (updated each tick with the state; reset with it).
    estimator: Estimators<T>,
    /// The tilt limits with their tangents: constant for the vehicle, so a tick needs no
    /// tan/cos of them (the full-tilt roll acceleration is divided by cos θ, Eq. 5).
    tilts: TiltMap<T>,
    /// The attitude loop's lag as the hold sees it [s] (see `hold::hold_accel`): the mean
    /// delay of a small tilt step, 0 without an attitude model.
    hold_lag: T,
}

/// The estimator, double-buffered: a tick observes into the spare and promotes it only when
/// the tick succeeds, so a failed update changes nothing and no 260 B copy sits on the stack
/// (firmware: ~1 KB of stack in all).
#[derive(Debug, Clone, PartialEq)]
struct Estimators<T> {
    first: Estimator<T>,
    second: Estimator<T>,
    second_active: bool,
}

impl<T: Real> Estimators<T> {
    fn new(e: Estimator<T>) -> Self {
        Estimators {
            first: e,
            second: e,
            second_active: false,
        }
    }

    fn active(&self) -> &Estimator<T> {
        if self.second_active {
            &self.second
        } else {
            &self.first
        }
    }

    /// Copies the active estimator into the spare, feeds it `velocity` and returns what it
    /// then believes (the active one's belief again if the filter lost itself numerically).
    /// Out of line: the filter's temporaries stay out of the caller's frame.
    #[inline(never)]
    fn observe_into_spare(
        &mut self,
        velocity: [T; 3],
        attitude: Option<[T; 2]>,
        dt: T,
    ) -> TickEstimates<T> {
        let (active, spare) = if self.second_active {
            (&self.second, &mut self.first)
        } else {
            (&self.first, &mut self.second)
        };
        if !spare.advance_from(active, velocity, attitude, dt) {
            // Numerically lost (never seen): the last good belief, from the active one.
            *spare = *active;
        }
        spare.tick_estimates()
    }

    /// Makes the spare the active estimator and returns it.
    fn promote_spare(&mut self) -> &mut Estimator<T> {
        self.second_active = !self.second_active;
        if self.second_active {
            &mut self.second
        } else {
            &mut self.first
        }
    }
}

/// What a tick believes of the vehicle, in the heading frame.
#[derive(Debug, Clone, Copy)]
struct Belief<T> {
    /// Disturbance acceleration per axis [m/s²].
    disturbance: PerAxis<T>,
    /// Drag rate [1/s].
    drag_rate: T,
    /// The estimated vertical acceleration error d_z [m/s²] (None without estimation).
    vertical: Option<T>,
    /// Its variance [m²/s⁴] (0 without estimation).
    vertical_variance: T,
    /// The attitude loop's learnt delay beyond the model [s], predicted across like latency.
    delay: T,
}

/// The tilt step [rad] whose mean delay is the hold's lag.
const HOLD_LAG_STEP: f64 = 0.1;
/// The disturbance is kept this far inside the full-tilt acceleration of each axis, so a
/// move can always make progress against it.
const MAX_DISTURBANCE_FRACTION: f64 = 0.9;

/// Largest accepted |position| or |target| component [m]: beyond this the model is meaningless.
const MAX_POSITION: f64 = 1.0e5;
/// Largest accepted |velocity| component [m/s].
const MAX_VELOCITY: f64 = 1.0e3;
/// Largest accepted |pitch| or |roll| of a measured attitude [rad] (a multirotor past 86° is
/// not flying a position move).
const MAX_ATTITUDE: f64 = 1.5;
/// Largest accepted |yaw| [rad] (far beyond any wrap-around, short of losing precision).
const MAX_YAW: f64 = 1.0e3;
/// The desired speed is capped at this fraction of the terminal speed at full tilt, which
/// the model approaches but never reaches.
const TERMINAL_SPEED_FRACTION: f64 = 0.95;
/// Bounds of the lift factor (g + a_z + d_z)/g the plans use with estimation on.
const MIN_LIFT: f64 = 0.2;
/// See [`MIN_LIFT`].
const MAX_LIFT: f64 = 2.0;
/// At most this fraction of g of a move's lift goes to its altitude change.
const MAX_VERTICAL_BUDGET: f64 = 0.3;
/// The altitude hold may always use this fraction of g against disturbances ...
const MIN_VERTICAL_LIMIT: f64 = 0.1;
/// ... and this much while holding position.
const HOLD_VERTICAL_LIMIT: f64 = 0.5;
/// Time constant [s] of the hover error the vertical plan feeds forward.
const TRIM_TIME: f64 = 0.5;
/// The default hold trims with the learnt hover error only while its standard deviation is
/// at most this [m/s²]: a filter that has hardly learnt (noisy thrust commands keep its gate
/// shut) can sit at its bound of g/2 (`bbmpc campaign` seeds 2544, 5791: σ 0.8–1.1 after 6–8
/// updates against 0.09–0.17 where it learns).
const TRIM_MAX_STD: f64 = 0.3;
/// A move with `plan_climbs` plans its vertical when its target is this much above the
/// vehicle on its first tick [m].
const CLIMB: f64 = 0.05;

impl<T: Real> Controller<T> {
    /// A controller for `vehicle`, validating both arguments.
    pub fn new(vehicle: Vehicle<T>, config: ControllerConfig<T>) -> Result<Self> {
        vehicle.validate()?;
        config.validate()?;
        // Cross-field: a thrust limit must hold the vehicle up.
        if config.max_thrust > T::zero() && config.max_thrust < vehicle.mass * vehicle.g {
            return Err(Error::OutOfRange {
                field: "max_thrust",
                expected: "0 (unlimited) or >= mass * g",
            });
        }
        let compensation = config.transition.compile(&vehicle);
        check_losses(&vehicle, &compensation)?;
        Ok(Controller {
            vehicle,
            config,
            compensation,
            state: State::new(),
            estimator: Estimators::new(Self::fresh_estimator(&vehicle, &config)),
            tilts: TiltMap::new(&vehicle),
            hold_lag: match config.transition.attitude_model() {
                Some(model) => model.step_moments(c(HOLD_LAG_STEP)).0,
                None => T::zero(),
            },
        })
    }

    fn fresh_estimator(vehicle: &Vehicle<T>, config: &ControllerConfig<T>) -> Estimator<T> {
        let attitude = config.transition.attitude_model();
        Estimator::new(vehicle, config.dt, attitude, config.estimator)
    }

    /// The vehicle model.
    pub fn vehicle(&self) -> &Vehicle<T> {
        &self.vehicle
    }

    /// The settings.
    pub fn config(&self) -> &ControllerConfig<T> {
        &self.config
    }

    /// The compiled transition compensation.
    pub fn compensation(&self) -> &Compensation<T> {
        &self.compensation
    }

    /// Transition losses in use, per axis and direction. With
    /// [`crate::Transition::Online`] these are the current RLS estimates.
    pub fn transition_losses(&self) -> &PerAxis<AxisLosses<T>> {
        self.compensation.losses()
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.state.phase
    }

    /// What the estimator believes (world frame); `None` with estimation off.
    pub fn estimates(&self) -> Option<Estimates<T>> {
        self.config
            .estimator
            .enabled
            .then(|| self.estimator.active().estimates())
    }

    /// The look-ahead passing speed for the fly-through target `gate` [m/s] (pass it to
    /// [`Controller::update`] as `target_speed`): the speed that minimises this leg's and the
    /// next leg's predicted time to `next_gate` (where the desired speed is `next_speed`;
    /// 0 stops there) while passing both within `radius` [m], planned with the same
    /// models as the flight (the estimates, if on). World frame, z up; `yaw` the heading.
    /// `previous` is the speed this returned on the last tick for the same gate (it is kept
    /// unless another saves more than [`crate::lookahead::HYSTERESIS`]). See
    /// [`crate::lookahead`]. Reads the controller, changes nothing.
    ///
    /// ```
    /// use bbmpc_core::{Controller, ControllerConfig, Vehicle};
    /// let veh = Vehicle::new(0.42_f64, 0.56, 0.5236, 9.80665).unwrap();
    /// let ctrl = Controller::new(veh, ControllerConfig::default()).unwrap();
    /// let (p, v) = ([0.0, 0.0, 1.5], [0.0; 3]);
    /// let on = ctrl.passing_speed(p, v, [3.0, 0.0, 1.5], [6.0, 0.0, 1.5], 0.0, 0.5, 0.0, None).unwrap();
    /// let back = ctrl.passing_speed(p, v, [3.0, 0.0, 1.5], [0.0, 0.5, 1.5], 0.0, 0.5, 0.0, None).unwrap();
    /// assert!(on.speed > back.speed);
    /// ```
    #[allow(clippy::too_many_arguments)]
    pub fn passing_speed(
        &self,
        position: [T; 3],
        velocity: [T; 3],
        gate: [T; 3],
        next_gate: [T; 3],
        next_speed: T,
        radius: T,
        yaw: T,
        previous: Option<T>,
    ) -> Result<Passing<T>> {
        for (field, p) in [("gate", gate), ("next_gate", next_gate)] {
            for v in p {
                finite(field, v)?;
            }
        }
        // (next_speed is checked, under its own name, with the problem.)
        let (heading, models) = self.gate_models(position, velocity, gate, yaw)?;
        let to = |a: [T; 3], b: [T; 3]| {
            let [x, y] = heading.to_heading([b[0] - a[0], b[1] - a[1]]);
            PerAxis::new(x, y)
        };
        let [vx, vy] = heading.to_heading([velocity[0], velocity[1]]);
        let problem = PassingProblem::new(
            to(position, gate),
            PerAxis::new(vx, vy),
            to(gate, next_gate),
            next_speed,
            radius,
        )
        .with_previous(previous);
        passing_speed(
            &problem,
            &models,
            self.compensation.losses(),
            &self.config.solver,
        )
    }

    /// Where turning toward `next_gate` now, before `gate` is passed, would cross `gate`'s
    /// plane (moving along its unit `normal`): the distance from `gate` [m], or `None` if the
    /// predicted path does not cross it (see [`crate::lookahead::turn_crossing`]: per axis
    /// the acceleration the attitude loop delivers now for the loop's effective delay of the
    /// tilt change, then the next leg as this controller plans it, to the desired speed
    /// `next_speed` there, with the same models as the flight). A gate runner that starts on the next gate early checks with it
    /// that the early turn still passes this gate. World frame, z up; reads the controller,
    /// changes nothing.
    ///
    /// ```
    /// use bbmpc_core::{Controller, ControllerConfig, Vehicle};
    /// let veh = Vehicle::new(0.42_f64, 0.56, 0.5236, 9.80665).unwrap();
    /// let ctrl = Controller::new(veh, ControllerConfig::default()).unwrap();
    /// let (p, v) = ([0.0, 0.0, 1.5], [3.0, 0.0, 0.0]);
    /// let gate = [1.0, 0.0, 1.5];
    /// let normal = [1.0, 0.0, 0.0];
    /// let on = ctrl.turn_crossing(p, v, gate, normal, [2.5, 0.0, 1.5], 2.0, 0.0).unwrap();
    /// let aside = ctrl.turn_crossing(p, v, gate, normal, [2.5, 3.0, 1.5], 2.0, 0.0).unwrap();
    /// assert!(on.unwrap() < aside.unwrap());
    /// ```
    #[allow(clippy::too_many_arguments)]
    pub fn turn_crossing(
        &self,
        position: [T; 3],
        velocity: [T; 3],
        gate: [T; 3],
        normal: [T; 3],
        next_gate: [T; 3],
        next_speed: T,
        yaw: T,
    ) -> Result<Option<T>> {
        for (field, p) in [("gate", gate), ("normal", normal), ("next_gate", next_gate)] {
            for v in p {
                finite(field, v)?;
            }
        }
        let (heading, models) = self.gate_models(position, velocity, gate, yaw)?;
        let h = |w: [T; 3]| heading.to_heading([w[0], w[1]]);
        let [nx, ny] = h(normal);
        let [gx, gy] = h([gate[0] - position[0], gate[1] - position[1], T::zero()]);
        let [ex, ey] = h([
            next_gate[0] - position[0],
            next_gate[1] - position[1],
            T::zero(),
        ]);
        let [vx, vy] = h(velocity);
        let problem = crate::lookahead::TurnProblem {
            to_next: PerAxis::new(ex, ey),
            velocity: PerAxis::new(vx, vy),
            next_speed,
            to_gate: [gx, gy, gate[2] - position[2]],
            normal: [nx, ny, normal[2]],
            climb_rate: velocity[2],
            accel_now: self.state.lagged_accel,
        };
        // The old acceleration lasts the attitude loop's effective delay for the tilt change.
        let veh = &self.vehicle;
        let flip_delay = |axis: AxisId, now: T, new: T| {
            let step = (veh.pitch_for_accel(new) - veh.pitch_for_accel(now)).abs();
            self.compensation.flip_delay(step, axis)
        };
        crate::lookahead::turn_crossing(
            &problem,
            &models,
            self.compensation.losses(),
            &self.config.solver,
            flip_delay,
        )
    }

    /// The checked state and `gate`, the heading of `yaw` and the axes' models at full tilt
    /// (roll at zero pitch) with what the estimator believes: what the look-ahead's
    /// predictions plan with.
    fn gate_models(
        &self,
        position: [T; 3],
        velocity: [T; 3],
        gate: [T; 3],
        yaw: T,
    ) -> Result<(Heading<T>, PerAxis<AxisModel<T>>)> {
        validate_inputs(&position, &velocity, &gate, T::zero())?;
        let yaw = bounded("yaw", yaw, c(MAX_YAW), "|yaw| <= 1e3 rad")?;
        let heading = self.state.heading.at(yaw);
        let estimates = self
            .config
            .estimator
            .enabled
            .then(|| self.estimator.active().tick_estimates());
        let belief = self.belief(estimates, &heading);
        let models = PerAxis::from_fn(|axis| self.axis_model(axis, T::one(), T::one(), &belief));
        Ok((heading, models))
    }

    /// Forgets the current maneuver and the estimates (the next update starts a new flight).
    pub fn reset(&mut self) {
        self.state = State::new();
        self.estimator = Estimators::new(Self::fresh_estimator(&self.vehicle, &self.config));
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
        self.update_measured(position, velocity, None, target, target_speed, yaw)
    }

    /// [`Controller::update`] with the measured `attitude`: (pitch, roll) [rad] in the heading
    /// frame, as the attitude estimator has them now. With estimation on, the controller
    /// learns from it how much later than its model the attitude loop acts
    /// ([`crate::attitude_delay`]) and predicts across that delay too.
    ///
    /// ```
    /// use bbmpc_core::{Controller, ControllerConfig, Vehicle};
    /// let veh = Vehicle::new(0.42_f64, 0.56, 0.52, 9.80665).unwrap();
    /// let mut config = ControllerConfig::default();
    /// config.estimator.enabled = true;
    /// let mut ctrl = Controller::new(veh, config).unwrap();
    /// let cmd = ctrl
    ///     .update_with_attitude([0.0; 3], [0.0; 3], [0.0, 0.0], [3.0, 0.0, 0.0], 0.0, 0.0)
    ///     .unwrap();
    /// assert!(cmd.pitch > 0.5);
    /// // A measured attitude that is not an attitude is an error, and changes nothing.
    /// assert!(ctrl.update_with_attitude([0.0; 3], [0.0; 3], [2.0, 0.0], [3.0, 0.0, 0.0], 0.0, 0.0).is_err());
    /// ```
    pub fn update_with_attitude(
        &mut self,
        position: [T; 3],
        velocity: [T; 3],
        attitude: [T; 2],
        target: [T; 3],
        target_speed: T,
        yaw: T,
    ) -> Result<Command<T>> {
        self.update_measured(
            position,
            velocity,
            Some(attitude),
            target,
            target_speed,
            yaw,
        )
    }

    /// [`Controller::update`] or [`Controller::update_with_attitude`], as the attitude is
    /// measured or not: one entry for bindings that offer both (one copy of the tick in
    /// firmware).
    pub fn update_measured(
        &mut self,
        position: [T; 3],
        velocity: [T; 3],
        attitude: Option<[T; 2]>,
        target: [T; 3],
        target_speed: T,
        yaw: T,
    ) -> Result<Command<T>> {
        for a in attitude.iter().flatten() {
            bounded(
                "attitude",
                *a,
                c(MAX_ATTITUDE),
                "|pitch|, |roll| <= 1.5 rad",
            )?;
        }
        let target_speed = validate_inputs(&position, &velocity, &target, target_speed)?;
        let yaw = bounded("yaw", yaw, c(MAX_YAW), "|yaw| <= 1e3 rad")?;
        let mut st = if !self.state.has_target || target != self.state.target {
            self.state.new_maneuver(target)
        } else {
            self.state
        };
        st.heading = st.heading.at(yaw);
        let estimating = self.config.estimator.enabled;
        // This tick's measurement first, into the spare estimator: an error below leaves the
        // active one (and the state) as they were, without a copy on the stack.
        let spare = estimating.then(|| {
            self.estimator
                .observe_into_spare(velocity, attitude, self.config.dt)
        });
        let belief = self.belief(spare, &st.heading);
        let (cmd, tilt) = self.step(&mut st, &belief, position, velocity, target_speed)?;
        let cmd = self.commit(st, cmd, &tilt)?;
        if estimating {
            let dt = self.config.dt;
            let e = self.estimator.promote_spare();
            e.command(
                &self.vehicle,
                &tilt,
                cmd.vertical_accel,
                &self.state.heading,
                dt,
            );
        }
        Ok(cmd)
    }

    /// Checks the command and, if it is finite, makes the tick's state the controller's.
    fn commit(&mut self, mut st: State<T>, cmd: Command<T>, tilt: &Tilt<T>) -> Result<Command<T>> {
        for v in [cmd.pitch, cmd.roll, cmd.thrust, cmd.eta] {
            finite("command", v)?;
        }
        st.last_sec_pitch = tilt.sec_pitch;
        let [ax, ay] = tilt.accel(self.vehicle.g);
        st.last_accel = PerAxis::new(ax, ay);
        // The acceleration the attitude loop delivers by now: the command through the
        // loop's lag (what the hold feeds back, see `hold::hold_accel`).
        let lag = self.hold_lag;
        if lag > T::zero() {
            let dt = self.config.dt;
            let w = dt / (lag + dt);
            st.lagged_accel = PerAxis::from_fn(|a| {
                st.lagged_accel[a] + (st.last_accel[a] - st.lagged_accel[a]) * w
            });
        } else {
            st.lagged_accel = st.last_accel;
        }
        if let Some(m) = st.measured.take() {
            self.compensation.learn(&m);
        }
        self.state = st;
        Ok(cmd)
    }

    /// The estimates in the heading frame, or the vehicle's model without estimation.
    fn belief(&self, estimates: Option<TickEstimates<T>>, heading: &Heading<T>) -> Belief<T> {
        let Some(est) = estimates else {
            return Belief {
                disturbance: PerAxis::splat(T::zero()),
                drag_rate: self.vehicle.drag_rate(),
                vertical: None,
                vertical_variance: T::zero(),
                delay: T::zero(),
            };
        };
        let [dx, dy] = heading.to_heading(est.disturbance);
        Belief {
            disturbance: PerAxis::new(dx, dy),
            drag_rate: est.drag_rate,
            vertical: Some(est.vertical_disturbance),
            vertical_variance: est.vertical_variance,
            delay: est.attitude_delay,
        }
    }

    /// The axis models of this tick: full tilt (roll at a pitch of secant `sec_pitch`, Eq. 5)
    /// under the believed drag and disturbance.
    fn axis_model(&self, axis: AxisId, sec_pitch: T, lift: T, belief: &Belief<T>) -> AxisModel<T> {
        let accel_max = lift
            * match axis {
                AxisId::X => self.tilts.full_accel(AxisId::X),
                AxisId::Y => self.tilts.full_accel(AxisId::Y) * sec_pitch,
            };
        let bound = accel_max * c(MAX_DISTURBANCE_FRACTION);
        AxisModel::new(accel_max, belief.drag_rate)
            .with_disturbance(belief.disturbance[axis].clamp(-bound, bound))
    }

    /// The paper's loop on a copy of the state.
    fn step(
        &self,
        st: &mut State<T>,
        belief: &Belief<T>,
        p: [T; 3],
        v: [T; 3],
        target_speed: T,
    ) -> Result<(Command<T>, Tilt<T>)> {
        let veh = &self.vehicle;
        let (e, vh) = self.heading_frame_state(st, belief, p, v);
        let ez = st.target[2] - p[2];
        let planned = *st
            .vertical_planned
            .get_or_insert(self.config.plan_vertical || (self.config.plan_climbs && ez > c(CLIMB)));
        let (az, lift) = if planned {
            self.vertical_with_the_move(st, belief, &e, &vh, ez, v[2])
        } else {
            // Once the position holds, the learnt hover error (filtered as with the vertical
            // plan) takes the altitude integral's place: d_z is the whole error of the
            // commanded vertical acceleration, so the hold flies PD − d_z. The integral, slow
            // and wound up by the move, left a heavier plant sagging 5–9 cm for 1–2 s after
            // the horizontal stop (`bbmpc directions --offmodel --offmodel-only mass`: 24 of 50
            // flights settled late vertically); added to it, d_z counted the error twice.
            // During the move the plans count d_z in the lift and the integral works as before.
            let (mode, trim) = match belief.vertical {
                Some(dz) => {
                    let dt = self.config.dt;
                    st.vertical_trim = st.vertical_trim
                        + (-dz - st.vertical_trim) * (dt / (c::<T>(TRIM_TIME) + dt));
                    if st.phase == Phase::Hold
                        && belief.vertical_variance <= c(TRIM_MAX_STD * TRIM_MAX_STD)
                    {
                        (Vertical::Trimmed, st.vertical_trim)
                    } else {
                        (Vertical::Pd, T::zero())
                    }
                }
                None => (Vertical::Pd, T::zero()),
            };
            let az = hold::altitude_accel(&self.config, st, veh.g, ez, v[2], mode, trim);
            // With estimation, the horizontal acceleration of a tilt θ is (g + a_z + d_z)·tanθ,
            // d_z being what the estimator has learnt the vehicle really does with the thrust.
            // The plans count the *steady* lift, g + d_z plus the altitude integral's share of
            // a_z: a move lasts seconds, and the altitude hold's proportional and damping terms
            // are a transient of a fraction of one (planned with this tick's whole a_z, a
            // stiffer altitude hold made RotorPy's 6 m diagonals overshoot 0.09 -> 0.15 m; with
            // the steady lift the same hold brings them to 0.03-0.08 m). Without estimation
            // the lift stays 1.
            let lift = match belief.vertical {
                Some(dz) => {
                    let steady = self.config.altitude_ki * st.z_integral;
                    lift_factor(veh.g + steady + dz, veh.g)
                }
                None => T::one(),
            };
            (az, lift)
        };
        let model = PerAxis::from_fn(|axis| self.axis_model(axis, st.last_sec_pitch, lift, belief));
        let crit = select_critical_axis(st, &e, self.config.axis_hysteresis);
        let m = &model[crit];
        let terminal = (m.accel_max - m.disturbance.abs()) / m.drag_rate;
        let vd = target_speed.min(terminal * c(TERMINAL_SPEED_FRACTION));
        self.observe_transition(st, &e, &vh);
        let level_out_speed = self.level_out(st, crit, target_speed, m).speed;
        hand_over(st, crit, &e, &vh, vd, level_out_speed, &self.config);
        let mut out = TickPlan::hold();
        let accel = if st.phase == Phase::Hold {
            let mut acc = hold::hold_accel(
                &self.config,
                st,
                &e,
                &vh,
                &belief.disturbance,
                self.tilts.full_accel(AxisId::X),
                self.hold_lag,
            );
            if st.nc_braking {
                let nc = crit.other();
                let accel_max = self
                    .axis_model(nc, st.last_sec_pitch, lift, belief)
                    .accel_max;
                let state = (e[nc], vh[nc]);
                if let Some(a) = self.finish_non_critical(st, nc, state, target_speed, accel_max) {
                    acc[nc] = a;
                }
            }
            acc
        } else {
            let tick = Tick::new(e, vh, target_speed, vd, self.config.arrival_margin);
            let mut acc = PerAxis::splat(T::zero());
            let nc = crit.other();
            // The non-critical roll axis is planned at zero pitch; once braking, it brakes
            // with the roll authority of the pitch it flies (Eq. 5).
            let sec = if st.nc_braking {
                st.last_sec_pitch
            } else {
                T::one()
            };
            let nc_model = self.axis_model(nc, sec, lift, belief);
            acc[crit] = self.critical_accel(st, crit, &tick, &model[crit], &nc_model, &mut out)?;
            acc[nc] = self.non_critical_accel(st, nc, &tick, &nc_model, &mut out)?;
            acc
        };
        // The tilt delivers the planned acceleration with this tick's whole vertical force
        // g + a_z + d_z (the plans count the steady lift). Divided by the steady lift, as the
        // default hold's tilt was, a climb's thrust surplus became speed that the braking could
        // not take off once the climb decelerates, and the non-critical axis' minimum-effort
        // profile missed by the lift's swing (RotorPy, 24 moves half in wind: 3 -> 2 settle
        // later than the PID, worst overshoot 0.160 -> 0.142 m; Crazyflow settle/PID median
        // 1.029 -> 0.939). In the own simulator the surplus was usable speed (nominal plant:
        // no later 48 -> 40 %), and not because its thrust acts at once (a thrust lag added to
        // it kept that). One formula for both holds (the vertical plan's d_z is 0 without
        // estimation).
        let lift_tilt = match belief.vertical {
            Some(dz) => lift_factor(veh.g + az + dz, veh.g),
            None if planned => lift_factor(veh.g + az, veh.g),
            None => T::one(),
        };
        let mut per_lift = PerAxis::from_fn(|axis| accel[axis] / lift_tilt);
        if out.braking_saturated {
            // Behind its stop even at the model's full deceleration, the critical axis brakes
            // at its tilt limit. Sized through this tick's vertical force, "full" had been
            // 28° while a descent's hold added thrust (Crazyflow, a 6.1 m diagonal: 0.054 m
            // past its target), and the surplus is braking the plan does not count on.
            per_lift[crit] = accel[crit] / lift_tilt.min(lift);
        }
        let tilt = self.tilts.tilt_for([per_lift.x, per_lift.y]);
        let cmd = Command {
            pitch: tilt.pitch,
            roll: tilt.roll,
            thrust: self.thrust(&tilt, az),
            vertical_accel: az,
            eta: out.eta,
            phase: st.phase,
            critical: crit,
            status: out.status,
            iterations: out.iterations,
        };
        Ok((cmd, tilt))
    }

    /// The altitude hold's a_z and the lift the plans count (the tilt divides by the tick's lift),
    /// with the vertical planned with the move (`ControllerConfig::plan_vertical`): during a
    /// move the hold spends at most the budget that brings the altitude there by the
    /// horizontal's time to go, the plans count only the lift left after it (g + d_z plus
    /// the altitude integral's share, less the budget), and the tilt delivers the planned
    /// acceleration with this tick's whole vertical force (g + a_z + d_z). A climb's thrust
    /// surplus is then not turned into speed that the braking cannot take off again when the
    /// climb decelerates. The altitude integral runs only while the position holds (during a
    /// move it would wind up on the altitude change itself); the learnt hover error −d_z,
    /// filtered over `TRIM_TIME`, is fed forward instead.
    fn vertical_with_the_move(
        &self,
        st: &mut State<T>,
        belief: &Belief<T>,
        e: &PerAxis<T>,
        vh: &PerAxis<T>,
        ez: T,
        vz: T,
    ) -> (T, T) {
        let g = self.vehicle.g;
        let holding = st.phase == Phase::Hold;
        let (budget, mode) = if holding {
            (T::zero(), Vertical::Holding(g * c(HOLD_VERTICAL_LIMIT)))
        } else {
            let horizon = self.horizontal_time_to_go(e, vh);
            let need = hold::vertical_budget(ez, vz, horizon, g * c(MAX_VERTICAL_BUDGET));
            // Only lowered within a move: the braking the plans chose counts on the lift left
            // after it (a late vertical settles late; it does not take braking authority).
            let budget = st.vertical_budget.map_or(need, |b| b.min(need));
            st.vertical_budget = Some(budget);
            (
                budget,
                Vertical::Moving(budget.max(g * c(MIN_VERTICAL_LIMIT))),
            )
        };
        // The learnt hover error is fed forward, slowly: a mass or thrust error (constant)
        // is trimmed during the move, where the integral waits; lift that changes with speed
        // within a move (RotorPy's) mostly is not.
        let dz = belief.vertical.unwrap_or(T::zero());
        let dt = self.config.dt;
        st.vertical_trim =
            st.vertical_trim + (-dz - st.vertical_trim) * (dt / (c::<T>(TRIM_TIME) + dt));
        let trim = st.vertical_trim;
        let az = hold::altitude_accel(&self.config, st, g, ez, vz, mode, trim);
        let steady = self.config.altitude_ki * st.z_integral;
        let lift = lift_factor(g + steady + dz + trim - budget, g);
        (az, lift)
    }

    /// The horizontal move's least time to go [s]: the slower axis as a double integrator
    /// at full tilt (no drag, so never more than what the plans will take).
    fn horizontal_time_to_go(&self, e: &PerAxis<T>, v: &PerAxis<T>) -> T {
        let two: T = c(2.0);
        let time = |axis: AxisId| {
            let a = self.tilts.full_accel(axis);
            let toward = v[axis] * e[axis].signum();
            (two * (a * e[axis].abs() + toward * toward / two).sqrt_native() - toward) / a
        };
        time(AxisId::X).max(time(AxisId::Y))
    }

    /// What levelling out costs now (see [`LevelOut`]): while a stop re-optimises its braking
    /// along `crit` and the transition has an attitude model; none otherwise.
    fn level_out(
        &self,
        st: &State<T>,
        crit: AxisId,
        target_speed: T,
        m: &AxisModel<T>,
    ) -> LevelOut<T> {
        // Also while the forced braking lasts: a lagging loop's modelled rotation (to within
        // 2 %) can outlast the whole braking, and the stop then comes inside it.
        let braking = st.phase == Phase::Brake && !st.overspeed;
        if !braking || target_speed != T::zero() {
            return LevelOut::none();
        }
        self.level_out_at(crit, st.last_accel[crit], m.accel_max)
    }

    /// What levelling `axis` out from acceleration `accel` [m/s²] costs, `accel_max` [m/s²]
    /// being its full tilt's (none without an attitude model).
    pub(crate) fn level_out_at(&self, axis: AxisId, accel: T, accel_max: T) -> LevelOut<T> {
        let Some(model) = self.config.transition.attitude_model() else {
            return LevelOut::none();
        };
        let a = accel.abs().min(accel_max);
        // The tilt to undo, linear in the acceleration (only a rate limit's ramp reads it).
        let limit = match axis {
            AxisId::X => self.vehicle.max_pitch,
            AxisId::Y => self.vehicle.max_roll,
        };
        let step = if accel_max > T::zero() {
            limit * a / accel_max
        } else {
            T::zero()
        };
        let (m0, m1) = model.step_moments(step);
        LevelOut {
            speed: a * m0,
            distance: a * m1,
        }
    }

    /// Heading-frame error and velocity, predicted across the configured latency with the
    /// last command's acceleration (so the plan starts where the vehicle will be when this
    /// command takes effect).
    fn heading_frame_state(
        &self,
        st: &State<T>,
        belief: &Belief<T>,
        p: [T; 3],
        v: [T; 3],
    ) -> (PerAxis<T>, PerAxis<T>) {
        let [ex, ey] = st
            .heading
            .to_heading([st.target[0] - p[0], st.target[1] - p[1]]);
        let [vx, vy] = st.heading.to_heading([v[0], v[1]]);
        let (e, vh) = (PerAxis::new(ex, ey), PerAxis::new(vx, vy));
        let latency = self.config.latency + belief.delay;
        if latency <= T::zero() {
            return (e, vh);
        }
        // One step for both axes (one drag rate, one latency): one eˣ−1 a tick, not two.
        let step = Propagator::new(belief.drag_rate, latency);
        let ahead = PerAxis::from_fn(|axis| {
            let a = st.last_accel[axis] + belief.disturbance[axis];
            step.apply(AxisState::new(T::zero(), vh[axis]), a)
        });
        (
            PerAxis::from_fn(|axis| e[axis] - ahead[axis].position),
            ahead.map(|s| s.velocity),
        )
    }

    /// Online compensation: once the rotation after a switch is over (whatever the phase by
    /// then), measure what it really cost along the axis of that move.
    fn observe_transition(&self, st: &mut State<T>, e: &PerAxis<T>, v: &PerAxis<T>) {
        let Some(snap) = st.switch_snapshot else {
            return;
        };
        let duration = self.compensation.transition_time(snap.axis);
        match snap.advance(self.config.dt, duration, e, v) {
            Ok(m) => {
                st.measured = Some(m);
                st.switch_snapshot = None;
            }
            Err(still_rotating) => st.switch_snapshot = Some(still_rotating),
        }
    }

    /// Collective thrust: W/(cosθ cosφ) plus the altitude-hold term, bounded by the limit.
    /// The plan assumes constant altitude (paper §2): horizontal acceleration g·tanθ. Using
    /// (g + a_z)·tanθ with the altitude hold's a_z was tried and measured slightly slower.
    fn thrust(&self, tilt: &Tilt<T>, az: T) -> T {
        let veh = &self.vehicle;
        let thrust = veh.mass * (veh.g + az) * tilt.thrust_factor();
        if self.config.max_thrust > T::zero() {
            thrust.min(self.config.max_thrust)
        } else {
            thrust
        }
    }
}

/// The lift factor of a vertical force per unit mass `force` [m/s²] (g at hover), within
/// the bounds the plans accept.
fn lift_factor<T: Real>(force: T, g: T) -> T {
    (force / g).clamp(c(MIN_LIFT), c(MAX_LIFT))
}

/// Checks the measured state and the target; returns the target speed.
fn validate_inputs<T: Real>(
    position: &[T; 3],
    velocity: &[T; 3],
    target: &[T; 3],
    target_speed: T,
) -> Result<T> {
    const P: [&str; 3] = ["position[0]", "position[1]", "position[2]"];
    const V: [&str; 3] = ["velocity[0]", "velocity[1]", "velocity[2]"];
    const G: [&str; 3] = ["target[0]", "target[1]", "target[2]"];
    let pmax: T = c(MAX_POSITION);
    let vmax: T = c(MAX_VELOCITY);
    for (((p, v), g), names) in position
        .iter()
        .zip(velocity)
        .zip(target)
        .zip(P.iter().zip(V).zip(G))
    {
        let ((pn, vn), gn) = names;
        bounded(pn, *p, pmax, "|position| <= 1e5 m")?;
        bounded(vn, *v, vmax, "|velocity| <= 1e3 m/s")?;
        bounded(gn, *g, pmax, "|target| <= 1e5 m")?;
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
    Ok(target_speed)
}

/// The compiled losses must be finite and physical for this vehicle (a transition of at most
/// 10 s, 1 km and 100 m/s) at rest and at the fastest switch speed the plans can reach
/// (the terminal speed, at most 100 m/s): parameters that pass their own ranges can still
/// combine into losses no plan survives, and the error is better at construction than on
/// every tick.
fn check_losses<T: Real>(vehicle: &Vehicle<T>, compensation: &Compensation<T>) -> Result<()> {
    let fastest = vehicle.terminal_speed().min(c(100.0));
    let bad = Error::OutOfRange {
        field: "transition",
        expected: "losses within 10 s, 1 km, 100 m/s for this vehicle",
    };
    for axis in AxisId::ALL {
        let l = compensation.for_axis(axis);
        if !(loss_within(&l.positive, fastest) && loss_within(&l.negative, fastest)) {
            return Err(bad);
        }
        if !(compensation.transition_time(axis).is_finite()
            && compensation.transition_time(axis) <= c(10.0))
        {
            return Err(bad);
        }
    }
    Ok(())
}

/// Whether `loss` stays within 10 s, 1 km and 100 m/s from rest up to speed `fastest`.
// Out of line: unrolled for every axis and direction it cost the firmware ~0.6 KB.
#[inline(never)]
fn loss_within<T: Real>(loss: &LinearLoss<T>, fastest: T) -> bool {
    [T::zero(), fastest].into_iter().all(|v| {
        let at = |k: [T; 2]| k[0] + k[1] * v;
        at(loss.dt).abs() <= c(10.0)
            && at(loss.dx).abs() <= c(1000.0)
            && at(loss.dv).abs() <= c(100.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prediction::{propagate, AxisState};
    use crate::{AxisProblem, Transition};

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
        fly_in(ctrl, p0, target, vd, yaw, secs, [0.0; 2])
    }

    /// [`fly`] under a constant world-frame disturbance acceleration `d` [m/s²].
    fn fly_in(
        ctrl: &mut Controller<f64>,
        p0: [f64; 3],
        target: [f64; 3],
        vd: f64,
        yaw: f64,
        secs: f64,
        d: [f64; 2],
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
                let st = propagate(AxisState::new(p[j], v[j]), aw[j] + d[j], k, dt);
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
    fn a_braking_behind_its_stop_tilts_to_the_limit_whatever_the_vertical_force() {
        // A climb with its vertical planned: the tick's vertical force (g + a_z) exceeds the
        // lift the plans count (g less the climb's budget), so the model's full deceleration
        // needs less than the tilt limit. Far too fast to stop, the braking takes the limit.
        let cfg = ControllerConfig {
            plan_vertical: true,
            ..ControllerConfig::default()
        };
        let mut ctrl = Controller::new(vehicle(), cfg).unwrap();
        let max = ctrl.vehicle().max_pitch;
        let target = [2.0, 0.0, 2.0];
        ctrl.update([0.0, 0.0, 1.5], [0.0; 3], target, 0.0, 0.0)
            .unwrap();
        let mut cmd = ctrl
            .update([1.7, 0.0, 1.5], [4.0, 0.0, 0.0], target, 0.0, 0.0)
            .unwrap();
        for i in 1..4 {
            let x = 1.7 + 0.007 * f64::from(i);
            cmd = ctrl
                .update([x, 0.0, 1.5], [3.97, 0.0, 0.0], target, 0.0, 0.0)
                .unwrap();
        }
        assert_eq!(ctrl.phase(), Phase::Brake);
        assert!(cmd.vertical_accel > 0.0, "{cmd:?}");
        assert_eq!(cmd.pitch, -max, "{cmd:?}");
    }

    #[test]
    fn through_the_lag_is_where_the_first_order_lag_takes_the_axis() {
        let loop_model = crate::RateLimitedTransition {
            max_rate: 0.0,
            time_constant: 0.08,
        };
        let cfg = ControllerConfig {
            transition: Transition::RateLimited(loop_model),
            ..ControllerConfig::default()
        };
        let ctrl = Controller::new(vehicle(), cfg).unwrap();
        let tau = ctrl.hold_lag;
        assert!((tau - 0.08).abs() < 1e-12, "{tau}");
        // Mid-flip: the axis still accelerates at +4 m/s² toward the target, commanded −5.
        let (lagged, command) = (4.0, -5.0);
        let mut st = State::new();
        st.lagged_accel = PerAxis::new(lagged, 0.0);
        st.last_accel = PerAxis::new(command, 0.0);
        let (e0, v0) = (1.2, 2.5);
        let seen = ctrl.through_the_lag(&st, AxisId::X, AxisProblem::new(e0, v0, 0.0));
        // The lag integrated finely: a(t) = command + (lagged − command)·e^(−t/τ).
        let (mut x, mut v, mut t, h) = (0.0, v0, 0.0, 1e-6);
        while t < 1.6 {
            let a = command + (lagged - command) * (-(t + h / 2.0) / tau).exp();
            x += (v + a * h / 2.0) * h;
            v += a * h;
            t += h;
        }
        // From the shifted state, the command acting at once gives the same error and speed.
        let error = seen.error - seen.velocity * t - command * t * t / 2.0;
        let speed = seen.velocity + command * t;
        assert!((error - (e0 - x)).abs() < 1e-6, "{error} vs {}", e0 - x);
        assert!((speed - v).abs() < 1e-6, "{speed} vs {v}");
        // Without an attitude model nothing moves.
        let plain = Controller::new(vehicle(), ControllerConfig::default()).unwrap();
        let same = plain.through_the_lag(&st, AxisId::X, AxisProblem::new(e0, v0, 0.0));
        assert_eq!((same.error, same.velocity), (e0, v0));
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
    fn brake_reserve_switches_earlier_and_still_arrives() {
        let with = |r: f64| {
            let cfg = ControllerConfig {
                brake_reserve: r,
                ..ControllerConfig::default()
            };
            let mut ctrl = Controller::new(vehicle(), cfg).unwrap();
            fly(&mut ctrl, [-2.0, 0.0, 1.5], [2.5, 0.0, 1.5], 0.0, 0.0, 6.0)
        };
        let (p0, _, over0, t0) = with(0.0);
        let (p1, _, over1, t1) = with(0.1);
        assert!(
            (p1[0] - 2.5).abs() < 0.02 && (p0[0] - 2.5).abs() < 0.02,
            "{p0:?} {p1:?}"
        );
        // Braking planned at 90 % brakes earlier and re-optimises the rest: later, not further.
        assert!(t1 > t0 && t1 < t0 * 1.05, "{t0} {t1}");
        assert!(over1 <= over0 + 1e-3, "{over0} {over1}");
        let bad = ControllerConfig {
            brake_reserve: 0.6,
            ..ControllerConfig::default()
        };
        assert_eq!(
            Controller::new(vehicle(), bad).unwrap_err(),
            Error::OutOfRange {
                field: "brake_reserve",
                expected: "0 <= brake_reserve <= 0.5"
            }
        );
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

    fn adaptive() -> Controller<f64> {
        let cfg = ControllerConfig {
            estimator: crate::EstimatorConfig::default(),
            ..ControllerConfig::default()
        };
        Controller::new(vehicle(), cfg).unwrap()
    }

    #[test]
    fn estimation_reaches_the_target_in_a_breeze() {
        // A 1.5 m/s wind on this vehicle (k = 1.33 /s) is 2 m/s² of disturbance: without
        // estimation the hold stops ~1 m short; with it the target is held within 2 cm.
        let wind = [0.0, 2.0];
        let mut plain = Controller::new(vehicle(), ControllerConfig::default()).unwrap();
        let (p, ..) = fly_in(
            &mut plain,
            [0.0, 0.0, 1.0],
            [3.0, 0.0, 1.0],
            0.0,
            0.4,
            8.0,
            wind,
        );
        assert!(p[1] > 0.5, "uncompensated drift {p:?}");
        let mut ctrl = adaptive();
        let (p, v, overshoot, arrival) = fly_in(
            &mut ctrl,
            [0.0, 0.0, 1.0],
            [3.0, 0.0, 1.0],
            0.0,
            0.4,
            8.0,
            wind,
        );
        assert!((p[0] - 3.0).abs() < 0.02 && p[1].abs() < 0.02, "{p:?}");
        assert!(v[0].abs() < 0.02 && v[1].abs() < 0.02);
        assert!(overshoot < 0.05 && arrival < 2.5, "{overshoot} {arrival}");
        let e = ctrl.estimates().unwrap();
        assert!(
            (e.disturbance[1] - 2.0).abs() < 0.05 && e.disturbance[0].abs() < 0.05,
            "{e:?}"
        );
        assert!(plain.estimates().is_none());
    }

    #[test]
    fn estimation_is_neutral_without_disturbance() {
        let mut a = adaptive();
        let (p, _, overshoot, arrival) =
            fly(&mut a, [-2.0, 0.0, 1.5], [2.5, 0.0, 1.5], 0.0, 0.0, 6.0);
        assert!(
            (p[0] - 2.5).abs() < 0.02 && overshoot < 0.02 && arrival < 2.1,
            "{p:?}"
        );
        let e = a.estimates().unwrap();
        assert!(e.disturbance.iter().all(|d| d.abs() < 0.02), "{e:?}");
        assert!((e.drag_rate - vehicle().drag_rate()).abs() < 0.05, "{e:?}");
    }

    #[test]
    fn bad_input_leaves_the_estimates_untouched() {
        let mut ctrl = adaptive();
        for _ in 0..300 {
            ctrl.update([0.0; 3], [0.1, 0.0, 0.0], [3.0, 0.0, 0.0], 0.0, 0.0)
                .unwrap();
        }
        let before = ctrl.clone();
        assert!(ctrl
            .update([0.0; 3], [f64::NAN, 0.0, 0.0], [3.0, 0.0, 0.0], 0.0, 0.0)
            .is_err());
        assert!(ctrl
            .update([0.0; 3], [0.0; 3], [3.0, 0.0, 0.0], 0.0, 1e9)
            .is_err());
        assert_eq!(ctrl, before);
        assert_eq!(ctrl.estimates(), before.estimates());
        // reset() forgets them.
        ctrl.reset();
        assert_eq!(ctrl.estimates().unwrap().updates, 0);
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
