//! The hardening property under a fuzzer: arbitrary bytes → a vehicle and every setting of
//! the controller. A configuration that `Controller::new` accepts must fly a 3 m move on its
//! own model for 400 ticks with no per-tick error (tests/config_property.rs samples the same
//! property; this searches for counterexamples).
#![no_main]
use bbmpc_core::{
    propagate, AxisState, Controller, ControllerConfig, EstimatorConfig, HoldGains, Method,
    RateLimitedTransition, SecondOrderTransition, Solver, Transition, Vehicle,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let mut next = || it.next().unwrap_or(0.0);
    let Ok(veh) = Vehicle::new(next(), next(), next(), next()) else { return };
    let transition = match (next().abs() * 3.0) as u32 % 3 {
        0 => Transition::None,
        1 => Transition::RateLimited(RateLimitedTransition { max_rate: next(), time_constant: next() }),
        _ => Transition::SecondOrder(SecondOrderTransition {
            natural_frequency: next(),
            damping: next(),
            max_rate: next(),
            delay: next(),
        }),
    };
    let d = ControllerConfig::<f64>::default();
    let config = ControllerConfig {
        dt: next(),
        solver: Solver { tolerance: next(), max_iterations: (next().abs() * 300.0) as u32, method: Method::Newton },
        axis_hysteresis: next(),
        capture_radius: next(),
        overspeed_brake: next(),
        arrival_margin: next(),
        hold: HoldGains { kp: next(), kd: next(), ki: next(), authority: next() },
        altitude_kp: next(),
        altitude_kd: next(),
        altitude_ki: next(),
        max_thrust: next(),
        transition,
        latency: next(),
        estimator: EstimatorConfig { enabled: next() > 0.0, ..d.estimator },
        // Drawn last, so the corpus' earlier fields keep their meaning.
        brake_reserve: next(),
        coupled_tilt: next() > 0.0,
        plan_vertical: next() > 0.0,
        plan_climbs: next() > 0.0,
    };
    let Ok(mut ctrl) = Controller::new(veh, config) else { return };
    let (k, g, dt) = (veh.drag_rate(), veh.g, ctrl.config().dt);
    let (mut p, mut v) = ([0.0, 0.0, 1.0], [0.0f64; 3]);
    for tick in 0..400 {
        let c = ctrl.update(p, v, [3.0, -1.0, 1.5], 0.0, 0.0);
        let c = c.unwrap_or_else(|e| panic!("tick {tick}: {e} with {config:?} {veh:?}"));
        let acc = [g * c.pitch.tan(), g * c.roll.tan() / c.pitch.cos(), c.thrust * c.pitch.cos() * c.roll.cos() / veh.mass - g];
        for i in 0..3 {
            let s = propagate(AxisState::new(p[i], v[i]), acc[i], k, dt);
            if !(s.position.abs() < 1e4 && s.velocity.abs() < 500.0) {
                return; // the flight left the input range: the plant's business
            }
            (p[i], v[i]) = (s.position, s.velocity);
        }
    }
});
