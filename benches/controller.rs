//! Criterion benchmarks of the control path, f32 and f64.
//! Run: `cargo bench -p bbmpc-core` (HTML reports under target/criterion).

use bbmpc_core::{
    min_effort_accel, plan_axis, propagate, AxisState, Controller, ControllerConfig, LinearLoss,
    RateLimitedTransition, Solver, Transition, Vehicle,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

macro_rules! bench_float {
    ($c:expr, $t:ty, $name:literal) => {{
        let c: &mut Criterion = $c;
        let veh = Vehicle::<$t>::new(0.42, 0.56, (30.0 as $t).to_radians(), 9.80665).unwrap();
        let k = veh.drag_rate();
        let a = veh.pitch_accel(veh.max_pitch);
        let zero = LinearLoss::<$t>::zero();
        let solver = Solver::<$t>::default();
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
        c.bench_function(concat!("plan_axis/", $name), |b| {
            b.iter(|| {
                plan_axis(
                    black_box(4.5),
                    black_box(0.3),
                    0.0,
                    a,
                    k,
                    &zero,
                    &zero,
                    &solver,
                )
            })
        });
        c.bench_function(concat!("min_effort/", $name), |b| {
            b.iter(|| min_effort_accel(black_box(3.0), black_box(0.1), black_box(1.4), k, a))
        });
        for (label, transition) in [
            ("none", Transition::None),
            (
                "rate_limited",
                Transition::RateLimited(RateLimitedTransition {
                    max_rate: 6.0,
                    time_constant: 0.04,
                }),
            ),
        ] {
            let cfg = ControllerConfig::<$t> {
                transition,
                ..ControllerConfig::default()
            };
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
        }
    }};
}

fn benches(c: &mut Criterion) {
    bench_float!(c, f64, "f64");
    bench_float!(c, f32, "f32");
}

criterion_group!(control, benches);
criterion_main!(control);
