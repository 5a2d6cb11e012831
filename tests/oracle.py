"""The test oracle: the pure-Python flight loop and PID that the native simulator replaced
(``bbmpc-sim``), kept verbatim so ``tests/test_native.py`` can check the native path against
them tick by tick. Not a second simulator: nothing in the package uses it."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict

import numpy as np

from bbmpc._bbmpc import Vehicle, _normals, propagate
from bbmpc.attitude import track, track_second_order
from bbmpc.maneuvers import Maneuver
from bbmpc.pid import PidCommand, PidGains
from bbmpc.record import FlightRecord, phase_code
from bbmpc.sim import PositionController, Simulator, noise_seed_of, takes_attitude


def fly_python(
    sim: Simulator,
    controller: PositionController,
    maneuver: Maneuver,
    duration: float | None = None,
    yaw: float = 0.0,
    initial_velocity: Sequence[float] = (0.0, 0.0, 0.0),
) -> FlightRecord:
    """Fly `maneuver` with `controller` for `duration` seconds (default: the maneuver's),
    starting at the maneuver's start with `initial_velocity` [m/s] and level attitude."""
    cfg = sim.config
    veh = sim.vehicle
    duration = maneuver.duration if duration is None else duration
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be positive, got {duration}")
    if not math.isfinite(yaw):
        raise ValueError(f"yaw must be finite, got {yaw}")
    mass = cfg.plant_mass if cfg.plant_mass is not None else veh.mass
    cd = cfg.plant_drag if cfg.plant_drag is not None else veh.drag_coefficient
    k = cd / mass
    g = veh.g
    t_max = cfg.thrust_to_weight * mass * g
    h = cfg.physics_dt
    sub = round(1.0 / (cfg.control_rate * h))
    n_ticks = int(math.ceil(duration * cfg.control_rate - 1e-9))
    delay = round(cfg.latency / h)
    rng = np.random.default_rng(cfg.seed)
    gust_dir = rng.uniform(0, 2 * math.pi)
    gust_phase = rng.uniform(0, 2 * math.pi)
    tau, rate = cfg.attitude_time_constant, cfg.attitude_rate_limit
    wn, zeta = cfg.attitude_natural_frequency, cfg.attitude_damping
    pitch_rate = roll_rate = 0.0
    cy, sy = math.cos(yaw), math.sin(yaw)

    p = [float(x) for x in maneuver.start]
    v = [float(x) for x in initial_velocity]
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"initial_velocity must be 3 finite numbers, got {initial_velocity!r}")
    roll = pitch = 0.0
    hover = mass * g
    queue: deque[tuple[float, float, float]] = deque([(0.0, 0.0, hover)] * delay)
    controller.reset()
    wp = 0
    lap_switches: list[float] = []

    rec = {c: np.empty((n_ticks, 3)) for c in ("position", "velocity", "attitude", "command", "target")}
    eta = np.full(n_ticks, np.nan)
    phase = np.full(n_ticks, -1, dtype=int)
    wps = np.empty(n_ticks, dtype=int)
    times = np.arange(n_ticks) / cfg.control_rate
    cmd_now = (0.0, 0.0, hover)
    noisy = cfg.position_noise > 0 or cfg.velocity_noise > 0
    # The native loop's normals (the one deliberate change from the original loop, which drew
    # numpy normals per tick): 3 position then 3 velocity a tick.
    z = _normals(noise_seed_of(rng), 6 * n_ticks if noisy else 0).reshape(-1, 6)
    for i in range(n_ticks):
        t = times[i]
        # Waypoint logic: switch within the threshold (fly-through waypoints only).
        wp, switched = maneuver.advance(wp, p)
        if switched:
            lap_switches.append(t)
        target = maneuver.waypoints[wp]
        if noisy:
            pm = [p[j] + cfg.position_noise * z[i, j] for j in range(3)]
            vm = [v[j] + cfg.velocity_noise * z[i, 3 + j] for j in range(3)]
        else:
            pm, vm = p, v
        # The native loop passes the measured attitude to a bbmpc.Controller (only).
        extra = {"attitude": (pitch, roll)} if takes_attitude(controller) else {}
        out = controller.update(pm, vm, target.position, target.speed, yaw, **extra)
        cmd = (float(out.pitch), float(out.roll), float(out.thrust))
        if not all(math.isfinite(c) for c in cmd):
            raise ValueError(f"controller returned a non-finite command {cmd} at t={t:.4f}s")
        rec["position"][i] = p
        rec["velocity"][i] = v
        rec["attitude"][i] = (roll, pitch, yaw)
        rec["command"][i] = cmd
        rec["target"][i] = target.position
        wps[i] = wp
        e = getattr(out, "eta", None)
        if e is not None:
            eta[i] = e
        phase[i] = phase_code(getattr(out, "phase", None))
        for s in range(sub):
            if delay:
                queue.append(cmd)
                cmd_now = queue.popleft()
            else:
                cmd_now = cmd
            pc, rc, thrust = cmd_now
            if wn > 0:
                new_pitch, pitch_rate = track_second_order(pitch, pitch_rate, pc, wn, zeta, rate, h)
                new_roll, roll_rate = track_second_order(roll, roll_rate, rc, wn, zeta, rate, h)
            else:
                new_pitch = track(pitch, pc, tau, rate, h)
                new_roll = track(roll, rc, tau, rate, h)
            pm_, rm_ = 0.5 * (pitch + new_pitch), 0.5 * (roll + new_roll)
            if tau == 0 and rate == 0 and wn == 0:
                pm_, rm_ = new_pitch, new_roll
            pitch, roll = new_pitch, new_roll
            f = min(max(thrust, 0.0), t_max) / mass
            cr = math.cos(rm_)
            bx, by, bz = cr * math.sin(pm_), math.sin(rm_), cr * math.cos(pm_)
            wind = list(cfg.wind)
            if cfg.gust_amplitude > 0:
                ts = t + s * h
                gust = cfg.gust_amplitude * math.sin(2 * math.pi * cfg.gust_frequency * ts + gust_phase)
                wind[0] += gust * math.cos(gust_dir)
                wind[1] += gust * math.sin(gust_dir)
            acc = (
                f * (cy * bx - sy * by) + k * wind[0],
                f * (sy * bx + cy * by) + k * wind[1],
                f * bz - g + k * wind[2],
            )
            for j in range(3):
                p[j], v[j] = propagate(p[j], v[j], acc[j], k, h)
    meta = {
        "maneuver": maneuver.name,
        "controller": getattr(controller, "name", type(controller).__name__),
        "sim": asdict(cfg),
        "lap_switches": lap_switches,
    }
    return FlightRecord(time=times, eta=eta, phase=phase, waypoint=wps, meta=meta, **rec)


