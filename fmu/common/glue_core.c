/* glue_core.c: the FMI-version-independent core of the glue, see glue_core.h.
 *
 * Co-Simulation integrates with the adaptive Dormand-Prince 5(4) method (dopri5.c); the step
 * size and the FSAL derivative carry over between DoStep calls. The relative tolerance comes
 * from the importer (fmi2SetupExperiment, fmi3EnterInitializationMode), default
 * MODEL_DEFAULT_TOLERANCE (the DefaultExperiment tolerance of modelDescription.xml); atol = rtol.
 * Admissible tolerances: (0, 0.1]; below 1e-14 the FMU uses 1e-14 (with a warning); 0, > 0.1 or
 * non-finite: refused.
 *
 * Identity: instances and FMU states start with a header (magic, FNV-1a 64 hash of the GUID,
 * N, P and the size of the core data). Every function that takes an instance or an FMU state
 * checks it, so that an instance or state of another pysweep FMU in the same process is refused
 * instead of being read with the wrong layout. De-serialised states are checked field by field
 * (finite times, states and parameters, admissible integrator settings such as a bounded
 * max_steps) before they are accepted.
 *
 * Non-finite values are refused with a log message naming the variable (parameters, inputs,
 * start values, continuous states, time, tolerance, seeds of directional derivatives); a refused
 * call changes nothing and does not enter the error state.
 *
 * All instance data lives in memory from the importer's allocator (FMI 2.0) or calloc (FMI 3.0);
 * there are no mutable globals, so any number of instances can coexist.
 */
#include "glue_core.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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


static const char *const log_category_names[LOG_N_CATEGORIES] = {
    "logEvents",  "logStatusWarning", "logStatusDiscard", "logStatusError",
    "logStatusFatal", "logFmiCall",    "logIntegrator",    "logAll"};

#define TYPE_NAME(t) ((t) == CORE_ME ? "Model Exchange" : "Co-Simulation")
#define FMI_NAME(inst, name) ((inst)->fmi_version == 2 ? "fmi2" name : "fmi3" name)

/* ------------------------------------------------------------------------------------ */
/* identity                                                                               */

/* FNV-1a (64 bit) */
uint64_t core_fnv1a64(const char *text)
{
    uint64_t h = 14695981039346656037u;
    for (; *text; text++) {
        h ^= (unsigned char)*text;
        h *= 1099511628211u;
    }
    return h;
}


static identity_t model_identity(uint32_t magic, int type)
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


/* ------------------------------------------------------------------------------------ */
/* the registry of live handles                                                           */

/* Every instance and FMU state this FMU hands out is entered here when it is made and removed
 * before it is freed; every function looks a handle up before it reads anything from it. A freed
 * handle (use after free, double free) or anything that is not one of this FMU's handles is
 * refused without touching its memory. (A handle whose memory the allocator has since given to a
 * new object of the same kind is that object: pointers cannot tell them apart.)
 *
 * Open addressing, at most REGISTRY_PROBES slots from a handle's hash position: a lookup costs
 * one multiply and, almost always, one load. Slots hold 0 (empty), 1 (a removed entry) or the
 * handle's address with its kind in the low bits; a slot never becomes empty again, so an empty
 * slot ends every search. The first table is static; when a handle's window in it is full of
 * live handles (about 50 000 of them: an importer that never frees its FMU states) the handle
 * goes into a further table of the same size, from calloc, kept for the life of the process (at
 * most REGISTRY_TABLES). Lookups are lock-free and inserts and removals atomic (GCC/Clang
 * __atomic builtins), so instances may be used from different threads; with other compilers the
 * tables are plain memory (make and free handles from one thread at a time).
 * -DPYSWEEP_NO_HANDLE_REGISTRY compiles it out (to measure its cost). */
#define REGISTRY_PROBES 64
#define REGISTRY_TABLES 32 /* up to ~1.6 million live handles */
#define SLOT_REMOVED ((uintptr_t)1)

#ifndef PYSWEEP_NO_HANDLE_REGISTRY
uintptr_t core_registry[REGISTRY_SIZE];
#define registry core_registry
static uintptr_t *more_tables[REGISTRY_TABLES]; /* [0] unused: the static table */

#if defined(__GNUC__)
#define TABLE_LOAD(ptr) __atomic_load_n((ptr), __ATOMIC_ACQUIRE)
static int slot_cas(uintptr_t *slot, uintptr_t expected, uintptr_t desired)
{
    return __atomic_compare_exchange_n(slot, &expected, desired, 0, __ATOMIC_ACQ_REL,
                                       __ATOMIC_ACQUIRE);
}
static int table_cas(uintptr_t **ptr, uintptr_t *desired)
{
    uintptr_t *expected = NULL;
    return __atomic_compare_exchange_n(ptr, &expected, desired, 0, __ATOMIC_ACQ_REL,
                                       __ATOMIC_ACQUIRE);
}
#else
#define TABLE_LOAD(ptr) (*(uintptr_t *volatile *)(ptr))
static int slot_cas(uintptr_t *slot, uintptr_t expected, uintptr_t desired)
{
    if (*slot != expected) return 0;
    *slot = desired;
    return 1;
}
static int table_cas(uintptr_t **ptr, uintptr_t *desired)
{
    if (*ptr) return 0;
    *ptr = desired;
    return 1;
}
#endif

#define registry_home core_registry_home

/* table k (NULL if not made yet) */
static uintptr_t *registry_table(unsigned k) { return k == 0 ? registry : TABLE_LOAD(&more_tables[k]); }

/* the slot holding entry (NULL if none); with first_probed, the static table's home slot has
 * been looked at already */
static uintptr_t *registry_find(uintptr_t entry, unsigned home, int first_probed)
{
    unsigned k, i;
    for (k = 0; k < REGISTRY_TABLES; k++) {
        uintptr_t *table = registry_table(k);
        if (!table) return NULL;
        for (i = (k == 0 && first_probed) ? 1 : 0; i < REGISTRY_PROBES; i++) {
            uintptr_t *slot = &table[(home + i) & (REGISTRY_SIZE - 1)];
            uintptr_t v = SLOT_LOAD(slot);
            if (v == entry) return slot;
            if (v == SLOT_EMPTY) return NULL; /* the window was never full: not in a later table */
        }
    }
    return NULL;
}

int core_registry_probe(uintptr_t entry, unsigned home)
{
    return registry_find(entry, home, 1) != NULL;
}
#define registry_has core_registry_has

/* 1 if entered, 0 if every table is full there (or the handle is not 8-byte aligned) */
static int registry_add(const void *handle, int kind)
{
    const uintptr_t entry = (uintptr_t)handle | (uintptr_t)kind;
    unsigned k, i, home = registry_home(handle);
    if (((uintptr_t)handle & 7u) != 0) return 0; /* cannot carry the kind (never from malloc) */
    for (k = 0; k < REGISTRY_TABLES; k++) {
        uintptr_t *table = registry_table(k);
        if (!table) { /* the windows of the tables before are full: a new table */
            uintptr_t *fresh = (uintptr_t *)calloc(REGISTRY_SIZE, sizeof(uintptr_t));
            if (!fresh) return 0;
            if (!table_cas(&more_tables[k], fresh)) free(fresh); /* another thread made it */
            table = registry_table(k);
        }
        for (i = 0; i < REGISTRY_PROBES; i++) {
            uintptr_t *slot = &table[(home + i) & (REGISTRY_SIZE - 1)];
            uintptr_t v = SLOT_LOAD(slot);
            while ((v == SLOT_EMPTY || v == SLOT_REMOVED) && !slot_cas(slot, v, entry))
                v = SLOT_LOAD(slot); /* another thread took or freed the slot: look again */
            if (v == SLOT_EMPTY || v == SLOT_REMOVED) return 1;
        }
    }
    return 0;
}

