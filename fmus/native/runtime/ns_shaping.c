/* Reference shaping for the native runtime: controllers/shaping.py in C, and the references it shapes
 * (controllers/reference.py).
 *
 * With ref_target 0 the law tracks the y* on which the actuated coordinate q1 follows the user's x*:
 * the bounded solution z* of the zero dynamics z'' = accel(z, z', x*, x*', x*'') by Fourier
 * collocation with a chord iteration, solved once when initialisation ends, then
 * y* = x* - psi(z*) as the closed-form x* jet plus the Fourier series of -psi(z*). The algorithm,
 * its grid sizes, refinement rule, stop criteria and kept modes are shaping.py's, named the same,
 * so that the two agree to round-off (tests/test_native_shaping.py). The FFT is written here, a
 * radix-2 one: a native FMU links nothing but libc and libm. Every buffer is allocated by
 * ns_shape (at exitInitializationMode) and released by ns_shaped_free; ns_shaped_jet, which a
 * step calls, allocates nothing.
 *
 * A centre's step (a^2 < 0, the hanging load) has no bounded z* at rest on both sides: it is shaped
 * forward in time instead (ns_forward_jet, shaping.py ForwardShapedReference), z* from rest by RK4
 * on a fixed grid from the step's start, with the plant's psi jet; its memo is in the caller's
 * ns_forward, nothing allocated.
 */
#include "ns_runtime.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* controllers/shaping.py's constants */
#define MARGIN 25.0
#define TAIL 1e-13
#define TOLERANCE 1e-14
#define MAX_ITERATIONS 200
#define RESONANCE 1e-6
#define KEEP 1e-17
#define MAX_POINTS 65536
#define POINTS_PER_CONSTANT 16.0
#define STEPS_PER_CONSTANT 256.0
#define ANCHOR 16  /* ns_shaped_jet: modes per libm cos and sin (the rest by rotation: a step's 1024 modes cost 64) */

/* ---- references: controllers/reference.py ---- */

static double binomial(int n, int k)
{
    double c = 1.0;
    int i;
    for (i = 1; i <= k; i++) c = c * (double)(n - k + i) / (double)i;  /* exact: every partial product is C(n-k+i, i) */
    return c;
}

int ns_reference_init(ns_reference *r, int shape, double offset, double amplitude, double period, double start,
                      int smoothness)
{
    int j, i;
    memset(r, 0, sizeof *r);
    if (smoothness < NS_ORDER || smoothness > NS_MAX_SMOOTHNESS) return NS_ERROR;
    r->shape = shape;
    r->offset = offset;
    r->amplitude = amplitude;
    r->period = period;
    r->start = start;
    r->smoothness = smoothness;
    /* _step_coefficients: u^(n+1) sum_j C(n+j, j) (1-u)^j, monomials u^0 .. u^(2n+1) */
    for (j = 0; j <= smoothness; j++)
        for (i = 0; i <= j; i++)
            r->step[smoothness + 1 + i] += binomial(smoothness + j, j) * binomial(j, i) * (i % 2 ? -1.0 : 1.0);
    return NS_OK;
}

void ns_reference_jet(const ns_reference *r, double t, double out[NS_ORDER + 1])
{
    double tau = t - r->start, a = r->amplitude, period = r->period;
    int order, p;
    out[0] = r->offset;
    out[1] = out[2] = out[3] = out[4] = 0.0;
    if (r->shape == 0 || tau <= 0.0) return;
    if (r->shape == 1) {
        double w = 2.0 * M_PI / period, s = sin(w * tau), c = cos(w * tau);
        out[0] = r->offset + a * s;
        out[1] = a * w * c;
        out[2] = -a * pow(w, 2) * s;
        out[3] = -a * pow(w, 3) * c;
        out[4] = a * pow(w, 4) * s;
        return;
    }
    if (tau >= period) { out[0] = r->offset + a; return; }
    {   /* Reference._smooth_step: the degree-(2n + 1) polynomial, C^n at both ends */
        double s = tau / period;
        for (order = 0; order <= NS_ORDER; order++) {
            double total = 0.0;
            for (p = order; p <= 2 * r->smoothness + 1; p++) {
                double c = r->step[p], perm = 1.0;
                int k;
                if (c == 0.0) continue;
                for (k = 0; k < order; k++) perm *= (double)(p - k);
                total += c * perm * pow(s, (double)(p - order));
            }
            out[order] = a * total / pow(period, (double)order);
        }
        out[0] += r->offset;
    }
}

