/* fmi2_glue.c: FMI 2.0 Model Exchange + Co-Simulation interface around model.h.
 *
 * One shared object serves both interface types (chosen by fmuType in fmi2Instantiate).
 * The model is a pure ODE dx/dt = f(t, x, p) without inputs, events, or Integer/Boolean/
 * String variables. Value references (see model.h):
 *   0 .. N-1 states, N .. 2N-1 derivatives, 2N .. 2N+P-1 parameters.
 *
 * Co-Simulation integrates with the adaptive Dormand-Prince 5(4) method (dopri5.c); the
 * step size and the FSAL derivative carry over between fmi2DoStep calls. The relative
 * tolerance comes from fmi2SetupExperiment, default MODEL_DEFAULT_TOLERANCE (the
 * DefaultExperiment tolerance of modelDescription.xml); atol = rtol. Admissible tolerances:
 * (0, 0.1]; below 1e-14 the FMU uses 1e-14 (with a warning); 0, > 0.1 or non-finite: fmi2Error.
 *
 * Identity: instances and FMU states start with a header (magic, FNV-1a 64 hash of the GUID,
 * N, P and the size of the core data). Every function that takes an instance or an FMU state
 * checks it, so that an instance or state of another pysweep FMU in the same process is refused
 * with fmi2Error instead of being read with the wrong layout. De-serialised states are checked
 * field by field (finite times, states and parameters, admissible integrator settings such as
 * a bounded max_steps) before they are accepted.
 *
 * Non-finite values are refused with fmi2Error and a log message naming the variable
 * (parameters, inputs, start values, continuous states, time, tolerance, seeds of directional
 * derivatives); a refused call changes nothing and does not enter the error state.
 *
 * All instance data lives in memory from the environment's allocateMemory; there are
 * no mutable globals, so any number of instances can coexist.
 *
 * Log categories (for <LogCategories> in modelDescription.xml):
 *   logEvents, logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal,
 *   logFmiCall (trace of every call), logIntegrator (integrator statistics), logAll.
 * A message is passed to the logger if its category (or logAll) is enabled. Debug
 * messages (status fmi2OK: logFmiCall, logIntegrator, logEvents) additionally need
 * loggingOn. With loggingOn = false at instantiation the categories logStatusWarning,
 * logStatusDiscard, logStatusError and logStatusFatal are enabled, so that warnings and
 * errors are reported by default; fmi2SetDebugLogging(c, fmi2False, 0, NULL) silences
 * everything, fmi2SetDebugLogging(c, fmi2True, n, cats) enables exactly cats,
 * fmi2SetDebugLogging(c, fmi2False, n, cats) disables cats.
 *
 * Exactly the 44 FMI 2.0 functions are exported (FMI2_Export, the builder compiles with
 * -fvisibility=hidden); integrator statistics are logged under logIntegrator.
 *
 * Directional derivatives (providesDirectionalDerivative="true"): d(der(x))/d(x) and
 * d(der(x))/d(u) for the inputs u, by central differences of the right-hand side; any other
 * unknown or known (e.g. a parameter) is refused with fmi2Error without entering the error state.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#include "dopri5.h" /* includes model.h (with hidden visibility for the internal symbols) */

#if MODEL_N_STATES < 0 || MODEL_N_PARAMS < 0 || MODEL_N_INPUTS < 0 || MODEL_N_INPUTS > MODEL_N_PARAMS
#error "MODEL_N_STATES, MODEL_N_PARAMS must be >= 0 and 0 <= MODEL_N_INPUTS <= MODEL_N_PARAMS"
#endif
#ifndef MODEL_DEFAULT_TOLERANCE
#error "model_config.h must define MODEL_DEFAULT_TOLERANCE (the DefaultExperiment tolerance)"
#endif

#define NX MODEL_N_STATES
#define NP MODEL_N_PARAMS

#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
/* Reference every model function from this translation unit, so that the hidden
 * visibility of their declarations (dopri5.h) applies even where the optimiser removed
 * all calls (e.g. MODEL_N_STATES == 0). */
static const struct {
    void (*default_parameters)(double *);
    int (*parameter_is_settable)(int);
    int (*parameter_is_input)(int);
    int (*outputs)(double, const double *, const double *, const double *, double *);
    void (*update_calculated)(double *);
    void (*default_start)(const double *, double *);
    int (*derivatives)(double, const double *, const double *, double *);
    const char *(*variable_name)(int);
} model_function_refs __attribute__((used)) = {
    model_default_parameters, model_parameter_is_settable, model_parameter_is_input,
    model_outputs,            model_update_calculated,     model_default_start,
    model_derivatives,        model_variable_name};
#endif

/* ------------------------------------------------------------------------------------ */
/* machine states                                                                         */

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,          /* initializationMode */
    ST_EVENT = 1 << 2,         /* ME eventMode */
    ST_CONT = 1 << 3,          /* ME continuousTimeMode */
    ST_STEP_COMPLETE = 1 << 4, /* CS stepComplete */
    ST_STEP_FAILED = 1 << 5,   /* CS stepFailed (after fmi2DoStep returned fmi2Discard) */
    ST_TERMINATED = 1 << 6,
    ST_ERROR = 1 << 7
};
#define ST_ANY                                                                              \
    (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP_COMPLETE | ST_STEP_FAILED |   \
     ST_TERMINATED | ST_ERROR)
#define ST_GETTERS                                                                          \
    (ST_INIT | ST_EVENT | ST_CONT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED |     \
     ST_ERROR)

static const char *state_name(int s)
{
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initializationMode";
    case ST_EVENT: return "eventMode";
    case ST_CONT: return "continuousTimeMode";
    case ST_STEP_COMPLETE: return "stepComplete";
    case ST_STEP_FAILED: return "stepFailed";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    default: return "invalid";
    }
}

/* ------------------------------------------------------------------------------------ */
/* log categories                                                                        */

enum {
    LOG_EVENTS,
    LOG_WARNING,
    LOG_DISCARD,
    LOG_ERROR,
    LOG_FATAL,
    LOG_FMI_CALL,
    LOG_INTEGRATOR,
    LOG_ALL,
    LOG_N_CATEGORIES
};
static const char *const log_category_names[LOG_N_CATEGORIES] = {
    "logEvents",  "logStatusWarning", "logStatusDiscard", "logStatusError",
    "logStatusFatal", "logFmiCall",    "logIntegrator",    "logAll"};
#define LOG_MASK_ALL ((1u << LOG_N_CATEGORIES) - 1u)
/* enabled when loggingOn is false at instantiation */
#define LOG_MASK_DEFAULT                                                                    \
    ((1u << LOG_WARNING) | (1u << LOG_DISCARD) | (1u << LOG_ERROR) | (1u << LOG_FATAL))

/* ------------------------------------------------------------------------------------ */
/* instance data                                                                          */

#define INSTANCE_MAGIC 0x32495350u /* "PSI2": instance header, version 2 (with identity) */
#define SNAPSHOT_MAGIC 0x32535350u /* "PSS2" */
#define DEFAULT_TOLERANCE (MODEL_DEFAULT_TOLERANCE)
#define MIN_TOLERANCE DOPRI5_MIN_TOL /* smaller requests are raised to this (warning) */
#define MAX_TOLERANCE DOPRI5_MAX_TOL /* larger requests are refused */
#define NU MODEL_N_INPUTS
#define FIRST_INPUT (NP - NU) /* inputs are the last NU parameters */

/* Everything that determines future results; copied verbatim into FMU states. */
typedef struct {
    int mstate;
    int tolerance_defined;
    int stop_time_defined;
    int terminate_requested;
    int last_step_status; /* fmi2Status of the last fmi2DoStep */
    double time;
    double start_time;
    double stop_time;
    double tolerance; /* as requested in fmi2SetupExperiment (if defined) */
    double rtol;      /* effective relative (= absolute) tolerance */
    double x[MODEL_STATES_ALLOC];
    double p[MODEL_PARAMS_ALLOC];
    int x_set[MODEL_STATES_ALLOC]; /* start value set explicitly (not recomputed from p) */
    dopri5_ctx ode;
} core_t;

