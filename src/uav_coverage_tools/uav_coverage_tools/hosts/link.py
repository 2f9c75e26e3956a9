"""Link properties of the radio medium, and their text form ``delay=20ms,jitter=5ms,
loss=5%,rate=2mbit``.

- ``delay``: one-way delay of every frame (``ms``, ``s``, ``us``; a bare number is ms).
- ``jitter``: each frame's delay is drawn uniformly from ``delay ± jitter`` (never below 0);
  a link never reorders frames (a later frame leaves no earlier than the one before it).
- ``loss``: the chance that one frame is lost, per receiver (``5%`` or ``0.05``).
- ``rate``: the sender's radio rate (``kbit``, ``mbit``, ``bit``, ``kbps``/``mbps`` bytes):
  a frame occupies the sender's radio ``size / rate`` seconds, broadcast frames once;
  ``0`` or absent: unlimited.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass

_TIME = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "": 1e-3}
_RATE = {"bit": 1.0, "kbit": 1e3, "mbit": 1e6, "gbit": 1e9,
         "bps": 8.0, "kbps": 8e3, "mbps": 8e6, "": 1.0}
KEYS = ("delay", "jitter", "loss", "rate")


class LinkError(ValueError):
    """A link text that cannot be read; the message says what to write."""


@dataclass(frozen=True)
class Link:
    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0        # 0..1, per frame and receiver
    rate_bps: float = 0.0    # [bit/s]; 0: unlimited

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Link":
        return cls(**{k: float(v) for k, v in d.items() if k in cls.__dataclass_fields__})

    def describe(self) -> str:
        parts = [f"delay={self.delay_s * 1e3:g}ms"]
        if self.jitter_s:
            parts.append(f"jitter={self.jitter_s * 1e3:g}ms")
        if self.loss:
            parts.append(f"loss={self.loss * 100:g}%")
        if self.rate_bps:
            parts.append(f"rate={self.rate_bps / 1e3:g}kbit")
        return ",".join(parts)

    @property
    def perfect(self) -> bool:
        return not (self.delay_s or self.jitter_s or self.loss or self.rate_bps)


def _number(key: str, text: str, units: dict, what: str) -> float:
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([a-zA-Z]*)\s*", text)
    if not m or m.group(2).lower() not in units:
        raise LinkError(f"--link {key}={text!r}: write a number with a unit ({what}), "
                        f"e.g. {key}=" + ("20ms" if units is _TIME else "2mbit"))
    return float(m.group(1)) * units[m.group(2).lower()]


def parse_link(text: str, base: Link = Link()) -> Link:
    """``delay=20ms,jitter=5ms,loss=5%,rate=2mbit`` (any subset, any order) on top of ``base``;
    LinkError naming the bad part."""
    values = base.to_dict()
    for part in filter(None, (p.strip() for p in (text or "").split(","))):
        key, sep, value = part.partition("=")
        key = key.strip().lower()
        if not sep or key not in KEYS:
            raise LinkError(f"--link {part!r}: expected KEY=VALUE with KEY one of "
                            f"{', '.join(KEYS)} (e.g. delay=20ms,jitter=5ms,loss=5%,rate=2mbit)")
        if key in ("delay", "jitter"):
            v = _number(key, value, _TIME, "us, ms or s")
            if v > 10:
                raise LinkError(f"--link {key}={value}: at most 10 s")
            values[f"{key}_s"] = v
        elif key == "loss":
            v = value.strip()
            try:
                loss = float(v[:-1]) / 100 if v.endswith("%") else float(v)
            except ValueError:
                raise LinkError(f"--link loss={value!r}: write a percentage (5%) or a "
                                "fraction (0.05)") from None
            if not 0 <= loss <= 1:
                raise LinkError(f"--link loss={value}: must be 0..100 %")
            values["loss"] = loss
        else:
            values["rate_bps"] = _number(key, value, _RATE, "bit, kbit, mbit, kbps or mbps")
    return Link(**values)
