/*
 * The native runtime's reference shaping (fmus/native/runtime/ns_shaping.c) on the hand-written
 * cart-pendulum's zero dynamics, for tests/test_native_shaping.py to hold against
 * controllers/shaping.py: the same psi, psi', psi'', Fbar_1 and Phi_0 as
 * controllers/cart_pendulum/law.py CartPendulumModel.zero_dynamics, combined as shaping.py's
 * regular_form combines them, written in C here.
 *
 * usage: shaping_cart SHAPE OFFSET AMPLITUDE PERIOD START SMOOTHNESS L G T...
 * Prints "points modes tilt" and then one line per time T: y* and its four derivatives, 17 digits.
 * On a shaping failure prints its message on stderr, exit status 1; usage errors exit 2.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "ns_runtime.h"

/* p = {k, g}, k = 4l/3; shaping.py regular_form's psi, psi', psi'', Fbar_1 and Phi_0 = g */
static double psi(const double *p, double theta) { return -p[0] * atanh(sin(theta)); }
static double dpsi(const double *p, double theta) { return -p[0] / cos(theta); }
static double ddpsi(const double *p, double theta) { return -p[0] * sin(theta) / (cos(theta) * cos(theta)); }
static double fbar1(const double *p, double theta, double omega)
{
    return (p[1] + p[0] * (omega * omega) / cos(theta)) * tan(theta);
}

/* regular_form's accel: z'' = (x'' - psi''(z) z'^2 - Fbar_1) / psi'(z), x = (x*, x*', theta, omega) */
static double accel(const double *p, const double *x, double ddx)
{
    return (ddx - ddpsi(p, x[2]) * (x[3] * x[3]) - fbar1(p, x[2], x[3])) / dpsi(p, x[2]);
}

static double a2(const double *p) { return -dpsi(p, 0.0) / p[1]; }

int main(int argc, char **argv)
{
    static const ns_zero_dynamics cart = {psi, accel, a2, 0.0, NULL};  /* the rod has no psi jet here */
    ns_reference ref;
    ns_shaped *s;
    double p[2], jet[NS_ORDER + 1];
    char error[NS_MESSAGE];
    int i;
    if (argc < 9) {
        fprintf(stderr, "usage: shaping_cart SHAPE OFFSET AMPLITUDE PERIOD START SMOOTHNESS L G T...\n");
        return 2;
    }
    if (ns_reference_init(&ref, atoi(argv[1]), strtod(argv[2], NULL), strtod(argv[3], NULL), strtod(argv[4], NULL),
                          strtod(argv[5], NULL), atoi(argv[6])) != NS_OK) {
        fprintf(stderr, "smoothness %s: expected %d to %d\n", argv[6], NS_ORDER, NS_MAX_SMOOTHNESS);
        return 2;
    }
    p[0] = 4.0 * strtod(argv[7], NULL) / 3.0;
    p[1] = strtod(argv[8], NULL);
    s = ns_shape(&ref, &cart, p, error, sizeof error);
    if (s == NULL) {
        fprintf(stderr, "%s\n", error);
        return 1;
    }
    printf("%d %d %.17g\n", ns_shaped_points(s), ns_shaped_modes(s), ns_shaped_tilt(s));
    for (i = 9; i < argc; i++) {
        ns_shaped_jet(s, &ref, strtod(argv[i], NULL), jet);
        printf("%.17g %.17g %.17g %.17g %.17g\n", jet[0], jet[1], jet[2], jet[3], jet[4]);
    }
    ns_shaped_free(s);
    return 0;
}
