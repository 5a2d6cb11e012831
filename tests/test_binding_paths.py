"""The binding's fast path (contiguous float64 arrays, tuples and lists of floats) and its
checked path (anything else) give the same commands, and bad input still names itself."""

from __future__ import annotations

import numpy as np
import pytest

import bbmpc
from bbmpc.presets import default_vehicle

STATES = [
    ((0.0, 0.0, 1.5), (0.0, 0.0, 0.0)),
    ((1.2, -0.4, 1.6), (2.5, -1.0, 0.1)),
    ((3.9, 2.9, 1.5), (0.2, 0.1, 0.0)),
]
TARGET = (4.0, 3.0, 1.5)


def commands(convert) -> list[tuple[float, ...]]:
    c = bbmpc.Controller(default_vehicle(), estimation=True)
    out = []
    for p, v in STATES:
        cmd = c.update(convert(p), convert(v), convert(TARGET), 0.0, 0.0, convert((0.1, -0.05)))
        out.append((cmd.pitch, cmd.roll, cmd.thrust, cmd.eta))
    return out


CONVERSIONS = {
    "tuple": tuple,
    "list": list,
    "float64 array": lambda x: np.array(x, dtype=np.float64),
    "float32 array (checked path)": lambda x: np.array(x, dtype=np.float32),
    "strided view": lambda x: np.repeat(np.array(x, dtype=np.float64), 2)[::2],
    "numpy scalars in a list": lambda x: [np.float64(e) for e in x],
    "ints and floats (checked path)": lambda x: [int(e) if float(e).is_integer() else e for e in x],
    "generator (checked path)": lambda x: (e for e in x),
}


@pytest.mark.parametrize("name", list(CONVERSIONS))
def test_every_path_gives_the_same_commands(name: str) -> None:
    ref = commands(tuple)
    got = commands(CONVERSIONS[name])
    # float32 rounds the inputs: the same to its precision; every other path exactly.
    tol = 1e-4 if "float32" in name else 0.0
    np.testing.assert_allclose(np.array(got), np.array(ref), rtol=0, atol=tol)


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros(4), "position: expected 3 components, got 4"),
        ((0.0, 0.0), "position: expected 3 components, got 2"),
        ([0.0, "x", 1.0], "position[1]: expected a real number, got a str"),
        ((0.0, True, 1.0), "position[1]: expected a real number, got a bool"),
        (np.array([0.0, 1j, 1.0]), "position[0]: expected a real number, got a complex"),
    ],
)
def test_bad_vectors_are_named_and_change_nothing(bad: object, message: str) -> None:
    c = bbmpc.Controller(default_vehicle())
    before = c.update((0.0, 0.0, 1.5), (0.0, 0.0, 0.0), TARGET)
    with pytest.raises(bbmpc.BbmpcError, match=message.replace("[", r"\[").replace("]", r"\]")):
        c.update(bad, (0.0, 0.0, 0.0), TARGET)
    again = bbmpc.Controller(default_vehicle())
    again.update((0.0, 0.0, 1.5), (0.0, 0.0, 0.0), TARGET)
    after, ref = (
        c.update(STATES[1][0], STATES[1][1], TARGET),
        again.update(STATES[1][0], STATES[1][1], TARGET),
    )
    assert (after.pitch, after.roll, after.thrust) == (ref.pitch, ref.roll, ref.thrust)
    assert before.phase == "accelerate"
