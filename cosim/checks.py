"""Cross-checks of a case's solvers before a run, and its size (``cosim check``, ``cosim run``).

Each solver describes itself from its settings alone (:meth:`cosim.solver.Solver.geometry`,
:meth:`cosim.solver.Solver.estimate`); nothing is built, so the checks cost little at any
resolution. What makes a run physically wrong is an error:

- the two boundaries an exchange joins are one line: their ends and heights (an MPS matching
  row's z = -tank.depth, a BEM's z = -matching_depth) agree to a twentieth of the finer
  solver's resolution (particle spacing or shortest element), the source's x moved by its
  interpolate's ``offset`` (a patch in its own x joined to a window at x0);
- an exchange without an ``interpolate`` transfer hands over the source's points as they are:
  both sides have the same number of points at the same x; an ``interpolate`` with
  ``outside = "error"`` has the target's points inside the source's range;
- a ``restore`` term about ``z`` has its ``level`` on the source's line;
- gauges, probes and wavemakers lie in their solver's domain (a wavemaker's bottom with the
  clearance its solver asks, e.g. a particle layer above the MPS layer's bottom; an MPS body
  is checked against its tank by the MPS settings themselves);
- the ranks given are numbered without gaps (a gap leaves processes with no solver);
- recorded inputs (a measured wavemaker signal) cover the run's times t_start .. t_end.

One side of an exchange spacing its points more than :data:`COARSER` times as wide as the
other is a warning (it may be intended).

A run without ``mpirun`` puts every solver in one process and ignores the ranks; the check
says how many processes ``mpirun -n`` needs. The memory estimate is the solvers' estimates, the
exchanges' lowpass matrices and :data:`BASE_BYTES`; :func:`preflight` (``cosim run``) refuses a
case whose estimate exceeds the memory available.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import SettingsError
from .solver import Estimate, Extent, Geometry

if TYPE_CHECKING:
    from .case import Case, ExchangeSettings

AGREE = 0.05
"""Positions that must agree may differ by this fraction of the finer solver's resolution."""

BASE_BYTES = 2.0e8
"""Memory of a run before its solvers hold anything (Python, numpy, scipy, the compiled
kernels): the intercept of the MPS's peak RSS against its particle count."""

_EDGES = {"x0": ("x", "left end"), "x1": ("x", "right end"), "z0": ("z", "bottom"),
          "z1": ("z", "top")}


@dataclass
class Report:
    """What :func:`check_case` found.

    ``errors`` are SettingsErrors naming the case file (one line each), ``warnings`` lines
    that start with it; ``processes`` is the number of MPI processes the ranks ask for (1: no
    rank given); ``sizes`` the solvers' estimates (None where a solver gives none);
    ``available`` the memory available, B (None where unknown).
    """

    source: str
    errors: list[SettingsError] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    processes: int = 1
    sizes: dict[str, tuple[str, Estimate | None]] = field(default_factory=dict)
    available: float | None = None

    def error(self, message: str) -> None:
        self.errors.append(SettingsError(message, source=self.source))

    @property
    def total_bytes(self) -> float:
        return BASE_BYTES + sum(e.bytes for _, e in self.sizes.values() if e is not None)

    @property
    def fits(self) -> bool:
        return self.available is None or self.total_bytes <= self.available

    def _solver_sizes(self) -> str:
        return "; ".join(
            f"{name} ({kind}): " + ("size unknown" if est is None
                                    else f"{est.count:,} {est.unit}, ~{gigabytes(est.bytes)} GB")
            for name, (kind, est) in self.sizes.items())

    def size_line(self) -> str:
        """e.g. ``upper (mps): 2,974 particles, ~0.0092 GB; lower (bem): 536 elements, ~0.016
        GB; total ~0.23 GB of 24 GB available`` (the total with :data:`BASE_BYTES`)."""
        avail = ("" if self.available is None
                 else f" of {gigabytes(self.available)} GB available")
        return f"{self._solver_sizes()}; total ~{gigabytes(self.total_bytes)} GB{avail}"

    def memory_message(self) -> str:
        avail = "?" if self.available is None else gigabytes(self.available)
        return (f"the run needs ~{gigabytes(self.total_bytes)} GB ({self._solver_sizes()}), "
                f"more than the {avail} GB of memory available (MemAvailable): coarsen the "
                "particle spacing or the mesh")


