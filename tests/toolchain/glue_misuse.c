/* glue_misuse.c: misuse of two pysweep FMU binaries (FMI 2.0 or 3.0, in any combination) loaded
 * into one process.
 *
 * Usage: glue_misuse VA A.so GUID_A VB B.so GUID_B      (VA, VB: the FMI versions, 2 or 3)
 * Built and run by tests/build/test_glue_sanitizers.py, with the glue and this program compiled
 * with -fsanitize=address,undefined. Every case calls the binaries with something they must
 * refuse -- the other model's instances and FMU states in every function that takes one, forged
 * serialized states (recomputed checksum), truncated and corrupted states, non-finite values,
 * inadmissible tolerances, calls in the wrong machine state, freed instances and states (use
 * after free, double free) -- and checks the status (Error, Discard where the standard says so),
 * that the refusing instance still works where nothing was changed, and that no call takes
 * longer than a second. Prints one "CASE name status ms | last log message" line per case,
 * "FAIL ..." for every failed expectation and a "SUMMARY" line; exit status 0 iff nothing failed.
 *
 * GLUE_MISUSE_ISOLATE=1 runs every case in a child process first, so that a glue that crashes can
 * be measured: a crash (signal or sanitizer report) is status -1. A call that must be refused
 * stays in the child (its side effects, if it is wrongly accepted, are lost); a call that must
 * succeed is made again in this process if it did not crash.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define MAXV 256 /* generous buffers: refused calls must not touch them anyway */
enum { OK = 0, DISCARD = 2, ERROR = 3, CRASH = -1 };

#define FMI2_FUNCTIONS(X)                                                                   \
    X(Instantiate) X(FreeInstance) X(SetDebugLogging) X(SetupExperiment)                    \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal)   \
    X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean)         \
    X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize)    \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative)                 \
    X(EnterEventMode) X(NewDiscreteStates) X(EnterContinuousTimeMode)                       \
    X(CompletedIntegratorStep) X(SetTime) X(SetContinuousStates) X(GetDerivatives)          \
    X(GetEventIndicators) X(GetContinuousStates) X(GetNominalsOfContinuousStates)           \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep)          \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

#define FMI3_FUNCTIONS(X)                                                                   \
    X(InstantiateModelExchange) X(InstantiateCoSimulation) X(FreeInstance)                  \
    X(SetDebugLogging) X(EnterInitializationMode) X(ExitInitializationMode)                 \
    X(EnterEventMode) X(Terminate) X(Reset) X(GetFloat32) X(GetFloat64) X(GetInt8)          \
    X(GetUInt8) X(GetInt16) X(GetUInt16) X(GetInt32) X(GetUInt32) X(GetInt64) X(GetUInt64)  \
    X(GetBoolean) X(GetString) X(GetBinary) X(GetClock) X(SetFloat32) X(SetFloat64)         \
    X(SetInt8) X(SetUInt8) X(SetInt16) X(SetUInt16) X(SetInt32) X(SetUInt32) X(SetInt64)    \
    X(SetUInt64) X(SetBoolean) X(SetString) X(SetBinary) X(SetClock)                        \
    X(GetNumberOfVariableDependencies) X(GetVariableDependencies) X(GetFMUState)            \
    X(SetFMUState) X(FreeFMUState) X(SerializedFMUStateSize) X(SerializeFMUState)           \
    X(DeserializeFMUState) X(GetDirectionalDerivative) X(GetAdjointDerivative)              \
    X(EnterConfigurationMode) X(ExitConfigurationMode) X(GetIntervalDecimal)                \
    X(GetIntervalFraction) X(GetShiftDecimal) X(GetShiftFraction) X(SetIntervalDecimal)     \
    X(SetIntervalFraction) X(SetShiftDecimal) X(SetShiftFraction)                           \
    X(EvaluateDiscreteStates) X(UpdateDiscreteStates) X(EnterContinuousTimeMode)            \
    X(CompletedIntegratorStep) X(SetTime) X(SetContinuousStates)                            \
    X(GetContinuousStateDerivatives) X(GetEventIndicators) X(GetContinuousStates)           \
    X(GetNominalsOfContinuousStates) X(GetNumberOfEventIndicators)                          \
    X(GetNumberOfContinuousStates) X(EnterStepMode) X(GetOutputDerivatives) X(DoStep)       \
    X(ActivateModelPartition)

#define DECLARE2(name) fmi2##name##TYPE *name;
#define DECLARE3(name) fmi3##name##TYPE *name;
typedef struct { FMI2_FUNCTIONS(DECLARE2) } fmi2_api;
typedef struct { FMI3_FUNCTIONS(DECLARE3) } fmi3_api;

typedef struct {
    int v; /* FMI version */
    const char *path, *guid;
    void *h;
    fmi2_api f2;
    fmi3_api f3;
    unsigned n, np, nu; /* states, parameters, inputs (from a serialized state) */
} api_t;

static int failures = 0, tried = 0, held = 0, crashed = 0, wrong = 0, isolate = 0;
static char last_log[2048];
static const char *model_tag = ""; /* "A:" or "B:" in the single-model cases */

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env; (void)name; (void)status; (void)category;
    va_start(ap, message);
    vsnprintf(last_log, sizeof(last_log), message, ap);
    va_end(ap);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message)
{
    (void)env; (void)status; (void)category;
    snprintf(last_log, sizeof(last_log), "%s", message);
}

static const fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};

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

/* the status of a child that ran one case: its exit code, or CRASH */
static int child_status(pid_t pid)
{
    int ws = 0;
    if (waitpid(pid, &ws, 0) < 0) return CRASH;
    if (WIFEXITED(ws) && WEXITSTATUS(ws) <= 5) return WEXITSTATUS(ws);
    return CRASH; /* a signal, or the sanitizers' exit codes 98/99 */
}

static void record(const char *name, int expected, int st, double secs, double limit)
{
    printf("CASE %s%s %d %.3f | %s\n", model_tag, name, st, 1e3 * secs, last_log);
    tried++;
    if (st == expected) held++;
    else if (st == CRASH) crashed++;
    else wrong++;
    if (st != expected) failf("%s%s: status %d, expected %d", model_tag, name, st, expected);
    if (secs > limit) failf("%s%s: took %.3f s", model_tag, name, secs);
    fflush(stdout);
}

/* run expr (a status expression), time it (at most limit seconds), print it and compare with
 * the expected status */
#define CASE_LIMIT(name, expected, expr, limit)                                             \
    do {                                                                                    \
        double t0_;                                                                         \
        int st_;                                                                            \
        last_log[0] = '\0';                                                                 \
        fflush(stdout);                                                                     \
        t0_ = now();                                                                        \
        if (isolate) { /* a call that must succeed is repeated here if it did not crash */  \
            pid_t pid_ = fork();                                                            \
            if (pid_ == 0) _exit((expr) & 0xff);                                            \
            st_ = child_status(pid_);                                                       \
            if ((expected) == OK && st_ != CRASH) st_ = (expr);                             \
        } else {                                                                            \
            st_ = (expr);                                                                   \
        }                                                                                   \
        record(name, expected, st_, now() - t0_, limit);                                    \
    } while (0)
