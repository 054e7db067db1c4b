/*
 * The native Helicopter's hooks for fmu.c: eqs. (14) and (34) integrated by dopri5.h over
 * each communication step with the inputs held. Included by the generated model.h after
 * model_constants and model_rhs.
 */
#include "dopri5.h"

#define N_INTERNAL (N_CONSTANTS + 1) /* the constants of the equations, then the proposed step */
#define H_NEXT N_CONSTANTS

/* u7 = omega_MR, the motion constraint (15) */
static void model_update_calculated(double *v) { v[VR_U7] = v[VR_OMEGA_MR]; }

static void model_started(double *v, double *w, double start) { (void)v; (void)w; (void)start; }

static int model_initialize(double *v, double *w, char *msg, size_t n)
{
    if (fabs(cos(v[VR_Q5])) < SINGULARITY_COS) {
        snprintf(msg, n, "initial attitude: q5 = %.17g rad is at the body-123 singularity (|cos q5| < %g)",
                 v[VR_Q5], SINGULARITY_COS);
        return 0;
    }
    model_constants(v, w);
    w[H_NEXT] = 0.0;
    return 1;
}

static void model_tuned(const double *v, double *w) { (void)v; (void)w; }

static int model_do_step(double *v, double *w, double t, double h, double tol, char *msg, size_t n)
{
    double y[N_X], f[N_U], h_next = w[H_NEXT];
    int result;
    for (int i = 0; i < N_X; i++)
        y[i] = v[X_VR[i]];
    for (int i = 0; i < N_U; i++)
        f[i] = v[U_VR[i]];
    result = dopri5(w, &h_next, tol, f, t, t + h, y);
    if (result == 1) {
        snprintf(msg, n, "pitch q5 = %.9g rad reached the body-123 singularity (|cos q5| < %g): the "
                 "kinematic equations (14) divide by cos q5", y[Q5_INDEX], SINGULARITY_COS);
        return 0;
    }
    if (result) {
        snprintf(msg, n, "%s", result == 2 ? "the step size fell below its floor (the solution is too stiff "
                 "or not finite)" : "100000 steps did not reach the end of the step");
        return 0;
    }
    w[H_NEXT] = h_next;
    for (int i = 0; i < N_X; i++)
        v[X_VR[i]] = y[i];
    v[VR_Q7] += v[VR_OMEGA_MR] * h; /* q7' = omega_MR */
    return 1;
}
