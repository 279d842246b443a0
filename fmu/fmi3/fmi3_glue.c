/* fmi3_glue.c: the FMI 3.0 Model Exchange + Co-Simulation API over the glue core.
 *
 * The same model (model.h: a pure ODE dx/dt = f(t, x, p) with the inputs as the last entries
 * of p, computed outputs y = model_outputs(t, x, p, dx), no events, Float64 variables only) and
 * the same core as the FMI 2.0 glue (glue_core.c: state machine, tolerance rule, identity and
 * every check, Dormand-Prince 5(4) integrator, FMU states and their serialized form), so the
 * same calls give the same numbers and the same refusals as the FMI 2.0 FMU. Value references
 * (model.h): 0..N-1 states, N..2N-1 derivatives, 2N..2N+P-1 parameters (inputs last),
 * 2N+P..2N+P+Y-1 outputs, 2N+P+Y the independent variable time.
 *
 * This file maps the FMI 3.0 functions onto the core and owns what only FMI 3.0 has: the
 * instantiation functions and logger, the nValues arguments, intermediate update, the variable
 * types the model does not have, and the functions of features it does not provide (clocks,
 * configuration mode, Scheduled Execution, adjoint derivatives). Memory comes from calloc/free.
 *
 * Input interpolation: FMI 3.0 has no fmi3SetInputDerivatives (it replaced
 * fmi2SetRealInputDerivatives by intermediate update: the importer evaluates its own
 * approximation of the inputs). If the model has inputs, the FMU declares
 * providesIntermediateUpdate="true" and intermediateUpdate="true" on them; an importer that
 * instantiates with an intermediateUpdate callback and lists inputs in
 * requiredIntermediateVariables is called back before every evaluation of the right-hand side
 * inside fmi3DoStep (intermediateVariableSetRequested = true, at most at the step's end) and may
 * set those inputs with fmi3SetFloat64 there; they keep the value set last.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#include "glue_core.h"

typedef struct {
    glue_instance core; /* first member: the core's view of the instance */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    /* intermediate update: the callback, the inputs the importer registered to set in it, and
     * the end of the communication step in progress */
    fmi3IntermediateUpdateCallback intermediate_update;
    unsigned char intermediate_input[INPUTS_ALLOC];
    int any_intermediate_input;
    double step_start, step_end;
} instance_t;

static void emit(glue_instance *core, int status, const char *category, const char *message)
{
    instance_t *inst = (instance_t *)core;
    if (inst->logger) inst->logger(inst->env, (fmi3Status)status, category, message);
}

static void *zeroed(size_t n, size_t size) { return calloc(n, size); }

#define BEGIN_(fn, mask, type)                                                              \
    glue_instance *inst = core_enter(c, 3, fn, mask, type);                                 \
    if (!inst) return fmi3Error
#define BEGIN(fn, mask) BEGIN_(fn, mask, -1)
/* The functions an integrator calls at every right-hand side take the inline check
 * (core_enter_fast) and jump to the core; anything else goes to their *_checked twin, not
 * inlined, so that the usual path keeps no stack frame. */
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif
#define BEGIN_ME(fn, mask) BEGIN_(fn, mask, CORE_ME)
#define BEGIN_CS(fn, mask) BEGIN_(fn, mask, CORE_CS)

/* a request the model cannot serve: fmi3Error, nothing changed */
#define REFUSE(fn, ...) return (fmi3Status)core_refuse(inst, fn, __VA_ARGS__)

/* ------------------------------------------------------------------------------------ */
/* inquire version, logging, instantiation                                                */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    BEGIN("fmi3SetDebugLogging", ST_ANY);
    return (fmi3Status)core_set_debug_logging(inst, "fmi3SetDebugLogging", loggingOn, nCategories,
                                              categories);
}

