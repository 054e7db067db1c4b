/*
 * The FMI runtime of every helifmu FMU, the same for FMI 2.0 and FMI 3.0: the instance and
 * everything that determines its future (State), the state machine (one mask of allowed
 * phases per function, checked at every entry, as the Modelica Reference-FMUs do), value
 * checks, FMU states and their serialization, Model Exchange's derivatives and partial
 * derivatives. fmi2.c and fmi3.c are thin layers over it, as the Reference-FMUs build both
 * versions from one source: each defines, before including this file,
 *   Host                                        the host's callbacks, kept in the instance
 *   host_log(host, name, status, text)          pass a message to the host's logger
 *   phase_name(phase)                           the standard's name of a phase
 *   F_GET_STATE, F_SET_STATE, F_DESERIALIZE, F_EXIT_INIT  its names of those functions
 *   TOKEN_NAME, TOKEN_WORD                      its names of the GUID argument and of the GUID
 *   TIME_VR (optional)                          value reference of the independent variable
 * and exports its standard's functions, each one call of a function here, with the
 * function's own name for the messages. Statuses are the values both standards share
 * (OK 0, Warning 1, Discard 2, Error 3: RT_OK and so on, as windows.h has ERROR).
 *
 * The model comes from the generated model.h (helifmu.runtime.model_h), written from the
 * variable table: the tables (START, NAMES, DESCRIPTIONS, CAUSALITY, CALCULATED, TUNABLE),
 * MODEL_IDENTIFIER, MODEL_GUID, N_VARS, N_INTERNAL, the parameters' rules
 * (model_check_parameters), the state's rules (model_check_state), and the hooks of the
 * model, native C (helicopter.h, controller.h, references.h) or Python (python.h):
 *   model_instantiate(resources, msg, n)    per-instance data (NULL: refused, msg says why)
 *   model_free(m)
 *   model_update_calculated(m, v)           calculated variables from the parameters
 *   model_started(m, v, w, t)               the start time is known
 *   model_initialize(m, v, w, tol, msg, n)  leaving initialization (1 ok, 0 refused, -1 error)
 *   model_tuned(m, v, w, msg, n)            tunable parameters changed (rules already checked)
 *   model_do_step(m, v, w, t, h, tol, msg, n)  1 ok, 0 refused (msg says why), -1 error
 *   model_restored(m, v, w, phase, tol, msg, n)  an FMU state was put in v and w (1 ok)
 * Hooks that fail leave v and w as they were: a refused call changes nothing. A call that
 * is refused returns Error with a log message naming the function and what is wrong.
 */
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

typedef enum { RT_OK = 0, RT_WARNING = 1, RT_DISCARD = 2, RT_ERROR = 3 } Status;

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

/* The phases, one bit each: co-simulation steps (FMI 2.0 sections 4.2.4, FMI 3.0 Step Mode;
   STEP_FAILED: after a step the model refused), or Model Exchange's event and
   continuous-time modes. */
enum {
    INSTANTIATED = 1, INITIALIZATION = 2, STEP_COMPLETE = 4, STEP_FAILED = 8, TERMINATED = 16,
    EVENT_MODE = 32, CONTINUOUS_TIME_MODE = 64, ANY_PHASE = 127
};
/* initialized, and not terminated */
#define RUNNING (STEP_COMPLETE | STEP_FAILED | EVENT_MODE | CONTINUOUS_TIME_MODE)

#include "model.h"

#ifdef TIME_VR
#define N_VISIBLE (N_VARS + 1) /* the variables and the independent variable */
#else
#define N_VISIBLE N_VARS
#endif

static const char *phase_name(int phase);

/* Allowed phases of the functions both versions share; a layer defines its own where its
   standard differs. */
