/* _fastloop.c - compiled inner loop of cosim's fixed-step methods (see cosim/fastloop.py).
 *
 * cosim_run performs macro steps k0 <= k < k1 of a fixed-step run exactly as the Python code does
 * (Execution._run_fixed; SignalCoupling, RateExtrapolator, Wiring._run_plan; Jacobi, GaussSeidel and
 * HingeCoupling steps; PowerMonitor): the rate inputs of the step (value and rate = sum_i w[.][i] *
 * sample_i over the history, oldest first; one fmi2SetReal per unit), every unit's fmi2DoStep over
 * [t, t+h] (in sub-steps for multirate units, their polynomial re-expanded per sub-step), the exchange
 * plan at t+h (fmi2GetReal into slots, gain * value + offset, delay lines, fmi2SetReal), the history
 * sample at t+h, the check that every exchanged value is finite, then one row [t_next, recorded values,
 * power bonds, hinge columns] per step. Optional parts: corrector passes (jacobi-pc: FMU states saved
 * and restored), Gauss-Seidel (held exchanges unit by unit), the constraint hinge (predictor, trials,
 * Broyden update, dense solve, bonds), the power monitor. The weights are those of the fixed-step grid
 * once the history is full (the start-up steps run in Python).
 *
 * All arithmetic is the same IEEE double arithmetic as the Python path, operation for operation; build
 * with -ffp-contract=off so that no fused multiply-add changes a rounding.
 *
 * FMI 2.0 and 3.0 units alike: every FMI call goes through step_call, get_reals or set_reals, which call the
 * unit's own version (cosim_unit.fmi and the fmi field of each op, rate entry and hinge block); the methods
 * below never name a version.
 *
 * It stops at the first FMI call returning more than fmi2Warning, or during which the FMU logged an
 * error (pythonfmu reports some failures only that way), or at a non-finite value, and reports where, so
 * the Python side raises the same typed errors (unit, time, call) as the pure-Python loop.
 */
#define _GNU_SOURCE   /* dladdr */
#include <dlfcn.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "_fastloop.h"
#include "cosim_direct.h"   /* src/cosim/build/native/: the direct path of cosim's own native units */

/* ---------------------------------------------------------------- the FMI calls, per version (FMI2, FMI3) */
typedef int (*do_step_fn)(void *, double, double, int);
typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*do_step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*get_float64_fn)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*set_float64_fn)(void *, const unsigned int *, size_t, const double *, size_t);
#define FMI_DISCARD 2   /* fmi2Discard == fmi3Discard; OK, Warning, Error, Fatal have equal values too */

/* Unit2._fmi_do_step / Unit3._fmi_do_step: FMI 3.0 with noSetFMUStatePriorToCurrentPoint true, into the unit's
   own out-arguments (its terminated() and last_successful_time read them); a step that asked to terminate or
   returned early answers at least fmi3Discard, as in Python */
static inline __attribute__((always_inline)) int step_call(const cosim_unit *u, double t, double h)
{
    if (u->fmi == FMI3) {
        bool *f = (bool *)u->flags;
        int status;
        f[1] = f[2] = false;
        status = ((do_step3_fn)u->do_step)(u->component, t, h, true, &f[0], &f[1], &f[2], u->last_time);
        return ((f[1] || f[2]) && status < FMI_DISCARD) ? FMI_DISCARD : status;
    }
    return ((do_step_fn)u->do_step)(u->component, t, h, 1);
}

/* fmi2GetReal / fmi3GetFloat64 (n scalars: nValueReferences == nValues) */
static int get_reals(int64_t fmi, void *fn, void *comp, const unsigned int *vr, int64_t n, double *buf)
{
    if (fmi == FMI3) return ((get_float64_fn)fn)(comp, vr, (size_t)n, buf, (size_t)n);
    return ((get_real_fn)fn)(comp, vr, (size_t)n, buf);
}

/* fmi2SetReal / fmi3SetFloat64 */
static int set_reals(int64_t fmi, void *fn, void *comp, const unsigned int *vr, int64_t n, const double *buf)
{
    if (fmi == FMI3) return ((set_float64_fn)fn)(comp, vr, (size_t)n, buf, (size_t)n);
    return ((set_real_fn)fn)(comp, vr, (size_t)n, buf);
}

/* ---------------------------------------------------------------- the direct path (cosim_direct.h) */
/* the output groups ``need`` are to be computed before a read: one not valid, or outside stepping (every group) */
static inline int direct_stale(const cosim_direct *d, int64_t need)
{
    return ((int)need & ~*d->valid) || *d->phase != d->stepping;
}

/* fmi2GetReal of cosim's own native unit (template.c cs_get_reals) on its Reals: the output groups the block reads
   computed where not valid (in initialization every group: the unit's update does it, as the FMI call), then the
   values copied; the value references were checked once (cosim_direct_block) */
static int direct_get(const cosim_direct *d, const int64_t *index, int64_t n, int64_t need, double *buf)
{
    int64_t i;
    const double *r = d->r;
    if (direct_stale(d, need) && d->update(d->model, (int)need) != 0) return 3;   /* fmi2Error, as cs_get_reals */
    for (i = 0; i < n; ++i) buf[i] = r[index[i]];
    return 0;
}

/* one Real set in stepping (template.c cs_set_reals): its bits against the Real's, written; the groups reading it
   if it changed (the caller invalidates them once for the block) */
static inline int direct_store(const cosim_direct *d, int64_t at, double v)
{
    int changed = memcmp(&d->r[at], &v, sizeof(double)) != 0 ? d->reads[at] : 0;
    d->r[at] = v;
    return changed;
}

/* fmi2SetReal in stepping: direct_store of each value, the groups reading a changed one invalidated; outside
   stepping the FMI call (its effect there depends on the phase) */
static int direct_set(const cosim_direct *d, const int64_t *index, int64_t n, const double *buf)
{
    int64_t i;
    int changed = 0;
    for (i = 0; i < n; ++i) changed |= direct_store(d, index[i], buf[i]);
    *d->valid &= ~changed;
    return 0;
}

#define DIRECT(b) ((const cosim_direct *)(b)->direct)
#define GET_BLOCK(b) ((b)->direct ? direct_get(DIRECT(b), (b)->index, (b)->n, (b)->need, (b)->buf) \
    : get_reals((b)->fmi, (b)->fn, (b)->component, (b)->vr, (b)->n, (b)->buf))
#define SET_N(b, n_) (((b)->direct && *DIRECT(b)->phase == DIRECT(b)->stepping) \
    ? direct_set(DIRECT(b), (b)->index, (n_), (b)->buf) \
    : set_reals((b)->fmi, (b)->fn, (b)->component, (b)->vr, (n_), (b)->buf))
#define SET_BLOCK(b) SET_N((b), (b)->n)
#define SET_RATES(r) SET_N((r), 2 * (r)->m)

int64_t cosim_direct_size(void) { return (int64_t)sizeof(cosim_direct); }

void *cosim_direct_find(void *fn)
{   /* the library holding fn is loaded already (RTLD_NOLOAD): its reference is given back at once */
    Dl_info info;
    void *lib, *sym;
    if (!fn || !dladdr(fn, &info) || !info.dli_fname) return NULL;
    lib = dlopen(info.dli_fname, RTLD_LAZY | RTLD_NOLOAD);
    if (!lib) return NULL;
    sym = dlsym(lib, COSIM_DIRECT_SYMBOL);
    dlclose(lib);
    return sym;
}

int64_t cosim_direct_block(void *sym, void *component, int64_t for_set, const unsigned int *vr, int64_t n,
                           void *direct, int64_t *index, int64_t *need)
{
    cosim_direct *d = (cosim_direct *)direct;
    if (!sym || !component || !direct || n <= 0) return 0;
    return ((cosim_direct_fn)sym)(component, d, sizeof(cosim_direct), for_set != 0, vr, (size_t)n, index, need) == 0
           && d->version == COSIM_DIRECT_VERSION;
}

#define DT(d, i) ((d)->t[((d)->head_len[0] + (i)) % (d)->cap])
#define DU(d, i) ((d)->u[((d)->head_len[0] + (i)) % (d)->cap])

static double lagrange4(const cosim_delay *d, int64_t lo, int64_t m, double x)   /* delay.lagrange */
{
    double total = 0.0;
    int64_t a, b;
    for (a = 0; a < m; ++a) {
        double w = 1.0, xa = DT(d, lo + a);
        for (b = 0; b < m; ++b)
            if (b != a) w = w * ((x - DT(d, lo + b)) / (xa - DT(d, lo + b)));
        total = total + w * DU(d, lo + a);
    }
    return total;
}

static int delay_value(cosim_delay *d, double t, double u, double *out)   /* DelayLine.value */
{
    int64_t *hl = d->head_len, j, lo, len;
    double target;
    if (hl[1] && t <= DT(d, hl[1] - 1))
        while (hl[1] && DT(d, hl[1] - 1) >= t) hl[1] -= 1;
    if (hl[1] == d->cap) return 1;
    d->t[(hl[0] + hl[1]) % d->cap] = t;
    d->u[(hl[0] + hl[1]) % d->cap] = u;
    hl[1] += 1;
    target = t - d->delay;
    while (hl[1] > 4 && DT(d, 2) <= target) { hl[0] = (hl[0] + 1) % d->cap; hl[1] -= 1; }
    len = hl[1];
    if (target <= DT(d, 0)) { *out = DU(d, 0); return 0; }
    if (target >= DT(d, len - 1)) { *out = DU(d, len - 1); return 0; }
    j = 0;
    while (DT(d, j + 1) < target) ++j;
    lo = j - 1 < len - 4 ? j - 1 : len - 4;
    if (lo < 0) lo = 0;
    *out = lagrange4(d, lo, (lo + 4 < len ? lo + 4 : len) - lo, target);
    return 0;
}
typedef int (*get_state_fn)(void *, void **);
typedef int (*set_state_fn)(void *, void *);
typedef int (*free_state_fn)(void *, void **);
#define FMI2_WARNING 1

