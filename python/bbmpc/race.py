"""Racing through gates: a runner that flies any position controller through a track's gates,
and the scoring of a flown path (passed and missed gates, lap times).

:class:`GateRunner` wraps a controller with the simulator's interface (``update(position,
velocity, target, target_speed, yaw)``); it ignores the simulator's target and aims at the
current gate itself, so one runner flies in the own simulator, RotorPy and Crazyflow alike.
The desired speed at a gate is either the look-ahead choice of
:meth:`bbmpc.Controller.passing_speed` (this leg's and the next leg's bang-bang times
minimised over the passing speed) or a fixed speed (the greedy flight of the paper's §6.4).
The runner moves on to the next gate when its measured path crosses the gate's plane
(:func:`bbmpc.tracks.crossing`), or, with ``switch_distance``, as soon as it comes that close
to the centre (the paper's 0.7 m rule) — with ``turn_share`` only if the controller's own
model of that early turn (:meth:`bbmpc.Controller.turn_crossing`) still passes the gate within
that share of its radius.

:func:`score` judges the true recorded path: a gate counts if the path crosses its disc, in
the passing direction, between the runner's switches to it and away from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .record import FlightRecord
from .tracks import CROSSING_WINDOW, Track, crossing

LOOKAHEAD = "lookahead"
GREEDY_SPEED = 2.0
"""The paper's fly-through speed [m/s] (§6.4), today's greedy flight."""
GREEDY_SWITCH = 0.7
"""The paper's switching distance [m] (§6.4)."""
RUN_OUT = 3.0
"""After the finish the runner stops this far beyond the finish gate [m]."""


