"""Typed parameter schemas of controllers, read from the signatures that hold their defaults.

A controller factory takes flat keyword parameters (a scenario's ``[controller.NAME]`` table, a
campaign's ``controller.*`` paths, ``make_controller(name, **kw)``). Its :class:`ParamSchema` is
built with :meth:`ParamSchema.from_callables` from the ``__init__`` signatures of the components
it builds (guidance, autopilot, ...): names, defaults and type hints come from there, so they
cannot drift apart; the factory adds the documented physical range of each number. A schema
checks a mapping with :meth:`ParamSchema.check`:

* an unknown key is refused, with the allowed names;
* a value must match the hint: ``float`` takes an int or a float (never a bool) that is finite and
  within its range; ``int`` an int; ``bool`` true or false; ``str`` a string (from ``choices``
  when given); a dataclass (e.g. the design model ``NomotoParams``) an instance or a table of
  its fields, checked the same way; ``dict`` a table;
* every message names the field (``controller.vf-smc.delta_m: expected a number ..., got '8'``).

A factory registered by a user without a schema still works; :func:`shipgnc.core.registry.make_controller`
then turns the ``TypeError`` of an unexpected keyword into a ValueError naming the controller.
"""
from __future__ import annotations

import functools
import inspect
import math
import types
import typing
from dataclasses import MISSING, dataclass, fields, is_dataclass, replace
from typing import Any, Callable, Mapping

_NO_DEFAULT = object()


def as_float(value) -> float:
    """``float(value)`` for a number from a file, an integer too large for a double becoming +-inf
    (so that the caller's finiteness check refuses it with the field's name, where ``float``
    would raise OverflowError)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def short_repr(value) -> str:
    """``repr`` of a value from a file for an error message, cut to 80 characters (a 400-digit
    integer stays readable)."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


@dataclass(frozen=True)
class Param:
    """One keyword parameter.

    Parameters
    ----------
    name : str
        Keyword name.
    kinds : tuple of type
        Accepted types from the hint (``float``, ``int``, ``bool``, ``str``, ``dict``, a dataclass);
        empty means anything.
    default : Any
        Default value (``_NO_DEFAULT`` when required).
    lo, hi : float or None
        Closed range of a number (``lo_open`` makes the lower end open).
    lo_open : bool
        Exclude ``lo`` itself.
    choices : tuple of str
        Allowed strings (empty: any string).
    owner : str
        The callable the parameter belongs to (``HeadingSMC``).
    """

    name: str
    kinds: tuple = ()
    default: Any = _NO_DEFAULT
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple = ()
    owner: str = ""

    def range_text(self) -> str:
        """The allowed range as text (``in (0, 1000]``), empty without bounds."""
        if self.lo is None and self.hi is None:
            return ""
        left = "(" if self.lo_open else "["
        return f" in {left}{'-inf' if self.lo is None else f'{self.lo:g}'}, {'inf' if self.hi is None else f'{self.hi:g}'}]"

    def check(self, value: Any, where: str) -> Any:
        """``value`` if it fits (a table for a dataclass becomes an instance); else ValueError."""
        key = f"{where}.{self.name}"
        if not self.kinds:
            return value
        if value is None and type(None) in self.kinds:
            return value
        for kind in self.kinds:
            if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
                return self._number(value, key)
            if kind is int and isinstance(value, int) and not isinstance(value, bool):
                return self._number(value, key)
            if kind is bool and isinstance(value, bool):
                return value
            if kind is str and isinstance(value, str):
                if self.choices and value not in self.choices:
                    raise ValueError(f"{key}: {value!r} not allowed; allowed: {', '.join(map(repr, self.choices))}")
                return value
            if kind in (dict, Mapping) and isinstance(value, Mapping):
                return value
            if is_dataclass(kind):
                if isinstance(value, kind):
                    return value
                if isinstance(value, Mapping):
                    return dataclass_from_mapping(kind, value, key)
        raise ValueError(f"{key}: expected {self.type_text()}{self.range_text()}, got {value!r}")

    def _number(self, value, key: str):
        v = as_float(value)
        if not math.isfinite(v):
            raise ValueError(f"{key}: must be finite, got {short_repr(value)}")
        if (self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo))) or (
                self.hi is not None and v > self.hi):
            raise ValueError(f"{key}: {short_repr(value)} out of range{self.range_text()}")
        return value

    def type_text(self) -> str:
        """The accepted types in words (``a number``, ``an integer``, ``true or false``...)."""
        words = {float: "a number", int: "an integer", bool: "true or false", str: "a string",
                 dict: "a table", Mapping: "a table", type(None): "nothing"}
        names = [words.get(k, f"a table of {getattr(k, '__name__', k)} fields") for k in self.kinds
                 if k is not type(None)]
        return " or ".join(names)


