/* cosim native FMU template: the FMI 2.0 Co-Simulation functions, written once over one model struct.
 *
 * Included at the end of each generated unit (model.c), which first defines the unit's tables of
 * variables (CS_NR reals, CS_NS strings, CS_NX states, CS_NT tables), its equations as the functions
 * cs_outputs (by output group: codegen.output_groups) / cs_derivs / cs_derivs0 (at x = 0) over the hoisted terms
 * (cs_hoist_values), and cs_integrator_of (which integrator a
 * parameter set uses). Everything here mirrors the Python runtime (models/cosim_units/form.py) operation for
 * operation: the exact propagator, RK4, the stage inputs u + u_rate * s and the parameter checks.
 *
 * Robustness: every function checks its instance, its arguments and the call order, logs what is
 * wrong and returns fmi2Error; nothing here aborts or reads out of bounds. The state is the head of the
 * struct (tables are owned by the instance and shared by its saved states); its free strings are kept
 * zero after their terminator, so a copy moves only their used bytes (cs_copy_state).
 * The FMI 2.0 functions follow the marker "FMI 2.0 API"; everything before it is shared with the FMI 3.0
 * build, which replaces them by template3.c.
 */
#ifndef CS_FMI3 /* the FMI 3.0 build (template3.c) defines these types under the same names first */
#include "fmi2Functions.h"
#endif

#define CS_MAXN (CS_NX > 0 ? CS_NX : 1)
#define CS_MAXR (CS_NR > 0 ? CS_NR : 1)
#define CS_MAXS (CS_NS > 0 ? CS_NS : 1)
#define CS_MAXT (CS_NT > 0 ? CS_NT : 1)
#define CS_MAXH (CS_NH > 0 ? CS_NH : 1)
#define CS_MAXG (CS_NG > 0 ? CS_NG : 1)
#define CS_MAXHP (CS_NHP > 0 ? CS_NHP : 1)
#define CS_STRLEN 2048
#define CS_MAGIC 0x43534d31u /* "CSM1" */
#define CS_NPROP 8

enum { CS_INSTANTIATED = 0, CS_INIT_MODE = 1, CS_STEPPING = 2, CS_TERMINATED = 3 };

typedef struct {
    unsigned magic;
    double r[CS_MAXR];            /* every Real variable by value reference */
    double x[CS_MAXN];            /* states */
    int choice[CS_MAXS];          /* choice index of choice strings */
    char str[CS_MAXS][CS_STRLEN]; /* free strings, all zero after the terminator (cs_put_string) */
    double a[CS_MAXN][CS_MAXN];   /* linear matrix (exact integrator) */
    double time;
    int phase, failed, have_a;
    int valid;                    /* bit mask of the output groups computed for the current values */
    /* not part of a saved state */
    int tables_built; /* tables built from the current parameters */
    cs_table tables[CS_MAXT];
    /* the hoisted terms (cs_hoist): the values of the nodes that read only numbers, choices and fixed
       parameters (and, for cs_derivs0, the states at zero), with the parameters and choices they came from */
    int hoisted;
    unsigned long long hoist_serial; /* this library's count of cs_hoist calls at the last one (a saved state:
                                        that of the instance saved, in stepping; 0 unknown) */
    double hv[CS_MAXH];
    int hg[CS_MAXG];              /* per guard of the generated blocks: 1 when its static conditions hold */
    double hp[CS_MAXHP];
    int hc[CS_MAXS];
    /* propagators of the last CS_NPROP step sizes (a function of A and h only, like the Python
       runtime's cache: several sizes alternate when a master's step times are not exact multiples) */
    int nprop, next_prop;
    double prop_h[CS_NPROP];
    /* transposed (phi_t[k][j][i] = Phi[i][j]): cs_exact's products run down contiguous columns, two at a time
       (aligned: whatever the fields before, 16 bytes as calloc's blocks, so each pair is one aligned load) */
    double phi_t[CS_NPROP][CS_MAXN][CS_MAXN] __attribute__((aligned(16))), psi1_t[CS_NPROP][CS_MAXN][CS_MAXN], psi2_t[CS_NPROP][CS_MAXN][CS_MAXN];
    int logging;
    fmi2CallbackFunctions cb;
    char name[256];
    char resources[4096];
} Model;

/* libc's memcpy for blocks of about 1 kB (the state, the Reals): a call through this pointer, which gcc cannot
 * expand inline (it expands a copy of a known size that long as `rep movsq`, twice as slow as libc's on this
 * machine's AMD EPYC: 94 -> 48 ns per TsTractor state copy); the short copies stay inline */
static void *(*volatile const cs_memcpy)(void *, const void *, size_t) = memcpy;


/* ==== GENERATED FUNCTIONS ==== */

/* ------------------------------------------------------------------ logging */
static void cs_log(Model *M, fmi2Status status, const char *fmt, ...) {
    char msg[2048];
    const char *cat = status == fmi2Error || status == fmi2Fatal ? "logStatusError"
                      : status == fmi2Warning ? "logStatusWarning" : "logAll";
    va_list ap;
    if (!M || !M->cb.logger) return;
    if (status < fmi2Warning && !M->logging) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    M->cb.logger(M->cb.componentEnvironment, M->name, status, cat, "%s", msg);
}

#define CS_CHECK(M, cond, ...) do { if (!(cond)) { cs_log(M, fmi2Error, __VA_ARGS__); return fmi2Error; } } while (0)

/* ------------------------------------------------------------------ values */
static void cs_initial_states(const Model *M, double *x, int init_mode) {
    int k;
    for (k = 0; k < CS_NX; k++) {
        if (init_mode && cs_state_has_init_mode[k]) x[k] = cs_state_init_mode[k];
        else if (cs_state_start_vr[k] >= 0) x[k] = M->r[cs_state_start_vr[k]];
        else x[k] = cs_state_start[k];
    }
    (void)M;
}