/* ---- the FFT ---- */

typedef struct {
    int n;
    double *cos_, *sin_;   /* e^{-2 pi i k / n}, k < n/2, each from libm (no recurrence: no drift) */
    double *re, *im;       /* the transform's work arrays, n each */
} fft_plan;

static int fft_plan_make(fft_plan *f, int n)
{
    int k;
    f->n = n;
    f->cos_ = (double *)malloc(sizeof(double) * (size_t)(n / 2));
    f->sin_ = (double *)malloc(sizeof(double) * (size_t)(n / 2));
    f->re = (double *)malloc(sizeof(double) * (size_t)n);
    f->im = (double *)malloc(sizeof(double) * (size_t)n);
    if (f->cos_ == NULL || f->sin_ == NULL || f->re == NULL || f->im == NULL) return NS_ERROR;
    for (k = 0; k < n / 2; k++) {
        double angle = 2.0 * M_PI * (double)k / (double)n;
        f->cos_[k] = cos(angle);
        f->sin_[k] = sin(angle);
    }
    return NS_OK;
}

static void fft_plan_free(fft_plan *f)
{
    free(f->cos_); free(f->sin_); free(f->re); free(f->im);
    memset(f, 0, sizeof *f);
}

/* In place on (re, im): X_k = sum_j x_j e^{-+2 pi i jk/n} (sign -1: forward), unnormalised; iterative radix 2. */
static void fft(fft_plan *f, int sign)
{
    int n = f->n, i, j, len;
    double *re = f->re, *im = f->im;
    for (i = 1, j = 0; i < n; i++) {  /* bit reversal */
        int bit = n >> 1;
        for (; j & bit; bit >>= 1) j ^= bit;
        j ^= bit;
        if (i < j) {
            double t = re[i]; re[i] = re[j]; re[j] = t;
            t = im[i]; im[i] = im[j]; im[j] = t;
        }
    }
    for (len = 2; len <= n; len <<= 1) {
        int half = len >> 1, stride = n / len, start, k;
        for (start = 0; start < n; start += len)
            for (k = 0; k < half; k++) {
                double wr = f->cos_[k * stride], wi = sign < 0 ? -f->sin_[k * stride] : f->sin_[k * stride];
                int a = start + k, b = a + half;
                double xr, xi;
                xr = re[b] * wr - im[b] * wi;
                xi = re[b] * wi + im[b] * wr;
                re[b] = re[a] - xr; im[b] = im[a] - xi;
                re[a] = re[a] + xr; im[a] = im[a] + xi;
            }
    }
}

/* numpy.fft.rfft: c_k = sum_j x_j e^{-2 pi i jk/n}, k = 0 .. n/2 (c as re, im pairs) */
static void rfft(fft_plan *f, const double *x, double *c)
{
    int n = f->n, k;
    for (k = 0; k < n; k++) { f->re[k] = x[k]; f->im[k] = 0.0; }
    fft(f, -1);
    for (k = 0; k <= n / 2; k++) { c[2 * k] = f->re[k]; c[2 * k + 1] = f->im[k]; }
}