#if defined(__GNUC__)
/* the tables from calloc go when the shared object is unloaded (no handle of it can be used then) */
__attribute__((destructor)) static void registry_release(void)
{
    unsigned k;
    for (k = 1; k < REGISTRY_TABLES; k++) {
        free(more_tables[k]);
        more_tables[k] = NULL;
    }
}
#endif

/* 1 if the handle was live and is now removed (only one of two racing removals succeeds) */
static int registry_remove(const void *handle, int kind)
{
    const uintptr_t entry = (uintptr_t)handle | (uintptr_t)kind;
    uintptr_t *slot = registry_find(entry, registry_home(handle), 0);
    return slot && slot_cas(slot, entry, SLOT_REMOVED);
}
#else
#define registry_has(handle, kind) 1
#define registry_add(handle, kind) 1
#define registry_remove(handle, kind) 1
#endif

static glue_snapshot *snapshot_for(const glue_instance *inst, void *state)
{
    glue_snapshot *snap = (glue_snapshot *)state;
    if (!snap || !registry_has(snap, KIND_STATE)) return NULL;
    return core_identity_ok(&snap->id, SNAPSHOT_MAGIC(inst->fmi_version)) ? snap : NULL;
}

/* a new FMU state: registered, or released and NULL if the registry is full */
static glue_snapshot *new_snapshot(glue_instance *inst, const char *fn)
{
    glue_snapshot *snap = (glue_snapshot *)inst->alloc(1, sizeof(glue_snapshot));
    if (!snap) {
        core_fail(inst, fn, "out of memory");
        return NULL;
    }
    if (!registry_add(snap, KIND_STATE)) {
        inst->release(snap);
        core_refuse(inst, fn, "cannot register the new FMU state: the handle registry is full "
                    "(too many live instances and FMU states in this process: free those no "
                    "longer needed) or the memory is not 8-byte aligned");
        return NULL;
    }
    return snap;
}

const char *core_guid_problem(const char *guid)
{
    if (MODEL_GUID_HASH != core_fnv1a64(MODEL_GUID))
        return "MODEL_GUID_HASH in model_config.h does not match MODEL_GUID (regenerate the "
               "sources)";
    if (!guid || strcmp(guid, MODEL_GUID) != 0) return "wrong GUID";
    return NULL;
}

/* ------------------------------------------------------------------------------------ */
/* logging                                                                               */

int core_log_enabled(const glue_instance *inst, int status, int cat)
{
    if (!inst->emit) return 0;
    if (!(inst->log_mask & ((1u << cat) | (1u << LOG_ALL)))) return 0;
    return inst->logging_on || status != CORE_OK;
}

void core_vlog(glue_instance *inst, int status, int cat, const char *fn, const char *fmt,
               va_list ap)
{
    char buf[1024];
    int n = 0;
    if (!core_log_enabled(inst, status, cat)) return;
    if (fn) n = snprintf(buf, sizeof(buf), "%s: ", fn);
    if (n < 0) n = 0;
    if ((size_t)n < sizeof(buf)) vsnprintf(buf + n, sizeof(buf) - (size_t)n, fmt, ap);
    inst->emit(inst, status, log_category_names[cat], buf);
}

void core_log(glue_instance *inst, int status, int cat, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    core_vlog(inst, status, cat, fn, fmt, ap);
    va_end(ap);
}

int core_fail(glue_instance *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    core_vlog(inst, CORE_ERROR, LOG_ERROR, fn, fmt, ap);
    va_end(ap);
    inst->s.mstate = ST_ERROR;
    return CORE_ERROR;
}

int core_discard(glue_instance *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    core_vlog(inst, CORE_DISCARD, LOG_DISCARD, fn, fmt, ap);
    va_end(ap);
    return CORE_DISCARD;
}

int core_refuse(glue_instance *inst, const char *fn, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    core_vlog(inst, CORE_ERROR, LOG_ERROR, fn, fmt, ap);
    va_end(ap);
    return CORE_ERROR;
}

/* ------------------------------------------------------------------------------------ */
/* common checks                                                                          */

const char *core_state_name(const glue_instance *inst, int s)
{
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initializationMode";
    case ST_EVENT: return "eventMode";
    case ST_CONT: return "continuousTimeMode";
    case ST_STEP: return inst->fmi_version == 2 ? "stepComplete" : "stepMode";
    case ST_STEP_FAILED: return "stepFailed";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    case ST_INTERMEDIATE: return "intermediateUpdateMode";
    default: return "invalid";
    }
}

int core_begin_checked(glue_instance *inst, const char *fn, int mask, int type)
{
    if (core_log_enabled(inst, CORE_OK, LOG_FMI_CALL))
        core_log(inst, CORE_OK, LOG_FMI_CALL, fn, "called in state %s",
                 core_state_name(inst, inst->s.mstate));
    if (type >= 0 && inst->id.type != (uint32_t)type) {
        core_fail(inst, fn, "only available for %s instances", TYPE_NAME(type));
        return 1;
    }
    if (inst->s.mstate & mask) return 0;
    if (inst->s.mstate == ST_INTERMEDIATE) /* inside DoStep's callback: refused, the step goes on */
        core_refuse(inst, fn, "illegal call in state %s", core_state_name(inst, inst->s.mstate));
    else
        core_fail(inst, fn, "illegal call in state %s", core_state_name(inst, inst->s.mstate));
    return 1;
}

glue_instance *core_enter_checked(void *c, int fmi_version, const char *fn, int mask, int type)
{
    glue_instance *inst = core_instance_of(c, fmi_version);
    if (!inst || core_begin_checked(inst, fn, mask, type)) return NULL;
    return inst;
}

/* trace_calls from logging_on and log_mask (after either changed) */
static void core_trace_calls(glue_instance *inst)
{
    inst->trace_calls =
        inst->logging_on && (inst->log_mask & ((1u << LOG_FMI_CALL) | (1u << LOG_ALL))) ? 1 : 0;
}

int core_null_arg(glue_instance *inst, const char *fn, const char *arg, const void *ptr)
{
    if (ptr) return 0;
    core_fail(inst, fn, "argument %s is NULL", arg);
    return 1;
}

/* NULL if every value of s is finite and every setting admissible, i.e. s is a state this FMU
 * can continue from; else what is wrong (written to buf). */
