/*
 * FMI 2.0 co-simulation runtime of the native FMUs (C99, no Python).
 *
 * The model comes from the generated model.h, written by helifmu.native from the same
 * variable table and the same equations as the pythonfmu FMU of that name: the tables of
 * variables (START, NAMES, DESCRIPTIONS, CAUSALITY, CALCULATED, TUNABLE), the size of the
 * model's own state N_INTERNAL, and the hooks
 *   model_update_calculated(v)             calculated variables from the parameters
 *   model_started(v, w, t)                 fmi2SetupExperiment gave the start time
 *   model_check_parameters(v, msg, n)      the parameters' rules (0: broken, msg says which)
 *   model_initialize(v, w, msg, n)         fmi2ExitInitializationMode (0: error)
 *   model_tuned(v, w)                      tunable parameters changed (rules checked)
 *   model_do_step(v, w, t, h, tol, msg, n) one communication step (0: discard, msg says why)
 * This file is the FMI plumbing: value checks, phases, state, logging.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* x as Python's repr() writes it (the shortest text that reads back as x, ".0" when it
   looks like an integer), so that messages are word for word the pythonfmu FMUs' */
static const char *repr(double x, char *buf, size_t n)
{
    for (int precision = 1; precision <= 17; precision++) {
        snprintf(buf, n, "%.*g", precision, x);
        if (!isfinite(x) || strtod(buf, NULL) == x)
            break;
    }
    if (isfinite(x) && !strpbrk(buf, ".e"))
        strncat(buf, ".0", n - strlen(buf) - 1);
    return buf;
}

#include "model.h"

typedef enum { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED } Phase;

typedef struct {
    /* everything that determines the future: the FMU state is a copy of this */
    double v[N_VARS];        /* values by value reference */
    double w[N_INTERNAL];    /* the model's own: constants, integrator step, integrals */
    double time, start_time, tolerance;
    Phase phase;
} State;

typedef struct {
    State s;
    fmi2CallbackFunctions cb;
    char name[256];
    fmi2Boolean logging_on;
} Instance;

static void logf_(Instance *c, fmi2Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (!c->cb.logger || (status == fmi2OK && !c->logging_on))
        return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* the formatted text as the message, as the Reference-FMUs do (hosts such as fmpy do not
       apply the variadic arguments) */
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, buf);
}

#define ERROR(...) (logf_(c, fmi2Error, "logStatusError", __VA_ARGS__), fmi2Error)

/* ---- FMI functions ------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Instance *c;
    (void)resources;
    (void)visible;
    if (!cb || type != fmi2CoSimulation)
        return NULL;
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        if (cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "wrong GUID %s, expected %s", guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c)
        return NULL;
    c->cb = *cb;
    strncpy(c->name, name ? name : "", sizeof c->name - 1);
    c->logging_on = logging;
    fmi2Reset(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { free(comp); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    Instance *c = (Instance *)comp;
    (void)n;
    (void)cat;
    if (!c)
        return fmi2Error;
    c->logging_on = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{
    Instance *c = (Instance *)comp;
    (void)stop_defined;
    (void)stop;
    if (!c)
        return fmi2Error;
    if (!isfinite(start))
        return ERROR("startTime = %g: must be a finite number", start);
    if (tol_defined) {
        if (!(isfinite(tol) && tol > 0.0))
            return ERROR("tolerance = %g: must be a positive finite number", tol);
        c->s.tolerance = tol;
    }
    c->s.start_time = c->s.time = start;
    model_started(c->s.v, c->s.w, start);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    c->s.phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    char message[512];
    if (!c)
        return fmi2Error;
    if (!model_check_parameters(c->s.v, message, sizeof message))
        return ERROR("%s", message);
    model_update_calculated(c->s.v);
    if (!model_initialize(c->s.v, c->s.w, message, sizeof message))
        return ERROR("%s", message);
    c->s.time = c->s.start_time;
    c->s.phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    c->s.phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    memset(&c->s, 0, sizeof c->s);
    memcpy(c->s.v, START, sizeof c->s.v);
    model_update_calculated(c->s.v);
    model_started(c->s.v, c->s.w, 0.0);
    c->s.tolerance = DEFAULT_TOLERANCE;
    c->s.phase = INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS)
            return ERROR("fmi2GetReal: value reference %u is not a Real variable (0..%d)", vr[i], N_VARS - 1);
        value[i] = c->s.v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    int tuned = 0;
    if (!c)
        return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS)
            return ERROR("fmi2SetReal: value reference %u is not a Real variable (0..%d)", vr[i], N_VARS - 1);
        if (!isfinite(value[i])) {
            char buf[32];
            return ERROR("%s = %s: must be a finite number (%s)", NAMES[vr[i]], repr(value[i], buf, sizeof buf),
                         DESCRIPTIONS[vr[i]]);
        }
        if (CALCULATED[vr[i]])
            return ERROR("%s is calculated by the FMU and cannot be set", NAMES[vr[i]]);
        if (c->s.phase == STEPPING && CAUSALITY[vr[i]] != CAUSALITY_INPUT && !TUNABLE[vr[i]])
            return ERROR("%s can only be set before fmi2ExitInitializationMode", NAMES[vr[i]]);
        tuned |= TUNABLE[vr[i]];
    }
    if (c->s.phase == STEPPING && tuned) {  /* new gains: checked, refused as a whole */
        double v[N_VARS];
        char message[512];
        memcpy(v, c->s.v, sizeof v);
        for (size_t i = 0; i < n; i++)
            v[vr[i]] = value[i];
        if (!model_check_parameters(v, message, sizeof message))
            return ERROR("%s", message);
        memcpy(c->s.v, v, sizeof v);
        model_tuned(c->s.v, c->s.w);
        return fmi2OK;
    }
    for (size_t i = 0; i < n; i++)
        c->s.v[vr[i]] = value[i];
    if (c->s.phase != STEPPING)
        model_update_calculated(c->s.v);
    return fmi2OK;
}

