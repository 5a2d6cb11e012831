//! C ABI of `bbmpc-core` (f32), in the style of an autopilot module: the caller owns all
//! memory (a fixed-size [`BbmpcController`] it can place in static storage), `init` once,
//! `update` once per tick. Every call returns a status code (0 = ok) with
//! [`bbmpc_status_message`]; no call allocates or panics, and a failed update leaves the
//! controller as it was.
#![no_std]
#![warn(missing_docs)]

use bbmpc_core::{
    AxisId, Controller, ControllerConfig, Error, EstimatorConfig, Phase, RateLimitedTransition,
    Solver, Transition, Vehicle,
};
use core::mem::{align_of, size_of, MaybeUninit};

/// Success.
pub const BBMPC_OK: i32 = 0;
/// A pointer argument was NULL.
pub const BBMPC_ERROR_NULL_POINTER: i32 = 1;
/// An input was NaN or infinite.
pub const BBMPC_ERROR_NON_FINITE: i32 = 2;
/// An input that must be positive was not.
pub const BBMPC_ERROR_NOT_POSITIVE: i32 = 3;
/// An input was out of its documented range.
pub const BBMPC_ERROR_OUT_OF_RANGE: i32 = 4;
/// The thrust-to-weight ratio cannot hold altitude.
pub const BBMPC_ERROR_INSUFFICIENT_THRUST: i32 = 5;
/// Internal: a root search had no bracket.
pub const BBMPC_ERROR_NO_BRACKET: i32 = 6;
/// The desired target speed is beyond the terminal speed.
pub const BBMPC_ERROR_TARGET_SPEED_UNREACHABLE: i32 = 7;
/// The controller was not initialised with `bbmpc_controller_init`.
pub const BBMPC_ERROR_UNINITIALIZED: i32 = 8;

/// Size of [`BbmpcController`]'s storage in 64-bit words.
pub const BBMPC_CONTROLLER_STORAGE_WORDS: usize = 205;
const MAGIC: u32 = 0xB8B8_4D50;

/// Opaque, caller-owned controller storage (place it anywhere: static, stack, struct).
///
/// Guard against stale or garbage storage: `init` writes a marker, a copy of the vehicle
/// and settings it was given, and a fingerprint of that copy; every call checks all three and
/// answers `BBMPC_ERROR_UNINITIALIZED` if they disagree. Garbage passes only if its marker
/// and 32-bit fingerprint both happen to match (about 1 in 2^64). Storage that once held a
/// controller and was then partly overwritten outside the header is not detected: zero it
/// (or call init again) before reuse.
#[repr(C)]
pub struct BbmpcController {
    magic: u32,
    fingerprint: u32,
    vehicle: BbmpcVehicle,
    config: BbmpcConfig,
    storage: [u64; BBMPC_CONTROLLER_STORAGE_WORDS],
}

// The controller must fit the storage, and its alignment must not exceed a u64's.
const _: () = assert!(size_of::<Controller<f32>>() <= BBMPC_CONTROLLER_STORAGE_WORDS * 8);
const _: () = assert!(align_of::<Controller<f32>>() <= align_of::<u64>());

/// Vehicle parameters: mass [kg], linear drag coefficient [N·s/m], tilt limits [rad], g [m/s²].
#[repr(C)]
#[derive(Clone, Copy)]
pub struct BbmpcVehicle {
    /// Mass [kg].
    pub mass: f32,
    /// Linear drag coefficient Cd [N·s/m].
    pub drag_coefficient: f32,
    /// Maximum |pitch| [rad], in (0, π/2).
    pub max_pitch: f32,
    /// Maximum |roll| [rad], in (0, π/2).
    pub max_roll: f32,
    /// Gravity [m/s²].
    pub g: f32,
}

