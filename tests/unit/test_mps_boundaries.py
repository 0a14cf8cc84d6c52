"""Moving walls of the MPS solver: plunger, piston and flap follow cosim.waves.oscillation;
forced sway enters as the inertial acceleration; the damping zone follows docs/references.md
(MPS, other pieces)."""

import math

import numpy as np
import pytest

from cosim.config import build_settings
from cosim.waves import oscillation
from solvers.mps import MPSSolver, Settings
from solvers.mps.geometry import GROUP_WAVEMAKER

TANK = {"length": 0.6, "depth": 0.15, "wall_height": 0.06}


def make(**extra):
    m = MPSSolver(build_settings(Settings, {"dp": 0.015, "tank": TANK, **extra}))
    m.initialize(0.0)
    return m


def test_plunger_box_follows_prescribed_motion_and_keeps_water_out():
    wm = {"kind": "plunger", "amplitude": 0.02, "period": 0.5, "ramp_periods": 0.5,
          "plunger_width": 0.15, "plunger_draft": 0.06}
    m = make(wavemaker=wm)
    box = m.group == GROUP_WAVEMAKER
    assert box.sum() > 20
    m.advance(0.2)
    s, v, _ = oscillation(0.2, 0.02, 0.5, 0.25)
    np.testing.assert_allclose(m.pos[box, 1], m.ref[box, 1] + s, atol=1e-12)
    np.testing.assert_allclose(m.pos[box, 0], m.ref[box, 0])
    np.testing.assert_allclose(m.vel[box, 1], v)
    fl = m.kind == 0
    bottom = -0.06 + s
    inside = fl & (m.pos[:, 0] < 0.15 - 0.5 * 0.015) & (m.pos[:, 1] > bottom + 0.5 * 0.015)
    assert not inside.any()


def test_piston_moves_left_wall_horizontally():
    m = make(wavemaker={"kind": "piston", "amplitude": 0.01, "period": 0.8, "ramp_periods": 0})
    wall = m.group == GROUP_WAVEMAKER
    assert wall.sum() > 10 and np.all(m.ref[wall, 0] < 0)
    m.advance(0.1)
    s, v, _ = oscillation(0.1, 0.01, 0.8, 0.0)
    np.testing.assert_allclose(m.pos[wall, 0] - m.ref[wall, 0], s, atol=1e-12)
    np.testing.assert_allclose(m.vel[wall, 0], v)


def test_flap_rotates_about_its_foot():
    m = make(wavemaker={"kind": "flap", "amplitude": 0.05, "period": 0.8, "ramp_periods": 0})
    wall = m.group == GROUP_WAVEMAKER
    m.advance(0.1)
    th = oscillation(0.1, 0.05, 0.8, 0.0)[0]
    foot = np.array([0.0, -0.15])
    r0 = np.linalg.norm(m.ref[wall] - foot, axis=1)
    r1 = np.linalg.norm(m.pos[wall] - foot, axis=1)
    np.testing.assert_allclose(r1, r0, rtol=1e-12)        # rigid rotation about the foot
    top = wall & (m.ref[:, 1] > 0.0)
    dx = m.pos[top, 0] - m.ref[top, 0]
    assert np.all(np.sign(dx) == np.sign(th)) and abs(th) > 0.01


def test_sway_gives_inertial_acceleration():
    m = make(sway={"amplitude": 0.01, "period": 1.0, "ramp_periods": 1.0})
    for t in (0.3, 0.7, 1.6):
        assert m._tank_acceleration(t) == pytest.approx(oscillation(t, 0.01, 1.0, 1.0)[2])
    # the water of a tank accelerated to +x piles up at the left wall (tank frame): after a
    # quarter period of the sway the surface at the left is higher than at the right
    m2 = make(sway={"amplitude": 0.02, "period": 0.6, "ramp_periods": 0})
    m2.advance(0.15)
    a = oscillation(0.15, 0.02, 0.6, 0.0)[2]
    left, right = m2.surface_elevation(0.02), m2.surface_elevation(0.58)
    assert a < 0 and right > left   # acceleration -x at t = T/4 raises the right side


def test_damping_zone_factor():
    m = make(damping={"x_start": 0.3, "x_end": 0.6, "strength": 10.0})
    fl = m.kind == 0
    m.vel[fl] = 1.0
    m._damping(0.01)
    x = m.pos[fl, 0]
    xr = np.clip((x - 0.3) / 0.3, 0, 1)
    np.testing.assert_allclose(m.vel[fl, 0], np.maximum(0, 1 - 0.01 * 10 * xr**2))
    assert math.isclose(m.vel[fl, 0].min(), 1 - 0.1 * xr.max() ** 2)
