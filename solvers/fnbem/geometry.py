"""The tank boundary at one instant: free surface, wavemaker, bottom (or matching line), far wall.

The boundary is a closed counter-clockwise polygon of straight segments in this order::

    bottom (left -> right), right wall (up), free surface (right -> left), left side (down)

where the left side is one segment (fixed wall, piston, flap face; plus the fixed wall below a
flap's hinge) or three (plunger box: vertical face, flat bottom, left wall below the box).
With a window ``[x0, x1] x [-d, free surface]`` cut out of the fluid the free surface is in two
pieces and the window's three sides lie between them::

    ..., free surface (far wall -> x1), window_right (x = x1, down), window_bottom (z = -d,
    x1 -> x0), window_left (x = x0, up), free surface (x0 -> wavemaker), left side

The free-surface state (x, z, phi) is kept left to right, the piece left of the window first;
the window's sides end at the free-surface end nodes above them.
Each segment owns its nodes; where two segments meet there is a double node (two nodes with
equal coordinates), as the shared kernel expects. Only free-surface nodes are state (they
move with the fluid); the nodes of the other segments are laid out again at every stage from
the free-surface end points and the wavemaker position, with fixed counts so that N never
changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.signals import Signal
from cosim.waves import oscillation

FIXED, TRANSLATE, ROTATE, MATCHING, FREE = "fixed", "translate", "rotate", "matching", "free"
WINDOW = "window"  # Dirichlet sides whose phi comes from set_interface
WINDOW_SEGMENTS = ("window_right", "window_bottom", "window_left")


@dataclass
class Segment:
    """One straight side of the boundary: nodes ``start:stop`` in boundary order."""

    name: str
    start: int
    stop: int
    motion: str
    normal: np.ndarray
    velocity: np.ndarray  # translation velocity (2,) m/s, or (omega, 0) rad/s for ROTATE
    acceleration: np.ndarray  # (2,) m/s^2, or (alpha, 0) rad/s^2 for ROTATE
    hinge: np.ndarray | None = None

    @property
    def index(self) -> np.ndarray:
        return np.arange(self.start, self.stop)


@dataclass
class Boundary:
    """The discretised boundary at one instant (see module docstring)."""

    nodes: np.ndarray  # (N, 2)
    elements: np.ndarray  # (M, 2) int64
    dirichlet: np.ndarray  # (N,) bool: free-surface nodes
    qn: np.ndarray  # (N,) prescribed outward normal velocity on Neumann nodes, m/s
    segments: list[Segment]
    pairs: np.ndarray  # (P, 2) int: double nodes (end of one segment, start of the next)

    def segment(self, name: str) -> Segment:
        for s in self.segments:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def fs(self) -> Segment:
        return self.segment("free_surface")

    @property
    def fs_nodes(self) -> np.ndarray:
        """Indices of the free-surface nodes, left to right (the order of the state)."""
        idx = [s.index for s in self.segments if s.motion == FREE]
        return np.concatenate(idx)[::-1] if len(idx) > 1 else idx[0][::-1]

    @property
    def free(self) -> np.ndarray:
        """(N,) bool: free-surface nodes."""
        out = np.zeros(self.nodes.shape[0], dtype=bool)
        for s in self.segments:
            if s.motion == FREE:
                out[s.start:s.stop] = True
        return out

    @property
    def window_nodes(self) -> np.ndarray:
        """Indices of the window's nodes in boundary order (right side down, bottom, left side
        up; the corners' double nodes both)."""
        return np.concatenate([self.segment(n).index for n in WINDOW_SEGMENTS])


