//! Controller settings: everything but the vehicle.

use crate::error::{in_range, Result};
use crate::estimator::EstimatorConfig;
use crate::solver::Solver;
use crate::transition::Transition;
use crate::{c, Real};

/// Gains of the low-gain position hold that takes over after the target is crossed.
/// Acceleration command per horizontal axis: `kp·e − kd·v + ki·∫e − d̂` [m/s²], with the
/// estimated disturbance `d̂` fed forward when estimation is on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldGains<T> {
    /// Position gain [1/s²].
    pub kp: T,
    /// Velocity gain [1/s].
    pub kd: T,
    /// Integral gain [1/s³].
    pub ki: T,
    /// Anti-windup: |ki·∫e| is bounded to this fraction of the full-tilt acceleration, so the
    /// integral can hold the vehicle against whatever the tilt limit can (a breeze needs
    /// ~g·tan θ of a few degrees) without a fixed acceleration cap.
    pub authority: T,
}

/// Controller settings (everything but the vehicle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig<T> {
    /// Control period [s] (the paper ran at 512 Hz).
    pub dt: T,
    /// Switching-time solver: tolerance [s] and iteration bound.
    pub solver: Solver<T>,
    /// The critical axis changes only when the other error exceeds it by this ratio
    /// (plus 5 cm), so near-diagonal moves do not chatter between axes.
    pub axis_hysteresis: T,
    /// If the speed drops to the desired speed within this distance of the target [m],
    /// the hold PID takes over; farther out the controller plans a new move.
    pub capture_radius: T,
    /// If the critical axis crosses the target while braking and still faster than the
    /// desired speed by more than this [m/s], it keeps braking at full tilt until it is not,
    /// instead of handing over to the low-gain hold (which lets a fast crossing run on).
    /// 0 disables (the paper's hand-over on crossing).
    pub overspeed_brake: T,
    /// For stop targets (target speed 0) the bang-bang plan aims this far short of the
    /// target [m] and the hold PID flies the rest. Full-tilt braking turns any residual
    /// prediction error δ into a crossing speed of √(2·a·δ) — 0.5 m/s for 2 cm — so a small
    /// aim-short margin is what makes the arrival as gentle as a PID's. 0 disables.
    pub arrival_margin: T,
    /// For stop targets the switch is planned as if braking had only (1 − this) of its
    /// authority, so the re-optimised braking keeps that share in hand for what the model
    /// misses at speed (an independent simulator's nonlinear drag and thrust: RotorPy brakes
    /// ~7 % weaker at 5 m/s than linear drag predicts, which overshoots a 6 m move by
    /// 0.1–0.2 m). 0 (the default) disables; at most 0.5.
    pub brake_reserve: T,
    /// The hold PID (paper §6.3: "a low-gain PID").
    pub hold: HoldGains<T>,
    /// Altitude hold: vertical acceleration `kp_z·e_z − kd_z·v_z` [1/s², 1/s].
    pub altitude_kp: T,
    /// See `altitude_kp`.
    pub altitude_kd: T,
    /// Altitude integral gain [1/s³] on ∫e_z (bounded to ±1 m·s): removes the steady offset
    /// left by a mass or thrust mismatch. Integrates only in quasi-steady flight (|e_z| ≤ 1 m, |v_z| ≤ 0.25 m/s).
    pub altitude_ki: T,
    /// Maximum collective thrust [N]; 0 = unlimited.
    pub max_thrust: T,
    /// Transition compensation (paper §5).
    pub transition: Transition<T>,
    /// The attitude loop turns the tilt as one rotation (SO(3)/quaternion attitude
    /// controllers: PX4, RotorPy, the Crazyflie's). Then, for stops, the non-critical axis
    /// flips together with the critical one (a synchronised profile: the tilt vector flips
    /// once, about a level axis, instead of in two rotations of which a one-axis flip made
    /// while the other axis is tilted needs yaw), and the critical flip's losses are those of
    /// the whole rotation, of which the rate limit gives each axis its share (modelled
    /// transitions: rate-limited, second order). False: independent per-axis loops, the
    /// paper's model.
    pub coupled_tilt: bool,
    /// Plan the vertical with the move: during a move the altitude hold spends at most the
    /// vertical acceleration that brings the altitude there by the horizontal's time to go
    /// (a double step, at most 0.3 g, flown along its square-root curve), the plans count
    /// only the lift left after it, the tilt delivers the planned acceleration with the
    /// tick's whole vertical force, the altitude integral runs only while the position holds
    /// and the learnt hover error is fed forward (filtered over 0.5 s) instead. A climb's
    /// thrust surplus then no longer becomes speed the braking cannot take off when the climb
    /// decelerates (RotorPy, 24 random moves half in wind: worst overshoot 0.160 -> 0.049 m,
    /// no flight beyond 5 cm). It costs moves that change altitude by much over a short
    /// distance their horizontal authority (Table 3's forward-up, 1.75 m over 4.5 m, arrives
    /// 1.887 -> 2.570 s) and RotorPy's 3-D settle some of its lead, hence off by default.
    /// False: the altitude hold's PD, the plans at the steady lift. Not in the C ABI's
    /// configuration yet (false there).
    pub plan_vertical: bool,
    /// The vertical planned with the move ([`ControllerConfig::plan_vertical`]) on climbs
    /// only: moves whose target is more than 5 cm above the vehicle on their first tick.
    /// A climb's altitude hold decelerates the climb while the horizontal axes brake and so
    /// takes braking authority the plans count on; a descent's deceleration adds to it, so
    /// descents keep the altitude hold's PD. In RotorPy and Crazyflow, whose climbs
    /// overshot, this is where the vertical plan pays (24 random moves each, half in wind
    /// in RotorPy: flights beyond 5 cm 5 -> 0 and 6 -> 2; README, *Any direction*); in
    /// this package's simulator, which has neither a rotor-limited attitude loop nor a
    /// thrust lag, the PD climbs faster (`bbmpc compare --estimation` forward-up 2.029 ->
    /// 2.463 s). No effect with `plan_vertical` on. Not in the C ABI's configuration yet.
    pub plan_climbs: bool,
    /// Known delay [s] between a command and its effect (estimation plus transport). The
    /// measured state is first predicted that far ahead with the last command's acceleration,
    /// so the plan starts where the vehicle will be when this command acts. 0 disables.
    pub latency: T,
    /// Online estimation of the disturbance and the drag rate ([`crate::estimator`]); the
    /// plans, the latency prediction and the hold then use the estimates.
    pub estimator: EstimatorConfig<T>,
}

