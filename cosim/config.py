"""Typed, strict settings built from TOML tables.

Every component (solver, transfer operator, coupling scheme, output) declares its settings as one
frozen dataclass whose fields carry their defaults, units and limits (:func:`param`). The builder
:func:`build_settings` turns a TOML table into that dataclass and rejects unknown keys (with a
"did you mean" hint), wrong types and values outside the declared limits. Defaults live in the
dataclass and nowhere else.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import difflib
import functools
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from .errors import SettingsError

_MISSING = dataclasses.MISSING

INT_MIN, INT_MAX = -(2**63), 2**63 - 1
"""Range of an integer setting: compiled kernels take integers as int64."""

_BASE_DIRECTORY: contextvars.ContextVar[Path | None] = contextvars.ContextVar(
    "cosim_settings_base_directory", default=None)


@contextlib.contextmanager
def paths_relative_to(directory: str | Path) -> typing.Iterator[None]:
    """Within this block, :func:`resolve_path` takes relative paths from ``directory``
    (:func:`cosim.case.load_case` sets the case file's directory while it builds the
    settings)."""
    token = _BASE_DIRECTORY.set(Path(directory))
    try:
        yield
    finally:
        _BASE_DIRECTORY.reset(token)


def resolve_path(path: str | Path) -> Path:
    """A file named in settings as an absolute path: a relative path from the directory of
    the case file being loaded, or from the current directory for settings built in
    Python."""
    p = Path(path).expanduser()
    if not p.is_absolute():
        p = (_BASE_DIRECTORY.get() or Path.cwd()) / p
    return p.absolute()


def param(
    default: Any = _MISSING,
    *,
    doc: str = "",
    unit: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    min_len: int | None = None,
) -> Any:
    """A settings field with its default, documentation, SI unit and limits.

    Lists and tuples as defaults are stored as tuples (settings are frozen).
    """
    meta = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le, "min_len": min_len}
    if default is _MISSING:
        return dataclasses.field(metadata=meta)
    if isinstance(default, list):
        default = tuple(default)
    if isinstance(default, dict):
        frozen = dict(default)
        return dataclasses.field(default_factory=lambda: dict(frozen), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def suggest(word: str, choices: typing.Iterable[str]) -> str | None:
    """The closest of ``choices`` to a misspelt ``word``, or None."""
    found = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return found[0] if found else None


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (types.UnionType, typing.Union):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if origin in (tuple, list):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        return f"a list of {_type_name(args[0])}" if args else "a list"
    if origin is dict:
        return "a table"
    if dataclasses.is_dataclass(tp):
        return "a table"
    if tp is type(None):
        return "nothing"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _convert(value: Any, tp: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    if tp is Any:
        return value
    if origin is Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            hint = (
                suggest(str(value), [str(a) for a in allowed]) if isinstance(value, str) else None
            )
            raise SettingsError(
                f"{value!r} is not allowed; allowed: {', '.join(repr(a) for a in allowed)}",
                key=key,
                hint=hint,
            )
        return value
    if origin in (types.UnionType, typing.Union):
        errors = []
        for arg in typing.get_args(tp):
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, key)
            except SettingsError as exc:
                errors.append(exc)
        raise SettingsError(f"expected {_type_name(tp)}, got {value!r}", key=key)
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise SettingsError(f"expected {_type_name(tp)}, got {value!r}", key=key)
        args = typing.get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise SettingsError(
                    f"expected a list of {len(args)} values, got {len(value)}", key=key
                )
            return tuple(
                _convert(v, a, f"{key}[{i}]")
                for i, (v, a) in enumerate(zip(value, args, strict=True))
            )
        item = args[0] if args else Any
        return tuple(_convert(v, item, f"{key}[{i}]") for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise SettingsError(f"expected a table, got {value!r}", key=key)
        _, vt = typing.get_args(tp) or (str, Any)
        return {str(k): _convert(v, vt, f"{key}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise SettingsError(f"expected a table, got {value!r}", key=key)
        return build_settings(tp, value, key)
    if tp is bool:
        if not isinstance(value, bool):
            raise SettingsError(f"expected true or false, got {value!r}", key=key)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SettingsError(f"expected an integer, got {value!r}", key=key)
        if not INT_MIN <= value <= INT_MAX:
            raise SettingsError(f"{value} is out of range: an integer setting lies in "
                                f"[-2**63, 2**63 - 1]", key=key)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SettingsError(f"expected a number, got {value!r}", key=key)
        value = float(value)
        if not math.isfinite(value):
            raise SettingsError(f"expected a finite number, got {value!r}", key=key)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SettingsError(f"expected a string, got {value!r}", key=key)
        return value
    raise TypeError(f"settings type {tp!r} of '{key}' is not supported")


def _check_limits(value: Any, meta: Mapping[str, Any], key: str) -> None:
    if meta.get("min_len") is not None and len(value) < meta["min_len"]:
        raise SettingsError(f"needs at least {meta['min_len']} entries, got {len(value)}", key=key)
    values = value if isinstance(value, tuple) else (value,)
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    for v in values:
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            continue
        if meta.get("gt") is not None and not v > meta["gt"]:
            raise SettingsError(f"must be > {meta['gt']}{unit}, got {v}", key=key)
        if meta.get("ge") is not None and not v >= meta["ge"]:
            raise SettingsError(f"must be >= {meta['ge']}{unit}, got {v}", key=key)
        if meta.get("lt") is not None and not v < meta["lt"]:
            raise SettingsError(f"must be < {meta['lt']}{unit}, got {v}", key=key)
        if meta.get("le") is not None and not v <= meta["le"]:
            raise SettingsError(f"must be <= {meta['le']}{unit}, got {v}", key=key)


def build_settings(cls: type, table: Mapping[str, Any] | None, prefix: str = "") -> Any:
    """Build the frozen settings dataclass ``cls`` from a TOML table.

    Raises :class:`SettingsError` naming the dotted key (``prefix.key``) for an unknown key
    (with a suggestion), a missing required key, a wrong type or a value outside its limits.
    A ``check()`` method on the dataclass, if present, is called last for cross-field rules; it
    raises SettingsError with a key relative to the table.
    """
    table = dict(table or {})
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    dotted = lambda k: f"{prefix}.{k}" if prefix else k
    for key in table:
        if key not in fields:
            raise SettingsError(
                f"unknown key; allowed here: {', '.join(sorted(fields)) or 'none'}",
                key=dotted(key),
                hint=suggest(key, fields),
            )
    values = {}
    for name, f in fields.items():
        if name in table:
            value = _convert(table[name], hints[name], dotted(name))
            _check_limits(value, f.metadata, dotted(name))
            values[name] = value
        elif f.default is _MISSING and f.default_factory is _MISSING:
            raise SettingsError(
                f"required key is missing ({_type_name(hints[name])})", key=dotted(name)
            )
    try:
        obj = cls(**values)   # a settings_class checks itself here (limits, then check())
        if not getattr(cls, "__checks_itself__", False):
            check = getattr(obj, "check", None)
            if callable(check):
                check()
    except SettingsError as exc:
        raise (exc.with_prefix(prefix) if prefix else exc) from None
    return obj


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def validate_settings(obj: Any) -> None:
    """Check a settings dataclass built in Python as :func:`build_settings` checks a TOML
    table: every field's type (lists become tuples, integers floats where a number is
    declared), its declared limits, then the class's own ``check()``. A field left at its
    declared default is taken as it is (``inf`` may be a default that a case cannot write).
    Raises :class:`SettingsError` naming the field."""
    hints = _hints(type(obj))
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        if f.default is not _MISSING and value is f.default:
            continue
        converted = _convert(value, hints[f.name], f.name)
        _check_limits(converted, f.metadata, f.name)
        if converted is not value:
            object.__setattr__(obj, f.name, converted)
    check = getattr(obj, "check", None)
    if callable(check):
        check()


def settings_class(cls: type) -> type:
    """Declare a settings class: a frozen dataclass that checks itself when it is built.

    ``MPSSettings(dp=-1)`` raises the same :class:`SettingsError` (naming ``dp``) as
    ``dp = -1`` in a case file, so settings composed in Python are as strict as a case.
    A ``__post_init__`` of the class's own runs first.
    """
    own = cls.__dict__.get("__post_init__")

    def __post_init__(self: Any) -> None:
        if own is not None:
            own(self)
        validate_settings(self)

    cls.__post_init__ = __post_init__
    cls.__checks_itself__ = True
    return dataclasses.dataclass(frozen=True)(cls)


def settings_to_dict(obj: Any) -> dict[str, Any]:
    """The fully resolved settings as plain TOML-able data (defaults included)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = _plain(v)
    return out