class GateRunner:
    """Flies `controller` through `track`'s gates for `laps` laps, then stops at gate 0.

    `speed` is ``"lookahead"`` (the controller must offer ``passing_speed``, as
    :class:`bbmpc.Controller` does) or a fixed desired speed [m/s] at every gate (ignored by
    controllers that ignore ``target_speed``, like the PID). `switch_distance` [m], if given,
    also moves on within that distance of a gate's centre. `inside` (0…0.9) aims that fraction
    of the radius inside each gate's centre, toward the inside of the turn (a racing line).
    `next_speed` [m/s] is the desired speed the look-ahead assumes at the gate after next.
    `turn_share` (0…1], with the look-ahead and `switch_distance`: move on early only when the
    early turn, as the controller predicts it (``turn_crossing``, to the look-ahead's passing
    speed at the next gate), crosses this gate within that share of its radius; else keep
    aiming at it until the path crosses it."""

    def __init__(
        self,
        controller: Any,
        track: Track,
        laps: int = 3,
        speed: str | float = LOOKAHEAD,
        switch_distance: float | None = None,
        name: str | None = None,
        inside: float = 0.0,
        next_speed: float = GREEDY_SPEED,
        turn_share: float | None = None,
    ) -> None:
        if speed == LOOKAHEAD:
            if not hasattr(controller, "passing_speed"):
                raise ValueError("the look-ahead needs a controller with passing_speed (a bbmpc.Controller)")
        elif not (isinstance(speed, (int, float)) and not isinstance(speed, bool) and 0 <= speed < 100):
            raise ValueError(f"speed must be 'lookahead' or a speed in [0, 100) m/s, got {speed!r}")
        if switch_distance is not None and not (0 < switch_distance < 100):
            raise ValueError(f"switch_distance must be in (0, 100) m, got {switch_distance}")
        if not 0 <= inside <= 0.9:
            raise ValueError(f"inside must be in [0, 0.9] (a fraction of the radius), got {inside}")
        if not 0 <= next_speed < 100:
            raise ValueError(f"next_speed must be in [0, 100) m/s, got {next_speed}")
        if turn_share is not None:
            if not (isinstance(turn_share, (int, float)) and 0 < turn_share <= 1):
                raise ValueError(f"turn_share must be in (0, 1] (a share of the radius), got {turn_share!r}")
            if speed != LOOKAHEAD or switch_distance is None:
                raise ValueError(
                    "turn_share checks the look-ahead's early switch: "
                    "give speed='lookahead' and a switch_distance"
                )
            if not hasattr(controller, "turn_crossing"):
                raise ValueError("turn_share needs a controller with turn_crossing (a bbmpc.Controller)")
        self.controller = controller
        self.track = track
        self.laps = laps
        self.sequence = track.sequence(laps)
        self.speed = speed
        self.switch_distance = switch_distance
        self.turn_share = turn_share
        self.next_speed = next_speed
        self.inside = inside
        self.aims = aim_points(track, inside)
        finish = track.gates[self.sequence[-1]]
        out = np.asarray(finish.position, float) + RUN_OUT * track.normals[self.sequence[-1]]
        self.run_out = (float(out[0]), float(out[1]), float(finish.position[2]))
        self.name = name or getattr(controller, "name", type(controller).__name__)
        self.reset()

    def reset(self) -> None:
        self.index = 0
        """Position in :attr:`sequence` of the gate flown to (len: finished, stopping)."""
        self.switch_ticks: list[int] = []
        """Tick at which the runner moved past each gate of the sequence."""
        self.speeds: list[float] = []
        """Desired speed commanded on each tick [m/s]."""
        self._tick = 0
        self._last: np.ndarray | None = None
        self._previous, self._previous_index = 0.0, -1
        self.controller.reset()

    @property
    def finished(self) -> bool:
        return self.index >= len(self.sequence)

    def native_race(self) -> tuple[dict[str, Any], Any] | None:
        """The race as the own simulator's native gate runner flies it (the same decisions,
        tick for tick, with no Python per tick), and the native controller to fly; None if
        this runner's controller is not native (it is then called back every tick)."""
        from ._bbmpc import Controller
        from .sim import native_controller

        inner = native_controller(self.controller)
        if inner is None or (self.speed == LOOKAHEAD and not isinstance(inner, Controller)):
            return None
        gates = [
            (tuple(map(float, g.position)), tuple(map(float, n)), float(g.radius), a)
            for g, n, a in zip(self.track.gates, self.track.normals, self.aims)
        ]
        spec = {
            "gates": gates,
            "sequence": [int(i) for i in self.sequence],
            "run_out": self.run_out,
            "speed": self.speed if self.speed == LOOKAHEAD else float(self.speed),
            "next_speed": float(self.next_speed),
            "inside": float(self.inside),
            "switch_distance": self.switch_distance,
            "turn_share": self.turn_share,
            "crossing_window": CROSSING_WINDOW,
        }
        return spec, inner

    def native_flown(self, switch_ticks: Sequence[int], speeds: Sequence[float], ticks: int) -> None:
        """Takes over what the native runner did in a flight of `ticks` ticks."""
        self.switch_ticks = [int(t) for t in switch_ticks]
        self.speeds = np.asarray(speeds, float).tolist()
        self.index = len(self.switch_ticks)
        self._tick = ticks

    def _advance(self, p: np.ndarray, v: np.ndarray, yaw: float) -> None:
        if self.finished:
            return
        gi = self.sequence[self.index]
        gate = self.track.gates[gi]
        crossed = self._last is not None and crossing(gate, self.track.normals[gi], self._last, p) is not None
        near = (
            self.switch_distance is not None
            and float(np.linalg.norm(p - gate.position)) < self.switch_distance
        )
        if near and not crossed and self.turn_share is not None:
            near = self._early_turn_passes(p, v, yaw)
        if crossed or near:
            self.index += 1
            self.switch_ticks.append(self._tick)

    def _early_turn_passes(self, p: np.ndarray, v: np.ndarray, yaw: float) -> bool:
        """Whether turning toward the next gate of the sequence now still passes the current
        one within `turn_share` of its radius, as the controller predicts the turn (to the
        look-ahead's passing speed there; to a stop at the run-out after the last gate)."""
        gi = self.sequence[self.index]
        gate, gates = self.track.gates[gi], self.track.gates
        if self.index + 1 < len(self.sequence):
            ni = self.sequence[self.index + 1]
            nni = (ni + 1) % len(gates)
            nxt = self.aims[ni]
            speed = float(
                self.controller.passing_speed(
                    p,
                    v,
                    nxt,
                    self.aims[nni],
                    next_speed=self.next_speed,
                    radius=(1.0 - self.inside) * min(gates[ni].radius, gates[nni].radius),
                    yaw=yaw,
                )["speed"]
            )
        else:
            nxt, speed = self.run_out, 0.0
        d = self.controller.turn_crossing(p, v, gate.position, self.track.normals[gi], nxt, speed, yaw)
        share = self.turn_share if self.turn_share is not None else 1.0
        return d is not None and d <= share * gate.radius

    def update(
        self,
        position: Sequence[float],
        velocity: Sequence[float],
        target: Sequence[float] = (0.0, 0.0, 0.0),
        target_speed: float = 0.0,
        yaw: float = 0.0,
    ) -> Any:
        p = np.asarray(position, float)
        self._advance(p, np.asarray(velocity, float), yaw)
        self._last = p
        self._tick += 1
        gates = self.track.gates
        if self.finished:
            # Run out: stop beyond the finish, so the last lap is flown like the others.
            self.speeds.append(0.0)
            return self.controller.update(position, velocity, self.run_out, 0.0, yaw)
        gi = self.sequence[self.index]
        gate = gates[gi]
        aim = self.aims[gi]
        if self.speed == LOOKAHEAD:
            ni = (gi + 1) % len(gates)
            choice = self.controller.passing_speed(
                position,
                velocity,
                aim,
                self.aims[ni],
                next_speed=self.next_speed,
                radius=(1.0 - self.inside) * min(gate.radius, gates[ni].radius),
                yaw=yaw,
                previous=self._previous if self._previous_index == self.index else None,
            )
            speed = float(choice["speed"])
            self._previous, self._previous_index = speed, self.index
        else:
            speed = float(self.speed)
        self.speeds.append(speed)
        return self.controller.update(position, velocity, aim, speed, yaw)


