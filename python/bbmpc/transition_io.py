"""Reading and writing transition-compensation coefficients (TOML or JSON).

File layout (each set is three rows ``[xi0, xi_dTheta, xi_vi]`` for dt [s], dy [m], dv [m/s])::

    [forward]
    dt = [0.29214, -0.029929, -0.011755]
    dy = [0.18533, 0.11240, 0.15589]
    dv = [-0.13115, 0.58683, -0.094136]
    [backward]
    ...
    [sideways]
    ...
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

from . import inputs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SETS = ("forward", "backward", "sideways")
ROWS = ("dt", "dy", "dv")


def _parse(path: Path) -> dict[str, Any]:
    text = path.read_bytes()
    if path.suffix.lower() == ".json":
        data = json.loads(text)
        if not isinstance(data, dict):
            raise ValueError(f"{path}: expected an object with forward, backward, sideways")
        return data
    return tomllib.loads(text.decode())


def load_regression(path: str | os.PathLike[str]) -> dict[str, list[list[float]]]:
    """Load ``{"forward": 3x3, "backward": 3x3, "sideways": 3x3}`` from TOML or JSON."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"transition file not found: {p}")
    try:
        data = _parse(p)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{p}: not valid TOML/JSON: {e}") from e
    out: dict[str, list[list[float]]] = {}
    for s in SETS:
        if s not in data:
            raise ValueError(f"{p}: missing section [{s}]")
        rows = []
        for r in ROWS:
            row = data[s].get(r) if isinstance(data[s], dict) else None
            if not isinstance(row, list) or len(row) != 3:
                raise ValueError(f"{p}: [{s}].{r} must be a list of 3 numbers")
            rows.append([inputs.number(f"{p}: [{s}].{r}[{i}]", x) for i, x in enumerate(row)])
        out[s] = rows
    return out


def save_regression(path: str | os.PathLike[str], sets: dict[str, list[list[float]]]) -> None:
    """Write coefficients as TOML (``.toml``) or JSON (anything else)."""
    p = Path(path)
    if p.suffix.lower() == ".toml":
        lines = []
        for s in SETS:
            lines.append(f"[{s}]")
            for r, row in zip(ROWS, sets[s]):
                lines.append(f"{r} = [{', '.join(repr(float(x)) for x in row)}]")
            lines.append("")
        p.write_text("\n".join(lines))
    else:
        p.write_text(
            json.dumps({s: {r: list(map(float, row)) for r, row in zip(ROWS, sets[s])} for s in SETS})
        )
