"""Helpers that turn configuration mistakes into ``ValueError`` naming the field."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

__all__ = ["require", "check_positive", "check_nonnegative", "from_mapping", "coerce"]

T = TypeVar("T")


def require(condition: bool, owner: str, field: str, message: str) -> None:
    """Raise ``ValueError("<owner>.<field>: <message>")`` unless ``condition``."""
    if not condition:
        raise ValueError(f"{owner}.{field}: {message}")


def _finite(value: Any) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def check_positive(owner: str, field: str, value: Any, *, allow_inf: bool = False) -> None:
    """Require ``value > 0`` (finite unless ``allow_inf``)."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    ok = ok and value > 0 and (allow_inf or _finite(value)) and not math.isnan(value)
    require(ok, owner, field, f"must be a positive number, got {value!r}")


def check_nonnegative(owner: str, field: str, value: Any) -> None:
    """Require a finite ``value >= 0``."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    ok = ok and _finite(value) and value >= 0
    require(ok, owner, field, f"must be a finite number >= 0, got {value!r}")


def from_mapping(cls: type[T], data: Mapping[str, Any], base: T | None = None) -> T:
    """Build the dataclass ``cls`` from a mapping, rejecting unknown keys.

    Parameters
    ----------
    cls
        A dataclass type.
    data
        Field values; keys that are not fields of ``cls`` raise ``ValueError``.
    base
        Instance whose values fill the fields that ``data`` leaves out
        (defaults of ``cls`` when ``None``).
    """
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ValueError(
            f"{cls.__name__}: unknown field(s) {unknown}; valid fields are {names}"
        )
    if base is None:
        return cls(**dict(data))
    return dataclasses.replace(base, **dict(data))  # type: ignore[type-var]


def coerce(cls: type[T], value: Any, presets: Mapping[str, T], what: str) -> T:
    """Turn a preset name, a mapping or an instance into an instance of ``cls``.

    A mapping may name a preset under the key ``"preset"`` and override fields.
    """
    if isinstance(value, cls):
        return value
    if isinstance(value, str):
        if value not in presets:
            raise ValueError(f"{what}: unknown preset {value!r}; choose from {sorted(presets)}")
        return presets[value]
    if isinstance(value, Mapping):
        data = dict(value)
        base = None
        if "preset" in data:
            base = coerce(cls, data.pop("preset"), presets, what)
        return from_mapping(cls, data, base)
    raise ValueError(
        f"{what}: expected a preset name {sorted(presets)}, a dict or a {cls.__name__}, "
        f"got {type(value).__name__}"
    )
