"""Data that crosses a boundary between two solvers."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Interface:
    """What a solver exposes on (or accepts for) one named boundary.

    Parameters
    ----------
    points : (n, 2) float array, m. Positions of the boundary points (x, z).
    normals : (n, 2) float array. Unit normals at the points, pointing out of the solver's region.
    fields : mapping name -> (n,) float array, SI units. Names in use, always in global
        components (never signed along a normal): ``phi`` (m^2/s), ``u_x``, ``u_z`` (m/s),
        ``u_n`` (m/s, along ``normals``), ``p`` (Pa), ``x``, ``z`` (m), ``ke`` (m^2/s^2, the
        kinetic head |u|^2/2 of the fluid, for a Bernoulli term in a ``combine``).
    time : s, the time the data refer to.
    """

    points: np.ndarray
    normals: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    time: float = 0.0

    def __post_init__(self) -> None:
        self.points = np.ascontiguousarray(self.points, dtype=float)
        if self.points.ndim != 2 or self.points.shape[1] != 2:
            raise ValueError(f"Interface points must have shape (n, 2), got {self.points.shape}")
        n = self.points.shape[0]
        self.normals = np.ascontiguousarray(self.normals, dtype=float)
        if self.normals.shape != (n, 2):
            raise ValueError(
                f"Interface normals must have shape ({n}, 2), got {self.normals.shape}"
            )
        fields = {}
        for name, values in self.fields.items():
            arr = np.ascontiguousarray(values, dtype=float)
            if arr.shape != (n,):
                raise ValueError(
                    f"Interface field '{name}' must have shape ({n},), got {arr.shape}"
                )
            fields[name] = arr
        self.fields = fields
        self.time = float(self.time)

    @property
    def size(self) -> int:
        return self.points.shape[0]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.fields[name]
        except KeyError:
            raise KeyError(
                f"interface has no field '{name}'; "
                f"it has: {', '.join(sorted(self.fields)) or 'none'}"
            ) from None

    def replace(
        self,
        *,
        fields: Mapping[str, np.ndarray] | None = None,
        points: np.ndarray | None = None,
        normals: np.ndarray | None = None,
        time: float | None = None,
    ) -> Interface:
        """A new interface with some parts replaced (arrays are copied)."""
        return Interface(
            points=np.array(self.points if points is None else points, dtype=float),
            normals=np.array(self.normals if normals is None else normals, dtype=float),
            fields={
                k: np.array(v, dtype=float)
                for k, v in (self.fields if fields is None else fields).items()
            },
            time=self.time if time is None else time,
        )

    def copy(self) -> Interface:
        return self.replace()
