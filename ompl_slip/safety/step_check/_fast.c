/*
 * The compiled hot path of ompl_slip.step_check: kernels.py's functions repeated statement by
 * statement (kernels.py is the definition; tests/step_check compares the two decision by
 * decision), behind hot_path.py's interface: Fast(cells=, capacity=, on_long_step=,
 * on_unrecorded=, record_type=, <every field of kernels.Model by name>) with propagate,
 * record_step, is_valid, record, pin and set_on_unrecorded.
 *
 * OMPL calls propagate and is_valid hundreds of thousands of times per plan through the Python
 * bindings; here their arithmetic costs well under a microsecond, leaving the binding calls
 * (reading and writing the state) as the cost.
 *
 * The record store is hot_path.py's design: the newest `capacity` records keyed by the exact
 * (x, y, yaw), oldest pushed out first, a repeated key updated in place (a FIFO array indexed by
 * an open-addressing hash table with linear probing and backward-shift deletion).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define ARC_SLACK 1e-12
#define BOX_MARGIN 1e-9
#define STEP_REACH 1e-9
#define STEP_HEADING 1e-9
#define STEP_PLACE 1e-6
enum { WRAP_OK, WRAP_CONTROL, WRAP_NONFINITE, WRAP_FAR, WRAP_TURN, WRAP_PLACE, WRAP_DURATION, N_WRAP }; /* kernels.WRAP_* */
#define STRIDE 12 /* risk_table.STRIDE: A, B, cos az, sin az, A_lo, A_hi, B_lo, B_hi, cos/sin mid, cos/sin hw */

typedef struct { /* kernels.Model */
    double x0, y0, inv_cell;
    Py_ssize_t nx, ny;
    double xmin, ymin, xmax, ymax;
    double a3, a5, b3, b5, inv_s_up, inv_s_low, inv_beta, bias_s, bias_beta;
    double half_r, r_over_d, max_step, max_length;
    int slip_mode;
    double straight, zero, ts_nom, tb_nom;
    int both;
    double record_margin, wheel_radius, track, omega_lo, omega_hi;
    Py_ssize_t slots; /* rows per cell: the parts of its ground set */
    const double *mo; /* kernels.Model.moments (NULL without declared errors) */
    double mo_e1, mo_e2, mo_sey, mo_slo, mo_sptail, mo_svar, mo_sig_s, mo_sig_b, mo_kappa, mo_c, mo_quad;
} Model;

typedef struct { /* kernels.StepRecord, keyed by the state it produced */
    double key[3];
    double omega_l, omega_r, bound_s, bound_beta, rho_s, rho_beta;
} Rec;

typedef struct {
    PyObject_HEAD
    Model m;
    Py_buffer view;       /* the cells array, read in place: risk_table.CELL_FIELDS per cell */
    Py_buffer mview;      /* the moments (uncertainty.MOMENT_FIELDS per cell), when declared */
    int has_mview;
    const double *cells;
    PyObject *on_long_step, *on_unrecorded, *record_type;
    Rec *recs;            /* FIFO of `cap` records ... */
    int32_t *slot;        /* ... indexed by 2^k >= 2 cap slots (-1: empty) */
    Py_ssize_t cap, head, count;
    uint64_t mask;
    Rec *pinned;          /* registered poses, kept for the checker's lifetime */
    Py_ssize_t npinned, pcap;
    Py_ssize_t wrap_counts[N_WRAP]; /* wrapped steps per kernels.WRAP_* code */
} Fast;

static PyObject *s_getX, *s_getY, *s_getYaw, *s_setXY, *s_setYaw;

/* ------------------------------------------------------------------ kernels.py */

static void speed_factors(const Model *m, double wl, double wr, double *ts, double *tb) {
    double om = 0.5 * (wl + wr);
    if (om < 0.0) om = -om;
    *ts = tanh(m->a3 * om);
    *tb = tanh(m->b3 * om);
}

static Py_ssize_t cell_of(const Model *m, double x, double y) {
    double u = (x - m->x0) * m->inv_cell, v = (y - m->y0) * m->inv_cell;
    if (!(u >= 0.0 && u < (double)m->nx && v >= 0.0 && v < (double)m->ny && m->xmin <= x && x <= m->xmax
          && m->ymin <= y && y <= m->ymax))
        return -1;
    return (Py_ssize_t)v * m->nx + (Py_ssize_t)u;
}

static void slip(const Model *m, const double *e, double c, double s, double ts, double tb, double *sv, double *bv) {
    double cd = c * e[2] + s * e[3];
    double sd = s * e[2] - c * e[3];
    if (sd < 0.0) sd = -sd;
    *sv = e[0] * cd * ts + m->a5;
    *bv = (cd >= 0.0 ? e[1] * sd : -e[1] * sd) * tb + m->b5;
}

static double risk_s(const Model *m, double sv) {
    return (sv >= 0.0 ? sv * m->inv_s_up : -sv * m->inv_s_low) + m->bias_s;
}

static double risk_beta(const Model *m, double bv) {
    return (bv >= 0.0 ? bv : -bv) * m->inv_beta + m->bias_beta;
}

/* kernels.product_range */
static void product_range(double x0, double x1, double c0, double c1, double *lo, double *hi) {
    double p = x0 * c0, q = x0 * c1, r = x1 * c0, s = x1 * c1;
    double l = p < q ? p : q, h = p > q ? p : q;
    if (r < l) l = r;
    if (s < l) l = s;
    if (r > h) h = r;
    if (s > h) h = s;
    *lo = l;
    *hi = h;
}

/* kernels.speed_moments */
static void speed_moments(const Model *m, double t, double *lo, double *hi, double *var) {
    if (m->mo_svar == 0.0) {
        *lo = *hi = t;
        *var = 0.0;
        return;
    }
    if (t >= 1.0) {
        *lo = 0.0;
        *hi = *var = 1.0;
        return;
    }
    double x = atanh(t);
    double b = x * (1.0 - t * t);
    double h = t + b * m->mo_sey;
    double l = t - 0.38490017945975052 * x * x * m->mo_svar;
    double u = tanh(x * m->mo_slo);
    double d = x * (1.0 - u * u);
    *var = d * d * m->mo_svar + t * t * m->mo_sptail;
    *lo = l > 0.0 ? l : 0.0;
    *hi = h < 1.0 ? h : 1.0;
}