#define CASE(name, expected, expr) CASE_LIMIT(name, expected, expr, 1.0)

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

#define LOAD2(name) *(void **)&a->f2.name = sym(a, "fmi2" #name);
#define LOAD3(name) *(void **)&a->f3.name = sym(a, "fmi3" #name);

static void load(api_t *a)
{
    a->h = dlopen(a->path, RTLD_NOW | RTLD_LOCAL);
    if (!a->h) {
        fprintf(stderr, "dlopen %s: %s\n", a->path, dlerror());
        exit(2);
    }
    if (a->v == 2) {
        FMI2_FUNCTIONS(LOAD2)
    } else {
        FMI3_FUNCTIONS(LOAD3)
    }
}

/* ----------------------------------------------------------------------------------------- */
/* the operations every case uses, for either FMI version                                     */

static void *inst_new_guid(api_t *a, int cs, const char *name, const char *guid)
{
    if (a->v == 2)
        return a->f2.Instantiate(name, cs ? fmi2CoSimulation : fmi2ModelExchange, guid, "",
                                 &callbacks, fmi2False, fmi2False);
    if (cs)
        return a->f3.InstantiateCoSimulation(name, guid, "", fmi3False, fmi3False, fmi3False,
                                             fmi3False, NULL, 0, NULL, logger3, NULL);
    return a->f3.InstantiateModelExchange(name, guid, "", fmi3False, fmi3False, NULL, logger3);
}

static void *inst_new(api_t *a, int cs, const char *name)
{
    void *c = inst_new_guid(a, cs, name, a->guid);
    if (!c) {
        fprintf(stderr, "%s: instantiation failed: %s\n", a->path, last_log);
        exit(2);
    }
    return c;
}

static void inst_free(api_t *a, void *c)
{
    if (a->v == 2) a->f2.FreeInstance(c);
    else a->f3.FreeInstance(c);
}

/* FMI 2.0: fmi2SetupExperiment; FMI 3.0: fmi3EnterInitializationMode (which takes the tolerance) */
static int setup(api_t *a, void *c, int tol_defined, double tol, double start)
{
    if (a->v == 2) return a->f2.SetupExperiment(c, tol_defined, tol, start, fmi2False, 0.0);
    return a->f3.EnterInitializationMode(c, tol_defined, tol, start, fmi3False, 0.0);
}

static int enter_init(api_t *a, void *c)
{
    return a->v == 2 ? (int)a->f2.EnterInitializationMode(c) : OK; /* FMI 3.0: in setup */
}

static int exit_init(api_t *a, void *c)
{
    return a->v == 2 ? (int)a->f2.ExitInitializationMode(c) : (int)a->f3.ExitInitializationMode(c);
}

static void initialize(api_t *a, void *c)
{
    if (setup(a, c, 1, 1e-8, 0.0) != OK || enter_init(a, c) != OK || exit_init(a, c) != OK) {
        fprintf(stderr, "%s: initialisation failed: %s\n", a->path, last_log);
        exit(2);
    }
}

static int reset(api_t *a, void *c) { return a->v == 2 ? (int)a->f2.Reset(c) : (int)a->f3.Reset(c); }

static int terminate(api_t *a, void *c)
{
    return a->v == 2 ? (int)a->f2.Terminate(c) : (int)a->f3.Terminate(c);
}

static int get_real(api_t *a, void *c, const unsigned *vr, size_t n, double *v)
{
    return a->v == 2 ? (int)a->f2.GetReal(c, vr, n, v) : (int)a->f3.GetFloat64(c, vr, n, v, n);
}

static int set_real(api_t *a, void *c, const unsigned *vr, size_t n, const double *v)
{
    return a->v == 2 ? (int)a->f2.SetReal(c, vr, n, v) : (int)a->f3.SetFloat64(c, vr, n, v, n);
}

static int do_step(api_t *a, void *c, double t, double h)
{
    fmi3Boolean ev, term, early;
    fmi3Float64 last;
    if (a->v == 2) return a->f2.DoStep(c, t, h, fmi2True);
    return a->f3.DoStep(c, t, h, fmi3True, &ev, &term, &early, &last);
}

static int get_state(api_t *a, void *c, void **s)
{
    return a->v == 2 ? (int)a->f2.GetFMUstate(c, s) : (int)a->f3.GetFMUState(c, s);
}

static int set_state(api_t *a, void *c, void *s)
{
    return a->v == 2 ? (int)a->f2.SetFMUstate(c, s) : (int)a->f3.SetFMUState(c, s);
}

static int free_state(api_t *a, void *c, void **s)
{
    return a->v == 2 ? (int)a->f2.FreeFMUstate(c, s) : (int)a->f3.FreeFMUState(c, s);
}

static int ser_size(api_t *a, void *c, void *s, size_t *n)
{
    return a->v == 2 ? (int)a->f2.SerializedFMUstateSize(c, s, n)
                     : (int)a->f3.SerializedFMUStateSize(c, s, n);
}

static int serialize(api_t *a, void *c, void *s, unsigned char *buf, size_t n)
{
    return a->v == 2 ? (int)a->f2.SerializeFMUstate(c, s, (fmi2Byte *)buf, n)
                     : (int)a->f3.SerializeFMUState(c, s, buf, n);
}

static int deserialize(api_t *a, void *c, const unsigned char *buf, size_t n, void **s)
{
    return a->v == 2 ? (int)a->f2.DeSerializeFMUstate(c, (const fmi2Byte *)buf, n, s)
                     : (int)a->f3.DeserializeFMUState(c, buf, n, s);
}

static int enter_cont(api_t *a, void *me)
{
    return a->v == 2 ? (int)a->f2.EnterContinuousTimeMode(me) : (int)a->f3.EnterContinuousTimeMode(me);
}

static int set_cont_states(api_t *a, void *me, const double *x, size_t n)
{
    return a->v == 2 ? (int)a->f2.SetContinuousStates(me, x, n)
                     : (int)a->f3.SetContinuousStates(me, x, n);
}

static int get_cont_states(api_t *a, void *me, double *x, size_t n)
{
    return a->v == 2 ? (int)a->f2.GetContinuousStates(me, x, n)
                     : (int)a->f3.GetContinuousStates(me, x, n);
}

static int get_derivatives(api_t *a, void *me, double *dx, size_t n)
{
    return a->v == 2 ? (int)a->f2.GetDerivatives(me, dx, n)
                     : (int)a->f3.GetContinuousStateDerivatives(me, dx, n);
}

static int set_time(api_t *a, void *me, double t)
{
    return a->v == 2 ? (int)a->f2.SetTime(me, t) : (int)a->f3.SetTime(me, t);
}