static const char *core_problem(const glue_instance *inst, const core_t *s, char *buf, size_t n)
{
    const int me = ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_TERMINATED | ST_ERROR;
    const int cs = ST_INSTANTIATED | ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR |
                   (inst->fmi_version == 2 ? ST_STEP_FAILED : 0); /* FMI 3.0 has no stepFailed */
    const char *field;
    int i;
    if (!(s->mstate & (inst->id.type == CORE_ME ? me : cs)) || (s->mstate & (s->mstate - 1)))
        return "invalid machine state";
    if (s->last_step_status < CORE_OK || s->last_step_status > CORE_PENDING)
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
    for (i = 0; i < NU; i++) {
        if (!isfinite(s->du[0][i]) || !isfinite(s->du[1][i])) return "input derivative not finite";
        if (inst->id.type == CORE_ME && (s->du[0][i] != 0.0 || s->du[1][i] != 0.0))
            return "input derivatives in a Model Exchange state";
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

/* value references */
enum { VR_STATE, VR_DERIVATIVE, VR_PARAMETER, VR_OUTPUT, VR_TIME, VR_INVALID };

static int vr_kind(const glue_instance *inst, uint32_t vr, int *index)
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
    if (v < 2 * NX + NP + NY) {
        *index = (int)(v - 2 * NX - NP);
        return VR_OUTPUT;
    }
    *index = -1;
    return v == VR_TIME_REF && inst->fmi_version == 3 ? VR_TIME : VR_INVALID;
}

static const char *vr_name(uint32_t vr)
{
    return vr == (uint32_t)VR_TIME_REF ? "time" : model_variable_name((int)vr);
}

static int update_derivatives(glue_instance *inst)
{
    if (inst->dx_valid) return 0;
    if (model_derivatives(inst->s.time, inst->s.x, inst->s.p, inst->dx) != 0) return 1;
    inst->dx_valid = 1;
    return 0;
}

/* time, x or p changed: drop cached derivatives and restart the integrator */
static void continuous_state_changed(glue_instance *inst)
{
    inst->dx_valid = 0;
    dopri5_restart(&inst->s.ode);
}

/* time or x changed by fmi2SetTime/fmi2SetContinuousStates (fmi3...): Model Exchange only (the
 * calls are refused in every state of a Co-Simulation instance), so only the cached derivatives
 * go. The integrator context of an ME instance is never used and stays as core_init/reset left
 * it (restarted), so its FMU states are the same bytes as when these calls restarted it. */
static inline void me_state_changed(glue_instance *inst)
{
    inst->dx_valid = 0;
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
    s->last_step_status = CORE_OK;
    model_default_parameters(s->p);
    model_update_calculated(s->p);
    model_default_start(s->p, s->x);
    for (i = 0; i < NX; i++) s->x_set[i] = 0;
    dopri5_init(&s->ode, rtol, rtol);
    set_tolerance(s, rtol);
}

/* ------------------------------------------------------------------------------------ */
/* life cycle                                                                             */

int core_init(glue_instance *inst, int fmi_version, int type, const char *name, int logging_on,
              char *why, size_t n)
{
    size_t len = strlen(name);
    const char *bad;
    int i;
    inst->fmi_version = fmi_version;
    inst->name = (char *)inst->alloc(len + 1, 1);
    if (!inst->name) {
        snprintf(why, n, "out of memory");
        return 1;
    }
    memcpy(inst->name, name, len + 1);
    inst->logging_on = logging_on ? 1 : 0;
    inst->log_mask = logging_on ? LOG_MASK_ALL : LOG_MASK_DEFAULT;
    core_trace_calls(inst);
    reset_core(&inst->s);
    inst->dx_valid = 0;
    inst->inputs_settable = 1;
    for (i = FIRST_INPUT; i < NP; i++)
        if (!model_parameter_is_input(i) || !model_parameter_is_settable(i))
            inst->inputs_settable = 0;
    bad = first_non_finite(inst->s.x, inst->s.p);
    if (bad || !(inst->s.rtol >= MIN_TOLERANCE && inst->s.rtol <= MAX_TOLERANCE)) {
        inst->release(inst->name);
        inst->name = NULL;
        snprintf(why, n, "the declared default of %s is not finite", bad ? bad : "the tolerance");
        return 1;
    }
    inst->id = model_identity(INSTANCE_MAGIC(fmi_version), type);
    if (!registry_add(inst, KIND_INSTANCE)) {
        inst->release(inst->name);
        inst->name = NULL;
        snprintf(why, n, "cannot register the new instance: the handle registry is full (too "
                 "many live instances and FMU states in this process) or the memory is not "
                 "8-byte aligned");
        return 1;
    }
    core_log(inst, CORE_OK, LOG_FMI_CALL, FMI_NAME(inst, "Instantiate"), "%s instance of %s created",
             TYPE_NAME(type), MODEL_GUID);
    return 0;
}

void core_free_instance(glue_instance *inst, const char *fn)
{
    void (*release)(void *) = inst->release;
    if (inst->s.mstate == ST_INTERMEDIATE) { /* from DoStep's own callback: the step needs it */
        core_refuse(inst, fn, "illegal call in state %s", core_state_name(inst, inst->s.mstate));
        return;
    }
    if (!registry_remove(inst, KIND_INSTANCE)) return; /* freed by another thread meanwhile */
    core_log(inst, CORE_OK, LOG_FMI_CALL, fn, "freeing instance");
    inst->id.magic = 0;
    release(inst->name);
    release(inst);
}

int core_set_debug_logging(glue_instance *inst, const char *fn, int logging_on,
                           size_t n_categories, const char *const categories[])
{
    int status = CORE_OK;
    unsigned listed = 0;
    size_t i;
    int j;
    if (n_categories > 0 && core_null_arg(inst, fn, "categories[]", categories)) return CORE_ERROR;
    for (i = 0; i < n_categories; i++) {
        int found = 0;
        for (j = 0; j < LOG_N_CATEGORIES && categories[i]; j++) {
            if (strcmp(categories[i], log_category_names[j]) == 0) {
                listed |= 1u << j;
                found = 1;
                break;
            }
        }
        if (!found) {
            core_log(inst, CORE_WARNING, LOG_WARNING, fn, "unknown log category '%s' ignored",
                     categories[i] ? categories[i] : "(null)");
            status = CORE_WARNING;
        }
    }
    if (n_categories == 0) {
        inst->logging_on = logging_on ? 1 : 0;
        inst->log_mask = logging_on ? LOG_MASK_ALL : 0u;
    } else if (logging_on) {
        inst->logging_on = 1;
        inst->log_mask = listed;
    } else {
        inst->log_mask &= ~listed;
    }
    core_trace_calls(inst);
    return status;
}

int core_setup_experiment(glue_instance *inst, const char *fn, int tolerance_defined,
                          double tolerance, double start_time, int stop_time_defined,
                          double stop_time)
{
    int status = CORE_OK;
    double rtol = DEFAULT_TOLERANCE;
    if (!isfinite(start_time)) return core_refuse(inst, fn, "startTime %g is not finite", start_time);
    if (stop_time_defined && !(stop_time >= start_time))
        return core_refuse(inst, fn, "stopTime %.17g is not >= startTime %.17g", stop_time,
                           start_time);
    if (tolerance_defined) {
        if (!(tolerance > 0.0 && tolerance <= MAX_TOLERANCE))
            return core_refuse(inst, fn,
                               "tolerance %g is outside (0, %g]: pass a relative tolerance such "
                               "as %g (the DefaultExperiment tolerance)",
                               tolerance, MAX_TOLERANCE, DEFAULT_TOLERANCE);
        rtol = tolerance;
        if (rtol < MIN_TOLERANCE) {
            core_log(inst, CORE_WARNING, LOG_WARNING, fn, "tolerance %g is too small, using %g",
                     tolerance, MIN_TOLERANCE);
            rtol = MIN_TOLERANCE;
            status = CORE_WARNING;
        }
    }
    inst->s.tolerance_defined = tolerance_defined ? 1 : 0;
    inst->s.tolerance = tolerance_defined ? tolerance : 0.0;
    set_tolerance(&inst->s, rtol);
    inst->s.start_time = start_time;
    inst->s.time = start_time;
    inst->s.stop_time_defined = stop_time_defined ? 1 : 0;
    inst->s.stop_time = stop_time_defined ? stop_time : 0.0;
    continuous_state_changed(inst);
    return status;
}

void core_enter_initialization(glue_instance *inst)
{
    inst->s.time = inst->s.start_time;
    inst->s.mstate = ST_INIT;
    continuous_state_changed(inst);
}

int core_exit_initialization(glue_instance *inst, const char *fn)
{
    int i;
    continuous_state_changed(inst);
    if (update_derivatives(inst) != 0)
        return core_fail(inst, fn, "the model derivatives could not be evaluated at t = %.17g",
                         inst->s.time);
    for (i = 0; i < NX; i++)
        if (!isfinite(inst->dx[i]))
            return core_fail(inst, fn, "derivative %s is not finite at t = %.17g",
                             model_variable_name(NX + i), inst->s.time);
    inst->s.terminate_requested = 0;
    inst->s.last_step_status = CORE_OK;
    inst->s.mstate = inst->id.type == CORE_ME ? ST_EVENT : ST_STEP;
    return CORE_OK;
}

void core_terminate(glue_instance *inst, const char *fn)
{
    if (inst->id.type == CORE_CS)
        core_log(inst, CORE_OK, LOG_INTEGRATOR, fn,
                 "t = %.17g, rhs evaluations %ld, accepted steps %ld, rejected steps %ld",
                 inst->s.time, inst->s.ode.n_rhs, inst->s.ode.n_accept, inst->s.ode.n_reject);
    inst->s.mstate = ST_TERMINATED;
}

void core_reset(glue_instance *inst)
{
    reset_core(&inst->s);
    inst->dx_valid = 0;
}

/* ------------------------------------------------------------------------------------ */
/* getters and setters                                                                    */

/* The short path of core_get_real for a call that reads only outputs (a master's read of the
 * outputs that feed inputs): the same evaluation as the general path, without classifying every
 * value reference twice. 1 if it was taken (the values written); 0 (nothing done) for any other
 * call, or if the model cannot be evaluated: the general path then reports it. */
static int get_outputs_only(glue_instance *inst, const uint32_t vr[], size_t nvr, double value[],
                            double y[])
{
#if NY > 0
    const uint32_t first = (uint32_t)(2 * NX + NP);
    size_t k;
    for (k = 0; k < nvr; k++)
        if (vr[k] - first >= (uint32_t)NY) return 0;
    if (update_derivatives(inst) != 0 ||
        model_outputs(inst->s.time, inst->s.x, inst->s.p, inst->dx, y) != 0)
        return 0;
    for (k = 0; k < nvr; k++) value[k] = y[vr[k] - first];
    return 1;
#else
    (void)inst; (void)vr; (void)nvr; (void)value; (void)y;
    return 0;
#endif
}

int core_get_real(glue_instance *inst, const char *fn, const uint32_t vr[], size_t nvr,
                  double value[])
{
    double y[MODEL_OUTPUTS_ALLOC];
    size_t k;
    int idx, need_dx = 0, need_y = 0;
    if (nvr == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "vr[]", vr) || core_null_arg(inst, fn, "value[]", value))
        return CORE_ERROR;
    if (get_outputs_only(inst, vr, nvr, value, y)) return CORE_OK;
    for (k = 0; k < nvr; k++) {
        int kind = vr_kind(inst, vr[k], &idx);
        if (kind == VR_INVALID) return core_fail(inst, fn, "invalid value reference %u", vr[k]);
        if (kind == VR_DERIVATIVE || kind == VR_OUTPUT) need_dx = 1;
        if (kind == VR_OUTPUT) need_y = 1;
    }
    if (need_dx && update_derivatives(inst) != 0) {
        for (k = 0; k < nvr; k++) {
            switch (vr_kind(inst, vr[k], &idx)) {
            case VR_STATE: value[k] = inst->s.x[idx]; break;
            case VR_PARAMETER: value[k] = inst->s.p[idx]; break;
            case VR_TIME: value[k] = inst->s.time; break;
            default: value[k] = NAN; break;
            }
        }
        return core_discard(inst, fn, "the model derivatives could not be evaluated at t = %.17g",
                            inst->s.time);
    }
    if (need_y && model_outputs(inst->s.time, inst->s.x, inst->s.p, inst->dx, y) != 0)
        return core_discard(inst, fn, "the model outputs could not be evaluated at t = %.17g",
                            inst->s.time);
    for (k = 0; k < nvr; k++) {
        switch (vr_kind(inst, vr[k], &idx)) {
        case VR_STATE: value[k] = inst->s.x[idx]; break;
        case VR_DERIVATIVE: value[k] = inst->dx[idx]; break;
        case VR_OUTPUT: value[k] = y[idx]; break;
        case VR_PARAMETER: value[k] = inst->s.p[idx]; break;
        case VR_TIME: value[k] = inst->s.time; break;
        default: value[k] = NAN; break; /* not reached: validated above */
        }
    }
    return CORE_OK;
}