class WavemakerMotion:
    """Motion law of the wavemaker: the ramped sinusoid (cosim.waves.oscillation) or a recorded
    signal (cosim.signals.Signal).

    For a flap with ``stroke_height`` H > 0 the law gives the horizontal displacement x at H
    above the hinge and the motion is the angle ``theta = atan(u)``, u = x / H, with
    ``theta' = u' / (1 + u^2)`` and ``theta'' = u'' / (1 + u^2) - 2 u u'^2 / (1 + u^2)^2``.

    Parameters
    ----------
    wm : the wavemaker settings (fnbem ``Wavemaker``).
    """

    def __init__(self, wm) -> None:
        self.kind = wm.kind
        self.amplitude = wm.amplitude
        self.period = wm.period
        self.ramp = wm.ramp_periods * wm.period
        self.signal = Signal(wm.signal) if wm.signal.file and wm.kind != "none" else None
        self.stroke_height = wm.stroke_height if wm.kind == "flap" else 0.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(displacement, velocity, acceleration) at t (m, or rad for a flap)."""
        if self.kind == "none":
            return 0.0, 0.0, 0.0
        if self.signal is not None:
            s, v, a = self.signal(t)
        elif self.amplitude == 0.0:
            return 0.0, 0.0, 0.0
        else:
            s, v, a = oscillation(t, self.amplitude, self.period, self.ramp)
        if self.stroke_height > 0.0:
            h = self.stroke_height
            u, du, ddu = s / h, v / h, a / h
            w = 1.0 / (1.0 + u * u)
            return math.atan(u), du * w, ddu * w - 2.0 * u * du * du * w * w
        return s, v, a


def graded(n: int, first_over_last: float) -> np.ndarray:
    """n + 1 fractions 0..1 whose n intervals grow geometrically from first to last.

    ``first_over_last`` is the ratio of the first interval to the last (1: uniform)."""
    if n < 1:
        raise ValueError("need at least one interval")
    if abs(first_over_last - 1.0) < 1e-12 or n == 1:
        return np.linspace(0.0, 1.0, n + 1)
    q = (1.0 / first_over_last) ** (1.0 / (n - 1))
    lengths = q ** np.arange(n)
    f = np.concatenate(([0.0], np.cumsum(lengths)))
    return f / f[-1]


def _line(p0, p1, fractions) -> np.ndarray:
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    return p0[None, :] + fractions[:, None] * (p1 - p0)[None, :]


class Tank:
    """Geometry and motion of the tank; lays out the boundary for given free-surface nodes.

    Parameters
    ----------
    settings : fnbem Settings.
    """

    def __init__(self, settings) -> None:
        s = settings
        self.length = s.length
        self.hb = s.bottom_depth
        self.matching = s.bottom == "matching"
        self.mesh = s.mesh
        wm = s.wavemaker
        self.kind = wm.kind
        self.motion = WavemakerMotion(wm)
        self.width = wm.width
        self.draft = wm.draft
        self.shape = wm.shape
        self.hinge_z = wm.hinge_z
        m = s.mesh
        self.window = s.window if s.window.on else None
        # free-surface nodes left of the window (all of them without one)
        self.n_left = s.window_split()[0] + 1 if self.window else m.free_surface + 1
        if self.kind == "plunger":
            below = self.hb - self.draft
            self.n_below = max(2, round(m.walls * below / self.hb))
        elif self.kind == "flap":
            above = -self.hinge_z
            self.n_flap = max(2, round(m.walls * above / self.hb))
            self.n_below = (max(2, m.walls - self.n_flap)
                            if self.hinge_z > -self.hb + 1e-9 * self.hb else 0)

    # --- wavemaker position ------------------------------------------------------------------
    def left_x(self, t: float, z: float | np.ndarray) -> float | np.ndarray:
        """x of the wetted left boundary at height z (where the free surface ends)."""
        s, _, _ = self.motion(t)
        if self.kind == "piston":
            return s + 0.0 * z
        if self.kind == "plunger" and self.shape == "wedge":
            return self.width * (z - (-self.draft + s)) / self.draft
        if self.kind == "plunger":
            return self.width + 0.0 * z
        if self.kind == "flap":
            return (z - self.hinge_z) * math.tan(s)
        return 0.0 * z

    def wetted_bottom_z(self, t: float) -> float:
        """Height of the lowest point of the wetted wavemaker face (box bottom, wedge apex,
        flap hinge), below which the free surface must never come; -inf for a wall/piston."""
        s, _, _ = self.motion(t)
        if self.kind == "plunger":
            return -self.draft + s
        if self.kind == "flap":
            return self.hinge_z
        return -math.inf

    def rest_left_x(self) -> float:
        return self.width if self.kind == "plunger" else 0.0

    def rest_surface_x(self, t: float) -> np.ndarray:
        """x of the free-surface nodes spaced evenly (on each piece beside a window), left to
        right, with the wavemaker's end at its still-water position at t."""
        x_left = self.left_x(t, 0.0)
        n = self.mesh.free_surface
        if self.window is None:
            return np.linspace(x_left, self.length, n + 1)
        w = self.window
        return np.concatenate((np.linspace(x_left, w.x0, self.n_left),
                               np.linspace(w.x1, self.length, n + 2 - self.n_left)))

    def pieces(self) -> list[slice]:
        """Slices of the left-to-right free-surface state, one per piece."""
        if self.window is None:
            return [slice(None)]
        return [slice(0, self.n_left), slice(self.n_left, None)]

    def snap_ends(self, t: float, x: np.ndarray, z: np.ndarray) -> None:
        """Put the free-surface end nodes (left-to-right arrays) exactly on the end walls
        (and on the window's sides)."""
        x[-1] = self.length
        if self.window is not None:
            x[self.n_left - 1] = self.window.x0
            x[self.n_left] = self.window.x1
        if self.kind == "flap":
            # project the end node onto the flap line through the hinge
            s, _, _ = self.motion(t)
            d = np.array([math.sin(s), math.cos(s)])
            r = np.array([x[0], z[0] - self.hinge_z])
            along = float(r @ d)
            x[0], z[0] = along * d[0], self.hinge_z + along * d[1]
        else:
            x[0] = float(self.left_x(t, z[0]))

    # --- boundary ------------------------------------------------------------------------------
    def boundary(self, t: float, x: np.ndarray, z: np.ndarray,
                 matching_qn: np.ndarray | None = None) -> Boundary:
        """The boundary at time t with free-surface nodes (x, z) given left to right.

        ``matching_qn``: outward normal velocity on the matching-line nodes (bottom='matching').
        """
        m = self.mesh
        L, hb = self.length, self.hb
        s, v, a = self.motion(t)
        zero = np.zeros(2)
        pieces: list[tuple[str, np.ndarray, str, np.ndarray, np.ndarray, np.ndarray | None]] = []
        # bottom
        xb0 = s if self.kind == "piston" else 0.0
        bottom_name = "matching" if self.matching else "bottom"
        pts = _line((xb0, -hb), (L, -hb), np.linspace(0, 1, m.bottom + 1))
        pieces.append((bottom_name, pts, MATCHING if self.matching else FIXED, zero, zero, None))
        # right wall, graded finer towards the surface
        pts = _line((L, -hb), (L, z[-1]), graded(m.walls, m.wall_grading))
        pieces.append(("right_wall", pts, FIXED, zero, zero, None))
        # free surface, right to left
        if self.window is None:
            pts = np.column_stack((x[::-1], z[::-1]))
            pieces.append(("free_surface", pts, FREE, zero, zero, None))
        else:
            pieces.extend(self._window_pieces(x, z))
        # left side, top to bottom
        ztop = z[0]
        if self.kind in ("none", "piston"):
            pts = _line((x[0], ztop), (xb0, -hb), graded(m.walls, 1.0 / m.wall_grading))
            vel = np.array([v, 0.0]) if self.kind == "piston" else zero
            acc = np.array([a, 0.0]) if self.kind == "piston" else zero
            pieces.append(("wavemaker" if self.kind == "piston" else "left_wall", pts,
                           TRANSLATE if self.kind == "piston" else FIXED, vel, acc, None))
        elif self.kind == "plunger":
            zb = -self.draft + s
            W = self.width
            vel = np.array([0.0, v])
            acc = np.array([0.0, a])
            if self.shape == "wedge":
                # one sloping face from the surface down to the apex on the left wall
                pieces.append(("wavemaker", _line((x[0], ztop), (0.0, zb),
                                                  np.linspace(0, 1, 2 * m.body + 1)),
                               TRANSLATE, vel, acc, None))
            else:
                pieces.append(("wavemaker", _line((W, ztop), (W, zb),
                                                  np.linspace(0, 1, m.body + 1)),
                               TRANSLATE, vel, acc, None))
                pieces.append(("wavemaker_bottom",
                               _line((W, zb), (0.0, zb), np.linspace(0, 1, m.body + 1)),
                               TRANSLATE, vel, acc, None))
            pieces.append(("left_wall", _line((0.0, zb), (0.0, -hb),
                                              np.linspace(0, 1, self.n_below + 1)),
                           FIXED, zero, zero, None))
        elif self.kind == "flap":
            hinge = np.array([0.0, self.hinge_z])
            pts = _line((x[0], ztop), hinge, np.linspace(0, 1, self.n_flap + 1))
            pieces.append(("wavemaker", pts, ROTATE, np.array([v, 0.0]), np.array([a, 0.0]),
                           hinge))
            if self.n_below:
                pieces.append(("left_wall", _line(hinge, (0.0, -hb),
                                                  np.linspace(0, 1, self.n_below + 1)),
                               FIXED, zero, zero, None))
        else:  # pragma: no cover - settings validate the kind
            raise ValueError(self.kind)
        return assemble_boundary(pieces, matching_qn)

    def _window_pieces(self, x, z) -> list:
        """The free surface right of the window, the window's three sides, the free surface
        left of it (boundary order)."""
        w, k, m = self.window, self.n_left, self.window
        zero = np.zeros(2)
        right = np.column_stack((x[:k - 1:-1], z[:k - 1:-1]))
        left = np.column_stack((x[k - 1::-1], z[k - 1::-1]))
        side = np.linspace(0, 1, m.sides + 1)
        return [
            ("free_surface_right", right, FREE, zero, zero, None),
            ("window_right", _line((w.x1, z[k]), (w.x1, -w.depth), side), WINDOW, zero, zero,
             None),
            ("window_bottom", _line((w.x1, -w.depth), (w.x0, -w.depth),
                                    np.linspace(0, 1, m.bottom + 1)), WINDOW, zero, zero, None),
            ("window_left", _line((w.x0, -w.depth), (w.x0, z[k - 1]), side), WINDOW, zero, zero,
             None),
            ("free_surface_left", left, FREE, zero, zero, None),
        ]


