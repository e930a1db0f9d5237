"""The step check's arithmetic in plain Python: the definition (see the package docstring).

Everything here works on Python floats and a flat buffer of per-cell values
(:data:`ompl_slip.safety.risk_table.CELL_FIELDS`, :data:`STRIDE` per cell and part of its ground set,
``Model.slots`` parts per cell; ``A`` NaN where the cell is not traversable). The compiled hot path (``_fast.c``) repeats these
functions statement by statement; ``tests/step_check`` compares the two decision by decision.
"""

from __future__ import annotations

import math
from typing import NamedTuple

#: Columns of :attr:`ompl_slip.safety.risk_table.RiskTable.cells`: the layout this module reads
#: (defined here, below the table's builder, which imports it).
CELL_FIELDS = ("A", "B", "cos_az", "sin_az", "A_lo", "A_hi", "B_lo", "B_hi", "cos_mid", "sin_mid",
               "cos_hw", "sin_hw")
#: Floats per cell and part.
STRIDE = len(CELL_FIELDS)

INF = math.inf
#: Slack (in cosine/sine units) with which a critical heading counts as inside a swept arc:
#: including one too many only raises the bound.
ARC_SLACK = 1e-12
#: Margin (m) added around a step's bounding box against rounding of the arc's points.
BOX_MARGIN = 1e-9
#: Relative and absolute (rad) slack of a user's step against the control's reach and turn
#: (TOL.step_reach, TOL.step_heading; the compiled path has the same numbers).
STEP_REACH = 1e-9
STEP_HEADING = 1e-9
#: Relative slack of a user's step's end against the control's arc end (beyond the sweep's angle).
STEP_PLACE = 1e-6

#: What a wrapped step of a user's propagator came to (:func:`wrap_check`, ``wrapped_step``):
#: recorded, or the reason it was dropped (its result is then invalid).
WRAP_OK, WRAP_CONTROL, WRAP_NONFINITE, WRAP_FAR, WRAP_TURN, WRAP_PLACE, WRAP_DURATION = range(7)
WRAP_REASONS = (
    "recorded",
    "a control the rover cannot drive (wheel speeds outside its limits)",
    "a non-finite result",
    "a result farther than the control can reach in that time",
    "a result at another heading than yaw + omega duration",
    "a result away from where the control's arc ends (another direction, the other side of the arc)",
    "a duration that is NaN or negative (the rover would end behind where its control drives it)",
)


class Model(NamedTuple):
    """The constants of one checker (passed by name to the compiled hot path)."""

    x0: float            #: m, lower-left corner of cell (0, 0)
    y0: float
    inv_cell: float      #: 1/m
    nx: int              #: raster columns (x)
    ny: int              #: raster rows (y)
    xmin: float          #: m, the state space's bounds
    ymin: float
    xmax: float
    ymax: float
    a3: float            #: Eq. 3 speed sensitivity and offset
    a5: float
    b3: float            #: Eq. 4 speed sensitivity and offset
    b5: float
    inv_s_up: float      #: 1 / thresholds of Eqs. 11-12
    inv_s_low: float
    inv_beta: float
    bias_s: float        #: CVaR terms of Eq. 13
    bias_beta: float
    half_r: float        #: m, wheel radius / 2
    r_over_d: float      #: wheel radius / track
    max_step: float      #: s, longest propagation step
    max_length: float    #: m, longest distance one step moves the rover
    slip_mode: bool      #: slip-aware propagation
    straight: float      #: rad, turns below this are integrated as straight lines
    zero: float          #: rounding tolerance of the drift side
    ts_nom: float        #: tanh(a3 omega), tanh(b3 omega) at the nominal speed
    tb_nom: float
    both: bool           #: nominal checks take the worse of both travel directions
    record_margin: float = 0.0  #: m, widening of the box of a step someone else propagated (record_step)
    wheel_radius: float = 1.0   #: m (a user's unicycle controls to wheel speeds)
    track: float = 1.0          #: m
    omega_lo: float = -INF      #: rad/s, the rover's wheel-speed limits with TOL.control_bounds
    omega_hi: float = INF
    slots: int = 1              #: rows per cell of the table: the parts of its ground set
    #: Under declared input errors: the cells' moment data (:data:`ompl_slip.safety.uncertainty.MOMENT_FIELDS`
    #: per cell, flat float64), None without (then nothing below is read).
    moments: object = None
    mo_e1: float = 1.0          #: exp(-sigma_delta^2 / 2), exp(-2 sigma_delta^2): E cos, E cos^2 of the heading error
    mo_e2: float = 1.0
    mo_sey: float = 0.0         #: E|1 + sigma_omega Z| - 1, 1 - tau, Phi(-tau / sigma_omega), sigma_omega^2 (wheel speed)
    mo_slo: float = 1.0
    mo_sptail: float = 0.0
    mo_svar: float = 0.0
    mo_sig_s: float = 0.0       #: Eq. 13's model errors sigma_s, sigma_beta
    mo_sig_b: float = 0.0
    mo_kappa: float = 0.0       #: sqrt(alpha / (1 - alpha)), phi(Phi^-1(alpha)) / (1 - alpha), phi(0) / (2 (1 - alpha))
    mo_c: float = 0.0
    mo_quad: float = 0.0


