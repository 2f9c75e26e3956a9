"""The leave-N-out students of Table III, trained and exported by the paper suite.

For each N in ``paper.LEAVE_OUT_COUNTS`` (2, 4, 5, 6), as child processes of the CLI
(``sys.executable -m uav_coverage_tools.cli.main``), ``jobs`` students at a time::

    uav-coverage train --data DATA --out OUT/leave_out_runs/N --exclude-uavs N --epochs E
                       --plan-kind K --threads 1 --no-progress --no-export --no-tensorboard
                       [--resume]
    uav-coverage export OUT/leave_out_runs/N --out DIR/leave_out_N.onnx

K is the lane plan of the suite's student (its ``model_config``: the leave-N-out students are
trained like it). A student is done once ``OUT/leave_out_runs/N/leave_out.json`` (written
last) names the same data, epochs, plan kind and feature version and its .onnx file exists:
a rerun skips it (a run folder of another feature version is an error: it cannot be
resumed). An interrupted run goes on with
``--resume`` (``learning.train`` continues from checkpoints/last.pt exactly; a finished run
does nothing more), so the suite is resumable student by student. Each child's output goes
to ``train.log`` / ``export.log`` in its run folder; the parent shows one progress bar over
every epoch (or one line per student). The episodes are encoded once by the parent first
(the feature cache the children then read), which also counts what each N leaves out.

Budget (``DEFAULT_EPOCHS`` = 6), on the 2-core machine with one thread per student: the
full data (300 expert episodes, 22,903 decisions) less the episodes of N UAVs leaves
18,599-20,153 decisions, 65 % of them in the training split: 12.1k-13.1k (about 12.7k).
One epoch on 12.7k decisions is about 80 s; validation adds about 8 s: about 88 s an epoch.
Two students at a time over two cores: 4 students x E epochs x 88 s / 2 = 176 s per epoch of
all four; E = 6 gives about 1,060 s, plus about 45 s per student for start-up, the final
evaluation and the export and about 45 s to encode the episodes once: about 20 minutes of
the suite's 90. Why 6: with feature version 2 the validation loss of the shipped student's
first round bottomed out at epoch 4 and rose after (the best epoch is the one exported), so
more epochs buy nothing but time.
"""
from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

DEFAULT_EPOCHS = 6
RUNS_DIR = "leave_out_runs"
MARKER = "leave_out.json"
_EPOCH_LINE = re.compile(r"^round (\d+) epoch (\d+):")


@dataclass
class LeaveOutPlan:
    """What to train: students for ``counts`` on ``data`` for ``epochs`` epochs, ``jobs`` at a
    time; run folders under ``runs_dir``, models written to ``model_dir``."""

    data: Path
    runs_dir: Path
    model_dir: Path
    counts: tuple[int, ...]
    epochs: int = DEFAULT_EPOCHS
    jobs: int = 2
    plan_kind: str = "auto"      # the lane plan trained on (``train --plan-kind``): the model's

    def run(self, n: int) -> Path:
        return self.runs_dir / str(n)

    def onnx(self, n: int) -> Path:
        return self.model_dir / f"leave_out_{n}.onnx"


def _cli(*args) -> list[str]:
    return [sys.executable, "-m", "uav_coverage_tools.cli.main", *map(str, args)]


def _child_env() -> dict:
    """The children import this very package (its source folder first on PYTHONPATH), one
    thread each, unbuffered output."""
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _read_json(path: Path) -> Optional[dict]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _epochs_logged(run: Path) -> int:
    """Epochs a run has in its log.csv (0 if none)."""
    try:
        with (run / "log.csv").open() as f:
            return sum(1 for _ in csv.DictReader(f))
    except OSError:
        return 0


def _feature_version() -> int:
    from uav_coverage_core.features.encoder import FEATURE_VERSION
    return int(FEATURE_VERSION)


def is_done(plan: LeaveOutPlan, n: int) -> Optional[dict]:
    """The record of student ``n`` if it was trained on the same data, epochs and feature
    version and its model file exists (else None: it has to be trained or resumed)."""
    rec = _read_json(plan.run(n) / MARKER)
    if (rec and rec.get("data") == str(plan.data) and rec.get("epochs") == plan.epochs
            and rec.get("plan_kind", "auto") == plan.plan_kind
            and rec.get("feature_version") == _feature_version() and plan.onnx(n).is_file()):
        return rec
    return None


def check_stale(plan: LeaveOutPlan, n: int) -> None:
    """Raise ValueError if student ``n``'s run folder holds a run of another feature version
    (resuming it would mix encoders)."""
    summary = _read_json(plan.run(n) / "data_summary.json")
    if summary is None:
        return
    old = (summary.get("train") or {}).get("feature_version")
    if old is not None and old != _feature_version():
        raise ValueError(f"{plan.run(n)} holds a leave-{n}-out run on feature version {old}, "
                         f"the encoder is now version {_feature_version()}: delete that folder "
                         "(or give another --out) to train it again")


