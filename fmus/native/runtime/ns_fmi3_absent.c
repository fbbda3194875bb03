/* The FMI 3.0 functions of what a native FMU does not provide, and its model description does
 * not declare: Configuration Mode, dependencies, derivatives, clocks and discrete states, the
 * Model Exchange and Scheduled Execution interfaces. Each logs why (naming the attribute of
 * the model description that says so) and returns fmi3Error; a null instance returns fmi3Error. */
#include "fmi3Functions.h"
#include "ns_runtime.h"

#include <stddef.h>

static fmi3Status unsupported(fmi3Instance c, const char *function, const char *why)
{
    ns_unsupported((ns_instance *)c, function, why);
    return fmi3Error;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference, size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return unsupported(c, "fmi3GetNumberOfVariableDependencies", "providesPerElementDependencies is false");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return unsupported(c, "fmi3GetVariableDependencies", "providesPerElementDependencies is false");
}

#define NO_DERIVATIVE(Name)                                                                                         \
    fmi3Status fmi3Get##Name(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,               \
                             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],         \
                             size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)                        \
    {                                                                                                             \
        (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;                    \
        (void)sensitivity; (void)nSensitivity;                                                                    \
        return unsupported(c, "fmi3Get" #Name, "provides" #Name " is false");                                    \
    }

NO_DERIVATIVE(DirectionalDerivative)
NO_DERIVATIVE(AdjointDerivative)

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
{
    return unsupported(c, "fmi3EnterConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
{
    return unsupported(c, "fmi3ExitConfigurationMode", "the FMU has no structural parameters");
}

/* Clocks: none (their interval and shift functions), no discrete states to evaluate. */
static fmi3Status no_clocks(fmi3Instance c, const char *function, const void *a, const void *b, const void *d)
{
    (void)a; (void)b; (void)d;
    return unsupported(c, function, "the FMU has no clocks");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)nvr;
    return no_clocks(c, "fmi3GetIntervalDecimal", vr, intervals, qualifiers);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr;
    return no_clocks(c, "fmi3GetIntervalFraction", counters, resolutions, qualifiers);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
{
    (void)nvr;
    return no_clocks(c, "fmi3GetShiftDecimal", vr, shifts, NULL);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)nvr;
    return no_clocks(c, "fmi3GetShiftFraction", vr, counters, resolutions);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[])
{
    (void)nvr;
    return no_clocks(c, "fmi3SetIntervalDecimal", vr, intervals, NULL);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)nvr;
    return no_clocks(c, "fmi3SetIntervalFraction", vr, counters, resolutions);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[])
{
    (void)nvr;
    return no_clocks(c, "fmi3SetShiftDecimal", vr, shifts, NULL);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)nvr;
    return no_clocks(c, "fmi3SetShiftFraction", vr, counters, resolutions);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c)
{
    return no_clocks(c, "fmi3EvaluateDiscreteStates", NULL, NULL, NULL);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return unsupported(c, "fmi3UpdateDiscreteStates", "hasEventMode is false");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return unsupported(c, "fmi3ActivateModelPartition", "the FMU is Co-Simulation only");
}

/* ---- Model Exchange: not this FMU's interface ---- */

static fmi3Status not_model_exchange(fmi3Instance c, const char *function, const void *a)
{
    (void)a;
    return unsupported(c, function, "the FMU is Co-Simulation only");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
{
    return not_model_exchange(c, "fmi3EnterContinuousTimeMode", NULL);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)terminateSimulation;
    return not_model_exchange(c, "fmi3CompletedIntegratorStep", enterEventMode);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    return not_model_exchange(c, "fmi3SetTime", NULL);
}

#define ME_ARRAY(Name, ctype)                                                                                       \
    fmi3Status fmi3##Name(fmi3Instance c, ctype values[], size_t n)                                               \
    {                                                                                                             \
        (void)n;                                                                                                  \
        return not_model_exchange(c, "fmi3" #Name, values);                                                      \
    }

ME_ARRAY(SetContinuousStates, const fmi3Float64)
ME_ARRAY(GetContinuousStateDerivatives, fmi3Float64)
ME_ARRAY(GetEventIndicators, fmi3Float64)
ME_ARRAY(GetContinuousStates, fmi3Float64)
ME_ARRAY(GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    return not_model_exchange(c, "fmi3GetNumberOfEventIndicators", nEventIndicators);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    return not_model_exchange(c, "fmi3GetNumberOfContinuousStates", nContinuousStates);
}
