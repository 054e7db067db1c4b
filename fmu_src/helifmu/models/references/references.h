/*
 * The native References' hooks for runtime.h: the compiled-in rows, piecewise constant: at time
 * t the last row whose time is at or before t (runtime/steptable.h, as helifmu/steptable.py
 * plays it). w[0] is the time shown.
 */
#include "steptable.h"

#define N_INTERNAL 1

static int native_model; /* the hooks keep nothing outside State */

static void *model_instantiate(const char *resources, char *msg, size_t n)
{
    (void)resources; (void)msg; (void)n;
    return &native_model;
}

static void model_free(void *m) { (void)m; }

static void show(double *v, double *w, double t)
{
    int i = steptable_row(ROW_TIMES, N_ROWS, t);
    for (int j = 0; j < N_REFS; j++)
        v[REF_VR[j]] = ROWS[i][j];
    w[0] = t;
}

static void model_update_calculated(void *m, double *v) { (void)m; (void)v; }

static void model_started(void *m, double *v, double *w, double start) { (void)m; show(v, w, start); }

static int model_initialize(void *m, double *v, double *w, double tol, char *msg, size_t n)
{
    (void)m; (void)v; (void)w; (void)tol; (void)msg; (void)n;
    return 1;
}

static int model_tuned(void *m, const double *v, double *w, char *msg, size_t n)
{
    (void)m; (void)v; (void)w; (void)msg; (void)n;
    return 1;
}

/* The rows shown are those of the state's time. */
static int model_restored(void *m, double *v, double *w, int phase, double tol, char *msg, size_t n)
{
    (void)m; (void)phase; (void)tol; (void)msg; (void)n;
    show(v, w, w[0]);
    return 1;
}

static int model_do_step(void *m, double *v, double *w, double t, double h, double tol, char *msg, size_t n)
{
    (void)m; (void)tol; (void)msg; (void)n;
    show(v, w, t + h);
    return 1;
}
