/* dopri5.h: adaptive embedded Dormand-Prince 5(4) integrator of the glue's Co-Simulation.
 *
 * Explicit Runge-Kutta pair of Dormand & Prince (7 stages, FSAL) with the step-size
 * control of Hairer, Norsett & Wanner, "Solving ODEs I", code DOPRI5:
 *   err  = sqrt( 1/n * sum_i ( e_i / (atol + rtol*max(|y_i|, |ynew_i|)) )^2 )
 *   fac  = clamp( err^(0.2 - 0.75*beta) / errold^beta / safe , 1/facmax, 1/facmin )
 *   hnew = h / fac          (safe = 0.9, facmin = 0.2, facmax = 10, beta = 0.04)
 *   a rejected step is retried with h / min(1/facmin, err^0.17 / safe), and the step
 *   after a rejection may not grow.
 *
 * The context keeps the "natural" step size, the error of the last accepted step and
 * the derivative at the current point (FSAL cache) between calls, so that repeated
 * short calls (one per co-simulation communication step) continue where the previous
 * one stopped instead of restarting the step-size selection. The last step of a call
 * is clipped (or stretched by at most 1%) to land exactly on t1; such a step leaves the
 * controller memory (natural step size and errold) untouched, only rejections shrink it.
 *
 * Everything is plain data (no pointers), so the context can be copied with memcpy
 * (FMU state snapshots) and restored for bit-identical continuation.
 */
#ifndef PYSWEEP_DOPRI5_H
#define PYSWEEP_DOPRI5_H

/* The model functions and the integrator are internal to the shared object: give them
 * hidden visibility (the strictest visibility of all declarations wins at link time),
 * so that only the FMI functions are exported and several FMUs built from this code
 * can be loaded into one process without their internal symbols interposing. */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
#define PYSWEEP_HIDDEN_BEGIN _Pragma("GCC visibility push(hidden)")
#define PYSWEEP_HIDDEN_END _Pragma("GCC visibility pop")
#else
#define PYSWEEP_HIDDEN_BEGIN
#define PYSWEEP_HIDDEN_END
#endif

PYSWEEP_HIDDEN_BEGIN

#include "model.h"

#define dopri5_init PYSWEEP_INTERNAL(dopri5_init)
#define dopri5_restart PYSWEEP_INTERNAL(dopri5_restart)
#define dopri5_invalidate_cache PYSWEEP_INTERNAL(dopri5_invalidate_cache)
#define dopri5_reset_statistics PYSWEEP_INTERNAL(dopri5_reset_statistics)
#define dopri5_integrate PYSWEEP_INTERNAL(dopri5_integrate)
#define dopri5_integrate_inputs PYSWEEP_INTERNAL(dopri5_integrate_inputs)
#define dopri5_error_string PYSWEEP_INTERNAL(dopri5_error_string)
#define dopri5_check PYSWEEP_INTERNAL(dopri5_check)

/* Maximum number of attempted (accepted + rejected) steps per dopri5_integrate call. */
#ifndef DOPRI5_MAX_STEPS
#define DOPRI5_MAX_STEPS 1000000L
#endif

/* admissible tolerances (relative and absolute) */
#define DOPRI5_MIN_TOL 1e-14
#define DOPRI5_MAX_TOL 1e-1

/* return codes of dopri5_integrate */
#define DOPRI5_OK 0
#define DOPRI5_ERR_ARGS (-1)           /* t1 < t0, non-finite times, inadmissible settings */
#define DOPRI5_ERR_MAX_STEPS (-2)      /* more than max_steps attempted steps in one call */
#define DOPRI5_ERR_STEP_TOO_SMALL (-3) /* step size fell below 10*eps*|t| */
#define DOPRI5_ERR_RHS (-4)            /* model_derivatives failed at an accepted point */

typedef struct {
    /* settings (set by dopri5_init, may be changed by the caller between calls) */
    double rtol;     /* relative tolerance, > 0 */
    double atol;     /* absolute tolerance, > 0 */
    double hmax;     /* maximum step size, 0 = unlimited */
    long max_steps;  /* attempted steps per dopri5_integrate call */

    /* controller memory (carried between calls) */
    double h;        /* natural step size; 0 = choose an initial step on the next call */
    double log_errold; /* log(max(err, 1e-4)) of the last natural accepted step (beta
                        * stabilisation) */

    /* FSAL cache: k1 = f(t_k1, x) at the current point, valid if k1_valid */
    int k1_valid;
    double t_k1;
    double k1[MODEL_STATES_ALLOC];

    /* statistics (cumulative since dopri5_init / dopri5_reset_statistics) */
    long n_rhs;      /* calls of model_derivatives */
    long n_accept;   /* accepted steps */
    long n_reject;   /* rejected steps (error test failures and failed stage evaluations) */
} dopri5_ctx;

/* Initialise all fields: tolerances, no remembered step, empty cache, zero statistics. */
void dopri5_init(dopri5_ctx *ctx, double rtol, double atol);

#define DOPRI5_LOG_ERROLD_MIN (-9.210340371976184) /* log(1e-4): lower bound of errold */

/* Forget only the FSAL cache (call after something changed that the derivative depends on
 * but that does not call for a new initial step size). Inline: Model Exchange calls it at
 * every right-hand side. */
static inline void dopri5_invalidate_cache(dopri5_ctx *ctx)
{
    ctx->k1_valid = 0;
    ctx->t_k1 = 0.0;
}

/* Forget the step size and the FSAL cache (call after x, p or t changed externally);
 * tolerances and statistics are kept. */
static inline void dopri5_restart(dopri5_ctx *ctx)
{
    ctx->h = 0.0;
    ctx->log_errold = DOPRI5_LOG_ERROLD_MIN;
    dopri5_invalidate_cache(ctx);
}

void dopri5_reset_statistics(dopri5_ctx *ctx);

/* Integrate dx/dt = model_derivatives(t, x, p) from t0 to exactly t1 (t1 >= t0).
 * x (MODEL_N_STATES values) is advanced in place. On return *t_reached (may be NULL) is
 * the time of x: t1 on success, the last accepted time on failure. Returns DOPRI5_OK or
 * one of the DOPRI5_ERR_* codes. After DOPRI5_OK, ctx->k1 holds f(t1, x). */
int dopri5_integrate(dopri5_ctx *ctx, double t0, double t1, double *x, const double *p,
                     double *t_reached);

/* Inputs that vary within a call (Co-Simulation input interpolation): before every evaluation
 * of the right-hand side at time t, update(env, t) writes the inputs at t into the parameter
 * vector that was given to dopri5_integrate_inputs; non-zero: the evaluation failed. */
typedef struct {
    int (*update)(void *env, double t);
    void *env;
} dopri5_inputs;

/* dopri5_integrate with inputs updated before every evaluation (inputs == NULL: held inputs,
 * exactly dopri5_integrate). */
int dopri5_integrate_inputs(dopri5_ctx *ctx, double t0, double t1, double *x, const double *p,
                            const dopri5_inputs *inputs, double *t_reached);

/* NULL if every field of ctx is admissible (as dopri5_init and dopri5_integrate leave them:
 * tolerances in [DOPRI5_MIN_TOL, DOPRI5_MAX_TOL], 0 < max_steps <= DOPRI5_MAX_STEPS, finite
 * non-negative step sizes, finite errold and FSAL cache, non-negative counters), else the name of
 * the first field that is not. Used on FMU states that come from outside (de-serialised). */
const char *dopri5_check(const dopri5_ctx *ctx);

/* Human-readable text for a return code. */
const char *dopri5_error_string(int code);

PYSWEEP_HIDDEN_END

#endif
