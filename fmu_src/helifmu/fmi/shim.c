/*
 * Status shim for pythonfmu 0.7.0 FMUs.
 *
 * pythonfmu's binary returns fmi2OK unless Python raises, and a Python exception gives
 * fmi2Fatal and leaves the instance broken. The project's slaves never raise: on bad input
 * they log a message (naming the variable and the rule) with status fmi2Error and return.
 * This library is the FMU's binary: it loads pythonfmu's library from the same folder
 * (pythonfmu-export.so / .dll), forwards every FMI call, and returns fmi2Error from a call
 * during which the slave logged an error. pythonfmu always logs to the shim; the shim passes
 * warnings and errors to the host always, other messages when logging is on.
 */
#ifdef _WIN32
#include <windows.h>
#else
#define _GNU_SOURCE
#include <dlfcn.h>
#endif
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#define INNER_LIBRARY "pythonfmu-export.dll"
#else
#define INNER_LIBRARY "pythonfmu-export.so"
#endif


typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions outer;   /* the host's callbacks */
    fmi2CallbackFunctions wrapped; /* given to pythonfmu: our logger, our environment */
    int model_error;               /* the slave logged an error during the current call */
    fmi2Boolean logging_on;        /* the host's fmi2Instantiate / fmi2SetDebugLogging */
} Shim;

#define FMI2_FUNCTIONS(X) \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) \
    X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) \
    X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define DECLARE(name) static name##TYPE *p_##name;
FMI2_FUNCTIONS(DECLARE)

static int loaded;

static void *find_symbol(void *lib, const char *name)
{
#ifdef _WIN32
    return (void *)GetProcAddress((HMODULE)lib, name);
#else
    return dlsym(lib, name);
#endif
}

#ifndef _WIN32
/* pythonfmu 0.7.0 keeps its interpreter state in a static std::shared_ptr. At process exit
 * the static destructor frees it first, then the library's destructor function resets the
 * freed pointer: a use after free (valgrind shows it; "corrupted double-linked list" was
 * seen once at exit). pythonfmu's library cannot be unloaded (it has unique symbols), so
 * the shim releases the state itself at exit, before that static destructor runs (exit
 * handlers run in reverse order of registration, and this one is registered after the
 * library was loaded). The shim is pinned so that the handler outlives an unload of the
 * FMU by its host. */
typedef void finalize_fn(void);
static finalize_fn *p_finalize;

static void release_python_state(void)
{
    if (p_finalize)
        p_finalize();
}

static void release_at_exit(void *lib, const char *self_path)
{
    p_finalize = (finalize_fn *)dlsym(lib, "finalizePythonInterpreter");
    if (p_finalize && dlopen(self_path, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE))
        atexit(release_python_state);
    else
        p_finalize = NULL;
}
#endif

/* Load pythonfmu's library from the folder of this one; 0 and a message on failure. */
static int load_inner(char *message, size_t size)
{
    char path[4096];
    char *slash;
    void *lib;
#ifdef _WIN32
    HMODULE self = NULL;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS |
                                GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)&load_inner, &self) ||
        !GetModuleFileNameA(self, path, sizeof(path))) {
        strncpy(message, "cannot find the FMU's binary folder", size);
        return 0;
    }
    slash = strrchr(path, '\\');
#else
    Dl_info info;
    if (!dladdr((void *)&load_inner, &info) || !info.dli_fname) {
        strncpy(message, "cannot find the FMU's binary folder", size);
        return 0;
    }
    strncpy(path, info.dli_fname, sizeof(path) - 1);
    path[sizeof(path) - 1] = '\0';
    slash = strrchr(path, '/');
#endif
    if (!slash || (size_t)(slash - path) + 2 + strlen(INNER_LIBRARY) > sizeof(path)) {
        strncpy(message, "the FMU's binary path is too long", size);
        return 0;
    }
    strcpy(slash + 1, INNER_LIBRARY);
#ifdef _WIN32
    lib = (void *)LoadLibraryA(path);
    if (!lib) {
        strncpy(message, "cannot load " INNER_LIBRARY " (is python3.dll on PATH?)", size);
        return 0;
    }
#else
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *e = dlerror();
        strncpy(message, e ? e : "cannot load " INNER_LIBRARY, size);
        return 0;
    }
#endif
#define RESOLVE(name)                                                         \
    p_##name = (name##TYPE *)find_symbol(lib, #name);                         \
    if (!p_##name) {                                                          \
        strncpy(message, INNER_LIBRARY " does not export " #name, size);     \
        return 0;                                                             \
    }
    FMI2_FUNCTIONS(RESOLVE)
#ifndef _WIN32
    release_at_exit(lib, info.dli_fname);
#endif
    loaded = 1;
    return 1;
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    Shim *s = (Shim *)env;
    if (status == fmi2Error)
        s->model_error = 1;
    if (status == fmi2OK && !s->logging_on)
        return;
    if (s->outer.logger)
        s->outer.logger(s->outer.componentEnvironment, instanceName, status, category, message);
}

static fmi2Status map_status(Shim *s, fmi2Status status)
{
    if (s->model_error && status < fmi2Error)
        status = fmi2Error;
    s->model_error = 0;
    return status;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    char message[1024] = "";
    Shim *s;
    if (!functions)
        return NULL;
    if (!loaded && !load_inner(message, sizeof(message) - 1)) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal,
                              "logStatusFatal", message);
        return NULL;
    }
    s = (Shim *)calloc(1, sizeof(Shim));
    if (!s)
        return NULL;
    s->outer = *functions;
    s->wrapped = *functions;
    s->wrapped.logger = shim_logger;
    s->wrapped.componentEnvironment = s;
    s->logging_on = loggingOn;
    s->inner = p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                 &s->wrapped, visible, fmi2True);
    if (!s->inner) {
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    Shim *s = (Shim *)c;
    if (!s)
        return;
    p_fmi2FreeInstance(s->inner);
    free(s);
}

#define FORWARD(name, params, args)                 \
    fmi2Status name params                          \
    {                                               \
        Shim *s = (Shim *)c;                        \
        if (!s)                                     \
            return fmi2Error;                       \
        s->model_error = 0;                         \
        return map_status(s, p_##name args);        \
    }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    Shim *s = (Shim *)c;
    (void)n;
    (void)cat;
    if (!s)
        return fmi2Error;
    s->logging_on = on;
    return fmi2OK;
}
FORWARD(fmi2SetupExperiment,
        (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1),
        (s->inner, td, tol, t0, sd, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (s->inner))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (s->inner))
FORWARD(fmi2Terminate, (fmi2Component c), (s->inner))
FORWARD(fmi2Reset, (fmi2Component c), (s->inner))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetInteger,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetBoolean,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2SetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *st), (s->inner, st))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate st), (s->inner, st))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *st), (s->inner, st))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate st, size_t *size),
        (s->inner, st, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t size),
        (s->inner, st, b, size))
FORWARD(fmi2DeSerializeFMUstate,
        (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *st),
        (s->inner, b, size, st))
FORWARD(fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
         size_t nz, const fmi2Real dv[], fmi2Real dz[]),
        (s->inner, u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         const fmi2Real v[]),
        (s->inner, vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         fmi2Real v[]),
        (s->inner, vr, n, order, v))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior),
        (s->inner, t, h, noSetPrior))
FORWARD(fmi2CancelStep, (fmi2Component c), (s->inner))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (s->inner, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (s->inner, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v),
        (s->inner, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v),
        (s->inner, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v),
        (s->inner, k, v))
