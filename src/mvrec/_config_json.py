"""Config dataclasses read back from JSON: the one reader behind every ``Config.from_json``.

Each pipeline's config writes itself with ``to_json`` (nested configs as JSON objects, tuples as
lists).  :func:`config_from_json` is the inverse for any such frozen dataclass: it walks the
class's fields and their type hints, so a nested config, a ``tuple[str, ...]``, a fixed-length
``tuple[float, float, float]``, a tuple of dataclasses or a mapping of name to pair is rebuilt
from its JSON form, and the config's own ``__post_init__`` then checks the values.

What it adds to ``cls(**json.loads(text))``, each with a :class:`~mvrec.errors.ConfigError`
that names the key and where it is (``FeatIntConfig.recognition.icp``):

* a field left out keeps its default, so a file may hold only what it changes;
* a key that names no field is refused with the known ones (a typo is not dropped);
* a key given twice in one object is refused (:func:`mvrec._checks.json_object`);
* a number written as text (``"0.1"``) is refused as such;
* a list of the wrong length for a fixed-length tuple is refused.

Written by hand: the standard library's ``dataclasses`` has no inverse of ``asdict``, and the
maintained libraries that have one (pydantic, cattrs, dacite) would be a dependency for forty
lines.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from mvrec._checks import json_object
from mvrec.errors import ConfigError, InputError

__all__ = ["config_from_dict", "config_from_json"]

C = TypeVar("C")


def config_from_json(cls: type[C], text: str) -> C:
    """The ``cls`` config that ``to_json`` wrote as ``text`` (or any part of it).

    Raises
    ------
    ConfigError
        Invalid JSON, a key given twice, a key that names no field, a nested config that is not
        an object, a value of the wrong form, or one the config's own checks refuse; the message
        starts with ``<cls>.from_json`` and names the key.
    """
    name = cls.__name__
    try:
        d = json.loads(text, object_pairs_hook=json_object)
    except (TypeError, json.JSONDecodeError) as exc:
        raise ConfigError(
            f"{name}.from_json takes the JSON text of to_json; got invalid JSON ({exc})"
        ) from None
    except InputError as exc:  # a key given twice
        raise ConfigError(f"{name}.from_json: {exc.detail}") from None
    try:
        return config_from_dict(cls, d, name)
    except ConfigError:
        raise
    except InputError as exc:  # a value the configs' own number checks refuse
        raise ConfigError(f"{name}.from_json: {exc}") from None


def config_from_dict(cls: type[C], d: object, where: str) -> C:
    """``cls`` from the plain data ``d`` (a JSON object); ``where`` names it in errors."""
    if not isinstance(d, dict):
        raise ConfigError(f"{where} must be a JSON object of its fields; got {type(d).__name__} {d!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    extra = sorted(set(d) - set(fields))
    if extra:
        raise ConfigError(f"unknown {where} keys {extra}; known: {sorted(fields)}")
    missing = sorted(
        n
        for n, f in fields.items()
        if n not in d and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )
    if missing:
        raise ConfigError(f"{where} needs the keys {missing} (they have no default)")
    hints = typing.get_type_hints(cls)
    kw = {n: _value(hints[n], v, f"{where}.{n}") for n, v in d.items()}
    try:
        return cls(**kw)
    except TypeError as exc:  # a field the constructor does not take (init=False)
        raise ConfigError(f"{where}: {exc}") from None


def _value(hint: Any, value: Any, where: str) -> Any:
    """``value`` of JSON rebuilt as the type ``hint`` says (nested configs, tuples, mappings)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        return _value(rest[0], value, where) if len(rest) == 1 else value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return config_from_dict(hint, value, where)
    if origin is tuple and isinstance(value, list):
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if args and len(value) != len(args):
            want = ", ".join(getattr(a, "__name__", str(a)) for a in args)
            raise ConfigError(f"{where} must be a list of {len(args)} values ({want}); got {value!r}")
        return tuple(_value(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=False)))
    if origin in (dict, Mapping) and isinstance(value, dict) and len(args) == 2:
        return {k: _value(args[1], v, f"{where}[{k!r}]") for k, v in value.items()}
    if hint in (int, float) and isinstance(value, str):
        raise ConfigError(f"{where} must be a number; got the text {value!r}: write it without quotes")
    return value
