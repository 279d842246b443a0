/* two_fmus_main.c: the sources of two pysweep FMUs compiled with FMI2_FUNCTION_PREFIX=A_ and B_
 * and linked statically into this one program (tests/build/test_glue_linking.py).
 * Usage: two_fmus GUID_A GUID_B N_A N_B; runs each as Co-Simulation for 10 steps of 0.1 at
 * tolerance 1e-8 and prints "A x0 x1 ..." and "B x0 ..." (the states at t = 1, %.17g). */
#include <stdio.h>
#include <stdlib.h>

#include "fmi2FunctionTypes.h"

#define DECLARE(P)                                                                          \
    fmi2InstantiateTYPE P##fmi2Instantiate;                                                 \
    fmi2SetupExperimentTYPE P##fmi2SetupExperiment;                                         \
    fmi2EnterInitializationModeTYPE P##fmi2EnterInitializationMode;                         \
    fmi2ExitInitializationModeTYPE P##fmi2ExitInitializationMode;                           \
    fmi2DoStepTYPE P##fmi2DoStep;                                                           \
    fmi2GetRealTYPE P##fmi2GetReal;                                                         \
    fmi2FreeInstanceTYPE P##fmi2FreeInstance;
DECLARE(A_)
DECLARE(B_)

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...)
{
    (void)e;
    (void)s;
    (void)c;
    fprintf(stderr, "%s: %s\n", n, m);
}
static const fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

#define RUN(P, tag, guid, n)                                                                \
    do {                                                                                    \
        fmi2ValueReference vr[64];                                                          \
        fmi2Real x[64];                                                                     \
        double t = 0.0;                                                                     \
        int i;                                                                              \
        fmi2Component c = P##fmi2Instantiate(tag, fmi2CoSimulation, guid, "", &cb, 0, 0);   \
        if (!c || P##fmi2SetupExperiment(c, 1, 1e-8, 0.0, 0, 0.0) != fmi2OK ||              \
            P##fmi2EnterInitializationMode(c) != fmi2OK ||                                  \
            P##fmi2ExitInitializationMode(c) != fmi2OK)                                     \
            return 1;                                                                       \
        for (i = 0; i < 10; i++, t += 0.1)                                                  \
            if (P##fmi2DoStep(c, t, 0.1, 1) != fmi2OK) return 1;                            \
        for (i = 0; i < (n); i++) vr[i] = (fmi2ValueReference)i;                            \
        if (P##fmi2GetReal(c, vr, (size_t)(n), x) != fmi2OK) return 1;                      \
        printf("%s", tag);                                                                  \
        for (i = 0; i < (n); i++) printf(" %.17g", x[i]);                                   \
        printf("\n");                                                                       \
        P##fmi2FreeInstance(c);                                                             \
    } while (0)

int main(int argc, char **argv)
{
    int na, nb;
    if (argc != 5) return 2;
    na = atoi(argv[3]);
    nb = atoi(argv[4]);
    if (na < 1 || na > 64 || nb < 1 || nb > 64) return 2;
    RUN(A_, "A", argv[1], na);
    RUN(B_, "B", argv[2], nb);
    return 0;
}
