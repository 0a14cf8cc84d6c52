"""The coupling orchestrator: exchanges between solvers and the schemes that order them.

Vocabulary (after Kratos CoSimulation and preCICE): an :class:`Exchange` carries one solver's
interface on one boundary to another solver's boundary through a chain of transfer operators; a
:class:`Coupling` holds the solvers, the exchanges and a scheme, and is itself a
:class:`~cosim.solver.Solver`, so couplings nest.

Schemes (one coupling step from t to t + dt):

- ``serial`` (the seed paper's, Gauss-Seidel): solvers advance one after the other in ``order``;
  after each advance, the exchanges leaving that solver run, so a later solver already sees
  the data of the current step and an earlier one sees it in the next step.
- ``parallel`` (Jacobi): every solver advances on the data of the last step, then all exchanges
  run. Lets two MPI ranks work at the same time.
- ``implicit``: the serial sequence repeated within the step, restoring every solver's state (and
  every stateful transfer) before each repeat, until the data fed back to earlier solvers stops
  changing (residual below tolerance), with constant or Aitken relaxation of that data.

Every rank of an MPI run executes this same code in the same order; a rank advances only its own
solvers, and the :class:`Transport` moves interface data between ranks. Transfers run on the rank
of the destination solver, so results are bit for bit those of a single process.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .config import param, settings_class
from .errors import CouplingError, SettingsError
from .interface import Interface
from .solver import Boundary, Solver, State
from .transfer import Transfer


# ---------------------------------------------------------------------------------------------
class Transport:
    """Moves data between the ranks of a run. The local transport has one rank (0)."""

    rank: int = 0
    size: int = 1

    def send(self, obj: Any, dest: int) -> None:  # pragma: no cover - never called locally
        raise RuntimeError("a single-process run has no other rank to send to")

    def recv(self, source: int) -> Any:  # pragma: no cover
        raise RuntimeError("a single-process run has no other rank to receive from")

    def bcast(self, obj: Any, root: int) -> Any:
        return obj

    def gather(self, obj: Any, root: int = 0) -> list[Any] | None:
        return [obj]

    def allgather(self, obj: Any) -> list[Any]:
        return [obj]

    def barrier(self) -> None:
        pass

    def local_processes(self) -> dict[int, str]:
        """The run's processes on this host: pid -> a name such as "rank 1 (solver b)"."""
        return {}

    def announce_divergence(self, message: str) -> None:
        """Tell the other ranks that a solver here diverged: their next wait raises
        :class:`~cosim.errors.PeerDiverged`, so that every rank undoes the step and the ranks
        write the last good state together."""

    @contextmanager
    def ending(self) -> Iterator[None]:
        """The ranks write the last good state together: within this block a divergence
        announced by another rank no longer interrupts a wait (every rank is ending already);
        a rank that dies or raises still does."""
        yield


LOCAL = Transport()


