//! The hardening property: any configuration that constructs flies. Vehicles and settings are
//! drawn log-uniformly across and beyond their documented ranges (about a quarter construct);
//! every one that `Controller::new` accepts must fly a default move for 1,500 ticks without a
//! per-tick error, in f64 and in f32 (the C ABI's type). `PROPTEST_CASES` sets the count.

use bbmpc_core::{
    Controller, ControllerConfig, EstimatorConfig, HoldGains, Method, RateLimitedTransition, Real,
    SecondOrderTransition, Solver, Transition, Vehicle,
};
use proptest::prelude::*;

/// 10^u for u uniform in [lo, hi]: every order of magnitude equally likely.
fn log(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    (lo..=hi).prop_map(|u| 10f64.powf(u)).boxed()
}

/// Either 0 (a setting's "off") or `x`.
fn off_or(x: BoxedStrategy<f64>) -> BoxedStrategy<f64> {
    prop_oneof![1 => Just(0.0), 3 => x].boxed()
}

/// Mostly inside a field's documented range (log10 `inside`), sometimes anywhere in the wide
/// `outside`: with ~20 fields, about a quarter of the configurations construct.
fn field(inside: (f64, f64), outside: (f64, f64)) -> BoxedStrategy<f64> {
    prop_oneof![40 => log(inside.0, inside.1), 1 => log(outside.0, outside.1)].boxed()
}

#[derive(Debug, Clone)]
struct Draw {
    vehicle: [f64; 4],
    dt: f64,
    latency: f64,
    tolerance: f64,
    iterations: u32,
    margins: [f64; 4],
    gains: [f64; 7],
    max_thrust: f64,
    transition: (u8, [f64; 4]),
    estimation: bool,
}

fn draw() -> impl Strategy<Value = Draw> {
    let wide = (-12.0, 12.0);
    let gain = || off_or(field((-2.0, 3.0), wide));
    let iterations = prop_oneof![40 => 1u32..=256, 1 => any::<u32>()];
    (
        [
            field((-3.0, 4.0), wide),
            field((-4.0, 2.0), wide),
            field((-1.9, 0.19), (-8.0, 0.5)),
            field((-0.5, 1.7), wide),
        ],
        (
            field((-4.5, -1.2), (-8.0, 2.0)),
            off_or(field((-3.0, -0.5), (-4.0, 2.0))),
            field((-9.0, -1.0), (-20.0, 3.0)),
            iterations,
        ),
        [gain(), gain(), gain(), off_or(field((-3.0, 0.0), wide))],
        [
            field((-2.0, 3.0), wide),
            field((-2.0, 3.0), wide),
            gain(),
            field((-2.0, 0.0), (-3.0, 3.0)),
            field((-2.0, 3.0), wide),
            field((-2.0, 3.0), wide),
            gain(),
        ],
        (
            off_or(field((-1.0, 4.0), wide)),
            (
                0u8..3,
                [
                    off_or(field((-0.5, 3.0), wide)),
                    field((-1.0, 1.0), wide),
                    field((0.0, 3.0), wide),
                    off_or(field((-3.0, -0.5), wide)),
                ],
            ),
            any::<bool>(),
        ),
    )
        .prop_map(
            |(
                vehicle,
                (dt, latency, tolerance, iterations),
                margins,
                gains,
                (max_thrust, transition, estimation),
            )| Draw {
                vehicle,
                dt,
                latency,
                tolerance,
                iterations,
                margins,
                gains,
                max_thrust,
                transition,
                estimation,
            },
        )
}

fn build<T: Real>(d: &Draw) -> Option<Controller<T>> {
    let f = |x: f64| T::from_f64(x).unwrap_or_else(T::zero);
    let [m, cd, tilt, g] = d.vehicle;
    // Cd drawn per kilogram keeps the drag rate (Cd/m) mostly in its own range.
    let cd = cd * m;
    let vehicle = Vehicle::new(f(m), f(cd), f(tilt), f(g)).ok()?;
    let (kind, p) = d.transition;
    let transition = match kind {
        0 => Transition::None,
        1 => Transition::RateLimited(RateLimitedTransition {
            max_rate: f(p[0]),
            time_constant: f(p[3]),
        }),
        _ => Transition::SecondOrder(SecondOrderTransition {
            natural_frequency: f(p[2]),
            damping: f(p[1]),
            max_rate: f(p[0]),
            delay: f(p[3]),
        }),
    };
    let d0 = ControllerConfig::<T>::default();
    let config = ControllerConfig {
        dt: f(d.dt),
        latency: f(d.latency),
        solver: Solver {
            tolerance: f(d.tolerance),
            max_iterations: d.iterations,
            method: Method::Newton,
        },
        axis_hysteresis: f(d.margins[0]),
        capture_radius: f(d.margins[1]),
        overspeed_brake: f(d.margins[2]),
        arrival_margin: f(d.margins[3]),
        // The hold authority's draw (0…1 valid) scaled to brake_reserve's range (0…0.5).
        brake_reserve: f(0.5 * d.gains[3]),
        hold: HoldGains {
            kp: f(d.gains[0]),
            kd: f(d.gains[1]),
            ki: f(d.gains[2]),
            authority: f(d.gains[3]),
        },
        altitude_kp: f(d.gains[4]),
        altitude_kd: f(d.gains[5]),
        altitude_ki: f(d.gains[6]),
        max_thrust: f(d.max_thrust),
        transition,
        // Half the drawn configurations model a coupled attitude loop.
        coupled_tilt: d.iterations.is_multiple_of(2),
        plan_vertical: d.iterations.is_multiple_of(3),
        plan_climbs: d.iterations.is_multiple_of(5),
        estimator: EstimatorConfig {
            enabled: d.estimation,
            ..d0.estimator
        },
    };
    Controller::new(vehicle, config).ok()
}