/* the setter's checks of one value (before anything is changed); CORE_OK or the refusal */
static int check_set(glue_instance *inst, const char *fn, uint32_t vr, double value)
{
    const int before_init_end = ST_INSTANTIATED | ST_INIT;
    const int tunable = ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_STEP;
    int idx, kind = vr_kind(inst, vr, &idx);
    if (kind != VR_INVALID && !isfinite(value))
        return core_refuse(inst, fn, "%s (value reference %u) = %g refused: values must be finite",
                           vr_name(vr), vr, value);
    switch (kind) {
    case VR_INVALID: return core_fail(inst, fn, "invalid value reference %u", vr);
    case VR_OUTPUT:
        return core_fail(inst, fn, "%s (value reference %u) is an output and cannot be set",
                         vr_name(vr), vr);
    case VR_DERIVATIVE:
        return core_fail(inst, fn, "%s (value reference %u) is a derivative and cannot be set",
                         vr_name(vr), vr);
    case VR_TIME:
        return core_fail(inst, fn, "time (value reference %u) is the independent variable and "
                         "cannot be set", vr);
    case VR_STATE:
        if (!(inst->s.mstate & before_init_end))
            return core_fail(inst, fn,
                             "state %s (value reference %u) can only be set before "
                             "%s, not in state %s",
                             vr_name(vr), vr, FMI_NAME(inst, "ExitInitializationMode"),
                             core_state_name(inst, inst->s.mstate));
        return CORE_OK;
    default:
        if (!model_parameter_is_settable(idx))
            return core_fail(inst, fn,
                             "%s (value reference %u) is a calculated parameter and cannot be "
                             "set",
                             vr_name(vr), vr);
        if (!(inst->s.mstate & tunable) && !model_parameter_is_input(idx))
            return core_fail(inst, fn, "parameter %s (value reference %u) cannot be set in state %s",
                             vr_name(vr), vr, core_state_name(inst, inst->s.mstate));
        return CORE_OK;
    }
}

