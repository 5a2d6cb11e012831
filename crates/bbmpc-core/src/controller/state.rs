//! The maneuver memory kept between ticks.

use crate::axis::{AxisId, PerAxis};
use crate::tilt::Heading;
use crate::transition::{SwitchSnapshot, TransitionMeasurement};
use crate::Real;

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

/// Everything a tick reads from and writes to the previous one. A tick works on a copy
/// that is committed only when the tick succeeds, so a bad input leaves it untouched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct State<T> {
    pub target: [T; 3],
    pub has_target: bool,
    pub phase: Phase,
    pub critical: Option<AxisId>,
    /// Sign of the critical error when the current move started.
    pub direction: T,
    /// Time since the brake command [s].
    pub brake_elapsed: T,
    /// The compensated ETA predicted at the switch [s], counted down while rotating.
    pub brake_eta: T,
    /// The non-critical axis has flipped into its braking segment.
    pub nc_braking: bool,
    /// Last tick the non-critical axis flew the synchronised profile: it flips when the
    /// critical axis switches.
    pub nc_synced: bool,
    /// How long braking is held at full tilt after this move's switch [s]: the rotation.
    pub flip_time: T,
    /// The critical axis crossed the target too fast and brakes at full tilt.
    pub overspeed: bool,
    /// Last tick's switching times per axis [s]: warm starts for the MPC.
    pub warm_switch: PerAxis<Option<T>>,
    /// Last tick's braking decelerations per axis [m/s²]: warm starts.
    pub warm_brake: PerAxis<Option<T>>,
    /// The last switch, while its rotation lasts (online compensation only).
    pub switch_snapshot: Option<SwitchSnapshot<T>>,
    /// A transition that finished this tick, for the online estimator.
    pub measured: Option<TransitionMeasurement<T>>,
    /// ∫e dt of the hold PID per axis [m·s].
    pub integral: PerAxis<T>,
    /// ∫e_z dt of the altitude hold [m·s].
    pub z_integral: T,
    /// 1/cos of the last commanded pitch (Eq. 5's roll authority at that pitch).
    pub last_sec_pitch: T,
    /// The acceleration the non-critical axis will brake at (last tick's profile) [m/s²]:
    /// with pitch non-critical, its secant is the roll axis' braking authority (Eq. 5).
    pub nc_brake_accel: T,
    /// The heading frame of the last tick (its trigonometry reused while the yaw holds).
    pub heading: Heading<T>,
    /// Horizontal acceleration of the last command in the heading frame [m/s²].
    pub last_accel: PerAxis<T>,
    /// The last commands' acceleration through the attitude loop's lag [m/s²].
    pub lagged_accel: PerAxis<T>,
    /// The vertical acceleration this move spends on its altitude change [m/s²]: set on its
    /// first tick, then only lowered (see `hold::vertical_budget`).
    pub vertical_budget: Option<T>,
    /// Whether this move plans its vertical (`plan_vertical`, or `plan_climbs` and a
    /// climb): decided on its first tick.
    pub vertical_planned: Option<bool>,
    /// The learnt hover error fed forward into the thrust [m/s²] (during moves with the
    /// vertical plan; in the default hold once the position holds):
    /// −d_z through a first-order filter.
    pub vertical_trim: T,
}

impl<T: Real> State<T> {
    pub fn new() -> Self {
        State {
            target: [T::zero(); 3],
            has_target: false,
            phase: Phase::Accelerate,
            critical: None,
            direction: T::one(),
            brake_elapsed: T::zero(),
            brake_eta: T::zero(),
            nc_braking: false,
            nc_synced: false,
            flip_time: T::zero(),
            overspeed: false,
            warm_switch: PerAxis::splat(None),
            warm_brake: PerAxis::splat(None),
            switch_snapshot: None,
            measured: None,
            integral: PerAxis::splat(T::zero()),
            z_integral: T::zero(),
            last_sec_pitch: T::one(),
            nc_brake_accel: T::zero(),
            heading: Heading::north(),
            last_accel: PerAxis::splat(T::zero()),
            lagged_accel: PerAxis::splat(T::zero()),
            vertical_budget: None,
            vertical_planned: None,
            vertical_trim: T::zero(),
        }
    }

    /// A new maneuver toward `target`; the vehicle's own memory (last command, altitude
    /// trim) carries over.
    pub fn new_maneuver(&self, target: [T; 3]) -> Self {
        State {
            target,
            has_target: true,
            last_sec_pitch: self.last_sec_pitch,
            heading: self.heading,
            z_integral: self.z_integral,
            vertical_trim: self.vertical_trim,
            last_accel: self.last_accel,
            lagged_accel: self.lagged_accel,
            ..State::new()
        }
    }

    /// Starts a move along the critical axis from error `e` [m].
    pub fn start_move(&mut self, e: T) {
        self.direction = sign(e);
    }
}

/// +1 for e ≥ 0, −1 otherwise.
fn sign<T: Real>(e: T) -> T {
    if e >= T::zero() {
        T::one()
    } else {
        -T::one()
    }
}
