"""Race tracks: gates in order, each a disc the path must cross.

A gate has a centre, a radius and a passing direction (the disc's normal). It is passed when
the path crosses the gate's plane in the passing direction within the radius; a crossing
farther out (within :data:`CROSSING_WINDOW` radii) is a missed gate. Without an explicit
direction a gate is passed along the bisector of its incoming and outgoing legs.

Built in (z up, metres; each a loop, started at rest at the last gate so every lap is flying):

* ``circle`` — the paper's §6.4 circle: 8 gates on a 2.5 m radius at 1.5 m;
* ``figure-eight`` — 12 gates on a 4 m × 2 m lemniscate at 1.5 m;
* ``gates`` — 8 gates with climbs and descents of 1–1.5 m and a split-S-like hairpin (a
  reversal of ~165° with a 1.5 m drop).

User tracks come from TOML::

    name = "hairpin"
    radius = 0.5            # default radius of every gate [m]
    start = [0, 0, 1.5]     # optional: at rest here (default: the last gate)

    [[gate]]
    position = [3, 0, 1.5]
    [[gate]]
    position = [3, 3, 2.0]
    direction = [-1, 0, 0]  # optional passing direction
    radius = 0.7            # optional

An explicit direction with the previous gate past the disc along it, or the next one before
it, warns (``UserWarning``): the path can pass it that way only by looping around it.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import inputs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DEFAULT_RADIUS = 0.5
"""Gate radius [m] of the built-in tracks."""
CROSSING_WINDOW = 3.0
"""A plane crossing farther than this many radii from the centre is not this gate (a loop
track crosses every gate's plane elsewhere too)."""
MAX_GATES = 1000


@dataclass(frozen=True)
class Gate:
    position: tuple[float, float, float]
    """Centre [m] (world frame, z up)."""
    radius: float = DEFAULT_RADIUS
    """The path must cross within this distance of the centre [m]."""
    direction: tuple[float, float, float] | None = None
    """Passing direction (normalised; None: the bisector of the legs in and out)."""


@dataclass
class Track:
    name: str
    gates: list[Gate]
    start: tuple[float, float, float] | None = None
    """Start, at rest [m] (None: the last gate's centre)."""
    normals: np.ndarray = field(init=False, repr=False)
    """(n, 3) unit passing direction of each gate."""

    def __post_init__(self) -> None:
        if len(self.gates) < 2:
            raise ValueError(f"track {self.name!r}: needs at least 2 gates, got {len(self.gates)}")
        if len(self.gates) > MAX_GATES:
            raise ValueError(f"track {self.name!r}: at most {MAX_GATES} gates, got {len(self.gates)}")
        pts = self.positions
        for i, g in enumerate(self.gates):
            if not (math.isfinite(g.radius) and 0 < g.radius <= 100):
                raise ValueError(f"gate[{i}].radius must be in (0, 100] m, got {g.radius}")
            nxt = pts[(i + 1) % len(pts)]
            if np.linalg.norm(nxt - pts[i]) < 1e-6:
                raise ValueError(f"gate[{i}] and gate[{(i + 1) % len(pts)}] are at the same place")
        n = np.empty((len(pts), 3))
        for i, g in enumerate(self.gates):
            if g.direction is not None:
                d = np.asarray(g.direction, float)
                if not (d.shape == (3,) and np.all(np.isfinite(d)) and np.linalg.norm(d) > 1e-9):
                    raise ValueError(f"gate[{i}].direction must be a non-zero 3-vector, got {g.direction!r}")
            else:
                into = pts[i] - pts[i - 1]
                out = pts[(i + 1) % len(pts)] - pts[i]
                d = into / np.linalg.norm(into) + out / np.linalg.norm(out)
                if np.linalg.norm(d) < 1e-6:  # an exact reversal: pass along the way in
                    d = into
            n[i] = d / np.linalg.norm(d)
            if g.direction is not None:
                self._warn_if_looped(i, n[i], pts)
        self.normals = n
        if self.start is not None:
            self.start = inputs.vec3("start", list(self.start))

    def _warn_if_looped(self, i: int, normal: np.ndarray, pts: np.ndarray) -> None:
        """Warns when gate `i`'s explicit passing direction has the previous gate on its exit
        side or the next one on its entry side: a path between them crosses it in that direction
        only by flying around it (intended, a loop; a typo, every controller misses it)."""
        c = pts[i]
        prev, nxt = (i - 1) % len(pts), (i + 1) % len(pts)
        sides = [(f"gate[{prev}] is past it", float((pts[prev] - c) @ normal) > 0.0)]
        sides.append((f"gate[{nxt}] is before it", float((pts[nxt] - c) @ normal) < 0.0))
        for why, bad in sides:
            if bad:
                warnings.warn(
                    f"track {self.name!r}: gate[{i}].direction {tuple(float(x) for x in normal)}: "
                    f"{why} along that direction, so the path must loop around the gate to pass it",
                    UserWarning,
                    stacklevel=3,
                )

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) gate centres [m]."""
        return np.array([g.position for g in self.gates], dtype=float)

    @property
    def radii(self) -> np.ndarray:
        return np.array([g.radius for g in self.gates], dtype=float)

    @property
    def start_position(self) -> tuple[float, float, float]:
        p = self.start if self.start is not None else self.gates[-1].position
        return (float(p[0]), float(p[1]), float(p[2]))

    def length(self) -> float:
        """Length of the polygon through the gates [m] (one lap)."""
        pts = self.positions
        return float(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1).sum())

    def sequence(self, laps: int) -> list[int]:
        """The gates of a race of `laps` laps in order: every lap starts and ends at gate 0."""
        if laps < 1:
            raise ValueError(f"laps must be >= 1, got {laps}")
        n = len(self.gates)
        return [i % n for i in range(laps * n + 1)]


def crossing(gate: Gate, normal: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> float | None:
    """Where the segment p0 → p1 crosses the gate's plane in the passing direction: the
    distance from the centre [m], or None (no crossing, or outside the crossing window)."""
    c = np.asarray(gate.position, float)
    s0, s1 = float((p0 - c) @ normal), float((p1 - c) @ normal)
    if not (s0 < 0.0 <= s1):
        return None
    f = s0 / (s0 - s1)
    hit = p0 + f * (p1 - p0)
    d = float(np.linalg.norm(hit - c))
    return d if d <= CROSSING_WINDOW * gate.radius else None


def circle(
    radius: float = 2.5, n: int = 8, altitude: float = 1.5, gate_radius: float = DEFAULT_RADIUS
) -> Track:
    """The paper's circle (§6.4): `n` gates, counter-clockwise from (radius, 0)·R(2π/n)."""
    gates = [
        Gate((radius * math.cos(a), radius * math.sin(a), altitude), gate_radius)
        for a in (2 * math.pi * (i + 1) / n for i in range(n))
    ]
    return Track("circle", gates)


