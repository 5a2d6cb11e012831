//! Flies the forward-sideways maneuver under the instantaneous-attitude model, one
//! `Controller::update` per tick, in f64 and f32. Used to count instructions per update:
//!
//! ```sh
//! cargo build --release -p bbmpc-core --example replay
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/replay
//! callgrind_annotate --inclusive=yes cg.out | grep 'replay::tick_f'   # ÷ 1536 ticks each
//! ```
use bbmpc_core::{
    propagate, AxisState, Command, Controller, ControllerConfig, RateLimitedTransition, Real,
    Transition, Vehicle,
};

type Tick<T> = fn(&mut Controller<T>, [T; 3], [T; 3], [T; 3]) -> Command<T>;

fn fly<T: Real>(ticks: usize, tick: Tick<T>) -> T {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let veh =
        Vehicle::new(c(0.42), c(0.56), c(30f64.to_radians()), c(9.80665)).expect("valid vehicle");
    let transition = Transition::RateLimited(RateLimitedTransition {
        max_rate: c(6.0),
        time_constant: c(0.04),
    });
    let cfg = ControllerConfig {
        transition,
        ..ControllerConfig::default()
    };
    let mut ctrl = Controller::new(veh, cfg).expect("valid config");
    let (mut p, mut v) = ([c(-2.0), c(-2.0), c(1.5)], [T::zero(); 3]);
    let target = [c(2.0), c(1.0), c(1.5)];
    let k = veh.drag_rate();
    for _ in 0..ticks {
        let cmd = tick(&mut ctrl, p, v, target);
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
fn tick_f64(ctrl: &mut Controller<f64>, p: [f64; 3], v: [f64; 3], t: [f64; 3]) -> Command<f64> {
    ctrl.update(p, v, t, 0.0, 0.0).expect("finite inputs")
}

/// One f32 update, kept out of line so callgrind attributes its cost.
#[inline(never)]
fn tick_f32(ctrl: &mut Controller<f32>, p: [f32; 3], v: [f32; 3], t: [f32; 3]) -> Command<f32> {
    ctrl.update(p, v, t, 0.0, 0.0).expect("finite inputs")
}

fn main() {
    let ticks = 3 * 512;
    let a = fly::<f64>(ticks, tick_f64);
    let b = fly::<f32>(ticks, tick_f32);
    println!("{ticks} ticks each; final x: f64 {a:.4}, f32 {b:.4}");
}
