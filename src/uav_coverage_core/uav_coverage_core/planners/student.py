"""The student planner: the exported Q-network run by ONNX Runtime (numpy + onnxruntime only;
never torch, so a drone needs no PyTorch).

It keeps the onboard lane plan (``PlanTracker``: the ``plan_steps`` feature) across the
mission, encodes a decision with ``features.encode`` (the encoder training uses), feeds the inputs
named in ``features.onnx_io``, and maps the network's ``q`` (scaled [0, 1]) to Q in [0, 100]
(clipped). It refuses a missing, empty or corrupt file (or a folder), one exported for another
feature version, or one whose inputs or output ``q`` have other shapes (checked on the declared
shapes and on a probe batch at load), with ``StudentModelError`` naming the file, and reloads the file when it is replaced while
running (a changed mtime, size or inode); a replacement that fails to load is reported in
``last_reload_error`` and the model in use is kept until the file changes again.

The network runs in two parts cut at its pooled spatial features (``features.onnx_split``)
when they give the whole network's ``q`` bit for bit at load: ``prepare`` (a chained node calls
it while it waits for the UAVs ahead) then advances the plan, encodes all but the claims'
features (``encoder.encode_ahead``) and runs the conv part, and ``score`` on that snapshot only
adds the claims and runs the head.
"""
from __future__ import annotations

import ctypes
import json
import os
from pathlib import Path
from typing import Mapping, Optional

import numpy as np
import onnxruntime as ort

from ..features.encoder import FEATURE_VERSION, encode, encode_ahead, finish
from ..features.onnx_io import (DYNAMIC_AXIS_MIN, INPUT_NAMES, META_FEATURE_VERSION,
                                META_MODEL_CONFIG,
                                ONNX_INPUTS, ONNX_OUTPUTS, OUTPUT_NAMES, Q_SCALE, IOSpec)
from ..features.onnx_split import split_spatial
from ..world.grid import Cell
from ..world.snapshot import Snapshot
from ..swarm_rules import MODEL_ENV, choose_model  # noqa: F401 - MODEL_ENV: its importers
from .base import ActionValues, Planner
from .plan_tracker import DEFAULT_TRACKER_KIND, TRACKER_KINDS, PlanTracker
from .progress_guard import GUARD_REASON, STALL_STEPS, guard_scores, guard_stage, progress_mask


class StudentModelError(RuntimeError):
    """The student model file is missing, corrupt or does not fit this encoder."""


def default_model_path() -> Path:
    """The model file a student flies when given none (``swarm_rules.choose_model``)."""
    return choose_model()


def _declared_problem(got, spec: IOSpec, kind: str) -> str:
    """What is wrong with a declared ONNX input/output against its ``IOSpec`` ('' if nothing):
    its rank, or a fixed axis of another size (a named/dynamic axis fits any size)."""
    shape = tuple(got.shape) if got.shape is not None else None
    if shape is None:
        return ""
    if len(shape) != len(spec.shape):
        return f"{kind} {spec.name!r} has shape {list(shape)}, expected {list(spec.shape)}"
    for have, want in zip(shape, spec.shape):
        if isinstance(want, int) and isinstance(have, int) and have != want:
            return f"{kind} {spec.name!r} has shape {list(shape)}, expected {list(spec.shape)}"
    return ""


def probe_inputs(n: int = 2, k: int = 3, g: int = DYNAMIC_AXIS_MIN["grid"]) -> dict:
    """A batch of one all-zero sample (``n`` UAVs, ``k`` candidates, a ``g`` x ``g`` grid) by
    ONNX name: what ``shape_problem`` runs the model on."""
    sizes = {"batch": 1, "agents": n, "actions": k, "grid": g}
    return {s.name: (np.ones if s.dtype == "bool" else np.zeros)(
        tuple(sizes.get(d, d) for d in s.shape), dtype=np.dtype(s.dtype)) for s in ONNX_INPUTS}


