/*
 * The piecewise-constant table of the references, as helifmu/steptable.py plays it: at time t
 * the last row whose time is at or before t (within 1e-9 relative), the first row before it.
 * Included (static) by the compiled loop (helifmu/cosim/compiled/loop.c) and the native References
 * FMU (helifmu/models/references/references.h).
 */
#ifndef HELIFMU_STEPTABLE_H
#define HELIFMU_STEPTABLE_H

#include <math.h>

/* The index of the row shown at time t of n_rows increasing times. */
static int steptable_row(const double *times, int n_rows, double t)
{
    double limit = t + 1e-9 * fmax(1.0, fabs(t));
    int i = 0;
    while (i < n_rows && times[i] <= limit)
        i++;
    return i > 0 ? i - 1 : 0;
}

#endif
