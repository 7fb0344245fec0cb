/* conce.c - the integrator of cintegrator.c (dx/dt = u, exact for a held input) as embedded code with
 * process-wide state: canBeInstantiatedOnlyOncePerProcess="true" and a second live instance aborts the process;
 * canHandleVariableCommunicationStepSize="false" (FMI 2.0 Co-Simulation, FMU state supported). */
#define N_REALS 3
#define REAL_KINDS {VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER}
#define REAL_STARTS {0.0, 0.0, 0.0}
#define REAL_NAMES {"u", "x", "x0"}
#define N_INTEGERS 0
#define CFMU_CAN_GET_SET_STATE 1
#define CFMU_ONCE_PER_PROCESS 1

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
