/* fmi2_glue.c: the FMI 2.0 Model Exchange + Co-Simulation API over the glue core.
 *
 * One shared object serves both interface types (chosen by fmuType in fmi2Instantiate).
 * The model is a pure ODE dx/dt = f(t, x, p) without events or Integer/Boolean/String
 * variables; value references: see model.h. Everything the FMI 2.0 and 3.0 glues share (state
 * machine, tolerance rule, identity, checks, integrator, FMU states and their serialized form)
 * is in glue_core.c; this file maps the FMI 2.0 functions onto it and owns what only FMI 2.0
 * has: the importer's memory callbacks and printf-style logger, the stepFailed state and the
 * fmi2Get*Status functions.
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
 * -fvisibility=hidden).
 *
 * Input interpolation (canInterpolateInputs="true" if the model has inputs):
 * fmi2SetRealInputDerivatives takes the first and second time derivatives of inputs; the next
 * fmi2DoStep integrates with u(t) = u + u'(t - t0) + u''(t - t0)^2 / 2, after it the input is
 * u(t1) and its derivatives are zero again (set them before every step they are meant for).
 *
 * Directional derivatives (providesDirectionalDerivative="true"): d(der(x))/d(x) and
 * d(der(x))/d(u) for the inputs u, by central differences of the right-hand side; any other
 * unknown or known (e.g. a parameter) is refused with fmi2Error without entering the error state.
 */
#include <string.h>

#include "fmi2Functions.h"

#include "glue_core.h"

typedef struct {
    glue_instance core; /* first member: the core's view of the instance */
    fmi2CallbackFunctions cb;
} instance_t;

/* the logger may treat the message as a printf format: escape '%' */
static void emit(glue_instance *core, int status, const char *category, const char *message)
{
    instance_t *inst = (instance_t *)core;
    char esc[2048];
    size_t i, j = 0;
    if (!inst->cb.logger) return;
    for (i = 0; message[i] != '\0' && j + 2 < sizeof(esc); i++) {
        if (message[i] == '%') esc[j++] = '%';
        esc[j++] = message[i];
    }
    esc[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, core->name ? core->name : "?",
                    (fmi2Status)status, category, esc);
}

#define BEGIN_(fn, mask, type)                                                              \
    glue_instance *inst = core_enter(c, 2, fn, mask, type);                                 \
    if (!inst) return fmi2Error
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

