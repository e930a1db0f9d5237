"""Risk maps: hand-computed flat ground, brute force on a 15 deg plane, properties (alpha, mass,
speed), domain and holes, agreement with scalar SlipModel/RiskModel calls, bands, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ompl_slip.terrain.raster
from ompl_slip import ParameterError, RiskModel, SlipModel, Terrain
from ompl_slip.models.risk import cvar_coefficient
from ompl_slip.safety.risk_table import slip_amplitudes
from ompl_slip.safety.riskmap import RiskMap, risk_map
from ompl_slip.motion.rover import Rover
from ompl_slip.terrain.synthetic import dem_like_heights
from ompl_slip.tolerances import TOL

V_MAX = 0.3  # Rover() top speed [m/s]: 0.3 / 0.168 rad/s on a 0.168 m wheel


def _plane(slope_deg: float, azimuth_deg: float, n: int = 20, h: float = 0.5) -> Terrain:
    """A planar heightmap rising towards yaw ``azimuth_deg`` (central differences: exact slope)."""
    c = (np.arange(n) + 0.5) * h
    x, y = np.meshgrid(c, c)
    a = math.radians(azimuth_deg)
    z = math.tan(math.radians(slope_deg)) * (math.cos(a) * x + math.sin(a) * y)
    return Terrain.from_heightmap(z, h)


def _fan(n: int = 40, h: float = 0.5, max_deg: float = 19.5) -> Terrain:
    """Slope rising in +x, its inclination growing linearly from 0 to ``max_deg`` along x."""
    gamma = np.radians(np.linspace(0.0, max_deg, n))
    z = np.cumsum(np.tan(gamma)) * h
    return Terrain.from_heightmap(np.tile(z, (n, 1)), h)


def _scalar_risks(terrain: Terrain, x: float, y: float, yaw: float, speed: float,
                  mass: float = 50.0, alpha: float = 0.7) -> tuple[float, float]:
    """rho(R_s), rho(R_beta) at the worst of the cell's ground set (each part's polar box of
    Terrain.ground_sets, as the checker reads them), through
    scalar SlipModel / RiskModel calls (a second implementation): the risk is monotone in the
    amplitude's magnitude only piecewise but convex in it, so the slope range's ends; over the
    azimuth interval the ends and the critical headings inside (fall line, contour) are the
    candidates (module proof of ompl_slip.safety.step_check)."""
    i, j = terrain.cell_index(x, y)
    worst = (-math.inf, -math.inf)
    for lo, hi, az_lo, az_hi in (tuple(float(v) for v in part) for part in terrain.ground_sets[i, j]):
        azs = [az_lo, az_hi] + [yaw - k * math.pi / 2 + 2 * math.pi * n for k in range(4) for n in (-1, 0, 1)
                                if az_lo <= yaw - k * math.pi / 2 + 2 * math.pi * n <= az_hi]
        for g in (lo, hi):
            for az in azs:
                gamma, psi = ompl_slip.terrain.raster.slope_and_heading_scalar(g, az, yaw)
                s, beta = SlipModel().slip(gamma, psi, speed / 0.168, mass)
                rs, rb = RiskModel(alpha=alpha).risks(s, beta)
                worst = (max(worst[0], float(rs)), max(worst[1], float(rb)))
    return worst


def _safe(terrain, x, y, yaw, speed, **kw) -> bool:
    rho_s, rho_b = _scalar_risks(terrain, x, y, yaw, speed, **kw)
    return rho_s < 1.0 and rho_b < 1.0


@pytest.fixture(scope="module")
def ramp15() -> Terrain:
    """A uniform 15 deg plane rising towards yaw 30 deg (not along an axis)."""
    return _plane(15.0, 30.0)


@pytest.fixture(scope="module")
def ramp15_map(ramp15) -> RiskMap:
    return risk_map(ramp15, speed=0.1)


# ---- flat ground by hand ----------------------------------------------------------------------


def test_flat_ground_top_speed_is_max_speed(flat_terrain):
    # On level ground every slip term has tan(a2 * 0) = 0: s = a5 = -0.0335, beta = b5 = -0.0065
    # at any heading and speed. alpha = 0.7: bias = sigma * phi(Phi^-1(0.7)) / 0.3
    #   = 0.1 * 1.158975 = 0.1158975
    # rho(R_s)    = |-0.0335| / 0.1 + 0.1158975 = 0.335 + 0.1158975 = 0.4508975 < 1
    # rho(R_beta) = |-0.0065| / 0.1 + 0.1158975 = 0.065 + 0.1158975 = 0.1808975 < 1
    # so every heading is safe at every speed: the top safe speed is max_speed.
    rm = risk_map(flat_terrain)
    assert np.all(rm.top_safe_speed == V_MAX)
    assert np.all(rm.safe_heading_fraction == 1.0) and rm.traversable.all()
    assert np.isnan(rm.best_heading).all()                   # flat: every heading is the same
    np.testing.assert_allclose(rm.best_heading_risk, 0.4508975, atol=1e-7)
    assert rm.safe_headings.all()
    assert rm.bands_at(3.0, 4.0) == [(-math.pi, math.pi)]


def test_flat_ground_stays_full_speed_up_to_high_alpha(flat_terrain):
    # alpha = 0.999: Phi^-1 = 3.090232, phi = 0.0033671, / 0.001 = 3.3671;
    # rho(R_s) = 0.335 + 0.33671 = 0.67171 < 1: still max_speed everywhere
    assert cvar_coefficient(0.999) == pytest.approx(3.3671, abs=1e-4)
    rm = risk_map(flat_terrain, risk=RiskModel(alpha=0.999))
    assert np.all(rm.top_safe_speed == V_MAX)
    np.testing.assert_allclose(rm.best_heading_risk, 0.335 + 0.1 * cvar_coefficient(0.999))


def test_unsafe_standstill_makes_everything_zero(flat_terrain, caplog):
    # s_th = 0.03: rho(R_s) at standstill = 0.0335 / 0.03 + 0.1158975 = 1.2326 >= 1, on every
    # cell (the slip terms vanish at omega = 0), so nothing is safe anywhere
    rm = risk_map(flat_terrain, risk=RiskModel(s_th_up=0.03, s_th_low=0.03))
    assert np.all(rm.top_safe_speed == 0.0) and not rm.traversable.any()
    assert np.all(rm.safe_heading_fraction == 0.0) and not rm.safe_headings.any()
    assert "standstill is unsafe" in caplog.text


# ---- a uniform 15 deg plane against brute force ---------------------------------------------


def _brute_force(terrain, x, y, yaws, speeds):
    """Largest grid speed safe at some grid heading, and that heading, by scanning all pairs
    with SlipModel / RiskModel on arrays."""
    gamma, psi = terrain.slope_and_heading(np.full(yaws.size, x), np.full(yaws.size, y), yaws)
    s, beta = SlipModel().slip(gamma[:, None], psi[:, None], speeds[None, :] / 0.168, 50.0)
    ok = np.asarray(RiskModel().traversable(s, beta))
    top = np.where(ok, speeds[None, :], -1.0).max(axis=1)       # per heading
    k = int(np.argmax(top))
    return float(top[k]), float(yaws[k])


def test_ramp15_matches_brute_force(ramp15, ramp15_map):
    i, j = 7, 11
    xc, yc = ramp15.cell_centres()
    x, y = float(xc[j]), float(yc[i])
    top = float(ramp15_map.top_safe_speed[i, j])
    best = float(ramp15_map.best_heading[i, j])
    assert 0.0 < top < V_MAX
    # 1) every heading (0.25 deg steps) and speed (1e-4 m/s steps). Near its optimum the speed
    #    limit changes by at most ~0.95 m/s per rad of heading (measured), so the grid's best
    #    lies within 0.95 * (0.25 deg / 2 = 2.18e-3 rad) + 1e-4 = 2.2e-3 m/s below the
    #    exact top, and never above it.
    v_coarse, yaw_coarse = _brute_force(ramp15, x, y, np.radians(np.arange(0.0, 360.0, 0.25)),
                                        np.arange(0.0, V_MAX + 1e-9, 1e-4))
    assert top - 2.2e-3 <= v_coarse <= top + TOL.risk_map_speed
    # 2) around the coarse optimum: +-1 deg in 0.001 deg steps, speeds in 1e-5 m/s steps:
    #    within 0.95 * 8.7e-6 + 1e-5 = 1.9e-5 m/s
    yaws = np.radians(math.degrees(yaw_coarse) + np.arange(-1.0, 1.0, 1e-3))
    v_fine, yaw_fine = _brute_force(ramp15, x, y, yaws,
                                    np.arange(v_coarse - 1e-3, v_coarse + 3e-3, 1e-5))
    assert top - 1.9e-5 <= v_fine <= top + TOL.risk_map_speed
    # the best heading is the brute-force one or its mirror image about the fall line
    # (uphill at 30 deg): the map reports the counter-clockwise one
    mirror = 2.0 * math.radians(30.0) - yaw_fine
    gap = min(abs(math.remainder(best - yaw_fine, 2 * math.pi)),
              abs(math.remainder(best - mirror, 2 * math.pi)))
    assert gap < math.radians(0.05)
    delta = ramp15_map.best_heading_from_uphill[i, j]
    assert math.remainder(best - math.radians(30.0) - delta, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-12)


def test_ramp15_best_heading_balances_both_risks(ramp15, ramp15_map):
    # where the top speed is risk-limited, both risks reach 1 together at the best heading (the
    # "balanced angle" of the paper's Section 4.3): a hair slower is safe, a hair faster is not
    i, j = 3, 5
    x, y = (float(c) for c in (ramp15.cell_centres()[0][j], ramp15.cell_centres()[1][i]))
    top, best = float(ramp15_map.top_safe_speed[i, j]), float(ramp15_map.best_heading[i, j])
    rho_s, rho_b = _scalar_risks(ramp15, x, y, best, top)
    assert rho_s == pytest.approx(1.0, abs=1e-6) and rho_b == pytest.approx(1.0, abs=1e-6)
    assert _safe(ramp15, x, y, best, top - 1e-6)
    assert not any(_safe(ramp15, x, y, yaw, top + 1e-4)
                   for yaw in np.radians(np.arange(0, 360, 0.1)))
    # climbing diagonally: between straight up and the contour
    assert math.radians(10) < ramp15_map.best_heading_from_uphill[i, j] < math.radians(60)


# ---- properties ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fan() -> Terrain:
    return _fan()


def test_top_speed_falls_with_alpha(fan):
    tops = [risk_map(fan, risk=RiskModel(alpha=a)).top_safe_speed for a in (0.5, 0.7, 0.9, 0.95)]
    for lo, hi in zip(tops, tops[1:]):
        assert np.all(hi <= lo + TOL.risk_map_speed)
        limited = lo < V_MAX - 1e-3
        assert limited.any() and np.all(hi[limited] < lo[limited])   # strictly where risk-limited


def test_top_speed_rises_with_mass(fan):
    tops = [risk_map(fan, rover=Rover(mass=m)).top_safe_speed for m in (20.0, 40.0, 60.0, 80.0)]
    for light, heavy in zip(tops, tops[1:]):
        assert np.all(heavy >= light - TOL.risk_map_speed)
        limited = heavy < V_MAX - 1e-3
        assert np.all(heavy[limited] > light[limited])


def test_top_speed_falls_with_slope(fan):
    # the fan steepens along x: the top safe speed never rises along a row
    top = risk_map(fan).top_safe_speed
    assert np.all(np.diff(top, axis=1) <= TOL.risk_map_speed)
    assert top[0, 0] == V_MAX and top[0, -1] < 0.1


def test_safe_heading_fraction_shrinks_with_speed(fan):
    fractions = [risk_map(fan, speed=v).safe_heading_fraction for v in (0.0, 0.1, 0.2, 0.3)]
    assert np.all(fractions[0] == 1.0)                        # standstill is safe at any heading
    for slow, fast in zip(fractions, fractions[1:]):
        assert np.all(fast <= slow + 1e-12)


def test_safe_at_a_speed_iff_below_top_speed(fan):
    # some heading is safe at v exactly where v < top safe speed (both from the map)
    for v in (0.05, 0.12, 0.25):
        rm = risk_map(fan, speed=v)
        some = rm.safe_heading_fraction > 0.0
        top = rm.top_safe_speed
        assert np.all(some[top > v + 1e-6]) and not np.any(some[top < v - 1e-6])


# ---- domain and holes ------------------------------------------------------------------------


def test_off_domain_cells_are_untraversable():
    # 25 deg > the model's 20 deg domain
    rm = risk_map(_plane(25.0, 0.0, n=6))
    assert np.all(rm.top_safe_speed == 0.0) and not rm.traversable.any()
    assert not rm.in_domain.any() and np.isnan(rm.best_heading).all()
    assert np.all(rm.safe_heading_fraction == 0.0) and not rm.safe_headings.any()
    assert rm.bands_at(1.0, 1.0) == []


def test_crater_walls_are_zero_and_the_rest_is_not(crater):
    rm = risk_map(crater)
    # a cell is off the domain when any ground of its set is (its steepest slope, Terrain.slope_sets)
    steep = crater.mask & ~(crater.slope_sets[..., 1] <= SlipModel().max_slope)
    assert steep.any()
    assert np.all(rm.top_safe_speed[steep] == 0.0)
    assert np.all(rm.traversable == (crater.mask & ~steep))
    assert np.all(rm.top_safe_speed[~steep] > 0.0)


def _source_risks(terrain, x, y, yaw, speed, surface):
    """Largest (rho_s, rho_beta) on a DEM's ``surface`` at points ``x, y`` (arrays) travelling at
    ``yaw`` (rad) and ``speed`` (m/s): the models at the source's own gradient."""
    gx, gy = terrain.ground.gradient_at(x, y, surface)
    slope, az = np.arctan(np.hypot(gx, gy)), np.arctan2(gy, gx)
    gamma, psi = ompl_slip.terrain.raster.slope_and_heading(slope, az, yaw)
    rs, rb = RiskModel().risks(*SlipModel().slip(gamma, psi, speed / 0.168, 50.0))
    return float(np.max(rs)), float(np.max(rb))


