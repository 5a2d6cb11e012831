//! The gate runner in the native flight loop: flies a controller through a track's gates
//! (`bbmpc.race.GateRunner` is its Python face and its reference: the same decisions, tick for
//! tick), so races and their PID tuning need no Python per tick.
//!
//! Each tick the runner first moves past the current gate if the measured path crossed the
//! gate's plane in its passing direction within `crossing_window` radii of its centre since
//! the last tick (or, with a switch distance, came that close to the centre), then aims at
//! the gate's aim point with the look-ahead's passing speed (the core's
//! [`bbmpc_core::Controller::passing_speed`] over this gate and the next) or a fixed speed.
//! After the last gate of the sequence it stops at the run-out point.

use crate::flight::{Output, PositionController};
use crate::pid::Pid;
use crate::SimError;

/// One gate: a disc of `radius` [m] at `position`, passed along `normal` (unit), aimed at
/// `aim` (the centre, or a racing line's point within the disc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaceGate {
    /// Centre [m].
    pub position: [f64; 3],
    /// Passing direction (unit).
    pub normal: [f64; 3],
    /// Radius [m].
    pub radius: f64,
    /// Where the runner aims in this gate [m].
    pub aim: [f64; 3],
}

/// The desired speed at each gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GateSpeed {
    /// The look-ahead: the passing speed that minimises this leg's and the next one's
    /// bang-bang time, assuming `next_speed` [m/s] at the gate after next, passing within
    /// (1 − `inside`) of the smaller radius of the two gates.
    Lookahead {
        /// [m/s]
        next_speed: f64,
        /// Share of the radius the aim points lie inside the centre, in [0, 0.9].
        inside: f64,
    },
    /// The same desired speed at every gate [m/s].
    Fixed(f64),
}

/// What a runner needs of its controller beyond flying: the look-ahead's choice.
pub trait RaceController: PositionController {
    /// The look-ahead passing speed [m/s] at `gate` toward `next_gate` (see
    /// [`bbmpc_core::Controller::passing_speed`]).
    #[allow(clippy::too_many_arguments)]
    fn passing_speed(
        &self,
        position: [f64; 3],
        velocity: [f64; 3],
        gate: [f64; 3],
        next_gate: [f64; 3],
        next_speed: f64,
        radius: f64,
        yaw: f64,
        previous: Option<f64>,
    ) -> Result<f64, SimError>;

    /// Where turning toward `next_gate` now would cross `gate`'s plane [m from its centre],
    /// None if the predicted path does not cross it (see
    /// [`bbmpc_core::Controller::turn_crossing`]).
    #[allow(clippy::too_many_arguments)]
    fn turn_crossing(
        &self,
        position: [f64; 3],
        velocity: [f64; 3],
        gate: [f64; 3],
        normal: [f64; 3],
        next_gate: [f64; 3],
        next_speed: f64,
        yaw: f64,
    ) -> Result<Option<f64>, SimError>;
}

impl RaceController for bbmpc_core::Controller<f64> {
    fn passing_speed(
        &self,
        position: [f64; 3],
        velocity: [f64; 3],
        gate: [f64; 3],
        next_gate: [f64; 3],
        next_speed: f64,
        radius: f64,
        yaw: f64,
        previous: Option<f64>,
    ) -> Result<f64, SimError> {
        bbmpc_core::Controller::passing_speed(
            self, position, velocity, gate, next_gate, next_speed, radius, yaw, previous,
        )
        .map(|p| p.speed)
        .map_err(SimError::Controller)
    }

    fn turn_crossing(
        &self,
        position: [f64; 3],
        velocity: [f64; 3],
        gate: [f64; 3],
        normal: [f64; 3],
        next_gate: [f64; 3],
        next_speed: f64,
        yaw: f64,
    ) -> Result<Option<f64>, SimError> {
        bbmpc_core::Controller::turn_crossing(
            self, position, velocity, gate, normal, next_gate, next_speed, yaw,
        )
        .map_err(SimError::Controller)
    }
}