#ifndef MASK_GET
#define MASK_GET (INITIALIZATION | STEP_COMPLETE | STEP_FAILED | TERMINATED | EVENT_MODE | CONTINUOUS_TIME_MODE)
#endif
#ifndef MASK_SET
#define MASK_SET (INSTANTIATED | INITIALIZATION | STEP_COMPLETE | EVENT_MODE | CONTINUOUS_TIME_MODE)
#endif
#ifndef MASK_DERIVATIVES
#define MASK_DERIVATIVES (EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED)
#endif

typedef struct {
    /* everything that determines the future: an FMU state is a copy of this */
    double v[N_VARS];     /* values by value reference */
    double w[N_INTERNAL]; /* the model's own: integrator step, integrals, constants */
    double time, start_time, tolerance;
    int32_t phase;
    int32_t last_step;    /* Status of the last doStep */
} State;

#define INSTANCE_MAGIC 0x68656c69666d7531ULL /* "helifmu1" */
#define STATE_MAGIC 0x68656c6973746131ULL    /* "helista1" */

typedef struct {
    uint64_t magic;
    State s;
    int model_exchange; /* instantiated for Model Exchange */
    void *model; /* the hooks' per-instance data */
    Host host;
    char name[256];
    int logging_on;
} Instance;

/* An FMU state. Every one is in a registry, so that a pointer that is not one (never one,
   freed, or another FMU's) is refused without being read. */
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

static void logf_(Instance *c, Status status, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (status == RT_OK && !c->logging_on)
        return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    host_log(&c->host, c->name, status, buf);
}

#define FAIL(...) (logf_(c, RT_ERROR, __VA_ARGS__), RT_ERROR)

/* The entry of every function that takes an instance: NULL or not an instance of this FMU
   is Error (with nothing to log to); a call in a phase not in *mask* is Error. */
#define BEGIN(function, mask)                                                         \
    Instance *c = (Instance *)comp;                                                   \
    if (!c || c->magic != INSTANCE_MAGIC)                                             \
        return RT_ERROR;                                                                 \
    if (!(c->s.phase & (mask)))                                                       \
        return illegal(c, function, mask)

