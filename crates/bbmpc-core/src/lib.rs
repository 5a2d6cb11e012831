//! # bbmpc-core
//!
//! Bang-bang model predictive control for quadcopter position control, after
//! *Efficient Bang-Bang Model Predictive Control for Quadcopters*.
//!
//! With constant altitude and instantaneous attitude, the time-optimal move along the
//! *critical* axis (largest position error) is a double step in tilt at the maximum angle;
//! only the switching time is unknown. It is found by a bracketed root search on the closed-form path
//! prediction of a first-order linear-drag model (Eq. 3–5), which also yields an ETA.
//! The other axis flies the *minimum-effort* constant tilt that arrives at the same ETA.
//!
//! ## Conventions
//! - World frame: x, y horizontal, z up. Units are SI, angles in radians.
//! - Heading frame: the world frame rotated by yaw ψ about z.
//! - Positive **pitch** accelerates toward **+x** of the heading frame, positive **roll**
//!   toward **+y** (Eq. 3–5): `ẍ = g·tanθ − (Cd/m)·ẋ`, `ÿ = g·tanφ/cosθ − (Cd/m)·ẏ`.
//! - For aerospace NED (x north/forward, y east/right, z down, pitch nose-up positive,
//!   roll right-wing-down positive): `x_ned = x`, `y_ned = −y`, `z_ned = −z`,
//!   `pitch_ned = −pitch`, `roll_ned = −roll`, `yaw_ned = −yaw`.
//!
//! ## Guarantees
//! `#![no_std]` unless the `std` feature is enabled, no allocation, no panics on any input
//! (errors are [`Error`]), and every loop has a fixed iteration bound.
//!
//! ```
//! use bbmpc_core::{Controller, ControllerConfig, Vehicle};
//! let vehicle = Vehicle::new(0.42_f64, 0.56, 30f64.to_radians(), 9.80665).unwrap();
//! let mut ctrl = Controller::new(vehicle, ControllerConfig::default()).unwrap();
//! let cmd = ctrl
//!     .update([-2.0, 0.0, 1.5], [0.0; 3], [2.5, 0.0, 1.5], 0.0, 0.0)
//!     .unwrap();
//! // Far from the target and at rest: full forward pitch, no roll needed.
//! assert!((cmd.pitch - 30f64.to_radians()).abs() < 1e-12);
//! assert!(cmd.roll.abs() < 1e-12);
//! assert!(cmd.eta > 1.0 && cmd.eta < 3.0);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod attitude_delay;
pub mod axis;
pub mod brake;
pub mod controller;
pub mod error;
pub mod estimator;
mod f32_math;
pub mod lookahead;
pub mod min_effort;
pub mod plan;
pub mod prediction;
pub mod solver;
pub mod tilt;
pub mod transition;
mod trig;
pub mod vehicle;

pub use axis::{AxisId, PerAxis};
pub use brake::{brake_accel, BrakePlan};
pub use controller::{Command, Controller, ControllerConfig, HoldGains, Phase};
pub use error::{Error, Result};
pub use estimator::{Estimates, Estimator, EstimatorConfig};
pub use min_effort::{
    min_effort_accel, min_effort_profile, synchronised_profile, EffortProfile, SyncedProfile,
};
pub use plan::{plan_axis, AxisModel, AxisPlan, AxisProblem, PlanStatus};
pub use prediction::{braking_distance, predict, propagate, time_to_speed, AxisState, Propagator};
pub use solver::{Bracket, Method, Root, Solver};
pub use tilt::{Heading, Tilt, TiltMap};
pub use transition::{
    AttitudeModel, AxisLosses, Compensation, Direction, LinearLoss, RateLimitedTransition,
    RegressionSet, SecondOrderTransition, Transition, TransitionLoss,
};
pub use vehicle::Vehicle;

/// The scalar type of the core: `f32` or `f64`.
///
/// The trigonometry of the control path goes through the `*_native` methods, computed in the
/// type's own precision: for `f64` they are libm's (the host's numbers), for `f32` single-
/// precision kernels ([`trig`](crate::trig)), because libm's `f32` functions compute in
/// double precision, which a single-precision FPU (Cortex-M4F) does in software; likewise
/// √x, eˣ − 1 and ln(1 + x) ([`f32_math`]: on 32-bit Arm libm's `sqrtf` is
/// integer arithmetic, 2.7× the instructions, and its `expm1f`/`log1pf` carry a C library's
/// full-range care, 10–35 % more).
pub trait Real: nalgebra::RealField + Copy {
    /// Whether this is `f32`: series stop at the terms its precision can carry.
    const SINGLE_PRECISION: bool;
    /// (sin x, cos x).
    fn sin_cos_native(self) -> (Self, Self);
    /// cos x.
    fn cos_native(self) -> Self;
    /// tan x.
    fn tan_native(self) -> Self;
    /// √x.
    fn sqrt_native(self) -> Self;
    /// eˣ − 1.
    fn exp_m1_native(self) -> Self;
    /// ln(1 + x).
    fn ln_1p_native(self) -> Self;
}

impl Real for f64 {
    const SINGLE_PRECISION: bool = false;
    #[inline]
    fn sin_cos_native(self) -> (f64, f64) {
        nalgebra::ComplexField::sin_cos(self)
    }
    #[inline]
    fn cos_native(self) -> f64 {
        nalgebra::ComplexField::cos(self)
    }
    #[inline]
    fn tan_native(self) -> f64 {
        nalgebra::ComplexField::tan(self)
    }
    #[inline]
    fn sqrt_native(self) -> f64 {
        nalgebra::ComplexField::sqrt(self)
    }
    #[inline]
    fn exp_m1_native(self) -> f64 {
        nalgebra::ComplexField::exp_m1(self)
    }
    #[inline]
    fn ln_1p_native(self) -> f64 {
        nalgebra::ComplexField::ln_1p(self)
    }
}

impl Real for f32 {
    const SINGLE_PRECISION: bool = true;
    #[inline]
    fn sin_cos_native(self) -> (f32, f32) {
        trig::sin_cos(self)
    }
    #[inline]
    fn cos_native(self) -> f32 {
        trig::sin_cos(self).1
    }
    #[inline]
    fn tan_native(self) -> f32 {
        trig::tan(self)
    }
    #[inline]
    fn sqrt_native(self) -> f32 {
        f32_math::sqrt(self)
    }
    #[inline]
    fn exp_m1_native(self) -> f32 {
        f32_math::exp_m1(self)
    }
    #[inline]
    fn ln_1p_native(self) -> f32 {
        f32_math::ln_1p(self)
    }
}

/// The larger of `a` and `b` by a comparison. `RealField::max` lowers to a call of libm's
/// `fmaxf` (~18 instructions) where the FPU has no maxnum instruction (Cortex-M4); for
/// finite operands both agree bit for bit (signed zeros included). A NaN `a` propagates.
#[inline(always)]
pub(crate) fn max<T: Real>(a: T, b: T) -> T {
    if b > a {
        b
    } else {
        a
    }
}

/// The smaller of `a` and `b` by a comparison (see [`max`]).
#[inline(always)]
pub(crate) fn min<T: Real>(a: T, b: T) -> T {
    if b < a {
        b
    } else {
        a
    }
}

/// Converts an `f64` literal into `T` (exact for f64, rounded for f32).
#[inline(always)]
pub(crate) fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}
