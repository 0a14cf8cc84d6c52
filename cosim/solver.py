"""The Solver contract: the one abstract class every solver plugin implements.

Lifecycle, as in preCICE's participant: ``initialize(t0)``; then per coupling step
``set_interface`` for each incoming boundary, ``advance(dt)``, ``get_interface`` for each
outgoing boundary; ``save_state``/``restore_state`` when the coupling iterates or checkpoints;
``finalize()`` at the end. A solver knows nothing about the solver on the other side of a
boundary: the coupling converts one's fields into the other's through transfer operators.

Three optional class methods describe a case before anything is built, from the settings
alone (``cosim check`` uses them): :meth:`Solver.geometry` (where the domain, its coupling
boundaries and its gauges, probes and moving parts lie), :meth:`Solver.estimate` (how many
particles or elements and how many bytes the solver will hold) and
:meth:`Solver.recorded_inputs` (the times that recorded inputs, such as a measured wavemaker
signal, cover).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .interface import Interface

State = dict[str, Any]
"""A solver's full state: a flat mapping of names to numpy arrays, numbers or strings."""


@dataclass(frozen=True)
class Extent:
    """Where a part of a solver's domain lies at rest, in the case's frame (x along the tank,
    z up, still water at z = 0), m.

    Parameters
    ----------
    what : a few words for messages, e.g. ``"the matching row"``, ``"gauge 2"``.
    x, z : (low, high) ranges; a horizontal line has ``z[0] == z[1]``, a gauge (which samples
        a whole column) ``z = (-inf, inf)``.
    keys : the settings key (relative to the solver's table) and its value that place each
        edge, by edge name ``"x0"``, ``"x1"``, ``"z0"``, ``"z1"`` (messages name them).
    points : a coupling boundary's x of its interface points at rest, in order of x (empty if
        not known or not a boundary).
    clearance : how far above the domain's bottom the part must stay, m (e.g. a particle
        layer between a plunger's bottom and the particle layer's bottom).
    """

    what: str
    x: tuple[float, float]
    z: tuple[float, float]
    keys: Mapping[str, tuple[str, float]] = field(default_factory=dict)
    points: tuple[float, ...] = ()
    clearance: float = 0.0


@dataclass(frozen=True)
class Geometry:
    """A solver's geometry from its settings (:meth:`Solver.geometry`).

    Parameters
    ----------
    resolution : the solver's length scale, m (particle spacing, shortest element); positions
        that must agree between solvers are compared to a small fraction of it.
    domain : the region the solver discretises (for an MPS, its particle layer).
    boundaries : coupling boundary name -> its extent (the boundaries of :meth:`boundaries`).
    inside : gauges, probes, bodies and wavemakers, each of which must lie in ``domain``.
    """

    resolution: float
    domain: Extent
    boundaries: Mapping[str, Extent] = field(default_factory=dict)
    inside: tuple[Extent, ...] = ()


@dataclass(frozen=True)
class Estimate:
    """The size of a solver before it is built (:meth:`Solver.estimate`).

    Parameters
    ----------
    count : number of particles or elements.
    unit : what ``count`` counts (``"particles"``, ``"elements"``).
    bytes : estimated peak memory of the solver's state and work arrays, B.
    """

    count: int
    unit: str
    bytes: float


@dataclass(frozen=True)
class RecordedInput:
    """A recorded input of a solver (a wavemaker signal read from a file) and the run's times
    it covers (:meth:`Solver.recorded_inputs`).

    Parameters
    ----------
    what : a few words for messages, e.g. ``"the wavemaker signal /path/1061.csv"``.
    t : (first, last) time of the run the record covers, s.
    key : the settings key (relative to the solver's table) that names the record.
    """

    what: str
    t: tuple[float, float]
    key: str


@dataclass(frozen=True)
class Boundary:
    """A named boundary of a solver and the interface fields it provides and accepts."""

    name: str
    provides: tuple[str, ...] = ()
    accepts: tuple[str, ...] = ()


