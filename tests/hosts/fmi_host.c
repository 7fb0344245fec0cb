/* A minimal non-Python FMI 2.0 CS host: loads an FMU's shared library with dlopen, runs it and prints
 * one output per step. Used to show that cosim's pythonfmu FMUs run outside a Python process when
 * libpython is preloaded (LD_PRELOAD) and numpy is importable (PYTHONPATH).
 * usage: fmi_host LIB.so GUID RESOURCE_URI VR_OUT STEPS STEP_SIZE */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String cat,
                   fmi2String msg, ...) {
    (void)env; (void)cat;
    fprintf(stderr, "[%s:%d] %s\n", name, (int)status, msg);
}

#define LOAD(T, f) T f = (T)dlsym(lib, #f); if (!f) { fprintf(stderr, "missing %s\n", #f); return 2; }

int main(int argc, char **argv) {
    if (argc != 7) { fprintf(stderr, "usage: %s LIB GUID URI VR STEPS H\n", argv[0]); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
    fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[4]);
    int steps = atoi(argv[5]);
    double h = atof(argv[6]), t = 0.0, y = 0.0;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return 1;
    if (fmi2EnterInitializationMode(c) > fmi2Warning || fmi2ExitInitializationMode(c) > fmi2Warning) return 1;
    for (int k = 0; k < steps; k++) {
        if (fmi2DoStep(c, t, h, fmi2True) > fmi2Warning) { fprintf(stderr, "doStep failed\n"); return 1; }
        t += h;
        if (fmi2GetReal(c, &vr, 1, &y) > fmi2Warning) return 1;
        printf("%.17g %.17g\n", t, y);
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