#define NO_SUCH(kind)                                                                   \
    {                                                                                   \
        Instance *c = (Instance *)comp;                                                 \
        (void)vr;                                                                       \
        (void)value;                                                                    \
        if (!c)                                                                         \
            return fmi2Error;                                                           \
        return n ? ERROR("the model has no " kind " variables") : fmi2OK;                \
    }
fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) NO_SUCH("Integer")
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) NO_SUCH("Boolean")
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) NO_SUCH("String")
fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) NO_SUCH("Integer")
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) NO_SUCH("Boolean")
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) NO_SUCH("String")

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    Instance *c = (Instance *)comp;
    char message[512];
    (void)no_prior;
    if (!c)
        return fmi2Error;
    if (c->s.phase != STEPPING)
        return ERROR("fmi2DoStep called before fmi2ExitInitializationMode");
    if (!(h > 0.0 && isfinite(h)))
        return ERROR("communicationStepSize = %g: must be positive and finite", h);
    if (!(fabs(t - c->s.time) <= 1e-9 * (1.0 + fabs(t))))
        return ERROR("currentCommunicationPoint = %.17g s does not match the FMU's time %.17g s", t, c->s.time);
    if (!model_do_step(c->s.v, c->s.w, t, h, c->s.tolerance, message, sizeof message)) {
        logf_(c, fmi2Discard, "logStatusDiscard", "doStep from t = %.17g s: %s", t, message);
        return fmi2Discard;  /* the model is left at the start of the step */
    }
    c->s.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    return c ? ERROR("fmi2CancelStep: doStep never returns fmi2Pending") : fmi2Error;
}

/* ---- FMU state: a copy of State ------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    Instance *c = (Instance *)comp;
    if (!c || !state)
        return fmi2Error;
    if (!*state)
        *state = malloc(sizeof(State));
    if (!*state)
        return ERROR("out of memory");
    memcpy(*state, &c->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    Instance *c = (Instance *)comp;
    if (!c || !state)
        return fmi2Error;
    memcpy(&c->s, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    (void)comp;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

#define MAGIC "helifmu-native-state-1"

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    (void)comp;
    (void)state;
    *size = sizeof MAGIC + sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Instance *c = (Instance *)comp;
    if (!c || !state || size < sizeof MAGIC + sizeof(State))
        return fmi2Error;
    memcpy(bytes, MAGIC, sizeof MAGIC);
    memcpy(bytes + sizeof MAGIC, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    if (size != sizeof MAGIC + sizeof(State) || memcmp(bytes, MAGIC, sizeof MAGIC) != 0)
        return ERROR("fmi2DeSerializeFMUstate: these %u bytes are not a state of this FMU", (unsigned)size);
    if (!*state)
        *state = malloc(sizeof(State));
    if (!*state)
        return ERROR("out of memory");
    memcpy(*state, bytes + sizeof MAGIC, sizeof(State));
    return fmi2OK;
}

/* ---- not provided ----------------------------------------------------------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    Instance *c = (Instance *)comp;
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return c ? ERROR("fmi2GetDirectionalDerivative is not provided") : fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    (void)vr; (void)n; (void)order; (void)value;
    return c ? ERROR("fmi2SetRealInputDerivatives: the FMU cannot interpolate inputs") : fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    (void)vr; (void)n; (void)order; (void)value;
    return c ? ERROR("fmi2GetRealOutputDerivatives is not provided") : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value)
{
    Instance *c = (Instance *)comp;
    (void)kind; (void)value;
    return c ? ERROR("fmi2GetStatus: doStep never returns fmi2Pending") : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    if (kind == fmi2LastSuccessfulTime) {
        *value = c->s.time;
        return fmi2OK;
    }
    return ERROR("fmi2GetRealStatus: only fmi2LastSuccessfulTime is provided");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Integer *value)
{
    Instance *c = (Instance *)comp;
    (void)kind; (void)value;
    return c ? ERROR("fmi2GetIntegerStatus is not provided") : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Boolean *value)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    if (kind == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return ERROR("fmi2GetBooleanStatus: only fmi2Terminated is provided");
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2String *value)
{
    Instance *c = (Instance *)comp;
    (void)kind; (void)value;
    return c ? ERROR("fmi2GetStringStatus is not provided") : fmi2Error;
}