@pytest.mark.parametrize("surface", ["any", "sw-ne"])
def test_the_parts_of_a_set_are_judged_each_on_its_own_and_hold_on_the_source(surface):
    """A DEM's cells ("any": the four quarter boxes of the patch's gradient box; a triangulation:
    its two triangles) are judged part by part (issue 36): the top safe speed is at least the one
    box's of their union everywhere and above it on some cells (8 % and 6 % of this field's risk-
    limited and full-speed cells, measured), the safe headings hold the union's, and on the
    source, at 200 random points of every sampled cell on every surface the promise covers, the
    best heading is safe just below the top speed and every heading called safe is safe."""
    z = dem_like_heights(40, 0.5, max_slope_deg=16.0, seed=3)
    terrain = Terrain.from_heightmap(z, 0.5, surface=surface)
    box = terrain.with_sets(ground_sets=terrain.slope_sets[:, :, None, :])   # one polar box per cell
    rm, rb = risk_map(terrain, speed=0.2, n_headings=24), risk_map(box, speed=0.2, n_headings=24)
    ok = rm.traversable
    assert np.array_equal(ok, rb.traversable)
    assert np.all(rm.top_safe_speed[ok] >= rb.top_safe_speed[ok])
    assert (rm.top_safe_speed[ok] > rb.top_safe_speed[ok] + 1e-3).mean() > 0.02
    assert np.all(rm.safe_headings | ~rb.safe_headings) and rm.safe_headings.sum() > rb.safe_headings.sum()
    surfaces = ("bilinear", "sw-ne", "nw-se") if surface == "any" else (surface,)
    rng = np.random.default_rng(5)
    gained = np.argwhere(ok & (rm.top_safe_speed > rb.top_safe_speed + 1e-3))
    x0, y0 = terrain.origin
    for i, j in gained[rng.choice(len(gained), 12, replace=False)]:
        x = x0 + (j + rng.uniform(0.0, 1.0, 200)) * 0.5
        y = y0 + (i + rng.uniform(0.0, 1.0, 200)) * 0.5
        top, best = float(rm.top_safe_speed[i, j]), float(rm.best_heading[i, j])
        # tight on the parts (the scalar second implementation, every part's box): safe just
        # below the top speed at the best heading, not just above it where risk limits it
        cx, cy = x0 + (j + 0.5) * 0.5, y0 + (i + 0.5) * 0.5
        assert _safe(terrain, cx, cy, best, top - 1e-7)
        assert top >= V_MAX - 1e-4 or not _safe(terrain, cx, cy, best, top + 1e-4)
        assert max(_scalar_risks(terrain, cx, cy, best, top)) == pytest.approx(rm.best_heading_risk[i, j], abs=1e-9)
        safe = [yaw for k, yaw in enumerate(rm.headings) if rm.safe_headings[i, j, k]]
        for s in surfaces:
            assert max(_source_risks(terrain, x, y, best, top - 1e-7, s)) < 1.0
            for yaw in safe:
                assert max(_source_risks(terrain, x, y, float(yaw), 0.2, s)) < 1.0


