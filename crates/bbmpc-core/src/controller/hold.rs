//! The low-gain position hold after hand-over (paper §6.3) and the altitude hold.

use super::config::ControllerConfig;
use super::state::State;
use crate::axis::{AxisId, PerAxis};
use crate::{c, Real};

/// The altitude integral runs only within this distance of the altitude [m] ...
const ALTITUDE_INTEGRAL_BAND: f64 = 1.0;
/// ... and below this climb rate [m/s], so climbs do not wind it up but a 30 % mass error
/// is still trimmed out.
const ALTITUDE_INTEGRAL_MAX_CLIMB: f64 = 0.25;
/// Bound on |∫e_z| [m·s].
const ALTITUDE_INTEGRAL_LIMIT: f64 = 1.0;
/// Descents are commanded at no more than this fraction of g (thrust stays positive).
const MAX_DESCENT_FRACTION_OF_G: f64 = 0.8;

/// How the altitude hold flies this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Vertical<T> {
    /// The PD kp·e − kd·v and the integral (the default controller's hold).
    Pd,
    /// The PD and the trim in place of the integral, which keeps running (the default hold
    /// with a confident learnt hover error, once the position holds).
    Trimmed,
    /// The vertical planned with the move, the position holding: at most this acceleration
    /// [m/s²] besides the integral and the trim.
    Holding(T),
    /// The vertical planned with the move, during the move: at most its budgeted
    /// acceleration [m/s²] besides the trim; the integral waits.
    Moving(T),
}

/// Vertical acceleration demanded by the altitude hold [m/s²], updating its integral;
/// `trim` [m/s²] is fed forward (the learnt hover error, 0 for [`Vertical::Pd`]).
/// [`Vertical::Trimmed`] leaves the integral's term out: the trim is the whole hover error.
///
/// With a limit (the vertical planned with the move, see [`vertical_budget`]) the hold asks
/// for at most that besides its integral and trim: a climb rate r(e) that is p·e within
/// limit/p² of the altitude (p = kp/kd: there it is the PD) and, farther, the speed from
/// which the limit stops it there (√(2·limit·(|e| − limit/(2p²))), ArduPilot's
/// `sqrt_controller`), tracked as kd·(r − v): a large change of altitude is flown at the
/// budgeted acceleration instead of the PD's one of kp·e.
pub(crate) fn altitude_accel<T: Real>(
    cfg: &ControllerConfig<T>,
    st: &mut State<T>,
    g: T,
    ez: T,
    vz: T,
    mode: Vertical<T>,
    trim: T,
) -> T {
    let lim: T = c(ALTITUDE_INTEGRAL_LIMIT);
    if !matches!(mode, Vertical::Moving(_))
        && ez.abs() <= c(ALTITUDE_INTEGRAL_BAND)
        && vz.abs() <= c(ALTITUDE_INTEGRAL_MAX_CLIMB)
    {
        st.z_integral = (st.z_integral + ez * cfg.dt).clamp(-lim, lim);
    }
    let (kp, kd) = (cfg.altitude_kp, cfg.altitude_kd);
    let pd = match mode {
        Vertical::Holding(limit) | Vertical::Moving(limit)
            if kd > T::zero() && kp > T::zero() && limit > T::zero() =>
        {
            let p = kp / kd;
            let linear = limit / (p * p);
            let rate = if ez.abs() <= linear {
                p * ez
            } else {
                let two: T = c(2.0);
                ez.signum() * (two * limit * (ez.abs() - linear / two)).sqrt_native()
            };
            (kd * (rate - vz)).clamp(-limit, limit)
        }
        _ => kp * ez - kd * vz,
    };
    let integral = if mode == Vertical::Trimmed {
        T::zero()
    } else {
        cfg.altitude_ki * st.z_integral
    };
    let az = trim + pd + integral;
    az.clamp(-g * c(MAX_DESCENT_FRACTION_OF_G), g)
}

/// The vertical acceleration a move may spend on its altitude change [m/s²]: the least that
/// takes altitude error `ez` [m] at climb rate `vz` [m/s] to rest at the altitude in
/// `horizon` [s] (a double step of ±A: A = (2e − vT + √2·√(2e² − 2evT + v²T²))/T², v toward
/// the altitude), at most `cap`. The horizontal plans count only the lift left after it, so
/// the vertical's own deceleration never takes braking authority the plan relied on.
pub(crate) fn vertical_budget<T: Real>(ez: T, vz: T, horizon: T, cap: T) -> T {
    let e = ez.abs();
    let v = vz * ez.signum();
    let t = horizon.max(c(0.05));
    let two: T = c(2.0);
    let disc = (two * e * e - two * e * v * t + v * v * t * t).max(T::zero());
    let a = (two * e - v * t + two.sqrt_native() * disc.sqrt_native()) / (t * t);
    a.clamp(T::zero(), cap)
}

