/* An independent compiled Lyapunov chart of the HIM-HAS-NVAI model (nondimensional form), the
 * reference of issue 26 goal 3 ("paper --full <= 2.5x the independent compiled chart, in CPU time").
 *
 * Independent of pysweep: nothing here includes or links pysweep's generated model code, its FMU
 * glue or fmu/ sources. The right-hand side and its Jacobian are written by hand from the
 * equations of modelica/NVAI/MODEL.md ("Written out, with ' = d/dtau"), with the parameter values
 * of modelica/NVAI/HIMHASNVAINondimensional.mo. States (yH, yH', ya, ya', yN, yN').
 *
 * Method (the textbook one): Benettin's algorithm on the variational equations for the two
 * largest exponents, modified Gram-Schmidt once per forcing period, a hand-written Dormand-Prince
 * 5(4) integrator (FSAL, Hairer's step-size control, rtol = atol on all 18 components of the
 * augmented system). Per point: n_transient periods of the trajectory, then n_lyap periods of
 * the trajectory with two tangent vectors; the state after the first n_handoff of those periods
 * (the transient + the recorded periods of a pysweep point) is handed on to the next point. Each
 * Omega column is a forward sweep in F from rest and a backward sweep from the forward sweep's
 * last hand-off state. Every point integrates whole periods from tau = 0 (phase 0 at hand-off).
 *
 * Class (the point rule on lambda1, with tol): chaotic if lambda1 > tol, periodic if
 * lambda1 < -tol, quasi-periodic otherwise (hyperchaotic counts as chaotic). Also printed: the
 * 95 % batch-means half-width of lambda1 (10 batches, Student t = 2.262), so that the points whose
 * estimate lies within its own uncertainty of a threshold can be told apart; it decides nothing.
 *
 * Usage:
 *   reference_chart chart OM_LO OM_HI N_OM F_LO F_HI N_F N_TRANSIENT N_HANDOFF N_LYAP RTOL TOL JOBS
 *                         [EPS SEED COLUMNS]
 *       one line per point: "P dir j i Omega F class lambda1 lambda2 halfwidth1 steps status"
 *       (dir 0 forward, 1 backward; class 0 periodic, 1 quasi-periodic, 2 chaotic, -1 failed),
 *       then "T cpu_s wall_s steps" (CPU: user + sys of this process and its workers).
 *       EPS > 0: the reference's own sensitivity: every point's start state is multiplied by
 *       (1 + EPS u), u uniform in [-1, 1] per state (a generator seeded by SEED and the column);
 *       COLUMNS: the Omega column indices to run, comma-separated (the others are "not_run").
 *   reference_chart point F OMEGA N_TRANSIENT N_LYAP RTOL TOL   one point from rest, one "P" line.
 *   reference_chart selftest    the hand Jacobian against central differences of the RHS.
 *
 * Parallel: JOBS worker processes (fork) take Omega columns from a shared counter.
 */
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define NS 6             /* states */
#define NV 2             /* tangent vectors (exponents) */
#define NA (NS * (1 + NV)) /* augmented dimension */
#define NBATCH 10

/* Table 1 scaled values, as in HIMHASNVAINondimensional.mo */
static const double zeta1 = 0.034, zeta2 = 0.13, zeta3 = 0.0083, zeta4 = 0.052;
static const double kr1 = 0.21, kr2 = 0.052, kr3 = 0.014, krnl1 = 3.27e-6, krnl2 = 1.90e-8;
static const double alpha = 17.15, alpha2 = 1.12;

typedef struct { double F, Om; } forcing;

