"""Flight records: every control tick of a flight, saved and loaded as NPZ or CSV."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

PHASES = {"accelerate": 0, "brake": 1, "hold": 2}
"""Phase codes of :attr:`FlightRecord.phase` (−1: a controller without phases)."""


def phase_code(phase: Any) -> int:
    """The record code of a command's ``phase`` attribute (−1 if absent or unknown)."""
    return PHASES.get(phase, -1) if isinstance(phase, str) else -1


@dataclass
class FlightRecord:
    """A flight sampled at every control tick. Arrays are (N,) or (N, 3)."""

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    """Actual (roll, pitch, yaw) [rad]."""
    command: np.ndarray
    """Commanded (pitch, roll, thrust) [rad, rad, N]."""
    eta: np.ndarray
    phase: np.ndarray
    """0 accelerate, 1 brake, 2 hold, −1 unknown (controllers without phases)."""
    target: np.ndarray
    waypoint: np.ndarray
    """Index of the active waypoint."""
    meta: dict[str, Any] = field(default_factory=dict)

    COLUMNS = ("time", "position", "velocity", "attitude", "command", "eta", "phase", "target", "waypoint")

    def save(self, path: str | os.PathLike[str]) -> None:
        """Save as ``.npz`` or ``.csv`` (chosen by the suffix)."""
        p = Path(path)
        if p.suffix == ".npz":
            np.savez_compressed(p, **{c: getattr(self, c) for c in self.COLUMNS})
        elif p.suffix == ".csv":
            with p.open("w", newline="") as f:
                w = csv.writer(f)
                w.writerow(self._csv_header())
                for row in self._csv_rows():
                    w.writerow(row)
        else:
            raise ValueError(f"unknown record format {p.suffix!r}: use .npz or .csv")

    def _csv_header(self) -> list[str]:
        h = ["time"]
        for c, names in (
            ("position", "xyz"),
            ("velocity", "xyz"),
            ("attitude", ("roll", "pitch", "yaw")),
            ("command", ("pitch", "roll", "thrust")),
            ("target", "xyz"),
        ):
            h += [f"{c}_{n}" for n in names]
        return h + ["eta", "phase", "waypoint"]

    def _csv_rows(self) -> np.ndarray:
        return np.column_stack(
            [
                self.time,
                self.position,
                self.velocity,
                self.attitude,
                self.command,
                self.target,
                self.eta,
                self.phase,
                self.waypoint,
            ]
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> FlightRecord:
        p = Path(path)
        if p.suffix == ".npz":
            with np.load(p) as d:
                missing = [c for c in cls.COLUMNS if c not in d]
                if missing:
                    raise ValueError(f"{p}: not a flight record (missing {missing})")
                return cls(**{c: d[c] for c in cls.COLUMNS})
        if p.suffix == ".csv":
            a = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
            if a.shape[1] != 19:
                raise ValueError(f"{p}: expected 19 columns, got {a.shape[1]}")
            return cls(
                time=a[:, 0],
                position=a[:, 1:4],
                velocity=a[:, 4:7],
                attitude=a[:, 7:10],
                command=a[:, 10:13],
                target=a[:, 13:16],
                eta=a[:, 16],
                phase=a[:, 17].astype(int),
                waypoint=a[:, 18].astype(int),
            )
        raise ValueError(f"unknown record format {p.suffix!r}: use .npz or .csv")
