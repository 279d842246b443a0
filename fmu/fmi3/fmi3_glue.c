/* fmi3_glue.c: FMI 3.0 Model Exchange + Co-Simulation interface around model.h.
 *
 * The FMI 3.0 twin of fmu/fmi2/fmi2_glue.c, with the same design: a pure ODE
 * dx/dt = f(t, x, p) with the inputs as the last entries of p, computed outputs
 * y = model_outputs(t, x, p, dx), no events, Float64 variables only. Value references
 * (model.h): 0..N-1 states, N..2N-1 derivatives, 2N..2N+P-1 parameters (inputs last),
 * 2N+P..2N+P+Y-1 outputs, 2N+P+Y the independent variable time.
 *
 * Co-Simulation integrates with the same adaptive Dormand-Prince 5(4) method (dopri5.c)
 * as the FMI 2.0 glue, with the same step-size and FSAL carry-over between fmi3DoStep
 * calls and the same tolerance rule (rtol = atol = the tolerance of
 * fmi3EnterInitializationMode, else MODEL_DEFAULT_TOLERANCE, the DefaultExperiment's), so
 * the same calls give the same numbers as the FMI 2.0 FMU.
 *
 * FMU states: get/set/free and serialize/deserialize (a versioned byte image of the core
 * struct behind a header naming the model: token, N, P, struct size; a deserialised image
 * is checked field by field before use). No mutable globals; memory from calloc/free.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#include "dopri5.h" /* includes model.h */

#define NX MODEL_N_STATES
#define NP MODEL_N_PARAMS
#define NY MODEL_N_OUTPUTS
#define VR_TIME_REF (2 * NX + NP + NY)

#ifdef MODEL_DEFAULT_TOLERANCE
#define DEFAULT_TOLERANCE MODEL_DEFAULT_TOLERANCE
#else
#define DEFAULT_TOLERANCE 1e-6
#endif
#define MIN_TOLERANCE 1e-14
#define MAX_STEPS_LIMIT 100000000L

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_EVENT = 1 << 2,
    ST_CONT = 1 << 3,
    ST_STEP = 1 << 4,
    ST_TERMINATED = 1 << 5,
    ST_ERROR = 1 << 6
};
#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define ST_GETTERS (ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_TERMINATED | ST_ERROR)

static const char *state_name(int s)
{
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initializationMode";
    case ST_EVENT: return "eventMode";
    case ST_CONT: return "continuousTimeMode";
    case ST_STEP: return "stepMode";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    default: return "invalid";
    }
}

static const char *const log_category_names[] = {
    "logEvents",  "logStatusWarning", "logStatusDiscard", "logStatusError",
    "logStatusFatal", "logFmiCall",    "logIntegrator",    "logAll"};
enum { LOG_EVENTS, LOG_WARNING, LOG_DISCARD, LOG_ERROR, LOG_FATAL, LOG_FMI_CALL, LOG_INTEGRATOR,
       LOG_ALL, LOG_N };
#define LOG_MASK_DEFAULT ((1u << LOG_WARNING) | (1u << LOG_DISCARD) | (1u << LOG_ERROR) | (1u << LOG_FATAL))

#define INSTANCE_MAGIC 0x50534933u /* "PSI3" */
#define SNAPSHOT_MAGIC 0x50535333u /* "PSS3" */

typedef struct {
    int mstate;
    int stop_time_defined;
    double time;
    double start_time;
    double stop_time;
    double rtol;
    double x[MODEL_STATES_ALLOC];
    double p[MODEL_PARAMS_ALLOC];
    int x_set[MODEL_STATES_ALLOC];
    dopri5_ctx ode;
} core_t;

typedef struct {
    unsigned magic;
    int is_cs;
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int logging_on;
    unsigned log_mask;
    core_t s;
    int dx_valid;
    double dx[MODEL_STATES_ALLOC];
} instance_t;

typedef struct {
    unsigned magic;
    int is_cs;
    core_t s;
} snapshot_t;

/* serialized image: header + core_t */
typedef struct {
    char tag[8];        /* "PYSWFMU3" */
    uint32_t version;   /* 1 */
    uint32_t size;      /* sizeof(header) + sizeof(core_t) */
    uint32_t n_states, n_params;
    int32_t is_cs;
    char token[64];
} image_header_t;

static int log_enabled(const instance_t *inst, fmi3Status status, int cat)
{
    if (!inst->logger) return 0;
    if (!(inst->log_mask & ((1u << cat) | (1u << LOG_ALL)))) return 0;
    return inst->logging_on || status != fmi3OK;
}

#if defined(__GNUC__)
#define PRINTF_LIKE(a, b) __attribute__((format(printf, a, b)))
#else
#define PRINTF_LIKE(a, b)
#endif

