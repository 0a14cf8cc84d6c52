"""fnbem with a window cut out of the fluid, its phi set every step from the exact linear
standing wave: the free surface outside the window follows the exact wave and the tank
without a window, u_n on the window converges to the exact normal velocity, and the volume
balance (the flux through the window included) closes at second order. A steeper standing
wave and piston waves, the window's phi from the fully nonlinear tank without a window: the
free surfaces agree (the end nodes' kinematic condition and the phi taken onto moving side
nodes).

Tank L = 2 m, h = 0.5 m, sloshing mode 1, window [0.75, 1.25] x [-0.2 m, surface] in the
middle (where mode 1 carries its largest horizontal velocity through the window's sides).
``python tests/verification/test_fnbem_window.py`` prints the figures of
solvers/fnbem/README.md (Window) for 30, 60 and 120 free-surface elements.
"""

import math

import numpy as np
from scipy.interpolate import CubicSpline

from cosim.config import build_settings
from cosim.waves import sloshing_frequency
from solvers.fnbem import FNBEMSolver, Settings, _bem
from solvers.fnbem.validate import convergence_order

L, H, D, X0, X1 = 2.0, 0.5, 0.2, 0.75, 1.25
G = 9.81


def standing(mode: int, a: float):
    """Exact linear standing wave: eta(x, t) and phi(x, z, t), grad phi(x, z, t)."""
    k = mode * math.pi / L
    w = sloshing_frequency(mode, L, H)

    def eta(x, t):
        return a * np.cos(k * x) * math.cos(w * t)

    def phi(x, z, t):
        return -a * G / w * np.cosh(k * (z + H)) / math.cosh(k * H) * np.cos(k * x) \
            * math.sin(w * t)

    def grad(x, z, t):
        c = -a * G / w / math.cosh(k * H) * math.sin(w * t)
        return (-c * k * np.cosh(k * (z + H)) * np.sin(k * x),
                c * k * np.sinh(k * (z + H)) * np.cos(k * x))

    return w, eta, phi, grad


