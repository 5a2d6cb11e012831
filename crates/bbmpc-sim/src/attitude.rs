//! The inner attitude loop's response, per angle (the laws of `bbmpc.attitude`).
//!
//! First order: `θ̇ = clamp((θ_cmd − θ)/τ, −r, r)` (τ = 0: no lag, r = 0: no rate limit),
//! advanced by the exact lag and then the rate limit. Second order (RotorPy- and
//! Crazyflie-like PD loops): `θ̈ = ωn²·(θ_cmd − θ) − 2ζωn·θ̇` with |θ̇| ≤ r, by
//! semi-implicit Euler (accurate for ωn·h ≪ 1).
//!
//! Coupled ([`Coupled`]): the tilt as one rotation, as an SO(3) or tilt-prioritised
//! quaternion attitude controller turns it. The thrust direction
//! `n = [cosφ·sinθ, sinφ, cosφ·cosθ]` turns toward the commanded one along their great circle;
//! the lag and the rate limit act on the angle between them (first order), or the tilt rate
//! vector obeys the second-order law with |ω| ≤ r. A flip of both axes at once therefore
//! takes as long as its whole rotation, and each axis gets only its share of the rate.

/// One first-order step of `h` [s] from `angle` toward `cmd` [rad].
pub fn track(angle: f64, cmd: f64, tau: f64, rate: f64, h: f64) -> f64 {
    FirstOrder::new(tau, rate, h).track(angle, cmd)
}

/// The first-order law over a fixed step, its constants computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrder {
    /// 1 − e^{−h/τ}, the fraction of the error closed in a step (None: no lag).
    lag: Option<f64>,
    /// r·h, the largest step (None: no rate limit).
    limit: Option<f64>,
}

impl FirstOrder {
    /// The law with time constant `tau` [s], rate limit `rate` [rad/s], step `h` [s].
    pub fn new(tau: f64, rate: f64, h: f64) -> Self {
        FirstOrder {
            lag: (tau > 0.0).then(|| -(-h / tau).exp_m1()),
            limit: (rate > 0.0).then_some(rate * h),
        }
    }

    /// One step from `angle` toward `cmd` [rad]: the lag exactly, then the rate limit.
    pub fn track(&self, angle: f64, cmd: f64) -> f64 {
        let err = cmd - angle;
        let mut step = match self.lag {
            Some(f) => err * f,
            None => err,
        };
        if let Some(lim) = self.limit {
            step = (-lim).max(lim.min(step));
        }
        angle + step
    }
}

/// One second-order step of `h` [s]: the new (angle, rate).
pub fn track_second_order(
    angle: f64,
    rate: f64,
    cmd: f64,
    natural_frequency: f64,
    damping: f64,
    max_rate: f64,
    h: f64,
) -> (f64, f64) {
    let acc = natural_frequency * natural_frequency * (cmd - angle)
        - 2.0 * damping * natural_frequency * rate;
    let mut rate = rate + h * acc;
    if max_rate > 0.0 {
        rate = (-max_rate).max(max_rate.min(rate));
    }
    (angle + h * rate, rate)
}

/// A unit vector [x, y, z].
type Vec3 = [f64; 3];

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// The thrust direction of heading-frame (pitch, roll).
pub fn thrust_direction(pitch: f64, roll: f64) -> Vec3 {
    let cr = roll.cos();
    [cr * pitch.sin(), roll.sin(), cr * pitch.cos()]
}

/// (pitch, roll) of a thrust direction (the inverse of [`thrust_direction`]).
pub fn tilt_of(n: Vec3) -> (f64, f64) {
    let k = 1.0 / norm(n);
    let [x, y, z] = scale(n, k);
    (x.atan2(z), y.clamp(-1.0, 1.0).asin())
}

/// `n` turned about the unit `axis` (perpendicular to it) by `angle` [rad].
fn turn(n: Vec3, axis: Vec3, angle: f64) -> Vec3 {
    let (s, c) = angle.sin_cos();
    let t = cross(axis, n);
    [
        n[0] * c + t[0] * s,
        n[1] * c + t[1] * s,
        n[2] * c + t[2] * s,
    ]
}

/// The rotation vector (unit axis × angle) that takes `from` to `to` along their great circle.
fn rotation_between(from: Vec3, to: Vec3) -> Vec3 {
    let axis = cross(from, to);
    let s = norm(axis);
    if s < 1e-15 {
        return [0.0; 3];
    }
    scale(axis, s.atan2(dot(from, to)) / s)
}

/// The coupled attitude loop over a fixed step: the laws of [`FirstOrder`] or
/// [`track_second_order`] on the rotation of the tilt vector instead of on each angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupled {
    first_order: FirstOrder,
    natural_frequency: f64,
    damping: f64,
    max_rate: f64,
    h: f64,
}

impl Coupled {
    /// First order with `tau` and `rate` unless `natural_frequency` > 0 (second order with
    /// `damping`, |ω| ≤ `rate`), step `h` [s].
    pub fn new(tau: f64, rate: f64, natural_frequency: f64, damping: f64, h: f64) -> Self {
        Coupled {
            first_order: FirstOrder::new(tau, rate, h),
            natural_frequency,
            damping,
            max_rate: rate,
            h,
        }
    }

