/*
 * FMI 2.0 co-simulation runtime of every helifmu FMU, native and Python alike.
 *
 * The model comes from the generated model.h (helifmu.runtime.models), written from the
 * variable table: the tables (START, NAMES, DESCRIPTIONS, CAUSALITY, CALCULATED, TUNABLE,
 * EXACT), MODEL_IDENTIFIER, MODEL_GUID, N_VARS, N_INTERNAL, the parameters' rules
 * (model_check_parameters), the state's rules (model_check_state), and the hooks of the
 * model, native C (helicopter.h, controller.h, references.h) or Python (python.h):
 *   model_instantiate(resources, msg, n)    per-instance data (NULL: refused, msg says why)
 *   model_free(m)
 *   model_update_calculated(m, v)           calculated variables from the parameters
 *   model_started(m, v, w, t)               fmi2SetupExperiment gave the start time
 *   model_initialize(m, v, w, tol, msg, n)  fmi2ExitInitializationMode (1 ok, 0 refused, -1 error)
 *   model_tuned(m, v, w, msg, n)            tunable parameters changed (rules already checked)
 *   model_do_step(m, v, w, t, h, tol, msg, n)  1 ok, 0 discard (msg says why), -1 error
 *   model_restored(m, v, w, phase, tol, msg, n)  fmi2SetFMUstate put in v and w (1 ok, else refused)
 * Hooks that fail leave v and w as they were: a refused call changes nothing.
 *
 * This file is the FMI plumbing: the state machine (one mask of allowed phases per function,
 * checked at every entry, as the Modelica Reference-FMUs do), value checks, FMU states,
 * logging. A call that is refused returns fmi2Error with a log message naming the function
 * and what is wrong, and leaves the instance as it was.
 */
#ifndef _WIN32
#define _GNU_SOURCE /* dladdr, RTLD_DEFAULT and setenv of python.h */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
static SRWLOCK registry_lock = SRWLOCK_INIT;
#define LOCK() AcquireSRWLockExclusive(&registry_lock)
#define UNLOCK() ReleaseSRWLockExclusive(&registry_lock)
#else
#include <pthread.h>
static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
#define LOCK() pthread_mutex_lock(&registry_lock)
#define UNLOCK() pthread_mutex_unlock(&registry_lock)
#endif

#include "fmi2Functions.h"

/* x as Python's repr() writes it (the shortest text that reads back as x, ".0" when it
   looks like an integer), so that messages read the same from every FMU */