/* numpy.fft.irfft(c, n): the real x whose rfft is c (the imaginary parts of c_0 and c_{n/2} ignored) */
static void irfft(fft_plan *f, const double *c, double *x)
{
    int n = f->n, k;
    f->re[0] = c[0]; f->im[0] = 0.0;
    f->re[n / 2] = c[n]; f->im[n / 2] = 0.0;
    for (k = 1; k < n / 2; k++) {
        f->re[k] = c[2 * k]; f->im[k] = c[2 * k + 1];
        f->re[n - k] = c[2 * k]; f->im[n - k] = -c[2 * k + 1];
    }
    fft(f, 1);
    for (k = 0; k < n; k++) x[k] = f->re[k] * (1.0 / n);
}

/* ---- shaping: controllers/shaping.py ---- */

struct ns_shaped {
    double first, length, origin;
    int periodic, points, modes;
    double tilt;
    double *omega;   /* modes */
    double *coef;    /* (NS_ORDER + 1) x modes, re and im: c_nm = w_m (i omega_m)^n */
};

typedef struct {   /* the solver's buffers on one grid */
    int n;
    fft_plan f;
    double *x, *dx, *ddx, *z, *dz, *rhs, *fresh, *omega, *inverse, *z_hat, *work;
} grid;

static void grid_free(grid *g)
{
    fft_plan_free(&g->f);
    free(g->x); free(g->dx); free(g->ddx); free(g->z); free(g->dz); free(g->rhs); free(g->fresh);
    free(g->omega); free(g->inverse); free(g->z_hat); free(g->work);
    memset(g, 0, sizeof *g);
}

static int grid_make(grid *g, int n)
{
    size_t real = sizeof(double) * (size_t)n, modes = sizeof(double) * (size_t)(n / 2 + 1);
    memset(g, 0, sizeof *g);
    g->n = n;
    g->x = malloc(real); g->dx = malloc(real); g->ddx = malloc(real); g->z = malloc(real); g->dz = malloc(real);
    g->rhs = malloc(real); g->fresh = malloc(real);
    g->omega = malloc(modes); g->inverse = malloc(modes); g->z_hat = malloc(2 * modes); g->work = malloc(2 * modes);
    if (fft_plan_make(&g->f, n) != NS_OK || !g->x || !g->dx || !g->ddx || !g->z || !g->dz || !g->rhs || !g->fresh
        || !g->omega || !g->inverse || !g->z_hat || !g->work) {
        grid_free(g);
        return NS_ERROR;
    }
    return NS_OK;
}

/* 2 pi numpy.fft.rfftfreq(n, length / n), operation for operation */
static void frequencies(double length, int n, double *omega)
{
    double d = length / n, val = 1.0 / (n * d);
    int k;
    for (k = 0; k <= n / 2; k++) omega[k] = 2.0 * M_PI * ((double)k * val);
}

/* regular_form.zero_dynamics: the plant's z'' in w = z - z* */
static double accel(const ns_zero_dynamics *zd, const double *p, double w, double dw, double x, double dx, double ddx)
{
    double state[4];
    state[0] = x; state[1] = dx; state[2] = zd->rest + w; state[3] = dw;
    return zd->accel(p, state, ddx);
}

static double max_abs(const double *v, int n)
{
    double m = 0.0;
    int i;
    for (i = 0; i < n; i++) if (fabs(v[i]) > m) m = fabs(v[i]);
    return m;
}

/* ShapedReference._solve: the bounded z* on g's points; 1 on convergence, 0 if the chord iteration diverges,
 * -1 if a harmonic of the grid resonates with a centre */