def test_holes_are_nan():
    z = np.zeros((8, 8))
    z[2:4, 5:7] = np.nan
    terrain = Terrain.from_heightmap(z, 0.25)
    rm = risk_map(terrain)
    hole = ~terrain.mask
    for name in ("top_safe_speed", "best_heading", "safe_heading_fraction", "best_heading_risk"):
        assert np.isnan(getattr(rm, name)[hole]).all(), name
    # the DEM's cells are its patches: every patch with a missing post is no ground (rows 1-3 x
    # columns 4-6 of the 7 x 7 cells), and every other cell is bounded ground, safe at full speed
    expected = np.zeros((7, 7), dtype=bool)
    expected[1:4, 4:7] = True
    assert np.array_equal(hole, expected) and np.isfinite(terrain.slope_sets[~hole]).all()
    assert np.all(rm.top_safe_speed[~hole] == V_MAX)
    assert not rm.traversable[hole].any() and not rm.safe_headings[hole].any()
    # on the raster centred on the posts (Terrain(z, h)) the cells that meet such a patch (the ring
    # around the hole, ompl_slip.ground) are ground but not traversable
    on_posts = Terrain(z, 0.25)
    rp = risk_map(on_posts)
    ring = on_posts.mask & ~np.isfinite(on_posts.slope_sets[..., 1])
    assert ring.sum() == 4 * 4 - 4 and np.all(rp.top_safe_speed[ring] == 0.0)   # rows 1-4 x cols 4-7, less the hole
    assert not rp.traversable[ring].any() and not rp.safe_headings[ring].any()
    with pytest.raises(ParameterError, match=r"x, y: no ground at \(1\.4, 0\.6\)"):
        rm.bands_at(1.4, 0.6)
    with pytest.raises(ParameterError, match="no ground"):
        rm.bands_at(-1.0, 0.6)