/* The message for a parameter outside its declared range (same rules as form.parameter_problem). */
static int cs_check_parameters(Model *M) {
    int i;
    for (i = 0; i < CS_NR; i++) {
        double v = M->r[i];
        const char *u = cs_real_unit[i];
        const char *sp = (u[0] && strcmp(u, "1") != 0) ? " " : "";
        if (cs_real_kind[i] != 0) continue;
        if (!isfinite(v)) { cs_log(M, fmi2Error, "%s must be finite, got %g", cs_real_names[i], v); return 1; }
        if (cs_real_positive[i] && !(v > 0.0)) {
            cs_log(M, fmi2Error, "%s must be > 0%s%s, got %.17g", cs_real_names[i], sp, sp[0] ? u : "", v);
            return 1;
        }
        if (cs_real_has_min[i] && v < cs_real_min[i]) {
            cs_log(M, fmi2Error, "%s must be >= %.17g%s%s, got %.17g", cs_real_names[i], cs_real_min[i], sp,
                   sp[0] ? u : "", v);
            return 1;
        }
        if (cs_real_has_max[i] && v > cs_real_max[i]) {
            cs_log(M, fmi2Error, "%s must be <= %.17g%s%s, got %.17g", cs_real_names[i], cs_real_max[i], sp,
                   sp[0] ? u : "", v);
            return 1;
        }
    }
    return 0;
}

static fmi2Status cs_build_tables(Model *M);

/* The hoisted terms from the current fixed parameters and choices (generated cs_hoist_values: each term by the
 * operations of the calls that read it, so the calls give the bits of computing it in place). Computed before
 * every evaluation in initialization, at its exit, and after a state whose fixed parameters or choices differ
 * from those of the last computation (cs_hoist_check); the fixed parameters change nowhere else. */
static unsigned long long cs_hoist_count; /* cs_hoist calls in this process (atomic) */

static void cs_hoist(Model *M) {
    int k;
    cs_hoist_values(M);
    M->hoist_serial = __sync_add_and_fetch(&cs_hoist_count, 1);
    for (k = 0; k < CS_NHP; k++) M->hp[k] = M->r[cs_hoist_p[k]];
    for (k = 0; k < CS_NS; k++) M->hc[k] = M->choice[k];
    M->hoisted = 1;
}

static void cs_hoist_check(Model *M, const Model *state) {
    int k;
    if (M->phase < CS_STEPPING) return;  /* computed before each evaluation and at the exit */
    /* a state saved by this instance (or one sharing its computation) since its last cs_hoist: the same fixed
       parameters and choices (in stepping they change only through a state set, which computes anew) */
    if (M->hoisted && state->hoist_serial == M->hoist_serial && M->hoist_serial != 0) return;
    if (M->hoisted) {
        for (k = 0; k < CS_NHP; k++)
            if (memcmp(&M->hp[k], &M->r[cs_hoist_p[k]], sizeof(double)) != 0) break;
        if (k == CS_NHP) {
            for (k = 0; k < CS_NS; k++)
                if (M->hc[k] != M->choice[k]) break;
            if (k == CS_NS) return;
        }
    }
    cs_hoist(M);
}

#define CS_ALL_GROUPS ((1 << CS_NGROUP) - 1)

/* Compute the output groups of mask need that are not valid (in initialization every group, after the
 * parameter checks and the tables, from the initial states). */
static fmi2Status cs_update_outputs(Model *M, int need) {
    double xi[CS_MAXN];
    int k, todo;
    if (M->phase < CS_STEPPING) need = CS_ALL_GROUPS;
    todo = need & ~M->valid;
    if (!todo) return fmi2OK;
    if (M->phase < CS_STEPPING) {
        if (cs_check_parameters(M)) return fmi2Error;
        if (CS_NT > 0 && cs_build_tables(M) != fmi2OK) return fmi2Error;
        cs_hoist(M);
        cs_initial_states(M, xi, 1);
    } else {
        memcpy(xi, M->x, sizeof xi);
    }
    if (todo & 1)
        for (k = 0; k < CS_NX; k++)
            if (cs_state_out_vr[k] >= 0) M->r[cs_state_out_vr[k]] = xi[k];
    cs_outputs(M, M->r, xi, M->time, todo);
    M->valid |= todo;
    return fmi2OK;
}

/* Reals with the inputs at stage time s: u + u_rate * s (form.FormUnit._stage_reals). rs holds a copy of M->r
 * (made once per step); only the CS_NRATE inputs with a rate (cs_rated[k], its rate cs_rate_of[k]) change. */
static void cs_stage(const Model *M, double s, double *rs) {
    int k;
    for (k = 0; k < CS_NRATE; k++) rs[cs_rated[k]] = M->r[cs_rated[k]] + M->r[cs_rate_of[k]] * s;
    (void)M; (void)s; (void)rs;
}

/* ------------------------------------------------------------------ integrators */
#if CS_NX > 0
#define CS_NBIG (3 * CS_NX)
static void cs_matmul(int n, const double *a, const double *b, double *out) {
    int i, j, q;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double acc = 0.0;
            for (q = 0; q < n; q++) acc += a[i * n + q] * b[q * n + j];
            out[i * n + j] = acc;
        }
}

/* form.expm: scaling and squaring with a degree-18 Taylor polynomial. */
static void cs_expm(int n, const double *a, double *out) {
    double b[CS_NBIG * CS_NBIG], term[CS_NBIG * CS_NBIG], tmp[CS_NBIG * CS_NBIG];
    double norm = 0.0, scale;
    int i, j, k, s;
    for (j = 0; j < n; j++) {
        double col = 0.0;
        for (i = 0; i < n; i++) col += fabs(a[i * n + j]);
        if (col > norm) norm = col;
    }
    s = norm > 0.25 ? (int)ceil(log2(norm / 0.25)) : 0;
    scale = pow(2.0, (double)s);
    for (i = 0; i < n * n; i++) b[i] = a[i] / scale;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) term[i * n + j] = out[i * n + j] = (i == j) ? 1.0 : 0.0;
    for (k = 1; k < 19; k++) {
        cs_matmul(n, term, b, tmp);
        for (i = 0; i < n * n; i++) {
            term[i] = tmp[i] / (double)k;
            out[i] = out[i] + term[i];
        }
    }
    for (k = 0; k < s; k++) {
        cs_matmul(n, out, out, tmp);
        memcpy(out, tmp, sizeof(double) * (size_t)(n * n));
    }
}

