"""Helpers that turn configuration mistakes into ``ValueError`` naming the field."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

__all__ = ["require", "is_real", "check_positive", "check_positives", "check_positive_values",
           "check_nonnegative", "check_integer", "check_poses", "MAX_POSE_POSITION",
           "MAX_POSE_HEADING", "normalize_numbers", "from_mapping", "coerce", "sub_config"]

#: Largest ``|x|``, ``|y|`` [m] of a given pose: beyond it a float's spacing (1e-10 m at
#: 1e6 m) and the kernel's heading arithmetic no longer describe a robot's motion.
MAX_POSE_POSITION = 1e6
#: Largest ``|theta|`` [rad] of a given pose (about 160 000 turns).
MAX_POSE_HEADING = 1e6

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


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number: Python or numpy, not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_positive(owner: str, field: str, value: Any, *, allow_inf: bool = False,
                   high: float = math.inf) -> None:
    """Require a real ``value > 0`` (finite unless ``allow_inf``), at most ``high``."""
    ok = is_real(value) and not math.isnan(value) and value > 0
    ok = ok and (allow_inf or _finite(value))
    require(ok, owner, field, f"must be a positive number, got {value!r}")
    require(value <= high, owner, field, f"must be at most {high}, got {value!r}")


def check_positives(owner: str, **values: Any) -> None:
    """:func:`check_positive` of each keyword argument (a gain, a length), by its name."""
    for field, value in values.items():
        check_positive(owner, field, value)


def check_positive_values(owner: str, **values: Any) -> None:
    """Require every entry of each keyword argument (a number or an array of them, e.g.
    a batch of reference parameters) to be a finite real number > 0."""
    for field, value in values.items():
        try:
            arr = np.asarray(value, dtype=np.float64)
            ok = not isinstance(value, (bool, np.bool_)) and bool(
                np.all(np.isfinite(arr)) and np.all(arr > 0))
        except (TypeError, ValueError):
            ok = False
        require(ok, owner, field, f"must be > 0, got {value!r}")


def check_poses(name: str, value: Any, shapes: tuple[tuple[int, ...], ...] = ((3,),)
                ) -> np.ndarray:
    """``value`` as a float64 array of poses ``(x [m], y [m], theta [rad])`` of one of
    ``shapes``: real numbers (not bool), finite, ``|x|, |y| <=`` :data:`MAX_POSE_POSITION`
    and ``|theta| <=`` :data:`MAX_POSE_HEADING`; else ``ValueError`` naming ``name``."""
    try:
        p = np.asarray(value)
    except (TypeError, ValueError):
        p = np.asarray(None)
    if p.dtype.kind not in "iuf" or p.shape not in shapes:
        expected = " or ".join(str(s) for s in shapes)
        raise ValueError(f"{name}: expected (x, y, theta) real numbers of shape {expected}, "
                         f"got {value!r}")
    p = p.astype(np.float64)
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: must be finite (x, y, theta), got {value!r}")
    if np.any(np.abs(p[..., :2]) > MAX_POSE_POSITION):
        raise ValueError(f"{name}: |x|, |y| must be at most {MAX_POSE_POSITION:g} m, got "
                         f"{value!r}")
    if np.any(np.abs(p[..., 2]) > MAX_POSE_HEADING):
        raise ValueError(f"{name}: |theta| must be at most {MAX_POSE_HEADING:g} rad, got "
                         f"{value!r}")
    return p


def check_nonnegative(owner: str, field: str, value: Any, high: float = math.inf) -> None:
    """Require a finite real ``value >= 0``, at most ``high``."""
    ok = is_real(value) and _finite(value) and value >= 0
    require(ok, owner, field, f"must be a finite number >= 0, got {value!r}")
    require(value <= high, owner, field, f"must be at most {high}, got {value!r}")


def check_integer(owner: str, field: str, value: Any, low: int, high: int) -> None:
    """Require a whole number (Python or numpy, not a bool) in ``[low, high]``."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
    require(ok and low <= value, owner, field, f"must be an integer >= {low}, got {value!r}")
    require(value <= high, owner, field, f"must be at most {high}, got {value!r}")


def normalize_numbers(obj: Any, floats: tuple[str, ...] = (), ints: tuple[str, ...] = ()
                      ) -> None:
    """Store the (validated) fields of the frozen dataclass ``obj`` as Python
    ``float`` and ``int`` (numpy scalars are accepted as input)."""
    for name in floats:
        object.__setattr__(obj, name, float(getattr(obj, name)))
    for name in ints:
        object.__setattr__(obj, name, int(getattr(obj, name)))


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


def sub_config(cls: type[T], value: Any, what: str) -> T:
    """A part of an env's configuration: ``None`` (the defaults of ``cls``), an
    instance, or a mapping of its fields (unknown keys raise ``ValueError``)."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        return from_mapping(cls, value)
    raise ValueError(f"env.{what}: expected a dict or {cls.__name__}, got {type(value).__name__}")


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
