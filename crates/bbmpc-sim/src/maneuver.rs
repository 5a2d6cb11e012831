//! Maneuvers: a start point and waypoints, each with a desired speed on arrival (the model of
//! `bbmpc.maneuvers`). A waypoint with speed > 0 is flown through: the next one becomes active
//! once the vehicle is within `threshold` of it. The last waypoint is the final target.

use crate::SimError;

/// One waypoint: world-frame position [m] and desired speed on arrival [m/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Position [m] (z up).
    pub position: [f64; 3],
    /// Desired speed on arrival [m/s] (0 = stop here).
    pub speed: f64,
}

/// A start and its waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Maneuver {
    /// Start position [m] (at rest unless an initial velocity is flown).
    pub start: [f64; 3],
    /// At least one waypoint.
    pub waypoints: Vec<Waypoint>,
    /// Switching distance for fly-through waypoints [m].
    pub threshold: f64,
}

impl Maneuver {
    /// A maneuver; errors name the bad field.
    pub fn new(
        start: [f64; 3],
        waypoints: Vec<Waypoint>,
        threshold: f64,
    ) -> Result<Self, SimError> {
        if waypoints.is_empty() {
            return Err(SimError::Config(
                "a maneuver needs at least one waypoint".into(),
            ));
        }
        if !start.iter().all(|v| v.is_finite()) {
            return Err(SimError::Config("start must be 3 finite numbers".into()));
        }
        for (i, w) in waypoints.iter().enumerate() {
            if !w.position.iter().all(|v| v.is_finite()) {
                return Err(SimError::Config(format!(
                    "waypoint[{i}].position must be finite"
                )));
            }
            if !(w.speed.is_finite() && w.speed >= 0.0) {
                return Err(SimError::Config(format!(
                    "waypoint[{i}].speed must be >= 0"
                )));
            }
        }
        if !(threshold.is_finite() && threshold > 0.0) {
            return Err(SimError::Config(format!(
                "threshold must be positive, got {threshold}"
            )));
        }
        Ok(Maneuver {
            start,
            waypoints,
            threshold,
        })
    }

    /// The active waypoint after seeing `position`, and whether it changed.
    pub fn advance(&self, index: usize, position: &[f64; 3]) -> (usize, bool) {
        match self.waypoints.get(index) {
            Some(w) if index + 1 < self.waypoints.len() && w.speed > 0.0 => {
                let d2: f64 = (0..3).map(|j| (position[j] - w.position[j]).powi(2)).sum();
                if d2.sqrt() < self.threshold {
                    (index + 1, true)
                } else {
                    (index, false)
                }
            }
            _ => (index, false),
        }
    }

    /// The waypoint at `index`, clamped to the last.
    pub fn waypoint(&self, index: usize) -> Waypoint {
        let last = self.waypoints.len().saturating_sub(1);
        self.waypoints
            .get(index.min(last))
            .copied()
            .unwrap_or(Waypoint {
                position: self.start,
                speed: 0.0,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fly_through_switches_within_the_threshold_only() {
        let wps = vec![
            Waypoint {
                position: [1.0, 0.0, 0.0],
                speed: 2.0,
            },
            Waypoint {
                position: [2.0, 0.0, 0.0],
                speed: 0.0,
            },
        ];
        let m = Maneuver::new([0.0; 3], wps, 0.7).unwrap();
        assert_eq!(m.advance(0, &[0.2, 0.0, 0.0]), (0, false));
        assert_eq!(m.advance(0, &[0.4, 0.0, 0.0]), (1, true));
        assert_eq!(
            m.advance(1, &[2.0, 0.0, 0.0]),
            (1, false),
            "the last one is the target"
        );
        assert!(Maneuver::new([0.0; 3], vec![], 0.7).is_err());
    }
}