def aim_points(track: Track, inside: float) -> list[tuple[float, float, float]]:
    """Where to aim in each gate: the centre moved `inside` × radius toward the inside of the
    turn (along the bisector of the directions to the previous and the next gate, within the
    gate's plane)."""
    pts = track.positions
    out = []
    for i, (g, n) in enumerate(zip(track.gates, track.normals)):
        c = pts[i]
        a, b = pts[i - 1] - c, pts[(i + 1) % len(pts)] - c
        u = a / np.linalg.norm(a) + b / np.linalg.norm(b)
        u = u - (u @ n) * n
        norm = float(np.linalg.norm(u))
        p = c + inside * g.radius * u / norm if norm > 1e-9 else c
        out.append((float(p[0]), float(p[1]), float(p[2])))
    return out


@dataclass
class GatePass:
    gate: int
    """Index of the gate in the track."""
    time: float
    """When the path crossed the gate's plane [s] (NaN: no crossing near the gate)."""
    distance: float
    """Distance from the centre at the crossing [m] (NaN: none)."""
    passed: bool
    height: float = float("nan")
    """Altitude of the crossing above the gate's centre [m] (NaN: none)."""


@dataclass
class RaceResult:
    name: str
    laps: int
    passes: list[GatePass]
    lap_times: list[float]
    """Each completed lap [s], gate 0 to gate 0."""
    record: FlightRecord | None = field(default=None, repr=False)

    @property
    def missed_gates(self) -> int:
        return sum(not p.passed for p in self.passes)

    @property
    def finished(self) -> bool:
        return len(self.lap_times) == self.laps

    @property
    def lap_time(self) -> float | None:
        """Mean lap time [s] if every lap was completed, else None."""
        return float(np.mean(self.lap_times)) if self.finished else None

    def splits(self, gates: int, lap: int = 1) -> list[float]:
        """Split times [s] of flying lap `lap` (0-based) on a track of `gates` gates: from gate
        i to gate i+1 (the last back to gate 0), from the crossings of their planes (a gate
        missed wide still has one; NaN next to a gate whose plane the path did not cross near
        it); empty if the race did not fly that lap. With every crossing found they sum to
        ``lap_times[lap]``."""
        if gates < 1 or lap < 0 or len(self.lap_times) <= lap:
            return []
        times = [p.time for p in self.passes[lap * gates : (lap + 1) * gates + 1]]
        return [float(b - a) for a, b in zip(times, times[1:])]

    def crossings(self, gates: int, lap: int = 1) -> list[GatePass]:
        """The passes of flying lap `lap` (0-based), gate 1 to gate 0 of the next lap: the
        gate that ends each of :meth:`splits`' legs (empty if the race did not fly that lap)."""
        if gates < 1 or lap < 0 or len(self.lap_times) <= lap:
            return []
        return self.passes[lap * gates + 1 : (lap + 1) * gates + 1]

    def as_dict(self, min_time: float | None = None) -> dict[str, Any]:
        lt = self.lap_time
        return {
            "lap_time": lt,
            "missed_gates": self.missed_gates,
            "ratio_to_min_time": lt / min_time if lt is not None and min_time else None,
        }


