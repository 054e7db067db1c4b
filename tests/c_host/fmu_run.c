/*
 * A small FMI 2.0 co-simulation host for linux64 and win64 alike (cc, or MinGW-w64 and run
 * under Wine): load the FMU's binary, set values, step, print outputs, save and restore a
 * serialized state, and check that a bad step is refused.
 *
 *   fmu_run DIR MODEL GUID STEPS H [VR=VALUE ...] [@VR ...]
 *
 * DIR: the extracted FMU (a Linux path: under Windows it is reached as Z:DIR). VR=VALUE:
 * set before initialization; @VR: print that variable after the steps. Environment:
 * STATE_IN=FILE: before stepping, deserialize FILE and set it (the steps continue from its
 * time); STATE_OUT=FILE: after stepping, serialize the state into FILE.
 * Prints "values v..." (%.17g), "time t", "bad_step_status s"; exit 0 unless a call failed.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
#define LIBRARY(dir, model, buf) snprintf(buf, sizeof buf, "Z:%s\\binaries\\win64\\%s.dll", dir, model)
#define RESOURCES(dir, buf) snprintf(buf, sizeof buf, "file:///Z:%s/resources", dir)
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *symbol(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
#else
#include <dlfcn.h>
#define LIBRARY(dir, model, buf) snprintf(buf, sizeof buf, "%s/binaries/linux64/%s.so", dir, model)
#define RESOURCES(dir, buf) snprintf(buf, sizeof buf, "file://%s/resources", dir)
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(void *lib, const char *name) { return dlsym(lib, name); }
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    (void)category;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, name, message);
}

#define LOAD(name)                                                    \
    name##TYPE *name = (name##TYPE *)symbol(lib, #name);              \
    if (!name) {                                                      \
        fprintf(stderr, "missing %s\n", #name);                       \
        return 2;                                                     \
    }
#define CHECK(call)                                                   \
    if ((call) != fmi2OK) {                                           \
        fprintf(stderr, "failed: %s\n", #call);                       \
        return 3;                                                     \
    }

int main(int argc, char **argv)
{
    char path[4096], uri[4096];
    fmi2ValueReference outs[256];
    size_t n_out = 0;
    if (argc < 6) {
        fprintf(stderr, "usage: %s DIR MODEL GUID STEPS H [VR=VALUE ...] [@VR ...]\n", argv[0]);
        return 2;
    }
    long steps = atol(argv[4]);
    double h = atof(argv[5]), t = 0.0;
    LIBRARY(argv[1], argv[2], path);
    RESOURCES(argv[1], uri);
    void *lib = open_library(path);
    if (!lib) {
        fprintf(stderr, "cannot load %s\n", path);
        return 2;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2SetReal) LOAD(fmi2GetReal)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate)
    LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate)
    LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2GetRealStatus)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("run", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 3;
    }
    CHECK(fmi2SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0));
    for (int i = 6; i < argc; i++) {
        if (argv[i][0] == '@') {
            outs[n_out++] = (fmi2ValueReference)atoi(argv[i] + 1);
        } else {
            fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[i]);
            const char *eq = strchr(argv[i], '=');
            fmi2Real value = eq ? atof(eq + 1) : 0.0;
            CHECK(fmi2SetReal(c, &vr, 1, &value));
        }
    }
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2ExitInitializationMode(c));
    if (getenv("STATE_IN")) { /* a serialized state, from this platform or another */
        FILE *f = fopen(getenv("STATE_IN"), "rb");
        static char bytes[1 << 16];
        size_t size;
        fmi2FMUstate state = NULL;
        if (!f)
            return 4;
        size = fread(bytes, 1, sizeof bytes, f);
        fclose(f);
        CHECK(fmi2DeSerializeFMUstate(c, bytes, size, &state));
        CHECK(fmi2SetFMUstate(c, state));
        CHECK(fmi2FreeFMUstate(c, &state));
        CHECK(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t));
    }
    for (long k = 0; k < steps; k++) {
        CHECK(fmi2DoStep(c, t, h, fmi2True));
        t += h;
    }
    if (n_out) {
        fmi2Real values[256];
        CHECK(fmi2GetReal(c, outs, n_out, values));
        printf("values");
        for (size_t i = 0; i < n_out; i++)
            printf(" %.17g", values[i]);
        printf("\n");
    }
    printf("time %.17g\n", t);
    if (getenv("STATE_OUT")) {
        fmi2FMUstate state = NULL;
        size_t size;
        static char bytes[1 << 16];
        FILE *f = fopen(getenv("STATE_OUT"), "wb");
        CHECK(fmi2GetFMUstate(c, &state));
        CHECK(fmi2SerializedFMUstateSize(c, state, &size));
        if (!f || size > sizeof bytes)
            return 4;
        CHECK(fmi2SerializeFMUstate(c, state, bytes, size));
        fwrite(bytes, 1, size, f);
        fclose(f);
        CHECK(fmi2FreeFMUstate(c, &state));
    }
    printf("bad_step_status %d\n", (int)fmi2DoStep(c, t, -1.0, fmi2True));
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
