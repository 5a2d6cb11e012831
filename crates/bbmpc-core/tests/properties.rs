//! Property tests: for arbitrary finite inputs inside the documented ranges the controller
//! returns finite commands within the tilt limits; outside them, exactly the error naming the
//! first offending field — never a panic.

use bbmpc_core::{
    propagate, AxisState, Controller, ControllerConfig, Error, RateLimitedTransition, Transition,
    Vehicle,
};
use proptest::prelude::*;

fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0f64,
        1 => -1e6..1e6f64,
        1 => prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
    ]
}

fn vec3() -> impl Strategy<Value = [f64; 3]> {
    [finite_f64(), finite_f64(), finite_f64()]
}

/// The documented input ranges of `Controller::update`: the field the controller must name
/// for these inputs, or `None` if they are all valid.
fn first_out_of_range(
    p: &[f64; 3],
    v: &[f64; 3],
    t: &[f64; 3],
    vd: f64,
    yaw: f64,
) -> Option<&'static str> {
    const P: [&str; 3] = ["position[0]", "position[1]", "position[2]"];
    const V: [&str; 3] = ["velocity[0]", "velocity[1]", "velocity[2]"];
    const G: [&str; 3] = ["target[0]", "target[1]", "target[2]"];
    for i in 0..3 {
        if p[i].abs() > 1e5 {
            return Some(P[i]);
        }
        if v[i].abs() > 1e3 {
            return Some(V[i]);
        }
        if t[i].abs() > 1e5 {
            return Some(G[i]);
        }
    }
    if !(0.0..=1e3).contains(&vd) {
        return Some("target_speed");
    }
    (yaw.abs() > 1e3).then_some("yaw")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn controller_is_total(
        p in vec3(), v in vec3(), t in vec3(), vd in finite_f64(), yaw in finite_f64(),
        tilt in 0.05..1.4f64, mass in 0.05..5.0f64, cd in 0.01..5.0f64, rate_limited in any::<bool>(),
        ticks in 1usize..6,
    ) {
        let veh = Vehicle::new(mass, cd, tilt, 9.81).unwrap();
        let transition = if rate_limited {
            Transition::RateLimited(RateLimitedTransition { max_rate: 6.0, time_constant: 0.04 })
        } else {
            Transition::None
        };
        let mut ctrl = Controller::new(veh, ControllerConfig { transition, ..ControllerConfig::default() }).unwrap();
        for i in 0..ticks {
            let pi = [p[0] + i as f64 * 0.01, p[1], p[2]];
            let before = ctrl.clone();
            match (ctrl.update(pi, v, t, vd, yaw), first_out_of_range(&pi, &v, &t, vd, yaw)) {
                (Ok(cmd), None) => {
                    prop_assert!(cmd.pitch.is_finite() && cmd.roll.is_finite());
                    prop_assert!(cmd.thrust.is_finite() && cmd.eta.is_finite() && cmd.eta >= 0.0);
                    prop_assert!(cmd.pitch.abs() <= tilt + 1e-12);
                    prop_assert!(cmd.roll.abs() <= tilt + 1e-12);
                }
                (Err(Error::OutOfRange { field, .. }), Some(expected)) => {
                    prop_assert_eq!(field, expected);
                    prop_assert_eq!(&ctrl, &before, "a rejected input changed the controller");
                }
                (got, expected) => {
                    prop_assert!(false, "got {:?}, expected an error naming {:?}", got, expected);
                }
            }
        }
    }

    #[test]
    fn controller_is_total_f32(
        p in [-30.0..30.0f32, -30.0..30.0f32, -5.0..5.0f32],
        v in [-6.0..6.0f32, -6.0..6.0f32, -2.0..2.0f32],
        vd in 0.0..3.0f32, yaw in -7.0..7.0f32,
    ) {
        let veh = Vehicle::new(0.42f32, 0.56, 0.6, 9.81).unwrap();
        let mut ctrl = Controller::new(veh, ControllerConfig::default()).unwrap();
        let cmd = ctrl.update(p, v, [0.0, 0.0, 1.0], vd, yaw);
        prop_assert!(cmd.is_ok(), "{:?}", cmd);
        let cmd = cmd.unwrap();
        prop_assert!(cmd.pitch.abs() <= 0.6 + 1e-6 && cmd.roll.abs() <= 0.6 + 1e-6);
        prop_assert!(cmd.thrust.is_finite() && cmd.eta.is_finite());
    }
}

