"""Checks of command-line values shared by every ``tdplay`` command, made before any work starts.

- argparse types for numbers: ``SEED`` (a non-negative integer, as numpy's SeedSequence needs),
  ``at_least(n)`` for counts, ``seconds(...)`` for finite times, ``side(...)`` for the human's side;
  a value they refuse is reported as one line by ``Parser``.
- ``out_dir`` / ``out_file``: an ``--out`` folder or file that could not be written (a file where a
  folder is wanted, a folder where a file is wanted, a file standing in the path, no permission) is
  refused before any game is played, so nothing is computed for nothing and nothing is written.
"""
from __future__ import annotations

import argparse
import math
import os
from typing import Callable, Sequence

from engine.game import TdplayError


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage stays available through --help)."""

    def error(self, message: str):
        raise TdplayError(f"{message} (see --help)")


def at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (argparse words a non-integer as 'invalid int value')."""
    def conv(text: str) -> int:
        value = int(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        return value
    conv.__name__ = "int"
    return conv


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"a seed is a non-negative integer, got {value}")
    return value


_seed.__name__ = "int"
SEED = _seed
COUNT = at_least(1)


def seconds(positive: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number of seconds, > 0 if ``positive`` else >= 0."""
    def conv(text: str) -> float:
        value = float(text)
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            raise argparse.ArgumentTypeError(f"must be a number of seconds {'> 0' if positive else '>= 0'}, "
                                             f"got {text!r}")
        return value
    conv.__name__ = "float"
    return conv


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0 (a step, a scale)."""
    value = float(text)
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
    return value


positive_number.__name__ = "float"


def side(*names: Sequence[str]) -> Callable[[str], int]:
    """An argparse type for the human's side: ``0``, ``1`` ... or one of each seat's names
    (``side(("black", "b"), ("white", "w"))`` reads ``white`` and ``W`` as 1)."""
    def conv(text: str) -> int:
        t = text.strip().lower()
        if t.isdigit() and int(t) < len(names):
            return int(t)
        for seat, aliases in enumerate(names):
            if t in (a.lower() for a in aliases):
                return seat
        shown = ", ".join(f"{seat} or {aliases[0]}" for seat, aliases in enumerate(names))
        raise argparse.ArgumentTypeError(f"expected {shown}, got {text!r}")
    conv.__name__ = "side"
    return conv


def _nearest_existing(path: str) -> str:
    p = os.path.abspath(path)
    while not os.path.exists(p):
        parent = os.path.dirname(p)
        if parent == p:
            break
        p = parent
    return p


def _writable_folder(folder: str, path: str, option: str) -> None:
    base = _nearest_existing(folder)
    if not os.path.isdir(base):
        raise TdplayError(f"{option} {path}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise TdplayError(f"{option} {path}: cannot write in {base} (permission denied)")


def out_dir(path: str, option: str = "--out") -> str:
    """``path`` if it is, or can be made, a writable folder; TdplayError saying why not otherwise."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise TdplayError(f"{option} {path} is a file, not a folder")
    _writable_folder(path, path, option)
    return path


def out_file(path: str, option: str = "--out") -> str:
    """``path`` if a file can be written there (the writer creates its folder if missing)."""
    if os.path.isdir(path):
        raise TdplayError(f"{option} {path} is a folder; give a file name")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise TdplayError(f"{option} {path}: the file is not writable (permission denied)")
    _writable_folder(os.path.dirname(os.path.abspath(path)), path, option)
    return path