static Status illegal(Instance *c, const char *function, int mask)
{
    char allowed[256] = "";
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
static Status not_provided(void *comp, const char *function)
{
    Instance *c = (Instance *)comp;
    if (!c || c->magic != INSTANCE_MAGIC)
        return RT_ERROR;
    return illegal(c, function, 0);
}

/* RT_OK if *comp* is an instance in a phase of *mask*, else Error (logged): for the layers'
   functions that check their own arguments after the phase. */
static Status phase_allows(void *comp, const char *function, int mask)
{
    BEGIN(function, mask);
    return RT_OK;
}

/* Error, with the message logged to *comp* (an instance that phase_allows accepted). */
static Status refuse(void *comp, const char *fmt, ...)
{
    Instance *c = (Instance *)comp;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    host_log(&c->host, c->name, RT_ERROR, buf);
    return RT_ERROR;
}

#define NOT_NULL(function, p)                                                        \
    if (!(p))                                                                        \
    return FAIL("%s: argument %s must not be NULL", function, #p)

/* ---- instances ------------------------------------------------------------------------ */
static void reset_state(Instance *c)
{
    memset(&c->s, 0, sizeof c->s);
    memcpy(c->s.v, START, sizeof c->s.v);
    c->s.tolerance = DEFAULT_TOLERANCE;
    c->s.phase = INSTANTIATED;
    c->s.last_step = RT_OK;
    model_update_calculated(c->model, c->s.v);
    model_started(c->model, c->s.v, c->s.w, 0.0);
}

/* A new instance, or NULL with the reason passed to the host's logger. *refusal* is the
   caller's own reason to refuse (NULL: none). */
static Instance *instantiate(const char *function, const char *name, const char *token, const char *resources,
                             const Host *host, int logging, int model_exchange, const char *refusal)
{
    Instance *c;
    char message[1024], text[1200];
    void *model;
    if (refusal) {
        snprintf(text, sizeof text, "%s: %s", function, refusal);
        host_log(host, name ? name : "", RT_ERROR, text);
        return NULL;
    }
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        snprintf(text, sizeof text, "%s: " TOKEN_NAME " = %s is not the " TOKEN_WORD " of this FMU, %s (a "
                 "modelDescription.xml of another build?)", function, token ? token : "NULL", MODEL_GUID);
        host_log(host, name ? name : "", RT_ERROR, text);
        return NULL;
    }
    model = model_instantiate(resources, message, sizeof message);
    if (!model) {
        snprintf(text, sizeof text, "%s: %s", function, message);
        host_log(host, name ? name : "", RT_ERROR, text);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) {
        model_free(model);
        snprintf(text, sizeof text, "%s: out of memory", function);
        host_log(host, name ? name : "", RT_ERROR, text);
        return NULL;
    }
    c->magic = INSTANCE_MAGIC;
    c->model_exchange = model_exchange;
    c->model = model;
    c->host = *host;
    strncpy(c->name, name ? name : "", sizeof c->name - 1);
    c->logging_on = logging;
    reset_state(c);
    return c;
}

static void free_instance(void *comp)
{
    Instance *c = (Instance *)comp;
    if (!c || c->magic != INSTANCE_MAGIC)
        return;
    free_states(NULL, c);
    model_free(c->model);
    c->magic = 0;
    free(c);
}

static Status set_debug_logging(void *comp, const char *function, int on, size_t n, const void *categories)
{
    BEGIN(function, ANY_PHASE);
    if (n && !categories)
        return FAIL("%s: argument categories must not be NULL when nCategories = %u", function, (unsigned)n);
    c->logging_on = on;
    return RT_OK;
}

static Status setup_experiment(void *comp, const char *function, int tol_defined, double tol, double start,
                               int stop_defined, double stop)
{
    char a[32], b[32];
    BEGIN(function, INSTANTIATED);
    if (!isfinite(start))
        return FAIL("%s: startTime = %s: must be a finite number", function, repr(start, a, sizeof a));
    if (tol_defined && !(isfinite(tol) && tol > 0.0))
        return FAIL("%s: tolerance = %s: must be a positive finite number", function, repr(tol, a, sizeof a));
    if (stop_defined && !(stop >= start))
        return FAIL("%s: stopTime = %s: must not be before startTime = %s", function, repr(stop, a, sizeof a),
                    repr(start, b, sizeof b));
    if (tol_defined)
        c->s.tolerance = tol;
    c->s.start_time = c->s.time = start;
    model_started(c->model, c->s.v, c->s.w, start);
    return RT_OK;
}

static Status enter_initialization(void *comp, const char *function)
{
    BEGIN(function, INSTANTIATED);
    c->s.phase = INITIALIZATION;
    return RT_OK;
}

static Status exit_initialization(void *comp, const char *function)
{
    char message[512];
    State s;
    int ok;
    BEGIN(function, INITIALIZATION);
    if (!model_check_parameters(c->s.v, message, sizeof message))
        return FAIL("%s: %s", function, message);
    if (!model_check_state(c->s.v, message, sizeof message))
        return FAIL("%s: initial state: %s", function, message);
    s = c->s;
    model_update_calculated(c->model, s.v);
    ok = model_initialize(c->model, s.v, s.w, s.tolerance, message, sizeof message);
    if (ok != 1)
        return FAIL("%s: %s", function, message);
    s.time = s.start_time;
    s.phase = c->model_exchange ? EVENT_MODE : STEP_COMPLETE;
    c->s = s;
    return RT_OK;
}

static Status terminate(void *comp, const char *function)
{
    BEGIN(function, RUNNING);
    c->s.phase = TERMINATED;
    return RT_OK;
}

static Status reset(void *comp, const char *function)
{
    BEGIN(function, ANY_PHASE);
    reset_state(c);
    return RT_OK;
}

/* ---- values --------------------------------------------------------------------------- */
#ifdef MODEL_EXCHANGE
static Status update_derivatives(Instance *c, const char *function);
#endif

static Status unknown_vr(Instance *c, const char *function, unsigned vr)
{
    return FAIL("%s: value reference %u is not a variable of " MODEL_IDENTIFIER " (0..%d)", function, vr,
                N_VISIBLE - 1);
}

static Status get_real(void *comp, const char *function, const unsigned vr[], size_t n, double value[])
{
    BEGIN(function, MASK_GET);
    if (!n)
        return RT_OK;
    NOT_NULL(function, vr);
    NOT_NULL(function, value);
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= N_VISIBLE)
            return unknown_vr(c, function, vr[i]);
#ifdef MODEL_EXCHANGE
    for (size_t i = 0; i < n; i++)
        if (vr[i] < N_VARS && DERIVED[vr[i]]) { /* a state derivative: at the present state and inputs */
            Status status = update_derivatives(c, function);
            if (status != RT_OK)
                return status;
            break;
        }
#endif
    for (size_t i = 0; i < n; i++)
        value[i] = vr[i] < N_VARS ? c->s.v[vr[i]] : c->s.time;
    return RT_OK;
}

