"""Train the student on mission bags (the paper's Table II), resumable, with DAgger rounds.

``train(args)`` runs in ``args.out`` (RUN)::

    args.json, data_summary.json    the arguments; the data, its split by episode
    log.csv                         one row per epoch (tags below); tb/ if tensorboard exists
    checkpoints/last.pt, best.pt    every epoch / the best validation loss of the round
    checkpoints/round_XX.pt         round XX's best (round XX + 1's DAgger student)
    dagger/round_XX/episodes/...    the bags of DAgger round XX (``learning.dagger``)
    metrics.json, curves.png        at the end: best epoch, val/test agreement, curves
    student.onnx                    the best model, exported (``learning.export``)

Tags: ``losses/{loss,mse,rank,stay}`` (training, eq. 25 and its terms),
``charts/{lr,epoch_s,rows_per_s,train_rows,train_top1}``, ``val/{loss,mse,rank,stay,top1}``.
``top1``: the share of decisions whose highest-valued candidate (the network's) is one the
teacher valued highest.

Round 0 trains on the training split; DAgger round k (``--dagger-rounds``) starts from round
k-1's best weights with a fresh optimizer, scheduler and early-stopping counter, on the
training split plus every DAgger episode so far, each row mirrored at random with ``mirror``
(``learning.augment``) (validation and test stay the teacher's own
episodes). ``exclude_uavs`` drops the episodes that start with those team sizes before the
split (``learning.leave_out``; counted under ``excluded`` in data_summary.json). A checkpoint
holds the model, optimizer, scheduler, round, epoch, early-stopping state, every RNG state,
the args, the data summary and the history, so ``resume`` continues exactly where it stopped
(the batch order is a function of (seed, round, epoch)).
"""
from __future__ import annotations

import json
import os
import random
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import torch

from uav_coverage_core.features.batch import group_by_grid
from . import dataset as ds
from . import splits
from .config import RUN_FILES, TrainArgs, changed_on_resume
from .leave_out import drop_excluded
from .losses import LossConfig, student_loss
from uav_coverage_core.features.encoder import FEATURE_SETS
from .model import ModelConfig, StudentNet, batch_tensors
from .run_log import CSV_FIELDS, LOSS_TAGS, VAL_TAGS, RunLog, plot_curves  # noqa: F401

TOP1_TOL = 1e-4      # [Q 0..100] a teacher score this close to its best counts as best


@dataclass
class RoundState:
    """Where training stands: round (0 = before DAgger), epochs done in it, early stopping.
    ``done``: "" while the round trains, "early_stop" or "epochs" once it ended."""

    round: int = 0
    epoch: int = 0
    best_val: float = float("inf")
    best_epoch: int = -1
    bad_epochs: int = 0
    done: str = ""


def seed_everything(args: TrainArgs) -> None:
    """The one seeding block: Python, numpy, torch; deterministic kernels; thread count."""
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    if args.torch_deterministic:   # cuBLAS needs this for deterministic matrix products
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.backends.cudnn.deterministic = args.torch_deterministic
    torch.backends.cudnn.benchmark = False
    torch.use_deterministic_algorithms(args.torch_deterministic, warn_only=True)
    torch.set_num_threads(args.threads)


def rng_states() -> dict:
    st = np.random.get_state()
    out = {"python": random.getstate(), "torch": torch.get_rng_state(),
           "numpy": [st[0], st[1].tolist(), int(st[2]), int(st[3]), float(st[4])]}
    if torch.cuda.is_available():
        out["cuda"] = torch.cuda.get_rng_state_all()
    return out


def set_rng_states(s: dict) -> None:
    random.setstate((s["python"][0], tuple(s["python"][1]), s["python"][2]))
    n = s["numpy"]
    np.random.set_state((n[0], np.asarray(n[1], dtype=np.uint32), n[2], n[3], n[4]))
    torch.set_rng_state(s["torch"])
    if "cuda" in s and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(s["cuda"])


CHECKPOINT_KEYS = ("model", "model_config", "round_state")   # what every checkpoint holds


