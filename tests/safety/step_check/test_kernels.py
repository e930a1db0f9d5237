"""The step check: soundness and tightness of the step bound, and the two hot paths agreeing.

Pure (no OMPL): the kernels on risk tables of the shipped terrains, compared with the models
(``SlipModel``/``RiskModel`` via ``trajectory.simulate``/``evaluate``) evaluated densely along
each step; the hot paths driven through a minimal SE2 state object.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_slip import RiskModel, Rover, SlipModel
from ompl_slip.safety.risk_table import build_risk_table
from ompl_slip.safety.step_check import PyHotPath, StepRecord, hot_path, kernels
from ompl_slip.safety.step_check.hot_path import _fast
from ompl_slip.tolerances import TOL
from ompl_slip.motion.trajectory import evaluate, simulate

STEP = 0.25
TERRAINS = ["slope15", "cross_slope", "crater", "rough"]
needs_compiled = pytest.mark.skipif(_fast is None, reason="ompl_slip.safety.step_check._fast was not built")


def setup_for(terrain, rover=Rover(), model=SlipModel(), risk=RiskModel(), slip_mode=False, uncertainty=None):
    if uncertainty is not None:
        from ompl_slip.safety.risk_table import terrain_risk_table

        t = terrain_risk_table(terrain, rover, model, risk, uncertainty)
    else:
        t = build_risk_table(
            terrain.slope_magnitude, terrain.uphill_azimuth, terrain.mask, terrain.origin, terrain.cell_size,
            a=model.a, b=model.b, k_m=rover.mass / model.reference_mass, max_slope=model.max_slope,
            s_th_up=risk.s_th_up, s_th_low=risk.s_th_low, beta_th=risk.beta_th,
            bias_s=risk.slip_ratio_bias, bias_beta=risk.slip_angle_bias, slope_sets=terrain.slope_sets)
    length = rover.max_speed * STEP * (1.3 if slip_mode else 1.0)
    m = kernels.model_for(t, bounds=terrain.bounds, wheel_radius=rover.wheel_radius, track=rover.track,
                          step_size=STEP, max_length=length, slip_mode=slip_mode, nominal_speed=rover.max_speed,
                          both=False, straight=TOL.straight_arc, zero=TOL.zero)
    return t, m, memoryview(t.cells).cast("B").cast("d")


def one_plane_cell(A, B, az=0.0):
    """A table row (risk_table.CELL_FIELDS) of a cell that holds one plane."""
    c, s = math.cos(az), math.sin(az)
    return memoryview(np.array([A, B, c, s, A, A, B, B, c, s, 1.0, 0.0])).cast("B").cast("d")


def dense_max(terrain, rover, model, risk, pose, control, slip_mode):
    """Largest (rho_s, rho_beta) of the models at 200 points along the step (first instant included)."""
    kw = dict(motion="slip", terrain=terrain, slip_model=model, step_size=STEP) if slip_mode else {}
    pts, _ = simulate(pose, [control], [STEP], rover, dt=STEP / 200, **kw)
    tr = evaluate(terrain, rover, model, risk, pts, [control])
    return float(np.max(tr.rho_s)), float(np.max(tr.rho_beta))


@pytest.mark.parametrize("slip_mode", [False, True])
@pytest.mark.parametrize("name", TERRAINS)
def test_bound_covers_every_point_of_the_step(name, slip_mode, request):
    """Random 0.25 s steps with random wheel speeds (reverse too) from random poses: the bound is
    >= the models at every one of 200 points along the step *on the mesh's faces* (the source,
    not the raster: ``evaluate`` reads :meth:`Terrain.source_slope`), and close to their maximum."""
    terrain = request.getfixturevalue(name)
    rover, model, risk = Rover(omega_min=-0.5), SlipModel(), RiskModel()
    t, m, cells = setup_for(terrain, rover, model, risk, slip_mode)
    rng = np.random.default_rng(11)
    x0, y0, x1, y1 = terrain.bounds
    checked = tight = 0
    for _ in range(1500):
        pose = (rng.uniform(x0 + 1, x1 - 1), rng.uniform(y0 + 1, y1 - 1), rng.uniform(-math.pi, math.pi))
        wl, wr = rng.uniform(rover.omega_min, rover.omega_max, 2)
        *end, rec = kernels.step(m, cells, *pose, wl, wr, STEP)
        if not math.isfinite(rec.bound_s):
            continue   # leaves the model's domain somewhere in its box: rejected
        es, eb = dense_max(terrain, rover, model, risk, pose, (wl, wr), slip_mode)
        assert es <= rec.bound_s + 1e-9 and eb <= rec.bound_beta + 1e-9, (pose, wl, wr, rec, es, eb)
        tight += (rec.bound_s - es < 0.02) and (rec.bound_beta - eb < 0.02)
        checked += 1
    assert checked > 800
    # exact but for heading/box corners a step does not reach, and (crater, rough: faces of
    # 0.1 m, ~1 deg apart) the faces of the box's cells that the step itself misses: measured
    # 63 % within 0.02 on rough, 75 % on crater, > 95 % on the ramps
    assert tight > 0.6 * checked


def test_accepts_what_the_neighbourhood_bound_rejected(rough):
    """On non-uniform terrain the bound follows what the step crosses: of the random steps that
    are really safe (dense models), it accepts >= 95 % (the neighbourhood bound it replaces
    accepted 38 % on `rough`: benchmarks/bench_acceptance.py, benchmarks/RESULTS.md), and none
    that is not."""
    rover, model, risk = Rover(), SlipModel(), RiskModel(alpha=0.7)
    t, m, cells = setup_for(rough, rover, model, risk)
    rng = np.random.default_rng(4)
    safe = accepted_safe = 0
    for _ in range(600):
        pose = (rng.uniform(1, 19), rng.uniform(1, 19), rng.uniform(-math.pi, math.pi))
        wl, wr = rng.uniform(rover.omega_min, rover.omega_max, 2)
        *_, rec = kernels.step(m, cells, *pose, wl, wr, STEP)
        ok = rec.bound_s < 1.0 and rec.bound_beta < 1.0
        es, eb = dense_max(rough, rover, model, risk, pose, (wl, wr), False)
        really = es < 1.0 and eb < 1.0
        assert really or not ok
        safe += really
        accepted_safe += ok
    assert safe > 300 and accepted_safe >= 0.95 * safe


def test_straight_step_on_a_uniform_slope_is_exact(slope15):
    """On the ramp's interior a straight step sees one slope and one heading: bound = exact risk."""
    rover = Rover()
    t, m, cells = setup_for(slope15, rover)
    w = 1.2
    *end, rec = kernels.step(m, cells, 10.0, 9.0, 1.0, w, w, STEP)
    rs, rb = t.point_risk(10.0, 9.0, 1.0, w)
    assert (rec.bound_s, rec.bound_beta) == pytest.approx((rs, rb), abs=1e-12)
    assert (rec.rho_s, rec.rho_beta) == pytest.approx((rs, rb), abs=1e-12)