# ---- agreement with scalar SlipModel / RiskModel calls --------------------------------------


def test_agrees_with_scalar_models_at_random_cells(rough):
    rm = risk_map(rough, speed=0.15, n_headings=36)
    rng = np.random.default_rng(7)
    xc, yc = rough.cell_centres()
    limited = np.argwhere(rm.traversable & (rm.top_safe_speed < V_MAX - 1e-3))
    full = np.argwhere(rm.top_safe_speed == V_MAX)
    off = np.argwhere(~rm.traversable)
    assert len(limited) and len(full) and len(off)            # rough has all three kinds
    cells = [c[rng.integers(len(c))] for c in (limited,) * 15 + (full,) * 10 + (off,) * 3]
    for i, j in cells:
        x, y = float(xc[j]), float(yc[i])
        top, best = float(rm.top_safe_speed[i, j]), float(rm.best_heading[i, j])
        for k, yaw in enumerate(rm.headings):                 # the heading grid
            assert rm.safe_headings[i, j, k] == (rm.in_domain[i, j]
                                                 and _safe(rough, x, y, float(yaw), 0.15))
        if not rm.traversable[i, j]:
            assert top == 0.0 and math.isnan(best)
            continue
        # the best heading is safe just below the top speed, with the reported risk there
        assert _safe(rough, x, y, best, top - 1e-7)
        assert max(_scalar_risks(rough, x, y, best, top)) == pytest.approx(
            rm.best_heading_risk[i, j], abs=1e-9)
        assert -math.pi <= rm.best_heading_from_uphill[i, j] <= math.pi
        lo, hi, az_lo, az_hi = rough.slope_sets[i, j]
        if not (az_lo == az_hi and lo == hi):
            continue   # a set of planes: the map's top is a value never above the worst case's (checked above)
        if top < V_MAX:                                       # risk-limited: nothing faster
            assert rm.best_heading_risk[i, j] == pytest.approx(1.0, abs=1e-6)
            assert not any(_safe(rough, x, y, yaw, top + 1e-4)
                           for yaw in np.radians(np.arange(0.0, 360.0, 0.5)))
        else:
            # full speed: no heading has less risk. With s = A cos(d) T + a5 and
            # beta = +-B |sin(d)| T + b5 (T <= 1), max(rho) changes by at most
            # max(|A| / s_th, |B| / beta_th) per rad of heading d, so a 0.05 deg grid (half
            # step 4.4e-4 rad) comes within that times 4.4e-4 of the minimum
            A, B = slip_amplitudes(hi, SlipModel().a, SlipModel().b, 50.0 / 60.0)
            bound = max(abs(A), abs(B)) / 0.1 * math.radians(0.025)
            yaws = np.radians(np.arange(0.0, 360.0, 0.05))
            gamma, psi = ompl_slip.terrain.raster.slope_and_heading(np.full(yaws.size, hi), np.full(yaws.size, az_lo), yaws)
            s, beta = SlipModel().slip(gamma, psi, V_MAX / 0.168, 50.0)
            grid_min = np.maximum(*RiskModel().risks(s, beta)).min()
            best_risk = rm.best_heading_risk[i, j]
            assert best_risk - 1e-12 <= grid_min <= best_risk + bound


