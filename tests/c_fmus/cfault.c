/* cfault.c - integrator dx/dt = u that fails on purpose from the first step ending after fault_time
 * (FMI 2.0 Co-Simulation), for the master's process isolation (docs/isolation.md). Integer parameter
 * mode: 0 none, 1 segmentation fault (write through a null pointer), 2 abort(), 3 hang (spin forever),
 * 4 allocate without bound (16 MiB blocks, each written, kept in a list: a null block from a failed
 * malloc is written too, which faults), 5 fmi2Terminate returns fmi2Error (the steps are fine). A line naming
 * the fault goes to stderr first. */
#include <stdlib.h>

#define N_REALS 4
#define REAL_KINDS {VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER, VAR_PARAMETER}
#define REAL_STARTS {0.0, 0.0, 0.0, 0.5}
#define REAL_NAMES {"u", "x", "x0", "fault_time"}
#define N_INTEGERS 1
#define INTEGER_KINDS {VAR_PARAMETER}
#define INTEGER_STARTS {0}
#define INTEGER_NAMES {"mode"}
#define CFMU_CAN_GET_SET_STATE 1
#define CFMU_TERMINATE_HOOK 1

#include "cfmu_common.h"

enum { VR_U, VR_X, VR_X0, VR_FAULT_TIME };
enum { VR_MODE };
enum { MODE_NONE, MODE_SEGFAULT, MODE_ABORT, MODE_HANG, MODE_ALLOCATE, MODE_TERMINATE };

static void *volatile hoard; /* allocated blocks, linked through their first word */

static void fault(int mode, fmi2Real t) {
    static const char *const names[] = {"none", "segfault", "abort", "hang", "allocate"};
    fprintf(stderr, "cfault: injected %s at t = %.17g s\n", names[mode], t);
    if (mode == MODE_SEGFAULT) {
        *(volatile int *)NULL = 1;
    } else if (mode == MODE_ABORT) {
        abort();
    } else if (mode == MODE_HANG) {
        volatile int spin = 1;
        while (spin) {
        }
    } else if (mode == MODE_ALLOCATE) {
        const size_t size = (size_t)16 << 20;
        for (;;) {
            char *block = malloc(size);
            memset(block, 1, size);
            *(void **)block = hoard;
            hoard = block;
        }
    }
}

static fmi2Status model_terminate(Instance *c) {
    if (c->s.i[VR_MODE] == MODE_TERMINATE) return fail(c, "fmi2Terminate", "injected failure (mode 5)");
    return fmi2OK;
}

static fmi2Status model_update(Instance *c, int initializing) {
    if (initializing) c->s.r[VR_X] = c->s.r[VR_X0];
    return fmi2OK;
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    const int mode = c->s.i[VR_MODE];
    if (mode > MODE_NONE && mode <= MODE_ALLOCATE && t + h > c->s.r[VR_FAULT_TIME] * (1.0 + 1e-12)) fault(mode, t);
    c->s.r[VR_X] += c->s.r[VR_U] * h;
    return fmi2OK;
}
