//! What a campaign row reads from a flight record, in one pass over it natively
//! (`bbmpc.experiments.campaign.fly`; the numpy expressions it replaced, ~1.3 ms a flight or a
//! fifth of the campaign, are kept in `tests/test_campaign.py` and agree with it).
//!
//! Distances are 3-D to the target unless named otherwise; "first within" and "settle" are
//! `bbmpc.metrics.first_within` and `bbmpc.metrics.settle_time`.

/// The record's parts a summary reads: N ticks, row-major N × 3 arrays.
#[derive(Debug, Clone, Copy)]
pub struct RecordView<'a> {
    /// Tick times [s] (N).
    pub time: &'a [f64],
    /// True position [m] (N × 3).
    pub position: &'a [f64],
    /// Commanded (pitch, roll, thrust) (N × 3).
    pub command: &'a [f64],
    /// Active waypoint index (N).
    pub waypoint: &'a [i64],
}

/// One flight's figures (NaN where a figure does not exist, e.g. never within the radius).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSummary {
    /// First time within `arrival_radius` of the target [s].
    pub arrival: f64,
    /// Largest distance over the last `window` seconds [m].
    pub last_window_max: f64,
    /// Distance at the last tick [m].
    pub final_error: f64,
    /// Largest |pitch| or |roll| command [rad].
    pub max_tilt: f64,
    /// Every command finite.
    pub finite: bool,
    /// How far past the target along start → target the vehicle went [m] (≥ 0; 0 for a
    /// move of zero length, which has no direction).
    pub overshoot: f64,
    /// First tick of the rest waypoint, if it became active.
    pub rest_tick: Option<usize>,
    /// From `rest_tick` on, how far past the target horizontally along the approach the
    /// vehicle went [m] (≥ 0; NaN if there is no approach direction or no rest tick).
    pub rest_overshoot: f64,
    /// First time from which the vehicle stays within `settle_radius` to the end [s].
    pub settle_time: f64,
}

/// What to summarise: the move and the radii.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SummarySpec {
    /// Start of the move [m].
    pub start: [f64; 3],
    /// Target [m].
    pub target: [f64; 3],
    /// Waypoint index of the rest target.
    pub rest_waypoint: i64,
    /// Radius of the arrival [m].
    pub arrival_radius: f64,
    /// Radius of the settle time [m].
    pub settle_radius: f64,
    /// Length of the final window [s].
    pub window: f64,
}

/// The summary of `rec` (None if it is empty or its arrays disagree in length).
pub fn summarise(rec: &RecordView<'_>, spec: &SummarySpec) -> Option<FlightSummary> {
    let n = rec.time.len();
    if n == 0
        || rec.position.len() != 3 * n
        || rec.command.len() != 3 * n
        || rec.waypoint.len() != n
    {
        return None;
    }
    let t = spec.target;
    let row = |a: &[f64], i: usize| [a[3 * i], a[3 * i + 1], a[3 * i + 2]];
    let distance = |i: usize| {
        let p = row(rec.position, i);
        let (dx, dy, dz) = (p[0] - t[0], p[1] - t[1], p[2] - t[2]);
        (dx * dx + dy * dy + dz * dz).sqrt()
    };
    // Along the move: (p − start)·u with u the unit start → target.
    let s = spec.start;
    let m = [t[0] - s[0], t[1] - s[1], t[2] - s[2]];
    let length = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    let u = m.map(|x| x / length);
    let since = rec.time[n - 1] - spec.window;
    let rest_tick = rec.waypoint.iter().position(|&w| w == spec.rest_waypoint);
    let mut out = FlightSummary {
        arrival: f64::NAN,
        last_window_max: f64::NEG_INFINITY,
        final_error: distance(n - 1),
        max_tilt: 0.0,
        finite: true,
        overshoot: 0.0,
        rest_tick,
        rest_overshoot: f64::NAN,
        settle_time: f64::NAN,
    };
    let mut along_max = f64::NEG_INFINITY;
    let mut last_outside = None;
    for i in 0..n {
        let d = distance(i);
        if out.arrival.is_nan() && d <= spec.arrival_radius {
            out.arrival = rec.time[i];
        }
        if rec.time[i] >= since {
            out.last_window_max = out.last_window_max.max(d);
        }
        if d > spec.settle_radius {
            last_outside = Some(i);
        }
        let c = row(rec.command, i);
        out.finite &= c.iter().all(|x| x.is_finite());
        out.max_tilt = out.max_tilt.max(c[0].abs()).max(c[1].abs());
        let p = row(rec.position, i);
        let along = (p[0] - s[0]) * u[0] + (p[1] - s[1]) * u[1] + (p[2] - s[2]) * u[2];
        along_max = along_max.max(along);
    }
    out.overshoot = (along_max - length).max(0.0);
    out.settle_time = match last_outside {
        None => rec.time[0],
        Some(i) if i + 1 < n => rec.time[i + 1],
        Some(_) => f64::NAN,
    };
    if let Some(i0) = rest_tick {
        let p0 = row(rec.position, i0);
        let a = [t[0] - p0[0], t[1] - p0[1]];
        let norm = (a[0] * a[0] + a[1] * a[1]).sqrt();
        if norm > 1e-9 {
            let a = [a[0] / norm, a[1] / norm];
            let past = (i0..n).map(|i| {
                let p = row(rec.position, i);
                (p[0] - t[0]) * a[0] + (p[1] - t[1]) * a[1]
            });
            out.rest_overshoot = past.fold(f64::NEG_INFINITY, f64::max).max(0.0);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_past_the_target_and_back() {
        // 1 m along x in 0.1 s ticks: 0, 0.5, 0.98, 1.1, 1.02, 1.0, 1.0.
        let xs = [0.0, 0.5, 0.98, 1.1, 1.02, 1.0, 1.0];
        let time: Vec<f64> = (0..xs.len()).map(|i| i as f64 * 0.1).collect();
        let position: Vec<f64> = xs.iter().flat_map(|&x| [x, 0.0, 2.0]).collect();
        let mut command = vec![0.1; 3 * xs.len()];
        command[4] = -0.4;
        let waypoint = [0, 0, 0, 1, 1, 1, 1];
        let rec = RecordView {
            time: &time,
            position: &position,
            command: &command,
            waypoint: &waypoint,
        };
        let spec = SummarySpec {
            start: [0.0, 0.0, 2.0],
            target: [1.0, 0.0, 2.0],
            rest_waypoint: 1,
            arrival_radius: 0.15,
            settle_radius: 0.05,
            window: 0.25,
        };
        let s = summarise(&rec, &spec).unwrap();
        assert_eq!(s.arrival, time[2]);
        assert_eq!(s.settle_time, time[4], "1.1 is the last outside 5 cm");
        assert!((s.overshoot - 0.1).abs() < 1e-12);
        assert_eq!(s.rest_tick, Some(3));
        // From tick 3 (at 1.1, already past: the approach points back to −x) the farthest
        // past along it is 0 at tick 5.
        assert!(s.rest_overshoot.abs() < 1e-12, "{}", s.rest_overshoot);
        assert!((s.last_window_max - 0.02).abs() < 1e-12, "ticks 4-6");
        assert_eq!(s.final_error, 0.0);
        assert_eq!(s.max_tilt, 0.4);
        assert!(s.finite);
        let short = RecordView {
            waypoint: &waypoint[..3],
            ..rec
        };
        assert!(summarise(&short, &spec).is_none());
    }
}
