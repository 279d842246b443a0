/* glue_misuse.c: misuse of two pysweep FMI 2.0 binaries loaded into one process.
 *
 * Usage: glue_misuse A.so GUID_A B.so GUID_B
 * Built and run by tests/build/test_glue_sanitizers.py, with the glue and this program compiled
 * with -fsanitize=address,undefined. Every case calls the binaries with something they must
 * refuse -- the other model's instances and FMU states in every function that takes one, forged
 * serialized states (recomputed checksum), truncated and corrupted states, non-finite values and
 * inadmissible tolerances -- and checks the status (fmi2Error, fmi2Discard where the standard
 * says so), that the refusing instance still works where nothing was changed, and that no call
 * takes longer than a second. Prints one "CASE name status ms | last log message" line per case
 * and "FAIL ..." for every failed expectation; exit status 0 iff nothing failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

#define MAXV 256 /* generous buffers: refused calls must not touch them anyway */

typedef struct {
    const char *path, *guid;
    void *h;
    fmi2GetTypesPlatformTYPE *GetTypesPlatform;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetDebugLoggingTYPE *SetDebugLogging;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2GetStringTYPE *GetString;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2SetStringTYPE *SetString;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2GetDirectionalDerivativeTYPE *GetDirectionalDerivative;
    fmi2EnterEventModeTYPE *EnterEventMode;
    fmi2NewDiscreteStatesTYPE *NewDiscreteStates;
    fmi2EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi2CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi2SetTimeTYPE *SetTime;
    fmi2SetContinuousStatesTYPE *SetContinuousStates;
    fmi2GetDerivativesTYPE *GetDerivatives;
    fmi2GetEventIndicatorsTYPE *GetEventIndicators;
    fmi2GetContinuousStatesTYPE *GetContinuousStates;
    fmi2GetNominalsOfContinuousStatesTYPE *GetNominalsOfContinuousStates;
    fmi2SetRealInputDerivativesTYPE *SetRealInputDerivatives;
    fmi2GetRealOutputDerivativesTYPE *GetRealOutputDerivatives;
    fmi2DoStepTYPE *DoStep;
    fmi2CancelStepTYPE *CancelStep;
    fmi2GetStatusTYPE *GetStatus;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2GetIntegerStatusTYPE *GetIntegerStatus;
    fmi2GetBooleanStatusTYPE *GetBooleanStatus;
    fmi2GetStringStatusTYPE *GetStringStatus;
    /* read from a serialized state */
    unsigned n, np;
} api_t;

static int failures = 0;
static char last_log[2048];
static const char *model_tag = ""; /* "A:" or "B:" in the single-model cases */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    va_start(ap, message);
    vsnprintf(last_log, sizeof(last_log), message, ap);
    va_end(ap);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void failf(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    printf("FAIL ");
    vprintf(fmt, ap);
    printf("\n");
    va_end(ap);
    failures++;
}

/* run expr (an fmi2Status expression), time it, print it and compare with the expected status */
#define CASE(name, expected, expr)                                                          \
    do {                                                                                    \
        double t0_;                                                                         \
        fmi2Status st_;                                                                     \
        last_log[0] = '\0';                                                                 \
        t0_ = now();                                                                        \
        st_ = (expr);                                                                       \
        t0_ = now() - t0_;                                                                  \
        printf("CASE %s%s %d %.3f | %s\n", model_tag, name, (int)st_, 1e3 * t0_, last_log); \
        if (st_ != (expected)) failf("%s%s: status %d, expected %d", model_tag, name,       \
                                     (int)st_, (int)(expected));                            \
        if (t0_ > 1.0) failf("%s%s: took %.3f s", model_tag, name, t0_);                    \
        fflush(stdout);                                                                     \
    } while (0)

#define EXPECT(cond, ...)                                                                   \
    do {                                                                                    \
        if (!(cond)) failf(__VA_ARGS__);                                                    \
    } while (0)

