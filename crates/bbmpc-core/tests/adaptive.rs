//! The adaptive controller learning what it flies: the attitude loop's delay from the measured
//! attitude (against a plant simulated here, independently of the core's attitude models), and
//! the modelled flip losses at the estimated drag rate.

use bbmpc_core::{
    AxisId, Controller, ControllerConfig, EstimatorConfig, RateLimitedTransition, Transition,
    Vehicle,
};

const DT: f64 = 1.0 / 512.0;

fn vehicle() -> Vehicle<f64> {
    Vehicle::new(0.42, 0.56, 30f64.to_radians(), 9.80665).unwrap()
}

/// One tick of a first-order, rate-limited attitude loop (the plant's, written out here).
fn track(angle: f64, cmd: f64, tau: f64, rate: f64) -> f64 {
    let step = (cmd - angle) * (1.0 - (-DT / tau).exp());
    angle + step.clamp(-rate * DT, rate * DT)
}

/// How much later than the model (6 rad/s, τ 0.04 s) a loop with `rate`, `tau` and `latency`
/// takes a step of `step` rad from rest, over the window the controller samples: until the
/// model is within 0.15 rad of the step and off its rate limit, plus the estimator's 0.1 s
/// settle time. ∫(θ_model − θ) dt / step over it.
fn windowed_delay(step: f64, rate: f64, tau: f64, latency: f64) -> f64 {
    let (mut model, mut plant, mut area) = (0.0f64, 0.0f64, 0.0);
    let late = (latency / DT).round() as usize;
    let mut settled_for = 0.0;
    for i in 0..1024 {
        let before = model;
        model = track(model, step, 0.04, 6.0);
        plant = track(plant, if i >= late { step } else { 0.0 }, tau, rate);
        area += (model - plant) * DT;
        let settled = (step - model).abs() <= 0.15 && (model - before).abs() < 0.9 * 6.0 * DT;
        settled_for = if settled { settled_for + DT } else { 0.0 };
        if settled_for >= 0.1 {
            break;
        }
    }
    area / step
}

/// Flies a 4 m move on the x axis of a plant whose attitude loop is `rate`, `tau`, `latency`,
/// feeding the controller the measured attitude; returns the learnt delay after `secs`.
fn learnt_delay(rate: f64, tau: f64, latency: f64, secs: f64) -> f64 {
    let veh = vehicle();
    let d = ControllerConfig::default();
    let config = ControllerConfig {
        transition: Transition::RateLimited(RateLimitedTransition {
            max_rate: 6.0,
            time_constant: 0.04,
        }),
        estimator: EstimatorConfig {
            enabled: true,
            ..d.estimator
        },
        ..d
    };
    let mut ctrl = Controller::new(veh, config).unwrap();
    let (k, g) = (veh.drag_rate(), veh.g);
    let (mut x, mut v, mut pitch) = (0.0f64, 0.0f64, 0.0f64);
    let late = (latency / DT).round() as usize;
    let mut sent = [0.0f64; 64];
    for i in 0..(secs / DT) as usize {
        let cmd = ctrl
            .update_with_attitude(
                [x, 0.0, 1.5],
                [v, 0.0, 0.0],
                [pitch, 0.0],
                [4.0, 0.0, 1.5],
                0.0,
                0.0,
            )
            .unwrap();
        sent[i % 64] = cmd.pitch;
        let acting = if i >= late {
            sent[(i - late) % 64]
        } else {
            0.0
        };
        pitch = track(pitch, acting, tau, rate);
        let a = g * pitch.tan() - k * v;
        x += DT * v + 0.5 * DT * DT * a;
        v += DT * a;
    }
    ctrl.estimates().unwrap().attitude_delay
}

#[test]
fn learns_a_slower_attitude_loop_and_its_latency_from_the_first_tilt() {
    // From the first tilt, within 0.4 s, to 1 ms of the delay over the window it samples.
    // (The window ends when the model has settled: a slower loop's last, slow approach is left
    // out, which the flips it is used for feel less.)
    let tilt = 30f64.to_radians();
    for (rate, tau, latency) in [
        (5.0, 0.05, 0.015),
        (8.0, 0.03, 0.0),
        (6.0, 0.06, 0.02),
        (6.0, 0.04, 0.02),
    ] {
        let truth = windowed_delay(tilt, rate, tau, latency);
        let got = learnt_delay(rate, tau, latency, 0.4);
        assert!(
            (got - truth).abs() < 0.001,
            "{rate} rad/s, τ {tau}, {latency} s: {got} vs {truth}"
        );
    }
    // The model's own loop: nothing to learn.
    assert!(learnt_delay(6.0, 0.04, 0.0, 0.4).abs() < 1e-3);
}

#[test]
fn without_a_measured_attitude_nothing_is_learnt() {
    let veh = vehicle();
    let d = ControllerConfig::default();
    let estimator = EstimatorConfig {
        enabled: true,
        ..d.estimator
    };
    let mut ctrl = Controller::new(veh, ControllerConfig { estimator, ..d }).unwrap();
    for _ in 0..256 {
        ctrl.update([0.0; 3], [0.0; 3], [4.0, 0.0, 0.0], 0.0, 0.0)
            .unwrap();
    }
    assert_eq!(ctrl.estimates().unwrap().attitude_delay, 0.0);
    // A measured attitude that cannot be one is refused and changes nothing.
    let before = ctrl.estimates();
    let bad = ctrl.update_with_attitude(
        [0.0; 3],
        [0.0; 3],
        [f64::NAN, 0.0],
        [4.0, 0.0, 0.0],
        0.0,
        0.0,
    );
    assert!(bad.is_err());
    assert_eq!(ctrl.estimates(), before);
}

#[test]
fn modelled_flip_losses_follow_the_drag_rate() {
    let veh = vehicle();
    let model = Transition::RateLimited(RateLimitedTransition {
        max_rate: 6.0,
        time_constant: 0.04,
    });
    let comp = model.compile(&veh);
    // At the vehicle's own drag rate the compiled losses stand.
    assert!(comp.for_axis_at(AxisId::X, veh.drag_rate()).is_none());
    // ... and within 10 % of it (the estimator's usual error).
    assert!(comp
        .for_axis_at(AxisId::X, 1.08 * veh.drag_rate())
        .is_none());
    // Beyond, the switch-speed terms are those of a vehicle with that drag, less the band.
    let k = 0.6 * veh.drag_rate();
    let at = comp.for_axis_at(AxisId::X, k).unwrap();
    let cd = (k + 0.1 * veh.drag_rate()) * veh.mass;
    let want = model.compile(&Vehicle::new(veh.mass, cd, veh.max_pitch, veh.g).unwrap());
    for (got, exp) in [
        (at.positive, want.for_axis(AxisId::X).positive),
        (at.negative, want.for_axis(AxisId::X).negative),
    ] {
        assert!((got.dx[1] - exp.dx[1]).abs() < 1e-12 && (got.dv[1] - exp.dv[1]).abs() < 1e-12);
        assert_eq!(got.dt, exp.dt);
    }
    // Measured losses are not a model's: they stay as measured.
    assert!(Transition::<f64>::None
        .compile(&veh)
        .for_axis_at(AxisId::X, 1.0)
        .is_none());
}
