"""The CLI's argument types and its output folder, shared by ``run``, ``collect`` and
``bench``: each bad value gets a message naming what to give."""
from __future__ import annotations

import argparse
from pathlib import Path

from uav_coverage_core.swarm_rules import DEADLINE_RANGE_S

from .errors import CliError


def _at_least(minimum: int):
    """An argparse ``type``: a whole number >= ``minimum``, else a message saying so."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value
    return parse


_non_negative = _at_least(0)
_positive = _at_least(1)


def _seconds_in(lo: float, hi: float):
    """An argparse ``type``: seconds in [lo, hi], else a message saying so."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be {lo:g}..{hi:g} seconds, got {value:g}")
        return value
    return parse


_seconds = _seconds_in(0.0, 3600.0)
_deadline = _seconds_in(*DEADLINE_RANGE_S)      # sim_node's intent_deadline_s range
_step_period = _seconds_in(0.0, 60.0)    # sim_node's step_period_s range


def out_dir(text: str) -> Path:
    """``--out``: the folder, made when missing (CliError: a file, not writable)."""
    from . import run_checks
    run_checks.check_out_text(text)
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} is a file; give a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot create the output folder {out}: {e.strerror or e}") from None
    run_checks.check_writable(out)
    return out