static void *sym(api_t *a, const char *name)
{
    void *f = dlsym(a->h, name);
    if (!f) {
        fprintf(stderr, "%s: %s not exported\n", a->path, name);
        exit(2);
    }
    return f;
}

#define LOAD(field) a->field = (fmi2##field##TYPE *)sym(a, "fmi2" #field)

static void load(api_t *a)
{
    a->h = dlopen(a->path, RTLD_NOW | RTLD_LOCAL);
    if (!a->h) {
        fprintf(stderr, "dlopen %s: %s\n", a->path, dlerror());
        exit(2);
    }
    LOAD(GetTypesPlatform); LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetDebugLogging);
    LOAD(SetupExperiment); LOAD(EnterInitializationMode); LOAD(ExitInitializationMode);
    LOAD(Terminate); LOAD(Reset); LOAD(GetReal); LOAD(GetInteger); LOAD(GetBoolean);
    LOAD(GetString); LOAD(SetReal); LOAD(SetInteger); LOAD(SetBoolean); LOAD(SetString);
    LOAD(GetFMUstate); LOAD(SetFMUstate); LOAD(FreeFMUstate); LOAD(SerializedFMUstateSize);
    LOAD(SerializeFMUstate); LOAD(DeSerializeFMUstate); LOAD(GetDirectionalDerivative);
    LOAD(EnterEventMode); LOAD(NewDiscreteStates); LOAD(EnterContinuousTimeMode);
    LOAD(CompletedIntegratorStep); LOAD(SetTime); LOAD(SetContinuousStates);
    LOAD(GetDerivatives); LOAD(GetEventIndicators); LOAD(GetContinuousStates);
    LOAD(GetNominalsOfContinuousStates); LOAD(SetRealInputDerivatives);
    LOAD(GetRealOutputDerivatives); LOAD(DoStep); LOAD(CancelStep); LOAD(GetStatus);
    LOAD(GetRealStatus); LOAD(GetIntegerStatus); LOAD(GetBooleanStatus); LOAD(GetStringStatus);
}

static fmi2Component instantiate(api_t *a, fmi2Type type, const char *name)
{
    fmi2Component c = a->Instantiate(name, type, a->guid, "", &callbacks, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "%s: fmi2Instantiate failed: %s\n", a->path, last_log);
        exit(2);
    }
    return c;
}

static void initialize(api_t *a, fmi2Component c)
{
    if (a->SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0) != fmi2OK ||
        a->EnterInitializationMode(c) != fmi2OK || a->ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "%s: initialisation failed: %s\n", a->path, last_log);
        exit(2);
    }
}

/* ----------------------------------------------------------------------------------------- */
/* serialized-state layout (see the format comment in fmi2_glue.c)                             */

typedef struct {
    size_t mstate, tolerance_defined, time, stop_time, tolerance, rtol, x, x_set, p;
    size_t ode_rtol, ode_atol, hmax, max_steps, h, log_errold, k1_valid, t_k1, k1, n_rhs;
    size_t total;
} layout_t;

static uint32_t get_u32(const unsigned char *b, size_t off)
{
    uint32_t v;
    memcpy(&v, b + off, 4);
    return v;
}

static layout_t parse_layout(api_t *a, const unsigned char *b, size_t size)
{
    layout_t L;
    size_t off = 8 + 4 + 4 + 4, glen, n, np;
    glen = get_u32(b, off);
    off += 4 + glen;
    n = get_u32(b, off);
    np = get_u32(b, off + 4);
    off += 12;
    a->n = (unsigned)n;
    a->np = (unsigned)np;
    L.mstate = off;
    L.tolerance_defined = off + 4;
    off += 5 * 4;
    L.time = off;
    L.stop_time = off + 16;
    L.tolerance = off + 24;
    L.rtol = off + 32;
    off += 5 * 8;
    L.x = off;
    off += 8 * n;
    L.x_set = off;
    off += n;
    L.p = off;
    off += 8 * np;
    L.ode_rtol = off;
    L.ode_atol = off + 8;
    L.hmax = off + 16;
    L.max_steps = off + 24;
    L.h = off + 32;
    L.log_errold = off + 40;
    L.k1_valid = off + 48;
    L.t_k1 = off + 52;
    off += 60;
    L.k1 = off;
    off += 8 * n;
    L.n_rhs = off;
    off += 3 * 8;
    L.total = off + 4;
    if (L.total != size) {
        fprintf(stderr, "%s: serialized state of %lu bytes, layout says %lu\n", a->path,
                (unsigned long)size, (unsigned long)L.total);
        exit(2);
    }
    return L;
}

