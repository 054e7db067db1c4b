/*
 * Model Exchange timing in C (benchmarks/bench_step.py): fmi2SetContinuousStates then
 * fmi2GetDerivatives, and one column of fmi2GetDirectionalDerivative (the derivatives by
 * KNOWN), each repeated N times at a tumbling state; prints "derivatives_ns" and
 * "directional_ns".   me_bench DIR MODEL GUID N KNOWN DERIVATIVE_VR...  (the 13, in order)
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...)
{
    (void)e; (void)c;
    fprintf(stderr, "[%d] %s: %s\n", (int)s, n, m);
}

static double seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); if (!name) return 2;

int main(int argc, char **argv)
{
    char path[4096], uri[4096];
    if (argc != 6 + 13)
        return 2;
    long n = atol(argv[4]);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    void *lib = dlopen(path, RTLD_NOW);
    if (!lib)
        return 2;
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2EnterContinuousTimeMode) LOAD(fmi2SetContinuousStates)
    LOAD(fmi2GetDerivatives) LOAD(fmi2GetDirectionalDerivative) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("me", fmi2ModelExchange, argv[3], uri, &cb, fmi2False, fmi2False);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0) || fmi2EnterInitializationMode(c) ||
        fmi2ExitInitializationMode(c) || fmi2EnterContinuousTimeMode(c))
        return 3;
    double x[13] = {0.5, -0.5, 1.0, 0.0, 0.1, -0.1, 0.2, 0.2, 0.1, -0.1, 0.3, -0.2, 0.4}, dx[13], sum = 0;
    double t0 = seconds();
    for (long k = 0; k < n; k++) {
        x[12] = 0.4 + 1e-9 * (k & 7);  /* the state changes: nothing is reused */
        if (fmi2SetContinuousStates(c, x, 13) || fmi2GetDerivatives(c, dx, 13))
            return 4;
        sum += dx[10];
    }
    double t1 = seconds();
    fmi2ValueReference unknowns[13], known[1] = {(fmi2ValueReference)atoi(argv[5])};
    for (int i = 0; i < 13; i++)
        unknowns[i] = (fmi2ValueReference)atoi(argv[6 + i]);
    double seed[1] = {1.0}, column[13];
    for (long k = 0; k < n; k++) {
        if (fmi2GetDirectionalDerivative(c, unknowns, 13, known, 1, seed, column))
            return 5;
        sum += column[10];
    }
    double t2 = seconds();
    printf("derivatives_ns %.1f\ndirectional_ns %.1f\nchecksum %g\n", (t1 - t0) / n * 1e9, (t2 - t1) / n * 1e9, sum);
    fmi2FreeInstance(c);
    return 0;
}
