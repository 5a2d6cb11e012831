//! The plant: translation with linear drag on the airspeed, a thrust limit (and optionally a
//! first-order thrust lag), the attitude loop, command latency, wind and a sinusoidal gust
//! (the model of `bbmpc.sim`).
//!
//! World frame, z up: `m·a = R(ψ)·T·[cosφ·sinθ, sinφ, cosφ·cosθ] − m·g·ẑ − Cd·(v − wind)`.
//! Between attitude updates the acceleration is constant, so each physics step propagates the
//! translation in closed form with the core's own prediction (one implementation for the plant
//! and the controller), using the mid-step attitude.

use crate::attitude::{track_second_order, Coupled, FirstOrder};
use crate::SimError;
use bbmpc_core::{AxisState, Propagator};
use std::collections::VecDeque;
use std::f64::consts::PI;

/// The plant's parameters, resolved (SI units, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfig {
    /// Physics step [s]; an integer number of them make one control period.
    pub physics_dt: f64,
    /// Physics steps per control tick.
    pub substeps: usize,
    /// Plant mass [kg].
    pub mass: f64,
    /// Plant drag coefficient Cd [N·s/m].
    pub drag: f64,
    /// Gravity [m/s²].
    pub g: f64,
    /// Maximum collective thrust [N].
    pub max_thrust: f64,
    /// First-order time constant [s] of the collective thrust (the rotors' spin-up and
    /// -down; 0 = the thrust is the command).
    pub thrust_time_constant: f64,
    /// First-order attitude time constant τ [s] (0 = no lag).
    pub attitude_time_constant: f64,
    /// Attitude rate limit [rad/s] (0 = none).
    pub attitude_rate_limit: f64,
    /// > 0: a second-order attitude loop with this natural frequency [rad/s].
    pub attitude_natural_frequency: f64,
    /// Damping ratio of the second-order loop.
    pub attitude_damping: f64,
    /// The loop turns the tilt as one rotation (see [`crate::attitude::Coupled`]) instead of
    /// each angle on its own.
    pub attitude_coupled: bool,
    /// Command latency in physics steps.
    pub latency_steps: usize,
    /// Constant wind [m/s].
    pub wind: [f64; 3],
    /// Horizontal gust amplitude [m/s].
    pub gust_amplitude: f64,
    /// Gust frequency [Hz].
    pub gust_frequency: f64,
    /// Gust direction [rad] from +x.
    pub gust_direction: f64,
    /// Gust phase [rad].
    pub gust_phase: f64,
}

impl PlantConfig {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), SimError> {
        let positive = [
            ("physics_dt", self.physics_dt),
            ("mass", self.mass),
            ("drag", self.drag),
            ("g", self.g),
            ("max_thrust", self.max_thrust),
            ("attitude_damping", self.attitude_damping),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::Config(format!(
                    "{name} must be positive and finite, got {v}"
                )));
            }
        }
        let nonneg = [
            ("attitude_time_constant", self.attitude_time_constant),
            ("attitude_rate_limit", self.attitude_rate_limit),
            (
                "attitude_natural_frequency",
                self.attitude_natural_frequency,
            ),
            ("gust_amplitude", self.gust_amplitude),
            ("gust_frequency", self.gust_frequency),
            ("thrust_time_constant", self.thrust_time_constant),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Config(format!(
                    "{name} must be >= 0 and finite, got {v}"
                )));
            }
        }
        let angles = [self.gust_direction, self.gust_phase];
        if !self.wind.iter().chain(angles.iter()).all(|v| v.is_finite()) {
            return Err(SimError::Config(
                "wind and gust angles must be finite".into(),
            ));
        }
        if self.substeps == 0 {
            return Err(SimError::Config("substeps must be >= 1".into()));
        }
        Ok(())
    }

    fn drag_rate(&self) -> f64 {
        self.drag / self.mass
    }
}

/// A (pitch, roll, thrust) command [rad, rad, N].
pub type Cmd = [f64; 3];

/// The plant's state: position, velocity, attitude and the commands in flight.
#[derive(Debug, Clone)]
pub struct Plant {
    cfg: PlantConfig,
    /// Position [m].
    pub position: [f64; 3],
    /// Velocity [m/s].
    pub velocity: [f64; 3],
    /// Actual pitch [rad].
    pub pitch: f64,
    /// Actual roll [rad].
    pub roll: f64,
    pitch_rate: f64,
    roll_rate: f64,
    /// The coupled loop's tilt rate vector [rad/s] (second order).
    tilt_rate: [f64; 3],
    queue: VecDeque<Cmd>,
    /// The first-order attitude law over one physics step.
    first_order: FirstOrder,
    /// The coupled law, if the loop is coupled.
    coupled: Option<Coupled>,
    /// The physics step's closed form (one drag rate, one step for the whole flight).
    step: Propagator<f64>,
    /// (cos, sin) of the gust direction.
    gust_axis: (f64, f64),
    /// Cd/m [1/s], once.
    drag_rate: f64,
    /// The thrust direction of the last mid-step attitude, reused while it holds.
    body: Option<((f64, f64), [f64; 3])>,
    /// The collective thrust acting [N] (the command, or its first-order lag).
    pub thrust: f64,
    /// The thrust lag's step factor 1 − exp(−h/τ) (None: no lag).
    thrust_lag: Option<f64>,
}

