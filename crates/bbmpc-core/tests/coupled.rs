//! The tilt as one rotation: the shared-flip losses against an independent integration of a
//! coupled attitude loop, the synchronised non-critical profile, and diagonal moves flown on
//! a coupled loop written out here (not the core's models).

use bbmpc_core::{
    propagate, synchronised_profile, time_to_speed, AxisId, AxisModel, AxisProblem, AxisState,
    Controller, ControllerConfig, Phase, RateLimitedTransition, Transition, Vehicle,
};

const G: f64 = 9.80665;

fn vehicle() -> Vehicle<f64> {
    Vehicle::new(0.42, 0.56, 30f64.to_radians(), G).unwrap()
}

/// A first-order loop with time constant `tau` whose rate limit `rate` bounds the norm of the
/// (pitch, roll) rate: one explicit-Euler step of `h` toward `cmd`.
fn coupled_step(a: [f64; 2], cmd: [f64; 2], tau: f64, rate: f64, h: f64) -> [f64; 2] {
    let e = [cmd[0] - a[0], cmd[1] - a[1]];
    let mut w = [e[0] / tau, e[1] / tau];
    let n = (w[0] * w[0] + w[1] * w[1]).sqrt();
    if n > rate {
        w = [w[0] * rate / n, w[1] * rate / n];
    }
    [a[0] + h * w[0], a[1] + h * w[1]]
}

#[test]
fn shared_flip_losses_match_an_integrated_coupled_loop() {
    // The pitch flips +30° → −30° while the roll flips +20° → −14° (Δ 34°): under a loop that
    // bounds the whole rotation, the pitch moves at its share of the rate. Integrate the
    // critical axis' ẍ = g·tanθ − k·ẋ over the flip with a fine explicit step and compare with
    // the losses the controller plans with.
    let veh = vehicle();
    let (tau, rate) = (0.04, 6.0);
    let transition = Transition::RateLimited(RateLimitedTransition {
        max_rate: rate,
        time_constant: tau,
    });
    let comp = transition.compile(&veh);
    let (th, phi1, phi2) = (veh.max_pitch, 20f64.to_radians(), -14f64.to_radians());
    let own = 2.0 * th;
    let other = phi1 - phi2;
    let share = own / (own * own + other * other).sqrt();
    let k = veh.drag_rate();
    let (losses, duration) = comp.for_shared_flip(AxisId::X, k, share).unwrap();
    // The ramp at the shared rate, then five time constants of lag.
    let r = share * rate;
    let exact = (own - r * tau) / r + 5.0 * tau;
    assert!((duration - exact).abs() < 1e-3, "{duration} vs {exact}");
    for v0 in [0.0, 2.0, 4.0] {
        let h = duration / 400_000.0;
        let (mut a, mut x, mut v) = ([th, phi1], 0.0, v0);
        for _ in 0..400_000 {
            let acc = G * a[0].tan() - k * v;
            x += h * v;
            v += h * acc;
            a = coupled_step(a, [-th, phi2], tau, rate, h);
        }
        // Interpolated between compiled shares: within 1 mm and 1 mm/s.
        let got = losses.positive.at(v0);
        assert!((got.dt - duration).abs() < 1e-12);
        assert!((got.dx - x).abs() < 1e-3, "v0 {v0}: dx {} vs {x}", got.dx);
        assert!(
            (got.dv - (v - v0)).abs() < 1e-3,
            "v0 {v0}: dv {} vs {}",
            got.dv,
            v - v0
        );
    }
    // Slower than the pitch alone, which the per-axis losses describe.
    let alone = comp.for_axis(AxisId::X).positive.at(3.0);
    assert!(losses.positive.at(3.0).dt > alone.dt + 0.01);
    // Nothing to share: the same losses as per axis (None), and no rate limit: None.
    assert!(comp.for_shared_flip(AxisId::X, k, 1.0).is_none());
    let lag_only = Transition::RateLimited(RateLimitedTransition {
        max_rate: 0.0,
        time_constant: tau,
    })
    .compile(&veh);
    assert!(lag_only.for_shared_flip(AxisId::X, k, 0.7).is_none());
}