static int solve(grid *g, const ns_zero_dynamics *zd, const double *p, const ns_reference *ref, double first,
                 double length, double a2, double *origin)
{
    int n = g->n, modes = n / 2 + 1, i, k, iteration;
    double previous = HUGE_VAL, jet[NS_ORDER + 1], nearest = HUGE_VAL;
    for (i = 0; i < n; i++) {  /* the grid on the half-points: the sine's jump at its start falls between two */
        double t = first + length * ((double)i + 0.5) / n;
        if (i == 0) *origin = t;
        ns_reference_jet(ref, t, jet);
        g->x[i] = jet[0]; g->dx[i] = jet[1]; g->ddx[i] = jet[2];
    }
    frequencies(length, n, g->omega);
    for (k = 0; k < modes; k++) {  /* -L of L = d^2/dt^2 - 1/a^2; a centre: 0 at resonance */
        double symbol = g->omega[k] * g->omega[k] + 1.0 / a2;
        if (fabs(symbol) < nearest) nearest = fabs(symbol);
        g->inverse[k] = -1.0 / symbol;
    }
    if (nearest <= RESONANCE / fabs(a2)) return -1;
    memset(g->z_hat, 0, sizeof(double) * 2 * (size_t)modes);
    memset(g->z, 0, sizeof(double) * (size_t)n);
    for (iteration = 0; iteration < MAX_ITERATIONS; iteration++) {
        double change = 0.0, top;
        for (k = 0; k < modes; k++) {  /* 1j omega z_hat */
            g->work[2 * k] = -g->omega[k] * g->z_hat[2 * k + 1];
            g->work[2 * k + 1] = g->omega[k] * g->z_hat[2 * k];
        }
        irfft(&g->f, g->work, g->dz);
        for (i = 0; i < n; i++)
            g->rhs[i] = accel(zd, p, g->z[i], g->dz[i], g->x[i], g->dx[i], g->ddx[i]) - g->z[i] / a2;
        rfft(&g->f, g->rhs, g->z_hat);
        for (k = 0; k < modes; k++) { g->z_hat[2 * k] *= g->inverse[k]; g->z_hat[2 * k + 1] *= g->inverse[k]; }
        irfft(&g->f, g->z_hat, g->fresh);
        for (i = 0; i < n; i++) if (!isfinite(g->fresh[i])) return 0;
        for (i = 0; i < n; i++) {
            double d = fabs(g->fresh[i] - g->z[i]);
            if (d > change) change = d;
        }
        memcpy(g->z, g->fresh, sizeof(double) * (size_t)n);
        top = max_abs(g->z, n);
        if (change <= TOLERANCE * (top > 1.0 ? top : 1.0)) return 1;
        if (change > previous) return 0;  /* the chord iteration diverges: no small bounded z* here */
        previous = change;
    }
    return 0;
}

static int resolved(const grid *g)
{
    int n = g->n, k;
    double peak = 0.0, tail = 0.0;
    for (k = 0; k <= n / 2; k++) {
        double m = hypot(g->z_hat[2 * k], g->z_hat[2 * k + 1]);
        if (m > peak) peak = m;
        if (k >= n / 4 && m > tail) tail = m;
    }
    return tail <= TAIL * (peak > 1e-300 ? peak : 1e-300);
}