/* y' = f(t, y) for the first NS components; with n == NA also the tangent vectors J(t, y) v. */
static void rhs(double t, const double *y, double *dy, int n, const forcing *p) {
    const double yH = y[0], vH = y[1], ya = y[2], va = y[3], yN = y[4], vN = y[5];
    const double d = yH - yN;
    dy[0] = vH;
    dy[1] = -2 * zeta1 * vH - yH - 2 * zeta2 * (vH - va) - kr1 * (yH - ya) - 2 * zeta3 * (vH - vN)
            - kr2 * d - krnl1 * yH * yH * yH - krnl2 * d * d * d + p->F * p->Om * p->Om * sin(p->Om * t);
    dy[2] = va;
    dy[3] = -alpha2 * (kr3 * ya + 2 * zeta4 * va + kr1 * (ya - yH) + 2 * zeta2 * (va - vH));
    dy[4] = vN;
    dy[5] = -alpha * (2 * zeta3 * (vN - vH) - kr2 * d - krnl2 * d * d * d);
    if (n == NS)
        return;
    /* the Jacobian's non-constant entries */
    const double kd = kr2 + 3 * krnl2 * d * d;         /* d(spring force of the absorber)/d(d) */
    const double kH = 1 + kr1 + kd + 3 * krnl1 * yH * yH; /* -d(vH')/d(yH) */
    const double cH = 2 * (zeta1 + zeta2 + zeta3);
    for (int k = 0; k < NV; ++k) {
        const double *v = y + NS * (1 + k);
        double *dv = dy + NS * (1 + k);
        dv[0] = v[1];
        dv[1] = -kH * v[0] - cH * v[1] + kr1 * v[2] + 2 * zeta2 * v[3] + kd * v[4] + 2 * zeta3 * v[5];
        dv[2] = v[3];
        dv[3] = -alpha2 * ((kr3 + kr1) * v[2] + 2 * (zeta4 + zeta2) * v[3] - kr1 * v[0] - 2 * zeta2 * v[1]);
        dv[4] = v[5];
        dv[5] = -alpha * (2 * zeta3 * (v[5] - v[1]) - kd * (v[0] - v[4]));
    }
}

/* Dormand-Prince 5(4) coefficients (Dormand & Prince 1980; Hairer, Norsett & Wanner, Table 5.2) */
static const double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
static const double a21 = 1.0 / 5;
static const double a31 = 3.0 / 40, a32 = 9.0 / 40;
static const double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
static const double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
static const double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                    a65 = -5103.0 / 18656;
static const double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
/* b - b_hat (the 4th-order solution's weights), for the error estimate */
static const double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                    e6 = 22.0 / 525, e7 = -1.0 / 40;

typedef struct {
    double rtol, atol, h;   /* h: the step size carried from one call to the next (0: choose) */
    double k1[NA];          /* f at the current point (FSAL) */
    int k1_valid;
    long steps, rejected;
} dopri;

static double initial_step(const double *y, int n, double t, const forcing *p, dopri *s) {
    /* Hairer's starting step (HNW I, Sec. II.4) */
    double f0[NA], y1[NA], f1[NA], d0 = 0, d1 = 0, d2 = 0;
    rhs(t, y, f0, n, p);
    for (int i = 0; i < n; ++i) {
        double sc = s->atol + s->rtol * fabs(y[i]);
        d0 += (y[i] / sc) * (y[i] / sc);
        d1 += (f0[i] / sc) * (f0[i] / sc);
    }
    d0 = sqrt(d0 / n), d1 = sqrt(d1 / n);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    for (int i = 0; i < n; ++i) y1[i] = y[i] + h0 * f0[i];
    rhs(t + h0, y1, f1, n, p);
    for (int i = 0; i < n; ++i) {
        double sc = s->atol + s->rtol * fabs(y[i]);
        d2 += ((f1[i] - f0[i]) / sc) * ((f1[i] - f0[i]) / sc);
    }
    d2 = sqrt(d2 / n) / h0;
    double m = fmax(d1, d2);
    double h1 = m <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / m, 1.0 / 5);
    return fmin(100 * h0, h1);
}

/* Integrate y (n components) from t0 to t1; 0 on success, -1 on failure (step size underflow,
 * a non-finite state, too many steps). */
