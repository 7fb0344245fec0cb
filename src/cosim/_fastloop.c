/* _fastloop.c - compiled inner loop of cosim's Jacobi master (see cosim/fastloop.py).
 *
 * cosim_run performs macro steps k0 <= k < k1 of a fixed-step run exactly as the Python code does
 * (Execution._run_fixed, Jacobi._advance, SignalCoupling, RateExtrapolator, Wiring._run_plan): the rate
 * inputs of the step (value and rate = sum_i w[.][i] * sample_i over the history, oldest first; one
 * fmi2SetReal per unit), every unit's fmi2DoStep over [t, t+h], then the exchange plan at t+h
 * (fmi2GetReal into slots, gain * value + offset, fmi2SetReal), the history sample at t+h (gain * value +
 * offset of every rate input; the oldest sample dropped), the check that every exchanged value is finite,
 * then one row [t_next, recorded values...] per step. The weights w are those of the fixed-step grid once
 * the history is full (the same for every step; the start-up steps run in Python).
 * All arithmetic is the same IEEE double arithmetic as the Python path; build with -ffp-contract=off so
 * that no fused multiply-add changes a rounding.
 *
 * It stops at the first FMI call returning more than fmi2Warning, or during which the FMU logged an
 * error (pythonfmu reports some failures only that way), or at a non-finite value, and reports where, so the Python side raises the same typed errors (unit, time, call) as the pure-Python loop.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

typedef int (*do_step_fn)(void *, double, double, int);
typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);

typedef struct {
    void *do_step;
    void *component;
    const int64_t *errors;   /* the unit's count of error messages logged (kept by its logger callback) */
} cosim_unit;

enum { OP_GET = 0, OP_SET = 1 };

typedef struct {
    int64_t kind;            /* OP_GET or OP_SET */
    void *fn;                /* fmi2GetReal or fmi2SetReal of the unit */
    void *component;
    const unsigned int *vr;  /* n value references */
    int64_t n;
    const int64_t *slot;     /* get: destination slots; set: source slots */
    const double *gain;      /* set only */
    const double *offset;    /* set only */
    double *buf;             /* the block's value buffer (n doubles) */
    const int64_t *errors;   /* the unit's logged-error count */
} cosim_op;

/* the rate inputs of one unit (RateInput of the exchange plan) and their history */
typedef struct {
    void *fn;                /* fmi2SetReal of the unit */
    void *component;
    const unsigned int *vr;  /* 2 m value references: m inputs, then their m rates */
    int64_t m;
    double *buf;             /* the block's value buffer (2 m doubles) */
    const int64_t *errors;
    const int64_t *slot;     /* m source slots */
    const double *gain;
    const double *offset;
    double *hist;            /* n_hist samples of m values, oldest first */
} cosim_rate;

enum { DONE = 0, FAILED_DO_STEP = 1, FAILED_EXCHANGE = 2, NON_FINITE = 3, FAILED_APPLY = 4 };

typedef struct {
    int64_t step;   /* step index reached: k1 when DONE, else the step that stopped */
    int64_t where;  /* DONE, FAILED_DO_STEP, FAILED_EXCHANGE, NON_FINITE */
    int64_t index;  /* unit index (doStep) or op index (exchange) */
    int64_t status; /* FMI status of the failed call */
    int64_t errors_before; /* the unit's logged-error count before the failed call */
} cosim_result;

#define FMI2_WARNING 1

int cosim_fastloop_version(void) { return 3; }