impl RaceController for Pid {
    fn passing_speed(
        &self,
        _: [f64; 3],
        _: [f64; 3],
        _: [f64; 3],
        _: [f64; 3],
        _: f64,
        _: f64,
        _: f64,
        _: Option<f64>,
    ) -> Result<f64, SimError> {
        Err(SimError::Config(
            "the look-ahead needs a bang-bang controller (the PID has no passing speed)".into(),
        ))
    }

    fn turn_crossing(
        &self,
        _: [f64; 3],
        _: [f64; 3],
        _: [f64; 3],
        _: [f64; 3],
        _: [f64; 3],
        _: f64,
        _: f64,
    ) -> Result<Option<f64>, SimError> {
        Err(SimError::Config(
            "the early-turn check needs a bang-bang controller (the PID has no model)".into(),
        ))
    }
}

/// A race: the gates, the order they are flown in and how.
#[derive(Debug, Clone, PartialEq)]
pub struct RaceSpec {
    /// The track's gates.
    pub gates: Vec<RaceGate>,
    /// Indices into `gates`, in flying order (laps included).
    pub sequence: Vec<usize>,
    /// Where to stop after the last gate [m].
    pub run_out: [f64; 3],
    /// The desired speed at the gates.
    pub speed: GateSpeed,
    /// Also move on within this distance of a gate's centre [m] (the paper's 0.7 m rule).
    pub switch_distance: Option<f64>,
    /// With the look-ahead and a switch distance: move on early only when the controller's
    /// model of the early turn crosses the gate within this share of its radius (0, 1].
    pub turn_share: Option<f64>,
    /// A plane crossing farther than this many radii from the centre is not the gate's.
    pub crossing_window: f64,
}

impl RaceSpec {
    /// Checks the spec: every gate finite with a unit normal and a positive radius, the
    /// sequence within the gates, the speeds and distances in range.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: &str| Err(SimError::Config(m.into()));
        if self.gates.is_empty() || self.sequence.is_empty() {
            return bad("a race needs at least one gate and a non-empty sequence");
        }
        for g in &self.gates {
            let finite = g
                .position
                .iter()
                .chain(&g.normal)
                .chain(&g.aim)
                .all(|x| x.is_finite());
            let norm = g.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !finite || (norm - 1.0).abs() > 1e-6 || !(g.radius > 0.0 && g.radius < 100.0) {
                return bad("gate: finite position and aim, unit normal, 0 < radius < 100 m");
            }
        }
        if self.sequence.iter().any(|&i| i >= self.gates.len()) {
            return bad("sequence: gate index out of range");
        }
        if !self.run_out.iter().all(|x| x.is_finite()) {
            return bad("run_out must be finite");
        }
        match self.speed {
            GateSpeed::Lookahead { next_speed, inside } => {
                if !((0.0..100.0).contains(&next_speed) && (0.0..=0.9).contains(&inside)) {
                    return bad("look-ahead: 0 <= next_speed < 100 m/s, 0 <= inside <= 0.9");
                }
            }
            GateSpeed::Fixed(s) => {
                if !(0.0..100.0).contains(&s) {
                    return bad("speed must be in [0, 100) m/s");
                }
            }
        }
        if let Some(d) = self.switch_distance {
            if !(d > 0.0 && d < 100.0) {
                return bad("switch_distance must be in (0, 100) m");
            }
        }
        if let Some(share) = self.turn_share {
            if !(share > 0.0 && share <= 1.0) {
                return bad("turn_share must be in (0, 1]");
            }
            if self.switch_distance.is_none() || !matches!(self.speed, GateSpeed::Lookahead { .. })
            {
                return bad(
                    "turn_share checks the look-ahead's early switch: give a switch distance",
                );
            }
        }
        if !(self.crossing_window > 0.0 && self.crossing_window.is_finite()) {
            return bad("crossing_window must be positive");
        }
        Ok(())
    }
}

