/* The native runtime's numerics that know no instance: Python's float repr for the messages, the
 * LQR gain, and the Gauss-Legendre quadrature of psi_1. Split from ns_core.c by job: these are
 * plain functions of their arguments, tested on their own (tests/test_native.py).
 */

#include "ns_runtime.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Python's repr of a float: the shortest digits that read back, positional for 1e-4 <= |x| < 1e16. */
void ns_repr(double value, char *out, size_t size)
{
    char digits[40];
    int precision, exponent, n, i;
    if (isnan(value)) { snprintf(out, size, "nan"); return; }
    if (isinf(value)) { snprintf(out, size, value > 0 ? "inf" : "-inf"); return; }
    if (value == 0.0) { snprintf(out, size, signbit(value) ? "-0.0" : "0.0"); return; }
    for (precision = 1; precision <= 17; precision++) {
        snprintf(digits, sizeof digits, "%.*e", precision - 1, value);
        if (strtod(digits, NULL) == value) break;
    }
    /* digits: [-]d[.ddd]e[+-]xx */
    {
        char mantissa[24];
        int m = 0;
        const char *c = digits;
        int negative = (*c == '-');
        if (negative) c++;
        for (; *c && *c != 'e'; c++)
            if (*c != '.') mantissa[m++] = *c;
        mantissa[m] = '\0';
        exponent = atoi(c + 1);
        n = m;
        if (exponent >= -5 && exponent < 16) {  /* repr: positional for -4 <= exponent < 16 */
            char buffer[64];
            int k = 0;
            if (negative) buffer[k++] = '-';
            if (exponent < 0) {
                buffer[k++] = '0'; buffer[k++] = '.';
                for (i = 0; i < -exponent - 1; i++) buffer[k++] = '0';
                for (i = 0; i < n; i++) buffer[k++] = mantissa[i];
            } else {
                for (i = 0; i <= exponent; i++) buffer[k++] = i < n ? mantissa[i] : '0';
                buffer[k++] = '.';
                if (n > exponent + 1)
                    for (i = exponent + 1; i < n; i++) buffer[k++] = mantissa[i];
                else
                    buffer[k++] = '0';
            }
            buffer[k] = '\0';
            if (exponent == -5) goto scientific;
            snprintf(out, size, "%s", buffer);
            return;
        }
scientific:
        snprintf(out, size, "%s%c%s%s%se%c%02d", negative ? "-" : "", mantissa[0], n > 1 ? "." : "",
                 n > 1 ? mantissa + 1 : "", "", exponent < 0 ? '-' : '+', exponent < 0 ? -exponent : exponent);
    }
}

/* ---- the LQR gain: K = R^-1 B' P, P the stabilising solution of the Riccati equation ---- */
/* P from the matrix sign function of the Hamiltonian (Gauss-Jordan inversions only), its
 * overdetermined system solved by Householder QR (normal equations would square its condition
 * number: 3.5e4 for the pendubot's, 5.1e5 for the acrobot's, whose gains then came out 3e-9 and
 * 1e-6 off), then refined by Newton steps on the Riccati residual to round-off: the Python gain
 * (controllers/blocks.py lqr_gain) ends with the same steps, so both routes meet at the solution. */

/* a x = rhs for `columns` right-hand sides, in place (x in rhs), Gauss-Jordan with partial pivoting; a is destroyed. */
static int gauss_jordan(double *a, int n, double *rhs, int columns)
{
    int i, j, k;
    for (k = 0; k < n; k++) {
        int pivot = k;
        double best = fabs(a[k * n + k]), f;
        for (i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > best) { best = fabs(a[i * n + k]); pivot = i; }
        if (!(best > 0.0)) return 0;
        if (pivot != k) {
            for (j = 0; j < n; j++) { double t = a[k * n + j]; a[k * n + j] = a[pivot * n + j]; a[pivot * n + j] = t; }
            for (j = 0; j < columns; j++) {
                double t = rhs[k * columns + j]; rhs[k * columns + j] = rhs[pivot * columns + j]; rhs[pivot * columns + j] = t;
            }
        }
        f = 1.0 / a[k * n + k];
        for (j = 0; j < n; j++) a[k * n + j] *= f;
        for (j = 0; j < columns; j++) rhs[k * columns + j] *= f;
        for (i = 0; i < n; i++)
            if (i != k && a[i * n + k] != 0.0) {
                double g = a[i * n + k];
                for (j = 0; j < n; j++) a[i * n + j] -= g * a[k * n + j];
                for (j = 0; j < columns; j++) rhs[i * columns + j] -= g * rhs[k * columns + j];
            }
    }
    return 1;
}