def gigabytes(b: float) -> str:
    """Bytes as GB with two significant figures (a whole number from 10 GB)."""
    g = b / 1e9
    return f"{g:.0f}" if g >= 10 else f"{g:.2g}"


def memory_available(meminfo: str | Path = "/proc/meminfo") -> float | None:
    """``MemAvailable`` of ``/proc/meminfo``, B; None where there is no such file or line."""
    try:
        text = Path(meminfo).read_text()
    except OSError:
        return None
    for line in text.splitlines():
        name, _, value = line.partition(":")
        if name == "MemAvailable":
            number, *unit = value.split()
            return float(number) * (1024.0 if unit == ["kB"] else 1.0)
    return None


def check_case(case: Case, meminfo: str | Path = "/proc/meminfo") -> Report:
    """Cross-check the solvers of a loaded case and estimate its size (nothing is built)."""
    report = Report(case.source, available=memory_available(meminfo))
    geoms: dict[str, Geometry | None] = {}
    for name, entry in case.solvers.items():
        geoms[name] = entry.cls.geometry(entry.settings)
        report.sizes[name] = (entry.type, entry.cls.estimate(entry.settings))
    for name, g in geoms.items():
        if g is not None:
            _inside(report, name, g)
    _exchanges(report, case, geoms)
    filters = _lowpass_matrices(case, geoms)
    if filters:
        report.sizes["exchanges"] = ("lowpass", Estimate(
            len(filters), "matrix" if len(filters) == 1 else "matrices",
            sum(8.0 * n * n for n in filters.values())))
    _ranks(report, case)
    _recorded_inputs(report, case)
    return report


def preflight(case: Case) -> None:
    """Stop a run before it builds anything: the first error of :func:`check_case`, or an
    estimate larger than the memory available, as a SettingsError naming the case file."""
    report = check_case(case)
    if report.errors:
        raise report.errors[0]
    if not report.fits:
        raise SettingsError(report.memory_message(), source=case.source)


# --- the checks ----------------------------------------------------------------------------
def _edge(e: Extent, edge: str) -> float:
    axis, _ = _EDGES[edge]
    lo, hi = e.x if axis == "x" else e.z
    return lo if edge.endswith("0") else hi


def _name(solver: str, e: Extent, edge: str) -> str:
    """``solvers.upper.tank.depth 0.15 m`` where a key places the edge, else e.g. ``the
    matching row's left end x = 0 m``."""
    if edge in e.keys:
        key, value = e.keys[edge]
        return f"solvers.{solver}.{key} {value:g} m"
    axis, word = _EDGES[edge]
    return f"{e.what}'s {word} {axis} = {_edge(e, edge):g} m (solver {solver})"


def _inside(report: Report, solver: str, g: Geometry) -> None:
    d = g.domain
    tol = 1e-9 * max([1.0, *(abs(v) for v in (*d.x, *d.z) if math.isfinite(v))])
    for item in g.inside:
        for edge in ("x0", "x1", "z0", "z1"):
            v, axis = _edge(item, edge), edge[0]
            lo, hi = _edge(d, f"{axis}0"), _edge(d, f"{axis}1")
            floor = lo + (item.clearance if axis == "z" else 0.0)
            if not math.isfinite(v) or floor - tol <= v <= hi + tol:
                continue
            if axis == "z" and item.clearance and lo - tol <= v < floor - tol:
                where = (f"less than {item.clearance:g} m above {d.what}'s bottom z = {lo:g} m "
                         f"({_name(solver, d, 'z0')})")
            else:
                where = (f"outside {d.what} {axis} in [{lo:g}, {hi:g}] m "
                         f"({_bounds(solver, d, axis)})")
            report.error(f"{_name(solver, item, edge)} puts {item.what} at {axis} = {v:g} m, "
                         f"{where}")
            break