def model_for(table, *, bounds: tuple[float, float, float, float], wheel_radius: float, track: float,
              step_size: float, max_length: float, slip_mode: bool, nominal_speed: float, both: bool,
              straight: float, zero: float, record_margin: float = 0.0,
              omega_limits: tuple[float, float] = (-INF, INF)) -> Model:
    """The :class:`Model` of a :class:`~ompl_slip.safety.risk_table.RiskTable` for a rover (m), a
    step (s), state-space ``bounds`` (xmin, ymin, xmax, ymax; m) and a nominal speed (m/s)."""
    t = table
    om = nominal_speed / wheel_radius
    xmin, ymin, xmax, ymax = bounds
    extra = {} if t.moment_model is None else t.moment_model
    return Model(
        x0=t.x0, y0=t.y0, inv_cell=t.inv_cell, nx=t.nx, ny=t.ny, xmin=xmin, ymin=ymin, xmax=xmax, ymax=ymax,
        a3=t.a3, a5=t.a5, b3=t.b3, b5=t.b5, inv_s_up=t.inv_s_up, inv_s_low=t.inv_s_low, inv_beta=t.inv_beta,
        bias_s=t.bias_s, bias_beta=t.bias_beta, half_r=0.5 * wheel_radius, r_over_d=wheel_radius / track,
        max_step=step_size * (1.0 + 1e-9), max_length=max_length, slip_mode=bool(slip_mode), straight=straight,
        zero=zero, ts_nom=math.tanh(t.a3 * om), tb_nom=math.tanh(t.b3 * om), both=bool(both),
        record_margin=float(record_margin), wheel_radius=float(wheel_radius), track=float(track),
        omega_lo=float(omega_limits[0]), omega_hi=float(omega_limits[1]), slots=int(t.slots), **extra,
    )


class StepRecord(NamedTuple):
    """What the checker knows of the step that produced a state.

    ``bound_*`` bound rho(R_s), rho(R_beta) over every point of the step (its first instant at
    the start pose with the new control included); ``rho_*`` are the risks at the state itself, the
    worst of its cell's ground set (exact where the cell holds one plane). A registered pose (no
    step) has bound = rho.
    """

    omega_l: float       #: rad/s, the step's wheel speeds
    omega_r: float
    bound_s: float
    bound_beta: float
    rho_s: float
    rho_beta: float


def speed_factors(m: Model, omega_l: float, omega_r: float) -> tuple[float, float]:
    """``(tanh(a3 omega), tanh(b3 omega))`` with omega = |omega_l + omega_r| / 2 (rad/s)."""
    om = 0.5 * (omega_l + omega_r)
    if om < 0.0:
        om = -om
    return math.tanh(m.a3 * om), math.tanh(m.b3 * om)


def cell_of(m: Model, x: float, y: float) -> int:
    """Flat index of the raster cell under (x, y), or -1 off the raster or the bounds."""
    u = (x - m.x0) * m.inv_cell
    v = (y - m.y0) * m.inv_cell
    if not (0.0 <= u < m.nx and 0.0 <= v < m.ny and m.xmin <= x <= m.xmax and m.ymin <= y <= m.ymax):
        return -1
    return int(v) * m.nx + int(u)


