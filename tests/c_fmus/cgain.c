/* cgain.c - static gain y = k * u with direct feedthrough (FMI 2.0 Co-Simulation).
 * Exports every FMI 2.0 CS function, but the FMU state functions return fmi2Error
 * (canGetAndSetFMUstate=false). */
#define N_REALS 3
#define REAL_KINDS {VAR_INPUT, VAR_PARAMETER, VAR_OUTPUT}
#define REAL_STARTS {0.0, 1.0, 0.0}
#define REAL_NAMES {"u", "k", "y"}
#define N_INTEGERS 0
#define CFMU_CAN_GET_SET_STATE 0

#include "cfmu_common.h"

enum { VR_U, VR_K, VR_Y };

static fmi2Status model_update(Instance *c, int initializing) {
    (void)initializing;
    c->s.r[VR_Y] = c->s.r[VR_K] * c->s.r[VR_U];
    return fmi2OK;
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    (void)t;
    (void)h;
    return model_update(c, 0);
}
