"""Floating rigid body in MPS: polygons, settings checks, the load operator, state."""

import math

import numpy as np
import pytest

import cosim
from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings
from solvers.mps import polygon as P
from solvers.mps.body import GROUP_BODY

B, D, F = 0.2, 0.06, 0.04
BOX = [[-B / 2, -D], [B / 2, -D], [B / 2, F], [-B / 2, F]]


def table(dp=0.02, **body):  # noqa: D103
    b = {"polygon": BOX, "position": [0.5, 0.0]}
    b.update(body)
    return {"dp": dp, "tank": {"length": 1.0, "depth": 0.2, "wall_height": 0.12}, "body": b}


def make(dp=0.02, **body):
    m = MPSSolver(build_settings(Settings, table(dp, **body)), name="upper")
    m.initialize(0.0)
    return m


# ------------------------------------------------------------------ polygons
def test_polygon_orientation_closing_vertex_and_area():
    cw = np.array(BOX[::-1] + [BOX[-1]])          # clockwise, closed explicitly
    v = P.normalise(cw)
    assert len(v) == 4 and P.signed_area(v) > 0
    a, c, j = P.area_properties(v)
    assert a == pytest.approx(B * (D + F))
    assert c == pytest.approx([0.0, (F - D) / 2])
    assert j == pytest.approx(a * (B * B + (D + F) ** 2) / 12)


@pytest.mark.parametrize("verts, msg", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "cross"),            # bow tie
    ([[0, 0], [1, 0], [2, 0]], "zero area"),
    ([[0, 0], [1, 0]], "at least 3"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], "coincide"),
])
def test_polygon_errors(verts, msg):
    with pytest.raises(P.PolygonError, match=msg):
        P.normalise(verts)


def test_contains_distance_and_clip():
    v = P.normalise(BOX)
    pts = np.array([[0.0, 0.0], [0.0, -0.05], [0.2, 0.0], [0.0, 0.05]])
    assert P.contains(v, pts).tolist() == [True, True, False, False]
    assert P.signed_distance(v, pts) == pytest.approx([0.04, 0.01, -0.1, -0.01])
    sub = P.clip_below(v, 0.0)
    assert P.signed_area(sub) == pytest.approx(B * D)


def test_particle_lattice_of_a_box_matches_the_wall_convention():
    dp = 0.02
    pos, layer = P.particle_lattice(P.normalise(BOX), dp, layers=4)
    assert len(pos) == 10 * 5                      # every cell of the 0.2 x 0.1 box
    wall = pos[layer == 1]
    assert len(wall) == 2 * 10 + 2 * 3
    assert wall[:, 0].min() == pytest.approx(-B / 2 + dp / 2)
    assert wall[:, 1].min() == pytest.approx(-D + dp / 2)
    assert layer.max() == 3                        # the box is 5 cells tall


# ------------------------------------------------------------------ settings
@pytest.mark.parametrize("body, key, msg", [
    ({"polygon": [[0, 0], [0.1, 0.1], [0.1, 0], [0, 0.1]]}, "body.polygon", "cross"),
    ({"cog": [0.3, 0.0]}, "body.cog", "outside the polygon"),
    ({"position": [0.05, 0.0]}, "body.position", "left end wall"),
    ({"position": [0.5, -0.16]}, "body.position", "bottom"),
    ({"position": [0.5, 0.07]}, "body.mass", "not in the water"),
    ({"mass": 30.0}, "body.mass", "heavier than the water"),
    ({"coupling_mass": [1.0, 2.0]}, "body.coupling_mass", "three values"),
])
def test_bad_body_settings_say_which_key(body, key, msg):
    with pytest.raises(cosim.SettingsError, match=msg) as exc:
        build_settings(Settings, table(**body))
    assert exc.value.key == key


def test_body_overlapping_the_plunger():
    tab = table(position=[0.3, 0.0])
    tab["wavemaker"] = {"kind": "plunger", "plunger_width": 0.25}
    with pytest.raises(cosim.SettingsError, match="overlaps the plunger"):
        build_settings(Settings, tab)