/* sign(H) of the 2n x 2n Hamiltonian z, in place: Newton's iteration with |det Z|^(-1/N) scaling. */
static int matrix_sign(double *z, int N)
{
    enum { N2 = 2 * NS_MAX_STATES };
    double work[N2 * N2], zi[N2 * N2], lu[N2 * N2];
    int i, j, k, it;
    for (it = 0; it < 100; it++) {
        double scale, change = 0.0, size = 0.0, det = 1.0;
        memcpy(lu, z, sizeof(double) * (size_t)(N * N));
        for (k = 0; k < N; k++) {
            int pivot = k;
            for (i = k + 1; i < N; i++) if (fabs(lu[i * N + k]) > fabs(lu[pivot * N + k])) pivot = i;
            if (lu[pivot * N + k] == 0.0) return 0;
            if (pivot != k) for (j = 0; j < N; j++) { double t = lu[k * N + j]; lu[k * N + j] = lu[pivot * N + j]; lu[pivot * N + j] = t; }
            det *= fabs(lu[k * N + k]);
            for (i = k + 1; i < N; i++) {
                double f = lu[i * N + k] / lu[k * N + k];
                for (j = k; j < N; j++) lu[i * N + j] -= f * lu[k * N + j];
            }
        }
        memcpy(work, z, sizeof(double) * (size_t)(N * N));
        for (i = 0; i < N * N; i++) zi[i] = i % (N + 1) == 0 ? 1.0 : 0.0;
        if (!gauss_jordan(work, N, zi, N)) return 0;
        scale = pow(det, -1.0 / N);
        for (i = 0; i < N * N; i++) {
            double next = 0.5 * (scale * z[i] + zi[i] / scale);
            change += fabs(next - z[i]);
            size += fabs(next);
            z[i] = next;
        }
        if (change <= 1e-14 * size) return 1;
    }
    return 0;
}

/* The least-squares solution x (cols x cols) of m x = rhs, m rows x cols, by Householder QR; m and rhs are destroyed. */
static int least_squares(double *m, double *rhs, int rows, int cols, double *x)
{
    int i, j, k;
    for (k = 0; k < cols; k++) {
        double norm = 0.0, alpha, vv = 0.0;
        for (i = k; i < rows; i++) norm += m[i * cols + k] * m[i * cols + k];
        norm = sqrt(norm);
        if (!(norm > 0.0)) return 0;
        alpha = m[k * cols + k] > 0.0 ? -norm : norm;  /* v = column - alpha e_k, no cancellation */
        m[k * cols + k] -= alpha;
        for (i = k; i < rows; i++) vv += m[i * cols + k] * m[i * cols + k];
        for (j = k + 1; j < cols; j++) {  /* reflect the remaining columns, then the right-hand sides */
            double s = 0.0;
            for (i = k; i < rows; i++) s += m[i * cols + k] * m[i * cols + j];
            s *= 2.0 / vv;
            for (i = k; i < rows; i++) m[i * cols + j] -= s * m[i * cols + k];
        }
        for (j = 0; j < cols; j++) {
            double s = 0.0;
            for (i = k; i < rows; i++) s += m[i * cols + k] * rhs[i * cols + j];
            s *= 2.0 / vv;
            for (i = k; i < rows; i++) rhs[i * cols + j] -= s * m[i * cols + k];
        }
        m[k * cols + k] = alpha;  /* R's diagonal; above it, R's row k */
    }
    for (j = 0; j < cols; j++)
        for (k = cols - 1; k >= 0; k--) {
            double s = rhs[k * cols + j];
            for (i = k + 1; i < cols; i++) s -= m[k * cols + i] * x[i * cols + j];
            x[k * cols + j] = s / m[k * cols + k];
        }
    return 1;
}

/* Newton's steps on the Riccati residual: (A - B K)' X + X (A - B K) = -(A'P + P A - r K'K + Q), P += X,
 * with the Lyapunov equation in P's n (n + 1) / 2 independent entries; until the step is round-off. */