static fmi3Instance instantiate(const char *fn, fmi3String instanceName, fmi3String token, int type,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                fmi3LogMessageCallback logger, const fmi3ValueReference required[],
                                size_t n_required, fmi3IntermediateUpdateCallback intermediate_update)
{
    instance_t *inst;
    const char *problem = core_guid_problem(token);
    char why[256];
    size_t k;
    if (!instanceName || problem) {
        if (logger) {
            char msg[512];
            if (!instanceName)
                snprintf(msg, sizeof(msg), "%s: instanceName is NULL", fn);
            else
                snprintf(msg, sizeof(msg), "%s: %s (instantiationToken %s, expected %s)", fn,
                         strcmp(problem, "wrong GUID") == 0 ? "wrong instantiationToken" : problem,
                         token ? token : "(null)", MODEL_GUID);
            logger(env, fmi3Error, "logStatusError", msg);
        }
        return NULL;
    }
    inst = (instance_t *)calloc(1, sizeof(instance_t));
    if (!inst) return NULL;
    inst->env = env;
    inst->logger = logger;
    inst->intermediate_update = intermediate_update;
    inst->core.alloc = zeroed;
    inst->core.release = free;
    inst->core.emit = emit;
    if (core_init(&inst->core, 3, type, instanceName, loggingOn, why, sizeof(why))) {
        if (logger) {
            char msg[512];
            snprintf(msg, sizeof(msg), "%s: %s", fn, why);
            logger(env, fmi3Error, "logStatusError", msg);
        }
        free(inst);
        return NULL;
    }
    for (k = 0; k < n_required; k++) { /* only inputs have intermediateUpdate="true" */
        int input = required ? core_input_index(&inst->core, required[k]) : -1;
        if (input < 0) {
            core_log(&inst->core, CORE_ERROR, LOG_ERROR, fn,
                     "requiredIntermediateVariables[%lu] = %u is not an input (only inputs have "
                     "intermediateUpdate = true)", (unsigned long)k, required ? required[k] : 0u);
            core_free_instance(&inst->core, fn);
            return NULL;
        }
        inst->intermediate_input[input] = 1;
        inst->any_intermediate_input = 1;
    }
    return (fmi3Instance)inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, CORE_ME,
                       loggingOn, instanceEnvironment, logMessage, NULL, 0, NULL);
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
    return instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, CORE_CS,
                       loggingOn, instanceEnvironment, logMessage, requiredIntermediateVariables,
                       nRequiredIntermediateVariables, intermediateUpdate);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU provides Model Exchange and "
                   "Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    glue_instance *inst = core_instance_of(c, 3);
    if (inst) core_free_instance(inst, "fmi3FreeInstance");
}

/* ------------------------------------------------------------------------------------ */
/* initialization, termination                                                            */

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    const char *fn = "fmi3EnterInitializationMode";
    int status;
    BEGIN(fn, ST_INSTANTIATED);
    status = core_setup_experiment(inst, fn, toleranceDefined, tolerance, startTime,
                                   stopTimeDefined, stopTime);
    if (status == CORE_OK || status == CORE_WARNING) core_enter_initialization(inst);
    return (fmi3Status)status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    BEGIN("fmi3ExitInitializationMode", ST_INIT);
    return (fmi3Status)core_exit_initialization(inst, "fmi3ExitInitializationMode");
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
    core_terminate(inst, "fmi3Terminate");
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    BEGIN("fmi3Reset", ST_ANY);
    core_reset(inst);
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------ */
/* Float64 getters and setters                                                            */

#define SET_STATES (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP)

/* FMI 3.0 passes the number of values: the model has scalars only */
static int wrong_n_values(glue_instance *inst, const char *fn, size_t nvr, size_t n_values)
{
    if (n_values == nvr) return 0;
    core_fail(inst, fn, "nValues = %lu, expected %lu (all variables are scalars)",
              (unsigned long)n_values, (unsigned long)nvr);
    return 1;
}

static NOINLINE fmi3Status GetFloat64_checked(fmi3Instance c, const fmi3ValueReference vr[],
                                              size_t nvr, fmi3Float64 values[], size_t nValues)
{
    const char *fn = "fmi3GetFloat64";
    BEGIN(fn, ST_GETTERS);
    if (wrong_n_values(inst, fn, nvr, nValues)) return fmi3Error;
    return (fmi3Status)core_get_real(inst, fn, vr, nvr, values);
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues)
{
    glue_instance *inst = core_enter_fast(c, 3, ST_GETTERS, -1);
    if (!inst || nValues != nvr) return GetFloat64_checked(c, vr, nvr, values, nValues);
    return (fmi3Status)core_get_real(inst, "fmi3GetFloat64", vr, nvr, values);
}