/* The propagators this library computed last in the process, for CS_NKEPT (A, h) pairs: an instance made or reset
   later with the same linear matrix and step copies them instead of computing the matrix exponential anew (about
   1 M instructions of a one-step tractor call, every call). They are a function of the bits of A and h only
   (cs_propagators' operations), so the copy has the bytes of a computation. Guarded by a spin lock (FMI instances
   may live in different threads), as cs_kept; replaced in turn, freed with the process. */
#define CS_NKEPT 8
typedef struct {
    int valid;
    double h, a[CS_MAXN][CS_MAXN];
    double phi_t[CS_MAXN][CS_MAXN], psi1_t[CS_MAXN][CS_MAXN], psi2_t[CS_MAXN][CS_MAXN];
} cs_kept_prop;
static cs_kept_prop cs_kept_props[CS_NKEPT];
static int cs_kept_prop_next;
static volatile int cs_kept_prop_lock;

/* Copy the kept propagators of (M->a, h) into slot k of M; 1 when found. */
static int cs_prop_take(Model *M, double h, int k) {
    int e, hit = 0;
    while (__sync_lock_test_and_set(&cs_kept_prop_lock, 1)) {}
    for (e = 0; e < CS_NKEPT && !hit; e++) {
        const cs_kept_prop *p = &cs_kept_props[e];
        if (!p->valid || memcmp(&p->h, &h, sizeof h) != 0 || memcmp(p->a, M->a, sizeof p->a) != 0) continue;
        memcpy(M->phi_t[k], p->phi_t, sizeof p->phi_t);
        memcpy(M->psi1_t[k], p->psi1_t, sizeof p->psi1_t);
        memcpy(M->psi2_t[k], p->psi2_t, sizeof p->psi2_t);
        hit = 1;
    }
    __sync_lock_release(&cs_kept_prop_lock);
    return hit;
}

/* Keep the propagators of (M->a, h) just computed into slot k of M (in place of the oldest kept). */
static void cs_prop_put(const Model *M, double h, int k) {
    cs_kept_prop *p;
    while (__sync_lock_test_and_set(&cs_kept_prop_lock, 1)) {}
    p = &cs_kept_props[cs_kept_prop_next];
    cs_kept_prop_next = (cs_kept_prop_next + 1) % CS_NKEPT;
    p->h = h;
    memcpy(p->a, M->a, sizeof p->a);
    memcpy(p->phi_t, M->phi_t[k], sizeof p->phi_t);
    memcpy(p->psi1_t, M->psi1_t[k], sizeof p->psi1_t);
    memcpy(p->psi2_t, M->psi2_t[k], sizeof p->psi2_t);
    p->valid = 1;
    __sync_lock_release(&cs_kept_prop_lock);
}

/* Slot of the propagators for step h, computed (or copied from the kept ones) into the next slot if h is new. */
static int cs_propagators(Model *M, double h) {
    double big[CS_NBIG * CS_NBIG], e[CS_NBIG * CS_NBIG];
    int n = CS_NX, N = CS_NBIG, i, j, k;
    for (k = 0; k < M->nprop; k++)
        if (M->prop_h[k] == h) return k;
    k = M->next_prop;
    M->next_prop = (k + 1) % CS_NPROP;
    if (M->nprop < CS_NPROP) M->nprop++;
    if (cs_prop_take(M, h, k)) {
        M->prop_h[k] = h;
        return k;
    }
    memset(big, 0, sizeof big);
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) big[i * N + j] = M->a[i][j] * h;
        big[i * N + n + i] = h;
        big[(n + i) * N + 2 * n + i] = h;
    }
    cs_expm(N, big, e);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            M->phi_t[k][j][i] = e[i * N + j];
            M->psi1_t[k][j][i] = e[i * N + n + j];
            M->psi2_t[k][j][i] = e[i * N + 2 * n + j];
        }
    cs_prop_put(M, h, k);
    M->prop_h[k] = h;
    return k;
}

/* form.FormUnit._linear_matrix: column j = f(e_j, 0) - f(0, 0), inputs zero. */
static void cs_linear_matrix(Model *M) {
    double rz[CS_MAXR], x[CS_MAXN], f0[CS_MAXN], fj[CS_MAXN];
    int i, j;
    memcpy(rz, M->r, sizeof rz);
    for (i = 0; i < CS_NR; i++) if (cs_real_kind[i] == 1) rz[i] = 0.0;
    memset(x, 0, sizeof x);
    cs_derivs(M, rz, x, 0.0, f0);
    for (j = 0; j < CS_NX; j++) {
        memset(x, 0, sizeof x);
        x[j] = 1.0;
        cs_derivs(M, rz, x, 0.0, fj);
        for (i = 0; i < CS_NX; i++) M->a[i][j] = fj[i] - f0[i];
    }
    M->have_a = 1;
    M->nprop = M->next_prop = 0;
}

#define CS_MAXRATE (CS_NRATE > 0 ? CS_NRATE : 1)

/* The exact integrator's two stages (s = 0, 1) evaluated on M->r itself: the CS_NRATE rated inputs set to
 * u + u_rate s from u and u_rate kept before any change (what cs_stage writes into a copy of M->r), then u put
 * back; the derivatives read the same values as from a copy, without copying every Real per step. Both read
 * the states at zero (cs_derivs0: what reads only them and the fixed parameters is hoisted, cs_hoist). */
