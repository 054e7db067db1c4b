/*
 * FMI 2.0 (Co-Simulation, and Model Exchange where model.h defines MODEL_EXCHANGE) over the
 * runtime of runtime.h: each function is a call of the runtime with its name, the phase
 * names and the status functions (fmi2Get*Status) are FMI 2.0's own.
 */
#ifndef _WIN32
#define _GNU_SOURCE /* dladdr, RTLD_DEFAULT and setenv of python.h */
#endif
#include "fmi2Functions.h"

typedef fmi2CallbackFunctions Host;

/* Pass *text* to the host's logger as the message. FMI 2.0 makes the message a printf
   format; hosts such as fmpy print it as is, others (FMI Library) format it: so the text is
   the message, every '%' doubled, and no arguments follow. */
static void host_log(const Host *cb, const char *name, int status, const char *text)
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
    cb->logger(cb->componentEnvironment, name, (fmi2Status)status, categories[status], escaped);
}

#define F_GET_STATE "fmi2GetFMUstate"
#define F_SET_STATE "fmi2SetFMUstate"
#define F_DESERIALIZE "fmi2DeSerializeFMUstate"
#define F_EXIT_INIT "fmi2ExitInitializationMode"
#define TOKEN_NAME "fmuGUID"
#define TOKEN_WORD "GUID"
#define F_ENTER_EVENT "fmi2EnterEventMode"
#define F_COMPLETED "fmi2CompletedIntegratorStep"
/* As the Reference-FMUs: loggingOn = fmi2False turns off only the debug messages (status OK;
   which categories it sets is the FMU's choice, section 2.1.5): the categories of Warning,
   Discard, Error and Fatal stay on until fmi2SetDebugLogging turns them off. */
#define LOG_INITIAL(on) ((on) ? LOG_ALL : LOG_ALL & ~LOG_BIT(RT_OK))

/* ---- the phases each function is allowed in (sections 3.2.3 and 4.2.4) ---------------- */
/* those that runtime.h and model_exchange.h take from the layer */
#define MASK_GET (INITIALIZATION | STEP_COMPLETE | STEP_FAILED | TERMINATED | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_SET (INSTANTIATED | INITIALIZATION | STEP_COMPLETE | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_DERIVATIVES (EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED)
/* section 3.2.3: fmi2EnterEventMode in Event Mode too */
#define MASK_ENTER_EVENT (EVENT_MODE | CONTINUOUS_TIME_MODE)
/* this file's own */
#define MASK_STATUS (STEP_COMPLETE | STEP_FAILED | TERMINATED)
#define MASK_NEW_DISCRETE_STATES EVENT_MODE
#define MASK_COMPLETED_STEP CONTINUOUS_TIME_MODE
#define MASK_NOMINALS (INSTANTIATED | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED)
#define MASK_PARTIALS (INITIALIZATION | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED)

#include "runtime.h"

/* The phases of FMI 2.0 (sections 3.2.3 and 4.2.4). */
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

