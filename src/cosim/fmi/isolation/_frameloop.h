/* _frameloop.h - the boundary of the native workers' frame loop (_frameloop.c), read by cosim.run.cabi.
 *
 * A worker of FMI 2.0 Co-Simulation libraries (native, or pythonfmu builds) serves its exchange frames in C. A worker
 * per unit (cosim.fmi.isolation.exchange.UnitsExchange): fl_serve sleeps on its bell, reads the command pipe, runs a
 * frame's records (the join, queued sets, read-back checks and a step, the part: gets, waits for other units'
 * outputs, sets) through the FMU's function pointers, answers (its quiet word) and adds its count to the master's
 * counter. A worker shared by several units (cosim.fmi.isolation.exchange.WorkerExchange): fl_serve reads the pipe,
 * runs a frame's records (the units' queued sets, checks and steps, then the exchange: the plan's gets and sets, a
 * part without waits) and answers on the reply pipe (the replies of the frames of one read in one write). Both go on
 * until a frame needs Python (any other frame: generic calls, state calls, termination) or a record fails;
 * cosim.fmi.isolation.frameloop then goes on as the worker's
 * Python loop (src/cosim/fmi/isolation/worker.py) does. Fields: int64_t, double or pointers only (cabi). */
#include <stdint.h>

/* Protocol constants (cosim.fmi.isolation.protocol; frameloop.py checks them at load) and fl_serve's returns. */
enum {
    FL_OP_BATCH = 2,
    FL_REC_SET = 1, FL_REC_GET = 2, FL_REC_STEP = 3, FL_REC_CHECK = 5, FL_REC_EXCHANGE = 6, FL_REC_JOIN = 7,
    FL_REC_PART = 8, FL_REC_WAIT = 9, FL_REPLY_OK = 0,
    FL_COUNTER_WORD = 0, FL_ABORT_WORD = 64, FL_DUMMY_WORD = 128,
    FL_HANDBACK = 1, FL_FAILED = 2, FL_MISMATCH = 3, FL_IO_ERROR = 4
};

typedef struct {
    void *component, *do_step;
    int64_t *errors;     /* the unit's count of logged errors (Unit.c_errors) */
    /* out (fl_serve): the steps made, the unit time after the last (NaN: none ended) */
    int64_t steps;
    double time;
} fl_unit;

typedef struct {
    int64_t n;           /* values; -1: not a Real block in shared memory (a frame naming it goes to Python) */
    int64_t unit;        /* its unit's fl_unit index (the unit's number in the worker) */
    void *get, *set;     /* fmi2GetReal, fmi2SetReal */
    void *vr;            /* const unsigned int[n] */
    double *buf;         /* the block's value buffer (RealBlock.values) */
} fl_block;

typedef struct {
    int64_t get;         /* 1: values[slots] = get(); 0: set(gains * values[slots] + offsets) */
    int64_t position;    /* the op's position in the plan (named in an error reply; -1 in a shared worker's) */
    int64_t at;          /* the unit written to the unit word while the op runs (a shared worker's); -1: left */
    int64_t block;       /* fl_block index (the worker's block handle) */
    int64_t n;           /* slots */
    int64_t *slots;
    double *gains, *offsets;
    int64_t publish;     /* a get another unit's set waits for: advance the progress word, wake its sleepers */
    int64_t nwaits;
    int64_t *waits;      /* per wait: the producer's progress word (uint32 index), its gets per exchange, j */
} fl_op;

/* A unit's part of an exchange of workers per unit, or a shared worker's whole exchange (Host.op_plan: words NULL,
 * no op publishes or waits). */
typedef struct {
    uint32_t *words;     /* the exchange's memory (protocol: counter, abort, dummy, bell, per unit lines) */
    double *values;      /* its slot values */
    fl_op *ops;
    int64_t nops;
    int64_t mine;        /* uint32 index of this unit's progress word (its done word follows) */
    int64_t bell;        /* uint32 index of the word slept on between frames */
    int64_t units;       /* parts of the exchange (the last to end wakes the master) */
} fl_part;

typedef struct {
    int64_t cmd, reply;  /* the command and reply pipes */
    fl_unit *units;      /* by their number in the worker (the STEP record's argument) */
    int64_t nunits;
    fl_block *blocks;
    int64_t nblocks;
    fl_part *parts;
    int64_t nparts;
    fl_part *plans;      /* a shared worker's exchanges (the EXCHANGE record's argument) */
    int64_t nplans;
    int64_t parked;      /* the part whose bell the worker sleeps on between frames; -1: none (a shared worker) */
    double spin;         /* seconds a shared worker polls its pipe before a blocking read (protocol.spin_budget) */
    int64_t *running, *started, *at;  /* the worker's shared-memory words (protocol: RECORD, STARTED, UNIT) */
    int64_t *busy;       /* 1 while a record runs (the address-space watch looks more often) */
    char *buf;           /* bytes read from the command pipe and not run: [0, len) */
    int64_t cap, len;
    int64_t answered;    /* replies of frames run and not yet written (a shared worker's) */
    /* out: the frames run; a failure's record (its unit, record kind, block, status, errors before, the part or -1) */
    int64_t frames;
    int64_t unit, kind, block, position, status, before, part, k, taken;
    double t;
} fl_ctx;
