/* glue_core.h: the core both FMI glues are thin layers over (fmu/fmi2/fmi2_glue.c,
 * fmu/fmi3/fmi3_glue.c).
 *
 * The core owns everything that does not depend on the FMI version: the machine states and
 * which calls they allow, the tolerance rule, the identity of instances and FMU states (magic,
 * FNV-1a 64 hash of the GUID / instantiation token, N, P, size of the core data), value
 * references, getters and setters with their checks (non-finite values refused, nothing
 * changed by a refused call), the integrator context (dopri5.c) and Co-Simulation step, the
 * Model Exchange functions, directional derivatives, and FMU states with their serialized form
 * and every check of it. An API file maps its FMI types onto these functions, allocates its
 * instance (whose first member is a glue_instance) and writes the log messages to its
 * logger (glue_instance.emit).
 *
 * Status codes are those of fmi2Status and fmi3Status (equal from OK to Fatal); interface types
 * those of fmi2Type (ME 0, CS 1).
 */
#ifndef PYSWEEP_GLUE_CORE_H
#define PYSWEEP_GLUE_CORE_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "dopri5.h" /* includes model.h; defines the hidden-visibility macros */

#if MODEL_N_STATES < 0 || MODEL_N_PARAMS < 0 || MODEL_N_INPUTS < 0 || MODEL_N_INPUTS > MODEL_N_PARAMS
#error "MODEL_N_STATES, MODEL_N_PARAMS must be >= 0 and 0 <= MODEL_N_INPUTS <= MODEL_N_PARAMS"
#endif
#ifndef MODEL_DEFAULT_TOLERANCE
#error "model_config.h must define MODEL_DEFAULT_TOLERANCE (the DefaultExperiment tolerance)"
#endif

PYSWEEP_HIDDEN_BEGIN

#define NX MODEL_N_STATES
#define NP MODEL_N_PARAMS
#define NY MODEL_N_OUTPUTS
#define NU MODEL_N_INPUTS
#define FIRST_INPUT (NP - NU) /* inputs are the last NU parameters */
#define VR_TIME_REF (2 * NX + NP + NY) /* FMI 3.0 only: the independent variable */
#define INPUTS_ALLOC (NU > 0 ? NU : 1)

#define DEFAULT_TOLERANCE (MODEL_DEFAULT_TOLERANCE)
#define MIN_TOLERANCE DOPRI5_MIN_TOL /* smaller requests are raised to this (warning) */
#define MAX_TOLERANCE DOPRI5_MAX_TOL /* larger requests are refused */

/* status codes (fmi2Status / fmi3Status) and interface types (fmi2Type) */
enum { CORE_OK = 0, CORE_WARNING = 1, CORE_DISCARD = 2, CORE_ERROR = 3, CORE_FATAL = 4,
       CORE_PENDING = 5 };
enum { CORE_ME = 0, CORE_CS = 1 };

/* machine states (one bit each; the FMI 2.0 names, FMI 3.0 calls ST_STEP "stepMode") */
enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,          /* initializationMode */
    ST_EVENT = 1 << 2,         /* ME eventMode */
    ST_CONT = 1 << 3,          /* ME continuousTimeMode */
    ST_STEP = 1 << 4,          /* CS stepComplete (FMI 2.0), stepMode (FMI 3.0) */
    ST_STEP_FAILED = 1 << 5,   /* FMI 2.0 CS stepFailed (after fmi2DoStep returned fmi2Discard) */
    ST_TERMINATED = 1 << 6,
    ST_ERROR = 1 << 7,
    ST_INTERMEDIATE = 1 << 8   /* FMI 3.0 CS intermediateUpdateMode (inside fmi3DoStep) */
};
#define ST_ANY                                                                              \
    (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_STEP_FAILED |            \
     ST_TERMINATED | ST_ERROR)
#define ST_GETTERS                                                                          \
    (ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)

/* log categories (for <LogCategories> in modelDescription.xml) */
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
#define LOG_MASK_ALL ((1u << LOG_N_CATEGORIES) - 1u)
/* enabled when loggingOn is false at instantiation */
#define LOG_MASK_DEFAULT                                                                    \
    ((1u << LOG_WARNING) | (1u << LOG_DISCARD) | (1u << LOG_ERROR) | (1u << LOG_FATAL))

