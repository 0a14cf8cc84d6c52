"""Settings of the fully nonlinear BEM wave tank (``[solvers.<name>]`` with ``type = "fnbem"``).

One frozen dataclass per table; defaults live here and nowhere else. Units SI. The geometry is
the shared wave channel of the project (tank x in [0, length], still water z = 0, bottom
z = -depth); with ``bottom = "matching"`` the tank is the upper region of a hybrid and its
bottom is the matching line z = -matching_depth.
"""

from __future__ import annotations

from dataclasses import field
from pathlib import Path
from typing import Literal

import numpy as np

from cosim import SettingsError
from cosim.config import param, resolve_path, settings_class
from cosim.signals import SignalSettings

from . import initial as _initial

MCCOWAN = 0.78
"""Height over depth of the highest solitary wave (McCowan 1894), the limit of initial.height."""


@settings_class
class Mesh:
    """Element counts of the boundary (kept fixed during a run, so N never changes)."""

    free_surface: int = param(100, doc="elements on the free surface", ge=4)
    bottom: int = param(50, doc="elements on the bottom (or on the matching line)", ge=2)
    walls: int = param(20, doc="elements on each vertical end wall (full height; for a plunger "
                       "or flap the left wall below the body gets a share by length)", ge=2)
    body: int = param(10, doc="elements on each wetted face of a plunger box", ge=2)
    wall_grading: float = param(1.0, doc="vertical walls: element length at the bottom over "
                                "element length at the free surface (geometric grading; "
                                "> 1 refines towards the surface)", ge=1.0, le=50.0)


@settings_class
class Initial:
    """The free surface at the start: still water, a linear standing wave (sloshing mode), a
    solitary wave (Boussinesq 1872) or eta and phi read from a file (solvers.fnbem.initial)."""

    kind: Literal["still", "standing", "solitary", "file"] = param(
        "still", doc="'still' water; a 'standing' wave eta = a cos(n pi x / L), phi = 0; a "
        "'solitary' wave eta = H sech^2(kappa (x - x0)) travelling in +x; or eta and phi from "
        "a 'file'")
    mode: int = param(1, doc="sloshing mode n of the standing wave", ge=1)
    amplitude: float = param(0.0, doc="standing-wave amplitude a", unit="m", ge=0.0)
    phase: Literal["crest", "flat"] = param(
        "crest", doc="standing wave: start at its 'crest' (eta = a cos(k x), phi = 0) or "
        "'flat', a quarter period earlier (eta = 0, phi = (g a / omega) C(z) cos(k x), also on "
        "a window until its phi is first set; the start of an MPS patch's 'standing_flat')")
    height: float = param(0.0, doc="solitary-wave height H above still water", unit="m",
                          ge=0.0)
    x0: float = param(0.0, doc="solitary wave: x of its crest at the start", unit="m")
    file: str = param("", doc="CSV file of x, eta, phi at the start (x increasing over the "
                      "whole free surface; relative paths from the case file's directory; "
                      "recorded absolute)")

    def check(self) -> None:
        if self.kind == "file":
            if not self.file:
                raise SettingsError("kind 'file' needs the CSV file of x, eta, phi",
                                    key="file")
            object.__setattr__(self, "file", str(resolve_path(self.file)))
        elif self.file:
            raise SettingsError(f"a file is read only with kind = 'file', the kind is "
                                f"'{self.kind}'", key="file")
        if self.phase != "crest" and self.kind != "standing":
            raise SettingsError(f"applies to kind = 'standing' only, the kind is "
                                f"'{self.kind}'", key="phase")
        if self.kind == "solitary" and self.height <= 0.0:
            raise SettingsError("a solitary wave needs a height > 0", key="height")


