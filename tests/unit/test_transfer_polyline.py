"""Interpolation onto a polyline (a window's sides and bottom): exact on linear fields."""

import numpy as np
import pytest

from cosim.errors import CouplingError
from cosim.interface import Interface
from cosim.transfer import Interpolate, InterpolateSettings, polyline_weights


def window(x0, x1, d, top_right, top_left, n_side, n_bottom):
    """Points of a window boundary in the patch order: right side from its top down, bottom
    from x1 to x0, left side up (both corner points on the sides)."""
    right = np.column_stack([np.full(n_side, x1), np.linspace(top_right, -d, n_side)])
    bottom = np.column_stack([np.linspace(x1, x0, n_bottom)[1:-1], np.full(n_bottom - 2, -d)])
    left = np.column_stack([np.full(n_side, x0), np.linspace(-d, top_left, n_side)])
    pts = np.vstack([right, bottom, left])
    return Interface(pts, np.zeros_like(pts), {})


def linear(pts):
    return 0.3 + 2.0 * pts[:, 0] - 1.5 * pts[:, 1]


def test_a_linear_field_passes_exactly_between_point_sets_in_different_frames():
    # source: a patch in its own x (0 at its left side), sides up to z = -0.01 (dry above);
    # target: the window [0.6, 1.4] in the tank's x, its sides up to a moving free surface
    src = window(0.0, 0.8, 0.25, -0.01, -0.01, 13, 41)
    tgt = window(0.6, 1.4, 0.25, 0.012, -0.008, 9, 13)
    phi = linear(src.points + [0.6, 0.0])
    dry = np.full(3, np.nan)                      # points above the still water: no head
    src = Interface(np.vstack([[[0.8, 0.05], [0.8, 0.03], [0.8, 0.01]], src.points]),
                    np.zeros((src.size + 3, 2)), {"phi": np.concatenate([dry, phi])})
    op = Interpolate(InterpolateSettings(along="polyline", offset=0.6, outside="linear"))
    out = op.apply(src, tgt, 0.0)
    np.testing.assert_allclose(out["phi"], linear(tgt.points), atol=1e-12)
    # held instead: the points above the highest source point get the end values
    held = Interpolate(InterpolateSettings(along="polyline", offset=0.6)).apply(src, tgt, 0.0)
    top = tgt.points[:, 1] > -0.01
    np.testing.assert_allclose(held["phi"][~top], linear(tgt.points[~top]), atol=1e-12)
    end = np.column_stack([tgt.points[top, 0], np.full(int(top.sum()), -0.01)])
    np.testing.assert_allclose(held["phi"][top], linear(end), atol=1e-12)


def test_the_other_way_with_points_moved_off_the_line():
    # source: the window's nodes (tank frame); target: the patch's particles, moved a few mm off
    # their rest positions and up to 0.1 m above the still water
    src = window(0.6, 1.4, 0.25, 0.012, -0.008, 9, 13)
    src = Interface(src.points, src.normals, {"u_x": linear(src.points),
                                              "u_z": 1.0 - src.points[:, 1]})
    rest = window(0.0, 0.8, 0.25, 0.0, 0.0, 13, 41).points
    on_side = np.abs(rest[:, 1] + 0.25) > 1e-9
    # sides moved in x, the bottom in z (by up to 3 mm), away from the corners: each point's
    # nearest point on the polyline is then straight across on its own part
    shift = 0.003 * np.sin(7.0 * np.arange(rest.shape[0]))
    moved = rest.copy()
    moved[on_side, 0] += shift[on_side]
    moved[~on_side, 1] += shift[~on_side]
    out = Interpolate(InterpolateSettings(along="polyline", offset=-0.6, outside="linear")) \
        .apply(src, Interface(moved, np.zeros_like(moved), {}), 0.0)
    check = (moved[:, 1] > -0.24) & (moved[:, 1] < -0.008) | ~on_side
    check &= (rest[:, 0] > 0.01) & (rest[:, 0] < 0.79) | on_side
    nearest = np.where(on_side[:, None], rest, moved * [1.0, 0.0] + [0.0, -0.25]) + [0.6, 0.0]
    np.testing.assert_allclose(out["u_x"][check], linear(nearest[check]), atol=1e-12)
    np.testing.assert_allclose(out["u_z"][check], 1.0 - nearest[check, 1], atol=1e-12)
    # the right side's top points (z = 0, below its highest source point, 12 mm)
    up = on_side & (rest[:, 1] > 0.0 - 1e-9) & (rest[:, 0] > 0.4)
    np.testing.assert_allclose(out["u_x"][up], linear(rest[up] + [0.6, 0.0]), atol=1e-12)


def test_weights_and_the_ends():
    src = np.array([[1.0, 0.0], [1.0, -1.0], [0.0, -1.0], [0.0, 0.0]])
    pts = np.array([[1.0, 0.5], [0.9, -0.5], [0.5, -1.1], [-0.2, -0.25], [0.0, 0.3]])
    j, tau, beyond = polyline_weights(src, pts, "linear")
    np.testing.assert_array_equal(j, [0, 0, 1, 2, 2])
    np.testing.assert_allclose(tau, [-0.5, 0.5, 0.5, 0.75, 1.3])
    np.testing.assert_allclose(beyond, [0.5, 0.0, 0.0, 0.0, 0.3])
    _, tau_c, _ = polyline_weights(src, pts, "constant")
    np.testing.assert_allclose(tau_c, [0.0, 0.5, 0.5, 0.75, 1.0])
    op = Interpolate(InterpolateSettings(along="polyline", outside="error", tolerance=0.1))
    data = Interface(src, np.zeros_like(src), {"f": np.arange(4.0)})
    with pytest.raises(CouplingError, match="beyond the ends"):
        op.apply(data, Interface(pts, np.zeros_like(pts), {}), 0.0)


def test_along_x_can_continue_the_end_slopes():
    x = np.array([0.0, 1.0, 2.0])
    src = Interface(np.column_stack([x, 0 * x]), np.zeros((3, 2)), {"f": 2 * x + 1})
    xt = np.array([-1.0, 0.5, 3.0])
    tgt = Interface(np.column_stack([xt, 0 * xt]), np.zeros((3, 2)), {})
    out = Interpolate(InterpolateSettings(outside="linear", offset=0.5)).apply(src, tgt, 0.0)
    np.testing.assert_allclose(out["f"], 2 * (xt - 0.5) + 1)


def test_time_integral_can_start_from_the_destinations_own_value():
    from cosim.transfer import TimeIntegral, TimeIntegralSettings

    pts = np.array([[0.0, 0.0], [1.0, 0.0]])
    tgt = Interface(pts, np.zeros_like(pts), {"phi": np.array([2.0, -1.0])})
    op = TimeIntegral(TimeIntegralSettings(field="q", out="phi", scale=-1.0, start="target"))
    q = Interface(pts, np.zeros_like(pts), {"q": np.array([1.0, 3.0])})
    np.testing.assert_allclose(op.apply(q, tgt, 0.0)["phi"], [2.0, -1.0])
    np.testing.assert_allclose(op.apply(q, tgt, 0.5)["phi"], [1.5, -2.5])
    with pytest.raises(CouplingError, match="start = 'target'"):
        TimeIntegral(TimeIntegralSettings(field="q", out="phi", start="target")).apply(
            q, Interface(pts[:1], np.zeros((1, 2)), {"phi": np.zeros(1)}), 0.0)