static int power_inputs_applied(const cosim_power *pw, int64_t k, cosim_result *res)  /* inputs_applied */
{
    int64_t j;
    void *const *from = pw->applied_from;
    double *applied = pw->applied, *rates = pw->rate;
    for (j = 0; j < pw->n; ++j) {
        const cosim_hblock *b;
        int64_t before;
        int status;
        if (from && from[2 * j]) {   /* what the rate input set just now */
            const double *rate = (const double *)from[2 * j + 1];
            applied[j] = *(const double *)from[2 * j];
            rates[j] = rate ? *rate : 0.0;
            continue;
        }
        b = &pw->inputs[j];
        before = *b->errors;
        status = GET_BLOCK(b);
        if (status > FMI2_WARNING || *b->errors != before) {
            res->step = k; res->where = FAILED_POWER; res->index = j; res->status = status;
            res->errors_before = before;
            return 1;
        }
        applied[j] = b->buf[0];
        rates[j] = (b->n == 2) ? b->buf[1] : 0.0;
    }
    return 0;
}

static void power_update(const cosim_power *pw, const double *values, double t, double *row)  /* update */
{
    int64_t j;
    int has_prev = pw->acc[2] != 0.0;
    double h = t - pw->acc[1], s = 0.0;
    for (j = 0; j < pw->n; ++j) {
        double f1 = values[pw->f_slot[j]], v1 = values[pw->v_slot[j]], f0 = pw->prev_f[j], v0 = pw->prev_v[j];
        double work = 0.0;
        if (has_prev) {
            double fb0 = isnan(pw->applied[j]) ? f0 : pw->applied[j];
            double fb1 = fb0 + pw->rate[j] * h;
            double moved = 0.5 * h * (fabs(f0 * v0) + fabs(f1 * v1));
            work = 0.5 * h * ((f0 - fb0) * v0 + (f1 - fb1) * v1);
            s = s + moved;
            pw->through[j] = pw->through[j] + moved;
        }
        pw->last_work[j] = work;
        pw->residual[j] = pw->residual[j] + work;
        pw->prev_f[j] = f1;
        pw->prev_v[j] = v1;
        pw->applied[j] = NAN;
        pw->rate[j] = 0.0;
        row[2 * j] = f1 * v1;
        row[2 * j + 1] = pw->residual[j];
    }
    if (has_prev) pw->acc[0] = pw->acc[0] + s;
    pw->acc[1] = t;
    pw->acc[2] = 1.0;
}
/* ---------------------------------------------------------------- dense kernels (coupling/dense.py) */
/* The kernels below, broyden, max_abs and h_solve's body are inlined where they are called (KERNEL), so that h_solve
 * instantiates them once with the constant size of the usual one-hinge case (n = 2, see h_solve) and once with the
 * run-time size: the same operations in the same order either way (no reassociation, -ffp-contract=off), only the
 * loops are unrolled, so every result is bit for bit the same. */
#define KERNEL static inline __attribute__((always_inline))
/* dense.solve's elimination of the matrix a (n x n) into m: the upper triangle of the eliminated matrix, below
 * the diagonal the multiplier f = m[i][k] / pivot of step k in its row's position at step k (the rows below the
 * diagonal of column k are swapped at step k, never after: dense.solve swaps whole rows, but reads the columns
 * left of the current one no more), piv[k] the row swapped with row k (as a double, exact). 1 if a pivot is 0. */
KERNEL int dense_lu(int64_t n, const double *a, double *m, double *piv)
{
    int64_t i, j, k;
    for (i = 0; i < n * n; ++i) m[i] = a[i];
    for (k = 0; k < n; ++k) {
        int64_t p = k;
        double best = fabs(m[k * n + k]);
        for (i = k + 1; i < n; ++i) {
            double v = fabs(m[i * n + k]);
            if (v > best) { p = i; best = v; }
        }
        if (!(best > 0.0)) return 1;
        piv[k] = (double)p;
        if (p != k)
            for (j = k; j < n; ++j) { double tmp = m[k * n + j]; m[k * n + j] = m[p * n + j]; m[p * n + j] = tmp; }
        {
            double pv = m[k * n + k];
            for (i = k + 1; i < n; ++i) {
                double f = m[i * n + k] / pv;
                m[i * n + k] = f;
                for (j = k + 1; j < n; ++j) m[i * n + j] = m[i * n + j] - f * m[k * n + j];
            }
        }
    }
    return 0;
}

/* dense.solve's operations on the right-hand side b, from dense_lu's m and piv: per step k the swap of x[k]
 * and x[piv[k]], then x[i] - f x[k] below it; back substitution. Each x gets the operations of dense.solve in
 * its order, so x is bit for bit dense.solve(a, b), for each b of one elimination. */
KERNEL void dense_lu_solve(int64_t n, const double *m, const double *piv, const double *b, double *x)
{
    int64_t i, j, k;
    for (i = 0; i < n; ++i) x[i] = b[i];
    for (k = 0; k < n; ++k) {
        int64_t p = (int64_t)piv[k];
        if (p != k) { double tmp = x[k]; x[k] = x[p]; x[p] = tmp; }
        for (i = k + 1; i < n; ++i) x[i] = x[i] - m[i * n + k] * x[k];
    }
    for (i = n - 1; i >= 0; --i) {
        double s = x[i];
        for (j = i + 1; j < n; ++j) s = s - m[i * n + j] * x[j];
        x[i] = s / m[i * n + i];
    }
}

KERNEL int dense_solve(int64_t n, const double *a, const double *b, double *x, double *m, double *piv)
{   /* dense.solve */
    if (dense_lu(n, a, m, piv)) return 1;
    dense_lu_solve(n, m, piv, b, x);
    return 0;
}

KERNEL double dense_dot(int64_t n, const double *x, const double *y)
{
    double s = 0.0;
    int64_t i;
    for (i = 0; i < n; ++i) s = s + x[i] * y[i];
    return s;
}

/* dense_lu_solve of the n unit vectors at once: x (n x n) row i holds x[i] of every right-hand side, so each
 * solution gets exactly dense_lu_solve's operations in its order, and the n solves run side by side
 * (independent chains of divisions instead of one after the other) */
KERNEL void dense_lu_solve_unit(int64_t n, const double *m, const double *piv, double *x)
{
    int64_t i, j, k, q;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) x[i * n + j] = (i == j) ? 1.0 : 0.0;
    for (k = 0; k < n; ++k) {
        int64_t p = (int64_t)piv[k];
        if (p != k)
            for (j = 0; j < n; ++j) { double tmp = x[k * n + j]; x[k * n + j] = x[p * n + j]; x[p * n + j] = tmp; }
        for (i = k + 1; i < n; ++i) {
            double f = m[i * n + k];
            for (j = 0; j < n; ++j) x[i * n + j] = x[i * n + j] - f * x[k * n + j];
        }
    }
    for (i = n - 1; i >= 0; --i)
        for (j = 0; j < n; ++j) {
            double s = x[i * n + j];
            for (q = i + 1; q < n; ++q) s = s - m[i * n + q] * x[q * n + j];
            x[i * n + j] = s / m[i * n + i];
        }
}

KERNEL double dense_cond1(int64_t n, const double *a, double *x, double *m, double *piv)
{   /* dense.cond1: one elimination for the n solves of the unit vectors (x: n x n workspace) */
    double na = 0.0, ni = 0.0;
    int64_t i, j;
    for (j = 0; j < n; ++j) {
        double s = 0.0;
        for (i = 0; i < n; ++i) s = s + fabs(a[i * n + j]);
        na = (s > na) ? s : na;   /* Python max(na, s) */
    }
    if (dense_lu(n, a, m, piv)) return INFINITY;
    dense_lu_solve_unit(n, m, piv, x);
    for (j = 0; j < n; ++j) {
        double s = 0.0;
        for (i = 0; i < n; ++i) s = s + fabs(x[i * n + j]);
        ni = (s > ni) ? s : ni;
    }
    return na * ni;
}

/* ---------------------------------------------------------------- hinge transfers (coupling/hinge.py) */
#define HFAIL(unit_, call_, status_, before_) do { res->where = FAILED_HINGE; res->index = (unit_); \
    res->call = (call_); res->status = (status_); res->errors_before = (before_); return 1; } while (0)
#define HFAIL_V(unit_, call_, status_, before_) do { res->where = FAILED_HINGE; res->index = (unit_); \
    res->call = (call_); res->status = (status_); res->errors_before = (before_); return; } while (0)

static int h_get(const cosim_hblock *b, cosim_result *res)
{
    int64_t before = *b->errors;
    int status = GET_BLOCK(b);
    if (status > FMI2_WARNING || *b->errors != before) HFAIL(b->unit, HC_GET_REAL, status, before);
    return 0;
}

static int h_read_w(const cosim_hinge *hg, double *g, cosim_result *res)   /* HingeSet.read_w */
{
    int64_t p, i, n = hg->n;
    for (i = 0; i < n * n; ++i) g[i] = 0.0;
    for (p = 0; p < hg->n_w; ++p) {
        const cosim_hblock *b = &hg->w[p];
        if (h_get(b, res)) return 1;
        for (i = 0; i < b->n; ++i) {
            double v = b->sign[i] * b->buf[i];
            g[b->a[i] * n + b->b[i]] = g[b->a[i] * n + b->b[i]] + v;
        }
    }
    return 0;
}

static int h_read_pv(const cosim_hinge *hg, double *pv, cosim_result *res)  /* HingeSet.read_pv: 4 x n */
{
    int64_t p, i, n = hg->n;
    for (i = 0; i < 4 * n; ++i) pv[i] = 0.0;
    for (p = 0; p < hg->n_pv; ++p) {
        const cosim_hblock *b = &hg->pv[p];
        if (h_get(b, res)) return 1;
        for (i = 0; i < b->n; ++i) pv[b->a[i] * n + b->b[i]] = b->buf[i];
    }
    return 0;
}