/* The short path of core_set_real for a call that sets only inputs, all finite (what a master
 * does at every right-hand side or communication point): inputs are not parameters, no
 * calculated parameter or start value depends on them, so only the values are written and, if
 * one changed, the derivatives invalidated, as the general path does for such a call. 1 if it
 * was taken; 0 (nothing changed) for any other call, which the general path checks and reports.
 * One pass checks and writes each value; a refused one puts the inputs back as they were (a copy
 * of the NU inputs: cheaper than a second pass for the few inputs models have). */
static inline int set_inputs_only(glue_instance *inst, const uint32_t vr[], size_t nvr,
                                  const double value[])
{
#if NU > 0
    const uint32_t first = (uint32_t)(2 * NX + FIRST_INPUT);
    double *const u = inst->s.p + FIRST_INPUT;
    double saved[NU];
    size_t k;
    int changed = 0;
    if (!inst->inputs_settable) return 0;
    memcpy(saved, u, sizeof(saved));
    for (k = 0; k < nvr; k++) {
        const uint32_t i = vr[k] - first;
        if (i >= (uint32_t)NU || !isfinite(value[k])) {
            memcpy(u, saved, sizeof(saved)); /* refused: nothing changed */
            return 0;
        }
        if (u[i] != value[k]) changed = 1;
        u[i] = value[k];
    }
    if (changed) {
        inst->dx_valid = 0;
        dopri5_invalidate_cache(&inst->s.ode);
    }
    return 1;
#else
    (void)inst; (void)vr; (void)nvr; (void)value;
    return 0;
#endif
}

/* core_set_real's general path: any values, checked and applied to copies first (not inlined:
 * its copies of the arrays would make every call, the short path's too, set up their frame) */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int set_real_checked(glue_instance *inst, const char *fn, const uint32_t vr[], size_t nvr,
                            const double value[])
{
    const int before_init_end = ST_INSTANTIATED | ST_INIT;
    double x_new[MODEL_STATES_ALLOC], p_new[MODEL_PARAMS_ALLOC];
    int x_set_new[MODEL_STATES_ALLOC];
    const char *bad;
    size_t k;
    int idx, any_state = 0, any_param = 0, any_input = 0, i;

    /* validate everything first, so that a failing call changes nothing */
    for (k = 0; k < nvr; k++) {
        int status = check_set(inst, fn, vr[k], value[k]);
        if (status != CORE_OK) return status;
    }
    /* apply to copies: calculated parameters and start values derived from the new values
     * must be finite too, else nothing changes */
    memcpy(x_new, inst->s.x, sizeof(x_new));
    memcpy(p_new, inst->s.p, sizeof(p_new));
    memcpy(x_set_new, inst->s.x_set, sizeof(x_set_new));
    for (k = 0; k < nvr; k++) {
        switch (vr_kind(inst, vr[k], &idx)) {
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
            return core_refuse(inst, fn,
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
    return CORE_OK;
}

int core_set_real(glue_instance *inst, const char *fn, const uint32_t vr[], size_t nvr,
                  const double value[])
{
    if (nvr && vr && value && set_inputs_only(inst, vr, nvr, value)) return CORE_OK;
    if (nvr == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "vr[]", vr) || core_null_arg(inst, fn, "value[]", value))
        return CORE_ERROR;
    return set_real_checked(inst, fn, vr, nvr, value);
}

int core_no_variables(glue_instance *inst, const char *fn, const char *type,
                      const uint32_t vr[], size_t nvr, const void *value)
{
    if (nvr == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "vr[]", vr) || core_null_arg(inst, fn, "value[]", value))
        return CORE_ERROR;
    return core_fail(inst, fn, "invalid value reference %u: the model has no %s variables", vr[0],
                     type);
}

/* ------------------------------------------------------------------------------------ */
/* directional derivatives: d(der(x))/d(x, u) * v by central differences                 */

int core_directional_derivative(glue_instance *inst, const char *fn, const uint32_t unknown[],
                                size_t n_unknown, const uint32_t known[], size_t n_known,
                                const double seed[], double out[])
{
    /* seed: v (states) and w (all parameters; only inputs may be non-zero) */
    double v[MODEL_STATES_ALLOC], w[MODEL_PARAMS_ALLOC];
    double xp[MODEL_STATES_ALLOC], xm[MODEL_STATES_ALLOC];
    double pp[MODEL_PARAMS_ALLOC], pm[MODEL_PARAMS_ALLOC];
    double fp[MODEL_STATES_ALLOC], fm[MODEL_STATES_ALLOC];
    double h = INFINITY;
    size_t k;
    int i, idx, nonzero = 0, any_input = 0;
    if (n_unknown == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "vUnknown_ref[]", unknown) ||
        core_null_arg(inst, fn, "dvUnknown[]", out))
        return CORE_ERROR;
    if (n_known > 0 && (core_null_arg(inst, fn, "vKnown_ref[]", known) ||
                        core_null_arg(inst, fn, "dvKnown[]", seed)))
        return CORE_ERROR;
    for (k = 0; k < n_unknown; k++)
        if (vr_kind(inst, unknown[k], &idx) != VR_DERIVATIVE)
            return core_refuse(inst, fn,
                               "unknown %s (value reference %u) is not supported: only state "
                               "derivatives are",
                               vr_name(unknown[k]), unknown[k]);
    for (i = 0; i < NX; i++) v[i] = 0.0;
    for (i = 0; i < NP; i++) w[i] = 0.0;
    for (k = 0; k < n_known; k++) {
        int kind = vr_kind(inst, known[k], &idx);
        if (kind != VR_STATE && !(kind == VR_PARAMETER && idx >= FIRST_INPUT))
            return core_refuse(inst, fn,
                               "derivative with respect to %s (value reference %u) is not "
                               "supported: only states%s are knowns",
                               vr_name(known[k]), known[k], NU > 0 ? " and inputs" : "");
        if (!isfinite(seed[k]))
            return core_refuse(inst, fn, "seed dvKnown[%lu] = %g for %s is not finite",
                               (unsigned long)k, seed[k], vr_name(known[k]));
        if (kind == VR_STATE)
            v[idx] += seed[k];
        else {
            w[idx] += seed[k];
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
        for (k = 0; k < n_unknown; k++) out[k] = 0.0;
        return CORE_OK;
    }
    for (i = 0; i < NX; i++) {
        xp[i] = inst->s.x[i] + h * v[i];
        xm[i] = inst->s.x[i] - h * v[i];
    }
    for (i = 0; i < NP; i++) {
        pp[i] = inst->s.p[i] + h * w[i];
        pm[i] = inst->s.p[i] - h * w[i];
    }
    if (NP == 0) pp[0] = pm[0] = 0.0; /* the padding entry (never read; gcc cannot tell) */
    if (any_input) { /* keep calculated parameters consistent with the perturbed inputs */
        model_update_calculated(pp);
        model_update_calculated(pm);
    }
    if (model_derivatives(inst->s.time, xp, pp, fp) != 0 ||
        model_derivatives(inst->s.time, xm, pm, fm) != 0)
        return core_discard(inst, fn, "the model derivatives could not be evaluated near t = %.17g",
                            inst->s.time);
    for (k = 0; k < n_unknown; k++) {
        vr_kind(inst, unknown[k], &idx);
        out[k] = (fp[idx] - fm[idx]) / (2.0 * h);
    }
    return CORE_OK;
}

/* ------------------------------------------------------------------------------------ */
/* Model Exchange                                                                         */

static int wrong_nx(glue_instance *inst, const char *fn, size_t nx)
{
    if (nx == (size_t)NX) return 0;
    core_fail(inst, fn, "nx = %lu, but the model has %d states", (unsigned long)nx, NX);
    return 1;
}

/* The refusals of the Model Exchange calls an integrator makes at every right-hand side, not
 * inlined (so that their usual path keeps no stack frame): nx is not N, an array is NULL, a
 * state is not finite, the derivatives cannot be evaluated. */
#if defined(__GNUC__)
#define COLD __attribute__((noinline, cold))
#else
#define COLD
#endif
static COLD int nx_or_null_refused(glue_instance *inst, const char *fn, const char *arg,
                                   const void *ptr, size_t nx)
{
    if (wrong_nx(inst, fn, nx)) return CORE_ERROR;
    if (nx == 0) return CORE_OK;
    core_null_arg(inst, fn, arg, ptr);
    return CORE_ERROR;
}

static COLD int state_refused(glue_instance *inst, const char *fn, int i, double value)
{
    return core_refuse(inst, fn, "state %s = %g refused: values must be finite",
                       model_variable_name(i), value);
}

static COLD int derivatives_failed(glue_instance *inst, const char *fn)
{
    return core_discard(inst, fn, "the model derivatives could not be evaluated at t = %.17g",
                        inst->s.time);
}

int core_set_time(glue_instance *inst, const char *fn, double time)
{
    if (!isfinite(time)) return core_refuse(inst, fn, "time %g is not finite", time);
    if (time != inst->s.time) {
        inst->s.time = time;
        me_state_changed(inst);
    }
    return CORE_OK;
}

int core_set_continuous_states(glue_instance *inst, const char *fn, const double x[], size_t nx)
{
    int i;
    if (nx != (size_t)NX || NX == 0 || !x) return nx_or_null_refused(inst, fn, "x[]", x, nx);
    for (i = 0; i < NX; i++)
        if (!isfinite(x[i])) return state_refused(inst, fn, i, x[i]);
    memcpy(inst->s.x, x, sizeof(double) * (size_t)NX);
    me_state_changed(inst);
    return CORE_OK;
}

/* core_get_derivatives when they are not cached: the model evaluated (not inlined: the model
 * call needs a stack frame, the cached path none) */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int evaluated_derivatives(glue_instance *inst, const char *fn, double dx[])
{
    if (model_derivatives(inst->s.time, inst->s.x, inst->s.p, inst->dx) != 0)
        return derivatives_failed(inst, fn);
    inst->dx_valid = 1;
    memcpy(dx, inst->dx, sizeof(double) * (size_t)NX);
    return CORE_OK;
}

int core_get_derivatives(glue_instance *inst, const char *fn, double dx[], size_t nx)
{
    if (nx != (size_t)NX || NX == 0 || !dx)
        return nx_or_null_refused(inst, fn, "derivatives[]", dx, nx);
    if (!inst->dx_valid) return evaluated_derivatives(inst, fn, dx);
    memcpy(dx, inst->dx, sizeof(double) * (size_t)NX);
    return CORE_OK;
}

int core_get_continuous_states(glue_instance *inst, const char *fn, double x[], size_t nx)
{
    if (wrong_nx(inst, fn, nx)) return CORE_ERROR;
    if (nx == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "x[]", x)) return CORE_ERROR;
    memcpy(x, inst->s.x, sizeof(double) * (size_t)NX);
    return CORE_OK;
}

