/*
 * FMI 2.0 co-simulation runtime of the native Helicopter FMU (C99, no Python).
 *
 * The model (variable table, equations of motion, parameter rules) comes from the generated
 * model.h, written by helifmu.native.generate from the same variable table and the same
 * derivation as the pythonfmu FMU. This file is the FMI plumbing and the integrator, the
 * same Dormand-Prince 5(4) with the same error control as helifmu/integrator.py, so that
 * the two FMUs agree to round-off.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define SAFETY 0.9
#define FAC_MIN 0.2
#define FAC_MAX 5.0
#define MAX_STEPS 100000
#define SINGULARITY_COS 1e-6

typedef enum { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED } Phase;

typedef struct {
    /* everything that determines the future: the FMU state is a copy of this */
    double v[N_VARS];        /* values by value reference */
    double k[N_CONSTANTS];   /* constants of the equations for the parameters */
    double time, start_time, tolerance, h;  /* h: proposed step, 0 until the first */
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

/* ---- integrator: DOPRI5, as helifmu/integrator.py ------------------------------------ */
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561, A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247, A64 = 49.0 / 176,
                    A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784,
                    B6 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920, E5 = -17253.0 / 339200,
                    E6 = 22.0 / 525, E7 = -1.0 / 40;

static int finite_all(const double *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

static double norm(const double *v, const double *y0, const double *y1, double rtol, double atol)
{
    double s = 0.0;
    for (int i = 0; i < N_X; i++) {
        double a = fabs(y0[i]), b = y1 ? fabs(y1[i]) : 0.0;
        double w = v[i] / (atol + rtol * (a > b ? a : b));
        s += w * w;
    }
    return sqrt(s / N_X);
}

static double initial_step(const double *k, const double *f, const double *y0, const double *k1,
                           double span, double tol)
{
    double d0 = norm(y0, y0, NULL, tol, tol), d1 = norm(k1, y0, NULL, tol, tol);
    double h0 = (d0 < 1e-5 || d1 < 1e-5 || !isfinite(d1)) ? 1e-6 : 0.01 * d0 / d1;
    double y1[N_X], k2[N_X], diff[N_X], d2, dm, h1;
    if (h0 > span)
        h0 = span;
    for (int i = 0; i < N_X; i++)
        y1[i] = y0[i] + h0 * k1[i];
    model_rhs(y1, f, k, k2);
    for (int i = 0; i < N_X; i++)
        diff[i] = k2[i] - k1[i];
    d2 = norm(diff, y0, NULL, tol, tol) / h0;
    if (!isfinite(d2))
        return h0 * 1e-3;
    dm = d1 > d2 ? d1 : d2;
    h1 = dm <= 1e-15 ? (1e-6 > h0 * 1e-3 ? 1e-6 : h0 * 1e-3) : pow(0.01 / dm, 0.2);
    if (h1 > 100.0 * h0)
        h1 = 100.0 * h0;
    return h1 < span ? h1 : span;
}

/* 0: reached t1; 1: singularity; 2: step size underflow; 3: too many steps */
static int integrate(State *s, const double *f, double t0, double t1, double *y)
{
    double k1[N_X], k2[N_X], k3[N_X], k4[N_X], k5[N_X], k6[N_X], k7[N_X], z[N_X], e[N_X], tmp[N_X];
    double t = t0, tol = s->tolerance, fac_max = FAC_MAX, h;
    model_rhs(y, f, s->k, k1);
    h = s->h > 0.0 ? s->h : initial_step(s->k, f, y, k1, t1 - t0, tol);
    for (int n = 0; n < MAX_STEPS; n++) {
        double remaining = t1 - t, err, h_step;
        int last = h >= remaining * (1.0 - 1e-12);
        h_step = last ? remaining : h;
        for (int i = 0; i < N_X; i++) tmp[i] = y[i] + h_step * (A21 * k1[i]);
        model_rhs(tmp, f, s->k, k2);
        for (int i = 0; i < N_X; i++) tmp[i] = y[i] + h_step * (A31 * k1[i] + A32 * k2[i]);
        model_rhs(tmp, f, s->k, k3);
        for (int i = 0; i < N_X; i++) tmp[i] = y[i] + h_step * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        model_rhs(tmp, f, s->k, k4);
        for (int i = 0; i < N_X; i++)
            tmp[i] = y[i] + h_step * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        model_rhs(tmp, f, s->k, k5);
        for (int i = 0; i < N_X; i++)
            tmp[i] = y[i] + h_step * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        model_rhs(tmp, f, s->k, k6);
        for (int i = 0; i < N_X; i++)
            z[i] = y[i] + h_step * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        model_rhs(z, f, s->k, k7);
        for (int i = 0; i < N_X; i++)
            e[i] = h_step * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        err = (finite_all(z, N_X) && finite_all(k7, N_X)) ? norm(e, y, z, tol, tol) : INFINITY;
        if (err <= 1.0) {
            double c_old = cos(y[Q5_INDEX]), c_new = cos(z[Q5_INDEX]), fac, h_new;
            if (fabs(c_new) < SINGULARITY_COS || ((c_old > 0.0) != (c_new > 0.0))) {
                y[Q5_INDEX] = z[Q5_INDEX]; /* for the message only */
                return 1;
            }
            fac = err > 0.0 ? SAFETY * pow(err, -0.2) : fac_max;
            h_new = h_step * (fac > fac_max ? fac_max : fac < FAC_MIN ? FAC_MIN : fac);
            memcpy(y, z, sizeof z);
            memcpy(k1, k7, sizeof k7);
            fac_max = FAC_MAX;
            if (last) {
                s->h = h_step < h ? (h_new > h ? h_new : h) : h_new;
                return 0;
            }
            t += h_step;
            h = h_new;
        } else {
            double fac = isfinite(err) ? SAFETY * pow(err, -0.2) : FAC_MIN;
            h = h_step * (fac < FAC_MIN ? FAC_MIN : fac);
            fac_max = 1.0;
            if (h < 1e-14 * fmax(fmax(fabs(t0), fabs(t1)), 1.0))
                return 2;
        }
    }
    return 3;
}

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
    memcpy(c->s.v, START, sizeof c->s.v);
    model_update_calculated(c->s.v);
    c->s.tolerance = DEFAULT_TOLERANCE;
    c->s.phase = INSTANTIATED;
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
    model_constants(c->s.v, c->s.k);
    if (fabs(cos(c->s.v[VR_Q5])) < SINGULARITY_COS)
        return ERROR("initial attitude: q5 = %.17g rad is at the body-123 singularity (|cos q5| < %g)",
                     c->s.v[VR_Q5], SINGULARITY_COS);
    c->s.time = c->s.start_time;
    c->s.h = 0.0;
    c->s.phase = STEPPING;
    model_update_calculated(c->s.v);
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
    if (!c)
        return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS)
            return ERROR("fmi2SetReal: value reference %u is not a Real variable (0..%d)", vr[i], N_VARS - 1);
        if (!isfinite(value[i]))
            return ERROR("%s = %g: must be a finite number (%s)", NAMES[vr[i]], value[i], DESCRIPTIONS[vr[i]]);
        if (CALCULATED[vr[i]])
            return ERROR("%s is calculated by the FMU and cannot be set", NAMES[vr[i]]);
        if (c->s.phase == STEPPING && CAUSALITY[vr[i]] != CAUSALITY_INPUT)
            return ERROR("%s can only be set before fmi2ExitInitializationMode", NAMES[vr[i]]);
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
    double y[N_X], f[N_U];
    int result;
    (void)no_prior;
    if (!c)
        return fmi2Error;
    if (c->s.phase != STEPPING)
        return ERROR("fmi2DoStep called before fmi2ExitInitializationMode");
    if (!(h > 0.0 && isfinite(h)))
        return ERROR("communicationStepSize = %g: must be positive and finite", h);
    if (!(fabs(t - c->s.time) <= 1e-9 * (1.0 + fabs(t))))
        return ERROR("currentCommunicationPoint = %.17g s does not match the FMU's time %.17g s", t, c->s.time);
    for (int i = 0; i < N_X; i++)
        y[i] = c->s.v[X_VR[i]];
    for (int i = 0; i < N_U; i++)
        f[i] = c->s.v[U_VR[i]];
    {
        double h_saved = c->s.h;
        result = integrate(&c->s, f, t, t + h, y);
        if (result) {
            c->s.h = h_saved;
            if (result == 1)
                logf_(c, fmi2Discard, "logStatusDiscard",
                      "doStep from t = %.17g s: pitch q5 = %.9g rad reached the body-123 singularity "
                      "(|cos q5| < %g): the kinematic equations (14) divide by cos q5", t, y[Q5_INDEX],
                      SINGULARITY_COS);
            else
                logf_(c, fmi2Discard, "logStatusDiscard", "doStep from t = %.17g s: %s", t,
                      result == 2 ? "the step size fell below its floor (the solution is too stiff or "
                                    "not finite)" : "100000 steps did not reach the end of the step");
            return fmi2Discard;
        }
    }
    for (int i = 0; i < N_X; i++)
        c->s.v[X_VR[i]] = y[i];
    model_advance_extra(c->s.v, h);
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
