/* cminimal.c - gain y = k * u plus a step counter n (FMI 2.0 Co-Simulation) that exports
 * only the mandatory FMI functions: no FMU state, serialization, directional derivative,
 * input/output derivative, fmi2CancelStep or fmi2Get*Status symbols are in the library. */
#define N_REALS 3
#define REAL_KINDS {VAR_INPUT, VAR_PARAMETER, VAR_OUTPUT}
#define REAL_STARTS {0.0, 2.0, 0.0}
#define REAL_NAMES {"u", "k", "y"}
#define N_INTEGERS 1
#define INTEGER_KINDS {VAR_OUTPUT}
#define INTEGER_STARTS {0}
#define INTEGER_NAMES {"n"}
#define CFMU_NO_OPTIONAL_FUNCTIONS

#include "cfmu_common.h"

enum { VR_U, VR_K, VR_Y };
enum { VR_N };

static fmi2Status model_update(Instance *c, int initializing) {
    if (initializing) c->s.i[VR_N] = 0;
    c->s.r[VR_Y] = c->s.r[VR_K] * c->s.r[VR_U];
    return fmi2OK;
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    (void)t;
    (void)h;
    c->s.i[VR_N] += 1;
    return model_update(c, 0);
}