class PythonPid:
    """Cascaded PID with the controller interface of the simulator."""

    name = "pid-python"

    def __init__(self, vehicle: Vehicle, gains: PidGains | None = None, dt: float = 1.0 / 512.0) -> None:
        self.vehicle = vehicle
        self.gains = gains or PidGains()
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive, got {dt}")
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        self._integral = [0.0, 0.0]
        self._z_integral = 0.0

    def update(
        self,
        position: Sequence[float],
        velocity: Sequence[float],
        target: Sequence[float],
        target_speed: float = 0.0,
        yaw: float = 0.0,
    ) -> PidCommand:
        g = self.gains
        veh = self.vehicle
        vals = list(position) + list(velocity) + list(target) + [target_speed, yaw]
        if len(vals) != 11 or not all(math.isfinite(x) for x in vals):
            raise ValueError("position, velocity, target must be 3 finite numbers; target_speed, yaw finite")
        c, s = math.cos(yaw), math.sin(yaw)
        ex, ey = target[0] - position[0], target[1] - position[1]
        e = (c * ex + s * ey, -s * ex + c * ey)
        v = (c * velocity[0] + s * velocity[1], -s * velocity[0] + c * velocity[1])
        acc = [0.0, 0.0]
        for i in range(2):
            vd = max(-g.max_speed, min(g.max_speed, g.kp_pos * e[i]))
            err = vd - v[i]
            self._integral[i] = max(-1.0, min(1.0, self._integral[i] + err * self.dt))
            acc[i] = g.kp_vel * err + g.ki_vel * self._integral[i]
        pitch = max(-veh.max_pitch, min(veh.max_pitch, math.atan(acc[0] / veh.g)))
        roll = max(-veh.max_roll, min(veh.max_roll, math.atan(acc[1] * math.cos(pitch) / veh.g)))
        ez = target[2] - position[2]
        if abs(ez) <= 1.0 and abs(velocity[2]) <= 0.25:  # conditional, as in the bang-bang controller
            self._z_integral = max(-1.0, min(1.0, self._z_integral + ez * self.dt))
        az = g.kp_z * ez - g.kd_z * velocity[2] + g.ki_z * self._z_integral
        az = max(-0.8 * veh.g, min(veh.g, az))
        thrust = veh.mass * (veh.g + az) / (math.cos(pitch) * math.cos(roll))
        return PidCommand(pitch, roll, thrust)