@settings_class
class Wavemaker:
    """The wavemaker at the left end (x = 0).

    Motion ``s(t) = amplitude ramp(t) sin(2 pi t / period)`` (cosim.waves.oscillation) with a
    start-up ramp of ``ramp_periods`` periods, or a recorded ``signal`` (cosim.signals; then
    amplitude, period and ramp_periods are not used). piston: horizontal displacement of the
    whole left wall (m); flap: rotation angle about the hinge (rad, positive moves the top
    towards +x), or with ``stroke_height > 0`` the horizontal displacement x at that height
    above the hinge (m), the angle then being ``atan(x / stroke_height)``; plunger: vertical
    displacement of a box or a wedge against the left wall (m).
    """

    kind: Literal["none", "piston", "flap", "plunger"] = param(
        "none", doc="'none' (fixed wall), 'piston', 'flap' or 'plunger'")
    amplitude: float = param(0.0, doc="motion amplitude (m; rad for a flap)", ge=0.0)
    period: float = param(1.0, doc="period of the motion", unit="s", gt=0.0)
    ramp_periods: float = param(2.0, doc="start-up ramp duration in periods", ge=0.0)
    hinge_z: float = param(-0.5, doc="flap: height of the hinge (>= the bottom)", unit="m",
                           le=0.0)
    shape: Literal["box", "wedge"] = param(
        "box", doc="plunger shape: 'box' (flat bottom at -draft, vertical face at x = width) or "
        "'wedge' (one sloping face from its apex (0, -draft) through (width, 0) at rest)")
    width: float = param(0.25, doc="plunger: box width, or the wedge face's x at z = 0 at rest",
                         unit="m", gt=0.0)
    draft: float = param(0.08, doc="plunger: depth of the box bottom or of the wedge apex at "
                         "rest", unit="m", gt=0.0)
    stroke_height: float = param(0.0, doc="flap: the motion is the horizontal displacement x "
                                 "at this height above the hinge, the angle atan(x / "
                                 "stroke_height) (0: the motion is the angle in rad)", unit="m",
                                 ge=0.0)
    signal: SignalSettings = param(SignalSettings(), doc="the motion from a recorded signal "
                                   "(file, column, scale, t_shift, lowpass, ramp) instead of "
                                   "the sinusoid")

    def check(self) -> None:
        if self.signal.file and self.kind == "none":
            raise SettingsError("a signal needs a wavemaker: set kind to 'piston', 'flap' or "
                                "'plunger'", key="signal.file")
        if self.signal.file and self.amplitude != 0.0:
            raise SettingsError("give either the sinusoid's amplitude or a signal, not both",
                                key="amplitude")
        if self.stroke_height > 0.0 and self.kind != "flap":
            raise SettingsError(f"applies to a flap only, the wavemaker is a {self.kind}",
                                key="stroke_height")


@settings_class
class Beach:
    """Absorbing beach: damping of eta and phi on the free surface over [x_start, x_end].

    ``Dphi/Dt += -nu(x) phi`` and ``Dz/Dt += -nu(x) (z - z_nu)`` with
    ``nu = strength ((x - x_start) / (x_end - x_start))^2`` (Cointe 1990; Clement 1996);
    ``z_nu`` is the nu-weighted mean of z over the beach, so that the beach conserves volume.
    """

    x_start: float = param(0.0, doc="start of the beach (x_end <= x_start: no beach)", unit="m")
    x_end: float = param(0.0, doc="end of the beach (normally the tank length)", unit="m")
    strength: float = param(3.0, doc="damping coefficient at x_end", unit="1/s", ge=0.0)


@settings_class
class Output:
    """What series() and snapshot() report."""

    gauges: tuple[float, ...] = param((), doc="x of the wave gauges (eta)", unit="m")
    line_x: tuple[float, ...] = param((), doc="x of the points sampled on the line z = -line_depth "
                                      "(phi, u_x, u_z there)", unit="m")
    line_depth: float = param(0.15, doc="depth d of the sampling line z = -d", unit="m", gt=0.0)
    wavemaker_force: bool = param(True, doc="compute the force on the wavemaker in series() "
                                  "(one extra solve for phi_t)")