impl<T: Real> Default for ControllerConfig<T> {
    /// The defaults every binding falls back to (Python and C read them from here).
    fn default() -> Self {
        ControllerConfig {
            dt: c(1.0 / 512.0),
            solver: Solver::default(),
            axis_hysteresis: c(0.2),
            capture_radius: c(0.2),
            overspeed_brake: T::zero(),
            arrival_margin: c(0.03),
            brake_reserve: T::zero(),
            hold: HoldGains {
                kp: c(2.0),
                kd: c(2.5),
                ki: c(0.2),
                authority: c(0.5),
            },
            altitude_kp: c(6.0),
            altitude_kd: c(4.0),
            altitude_ki: c(3.0),
            max_thrust: T::zero(),
            transition: Transition::None,
            coupled_tilt: false,
            plan_vertical: false,
            plan_climbs: false,
            latency: T::zero(),
            // Off: on, the nominal Table 3 is up to 2.6 % slower (forward-up; README).
            estimator: EstimatorConfig {
                enabled: false,
                ..EstimatorConfig::default()
            },
        }
    }
}

impl<T: Real> ControllerConfig<T> {
    /// Checks every field against its documented range: dt 1e-5…0.1 s (10 Hz…100 kHz),
    /// latency 0…1 s, the solver (tolerance 1e-15…1, 1…256 iterations), axis hysteresis 0…10,
    /// capture radius 0…100 m, overspeed brake 0…100 m/s, arrival margin 0…10 m, gains
    /// 0…1e4, hold authority 0…1, max thrust 0 (unlimited) or up to 1e7 N, and the transition
    /// and estimator settings. Cross-field checks that need the vehicle (thrust ≥ weight,
    /// bounded transition losses) are [`crate::Controller::new`]'s.
    pub fn validate(&self) -> Result<()> {
        in_range("dt", self.dt, 1e-5, 0.1, "1e-5 <= dt <= 0.1 s")?;
        in_range("latency", self.latency, 0.0, 1.0, "0 <= latency <= 1 s")?;
        self.solver.validate()?;
        let ranges: [(&'static str, T, f64, &'static str); 13] = [
            (
                "axis_hysteresis",
                self.axis_hysteresis,
                10.0,
                "0 <= axis_hysteresis <= 10",
            ),
            (
                "capture_radius",
                self.capture_radius,
                100.0,
                "0 <= capture_radius <= 100 m",
            ),
            (
                "overspeed_brake",
                self.overspeed_brake,
                100.0,
                "0 <= overspeed_brake <= 100 m/s",
            ),
            (
                "arrival_margin",
                self.arrival_margin,
                10.0,
                "0 <= arrival_margin <= 10 m",
            ),
            (
                "brake_reserve",
                self.brake_reserve,
                0.5,
                "0 <= brake_reserve <= 0.5",
            ),
            ("hold.kp", self.hold.kp, 1e4, "0 <= gain <= 1e4"),
            ("hold.kd", self.hold.kd, 1e4, "0 <= gain <= 1e4"),
            ("hold.ki", self.hold.ki, 1e4, "0 <= gain <= 1e4"),
            (
                "hold.authority",
                self.hold.authority,
                1.0,
                "0 <= authority <= 1",
            ),
            ("altitude_kp", self.altitude_kp, 1e4, "0 <= gain <= 1e4"),
            ("altitude_kd", self.altitude_kd, 1e4, "0 <= gain <= 1e4"),
            ("altitude_ki", self.altitude_ki, 1e4, "0 <= gain <= 1e4"),
            (
                "max_thrust",
                self.max_thrust,
                1e7,
                "0 (unlimited) <= max_thrust <= 1e7 N",
            ),
        ];
        for (field, v, hi, expected) in ranges {
            in_range(field, v, 0.0, hi, expected)?;
        }
        self.estimator.validate()?;
        self.transition.validate()
    }
}
