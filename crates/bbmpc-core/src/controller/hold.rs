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

/// Vertical acceleration demanded by the altitude hold [m/s²], updating its integral.
pub(crate) fn altitude_accel<T: Real>(
    cfg: &ControllerConfig<T>,
    st: &mut State<T>,
    g: T,
    ez: T,
    vz: T,
) -> T {
    let lim: T = c(ALTITUDE_INTEGRAL_LIMIT);
    if ez.abs() <= c(ALTITUDE_INTEGRAL_BAND) && vz.abs() <= c(ALTITUDE_INTEGRAL_MAX_CLIMB) {
        st.z_integral = (st.z_integral + ez * cfg.dt).clamp(-lim, lim);
    }
    let az = cfg.altitude_kp * ez - cfg.altitude_kd * vz + cfg.altitude_ki * st.z_integral;
    az.clamp(-g * c(MAX_DESCENT_FRACTION_OF_G), g)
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
