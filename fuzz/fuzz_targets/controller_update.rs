//! Arbitrary bytes → vehicle, config and a sequence of controller updates. Any panic, or a
//! returned command that is non-finite or beyond the tilt limit, is a finding.
#![no_main]
use bbmpc_core::{Controller, ControllerConfig, RateLimitedTransition, Transition, Vehicle};
use libfuzzer_sys::fuzz_target;

fn f64s(data: &[u8]) -> impl Iterator<Item = f64> + '_ {
    data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
}

fuzz_target!(|data: &[u8]| {
    let mut it = f64s(data);
    let mut next = || it.next().unwrap_or(0.0);
    let (mass, cd, tilt) = (next(), next(), next());
    let Ok(veh) = Vehicle::new(mass, cd, tilt, 9.81) else { return };
    let transition = if next() > 0.0 {
        Transition::RateLimited(RateLimitedTransition { max_rate: next().abs(), time_constant: next().abs() })
    } else {
        Transition::None
    };
    let Ok(mut ctrl) = Controller::new(veh, ControllerConfig { transition, ..ControllerConfig::default() })
    else {
        return;
    };
    for _ in 0..8 {
        let p = [next(), next(), next()];
        let v = [next(), next(), next()];
        let t = [next(), next(), next()];
        if let Ok(cmd) = ctrl.update(p, v, t, next(), next()) {
            assert!(cmd.pitch.is_finite() && cmd.roll.is_finite() && cmd.thrust.is_finite() && cmd.eta.is_finite());
            assert!(cmd.pitch.abs() <= veh.max_pitch && cmd.roll.abs() <= veh.max_roll);
        }
    }
});