def assemble_boundary(pieces, matching_qn=None) -> Boundary:
    """Join segment point lists into nodes, elements, double-node pairs and Neumann data."""
    nodes, elements, segments = [], [], []
    start = 0
    for name, pts, motion, vel, acc, hinge in pieces:
        n = pts.shape[0]
        d = pts[-1] - pts[0]
        length = math.hypot(d[0], d[1])
        normal = np.array([d[1], -d[0]]) / length if length > 0 else np.zeros(2)
        segments.append(Segment(name, start, start + n, motion, normal, np.array(vel, float),
                                np.array(acc, float), hinge))
        nodes.append(pts)
        k = np.arange(start, start + n - 1)
        elements.append(np.column_stack((k, k + 1)))
        start += n
    nodes = np.ascontiguousarray(np.vstack(nodes))
    elements = np.ascontiguousarray(np.vstack(elements).astype(np.int64))
    nn = nodes.shape[0]
    dirichlet = np.zeros(nn, dtype=bool)
    qn = np.zeros(nn)
    pairs = []
    for i, seg in enumerate(segments):
        idx = seg.index
        nxt = segments[(i + 1) % len(segments)]
        pairs.append((seg.stop - 1, nxt.start))
        if seg.motion in (FREE, WINDOW):
            dirichlet[idx] = True
        elif seg.motion == TRANSLATE:
            qn[idx] = seg.velocity @ seg.normal
        elif seg.motion == ROTATE:
            r = nodes[idx] - seg.hinge[None, :]
            omega = seg.velocity[0]
            # velocity of a point r from the hinge: omega (r_z, -r_x)
            qn[idx] = omega * (r[:, 1] * seg.normal[0] - r[:, 0] * seg.normal[1])
        elif seg.motion == MATCHING and matching_qn is not None:
            qn[idx] = matching_qn
    return Boundary(nodes, elements, dirichlet, qn, segments, np.array(pairs, dtype=np.int64))