static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* kernels.cvar_bound */
static double cvar_bound(const Model *m, double mu_lo, double mu_hi, double w, double sig) {
    double root = w > 0.0 ? sqrt(w) : 0.0;
    double hi = mu_hi < root ? mu_hi : root;
    double lo = mu_lo < hi ? mu_lo : hi;
    double k = m->mo_kappa, c = m->mo_c;
    double v = w + sig * sig;
    double x = clip(sqrt(v / (1.0 + k * k)), lo, hi);
    double r = x + k * sqrt(v - x * x);
    x = clip(root / sqrt(1.0 + k * k), lo, hi);
    double d = w - x * x;
    double r2 = x + k * sqrt(d > 0.0 ? d : 0.0) + c * sig;
    if (r2 < r) r = r2;
    if (sig > 0.0) {
        x = clip(sig / (2.0 * m->mo_quad), lo, hi);
        d = w - x * x;
        double r3 = x + c * sig + m->mo_quad * (d > 0.0 ? d : 0.0) / sig;
        if (r3 < r) r = r3;
    }
    return r;
}

static void product_range(double x0, double x1, double c0, double c1, double *lo, double *hi);

/* kernels.moment_risks */
static void moment_risks(const Model *m, Py_ssize_t k, double clo, double chi, double wlo, double whi, double ts,
                         double tb, double *rs, double *rb) {
    const double *o = m->mo + 6 * k;
    double ea_lo = o[0], ea_hi = o[1], va = o[2], eb_lo = o[3], eb_hi = o[4], vb = o[5];
    double e1 = m->mo_e1, e2 = m->mo_e2, tl, th, vt, lo, hi;
    speed_moments(m, ts, &tl, &th, &vt);
    product_range(ea_lo, ea_hi, e1 * clo, e1 * chi, &lo, &hi);
    double p_lo = lo * tl < lo * th ? lo * tl : lo * th;
    double p_hi = hi * tl > hi * th ? hi * tl : hi * th;
    double ma = ea_lo * ea_lo > ea_hi * ea_hi ? ea_lo * ea_lo : ea_hi * ea_hi;
    double c2 = clo * clo > chi * chi ? clo * clo : chi * chi;
    double c2min = (clo <= 0.0 && 0.0 <= chi) ? 0.0 : (clo * clo > chi * chi ? chi * chi : clo * clo);
    double mc = e1 * e1 * c2;
    double vc = 0.5 * (1.0 - e2) + (e2 - e1 * e1) * c2min;
    double mt = th * th;
    double var = (ma + va) * (mc + vc) * (mt + vt) - ma * mc * mt;
    if (!(var > 0.0)) var = 0.0;
    double a5 = m->a5, m_lo = a5 + p_lo, m_hi = a5 + p_hi;
    double m2 = m_lo * m_lo > m_hi * m_hi ? m_lo * m_lo : m_hi * m_hi;
    double root = sqrt(m2 + var);
    int straddle = m_lo <= 0.0 && 0.0 <= m_hi;
    double minm = straddle ? 0.0 : (m_hi < 0.0 ? -m_hi : m_lo);
    double f1 = m_lo >= 0.0 ? m_lo * m->inv_s_up : -m_lo * m->inv_s_low;
    double f2 = m_hi >= 0.0 ? m_hi * m->inv_s_up : -m_hi * m->inv_s_low;
    double lip = m->inv_s_up > m->inv_s_low ? m->inv_s_up : m->inv_s_low;
    double d = root - minm;
    double mean = (f1 > f2 ? f1 : f2) + 0.5 * (m->inv_s_up + m->inv_s_low) * (d > 0.0 ? d : 0.0);
    double least = straddle ? 0.0 : (f1 < f2 ? f1 : f2);
    *rs = cvar_bound(m, least, mean, lip * lip * (m2 + var), m->mo_sig_s);
    speed_moments(m, tb, &tl, &th, &vt);
    double w2 = wlo * wlo > whi * whi ? wlo * wlo : whi * whi;
    double w2min = (wlo <= 0.0 && 0.0 <= whi) ? 0.0 : (wlo * wlo > whi * whi ? whi * whi : wlo * wlo);
    double ew2 = 0.5 * (1.0 - e2) + e2 * w2;
    double ew_hi = sqrt(ew2);
    if (!(ew_hi < 1.0)) ew_hi = 1.0;
    double ib = m->inv_beta;
    double w = (eb_hi * eb_hi + vb) * ew2 * (th * th + vt) * ib * ib;
    double off = m->b5 >= 0.0 ? m->b5 * ib : -m->b5 * ib;
    *rb = off + cvar_bound(m, eb_lo * e1 * sqrt(w2min) * tl * ib, eb_hi * ew_hi * th * ib, w, m->mo_sig_b);
}

