/* cosim native FMU template, FMI 3.0 Co-Simulation: the FMI 3.0 API over the model core of template.c.
 *
 * codegen.generate(..., fmi=3) assembles: the unit's tables, the PRELUDE below (FMI 3.0 headers, and the
 * FMI 2.0 type names the shared core of template.c is written in, mapped onto FMI 3.0), the core of
 * template.c (everything before its "FMI 2.0 API" marker: model struct, integrators, tables, checks) and
 * the API below. Same arithmetic as the FMI 2.0 build, call for call.
 *
 * Value references, numbered from 1 (OMSimulator reads dependencies as one-based indices and refuses 0): Reals
 * 1 .. CS_NR (as in FMI 2.0), Strings CS_NR+1 .. CS_NR+CS_NS (FMI 3.0 value references are unique across
 * types), the independent variable time CS_NR+CS_NS+1. No event mode, no
 * clocks, no arrays, no early return; every unsupported function logs why and returns fmi3Error.
 */
/* ==== PRELUDE ==== */
#include "fmi3Functions.h"

typedef fmi3Status fmi2Status;
#define fmi2OK fmi3OK
#define fmi2Warning fmi3Warning
#define fmi2Discard fmi3Discard
#define fmi2Error fmi3Error
#define fmi2Fatal fmi3Fatal

/* The core logs through cb.logger(cb.componentEnvironment, name, status, category, fmt, ...): here that is
 * cs3_logger with the callbacks themselves as environment, forwarding to the importer's logMessage. */
typedef struct cs_callbacks {
    void (*logger)(void *env, const char *instance, fmi3Status status, const char *category, const char *fmt, ...);
    void *componentEnvironment;
    fmi3LogMessageCallback logMessage;
    fmi3InstanceEnvironment instanceEnvironment;
} fmi2CallbackFunctions;

/* ==== FMI 3.0 API ==== */
#define CS_VR_STRING0 ((unsigned)CS_NR + 1u)
#define CS_VR_TIME ((unsigned)(CS_NR + CS_NS) + 1u)

static void cs3_logger(void *env, const char *instance, fmi3Status status, const char *category, const char *fmt,
                       ...) {
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)env;
    char msg[2048];
    va_list ap;
    (void)instance;
    if (!cb || !cb->logMessage) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    cb->logMessage(cb->instanceEnvironment, status, category, msg);
}