def load_checkpoint(path: Path, device: str = "cpu") -> dict:
    """A checkpoint written by ``save_checkpoint`` (plain tensors and Python data only).
    ValueError naming the file for an empty, corrupt or foreign one (not a mapping with
    ``CHECKPOINT_KEYS``)."""
    path = Path(path)
    if path.is_file() and path.stat().st_size == 0:
        raise ValueError(f"checkpoint {path} is empty (0 bytes): train again or take the "
                         "other checkpoint (--checkpoint last)")
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as e:          # torch raises several types for a bad file
        first = (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
        raise ValueError(f"checkpoint {path} is corrupt or not a training checkpoint: "
                         f"{first}") from e
    if not isinstance(state, dict):
        raise ValueError(f"checkpoint {path} holds a {type(state).__name__}, not a training "
                         "checkpoint (a mapping written by `uav-coverage train`)")
    missing = [k for k in CHECKPOINT_KEYS if k not in state]
    if missing:
        raise ValueError(f"checkpoint {path} is not a training checkpoint: it lacks "
                         f"{', '.join(missing)}")
    return state


def save_checkpoint(path: Path, state: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)        # a kill never leaves half a checkpoint


def model_from_checkpoint(state: dict, device: str = "cpu") -> StudentNet:
    model = StudentNet(ModelConfig.from_dict(state["model_config"])).to(device)
    model.load_state_dict(state["model"])
    return model.eval()


def _step(model, batch, device, cfg) -> tuple[dict, torch.Tensor, int]:
    x = batch_tensors(batch, device)
    pred = model(**x)
    out = student_loss(pred, torch.from_numpy(batch.targets).to(device), x["action_mask"],
                       torch.from_numpy(batch.stay_index).to(device),
                       torch.from_numpy(batch.coverage).to(device), cfg)
    return out, pred, top1_hits(pred.detach(), batch.targets)


def top1_hits(pred: torch.Tensor, targets: np.ndarray) -> int:
    """Rows where the network's best candidate is one of the teacher's best."""
    pick = pred.argmax(dim=1).cpu().numpy()
    at = targets[np.arange(len(pick)), pick]
    return int(np.sum(at >= targets.max(axis=1) - TOP1_TOL))


def evaluate(model: StudentNet, samples: ds.SampleSet, args: TrainArgs,
             cfg: LossConfig) -> dict:
    """Mean loss terms (weighted by rows) and top-1 agreement on ``samples`` (eval mode)."""
    if len(samples) == 0:
        return {}
    model.eval()
    sums = {"loss": 0.0, "mse": 0.0, "rank": 0.0, "stay": 0.0}
    hits = 0
    with torch.no_grad():
        for idx in group_by_grid(samples.grids, args.batch_size):
            out, _, h = _step(model, samples.batch(idx), args.device, cfg)
            for k in sums:
                sums[k] += out[k].item() * len(idx)
            hits += h
    n = len(samples)
    res = {k: v / n for k, v in sums.items()}
    res["top1"] = hits / n
    return res


def train_epoch(model, opt, samples: ds.SampleSet, args: TrainArgs, cfg: LossConfig,
                st: RoundState, desc: str) -> dict:
    model.train()
    rng = np.random.default_rng(np.random.SeedSequence([args.seed, st.round, st.epoch]))
    batches = list(group_by_grid(samples.grids, args.batch_size, rng))
    sums = {k: 0.0 for k in LOSS_TAGS}
    hits = 0
    from tqdm import tqdm
    bar = tqdm(batches, desc=desc, unit="batch", file=sys.stderr, leave=False,
               dynamic_ncols=True, disable=not args.progress)
    mirror_rng = (np.random.default_rng(np.random.SeedSequence(
        [args.seed, st.round, st.epoch, 1])) if args.mirror else None)
    for idx in bar:
        out, _, h = _step(model, samples.batch(idx, mirror_rng), args.device, cfg)
        opt.zero_grad(set_to_none=True)
        out["loss"].backward()
        opt.step()
        for tag in LOSS_TAGS:
            sums[tag] += out[tag.split("/")[1]].item() * len(idx)
        hits += h
        bar.set_postfix(loss=f"{out['loss'].item():.4f}", refresh=False)
    bar.close()
    n = max(len(samples), 1)
    res = {k: v / n for k, v in sums.items()}
    res["charts/train_top1"] = hits / n
    return res


def train(args: TrainArgs, resume: bool = False,
          log: Callable[[str], None] = lambda s: print(s, file=sys.stderr)) -> dict:
    """Run (or, with ``resume``, continue) training in ``args.out``; returns metrics.json's
    data. A run that is finished already does nothing more."""
    from .dagger import collect_round, load_round, used_scenario_seeds

    run = Path(args.out)
    last, best = run / "checkpoints" / "last.pt", run / "checkpoints" / "best.pt"
    state: Optional[dict] = None
    if resume:
        if not last.is_file():
            raise FileNotFoundError(f"nothing to resume: {last} does not exist (start the run "
                                    "without --resume)")
        state = load_checkpoint(last)
        bad = changed_on_resume(TrainArgs.from_dict(state["args"]), args.to_dict())
        if bad:
            raise ValueError(f"--resume cannot change {bad} (the run has "
                             f"{state['args'][bad]!r}): start a new run with a new --out")
        st = RoundState(**state["round_state"])
        if st.done and st.round >= args.dagger_rounds and not (
                st.done == "epochs" and st.epoch < args.epochs):
            if (run / RUN_FILES["metrics"]).is_file() and (
                    not args.export or (run / RUN_FILES["onnx"]).is_file()):
                log(f"{run} is finished already (round {st.round}, epoch {st.epoch}): "
                    "nothing to do")
                return json.loads((run / RUN_FILES["metrics"]).read_text())
    elif last.exists():
        raise FileExistsError(f"{run} holds a run already ({last}): pass --resume to continue "
                              "it, or give a new --out")
    seed_everything(args)
    loaded = ds.load_episodes(args.data, args.cache_dir or None, progress=args.progress,
                              plan_kind=args.plan_kind)
    base, excluded = drop_excluded(loaded, args.exclude_uavs)     # before the split
    if args.exclude_uavs:
        log(f"left out {excluded['episodes']} of {len(loaded)} episodes ({excluded['rows']} "
            f"decisions) that start with {', '.join(map(str, args.exclude_uavs))} UAVs")
    run.mkdir(parents=True, exist_ok=True)
    ds.write_json(run / RUN_FILES["args"], args.to_dict())
    split = splits.split_episodes([e.episode_id for e in base], args.val_fraction,
                              args.test_fraction, args.seed)
    if state is not None and state["split"] != split:
        raise ValueError(f"the episodes under {args.data} changed since the run started (the "
                         "split differs): start a new run with a new --out")
    by_id = {e.episode_id: e for e in base}
    parts = {k: [by_id[i] for i in v] for k, v in split.items()}
    val, test = ds.SampleSet(parts["val"]), ds.SampleSet(parts["test"])
    if not ds.SampleSet(parts["train"]):
        raise ValueError(f"the training split of {args.data} holds no usable row "
                         f"(summary: {splits.summarize(base)})")
    data_summary = {"data": str(args.data), "split": split, "excluded": excluded,
                    **{k: splits.summarize(v) for k, v in parts.items()}}
    ds.write_json(run / RUN_FILES["data"], data_summary)

    if args.init_onnx and state is None:
        from .from_onnx import initial_model

        model, took_cnn = initial_model(args.init_onnx, ds.SampleSet(parts["train"]),
                                        args.batch_size, cnn_channels=args.cnn_channels,
                                        dropped_actions=FEATURE_SETS[args.features],
                                        plan_kind=args.plan_kind)
        log(f"started from the weights of {args.init_onnx}"
            + ("" if took_cnn else f" but its spatial encoder (widths {args.cnn_channels}: "
               "fresh)"))
    else:
        model = StudentNet(ModelConfig(cnn_channels=args.cnn_channels,
                                       dropped_actions=FEATURE_SETS[args.features],
                                       plan_kind=args.plan_kind))
    model = model.to(args.device)
    cfg = LossConfig(lambda_mse=args.lambda_mse, lambda_rank=args.lambda_rank,
                     lambda_stay=args.lambda_stay, delta0=args.rank_margin,
                     lambda_choice=args.lambda_choice)

    def fresh_optim():
        opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
        sched = torch.optim.lr_scheduler.ReduceLROnPlateau(
            opt, mode="min", factor=args.lr_factor, patience=args.lr_patience)
        return opt, sched

    opt, sched = fresh_optim()
    history: list[dict] = []
    st = RoundState()
    if state is not None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        history = list(state["history"])
        st = RoundState(**state["round_state"])
        set_rng_states(state["rng"])
        if st.done == "epochs" and st.epoch < args.epochs:
            st.done = ""                                  # more epochs were asked for
    dagger_eps = [e for k in range(1, st.round + 1) for e in load_round(run, k, args)]
    runlog = RunLog(run, history, args.tensorboard)

    def checkpoint(path: Path) -> None:
        save_checkpoint(path, {
            "model": model.state_dict(), "optimizer": opt.state_dict(),
            "scheduler": sched.state_dict(), "round_state": asdict(st), "rng": rng_states(),
            "args": args.to_dict(), "model_config": model.config.to_dict(),
            "data_summary": {**splits.model_summary(data_summary, dagger_eps, args.teacher, st.round),
                             "excluded_uavs": list(args.exclude_uavs)},
            "split": split, "history": history})

    try:
        while True:
            train_set = ds.SampleSet(parts["train"] + dagger_eps)
            while not st.done:
                t0 = time.perf_counter()
                row = train_epoch(model, opt, train_set, args, cfg, st,
                                  f"round {st.round} epoch {st.epoch + 1}/{args.epochs}")
                secs = time.perf_counter() - t0
                v = evaluate(model, val, args, cfg)
                score = v.get("loss", row["losses/loss"])     # no val split: train loss
                sched.step(score)
                st.epoch += 1
                row.update({"round": st.round, "epoch": st.epoch,
                            "global_epoch": len(history) + 1,
                            "charts/lr": opt.param_groups[0]["lr"], "charts/epoch_s": secs,
                            "charts/rows_per_s": len(train_set) / max(secs, 1e-9),
                            "charts/train_rows": len(train_set),
                            **{f"val/{k}": x for k, x in v.items()}})
                history.append(row)
                runlog.add(row)
                if score < st.best_val - 1e-7:
                    st.best_val, st.best_epoch, st.bad_epochs = score, st.epoch, 0
                    checkpoint(best)
                else:
                    st.bad_epochs += 1
                if st.bad_epochs >= args.early_stop_patience:
                    st.done = "early_stop"
                elif st.epoch >= args.epochs:
                    st.done = "epochs"
                log(f"round {st.round} epoch {st.epoch}: loss {row['losses/loss']:.4f}"
                    + (f", val loss {v['loss']:.4f}, val top-1 {v['top1']:.3f}" if v else "")
                    + f" ({secs:.1f} s, {len(train_set)} rows)")
                checkpoint(last)
            # the round's best: the student that flies round + 1 (kept for inspection)
            shutil.copyfile(best, run / "checkpoints" / f"round_{st.round:02d}.pt")
            if st.round >= args.dagger_rounds:
                break
            # DAgger: the round's best model flies fresh scenarios; the teacher labels them
            k = st.round + 1
            student = model_from_checkpoint(load_checkpoint(best, args.device), args.device)
            used = used_scenario_seeds(loaded + dagger_eps)
            info = collect_round(run, k, student, args, used)
            dagger_eps += load_round(run, k, args)
            log(f"DAgger round {k}: {info['rows']} rows from {info['episodes']} episodes "
                f"(student reached tau in {info['reached']}/{info['episodes']})")
            model.load_state_dict(student.state_dict())          # warm start
            opt, sched = fresh_optim()
            st = RoundState(round=k)
            checkpoint(last)
    finally:
        runlog.close()
    return finish(run, args, val, test, cfg, history, data_summary, dagger_eps, log)


def finish(run: Path, args: TrainArgs, val, test, cfg, history, data_summary, dagger_eps,
           log) -> dict:
    """Evaluate the best model on validation and test, write metrics.json, curves.png and
    student.onnx."""
    from .export import export_onnx

    best_state = load_checkpoint(run / "checkpoints" / "best.pt", args.device)
    model = model_from_checkpoint(best_state, args.device)
    st = RoundState(**best_state["round_state"])
    v, t = evaluate(model, val, args, cfg), evaluate(model, test, args, cfg)
    summary = dict(best_state["data_summary"])
    summary.update({"val_top1": v.get("top1"), "test_top1": t.get("top1"),
                    "best_round": st.round, "best_epoch": st.best_epoch})
    onnx_path = export_onnx(model.cpu(), run / RUN_FILES["onnx"], summary) if args.export \
        else None
    last_round = [h for h in history if h["round"] == history[-1]["round"]]
    metrics = {"best": {"round": st.round, "epoch": st.best_epoch, "val": v, "test": t},
               "epochs_run": len(history), "rounds": history[-1]["round"],
               "epoch_s_mean": float(np.mean([h["charts/epoch_s"] for h in last_round])),
               "rows_per_s_mean": float(np.mean([h["charts/rows_per_s"] for h in last_round])),
               "final": history[-1], "data": summary,
               "onnx": str(onnx_path) if onnx_path else None,
               "onnx_bytes": onnx_path.stat().st_size if onnx_path else None}
    plot_curves(history, run / RUN_FILES["curves"])
    ds.write_json(run / RUN_FILES["metrics"], metrics)
    log(f"best: round {st.round} epoch {st.best_epoch}, val top-1 {v.get('top1')}, "
        f"test top-1 {t.get('top1')}" + (f"; wrote {onnx_path}" if onnx_path else ""))
    return metrics
