/* _fastloop.h - the boundary between cosim's Python master (cosim/fastloop.py) and its compiled loop.
 *
 * This header is the single definition of every structure that crosses the boundary. Python does not
 * mirror it by hand: cosim.cabi parses the typedefs and enums below at import time and builds the ctypes
 * Structures from them, and tests/test_fastloop_abi.py compiles a C program against this header that prints
 * sizeof and offsetof of every field and compares them with the Python side.
 *
 * The subset cosim.cabi reads: `typedef struct { fields } name;` where a field is `[const] type [*...]name`
 * (several per declaration, separated by commas, or per line, separated by semicolons), type one of
 * int64_t, double or a pointer to anything (held as void * on the Python side), and
 * `enum { NAME = value, ... };`. Comments are ignored.
 */
#ifndef COSIM_FASTLOOP_H
#define COSIM_FASTLOOP_H

#include <stdint.h>

/* The FMI version of a unit (cosim_unit.fmi, and of the unit behind an op, rate entry or hinge block): the
   function pointers are that version's (FmiNames: fmi2DoStep / fmi3DoStep, fmi2GetReal / fmi3GetFloat64, ...);
   _fastloop.c calls them through one dispatch (step_call, get_reals, set_reals). Value references are
   32-bit unsigned in both versions; FMU state functions have the same arguments in both. */
enum { FMI2 = 2, FMI3 = 3 };

typedef struct {
    void *do_step;
    void *component;
    const int64_t *errors;   /* the unit's count of error messages logged (kept by its logger callback) */
    int64_t fmi;             /* FMI2 or FMI3 */
    void *flags;             /* FMI3: the unit's bool[3] out-arguments of fmi3DoStep (eventHandlingNeeded,
                                terminateSimulation, earlyReturn); NULL for FMI2 */
    double *last_time;       /* FMI3: the unit's lastSuccessfulTime out-argument (s) */
} cosim_unit;

enum { OP_GET = 0, OP_SET = 1, OP_TABLE = 2 };

typedef struct {
    /* the fields every step reads first (a direct get or set in stepping reads these only) */
    int64_t kind;            /* OP_GET, OP_SET or OP_TABLE (inputs set from an input table, TableOp) */
    const void *direct;      /* optional (NULL: the FMI call): the unit's cosim_direct for this block
                                (src/cosim/build/native/cosim_direct.h, filled by cosim_direct_block) */
    const int64_t *index;    /* with direct: the Real index of each value reference */
    int64_t need;            /* with direct: the output groups a get reads */
    int64_t n;
    const int64_t *slot;     /* get: destination slots; set: source slots; table: unused */
    const double *gain;      /* set only */
    const double *offset;    /* set only */
    int64_t n_delayed;       /* set only: entries delayed[k] take their value through lines[k] */
    const int64_t *errors;   /* the unit's logged-error count */
    void *fn;                /* fmi2GetReal / fmi2SetReal (FMI3: fmi3GetFloat64 / fmi3SetFloat64) of the unit */
    void *component;
    int64_t fmi;             /* FMI2 or FMI3 */
    const unsigned int *vr;  /* n value references */
    double *buf;             /* the block's value buffer (n doubles); with direct, gets and sets in stepping move
                                the values between the unit's Reals and the slots without it */
    const int64_t *delayed;
    void *const *lines;      /* cosim_delay * per delayed entry */
    /* table only: input n is the signal n of the table (InputSignal: rows[n] times tt[n] in s, non-decreasing,
       values tv[n]; linear[n] 1 interpolates, 0 holds) */
    const int64_t *rows;
    void *const *tt;         /* const double * per input */
    void *const *tv;         /* const double * per input */
    const int64_t *linear;
} cosim_op;


/* a transport delay line (cosim.coupling.delay.DelayLine): samples in a ring buffer, oldest first */
typedef struct {
    double delay;
    int64_t cap;
    double *t, *u;           /* cap samples each */
    int64_t *head_len;       /* [index of the oldest sample, number of samples] */
} cosim_delay;


/* the rate inputs of one unit (RateInput of the exchange plan) and their history */
typedef struct {
    void *fn;                /* fmi2SetReal (fmi3SetFloat64) of the unit */
    void *component;
    int64_t fmi;             /* FMI2 or FMI3 */
    const unsigned int *vr;  /* 2 m value references: m inputs, then their m rates */
    int64_t m;
    double *buf;             /* the block's value buffer (2 m doubles) */
    const int64_t *errors;
    const int64_t *slot;     /* m source slots */
    const double *gain;
    const double *offset;
    double *hist;            /* n_hist samples of m values, oldest first */
    const void *direct;      /* optional (NULL: the FMI call): the unit's cosim_direct for its 2 m values
                                (src/cosim/build/native/cosim_direct.h, filled by cosim_direct_block) */
    const int64_t *index;    /* with direct: the Real index of each value reference */
    int64_t need;            /* with direct: the output groups a get reads */
} cosim_rate;