static void cs_exact(Model *M, double t, double h) {
    double b0[CS_MAXN], f1[CS_MAXN], b1[CS_MAXN], out[CS_MAXN], u0[CS_MAXRATE], rate0[CS_MAXRATE];
    int i, j, q, n = CS_NX, k = cs_propagators(M, h);
    for (q = 0; q < CS_NRATE; q++) { u0[q] = M->r[cs_rated[q]]; rate0[q] = M->r[cs_rate_of[q]]; }
    for (q = 0; q < CS_NRATE; q++) M->r[cs_rated[q]] = u0[q] + rate0[q] * 0.0;
    cs_derivs0(M, M->r, t, b0);
    for (q = 0; q < CS_NRATE; q++) M->r[cs_rated[q]] = u0[q] + rate0[q] * 1.0;
    cs_derivs0(M, M->r, t, f1);
    for (q = 0; q < CS_NRATE; q++) M->r[cs_rated[q]] = u0[q];
    for (i = 0; i < n; i++) b1[i] = f1[i] - b0[i];
    /* out[i] = 0 + phi[i][0] x[0] + ... + psi1[i][.] b0[.] + ... + psi2[i][.] b1[.], added in that order (the
       Python runtime's order); the rows are accumulated side by side (j outer, over the transposed propagators'
       contiguous columns), independent chains */
    for (i = 0; i < n; i++) out[i] = 0.0;
    for (j = 0; j < n; j++)
        for (i = 0; i < n; i++) out[i] += M->phi_t[k][j][i] * M->x[j];
    for (j = 0; j < n; j++)
        for (i = 0; i < n; i++) out[i] += M->psi1_t[k][j][i] * b0[j];
    for (j = 0; j < n; j++)
        for (i = 0; i < n; i++) out[i] += M->psi2_t[k][j][i] * b1[j];
    memcpy(M->x, out, sizeof(double) * (size_t)n);
}

static void cs_rk4(Model *M, double t, double h, int nsub) {
    double rs[CS_MAXR], y[CS_MAXN], yy[CS_MAXN], k1[CS_MAXN], k2[CS_MAXN], k3[CS_MAXN], k4[CS_MAXN];
    double dt = h / (double)nsub;
    int i, j, ns = CS_NX;
    memcpy(y, M->x, sizeof y);
    cs_memcpy(rs, M->r, sizeof rs);
    for (i = 0; i < nsub; i++) {
        double s = (double)i * dt;
        cs_stage(M, s, rs);
        cs_derivs(M, rs, y, t + s, k1);
        for (j = 0; j < ns; j++) yy[j] = y[j] + 0.5 * dt * k1[j];
        cs_stage(M, s + 0.5 * dt, rs);
        cs_derivs(M, rs, yy, t + (s + 0.5 * dt), k2);
        for (j = 0; j < ns; j++) yy[j] = y[j] + 0.5 * dt * k2[j];
        cs_derivs(M, rs, yy, t + (s + 0.5 * dt), k3);
        for (j = 0; j < ns; j++) yy[j] = y[j] + dt * k3[j];
        cs_stage(M, s + dt, rs);
        cs_derivs(M, rs, yy, t + (s + dt), k4);
        for (j = 0; j < ns; j++) y[j] = y[j] + dt * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) / 6.0;
    }
    memcpy(M->x, y, sizeof y);
}

static int cs_rk4_substeps(const Model *M, double h, int substeps_vr, int max_substep_vr, int fixed) {
    double n;
    if (max_substep_vr >= 0) {
        n = ceil(h / M->r[max_substep_vr] - 1e-9);
    } else if (substeps_vr >= 0) {
        n = M->r[substeps_vr];
    } else {
        n = (double)fixed;
    }
    if (!(n >= 1.0)) return 1;
    if (n > 1e7) return 10000000;
    return (int)n;
}
#endif

/* ------------------------------------------------------------------ tables */
static void cs_free_tables(Model *M) {
    int k;
    for (k = 0; k < CS_MAXT; k++) {
        free(M->tables[k].data);
        M->tables[k].data = NULL;
        M->tables[k].rows = M->tables[k].cols = 0;
    }
    M->tables_built = 0;
}

static int cs_arg_of(const Model *M, int kind, int index, cs_arg *arg) {
    /* kind 0: real value reference, 1: string index */
    if (kind == 0) { arg->num = M->r[index]; arg->str = NULL; }
    else {
        arg->num = 0.0;
        arg->str = cs_string_kind[index] == 1 ? cs_choice_names[index][M->choice[index]] : M->str[index];
    }
    return 0;
}

/* The last table each pure builder k (cs_table_pure: reads no file) built in this process, with its
   arguments: an instance built or reset later with the same arguments copies it instead of building it anew
   (the ISO 8608 grid's two 65536-point FFTs: about 6.5 ms of a one-step tractor call). A pure builder's table
   is a function of its arguments only, so the copy has the bytes of a build. Guarded by a spin lock (FMI
   instances may live in different threads); one kept table per k, freed with the process. */
typedef struct {
    int valid, nargs;
    double num[16];
    char *str[16]; /* NULL for a real argument */
    cs_table t;
} cs_kept_table;
static cs_kept_table cs_kept[CS_MAXT];
static volatile int cs_kept_lock;

static int cs_kept_match(const cs_kept_table *e, const cs_arg *args, int nargs) {
    int a;
    if (!e->valid || e->nargs != nargs) return 0;
    for (a = 0; a < nargs; a++) {
        if ((e->str[a] == NULL) != (args[a].str == NULL)) return 0;
        if (args[a].str ? strcmp(e->str[a], args[a].str) != 0 : memcmp(&e->num[a], &args[a].num, sizeof(double)) != 0)
            return 0;
    }
    return 1;
}

/* Copy the kept table of k into out when its arguments are args; 1 when copied. */
static int cs_kept_take(int k, cs_table *out, const cs_arg *args, int nargs) {
    int hit = 0;
    if (!cs_table_pure[k]) return 0;
    while (__sync_lock_test_and_set(&cs_kept_lock, 1)) {}
    if (cs_kept_match(&cs_kept[k], args, nargs)) {
        size_t n = (size_t)cs_kept[k].t.rows * (size_t)cs_kept[k].t.cols;
        out->data = (double *)calloc(n + 1, sizeof(double)); /* as cs_table_alloc */
        if (out->data) {
            memcpy(out->data, cs_kept[k].t.data, n * sizeof(double));
            out->rows = cs_kept[k].t.rows; out->cols = cs_kept[k].t.cols;
            hit = 1;
        }
    }
    __sync_lock_release(&cs_kept_lock);
    return hit;
}