/* ---- instances ------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    char refusal[160] = "";
    (void)visible;
    if (!cb)
        return NULL;
#ifdef MODEL_EXCHANGE
    if (type != fmi2CoSimulation && type != fmi2ModelExchange)
        snprintf(refusal, sizeof refusal, "fmuType = %d: not fmi2ModelExchange (0) or fmi2CoSimulation (1)",
                 (int)type);
#else
    if (type != fmi2CoSimulation)
        snprintf(refusal, sizeof refusal,
                 "fmuType = %d: " MODEL_IDENTIFIER " is a Co-Simulation FMU only (fmi2CoSimulation = 1)", (int)type);
#endif
    return instantiate("fmi2Instantiate", name, guid, resources, cb, LOG_INITIAL(logging), type == fmi2ModelExchange,
                       refusal[0] ? refusal : NULL);
}

void fmi2FreeInstance(fmi2Component comp) { free_instance(comp); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    return (fmi2Status)set_debug_logging(comp, "fmi2SetDebugLogging", on, n, cat);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{
    return (fmi2Status)setup_experiment(comp, "fmi2SetupExperiment", tol_defined, tol, start, stop_defined, stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    return (fmi2Status)enter_initialization(comp, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    return (fmi2Status)exit_initialization(comp, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp) { return (fmi2Status)terminate(comp, "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component comp) { return (fmi2Status)reset(comp, "fmi2Reset"); }

/* ---- values --------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    return (fmi2Status)get_real(comp, "fmi2GetReal", vr, n, value);
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    return (fmi2Status)set_real(comp, "fmi2SetReal", vr, n, value);
}

#define NO_SUCH(function, type, mask) \
    { (void)value; return (fmi2Status)no_such(comp, function, type, mask, vr, n); }
#if !N_INTEGERS
fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
    NO_SUCH("fmi2GetInteger", "Integer", MASK_GET)
#endif
#if N_BOOLEANS
BOOLEAN_FUNCTIONS(fmi2Boolean)
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    return (fmi2Status)get_booleans_fmi2Boolean(comp, "fmi2GetBoolean", vr, n, value);
}
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    return (fmi2Status)set_booleans_fmi2Boolean(comp, "fmi2SetBoolean", vr, n, value);
}
#else
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
    NO_SUCH("fmi2GetBoolean", "Boolean", MASK_GET)
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
    NO_SUCH("fmi2SetBoolean", "Boolean", MASK_SET)
#endif
#if N_INTEGERS
INTEGER_FUNCTIONS(fmi2Integer)
fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    return (fmi2Status)get_integers_fmi2Integer(comp, "fmi2GetInteger", vr, n, value);
}
fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    return (fmi2Status)set_integers_fmi2Integer(comp, "fmi2SetInteger", vr, n, value);
}
#else
fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
    NO_SUCH("fmi2SetInteger", "Integer", MASK_SET)
#endif
#if N_STRINGS
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    return (fmi2Status)get_strings(comp, "fmi2GetString", vr, n, value);
}
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    return (fmi2Status)set_strings(comp, "fmi2SetString", vr, n, value);
}
#else
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[])
    NO_SUCH("fmi2GetString", "String", MASK_GET)
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
    NO_SUCH("fmi2SetString", "String", MASK_SET)
#endif

/* ---- stepping ------------------------------------------------------------------------- */
/* A refused step is fmi2Discard, and the FMU asks to be terminated
   (fmi2GetBooleanStatus(fmi2Terminated)): the same step cannot succeed. */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    (void)no_prior;
    return (fmi2Status)do_step(comp, "fmi2DoStep", t, h, RT_DISCARD);
}

fmi2Status fmi2CancelStep(fmi2Component comp) { return (fmi2Status)not_provided(comp, "fmi2CancelStep"); }

/* The status of the last step (fmi2GetStatus), the time reached (fmi2GetRealStatus) and
   whether the FMU asks to be terminated (fmi2GetBooleanStatus); no other kinds. */
static Status step_status(fmi2Component comp, const char *function, int kind, int provided, const char *which,
                          const void *value)
{
    Status status = phase_allows(comp, function, MASK_STATUS);
    if (status != RT_OK)
        return status;
    if (!value)
        return refuse(comp, "%s: argument value must not be NULL", function);
    if (kind != provided)
        return refuse(comp, "%s: status kind %d is not provided%s", function, kind, which);
    return RT_OK;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value)
{
    Status status = step_status(comp, "fmi2GetStatus", kind, fmi2DoStepStatus, " (only fmi2DoStepStatus)", value);
    if (status == RT_OK)
        *value = (fmi2Status)((Instance *)comp)->s.last_step;
    return (fmi2Status)status;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value)
{
    Status status = step_status(comp, "fmi2GetRealStatus", kind, fmi2LastSuccessfulTime,
                                " (only fmi2LastSuccessfulTime)", value);
    if (status == RT_OK)
        *value = ((Instance *)comp)->s.time;
    return (fmi2Status)status;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Integer *value)
{
    (void)value;
    return (fmi2Status)step_status(comp, "fmi2GetIntegerStatus", kind, -1, "", &kind);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Boolean *value)
{
    Status status = step_status(comp, "fmi2GetBooleanStatus", kind, fmi2Terminated, " (only fmi2Terminated)", value);
    if (status == RT_OK)
        *value = ((Instance *)comp)->s.phase == STEP_COMPLETE ? fmi2False : fmi2True;
    return (fmi2Status)status;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2String *value)
{
    (void)value;
    return (fmi2Status)step_status(comp, "fmi2GetStringStatus", kind, -1, "", &kind);
}

