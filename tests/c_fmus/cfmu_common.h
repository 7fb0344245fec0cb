/*
 * cfmu_common.h - FMI 2.0 Co-Simulation API shared by the hand-written test FMUs.
 *
 * A model source file defines, before including this header:
 *   N_REALS, REAL_KINDS, REAL_STARTS, REAL_NAMES      Real variables (indexed by value reference)
 *   N_INTEGERS and, if > 0, INTEGER_KINDS, INTEGER_STARTS, INTEGER_NAMES
 *   CFMU_NO_OPTIONAL_FUNCTIONS  (optional) omit the optional FMI functions from the library, or else
 *   CFMU_CAN_GET_SET_STATE      1 if the FMU state functions really work, 0 if they return fmi2Error
 * and after including it implements the hooks model_update() and model_step().
 *
 * CFMU_GUID is passed by the build (-DCFMU_GUID="{...}") from the guid attribute of the
 * model's XML file, so the XML is the single source of truth and fmi2Instantiate checks it.
 */
#ifndef CFMU_COMMON_H
#define CFMU_COMMON_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef CFMU_GUID
#error "CFMU_GUID must be defined by the build (taken from the model's XML guid attribute)"
#endif

typedef enum { VAR_PARAMETER, VAR_INPUT, VAR_OUTPUT } VarKind;

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP, PHASE_TERMINATED } Phase;

/* Everything that fmi2GetFMUstate saves: variable values, time and the terminate request. */
typedef struct {
    fmi2Real r[N_REALS];
#if N_INTEGERS > 0
    fmi2Integer i[N_INTEGERS];
#endif
    fmi2Real time;
    fmi2Boolean terminated;
} State;

typedef struct {
    State s;
    Phase phase;
    fmi2Boolean loggingOn;
    fmi2CallbackFunctions cb;
    char *instanceName;
} Instance;

static const VarKind REAL_KIND[N_REALS] = REAL_KINDS;
static const fmi2Real REAL_START[N_REALS] = REAL_STARTS;
static const char *const REAL_NAME[N_REALS] = REAL_NAMES;
#if N_INTEGERS > 0
static const VarKind INTEGER_KIND[N_INTEGERS] = INTEGER_KINDS;
static const fmi2Integer INTEGER_START[N_INTEGERS] = INTEGER_STARTS;
static const char *const INTEGER_NAME[N_INTEGERS] = INTEGER_NAMES;
#endif

static const char *const LOG_CATEGORIES[] = {"logEvents", "logStatusDiscard", "logStatusError"};

/* Model hooks. model_update recomputes algebraic outputs after inputs changed; with
 * initializing != 0 it also (re)initializes the states from the parameters.
 * model_step advances from time t by h; on fmi2OK the caller sets time = t + h. */
static fmi2Status model_update(Instance *c, int initializing);
#ifdef CFMU_TERMINATE_HOOK
static fmi2Status model_terminate(Instance *c); /* the status fmi2Terminate returns */
#endif
static fmi2Status model_step(Instance *c, fmi2Real t, fmi2Real h);

/* Log through the environment's logger. Messages with status fmi2OK are only
 * reported when debug logging is on; warnings, discards and errors always are.
 * Messages never contain '%', so they are safe to pass as the logger's format. */
static void log_msg(const Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[512];
    va_list args;
    if (c->cb.logger == NULL || (status == fmi2OK && !c->loggingOn)) return;
    va_start(args, fmt);
    vsnprintf(buf, sizeof(buf), fmt, args);
    va_end(args);
    c->cb.logger(c->cb.componentEnvironment, c->instanceName, status, category, buf);
}

static fmi2Status fail(const Instance *c, const char *function, const char *reason) {
    log_msg(c, fmi2Error, "logStatusError", "%s: %s", function, reason);
    return fmi2Error;
}

static void set_start_values(Instance *c) {
    memset(&c->s, 0, sizeof(c->s));
    memcpy(c->s.r, REAL_START, sizeof(REAL_START));
#if N_INTEGERS > 0
    memcpy(c->s.i, INTEGER_START, sizeof(INTEGER_START));
#endif
}

