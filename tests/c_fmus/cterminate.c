/* cterminate.c - integrator dx/dt = u that asks the master to stop at t = stop_at
 * (FMI 2.0 Co-Simulation). The step that reaches stop_at (relative tolerance 1e-9)
 * integrates up to stop_at only, sets fmi2Terminated and returns fmi2Discard, so
 * fmi2GetRealStatus(fmi2LastSuccessfulTime) = stop_at and
 * fmi2GetBooleanStatus(fmi2Terminated) = fmi2True. */
#include <math.h>

#define N_REALS 4
#define REAL_KINDS {VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER, VAR_PARAMETER}
#define REAL_STARTS {0.0, 0.0, 0.0, 0.5}
#define REAL_NAMES {"u", "x", "x0", "stop_at"}
#define N_INTEGERS 0
#define CFMU_CAN_GET_SET_STATE 1

#include "cfmu_common.h"

enum { VR_U, VR_X, VR_X0, VR_STOP_AT };

static fmi2Status model_update(Instance *c, int initializing) {
    if (initializing) c->s.r[VR_X] = c->s.r[VR_X0];
    return fmi2OK;
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    const fmi2Real stop_at = c->s.r[VR_STOP_AT];
    if (t + h < stop_at - 1e-9 * fmax(1.0, fabs(stop_at))) {
        c->s.r[VR_X] += c->s.r[VR_U] * h;
        return fmi2OK;
    }
    if (stop_at > t) c->s.r[VR_X] += c->s.r[VR_U] * (stop_at - t);
    c->s.time = fmax(t, stop_at);
    c->s.terminated = fmi2True;
    log_msg(c, fmi2Discard, "logStatusDiscard",
            "fmi2DoStep: stop_at = %.17g s reached, requesting termination (fmi2Terminated = true)", stop_at);
    return fmi2Discard;
}
