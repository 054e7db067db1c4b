/*
 * The native Controller's hooks for fmu.c: sampled at the start of each communication step
 * and held over it, as helifmu/fmi/loop_slaves.py. Included by the generated model.h after
 * model_constants and control_law.
 */
static void model_update_calculated(double *v) { (void)v; }

static void model_started(double *v, double *w, double start) { (void)v; (void)w; (void)start; }

static void command(double *v, double *w, double h, int advance)
{
    double out[N_LAW];
    control_law(v, w, h, out);
    for (int i = 0; i < N_COMMANDS; i++)
        v[COMMAND_VR[i]] = out[i];
    if (advance)
        for (int i = 0; i < N_XI; i++)
            w[i] = out[N_LAW - N_XI + i];
}

static int model_initialize(double *v, double *w, char *msg, size_t n)
{
    (void)msg;
    (void)n;
    model_constants(v, w + N_XI);
    for (int i = 0; i < N_XI; i++)
        w[i] = 0.0;
    command(v, w, 0.0, 0);
    return 1;
}

static void model_tuned(const double *v, double *w) { model_constants(v, w + N_XI); }

static int model_do_step(double *v, double *w, double t, double h, double tol, char *msg, size_t n)
{
    (void)t; (void)tol; (void)msg; (void)n;
    command(v, w, h, 1);
    return 1;
}
