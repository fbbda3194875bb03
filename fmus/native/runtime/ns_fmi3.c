/* FMI 3.0 Co-Simulation entry points over the native runtime's core (ns_core.c, ns_state.c).
 *
 * The state machine is FMI 3.0's for Co-Simulation without Event Mode: Instantiated ->
 * InitializationMode -> StepMode -> Terminated, Reset from anywhere; a refused initialization
 * leaves the instance in an error phase from which Terminate and Reset lead out.
 * ConfigurationMode, Event Mode, clocks and the Model Exchange and Scheduled Execution
 * interfaces are not provided (the model description declares none): those calls
 * (ns_fmi3_absent.c) log why and return fmi3Error. Every call checks the instance pointer, its
 * phase and its arrays (value references in range, nValues = nValueReferences: every variable
 * is a scalar) before it touches anything. The value references are the FMI 2.0 twin's, 0 .. n_vars - 1; the
 * independent variable time comes after them (TIME_VR). */
#include "fmi3Functions.h"
#include "ns_runtime.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    ns_instance core;                  /* first: an fmi3Instance is an ns_instance */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} fmi3_instance;

#define TIME_VR ((fmi3ValueReference)NS_MODEL.n_vars)

static const char *const TYPES[] = {"Float64", "Int32", "Boolean"};

static void host_log(void *instance, int status, const char *category, const char *message)
{
    fmi3_instance *in = (fmi3_instance *)instance;
    if (in->log_message != NULL) in->log_message(in->environment, (fmi3Status)status, category, message);
}

static fmi3Status status_of(int status)
{
    switch (status) {
    case NS_OK: return fmi3OK;
    case NS_DISCARD: return fmi3Discard;
    default: return fmi3Error;
    }
}

static int allowed(fmi3Instance c, const char *function, int phases)
{
    return ns_allowed((ns_instance *)c, function, phases);
}

/* The arrays of a getter or setter: present, of matching lengths, every value reference known. */
static int arrays(fmi3Instance c, const char *function, const fmi3ValueReference vr[], size_t nvr, const void *values,
                  size_t n_values)
{
    ns_instance *in = (ns_instance *)c;
    size_t i;
    if (n_values != nvr) {
        ns_logf(in, NS_ERROR, "%s: %s: expected nValues = nValueReferences = %lu (every variable is a scalar), "
                "received %lu", in->name, function, (unsigned long)nvr, (unsigned long)n_values);
        return 0;
    }
    if (!ns_check_arrays(in, function, nvr, vr, values)) return 0;
    for (i = 0; i < nvr; i++)
        if (vr[i] > TIME_VR) {  /* time is the last */
            ns_logf(in, NS_ERROR, "%s: %s: unknown value reference %lu (expected 0 to %lu)", in->name, function,
                    (unsigned long)vr[i], (unsigned long)TIME_VR);
            return 0;
        }
    return 1;
}

static int typed(fmi3Instance c, const char *function, const fmi3ValueReference vr[], size_t nvr, int type)
{
    ns_instance *in = (ns_instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (vr[i] == TIME_VR) {
            if (type == NS_REAL) continue;
            ns_logf(in, NS_ERROR, "%s: %s: time (value reference %u) is a Float64, not a%s %s", in->name, function,
                    (unsigned)vr[i], type == NS_INTEGER ? "n" : "", TYPES[type]);
            return 0;
        }
        if (ns_check_type(in, function, (int)vr[i], type, TYPES) != NS_OK) return 0;
    }
    return 1;
}

static int checked(fmi3Instance c, const char *function, int phases, const fmi3ValueReference vr[], size_t nvr,
                   const void *values, size_t n_values, int type)
{
    return allowed(c, function, phases) && arrays(c, function, vr, nvr, values, n_values)
           && typed(c, function, vr, nvr, type);
}

