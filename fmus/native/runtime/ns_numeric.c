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

/* ---- the LQR gain: K = R^-1 B' P, P from the matrix sign function of the Hamiltonian ---- */
/* (controllers/cart_pendulum/law.py lqr_gain takes P from numpy's eigenvectors; the sign
 * function gives the same stabilising solution with Gauss-Jordan inversions only.) */

static int invert(double *a, int n, double *out)  /* n <= 2 NS_MAX_STATES; a is destroyed */
{
    int i, j, k;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) out[i * n + j] = i == j ? 1.0 : 0.0;
    for (k = 0; k < n; k++) {
        int pivot = k;
        double best = fabs(a[k * n + k]), f;
        for (i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > best) { best = fabs(a[i * n + k]); pivot = i; }
        if (!(best > 0.0)) return 0;
        if (pivot != k)
            for (j = 0; j < n; j++) {
                double t = a[k * n + j]; a[k * n + j] = a[pivot * n + j]; a[pivot * n + j] = t;
                t = out[k * n + j]; out[k * n + j] = out[pivot * n + j]; out[pivot * n + j] = t;
            }
        f = 1.0 / a[k * n + k];
        for (j = 0; j < n; j++) { a[k * n + j] *= f; out[k * n + j] *= f; }
        for (i = 0; i < n; i++)
            if (i != k && a[i * n + k] != 0.0) {
                double g = a[i * n + k];
                for (j = 0; j < n; j++) { a[i * n + j] -= g * a[k * n + j]; out[i * n + j] -= g * out[k * n + j]; }
            }
    }
    return 1;
}

int ns_lqr_gain(const double *a, const double *b, const double *q, double r, int n, double *gain)
{
    enum { N2 = 2 * NS_MAX_STATES };
    double z[N2 * N2], zi[N2 * N2], work[N2 * N2], m[NS_MAX_STATES * NS_MAX_STATES * 4], rhs[2 * NS_MAX_STATES * NS_MAX_STATES];
    double normal[NS_MAX_STATES * NS_MAX_STATES], inverse[NS_MAX_STATES * NS_MAX_STATES], p[NS_MAX_STATES * NS_MAX_STATES];
    int N = 2 * n, i, j, k, it;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            z[i * N + j] = a[i * n + j];
            z[i * N + n + j] = -b[i] * b[j] / r;
            z[(n + i) * N + j] = i == j ? -q[i] : 0.0;
            z[(n + i) * N + n + j] = -a[j * n + i];
        }
    for (it = 0; it < 100; it++) {
        double scale, change = 0.0, size = 0.0, det = 1.0;
        memcpy(work, z, sizeof(double) * (size_t)(N * N));
        {   /* |det Z|^(1/N) scaling: the iteration converges in a few steps from any spectrum */
            double lu[N2 * N2];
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
        }
        if (!invert(work, N, zi)) return 0;
        scale = pow(det, -1.0 / N);
        for (i = 0; i < N * N; i++) {
            double next = 0.5 * (scale * z[i] + zi[i] / scale);
            change += fabs(next - z[i]);
            size += fabs(next);
            z[i] = next;
        }
        if (change <= 1e-14 * size) break;
    }
    /* sign(H) = W: [W12; W22 + I] P = -[W11 + I; W21], least squares (normal equations) */
    for (i = 0; i < N; i++)
        for (j = 0; j < n; j++) {
            m[i * n + j] = i < n ? z[i * N + n + j] : z[i * N + n + j] + (i - n == j ? 1.0 : 0.0);
            rhs[i * n + j] = -(i < n ? z[i * N + j] + (i == j ? 1.0 : 0.0) : z[i * N + j]);
        }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double s = 0.0;
            for (k = 0; k < N; k++) s += m[k * n + i] * m[k * n + j];
            normal[i * n + j] = s;
        }
    if (!invert(normal, n, inverse)) return 0;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double s = 0.0;
            int l;
            for (l = 0; l < n; l++) {
                double t = 0.0;
                for (k = 0; k < N; k++) t += m[k * n + l] * rhs[k * n + j];
                s += inverse[i * n + l] * t;
            }
            p[i * n + j] = s;
        }
    for (j = 0; j < n; j++) {
        double s = 0.0;
        for (i = 0; i < n; i++) s += b[i] * 0.5 * (p[i * n + j] + p[j * n + i]);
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
