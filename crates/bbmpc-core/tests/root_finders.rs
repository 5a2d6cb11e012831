//! Illinois against bisection: same answers within tolerance, fewer evaluations.

use bbmpc_core::{plan_axis, LinearLoss, Method, RateLimitedTransition, Solver};
use proptest::prelude::*;

fn plan_with(
    method: Method,
    d: f64,
    v0: f64,
    vd: f64,
    tol: f64,
    loss: &LinearLoss<f64>,
) -> (f64, u32) {
    let (a, k) = (9.80665 * 30f64.to_radians().tan(), 0.56 / 0.42);
    let solver = Solver::new(tol, 200).with_method(method);
    let p = plan_axis(d, v0, vd, a, k, loss, loss, &solver).unwrap();
    (p.switch_time, p.iterations)
}

#[test]
fn illinois_matches_bisection_with_fewer_evaluations() {
    let rate = RateLimitedTransition {
        max_rate: 6.0,
        time_constant: 0.04,
    };
    let losses = [
        LinearLoss::zero(),
        rate.loss(30f64.to_radians(), 30f64.to_radians(), 9.80665, 0.56 / 0.42),
    ];
    for tol in [1e-3, 1e-4, 1e-6, 1e-9] {
        let (mut eb, mut ei) = (0u32, 0u32);
        for loss in &losses {
            for &d in &[0.3, 1.0, 2.5, 4.5, 10.0, 20.0] {
                for &v0 in &[-4.0, -1.0, 0.0, 1.0, 3.0] {
                    for &vd in &[0.0, 1.0, 2.5] {
                        let (xb, nb) = plan_with(Method::Bisection, d, v0, vd, tol, loss);
                        let (xi, ni) = plan_with(Method::Illinois, d, v0, vd, tol, loss);
                        assert!(
                            (xb - xi).abs() <= tol,
                            "d={d} v0={v0} vd={vd} tol={tol}: {xb} vs {xi}"
                        );
                        eb += nb;
                        ei += ni;
                    }
                }
            }
        }
        let ratio = eb as f64 / ei as f64;
        println!(
            "tolerance {tol:e}: bisection {eb} evaluations, Illinois {ei} ({ratio:.2}x fewer)"
        );
        assert!(ratio > 1.5, "tol {tol}: only {ratio:.2}x");
    }
}

proptest! {
    #[test]
    fn illinois_agrees_on_arbitrary_plans(d in 0.05..30.0f64, v0 in -6.0..6.0f64, vd in 0.0..3.5f64) {
        let z = LinearLoss::zero();
        let (xb, _) = plan_with(Method::Bisection, d, v0, vd, 1e-7, &z);
        let (xi, _) = plan_with(Method::Illinois, d, v0, vd, 1e-7, &z);
        prop_assert!((xb - xi).abs() <= 1e-7);
    }
}
