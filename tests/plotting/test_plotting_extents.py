"""Every figure family of ompl_slip.plotting reads: its text (titles, labels, tick labels,
legends) lies within the figure, legends of the plan views stay off the map, the drive's
level ground has its colour on the colour bar, the default risk map's heading panel holds
more than 0 and 1 (issue 32.7; the figures were also looked at)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ompl_slip import RiskModel, SlipModel, Terrain
from ompl_slip import plotting as P
from ompl_slip.motion.rover import Rover
from ompl_slip.motion.trajectory import evaluate, simulate


@pytest.fixture(scope="module")
def ramp() -> Terrain:
    """Flat for y < 3, 15 deg up to y = 7, a plateau beyond; 10 m x 10 m at 0.25 m."""
    c = (np.arange(40) + 0.5) * 0.25
    rise = np.clip(c - 3.0, 0.0, 4.0) * math.tan(math.radians(15.0))
    return Terrain.from_heightmap(np.tile(rise[:, None], (1, 40)), 0.25)


@pytest.fixture(scope="module")
def climbs(ramp):
    """Four climbs from (5, 1), as a four-case sweep draws them."""
    rover, out = Rover(), []
    for speed, turn in ((0.15, 0.0), (0.1, 0.02), (0.05, -0.03), (0.12, 0.01)):
        w = speed / rover.wheel_radius
        controls = [(w - turn, w + turn), (w, w)]
        samples, _ = simulate((5.0, 1.0, math.pi / 2), controls, [20.0, 30.0], rover, dt=0.5)
        out.append(evaluate(ramp, rover, SlipModel(), RiskModel(), samples, controls))
    return out


LONG = ["slope15 m=20 kg α=0.5", "slope15 m=20 kg α=0.7", "slope15 m=80 kg α=0.5", "slope15 m=80 kg α=0.7"]


def _campaign():
    from ompl_slip.campaign.table import CaseStats

    rng = np.random.default_rng(1)
    return P.plot_campaign([CaseStats(case=c, n_runs=5, n_solved=4, n_failed=1, n_error=0, medians={},
                                      solve_times=rng.uniform(0.1, 10, 5), durations=rng.uniform(150, 400, 4))
                            for c in LONG], title="campaign: runs.csv")["figure"]


def _benchmark():
    runs = {n: [SimpleNamespace(time=0.5 + k, solved=True, path_duration=200.0 + 10 * k) for k in range(3)]
            for n in ("RRT", "KPIECE1", "SST")}
    summary = [SimpleNamespace(success_rate=1.0) for _ in runs]
    result = SimpleNamespace(planners=tuple(runs), runs_of=runs.__getitem__, summary=lambda: summary,
                             optimizing=("SST",), time_limit=10.0, run_count=3, name="ompl-slip_slope15")
    return P.plot_benchmark(result)["figure"]


def _drive(terrain):
    from ompl_slip.adaptation.drive import DriveResult

    drives = []
    for adapt in (True, False):
        st = np.column_stack([np.full(11, 5.0), np.linspace(1, 8, 11), np.full(11, math.pi / 2)])
        drives.append(DriveResult(adapt=adapt, states=st, controls=np.ones((10, 2)), durations=np.full(10, 0.25),
                                  true_rho_s=np.linspace(0.3, 1.2, 10), true_rho_beta=np.full(10, 0.4), arrived=True,
                                  time_s=10.0, estimates=[(t, {"a1": 0.5, "b1": 0.3}) for t in range(3)],
                                  replans=[{"t": 1.0}]))
    return P.plot_drive(drives, ["adaptive", "fixed model"], SlipModel(), terrain=terrain)["figure"]


def _riskmap(terrain):
    from matplotlib.figure import Figure

    from ompl_slip.safety.riskmap import risk_map

    rm = risk_map(terrain, speed=0.1)
    fig = Figure(figsize=(13, 5.2), layout="constrained")     # as ompl-slip riskmap --plot draws it
    for ax, what in zip(fig.subplots(1, 2), ("top_safe_speed", "safe_heading_fraction")):
        P.plot_risk_map(rm, terrain, what, ax=ax)
    return fig


def _fit():
    from ompl_slip.models.dataset import synthetic_dataset

    return P.plot_fit(SlipModel(), synthetic_dataset(seed=1))["figure"]


def _tradeoff():
    pts = [dict(alpha=a, slope_sigma=s, kind=k, duration_median_s=200 + 50 * s, exceed_runs_median=0.1 * s)
           for a in (0.7, 0.9) for s in (1, 2) for k in ("nominal", "aware")]
    return P.plot_robustness_tradeoff(pts)["figure"]


FAMILIES = {   # the four-case sweep: below, with its legends
    "sweep, 1 case": lambda t, c: P.plot_sweep(t, c[:1], LONG[:1], title="plan.png", start=(5, 1), goal=(5, 9))[0],
    "campaign": lambda t, c: _campaign(),
    "benchmark": lambda t, c: _benchmark(),
    "drive": lambda t, c: _drive(t),
    "riskmap": lambda t, c: _riskmap(t),
    "fit": lambda t, c: _fit(),
    "robustness tradeoff": lambda t, c: _tradeoff(),
}


def _draw(fig):
    """Lay out and draw ``fig`` (at a low dpi: the layout is in inches and points, and drawing is faster)."""
    fig.set_dpi(40)
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _outside(fig) -> list[str]:
    """Axes (with their titles, labels, tick labels and legends) and the suptitle that reach
    past the figure's edges, by more than a pixel."""
    _draw(fig)
    r = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    boxes = [(f"axes {k} ({ax.get_title(loc='left') or ax.get_title()!r})", ax.get_tightbbox(r))
             for k, ax in enumerate(fig.axes)]
    if fig._suptitle is not None:
        boxes.append(("suptitle", fig._suptitle.get_window_extent(r)))
    return [f"{name}: x {b.x0:.0f}..{b.x1:.0f} of {W:.0f}, y {b.y0:.0f}..{b.y1:.0f} of {H:.0f}"
            for name, b in boxes if b.x0 < -1 or b.y0 < -1 or b.x1 > W + 1 or b.y1 > H + 1]


