/* cfail3: an FMI 3.0 Co-Simulation integrator x' = u (exact for the held input, x(t+h) = x + u h) whose
 * fmi3DoStep fails on purpose for steps ending after fault_time (s), as parameter mode says: 1 answers
 * fmi3Discard, 2 logs an error and answers fmi3Error, 3 sets terminateSimulation after half the step,
 * 4 returns early (earlyReturn) after half the step (lastSuccessfulTime t + h/2, x integrated to there).
 * For the compiled loop's FMI 3.0 error paths (tests/test_fastloop_fmi3.py). Value references (from 1, r[vr - 1]):
 * 1 time, 2 u, 3 x, 4 fault_time, 5 mode. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

typedef struct {
    double r[5];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Model;

typedef struct { double r[5]; } State;

static void say(Model *m, fmi3Status status, const char *msg) {
    if (m->log) m->log(m->env, status, status == fmi3Error ? "logStatusError" : "logEvents", msg);
}

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean on, size_t n, const fmi3String c[]) {
    (void)inst; (void)on; (void)n; (void)c;
    return fmi3OK;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
        fmi3Boolean visible, fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean early,
        const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
        fmi3IntermediateUpdateCallback update) {
    Model *m;
    (void)name; (void)resources; (void)visible; (void)logging; (void)eventMode; (void)early; (void)req;
    (void)nreq; (void)update;
    if (strcmp(token, "{5b0c7f0e-3c1a-4f4e-9d7a-cf0a1f3e0003}") != 0) return NULL;
    m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->r[3] = 1.0;
    m->env = env;
    m->log = log;
    return m;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance inst) { free(inst); }

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean tolDef, fmi3Float64 tol,
        fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Model *)inst)->r[0] = start;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) { (void)inst; return fmi3OK; }
FMI3_Export fmi3Status fmi3Terminate(fmi3Instance inst) { (void)inst; return fmi3OK; }

FMI3_Export fmi3Status fmi3Reset(fmi3Instance inst) {
    Model *m = inst;
    memset(m->r, 0, sizeof(m->r));
    m->r[3] = 1.0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                      fmi3Float64 v[], size_t nv) {
    Model *m = inst;
    size_t i;
    if (nv != nvr) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] < 1 || vr[i] > 5) return fmi3Error;
        v[i] = m->r[vr[i] - 1];
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                      const fmi3Float64 v[], size_t nv) {
    Model *m = inst;
    size_t i;
    if (nv != nvr) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] < 2 || vr[i] > 5) return fmi3Error;
        m->r[vr[i] - 1] = v[i];
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noPrior,
        fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Model *m = inst;
    int mode = (int)m->r[4];
    (void)noPrior;
    *event = fmi3False;
    *terminate = fmi3False;
    *early = fmi3False;
    if (t + h > m->r[3] * (1.0 + 1e-12) && mode > 0) {
        if (mode == 1) { say(m, fmi3Discard, "step discarded on purpose"); *last = t; return fmi3Discard; }
        if (mode == 2) { say(m, fmi3Error, "step failed on purpose"); *last = t; return fmi3Error; }
        m->r[2] += m->r[1] * (0.5 * h);
        m->r[0] = t + 0.5 * h;
        *last = m->r[0];
        if (mode == 3) *terminate = fmi3True; else *early = fmi3True;
        return fmi3OK;
    }
    m->r[2] += m->r[1] * h;
    m->r[0] = t + h;
    *last = m->r[0];
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState *state) {
    State *s = *state ? *state : malloc(sizeof(State));
    if (!s) return fmi3Error;
    memcpy(s->r, ((Model *)inst)->r, sizeof(s->r));
    *state = s;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state) {
    memcpy(((Model *)inst)->r, ((State *)state)->r, sizeof(((State *)state)->r));
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState *state) {
    (void)inst;
    free(*state);
    *state = NULL;
    return fmi3OK;
}