/// Controller settings; fill with `bbmpc_config_default` and change what you need.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct BbmpcConfig {
    /// Control period [s].
    pub dt: f32,
    /// Switching-time tolerance [s].
    pub tolerance: f32,
    /// Bound on root-finder evaluations per search.
    pub max_iterations: u32,
    /// Attitude rate limit of the inner loop [rad/s] for transition compensation; 0 = off.
    pub attitude_rate_limit: f32,
    /// Attitude time constant of the inner loop [s] for transition compensation; 0 = off.
    pub attitude_time_constant: f32,
    /// Distance [m] within which the hold PID takes over after stopping.
    pub capture_radius: f32,
    /// Aim-short margin for stop targets [m].
    pub arrival_margin: f32,
    /// Maximum collective thrust [N]; 0 = unlimited.
    pub max_thrust: f32,
    /// Known command-to-effect delay [s] to predict across; 0 = off.
    pub latency: f32,
    /// 1: estimate the disturbance (wind), the drag rate and the hover thrust in flight and
    /// plan with them; 0: plan with the vehicle's model only.
    pub estimation: u32,
    /// Standard deviation of the measured velocity [m/s] (the estimator's measurement noise).
    pub velocity_noise: f32,
    /// 1: the attitude loop turns the tilt as one rotation (an SO(3)/quaternion attitude
    /// controller, as in PX4 or the Crazyflie): the rate limit bounds the whole rotation. 0:
    /// independent per-axis loops. See `ControllerConfig::coupled_tilt`.
    pub attitude_coupled: u32,
}

/// What the estimator believes (world frame, z up); see `bbmpc_controller_estimates`.
#[repr(C)]
#[derive(Clone, Copy, Default)]
pub struct BbmpcEstimates {
    /// Disturbance acceleration along world x and y [m/s²] (wind: drag rate × wind speed).
    pub disturbance: [f32; 2],
    /// Drag rate Cd/m [1/s].
    pub drag_rate: f32,
    /// Vertical acceleration error of the altitude command [m/s²].
    pub vertical_disturbance: f32,
    /// Collective thrust that hovers the vehicle [N].
    pub hover_thrust: f32,
    /// How much later than its model the attitude loop acts [s] (negative: earlier).
    pub attitude_delay: f32,
    /// Ticks on which the estimates learnt.
    pub updates: u32,
}

/// One tick's output (heading frame).
#[repr(C)]
#[derive(Clone, Copy, Default)]
pub struct BbmpcCommand {
    /// Pitch [rad]; positive accelerates toward +x of the heading frame.
    pub pitch: f32,
    /// Roll [rad]; positive accelerates toward +y of the heading frame.
    pub roll: f32,
    /// Collective thrust [N].
    pub thrust: f32,
    /// Predicted time of arrival [s].
    pub eta: f32,
    /// 0 accelerate, 1 brake, 2 hold.
    pub phase: u32,
    /// 0 x (pitch) is the bang-bang axis, 1 y (roll).
    pub critical_axis: u32,
    /// Root-finder evaluations this tick.
    pub iterations: u32,
}

fn status(e: Error) -> i32 {
    match e {
        Error::NonFinite { .. } => BBMPC_ERROR_NON_FINITE,
        Error::NotPositive { .. } => BBMPC_ERROR_NOT_POSITIVE,
        Error::OutOfRange { .. } => BBMPC_ERROR_OUT_OF_RANGE,
        Error::InsufficientThrust => BBMPC_ERROR_INSUFFICIENT_THRUST,
        Error::NoBracket => BBMPC_ERROR_NO_BRACKET,
        Error::TargetSpeedUnreachable => BBMPC_ERROR_TARGET_SPEED_UNREACHABLE,
    }
}

/// Fills `out` with the defaults (512 Hz, 0.1 ms tolerance, compensation off).
///
/// # Safety
/// `out` must be NULL or point to writable memory for one `BbmpcConfig`.
#[no_mangle]
pub unsafe extern "C" fn bbmpc_config_default(out: *mut BbmpcConfig) -> i32 {
    let d = ControllerConfig::<f32>::default();
    let cfg = BbmpcConfig {
        dt: d.dt,
        tolerance: d.solver.tolerance,
        max_iterations: d.solver.max_iterations,
        attitude_rate_limit: 0.0,
        attitude_time_constant: 0.0,
        capture_radius: d.capture_radius,
        arrival_margin: d.arrival_margin,
        max_thrust: d.max_thrust,
        latency: d.latency,
        estimation: u32::from(d.estimator.enabled),
        velocity_noise: d.estimator.velocity_noise,
        attitude_coupled: u32::from(d.coupled_tilt),
    };
    match out.as_mut() {
        Some(o) => {
            *o = cfg;
            BBMPC_OK
        }
        None => BBMPC_ERROR_NULL_POINTER,
    }
}