/* Check that the value references exist and, when setting, that the variables are settable now. */
static fmi2Status check_access(const Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                               size_t n, const VarKind *kinds, const char *const *names, int setting) {
    size_t k;
    if (c->phase == PHASE_INSTANTIATED && !setting)
        return fail(c, function, "values are not available before initialization mode");
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= n) {
            log_msg(c, fmi2Error, "logStatusError", "%s: unknown value reference %u", function, (unsigned)vr[k]);
            return fmi2Error;
        }
        if (!setting) continue;
        if (kinds[vr[k]] == VAR_OUTPUT) {
            log_msg(c, fmi2Error, "logStatusError", "%s: output %s cannot be set", function, names[vr[k]]);
            return fmi2Error;
        }
        if (kinds[vr[k]] == VAR_PARAMETER && c->phase != PHASE_INSTANTIATED && c->phase != PHASE_INITIALIZATION) {
            log_msg(c, fmi2Error, "logStatusError", "%s: fixed parameter %s cannot be set after initialization",
                    function, names[vr[k]]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------- version and logging */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    size_t k, j, ncat = sizeof(LOG_CATEGORIES) / sizeof(LOG_CATEGORIES[0]);
    for (k = 0; k < nCategories; k++) {
        for (j = 0; j < ncat && strcmp(categories[k], LOG_CATEGORIES[j]) != 0; j++) {
        }
        if (j == ncat) {
            log_msg(inst, fmi2Error, "logStatusError", "fmi2SetDebugLogging: unknown log category %s", categories[k]);
            return fmi2Error;
        }
    }
    inst->loggingOn = loggingOn;
    return fmi2OK;
}

/* ---------------------------------------------------------------- life cycle */

#ifdef CFMU_ONCE_PER_PROCESS
/* canBeInstantiatedOnlyOncePerProcess="true": the model keeps its state in this process (as embedded code with
 * globals does), so a second live instance would corrupt the first; it aborts the process instead. */
static int cfmu_live_instances = 0;
#endif

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    Instance tmp;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    memset(&tmp, 0, sizeof(tmp));
    tmp.cb = *functions;
    tmp.instanceName = (char *)(instanceName != NULL ? instanceName : "?");
    if (instanceName == NULL || instanceName[0] == '\0') {
        fail(&tmp, "fmi2Instantiate", "missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        fail(&tmp, "fmi2Instantiate", "only Co-Simulation is supported");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, CFMU_GUID) != 0) {
        fail(&tmp, "fmi2Instantiate", "GUID does not match the modelDescription.xml this binary was built with");
        return NULL;
    }
#ifdef CFMU_ONCE_PER_PROCESS
    if (cfmu_live_instances > 0) {
        fprintf(stderr, "%s: second instance in one process (canBeInstantiatedOnlyOncePerProcess): abort\n",
                instanceName);
        abort();
    }
#endif
    c = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (c == NULL) return NULL;
#ifdef CFMU_ONCE_PER_PROCESS
    cfmu_live_instances++;
#endif
    *c = tmp;
    c->instanceName = (char *)functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (c->instanceName == NULL) {
        functions->freeMemory(c);
        return NULL;
    }
    strcpy(c->instanceName, instanceName);
    c->loggingOn = loggingOn;
    c->phase = PHASE_INSTANTIATED;
    set_start_values(c);
    log_msg(c, fmi2OK, "logEvents", "fmi2Instantiate: instance created");
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst == NULL) return;
#ifdef CFMU_ONCE_PER_PROCESS
    cfmu_live_instances--;
#endif
    inst->cb.freeMemory(inst->instanceName);
    inst->cb.freeMemory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (inst->phase != PHASE_INSTANTIATED) return fail(inst, "fmi2SetupExperiment", "only allowed after instantiation");
    inst->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst->phase != PHASE_INSTANTIATED) return fail(inst, "fmi2EnterInitializationMode", "wrong phase");
    inst->phase = PHASE_INITIALIZATION;
    return model_update(inst, 1);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    fmi2Status status;
    if (inst->phase != PHASE_INITIALIZATION) return fail(inst, "fmi2ExitInitializationMode", "wrong phase");
    status = model_update(inst, 1);
    if (status <= fmi2Warning) inst->phase = PHASE_STEP;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst->phase != PHASE_INITIALIZATION && inst->phase != PHASE_STEP)
        return fail(inst, "fmi2Terminate", "wrong phase");
    inst->phase = PHASE_TERMINATED;
#ifdef CFMU_TERMINATE_HOOK
    return model_terminate(inst);
#else
    return fmi2OK;
#endif
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    inst->phase = PHASE_INSTANTIATED;
    set_start_values(inst);
    return fmi2OK;
}

/* ---------------------------------------------------------------- variable access */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (check_access(inst, "fmi2GetReal", vr, nvr, N_REALS, REAL_KIND, REAL_NAME, 0) != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = inst->s.r[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (check_access(inst, "fmi2SetReal", vr, nvr, N_REALS, REAL_KIND, REAL_NAME, 1) != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) inst->s.r[vr[k]] = value[k];
    if (inst->phase == PHASE_INSTANTIATED) return fmi2OK;
    return model_update(inst, inst->phase == PHASE_INITIALIZATION);
}

#if N_INTEGERS > 0
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (check_access(inst, "fmi2GetInteger", vr, nvr, N_INTEGERS, INTEGER_KIND, INTEGER_NAME, 0) != fmi2OK)
        return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = inst->s.i[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    size_t k;
    if (check_access(inst, "fmi2SetInteger", vr, nvr, N_INTEGERS, INTEGER_KIND, INTEGER_NAME, 1) != fmi2OK)
        return fmi2Error;
    for (k = 0; k < nvr; k++) inst->s.i[vr[k]] = value[k];
    if (inst->phase == PHASE_INSTANTIATED) return fmi2OK;
    return model_update(inst, inst->phase == PHASE_INITIALIZATION);
}
#else
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2GetInteger", "the model has no Integer variables");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2SetInteger", "the model has no Integer variables");
}
#endif

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2GetBoolean", "the model has no Boolean variables");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2SetBoolean", "the model has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2GetString", "the model has no String variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2SetString", "the model has no String variables");
}