static Status set_real(void *comp, const char *function, const unsigned vr[], size_t n, const double value[])
{
    int tuned = 0;
    char buf[32];
    BEGIN(function, MASK_SET);
    if (!n)
        return RT_OK;
    NOT_NULL(function, vr);
    NOT_NULL(function, value);
    for (size_t i = 0; i < n; i++) {  /* all checked before any is set */
        unsigned r = vr[i];
        if (r >= N_VISIBLE)
            return unknown_vr(c, function, r);
        if (r >= N_VARS)
            return FAIL("%s: time is the independent variable and cannot be set", function);
        if (!isfinite(value[i]))
            return FAIL("%s: %s = %s: must be a finite number (%s)", function, NAMES[r],
                        repr(value[i], buf, sizeof buf), DESCRIPTIONS[r]);
        if (CALCULATED[r])
            return FAIL("%s: %s is calculated by the FMU and cannot be set", function, NAMES[r]);
        if ((c->s.phase & RUNNING) && CAUSALITY[r] != CAUSALITY_INPUT && !TUNABLE[r])
            return FAIL("%s: %s is a %s and can only be set before " F_EXIT_INIT, function, NAMES[r],
                        CAUSALITY[r] == CAUSALITY_PARAMETER ? "fixed parameter" : "start value");
        if (c->s.phase == CONTINUOUS_TIME_MODE && TUNABLE[r])
            return FAIL("%s: %s is a tunable parameter: it can be set in event mode, not in "
                        "continuous-time mode", function, NAMES[r]);
        tuned |= TUNABLE[r];
    }
    if ((c->s.phase & RUNNING) && tuned) { /* new gains: checked, refused as a whole */
        char message[512];
        State s = c->s;
        for (size_t i = 0; i < n; i++)
            s.v[vr[i]] = value[i];
        if (!model_check_parameters(s.v, message, sizeof message))
            return FAIL("%s: %s", function, message);
        if (model_tuned(c->model, s.v, s.w, message, sizeof message) != 1)
            return FAIL("%s: %s", function, message);
        c->s = s;
        return RT_OK;
    }
    for (size_t i = 0; i < n; i++)
        c->s.v[vr[i]] = value[i];
    if (!(c->s.phase & RUNNING))
        model_update_calculated(c->model, c->s.v);
    return RT_OK;
}

/* Get or set of a type the FMU has no variable of: fine for no variables, else Error. */
static Status no_such(void *comp, const char *function, const char *type, int mask, const unsigned vr[], size_t n)
{
    BEGIN(function, mask);
    return n ? FAIL("%s: " MODEL_IDENTIFIER " has no %s variables (value reference %u)", function, type,
                    vr ? (unsigned)vr[0] : 0u)
             : RT_OK;
}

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