/* Keep a copy of the table t just built by pure builder k from args (replacing the one kept; none when out
   of memory). */
static void cs_kept_put(int k, const cs_table *t, const cs_arg *args, int nargs) {
    cs_kept_table e;
    size_t n = (size_t)t->rows * (size_t)t->cols;
    int a, ok = 1;
    if (!cs_table_pure[k] || nargs > 16) return;
    memset(&e, 0, sizeof e);
    e.nargs = nargs;
    e.t.rows = t->rows; e.t.cols = t->cols;
    e.t.data = (double *)malloc((n + 1) * sizeof(double));
    ok = e.t.data != NULL;
    for (a = 0; a < nargs && ok; a++) {
        e.num[a] = args[a].num;
        if (args[a].str) {
            e.str[a] = (char *)malloc(strlen(args[a].str) + 1);
            if (e.str[a]) strcpy(e.str[a], args[a].str); else ok = 0;
        }
    }
    if (ok) memcpy(e.t.data, t->data, n * sizeof(double));
    e.valid = ok;
    while (__sync_lock_test_and_set(&cs_kept_lock, 1)) {}
    if (ok) { cs_kept_table old = cs_kept[k]; cs_kept[k] = e; e = old; }
    __sync_lock_release(&cs_kept_lock);
    free(e.t.data); /* the replaced entry's (or the failed copy's) memory */
    for (a = 0; a < 16; a++) free(e.str[a]);
}

/* Build the tables from the current parameters unless built already (form.FormUnit._build_tables). */
static fmi2Status cs_build_tables(Model *M) {
    char err[1024];
    int k;
    if (M->tables_built) return fmi2OK;
    cs_free_tables(M);
    for (k = 0; k < CS_NT; k++) {
        cs_arg args[16];
        int a;
        for (a = 0; a < cs_table_nargs[k]; a++) cs_arg_of(M, cs_table_arg_kind[k][a], cs_table_arg_index[k][a], &args[a]);
        err[0] = 0;
        if (cs_kept_take(k, &M->tables[k], args, cs_table_nargs[k])) continue;
        if (cs_table_build(k, &M->tables[k], args, cs_table_nargs[k], M->resources, err, sizeof err) == 0) {
            cs_kept_put(k, &M->tables[k], args, cs_table_nargs[k]);
            continue;
        }
        cs_log(M, fmi2Error, "%s", err);
        cs_free_tables(M);
        return fmi2Error;
    }
    M->tables_built = 1;
    return fmi2OK;
}

/* ------------------------------------------------------------------ FMI functions */
/* A free string set to text (its first CS_STRLEN - 1 bytes), every byte after its terminator zero. */
static void cs_put_string(char *dst, const char *text) {
    size_t n = strlen(text);
    if (n >= CS_STRLEN) n = CS_STRLEN - 1;
    memcpy(dst, text, n);
    memset(dst + n, 0, CS_STRLEN - n);
}

static void cs_reset_values(Model *M) {
    int i;
    for (i = 0; i < CS_NR; i++) M->r[i] = cs_real_start[i];
    for (i = 0; i < CS_NS; i++) {
        M->choice[i] = cs_string_start_choice[i];
        cs_put_string(M->str[i], cs_string_start[i]);
    }
    memset(M->x, 0, sizeof M->x);
    M->time = 0.0;
    M->phase = CS_INSTANTIATED;
    M->valid = M->failed = M->have_a = M->nprop = M->next_prop = M->hoisted = 0;
    cs_free_tables(M);
}

static fmi2Status cs_exit_initialization(Model *M, const char *fn) {
    CS_CHECK(M, M->phase == CS_INIT_MODE, "%s: not in initialization mode", fn);
    if (cs_check_parameters(M)) { M->failed = 1; return fmi2Error; }
    if (cs_build_tables(M) != fmi2OK) { M->failed = 1; return fmi2Error; }
    cs_hoist(M);
    cs_initial_states(M, M->x, 0);
#if CS_NX > 0
    if (cs_integrator_of(M) == 1) cs_linear_matrix(M);
#endif
    M->phase = CS_STEPPING;
    M->valid = 0;
    return fmi2OK;
}

static fmi2Status cs_do_step(Model *M, double t, double h, const char *fn) {
    int k;
    CS_CHECK(M, M->phase == CS_STEPPING, "%s: not allowed before initialization ends or after terminate", fn);
    CS_CHECK(M, !M->failed, "%s: the unit is in error since an earlier failure", fn);
    CS_CHECK(M, isfinite(t) && isfinite(h) && h > 0.0, "%s: invalid time %g or step %g", fn, t, h);
#if CS_NX > 0
    switch (cs_integrator_of(M)) {
    case 1: cs_exact(M, t, h); break;
    case 2: cs_rk4(M, t, h, cs_rk4_n(M, h)); break;
    default: break;
    }
    for (k = 0; k < CS_NX; k++) {
        if (!isfinite(M->x[k])) {
            cs_log(M, fmi2Error, "do_step(t=%.9g s, h=%.3g s): state %s became %g at t=%.9g s", t, h,
                   cs_state_names[k], M->x[k], t + h);
            M->failed = 1;
            return fmi2Error;
        }
    }
#else
    (void)k;
#endif
    M->time = t + h;
    M->valid &= ~CS_STEP_GROUPS;
    return fmi2OK;
}

/* Reals by value reference (CS_VR_REAL0 .. CS_VR_REAL0+CS_NR-1: numbered from 1, as the model description
 * writes them; OMSimulator refuses value reference 0 in FMI 3.0 dependencies), checked; fn names the FMI
 * function in messages. Real k of the tables sits at M->r[k], value reference CS_VR_REAL0 + k. */