impl Plant {
    /// At `position` with `velocity`, level, with `latency_steps` hover commands in flight.
    pub fn new(cfg: PlantConfig, position: [f64; 3], velocity: [f64; 3]) -> Result<Self, SimError> {
        cfg.validate()?;
        if !position
            .iter()
            .chain(velocity.iter())
            .all(|v| v.is_finite())
        {
            return Err(SimError::Config(
                "initial position and velocity must be finite".into(),
            ));
        }
        let hover = cfg.mass * cfg.g;
        let queue = std::iter::repeat_n([0.0, 0.0, hover], cfg.latency_steps).collect();
        let step = Propagator::new(cfg.drag_rate(), cfg.physics_dt);
        let gust_axis = (cfg.gust_direction.cos(), cfg.gust_direction.sin());
        let first_order = FirstOrder::new(
            cfg.attitude_time_constant,
            cfg.attitude_rate_limit,
            cfg.physics_dt,
        );
        let coupled = cfg.attitude_coupled.then(|| {
            Coupled::new(
                cfg.attitude_time_constant,
                cfg.attitude_rate_limit,
                cfg.attitude_natural_frequency,
                cfg.attitude_damping,
                cfg.physics_dt,
            )
        });
        let thrust_lag = (cfg.thrust_time_constant > 0.0)
            .then(|| -(-cfg.physics_dt / cfg.thrust_time_constant).exp_m1());
        Ok(Plant {
            thrust: hover,
            thrust_lag,
            drag_rate: cfg.drag_rate(),
            first_order,
            coupled,
            step,
            gust_axis,
            body: None,
            cfg,
            position,
            velocity,
            pitch: 0.0,
            roll: 0.0,
            pitch_rate: 0.0,
            roll_rate: 0.0,
            tilt_rate: [0.0; 3],
            queue,
        })
    }

    /// The parameters.
    pub fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    /// One control period of `cmd`, starting at time `t` [s], heading `(cos ψ, sin ψ)`.
    pub fn advance(&mut self, cmd: Cmd, t: f64, heading: (f64, f64)) -> Result<(), SimError> {
        for s in 0..self.cfg.substeps {
            let applied = if self.cfg.latency_steps > 0 {
                self.queue.push_back(cmd);
                self.queue.pop_front().unwrap_or(cmd)
            } else {
                cmd
            };
            self.step(applied, t + s as f64 * self.cfg.physics_dt, heading);
        }
        // Once a control period: a non-finite state stays non-finite, so nothing is missed.
        if self
            .position
            .iter()
            .chain(&self.velocity)
            .all(|x| x.is_finite())
        {
            Ok(())
        } else {
            Err(SimError::Plant(format!(
                "the state left the finite range (position {:?}, velocity {:?})",
                self.position, self.velocity
            )))
        }
    }

