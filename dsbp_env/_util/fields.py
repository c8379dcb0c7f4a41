"""Field metadata and the one validator of the frozen configuration dataclasses.

Each field of a config dataclass declares its check where it is defined::

    @dataclass(frozen=True)
    class VTConfig:
        k: int = integer(10, lo=1)  # samples per iteration
        a_max: float = real(3.0, lo=0.0, lo_open=True)  # [m/s^2]

        def __post_init__(self) -> None:
            validate_fields(self)  # then the checks that involve several fields

:func:`validate_fields` runs every field's check and stores the normalised value (``float``
for reals, ``int`` for NumPy integers, ``tuple`` for sequences). A bad value raises a
:class:`~dsbp_env.errors.ConfigError` naming ``Class.field``; a value of the wrong type raises
:class:`~dsbp_env.errors.ConfigTypeError`, which is also a ``TypeError``. A field without a
check is a programming error, reported the same way.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from dsbp_env.errors import ConfigError, ConfigTypeError, short_repr

CHECK = "dsbp_check"  # the metadata key of a field's check


def _bound_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"<= {hi:g}"
    return ""


@dataclass(frozen=True)
class Real:
    """A finite real number (not a bool) in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    optional: bool = False  # None is allowed

    def __call__(self, where: str, value: Any) -> Any:
        if value is None and self.optional:
            return None
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ConfigTypeError(f"{where} must be a number, got {short_repr(value)}")
        try:
            as_float = float(value)
        except OverflowError:  # an int beyond the float range
            as_float = math.inf
        low_bad = self.lo is not None and (
            as_float < self.lo or (self.lo_open and as_float == self.lo)
        )
        high_bad = self.hi is not None and as_float > self.hi
        if low_bad or high_bad or not math.isfinite(as_float):
            bounds = _bound_text(self.lo, self.hi, self.lo_open)
            joined = ", " if self.hi is not None else " and "
            raise ConfigError(
                f"{where} must be finite{joined + bounds if bounds else ''}, "
                f"got {short_repr(value)}"
            )
        return as_float


@dataclass(frozen=True)
class Int:
    """An integer (Python or NumPy, not a bool) in ``[lo, hi]``."""

    lo: int | None = None
    hi: int | None = None
    optional: bool = False  # None is allowed

    def __call__(self, where: str, value: Any) -> Any:
        if value is None and self.optional:
            return None
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            bounds = _bound_text(self.lo, self.hi, False)
            none = "None or " if self.optional else ""
            raise ConfigTypeError(
                f"{where} must be {none}an int{' ' + bounds if bounds else ''}, "
                f"got {short_repr(value)}"
            )
        value = int(value)
        if (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
            raise ConfigError(
                f"{where} must be an int {_bound_text(self.lo, self.hi, False)}, got {value}"
            )
        return value


@dataclass(frozen=True)
class Bool:
    """``True`` or ``False`` (not 0 / 1)."""

    def __call__(self, where: str, value: Any) -> Any:
        if not isinstance(value, bool):
            raise ConfigTypeError(f"{where} must be a bool, got {short_repr(value)}")
        return value


@dataclass(frozen=True)
class OneOf:
    """One of ``options`` (strings)."""

    options: tuple[Any, ...]
    optional: bool = False  # None is allowed

    def __call__(self, where: str, value: Any) -> Any:
        if value is None and self.optional:
            return None
        if not isinstance(value, str) or value not in self.options:
            error = ConfigError if isinstance(value, str) else ConfigTypeError
            raise error(f"{where} must be one of {self.options}, got {short_repr(value)}")
        return value


@dataclass(frozen=True)
class Text:
    """A string."""

    optional: bool = False  # None is allowed

    def __call__(self, where: str, value: Any) -> Any:
        if value is None and self.optional:
            return None
        if not isinstance(value, str):
            raise ConfigTypeError(f"{where} must be a str, got {short_repr(value)}")
        return value


@dataclass(frozen=True)
class Instance:
    """An instance of ``cls``; a dict is turned into one with ``from_dict`` if ``cls`` has it."""

    cls: type

    def __call__(self, where: str, value: Any) -> Any:
        if isinstance(value, Mapping) and hasattr(self.cls, "from_dict"):
            return self.cls.from_dict(dict(value))
        if not isinstance(value, self.cls):
            raise ConfigTypeError(
                f"{where} must be a {self.cls.__name__}, got {type(value).__name__}"
            )
        return value


@dataclass(frozen=True)
class Dict:
    """A dict with string keys (copied)."""

    what: str = "a dict"

    def __call__(self, where: str, value: Any) -> Any:
        if not isinstance(value, Mapping):
            raise ConfigTypeError(f"{where} must be {self.what}, got {short_repr(value)}")
        return dict(value)


@dataclass(frozen=True)
class Items:
    """A non-empty sequence (not a string) of items that each pass ``item``; stored as a tuple."""

    item: Callable[[str, Any], Any]
    what: str = "items"
    allow_empty: bool = False

    def __call__(self, where: str, value: Any) -> Any:
        if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__iter__"):
            raise ConfigTypeError(
                f"{where} must be a tuple of {self.what}, got {short_repr(value)}"
            )
        items = tuple(value)
        if not items and not self.allow_empty:
            raise ConfigError(
                f"{where} must be a non-empty tuple of {self.what}, got {short_repr(value)}"
            )
        return tuple(self.item(f"{where}[{i}]", v) for i, v in enumerate(items))


def _field(
    check: Callable[[str, Any], Any], default: Any = MISSING, default_factory: Any = MISSING
) -> Any:
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata={CHECK: check})
    return field(default=default, metadata={CHECK: check})


