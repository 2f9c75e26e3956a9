"""Declared, described and range-checked ROS parameters.

Each parameter is a ``Param``: name, default, unit, description and range. ``declare_all``
declares them with a ``ParameterDescriptor`` (so ``ros2 param describe`` shows unit and range)
and returns their values, or raises ``ParamError`` naming the parameter and what to fix.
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

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=f"[{self.unit}] {self.description}")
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


def declare_all(node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter on ``node`` and return ``{name: value}``; ParamError on a value
    of the wrong type or out of range."""
    values: dict[str, Any] = {}
    for p in params:
        try:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except InvalidParameterTypeException:
            words = _TYPE_WORDS[type(p.default)]
            raise ParamError(f"parameter '{p.name}' must be {words}") from None
        except InvalidParameterValueException:
            raise ParamError(f"parameter '{p.name}' is outside its range {p.lo}..{p.hi} "
                             f"[{p.unit}]") from None
        except ParameterException as e:
            raise ParamError(f"parameter '{p.name}': {e}") from None
        p.check(value)
        values[p.name] = value
    return values


def declare_id_list(node, name: str, description: str) -> Optional[frozenset[int]]:
    """Declare ``name``, an integer-array parameter of UAV ids (no default: unset is allowed);
    return the ids, or None when unset or empty (meaning every UAV). ParamError names it."""
    from rclpy.parameter import Parameter

    try:
        value = node.declare_parameter(name, Parameter.Type.INTEGER_ARRAY,
                                       ParameterDescriptor(name=name, description=description)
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
