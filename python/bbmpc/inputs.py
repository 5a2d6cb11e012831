"""Strict reading of what users type or write: numbers from TOML/JSON files, output paths,
bounded CLI numbers. One place, so maneuver files, transition files, the CLI and the campaign
CSV refuse bad input the same way: a ``ValueError`` whose message names the field."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any, Callable


def number(name: str, value: Any) -> float:
    """A finite real from a file: an int or a float, not a bool (TOML's ``true`` is not
    1.0), not a string, not an int too large for a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name}: expected a number, got {type(value).__name__} {value!r:.40}")
    try:
        x = float(value)
    except OverflowError as e:
        raise ValueError(f"{name}: the number is too large") from e
    if not math.isfinite(x):
        raise ValueError(f"{name}: expected a finite number, got {x}")
    return x


def vec3(name: str, value: Any) -> tuple[float, float, float]:
    """Three finite numbers (a list or tuple)."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{name}: expected 3 numbers, got {value!r:.60}")
    return (number(f"{name}[0]", value[0]), number(f"{name}[1]", value[1]), number(f"{name}[2]", value[2]))


def table(name: str, value: Any) -> dict[str, Any]:
    """A TOML table / JSON object."""
    if not isinstance(value, dict):
        raise ValueError(f"{name}: expected a table of keys, got {type(value).__name__}")
    return value


def writable(path: str | os.PathLike[str]) -> None:
    """Checks, before any work, that `path` can be written: its directory exists and is
    writable, and it is not a directory itself."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ValueError(f"{p}: is a directory")
    if not parent.is_dir():
        raise ValueError(f"{p}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{p}: not writable")


def bounded(kind: Callable[[str], Any], lo: float, hi: float, unit: str = "") -> Callable[[str], Any]:
    """An argparse type: `kind` (int or float) within [lo, hi]; a one-line usage error."""

    def parse(text: str) -> Any:
        try:
            x = kind(text)
        except (ValueError, OverflowError) as e:
            raise argparse.ArgumentTypeError(f"expected {kind.__name__}, got {text!r}") from e
        if not (isinstance(x, int) or math.isfinite(x)) or not lo <= x <= hi:
            raise argparse.ArgumentTypeError(f"{text} is outside {lo:g}..{hi:g}{' ' + unit if unit else ''}")
        return x

    parse.__name__ = kind.__name__
    return parse