static int h_set_forces(const cosim_hinge *hg, cosim_result *res)    /* HingeSet.set_forces */
{
    int64_t p, i;
    for (p = 0; p < hg->n_force; ++p) {
        const cosim_hblock *b = &hg->force[p];
        int64_t before = *b->errors;
        int status;
        for (i = 0; i < b->n; ++i) b->buf[i] = b->sign[i] * (b->b[i] ? hg->lam1[b->a[i]] : hg->lam0[b->a[i]]);
        status = SET_BLOCK(b);
        if (status > FMI2_WARNING || *b->errors != before) HFAIL(b->unit, HC_SET_REAL, status, before);
    }
    return 0;
}

static int do_unit(const cosim_unit *units, int64_t j, double t, double hk, const cosim_multirate *mr,
                   const cosim_rate *rates, int64_t n_hist, int pass_corr, int64_t k, int64_t *jj,
                   const cosim_hinge *hg, cosim_result *res);

/* _HingeForces.set_at: the hinge forces of one unit for the sub-step starting at s, lambda0 + lambda1 s */
static int h_set_forces_at(const cosim_hinge *hg, int64_t unit, double s, cosim_result *res)
{
    int64_t p, i;
    for (p = 0; p < hg->n_force; ++p) {
        const cosim_hblock *b = &hg->force[p];
        int64_t before;
        int status;
        if (b->unit != unit) continue;
        before = *b->errors;
        for (i = 0; i < b->n; ++i) {
            double l0 = hg->lam0[b->a[i]] + hg->lam1[b->a[i]] * s;
            b->buf[i] = b->sign[i] * (b->b[i] ? hg->lam1[b->a[i]] : l0);
        }
        status = SET_BLOCK(b);
        if (status > FMI2_WARNING || *b->errors != before) HFAIL(b->unit, HC_SET_REAL, status, before);
    }
    return 0;
}

/* one unit's step (its sub-steps, and hinge forces where hg is given) through do_unit, with the calls counted
   in calls[3 u] and its time after them in times[u] (Unit.time); the hinge, Jacobi-PC and Gauss-Seidel share it.
   Inlined where it is called: the usual single doStep is then a few instructions around the call (14 a tractor
   step), without the call's eleven arguments; sub-steps go to do_unit */
static inline __attribute__((always_inline)) int counted_step(const cosim_unit *units, int64_t u, double t, double hk,
                        const cosim_multirate *mr, const cosim_rate *rates, int64_t n_hist, int pass_corr, int64_t k,
                        const cosim_hinge *hg, int64_t *calls, double *times, cosim_result *res)
{
    int64_t jj, n = mr ? mr->n_sub[u] : 1;
    if (n == 1) {   /* do_unit's one doStep, inline */
        const cosim_unit *un = &units[u];
        int64_t before = *un->errors;
        int status = step_call(un, t, hk);
        calls[3 * u] += 1;
        if (status > FMI2_WARNING || *un->errors != before) {
            res->step = k; res->sub = 0;
            HFAIL(u, HC_DO_STEP, status, before);
        }
        times[u] = t + hk;
        return 0;
    }
    if (do_unit(units, u, t, hk, mr, rates, n_hist, pass_corr, k, &jj, hg, res)) {
        /* sub-steps before jj were made; jj's doStep only if it is the call that failed */
        calls[3 * u] += jj + (res->where == FAILED_DO_STEP);
        if (res->where == FAILED_DO_STEP) HFAIL(u, HC_DO_STEP, res->status, res->errors_before);
        return 1;
    }
    calls[3 * u] += n;
    {   /* Unit.time after the last sub-step (n > 1 here) */
        double s = (double)(n - 1) * (hk / (double)n);
        times[u] = (t + s) + (hk - s);
    }
    return 0;
}

/* the exchange plan with its values; loops: algebraic loops, iterate to a fixed point (Wiring.exchange) */
typedef struct {
    const cosim_op *ops;
    int64_t n_ops;
    double *values;
    int64_t n_values;
    int64_t loops;
    double *before;          /* n_values: the values before an iteration */
} cosim_plan;

static int exchange_h(const cosim_plan *pl, double t, int64_t k, cosim_result *res, const int64_t *owner,
                      int64_t pos, const double *guess);
#define exchange(pl, t, k, res) exchange_h((pl), (t), (k), (res), NULL, 0, NULL)

/* gcc turns a short copy loop into a library call (memmove, memcpy); NO_LIBCALL keeps the loop where the copy is
   a few doubles */
#if defined(__GNUC__) && !defined(__clang__)
#define NO_LIBCALL __attribute__((optimize("no-tree-loop-distribute-patterns")))
#else
#define NO_LIBCALL
#endif

static NO_LIBCALL void record_hist(const cosim_rate *rates, int64_t n_rates, int64_t n_hist, double *hist_t,
                                   const double *values, double tr, int replace, int64_t *fill)
{   /* RateExtrapolator.record; with fill below n_hist (the start-up steps) into slot *fill: the history grows,
       and the predicted sample of that time there (RateExtrapolator.future, the slots after it) is dropped */
    int64_t j, i, at = n_hist - 1;
    if (!n_rates) return;
    if (fill && *fill < n_hist) {
        at = *fill;
        *fill += 1;
        replace = 1;
    }
    /* the shifts: each sample (a row of m doubles, oldest first) one row down, in place (a few doubles: no memmove) */
    if (!replace)
        for (i = 0; i + 1 < n_hist; ++i) hist_t[i] = hist_t[i + 1];
    hist_t[at] = tr;
    for (j = 0; j < n_rates; ++j) {
        const cosim_rate *r = &rates[j];
        double *hist = r->hist, *last = r->hist + at * r->m;
        if (!replace)
            for (i = 0; i < (n_hist - 1) * r->m; ++i) hist[i] = hist[i + r->m];
        for (i = 0; i < r->m; ++i) {
            double v = r->gain[i] * values[r->slot[i]];
            last[i] = v + r->offset[i];
        }
    }
}
static int apply_rates(const cosim_rate *rates, int64_t n_rates, int64_t n_hist, const double *w, int64_t k,
                       cosim_result *res);
static int hinge_step(const cosim_unit *units, const cosim_plan *pl,
                      const cosim_rate *rates, int64_t n_rates, int64_t n_hist, const double *w,
                      const cosim_hinge *hg, const cosim_multirate *mr, double t, double hk, int64_t k,
                      cosim_result *res);


/* RateExtrapolator.combine of entry r into r->buf: value and rate of each input, sum_q w[.][q] * sample_q in sample
   order (oldest first); inlined with n_hist a constant where apply_entry knows it (unrolled, the same operations) */
static inline __attribute__((always_inline)) void rate_combine(const cosim_rate *r, int64_t n_hist, const double *w)
{
    const double *hist = r->hist;
    double *buf = r->buf;
    int64_t i, q, m = r->m;
    for (i = 0; i < m; ++i) {
        double value = w[0] * hist[i];
        double rate = w[n_hist] * hist[i];
        for (q = 1; q < n_hist; ++q) {
            value = value + w[q] * hist[q * m + i];
            rate = rate + w[n_hist + q] * hist[q * m + i];
        }
        buf[i] = value;
        buf[m + i] = rate;
    }
}

static inline __attribute__((always_inline)) int apply_entry(const cosim_rate *rates, int64_t j, int64_t n_hist,
                                                             const double *w, int64_t k, cosim_result *res)
{   /* RateExtrapolator.apply of entry j, combine() */
    const cosim_rate *r = &rates[j];
    int64_t before;
    int status;
    switch (n_hist) {   /* the orders of the compiled loop (extrapolation 0-3) */
    case 1: rate_combine(r, 1, w); break;
    case 2: rate_combine(r, 2, w); break;
    case 3: rate_combine(r, 3, w); break;
    case 4: rate_combine(r, 4, w); break;
    default: rate_combine(r, n_hist, w); break;
    }
    if (r->direct && *DIRECT(r)->phase == DIRECT(r)->stepping) {   /* no call: nothing can fail or log */
        direct_set(DIRECT(r), r->index, 2 * r->m, r->buf);
        return 0;
    }
    before = *r->errors;
    status = set_reals(r->fmi, r->fn, r->component, r->vr, 2 * r->m, r->buf);
    if (status > FMI2_WARNING || *r->errors != before) {
        res->step = k; res->where = FAILED_APPLY; res->index = j; res->status = status;
        res->errors_before = before;
        return 1;
    }
    return 0;
}

static int apply_rates(const cosim_rate *rates, int64_t n_rates, int64_t n_hist, const double *w, int64_t k,
                       cosim_result *res)   /* RateExtrapolator.apply, combine() */
{
    int64_t j;
    for (j = 0; j < n_rates; ++j)
        if (apply_entry(rates, j, n_hist, w, k, res)) return 1;
    return 0;
}

/* InputSignal.at (cosim.io.inputs): the value at t of a signal of n rows; kk = rows at or before t
   (numpy searchsorted side right); before the first row the first value, held after the last row or when
   not linear or at a row's time, else v0 + (v1 - v0) ((t - t0) / (t1 - t0)) in that order */
static double table_value(int64_t n, const double *times, const double *vals, int64_t linear, double t)
{
    int64_t lo = 0, hi = n, kk;
    while (lo < hi) {
        int64_t mid = lo + (hi - lo) / 2;
        if (times[mid] <= t) lo = mid + 1; else hi = mid;
    }
    kk = lo;
    if (kk == 0) return vals[0];
    if (!linear || kk == n || times[kk - 1] == t) return vals[kk - 1];
    {
        double t0 = times[kk - 1], t1 = times[kk], v0 = vals[kk - 1], v1 = vals[kk];
        double d = v1 - v0, f = (t - t0) / (t1 - t0), g = d * f;
        return v0 + g;
    }
}