@settings_class
class Window:
    """A rectangle [x0, x1] x [-depth, free surface] cut out of the fluid (the particle patch
    of a hybrid). Its sides and bottom form the Dirichlet boundary ``window``, whose phi comes
    from set_interface; the free surface runs in two pieces, from the wavemaker to x0 and
    from x1 to the far wall. Off when x0, x1 and depth are all 0."""

    x0: float = param(0.0, doc="x of the window's left side", unit="m")
    x1: float = param(0.0, doc="x of the window's right side", unit="m")
    depth: float = param(0.0, doc="depth d of the window's bottom z = -d (0: no window)",
                         unit="m", ge=0.0)
    sides: int = param(8, doc="elements on each vertical side of the window", ge=2)
    bottom: int = param(10, doc="elements on the window's bottom", ge=2)
    in_time: Literal["hold", "linear"] = param(
        "hold", doc="window phi over a step: 'hold' the phi last set, or 'linear' from the "
        "value at the step's start to the value set, taken as the step's end value")

    @property
    def on(self) -> bool:
        return self.x0 != 0.0 or self.x1 != 0.0 or self.depth != 0.0


@settings_class
class Settings:
    """Fully nonlinear 2D BEM numerical wave tank (mixed Eulerian-Lagrangian, RK4)."""

    length: float = param(5.0, doc="tank length L", unit="m", gt=0.0)
    depth: float = param(0.5, doc="still-water depth h", unit="m", gt=0.0)
    gravity: float = param(9.81, doc="gravitational acceleration", unit="m/s^2", gt=0.0)
    density: float = param(1000.0, doc="water density", unit="kg/m^3", gt=0.0)
    bottom: Literal["wall", "matching"] = param(
        "wall", doc="'wall': impermeable bottom z = -depth; 'matching': Neumann boundary "
        "'matching' at z = -matching_depth whose u_z comes from set_interface")
    matching_depth: float = param(0.15, doc="depth d of the matching line", unit="m", gt=0.0)
    matching_in_time: Literal["hold", "linear"] = param(
        "hold", doc="matching line over a step: 'hold' the u_z last set (explicit exchange), "
        "or 'linear' from the value at the step's start to the value set, taken as the "
        "step's end value (implicit coupling; second order in time)")
    time_step: Literal["fixed", "courant"] = param(
        "fixed", doc="'fixed': advance(dt) is one RK4 step; 'courant': it takes as many equal "
        "RK4 steps as keep each below max_stable_dt")
    courant: float = param(0.6, doc="max_stable_dt = courant * min(2.8 / omega_max, "
                           "ds_min / |u|_max), omega_max^2 = g pi / ds_min: the fraction of "
                           "RK4's limit for the shortest wave the mesh carries", gt=0.0, le=1.0)
    smoothing_interval: int = param(0, doc="5-point Longuet-Higgins & Cokelet smoothing of "
                                    "z and phi every this many steps (0: off)", ge=0)
    regrid_interval: int = param(0, doc="redistribute free-surface nodes evenly in x every "
                                 "this many steps (0: only when they crowd)", ge=0)
    regrid_ratio: float = param(3.0, doc="regrid when the largest over the smallest "
                                "free-surface spacing exceeds this (0: never)", ge=0.0)
    min_spacing: float = param(0.2, doc="stop when a free-surface spacing falls below this "
                               "fraction of the initial mean spacing", gt=0.0, lt=1.0)
    max_slope: float = param(2.0, doc="stop (wave breaking) when a free-surface slope "
                             "|dz/dx| exceeds this", gt=0.0)
    linear_solver: Literal["direct", "reuse"] = param(
        "reuse", doc="'direct': LU of every stage's system; 'reuse': keep an LU over stages and "
        "steps, solve by iterative refinement with it to a 1e-12 residual, renew it when "
        "that needs more than 8 iterations")
    mesh: Mesh = field(default_factory=Mesh)
    initial: Initial = field(default_factory=Initial)
    wavemaker: Wavemaker = field(default_factory=Wavemaker)
    beach: Beach = field(default_factory=Beach)
    output: Output = field(default_factory=Output)
    window: Window = field(default_factory=Window)

    @property
    def bottom_depth(self) -> float:
        """Depth of the lower boundary of the region: h, or d for a matching bottom."""
        return self.matching_depth if self.bottom == "matching" else self.depth

    def check(self) -> None:
        hb = self.bottom_depth
        if self.bottom == "matching" and self.matching_depth >= self.depth:
            raise SettingsError(f"the matching line z = -{self.matching_depth} m must lie above "
                                f"the bottom z = -{self.depth} m", key="matching_depth")
        wm = self.wavemaker
        if wm.kind == "plunger":
            if wm.width >= self.length:
                raise SettingsError(f"the plunger box ({wm.width} m wide) does not fit in the "
                                    f"tank ({self.length} m)", key="wavemaker.width")
            lowest = wm.draft + wm.amplitude
            if lowest >= hb:
                raise SettingsError(
                    f"the plunger bottom goes down to z = -{lowest:g} m (draft + amplitude), "
                    f"below the region's bottom z = -{hb:g} m", key="wavemaker.draft")
            if wm.amplitude >= wm.draft:
                raise SettingsError(
                    f"the plunger amplitude {wm.amplitude} m must stay below its draft "
                    f"{wm.draft} m (the box would leave the water)", key="wavemaker.amplitude")
        if wm.kind == "flap" and wm.hinge_z < -hb:
            raise SettingsError(f"the flap hinge z = {wm.hinge_z} m is below the region's bottom "
                                f"z = -{hb} m", key="wavemaker.hinge_z")
        if wm.kind == "flap" and wm.hinge_z > -0.05 * hb:
            raise SettingsError("the flap hinge must lie clearly below the still-water level",
                                key="wavemaker.hinge_z")
        b = self.beach
        if b.x_end > b.x_start and (b.x_start < 0 or b.x_end > self.length + 1e-12):
            raise SettingsError(f"the beach [{b.x_start}, {b.x_end}] m must lie inside the tank "
                                f"[0, {self.length}] m", key="beach")
        for i, x in enumerate(self.output.gauges):
            if not 0.0 <= x <= self.length:
                raise SettingsError(f"gauge x = {x} m is outside the tank [0, {self.length}] m",
                                    key=f"output.gauges[{i}]")
        for i, x in enumerate(self.output.line_x):
            if not 0.0 < x < self.length:
                raise SettingsError(f"line point x = {x} m is not strictly inside the tank",
                                    key=f"output.line_x[{i}]")
        d_line = self.output.line_depth
        if self.output.line_x and (d_line > hb or (d_line == hb and self.bottom != "matching")):
            # on a wall bottom the line would lie on the boundary, where Green's representation
            # is singular (a matching bottom is sampled from its own nodes instead)
            raise SettingsError(f"the sampling line z = -{d_line} m must lie above the "
                                f"region's bottom z = -{hb} m (strictly, with bottom = 'wall'); "
                                "set output.line_depth smaller", key="output.line_depth")
        if self.window.on:
            self._check_window()
        if self.initial.kind == "standing" and self.initial.amplitude >= 0.5 * hb:
            raise SettingsError("the standing-wave amplitude must be well below the depth",
                                key="initial.amplitude")
        if self.initial.kind == "solitary":
            self._check_solitary()
        if self.initial.kind == "file":
            x = np.array([self.rest_left_x, self.length])
            try:
                _initial.from_file(Path(self.initial.file), x)
            except SettingsError as exc:
                raise exc.with_prefix("initial") from None

    @property
    def rest_left_x(self) -> float:
        """x where the free surface meets the wavemaker at rest (the box's or wedge's width
        for a plunger, 0 otherwise)."""
        return self.wavemaker.width if self.wavemaker.kind == "plunger" else 0.0

    def _check_solitary(self) -> None:
        ini = self.initial
        if ini.height >= MCCOWAN * self.depth:
            raise SettingsError(f"the solitary wave's height {ini.height:g} m must be below "
                                f"{MCCOWAN} h = {MCCOWAN * self.depth:g} m (the highest "
                                "solitary wave, McCowan 1894)", key="initial.height")
        reach = _initial.solitary_extent(ini.height, self.depth)
        lo, hi = self.rest_left_x + reach, self.length - reach
        if not lo <= ini.x0 <= hi:
            left = self.rest_left_x
            fits = (f"x0 must lie in [{lo:.4g}, {hi:.4g}] m" if lo <= hi else
                    f"the free surface must be at least {2 * reach:.4g} m long")
            raise SettingsError(f"the solitary wave of height {ini.height:g} m at x0 = "
                                f"{ini.x0:g} m does not fit on the free surface [{left:g}, "
                                f"{self.length:g}] m: it decays below "
                                f"{_initial.SOLITARY_TAIL:g} H only {reach:.4g} m from its "
                                f"crest, so {fits}", key="initial.x0")

    def wavemaker_reach(self) -> float:
        """The largest x the wetted wavemaker reaches at the still-water level, m: the
        plunger's width; the piston's stroke (its amplitude, or a recorded signal's largest
        displacement); the flap's stroke at z = 0 from its angle about the hinge; 0 for a
        fixed wall."""
        wm = self.wavemaker
        if wm.kind == "plunger":
            return wm.width
        if wm.kind == "none":
            return 0.0
        if wm.signal.file:
            from cosim.signals import Signal

            sig = Signal(wm.signal)
            t = np.linspace(sig.span[0], sig.span[1], 2001)
            stroke = float(np.max(np.abs([sig(ti)[0] for ti in t])))
        else:
            stroke = wm.amplitude
        if wm.kind == "piston":
            return stroke
        if wm.stroke_height > 0.0:
            return stroke * -wm.hinge_z / wm.stroke_height
        return -wm.hinge_z * float(np.tan(stroke))

    def _check_window(self) -> None:
        w = self.window
        if self.bottom != "wall":
            raise SettingsError("a window needs bottom = 'wall' (a matching bottom with a "
                                "window is not offered)", key="window")
        if not 0.0 < w.x0 < w.x1 < self.length:
            raise SettingsError(f"the window [x0, x1] = [{w.x0:g}, {w.x1:g}] m must satisfy "
                                f"0 < x0 < x1 < length = {self.length:g} m", key="window.x0")
        if not 0.0 < w.depth < self.depth:
            raise SettingsError(f"the window's depth {w.depth:g} m must lie in (0, depth = "
                                f"{self.depth:g} m): its bottom stays above the tank's",
                                key="window.depth")
        reach = self.wavemaker_reach()
        if w.x0 <= reach:
            raise SettingsError(f"the window's left side x0 = {w.x0:g} m must lie beyond the "
                                f"wavemaker, which reaches x = {reach:.4g} m",
                                key="window.x0")
        b = self.beach
        if b.x_end > b.x_start and w.x1 >= b.x_start:
            raise SettingsError(f"the window's right side x1 = {w.x1:g} m must lie before the "
                                f"beach, which starts at x = {b.x_start:g} m", key="window.x1")
        left, right = w.x0 - reach, self.length - w.x1
        n_left, n_right = self.window_split()
        if n_left < 2 or n_right < 2:
            raise SettingsError(f"the free surface beside the window ({left:.4g} m on the "
                                f"left, {right:.4g} m on the right) gets {n_left} and "
                                f"{n_right} of mesh.free_surface = {self.mesh.free_surface} "
                                "elements; each piece needs at least 2", key="mesh.free_surface")
        for i, x in enumerate(self.output.gauges):
            if w.x0 < x < w.x1:
                raise SettingsError(f"gauge x = {x} m lies inside the window [{w.x0:g}, "
                                    f"{w.x1:g}] m, which has no fnbem free surface",
                                    key=f"output.gauges[{i}]")
        if self.output.line_depth < w.depth:
            for i, x in enumerate(self.output.line_x):
                if w.x0 <= x <= w.x1:
                    raise SettingsError(f"line point x = {x} m at z = -{self.output.line_depth}"
                                        f" m lies inside the window [{w.x0:g}, {w.x1:g}] x "
                                        f"[-{w.depth:g}, 0] m", key=f"output.line_x[{i}]")

    def window_split(self) -> tuple[int, int]:
        """Elements of the free surface left and right of the window: mesh.free_surface
        shared in proportion to the lengths at rest."""
        w = self.window
        left = w.x0 - self.rest_left_x
        right = self.length - w.x1
        n = self.mesh.free_surface
        n_left = round(n * left / (left + right))
        return n_left, n - n_left