def _bounds(solver: str, d: Extent, axis: str) -> str:
    keys = [d.keys[e] for e in (f"{axis}0", f"{axis}1") if e in d.keys]
    return ", ".join(f"solvers.{solver}.{k} {v:g} m" for k, v in keys) or f"solver {solver}"


def _exchanges(report: Report, case: Case, geoms: dict[str, Geometry | None]) -> None:
    seen: set[frozenset] = set()
    for i, ex in enumerate(case.exchanges):
        (sa, ba), (sb, bb) = ex.source.split("."), ex.target.split(".")
        ga, gb = geoms.get(sa), geoms.get(sb)
        if ga is None or gb is None or ba not in ga.boundaries or bb not in gb.boundaries:
            continue
        ea, eb = ga.boundaries[ba], gb.boundaries[bb]
        tol = AGREE * min(ga.resolution, gb.resolution)
        shift = _offset(ex)   # the source's x in the target's frame: x + shift
        pair = frozenset((ex.source, ex.target))
        if pair not in seen:   # the line is the same both ways: report it once
            seen.add(pair)
            named: set[tuple[str, str]] = set()
            for edge in ("x0", "x1", "z0", "z1"):
                va, vb = _edge(ea, edge) + (shift if edge[0] == "x" else 0.0), _edge(eb, edge)
                a, b = _name(sa, ea, edge), _name(sb, eb, edge)
                if abs(va - vb) <= tol or (a, b) in named:
                    continue
                named.add((a, b))
                axis = _EDGES[edge][0]
                moved = f" (with the interpolate's offset {shift:g} m)" if shift and axis == "x" \
                    else ""
                report.error(
                    f"{a}{moved} and {b} must agree (the exchange {ex.source} -> {ex.target} "
                    f"joins {ea.what} and {eb.what}: {axis} = {va:g} and {vb:g} m)")
            if len(ea.points) > 1 and len(eb.points) > 1:
                _spacings(report, ex, ea, eb)
        _transfers(report, i, ex, sa, ea, eb, tol)


def _offset(ex: ExchangeSettings) -> float:
    """The x offset of the exchange's interpolate transfer (0 without one), m."""
    for table in ex.transfers:
        if table.get("type") == "interpolate":
            return float(table.get("offset", 0.0))
    return 0.0


def _transfers(report: Report, i: int, ex: ExchangeSettings, solver: str, ea: Extent,
               eb: Extent, tol: float) -> None:
    """Exchange ``i`` from ``ea`` (of ``solver``) to ``eb``: the same points without
    interpolation, interpolation that may not extrapolate, restoring terms about ea's line."""
    kinds = [t.get("type") for t in ex.transfers]
    where = f"exchange[{i}] ({ex.source} -> {ex.target})"
    if "interpolate" not in kinds and ea.points and eb.points:
        na, nb = len(ea.points), len(eb.points)
        if na != nb:
            report.error(
                f"{where} has no interpolate transfer, so it hands the {na} points of "
                f"{ex.source} to the {nb} points of {ex.target}: add "
                '{ type = "interpolate", along = "x" } or make the counts agree')
        else:
            gap = max(abs(a - b) for a, b in zip(ea.points, eb.points, strict=True))
            if gap > tol:
                report.error(
                    f"{where} has no interpolate transfer, but the points of {ex.source} and "
                    f"{ex.target} are up to {gap:.3g} m apart in x: add "
                    '{ type = "interpolate", along = "x" } or place the points alike')
    from .transfer import make_transfer

    for j, table in enumerate(ex.transfers):
        key = f"exchange[{i}].transfers[{j}]"
        t = make_transfer(dict(table), key).settings   # validated when the case was loaded
        kind = table.get("type")
        if (kind == "interpolate" and t.outside == "error" and t.along == "x" and ea.points
                and eb.points):
            lo, hi = min(ea.points) + t.offset, max(ea.points) + t.offset
            if min(eb.points) < lo - t.tolerance or max(eb.points) > hi + t.tolerance:
                report.error(
                    f"{key}: outside = 'error', but {ex.target} spans x in [{min(eb.points):g}, "
                    f"{max(eb.points):g}] m and {ex.source} only [{lo:g}, {hi:g}] m: the first "
                    "exchange would fail (raise the transfer's tolerance, or outside = "
                    "'constant')")
        if kind == "restore" and t.by == "z" and ea.z[0] == ea.z[1]:
            if not abs(t.level - ea.z[0]) <= tol:
                report.error(
                    f"{key}.level {t.level:g} m and {_name(solver, ea, 'z0')} must agree (the "
                    f"restoring term acts about {ea.what} z = {ea.z[0]:g} m)")