def figure_eight(
    width: float = 4.0,
    height: float = 2.0,
    n: int = 12,
    altitude: float = 1.5,
    gate_radius: float = DEFAULT_RADIUS,
) -> Track:
    """A lemniscate of Gerono, x = w·sin t, y = h·sin t·cos t·2 (|y| ≤ h), with gates off
    the crossing point."""
    gates = []
    for i in range(n):
        t = 2 * math.pi * (i + 0.5) / n
        gates.append(
            Gate((width * math.sin(t), 2 * height * math.sin(t) * math.cos(t), altitude), gate_radius)
        )
    return Track("figure-eight", gates)


def gate_track(gate_radius: float = DEFAULT_RADIUS) -> Track:
    """Eight gates with height changes and a split-S-like hairpin between gates 3 and 4."""
    pts = [
        (-4.0, 0.0, 1.5),
        (0.0, -1.0, 1.5),
        (4.0, -0.5, 2.5),  # climb
        (6.0, 1.5, 2.5),
        (3.5, 1.5, 1.0),  # the hairpin: back and down 1.5 m
        (0.0, 3.0, 1.0),
        (-3.5, 3.5, 2.0),  # climb
        (-5.5, 2.0, 2.0),
    ]
    return Track("gates", [Gate(p, gate_radius) for p in pts])


TRACKS: dict[str, Callable[[], Track]] = {"circle": circle, "figure-eight": figure_eight, "gates": gate_track}

