//! The C ABI's type: arbitrary bytes → an f32 vehicle, any transition mode (none, rate
//! limited, second order, the Bebop regression, online RLS), estimation on or off, and a
//! sequence of updates. Any panic, or a command that is non-finite or beyond the tilt limit,
//! is a finding.
#![no_main]
use bbmpc_core::{
    Controller, ControllerConfig, EstimatorConfig, RateLimitedTransition, SecondOrderTransition,
    Transition, Vehicle,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4])));
    let mut next = || it.next().unwrap_or(0.0);
    let (mass, cd, tilt) = (next(), next(), next());
    let Ok(veh) = Vehicle::new(mass, cd, tilt, 9.81) else { return };
    let mode = next();
    let transition = match (mode.abs() * 5.0) as u32 % 5 {
        0 => Transition::None,
        1 => Transition::RateLimited(RateLimitedTransition { max_rate: next(), time_constant: next() }),
        2 => Transition::SecondOrder(SecondOrderTransition {
            natural_frequency: next(),
            damping: next(),
            max_rate: next(),
            delay: next(),
        }),
        3 => Transition::bebop(),
        _ => Transition::Online { duration: next(), forgetting: next() },
    };
    let estimator = EstimatorConfig { enabled: next() > 0.0, ..EstimatorConfig::default() };
    let config = ControllerConfig { transition, estimator, ..ControllerConfig::default() };
    let Ok(mut ctrl) = Controller::new(veh, config) else { return };
    for _ in 0..16 {
        let p = [next(), next(), next()];
        let v = [next(), next(), next()];
        let t = [next(), next(), next()];
        if let Ok(cmd) = ctrl.update(p, v, t, next(), next()) {
            assert!(cmd.pitch.is_finite() && cmd.roll.is_finite() && cmd.thrust.is_finite() && cmd.eta.is_finite());
            assert!(cmd.pitch.abs() <= veh.max_pitch && cmd.roll.abs() <= veh.max_roll);
        }
    }
});