/* The series of -psi(z*): ShapedReference.__init__ after the grid is resolved. */
static ns_shaped *series(grid *g, const ns_zero_dynamics *zd, const double *p, double first, double length,
                         int periodic, double origin)
{
    int n = g->n, modes = n / 2 + 1, kept = 0, k, order;
    double largest = 0.0;
    ns_shaped *s;
    irfft(&g->f, g->z_hat, g->z);
    for (k = 0; k < n; k++) g->rhs[k] = -zd->psi(p, zd->rest + g->z[k]);
    rfft(&g->f, g->rhs, g->work);
    for (k = 0; k < 2 * modes; k++) g->work[k] = g->work[k] / n;
    g->work[2 * (modes - 1)] = g->work[2 * (modes - 1) + 1] = 0.0;  /* the Nyquist mode */
    for (k = 2; k < 2 * modes; k++) g->work[k] *= 2.0;              /* a real series */
    for (k = 0; k < modes; k++) {
        double m = hypot(g->work[2 * k], g->work[2 * k + 1]);
        if (m > largest) largest = m;
    }
    for (k = 0; k < modes; k++)
        if (hypot(g->work[2 * k], g->work[2 * k + 1]) > KEEP * largest) kept = k + 1;
    s = (ns_shaped *)calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->omega = (double *)malloc(sizeof(double) * (size_t)(kept ? kept : 1));
    s->coef = (double *)malloc(sizeof(double) * 2 * (NS_ORDER + 1) * (size_t)(kept ? kept : 1));
    if (s->omega == NULL || s->coef == NULL) { ns_shaped_free(s); return NULL; }
    s->first = first; s->length = length; s->origin = origin; s->periodic = periodic;
    s->points = n; s->modes = kept; s->tilt = max_abs(g->z, n);
    memcpy(s->omega, g->omega, sizeof(double) * (size_t)kept);
    for (k = 0; k < kept; k++) {
        double w = s->omega[k], wr = g->work[2 * k], wi = g->work[2 * k + 1];
        /* (1j omega)^n as numpy's power: 1, i w, (i w)^2, (i w)(i w)^2, ((i w)^2)^2 */
        double pr[NS_ORDER + 1], pi[NS_ORDER + 1];
        double sr = 0.0 * 0.0 - w * w, si = 0.0 * w + w * 0.0;
        pr[0] = 1.0; pi[0] = 0.0;
        pr[1] = 0.0; pi[1] = w;
        pr[2] = sr; pi[2] = si;
        pr[3] = 0.0 * sr - w * si; pi[3] = 0.0 * si + w * sr;
        pr[4] = sr * sr - si * si; pi[4] = sr * si + si * sr;
        for (order = 0; order <= NS_ORDER; order++) {
            double *c = s->coef + 2 * ((size_t)order * (size_t)kept + (size_t)k);
            c[0] = wr * pr[order] - wi * pi[order];
            c[1] = wr * pi[order] + wi * pr[order];
        }
    }
    return s;
}

/* shaping.py _forward: a centre's moving reference that is not a sine is shaped forward in time */
static int forward(const ns_reference *ref, double a2)
{
    return a2 < 0.0 && ref->shape != 1 && ref->shape != 0 && ref->amplitude != 0.0;
}

/* shaping.py refusal: why ref cannot be shaped on these zero dynamics (0: it can) */
static int refused(const ns_reference *ref, const ns_zero_dynamics *zd, double a2, char *error, size_t size)
{
    char value[40];
    if (!(isfinite(a2) && a2 != 0.0)) {
        ns_repr(a2, value, sizeof value);
        snprintf(error, size, "reference shaping: a^2 of the zero dynamics must be finite and != 0, received %s", value);
        return 1;
    }
    if (forward(ref, a2) && zd->jet == NULL) {
        snprintf(error, size, "reference shaping: the zero dynamics are a centre (a^2 < 0: a swing), whose target on "
                 "a step is integrated forward from rest and needs psi_1's time derivatives along it, which this plant "
                 "does not give (psi_1 has no closed form); expected ref_shape 0 or 1 (a sine) with ref_target = 0, "
                 "or ref_target = 1, received ref_shape = %d", ref->shape);
        return 1;
    }
    return 0;
}

