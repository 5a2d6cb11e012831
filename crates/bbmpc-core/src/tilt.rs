//! Tilt commands and the heading frame, with their trigonometry carried along.
//!
//! A tick maps accelerations to tilts (inverse Eq. 3 and 5), the tilts back to accelerations
//! and thrust, and rotates between the world and the heading frame. Done with tan/cos calls
//! that is ~10 transcendental evaluations per tick, and on a single-precision FPU (Cortex-M4F)
//! libm's `tanf`/`cosf`/`sincosf` run their kernels in software double precision, ~1,500
//! instructions each. Everything here is derived instead from tangents, `cos θ = 1/√(1+tan²θ)`:
//! two arctangents and two square roots per tick, and the yaw's sine and cosine only when the
//! yaw changes. The identities are exact; results differ from the tan/cos route by rounding.

use crate::axis::{AxisId, PerAxis};
use crate::vehicle::Vehicle;
use crate::Real;

/// A tilt command with its tangents and secants (1/cos).
///
/// ```
/// use bbmpc_core::tilt::Tilt;
/// let t = Tilt::from_angles(0.3_f64, -0.2);
/// let [ax, ay] = t.accel(9.81);
/// assert!((ax - 9.81 * 0.3_f64.tan()).abs() < 1e-12);
/// assert!((ay - 9.81 * (-0.2_f64).tan() / 0.3_f64.cos()).abs() < 1e-12);
/// assert!((t.thrust_factor() - 1.0 / (0.3_f64.cos() * 0.2_f64.cos())).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tilt<T> {
    /// Pitch θ [rad]; positive accelerates toward +x of the heading frame.
    pub pitch: T,
    /// Roll φ [rad]; positive accelerates toward +y of the heading frame.
    pub roll: T,
    /// tan θ.
    pub tan_pitch: T,
    /// tan φ.
    pub tan_roll: T,
    /// 1/cos θ.
    pub sec_pitch: T,
    /// 1/cos φ.
    pub sec_roll: T,
}

/// 1/cos of the angle whose tangent is `tan`.
#[inline]
fn secant<T: Real>(tan: T) -> T {
    (T::one() + tan * tan).sqrt_native()
}

impl<T: Real> Tilt<T> {
    /// Level: no tilt.
    pub fn level() -> Self {
        Tilt {
            pitch: T::zero(),
            roll: T::zero(),
            tan_pitch: T::zero(),
            tan_roll: T::zero(),
            sec_pitch: T::one(),
            sec_roll: T::one(),
        }
    }

    /// From angles [rad] (evaluates two tangents).
    pub fn from_angles(pitch: T, roll: T) -> Self {
        let (tan_pitch, tan_roll) = (pitch.tan_native(), roll.tan_native());
        Tilt {
            pitch,
            roll,
            tan_pitch,
            tan_roll,
            sec_pitch: secant(tan_pitch),
            sec_roll: secant(tan_roll),
        }
    }

    /// Horizontal acceleration in the heading frame at constant altitude [m/s²]:
    /// `g·tanθ` (Eq. 3) and `g·tanφ/cosθ` (Eq. 5).
    #[inline]
    pub fn accel(&self, g: T) -> [T; 2] {
        [g * self.tan_pitch, g * self.tan_roll * self.sec_pitch]
    }

    /// `1/(cosθ·cosφ)`: collective thrust per unit of vertical force.
    #[inline]
    pub fn thrust_factor(&self) -> T {
        self.sec_pitch * self.sec_roll
    }
}

/// The vehicle's tilt limits with their tangents, computed once per controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltMap<T> {
    g: T,
    max: PerAxis<T>,
    tan_max: PerAxis<T>,
    full_accel: PerAxis<T>,
}

impl<T: Real> TiltMap<T> {
    /// The limits of `vehicle` (evaluates two tangents).
    pub fn new(vehicle: &Vehicle<T>) -> Self {
        let tan_max = PerAxis::new(
            vehicle.max_pitch.tan_native(),
            vehicle.max_roll.tan_native(),
        );
        TiltMap {
            g: vehicle.g,
            max: PerAxis::new(vehicle.max_pitch, vehicle.max_roll),
            tan_max,
            full_accel: PerAxis::new(vehicle.g * tan_max.x, vehicle.g * tan_max.y),
        }
    }

    /// Acceleration at full tilt on `axis`, level on the other [m/s²]: `g·tan(tilt_max)`.
    #[inline]
    pub fn full_accel(&self, axis: AxisId) -> T {
        self.full_accel[axis]
    }

