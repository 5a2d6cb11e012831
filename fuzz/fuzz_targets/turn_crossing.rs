//! Arbitrary bytes → one early-turn prediction; any panic, a non-finite or negative distance
//! is a finding (a typed error is fine: the input was out of range).
#![no_main]
use bbmpc_core::lookahead::{turn_crossing, TurnProblem};
use bbmpc_core::{AxisLosses, AxisModel, LinearLoss, PerAxis, Solver};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let mut next = || it.next().unwrap_or(0.0);
    let problem = TurnProblem {
        to_next: PerAxis::new(next(), next()),
        velocity: PerAxis::new(next(), next()),
        next_speed: next(),
        to_gate: [next(), next(), next()],
        normal: [next(), next(), next()],
        climb_rate: next(),
        accel_now: PerAxis::new(next(), next()),
    };
    let models = PerAxis::new(
        AxisModel::new(next(), next()).with_disturbance(next()),
        AxisModel::new(next(), next()).with_disturbance(next()),
    );
    let loss = LinearLoss { dt: [next(), next()], dx: [next(), next()], dv: [next(), next()] };
    let losses = PerAxis::splat(AxisLosses::symmetric(loss));
    let delay = next();
    if let Ok(Some(d)) = turn_crossing(&problem, &models, &losses, &Solver::default(), |_, _, _| delay) {
        assert!(d.is_finite() && d >= 0.0, "{d}");
    }
});