ns_shaped *ns_shape(const ns_reference *ref, const ns_zero_dynamics *zd, const double *p, char *error, size_t size)
{
    double a2 = zd->a2(p), a, first, length, limit, origin = 0.0;
    int periodic, points, solved;
    char value[40], other[40];
    grid g;
    if (refused(ref, zd, a2, error, size)) return NULL;
    if (forward(ref, a2)) {  /* ShapedReference's own refusal: the core asks ns_forward_start first */
        snprintf(error, size, "reference shaping: a centre's step has no bounded target at rest on both sides of it; "
                 "its causal one is ns_forward_jet's");
        return NULL;
    }
    a = sqrt(fabs(a2));
    periodic = ref->shape == 1;
    if (periodic) { first = ref->start; length = ref->period; }
    else { double margin = MARGIN * a; first = ref->start - margin; length = ref->period + 2.0 * margin; }
    limit = POINTS_PER_CONSTANT * length / (a < ref->period / 4.0 ? a : ref->period / 4.0);
    limit = ceil(log2(limit > 64.0 ? limit : 64.0));
    if (!(limit <= 26.0)) {  /* 2^26 points: shaping.py would ask numpy for gigabytes here */
        ns_repr(ref->period, value, sizeof value);
        snprintf(error, size, "reference shaping: z* is not resolved on %d points; expected a smoother reference "
                 "(longer ref_period), received ref_period = %s", MAX_POINTS, value);
        return NULL;
    }
    points = 1 << (int)limit;
    for (;;) {
        if (grid_make(&g, points) != NS_OK) {
            snprintf(error, size, "reference shaping: out of memory for %d points", points);
            return NULL;
        }
        solved = solve(&g, zd, p, ref, first, length, a2, &origin);
        if (solved < 0) {
            ns_repr(ref->period, value, sizeof value);
            snprintf(error, size, "reference shaping: the sine resonates with the zero dynamics (a harmonic of "
                     "ref_period = %s s at their frequency %.6g rad/s); expected another ref_period", value,
                     1.0 / sqrt(-a2));
            grid_free(&g);
            return NULL;
        }
        if (!solved) {
            ns_repr(ref->amplitude, value, sizeof value);
            ns_repr(ref->period, other, sizeof other);
            snprintf(error, size, "reference shaping found no bounded motion of the unactuated coordinate that holds "
                     "the actuated one on this reference (the chord iteration diverges near max |z| = %.3g: a large "
                     "lean); expected a gentler reference, received ref_amplitude = %s, ref_period = %s",
                     max_abs(g.z, points), value, other);
            grid_free(&g);
            return NULL;
        }
        if (resolved(&g)) break;
        grid_free(&g);
        if (points >= MAX_POINTS) {
            ns_repr(ref->period, value, sizeof value);
            snprintf(error, size, "reference shaping: z* is not resolved on %d points; expected a smoother reference "
                     "(longer ref_period), received ref_period = %s", MAX_POINTS, value);
            return NULL;
        }
        points *= 2;
    }
    {
        ns_shaped *s = series(&g, zd, p, first, length, periodic, origin);
        grid_free(&g);
        if (s == NULL) snprintf(error, size, "reference shaping: out of memory for %d modes", points / 2 + 1);
        return s;
    }
}

void ns_shaped_jet(const ns_shaped *s, const ns_reference *ref, double t, double out[NS_ORDER + 1])
{
    double phase = t - s->origin, sum[NS_ORDER + 1] = {0.0};
    int k, order;
    ns_reference_jet(ref, t, out);
    if (s->periodic ? t <= ref->start : !(t - s->first >= 0.0 && t - s->first < s->length)) return;
    /* e^{i omega_k phase}: from libm every ANCHOR modes, rotated by e^{i omega_1 phase} in between (the
     * argument omega_k phase itself carries an error of eps |omega_k phase|; the rotations add about eps each) */
    double er = 1.0, ei = 0.0, rr = 1.0, ri = 0.0;
    if (s->modes > 1) { rr = cos(s->omega[1] * phase); ri = sin(s->omega[1] * phase); }
    for (k = 0; k < s->modes; k++) {
        if (k % ANCHOR == 0) {
            double angle = s->omega[k] * phase;
            er = cos(angle);
            ei = sin(angle);
        } else {
            double r = er * rr - ei * ri;
            ei = er * ri + ei * rr;
            er = r;
        }
        for (order = 0; order <= NS_ORDER; order++) {
            const double *c = s->coef + 2 * ((size_t)order * (size_t)s->modes + (size_t)k);
            sum[order] += c[0] * er - c[1] * ei;
        }
    }
    for (order = 0; order <= NS_ORDER; order++) out[order] = out[order] + sum[order];
}