def test_defaults_archimedes_mass_centroid_inertia():
    m = make()
    b = m.body
    assert b.mass == pytest.approx(1000 * B * D)
    assert b.qg == pytest.approx([0.0, (F - D) / 2])
    assert b.inertia == pytest.approx(b.mass * (B * B + (D + F) ** 2) / 12)
    assert b.beam == pytest.approx(B) and b.draft == pytest.approx(D)
    # no fluid particle inside the body, none closer than dp/2 to it
    fl = m.kind == 0
    v = b.vertices_now()
    assert P.signed_distance(v, m.pos[fl]).max() <= -0.5 * m.settings.dp + 1e-9
    bi = m.group == GROUP_BODY
    assert np.count_nonzero(bi & (m.kind == 1)) == 26


# ------------------------------------------------------------------ load operator
def _hydrostatic(m, shift):
    """p = rho g (-shift - z) on every particle: the MPS state of still water (shift = dp/2:
    zero pressure on the top fluid row)."""
    return np.maximum(1000 * 9.81 * (-shift - m.pos[:, 1]), 0.0)


@pytest.mark.parametrize("angle", [0.0, 0.15])
def test_load_of_a_hydrostatic_field_is_archimedes(angle):
    """Force = rho g times the submerged area, moment = the buoyancy's moment about G, for the
    MPS still-water pressure (zero on the top fluid row), within the waterline's O(dp^2)."""
    dp = 0.01
    m = make(dp=dp, angle=angle, free_sway=False, free_heave=False, free_roll=False)
    b = m.body
    f, mom = b.load(_hydrostatic(m, dp / 2), m.pos)
    sub = P.clip_below(b.vertices_now(), 0.0)
    a_sub, c_sub, _ = P.area_properties(sub)
    fb = 1000 * 9.81 * a_sub
    assert f[1] == pytest.approx(fb, rel=0.02)
    assert abs(f[0]) < 0.02 * fb
    m_exact = (c_sub[0] - b.xg[0]) * fb
    assert mom == pytest.approx(m_exact, abs=0.03 * abs(fb * B / 2) * math.sin(0.15))
    if angle:   # righting: the right side is up, the moment turns it back (negative)
        assert mom < 0


def test_load_without_the_corrections_is_short_by_half_a_spacing():
    dp = 0.02
    m = make(dp=dp, extrapolate=False, pressure_offset=0.0)
    f, _ = m.body.load(_hydrostatic(m, dp / 2), m.pos)
    # the bottom row stands dp/2 above the keel, the zero dp/2 below the surface
    assert f[1] == pytest.approx(1000 * 9.81 * B * (D - dp), rel=0.02)


# ------------------------------------------------------------------ solver
def test_fixed_box_in_still_water_carries_its_buoyancy():
    m = make(dp=0.02, free_sway=False, free_heave=False, free_roll=False)
    w = 1000 * 9.81 * B * D
    fz = []
    for _ in range(4):
        m.advance(0.05)
        fz.append(m.series()["body_force"][1])
    assert np.mean(fz) == pytest.approx(w, rel=0.05)
    assert m.body.xg == pytest.approx(m.body.xg0)


def test_body_state_round_trip_is_bit_for_bit():
    m = make(dp=0.025)
    m.advance(0.01)
    st = m.save_state()
    m.advance(0.01)
    a = (m.pos.copy(), m.body.xg.copy(), m.body.theta, m.body.v.copy())
    m.restore_state(st)
    m.advance(0.01)
    assert np.array_equal(a[0], m.pos) and np.array_equal(a[1], m.body.xg)
    assert a[2] == m.body.theta and np.array_equal(a[3], m.body.v)


def test_outputs_mark_the_body():
    m = make(dp=0.025)
    m.advance(0.005)
    snap = m.snapshot()
    assert snap["body"].sum() == np.count_nonzero(m.group == GROUP_BODY)
    s = m.series()
    for k in ("body_sway", "body_heave", "body_roll", "body_force", "body_moment",
              "body_fluid_inside"):
        assert k in s
    assert s["body_fluid_inside"] == 0


def test_fluid_inside_counts_and_depth():
    m = make(dp=0.02)
    fl = np.nonzero(m.kind == 0)[0]
    xg = m.body.xg
    m.pos[fl[0]] = (xg[0], -D + 0.005)         # 5 mm above the keel, inside
    m.pos[fl[1]] = (xg[0] + B / 2 - 0.002, -0.03)   # 2 mm inside the right side
    s = m.series()
    assert s["body_fluid_inside"] == 2
    assert s["body_fluid_depth"] == pytest.approx(0.005)


