//! The flight loop: every control tick, advance the waypoint, measure (with noise), ask the
//! controller, record, then fly the command through the plant for one control period.

use crate::maneuver::Maneuver;
use crate::pid::Pid;
use crate::plant::{Plant, PlantConfig};
use crate::SimError;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

/// What a controller returns each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Pitch [rad], heading frame.
    pub pitch: f64,
    /// Roll [rad], heading frame.
    pub roll: f64,
    /// Collective thrust [N].
    pub thrust: f64,
    /// ETA [s], NaN if the controller has none.
    pub eta: f64,
    /// Phase code: 0 accelerate, 1 brake, 2 hold, −1 none.
    pub phase: i8,
}

/// Anything the simulator can fly.
pub trait PositionController {
    /// One tick: measured position [m], velocity [m/s], attitude (pitch, roll [rad] in the
    /// heading frame), target [m], desired speed on arrival [m/s], heading [rad].
    fn update(
        &mut self,
        position: [f64; 3],
        velocity: [f64; 3],
        attitude: [f64; 2],
        target: [f64; 3],
        target_speed: f64,
        yaw: f64,
    ) -> Result<Output, SimError>;

    /// Forget the previous flight.
    fn reset(&mut self);
}

impl PositionController for bbmpc_core::Controller<f64> {
    fn update(
        &mut self,
        p: [f64; 3],
        v: [f64; 3],
        attitude: [f64; 2],
        t: [f64; 3],
        speed: f64,
        yaw: f64,
    ) -> Result<Output, SimError> {
        let c = self
            .update_with_attitude(p, v, attitude, t, speed, yaw)
            .map_err(SimError::Controller)?;
        let phase = match c.phase {
            bbmpc_core::Phase::Accelerate => 0,
            bbmpc_core::Phase::Brake => 1,
            bbmpc_core::Phase::Hold => 2,
        };
        Ok(Output {
            pitch: c.pitch,
            roll: c.roll,
            thrust: c.thrust,
            eta: c.eta,
            phase,
        })
    }

    fn reset(&mut self) {
        bbmpc_core::Controller::reset(self);
    }
}

impl PositionController for Pid {
    fn update(
        &mut self,
        p: [f64; 3],
        v: [f64; 3],
        _attitude: [f64; 2],
        t: [f64; 3],
        speed: f64,
        yaw: f64,
    ) -> Result<Output, SimError> {
        let c = Pid::update(self, p, v, t, speed, yaw)?;
        Ok(Output {
            pitch: c.pitch,
            roll: c.roll,
            thrust: c.thrust,
            eta: f64::NAN,
            phase: -1,
        })
    }

    fn reset(&mut self) {
        Pid::reset(self);
    }
}

/// How to fly: duration, rate, heading, initial velocity and the measurement noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSpec {
    /// Control ticks to fly.
    pub ticks: usize,
    /// Control rate [Hz].
    pub control_rate: f64,
    /// Heading [rad], held for the flight.
    pub yaw: f64,
    /// Initial velocity [m/s].
    pub initial_velocity: [f64; 3],
    /// Position and velocity noise σ [m, m/s].
    pub noise_std: [f64; 2],
    /// Seed of the measurement noise ([`normals`]: 3 position then 3 velocity draws a tick).
    pub noise_seed: u64,
}

/// The noise generator of a flight: xoshiro256++ seeded by SplitMix64 from `seed`, standard
/// normals by the ziggurat method (`rand_distr`).
pub fn noise_generator(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    move || rng.sample(StandardNormal)
}

/// The first `n` standard normals of the generator of `seed` (what a flight draws).
pub fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut draw = noise_generator(seed);
    (0..n).map(|_| draw()).collect()
}