double ns_shaped_tilt(const ns_shaped *s) { return s->tilt; }
int ns_shaped_points(const ns_shaped *s) { return s->points; }
int ns_shaped_modes(const ns_shaped *s) { return s->modes; }

void ns_shaped_free(ns_shaped *s)
{
    if (s == NULL) return;
    free(s->omega);
    free(s->coef);
    free(s);
}

/* ---- a centre's step, forward in time: shaping.py ForwardShapedReference ---- */

/* ForwardShapedReference._rk4: one classical RK4 step of (w, w') from t over h, x* from its jet at t, t + h/2, t + h */
static void forward_rk4(const ns_reference *ref, const ns_zero_dynamics *zd, const double *p, double t, double h,
                        double *w, double *dw)
{
    double begin[NS_ORDER + 1], middle[NS_ORDER + 1], end[NS_ORDER + 1], z = *w, dz = *dw, a1, a2, a3, a4, v2, v3, v4;
    ns_reference_jet(ref, t + 0.0 * h, begin);
    ns_reference_jet(ref, t + 0.5 * h, middle);
    ns_reference_jet(ref, t + 1.0 * h, end);
    a1 = accel(zd, p, z, dz, begin[0], begin[1], begin[2]);
    v2 = dz + 0.5 * h * a1;
    a2 = accel(zd, p, z + 0.5 * h * dz, v2, middle[0], middle[1], middle[2]);
    v3 = dz + 0.5 * h * a2;
    a3 = accel(zd, p, z + 0.5 * h * v2, v3, middle[0], middle[1], middle[2]);
    v4 = dz + h * a3;
    a4 = accel(zd, p, z + h * v3, v4, end[0], end[1], end[2]);
    *w = z + h / 6.0 * (dz + 2.0 * v2 + 2.0 * v3 + v4);
    *dw = dz + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
}

int ns_forward_start(ns_forward *f, const ns_reference *ref, const ns_zero_dynamics *zd, const double *p)
{
    double a2 = zd->a2(p);
    memset(f, 0, sizeof *f);
    if (!(isfinite(a2) && forward(ref, a2) && zd->jet != NULL)) return 0;
    f->on = 1;
    f->step = sqrt(-a2) / STEPS_PER_CONSTANT;
    return 1;
}

/* ForwardShapedReference.derivatives: y*^(n) = x*^(n) - psi^(n) at the grid's (z*(t), z*'(t)): whole steps from the
 * memo's grid point (from the start if t is before it), then one partial step of t - t_j, so the same t gives the
 * same numbers bit for bit whatever was asked before it. */
void ns_forward_jet(ns_forward *f, const ns_reference *ref, const ns_zero_dynamics *zd, const double *p, double t,
                    double out[NS_ORDER + 1])
{
    double start = ref->start, h = f->step, j, grid, w, dw, arg[NS_ORDER + 3], psi[NS_ORDER + 1];
    int n;
    ns_reference_jet(ref, t, out);
    if (t <= start) return;
    j = floor((t - start) / h);
    if (!isfinite(j)) {  /* no grid point to stop at (shaping.py: OverflowError): the law reports it non-finite */
        for (n = 0; n <= NS_ORDER; n++) out[n] = NAN;
        return;
    }
    if (!(f->j <= j)) { f->j = 0.0; f->w = 0.0; f->dw = 0.0; }
    while (f->j < j) {
        forward_rk4(ref, zd, p, start + f->j * h, h, &f->w, &f->dw);
        f->j += 1.0;
    }
    grid = start + j * h;
    w = f->w;
    dw = f->dw;
    if (t > grid) forward_rk4(ref, zd, p, grid, t - grid, &w, &dw);
    arg[0] = zd->rest + w;
    arg[1] = dw;
    for (n = 0; n <= NS_ORDER; n++) arg[2 + n] = out[n];
    zd->jet(p, arg, psi);
    for (n = 0; n <= NS_ORDER; n++) out[n] = out[n] - psi[n];
}