static int dir_deriv(api_t *a, void *c, const unsigned *unk, const unsigned *known, const double *seed,
                     double *out)
{
    if (a->v == 2) return a->f2.GetDirectionalDerivative(c, unk, 1, known, 1, seed, out);
    return a->f3.GetDirectionalDerivative(c, unk, 1, known, 1, seed, 1, out, 1);
}

/* a void call that must ignore its argument: ERROR if it returned */
#define IGNORED(call) ((call), ERROR)

/* ----------------------------------------------------------------------------------------- */
/* serialized-state layout (see the format comment in fmu/common/glue_core.c)                  */

typedef struct {
    int known; /* 0: not a pysweep state of the documented format: no field forgeries */
    size_t mstate, tolerance_defined, time, stop_time, tolerance, rtol, x, x_set, p;
    size_t ode_rtol, ode_atol, hmax, max_steps, h, log_errold, k1_valid, t_k1, k1, n_rhs;
    size_t du, nu; /* input derivatives (du1[nu], du2[nu]) */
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
    size_t off = 8 + 4 + 4 + 4, glen, n, np, version;
    memset(&L, 0, sizeof(L));
    if (size < 40 || memcmp(b, "PYSWFMU", 7) != 0) return L;
    version = get_u32(b, 8); /* 1: without input derivatives (an older glue, to measure it) */
    if (version != 1 && version != 2) return L;
    glen = get_u32(b, off);
    off += 4 + glen;
    if (off + 12 > size) return L;
    n = get_u32(b, off);
    np = get_u32(b, off + 4);
    off += 12;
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
    L.du = off;
    L.nu = version == 2 && size >= off + 4 ? (size - off - 4) / 16 : 0;
    off += 16 * L.nu;
    L.total = off + 4;
    L.known = L.total == size;
    if (L.known) {
        a->n = (unsigned)n;
        a->np = (unsigned)np;
        a->nu = (unsigned)L.nu;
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
/* another model's instances in every function (FMI 2.0 and FMI 3.0 lists)                    */

#define F(fn, expr)                                                                         \
    do {                                                                                    \
        snprintf(name, sizeof(name), "%s:foreign-instance:%s", tag, fn);                    \
        CASE(name, ERROR, expr);                                                            \
    } while (0)

static void foreign_instances2(const char *tag, api_t *a, void *cs, void *me, void *sb)
{
    fmi2_api *f = &a->f2;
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
    F("SetDebugLogging", f->SetDebugLogging(cs, fmi2True, 0, NULL));
    F("SetupExperiment", f->SetupExperiment(cs, fmi2True, 1e-6, 0.0, fmi2False, 0.0));
    F("EnterInitializationMode", f->EnterInitializationMode(cs));
    F("ExitInitializationMode", f->ExitInitializationMode(cs));
    F("Terminate", f->Terminate(cs));
    F("Reset", f->Reset(cs));
    F("GetReal", f->GetReal(cs, vr, 4, r));
    F("GetInteger", f->GetInteger(cs, vr, 1, iv));
    F("GetBoolean", f->GetBoolean(cs, vr, 1, bv));
    F("GetString", f->GetString(cs, vr, 1, sv));
    F("SetReal", f->SetReal(cs, vr, 4, r));
    F("SetInteger", f->SetInteger(cs, vr, 1, iv));
    F("SetBoolean", f->SetBoolean(cs, vr, 1, bv));
    F("SetString", f->SetString(cs, vr, 1, sv));
    F("GetFMUstate", f->GetFMUstate(cs, &st));
    EXPECT(st == NULL, "%s: GetFMUstate wrote a state", tag);
    F("SetFMUstate", f->SetFMUstate(cs, sb));
    F("FreeFMUstate", f->FreeFMUstate(cs, &sb));
    EXPECT(sb != NULL, "%s: FreeFMUstate cleared the foreign state", tag);
    F("SerializedFMUstateSize", f->SerializedFMUstateSize(cs, sb, &n));
    F("SerializeFMUstate", f->SerializeFMUstate(cs, sb, bytes, sizeof(bytes)));
    F("DeSerializeFMUstate", f->DeSerializeFMUstate(cs, bytes, sizeof(bytes), &st));
    F("GetDirectionalDerivative", f->GetDirectionalDerivative(cs, vr, 1, vr, 1, r, r + 8));
    F("EnterEventMode", f->EnterEventMode(me));
    F("NewDiscreteStates", f->NewDiscreteStates(me, &info));
    F("EnterContinuousTimeMode", f->EnterContinuousTimeMode(me));
    F("CompletedIntegratorStep", f->CompletedIntegratorStep(me, fmi2True, &b1, &b2));
    F("SetTime", f->SetTime(me, 1.0));
    F("SetContinuousStates", f->SetContinuousStates(me, r, 2));
    F("GetDerivatives", f->GetDerivatives(me, r, 2));
    F("GetEventIndicators", f->GetEventIndicators(me, r, 0));
    F("GetContinuousStates", f->GetContinuousStates(me, r, 2));
    F("GetNominalsOfContinuousStates", f->GetNominalsOfContinuousStates(me, r, 2));
    F("SetRealInputDerivatives", f->SetRealInputDerivatives(cs, vr, 1, iv, r));
    F("GetRealOutputDerivatives", f->GetRealOutputDerivatives(cs, vr, 1, iv, r));
    F("DoStep", f->DoStep(cs, 0.0, 0.1, fmi2True));
    F("CancelStep", f->CancelStep(cs));
    F("GetStatus", f->GetStatus(cs, fmi2DoStepStatus, &s));
    F("GetRealStatus", f->GetRealStatus(cs, fmi2LastSuccessfulTime, r));
    F("GetIntegerStatus", f->GetIntegerStatus(cs, fmi2DoStepStatus, iv));
    F("GetBooleanStatus", f->GetBooleanStatus(cs, fmi2Terminated, bv));
    F("GetStringStatus", f->GetStringStatus(cs, fmi2PendingStatus, sv));
    F("FreeInstance", IGNORED(f->FreeInstance(cs)));
    F("FreeInstance(me)", IGNORED(f->FreeInstance(me)));
}

static void foreign_instances3(const char *tag, api_t *a, void *cs, void *me, void *sb)
{
    fmi3_api *f = &a->f3;
    fmi3ValueReference vr[MAXV];
    fmi3Float64 r[MAXV];
    fmi3Float32 r32[MAXV];
    fmi3Int8 i8[MAXV];
    fmi3UInt8 u8[MAXV];
    fmi3Int16 i16[MAXV];
    fmi3UInt16 u16[MAXV];
    fmi3Int32 i32[MAXV];
    fmi3UInt32 u32[MAXV];
    fmi3Int64 i64[MAXV];
    fmi3UInt64 u64[MAXV];
    fmi3Boolean bv[MAXV], b[6];
    fmi3String sv[MAXV];
    fmi3Binary bin[MAXV];
    size_t sizes[MAXV], n = 0;
    fmi3Clock clk[MAXV];
    fmi3IntervalQualifier q[MAXV];
    fmi3DependencyKind kinds[MAXV];
    fmi3Byte bytes[4096];
    fmi3FMUState st = NULL;
    fmi3Float64 t;
    char name[128];
    int i;
    for (i = 0; i < MAXV; i++) {
        vr[i] = (fmi3ValueReference)i;
        r[i] = 0.5;
        r32[i] = 0.5f;
        i8[i] = 0; u8[i] = 0; i16[i] = 0; u16[i] = 0; i32[i] = 0; u32[i] = 0; i64[i] = 0;
        u64[i] = 0; bv[i] = 0; sv[i] = ""; bin[i] = NULL; sizes[i] = 0; clk[i] = 0;
    }
    F("SetDebugLogging", f->SetDebugLogging(cs, fmi3True, 0, NULL));
    F("EnterInitializationMode", f->EnterInitializationMode(cs, fmi3True, 1e-6, 0.0, fmi3False, 0.0));
    F("ExitInitializationMode", f->ExitInitializationMode(cs));
    F("EnterEventMode", f->EnterEventMode(me));
    F("Terminate", f->Terminate(cs));
    F("Reset", f->Reset(cs));
    F("GetFloat32", f->GetFloat32(cs, vr, 1, r32, 1));
    F("GetFloat64", f->GetFloat64(cs, vr, 4, r, 4));
    F("GetInt8", f->GetInt8(cs, vr, 1, i8, 1));
    F("GetUInt8", f->GetUInt8(cs, vr, 1, u8, 1));
    F("GetInt16", f->GetInt16(cs, vr, 1, i16, 1));
    F("GetUInt16", f->GetUInt16(cs, vr, 1, u16, 1));
    F("GetInt32", f->GetInt32(cs, vr, 1, i32, 1));
    F("GetUInt32", f->GetUInt32(cs, vr, 1, u32, 1));
    F("GetInt64", f->GetInt64(cs, vr, 1, i64, 1));
    F("GetUInt64", f->GetUInt64(cs, vr, 1, u64, 1));
    F("GetBoolean", f->GetBoolean(cs, vr, 1, bv, 1));
    F("GetString", f->GetString(cs, vr, 1, sv, 1));
    F("GetBinary", f->GetBinary(cs, vr, 1, sizes, bin, 1));
    F("GetClock", f->GetClock(cs, vr, 1, clk));
    F("SetFloat32", f->SetFloat32(cs, vr, 1, r32, 1));
    F("SetFloat64", f->SetFloat64(cs, vr, 4, r, 4));
    F("SetInt8", f->SetInt8(cs, vr, 1, i8, 1));
    F("SetUInt8", f->SetUInt8(cs, vr, 1, u8, 1));
    F("SetInt16", f->SetInt16(cs, vr, 1, i16, 1));
    F("SetUInt16", f->SetUInt16(cs, vr, 1, u16, 1));
    F("SetInt32", f->SetInt32(cs, vr, 1, i32, 1));
    F("SetUInt32", f->SetUInt32(cs, vr, 1, u32, 1));
    F("SetInt64", f->SetInt64(cs, vr, 1, i64, 1));
    F("SetUInt64", f->SetUInt64(cs, vr, 1, u64, 1));
    F("SetBoolean", f->SetBoolean(cs, vr, 1, bv, 1));
    F("SetString", f->SetString(cs, vr, 1, sv, 1));
    F("SetBinary", f->SetBinary(cs, vr, 1, sizes, (const fmi3Binary *)bin, 1));
    F("SetClock", f->SetClock(cs, vr, 1, clk));
    F("GetNumberOfVariableDependencies", f->GetNumberOfVariableDependencies(cs, 0, &n));
    F("GetVariableDependencies", f->GetVariableDependencies(cs, 0, sizes, vr, sizes, kinds, 1));
    F("GetFMUState", f->GetFMUState(cs, &st));
    EXPECT(st == NULL, "%s: GetFMUState wrote a state", tag);
    F("SetFMUState", f->SetFMUState(cs, sb));
    F("FreeFMUState", f->FreeFMUState(cs, &sb));
    EXPECT(sb != NULL, "%s: FreeFMUState cleared the foreign state", tag);
    F("SerializedFMUStateSize", f->SerializedFMUStateSize(cs, sb, &n));
    F("SerializeFMUState", f->SerializeFMUState(cs, sb, bytes, sizeof(bytes)));
    F("DeserializeFMUState", f->DeserializeFMUState(cs, bytes, sizeof(bytes), &st));
    F("GetDirectionalDerivative", f->GetDirectionalDerivative(cs, vr, 1, vr, 1, r, 1, r + 8, 1));
    F("GetAdjointDerivative", f->GetAdjointDerivative(cs, vr, 1, vr, 1, r, 1, r + 8, 1));
    F("EnterConfigurationMode", f->EnterConfigurationMode(cs));
    F("ExitConfigurationMode", f->ExitConfigurationMode(cs));
    F("GetIntervalDecimal", f->GetIntervalDecimal(cs, vr, 1, r, q));
    F("GetIntervalFraction", f->GetIntervalFraction(cs, vr, 1, u64, u64 + 8, q));
    F("GetShiftDecimal", f->GetShiftDecimal(cs, vr, 1, r));
    F("GetShiftFraction", f->GetShiftFraction(cs, vr, 1, u64, u64 + 8));
    F("SetIntervalDecimal", f->SetIntervalDecimal(cs, vr, 1, r));
    F("SetIntervalFraction", f->SetIntervalFraction(cs, vr, 1, u64, u64 + 8));
    F("SetShiftDecimal", f->SetShiftDecimal(cs, vr, 1, r));
    F("SetShiftFraction", f->SetShiftFraction(cs, vr, 1, u64, u64 + 8));
    F("EvaluateDiscreteStates", f->EvaluateDiscreteStates(cs));
    F("UpdateDiscreteStates", f->UpdateDiscreteStates(me, b, b + 1, b + 2, b + 3, b + 4, &t));
    F("EnterContinuousTimeMode", f->EnterContinuousTimeMode(me));
    F("CompletedIntegratorStep", f->CompletedIntegratorStep(me, fmi3True, b, b + 1));
    F("SetTime", f->SetTime(me, 1.0));
    F("SetContinuousStates", f->SetContinuousStates(me, r, 2));
    F("GetContinuousStateDerivatives", f->GetContinuousStateDerivatives(me, r, 2));
    F("GetEventIndicators", f->GetEventIndicators(me, r, 0));
    F("GetContinuousStates", f->GetContinuousStates(me, r, 2));
    F("GetNominalsOfContinuousStates", f->GetNominalsOfContinuousStates(me, r, 2));
    F("GetNumberOfEventIndicators", f->GetNumberOfEventIndicators(me, &n));
    F("GetNumberOfContinuousStates", f->GetNumberOfContinuousStates(me, &n));
    F("EnterStepMode", f->EnterStepMode(cs));
    F("GetOutputDerivatives", f->GetOutputDerivatives(cs, vr, 1, i32, r, 1));
    F("DoStep", f->DoStep(cs, 0.0, 0.1, fmi3True, b, b + 1, b + 2, &t));
    F("ActivateModelPartition", f->ActivateModelPartition(cs, 0, 0.0));
    F("FreeInstance", IGNORED(f->FreeInstance(cs)));
    F("FreeInstance(me)", IGNORED(f->FreeInstance(me)));
}
#undef F

/* A's functions with B's instances (cs: a Co-Simulation, me: a Model Exchange instance of B) and
 * B's FMU state sb (from cs); the ME function with the CS instance and vice versa */
static void foreign_instances(const char *tag, api_t *a, void *cs, void *me, void *sb)
{
    double r[MAXV] = {0};
    char name[128];
    if (a->v == 2) foreign_instances2(tag, a, cs, me, sb);
    else foreign_instances3(tag, a, cs, me, sb);
    snprintf(name, sizeof(name), "%s:foreign-instance:GetDerivatives(cs)", tag);
    CASE(name, ERROR, get_derivatives(a, cs, r, 2));
    snprintf(name, sizeof(name), "%s:foreign-instance:DoStep(me)", tag);
    CASE(name, ERROR, do_step(a, me, 0.0, 0.1));
}

/* A's own instance c with B's state sb and B's serialized state */
static void foreign_states(const char *tag, api_t *a, void *c, void *sb, const unsigned char *blob_b,
                           size_t size_b)
{
    unsigned char bytes[4096];
    void *st = NULL, *keep = sb;
    unsigned vr0[1] = {0};
    double r0[1];
    size_t n = 0;
    char name[128];
#define F(fn, expr)                                                                         \
    do {                                                                                    \
        snprintf(name, sizeof(name), "%s:foreign-state:%s", tag, fn);                       \
        CASE(name, ERROR, expr);                                                            \
    } while (0)
    F("SetFMUstate", set_state(a, c, sb));
    F("GetFMUstate(into foreign)", get_state(a, c, &sb));
    F("FreeFMUstate", free_state(a, c, &sb));
    EXPECT(sb == keep, "%s: FreeFMUstate changed the foreign state pointer", tag);
    F("SerializedFMUstateSize", ser_size(a, c, sb, &n));
    F("SerializeFMUstate", serialize(a, c, sb, bytes, sizeof(bytes)));
    F("DeSerializeFMUstate(into foreign)", deserialize(a, c, blob_b, size_b, &sb));
    F("DeSerializeFMUstate(foreign bytes)", deserialize(a, c, blob_b, size_b, &st));
    EXPECT(st == NULL, "%s: DeSerializeFMUstate made a state from foreign bytes", tag);
    /* type confusion within A: an instance where a state is expected and vice versa */
    get_state(a, c, &st);
    F("SetFMUstate(instance as state)", set_state(a, c, c));
    F("SerializedFMUstateSize(instance as state)", ser_size(a, c, c, &n));
    F("GetReal(state as instance)", get_real(a, st, vr0, 1, r0));
    F("DoStep(state as instance)", do_step(a, st, 0.0, 0.01));
    F("FreeInstance(state as instance)", IGNORED(inst_free(a, st)));
    free_state(a, c, &st);
    EXPECT(st == NULL, "%s: own state not freed", tag);
#undef F
    /* nothing changed: the instance still steps */
    snprintf(name, sizeof(name), "%s:foreign-state:instance-still-steps", tag);
    CASE(name, OK, do_step(a, c, 0.0, 0.01));
}

/* ----------------------------------------------------------------------------------------- */
/* forged, truncated and corrupted serialized states of A                                      */

static int all_truncations_refused(api_t *a, void *c, const unsigned char *blob, size_t size)
{
    size_t k;
    int accepted = 0;
    for (k = 0; k < size; k++) {
        void *out = NULL;
        if (deserialize(a, c, blob, k, &out) != ERROR || out) accepted++;
    }
    printf("INFO %s%lu truncations: %d accepted\n", model_tag, (unsigned long)size, accepted);
    fflush(stdout);
    return accepted ? OK : ERROR;
}

static int all_bit_flips_refused(api_t *a, void *c, const unsigned char *blob, size_t size)
{
    unsigned char *flipped = (unsigned char *)malloc(size);
    size_t k;
    int accepted = 0;
    for (k = 0; k < size; k++) {
        void *out = NULL;
        memcpy(flipped, blob, size);
        flipped[k] ^= (unsigned char)(1u << (k % 8));
        if (deserialize(a, c, flipped, size, &out) != ERROR || out) accepted++;
    }
    free(flipped);
    printf("INFO %s%lu bit flips: %d accepted\n", model_tag, (unsigned long)size, accepted);
    fflush(stdout);
    return accepted ? OK : ERROR;
}

/* a CS instance set up at startTime = start and stepped once by h: the status of the step
 * (t + h == t in double precision must be refused, not answered OK without advancing) */
static int step_lost(api_t *a, double start, double h)
{
    void *c = inst_new(a, 1, "lost");
    int st = setup(a, c, 1, 1e-8, start);
    if (st == OK) st = enter_init(a, c);
    if (st == OK) st = exit_init(a, c);
    if (st == OK) st = do_step(a, c, start, h);
    inst_free(a, c);
    return st;
}

/* a resealed state of c with its time forged to t, set and stepped by h: the step's status */
static int forged_time_step(api_t *a, void *c, const unsigned char *blob, size_t size,
                            size_t off, double t, double h)
{
    unsigned char *b = (unsigned char *)malloc(size);
    void *s = NULL;
    int st;
    memcpy(b, blob, size);
    put_f64(b, off, t);
    reseal(b, size);
    st = deserialize(a, c, b, size, &s);
    if (st == OK) st = set_state(a, c, s);
    if (st == OK) st = do_step(a, c, t, h);
    if (s) free_state(a, c, &s);
    free(b);
    return st;
}

static void forged_states(api_t *a)
{
    void *c = inst_new(a, 1, "forge");
    void *st = NULL, *out = NULL;
    unsigned char *blob, *forged;
    size_t size = 0;
    layout_t L;
    double t = 0.0;
    int i;
    initialize(a, c);
    for (i = 0; i < 20; i++, t += 0.05) do_step(a, c, t, 0.05);
    get_state(a, c, &st);
    ser_size(a, c, st, &size);
    blob = (unsigned char *)calloc(size + 1, 1);
    forged = (unsigned char *)calloc(size + 1, 1);
    serialize(a, c, st, blob, size);
    L = parse_layout(a, blob, size);
    if (!L.known && a->v == 3) { /* N for the cases that need it, from the FMU itself */
        void *me = inst_new(a, 0, "count");
        size_t nx = 0;
        a->f3.GetNumberOfContinuousStates(me, &nx);
        a->n = (unsigned)nx;
        inst_free(a, me);
    }
    if (!L.known) failf("%sforge: the serialized state (%lu bytes) does not have the documented "
                        "layout: field forgeries skipped", model_tag, (unsigned long)size);

    CASE("forge:untouched", OK, deserialize(a, c, blob, size, &out));
    free_state(a, c, &out);

#define FORGE(label, edit)                                                                  \
    do {                                                                                    \
        if (!L.known) break;                                                                \
        memcpy(forged, blob, size);                                                         \
        edit;                                                                               \
        reseal(forged, size);                                                               \
        out = NULL;                                                                         \
        CASE("forge:" label, ERROR, deserialize(a, c, forged, size, &out));                 \
        EXPECT(out == NULL, "forge:%s made a state", label);                                \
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
    FORGE("mstate=eventMode(CS)", put_i32(forged, L.mstate, 1 << 2));
    FORGE("n_rhs=-1", put_i64(forged, L.n_rhs, -1));
    FORGE("x_set=2", forged[L.x_set] = 2);
    if (a->v == 3) FORGE("mstate=stepFailed(FMI3)", put_i32(forged, L.mstate, 1 << 5));
    FORGE("mstate=intermediateUpdateMode", put_i32(forged, L.mstate, 1 << 8));
    if (L.nu > 0) {
        FORGE("du1=nan", put_f64(forged, L.du, NAN));
        FORGE("du2=inf", put_f64(forged, L.du + 8 * L.nu, INFINITY));
    }
#undef FORGE
    /* every truncation and every single-bit flip (without resealing) is refused */
    CASE("forge:truncations", ERROR, all_truncations_refused(a, c, blob, size));
    CASE("forge:bit-flips", ERROR, all_bit_flips_refused(a, c, blob, size));
    if (L.known) { /* accepted or not, a state at t = 1e300 must not step "OK" without advancing */
        void *c2 = inst_new(a, 1, "forge-time");
        initialize(a, c2);
        CASE("forge:time=1e300 then DoStep(h=0.05)", ERROR,
             forged_time_step(a, c2, blob, size, L.time, 1e300, 0.05));
        inst_free(a, c2);
    }
    /* refusals changed nothing: the instance continues */
    CASE("forge:instance-still-steps", OK, do_step(a, c, t, 0.05));
    free_state(a, c, &st);
    inst_free(a, c);
    free(blob);
    free(forged);
}

/* ----------------------------------------------------------------------------------------- */
/* non-finite values and inadmissible tolerances (A)                                           */

static void bad_values(api_t *a)
{
    const double nonfinite[3] = {NAN, INFINITY, -INFINITY};
    const double bad_tol[7] = {0.0, -1e-6, NAN, INFINITY, 1.0, 10.0, 1e300};
    void *c = inst_new(a, 1, "values");
    void *me;
    unsigned vr_state = 0, vr_param = 2 * a->n, vr_der = a->n;
    double before, after, x[MAXV], one = 1.0, dd = 0.0;
    char name[128];
    int i;
    for (i = 0; i < 3; i++) { /* instantiated */
        snprintf(name, sizeof(name), "value:SetReal(parameter=%g)", nonfinite[i]);
        CASE(name, ERROR, set_real(a, c, &vr_param, 1, &nonfinite[i]));
        snprintf(name, sizeof(name), "value:SetReal(start=%g)", nonfinite[i]);
        CASE(name, ERROR, set_real(a, c, &vr_state, 1, &nonfinite[i]));
    }
    for (i = 0; i < 7; i++) {
        snprintf(name, sizeof(name), "value:SetupExperiment(tolerance=%g)", bad_tol[i]);
        CASE(name, ERROR, setup(a, c, 1, bad_tol[i], 0.0));
    }
    CASE("value:SetupExperiment(startTime=nan)", ERROR, setup(a, c, 0, 0.0, NAN));
    /* nothing was changed, nothing entered the error state: a normal run follows */
    CASE("value:SetupExperiment(valid)", OK, setup(a, c, 1, 1e-8, 0.0));
    CASE("value:EnterInitializationMode", OK, enter_init(a, c));
    for (i = 0; i < 3; i++) { /* initializationMode: the refused value changes nothing */
        get_real(a, c, &vr_param, 1, &before);
        snprintf(name, sizeof(name), "value:SetReal(init, parameter=%g)", nonfinite[i]);
        CASE(name, ERROR, set_real(a, c, &vr_param, 1, &nonfinite[i]));
        get_real(a, c, &vr_param, 1, &after);
        EXPECT(before == after, "%s changed the parameter", name);
    }
    CASE("value:ExitInitializationMode", OK, exit_init(a, c));
    CASE("value:DirectionalDerivative(wrt parameter)", ERROR,
         dir_deriv(a, c, &vr_der, &vr_param, &one, &dd));
    CASE("value:DirectionalDerivative(seed=nan)", ERROR,
         dir_deriv(a, c, &vr_der, &vr_state, &nonfinite[0], &dd));
    CASE("value:DirectionalDerivative(unknown=state)", ERROR,
         dir_deriv(a, c, &vr_state, &vr_state, &one, &dd));
    if (a->v == 2) {
        CASE("value:DirectionalDerivative(valid)", OK,
             dir_deriv(a, c, &vr_der, &vr_state, &one, &dd));
        EXPECT(isfinite(dd), "directional derivative not finite");
    }
    CASE("value:SetReal(tunable parameter=nan)", ERROR, set_real(a, c, &vr_param, 1, &nonfinite[0]));
    if (a->v == 2 && a->nu > 0) { /* the last parameter is an input */
        unsigned vr_in = 2 * a->n + a->np - 1;
        int order1 = 1, order3 = 3;
        CASE("value:SetRealInputDerivatives(nan)", ERROR,
             a->f2.SetRealInputDerivatives(c, &vr_in, 1, &order1, &nonfinite[0]));
        CASE("value:SetRealInputDerivatives(order=3)", ERROR,
             a->f2.SetRealInputDerivatives(c, &vr_in, 1, &order3, &one));
        CASE("value:SetRealInputDerivatives(valid)", OK,
             a->f2.SetRealInputDerivatives(c, &vr_in, 1, &order1, &one));
        CASE("value:SetRealInputDerivatives(state)", ERROR,
             a->f2.SetRealInputDerivatives(c, &vr_state, 1, &order1, &one));
        reset(a, c);
        initialize(a, c);
    }
    CASE("value:DoStep(h=nan)", ERROR, do_step(a, c, 0.0, NAN));
    reset(a, c);
    initialize(a, c);
    CASE("value:DoStep(h=inf)", ERROR, do_step(a, c, 0.0, INFINITY));
    reset(a, c);
    initialize(a, c);
    CASE("value:DoStep(t=nan)", ERROR, do_step(a, c, NAN, 0.1));
    reset(a, c);
    initialize(a, c);
    CASE("value:DoStep(h=-1)", ERROR, do_step(a, c, 0.0, -1.0));
    /* t + h == t: refused (fmi2Error/fmi3Error), never OK without advancing */
    CASE("value:DoStep(t=1e300, h=0.05 lost)", ERROR, step_lost(a, 1e300, 0.05));
    CASE("value:DoStep(t=1e17, h=1 lost)", ERROR, step_lost(a, 1e17, 1.0));
    inst_free(a, c);

    me = inst_new(a, 0, "me");
    initialize(a, me);
    enter_cont(a, me);
    for (i = 0; i < 3; i++) {
        get_cont_states(a, me, x, a->n);
        x[a->n - 1] = nonfinite[i];
        snprintf(name, sizeof(name), "value:SetContinuousStates(x=%g)", nonfinite[i]);
        CASE(name, ERROR, set_cont_states(a, me, x, a->n));
        snprintf(name, sizeof(name), "value:SetTime(%g)", nonfinite[i]);
        CASE(name, ERROR, set_time(a, me, nonfinite[i]));
    }
    CASE("value:ME-still-works", OK, get_derivatives(a, me, x, a->n));
    inst_free(a, me);
}

/* ----------------------------------------------------------------------------------------- */
/* calls in the wrong machine state (A); each refusal enters the error state, Reset leaves it  */

static void wrong_states(api_t *a)
{
    void *c = inst_new(a, 1, "states"), *me = inst_new(a, 0, "states-me");
    unsigned vr0 = 0;
    double x = 0.0, r[MAXV];
    CASE("state:DoStep(instantiated)", ERROR, do_step(a, c, 0.0, 0.1));
    reset(a, c);
    if (a->v == 2) { /* FMI 3.0 allows getters in Instantiated (start values) */
        CASE("state:GetReal(instantiated)", ERROR, get_real(a, c, &vr0, 1, &x));
        reset(a, c);
    }
    CASE("state:ExitInitializationMode(instantiated)", ERROR, exit_init(a, c));
    reset(a, c);
    initialize(a, c);
    CASE("state:SetupExperiment(stepComplete)", ERROR, setup(a, c, 1, 1e-8, 0.0));
    reset(a, c);
    initialize(a, c);
    CASE("state:SetReal(state after initialization)", ERROR, set_real(a, c, &vr0, 1, &x));
    reset(a, c);
    initialize(a, c);
    CASE("state:DoStep(t differs from the FMU time)", ERROR, do_step(a, c, 5.0, 0.1));
    reset(a, c);
    initialize(a, c);
    CASE("state:GetDerivatives(CS instance)", ERROR, get_derivatives(a, c, r, a->n));
    reset(a, c);
    initialize(a, c);
    CASE("state:Terminate", OK, terminate(a, c));
    CASE("state:DoStep(terminated)", ERROR, do_step(a, c, 0.0, 0.1));
    CASE("state:DoStep(error)", ERROR, do_step(a, c, 0.0, 0.1));
    CASE("state:Reset(error)", OK, reset(a, c));
    initialize(a, c);
    CASE("state:DoStep-after-Reset", OK, do_step(a, c, 0.0, 0.1));
    initialize(a, me);
    CASE("state:DoStep(ME instance)", ERROR, do_step(a, me, 0.0, 0.1));
    reset(a, me);
    initialize(a, me);
    CASE("state:SetContinuousStates(eventMode)", ERROR, set_cont_states(a, me, r, a->n));
    inst_free(a, c);
    inst_free(a, me);
}

/* more live FMU states than the registry's first table has slots: all usable, all freed */
static int many_live_states(api_t *a, void *c, size_t n)
{
    void **st = (void **)calloc(n, sizeof(void *));
    size_t k, bad = 0;
    for (k = 0; k < n; k++)
        if (get_state(a, c, &st[k]) != OK || !st[k]) bad++;
    if (set_state(a, c, st[0]) != OK || set_state(a, c, st[n - 1]) != OK) bad++;
    for (k = 0; k < n; k++) {
        void *copy = st[k];
        if (free_state(a, c, &st[k]) != OK) bad++;
        st[k] = copy;
    }
    for (k = 0; k < n; k += 997) /* freed: refused */
        if (set_state(a, c, st[k]) != ERROR) bad++;
    free(st);
    printf("INFO %s%lu live FMU states: %lu failures\n", model_tag, (unsigned long)n,
           (unsigned long)bad);
    fflush(stdout);
    return bad ? ERROR : OK;
}

/* ----------------------------------------------------------------------------------------- */
/* FMI 3.0 intermediate update (A with inputs): misuse from inside fmi3DoStep's callback        */

static api_t *cb_api;
static void *cb_inst;
static int cb_status[6], cb_calls;

static void misusing_callback(fmi3InstanceEnvironment env, fmi3Float64 t, fmi3Boolean set_requested,
                              fmi3Boolean get_allowed, fmi3Boolean step_finished, fmi3Boolean can_return_early,
                              fmi3Boolean *early_return, fmi3Float64 *early_return_time)
{
    fmi3_api *f = &cb_api->f3;
    unsigned vr_state = 0, vr_in = 2 * cb_api->n + cb_api->np - 1;
    double nan = NAN, zero = 0.0, x;
    fmi3FMUState st = NULL;
    fmi3Boolean b[3];
    fmi3Float64 last;
    (void)env; (void)t; (void)set_requested; (void)get_allowed; (void)step_finished;
    (void)can_return_early; (void)early_return; (void)early_return_time;
    if (cb_calls++ > 0) return;
    cb_status[0] = f->SetFloat64(cb_inst, &vr_state, 1, &zero, 1);  /* not an intermediate input */
    cb_status[1] = f->DoStep(cb_inst, 0.0, 0.1, fmi3True, b, b + 1, b + 2, &last);
    cb_status[2] = f->GetFMUState(cb_inst, &st);
    cb_status[3] = f->GetFloat64(cb_inst, &vr_state, 1, &x, 1);  /* intermediateVariableGetAllowed false */
    cb_status[4] = f->SetFloat64(cb_inst, &vr_in, 1, &nan, 1);
    cb_status[5] = f->SetFloat64(cb_inst, &vr_in, 1, &zero, 1);  /* allowed */
    f->FreeInstance(cb_inst);                                      /* must be ignored */
}

static void intermediate_misuse(api_t *a)
{
    static const char *names[6] = {"SetFloat64(state)", "DoStep(nested)", "GetFMUState", "GetFloat64",
                                   "SetFloat64(input=nan)", "SetFloat64(input)"};
    const int expected[6] = {ERROR, ERROR, ERROR, ERROR, ERROR, OK};
    unsigned vr_in = 2 * a->n + a->np - 1, vr_state = 0;
    char name[128];
    int k;
    if (a->v != 3 || a->nu == 0) return;
    cb_api = a;
    cb_calls = 0;
    cb_inst = a->f3.InstantiateCoSimulation("intermediate", a->guid, "", fmi3False, fmi3False, fmi3False,
                                            fmi3False, &vr_in, 1, NULL, logger3, misusing_callback);
    EXPECT(cb_inst != NULL, "instantiation with an intermediate input failed: %s", last_log);
    if (!cb_inst) return;
    CASE("intermediate:Instantiate(required=state)", ERROR,
         a->f3.InstantiateCoSimulation("x", a->guid, "", fmi3False, fmi3False, fmi3False, fmi3False,
                                       &vr_state, 1, NULL, logger3, misusing_callback) ? OK : ERROR);
    initialize(a, cb_inst);
    CASE("intermediate:DoStep", OK, do_step(a, cb_inst, 0.0, 0.1));
    EXPECT(cb_calls > 0, "the intermediate update callback was not called");
    for (k = 0; k < 6; k++) {
        snprintf(name, sizeof(name), "intermediate:%s", names[k]);
        CASE(name, expected[k], cb_status[k]);
    }
    CASE("intermediate:instance-still-steps", OK, do_step(a, cb_inst, 0.1, 0.1));
    inst_free(a, cb_inst);
}

/* ----------------------------------------------------------------------------------------- */
/* freed instances and FMU states (A): refused without touching the freed memory               */

static void freed_handles(api_t *a)
{
    void *c = inst_new(a, 1, "freed"), *d = inst_new(a, 1, "freed-instance");
    void *st = NULL, *copy;
    unsigned char bytes[4096];
    unsigned vr0 = 0;
    double x = 0.0;
    size_t n = 0;
    initialize(a, c);
    initialize(a, d);
    get_state(a, c, &st);
    copy = st;
    CASE("freed:FreeFMUstate", OK, free_state(a, c, &st));
    EXPECT(st == NULL, "FreeFMUstate did not clear the pointer");
    CASE("freed:SetFMUstate(freed state)", ERROR, set_state(a, c, copy));
    CASE("freed:SerializedFMUstateSize(freed state)", ERROR, ser_size(a, c, copy, &n));
    CASE("freed:SerializeFMUstate(freed state)", ERROR, serialize(a, c, copy, bytes, sizeof(bytes)));
    CASE("freed:GetFMUstate(into freed state)", ERROR, get_state(a, c, &copy));
    st = copy;
    CASE("freed:FreeFMUstate(twice)", ERROR, free_state(a, c, &st));
    inst_free(a, d);
    CASE("freed:GetReal(freed instance)", ERROR, get_real(a, d, &vr0, 1, &x));
    CASE("freed:DoStep(freed instance)", ERROR, do_step(a, d, 0.0, 0.1));
    CASE("freed:Reset(freed instance)", ERROR, reset(a, d));
    CASE("freed:FreeInstance(twice)", ERROR, IGNORED(inst_free(a, d)));
    CASE("freed:instance-still-steps", OK, do_step(a, c, 0.0, 0.01));
    CASE_LIMIT("freed:100000-live-states", OK, many_live_states(a, c, 100000), 60.0);
    inst_free(a, c);
}

int main(int argc, char **argv)
{
    api_t A, B;
    api_t *pair[2][2] = {{&A, &B}, {&B, &A}};
    int k;
    if (argc != 7) {
        fprintf(stderr, "usage: %s VA A.so GUID_A VB B.so GUID_B\n", argv[0]);
        return 2;
    }
    isolate = getenv("GLUE_MISUSE_ISOLATE") && atoi(getenv("GLUE_MISUSE_ISOLATE"));
    memset(&A, 0, sizeof(A));
    memset(&B, 0, sizeof(B));
    A.v = atoi(argv[1]);
    A.path = argv[2];
    A.guid = argv[3];
    B.v = atoi(argv[4]);
    B.path = argv[5];
    B.guid = argv[6];
    load(&A);
    load(&B);
    CASE("instantiate-with-other-guid", ERROR,
         inst_new_guid(&A, 1, "x", B.guid) == NULL ? ERROR : OK);

    for (k = 0; k < 2; k++) {
        api_t *a = pair[k][0], *b = pair[k][1];
        const char *tag = k == 0 ? "A<-B" : "B<-A";
        void *cb = inst_new(b, 1, "b-cs"), *mb = inst_new(b, 0, "b-me"), *ca = inst_new(a, 1, "a-cs");
        void *sb = NULL, *check = NULL;
        unsigned char *blob, *again;
        size_t size = 0, size2 = 0;
        double xb[4], yb[4];
        unsigned vr[4] = {0, 1, 2, 3};
        char name[128];
        initialize(b, cb);
        initialize(b, mb);
        initialize(a, ca);
        do_step(b, cb, 0.0, 0.5);
        get_state(b, cb, &sb);
        ser_size(b, cb, sb, &size);
        blob = (unsigned char *)malloc(size);
        serialize(b, cb, sb, blob, size);
        get_real(b, cb, vr, 2, xb);

        foreign_states(tag, a, ca, sb, blob, size);
        /* B's state is untouched and still B's */
        snprintf(name, sizeof(name), "%s:own-state-still-valid", tag);
        CASE(name, OK, set_state(b, cb, sb));
        ser_size(b, cb, sb, &size2);
        again = (unsigned char *)malloc(size2);
        serialize(b, cb, sb, again, size2);
        EXPECT(size2 == size && memcmp(blob, again, size) == 0, "%s: B's state changed", tag);
        deserialize(b, cb, blob, size, &check);
        EXPECT(check != NULL, "%s: B's own bytes refused", tag);
        free_state(b, cb, &check);

        foreign_instances(tag, a, cb, mb, sb);
        /* A's FreeInstance ignored B's instances: they still work */
        get_real(b, cb, vr, 2, yb);
        EXPECT(memcmp(xb, yb, 2 * sizeof(double)) == 0, "%s: B's instance changed", tag);
        snprintf(name, sizeof(name), "%s:other-instance-still-steps", tag);
        CASE(name, OK, do_step(b, cb, 0.5, 0.5));
        free_state(b, cb, &sb);
        inst_free(b, cb);
        inst_free(b, mb);
        inst_free(a, ca);
        free(blob);
        free(again);
    }
    model_tag = "A:";
    forged_states(&A);
    bad_values(&A);
    wrong_states(&A);
    freed_handles(&A);
    model_tag = "B:";
    forged_states(&B);
    bad_values(&B);
    wrong_states(&B);
    intermediate_misuse(&B);
    freed_handles(&B);
    model_tag = "";
    printf("SUMMARY tried %d held %d crash %d wrong %d\n", tried, held, crashed, wrong);
    printf("%s: %d failure(s)\n", failures ? "FAILED" : "OK", failures);
    dlclose(A.h);
    dlclose(B.h);
    return failures ? 1 : 0;
}