def score(
    record: FlightRecord, track: Track, laps: int, switch_ticks: Sequence[int] | None = None, name: str = ""
) -> RaceResult:
    """Judges `record`'s true path through `track` (see the module docs). `switch_ticks` are
    the runner's (record row at which it moved past each gate of the sequence); without them
    (a trajectory follower) each gate is searched for after the previous one's crossing."""
    seq = track.sequence(laps)
    pos = np.asarray(record.position, float)
    t = np.asarray(record.time, float)
    n = len(pos)
    passes: list[GatePass] = []
    last = 0
    for j, gi in enumerate(seq):
        if switch_ticks is None:
            lo, hi = last, n
        elif j >= len(switch_ticks):
            break  # never got past this gate
        else:
            lo = max(switch_ticks[j - 1] - 1, 0) if j > 0 else 0
            hi = min(switch_ticks[j + 1] if j + 1 < len(switch_ticks) else n, n)
        gate, normal = track.gates[gi], track.normals[gi]
        found = GatePass(gi, float("nan"), float("nan"), False)
        c = np.asarray(gate.position, float)
        s = (pos[lo:hi] - c) @ normal
        for i in np.flatnonzero((s[:-1] < 0.0) & (s[1:] >= 0.0)) + lo:
            d = crossing(gate, normal, pos[i], pos[i + 1])
            if d is None:
                continue
            s0, s1 = float((pos[i] - c) @ normal), float((pos[i + 1] - c) @ normal)
            f = s0 / (s0 - s1)
            z = float(pos[i, 2] + f * (pos[i + 1, 2] - pos[i, 2]))
            found = GatePass(gi, float(t[i] + f * (t[i + 1] - t[i])), d, d <= gate.radius, z - float(c[2]))
            last = int(i) + 1
            break
        if switch_ticks is None and not np.isfinite(found.time):
            break  # the follower never came by this gate
        passes.append(found)
    # Lap boundaries: the crossings of gate 0 (the runner's switch when there was none).
    bounds = []
    for j in range(0, len(passes), len(track.gates)):
        p = passes[j]
        if np.isfinite(p.time):
            bounds.append(p.time)
        elif switch_ticks is not None:
            bounds.append(float(t[min(switch_ticks[j], n - 1)]))
    lap_times = [float(b - a) for a, b in zip(bounds, bounds[1:])]
    return RaceResult(name, laps, passes, lap_times[:laps], record)


__all__ = [
    "CROSSING_WINDOW",
    "GREEDY_SPEED",
    "GREEDY_SWITCH",
    "LOOKAHEAD",
    "GatePass",
    "GateRunner",
    "RaceResult",
    "score",
]