#define CS_GET(c) Model *M = (Model *)(c); if (!M || M->magic != CS_MAGIC) return fmi3Error
#define CS_COUNT(M, fn, nvr, nValues) \
    CS_CHECK(M, (nValues) == (nvr), fn ": %zu values for %zu scalar variables", (size_t)(nValues), (size_t)(nvr))

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[]) {
    CS_GET(instance);
    (void)nCategories; (void)categories;
    M->logging = loggingOn ? 1 : 0;
    return fmi3OK;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                                      fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(env, fmi3Error, "logStatusError", CS_MODEL_NAME " supports Co-Simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(env, fmi3Error, "logStatusError", CS_MODEL_NAME " supports Co-Simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    Model *M;
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, CS_GUID) != 0) {
        if (logMessage) {
            char msg[512];
            snprintf(msg, sizeof msg, "%s: wrong instantiationToken %s (expected %s)", CS_MODEL_NAME,
                     instantiationToken ? instantiationToken : "(null)", CS_GUID);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", msg);
        }
        return NULL;
    }
    if (eventModeUsed) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   CS_MODEL_NAME " has no event mode (hasEventMode=false)");
        return NULL;
    }
    M = (Model *)calloc(1, sizeof(Model));
    if (!M) return NULL;
    M->magic = CS_MAGIC;
    M->cb.logger = logMessage ? cs3_logger : NULL;
    M->cb.componentEnvironment = &M->cb;
    M->cb.logMessage = logMessage;
    M->cb.instanceEnvironment = instanceEnvironment;
    M->logging = loggingOn ? 1 : 0;
    snprintf(M->name, sizeof M->name, "%s", instanceName ? instanceName : "");
    snprintf(M->resources, sizeof M->resources, "%s", resourcePath ? resourcePath : "");
    {   /* the core expects the folder without a trailing separator (FMI 3.0 passes one) */
        size_t n = strlen(M->resources);
        while (n > 1 && M->resources[n - 1] == '/') M->resources[--n] = 0;
    }
    cs_reset_values(M);
    return M;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) {
    Model *M = (Model *)instance;
    if (!M || M->magic != CS_MAGIC) return;
    cs_free_tables(M);
    M->magic = 0;
    free(M);
}

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    CS_GET(instance);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CS_CHECK(M, M->phase == CS_INSTANTIATED, "fmi3EnterInitializationMode: only allowed after instantiation");
    CS_CHECK(M, isfinite(startTime), "fmi3EnterInitializationMode: start time %g is not finite", startTime);
    M->time = startTime;
    M->phase = CS_INIT_MODE;
    M->valid = 0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CS_GET(instance);
    return cs_exit_initialization(M, "fmi3ExitInitializationMode");
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    CS_GET(instance);
    M->phase = CS_TERMINATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    CS_GET(instance);
    cs_reset_values(M);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                      fmi3Float64 values[], size_t nValues) {
    size_t i;
    CS_GET(instance);
    if (nvr == 0) return fmi3OK;
    CS_COUNT(M, "fmi3GetFloat64", nvr, nValues);
    CS_CHECK(M, vr && values, "fmi3GetFloat64: null argument");
    for (i = 0; i < nvr; i++) {
        if (vr[i] == CS_VR_TIME) values[i] = M->time;
        else if (cs_get_reals(M, &vr[i], 1, &values[i], "fmi3GetFloat64") != fmi3OK) return fmi3Error;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                      const fmi3Float64 values[], size_t nValues) {
    size_t i;
    CS_GET(instance);
    if (nvr == 0) return fmi3OK;
    CS_COUNT(M, "fmi3SetFloat64", nvr, nValues);
    CS_CHECK(M, vr != NULL, "fmi3SetFloat64: null argument");
    for (i = 0; i < nvr; i++) CS_CHECK(M, vr[i] != CS_VR_TIME, "fmi3SetFloat64: time is independent and cannot be set");
    return cs_set_reals(M, vr, nvr, values, "fmi3SetFloat64");
}

FMI3_Export fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                     fmi3String values[], size_t nValues) {
    CS_GET(instance);
    if (nvr == 0) return fmi3OK;
    CS_COUNT(M, "fmi3GetString", nvr, nValues);
    return cs_get_strings(M, vr, nvr, CS_VR_STRING0, values, "fmi3GetString");
}

FMI3_Export fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                     const fmi3String values[], size_t nValues) {
    CS_GET(instance);
    if (nvr == 0) return fmi3OK;
    CS_COUNT(M, "fmi3SetString", nvr, nValues);
    return cs_set_strings(M, vr, nvr, CS_VR_STRING0, values, "fmi3SetString");
}