def test_arc_extremes_hand_checked(flat_terrain):
    """The extremes of cos(delta) and w(delta) over a swept arc (module proof, step 2), on a cell
    of azimuth 0 built by hand: A = 0.2, B = -0.3, ts = tb = 1."""
    m = kernels.Model(x0=0.0, y0=0.0, inv_cell=1.0, nx=1, ny=1, xmin=0.0, ymin=0.0, xmax=1.0, ymax=1.0,
                      a3=1.0, a5=-0.0335, b3=1.0, b5=-0.0065, inv_s_up=10.0, inv_s_low=10.0, inv_beta=1.0 / 0.3,
                      bias_s=0.0, bias_beta=0.0, half_r=0.084, r_over_d=0.4, max_step=0.25, max_length=0.1,
                      slip_mode=False, straight=1e-5, zero=1e-12, ts_nom=1.0, tb_nom=1.0, both=False)
    cells = one_plane_cell(0.2, -0.3)

    def arc(a0, a1):
        return kernels.arc_risks(m, cells, 0, math.cos(a0), math.sin(a0), math.cos(a1), math.sin(a1), True,
                                 math.sin(0.5 * (a1 - a0)), 1.0, 1.0)

    # from -0.3 to 0.3 rad: cos(delta) reaches 1 at delta = 0: s = 0.2 - 0.0335 = 0.1665, R_s = 1.665;
    # w = |sin| in [0, sin 0.3 = 0.29552]: beta in [-0.3 * 0.29552 - 0.0065, -0.0065]: |beta| max 0.095156
    rs, rb = arc(-0.3, 0.3)
    assert rs == pytest.approx(1.665) and rb == pytest.approx(0.095156 / 0.3, abs=1e-6)
    # across +pi/2 (1.4 to 1.8 rad): w jumps +1 -> -1: |beta| max = 0.3 + 0.0065 = 0.3065 (w = +1);
    # cos in [cos 1.8, cos 1.4] = [-0.22720, 0.16997]: s max |.|: 0.2 * -0.22720 - 0.0335 = -0.07894
    rs, rb = arc(1.4, 1.8)
    assert rb == pytest.approx(0.3065 / 0.3) and rs == pytest.approx(0.078940 * 10.0, abs=1e-5)
    # across pi (3.0 to 3.3 rad): cos reaches -1: s = -0.2 - 0.0335, R_s = 2.335; w reaches 0
    rs, rb = arc(3.0, 3.3)
    assert rs == pytest.approx(2.335)
    # one heading (no sweep): the exact risk
    rs, rb = kernels.arc_risks(m, cells, 0, 1.0, 0.0, 1.0, 0.0, False, 0.0, 1.0, 1.0)
    assert rs == pytest.approx(1.665) and rb == pytest.approx(0.0065 / 0.3)