def test_bands_agree_with_scalar_models(fan):
    rm = risk_map(fan, speed=0.12)
    xc, yc = fan.cell_centres()
    seen = 0
    for j in range(0, fan.shape[1], 3):
        x, y = float(xc[j]), float(yc[5])
        bands = rm.bands_at(x, y)
        total = sum((hi - lo) % (2 * math.pi) or 2 * math.pi for lo, hi in bands) if bands else 0.0
        assert total / (2 * math.pi) == pytest.approx(rm.safe_heading_fraction[5, j], abs=1e-12)
        if bands == [(-math.pi, math.pi)]:
            continue
        for lo, hi in bands:
            seen += 1
            width = (hi - lo) % (2 * math.pi)
            assert _safe(fan, x, y, lo + 0.5 * width, 0.12)
            assert _safe(fan, x, y, lo + 1e-6, 0.12) and _safe(fan, x, y, hi - 1e-6, 0.12)
            assert not _safe(fan, x, y, lo - 1e-6, 0.12) and not _safe(fan, x, y, hi + 1e-6, 0.12)
    assert seen > 0


def test_fraction_matches_heading_grid(fan):
    # each band edge moves the grid count by at most one heading: at most 8 edges per cell
    n = 720
    rm = risk_map(fan, speed=0.1, n_headings=n)
    grid = rm.safe_headings.mean(axis=2)
    assert np.all(np.abs(grid - rm.safe_heading_fraction) <= 8.0 / n)


