/*
 * The C host of bench_loop_fmu.py: loads HelicopterLoop's FMI 2.0 binary, sets play_references
 * (fmi2SetBoolean), runs STEPS doSteps of H from 0 and prints the wall time of the steps
 * (CLOCK_MONOTONIC) and q1 at the end.
 *
 *   loop_fmu_host LIBRARY GUID RESOURCES VR_PLAY VR_Q1 STEPS H
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)category;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, name, message);
}

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); if (!name) return 2

int main(int argc, char **argv)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    struct timespec a, b;
    void *lib;
    fmi2Component c;
    fmi2ValueReference play, q1;
    fmi2Boolean on = fmi2True;
    double value;
    long steps;
    double h;
    if (argc != 8)
        return 1;
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib)
        return 2;
    LOAD(fmi2Instantiate); LOAD(fmi2SetupExperiment); LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode); LOAD(fmi2SetBoolean); LOAD(fmi2GetReal); LOAD(fmi2DoStep);
    LOAD(fmi2Terminate); LOAD(fmi2FreeInstance);
    play = (fmi2ValueReference)atoi(argv[4]);
    q1 = (fmi2ValueReference)atoi(argv[5]);
    steps = atol(argv[6]);
    h = atof(argv[7]);
    c = fmi2Instantiate("bench", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2False);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || fmi2SetBoolean(c, &play, 1, &on) ||
        fmi2EnterInitializationMode(c) || fmi2ExitInitializationMode(c))
        return 3;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < steps; k++)
        if (fmi2DoStep(c, (double)k * h, h, fmi2True) != fmi2OK)
            return 4;
    clock_gettime(CLOCK_MONOTONIC, &b);
    fmi2GetReal(c, &q1, 1, &value);
    printf("%.9f %.17g\n", (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec), value);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