/* Everything that determines future results; copied verbatim into FMU states. */
typedef struct {
    int mstate;
    int tolerance_defined;
    int stop_time_defined;
    int terminate_requested;
    int last_step_status; /* status of the last DoStep */
    double time;
    double start_time;
    double stop_time;
    double tolerance; /* as requested by the importer (if defined) */
    double rtol;      /* effective relative (= absolute) tolerance */
    double x[MODEL_STATES_ALLOC];
    double p[MODEL_PARAMS_ALLOC];
    int x_set[MODEL_STATES_ALLOC]; /* start value set explicitly (not recomputed from p) */
    dopri5_ctx ode;
    /* first and second time derivatives of the inputs for the next DoStep (FMI 2.0
     * fmi2SetRealInputDerivatives; zero: the input is held over the step) */
    double du[2][INPUTS_ALLOC];
} core_t;

/* First member of instances and FMU states: which model (and which layout) they belong to.
 * The same layout in every pysweep FMU of either FMI version, so it can be read from another
 * FMU's object. */
typedef struct {
    uint32_t magic;
    uint32_t n_states;
    uint32_t n_params;
    uint32_t type; /* CORE_ME, CORE_CS */
    uint64_t guid_hash;
    uint64_t core_size;
} identity_t;

typedef struct glue_instance glue_instance;

/* writes one (formatted) log message to the importer's logger */
typedef void (*glue_emit_fn)(glue_instance *inst, int status, const char *category,
                             const char *message);

struct glue_instance {
    identity_t id;
    int fmi_version; /* 2 or 3: magics, names in messages */
    char *name;
    void *(*alloc)(size_t n, size_t size); /* zeroed memory, like calloc */
    void (*release)(void *ptr);
    glue_emit_fn emit;
    int logging_on;
    unsigned log_mask;
    /* logging_on and logFmiCall (or logAll) enabled: every call goes through core_enter_checked,
     * which logs it (set with logging_on and log_mask, core_trace_calls) */
    int trace_calls;
    core_t s;
    /* cache of f(time, x, p), invalidated whenever time, x or p change */
    int dx_valid;
    double dx[MODEL_STATES_ALLOC];
    /* 1 if every input is settable (the model's tables, checked once at instantiation): then a
     * call that sets only inputs takes core_set_real's short path */
    int inputs_settable;
    /* during a DoStep with input derivatives: the inputs and the time the polynomial starts at */
    double u_base[INPUTS_ALLOC];
    double t_base;
};

typedef struct {
    identity_t id;
    core_t s;
} glue_snapshot;

#define core_fnv1a64 PYSWEEP_INTERNAL(core_fnv1a64)
#define core_registry PYSWEEP_INTERNAL(core_registry)
#define core_registry_probe PYSWEEP_INTERNAL(core_registry_probe)
#define core_begin_checked PYSWEEP_INTERNAL(core_begin_checked)
#define core_enter_checked PYSWEEP_INTERNAL(core_enter_checked)
#define core_log_enabled PYSWEEP_INTERNAL(core_log_enabled)
#define core_vlog PYSWEEP_INTERNAL(core_vlog)
#define core_log PYSWEEP_INTERNAL(core_log)
#define core_fail PYSWEEP_INTERNAL(core_fail)
#define core_refuse PYSWEEP_INTERNAL(core_refuse)
#define core_discard PYSWEEP_INTERNAL(core_discard)
#define core_null_arg PYSWEEP_INTERNAL(core_null_arg)
#define core_state_name PYSWEEP_INTERNAL(core_state_name)
#define core_guid_problem PYSWEEP_INTERNAL(core_guid_problem)
#define core_init PYSWEEP_INTERNAL(core_init)
#define core_free_instance PYSWEEP_INTERNAL(core_free_instance)
#define core_set_debug_logging PYSWEEP_INTERNAL(core_set_debug_logging)
#define core_setup_experiment PYSWEEP_INTERNAL(core_setup_experiment)
#define core_enter_initialization PYSWEEP_INTERNAL(core_enter_initialization)
#define core_exit_initialization PYSWEEP_INTERNAL(core_exit_initialization)
#define core_terminate PYSWEEP_INTERNAL(core_terminate)
#define core_reset PYSWEEP_INTERNAL(core_reset)
#define core_get_real PYSWEEP_INTERNAL(core_get_real)
#define core_set_real PYSWEEP_INTERNAL(core_set_real)
#define core_no_variables PYSWEEP_INTERNAL(core_no_variables)
#define core_directional_derivative PYSWEEP_INTERNAL(core_directional_derivative)
#define core_set_time PYSWEEP_INTERNAL(core_set_time)
#define core_set_continuous_states PYSWEEP_INTERNAL(core_set_continuous_states)
#define core_get_derivatives PYSWEEP_INTERNAL(core_get_derivatives)
#define core_get_continuous_states PYSWEEP_INTERNAL(core_get_continuous_states)
#define core_get_nominals PYSWEEP_INTERNAL(core_get_nominals)
#define core_do_step PYSWEEP_INTERNAL(core_do_step)
#define core_input_index PYSWEEP_INTERNAL(core_input_index)
#define core_set_input_derivatives PYSWEEP_INTERNAL(core_set_input_derivatives)
#define core_get_state PYSWEEP_INTERNAL(core_get_state)
#define core_set_state PYSWEEP_INTERNAL(core_set_state)
#define core_free_state PYSWEEP_INTERNAL(core_free_state)
#define core_serialized_size PYSWEEP_INTERNAL(core_serialized_size)
#define core_serialize PYSWEEP_INTERNAL(core_serialize)
#define core_deserialize PYSWEEP_INTERNAL(core_deserialize)