def slip(m: Model, cells, k: int, c: float, s: float, ts: float, tb: float) -> tuple[float, float]:
    """Exact (s, beta) of Eqs. 3-4 on cell ``k``'s nominal plane for travel heading (cos, sin) =
    (c, s): what the slip-aware propagation drives with."""
    e0 = STRIDE * m.slots * k
    A = cells[e0]
    B = cells[e0 + 1]
    ca = cells[e0 + 2]
    sa = cells[e0 + 3]
    cd = c * ca + s * sa
    sd = s * ca - c * sa
    if sd < 0.0:
        sd = -sd
    return A * cd * ts + m.a5, (B * sd if cd >= 0.0 else -B * sd) * tb + m.b5


def risk_s(m: Model, sv: float) -> float:
    """rho(R_s) of Eqs. 11, 13 for a slip ratio (convex, piecewise linear)."""
    return (sv * m.inv_s_up if sv >= 0.0 else -sv * m.inv_s_low) + m.bias_s


def risk_beta(m: Model, bv: float) -> float:
    """rho(R_beta) of Eqs. 12-13 for a slip angle (convex, piecewise linear)."""
    return (bv if bv >= 0.0 else -bv) * m.inv_beta + m.bias_beta


def pose_risks(m: Model, cells, x: float, y: float, c: float, s: float, ts: float, tb: float) -> tuple[float, float]:
    """Largest (rho_s, rho_beta) over the ground set of the cell under (x, y) at one travel
    heading (c, s) (exact on a one-plane cell); inf where not traversable."""
    k = cell_of(m, x, y)
    if k < 0:
        return INF, INF
    return arc_risks(m, cells, k, c, s, c, s, False, 0.0, ts, tb)


def arc_risks(m: Model, cells, k: int, c0: float, s0: float, c1: float, s1: float, turns: bool,
              half_sin: float, ts: float, tb: float) -> tuple[float, float]:
    """Largest (rho_s, rho_beta) over cell ``k``'s ground set and the travel headings swept
    counter-clockwise from (c0, s0) to (c1, s1) (less than half a turn, W; one heading when not
    ``turns``); ``half_sin`` = sin(W / 2): the largest of :func:`part_risks` over the cell's
    ``m.slots`` parts (every ground of the cell is in one of them)."""
    e0 = STRIDE * m.slots * k
    if cells[e0] != cells[e0]:
        return INF, INF
    rs, rb = part_risks(m, cells, k, e0, c0, s0, c1, s1, turns, half_sin, ts, tb)
    for p in range(1, m.slots):
        r1, r2 = part_risks(m, cells, k, e0 + STRIDE * p, c0, s0, c1, s1, turns, half_sin, ts, tb)
        if r1 > rs:
            rs = r1
        if r2 > rb:
            rb = r2
    return rs, rb