def _kinds(hint) -> tuple:
    """Accepted runtime types of a type hint (empty: unchecked)."""
    if hint is inspect.Parameter.empty or hint is Any:
        return ()
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        out: tuple = ()
        for arg in typing.get_args(hint):
            sub = _kinds(arg)
            if not sub:
                return ()
            out += sub
        return out
    if origin is typing.Literal:
        return (str,)
    if origin is not None:
        hint = origin
    if hint is float:
        return (float,)  # int accepted by Param.check
    if hint in (int, bool, str, type(None)) or is_dataclass(hint):
        return (hint,)
    if isinstance(hint, type) and issubclass(hint, Mapping) or hint is dict:
        return (dict,)
    return ()


@functools.lru_cache(maxsize=None)
def _field_params(cls) -> tuple[list[str], tuple]:
    """(init field names, ((field, Param), ...)) of dataclass ``cls``: its type hints resolved once
    (``typing.get_type_hints`` costs more than the checks themselves; campaigns build thousands).

    A dataclass may give the documented range of its numbers as a class attribute
    ``PARAM_RANGES`` mapping a field name to ``(lo, hi)`` or ``(lo, hi, "open")`` (lower end
    excluded), as :meth:`ParamSchema.from_callables` takes them."""
    hints = typing.get_type_hints(cls)
    ranges = dict(getattr(cls, "PARAM_RANGES", {}))
    names = {f.name for f in fields(cls)}
    if set(ranges) - names:   # a range for a name the class has not is a typo in the class
        raise TypeError(f"{cls.__name__}.PARAM_RANGES: unknown field(s) {sorted(set(ranges) - names)}")
    out = []
    for f in fields(cls):
        rng = ranges.get(f.name, (None, None))
        out.append((f, Param(f.name, _kinds(hints.get(f.name, Any)), lo=rng[0], hi=rng[1],
                             lo_open=len(rng) > 2 and rng[2] == "open", owner=cls.__name__)))
    return [f.name for f in fields(cls) if f.init], tuple(out)


def dataclass_from_mapping(cls, table: Mapping, where: str):
    """An instance of dataclass ``cls`` from a table of its fields, each checked by its hint."""
    allowed, checks = _field_params(cls)
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {allowed}")
    values = {}
    for f, param in checks:
        if f.name not in table:
            if f.init and f.default is MISSING and f.default_factory is MISSING:
                raise ValueError(f"{where}.{f.name}: missing")
            continue
        values[f.name] = param.check(table[f.name], where)
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def checked_fields(base, table: Mapping, where: str, *, refused: Mapping[str, str] | None = None) -> dict:
    """The fields of ``table`` to replace in dataclass instance ``base``, each checked by its hint
    and range (``PARAM_RANGES``); ValueError naming ``where.FIELD``.

    A table for a field whose value in ``base`` is itself a dataclass replaces fields of that
    value (checked the same way, recursively), so ``{"hull": {"length_m": 3.0}}`` keeps the other
    particulars of ``base.hull``. ``refused`` maps a field that may not be given here to the
    reason (named in the message). Nothing is constructed: the caller builds the instance.
    """
    if not isinstance(table, Mapping):
        raise ValueError(f"{where}: expected a table of {type(base).__name__} fields, got {short_repr(table)}")
    allowed, checks = _field_params(type(base))
    by_name = {f.name: param for f, param in checks}
    out = {}
    for key, value in table.items():
        if refused and key in refused:
            raise ValueError(f"{where}.{key}: {refused[key]}")
        if key not in allowed:
            raise ValueError(f"{where}.{key}: not a field of {type(base).__name__}; allowed: {sorted(allowed)}")
        current = getattr(base, key)
        if isinstance(value, Mapping) and is_dataclass(current) and not isinstance(current, type):
            out[key] = replace_checked(current, value, f"{where}.{key}")
        else:
            value = by_name[key].check(value, where)
            out[key] = tuple(value) if isinstance(value, list) else value   # TOML arrays: tuples
    return out


