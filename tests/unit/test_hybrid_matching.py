"""Matching row of the hybrid: the fluid-averaged dynamic head handed to the lower region."""

import numpy as np

from cosim.config import build_settings
from solvers.mps import MPSSolver
from solvers.mps.matching import fluid_head

RHO, G = 1000.0, 9.81


def test_fluid_head_is_exact_for_hydrostatic_plus_uniform_dynamic_pressure():
    rng = np.random.default_rng(3)
    dp = 0.02
    fluid = np.column_stack([rng.uniform(0, 1, 400), rng.uniform(-0.14, 0.0, 400)])
    c = 0.37                                           # m^2/s^2, any uniform dynamic head
    p = RHO * (c - G * fluid[:, 1])
    row = np.column_stack([np.linspace(0.05, 0.95, 20), np.full(20, -0.15)])
    row[::3, 1] += 0.3 * dp                            # a deformed row: z of the row drops out
    q = fluid_head(row, fluid, p, RHO, G, 3.1 * dp, np.full(20, np.nan))
    np.testing.assert_allclose(q, c, rtol=0, atol=1e-12)


def test_fluid_head_falls_back_where_no_fluid_is_near():
    fluid = np.array([[0.0, 0.0], [0.01, 0.0]])
    row = np.array([[0.0, -0.02], [5.0, -0.02]])
    q = fluid_head(row, fluid, np.array([100.0, 300.0]), RHO, G, 0.05, np.array([-1.0, -2.0]))
    assert q[1] == -2.0
    assert 100.0 / RHO < q[0] < 300.0 / RHO             # a weighted mean of the two


def test_matching_interface_of_still_water_has_zero_dynamic_head():
    """Initial hydrostatic state: P/rho + g z = 0 at every matching particle, both modes."""
    for mode in ("fluid", "wall"):
        s = build_settings(MPSSolver.Settings, {
            "dp": 0.02, "tank": {"length": 0.6, "depth": 0.15, "bottom": "matching"},
            "matching": {"pressure": mode}})
        m = MPSSolver(s)
        m.initialize(0.0)
        itf = m.get_interface("matching")
        q = itf["p"] / RHO + G * itf["z"]
        assert itf.size == 30
        np.testing.assert_allclose(q, 0.0, atol=1e-12)


def test_fitted_head_is_exact_for_a_linear_dynamic_head_where_the_mean_is_biased():
    """'fit' extrapolates a dynamic head linear in x and z to the row; the mean does not."""
    rng = np.random.default_rng(5)
    dp = 0.02
    fluid = np.column_stack([rng.uniform(0, 1, 600), rng.uniform(-0.14, 0.0, 600)])
    c0, cx, cz = 0.2, 0.05, 1.5                        # q = c0 + cx x + cz (z + 0.15)
    qf = c0 + cx * fluid[:, 0] + cz * (fluid[:, 1] + 0.15)
    p = RHO * (qf - G * fluid[:, 1])
    row = np.column_stack([np.linspace(0.1, 0.9, 9), np.full(9, -0.15)])
    exact = c0 + cx * row[:, 0]
    nan = np.full(9, np.nan)
    fitted = fluid_head(row, fluid, p, RHO, G, 3.1 * dp, nan, fit=True)
    mean = fluid_head(row, fluid, p, RHO, G, 3.1 * dp, nan)
    np.testing.assert_allclose(fitted, exact, rtol=0, atol=1e-10)
    assert np.all(mean - exact > 0.5 * cz * dp)        # the mean sits ~1.5 dp up the gradient


def test_matching_interface_kinetic_head_of_a_uniform_stream():
    """``ke`` is |u|^2/2 of the fluid near each matching particle: zero at rest, exact for a
    uniform velocity (the weighted mean of a constant)."""
    from solvers.mps import FLUID

    s = build_settings(MPSSolver.Settings, {
        "dp": 0.02, "tank": {"length": 0.6, "depth": 0.15, "bottom": "matching"}})
    m = MPSSolver(s)
    m.initialize(0.0)
    np.testing.assert_array_equal(m.get_interface("matching")["ke"], 0.0)
    m.vel[m.kind == FLUID] = (0.3, -0.1)
    np.testing.assert_allclose(m.get_interface("matching")["ke"], 0.05, rtol=1e-12)