def part_risks(m: Model, cells, k: int, e0: int, c0: float, s0: float, c1: float, s1: float, turns: bool,
               half_sin: float, ts: float, tb: float) -> tuple[float, float]:
    """Largest (rho_s, rho_beta) over the part of cell ``k``'s ground set at offset ``e0`` of the
    table and the swept headings (:func:`arc_risks`); under declared input errors also the moment
    bound, from the cell's moments (which hold for every part: they bound the whole cell). Exact over the part's polar box: the package
    docstring's extremes of cos(delta) and w(delta) over the arc widened by the part's azimuth
    half-width hw, at both ends of the amplitudes' ranges."""
    ca = cells[e0 + 8]       # delta from the centre of the part's azimuth interval
    sa = cells[e0 + 9]
    ch = cells[e0 + 10]
    p0 = c0 * ca + s0 * sa   # cos, sin of delta at both ends
    q0 = s0 * ca - c0 * sa
    p1 = c1 * ca + s1 * sa
    q1 = s1 * ca - c1 * sa
    full = False
    if ch < 1.0:             # the azimuth is known within hw: delta spans [d0 - hw, d1 + hw]
        if ch <= half_sin:   # W + 2 hw >= pi: every heading
            full = True
        else:
            sh = cells[e0 + 11]
            p0, q0 = p0 * ch + q0 * sh, q0 * ch - p0 * sh
            p1, q1 = p1 * ch - q1 * sh, q1 * ch + p1 * sh
            turns = True
    w0 = (q0 if q0 >= 0.0 else -q0) if p0 >= 0.0 else (-q0 if q0 >= 0.0 else q0)
    w1 = (q1 if q1 >= 0.0 else -q1) if p1 >= 0.0 else (-q1 if q1 >= 0.0 else q1)
    clo, chi = (p0, p1) if p0 <= p1 else (p1, p0)
    wlo, whi = (w0, w1) if w0 <= w1 else (w1, w0)
    if full:
        clo = wlo = -1.0
        chi = whi = 1.0
    elif turns:
        e = ARC_SLACK
        if q0 <= e and q1 >= -e and (p0 > 0.0 or p1 > 0.0):     # delta = 0 inside: cos 1, w 0
            chi = 1.0
            wlo = wlo if wlo < 0.0 else 0.0
            whi = whi if whi > 0.0 else 0.0
        if q0 >= -e and q1 <= e and (p0 < 0.0 or p1 < 0.0):     # delta = pi: cos -1, w 0
            clo = -1.0
            wlo = wlo if wlo < 0.0 else 0.0
            whi = whi if whi > 0.0 else 0.0
        if (p0 >= -e and p1 <= e and (q0 > 0.0 or q1 > 0.0)) or (p0 <= e and p1 >= -e and (q0 < 0.0 or q1 < 0.0)):
            wlo = -1.0                                           # delta = +-pi/2: w jumps +-1
            whi = 1.0
    # s = A cos(delta) ts + a5 over A in [A_lo, A_hi], cos in [clo, chi]; the risk is convex in
    # s: largest at an end of the products' range (same for beta)
    lo, hi = product_range(cells[e0 + 4] * ts, cells[e0 + 5] * ts, clo, chi)
    r1 = risk_s(m, lo + m.a5)
    r2 = risk_s(m, hi + m.a5)
    lo, hi = product_range(cells[e0 + 6] * tb, cells[e0 + 7] * tb, wlo, whi)
    g1 = risk_beta(m, lo + m.b5)
    g2 = risk_beta(m, hi + m.b5)
    rs = r1 if r1 > r2 else r2
    rb = g1 if g1 > g2 else g2
    if m.moments is not None:          # under declared errors: the larger of both
        us, ub = moment_risks(m, m.moments, k, clo, chi, wlo, whi, ts, tb)
        rs = us if us > rs else rs
        rb = ub if ub > rb else rb
    return rs, rb


def speed_moments(m: Model, t: float) -> tuple[float, float, float]:
    """(lo, hi) of E T' and an upper bound of Var T' for T' = tanh(x |1 + sigma Z|), t = tanh(x) >= 0
    (docs/uncertainty.md): the tangent at |y| = 1 bounds the concave u -> tanh(x u) from above, the
    tangent less half its largest curvature (x^2 4 / (3 sqrt 3)) from below; Var T' <= E (T' - t)^2,
    with tanh's slope at most x sech^2(x (1 - tau)) where |y| >= 1 - tau, and |T' - t| <= t elsewhere."""
    if m.mo_svar == 0.0:
        return t, t, 0.0
    if t >= 1.0:
        return 0.0, 1.0, 1.0
    x = math.atanh(t)
    b = x * (1.0 - t * t)
    hi = t + b * m.mo_sey
    lo = t - 0.38490017945975052 * x * x * m.mo_svar
    u = math.tanh(x * m.mo_slo)
    d = x * (1.0 - u * u)
    var = d * d * m.mo_svar + t * t * m.mo_sptail
    return (lo if lo > 0.0 else 0.0), (hi if hi < 1.0 else 1.0), var


def cvar_bound(m: Model, mu_lo: float, mu_hi: float, w: float, sig: float) -> float:
    """Bound of CVaR_alpha(R + sig eps), eps standard normal independent of R, for E R in [mu_lo,
    mu_hi] and E R^2 <= w (docs/uncertainty.md): the least over three bounds of each one's largest
    value over the means (each concave in the mean: the maximiser clipped to the interval):
    Cantelli on the sum, E X + sqrt(alpha / (1 - alpha)) sd X; Cantelli on R plus Eq. 13's term;
    Eq. 13's term plus the stop-loss curvature, E R + c sig + phi(0) Var R / (2 (1 - alpha) sig)."""
    root = math.sqrt(w) if w > 0.0 else 0.0
    hi = mu_hi if mu_hi < root else root
    lo = mu_lo if mu_lo < hi else hi
    k, c = m.mo_kappa, m.mo_c
    v = w + sig * sig
    x = math.sqrt(v / (1.0 + k * k))
    x = lo if x < lo else (hi if x > hi else x)
    r = x + k * math.sqrt(v - x * x)
    x = root / math.sqrt(1.0 + k * k)
    x = lo if x < lo else (hi if x > hi else x)
    d = w - x * x
    r2 = x + k * math.sqrt(d if d > 0.0 else 0.0) + c * sig
    r = r2 if r2 < r else r
    if sig > 0.0:
        x = sig / (2.0 * m.mo_quad)
        x = lo if x < lo else (hi if x > hi else x)
        d = w - x * x
        r3 = x + c * sig + m.mo_quad * (d if d > 0.0 else 0.0) / sig
        r = r3 if r3 < r else r
    return r


