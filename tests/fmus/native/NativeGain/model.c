/* NativeGain: y = -k*u, written at each step (the test Gain's convention, tests/fmus/Gain.py), as a
 * const ns_model of its own for the native runtime (fmus/native/runtime/); fmus.native.build.build_model
 * packs it. Half of the benchmarks' and tests' trivial native pair: no model cost, the engine's floor. */
#include "ns_runtime.h"

static double gain(const double *p, double u)
{
    return -p[0] * u;
}

static const ns_variable model_variables[3] = {
    {"k", NS_REAL, NS_PARAMETER, 1.0},
    {"u", NS_REAL, NS_INPUT, 0.0},
    {"y", NS_REAL, NS_OUTPUT, 0.0},
};

static const ns_check model_checks[1] = {
    {0, "k", "finite", 0, 0, 0, 0, 0.0, 0.0},  /* any finite gain */
};

static const int model_param[1] = {0};

const ns_model NS_MODEL = {
    "NativeGain", "{8c1e3c55-2b7a-4c43-9a57-0d6c3f0b1a01}", NS_PLANT,
    3, model_variables, 1, model_checks,
    0, NULL, NULL, 1, model_param, 1,
    /* roles (enum ns_role): NS_OUT_Y is y */
    {
        -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1, 2, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1},
    NULL, NULL, NULL, NULL, NULL, NULL,
    NULL, 0, NULL,
    gain,
    NULL, NULL,
};
