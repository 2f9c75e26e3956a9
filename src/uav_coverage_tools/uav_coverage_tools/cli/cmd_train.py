"""``uav-coverage train``: mission bags in, a trained student (checkpoints, logs, ONNX) out.

The options are the fields of ``learning.config.TrainArgs`` (their docstrings are the help);
torch is imported only inside ``handle``, so ``--help`` stays fast."""
from __future__ import annotations

import argparse
import json
import typing
from pathlib import Path

from ..learning.config import (RESUMABLE_OVERRIDES, RUN_FILES, TrainArgs, field_default,
                               field_docs, field_types)
from .errors import CliError

HELP = "train the student on mission bags (Table II), resumable, with optional DAgger rounds"

DESCRIPTION = """\
Train the student network on the mission bags under --data (searched recursively: what
`uav-coverage collect` and the teacher node's recorder write). The episodes are split by
episode into train/validation/test (0.65/0.2/0.15: the paper's 13/4/3 of 20), encoded once
(cached as .npz under DATA/.feature_cache) and trained as the paper's Table II: AdamW
(lr 3e-4, weight decay 1e-5), ReduceLROnPlateau (0.5, patience 5), early stopping
(patience 15), up to 60 epochs, batches of 32 decisions of one grid size.

Into --out (RUN): checkpoints/last.pt (every epoch) and best.pt (best validation loss),
log.csv (losses/*, charts/*, val/* per epoch; TensorBoard in RUN/tb if installed),
data_summary.json, metrics.json, curves.png and student.onnx (the best model).
--resume continues RUN from checkpoints/last.pt exactly; a finished run does nothing more.
--dagger-rounds K then lets the student fly K x --dagger-episodes fresh scenarios, has
--teacher label every state it visited (bags under RUN/dagger/), adds them and trains again.
--exclude-uavs N [N ...] leaves out every episode that starts with N UAVs (before the split;
DAgger then flies no such team): the leave-N-out students of the paper's Table III.

examples:
  uav-coverage train --data data/expert --out runs/student
  uav-coverage train --out runs/student --resume
  uav-coverage train --data data/expert --out runs/dagger --dagger-rounds 3 --dagger-episodes 20
  uav-coverage train --data data/expert --out runs/leave_out_4 --exclude-uavs 4
"""


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _int_list(text: str) -> list[int]:
    """One value of a list option: ``4``, or several joined by commas: ``2,4``."""
    try:
        return [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers such as 2 or 2,4, got "
                                         f"{text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    docs, types = field_docs(), field_types()
    for name, tp in types.items():
        doc = docs.get(name, "")
        default = field_default(name)
        kw: dict = {"dest": name, "default": argparse.SUPPRESS}
        if tp is bool:
            kw["action"] = argparse.BooleanOptionalAction
            kw["help"] = f"{doc} (default: {'on' if default else 'off'})"
        elif typing.get_origin(tp) is tuple:
            kw.update(type=_int_list, nargs="+", metavar="N",
                      help=f"{doc} (default: {' '.join(map(str, default)) or 'none'})")
        else:
            kw.update(type=tp, metavar=name.split("_")[-1].upper(),
                      help=f"{doc} (default: {default!r})" if name != "out" else doc)
        if name in ("data", "out"):
            kw["metavar"] = "DIR" if name == "data" else "RUN"
            kw["help"] = doc + (" (required unless --resume)" if name == "data" else
                                " (required)")
        parser.add_argument(_option(name), **kw)
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out from checkpoints/last.pt; only "
                             + ", ".join(_option(n) for n in RESUMABLE_OVERRIDES)
                             + " may be given again with new values")


def build_args(ns: argparse.Namespace) -> TrainArgs:
    """The run's TrainArgs: the given options, or on --resume the saved ones with the given
    options laid over them."""
    types = field_types()
    given = {k: v for k, v in vars(ns).items() if k in types}
    for k, v in given.items():           # list options: `2 4` and `2,4` alike
        if typing.get_origin(types[k]) is tuple:
            given[k] = [n for part in v for n in part]
    if "out" not in given:
        raise CliError("--out RUN is required (the run folder)")
    try:
        if ns.resume:
            path = Path(given["out"]) / RUN_FILES["args"]
            try:
                saved = json.loads(path.read_text())
            except FileNotFoundError:
                raise CliError(f"nothing to resume: {path} does not exist (start the run "
                               "without --resume)") from None
            except ValueError as e:
                raise CliError(f"{path} is not valid JSON ({e}); start a new run") from None
            saved.update(given)
            return TrainArgs.from_dict(saved)
        if not given.get("data"):
            raise CliError("--data DIR is required: the folder of mission bags to train on")
        return TrainArgs(**given)
    except (TypeError, ValueError) as e:
        raise CliError(str(e)) from None


def handle(ns: argparse.Namespace) -> int:
    args = build_args(ns)
    from ..learning.train import train     # torch: only when training

    try:
        metrics = train(args, resume=ns.resume)
    except (FileNotFoundError, FileExistsError, ValueError) as e:
        raise CliError(str(e)) from None
    best = metrics["best"]
    val, test = best["val"], best["test"]

    def pct(d):
        return f"{100 * d['top1']:.1f}%" if d else "n/a"

    print(f"best: round {best['round']} epoch {best['epoch']}; top-1 agreement with the "
          f"teacher: val {pct(val)}, test {pct(test)}; {metrics['epochs_run']} epochs, "
          f"{metrics['rows_per_s_mean']:.0f} rows/s")
    print(f"run: {args.out}" + (f", model: {metrics['onnx']} ({metrics['onnx_bytes']} bytes)"
                                if metrics.get("onnx") else ""))
    return 0
