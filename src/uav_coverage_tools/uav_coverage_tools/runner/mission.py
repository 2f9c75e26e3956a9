"""What every way of flying a mission shares (headless, ``--ros``, the CLI, benchmarks): the
scenario with its overrides, the simulator's arrival timeout, and the one-line reports.

The runners import this, never the CLI; ``cli.cmd_run`` imports it too and turns
``MissionInputError`` into its one-line ``CliError`` (exit 2).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

ARRIVAL_TIMEOUT_S = 30.0   # [s] --wait-for-arrival: the simulator's arrival_timeout_s


class MissionInputError(ValueError):
    """A scenario the mission cannot be flown with; the message says what to fix."""


def load_mission_scenario(path, seed: Optional[int] = None, max_steps: Optional[int] = None,
                          decision_order: Optional[str] = None):
    """The scenario of file ``path`` with the ``seed`` / ``max_steps`` / ``decision_order``
    overrides applied (None: the file's); MissionInputError naming the file or the field."""
    path = Path(path)
    if path.is_dir():
        raise MissionInputError(f"--scenario {path} is a directory: give a scenario YAML file, "
                                "e.g. scenarios/demo.yaml")
    if not path.is_file():
        raise MissionInputError(f"scenario file not found: {path} (--scenario needs an "
                                "existing YAML file)")
    try:
        from uav_coverage_core.scenario.loader import load_scenario
    except ImportError as e:
        raise MissionInputError(f"the scenario loader is unavailable: {e}") from None
    try:
        scenario = load_scenario(path)
    except ValueError as e:  # ScenarioError names the field and the reason
        raise MissionInputError(str(e)) from None
    return scenario.with_overrides(seed=seed, max_steps=max_steps,
                                   decision_order=decision_order)


def teacher_line(t: dict) -> str:
    """One line of a mission's teacher sums (``teacher.factory.teacher_report``)."""
    b = t.get("backend") or {}
    return (f"teacher {b.get('backend')} ({b.get('model')}): {t.get('calls', 0)} calls "
            f"({t.get('cache_hits', 0)} cached, {t.get('failed_calls', 0)} more failed; "
            f"{t.get('attempts', 0)} HTTP tries), {t.get('input_tokens', 0)} input + "
            f"{t.get('output_tokens', 0)} output tokens, ${t.get('dollars', 0.0):.4f}, "
            f"{t.get('seconds', 0.0):.1f} s; {t.get('fallbacks', 0)} fallbacks, "
            f"{t.get('corrections', 0)} corrections"
            + (f"; the circuit breaker opened {t['breaker_openings']} time"
               f"{'s' if t['breaker_openings'] != 1 else ''} and the fallback "
               f"decided {t.get('breaker_open_decisions', 0)} decisions without asking"
               if t.get("breaker_openings") else ""))


def report_line(data: dict) -> str:
    """One line: who flew what, steps to tau against the lower bound, violations."""
    bad = sum(data["violations"].values())
    head = f"{data['policy']} on {data['scenario']} (seed {data['seed']}, {data['uavs']} UAVs): "
    if data["reached"]:
        head += (f"reached tau={data['threshold']:g} in {data['steps']} steps "
                 f"(lower bound {data['lower_bound']})")
    else:
        head += (f"did not reach tau={data['threshold']:g} in {data['steps_run']} steps "
                 f"(final coverage {below(data['final_coverage'], data['threshold'])}, "
                 f"lower bound {data['lower_bound']})")
        vanished = data.get("free_area_vanished")
        if vanished:
            head += (f": the free area vanished under transient obstacles ({len(vanished)} "
                     f"steps, first at step {vanished[0]}), which never counts as tau")
    return head + f", {bad} violations"


def below(coverage: float, threshold: float) -> str:
    """``coverage`` with 3 decimals, or with as many more as it takes to read below
    ``threshold`` when it is below (0.98999 under tau 0.99, never a rounded 0.990)."""
    if coverage < threshold:
        for digits in range(3, 10):
            if round(coverage, digits) < threshold:
                return f"{coverage:.{digits}f}"
        return f"{math.floor(coverage * 1e9) / 1e9:.9f}"
    return f"{coverage:.3f}"
