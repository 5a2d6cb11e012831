//! Property tests: for arbitrary finite inputs the controller returns finite commands within
//! the tilt limits, or a typed error — never a panic.

use bbmpc_core::{Controller, ControllerConfig, RateLimitedTransition, Transition, Vehicle};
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
            match ctrl.update(pi, v, t, vd, yaw) {
                Ok(cmd) => {
                    prop_assert!(cmd.pitch.is_finite() && cmd.roll.is_finite());
                    prop_assert!(cmd.thrust.is_finite() && cmd.eta.is_finite() && cmd.eta >= 0.0);
                    prop_assert!(cmd.pitch.abs() <= tilt + 1e-12);
                    prop_assert!(cmd.roll.abs() <= tilt + 1e-12);
                }
                Err(e) => {
                    // Typed, with a message naming what was wrong.
                    prop_assert!(!e.to_string().is_empty());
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
        let cmd = ctrl.update(p, v, [0.0, 0.0, 1.0], vd, yaw).unwrap();
        prop_assert!(cmd.pitch.abs() <= 0.6 + 1e-6 && cmd.roll.abs() <= 0.6 + 1e-6);
        prop_assert!(cmd.thrust.is_finite() && cmd.eta.is_finite());
    }
}
