"""The ``cosim`` command: run, check, info, plot.

Thin by design: it loads a case, hands it to the runner, reports. User mistakes (settings
errors) print one message and exit with status 2, without a traceback; a run that stops on a
diverging solver or a lost rank prints what happened and exits with status 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _env_threads(keys: tuple[str, ...]) -> int | None:
    """The first positive thread count among the environment variables ``keys``."""
    for key in keys:
        try:
            n = int(os.environ.get(key, ""))
        except ValueError:
            continue
        if n > 0:
            return n
    return None


def _pin_threads(threads: int | None) -> int:
    """Threads for numba: ``threads``, else NUMBA_NUM_THREADS, else one; for BLAS: one, unless
    OPENBLAS_NUM_THREADS, OMP_NUM_THREADS or MKL_NUM_THREADS says otherwise. Returns BLAS's.

    BLAS stays on one thread because OpenBLAS on several threads changes the last bits of LU
    factors, SVDs, and even of matrix-vector products of a thousand rows, with the thread
    count: one process, ``--threads N`` and ``mpirun -n 2`` then give the same numbers to the
    last bit. The solvers' BLAS work (dense BEM solves and products) is a small part of their
    cost; their kernels are numba's, which adds in a fixed order on any thread count. Must run
    before numba is imported (the solver plugins import it), so NUMBA_NUM_THREADS is set in
    the environment; BLAS pools already loaded by numpy are limited with threadpoolctl.
    """
    n = _env_threads(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")) or 1
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(key, str(n))
    if threads or "NUMBA_NUM_THREADS" not in os.environ:
        os.environ["NUMBA_NUM_THREADS"] = str(threads or 1)
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n, user_api="blas")
    return n


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim",
        description="Hybrid MPS-BEM simulation of waves and floating bodies.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("run", help="run a case file (also under mpirun -n 2)")
    r.add_argument("case", help="case file (.toml)")
    r.add_argument("-o", "--output", help="run file to write (.h5); default from the case. "
                   "An existing file is not replaced without --overwrite")
    r.add_argument("--overwrite", action="store_true",
                   help="replace an existing run file and its .xdmf and checkpoints (never "
                   "the case file)")
    r.add_argument("--restart", metavar="CHECKPOINT",
                   help="continue from a checkpoint file; the run file it belongs to (give the "
                   "same -o as the run that wrote it) is continued in place, so -o must exist: "
                   "a new -o is an error")
    _add_overrides(r)
    r.add_argument("--threads", type=int, default=None,
                   help="numba threads per rank (default 1); BLAS runs on one thread, so "
                   "the results do not depend on N")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    c = sub.add_parser("check", help="validate a case file without running it")
    c.add_argument("case", help="case file (.toml)")
    _add_overrides(c)
    sub.add_parser("info", help="installed solver plugins, transfer operators and versions")
    pl = sub.add_parser("plot", help="plot time series and snapshots of a run file to PNG")
    pl.add_argument("output", help="run file (.h5)")
    pl.add_argument("-o", "--outdir", help="directory for the PNG files (default: next to it)")
    rp = sub.add_parser("repair", help="make the run file of a killed run clean again (cut to "
                        "its last complete record) so that any HDF5 reader opens it")
    rp.add_argument("output", help="run file (.h5)")
    return p


def _add_overrides(p: argparse.ArgumentParser) -> None:
    """--set and --t-end, read by :func:`_overrides` into the overrides of load_case."""
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="change a key of the case, e.g. --set solvers.upper.dp=0.01 (repeat "
                   "for more; VALUE is TOML, a bare word a string); validated like the file "
                   "and recorded in the run file")
    p.add_argument("--t-end", type=float, metavar="T",
                   help="end time in s (the same as --set case.t_end=T)")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "check":
            return _check(args)
        if args.command == "info":
            return _info()
        if args.command == "plot":
            return _plot(args)
        if args.command == "repair":
            return _repair(args)
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    return EXIT_USAGE


def _error(msg: str) -> None:
    print(f"cosim: error: {msg}", file=sys.stderr)


def _check(args: argparse.Namespace) -> int:
    """Validate the case, cross-check its solvers (cosim.checks) and print its size; every
    error on its own line, exit status 2. Nothing is built."""
    from .case import load_case
    from .checks import check_case
    from .errors import SettingsError

    try:
        case = load_case(args.case, _overrides(args))
        report = check_case(case)
    except SettingsError as exc:
        _error(str(exc))
        return EXIT_USAGE
    for exc in report.errors:
        _error(str(exc))
    if report.errors:
        return EXIT_USAGE
    for message in report.warnings:
        print(f"cosim: warning: {message}", file=sys.stderr)
    n = case.case.n_steps
    print(f"{args.case}: OK — {len(case.solvers)} solver(s) "
          f"({', '.join(f'{k}: {e.type}' for k, e in case.solvers.items())}), "
          f"{len(case.exchanges)} exchange(s), scheme {case.coupling.scheme}, {n} steps of "
          f"{case.case.dt:g} s to t = {case.case.t_end:g} s")
    if report.processes > 1:
        print(f"ranks: needs {report.processes} processes (mpirun -n {report.processes} cosim "
              "run ...); cosim run without mpirun runs every solver in one process and ignores "
              "the ranks")
    print(f"size: {report.size_line()}")
    if not report.fits:
        print(f"cosim: warning: {report.memory_message()}; cosim run stops before it starts",
              file=sys.stderr)
    return EXIT_OK


def _run(args: argparse.Namespace) -> int:
    from .parallel import mpi_world_size

    ranks = mpi_world_size()
    _pin_threads(args.threads)
    from .case import load_case
    from .checks import preflight
    from .coupling import LOCAL
    from .errors import CosimError, PeerDiverged, RankLost, SettingsError, SolverDiverged, Stopped
    from .run import Runner

    transport = LOCAL
    if ranks > 1:
        from .parallel import MPITransport

        transport = MPITransport()
    rank = transport.rank
    loaded = False
    try:
        case = load_case(args.case, _overrides(args))
        preflight(case)  # a physically wrong case, or one too big for the memory, stops here
        loaded = True
        if not args.quiet and rank == 0:
            cold = _cold_kernel_caches({e.type: e.cls for e in case.solvers.values()})
            if cold:
                print(f"cosim: the first run of {', '.join(cold)} compiles its numerical "
                      "kernels (1-2 min, once: later runs load them from the cache)",
                      file=sys.stderr, flush=True)
        bar = None if args.quiet or rank != 0 else _progress_bar(case.case.n_steps)
        runner = Runner(case, args.output, restart=args.restart, transport=transport,
                        progress=bar.update if bar else None, overwrite=args.overwrite)
        if ranks > 1:
            labels: dict[int, list[str]] = {}
            for n, r in runner.coupling.ranks.items():
                labels.setdefault(r, []).append(n)
            transport.labels = {r: ("solver " + ", ".join(labels[r])) if r in labels
                                else "no solver" for r in range(transport.size)}
            if rank == 0:
                layout = ", ".join(f"{transport.describe(r)} pid {transport.peers[r][1]}"
                                   for r in range(transport.size))
                print(f"cosim: {transport.size} ranks: {layout}", file=sys.stderr, flush=True)
        start = time.perf_counter()
        try:
            result = runner.run()
        finally:
            if bar:
                bar.close()
        wall = time.perf_counter() - start
        if rank == 0:
            print(f"cosim: finished {result.steps} steps to t = {result.time:g} s in {wall:.1f} s "
                  f"wall ({result.steps / max(wall, 1e-9):.1f} steps/s); run file: {result.output}")
        return EXIT_OK
    except SettingsError as exc:
        # every rank reads the same case file and finds the same error: rank 0 says it
        return _fail(transport, ranks, str(exc), EXIT_USAGE,
                     quiet=not loaded and transport.rank != 0, report_first=not loaded)
    except SolverDiverged as exc:
        # the other ranks undid the step with this one and wait for its message
        return _fail(transport, ranks, f"the run stopped: {exc}. The last good state is in the "
                     "run file and in its .lastgood.ckpt.h5 checkpoint.", EXIT_FAILED,
                     linger=False)
    except Stopped as exc:   # asked for: not an error
        print(f"cosim: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except RankLost as exc:   # PeerDiverged too: the rank that failed has said why
        # a rank that failed printed its message before telling us and waits for us to write
        # the run file's status and leave; one that diverged prints it after
        return _fail(transport, ranks, f"the run stopped: {exc}", EXIT_FAILED, report=False,
                     quiet=exc.reported,
                     printed=exc.reported and not isinstance(exc, PeerDiverged))
    except CosimError as exc:
        return _fail(transport, ranks, f"the run stopped: {exc}", EXIT_FAILED)
    except Exception as exc:
        if ranks > 1:
            import traceback

            traceback.print_exc()
            return _fail(transport, ranks, f"{type(exc).__name__}: {exc}", EXIT_FAILED)
        raise


def _overrides(args: argparse.Namespace) -> dict:
    """--set KEY=VALUE and --t-end T as the overrides of load_case (the last one of a key
    wins)."""
    from .case import parse_override

    out = dict(parse_override(text) for text in args.overrides)
    if args.t_end is not None:
        out["case.t_end"] = args.t_end
    return out


def _fail(transport, ranks: int, message: str, code: int, report: bool = True,
          quiet: bool = False, report_first: bool = False, printed: bool = False,
          linger: bool = True) -> int:
    """Print ``message`` and exit with ``code``; under MPI, tell the other ranks (``report``)
    and, with ``linger``, leave once they have ended (at most a few seconds): a rank that
    leaves first makes the launcher kill the others, maybe before the writer has set the run
    file's status. ``quiet``: another rank prints the cause, so the run ends with one message
    (a rank that did not fail hears it as not printed and prints it); ``printed``: it has
    printed it already, so this rank leaves at once; ``report_first``: tell the others
    before printing."""
    if ranks > 1:
        who = transport.describe(transport.rank)
        if report and report_first:
            transport.report_failure(message, printed=not quiet)
            report = False
        if not quiet:
            print(f"cosim: error on {who}: {message}", file=sys.stderr, flush=True)
        elif not printed:   # the rank that failed prints the message: leave after it
            transport.wait_for_peers()
        if report:
            transport.report_failure(message, printed=not quiet)
            if linger:
                transport.wait_for_peers()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)  # skip MPI_Finalize: a peer that is gone would make it hang
    _error(message)
    return code


class _LogProgress:
    """Progress for a log file or CI (stderr not a terminal): a line at every tenth of the run
    and at least every ``every`` seconds of wall time, instead of a bar that would be hidden."""

    def __init__(self, total: int, every: float = 60.0) -> None:
        import time

        self._clock = time.monotonic
        self.total, self.every = max(total, 1), every
        self.start = self.last = self._clock()
        self.next_tenth = 1

    def update(self, done: int, n: int, t: float) -> None:
        now = self._clock()
        tenth = 10 * done // self.total
        if tenth < self.next_tenth and now - self.last < self.every:
            return
        self.next_tenth = tenth + 1
        self.last = now
        elapsed = now - self.start
        eta = elapsed * (self.total - done) / done if done else float("nan")
        print(f"cosim: step {done}/{self.total} ({100 * done / self.total:.0f} %), t = {t:.3f} s, "
              f"{elapsed:.0f} s elapsed, ~{eta:.0f} s to go", file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


def _cold_kernel_caches(classes: dict[str, type]) -> list[str]:
    """The solver types whose compiled kernels are not in numba's cache yet: a module of the
    solver's package with cached numba functions (``cache=True``) has no cache index, or one
    older than its source. Their first steps compile for a minute or two, showing nothing."""
    import inspect

    cold = []
    for name, cls in sorted(classes.items()):
        try:
            package = Path(inspect.getfile(cls)).parent
        except (TypeError, OSError):
            continue
        cache = package / "__pycache__"
        for src in package.glob("*.py"):
            if "cache=True" not in src.read_text(encoding="utf-8", errors="replace"):
                continue
            index = list(cache.glob(f"{src.stem}.*.nbi")) if cache.is_dir() else []
            if not index or min(f.stat().st_mtime for f in index) < src.stat().st_mtime:
                cold.append(name)
                break
    return cold


def _progress_bar(total: int):
    if not sys.stderr.isatty():
        return _LogProgress(total)
    from tqdm import tqdm

    class Bar:
        def __init__(self) -> None:
            self.bar = tqdm(total=total, unit="step", dynamic_ncols=True, file=sys.stderr,
                            disable=None, mininterval=0.5)

        def update(self, done: int, n: int, t: float) -> None:
            self.bar.set_postfix_str(f"t = {t:.3f} s", refresh=False)
            self.bar.update(done - self.bar.n)

        def close(self) -> None:
            self.bar.close()

    return Bar()


def _info() -> int:
    from . import __version__
    from .registry import solver_entry_points
    from .transfer import transfers

    print(f"cosim {__version__}")
    print("solver plugins (entry points 'cosim.solvers'):")
    for name, ep in sorted(solver_entry_points().items()):
        try:
            cls = ep.load()
            ver = getattr(cls, "version", "?")
            doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
            print(f"  {name:8s} {ep.value}  (version {ver})  {doc}")
        except Exception as exc:  # a broken plugin must not hide the others
            print(f"  {name:8s} {ep.value}  cannot be loaded: {type(exc).__name__}: {exc}")
    print("transfer operators:", ", ".join(transfers.names()))
    print("coupling schemes: serial, parallel, implicit")
    return EXIT_OK


def _plot(args: argparse.Namespace) -> int:
    from .errors import SettingsError
    from .plot import plot_run

    path = Path(args.output)
    try:
        files = plot_run(path, Path(args.outdir) if args.outdir else None)
    except SettingsError as exc:
        _error(str(exc))
        return EXIT_USAGE
    for f in files:
        print(f)
    return EXIT_OK


def _repair(args: argparse.Namespace) -> int:
    from .io.hdf5 import repair_run_file

    path = Path(args.output)
    if not path.is_file():
        _error(f"{path}: no such run file")
        return EXIT_USAGE
    try:
        r = repair_run_file(path)
    except (OSError, ValueError) as exc:
        _error(f"{path}: cannot repair: {exc}")
        return EXIT_USAGE
    if r is None:
        print(f"cosim: {path} is clean; nothing to repair")
        return EXIT_OK
    kept = ", ".join(f"{g} to t = {t:g} s" for g, t in sorted(r["last_time"].items()))
    dropped = sorted({k.rpartition("/")[0] for k in r["dropped"]})
    print(f"cosim: repaired {path}: kept {kept or 'no record'}; "
          + (f"dropped the incomplete record of {', '.join(dropped)}; " if dropped else "")
          + f"status '{r['status']}'")
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