enum { DONE = 0, FAILED_DO_STEP = 1, FAILED_EXCHANGE = 2, NON_FINITE = 3, FAILED_APPLY = 4, FAILED_HINGE = 5, FAILED_POWER = 6, DELAY_FULL = 7, LOOP_DIVERGED = 8, HINGE_RETRY = 9 };
enum { HC_DO_STEP = 0, HC_GET_STATE = 1, HC_SET_STATE = 2, HC_GET_REAL = 3, HC_SET_REAL = 4, HC_SINGULAR = 5 };


/* one block of real variables the hinge method reads or writes, with where each value goes */
typedef struct {
    void *fn;                /* fmi2GetReal or fmi2SetReal (fmi3GetFloat64 or fmi3SetFloat64) */
    void *component;
    int64_t fmi;             /* FMI2 or FMI3 */
    const unsigned int *vr;
    int64_t n;
    double *buf;
    const int64_t *errors;
    int64_t unit;            /* index in the unit table (for errors) */
    const int64_t *a;        /* W: row; pv: row 0-3 (side a/b position, side a/b velocity); force: dof */
    const int64_t *b;        /* W: column; force: is_rate */
    const double *sign;      /* W and force: +1 side a, -1 side b */
    const void *direct;      /* optional (NULL: the FMI call): the unit's cosim_direct for this block
                                (src/cosim/build/native/cosim_direct.h, filled by cosim_direct_block) */
    const int64_t *index;    /* with direct: the Real index of each value reference */
    int64_t need;            /* with direct: the output groups a get reads */
} cosim_hblock;

/* a unit joined by a constraint hinge: FMU state functions and the rollback slot it shares with Python */
typedef struct {
    int64_t unit;            /* index in the unit table */
    void *get_state, *set_state, *free_state;
    void **slot;             /* the Unit's saved-state pointer (c_void_p) */
    int64_t reuse;           /* fmi2GetFMUstate (fmi3GetFMUState) may overwrite the saved state in place */
} cosim_hunit;

/* the constraint hinge method (cosim.algorithms.constraint, every hinge a constraint, W declared) */
typedef struct {
    int64_t n;                                 /* hinge degrees of freedom */
    const cosim_hblock *w; int64_t n_w;        /* W outputs */
    const cosim_hblock *pv; int64_t n_pv;      /* hinge-point positions and velocities */
    const cosim_hblock *force; int64_t n_force;/* force (and rate) inputs */
    const cosim_hunit *cu; int64_t n_cu;       /* joined units, stepped in the trials */
    const int64_t *other; int64_t n_other;     /* the other units, stepped after the solve */
    int64_t iterations; int64_t has_tol; double tol; int64_t jacobian;  /* 0 probe, 1 broyden, 2 w */
    const int64_t *hinge_dof;                  /* n: hinge index of each dof (work, row columns) */
    int64_t n_hinges;
    /* state, read and written in place (numpy arrays of the method) */
    double *lam0, *lam1, *lam_end;             /* n */
    double *coeffs;                            /* 3 x 2 x n: the last three steps' (lambda0, lambda1) */
    int64_t *n_coeffs;                         /* 1: the steps in coeffs (0-3; they are the first rows) */
    int64_t *same;                             /* 1: the last steps in coeffs of the batch's step size (0-3, counted
                                                  up as steps are appended): at 3 the force predictor is quadratic,
                                                  below it lambda0 = lambda_end (HingeCoupling.quadratic) */
    int64_t *fresh;                            /* 1: the next solve measures the Jacobian (no learned correction,
                                                  SOLVE_FRESH); cleared by it */
    int64_t last_new;                          /* 1: the run's last step (k = n_total - 1) is of another size
                                                  than the steps before it (beyond 1e-12 of it, HingeCoupling.steps_of):
                                                  no step of its size is known before it (*same = 0) */
    int64_t window;                            /* 1: steps of the start-up window (HingeCoupling._pass window=True):
                                                  no residual record, no coefficients appended, bonds: the hinge
                                                  points and the end force only */
    double *lam1_kept;                         /* n: lambda1 before a linear-predictor step, put back when the step
                                                  is handed to Python (HINGE_RETRY) */
    double *learned;                           /* 2n x 2n: Jacobian correction (jac - jac_w) */
    double *pos, *vel;                         /* 2 x n each: hinge points at the last communication point */
    double *work;                              /* n_hinges */
    double *max_violation;                     /* 1 */
    int64_t *corrections;                      /* 1: corrections made (added up) */
    int64_t *probes;                           /* 1: probe trials made (added up; a fresh solve's) */
    int64_t *calls;                            /* 3 per unit: doStep, getState, setState made */
    double *times;                             /* per unit: its time after the calls made (Unit.time) */
    double *scratch;                           /* workspace: 22 n^2 + 24 n doubles */
    double stall_ratio;                        /* constraint.STALL_RATIO */
    double *max_residual;                      /* n_hinges: largest final residual of a step (m) */
    int64_t restore_exchange;                  /* 1: exchange at t and rate inputs again after each restore
                                                  (HingeCoupling.restore_exchange) */
    double probe_step, probe_gap;              /* cosim_solve: constraint.PROBE_STEP (N), PROBE_GAP (m) */
    int64_t *solve_counts;                     /* cosim_solve: 3, its corrections, probe trials, re-probes */
} cosim_hinge;