def shape_problem(session: ort.InferenceSession) -> str:
    """'' if the session's inputs and output ``q`` have the shapes of ``features.onnx_io`` and
    a probe batch gives ``q`` of shape (batch, actions) float32; else what is wrong."""
    ins = {i.name: i for i in session.get_inputs()}
    outs = {o.name: o for o in session.get_outputs()}
    for spec in ONNX_INPUTS:
        problem = _declared_problem(ins[spec.name], spec, "input")
        if problem:
            return problem
    problem = _declared_problem(outs[OUTPUT_NAMES[0]], ONNX_OUTPUTS[0], "output")
    if problem:
        return problem
    feeds = probe_inputs()
    try:
        q = session.run([OUTPUT_NAMES[0]], feeds)[0]
    except Exception as e:  # onnxruntime raises several exception types
        return f"it fails on a probe input: {str(e).strip().splitlines()[0][:200]}"
    want = (1, feeds["actions"].shape[1])
    if not isinstance(q, np.ndarray) or q.shape != want or q.dtype != np.float32:
        got = f"shape {list(getattr(q, 'shape', ()))} {getattr(q, 'dtype', type(q).__name__)}"
        return (f"output {OUTPUT_NAMES[0]!r} is {got} on a probe of 1 sample with "
                f"{want[1]} candidates, expected shape {list(want)} float32")
    return ""