static int refine(const double *a, const double *b, const double *q, double r, int n, double *p)
{
    enum { PACKED = NS_MAX_STATES * (NS_MAX_STATES + 1) / 2 };
    double lyapunov[PACKED * PACKED], step[PACKED], closed[NS_MAX_STATES * NS_MAX_STATES];
    double k[NS_MAX_STATES], previous = HUGE_VAL;
    int unknowns = n * (n + 1) / 2, index[NS_MAX_STATES * NS_MAX_STATES], i, j, l, it;
    for (i = 0, l = 0; i < n; i++)
        for (j = i; j < n; j++, l++) index[i * n + j] = index[j * n + i] = l;
    for (it = 0; it < 20; it++) {
        double change = 0.0, size = 0.0;
        for (j = 0; j < n; j++) {
            double s = 0.0;
            for (i = 0; i < n; i++) s += b[i] * p[i * n + j];
            k[j] = s / r;
        }
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) closed[i * n + j] = a[i * n + j] - b[i] * k[j];
        memset(lyapunov, 0, sizeof lyapunov);
        for (i = 0; i < n; i++)
            for (j = i; j < n; j++) {
                int row = index[i * n + j];
                double s = q[i] * (i == j) - r * k[i] * k[j];
                for (l = 0; l < n; l++) {
                    s += a[l * n + i] * p[l * n + j] + p[i * n + l] * a[l * n + j];
                    lyapunov[row * unknowns + index[l * n + j]] += closed[l * n + i];
                    lyapunov[row * unknowns + index[i * n + l]] += closed[l * n + j];
                }
                step[row] = -s;
            }
        if (!gauss_jordan(lyapunov, unknowns, step, 1)) return 0;
        for (i = 0; i < n; i++)
            for (j = i; j < n; j++) {
                p[i * n + j] += step[index[i * n + j]];
                p[j * n + i] = p[i * n + j];
                change = fmax(change, fabs(step[index[i * n + j]]));
            }
        for (i = 0; i < n * n; i++) size = fmax(size, fabs(p[i]));
        if (!(change <= size)) return 0;  /* diverging or not finite: no stabilising start */
        if (change <= 1e-15 * size || change > 0.5 * previous) return 1;  /* converged, or at round-off */
        previous = change;
    }
    return 1;
}

int ns_lqr_gain(const double *a, const double *b, const double *q, double r, int n, double *gain)
{
    enum { N2 = 2 * NS_MAX_STATES };
    double z[N2 * N2], m[N2 * NS_MAX_STATES], rhs[N2 * NS_MAX_STATES], p[NS_MAX_STATES * NS_MAX_STATES];
    int N = 2 * n, i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            z[i * N + j] = a[i * n + j];
            z[i * N + n + j] = -b[i] * b[j] / r;
            z[(n + i) * N + j] = i == j ? -q[i] : 0.0;
            z[(n + i) * N + n + j] = -a[j * n + i];
        }
    if (!matrix_sign(z, N)) return 0;
    /* sign(H) = W: [W12; W22 + I] P = -[W11 + I; W21] */
    for (i = 0; i < N; i++)
        for (j = 0; j < n; j++) {
            m[i * n + j] = i < n ? z[i * N + n + j] : z[i * N + n + j] + (i - n == j ? 1.0 : 0.0);
            rhs[i * n + j] = -(i < n ? z[i * N + j] + (i == j ? 1.0 : 0.0) : z[i * N + j]);
        }
    if (!least_squares(m, rhs, N, n, p)) return 0;
    for (i = 0; i < n; i++)
        for (j = i + 1; j < n; j++) p[i * n + j] = p[j * n + i] = 0.5 * (p[i * n + j] + p[j * n + i]);
    if (!refine(a, b, q, r, n, p)) return 0;
    for (j = 0; j < n; j++) {
        double s = 0.0;
        for (i = 0; i < n; i++) s += b[i] * p[i * n + j];
        gain[j] = s / r;
        if (!isfinite(gain[j])) return 0;
    }
    return 1;
}

/* Composite 5-point Gauss-Legendre over equal panels (controllers/design/codegen.py _psi). */
double ns_gauss_legendre(double (*rate)(const double *p, double q), const double *p, double from, double to,
                         int panels)
{
    static const double nodes[5] = {-0.906179845938664, -0.5384693101056831, 0.0, 0.5384693101056831,
                                    0.906179845938664};
    static const double weights[5] = {0.23692688505618928, 0.4786286704993663, 0.5688888888888887,
                                      0.4786286704993663, 0.23692688505618928};  /* numpy's leggauss(5) */
    double h = (to - from) / panels, total = 0.0;
    int k, j;
    for (k = 0; k < panels; k++) {
        double mid = from + (k + 0.5) * h, sum = 0.0;
        for (j = 0; j < 5; j++) sum += weights[j] * rate(p, mid + 0.5 * h * nodes[j]);
        total += sum;
    }
    return 0.5 * h * total;
}