class State:
    """The four methods of an OMPL SE2 state that the hot paths use."""

    def __init__(self, x=0.0, y=0.0, yaw=0.0):
        self.x, self.y, self.yaw = x, y, yaw

    def getX(self):  # noqa: N802
        return self.x

    def getY(self):  # noqa: N802
        return self.y

    def getYaw(self):  # noqa: N802
        return self.yaw

    def setXY(self, x, y):  # noqa: N802
        self.x, self.y = x, y

    def setYaw(self, yaw):  # noqa: N802
        self.yaw = yaw


def _long(duration):
    raise ValueError(f"too long: {duration}")


@needs_compiled
@pytest.mark.parametrize("slip_mode,errors", [(False, False), (True, False), (False, True)])
def test_compiled_and_python_hot_paths_agree_record_by_record(rough, slip_mode, errors):
    """The compiled path repeats the reference: the same end states bit for bit and the same
    StepRecord (bounds and exact risks) for propagate and record_step, the same decisions (with and
    without declared input errors: the moment bound's arithmetic too)."""
    from ompl_slip.safety.uncertainty import InputUncertainty

    rover = Rover(omega_min=-0.5)
    unc = InputUncertainty(slope=1.5, heading=3.0, mass=8.0, speed=0.05) if errors else None
    t, m, _ = setup_for(rough, rover, slip_mode=slip_mode, uncertainty=unc)
    assert (m.moments is not None) is errors
    kw = dict(cells=t.cells, model=m, capacity=1000, on_long_step=_long, on_unrecorded=None)
    py, c = hot_path(compiled=False, **kw), hot_path(compiled=True, **kw)
    assert isinstance(py, PyHotPath) and not isinstance(c, PyHotPath)
    rng = np.random.default_rng(8)
    decisions = set()
    for _ in range(3000):
        start = State(rng.uniform(0.5, 19.5), rng.uniform(0.5, 19.5), rng.uniform(-math.pi, math.pi))
        control = tuple(rng.uniform(rover.omega_min, rover.omega_max, 2))
        dt = float(rng.uniform(0.0, STEP))
        ends = []
        for hp in (py, c):
            end = State()
            hp.propagate(start, control, dt, end)
            ends.append((end.x, end.y, end.yaw))
        assert ends[0] == ends[1]
        rp, rc = py.record(*ends[0]), c.record(*ends[0])
        assert type(rc) is StepRecord and rp == rc
        d = py.is_valid(State(*ends[0]))
        assert c.is_valid(State(*ends[0])) is d
        decisions.add(d)
        other = State(ends[0][0] + 0.004, ends[0][1] - 0.003, ends[0][2] + 0.05)  # an Euler-ish end
        for hp in (py, c):
            hp.record_step(start, control[0], control[1], dt, other)
        assert py.record(other.x, other.y, other.yaw) == c.record(other.x, other.y, other.yaw)
    assert decisions == {True, False}
    for hp in (py, c):
        with pytest.raises(ValueError, match="too long"):
            hp.propagate(State(5.0, 5.0, 0.0), (1.0, 1.0), 1.0, State())