def moment_risks(m: Model, mo, k: int, clo: float, chi: float, wlo: float, whi: float, ts: float,
                 tb: float) -> tuple[float, float]:
    """Bounds of the CVaR of the realised (R_s, R_beta) under the declared errors at every point of
    cell ``k``'s ground set with cos(delta) in [clo, chi], w(delta) in [wlo, whi] and nominal speed
    factors ``ts``, ``tb`` (docs/uncertainty.md: the moments of independent factors, then a
    mean-variance bound of the CVaR)."""
    o = 6 * k
    ea_lo, ea_hi, va, eb_lo, eb_hi, vb = mo[o], mo[o + 1], mo[o + 2], mo[o + 3], mo[o + 4], mo[o + 5]
    e1, e2 = m.mo_e1, m.mo_e2
    tl, th, vt = speed_moments(m, ts)
    lo, hi = product_range(ea_lo, ea_hi, e1 * clo, e1 * chi)
    p_lo = lo * tl if lo * tl < lo * th else lo * th
    p_hi = hi * tl if hi * tl > hi * th else hi * th
    ma = ea_lo * ea_lo if ea_lo * ea_lo > ea_hi * ea_hi else ea_hi * ea_hi
    c2 = clo * clo if clo * clo > chi * chi else chi * chi
    c2min = 0.0 if clo <= 0.0 <= chi else (chi * chi if clo * clo > chi * chi else clo * clo)
    mc = e1 * e1 * c2
    vc = 0.5 * (1.0 - e2) + (e2 - e1 * e1) * c2min
    mt = th * th
    var = (ma + va) * (mc + vc) * (mt + vt) - ma * mc * mt
    var = var if var > 0.0 else 0.0
    a5 = m.a5
    m_lo = a5 + p_lo
    m_hi = a5 + p_hi
    m2 = m_lo * m_lo if m_lo * m_lo > m_hi * m_hi else m_hi * m_hi
    root = math.sqrt(m2 + var)
    if m_lo <= 0.0 <= m_hi:
        minm = 0.0
    else:
        minm = -m_hi if m_hi < 0.0 else m_lo
    f1 = m_lo * m.inv_s_up if m_lo >= 0.0 else -m_lo * m.inv_s_low
    f2 = m_hi * m.inv_s_up if m_hi >= 0.0 else -m_hi * m.inv_s_low
    lip = m.inv_s_up if m.inv_s_up > m.inv_s_low else m.inv_s_low
    d = root - minm
    mean = (f1 if f1 > f2 else f2) + 0.5 * (m.inv_s_up + m.inv_s_low) * (d if d > 0.0 else 0.0)
    if m_lo <= 0.0 <= m_hi:
        least = 0.0
    else:
        least = f1 if f1 < f2 else f2
    rs = cvar_bound(m, least, mean, lip * lip * (m2 + var), m.mo_sig_s)
    tl, th, vt = speed_moments(m, tb)
    w2 = wlo * wlo if wlo * wlo > whi * whi else whi * whi
    w2min = 0.0 if wlo <= 0.0 <= whi else (whi * whi if wlo * wlo > whi * whi else wlo * wlo)
    ew2 = 0.5 * (1.0 - e2) + e2 * w2          # E sin^2 of the drawn heading, at most
    ew_hi = math.sqrt(ew2)
    ew_hi = ew_hi if ew_hi < 1.0 else 1.0
    ib = m.inv_beta
    w = (eb_hi * eb_hi + vb) * ew2 * (th * th + vt) * ib * ib
    off = m.b5 * ib if m.b5 >= 0.0 else -m.b5 * ib
    rb = off + cvar_bound(m, eb_lo * e1 * math.sqrt(w2min) * tl * ib, eb_hi * ew_hi * th * ib, w, m.mo_sig_b)
    return rs, rb