#[test]
fn synchronised_profile_from_rest_is_the_straight_line() {
    // From rest, with the critical axis' switch and ETA, the other axis' two commands are the
    // critical ±a scaled by the ratio of the errors: the move is a straight line.
    let model = AxisModel::new(5.66_f64, 1.33);
    let (ts, a) = (1.05_f64, 5.66_f64);
    // The critical axis: +a until the switch, then −a until it stops.
    let s1 = propagate(AxisState::new(0.0, 0.0), a, 1.33, ts);
    let eta = ts + time_to_speed(s1.velocity, 0.0, -a, 1.33).unwrap();
    let crit = propagate(s1, -a, 1.33, eta - ts);
    assert!(crit.velocity.abs() < 1e-9);
    let ratio = 0.4;
    let p = synchronised_profile(
        &AxisProblem::new(ratio * crit.position, 0.0, 0.0),
        ts,
        eta,
        &model,
    )
    .unwrap()
    .unwrap();
    assert!((p.first - ratio * a).abs() < 1e-6, "{p:?}");
    assert!((p.second + ratio * a).abs() < 1e-6, "{p:?}");
    assert!(!p.saturated);
    // At the switch or at the arrival the system is singular: no profile.
    let none = synchronised_profile(&AxisProblem::new(1.0, 0.0, 0.0), 0.0, eta, &model).unwrap();
    assert!(none.is_none());
    let bad = synchronised_profile(&AxisProblem::new(1.0, 0.0, 0.0), f64::NAN, eta, &model);
    assert!(bad.is_err());
}

/// Flies `ctrl` from the origin to `target` on Eq. 3–5 with the coupled first-order loop
/// above (6 rad/s, 0.04 s) at 2048 Hz physics; the largest distance beyond the target along
/// the move, and the final distance.
fn fly_coupled(ctrl: &mut Controller<f64>, target: [f64; 2]) -> (f64, f64) {
    let veh = *ctrl.vehicle();
    let k = veh.drag_rate();
    let (mut p, mut v, mut att) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let len = (target[0] * target[0] + target[1] * target[1]).sqrt();
    let u = [target[0] / len, target[1] / len];
    let mut beyond: f64 = 0.0;
    let h = 1.0 / 2048.0;
    for _ in 0..(6 * 512) {
        let cmd = ctrl
            .update_with_attitude(
                [p[0], p[1], 1.5],
                [v[0], v[1], 0.0],
                att,
                [target[0], target[1], 1.5],
                0.0,
                0.0,
            )
            .unwrap();
        for _ in 0..4 {
            att = coupled_step(att, [cmd.pitch, cmd.roll], 0.04, 6.0, h);
            let acc = [veh.pitch_accel(att[0]), veh.roll_accel(att[1], att[0])];
            for j in 0..2 {
                let s = propagate(AxisState::new(p[j], v[j]), acc[j], k, h);
                p[j] = s.position;
                v[j] = s.velocity;
            }
        }
        beyond = beyond.max(p[0] * u[0] + p[1] * u[1] - len);
    }
    let e = ((target[0] - p[0]).powi(2) + (target[1] - p[1]).powi(2)).sqrt();
    (beyond, e)
}

fn controller(coupled: bool) -> Controller<f64> {
    let config = ControllerConfig {
        transition: Transition::RateLimited(RateLimitedTransition {
            max_rate: 6.0,
            time_constant: 0.04,
        }),
        coupled_tilt: coupled,
        ..ControllerConfig::default()
    };
    Controller::new(vehicle(), config).unwrap()
}

#[test]
fn diagonal_moves_on_a_coupled_loop_stop_within_5_cm() {
    let mut worst_per_axis_model: f64 = 0.0;
    for (deg, d) in [
        (33.0_f64, 5.0),
        (137.0, 3.5),
        (226.5, 1.63),
        (300.0, 6.5),
        (61.0, 2.2),
    ] {
        let t = [d * deg.to_radians().cos(), d * deg.to_radians().sin()];
        let mut ctrl = controller(true);
        let (beyond, e) = fly_coupled(&mut ctrl, t);
        assert!(
            beyond < 0.05 && e < 0.05,
            "{deg}° {d} m: beyond {beyond}, final {e}"
        );
        assert_eq!(ctrl.phase(), Phase::Hold);
        let (b, _) = fly_coupled(&mut controller(false), t);
        worst_per_axis_model = worst_per_axis_model.max(b);
    }
    // The per-axis model under-predicts the shared flip somewhere in this set.
    assert!(worst_per_axis_model > 0.01, "{worst_per_axis_model}");
}

#[test]
fn bad_input_leaves_a_coupled_controller_unchanged() {
    let mut ctrl = controller(true);
    for _ in 0..200 {
        ctrl.update([0.0, 0.0, 1.5], [0.5, 0.4, 0.0], [3.0, 2.0, 1.5], 0.0, 0.0)
            .unwrap();
    }
    let before = ctrl.clone();
    assert!(ctrl
        .update_with_attitude(
            [0.0, 0.0, 1.5],
            [0.5, 0.4, 0.0],
            [f64::NAN, 0.0],
            [3.0, 2.0, 1.5],
            0.0,
            0.0
        )
        .is_err());
    assert!(ctrl
        .update(
            [0.0, f64::INFINITY, 1.5],
            [0.5, 0.4, 0.0],
            [3.0, 2.0, 1.5],
            0.0,
            0.0
        )
        .is_err());
    assert_eq!(ctrl, before);
}