/* an exchange op's failed call (res filled; 1) */
static int op_failed(int64_t j, int64_t k, int status, int64_t before, cosim_result *res)
{
    res->step = k; res->where = FAILED_EXCHANGE; res->index = j; res->status = status;
    res->errors_before = before;
    return 1;
}

/* a get of the direct path (direct_get) straight into the slots: the output groups computed where not valid (the
   one call that can fail or log), then each Real into its slot (op->buf, the FMI call's buffer, is not needed) */
static int direct_get_op(const cosim_op *op, int64_t j, double *values, int64_t k, cosim_result *res)
{
    const cosim_direct *d = DIRECT(op);
    const double *r = d->r;
    const int64_t *index = op->index, *slot = op->slot;
    int64_t i, n = op->n;
    if (direct_stale(d, op->need)) {
        int64_t before = *op->errors;
        int status = d->update(d->model, (int)op->need) != 0 ? 3 : 0;   /* fmi2Error, as cs_get_reals answers */
        if (status > FMI2_WARNING || *op->errors != before) return op_failed(j, k, status, before, res);
    }
    for (i = 0; i < n; ++i) values[slot[i]] = r[index[i]];
    return 0;
}

/* a set of the direct path in stepping without delay lines: the set's gain * value + offset, then direct_set's
   store and invalidation, value by value, without the block's buffer (no call, nothing can fail) */
static void direct_set_op(const cosim_op *op, const double *values)
{
    const cosim_direct *d = DIRECT(op);
    const int64_t *index = op->index, *slot = op->slot;
    const double *gain = op->gain, *offset = op->offset;
    int64_t i, n = op->n;
    int changed = 0;
    for (i = 0; i < n; ++i) {
        double v = gain[i] * values[slot[i]];
        changed |= direct_store(d, index[i], v + offset[i]);
    }
    *d->valid &= ~changed;
}

/* Wiring._run_plan(t, hold): with hold, the slots whose unit comes at or after position pos of the
   Gauss-Seidel sequence take guess instead of the unit's output */
static int run_plan_h(const cosim_op *ops, int64_t n_ops, double *values, double t, int64_t k, cosim_result *res,
                      const int64_t *owner, int64_t pos, const double *guess)
{
    int64_t j, i;
    for (j = 0; j < n_ops; ++j) {
        const cosim_op *op = &ops[j];
        int64_t before;
        int status;
        if (op->kind == OP_GET) {
            if (op->direct) {
                if (direct_get_op(op, j, values, k, res)) return 1;
            } else {
                before = *op->errors;
                status = get_reals(op->fmi, op->fn, op->component, op->vr, op->n, op->buf);
                if (status > FMI2_WARNING || *op->errors != before) return op_failed(j, k, status, before, res);
                for (i = 0; i < op->n; ++i) values[op->slot[i]] = op->buf[i];
            }
            if (owner)
                for (i = 0; i < op->n; ++i)
                    if (owner[op->slot[i]] >= pos) values[op->slot[i]] = guess[op->slot[i]];
        } else if (op->kind == OP_TABLE) {
            before = *op->errors;
            for (i = 0; i < op->n; ++i)
                op->buf[i] = table_value(op->rows[i], (const double *)op->tt[i], (const double *)op->tv[i],
                                         op->linear[i], t);
            status = SET_BLOCK(op);
            if (status > FMI2_WARNING || *op->errors != before) return op_failed(j, k, status, before, res);
        } else if (op->direct && !op->n_delayed && *DIRECT(op)->phase == DIRECT(op)->stepping) {
            direct_set_op(op, values);
        } else {
            before = *op->errors;
            for (i = 0; i < op->n; ++i) {
                double v = op->gain[i] * values[op->slot[i]];
                op->buf[i] = v + op->offset[i];
            }
            for (i = 0; i < op->n_delayed; ++i) {
                int64_t q = op->delayed[i];
                double dv, v;
                if (delay_value((cosim_delay *)op->lines[i], t, values[op->slot[q]], &dv)) {
                    res->step = k; res->where = DELAY_FULL; res->index = j; res->status = 0;
                    return 1;
                }
                v = op->gain[q] * dv;
                op->buf[q] = v + op->offset[q];
            }
            status = SET_BLOCK(op);
            if (status > FMI2_WARNING || *op->errors != before) return op_failed(j, k, status, before, res);
        }
    }
    return 0;
}

/* pow(hk, 3.0) (step_matrix's h ** 3), the last step's kept: every step of a fixed-step run has the same hk */
static double hk_cubed(double hk)
{
    static _Thread_local double last_h = NAN, last_cube = NAN;
    if (!(hk == last_h) || !signbit(hk) != !signbit(last_h)) { last_cube = pow(hk, 3.0); last_h = hk; }
    return last_cube;
}

/* HingeCoupling._broyden: the rank-one secant update of jac (m2 x m2) from the correction du and the residual
   change dr, skipped at the rounding floor, when not finite or when cond1 > 1e12; returns 1 if jac was updated
   (workspace: tmp m2, newj, inv and lu m2 x m2, piv m2) */
KERNEL int broyden(int64_t m2, double *jac, const double *du, const double *dr, double *tmp, double *newj,
                   double *inv, double *lu, double *piv)
{
    int64_t i, j;
    double dd;
    int finite = 1;
    if (sqrt(dense_dot(m2, dr, dr)) <= 1e-13) return 0;
    dd = dense_dot(m2, du, du);
    if (sqrt(dd) == 0.0) return 0;
    for (i = 0; i < m2; ++i) tmp[i] = dr[i] - dense_dot(m2, jac + i * m2, du);
    for (i = 0; i < m2; ++i)
        for (j = 0; j < m2; ++j) {
            double o = tmp[i] * du[j];
            newj[i * m2 + j] = jac[i * m2 + j] + o / dd;
            if (!isfinite(newj[i * m2 + j])) finite = 0;
        }
    if (!finite || dense_cond1(m2, newj, inv, lu, piv) > 1e12) return 0;
    for (i = 0; i < m2 * m2; ++i) jac[i] = newj[i];
    return 1;
}

/* one unit over [t, t+hk], in sub-steps if it has them; returns 1 on failure (res filled, *jj the sub-step) */
static int do_unit(const cosim_unit *units, int64_t j, double t, double hk, const cosim_multirate *mr,
                   const cosim_rate *rates, int64_t n_hist, int pass_corr, int64_t k, int64_t *jj,
                   const cosim_hinge *hg, cosim_result *res)
{
    int64_t n = mr ? mr->n_sub[j] : 1, e = mr ? mr->entry[j] : -1, q, i, kk, m, s_;
    const cosim_unit *u = &units[j];
    double d = hk / (double)n;
    double *c = mr ? mr->scratch : NULL;
    *jj = 0;
    if (n == 1) {
        int64_t before = *u->errors;
        int status = step_call(u, t, hk);
        if (status > FMI2_WARNING || *u->errors != before) {
            res->step = k; res->where = FAILED_DO_STEP; res->index = j; res->status = status;
            res->errors_before = before; res->sub = 0;
            return 1;
        }
        return 0;
    }
    if (e >= 0) {   /* ext.polynomial(entry, t, h): c = Cm samples */
        const cosim_rate *r = &rates[e];
        const double *cm = mr->cm + (pass_corr ? mr->nc * mr->nc : 0);
        (void)n_hist;
        for (kk = 0; kk < mr->nc; ++kk)
            for (i = 0; i < r->m; ++i) {
                double acc = cm[kk * mr->nc] * r->hist[i];
                for (q = 1; q < mr->nc; ++q) acc = acc + cm[kk * mr->nc + q] * r->hist[q * r->m + i];
                c[kk * r->m + i] = acc;
            }
    }
    for (s_ = 0; s_ < n; ++s_) {
        double s = (double)s_ * d;
        int64_t before;
        int status;
        *jj = s_;
        if (e >= 0) {
            const cosim_rate *r = &rates[e];
            const double *f = (const double *)mr->f[j] + s_ * mr->nc * mr->nc, *wm = (const double *)mr->wm[j];
            double *cs = c + mr->nc * r->m;
            for (m = 0; m < mr->nc; ++m)        /* shift(c, s) */
                for (i = 0; i < r->m; ++i) {
                    double acc = 0.0;
                    for (kk = m; kk < mr->nc; ++kk) acc = acc + f[m * mr->nc + kk] * c[kk * r->m + i];
                    cs[m * r->m + i] = acc;
                }
            for (i = 0; i < r->m; ++i) {     /* moment_matched(cs, d) */
                double value = wm[0] * cs[i], rate = wm[mr->nc] * cs[i];
                for (kk = 1; kk < mr->nc; ++kk) {
                    value = value + wm[kk] * cs[kk * r->m + i];
                    rate = rate + wm[mr->nc + kk] * cs[kk * r->m + i];
                }
                r->buf[i] = value;
                r->buf[r->m + i] = rate;
            }
            before = *r->errors;
            status = SET_RATES(r);
            if (status > FMI2_WARNING || *r->errors != before) {
                res->step = k; res->where = FAILED_APPLY; res->index = e; res->status = status;
                res->errors_before = before;
                return 1;
            }
        }
        if (hg && s_ > 0 && h_set_forces_at(hg, j, s, res)) { res->step = k; return 1; }
        before = *u->errors;
        status = step_call(u, t + s, s_ < n - 1 ? d : hk - s);
        if (status > FMI2_WARNING || *u->errors != before) {
            res->step = k; res->where = FAILED_DO_STEP; res->index = j; res->status = status;
            res->errors_before = before; res->sub = s_;
            return 1;
        }
    }
    return 0;
}