/* kernels.part_risks: the part at e */
static void part_risks(const Model *m, Py_ssize_t k, const double *e, double c0, double s0, double c1, double s1, int turns,
                       double half_sin, double ts, double tb, double *rs, double *rb) {
    double ca = e[8], sa = e[9], ch = e[10];
    double p0 = c0 * ca + s0 * sa, q0 = s0 * ca - c0 * sa;
    double p1 = c1 * ca + s1 * sa, q1 = s1 * ca - c1 * sa;
    int full = 0;
    if (ch < 1.0) {
        if (ch <= half_sin) {
            full = 1;
        } else {
            double sh = e[11], t;
            t = p0 * ch + q0 * sh; q0 = q0 * ch - p0 * sh; p0 = t;
            t = p1 * ch - q1 * sh; q1 = q1 * ch + p1 * sh; p1 = t;
            turns = 1;
        }
    }
    double w0 = p0 >= 0.0 ? fabs(q0) : -fabs(q0);
    double w1 = p1 >= 0.0 ? fabs(q1) : -fabs(q1);
    double clo = p0 <= p1 ? p0 : p1, chi = p0 <= p1 ? p1 : p0;
    double wlo = w0 <= w1 ? w0 : w1, whi = w0 <= w1 ? w1 : w0;
    if (full) {
        clo = wlo = -1.0;
        chi = whi = 1.0;
    } else if (turns) {
        double eps = ARC_SLACK;
        if (q0 <= eps && q1 >= -eps && (p0 > 0.0 || p1 > 0.0)) {
            chi = 1.0;
            if (wlo > 0.0) wlo = 0.0;
            if (whi < 0.0) whi = 0.0;
        }
        if (q0 >= -eps && q1 <= eps && (p0 < 0.0 || p1 < 0.0)) {
            clo = -1.0;
            if (wlo > 0.0) wlo = 0.0;
            if (whi < 0.0) whi = 0.0;
        }
        if ((p0 >= -eps && p1 <= eps && (q0 > 0.0 || q1 > 0.0)) || (p0 <= eps && p1 >= -eps && (q0 < 0.0 || q1 < 0.0))) {
            wlo = -1.0;
            whi = 1.0;
        }
    }
    double lo, hi;
    product_range(e[4] * ts, e[5] * ts, clo, chi, &lo, &hi);
    double r1 = risk_s(m, lo + m->a5), r2 = risk_s(m, hi + m->a5);
    product_range(e[6] * tb, e[7] * tb, wlo, whi, &lo, &hi);
    double g1 = risk_beta(m, lo + m->b5), g2 = risk_beta(m, hi + m->b5);
    *rs = r1 > r2 ? r1 : r2;
    *rb = g1 > g2 ? g1 : g2;
    if (m->mo != NULL) { /* under declared errors: the larger of both */
        double us, ub;
        moment_risks(m, k, clo, chi, wlo, whi, ts, tb, &us, &ub);
        if (us > *rs) *rs = us;
        if (ub > *rb) *rb = ub;
    }
}

/* kernels.arc_risks: the largest over the cell's parts */
static void arc_risks(const Fast *f, Py_ssize_t k, double c0, double s0, double c1, double s1, int turns,
                      double half_sin, double ts, double tb, double *rs, double *rb) {
    const Model *m = &f->m;
    const double *e = f->cells + STRIDE * m->slots * k;
    if (e[0] != e[0]) {
        *rs = *rb = INFINITY;
        return;
    }
    part_risks(m, k, e, c0, s0, c1, s1, turns, half_sin, ts, tb, rs, rb);
    for (Py_ssize_t p = 1; p < m->slots; p++) {
        double r1, r2;
        part_risks(m, k, e + STRIDE * p, c0, s0, c1, s1, turns, half_sin, ts, tb, &r1, &r2);
        if (r1 > *rs) *rs = r1;
        if (r2 > *rb) *rb = r2;
    }
}

static void pose_risks(const Fast *f, double x, double y, double c, double s, double ts, double tb,
                       double *rs, double *rb) {
    Py_ssize_t k = cell_of(&f->m, x, y);
    if (k < 0) {
        *rs = *rb = INFINITY;
        return;
    }
    arc_risks(f, k, c, s, c, s, 0, 0.0, ts, tb, rs, rb);
}

static void box_risks(const Fast *f, double xlo, double ylo, double xhi, double yhi, double c0, double s0,
                      double c1, double s1, int turns, double half_sin, double ts, double tb, double *bs,
                      double *bb) {
    const Model *m = &f->m;
    if (!(m->xmin <= xlo && xhi <= m->xmax && m->ymin <= ylo && yhi <= m->ymax)) {
        *bs = *bb = INFINITY;
        return;
    }
    double u0 = (xlo - m->x0) * m->inv_cell, v0 = (ylo - m->y0) * m->inv_cell;
    double u1 = (xhi - m->x0) * m->inv_cell, v1 = (yhi - m->y0) * m->inv_cell;
    if (!(u0 >= 0.0 && v0 >= 0.0 && u1 < (double)m->nx && v1 < (double)m->ny)) {
        *bs = *bb = INFINITY;
        return;
    }
    double s = -INFINITY, b = -INFINITY, rs, rb;
    for (Py_ssize_t i = (Py_ssize_t)v0; i <= (Py_ssize_t)v1; i++)
        for (Py_ssize_t j = (Py_ssize_t)u0; j <= (Py_ssize_t)u1; j++) {
            arc_risks(f, i * m->nx + j, c0, s0, c1, s1, turns, half_sin, ts, tb, &rs, &rb);
            if (rs > s) s = rs;
            if (rb > b) b = rb;
        }
    *bs = s;
    *bb = b;
}

static int contains(double c0, double s0, double c1, double s1, double cx, double cy) {
    double e = ARC_SLACK;
    return (c0 * cy - s0 * cx) >= -e && (cx * s1 - cy * c1) >= -e && (c0 * cx + s0 * cy > 0.0 || c1 * cx + s1 * cy > 0.0);
}

/* kernels.arc_end */
static void arc_end(const Model *m, double xs, double ys, double c0, double s0, double c1, double s1, double vx,
                    double vy, double w, double duration, double *x1, double *y1) {
    double dth = w * duration;
    if (-m->straight < dth && dth < m->straight) {
        double c = c0 - 0.5 * dth * s0, s = s0 + 0.5 * dth * c0;
        *x1 = xs + (vx * c - vy * s) * duration;
        *y1 = ys + (vx * s + vy * c) * duration;
    } else {
        double k = 1.0 / w;
        *x1 = xs + (vx * (s1 - s0) + vy * (c1 - c0)) * k;
        *y1 = ys + (vx * (c0 - c1) + vy * (s1 - s0)) * k;
    }
}

