"""The arguments of a training run (cleanrl style): one dataclass, one docstring per field.

``uav-coverage train`` builds its options from these fields (the docstrings are the help
text, read with ``field_docs``); a run stores them in ``RUN/args.json`` and in every
checkpoint. Defaults are the paper's Table II (AdamW, lr 3e-4, weight decay 1e-5,
ReduceLROnPlateau 0.5 / 5, early stopping 15, 60 epochs, batch 32) and its 13/4/3 split of
20 episodes (fractions 0.65 / 0.2 / 0.15). Torch-free, so ``--help`` stays fast.
"""
from __future__ import annotations

import ast
import inspect
import typing
from dataclasses import MISSING, asdict, dataclass, fields
from typing import Optional

from uav_coverage_core.features.encoder import FEATURE_SETS
from uav_coverage_core.planners.plan_tracker import TRACKER_KINDS
from uav_coverage_core.scenario.generator import TABLE2_SIDES, TABLE2_UAVS, team_range

RUN_FILES = {"args": "args.json", "log": "log.csv", "metrics": "metrics.json",
             "curves": "curves.png", "onnx": "student.onnx", "data": "data_summary.json"}
# options `--resume` may change; any other must stay as the run was started
RESUMABLE_OVERRIDES = ("data", "out", "epochs", "threads", "device", "progress",
                       "tensorboard", "export", "dagger_rounds", "cache_dir", "mirror")