def count_left_out(data: Path, counts, progress: bool, plan_kind: str = "auto"
                   ) -> dict[int, dict]:
    """Encode every episode under ``data`` once (into the cache the children read) and count,
    per N, the episodes and decisions a leave-N-out student keeps and drops."""
    from ..learning import dataset as ds
    from ..learning.leave_out import drop_excluded

    eps = ds.load_episodes(data, progress=progress, plan_kind=plan_kind)
    out = {}
    for n in counts:
        kept, info = drop_excluded(eps, (n,))
        out[n] = {"episodes": len(eps), "kept_episodes": len(kept),
                  "kept_rows": int(sum(e.rows for e in kept)),
                  "excluded_episodes": info["episodes"], "excluded_rows": info["rows"]}
    return out


class _Progress:
    """One tqdm bar over every epoch of every student (thread-safe), or nothing."""

    def __init__(self, total: int, initial: int, enabled: bool):
        self.lock = threading.Lock()
        self.bar = None
        self.state: dict[int, str] = {}
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit="epoch", file=sys.stderr,
                            desc="leave-N-out training", dynamic_ncols=True)

    def note(self, n: int, text: str, epochs: int = 0) -> None:
        """Student ``n`` is at ``text`` (``epochs`` more done)."""
        with self.lock:
            self.state[n] = text
            if self.bar is not None:
                self.bar.update(epochs)
                self.bar.set_postfix_str("; ".join(f"N={k}: {v}" for k, v in
                                                   sorted(self.state.items())))

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class _Children:
    """The child processes this suite started; once ``stop`` is set no new one starts."""

    def __init__(self):
        self.lock = threading.Lock()
        self.procs: list[subprocess.Popen] = []
        self.stopped = False

    def start(self, cmd: list[str]) -> Optional[subprocess.Popen]:
        with self.lock:
            if self.stopped:
                return None
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, env=_child_env(), stdin=subprocess.DEVNULL,
                                    bufsize=1)
            self.procs.append(proc)
            return proc

    def stop(self) -> None:
        """Start no more; end the ones still running (by their own handles, nothing else)."""
        with self.lock:
            self.stopped = True
            for p in self.procs:
                if p.poll() is None:
                    p.terminate()