static int pc_units(const cosim_unit *units, const cosim_pc *pc, int what, double t, double hk,
                    const cosim_multirate *mr, const cosim_rate *rates, cosim_result *res)
{   /* what: 0 save (Unit.save_state), 1 step, 2 restore, 3 step in a corrector pass */
    int64_t j;
    for (j = 0; j < pc->n_su; ++j) {
        const cosim_hunit *c = &pc->su[j];
        void *comp = units[c->unit].component;
        int status;
        if (what == 0) {
            if (*c->slot != NULL && !c->reuse) {
                ((free_state_fn)c->free_state)(comp, c->slot);
                *c->slot = NULL;
            }
            pc->calls[3 * c->unit + 1] += 1;
            status = ((get_state_fn)c->get_state)(comp, c->slot);
            if (status > FMI2_WARNING) HFAIL(c->unit, HC_GET_STATE, status, *units[c->unit].errors);
        } else if (what == 1 || what == 3) {   /* 3: a corrector pass (the t+h sample is the newest) */
            if (counted_step(units, c->unit, t, hk, mr, rates, 0, what == 3, res->step, NULL, pc->calls, pc->times,
                             res))
                return 1;
        } else {
            pc->calls[3 * c->unit + 2] += 1;
            status = ((set_state_fn)c->set_state)(comp, *c->slot);
            if (status > FMI2_WARNING) HFAIL(c->unit, HC_SET_STATE, status, *units[c->unit].errors);
            pc->times[c->unit] = t;
        }
    }
    return 0;
}

/* Jacobi.step with passes: the first pass's rate inputs are already set (weights w) */
static int pc_step(const cosim_unit *units, const cosim_plan *pl,
                   const cosim_rate *rates, int64_t n_rates, int64_t n_hist, const double *w, double *hist_t,
                   const cosim_pc *pc, const cosim_power *pw, const cosim_multirate *mr, double t, double hk,
                   int64_t k, cosim_result *res)
{
    int64_t p;
    (void)w;
    res->step = k;
    if (pc_units(units, pc, 0, t, hk, mr, rates, res)) return 1;
    for (p = 0; p < pc->passes; ++p) {
        if (p > 0) {
            if (apply_rates(rates, n_rates, n_hist, pc->w_corr, k, res)) return 1;
            if (pw && power_inputs_applied(pw, k, res)) return 1;
        }
        if (pc_units(units, pc, p > 0 ? 3 : 1, t, hk, mr, rates, res)) return 1;
        if (exchange(pl, t + hk, k, res)) return 1;
        record_hist(rates, n_rates, n_hist, hist_t, pl->values, t + hk, p > 0, NULL);
        if (pc_units(units, pc, 2, t, hk, mr, rates, res)) return 1;
        if (exchange(pl, t, k, res)) return 1;
    }
    if (apply_rates(rates, n_rates, n_hist, pc->w_corr, k, res)) return 1;
    if (pw && power_inputs_applied(pw, k, res)) return 1;
    return pc_units(units, pc, 3, t, hk, mr, rates, res);
}

static int exchange_h(const cosim_plan *pl, double t, int64_t k, cosim_result *res, const int64_t *owner,
                      int64_t pos, const double *guess)
{   /* Wiring.exchange: once, or until no value moves by more than 1e-12 (1 + |value|), at most 100 times */
    int64_t it, i;
    if (!pl->loops) return run_plan_h(pl->ops, pl->n_ops, pl->values, t, k, res, owner, pos, guess);
    for (it = 1; it <= 100; ++it) {
        int done = 1;
        for (i = 0; i < pl->n_values; ++i) pl->before[i] = pl->values[i];
        if (run_plan_h(pl->ops, pl->n_ops, pl->values, t, k, res, owner, pos, guess)) return 1;
        for (i = 0; i < pl->n_values; ++i)
            if (!(fabs(pl->values[i] - pl->before[i]) <= 1e-12 * (1.0 + fabs(pl->values[i])))) { done = 0; break; }
        if (done) return 0;
    }
    res->step = k; res->where = LOOP_DIVERGED; res->index = 0; res->status = 0;
    return 1;
}
static int gs_step(const cosim_unit *units, const cosim_plan *pl,
                   const cosim_rate *rates, int64_t n_rates, int64_t n_hist, double *hist_t, const cosim_gs *gs,
                   const cosim_power *pw, const cosim_multirate *mr, double t, double hk, int64_t k,
                   cosim_result *res)
{
    double t1 = t + hk;
    int64_t len = *gs->hist_len, n = gs->order < len - 1 ? gs->order : len - 1, a, b, i, p, q;
    int64_t n_values = pl->n_values;
    res->step = k;
    for (i = 0; i < n_values; ++i) gs->guess[i] = 0.0;       /* GaussSeidel._predict: lagrange(ts, vs, t1) */
    for (a = len - n - 1; a < len; ++a) {
        double w = 1.0, xa = gs->hist_t[a];
        for (b = len - n - 1; b < len; ++b)
            if (b != a) w = w * ((t1 - gs->hist_t[b]) / (xa - gs->hist_t[b]));
        for (i = 0; i < n_values; ++i) gs->guess[i] = gs->guess[i] + w * gs->hist_v[a * n_values + i];
    }
    for (p = 0; p < gs->n_seq; ++p) {
        int64_t u = gs->seq[p], e = gs->entry_of[u];
        if (exchange_h(pl, t1, k, res, gs->owner, p, gs->guess)) return 1;
        record_hist(rates, n_rates, n_hist, hist_t, pl->values, t1, p > 0, NULL);
        if (e >= 0 && apply_entry(rates, e, n_hist, gs->w_corr, k, res)) return 1;
        if (pw)
            for (q = 0; q < pw->n; ++q) {
                if (gs->bond_body[q] != u) continue;
                {
                    const cosim_hblock *bl = &pw->inputs[q];
                    int64_t before = *bl->errors;
                    int status = GET_BLOCK(bl);
                    if (status > FMI2_WARNING || *bl->errors != before) {
                        res->step = k; res->where = FAILED_POWER; res->index = q; res->status = status;
                        res->errors_before = before;
                        return 1;
                    }
                    pw->applied[q] = bl->buf[0];
                    pw->rate[q] = (bl->n == 2) ? bl->buf[1] : 0.0;
                }
            }
        if (counted_step(units, u, t, hk, mr, rates, n_hist, 1, k, NULL, gs->calls, gs->times, res)) return 1;
    }
    return 0;
}

static void gs_remember(const cosim_gs *gs, const double *values, int64_t n_values, double t1)
{   /* GaussSeidel._remember (deque of at most 4) */
    int64_t *len = gs->hist_len, i, q;
    while (*len && gs->hist_t[*len - 1] >= t1) *len -= 1;
    if (*len == 4) {
        for (q = 0; q < 3; ++q) {
            gs->hist_t[q] = gs->hist_t[q + 1];
            for (i = 0; i < n_values; ++i) gs->hist_v[q * n_values + i] = gs->hist_v[(q + 1) * n_values + i];
        }
        *len = 3;
    }
    gs->hist_t[*len] = t1;
    for (i = 0; i < n_values; ++i) gs->hist_v[*len * n_values + i] = values[i];
    *len += 1;
}

static void hinge_bonds(const cosim_hinge *hg, double hk)   /* HingeCoupling._bonds */
{
    int64_t n = hg->n, i, d;
    const double *p1 = hg->scratch, *v1 = p1 + 2 * n;   /* the last trial's, as h_solve leaves them */
    double *p0 = hg->pos, *v0 = hg->vel;
    double gmax = 0.0;
    if (hg->window) {   /* a step of the start-up window: the hinge points and the force at its end only */
        for (d = 0; d < n; ++d) hg->lam_end[d] = hg->lam0[d] + hk * hg->lam1[d];
        for (i = 0; i < 2 * n; ++i) { p0[i] = p1[i]; v0[i] = v1[i]; }
        return;
    }
    for (i = 0; i < hg->n_hinges; ++i) {
        double s = 0.0;
        for (d = 0; d < n; ++d) {
            double lam0, lam1, lam_mid, lam_end, vm0, vm1, pw0, pwm, pw1, dw;
            if (hg->hinge_dof[d] != i) continue;
            lam0 = hg->lam0[d]; lam1 = hg->lam1[d];
            lam_mid = lam0 + 0.5 * hk * lam1;
            lam_end = lam0 + hk * lam1;
            vm0 = 1.5 * (p1[d] - p0[d]) / hk - 0.25 * (v0[d] + v1[d]);
            vm1 = 1.5 * (p1[n + d] - p0[n + d]) / hk - 0.25 * (v0[n + d] + v1[n + d]);
            pw0 = lam0 * (v0[d] - v0[n + d]);
            pwm = lam_mid * (vm0 - vm1);
            pw1 = lam_end * (v1[d] - v1[n + d]);
            dw = hk / 6.0 * (pw0 + 4.0 * pwm + pw1);
            s = s + dw;
        }
        hg->work[i] = hg->work[i] + s;
    }
    for (d = 0; d < n; ++d) {
        double g;
        hg->lam_end[d] = hg->lam0[d] + hk * hg->lam1[d];
        g = fabs(p1[d] - p1[n + d]);
        if (d == 0 || g > gmax) gmax = g;
    }
    if (gmax > *hg->max_violation) *hg->max_violation = gmax;
    for (i = 0; i < 2 * n; ++i) { p0[i] = p1[i]; v0[i] = v1[i]; }
}

