"""Python values as the TOML the command line reads.

A spec given as a dict becomes the text of a spec file, and every entry of
``set`` becomes the ``PATH=VALUE`` of a ``--set`` flag, with the value
written as TOML, exactly as one would type it: floats as ``repr`` writes
them (the shortest text that reads back as the same float, so nothing is
rounded), booleans as ``true``/``false``, strings quoted, lists as
``[...]`` and dicts as inline tables ``{...}``.

Written here rather than with a TOML library: Python's standard library
reads TOML but does not write it, and the little that is needed (values
on one line, top-level tables) is easier to keep exactly as the command
line parses it than a dependency's choices of layout.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence

__all__ = ["assignments", "document", "value"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+\Z")

_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def string(text: str) -> str:
    """A TOML basic string: quoted, with quotes, backslashes and control
    characters escaped."""
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def key(name: object, where: str) -> str:
    """A TOML key: bare when it can be, else quoted (a dotted path is one
    key, so it is quoted)."""
    if not isinstance(name, str):
        raise TypeError(f"{where}: a key must be a string, not {type(name).__name__} {name!r}")
    return name if _BARE_KEY.match(name) else string(name)


def _float(x: float) -> str:
    # float.__repr__: a subclass's repr (numpy.float64's) adds its own name.
    return "nan" if math.isnan(x) else float.__repr__(float(x))


def value(v: object, where: str) -> str:
    """`v` as a TOML value on one line; `where` names it in errors."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return int.__repr__(int(v))
    if isinstance(v, float):
        return _float(v)
    if isinstance(v, str):
        return string(v)
    if isinstance(v, os.PathLike):
        path = os.fspath(v)
        if isinstance(path, str):
            return string(path)
    if isinstance(v, Mapping):
        items = (f"{key(k, where)} = {value(x, f'{where}[{k!r}]')}" for k, x in v.items())
        return "{" + ", ".join(items) + "}"
    if isinstance(v, Sequence) and not isinstance(v, (str, bytes, bytearray)):
        return "[" + ", ".join(value(x, f"{where}[{i}]") for i, x in enumerate(v)) + "]"
    if type(v).__module__ == "numpy" and hasattr(v, "tolist"):
        # A numpy scalar or array: as the Python number or list it holds.
        return value(v.tolist(), where)
    raise TypeError(
        f"{where}: {type(v).__name__} {v!r} has no TOML form; give a bool, int, float, str, or a list or dict of them"
    )


def assignments(settings: Mapping[str, object] | None) -> list[str]:
    """The ``--set PATH=VALUE`` texts of a ``set`` dict, in its order."""
    if settings is None:
        return []
    if not isinstance(settings, Mapping):
        raise TypeError(f"set: a dict of dotted paths to values, not {type(settings).__name__}")
    out = []
    for path, v in settings.items():
        if not isinstance(path, str):
            raise TypeError(f"set: a key must be a dotted path (a string), not {type(path).__name__} {path!r}")
        out.append(f"{path}={value(v, f'set[{path!r}]')}")
    return out


def _is_table_array(v: object) -> bool:
    return (
        isinstance(v, Sequence)
        and not isinstance(v, (str, bytes, bytearray))
        and len(v) > 0
        and all(isinstance(t, Mapping) for t in v)
    )


def document(spec: Mapping[str, object]) -> str:
    """A spec dict as the text of a spec file: its plain entries first, then
    each dict entry as a ``[table]`` and each list of dicts (``zip``) as
    ``[[tables]]``; values nested deeper are inline tables."""
    head: list[str] = []
    tables: list[str] = []

    def entries(table: Mapping[str, object], where: str) -> None:
        for k, v in table.items():
            tables.append(f"{key(k, where)} = {value(v, f'{where}[{k!r}]')}")

    for k, v in spec.items():
        where = f"spec[{k!r}]"
        if isinstance(v, Mapping):
            tables.extend(["", f"[{key(k, 'spec')}]"])
            entries(v, where)
        elif _is_table_array(v):
            assert isinstance(v, Sequence)
            for i, t in enumerate(v):
                assert isinstance(t, Mapping)
                tables.extend(["", f"[[{key(k, 'spec')}]]"])
                entries(t, f"{where}[{i}]")
        else:
            head.append(f"{key(k, 'spec')} = {value(v, where)}")
    return "\n".join(head + tables) + "\n"