def test_head_carried_down_with_a_known_slope_is_exact_for_a_head_linear_in_z():
    """``slope`` (the row's -acceleration, matching.head_slope = 'acceleration') carries each
    fluid particle's head down to the row: exact for q = c0 + cz (z + 0.15) with slope cz,
    where the plain mean sits ~1.5 dp up the gradient."""
    rng = np.random.default_rng(7)
    dp = 0.02
    fluid = np.column_stack([rng.uniform(0, 1, 600), rng.uniform(-0.14, 0.0, 600)])
    c0, cz = 0.2, 1.5
    p = RHO * (c0 + cz * (fluid[:, 1] + 0.15) - G * fluid[:, 1])
    row = np.column_stack([np.linspace(0.1, 0.9, 9), np.full(9, -0.15)])
    nan = np.full(9, np.nan)
    carried = fluid_head(row, fluid, p, RHO, G, 3.1 * dp, nan, slope=np.full(9, cz))
    np.testing.assert_allclose(carried, c0, rtol=0, atol=1e-12)
    wrong = fluid_head(row, fluid, p, RHO, G, 3.1 * dp, nan, slope=np.full(9, -cz))
    assert np.all(wrong - c0 > cz * dp)                # a flipped sign doubles the bias


def test_matching_head_is_the_mean_over_the_sub_steps_of_an_advance():
    """matching.sample = 'mean': the reported head is the time mean over the advance's
    sub-steps (weights = their lengths), 'end' the last sub-step's; checked against the
    heads recorded sub-step by sub-step with the row pushed up at the start of the step."""
    base = {"dp": 0.02, "dt_max": 0.001, "tank": {"length": 0.4, "depth": 0.15,
                                                   "bottom": "matching"}}
    out = {}
    for sample in ("mean", "end"):
        s = build_settings(MPSSolver.Settings, dict(base, matching={"sample": sample}))
        m = MPSSolver(s)
        m.initialize(0.0)
        m.match_uz = np.full(m.match_idx.size, 0.05)
        heads, steps = [], []
        step = m._step

        def spy(h, m=m, step=step, heads=heads, steps=steps):
            step(h)
            heads.append(m._matching_head()[0])
            steps.append(h)
        m._step = spy
        m.advance(0.004)
        itf = m.get_interface("matching")
        out[sample] = itf["p"] / RHO + G * itf["z"]
        w = np.array(steps)[:, None]
        expect = (w * np.array(heads)).sum(0) / w.sum() if sample == "mean" else heads[-1]
        np.testing.assert_allclose(out[sample], expect, rtol=1e-12, atol=1e-12)
        assert len(steps) == 4
    # the impulse of the row's start is in the first sub-step: the mean differs from the end
    assert np.abs(out["mean"] - out["end"]).mean() > 1e-3


def test_matching_head_from_the_verlet_list_equals_the_tree_search():
    """The row's head and kinetic head from the solver's neighbour list (the fast path, every
    sub-step with sample = 'mean': the compiled kernel row_head) agree with the k-d tree
    search of the numpy fluid_head on a disturbed state, with the row accelerating."""
    s = build_settings(MPSSolver.Settings, {
        "dp": 0.02, "tank": {"length": 0.6, "depth": 0.15, "bottom": "matching"}})
    m = MPSSolver(s)
    m.initialize(0.0)
    m.match_uz = 0.05 * np.cos(np.linspace(0.0, 6.0, m.match_idx.size))
    for _ in range(20):
        m._step(0.001)
    m.match_az = 0.5 * np.sin(np.linspace(0.0, 4.0, m.match_idx.size))  # the slope term too
    q_fast, ke_fast = m._matching_head()
    m._nl, nl = None, m._nl
    q_tree, ke_tree = m._matching_head()
    m._nl = nl
    assert np.abs(q_fast).max() > 1e-3 and np.abs(ke_fast).max() > 1e-5
    np.testing.assert_allclose(q_fast, q_tree, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ke_fast, ke_tree, rtol=0, atol=1e-14)