def _euler(start, control, duration, result):
    """A user's unicycle step: chord at the start heading, then the turn (yaw left unwrapped)."""
    v, w, yaw = control[0], control[1], start.getYaw()
    result.setXY(start.getX() + v * duration * math.cos(yaw), start.getY() + v * duration * math.sin(yaw))
    result.setYaw(yaw + w * duration)


def _sideways(start, control, duration, result):
    v, w, yaw = control[0], control[1], start.getYaw()
    result.setXY(start.getX() - abs(v) * duration * math.sin(yaw), start.getY() + abs(v) * duration * math.cos(yaw))
    result.setYaw(yaw + w * duration)


def _too_far(start, control, duration, result):
    _euler(start, (1.5 * control[0], control[1]), duration, result)


@needs_compiled
@pytest.mark.parametrize("slip_mode", [False, True])
def test_compiled_and_python_wrapped_steps_agree_record_by_record(rough, slip_mode):
    """checker.wrap's step (a user's propagate inside the hot path): the same results, records,
    drop decisions and counts from the reference and the compiled path, for controls inside and
    outside the rover's wheel limits and for propagators that the control can or cannot make."""
    rover = Rover()
    t, m, _ = setup_for(rough, rover, slip_mode=slip_mode)
    m = m._replace(omega_lo=rover.omega_min - TOL.control_bounds, omega_hi=rover.omega_max + TOL.control_bounds,
                   wheel_radius=rover.wheel_radius, track=rover.track, record_margin=0.05)
    kw = dict(cells=t.cells, model=m, capacity=5000, on_long_step=_long, on_unrecorded=None)
    py, c = hot_path(compiled=False, **kw), hot_path(compiled=True, **kw)
    drops = {id(py): [], id(c): []}
    rng = np.random.default_rng(21)
    for k in range(3000):
        start = (rng.uniform(0.5, 19.5), rng.uniform(0.5, 19.5), rng.uniform(-math.pi, math.pi))
        control = (float(rng.uniform(0.0, 0.3)), float(rng.uniform(-0.5, 0.5)))   # OMPL's demo box
        dt = float(rng.uniform(0.01, STEP))
        propagate = (_euler, _sideways, _too_far)[k % 3]
        ends = []
        for hp in (py, c):
            end = State()
            on_drop = (lambda log: lambda code, a, b, cc: log.append((code, a, b, cc)))(drops[id(hp)])
            hp.wrapped_step(propagate, 1, None, 1.3 if slip_mode else 1.0, on_drop, State(*start), control, dt, end)
            ends.append((end.x, end.y, end.yaw))
        assert ends[0] == ends[1]
        assert py.record(*ends[0]) == c.record(*ends[0])
    assert py.wrap_counts() == c.wrap_counts() and drops[id(py)] == drops[id(c)]
    counts = py.wrap_counts()
    assert counts[kernels.WRAP_OK] > 500 and counts[kernels.WRAP_CONTROL] > 300 and counts[kernels.WRAP_PLACE] > 300
    assert counts[kernels.WRAP_FAR] > 100 or slip_mode    # the slip reach (1.3) covers 1.5 x only in part
    # a callable convention: (v, omega) from any object; a bad output goes to on_drop(-1, output)
    for hp in (py, c):
        seen = []
        hp.wrapped_step(_euler, 2, lambda ctl: [ctl[0], ctl[1]], 1.0, lambda *a: seen.append(a), State(5.0, 5.0, 0.0),
                        (0.1, 0.0), 0.1, State())
        with pytest.raises(TypeError):
            hp.wrapped_step(_euler, 2, lambda ctl: "01", 1.0, lambda *a: seen.append(a), State(5.0, 5.0, 0.0),
                            (0.1, 0.0), 0.1, State())
        assert seen == [(-1, "01", 0.0, 0.0)]


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_compiled)])
def test_record_step_covers_the_result_as_well(slope15, compiled):
    """A user's end pose off the control's arc (an Euler step) widens the box and headings: its
    bound is >= both the arc's and the result pose's own risk."""
    rover = Rover()
    t, m, cells = setup_for(slope15, rover)
    hp = hot_path(cells=t.cells, model=m, capacity=10, on_long_step=_long, on_unrecorded=None, compiled=compiled)
    start, arc_end = State(10.0, 9.0, 0.4), State()
    hp.propagate(start, (1.0, 1.6), STEP, arc_end)
    arc = hp.record(arc_end.x, arc_end.y, arc_end.yaw)
    euler = State(10.0 + 0.0756 * math.cos(0.4), 9.0 + 0.0756 * math.sin(0.4), arc_end.yaw + 0.3)
    hp.record_step(start, 1.0, 1.6, STEP, euler)
    rec = hp.record(euler.x, euler.y, euler.yaw)
    assert rec.bound_s >= arc.bound_s and rec.bound_beta >= arc.bound_beta
    ts, tb = kernels.speed_factors(m, 1.0, 1.6)
    own = kernels.pose_risks(m, cells, euler.x, euler.y, math.cos(euler.yaw), math.sin(euler.yaw), ts, tb)
    assert (rec.rho_s, rec.rho_beta) == pytest.approx(own) and rec.bound_s >= own[0] and rec.bound_beta >= own[1]


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_compiled)])
def test_store_pushes_out_the_oldest_and_updates_in_place(flat_terrain, compiled):
    t, m, _ = setup_for(flat_terrain)
    hp = hot_path(cells=t.cells, model=m, capacity=3, on_long_step=_long, on_unrecorded=None, compiled=compiled)
    ends = []
    for k in range(5):
        end = State()
        hp.propagate(State(2.0 + k, 2.0, 0.0), (1.0, 1.0), STEP, end)
        ends.append(end)
    assert [hp.record(e.x, e.y, e.yaw) is not None for e in ends] == [False, False, True, True, True]
    hp.propagate(State(4.0, 2.0, 0.0), (1.0, 1.0), STEP, State())  # same key again: in place
    assert hp.record(ends[2].x, ends[2].y, ends[2].yaw) is not None
    hp.pin(1.0, 1.0, 0.0, StepRecord(0.0, 0.0, 0.5, 0.2, 0.5, 0.2))
    assert hp.record(1.0, 1.0, 0.0) == StepRecord(0.0, 0.0, 0.5, 0.2, 0.5, 0.2)
    assert hp.is_valid(State(1.0, 1.0, 0.0)) is True