/* One communication step. A step the model refuses leaves the model at the start of the
   step, in phase STEP_FAILED (the same step cannot succeed: the host is asked to end the
   run), and returns *refused* (the layer's status for it) with the reason logged. */
static Status do_step(void *comp, const char *function, double t, double h, Status refused)
{
    char message[512], a[32], b[32];
    State s;
    int result;
    BEGIN(function, STEP_COMPLETE);
    if (!(h > 0.0 && isfinite(h)))
        return FAIL("%s: communicationStepSize = %s: must be positive and finite", function, repr(h, a, sizeof a));
    if (!isfinite(t) || !isfinite(t + h))
        return FAIL("%s: currentCommunicationPoint = %s: must be finite", function, repr(t, a, sizeof a));
    if (!same_time(t, c->s.time, h))
        return FAIL("%s: currentCommunicationPoint = %s s is not the FMU's time %s s (a gap or an overlap; use "
                    F_SET_STATE " to go back)", function, repr(t, a, sizeof a), repr(c->s.time, b, sizeof b));
    s = c->s;
    result = model_do_step(c->model, s.v, s.w, t, h, s.tolerance, message, sizeof message);
    if (result == 0) {
        c->s.phase = STEP_FAILED;
        c->s.last_step = RT_DISCARD;
        logf_(c, refused, "%s from t = %s s: %s", function, repr(t, a, sizeof a), message);
        return refused;
    }
    if (result != 1)
        return FAIL("%s from t = %s s: %s", function, repr(t, a, sizeof a), message);
    s.time = t + h;
    s.last_step = RT_OK;
    c->s = s;
    return RT_OK;
}

/* ---- FMU states ----------------------------------------------------------------------- */
static Status get_state(void *comp, const char *function, void **state)
{
    Saved *saved;
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    if (*state) { /* a state given back to be reused */
        saved = find_state(*state);
        if (!saved)
            return FAIL("%s: *FMUState is not a state of " MODEL_IDENTIFIER " (NULL for a new one, or one this "
                        "FMU returned and that was not freed)", function);
    } else {
        saved = new_state(c);
        if (!saved)
            return FAIL("%s: out of memory", function);
    }
    saved->s = c->s;
    *state = saved;
    return RT_OK;
}

/* The state's values: finite, a phase, and past initialization the rules of the
   parameters and of the state (0 and a message when not). */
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
        snprintf(msg, n, "phase %d in the state is not a state of the FMU", (int)s->phase);
        return 0;
    }
    if (s->last_step != RT_OK && s->last_step != RT_DISCARD) {
        snprintf(msg, n, "last doStep status %d in the state is not OK or Discard", (int)s->last_step);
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

static Status set_state(void *comp, const char *function, void *state)
{
    char message[512];
    Saved *saved;
    State t;
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    saved = find_state(state);
    if (!saved)
        return FAIL("%s: FMUState is not a state of " MODEL_IDENTIFIER " (one that " F_GET_STATE " or "
                    F_DESERIALIZE " returned and that was not freed)", function);
    /* the model's hooks rebuild what they keep from it; on failure nothing changes */
    t = saved->s;
    if (model_restored(c->model, t.v, t.w, t.phase, t.tolerance, message, sizeof message) != 1)
        return FAIL("%s: %s", function, message);
    c->s = t;
    return RT_OK;
}

static Status free_state(void *comp, const char *function, void **state)
{
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    if (!*state)
        return RT_OK;
    if (!free_states(*state, NULL))
        return FAIL("%s: *FMUState is not a state of " MODEL_IDENTIFIER " (freed already?)", function);
    *state = NULL;
    return RT_OK;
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

static Status serialized_size(void *comp, const char *function, void *state, size_t *size)
{
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, size);
    if (!state || !find_state(state))
        return FAIL("%s: FMUState is not a state of " MODEL_IDENTIFIER, function);
    *size = sizeof(Header) + sizeof(State);
    return RT_OK;
}

static Status serialize(void *comp, const char *function, void *state, unsigned char bytes[], size_t size)
{
    Saved *saved;
    Header h;
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, bytes);
    saved = state ? find_state(state) : NULL;
    if (!saved)
        return FAIL("%s: FMUState is not a state of " MODEL_IDENTIFIER, function);
    if (size < sizeof h + sizeof(State))
        return FAIL("%s: size = %u bytes is too small (the serialized size is %u)", function, (unsigned)size,
                    (unsigned)(sizeof h + sizeof(State)));
    make_header(&h);
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, &saved->s, sizeof(State));
    return RT_OK;
}

