/*
 * The native Helicopter's hooks for runtime.h: eqs. (14) and (34) integrated by dopri5.h over
 * each communication step with the inputs held. Included by the generated model.h after
 * model_constants and model_rhs.
 */
#include "dopri5.h"

#define N_INTERNAL (N_CONSTANTS + 1) /* the constants of the equations, then the proposed step */
#define H_NEXT N_CONSTANTS

static int native_model; /* the hooks keep nothing outside State */

static void *model_instantiate(const char *resources, char *msg, size_t n)
{
    (void)resources; (void)msg; (void)n;
    return &native_model;
}

static void model_free(void *m) { (void)m; }

/* u7 = omega_MR, the motion constraint (15) */
static void model_update_calculated(void *m, double *v) { (void)m; v[VR_U7] = v[VR_OMEGA_MR]; }

static void model_started(void *m, double *v, double *w, double start) { (void)m; (void)v; (void)w; (void)start; }

static int model_initialize(void *m, double *v, double *w, double tol, char *msg, size_t n)
{
    (void)m; (void)tol; (void)msg; (void)n;
    model_constants(v, w);
    w[H_NEXT] = 0.0;
    return 1;
}

static int model_tuned(void *m, const double *v, double *w, char *msg, size_t n)
{
    (void)m; (void)v; (void)w; (void)msg; (void)n;
    return 1;
}

/* The constants are not taken from a state: they are computed again from its parameters. */
static int model_restored(void *m, double *v, double *w, int phase, double tol, char *msg, size_t n)
{
    (void)m; (void)tol; (void)msg; (void)n;
    if (phase & (STEP_COMPLETE | STEP_FAILED | TERMINATED))
        model_constants(v, w);
    return 1;
}

static int model_do_step(void *m, double *v, double *w, double t, double h, double tol, char *msg, size_t n)
{
    double y[N_X], f[N_U], h_next = w[H_NEXT];
    int result;
    (void)m;
    for (int i = 0; i < N_X; i++)
        y[i] = v[X_VR[i]];
    for (int i = 0; i < N_U; i++)
        f[i] = v[U_VR[i]];
    result = dopri5(w, &h_next, tol, f, t, t + h, y);
    if (result == 1) {
        snprintf(msg, n, MESSAGE_SINGULARITY, y[Q5_INDEX], SINGULARITY_COS);
        return 0;
    }
    if (result) {
        snprintf(msg, n, "%s", result == 2 ? MESSAGE_STEP_FLOOR : MESSAGE_MAX_STEPS);
        return 0;
    }
    w[H_NEXT] = h_next;
    for (int i = 0; i < N_X; i++)
        v[X_VR[i]] = y[i];
    v[VR_Q7] += v[VR_OMEGA_MR] * h; /* q7' = omega_MR */
    return 1;
}

#ifdef MODEL_EXCHANGE
/* Model Exchange: the derivatives of the continuous states (STATE_VR) at v, (14) and (34)
   with the constants computed from v's parameters (right in initialization mode too) */
static void model_derivatives(void *m, const double *v, const double *w, double *dx)
{
    double k[N_CONSTANTS], x[N_X], f[N_U], d[N_X];
    (void)m;
    (void)w;
    model_constants(v, k);
    for (int i = 0; i < N_X; i++)
        x[i] = v[X_VR[i]];
    for (int i = 0; i < N_U; i++)
        f[i] = v[U_VR[i]];
    model_rhs(x, f, k, d);
    for (int s = 0; s < N_STATES; s++)
        dx[s] = STATE_ROW[s] >= 0 ? d[STATE_ROW[s]] : v[VR_OMEGA_MR]; /* q7' = u7 = omega_MR */
}
#endif