static uint32_t fnv1a(const unsigned char *data, size_t n)
{
    uint32_t h = 2166136261u;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= data[i];
        h *= 16777619u;
    }
    return h;
}

static void reseal(unsigned char *b, size_t size)
{
    uint32_t c = fnv1a(b, size - 4);
    memcpy(b + size - 4, &c, 4);
}

static void put_f64(unsigned char *b, size_t off, double v) { memcpy(b + off, &v, 8); }
static void put_i64(unsigned char *b, size_t off, int64_t v) { memcpy(b + off, &v, 8); }
static void put_i32(unsigned char *b, size_t off, int32_t v) { memcpy(b + off, &v, 4); }

/* ----------------------------------------------------------------------------------------- */

/* A's functions with B's instances (cs: a Co-Simulation, me: a Model Exchange instance of B) and
 * B's FMU state sb (from cs) */
static void foreign_instances(const char *tag, api_t *a, fmi2Component cs, fmi2Component me,
                              fmi2FMUstate sb)
{
    fmi2ValueReference vr[MAXV];
    fmi2Real r[MAXV];
    fmi2Integer iv[MAXV];
    fmi2Boolean bv[MAXV], b1 = 0, b2 = 0;
    fmi2String sv[MAXV];
    fmi2Byte bytes[4096];
    fmi2FMUstate st = NULL;
    fmi2EventInfo info;
    fmi2Status s;
    size_t n = 0;
    char name[128];
    int i;
    for (i = 0; i < MAXV; i++) {
        vr[i] = (fmi2ValueReference)i;
        r[i] = 0.5;
        iv[i] = 0;
        bv[i] = 0;
        sv[i] = "";
    }
#define F(fn, expr)                                                                          \
    do {                                                                                     \
        snprintf(name, sizeof(name), "%s:foreign-instance:%s", tag, fn);                     \
        CASE(name, fmi2Error, expr);                                                         \
    } while (0)
    F("SetDebugLogging", a->SetDebugLogging(cs, fmi2True, 0, NULL));
    F("SetupExperiment", a->SetupExperiment(cs, fmi2True, 1e-6, 0.0, fmi2False, 0.0));
    F("EnterInitializationMode", a->EnterInitializationMode(cs));
    F("ExitInitializationMode", a->ExitInitializationMode(cs));
    F("Terminate", a->Terminate(cs));
    F("Reset", a->Reset(cs));
    F("GetReal", a->GetReal(cs, vr, 4, r));
    F("GetInteger", a->GetInteger(cs, vr, 1, iv));
    F("GetBoolean", a->GetBoolean(cs, vr, 1, bv));
    F("GetString", a->GetString(cs, vr, 1, sv));
    F("SetReal", a->SetReal(cs, vr, 4, r));
    F("SetInteger", a->SetInteger(cs, vr, 1, iv));
    F("SetBoolean", a->SetBoolean(cs, vr, 1, bv));
    F("SetString", a->SetString(cs, vr, 1, sv));
    F("GetFMUstate", a->GetFMUstate(cs, &st));
    EXPECT(st == NULL, "%s: GetFMUstate wrote a state", tag);
    F("SetFMUstate", a->SetFMUstate(cs, sb));
    F("FreeFMUstate", a->FreeFMUstate(cs, &sb));
    EXPECT(sb != NULL, "%s: FreeFMUstate cleared the foreign state", tag);
    F("SerializedFMUstateSize", a->SerializedFMUstateSize(cs, sb, &n));
    F("SerializeFMUstate", a->SerializeFMUstate(cs, sb, bytes, sizeof(bytes)));
    F("DeSerializeFMUstate", a->DeSerializeFMUstate(cs, bytes, sizeof(bytes), &st));
    F("GetDirectionalDerivative", a->GetDirectionalDerivative(cs, vr, 1, vr, 1, r, r + 8));
    F("EnterEventMode", a->EnterEventMode(me));
    F("NewDiscreteStates", a->NewDiscreteStates(me, &info));
    F("EnterContinuousTimeMode", a->EnterContinuousTimeMode(me));
    F("CompletedIntegratorStep", a->CompletedIntegratorStep(me, fmi2True, &b1, &b2));
    F("SetTime", a->SetTime(me, 1.0));
    F("SetContinuousStates", a->SetContinuousStates(me, r, 2));
    F("GetDerivatives", a->GetDerivatives(me, r, 2));
    F("GetEventIndicators", a->GetEventIndicators(me, r, 0));
    F("GetContinuousStates", a->GetContinuousStates(me, r, 2));
    F("GetNominalsOfContinuousStates", a->GetNominalsOfContinuousStates(me, r, 2));
    F("SetRealInputDerivatives", a->SetRealInputDerivatives(cs, vr, 1, iv, r));
    F("GetRealOutputDerivatives", a->GetRealOutputDerivatives(cs, vr, 1, iv, r));
    F("DoStep", a->DoStep(cs, 0.0, 0.1, fmi2True));
    F("CancelStep", a->CancelStep(cs));
    F("GetStatus", a->GetStatus(cs, fmi2DoStepStatus, &s));
    F("GetRealStatus", a->GetRealStatus(cs, fmi2LastSuccessfulTime, r));
    F("GetIntegerStatus", a->GetIntegerStatus(cs, fmi2DoStepStatus, iv));
    F("GetBooleanStatus", a->GetBooleanStatus(cs, fmi2Terminated, bv));
    F("GetStringStatus", a->GetStringStatus(cs, fmi2PendingStatus, sv));
    /* the ME functions with the Co-Simulation instance and vice versa */
    F("GetDerivatives(cs)", a->GetDerivatives(cs, r, 2));
    F("DoStep(me)", a->DoStep(me, 0.0, 0.1, fmi2True));
    a->FreeInstance(cs); /* void: must ignore it */
    a->FreeInstance(me);
#undef F
}