/* First member of instances and FMU states: which model (and which layout) they belong to.
 * The same layout in every pysweep FMU, so it can be read from another FMU's object. */
typedef struct {
    uint32_t magic;
    uint32_t n_states;
    uint32_t n_params;
    uint32_t type; /* fmi2Type */
    uint64_t guid_hash;
    uint64_t core_size;
} identity_t;

typedef struct {
    identity_t id;
    char *name;
    fmi2CallbackFunctions cb;
    int logging_on;
    unsigned log_mask;
    core_t s;
    /* cache of f(time, x, p), invalidated whenever time, x or p change */
    int dx_valid;
    double dx[MODEL_STATES_ALLOC];
} instance_t;

typedef struct {
    identity_t id;
    core_t s;
} snapshot_t;

/* FNV-1a (64 bit) */
static uint64_t fnv1a64(const char *text)
{
    uint64_t h = 14695981039346656037u;
    for (; *text; text++) {
        h ^= (unsigned char)*text;
        h *= 1099511628211u;
    }
    return h;
}

/* computed once by the generator (model_config.h); checked against MODEL_GUID at instantiation */
#ifndef MODEL_GUID_HASH
#define MODEL_GUID_HASH fnv1a64(MODEL_GUID)
#endif

static identity_t model_identity(uint32_t magic, fmi2Type type)
{
    identity_t id;
    memset(&id, 0, sizeof(id));
    id.magic = magic;
    id.n_states = (uint32_t)NX;
    id.n_params = (uint32_t)NP;
    id.type = (uint32_t)type;
    id.guid_hash = MODEL_GUID_HASH;
    id.core_size = (uint64_t)sizeof(core_t);
    return id;
}

/* 1 if id is an object of this model with the given magic (the magic is compared first, so
 * nothing else is read from an object that is not a pysweep instance or state of this version) */
static int identity_ok(const identity_t *id, uint32_t magic)
{
    return id->magic == magic && id->n_states == (uint32_t)NX && id->n_params == (uint32_t)NP &&
           id->core_size == (uint64_t)sizeof(core_t) && id->guid_hash == MODEL_GUID_HASH;
}

/* ------------------------------------------------------------------------------------ */
/* logging                                                                               */

static int log_enabled(const instance_t *inst, fmi2Status status, int cat)
{
    if (!inst->cb.logger) return 0;
    if (!(inst->log_mask & ((1u << cat) | (1u << LOG_ALL)))) return 0;
    return inst->logging_on || status != fmi2OK;
}

static void vlog_msg(instance_t *inst, fmi2Status status, int cat, const char *fn,
                     const char *fmt, va_list ap)
{
    char buf[1024], esc[2 * sizeof(buf)];
    size_t i, j = 0;
    int n = 0;

    if (!log_enabled(inst, status, cat)) return;
    if (fn) n = snprintf(buf, sizeof(buf), "%s: ", fn);
    if (n < 0) n = 0;
    if ((size_t)n < sizeof(buf)) vsnprintf(buf + n, sizeof(buf) - (size_t)n, fmt, ap);
    /* the logger may treat the message as a printf format: escape '%' */
    for (i = 0; buf[i] != '\0' && j + 2 < sizeof(esc); i++) {
        if (buf[i] == '%') esc[j++] = '%';
        esc[j++] = buf[i];
    }
    esc[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name ? inst->name : "?", status,
                    log_category_names[cat], esc);
}

#if defined(__GNUC__)
#define PRINTF_LIKE(a, b) __attribute__((format(printf, a, b)))
#else
#define PRINTF_LIKE(a, b)
#endif

static void log_msg(instance_t *inst, fmi2Status status, int cat, const char *fn,
                    const char *fmt, ...) PRINTF_LIKE(5, 6);
static void log_msg(instance_t *inst, fmi2Status status, int cat, const char *fn,
                    const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, status, cat, fn, fmt, ap);
    va_end(ap);
}

/* Log an error, enter the error state, return fmi2Error. */
static fmi2Status fail(instance_t *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
static fmi2Status fail(instance_t *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, fmi2Error, LOG_ERROR, fn, fmt, ap);
    va_end(ap);
    inst->s.mstate = ST_ERROR;
    return fmi2Error;
}

/* Log a discard (no change of state), return fmi2Discard. */
static fmi2Status discard(instance_t *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
static fmi2Status discard(instance_t *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, fmi2Discard, LOG_DISCARD, fn, fmt, ap);
    va_end(ap);
    return fmi2Discard;
}

