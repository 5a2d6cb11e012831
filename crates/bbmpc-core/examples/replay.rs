//! Flies the forward-sideways maneuver under the instantaneous-attitude model, one
//! `Controller::update` per tick, in f64 and f32. Used to count instructions per update:
//!
//! ```sh
//! cargo build --release -p bbmpc-core --example replay
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/replay
//! callgrind_annotate --inclusive=yes cg.out | grep 'replay::tick_f'   # ÷ 1536 ticks each
//! ```
//!
//! `replay adaptive` flies the same move with the adaptive configuration of the firmware
//! check (`scripts/mcu.sh`): estimation on, the tilt coupled, the attitude fed back.
use bbmpc_core::{
    propagate, AxisState, Command, Controller, ControllerConfig, RateLimitedTransition, Real,
    Transition, Vehicle,
};

type Tick<T> = fn(&mut Controller<T>, [T; 3], [T; 3], [T; 3], [T; 2]) -> Command<T>;

fn fly<T: Real>(ticks: usize, tick: Tick<T>, adaptive: bool) -> T {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let veh =
        Vehicle::new(c(0.42), c(0.56), c(30f64.to_radians()), c(9.80665)).expect("valid vehicle");
    let transition = Transition::RateLimited(RateLimitedTransition {
        max_rate: c(6.0),
        time_constant: c(0.04),
    });
    let mut cfg = ControllerConfig {
        transition,
        coupled_tilt: adaptive,
        ..ControllerConfig::default()
    };
    cfg.estimator.enabled = adaptive;
    let mut ctrl = Controller::new(veh, cfg).expect("valid config");
    let (mut p, mut v) = ([c(-2.0), c(-2.0), c(1.5)], [T::zero(); 3]);
    let target = [c(2.0), c(1.0), c(1.5)];
    let k = veh.drag_rate();
    let mut attitude = [T::zero(); 2];
    for _ in 0..ticks {
        let cmd = tick(&mut ctrl, p, v, target, attitude);
        attitude = [cmd.pitch, cmd.roll];
        let acc = [
            veh.pitch_accel(cmd.pitch),
            veh.roll_accel(cmd.roll, cmd.pitch),
        ];
        for j in 0..2 {
            let s = propagate(AxisState::new(p[j], v[j]), acc[j], k, cfg.dt);
            p[j] = s.position;
            v[j] = s.velocity;
        }
    }
    p[0]
}

/// One f64 update, kept out of line so callgrind attributes its cost.
#[inline(never)]
fn tick_f64(
    ctrl: &mut Controller<f64>,
    p: [f64; 3],
    v: [f64; 3],
    t: [f64; 3],
    attitude: [f64; 2],
) -> Command<f64> {
    if ctrl.config().estimator.enabled {
        ctrl.update_with_attitude(p, v, attitude, t, 0.0, 0.0)
    } else {
        ctrl.update(p, v, t, 0.0, 0.0)
    }
    .expect("finite inputs")
}

/// One f32 update, kept out of line so callgrind attributes its cost.
#[inline(never)]
fn tick_f32(
    ctrl: &mut Controller<f32>,
    p: [f32; 3],
    v: [f32; 3],
    t: [f32; 3],
    attitude: [f32; 2],
) -> Command<f32> {
    if ctrl.config().estimator.enabled {
        ctrl.update_with_attitude(p, v, attitude, t, 0.0, 0.0)
    } else {
        ctrl.update(p, v, t, 0.0, 0.0)
    }
    .expect("finite inputs")
}

fn main() {
    let ticks = 3 * 512;
    let adaptive = std::env::args().nth(1).as_deref() == Some("adaptive");
    let a = fly::<f64>(ticks, tick_f64, adaptive);
    let b = fly::<f32>(ticks, tick_f32, adaptive);
    println!("{ticks} ticks each; final x: f64 {a:.4}, f32 {b:.4}");
}