/* A's own instance c with B's state sb and B's serialized state */
static void foreign_states(const char *tag, api_t *a, fmi2Component c, fmi2FMUstate sb,
                           const fmi2Byte *blob_b, size_t size_b)
{
    fmi2Byte bytes[4096];
    fmi2FMUstate st = NULL, keep = sb;
    fmi2ValueReference vr0[1] = {0};
    fmi2Real r0[1];
    size_t n = 0;
    char name[128];
#define F(fn, expr)                                                                          \
    do {                                                                                     \
        snprintf(name, sizeof(name), "%s:foreign-state:%s", tag, fn);                        \
        CASE(name, fmi2Error, expr);                                                         \
    } while (0)
    F("SetFMUstate", a->SetFMUstate(c, sb));
    F("GetFMUstate(into foreign)", a->GetFMUstate(c, &sb));
    F("FreeFMUstate", a->FreeFMUstate(c, &sb));
    EXPECT(sb == keep, "%s: FreeFMUstate changed the foreign state pointer", tag);
    F("SerializedFMUstateSize", a->SerializedFMUstateSize(c, sb, &n));
    F("SerializeFMUstate", a->SerializeFMUstate(c, sb, bytes, sizeof(bytes)));
    F("DeSerializeFMUstate(into foreign)", a->DeSerializeFMUstate(c, blob_b, size_b, &sb));
    F("DeSerializeFMUstate(foreign bytes)", a->DeSerializeFMUstate(c, blob_b, size_b, &st));
    EXPECT(st == NULL, "%s: DeSerializeFMUstate made a state from foreign bytes", tag);
    /* type confusion within A: an instance where a state is expected and vice versa */
    a->GetFMUstate(c, &st);
    F("SetFMUstate(instance as state)", a->SetFMUstate(c, (fmi2FMUstate)c));
    F("SerializedFMUstateSize(instance as state)", a->SerializedFMUstateSize(c, (fmi2FMUstate)c, &n));
    F("GetReal(state as instance)", a->GetReal((fmi2Component)st, vr0, 1, r0));
    F("DoStep(state as instance)", a->DoStep((fmi2Component)st, 0.0, 0.01, fmi2True));
    a->FreeInstance((fmi2Component)st); /* void: must ignore it */
    a->FreeFMUstate(c, &st);
    EXPECT(st == NULL, "%s: own state not freed", tag);
#undef F
    /* nothing changed: the instance still steps */
    snprintf(name, sizeof(name), "%s:foreign-state:instance-still-steps", tag);
    CASE(name, fmi2OK, a->DoStep(c, 0.0, 0.01, fmi2True));
}