def product_range(x0: float, x1: float, c0: float, c1: float) -> tuple[float, float]:
    """Smallest and largest ``x c`` over x in {x0, x1}, c in {c0, c1}: the extremes of a
    bilinear function on a rectangle are at its corners."""
    p, q, r, s = x0 * c0, x0 * c1, x1 * c0, x1 * c1
    lo = p if p < q else q
    lo = r if r < lo else lo
    lo = s if s < lo else lo
    hi = p if p > q else q
    hi = r if r > hi else hi
    hi = s if s > hi else hi
    return lo, hi


def box_risks(m: Model, cells, xlo: float, ylo: float, xhi: float, yhi: float, c0: float, s0: float,
              c1: float, s1: float, turns: bool, half_sin: float, ts: float, tb: float) -> tuple[float, float]:
    """Largest risks over every cell meeting the box [xlo, xhi] x [ylo, yhi] (m) and the
    headings swept from (c0, s0) to (c1, s1); inf if the box leaves the raster or the bounds."""
    if not (m.xmin <= xlo and xhi <= m.xmax and m.ymin <= ylo and yhi <= m.ymax):
        return INF, INF
    u0 = (xlo - m.x0) * m.inv_cell
    v0 = (ylo - m.y0) * m.inv_cell
    u1 = (xhi - m.x0) * m.inv_cell
    v1 = (yhi - m.y0) * m.inv_cell
    if not (u0 >= 0.0 and v0 >= 0.0 and u1 < m.nx and v1 < m.ny):
        return INF, INF
    bs = bb = -INF
    for i in range(int(v0), int(v1) + 1):
        for j in range(int(u0), int(u1) + 1):
            rs, rb = arc_risks(m, cells, i * m.nx + j, c0, s0, c1, s1, turns, half_sin, ts, tb)
            if rs > bs:
                bs = rs
            if rb > bb:
                bb = rb
    return bs, bb


def _contains(c0: float, s0: float, c1: float, s1: float, cx: float, cy: float) -> bool:
    """Does the counter-clockwise arc (less than half a turn) from (c0, s0) to (c1, s1) contain
    the unit direction (cx, cy)? (With slack: a direction on an end counts.)"""
    e = ARC_SLACK
    return (c0 * cy - s0 * cx) >= -e and (cx * s1 - cy * c1) >= -e and (c0 * cx + s0 * cy > 0.0 or c1 * cx + s1 * cy > 0.0)