# ---- the paper's Section 4.3 terrain ----------------------------------------------------------


def test_slope15_reads_like_section_4_3(slope15):
    # alpha = 0.7, 50 kg: full speed on the flat parts, below 0.2 m/s on the ramp, climbing
    # diagonally (paper Fig. 11: diagonal paths, climbing speed < 0.2 m/s at alpha = 0.5)
    rm = risk_map(slope15)
    ramp = slope15.cell_index(10.0, 10.0)
    flat = slope15.cell_index(10.0, 3.0)
    assert rm.top_safe_speed[flat] == V_MAX
    assert 0.1 < rm.top_safe_speed[ramp] < 0.2
    assert math.radians(15) < rm.best_heading_from_uphill[ramp] < math.radians(45)
    # higher alpha: slower on the ramp; more mass: faster (the paper's Figs. 11b, 12b)
    by_alpha = [risk_map(slope15, risk=RiskModel(alpha=a)).top_safe_speed[ramp]
                for a in (0.5, 0.7, 0.9, 0.95)]
    by_mass = [risk_map(slope15, rover=Rover(mass=m)).top_safe_speed[ramp]
               for m in (20, 40, 60, 80)]
    assert all(b < a for a, b in zip(by_alpha, by_alpha[1:]))
    assert all(b >= a for a, b in zip(by_mass, by_mass[1:])) and by_mass[1] > by_mass[0]