static Status deserialize(void *comp, const char *function, const unsigned char bytes[], size_t size, void **state)
{
    Header mine, theirs;
    State s;
    Saved *saved;
    char message[512];
    BEGIN(function, ANY_PHASE);
    NOT_NULL(function, state);
    if (size && !bytes)
        return FAIL("%s: argument serializedState must not be NULL", function);
    make_header(&mine);
    if (size < sizeof theirs || (memcpy(&theirs, bytes, sizeof theirs), memcmp(theirs.magic, mine.magic, sizeof mine.magic)))
        return FAIL("%s: these %u bytes are not a serialized helifmu FMU state", function, (unsigned)size);
    theirs.model[sizeof theirs.model - 1] = theirs.guid[sizeof theirs.guid - 1] = '\0';
    if (theirs.version != mine.version || strcmp(theirs.model, mine.model) || strcmp(theirs.guid, mine.guid) ||
        theirs.state_size != mine.state_size || theirs.n_vars != mine.n_vars || theirs.n_internal != mine.n_internal)
        return FAIL("%s: the state is of %s %s (format %u), not of this FMU, " MODEL_IDENTIFIER " " MODEL_GUID
                    " (format %u)", function, theirs.model, theirs.guid, (unsigned)theirs.version,
                    (unsigned)SERIAL_VERSION);
    if (size != sizeof theirs + sizeof(State))
        return FAIL("%s: %u bytes: a state of this FMU has %u", function, (unsigned)size,
                    (unsigned)(sizeof theirs + sizeof(State)));
    memcpy(&s, bytes + sizeof theirs, sizeof s);
    if (!check_state(&s, message, sizeof message))
        return FAIL("%s: %s", function, message);
    if (*state) {
        saved = find_state(*state);
        if (!saved)
            return FAIL("%s: *FMUState is not a state of " MODEL_IDENTIFIER " (NULL for a new one)", function);
    } else {
        saved = new_state(c);
        if (!saved)
            return FAIL("%s: out of memory", function);
    }
    saved->s = s;
    *state = saved;
    return RT_OK;
}

/* ---- Model Exchange -------------------------------------------------------------------- */
#ifdef MODEL_EXCHANGE
/* The derivatives at the present state and inputs into v (the DERIVED variables and those
   that are states too); Discard at the body-123 singularity, as a co-simulation step;
   before initialization ends, Error for parameters that break their rules (not checked
   yet). */
static Status update_derivatives(Instance *c, const char *function)
{
    char message[512];
    double dx[N_STATES];
    if ((c->s.phase & (INSTANTIATED | INITIALIZATION)) && !model_check_parameters(c->s.v, message, sizeof message))
        return FAIL("%s: %s", function, message);
    if (!model_check_state(c->s.v, message, sizeof message)) {
        logf_(c, RT_DISCARD, "%s at t = %.17g s: %s", function, c->s.time, message);
        return RT_DISCARD;
    }
    model_derivatives(c->model, c->s.v, c->s.w, dx);
    for (int i = 0; i < N_STATES; i++)
        if (DERIVED[DERIVATIVE_VR[i]])
            c->s.v[DERIVATIVE_VR[i]] = dx[i];
    return RT_OK;
}

/* BEGIN of the functions of Model Exchange only: a Co-Simulation instance of the same FMU
   refuses them in every phase. */
