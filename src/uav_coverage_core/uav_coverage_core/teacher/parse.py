"""Checking the teacher's answer before anything moves.

``parse_answer`` finds the JSON object in the reply (the whole text, a code fence, or the first
balanced ``{...}`` inside prose), then validates it against the UAV's action set. Any problem
raises ``AnswerError`` whose ``reason`` says what to fix, in words fit to send back to the LLM.
A hostile answer costs linear time: over ``MAX_ANSWER_CHARS`` it is rejected unread, nested
deeper than ``MAX_DEPTH`` it is rejected before any ``json`` call (no ``RecursionError``), and
the search for an object in prose is one scan plus a bounded number of parses.

Choices, case by case:
- ``uav_id``: must be the integer asked for (a string such as ``"2"`` is rejected).
- ``current_position``: may be left out; when given it must be the UAV's cell.
- ``q_values``: a non-empty list; each cell of the action set exactly once, no other cell
  (cells outside, duplicates and missing cells are rejected, and the answer is not repaired).
- ``score``: an int or float, finite, 0 <= score <= 100. Rejected: strings (also ``"80"``),
  booleans, ``null``, NaN/Infinity, negatives, values above 100.
- ``reason``: a string (missing: empty); cut to ``max_reason_chars``. A reason is data only:
  whatever it says, the move is chosen from the scores alone.
"""
from __future__ import annotations

import json
import math
import re
from typing import Any, Iterable, Optional

from ..planners.base import ActionValues
from ..world.grid import Cell

MAX_REASON_CHARS = 200
MAX_ANSWER_CHARS = 64_000   # a longer answer is rejected unread (a full answer is ~1-12 KB)
MAX_DEPTH = 32              # the answer object nests 4 deep; deeper is rejected unparsed
MAX_CANDIDATES = 32         # fenced blocks, then balanced {...} pieces, tried at most
_FENCE = re.compile(r"```[ \t]*(?:json|JSON)?[ \t]*\r?\n?(.*?)```", re.DOTALL)


class AnswerError(ValueError):
    """The answer cannot be used. ``kind``: a short code (``not_json``, ``wrong_uav``,
    ``bad_cells``, ``bad_score``, ...); ``reason``: what was wrong, fit to send back."""

    def __init__(self, kind: str, reason: str):
        super().__init__(f"{kind}: {reason}")
        self.kind = kind
        self.reason = reason


def _nan_constant(name: str) -> float:
    """``json`` hands NaN/Infinity/-Infinity here; keep them as floats so the check below can
    name the problem."""
    return {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}[name]


def _loads(text: str) -> Any:
    try:
        return json.loads(text, parse_constant=_nan_constant)
    except RecursionError:  # belt and braces: _scan rejects deep nesting before any parse
        raise ValueError("nested too deeply") from None


# A JSON string (possibly unterminated) or one bracket: the only tokens the scan looks at.
_TOKEN = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?|[{}\[\]]', re.DOTALL)


def _scan(text: str) -> tuple[int, list[tuple[int, int]]]:
    """One linear pass over ``text``: the deepest nesting of ``[``/``{`` outside JSON strings
    (the pass stops once it passes ``MAX_DEPTH``), and every balanced ``{...}`` span
    ``(start, end)`` in order of its opening brace."""
    depth = deepest = 0
    opens: list[int] = []
    spans: list[tuple[int, int]] = []
    for m in _TOKEN.finditer(text):
        start = m.start()
        ch = text[start]
        if ch == "{" or ch == "[":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_DEPTH:
                    return deepest, []
            if ch == "{":
                opens.append(start)
        elif ch != '"':
            if depth:
                depth -= 1
            if ch == "}" and opens:
                spans.append((opens.pop(), start + 1))
    spans.sort()
    return deepest, spans


def extract_json(text: str, max_chars: int = MAX_ANSWER_CHARS) -> Any:
    """The JSON value of the answer: the whole text, else the first fenced block that parses,
    else the first balanced ``{...}`` that parses. Raises ``AnswerError('not_json')``; an
    answer over ``max_chars`` characters or nested deeper than ``MAX_DEPTH`` is rejected
    unread (``too_long`` / ``too_deep``). Time is linear in the text's length: one scan,
    then at most ``MAX_CANDIDATES`` parses of disjoint or shallowly nested pieces."""
    if not isinstance(text, str) or not text.strip():
        raise AnswerError("not_json", "the answer was empty; reply with the JSON object only")
    if len(text) > max_chars:
        raise AnswerError("too_long", f"the answer was {len(text)} characters, more than the "
                          f"{max_chars} allowed; reply with the JSON object only and keep "
                          "every reason under 10 words")
    stripped = text.strip()
    deepest, spans = _scan(stripped)
    if deepest > MAX_DEPTH:
        raise AnswerError("too_deep", f"the answer nested brackets more than {MAX_DEPTH} "
                          "deep; reply with the flat JSON object described under "
                          "'Output format'")
    try:
        return _loads(stripped)
    except ValueError:
        pass
    for k, m in enumerate(_FENCE.finditer(stripped)):
        if k >= MAX_CANDIDATES:
            break
        try:
            return _loads(m.group(1).strip())
        except ValueError:
            continue
    for start, end in spans[:MAX_CANDIDATES]:
        try:
            return _loads(stripped[start:end])
        except ValueError:
            continue
    if "{" in stripped:
        raise AnswerError("not_json", "the JSON object was incomplete or malformed (cut off?); "
                          "reply with one complete JSON object and keep reasons short")
    raise AnswerError("not_json", "no JSON object was found; reply with the JSON object only")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _as_cell(v: Any) -> Optional[Cell]:
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_int(x) for x in v):
        return (int(v[0]), int(v[1]))
    return None