int core_get_nominals(glue_instance *inst, const char *fn, double nominals[], size_t nx)
{
    size_t i;
    if (wrong_nx(inst, fn, nx)) return CORE_ERROR;
    if (nx == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "x_nominal[]", nominals)) return CORE_ERROR;
    for (i = 0; i < nx; i++) nominals[i] = 1.0;
    return CORE_OK;
}

/* ------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                          */

/* the inputs at t of the polynomials set by core_set_input_derivatives (u_base at t_base) */
static int interpolated_inputs(void *env, double t)
{
    glue_instance *inst = (glue_instance *)env;
    const double tau = t - inst->t_base;
    int k;
    for (k = 0; k < NU; k++)
        inst->s.p[FIRST_INPUT + k] =
            inst->u_base[k] + (inst->s.du[0][k] + 0.5 * inst->s.du[1][k] * tau) * tau;
    return 0;
}

static int any_input_derivative(const core_t *s)
{
    int k;
    for (k = 0; k < NU; k++)
        if (s->du[0][k] != 0.0 || s->du[1][k] != 0.0) return 1;
    return 0;
}

int core_do_step(glue_instance *inst, const char *fn, double current, double step,
                 const dopri5_inputs *inputs, double *t_reached_out)
{
    dopri5_inputs polynomial = {interpolated_inputs, NULL};
    double t0, t1, t_reached, tol;
    int rc, k;
    t0 = inst->s.time;
    if (t_reached_out) *t_reached_out = t0;
    if (!isfinite(current) || !isfinite(step) || !(step > 0.0))
        return core_fail(inst, fn,
                         "invalid arguments: currentCommunicationPoint = %.17g, "
                         "communicationStepSize = %.17g (must be finite and > 0)",
                         current, step);
    tol = 1e3 * DBL_EPSILON * fmax(1.0, fmax(fabs(t0), fabs(current)));
    if (fabs(current - t0) > tol)
        return core_fail(inst, fn, "currentCommunicationPoint = %.17g differs from the FMU time %.17g",
                         current, t0);
    t1 = current + step;
    if (!isfinite(t1))
        return core_fail(inst, fn, "currentCommunicationPoint + communicationStepSize overflows");
    if (inst->s.stop_time_defined &&
        t1 - inst->s.stop_time >
            1e-8 * fmax(fabs(inst->s.stop_time), fabs(inst->s.stop_time - inst->s.start_time)))
        return core_fail(inst, fn, "cannot step to t = %.17g beyond stopTime = %.17g", t1,
                         inst->s.stop_time);
    if (!(t1 > t0)) /* t + h == t in double precision: the step would return OK and not advance */
        return core_fail(inst, fn,
                         "step refused: communicationStepSize = %.17g is lost at "
                         "currentCommunicationPoint = "
                         "%.17g: the end time %.17g does not exceed the FMU time %.17g in double "
                         "precision; fix: a larger step, or a start time of smaller magnitude",
                         step, current, t1, t0);

    if (!inputs && any_input_derivative(&inst->s)) {
        for (k = 0; k < NU; k++) inst->u_base[k] = inst->s.p[FIRST_INPUT + k];
        inst->t_base = t0;
        polynomial.env = inst;
        inputs = &polynomial;
    }
    rc = dopri5_integrate_inputs(&inst->s.ode, t0, t1, inst->s.x, inst->s.p, inputs, &t_reached);
    if (inputs == &polynomial) { /* the inputs end at u(t_reached); the derivatives are used up */
        interpolated_inputs(inst, t_reached);
        memset(inst->s.du, 0, sizeof(inst->s.du));
    }
    inst->s.time = t_reached;
    if (t_reached_out) *t_reached_out = t_reached;
    inst->dx_valid = 0;
    if (rc != DOPRI5_OK) {
        inst->s.terminate_requested = 1;
        inst->s.last_step_status = CORE_DISCARD;
        return core_discard(inst, fn,
                            "integration from t = %.17g to %.17g failed at t = %.17g: %s "
                            "(h = %g, tolerance %g)",
                            t0, t1, t_reached, dopri5_error_string(rc), inst->s.ode.h,
                            inst->s.rtol);
    }
    if (inst->s.ode.k1_valid && inst->s.ode.t_k1 == t_reached) { /* FSAL: f(t1, x) */
        memcpy(inst->dx, inst->s.ode.k1, sizeof(double) * (size_t)NX);
        inst->dx_valid = 1;
    }
    inst->s.last_step_status = CORE_OK;
    if (core_log_enabled(inst, CORE_OK, LOG_INTEGRATOR))
        core_log(inst, CORE_OK, LOG_INTEGRATOR, fn,
                 "t = %.17g, h = %g, rhs evaluations %ld, accepted %ld, rejected %ld", t_reached,
                 inst->s.ode.h, inst->s.ode.n_rhs, inst->s.ode.n_accept, inst->s.ode.n_reject);
    return CORE_OK;
}