/* ------------------------------------------------------------------------------------ */
/* common functions                                                                       */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    BEGIN("fmi2SetDebugLogging", ST_ANY);
    return (fmi2Status)core_set_debug_logging(inst, "fmi2SetDebugLogging", loggingOn,
                                              nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    instance_t *inst;
    const char *name = instanceName ? instanceName : "?";
    const char *problem;
    char why[256];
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
    problem = core_guid_problem(fmuGUID);
    if (problem)
        INSTANTIATE_ERROR("fmi2Instantiate: %s (got %s, expected %s)", problem,
                          fmuGUID ? fmuGUID : "(null)", MODEL_GUID);

    inst = (instance_t *)functions->allocateMemory(1, sizeof(instance_t));
    if (!inst) INSTANTIATE_ERROR("fmi2Instantiate: out of memory");
    memset(inst, 0, sizeof(*inst));
    inst->cb = *functions;
    inst->core.alloc = functions->allocateMemory;
    inst->core.release = functions->freeMemory;
    inst->core.emit = emit;
    if (core_init(&inst->core, 2, fmuType == fmi2ModelExchange ? CORE_ME : CORE_CS, instanceName,
                  loggingOn, why, sizeof(why))) {
        functions->freeMemory(inst);
        INSTANTIATE_ERROR("fmi2Instantiate: %s", why);
    }
#undef INSTANTIATE_ERROR
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    glue_instance *inst = core_instance_of(c, 2);
    if (inst) core_free_instance(inst, "fmi2FreeInstance");
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN("fmi2SetupExperiment", ST_INSTANTIATED);
    return (fmi2Status)core_setup_experiment(inst, "fmi2SetupExperiment", toleranceDefined,
                                             tolerance, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN("fmi2EnterInitializationMode", ST_INSTANTIATED);
    core_enter_initialization(inst);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BEGIN("fmi2ExitInitializationMode", ST_INIT);
    return (fmi2Status)core_exit_initialization(inst, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN("fmi2Terminate", ST_EVENT | ST_CONT | ST_STEP | ST_STEP_FAILED);
    core_terminate(inst, "fmi2Terminate");
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN("fmi2Reset", ST_ANY);
    core_reset(inst);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------ */
/* getters and setters                                                                    */

#define SET_REAL_STATES (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP)

static NOINLINE fmi2Status GetReal_checked(fmi2Component c, const fmi2ValueReference vr[],
                                           size_t nvr, fmi2Real value[])
{
    BEGIN_("fmi2GetReal", ST_GETTERS, -1);
    return (fmi2Status)core_get_real(inst, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    glue_instance *inst = core_enter_fast(c, 2, ST_GETTERS, -1);
    if (!inst) return GetReal_checked(c, vr, nvr, value);
    return (fmi2Status)core_get_real(inst, "fmi2GetReal", vr, nvr, value);
}

static NOINLINE fmi2Status SetReal_checked(fmi2Component c, const fmi2ValueReference vr[],
                                           size_t nvr, const fmi2Real value[])
{
    BEGIN_("fmi2SetReal", SET_REAL_STATES, -1);
    return (fmi2Status)core_set_real(inst, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    glue_instance *inst = core_enter_fast(c, 2, SET_REAL_STATES, -1);
    if (!inst) return SetReal_checked(c, vr, nvr, value);
    return (fmi2Status)core_set_real(inst, "fmi2SetReal", vr, nvr, value);
}

#define SET_NON_REAL_STATES (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_STEP)
#define NO_VARIABLES(NAME, TYPE, MASK, vr, nvr, value)                                      \
    BEGIN("fmi2" NAME, MASK);                                                               \
    return (fmi2Status)core_no_variables(inst, "fmi2" NAME, TYPE, vr, nvr, (const void *)value)

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    NO_VARIABLES("GetInteger", "Integer", ST_GETTERS, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    NO_VARIABLES("GetBoolean", "Boolean", ST_GETTERS, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    NO_VARIABLES("GetString", "String", ST_GETTERS, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    NO_VARIABLES("SetInteger", "Integer", SET_NON_REAL_STATES, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    NO_VARIABLES("SetBoolean", "Boolean", SET_NON_REAL_STATES, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    NO_VARIABLES("SetString", "String", SET_NON_REAL_STATES, vr, nvr, value);
}

/* ------------------------------------------------------------------------------------ */
/* FMU state                                                                              */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2GetFMUstate", ST_ANY);
    return (fmi2Status)core_get_state(inst, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    BEGIN("fmi2SetFMUstate", ST_ANY);
    return (fmi2Status)core_set_state(inst, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2FreeFMUstate", ST_ANY);
    return (fmi2Status)core_free_state(inst, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", ST_ANY);
    return (fmi2Status)core_serialized_size(inst, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    BEGIN("fmi2SerializeFMUstate", ST_ANY);
    return (fmi2Status)core_serialize(inst, "fmi2SerializeFMUstate", FMUstate,
                                      (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2DeSerializeFMUstate", ST_ANY);
    return (fmi2Status)core_deserialize(inst, "fmi2DeSerializeFMUstate",
                                        (const unsigned char *)serializedState, size, FMUstate);
}

/* ------------------------------------------------------------------------------------ */
/* directional derivatives                                                               */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    BEGIN("fmi2GetDirectionalDerivative", ST_GETTERS);
    return (fmi2Status)core_directional_derivative(inst, "fmi2GetDirectionalDerivative",
                                                   vUnknown_ref, nUnknown, vKnown_ref, nKnown,
                                                   dvKnown, dvUnknown);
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
    if (core_null_arg(inst, fn, "fmi2eventInfo", fmi2eventInfo)) return fmi2Error;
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
    if (core_null_arg(inst, fn, "enterEventMode", enterEventMode) ||
        core_null_arg(inst, fn, "terminateSimulation", terminateSimulation))
        return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

#define ME_DERIVATIVE_STATES (ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR)

static NOINLINE fmi2Status SetTime_checked(fmi2Component c, fmi2Real time)
{
    BEGIN_("fmi2SetTime", ST_EVENT | ST_CONT, CORE_ME);
    return (fmi2Status)core_set_time(inst, "fmi2SetTime", time);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    glue_instance *inst = core_enter_fast(c, 2, ST_EVENT | ST_CONT, CORE_ME);
    if (!inst) return SetTime_checked(c, time);
    return (fmi2Status)core_set_time(inst, "fmi2SetTime", time);
}

static NOINLINE fmi2Status SetContinuousStates_checked(fmi2Component c, const fmi2Real x[],
                                                       size_t nx)
{
    BEGIN_("fmi2SetContinuousStates", ST_CONT, CORE_ME);
    return (fmi2Status)core_set_continuous_states(inst, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    glue_instance *inst = core_enter_fast(c, 2, ST_CONT, CORE_ME);
    if (!inst) return SetContinuousStates_checked(c, x, nx);
    return (fmi2Status)core_set_continuous_states(inst, "fmi2SetContinuousStates", x, nx);
}

static NOINLINE fmi2Status GetDerivatives_checked(fmi2Component c, fmi2Real derivatives[],
                                                  size_t nx)
{
    BEGIN_("fmi2GetDerivatives", ME_DERIVATIVE_STATES, CORE_ME);
    return (fmi2Status)core_get_derivatives(inst, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    glue_instance *inst = core_enter_fast(c, 2, ME_DERIVATIVE_STATES, CORE_ME);
    if (!inst) return GetDerivatives_checked(c, derivatives, nx);
    return (fmi2Status)core_get_derivatives(inst, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    const char *fn = "fmi2GetEventIndicators";
    (void)eventIndicators;
    BEGIN_ME(fn, ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    if (ni != 0)
        return (fmi2Status)core_fail(inst, fn, "ni = %lu, but the model has no event indicators",
                                     (unsigned long)ni);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    BEGIN_ME("fmi2GetContinuousStates", ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    return (fmi2Status)core_get_continuous_states(inst, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    BEGIN_ME("fmi2GetNominalsOfContinuousStates",
             ST_INSTANTIATED | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR);
    return (fmi2Status)core_get_nominals(inst, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

/* ------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                          */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    const char *fn = "fmi2SetRealInputDerivatives";
    BEGIN_CS(fn, ST_INSTANTIATED | ST_INIT | ST_STEP);
    return (fmi2Status)core_set_input_derivatives(inst, fn, vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    const char *fn = "fmi2GetRealOutputDerivatives";
    (void)order;
    (void)value;
    BEGIN_CS(fn, ST_STEP | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR);
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)core_fail(inst, fn,
                                 "value reference %u: output derivatives are not provided "
                                 "(MaxOutputDerivativeOrder = 0)",
                                 vr ? vr[0] : 0u);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    int status;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_CS("fmi2DoStep", ST_STEP);
    status = core_do_step(inst, "fmi2DoStep", currentCommunicationPoint, communicationStepSize,
                          NULL, NULL);
    if (status == CORE_DISCARD) inst->s.mstate = ST_STEP_FAILED;
    return (fmi2Status)status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    const char *fn = "fmi2CancelStep";
    BEGIN_CS(fn, ST_ANY);
    return (fmi2Status)core_fail(
        inst, fn, "not supported: fmi2DoStep is synchronous and never returns fmi2Pending");
}

#define ST_STATUS (ST_STEP | ST_STEP_FAILED | ST_TERMINATED)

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

#define STATUS_BEGIN(fn)                                                                    \
    BEGIN_CS(fn, ST_STATUS);                                                                \
    if (core_null_arg(inst, fn, "value", value)) return fmi2Error
#define NOT_PROVIDED(fn, s)                                                                 \
    (fmi2Status) core_discard(inst, fn, "status kind %s is not provided", status_kind_name(s))

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    STATUS_BEGIN("fmi2GetStatus");
    if (s == fmi2DoStepStatus) {
        *value = (fmi2Status)inst->s.last_step_status;
        return fmi2OK;
    }
    return NOT_PROVIDED("fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    STATUS_BEGIN("fmi2GetRealStatus");
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.time;
        return fmi2OK;
    }
    return NOT_PROVIDED("fmi2GetRealStatus", s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    STATUS_BEGIN("fmi2GetIntegerStatus");
    return NOT_PROVIDED("fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    STATUS_BEGIN("fmi2GetBooleanStatus");
    if (s == fmi2Terminated) {
        *value = inst->s.terminate_requested ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return NOT_PROVIDED("fmi2GetBooleanStatus", s);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    STATUS_BEGIN("fmi2GetStringStatus");
    return (fmi2Status)core_discard(inst, "fmi2GetStringStatus",
                                    "status kind %s is not provided (no asynchronous steps)",
                                    status_kind_name(s));
}