static int integrate(double *y, int n, double t0, double t1, const forcing *p, dopri *s) {
    double k2[NA], k3[NA], k4[NA], k5[NA], k6[NA], k7[NA], yt[NA], yn[NA];
    double t = t0;
    if (!s->k1_valid) {
        rhs(t, y, s->k1, n, p);
        s->k1_valid = 1;
    }
    if (s->h <= 0)
        s->h = initial_step(y, n, t, p, s);
    double h = s->h;
    int last = 0, rejected_before = 0;
    for (long guard = 0; guard < 10000000L; ++guard) {
        if (t + 1.01 * h >= t1) {  /* land on t1 exactly */
            h = t1 - t;
            last = 1;
        }
        const double *k1 = s->k1;
        for (int i = 0; i < n; ++i) yt[i] = y[i] + h * a21 * k1[i];
        rhs(t + c2 * h, yt, k2, n, p);
        for (int i = 0; i < n; ++i) yt[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]);
        rhs(t + c3 * h, yt, k3, n, p);
        for (int i = 0; i < n; ++i) yt[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
        rhs(t + c4 * h, yt, k4, n, p);
        for (int i = 0; i < n; ++i) yt[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
        rhs(t + c5 * h, yt, k5, n, p);
        for (int i = 0; i < n; ++i)
            yt[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]);
        rhs(t + h, yt, k6, n, p);
        for (int i = 0; i < n; ++i)
            yn[i] = y[i] + h * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i]);
        rhs(t + h, yn, k7, n, p);
        double err = 0;
        for (int i = 0; i < n; ++i) {
            double ei = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7[i]);
            double sc = s->atol + s->rtol * fmax(fabs(y[i]), fabs(yn[i]));
            err += (ei / sc) * (ei / sc);
        }
        err = sqrt(err / n);
        if (!isfinite(err))
            return -1;
        if (err <= 1.0) {  /* accept */
            t = last ? t1 : t + h;
            memcpy(y, yn, sizeof(double) * n);
            memcpy(s->k1, k7, sizeof(double) * n);
            s->steps++;
            double fac = err > 0 ? 0.9 * pow(err, -0.2) : 10.0;
            fac = fmin(10.0, fmax(0.2, fac));
            if (rejected_before)
                fac = fmin(1.0, fac);
            rejected_before = 0;
            if (last) {
                /* keep the step the controller wanted, not the shortened last one */
                if (h * fac > s->h)
                    s->h = h * fac;
                return 0;
            }
            h *= fac;
            s->h = h;
        } else {
            s->rejected++;
            rejected_before = 1;
            last = 0;
            h *= fmax(0.2, 0.9 * pow(err, -0.2));
            if (fabs(h) < 1e-14 * fmax(1.0, fabs(t)))
                return -1;
        }
    }
    return -1;
}

/* Modified Gram-Schmidt of the NV tangent vectors in y[NS..]; the norms go to r[]. */
static void gram_schmidt(double *y, double *r) {
    for (int k = 0; k < NV; ++k) {
        double *v = y + NS * (1 + k);
        for (int j = 0; j < k; ++j) {
            const double *u = y + NS * (1 + j);
            double dot = 0;
            for (int i = 0; i < NS; ++i) dot += u[i] * v[i];
            for (int i = 0; i < NS; ++i) v[i] -= dot * u[i];
        }
        double nrm = 0;
        for (int i = 0; i < NS; ++i) nrm += v[i] * v[i];
        nrm = sqrt(nrm);
        r[k] = nrm;
        for (int i = 0; i < NS; ++i) v[i] /= nrm;
    }
}

typedef struct {
    int cls;          /* 0 periodic, 1 quasi-periodic, 2 chaotic, -1 failed */
    double lam[NV];
    double half1;     /* 95 % batch-means half-width of lambda1 */
    long steps;
} point_result;

static int classify(double lam1, double tol) {
    if (!isfinite(lam1))
        return -1;
    return lam1 > tol ? 2 : (lam1 < -tol ? 0 : 1);
}

/* One point from state x (NS): transient, then the spectrum; x becomes the hand-off state. */
static point_result run_point(double *x, double F, double Om, int n_transient, int n_handoff, int n_lyap,
                              double rtol, double tol) {
    point_result res = {-1, {NAN, NAN}, NAN, 0};
    forcing p = {F, Om};
    const double T = 2 * M_PI / Om;
    dopri s = {rtol, rtol, 0, {0}, 0, 0, 0};
    double y[NA];
    memcpy(y, x, sizeof(double) * NS);
    for (int k = 0; k < n_transient; ++k) {
        if (integrate(y, NS, 0.0, T, &p, &s) != 0)
            return res;
        s.k1_valid = 0;  /* every period restarts at tau = 0 (the forcing is T-periodic) */
    }
    /* fixed, deterministic start vectors, orthonormalised */
    for (int k = 0; k < NV; ++k)
        for (int i = 0; i < NS; ++i) y[NS * (1 + k) + i] = (k == 0) ? 1.0 : (i % 2 ? 1.0 : -0.5 * (i + 1));
    double r[NV], sum[NV] = {0}, batch[NBATCH] = {0};
    gram_schmidt(y, r);
    dopri sv = {rtol, rtol, s.h, {0}, 0, 0, 0};
    for (int k = 0; k < n_lyap; ++k) {
        if (integrate(y, NA, 0.0, T, &p, &sv) != 0)
            return res;
        sv.k1_valid = 0;
        gram_schmidt(y, r);
        for (int j = 0; j < NV; ++j) sum[j] += log(r[j]);
        batch[(long)k * NBATCH / n_lyap] += log(r[0]);
        if (k + 1 == n_handoff)
            memcpy(x, y, sizeof(double) * NS);
    }
    if (n_handoff > n_lyap || n_handoff <= 0)
        memcpy(x, y, sizeof(double) * NS);
    for (int j = 0; j < NV; ++j) res.lam[j] = sum[j] / (n_lyap * T);
    /* batch means of lambda1 (equal batches up to rounding of n_lyap / NBATCH) */
    double mean = 0, var = 0, b[NBATCH];
    for (int q = 0; q < NBATCH; ++q) {
        long lo = ((long)q * n_lyap + NBATCH - 1) / NBATCH, hi = ((long)(q + 1) * n_lyap + NBATCH - 1) / NBATCH;
        b[q] = batch[q] / ((hi - lo) * T);
        mean += b[q] / NBATCH;
    }
    for (int q = 0; q < NBATCH; ++q) var += (b[q] - mean) * (b[q] - mean) / (NBATCH - 1);
    res.half1 = 2.262 * sqrt(var / NBATCH);
    res.cls = classify(res.lam[0], tol);
    res.steps = s.steps + sv.steps;
    for (int i = 0; i < NS; ++i)
        if (!isfinite(x[i]))
            res.cls = -1;
    return res;
}