/* kernels.wrap_check */
static int wrap_check(const Model *m, double xs, double ys, double th0, double wl, double wr, double duration,
                      double x1, double y1, double th1, double reach) {
    if (!(duration >= 0.0)) return WRAP_DURATION;
    if (!(m->omega_lo <= wl && wl <= m->omega_hi && m->omega_lo <= wr && wr <= m->omega_hi)) return WRAP_CONTROL;
    if (!(isfinite(x1) && isfinite(y1) && isfinite(th1))) return WRAP_NONFINITE;
    double v = m->half_r * (wl + wr), w = m->r_over_d * (wr - wl);
    double length = fabs(v * duration);
    if (hypot(x1 - xs, y1 - ys) > reach * length * (1.0 + STEP_REACH) + m->zero) return WRAP_FAR;
    if (fabs(remainder(th1 - th0 - w * duration, 2.0 * M_PI)) > STEP_HEADING) return WRAP_TURN;
    double c0 = cos(th0), s0 = sin(th0), c1 = cos(th0 + w * duration), s1 = sin(th0 + w * duration), ex, ey;
    arc_end(m, xs, ys, c0, s0, c1, s1, v, 0.0, w, duration, &ex, &ey);
    double slack = length * (fabs(w * duration) + STEP_PLACE);
    if (m->slip_mode) {
        double s_max = m->inv_s_up < m->inv_s_low ? 1.0 / m->inv_s_up : 1.0 / m->inv_s_low;
        double beta = 1.0 / m->inv_beta;
        slack += length * (s_max + (1.0 + s_max) * tan(beta < 1.5 ? beta : 1.5));
    }
    if (hypot(x1 - ex, y1 - ey) > slack + m->zero) return WRAP_PLACE;
    return WRAP_OK;
}

/* kernels.step; `result` NULL for the checker's own propagation */
static void step(const Fast *f, double xs, double ys, double th0, double wl, double wr, double duration,
                 const double *result, double out[3], Rec *rec) {
    const Model *m = &f->m;
    double v = m->half_r * (wl + wr), w = m->r_over_d * (wr - wl), ts, tb;
    speed_factors(m, wl, wr, &ts, &tb);
    double c0 = cos(th0), s0 = sin(th0);
    double tc = v < 0.0 ? -c0 : c0, tsn = v < 0.0 ? -s0 : s0;
    double vx = v, vy = 0.0;
    int dead = 0;
    if (m->slip_mode) {
        Py_ssize_t k0 = cell_of(m, xs, ys);
        if (k0 < 0 || f->cells[STRIDE * m->slots * k0] != f->cells[STRIDE * m->slots * k0]) {
            dead = 1;
        } else {
            const double *e0 = f->cells + STRIDE * m->slots * k0;
            double s_ratio, beta;
            slip(m, e0, tc, tsn, ts, tb, &s_ratio, &beta);
            double side = s0 * e0[2] - c0 * e0[3];
            vx = v * (1.0 - s_ratio);
            vy = vx * tan(beta);
            if (vy < 0.0) vy = -vy;
            if (side < -m->zero) vy = -vy;
            else if (side <= m->zero) vy = 0.0;
        }
    }
    double dth = w * duration, th1 = th0 + dth;
    double c1 = cos(th1), s1 = sin(th1), x1, y1;
    int straight = -m->straight < dth && dth < m->straight;
    arc_end(m, xs, ys, c0, s0, c1, s1, vx, vy, w, duration, &x1, &y1);
    th1 = fmod(th1, 2.0 * M_PI);
    if (th1 < -M_PI) th1 += 2.0 * M_PI;
    else if (th1 >= M_PI) th1 -= 2.0 * M_PI;

    double xlo = xs <= x1 ? xs : x1, xhi = xs <= x1 ? x1 : xs;
    double ylo = ys <= y1 ? ys : y1, yhi = ys <= y1 ? y1 : ys;
    double pad;
    if (straight) {
        pad = (fabs(vx) + fabs(vy)) * fabs(duration * dth) + BOX_MARGIN;
    } else {
        pad = BOX_MARGIN;
        double speed = hypot(vx, vy);
        if (speed > 0.0) {
            double ux0 = (vx * c0 - vy * s0) / speed, uy0 = (vx * s0 + vy * c0) / speed;
            double ux1 = (vx * c1 - vy * s1) / speed, uy1 = (vx * s1 + vy * c1) / speed;
            double r = speed / w;
            double cx = xs - r * uy0, cy = ys + r * ux0;
            if (w < 0.0) {
                double t;
                t = ux0; ux0 = ux1; ux1 = t;
                t = uy0; uy0 = uy1; uy1 = t;
            }
            static const double dirs[4][2] = {{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}, {0.0, -1.0}};
            for (int n = 0; n < 4; n++) {
                double dx = dirs[n][0], dy = dirs[n][1];
                if (contains(ux0, uy0, ux1, uy1, dx, dy)) {
                    double px = cx + r * dy, py = cy - r * dx;
                    if (px < xlo) xlo = px;
                    if (px > xhi) xhi = px;
                    if (py < ylo) ylo = py;
                    if (py > yhi) yhi = py;
                }
            }
        }
    }
    double lo = dth < 0.0 ? dth : 0.0, hi = dth > 0.0 ? dth : 0.0;
    if (result != NULL) {
        pad += m->record_margin;
        x1 = result[0];
        y1 = result[1];
        if (x1 < xlo) xlo = x1;
        if (x1 > xhi) xhi = x1;
        if (y1 < ylo) ylo = y1;
        if (y1 > yhi) yhi = y1;
        double d = remainder(result[2] - th0, 2.0 * M_PI);
        if (d < lo) lo = d;
        if (d > hi) hi = d;
        th1 = result[2];
    }
    double bs, bb, sign = v < 0.0 ? -1.0 : 1.0;
    if (dead || hi - lo >= M_PI) {
        bs = bb = INFINITY;
    } else {
        double ha0, ha1, hb0, hb1;
        if (lo == 0.0 && hi == 0.0) {
            ha0 = hb0 = tc;
            ha1 = hb1 = tsn;
        } else {
            ha0 = sign * cos(th0 + lo);
            ha1 = sign * sin(th0 + lo);
            hb0 = sign * cos(th0 + hi);
            hb1 = sign * sin(th0 + hi);
        }
        box_risks(f, xlo - pad, ylo - pad, xhi + pad, yhi + pad, ha0, ha1, hb0, hb1, hi > lo, sin(0.5 * (hi - lo)),
                  ts, tb, &bs, &bb);
    }
    double rs, rb;
    pose_risks(f, x1, y1, sign * cos(th1), sign * sin(th1), ts, tb, &rs, &rb);
    if (rs > bs) bs = rs;
    if (rb > bb) bb = rb;
    out[0] = x1;
    out[1] = y1;
    out[2] = th1;
    rec->key[0] = x1; rec->key[1] = y1; rec->key[2] = th1;
    rec->omega_l = wl; rec->omega_r = wr;
    rec->bound_s = bs; rec->bound_beta = bb; rec->rho_s = rs; rec->rho_beta = rb;
}

