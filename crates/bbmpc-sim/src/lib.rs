//! # bbmpc-sim
//!
//! The simulator behind `bbmpc.sim.Simulator`, native: the plant (translation with linear
//! drag on the airspeed, thrust limit, first- or second-order attitude loop with a rate limit,
//! latency, wind and gusts, mass and drag mismatch), maneuvers with fly-through waypoints,
//! the PID baseline and the flight loop. Python's `Simulator.fly` records through [`fly`];
//! the pure-Python loop it replaced is kept as the test oracle (`tests/oracle.py`) and agrees
//! bit for bit.
//!
//! `std` (it allocates the records); the controller it flies is the `no_std` core.
//!
//! ```
//! use bbmpc_core::{Controller, ControllerConfig, Vehicle};
//! use bbmpc_sim::{fly, FlightSpec, Maneuver, PlantConfig, Waypoint};
//!
//! let veh = Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap();
//! let plant = PlantConfig::nominal(&veh, 2.5);
//! let m = Maneuver::new(
//!     [-2.0, 0.0, 1.5],
//!     vec![Waypoint { position: [2.5, 0.0, 1.5], speed: 0.0 }],
//!     0.7,
//! )
//! .unwrap();
//! let mut ctrl = Controller::new(veh, ControllerConfig::default()).unwrap();
//! let spec = FlightSpec {
//!     ticks: 3 * 512,
//!     control_rate: 512.0,
//!     yaw: 0.0,
//!     initial_velocity: [0.0; 3],
//!     noise_std: [0.0; 2],
//!     noise_seed: 0,
//! };
//! let rec = fly(&plant, &m, &mut ctrl, &spec).unwrap();
//! let n = rec.eta.len();
//! assert!((rec.position[3 * (n - 1)] - 2.5).abs() < 0.05); // there after 3 s
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod attitude;
pub mod bound;
pub mod flight;
pub mod maneuver;
pub mod pid;
pub mod plant;
pub mod race;
pub mod summary;
pub mod tilt_response;

pub use bound::StopBound;
pub use flight::{fly, noise_generator, normals, FlightSpec, Output, PositionController, Record};
pub use maneuver::{Maneuver, Waypoint};
pub use pid::{Pid, PidCommand, PidGains};
pub use plant::{Plant, PlantConfig};
pub use race::{crossing, GateRunner, GateSpeed, RaceController, RaceGate, RaceSpec};
pub use summary::{summarise, FlightSummary, RecordView, SummarySpec};

use std::fmt;

/// What can stop a simulated flight.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// A bad plant, maneuver or flight parameter (the message names it).
    Config(String),
    /// The controller refused the tick.
    Controller(bbmpc_core::Error),
    /// A controller written elsewhere (e.g. Python) failed; its message.
    External(String),
    /// The controller returned a NaN or infinite command.
    NonFiniteCommand {
        /// Time of the tick [s].
        time: f64,
        /// (pitch, roll, thrust).
        command: [f64; 3],
    },
    /// The plant's state overflowed (the message says where).
    Plant(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Config(m) | SimError::External(m) => f.write_str(m),
            SimError::Controller(e) => write!(f, "{e}"),
            SimError::NonFiniteCommand { time, command } => write!(
                f,
                "controller returned a non-finite command ({}, {}, {}) at t={time:.4}s",
                command[0], command[1], command[2]
            ),
            SimError::Plant(m) => write!(f, "plant: {m}"),
        }
    }
}

impl std::error::Error for SimError {}

impl PlantConfig {
    /// The default simulator's plant for `vehicle` (no lag, no faults, 2048 Hz physics,
    /// 512 Hz control) with thrust-to-weight `thrust_to_weight`.
    pub fn nominal(vehicle: &bbmpc_core::Vehicle<f64>, thrust_to_weight: f64) -> Self {
        PlantConfig {
            physics_dt: 1.0 / 2048.0,
            substeps: 4,
            mass: vehicle.mass,
            drag: vehicle.drag_coefficient,
            g: vehicle.g,
            max_thrust: thrust_to_weight * vehicle.mass * vehicle.g,
            thrust_time_constant: 0.0,
            attitude_time_constant: 0.0,
            attitude_rate_limit: 0.0,
            attitude_natural_frequency: 0.0,
            attitude_damping: 0.7,
            attitude_coupled: false,
            latency_steps: 0,
            wind: [0.0; 3],
            gust_amplitude: 0.0,
            gust_frequency: 0.5,
            gust_direction: 0.0,
            gust_phase: 0.0,
        }
    }
}