static void vlog_msg(instance_t *inst, fmi3Status status, int cat, const char *fn, const char *fmt,
                     va_list ap)
{
    char buf[1024];
    int n = 0;
    if (!log_enabled(inst, status, cat)) return;
    if (fn) n = snprintf(buf, sizeof(buf), "%s: ", fn);
    if (n < 0) n = 0;
    if ((size_t)n < sizeof(buf)) vsnprintf(buf + n, sizeof(buf) - (size_t)n, fmt, ap);
    inst->logger(inst->env, status, log_category_names[cat], buf);
}

static void log_msg(instance_t *inst, fmi3Status status, int cat, const char *fn, const char *fmt, ...)
    PRINTF_LIKE(5, 6);
static void log_msg(instance_t *inst, fmi3Status status, int cat, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, status, cat, fn, fmt, ap);
    va_end(ap);
}

/* an error that leaves the instance usable (bad arguments): fmi3Error, state unchanged */
static fmi3Status refuse(instance_t *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
static fmi3Status refuse(instance_t *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, fmi3Error, LOG_ERROR, fn, fmt, ap);
    va_end(ap);
    return fmi3Error;
}

/* an error after which the instance cannot continue: the error state */
static fmi3Status fail(instance_t *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
static fmi3Status fail(instance_t *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, fmi3Error, LOG_ERROR, fn, fmt, ap);
    va_end(ap);
    inst->s.mstate = ST_ERROR;
    return fmi3Error;
}

static fmi3Status discard(instance_t *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
static fmi3Status discard(instance_t *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_msg(inst, fmi3Discard, LOG_DISCARD, fn, fmt, ap);
    va_end(ap);
    return fmi3Discard;
}

static instance_t *as_instance(fmi3Instance c)
{
    instance_t *inst = (instance_t *)c;
    return (inst && inst->magic == INSTANCE_MAGIC) ? inst : NULL;
}

#define BEGIN_(fn, mask, need_cs)                                                          \
    instance_t *inst = as_instance(c);                                                     \
    if (!inst) return fmi3Error;                                                           \
    if (log_enabled(inst, fmi3OK, LOG_FMI_CALL))                                           \
        log_msg(inst, fmi3OK, LOG_FMI_CALL, fn, "called in state %s", state_name(inst->s.mstate)); \
    if ((need_cs) >= 0 && inst->is_cs != (need_cs))                                        \
        return refuse(inst, fn, "only available for %s instances",                         \
                      (need_cs) ? "Co-Simulation" : "Model Exchange");                     \
    if (!(inst->s.mstate & (mask)))                                                        \
        return refuse(inst, fn, "illegal call in state %s", state_name(inst->s.mstate))
#define BEGIN(fn, mask) BEGIN_(fn, mask, -1)
#define BEGIN_ME(fn, mask) BEGIN_(fn, mask, 0)
#define BEGIN_CS(fn, mask) BEGIN_(fn, mask, 1)

enum { VR_STATE, VR_DERIVATIVE, VR_PARAMETER, VR_OUTPUT, VR_TIME, VR_INVALID };

static int vr_kind(fmi3ValueReference vr, int *index)
{
    const int64_t v = (int64_t)vr;
    *index = -1;
    if (v < NX) { *index = (int)v; return VR_STATE; }
    if (v < 2 * NX) { *index = (int)(v - NX); return VR_DERIVATIVE; }
    if (v < 2 * NX + NP) { *index = (int)(v - 2 * NX); return VR_PARAMETER; }
    if (v < 2 * NX + NP + NY) { *index = (int)(v - 2 * NX - NP); return VR_OUTPUT; }
    if (v == VR_TIME_REF) return VR_TIME;
    return VR_INVALID;
}

static int update_derivatives(instance_t *inst)
{
    if (inst->dx_valid) return 0;
    if (model_derivatives(inst->s.time, inst->s.x, inst->s.p, inst->dx) != 0) return 1;
    inst->dx_valid = 1;
    return 0;
}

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

static void reset_core(core_t *s)
{
    int i;
    memset(s, 0, sizeof(*s));
    s->mstate = ST_INSTANTIATED;
    model_default_parameters(s->p);
    model_update_calculated(s->p);
    model_default_start(s->p, s->x);
    for (i = 0; i < NX; i++) s->x_set[i] = 0;
    dopri5_init(&s->ode, DEFAULT_TOLERANCE, DEFAULT_TOLERANCE);
    set_tolerance(s, DEFAULT_TOLERANCE);
}

/* ------------------------------------------------------------------------------------ */
/* inquire version, logging, instantiation                                                */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    const char *fn = "fmi3SetDebugLogging";
    unsigned listed = 0;
    size_t i;
    int j;
    BEGIN(fn, ST_ANY);
    if (nCategories > 0 && !categories) return refuse(inst, fn, "categories is NULL");
    for (i = 0; i < nCategories; i++) {
        int found = 0;
        for (j = 0; j < LOG_N && categories[i]; j++)
            if (strcmp(categories[i], log_category_names[j]) == 0) { listed |= 1u << j; found = 1; }
        if (!found)
            return refuse(inst, fn, "unknown log category '%s'", categories[i] ? categories[i] : "(null)");
    }
    if (nCategories == 0) {
        inst->logging_on = loggingOn ? 1 : 0;
        inst->log_mask = loggingOn ? ((1u << LOG_N) - 1u) : 0u;
    } else if (loggingOn) {
        inst->logging_on = 1;
        inst->log_mask = listed;
    } else {
        inst->log_mask &= ~listed;
    }
    return fmi3OK;
}