static void nominal_risks(const Fast *f, double x, double y, double yaw, double *rs, double *rb) {
    double c = cos(yaw), s = sin(yaw);
    pose_risks(f, x, y, c, s, f->m.ts_nom, f->m.tb_nom, rs, rb);
    if (f->m.both) {
        double rs2, rb2;
        pose_risks(f, x, y, -c, -s, f->m.ts_nom, f->m.tb_nom, &rs2, &rb2);
        if (rs2 > *rs) *rs = rs2;
        if (rb2 > *rb) *rb = rb2;
    }
}

/* ------------------------------------------------------------------ the record store */

static int same3(const double *a, double x, double y, double t) {
    return a[0] == x && a[1] == y && a[2] == t;
}

static uint64_t bits(double v) {
    uint64_t b;
    v += 0.0; /* -0.0 == 0.0: one hash for both, as in Python */
    memcpy(&b, &v, sizeof b);
    return b;
}

static uint64_t hash3(double x, double y, double t) {
    uint64_t h = bits(x) * 0x9E3779B97F4A7C15ULL;
    h ^= bits(y) + 0x632BE59BD9B4E019ULL + (h << 6) + (h >> 2);
    h ^= bits(t) + 0x94D049BB133111EBULL + (h << 6) + (h >> 2);
    h ^= h >> 31;
    return h * 0xBF58476D1CE4E5B9ULL;
}

static Py_ssize_t store_find(const Fast *f, double x, double y, double t) {
    for (uint64_t i = hash3(x, y, t) & f->mask;; i = (i + 1) & f->mask) {
        int32_t k = f->slot[i];
        if (k < 0) return -1;
        if (same3(f->recs[k].key, x, y, t)) return k;
    }
}

static void store_unlink(Fast *f, int32_t k) {
    const double *key = f->recs[k].key;
    uint64_t p = hash3(key[0], key[1], key[2]) & f->mask;
    while (f->slot[p] != k) p = (p + 1) & f->mask;
    for (uint64_t q = (p + 1) & f->mask; f->slot[q] >= 0; q = (q + 1) & f->mask) {
        const double *kq = f->recs[f->slot[q]].key;
        uint64_t h = hash3(kq[0], kq[1], kq[2]) & f->mask;
        /* the entry at q may move to p unless its home h lies in the cyclic range (p, q] */
        if (p <= q ? (h <= p || h > q) : (h <= p && h > q)) {
            f->slot[p] = f->slot[q];
            p = q;
        }
    }
    f->slot[p] = -1;
}

static void store_put(Fast *f, const Rec *r) {
    Py_ssize_t k = store_find(f, r->key[0], r->key[1], r->key[2]);
    if (k >= 0) {
        f->recs[k] = *r;
        return;
    }
    k = f->head;
    if (f->count == f->cap) store_unlink(f, (int32_t)k);
    else f->count++;
    f->recs[k] = *r;
    uint64_t i = hash3(r->key[0], r->key[1], r->key[2]) & f->mask;
    while (f->slot[i] >= 0) i = (i + 1) & f->mask;
    f->slot[i] = (int32_t)k;
    f->head = (f->head + 1) % f->cap;
}

static const Rec *find(const Fast *f, double x, double y, double t) {
    Py_ssize_t k = store_find(f, x, y, t);
    if (k >= 0) return &f->recs[k];
    for (Py_ssize_t i = 0; i < f->npinned; i++)
        if (same3(f->pinned[i].key, x, y, t)) return &f->pinned[i];
    return NULL;
}

/* ------------------------------------------------------------------ Python methods */

static int get_double(PyObject *obj, PyObject *name, double *out) {
    PyObject *r = PyObject_CallMethodNoArgs(obj, name);
    if (r == NULL) return -1;
    *out = PyFloat_AsDouble(r);
    Py_DECREF(r);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int get_index(PyObject *obj, Py_ssize_t i, double *out) {
    PyObject *r = PySequence_GetItem(obj, i);
    if (r == NULL) return -1;
    *out = PyFloat_AsDouble(r);
    Py_DECREF(r);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int get_pose(PyObject *state, double *x, double *y, double *t) {
    return get_double(state, s_getX, x) || get_double(state, s_getY, y) || get_double(state, s_getYaw, t);
}

static int check_duration(Fast *f, PyObject *arg, double *duration) {
    *duration = PyFloat_AsDouble(arg);
    if (*duration == -1.0 && PyErr_Occurred()) return -1;
    if (*duration > f->m.max_step || *duration < -f->m.max_step) {
        PyObject *r = PyObject_CallOneArg(f->on_long_step, arg);
        Py_XDECREF(r);
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_RuntimeError, "on_long_step did not raise");
        return -1;
    }
    return 0;
}

static PyObject *fast_is_valid(Fast *f, PyObject *state) {
    double x, y, t;
    if (get_pose(state, &x, &y, &t)) return NULL;
    if (!isfinite(x + y + t)) Py_RETURN_FALSE;     /* a NaN pose is nowhere: invalid, never unrecorded */
    const Rec *rec = find(f, x, y, t);
    if (rec != NULL) return PyBool_FromLong(rec->bound_s < 1.0 && rec->bound_beta < 1.0);
    if (f->on_unrecorded != NULL) {
        PyObject *r = PyObject_CallFunction(f->on_unrecorded, "ddd", x, y, t);
        Py_XDECREF(r);
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_RuntimeError, "on_unrecorded did not raise");
        return NULL;
    }
    double rs, rb;
    nominal_risks(f, x, y, t, &rs, &rb);
    return PyBool_FromLong(rs < 1.0 && rb < 1.0);
}