    /// One step from (`pitch`, `roll`) with tilt rate vector `omega` [rad/s] (second order
    /// only) toward the command: the new (pitch, roll, omega).
    pub fn track(&self, pitch: f64, roll: f64, omega: Vec3, cmd: (f64, f64)) -> (f64, f64, Vec3) {
        let n = thrust_direction(pitch, roll);
        let rot = rotation_between(n, thrust_direction(cmd.0, cmd.1));
        let angle = norm(rot);
        if self.natural_frequency <= 0.0 {
            if angle == 0.0 {
                return (cmd.0, cmd.1, [0.0; 3]);
            }
            // The per-angle law on the rotation angle: its error shrinks toward zero.
            let step = angle - self.first_order.track(angle, 0.0);
            let (p, r) = tilt_of(turn(n, scale(rot, 1.0 / angle), step));
            return (p, r, [0.0; 3]);
        }
        let (wn, h) = (self.natural_frequency, self.h);
        let mut w = [0.0; 3];
        for i in 0..3 {
            w[i] = omega[i] + h * (wn * wn * rot[i] - 2.0 * self.damping * wn * omega[i]);
        }
        // A tilt rate turns n only: drop any part along it.
        w = {
            let along = dot(w, n);
            [
                w[0] - along * n[0],
                w[1] - along * n[1],
                w[2] - along * n[2],
            ]
        };
        let speed = norm(w);
        if self.max_rate > 0.0 && speed > self.max_rate {
            w = scale(w, self.max_rate / speed);
        }
        let speed = norm(w);
        if speed == 0.0 {
            return (pitch, roll, w);
        }
        let next = turn(n, scale(w, 1.0 / speed), speed * h);
        let (p, r) = tilt_of(next);
        (p, r, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coupled_first_order_turns_along_one_great_circle() {
        // A flip of both axes: (0.5, 0.3) -> (-0.5, -0.3), rate limit 6 rad/s, no lag. The
        // rotation is 2·acos-distance; both angles finish together, at the whole rotation's
        // time, and every intermediate direction lies on the great circle.
        let h = 1.0 / 2048.0;
        let law = Coupled::new(0.0, 6.0, 0.0, 0.7, h);
        let (from, to) = ((0.5, 0.3), (-0.5, -0.3));
        let (n0, n1) = (
            thrust_direction(from.0, from.1),
            thrust_direction(to.0, to.1),
        );
        let total = norm(rotation_between(n0, n1));
        let normal = cross(n0, n1);
        let (mut p, mut r, mut w) = (from.0, from.1, [0.0; 3]);
        let mut steps: usize = 0;
        while (p, r) != to && steps < 10_000 {
            (p, r, w) = law.track(p, r, w, to);
            assert!(dot(thrust_direction(p, r), normal).abs() < 1e-9);
            steps += 1;
        }
        let expect = (total / (6.0 * h)).ceil() as usize;
        assert!(steps.abs_diff(expect) <= 1, "{steps} vs {expect}");
        // Per axis, the pitch alone would have taken 1/6 s: the coupled flip is slower.
        assert!(steps as f64 * h > 1.0 / 6.0 + 0.01);
    }

    #[test]
    fn coupled_matches_per_axis_for_a_single_axis_flip() {
        let h = 1.0 / 2048.0;
        let law = Coupled::new(0.04, 6.0, 0.0, 0.7, h);
        let per_axis = FirstOrder::new(0.04, 6.0, h);
        let (mut p, mut r, mut w) = (0.5, 0.0, [0.0; 3]);
        let mut q = 0.5;
        for _ in 0..1000 {
            (p, r, w) = law.track(p, r, w, (-0.5, 0.0));
            q = per_axis.track(q, -0.5);
            assert!((p - q).abs() < 1e-9 && r.abs() < 1e-12, "{p} {q} {r}");
        }
    }

    #[test]
    fn coupled_second_order_settles_at_the_command() {
        let h = 1e-4;
        let law = Coupled::new(0.0, 0.0, 12.5, 0.65, h);
        let (mut p, mut r, mut w) = (0.0, 0.0, [0.0; 3]);
        for _ in 0..20_000 {
            (p, r, w) = law.track(p, r, w, (0.4, -0.2));
        }
        assert!((p - 0.4).abs() < 1e-6 && (r + 0.2).abs() < 1e-6, "{p} {r}");
        assert!(norm(w) < 1e-6);
    }

    #[test]
    fn first_order_converges_and_rate_limits() {
        let mut a = 0.0;
        for _ in 0..2048 {
            a = track(a, 0.5, 0.04, 6.0, 1.0 / 2048.0);
        }
        assert!((a - 0.5).abs() < 1e-9);
        // Rate-limited: one step moves at most r·h.
        assert!((track(0.0, 1.0, 0.0, 6.0, 0.01) - 0.06).abs() < 1e-15);
        // No lag, no limit: the command.
        assert_eq!(track(0.1, 0.3, 0.0, 0.0, 0.01), 0.3);
    }

    #[test]
    fn second_order_settles_at_the_command() {
        let (mut a, mut r) = (0.0, 0.0);
        for _ in 0..20_000 {
            (a, r) = track_second_order(a, r, 0.4, 12.5, 0.65, 0.0, 1e-4);
        }
        assert!((a - 0.4).abs() < 1e-6 && r.abs() < 1e-6);
    }
}
