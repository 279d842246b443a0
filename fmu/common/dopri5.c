/* dopri5.c: adaptive Dormand-Prince 5(4) integrator, see dopri5.h. */
#include "dopri5.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* Dormand-Prince coefficients (Hairer's DOPRI5) */
static const double c2 = 1.0 / 5.0, c3 = 3.0 / 10.0, c4 = 4.0 / 5.0, c5 = 8.0 / 9.0;
static const double a21 = 1.0 / 5.0;
static const double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
static const double a41 = 44.0 / 45.0, a42 = -56.0 / 15.0, a43 = 32.0 / 9.0;
static const double a51 = 19372.0 / 6561.0, a52 = -25360.0 / 2187.0, a53 = 64448.0 / 6561.0,
                    a54 = -212.0 / 729.0;
static const double a61 = 9017.0 / 3168.0, a62 = -355.0 / 33.0, a63 = 46732.0 / 5247.0,
                    a64 = 49.0 / 176.0, a65 = -5103.0 / 18656.0;
static const double a71 = 35.0 / 384.0, a73 = 500.0 / 1113.0, a74 = 125.0 / 192.0,
                    a75 = -2187.0 / 6784.0, a76 = 11.0 / 84.0;
/* error coefficients: 5th-order minus embedded 4th-order weights */
static const double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0, e4 = 71.0 / 1920.0,
                    e5 = -17253.0 / 339200.0, e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;

/* step-size control (Hairer's defaults) */
static const double SAFE = 0.9;
static const double FACMIN = 0.2;  /* hnew >= FACMIN * h */
static const double FACMAX = 10.0; /* hnew <= FACMAX * h */
static const double BETA = 0.04;   /* Lund stabilisation */
#define LOG_ERROLD_MIN DOPRI5_LOG_ERROLD_MIN

/* fmax/fmin are library calls without -ffast-math; operands here are finite */
#define MAX(a, b) ((a) > (b) ? (a) : (b))
#define MIN(a, b) ((a) < (b) ? (a) : (b))

void dopri5_init(dopri5_ctx *ctx, double rtol, double atol)
{
    memset(ctx, 0, sizeof(*ctx));
    ctx->rtol = rtol;
    ctx->atol = atol;
    ctx->hmax = 0.0;
    ctx->max_steps = DOPRI5_MAX_STEPS;
    dopri5_restart(ctx);
}

void dopri5_reset_statistics(dopri5_ctx *ctx)
{
    ctx->n_rhs = 0;
    ctx->n_accept = 0;
    ctx->n_reject = 0;
}

const char *dopri5_error_string(int code)
{
    switch (code) {
    case DOPRI5_OK: return "success";
    case DOPRI5_ERR_ARGS:
        return "invalid arguments (t1 < t0, non-finite time, tolerance outside [1e-14, 0.1] or "
               "bad step limits)";
    case DOPRI5_ERR_MAX_STEPS: return "maximum number of steps exceeded";
    case DOPRI5_ERR_STEP_TOO_SMALL: return "step size became too small";
    case DOPRI5_ERR_RHS: return "the model derivatives could not be evaluated";
    default: return "unknown error";
    }
}

static int tol_ok(double tol) { return tol >= DOPRI5_MIN_TOL && tol <= DOPRI5_MAX_TOL; }

/* the settings dopri5_integrate relies on for termination */
static int settings_ok(const dopri5_ctx *ctx)
{
    return tol_ok(ctx->rtol) && tol_ok(ctx->atol) && ctx->hmax >= 0.0 && isfinite(ctx->hmax) &&
           ctx->max_steps > 0 && ctx->max_steps <= DOPRI5_MAX_STEPS;
}

const char *dopri5_check(const dopri5_ctx *ctx)
{
    int i;
    if (!tol_ok(ctx->rtol)) return "rtol";
    if (!tol_ok(ctx->atol)) return "atol";
    if (!(ctx->hmax >= 0.0) || !isfinite(ctx->hmax)) return "hmax";
    if (ctx->max_steps <= 0 || ctx->max_steps > DOPRI5_MAX_STEPS) return "max_steps";
    if (!(ctx->h >= 0.0) || !isfinite(ctx->h)) return "h";
    if (!(ctx->log_errold >= LOG_ERROLD_MIN) || !(ctx->log_errold <= 0.0)) return "log_errold";
    if (ctx->k1_valid != 0 && ctx->k1_valid != 1) return "k1_valid";
    if (!isfinite(ctx->t_k1)) return "t_k1";
    for (i = 0; i < MODEL_N_STATES; i++)
        if (!isfinite(ctx->k1[i])) return "k1";
    if (ctx->n_rhs < 0 || ctx->n_accept < 0 || ctx->n_reject < 0) return "statistics";
    return NULL;
}

