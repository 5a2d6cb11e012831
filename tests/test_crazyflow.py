"""The Crazyflow adapter (skipped where Crazyflow is not installed: it is the optional
``[crazyflow]`` extra, JAX and MuJoCo, not in CI; run in a venv with it)."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("crazyflow")
# MuJoCo and JAX warn about their own internals (spec prefixes, deprecations) on import.
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")

import bbmpc  # noqa: E402
from bbmpc import crazyflow_sim as cs  # noqa: E402
from bbmpc import maneuvers as mv  # noqa: E402
from bbmpc.metrics import record_arrival_metrics  # noqa: E402


class Hold:
    """A fixed (pitch, roll) command at hover thrust."""

    def __init__(self, pitch: float, roll: float) -> None:
        self.pitch, self.roll = pitch, roll
        self.thrust = cs.world().hover_command / (math.cos(pitch) * math.cos(roll))

    def update(self, *a: object) -> Hold:
        return self

    def reset(self) -> None:
        pass


@pytest.mark.parametrize(
    ("pitch", "roll", "axis", "sign"), [(0.2, 0, 0, 1), (-0.2, 0, 0, -1), (0, 0.2, 1, 1), (0, -0.2, 1, -1)]
)
def test_our_pitch_and_roll_accelerate_toward_plus_x_and_plus_y(pitch, roll, axis, sign):
    rec = cs.fly(Hold(pitch, roll), mv.point_to_point("hold", (0, 0, 5), (0, 0, 5)), duration=0.5)
    v = rec.velocity[-1]
    assert sign * v[axis] > 0.3 and abs(v[1 - axis]) < 0.05
    # The attitude the adapter reports is ours: the held tilt, times the loop's static gain
    # divided away by the adapter.
    att = rec.attitude[-1]
    assert att[1] == pytest.approx(pitch, abs=0.02) and att[0] == pytest.approx(roll, abs=0.02)


def test_identification_recovers_the_crazyflow_model():
    idn = cs.identified()
    a = idn.attitude
    # Crazyflow's own so_rpy parameters for cf21B_500 (rpy_coef, cmd_rpy_coef): ωn ≈ 12.5, ζ ≈ 0.65,
    # static gain ≈ 0.89; mass / thrust scale 0.0434 / 0.959 kg.
    assert a.natural_frequency == pytest.approx(12.5, rel=0.03)
    assert a.damping == pytest.approx(0.65, rel=0.03)
    assert a.static_gain == pytest.approx(0.894, rel=0.02)
    assert idn.mass == pytest.approx(0.0434 / 0.9595, rel=0.02)


def test_the_compensated_controller_arrives_without_overshoot():
    idn = cs.identified()
    veh = idn.vehicle(math.radians(30), g=9.81)
    ctrl = bbmpc.Controller(veh, transition=idn.transition(), dt=1 / cs.RATE)
    m = mv.get("forward")
    met = record_arrival_metrics(cs.fly(ctrl, m, duration=4.0), m.start, m.target.position)
    assert met.arrival_time < 2.3 and met.overshoot < 0.05 and met.final_error < 0.05
