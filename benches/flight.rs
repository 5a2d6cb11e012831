//! One simulated flight per iteration: the default simulator's 6 s forward move, compensated
//! bang-bang and the PID, and an 11 s noisy campaign-like flight. `cargo bench -p bbmpc-sim`.

use bbmpc_core::{Controller, ControllerConfig, RateLimitedTransition, Transition, Vehicle};
use bbmpc_sim::{fly, FlightSpec, Maneuver, Pid, PidGains, PlantConfig, Waypoint};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn setup() -> (Vehicle<f64>, PlantConfig, Maneuver) {
    let veh = Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap();
    let plant = PlantConfig {
        attitude_time_constant: 0.04,
        attitude_rate_limit: 6.0,
        ..PlantConfig::nominal(&veh, 2.5)
    };
    let wp = Waypoint {
        position: [2.5, 0.0, 1.5],
        speed: 0.0,
    };
    let m = Maneuver::new([-2.0, 0.0, 1.5], vec![wp], 0.7).unwrap();
    (veh, plant, m)
}

fn flights(c: &mut Criterion) {
    let (veh, plant, m) = setup();
    let config = ControllerConfig {
        transition: Transition::RateLimited(RateLimitedTransition {
            max_rate: 6.0,
            time_constant: 0.04,
        }),
        ..ControllerConfig::default()
    };
    let spec = |ticks| FlightSpec {
        ticks,
        control_rate: 512.0,
        yaw: 0.0,
        initial_velocity: [0.0; 3],
        noise_std: [0.005, 0.02],
        noise_seed: 3,
    };
    let mut ctrl = Controller::new(veh, config).unwrap();
    c.bench_function("fly forward 6 s, bang-bang compensated", |b| {
        b.iter(|| fly(&plant, &m, &mut ctrl, &spec(6 * 512)).map(|r| black_box(r.eta.len())))
    });
    let mut pid = Pid::new(veh, PidGains::default(), 1.0 / 512.0).unwrap();
    c.bench_function("fly forward 6 s, PID", |b| {
        b.iter(|| fly(&plant, &m, &mut pid, &spec(6 * 512)).map(|r| black_box(r.eta.len())))
    });
    let lagged = PlantConfig {
        latency_steps: 30,
        gust_amplitude: 0.5,
        ..plant.clone()
    };
    c.bench_function("fly 11 s noisy, latency, gust (campaign-like)", |b| {
        b.iter(|| fly(&lagged, &m, &mut ctrl, &spec(11 * 512)).map(|r| black_box(r.eta.len())))
    });
}

criterion_group!(benches, flights);
criterion_main!(benches);