/* One evaluation of the right-hand side (inputs at t first, if they vary); non-zero if the
 * inputs or the model failed or the model returned a non-finite derivative. Inlined (as the
 * compiler did before it took the inputs): a call per stage costs ~6 % of a short DoStep. */
#if defined(__GNUC__)
#define RHS_INLINE __attribute__((always_inline)) static inline
#else
#define RHS_INLINE static
#endif
RHS_INLINE int rhs(dopri5_ctx *ctx, const dopri5_inputs *u, double t, const double *x, const double *p,
               double *dx)
{
    int i;
    ctx->n_rhs++;
    if (u && u->update(u->env, t) != 0) return 1;
    if (model_derivatives(t, x, p, dx) != 0) return 1;
    for (i = 0; i < MODEL_N_STATES; i++)
        if (!isfinite(dx[i])) return 1;
    return 0;
}

static double min_step(double t, double t1)
{
    double s = fmax(fabs(t), fabs(t1));
    return 10.0 * DBL_EPSILON * (s > 0.0 ? s : DBL_MIN);
}

/* Initial step size (Hairer's HINIT): f0 = f(t, x) is given. */
static double initial_step(dopri5_ctx *ctx, const dopri5_inputs *u, double t, const double *x,
                           const double *p, const double *f0)
{
    double y1[MODEL_STATES_ALLOC], f1[MODEL_STATES_ALLOC];
    double dnf = 0.0, dny = 0.0, der2 = 0.0, der12, h, h1;
    int i;

    for (i = 0; i < MODEL_N_STATES; i++) {
        double sk = ctx->atol + ctx->rtol * fabs(x[i]);
        dnf += (f0[i] / sk) * (f0[i] / sk);
        dny += (x[i] / sk) * (x[i] / sk);
    }
    if (dnf <= 1e-10 || dny <= 1e-10)
        h = 1e-6;
    else
        h = sqrt(dny / dnf) * 0.01;
    if (ctx->hmax > 0.0 && h > ctx->hmax) h = ctx->hmax;

    /* explicit Euler step to estimate the second derivative */
    for (i = 0; i < MODEL_N_STATES; i++) y1[i] = x[i] + h * f0[i];
    if (rhs(ctx, u, t + h, y1, p, f1) != 0) return 0.1 * h; /* the controller will adapt */
    for (i = 0; i < MODEL_N_STATES; i++) {
        double sk = ctx->atol + ctx->rtol * fabs(x[i]);
        double d = (f1[i] - f0[i]) / sk;
        der2 += d * d;
    }
    der2 = sqrt(der2) / h;
    der12 = fmax(der2, sqrt(dnf));
    if (der12 <= 1e-15)
        h1 = fmax(1e-6, h * 1e-3);
    else
        h1 = pow(0.01 / der12, 1.0 / 5.0);
    h = fmin(100.0 * h, h1);
    if (ctx->hmax > 0.0 && h > ctx->hmax) h = ctx->hmax;
    return h;
}

int dopri5_integrate(dopri5_ctx *ctx, double t0, double t1, double *x, const double *p,
                     double *t_reached)
{
    return dopri5_integrate_inputs(ctx, t0, t1, x, p, NULL, t_reached);
}