/// Two controllers for `d`: with the estimator on and off.
fn with_and_without_estimation(
    veh: Vehicle<f64>,
    d: ControllerConfig<f64>,
) -> (Controller<f64>, Controller<f64>) {
    use bbmpc_core::EstimatorConfig;
    let adaptive = ControllerConfig {
        estimator: EstimatorConfig {
            enabled: true,
            ..d.estimator
        },
        ..d
    };
    (
        Controller::new(veh, adaptive).unwrap(),
        Controller::new(veh, d).unwrap(),
    )
}

#[test]
fn with_estimation_the_plan_counts_the_steady_lift_and_the_tilt_the_whole_force() {
    let veh = Vehicle::new(0.42_f64, 0.56, 0.5, 9.80665).unwrap();
    let (mut on, mut off) = with_and_without_estimation(veh, ControllerConfig::default());
    // Level: nothing to learn yet, lift 1 — the same plan either way.
    let level = |c: &mut Controller<f64>| c.update([0.0; 3], [0.0; 3], [3.0, 0.0, 0.0], 0.0, 0.0);
    let (a, b) = (level(&mut on).unwrap(), level(&mut off).unwrap());
    assert_eq!((a.pitch, a.eta), (b.pitch, b.eta));
    on.reset();
    off.reset();
    // A 2 m climb: the altitude hold commands its full +g, so the thrust doubles for the
    // moment — a transient of a fraction of the move, not a lift to plan the move with: the
    // same ETA as without estimation, and the same climbing force. With estimation the
    // tilt delivers the planned acceleration with that doubled vertical force, g·tanθmax
    // = 2g·tanθ, where the paper's controller flies full tilt and accelerates at twice it.
    let climb = |c: &mut Controller<f64>| c.update([0.0; 3], [0.0; 3], [3.0, 0.0, 2.0], 0.0, 0.0);
    let (a, b) = (climb(&mut on).unwrap(), climb(&mut off).unwrap());
    let half = (veh.max_pitch.tan() / 2.0).atan();
    assert!((a.pitch - half).abs() < 1e-9, "{} vs {}", a.pitch, half);
    assert_eq!(b.pitch, veh.max_pitch);
    assert!((a.eta - b.eta).abs() < 1e-9, "{} vs {}", a.eta, b.eta);
    // The same vertical force (the thrust is sized for the tilt flown): 2·m·g.
    let lift = |c: &bbmpc_core::Command<f64>| c.thrust * c.pitch.cos() * c.roll.cos();
    assert!(
        (lift(&a) - lift(&b)).abs() < 1e-6 * lift(&b),
        "{} vs {}",
        lift(&a),
        lift(&b)
    );
    assert!(lift(&a) > 1.9 * veh.mass * veh.g);
}