def _plain(v: Any) -> Any:
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return settings_to_dict(v)
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; unreadable files and syntax errors become SettingsError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SettingsError("file not found", source=str(path)) from None
    except IsADirectoryError:
        raise SettingsError("is a directory, not a case file", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"cannot read the file ({exc})", source=str(path)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SettingsError(f"TOML syntax error: {exc}", source=str(path)) from None


def dump_toml(data: Mapping[str, Any]) -> str:
    """Write plain data (tables, arrays, numbers, strings, booleans) as TOML text."""
    lines: list[str] = []

    def scalar(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(scalar(x) for x in v) + "]"
        if isinstance(v, Mapping):
            return "{ " + ", ".join(f"{_key(k)} = {scalar(x)}" for k, x in v.items()) + " }"
        if v is None:
            return '""'
        raise TypeError(f"cannot write {v!r} as TOML")

    def table(d: Mapping[str, Any], path: list[str]) -> None:
        simple = {
            k: v
            for k, v in d.items()
            if not isinstance(v, Mapping)
            and not (isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v))
        }
        for k, v in simple.items():
            lines.append(f"{_key(k)} = {scalar(v)}")
        for k, v in d.items():
            if isinstance(v, Mapping):
                lines.append("")
                lines.append("[" + ".".join(_key(p) for p in [*path, k]) + "]")
                table(v, [*path, k])
            elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
                for item in v:
                    lines.append("")
                    lines.append("[[" + ".".join(_key(p) for p in [*path, k]) + "]]")
                    table(item, [*path, k])

    table(data, [])
    return "\n".join(lines).strip() + "\n"


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else f'"{k}"'
