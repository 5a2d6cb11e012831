//! The attitude loop laws that `bbmpc.identify` fits, driven by a recorded command: the
//! response of both angles, per sample. The least-squares fits evaluate them thousands of
//! times (a coupled identification ~2,300 times over a record of thousands of samples), which
//! in Python took 50 s; the arithmetic here is the Python reference's, operation for operation
//! (`tests/test_identification.py` checks the two agree).

/// Sub-steps per sample of the recorded time base.
const SUB_STEPS: usize = 4;

/// Bounds the rate (or step) vector `(a, b)` by `limit`: each component on its own, or
/// (`coupled`) its norm, as a loop that turns the tilt vector as one rotation does.
fn bound(a: f64, b: f64, limit: f64, coupled: bool) -> (f64, f64) {
    if coupled {
        let norm = a.hypot(b);
        if norm > limit {
            return (a * limit / norm, b * limit / norm);
        }
        (a, b)
    } else {
        (a.max(-limit).min(limit), b.max(-limit).min(limit))
    }
}

/// Drives a loop law over the record: at rest at `start`, then per sample the interval's
/// sub-step `h` and the command scaled by `gain` (sample i is driven by command i − 1) go to
/// `advance`, which moves the angles over that interval's [`SUB_STEPS`] sub-steps.
fn drive(
    time: &[f64],
    command: &[[f64; 2]],
    start: [f64; 2],
    gain: f64,
    mut advance: impl FnMut(f64, [f64; 2], &mut [f64; 2]),
) -> Vec<[f64; 2]> {
    if time.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(time.len());
    let mut angles = start;
    out.push(angles);
    for (w, cmd) in time.windows(2).zip(command) {
        let h = (w[1] - w[0]) / SUB_STEPS as f64;
        advance(h, [gain * cmd[0], gain * cmd[1]], &mut angles);
        out.push(angles);
    }
    out
}

/// The second-order loop `θ̈ = ωn²(G·θc − θ) − 2ζωn·θ̇`, rate bounded by `max_rate` (0: not)
/// on each angle or (`coupled`) on the norm: semi-implicit Euler over 4 sub-steps per sample,
/// at rest at `start`. `time` and `command` (pitch, roll per sample, already delayed) have the
/// same length; sample i is driven by command i − 1.
#[allow(clippy::too_many_arguments)] // the law's parameters, as the fit varies them
pub fn second_order(
    time: &[f64],
    command: &[[f64; 2]],
    start: [f64; 2],
    natural_frequency: f64,
    damping: f64,
    max_rate: f64,
    gain: f64,
    coupled: bool,
) -> Vec<[f64; 2]> {
    let (mut rt, mut rp) = (0.0_f64, 0.0_f64);
    let wn2 = natural_frequency * natural_frequency;
    let c = 2.0 * damping * natural_frequency;
    drive(time, command, start, gain, |h, [ct, cp], [th, ph]| {
        for _ in 0..SUB_STEPS {
            rt += h * (wn2 * (ct - *th) - c * rt);
            rp += h * (wn2 * (cp - *ph) - c * rp);
            if max_rate > 0.0 {
                (rt, rp) = bound(rt, rp, max_rate, coupled);
            }
            *th += h * rt;
            *ph += h * rp;
        }
    })
}

/// The first-order loop `θ̇ = (G·θc − θ)/τ` with its step bounded by `max_rate`·h on each angle
/// or (`coupled`) on the norm: the lag exact over 4 sub-steps per sample, from `start`.
/// Sample i is driven by command i − 1, as in [`second_order`].
pub fn first_order(
    time: &[f64],
    command: &[[f64; 2]],
    start: [f64; 2],
    time_constant: f64,
    max_rate: f64,
    gain: f64,
    coupled: bool,
) -> Vec<[f64; 2]> {
    drive(time, command, start, gain, |h, [ct, cp], [th, ph]| {
        let f = -(-h / time_constant).exp_m1();
        let lim = max_rate * h;
        for _ in 0..SUB_STEPS {
            let (dt, dp) = bound((ct - *th) * f, (cp - *ph) * f, lim, coupled);
            *th += dt;
            *ph += dp;
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_settles_on_the_command_times_the_gain() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 / 500.0).collect();
        let cmd = vec![[0.4, -0.2]; t.len()];
        for coupled in [false, true] {
            let so = second_order(&t, &cmd, [0.0; 2], 12.0, 0.8, 6.0, 0.9, coupled);
            let fo = first_order(&t, &cmd, [0.0; 2], 0.04, 6.0, 0.9, coupled);
            for out in [&so, &fo] {
                let last = out[out.len() - 1];
                assert!((last[0] - 0.36).abs() < 1e-6 && (last[1] + 0.18).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn the_coupled_bound_limits_the_norm_and_keeps_the_direction() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 / 500.0).collect();
        let cmd = vec![[0.5, 0.5]; t.len()];
        let out = first_order(&t, &cmd, [0.0; 2], 0.001, 2.0, 1.0, true);
        let step = out[1][0].hypot(out[1][1]) / (t[1] - t[0]);
        assert!((step - 2.0).abs() < 1e-9 && (out[1][0] - out[1][1]).abs() < 1e-15);
        let axis = first_order(&t, &cmd, [0.0; 2], 0.001, 2.0, 1.0, false);
        assert!((axis[1][0] / (t[1] - t[0]) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn empty_and_single_records_are_fine() {
        assert!(second_order(&[], &[], [0.0; 2], 10.0, 0.7, 0.0, 1.0, false).is_empty());
        assert_eq!(
            first_order(&[0.0], &[[1.0, 1.0]], [0.1, 0.2], 0.04, 0.0, 1.0, true),
            vec![[0.1, 0.2]]
        );
    }
}