def tank(nf: int, window: bool, mode: int, a: float) -> FNBEMSolver:
    """nf free-surface elements beside the window (1.5 m of surface), or 4/3 nf on the whole
    2 m without one: the same spacing L / (4/3 nf) either way."""
    n = nf if window else 4 * nf // 3
    tab = {"length": L, "depth": H,
           "mesh": {"free_surface": n, "bottom": 2 * nf // 3, "walls": nf // 5},
           "initial": {"kind": "standing", "mode": mode, "amplitude": a}}
    if window:
        tab["window"] = {"x0": X0, "x1": X1, "depth": D, "sides": 2 * (nf // 15),
                         "bottom": nf // 5, "in_time": "linear"}
    sv = FNBEMSolver(build_settings(Settings, tab))
    sv.initialize(0.0)
    return sv


def drive(sv: FNBEMSolver, phi, t: float) -> None:
    """Set the window's phi to the exact potential at time t on its nodes."""
    itf = sv.get_interface("window")
    sv.set_interface("window", itf.replace(fields={"phi": phi(*itf.points.T, t)}))


def run(nf: int, a_over_h: float = 1e-4, periods: float = 3.0, steps_per_period: int = 160):
    """Max over the run of |eta - eta_exact| / a (with and without the window), of the
    window run against the run without one, and of |u_n - u_n,exact| / (a w) on the
    window."""
    a = a_over_h * H
    w, eta, phi, grad = standing(1, a)
    dt = 2 * math.pi / w / steps_per_period
    win, full = tank(nf, True, 1, a), tank(nf, False, 1, a)
    e_win = e_full = e_diff = e_un = e_in = 0.0
    for _ in range(round(periods * steps_per_period)):
        drive(win, phi, win.time + dt)
        win.advance(dt)
        full.advance(dt)
        t = win.time
        e_win = max(e_win, np.max(np.abs(win.z - eta(win.x, t))))
        e_full = max(e_full, np.max(np.abs(full.z - eta(full.x, t))))
        e_diff = max(e_diff, np.max(np.abs(win.z - np.interp(win.x, full.x, full.z))))
        itf = win.get_interface("window")
        gx, gz = grad(*itf.points.T, t)
        un = gx * itf.normals[:, 0] + gz * itf.normals[:, 1]
        err = np.abs(itf["u_n"] - un)
        e_un = max(e_un, np.max(err))
        # away from the corners: without the two nodes nearest each corner on each side
        n_side = win.settings.window.sides + 1
        ends = np.cumsum([0, n_side, win.settings.window.bottom + 1, n_side])
        inner = np.concatenate([err[i + 2:j - 2] for i, j in zip(ends[:-1], ends[1:], strict=True)])
        e_in = max(e_in, np.max(inner))
    return {"eta": e_win / a, "eta_full": e_full / a, "eta_vs_full": e_diff / a,
            "u_n": e_un / (a * w), "u_n_inner": e_in / (a * w)}


def volume_balance(nf: int, steps: int = 10, dt: float = 0.02) -> tuple[float, float]:
    """Mode 2 (crest in the window: net flux through it), a = 5 mm: volume_change and
    volume_balance = volume_change + window_outflow after ``steps`` steps."""
    a = 0.005
    _, _, phi, _ = standing(2, a)
    sv = tank(nf, True, 2, a)
    for _ in range(steps):
        drive(sv, phi, sv.time + dt)
        sv.advance(dt)
    se = sv.series()
    return se["volume_change"], se["volume_balance"]


def test_free_surface_and_window_flux_follow_the_exact_standing_wave():
    """a/h = 1e-4 (second-order terms ~ka a = 1.6e-4 a, below the errors asserted; at a/h =
    1e-3 they are the plateau of 1.3e-3 a seen at 120 elements), dt = T/160, 3 periods.
    Measured at 30/60 elements (120 in the README): eta 4.4e-3 / 1.3e-3 a (order 1.7),
    without a window at the same spacing 9.0e-3 / 2.2e-3 a; the two runs 1.1e-2 / 2.9e-3 a
    apart; u_n 4.2e-2 / 1.6e-2 a w (order 1.4; the largest at the window's bottom corners),
    away from the corners 9.2e-3 / 3.0e-3 a w (the exact u_n reaches 1.4 a w).
    Bounds from the mesh: eta within 1.2 times the no-window tank's own error at the same
    spacing, and converging (order > 1.5); the two runs within the sum of their errors
    (4e-3 a at 60); u_n 2.5e-2 a w (5e-3 away from the corners) at 60 and order > 1.2.
    A window phi of the wrong sign or time gives O(a) errors."""
    r30, r60 = run(30), run(60)
    for r in (r30, r60):
        assert r["eta"] < 1.2 * r["eta_full"], r
    assert r60["eta_vs_full"] < 4e-3, r60
    assert r60["u_n"] < 2.5e-2 and r60["u_n_inner"] < 5e-3, r60
    h = np.array([1.0, 0.5])
    assert convergence_order(h, np.array([r30["eta"], r60["eta"]])) > 1.5, (r30, r60)
    assert convergence_order(h, np.array([r30["u_n"], r60["u_n"]])) > 1.2, (r30, r60)


def test_volume_balance_through_the_window_converges_at_second_order():
    """volume_change + window_outflow over 0.2 s of mode 2 (volume_change -1.14e-3 m^2):
    measured 4.7e-6, 1.2e-6, 3.0e-7 m^2 at 30/60/120 elements (order 2.0), the discrete
    flux error of linear elements. Bound: order > 1.8 and 2e-3 of volume_change at 60."""
    res = [volume_balance(n) for n in (30, 60, 120)]
    change = np.array([c for c, _ in res])
    bal = np.abs([b for _, b in res])
    assert np.all(np.abs(change) > 1e-3)
    assert bal[1] < 2e-3 * abs(change[1]), res
    assert convergence_order(np.array([1.0, 0.5, 0.25]), bal) > 1.8, res


def drive_from(win: FNBEMSolver, full: FNBEMSolver) -> None:
    """Set the window's phi from the tank without a window at its time: Green's
    representation phi = G q - H phi of its boundary at the window's points, the sides' top
    points on its free surface (where phi is its surface potential)."""
    st = full._current()
    z_s, phi_s = CubicSpline(full.x, full.z), CubicSpline(full.x, full.phi)
    itf = win.get_interface("window")
    pts = itf.points.copy()
    top = [0, len(pts) - 1]
    pts[top, 1] = z_s(pts[top, 0])
    Gr, Hr, *_ = _bem.field_rows(pts, st.bnd.nodes, st.bnd.elements)
    phi = Gr @ st.q - Hr @ st.phi
    phi[top] = phi_s(pts[top, 0])
    win.set_interface("window", itf.replace(points=pts, fields={"phi": phi}))


def nonlinear(nf: int, a: float = 0.02, mode: int = 2, periods: float = 2.0,
              steps_per_period: int = 80) -> float:
    """Max over the run of |eta_window - eta_full| / a, the window's phi taken every step
    from the tank without a window at the end of the step."""
    w = sloshing_frequency(mode, L, H)
    dt = 2 * math.pi / w / steps_per_period
    win, full = tank(nf, True, mode, a), tank(nf, False, mode, a)
    worst = 0.0
    for _ in range(round(periods * steps_per_period)):
        full.advance(dt)
        drive_from(win, full)
        win.advance(dt)
        worst = max(worst, np.max(np.abs(win.z - CubicSpline(full.x, full.z)(win.x))))
    return worst / a


PISTON_GAUGES = (1.0, 1.8, 2.7, 3.5, 4.2)


def piston(nf: int, periods: float = 6.0, steps_per_period: int = 40) -> float:
    """Waves from a piston (T = 1 s, 1 cm stroke, kh = 2.1, H ~ 3.8 cm) in a 6 m tank with a
    beach from 4.5 m, through a window [2.0, 2.5] x [-0.2 m, surface], its phi from the same
    tank without a window: the largest difference of eta at the gauges over the run, over the
    largest |eta| there. nf elements on the tank without a window."""
    def make(window: bool) -> FNBEMSolver:
        tab = {"length": 6.0, "depth": H,
               "mesh": {"free_surface": round(nf * 5.5 / 6.0) if window else nf,
                        "bottom": nf // 2, "walls": 8},
               "wavemaker": {"kind": "piston", "amplitude": 0.01, "period": 1.0},
               "beach": {"x_start": 4.5, "x_end": 6.0}, "output": {"wavemaker_force": False}}
        if window:
            tab["window"] = {"x0": 2.0, "x1": 2.5, "depth": D, "sides": nf // 16,
                             "bottom": nf // 10, "in_time": "linear"}
        sv = FNBEMSolver(build_settings(Settings, tab))
        sv.initialize(0.0)
        return sv

    win, full = make(True), make(False)
    dt = 1.0 / steps_per_period
    diff = top = 0.0
    for _ in range(round(periods * steps_per_period)):
        full.advance(dt)
        drive_from(win, full)
        win.advance(dt)
        ef = CubicSpline(full.x, full.z)(PISTON_GAUGES)
        diff = max(diff, np.max(np.abs(np.interp(PISTON_GAUGES, win.x, win.z) - ef)))
        top = max(top, np.max(np.abs(ef)))
    return diff / top


def test_window_driven_by_the_fully_nonlinear_tank_follows_it():
    """Mode 2, a = 2 cm (ka = 0.063; its crest in the window), 60 elements, T/80, 2 periods:
    measured 1.9e-3 a (3.5e-3 a at 30 elements). The end nodes' -u eta_x term and the
    mapping of phi onto the moving side nodes are nonlinear corrections: without the first
    the two runs differ by 1.7e-2 a, without the second by 1.4 a. Bound 5e-3 a."""
    assert nonlinear(60) < 5e-3


def test_progressive_wave_from_a_piston_through_the_window():
    """6 periods at T/40: the gauges at 1.0, 1.8 (before the window), 2.7, 3.5, 4.2 m (after
    it) differ from the tank without a window by 1.8e-2 / 4.6e-3 of the largest |eta| at
    80 / 160 elements (order 1.9); without phi taken onto the moving side nodes the run
    stops at t = 5 s (slope > 2 beside the window). Bounds: 1e-2 at 160, order > 1.6."""
    errs = np.array([piston(80), piston(160)])
    assert errs[1] < 1e-2, errs
    assert convergence_order(np.array([1.0, 0.5]), errs) > 1.6, errs


if __name__ == "__main__":
    for n in (30, 60, 120):
        print(n, run(n), volume_balance(n), nonlinear(n), flush=True)
    for n in (80, 160):
        print(n, "piston", piston(n), flush=True)