/* forged serialized states of A (valid checksum) */
static void forged_states(api_t *a)
{
    fmi2Component c = instantiate(a, fmi2CoSimulation, "forge");
    fmi2FMUstate st = NULL, out = NULL;
    unsigned char *blob, *forged;
    size_t size = 0, k;
    layout_t L;
    double t = 0.0;
    int i, bad_truncation = 0, bad_flip = 0;
    initialize(a, c);
    for (i = 0; i < 20; i++, t += 0.05) a->DoStep(c, t, 0.05, fmi2True);
    a->GetFMUstate(c, &st);
    a->SerializedFMUstateSize(c, st, &size);
    blob = (unsigned char *)malloc(size);
    forged = (unsigned char *)malloc(size);
    a->SerializeFMUstate(c, st, (fmi2Byte *)blob, size);
    L = parse_layout(a, blob, size);

    CASE("forge:untouched", fmi2OK, a->DeSerializeFMUstate(c, (fmi2Byte *)blob, size, &out));
    a->FreeFMUstate(c, &out);

#define FORGE(label, edit)                                                                   \
    do {                                                                                     \
        memcpy(forged, blob, size);                                                          \
        edit;                                                                                \
        reseal(forged, size);                                                                \
        out = NULL;                                                                          \
        CASE("forge:" label, fmi2Error,                                                      \
             a->DeSerializeFMUstate(c, (fmi2Byte *)forged, size, &out));                     \
        EXPECT(out == NULL, "forge:%s made a state", label);                                 \
    } while (0)
    FORGE("max_steps=2^62", put_i64(forged, L.max_steps, (int64_t)1 << 62));
    FORGE("max_steps=0", put_i64(forged, L.max_steps, 0));
    FORGE("max_steps=-1", put_i64(forged, L.max_steps, -1));
    FORGE("h=nan", put_f64(forged, L.h, NAN));
    FORGE("h=inf", put_f64(forged, L.h, INFINITY));
    FORGE("h=-1", put_f64(forged, L.h, -1.0));
    FORGE("hmax=1e-12", put_f64(forged, L.hmax, 1e-12));
    FORGE("hmax=nan", put_f64(forged, L.hmax, NAN));
    FORGE("log_errold=nan", put_f64(forged, L.log_errold, NAN));
    FORGE("log_errold=+1e300", put_f64(forged, L.log_errold, 1e300));
    FORGE("ode.rtol=0", put_f64(forged, L.ode_rtol, 0.0));
    FORGE("ode.rtol=1e300", put_f64(forged, L.ode_rtol, 1e300));
    FORGE("ode.atol=nan", put_f64(forged, L.ode_atol, NAN));
    FORGE("rtol=1", (put_f64(forged, L.rtol, 1.0), put_f64(forged, L.ode_rtol, 1.0),
                     put_f64(forged, L.ode_atol, 1.0)));
    FORGE("rtol=10", (put_f64(forged, L.rtol, 10.0), put_f64(forged, L.ode_rtol, 10.0),
                      put_f64(forged, L.ode_atol, 10.0)));
    FORGE("rtol=0", (put_f64(forged, L.rtol, 0.0), put_f64(forged, L.ode_rtol, 0.0),
                     put_f64(forged, L.ode_atol, 0.0)));
    FORGE("tolerance=nan", (put_i32(forged, L.tolerance_defined, 1),
                            put_f64(forged, L.tolerance, NAN)));
    FORGE("time=nan", put_f64(forged, L.time, NAN));
    FORGE("time=inf", put_f64(forged, L.time, INFINITY));
    FORGE("x0=nan", put_f64(forged, L.x, NAN));
    FORGE("x0=inf", put_f64(forged, L.x, -INFINITY));
    FORGE("p0=nan", put_f64(forged, L.p, NAN));
    FORGE("p0=inf", put_f64(forged, L.p, INFINITY));
    FORGE("k1=nan", put_f64(forged, L.k1, NAN));
    FORGE("t_k1=inf", put_f64(forged, L.t_k1, INFINITY));
    FORGE("k1_valid=7", put_i32(forged, L.k1_valid, 7));
    FORGE("mstate=3", put_i32(forged, L.mstate, 3));
    FORGE("mstate=0", put_i32(forged, L.mstate, 0));
    FORGE("n_rhs=-1", put_i64(forged, L.n_rhs, -1));
    FORGE("x_set=2", forged[L.x_set] = 2);
#undef FORGE
    /* every truncation and every single-bit flip (without resealing) is refused */
    for (k = 0; k < size; k++) {
        out = NULL;
        if (a->DeSerializeFMUstate(c, (fmi2Byte *)blob, k, &out) != fmi2Error || out)
            bad_truncation++;
    }
    for (k = 0; k < size; k++) {
        memcpy(forged, blob, size);
        forged[k] ^= (unsigned char)(1u << (k % 8));
        out = NULL;
        if (a->DeSerializeFMUstate(c, (fmi2Byte *)forged, size, &out) != fmi2Error || out)
            bad_flip++;
    }
    printf("CASE %sforge:%lu-truncations %d 0 | %d accepted\n", model_tag, (unsigned long)size,
           bad_truncation ? 0 : 3, bad_truncation);
    printf("CASE %sforge:%lu-bit-flips %d 0 | %d accepted\n", model_tag, (unsigned long)size,
           bad_flip ? 0 : 3, bad_flip);
    EXPECT(bad_truncation == 0, "forge: %d truncations accepted", bad_truncation);
    EXPECT(bad_flip == 0, "forge: %d bit flips accepted", bad_flip);
    /* refusals changed nothing: the instance continues */
    CASE("forge:instance-still-steps", fmi2OK, a->DoStep(c, t, 0.05, fmi2True));
    a->FreeFMUstate(c, &st);
    a->FreeInstance(c);
    free(blob);
    free(forged);
}

