/* A minimal non-Python FMI 2.0 CS host: loads one or more FMUs' shared libraries with dlopen, holds them
 * all at once, runs them side by side (unconnected) and prints time and one output of each per step; at
 * the end it terminates and frees every instance, dlcloses every library and returns from main (exit
 * handlers and library destructors run as in any C/C++ tool). Used to show that cosim's pythonfmu FMUs run
 * outside a Python process when libpython is preloaded (LD_PRELOAD) and numpy is importable (PYTHONPATH).
 * usage: fmi_host [-r] LIB GUID RESOURCE_URI VR_OUT [LIB GUID RESOURCE_URI VR_OUT ...] STEPS STEP_SIZE
 *   -r: instantiate in the reverse of the load order (the last library loaded starts Python). */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define MAX_FMUS 64

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2ValueReference vr;
    fmi2DoStepTYPE *doStep;
    fmi2GetRealTYPE *getReal;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *freeInstance;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String cat,
                   fmi2String msg, ...) {
    (void)env; (void)cat;
    fprintf(stderr, "[%s:%d] %s\n", name, (int)status, msg);
}

static void *load(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) fprintf(stderr, "missing %s\n", name);
    return f;
}

static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

/* Instantiate and initialize FMU k (instance name fmu<k>); 0 on success. */
static int start(Fmu *f, int k, const char *guid, const char *uri) {
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)load(f->lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)load(f->lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)load(f->lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave =
        (fmi2ExitInitializationModeTYPE *)load(f->lib, "fmi2ExitInitializationMode");
    if (!instantiate || !setup || !enter || !leave) return 2;
    char name[32];
    snprintf(name, sizeof name, "fmu%d", k);
    f->c = instantiate(name, fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2False);
    if (!f->c) { fprintf(stderr, "%s: instantiate failed\n", name); return 1; }
    if (setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return 1;
    if (enter(f->c) > fmi2Warning || leave(f->c) > fmi2Warning) return 1;
    return 0;
}

int main(int argc, char **argv) {
    int reverse = argc > 1 && strcmp(argv[1], "-r") == 0;
    argv += reverse; argc -= reverse;
    if (argc < 7 || (argc - 3) % 4 != 0 || (argc - 3) / 4 > MAX_FMUS) {
        fprintf(stderr, "usage: fmi_host [-r] LIB GUID URI VR [LIB GUID URI VR ...] STEPS H\n");
        return 2;
    }
    int steps = atoi(argv[argc - 2]), n = (argc - 3) / 4;
    double h = atof(argv[argc - 1]), t = 0.0;
    Fmu fmus[MAX_FMUS] = {0};
    for (int k = 0; k < n; k++) {  /* load all first, as SSP tools do */
        char **a = argv + 1 + 4 * k;
        Fmu *f = &fmus[k];
        f->lib = dlopen(a[0], RTLD_NOW | RTLD_LOCAL);
        if (!f->lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
        f->vr = (fmi2ValueReference)atoi(a[3]);
        f->doStep = (fmi2DoStepTYPE *)load(f->lib, "fmi2DoStep");
        f->getReal = (fmi2GetRealTYPE *)load(f->lib, "fmi2GetReal");
        f->terminate = (fmi2TerminateTYPE *)load(f->lib, "fmi2Terminate");
        f->freeInstance = (fmi2FreeInstanceTYPE *)load(f->lib, "fmi2FreeInstance");
        if (!f->doStep || !f->getReal || !f->terminate || !f->freeInstance) return 2;
    }
    for (int i = 0; i < n; i++) {
        int k = reverse ? n - 1 - i : i;
        char **a = argv + 1 + 4 * k;
        int rc = start(&fmus[k], k, a[1], a[2]);
        if (rc) return rc;
    }
    for (int s = 0; s < steps; s++) {
        for (int k = 0; k < n; k++)
            if (fmus[k].doStep(fmus[k].c, t, h, fmi2True) > fmi2Warning) {
                fprintf(stderr, "fmu%d: doStep failed\n", k);
                return 1;
            }
        t += h;
        printf("%.17g", t);
        for (int k = 0; k < n; k++) {
            double y = 0.0;
            if (fmus[k].getReal(fmus[k].c, &fmus[k].vr, 1, &y) > fmi2Warning) return 1;
            printf(" %.17g", y);
        }
        printf("\n");
    }
    for (int k = 0; k < n; k++) {
        fmus[k].terminate(fmus[k].c);
        fmus[k].freeInstance(fmus[k].c);
    }
    for (int k = 0; k < n; k++) dlclose(fmus[k].lib);
    return 0;
}