def rest_overshoot_bound_python(rec, i0, target, spec, sim, veh) -> float:
    """The campaign's stop bound as it was integrated in Python before ``bbmpc_sim::StopBound``
    (``bbmpc.experiments.campaign.rest_overshoot_bound``), verbatim."""
    from bbmpc.sim import gust_angles

    dt = 1.0 / sim.control_rate
    g = veh.g
    k = veh.drag_coefficient * spec.drag_scale / (veh.mass * spec.mass_scale)
    u = target[:2] - rec.position[i0, :2]
    norm = math.hypot(float(u[0]), float(u[1]))
    if norm < 1e-9:
        return 0.0
    u = u / norm
    lag = -math.expm1(-dt / sim.attitude_time_constant) if sim.attitude_time_constant > 0 else 1.0
    step = sim.attitude_rate_limit * dt if sim.attitude_rate_limit > 0 else math.inf
    late = int(round(spec.latency * sim.control_rate))
    brake = [-math.copysign(veh.max_pitch, float(u[0])), -math.copysign(veh.max_roll, float(u[1]))]
    pitch, roll = float(rec.attitude[i0, 1]), float(rec.attitude[i0, 0])
    x = float((rec.position[i0, :2] - target[:2]) @ u)
    vx, vy = float(rec.velocity[i0, 0]), float(rec.velocity[i0, 1])
    direction, phase = gust_angles(np.random.default_rng(sim.seed))
    gust_axis = (math.cos(direction), math.sin(direction))
    t0 = float(rec.time[i0])
    worst = x
    for j in range(int(10.0 / dt)):  # 10 s: far beyond any stop from the campaign's speeds
        past = i0 - late + j
        cmd = (rec.command[past, 0], rec.command[past, 1]) if j < late and past >= 0 else brake
        pitch += max(-step, min(step, (cmd[0] - pitch) * lag))
        roll += max(-step, min(step, (cmd[1] - roll) * lag))
        ax, ay = g * math.tan(pitch), g * math.tan(roll) / math.cos(pitch)
        gust = sim.gust_amplitude * math.sin(2 * math.pi * sim.gust_frequency * (t0 + j * dt) + phase)
        vx += dt * (ax - k * (vx - gust * gust_axis[0]))
        vy += dt * (ay - k * (vy - gust * gust_axis[1]))
        x += dt * (vx * u[0] + vy * u[1])
        worst = max(worst, x)
        if vx * u[0] + vy * u[1] < 0.0:
            break
    return max(0.0, worst)


# The attitude laws `bbmpc.identification` fits, as they were in Python before the native
# `bbmpc_sim::tilt_response` (tests/test_identification.py checks the two agree).