#define CS_VR_REAL0 1u
#define CS_REAL_OK(v) ((v) >= CS_VR_REAL0 && (v) - CS_VR_REAL0 < (unsigned)CS_NR)
static fmi2Status cs_get_reals(Model *M, const unsigned vr[], size_t nvr, double value[], const char *fn) {
    size_t i;
    int need = 0;
    if (nvr == 0) return fmi2OK;
    CS_CHECK(M, vr && value, "%s: null argument", fn);
    for (i = 0; i < nvr; i++) {
        CS_CHECK(M, CS_REAL_OK(vr[i]), "%s: no Real with value reference %u", fn, vr[i]);
        need |= cs_out_group[vr[i] - CS_VR_REAL0];
    }
    if (cs_update_outputs(M, need) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = M->r[vr[i] - CS_VR_REAL0];
    return fmi2OK;
}

/* A set value invalidates the output groups reading it when its bits change (in initialization: every group).
 * The checks first, every value reference before any value is set: one table test each (cs_real_set: 1 an
 * input or tunable parameter, 2 a fixed parameter, settable before the end of initialization only, 0 an
 * output), the message from the detailed tests only for a refused one. */
static fmi2Status cs_set_reals(Model *M, const unsigned vr[], size_t nvr, const double value[], const char *fn) {
    size_t i;
    int changed = 0, settable = M->phase < CS_STEPPING ? 2 : 1;
    if (nvr == 0) return fmi2OK;
    CS_CHECK(M, vr && value, "%s: null argument", fn);
    for (i = 0; i < nvr; i++) {
        unsigned v = vr[i] - CS_VR_REAL0;
        if (CS_REAL_OK(vr[i]) && cs_real_set[v] >= 1 && cs_real_set[v] <= settable) continue;
        CS_CHECK(M, CS_REAL_OK(vr[i]), "%s: no Real with value reference %u", fn, vr[i]);
        CS_CHECK(M, cs_real_kind[v] != 2, "%s: %s is an output and cannot be set", fn, cs_real_names[v]);
        CS_CHECK(M, 0, "%s: %s is a fixed parameter and cannot be set after initialization", fn, cs_real_names[v]);
    }
    if (M->phase < CS_STEPPING) {
        for (i = 0; i < nvr; i++) {
            unsigned v = vr[i] - CS_VR_REAL0;
            if (cs_real_table_arg[v] && M->r[v] != value[i]) M->tables_built = 0;
            M->r[v] = value[i];
        }
        M->valid = 0;
        return fmi2OK;
    }
    for (i = 0; i < nvr; i++) {
        unsigned v = vr[i] - CS_VR_REAL0;
        if (memcmp(&M->r[v], &value[i], sizeof(double)) != 0) changed |= cs_reads[v];
        M->r[v] = value[i];
    }
    M->valid &= ~changed;
    return fmi2OK;
}

/* Strings by index 0 .. CS_NS-1 (their value references minus offset: FMI 2.0 1, FMI 3.0 CS_NR+1), checked. */
static fmi2Status cs_get_strings(Model *M, const unsigned vr[], size_t nvr, unsigned offset, const char *value[],
                                 const char *fn) {
    size_t i;
    if (nvr == 0) return fmi2OK;
    CS_CHECK(M, vr && value, "%s: null argument", fn);
    for (i = 0; i < nvr; i++) {
        unsigned j = vr[i] - offset;
        CS_CHECK(M, vr[i] >= offset && j < (unsigned)CS_NS, "%s: no String with value reference %u", fn, vr[i]);
        value[i] = cs_string_kind[j] == 1 ? cs_choice_names[j][M->choice[j]] : M->str[j];
    }
    return fmi2OK;
}

static fmi2Status cs_set_strings(Model *M, const unsigned vr[], size_t nvr, unsigned offset, const char *const value[],
                                 const char *fn) {
    size_t i;
    if (nvr == 0) return fmi2OK;
    CS_CHECK(M, vr && value, "%s: null argument", fn);
    for (i = 0; i < nvr; i++) {
        unsigned v = vr[i] - offset;
        CS_CHECK(M, vr[i] >= offset && v < (unsigned)CS_NS, "%s: no String with value reference %u", fn, vr[i]);
        CS_CHECK(M, value[i] != NULL, "%s: null string for %s", fn, cs_string_names[v]);
        CS_CHECK(M, M->phase < CS_STEPPING, "%s: %s is a fixed parameter and cannot be set after "
                 "initialization", fn, cs_string_names[v]);
        if (cs_string_kind[v] == 1) {
            int k, found = -1;
            for (k = 0; k < cs_string_nchoices[v]; k++)
                if (strcmp(value[i], cs_choice_names[v][k]) == 0) found = k;
            CS_CHECK(M, found >= 0, "%s='%s' is not one of %s", cs_string_names[v], value[i], cs_choice_list[v]);
            if (cs_string_table_arg[v] && M->choice[v] != found) M->tables_built = 0;
            M->choice[v] = found;
        } else {
            CS_CHECK(M, strlen(value[i]) < CS_STRLEN, "%s: %s longer than %d characters", fn,
                     cs_string_names[v], CS_STRLEN - 1);
            if (cs_string_table_arg[v] && strcmp(M->str[v], value[i]) != 0) M->tables_built = 0;
            cs_put_string(M->str[v], value[i]);
        }
    }
    M->valid = 0;
    return fmi2OK;
}

/* ------------------------------------------------------------------ FMU state: the part of Model before its
 * tables (CS_STATE_BYTES, also the serialized form); the FMI 2.0 and 3.0 state functions are these, named by ``fn`` */
#define CS_STATE_BYTES offsetof(Model, tables)

/* dst = the state of src (both Models or saved states, their strings zero after the terminator): the fields
 * before and after the strings whole, of each string its longer used length and terminator (the rest is zero in
 * both), so the copy is byte for byte the full CS_STATE_BYTES copy without moving CS_NS x 2 kB of zeros */
static void cs_copy_state(Model *dst, const Model *src) {
    int i;
    cs_memcpy(dst, src, offsetof(Model, str));
    for (i = 0; i < CS_NS; i++) {
        size_t a, b;
        if (strcmp(dst->str[i], src->str[i]) == 0) continue;  /* the same bytes already (zeros after both) */
        a = strlen(src->str[i]); b = strlen(dst->str[i]);
        memcpy(dst->str[i], src->str[i], (a > b ? a : b) + 1);
    }
    cs_memcpy(&dst->a, &src->a, CS_STATE_BYTES - offsetof(Model, a));
}

static fmi2Status cs_state_get(Model *M, void **state, const char *fn) {
    Model *copy;
    CS_CHECK(M, state != NULL, "%s: null argument", fn);
    CS_CHECK(M, *state == NULL || ((Model *)*state)->magic == CS_MAGIC, "%s: not a state of %s", fn,
             CS_MODEL_NAME);
    copy = (Model *)(*state ? *state : calloc(1, sizeof(Model)));  /* calloc: a new state's strings are zero */
    CS_CHECK(M, copy != NULL, "%s: out of memory", fn);
    cs_copy_state(copy, M);
    copy->hoist_serial = M->phase >= CS_STEPPING && M->hoisted ? M->hoist_serial : 0;
    *state = copy;
    return fmi2OK;
}

static fmi2Status cs_state_set(Model *M, const void *state, const char *fn) {
    CS_CHECK(M, state != NULL && ((const Model *)state)->magic == CS_MAGIC, "%s: not a state of %s", fn,
             CS_MODEL_NAME);
    cs_copy_state(M, (const Model *)state);
    cs_hoist_check(M, (const Model *)state);
    return fmi2OK;
}

static void cs_state_free(void **state) {
    if (state && *state) { free(*state); *state = NULL; }
}

static fmi2Status cs_state_size(Model *M, size_t *size, const char *fn) {
    CS_CHECK(M, size != NULL, "%s: null argument", fn);
    *size = CS_STATE_BYTES;
    return fmi2OK;
}

static fmi2Status cs_state_serialize(Model *M, const void *state, unsigned char *bytes, size_t size,
                                     const char *fn) {
    CS_CHECK(M, state != NULL && bytes != NULL && size >= CS_STATE_BYTES, "%s: bad arguments", fn);
    memcpy(bytes, state, CS_STATE_BYTES);
    return fmi2OK;
}

/* 1 if serialized state bytes hold a terminated string of at most CS_STRLEN - 1 characters in every free string
 * and a valid index in every choice (read bytewise: the bytes need not be aligned), else 0 */
static int cs_state_bytes_ok(const unsigned char *bytes) {
    int i, c;
    for (i = 0; i < CS_NS; i++) {
        if (!memchr(bytes + offsetof(Model, str) + (size_t)i * CS_STRLEN, 0, CS_STRLEN)) return 0;
        memcpy(&c, bytes + offsetof(Model, choice) + (size_t)i * sizeof c, sizeof c);
        if (cs_string_kind[i] == 1 && (c < 0 || c >= cs_string_nchoices[i])) return 0;
    }
    return 1;
}

static fmi2Status cs_state_deserialize(Model *M, const unsigned char *bytes, size_t size, void **state,
                                       const char *fn) {
    Model *copy;
    unsigned magic = 0;
    int i;
    if (bytes != NULL && size >= sizeof magic) memcpy(&magic, bytes, sizeof magic);
    CS_CHECK(M, bytes != NULL && state != NULL && size == CS_STATE_BYTES && magic == CS_MAGIC
             && cs_state_bytes_ok(bytes), "%s: not a serialized state of %s (%zu bytes)", fn, CS_MODEL_NAME, size);
    CS_CHECK(M, *state == NULL || ((Model *)*state)->magic == CS_MAGIC, "%s: not a state of %s", fn,
             CS_MODEL_NAME);
    copy = (Model *)(*state ? *state : calloc(1, sizeof(Model)));
    CS_CHECK(M, copy != NULL, "%s: out of memory", fn);
    memcpy(copy, bytes, CS_STATE_BYTES);
    copy->hoist_serial = 0;  /* of unknown origin: a set compares its parameters (cs_hoist_check) */
    for (i = 0; i < CS_NS; i++) {  /* zero after the terminator, as every state's strings */
        size_t n = strlen(copy->str[i]);
        memset(copy->str[i] + n, 0, CS_STRLEN - n);
    }
    *state = copy;
    return fmi2OK;
}

/* ==== FMI 2.0 API ==== */

/* ------------------------------------------------------------------ the compiled loop's direct path
 * (cosim_direct.h, written here by codegen): a block's value references checked once, as cs_get_reals and
 * cs_set_reals check them on every call; then the loop moves the block's Reals with their operations */
#include "cosim_direct.h"

static int cs_direct_update(void *model, int need) { return (int)cs_update_outputs((Model *)model, need); }

FMI2_Export int cosim_direct_v1(void *c, cosim_direct *out, size_t size, int for_set, const unsigned int *vr,
                                size_t n, int64_t *index, int64_t *need) {
    Model *M = (Model *)c;
    size_t i;
    int groups = 0;
    if (!M || M->magic != CS_MAGIC || !out || size != sizeof(cosim_direct) || !vr || !index || !need || n == 0)
        return 1;
    for (i = 0; i < n; i++) {
        if (!CS_REAL_OK(vr[i])) return 1;
        if (for_set && cs_real_set[vr[i] - CS_VR_REAL0] != 1) return 1;  /* an output or a fixed parameter */
        index[i] = (int64_t)(vr[i] - CS_VR_REAL0);
        groups |= cs_out_group[vr[i] - CS_VR_REAL0];
    }
    *need = groups;
    out->version = COSIM_DIRECT_VERSION;
    out->r = M->r;
    out->valid = &M->valid;
    out->phase = &M->phase;
    out->stepping = CS_STEPPING;
    out->reads = cs_reads;
    out->update = cs_direct_update;
    out->model = M;
    return 0;
}
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                           const fmi2String categories[]) {
    Model *M = (Model *)c;
    if (!M) return fmi2Error;
    (void)n; (void)categories;
    M->logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

static const char *cs_resources_path(const char *uri, char *out, size_t len) {
    /* file:///path, file:/path or a plain path; percent escapes decoded */
    const char *p = uri ? uri : "";
    size_t o = 0;
    if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    if (p[0] == '/' && p[1] == '/') p += 1;
    while (*p && o + 1 < len) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[o++] = (char)strtol(hex, NULL, 16);
            p += 3;
        } else {
            out[o++] = *p++;
        }
    }
    while (o > 1 && out[o - 1] == '/') o--;
    out[o] = 0;
    return out;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
    Model *M;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?", fmi2Error,
                          "logStatusError", "%s supports Co-Simulation only", CS_MODEL_NAME);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, CS_GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?", fmi2Error,
                          "logStatusError", "%s: wrong GUID %s (expected %s)", CS_MODEL_NAME,
                          fmuGUID ? fmuGUID : "(null)", CS_GUID);
        return NULL;
    }
    M = (Model *)calloc(1, sizeof(Model));
    if (!M) return NULL;
    M->magic = CS_MAGIC;
    M->cb = *functions;
    M->logging = loggingOn ? 1 : 0;
    snprintf(M->name, sizeof M->name, "%s", instanceName ? instanceName : "");
    cs_resources_path(fmuResourceLocation, M->resources, sizeof M->resources);
    cs_reset_values(M);
    return M;
}

