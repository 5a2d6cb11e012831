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
pub(crate) fn hold_accel<T: Real>(
    cfg: &ControllerConfig<T>,
    st: &mut State<T>,
    e: &PerAxis<T>,
    v: &PerAxis<T>,
    d: &PerAxis<T>,
    a_max: T,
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
        h.kp * e[axis] - h.kd * v[axis] + h.ki * st.integral[axis] - d[axis]
    })
}
