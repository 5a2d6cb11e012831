//! The least overshoot any controller could fly from a state: the campaign's stop bound
//! (`bbmpc.experiments.campaign.rest_overshoot_bound` prepares it; `tests/oracle.py` keeps the
//! Python integration it replaced, and the test checks the two agree).
//!
//! The plant is the campaign's: a first-order rate-limited attitude loop per axis, linear drag,
//! a sinusoidal gust along one direction. The commands already sent keep acting for the
//! latency, then both axes command full tilt against the approach. That is the least
//! overshoot because each axis' attitude (and with it its acceleration, pitch's secant
//! included, Eq. 3–5) is monotone in its command, so full braking keeps the position along the
//! approach lowest at every instant.

/// The stop to bound: the state at the switch to the rest target, and the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct StopBound {
    /// Control period [s].
    pub dt: f64,
    /// Gravity [m/s²].
    pub g: f64,
    /// The plant's drag rate [1/s].
    pub drag_rate: f64,
    /// Per-tick lag of the attitude loop, 1 − e^(−Δ/τ).
    pub lag: f64,
    /// Per-tick rate bound of the attitude [rad] (infinite: none).
    pub max_step: f64,
    /// Unit direction of the approach (x, y).
    pub approach: [f64; 2],
    /// Position along the approach relative to the target [m] (negative: short of it).
    pub along: f64,
    /// Horizontal velocity [m/s].
    pub velocity: [f64; 2],
    /// Attitude (pitch, roll) [rad].
    pub attitude: [f64; 2],
    /// Full braking (pitch, roll) [rad].
    pub brake: [f64; 2],
    /// Commands (pitch, roll) still in the latency pipeline, oldest first (NaN: none, brake).
    pub queued: Vec<[f64; 2]>,
    /// Gust amplitude [m/s], frequency [Hz], direction (unit x, y) and phase [rad].
    pub gust: (f64, f64, [f64; 2], f64),
    /// Time of the state [s] (the gust's phase).
    pub time: f64,
    /// Integration bound [ticks].
    pub max_ticks: usize,
}

impl StopBound {
    /// The largest position along the approach past the target [m], at least 0, until the
    /// motion along the approach reverses (or `max_ticks`).
    pub fn overshoot(&self) -> f64 {
        let (amp, freq, dir, phase) = self.gust;
        let [ux, uy] = self.approach;
        let [mut pitch, mut roll] = self.attitude;
        let [mut vx, mut vy] = self.velocity;
        let mut x = self.along;
        let mut worst = x;
        let step = |angle: &mut f64, cmd: f64| {
            *angle += ((cmd - *angle) * self.lag).clamp(-self.max_step, self.max_step);
        };
        for j in 0..self.max_ticks {
            let cmd = match self.queued.get(j) {
                Some(c) if c.iter().all(|v| v.is_finite()) => *c,
                _ => self.brake,
            };
            step(&mut pitch, cmd[0]);
            step(&mut roll, cmd[1]);
            let (ax, ay) = (self.g * pitch.tan(), self.g * roll.tan() / pitch.cos());
            let t = self.time + j as f64 * self.dt;
            let gust = amp * (2.0 * core::f64::consts::PI * freq * t + phase).sin();
            vx += self.dt * (ax - self.drag_rate * (vx - gust * dir[0]));
            vy += self.dt * (ay - self.drag_rate * (vy - gust * dir[1]));
            x += self.dt * (vx * ux + vy * uy);
            worst = worst.max(x);
            if vx * ux + vy * uy < 0.0 {
                break;
            }
        }
        worst.max(0.0)
    }
}
