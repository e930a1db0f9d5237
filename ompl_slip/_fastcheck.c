/*
 * Optional compiled hot path of ompl_slip.ompl.glue: the validity check and the propagation
 * step of SlipRiskValidityChecker, with exactly the arithmetic of the pure-Python closures in
 * glue._callbacks() (the reference implementation, used when this module is not built; the
 * tests run both and compare them decision by decision).
 *
 * OMPL calls both functions hundreds of thousands of times per plan through the Python
 * bindings; in Python their float arithmetic costs ~5 us per step, here ~0.1 us, leaving the
 * binding calls (reading and writing the state) as the cost.
 *
 * Step records (the control that produced a state and the risk at the step's start) live in the
 * same store as in the Python version: the newest `record_capacity` records, keyed by the exact
 * (x, y, yaw) the propagator wrote (a FIFO indexed by an open-addressing hash table here, an
 * OrderedDict there). A state whose record was pushed out counts as unrecorded.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>
#include <stdint.h>

#define NVAL 8

typedef struct {
    double key[3];
    double wl, wr, ts, tb, c, s, curv, half, rs0, rb0;
    int used;
} Rec;

typedef struct {
    PyObject_HEAD
    double *tab;
    unsigned char *ok;
    Py_ssize_t nx, ny;
    double x0, y0, inv_cell, nxf, nyf;
    double xmin, ymin, xmax, ymax;
    double a3, a5, b3, b5, inv_up, inv_low, inv_b, inv_s, bias_s, bias_b, sign_jump, beta_floor;
    double ts_nom, tb_nom;
    int both, slip_mode;
    double half_r, r_over_d, max_step, straight, zero;
    PyObject *on_long_step;
    PyObject *on_unrecorded; /* raises for a state no record produced, or NULL: nominal speed */
    Rec *recs;          /* the record store: a FIFO of `cap` records ... */
    int32_t *slot;      /* ... indexed by an open-addressing hash table of 2 * cap slots (-1: empty) */
    Py_ssize_t cap, head, count;
    uint64_t mask;
    Rec *pinned;
    Py_ssize_t npinned, pcap;
    double memo[7];
    int memo_ok;
} Fast;

static PyObject *s_getX, *s_getY, *s_getYaw, *s_setXY, *s_setYaw;

static int same3(const double *a, double x, double y, double t) {
    return a[0] == x && a[1] == y && a[2] == t;
}

/* Entry of the cell containing (x, y), or NULL when off the bounds/raster or off-domain. */
static const double *cell(Fast *f, double x, double y) {
    double u = (x - f->x0) * f->inv_cell, v = (y - f->y0) * f->inv_cell;
    if (!(u >= 0.0 && u < f->nxf && v >= 0.0 && v < f->nyf && x >= f->xmin && x <= f->xmax
          && y >= f->ymin && y <= f->ymax))
        return NULL;
    Py_ssize_t k = (Py_ssize_t)v * f->nx + (Py_ssize_t)u;
    return f->ok[k] ? f->tab + k * NVAL : NULL;
}

/* Exact slip (Eqs. 3-4) in a cell for a travel heading (c, s): kernels.slip. */
static void slip(Fast *f, const double *e, double c, double s, double ts, double tb,
                 double *sv, double *bv, double *cd_out) {
    double ca = e[2], sa = e[3];
    double cd = c * ca + s * sa;
    double sd = s * ca - c * sa;
    if (sd < 0.0) sd = -sd;
    *sv = e[0] * cd * ts + f->a5;
    *bv = (cd >= 0.0 ? e[1] * sd : -e[1] * sd) * tb + f->b5;
    *cd_out = cd;
}

/* Exact risks (Eqs. 11-13): kernels.risk. */
static void risk(Fast *f, const double *e, double c, double s, double ts, double tb,
                 double *rs, double *rb, double *cd) {
    double sv, bv;
    slip(f, e, c, s, ts, tb, &sv, &bv, cd);
    *rs = (sv >= 0.0 ? sv * f->inv_up : -sv * f->inv_low) + f->bias_s;
    *rb = (bv >= 0.0 ? bv * f->inv_b : -bv * f->inv_b) + f->bias_b;
}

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