/// Horizontal acceleration of the hold PID per axis [m/s²], updating its integral; `d` is
/// the estimated disturbance (fed forward), `a_max` the full-tilt acceleration [m/s²].
///
/// `lag` τ [s] is the attitude loop's, as a first-order lag between the commanded and the
/// delivered acceleration. The hold's gains (kp, kd) are designed for a vehicle without it
/// (poles of s² + kd·s + kp); a lag inside the loop rings (Crazyflow, τ ≈ 0.1 s: ζ 1 → 0.47).
/// Feeding back the delivered acceleration too, `u = kp·e − (kd + τ·kp)·v − τ·kd·(a + d)`,
/// places the closed loop τs³ + (1 + τ·kd)s² + (kd + τ·kp)s + kp = τ(s² + kd·s + kp)(s + 1/τ):
/// the designed poles, and the lag's own.
pub(crate) fn hold_accel<T: Real>(
    cfg: &ControllerConfig<T>,
    st: &mut State<T>,
    e: &PerAxis<T>,
    v: &PerAxis<T>,
    d: &PerAxis<T>,
    a_max: T,
    lag: T,
) -> PerAxis<T> {
    let h = &cfg.hold;
    // No integral gain: nothing to bound (and nothing integrates into the command).
    let lim = if h.ki > T::zero() {
        h.authority * a_max / h.ki
    } else {
        T::zero()
    };
    PerAxis::from_fn(|axis: AxisId| {
        // Conditional integration: only near the target, so a large handover error cannot
        // wind the integrator up.
        if e[axis].abs() <= cfg.capture_radius {
            st.integral[axis] = (st.integral[axis] + e[axis] * cfg.dt).clamp(-lim, lim);
        }
        let delivered = st.lagged_accel[axis] + d[axis];
        h.kp * e[axis] - (h.kd + lag * h.kp) * v[axis] - lag * h.kd * delivered
            + h.ki * st.integral[axis]
            - d[axis]
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::config::HoldGains;

    /// The budget is the double step that just makes it: flown from (e, v) as +A then −A
    /// (switching where the velocity reaches the value it decelerates from), the vehicle
    /// is at rest on the altitude at the horizon, within the integration's resolution.
    #[test]
    fn the_vertical_budget_is_the_double_step_that_arrives_at_rest_on_time() {
        for (ez, vz, horizon) in [
            (0.4, 0.0, 1.2),
            (-0.35, 0.0, 1.0),
            (0.3, 0.4, 1.5),
            (0.3, -0.3, 1.5),
            (-0.2, 0.5, 0.9),
        ] {
            let a = vertical_budget::<f64>(ez, vz, horizon, 100.0);
            // Along the error: x from 0 to |e|, velocity toward it.
            let (target, mut x, mut v) = (ez.abs(), 0.0_f64, vz * ez.signum());
            // The switch of the double step: t1 = (T − v0/a)/2 from v0 + a·t1 − a·(T − t1) = 0.
            let t1 = (horizon - v / a) / 2.0;
            let n = 200_000;
            let dt = horizon / n as f64;
            for i in 0..n {
                let u = if (i as f64 + 0.5) * dt < t1 { a } else { -a };
                v += u * dt;
                x += v * dt;
            }
            assert!(
                (x - target).abs() < 1e-3,
                "{ez} {vz} {horizon}: at {x}, not {target}"
            );
            assert!(v.abs() < 1e-4, "{ez} {vz} {horizon}: still {v}");
        }
        // Nothing to do costs nothing; a hard one is held to the cap.
        assert_eq!(vertical_budget::<f64>(0.0, 0.0, 1.0, 3.0), 0.0);
        assert_eq!(vertical_budget::<f64>(2.0, 0.0, 0.5, 3.0), 3.0);
    }

    /// Holding, within the limit the hold is its PD; it never asks for more than the limit
    /// besides its integral, and far from the altitude a move climbs at the rate from which
    /// `limit` stops it there.
    #[test]
    fn the_altitude_hold_stays_within_its_vertical_limit() {
        let cfg = ControllerConfig::<f64> {
            altitude_kp: 12.0,
            altitude_kd: 7.0,
            altitude_ki: 0.0,
            ..ControllerConfig::default()
        };
        let mut st = State::<f64>::new();
        let g = 9.81;
        // Holding near the altitude: the PD, unchanged.
        let pd = altitude_accel(&cfg, &mut st, g, 0.01, 0.02, Vertical::Holding(2.0), 0.0);
        assert!((pd - (12.0 * 0.01 - 7.0 * 0.02)).abs() < 1e-12);
        for (ez, vz) in [(0.5, 0.0), (-0.5, 0.0), (0.3, -0.6), (2.0, 1.0)] {
            let a = altitude_accel(&cfg, &mut st, g, ez, vz, Vertical::Moving(1.0), 0.0);
            assert!(a.abs() <= 1.0 + 1e-12, "{ez} {vz}: {a}");
        }
        // On the square-root curve of the limit the hold neither speeds up nor brakes
        // harder; slower than the curve it climbs at the limit, faster it brakes at it.
        let (limit, ez) = (1.0_f64, 1.0_f64);
        let p = 12.0_f64 / 7.0;
        let linear = limit / (p * p);
        let rate = (2.0 * limit * (ez - linear / 2.0)).sqrt();
        let on = |st: &mut State<f64>, v: f64| {
            altitude_accel(&cfg, st, g, ez, v, Vertical::Moving(limit), 0.0)
        };
        assert!(on(&mut st, rate).abs() < 1e-9);
        assert_eq!(on(&mut st, 0.5 * rate), limit);
        assert_eq!(on(&mut st, 1.5 * rate), -limit);
        // The trim goes on top, and a move leaves the integral alone.
        let before = st.z_integral;
        let trimmed = altitude_accel(&cfg, &mut st, g, 0.01, 0.0, Vertical::Moving(1.0), 0.7);
        assert!((trimmed - (0.7 + 12.0 * 0.01)).abs() < 1e-12 && st.z_integral == before);
    }

    /// The hold taking over a stop on a double integrator whose acceleration lags the
    /// command by a first-order τ = 0.1 s, the hold told `lag` [s]. It takes over where the
    /// level-out hands over (see `LevelOut`): still braking at 5 m/s², at the speed the lag
    /// will still take off (a·τ) and the distance it will still cover (a·τ²) short of the
    /// target. The position [m] every tick for 2 s.
    fn take_over(lag: f64) -> [f64; 1024] {
        let (tau, brake) = (0.1, 5.0);
        let cfg = ControllerConfig::<f64> {
            hold: HoldGains {
                kp: 16.0,
                kd: 8.0,
                ki: 0.0,
                authority: 0.5,
            },
            ..ControllerConfig::default()
        };
        let mut st = State::<f64>::new();
        st.lagged_accel = PerAxis::new(-brake, 0.0);
        let (mut x, mut v, mut a, dt) = (-brake * tau * tau, brake * tau, -brake, cfg.dt);
        let mut path = [0.0; 1024];
        for p in path.iter_mut() {
            let e = PerAxis::new(-x, 0.0);
            let u = hold_accel(
                &cfg,
                &mut st,
                &e,
                &PerAxis::new(v, 0.0),
                &PerAxis::splat(0.0),
                5.0,
                lag,
            );
            // What the controller's commit does: the command through the lag it models.
            let w = if lag > 0.0 { dt / (lag + dt) } else { 1.0 };
            st.lagged_accel = PerAxis::new(st.lagged_accel.x + (u.x - st.lagged_accel.x) * w, 0.0);
            a += (u.x - a) * (1.0 - (-dt / tau).exp());
            v += a * dt;
            x += v * dt;
            *p = x;
        }
        path
    }

    #[test]
    fn the_lag_aware_hold_lets_a_stop_level_out_where_it_arrives() {
        let after =
            |path: &[f64], ticks: usize| path[ticks..].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let plain = take_over(0.0);
        let aware = take_over(0.1);
        // 0.3 s on the plain hold still brakes it back and rings 3.5 cm off the target; the
        // hold that knows the lag has it within 5 mm; a lag misjudged by 30 % lies between.
        let settling = 154;
        assert!(after(&plain, settling) > 0.02);
        assert!(after(&aware, settling) < 0.005);
        for lag in [0.07, 0.13] {
            assert!(
                after(&take_over(lag), settling) < after(&plain, settling),
                "{lag}"
            );
        }
    }
}