    /// The tilt that produces the heading-frame acceleration `accel` [m/s²] (inverse Eq. 3,
    /// then Eq. 5 at that pitch), each angle clamped to its limit.
    ///
    /// ```
    /// use bbmpc_core::{tilt::TiltMap, Vehicle};
    /// let v = Vehicle::new(0.42_f64, 0.56, 0.5, 9.81).unwrap();
    /// let t = TiltMap::new(&v).tilt_for([2.0, 1.0]);
    /// assert!((t.pitch - (2.0_f64 / 9.81).atan()).abs() < 1e-12);
    /// assert!((t.roll - (1.0 * t.pitch.cos() / 9.81).atan()).abs() < 1e-12);
    /// assert_eq!(TiltMap::new(&v).tilt_for([100.0, 0.0]).pitch, 0.5);
    /// ```
    pub fn tilt_for(&self, accel: [T; 2]) -> Tilt<T> {
        let (pitch, tan_pitch) = self.clamped(AxisId::X, accel[0] / self.g);
        let sec_pitch = secant(tan_pitch);
        // Eq. 5 inverted: tanφ = a·cosθ/g.
        let (roll, tan_roll) = self.clamped(AxisId::Y, accel[1] / (self.g * sec_pitch));
        Tilt {
            pitch,
            roll,
            tan_pitch,
            tan_roll,
            sec_pitch,
            sec_roll: secant(tan_roll),
        }
    }

    /// 1/cos of the tilt on `axis` that produces `accel` [m/s²] alone (clamped to the limit):
    /// for pitch, Eq. 5's factor on the roll acceleration.
    #[inline]
    pub fn sec_for(&self, axis: AxisId, accel: T) -> T {
        let tan = (accel / self.g).abs().min(self.tan_max[axis]);
        secant(tan)
    }

    /// Angle and tangent for tangent `tan`, within the limit (the limit itself exactly).
    fn clamped(&self, axis: AxisId, tan: T) -> (T, T) {
        let (max, tan_max) = (self.max[axis], self.tan_max[axis]);
        if tan >= tan_max {
            (max, tan_max)
        } else if tan <= -tan_max {
            (-max, -tan_max)
        } else {
            (tan.atan(), tan)
        }
    }
}

/// The heading frame at a yaw: its sine and cosine, and the rotations to and from it.
///
/// ```
/// use bbmpc_core::tilt::Heading;
/// let h = Heading::new(core::f64::consts::FRAC_PI_2);
/// let [x, y] = h.to_heading([0.0, 1.0]); // world +y is heading +x at 90°
/// assert!((x - 1.0).abs() < 1e-12 && y.abs() < 1e-12);
/// let [wx, wy] = h.to_world([x, y]);
/// assert!(wx.abs() < 1e-12 && (wy - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading<T> {
    yaw: T,
    sin: T,
    cos: T,
}

impl<T: Real> Heading<T> {
    /// The frame at `yaw` [rad] (evaluates its sine and cosine).
    pub fn new(yaw: T) -> Self {
        let (sin, cos) = yaw.sin_cos_native();
        Heading { yaw, sin, cos }
    }

    /// The frame at yaw 0 (no trigonometry: a new maneuver builds one every time).
    pub fn north() -> Self {
        Heading {
            yaw: T::zero(),
            sin: T::zero(),
            cos: T::one(),
        }
    }

    /// This frame if it is the one at `yaw` (bit for bit), else the frame at `yaw`: a
    /// constant yaw costs no trigonometry after the first tick.
    pub fn at(self, yaw: T) -> Self {
        if yaw == self.yaw && yaw.is_sign_negative() == self.yaw.is_sign_negative() {
            self
        } else {
            Heading::new(yaw)
        }
    }

    /// The yaw [rad].
    pub fn yaw(&self) -> T {
        self.yaw
    }

    /// World → heading frame (rotate by −yaw).
    #[inline]
    pub fn to_heading(&self, w: [T; 2]) -> [T; 2] {
        [
            self.cos * w[0] + self.sin * w[1],
            -self.sin * w[0] + self.cos * w[1],
        ]
    }

    /// Heading → world frame (rotate by +yaw).
    #[inline]
    pub fn to_world(&self, h: [T; 2]) -> [T; 2] {
        [
            self.cos * h[0] - self.sin * h[1],
            self.sin * h[0] + self.cos * h[1],
        ]
    }
}