/// FNV-1a over the bit patterns of a vehicle and its settings (any bits are valid floats and
/// integers, so garbage can be read safely).
fn fingerprint(v: &BbmpcVehicle, c: &BbmpcConfig) -> u32 {
    let words = [
        v.mass.to_bits(),
        v.drag_coefficient.to_bits(),
        v.max_pitch.to_bits(),
        v.max_roll.to_bits(),
        v.g.to_bits(),
        c.dt.to_bits(),
        c.tolerance.to_bits(),
        c.max_iterations,
        c.attitude_rate_limit.to_bits(),
        c.attitude_time_constant.to_bits(),
        c.capture_radius.to_bits(),
        c.arrival_margin.to_bits(),
        c.max_thrust.to_bits(),
        c.latency.to_bits(),
        c.estimation,
        c.velocity_noise.to_bits(),
        c.attitude_coupled,
    ];
    words
        .iter()
        .fold(0x811C_9DC5_u32, |h, w| (h ^ w).wrapping_mul(0x0100_0193))
}

/// Builds a controller from the C settings (validated by the core).
fn build(v: &BbmpcVehicle, c: &BbmpcConfig) -> Result<Controller<f32>, Error> {
    let vehicle = Vehicle::with_limits(v.mass, v.drag_coefficient, v.max_pitch, v.max_roll, v.g)?;
    // `!= 0`, not `> 0`: a NaN or negative setting must reach validation, not turn the
    // compensation silently off.
    let transition = if c.attitude_rate_limit != 0.0 || c.attitude_time_constant != 0.0 {
        Transition::RateLimited(RateLimitedTransition {
            max_rate: c.attitude_rate_limit,
            time_constant: c.attitude_time_constant,
        })
    } else {
        Transition::None
    };
    let config = ControllerConfig {
        dt: c.dt,
        solver: Solver::new(c.tolerance, c.max_iterations),
        capture_radius: c.capture_radius,
        arrival_margin: c.arrival_margin,
        max_thrust: c.max_thrust,
        latency: c.latency,
        transition,
        coupled_tilt: c.attitude_coupled != 0,
        estimator: EstimatorConfig {
            enabled: c.estimation != 0,
            velocity_noise: c.velocity_noise,
            ..EstimatorConfig::default()
        },
        ..ControllerConfig::default()
    };
    Controller::new(vehicle, config)
}

/// Initialises `ctrl` for `vehicle` and `config`. Transactional: the controller is built and
/// validated first, and `ctrl` is written only on success — a failed init leaves a working
/// controller (or whatever the storage held) untouched.
///
/// # Safety
/// Pointers must be NULL or valid for reads (`vehicle`, `config`) and writes (`ctrl`).
#[no_mangle]
pub unsafe extern "C" fn bbmpc_controller_init(
    ctrl: *mut BbmpcController,
    vehicle: *const BbmpcVehicle,
    config: *const BbmpcConfig,
) -> i32 {
    let (Some(ctrl), Some(v), Some(c)) = (ctrl.as_mut(), vehicle.as_ref(), config.as_ref()) else {
        return BBMPC_ERROR_NULL_POINTER;
    };
    let (v, c) = (*v, *c);
    match build(&v, &c) {
        Ok(inner) => {
            let slot = ctrl.storage.as_mut_ptr() as *mut MaybeUninit<Controller<f32>>;
            // SAFETY: size and alignment are checked at compile time above.
            (*slot).write(inner);
            ctrl.vehicle = v;
            ctrl.config = c;
            ctrl.fingerprint = fingerprint(&v, &c);
            ctrl.magic = MAGIC;
            BBMPC_OK
        }
        Err(e) => status(e),
    }
}

unsafe fn inner(ctrl: *mut BbmpcController) -> Result<&'static mut Controller<f32>, i32> {
    let c = ctrl.as_mut().ok_or(BBMPC_ERROR_NULL_POINTER)?;
    // The header is plain integers and floats: checking it reads no invalid value, and only
    // a header that init wrote lets the controller in the storage be touched.
    if c.magic != MAGIC || c.fingerprint != fingerprint(&c.vehicle, &c.config) {
        return Err(BBMPC_ERROR_UNINITIALIZED);
    }
    // SAFETY: written by `bbmpc_controller_init` (the header is set only after the write).
    Ok(&mut *(c.storage.as_mut_ptr() as *mut Controller<f32>))
}