def test_record_margin_widens_a_recorded_step_to_the_cells_nearby(slope15):
    """A step recorded for another propagator is checked over the cells within record_margin:
    3 cm below the ramp's lower edge (y = 6), a fast step up is checked on flat ground with
    margin 0 and also on the 15 deg ramp with 5 cm."""
    rover = Rover()
    t, m0, cells = setup_for(slope15, rover)
    m5 = m0._replace(record_margin=0.05)
    start, end = State(10.0, 5.97, math.pi / 2), State()
    hp = hot_path(cells=t.cells, model=m0, capacity=10, on_long_step=_long, on_unrecorded=None, compiled=False)
    hp.propagate(start, (1.7, 1.7), 0.01, end)            # 1.4 mm up, still on flat ground
    *_, r0 = kernels.step(m0, cells, 10.0, 5.97, math.pi / 2, 1.7, 1.7, 0.01, (end.x, end.y, end.yaw))
    *_, r5 = kernels.step(m5, cells, 10.0, 5.97, math.pi / 2, 1.7, 1.7, 0.01, (end.x, end.y, end.yaw))
    up, _ = t.point_risk(10.0, 6.05, math.pi / 2, 1.7)    # straight up the ramp at 0.29 m/s
    assert r0.bound_s < up and r5.bound_s == pytest.approx(up)