int dopri5_integrate_inputs(dopri5_ctx *ctx, double t0, double t1, double *x, const double *p,
                            const dopri5_inputs *u, double *t_reached)
{
    double k2[MODEL_STATES_ALLOC], k3[MODEL_STATES_ALLOC], k4[MODEL_STATES_ALLOC];
    double k5[MODEL_STATES_ALLOC], k6[MODEL_STATES_ALLOC], k7[MODEL_STATES_ALLOC];
    double y[MODEL_STATES_ALLOC], ynew[MODEL_STATES_ALLOC];
    double *k1 = ctx->k1;
    const double expo1 = 0.2 - BETA * 0.75;
    double t = t0, h;
    long nstep = 0;
    int reject = 0, status = DOPRI5_OK, i;

    if (t_reached) *t_reached = t0;
    if (!isfinite(t0) || !isfinite(t1) || t1 < t0 || !settings_ok(ctx)) return DOPRI5_ERR_ARGS;
    if (MODEL_N_STATES == 0) {
        if (t_reached) *t_reached = t1;
        return DOPRI5_OK;
    }

    if (!ctx->k1_valid || ctx->t_k1 != t0) {
        if (rhs(ctx, u, t0, x, p, k1) != 0) return DOPRI5_ERR_RHS;
        ctx->k1_valid = 1;
        ctx->t_k1 = t0;
    }
    if (t1 == t0) return DOPRI5_OK;

    if (!(ctx->h > 0.0) || !isfinite(ctx->h)) {
        ctx->h = initial_step(ctx, u, t0, x, p, k1);
        ctx->log_errold = LOG_ERROLD_MIN;
    }
    h = ctx->h;

    for (;;) {
        double hs = h, tnew, err = 0.0, lerr;
        int last = 0, ok;

        if (nstep >= ctx->max_steps) {
            status = DOPRI5_ERR_MAX_STEPS;
            break;
        }
        nstep++;

        if (ctx->hmax > 0.0 && hs > ctx->hmax) hs = ctx->hmax;
        if (t + 1.01 * hs >= t1) { /* clip (or stretch by <= 1%) to land exactly on t1 */
            hs = t1 - t;
            last = 1;
        }
        tnew = last ? t1 : t + hs;

        /* the six new stages */
        for (i = 0; i < MODEL_N_STATES; i++) y[i] = x[i] + hs * a21 * k1[i];
        ok = rhs(ctx, u, t + c2 * hs, y, p, k2) == 0;
        if (ok) {
            for (i = 0; i < MODEL_N_STATES; i++) y[i] = x[i] + hs * (a31 * k1[i] + a32 * k2[i]);
            ok = rhs(ctx, u, t + c3 * hs, y, p, k3) == 0;
        }
        if (ok) {
            for (i = 0; i < MODEL_N_STATES; i++)
                y[i] = x[i] + hs * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
            ok = rhs(ctx, u, t + c4 * hs, y, p, k4) == 0;
        }
        if (ok) {
            for (i = 0; i < MODEL_N_STATES; i++)
                y[i] = x[i] + hs * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
            ok = rhs(ctx, u, t + c5 * hs, y, p, k5) == 0;
        }
        if (ok) {
            for (i = 0; i < MODEL_N_STATES; i++)
                y[i] = x[i] + hs * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] +
                                    a65 * k5[i]);
            ok = rhs(ctx, u, tnew, y, p, k6) == 0;
        }
        if (ok) {
            for (i = 0; i < MODEL_N_STATES; i++)
                ynew[i] = x[i] + hs * (a71 * k1[i] + a73 * k3[i] + a74 * k4[i] + a75 * k5[i] +
                                       a76 * k6[i]);
            ok = rhs(ctx, u, tnew, ynew, p, k7) == 0;
        }
        if (ok) {
            for (i = 0; i < MODEL_N_STATES; i++) {
                double e = hs * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] +
                                 e7 * k7[i]);
                double ax = fabs(x[i]), an = fabs(ynew[i]);
                double sk = ctx->atol + ctx->rtol * MAX(ax, an);
                err += (e / sk) * (e / sk);
                if (!isfinite(ynew[i])) err = NAN; /* an infinite state passes e/sk = 0 */
            }
            err = sqrt(err / (double)MODEL_STATES_ALLOC); /* = N (N == 0 returned early) */
            ok = isfinite(err); /* NaN or Inf: treat like a failed evaluation */
        }

        if (!ok) { /* stage evaluation failed: treat as a rejected step */
            ctx->n_reject++;
            reject = 1;
            h = FACMIN * hs;
            if (h < min_step(t, t1)) {
                status = DOPRI5_ERR_STEP_TOO_SMALL;
                break;
            }
            continue;
        }

        /* one log and one exp per step instead of two pow calls:
         * fac = err^expo1 / errold^BETA, log(errold) is kept in the context */
        lerr = log(err); /* -inf for err == 0: fac = 0, clamped below */
        if (err <= 1.0) { /* accepted */
            double fac = exp(expo1 * lerr - BETA * ctx->log_errold) / SAFE, hnew;
            fac = MAX(1.0 / FACMAX, MIN(1.0 / FACMIN, fac));
            hnew = hs / fac;
            if (ctx->hmax > 0.0 && hnew > ctx->hmax) hnew = ctx->hmax;
            if (reject && hnew > hs) hnew = hs;

            t = tnew;
            memcpy(x, ynew, sizeof(double) * MODEL_N_STATES);
            memcpy(k1, k7, sizeof(double) * MODEL_N_STATES);
            ctx->t_k1 = t;
            ctx->n_accept++;
            reject = 0;

            /* The last step of a call, clipped (or stretched) to land on t1, does not
             * update the controller: h keeps the natural step size (possibly reduced by a
             * rejection in this call) and errold the error of the last natural step. */
            if (last) break;
            h = hnew;
            ctx->log_errold = MAX(lerr, LOG_ERROLD_MIN);
            if (h < min_step(t, t1)) {
                status = DOPRI5_ERR_STEP_TOO_SMALL;
                break;
            }
        } else { /* rejected */
            double fac11 = exp(expo1 * lerr);
            h = hs / MIN(1.0 / FACMIN, fac11 / SAFE);
            ctx->n_reject++;
            reject = 1;
            if (h < min_step(t, t1)) {
                status = DOPRI5_ERR_STEP_TOO_SMALL;
                break;
            }
        }
    }

    ctx->h = h;
    if (t_reached) *t_reached = t;
    return status;
}