/* fmi3SetFloat64 inside DoStep's intermediate update: the registered inputs only, refused
 * without the error state (the step goes on) */
static fmi3Status set_intermediate_inputs(instance_t *api, const char *fn, const fmi3ValueReference vr[],
                                          size_t nvr, const fmi3Float64 values[], size_t n_values)
{
    glue_instance *inst = &api->core;
    size_t k;
    if (n_values != nvr || (nvr > 0 && (!vr || !values)))
        REFUSE(fn, "NULL arguments or nValues = %lu for %lu value references", (unsigned long)n_values,
               (unsigned long)nvr);
    for (k = 0; k < nvr; k++) {
        int input = core_input_index(inst, vr[k]);
        if (input < 0 || !api->intermediate_input[input])
            REFUSE(fn, "value reference %u cannot be set in intermediateUpdateMode: only the inputs "
                       "listed in requiredIntermediateVariables", vr[k]);
        if (!isfinite(values[k]))
            REFUSE(fn, "%s = %g refused: values must be finite", model_variable_name((int)vr[k]),
                   values[k]);
    }
    for (k = 0; k < nvr; k++) inst->s.p[FIRST_INPUT + core_input_index(inst, vr[k])] = values[k];
    return fmi3OK;
}

static NOINLINE fmi3Status SetFloat64_checked(fmi3Instance c, const fmi3ValueReference vr[],
                                              size_t nvr, const fmi3Float64 values[],
                                              size_t nValues)
{
    const char *fn = "fmi3SetFloat64";
    BEGIN(fn, SET_STATES | ST_INTERMEDIATE);
    if (inst->s.mstate == ST_INTERMEDIATE)
        return set_intermediate_inputs((instance_t *)inst, fn, vr, nvr, values, nValues);
    if (wrong_n_values(inst, fn, nvr, nValues)) return fmi3Error;
    return (fmi3Status)core_set_real(inst, fn, vr, nvr, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues)
{
    /* the inline check admits SET_STATES only: intermediate update mode takes the full path */
    glue_instance *inst = core_enter_fast(c, 3, SET_STATES, -1);
    if (!inst || nValues != nvr) return SetFloat64_checked(c, vr, nvr, values, nValues);
    return (fmi3Status)core_set_real(inst, "fmi3SetFloat64", vr, nvr, values);
}

/* the other variable types: the model has Float64 variables only */
#define NO_GET(NAME, T)                                                                    \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, T values[], \
                    size_t nValues)                                                        \
    {                                                                                      \
        BEGIN(#NAME, ST_GETTERS);                                                          \
        (void)nValues;                                                                     \
        return (fmi3Status)core_no_variables(inst, #NAME, #T + 4, vr, nvr, values);        \
    }
#define NO_SET(NAME, T)                                                                    \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,             \
                    const T values[], size_t nValues)                                      \
    {                                                                                      \
        BEGIN(#NAME, SET_STATES);                                                          \
        (void)nValues;                                                                     \
        return (fmi3Status)core_no_variables(inst, #NAME, #T + 4, vr, nvr,                 \
                                             (const void *)values);                        \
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

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    BEGIN("fmi3GetBinary", ST_GETTERS);
    (void)valueSizes;
    (void)nValues;
    return (fmi3Status)core_no_variables(inst, "fmi3GetBinary", "Binary", vr, nvr, values);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    BEGIN("fmi3SetBinary", SET_STATES);
    (void)valueSizes;
    (void)nValues;
    return (fmi3Status)core_no_variables(inst, "fmi3SetBinary", "Binary", vr, nvr,
                                         (const void *)values);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[])
{
    BEGIN("fmi3GetClock", ST_ANY);
    return (fmi3Status)core_no_variables(inst, "fmi3GetClock", "Clock", vr, nvr, values);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[])
{
    BEGIN("fmi3SetClock", ST_ANY);
    return (fmi3Status)core_no_variables(inst, "fmi3SetClock", "Clock", vr, nvr,
                                         (const void *)values);
}

/* ------------------------------------------------------------------------------------ */
/* variable dependencies: not provided at run time (they are in modelDescription.xml)    */

#define NO_DEPENDENCIES(fn)                                                                 \
    REFUSE(fn, "not provided: the dependencies are listed in modelDescription.xml "         \
               "<ModelStructure>")

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    BEGIN("fmi3GetNumberOfVariableDependencies", ST_ANY);
    (void)valueReference;
    (void)nDependencies;
    NO_DEPENDENCIES("fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    BEGIN("fmi3GetVariableDependencies", ST_ANY);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    NO_DEPENDENCIES("fmi3GetVariableDependencies");
}

/* ------------------------------------------------------------------------------------ */
/* FMU state                                                                              */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    BEGIN("fmi3GetFMUState", ST_ANY);
    return (fmi3Status)core_get_state(inst, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState)
{
    BEGIN("fmi3SetFMUState", ST_ANY);
    return (fmi3Status)core_set_state(inst, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    BEGIN("fmi3FreeFMUState", ST_ANY);
    return (fmi3Status)core_free_state(inst, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size)
{
    BEGIN("fmi3SerializedFMUStateSize", ST_ANY);
    return (fmi3Status)core_serialized_size(inst, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    BEGIN("fmi3SerializeFMUState", ST_ANY);
    return (fmi3Status)core_serialize(inst, "fmi3SerializeFMUState", FMUState, serializedState,
                                      size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    BEGIN("fmi3DeserializeFMUState", ST_ANY);
    return (fmi3Status)core_deserialize(inst, "fmi3DeserializeFMUState", serializedState, size,
                                        FMUState);
}

/* ------------------------------------------------------------------------------------ */
/* derivatives: not provided (providesDirectionalDerivatives="false")                     */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetDirectionalDerivative", ST_ANY);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    REFUSE("fmi3GetDirectionalDerivative", "not provided (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetAdjointDerivative", ST_ANY);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    REFUSE("fmi3GetAdjointDerivative", "not provided (providesAdjointDerivatives = false)");
}

/* ------------------------------------------------------------------------------------ */
/* configuration, clocks, discrete states: the model has no structural parameters,      */
/* clocks or discrete states                                                              */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
{
    BEGIN("fmi3EnterConfigurationMode", ST_ANY);
    REFUSE("fmi3EnterConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
{
    BEGIN("fmi3ExitConfigurationMode", ST_ANY);
    REFUSE("fmi3ExitConfigurationMode", "the model has no structural parameters");
}

#define NO_CLOCKS(fn) REFUSE(fn, "the model has no clocks")

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    BEGIN("fmi3GetIntervalDecimal", ST_ANY);
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    BEGIN("fmi3GetIntervalFraction", ST_ANY);
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[])
{
    BEGIN("fmi3GetShiftDecimal", ST_ANY);
    (void)vr; (void)nvr; (void)shifts;
    NO_CLOCKS("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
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

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[])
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
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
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
    if (core_null_arg(inst, fn, "enterEventMode", enterEventMode) ||
        core_null_arg(inst, fn, "terminateSimulation", terminateSimulation))
        return fmi3Error;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

#define ME_DERIVATIVE_STATES (ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR)

static NOINLINE fmi3Status SetTime_checked(fmi3Instance c, fmi3Float64 time)
{
    BEGIN_("fmi3SetTime", ST_EVENT | ST_CONT, CORE_ME);
    return (fmi3Status)core_set_time(inst, "fmi3SetTime", time);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    glue_instance *inst = core_enter_fast(c, 3, ST_EVENT | ST_CONT, CORE_ME);
    if (!inst) return SetTime_checked(c, time);
    return (fmi3Status)core_set_time(inst, "fmi3SetTime", time);
}

static NOINLINE fmi3Status SetContinuousStates_checked(fmi3Instance c, const fmi3Float64 x[],
                                                       size_t nx)
{
    BEGIN_("fmi3SetContinuousStates", ST_CONT, CORE_ME);
    return (fmi3Status)core_set_continuous_states(inst, "fmi3SetContinuousStates", x, nx);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx)
{
    glue_instance *inst = core_enter_fast(c, 3, ST_CONT, CORE_ME);
    if (!inst) return SetContinuousStates_checked(c, x, nx);
    return (fmi3Status)core_set_continuous_states(inst, "fmi3SetContinuousStates", x, nx);
}

static NOINLINE fmi3Status GetContinuousStateDerivatives_checked(fmi3Instance c,
                                                                 fmi3Float64 derivatives[],
                                                                 size_t nx)
{
    BEGIN_("fmi3GetContinuousStateDerivatives", ME_DERIVATIVE_STATES, CORE_ME);
    return (fmi3Status)core_get_derivatives(inst, "fmi3GetContinuousStateDerivatives",
                                            derivatives, nx);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nx)
{
    glue_instance *inst = core_enter_fast(c, 3, ME_DERIVATIVE_STATES, CORE_ME);
    if (!inst) return GetContinuousStateDerivatives_checked(c, derivatives, nx);
    return (fmi3Status)core_get_derivatives(inst, "fmi3GetContinuousStateDerivatives",
                                            derivatives, nx);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t ni)
{
    const char *fn = "fmi3GetEventIndicators";
    BEGIN_ME(fn, ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    (void)eventIndicators;
    if (ni != 0)
        return (fmi3Status)core_fail(inst, fn, "nEventIndicators = %lu, but the model has none",
                                     (unsigned long)ni);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    BEGIN_ME("fmi3GetContinuousStates", ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    return (fmi3Status)core_get_continuous_states(inst, "fmi3GetContinuousStates", x, nx);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nx)
{
    BEGIN_ME("fmi3GetNominalsOfContinuousStates", ST_ANY);
    return (fmi3Status)core_get_nominals(inst, "fmi3GetNominalsOfContinuousStates", nominals, nx);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    const char *fn = "fmi3GetNumberOfEventIndicators";
    BEGIN(fn, ST_ANY);
    if (core_null_arg(inst, fn, "nEventIndicators", nEventIndicators)) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    const char *fn = "fmi3GetNumberOfContinuousStates";
    BEGIN(fn, ST_ANY);
    if (core_null_arg(inst, fn, "nContinuousStates", nContinuousStates)) return fmi3Error;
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
    const char *fn = "fmi3GetOutputDerivatives";
    BEGIN_CS(fn, ST_ANY);
    (void)orders; (void)values; (void)nValues;
    if (nvr == 0) return fmi3OK;
    REFUSE(fn, "value reference %u: output derivatives are not provided "
               "(maxOutputDerivativeOrder = 0)", vr ? vr[0] : 0u);
}

/* before an evaluation of the right-hand side at t inside fmi3DoStep: the importer sets the
 * inputs at t (not past the step's end: the integrator's first-step estimate may look there, and
 * then uses the inputs as set last; the FMU's time may precede currentCommunicationPoint by a
 * rounding error, reported as currentCommunicationPoint) */
static int intermediate_inputs(void *env, double t)
{
    instance_t *inst = (instance_t *)env;
    fmi3Boolean early_return = fmi3False;
    fmi3Float64 early_return_time = t;
    if (t > inst->step_end) return 0;
    if (t < inst->step_start) t = inst->step_start;
    inst->core.s.mstate = ST_INTERMEDIATE;
    inst->intermediate_update(inst->env, t, fmi3True, fmi3False, fmi3False, fmi3False,
                              &early_return, &early_return_time);
    inst->core.s.mstate = ST_STEP;
    return 0;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    instance_t *api = (instance_t *)c;
    dopri5_inputs inputs = {intermediate_inputs, c};
    double t_reached;
    int status;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_CS("fmi3DoStep", ST_STEP);
    api->step_start = currentCommunicationPoint;
    api->step_end = currentCommunicationPoint + communicationStepSize;
    status = core_do_step(inst, "fmi3DoStep", currentCommunicationPoint, communicationStepSize,
                          api->intermediate_update && api->any_intermediate_input ? &inputs : NULL,
                          &t_reached);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = inst->s.terminate_requested ? fmi3True : fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = t_reached;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    BEGIN("fmi3ActivateModelPartition", ST_ANY);
    (void)clockReference;
    (void)activationTime;
    REFUSE("fmi3ActivateModelPartition", "Scheduled Execution is not provided");
}