@pytest.mark.parametrize("name", ["rotated_ramp", "rough"])
def test_bound_covers_every_point_of_the_step_under_input_errors(name, request):
    """Under declared input errors each cell's row carries the moment data of its ground set
    (ompl_slip.safety.uncertainty.moment_tables): random steps' bounds are >= the point bound
    (point_risks: the larger of the exact risk and the moment bound) on the *source* plane at 200
    points along each step, on a ramp whose creases cross cells (rotated 30 deg) and on rough ground."""
    from ompl_slip.safety.risk_table import terrain_risk_table
    from ompl_slip.terrain.synthetic import rotated_ramp
    from ompl_slip.terrain.terrain import Terrain
    from ompl_slip.safety.uncertainty import InputUncertainty

    terrain = Terrain.from_mesh(rotated_ramp(30.0), 0.1) if name == "rotated_ramp" else request.getfixturevalue(name)
    rover, model, risk = Rover(omega_min=-0.5), SlipModel(), RiskModel()
    unc = InputUncertainty(slope=1.5, heading=3.0, mass=8.0, speed=0.05)
    t = terrain_risk_table(terrain, rover, model, risk, unc)
    m = kernels.model_for(t, bounds=terrain.bounds, wheel_radius=rover.wheel_radius, track=rover.track,
                          step_size=STEP, max_length=rover.max_speed * STEP, slip_mode=False,
                          nominal_speed=rover.max_speed, both=False, straight=TOL.straight_arc, zero=TOL.zero)
    cells = memoryview(t.cells).cast("B").cast("d")
    rng = np.random.default_rng(5)
    x0, y0, x1, y1 = terrain.bounds
    checked = 0
    for _ in range(200):                    # 200 random steps (~110 on ground), 200 points each
        pose = (rng.uniform(x0 + 1, x1 - 1), rng.uniform(y0 + 1, y1 - 1), rng.uniform(-math.pi, math.pi))
        wl, wr = rng.uniform(rover.omega_min, rover.omega_max, 2)
        *end, rec = kernels.step(m, cells, *pose, wl, wr, STEP)
        if not math.isfinite(rec.bound_s):
            continue
        pts, _ = simulate(pose, [(wl, wr)], [STEP], rover, dt=STEP / 200)
        tr = evaluate(terrain, rover, model, risk, pts, [(wl, wr)], unc)
        es, eb = float(np.max(tr.rho_s)), float(np.max(tr.rho_beta))
        assert es <= rec.bound_s + 1e-9 and eb <= rec.bound_beta + 1e-9, (pose, wl, wr, rec, es, eb)
        exact = evaluate(terrain, rover, model, risk, pts, [(wl, wr)])
        assert es >= float(np.max(exact.rho_s)) - 1e-12      # never below the exact risk
        checked += 1
    assert checked > 100


# ---------------------------------------------------------------- the moment bound's pieces