static PyObject *fast_propagate(Fast *f, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "propagate(start, control, duration, result)");
        return NULL;
    }
    double xs, ys, th0, wl, wr, duration, out[3];
    if (check_duration(f, args[2], &duration) || get_pose(args[0], &xs, &ys, &th0) || get_index(args[1], 0, &wl)
        || get_index(args[1], 1, &wr))
        return NULL;
    Rec rec;
    step(f, xs, ys, th0, wl, wr, duration, NULL, out, &rec);
    PyObject *px = PyFloat_FromDouble(out[0]), *py = PyFloat_FromDouble(out[1]), *pt = PyFloat_FromDouble(out[2]);
    if (px == NULL || py == NULL || pt == NULL) {
        Py_XDECREF(px); Py_XDECREF(py); Py_XDECREF(pt);
        return NULL;
    }
    PyObject *a1[3] = {args[3], px, py};
    PyObject *r1 = PyObject_VectorcallMethod(s_setXY, a1, 3 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
    PyObject *a2[2] = {args[3], pt};
    PyObject *r2 = r1 ? PyObject_VectorcallMethod(s_setYaw, a2, 2 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL) : NULL;
    Py_DECREF(px); Py_DECREF(py); Py_DECREF(pt);
    Py_XDECREF(r1);
    if (r2 == NULL) return NULL;
    Py_DECREF(r2);
    store_put(f, &rec);
    Py_RETURN_NONE;
}

static PyObject *fast_record_step(Fast *f, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "record_step(start, omega_l, omega_r, duration, result)");
        return NULL;
    }
    double xs, ys, th0, wl, wr, duration, end[3], out[3];
    if (check_duration(f, args[3], &duration) || get_pose(args[0], &xs, &ys, &th0)
        || get_pose(args[4], &end[0], &end[1], &end[2]))
        return NULL;
    wl = PyFloat_AsDouble(args[1]);
    if (wl == -1.0 && PyErr_Occurred()) return NULL;
    wr = PyFloat_AsDouble(args[2]);
    if (wr == -1.0 && PyErr_Occurred()) return NULL;
    Rec rec;
    step(f, xs, ys, th0, wl, wr, duration, end, out, &rec);
    store_put(f, &rec);
    Py_RETURN_NONE;
}

/* a user's control as two real numbers: hot_path.control_pair */
static int control_pair(PyObject *obj, double *a, double *b) {
    if (PyUnicode_Check(obj) || PyBytes_Check(obj) || PyByteArray_Check(obj)) goto bad;
    PyObject *seq = PySequence_Fast(obj, "");
    if (seq == NULL) goto bad;
    if (PySequence_Fast_GET_SIZE(seq) != 2) {
        Py_DECREF(seq);
        goto bad;
    }
    for (int i = 0; i < 2; i++) {
        PyObject *q = PySequence_Fast_GET_ITEM(seq, i);
        const char *tn = Py_TYPE(q)->tp_name;
        if (PyBool_Check(q) || PyUnicode_Check(q) || PyBytes_Check(q) || PyComplex_Check(q)
            || strcmp(tn, "numpy.bool") == 0 || strcmp(tn, "numpy.bool_") == 0 || strncmp(tn, "numpy.complex", 13) == 0
            || !(PyFloat_Check(q) || PyLong_Check(q) || PyNumber_Check(q))) {
            Py_DECREF(seq);
            goto bad;
        }
        double v = PyFloat_AsDouble(q);
        if (v == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            goto bad;
        }
        if (i == 0) *a = v; else *b = v;
    }
    Py_DECREF(seq);
    return 0;
bad:
    PyErr_Clear();
    PyErr_SetString(PyExc_TypeError, "a control must be two real numbers");
    return -1;
}

/* on_drop(code, a, b, c): code -1 with a = the control callable's output; else the start pose */
static int call_on_drop(PyObject *on_drop, long code, PyObject *a, double x, double y, double t) {
    if (on_drop == Py_None) return 0;
    PyObject *r = a != NULL ? PyObject_CallFunction(on_drop, "lOdd", code, a, 0.0, 0.0)
                            : PyObject_CallFunction(on_drop, "lddd", code, x, y, t);
    if (r == NULL) return -1;
    Py_DECREF(r);
    return 0;
}

/* hot_path.PyHotPath.wrapped_step */
static PyObject *fast_wrapped_step(Fast *f, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError,
                        "wrapped_step(propagate, mode, user, reach, on_drop, start, control, duration, result)");
        return NULL;
    }
    PyObject *propagate = args[0], *user = args[2], *on_drop = args[4];
    double xs, ys, th0, a, b, duration, x1, y1, th1;
    long mode = PyLong_AsLong(args[1]);
    double reach = PyFloat_AsDouble(args[3]);
    if (PyErr_Occurred() || check_duration(f, args[7], &duration) || get_pose(args[5], &xs, &ys, &th0)) return NULL;
    if (mode == 2) {
        PyObject *out = PyObject_CallOneArg(user, args[6]);
        if (out == NULL) return NULL;
        int bad = control_pair(out, &a, &b);
        if (bad) {
            PyErr_Clear();
            call_on_drop(on_drop, -1, out, 0.0, 0.0, 0.0);
            Py_DECREF(out);
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "a control must be two real numbers");
            return NULL;
        }
        Py_DECREF(out);
    } else if (get_index(args[6], 0, &a) || get_index(args[6], 1, &b)) {
        return NULL;
    }
    const Model *m = &f->m;
    double wl = a, wr = b;
    if (mode != 0) {
        double half = 0.5 * m->track * b;
        wl = (a - half) / m->wheel_radius;
        wr = (a + half) / m->wheel_radius;
    }
    PyObject *r = PyObject_Vectorcall(propagate, args + 5, 4, NULL);
    if (r == NULL) return NULL;
    Py_DECREF(r);
    if (get_pose(args[8], &x1, &y1, &th1)) return NULL;
    if (!(-M_PI <= th1 && th1 < M_PI)) {
        th1 = fmod(th1, 2.0 * M_PI);          /* rover.wrap_angle: OMPL's SO2 enforceBounds */
        if (th1 < -M_PI) th1 += 2.0 * M_PI;
        else if (th1 >= M_PI) th1 -= 2.0 * M_PI;
        PyObject *pt = PyFloat_FromDouble(th1);
        if (pt == NULL) return NULL;
        PyObject *a2[2] = {args[8], pt};
        PyObject *r2 = PyObject_VectorcallMethod(s_setYaw, a2, 2 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
        Py_DECREF(pt);
        if (r2 == NULL) return NULL;
        Py_DECREF(r2);
        if (get_double(args[8], s_getYaw, &th1)) return NULL;
    }
    int code = wrap_check(m, xs, ys, th0, wl, wr, duration, x1, y1, th1, reach);
    Rec rec;
    f->wrap_counts[code]++;
    if (code != WRAP_OK) {
        /* never over the start's own record; a NaN key could never be found again */
        if (!(x1 == xs && y1 == ys && th1 == th0) && isfinite(x1 + y1 + th1)) {
            rec.key[0] = x1; rec.key[1] = y1; rec.key[2] = th1;
            rec.omega_l = wl; rec.omega_r = wr;
            rec.bound_s = rec.bound_beta = rec.rho_s = rec.rho_beta = INFINITY;
            store_put(f, &rec);
        }
        if (call_on_drop(on_drop, code, NULL, xs, ys, th0)) return NULL;
        Py_RETURN_NONE;
    }
    double end[3] = {x1, y1, th1}, out[3];
    step(f, xs, ys, th0, wl, wr, duration, end, out, &rec);
    store_put(f, &rec);
    Py_RETURN_NONE;
}