#define ME_BEGIN(function, mask)                                                            \
    BEGIN(function, mask);                                                                  \
    if (!c->model_exchange)                                                                 \
    return FAIL("%s: the instance is Co-Simulation (Model Exchange only)", function)

static Status set_time(void *comp, const char *function, double time)
{
    char a[32];
    ME_BEGIN(function, EVENT_MODE | CONTINUOUS_TIME_MODE);
    if (!isfinite(time))
        return FAIL("%s: time = %s: must be a finite number", function, repr(time, a, sizeof a));
    c->s.time = time;
    return RT_OK;
}

static Status wrong_nx(Instance *c, const char *function, size_t nx)
{
    return FAIL("%s: nx = %u: the FMU has %d continuous states", function, (unsigned)nx, N_STATES);
}

static Status set_continuous_states(void *comp, const char *function, const double x[], size_t nx)
{
    char a[32];
    ME_BEGIN(function, CONTINUOUS_TIME_MODE);
    if (nx != N_STATES)
        return wrong_nx(c, function, nx);
    NOT_NULL(function, x);
    for (int i = 0; i < N_STATES; i++)
        if (!isfinite(x[i]))
            return FAIL("%s: %s = %s: must be a finite number", function, NAMES[STATE_VR[i]], repr(x[i], a, sizeof a));
    for (int i = 0; i < N_STATES; i++)
        c->s.v[STATE_VR[i]] = x[i];
    return RT_OK;
}

