//! Arbitrary bytes → one look-ahead choice; any panic, a non-finite or out-of-range speed, or
//! more evaluations than the search's bound is a finding.
#![no_main]
use bbmpc_core::lookahead::{passing_speed, top_speed, PassingProblem, COARSE, GRID, LOCAL, REFINE};
use bbmpc_core::{AxisLosses, AxisModel, LinearLoss, PerAxis, Solver};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let mut next = || it.next().unwrap_or(0.0);
    let problem = PassingProblem::new(
        PerAxis::new(next(), next()),
        PerAxis::new(next(), next()),
        PerAxis::new(next(), next()),
        next(),
        next(),
    );
    let previous = next();
    let problem = problem.with_previous((previous != 0.0).then_some(previous));
    let models = PerAxis::new(
        AxisModel::new(next(), next()).with_disturbance(next()),
        AxisModel::new(next(), next()).with_disturbance(next()),
    );
    let loss = LinearLoss { dt: [next(), next()], dx: [next(), next()], dv: [next(), next()] };
    let losses = PerAxis::splat(AxisLosses::symmetric(loss));
    if let Ok(p) = passing_speed(&problem, &models, &losses, &Solver::default()) {
        let top = top_speed(&problem.to_gate, &models);
        assert!(p.speed.is_finite() && p.speed >= 0.0 && p.speed <= top * (1.0 + 1e-9));
        assert!(p.time.is_finite() && p.time >= 0.0);
        // Cold: the grid and its refinement; warm: last tick's speed, the coarse grid and the
        // local refinement, and the cold search on top where that finds nothing feasible.
        let bound = if problem.previous.is_some_and(|v| v.is_finite()) {
            1 + COARSE + LOCAL + GRID + REFINE
        } else {
            GRID + REFINE
        };
        assert!(p.evaluations <= bound);
    }
});