def real(
    default: float | None,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    optional: bool = False,
) -> Any:
    """A real field (see :class:`Real`)."""
    return _field(Real(lo, hi, lo_open, optional), default)


def integer(
    default: int | None, lo: int | None = None, hi: int | None = None, *, optional: bool = False
) -> Any:
    """An integer field (see :class:`Int`)."""
    return _field(Int(lo, hi, optional), default)


def flag(default: bool) -> Any:
    """A bool field."""
    return _field(Bool(), default)


def choice(default: str | None, options: tuple[str, ...], *, optional: bool = False) -> Any:
    """A field holding one of ``options``."""
    return _field(OneOf(tuple(options), optional), default)


def text(default: str | None, *, optional: bool = False) -> Any:
    """A string field."""
    return _field(Text(optional), default)


def instance(cls: type, default_factory: Callable[[], Any]) -> Any:
    """A field holding a ``cls`` (e.g. a nested config); a dict goes through ``from_dict``."""
    return _field(Instance(cls), default_factory=default_factory)


def mapping(default_factory: Callable[[], Any], what: str = "a dict") -> Any:
    """A dict field (copied on validation)."""
    return _field(Dict(what), default_factory=default_factory)


def items(
    default: tuple[Any, ...],
    item: Callable[[str, Any], Any],
    what: str,
    *,
    allow_empty: bool = False,
) -> Any:
    """A tuple field whose items each pass ``item`` (e.g. ``Int(lo=1)``)."""
    return _field(Items(item, what, allow_empty), default)


def validate_fields(obj: Any) -> None:
    """Run the check of every field of dataclass ``obj`` and store the normalised values."""
    owner = type(obj).__name__
    for f in fields(obj):
        check = f.metadata.get(CHECK)
        if check is None:
            raise ConfigError(f"{owner}.{f.name} has no declared check (a programming error)")
        value = getattr(obj, f.name)
        new = check(f"{owner}.{f.name}", value)
        if new is not value:
            object.__setattr__(obj, f.name, new)


def field_ranges(cls: type) -> dict[str, tuple[float, float]]:
    """``{field: (lo, hi)}`` of the fields of ``cls`` whose numeric check has both bounds."""
    out: dict[str, tuple[float, float]] = {}
    for f in fields(cls):
        check = f.metadata.get(CHECK)
        if isinstance(check, Real | Int) and check.lo is not None and check.hi is not None:
            out[f.name] = (check.lo, check.hi)
    return out