int core_input_index(const glue_instance *inst, uint32_t vr)
{
    int idx;
    if (vr_kind(inst, vr, &idx) != VR_PARAMETER || idx < FIRST_INPUT || !model_parameter_is_input(idx))
        return -1;
    return idx - FIRST_INPUT;
}

int core_set_input_derivatives(glue_instance *inst, const char *fn, const uint32_t vr[],
                               size_t nvr, const int order[], const double value[])
{
    size_t k;
    if (nvr == 0) return CORE_OK;
    if (core_null_arg(inst, fn, "vr[]", vr) || core_null_arg(inst, fn, "order[]", order) ||
        core_null_arg(inst, fn, "value[]", value))
        return CORE_ERROR;
    for (k = 0; k < nvr; k++) { /* validate everything first: a refused call changes nothing */
        if (core_input_index(inst, vr[k]) < 0)
            return core_fail(inst, fn, "value reference %u (%s) is not an input", vr[k],
                             vr_name(vr[k]));
        if (order[k] != 1 && order[k] != 2)
            return core_refuse(inst, fn, "order %d of input %s refused: this FMU interpolates "
                               "inputs with their first and second derivatives (orders 1, 2)",
                               order[k], vr_name(vr[k]));
        if (!isfinite(value[k]))
            return core_refuse(inst, fn, "derivative %g of input %s refused: values must be finite",
                               value[k], vr_name(vr[k]));
    }
    for (k = 0; k < nvr; k++) inst->s.du[order[k] - 1][core_input_index(inst, vr[k])] = value[k];
    return CORE_OK;
}

/* ------------------------------------------------------------------------------------ */
/* FMU states                                                                             */

int core_get_state(glue_instance *inst, const char *fn, void **state)
{
    glue_snapshot *snap;
    if (core_null_arg(inst, fn, "FMUstate", state)) return CORE_ERROR;
    if (*state) {
        snap = snapshot_for(inst, *state);
        if (!snap)
            return core_refuse(inst, fn, "*FMUstate is not an FMU state of this FMU (%s)",
                               MODEL_GUID);
    } else {
        snap = new_snapshot(inst, fn);
        if (!snap) return CORE_ERROR;
    }
    snap->id = model_identity(SNAPSHOT_MAGIC(inst->fmi_version), (int)inst->id.type);
    memcpy(&snap->s, &inst->s, sizeof(core_t));
    *state = snap;
    return CORE_OK;
}

int core_set_state(glue_instance *inst, const char *fn, void *state)
{
    glue_snapshot *snap = snapshot_for(inst, state);
    char why[256];
    const char *problem;
    if (!snap)
        return core_refuse(inst, fn, "FMUstate is NULL or not an FMU state of this FMU (%s)",
                           MODEL_GUID);
    if (snap->id.type != inst->id.type)
        return core_refuse(inst, fn, "FMUstate belongs to a %s instance, this is a %s instance",
                           TYPE_NAME(snap->id.type), TYPE_NAME(inst->id.type));
    problem = core_problem(inst, &snap->s, why, sizeof(why));
    if (problem) return core_refuse(inst, fn, "FMUstate refused: %s", problem);
    memcpy(&inst->s, &snap->s, sizeof(core_t));
    inst->dx_valid = 0;
    return CORE_OK;
}

int core_free_state(glue_instance *inst, const char *fn, void **state)
{
    glue_snapshot *snap;
    if (core_null_arg(inst, fn, "FMUstate", state)) return CORE_ERROR;
    if (!*state) return CORE_OK;
    snap = snapshot_for(inst, *state);
    if (!snap)
        return core_refuse(inst, fn, "*FMUstate is not an FMU state of this FMU (%s)", MODEL_GUID);
    if (!registry_remove(snap, KIND_STATE))
        return core_refuse(inst, fn, "*FMUstate was freed meanwhile");
    snap->id.magic = 0;
    inst->release(snap);
    *state = NULL;
    return CORE_OK;
}

/* Serialized format, version 2 (native byte order, IEEE doubles):
 *   char[8] "PYSWFMU2" (FMI 2.0) or "PYSWFMU3" (FMI 3.0), u32 version, u32 0x01020304
 *   (byte-order tag), u32 total size, u32 GUID length + GUID bytes, u32 N, u32 P,
 *   u32 interface type (0 ME, 1 CS),
 *   i32 machine state, tolerance_defined, stop_time_defined, terminate_requested,
 *       last_step_status,
 *   f64 time, start_time, stop_time, tolerance, rtol, f64 x[N], u8 x_set[N], f64 p[P],
 *   integrator: f64 rtol, atol, hmax, i64 max_steps, f64 h, log_errold, i32 k1_valid,
 *       f64 t_k1, f64 k1[N], i64 n_rhs, n_accept, n_reject,
 *   input derivatives (version 2): f64 du1[NU], du2[NU] (NU = number of inputs),
 *   u32 FNV-1a checksum of all preceding bytes. */
#define SER_MAGIC(v) ((v) == 2 ? "PYSWFMU2" : "PYSWFMU3")
#define SER_VERSION 2u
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
static void write_snapshot(writer_t *w, const glue_snapshot *snap, int fmi_version, uint32_t total)
{
    const core_t *s = &snap->s;
    const size_t guid_len = strlen(MODEL_GUID);
    int i;
    w_bytes(w, SER_MAGIC(fmi_version), 8);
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
    for (i = 0; i < NU; i++) w_f64(w, s->du[0][i]);
    for (i = 0; i < NU; i++) w_f64(w, s->du[1][i]);
    w_u32(w, w->buf ? fnv1a(w->buf, w->pos) : 0u);
}

static size_t serialized_size(const glue_snapshot *snap, int fmi_version)
{
    writer_t w = {NULL, 0};
    write_snapshot(&w, snap, fmi_version, 0);
    return w.pos;
}

