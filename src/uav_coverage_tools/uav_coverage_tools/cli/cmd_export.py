"""``uav-coverage export``: a training run's best checkpoint -> one self-contained .onnx file."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from .errors import CliError

HELP = "export a training run's best model to one ONNX file (with its metadata)"

DESCRIPTION = """\
Export the model in RUN/checkpoints/best.pt (the best validation loss of `uav-coverage train`)
to one ONNX file with no external data: dynamic batch, UAV count, candidate count and grid
side; the input and output names of features/onnx_io.py; metadata inside (feature-encoder
version, model config, training data summary, Q scale). The file is written next to --out
and moved into place, so a policy node watching it reloads a whole file.

examples:
  uav-coverage export runs/student --out models/student.onnx
  uav-coverage export runs/student --checkpoint last --out /tmp/last.onnx
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="the run folder of `uav-coverage train`")
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="the .onnx file to write (its folder is created)")
    parser.add_argument("--checkpoint", choices=("best", "last"), default="best",
                        help="which checkpoint of RUN/checkpoints (default: %(default)s)")


def handle(args: argparse.Namespace) -> int:
    run = Path(args.run)
    ckpt = run / "checkpoints" / f"{args.checkpoint}.pt"
    if not run.is_dir():
        raise CliError(f"run folder {run} not found (give the --out of `uav-coverage train`)")
    if not ckpt.is_file():
        raise CliError(f"{ckpt} not found: train first (`uav-coverage train --out {run}`)")
    out = Path(args.out)
    if out.is_dir():
        raise CliError(f"--out {out} is a folder; give a file name such as {out / 'student.onnx'}")
    _check_out_folder(out)     # before seconds of loading and exporting

    from uav_coverage_core.features.encoder import FEATURE_VERSION
    from ..learning.export import export_onnx
    from ..learning.train import RoundState, load_checkpoint, model_from_checkpoint

    try:
        state = load_checkpoint(ckpt)
        model = model_from_checkpoint(state)
    except (ValueError, KeyError, TypeError, RuntimeError) as e:
        raise CliError(f"cannot load {ckpt}: {e}") from None
    try:
        st = RoundState(**state["round_state"])
    except TypeError as e:
        raise CliError(f"cannot load {ckpt}: its round_state does not fit: {e}") from None
    summary = dict(state.get("data_summary") or {})
    summary.update({"run": str(run), "checkpoint": args.checkpoint, "best_round": st.round,
                    "best_epoch": st.best_epoch if args.checkpoint == "best" else st.epoch})
    metrics_file = run / "metrics.json"
    if metrics_file.is_file() and args.checkpoint == "best":
        try:
            best = json.loads(metrics_file.read_text())["best"]
            summary.update({"val_top1": (best.get("val") or {}).get("top1"),
                            "test_top1": (best.get("test") or {}).get("top1")})
        except (ValueError, KeyError, TypeError):
            pass                       # metrics are a bonus, the checkpoint is the model
    try:
        path = export_onnx(model, out, summary)
    except (ValueError, OSError) as e:
        raise CliError(f"export to {out} failed: {e}") from None
    print(f"wrote {path} ({path.stat().st_size} bytes, feature version {FEATURE_VERSION}, "
          f"from {ckpt}: round {st.round}, epoch {summary['best_epoch']})")
    return 0


def _check_out_folder(out: Path) -> None:
    """Refuse an ``--out`` no file can be written at before the export's seconds of work:
    the nearest existing folder above it must take a file (a probe, removed again); nothing
    is created here (``export_onnx`` makes the missing folders)."""
    from .run_checks import check_writable
    probe = out.parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise CliError(f"--out {out}: {probe} is a file, not a folder")
    check_writable(probe)
