"""How long checking one teacher answer takes on hostile answers (issue 15, items 2 and 4).

For n = 5,000 .. 60,000 it times ``teacher.parse.extract_json`` on: n ``{`` (was 0.9 / 3.5 /
14.3 s at 5k / 10k / 20k: quadratic), n ``[``, n/8 broken objects ``{"a": }``, and pieces
nested 30 deep; then ``parse_answer`` on a valid answer and on a 45 KB reply (once 148 s in a
decision). Prints seconds per case (best of ``--repeat``), the kind of rejection, and the ratio
of the time at 2n to the time at n (about 2 for linear time, 4 for quadratic).

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_teacher_parse.py [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / "uav_coverage_core"))

from uav_coverage_core.teacher.parse import AnswerError, extract_json, parse_answer  # noqa: E402

CASES = {
    "open braces": lambda n: "{" * n,
    "open brackets": lambda n: "[" * n,
    "broken objects": lambda n: '{"a": } ' * (n // 8),
    "30-deep pieces": lambda n: (("{" * 30 + '"x"' + "}" * 30 + " ") * (n // 64)),
}
SIZES = (5_000, 10_000, 20_000, 40_000, 60_000)


def best(fn, repeat: int) -> tuple[float, str]:
    times, kind = [], "accepted"
    for _ in range(repeat):
        t0 = time.perf_counter()
        try:
            fn()
        except AnswerError as e:
            kind = e.kind
        times.append(time.perf_counter() - t0)
    return min(times), kind


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"{'case':16s} " + " ".join(f"{n:>10,d}" for n in SIZES) + "   t(2n)/t(n)  rejected as")
    for name, make in CASES.items():
        row, kinds = [], set()
        for n in SIZES:
            text = make(n)
            t, kind = best(lambda: extract_json(text), args.repeat)
            row.append(t)
            kinds.add(kind)
        ratios = [row[i + 1] / row[i] for i in (1, 2) if row[i] > 0]   # 10k->20k, 20k->40k
        print(f"{name:16s} " + " ".join(f"{t * 1e3:8.2f}ms" for t in row)
              + f"   {max(ratios):10.2f}  {', '.join(sorted(kinds))}")
    actions = [(x, y) for x in range(3) for y in range(3)]
    answer = {"uav_id": 1, "q_values": [{"cell": list(c), "score": 50, "reason": "ok"}
                                        for c in actions]}
    good = json.dumps(answer)
    t, kind = best(lambda: parse_answer(good, uav_id=1, actions=actions), args.repeat)
    print(f"valid answer ({len(good)} chars): {t * 1e3:.3f} ms, {kind}")
    for reason in (400, 5_000):
        big = dict(answer, q_values=[dict(q, reason="r" * reason) for q in answer["q_values"]])
        text = json.dumps(big)
        t, kind = best(lambda: parse_answer(text, uav_id=1, actions=actions), args.repeat)
        print(f"reply of {len(text) / 1000:.0f} KB (reasons of {reason} chars): "
              f"{t * 1e3:.3f} ms, {kind}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
