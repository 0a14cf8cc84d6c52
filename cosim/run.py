"""The time loop of a case: initialise, step, record, checkpoint, stop cleanly.

The runner knows the coupling only through the Solver contract (a Coupling is a Solver) and the
writer only through :class:`~cosim.io.RunWriter`. It does not parse arguments, print or plot:
the CLI does that.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .case import Case, steps_per
from .coupling import LOCAL, Coupling, Transport
from .errors import CosimError, CouplingError, SettingsError, SolverDiverged, Stopped
from .io import RunWriter, read_checkpoint, run_file_info, write_checkpoint

Progress = Callable[[int, int, float], None]
"""progress(steps done, steps in all, simulated time) — called after every step on rank 0."""

WRITER_RANK = 0


@dataclass
class RunResult:
    output: Path
    steps: int
    time: float
    status: str
    checkpoint: Path | None = None


class Runner:
    """Run a case.

    Parameters
    ----------
    case : a validated :class:`~cosim.case.Case`.
    output : the run file to write (default from the case).
    restart : a checkpoint to continue from; the run file is then continued in place.
    transport : MPI transport (default: one process).
    progress : callback after every step (rank 0 only).
    keep_last_good : keep a copy of the state before every step, so that a diverging step can
        be undone and the last good state written (costs one state copy per step).
    """

    def __init__(
        self,
        case: Case,
        output: str | Path | None = None,
        *,
        restart: str | Path | None = None,
        transport: Transport = LOCAL,
        progress: Progress | None = None,
        keep_last_good: bool = True,
    ) -> None:
        self.case = case
        self.output = case.output_path(str(output) if output else None)
        self.restart = Path(restart) if restart else None
        self.transport = transport
        self.progress = progress
        self.keep_last_good = keep_last_good
        self.coupling: Coupling = case.build(transport)
        self.writer: RunWriter | None = None
        self._last_record: float | None = None
        self.is_writer = transport.rank == WRITER_RANK
        if self.is_writer and not self.output.parent.is_dir():
            raise SettingsError(
                f"the output directory '{self.output.parent}' does not exist",
                key="output.path",
                source=case.source,
            )

    # ---------------------------------------------------------------------------------------
    def run(self) -> RunResult:
        c, cs = self.coupling, self.case.case
        dt, n_steps = cs.dt, cs.n_steps
        out_every = steps_per(self.case.output.interval, dt)
        ck_every = (
            steps_per(self.case.checkpoint.interval, dt) if self.case.checkpoint.interval else 0
        )
        toml = self.case.resolved_toml()
        ck_path = self.case.checkpoint_path(self.output)
        if self.restart is not None:
            ck = read_checkpoint(self.restart)
            self._check_same_case(ck["case_toml"], toml)
            c.initialize(cs.t_start)
            c.restore_state(ck["states"][str(self.transport.rank)])
            step0 = ck["step"]
            if self.is_writer:
                self.writer = RunWriter(self.output, toml, c.ranks, _now(), resume=ck["counts"],
                                        xdmf=self.case.output.xdmf, info=run_file_info(c))
        else:
            step0 = 0
            c.initialize(cs.t_start)
            if self.is_writer:
                self.writer = RunWriter(self.output, toml, c.ranks, _now(),
                                        xdmf=self.case.output.xdmf, info=run_file_info(c))
            self._record(cs.t_start)
        status = "running"
        step = step0
        restore = self._catch_stop_signals()
        try:
            for step in range(step0, n_steps):
                t1 = cs.t_start + (step + 1) * dt
                good = c.save_state() if self.keep_last_good else None
                try:
                    c.advance(dt)
                except (SolverDiverged, CouplingError) as exc:
                    if good is not None:
                        c.restore_state(good)
                        self._keep_last_good(exc, step, toml, ck_path)
                    raise
                c.time = t1
                if self.writer is not None:
                    rep = c.last_report
                    self.writer.record_step(t1, rep.iterations, rep.residual)
                done = step + 1
                if done % out_every == 0 or done == n_steps:
                    self._record(t1)
                if ck_every and (done % ck_every == 0) and done < n_steps:
                    self._checkpoint(ck_path, t1, done, toml)
                if self.progress is not None and self.is_writer:
                    self.progress(done, n_steps, t1)
                if self._stop_signal and done < n_steps:
                    self._stop(t1, done, n_steps, toml, ck_path)
            status = "finished"
            step = n_steps
        except CosimError as exc:
            status = f"{type(exc).__name__}: {exc}"
            raise
        except BaseException as exc:
            status = f"failed: {type(exc).__name__}: {exc}"
            raise
        finally:
            restore()
            self._close(status)
        return RunResult(self.output, step, cs.t_start + step * dt, status)

    # ---------------------------------------------------------------------------------------
    def _collect(self) -> dict[str, Any]:
        c = self.coupling
        solvers = {
            n: {"snapshot": s.snapshot(), "series": s.series()} for n, s in c.local_solvers.items()
        }
        coupling = {}
        for ex in c.exchanges:
            if c.is_local(ex.target[0]) and ex.last is not None:
                coupling[ex.name] = {
                    "points": ex.last.points,
                    "fields": dict(ex.last.fields),
                    "diagnostics": ex.diagnostics(),
                }
        return {"solvers": solvers, "coupling": coupling}

    def _record(self, t: float) -> None:
        self._last_record = t
        parts = self.transport.gather(self._collect(), WRITER_RANK)
        if not self.is_writer or self.writer is None:
            return
        solvers: dict[str, Any] = {}
        coupling: dict[str, Any] = {}
        for p in parts:
            solvers.update(p["solvers"])
            coupling.update(p["coupling"])
        order = [n for n in self.coupling.solvers if n in solvers]
        labels = [e.name for e in self.coupling.exchanges if e.name in coupling]
        self.writer.record(t, {n: solvers[n] for n in order}, {k: coupling[k] for k in labels})

    def _checkpoint(self, path: Path, t: float, step: int, toml: str) -> None:
        states = self.transport.gather(self.coupling.save_state(), WRITER_RANK)
        if self.is_writer and self.writer is not None:
            self.writer.flush_steps()   # the step reports up to t belong to the checkpoint
            write_checkpoint(
                path,
                time=t,
                step=step,
                case_toml=toml,
                counts=self.writer.counts(),
                states={str(r): s for r, s in enumerate(states)},
            )

    def _keep_last_good(self, exc: Exception, step: int, toml: str, ck_path: Path) -> None:
        """After a failed step: record the last good state and checkpoint it."""
        t = self.case.case.t_start + step * self.case.case.dt
        try:
            if t != self._last_record:  # not already recorded at the last output time
                self._record(t)
            self._checkpoint(
                ck_path.with_name(ck_path.name.replace(".ckpt", ".lastgood.ckpt")), t, step, toml
            )
        except CosimError:
            pass  # the other rank is gone: the run file up to the last flush is what we keep

    def _catch_stop_signals(self) -> Callable[[], None]:
        """On one process, SIGTERM and SIGINT stop the run at the end of the current step (a
        record and a checkpoint are written there, see :meth:`_stop`) instead of killing it in
        the middle of one; a second signal acts at once. Under MPI the ranks could stop at
        different steps, so there the signals keep their usual effect. Returns the function
        that puts the previous handlers back."""
        import signal
        import threading

        self._stop_signal = 0
        if self.transport.size != 1 or threading.current_thread() is not threading.main_thread():
            return lambda: None
        # (None: a handler not set from Python; put the default back for it)
        previous = {sig: signal.getsignal(sig) or signal.SIG_DFL
                    for sig in (signal.SIGTERM, signal.SIGINT)}

        def handler(signum: int, frame: Any) -> None:
            if self._stop_signal:   # the second one: at once
                signal.signal(signum, previous[signum])
                signal.raise_signal(signum)
                return
            self._stop_signal = signum

        for sig in previous:
            signal.signal(sig, handler)

        def restore() -> None:
            for sig, h in previous.items():
                signal.signal(sig, h)

        return restore

    def _stop(self, t: float, done: int, n_steps: int, toml: str, ck_path: Path) -> None:
        import signal

        # the checkpoint before the stop's own record: a restart cuts that record away
        # again, and the continued file is the uninterrupted run's
        self._checkpoint(ck_path, t, done, toml)
        if t != self._last_record:
            self._record(t)
        name = signal.Signals(self._stop_signal).name
        raise Stopped(f"stopped by {name} at t = {t:g} s (step {done} of {n_steps}); the run "
                      f"file {self.output} holds a record at that time; continue with: cosim "
                      f"run {self.case.source} -o {self.output} --restart {ck_path}",
                      signum=self._stop_signal)

    def _close(self, status: str) -> None:
        if self.writer is not None:
            self.writer.set_status(status)
        self.coupling.finalize()

    def _check_same_case(self, saved: str, current: str) -> None:
        import tomllib

        a, b = tomllib.loads(saved), tomllib.loads(current)
        for part in ("solvers", "coupling", "exchange"):
            if a.get(part) != b.get(part):
                raise SettingsError(
                    f"the checkpoint was written by a case with different [{part}] settings; "
                    "restart needs the same solvers, coupling and exchanges",
                    source=str(self.restart),
                )
        if a["case"]["dt"] != b["case"]["dt"] or a["case"]["t_start"] != b["case"]["t_start"]:
            raise SettingsError(
                "the checkpoint was written with a different case.dt or case.t_start",
                source=str(self.restart),
            )


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def run_case(path: str | Path, output: str | Path | None = None, **kwargs: Any) -> RunResult:
    """Load a case file and run it in this process (a convenience for scripts and tests)."""
    from .case import load_case

    return Runner(load_case(path), output, **kwargs).run()