/// Every control tick of a flight, row-major (N × 3 arrays as N·3 values).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// True position [m] at each tick.
    pub position: Vec<f64>,
    /// True velocity [m/s].
    pub velocity: Vec<f64>,
    /// Actual (roll, pitch, yaw) [rad].
    pub attitude: Vec<f64>,
    /// Commanded (pitch, roll, thrust) [rad, rad, N].
    pub command: Vec<f64>,
    /// Active target [m].
    pub target: Vec<f64>,
    /// ETA [s] (NaN if none).
    pub eta: Vec<f64>,
    /// Phase code (see [`Output::phase`]).
    pub phase: Vec<i8>,
    /// Active waypoint index.
    pub waypoint: Vec<u32>,
    /// Times [s] at which a fly-through waypoint was passed.
    pub switches: Vec<f64>,
}

impl Record {
    fn with_capacity(n: usize) -> Self {
        Record {
            position: Vec::with_capacity(3 * n),
            velocity: Vec::with_capacity(3 * n),
            attitude: Vec::with_capacity(3 * n),
            command: Vec::with_capacity(3 * n),
            target: Vec::with_capacity(3 * n),
            eta: Vec::with_capacity(n),
            phase: Vec::with_capacity(n),
            waypoint: Vec::with_capacity(n),
            switches: Vec::new(),
        }
    }
}

/// Flies `maneuver` with `controller` through the plant `plant` (reset first).
///
/// A controller error or a non-finite command ends the flight with an error.
pub fn fly<C: PositionController + ?Sized>(
    plant: &PlantConfig,
    maneuver: &Maneuver,
    controller: &mut C,
    spec: &FlightSpec,
) -> Result<Record, SimError> {
    let noisy = spec.noise_std.iter().any(|&s| s > 0.0);
    if !spec.noise_std.iter().all(|s| s.is_finite() && *s >= 0.0) {
        return Err(SimError::Config("noise_std must be finite and >= 0".into()));
    }
    let mut draw = noise_generator(spec.noise_seed);
    if !(spec.control_rate.is_finite() && spec.control_rate > 0.0 && spec.yaw.is_finite()) {
        return Err(SimError::Config(
            "control_rate must be positive and yaw finite".into(),
        ));
    }
    let mut plant = Plant::new(plant.clone(), maneuver.start, spec.initial_velocity)?;
    let heading = (spec.yaw.cos(), spec.yaw.sin());
    let mut rec = Record::with_capacity(spec.ticks);
    let mut wp = 0;
    controller.reset();
    for i in 0..spec.ticks {
        let t = i as f64 / spec.control_rate;
        let (next, switched) = maneuver.advance(wp, &plant.position);
        wp = next;
        if switched {
            rec.switches.push(t);
        }
        let target = maneuver.waypoint(wp);
        let (p, v) = (plant.position, plant.velocity);
        let (pm, vm) = if noisy {
            let z: [f64; 6] = std::array::from_fn(|_| draw());
            let [sp, sv] = spec.noise_std;
            (
                [p[0] + sp * z[0], p[1] + sp * z[1], p[2] + sp * z[2]],
                [v[0] + sv * z[3], v[1] + sv * z[4], v[2] + sv * z[5]],
            )
        } else {
            (p, v)
        };
        // The attitude is measured exactly (an attitude estimator is far better than the
        // position's 2 cm).
        let attitude = [plant.pitch, plant.roll];
        let out = controller.update(pm, vm, attitude, target.position, target.speed, spec.yaw)?;
        let cmd = [out.pitch, out.roll, out.thrust];
        if !cmd.iter().all(|c| c.is_finite()) {
            return Err(SimError::NonFiniteCommand {
                time: t,
                command: cmd,
            });
        }
        rec.position.extend_from_slice(&p);
        rec.velocity.extend_from_slice(&v);
        rec.attitude
            .extend_from_slice(&[plant.roll, plant.pitch, spec.yaw]);
        rec.command.extend_from_slice(&cmd);
        rec.target.extend_from_slice(&target.position);
        rec.eta.push(out.eta);
        rec.phase.push(out.phase);
        rec.waypoint.push(u32::try_from(wp).unwrap_or(u32::MAX));
        plant.advance(cmd, t, heading)?;
    }
    Ok(rec)
}