def _release_freed_memory() -> None:
    """Give the heap freed by the whole network's session (let go when the network is
    split) back to the system: glibc keeps it otherwise (about 6 MB a node). Elsewhere
    nothing."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def plan_used(metadata: Mapping[str, str]) -> bool:
    """Whether a model of this metadata reads ``plan_steps`` (False for one trained with
    ``train --features paper``: the node then keeps no lane plan; the network zeroes the
    feature itself, so it would not matter, but the plan costs time)."""
    try:
        cfg = json.loads(metadata.get(META_MODEL_CONFIG, "{}"))
    except ValueError:
        return True
    return "plan_steps" not in (cfg.get("dropped_actions") or ())


def plan_kind(metadata: Mapping[str, str]) -> str:
    """The onboard lane plan a model of this metadata was trained on (``model_config``'s
    ``plan_kind``; ``plan_tracker.TRACKER_KINDS``): ``auto`` where it names none (the models
    exported before it was recorded). ValueError for a kind this code does not know."""
    try:
        cfg = json.loads(metadata.get(META_MODEL_CONFIG, "{}"))
    except ValueError:
        cfg = {}
    kind = cfg.get("plan_kind", DEFAULT_TRACKER_KIND) if isinstance(cfg, dict) else \
        DEFAULT_TRACKER_KIND
    if kind not in TRACKER_KINDS:
        raise ValueError(f"its model_config names the lane plan {kind!r}; this code keeps "
                         f"{', '.join(TRACKER_KINDS)}")
    return kind


def _file_key(path: Path) -> tuple[int, int, int]:
    st = path.stat()
    return (st.st_mtime_ns, st.st_size, st.st_ino)


class StudentPlanner(Planner):
    """Scores candidates with the exported student network.

    model_path: the .onnx file (default ``default_model_path()``).
    intra_op_threads: ONNX Runtime threads (1: a drone's core is shared); spinning is off.
    watch: re-check the file before each decision and reload it when it changed.
    progress_guard_steps: the team stalled this many steps (no coverage growth), the network's
        choice is kept to moves that make progress (``planners.progress_guard``); 0: off.
    """

    name = "student"
    uses_plan = True      # the model reads plan_steps (``plan_used``; set at each load)

    def __init__(self, model_path: Optional[str | os.PathLike] = None,
                 intra_op_threads: int = 1, watch: bool = True,
                 progress_guard_steps: int = STALL_STEPS):
        if intra_op_threads < 1:
            raise ValueError(f"intra_op_threads must be >= 1, got {intra_op_threads}")
        if int(progress_guard_steps) < 0:
            raise ValueError(f"progress_guard_steps must be >= 0 (0: off), got "
                             f"{progress_guard_steps}")
        self.progress_guard_steps = int(progress_guard_steps)
        self.guarded = 0      # decisions the progress guard changed the ranking of
        self.model_path = Path(model_path) if model_path is not None else default_model_path()
        self.intra_op_threads = int(intra_op_threads)
        self.watch = watch
        self.reloads = 0
        self.last_reload_error: Optional[str] = None
        self._session, self.metadata, self._key, self._parts, kind = self._load()
        self.uses_plan = plan_used(self.metadata)
        _release_freed_memory()
        self._ahead: Optional[tuple] = None   # (snap, uav, model key, Ahead, pooled): prepare
        self.plan = PlanTracker(kind)

    def reset(self, seed: int = 0) -> None:
        self.plan.reset()
        self._ahead = None

    # ------------------------------------------------------------------ loading
    def _options(self) -> ort.SessionOptions:
        so = ort.SessionOptions()
        so.intra_op_num_threads = self.intra_op_threads
        so.inter_op_num_threads = 1
        so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        so.add_session_config_entry("session.intra_op.allow_spinning", "0")
        so.add_session_config_entry("session.inter_op.allow_spinning", "0")
        so.log_severity_level = 3
        return so

    def _load(self):
        path = self.model_path
        if path.is_dir():
            raise StudentModelError(f"student model {path} is a directory: give the .onnx "
                                    "file (e.g. models/student.onnx)")
        try:
            key = _file_key(path)
            data = path.read_bytes()
        except FileNotFoundError:
            raise StudentModelError(f"student model {path} not found: export one with "
                                    "`uav-coverage export RUN --out PATH` or pass its path"
                                    ) from None
        except OSError as e:
            raise StudentModelError(f"cannot read student model {path}: {e}") from e
        if not data:
            raise StudentModelError(f"student model {path} is empty (0 bytes): export it again "
                                    "with `uav-coverage export RUN --out PATH`")
        try:
            session = ort.InferenceSession(data, self._options(),
                                           providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises several exception types for bad files
            raise StudentModelError(f"student model {path} is corrupt or not an ONNX model: "
                                    f"{str(e).strip().splitlines()[0][:200]}") from e
        meta = dict(session.get_modelmeta().custom_metadata_map)
        found = meta.get(META_FEATURE_VERSION)
        if found != str(FEATURE_VERSION):
            raise StudentModelError(
                f"student model {path} was exported for feature version {found!r}, this "
                f"encoder is version {FEATURE_VERSION!r}: re-export it from a run trained "
                "with this code")
        names_in = tuple(i.name for i in session.get_inputs())
        names_out = tuple(o.name for o in session.get_outputs())
        if set(names_in) != set(INPUT_NAMES) or OUTPUT_NAMES[0] not in names_out:
            raise StudentModelError(
                f"student model {path} has inputs {names_in} and outputs {names_out}; "
                f"expected inputs {INPUT_NAMES} and output {OUTPUT_NAMES[0]!r}")
        try:
            kind = plan_kind(meta)
        except ValueError as e:
            raise StudentModelError(f"student model {path}: {e}: re-export it with this "
                                    "code's `uav-coverage export`") from None
        problem = shape_problem(session)
        if problem:
            raise StudentModelError(f"student model {path} does not fit this encoder: {problem}; "
                                    "re-export it with `uav-coverage export`")
        parts = self._split(data, session)
        # split: the whole network's session is let go (its weights again: about 9 MB a node);
        # _session is then the spatial part's (the same options)
        return (session if parts is None else parts[0]), meta, key, parts, kind

    def _split(self, data: bytes, session: ort.InferenceSession) -> Optional[tuple]:
        """``(spatial session, head session, pooled name, head input names)``: the network cut
        at its pooled spatial features (``features.onnx_split``), when both parts give the whole network's
        ``q`` bit for bit on probe batches (zeros, and seeded random ones at two sizes);
        None (the whole network is run) otherwise."""
        try:
            cut = split_spatial(data)
            if cut is None:
                return None
            parts = tuple(ort.InferenceSession(b, self._options(),
                                               providers=["CPUExecutionProvider"])
                          for b in (cut.spatial, cut.head))
            parts += (cut.pooled, tuple(i.name for i in parts[1].get_inputs()))
            rng = np.random.default_rng(0)
            for n, k, g, fill in ((2, 3, 8, False), (3, 5, 11, True), (5, 9, 16, True)):
                feeds = probe_inputs(n, k, g)
                if fill:
                    feeds = {name: (a if a.dtype == bool else
                                    rng.random(a.shape, dtype=np.float32))
                             for name, a in feeds.items()}
                want = session.run([OUTPUT_NAMES[0]], feeds)[0]
                if not np.array_equal(self._split_q(parts, feeds, None), want):
                    return None
            return parts
        except Exception:  # noqa: BLE001 - any failure: run the whole network
            return None

    @staticmethod
    def _split_q(parts: tuple, feeds: Mapping[str, np.ndarray],
                 pooled: Optional[np.ndarray]) -> np.ndarray:
        """``q`` from the two parts; ``pooled``: the spatial part's output if already run."""
        spatial_part, head, name, head_inputs = parts
        if pooled is None:
            pooled = spatial_part.run(None, {"spatial": feeds["spatial"]})[0]
        inputs = {n: (pooled if n == name else feeds[n]) for n in head_inputs}
        return head.run([OUTPUT_NAMES[0]], inputs)[0]

    def check_reload(self) -> bool:
        """Reload the model if its file changed since it was loaded; True if it did.
        A file that now fails to load keeps the model in use (``last_reload_error``)."""
        try:
            key = _file_key(self.model_path)
        except OSError as e:
            self.last_reload_error = f"student model {self.model_path}: {e}"
            return False
        if key == self._key:
            return False
        try:
            self._session, self.metadata, self._key, self._parts, kind = self._load()
            self.uses_plan = plan_used(self.metadata)
            if kind != self.plan.plan_kind:
                self.plan = PlanTracker(kind)   # another plan: made anew
            _release_freed_memory()
        except StudentModelError as e:
            self._key = key            # retry only when the file changes again
            self.last_reload_error = str(e)
            return False
        self.last_reload_error = None
        self.reloads += 1
        return True

    # ---------------------------------------------------------------- deciding
    @staticmethod
    def encode_inputs(snap: Snapshot, uav_id: int, claimed: Mapping[int, Cell],
                      plan: Optional[PlanTracker] = None) -> tuple[dict[str, np.ndarray], tuple]:
        """The network's inputs (batch of 1, by ONNX name) and the candidate cells. ``plan``
        (advanced by this call) gives the ``plan_steps`` feature; None leaves it 0."""
        steps = plan.costs(snap, uav_id) if plan is not None else None
        f = encode(snap, uav_id, claimed, steps)
        # the batch of one ``collate([f])`` makes (no padding to do), as views without copies
        return {name: getattr(f, name)[None] for name in INPUT_NAMES}, f.cells

    def q_values(self, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The network's raw ``q`` (B, K) on inputs keyed by ONNX name (scaled Q): its two
        parts when split (the same bits), else the whole network."""
        if self._parts is not None:
            return self._split_q(self._parts, inputs, None)
        feeds = {n: inputs[n] for n in INPUT_NAMES}
        return self._session.run([OUTPUT_NAMES[0]], feeds)[0]

    def prepare(self, snap: Snapshot, uav_id: int) -> None:
        """What the claims do not change, done ahead for ``snap``: the lane plan advanced (or
        made; the tracker keeps its work for the same snapshot), and, when the network is
        split (``features.onnx_split``), the encoding but the claims' features
        (``encoder.encode_ahead``) and the pooled spatial features (most of the network's
        time), kept for ``score`` on this very snapshot and UAV."""
        steps = self.plan.costs(snap, uav_id) if self.uses_plan else None
        if self._parts is not None:
            ahead = encode_ahead(snap, uav_id, steps)
            pooled = self._parts[0].run(None, {"spatial": ahead.features.spatial[None]})[0]
            self._ahead = (snap, uav_id, self._key, ahead, pooled)

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        if self.watch:
            self.check_reload()
        ahead = self._ahead               # kept: a decision again (a rejection) reuses it
        if not (ahead is not None and ahead[0] is snap and ahead[1] == uav_id
                and ahead[2] == self._key and self._parts is not None):
            ahead = None
        if ahead is None:
            inputs, cells = self.encode_inputs(snap, uav_id, claimed,
                                               self.plan if self.uses_plan else None)
        else:
            f = finish(ahead[3], claimed)
            inputs, cells = {name: getattr(f, name)[None] for name in INPUT_NAMES}, f.cells
        if ahead is None:
            q = self.q_values(inputs)
        else:
            q = self._split_q(self._parts, inputs, ahead[4])
        q = q[0, :len(cells)].astype(np.float64)
        # NaN -> 0 (fmax / fmin skip a NaN), then clipped to [0, 1] (+-inf -> 1 / 0), scaled
        # to [0, 100]
        scores = np.fmin(np.fmax(q, 0.0), 1.0) * Q_SCALE
        reasons = ("",) * len(cells)
        stage = guard_stage(snap.coverage_history, self.progress_guard_steps)
        if stage:
            keep = progress_mask(inputs["actions"][0, :len(cells)], stage, self.uses_plan)
            scores, changed = guard_scores(scores, keep)
            if changed:
                self.guarded += 1
                reasons = tuple("" if k else GUARD_REASON for k in keep)
        return ActionValues(uav_id, tuple(cells), tuple(scores.tolist()), reasons, self.name)