#define CS_GET(c) Model *M = (Model *)(c); if (!M || M->magic != CS_MAGIC) return fmi2Error

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Model *M = (Model *)c;
    if (!M || M->magic != CS_MAGIC) return;
    cs_free_tables(M);
    M->magic = 0;
    free(M);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CS_GET(c);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CS_CHECK(M, M->phase == CS_INSTANTIATED, "fmi2SetupExperiment: only allowed after instantiation");
    CS_CHECK(M, isfinite(startTime), "fmi2SetupExperiment: start time %g is not finite", startTime);
    M->time = startTime;
    M->valid = 0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CS_GET(c);
    CS_CHECK(M, M->phase == CS_INSTANTIATED, "fmi2EnterInitializationMode: only allowed after instantiation");
    M->phase = CS_INIT_MODE;
    M->valid = 0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CS_GET(c);
    return cs_exit_initialization(M, "fmi2ExitInitializationMode");
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    CS_GET(c);
    M->phase = CS_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    CS_GET(c);
    cs_reset_values(M);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    CS_GET(c);
    return cs_get_reals(M, vr, nvr, value, "fmi2GetReal");
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    CS_GET(c);
    return cs_set_reals(M, vr, nvr, value, "fmi2SetReal");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    CS_GET(c);
    return cs_get_strings(M, vr, nvr, 1, value, "fmi2GetString");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    CS_GET(c);
    return cs_set_strings(M, vr, nvr, 1, value, "fmi2SetString");
}

