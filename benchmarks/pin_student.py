"""Pin the shipped student: fly the fixed handful of missions of ``bench.pins`` and print (or
with ``--write`` store beside the model as ``student_pins.json``) the steps it took, with the
teacher's. Run it after every export of ``models/student.onnx``; ``tests/test_student_pins.py``
then holds the model to those steps.

    PYTHONPATH=src/uav_coverage_core python benchmarks/pin_student.py \
        [--model models/student.onnx] [--write]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uav_coverage_tools.bench.pins import make_pins, write_pins


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="models/student.onnx")
    ap.add_argument("--write", action="store_true",
                    help="write student_pins.json beside the model")
    args = ap.parse_args(argv)
    if not Path(args.model).is_file():
        ap.error(f"--model {args.model} not found")
    if args.write:
        path = write_pins(args.model)
        data = json.loads(path.read_text())
        print(f"wrote {path}")
    else:
        data = make_pins(args.model)
    for m in data["missions"]:
        print(f"{m['scenario']:<40} student {m['student_steps']}  teacher {m['teacher_steps']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