typedef struct {
    int64_t step;   /* step index reached: k1 when DONE, else the step that stopped */
    int64_t where;  /* DONE, FAILED_DO_STEP, FAILED_EXCHANGE, NON_FINITE */
    int64_t index;  /* unit index (doStep) or op index (exchange) */
    int64_t status; /* FMI status of the failed call */
    int64_t errors_before; /* the unit's logged-error count before the failed call */
    int64_t call;   /* FAILED_HINGE: which call failed (HC_* below) */
    int64_t sub;    /* a failed fmi2DoStep: the sub-step (multirate) */
} cosim_result;


/* the power-bond monitor (cosim.coupling.power.PowerMonitor), updated in place */
typedef struct {
    const cosim_hblock *inputs;  /* per bond: the body's force input [, its rate] (fmi2GetReal) */
    int64_t n;                   /* bonds */
    const int64_t *v_slot, *f_slot;
    double *applied, *rate, *residual, *prev_f, *prev_v, *last_work;
    double *through;             /* per bond: accumulated |P| dt (J), PowerMonitor.through */
    double *acc;                 /* [accumulated |P| dt, previous point, 1 once there is one] */
    void *const *applied_from;   /* optional (NULL): per bond 2 addresses (value, rate; 0: none) in the buffer of the
                                    rate input that set the bond's input just before the read, instead of its get
                                    (units giving back the bits set: ModelInfo.inputs_read_back); 0 0: the get */
} cosim_power;


/* multirate sub-steps (SignalCoupling.substep): per unit its sub-steps and rate-input polynomial */
typedef struct {
    const int64_t *n_sub;      /* per unit: sub-steps (1: none) */
    const int64_t *entry;      /* per unit: index of its rate entry, or -1 */
    int64_t nc;                /* polynomial coefficients (order + 1) */
    const double *cm;          /* 2 x nc x nc: c = Cm samples (oldest first); [0] extrapolating, [1] with t+h */
    void *const *f;            /* per unit: n_sub x nc x nc shift factors comb(k, m) s_j^(k - m) */
    void *const *wm;           /* per unit: 2 x nc moment weights over one sub-step */
    double *scratch;           /* 2 nc m_max doubles */
} cosim_multirate;

/* Jacobi with predictor-corrector passes (jacobi-pc): every unit saved, passes, restored */
typedef struct {
    int64_t passes;          /* corrector passes before the final one (>= 1) */
    const double *w_corr;    /* 2 x n_hist weights once the predicted sample at t+h is the newest */
    const cosim_hunit *su;   /* every unit, in order */
    int64_t n_su;
    int64_t *calls;          /* 3 per unit: doStep, getState, setState */
    double *times;           /* per unit: Unit.time */
} cosim_pc;


/* Gauss-Seidel (cosim.algorithms.gauss_seidel) without corrector passes */
typedef struct {
    int64_t n_seq;
    const int64_t *seq;        /* unit indices in Gauss-Seidel order */
    const int64_t *owner;      /* per slot: position of its unit in seq */
    const int64_t *entry_of;   /* per unit: its rate entry, or -1 */
    const int64_t *bond_body;  /* per power bond: unit index of its body */
    const double *w_corr;      /* 2 x n_hist: weights with the sample at t+h the newest */
    int64_t order;             /* prediction order */
    double *hist_t;            /* 4: communication points, oldest first (GaussSeidel.hist_t) */
    double *hist_v;            /* 4 x n_values (GaussSeidel.hist_v) */
    int64_t *hist_len;
    double *guess;             /* n_values */
    int64_t *calls;            /* 3 per unit */
    double *times;             /* per unit */
} cosim_gs;


