//! Arbitrary bytes → one critical-axis plan; any panic or a non-finite plan is a finding.
#![no_main]
use bbmpc_core::{plan_axis, AxisLosses, AxisModel, AxisProblem, LinearLoss, Solver};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let mut next = || it.next().unwrap_or(0.0);
    let (e, v, vd, a, k) = (next(), next(), next(), next(), next());
    let loss = LinearLoss { dt: [next(), next()], dx: [next(), next()], dv: [next(), next()] };
    let model = AxisModel::new(a, k);
    let losses = AxisLosses::symmetric(loss);
    if let Ok(p) = plan_axis(&AxisProblem::new(e, v, vd), &model, &losses, &Solver::default()) {
        assert!(p.switch_time.is_finite() && p.eta.is_finite() && p.switch_time >= 0.0);
    }
});