/// Where the segment `p0 → p1` crosses `gate`'s plane in its passing direction: the distance
/// from the centre [m], or None (no crossing, or outside `window` radii).
pub fn crossing(gate: &RaceGate, p0: [f64; 3], p1: [f64; 3], window: f64) -> Option<f64> {
    let c = gate.position;
    let n = gate.normal;
    let dot = |p: [f64; 3]| (p[0] - c[0]) * n[0] + (p[1] - c[1]) * n[1] + (p[2] - c[2]) * n[2];
    let (s0, s1) = (dot(p0), dot(p1));
    if !(s0 < 0.0 && 0.0 <= s1) {
        return None;
    }
    let f = s0 / (s0 - s1);
    let d = (0..3)
        .map(|i| {
            let hit = p0[i] + f * (p1[i] - p0[i]);
            (hit - c[i]) * (hit - c[i])
        })
        .sum::<f64>()
        .sqrt();
    (d <= window * gate.radius).then_some(d)
}

/// Flies `controller` through a [`RaceSpec`]; a [`PositionController`] for [`crate::fly`]
/// (the simulator's target and speed are ignored: the runner aims itself).
pub struct GateRunner<'a, C: RaceController + ?Sized> {
    controller: &'a mut C,
    spec: RaceSpec,
    index: usize,
    tick: usize,
    last: Option<[f64; 3]>,
    /// The look-ahead's last choice and the sequence position it was for.
    previous: Option<(usize, f64)>,
    /// Tick at which the runner moved past each gate of the sequence.
    pub switch_ticks: Vec<usize>,
    /// Desired speed commanded on each tick [m/s].
    pub speeds: Vec<f64>,
}

impl<'a, C: RaceController + ?Sized> GateRunner<'a, C> {
    /// A runner of `spec` (validated) flying `controller`.
    pub fn new(controller: &'a mut C, spec: RaceSpec) -> Result<Self, SimError> {
        spec.validate()?;
        Ok(GateRunner {
            controller,
            spec,
            index: 0,
            tick: 0,
            last: None,
            previous: None,
            switch_ticks: Vec::new(),
            speeds: Vec::new(),
        })
    }

    /// Whether the last gate of the sequence is behind.
    pub fn finished(&self) -> bool {
        self.index >= self.spec.sequence.len()
    }

    /// The gate (of the track) flown to now, if any.
    fn current(&self) -> Option<(usize, &RaceGate)> {
        let gi = *self.spec.sequence.get(self.index)?;
        self.spec.gates.get(gi).map(|g| (gi, g))
    }

    fn advance(&mut self, p: [f64; 3], v: [f64; 3], yaw: f64) -> Result<(), SimError> {
        let Some((_, gate)) = self.current() else {
            return Ok(());
        };
        let crossed = self
            .last
            .is_some_and(|last| crossing(gate, last, p, self.spec.crossing_window).is_some());
        let mut near = self.spec.switch_distance.is_some_and(|d| {
            let c = gate.position;
            let r2: f64 = (0..3).map(|i| (p[i] - c[i]) * (p[i] - c[i])).sum();
            r2.sqrt() < d
        });
        if near && !crossed {
            if let Some(share) = self.spec.turn_share {
                near = self.early_turn_passes(p, v, yaw, share)?;
            }
        }
        if crossed || near {
            self.index += 1;
            self.switch_ticks.push(self.tick);
        }
        Ok(())
    }

    /// Whether turning toward the next gate of the sequence now still passes the current one
    /// within `share` of its radius, as the controller predicts the turn (to the look-ahead's
    /// passing speed there; to a stop at the run-out after the last gate). The Python
    /// `GateRunner._early_turn_passes` makes the same calls.
    fn early_turn_passes(
        &self,
        p: [f64; 3],
        v: [f64; 3],
        yaw: f64,
        share: f64,
    ) -> Result<bool, SimError> {
        let Some((_, gate)) = self.current() else {
            return Ok(false);
        };
        let gate = *gate;
        let (next, speed) = match self.spec.sequence.get(self.index + 1) {
            Some(&ni) => {
                let n = self.spec.gates.len();
                let (g1, g2) = (self.spec.gates[ni], self.spec.gates[(ni + 1) % n]);
                let (next_speed, inside) = match self.spec.speed {
                    GateSpeed::Lookahead { next_speed, inside } => (next_speed, inside),
                    GateSpeed::Fixed(_) => return Ok(true),
                };
                let radius = (1.0 - inside) * g1.radius.min(g2.radius);
                let s = self
                    .controller
                    .passing_speed(p, v, g1.aim, g2.aim, next_speed, radius, yaw, None)?;
                (g1.aim, s)
            }
            None => (self.spec.run_out, 0.0),
        };
        let d =
            self.controller
                .turn_crossing(p, v, gate.position, gate.normal, next, speed, yaw)?;
        Ok(d.is_some_and(|d| d <= share * gate.radius))
    }
}