unsafe fn read3(p: *const f32) -> Option<[f32; 3]> {
    if p.is_null() {
        return None;
    }
    Some([*p, *p.add(1), *p.add(2)])
}

/// One control tick. `position`, `velocity`, `target` point to 3 floats (world frame, z up);
/// `target_speed` ≥ 0 [m/s]; `yaw` [rad]. Writes `out` only on success.
///
/// # Safety
/// Pointers must be NULL or valid (3 floats each; one `BbmpcCommand` for `out`).
#[no_mangle]
pub unsafe extern "C" fn bbmpc_controller_update(
    ctrl: *mut BbmpcController,
    position: *const f32,
    velocity: *const f32,
    target: *const f32,
    target_speed: f32,
    yaw: f32,
    out: *mut BbmpcCommand,
) -> i32 {
    update(
        ctrl,
        position,
        velocity,
        None,
        target,
        target_speed,
        yaw,
        out,
    )
}

/// `bbmpc_controller_update` with the measured `attitude`: 2 floats, pitch and roll [rad] in
/// the heading frame (positive pitch tilts toward +x, positive roll toward +y; from NED:
/// `pitch = −pitch_ned`, `roll = −roll_ned`). With estimation on, the controller learns how
/// much later than its model the attitude loop acts and predicts across that delay
/// (`BbmpcEstimates.attitude_delay`). An attitude beyond ±1.5 rad is
/// `BBMPC_ERROR_OUT_OF_RANGE` and changes nothing.
///
/// # Safety
/// Pointers must be NULL or valid (3 floats each, 2 for `attitude`; one `BbmpcCommand`).
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn bbmpc_controller_update_attitude(
    ctrl: *mut BbmpcController,
    position: *const f32,
    velocity: *const f32,
    attitude: *const f32,
    target: *const f32,
    target_speed: f32,
    yaw: f32,
    out: *mut BbmpcCommand,
) -> i32 {
    if attitude.is_null() {
        return BBMPC_ERROR_NULL_POINTER;
    }
    let measured = [*attitude, *attitude.add(1)];
    update(
        ctrl,
        position,
        velocity,
        Some(measured),
        target,
        target_speed,
        yaw,
        out,
    )
}

/// Both update entries: out of line, so firmware holds one copy of the tick.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
unsafe fn update(
    ctrl: *mut BbmpcController,
    position: *const f32,
    velocity: *const f32,
    attitude: Option<[f32; 2]>,
    target: *const f32,
    target_speed: f32,
    yaw: f32,
    out: *mut BbmpcCommand,
) -> i32 {
    let c = match inner(ctrl) {
        Ok(c) => c,
        Err(s) => return s,
    };
    let (Some(p), Some(v), Some(t), Some(out)) = (
        read3(position),
        read3(velocity),
        read3(target),
        out.as_mut(),
    ) else {
        return BBMPC_ERROR_NULL_POINTER;
    };
    match c.update_measured(p, v, attitude, t, target_speed, yaw) {
        Ok(cmd) => {
            *out = BbmpcCommand {
                pitch: cmd.pitch,
                roll: cmd.roll,
                thrust: cmd.thrust,
                eta: cmd.eta,
                phase: match cmd.phase {
                    Phase::Accelerate => 0,
                    Phase::Brake => 1,
                    Phase::Hold => 2,
                },
                critical_axis: match cmd.critical {
                    AxisId::X => 0,
                    AxisId::Y => 1,
                },
                iterations: cmd.iterations,
            };
            BBMPC_OK
        }
        Err(e) => status(e),
    }
}