def step(m: Model, cells, xs: float, ys: float, th0: float, wl: float, wr: float, duration: float,
         result: tuple[float, float, float] | None = None) -> tuple[float, float, float, StepRecord]:
    """One propagation step and its record: ``(x1, y1, yaw1, record)``.

    Integrates Eq. 14 exactly over ``duration`` s from (xs, ys, th0) with wheel speeds
    (wl, wr) rad/s (a closed-form arc; with ``slip_mode`` the slip of the start cell drives the
    arc), wraps the yaw to [-pi, pi), and bounds the risks over the whole step: every cell
    meeting the bounding box of the arc, with every travel heading it sweeps. ``result``: the
    end pose someone else's propagator wrote (``record_step``); the box and the headings then
    also cover it, widened by ``record_margin`` (the other propagator's planned states may drift
    from the arcs the rover really drives), and that pose is the record's state.
    """
    half_r, r_over_d = m.half_r, m.r_over_d
    v = half_r * (wl + wr)
    w = r_over_d * (wr - wl)
    ts, tb = speed_factors(m, wl, wr)
    c0 = math.cos(th0)
    s0 = math.sin(th0)
    tc, tsn = (-c0, -s0) if v < 0.0 else (c0, s0)       # travel heading at the start
    vx = v
    vy = 0.0
    dead = False                                          # a slip step from untraversable ground
    if m.slip_mode:
        k0 = cell_of(m, xs, ys)
        e0 = STRIDE * m.slots * k0
        if k0 < 0 or cells[e0] != cells[e0]:
            dead = True                                   # (driven without slip, never accepted)
        else:
            s_ratio, beta = slip(m, cells, k0, tc, tsn, ts, tb)
            side = s0 * cells[e0 + 2] - c0 * cells[e0 + 3]  # sin(yaw - az): downhill left if > 0
            vx = v * (1.0 - s_ratio)
            vy = vx * math.tan(beta)
            if vy < 0.0:
                vy = -vy
            if side < -m.zero:
                vy = -vy
            elif side <= m.zero:
                vy = 0.0
    dth = w * duration
    th1 = th0 + dth
    c1 = math.cos(th1)
    s1 = math.sin(th1)
    straight = -m.straight < dth < m.straight
    x1, y1 = arc_end(m, xs, ys, c0, s0, c1, s1, vx, vy, w, duration)
    th1 = math.fmod(th1, 2.0 * math.pi)
    if th1 < -math.pi:
        th1 += 2.0 * math.pi
    elif th1 >= math.pi:
        th1 -= 2.0 * math.pi

    # the box of the arc: its ends and the points where its velocity points along an axis
    xlo, xhi = (xs, x1) if xs <= x1 else (x1, xs)
    ylo, yhi = (ys, y1) if ys <= y1 else (y1, ys)
    if straight:
        pad = (abs(vx) + abs(vy)) * abs(duration * dth) + BOX_MARGIN   # >= the arc's sagitta
    else:
        pad = BOX_MARGIN
        speed = math.hypot(vx, vy)
        if speed > 0.0:
            # velocity direction u = R(yaw) (vx, vy) / speed; position = centre + (speed / w) (u_y, -u_x)
            ux0, uy0 = (vx * c0 - vy * s0) / speed, (vx * s0 + vy * c0) / speed
            ux1, uy1 = (vx * c1 - vy * s1) / speed, (vx * s1 + vy * c1) / speed
            r = speed / w
            cx, cy = xs - r * uy0, ys + r * ux0
            if w < 0.0:
                ux0, uy0, ux1, uy1 = ux1, uy1, ux0, uy0  # sweep counter-clockwise
            for dx, dy in ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)):
                if _contains(ux0, uy0, ux1, uy1, dx, dy):
                    px, py = cx + r * dy, cy - r * dx
                    xlo = px if px < xlo else xlo
                    xhi = px if px > xhi else xhi
                    ylo = py if py < ylo else ylo
                    yhi = py if py > yhi else yhi
    # travel headings swept, counter-clockwise: from th0 over dth (and to the result's yaw)
    lo = dth if dth < 0.0 else 0.0
    hi = dth if dth > 0.0 else 0.0
    if result is not None:
        pad += m.record_margin
        x1, y1, th_r = result
        xlo = x1 if x1 < xlo else xlo
        xhi = x1 if x1 > xhi else xhi
        ylo = y1 if y1 < ylo else ylo
        yhi = y1 if y1 > yhi else yhi
        d = math.remainder(th_r - th0, 2.0 * math.pi)
        lo = d if d < lo else lo
        hi = d if d > hi else hi
        th1 = th_r
    if dead or hi - lo >= math.pi:
        bs = bb = INF
    else:
        sign = -1.0 if v < 0.0 else 1.0
        if lo == 0.0 and hi == 0.0:
            ha = (tc, tsn)
            hb = ha
        else:
            ha = (sign * math.cos(th0 + lo), sign * math.sin(th0 + lo))
            hb = (sign * math.cos(th0 + hi), sign * math.sin(th0 + hi))
        bs, bb = box_risks(m, cells, xlo - pad, ylo - pad, xhi + pad, yhi + pad, ha[0], ha[1], hb[0], hb[1],
                           hi > lo, math.sin(0.5 * (hi - lo)), ts, tb)
    sign = -1.0 if v < 0.0 else 1.0
    rs, rb = pose_risks(m, cells, x1, y1, sign * math.cos(th1), sign * math.sin(th1), ts, tb)
    if rs > bs:
        bs = rs   # the end pose is in the box; this only guards rounding
    if rb > bb:
        bb = rb
    return x1, y1, th1, StepRecord(wl, wr, bs, bb, rs, rb)


def arc_end(m: Model, xs: float, ys: float, c0: float, s0: float, c1: float, s1: float, vx: float, vy: float,
            w: float, duration: float) -> tuple[float, float]:
    """Where a constant body velocity (vx, vy) at yaw rate w takes the rover in ``duration``
    from (xs, ys) at heading (c0, s0) to (c1, s1): the exact arc (its expansion about the
    straight line for turns below ``m.straight``)."""
    dth = w * duration
    if -m.straight < dth < m.straight:
        c = c0 - 0.5 * dth * s0
        s = s0 + 0.5 * dth * c0
        return xs + (vx * c - vy * s) * duration, ys + (vx * s + vy * c) * duration
    k = 1.0 / w
    return xs + (vx * (s1 - s0) + vy * (c1 - c0)) * k, ys + (vx * (c0 - c1) + vy * (s1 - s0)) * k


