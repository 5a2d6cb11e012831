//! The f32 controller (what firmware flies: single-precision trigonometry, √x, eˣ − 1 and
//! ln(1 + x) kernels, the predictions' series cut at f32's precision) against the f64 one in
//! closed loop: the same diagonal moves in a breeze, through a plant integrated in f64 here
//! (first-order rate-limited attitude per axis, linear drag, Eq. 3 and 5 at constant
//! altitude), compensated and adaptive. Both must stop on the target and fly the same flight.

use bbmpc_core::{
    Controller, ControllerConfig, EstimatorConfig, RateLimitedTransition, Real, Transition, Vehicle,
};

const DT: f64 = 1.0 / 512.0;
const G: f64 = 9.80665;
const TAU: f64 = 0.04;
const RATE: f64 = 6.0;

/// One tick of the plant's attitude loop on one axis.
fn track(angle: f64, cmd: f64) -> f64 {
    let step = (cmd - angle) * (1.0 - (-DT / TAU).exp());
    angle + step.clamp(-RATE * DT, RATE * DT)
}

struct Flight {
    /// First time within 5 cm of the target [s].
    arrival: f64,
    /// Largest distance past the target along the move [m].
    overshoot: f64,
    /// Distance to the target at the end [m].
    final_error: f64,
}

/// Flies from the origin to `target` (horizontal, at 1.5 m) for 4 s in a `wind` [m/s]; the
/// controller's inputs are rounded to f32 for both precisions, so only its arithmetic differs.
fn fly<T>(estimation: bool, target: [f64; 2], wind: [f64; 2]) -> Flight
where
    T: Real + From<f32>,
    f64: From<T>,
{
    let c = |x: f64| T::from(x as f32);
    let veh = Vehicle::new(c(0.42), c(0.56), c(30f64.to_radians()), c(G)).unwrap();
    let d = ControllerConfig::<T>::default();
    let config = ControllerConfig {
        transition: Transition::RateLimited(RateLimitedTransition {
            max_rate: c(RATE),
            time_constant: c(TAU),
        }),
        estimator: EstimatorConfig {
            enabled: estimation,
            ..d.estimator
        },
        ..d
    };
    let mut ctrl = Controller::new(veh, config).unwrap();
    let k = 0.56 / 0.42;
    let (mut p, mut v, mut att) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
    let len = target[0].hypot(target[1]);
    let dir = [target[0] / len, target[1] / len];
    let mut out = Flight {
        arrival: f64::NAN,
        overshoot: 0.0,
        final_error: 0.0,
    };
    for i in 0..(4.0 / DT) as usize {
        let pos = [c(p[0]), c(p[1]), c(1.5)];
        let vel = [c(v[0]), c(v[1]), c(0.0)];
        let goal = [c(target[0]), c(target[1]), c(1.5)];
        let cmd = if estimation {
            ctrl.update_with_attitude(pos, vel, [c(att[0]), c(att[1])], goal, c(0.0), c(0.0))
        } else {
            ctrl.update(pos, vel, goal, c(0.0), c(0.0))
        }
        .unwrap();
        att = [
            track(att[0], f64::from(cmd.pitch)),
            track(att[1], f64::from(cmd.roll)),
        ];
        let a = [
            G * att[0].tan() - k * (v[0] - wind[0]),
            G * att[1].tan() / att[0].cos() - k * (v[1] - wind[1]),
        ];
        for j in 0..2 {
            p[j] += v[j] * DT + 0.5 * a[j] * DT * DT;
            v[j] += a[j] * DT;
        }
        let error = (p[0] - target[0]).hypot(p[1] - target[1]);
        if out.arrival.is_nan() && error <= 0.05 {
            out.arrival = i as f64 * DT;
        }
        let along = p[0] * dir[0] + p[1] * dir[1];
        out.overshoot = out.overshoot.max(along - len);
        out.final_error = error;
    }
    out
}

#[test]
fn the_f32_controller_flies_the_f64_flight() {
    // The breeze only where the estimator learns it (the compensated hold has no integral).
    for estimation in [false, true] {
        let breeze = if estimation { 1.0 } else { 0.0 };
        for (target, wind) in [
            ([4.0, 2.5], [0.5, -0.3]),
            ([-3.0, 3.0], [0.0, 0.0]),
            ([1.5, -5.0], [-0.4, 0.6]),
            ([6.0, 0.4], [0.6, 0.0]),
        ] {
            let wind = [wind[0] * breeze, wind[1] * breeze];
            let single = fly::<f32>(estimation, target, wind);
            let double = fly::<f64>(estimation, target, wind);
            let what = format!("estimation {estimation}, target {target:?}, wind {wind:?}");
            assert!(
                double.final_error < 0.02 && double.overshoot < 0.05,
                "f64 {what}"
            );
            assert!(
                single.final_error < 0.02 && single.overshoot < 0.05,
                "f32 {what}"
            );
            // The commands differ by f32's rounding, so the flights by far less than a tick
            // or a millimetre.
            assert!(
                (single.arrival - double.arrival).abs() <= DT,
                "{what}: arrival f32 {} vs f64 {}",
                single.arrival,
                double.arrival
            );
            assert!(
                (single.overshoot - double.overshoot).abs() <= 1e-3
                    && (single.final_error - double.final_error).abs() <= 1e-3,
                "{what}: overshoot {} vs {}, final {} vs {}",
                single.overshoot,
                double.overshoot,
                single.final_error,
                double.final_error
            );
        }
    }
}