/* non-finite values and inadmissible tolerances (A) */
static void bad_values(api_t *a)
{
    const double nonfinite[3] = {NAN, INFINITY, -INFINITY};
    const double bad_tol[7] = {0.0, -1e-6, NAN, INFINITY, 1.0, 10.0, 1e300};
    fmi2Component c = instantiate(a, fmi2CoSimulation, "values");
    fmi2Component me;
    fmi2ValueReference vr_state = 0, vr_param = 2 * a->n, vr_der = a->n;
    fmi2Real before, after, x[MAXV], one = 1.0, dd = 0.0;
    char name[128];
    int i;
    for (i = 0; i < 3; i++) { /* instantiated */
        snprintf(name, sizeof(name), "value:SetReal(parameter=%g)", nonfinite[i]);
        CASE(name, fmi2Error, a->SetReal(c, &vr_param, 1, &nonfinite[i]));
        snprintf(name, sizeof(name), "value:SetReal(start=%g)", nonfinite[i]);
        CASE(name, fmi2Error, a->SetReal(c, &vr_state, 1, &nonfinite[i]));
    }
    for (i = 0; i < 7; i++) {
        snprintf(name, sizeof(name), "value:SetupExperiment(tolerance=%g)", bad_tol[i]);
        CASE(name, fmi2Error, a->SetupExperiment(c, fmi2True, bad_tol[i], 0.0, fmi2False, 0.0));
    }
    CASE("value:SetupExperiment(startTime=nan)", fmi2Error,
         a->SetupExperiment(c, fmi2False, 0.0, NAN, fmi2False, 0.0));
    /* nothing was changed, nothing entered the error state: a normal run follows */
    CASE("value:SetupExperiment(valid)", fmi2OK,
         a->SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0));
    CASE("value:EnterInitializationMode", fmi2OK, a->EnterInitializationMode(c));
    for (i = 0; i < 3; i++) { /* initializationMode: the refused value changes nothing */
        a->GetReal(c, &vr_param, 1, &before);
        snprintf(name, sizeof(name), "value:SetReal(init, parameter=%g)", nonfinite[i]);
        CASE(name, fmi2Error, a->SetReal(c, &vr_param, 1, &nonfinite[i]));
        a->GetReal(c, &vr_param, 1, &after);
        EXPECT(before == after, "%s changed the parameter", name);
    }
    CASE("value:ExitInitializationMode", fmi2OK, a->ExitInitializationMode(c));
    CASE("value:DirectionalDerivative(wrt parameter)", fmi2Error,
         a->GetDirectionalDerivative(c, &vr_der, 1, &vr_param, 1, &one, &dd));
    CASE("value:DirectionalDerivative(seed=nan)", fmi2Error,
         a->GetDirectionalDerivative(c, &vr_der, 1, &vr_state, 1, &nonfinite[0], &dd));
    CASE("value:DirectionalDerivative(unknown=state)", fmi2Error,
         a->GetDirectionalDerivative(c, &vr_state, 1, &vr_state, 1, &one, &dd));
    CASE("value:DirectionalDerivative(valid)", fmi2OK,
         a->GetDirectionalDerivative(c, &vr_der, 1, &vr_state, 1, &one, &dd));
    EXPECT(isfinite(dd), "directional derivative not finite");
    CASE("value:SetReal(tunable parameter=nan)", fmi2Error,
         a->SetReal(c, &vr_param, 1, &nonfinite[0]));
    CASE("value:DoStep(h=nan)", fmi2Error, a->DoStep(c, 0.0, NAN, fmi2True));
    a->Reset(c);
    initialize(a, c);
    CASE("value:DoStep(h=inf)", fmi2Error, a->DoStep(c, 0.0, INFINITY, fmi2True));
    a->Reset(c);
    initialize(a, c);
    CASE("value:DoStep(t=nan)", fmi2Error, a->DoStep(c, NAN, 0.1, fmi2True));
    a->Reset(c);
    initialize(a, c);
    CASE("value:DoStep(h=-1)", fmi2Error, a->DoStep(c, 0.0, -1.0, fmi2True));
    a->FreeInstance(c);

    me = instantiate(a, fmi2ModelExchange, "me");
    initialize(a, me);
    a->EnterContinuousTimeMode(me);
    for (i = 0; i < 3; i++) {
        a->GetContinuousStates(me, x, a->n);
        x[a->n - 1] = nonfinite[i];
        snprintf(name, sizeof(name), "value:SetContinuousStates(x=%g)", nonfinite[i]);
        CASE(name, fmi2Error, a->SetContinuousStates(me, x, a->n));
        snprintf(name, sizeof(name), "value:SetTime(%g)", nonfinite[i]);
        CASE(name, fmi2Error, a->SetTime(me, nonfinite[i]));
    }
    CASE("value:ME-still-works", fmi2OK, a->GetDerivatives(me, x, a->n));
    a->FreeInstance(me);
}

