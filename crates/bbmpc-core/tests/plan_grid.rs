//! Plans over the grid end at the target with the desired speed, checked by
//! chaining the predicted segments (accelerate for t_s, then brake until v = v_d).

use bbmpc_core::{
    braking_distance, min_effort_accel, plan_axis, propagate, time_to_speed, AxisLosses, AxisModel,
    AxisPlan, AxisProblem, AxisState, Error, LinearLoss, PlanStatus, Real, Result, Solver, Vehicle,
};

/// The uncompensated plan of one move.
fn plan<T: Real>(e: T, v: T, vd: T, a: T, k: T, solver: &Solver<T>) -> Result<AxisPlan<T>> {
    let model = AxisModel::new(a, k);
    plan_axis(
        &AxisProblem::new(e, v, vd),
        &model,
        &AxisLosses::none(),
        solver,
    )
}

fn grid_check<T: Real + Into<f64>>(tol_pos: f64) -> (usize, [usize; 4]) {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let veh = Vehicle::<T>::new(c(0.42), c(0.56), c(30f64.to_radians()), c(9.80665)).unwrap();
    let (a, k) = (veh.pitch_accel(veh.max_pitch), veh.drag_rate());
    let solver = Solver::new(c(1e-9), 200);
    let mut count = 0;
    let mut by_status = [0usize; 4];
    for &d in &[0.1, 0.5, 1.0, 2.5, 4.5, 10.0, 20.0] {
        for &sign in &[1.0, -1.0] {
            for &v0 in &[-5.0, -2.0, 0.0, 1.0, 3.0, 5.0] {
                for &vd in &[0.0, 1.0, 2.0, 3.0] {
                    let (e, v) = (c(sign * d), c(sign * v0));
                    let p = plan(e, v, c(vd), a, k, &solver).unwrap();
                    count += 1;
                    by_status[p.status as usize] += 1;
                    assert_eq!(p.direction.into(), sign);
                    let u = v * p.direction;
                    let start = AxisState::new(T::zero(), u);
                    let eta: f64 = p.eta.into();
                    assert!(eta.is_finite() && eta >= 0.0);
                    match p.status {
                        PlanStatus::Nominal => {
                            let s1 = propagate(start, a, k, p.switch_time);
                            let stop =
                                s1.position + braking_distance(s1.velocity, c(vd), a, k).unwrap();
                            let err: f64 = (stop - c(d)).into();
                            assert!(
                                err.abs() < tol_pos * d.max(1.0),
                                "d={d} v0={v0} vd={vd}: {err}"
                            );
                            let tb = time_to_speed(s1.velocity, c(vd), -a, k).unwrap();
                            let eta_chain: f64 = (p.switch_time + tb).into();
                            assert!((eta_chain - eta).abs() < 1e-6 * eta.max(1.0) + tol_pos);
                        }
                        PlanStatus::BrakeNow => {
                            // Full braking from now still passes the target before v_d.
                            assert!(braking_distance(u, c(vd), a, k).unwrap() >= c(d) - c(tol_pos));
                            let at_eta = propagate(start, -a, k, p.eta);
                            let err: f64 = (at_eta.position - c(d)).into();
                            assert!(err.abs() < 1e-3, "brake-now eta: {err}");
                        }
                        PlanStatus::SpeedUnreachable => {
                            let at = propagate(start, a, k, p.eta);
                            let err: f64 = (at.position - c(d)).into();
                            assert!(err.abs() < 1e-3);
                            assert!(at.velocity <= c(vd) + c(1e-3));
                        }
                        PlanStatus::AtTarget => panic!("never at target on this grid"),
                    }
                }
            }
        }
    }
    (count, by_status)
}

#[test]
fn grid_f64() {
    let (n, by) = grid_check::<f64>(1e-6);
    assert_eq!(n, 7 * 2 * 6 * 4);
    // The grid exercises every non-trivial case.
    assert!(by[0] > 100 && by[1] > 10 && by[2] > 5, "{by:?}");
}

#[test]
fn grid_f32() {
    grid_check::<f32>(2e-3);
}

#[test]
fn zero_distance_at_desired_speed_is_at_target() {
    let p = plan(0.0_f64, 0.0, 0.0, 5.0, 1.0, &Solver::default()).unwrap();
    assert_eq!(p.status, PlanStatus::AtTarget);
    assert_eq!((p.switch_time, p.eta), (0.0, 0.0));
}