RANDOM_PREFIX = "random:"
"""``get("random:SEED")`` is :func:`random_track` of that seed."""


def random_track(seed: int, gate_radius: float = DEFAULT_RADIUS) -> Track:
    """A seeded random track, for racing where nothing was tuned: 6–9 gates as a random walk
    (each leg 2–4 m long, turning by up to ±2 rad from the last, at 1–2.5 m altitude), closed
    back to the first gate; passing directions the bisectors. The walk is numpy's PCG64 of
    `seed` (non-negative), so a seed is the same track everywhere."""
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63):
        raise ValueError(f"random track: the seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(seed)
    n = int(rng.integers(6, 10))
    x, y, heading = 0.0, 0.0, 0.0
    pts: list[tuple[float, float, float]] = []
    for _ in range(n):
        heading += float(rng.uniform(-2.0, 2.0))
        d = float(rng.uniform(2.0, 4.0))
        x, y = x + d * math.cos(heading), y + d * math.sin(heading)
        pts.append((x, y, float(rng.uniform(1.0, 2.5))))
    return Track(f"random-{seed}", [Gate(q, gate_radius) for q in pts])


def from_dict(d: dict[str, Any], default_name: str = "track") -> Track:
    d = inputs.table("track", d)
    unknown = set(d) - {"name", "radius", "start", "gate"}
    if unknown:
        raise ValueError(f"unknown keys {sorted(unknown)} (known: name, radius, start, gate)")
    name = d.get("name", default_name)
    if not isinstance(name, str):
        raise ValueError(f"name: expected a string, got {name!r:.40}")
    radius = inputs.number("radius", d.get("radius", DEFAULT_RADIUS))
    raw = d.get("gate")
    if not isinstance(raw, list):
        raise ValueError("expected [[gate]] tables, each with a position")
    gates = []
    for i, g in enumerate(raw):
        g = inputs.table(f"gate[{i}]", g)
        extra = set(g) - {"position", "direction", "radius"}
        if extra:
            raise ValueError(f"gate[{i}]: unknown keys {sorted(extra)} (known: position, direction, radius)")
        if "position" not in g:
            raise ValueError(f"gate[{i}]: needs a position")
        direction = inputs.vec3(f"gate[{i}].direction", g["direction"]) if "direction" in g else None
        gates.append(
            Gate(
                inputs.vec3(f"gate[{i}].position", g["position"]),
                inputs.number(f"gate[{i}].radius", g.get("radius", radius)),
                direction,
            )
        )
    start = inputs.vec3("start", d["start"]) if "start" in d else None
    return Track(name, gates, start)


def load(path: str | os.PathLike[str]) -> Track:
    """A track from a TOML file (see the module docs); errors name the file and field."""
    p = Path(path)
    try:
        d = tomllib.loads(p.read_text())
    except OSError as e:
        raise ValueError(f"{p}: cannot read: {e.strerror or e}") from e
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{p}: invalid TOML: {e}") from e
    try:
        return from_dict(d, default_name=p.stem)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from e


def get(spec: str) -> Track:
    """A built-in track by name, ``random:SEED`` (:func:`random_track`), or a TOML file's."""
    if spec in TRACKS:
        return TRACKS[spec]()
    if spec.startswith(RANDOM_PREFIX):
        seed = spec[len(RANDOM_PREFIX) :]
        if not seed.isdigit():
            raise ValueError(f"random track: expected random:SEED with a non-negative integer, got {spec!r}")
        return random_track(int(seed))
    if spec.endswith(".toml") or os.path.sep in spec or Path(spec).exists():
        return load(spec)
    raise ValueError(f"unknown track {spec!r}; built in: {', '.join(TRACKS)}, random:SEED, or a .toml file")


def gate_lines(track: Track) -> list[tuple[np.ndarray, np.ndarray]]:
    """For a top view: each gate's disc seen from above, as a segment (end, end)."""
    out = []
    for g, n in zip(track.gates, track.normals):
        side = np.array([-n[1], n[0], 0.0])
        norm = np.linalg.norm(side)
        side = side / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
        c = np.asarray(g.position, float)
        out.append((c - g.radius * side, c + g.radius * side))
    return out