#[test]
fn a_climb_planned_with_the_vertical_counts_the_lift_its_braking_will_have() {
    let veh = Vehicle::new(0.42_f64, 0.56, 0.5, 9.80665).unwrap();
    let d = ControllerConfig {
        plan_vertical: true,
        ..ControllerConfig::default()
    };
    let (mut on, mut off) = with_and_without_estimation(veh, d);
    // Level: nothing to learn yet, lift 1 — the same plan either way, at full tilt.
    let level = |c: &mut Controller<f64>| c.update([0.0; 3], [0.0; 3], [3.0, 0.0, 0.0], 0.0, 0.0);
    let (a, b) = (level(&mut on).unwrap(), level(&mut off).unwrap());
    assert_eq!((a.pitch, a.eta), (b.pitch, b.eta));
    assert_eq!(a.pitch, veh.max_pitch);
    let level_eta = a.eta;
    on.reset();
    off.reset();
    // A 2 m climb over 3 m: the altitude hold spends its budget A (here the cap) on the
    // climb, and the plan counts only the lift left after it, g − A. The tilt delivers that
    // with the climbing thrust: (g + A)·tanθ = (g − A)·tan θ_max, so the braking, when the
    // climb decelerates at −A, still has what the plan counted.
    let climb = |c: &mut Controller<f64>| c.update([0.0; 3], [0.0; 3], [3.0, 0.0, 2.0], 0.0, 0.0);
    let (a, b) = (climb(&mut on).unwrap(), climb(&mut off).unwrap());
    assert!((a.pitch - b.pitch).abs() < 1e-12 && (a.eta - b.eta).abs() < 1e-9);
    assert!((a.thrust - b.thrust).abs() < 1e-9);
    let (forward, up) = (
        a.thrust / veh.mass * a.pitch.sin(),
        a.thrust / veh.mass * a.pitch.cos() - veh.g,
    );
    assert!(up > 0.25 * veh.g && up <= 0.3 * veh.g + 1e-9, "{up}");
    let counted = (veh.g - up) * veh.max_pitch.tan();
    assert!((forward - counted).abs() < 1e-9, "{forward} vs {counted}");
    assert!(a.pitch < veh.max_pitch && a.eta > level_eta);
}

#[test]
fn plan_climbs_plans_the_vertical_of_climbs_and_leaves_descents_to_the_altitude_hold() {
    let veh = Vehicle::new(0.42_f64, 0.56, 0.5, 9.80665).unwrap();
    let config = |plan_vertical, plan_climbs| ControllerConfig {
        plan_vertical,
        plan_climbs,
        ..ControllerConfig::default()
    };
    // Fly the same move for 300 ticks (0.6 s: into the braking) with a simple plant and
    // return every command.
    let fly = |cfg: ControllerConfig<f64>, target: [f64; 3]| {
        let mut ctrl = Controller::new(veh, cfg).unwrap();
        let (k, g, dt) = (veh.drag_rate(), veh.g, cfg.dt);
        let (mut p, mut v) = ([0.0, 0.0, 1.0], [0.0f64; 3]);
        let mut out = Vec::new();
        for _ in 0..300 {
            let c = ctrl.update(p, v, target, 0.0, 0.0).unwrap();
            let f = c.thrust / veh.mass;
            let acc = [
                f * c.pitch.sin() * c.roll.cos(),
                f * c.roll.sin(),
                f * c.pitch.cos() * c.roll.cos() - g,
            ];
            for i in 0..3 {
                let s = propagate(AxisState::new(p[i], v[i]), acc[i], k, dt);
                (p[i], v[i]) = (s.position, s.velocity);
            }
            out.push((c.pitch, c.roll, c.thrust, c.eta));
        }
        out
    };
    let climb = [3.0, 1.0, 1.6];
    let descent = [3.0, 1.0, 0.4];
    // A climb flies exactly as with the vertical planned for every move ...
    assert_eq!(
        fly(config(false, true), climb),
        fly(config(true, false), climb)
    );
    assert_ne!(
        fly(config(false, true), climb),
        fly(config(false, false), climb)
    );
    // ... and a descent (or a climb within 5 cm) exactly as with the altitude hold's PD.
    assert_eq!(
        fly(config(false, true), descent),
        fly(config(false, false), descent)
    );
    assert_ne!(
        fly(config(false, true), descent),
        fly(config(true, false), descent)
    );
    let small = [3.0, 1.0, 1.04];
    assert_eq!(
        fly(config(false, true), small),
        fly(config(false, false), small)
    );
}