#[test]
fn min_effort_arrives_at_eta() {
    let (k, amax) = (1.33_f64, 20.0);
    for &(e, v, t) in &[
        (1.0, 0.0, 1.5),
        (-3.0, 0.5, 2.0),
        (0.2, -1.0, 0.8),
        (3.0, 0.0, 1.96),
    ] {
        let model = AxisModel::new(amax, k);
        let a = min_effort_accel(&AxisProblem::new(e, v, 0.0), t, &model).unwrap();
        let s = propagate(AxisState::new(0.0, v), a, k, t);
        assert!((s.position - e).abs() < 1e-9, "e={e} v={v} t={t}");
    }
    // Too far for the time available: saturates at the limit.
    let weak = AxisModel::new(5.0, k);
    assert_eq!(
        min_effort_accel(&AxisProblem::new(100.0, 0.0, 0.0), 1.0, &weak),
        Ok(5.0)
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let b = Solver::default();
    assert_eq!(
        plan(f64::NAN, 0.0, 0.0, 5.0, 1.0, &b),
        Err(Error::NonFinite { field: "error" })
    );
    assert_eq!(
        plan(1.0, f64::INFINITY, 0.0, 5.0, 1.0, &b),
        Err(Error::NonFinite { field: "velocity" })
    );
    assert_eq!(
        plan(1.0, 0.0, -1.0, 5.0, 1.0, &b),
        Err(Error::OutOfRange {
            field: "target_speed",
            expected: ">= 0"
        })
    );
    assert_eq!(
        plan(1.0, 0.0, 0.0, 0.0, 1.0, &b),
        Err(Error::NotPositive { field: "accel_max" })
    );
    assert_eq!(
        plan(1.0, 0.0, 0.0, 5.0, -1.0, &b),
        Err(Error::NotPositive { field: "drag_rate" })
    );
    assert_eq!(
        plan(1.0, 0.0, 6.0, 5.0, 1.0, &b),
        Err(Error::TargetSpeedUnreachable)
    );
    let bad_loss = LinearLoss {
        dx: [f64::NAN, 0.0],
        ..LinearLoss::zero()
    };
    let model = AxisModel::new(5.0, 1.0);
    assert_eq!(
        plan_axis(
            &AxisProblem::new(1.0, 0.0, 0.0),
            &model,
            &AxisLosses::symmetric(bad_loss),
            &b
        ),
        Err(Error::NonFinite {
            field: "transition loss"
        })
    );
    let out_of_range = |r: bbmpc_core::Result<Vehicle<f64>>, name: &str| {
        assert!(
            matches!(r, Err(Error::OutOfRange { field, .. }) if field == name),
            "{name}: {r:?}"
        )
    };
    out_of_range(Vehicle::new(-0.4_f64, 0.5, 0.5, 9.81), "mass");
    out_of_range(Vehicle::new(0.4_f64, -0.5, 0.5, 9.81), "drag_coefficient");
    // The reproductions: an absurd mass/drag pair fails on the user's field, not on
    // the derived drag rate; a 1e-300 rad tilt limit is refused, not NoBracket every tick.
    out_of_range(Vehicle::new(1e308_f64, 1e-308, 0.5, 9.81), "mass");
    out_of_range(Vehicle::new(1e3_f64, 1e-5, 0.5, 9.81), "drag_coefficient");
    out_of_range(Vehicle::new(0.42_f64, 0.56, 1e-300, 9.81), "max_pitch");
    assert_eq!(
        Vehicle::new(0.4_f64, 0.5, f64::NAN, 9.81),
        Err(Error::NonFinite { field: "max_pitch" })
    );
    assert!(matches!(
        Vehicle::new(0.4_f64, 0.5, core::f64::consts::FRAC_PI_2, 9.81),
        Err(Error::OutOfRange {
            field: "max_pitch",
            ..
        })
    ));
    out_of_range(Vehicle::new(0.4_f64, 0.5, 0.0, 9.81), "max_pitch");
    assert_eq!(
        Vehicle::from_thrust_to_weight(0.4_f64, 0.5, 1.1, 0.2, 9.81),
        Err(Error::InsufficientThrust)
    );
}

#[test]
fn fuzzer_finding_overflow_is_an_error_not_an_infinite_plan() {
    // Found by `cargo fuzz run plan_axis`: finite but extreme inputs overflowed the ETA. The
    // velocity it used (4.6e101 m/s) is now out of range; extreme losses still overflow.
    let model = AxisModel::new(4.03e175, 9.1e-260);
    let solver = Solver::default();
    let fuzzed = AxisProblem::new(4.03e-265_f64, 4.575682163245344e101, 3.38e-308);
    assert!(matches!(
        plan_axis(&fuzzed, &model, &AxisLosses::none(), &solver),
        Err(Error::OutOfRange {
            field: "velocity",
            ..
        })
    ));
    let l = LinearLoss {
        dt: [1e308, 1e308],
        dx: [0.0; 2],
        dv: [0.0; 2],
    };
    let r = plan_axis(
        &AxisProblem::new(4.03e-265_f64, 1e3, 3.38e-308),
        &model,
        &AxisLosses::symmetric(l),
        &solver,
    );
    assert_eq!(r, Err(Error::NonFinite { field: "plan" }));
}

/// RK4 of ẍ = u − k·ẋ + d over `t` (an integrator independent of the closed form).
fn rk4(x: f64, v: f64, u: f64, d: f64, k: f64, t: f64) -> (f64, f64) {
    let n = 4000;
    let h = t / n as f64;
    let f = |v: f64| u + d - k * v;
    let (mut x, mut v) = (x, v);
    for _ in 0..n {
        let (k1x, k1v) = (v, f(v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, f(v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, f(v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, f(v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    (x, v)
}

#[test]
fn disturbed_plans_land_on_the_target_under_an_independent_integrator() {
    let (a, k) = (9.80665 * 30f64.to_radians().tan(), 0.56 / 0.42);
    let solver = Solver::new(1e-10, 200);
    let mut nominal = 0;
    for &dist in &[0.8, 2.5, 4.5, 9.0] {
        for &sign in &[1.0, -1.0] {
            for &frac in &[-0.5, -0.2, 0.0, 0.2, 0.5] {
                for &(v0, vd) in &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.5), (-1.0, 1.0)] {
                    let d = frac * a;
                    let model = AxisModel::new(a, k).with_disturbance(d);
                    let problem = AxisProblem::new(sign * dist, sign * v0, vd);
                    let p = plan_axis(&problem, &model, &AxisLosses::none(), &solver).unwrap();
                    if p.status != PlanStatus::Nominal {
                        continue;
                    }
                    nominal += 1;
                    // Fly it in world coordinates: full tilt toward the target, then against.
                    let (x1, v1) = rk4(0.0, sign * v0, p.accel, d, k, p.switch_time);
                    let (x2, v2) = rk4(x1, v1, -p.accel, d, k, p.eta - p.switch_time);
                    let ctx = format!("dist={dist} sign={sign} d={frac}a v0={v0} vd={vd}");
                    assert!((x2 - sign * dist).abs() < 1e-6, "{ctx}: ends at {x2}");
                    assert!((v2 - sign * vd).abs() < 1e-6, "{ctx}: speed {v2}");
                }
            }
        }
    }
    assert!(nominal > 100, "{nominal} nominal plans");
    // A disturbance the tilt cannot overcome is refused, naming it.
    let strong = AxisModel::new(a, k).with_disturbance(-a);
    assert!(matches!(
        plan_axis(
            &AxisProblem::new(1.0, 0.0, 0.0),
            &strong,
            &AxisLosses::none(),
            &solver
        ),
        Err(Error::OutOfRange {
            field: "disturbance",
            ..
        })
    ));
}

#[test]
fn disturbed_braking_and_min_effort_hold_under_an_independent_integrator() {
    use bbmpc_core::{brake_accel, min_effort_profile};
    let (a, k) = (5.66, 1.33);
    let solver = Solver::new(1e-12, 200);
    for &d in &[-1.5_f64, -0.4, 0.0, 0.7, 2.0] {
        let model = AxisModel::new(a, k).with_disturbance(d);
        // Beyond what coasting reaches under a tailwind no constant command stops there.
        let far = brake_accel(&AxisProblem::new(10.0, 3.0, 0.0), &model, &solver).unwrap();
        assert!(!far.exact, "d={d}");
        // Braking at 3 m/s toward a target between the stops of the weakest command (none, or
        // just cancelling a tailwind) and of full command: it lands at rest on the target.
        let (soft, hard) = (
            braking_distance(3.0, 0.0, (-d).max(0.0), k).unwrap(),
            braking_distance(3.0, 0.0, a - d, k).unwrap(),
        );
        let target = 0.5 * (soft + hard);
        let b = brake_accel(&AxisProblem::new(target, 3.0, 0.0), &model, &solver).unwrap();
        assert!(b.exact, "d={d}");
        let (x, v) = rk4(0.0, 3.0, b.accel, d, k, b.eta);
        assert!(
            (x - target).abs() < 1e-6 && v.abs() < 1e-6,
            "brake d={d}: {x} {v}"
        );
        // Minimum effort: 1.5 m in 2 s, arriving at rest.
        let p = min_effort_profile(&AxisProblem::new(1.5, 0.2, 0.0), 2.0, &model, &solver).unwrap();
        assert_eq!(p.bias, -d);
        let (x1, v1) = rk4(0.0, 0.2, p.bias + p.accel, d, k, p.switch_time);
        let (x2, v2) = rk4(x1, v1, p.bias - p.accel, d, k, 2.0 - p.switch_time);
        assert!(
            (x2 - 1.5).abs() < 1e-6 && v2.abs() < 1e-6,
            "profile d={d}: {x2} {v2}"
        );
        let c = min_effort_accel(&AxisProblem::new(1.5, 0.2, 0.0), 2.0, &model).unwrap();
        let (xc, _) = rk4(0.0, 0.2, c, d, k, 2.0);
        assert!((xc - 1.5).abs() < 1e-6, "constant d={d}: {xc}");
    }
}

#[test]
fn subnormal_speeds_brake_to_a_finite_eta() {
    // Found by the configuration property test (tests/config_property.rs): a non-critical
    // velocity of −4.4e-322 m/s made the braking ETA d/u overflow, and every later tick failed.
    use bbmpc_core::{brake_accel, AxisModel, AxisProblem, Solver};
    for d in [0.0, 0.3, -0.3] {
        let model = AxisModel::new(41.3_f64, 28.65).with_disturbance(d);
        for u in [4.4e-322, -4.4e-322, 5e-324, 1e-310] {
            for e in [1e-3, 1.0, -1.0] {
                for vd in [0.0, 1e-320] {
                    let b = brake_accel(&AxisProblem::new(e, u, vd), &model, &Solver::new(0.1, 2));
                    let b = b.unwrap_or_else(|err| panic!("e {e} u {u} vd {vd} d {d}: {err}"));
                    assert!(b.eta.is_finite() && b.accel.is_finite());
                }
            }
        }
    }
}

#[test]
fn moving_away_from_the_target_reverses_at_full_tilt() {
    // A non-critical axis that crossed its target at 3 m/s (RotorPy, 1 m/s wind): braking
    // must turn it back at full tilt, not coast on drag (which let it drift 2 m on).
    use bbmpc_core::{brake_accel, AxisModel, AxisProblem, Solver};
    let solver = Solver::new(1e-9, 100);
    for d in [0.0, 1.0, -1.0] {
        let model = AxisModel::new(5.66_f64, 1.33).with_disturbance(d);
        for (e, v) in [(-0.5, 3.0), (0.5, -3.0), (-0.01, 0.6)] {
            let b = brake_accel(&AxisProblem::new(e, v, 0.0), &model, &solver).unwrap();
            assert_eq!(b.accel, 5.66 * e.signum(), "e {e} v {v} d {d}");
            assert!(!b.exact && b.eta.is_finite() && b.eta > 0.0);
        }
        // Slower than 0.5 m/s away is noise around a stop or a crosswind's push: no reversal.
        let b = brake_accel(&AxisProblem::new(-0.01, 0.3, 0.0), &model, &solver).unwrap();
        assert!(b.accel.abs() < 5.66, "d {d}: {b:?}");
    }
}

#[test]
fn warm_braking_lands_on_the_cold_search_in_a_few_evaluations() {
    // The braking re-optimisation warm-started from a nearby deceleration (last tick's) takes
    // Newton steps on the analytic slope: the same answer as the cold bracketed search to
    // within its tolerance, in at most three evaluations when the hint is within 2 %.
    use bbmpc_core::{brake_accel, AxisModel, AxisProblem, Solver};
    let solver = Solver::new(1e-4, 64);
    let mut checked = 0;
    for &d in &[-1.0_f64, 0.0, 0.8] {
        let model = AxisModel::new(5.66, 1.33).with_disturbance(d);
        for &(e, v, vd) in &[
            (1.0, 3.0, 0.0),
            (0.4, 1.5, 0.0),
            (2.5, 4.0, 1.0),
            (0.05, 0.6, 0.0),
        ] {
            let cold = brake_accel(&AxisProblem::new(e, v, vd), &model, &solver).unwrap();
            if !cold.exact {
                continue;
            }
            for f in [0.98, 0.995, 1.0, 1.01, 1.02] {
                let hint = cold.accel.abs() * f;
                let warm = brake_accel(
                    &AxisProblem::new(e, v, vd).with_hint(Some(hint)),
                    &model,
                    &solver,
                )
                .unwrap();
                assert!(warm.exact, "d {d} e {e} v {v}: {warm:?}");
                assert!(
                    (warm.accel - cold.accel).abs() <= solver.tolerance * 5.66,
                    "d {d} e {e} v {v} hint x{f}: {} vs {}",
                    warm.accel,
                    cold.accel
                );
                assert!(
                    warm.iterations <= 3,
                    "d {d} e {e} v {v} hint x{f}: {warm:?}"
                );
                assert!(warm.iterations < cold.iterations, "{warm:?} vs {cold:?}");
                checked += 1;
            }
        }
    }
    assert!(checked >= 40, "{checked}");
}
