"""Settings of the MPS solver: the ``[solvers.<name>]`` table of a case and its sub-tables.

The matching row's settings live in ``matching.py``, the floating body's in ``body.py``. The
table in ``solvers/mps/README.md`` is generated from the docs given here
(``python docs/settings_table.py mps --update solvers/mps/README.md``).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from cosim import SettingsError
from cosim.config import param, settings_class
from cosim.signals import SignalSettings

from . import body as B  # BODY: floating rigid body
from .matching import MatchingSettings


@settings_class
class TankSettings:
    """Rectangular tank: x in [0, length], still water z = water_level; bottom at z = -depth."""

    length: float = param(1.0, doc="tank length (inner, wall to wall)", unit="m", gt=0)
    depth: float = param(0.5, doc="z = -depth is the bottom wall, or the matching row when "
                         "bottom = 'matching'", unit="m", gt=0)
    water_level: float = param(0.0, doc="initial free surface z", unit="m")
    water_x0: float = param(0.0, doc="left end of the initial water", unit="m", ge=0)
    water_x1: float = param(-1.0, doc="right end of the initial water (< 0: the tank length)",
                            unit="m")
    wall_height: float = param(0.2, doc="height of the walls above the initial free surface",
                               unit="m", gt=0)
    bottom: Literal["wall", "matching"] = param(
        "wall", doc="'wall': fixed bottom; 'matching': a row of particles on z = -depth moving "
        "vertically with the velocity given by set_interface('matching', ...) (the hybrid's "
        "upper region; the end walls move vertically with it)")
    sides: Literal["wall", "matching"] = param(
        "wall", doc="'matching' (with bottom = 'matching'): the end walls are matching "
        "columns on x = 0 and x = length too, moving with the u_x, u_z given there (a particle "
        "patch; solvers/mps/README.md)")


@settings_class
class WavemakerSettings:
    """Prescribed-motion wavemaker at the left end; motion s(t) = cosim.waves.oscillation."""

    kind: Literal["none", "plunger", "piston", "flap"] = param(
        "none", doc="'plunger': a box x in [0, plunger_width], bottom at plunger_draft below "
        "the still water, moving vertically; 'piston': the left wall moving horizontally; "
        "'flap': the left wall rotating about its foot (amplitude in rad)")
    amplitude: float = param(0.03, doc="motion amplitude (m; rad for the flap)", ge=0)
    period: float = param(1.0, doc="motion period", unit="s", gt=0)
    ramp_periods: float = param(2.0, doc="start-up ramp duration in periods", ge=0)
    plunger_width: float = param(0.25, doc="plunger box width", unit="m", gt=0)
    plunger_draft: float = param(0.08, doc="depth of the plunger's flat bottom at rest",
                                 unit="m", gt=0)


@settings_class
class SwaySettings:
    """Forced horizontal motion of the whole tank X(t): the sinusoid ``oscillation(t,
    amplitude, period, ramp)`` (cosim.waves), or a recorded displacement ``signal``
    (cosim.signals; X'' is its spline's second derivative). Computed in the tank frame with
    the inertial acceleration -X''(t)."""

    amplitude: float = param(0.0, doc="sway amplitude (0: no motion)", unit="m", ge=0)
    period: float = param(1.0, doc="sway period", unit="s", gt=0)
    ramp_periods: float = param(0.0, doc="start-up ramp in periods", ge=0)
    cycles: float = param(0.0, doc="stop the motion after this many periods (0: never); "
                          "a whole number after the ramp stops it where the acceleration is "
                          "zero (free sloshing afterwards)", ge=0)
    signal: SignalSettings = param(SignalSettings(), doc="the displacement X(t) from a "
                                   "recorded signal (file, column, scale, t_shift, lowpass, "
                                   "ramp) instead of the sinusoid; amplitude must then be 0")
    start: Literal["tank", "lab"] = param(
        "tank", doc="the fluid at the start: 'tank' at rest in the tank (moving with it at "
        "X'(0)); 'lab' at rest in the laboratory (tank-frame velocity -X'(0)), as when a tank "
        "at rest starts moving at X'(0), e.g. X = A sin(omega t) without a ramp")

    def check(self) -> None:
        if self.signal.file and self.amplitude != 0.0:
            raise SettingsError("give either the sinusoid's amplitude or a signal, not both",
                                key="amplitude")
        if self.signal.file and self.cycles != 0.0:
            raise SettingsError("applies to the sinusoid only; end a recorded signal's motion "
                                "in its file", key="cycles")


@settings_class
class InitialSettings:
    """The fluid's motion at the start: at rest, or a linear standing wave (sloshing mode n)
    ``eta = amplitude cos(k x) sin(omega t)``, ``k = n pi / L``, ``omega^2 = g k tanh(k h)``,
    started at t = 0, its flat phase, with the velocity of its potential
    ``phi = (g a / omega) cos(k x) cosh(k (z + h)) / cosh(k h) cos(omega t)``: a lattice holds
    no curved surface without a staircase of whole particles or a density error (which the
    pressure solve would undo), so the wave starts flat and reaches its crest a quarter period
    later (fnbem's ``initial.kind = "standing"`` starts at the crest)."""

    kind: Literal["still", "standing_flat"] = param(
        "still", doc="'still': the fluid at rest (in the tank); 'standing_flat': the velocity "
        "of a linear standing wave at its flat phase (free-decay tests)")
    mode: int = param(1, doc="sloshing mode n of the standing wave", ge=1)
    amplitude: float = param(0.0, doc="standing-wave amplitude a (the crest a quarter period "
                             "after the start)", unit="m", ge=0)
    tank_length: float = param(0.0, doc="a patch (tank.sides = 'matching'): the length L of "
                               "the tank the wave stands in (0: this tank's)", unit="m", ge=0)
    tank_depth: float = param(0.0, doc="a patch: that tank's water depth h (0: this tank's)",
                              unit="m", ge=0)
    x_offset: float = param(0.0, doc="a patch: the x in that tank of this tank's x = 0 (the "
                            "window's x0)", unit="m")


@settings_class
class DampingSettings:
    """Damping zone (docs/references.md, MPS): each step ``u *= max(0, 1 - dt R x_rel^2)``, x_rel
    from 0 at x_start to 1 at x_end."""

    x_start: float = param(0.0, doc="start of the zone (x_end <= x_start: no zone)", unit="m")
    x_end: float = param(0.0, doc="end of the zone", unit="m")
    strength: float = param(10.0, doc="R", unit="1/s", ge=0)


@settings_class
class Settings:
    """Settings of the 2D MPS solver (all SI). The formulas: ``solvers/mps/README.md``."""

    dp: float = param(0.01, doc="particle spacing", unit="m", gt=0)
    rho: float = param(1000.0, doc="density", unit="kg/m^3", gt=0)
    nu: float = param(1e-6, doc="kinematic viscosity", unit="m^2/s", ge=0)
    g: float = param(9.81, doc="gravity (acts in -z)", unit="m/s^2", ge=0)
    formulation: Literal["plain", "lownoise"] = param(
        "lownoise", doc="'lownoise': corrected gradient (Khayyer & Gotoh 2011), higher-order "
        "Laplacian (Khayyer & Gotoh 2010), mixed divergence/density source (Tanaka & Masunaga "
        "2010); 'plain': Koshizuka & Oka (1996), for comparing with their MPS (it is not quiet "
        "in still water)")
    repulsion_floor: float = param(8.0, doc="lownoise: lower bound of the short-range "
                                   "repulsion's pressure scale, in rho g dp (it sets the "
                                   "repulsion in still water and on the free surface)", ge=0)
    shifting: float = param(0.0, doc="particle-shifting coefficient D: displacement -D L sum "
                            "(dp/r)^2 e_ij per sub-step off the free surface (0: off)",
                            ge=0, le=0.05)
    shifting_scale: Literal["spacing", "displacement"] = param(
        "spacing", doc="the length L of shifting: 'spacing' dp; 'displacement' the sub-step's "
        "largest fluid displacement max|u| dt (Xu, Stansby & Laurence 2009)")
    re_n: float = param(2.1, doc="radius for number density and gradient, in dp", gt=1, le=4)
    re_lap: float = param(3.1, doc="radius for the Laplacian, in dp", gt=1, le=4.5)
    density_time: float = param(
        0.0, doc="lownoise: if > 0, the density term's weight is (dt/tau)^2, tau = "
        "density_time sqrt(dp/g), or gamma_mixed (dt max|u| / courant dp)^2 if larger (fast "
        "flow), capped at 1", ge=0)
    gamma_mixed: float = param(0.05, doc="lownoise: weight of the density term of the mixed "
                               "source (with density_time > 0: its weight at the Courant "
                               "limit)", ge=0, le=1)
    sound_speed: float = param(
        0.0, doc="artificial sound speed c_s of a weakly compressible PPE (Ikeda et al. 2001; "
        "0: off): an impact's pressure rises at the acoustic rate, to about rho c_s du",
        unit="m/s", ge=0)
    wall_slip: bool = param(
        False, doc="lownoise: free-slip walls in the velocity divergence (of a fluid-wall "
        "pair's relative velocity only the part along the wall's normal counts)")
    courant: float = param(0.2, doc="sub-step dt <= courant dp / max|u|", gt=0, le=1)
    dt_max: float = param(1e-3, doc="largest sub-step", unit="s", gt=0)
    cg_rtol: float = param(1e-6, doc="relative residual of the pressure solve", gt=0, lt=1)
    cg_maxiter: int = param(300, doc="CG iteration limit (not converged: SolverDiverged)", gt=0)
    amg_blocks: int = param(1, doc="Gauss-Seidel blocks of the AMG cycle's finest level, run "
                            "on as many numba threads; the result depends on this number, not "
                            "on the thread count (1: the plain sweep)", ge=1, le=64)
    skin: float = param(0.3, doc="Verlet skin of the neighbour list, in dp", ge=0)
    tank: TankSettings = param(TankSettings(), doc="tank geometry")
    wavemaker: WavemakerSettings = param(WavemakerSettings(), doc="wavemaker")
    sway: SwaySettings = param(SwaySettings(), doc="forced tank motion")
    initial: InitialSettings = param(InitialSettings(), doc="the fluid's motion at the start "
                                     "(still or a standing wave)")
    damping: DampingSettings = param(DampingSettings(), doc="damping zone")
    matching: MatchingSettings = param(MatchingSettings(), doc="matching row's pressure "
                                       "(hybrid; see solvers/mps/matching.py)")
    body: B.BodySettings = param(B.BodySettings(), doc="floating rigid body (see "
                                 "solvers/mps/body.py)")
    gauges: tuple[float, ...] = param((), doc="x of wave gauges (free-surface elevation)",
                                      unit="m")
    probes: tuple[tuple[float, float], ...] = param(
        (), doc="(x, z) of pressure probes (mean pressure of the fluid/wall particles within "
        "re_n dp; on a wall put z on the wall's fluid side)", unit="m")
    jitter: float = param(
        0.0, doc="random start-up displacement of every fluid particle, uniform in "
        "+-jitter/2 dp in x and z, for ensembles of runs (0: the exact lattice)",
        ge=0, lt=0.5)
    seed: int = param(0, doc="seed of the random generator of jitter", ge=0)
    probe_sample: Literal["mean", "end"] = param(
        "mean", doc="what the series 'probe_p' records per coupling step: 'mean' the probes' "
        "pressure averaged over its sub-steps, 'end' the value after the last sub-step")

    def check(self) -> None:
        t = self.tank
        x1 = t.length if t.water_x1 < 0 else t.water_x1
        if x1 > t.length + 1e-12 or x1 <= t.water_x0:
            raise SettingsError(f"water must lie in [0, {t.length}] m with water_x0 < water_x1, "
                                f"got [{t.water_x0}, {x1}]", key="tank.water_x1")
        if t.water_level <= -t.depth + 2 * self.dp:
            raise SettingsError(f"water level {t.water_level} m leaves less than two particle "
                                f"layers above the bottom z = {-t.depth} m", key="tank.water_level")
        def spacings(value: float, key: str, what: str, half: bool = False) -> None:
            # The lattice fills whole cells of side dp: a size that is not a whole number of
            # spacings (half-integer for the fluid above a matching row) would be rounded
            # silently, e.g. the free surface put up to one spacing low.
            n = value / self.dp - (0.5 if half else 0.0)
            if abs(n - round(n)) > 1e-6:
                lo, hi = (np.floor(n) + (0.5 if half else 0.0)) * self.dp, \
                    (np.ceil(n) + (0.5 if half else 0.0)) * self.dp
                raise SettingsError(
                    f"{what} = {value:g} m is {value / self.dp:g} particle spacings of dp = "
                    f"{self.dp:g} m; it must be a whole number{' plus a half' if half else ''} "
                    f"(e.g. {lo:.6g} or {hi:.6g} m), or the lattice would round it", key=key)

        spacings(t.length, "tank.length", "tank length")
        # fluid cells stand on the bottom wall's face (whole spacings), or start one spacing
        # above the matching row's centre on z = -depth (a whole number plus a half)
        spacings(t.depth + t.water_level, "tank.water_level",
                 "the water depth (depth + water_level)", half=t.bottom == "matching")
        if t.length < 4 * self.dp:
            raise SettingsError("tank shorter than 4 particle spacings", key="tank.length")
        if self.re_lap < self.re_n:
            raise SettingsError("re_lap must be >= re_n", key="re_lap")
        w = self.wavemaker
        if w.kind == "plunger" and w.plunger_width >= t.length:
            raise SettingsError("the plunger box is wider than the tank",
                                key="wavemaker.plunger_width")
        if w.kind != "none" and t.bottom == "matching" and w.kind != "plunger":
            raise SettingsError("piston/flap need a fixed bottom; use a plunger with a matching "
                                "bottom", key="wavemaker.kind")
        d = self.damping
        if d.x_end > d.x_start and (d.x_start < 0 or d.x_end > t.length):
            raise SettingsError("damping zone must lie inside the tank", key="damping.x_end")
        if self.density_time > 0 and self.g == 0:
            raise SettingsError("density_time is in units of sqrt(dp/g) and needs g > 0",
                                key="density_time")
        w0 = self.initial
        if w0.kind == "standing_flat" and t.sides != "matching" and (
                t.bottom != "wall" or t.water_x0 > 0 or x1 < t.length - 1e-12):
            raise SettingsError("a standing wave needs the water over the whole tank on a "
                                "fixed bottom (tank.water_x0 = 0, water_x1 < 0, bottom = "
                                "'wall'), or a patch (tank.sides = 'matching')",
                                key="initial.kind")
        if (w0.tank_length or w0.tank_depth or w0.x_offset) and not (
                w0.kind == "standing_flat" and t.sides == "matching"):
            raise SettingsError("places a patch in the standing wave's tank: only with "
                                "kind = 'standing_flat' and tank.sides = 'matching'",
                                key="initial.tank_length")
        if w0.kind == "standing_flat" and t.sides == "matching":
            length = w0.tank_length or t.length
            if w0.x_offset < -1e-12 or w0.x_offset + t.length > length + 1e-12:
                raise SettingsError(f"the patch [{w0.x_offset:g}, {w0.x_offset + t.length:g}] "
                                    f"m must lie in the wave's tank [0, {length:g}] m",
                                    key="initial.x_offset")
            if w0.tank_depth and w0.tank_depth < t.depth + t.water_level:
                raise SettingsError(f"the wave's water depth {w0.tank_depth:g} m is below the "
                                    f"patch's {t.depth + t.water_level:g} m",
                                    key="initial.tank_depth")
        if t.sides == "matching":
            self._check_patch(x1)
        B.check_in_tank(self)   # BODY

    def _check_patch(self, x1: float) -> None:
        """tank.sides = 'matching': the patch is water between its matching sides and bottom,
        nothing that needs a fixed end wall or moves the tank."""
        t = self.tank
        if t.bottom != "matching":
            raise SettingsError("matching sides need bottom = 'matching' (the patch's "
                                "polyline runs down a side, along the bottom, up the other)",
                                key="tank.sides")
        if t.water_x0 > 0 or x1 < t.length - 1e-12:
            raise SettingsError("with matching sides the water fills the tank from side to "
                                "side (water_x0 = 0, water_x1 < 0)", key="tank.water_x0")
        if self.wavemaker.kind != "none":
            raise SettingsError("a wavemaker needs a fixed end wall; with matching sides the "
                                "waves come in through the sides", key="wavemaker.kind")
        if self.sway.amplitude > 0 or self.sway.signal.file:
            raise SettingsError("a patch with matching sides moves with the velocity given "
                                "on them, not by a sway", key="sway.amplitude")