static const char *repr(double x, char *buf, size_t n)
{
    if (isnan(x))
        return strncpy(buf, "nan", n);
    if (isinf(x))
        return strncpy(buf, x > 0 ? "inf" : "-inf", n);
    for (int precision = 1; precision <= 17; precision++) {
        snprintf(buf, n, "%.*g", precision, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    if (!strpbrk(buf, ".en"))
        strncat(buf, ".0", n - strlen(buf) - 1);
    return buf;
}

/* The phases of FMI 2.0 (sections 3.2.3 and 4.2.4), one bit each: co-simulation steps, or
   Model Exchange's event and continuous-time modes. */
enum {
    INSTANTIATED = 1, INITIALIZATION = 2, STEP_COMPLETE = 4, STEP_FAILED = 8, TERMINATED = 16,
    EVENT_MODE = 32, CONTINUOUS_TIME_MODE = 64, ANY_PHASE = 127
};
/* initialized, and not terminated */
#define RUNNING (STEP_COMPLETE | STEP_FAILED | EVENT_MODE | CONTINUOUS_TIME_MODE)

#include "model.h"

static const char *phase_name(int phase)
{
    switch (phase) {
    case INSTANTIATED: return "Instantiated";
    case INITIALIZATION: return "InitializationMode";
    case STEP_COMPLETE: return "StepComplete";
    case STEP_FAILED: return "StepFailed";
    case TERMINATED: return "Terminated";
    case EVENT_MODE: return "EventMode";
    case CONTINUOUS_TIME_MODE: return "ContinuousTimeMode";
    default: return "(no phase)";
    }
}

/* Allowed phases per function (FMI 2.0, tables of sections 3.2.3 and 4.2.4). */
#define MASK_GET (INITIALIZATION | STEP_COMPLETE | STEP_FAILED | TERMINATED | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_SET (INSTANTIATED | INITIALIZATION | STEP_COMPLETE | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_STATUS (STEP_COMPLETE | STEP_FAILED | TERMINATED)

typedef struct {
    /* everything that determines the future: an FMU state is a copy of this */
    double v[N_VARS];     /* values by value reference */
    double w[N_INTERNAL]; /* the model's own: integrator step, integrals, constants */
    double time, start_time, tolerance;
    int32_t phase;
    int32_t last_step;    /* fmi2Status of the last doStep */
} State;

#define INSTANCE_MAGIC 0x68656c69666d7531ULL /* "helifmu1" */
#define STATE_MAGIC 0x68656c6973746131ULL    /* "helista1" */

typedef struct {
    uint64_t magic;
    State s;
    int model_exchange; /* instantiated as fmi2ModelExchange */
    void *model; /* the hooks' per-instance data */
    fmi2CallbackFunctions cb;
    char name[256];
    fmi2Boolean logging_on;
} Instance;

/* An FMU state of fmi2GetFMUstate. Every one is in a registry, so that a pointer that is
   not one (never one, freed, or another FMU's) is refused without being read. */
typedef struct Saved {
    uint64_t magic;
    struct Saved *next;
    const Instance *owner;
    State s;
} Saved;

static Saved *registry;

static Saved *find_state(const void *p)
{
    Saved *s;
    LOCK();
    for (s = registry; s && (const void *)s != p; s = s->next)
        ;
    UNLOCK();
    return s;
}

static Saved *new_state(const Instance *owner)
{
    Saved *s = (Saved *)calloc(1, sizeof(Saved));
    if (!s)
        return NULL;
    s->magic = STATE_MAGIC;
    s->owner = owner;
    LOCK();
    s->next = registry;
    registry = s;
    UNLOCK();
    return s;
}

/* Remove and free the states that *p* is (p != NULL) or that *owner* allocated. */
static int free_states(const void *p, const Instance *owner)
{
    Saved **link, *dead = NULL;
    int found = 0;
    LOCK();
    for (link = &registry; *link;) {
        Saved *s = *link;
        if ((p && (const void *)s == p) || (!p && s->owner == owner)) {
            *link = s->next;
            s->next = dead;
            dead = s;
            found = 1;
        } else {
            link = &s->next;
        }
    }
    UNLOCK();
    while (dead) {
        Saved *next = dead->next;
        dead->magic = 0;
        free(dead);
        dead = next;
    }
    return found;
}

/* Pass *text* to the host's logger as the message. FMI 2.0 makes the message a printf
   format; hosts such as fmpy print it as is, others (FMI Library) format it: so the text is
   the message, every '%' doubled, and no arguments follow. */
static void emit(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status, const char *text)
{
    static const char *categories[] = {"logStatusOK", "logStatusWarning", "logStatusDiscard",
                                       "logStatusError", "logStatusFatal", "logStatusPending"};
    char escaped[2048];
    size_t j = 0;
    if (!cb->logger)
        return;
    for (size_t i = 0; text[i] && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    cb->logger(cb->componentEnvironment, name, status, categories[status], escaped);
}

static void logf_(Instance *c, fmi2Status status, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (status == fmi2OK && !c->logging_on)
        return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    emit(&c->cb, c->name, status, buf);
}

#define FAIL(...) (logf_(c, fmi2Error, __VA_ARGS__), fmi2Error)

/* The entry of every function that takes an instance: NULL or not an instance of this FMU
   is fmi2Error (with nothing to log to); a call in a phase not in *mask* is fmi2Error. */
#define BEGIN(function, mask)                                                         \
    Instance *c = (Instance *)comp;                                                   \
    if (!c || c->magic != INSTANCE_MAGIC)                                             \
        return fmi2Error;                                                             \
    if (!(c->s.phase & (mask)))                                                       \
        return illegal(c, function, mask)

static fmi2Status illegal(Instance *c, const char *function, int mask)
{
    char allowed[128] = "";
    for (int p = 1; p < ANY_PHASE; p <<= 1)
        if (mask & p) {
            if (allowed[0])
                strcat(allowed, ", ");
            strcat(allowed, phase_name(p));
        }
    return FAIL("%s: not allowed in state %s (only in %s)", function, phase_name(c->s.phase),
                 allowed[0] ? allowed : "no state: not provided");
}

/* A function no phase allows: the FMU does not provide it (its capability flag is false). */
#define NOT_PROVIDED(function)                                                        \
    Instance *c = (Instance *)comp;                                                   \
    if (!c || c->magic != INSTANCE_MAGIC)                                             \
        return fmi2Error;                                                             \
    return illegal(c, function, 0)

#define NOT_NULL(function, p)                                                        \
    if (!(p))                                                                        \
    return FAIL("%s: argument %s must not be NULL", function, #p)

/* ---- instances ------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static void reset_state(Instance *c)
{
    memset(&c->s, 0, sizeof c->s);
    memcpy(c->s.v, START, sizeof c->s.v);
    c->s.tolerance = DEFAULT_TOLERANCE;
    c->s.phase = INSTANTIATED;
    c->s.last_step = fmi2OK;
    model_update_calculated(c->model, c->s.v);
    model_started(c->model, c->s.v, c->s.w, 0.0);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Instance *c;
    char message[1024];
    void *model;
    (void)visible;
    if (!cb)
        return NULL;
#define REFUSE(...)                                                                        \
    do {                                                                                   \
        char text_[1024];                                                                  \
        snprintf(text_, sizeof text_, __VA_ARGS__);                                        \
        emit(cb, name ? name : "", fmi2Error, text_);                                      \
        return NULL;                                                                       \
    } while (0)
#ifdef MODEL_EXCHANGE
    if (type != fmi2CoSimulation && type != fmi2ModelExchange)
        REFUSE("fmi2Instantiate: fmuType = %d: not fmi2ModelExchange (0) or fmi2CoSimulation (1)", (int)type);
#else
    if (type != fmi2CoSimulation)
        REFUSE("fmi2Instantiate: fmuType = %d: " MODEL_IDENTIFIER " is a Co-Simulation FMU only (fmi2CoSimulation = 1)",
               (int)type);
#endif
    if (!guid || strcmp(guid, MODEL_GUID) != 0)
        REFUSE("fmi2Instantiate: fmuGUID = %s is not the GUID of this FMU, %s (a modelDescription.xml of "
               "another build?)", guid ? guid : "NULL", MODEL_GUID);
    model = model_instantiate(resources, message, sizeof message);
    if (!model)
        REFUSE("fmi2Instantiate: %s", message);
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) {
        model_free(model);
        REFUSE("fmi2Instantiate: out of memory");
    }
#undef REFUSE
    c->magic = INSTANCE_MAGIC;
    c->model_exchange = type == fmi2ModelExchange;
    c->model = model;
    c->cb = *cb;
    strncpy(c->name, name ? name : "", sizeof c->name - 1);
    c->logging_on = logging;
    reset_state(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c || c->magic != INSTANCE_MAGIC)
        return;
    free_states(NULL, c);
    model_free(c->model);
    c->magic = 0;
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    BEGIN("fmi2SetDebugLogging", ANY_PHASE);
    (void)cat;
    if (n && !cat)
        return FAIL("fmi2SetDebugLogging: argument categories must not be NULL when nCategories = %u",
                     (unsigned)n);
    c->logging_on = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{
    char a[32], b[32];
    BEGIN("fmi2SetupExperiment", INSTANTIATED);
    if (!isfinite(start))
        return FAIL("fmi2SetupExperiment: startTime = %s: must be a finite number", repr(start, a, sizeof a));
    if (tol_defined && !(isfinite(tol) && tol > 0.0))
        return FAIL("fmi2SetupExperiment: tolerance = %s: must be a positive finite number", repr(tol, a, sizeof a));
    if (stop_defined && !(stop >= start))
        return FAIL("fmi2SetupExperiment: stopTime = %s: must not be before startTime = %s",
                     repr(stop, a, sizeof a), repr(start, b, sizeof b));
    if (tol_defined)
        c->s.tolerance = tol;
    c->s.start_time = c->s.time = start;
    model_started(c->model, c->s.v, c->s.w, start);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    BEGIN("fmi2EnterInitializationMode", INSTANTIATED);
    c->s.phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    char message[512];
    State s;
    int ok;
    BEGIN("fmi2ExitInitializationMode", INITIALIZATION);
    if (!model_check_parameters(c->s.v, message, sizeof message))
        return FAIL("fmi2ExitInitializationMode: %s", message);
    if (!model_check_state(c->s.v, message, sizeof message))
        return FAIL("fmi2ExitInitializationMode: initial state: %s", message);
    s = c->s;
    model_update_calculated(c->model, s.v);
    ok = model_initialize(c->model, s.v, s.w, s.tolerance, message, sizeof message);
    if (ok != 1)
        return FAIL("fmi2ExitInitializationMode: %s", message);
    s.time = s.start_time;
    s.phase = c->model_exchange ? EVENT_MODE : STEP_COMPLETE;
    c->s = s;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    BEGIN("fmi2Terminate", STEP_COMPLETE | STEP_FAILED | EVENT_MODE | CONTINUOUS_TIME_MODE);
    c->s.phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    BEGIN("fmi2Reset", ANY_PHASE);
    reset_state(c);
    return fmi2OK;
}

/* ---- values --------------------------------------------------------------------------- */
#ifdef MODEL_EXCHANGE
static fmi2Status update_derivatives(Instance *c, const char *function);
#endif

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    BEGIN("fmi2GetReal", MASK_GET);
    if (!n)
        return fmi2OK;
    NOT_NULL("fmi2GetReal", vr);
    NOT_NULL("fmi2GetReal", value);
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= N_VARS)
            return FAIL("fmi2GetReal: value reference %u is not a variable of " MODEL_IDENTIFIER " (0..%d)",
                         (unsigned)vr[i], N_VARS - 1);
#ifdef MODEL_EXCHANGE
    for (size_t i = 0; i < n; i++)
        if (DERIVED[vr[i]]) { /* a state derivative: at the present state and inputs */
            fmi2Status status = update_derivatives(c, "fmi2GetReal");
            if (status != fmi2OK)
                return status;
            break;
        }
#endif
    for (size_t i = 0; i < n; i++)
        value[i] = c->s.v[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    int tuned = 0;
    char buf[32];
    BEGIN("fmi2SetReal", MASK_SET);
    if (!n)
        return fmi2OK;
    NOT_NULL("fmi2SetReal", vr);
    NOT_NULL("fmi2SetReal", value);
    for (size_t i = 0; i < n; i++) {  /* all checked before any is set */
        unsigned r = vr[i];
        if (r >= N_VARS)
            return FAIL("fmi2SetReal: value reference %u is not a variable of " MODEL_IDENTIFIER " (0..%d)",
                         r, N_VARS - 1);
        if (!isfinite(value[i]))
            return FAIL("fmi2SetReal: %s = %s: must be a finite number (%s)", NAMES[r],
                         repr(value[i], buf, sizeof buf), DESCRIPTIONS[r]);
        if (CALCULATED[r])
            return FAIL("fmi2SetReal: %s is calculated by the FMU and cannot be set", NAMES[r]);
        if ((c->s.phase & RUNNING) && CAUSALITY[r] != CAUSALITY_INPUT && !TUNABLE[r])
            return FAIL("fmi2SetReal: %s is a %s and can only be set before fmi2ExitInitializationMode",
                         NAMES[r], CAUSALITY[r] == CAUSALITY_PARAMETER ? "fixed parameter" : "start value");
        if (c->s.phase == CONTINUOUS_TIME_MODE && TUNABLE[r])
            return FAIL("fmi2SetReal: %s is a tunable parameter: it can be set in event mode, not in "
                         "continuous-time mode", NAMES[r]);
        tuned |= TUNABLE[r];
    }
    if ((c->s.phase & RUNNING) && tuned) { /* new gains: checked, refused as a whole */
        char message[512];
        State s = c->s;
        for (size_t i = 0; i < n; i++)
            s.v[vr[i]] = value[i];
        if (!model_check_parameters(s.v, message, sizeof message))
            return FAIL("fmi2SetReal: %s", message);
        if (model_tuned(c->model, s.v, s.w, message, sizeof message) != 1)
            return FAIL("fmi2SetReal: %s", message);
        c->s = s;
        return fmi2OK;
    }
    for (size_t i = 0; i < n; i++)
        c->s.v[vr[i]] = value[i];
    if (!(c->s.phase & RUNNING))
        model_update_calculated(c->model, c->s.v);
    return fmi2OK;
}

#define NO_SUCH(function, kind, mask)                                                   \
    {                                                                                   \
        BEGIN(function, mask);                                                          \
        (void)vr;                                                                       \
        (void)value;                                                                    \
        return n ? FAIL(function ": " MODEL_IDENTIFIER " has no " kind " variables (value reference %u)", \
                         vr ? (unsigned)vr[0] : 0u)                                     \
                 : fmi2OK;                                                              \
    }
fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
    NO_SUCH("fmi2GetInteger", "Integer", MASK_GET)
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
    NO_SUCH("fmi2GetBoolean", "Boolean", MASK_GET)
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[])
    NO_SUCH("fmi2GetString", "String", MASK_GET)
fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
    NO_SUCH("fmi2SetInteger", "Integer", MASK_SET)
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
    NO_SUCH("fmi2SetBoolean", "Boolean", MASK_SET)
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
    NO_SUCH("fmi2SetString", "String", MASK_SET)

/* ---- stepping ------------------------------------------------------------------------- */

/* The host's communication point t must be the FMU's time: within 1e-9 relative (the
   rounding of a host that adds up its steps), but never more than 0.1% of the step (a gap
   or an overlap), and always within 4 units in the last place. */
static int same_time(double t, double fmu_time, double h)
{
    double scale = fmax(fabs(t), fabs(fmu_time));
    double allowed = fmin(1e-9 * fmax(1.0, scale), 1e-3 * h);
    return fabs(t - fmu_time) <= fmax(allowed, 4.0 * scale * 2.220446049250313e-16);
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    char message[512], a[32], b[32];
    State s;
    int result;
    BEGIN("fmi2DoStep", STEP_COMPLETE);
    (void)no_prior;
    if (!(h > 0.0 && isfinite(h)))
        return FAIL("fmi2DoStep: communicationStepSize = %s: must be positive and finite", repr(h, a, sizeof a));
    if (!isfinite(t) || !isfinite(t + h))
        return FAIL("fmi2DoStep: currentCommunicationPoint = %s: must be finite", repr(t, a, sizeof a));
    if (!same_time(t, c->s.time, h))
        return FAIL("fmi2DoStep: currentCommunicationPoint = %s s is not the FMU's time %s s (a gap or an "
                     "overlap; use fmi2SetFMUstate to go back)", repr(t, a, sizeof a), repr(c->s.time, b, sizeof b));
    s = c->s;
    result = model_do_step(c->model, s.v, s.w, t, h, s.tolerance, message, sizeof message);
    if (result == 0) {
        /* the model is left at the start of the step; the FMU asks to be terminated
           (fmi2GetBooleanStatus(fmi2Terminated)): the same step cannot succeed */
        c->s.phase = STEP_FAILED;
        c->s.last_step = fmi2Discard;
        logf_(c, fmi2Discard, "fmi2DoStep from t = %s s: %s", repr(t, a, sizeof a), message);
        return fmi2Discard;
    }
    if (result != 1)
        return FAIL("fmi2DoStep from t = %s s: %s", repr(t, a, sizeof a), message);
    s.time = t + h;
    s.last_step = fmi2OK;
    c->s = s;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    NOT_PROVIDED("fmi2CancelStep");
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", MASK_STATUS);
    NOT_NULL("fmi2GetStatus", value);
    if (kind != fmi2DoStepStatus)
        return FAIL("fmi2GetStatus: status kind %d is not provided (only fmi2DoStepStatus)", (int)kind);
    *value = (fmi2Status)c->s.last_step;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", MASK_STATUS);
    NOT_NULL("fmi2GetRealStatus", value);
    if (kind != fmi2LastSuccessfulTime)
        return FAIL("fmi2GetRealStatus: status kind %d is not provided (only fmi2LastSuccessfulTime)", (int)kind);
    *value = c->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Integer *value)
{
    BEGIN("fmi2GetIntegerStatus", MASK_STATUS);
    (void)value;
    return FAIL("fmi2GetIntegerStatus: status kind %d is not provided", (int)kind);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", MASK_STATUS);
    NOT_NULL("fmi2GetBooleanStatus", value);
    if (kind != fmi2Terminated)
        return FAIL("fmi2GetBooleanStatus: status kind %d is not provided (only fmi2Terminated)", (int)kind);
    *value = c->s.phase == STEP_COMPLETE ? fmi2False : fmi2True;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", MASK_STATUS);
    (void)value;
    return FAIL("fmi2GetStringStatus: status kind %d is not provided", (int)kind);
}

/* ---- FMU states ----------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    Saved *saved;
    BEGIN("fmi2GetFMUstate", ANY_PHASE);
    NOT_NULL("fmi2GetFMUstate", state);
    if (*state) { /* a state given back to be reused */
        saved = find_state(*state);
        if (!saved)
            return FAIL("fmi2GetFMUstate: *FMUstate is not a state of " MODEL_IDENTIFIER
                         " (NULL for a new one, or one this FMU returned and that was not freed)");
    } else {
        saved = new_state(c);
        if (!saved)
            return FAIL("fmi2GetFMUstate: out of memory");
    }
    saved->s = c->s;
    *state = saved;
    return fmi2OK;
}

