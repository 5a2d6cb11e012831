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
