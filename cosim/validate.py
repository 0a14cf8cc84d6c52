"""One entry point for every validation: ``python -m cosim.validate [NAME [ARGS...]]``.

Without a name it lists the registered checks. ``NAME [ARGS]`` runs that check's script and
prints its figures (extra arguments go to the script; try ``--help``). ``--report [--quick]
[--only NAME ...] [-o PATH]`` computes the figure of every check, or of the named ones
(``--quick``: the coarse version of those that have one), stores each result beside the page
(``docs/report/quick/NAME.json`` or ``docs/report/full/NAME.json``, with its PNG plot where
one helps), and writes one Markdown page, by default ``docs/report.md``, from every stored
result: per check its latest full result, else its quick one, with the reference, figure,
tolerance, pass or fail, the command, and the commit and date it ran at. So the long checks
can run one at a time (``--report --only floating-box-paper``) and the page still shows all.

The scripts live in the ``cosim_validation`` package and read the case files and reference
data of a source checkout. This module imports neither them nor numba until a check runs.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import json
import os
import subprocess
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Outcome:
    """What a check's figure function returns.

    figures : label -> value as printed (units in the label or the value).
    passed : True / False against the tolerance; None where the check reports a figure
        without a bound (a known limit, a speed).
    plot : a PNG written into the plot directory, or None.
    note : one line beside the figures (resolution run, wall time, ...).
    """

    figures: dict[str, str]
    passed: bool | None
    plot: Path | None = None
    note: str = ""


@dataclass(frozen=True)
class Check:
    """One registered validation.

    name : the NAME of ``python -m cosim.validate NAME``.
    what : one line: what is checked.
    reference : the exact solution, experiment or computation it is checked against.
    tolerance : the bound the figure function applies (the named test's where one exists).
    command : the shell command that prints the full figures, from the repository root.
    script : argv after ``python`` that ``python -m cosim.validate NAME ARGS`` runs.
    figure : ``"module:function"``; ``function(quick: bool, plots: Path) -> Outcome``.
    quick : the figure function has a coarse version (run by ``--report --quick``).
    section : the anchor of the narrative in docs/validation.md.
    """

    name: str
    what: str
    reference: str
    tolerance: str
    command: str
    script: tuple[str, ...]
    figure: str
    quick: bool
    section: str

    def compute(self, quick: bool, plots: Path) -> Outcome:
        module, function = self.figure.split(":")
        fn: Callable[[bool, Path], Outcome] = getattr(importlib.import_module(module), function)
        return fn(quick, plots)


def _m(module: str) -> tuple[str, ...]:
    return ("-m", module)


CHECKS: tuple[Check, ...] = (
    Check("coupling",
          "coupling schemes on a split linear ODE: explicit order, implicit = monolithic step",
          "exact solution expm(A t) x0; the monolithic backward-Euler step",
          "explicit orders in [0.9, 1.1]; implicit within 1e-10; Aitken < half the iterations "
          "of constant relaxation",
          "python -m pytest tests/verification/test_coupling_ode.py -s",
          ("-m", "pytest", "-q", "-s", "tests/verification/test_coupling_ode.py"),
          "cosim_validation.coupling:check", True, "framework"),
    Check("bem", "linear BEM on a rectangle: convergence orders mid-side and at corners",
          "harmonic functions (exact)",
          "side orders in [1.8, 2.3]; linear field exact to 1e-11",
          "python -m solvers.bem.validate", _m("solvers.bem.validate"),
          "cosim_validation.bem:check", True, "linear-bem"),
    Check("bem-lower", "lower region of the channel: precomputed map against the exact DtN map",
          "u_z = k tanh(k (h - d)) cos(kx) of phi = cos(kx)",
          "u_z error in the middle 80 % < 1e-3 of the amplitude at the 1.43 m wave",
          "python -m cosim_validation.bem_lower", _m("cosim_validation.bem_lower"),
          "cosim_validation.bem_lower:check", True, "linear-bem"),
    Check("fnbem", "fully nonlinear BEM tank: sloshing period and drifts, plunger wavelength",
          "linear sloshing frequency; linear dispersion",
          "mode-1 period error < 1e-3 with order > 1.5; volume drift < 2e-5 a L; energy drift "
          "< 1e-4; plunger wavelength within 2 %",
          "python -m solvers.fnbem.validate", _m("solvers.fnbem.validate"),
          "cosim_validation.fnbem:check", True, "fully-nonlinear-bem"),
    Check("mps-hydrostatic", "MPS hydrostatic tank: pressure error, surface, misflagged particles",
          "p = rho g (-z)",
          "pressure RMS <= 2 % of rho g H; mean surface shift <= 0.5 dp; no interior flag "
          "after 0.5 s",
          "python -m cosim_validation.hydrostatic --dp 0.01 [--formulation plain]",
          _m("cosim_validation.hydrostatic"),
          "cosim_validation.hydrostatic:check", True, "hydrostatic-tank"),
    Check("mps-still-water", "MPS still water 1.6 m x 0.3 m: RMS fluid speed against time",
          "rest (u = 0)",
          "none: a known limit (the spurious motion that grows after 4-6 s)",
          "python -m cosim_validation.still_water_bands --t-end 8",
          _m("cosim_validation.still_water_bands"),
          "cosim_validation.still_water_bands:check", True, "hydrostatic-tank"),
    Check("mps-sloshing", "MPS sloshing in a swayed tank: free period",
          "linear theory T1 = 1.708 s", "free period within 2 % of T1",
          "python -m cosim_validation.sloshing --dp 0.02", _m("cosim_validation.sloshing"),
          "cosim_validation.sloshing:check", True, "sloshing"),
    Check("mps-sloshing-violent", "MPS violent shallow-water sloshing under pure sway: bores "
          "at a wave probe, volume, wall pressure",
          "Bouscasse et al. (2013) series 5, the probe 0.05 m from the left wall",
          "over t/T = 8.5-11 at h/dp = 9: bore arrivals within 0.02 T, peaks within 15 %, RMS "
          "difference <= 20 % of the largest measured elevation; interior number density "
          "within 0.5 %; no fluid outside the tank",
          "python -m cosim_validation.sloshing_bouscasse -o slosh_out --across 6 9 15",
          _m("cosim_validation.sloshing_bouscasse"),
          "cosim_validation.sloshing_bouscasse:check", False, "violent-sloshing"),
    Check("two-ranks", "every shipped case file under mpirun -n 2 against one process",
          "the one-process run of the same case file",
          "every dataset equal to the last bit over 3 coupling steps",
          "python -m cosim_validation.two_ranks_all_cases",
          _m("cosim_validation.two_ranks_all_cases"),
          "cosim_validation.two_ranks_all_cases:check", True, "two-ranks"),
    Check("flume-calibration", "fnbem in the NTNU flume driven by the measured flap stroke",
          "Sundsdal et al. (2025) wave-probe records of calibration runs 1061, 1101_1, 1102",
          "first-harmonic amplitude within 5 % and phase within 10 deg at WP1, WP4, WP6",
          "python -m cosim_validation.flume_calibration -o flume_out",
          _m("cosim_validation.flume_calibration"),
          "cosim_validation.flume_calibration:check", True, "ship-section-flume"),
    Check("mps-dambreak", "MPS dam-break surge front",
          "Martin & Moyce (1952), a = 2.25 in; Koshizuka & Oka's (1996) MPS front",
          "within 20 % of the experiment and ahead of it; within 5 % of Koshizuka & Oka at "
          "15 and 20 across",
          "python -m cosim_validation.martin_moyce --across 10 15 20",
          _m("cosim_validation.martin_moyce"),
          "cosim_validation.martin_moyce:check", True, "dam-break-front"),
    Check("mps-buchner", "MPS dam-break wall pressure at P1 (0.16 m) and 0.06 m",
          "De Courcy et al. (2024) delta-SPH at H/dp = 400; Buchner (2002) beside it",
          "plateau and impulse within 10 % at dp 20 mm, 5 % at 10 and 5 mm",
          "python -m cosim_validation.buchner --dp 0.01 --formulation lownoise "
          "--set '{\"wall_slip\": true, \"shifting\": 0.01}'",
          _m("cosim_validation.buchner"),
          "cosim_validation.buchner:check", True, "dam-break-wall-pressure"),
    Check("mps-corner-flow", "MPS layer turned up a wall, g = 0: wall pressure",
          "exact steady potential flow (hodograph)",
          "RMS <= 0.06 (10 across), <= 0.03 (20, 40); force within 6 %; jet core < 2 % flagged",
          "python -m cosim_validation.corner_flow --across 10 20 --set "
          "'{\"wall_slip\": true, \"shifting\": 0.05, \"shifting_scale\": \"displacement\"}'",
          _m("cosim_validation.corner_flow"),
          "cosim_validation.corner_flow:check", True, "layer-turned-up-a-wall-corner-flow"),
    Check("floating-box-still", "floating box at rest (MPS): draft and roll",
          "Archimedes", "draft within 2 %, roll < 0.5 deg (at the Archimedes draft)",
          "python -m cosim_validation.floating_box_still",
          _m("cosim_validation.floating_box_still"),
          "cosim_validation.floating_box_still:check", True, "floating-body"),
    Check("floating-box-decay", "floating box heave and roll free decay: natural periods",
          "convergence between dp 10 and 5 mm", "periods within 5 % of each other",
          "python -m cosim_validation.floating_box_decay --dp 0.01 0.005 --t-end 1.6",
          _m("cosim_validation.floating_box_decay"),
          "cosim_validation.floating_box_decay:check", False, "floating-body"),
    Check("floating-box-paper", "floating box in the hybrid channel's waves (dp 5 mm, 15 s)",
          "the seed paper's set-up; no fluid inside the body",
          "no fluid centre inside; constant fluid count",
          "cosim run cases/floating_box/case_paper.toml -o box5.h5 && "
          "python -m cosim_validation.floating_box_paper box5.h5 --periods 5",
          _m("cosim_validation.floating_box_paper"),
          "cosim_validation.floating_box_paper:check", False, "floating-body"),
    Check("wave-channel", "hybrid wave channel against the fully nonlinear BEM",
          "fully nonlinear BEM over the full depth (cases/fnbem_channel/case.toml)",
          "particle-free hybrid: RMS < 1 % of the wave height; case (b) at dp 5 mm: RMS "
          "< 10 %, wavelength within 2 %",
          "cosim run cases/wave_channel/case_b.toml -o b.h5 --threads 2 && python -m "
          "cosim_validation.wave_channel b.h5 --reference fnb.h5 --smooth 0.05",
          _m("cosim_validation.wave_channel"),
          "cosim_validation.wave_channel:check", True, "hybrid-wave-channel"),
    Check("mps-layer", "the hybrid's MPS layer driven by the exact u_z of a standing wave",
          "linear standing wave (exact)", "head at the row 0.97-1.08 of the exact (6 s)",
          "python -m cosim_validation.mps_layer --t-end 6", _m("cosim_validation.mps_layer"),
          "cosim_validation.mps_layer:check", True, "hybrid-wave-channel"),
    Check("hybrid-ensemble", "coarse hybrid channel over 6 seeds, and the full-depth MPS",
          "fully nonlinear BEM at t = 3 s, x in [0.5, 1.5] m",
          "hybrid mean within 3 points of the full-depth MPS mean",
          "python -m cosim_validation.ensemble --seeds 6 [--full-depth]",
          _m("cosim_validation.ensemble"),
          "cosim_validation.ensemble:check", False, "ensembles"),
    Check("hybrid-speed", "wall time of the hybrid against the MPS over the full depth",
          "the MPS over the full depth, same dp", "none: a speed figure",
          "python -m cosim_validation.hybrid_speed --case cases/wave_channel/case_b.toml "
          "--t-end 2 --threads 2", _m("cosim_validation.hybrid_speed"),
          "cosim_validation.hybrid_speed:check", False, "hybrid-wave-channel"),
)

VALIDATIONS: dict[str, Check] = {c.name: c for c in CHECKS}


# ------------------------------------------------------------------------------ the report
MODES = ("full", "quick")   # the page shows a check's full result where there is one


@dataclass
class Row:
    check: Check
    outcome: Outcome | None
    seconds: float = 0.0
    error: str = ""
    skipped: bool = False
    plots: list[str] = field(default_factory=list)
    mode: str = ""     # "quick" or "full": the version that ran
    commit: str = ""   # the code it ran at, and when
    date: str = ""


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True, check=True)
        # the report's own page and results do not make the code the checks run differ
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":!docs/report.md", ":!docs/report"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")


def run_checks(checks: tuple[Check, ...], quick: bool, plots: Path,
               log: Callable[[str], None] = print, commit: str = "", date: str = "") -> list[Row]:
    """Compute the figure of each check (in ``quick`` mode only those with a coarse
    version). A check that raises is recorded as an error and the others still run. Each
    row carries the mode, ``commit`` and its own start ``date`` (now, if not given)."""
    plots.mkdir(parents=True, exist_ok=True)
    mode = "quick" if quick else "full"
    rows = []
    for c in checks:
        if quick and not c.quick:
            rows.append(Row(c, None, skipped=True))
            log(f"{c.name}: not in --quick")
            continue
        log(f"{c.name}: running ...")
        stamp = dict(mode=mode, commit=commit, date=date or _now())
        t0 = time.perf_counter()
        try:
            out = c.compute(quick, plots)
            rows.append(Row(c, out, time.perf_counter() - t0, **stamp))
        except Exception as exc:   # one broken check must not hide the others' figures
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            rows.append(Row(c, None, time.perf_counter() - t0, error=tb, **stamp))
        r = rows[-1]
        log(f"{c.name}: {_verdict(r)} ({r.seconds:.0f} s)")
    return rows


def save_rows(rows: list[Row], store: Path) -> None:
    """Store each row that ran as ``store/<mode>/<name>.json`` (its plot is already in
    ``store/<mode>/``, the directory its figure function wrote to)."""
    for r in rows:
        if r.skipped:
            continue
        o = r.outcome
        data = {"name": r.check.name, "mode": r.mode, "commit": r.commit, "date": r.date,
                "seconds": round(r.seconds, 1), "error": r.error,
                "outcome": None if o is None else {   # (figure functions hand numpy types)
                    "figures": {str(k): str(v) for k, v in o.figures.items()},
                    "passed": None if o.passed is None else bool(o.passed), "note": str(o.note),
                    "plot": None if o.plot is None else Path(o.plot).name}}
        d = store / r.mode
        d.mkdir(parents=True, exist_ok=True)
        (d / f"{r.check.name}.json").write_text(json.dumps(data, indent=1) + "\n")


def load_rows(store: Path, checks: tuple[Check, ...] = ()) -> list[Row]:
    """One row per check (all registered ones by default): its stored full result, else its
    stored quick one, else a row that says it has not run."""
    rows = []
    for c in checks or CHECKS:
        for mode in MODES:
            f = store / mode / f"{c.name}.json"
            if not f.exists():
                continue
            d = json.loads(f.read_text())
            o = d["outcome"]
            outcome = None if o is None else Outcome(
                o["figures"], o["passed"], None if o["plot"] is None else store / mode / o["plot"],
                o["note"])
            rows.append(Row(c, outcome, d["seconds"], error=d["error"], mode=d["mode"],
                            commit=d["commit"], date=d["date"]))
            break
        else:
            rows.append(Row(c, None, skipped=True))
    return rows


def _verdict(r: Row) -> str:
    if r.skipped:
        return "not run" if r.check.quick else "not run (no quick version)"
    if r.outcome is None:
        return f"ERROR: {r.error}"
    return {True: "pass", False: "FAIL", None: "reported"}[r.outcome.passed]


def _cell(text: str) -> str:
    """Text for a Markdown table cell (a '|' would end the cell)."""
    return str(text).replace("|", "\\|")


def write_report(rows: list[Row], path: Path) -> None:
    """Write the Markdown page of ``rows`` to ``path`` (plots linked relative to it)."""
    n_pass = sum(1 for r in rows if r.outcome is not None and r.outcome.passed is True)
    n_fail = sum(1 for r in rows if r.outcome is not None and r.outcome.passed is False)
    n_err = sum(1 for r in rows if r.outcome is None and not r.skipped)
    n_skip = sum(1 for r in rows if r.skipped)
    n_full = sum(1 for r in rows if not r.skipped and r.mode == "full")
    lines = [
        "# Validation report",
        "",
        "Written by `python -m cosim.validate --report [--quick] [--only NAME ...]` from the "
        "stored result of each check: its latest full version where it has one, else its "
        "quick (coarse) version, each with the commit and date it ran at. The narrative, the "
        "full tables and the papers: [validation.md](validation.md), "
        "[references.md](references.md).",
        "",
        f"{n_pass} pass, {n_fail} fail, {n_err} errors, "
        f"{len(rows) - n_pass - n_fail - n_err - n_skip} reported without a bound, "
        f"{n_skip} not run; {n_full} of {len(rows) - n_skip} results from the full version.",
        "",
        "| check | result | version | commit | date | time |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| [{r.check.name}](#{r.check.name}) | {_cell(_verdict(r))} | "
                     f"{r.mode} | {_cell(r.commit)} | {r.date} | "
                     f"{'' if r.skipped else f'{r.seconds:.0f} s'} |")
    for r in rows:
        c = r.check
        ran = "" if r.skipped else f" ({r.mode} version, {r.seconds:.0f} s, commit " \
            f"`{r.commit}`, {r.date})"
        lines += ["", f"## {c.name}", "", f"{c.what}.", "",
                  f"- Reference: {c.reference}",
                  f"- Tolerance: {c.tolerance}",
                  f"- Result: **{_verdict(r)}**{ran}",
                  f"- Full figures: `{c.command}`; narrative: "
                  f"[validation.md](validation.md#{c.section})"]
        if r.outcome is not None:
            o = r.outcome
            if o.note:
                lines.append(f"- Run: {o.note}")
            lines += ["", "| figure | value |", "|---|---|"]
            lines += [f"| {_cell(k)} | {_cell(v)} |" for k, v in o.figures.items()]
            if o.plot is not None:
                rel = os.path.relpath(o.plot, path.parent)
                lines += ["", f"![{c.name}]({Path(rel).as_posix()})"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def report(quick: bool, output: Path, names: list[str] | None = None) -> int:
    """Run the checks (all, or ``names``), store their results and write the page from every
    stored result; 0 if none of those run now failed or erred."""
    checks = CHECKS if not names else tuple(VALIDATIONS[n] for n in names)
    store = output.parent / output.stem   # docs/report.md -> docs/report/
    commit = _commit()          # the code the checks run, before the report changes the tree
    rows = run_checks(checks, quick, store / ("quick" if quick else "full"), commit=commit)
    save_rows(rows, store)
    write_report(load_rows(store), output)
    print(f"wrote {output}")
    bad = [r for r in rows if (r.outcome is None and not r.skipped)
           or (r.outcome is not None and r.outcome.passed is False)]
    return 1 if bad else 0


def _unknown(name: str) -> int:
    from .config import suggest

    hint = suggest(name, VALIDATIONS)
    print(f"cosim.validate: error: no validation '{name}'"
          + (f" (did you mean '{hint}'?)" if hint else "")
          + f"; available: {', '.join(VALIDATIONS)}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "list"):
        print("python -m cosim.validate NAME [ARGS...] | --report [--quick] [-o PATH] "
              "[--only NAME ...]; validations:")
        for c in CHECKS:
            print(f"  {c.name:20s} {c.what}{'' if c.quick else ' (no quick version)'}")
        return 0
    if args[0] == "--report" or args[0] == "--quick":
        ap = argparse.ArgumentParser(prog="python -m cosim.validate")
        ap.add_argument("--report", action="store_true")
        ap.add_argument("--quick", action="store_true", help="the coarse versions only")
        ap.add_argument("-o", "--output", type=Path, default=ROOT / "docs" / "report.md")
        ap.add_argument("--only", nargs="+", default=None, metavar="NAME",
                        help="only these checks")
        a = ap.parse_args(args)
        for n in a.only or ():
            if n not in VALIDATIONS:
                return _unknown(n)
        return report(a.quick, a.output, a.only)
    name, rest = args[0], args[1:]
    if name not in VALIDATIONS:
        return _unknown(name)
    cmd = [sys.executable, *VALIDATIONS[name].script, *rest]
    return subprocess.call(cmd, cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main())
