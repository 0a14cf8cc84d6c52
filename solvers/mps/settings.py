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


@settings_class
class DampingSettings:
    """Damping zone (docs/references.md, MPS): each step ``u *= max(0, 1 - dt R x_rel^2)``, x_rel
    from 0 at x_start to 1 at x_end."""

    x_start: float = param(0.0, doc="start of the zone (x_end <= x_start: no zone)", unit="m")
    x_end: float = param(0.0, doc="end of the zone", unit="m")
    strength: float = param(10.0, doc="R", unit="1/s", ge=0)


@settings_class
class Settings:
    """Settings of the 2D MPS solver (all SI)."""

    dp: float = param(0.01, doc="particle spacing", unit="m", gt=0)
    rho: float = param(1000.0, doc="density", unit="kg/m^3", gt=0)
    nu: float = param(1e-6, doc="kinematic viscosity", unit="m^2/s", ge=0)
    g: float = param(9.81, doc="gravity (acts in -z)", unit="m/s^2", ge=0)
    formulation: Literal["plain", "lownoise"] = param(
        "lownoise", doc="'plain': Koshizuka & Oka (1996) density source, standard Laplacian and "
        "gradient; 'lownoise': momentum-conserving gradient (after Khayyer & Gotoh 2008), "
        "higher-order Laplacian (Khayyer & Gotoh 2010) and mixed "
        "divergence/density source with quasi-compressibility (Tanaka & Masunaga 2010); the "
        "gradient, Laplacian and source can each be overridden below")
    gradient: Literal["auto", "plain", "symmetric", "offset", "stabilised", "corrected",
                      "conservative"] = param(
        "auto", doc="override the formulation's gradient: 'plain' (p_j - p_hat_i), "
        "'symmetric' (p_i + p_j, momentum-conserving), 'offset' (p_i + p_j - 2 p_hat_i), "
        "'stabilised' (p_j - p_i plus a repulsion acting below dp only, see repulsion; "
        "stable on the square lattice in still water), 'corrected' ('stabilised' with the "
        "(p_j - p_i) sum multiplied by the inverse moment matrix of Khayyer & Gotoh 2011: exact "
        "for a linear field on a truncated neighbourhood such as the free surface; the lownoise "
        "default); 'conservative' ('symmetric', the negative adjoint of the PPE's divergence, "
        "with the inverse moment matrix applied on the free-surface particles only, where p_i "
        "= 0 and the pair sum is the one-sided (p_j - p_i) sum); the last five give the dummies "
        "a pressure")
    correction_min: float = param(0.45, doc="'corrected' gradient: no correction where the "
                                  "moment matrix's smaller eigenvalue is below this (1 on the "
                                  "full lattice, 0.5 on a flat free surface, 0 for collinear "
                                  "neighbours)", ge=0, lt=1)
    correction_on: Literal["all", "surface"] = param(
        "all", doc="'corrected' gradient: correct every fluid particle, or only the "
        "free-surface ones (whose support is truncated)")
    repulsion: float = param(1.0, doc="'stabilised'/'corrected' gradient: the short-range "
                             "repulsion is 2 max(repulsion (p_i - p_hat_i), floor) "
                             "sum_(r<dp) (dp/r - 1) e_ij/r_ij; this is its factor on the "
                             "pressure difference (in units of the offset form's; 4 throws the "
                             "fluid off the wall at dam-break impacts)", gt=0)
    repulsion_floor: float = param(8.0, doc="'stabilised'/'corrected' gradient: lower bound "
                                   "of the repulsion's pressure scale, in rho g dp (sets it "
                                   "in still water and on the free surface, where p = 0)", ge=0)
    surface_gradient: bool = param(True, doc="free-surface fluid particles: add the normal "
                                   "part of the pressure gradient once more (the one-sided sum "
                                   "gives half the normal gradient of a linear field: the top "
                                   "row has half its support); only with 'stabilised'")
    laplacian: Literal["auto", "standard", "higher_order"] = param(
        "auto", doc="override the formulation's Laplacian kernel: 'standard' w(r), "
        "'higher_order' 3 re/r^3 (Khayyer & Gotoh 2010)")
    source: Literal["auto", "density", "mixed"] = param(
        "auto", doc="override the formulation's PPE source: 'density' (gamma (n*-n0)/n0), "
        "'mixed' (velocity divergence + gamma_mixed (n*-n0)/n0)")
    shifting: float = param(0.0, doc="particle-shifting coefficient D (displacement "
                            "-D dp sum (dp/r)^2 e_ij per step on particles off the free "
                            "surface; 0: off; 0.01, or 0.05 with shifting_scale "
                            "'displacement', keeps thin jets whole)", ge=0, le=0.05)
    shifting_scale: Literal["spacing", "displacement"] = param(
        "spacing", doc="what the shifting coefficient multiplies: 'spacing' (dp, as above) or "
        "'displacement' (the largest fluid displacement of the sub-step, max|u| dt: Xu, "
        "Stansby & Laurence 2009; no shift in still water)")
    re_n: float = param(2.1, doc="radius for number density and gradient, in dp", gt=1, le=4)
    re_lap: float = param(3.1, doc="radius for the Laplacian, in dp", gt=1, le=4.5)
    beta: float = param(0.97, doc="free surface if n* < beta n0 ...", gt=0, lt=1)
    asymmetry: float = param(0.15, doc="... and the neighbour asymmetry |F| exceeds this "
                             "(0..1, ~0.4 on a flat surface, ~0 inside); particles with "
                             "n* < 0.8 n0 are surface whatever |F|", ge=0, le=1)
    gamma: float = param(0.2, doc="plain: relaxation of the density source", gt=0, le=1)
    density_time: float = param(
        0.0, doc="mixed source: if > 0, the density term's weight is set from a time "
        "tau = density_time sqrt(dp/g) instead of gamma_mixed: (dt/tau)^2 with density_kick "
        "(the term is then a spring of frequency sqrt(gamma)/dt = 1/tau, whatever the "
        "sub-step), dt/tau without (a relaxation at the rate 1/tau); capped at 1. gamma_mixed "
        "= 0.05 at dp = 20 mm, dt = 1 ms (and dp = 5 mm, dt = 0.5 ms) is 0.099 with the kick, "
        "0.44 without", ge=0)
    density_kick: bool = param(
        True, doc="mixed source: the density term's pressure acts on the velocity as well as "
        "on the positions (true); false: it only moves the "
        "particles (one more solve with the same matrix), so the density correction puts no "
        "velocity of order gamma (n*-n0)/n0 dp/dt into the fluid")
    density_gradient: Literal["same", "symmetric"] = param(
        "same", doc="mixed source: the gradient the density term's pressure acts through: "
        "'same' (the configured gradient, one pressure), or 'symmetric' (its own solve; the "
        "momentum-conserving pair form, -D^T of the PPE divergence, so the density term's "
        "restoring pressure does no net work round a cycle; the divergence part keeps the "
        "configured gradient)")
    gamma_mixed: float = param(0.05, doc="lownoise: weight of the density term of the mixed "
                               "source", ge=0, le=1)
    alpha: float = param(1e-9, doc="quasi-compressibility (PPE diagonal alpha/dt^2 p); "
                         "not used when sound_speed > 0", unit="1/Pa", ge=0)
    sound_speed: float = param(
        0.0, doc="artificial sound speed c_s of a weakly compressible PPE (0: off, the alpha "
        "term above): the continuity equation (p^{n+1} - p^n)/(rho c_s^2 dt) = -div u^{n+1} "
        "adds (p^{n+1} - p^n)/c_s^2 to the PPE (Ikeda et al. 2001 with the pressure of the "
        "last step, as in weakly compressible MPS, Shakibaeinia & Jin 2010), so an impact "
        "builds its pressure at the acoustic rate, bounded near rho c_s du, instead of "
        "rho du dp/dt within one sub-step (the density term is then weighted by "
        "D/(D + 1/c_s^2), D = dt^2 times the Laplacian's lattice diagonal). It acts where "
        "c_s dt < dp (short sub-steps, i.e. violent flow). Unstable in still water below "
        "about 100 m/s at dp = 10 mm, so off by default (solvers/mps/README.md, Limits)",
        unit="m/s", ge=0)
    wall_slip: bool = param(
        False, doc="mixed source: free-slip walls in the velocity divergence (in a pair of a "
        "fluid and a wall particle only the relative velocity along the wall particle's "
        "normal counts). Off: the full relative velocity, so fluid sliding at U over the wall "
        "particles sees a divergence (a few per cent of U/dp) that oscillates with its offset "
        "along the wall; the PPE rectifies it into a drag and lift on the fluid at the wall, "
        "which shears and dilates a thin layer (Buchner run-up). Opt-in: with it the Martin & "
        "Moyce front leads the experiment by 17 % instead of 15 %")
    clip_negative: bool = param(True, doc="set negative pressures to zero after the solve")
    collision_distance: float = param(0.5, doc="collision model acts below this distance, in dp",
                                      ge=0, lt=1)
    restitution: float = param(0.2, doc="collision restitution coefficient", ge=0, le=1)
    courant: float = param(0.2, doc="sub-step dt <= courant dp / max|u|", gt=0, le=1)
    dt_max: float = param(1e-3, doc="largest sub-step", unit="s", gt=0)
    cg_rtol: float = param(1e-6, doc="relative residual of the pressure solve", gt=0, lt=1)
    cg_maxiter: int = param(300, doc="CG iteration limit (not converged: SolverDiverged)", gt=0)
    amg_reuse: int = param(100, doc="reuse the AMG hierarchy over this many solves (rebuilt "
                          "earlier when the CG iteration count doubles)", gt=0)
    amg_strength: float = param(0.05, doc="strength-of-connection threshold of the AMG "
                                "aggregation (|a_ij| >= theta sqrt(a_ii a_jj)); 0.05 needs half "
                                "the CG iterations of 0", ge=0, lt=1)
    amg_blocks: int = param(1, doc="Gauss-Seidel blocks of the AMG cycle's finest level "
                            "(Gauss-Seidel within a block, Jacobi between blocks): that level "
                            "then runs on as many numba threads. The result depends on this "
                            "number, not on the thread count; 1 is the plain sweep. 2 on 2 "
                            "idle threads: the solve is 1.5x faster",
                            ge=1, le=64)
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
        0.0, doc="random displacement of every fluid particle at the start, uniform in "
        "+-jitter/2 dp in x and z (0: the exact lattice). For ensembles: a run of violent or "
        "long flow is chaotic in its particles, so one run is one draw (docs/validation.md, "
        "ensembles)",
        ge=0, lt=0.5)
    seed: int = param(0, doc="seed of the random generator of jitter", ge=0)
    probe_sample: Literal["mean", "end"] = param(
        "mean", doc="what the series 'probe_p' records after each advance (coupling step): "
        "'mean' the probes' pressure averaged in time over its sub-steps (a transducer "
        "integrates in time; the sub-steps' pressure noise is not aliased into the output), "
        "'end' the value after the last sub-step")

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
        if self.initial.kind == "standing_flat" and (
                t.bottom != "wall" or t.water_x0 > 0 or x1 < t.length - 1e-12):
            raise SettingsError("a standing wave needs the water over the whole tank on a "
                                "fixed bottom (tank.water_x0 = 0, water_x1 < 0, bottom = "
                                "'wall')", key="initial.kind")
        B.check_in_tank(self)   # BODY
