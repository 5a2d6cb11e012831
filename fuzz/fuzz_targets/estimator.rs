//! The online estimator under arbitrary measurements: a controller with estimation on (first-
//! or second-order attitude model) fed arbitrary velocities and positions. Its estimates must
//! stay finite and within their bounds (|d| ≤ 0.9·a_max, k within ×4 of the model's, hover
//! thrust positive, |attitude delay| ≤ its limit) whatever it is fed, measured attitudes
//! included, and a failed update must leave them unchanged.
#![no_main]
use bbmpc_core::{
    Controller, ControllerConfig, EstimatorConfig, RateLimitedTransition, SecondOrderTransition,
    Transition, Vehicle,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let mut next = || it.next().unwrap_or(0.0);
    let veh = Vehicle::new(0.42_f64, 0.56, 0.5, 9.80665).unwrap_or_else(|_| unreachable!());
    let transition = if next() > 0.0 {
        Transition::RateLimited(RateLimitedTransition { max_rate: 6.0, time_constant: 0.04 })
    } else {
        Transition::SecondOrder(SecondOrderTransition { natural_frequency: 12.5, damping: 0.65, max_rate: 7.0, delay: 0.01 })
    };
    let estimator = EstimatorConfig { enabled: true, ..EstimatorConfig::default() };
    let Ok(mut ctrl) = Controller::new(veh, ControllerConfig { transition, estimator, ..ControllerConfig::default() })
    else {
        return;
    };
    let a_max = veh.g * veh.max_pitch.tan();
    for _ in 0..64 {
        let before = ctrl.estimates();
        let p = [next(), next(), next()];
        let v = [next(), next(), next()];
        let attitude = [next(), next()];
        let ok = if next() > 0.0 {
            ctrl.update_with_attitude(p, v, attitude, [2.0, 0.0, 1.5], 0.0, 0.0).is_ok()
        } else {
            ctrl.update(p, v, [2.0, 0.0, 1.5], 0.0, 0.0).is_ok()
        };
        let e = ctrl.estimates().unwrap_or_else(|| unreachable!());
        if !ok {
            assert_eq!(Some(e), before, "a failed update changed the estimates");
            continue;
        }
        assert!(e.disturbance.iter().all(|d| d.is_finite() && d.abs() <= 0.9 * a_max + 1e-9), "{e:?}");
        let k0 = veh.drag_rate();
        assert!(e.drag_rate.is_finite() && e.drag_rate >= k0 / 4.0 - 1e-12 && e.drag_rate <= k0 * 4.0 + 1e-12, "{e:?}");
        assert!(e.hover_thrust.is_finite() && e.hover_thrust > 0.0, "{e:?}");
        let limit = EstimatorConfig::<f64>::default().delay_limit;
        assert!(e.attitude_delay.is_finite() && e.attitude_delay.abs() <= limit, "{e:?}");
    }
});