#define CS3_NO_TYPE(fn, T, what) \
    FMI3_Export fmi3Status fn(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, T values[], \
                              size_t nValues) { \
        CS_GET(instance); (void)vr; (void)values; (void)nValues; if (nvr == 0) return fmi3OK; \
        cs_log(M, fmi3Error, #fn ": %s has no " what " variables", CS_MODEL_NAME); return fmi3Error; }
CS3_NO_TYPE(fmi3GetFloat32, fmi3Float32, "Float32")
CS3_NO_TYPE(fmi3GetInt8, fmi3Int8, "Int8")
CS3_NO_TYPE(fmi3GetUInt8, fmi3UInt8, "UInt8")
CS3_NO_TYPE(fmi3GetInt16, fmi3Int16, "Int16")
CS3_NO_TYPE(fmi3GetUInt16, fmi3UInt16, "UInt16")
CS3_NO_TYPE(fmi3GetInt32, fmi3Int32, "Int32")
CS3_NO_TYPE(fmi3GetUInt32, fmi3UInt32, "UInt32")
CS3_NO_TYPE(fmi3GetInt64, fmi3Int64, "Int64")
CS3_NO_TYPE(fmi3GetUInt64, fmi3UInt64, "UInt64")
CS3_NO_TYPE(fmi3GetBoolean, fmi3Boolean, "Boolean")
CS3_NO_TYPE(fmi3SetFloat32, const fmi3Float32, "Float32")
CS3_NO_TYPE(fmi3SetInt8, const fmi3Int8, "Int8")
CS3_NO_TYPE(fmi3SetUInt8, const fmi3UInt8, "UInt8")
CS3_NO_TYPE(fmi3SetInt16, const fmi3Int16, "Int16")
CS3_NO_TYPE(fmi3SetUInt16, const fmi3UInt16, "UInt16")
CS3_NO_TYPE(fmi3SetInt32, const fmi3Int32, "Int32")
CS3_NO_TYPE(fmi3SetUInt32, const fmi3UInt32, "UInt32")
CS3_NO_TYPE(fmi3SetInt64, const fmi3Int64, "Int64")
CS3_NO_TYPE(fmi3SetUInt64, const fmi3UInt64, "UInt64")
CS3_NO_TYPE(fmi3SetBoolean, const fmi3Boolean, "Boolean")

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                     size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    CS_GET(instance); (void)vr; (void)valueSizes; (void)values; (void)nValues;
    if (nvr == 0) return fmi3OK;
    cs_log(M, fmi3Error, "fmi3GetBinary: %s has no Binary variables", CS_MODEL_NAME);
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                     const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    CS_GET(instance); (void)vr; (void)valueSizes; (void)values; (void)nValues;
    if (nvr == 0) return fmi3OK;
    cs_log(M, fmi3Error, "fmi3SetBinary: %s has no Binary variables", CS_MODEL_NAME);
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    fmi3Clock values[]) {
    CS_GET(instance); (void)vr; (void)values;
    if (nvr == 0) return fmi3OK;
    cs_log(M, fmi3Error, "fmi3GetClock: %s has no clocks", CS_MODEL_NAME);
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Clock values[]) {
    CS_GET(instance); (void)vr; (void)values;
    if (nvr == 0) return fmi3OK;
    cs_log(M, fmi3Error, "fmi3SetClock: %s has no clocks", CS_MODEL_NAME);
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    CS_GET(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    CS_CHECK(M, eventHandlingNeeded && terminateSimulation && earlyReturn && lastSuccessfulTime,
             "fmi3DoStep: null argument");
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    status = cs_do_step(M, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    *lastSuccessfulTime = M->time;
    return status;
}

/* ------------------------------------------------------------------ FMU state (template.c's cs_state_*) */
FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    CS_GET(instance);
    return cs_state_get(M, state, "fmi3GetFMUState");
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    CS_GET(instance);
    return cs_state_set(M, state, "fmi3SetFMUState");
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    CS_GET(instance);
    cs_state_free(state);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    CS_GET(instance); (void)state;
    return cs_state_size(M, size, "fmi3SerializedFMUStateSize");
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte serializedState[],
                                             size_t size) {
    CS_GET(instance);
    return cs_state_serialize(M, state, serializedState, size, "fmi3SerializeFMUState");
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *state) {
    CS_GET(instance);
    return cs_state_deserialize(M, serializedState, size, state, "fmi3DeserializeFMUState");
}

/* ------------------------------------------------------------------ not supported: logged, fmi3Error */
#define CS3_UNSUPPORTED(name, why, ...) \
    FMI3_Export fmi3Status name(fmi3Instance instance, __VA_ARGS__) { \
        CS_GET(instance); cs_log(M, fmi3Error, #name ": not supported (" why ")"); return fmi3Error; }
#define CS3_UNSUPPORTED0(name, why) \
    FMI3_Export fmi3Status name(fmi3Instance instance) { \
        CS_GET(instance); cs_log(M, fmi3Error, #name ": not supported (" why ")"); return fmi3Error; }

CS3_UNSUPPORTED0(fmi3EnterEventMode, "no event mode")
CS3_UNSUPPORTED0(fmi3EnterConfigurationMode, "no structural parameters")
CS3_UNSUPPORTED0(fmi3ExitConfigurationMode, "no structural parameters")
CS3_UNSUPPORTED0(fmi3EnterContinuousTimeMode, "Co-Simulation only")
CS3_UNSUPPORTED0(fmi3EnterStepMode, "no event mode")
CS3_UNSUPPORTED(fmi3GetNumberOfVariableDependencies, "dependencies are in the model description",
                fmi3ValueReference vr, size_t *n)
CS3_UNSUPPORTED(fmi3GetVariableDependencies, "dependencies are in the model description",
                fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t n)
CS3_UNSUPPORTED(fmi3GetDirectionalDerivative, "providesDirectionalDerivatives=false",
                const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[],
                size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSens)
CS3_UNSUPPORTED(fmi3GetAdjointDerivative, "providesAdjointDerivatives=false",
                const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[],
                size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSens)
CS3_UNSUPPORTED(fmi3GetIntervalDecimal, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
CS3_UNSUPPORTED(fmi3GetIntervalFraction, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
CS3_UNSUPPORTED(fmi3GetShiftDecimal, "no clocks", const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
CS3_UNSUPPORTED(fmi3GetShiftFraction, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
CS3_UNSUPPORTED(fmi3SetIntervalDecimal, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                const fmi3Float64 intervals[])
CS3_UNSUPPORTED(fmi3SetIntervalFraction, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
CS3_UNSUPPORTED(fmi3SetShiftDecimal, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                const fmi3Float64 shifts[])
CS3_UNSUPPORTED(fmi3SetShiftFraction, "no clocks", const fmi3ValueReference vr[], size_t nvr,
                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
CS3_UNSUPPORTED0(fmi3EvaluateDiscreteStates, "no discrete states")
CS3_UNSUPPORTED(fmi3UpdateDiscreteStates, "no event mode", fmi3Boolean *discreteStatesNeedUpdate,
                fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                fmi3Float64 *nextEventTime)
CS3_UNSUPPORTED(fmi3CompletedIntegratorStep, "Co-Simulation only", fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
CS3_UNSUPPORTED(fmi3SetTime, "Co-Simulation only", fmi3Float64 time)
CS3_UNSUPPORTED(fmi3SetContinuousStates, "Co-Simulation only", const fmi3Float64 states[], size_t n)
CS3_UNSUPPORTED(fmi3GetContinuousStateDerivatives, "Co-Simulation only", fmi3Float64 derivatives[], size_t n)
CS3_UNSUPPORTED(fmi3GetEventIndicators, "Co-Simulation only", fmi3Float64 eventIndicators[], size_t n)
CS3_UNSUPPORTED(fmi3GetContinuousStates, "Co-Simulation only", fmi3Float64 states[], size_t n)
CS3_UNSUPPORTED(fmi3GetNominalsOfContinuousStates, "Co-Simulation only", fmi3Float64 nominals[], size_t n)
CS3_UNSUPPORTED(fmi3GetNumberOfEventIndicators, "Co-Simulation only", size_t *n)
CS3_UNSUPPORTED(fmi3GetNumberOfContinuousStates, "Co-Simulation only", size_t *n)
CS3_UNSUPPORTED(fmi3GetOutputDerivatives, "maxOutputDerivativeOrder=0", const fmi3ValueReference vr[], size_t nvr,
                const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
CS3_UNSUPPORTED(fmi3ActivateModelPartition, "Co-Simulation only", fmi3ValueReference clockReference,
                fmi3Float64 activationTime)