/* The state's values: finite, a phase of FMI 2.0, and past initialization the rules of
   the parameters and of the state (0 and a message when not). */
static int check_state(const State *s, char *msg, size_t n)
{
    char buf[32], why[400];
    for (int i = 0; i < N_VARS; i++)
        if (!isfinite(s->v[i])) {
            snprintf(msg, n, "%s = %s in the state: must be a finite number", NAMES[i], repr(s->v[i], buf, sizeof buf));
            return 0;
        }
    for (int i = 0; i < N_INTERNAL; i++)
        if (!isfinite(s->w[i])) {
            snprintf(msg, n, "internal value %d = %s in the state: must be a finite number", i,
                     repr(s->w[i], buf, sizeof buf));
            return 0;
        }
    if (!(isfinite(s->time) && isfinite(s->start_time) && isfinite(s->tolerance) && s->tolerance > 0.0)) {
        snprintf(msg, n, "time, start time and tolerance in the state must be finite (tolerance positive)");
        return 0;
    }
    if (s->phase != INSTANTIATED && s->phase != INITIALIZATION && s->phase != STEP_COMPLETE &&
        s->phase != STEP_FAILED && s->phase != TERMINATED && s->phase != EVENT_MODE &&
        s->phase != CONTINUOUS_TIME_MODE) {
        snprintf(msg, n, "phase %d in the state is not a state of FMI 2.0", (int)s->phase);
        return 0;
    }
    if (s->last_step != fmi2OK && s->last_step != fmi2Discard) {
        snprintf(msg, n, "last doStep status %d in the state is not fmi2OK or fmi2Discard", (int)s->last_step);
        return 0;
    }
    if (s->phase & (RUNNING | TERMINATED)) {
        if (!model_check_parameters(s->v, why, sizeof why) || !model_check_state(s->v, why, sizeof why)) {
            snprintf(msg, n, "%s", why);
            return 0;
        }
    }
    return 1;
}

