"""Typed errors. Library code raises these; only the CLI turns them into messages and exit codes."""

from __future__ import annotations


class CosimError(Exception):
    """Base of every error cosim raises on purpose."""


class SettingsError(CosimError):
    """A case file or settings object is wrong: names the file, the key and what is allowed.

    Parameters
    ----------
    message : what is wrong and what is allowed.
    key : dotted key in the case file, e.g. ``solvers.lower.nodes``.
    source : the file the key came from (or ``None`` for settings built in Python).
    hint : an optional "did you mean ..." suggestion.
    """

    def __init__(
        self,
        message: str,
        *,
        key: str | None = None,
        source: str | None = None,
        hint: str | None = None,
    ) -> None:
        self.message = message
        self.key = key
        self.source = source
        self.hint = hint
        super().__init__(self.__str__())

    def with_source(self, source: str) -> SettingsError:
        return SettingsError(self.message, key=self.key, source=source, hint=self.hint)

    def with_prefix(self, prefix: str) -> SettingsError:
        key = f"{prefix}.{self.key}" if self.key else prefix
        return SettingsError(self.message, key=key, source=self.source, hint=self.hint)

    def __str__(self) -> str:
        where = []
        if self.source:
            where.append(str(self.source))
        if self.key:
            where.append(f"key '{self.key}'")
        text = (": ".join([", ".join(where), self.message])) if where else self.message
        if self.hint:
            text += f" (did you mean '{self.hint}'?)"
        return text


class SolverDiverged(CosimError):
    """A solver's state became invalid (NaN, particles out of the domain, a solve that failed).

    The message says what and where; the runner writes the last good state before re-raising.
    """

    def __init__(self, message: str, *, solver: str | None = None, time: float | None = None):
        self.solver = solver
        self.time = time
        prefix = []
        if solver:
            prefix.append(f"solver '{solver}'")
        if time is not None:
            prefix.append(f"t = {time:.6g} s")
        text = f"{', '.join(prefix)}: {message}" if prefix else message
        super().__init__(text)


class CouplingError(CosimError):
    """The coupling could not be carried out (no convergence, inconsistent interfaces)."""


class RankLost(CosimError):
    """Another MPI rank died or raised; the message names the rank and the cause.

    ``reported`` is true when that rank printed its own message before it failed (so this rank
    need not print it again)."""

    def __init__(self, message: str, *, reported: bool = False):
        self.reported = reported
        super().__init__(message)


class PeerDiverged(RankLost):
    """A solver on another MPI rank diverged. This rank undoes its step too and joins in writing
    the last good state, which the failing rank reports; ``cause`` is that rank's error as
    ``"Type: message"`` (the run file's status, as in one process)."""

    def __init__(self, message: str, *, cause: str):
        self.cause = cause
        super().__init__(message, reported=True)


class Stopped(CosimError):
    """The run was stopped by a signal (SIGTERM, SIGINT) at the end of a step: the run file
    holds a record at that time and a checkpoint was written to continue from."""

    def __init__(self, message: str, *, signum: int):
        self.signum = signum
        super().__init__(message)
