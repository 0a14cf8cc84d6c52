"""docs/settings_table.py: the settings tables of the solver READMEs come from the settings'
own docs, and the READMEs hold the current tables."""

import dataclasses
import importlib.util
from pathlib import Path

import pytest

from cosim.config import param

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("settings_table", ROOT / "docs/settings_table.py")
settings_table = importlib.util.module_from_spec(spec)
spec.loader.exec_module(settings_table)


@dataclasses.dataclass(frozen=True)
class _Inner:
    depth: float = param(0.5, doc="water depth", unit="m")


@dataclasses.dataclass(frozen=True)
class _Outer:
    dp: float = param(0.01, doc="particle | spacing", unit="m")
    mode: str = param("a", doc="one\n   line")
    inner: _Inner = param(_Inner(), doc="a section")


def test_table_has_one_row_per_key_with_default_unit_and_doc():
    rows = settings_table.table(_Outer).splitlines()
    assert rows[0] == "| key | default | unit | meaning |"
    assert rows[2:] == [
        "| `dp` | `0.01` | m | particle \\| spacing |",
        "| `mode` | `'a'` |  | one line |",
        "| `inner` | `(section)` |  | a section |",
        "| `inner.depth` | `0.5` | m | water depth |",
    ]


@pytest.mark.parametrize("solver", sorted(settings_table.SETTINGS))
def test_solver_readme_holds_the_current_table(solver):
    module, name = settings_table.SETTINGS[solver]
    cls = getattr(__import__(module, fromlist=[name]), name)
    text = (ROOT / "solvers" / solver / "README.md").read_text()
    start, end = text.index(settings_table.START), text.index(settings_table.END)
    assert text[start + len(settings_table.START):end].strip() == settings_table.table(cls), (
        f"run: python docs/settings_table.py {solver} --update solvers/{solver}/README.md")


def test_update_rewrites_only_between_the_markers(tmp_path):
    f = tmp_path / "README.md"
    f.write_text(f"# A\n\n{settings_table.START}\nold\n{settings_table.END}\n\ntail\n")
    settings_table.update(f, "| new |")
    assert f.read_text() == (f"# A\n\n{settings_table.START}\n| new |\n{settings_table.END}\n"
                             "\ntail\n")