/* Put *s* in: the model's hooks rebuild what they keep from it; on failure nothing changes. */
static fmi2Status restore(Instance *c, const State *s, const char *function)
{
    char message[512];
    State t = *s;
    if (model_restored(c->model, t.v, t.w, t.phase, t.tolerance, message, sizeof message) != 1)
        return FAIL("%s: %s", function, message);
    c->s = t;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    Saved *saved;
    BEGIN("fmi2SetFMUstate", ANY_PHASE);
    NOT_NULL("fmi2SetFMUstate", state);
    saved = find_state(state);
    if (!saved)
        return FAIL("fmi2SetFMUstate: FMUstate is not a state of " MODEL_IDENTIFIER
                     " (one that fmi2GetFMUstate or fmi2DeSerializeFMUstate returned and that was not freed)");
    return restore(c, &saved->s, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN("fmi2FreeFMUstate", ANY_PHASE);
    NOT_NULL("fmi2FreeFMUstate", state);
    if (!*state)
        return fmi2OK;
    if (!free_states(*state, NULL))
        return FAIL("fmi2FreeFMUstate: *FMUstate is not a state of " MODEL_IDENTIFIER " (freed already?)");
    *state = NULL;
    return fmi2OK;
}

/* Serialized: this header, then State (native byte order: for this platform's binaries). */
#define SERIAL_MAGIC "helifmu-state"
#define SERIAL_VERSION 2
typedef struct {
    char magic[16];
    uint32_t version, state_size, n_vars, n_internal;
    char model[64];
    char guid[64];
} Header;

static void make_header(Header *h)
{
    memset(h, 0, sizeof *h);
    strncpy(h->magic, SERIAL_MAGIC, sizeof h->magic - 1);
    h->version = SERIAL_VERSION;
    h->state_size = (uint32_t)sizeof(State);
    h->n_vars = N_VARS;
    h->n_internal = N_INTERNAL;
    strncpy(h->model, MODEL_IDENTIFIER, sizeof h->model - 1);
    strncpy(h->guid, MODEL_GUID, sizeof h->guid - 1);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", ANY_PHASE);
    NOT_NULL("fmi2SerializedFMUstateSize", size);
    if (!state || !find_state(state))
        return FAIL("fmi2SerializedFMUstateSize: FMUstate is not a state of " MODEL_IDENTIFIER);
    *size = sizeof(Header) + sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Saved *saved;
    Header h;
    BEGIN("fmi2SerializeFMUstate", ANY_PHASE);
    NOT_NULL("fmi2SerializeFMUstate", bytes);
    saved = state ? find_state(state) : NULL;
    if (!saved)
        return FAIL("fmi2SerializeFMUstate: FMUstate is not a state of " MODEL_IDENTIFIER);
    if (size < sizeof h + sizeof(State))
        return FAIL("fmi2SerializeFMUstate: size = %u bytes is too small (fmi2SerializedFMUstateSize: %u)",
                     (unsigned)size, (unsigned)(sizeof h + sizeof(State)));
    make_header(&h);
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, &saved->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Header mine, theirs;
    State s;
    Saved *saved;
    char message[512];
    BEGIN("fmi2DeSerializeFMUstate", ANY_PHASE);
    NOT_NULL("fmi2DeSerializeFMUstate", state);
    if (size && !bytes)
        return FAIL("fmi2DeSerializeFMUstate: argument serializedState must not be NULL");
    make_header(&mine);
    if (size < sizeof theirs || (memcpy(&theirs, bytes, sizeof theirs), memcmp(theirs.magic, mine.magic, sizeof mine.magic)))
        return FAIL("fmi2DeSerializeFMUstate: these %u bytes are not a serialized helifmu FMU state", (unsigned)size);
    theirs.model[sizeof theirs.model - 1] = theirs.guid[sizeof theirs.guid - 1] = '\0';
    if (theirs.version != mine.version || strcmp(theirs.model, mine.model) || strcmp(theirs.guid, mine.guid) ||
        theirs.state_size != mine.state_size || theirs.n_vars != mine.n_vars || theirs.n_internal != mine.n_internal)
        return FAIL("fmi2DeSerializeFMUstate: the state is of %s %s (format %u), not of this FMU, "
                     MODEL_IDENTIFIER " " MODEL_GUID " (format %u)", theirs.model, theirs.guid,
                     (unsigned)theirs.version, (unsigned)SERIAL_VERSION);
    if (size != sizeof theirs + sizeof(State))
        return FAIL("fmi2DeSerializeFMUstate: %u bytes: a state of this FMU has %u", (unsigned)size,
                     (unsigned)(sizeof theirs + sizeof(State)));
    memcpy(&s, bytes + sizeof theirs, sizeof s);
    if (!check_state(&s, message, sizeof message))
        return FAIL("fmi2DeSerializeFMUstate: %s", message);
    if (*state) {
        saved = find_state(*state);
        if (!saved)
            return FAIL("fmi2DeSerializeFMUstate: *FMUstate is not a state of " MODEL_IDENTIFIER
                         " (NULL for a new one)");
    } else {
        saved = new_state(c);
        if (!saved)
            return FAIL("fmi2DeSerializeFMUstate: out of memory");
    }
    saved->s = s;
    *state = saved;
    return fmi2OK;
}

/* ---- Model Exchange -------------------------------------------------------------------- */
#ifdef MODEL_EXCHANGE
/* The derivatives at the present state and inputs into v (the DERIVED variables and those
   that are states too); fmi2Discard at the body-123 singularity, as a co-simulation step. */
static fmi2Status update_derivatives(Instance *c, const char *function)
{
    char message[512];
    double dx[N_STATES];
    if (!model_check_state(c->s.v, message, sizeof message)) {
        logf_(c, fmi2Discard, "%s at t = %.17g s: %s", function, c->s.time, message);
        return fmi2Discard;
    }
    model_derivatives(c->model, c->s.v, c->s.w, dx);
    for (int i = 0; i < N_STATES; i++)
        if (DERIVED[DERIVATIVE_VR[i]])
            c->s.v[DERIVATIVE_VR[i]] = dx[i];
    return fmi2OK;
}

#define ME_ONLY(function)                                                              \
    if (!c->model_exchange)                                                            \
    return FAIL("%s: the instance is Co-Simulation (fmuType fmi2ModelExchange for this)", function)

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time)
{
    char a[32];
    BEGIN("fmi2SetTime", EVENT_MODE | CONTINUOUS_TIME_MODE);
    if (!isfinite(time))
        return FAIL("fmi2SetTime: time = %s: must be a finite number", repr(time, a, sizeof a));
    c->s.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    char a[32];
    BEGIN("fmi2SetContinuousStates", CONTINUOUS_TIME_MODE);
    if (nx != N_STATES)
        return FAIL("fmi2SetContinuousStates: nx = %u: the FMU has %d continuous states", (unsigned)nx, N_STATES);
    NOT_NULL("fmi2SetContinuousStates", x);
    for (int i = 0; i < N_STATES; i++)
        if (!isfinite(x[i]))
            return FAIL("fmi2SetContinuousStates: %s = %s: must be a finite number", NAMES[STATE_VR[i]],
                        repr(x[i], a, sizeof a));
    for (int i = 0; i < N_STATES; i++)
        c->s.v[STATE_VR[i]] = x[i];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    BEGIN("fmi2GetContinuousStates", INITIALIZATION | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    if (nx != N_STATES)
        return FAIL("fmi2GetContinuousStates: nx = %u: the FMU has %d continuous states", (unsigned)nx, N_STATES);
    NOT_NULL("fmi2GetContinuousStates", x);
    for (int i = 0; i < N_STATES; i++)
        x[i] = c->s.v[STATE_VR[i]];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t nx)
{
    fmi2Status status;
    BEGIN("fmi2GetDerivatives", EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    if (nx != N_STATES)
        return FAIL("fmi2GetDerivatives: nx = %u: the FMU has %d continuous states", (unsigned)nx, N_STATES);
    NOT_NULL("fmi2GetDerivatives", dx);
    status = update_derivatives(c, "fmi2GetDerivatives");
    if (status != fmi2OK)
        return status;
    for (int i = 0; i < N_STATES; i++)
        dx[i] = c->s.v[DERIVATIVE_VR[i]];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    BEGIN("fmi2GetNominalsOfContinuousStates", INSTANTIATED | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    if (nx != N_STATES)
        return FAIL("fmi2GetNominalsOfContinuousStates: nx = %u: the FMU has %d continuous states", (unsigned)nx,
                    N_STATES);
    NOT_NULL("fmi2GetNominalsOfContinuousStates", x_nominal);
    for (int i = 0; i < N_STATES; i++)
        x_nominal[i] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real indicators[], size_t ni)
{
    BEGIN("fmi2GetEventIndicators", INITIALIZATION | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    (void)indicators;
    return ni ? FAIL("fmi2GetEventIndicators: ni = %u: the FMU has no event indicators", (unsigned)ni) : fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component comp)
{
    BEGIN("fmi2EnterEventMode", EVENT_MODE | CONTINUOUS_TIME_MODE);
    c->s.phase = EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info)
{
    BEGIN("fmi2NewDiscreteStates", EVENT_MODE);
    NOT_NULL("fmi2NewDiscreteStates", info);
    info->newDiscreteStatesNeeded = fmi2False;   /* no discrete states, no events */
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp)
{
    BEGIN("fmi2EnterContinuousTimeMode", EVENT_MODE);
    c->s.phase = CONTINUOUS_TIME_MODE;
    return fmi2OK;
}

/* A state at the body-123 singularity asks the host to end the simulation (the derivatives
   would divide by cos q5 = 0), with the reason in the log. */
fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean no_prior, fmi2Boolean *enter_event_mode,
                                       fmi2Boolean *terminate_simulation)
{
    char message[512];
    BEGIN("fmi2CompletedIntegratorStep", CONTINUOUS_TIME_MODE);
    (void)no_prior;
    NOT_NULL("fmi2CompletedIntegratorStep", enter_event_mode);
    NOT_NULL("fmi2CompletedIntegratorStep", terminate_simulation);
    *enter_event_mode = fmi2False;
    *terminate_simulation = fmi2False;
    if (!model_check_state(c->s.v, message, sizeof message)) {
        logf_(c, fmi2Discard, "fmi2CompletedIntegratorStep at t = %.17g s: %s: the simulation must end",
              c->s.time, message);
        *terminate_simulation = fmi2True;
    }
    return fmi2OK;
}

static int index_in(const unsigned *table, int n, fmi2ValueReference vr)
{
    for (int k = 0; k < n; k++)
        if (table[k] == vr)
            return k;
    return -1;
}

/* Directional derivatives of state derivatives (and of outputs that are states) by states
   and inputs, from the symbolic Jacobian of the derivation: a state that no derivative
   depends on (q7) has a zero column, a derivative that is a constant (u7) a zero row. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[])
{
    char message[512];
    double J[N_JACOBIAN > 0 ? N_JACOBIAN : 1], seed[N_VARS];
    BEGIN("fmi2GetDirectionalDerivative", INITIALIZATION | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    ME_ONLY("fmi2GetDirectionalDerivative");   /* <CoSimulation> does not provide it */
    if (nu && (!u || !du))
        return FAIL("fmi2GetDirectionalDerivative: the unknowns and their derivatives must not be NULL");
    if (nz && (!z || !dz))
        return FAIL("fmi2GetDirectionalDerivative: the knowns and their seeds must not be NULL");
    for (int k = 0; k < N_VARS; k++)
        seed[k] = 0.0;
    for (size_t j = 0; j < nz; j++) {  /* the knowns: continuous states or inputs */
        if (z[j] >= N_VARS || (index_in(KNOWN_VR, N_KNOWN, z[j]) < 0 && index_in(STATE_VR, N_STATES, z[j]) < 0))
            return FAIL("fmi2GetDirectionalDerivative: value reference %u is not a continuous state or an input",
                        (unsigned)z[j]);
        seed[z[j]] += dz[j];
    }
    for (size_t i = 0; i < nu; i++)
        if (u[i] >= N_VARS || (index_in(DERIVATIVE_VR, N_STATES, u[i]) < 0 && index_in(STATE_VR, N_STATES, u[i]) < 0))
            return FAIL("fmi2GetDirectionalDerivative: value reference %u is not a state derivative or an output "
                        "that is a state", (unsigned)u[i]);
    if (!model_check_state(c->s.v, message, sizeof message)) {
        logf_(c, fmi2Discard, "fmi2GetDirectionalDerivative at t = %.17g s: %s", c->s.time, message);
        return fmi2Discard;
    }
    model_jacobian(c->s.v, J);
    for (size_t i = 0; i < nu; i++) {
        int s = index_in(DERIVATIVE_VR, N_STATES, u[i]);
        du[i] = 0.0;
        if (s < 0) {                       /* an output that is a state: itself */
            du[i] = seed[u[i]];
            continue;
        }
        for (int e = 0; e < N_JACOBIAN && STATE_ROW[s] >= 0; e++)
            if (J_ROW[e] == STATE_ROW[s])
                du[i] += J[e] * seed[KNOWN_VR[J_COL[e]]];
    }
    return fmi2OK;
}
#else
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    NOT_PROVIDED("fmi2GetDirectionalDerivative");
}
#endif

/* ---- not provided --------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    NOT_PROVIDED("fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    NOT_PROVIDED("fmi2GetRealOutputDerivatives");
}