static fmi3Instance instantiate(fmi3String instanceName, fmi3String token, int is_cs, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logger)
{
    instance_t *inst;
    size_t len;
    if (!instanceName || !token || strcmp(token, MODEL_GUID) != 0) {
        if (logger)
            logger(env, fmi3Error, "logStatusError",
                   "fmi3Instantiate: missing instance name or wrong instantiationToken (expected " MODEL_GUID ")");
        return NULL;
    }
    inst = (instance_t *)calloc(1, sizeof(instance_t));
    if (!inst) return NULL;
    len = strlen(instanceName);
    inst->name = (char *)malloc(len + 1);
    if (!inst->name) { free(inst); return NULL; }
    memcpy(inst->name, instanceName, len + 1);
    inst->is_cs = is_cs;
    inst->env = env;
    inst->logger = logger;
    inst->logging_on = loggingOn ? 1 : 0;
    inst->log_mask = loggingOn ? ((1u << LOG_N) - 1u) : LOG_MASK_DEFAULT;
    reset_core(&inst->s);
    inst->magic = INSTANCE_MAGIC;
    return (fmi3Instance)inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate(instanceName, instantiationToken, 0, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)eventModeUsed; /* the model has no events: event mode is never entered */
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    return instantiate(instanceName, instantiationToken, 1, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU provides Model Exchange and Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    instance_t *inst = as_instance(c);
    if (!inst) return;
    inst->magic = 0;
    free(inst->name);
    free(inst);
}

/* ------------------------------------------------------------------------------------ */
/* initialization, termination                                                            */

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    const char *fn = "fmi3EnterInitializationMode";
    fmi3Status status = fmi3OK;
    double rtol = DEFAULT_TOLERANCE;
    BEGIN(fn, ST_INSTANTIATED);
    if (!isfinite(startTime)) return refuse(inst, fn, "startTime %g is not finite", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return refuse(inst, fn, "stopTime %.17g < startTime %.17g", stopTime, startTime);
    if (toleranceDefined) {
        if (!(tolerance > 0.0) || !isfinite(tolerance))
            return refuse(inst, fn, "tolerance %g must be positive and finite", tolerance);
        rtol = tolerance;
        if (rtol < MIN_TOLERANCE) {
            log_msg(inst, fmi3Warning, LOG_WARNING, fn, "tolerance %g is too small, using %g", tolerance,
                    MIN_TOLERANCE);
            rtol = MIN_TOLERANCE;
            status = fmi3Warning;
        }
    }
    set_tolerance(&inst->s, rtol);
    inst->s.start_time = startTime;
    inst->s.time = startTime;
    inst->s.stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->s.stop_time = stopTimeDefined ? stopTime : 0.0;
    inst->s.mstate = ST_INIT;
    continuous_state_changed(inst);
    return status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    const char *fn = "fmi3ExitInitializationMode";
    int i;
    BEGIN(fn, ST_INIT);
    continuous_state_changed(inst);
    if (update_derivatives(inst) != 0)
        return fail(inst, fn, "the model derivatives could not be evaluated at t = %.17g", inst->s.time);
    for (i = 0; i < NX; i++)
        if (!isfinite(inst->dx[i]))
            return fail(inst, fn, "derivative %s is not finite at t = %.17g", model_variable_name(NX + i),
                        inst->s.time);
    inst->s.mstate = inst->is_cs ? ST_STEP : ST_EVENT;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    BEGIN_ME("fmi3EnterEventMode", ST_EVENT | ST_CONT);
    inst->s.mstate = ST_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    BEGIN("fmi3Terminate", ST_EVENT | ST_CONT | ST_STEP);
    inst->s.mstate = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    BEGIN("fmi3Reset", ST_ANY);
    reset_core(&inst->s);
    inst->dx_valid = 0;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------ */
/* Float64 getters and setters                                                            */

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues)
{
    const char *fn = "fmi3GetFloat64";
    double y[MODEL_OUTPUTS_ALLOC];
    size_t k;
    int idx, need_dx = 0, need_y = 0;
    BEGIN(fn, ST_GETTERS);
    if (nvr == 0) return fmi3OK;
    if (!vr || !values) return refuse(inst, fn, "valueReferences or values is NULL");
    if (nValues != nvr) return refuse(inst, fn, "nValues = %lu, expected %lu (all scalars)",
                                      (unsigned long)nValues, (unsigned long)nvr);
    for (k = 0; k < nvr; k++) {
        int kind = vr_kind(vr[k], &idx);
        if (kind == VR_INVALID) return refuse(inst, fn, "invalid value reference %u", vr[k]);
        if (kind == VR_DERIVATIVE || kind == VR_OUTPUT) need_dx = 1;
        if (kind == VR_OUTPUT) need_y = 1;
    }
    if (need_dx && update_derivatives(inst) != 0)
        return discard(inst, fn, "the model derivatives could not be evaluated at t = %.17g", inst->s.time);
    if (need_y && model_outputs(inst->s.time, inst->s.x, inst->s.p, inst->dx, y) != 0)
        return discard(inst, fn, "the model outputs could not be evaluated at t = %.17g", inst->s.time);
    for (k = 0; k < nvr; k++) {
        switch (vr_kind(vr[k], &idx)) {
        case VR_STATE: values[k] = inst->s.x[idx]; break;
        case VR_DERIVATIVE: values[k] = inst->dx[idx]; break;
        case VR_PARAMETER: values[k] = inst->s.p[idx]; break;
        case VR_OUTPUT: values[k] = y[idx]; break;
        case VR_TIME: values[k] = inst->s.time; break;
        default: values[k] = NAN; break;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues)
{
    const char *fn = "fmi3SetFloat64";
    const int before_init_end = ST_INSTANTIATED | ST_INIT;
    const int tunable = ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_STEP;
    size_t k;
    int idx, i, any_state = 0, any_param = 0, any_input = 0;
    BEGIN(fn, ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP);
    if (nvr == 0) return fmi3OK;
    if (!vr || !values) return refuse(inst, fn, "valueReferences or values is NULL");
    if (nValues != nvr) return refuse(inst, fn, "nValues = %lu, expected %lu (all scalars)",
                                      (unsigned long)nValues, (unsigned long)nvr);
    for (k = 0; k < nvr; k++) { /* validate first: a refused call changes nothing */
        switch (vr_kind(vr[k], &idx)) {
        case VR_STATE:
            if (!(inst->s.mstate & before_init_end))
                return refuse(inst, fn, "state %s can only be set before fmi3ExitInitializationMode",
                              model_variable_name((int)vr[k]));
            break;
        case VR_PARAMETER:
            if (!model_parameter_is_settable(idx))
                return refuse(inst, fn, "%s is a calculated parameter and cannot be set",
                              model_variable_name((int)vr[k]));
            if (!(inst->s.mstate & tunable) && !model_parameter_is_input(idx))
                return refuse(inst, fn, "parameter %s cannot be set in state %s", model_variable_name((int)vr[k]),
                              state_name(inst->s.mstate));
            break;
        case VR_INVALID: return refuse(inst, fn, "invalid value reference %u", vr[k]);
        default:
            return refuse(inst, fn, "value reference %u (%s) cannot be set", vr[k],
                          vr[k] == (fmi3ValueReference)VR_TIME_REF ? "time" : model_variable_name((int)vr[k]));
        }
        if (!isfinite(values[k]))
            return refuse(inst, fn, "value %g for %s is not finite", values[k], model_variable_name((int)vr[k]));
    }
    for (k = 0; k < nvr; k++) {
        switch (vr_kind(vr[k], &idx)) {
        case VR_STATE:
            inst->s.x[idx] = values[k];
            inst->s.x_set[idx] = 1;
            any_state = 1;
            break;
        case VR_PARAMETER:
            if (model_parameter_is_input(idx)) {
                if (inst->s.p[idx] != values[k]) any_input = 1;
            } else {
                any_param = 1;
            }
            inst->s.p[idx] = values[k];
            break;
        default: break;
        }
    }
    if (any_param) {
        model_update_calculated(inst->s.p);
        if (inst->s.mstate & before_init_end) {
            double x0[MODEL_STATES_ALLOC];
            model_default_start(inst->s.p, x0);
            for (i = 0; i < NX; i++)
                if (!inst->s.x_set[i]) inst->s.x[i] = x0[i];
        }
    }
    if (any_state || any_param) {
        continuous_state_changed(inst);
    } else if (any_input) { /* as in the FMI 2.0 glue: a new input value keeps the step size */
        inst->dx_valid = 0;
        dopri5_invalidate_cache(&inst->s.ode);
    }
    return fmi3OK;
}

/* the other variable types: the model has none */
static fmi3Status no_variables(instance_t *inst, const char *fn, const fmi3ValueReference vr[], size_t nvr)
{
    if (nvr == 0) return fmi3OK;
    return refuse(inst, fn, "invalid value reference %u: the model has Float64 variables only", vr ? vr[0] : 0u);
}

#define NO_GET(NAME, T)                                                                    \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, T values[], \
                    size_t nValues)                                                        \
    {                                                                                      \
        BEGIN(#NAME, ST_GETTERS);                                                          \
        (void)values;                                                                      \
        (void)nValues;                                                                     \
        return no_variables(inst, #NAME, vr, nvr);                                         \
    }
#define NO_SET(NAME, T)                                                                    \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,             \
                    const T values[], size_t nValues)                                      \
    {                                                                                      \
        BEGIN(#NAME, ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP);            \
        (void)values;                                                                      \
        (void)nValues;                                                                     \
        return no_variables(inst, #NAME, vr, nvr);                                         \
    }

NO_GET(fmi3GetFloat32, fmi3Float32)
NO_GET(fmi3GetInt8, fmi3Int8)
NO_GET(fmi3GetUInt8, fmi3UInt8)
NO_GET(fmi3GetInt16, fmi3Int16)
NO_GET(fmi3GetUInt16, fmi3UInt16)
NO_GET(fmi3GetInt32, fmi3Int32)
NO_GET(fmi3GetUInt32, fmi3UInt32)
NO_GET(fmi3GetInt64, fmi3Int64)
NO_GET(fmi3GetUInt64, fmi3UInt64)
NO_GET(fmi3GetBoolean, fmi3Boolean)
NO_GET(fmi3GetString, fmi3String)
NO_SET(fmi3SetFloat32, fmi3Float32)
NO_SET(fmi3SetInt8, fmi3Int8)
NO_SET(fmi3SetUInt8, fmi3UInt8)
NO_SET(fmi3SetInt16, fmi3Int16)
NO_SET(fmi3SetUInt16, fmi3UInt16)
NO_SET(fmi3SetInt32, fmi3Int32)
NO_SET(fmi3SetUInt32, fmi3UInt32)
NO_SET(fmi3SetInt64, fmi3Int64)
NO_SET(fmi3SetUInt64, fmi3UInt64)
NO_SET(fmi3SetBoolean, fmi3Boolean)
NO_SET(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    BEGIN("fmi3GetBinary", ST_GETTERS);
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(inst, "fmi3GetBinary", vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    BEGIN("fmi3SetBinary", ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP);
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(inst, "fmi3SetBinary", vr, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    BEGIN("fmi3GetClock", ST_ANY);
    (void)values;
    return no_variables(inst, "fmi3GetClock", vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    BEGIN("fmi3SetClock", ST_ANY);
    (void)values;
    return no_variables(inst, "fmi3SetClock", vr, nvr);
}

/* ------------------------------------------------------------------------------------ */
/* variable dependencies: not provided at run time (they are in modelDescription.xml)    */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    BEGIN("fmi3GetNumberOfVariableDependencies", ST_ANY);
    (void)valueReference; (void)nDependencies;
    return refuse(inst, "fmi3GetNumberOfVariableDependencies",
                  "not provided: the dependencies are listed in modelDescription.xml <ModelStructure>");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    BEGIN("fmi3GetVariableDependencies", ST_ANY);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return refuse(inst, "fmi3GetVariableDependencies",
                  "not provided: the dependencies are listed in modelDescription.xml <ModelStructure>");
}

/* ------------------------------------------------------------------------------------ */
/* FMU state                                                                              */

static snapshot_t *as_snapshot(fmi3FMUState state)
{
    snapshot_t *snap = (snapshot_t *)state;
    return (snap && snap->magic == SNAPSHOT_MAGIC) ? snap : NULL;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    const char *fn = "fmi3GetFMUState";
    snapshot_t *snap;
    BEGIN(fn, ST_ANY);
    if (!FMUState) return refuse(inst, fn, "FMUState is NULL");
    if (*FMUState) {
        snap = as_snapshot(*FMUState);
        if (!snap) return refuse(inst, fn, "*FMUState is not an FMU state of this FMU");
    } else {
        snap = (snapshot_t *)calloc(1, sizeof(snapshot_t));
        if (!snap) return refuse(inst, fn, "out of memory");
    }
    snap->magic = SNAPSHOT_MAGIC;
    snap->is_cs = inst->is_cs;
    memcpy(&snap->s, &inst->s, sizeof(core_t));
    *FMUState = (fmi3FMUState)snap;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState)
{
    const char *fn = "fmi3SetFMUState";
    snapshot_t *snap;
    BEGIN(fn, ST_ANY);
    snap = as_snapshot(FMUState);
    if (!snap) return refuse(inst, fn, "FMUState is NULL or not an FMU state of this FMU");
    if (snap->is_cs != inst->is_cs) return refuse(inst, fn, "FMUState belongs to an instance of the other interface type");
    memcpy(&inst->s, &snap->s, sizeof(core_t));
    inst->dx_valid = 0;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    const char *fn = "fmi3FreeFMUState";
    snapshot_t *snap;
    BEGIN(fn, ST_ANY);
    if (!FMUState) return refuse(inst, fn, "FMUState is NULL");
    if (!*FMUState) return fmi3OK;
    snap = as_snapshot(*FMUState);
    if (!snap) return refuse(inst, fn, "*FMUState is not an FMU state of this FMU");
    snap->magic = 0;
    free(snap);
    *FMUState = NULL;
    return fmi3OK;
}

#define IMAGE_SIZE (sizeof(image_header_t) + sizeof(core_t))

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size)
{
    const char *fn = "fmi3SerializedFMUStateSize";
    BEGIN(fn, ST_ANY);
    if (!as_snapshot(FMUState) || !size) return refuse(inst, fn, "invalid FMUState or size is NULL");
    *size = IMAGE_SIZE;
    return fmi3OK;
}

static void fill_header(image_header_t *h, int is_cs)
{
    memset(h, 0, sizeof(*h));
    memcpy(h->tag, "PYSWFMU3", 8);
    h->version = 1;
    h->size = (uint32_t)IMAGE_SIZE;
    h->n_states = NX;
    h->n_params = NP;
    h->is_cs = is_cs;
    strncpy(h->token, MODEL_GUID, sizeof(h->token) - 1);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{
    const char *fn = "fmi3SerializeFMUState";
    snapshot_t *snap;
    image_header_t h;
    BEGIN(fn, ST_ANY);
    snap = as_snapshot(FMUState);
    if (!snap || !serializedState) return refuse(inst, fn, "invalid FMUState or serializedState is NULL");
    if (size < IMAGE_SIZE) return refuse(inst, fn, "size %lu < %lu", (unsigned long)size, (unsigned long)IMAGE_SIZE);
    fill_header(&h, snap->is_cs);
    memcpy(serializedState, &h, sizeof(h));
    memcpy(serializedState + sizeof(h), &snap->s, sizeof(core_t));
    return fmi3OK;
}

static int finite_or_zero_ok(double v) { return isfinite(v); }

/* 1 if the deserialised core is one this glue could have written */
static int core_is_sane(const core_t *s)
{
    int i;
    const int states = ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_TERMINATED | ST_ERROR;
    if (!(s->mstate & states) || (s->mstate & (s->mstate - 1))) return 0;
    if (!finite_or_zero_ok(s->time) || !finite_or_zero_ok(s->start_time) || !finite_or_zero_ok(s->stop_time)) return 0;
    if (!(s->rtol >= MIN_TOLERANCE && s->rtol < 1.0)) return 0;
    for (i = 0; i < NX; i++) if (!isfinite(s->x[i]) || !isfinite(s->ode.k1[i])) return 0;
    for (i = 0; i < NP; i++) if (!isfinite(s->p[i])) return 0;
    if (!(s->ode.rtol > 0 && isfinite(s->ode.rtol) && s->ode.atol > 0 && isfinite(s->ode.atol))) return 0;
    if (!(s->ode.h >= 0 && isfinite(s->ode.h)) || !(s->ode.hmax >= 0 && isfinite(s->ode.hmax))) return 0;
    if (!isfinite(s->ode.log_errold) || !isfinite(s->ode.t_k1)) return 0;
    if (s->ode.max_steps <= 0 || s->ode.max_steps > MAX_STEPS_LIMIT) return 0;
    return 1;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    const char *fn = "fmi3DeserializeFMUState";
    image_header_t h, expect;
    snapshot_t tmp, *snap;
    BEGIN(fn, ST_ANY);
    if (!serializedState || !FMUState) return refuse(inst, fn, "serializedState or FMUState is NULL");
    if (size != IMAGE_SIZE) return refuse(inst, fn, "size %lu is not that of a state of this FMU (%lu)",
                                          (unsigned long)size, (unsigned long)IMAGE_SIZE);
    memcpy(&h, serializedState, sizeof(h));
    fill_header(&expect, h.is_cs);
    if (memcmp(&h, &expect, sizeof(h)) != 0 || h.is_cs != inst->is_cs)
        return refuse(inst, fn, "the serialized state is not one of this FMU (model, version or interface type differ)");
    memset(&tmp, 0, sizeof(tmp));
    tmp.magic = SNAPSHOT_MAGIC;
    tmp.is_cs = h.is_cs;
    memcpy(&tmp.s, serializedState + sizeof(h), sizeof(core_t));
    if (!core_is_sane(&tmp.s)) return refuse(inst, fn, "the serialized state holds invalid values");
    if (*FMUState) {
        snap = as_snapshot(*FMUState);
        if (!snap) return refuse(inst, fn, "*FMUState is not an FMU state of this FMU");
    } else {
        snap = (snapshot_t *)calloc(1, sizeof(snapshot_t));
        if (!snap) return refuse(inst, fn, "out of memory");
    }
    memcpy(snap, &tmp, sizeof(tmp));
    *FMUState = (fmi3FMUState)snap;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------ */
/* derivatives: not provided (providesDirectionalDerivatives="false")                     */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetDirectionalDerivative", ST_ANY);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return refuse(inst, "fmi3GetDirectionalDerivative", "not provided (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetAdjointDerivative", ST_ANY);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return refuse(inst, "fmi3GetAdjointDerivative", "not provided (providesAdjointDerivatives = false)");
}

/* ------------------------------------------------------------------------------------ */
/* configuration, clocks, discrete states: the model has no structural parameters,      */
/* clocks or discrete states                                                              */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
{
    BEGIN("fmi3EnterConfigurationMode", ST_ANY);
    return refuse(inst, "fmi3EnterConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
{
    BEGIN("fmi3ExitConfigurationMode", ST_ANY);
    return refuse(inst, "fmi3ExitConfigurationMode", "the model has no structural parameters");
}

#define NO_CLOCKS(fn) return refuse(inst, fn, "the model has no clocks")

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    BEGIN("fmi3GetIntervalDecimal", ST_ANY);
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    BEGIN("fmi3GetIntervalFraction", ST_ANY);
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
{
    BEGIN("fmi3GetShiftDecimal", ST_ANY);
    (void)vr; (void)nvr; (void)shifts;
    NO_CLOCKS("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    BEGIN("fmi3GetShiftFraction", ST_ANY);
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[])
{
    BEGIN("fmi3SetIntervalDecimal", ST_ANY);
    (void)vr; (void)nvr; (void)intervals;
    NO_CLOCKS("fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    BEGIN("fmi3SetIntervalFraction", ST_ANY);
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[])
{
    BEGIN("fmi3SetShiftDecimal", ST_ANY);
    (void)vr; (void)nvr; (void)shifts;
    NO_CLOCKS("fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    BEGIN("fmi3SetShiftFraction", ST_ANY);
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c)
{
    BEGIN("fmi3EvaluateDiscreteStates", ST_EVENT | ST_STEP);
    return fmi3OK; /* no discrete states */
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    BEGIN("fmi3UpdateDiscreteStates", ST_EVENT);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------ */
/* Model Exchange                                                                         */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
{
    BEGIN_ME("fmi3EnterContinuousTimeMode", ST_EVENT);
    inst->s.mstate = ST_CONT;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    const char *fn = "fmi3CompletedIntegratorStep";
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_ME(fn, ST_CONT);
    if (!enterEventMode || !terminateSimulation) return refuse(inst, fn, "NULL argument");
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    const char *fn = "fmi3SetTime";
    BEGIN_ME(fn, ST_EVENT | ST_CONT);
    if (!isfinite(time)) return refuse(inst, fn, "time %g is not finite", time);
    if (time != inst->s.time) {
        inst->s.time = time;
        inst->dx_valid = 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx)
{
    const char *fn = "fmi3SetContinuousStates";
    BEGIN_ME(fn, ST_CONT);
    if (nx != (size_t)NX) return refuse(inst, fn, "nContinuousStates = %lu, the model has %d", (unsigned long)nx, NX);
    if (nx == 0) return fmi3OK;
    if (!x) return refuse(inst, fn, "x is NULL");
    memcpy(inst->s.x, x, sizeof(double) * (size_t)NX);
    inst->dx_valid = 0;
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nx)
{
    const char *fn = "fmi3GetContinuousStateDerivatives";
    BEGIN_ME(fn, ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (nx != (size_t)NX) return refuse(inst, fn, "nContinuousStates = %lu, the model has %d", (unsigned long)nx, NX);
    if (nx == 0) return fmi3OK;
    if (!derivatives) return refuse(inst, fn, "derivatives is NULL");
    if (update_derivatives(inst) != 0)
        return discard(inst, fn, "the model derivatives could not be evaluated at t = %.17g", inst->s.time);
    memcpy(derivatives, inst->dx, sizeof(double) * (size_t)NX);
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t ni)
{
    BEGIN_ME("fmi3GetEventIndicators", ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    (void)eventIndicators;
    if (ni != 0) return refuse(inst, "fmi3GetEventIndicators", "the model has no event indicators");
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    const char *fn = "fmi3GetContinuousStates";
    BEGIN_ME(fn, ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (nx != (size_t)NX) return refuse(inst, fn, "nContinuousStates = %lu, the model has %d", (unsigned long)nx, NX);
    if (nx == 0) return fmi3OK;
    if (!x) return refuse(inst, fn, "x is NULL");
    memcpy(x, inst->s.x, sizeof(double) * (size_t)NX);
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nx)
{
    const char *fn = "fmi3GetNominalsOfContinuousStates";
    size_t i;
    BEGIN_ME(fn, ST_ANY);
    if (nx != (size_t)NX) return refuse(inst, fn, "nContinuousStates = %lu, the model has %d", (unsigned long)nx, NX);
    if (nx > 0 && !nominals) return refuse(inst, fn, "nominals is NULL");
    for (i = 0; i < nx; i++) nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    BEGIN("fmi3GetNumberOfEventIndicators", ST_ANY);
    if (!nEventIndicators) return refuse(inst, "fmi3GetNumberOfEventIndicators", "NULL argument");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    BEGIN("fmi3GetNumberOfContinuousStates", ST_ANY);
    if (!nContinuousStates) return refuse(inst, "fmi3GetNumberOfContinuousStates", "NULL argument");
    *nContinuousStates = (size_t)NX;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                          */

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    BEGIN_CS("fmi3EnterStepMode", ST_EVENT | ST_STEP);
    inst->s.mstate = ST_STEP;
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    BEGIN_CS("fmi3GetOutputDerivatives", ST_ANY);
    (void)orders; (void)values; (void)nValues;
    if (nvr == 0) return fmi3OK;
    return refuse(inst, "fmi3GetOutputDerivatives", "value reference %u: output derivatives are not provided "
                  "(maxOutputDerivativeOrder = 0)", vr ? vr[0] : 0u);
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    const char *fn = "fmi3DoStep";
    double t0, t1, t_reached, tol;
    int rc;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_CS(fn, ST_STEP);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    t0 = inst->s.time;
    if (lastSuccessfulTime) *lastSuccessfulTime = t0;
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || !(communicationStepSize > 0.0))
        return refuse(inst, fn, "invalid arguments: currentCommunicationPoint = %.17g, communicationStepSize = %.17g "
                      "(must be finite and > 0)", currentCommunicationPoint, communicationStepSize);
    tol = 1e3 * DBL_EPSILON * fmax(1.0, fmax(fabs(t0), fabs(currentCommunicationPoint)));
    if (fabs(currentCommunicationPoint - t0) > tol)
        return refuse(inst, fn, "currentCommunicationPoint = %.17g differs from the FMU time %.17g",
                      currentCommunicationPoint, t0);
    t1 = currentCommunicationPoint + communicationStepSize;
    if (inst->s.stop_time_defined &&
        t1 - inst->s.stop_time > 1e-8 * fmax(fabs(inst->s.stop_time), fabs(inst->s.stop_time - inst->s.start_time)))
        return refuse(inst, fn, "cannot step to t = %.17g beyond stopTime = %.17g", t1, inst->s.stop_time);
    rc = dopri5_integrate(&inst->s.ode, t0, t1, inst->s.x, inst->s.p, &t_reached);
    inst->s.time = t_reached;
    inst->dx_valid = 0;
    if (lastSuccessfulTime) *lastSuccessfulTime = t_reached;
    if (rc != DOPRI5_OK) {
        if (terminateSimulation) *terminateSimulation = fmi3True;
        return discard(inst, fn, "integration from t = %.17g to %.17g failed at t = %.17g: %s (h = %g, tolerance %g)",
                       t0, t1, t_reached, dopri5_error_string(rc), inst->s.ode.h, inst->s.rtol);
    }
    if (inst->s.ode.k1_valid && inst->s.ode.t_k1 == t_reached) {
        memcpy(inst->dx, inst->s.ode.k1, sizeof(double) * (size_t)NX);
        inst->dx_valid = 1;
    }
    if (log_enabled(inst, fmi3OK, LOG_INTEGRATOR))
        log_msg(inst, fmi3OK, LOG_INTEGRATOR, fn, "t = %.17g, h = %g, rhs evaluations %ld, accepted %ld, rejected %ld",
                t_reached, inst->s.ode.h, inst->s.ode.n_rhs, inst->s.ode.n_accept, inst->s.ode.n_reject);
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    BEGIN("fmi3ActivateModelPartition", ST_ANY);
    (void)clockReference; (void)activationTime;
    return refuse(inst, "fmi3ActivateModelPartition", "Scheduled Execution is not provided");
}