class Solver(abc.ABC):
    """Abstract base of every solver.

    Subclasses set ``Settings`` (a frozen dataclass built by :func:`cosim.config.build_settings`)
    and implement the abstract methods. ``self.time`` is the time of the current state, s.

    Parameters
    ----------
    settings : an instance of ``cls.Settings``.
    name : the solver's name in the case (e.g. ``"upper"``); used in messages and output.
    """

    Settings: ClassVar[type]
    version: ClassVar[str] = "0"

    def __init__(self, settings: Any, name: str = "") -> None:
        self.settings = settings
        self.name = name or type(self).__name__
        self.time = 0.0

    # --- lifecycle -------------------------------------------------------------------------
    @abc.abstractmethod
    def initialize(self, t0: float) -> None:
        """Build the initial state at time ``t0`` (s)."""

    @abc.abstractmethod
    def advance(self, dt: float) -> None:
        """Move the state from ``self.time`` to ``self.time + dt`` using the interface data set
        last; on an invalid state raise :class:`cosim.errors.SolverDiverged`."""

    def finalize(self) -> None:
        """Release resources at the end of a run. Default: nothing."""

    def max_stable_dt(self) -> float:
        """The largest time step (s) the solver admits in its current state. Default: inf."""
        return math.inf

    # --- description before a run (cosim check) --------------------------------------------
    @classmethod
    def geometry(cls, settings: Any) -> Geometry | None:
        """The domain, coupling boundaries, gauges and moving parts of a solver with these
        settings, computed without building it. Default: None (nothing to cross-check)."""
        return None

    @classmethod
    def estimate(cls, settings: Any) -> Estimate | None:
        """Particle or element count and memory of a solver with these settings, computed
        without building it (building is what runs out of memory). Default: None (unknown)."""
        return None

    @classmethod
    def recorded_inputs(cls, settings: Any) -> tuple[RecordedInput, ...]:
        """The recorded inputs of a solver with these settings and the times each covers; a
        case that runs outside them is an error of ``cosim check`` and ``cosim run``.
        Default: none."""
        return ()

    # --- interfaces ------------------------------------------------------------------------
    @abc.abstractmethod
    def boundaries(self) -> Mapping[str, Boundary]:
        """The named boundaries this solver can couple on."""

    @abc.abstractmethod
    def get_interface(self, name: str) -> Interface:
        """What the solver provides on boundary ``name`` at ``self.time``."""

    @abc.abstractmethod
    def set_interface(self, name: str, interface: Interface) -> None:
        """Boundary data for boundary ``name`` to be used by the next ``advance``."""

    # --- state -----------------------------------------------------------------------------
    @abc.abstractmethod
    def save_state(self) -> State:
        """A copy of the full state (enough to continue bit for bit after restore_state)."""

    @abc.abstractmethod
    def restore_state(self, state: State) -> None:
        """Put back a state returned by save_state (also one read from a checkpoint)."""

    # --- output ----------------------------------------------------------------------------
    def snapshot(self) -> dict[str, np.ndarray]:
        """Point data for the output file: ``"points"`` (n, 2) plus fields of length n.

        Default: no snapshot (an empty dict)."""
        return {}

    def series(self) -> dict[str, float | np.ndarray]:
        """Scalar (or small fixed-size array) probes recorded at every output time.
        Default: none."""
        return {}

    def field_info(self) -> Mapping[str, tuple[str, str]]:
        """Units and a one-line description of every name the solver outputs: its snapshot
        fields, its series and the fields its boundaries provide and accept.

        ``name -> (units, description)``; units in SI as text (``"m"``, ``"Pa"``,
        ``"m^2/s"``, ``"rad"``, ``"1"`` for a dimensionless number or a flag). They become the
        ``units`` and ``description`` attributes of the run file's datasets. Default: nothing
        declared; the run file then records ``units = "unknown"`` and no description."""
        return {}

    # --- helpers for subclasses ------------------------------------------------------------
    def _boundary(self, name: str) -> Boundary:
        bounds = self.boundaries()
        if name not in bounds:
            from .config import suggest

            hint = suggest(name, bounds)
            raise KeyError(
                f"solver '{self.name}' has no boundary '{name}'; it has: "
                f"{', '.join(bounds) or 'none'}" + (f" (did you mean '{hint}'?)" if hint else "")
            )
        return bounds[name]