int core_serialized_size(glue_instance *inst, const char *fn, void *state, size_t *size)
{
    glue_snapshot *snap;
    if (core_null_arg(inst, fn, "size", size)) return CORE_ERROR;
    snap = snapshot_for(inst, state);
    if (!snap)
        return core_refuse(inst, fn, "FMUstate is NULL or not an FMU state of this FMU (%s)",
                           MODEL_GUID);
    *size = serialized_size(snap, inst->fmi_version);
    return CORE_OK;
}

int core_serialize(glue_instance *inst, const char *fn, void *state, unsigned char *buf,
                   size_t size)
{
    glue_snapshot *snap = snapshot_for(inst, state);
    size_t need;
    writer_t w;
    if (!snap)
        return core_refuse(inst, fn, "FMUstate is NULL or not an FMU state of this FMU (%s)",
                           MODEL_GUID);
    if (core_null_arg(inst, fn, "serializedState", buf)) return CORE_ERROR;
    need = serialized_size(snap, inst->fmi_version);
    if (size < need)
        return core_refuse(inst, fn, "buffer of %lu bytes is too small, %lu bytes needed",
                           (unsigned long)size, (unsigned long)need);
    w.buf = buf;
    w.pos = 0;
    write_snapshot(&w, snap, inst->fmi_version, (uint32_t)need);
    return CORE_OK;
}

/* the header of a serialized state up to (and including) its GUID, N, P and type: CORE_OK with
 * r positioned after them, or the refusal */
static int read_header(glue_instance *inst, const char *fn, reader_t *r)
{
    const size_t guid_len = strlen(MODEL_GUID);
    char magic[8];
    uint32_t version, order, total, glen, n, np, type, checksum;
    r_bytes(r, magic, 8);
    if (r->overrun || memcmp(magic, SER_MAGIC(inst->fmi_version), 8) != 0)
        return core_refuse(inst, fn, "not a serialized FMU state of a pysweep FMI %d.0 FMU (bad "
                           "magic)", inst->fmi_version);
    version = r_u32(r);
    order = r_u32(r);
    total = r_u32(r);
    if (r->overrun)
        return core_refuse(inst, fn, "serialized FMU state truncated (%lu bytes)",
                           (unsigned long)r->size);
    if (order != SER_BYTE_ORDER)
        return core_refuse(inst, fn, "serialized FMU state has a different byte order");
    if (version != SER_VERSION)
        return core_refuse(inst, fn, "serialized FMU state has format version %u, expected %u",
                           (unsigned)version, (unsigned)SER_VERSION);
    if (total > r->size || total < r->pos + 4)
        return core_refuse(inst, fn, "serialized FMU state truncated: %lu bytes given, %lu expected",
                           (unsigned long)r->size, (unsigned long)total);
    r->size = total;
    memcpy(&checksum, r->buf + total - 4, 4);
    if (checksum != fnv1a(r->buf, total - 4))
        return core_refuse(inst, fn, "serialized FMU state is corrupted (checksum mismatch)");

    glen = r_u32(r);
    if (r->overrun || glen != guid_len || r->size - r->pos < glen ||
        memcmp(r->buf + r->pos, MODEL_GUID, guid_len) != 0) {
        char other[128];
        size_t m = 0;
        if (!r->overrun && r->size - r->pos >= glen) {
            m = glen < sizeof(other) - 1 ? glen : sizeof(other) - 1;
            memcpy(other, r->buf + r->pos, m);
        }
        other[m] = '\0';
        return core_refuse(inst, fn, "serialized FMU state belongs to GUID '%s', this FMU is '%s'",
                           other, MODEL_GUID);
    }
    r->pos += glen;
    n = r_u32(r);
    np = r_u32(r);
    type = r_u32(r);
    if (r->overrun) return core_refuse(inst, fn, "serialized FMU state truncated");
    if (n != (uint32_t)NX || np != (uint32_t)NP)
        return core_refuse(inst, fn,
                           "serialized FMU state has %u states and %u parameters, this FMU has %d "
                           "and %d",
                           (unsigned)n, (unsigned)np, NX, NP);
    if (type != inst->id.type)
        return core_refuse(inst, fn,
                           "serialized FMU state belongs to a %s instance, this is a %s instance",
                           TYPE_NAME(type), TYPE_NAME(inst->id.type));
    return CORE_OK;
}

static void read_core(reader_t *r, core_t *s)
{
    int i;
    s->mstate = r_i32(r);
    s->tolerance_defined = r_i32(r);
    s->stop_time_defined = r_i32(r);
    s->terminate_requested = r_i32(r);
    s->last_step_status = r_i32(r);
    s->time = r_f64(r);
    s->start_time = r_f64(r);
    s->stop_time = r_f64(r);
    s->tolerance = r_f64(r);
    s->rtol = r_f64(r);
    for (i = 0; i < NX; i++) s->x[i] = r_f64(r);
    for (i = 0; i < NX; i++) {
        unsigned char b;
        r_bytes(r, &b, 1);
        s->x_set[i] = b; /* 0 or 1, checked by core_problem */
    }
    for (i = 0; i < NP; i++) s->p[i] = r_f64(r);
    s->ode.rtol = r_f64(r);
    s->ode.atol = r_f64(r);
    s->ode.hmax = r_f64(r);
    s->ode.max_steps = r_i64(r);
    s->ode.h = r_f64(r);
    s->ode.log_errold = r_f64(r);
    s->ode.k1_valid = r_i32(r);
    s->ode.t_k1 = r_f64(r);
    for (i = 0; i < NX; i++) s->ode.k1[i] = r_f64(r);
    s->ode.n_rhs = r_i64(r);
    s->ode.n_accept = r_i64(r);
    s->ode.n_reject = r_i64(r);
    for (i = 0; i < NU; i++) s->du[0][i] = r_f64(r);
    for (i = 0; i < NU; i++) s->du[1][i] = r_f64(r);
}

int core_deserialize(glue_instance *inst, const char *fn, const unsigned char *buf, size_t size,
                     void **state)
{
    glue_snapshot tmp, *snap;
    reader_t r;
    char why[256];
    const char *problem;
    int status;
    if (core_null_arg(inst, fn, "FMUstate", state)) return CORE_ERROR;
    if (size > 0 && core_null_arg(inst, fn, "serializedState", buf)) return CORE_ERROR;
    if (*state && !snapshot_for(inst, *state))
        return core_refuse(inst, fn, "*FMUstate is not an FMU state of this FMU (%s)", MODEL_GUID);

    r.buf = buf;
    r.pos = 0;
    r.size = size;
    r.overrun = 0;
    status = read_header(inst, fn, &r);
    if (status != CORE_OK) return status;
    memset(&tmp, 0, sizeof(tmp));
    tmp.id = model_identity(SNAPSHOT_MAGIC(inst->fmi_version), (int)inst->id.type);
    read_core(&r, &tmp.s);
    if (r.overrun || r.pos + 4 != r.size)
        return core_refuse(inst, fn, "serialized FMU state has an unexpected length");
    problem = core_problem(inst, &tmp.s, why, sizeof(why));
    if (problem) return core_refuse(inst, fn, "serialized FMU state refused: %s", problem);

    if (*state) {
        snap = snapshot_for(inst, *state);
    } else {
        snap = new_snapshot(inst, fn);
        if (!snap) return CORE_ERROR;
    }
    memcpy(snap, &tmp, sizeof(tmp));
    *state = snap;
    return CORE_OK;
}
