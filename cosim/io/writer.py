"""The run's writer: a small child process that alone writes the run file.

A kill of the run's process (SIGKILL from the out-of-memory killer, ``kill -9``, a crash) can
come at any moment, also in the middle of a record. When the run's process writes the file
itself, such a kill leaves the file flagged as open for writing, and plain HDF5 readers
(ParaView, ``h5dump``, ``h5py.File(path, "r")``) refuse it until ``cosim repair``. So the
writing rank hands every record to a child process over a socket and the child writes it
(:class:`~cosim.io.hdf5.RunFileWriter`, file open only while a record is written). A message
is written only once it is whole; when the run's process dies, the child sees the end of the
socket, finishes the record it is writing (one cut short in transit is dropped), sets the
status ``killed`` unless the run had set its own, and exits: the file is closed and clean for
every reader, with every record the run handed over.

The child runs detached (setsid) and ignores SIGINT, SIGTERM and SIGHUP, so Ctrl-C, a
terminal that closes, or ``kill`` of the run's process group reach only the run (which then
stops at a step and writes its last record through the child, see :mod:`cosim.run`). What is
left is a SIGKILL of the child itself (or of every process of a job, as a batch system's
cgroup kill does). For that the child writes in HDF5's SWMR mode, as a run did before there was
a child: the file stays readable by SWMR readers (every cosim command) up to the last complete
record and ``cosim repair`` makes it clean. If the child dies while the run goes on, the run
repairs the file, writes the record that was in flight again and continues writing in its own
process.

Cost. The run waits for the child only at the next record (one record in flight), at a
checkpoint and at the end, so the child's write overlaps the next step. A record of the ODE
test case (two solvers, output every step; ``benchmarks/run_file_records.py``, 2 cores shared
with other work, load 4-6) costs the run's process 22-27 ms of CPU written in-process and
0.4-0.5 ms handed to the child. With a step of 20 ms, a step and its record took 78-93 ms of
wall time in-process and 52-65 ms through the child; with no step at all the run waits for
the child's whole write (43-83 ms either way, as the load varied). Starting the child costs
0.3-0.4 s once per run (its imports; the first record waits for them).

The other design weighed: a file layout that is consistent on disk at every moment without
status flags (superblock v0 via libver ('earliest', 'v108'), no SWMR, metadata written only
when the file closes). With HDF5 2.0 it held up in an experiment: 150 SIGKILLs of a process
appending records in a loop left no file that plain readers refused and none with a group of
unequal lengths. But it rests on the order in which HDF5 flushes its metadata cache at close,
which HDF5 does not promise (a kill inside that flush is what could break it), and it gives
up SWMR, whose refresh is what lets a reader follow a live file consistently (``cosim plot``,
``cosim.open_run``). The child makes a kill of the run harmless by construction and keeps
SWMR; its cost is the extra process.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import weakref
from collections.abc import Mapping
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from .hdf5 import Info, RunFileWriter, repair_run_file

KILLED = "killed"
"""The status the child sets when the run's process ended without setting one."""


class WriterLost(OSError):
    """The writer child ended while the run still needed it."""


