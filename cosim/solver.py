"""The Solver contract: the one abstract class every solver plugin implements.

Lifecycle, as in preCICE's participant: ``initialize(t0)``; then per coupling step
``set_interface`` for each incoming boundary, ``advance(dt)``, ``get_interface`` for each
outgoing boundary; ``save_state``/``restore_state`` when the coupling iterates or checkpoints;
``finalize()`` at the end. A solver knows nothing about the solver on the other side of a
boundary: the coupling converts one's fields into the other's through transfer operators.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .interface import Interface

State = dict[str, Any]
"""A solver's full state: a flat mapping of names to numpy arrays, numbers or strings."""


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
