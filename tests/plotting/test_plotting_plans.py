"""Terrain, risk-map and path plots (the paper's Figs. 11-12): the plotted data, under Agg."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from ompl_slip import ParameterError, RiskModel, SlipModel, Terrain, UnknownNameError
from ompl_slip.plotting import (plot_paths, plot_risk_map, plot_risks, plot_sweep, plot_terrain,
                                plot_velocity)
from ompl_slip.safety.riskmap import risk_map
from ompl_slip.motion.rover import Rover
from ompl_slip.motion.trajectory import Trajectory, evaluate, simulate


@pytest.fixture(scope="module")
def ramp() -> Terrain:
    """slope15 in miniature: flat for y < 3, 15 deg up to y = 7, a plateau beyond; 10 m x 10 m."""
    c = np.arange(41) * 0.25            # posts at 0, 0.25 .. 10 m: the DEM's cells span 0-10 m
    rise = np.clip(c - 3.0, 0.0, 4.0) * math.tan(math.radians(15.0))
    return Terrain.from_heightmap(np.tile(rise[:, None], (1, 41)), 0.25, origin=(-0.125, -0.125))


@pytest.fixture(scope="module")
def cases(ramp) -> list[Trajectory]:
    """Three climbs from (5, 1) at different speeds and turns, simulated and evaluated."""
    rover = Rover()
    out = []
    for speed, turn in ((0.15, 0.0), (0.1, 0.02), (0.05, -0.03)):
        w = speed / rover.wheel_radius
        controls = [(w - turn, w + turn), (w, w)]
        samples, _ = simulate((5.0, 1.0, math.pi / 2), controls, [20.0, 30.0], rover, dt=0.5)
        out.append(evaluate(ramp, rover, SlipModel(), RiskModel(), samples, controls))
    return out


LABELS = ["fast", "medium", "slow"]


def _extent(terrain):
    xmin, ymin, xmax, ymax = terrain.bounds
    return [xmin, xmax, ymin, ymax]


def test_plot_terrain_image_and_contours(ramp):
    out = plot_terrain(ramp)
    image = out["image"]
    assert list(image.get_extent()) == _extent(ramp) and image.origin == "lower"
    np.testing.assert_array_equal(image.get_array(), ramp.heights)
    # heights 0 .. 4 tan 15 deg = 1.0718 m: round levels 0, 0.15, ..., 1.05 inside that range
    np.testing.assert_allclose(out["contours"].levels, np.arange(8) * 0.15, atol=1e-12)
    assert out["colorbar"] is not None


def test_plot_terrain_level_ground_has_no_contours(flat_terrain):
    out = plot_terrain(flat_terrain, colorbar=False)
    assert out["contours"] is None and out["colorbar"] is None
    assert list(out["image"].get_extent()) == _extent(flat_terrain)


def test_plot_risk_map_data_arrows_and_untraversable():
    # 10 columns at 5 deg, 10 at 25 deg (outside the 20 deg domain), rising in +y
    z = np.zeros((20, 20))
    z[:, :10] = np.arange(20)[:, None] * 0.5 * math.tan(math.radians(5.0))
    z[:, 10:] = np.arange(20)[:, None] * 0.5 * math.tan(math.radians(25.0))
    terrain = Terrain.from_heightmap(z, 0.5)
    rm = risk_map(terrain, speed=0.2)
    out = plot_risk_map(rm, terrain, arrows=5)
    assert list(out["image"].get_extent()) == _extent(terrain)
    np.testing.assert_array_equal(np.ma.filled(out["image"].get_array(), np.nan), rm.top_safe_speed)
    assert out["image"].get_clim() == (0.0, rm.max_speed)
    marked = ~np.ma.getmaskarray(out["untraversable"].get_array())
    np.testing.assert_array_equal(marked, ~rm.traversable)
    # (columns 9 and 10 mix both slopes in their central differences)
    assert marked[:, 11:].all() and not marked[:, :9].any()
    # arrows every 4 cells, only where a best heading exists (not on the untraversable half)
    ii, jj = out["arrow_cells"]
    assert ii.size > 0 and np.all(jj < 10)
    xc, yc = terrain.cell_centres()
    q = out["quiver"]
    np.testing.assert_allclose(q.get_offsets(), np.column_stack([xc[jj], yc[ii]]))
    np.testing.assert_allclose(q.U, np.cos(rm.best_heading[ii, jj]))
    np.testing.assert_allclose(q.V, np.sin(rm.best_heading[ii, jj]))
    frac = plot_risk_map(rm, what="safe_heading_fraction", arrows=0)
    np.testing.assert_array_equal(frac["image"].get_array(), rm.safe_heading_fraction)
    assert frac["quiver"] is None and frac["image"].get_clim() == (0.0, 1.0)
    assert "0.2 m/s" in frac["colorbar"].ax.get_ylabel()


def test_plot_risk_map_bad_arguments(ramp, flat_terrain):
    rm = risk_map(ramp)
    with pytest.raises(UnknownNameError, match="unknown risk map quantity 'speed'; valid: "
                                                 "top_safe_speed, safe_heading_fraction"):
        plot_risk_map(rm, ramp, what="speed")
    with pytest.raises(ParameterError, match="not the terrain it was computed on"):
        plot_risk_map(rm, flat_terrain)


def test_plot_paths_lines_markers_and_ramp(ramp, cases):
    out = plot_paths(ramp, cases, LABELS, start=(5.0, 1.0, 90.0), goal=(5.0, 9.0), ramp=(3.0, 7.0))
    assert len(out["lines"]) == len(cases)
    for line, traj, label, k in zip(out["lines"], cases, LABELS, range(3)):
        x, y = line.get_data()
        np.testing.assert_array_equal(x, traj.x)
        np.testing.assert_array_equal(y, traj.y)
        assert line.get_label() == label and line.get_color() == f"C{k}"
    assert list(out["start"].get_data()[0]) == [5.0] and list(out["start"].get_data()[1]) == [1.0]
    assert list(out["goal"].get_data()[1]) == [9.0]
    lo, hi, _span = out["ramp"]
    assert list(lo.get_ydata()) == [3.0, 3.0] and list(hi.get_ydata()) == [7.0, 7.0]
    assert list(out["terrain"]["image"].get_extent()) == _extent(ramp)
    assert out["ax"].get_xlim() == (0.0, 10.0) and out["ax"].get_ylim() == (0.0, 10.0)


def test_plot_paths_without_options(ramp, cases):
    out = plot_paths(ramp, cases[:1], LABELS[:1])
    assert out["start"] is None and out["goal"] is None and out["ramp"] == []


def test_plot_velocity_lines_are_the_trajectories(cases):
    out = plot_velocity(cases, LABELS)
    assert len(out["lines"]) == len(cases)
    for line, traj in zip(out["lines"], cases):
        np.testing.assert_array_equal(line.get_xdata(), traj.t)
        np.testing.assert_array_equal(line.get_ydata(), traj.v)
    np.testing.assert_allclose(cases[0].v[-1], 0.15)


def test_plot_risks_lines_and_threshold(cases):
    out = plot_risks(cases, LABELS)
    assert len(out["rho_s"]) == len(out["rho_beta"]) == len(cases)
    for ls, lb, traj, k in zip(out["rho_s"], out["rho_beta"], cases, range(3)):
        np.testing.assert_array_equal(ls.get_xdata(), traj.t)
        np.testing.assert_array_equal(ls.get_ydata(), traj.rho_s)
        np.testing.assert_array_equal(lb.get_ydata(), traj.rho_beta)
        assert ls.get_linestyle() == "-" and lb.get_linestyle() == "--"
        assert ls.get_color() == lb.get_color() == f"C{k}"
    assert list(out["threshold"].get_ydata()) == [1.0, 1.0]
    # the climb reaches the ramp: risk rises above its flat-ground bias there
    assert cases[0].rho_s.max() > cases[0].rho_s[0]


def test_plot_risks_with_off_domain_samples(cases):
    # inf (off the model's domain) leaves a gap and does not break the axis limits
    t = cases[0]
    rho = t.rho_s.copy()
    rho[3:6] = np.inf
    bent = Trajectory(**{**t.as_dict(), "rho_s": rho})
    out = plot_risks([bent], ["x"])
    assert np.isfinite(out["ax"].get_ylim()).all()


def test_plot_sweep_layout(ramp, cases):
    # two cases share one risk panel (more get small multiples: test_plotting_extents.py)
    cases, LABELS = cases[:2], globals()["LABELS"][:2]
    fig, axes = plot_sweep(ramp, cases, LABELS, title="alpha sweep", start=(5, 1), goal=(5, 9),
                           ramp=(3, 7))
    assert len(axes) == 3 and fig.get_suptitle() == "alpha sweep"
    assert [ax.get_title(loc="left") for ax in axes] == ["(a) paths", "(b) linear velocity",
                                                         "(c) risk metrics"]
    paths, velocity, risks = axes
    # (a) one line per case, plus the two ramp edges and the start and goal markers
    drawn = [line for line in paths.get_lines() if line.get_label() in LABELS]
    assert [line.get_label() for line in drawn] == LABELS
    np.testing.assert_array_equal(drawn[1].get_xdata(), cases[1].x)
    assert len(paths.get_lines()) == len(cases) + 4
    # (b) one line per case; (c) two per case and the threshold at 1
    assert len(velocity.get_lines()) == len(cases)
    np.testing.assert_array_equal(velocity.get_lines()[1].get_ydata(), cases[1].v)
    assert len(risks.get_lines()) == 2 * len(cases) + 1
    assert list(risks.get_lines()[-1].get_ydata()) == [1.0, 1.0]
    fig.canvas.draw()                                         # renders under Agg


def test_case_and_label_counts_must_match(ramp, cases):
    for fn, args in ((plot_velocity, ()), (plot_risks, ()), (plot_paths, (ramp,))):
        with pytest.raises(ParameterError, match="labels must have one entry per trajectory: "
                                                 "got 2 labels for 3 trajectories"):
            fn(*args, cases, LABELS[:2])


def test_a_terrain_in_map_coordinates_is_labelled_from_its_origin():
    """Issue 20: UTM coordinates (500,000 m east) printed overlapping 6-digit tick labels."""
    import numpy as np

    from ompl_slip import Terrain
    from ompl_slip.plotting import plot_terrain

    ax = plot_terrain(Terrain(np.zeros((400, 400)), 0.5, (500000.0, 4100000.0)))["ax"]
    ax.figure.canvas.draw()
    xs = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert ax.get_xlabel() == "x - 500000 [m]" and ax.get_ylabel() == "y - 4100000 [m]"
    assert 2 <= len(xs) <= 6 and all(len(t) <= 4 for t in xs), xs      # 0 .. 200 m, not 500000 ..
    ax = plot_terrain(Terrain(np.zeros((40, 40)), 0.5))["ax"]
    assert ax.get_xlabel() == "x [m]"


def test_robustness_tradeoff_plots_each_kind():
    from ompl_slip.plotting import plot_robustness_tradeoff

    pts = [{"alpha": 0.7, "slope_sigma": 2.0, "kind": "nominal", "duration_median_s": 200.0, "exceed_runs_median": 0.8},
           {"alpha": 0.7, "slope_sigma": 2.0, "kind": "aware", "duration_median_s": 450.0, "exceed_runs_median": 0.1},
           {"alpha": 0.9, "slope_sigma": 2.0, "kind": "aware", "duration_median_s": None, "exceed_runs_median": None}]
    out = plot_robustness_tradeoff(pts)
    assert out["artists"]["nominal"].get_offsets().tolist() == [[80.0, 200.0]]
    assert out["artists"]["aware"].get_offsets().tolist() == [[10.0, 450.0]]   # the unsolved point is left out
