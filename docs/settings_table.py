"""Print a solver's settings as a Markdown table, from the settings dataclasses' own docs.

Usage (from the repository root)::

    python docs/settings_table.py mps                      # print the table (or bem, fnbem)
    python docs/settings_table.py mps --update solvers/mps/README.md

Every row is one key of the case file (nested settings as ``section.key``) with its default,
SI unit and the one-line ``doc=`` given to ``cosim.config.param``. The solver READMEs paste
this output under "Settings", between the lines ``<!-- settings-table:start -->`` and
``<!-- settings-table:end -->``; ``--update FILE`` rewrites what lies between them. Rerun it
after changing a setting.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SETTINGS = {
    "mps": ("solvers.mps", "Settings"),
    "bem": ("solvers.bem", "BEMSettings"),
    "fnbem": ("solvers.fnbem", "Settings"),
}


def _nested(tp: typing.Any) -> type | None:
    """The settings dataclass a field holds (directly or as ``X | None``), or None."""
    if dataclasses.is_dataclass(tp):
        return tp
    for arg in typing.get_args(tp):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _default(field: dataclasses.Field) -> str:
    if field.default is not dataclasses.MISSING:
        value = field.default
    elif field.default_factory is not dataclasses.MISSING:
        value = field.default_factory()
    else:
        return "required"
    if dataclasses.is_dataclass(value):
        return "(section)"
    if isinstance(value, tuple):
        value = list(value)
    text = repr(value)
    return text if len(text) <= 30 else text[:27] + "..."


def rows(cls: type, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(key, default, unit, doc) for every field of ``cls``, nested sections flattened."""
    hints = typing.get_type_hints(cls)
    out = []
    for field in dataclasses.fields(cls):
        key = prefix + field.name
        sub = _nested(hints.get(field.name))
        doc = " ".join(str(field.metadata.get("doc", "")).split())
        if sub is not None:
            if doc:
                out.append((key, "(section)", "", doc))
            out.extend(rows(sub, key + "."))
            continue
        out.append((key, _default(field), field.metadata.get("unit", ""), doc))
    return out


def table(cls: type) -> str:
    """The Markdown table of ``cls``'s settings."""
    lines = ["| key | default | unit | meaning |", "|---|---|---|---|"]
    for key, default, unit, doc in rows(cls):
        cell = doc.replace("|", "\\|")
        lines.append(f"| `{key}` | `{default}` | {unit} | {cell} |")
    return "\n".join(lines)


START = "<!-- settings-table:start -->"
END = "<!-- settings-table:end -->"


def update(path: Path, text: str) -> None:
    """Replace what lies between the START and END marker lines of ``path`` by ``text``."""
    lines = path.read_text().splitlines()
    if lines.count(START) != 1 or lines.count(END) != 1:
        raise SystemExit(f"{path}: needs one line {START} and one line {END}")
    i, j = lines.index(START), lines.index(END)
    path.write_text("\n".join([*lines[: i + 1], text, *lines[j:]]) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("solver", choices=sorted(SETTINGS))
    parser.add_argument("--update", type=Path, metavar="FILE", help="rewrite FILE's table")
    args = parser.parse_args(argv)
    module, name = SETTINGS[args.solver]
    cls = getattr(__import__(module, fromlist=[name]), name)
    if args.update:
        update(args.update, table(cls))
    else:
        print(table(cls))
    return 0


if __name__ == "__main__":
    sys.exit(main())