static double cpu_seconds(void) {
    struct rusage a, b;
    getrusage(RUSAGE_SELF, &a);
    getrusage(RUSAGE_CHILDREN, &b);
    return a.ru_utime.tv_sec + a.ru_stime.tv_sec + b.ru_utime.tv_sec + b.ru_stime.tv_sec
           + 1e-6 * (a.ru_utime.tv_usec + a.ru_stime.tv_usec + b.ru_utime.tv_usec + b.ru_stime.tv_usec);
}

static double wall_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double grid(double lo, double hi, int n, int i) { return n > 1 ? lo + (hi - lo) * i / (n - 1) : lo; }

/* x_i *= 1 + eps u_i, u_i uniform in [-1, 1] from the generator state *g (64-bit LCG, Knuth's MMIX) */
static void perturb(double *x, double eps, unsigned long long *g) {
    for (int i = 0; i < NS; ++i) {
        *g = *g * 6364136223846793005ULL + 1442695040888963407ULL;
        double u = (double)(*g >> 11) / 9007199254740992.0 * 2 - 1;
        x[i] *= 1 + eps * u;
    }
}

static int chart(int argc, char **argv) {
    if (argc != 14 && argc != 17) {
        fprintf(stderr, "chart: 12 or 15 arguments expected\n");
        return 2;
    }
    double om_lo = atof(argv[2]), om_hi = atof(argv[3]);
    int n_om = atoi(argv[4]);
    double f_lo = atof(argv[5]), f_hi = atof(argv[6]);
    int n_f = atoi(argv[7]), n_tr = atoi(argv[8]), n_ho = atoi(argv[9]), n_ly = atoi(argv[10]);
    double rtol = atof(argv[11]), tol = atof(argv[12]);
    int jobs = atoi(argv[13]);
    double eps = argc == 17 ? atof(argv[14]) : 0.0;
    unsigned long long seed = argc == 17 ? strtoull(argv[15], NULL, 10) : 0;
    int columns[4096], n_cols = 0;
    if (argc == 17) {
        for (char *tok = strtok(argv[16], ","); tok && n_cols < 4096; tok = strtok(NULL, ","))
            if (atoi(tok) >= 0 && atoi(tok) < n_om)
                columns[n_cols++] = atoi(tok);
    } else {
        for (int j = 0; j < n_om && j < 4096; ++j) columns[n_cols++] = j;
    }
    if (n_om < 1 || n_f < 1 || n_ly < NBATCH || jobs < 1) {
        fprintf(stderr, "chart: bad grid or counts\n");
        return 2;
    }
    double w0 = wall_seconds();
    size_t npts = (size_t)2 * n_om * n_f;
    /* shared: the next column to take, then the results */
    size_t bytes = sizeof(long) + npts * sizeof(point_result);
    void *mem = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (mem == MAP_FAILED) {
        perror("mmap");
        return 1;
    }
    long *next = (long *)mem;
    point_result *out = (point_result *)((char *)mem + sizeof(long));
    *next = 0;
    for (size_t q = 0; q < npts; ++q) out[q].cls = -2;  /* not run */
    for (int w = 0; w < jobs; ++w) {
        pid_t pid = fork();
        if (pid < 0) {
            perror("fork");
            return 1;
        }
        if (pid > 0)
            continue;
        for (;;) {
            long c = __atomic_fetch_add(next, 1, __ATOMIC_SEQ_CST);
            if (c >= n_cols)
                break;
            long j = columns[c];
            double Om = grid(om_lo, om_hi, n_om, (int)j);
            double x[NS] = {0};
            unsigned long long g = seed * 1000003ULL + (unsigned long long)j + 1;
            int ok = 1;
            for (int i = 0; i < n_f && ok; ++i) {  /* forward from rest */
                if (eps > 0)
                    perturb(x, eps, &g);
                point_result r = run_point(x, grid(f_lo, f_hi, n_f, i), Om, n_tr, n_ho, n_ly, rtol, tol);
                out[(size_t)j * n_f + i] = r;
                ok = r.cls >= 0;
            }
            for (int i = n_f - 1; i >= 0 && ok; --i) {  /* backward from the forward sweep's end */
                if (eps > 0)
                    perturb(x, eps, &g);
                point_result r = run_point(x, grid(f_lo, f_hi, n_f, i), Om, n_tr, n_ho, n_ly, rtol, tol);
                out[((size_t)n_om + j) * n_f + i] = r;
                ok = r.cls >= 0;
            }
        }
        _exit(0);
    }
    int failed = 0;
    for (int w = 0; w < jobs; ++w) {
        int st;
        wait(&st);
        failed |= !(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    }
    long steps = 0;
    for (int d = 0; d < 2; ++d)
        for (int j = 0; j < n_om; ++j)
            for (int i = 0; i < n_f; ++i) {
                point_result r = out[((size_t)d * n_om + j) * n_f + i];
                steps += r.cls >= 0 ? r.steps : 0;
                printf("P %d %d %d %.17g %.17g %d %.10g %.10g %.4g %ld %s\n", d, j, i, grid(om_lo, om_hi, n_om, j),
                       grid(f_lo, f_hi, n_f, i), r.cls < 0 ? -1 : r.cls, r.lam[0], r.lam[1], r.half1, r.steps,
                       r.cls >= 0 ? "ok" : (r.cls == -2 ? "not_run" : "failed"));
            }
    printf("T %.3f %.3f %ld\n", cpu_seconds(), wall_seconds() - w0, steps);
    return failed;
}

static int point(int argc, char **argv) {
    if (argc != 8) {
        fprintf(stderr, "point: 6 arguments expected\n");
        return 2;
    }
    double x[NS] = {0};
    double F = atof(argv[2]), Om = atof(argv[3]);
    int n_ly = atoi(argv[5]);
    point_result r = run_point(x, F, Om, atoi(argv[4]), n_ly, n_ly, atof(argv[6]), atof(argv[7]));
    printf("P 0 0 0 %.17g %.17g %d %.10g %.10g %.4g %ld %s\n", Om, F, r.cls, r.lam[0], r.lam[1], r.half1, r.steps,
           r.cls >= 0 ? "ok" : "failed");
    return r.cls < 0;
}

static int selftest(void) {
    /* J v by the hand Jacobian against central differences of f, at a few states */
    forcing p = {300.0, 1.7};
    double worst = 0;
    unsigned s = 12345;
    for (int trial = 0; trial < 20; ++trial) {
        double y[NA], dy[NA];
        for (int i = 0; i < NA; ++i) {
            s = s * 1103515245u + 12345u;
            y[i] = ((s >> 8) % 20001) / 100.0 - 100.0;  /* states in [-100, 100] (chart amplitudes) */
        }
        rhs(0.3, y, dy, NA, &p);
        for (int k = 0; k < NV; ++k) {
            const double *v = y + NS * (1 + k);
            double yp[NS], ym[NS], fp[NS], fm[NS], h = 1e-4;
            for (int i = 0; i < NS; ++i) yp[i] = y[i] + h * v[i], ym[i] = y[i] - h * v[i];
            rhs(0.3, yp, fp, NS, &p);
            rhs(0.3, ym, fm, NS, &p);
            for (int i = 0; i < NS; ++i) {
                double fd = (fp[i] - fm[i]) / (2 * h), e = fabs(fd - dy[NS * (1 + k) + i]) / fmax(1.0, fabs(fd));
                worst = fmax(worst, e);
            }
        }
    }
    printf("selftest: max relative |J v - central difference| = %.3g\n", worst);
    return worst < 1e-6 ? 0 : 1;
}

int main(int argc, char **argv) {
    if (argc >= 2 && strcmp(argv[1], "chart") == 0)
        return chart(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "point") == 0)
        return point(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "selftest") == 0)
        return selftest();
    fprintf(stderr, "usage: reference_chart chart|point|selftest ... (see the source's header)\n");
    return 2;
}