static PyObject *fast_wrap_counts(Fast *f, PyObject *Py_UNUSED(ignored)) {
    PyObject *t = PyTuple_New(N_WRAP);
    if (t == NULL) return NULL;
    for (int i = 0; i < N_WRAP; i++) {
        PyObject *v = PyLong_FromSsize_t(f->wrap_counts[i]);
        if (v == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, v);
    }
    return t;
}

static PyObject *fast_count_wrapped(Fast *f, PyObject *arg) {
    long code = PyLong_AsLong(arg);
    if (code == -1 && PyErr_Occurred()) return NULL;
    if (code < 0 || code >= N_WRAP) {
        PyErr_SetString(PyExc_ValueError, "count_wrapped: a WRAP_* code");
        return NULL;
    }
    f->wrap_counts[code]++;
    Py_RETURN_NONE;
}

static PyObject *fast_reject(Fast *f, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "reject(x, y, yaw)");
        return NULL;
    }
    Rec rec;
    for (int i = 0; i < 3; i++) {
        rec.key[i] = PyFloat_AsDouble(args[i]);
        if (rec.key[i] == -1.0 && PyErr_Occurred()) return NULL;
    }
    rec.omega_l = rec.omega_r = NAN;
    rec.bound_s = rec.bound_beta = rec.rho_s = rec.rho_beta = INFINITY;
    store_put(f, &rec);
    Py_RETURN_NONE;
}

static PyObject *fast_record(Fast *f, PyObject *const *args, Py_ssize_t nargs) {
    double v[3];
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "record(x, y, yaw)");
        return NULL;
    }
    for (int i = 0; i < 3; i++) {
        v[i] = PyFloat_AsDouble(args[i]);
        if (v[i] == -1.0 && PyErr_Occurred()) return NULL;
    }
    const Rec *r = find(f, v[0], v[1], v[2]);
    if (r == NULL) Py_RETURN_NONE;
    return PyObject_CallFunction(f->record_type, "dddddd", r->omega_l, r->omega_r, r->bound_s, r->bound_beta,
                                 r->rho_s, r->rho_beta);
}

static PyObject *fast_pin(Fast *f, PyObject *args) {
    Rec r;
    if (!PyArg_ParseTuple(args, "ddd(dddddd)", &r.key[0], &r.key[1], &r.key[2], &r.omega_l, &r.omega_r, &r.bound_s,
                          &r.bound_beta, &r.rho_s, &r.rho_beta))
        return NULL;
    if (f->npinned == f->pcap) {
        Py_ssize_t pc = f->pcap ? 2 * f->pcap : 8;
        Rec *p = PyMem_Realloc(f->pinned, pc * sizeof(Rec));
        if (p == NULL) return PyErr_NoMemory();
        f->pinned = p;
        f->pcap = pc;
    }
    f->pinned[f->npinned++] = r;
    Py_RETURN_NONE;
}

static PyObject *fast_set_on_unrecorded(Fast *f, PyObject *cb) {
    Py_CLEAR(f->on_unrecorded);
    if (cb != Py_None) {
        Py_INCREF(cb);
        f->on_unrecorded = cb;
    }
    Py_RETURN_NONE;
}

static void fast_dealloc(Fast *f) {
    if (f->cells != NULL) PyBuffer_Release(&f->view);
    if (f->has_mview) PyBuffer_Release(&f->mview);
    PyMem_Free(f->recs);
    PyMem_Free(f->slot);
    PyMem_Free(f->pinned);
    Py_XDECREF(f->on_long_step);
    Py_XDECREF(f->on_unrecorded);
    Py_XDECREF(f->record_type);
    Py_TYPE(f)->tp_free((PyObject *)f);
}