/* ---- the record store (same design as the Python OrderedDict: FIFO of `cap` records keyed by
 * the exact (x, y, yaw); a new key pushes out the oldest record, an existing key is updated in place) */
static uint64_t bits(double v) {
    uint64_t b;
    v += 0.0; /* -0.0 == 0.0: one hash for both */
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

static Py_ssize_t store_find(Fast *f, double x, double y, double t) {
    for (uint64_t i = hash3(x, y, t) & f->mask;; i = (i + 1) & f->mask) {
        int32_t k = f->slot[i];
        if (k < 0) return -1;
        if (same3(f->recs[k].key, x, y, t)) return k;
    }
}

/* remove record k's slot (backward-shift deletion keeps linear probing chains intact) */
static void store_unlink(Fast *f, int32_t k) {
    const double *key = f->recs[k].key;
    uint64_t p = hash3(key[0], key[1], key[2]) & f->mask;
    while (f->slot[p] != k) p = (p + 1) & f->mask;
    for (uint64_t q = (p + 1) & f->mask; f->slot[q] >= 0; q = (q + 1) & f->mask) {
        const double *kq = f->recs[f->slot[q]].key;
        uint64_t h = hash3(kq[0], kq[1], kq[2]) & f->mask;
        /* the entry at q may move to p when its home h is not in the cyclic range (p, q] */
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

static const Rec *find(Fast *f, double x, double y, double t) {
    Py_ssize_t k = store_find(f, x, y, t);
    if (k >= 0) return &f->recs[k];
    for (Py_ssize_t i = 0; i < f->npinned; i++)
        if (same3(f->pinned[i].key, x, y, t)) return &f->pinned[i];
    return NULL;
}

/* (bound_s, bound_b, rho_s, rho_b) of glue.step_risks for a pose and an optional record. */
static void evaluate(Fast *f, double x, double y, double yaw, const Rec *rec, double out[4]) {
    const double *e = cell(f, x, y);
    if (e == NULL) {
        out[0] = out[1] = out[2] = out[3] = INFINITY;
        return;
    }
    double rs, rb, cd;
    if (rec == NULL) {
        double c = cos(yaw), s = sin(yaw);
        risk(f, e, c, s, f->ts_nom, f->tb_nom, &rs, &rb, &cd);
        if (f->both) {
            double rs2, rb2, cd2;
            risk(f, e, -c, -s, f->ts_nom, f->tb_nom, &rs2, &rb2, &cd2);
            if (rs2 > rs) rs = rs2;
            if (rb2 > rb) rb = rb2;
        }
        out[0] = out[2] = rs;
        out[1] = out[3] = rb;
        return;
    }
    double ts = rec->ts, tb = rec->tb;
    risk(f, e, rec->c, rec->s, ts, tb, &rs, &rb, &cd);
    out[2] = rs;
    out[3] = rb;
    if (rec->rs0 == -INFINITY) {
        out[0] = rs;
        out[1] = rb;
        return;
    }
    /* kernels.bound */
    double A = e[0], B = e[1];
    double ds = ts * e[4] * f->inv_s, db = tb * e[5] * f->inv_b;
    if (fabs(cd) <= e[6] + 2.0 * rec->half) db += f->sign_jump;
    double rs0 = rec->rs0 + ds, rb0 = rec->rb0 + db;
    double bs = (rs > rs0 ? rs : rs0) + ds + ts * fabs(A) * rec->curv * f->inv_s;
    double bb = (rb > rb0 ? rb : rb0) + db + tb * fabs(B) * rec->curv * f->inv_b;
    double floor_b = f->beta_floor + tb * e[7] * f->inv_b;
    out[0] = bs;
    out[1] = bb > floor_b ? bb : floor_b;
}

static PyObject *fast_is_valid(Fast *f, PyObject *state) {
    double x, y, t, out[4];
    if (get_double(state, s_getX, &x) || get_double(state, s_getY, &y) || get_double(state, s_getYaw, &t))
        return NULL;
    const Rec *rec = find(f, x, y, t);
    if (rec == NULL && f->on_unrecorded != NULL) {
        PyObject *r = PyObject_CallFunction(f->on_unrecorded, "ddd", x, y, t);
        Py_XDECREF(r);
        return NULL; /* on_unrecorded raises */
    }
    evaluate(f, x, y, t, rec, out);
    if (out[0] < 1.0 && out[1] < 1.0) {
        if (rec != NULL) {
            double m[7] = {x, y, t, rec->wl, rec->wr, out[2], out[3]};
            memcpy(f->memo, m, sizeof m);
            f->memo_ok = 1;
        }
        Py_RETURN_TRUE;
    }
    Py_RETURN_FALSE;
}

static PyObject *fast_propagate(Fast *f, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "propagate(start, control, duration, result)");
        return NULL;
    }
    PyObject *start = args[0], *control = args[1], *result = args[3];
    double xs, ys, th0, wl, wr;
    double duration = PyFloat_AsDouble(args[2]);
    if (duration == -1.0 && PyErr_Occurred()) return NULL;
    if (get_double(start, s_getX, &xs) || get_double(start, s_getY, &ys) || get_double(start, s_getYaw, &th0)
        || get_index(control, 0, &wl) || get_index(control, 1, &wr))
        return NULL;
    if (duration > f->max_step || duration < -f->max_step) {
        PyObject *r = PyObject_CallOneArg(f->on_long_step, args[2]);
        Py_XDECREF(r);
        return NULL; /* on_long_step raises */
    }
    double v = f->half_r * (wl + wr), w = f->r_over_d * (wr - wl);
    double om = fabs(0.5 * (wl + wr));
    double ts = tanh(f->a3 * om), tb = tanh(f->b3 * om);
    double c0 = cos(th0), s0 = sin(th0);
    double tc = v < 0.0 ? -c0 : c0, tsn = v < 0.0 ? -s0 : s0;
    double rs0, rb0, cd;
    const double *e0 = NULL;
    if (f->memo_ok && f->memo[0] == xs && f->memo[1] == ys && f->memo[2] == th0 && f->memo[3] == wl
        && f->memo[4] == wr) {
        rs0 = f->memo[5];
        rb0 = f->memo[6];
        if (f->slip_mode) e0 = cell(f, xs, ys);
    } else {
        e0 = cell(f, xs, ys);
        if (e0 == NULL) rs0 = rb0 = INFINITY;
        else risk(f, e0, tc, tsn, ts, tb, &rs0, &rb0, &cd);
    }
    double vx = v, vy = 0.0;
    if (f->slip_mode && e0 != NULL) {
        double s_ratio, beta;
        slip(f, e0, tc, tsn, ts, tb, &s_ratio, &beta, &cd);
        double side = s0 * e0[2] - c0 * e0[3];
        vx = v * (1.0 - s_ratio);
        vy = fabs(vx * tan(beta));
        if (side < -f->zero) vy = -vy;
        else if (side <= f->zero) vy = 0.0;
    }
    double dth = w * duration, th1 = th0 + dth;
    double c1 = cos(th1), s1 = sin(th1), x1, y1;
    if (-f->straight < dth && dth < f->straight) {
        double c = c0 - 0.5 * dth * s0, s = s0 + 0.5 * dth * c0;
        x1 = xs + (vx * c - vy * s) * duration;
        y1 = ys + (vx * s + vy * c) * duration;
    } else {
        double k = 1.0 / w;
        x1 = xs + (vx * (s1 - s0) + vy * (c1 - c0)) * k;
        y1 = ys + (vx * (c0 - c1) + vy * (s1 - s0)) * k;
    }
    th1 = fmod(th1, 2.0 * M_PI);
    if (th1 < -M_PI) th1 += 2.0 * M_PI;
    else if (th1 >= M_PI) th1 -= 2.0 * M_PI;

    PyObject *px = PyFloat_FromDouble(x1), *py = PyFloat_FromDouble(y1), *pt = PyFloat_FromDouble(th1);
    if (px == NULL || py == NULL || pt == NULL) {
        Py_XDECREF(px); Py_XDECREF(py); Py_XDECREF(pt);
        return NULL;
    }
    PyObject *a1[3] = {result, px, py};
    PyObject *r1 = PyObject_VectorcallMethod(s_setXY, a1, 3 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
    PyObject *a2[2] = {result, pt};
    PyObject *r2 = r1 ? PyObject_VectorcallMethod(s_setYaw, a2, 2 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL) : NULL;
    Py_DECREF(px); Py_DECREF(py); Py_DECREF(pt);
    Py_XDECREF(r1);
    if (r2 == NULL) return NULL;
    Py_DECREF(r2);

    double half = fabs(0.5 * dth);
    if (v < 0.0) { c1 = -c1; s1 = -s1; }
    Rec rec;
    rec.key[0] = x1; rec.key[1] = y1; rec.key[2] = th1;
    rec.wl = wl; rec.wr = wr; rec.ts = ts; rec.tb = tb; rec.c = c1; rec.s = s1;
    rec.curv = 1.0 - cos(half); rec.half = half; rec.rs0 = rs0; rec.rb0 = rb0; rec.used = 1;
    store_put(f, &rec);
    Py_RETURN_NONE;
}

static PyObject *rec_tuple(const Rec *r) {
    return Py_BuildValue("(dddddddddd)", r->wl, r->wr, r->ts, r->tb, r->c, r->s, r->curv, r->half, r->rs0, r->rb0);
}

/* record(x, y, yaw): the step record of a state (peek; None if there is none). */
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
    if (r != NULL) return rec_tuple(r);
    Py_RETURN_NONE;
}

static int parse_rec(PyObject *args, Rec *r) {
    memset(r, 0, sizeof *r);
    if (!PyArg_ParseTuple(args, "ddd(dddddddddd)", &r->key[0], &r->key[1], &r->key[2], &r->wl, &r->wr, &r->ts,
                          &r->tb, &r->c, &r->s, &r->curv, &r->half, &r->rs0, &r->rb0))
        return -1;
    r->used = 1;
    return 0;
}

/* push(x, y, yaw, record): a step record written by someone else's propagator (record_step). */
static PyObject *fast_push(Fast *f, PyObject *args) {
    Rec r;
    if (parse_rec(args, &r)) return NULL;
    store_put(f, &r);
    Py_RETURN_NONE;
}

/* pin(x, y, yaw, record): keep a record for the checker's lifetime (registered poses). */
static PyObject *fast_pin(Fast *f, PyObject *args) {
    Rec r;
    if (parse_rec(args, &r)) return NULL;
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

/* set_on_unrecorded(callable or None) */
static PyObject *fast_set_on_unrecorded(Fast *f, PyObject *cb) {
    Py_CLEAR(f->on_unrecorded);
    if (cb != Py_None) {
        Py_INCREF(cb);
        f->on_unrecorded = cb;
    }
    Py_RETURN_NONE;
}

static void fast_dealloc(Fast *f) {
    PyMem_Free(f->tab);
    PyMem_Free(f->ok);
    PyMem_Free(f->pinned);
    PyMem_Free(f->recs);
    PyMem_Free(f->slot);
    Py_XDECREF(f->on_long_step);
    Py_XDECREF(f->on_unrecorded);
    Py_TYPE(f)->tp_free((PyObject *)f);
}

/* Fast(tab: bytes-like of ny*nx*8 doubles, ok: bytes-like of ny*nx flags, nx, ny,
 *      geometry: (x0, y0, inv_cell, xmin, ymin, xmax, ymax),
 *      model: (a3, a5, b3, b5, inv_up, inv_low, inv_b, inv_s, bias_s, bias_b),
 *      motion: (ts_nom, tb_nom, both, slip_mode, half_r, r_over_d, max_step, straight, zero),
 *      on_long_step: callable raising the error for a too-long step,
 *      on_unrecorded: callable(x, y, yaw) raising for a state without a record, or None) */
static PyObject *fast_new(PyTypeObject *type, PyObject *args, PyObject *kwds) {
    Py_buffer tab, ok;
    Py_ssize_t nx, ny;
    double g[7], m[10], mo[9];
    int both, slip_mode;
    PyObject *cb, *unrec;
    Py_ssize_t cap;
    if (!PyArg_ParseTuple(args, "y*y*nn(ddddddd)(dddddddddd)(ddppddddd)OOn", &tab, &ok, &nx, &ny, &g[0], &g[1], &g[2],
                          &g[3], &g[4], &g[5], &g[6], &m[0], &m[1], &m[2], &m[3], &m[4], &m[5], &m[6], &m[7], &m[8],
                          &m[9], &mo[0], &mo[1], &both, &slip_mode, &mo[4], &mo[5], &mo[6], &mo[7], &mo[8], &cb, &unrec, &cap))
        return NULL;
    Fast *f = NULL;
    if (tab.len != nx * ny * NVAL * (Py_ssize_t)sizeof(double) || ok.len != nx * ny) {
        PyErr_SetString(PyExc_ValueError, "Fast: table sizes do not match nx * ny");
        goto done;
    }
    if (cap < 1 || cap > (1 << 28)) {
        PyErr_SetString(PyExc_ValueError, "Fast: record capacity must be in [1, 2**28]");
        goto done;
    }
    f = (Fast *)type->tp_alloc(type, 0);
    if (f == NULL) goto done;
    f->tab = PyMem_Malloc(tab.len);
    f->ok = PyMem_Malloc(ok.len ? ok.len : 1);
    if (f->tab == NULL || f->ok == NULL) {
        Py_DECREF(f);
        f = NULL;
        PyErr_NoMemory();
        goto done;
    }
    uint64_t nslot = 2;
    while (nslot < 2 * (uint64_t)cap) nslot <<= 1;
    f->cap = cap;
    f->mask = nslot - 1;
    f->recs = PyMem_Malloc(cap * sizeof(Rec));
    f->slot = PyMem_Malloc(nslot * sizeof(int32_t));
    if (f->recs == NULL || f->slot == NULL) {
        Py_DECREF(f);
        f = NULL;
        PyErr_NoMemory();
        goto done;
    }
    memset(f->slot, 0xff, nslot * sizeof(int32_t));
    memcpy(f->tab, tab.buf, tab.len);
    memcpy(f->ok, ok.buf, ok.len);
    f->nx = nx; f->ny = ny; f->nxf = (double)nx; f->nyf = (double)ny;
    f->x0 = g[0]; f->y0 = g[1]; f->inv_cell = g[2]; f->xmin = g[3]; f->ymin = g[4]; f->xmax = g[5]; f->ymax = g[6];
    f->a3 = m[0]; f->a5 = m[1]; f->b3 = m[2]; f->b5 = m[3]; f->inv_up = m[4]; f->inv_low = m[5]; f->inv_b = m[6];
    f->inv_s = m[7]; f->bias_s = m[8]; f->bias_b = m[9];
    f->sign_jump = 2.0 * fabs(f->b5) * f->inv_b;
    f->beta_floor = fabs(f->b5) * f->inv_b + f->bias_b;
    f->ts_nom = mo[0]; f->tb_nom = mo[1]; f->both = both; f->slip_mode = slip_mode;
    f->half_r = mo[4]; f->r_over_d = mo[5]; f->max_step = mo[6]; f->straight = mo[7]; f->zero = mo[8];
    Py_INCREF(cb);
    f->on_long_step = cb;
    if (unrec != Py_None) {
        Py_INCREF(unrec);
        f->on_unrecorded = unrec;
    }
done:
    PyBuffer_Release(&tab);
    PyBuffer_Release(&ok);
    return (PyObject *)f;
}

static PyMethodDef fast_methods[] = {
    {"is_valid", (PyCFunction)fast_is_valid, METH_O, "is_valid(state) -> bool"},
    {"propagate", (PyCFunction)(void (*)(void))fast_propagate, METH_FASTCALL, "propagate(start, control, duration, result)"},
    {"record", (PyCFunction)(void (*)(void))fast_record, METH_FASTCALL, "record(x, y, yaw) -> tuple or None"},
    {"pin", (PyCFunction)fast_pin, METH_VARARGS, "pin(x, y, yaw, record)"},
    {"push", (PyCFunction)fast_push, METH_VARARGS, "push(x, y, yaw, record)"},
    {"set_on_unrecorded", (PyCFunction)fast_set_on_unrecorded, METH_O, "set_on_unrecorded(callable or None)"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject FastType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "ompl_slip._fastcheck.Fast",
    .tp_basicsize = sizeof(Fast),
    .tp_dealloc = (destructor)fast_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Compiled validity check and propagation step of SlipRiskValidityChecker.",
    .tp_methods = fast_methods,
    .tp_new = fast_new,
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fastcheck", "Compiled hot path of ompl_slip's OMPL glue.", -1, NULL};

PyMODINIT_FUNC PyInit__fastcheck(void) {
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