#if defined(__GNUC__)
#define PRINTF_LIKE(a, b) __attribute__((format(printf, a, b)))
#else
#define PRINTF_LIKE(a, b)
#endif

/* ---- identity and checks ----------------------------------------------------------------- */
/* (what every call does first is inline: the registry lookup and the state check) */

/* "PSI2"/"PSI3" (instances) and "PSS2"/"PSS3" (FMU states), little-endian */
#define INSTANCE_MAGIC(v) ((v) == 2 ? 0x32495350u : 0x33495350u)
#define SNAPSHOT_MAGIC(v) ((v) == 2 ? 0x32535350u : 0x33535350u)

uint64_t core_fnv1a64(const char *text);

/* computed once by the generator (model_config.h); checked against MODEL_GUID at instantiation */
#ifndef MODEL_GUID_HASH
#define MODEL_GUID_HASH core_fnv1a64(MODEL_GUID)
#endif

/* 1 if id is an object of this model with the given magic (the magic is compared first, so
 * nothing else is read from an object that is not a pysweep instance or state of this version) */
static inline int core_identity_ok(const identity_t *id, uint32_t magic)
{
    return id->magic == magic && id->n_states == (uint32_t)NX && id->n_params == (uint32_t)NP &&
           id->core_size == (uint64_t)sizeof(core_t) && id->guid_hash == MODEL_GUID_HASH;
}

/* The registry of live handles (glue_core.c): its first table and the lookup's fast path. */
#define REGISTRY_BITS 16
#define REGISTRY_SIZE (1u << REGISTRY_BITS)
#define SLOT_EMPTY ((uintptr_t)0)
enum { KIND_INSTANCE = 2, KIND_STATE = 3 }; /* low bits of an entry: handles are 8-aligned */
#if defined(__GNUC__)
#define SLOT_LOAD(slot) __atomic_load_n((slot), __ATOMIC_ACQUIRE)
#else
#define SLOT_LOAD(slot) (*(volatile uintptr_t *)(slot))
#endif

#ifndef PYSWEEP_NO_HANDLE_REGISTRY
extern uintptr_t core_registry[REGISTRY_SIZE];
/* 1 if entry is registered, after its home slot held something else */
int core_registry_probe(uintptr_t entry, unsigned home);

static inline unsigned core_registry_home(const void *handle)
{
    return (unsigned)(((uint64_t)(uintptr_t)handle * 0x9E3779B97F4A7C15ull) >> (64 - REGISTRY_BITS));
}

static inline int core_registry_has(const void *handle, int kind)
{
    const uintptr_t entry = (uintptr_t)handle | (uintptr_t)kind;
    const unsigned home = core_registry_home(handle);
    const uintptr_t v = SLOT_LOAD(&core_registry[home]);
    if (v == entry) return 1; /* the usual case: one load */
    return v != SLOT_EMPTY && core_registry_probe(entry, home);
}
#endif

