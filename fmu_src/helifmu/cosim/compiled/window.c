/*
 * The step metrics' inner loop in C (helifmu.cosim.stepstream._Window.add, whose numpy code it
 * follows operation for operation, so that the numbers are the same bit for bit): the samples
 * of one window of a reference step against each of its c targets (one; the yaw's nine
 * equivalents), the yaw unwrapped as numpy.unwrap does it. Included by loop.c.
 */

#define WINDOW_PI 3.141592653589793

/* numpy's remainder of doubles: the sign of the divisor, a zero as +0 for b > 0. */
static double window_mod(double a, double b)
{
    double m = fmod(a, b);
    if (m != 0.0) {
        if ((b < 0) != (m < 0))
            m += b;
    } else {
        m = copysign(0.0, b);
    }
    return m;
}

/* numpy's maximum: a NaN wins. */
static double window_max(double a, double b) { return isnan(a) || a >= b ? a : b; }

/* The n samples y[0], y[stride], ... at times t of one window. block: c targets aim, step[j] =
   aim[j] - base, sign[j] its sign, then rise10, rise90 (NaN: not yet), settle, beyond (c each,
   as in the numpy code, with pending), then state: yaw, y is an angle unwrapped from state[0]
   (the last raw sample) to state[1] (its unwrapped value); state[2] becomes the last sample
   (unwrapped). band: the settling band; uw: n doubles of scratch. */
void loop_window_add(int c, double *block, unsigned char *pending, double base, double band, int yaw, const double *t,
                     const double *y, long stride, long n, double *uw)
{
    const double *aim = block, *step = block + c, *sign = block + 2 * c;
    double *rise10 = block + 3 * c, *rise90 = block + 4 * c, *settle = block + 5 * c, *beyond = block + 6 * c;
    double *state = block + 7 * c;
    if (n <= 0)
        return;
    if (yaw) {   /* np.unwrap(np.concatenate(([prev_raw], y)))[1:] + (prev_uw - prev_raw) */
        const double period = 2 * WINDOW_PI, offset = state[1] - state[0];
        double previous = state[0], sum = 0.0;
        for (long k = 0; k < n; k++) {
            const double x = y[k * stride], dd = x - previous;
            double ddmod = window_mod(dd - -WINDOW_PI, period) + -WINDOW_PI;
            if (ddmod == -WINDOW_PI && dd > 0)
                ddmod = WINDOW_PI;
            const double correct = fabs(dd) < WINDOW_PI ? 0.0 : ddmod - dd;
            sum = k ? sum + correct : correct;   /* cumsum */
            uw[k] = (x + sum) + offset;
            previous = x;
        }
        state[0] = y[(n - 1) * stride];
        state[1] = uw[n - 1];
    } else {
        for (long k = 0; k < n; k++)
            uw[k] = y[k * stride];
    }
    state[2] = uw[n - 1];
    int rising = 0;
    for (int j = 0; j < c; j++)
        rising |= isnan(rise90[j]);
    for (int j = 0; j < c; j++) {
        if (rising && (isnan(rise10[j]) || isnan(rise90[j]))) {   /* the first samples at 10% and 90% */
            for (long k = 0; k < n && (isnan(rise10[j]) || isnan(rise90[j])); k++) {
                const double progress = step[j] != 0 ? (uw[k] - base) / step[j] : 1.0;
                if (isnan(rise10[j]) && progress >= 0.1)
                    rise10[j] = t[k];
                if (isnan(rise90[j]) && progress >= 0.9)
                    rise90[j] = t[k];
            }
        }
        long last_out = -1;
        double most = 0.0;
        for (long k = 0; k < n; k++) {
            const double err = uw[k] - aim[j], beyond_here = err * sign[j];
            if (fabs(err) >= band)
                last_out = k;
            most = k ? window_max(beyond_here, most) : beyond_here;
        }
        const int ends_out = last_out == n - 1;
        if (last_out >= 0 && !ends_out)
            settle[j] = t[last_out + 1];
        else if (last_out < 0 && pending[j])
            settle[j] = t[0];
        pending[j] = (unsigned char)ends_out;
        beyond[j] = isnan(beyond[j]) ? beyond[j] : window_max(most, beyond[j]);   /* np.maximum */
    }
}