def simulate_attitude_python(
    t: np.ndarray,
    command: np.ndarray,
    start: float,
    natural_frequency: float,
    damping: float,
    max_rate: float,
    delay: float,
    gain: float = 1.0,
) -> np.ndarray:
    """The second-order loop's angle at each sample time of `t`, driven by `command` delayed
    by `delay` (semi-implicit Euler with 4 sub-steps per sample)."""
    delayed = np.interp(t - delay, t, command, left=command[0])
    out = np.empty_like(t)
    theta, rate = float(start), 0.0
    wn2, c = natural_frequency**2, 2.0 * damping * natural_frequency
    out[0] = theta
    for i in range(1, len(t)):
        h = (t[i] - t[i - 1]) / 4.0
        cmd = gain * delayed[i - 1]
        for _ in range(4):
            rate += h * (wn2 * (cmd - theta) - c * rate)
            if max_rate > 0:
                rate = max(-max_rate, min(max_rate, rate))
            theta += h * rate
        out[i] = theta
    return out


def simulate_tilt_python(
    t: np.ndarray,
    command: np.ndarray,
    start: np.ndarray,
    natural_frequency: float,
    damping: float,
    max_rate: float,
    delay: float,
    gain: float = 1.0,
    coupled: bool = False,
) -> np.ndarray:
    """Both angles (N, 2) of the second-order loop driven by `command` (N, 2) = (pitch, roll)
    delayed by `delay`: each rate bounded by `max_rate` on its own, or (`coupled`) the rate
    vector's norm (semi-implicit Euler with 4 sub-steps per sample)."""
    delayed = np.column_stack([np.interp(t - delay, t, command[:, j], left=command[0, j]) for j in range(2)])
    out = np.empty((len(t), 2))
    th, ph = float(start[0]), float(start[1])
    rt, rp = 0.0, 0.0
    wn2, c = natural_frequency**2, 2.0 * damping * natural_frequency
    out[0] = th, ph
    for i in range(1, len(t)):
        h = (t[i] - t[i - 1]) / 4.0
        ct, cp = gain * delayed[i - 1, 0], gain * delayed[i - 1, 1]
        for _ in range(4):
            rt += h * (wn2 * (ct - th) - c * rt)
            rp += h * (wn2 * (cp - ph) - c * rp)
            if max_rate > 0:
                if coupled:
                    norm = math.hypot(rt, rp)
                    if norm > max_rate:
                        rt, rp = rt * max_rate / norm, rp * max_rate / norm
                else:
                    rt = max(-max_rate, min(max_rate, rt))
                    rp = max(-max_rate, min(max_rate, rp))
            th += h * rt
            ph += h * rp
        out[i] = th, ph
    return out


def simulate_first_order_python(
    t: np.ndarray,
    command: np.ndarray,
    start: np.ndarray,
    time_constant: float,
    max_rate: float,
    gain: float = 1.0,
    coupled: bool = False,
) -> np.ndarray:
    """Both angles (N, 2) of the first-order loop ``θ̇ = clamp((G·θ_cmd − θ)/τ)`` driven by
    `command` (N, 2): the lag exactly over 4 sub-steps per sample, then the rate limit on each
    angle or (`coupled`) on the norm of the step."""
    out = np.empty((len(t), 2))
    th, ph = float(start[0]), float(start[1])
    out[0] = th, ph
    for i in range(1, len(t)):
        h = (t[i] - t[i - 1]) / 4.0
        f = -math.expm1(-h / time_constant)
        lim = max_rate * h
        ct, cp = gain * command[i - 1, 0], gain * command[i - 1, 1]
        for _ in range(4):
            dt_, dp = (ct - th) * f, (cp - ph) * f
            if coupled:
                n = math.hypot(dt_, dp)
                if n > lim:
                    dt_, dp = dt_ * lim / n, dp * lim / n
            else:
                dt_, dp = max(-lim, min(lim, dt_)), max(-lim, min(lim, dp))
            th += dt_
            ph += dp
        out[i] = th, ph
    return out