@dataclass
class TrainArgs:
    data: str = ""
    """folder of mission bags (searched recursively; `uav-coverage collect` or the teacher
    node's recorder write them)"""
    exclude_uavs: tuple[int, ...] = ()
    """starting team sizes [UAVs] to leave out (leave-N-out students): every episode whose
    first decision sees this many UAVs is dropped before the split, and DAgger redraws the
    scenarios that start with one of them; e.g. 2 4 or 2,4"""
    out: str = "runs/train"
    """run folder: checkpoints/, log.csv, metrics.json, curves.png, student.onnx"""
    seed: int = 1
    """seed of the split, the weights' initialisation, the batch order and dropout"""
    threads: int = 1
    """torch CPU threads (torch.set_num_threads); more only on cores no one else uses (on 2
    shared cores 2 threads ran an epoch 7x slower than 1)"""
    device: str = "cpu"
    """torch device to train on (cpu, cuda, cuda:0, ...)"""
    torch_deterministic: bool = True
    """deterministic torch algorithms (torch.use_deterministic_algorithms, cudnn)"""
    epochs: int = 60
    """most epochs per training round (the paper: 60)"""
    batch_size: int = 32
    """decisions per batch; a batch holds one grid size only"""
    lr: float = 3e-4
    """AdamW learning rate"""
    weight_decay: float = 1e-5
    """AdamW weight decay"""
    lr_factor: float = 0.5
    """ReduceLROnPlateau factor on the validation loss"""
    lr_patience: int = 5
    """ReduceLROnPlateau patience [epochs]"""
    early_stop_patience: int = 15
    """stop a round after this many epochs without a better validation loss"""
    lambda_mse: float = 1.0
    """weight of the confidence-weighted MSE (eq. 25)"""
    lambda_rank: float = 1.0
    """weight of the adaptive pairwise ranking loss (eq. 25)"""
    lambda_stay: float = 1.0
    """weight of the coverage-aware stay penalty (eq. 25)"""
    lambda_choice: float = 0.0
    """weight of a choice term beyond the paper's eq. 25 (learning/losses.py; 0: off, the
    paper's objective): the network's pick as a softmax (temperature 0.02 scaled Q) taught to
    land on the teacher's best move however close the runner-up"""
    rank_margin: float = 0.05
    """the ranking loss's base margin delta_0 (eq. 27; scaled Q: 0.05 is 5 teacher points, the
    paper's); pairs of candidates closer than delta_0 (1 + sigma) are left to the MSE alone"""
    mirror: bool = False
    """mirror each training row at random in x and/or in y (learning/augment.py; the rules
    are symmetric, so a mirrored row is a valid one: four times the states)"""
    val_fraction: float = 0.2
    """share of the episodes held out for validation (the paper: 4 of 20)"""
    test_fraction: float = 0.15
    """share of the episodes held out for the final test (the paper: 3 of 20)"""
    cache_dir: str = ""
    """where the encoded episodes (one .npz each) are cached; empty: DATA/.feature_cache"""
    dagger_rounds: int = 0
    """DAgger rounds after the first training: roll the student out, label, retrain"""
    dagger_episodes: int = 10
    """fresh random scenarios the student flies per DAgger round"""
    teacher: str = "expert"
    """planner (registry name) that labels the states the student visits"""
    dagger_seed: int = 1
    """seed of the DAgger scenarios (round k, episode i: a scenario seed drawn from (seed, k,
    i), never one of the training data's scenario seeds)"""
    dagger_sides: tuple[int, ...] = TABLE2_SIDES
    """grid sides [cells] of the DAgger scenarios (Table II by default)"""
    dagger_uavs: tuple[int, ...] = TABLE2_UAVS
    """smallest and largest team of the DAgger scenarios (Table II's 1 7 by default; the map
    families keep their own 4-16)"""
    dagger_mix: bool = True
    """DAgger scenarios with `collect`'s shares of dynamic obstacles, static walls and UAV
    failures/joins (off: plain Table II scenarios)"""
    dagger_max_steps: int = 300
    """step limit of a DAgger rollout (a poor student may never reach tau)"""
    dagger_map_share: float = 0.0
    """fraction of DAgger scenarios drawn from the map families instead (rooms, mazes,
    aisles, random obstacles from one site or scattered: `collect --map-share`)"""
    progress: bool = True
    """show tqdm progress bars"""
    tensorboard: bool = True
    """also write TensorBoard logs to RUN/tb when the tensorboard package is installed"""
    export: bool = True
    """export the best model to RUN/student.onnx at the end"""
    init_onnx: str = ""
    """start from the weights of this exported student (.onnx, e.g. models/student.onnx)
    instead of random ones: fine-tuning when its training run is gone (empty: random)"""
    cnn_channels: tuple[int, ...] = (16, 32, 64)
    """output channels of the spatial encoder's three conv blocks (the shipped student's; the
    paper's 64 128 256 fly no better here and are most of a drone's decision time); with
    --init-onnx of other widths the spatial encoder starts fresh and every other weight is
    taken from the file"""

    features: str = "full"
    """the action features the network sees: full (every one) or paper (no plan_steps and no
    compactness, the two this project added: a student that needs no lane plan, what an LLM
    teacher can teach; features/encoder.py FEATURE_SETS)"""
    plan_kind: str = "auto"
    """the onboard lane plan the plan_steps feature is computed against, in training and on
    the drone (the model carries it): auto (the detour rule picks lanes or regions; the
    students before 2026-12-25) or flown (the shipped student's: the expert teacher's own
    choice, each kind of plan flown whole from the state, the fastest kept; a plan then
    costs a few headless flights)"""

    def __post_init__(self):
        self.dagger_sides = tuple(int(s) for s in self.dagger_sides)
        self.dagger_uavs = team_range(self.dagger_uavs, "dagger_uavs")
        self.exclude_uavs = tuple(sorted({int(n) for n in self.exclude_uavs}))
        self.cnn_channels = tuple(int(c) for c in self.cnn_channels)
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the first bad field."""
        positive = ("threads", "epochs", "batch_size", "lr_patience", "early_stop_patience",
                    "dagger_episodes", "dagger_max_steps")
        for name in positive:
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("lr", "lr_factor"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.lr_factor < 1:
            raise ValueError(f"lr_factor must be < 1, got {self.lr_factor}")
        for name in ("weight_decay", "lambda_mse", "lambda_rank", "lambda_stay", "lambda_choice",
                     "rank_margin", "seed", "dagger_rounds", "dagger_seed"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        v, t = self.val_fraction, self.test_fraction
        if not (0 <= v < 1 and 0 <= t < 1 and v + t < 1):
            raise ValueError(f"val_fraction ({v}) and test_fraction ({t}) must be in [0, 1) "
                             "and leave a share for training")
        if not 0.0 <= self.dagger_map_share <= 1.0:
            raise ValueError(f"dagger_map_share must be a fraction in [0, 1], got "
                             f"{self.dagger_map_share}")
        if self.dagger_episodes > 100_000:
            raise ValueError(f"dagger_episodes must be <= 100000, got {self.dagger_episodes}")
        if not self.dagger_sides or min(self.dagger_sides) < 2:
            raise ValueError(f"dagger_sides must be grid sides >= 2, got {self.dagger_sides}")
        if len(self.cnn_channels) != 3 or min(self.cnn_channels) < 1:
            raise ValueError(f"cnn_channels must be three widths >= 1 (e.g. 64 128 256), got "
                             f"{self.cnn_channels}")
        if self.features not in FEATURE_SETS:
            raise ValueError(f"features must be one of {', '.join(FEATURE_SETS)}, got "
                             f"{self.features!r}")
        if self.plan_kind not in TRACKER_KINDS:
            raise ValueError(f"plan_kind must be one of {', '.join(TRACKER_KINDS)}, got "
                             f"{self.plan_kind!r}")
        if self.exclude_uavs and self.exclude_uavs[0] < 1:
            raise ValueError(f"exclude_uavs must be team sizes >= 1, got {self.exclude_uavs}")
        lo, hi = self.dagger_uavs
        if self.dagger_rounds and set(range(lo, hi + 1)) <= set(self.exclude_uavs):
            raise ValueError(f"exclude_uavs {self.exclude_uavs} leaves no team size for the "
                             f"DAgger scenarios ({lo}-{hi} UAVs): exclude fewer or use no "
                             "DAgger rounds")

    @property
    def train_fraction(self) -> float:
        return 1.0 - self.val_fraction - self.test_fraction

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> "TrainArgs":
        """The args of a saved run; unknown keys are an error (a run of other code)."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown training argument(s): {', '.join(unknown)}")
        return cls(**data)


def field_docs(cls=TrainArgs) -> dict[str, str]:
    """``{field: docstring}`` of a dataclass written with a string literal under each field."""
    try:
        tree = ast.parse(inspect.getsource(cls))
    except (OSError, TypeError):            # no source (a frozen install): no help text
        return {}
    body = tree.body[0].body
    docs = {}
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def field_types(cls=TrainArgs) -> dict[str, type]:
    """``{field: annotation}`` resolved (``tuple[int, ...]`` stays a typing alias)."""
    return typing.get_type_hints(cls)


def field_default(name: str, cls=TrainArgs):
    f = next(f for f in fields(cls) if f.name == name)
    return f.default if f.default is not MISSING else f.default_factory()  # type: ignore


def changed_on_resume(saved: TrainArgs, given: dict) -> Optional[str]:
    """The first option of ``given`` that differs from ``saved`` and may not change on
    ``--resume`` (None if all may)."""
    for k, v in given.items():
        cur = getattr(saved, k)
        if isinstance(cur, tuple):
            v = tuple(v)
        if k not in RESUMABLE_OVERRIDES and v != cur:
            return k
    return None