# ---------------------------------------------------------------------------------------------
@dataclass
class Exchange:
    """Data from ``source`` solver's boundary to ``target`` solver's boundary.

    Parameters
    ----------
    source, target : ``(solver name, boundary name)``.
    transfers : operators applied in order to the source's interface.
    name : a label for the output (default ``"source.boundary->target.boundary"``).
    """

    source: tuple[str, str]
    target: tuple[str, str]
    transfers: list[Transfer] = field(default_factory=list)
    name: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            self.name = f"{self.source[0]}.{self.source[1]}->{self.target[0]}.{self.target[1]}"
        self.last: Interface | None = None  # what was last delivered to the target

    def apply(self, data: Interface, target: Interface, t: float) -> Interface:
        for op in self.transfers:
            data = op.apply(data, target, t)
        return data

    def save_state(self) -> dict[str, Any]:
        return {str(i): op.save_state() for i, op in enumerate(self.transfers)}

    def restore_state(self, state: Mapping[str, Any]) -> None:
        for i, op in enumerate(self.transfers):
            op.restore_state(state.get(str(i), {}))

    def diagnostics(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for op in self.transfers:
            out.update(op.diagnostics())
        return out


@settings_class
class CouplingSettings:
    """The ``[coupling]`` table of a case file."""

    scheme: Literal["serial", "parallel", "implicit"] = param(
        "serial", doc="explicit serial (the seed paper's), explicit parallel, or implicit"
    )
    order: tuple[str, ...] = param((), doc="order in which solvers advance (default: as listed)")
    tolerance: float = param(1e-8, gt=0.0, doc="implicit: relative residual of the fed-back data")
    absolute_tolerance: float = param(1e-12, ge=0.0, doc="implicit: absolute residual (RMS)")
    max_iterations: int = param(50, ge=1, doc="implicit: iterations per step")
    relaxation: Literal["constant", "aitken"] = param("aitken", doc="implicit: relaxation")
    omega: float = param(0.5, gt=0.0, le=1.0, doc="implicit: constant or initial relaxation")
    on_no_convergence: Literal["error", "continue"] = param(
        "error", doc="implicit: what to do when max_iterations is reached"
    )


@dataclass
class StepReport:
    """What one coupling step did (recorded per step in /coupling)."""

    iterations: int = 1
    residual: float = 0.0
    converged: bool = True


class Coupling(Solver):
    """Solvers, exchanges and a scheme; itself a Solver.

    Parameters
    ----------
    solvers : name -> solver instance (order of the mapping is the default advance order).
    exchanges : the exchanges between their boundaries.
    settings : :class:`CouplingSettings`.
    ranks : solver name -> MPI rank (default: all on rank 0).
    transport : moves data between ranks (default: single process).
    """

    Settings = CouplingSettings

    def __init__(
        self,
        solvers: Mapping[str, Solver],
        exchanges: Sequence[Exchange],
        settings: CouplingSettings | None = None,
        *,
        ranks: Mapping[str, int] | None = None,
        transport: Transport = LOCAL,
        name: str = "coupling",
    ) -> None:
        super().__init__(settings or CouplingSettings(), name)
        self.solvers = dict(solvers)
        self.exchanges = list(exchanges)
        self.transport = transport
        order = list(self.settings.order) or list(self.solvers)
        self.ranks = self._place(order, ranks or {})
        self._validate(order)
        self.order = order
        pos = {n: i for i, n in enumerate(order)}
        # exchanges leaving each solver, in declaration order
        self._leaving = {n: [e for e in self.exchanges if e.source[0] == n] for n in order}
        # implicit: data fed back to a solver that advanced earlier in the step (or itself)
        self._feedback = [e for e in self.exchanges if pos[e.target[0]] <= pos[e.source[0]]]
        self._omega = self.settings.omega
        self.last_report = StepReport()

    # -- set-up -------------------------------------------------------------------------------
    def _place(self, order: list[str], ranks: Mapping[str, int | None]) -> dict[str, int]:
        """Rank of each solver: as given; unplaced solvers go round-robin in advance order
        (upper on 0, lower on 1). In a single-process run every solver is local."""
        size = self.transport.size
        if size == 1:
            return {n: 0 for n in self.solvers}
        out = {}
        for i, n in enumerate(order if sorted(order) == sorted(self.solvers) else self.solvers):
            r = ranks.get(n)
            out[n] = i % size if r is None else int(r)
        return out

    def _validate(self, order: list[str]) -> None:
        unknown = [n for n in order if n not in self.solvers]
        if unknown or sorted(order) != sorted(self.solvers):
            raise SettingsError(
                f"must list each solver once; solvers: {', '.join(self.solvers)}",
                key="coupling.order",
            )
        for i, ex in enumerate(self.exchanges):
            for end, (sname, bname) in (("source", ex.source), ("target", ex.target)):
                key = f"exchange[{i}].{end}"
                if sname not in self.solvers:
                    from .config import suggest

                    raise SettingsError(
                        f"no solver '{sname}'; solvers: {', '.join(self.solvers)}",
                        key=key,
                        hint=suggest(sname, self.solvers),
                    )
                bounds = self.solvers[sname].boundaries()
                if bname not in bounds:
                    from .config import suggest

                    raise SettingsError(
                        f"solver '{sname}' has no boundary '{bname}'; it has: "
                        f"{', '.join(bounds) or 'none'}",
                        key=key,
                        hint=suggest(bname, bounds),
                    )
        for n, r in self.ranks.items():
            if not 0 <= r < self.transport.size:
                raise SettingsError(
                    f"rank {r} does not exist: this run has {self.transport.size} rank(s)",
                    key=f"solvers.{n}.rank",
                )

    def is_local(self, solver: str) -> bool:
        return self.ranks[solver] == self.transport.rank

    @property
    def local_solvers(self) -> dict[str, Solver]:
        return {n: s for n, s in self.solvers.items() if self.is_local(n)}

    # -- Solver contract ----------------------------------------------------------------------
    def initialize(self, t0: float) -> None:
        """Initialise the local solvers at t0 and run every exchange once, in order, so each
        solver starts with boundary data consistent with the others' initial states."""
        for name in self.order:
            if self.is_local(name):
                self.solvers[name].initialize(t0)
        self.time = t0
        for ex in self.exchanges:
            self._run(ex, t0, deliver=True)
        self._check_fields()

    def _check_fields(self) -> None:
        for i, ex in enumerate(self.exchanges):
            if ex.last is None:
                continue
            accepts = self.solvers[ex.target[0]].boundaries()[ex.target[1]].accepts
            extra = [f for f in ex.last.fields if f not in accepts]
            missing = [f for f in accepts if f not in ex.last.fields]
            if extra or missing:
                raise SettingsError(
                    f"delivers field(s) {', '.join(sorted(ex.last.fields)) or 'none'} but "
                    f"'{ex.target[0]}.{ex.target[1]}' accepts exactly: {', '.join(accepts)}"
                    + (
                        " (add a 'select' transfer to drop the others)"
                        if extra and not missing
                        else ""
                    ),
                    key=f"exchange[{i}]",
                )

    def advance(self, dt: float) -> None:
        scheme = self.settings.scheme
        if scheme == "serial":
            self._serial(dt)
            self.last_report = StepReport()
        elif scheme == "parallel":
            self._parallel(dt)
            self.last_report = StepReport()
        else:
            self.last_report = self._implicit(dt)
        self.time += dt

    def max_stable_dt(self) -> float:
        local = [s.max_stable_dt() for s in self.local_solvers.values()]
        values = self.transport.allgather(min(local, default=math.inf))
        return min(values)

    def boundaries(self) -> dict[str, Boundary]:
        out = {}
        for sname, solver in self.solvers.items():
            for bname, b in solver.boundaries().items():
                out[f"{sname}.{bname}"] = Boundary(f"{sname}.{bname}", b.provides, b.accepts)
        return out

    def get_interface(self, name: str) -> Interface:
        sname, bname = name.split(".", 1)
        return self.solvers[sname].get_interface(bname)

    def set_interface(self, name: str, interface: Interface) -> None:
        sname, bname = name.split(".", 1)
        self.solvers[sname].set_interface(bname, interface)

    def save_state(self) -> State:
        """State of the local solvers, the exchanges' transfers and the coupling itself."""
        state: State = {"time": self.time, "omega": self._omega}
        for n, s in self.local_solvers.items():
            state[f"solver/{n}"] = s.save_state()
        for i, ex in enumerate(self.exchanges):
            if self.is_local(ex.target[0]):
                state[f"exchange/{i}"] = {
                    "transfers": ex.save_state(),
                    "last": _interface_state(ex.last),
                }
        return state

    def restore_state(self, state: State) -> None:
        self.time = float(state["time"])
        self._omega = float(state.get("omega", self.settings.omega))
        for n, s in self.local_solvers.items():
            s.restore_state(state[f"solver/{n}"])
        for i, ex in enumerate(self.exchanges):
            if self.is_local(ex.target[0]):
                st = state[f"exchange/{i}"]
                ex.restore_state(st["transfers"])
                ex.last = _interface_from_state(st["last"])
                if ex.last is not None:
                    self.solvers[ex.target[0]].set_interface(ex.target[1], ex.last.copy())

    def finalize(self) -> None:
        for s in self.local_solvers.values():
            s.finalize()

    # -- the schemes ----------------------------------------------------------------------------
    def _run(self, ex: Exchange, t: float, *, deliver: bool) -> Interface | None:
        """Carry one exchange at time t; returns the delivered interface on the target's rank."""
        src_rank, dst_rank = self.ranks[ex.source[0]], self.ranks[ex.target[0]]
        me = self.transport.rank
        data = None
        if me == src_rank:
            data = self.solvers[ex.source[0]].get_interface(ex.source[1])
            if dst_rank != me:
                self.transport.send(data, dst_rank)
        if me != dst_rank:
            return None
        if data is None:
            data = self.transport.recv(src_rank)
        target = self.solvers[ex.target[0]].get_interface(ex.target[1])
        out = ex.apply(data, target, t)
        if deliver:
            ex.last = out
            self.solvers[ex.target[0]].set_interface(ex.target[1], out.copy())
        return out

    def _advance_local(self, name: str, dt: float) -> None:
        if self.is_local(name):
            self.solvers[name].advance(dt)

    def _serial(self, dt: float) -> None:
        t1 = self.time + dt
        for name in self.order:
            self._advance_local(name, dt)
            for ex in self._leaving[name]:
                self._run(ex, t1, deliver=True)

    def _parallel(self, dt: float) -> None:
        t1 = self.time + dt
        for name in self.order:
            self._advance_local(name, dt)
        for ex in self.exchanges:
            self._run(ex, t1, deliver=True)

    def _implicit(self, dt: float) -> StepReport:
        s = self.settings
        t1 = self.time + dt
        saved = self.save_state()
        feedback = set(id(e) for e in self._feedback)
        x_in = {id(e): e.last for e in self._feedback if self.is_local(e.target[0])}
        omega = s.omega
        r_prev: np.ndarray | None = None
        residual = math.inf
        for k in range(1, s.max_iterations + 1):
            if k > 1:
                self._restore_for_iteration(saved, x_in)
            produced: dict[int, Interface] = {}
            for name in self.order:
                self._advance_local(name, dt)
                for ex in self._leaving[name]:
                    out = self._run(ex, t1, deliver=id(ex) not in feedback)
                    if id(ex) in feedback and out is not None:
                        produced[id(ex)] = out
            # residual of the fed-back data, over all ranks
            parts = [
                (i, _flat(produced[id(e)]), _flat(x_in[id(e)]))
                for i, e in enumerate(self._feedback)
                if id(e) in produced
            ]
            gathered = [p for chunk in self.transport.allgather(parts) for p in chunk]
            gathered.sort(key=lambda p: p[0])
            new = np.concatenate([p[1] for p in gathered]) if gathered else np.zeros(0)
            old = np.concatenate([p[2] for p in gathered]) if gathered else np.zeros(0)
            r = new - old
            n = max(r.size, 1)
            residual = float(np.linalg.norm(r) / math.sqrt(n))
            scale = float(np.linalg.norm(new) / math.sqrt(n))
            if residual <= s.absolute_tolerance + s.tolerance * scale:
                self._accept(produced)
                self._omega = omega
                return StepReport(k, residual, True)
            if s.relaxation == "aitken" and r_prev is not None:
                dr = r - r_prev
                denom = float(dr @ dr)
                if denom > 0:
                    omega = -omega * float(r_prev @ dr) / denom
                    omega = float(np.clip(omega, -2.0, 2.0)) or s.omega
            r_prev = r
            # relaxed input for the next iteration, on the target ranks
            for e in self._feedback:
                if id(e) in produced:
                    cur, nxt = x_in[id(e)], produced[id(e)]
                    x_in[id(e)] = nxt.replace(
                        fields={
                            f: cur.fields[f] + omega * (nxt.fields[f] - cur.fields[f])
                            for f in nxt.fields
                        }
                    )
        if s.on_no_convergence == "error":
            raise CouplingError(
                f"implicit coupling did not converge at t = {t1:.6g} s in {s.max_iterations} "
                f"iterations (residual {residual:.3e}); raise coupling.max_iterations, lower "
                "coupling.omega or the time step"
            )
        self._accept(produced)
        return StepReport(s.max_iterations, residual, False)

    def _restore_for_iteration(self, saved: State, x_in: dict[int, Interface]) -> None:
        self.restore_state(saved)
        for e in self._feedback:
            if id(e) in x_in and x_in[id(e)] is not None:
                self.solvers[e.target[0]].set_interface(e.target[1], x_in[id(e)].copy())

    def _accept(self, produced: dict[int, Interface]) -> None:
        for e in self._feedback:
            if id(e) in produced:
                e.last = produced[id(e)]
                self.solvers[e.target[0]].set_interface(e.target[1], e.last.copy())


def _flat(iface: Interface | None) -> np.ndarray:
    if iface is None:
        return np.zeros(0)
    return (
        np.concatenate([iface.fields[k] for k in sorted(iface.fields)])
        if iface.fields
        else np.zeros(0)
    )


def _interface_state(iface: Interface | None) -> dict[str, Any]:
    if iface is None:
        return {}
    st: dict[str, Any] = {
        "points": iface.points.copy(),
        "normals": iface.normals.copy(),
        "time": iface.time,
    }
    for k, v in iface.fields.items():
        st[f"field:{k}"] = v.copy()
    return st


def _interface_from_state(st: Mapping[str, Any]) -> Interface | None:
    if not st:
        return None
    fields = {k[6:]: np.array(v) for k, v in st.items() if k.startswith("field:")}
    return Interface(np.array(st["points"]), np.array(st["normals"]), fields, float(st["time"]))