/* The instance c, or NULL if c is not an instance of this FMU (FMI version fmi_version). */
static inline glue_instance *core_instance_of(void *c, int fmi_version)
{
    glue_instance *inst = (glue_instance *)c;
#ifndef PYSWEEP_NO_HANDLE_REGISTRY
    /* A live instance entry of this FMU's registry was made by core_init of this FMU: its
     * identity (model, FMI version, layout) needs no second look, and nothing is read from a
     * handle that is not one. */
    (void)fmi_version;
    return inst && core_registry_has(inst, KIND_INSTANCE) ? inst : NULL;
#else
    return inst && core_identity_ok(&inst->id, INSTANCE_MAGIC(fmi_version)) ? inst : NULL;
#endif
}

/* NULL if guid is this FMU's GUID (instantiation token), else what is wrong (static text) */
const char *core_guid_problem(const char *guid);

const char *core_state_name(const glue_instance *inst, int mstate);

/* 1 if the call is refused (logged, error state entered): wrong interface type (type >= 0) or
 * a machine state outside mask; logs the call under logFmiCall. */
int core_begin_checked(glue_instance *inst, const char *fn, int mask, int type);
/* the states only Model Exchange instances can be in (a Co-Simulation instance never enters
 * them: core_set_state refuses a state of the other interface type, core_problem one whose
 * machine state is not of the instance's type) */
#define ST_ME_ONLY (ST_EVENT | ST_CONT)
/* core_enter's full path: the registry's probe past the home slot (or the identity check), then
 * core_begin_checked (logging, interface type, machine state) */
glue_instance *core_enter_checked(void *c, int fmi_version, const char *fn, int mask, int type);
/* The usual call's check, inline: the instance c if it is in its home slot of the registry (a
 * live instance of this FMU), in a machine state of mask, of interface type type (< 0: either)
 * and calls are not traced; else NULL, and core_enter_checked decides. One multiply and four
 * loads; nothing is read from c before the registry has it. */
