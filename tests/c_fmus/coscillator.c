/* coscillator.c - mass-spring-damper m*x'' + c*x' + k*x = F, x(0) = x0, v(0) = 0
 * (FMI 2.0 Co-Simulation, FMU state supported). Each communication step is split into
 * ceil(h / 1 ms) equal classical RK4 substeps with F held constant. */
#include <math.h>

#define N_REALS 7
#define REAL_KINDS {VAR_INPUT, VAR_OUTPUT, VAR_OUTPUT, VAR_PARAMETER, VAR_PARAMETER, VAR_PARAMETER, VAR_PARAMETER}
#define REAL_STARTS {0.0, 1.0, 0.0, 1.0, 1.0, 0.1, 1.0}
#define REAL_NAMES {"F", "x", "v", "m", "k", "c", "x0"}
#define N_INTEGERS 0
#define CFMU_CAN_GET_SET_STATE 1

#include "cfmu_common.h"

enum { VR_F, VR_X, VR_V, VR_M, VR_K, VR_C, VR_X0 };

static const fmi2Real MAX_SUBSTEP = 1e-3; /* s */

static fmi2Status model_update(Instance *c, int initializing) {
    if (!initializing) return fmi2OK;
    if (!(c->s.r[VR_M] > 0.0)) return fail(c, "coscillator", "mass m must be > 0 kg");
    c->s.r[VR_X] = c->s.r[VR_X0];
    c->s.r[VR_V] = 0.0;
    return fmi2OK;
}

/* acceleration a(x, v) = (F - c v - k x) / m [m/s2] */
static fmi2Real accel(const Instance *c, fmi2Real x, fmi2Real v) {
    return (c->s.r[VR_F] - c->s.r[VR_C] * v - c->s.r[VR_K] * x) / c->s.r[VR_M];
}

static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h) {
    const long n = h > 0.0 ? (long)ceil(h / MAX_SUBSTEP) : 0;
    const fmi2Real dt = n > 0 ? h / (fmi2Real)n : 0.0;
    fmi2Real x = c->s.r[VR_X], v = c->s.r[VR_V];
    long j;
    (void)t;
    for (j = 0; j < n; j++) {
        const fmi2Real k1x = v, k1v = accel(c, x, v);
        const fmi2Real k2x = v + 0.5 * dt * k1v, k2v = accel(c, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v);
        const fmi2Real k3x = v + 0.5 * dt * k2v, k3v = accel(c, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v);
        const fmi2Real k4x = v + dt * k3v, k4v = accel(c, x + dt * k3x, v + dt * k3v);
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    c->s.r[VR_X] = x;
    c->s.r[VR_V] = v;
    return fmi2OK;
}
