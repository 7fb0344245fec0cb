/* A hand-written FMI 2.0 Model Exchange FMU for tests/test_model_exchange.py (step and input events).
 *
 * x' = u (u: continuous input). Step event: fmi2CompletedIntegratorStep asks for an event whenever
 * x >= 1; the event iteration wraps x -= 1 and counts the wrap in n, so y = x + n = integral of u exactly,
 * whenever the step events happen. Event indicator z = u - 1.5: when the master's new u crosses 1.5 the
 * sign changes at a communication point (an input event); the event counts it in flips.
 * Value references: 0 u, 1 x, 2 der(x), 3 y, 4 n (Integer), 5 flips (Integer).
 */
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef int fmi2Status;
typedef struct { int newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged,
                 valuesOfContinuousStatesChanged, nextEventTimeDefined; double nextEventTime; } fmi2EventInfo;
typedef struct { double time, u, x; int n, flips, above; } Model;

#define EXPORT __attribute__((visibility("default")))

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT fmi2Component fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                                     const void *cb, int visible, int logging) {
    (void)name; (void)res; (void)cb; (void)visible; (void)logging;
    if (type != 0 || strcmp(guid, "{5e1f2b7c-0d1a-4c51-9f3e-7a6b2c1d0e01}") != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    m->u = 1.0;
    return m;
}
EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, int on, size_t n, const char *const cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return 0; }
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, int td, double tol, double t0, int sd, double stop) {
    (void)td; (void)tol; (void)sd; (void)stop; ((Model *)c)->time = t0; return 0; }
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c; m->above = m->u > 1.5; return 0; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { Model *m = c; memset(m, 0, sizeof *m); m->u = 1.0; return 0; }
EXPORT fmi2Status fmi2SetTime(fmi2Component c, double t) { ((Model *)c)->time = t; return 0; }
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const double x[], size_t nx) {
    if (nx != 1) return 3;
    ((Model *)c)->x = x[0];
    return 0;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, double x[], size_t nx) {
    if (nx != 1) return 3;
    x[0] = ((Model *)c)->x;
    return 0;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, double dx[], size_t nx) {
    if (nx != 1) return 3;
    dx[0] = ((Model *)c)->u;
    return 0;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, double x[], size_t nx) {
    (void)c;
    if (nx != 1) return 3;
    x[0] = 1.0;
    return 0;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, double z[], size_t nz) {
    if (nz != 1) return 3;
    z[0] = ((Model *)c)->u - 1.5;
    return 0;
}
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, int noSet, int *enter, int *term) {
    (void)noSet; *enter = ((Model *)c)->x >= 1.0; *term = 0; return 0; }
EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    Model *m = c;
    memset(e, 0, sizeof *e);
    if (m->x >= 1.0) { m->x -= 1.0; m->n += 1; e->valuesOfContinuousStatesChanged = 1; }
    if ((m->u > 1.5) != m->above) { m->above = m->u > 1.5; m->flips += 1; }
    return 0;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const unsigned vr[], size_t n, double v[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
            case 0: v[i] = m->u; break;
            case 1: v[i] = m->x; break;
            case 2: v[i] = m->u; break;
            case 3: v[i] = m->x + m->n; break;
            default: return 3;
        }
    }
    return 0;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const unsigned vr[], size_t n, const double v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 0) return 3; ((Model *)c)->u = v[i]; }
    return 0;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const unsigned vr[], size_t n, int v[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 4) v[i] = m->n; else if (vr[i] == 5) v[i] = m->flips; else return 3;
    }
    return 0;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const unsigned vr[], size_t n, const int v[]) {
    (void)c; (void)vr; (void)v; return n ? 3 : 0; }
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const unsigned vr[], size_t n, int v[]) {
    (void)c; (void)vr; (void)v; return n ? 3 : 0; }
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const unsigned vr[], size_t n, const int v[]) {
    (void)c; (void)vr; (void)v; return n ? 3 : 0; }
EXPORT fmi2Status fmi2GetString(fmi2Component c, const unsigned vr[], size_t n, const char *v[]) {
    (void)c; (void)vr; (void)v; return n ? 3 : 0; }
EXPORT fmi2Status fmi2SetString(fmi2Component c, const unsigned vr[], size_t n, const char *const v[]) {
    (void)c; (void)vr; (void)v; return n ? 3 : 0; }