def test_closest_boundary_point_and_normal():
    v = P.normalise(BOX)
    q, n = P.closest_boundary(v, [[0.0, -D + 0.005], [B / 2 - 0.002, -0.03], [0.0, F + 0.01]])
    np.testing.assert_allclose(q, [[0.0, -D], [B / 2, -0.03], [0.0, F]], atol=1e-15)
    np.testing.assert_allclose(n, [[0, -1], [1, 0], [0, 1]], atol=1e-15)


def test_keep_out_returns_centres_to_the_boundary_and_stops_inward_motion():
    """Two centres put inside the box (one moving in, one moving out) come back on the nearest
    side, dp/1000 outside; the inward normal velocity relative to the body is removed, the
    outward one and the tangential one kept; the counters record them. Without keep_out the
    same step would leave them inside (the series counts them)."""
    m = make(dp=0.02, free_sway=False, free_heave=False, free_roll=False)
    fl = np.nonzero(m.kind == 0)[0]
    xg = m.body.vertices_now().mean(0)
    a, b = fl[0], fl[1]
    m.pos[a] = (xg[0], m.body.vertices_now()[:, 1].min() + 0.005)   # 5 mm above the keel
    m.vel[a] = (0.3, 0.5)                                            # moving in (up)
    right = m.body.vertices_now()[:, 0].max()
    m.pos[b] = (right - 0.002, -0.03)                                # 2 mm inside the side
    m.vel[b] = (0.2, -0.1)                                           # moving out (+x)
    moved = m.body.keep_out(m.pos, m.vel, m.kind == 0)
    assert moved == 2
    keel = m.body.vertices_now()[:, 1].min()
    assert m.pos[a, 1] == pytest.approx(keel - 2e-5) and m.pos[a, 0] == pytest.approx(xg[0])
    np.testing.assert_allclose(m.vel[a], [0.3, 0.0], atol=1e-14)
    assert m.pos[b, 0] == pytest.approx(right + 2e-5)
    np.testing.assert_allclose(m.vel[b], [0.2, -0.1])
    s = m.series()
    assert s["body_fluid_inside"] == 0
    assert s["body_fluid_returned"] == 2
    assert s["body_fluid_return_depth"] == pytest.approx(0.005)
    assert m.body.keep_out(m.pos, m.vel, m.kind == 0) == 0


def test_dry_body_in_a_swaying_frame_and_the_coupling_mass_fixed_point():
    """No water load: the body's acceleration tends to the frame's -a_frame, whatever the
    coupling mass (its fixed point is the true dynamics); the error shrinks by
    M_c / (M + M_c) per step."""
    m = make(dp=0.02, free_heave=False, free_roll=False, coupling_mass=[19.2, 0.0, 0.0])
    b = m.body
    p = np.zeros_like(m.p)
    errs = []
    for _ in range(6):
        b.respond(p, m.pos, 1e-3, a_frame=2.0)
        errs.append(b.acc[0] + 2.0)
    ratio = b.mc[0] / (b.mass + b.mc[0])
    assert errs[-1] / errs[-2] == pytest.approx(ratio, rel=1e-9)
    assert abs(errs[-1]) < 2.0 * ratio ** 5 * 1.0001
    assert b.acc[1] == 0.0 and b.acc[2] == 0.0


@pytest.mark.parametrize("case", ["case_still.toml", "case_tank.toml", "case_paper.toml",
                                  "case_paper_10mm.toml", "case_paper_coarse.toml"])
def test_floating_box_case_files_build(case):
    import tomllib
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "cases" / "floating_box" / case
    with open(path, "rb") as f:
        solvers = tomllib.load(f)["solvers"]
    tab = next(t for t in solvers.values() if t["type"] == "mps")
    s = build_settings(Settings, {k: v for k, v in tab.items() if k not in ("type", "rank")})
    assert s.body.enabled
    v = P.normalise(s.body.polygon)
    # box sides and draft on multiples of dp (README: a box off the fluid lattice starts over
    # a gap)
    x = np.asarray(s.body.position)[0] + v[:, 0]
    assert np.allclose(np.round(x / s.dp) * s.dp, x, atol=1e-9)
    assert np.allclose(np.round(v[:, 1] / s.dp) * s.dp, v[:, 1], atol=1e-9)
