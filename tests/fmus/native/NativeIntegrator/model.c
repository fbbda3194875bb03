/* NativeIntegrator: x' = u with u held over the step (the test Integrator, tests/fmus/Integrator.py;
 * the runtime's RK4 is exact for it), as a const ns_model of its own for the native runtime
 * (fmus/native/runtime/); fmus.native.build.build_model packs it. Half of the trivial native pair. */
#include "ns_runtime.h"

static void rhs(const double *p, const double *x, double u, double *dx)
{
    (void)p;
    (void)x;
    dx[0] = u;
}

static const ns_variable model_variables[4] = {
    {"x0", NS_REAL, NS_PARAMETER, 1.0},
    {"u", NS_REAL, NS_INPUT, 0.0},
    {"x", NS_REAL, NS_OUTPUT, 1.0},
    {"max_substep", NS_REAL, NS_PARAMETER, 1.0},
};

static const ns_check model_checks[2] = {
    {0, "x0", "finite", 0, 0, 0, 0, 0.0, 0.0},
    {3, "max_substep", "> 0", 1, 1, 0, 0, 0.0, 0.0},
};

static const int model_state[1] = {2};
static const int model_initial[1] = {0};

const ns_model NS_MODEL = {
    "NativeIntegrator", "{8c1e3c55-2b7a-4c43-9a57-0d6c3f0b1a02}", NS_PLANT,
    4, model_variables, 2, model_checks,
    1, model_state, model_initial, 0, NULL, 1,
    /* roles (enum ns_role): NS_MAX_SUBSTEP is max_substep */
    {
        3, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1},
    rhs, NULL, NULL, NULL, NULL, NULL,
    NULL, 0, NULL,
    NULL,
    NULL, NULL,
};
