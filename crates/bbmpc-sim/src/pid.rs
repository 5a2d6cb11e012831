//! The paper's baseline (§6.1.1): a high-gain cascaded position → velocity → tilt PID (the
//! native implementation of `bbmpc.pid.PidController`, same gains and same numbers).
//!
//! Per horizontal axis of the heading frame: the position error sets a desired speed (gain
//! `kp_pos`, saturated at `max_speed`), the speed error an acceleration (PI: `kp_vel`,
//! `ki_vel`, integral clamped to ±1 m), turned into tilt by Eq. 3/5 and clamped to the
//! vehicle's tilt limits. Altitude: a conditional-integral PID as in the bang-bang controller.

use crate::SimError;
use bbmpc_core::Vehicle;

/// Gains of the cascade (defaults: the `bbmpc tune-pid` optimum in the default simulator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Desired speed per metre of error [1/s].
    pub kp_pos: f64,
    /// Acceleration per m/s of speed error [1/s].
    pub kp_vel: f64,
    /// Integral gain on the speed error [1/s²].
    pub ki_vel: f64,
    /// Speed saturation [m/s].
    pub max_speed: f64,
    /// Altitude proportional gain [1/s²].
    pub kp_z: f64,
    /// Altitude derivative gain [1/s].
    pub kd_z: f64,
    /// Altitude integral gain [1/s³].
    pub ki_z: f64,
}

impl Default for PidGains {
    fn default() -> Self {
        PidGains {
            kp_pos: 3.5,
            kp_vel: 13.75,
            ki_vel: 0.5,
            max_speed: 10.0,
            kp_z: 6.0,
            kd_z: 4.0,
            ki_z: 3.0,
        }
    }
}

/// A (pitch, roll, thrust) command [rad, rad, N].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidCommand {
    /// Pitch [rad], heading frame.
    pub pitch: f64,
    /// Roll [rad], heading frame.
    pub roll: f64,
    /// Collective thrust [N].
    pub thrust: f64,
}

/// The cascaded PID with its integrators.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    vehicle: Vehicle<f64>,
    gains: PidGains,
    dt: f64,
    integral: [f64; 2],
    z_integral: f64,
}

fn clamp(v: f64, lo: f64, hi: f64) -> f64 {
    lo.max(hi.min(v))
}

impl Pid {
    /// A PID for `vehicle` ticking every `dt` [s]; every gain finite and ≥ 0.
    pub fn new(vehicle: Vehicle<f64>, gains: PidGains, dt: f64) -> Result<Self, SimError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::Config(format!("dt must be positive, got {dt}")));
        }
        let named = [
            ("kp_pos", gains.kp_pos),
            ("kp_vel", gains.kp_vel),
            ("ki_vel", gains.ki_vel),
            ("max_speed", gains.max_speed),
            ("kp_z", gains.kp_z),
            ("kd_z", gains.kd_z),
            ("ki_z", gains.ki_z),
        ];
        for (name, v) in named {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Config(format!(
                    "{name} must be >= 0 and finite, got {v}"
                )));
            }
        }
        Ok(Pid {
            vehicle,
            gains,
            dt,
            integral: [0.0; 2],
            z_integral: 0.0,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PidGains {
        &self.gains
    }

    /// The control period [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Forgets the integrators.
    pub fn reset(&mut self) {
        self.integral = [0.0; 2];
        self.z_integral = 0.0;
    }

    /// One tick (world frame, z up; `target_speed` is ignored, as by the paper's PID).
    pub fn update(
        &mut self,
        position: [f64; 3],
        velocity: [f64; 3],
        target: [f64; 3],
        target_speed: f64,
        yaw: f64,
    ) -> Result<PidCommand, SimError> {
        let finite = position
            .iter()
            .chain(&velocity)
            .chain(&target)
            .chain([target_speed, yaw].iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(SimError::Config(
                "position, velocity, target must be 3 finite numbers; target_speed, yaw finite"
                    .into(),
            ));
        }
        let g = &self.gains;
        let veh = &self.vehicle;
        let (c, s) = (yaw.cos(), yaw.sin());
        let (ex, ey) = (target[0] - position[0], target[1] - position[1]);
        let e = [c * ex + s * ey, -s * ex + c * ey];
        let v = [
            c * velocity[0] + s * velocity[1],
            -s * velocity[0] + c * velocity[1],
        ];
        let mut acc = [0.0; 2];
        for i in 0..2 {
            let vd = clamp(g.kp_pos * e[i], -g.max_speed, g.max_speed);
            let err = vd - v[i];
            self.integral[i] = clamp(self.integral[i] + err * self.dt, -1.0, 1.0);
            acc[i] = g.kp_vel * err + g.ki_vel * self.integral[i];
        }
        let pitch = clamp((acc[0] / veh.g).atan(), -veh.max_pitch, veh.max_pitch);
        let roll = clamp(
            (acc[1] * pitch.cos() / veh.g).atan(),
            -veh.max_roll,
            veh.max_roll,
        );
        let ez = target[2] - position[2];
        if ez.abs() <= 1.0 && velocity[2].abs() <= 0.25 {
            self.z_integral = clamp(self.z_integral + ez * self.dt, -1.0, 1.0);
        }
        let az = g.kp_z * ez - g.kd_z * velocity[2] + g.ki_z * self.z_integral;
        let az = clamp(az, -0.8 * veh.g, veh.g);
        let thrust = veh.mass * (veh.g + az) / (pitch.cos() * roll.cos());
        Ok(PidCommand {
            pitch,
            roll,
            thrust,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturates_toward_a_far_target_and_hovers_at_it() {
        let veh = Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap();
        let mut pid = Pid::new(veh, PidGains::default(), 1.0 / 512.0).unwrap();
        let c = pid
            .update([0.0; 3], [0.0; 3], [5.0, 0.0, 0.0], 0.0, 0.0)
            .unwrap();
        assert!((c.pitch - veh.max_pitch).abs() < 1e-15 && c.roll == 0.0);
        pid.reset();
        let c = pid
            .update([1.0, 2.0, 3.0], [0.0; 3], [1.0, 2.0, 3.0], 0.0, 0.0)
            .unwrap();
        assert!(c.pitch == 0.0 && c.roll == 0.0 && (c.thrust - 0.42 * 9.80665).abs() < 1e-12);
        assert!(pid
            .update([f64::NAN; 3], [0.0; 3], [0.0; 3], 0.0, 0.0)
            .is_err());
    }
}