static int64_t hinge_row(const cosim_hinge *hg, double *row)   /* HingeCoupling.extra_values */
{
    int64_t n = hg->n, i, d, c = 0;
    const double *p = hg->pos, *v = hg->vel, *lam = hg->lam_end;
    for (i = 0; i < hg->n_hinges; ++i) {
        double gp = 0.0, gv = 0.0, pa = 0.0, pb = 0.0;
        for (d = 0; d < n; ++d) {
            if (hg->hinge_dof[d] != i) continue;
            row[c++] = lam[d];
        }
        for (d = 0; d < n; ++d) {
            double a, b;
            if (hg->hinge_dof[d] != i) continue;
            a = p[d] - p[n + d]; b = v[d] - v[n + d];
            gp = gp + a * a; gv = gv + b * b;
            pa = pa + lam[d] * v[d];
            pb = pb + (-lam[d]) * v[n + d];
        }
        row[c++] = sqrt(gp); row[c++] = sqrt(gv); row[c++] = pa; row[c++] = pb; row[c++] = hg->work[i];
    }
    return c;
}

/* the index of the first value that is not finite, or -1: one pass without branches (exponent bits all ones: an
   infinity or a NaN, what isfinite tests), the search only when there is one. The exponent field plus one unit of
   it carries into the sign bit exactly when the field is all ones; the pass is adds, ands and ors that gcc
   vectorizes (a 64-bit compare per value would not be, in the baseline SSE2) */
static int64_t first_non_finite(const double *values, int64_t n)
{
    const uint64_t exponent = 0x7ff0000000000000u, unit = 0x0010000000000000u;
    int64_t i;
    uint64_t bad = 0;
    for (i = 0; i < n; ++i) {
        uint64_t b;
        memcpy(&b, &values[i], sizeof b);
        bad |= (b & exponent) + unit;
    }
    if (!(bad >> 63)) return -1;
    for (i = 0; i < n; ++i)
        if (!isfinite(values[i])) return i;
    return -1;
}

/* the result rows (cosim.run.recording): each step's row [t_next, recorded, power, hinge columns] is formed in a
   tile of ROW_TILE rows (ctx->row, row-major), which goes into the result columns (value i of a row to column
   row_dest[i], row_stride apart) every ROW_TILE steps and when the run stops: one store per column and row, as
   before, but the tile's rows are a few cache lines a step, and each column's line is written ROW_TILE rows at once */
static void store_rows(const cosim_ctx *ctx, double *at, int64_t m, int64_t width)
{
    const int64_t *dest = ctx->row_dest;
    const double *tile = ctx->row;
    int64_t i, r, stride = ctx->row_stride;
    for (i = 0; i < width; ++i) {
        double *col = at + dest[i] * stride;
        for (r = 0; r < m; ++r) col[r] = tile[r * width + i];
    }
}

void cosim_run(const cosim_ctx *ctx, int64_t k0, int64_t k1, cosim_result *res)
{
    const cosim_unit *units = ctx->units;
    const cosim_op *ops = ctx->ops;
    int64_t n_units = ctx->n_units, n_ops = ctx->n_ops, n_values = ctx->n_values, n_rec = ctx->n_rec;
    double *values = ctx->values, *rows = ctx->rows, *hist_t = ctx->hist_t, *before = ctx->before;
    const int64_t *rec = ctx->rec;
    double start = ctx->start, h = ctx->h, stop = ctx->stop;
    int64_t n_total = ctx->n_total, n_rates = ctx->n_rates, n_hist = ctx->n_hist, n_extra = ctx->n_extra;
    int64_t loops = ctx->loops;
    const cosim_rate *rates = ctx->rates;
    const double *w = ctx->w;
    const cosim_hinge *hg = ctx->hg;
    const cosim_power *pw = ctx->pw;
    const cosim_pc *pc = ctx->pc;
    const cosim_multirate *mr = ctx->mr;
    const cosim_gs *gs = ctx->gs;
    int64_t k, j, i, pending = 0;   /* rows in the tile (ctx->row), not yet in the result columns */
    int64_t n_pw = pw ? 2 * pw->n : 0, width = n_rec + 1 + n_pw + n_extra;
    cosim_plan plan = {ops, n_ops, values, n_values, loops, before};
    const cosim_plan *pl = &plan;
    res->call = 0;
    res->sub = 0;
    for (k = k0; k < k1; ++k) {
        double t = start + (double)k * h;
        double hk = (stop - t < h) ? stop - t : h;            /* min(h, stop - t) */
        double t_next = (k + 1 < n_total) ? start + (double)(k + 1) * h : stop;
        /* the start-up steps' own weights over their samples (Python gives them only without sub-steps, passes and
           Gauss-Seidel, which read n_hist samples); a last step shortened by rounding its own (w_last) */
        const double *wk = (k < ctx->n_start) ? ctx->w_start + 2 * n_hist * k
                           : (ctx->w_last && k == n_total - 1) ? ctx->w_last : w;
        int64_t nk = (k < ctx->n_start) ? ctx->count_start[k] : n_hist;
        if (!gs) {
            if (apply_rates(rates, n_rates, nk, wk, k, res)) goto stopped;
            if (pw && power_inputs_applied(pw, k, res)) goto stopped;
        }
        if (gs) {
            if (gs_step(units, pl, rates, n_rates, n_hist, hist_t, gs, pw, mr, t, hk, k,
                        res))
                goto stopped;
        } else if (pc) {
            if (pc_step(units, pl, rates, n_rates, n_hist, w, hist_t, pc, pw, mr, t, hk, k, res))
                goto stopped;
        } else if (hg) {
            if (hg->last_new && k == n_total - 1) *hg->same = 0;   /* HingeCoupling.steps_of(last): none */
            if (hinge_step(units, pl, rates, n_rates, nk, wk, hg, mr, t, hk, k, res)) goto stopped;
        } else {
            for (j = 0; j < n_units; ++j) {
                int64_t jj;
                if (do_unit(units, j, t, hk, mr, rates, n_hist, 0, k, &jj, NULL, res)) goto stopped;
            }
        }
        if (exchange(pl, t + hk, k, res)) goto stopped;
        record_hist(rates, n_rates, n_hist, hist_t, values, t + hk, pc != NULL || gs != NULL, ctx->fill);
        if (gs) gs_remember(gs, values, n_values, t + hk);
        if (hg) hinge_bonds(hg, hk);
        i = first_non_finite(values, n_values);
        if (i >= 0) {
            res->step = k; res->where = NON_FINITE; res->index = i; res->status = 0;
            goto stopped;
        }
        if (rows) {   /* the row into the tile; every ROW_TILE rows the tile into the result columns */
            double *row = ctx->row + pending * width;
            row[0] = t_next;
            for (i = 0; i < n_rec; ++i) row[i + 1] = values[rec[i]];
            if (pw) power_update(pw, values, t_next, row + 1 + n_rec);
            if (hg) hinge_row(hg, row + 1 + n_rec + n_pw);
            if (++pending == ROW_TILE) {
                store_rows(ctx, rows + (k + 1 - ROW_TILE - k0), pending, width);
                pending = 0;
            }
        }
    }
    res->step = k1; res->where = DONE; res->index = 0; res->status = 0;
stopped:   /* the rows of the steps completed (res says where it stopped) */
    if (rows && pending) store_rows(ctx, rows + (k - pending - k0), pending, width);
}

/* Wiring.exchange(t) on its own, outside cosim_run (initialization, the start-up window, the steps the Python
   loop takes): the plan of ctx (ops, values, loops, before) at t, as exchange() runs it at the end of a step.
   Only ctx's plan fields are read. */
void cosim_exchange(const cosim_ctx *ctx, double t, cosim_result *res)
{
    cosim_plan plan = {ctx->ops, ctx->n_ops, ctx->values, ctx->n_values, ctx->loops, ctx->before};
    res->call = 0;
    res->sub = 0;
    if (exchange(&plan, t, 0, res)) return;
    res->step = 0; res->where = DONE; res->index = 0; res->status = 0;
}

/* SignalCoupling.apply on its own, outside cosim_run: the rate inputs of ctx (value and rate by the weights w over
   the n_hist samples of each entry's hist), then the power monitor's applied inputs (pw, if any), as at the start
   of a step; nothing else is read. */
void cosim_apply(const cosim_ctx *ctx, cosim_result *res)
{
    res->call = 0;
    res->sub = 0;
    if (apply_rates(ctx->rates, ctx->n_rates, ctx->n_hist, ctx->w, 0, res)) return;
    if (ctx->pw && power_inputs_applied(ctx->pw, 0, res)) return;
    res->step = 0; res->where = DONE; res->index = 0; res->status = 0;
}

/* HingeCoupling._restore (the joined units' saved states back, when no exchange at t follows: restore_exchange 0),
   HingeSet.set_forces and HingeCoupling._trial on their own, outside cosim_run (the hinge's start-up window, the
   steps the Python loop takes): flags TRIAL_RESTORE and TRIAL_FORCES choose the first two; then every joined unit
   (hg->cu, in order) steps over [t, t + hk] with the forces lam0 + lam1 s (no sub-steps), and the hinge points are
   read into hg->scratch (4 x n: side a / b positions, side a / b velocities). Reads ctx->units and ctx->hg (n, pv,
   force, cu, lam0, lam1, calls, times, scratch); the first failed call stops it (FAILED_HINGE, its HC_* call). */
/* the compiled loop's part of a solve (hinge_step; NULL outside cosim_run): the joined units' sub-steps with their
   rate inputs (mr, rates, n_hist, k), and the exchange at t after a restore (HingeCoupling._restore, restore_exchange) */
typedef struct {
    const cosim_plan *pl;
    const cosim_rate *rates;
    int64_t n_rates, n_hist;
    const double *w;
    const cosim_multirate *mr;
    int64_t k;
} h_loop;

static int h_restore(const cosim_unit *units, const cosim_hinge *hg, double t, cosim_result *res)  /* restore_state */
{
    int64_t j;
    for (j = 0; j < hg->n_cu; ++j) {
        const cosim_hunit *c = &hg->cu[j];
        int64_t before = *units[c->unit].errors;
        int status = ((set_state_fn)c->set_state)(units[c->unit].component, *c->slot);
        hg->calls[3 * c->unit + 2] += 1;
        if (status > FMI2_WARNING || *units[c->unit].errors != before) HFAIL(c->unit, HC_SET_STATE, status, before);
        hg->times[c->unit] = t;
    }
    return 0;
}