static PyObject *fast_new(PyTypeObject *type, PyObject *args, PyObject *kwds) {
    static char *names[] = {"cells", "capacity", "on_long_step", "on_unrecorded", "record_type",
                            "x0", "y0", "inv_cell", "nx", "ny", "xmin", "ymin", "xmax", "ymax",
                            "a3", "a5", "b3", "b5", "inv_s_up", "inv_s_low", "inv_beta", "bias_s", "bias_beta",
                            "half_r", "r_over_d", "max_step", "max_length", "slip_mode", "straight", "zero",
                            "ts_nom", "tb_nom", "both", "record_margin", "wheel_radius", "track", "omega_lo",
                            "omega_hi", "slots", "moments", "mo_e1", "mo_e2", "mo_sey", "mo_slo", "mo_sptail", "mo_svar", "mo_sig_s",
                            "mo_sig_b", "mo_kappa", "mo_c", "mo_quad", NULL};
    PyObject *cells, *on_long, *on_unrec, *rtype, *moments = Py_None;
    Py_ssize_t cap;
    Model m;
    memset(&m, 0, sizeof m);
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OnOOOdddnndddddddddddddddddpddddpdddddn|Oddddddddddd", names, &cells, &cap, &on_long,
                                     &on_unrec, &rtype, &m.x0, &m.y0, &m.inv_cell, &m.nx, &m.ny, &m.xmin, &m.ymin,
                                     &m.xmax, &m.ymax, &m.a3, &m.a5, &m.b3, &m.b5, &m.inv_s_up, &m.inv_s_low,
                                     &m.inv_beta, &m.bias_s, &m.bias_beta, &m.half_r, &m.r_over_d, &m.max_step,
                                     &m.max_length, &m.slip_mode, &m.straight, &m.zero, &m.ts_nom, &m.tb_nom,
                                     &m.both, &m.record_margin, &m.wheel_radius, &m.track, &m.omega_lo,
                                     &m.omega_hi, &m.slots, &moments, &m.mo_e1, &m.mo_e2, &m.mo_sey, &m.mo_slo, &m.mo_sptail, &m.mo_svar,
                                     &m.mo_sig_s, &m.mo_sig_b, &m.mo_kappa, &m.mo_c, &m.mo_quad))
        return NULL;
    if (m.slots < 1) {
        PyErr_SetString(PyExc_ValueError, "Fast: slots must be >= 1");
        return NULL;
    }
    if (cap < 1 || cap > (1 << 28)) {
        PyErr_SetString(PyExc_ValueError, "Fast: capacity must be in [1, 2**28]");
        return NULL;
    }
    Fast *f = (Fast *)type->tp_alloc(type, 0);
    if (f == NULL) return NULL;
    f->m = m;
    if (PyObject_GetBuffer(cells, &f->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        Py_DECREF(f);
        return NULL;
    }
    f->cells = (const double *)f->view.buf;
    if (f->view.itemsize != sizeof(double) || f->view.format == NULL || strcmp(f->view.format, "d") != 0
        || f->view.len != m.nx * m.ny * m.slots * STRIDE * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "Fast: cells must be a C-contiguous float64 array of nx * ny * slots * 12 values");
        Py_DECREF(f);
        return NULL;
    }
    f->m.mo = NULL;
    if (moments != Py_None) {
        if (PyObject_GetBuffer(moments, &f->mview, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
            Py_DECREF(f);
            return NULL;
        }
        f->has_mview = 1;
        if (f->mview.itemsize != sizeof(double) || f->mview.format == NULL || strcmp(f->mview.format, "d") != 0
            || f->mview.len != m.nx * m.ny * 6 * (Py_ssize_t)sizeof(double)) {
            PyErr_SetString(PyExc_ValueError, "Fast: moments must be a C-contiguous float64 array of nx * ny * 6 values");
            Py_DECREF(f);
            return NULL;
        }
        f->m.mo = (const double *)f->mview.buf;
    }
    uint64_t nslot = 2;
    while (nslot < 2 * (uint64_t)cap) nslot <<= 1;
    f->cap = cap;
    f->mask = nslot - 1;
    f->recs = PyMem_Malloc(cap * sizeof(Rec));
    f->slot = PyMem_Malloc(nslot * sizeof(int32_t));
    if (f->recs == NULL || f->slot == NULL) {
        Py_DECREF(f);
        return PyErr_NoMemory();
    }
    memset(f->slot, 0xff, nslot * sizeof(int32_t));
    Py_INCREF(on_long);
    f->on_long_step = on_long;
    if (on_unrec != Py_None) {
        Py_INCREF(on_unrec);
        f->on_unrecorded = on_unrec;
    }
    Py_INCREF(rtype);
    f->record_type = rtype;
    return (PyObject *)f;
}

static PyMethodDef fast_methods[] = {
    {"is_valid", (PyCFunction)fast_is_valid, METH_O, "is_valid(state) -> bool"},
    {"propagate", (PyCFunction)(void (*)(void))fast_propagate, METH_FASTCALL, "propagate(start, control, duration, result)"},
    {"record_step", (PyCFunction)(void (*)(void))fast_record_step, METH_FASTCALL,
     "record_step(start, omega_l, omega_r, duration, result)"},
    {"record", (PyCFunction)(void (*)(void))fast_record, METH_FASTCALL, "record(x, y, yaw) -> StepRecord or None"},
    {"reject", (PyCFunction)(void (*)(void))fast_reject, METH_FASTCALL, "reject(x, y, yaw): make a state invalid"},
    {"wrapped_step", (PyCFunction)(void (*)(void))fast_wrapped_step, METH_FASTCALL,
     "wrapped_step(propagate, mode, user, reach, on_drop, start, control, duration, result)"},
    {"wrap_counts", (PyCFunction)fast_wrap_counts, METH_NOARGS, "wrap_counts() -> steps per WRAP_* code"},
    {"count_wrapped", (PyCFunction)fast_count_wrapped, METH_O, "count_wrapped(code)"},
    {"pin", (PyCFunction)fast_pin, METH_VARARGS, "pin(x, y, yaw, record)"},
    {"set_on_unrecorded", (PyCFunction)fast_set_on_unrecorded, METH_O, "set_on_unrecorded(callable or None)"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject FastType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "ompl_slip.step_check._fast.Fast",
    .tp_basicsize = sizeof(Fast),
    .tp_dealloc = (destructor)fast_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Compiled hot path of ompl_slip.step_check (see hot_path.py).",
    .tp_methods = fast_methods,
    .tp_new = fast_new,
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fast", "Compiled hot path of ompl_slip.step_check.", -1,
                                    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__fast(void) {
    if (PyType_Ready(&FastType) < 0) return NULL;
    s_getX = PyUnicode_InternFromString("getX");
    s_getY = PyUnicode_InternFromString("getY");
    s_getYaw = PyUnicode_InternFromString("getYaw");
    s_setXY = PyUnicode_InternFromString("setXY");
    s_setYaw = PyUnicode_InternFromString("setYaw");
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&FastType);
    if (PyModule_AddObject(m, "Fast", (PyObject *)&FastType) < 0) {
        Py_DECREF(&FastType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
