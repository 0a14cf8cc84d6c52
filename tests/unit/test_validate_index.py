"""The validation index: every registered check points at a script and a figure function
that exist, and the report page carries per check what it promises."""

import importlib
import importlib.util
from pathlib import Path

import pytest

from cosim.validate import (
    CHECKS,
    VALIDATIONS,
    Check,
    Outcome,
    load_rows,
    main,
    run_checks,
    save_rows,
    write_report,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", sorted(VALIDATIONS))
def test_validation_target_exists(name):
    c = VALIDATIONS[name]
    assert c.script[0] == "-m", c.script
    assert importlib.util.find_spec(c.script[1]) is not None, c.script
    if c.script[1] == "pytest":
        assert (ROOT / c.script[-1]).exists()
    module, function = c.figure.split(":")
    assert callable(getattr(importlib.import_module(module), function)), c.figure
    assert c.section in (ROOT / "docs" / "validation.md").read_text().lower().replace(
        " ", "-").replace("(", "").replace(")", ""), c.section


def test_names_are_unique():
    assert len(VALIDATIONS) == len(CHECKS)


def test_unknown_validation_is_a_usage_error(capsys):
    assert main(["bemm"]) == 2
    assert "did you mean 'bem'" in capsys.readouterr().err
    assert main(["--report", "--only", "bemm"]) == 2
    assert "did you mean 'bem'" in capsys.readouterr().err


def passing(quick, plots):
    (plots / "p.png").write_bytes(b"png")
    return Outcome({"error": "0.5 %" if quick else "0.2 %"}, True, plots / "p.png", "coarse")


def failing(quick, plots):
    import numpy as np

    # figure functions compare numpy figures: the verdict and the values come as numpy types
    return Outcome({"mean |dZ|": "7 %", "n": np.int64(3)}, np.float64(0.07) < 0.05)


def broken(quick, plots):
    raise ValueError("no such run")


def _check(name, function, quick=True):
    return Check(name, f"what {name}", f"reference {name}", f"tolerance {name}",
                 f"python -m x.{name}", ("-m", "x"), f"{__name__}:{function}", quick, "mps")


def test_report_has_per_check_reference_figure_tolerance_result_and_command(tmp_path):
    checks = (_check("a", "passing"), _check("b", "failing"), _check("c", "broken"),
              _check("d", "passing", quick=False))
    store = tmp_path / "report"
    rows = run_checks(checks, True, store / "quick", log=lambda s: None, commit="abc1234",
                      date="2026-01-01 00:00 UTC")
    save_rows(rows, store)
    page = tmp_path / "report.md"
    write_report(load_rows(store, checks), page)
    text = page.read_text()
    assert "| [a](#a) | pass | quick | abc1234 | 2026-01-01 00:00 UTC |" in text
    assert "1 pass, 1 fail, 1 errors" in text and "1 not run; 0 of 3" in text
    for name in "abcd":
        assert f"## {name}" in text and f"- Reference: reference {name}" in text
        assert f"- Tolerance: tolerance {name}" in text and f"`python -m x.{name}`" in text
    assert "| error | 0.5 % |" in text            # the quick version ran, not the full one
    assert "**FAIL** (quick version" in text and "ValueError: no such run" in text
    assert "| mean \\|dZ\\| | 7 % |" in text       # a '|' in a figure does not end its cell
    assert "![a](report/quick/p.png)" in text
    assert "- Result: **not run (no quick version)**" in text


def test_full_report_runs_the_checks_without_a_quick_version(tmp_path):
    rows = run_checks((_check("d", "passing", quick=False),), False, tmp_path,
                      log=lambda s: None)
    assert rows[0].outcome.figures == {"error": "0.2 %"}


def test_the_page_keeps_every_stored_result_and_prefers_the_full_version(tmp_path):
    """A long check run on its own (--only) joins the results stored before; a check's full
    result wins over its quick one, each shown with its own commit and date."""
    a, d = _check("a", "passing"), _check("d", "passing", quick=False)
    store = tmp_path / "report"
    save_rows(run_checks((a, d), True, store / "quick", log=lambda s: None, commit="q1",
                         date="2026-01-01 00:00 UTC"), store)
    first = load_rows(store, (a, d))
    assert [(r.mode, r.skipped) for r in first] == [("quick", False), ("", True)]
    save_rows(run_checks((d,), False, store / "full", log=lambda s: None, commit="f2",
                         date="2026-01-02 00:00 UTC"), store)
    rows = load_rows(store, (a, d))
    assert [(r.mode, r.commit) for r in rows] == [("quick", "q1"), ("full", "f2")]
    assert rows[1].outcome.figures == {"error": "0.2 %"} and rows[1].outcome.passed is True
    save_rows(run_checks((a,), False, store / "full", log=lambda s: None, commit="f3"), store)
    assert load_rows(store, (a,))[0].commit == "f3"
    page = tmp_path / "report.md"
    write_report(load_rows(store, (a, d)), page)
    text = page.read_text()
    assert "2 pass" in text and "2 of 2 results from the full version" in text
    assert "| [d](#d) | pass | full | f2 | 2026-01-02 00:00 UTC |" in text


def test_the_index_loads_neither_numba_nor_the_scripts():
    import subprocess
    import sys

    code = ("import sys, cosim.validate; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numba', 'cosim_validation', 'solvers')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout
