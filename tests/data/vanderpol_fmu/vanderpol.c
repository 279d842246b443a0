/* A small third-party-style FMI 2.0 FMU (Model Exchange + Co-Simulation in one binary) of the
 * autonomous Van der Pol oscillator
 *
 *     x0' = x1,    x1' = mu (1 - x0^2) x1 - x0,
 *
 * written by hand for pysweep's tests: an FMU that pysweep's builder did not make.
 *
 * The co-simulation step is deliberately crude, as simple exporters ship it: fixed-step forward
 * Euler with at most EULER_STEP = 0.01 per internal step (a communication step h is cut into
 * ceil(h / 0.01) equal sub-steps, so it always lands on t + h). Model Exchange exposes the
 * right-hand side and leaves the integration to the importer.
 *
 * Value references: 0 time, 1 x0, 2 der(x0), 3 x1, 4 der(x1), 5 mu (see modelDescription.xml).
 * Build: gcc -shared -fPIC -O2 -I<fmpy>/c-code vanderpol.c -o vanderpol.so -lm
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{5d1a3e1c-8f0b-4c8e-9a51-vdp-foreign-0001}"
#define EULER_STEP 0.01
#define N_STATES 2

enum { VR_TIME, VR_X0, VR_DX0, VR_X1, VR_DX1, VR_MU, N_VR };

/* where the instance is in the FMI 2.0 life cycle */
typedef enum { INSTANTIATED, INITIALIZATION, RUNNING, TERMINATED, FAILED } Phase;

/* everything an FMU state snapshot must hold */
typedef struct {
    double t;
    double x[N_STATES];
    double mu;
    Phase phase;
} Core;

typedef struct {
    Core s;
    fmi2Type type;
    char *name;
    fmi2CallbackFunctions cb;
    fmi2Boolean logging;
} Model;

static void log_msg(Model *m, fmi2Status st, const char *category, const char *text) {
    if (m->cb.logger && (st != fmi2OK || m->logging))
        m->cb.logger(m->cb.componentEnvironment, m->name, st, category, "%s", text);
}

static fmi2Status refuse(Model *m, const char *what) {
    log_msg(m, fmi2Error, "logStatusError", what);
    return fmi2Error;
}

static void set_defaults(Core *s) {
    s->t = 0.0;
    s->x[0] = 2.0;
    s->x[1] = 0.0;
    s->mu = 1.0;
    s->phase = INSTANTIATED;
}

static void rhs(double mu, const double *x, double *dx) {
    dx[0] = x[1];
    dx[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0];
}

/* ---------------------------------------------------------------- common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)location; (void)visible;
    if (!cb || !cb->allocateMemory || !cb->freeMemory) return NULL;
    if (!guid || strcmp(guid, GUID) != 0) {
        if (cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                                   "GUID %s does not match this binary", guid ? guid : "(null)");
        return NULL;
    }
    Model *m = (Model *)cb->allocateMemory(1, sizeof(Model));
    if (!m) return NULL;
    const char *nm = name ? name : "vanderpol";
    m->name = (char *)cb->allocateMemory(strlen(nm) + 1, 1);
    if (!m->name) { cb->freeMemory(m); return NULL; }
    strcpy(m->name, nm);
    m->cb = *cb;
    m->type = type;
    m->logging = logging;
    set_defaults(&m->s);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Model *m = (Model *)c;
    if (!m) return;
    fmi2CallbackFreeMemory release = m->cb.freeMemory;
    release(m->name);
    release(m);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Model *)c)->logging = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    Model *m = (Model *)c;
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    if (m->s.phase != INSTANTIATED) return refuse(m, "fmi2SetupExperiment outside the instantiated state");
    m->s.t = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
    if (m->s.phase != INSTANTIATED) return refuse(m, "fmi2EnterInitializationMode called twice");
    m->s.phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
    if (m->s.phase != INITIALIZATION) return refuse(m, "fmi2ExitInitializationMode outside initialization");
    m->s.phase = RUNNING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Model *)c)->s.phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    set_defaults(&((Model *)c)->s);
    return fmi2OK;
}

/* ---------------------------------------------------------------- variable access */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Model *m = (Model *)c;
    double dx[N_STATES];
    rhs(m->s.mu, m->s.x, dx);
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TIME: value[i] = m->s.t; break;
        case VR_X0: value[i] = m->s.x[0]; break;
        case VR_DX0: value[i] = dx[0]; break;
        case VR_X1: value[i] = m->s.x[1]; break;
        case VR_DX1: value[i] = dx[1]; break;
        case VR_MU: value[i] = m->s.mu; break;
        default: return refuse(m, "fmi2GetReal: unknown value reference");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Model *m = (Model *)c;
    /* x0, x1 (initial="exact") and mu (fixed) may be set only before initialisation ends */
    if (m->s.phase != INSTANTIATED && m->s.phase != INITIALIZATION)
        return refuse(m, "fmi2SetReal: x0, x1 and mu are set before fmi2ExitInitializationMode only");
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_X0: m->s.x[0] = value[i]; break;
        case VR_X1: m->s.x[1] = value[i]; break;
        case VR_MU: m->s.mu = value[i]; break;
        default: return refuse(m, "fmi2SetReal: the value reference is not settable");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr; (void)v;
    return n ? refuse((Model *)c, "no Integer variables") : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v;
    return n ? refuse((Model *)c, "no Boolean variables") : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v;
    return n ? refuse((Model *)c, "no String variables") : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr; (void)v;
    return n ? refuse((Model *)c, "no Integer variables") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v;
    return n ? refuse((Model *)c, "no Boolean variables") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v;
    return n ? refuse((Model *)c, "no String variables") : fmi2OK;
}

/* ---------------------------------------------------------------- FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Model *m = (Model *)c;
    Core *copy = *state ? (Core *)*state : (Core *)m->cb.allocateMemory(1, sizeof(Core));
    if (!copy) return refuse(m, "fmi2GetFMUstate: out of memory");
    *copy = m->s;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Model *m = (Model *)c;
    if (!state) return refuse(m, "fmi2SetFMUstate: null state");
    m->s = *(Core *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Model *m = (Model *)c;
    if (state && *state) {
        m->cb.freeMemory(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c; (void)state;
    *size = sizeof(Core);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    if (size < sizeof(Core) || !state) return refuse((Model *)c, "fmi2SerializeFMUstate: buffer too small");
    memcpy(bytes, state, sizeof(Core));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Model *m = (Model *)c;
    if (size != sizeof(Core)) return refuse(m, "fmi2DeSerializeFMUstate: not a state of this FMU");
    Core *copy = *state ? (Core *)*state : (Core *)m->cb.allocateMemory(1, sizeof(Core));
    if (!copy) return refuse(m, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(copy, bytes, sizeof(Core));
    *state = copy;
    return fmi2OK;
}

/* the Jacobian is analytic: J = [[0, 1], [-2 mu x0 x1 - 1, mu (1 - x0^2)]] */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t nu,
                                        const fmi2ValueReference known[], size_t nk,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    Model *m = (Model *)c;
    double d[N_STATES] = {0.0, 0.0}, x0 = m->s.x[0], x1 = m->s.x[1], mu = m->s.mu;
    for (size_t k = 0; k < nk; k++) {
        if (known[k] == VR_X0) d[0] += dvKnown[k];
        else if (known[k] == VR_X1) d[1] += dvKnown[k];
        else return refuse(m, "fmi2GetDirectionalDerivative: knowns must be states");
    }
    for (size_t i = 0; i < nu; i++) {
        if (unknown[i] == VR_DX0) dvUnknown[i] = d[1];
        else if (unknown[i] == VR_DX1) dvUnknown[i] = (-2.0 * mu * x0 * x1 - 1.0) * d[0] + mu * (1.0 - x0 * x0) * d[1];
        else return refuse(m, "fmi2GetDirectionalDerivative: unknowns must be derivatives");
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------- Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enterEvent,
                                       fmi2Boolean *terminate) {
    (void)c; (void)noSetPrior;
    *enterEvent = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Model *)c)->s.t = t;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Model *m = (Model *)c;
    if (n != N_STATES) return refuse(m, "fmi2SetContinuousStates: the model has 2 states");
    m->s.x[0] = x[0];
    m->s.x[1] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Model *m = (Model *)c;
    if (n != N_STATES) return refuse(m, "fmi2GetDerivatives: the model has 2 states");
    rhs(m->s.mu, m->s.x, dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    (void)z;
    return n ? refuse((Model *)c, "no event indicators") : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Model *m = (Model *)c;
    if (n != N_STATES) return refuse(m, "fmi2GetContinuousStates: the model has 2 states");
    x[0] = m->s.x[0];
    x[1] = m->s.x[1];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominal[], size_t n) {
    (void)c;
    for (size_t i = 0; i < n; i++) nominal[i] = 1.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------- Co-Simulation */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Model *m = (Model *)c;
    (void)noSetPrior;
    if (m->s.phase != RUNNING) return refuse(m, "fmi2DoStep before initialisation");
    if (!(h > 0.0)) return refuse(m, "fmi2DoStep: the communication step must be positive");
    if (fabs(t - m->s.t) > 1e-9 * (1.0 + fabs(t))) return refuse(m, "fmi2DoStep: t is not the current time");
    long n = (long)ceil(h / EULER_STEP - 1e-9);
    if (n < 1) n = 1;
    double s = h / (double)n, dx[N_STATES];
    for (long k = 0; k < n; k++) {  /* forward Euler: x <- x + s f(x) */
        rhs(m->s.mu, m->s.x, dx);
        m->s.x[0] += s * dx[0];
        m->s.x[1] += s * dx[1];
    }
    m->s.t = t + h;
    if (!isfinite(m->s.x[0]) || !isfinite(m->s.x[1])) {
        m->s.phase = FAILED;
        return refuse(m, "fmi2DoStep: the state is no longer finite");
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return refuse((Model *)c, "fmi2CancelStep: steps are synchronous"); }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    return n ? refuse((Model *)c, "no inputs") : fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    return n ? refuse((Model *)c, "output derivatives are not provided") : fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s;
    *v = fmi2OK;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Model *m = (Model *)c;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = m->s.t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