/* the restore (TRIAL_RESTORE; with lp and restore_exchange the exchange at t and the rate inputs after it), forces
   (TRIAL_FORCES), doSteps and hinge-point read of one trial into pv (4 x n) */
static int h_flag_trial(const cosim_unit *units, const cosim_hinge *hg, double t, double hk, int64_t flags,
                        double *pv, const h_loop *lp, cosim_result *res)
{
    int64_t j;
    if ((flags & TRIAL_RESTORE) && h_restore(units, hg, t, res)) return 1;
    if ((flags & TRIAL_RESTORE) && lp && hg->restore_exchange) {
        if (exchange(lp->pl, t, lp->k, res)) return 1;
        if (apply_rates(lp->rates, lp->n_rates, lp->n_hist, lp->w, lp->k, res)) return 1;
    }
    if ((flags & TRIAL_FORCES) && h_set_forces(hg, res)) return 1;
    for (j = 0; j < hg->n_cu; ++j)
        if (counted_step(units, hg->cu[j].unit, t, hk, lp ? lp->mr : NULL, lp ? lp->rates : NULL,
                         lp ? lp->n_hist : 0, 0, lp ? lp->k : 0, hg, hg->calls, hg->times, res))
            return 1;
    return h_read_pv(hg, pv, res);
}

void cosim_trial(const cosim_ctx *ctx, double t, double hk, int64_t flags, cosim_result *res)
{
    const cosim_hinge *hg = ctx->hg;
    int64_t j;
    res->call = 0;
    res->sub = 0;
    res->step = 0;
    if (flags & TRIAL_OTHERS) {   /* SignalCoupling.step of the units no hinge joins */
        for (j = 0; j < hg->n_other; ++j)
            if (counted_step(ctx->units, hg->other[j], t, hk, NULL, NULL, 0, 0, 0, hg, hg->calls, hg->times, res))
                return;
    } else if (h_flag_trial(ctx->units, hg, t, hk, flags, hg->scratch, NULL, res)) {
        return;
    }
    res->where = DONE; res->index = 0; res->status = 0;
}

/* HingeCoupling._broyden on its own, outside cosim_run: m2 unknowns, in hg->scratch after the 4 n hinge points the
   Jacobian jac (m2 x m2, updated in place), du and dr (m2 each), then the workspace (3 m2^2 + 2 m2); res->index 1
   if jac was updated, else 0 */
void cosim_broyden(const cosim_ctx *ctx, int64_t m2, cosim_result *res)
{
    double *jac = ctx->hg->scratch + 4 * ctx->hg->n, *du = jac + m2 * m2, *dr = du + m2, *tmp = dr + m2;
    double *newj = tmp + m2, *inv = newj + m2 * m2, *lu = inv + m2 * m2, *piv = lu + m2 * m2;
    res->call = 0; res->sub = 0; res->step = 0; res->status = 0;
    res->index = broyden(m2, jac, du, dr, tmp, newj, inv, lu, piv);
    res->where = DONE;
}

/* np.max(np.abs(x[0:m:stride])) of m / stride values, NaN propagating */
KERNEL double max_abs(int64_t m, int64_t stride, const double *x)
{
    int64_t i;
    double v = fabs(x[0]);
    for (i = stride; i < m; i += stride) {
        double a = fabs(x[i]);
        if (!isnan(v) && (isnan(a) || a > v)) v = a;
    }
    return v;
}

/* a trial after a restore with the forces set (HingeCoupling._trial(again=True)): residual [g; h g'] into r */
KERNEL int h_again(int64_t n, const cosim_unit *units, const cosim_hinge *hg, double t, double hk, double *pv,
                   double *r, const h_loop *lp, cosim_result *res)
{   /* n: hg->n */
    int64_t j;
    if (h_flag_trial(units, hg, t, hk, TRIAL_RESTORE | TRIAL_FORCES, pv, lp, res)) return 1;
    for (j = 0; j < n; ++j) {
        r[j] = pv[j] - pv[n + j];
        r[n + j] = hk * (pv[2 * n + j] - pv[3 * n + j]);
    }
    return 0;
}

/* HingeCoupling._probe: jac (m2 x m2) column by column from one perturbed trial per unknown about r0 */
static int h_probe(const cosim_unit *units, const cosim_hinge *hg, double t, double hk, const double *r0,
                   const double *jac_w, double *jac, double *base, double *rp, double *pv, const h_loop *lp,
                   cosim_result *res)
{
    int64_t n = hg->n, m2 = 2 * n, i, j;
    double fallback;
    for (i = 0; i < n; ++i) { base[i] = hg->lam0[i]; base[n + i] = hg->lam1[i]; }
    fallback = hg->probe_step * (1.0 + max_abs(n, 1, base));
    for (j = 0; j < m2; ++j) {
        double col = max_abs(m2 * m2, m2, jac_w + j);
        double delta = (col > 0.0 && isfinite(col)) ? hg->probe_gap / col : fallback;
        for (i = 0; i < n; ++i) { hg->lam0[i] = base[i]; hg->lam1[i] = base[n + i]; }
        if (j < n) hg->lam0[j] = hg->lam0[j] + delta;
        else hg->lam1[j - n] = hg->lam1[j - n] + delta / hk;
        if (h_again(n, units, hg, t, hk, pv, rp, lp, res)) return 1;
        for (i = 0; i < m2; ++i) jac[i * m2 + j] = (rp[i] - r0[i]) / delta;
    }
    for (i = 0; i < n; ++i) { hg->lam0[i] = base[i]; hg->lam1[i] = base[n + i]; }
    hg->solve_counts[1] += m2;
    return 0;
}

/* HingeCoupling._solve, every dof a constraint one (c = 0..n-1), W declared: see cosim_solve in the header; the one
   corrector of cosim_solve and of the compiled loop's hinge_step (lp given, SOLVE_RETRY); n: hg->n (h_solve) */
KERNEL int h_solve_n(int64_t n, const cosim_unit *units, const cosim_hinge *hg, double t, double hk, int64_t flags,
                     const h_loop *lp, cosim_result *res)
{
    int64_t m2 = 2 * n, i, j, corrections = 0, budget = hg->iterations, have_du = 0;
    int fresh = (flags & SOLVE_FRESH) != 0, probe = fresh && hg->jacobian == 0, perturbed, refreshed;
    double rmax_old = NAN;
    double *pv = hg->scratch, *r = pv + 4 * n, *g_start = r + m2, *g_end = g_start + n * n, *jac = g_end + n * n;
    double *jac_w = jac + m2 * m2, *lu = jac_w + m2 * m2, *newj = lu + m2 * m2, *inv = newj + m2 * m2;
    double *r_old = inv + m2 * m2, *du = r_old + m2, *rhs = du + m2, *dr = rhs + m2, *tmp = dr + m2;
    double *piv = tmp + m2, *base = piv + m2, *rp = base + m2;   /* within SOLVE_SCRATCH(n) */
    hg->solve_counts[0] = hg->solve_counts[1] = hg->solve_counts[2] = 0;
    if (h_read_w(hg, g_start, res)) return 1;
    if (h_set_forces(hg, res)) return 1;
    if (flags & SOLVE_SAVE) {
        for (j = 0; j < hg->n_cu; ++j) {  /* Unit.save_state */
            const cosim_hunit *c = &hg->cu[j];
            void *comp = units[c->unit].component;
            int64_t before = *units[c->unit].errors;
            int status;
            if (*c->slot != NULL && !c->reuse) {
                ((free_state_fn)c->free_state)(comp, c->slot);
                *c->slot = NULL;
            }
            hg->calls[3 * c->unit + 1] += 1;
            status = ((get_state_fn)c->get_state)(comp, c->slot);
            if (status > FMI2_WARNING || *units[c->unit].errors != before) HFAIL(c->unit, HC_GET_STATE, status, before);
        }
    }
    if (h_flag_trial(units, hg, t, hk, 0, pv, lp, res)) return 1;
    for (j = 0; j < n; ++j) {
        r[j] = pv[j] - pv[n + j];
        r[n + j] = hk * (pv[2 * n + j] - pv[3 * n + j]);
    }
    if (h_read_w(hg, g_end, res)) return 1;
    {   /* jac_w = step_matrix(0.5 (G_start + G_end), h) * scale[:, None] / scale[None, :], scale = [1 (n); h (n)]:
           its products and quotients by 1.0 are exact (x * 1.0 = x / 1.0 = x), so only those by h are made */
        const double h2 = hk * hk / 2.0, h3 = hk_cubed(hk) / 6.0;
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                double gm = 0.5 * (g_start[i * n + j] + g_end[i * n + j]);
                jac_w[i * m2 + j] = gm * h2;
                jac_w[i * m2 + n + j] = (gm * h3) / hk;
                jac_w[(n + i) * m2 + j] = (gm * hk) * hk;
                jac_w[(n + i) * m2 + n + j] = ((gm * h2) * hk) / hk;
            }
    }
    if (probe) {
        if (h_probe(units, hg, t, hk, r, jac_w, jac, base, rp, pv, lp, res)) return 1;
    } else {
        for (i = 0; i < m2 * m2; ++i) jac[i] = (hg->jacobian != 2 && !fresh) ? jac_w[i] + hg->learned[i] : jac_w[i];
    }
    perturbed = refreshed = probe;
    for (;;) {
        double rmax;
        int done;
        if (have_du && hg->jacobian != 2) {
            for (i = 0; i < m2; ++i) dr[i] = r[i] - r_old[i];
            broyden(m2, jac, du, dr, tmp, newj, inv, lu, piv);
        }
        rmax = max_abs(m2, 1, r);
        /* the corrector stopped contracting (or ran out above tol) with a Jacobian learned elsewhere: probe again */
        if (hg->has_tol && !refreshed && !(rmax <= hg->tol)
            && ((hg->jacobian == 0 && have_du && rmax > hg->stall_ratio * rmax_old) || corrections >= budget)) {
            if (flags & SOLVE_RETRY) {   /* hand the step to Python (its re-probe or on_residual), the units at t */
                if (h_restore(units, hg, t, res)) return 1;
                res->where = HINGE_RETRY; res->index = 0; res->status = 0;
                return 1;
            }
        }
        if (hg->has_tol && hg->jacobian == 0 && !refreshed && !(rmax <= hg->tol)
            && ((have_du && rmax > hg->stall_ratio * rmax_old) || corrections >= budget)) {
            if (h_probe(units, hg, t, hk, r, jac_w, jac, base, rp, pv, lp, res)) return 1;
            hg->solve_counts[2] += 1;
            refreshed = perturbed = 1;
            have_du = 0;
            budget = corrections + hg->iterations;
        }
        done = hg->has_tol && rmax <= hg->tol && !perturbed;
        if (done || (corrections >= 1 && (!hg->has_tol || corrections >= budget))) {
            /* above tol after a Jacobian measured in this solve (a fresh one: the hand-back above is for a learned
               one): HingeCoupling._unconverged's refinement or on_residual, in Python */
            if ((flags & SOLVE_RETRY) && hg->has_tol && !(rmax <= hg->tol)) {
                if (h_restore(units, hg, t, res)) return 1;
                res->where = HINGE_RETRY; res->index = 0; res->status = 0;
                return 1;
            }
            break;
        }
        for (i = 0; i < m2; ++i) rhs[i] = -r[i];
        if (dense_solve(m2, jac, rhs, du, lu, piv)) HFAIL(0, HC_SINGULAR, 0, 0);
        have_du = 1;
        for (i = 0; i < m2; ++i) r_old[i] = r[i];
        rmax_old = rmax;
        for (i = 0; i < n; ++i) {
            hg->lam0[i] = hg->lam0[i] + du[i];
            hg->lam1[i] = hg->lam1[i] + du[n + i] / hk;
        }
        corrections += 1;
        perturbed = 0;
        if (h_again(n, units, hg, t, hk, pv, r, lp, res)) return 1;
    }
    for (i = 0; i < m2 * m2; ++i) hg->learned[i] = jac[i] - jac_w[i];   /* jacobian "w": jac_w - jac_w */
    hg->solve_counts[0] = corrections;
    return 0;
}