class RunWriter:
    """Writes the run file through a child process; one instance, on the writing rank.

    Parameters are those of :class:`~cosim.io.hdf5.RunFileWriter` (the file is created, or
    cut back to ``resume``, here before the child starts), and

    process : write through a child process (default); False writes in this process.
    """

    def __init__(self, path: str | Path, case_toml: str, ranks: Mapping[str, int],
                 start_time: str, resume: Mapping[str, int] | None = None,
                 xdmf: bool = True, info: Info | None = None, process: bool = True) -> None:
        self.path = Path(path)
        self._local = RunFileWriter(path, case_toml, ranks, start_time, resume=resume,
                                    xdmf=xdmf, info=info)
        self._steps: list[tuple[float, int, float]] = []
        self._in_flight: tuple[str, tuple[Any, ...]] | None = None
        self._conn: Connection | None = None
        self._proc: subprocess.Popen | None = None
        if process:
            self._start()

    @property
    def pid(self) -> int | None:
        """The writer child's process id (None when writing in this process)."""
        return self._proc.pid if self._proc is not None else None

    def _start(self) -> None:
        mine, theirs = socket.socketpair()
        env = dict(os.environ)
        # the child imports this copy of cosim, wherever the run's sys.path found it
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", "from cosim.io.writer import serve; serve()",
                 str(theirs.fileno())],
                pass_fds=(theirs.fileno(),), start_new_session=True, env=env,
                # none of the run's streams: a launcher (mpirun) or a caller that reads the
                # run's output would otherwise see it end only when the child ends
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        finally:
            theirs.close()
        self._conn = Connection(os.dup(mine.fileno()))
        mine.close()
        self._conn.send(self._local)
        weakref.finalize(self, _end, self._conn, self._proc)

    # -- the writer's interface (as RunFileWriter's) -----------------------------------------
    def record(self, t: float, solvers: Mapping[str, Mapping[str, Any]],
               coupling: Mapping[str, Mapping[str, Any]]) -> None:
        """Append one output record at time t (see :meth:`RunFileWriter.record`). Returns once
        the record is handed to the child; an error in writing it is raised by the next
        call."""
        steps, self._steps = self._steps, []
        self._call("record", (t, solvers, coupling, steps), wait=False)

    def record_step(self, t: float, iterations: int, residual: float) -> None:
        """Per-step coupling report, written with the next record."""
        self._steps.append((t, iterations, residual))

    def flush_steps(self) -> None:
        """Write the step reports kept since the last record now."""
        steps, self._steps = self._steps, []
        self._call("flush_steps", (steps,))

    def counts(self) -> dict[str, int]:
        """Length of every growable dataset, by path (stored in checkpoints)."""
        return self._call("counts", ())

    def set_status(self, status: str) -> None:
        """Final status in /meta/status; on disk when this returns. If the last record
        failed, the status says so and its error is raised."""
        try:
            self._collect()
        except Exception as exc:
            self._call("set_status", (f"failed: {type(exc).__name__}: {exc}",))
            raise
        self._call("set_status", (status,))

    def watch(self, processes: Mapping[int, str]) -> None:
        """Processes of the run to watch (pid -> a name such as "rank 1 (solver b)"): when the
        run is killed, the status names the one that ended first. Under ``mpirun`` the
        launcher kills the other ranks at once when one dies, before any of them can say which
        it was; so the child then says it, on the launcher's stderr."""
        if self._conn is not None and processes:
            self._call("watch", (dict(processes), _launcher_pid()))

    def close(self) -> None:
        """End the child (after everything handed to it is written)."""
        if self._conn is not None:
            self._call("close", ())
            _end(self._conn, self._proc)
            self._conn = None

    # -- talking to the child -----------------------------------------------------------------
    def _call(self, op: str, args: tuple[Any, ...], wait: bool = True) -> Any:
        if self._conn is None:
            return _apply(self._local, op, args, replay=False)
        self._collect()
        if self._conn is None:   # the child was lost with the message in flight
            return _apply(self._local, op, args, replay=False)
        try:
            self._conn.send((op, args))
        except OSError:
            return self._lost(op, args)
        self._in_flight = (op, args)
        return self._collect() if wait else None

    def _collect(self) -> Any:
        """The reply to the message in flight (None if there is none)."""
        if self._in_flight is None or self._conn is None:
            return None
        try:
            kind, value = self._conn.recv()
        except (EOFError, OSError):
            op, args = self._in_flight
            return self._lost(op, args)
        self._in_flight = None
        if kind == "error":
            raise value
        return value

    def _lost(self, op: str, args: tuple[Any, ...]) -> Any:
        """The child is gone (killed): make the file clean, write what it may not have written,
        and go on writing in this process."""
        assert self._conn is not None and self._proc is not None
        code = _end(self._conn, self._proc)
        self._conn, self._in_flight = None, None
        import warnings

        warnings.warn(f"the run file's writer process ended (exit status {code}); the run "
                      f"writes {self.path} itself from now on", RuntimeWarning, stacklevel=3)
        try:
            repair_run_file(self.path)
        except (OSError, ValueError) as exc:
            raise WriterLost(f"the run file's writer process ended and {self.path} cannot be "
                             f"repaired: {exc}") from None
        return _apply(self._local, op, args, replay=True)


def _apply(w: RunFileWriter, op: str, args: tuple[Any, ...], replay: bool) -> Any:
    if op == "record":
        t, solvers, coupling, steps = args
        w._steps.extend(steps)
        return w.record(t, solvers, coupling, replay=replay)
    if op == "flush_steps":
        w._steps.extend(args[0])
        return w.flush_steps(replay=replay)
    if op in ("close", "watch"):
        return None
    return getattr(w, op)(*args)


