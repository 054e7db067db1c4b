/*
 * The native Controller's hooks for runtime.h: sampled at the start of each communication step
 * and held over it, as helifmu/models/controller/hooks.py. Included by the generated model.h after
 * model_constants and control_law.
 */
static int native_model; /* the hooks keep nothing outside State */

static void *model_instantiate(const char *resources, char *msg, size_t n)
{
    (void)resources; (void)msg; (void)n;
    return &native_model;
}

static void model_free(void *m) { (void)m; }


static void model_started(void *m, double *v, double *w, double start) { (void)m; (void)v; (void)w; (void)start; }

static void command(double *v, double *w, double h, int advance)
{
    double out[N_LAW];
    control_law(v, w, h, out);
    for (int i = 0; i < N_COMMANDS; i++)
        v[COMMAND_VR[i]] = out[i];
    if (advance)
        for (int i = 0; i < N_STATE; i++)
            w[i] = out[N_LAW - N_STATE + i];
}

/* the state at initialization, as FlightController.start: no integral, the shaper at the
   measured position and velocity; the commands from it */
static int model_initialize(void *m, double *v, double *w, double tol, char *msg, size_t n)
{
    (void)m; (void)tol; (void)msg; (void)n;
    model_constants(v, w + N_STATE);
    for (int i = 0; i < N_STATE; i++)
        w[i] = 0.0;
    for (int i = 0; i < 6; i++)
        w[3 + i] = v[SHAPER_START_VR[i]];
    command(v, w, 0.0, 0);
    return 1;
}

/* Before initialization ends the commands are those it would give, from the inputs and
   parameters set so far, as the InitialUnknowns' dependencies say (FMI 2.0 section 2.2.8,
   FMI 3.0 section 2.4.8); parameters that break a rule leave them (the exit refuses). */
static void model_update_calculated(void *m, double *v)
{
    char msg[512];
    double w[N_INTERNAL];
    if (model_check_parameters(v, msg, sizeof msg))
        model_initialize(m, v, w, 0.0, msg, sizeof msg);
}

static int model_tuned(void *m, const double *v, double *w, char *msg, size_t n)
{
    (void)m; (void)msg; (void)n;
    model_constants(v, w + N_STATE);
    return 1;
}

/* The constants are not taken from a state: they are computed again from its parameters. */
static int model_restored(void *m, double *v, double *w, int phase, double tol, char *msg, size_t n)
{
    (void)m; (void)tol; (void)msg; (void)n;
    if (phase & (STEP_COMPLETE | STEP_FAILED | TERMINATED))
        model_constants(v, w + N_STATE);
    return 1;
}

static int model_do_step(void *m, double *v, double *w, double t, double h, double tol, char *msg, size_t n)
{
    (void)m; (void)t; (void)tol; (void)msg; (void)n;
    command(v, w, h, 1);
    return 1;
}
