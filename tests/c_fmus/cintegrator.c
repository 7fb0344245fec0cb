/* cintegrator.c - integrator dx/dt = u, x(0) = x0, exact for an input held constant
 * over the communication step (FMI 2.0 Co-Simulation, FMU state supported). */
#define N_REALS 3
#define REAL_KINDS {VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER}
#define REAL_STARTS {0.0, 0.0, 0.0}
#define REAL_NAMES {"u", "x", "x0"}
#define N_INTEGERS 0
#define CFMU_CAN_GET_SET_STATE 1

#include "cfmu_common.h"

enum { VR_U, VR_X, VR_X0 };

static fmi2Status model_update(Instance *c, int initializing) {
    if (initializing) c->s.r[VR_X] = c->s.r[VR_X0];
    return fmi2OK;
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    (void)t;
    c->s.r[VR_X] += c->s.r[VR_U] * h;
    return fmi2OK;
}
