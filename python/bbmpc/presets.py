"""The reference vehicle and maneuver sets the experiments and the CLI share."""

from __future__ import annotations

import math

from ._bbmpc import Vehicle

PAPER_SET = ("forward", "backward", "sideways", "forward-sideways", "forward-up", "forward-down")
"""The paper's step maneuvers (Table 2)."""

TABLE3_SET = ("forward", "backward", "sideways", "forward-sideways")
"""The maneuvers of the paper's Table 3."""


def default_vehicle(max_tilt_deg: float = 30.0) -> Vehicle:
    """A Bebop-sized vehicle: 0.42 kg, Cd 0.56 N·s/m (k = 1.33 /s), 30° tilt limit."""
    return Vehicle(mass=0.42, drag_coefficient=0.56, max_tilt=math.radians(max_tilt_deg))