static inline glue_instance *core_enter_fast(void *c, int fmi_version, int mask, int type)
{
    glue_instance *inst = (glue_instance *)c;
#ifndef PYSWEEP_NO_HANDLE_REGISTRY
    (void)fmi_version; /* a live instance entry was made by core_init of this FMU */
    if (inst &&
        SLOT_LOAD(&core_registry[core_registry_home(inst)]) == ((uintptr_t)inst | KIND_INSTANCE) &&
#else
    if (inst && core_identity_ok(&inst->id, INSTANCE_MAGIC(fmi_version)) &&
#endif
        (inst->s.mstate & mask) && !inst->trace_calls &&
        (type < 0 || (mask & ~ST_ME_ONLY) == 0 || inst->id.type == (uint32_t)type))
        return inst;
    return NULL;
}

/* What every function that takes an instance does first: the instance c if it is a live
 * instance of this FMU in a machine state of mask and of interface type type (< 0: either),
 * else NULL (refused: logged, the error state entered as core_begin_checked says). */
static inline glue_instance *core_enter(void *c, int fmi_version, const char *fn, int mask,
                                         int type)
{
    glue_instance *inst = core_enter_fast(c, fmi_version, mask, type);
    return inst ? inst : core_enter_checked(c, fmi_version, fn, mask, type);
}

/* 1 (logged, error state entered) if ptr is NULL */
int core_null_arg(glue_instance *inst, const char *fn, const char *arg, const void *ptr);

/* ---- logging ----------------------------------------------------------------------------- */

int core_log_enabled(const glue_instance *inst, int status, int cat);
void core_vlog(glue_instance *inst, int status, int cat, const char *fn, const char *fmt,
               va_list ap);
void core_log(glue_instance *inst, int status, int cat, const char *fn, const char *fmt, ...)
    PRINTF_LIKE(5, 6);
/* log an error, enter the error state, CORE_ERROR */
int core_fail(glue_instance *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
/* log an error, change nothing (a refused request), CORE_ERROR */
int core_refuse(glue_instance *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);
/* log a discard (no change of state), CORE_DISCARD */
int core_discard(glue_instance *inst, const char *fn, const char *fmt, ...) PRINTF_LIKE(3, 4);

/* ---- life cycle -------------------------------------------------------------------------- */

/* Initialise an instance the API file allocated (zeroed, with alloc) and filled in (alloc,
 * release, emit and its own members): identity, name, defaults. 0 on success, else 1 with what
 * failed in why (the caller logs it and frees inst). */
int core_init(glue_instance *inst, int fmi_version, int type, const char *name, int logging_on,
              char *why, size_t n);
void core_free_instance(glue_instance *inst, const char *fn);
int core_set_debug_logging(glue_instance *inst, const char *fn, int logging_on,
                           size_t n_categories, const char *const categories[]);
/* the tolerance rule: (0, 0.1], below 1e-14 raised to 1e-14 (warning); start and stop time */
int core_setup_experiment(glue_instance *inst, const char *fn, int tolerance_defined,
                          double tolerance, double start_time, int stop_time_defined,
                          double stop_time);
void core_enter_initialization(glue_instance *inst);
int core_exit_initialization(glue_instance *inst, const char *fn);
void core_terminate(glue_instance *inst, const char *fn);
void core_reset(glue_instance *inst);

/* ---- values ------------------------------------------------------------------------------ */

int core_get_real(glue_instance *inst, const char *fn, const uint32_t vr[], size_t nvr,
                  double value[]);
int core_set_real(glue_instance *inst, const char *fn, const uint32_t vr[], size_t nvr,
                  const double value[]);
/* the model has no variables of this type */
int core_no_variables(glue_instance *inst, const char *fn, const char *type,
                      const uint32_t vr[], size_t nvr, const void *value);
int core_directional_derivative(glue_instance *inst, const char *fn, const uint32_t unknown[],
                                size_t n_unknown, const uint32_t known[], size_t n_known,
                                const double seed[], double out[]);

/* ---- Model Exchange ---------------------------------------------------------------------- */

int core_set_time(glue_instance *inst, const char *fn, double time);
int core_set_continuous_states(glue_instance *inst, const char *fn, const double x[], size_t nx);
int core_get_derivatives(glue_instance *inst, const char *fn, double dx[], size_t nx);
int core_get_continuous_states(glue_instance *inst, const char *fn, double x[], size_t nx);
int core_get_nominals(glue_instance *inst, const char *fn, double nominals[], size_t nx);

/* ---- Co-Simulation ----------------------------------------------------------------------- */

/* Integrate from the FMU time (= current, within rounding) to current + step. CORE_OK;
 * CORE_DISCARD if the integrator failed (time = the last accepted time, terminate requested);
 * CORE_ERROR (error state) for bad arguments. *t_reached (may be NULL) is the FMU time after the
 * call. The machine state is left to the caller.
 *
 * The inputs: with inputs != NULL (FMI 3.0 intermediate update) they are updated by it before
 * every evaluation of the right-hand side; else, if input derivatives were set
 * (core_set_input_derivatives), they follow u(t) = u + u'(t - t0) + u''(t - t0)^2 / 2 over the
 * step, end at u(t1) and the derivatives are consumed (zero again); else they are held. */
int core_do_step(glue_instance *inst, const char *fn, double current, double step,
                 const dopri5_inputs *inputs, double *t_reached);

/* the index k (0 <= k < NU) of the input with value reference vr, or -1 */
int core_input_index(const glue_instance *inst, uint32_t vr);

/* FMI 2.0 fmi2SetRealInputDerivatives: orders 1 and 2 of inputs, finite values */
int core_set_input_derivatives(glue_instance *inst, const char *fn, const uint32_t vr[],
                               size_t nvr, const int order[], const double value[]);

/* ---- FMU states -------------------------------------------------------------------------- */

int core_get_state(glue_instance *inst, const char *fn, void **state);
int core_set_state(glue_instance *inst, const char *fn, void *state);
int core_free_state(glue_instance *inst, const char *fn, void **state);
int core_serialized_size(glue_instance *inst, const char *fn, void *state, size_t *size);
int core_serialize(glue_instance *inst, const char *fn, void *state, unsigned char *buf,
                   size_t size);
int core_deserialize(glue_instance *inst, const char *fn, const unsigned char *buf, size_t size,
                     void **state);

PYSWEEP_HIDDEN_END

#endif
