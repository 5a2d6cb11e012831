//! Plans over the grid end at the target with the desired speed, checked by
//! chaining the predicted segments (accelerate for t_s, then brake until v = v_d).

use bbmpc_core::{
    braking_distance, min_effort_accel, plan_axis, propagate, time_to_speed, AxisLosses, AxisModel,
    AxisPlan, AxisProblem, AxisState, Error, LinearLoss, PlanStatus, Real, Result, Solver, Vehicle,
};

/// The uncompensated plan of one move.
fn plan<T: Real>(e: T, v: T, vd: T, a: T, k: T, solver: &Solver<T>) -> Result<AxisPlan<T>> {
    let model = AxisModel {
        accel_max: a,
        drag_rate: k,
    };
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
        let model = AxisModel {
            accel_max: amax,
            drag_rate: k,
        };
        let a = min_effort_accel(&AxisProblem::new(e, v, 0.0), t, &model).unwrap();
        let s = propagate(AxisState::new(0.0, v), a, k, t);
        assert!((s.position - e).abs() < 1e-9, "e={e} v={v} t={t}");
    }
    // Too far for the time available: saturates at the limit.
    let weak = AxisModel {
        accel_max: 5.0,
        drag_rate: k,
    };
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
    let model = AxisModel {
        accel_max: 5.0,
        drag_rate: 1.0,
    };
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
    assert_eq!(
        Vehicle::new(-0.4_f64, 0.5, 0.5, 9.81),
        Err(Error::NotPositive { field: "mass" })
    );
    assert_eq!(
        Vehicle::new(0.4_f64, -0.5, 0.5, 9.81),
        Err(Error::NotPositive {
            field: "drag_coefficient"
        })
    );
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
    assert_eq!(
        Vehicle::new(0.4_f64, 0.5, 0.0, 9.81),
        Err(Error::NotPositive { field: "max_pitch" })
    );
    assert_eq!(
        Vehicle::from_thrust_to_weight(0.4_f64, 0.5, 1.1, 0.2, 9.81),
        Err(Error::InsufficientThrust)
    );
}

#[test]
fn fuzzer_finding_overflow_is_an_error_not_an_infinite_plan() {
    // Found by `cargo fuzz run plan_axis`: finite but extreme inputs overflowed the ETA. The
    // velocity it used (4.6e101 m/s) is now out of range; extreme losses still overflow.
    let model = AxisModel {
        accel_max: 4.03e175,
        drag_rate: 9.1e-260,
    };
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