/* ---- FMU states ----------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    return (fmi2Status)get_state(comp, "fmi2GetFMUstate", state);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    return (fmi2Status)set_state(comp, "fmi2SetFMUstate", state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    return (fmi2Status)free_state(comp, "fmi2FreeFMUstate", state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    return (fmi2Status)serialized_size(comp, "fmi2SerializedFMUstateSize", state, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    return (fmi2Status)serialize(comp, "fmi2SerializeFMUstate", state, (unsigned char *)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    return (fmi2Status)deserialize(comp, "fmi2DeSerializeFMUstate", (const unsigned char *)bytes, size, state);
}

/* ---- Model Exchange -------------------------------------------------------------------- */
#ifdef MODEL_EXCHANGE
fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) { return (fmi2Status)set_time(comp, "fmi2SetTime", time); }

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    return (fmi2Status)set_continuous_states(comp, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    return (fmi2Status)get_continuous_states(comp, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t nx)
{
    return (fmi2Status)get_derivatives(comp, "fmi2GetDerivatives", dx, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    return (fmi2Status)get_nominals(comp, "fmi2GetNominalsOfContinuousStates", x_nominal, nx, MASK_NOMINALS);
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real indicators[], size_t ni)
{
    (void)indicators;
    return (fmi2Status)get_event_indicators(comp, "fmi2GetEventIndicators", ni);
}

fmi2Status fmi2EnterEventMode(fmi2Component comp) { return (fmi2Status)enter_event_mode(comp, "fmi2EnterEventMode"); }

/* No discrete states, no events: every flag false. */
fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info)
{
    Status status = phase_allows(comp, "fmi2NewDiscreteStates", MASK_NEW_DISCRETE_STATES);
    if (status != RT_OK)
        return (fmi2Status)status;
    if (!info)
        return (fmi2Status)refuse(comp, "fmi2NewDiscreteStates: argument info must not be NULL");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp)
{
    return (fmi2Status)enter_continuous_time_mode(comp, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean no_prior, fmi2Boolean *enter_event_mode,
                                       fmi2Boolean *terminate_simulation)
{
    int enter = 0, end = 0;
    Status status = phase_allows(comp, "fmi2CompletedIntegratorStep", MASK_COMPLETED_STEP);
    (void)no_prior;
    if (status != RT_OK)
        return (fmi2Status)status;
    if (!enter_event_mode || !terminate_simulation)
        return (fmi2Status)refuse(comp, "fmi2CompletedIntegratorStep: arguments enterEventMode and "
                                  "terminateSimulation must not be NULL");
    status = completed_integrator_step(comp, "fmi2CompletedIntegratorStep", &enter, &end);
    *enter_event_mode = enter;
    *terminate_simulation = end;
    return (fmi2Status)status;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[])
{
    return (fmi2Status)partial_derivatives(comp, "fmi2GetDirectionalDerivative", MASK_PARTIALS, 0, u, nu, z, nz, dz,
                                           du);
}
#else
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return (fmi2Status)not_provided(comp, "fmi2GetDirectionalDerivative");
}
#endif

/* ---- not provided --------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return (fmi2Status)not_provided(comp, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return (fmi2Status)not_provided(comp, "fmi2GetRealOutputDerivatives");
}