int main(int argc, char **argv)
{
    api_t A, B;
    api_t *pair[2][2] = {{&A, &B}, {&B, &A}};
    int k;
    if (argc != 5) {
        fprintf(stderr, "usage: %s A.so GUID_A B.so GUID_B\n", argv[0]);
        return 2;
    }
    memset(&A, 0, sizeof(A));
    memset(&B, 0, sizeof(B));
    A.path = argv[1];
    A.guid = argv[2];
    B.path = argv[3];
    B.guid = argv[4];
    load(&A);
    load(&B);
    CASE("instantiate-with-other-guid", fmi2Error,
         A.Instantiate("x", fmi2CoSimulation, B.guid, "", &callbacks, fmi2False, fmi2False) == NULL
             ? fmi2Error : fmi2OK);

    for (k = 0; k < 2; k++) {
        api_t *a = pair[k][0], *b = pair[k][1];
        const char *tag = k == 0 ? "A<-B" : "B<-A";
        fmi2Component cb = instantiate(b, fmi2CoSimulation, "b-cs");
        fmi2Component mb = instantiate(b, fmi2ModelExchange, "b-me");
        fmi2Component ca = instantiate(a, fmi2CoSimulation, "a-cs");
        fmi2FMUstate sb = NULL, check = NULL;
        fmi2Byte *blob, *again;
        size_t size = 0, size2 = 0;
        fmi2Real xb[4], yb[4];
        fmi2ValueReference vr[4] = {0, 1, 2, 3};
        initialize(b, cb);
        initialize(b, mb);
        initialize(a, ca);
        b->DoStep(cb, 0.0, 0.5, fmi2True);
        b->GetFMUstate(cb, &sb);
        b->SerializedFMUstateSize(cb, sb, &size);
        blob = (fmi2Byte *)malloc(size);
        b->SerializeFMUstate(cb, sb, blob, size);
        b->GetReal(cb, vr, 2, xb);

        foreign_states(tag, a, ca, sb, blob, size);
        /* B's state is untouched and still B's */
        CASE(k == 0 ? "A<-B:own-state-still-valid" : "B<-A:own-state-still-valid", fmi2OK,
             b->SetFMUstate(cb, sb));
        b->SerializedFMUstateSize(cb, sb, &size2);
        again = (fmi2Byte *)malloc(size2);
        b->SerializeFMUstate(cb, sb, again, size2);
        EXPECT(size2 == size && memcmp(blob, again, size) == 0, "%s: B's state changed", tag);
        b->DeSerializeFMUstate(cb, blob, size, &check);
        EXPECT(check != NULL, "%s: B's own bytes refused", tag);
        b->FreeFMUstate(cb, &check);

        foreign_instances(tag, a, cb, mb, sb);
        /* A's FreeInstance ignored B's instances: they still work */
        b->GetReal(cb, vr, 2, yb);
        EXPECT(memcmp(xb, yb, 2 * sizeof(double)) == 0, "%s: B's instance changed", tag);
        CASE(k == 0 ? "A<-B:other-instance-still-steps" : "B<-A:other-instance-still-steps",
             fmi2OK, b->DoStep(cb, 0.5, 0.5, fmi2True));
        b->FreeFMUstate(cb, &sb);
        b->FreeInstance(cb);
        b->FreeInstance(mb);
        a->FreeInstance(ca);
        free(blob);
        free(again);
    }
    model_tag = "A:";
    forged_states(&A);
    bad_values(&A);
    model_tag = "B:";
    forged_states(&B);
    bad_values(&B);
    model_tag = "";
    printf("%s: %d failure(s)\n", failures ? "FAILED" : "OK", failures);
    dlclose(A.h);
    dlclose(B.h);
    return failures ? 1 : 0;
}