/* everything one run of the compiled loop reads: the tables above, set once per run (some per batch) */
typedef struct {
    const cosim_unit *units; int64_t n_units;
    const cosim_op *ops; int64_t n_ops;
    double *values; int64_t n_values;          /* the exchange plan's value slots */
    const int64_t *rec; int64_t n_rec;         /* slots recorded, in row order */
    double start, h, stop;                     /* s */
    int64_t n_total;                           /* macro steps of the whole run */
    double *rows;                              /* the result columns at step k0's row: a step's row [t_next,
                                                  recorded, power, hinge columns] goes column by column, its
                                                  value i to rows[row_dest[i] * row_stride + (k - k0)] */
    const cosim_rate *rates; int64_t n_rates; int64_t n_hist;
    const double *w;                           /* 2 x n_hist extrapolation weights (value, rate) */
    double *hist_t;                            /* n_hist history times, oldest first */
    const double *w_start;                     /* optional: steps k < n_start (the start-up steps) take the weights
                                                  w_start + 2 n_hist k over count_start[k] samples instead (the
                                                  fit's samples then are the first count_start[k] of hist) */
    const int64_t *count_start; int64_t n_start;
    const double *w_last;                      /* optional: the run's last step (k = n_total - 1, after the start-up
                                                  steps) takes these 2 x n_hist weights instead of w: a last step
                                                  shortened by the grid's rounding, made in the batch of the steps
                                                  before it (RateExtrapolator.weights over its own length) */
    int64_t *fill;                             /* optional: the samples recorded in hist; below n_hist a record
                                                  writes slot *fill (the slots after it: the start-up window's
                                                  predicted samples, RateExtrapolator.future) and counts it, at
                                                  n_hist it shifts the history */
    const cosim_hinge *hg; int64_t n_extra;    /* optional (NULL): the hinge and its extra columns */
    const cosim_power *pw;                     /* optional: the power monitor */
    const cosim_pc *pc;                        /* optional: jacobi-pc corrector passes */
    const cosim_multirate *mr;                 /* optional: multirate sub-steps */
    const cosim_gs *gs;                        /* optional: Gauss-Seidel */
    int64_t loops;                             /* 1: algebraic loops, iterate the exchange */
    double *before;                            /* n_values scratch */
    const int64_t *row_dest; int64_t row_stride; /* the result column of each row value; the columns' length */
    double *row;                               /* scratch: ROW_TILE rows of 1 + n_rec + power + n_extra values,
                                                  row-major (the rows not yet in the result columns) */
} cosim_ctx;

enum { ROW_TILE = 8 };   /* rows cosim_run forms before it stores them into the result columns */

/* macro steps k0 <= k < k1 of the run described by ctx; where it stopped and why in *res */
void cosim_run(const cosim_ctx *ctx, int64_t k0, int64_t k1, cosim_result *res);

/* the exchange plan of ctx (ops, values, loops, before; nothing else is read) once at time t (Wiring.exchange) */
void cosim_exchange(const cosim_ctx *ctx, double t, cosim_result *res);

/* the rate inputs of ctx (rates, n_rates, n_hist samples in each hist, weights w) set once (RateExtrapolator.apply),
   then the power monitor's applied inputs read (pw, optional: PowerMonitor.inputs_applied); nothing else is read */
void cosim_apply(const cosim_ctx *ctx, cosim_result *res);

/* cosim_trial flags: restore the joined units' saved states first; set the hinge forces first; instead of a trial,
   step the other units (hg->other, SignalCoupling.step of the units no hinge joins: doSteps alone) */
enum { TRIAL_RESTORE = 1, TRIAL_FORCES = 2, TRIAL_OTHERS = 4 };

/* one trial of the hinge's joined units (HingeCoupling._restore without exchange, HingeSet.set_forces, then
   HingeCoupling._trial: their doSteps over [t, t + hk] and the hinge points into hg->scratch, 4 x n); reads units
   and hg (n, pv, force, cu, lam0, lam1, calls, times, scratch) */
void cosim_trial(const cosim_ctx *ctx, double t, double hk, int64_t flags, cosim_result *res);

/* the hinge's Broyden update (HingeCoupling._broyden) of m2 unknowns in hg->scratch after the 4 n hinge points:
   jac (m2 x m2, in place), du, dr (m2 each), workspace 3 m2^2 + 2 m2; res->index 1 if jac was updated */
