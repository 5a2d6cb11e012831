//! Criterion benchmarks of the control path, f32 and f64.
//! Run: `cargo bench -p bbmpc-core` (HTML reports under target/criterion).
//!
//! `controller_update/flight/*` replays every tick of a forward maneuver (accelerate, rotate,
//! brake, hold) and reports the time per tick averaged over the flight (`adaptive`: with the
//! estimator on); the other
//! `controller_update/*` benches time one accelerate-phase tick (the most expensive phase);
//! `passing_speed/{cold,warm}/*` one racing look-ahead choice.

use bbmpc_core::{
    min_effort_accel, min_effort_profile, plan_axis, propagate, AxisLosses, AxisModel, AxisProblem,
    AxisState, Controller, ControllerConfig, Method, RateLimitedTransition, Solver, Transition,
    Vehicle,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

macro_rules! bench_float {
    ($c:expr, $t:ty, $name:literal) => {{
        let c: &mut Criterion = $c;
        let veh = Vehicle::<$t>::new(0.42, 0.56, (30.0 as $t).to_radians(), 9.80665).unwrap();
        let k = veh.drag_rate();
        let a = veh.pitch_accel(veh.max_pitch);
        let model = AxisModel::pitch(&veh);
        let none = AxisLosses::<$t>::none();
        c.bench_function(concat!("predict/", $name), |b| {
            b.iter(|| {
                propagate(
                    black_box(AxisState::new(0.0, 1.0)),
                    black_box(a),
                    k,
                    black_box(0.7),
                )
            })
        });
        for (label, method) in [
            ("bisection", Method::Bisection),
            ("illinois", Method::Illinois),
            ("newton", Method::Newton),
        ] {
            let solver = Solver::<$t>::default().with_method(method);
            c.bench_function(&format!("plan_axis/{}/{}", label, $name), |b| {
                b.iter(|| {
                    plan_axis(
                        &AxisProblem::new(black_box(4.5), black_box(0.3), 0.0),
                        &model,
                        &none,
                        &solver,
                    )
                })
            });
            c.bench_function(&format!("min_effort_profile/{}/{}", label, $name), |b| {
                b.iter(|| {
                    min_effort_profile(
                        &AxisProblem::new(black_box(3.0), black_box(0.1), 0.0),
                        black_box(1.4),
                        &model,
                        &solver,
                    )
                })
            });
        }
        c.bench_function(concat!("min_effort_constant/", $name), |b| {
            b.iter(|| {
                min_effort_accel(
                    &AxisProblem::new(black_box(3.0), black_box(0.1), 0.0),
                    black_box(1.4),
                    &model,
                )
            })
        });
        let rate_limited = Transition::RateLimited(RateLimitedTransition {
            max_rate: 6.0,
            time_constant: 0.04,
        });
        // "adaptive": the rate-limited compensation with the estimator on (issue 24).
        for (label, transition, estimation) in [
            ("none", Transition::None, false),
            ("rate_limited", rate_limited, false),
            ("adaptive", rate_limited, true),
        ] {
            let mut cfg = ControllerConfig::<$t> {
                transition,
                ..ControllerConfig::default()
            };
            cfg.estimator.enabled = estimation;
            let mut ctrl = Controller::new(veh, cfg).unwrap();
            c.bench_function(&format!("controller_update/{}/{}", label, $name), |b| {
                b.iter(|| {
                    ctrl.update(
                        black_box([-2.0, -2.0, 1.5]),
                        black_box([0.5, 0.2, 0.0]),
                        [2.0, 1.0, 1.5],
                        0.0,
                        0.0,
                    )
                })
            });
            // Record the states of a forward-sideways flight under the instantaneous model.
            let mut states = Vec::new();
            let mut fly = Controller::new(veh, cfg).unwrap();
            let (mut p, mut v) = ([-2.0 as $t, -2.0, 1.5], [0.0 as $t; 3]);
            let dt = cfg.dt;
            for _ in 0..(3.0 / dt) as usize {
                states.push((p, v));
                let cmd = fly.update(p, v, [2.0, 1.0, 1.5], 0.0, 0.0).unwrap();
                let acc = [
                    veh.pitch_accel(cmd.pitch),
                    veh.roll_accel(cmd.roll, cmd.pitch),
                ];
                for j in 0..2 {
                    let s = propagate(AxisState::new(p[j], v[j]), acc[j], k, dt);
                    p[j] = s.position;
                    v[j] = s.velocity;
                }
            }
            // The racing look-ahead's choice for a gate 3 m ahead at 2 m/s, the next gate
            // off to the side: cold (no previous speed) and warm (last tick's speed).
            let look = Controller::new(veh, cfg).unwrap();
            let (pos, vel, gate, next) = (
                [0.0 as $t, 0.0, 1.5],
                [2.0 as $t, 0.3, 0.0],
                [3.0 as $t, 0.5, 1.5],
                [5.0 as $t, 3.0, 1.5],
            );
            let warm = look
                .passing_speed(pos, vel, gate, next, 0.0, 0.5, 0.0, None)
                .map(|r| r.speed)
                .ok();
            for (kind, previous) in [("cold", None), ("warm", warm)] {
                c.bench_function(
                    &format!("passing_speed/{}/{}/{}", kind, label, $name),
                    |b| {
                        b.iter(|| {
                            look.passing_speed(
                                black_box(pos),
                                black_box(vel),
                                gate,
                                next,
                                0.0,
                                0.5,
                                0.0,
                                previous,
                            )
                        })
                    },
                );
            }
            c.bench_function(
                &format!("controller_update/flight/{}/{}", label, $name),
                |b| {
                    b.iter(|| {
                        let mut ctrl = Controller::new(veh, cfg).unwrap();
                        for &(p, v) in &states {
                            black_box(ctrl.update(p, v, [2.0, 1.0, 1.5], 0.0, 0.0).ok());
                        }
                        states.len()
                    })
                },
            );
        }
    }};
}

fn benches(c: &mut Criterion) {
    bench_float!(c, f64, "f64");
    bench_float!(c, f32, "f32");
}

criterion_group!(control, benches);
criterion_main!(control);
