"""The rosbags typestore of the mission bags: ROS 2 Jazzy's standard types plus the project's
``uav_coverage_msgs`` types, registered from their ``.msg`` text. Pure Python, no rclpy.

The ``.msg`` folder is looked up in this order:
1. the source tree beside this package (``src/uav_coverage_msgs/msg`` of a checkout),
2. every prefix of ``AMENT_PREFIX_PATH``: ``<prefix>/share/uav_coverage_msgs/msg`` (an
   installed, sourced workspace),
or given explicitly (``mission_typestore(msg_dir=...)``).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

# the mission topics and their types (``topics``: re-exported for the writer and the reader)
from ..topics import (ACTION_VALUE_TYPE, AGENT_STATE_TYPE, INTENT_TOPIC,  # noqa: F401
                      INTENT_TYPE, MSG_PACKAGE, STATE_TOPIC, STATES_TYPE, STATUS_TOPIC,
                      STATUS_TYPE)

MISSION_TOPICS: tuple[tuple[str, str], ...] = (
    (STATE_TOPIC, STATES_TYPE),
    (INTENT_TOPIC, INTENT_TYPE),
    (STATUS_TOPIC, STATUS_TYPE),
)

_CACHE: dict[Path, object] = {}


def _source_tree_dir(package: str) -> Path:
    # bags/typestore.py -> bags -> uav_coverage_core (module) -> src/uav_coverage_core -> src
    return Path(__file__).resolve().parents[3] / package / "msg"


def candidate_msg_dirs(package: str = MSG_PACKAGE) -> list[Path]:
    """Every folder that may hold the package's ``.msg`` files, in lookup order."""
    dirs = [_source_tree_dir(package)]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share" / package / "msg")
    return dirs


def find_msg_dir(package: str = MSG_PACKAGE) -> Path:
    """The first folder of ``candidate_msg_dirs`` that holds ``.msg`` files."""
    tried = candidate_msg_dirs(package)
    for d in tried:
        if d.is_dir() and any(d.glob("*.msg")):
            return d
    raise FileNotFoundError(
        f"no .msg files of {package} found; looked in: {', '.join(map(str, tried))}. "
        f"Run from a checkout, source an installed workspace (AMENT_PREFIX_PATH), or pass "
        f"msg_dir= the folder holding {package}'s .msg files")


def types_from_msg_dir(msg_dir: str | Path, package: str = MSG_PACKAGE) -> dict:
    """The rosbags type definitions (``package/msg/<file stem>``) of every ``.msg`` file in
    ``msg_dir``."""
    msg_dir = Path(msg_dir)
    files = sorted(msg_dir.glob("*.msg"))
    if not files:
        raise FileNotFoundError(f"no .msg files in {msg_dir}: give the folder holding the "
                                "interface package's .msg files")
    types: dict = {}
    for f in files:
        types.update(get_types_from_msg(f.read_text(), f"{package}/msg/{f.stem}"))
    return types


def mission_typestore(msg_dir: Optional[str | Path] = None):
    """Jazzy's typestore with the ``uav_coverage_msgs`` types registered (from ``msg_dir`` or
    the folder ``find_msg_dir`` finds). Cached per folder: treat the result as read-only."""
    folder = Path(msg_dir) if msg_dir is not None else find_msg_dir()
    key = folder.resolve()
    store = _CACHE.get(key)
    if store is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        store.register(types_from_msg_dir(folder))
        _CACHE[key] = store
    return store


_SCHEMA_CACHE: dict[frozenset, object] = {}


def typestore_from_schemas(schemas: dict[str, str]):
    """A Jazzy typestore with the types of ``{msgtype: ros2msg definition}`` registered
    (definitions as MCAP schemas and rosbag2 store them, dependencies concatenated). Cached
    per set of definitions, so the bags of one collection share one compiled store: treat
    the result as read-only."""
    key = frozenset(schemas.items())
    store = _SCHEMA_CACHE.get(key)
    if store is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        for name, text in schemas.items():
            store.register(get_types_from_msg(text, name))
        _SCHEMA_CACHE[key] = store
    return store