@pytest.mark.parametrize("family", list(FAMILIES))
def test_text_lies_within_the_figure(family, ramp, climbs):
    fig = FAMILIES[family](ramp, climbs)
    assert _outside(fig) == []


def test_sweep_legends_are_off_the_map_and_risks_are_small_multiples(ramp, climbs):
    fig, axes = P.plot_sweep(ramp, climbs, LONG, title="alpha sweep", start=(5, 1), goal=(5, 9), ramp=(3, 7))
    assert _outside(fig) == []
    r = fig.canvas.get_renderer()
    paths = axes[0]
    assert not paths.get_legend().get_window_extent(r).overlaps(paths.get_window_extent(r))
    assert axes[1].get_legend() is None                       # (a)'s legend keys the colours
    risks = axes[2:]
    assert len(risks) == 4                                    # one panel per case, one scale
    assert len({ax.get_ylim() for ax in risks}) == 1
    for k, (ax, traj) in enumerate(zip(risks, climbs)):
        s, b = ax.get_lines()[:2]
        np.testing.assert_array_equal(s.get_ydata(), traj.rho_s)
        np.testing.assert_array_equal(b.get_ydata(), traj.rho_beta)
        assert s.get_color() == f"C{k}" and ax.get_legend().get_title().get_text() == LONG[k]
        assert not ax.get_legend().get_window_extent(r).overlaps(ax.get_window_extent(r))


def test_drive_level_ground_is_on_the_colour_bar(ramp):
    fig = _drive(ramp)
    image = fig.axes[0].images[0]
    bar = image.colorbar
    lowest = image.to_rgba(np.nanmin(ramp.heights))            # the level ground's colour
    assert bar is not None and bar.vmin == pytest.approx(np.nanmin(ramp.heights))
    # Greys: white at the bar's foot (gist_earth's foot was black, a sliver of its bar)
    assert np.allclose(lowest[:3], image.cmap(0.0)[:3]) and min(lowest[:3]) > 0.95


def test_riskmap_default_speed_shows_a_heading_fraction(tmp_path, cli):
    """At the top speed (the old default) every cell of a 15 deg ramp is 0 or 1; at the default
    a third of it (0.1 m/s), the ramp's cells are safe for part of the circle."""
    from ompl_slip.safety.riskmap import risk_map

    c = (np.arange(24) + 0.5) * 0.5
    z = np.tile((np.clip(c - 3.0, 0.0, 6.0) * math.tan(math.radians(15.0)))[:, None], (1, 12))
    np.save(tmp_path / "ramp.npy", z)
    code, out, err = cli(["riskmap", "--terrain", str(tmp_path / "ramp.npy"), "--cell-size", "0.5", "--json"])
    import json

    doc = json.loads(out)
    assert code == 0 and doc["speed_mps"] == pytest.approx(0.1)
    t = Terrain.load(tmp_path / "ramp.npy", cell_size=0.5)
    on_ramp = t.mask & (t.slope_sets[..., 0] > math.radians(14.9))     # the cells wholly on the ramp
    assert on_ramp.sum() >= 12 * 8
    at_top = risk_map(t, speed=0.3).safe_heading_fraction[on_ramp]
    at_default = risk_map(t, speed=doc["speed_mps"]).safe_heading_fraction[on_ramp]
    assert (at_top == 0.0).all()
    assert ((at_default > 0.0) & (at_default < 1.0)).all()