/* Log an error and return fmi2Error without changing anything (a refused request). */
static fmi2Status refuse(instance_t *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
static fmi2Status refuse(instance_t *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, fmi2Error, LOG_ERROR, fn, fmt, ap);
    va_end(ap);
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------ */
/* common checks                                                                          */

static instance_t *as_instance(fmi2Component c)
{
    instance_t *inst = (instance_t *)c;
    return (inst && identity_ok(&inst->id, INSTANCE_MAGIC)) ? inst : NULL;
}

/* 1 if the call is not allowed (logged, error state entered) */
static int bad_state(instance_t *inst, const char *fn, int mask)
{
    if (inst->s.mstate & mask) return 0;
    fail(inst, fn, "illegal call in state %s", state_name(inst->s.mstate));
    return 1;
}

static int bad_type(instance_t *inst, const char *fn, fmi2Type required)
{
    if (inst->id.type == (uint32_t)required) return 0;
    fail(inst, fn, "only available for %s instances",
         required == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
    return 1;
}

static int null_arg(instance_t *inst, const char *fn, const char *arg, const void *ptr)
{
    if (ptr) return 0;
    fail(inst, fn, "argument %s is NULL", arg);
    return 1;
}

#define INST_TYPE(inst) ((fmi2Type)(inst)->id.type)
#define TYPE_NAME(t) ((t) == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation")

/* NULL if every value of s is finite and every setting admissible, i.e. s is a state this FMU
 * can continue from; else what is wrong (written to buf). */
static const char *core_problem(const core_t *s, fmi2Type type, char *buf, size_t n)
{
    const int me = ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR;
    const int cs = ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED |
                   ST_TERMINATED | ST_ERROR;
    const char *field;
    int i;
    if (!(s->mstate & (type == fmi2ModelExchange ? me : cs)) || (s->mstate & (s->mstate - 1)))
        return "invalid machine state";
    if (s->last_step_status < (int)fmi2OK || s->last_step_status > (int)fmi2Pending)
        return "invalid last step status";
    if ((s->tolerance_defined | s->stop_time_defined | s->terminate_requested) & ~1)
        return "invalid flags";
    if (!isfinite(s->time) || !isfinite(s->start_time)) return "non-finite time";
    if (s->stop_time_defined && !(s->stop_time >= s->start_time)) return "invalid stop time";
    if (s->tolerance_defined && !(s->tolerance > 0.0 && s->tolerance <= MAX_TOLERANCE))
        return "tolerance outside (0, 0.1]";
    if (!(s->rtol >= MIN_TOLERANCE && s->rtol <= MAX_TOLERANCE))
        return "tolerance outside [1e-14, 0.1]";
    if (s->ode.rtol != s->rtol || s->ode.atol != s->rtol)
        return "integrator tolerances differ from the FMU tolerance";
    for (i = 0; i < NX; i++) {
        if (!isfinite(s->x[i])) {
            snprintf(buf, n, "state %s is not finite", model_variable_name(i));
            return buf;
        }
        if (s->x_set[i] & ~1) return "invalid start-value flags";
    }
    for (i = 0; i < NP; i++) {
        if (!isfinite(s->p[i])) {
            snprintf(buf, n, "parameter %s is not finite", model_variable_name(2 * NX + i));
            return buf;
        }
    }
    if (s->ode.hmax != 0.0) return "integrator step limit set (this FMU never sets one)";
    field = dopri5_check(&s->ode);
    if (field) {
        snprintf(buf, n, "integrator field %s is out of range", field);
        return buf;
    }
    return NULL;
}

/* name of the first non-finite entry of x (states) and p (parameters), or NULL */
static const char *first_non_finite(const double *x, const double *p)
{
    int i;
    for (i = 0; i < NX; i++)
        if (!isfinite(x[i])) return model_variable_name(i);
    for (i = 0; i < NP; i++)
        if (!isfinite(p[i])) return model_variable_name(2 * NX + i);
    return NULL;
}

#define BEGIN_(fn, mask, type_check)                                                        \
    instance_t *inst = as_instance(c);                                                      \
    if (!inst) return fmi2Error;                                                            \
    if (log_enabled(inst, fmi2OK, LOG_FMI_CALL))                                            \
        log_msg(inst, fmi2OK, LOG_FMI_CALL, fn, "called in state %s",                       \
                state_name(inst->s.mstate));                                                \
    if (type_check) return fmi2Error;                                                       \
    if (bad_state(inst, fn, mask)) return fmi2Error
#define BEGIN(fn, mask) BEGIN_(fn, mask, 0)
#define BEGIN_ME(fn, mask) BEGIN_(fn, mask, bad_type(inst, fn, fmi2ModelExchange))
#define BEGIN_CS(fn, mask) BEGIN_(fn, mask, bad_type(inst, fn, fmi2CoSimulation))

/* value references */
enum { VR_STATE, VR_DERIVATIVE, VR_PARAMETER, VR_OUTPUT, VR_INVALID };

static int vr_kind(fmi2ValueReference vr, int *index)
{
    const int64_t v = (int64_t)vr; /* signed: no always-false comparisons if NX == 0 */
    if (v < NX) {
        *index = (int)v;
        return VR_STATE;
    }
    if (v < 2 * NX) {
        *index = (int)(v - NX);
        return VR_DERIVATIVE;
    }
    if (v < 2 * NX + NP) {
        *index = (int)(v - 2 * NX);
        return VR_PARAMETER;
    }
    if (v < 2 * NX + NP + MODEL_N_OUTPUTS) {
        *index = (int)(v - 2 * NX - NP);
        return VR_OUTPUT;
    }
    *index = -1;
    return VR_INVALID;
}

static int update_derivatives(instance_t *inst)
{
    if (inst->dx_valid) return 0;
    if (model_derivatives(inst->s.time, inst->s.x, inst->s.p, inst->dx) != 0) return 1;
    inst->dx_valid = 1;
    return 0;
}

/* time, x or p changed: drop cached derivatives and restart the integrator */
static void continuous_state_changed(instance_t *inst)
{
    inst->dx_valid = 0;
    dopri5_restart(&inst->s.ode);
}

static void set_tolerance(core_t *s, double rtol)
{
    s->rtol = rtol;
    s->ode.rtol = rtol;
    s->ode.atol = rtol;
}

/* defaults of a freshly instantiated (or reset) FMU */
static void reset_core(core_t *s)
{
    double rtol = DEFAULT_TOLERANCE;
    int i;
    memset(s, 0, sizeof(*s));
    s->mstate = ST_INSTANTIATED;
    s->last_step_status = fmi2OK;
    model_default_parameters(s->p);
    model_update_calculated(s->p);
    model_default_start(s->p, s->x);
    for (i = 0; i < NX; i++) s->x_set[i] = 0;
    dopri5_init(&s->ode, rtol, rtol);
    set_tolerance(s, rtol);
}

/* ------------------------------------------------------------------------------------ */
/* common functions                                                                       */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    const char *fn = "fmi2SetDebugLogging";
    fmi2Status status = fmi2OK;
    unsigned listed = 0;
    size_t i;
    int j;
    BEGIN(fn, ST_ANY);

    if (nCategories > 0 && null_arg(inst, fn, "categories[]", categories)) return fmi2Error;
    for (i = 0; i < nCategories; i++) {
        int found = 0;
        for (j = 0; j < LOG_N_CATEGORIES && categories[i]; j++) {
            if (strcmp(categories[i], log_category_names[j]) == 0) {
                listed |= 1u << j;
                found = 1;
                break;
            }
        }
        if (!found) {
            log_msg(inst, fmi2Warning, LOG_WARNING, fn, "unknown log category '%s' ignored",
                    categories[i] ? categories[i] : "(null)");
            status = fmi2Warning;
        }
    }
    if (nCategories == 0) {
        inst->logging_on = loggingOn ? 1 : 0;
        inst->log_mask = loggingOn ? LOG_MASK_ALL : 0u;
    } else if (loggingOn) {
        inst->logging_on = 1;
        inst->log_mask = listed;
    } else {
        inst->log_mask &= ~listed;
    }
    return status;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    instance_t *inst;
    const char *name = instanceName ? instanceName : "?";
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;

    if (!functions) return NULL;
#define INSTANTIATE_ERROR(...)                                                              \
    do {                                                                                    \
        if (functions->logger)                                                              \
            functions->logger(functions->componentEnvironment, name, fmi2Error,             \
                              "logStatusError", __VA_ARGS__);                               \
        return NULL;                                                                        \
    } while (0)

    if (!functions->allocateMemory || !functions->freeMemory)
        INSTANTIATE_ERROR("fmi2Instantiate: allocateMemory and freeMemory callbacks are required");
    if (!instanceName) INSTANTIATE_ERROR("fmi2Instantiate: instanceName is NULL");
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation)
        INSTANTIATE_ERROR("fmi2Instantiate: invalid fmuType %d", (int)fmuType);
    if (MODEL_GUID_HASH != fnv1a64(MODEL_GUID))
        INSTANTIATE_ERROR("fmi2Instantiate: MODEL_GUID_HASH in model_config.h does not match "
                          "MODEL_GUID (regenerate the sources)");
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0)
        INSTANTIATE_ERROR("fmi2Instantiate: wrong GUID %s, expected %s",
                          fmuGUID ? fmuGUID : "(null)", MODEL_GUID);

    inst = (instance_t *)functions->allocateMemory(1, sizeof(instance_t));
    if (!inst) INSTANTIATE_ERROR("fmi2Instantiate: out of memory");
    memset(inst, 0, sizeof(*inst));
    len = strlen(instanceName);
    inst->name = (char *)functions->allocateMemory(len + 1, 1);
    if (!inst->name) {
        functions->freeMemory(inst);
        INSTANTIATE_ERROR("fmi2Instantiate: out of memory");
    }