/* ---------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = (Instance *)c;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst->phase != PHASE_STEP) return fail(inst, "fmi2DoStep", "wrong phase");
    if (inst->s.terminated) return fail(inst, "fmi2DoStep", "the FMU has requested termination");
    if (communicationStepSize < 0.0) return fail(inst, "fmi2DoStep", "negative communication step size");
    status = model_step(inst, currentCommunicationPoint, communicationStepSize);
    if (status == fmi2OK) inst->s.time = currentCommunicationPoint + communicationStepSize;
    return status;
}

/* ---------------------------------------------------------------- optional functions */
#ifndef CFMU_NO_OPTIONAL_FUNCTIONS

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!CFMU_CAN_GET_SET_STATE) return fail(inst, "fmi2GetFMUstate", "not supported (canGetAndSetFMUstate=false)");
    if (*FMUstate == NULL) *FMUstate = inst->cb.allocateMemory(1, sizeof(State));
    if (*FMUstate == NULL) return fail(inst, "fmi2GetFMUstate", "out of memory");
    memcpy(*FMUstate, &inst->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *inst = (Instance *)c;
    if (!CFMU_CAN_GET_SET_STATE) return fail(inst, "fmi2SetFMUstate", "not supported (canGetAndSetFMUstate=false)");
    if (FMUstate == NULL) return fail(inst, "fmi2SetFMUstate", "null FMU state");
    memcpy(&inst->s, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!CFMU_CAN_GET_SET_STATE) return fail(inst, "fmi2FreeFMUstate", "not supported (canGetAndSetFMUstate=false)");
    inst->cb.freeMemory(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Instance *inst = (Instance *)c;
    (void)FMUstate;
    if (!CFMU_CAN_GET_SET_STATE) return fail(inst, "fmi2SerializedFMUstateSize", "not supported");
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Instance *inst = (Instance *)c;
    if (!CFMU_CAN_GET_SET_STATE) return fail(inst, "fmi2SerializeFMUstate", "not supported");
    if (size != sizeof(State)) return fail(inst, "fmi2SerializeFMUstate", "wrong buffer size");
    memcpy(serializedState, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!CFMU_CAN_GET_SET_STATE) return fail(inst, "fmi2DeSerializeFMUstate", "not supported");
    if (size != sizeof(State)) return fail(inst, "fmi2DeSerializeFMUstate", "wrong serialized state size");
    if (*FMUstate == NULL) *FMUstate = inst->cb.allocateMemory(1, sizeof(State));
    if (*FMUstate == NULL) return fail(inst, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(*FMUstate, serializedState, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail((Instance *)c, "fmi2GetDirectionalDerivative", "not supported (providesDirectionalDerivative=false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail((Instance *)c, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail((Instance *)c, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return fail((Instance *)c, "fmi2CancelStep", "not supported (canRunAsynchronuously=false)");
}

/* fmi2DoStep is synchronous, so only the time and the terminate request are meaningful;
 * other status kinds return fmi2Discard ("cannot provide the status") as the standard allows. */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    log_msg((Instance *)c, fmi2Discard, "logStatusDiscard", "fmi2GetStatus: no asynchronous step status");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (s != fmi2LastSuccessfulTime) {
        log_msg(inst, fmi2Discard, "logStatusDiscard", "fmi2GetRealStatus: unsupported status kind");
        return fmi2Discard;
    }
    *value = inst->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    log_msg((Instance *)c, fmi2Discard, "logStatusDiscard", "fmi2GetIntegerStatus: unsupported status kind");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = (Instance *)c;
    if (s != fmi2Terminated) {
        log_msg(inst, fmi2Discard, "logStatusDiscard", "fmi2GetBooleanStatus: unsupported status kind");
        return fmi2Discard;
    }
    *value = inst->s.terminated;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    log_msg((Instance *)c, fmi2Discard, "logStatusDiscard", "fmi2GetStringStatus: unsupported status kind");
    return fmi2Discard;
}

#endif /* CFMU_NO_OPTIONAL_FUNCTIONS */
#endif /* CFMU_COMMON_H */