/// The look-ahead passing speed [m/s] for the fly-through target `gate` (pass it to
/// `bbmpc_controller_update` as `target_speed`): the speed that minimises this leg's and the
/// next leg's predicted time to `next_gate` (desired speed `next_speed` there, 0 = stop),
/// passing both within `radius` [m]. `previous` is the value this returned on the last tick
/// for the same gate (kept unless another saves 10 ms; the search starts from it, half the
/// work of a search without it), or NaN for none. Writes `out_speed` only on success; reads
/// the controller, changes nothing.
///
/// # Safety
/// Pointers must be NULL or valid (3 floats each; one float for `out_speed`).
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn bbmpc_controller_passing_speed(
    ctrl: *mut BbmpcController,
    position: *const f32,
    velocity: *const f32,
    gate: *const f32,
    next_gate: *const f32,
    next_speed: f32,
    radius: f32,
    yaw: f32,
    previous: f32,
    out_speed: *mut f32,
) -> i32 {
    let c = match inner(ctrl) {
        Ok(c) => c,
        Err(s) => return s,
    };
    let (Some(p), Some(v), Some(g), Some(n), Some(out)) = (
        read3(position),
        read3(velocity),
        read3(gate),
        read3(next_gate),
        out_speed.as_mut(),
    ) else {
        return BBMPC_ERROR_NULL_POINTER;
    };
    let previous = (!previous.is_nan()).then_some(previous);
    match c.passing_speed(p, v, g, n, next_speed, radius, yaw, previous) {
        Ok(r) => {
            *out = r.speed;
            BBMPC_OK
        }
        Err(e) => status(e),
    }
}

/// Writes what the estimator believes to `out`; `BBMPC_ERROR_OUT_OF_RANGE` (and `out`
/// untouched) when the controller was initialised with `estimation = 0`.
///
/// # Safety
/// Pointers must be NULL or valid (`out`: one `BbmpcEstimates`).
#[no_mangle]
pub unsafe extern "C" fn bbmpc_controller_estimates(
    ctrl: *mut BbmpcController,
    out: *mut BbmpcEstimates,
) -> i32 {
    let c = match inner(ctrl) {
        Ok(c) => c,
        Err(s) => return s,
    };
    let Some(out) = out.as_mut() else {
        return BBMPC_ERROR_NULL_POINTER;
    };
    match c.estimates() {
        Some(e) => {
            *out = BbmpcEstimates {
                disturbance: e.disturbance,
                drag_rate: e.drag_rate,
                vertical_disturbance: e.vertical_disturbance,
                hover_thrust: e.hover_thrust,
                attitude_delay: e.attitude_delay,
                updates: e.updates,
            };
            BBMPC_OK
        }
        None => BBMPC_ERROR_OUT_OF_RANGE,
    }
}

/// Forgets the current maneuver and the estimates.
///
/// # Safety
/// `ctrl` must be NULL or a valid pointer.
#[no_mangle]
pub unsafe extern "C" fn bbmpc_controller_reset(ctrl: *mut BbmpcController) -> i32 {
    match inner(ctrl) {
        Ok(c) => {
            c.reset();
            BBMPC_OK
        }
        Err(s) => s,
    }
}

/// A static, NUL-terminated description of a status code.
#[no_mangle]
pub extern "C" fn bbmpc_status_message(status: i32) -> *const core::ffi::c_char {
    let s: &'static [u8] = match status {
        BBMPC_OK => b"ok\0",
        BBMPC_ERROR_NULL_POINTER => b"a pointer argument was NULL\0",
        BBMPC_ERROR_NON_FINITE => b"an input was NaN or infinite\0",
        BBMPC_ERROR_NOT_POSITIVE => b"an input that must be positive was not\0",
        BBMPC_ERROR_OUT_OF_RANGE => b"an input was out of range\0",
        BBMPC_ERROR_INSUFFICIENT_THRUST => b"thrust-to-weight cannot hold altitude\0",
        BBMPC_ERROR_NO_BRACKET => b"internal: root search had no bracket\0",
        BBMPC_ERROR_TARGET_SPEED_UNREACHABLE => b"target speed beyond terminal speed\0",
        BBMPC_ERROR_UNINITIALIZED => b"controller not initialised\0",
        _ => b"unknown status\0",
    };
    s.as_ptr() as *const core::ffi::c_char
}

#[cfg(feature = "panic-link-check")]
extern "C" {
    /// Deliberately undefined: referenced only if a panic path survives optimisation.
    fn bbmpc_panic_path_survived_optimisation() -> !;
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    #[cfg(feature = "panic-link-check")]
    // SAFETY: never defined; a link error, not a call, is the point.
    unsafe {
        bbmpc_panic_path_survived_optimisation()
    }
    #[cfg(not(feature = "panic-link-check"))]
    loop {}
}
