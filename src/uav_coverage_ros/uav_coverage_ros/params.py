"""Declared, described and range-checked ROS parameters.

Each parameter is a ``Param``: name, default, unit, description and range. ``declare_all``
declares them with a ``ParameterDescriptor`` (so ``ros2 param describe`` shows unit and range)
and returns their values, or raises ``ParamError`` naming the parameter and what to fix.

A parameter is read once, at start, unless it says ``dynamic=True``: the others are declared
``read_only``, so ``ros2 param set`` is refused ("read-only") instead of succeeding and
changing nothing. A dynamic one is range-checked when set and its new value lands in the
dict ``declare_all`` returned (the node reads it from there).

``use_sim_time``: refused. The swarm's deadlines (rounds, chain waits, arrival, start-up) are
wall-clock durations the nodes measure with the monotonic clock, so simulated time would
only move the stamps; a node started with ``use_sim_time:=true`` stops with one line saying
so, and setting it later is refused.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)


class ParamError(ValueError):
    """A parameter value the node cannot start with; the message names the parameter."""


@dataclass(frozen=True)
class Param:
    """name, default (its Python type is the parameter's type), unit (``s``, ``cells``, ``-``),
    description, and an inclusive range ``lo..hi`` (numbers) or ``choices`` (strings)."""

    name: str
    default: Any
    unit: str
    description: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    choices: Optional[Sequence[str]] = None
    dynamic: bool = False

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=f"[{self.unit}] {self.description}",
                                read_only=not self.dynamic)
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, int) and self.lo is not None:
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        elif isinstance(self.default, float) and self.lo is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo),
                                                         to_value=float(self.hi), step=0.0)]
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        return d

    def check(self, value: Any) -> None:
        """Raise ParamError when ``value`` is outside the range or the choices."""
        if self.choices and value not in self.choices:
            raise ParamError(f"parameter '{self.name}' = {value!r} is not one of "
                             f"{', '.join(self.choices)}")
        numeric = self.lo is not None and not isinstance(value, bool)
        if numeric and not self.lo <= value <= self.hi:
            raise ParamError(f"parameter '{self.name}' = {value!r} [{self.unit}] is outside "
                             f"its range {self.lo}..{self.hi}")


_TYPE_WORDS = {bool: "true or false", int: "a whole number (e.g. 3)",
               float: "a decimal number (write 1.0, not 1)", str: "a string"}


SIM_TIME = "use_sim_time"
SIM_TIME_REFUSED = (f"parameter '{SIM_TIME}' = true is not supported: the swarm's deadlines "
                    "are wall-clock durations (rounds, chain waits, arrival); run without it")


def _given(node, name: str) -> str:
    """The value given for ``name`` on the command line or in a params file, as text."""
    override = getattr(node, "_parameter_overrides", {}).get(name)
    return "" if override is None else f", got {override.value!r}"


def declare_all(node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter on ``node`` and return ``{name: value}``; ParamError on a value
    of the wrong type or out of range, or on ``use_sim_time`` true. The dict is live: a
    ``dynamic`` parameter set later is checked and written into it."""
    if node.has_parameter(SIM_TIME) and node.get_parameter(SIM_TIME).value:
        raise ParamError(SIM_TIME_REFUSED)
    values: dict[str, Any] = {}
    for p in params:
        try:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except InvalidParameterTypeException:
            words = _TYPE_WORDS[type(p.default)]
            raise ParamError(f"parameter '{p.name}' must be {words}{_given(node, p.name)}"
                             ) from None
        except InvalidParameterValueException:
            raise ParamError(f"parameter '{p.name}' is outside its range {p.lo}..{p.hi} "
                             f"[{p.unit}]") from None
        except ParameterException as e:
            raise ParamError(f"parameter '{p.name}': {e}") from None
        p.check(value)
        values[p.name] = value
    _watch(node, {p.name: p for p in params}, values)
    return values


def _watch(node, params: dict[str, Param], values: dict[str, Any]) -> None:
    """Check a later ``set_parameters``: refuse ``use_sim_time`` true and out-of-range values
    of the dynamic parameters; write the accepted ones into ``values``."""
    from rcl_interfaces.msg import SetParametersResult

    def on_set(changes) -> SetParametersResult:
        for c in changes:
            if c.name == SIM_TIME and c.value:
                return SetParametersResult(successful=False, reason=SIM_TIME_REFUSED)
            p = params.get(c.name)
            if p is not None and p.dynamic:
                try:
                    p.check(c.value)
                except ParamError as e:
                    return SetParametersResult(successful=False, reason=str(e))
        for c in changes:
            if c.name in params and params[c.name].dynamic:
                values[c.name] = c.value
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def declare_id_list(node, name: str, description: str) -> Optional[frozenset[int]]:
    """Declare ``name``, an integer-array parameter of UAV ids (no default: unset is allowed);
    return the ids, or None when unset or empty (meaning every UAV). ParamError names it."""
    from rclpy.parameter import Parameter

    try:
        value = node.declare_parameter(name, Parameter.Type.INTEGER_ARRAY,
                                       ParameterDescriptor(name=name, description=description,
                                                           read_only=True)
                                       ).value
    except InvalidParameterTypeException:
        raise ParamError(f"parameter '{name}' must be a list of whole numbers, e.g. "
                         f"{name}:=[0,2] (or [] for every UAV)") from None
    if not value:
        return None
    bad = [v for v in value if v < 0]
    if bad:
        raise ParamError(f"parameter '{name}': ids must be >= 0, got {bad}")
    return frozenset(int(v) for v in value)