/* Every getter and setter of the three types: checked, then value by value through the core. */
static fmi3Status get_values(fmi3Instance c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             void *values, size_t n_values, int type)
{
    const ns_instance *in = (const ns_instance *)c;
    size_t i;
    if (!checked(c, function, NS_GETTABLE, vr, nvr, values, n_values, type)) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        double value = vr[i] == TIME_VR ? in->s.time : ns_get(in, (int)vr[i]);
        if (type == NS_REAL) ((fmi3Float64 *)values)[i] = value;
        else if (type == NS_INTEGER) ((fmi3Int32 *)values)[i] = (fmi3Int32)value;
        else ((fmi3Boolean *)values)[i] = value != 0.0;
    }
    return fmi3OK;
}

static fmi3Status set_values(fmi3Instance c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             const void *values, size_t n_values, int type)
{
    ns_instance *in = (ns_instance *)c;
    size_t i;
    if (!checked(c, function, NS_SETTABLE, vr, nvr, values, n_values, type)) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        double value = type == NS_REAL ? ((const fmi3Float64 *)values)[i]
                       : type == NS_INTEGER ? (double)((const fmi3Int32 *)values)[i]
                       : (((const fmi3Boolean *)values)[i] ? 1.0 : 0.0);
        if (vr[i] == TIME_VR) {
            ns_logf(in, NS_ERROR, "%s: %s: time is the independent variable; it cannot be set", in->name, function);
            return fmi3Error;
        }
        if (ns_set(in, (int)vr[i], value) != NS_OK) return fmi3Error;
    }
    return fmi3OK;
}