def test_200_by_200_raster_of_distinct_slopes():
    # every cell a different slope (an upper bound on the work: it depends on distinct slopes);
    # its time is benchmarks/bench_memory.py's risk_map phase, not an assert here
    rng = np.random.default_rng(3)
    z = np.cumsum(np.cumsum(rng.normal(0.0, 0.004, (200, 200)), axis=0), axis=1)
    terrain = Terrain.from_heightmap(z, 0.1)
    rm = risk_map(terrain, speed=0.15)
    assert np.unique(terrain.slope_magnitude).size > 30_000 and rm.traversable.any()
    assert not rm.traversable.all()       # the cumulative walk reaches slopes the rover cannot take


# ---- file and validation ----------------------------------------------------------------------


def test_save_round_trip(ramp15_map, tmp_path):
    path = tmp_path / "map.npz"
    ramp15_map.save(path)
    with np.load(path) as data:
        np.testing.assert_array_equal(data["top_safe_speed"], ramp15_map.top_safe_speed)
        np.testing.assert_array_equal(data["safe_headings"], ramp15_map.safe_headings)
        np.testing.assert_array_equal(data["safe_psi"], ramp15_map.safe_psi)
        assert float(data["alpha"]) == 0.7 and float(data["speed"]) == 0.1
        assert float(data["mass"]) == 50.0 and float(data["cell_size"]) == 0.5
    with pytest.raises(Exception, match="cannot write the risk map"):
        ramp15_map.save(tmp_path / "missing" / "map.npz")


def test_arrays_are_read_only(ramp15_map):
    with pytest.raises(ValueError):
        ramp15_map.top_safe_speed[0, 0] = 1.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(speed=-0.1), r"speed must lie in \[0, 0.3\] m/s"),
    (dict(speed=0.31), r"speed must lie in \[0, 0.3\] m/s"),
    (dict(speed=float("nan")), "speed must be a finite real number"),
    (dict(n_headings=0), "n_headings must be an integer >= 1"),
    (dict(n_headings=2.5), "n_headings must be an integer >= 1"),
    (dict(rover="rover"), "rover must be a Rover, got str"),
    (dict(slip_model=RiskModel()), "slip_model must be a SlipModel, got RiskModel"),
    (dict(risk=0.7), "risk must be a RiskModel, got float"),
])
def test_bad_arguments(flat_terrain, kwargs, message):
    with pytest.raises(ParameterError, match=message):
        risk_map(flat_terrain, **kwargs)


def test_bad_terrain():
    with pytest.raises(ParameterError, match="terrain must be a Terrain, got ndarray"):
        risk_map(np.zeros((3, 3)))