impl<C: RaceController + ?Sized> PositionController for GateRunner<'_, C> {
    fn update(
        &mut self,
        p: [f64; 3],
        v: [f64; 3],
        attitude: [f64; 2],
        _target: [f64; 3],
        _target_speed: f64,
        yaw: f64,
    ) -> Result<Output, SimError> {
        self.advance(p, v, yaw)?;
        self.last = Some(p);
        self.tick += 1;
        let Some((gi, gate)) = self.current() else {
            // Run out: stop beyond the finish, so the last lap is flown like the others.
            self.speeds.push(0.0);
            let out = self.spec.run_out;
            return self.controller.update(p, v, attitude, out, 0.0, yaw);
        };
        let aim = gate.aim;
        let speed = match self.spec.speed {
            GateSpeed::Fixed(s) => s,
            GateSpeed::Lookahead { next_speed, inside } => {
                let n = self.spec.gates.len();
                let next = self.spec.gates[(gi + 1) % n];
                let radius = (1.0 - inside) * gate.radius.min(next.radius);
                let previous = self
                    .previous
                    .filter(|(i, _)| *i == self.index)
                    .map(|(_, s)| s);
                let s = self
                    .controller
                    .passing_speed(p, v, aim, next.aim, next_speed, radius, yaw, previous)?;
                self.previous = Some((self.index, s));
                s
            }
        };
        self.speeds.push(speed);
        self.controller.update(p, v, attitude, aim, speed, yaw)
    }

    fn reset(&mut self) {
        self.index = 0;
        self.tick = 0;
        self.last = None;
        self.previous = None;
        self.switch_ticks.clear();
        self.speeds.clear();
        self.controller.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate(x: f64) -> RaceGate {
        RaceGate {
            position: [x, 0.0, 1.0],
            normal: [1.0, 0.0, 0.0],
            radius: 0.5,
            aim: [x, 0.0, 1.0],
        }
    }

    #[test]
    fn crossings_count_in_the_passing_direction_within_the_window() {
        let g = gate(1.0);
        assert_eq!(
            crossing(&g, [0.9, 0.3, 1.0], [1.1, 0.3, 1.0], 3.0),
            Some(0.3)
        );
        assert_eq!(crossing(&g, [1.1, 0.0, 1.0], [0.9, 0.0, 1.0], 3.0), None);
        assert_eq!(crossing(&g, [0.9, 2.0, 1.0], [1.1, 2.0, 1.0], 3.0), None);
        assert!(crossing(&g, [0.9, 1.4, 1.0], [1.1, 1.4, 1.0], 3.0).is_some());
    }

    #[test]
    fn bad_specs_are_refused() {
        let good = RaceSpec {
            gates: vec![gate(1.0), gate(3.0)],
            sequence: vec![0, 1, 0],
            run_out: [5.0, 0.0, 1.0],
            speed: GateSpeed::Fixed(2.0),
            switch_distance: None,
            turn_share: None,
            crossing_window: 3.0,
        };
        assert!(good.validate().is_ok());
        let mut bad = good.clone();
        bad.sequence = vec![0, 2];
        assert!(bad.validate().is_err());
        let mut bad = good.clone();
        bad.gates[0].normal = [1.0, 1.0, 0.0];
        assert!(bad.validate().is_err());
        let mut bad = good;
        bad.speed = GateSpeed::Lookahead {
            next_speed: 2.0,
            inside: 0.95,
        };
        assert!(bad.validate().is_err());
    }
}