#define CS_NO_TYPE(fn, T, what) \
    FMI2_Export fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) { \
        CS_GET(c); (void)vr; (void)value; if (nvr == 0) return fmi2OK; \
        cs_log(M, fmi2Error, #fn ": %s has no " what " variables", CS_MODEL_NAME); return fmi2Error; }
CS_NO_TYPE(fmi2GetInteger, fmi2Integer, "Integer")
CS_NO_TYPE(fmi2GetBoolean, fmi2Boolean, "Boolean")
CS_NO_TYPE(fmi2SetInteger, const fmi2Integer, "Integer")
CS_NO_TYPE(fmi2SetBoolean, const fmi2Boolean, "Boolean")

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    CS_GET(c);
    (void)noSetPrior;
    return cs_do_step(M, t, h, "fmi2DoStep");
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    CS_GET(c);
    cs_log(M, fmi2Error, "fmi2CancelStep: steps are synchronous, nothing to cancel");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    CS_GET(c); (void)s; (void)value;
    cs_log(M, fmi2Error, "fmi2GetStatus: not supported (steps are synchronous)");
    return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CS_GET(c); (void)s; (void)value;
    cs_log(M, fmi2Error, "fmi2GetRealStatus: not supported");
    return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    CS_GET(c); (void)s; (void)value;
    cs_log(M, fmi2Error, "fmi2GetIntegerStatus: not supported");
    return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CS_GET(c); (void)s; (void)value;
    cs_log(M, fmi2Error, "fmi2GetBooleanStatus: not supported");
    return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    CS_GET(c); (void)s; (void)value;
    cs_log(M, fmi2Error, "fmi2GetStringStatus: not supported");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    CS_GET(c); (void)vr; (void)order; (void)value; (void)nvr;
    cs_log(M, fmi2Error, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs=false; use the "
           "explicit *_rate inputs)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    CS_GET(c); (void)vr; (void)order; (void)value; (void)nvr;
    cs_log(M, fmi2Error, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                                    fmi2Real dz[]) {
    CS_GET(c); (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    cs_log(M, fmi2Error, "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative=false)");
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMU state (cs_state_*) */
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    CS_GET(c);
    return cs_state_get(M, state, "fmi2GetFMUstate");
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    CS_GET(c);
    return cs_state_set(M, state, "fmi2SetFMUstate");
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    CS_GET(c);
    cs_state_free(state);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    CS_GET(c); (void)state;
    return cs_state_size(M, size, "fmi2SerializedFMUstateSize");
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CS_GET(c);
    return cs_state_serialize(M, state, (unsigned char *)bytes, size, "fmi2SerializeFMUstate");
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state) {
    CS_GET(c);
    return cs_state_deserialize(M, (const unsigned char *)bytes, size, state, "fmi2DeSerializeFMUstate");
}