def _lowpass_matrices(case: Case, geoms: dict[str, Geometry | None]) -> dict[tuple, int]:
    """The dense (n, n) matrices the exchanges' lowpass transfers build and keep (one per
    point set, cutoff and stop: cosim.transfer caches them), by key -> n. A lowpass filters
    the source's points, or the target's after an interpolate."""
    from .transfer import make_transfer

    out: dict[tuple, int] = {}
    for i, ex in enumerate(case.exchanges):
        side = ex.source
        for j, table in enumerate(ex.transfers):
            kind = table.get("type")
            if kind == "interpolate":
                side = ex.target
            elif kind == "lowpass":
                t = make_transfer(dict(table), f"exchange[{i}].transfers[{j}]").settings
                solver, boundary = side.split(".")
                g = geoms.get(solver)
                e = g.boundaries.get(boundary) if g is not None else None
                if e is not None and len(e.points) >= 3:
                    out[(side, t.along, t.cutoff, t.stop)] = len(e.points)
    return out


COARSER = 2.0
"""A warning when one side of an exchange spaces its points this many times wider."""


def _spacings(report: Report, ex: ExchangeSettings, ea: Extent, eb: Extent) -> None:
    # Only a warning: a coarser side may be intended (a BEM at a few particle spacings costs
    # far less), but what it hands back is then resolved at its own spacing, not the other's
    ha, hb = ((max(e.points) - min(e.points)) / (len(e.points) - 1) for e in (ea, eb))
    if max(ha, hb) > COARSER * min(ha, hb):
        (wide, h_wide), (fine, h_fine) = sorted(
            ((ex.source, ha), (ex.target, hb)), key=lambda p: -p[1])
        report.warnings.append(
            f"{report.source}: {wide} spaces its points {h_wide:.3g} m apart, "
            f"{h_wide / h_fine:.1f} times {fine}'s {h_fine:.3g} m (the exchange {ex.source} "
            f"-> {ex.target}): what it hands over is resolved at {h_wide:.3g} m")


def _ranks(report: Report, case: Case) -> None:
    given = {n: e.rank for n, e in case.solvers.items() if e.rank is not None}
    if not given:
        return
    size = max(given.values()) + 1
    report.processes = size
    if size == 1:
        return
    from .coupling import Transport

    probe = Transport()
    probe.size = size
    placed = case.build(probe).ranks   # the coupling's own placement of the unplaced solvers
    idle = sorted(set(range(size)) - set(placed.values()))
    if idle:
        top = max(given, key=given.get)
        used = ", ".join(str(r) for r in sorted(set(placed.values())))
        report.error(
            f"solvers.{top}.rank = {given[top]} asks for {size} processes, "
            f"but rank(s) {', '.join(str(r) for r in idle)} would have no solver (ranks in "
            f"use: {used}); number the ranks from 0 without gaps")


def _recorded_inputs(report: Report, case: Case) -> None:
    t0, t1 = case.case.t_start, case.case.t_end
    for name, entry in case.solvers.items():
        for rec in entry.cls.recorded_inputs(entry.settings):
            lo, hi = rec.t
            tol = 1e-9 * max(1.0, abs(t0), abs(t1))
            if t0 < lo - tol or t1 > hi + tol:
                report.error(
                    f"solvers.{name}.{rec.key}: {rec.what} covers the run's t in [{lo:g}, "
                    f"{hi:g}] s, but the case runs from case.t_start = {t0:g} s to case.t_end "
                    f"= {t1:g} s: shorten the run (--t-end) or shift the record")