def d_ds(x: np.ndarray, z: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Derivative of nodal values f along the polyline (x, z) with respect to arc length.

    Second-order three-point differences on the chord-length parameter (one-sided at the
    ends)::

        f'_j = -h2/(h1 (h1+h2)) f_{j-1} + (h2-h1)/(h1 h2) f_j + h1/(h2 (h1+h2)) f_{j+1}

    Parameters
    ----------
    x, z : (n,) node coordinates (n >= 3), m.
    f : (n,) or (k, n) nodal values.
    """
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(z)))))
    return d_dt(s, f)


def d_dt(s: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Derivative of f with respect to a monotone parameter s (three-point, second order)."""
    f = np.asarray(f, dtype=float)
    h = np.diff(s)
    out = np.empty_like(f)
    h1, h2 = h[:-1], h[1:]
    fm, f0, fp = f[..., :-2], f[..., 1:-1], f[..., 2:]
    out[..., 1:-1] = (-h2 / (h1 * (h1 + h2)) * fm + (h2 - h1) / (h1 * h2) * f0
                      + h1 / (h2 * (h1 + h2)) * fp)
    a, b = h[0], h[1]
    out[..., 0] = (-(2 * a + b) / (a * (a + b)) * f[..., 0] + (a + b) / (a * b) * f[..., 1]
                   - a / (b * (a + b)) * f[..., 2])
    a, b = h[-1], h[-2]
    out[..., -1] = ((2 * a + b) / (a * (a + b)) * f[..., -1] - (a + b) / (a * b) * f[..., -2]
                    + a / (b * (a + b)) * f[..., -3])
    return out


def d2_dt2(s: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Second derivative of f with respect to s (three-point; ends copy their neighbour)."""
    h = np.diff(s)
    h1, h2 = h[:-1], h[1:]
    out = np.empty_like(f)
    out[1:-1] = 2.0 * (f[:-2] / (h1 * (h1 + h2)) - f[1:-1] / (h1 * h2)
                       + f[2:] / (h2 * (h1 + h2)))
    out[0] = out[1]
    out[-1] = out[-2]
    return out