def _run_child(cmd: list[str], log: Path, on_line: Callable[[str], None],
               children: _Children) -> int:
    """Run ``cmd``, its output (stdout and stderr) into ``log`` line by line; the exit code
    (-1: not started, the suite is stopping)."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("a") as f:
        f.write("$ " + " ".join(cmd) + "\n")
        proc = children.start(cmd)
        if proc is None:
            return -1
        for line in proc.stdout:
            f.write(line)
            f.flush()
            on_line(line.rstrip("\n"))
        return proc.wait()


def _tail(path: Path, lines: int = 8) -> str:
    try:
        return "\n".join(path.read_text().splitlines()[-lines:])
    except OSError:
        return ""


def _train_one(plan: LeaveOutPlan, n: int, bar: _Progress, children: _Children) -> dict:
    run = plan.run(n)
    resumed = (run / "checkpoints" / "last.pt").is_file()
    before = _epochs_logged(run) if resumed else 0
    cmd = _cli("train", "--data", plan.data, "--out", run, "--exclude-uavs", n,
               "--epochs", plan.epochs, "--plan-kind", plan.plan_kind, "--threads", 1,
               "--no-progress", "--no-export", "--no-tensorboard",
               *(["--resume"] if resumed else []))

    def on_line(line: str) -> None:
        m = _EPOCH_LINE.match(line)
        if m:
            bar.note(n, f"epoch {m.group(2)}/{plan.epochs}", 1)

    bar.note(n, "resuming" if resumed else "starting")
    t0 = time.perf_counter()
    rc = _run_child(cmd, run / "train.log", on_line, children)
    train_wall = time.perf_counter() - t0
    if rc != 0:
        raise RuntimeError(f"training the leave-{n}-out student failed (exit {rc}); see "
                           f"{run / 'train.log'}:\n{_tail(run / 'train.log')}")
    bar.note(n, "exporting")
    t1 = time.perf_counter()
    rc = _run_child(_cli("export", run, "--out", plan.onnx(n)), run / "export.log",
                    lambda line: None, children)
    if rc != 0:
        raise RuntimeError(f"exporting the leave-{n}-out student failed (exit {rc}); see "
                           f"{run / 'export.log'}:\n{_tail(run / 'export.log')}")
    rec = _record(plan, n, resumed, before, train_wall, time.perf_counter() - t1)
    tmp = run / (MARKER + ".tmp")
    tmp.write_text(json.dumps(rec, indent=1) + "\n")
    os.replace(tmp, run / MARKER)                  # written last: the student is done
    bar.note(n, "done")
    return rec


def _record(plan: LeaveOutPlan, n: int, resumed: bool, before: int, train_wall: float,
            export_wall: float) -> dict:
    """What the report shows of student ``n``, from its run folder."""
    run = plan.run(n)
    metrics = _read_json(run / "metrics.json") or {}
    summary = _read_json(run / "data_summary.json") or {}
    with (run / "log.csv").open() as f:
        log = list(csv.DictReader(f))
    best = metrics.get("best") or {}
    split = {k: {"episodes": (summary.get(k) or {}).get("episodes"),
                 "decisions": (summary.get(k) or {}).get("rows")} for k in ("train", "val", "test")}
    excluded = summary.get("excluded") or {}
    return {"n": n, "data": str(plan.data), "epochs": plan.epochs, "run": str(run),
            "plan_kind": plan.plan_kind,
            "feature_version": (summary.get("train") or {}).get("feature_version"),
            "onnx": str(plan.onnx(n)), "resumed": resumed, "epochs_before": before,
            "epochs_run": len(log), "best_epoch": best.get("epoch"),
            "val_top1": (best.get("val") or {}).get("top1"),
            "test_top1": (best.get("test") or {}).get("top1"),
            "train_s": float(sum(float(r["charts/epoch_s"]) for r in log)),
            "wall_s": train_wall, "export_s": export_wall,
            "excluded_episodes": excluded.get("episodes"),
            "excluded_decisions": excluded.get("rows"), "split": split}


def train_leave_out(plan: LeaveOutPlan, say: Callable[[str], None] = print,
                    progress: bool = True) -> dict:
    """Train and export every student of ``plan`` not done already; returns the suite's
    ``leave_out_training`` data: the plan, wall time and one record per N."""
    if plan.epochs < 1:
        raise ValueError(f"--leave-out-epochs must be >= 1, got {plan.epochs}")
    if plan.jobs < 1:
        raise ValueError(f"the students trained at a time (--workers) must be >= 1, got "
                         f"{plan.jobs}")
    data = Path(plan.data)
    if not data.is_dir():
        raise ValueError(f"--train-leave-out {data} is not a folder: give the folder of "
                         "mission bags that `uav-coverage train --data` takes")
    t0 = time.perf_counter()
    records: dict[int, dict] = {}
    todo = []
    for n in plan.counts:
        rec = is_done(plan, n)
        if rec is not None:
            records[n] = dict(rec, status="done before")
            say(f"leave-{n}-out student: done before ({plan.onnx(n)}), skipped")
        else:
            check_stale(plan, n)
            todo.append(n)
    counts: dict[int, dict] = {}
    if todo:
        try:
            counts = count_left_out(data, todo, progress, plan.plan_kind)
        except FileNotFoundError as e:
            raise ValueError(f"--train-leave-out: {e}") from None
        todo.sort(key=lambda k: -counts[k]["kept_rows"])    # the longest first: even waves
        say(f"training {len(todo)} leave-N-out student(s) (N = "
            f"{', '.join(map(str, sorted(todo)))}) on {data}, {plan.epochs} epochs, "
            f"{plan.jobs} at a time; logs in {plan.runs_dir}/N/")
        initial = sum(min(_epochs_logged(plan.run(n)), plan.epochs) for n in todo
                      if (plan.run(n) / "checkpoints" / "last.pt").is_file())
        bar = _Progress(len(todo) * plan.epochs, initial, progress)
        children = _Children()
        errors = []
        pool = ThreadPoolExecutor(max_workers=plan.jobs)
        try:
            futures = {n: pool.submit(_train_one, plan, n, bar, children) for n in todo}
            for n, fut in futures.items():
                try:
                    rec = fut.result()
                except (RuntimeError, OSError) as e:
                    errors.append(str(e))
                    continue
                records[n] = dict(rec, status="resumed" if rec["resumed"] else "trained")
                say(f"leave-{n}-out student: {rec['epochs_run']} epochs, "
                    f"{rec['train_s']:.0f} s training ({rec['wall_s']:.0f} s wall), best "
                    f"epoch {rec['best_epoch']}, val top-1 {_pct(rec['val_top1'])} -> "
                    f"{rec['onnx']}")
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
            children.stop()                     # all done already unless interrupted
            pool.shutdown(wait=True)
            bar.close()
        if errors:
            raise ValueError("\n".join(errors) + "\n(rerun the suite to resume the rest)")
    return {"data": str(data), "epochs": plan.epochs, "jobs": plan.jobs,
            "plan_kind": plan.plan_kind,
            "runs_dir": str(plan.runs_dir), "model_dir": str(plan.model_dir),
            "wall_s": time.perf_counter() - t0,
            "counts": {str(k): v for k, v in counts.items()},
            "students": {str(n): records[n] for n in sorted(records)}}


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"
