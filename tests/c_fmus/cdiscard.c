/* cdiscard.c - integrator dx/dt = u that rejects communication steps longer than the
 * parameter max_step with fmi2Discard, leaving its state untouched (FMI 2.0 Co-Simulation).
 * Steps within max_step (relative tolerance 1e-9, to absorb the master's rounding of
 * t_next - t) are integrated exactly. */
#define N_REALS 4
#define REAL_KINDS {VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER, VAR_PARAMETER}
#define REAL_STARTS {0.0, 0.0, 0.0, 0.01}
#define REAL_NAMES {"u", "x", "x0", "max_step"}
#define N_INTEGERS 0
#define CFMU_CAN_GET_SET_STATE 1

#include "cfmu_common.h"

enum { VR_U, VR_X, VR_X0, VR_MAX_STEP };

static fmi2Status model_update(Instance *c, int initializing) {
    if (initializing) c->s.r[VR_X] = c->s.r[VR_X0];
    return fmi2OK;
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    const fmi2Real max_step = c->s.r[VR_MAX_STEP];
    if (h > max_step * (1.0 + 1e-9)) {
        log_msg(c, fmi2Discard, "logStatusDiscard",
                "fmi2DoStep: step size %.17g s at t = %.17g s exceeds max_step = %.17g s", h, t, max_step);
        return fmi2Discard;
    }
    c->s.r[VR_X] += c->s.r[VR_U] * h;
    return fmi2OK;
}