#undef INSTANTIATE_ERROR
    memcpy(inst->name, instanceName, len + 1);
    inst->cb = *functions;
    inst->logging_on = loggingOn ? 1 : 0;
    inst->log_mask = loggingOn ? LOG_MASK_ALL : LOG_MASK_DEFAULT;
    reset_core(&inst->s);
    inst->dx_valid = 0;
    {
        const char *bad = first_non_finite(inst->s.x, inst->s.p);
        if (bad || !(inst->s.rtol >= MIN_TOLERANCE && inst->s.rtol <= MAX_TOLERANCE)) {
            if (functions->logger)
                functions->logger(functions->componentEnvironment, name, fmi2Error,
                                  "logStatusError",
                                  "fmi2Instantiate: the declared default of %s is not finite",
                                  bad ? bad : "the tolerance");
            functions->freeMemory(inst->name);
            functions->freeMemory(inst);
            return NULL;
        }
    }
    inst->id = model_identity(INSTANCE_MAGIC, fmuType);
    log_msg(inst, fmi2OK, LOG_FMI_CALL, "fmi2Instantiate", "%s instance of %s created",
            fmuType == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation", MODEL_GUID);
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    instance_t *inst = as_instance(c);
    fmi2CallbackFreeMemory free_memory;
    if (!inst) return;
    log_msg(inst, fmi2OK, LOG_FMI_CALL, "fmi2FreeInstance", "freeing instance");
    free_memory = inst->cb.freeMemory;
    inst->id.magic = 0;
    free_memory(inst->name);
    free_memory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    const char *fn = "fmi2SetupExperiment";
    fmi2Status status = fmi2OK;
    double rtol = DEFAULT_TOLERANCE;
    BEGIN(fn, ST_INSTANTIATED);

    if (!isfinite(startTime)) return refuse(inst, fn, "startTime %g is not finite", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return refuse(inst, fn, "stopTime %.17g is not >= startTime %.17g", stopTime, startTime);
    if (toleranceDefined) {
        if (!(tolerance > 0.0 && tolerance <= MAX_TOLERANCE))
            return refuse(inst, fn,
                          "tolerance %g is outside (0, %g]: pass a relative tolerance such as "
                          "%g (the DefaultExperiment tolerance)",
                          tolerance, MAX_TOLERANCE, DEFAULT_TOLERANCE);
        rtol = tolerance;
        if (rtol < MIN_TOLERANCE) {
            log_msg(inst, fmi2Warning, LOG_WARNING, fn,
                    "tolerance %g is too small, using %g", tolerance, MIN_TOLERANCE);
            rtol = MIN_TOLERANCE;
            status = fmi2Warning;
        }
    }
    inst->s.tolerance_defined = toleranceDefined ? 1 : 0;
    inst->s.tolerance = toleranceDefined ? tolerance : 0.0;
    set_tolerance(&inst->s, rtol);
    inst->s.start_time = startTime;
    inst->s.time = startTime;
    inst->s.stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->s.stop_time = stopTimeDefined ? stopTime : 0.0;
    continuous_state_changed(inst);
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    const char *fn = "fmi2EnterInitializationMode";
    BEGIN(fn, ST_INSTANTIATED);
    inst->s.time = inst->s.start_time;
    inst->s.mstate = ST_INIT;
    continuous_state_changed(inst);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    const char *fn = "fmi2ExitInitializationMode";
    int i;
    BEGIN(fn, ST_INIT);
    continuous_state_changed(inst);
    if (update_derivatives(inst) != 0)
        return fail(inst, fn, "the model derivatives could not be evaluated at t = %.17g",
                    inst->s.time);
    for (i = 0; i < NX; i++)
        if (!isfinite(inst->dx[i]))
            return fail(inst, fn, "derivative %s is not finite at t = %.17g",
                        model_variable_name(NX + i), inst->s.time);
    inst->s.terminate_requested = 0;
    inst->s.last_step_status = fmi2OK;
    inst->s.mstate = INST_TYPE(inst) == fmi2ModelExchange ? ST_EVENT : ST_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    const char *fn = "fmi2Terminate";
    BEGIN(fn, ST_EVENT | ST_CONT | ST_STEP_COMPLETE | ST_STEP_FAILED);
    if (INST_TYPE(inst) == fmi2CoSimulation)
        log_msg(inst, fmi2OK, LOG_INTEGRATOR, fn,
                "t = %.17g, rhs evaluations %ld, accepted steps %ld, rejected steps %ld",
                inst->s.time, inst->s.ode.n_rhs, inst->s.ode.n_accept, inst->s.ode.n_reject);
    inst->s.mstate = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    const char *fn = "fmi2Reset";
    BEGIN(fn, ST_ANY);
    reset_core(&inst->s);
    inst->dx_valid = 0;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------ */
/* getters and setters                                                                    */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    const char *fn = "fmi2GetReal";
    double y[MODEL_OUTPUTS_ALLOC];
    size_t k;
    int idx, need_dx = 0, need_y = 0;
    BEGIN(fn, ST_GETTERS);
    if (nvr == 0) return fmi2OK;
    if (null_arg(inst, fn, "vr[]", vr) || null_arg(inst, fn, "value[]", value))
        return fmi2Error;
    for (k = 0; k < nvr; k++) {
        int kind = vr_kind(vr[k], &idx);
        if (kind == VR_INVALID) return fail(inst, fn, "invalid value reference %u", vr[k]);
        if (kind == VR_DERIVATIVE || kind == VR_OUTPUT) need_dx = 1;
        if (kind == VR_OUTPUT) need_y = 1;
    }
    if (need_dx && update_derivatives(inst) != 0) {
        for (k = 0; k < nvr; k++) {
            switch (vr_kind(vr[k], &idx)) {
            case VR_STATE: value[k] = inst->s.x[idx]; break;
            case VR_PARAMETER: value[k] = inst->s.p[idx]; break;
            default: value[k] = NAN; break;
            }
        }
        return discard(inst, fn, "the model derivatives could not be evaluated at t = %.17g",
                       inst->s.time);
    }
    if (need_y && model_outputs(inst->s.time, inst->s.x, inst->s.p, inst->dx, y) != 0)
        return discard(inst, fn, "the model outputs could not be evaluated at t = %.17g",
                       inst->s.time);
    for (k = 0; k < nvr; k++) {
        switch (vr_kind(vr[k], &idx)) {
        case VR_STATE: value[k] = inst->s.x[idx]; break;
        case VR_DERIVATIVE: value[k] = inst->dx[idx]; break;
        case VR_OUTPUT: value[k] = y[idx]; break;
        case VR_PARAMETER: value[k] = inst->s.p[idx]; break;
        default: value[k] = NAN; break; /* not reached: validated above */
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    const char *fn = "fmi2SetReal";
    const int before_init_end = ST_INSTANTIATED | ST_INIT;
    const int tunable = ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_STEP_COMPLETE;
    double x_new[MODEL_STATES_ALLOC], p_new[MODEL_PARAMS_ALLOC];
    int x_set_new[MODEL_STATES_ALLOC];
    const char *bad;
    size_t k;
    int idx, any_state = 0, any_param = 0, any_input = 0, i;
    BEGIN(fn, ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP_COMPLETE);
    if (nvr == 0) return fmi2OK;
    if (null_arg(inst, fn, "vr[]", vr) || null_arg(inst, fn, "value[]", value))
        return fmi2Error;

    /* validate everything first, so that a failing call changes nothing */
    for (k = 0; k < nvr; k++) {
        if (vr_kind(vr[k], &idx) != VR_INVALID && !isfinite(value[k]))
            return refuse(inst, fn, "%s (value reference %u) = %g refused: values must be finite",
                          model_variable_name((int)vr[k]), vr[k], value[k]);
        switch (vr_kind(vr[k], &idx)) {
        case VR_INVALID: return fail(inst, fn, "invalid value reference %u", vr[k]);
        case VR_OUTPUT:
            return fail(inst, fn, "%s (value reference %u) is an output and cannot be set",
                        model_variable_name((int)vr[k]), vr[k]);
        case VR_DERIVATIVE:
            return fail(inst, fn, "%s (value reference %u) is a derivative and cannot be set",
                        model_variable_name((int)vr[k]), vr[k]);
        case VR_STATE:
            if (!(inst->s.mstate & before_init_end))
                return fail(inst, fn,
                            "state %s (value reference %u) can only be set before "
                            "fmi2ExitInitializationMode, not in state %s",
                            model_variable_name((int)vr[k]), vr[k],
                            state_name(inst->s.mstate));
            break;
        default:
            if (!model_parameter_is_settable(idx))
                return fail(inst, fn,
                            "%s (value reference %u) is a calculated parameter and cannot be "
                            "set",
                            model_variable_name((int)vr[k]), vr[k]);
            if (!(inst->s.mstate & tunable) && !model_parameter_is_input(idx))
                return fail(inst, fn,
                            "parameter %s (value reference %u) cannot be set in state %s",
                            model_variable_name((int)vr[k]), vr[k],
                            state_name(inst->s.mstate));
            break;
        }
    }
    /* apply to copies: calculated parameters and start values derived from the new values
     * must be finite too, else nothing changes */
    memcpy(x_new, inst->s.x, sizeof(x_new));
    memcpy(p_new, inst->s.p, sizeof(p_new));
    memcpy(x_set_new, inst->s.x_set, sizeof(x_set_new));
    for (k = 0; k < nvr; k++) {
        switch (vr_kind(vr[k], &idx)) {
        case VR_STATE:
            x_new[idx] = value[k];
            x_set_new[idx] = 1;
            any_state = 1;
            break;
        case VR_PARAMETER:
            if (model_parameter_is_input(idx)) {
                /* an input: a master may set it every step; only a new value invalidates
                 * the derivatives (the step size is kept: the input is a forcing, not a jump
                 * of the state) */
                if (inst->s.p[idx] != value[k]) any_input = 1;
                p_new[idx] = value[k];
                break;
            }
            p_new[idx] = value[k];
            any_param = 1;
            break;
        default: break; /* not reached: validated above */
        }
    }
    if (any_param) {
        model_update_calculated(p_new);
        if (inst->s.mstate & before_init_end) {
            /* start values that were not set explicitly may depend on parameters */
            double x0[MODEL_STATES_ALLOC];
            model_default_start(p_new, x0);
            for (i = 0; i < NX; i++)
                if (!x_set_new[i]) x_new[i] = x0[i];
        }
        bad = first_non_finite(x_new, p_new);
        if (bad)
            return refuse(inst, fn,
                          "refused: with these values %s (calculated from them) is not finite",
                          bad);
    }
    memcpy(inst->s.x, x_new, sizeof(x_new));
    memcpy(inst->s.p, p_new, sizeof(p_new));
    memcpy(inst->s.x_set, x_set_new, sizeof(x_set_new));
    if (any_state || any_param) continuous_state_changed(inst);
    else if (any_input) {
        inst->dx_valid = 0;
        dopri5_invalidate_cache(&inst->s.ode);
    }
    return fmi2OK;
}

/* the model has no Integer, Boolean or String variables */
static fmi2Status no_variables(instance_t *inst, const char *fn, const char *type,
                               const fmi2ValueReference vr[], size_t nvr, const void *value)
{
    if (nvr == 0) return fmi2OK;
    if (null_arg(inst, fn, "vr[]", vr) || null_arg(inst, fn, "value[]", value))
        return fmi2Error;
    return fail(inst, fn, "invalid value reference %u: the model has no %s variables", vr[0],
                type);
}

#define SET_NON_REAL_STATES (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_STEP_COMPLETE)

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    BEGIN("fmi2GetInteger", ST_GETTERS);
    return no_variables(inst, "fmi2GetInteger", "Integer", vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    BEGIN("fmi2GetBoolean", ST_GETTERS);
    return no_variables(inst, "fmi2GetBoolean", "Boolean", vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    BEGIN("fmi2GetString", ST_GETTERS);
    return no_variables(inst, "fmi2GetString", "String", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    BEGIN("fmi2SetInteger", SET_NON_REAL_STATES);
    return no_variables(inst, "fmi2SetInteger", "Integer", vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    BEGIN("fmi2SetBoolean", SET_NON_REAL_STATES);
    return no_variables(inst, "fmi2SetBoolean", "Boolean", vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    BEGIN("fmi2SetString", SET_NON_REAL_STATES);
    return no_variables(inst, "fmi2SetString", "String", vr, nvr, (const void *)value);
}

/* ------------------------------------------------------------------------------------ */
/* FMU state                                                                              */

static snapshot_t *as_snapshot(fmi2FMUstate state)
{
    snapshot_t *snap = (snapshot_t *)state;
    return (snap && identity_ok(&snap->id, SNAPSHOT_MAGIC)) ? snap : NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    const char *fn = "fmi2GetFMUstate";
    snapshot_t *snap;
    BEGIN(fn, ST_ANY);
    if (null_arg(inst, fn, "FMUstate", FMUstate)) return fmi2Error;
    if (*FMUstate) {
        snap = as_snapshot(*FMUstate);
        if (!snap)
            return refuse(inst, fn, "*FMUstate is not an FMU state of this FMU (%s)", MODEL_GUID);
    } else {
        snap = (snapshot_t *)inst->cb.allocateMemory(1, sizeof(snapshot_t));
        if (!snap) return fail(inst, fn, "out of memory");
    }
    snap->id = model_identity(SNAPSHOT_MAGIC, INST_TYPE(inst));
    memcpy(&snap->s, &inst->s, sizeof(core_t));
    *FMUstate = (fmi2FMUstate)snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    const char *fn = "fmi2SetFMUstate";
    snapshot_t *snap;
    char why[256];
    const char *problem;
    BEGIN(fn, ST_ANY);
    snap = as_snapshot(FMUstate);
    if (!snap)
        return refuse(inst, fn, "FMUstate is NULL or not an FMU state of this FMU (%s)",
                      MODEL_GUID);
    if (snap->id.type != inst->id.type)
        return refuse(inst, fn, "FMUstate belongs to a %s instance, this is a %s instance",
                      TYPE_NAME(snap->id.type), TYPE_NAME(inst->id.type));
    problem = core_problem(&snap->s, INST_TYPE(inst), why, sizeof(why));
    if (problem) return refuse(inst, fn, "FMUstate refused: %s", problem);
    memcpy(&inst->s, &snap->s, sizeof(core_t));
    inst->dx_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    const char *fn = "fmi2FreeFMUstate";
    snapshot_t *snap;
    BEGIN(fn, ST_ANY);
    if (null_arg(inst, fn, "FMUstate", FMUstate)) return fmi2Error;
    if (!*FMUstate) return fmi2OK;
    snap = as_snapshot(*FMUstate);
    if (!snap)
        return refuse(inst, fn, "*FMUstate is not an FMU state of this FMU (%s)", MODEL_GUID);
    snap->id.magic = 0;
    inst->cb.freeMemory(snap);
    *FMUstate = NULL;
    return fmi2OK;
}

/* Serialized format, version 1 (native byte order, IEEE doubles):
 *   char[8] "PYSWFMU2", u32 version, u32 0x01020304 (byte-order tag), u32 total size,
 *   u32 GUID length + GUID bytes, u32 N, u32 P, u32 fmuType,
 *   i32 machine state, tolerance_defined, stop_time_defined, terminate_requested,
 *       last_step_status,
 *   f64 time, start_time, stop_time, tolerance, rtol, f64 x[N], u8 x_set[N], f64 p[P],
 *   integrator: f64 rtol, atol, hmax, i64 max_steps, f64 h, log_errold, i32 k1_valid,
 *       f64 t_k1, f64 k1[N], i64 n_rhs, n_accept, n_reject,
 *   u32 FNV-1a checksum of all preceding bytes. */
#define SER_MAGIC "PYSWFMU2"
#define SER_VERSION 1u
#define SER_BYTE_ORDER 0x01020304u

typedef struct {
    unsigned char *buf; /* NULL: only count */
    size_t pos;
} writer_t;

static void w_bytes(writer_t *w, const void *data, size_t n)
{
    if (w->buf) memcpy(w->buf + w->pos, data, n);
    w->pos += n;
}
static void w_u32(writer_t *w, uint32_t v) { w_bytes(w, &v, sizeof(v)); }
static void w_i32(writer_t *w, int v)
{
    int32_t x = (int32_t)v;
    w_bytes(w, &x, sizeof(x));
}
static void w_i64(writer_t *w, long v)
{
    int64_t x = (int64_t)v;
    w_bytes(w, &x, sizeof(x));
}
static void w_f64(writer_t *w, double v) { w_bytes(w, &v, sizeof(v)); }

typedef struct {
    const unsigned char *buf;
    size_t pos, size;
    int overrun;
} reader_t;

static void r_bytes(reader_t *r, void *data, size_t n)
{
    if (r->overrun || r->size - r->pos < n) {
        r->overrun = 1;
        memset(data, 0, n);
        return;
    }
    memcpy(data, r->buf + r->pos, n);
    r->pos += n;
}
static uint32_t r_u32(reader_t *r)
{
    uint32_t v;
    r_bytes(r, &v, sizeof(v));
    return v;
}
static int r_i32(reader_t *r)
{
    int32_t v;
    r_bytes(r, &v, sizeof(v));
    return (int)v;
}
static long r_i64(reader_t *r)
{
    int64_t v;
    r_bytes(r, &v, sizeof(v));
    return (long)v;
}
static double r_f64(reader_t *r)
{
    double v;
    r_bytes(r, &v, sizeof(v));
    return v;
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

/* write (or, with w->buf == NULL, measure) a snapshot; total = full size for the header */
static void write_snapshot(writer_t *w, const snapshot_t *snap, uint32_t total)
{
    const core_t *s = &snap->s;
    const size_t guid_len = strlen(MODEL_GUID);
    int i;
    w_bytes(w, SER_MAGIC, 8);
    w_u32(w, SER_VERSION);
    w_u32(w, SER_BYTE_ORDER);
    w_u32(w, total);
    w_u32(w, (uint32_t)guid_len);
    w_bytes(w, MODEL_GUID, guid_len);
    w_u32(w, (uint32_t)NX);
    w_u32(w, (uint32_t)NP);
    w_u32(w, snap->id.type);
    w_i32(w, s->mstate);
    w_i32(w, s->tolerance_defined);
    w_i32(w, s->stop_time_defined);
    w_i32(w, s->terminate_requested);
    w_i32(w, s->last_step_status);
    w_f64(w, s->time);
    w_f64(w, s->start_time);
    w_f64(w, s->stop_time);
    w_f64(w, s->tolerance);
    w_f64(w, s->rtol);
    for (i = 0; i < NX; i++) w_f64(w, s->x[i]);
    for (i = 0; i < NX; i++) {
        unsigned char b = (unsigned char)(s->x_set[i] ? 1 : 0);
        w_bytes(w, &b, 1);
    }
    for (i = 0; i < NP; i++) w_f64(w, s->p[i]);
    w_f64(w, s->ode.rtol);
    w_f64(w, s->ode.atol);
    w_f64(w, s->ode.hmax);
    w_i64(w, s->ode.max_steps);
    w_f64(w, s->ode.h);
    w_f64(w, s->ode.log_errold);
    w_i32(w, s->ode.k1_valid);
    w_f64(w, s->ode.t_k1);
    for (i = 0; i < NX; i++) w_f64(w, s->ode.k1[i]);
    w_i64(w, s->ode.n_rhs);
    w_i64(w, s->ode.n_accept);
    w_i64(w, s->ode.n_reject);
    w_u32(w, w->buf ? fnv1a(w->buf, w->pos) : 0u);
}

static size_t serialized_size(const snapshot_t *snap)
{
    writer_t w = {NULL, 0};
    write_snapshot(&w, snap, 0);
    return w.pos;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    const char *fn = "fmi2SerializedFMUstateSize";
    snapshot_t *snap;
    BEGIN(fn, ST_ANY);
    if (null_arg(inst, fn, "size", size)) return fmi2Error;
    snap = as_snapshot(FMUstate);
    if (!snap)
        return refuse(inst, fn, "FMUstate is NULL or not an FMU state of this FMU (%s)",
                      MODEL_GUID);
    *size = serialized_size(snap);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    const char *fn = "fmi2SerializeFMUstate";
    snapshot_t *snap;
    size_t need;
    writer_t w;
    BEGIN(fn, ST_ANY);
    snap = as_snapshot(FMUstate);
    if (!snap)
        return refuse(inst, fn, "FMUstate is NULL or not an FMU state of this FMU (%s)",
                      MODEL_GUID);
    if (null_arg(inst, fn, "serializedState", serializedState)) return fmi2Error;
    need = serialized_size(snap);
    if (size < need)
        return refuse(inst, fn, "buffer of %lu bytes is too small, %lu bytes needed",
                    (unsigned long)size, (unsigned long)need);
    w.buf = (unsigned char *)serializedState;
    w.pos = 0;
    write_snapshot(&w, snap, (uint32_t)need);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    const char *fn = "fmi2DeSerializeFMUstate";
    const size_t guid_len = strlen(MODEL_GUID);
    snapshot_t tmp, *snap;
    core_t *s = &tmp.s;
    reader_t r;
    char magic[8];
    uint32_t version, order, total, glen, n, np, type, checksum;
    int i;
    BEGIN(fn, ST_ANY);
    if (null_arg(inst, fn, "FMUstate", FMUstate)) return fmi2Error;
    if (size > 0 && null_arg(inst, fn, "serializedState", serializedState)) return fmi2Error;
    if (*FMUstate && !as_snapshot(*FMUstate))
        return refuse(inst, fn, "*FMUstate is not an FMU state of this FMU (%s)", MODEL_GUID);

    r.buf = (const unsigned char *)serializedState;
    r.pos = 0;
    r.size = size;
    r.overrun = 0;
    r_bytes(&r, magic, 8);
    if (r.overrun || memcmp(magic, SER_MAGIC, 8) != 0)
        return refuse(inst, fn, "not a serialized FMU state of a pysweep FMI 2.0 FMU (bad magic)");
    version = r_u32(&r);
    order = r_u32(&r);
    total = r_u32(&r);
    if (r.overrun) return refuse(inst, fn, "serialized FMU state truncated (%lu bytes)",
                               (unsigned long)size);
    if (order != SER_BYTE_ORDER)
        return refuse(inst, fn, "serialized FMU state has a different byte order");
    if (version != SER_VERSION)
        return refuse(inst, fn, "serialized FMU state has format version %u, expected %u",
                    (unsigned)version, (unsigned)SER_VERSION);
    if (total > size || total < r.pos + 4)
        return refuse(inst, fn, "serialized FMU state truncated: %lu bytes given, %lu expected",
                    (unsigned long)size, (unsigned long)total);
    r.size = total;
    memcpy(&checksum, r.buf + total - 4, 4);
    if (checksum != fnv1a(r.buf, total - 4))
        return refuse(inst, fn, "serialized FMU state is corrupted (checksum mismatch)");

    glen = r_u32(&r);
    if (r.overrun || glen != guid_len || r.size - r.pos < glen ||
        memcmp(r.buf + r.pos, MODEL_GUID, guid_len) != 0) {
        char other[128];
        size_t m = 0;
        if (!r.overrun && r.size - r.pos >= glen) {
            m = glen < sizeof(other) - 1 ? glen : sizeof(other) - 1;
            memcpy(other, r.buf + r.pos, m);
        }
        other[m] = '\0';
        return refuse(inst, fn, "serialized FMU state belongs to GUID '%s', this FMU is '%s'",
                    other, MODEL_GUID);
    }
    r.pos += glen;
    n = r_u32(&r);
    np = r_u32(&r);
    type = r_u32(&r);
    if (r.overrun) return refuse(inst, fn, "serialized FMU state truncated");
    if (n != (uint32_t)NX || np != (uint32_t)NP)
        return refuse(inst, fn,
                    "serialized FMU state has %u states and %u parameters, this FMU has %d "
                    "and %d",
                    (unsigned)n, (unsigned)np, NX, NP);
    if (type != inst->id.type)
        return refuse(inst, fn, "serialized FMU state belongs to a %s instance, this is a %s "
                              "instance",
                    TYPE_NAME(type), TYPE_NAME(inst->id.type));

    memset(&tmp, 0, sizeof(tmp));
    tmp.id = model_identity(SNAPSHOT_MAGIC, INST_TYPE(inst));
    s->mstate = r_i32(&r);
    s->tolerance_defined = r_i32(&r);
    s->stop_time_defined = r_i32(&r);
    s->terminate_requested = r_i32(&r);
    s->last_step_status = r_i32(&r);
    s->time = r_f64(&r);
    s->start_time = r_f64(&r);
    s->stop_time = r_f64(&r);
    s->tolerance = r_f64(&r);
    s->rtol = r_f64(&r);
    for (i = 0; i < NX; i++) s->x[i] = r_f64(&r);
    for (i = 0; i < NX; i++) {
        unsigned char b;
        r_bytes(&r, &b, 1);
        s->x_set[i] = b; /* 0 or 1, checked below */
    }
    for (i = 0; i < NP; i++) s->p[i] = r_f64(&r);
    s->ode.rtol = r_f64(&r);
    s->ode.atol = r_f64(&r);
    s->ode.hmax = r_f64(&r);
    s->ode.max_steps = r_i64(&r);
    s->ode.h = r_f64(&r);
    s->ode.log_errold = r_f64(&r);
    s->ode.k1_valid = r_i32(&r);
    s->ode.t_k1 = r_f64(&r);
    for (i = 0; i < NX; i++) s->ode.k1[i] = r_f64(&r);
    s->ode.n_rhs = r_i64(&r);
    s->ode.n_accept = r_i64(&r);
    s->ode.n_reject = r_i64(&r);
    if (r.overrun || r.pos + 4 != total)
        return refuse(inst, fn, "serialized FMU state has an unexpected length");
    {
        char why[256];
        const char *problem = core_problem(s, INST_TYPE(inst), why, sizeof(why));
        if (problem) return refuse(inst, fn, "serialized FMU state refused: %s", problem);
    }

    if (*FMUstate) {
        snap = as_snapshot(*FMUstate);
    } else {
        snap = (snapshot_t *)inst->cb.allocateMemory(1, sizeof(snapshot_t));
        if (!snap) return fail(inst, fn, "out of memory");
    }
    memcpy(snap, &tmp, sizeof(tmp));
    *FMUstate = (fmi2FMUstate)snap;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------ */
/* directional derivatives: d(der(x))/d(x, u) * v by central differences                 */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    const char *fn = "fmi2GetDirectionalDerivative";
    /* seed: v (states) and w (all parameters; only inputs may be non-zero) */
    double v[MODEL_STATES_ALLOC], w[MODEL_PARAMS_ALLOC];
    double xp[MODEL_STATES_ALLOC], xm[MODEL_STATES_ALLOC];
    double pp[MODEL_PARAMS_ALLOC], pm[MODEL_PARAMS_ALLOC];
    double fp[MODEL_STATES_ALLOC], fm[MODEL_STATES_ALLOC];
    double h = INFINITY;
    size_t k;
    int i, idx, nonzero = 0, any_input = 0;
    BEGIN(fn, ST_GETTERS);
    if (nUnknown == 0) return fmi2OK;
    if (null_arg(inst, fn, "vUnknown_ref[]", vUnknown_ref) ||
        null_arg(inst, fn, "dvUnknown[]", dvUnknown))
        return fmi2Error;
    if (nKnown > 0 && (null_arg(inst, fn, "vKnown_ref[]", vKnown_ref) ||
                       null_arg(inst, fn, "dvKnown[]", dvKnown)))
        return fmi2Error;
    for (k = 0; k < nUnknown; k++)
        if (vr_kind(vUnknown_ref[k], &idx) != VR_DERIVATIVE)
            return refuse(inst, fn,
                          "unknown %s (value reference %u) is not supported: only state "
                          "derivatives are",
                          model_variable_name((int)vUnknown_ref[k]), vUnknown_ref[k]);
    for (i = 0; i < NX; i++) v[i] = 0.0;
    for (i = 0; i < NP; i++) w[i] = 0.0;
    for (k = 0; k < nKnown; k++) {
        int kind = vr_kind(vKnown_ref[k], &idx);
        if (kind != VR_STATE && !(kind == VR_PARAMETER && idx >= FIRST_INPUT))
            return refuse(inst, fn,
                          "derivative with respect to %s (value reference %u) is not supported: "
                          "only states%s are knowns",
                          model_variable_name((int)vKnown_ref[k]), vKnown_ref[k],
                          NU > 0 ? " and inputs" : "");
        if (!isfinite(dvKnown[k]))
            return refuse(inst, fn, "seed dvKnown[%lu] = %g for %s is not finite",
                          (unsigned long)k, dvKnown[k], model_variable_name((int)vKnown_ref[k]));
        if (kind == VR_STATE)
            v[idx] += dvKnown[k];
        else {
            w[idx] += dvKnown[k];
            any_input = 1;
        }
    }
    /* step: cbrt(eps) relative to each perturbed value (optimal for central differences) */
    for (i = 0; i < NX; i++) {
        if (v[i] != 0.0) {
            double hi = cbrt(DBL_EPSILON) * fmax(fabs(inst->s.x[i]), 1.0) / fabs(v[i]);
            if (hi < h) h = hi;
            nonzero = 1;
        }
    }
    for (i = 0; i < NP; i++) {
        if (w[i] != 0.0) {
            double hi = cbrt(DBL_EPSILON) * fmax(fabs(inst->s.p[i]), 1.0) / fabs(w[i]);
            if (hi < h) h = hi;
            nonzero = 1;
        }
    }
    if (!nonzero) {
        for (k = 0; k < nUnknown; k++) dvUnknown[k] = 0.0;
        return fmi2OK;
    }
    for (i = 0; i < NX; i++) {
        xp[i] = inst->s.x[i] + h * v[i];
        xm[i] = inst->s.x[i] - h * v[i];
    }
    for (i = 0; i < NP; i++) {
        pp[i] = inst->s.p[i] + h * w[i];
        pm[i] = inst->s.p[i] - h * w[i];
    }
    if (any_input) { /* keep calculated parameters consistent with the perturbed inputs */
        model_update_calculated(pp);
        model_update_calculated(pm);
    }
    if (model_derivatives(inst->s.time, xp, pp, fp) != 0 ||
        model_derivatives(inst->s.time, xm, pm, fm) != 0)
        return discard(inst, fn, "the model derivatives could not be evaluated near t = %.17g",
                       inst->s.time);
    for (k = 0; k < nUnknown; k++) {
        vr_kind(vUnknown_ref[k], &idx);
        dvUnknown[k] = (fp[idx] - fm[idx]) / (2.0 * h);
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------ */
/* Model Exchange                                                                         */

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    BEGIN_ME("fmi2EnterEventMode", ST_EVENT | ST_CONT);
    inst->s.mstate = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo)
{
    const char *fn = "fmi2NewDiscreteStates";
    BEGIN_ME(fn, ST_EVENT);
    if (null_arg(inst, fn, "fmi2eventInfo", fmi2eventInfo)) return fmi2Error;
    fmi2eventInfo->newDiscreteStatesNeeded = fmi2False;
    fmi2eventInfo->terminateSimulation = fmi2False;
    fmi2eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    fmi2eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    fmi2eventInfo->nextEventTimeDefined = fmi2False;
    fmi2eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    BEGIN_ME("fmi2EnterContinuousTimeMode", ST_EVENT);
    inst->s.mstate = ST_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    const char *fn = "fmi2CompletedIntegratorStep";
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_ME(fn, ST_CONT);
    if (null_arg(inst, fn, "enterEventMode", enterEventMode) ||
        null_arg(inst, fn, "terminateSimulation", terminateSimulation))
        return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    const char *fn = "fmi2SetTime";
    BEGIN_ME(fn, ST_EVENT | ST_CONT);
    if (!isfinite(time)) return refuse(inst, fn, "time %g is not finite", time);
    if (time != inst->s.time) {
        inst->s.time = time;
        continuous_state_changed(inst);
    }
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    const char *fn = "fmi2SetContinuousStates";
    int i;
    BEGIN_ME(fn, ST_CONT);
    if (nx != (size_t)NX)
        return fail(inst, fn, "nx = %lu, but the model has %d states", (unsigned long)nx, NX);
    if (nx == 0) return fmi2OK;
    if (null_arg(inst, fn, "x[]", x)) return fmi2Error;
    for (i = 0; i < NX; i++)
        if (!isfinite(x[i]))
            return refuse(inst, fn, "state %s = %g refused: values must be finite",
                          model_variable_name(i), x[i]);
    memcpy(inst->s.x, x, sizeof(double) * (size_t)NX);
    continuous_state_changed(inst);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    const char *fn = "fmi2GetDerivatives";
    BEGIN_ME(fn, ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (nx != (size_t)NX)
        return fail(inst, fn, "nx = %lu, but the model has %d states", (unsigned long)nx, NX);
    if (nx == 0) return fmi2OK;
    if (null_arg(inst, fn, "derivatives[]", derivatives)) return fmi2Error;
    if (update_derivatives(inst) != 0)
        return discard(inst, fn, "the model derivatives could not be evaluated at t = %.17g",
                       inst->s.time);
    memcpy(derivatives, inst->dx, sizeof(double) * (size_t)NX);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    const char *fn = "fmi2GetEventIndicators";
    (void)eventIndicators;
    BEGIN_ME(fn, ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (ni != 0)
        return fail(inst, fn, "ni = %lu, but the model has no event indicators",
                    (unsigned long)ni);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    const char *fn = "fmi2GetContinuousStates";
    BEGIN_ME(fn, ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (nx != (size_t)NX)
        return fail(inst, fn, "nx = %lu, but the model has %d states", (unsigned long)nx, NX);
    if (nx == 0) return fmi2OK;
    if (null_arg(inst, fn, "x[]", x)) return fmi2Error;
    memcpy(x, inst->s.x, sizeof(double) * (size_t)NX);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    const char *fn = "fmi2GetNominalsOfContinuousStates";
    size_t i;
    BEGIN_ME(fn, ST_INSTANTIATED | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (nx != (size_t)NX)
        return fail(inst, fn, "nx = %lu, but the model has %d states", (unsigned long)nx, NX);
    if (nx == 0) return fmi2OK;
    if (null_arg(inst, fn, "x_nominal[]", x_nominal)) return fmi2Error;
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                          */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    const char *fn = "fmi2SetRealInputDerivatives";
    (void)order;
    (void)value;
    BEGIN_CS(fn, ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE);
    if (nvr == 0) return fmi2OK;
    return fail(inst, fn, "invalid value reference %u: the model has no inputs",
                vr ? vr[0] : 0u);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    const char *fn = "fmi2GetRealOutputDerivatives";
    (void)order;
    (void)value;
    BEGIN_CS(fn, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR);
    if (nvr == 0) return fmi2OK;
    return fail(inst, fn,
                "value reference %u: output derivatives are not provided "
                "(MaxOutputDerivativeOrder = 0)",
                vr ? vr[0] : 0u);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    const char *fn = "fmi2DoStep";
    double t0, t1, t_reached, tol;
    int rc;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_CS(fn, ST_STEP_COMPLETE);

    t0 = inst->s.time;
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) ||
        !(communicationStepSize > 0.0))
        return fail(inst, fn,
                    "invalid arguments: currentCommunicationPoint = %.17g, "
                    "communicationStepSize = %.17g (must be finite and > 0)",
                    currentCommunicationPoint, communicationStepSize);
    tol = 1e3 * DBL_EPSILON * fmax(1.0, fmax(fabs(t0), fabs(currentCommunicationPoint)));
    if (fabs(currentCommunicationPoint - t0) > tol)
        return fail(inst, fn, "currentCommunicationPoint = %.17g differs from the FMU time %.17g",
                    currentCommunicationPoint, t0);
    t1 = currentCommunicationPoint + communicationStepSize;
    if (!isfinite(t1))
        return fail(inst, fn, "currentCommunicationPoint + communicationStepSize overflows");
    if (inst->s.stop_time_defined &&
        t1 - inst->s.stop_time >
            1e-8 * fmax(fabs(inst->s.stop_time), fabs(inst->s.stop_time - inst->s.start_time)))
        return fail(inst, fn, "cannot step to t = %.17g beyond stopTime = %.17g", t1,
                    inst->s.stop_time);
    if (t1 < t0) t1 = t0;

    rc = dopri5_integrate(&inst->s.ode, t0, t1, inst->s.x, inst->s.p, &t_reached);
    inst->s.time = t_reached;
    inst->dx_valid = 0;
    if (rc != DOPRI5_OK) {
        inst->s.mstate = ST_STEP_FAILED;
        inst->s.terminate_requested = 1;
        inst->s.last_step_status = fmi2Discard;
        return discard(inst, fn,
                       "integration from t = %.17g to %.17g failed at t = %.17g: %s "
                       "(h = %g, tolerance %g)",
                       t0, t1, t_reached, dopri5_error_string(rc), inst->s.ode.h,
                       inst->s.rtol);
    }
    if (inst->s.ode.k1_valid && inst->s.ode.t_k1 == t_reached) { /* FSAL: f(t1, x) */
        memcpy(inst->dx, inst->s.ode.k1, sizeof(double) * (size_t)NX);
        inst->dx_valid = 1;
    }
    inst->s.last_step_status = fmi2OK;
    if (log_enabled(inst, fmi2OK, LOG_INTEGRATOR))
        log_msg(inst, fmi2OK, LOG_INTEGRATOR, fn,
                "t = %.17g, h = %g, rhs evaluations %ld, accepted %ld, rejected %ld", t_reached,
                inst->s.ode.h, inst->s.ode.n_rhs, inst->s.ode.n_accept, inst->s.ode.n_reject);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    const char *fn = "fmi2CancelStep";
    BEGIN_CS(fn, ST_ANY);
    return fail(inst, fn,
                "not supported: fmi2DoStep is synchronous and never returns fmi2Pending");
}

#define ST_STATUS (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)

static const char *status_kind_name(fmi2StatusKind s)
{
    switch (s) {
    case fmi2DoStepStatus: return "fmi2DoStepStatus";
    case fmi2PendingStatus: return "fmi2PendingStatus";
    case fmi2LastSuccessfulTime: return "fmi2LastSuccessfulTime";
    case fmi2Terminated: return "fmi2Terminated";
    default: return "(invalid status kind)";
    }
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    const char *fn = "fmi2GetStatus";
    BEGIN_CS(fn, ST_STATUS);
    if (null_arg(inst, fn, "value", value)) return fmi2Error;
    if (s == fmi2DoStepStatus) {
        *value = (fmi2Status)inst->s.last_step_status;
        return fmi2OK;
    }
    return discard(inst, fn, "status kind %s is not provided", status_kind_name(s));
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    const char *fn = "fmi2GetRealStatus";
    BEGIN_CS(fn, ST_STATUS);
    if (null_arg(inst, fn, "value", value)) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.time;
        return fmi2OK;
    }
    return discard(inst, fn, "status kind %s is not provided", status_kind_name(s));
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    const char *fn = "fmi2GetIntegerStatus";
    BEGIN_CS(fn, ST_STATUS);
    if (null_arg(inst, fn, "value", value)) return fmi2Error;
    return discard(inst, fn, "status kind %s is not provided", status_kind_name(s));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    const char *fn = "fmi2GetBooleanStatus";
    BEGIN_CS(fn, ST_STATUS);
    if (null_arg(inst, fn, "value", value)) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = inst->s.terminate_requested ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return discard(inst, fn, "status kind %s is not provided", status_kind_name(s));
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    const char *fn = "fmi2GetStringStatus";
    BEGIN_CS(fn, ST_STATUS);
    if (null_arg(inst, fn, "value", value)) return fmi2Error;
    return discard(inst, fn, "status kind %s is not provided (no asynchronous steps)",
                   status_kind_name(s));
}