def replace_checked(base, table: Mapping, where: str):
    """``dataclasses.replace(base, **table)`` after :func:`checked_fields`; the instance's own
    checks (``__post_init__``) are ValueErrors naming ``where``."""
    values = checked_fields(base, table, where)
    try:
        return replace(base, **values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


class ParamSchema:
    """Keyword parameters a controller factory accepts (see the module docstring).

    Parameters
    ----------
    params : Mapping[str, Param]
        The parameters by name.
    """

    def __init__(self, params: Mapping[str, Param]):
        self.params = dict(params)

    @classmethod
    def from_callables(cls, *targets: Callable, exclude=(), ranges: Mapping | None = None,
                       choices: Mapping | None = None) -> "ParamSchema":
        """Schema of the keyword parameters of ``targets`` (classes or functions), in order.

        ``ranges`` maps a name to ``(lo, hi)`` or ``(lo, hi, "open")`` (lower end excluded);
        ``choices`` a name to the allowed strings. A name in two targets is taken from the first.
        """
        ranges, choices = dict(ranges or {}), dict(choices or {})
        out: dict[str, Param] = {}
        for target in targets:
            func = target.__init__ if inspect.isclass(target) else target
            hints = typing.get_type_hints(func)
            for p in inspect.signature(func).parameters.values():
                if p.name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.name in exclude:
                    continue
                if p.name in out:
                    continue
                rng = ranges.pop(p.name, (None, None))
                out[p.name] = Param(p.name, _kinds(hints.get(p.name, p.annotation)),
                                    _NO_DEFAULT if p.default is p.empty else p.default,
                                    lo=rng[0], hi=rng[1], lo_open=len(rng) > 2 and rng[2] == "open",
                                    choices=tuple(choices.pop(p.name, ())), owner=target.__name__)
        if ranges or choices:  # a range for a name no signature has is a typo in the factory
            raise TypeError(f"ranges/choices for unknown parameter(s) {sorted(set(ranges) | set(choices))}")
        return cls(out)

    def names(self) -> tuple[str, ...]:
        """Parameter names in signature order."""
        return tuple(self.params)

    def defaults(self) -> dict:
        """The defaults (required parameters left out)."""
        return {n: p.default for n, p in self.params.items() if p.default is not _NO_DEFAULT}

    def check(self, values: Mapping[str, Any], where: str) -> dict:
        """Validated copy of ``values`` (see the module docstring); ValueError naming the field."""
        if not isinstance(values, Mapping):
            raise ValueError(f"{where}: expected a table of parameters, got {values!r}")
        unknown = sorted(k for k in values if k not in self.params)
        if unknown:
            raise ValueError(f"{where}: unknown controller parameter(s) {unknown}; allowed: {sorted(self.params)}")
        return {k: self.params[k].check(v, where) for k, v in values.items()}

    def split(self, values: Mapping[str, Any], target: Callable) -> dict:
        """The entries of ``values`` that belong to ``target`` (its signature's names)."""
        owner = target.__name__
        return {k: v for k, v in values.items() if self.params[k].owner == owner}

    def describe(self) -> list[dict]:
        """One row a parameter: name, type, default, range, owner (for listings and docs)."""
        return [{"name": p.name, "type": p.type_text(), "default": None if p.default is _NO_DEFAULT else p.default,
                 "range": p.range_text().strip(), "choices": list(p.choices), "owner": p.owner}
                for p in self.params.values()]