def _end(conn: Connection, proc: subprocess.Popen | None) -> int | None:
    try:
        conn.close()
    except OSError:
        pass
    if proc is None:
        return None
    try:
        return proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        return None


def serve() -> None:
    """The child's main loop: apply each message to the writer received first; at the end of
    the socket without a ``close``, set the status ``killed`` unless the run set its own."""
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    conn = Connection(int(sys.argv[1]))
    try:
        w: RunFileWriter = conn.recv()
    except (EOFError, OSError):
        os._exit(0)
    status_set = closed = False
    ended: list[str] = []   # the watched processes, in the order they ended
    say_fd: int | None = None   # the launcher's stderr
    while not closed:
        try:
            op, args = conn.recv()
        except Exception:   # the run's process is gone (a message cut short is dropped)
            break
        if op == "watch":
            _watch_processes(args[0], ended)
            say_fd = _open_stderr_of(args[1])
        try:
            reply: tuple[str, Any] = ("ok", _apply(w, op, args, replay=False))
        except Exception as exc:
            reply = ("error", exc)
        status_set |= op == "set_status" and reply[0] == "ok"
        closed = op == "close"
        try:
            conn.send(reply)
        except Exception:
            if reply[0] == "error":   # e.g. an exception that does not pickle
                try:
                    conn.send(("error", OSError(f"{type(reply[1]).__name__}: {reply[1]}")))
                except OSError:
                    break
            else:
                break
    if not closed and not status_set:
        time.sleep(0.05)   # the watcher's last wake-up
        first = (f": {ended[0]} ended first" if ended and " and " not in ended[0] else
                 f": {ended[0]} ended together" if ended else "")
        try:
            w.set_status(KILLED + first)
        except Exception:
            pass
        if ended and say_fd is not None:
            line = (f"cosim: error: {ended[0]} {'ended' if ' and ' in ended[0] else 'ended first'}"
                    f" without a message (killed by a signal or by the system); the run file "
                    f"{w.path} keeps every record written before it, status "
                    f"'{KILLED + first}'\n")
            try:
                os.write(say_fd, line.encode())
            except OSError:
                pass
    os._exit(0)


_LAUNCHERS = ("mpiexec", "mpirun", "orterun", "prterun")


def _launcher_pid() -> int | None:
    """The process id of the ``mpirun``/``mpiexec`` this process runs under, if it runs on
    this machine (found by walking up the parents, Linux only), else None."""
    pid = os.getpid()
    for _ in range(6):
        try:
            with open(f"/proc/{pid}/stat") as f:
                stat = f.read()
            with open(f"/proc/{pid}/comm") as f:
                name = f.read().strip()
        except OSError:
            return None
        if pid != os.getpid() and name.startswith(_LAUNCHERS):
            return pid
        pid = int(stat.rsplit(")", 1)[1].split()[1])   # field 4, after "(comm)"
        if pid <= 1:
            return None
    return None


def _open_stderr_of(pid: int | None) -> int | None:
    """A descriptor on the stderr of process ``pid`` (the terminal, file or pipe the user reads
    the launcher's messages on), opened for appending; None if there is none. A SIGKILL of a
    rank makes the launcher end the others at once, also with SIGKILL, and exit: the ranks'
    own stderr (pipes to the launcher) is gone with it, and only the child, which outlives
    them, can say which rank ended first."""
    if pid is None:
        return None
    try:
        return os.open(f"/proc/{pid}/fd/2", os.O_WRONLY | os.O_APPEND | os.O_NOCTTY)
    except OSError:
        return None


def _watch_processes(processes: Mapping[int, str], ended: list[str]) -> None:
    """Append the name of each process in ``processes`` to ``ended`` as it ends (a thread
    waiting on Linux pidfds; nothing where they are not available). Processes found ended at
    the same wake-up (the thread can be late while the run file is being written) are one
    entry, "A and B": their order is unknown."""
    import select
    import threading

    fds = {}
    for pid, name in processes.items():
        try:
            fds[os.pidfd_open(pid)] = (f"{name[:-1]}, pid {pid})" if name.endswith(")")
                                       else f"{name} (pid {pid})")
        except (AttributeError, OSError):
            return

    def wait() -> None:
        while fds:
            ready, _, _ = select.select(list(fds), [], [])
            ended.append(" and ".join(fds[fd] for fd in ready))
            for fd in ready:
                del fds[fd]
                os.close(fd)

    threading.Thread(target=wait, daemon=True).start()
