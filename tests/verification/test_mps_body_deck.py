"""Floating body, large motion and water on deck: a box with a freeboard of one
spacing released at 40 deg of roll (right side up, dry) swings over to the other side (to about
-23 deg), whose deck edge dips under and takes water; no fluid particle may enter the body, and
the fluid particles are all kept."""

import math

import numpy as np

from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings
from solvers.mps import polygon as P

DP = 0.025
B, D, FB = 0.25, 0.075, 0.025          # draft 3 dp, freeboard 1 dp


def test_box_at_40_degrees_takes_water_on_deck_without_penetration():
    tab = {"dp": DP, "tank": {"length": 0.75, "depth": 0.25, "wall_height": 0.15},
           "body": {"polygon": [[-B / 2, -D], [B / 2, -D], [B / 2, FB], [-B / 2, FB]],
                    "position": [0.375, 0.0], "mass": 1000 * B * D,
                    "angle": math.radians(40.0), "spring_sway": 50.0}}
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    n0 = int(np.count_nonzero(m.kind == 0))
    inside, on_deck, roll = [], [], []
    for _ in range(30):
        m.advance(0.025)
        s = m.series()
        fl = m.kind == 0
        inside.append(int(s["body_fluid_inside"]))
        # fluid on the right half of the deck (dry at the start): body frame x' in (0, B/2),
        # z' in (FB, FB + 4 dp)
        b = m.body
        c, sn = math.cos(b.theta), math.sin(b.theta)
        rel = m.pos[fl] - b.xg
        xb = c * rel[:, 0] + sn * rel[:, 1] + b.qg[0]
        zb = -sn * rel[:, 0] + c * rel[:, 1] + b.qg[1]
        on_deck.append(int(np.count_nonzero((xb > 0) & (xb < B / 2) & (zb > FB)
                                            & (zb < FB + 4 * DP))))
        roll.append(math.degrees(b.theta))
        assert int(np.count_nonzero(fl)) == n0
    assert max(inside) == 0, f"fluid particles inside the body: {inside}"
    # measured: dry until the box rolls over (t = 0.35 s), then 1-4 particles on the right
    # half of the deck while it lies at -20..-23 deg
    assert max(on_deck[:10]) == 0, f"water on the dry deck before the roll-over: {on_deck}"
    assert max(on_deck) >= 3, f"no water on deck after the roll-over: {on_deck}"
    # it swings over to the other side (restoring moment) and does not capsize
    assert min(roll) < -15.0 and max(abs(r) for r in roll) <= 40.0
    # the polygon check used above agrees with the body's own count
    fl = m.kind == 0
    assert P.contains(m.body.vertices_now(), m.pos[fl]).sum() == inside[-1]


def _light_box(coupling):
    b = {"polygon": [[-0.12, -0.08], [0.12, -0.08], [0.12, 0.04], [-0.12, 0.04]],
         "position": [0.5, 0.0], "mass": 16.0, "spring_sway": 50.0}
    if coupling is not None:
        b["coupling_mass"] = coupling
    m = MPSSolver(build_settings(Settings, {
        "dp": 0.02, "tank": {"length": 1.0, "depth": 0.3, "wall_height": 0.1}, "body": b}))
    m.initialize(0.0)
    fz, heave = [], []
    for _ in range(25):
        m.advance(0.01)
        s = m.series()
        fz.append(s["body_force"][1] / (16.0 * 9.81))
        heave.append(s["body_heave"])
    return np.array(fz[5:]), np.array(heave)


def test_coupling_mass_stabilises_a_light_box():
    """A box of 16 kg/m (heave added mass about as large) released 20 % deeper than its
    equilibrium. Plain explicit exchange: the load flips from step to step (measured: per
    output 1.1..2.4 Mg, the box rises 4.3 mm); with the default coupling mass it stays near
    Mg and the box rises towards the equilibrium (11.2 mm; +13 mm less the fall of the free
    surface)."""
    fz0, h0 = _light_box([0.0, 0.0, 0.0])
    fz, h = _light_box(None)
    spread = lambda f: np.percentile(f, 90) - np.percentile(f, 10)   # noqa: E731
    # measured: plain 0.78 around a median 1.92 Mg; coupling mass 0.066 around 1.01 Mg (one
    # output of 20 at 0.69: a pressure spike)
    assert spread(fz0) > 0.5 and np.median(fz0) > 1.3
    assert spread(fz) < 0.2 and abs(np.median(fz) - 1.0) < 0.1
    assert h.max() > 0.008 and h0.max() < 0.005