    fn step(&mut self, cmd: Cmd, ts: f64, (cy, sy): (f64, f64)) {
        let c = &self.cfg;
        let h = c.physics_dt;
        let [pc, rc, thrust] = cmd;
        let (tau, rate, wn, zeta) = (
            c.attitude_time_constant,
            c.attitude_rate_limit,
            c.attitude_natural_frequency,
            c.attitude_damping,
        );
        let (new_pitch, new_roll) = if let Some(law) = &self.coupled {
            let (p, r, w) = law.track(self.pitch, self.roll, self.tilt_rate, (pc, rc));
            self.tilt_rate = w;
            (p, r)
        } else if wn > 0.0 {
            let (p, pr) = track_second_order(self.pitch, self.pitch_rate, pc, wn, zeta, rate, h);
            let (r, rr) = track_second_order(self.roll, self.roll_rate, rc, wn, zeta, rate, h);
            self.pitch_rate = pr;
            self.roll_rate = rr;
            (p, r)
        } else {
            (
                self.first_order.track(self.pitch, pc),
                self.first_order.track(self.roll, rc),
            )
        };
        // The mid-step attitude; without any lag the attitude is the command.
        let (pm, rm) = if tau == 0.0 && rate == 0.0 && wn == 0.0 {
            (new_pitch, new_roll)
        } else {
            (0.5 * (self.pitch + new_pitch), 0.5 * (self.roll + new_roll))
        };
        self.pitch = new_pitch;
        self.roll = new_roll;
        let commanded = thrust.max(0.0).min(c.max_thrust);
        // The rotors follow the command as a first-order lag (exact over the step for its
        // constant command) and the step flies the mid-step thrust, as it does the attitude;
        // without a lag the thrust is the command.
        let f = match self.thrust_lag {
            Some(lag) => {
                let before = self.thrust;
                self.thrust = before + (commanded - before) * lag;
                0.5 * (before + self.thrust)
            }
            None => {
                self.thrust = commanded;
                commanded
            }
        } / c.mass;
        let [bx, by, bz] = match self.body {
            Some((att, b)) if att == (pm, rm) => b,
            _ => {
                let cr = rm.cos();
                let b = [cr * pm.sin(), rm.sin(), cr * pm.cos()];
                self.body = Some(((pm, rm), b));
                b
            }
        };
        let mut wind = c.wind;
        if c.gust_amplitude > 0.0 {
            let gust = c.gust_amplitude * (2.0 * PI * c.gust_frequency * ts + c.gust_phase).sin();
            wind[0] += gust * self.gust_axis.0;
            wind[1] += gust * self.gust_axis.1;
        }
        let k = self.drag_rate;
        let acc = [
            f * (cy * bx - sy * by) + k * wind[0],
            f * (sy * bx + cy * by) + k * wind[1],
            f * bz - c.g + k * wind[2],
        ];
        for ((p, v), a) in self.position.iter_mut().zip(&mut self.velocity).zip(acc) {
            let s = self.step.apply(AxisState::new(*p, *v), a);
            *p = s.position;
            *v = s.velocity;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> PlantConfig {
        let veh = bbmpc_core::Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap();
        PlantConfig::nominal(&veh, 2.5)
    }

    #[test]
    fn hover_holds_and_drag_meets_the_wind() {
        let c = config();
        let hover = c.mass * c.g;
        let mut p = Plant::new(
            PlantConfig {
                wind: [1.0, 0.0, 0.0],
                ..c
            },
            [0.0; 3],
            [0.0; 3],
        )
        .unwrap();
        for i in 0..5120 {
            p.advance([0.0, 0.0, hover], i as f64 / 512.0, (1.0, 0.0))
                .unwrap();
        }
        // Ten seconds in a 1 m/s wind at k = 1.33 1/s: carried at the wind's speed.
        assert!((p.velocity[0] - 1.0).abs() < 1e-5, "{:?}", p.velocity);
        assert!(p.position[2].abs() < 1e-9 && p.velocity[2].abs() < 1e-9);
    }

    #[test]
    fn latency_delays_the_command() {
        let c = PlantConfig {
            latency_steps: 8,
            ..config()
        };
        let hover = c.mass * c.g;
        let mut p = Plant::new(c, [0.0; 3], [0.0; 3]).unwrap();
        p.advance([0.3, 0.0, hover], 0.0, (1.0, 0.0)).unwrap();
        assert_eq!(
            p.pitch, 0.0,
            "the first 4 steps still fly the hover commands"
        );
        p.advance([0.3, 0.0, hover], 1.0 / 512.0, (1.0, 0.0))
            .unwrap();
        assert_eq!(p.pitch, 0.0);
        p.advance([0.3, 0.0, hover], 2.0 / 512.0, (1.0, 0.0))
            .unwrap();
        assert_eq!(p.pitch, 0.3);
    }

    #[test]
    fn the_thrust_lags_its_command_by_its_time_constant() {
        let tau = 0.08;
        let c = PlantConfig {
            thrust_time_constant: tau,
            ..config()
        };
        let hover = c.mass * c.g;
        let mut p = Plant::new(c.clone(), [0.0; 3], [0.0; 3]).unwrap();
        assert_eq!(p.thrust, hover, "starts at hover");
        // A step to twice the weight: after τ (41 ticks of 1/512 s ≈ 0.0801 s) the thrust
        // has covered 1 − e^(−t/τ) of it.
        let ticks = 41;
        for i in 0..ticks {
            p.advance([0.0, 0.0, 2.0 * hover], i as f64 / 512.0, (1.0, 0.0))
                .unwrap();
        }
        let t = ticks as f64 / 512.0;
        let expected = hover + hover * -(-t / tau).exp_m1();
        assert!(
            (p.thrust - expected).abs() < 1e-9 * hover,
            "{} vs {expected}",
            p.thrust
        );
        // Without the lag the thrust is the (limited) command.
        let mut q = Plant::new(config(), [0.0; 3], [0.0; 3]).unwrap();
        q.advance([0.0, 0.0, 10.0 * hover], 0.0, (1.0, 0.0))
            .unwrap();
        assert_eq!(q.thrust, config().max_thrust);
        let bad = Plant::new(
            PlantConfig {
                thrust_time_constant: -0.1,
                ..config()
            },
            [0.0; 3],
            [0.0; 3],
        )
        .unwrap_err();
        assert!(bad.to_string().contains("thrust_time_constant"), "{bad}");
    }

    #[test]
    fn bad_config_names_the_field() {
        let e = Plant::new(
            PlantConfig {
                mass: -1.0,
                ..config()
            },
            [0.0; 3],
            [0.0; 3],
        )
        .unwrap_err();
        assert!(e.to_string().contains("mass"), "{e}");
    }
}