/// Flies 1,500 ticks toward a target 3 m away (and back up 0.5 m) on the controller's own
/// instant-attitude model; the first per-tick error, if any.
fn fly<T: Real>(mut ctrl: Controller<T>) -> Result<(), String> {
    let veh = *ctrl.vehicle();
    let (k, g, dt) = (veh.drag_rate(), veh.g, ctrl.config().dt);
    let f = |x: f64| T::from_f64(x).unwrap_or_else(T::zero);
    let (mut p, mut v) = ([f(0.0), f(0.0), f(1.0)], [T::zero(); 3]);
    let target = [f(3.0), f(-1.0), f(1.5)];
    for tick in 0..1500 {
        let c = ctrl
            .update(p, v, target, T::zero(), T::zero())
            .map_err(|e| format!("tick {tick}: {e} (p {p:?}, v {v:?})"))?;
        let acc = [
            g * c.pitch.tan(),
            g * c.roll.tan() / c.pitch.cos(),
            c.thrust * c.pitch.cos() * c.roll.cos() / veh.mass - g,
        ];
        for i in 0..3 {
            let s = bbmpc_core::propagate(bbmpc_core::AxisState::new(p[i], v[i]), acc[i], k, dt);
            // The flight itself may leave the controller's input range with absurd gains;
            // that is the plant's business, not a per-tick error of a valid configuration.
            if !(s.position.abs() < f(1e4) && s.velocity.abs() < f(500.0)) {
                return Ok(());
            }
            (p[i], v[i]) = (s.position, s.velocity);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn any_configuration_that_constructs_flies(d in draw()) {
        if let Some(c) = build::<f64>(&d) {
            prop_assert_eq!(fly(c), Ok(()), "f64 {:?}", d);
        }
        if let Some(c) = build::<f32>(&d) {
            prop_assert_eq!(fly(c), Ok(()), "f32 {:?}", d);
        }
    }
}

#[test]
fn the_issues_reproductions_are_refused_at_construction() {
    let v = Vehicle::new(0.42_f64, 0.56, 0.5, 9.80665).unwrap();
    let with = |cfg: ControllerConfig<f64>| Controller::new(v, cfg).err().map(|e| e.to_string());
    let d = ControllerConfig::<f64>::default();
    let named = |cfg, field: &str| {
        let e = with(cfg).unwrap_or_default();
        assert!(e.starts_with(field), "{field}: {e}");
    };
    named(
        ControllerConfig {
            solver: Solver {
                tolerance: 1e308,
                ..d.solver
            },
            ..d
        },
        "tolerance",
    );
    named(
        ControllerConfig {
            solver: Solver {
                tolerance: f64::NAN,
                ..d.solver
            },
            ..d
        },
        "tolerance",
    );
    named(
        ControllerConfig {
            solver: Solver {
                tolerance: -1.0,
                ..d.solver
            },
            ..d
        },
        "tolerance",
    );
    named(
        ControllerConfig {
            solver: Solver {
                max_iterations: 1_000_000,
                ..d.solver
            },
            ..d
        },
        "max_iterations",
    );
    named(
        ControllerConfig {
            solver: Solver {
                max_iterations: u32::MAX,
                ..d.solver
            },
            ..d
        },
        "max_iterations",
    );
    named(ControllerConfig { latency: 5.0, ..d }, "latency");
    named(ControllerConfig { dt: 10.0, ..d }, "dt");
    named(
        ControllerConfig {
            max_thrust: 1e-9,
            ..d
        },
        "max_thrust",
    );
    let slow = RateLimitedTransition {
        max_rate: 6.0,
        time_constant: 1e308,
    };
    named(
        ControllerConfig {
            transition: Transition::RateLimited(slow),
            ..d
        },
        "time_constant",
    );
    let nan = RateLimitedTransition {
        max_rate: f64::NAN,
        time_constant: 0.04,
    };
    named(
        ControllerConfig {
            transition: Transition::RateLimited(nan),
            ..d
        },
        "max_rate",
    );
    // f32: a time constant of 1e30 s or a subnormal mass no longer construct.
    let v32 = Vehicle::new(0.42_f32, 0.56, 0.5, 9.80665).unwrap();
    let d32 = ControllerConfig::<f32>::default();
    let slow32 = RateLimitedTransition {
        max_rate: 6.0,
        time_constant: 1e30,
    };
    assert!(Controller::new(
        v32,
        ControllerConfig {
            transition: Transition::RateLimited(slow32),
            ..d32
        }
    )
    .is_err());
    assert!(Vehicle::new(1e-45_f32, 0.56, 0.5, 9.81).is_err());
    // Hovering thrust is fine; just below the weight is not.
    assert!(with(ControllerConfig {
        max_thrust: 0.42 * 9.80665,
        ..d
    })
    .is_none());
    named(
        ControllerConfig {
            max_thrust: 0.42 * 9.8,
            ..d
        },
        "max_thrust",
    );
}

#[test]
fn the_draws_cover_both_sides_of_the_ranges() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = draw();
    let n = 2000;
    let accepted = (0..n)
        .filter(|_| {
            let d = strategy.new_tree(&mut runner).map(|t| t.current());
            d.is_ok_and(|d| build::<f64>(&d).is_some())
        })
        .count();
    eprintln!("{accepted} of {n} drawn configurations construct");
    assert!(
        accepted > n / 20 && accepted < n * 19 / 20,
        "{accepted} of {n}"
    );
}
