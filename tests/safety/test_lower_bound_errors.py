"""The lower bound under declared input errors (ompl_slip.safety.lower_bound with ``uncertainty``):
its speed polygons relax the checker's moment bound (docs/lower_bound.md, "Under input errors")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import InputUncertainty, RiskModel, Rover, SlipModel
from ompl_slip.safety.lower_bound import lower_bound, speed_polygon
from ompl_slip.safety.risk_table import slip_amplitudes, terrain_risk_table
from ompl_slip.safety.riskmap import point_risks
from ompl_slip.safety.step_check import kernels
from ompl_slip.safety.uncertainty import cell_moments, moment_speed_limits, speed_limit_inputs
from ompl_slip.tolerances import TOL

START = (10.0, 3.0, math.pi / 2)
GOAL = (10.0, 17.0)
ISSUE = InputUncertainty(slope=2.0, heading=3.0, mass=10.0, speed=0.05)
LARGE = InputUncertainty(slope=3.0, heading=5.0, mass=20.0, speed=0.1)


def _chord(angles, radii, delta):
    """Distance from 0 along ``delta`` to the chord between the two corners of the piece that holds
    it (the triangle (0, corner k, corner k + 1) lies in the polygon K, so a velocity at most this
    far is in K)."""
    m = angles.size
    w = 2.0 * math.pi / m
    k = np.clip(((delta + math.pi) // w).astype(int), 0, m - 1)
    t1, t2 = angles[k], angles[k] + w
    r1, r2 = np.take_along_axis(radii, k, axis=1), np.take_along_axis(radii, (k + 1) % m, axis=1)
    den = r1 * np.sin(delta - t1) + r2 * np.sin(t2 - delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0.0, r1 * r2 * math.sin(w) / den, 0.0)


@pytest.mark.parametrize("unc, alpha", [(ISSUE, 0.7), (LARGE, 0.9), (InputUncertainty(heading=5.0), 0.7)])
def test_every_speed_the_checker_accepts_is_in_the_polygon(unc, alpha):
    # 4000 random (slope, heading, wheel speed) on one plane each: wherever the checker's value
    # (point_risks: the larger of the exact risk and the moment bound, what the step check
    # computes on a one-plane cell) keeps both factors below 1, the velocity r omega u(delta) lies
    # in the cell's polygon built from the same moment row; and the polygons are tight: at the
    # checker's own top speed per heading the polygon's radius is a median < 1.1 of it (9 and 15 deg)
    rover, model, risk = Rover(mass=50.0), SlipModel(), RiskModel(alpha=alpha)
    rng = np.random.default_rng(30)
    slopes = np.radians(np.array([0.0, 3.0, 6.0, 9.0, 12.0, 15.0]))
    sig = np.full(slopes.shape, math.radians(unc.slope))
    A, B = slip_amplitudes(slopes, model.a, model.b, rover.mass / model.reference_mass)
    rows = cell_moments(slopes, slopes, sig, unc, model, rover.mass)
    angles, radii = speed_polygon(A, B, rover=rover, slip_model=model, risk=risk, sectors_per_quarter=48,
                                  speed_inputs=speed_limit_inputs(rows), uncertainty=unc)
    i = rng.integers(0, slopes.size, 4000)
    delta = rng.uniform(-math.pi, math.pi, 4000)
    omega = rng.uniform(0.0, rover.max_speed / rover.wheel_radius, 4000)
    rs, rb = point_risks(model, risk, unc, slopes[i], delta, omega, rover.mass)
    ok = (rs < 1.0) & (rb < 1.0)
    reach = _chord(angles, radii[i], delta[:, None])[:, 0]
    assert ok.sum() > 500
    assert (rover.wheel_radius * omega[ok] <= reach[ok] * (1.0 + 1e-12)).all()
    # tightness: the checker's top speed on a 1/400 grid of wheel speeds at 36 headings
    grid = np.linspace(0.0, rover.max_speed / rover.wheel_radius, 401)
    d = np.linspace(-math.pi, math.pi, 36, endpoint=False) + 0.01
    ratios = []
    for k in (2, 5):
        rs, rb = point_risks(model, risk, unc, slopes[k], d[:, None], grid[None, :], rover.mass)
        safe = (rs < 1.0) & (rb < 1.0)
        top = rover.wheel_radius * np.where(safe.any(axis=1), grid[np.argmax(np.cumprod(safe, axis=1) == 0, axis=1) - 1], 0.0)
        reach = _chord(angles, radii[[k]], d[None, :])[0]
        ratios.extend(reach[top > 0.0] / top[top > 0.0])
    assert np.median(ratios) < 1.1                     # measured 1.034, 1.071, 1.000


@pytest.mark.parametrize("name", ["rotated_ramp", "cross_slope"])
def test_the_step_check_under_errors_accepts_nothing_outside_the_polygons(name, request):
    # the step check's own value (kernels.pose_risks over each cell's ground set, its parts, the
    # moment rows of uncertainty.moment_tables) at 3000 random poses, headings and speeds: every
    # accepted velocity is inside the polygon lower_bound builds for that cell (the steepest
    # part's plane at its centre azimuth, the same moment rows); a ramp rotated 30 deg has
    # crease cells whose ground sets span both planes
    from ompl_slip.safety.lower_bound import _Polygons
    from ompl_slip.terrain.synthetic import rotated_ramp
    from ompl_slip.terrain.terrain import Terrain

    terrain = Terrain.from_mesh(rotated_ramp(30.0), 0.1) if name == "rotated_ramp" else request.getfixturevalue(name)
    rover, model, risk = Rover(mass=50.0), SlipModel(), RiskModel()
    t = terrain_risk_table(terrain, rover, model, risk, ISSUE)
    m = kernels.model_for(t, bounds=terrain.bounds, wheel_radius=rover.wheel_radius, track=rover.track,
                          step_size=0.25, max_length=rover.max_speed * 0.25, slip_mode=False,
                          nominal_speed=rover.max_speed, both=False, straight=TOL.straight_arc, zero=TOL.zero)
    cells_mv = memoryview(t.cells).cast("B").cast("d")
    sets, parts = terrain.slope_sets, terrain.ground_sets
    steep = np.argmax(np.nan_to_num(parts[..., 1], nan=-np.inf), axis=2)[..., None, None]
    part = np.take_along_axis(parts, steep, axis=2)[:, :, 0, :]
    cells = np.flatnonzero((terrain.mask & np.isfinite(sets[..., 1])).ravel())
    azimuth = np.nan_to_num(0.5 * (part[..., 2] + part[..., 3])).ravel()[cells]
    sig = ISSUE.slope_raster(terrain.shape).ravel()[cells]
    speed = speed_limit_inputs(cell_moments(sets[..., 0].ravel()[cells], sets[..., 1].ravel()[cells], sig, ISSUE,
                                            model, rover.mass))
    polys = _Polygons(sets[..., 1].ravel()[cells], azimuth, rover=rover, slip_model=model, risk=risk,
                      sectors_per_quarter=96, motion="ideal", speed_inputs=speed, uncertainty=ISSUE)
    where = np.full(terrain.shape[0] * terrain.shape[1], -1)
    where[cells] = np.arange(cells.size)
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = terrain.bounds
    accepted = 0
    for _ in range(3000):
        x, y = rng.uniform(x0 + 0.1, x1 - 0.1), rng.uniform(y0 + 0.1, y1 - 0.1)
        th, om = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, rover.max_speed / rover.wheel_radius)
        ts, tb = math.tanh(model.a[2] * om), math.tanh(model.b[2] * om)
        rs, rb = kernels.pose_risks(m, cells_mv, x, y, math.cos(th), math.sin(th), ts, tb)
        if not (rs < 1.0 and rb < 1.0):
            continue
        i, j = terrain.cell_index(x, y)
        c = where[i * terrain.shape[1] + j]
        assert c >= 0
        delta = np.array([(th - polys.azimuth[c] + math.pi) % (2.0 * math.pi) - math.pi])
        reach = _chord(polys.angles, polys.radii[[polys.group[c]]], delta[:, None])[0, 0]
        assert rover.wheel_radius * om <= reach * (1.0 + 1e-12), (x, y, th, om, rs, rb)
        accepted += 1
    assert accepted > 300


def test_the_speed_limits_by_hand():
    # no input error but the heading's, slope 0 (A = B = 0 in every moment): the slip ratio is
    # a5 = -0.0335 at every speed, so G_s = 0.335 + c(0.7) 0.1 = 0.335 + 0.1159 < 1 (no limit);
    # the slip angle |b5| / beta_th + 0.1159 = 0.065 + 0.1159 < 1: the limit is the top speed
    model, risk = SlipModel(), RiskModel()
    inputs = speed_limit_inputs(np.zeros((1, 6)))
    w = moment_speed_limits(inputs, [0.9], [1.0], [0.0], [0.4], 1.8, InputUncertainty(heading=3.0), model, risk)
    assert w.shape == (1, 1) and w[0, 0] == 1.8
    # one cell with E A' M' S' = 0.2 exactly (no variance), climbing straight up (cos 1, sin 0),
    # no other error: G_s(t) = (a5 + 0.2 t) / 0.1 + 0.1159 = 1 at t = (0.8841 / 10 + 0.0335) / 0.2
    # = 0.60955, omega = atanh(t) / a3 = 0.70805 / 1.4396 = 0.4918 rad/s
    inputs = speed_limit_inputs(np.array([[0.2, 0.2, 0.0, 0.0, 0.0, 0.0]]))
    unc = InputUncertainty(heading=1e-9)
    w = moment_speed_limits(inputs, [1.0], [1.0], [0.0], [0.0], 1.8, unc, model, risk)
    c = risk.cvar_coefficient
    t = ((1.0 - c * 0.1) / 10.0 + 0.0335) / 0.2
    assert w[0, 0] == pytest.approx(math.atanh(t) / model.a[2], rel=1e-6)
    assert w[0, 0] == pytest.approx(0.4918, abs=5e-4)


def test_the_bound_under_errors_is_sound_and_tighter(slope15):
    # under the issue's errors the bound rises from the exact-input 69.8 s (which holds for them
    # too) to the moment bound's relaxation, and stays below a feasible aware climb: the straight
    # climb up x = 10 at the checker's safe ramp speed (3 m flat + 2.5 m to the disc at 0.3 m/s,
    # the 8 m ramp at the largest speed whose checker value at delta = 0 is below 1)
    rover, model, risk = Rover(mass=50.0), SlipModel(), RiskModel()
    exact = lower_bound(slope15, START, GOAL, 0.5, rover=rover)
    aware = lower_bound(slope15, START, GOAL, 0.5, rover=rover, uncertainty=ISSUE)
    assert aware is not exact and aware.seconds > 1.5 * exact.seconds
    grid = np.linspace(0.0, rover.max_speed / rover.wheel_radius, 4001)
    rs, rb = point_risks(model, risk, ISSUE, math.radians(15.0), 0.0, grid, rover.mass)
    top = grid[np.argmax(~((rs < 1.0) & (rb < 1.0))) - 1] * rover.wheel_radius
    straight = (3.0 + 2.5) / 0.3 + 8.0 / top
    assert aware.seconds <= straight
    # no error declared: the exact-input object itself (cached under the same key)
    assert lower_bound(slope15, START, GOAL, 0.5, rover=rover, uncertainty=InputUncertainty()) is exact