static fmi3Status unsupported(fmi3Instance c, const char *function, const char *why)
{
    ns_unsupported((ns_instance *)c, function, why);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[])
{
    (void)nCategories;
    (void)categories;
    return status_of(ns_set_logging((ns_instance *)c, "fmi3SetDebugLogging", loggingOn));
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU is Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    fmi3_instance *in;
    /* no Event Mode, no early return, no intermediate update: the model description declares none, and a
     * doStep never asks for them, so an importer that offers them runs as one that does not */
    (void)resourcePath; (void)visible; (void)eventModeUsed; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (instanceName == NULL || instanceName[0] == '\0') return NULL;
    if (instantiationToken == NULL || strcmp(instantiationToken, NS_MODEL.guid) != 0) {
        if (logMessage != NULL) {
            char text[NS_MESSAGE];
            snprintf(text, sizeof text, "%s: expected the instantiation token %s, received %s", instanceName,
                     NS_MODEL.guid, instantiationToken ? instantiationToken : "(null)");
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", text);
        }
        return NULL;
    }
    if (NS_MODEL.n_vars > NS_MAX_VARS || NS_MODEL.n_states > NS_MAX_STATES || NS_MODEL.n_params > NS_MAX_PARAMS)
        return NULL;
    in = (fmi3_instance *)calloc(1, sizeof *in);
    if (in == NULL) return NULL;
    in->environment = instanceEnvironment;
    in->log_message = logMessage;
    ns_init(&in->core, &NS_MODEL, instanceName, host_log, in);
    in->core.logging = loggingOn ? 1 : 0;
    return in;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU is Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    if (c != NULL) ns_release((ns_instance *)c);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    int status = ns_enter_initialization((ns_instance *)c, "fmi3EnterInitializationMode");
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (status == NS_OK) ((ns_instance *)c)->s.time = startTime;
    return status_of(status);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    /* Co-Simulation without Event Mode: from Initialization Mode straight into Step Mode */
    return status_of(ns_end_initialization((ns_instance *)c, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    return unsupported(c, "fmi3EnterEventMode", "hasEventMode is false");
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    return status_of(ns_terminate((ns_instance *)c, "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    return status_of(ns_reset_call((ns_instance *)c, "fmi3Reset"));
}

/* ---- the variables: Float64, Int32, Boolean ---- */

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues)
{
    return get_values(c, "fmi3GetFloat64", vr, nvr, values, nValues, NS_REAL);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues)
{
    return get_values(c, "fmi3GetInt32", vr, nvr, values, nValues, NS_INTEGER);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues)
{
    return get_values(c, "fmi3GetBoolean", vr, nvr, values, nValues, NS_BOOLEAN);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues)
{
    return set_values(c, "fmi3SetFloat64", vr, nvr, values, nValues, NS_REAL);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues)
{
    return set_values(c, "fmi3SetInt32", vr, nvr, values, nValues, NS_INTEGER);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[],
                          size_t nValues)
{
    return set_values(c, "fmi3SetBoolean", vr, nvr, values, nValues, NS_BOOLEAN);
}

/* The types the FMU has no variables of: an empty call is fine, any value reference is refused. */
static fmi3Status none_of(fmi3Instance c, const char *function, const char *type, int phases,
                          const fmi3ValueReference vr[], size_t nvr, const void *values, size_t n_values)
{
    ns_instance *in = (ns_instance *)c;
    if (!allowed(c, function, phases) || !arrays(c, function, vr, nvr, values, n_values)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    ns_logf(in, NS_ERROR, "%s: %s: the FMU has no %s variables (value reference %u is a%s %s)", in->name, function,
            type, (unsigned)vr[0], vr[0] != TIME_VR && in->m->vars[vr[0]].type == NS_INTEGER ? "n" : "",
            vr[0] == TIME_VR ? "Float64" : TYPES[in->m->vars[vr[0]].type]);
    return fmi3Error;
}

#define NO_VARIABLES(Type, ctype)                                                                                   \
    fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, ctype values[],           \
                             size_t nValues)                                                                      \
    {                                                                                                             \
        return none_of(c, "fmi3Get" #Type, #Type, NS_GETTABLE, vr, nvr, values, nValues);                        \
    }                                                                                                             \
    fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const ctype values[],     \
                             size_t nValues)                                                                      \
    {                                                                                                             \
        return none_of(c, "fmi3Set" #Type, #Type, NS_SETTABLE, vr, nvr, values, nValues);                        \
    }

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)
NO_VARIABLES(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    return none_of(c, "fmi3GetBinary", "Binary", NS_GETTABLE, vr, nvr, values, nValues);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    return none_of(c, "fmi3SetBinary", "Binary", NS_SETTABLE, vr, nvr, values, nValues);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    return none_of(c, "fmi3GetClock", "Clock", NS_GETTABLE, vr, nvr, values, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    return none_of(c, "fmi3SetClock", "Clock", NS_SETTABLE, vr, nvr, values, nvr);
}

/* ---- FMU state: a copy of the instance's ns_state (ns_state.c) ---- */

NS_FMU_STATE_FUNCTIONS(fmi3Status, fmi3Instance, fmi3FMUState, fmi3Byte, status_of, fmi3GetFMUState,
                       fmi3SetFMUState, fmi3FreeFMUState, fmi3SerializedFMUStateSize, fmi3SerializeFMUState,
                       fmi3DeserializeFMUState)

/* ---- stepping ---- */

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    ns_instance *in = (ns_instance *)c;
    int status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (in != NULL && (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL
                       || lastSuccessfulTime == NULL)) {
        ns_logf(in, NS_ERROR, "%s: fmi3DoStep: expected pointers for eventHandlingNeeded, terminateSimulation, "
                "earlyReturn and lastSuccessfulTime, received a null pointer", in->name);
        return fmi3Error;
    }
    status = ns_do_step(in, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (in == NULL) return fmi3Error;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    if (status == NS_OK) in->s.time = currentCommunicationPoint + communicationStepSize;
    *lastSuccessfulTime = status == NS_OK ? in->s.time : currentCommunicationPoint;
    return status_of(status);
}

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    return unsupported(c, "fmi3EnterStepMode", "hasEventMode is false: initialization ends in Step Mode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return unsupported(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