void cosim_broyden(const cosim_ctx *ctx, int64_t m2, cosim_result *res);

/* cosim_solve flags: save the joined units' states first; no learned Jacobian correction (jacobian "probe": a probe,
   else the W-based Jacobian alone); instead of a re-probe or stopping above tol, restore the units and return
   HINGE_RETRY (cosim_run's hinge step, which shares this solve) */
enum { SOLVE_SAVE = 1, SOLVE_FRESH = 2, SOLVE_RETRY = 4 };
#define SOLVE_SCRATCH(n) (22 * (n) * (n) + 24 * (n))   /* doubles of hg->scratch cosim_solve uses */

/* HingeCoupling._solve of one step [t, t + hk] of the joined units (every dof a constraint one, W declared), outside
   cosim_run (the hinge's start-up window, the steps the Python loop takes): W read, the forces lam0 / lam1 (the
   predicted ones, updated in place) set, the states saved (SOLVE_SAVE), the predictor trial, the W-based Jacobian
   plus hg->learned, or a probe (SOLVE_FRESH), the corrections with Broyden updates and at most one re-probe, as
   cosim_trial's trials; then hg->learned = jac - jac_w, the last trial's hinge points in
   hg->scratch (4 x n) and its residual [g; h g'] after them (2 n), hg->solve_counts; workspace SOLVE_SCRATCH(n).
   Reads units and hg (n, w, pv, force, cu, iterations, has_tol, tol, jacobian, stall_ratio, probe_step, probe_gap,
   lam0, lam1, learned, calls, times, scratch, solve_counts). The first failed call stops it (FAILED_HINGE). */
void cosim_solve(const cosim_ctx *ctx, double t, double hk, int64_t flags, cosim_result *res);

/* the start-up window of a hinge run made whole (SignalCoupling.start_up with FastRunner.window): its runs, each of
   win->p steps of ctx->h from ctx->start and each followed by its rollback to the start */
typedef struct {
    int64_t runs;                  /* the window's runs (SignalCoupling.window_runs) */
    int64_t p;                     /* steps per run (the extrapolation order) */
    const double *w_next;          /* the runs after the first: their steps' weights, as cosim_ctx.w_start (the
                                      history then holds the sample at the start and the last run's p samples) */
    const int64_t *count_next;     /* p: their steps' sample counts, as cosim_ctx.count_start */
    const cosim_hunit *su;         /* every unit of ctx->units in order: FMU-state functions and the slot holding
                                      the state Python saved at the start (SignalCoupling.start_up's) */
    int64_t n_su;
    void *const *keep;             /* the method's state arrays the window's steps change (as pointers): their bytes
                                      before the window are put back after each run (StartUpState's memo) */
    const int64_t *keep_bytes;     /* the bytes of each */
    int64_t n_keep;
    char *keep_buf;                /* room for them all */
    int64_t *runs_done;            /* out: the runs made, each with its rollback */
} cosim_window;

/* the window's runs in C (cosim_run of p steps with ctx->w_start, then w_next), each followed by its rollback (every
   unit's state set from its slot, Unit.time the start; the exchange at the start; the history back to the sample
   then, the run's samples kept after it as the next run's predicted ones, RateExtrapolator.future; win->keep put
   back). A run stopping before its p steps (res as its cosim_run left it) or a rollback failing (FAILED_HINGE
   HC_SET_STATE, FAILED_EXCHANGE) ends it, runs_done the runs made with their rollbacks before it: everything is then
   as if that run had been made by a cosim_run of its own after them (FastRunner.window takes it on from there; the
   history's samples recorded in that run in hist below *fill, the last run's predicted ones after them). Reads ctx
   (plan, rates, history, fill, hg: calls, times) and win. */
void cosim_run_window(const cosim_ctx *ctx, const cosim_window *win, cosim_result *res);

/* the direct path (src/cosim/build/native/cosim_direct.h): cosim_direct_find gives the COSIM_DIRECT_SYMBOL of the
   library holding the FMI function fn (a loaded unit's), or NULL (not one of cosim's own native units);
   cosim_direct_block asks it for the block of n Reals (vr) of instance component, a set if for_set: the unit's
   cosim_direct into direct (cosim_direct_size() bytes), index (n) and *need filled; 1 if the unit accepted the
   block, else 0 (the block takes the FMI call) */
void *cosim_direct_find(void *fn);
int64_t cosim_direct_block(void *sym, void *component, int64_t for_set, const unsigned int *vr, int64_t n,
                           void *direct, int64_t *index, int64_t *need);
int64_t cosim_direct_size(void);

#endif