def _moment_model(alpha=0.7, sw=0.05):
    from ompl_slip.safety.uncertainty import InputUncertainty, moment_model

    return kernels.Model(*([0.0] * 5), *([0.0] * 4), a3=1.0, a5=0.0, b3=1.0, b5=0.0, inv_s_up=10.0,
                         inv_s_low=10.0, inv_beta=10.0, bias_s=0.0, bias_beta=0.0, half_r=0.1, r_over_d=0.5,
                         max_step=1.0, max_length=1.0, slip_mode=False, straight=1e-6, zero=1e-12, ts_nom=0.0,
                         tb_nom=0.0, both=False,
                         **moment_model(InputUncertainty(speed=sw), SlipModel(), RiskModel(alpha=alpha)))


def test_cvar_bound_by_hand():
    """R constant (E R^2 = (E R)^2): Eq. 13 exactly, mu + sigma c(alpha) (c(0.7) = 1.1590). R in {0, 1}
    with P(1) = 0.3 and no model error: CVaR_0.7 = 1, and Cantelli's bound is sharp there:
    0.3 + sqrt(0.7 / 0.3) sqrt(0.3 - 0.09) = 0.3 + sqrt(0.49) = 1.0."""
    m = _moment_model()
    assert kernels.cvar_bound(m, 0.4, 0.4, 0.16, 0.1) == pytest.approx(0.4 + 0.1 * 1.1590, abs=1e-4)
    assert kernels.cvar_bound(m, 0.3, 0.3, 0.3, 0.0) == pytest.approx(1.0, abs=1e-12)
    # a mean only known within [0.2, 0.3]: the worst mean of the interval, never less than either end's
    wide = kernels.cvar_bound(m, 0.2, 0.3, 0.3, 0.0)
    assert wide >= kernels.cvar_bound(m, 0.3, 0.3, 0.3, 0.0) and wide >= kernels.cvar_bound(m, 0.2, 0.2, 0.3, 0.0)


@pytest.mark.parametrize("sw", [0.05, 0.1])
def test_speed_moments_bracket_a_monte_carlo(sw):
    """E tanh(x |1 + sigma Z|) lies within (lo, hi) and its variance below the bound (10^6 draws;
    the MC's own error is below 1e-4 here). The variance bound takes tanh's slope at 1 - tau
    (tau = min(0.5, 6 sigma)): 1.0-1.3 times the variance at x <= 0.4 (the slow speeds of steep
    ground), 2.3-3.4 at x = 1, and loose where tanh saturates (17-78 at x = 2.5, on ground where
    the amplitudes it multiplies are small)."""
    m = _moment_model(sw=sw)
    z = np.random.default_rng(2).standard_normal(1_000_000)
    for x in (0.05, 0.4, 1.0, 2.5):
        t = math.tanh(x)
        lo, hi, var = kernels.speed_moments(m, t)
        draws = np.tanh(x * np.abs(1.0 + sw * z))
        assert lo - 1e-4 <= draws.mean() <= hi + 1e-4 and hi - lo < 0.03 * t
        assert draws.var() <= var * 1.01
        if x <= 0.4:
            assert var < 1.3 * draws.var()


def test_monotone_moments_bracket_the_lognormal_exactly():
    """exp(s Z): E = exp(s^2 / 2), Var = exp(2 s^2) - exp(s^2) (s = 0.26, the mass factor of 10 kg at
    60 kg and a4 = 1.5659); the sums bracket both, within 0.3 % and 2 %."""
    from ompl_slip.safety.uncertainty import monotone_moments

    s = 0.26
    f = lambda z: np.exp(s * z)    # noqa: E731
    mean_lo, mean_hi, _, _, var_hi, _ = monotone_moments(f, f, 0.0, math.exp(s * 8.5))
    mean, var = math.exp(s * s / 2), math.exp(2 * s * s) - math.exp(s * s)
    assert mean_lo <= mean <= mean_hi and mean_hi - mean_lo < 0.003 * mean
    assert var <= var_hi < 1.02 * var
