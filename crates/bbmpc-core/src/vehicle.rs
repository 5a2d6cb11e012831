//! Vehicle parameters: what the controller knows of the quadcopter.

use crate::error::{finite, in_range, positive, Error, Result};
use crate::Real;

/// The controller's model of the vehicle (paper §2–3): mass, linear drag and tilt limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle<T> {
    /// Mass [kg].
    pub mass: T,
    /// Linear (flapping) drag coefficient Cd [N·s/m]: drag force = −Cd·velocity (Eq. 3).
    pub drag_coefficient: T,
    /// Gravitational acceleration [m/s²].
    pub g: T,
    /// Maximum |pitch| [rad], in (0, π/2).
    pub max_pitch: T,
    /// Maximum |roll| [rad], in (0, π/2).
    pub max_roll: T,
}

impl<T: Real> Vehicle<T> {
    /// A vehicle with the same limit for pitch and roll.
    ///
    /// ```
    /// let v = bbmpc_core::Vehicle::new(0.42_f64, 0.56, 0.5, 9.81).unwrap();
    /// assert_eq!(v.max_roll, 0.5);
    /// assert!(bbmpc_core::Vehicle::new(-1.0_f64, 0.56, 0.5, 9.81).is_err());
    /// ```
    pub fn new(mass: T, drag_coefficient: T, max_tilt: T, g: T) -> Result<Self> {
        Self::with_limits(mass, drag_coefficient, max_tilt, max_tilt, g)
    }

    /// A vehicle with separate pitch and roll limits.
    pub fn with_limits(
        mass: T,
        drag_coefficient: T,
        max_pitch: T,
        max_roll: T,
        g: T,
    ) -> Result<Self> {
        let v = Vehicle {
            mass,
            drag_coefficient,
            g,
            max_pitch,
            max_roll,
        };
        v.validate()?;
        Ok(v)
    }

    /// Derives the tilt limit from the thrust-to-weight ratio (paper §2.1): a fraction
    /// `margin` ∈ [0, 1) of the maximum thrust is kept for control, and the rest must hold
    /// altitude, so `cos(max_tilt) = 1 / (thrust_to_weight · (1 − margin))`.
    ///
    /// ```
    /// let v = bbmpc_core::Vehicle::from_thrust_to_weight(0.42_f64, 0.56, 2.0, 0.0, 9.81).unwrap();
    /// assert!((v.max_pitch - core::f64::consts::FRAC_PI_3).abs() < 1e-12); // acos(1/2)
    /// ```
    pub fn from_thrust_to_weight(
        mass: T,
        drag_coefficient: T,
        thrust_to_weight: T,
        margin: T,
        g: T,
    ) -> Result<Self> {
        let twr = positive("thrust_to_weight", thrust_to_weight)?;
        let margin = finite("margin", margin)?;
        if margin < T::zero() || margin >= T::one() {
            return Err(Error::OutOfRange {
                field: "margin",
                expected: "0 <= margin < 1",
            });
        }
        let usable = twr * (T::one() - margin);
        if usable <= T::one() {
            return Err(Error::InsufficientThrust);
        }
        let tilt = (T::one() / usable).acos();
        Self::new(mass, drag_coefficient, tilt, g)
    }

    /// Checks every field against its documented range (a micro drone to a heavy lifter):
    /// mass 1e-3…1e4 kg, Cd 1e-6…1e4 N·s/m with a drag rate Cd/m of 1e-4…1e3 1/s,
    /// g 0.1…100 m/s², tilt limits 0.01 rad…89.5°.
    pub fn validate(&self) -> Result<()> {
        in_range("mass", self.mass, 1e-3, 1e4, "1e-3 <= mass <= 1e4 kg")?;
        in_range(
            "drag_coefficient",
            self.drag_coefficient,
            1e-6,
            1e4,
            "1e-6 <= Cd <= 1e4 N*s/m",
        )?;
        in_range("g", self.g, 0.1, 100.0, "0.1 <= g <= 100 m/s^2")?;
        // The derived rate the plans use, reported on the field the user sets.
        in_range(
            "drag_coefficient",
            self.drag_rate(),
            1e-4,
            1e3,
            "drag rate Cd/mass in 1e-4..1e3 1/s",
        )?;
        for (field, tilt) in [("max_pitch", self.max_pitch), ("max_roll", self.max_roll)] {
            // Keep clear of π/2 where tan diverges; 89.5° is already absurd for a quadcopter.
            in_range(
                field,
                tilt,
                0.01,
                89.5f64.to_radians(),
                "0.01 rad <= tilt <= 89.5 deg",
            )?;
        }
        Ok(())
    }

    /// Drag rate k = Cd/m [1/s]: velocity decays as e^{−k t} without thrust.
    #[inline]
    pub fn drag_rate(&self) -> T {
        self.drag_coefficient / self.mass
    }

    /// Terminal speed at full pitch [m/s]: g·tanθmax / k.
    #[inline]
    pub fn terminal_speed(&self) -> T {
        self.pitch_accel(self.max_pitch) / self.drag_rate()
    }

    /// Longitudinal acceleration from pitch θ, Eq. 3: g·tanθ [m/s²].
    #[inline]
    pub fn pitch_accel(&self, pitch: T) -> T {
        self.g * pitch.tan_native()
    }

    /// Lateral acceleration from roll φ at pitch θ, Eq. 5: g·tanφ / cosθ [m/s²].
    #[inline]
    pub fn roll_accel(&self, roll: T, pitch: T) -> T {
        self.g * roll.tan_native() / pitch.cos_native()
    }

    /// Pitch that produces longitudinal acceleration `accel` (inverse of Eq. 3) [rad].
    #[inline]
    pub fn pitch_for_accel(&self, accel: T) -> T {
        (accel / self.g).atan()
    }

    /// Roll that produces lateral acceleration `accel` at pitch θ (inverse of Eq. 5) [rad].
    #[inline]
    pub fn roll_for_accel(&self, accel: T, pitch: T) -> T {
        (accel * pitch.cos_native() / self.g).atan()
    }
}