def _short(v: Any, n: int = 24) -> str:
    """A value for an error message: numbers as they are, anything else by its type only, so
    nothing the model wrote is echoed back at length."""
    if _is_int(v) or isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return f"a string of {len(v)} characters" if len(v) > n else f"the string {v!r}"
    return "null" if v is None else f"a {type(v).__name__}"


def _fmt(cells: Iterable[Cell], limit: int = 8) -> str:
    cells = list(cells)
    text = ", ".join(f"[{c[0]},{c[1]}]" for c in cells[:limit])
    return text + (f" and {len(cells) - limit} more" if len(cells) > limit else "")


def check_score(v: Any) -> Optional[str]:
    """None when ``v`` is a valid score, else what is wrong with it."""
    if isinstance(v, bool) or v is None or isinstance(v, (str, list, dict)):
        return f"is {_short(v)}, not a number"
    if not isinstance(v, (int, float)):
        return f"is {_short(v)}, not a number"
    if isinstance(v, float) and math.isnan(v):
        return "is NaN"
    if isinstance(v, float) and math.isinf(v):
        return "is infinite"
    if v < 0:
        return f"is {v!r}, below 0"
    if v > 100:
        return f"is {v!r}, above 100"
    return None


def parse_answer(text: str, *, uav_id: int, actions: Iterable[Cell],
                 current: Optional[Cell] = None, source: str = "llm",
                 max_reason_chars: int = MAX_REASON_CHARS,
                 max_answer_chars: int = MAX_ANSWER_CHARS) -> ActionValues:
    """Validate one answer and return its ``ActionValues`` in the order of ``actions``.

    Raises ``AnswerError`` naming every problem found (at most 6)."""
    actions = [tuple(int(x) for x in c) for c in actions]
    data = extract_json(text, max_answer_chars)
    if not isinstance(data, dict):
        raise AnswerError("not_object", f"the answer was a JSON {type(data).__name__}, "
                          "not the JSON object described under 'Output format'")
    if "uav_id" not in data:
        raise AnswerError("wrong_uav", f"uav_id is missing; it must be {uav_id}")
    if not _is_int(data["uav_id"]) or data["uav_id"] != uav_id:
        raise AnswerError("wrong_uav", f"uav_id was {_short(data['uav_id'])}; it must be the "
                          f"integer {uav_id}")
    if current is not None and "current_position" in data:
        pos = _as_cell(data["current_position"])
        if pos != tuple(current):
            raise AnswerError("wrong_position", "current_position was "
                              f"{_short(data['current_position']) if pos is None else _fmt([pos])}"
                              f"; this UAV is at [{current[0]},{current[1]}]")
    q = data.get("q_values")
    if not isinstance(q, list):
        raise AnswerError("no_q_values", "q_values is missing or not a list")
    if not q:
        raise AnswerError("empty", f"q_values was empty; score all {len(actions)} reachable "
                          "cells")

    allowed = set(actions)
    problems: list[str] = []
    kinds: list[str] = []
    seen: dict[Cell, tuple[float, str]] = {}
    outside: list[Cell] = []
    dupes: list[Cell] = []
    flagged: set[Cell] = set()  # cells whose score was rejected (not also reported missing)
    for k, item in enumerate(q):
        if not isinstance(item, dict):
            problems.append(f"q_values[{k}] is {_short(item)}, not an object")
            kinds.append("bad_item")
            continue
        cell = _as_cell(item.get("cell"))
        if cell is None:
            problems.append(f"q_values[{k}].cell is {_short(item.get('cell'))}, not [x, y] "
                            "with two integers")
            kinds.append("bad_cell")
            continue
        bad = check_score(item.get("score"))
        if bad:
            flagged.add(cell)
            problems.append(f"the score of [{cell[0]},{cell[1]}] {bad}; give a number "
                            "from 0 to 100")
            kinds.append("bad_score")
        reason = item.get("reason", "")
        if reason is None:
            reason = ""
        if not isinstance(reason, str):
            problems.append(f"the reason of [{cell[0]},{cell[1]}] is {_short(reason)}, "
                            "not a string")
            kinds.append("bad_reason")
            reason = ""
        if cell not in allowed:
            outside.append(cell)
            continue
        if cell in seen:
            dupes.append(cell)
            continue
        if not bad:
            if len(reason) > max_reason_chars:
                reason = reason[:max_reason_chars - 1] + "\u2026"
            seen[cell] = (float(item["score"]), reason)
    if outside:
        problems.append(f"cells not reachable this step were scored: {_fmt(outside)}")
        kinds.append("outside")
    if dupes:
        problems.append(f"cells were scored more than once: {_fmt(sorted(set(dupes)))}")
        kinds.append("duplicate")
    missing = [c for c in actions if c not in seen and c not in flagged]
    if missing:
        problems.append(f"{len(missing)} reachable cells were not scored: {_fmt(missing)}")
        kinds.append("missing")
    if problems:
        raise AnswerError(kinds[0], "; ".join(problems[:6]))
    return ActionValues(uav_id, tuple(actions), tuple(seen[c][0] for c in actions),
                        tuple(seen[c][1] for c in actions), source)
