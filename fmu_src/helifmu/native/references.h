/*
 * The native References' hooks for fmu.c: the compiled-in rows, piecewise constant: at time
 * t the last row whose time is at or before t (within 1e-9 s relative), the first row
 * before it; as helifmu/fmi/loop_slaves.py. w[0] is the time shown.
 */
static void show(double *v, double *w, double t)
{
    double limit = t + 1e-9 * fmax(1.0, fabs(t));
    int i = 0;
    while (i < N_ROWS && ROW_TIMES[i] <= limit)
        i++;
    i = i > 0 ? i - 1 : 0;
    for (int j = 0; j < N_REFS; j++)
        v[REF_VR[j]] = ROWS[i][j];
    w[0] = t;
}

static void model_update_calculated(double *v) { (void)v; }

static void model_started(double *v, double *w, double start) { show(v, w, start); }

static int model_initialize(double *v, double *w, char *msg, size_t n)
{
    (void)v; (void)w; (void)msg; (void)n;
    return 1;
}

static void model_tuned(const double *v, double *w) { (void)v; (void)w; }

static int model_do_step(double *v, double *w, double t, double h, double tol, char *msg, size_t n)
{
    (void)tol; (void)msg; (void)n;
    show(v, w, t + h);
    return 1;
}