/* h_solve_n with the size a constant for one hinge of two dofs (the kingpin: x, z; m2 = 4), else the run-time one */
static int h_solve(const cosim_unit *units, const cosim_hinge *hg, double t, double hk, int64_t flags,
                   const h_loop *lp, cosim_result *res)
{
    if (hg->n == 2) return h_solve_n(2, units, hg, t, hk, flags, lp, res);
    return h_solve_n(hg->n, units, hg, t, hk, flags, lp, res);
}

void cosim_solve(const cosim_ctx *ctx, double t, double hk, int64_t flags, cosim_result *res)
{
    res->call = 0; res->sub = 0; res->step = 0;
    if (h_solve(ctx->units, ctx->hg, t, hk, flags, NULL, res)) return;
    res->where = DONE; res->index = 0; res->status = 0;
}

/* a window run's rollback (SignalCoupling._back_to and the memo): every unit's state set from its slot, the exchange
   at t0 and the history's sample there (the slots after it kept: the predicted samples of the next run), the
   method's state arrays put back */
static int window_back(const cosim_ctx *ctx, const cosim_window *win, double t0, cosim_result *res)
{
    const cosim_hinge *hg = ctx->hg;
    const cosim_unit *units = ctx->units;
    cosim_plan plan = {ctx->ops, ctx->n_ops, ctx->values, ctx->n_values, ctx->loops, ctx->before};
    int64_t j, off = 0;
    for (j = 0; j < win->n_su; ++j) {   /* Unit.set_state(state, t0) */
        const cosim_hunit *c = &win->su[j];
        int64_t before = *units[c->unit].errors;
        int status = ((set_state_fn)c->set_state)(units[c->unit].component, *c->slot);
        hg->calls[3 * c->unit + 2] += 1;
        if (status > FMI2_WARNING || *units[c->unit].errors != before) HFAIL(c->unit, HC_SET_STATE, status, before);
        hg->times[c->unit] = t0;   /* after the call, as Unit.set_state: a unit that failed keeps its time */
    }
    if (exchange(&plan, t0, 0, res)) return 1;
    *ctx->fill = 0;   /* RateExtrapolator.record(t0): the newer samples replaced by the one at t0 */
    record_hist(ctx->rates, ctx->n_rates, ctx->n_hist, ctx->hist_t, ctx->values, t0, 1, ctx->fill);
    for (j = 0; j < win->n_keep; ++j) {
        memcpy(win->keep[j], win->keep_buf + off, (size_t)win->keep_bytes[j]);
        off += win->keep_bytes[j];
    }
    return 0;
}

void cosim_run_window(const cosim_ctx *ctx, const cosim_window *win, cosim_result *res)
{
    cosim_ctx c = *ctx;   /* the runs after the first take their own start-up weights */
    int64_t r, j, off = 0;
    *win->runs_done = 0;
    for (j = 0; j < win->n_keep; ++j) {
        memcpy(win->keep_buf + off, win->keep[j], (size_t)win->keep_bytes[j]);
        off += win->keep_bytes[j];
    }
    for (r = 0; r < win->runs; ++r) {
        if (r > 0) { c.w_start = win->w_next; c.count_start = win->count_next; c.n_start = win->p; }
        cosim_run(&c, 0, win->p, res);
        if (res->where != DONE) return;   /* as a run of its own: the Python loop takes it from where it stopped */
        if (window_back(&c, win, ctx->start, res)) return;
        *win->runs_done = r + 1;
    }
    res->step = 0; res->where = DONE; res->index = 0; res->status = 0;
}

/* HingeCoupling._pass (final pass, every hinge a constraint) up to the exchange at t+h: the predictor from the last
   three steps' coefficients once three steps of the batch's size are known (*hg->same), else the last step's end
   force (lambda1 kept), h_solve (states saved; the Jacobian measured when *hg->fresh, else the learned correction; a
   step needing a re-probe or on_residual handed back to Python: HINGE_RETRY, lambda1 as before the step), then,
   but in the start-up window (hg->window), HingeCoupling._account and the coefficients; the other units' steps */
static int hinge_step(const cosim_unit *units, const cosim_plan *pl,
                      const cosim_rate *rates, int64_t n_rates, int64_t n_hist, const double *w,
                      const cosim_hinge *hg, const cosim_multirate *mr, double t, double hk, int64_t k,
                      cosim_result *res)
{
    int64_t n = hg->n, i, j, linear = *hg->same < 3;
    const double *c0 = hg->coeffs, *c1 = hg->coeffs + 2 * n, *c2 = hg->coeffs + 4 * n, *r = hg->scratch + 4 * n;
    const h_loop lp = {pl, rates, n_rates, n_hist, w, mr, k};
    res->step = k;
    if (linear) {   /* fewer than three equal steps: continue the last step's linear force (lambda1 kept) */
        for (i = 0; i < n; ++i) { hg->lam0[i] = hg->lam_end[i]; hg->lam1_kept[i] = hg->lam1[i]; }
    } else {
        for (i = 0; i < n; ++i) {   /* predictor: quadratic in the step index */
            hg->lam0[i] = 3.0 * c2[i] - 3.0 * c1[i] + c0[i];
            hg->lam1[i] = 3.0 * c2[n + i] - 3.0 * c1[n + i] + c0[n + i];
        }
    }
    if (h_solve(units, hg, t, hk, SOLVE_SAVE | SOLVE_RETRY | (*hg->fresh ? SOLVE_FRESH : 0), &lp, res)) {
        if (res->where == HINGE_RETRY && linear)   /* Python retakes the step from the lambda1 it had before */
            for (i = 0; i < n; ++i) hg->lam1[i] = hg->lam1_kept[i];
        return 1;
    }
    *hg->fresh = 0;
    *hg->corrections += hg->solve_counts[0];
    *hg->probes += hg->solve_counts[1];
    if (!hg->window) {
        for (i = 0; i < hg->n_hinges; ++i) {  /* HingeCoupling._account: largest |r| per hinge */
            double v = 0.0, a;
            int first = 1;
            for (j = 0; j < n; ++j) {
                if (hg->hinge_dof[j] != i) continue;
                if (first) { v = fabs(r[j]); first = 0; }
                a = fabs(r[j]);
                if (!isnan(v) && (isnan(a) || a > v)) v = a;   /* np.max, NaN propagating */
                a = fabs(r[n + j]);
                if (!isnan(v) && (isnan(a) || a > v)) v = a;
            }
            if (!(v <= hg->max_residual[i])) hg->max_residual[i] = v;
        }
        if (*hg->n_coeffs == 3)
            for (i = 0; i < 4 * n; ++i) hg->coeffs[i] = hg->coeffs[2 * n + i];  /* _coeffs.append; del _coeffs[:-3] */
        else
            ++*hg->n_coeffs;
        if (*hg->same < 3) ++*hg->same;   /* a step of the batch's size appended */
        {
            double *row = hg->coeffs + 2 * n * (*hg->n_coeffs - 1);
            for (i = 0; i < n; ++i) { row[i] = hg->lam0[i]; row[n + i] = hg->lam1[i]; }
        }
    }
    for (j = 0; j < hg->n_other; ++j)
        if (counted_step(units, hg->other[j], t, hk, mr, rates, n_hist, 0, k, hg, hg->calls, hg->times, res))
            return 1;
    return 0;   /* the last trial's hinge points stay in hg->scratch for hinge_bonds */
}
