//! Illinois and Newton against bisection: same answers within tolerance, fewer evaluations.

use bbmpc_core::{
    plan_axis, AxisLosses, AxisModel, AxisProblem, LinearLoss, Method, RateLimitedTransition,
    Solver,
};
use proptest::prelude::*;

fn plan_with(
    method: Method,
    d: f64,
    v0: f64,
    vd: f64,
    tol: f64,
    loss: &LinearLoss<f64>,
) -> (f64, u32) {
    let model = AxisModel::new(9.80665 * 30f64.to_radians().tan(), 0.56 / 0.42);
    let solver = Solver::new(tol, 200).with_method(method);
    let problem = AxisProblem::new(d, v0, vd);
    let p = plan_axis(&problem, &model, &AxisLosses::symmetric(*loss), &solver).unwrap();
    (p.switch_time, p.iterations)
}

#[test]
fn illinois_and_newton_match_bisection_with_fewer_evaluations() {
    let rate = RateLimitedTransition {
        max_rate: 6.0,
        time_constant: 0.04,
    };
    let losses = [
        LinearLoss::zero(),
        rate.loss(30f64.to_radians(), 30f64.to_radians(), 9.80665, 0.56 / 0.42),
    ];
    for tol in [1e-3, 1e-4, 1e-6, 1e-9] {
        let mut evals = [0u32; 3];
        for loss in &losses {
            for &d in &[0.3, 1.0, 2.5, 4.5, 10.0, 20.0] {
                for &v0 in &[-4.0, -1.0, 0.0, 1.0, 3.0] {
                    for &vd in &[0.0, 1.0, 2.5] {
                        let (xb, nb) = plan_with(Method::Bisection, d, v0, vd, tol, loss);
                        for (slot, m) in [(1, Method::Illinois), (2, Method::Newton)] {
                            let (x, n) = plan_with(m, d, v0, vd, tol, loss);
                            assert!(
                                (xb - x).abs() <= tol,
                                "{m:?} d={d} v0={v0} vd={vd} tol={tol}: {xb} vs {x}"
                            );
                            evals[slot] += n;
                        }
                        evals[0] += nb;
                    }
                }
            }
        }
        let ri = evals[0] as f64 / evals[1] as f64;
        let rn = evals[0] as f64 / evals[2] as f64;
        println!(
            "tolerance {tol:e}: bisection {} evaluations, Illinois {} ({ri:.2}x fewer), Newton {} ({rn:.2}x fewer)",
            evals[0], evals[1], evals[2]
        );
        assert!(ri > 1.5 && rn > 1.5, "tol {tol}: {ri:.2}x / {rn:.2}x");
    }
}

proptest! {
    #[test]
    fn illinois_agrees_on_arbitrary_plans(d in 0.05..30.0f64, v0 in -6.0..6.0f64, vd in 0.0..3.5f64) {
        let z = LinearLoss::zero();
        let (xb, _) = plan_with(Method::Bisection, d, v0, vd, 1e-7, &z);
        let (xi, _) = plan_with(Method::Illinois, d, v0, vd, 1e-7, &z);
        let (xn, _) = plan_with(Method::Newton, d, v0, vd, 1e-7, &z);
        prop_assert!((xb - xi).abs() <= 1e-7);
        prop_assert!((xb - xn).abs() <= 1e-7);
    }
}