void cosim_run(const cosim_unit *units, int64_t n_units, const cosim_op *ops, int64_t n_ops,
               double *values, int64_t n_values, const int64_t *rec, int64_t n_rec,
               double start, double h, double stop, int64_t n_total, int64_t k0, int64_t k1,
               double *rows, cosim_result *res,
               const cosim_rate *rates, int64_t n_rates, int64_t n_hist, const double *w, double *hist_t)
{
    int64_t k, j, i, q;
    for (k = k0; k < k1; ++k) {
        double t = start + (double)k * h;
        double hk = (stop - t < h) ? stop - t : h;            /* min(h, stop - t) */
        double t_next = (k + 1 < n_total) ? start + (double)(k + 1) * h : stop;
        for (j = 0; j < n_rates; ++j) {                       /* RateExtrapolator.apply, combine() */
            const cosim_rate *r = &rates[j];
            int64_t before = *r->errors;
            int status;
            for (i = 0; i < r->m; ++i) {
                double value = w[0] * r->hist[i];
                double rate = w[n_hist] * r->hist[i];
                for (q = 1; q < n_hist; ++q) {
                    value = value + w[q] * r->hist[q * r->m + i];
                    rate = rate + w[n_hist + q] * r->hist[q * r->m + i];
                }
                r->buf[i] = value;
                r->buf[r->m + i] = rate;
            }
            status = ((set_real_fn)r->fn)(r->component, r->vr, (size_t)(2 * r->m), r->buf);
            if (status > FMI2_WARNING || *r->errors != before) {
                res->step = k; res->where = FAILED_APPLY; res->index = j; res->status = status;
                res->errors_before = before;
                return;
            }
        }
        for (j = 0; j < n_units; ++j) {
            int64_t before = *units[j].errors;
            int status = ((do_step_fn)units[j].do_step)(units[j].component, t, hk, 1);
            if (status > FMI2_WARNING || *units[j].errors != before) {
                res->step = k; res->where = FAILED_DO_STEP; res->index = j; res->status = status;
                res->errors_before = before;
                return;
            }
        }
        for (j = 0; j < n_ops; ++j) {
            const cosim_op *op = &ops[j];
            int64_t before = *op->errors;
            int status;
            if (op->kind == OP_GET) {
                status = ((get_real_fn)op->fn)(op->component, op->vr, (size_t)op->n, op->buf);
                if (status > FMI2_WARNING || *op->errors != before) {
                    res->step = k; res->where = FAILED_EXCHANGE; res->index = j; res->status = status;
                    res->errors_before = before;
                    return;
                }
                for (i = 0; i < op->n; ++i) values[op->slot[i]] = op->buf[i];
            } else {
                for (i = 0; i < op->n; ++i) {
                    double v = op->gain[i] * values[op->slot[i]];
                    op->buf[i] = v + op->offset[i];
                }
                status = ((set_real_fn)op->fn)(op->component, op->vr, (size_t)op->n, op->buf);
                if (status > FMI2_WARNING || *op->errors != before) {
                    res->step = k; res->where = FAILED_EXCHANGE; res->index = j; res->status = status;
                    res->errors_before = before;
                    return;
                }
            }
        }
        if (n_rates) {                                       /* RateExtrapolator.record(t + hk) */
            for (q = 0; q + 1 < n_hist; ++q) hist_t[q] = hist_t[q + 1];
            hist_t[n_hist - 1] = t + hk;
            for (j = 0; j < n_rates; ++j) {
                const cosim_rate *r = &rates[j];
                for (q = 0; q + 1 < n_hist; ++q)
                    for (i = 0; i < r->m; ++i) r->hist[q * r->m + i] = r->hist[(q + 1) * r->m + i];
                for (i = 0; i < r->m; ++i) {
                    double v = r->gain[i] * values[r->slot[i]];
                    r->hist[(n_hist - 1) * r->m + i] = v + r->offset[i];
                }
            }
        }
        for (i = 0; i < n_values; ++i) {
            if (!isfinite(values[i])) {
                res->step = k; res->where = NON_FINITE; res->index = i; res->status = 0;
                return;
            }
        }
        if (rows) {
            double *row = rows + (k - k0) * (n_rec + 1);
            row[0] = t_next;
            for (i = 0; i < n_rec; ++i) row[i + 1] = values[rec[i]];
        }
    }
    res->step = k1; res->where = DONE; res->index = 0; res->status = 0;
}