static Status get_continuous_states(void *comp, const char *function, double x[], size_t nx)
{
    ME_BEGIN(function, INITIALIZATION | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    if (nx != N_STATES)
        return wrong_nx(c, function, nx);
    NOT_NULL(function, x);
    for (int i = 0; i < N_STATES; i++)
        x[i] = c->s.v[STATE_VR[i]];
    return RT_OK;
}

static Status get_derivatives(void *comp, const char *function, double dx[], size_t nx)
{
    Status status;
    ME_BEGIN(function, MASK_DERIVATIVES);
    if (nx != N_STATES)
        return wrong_nx(c, function, nx);
    NOT_NULL(function, dx);
    status = update_derivatives(c, function);
    if (status != RT_OK)
        return status;
    for (int i = 0; i < N_STATES; i++)
        dx[i] = c->s.v[DERIVATIVE_VR[i]];
    return RT_OK;
}

static Status get_nominals(void *comp, const char *function, double x_nominal[], size_t nx, int mask)
{
    ME_BEGIN(function, mask);
    if (nx != N_STATES)
        return wrong_nx(c, function, nx);
    NOT_NULL(function, x_nominal);
    for (int i = 0; i < N_STATES; i++)
        x_nominal[i] = 1.0;
    return RT_OK;
}

static Status get_event_indicators(void *comp, const char *function, size_t ni)
{
    ME_BEGIN(function, INITIALIZATION | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED);
    return ni ? FAIL("%s: ni = %u: the FMU has no event indicators", function, (unsigned)ni) : RT_OK;
}

static Status enter_event_mode(void *comp, const char *function)
{
    ME_BEGIN(function, EVENT_MODE | CONTINUOUS_TIME_MODE);
    c->s.phase = EVENT_MODE;
    return RT_OK;
}

static Status enter_continuous_time_mode(void *comp, const char *function)
{
    ME_BEGIN(function, EVENT_MODE);
    c->s.phase = CONTINUOUS_TIME_MODE;
    return RT_OK;
}

/* A state at the body-123 singularity asks the host to end the simulation (the derivatives
   would divide by cos q5 = 0), with the reason in the log. The flags are the caller's
   (never NULL: the layer checks the host's pointers). */
static Status completed_integrator_step(void *comp, const char *function, int *enter_event_mode,
                                        int *terminate_simulation)
{
    char message[512];
    ME_BEGIN(function, CONTINUOUS_TIME_MODE);
    *enter_event_mode = 0;
    *terminate_simulation = 0;
    if (!model_check_state(c->s.v, message, sizeof message)) {
        logf_(c, RT_DISCARD, "%s at t = %.17g s: %s: the simulation must end", function, c->s.time, message);
        *terminate_simulation = 1;
    }
    return RT_OK;
}

static int index_in(const unsigned *table, int n, unsigned vr)
{
    for (int k = 0; k < n; k++)
        if (table[k] == vr)
            return k;
    return -1;
}

/* d unknown / d known from the symbolic Jacobian J of the derivation: for a state
   derivative its entry (a state that no derivative depends on, q7, has a zero column; a
   derivative that is a constant, u7, a zero row); for an output that is a state, 1 by
   itself. */
static double partial(const double *J, unsigned unknown, unsigned known)
{
    int s = index_in(DERIVATIVE_VR, N_STATES, unknown);
    double d = 0.0;
    if (s < 0)
        return unknown == known ? 1.0 : 0.0;
    for (int e = 0; e < N_JACOBIAN && STATE_ROW[s] >= 0; e++)
        if (J_ROW[e] == STATE_ROW[s] && KNOWN_VR[J_COL[e]] == known)
            d += J[e];
    return d;
}

/* Directional (sensitivity_i = sum_j d unknown_i/d known_j seed_j) or, *adjoint*,
   adjoint derivatives (sensitivity_j = sum_i seed_i d unknown_i/d known_j) of state
   derivatives and outputs that are states by continuous states and inputs. */
static Status partial_derivatives(void *comp, const char *function, int mask, int adjoint, const unsigned unknowns[],
                                  size_t nu, const unsigned knowns[], size_t nk, const double seed[],
                                  double sensitivity[])
{
    char message[512];
    double J[N_JACOBIAN > 0 ? N_JACOBIAN : 1];
    BEGIN(function, mask);
    if (!c->model_exchange) /* the Co-Simulation interface does not provide them */
        return FAIL("%s: the instance is Co-Simulation; partial derivatives are provided in Model Exchange",
                    function);
    if (nu && !unknowns)
        return FAIL("%s: argument unknowns must not be NULL", function);
    if (nk && !knowns)
        return FAIL("%s: argument knowns must not be NULL", function);
    if ((adjoint ? nu : nk) && !seed)
        return FAIL("%s: argument seed must not be NULL", function);
    if ((adjoint ? nk : nu) && !sensitivity)
        return FAIL("%s: argument sensitivity must not be NULL", function);
    for (size_t j = 0; j < nk; j++)
        if (knowns[j] >= N_VARS || (index_in(KNOWN_VR, N_KNOWN, knowns[j]) < 0 &&
                                    index_in(STATE_VR, N_STATES, knowns[j]) < 0))
            return FAIL("%s: value reference %u is not a continuous state or an input", function, (unsigned)knowns[j]);
    for (size_t i = 0; i < nu; i++)
        if (unknowns[i] >= N_VARS || (index_in(DERIVATIVE_VR, N_STATES, unknowns[i]) < 0 &&
                                      index_in(STATE_VR, N_STATES, unknowns[i]) < 0))
            return FAIL("%s: value reference %u is not a state derivative or an output that is a state", function,
                        (unsigned)unknowns[i]);
    if (!model_check_state(c->s.v, message, sizeof message)) {
        logf_(c, RT_DISCARD, "%s at t = %.17g s: %s", function, c->s.time, message);
        return RT_DISCARD;
    }
    model_jacobian(c->s.v, J);
    for (size_t k = 0; k < (adjoint ? nk : nu); k++)
        sensitivity[k] = 0.0;
    for (size_t i = 0; i < nu; i++)
        for (size_t j = 0; j < nk; j++) {
            double d = partial(J, unknowns[i], knowns[j]);
            if (adjoint)
                sensitivity[j] += seed[i] * d;
            else
                sensitivity[i] += d * seed[j];
        }
    return RT_OK;
}
#endif