def wheels_of(m: Model, mode: int, a: float, b: float) -> tuple[float, float]:
    """Wheel speeds (rad/s) of a user's control: ``mode`` 0, (a, b) = (omega_l, omega_r);
    otherwise (a, b) = (v, omega) in m/s, rad/s (:func:`ompl_slip.motion.rover.wheel_speeds`)."""
    if mode == 0:
        return a, b
    half = 0.5 * m.track * b
    return (a - half) / m.wheel_radius, (a + half) / m.wheel_radius


def wrap_check(m: Model, xs: float, ys: float, th0: float, wl: float, wr: float, duration: float,
               x1: float, y1: float, th1: float, reach: float) -> int:
    """Is (x1, y1, th1) a step that wheel speeds (wl, wr) can make from (xs, ys, th0) in
    ``duration``? A ``WRAP_*`` code (:data:`WRAP_REASONS`).

    The control is drivable (within ``omega_lo..omega_hi``); the result is finite, no farther
    than ``reach |v| duration``, at heading ``th0 + omega duration``, and within
    ``|v| duration (|omega duration| + STEP_PLACE)`` of where the control's ideal arc ends: any
    integrator whose velocity keeps to the headings the step sweeps (explicit Euler, midpoint,
    Runge-Kutta) ends there, since its chord differs from the arc's by at most the sweep's angle.
    With ``slip_mode`` the drift any safe slip adds too: ``|v| duration (s_max + (1 + s_max) tan
    beta_th)``, s_max the larger slip-ratio threshold.
    A NaN or negative ``duration`` is no step at all (``WRAP_DURATION``).
    """
    if not duration >= 0.0:
        return WRAP_DURATION
    if not (m.omega_lo <= wl <= m.omega_hi and m.omega_lo <= wr <= m.omega_hi):
        return WRAP_CONTROL
    if not (math.isfinite(x1) and math.isfinite(y1) and math.isfinite(th1)):
        return WRAP_NONFINITE
    v = m.half_r * (wl + wr)
    w = m.r_over_d * (wr - wl)
    length = abs(v * duration)
    if math.hypot(x1 - xs, y1 - ys) > reach * length * (1.0 + STEP_REACH) + m.zero:
        return WRAP_FAR
    if abs(math.remainder(th1 - th0 - w * duration, 2.0 * math.pi)) > STEP_HEADING:
        return WRAP_TURN
    c0, s0 = math.cos(th0), math.sin(th0)
    c1, s1 = math.cos(th0 + w * duration), math.sin(th0 + w * duration)
    ex, ey = arc_end(m, xs, ys, c0, s0, c1, s1, v, 0.0, w, duration)
    slack = length * (abs(w * duration) + STEP_PLACE)
    if m.slip_mode:
        s_max = 1.0 / m.inv_s_up if m.inv_s_up < m.inv_s_low else 1.0 / m.inv_s_low
        slack += length * (s_max + (1.0 + s_max) * math.tan(min(1.0 / m.inv_beta, 1.5)))
    if math.hypot(x1 - ex, y1 - ey) > slack + m.zero:
        return WRAP_PLACE
    return WRAP_OK


def nominal_risks(m: Model, cells, x: float, y: float, yaw: float) -> tuple[float, float]:
    """(rho_s, rho_beta) at a pose at the nominal speed, forward (or the worse of both
    directions with ``both``); inf where not traversable."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    rs, rb = pose_risks(m, cells, x, y, c, s, m.ts_nom, m.tb_nom)
    if m.both:
        rs2, rb2 = pose_risks(m, cells, x, y, -c, -s, m.ts_nom, m.tb_nom)
        rs = rs if rs > rs2 else rs2
        rb = rb if rb > rb2 else rb2
    return rs, rb


def standing_record(m: Model, cells, x: float, y: float, yaw: float, wl: float, wr: float) -> StepRecord:
    """The record of a pose reached with (wl, wr) and no step before it (a registered start)."""
    ts, tb = speed_factors(m, wl, wr)
    sign = -1.0 if m.half_r * (wl + wr) < 0.0 else 1.0
    rs, rb = pose_risks(m, cells, x, y, sign * math.cos(yaw), sign * math.sin(yaw), ts, tb)
    return StepRecord(wl, wr, rs, rb, rs, rb)