def _shaken_tank_head(level: str, amp: float) -> float:
    """Period mean of the reported head q = P/rho + g z for a matching row, its end walls and
    so the whole tank moved vertically as one body with zeta = amp sin(omega t)."""
    s = build_settings(MPSSolver.Settings, {
        "dp": 0.02, "dt_max": 0.001, "tank": {"length": 0.2, "depth": 0.15,
                                              "bottom": "matching"},
        "matching": {"head_level": level}})
    m = MPSSolver(s)
    m.initialize(0.0)
    period, dt = 0.5, 0.004
    w = 2 * np.pi / period
    heads = []
    for k in range(int(round(period / dt))):
        m.match_uz = np.full(m.match_idx.size, amp * w * np.cos(w * (k + 0.5) * dt))
        m.advance(dt)
        itf = m.get_interface("matching")
        heads.append(np.mean(itf["p"] / RHO + G * itf["z"]))
    return float(np.mean(heads))


def test_head_on_the_matching_line_of_a_vertically_shaken_tank():
    """A rigidly shaken tank: P = rho (g + a)(zeta - z), so the head at the row (z = -d + zeta)
    is a d + g zeta and on the fixed line z = -d it is (g + a) zeta + a d: the line's head
    exceeds the row's by a zeta, period mean <a zeta> = -omega^2 Z^2 / 2 (-7.9e-3 m^2/s^2 for
    Z = 10 mm, T = 0.5 s), the second-order bias that sinks the row under the plunger
    (cases/wave_channel/README.md). matching.head_level = 'line' must add it, with
    the row's acceleration sampled over the sub-steps (the held velocity's change is an
    impulse in the first one); 'row' not. The dynamics are the same for both (the setting
    only changes the reported head), so the MPS's own head bias at this dp (~ -0.05 m^2/s^2,
    moving with the shaking by a few 1e-2) drops out of the difference. A flipped sign gives
    +7.9e-3, the acceleration of the last sub-step only (zero with 'hold') 0."""
    amp = 0.01
    exact = -0.5 * (2 * np.pi / 0.5) ** 2 * amp ** 2
    diff = _shaken_tank_head("line", amp) - _shaken_tank_head("row", amp)
    assert abs(diff - exact) < 0.05 * abs(exact), (diff, exact)


def _shifted_once(near_row_shifting: bool, shifting: float) -> tuple[np.ndarray, np.ndarray]:
    """Fluid positions after one sub-step of a disturbed layer over a matching row, and the
    mask of the fluid whose number density counts the row."""
    s = build_settings(MPSSolver.Settings, {
        "dp": 0.02, "tank": {"length": 0.6, "depth": 0.19, "bottom": "matching"},
        "shifting": shifting, "matching": {"near_row_shifting": near_row_shifting}})
    m = MPSSolver(s)
    m.initialize(0.0)
    fl = np.flatnonzero(m.kind == 0)
    rng = np.random.default_rng(7)
    m.pos[fl] += rng.uniform(-0.1, 0.1, (fl.size, 2)) * s.dp   # so that the shift is not 0
    m.advance(1e-4)                                            # one sub-step (< dt_max)
    assert m.step_count == 1
    near = np.zeros(m.pos.shape[0], bool)
    near[m._near_row()] = True
    return m.pos[fl].copy(), near[fl]


def test_shifting_leaves_the_fluid_next_to_the_matching_row_alone_by_default():
    still, near = _shifted_once(False, 0.0)
    assert 10 < near.sum() < near.size - 10
    for flag in (False, True):
        pos, near_now = _shifted_once(flag, 0.01)
        np.testing.assert_array_equal(near_now, near)
        moved = np.abs(pos - still).max(axis=1) > 1e-12
        assert moved[~near].mean() > 0.5                 # the shift acts in the interior,
        assert moved[near].any() == flag                 # and next to the row only if asked
