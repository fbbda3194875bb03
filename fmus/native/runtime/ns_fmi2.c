/* FMI 2.0 Co-Simulation entry points over the native runtime's core (ns_core.c).
 *
 * Every call checks the instance pointer, the phase it is allowed in and its arrays before it
 * touches anything; a refused call logs why and returns fmi2Error. */
#include "fmi2Functions.h"
#include "ns_runtime.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    ns_instance core;                  /* first: an fmi2Component is an ns_instance */
    fmi2CallbackFunctions callbacks;
} fmi2_instance;

static void host_log(void *instance, int status, const char *category, const char *message)
{
    fmi2_instance *in = (fmi2_instance *)instance;
    char escaped[2 * NS_MESSAGE];
    size_t i, k = 0;
    /* the message is the format, its '%' doubled: a host that prints the format as it is reads it right */
    for (i = 0; message[i] != '\0' && k + 2 < sizeof escaped; i++) {
        if (message[i] == '%') escaped[k++] = '%';
        escaped[k++] = message[i];
    }
    escaped[k] = '\0';
    if (in->callbacks.logger != NULL)
        in->callbacks.logger(in->callbacks.componentEnvironment, in->core.name, (fmi2Status)status, category, escaped);
}

#define IN(p) NS_IN(p)

static fmi2Status status_of(int status)
{
    return status == NS_OK ? fmi2OK : status == NS_DISCARD ? fmi2Discard : fmi2Error;
}

static int allowed(fmi2Component c, const char *function, int phases)
{
    return ns_allowed((ns_instance *)c, function, phases);
}

static int arrays(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                  const void *values)
{
    ns_instance *in = (ns_instance *)c;
    size_t i;
    if (!ns_check_arrays(in, function, nvr, vr, values)) return 0;
    for (i = 0; i < nvr; i++)
        if (ns_check_vr(in, function, (int)vr[i], nvr) != NS_OK) return 0;
    return 1;
}

static int typed(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t nvr, int type)
{
    static const char *const TYPES[] = {"Real", "Integer", "Boolean"};
    size_t i;
    for (i = 0; i < nvr; i++)
        if (ns_check_type((ns_instance *)c, function, (int)vr[i], type, TYPES) != NS_OK) return 0;
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    fmi2_instance *in;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || instanceName == NULL || instanceName[0] == '\0') return NULL;
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, NS_MODEL.guid) != 0) {
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "%s: expected a Co-Simulation instance of GUID %s, received type %d and GUID %s",
                              instanceName, NS_MODEL.guid, (int)fmuType, fmuGUID ? fmuGUID : "(null)");
        return NULL;
    }
    if (NS_MODEL.n_vars > NS_MAX_VARS || NS_MODEL.n_states > NS_MAX_STATES || NS_MODEL.n_params > NS_MAX_PARAMS)
        return NULL;
    in = (fmi2_instance *)calloc(1, sizeof *in);
    if (in == NULL) return NULL;
    in->callbacks = *functions;
    ns_init(&in->core, &NS_MODEL, instanceName, host_log, in);
    in->core.logging = loggingOn ? 1 : 0;
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) ns_release((ns_instance *)c);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    return status_of(ns_set_logging((ns_instance *)c, "fmi2SetDebugLogging", loggingOn));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)startTime; (void)stopTimeDefined; (void)stopTime;
    if (!allowed(c, "fmi2SetupExperiment", IN(NS_INSTANTIATED))) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return status_of(ns_enter_initialization((ns_instance *)c, "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return status_of(ns_end_initialization((ns_instance *)c, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return status_of(ns_terminate((ns_instance *)c, "fmi2Terminate"));
}

fmi2Status fmi2Reset(fmi2Component c)
{
    return status_of(ns_reset_call((ns_instance *)c, "fmi2Reset"));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    if (!allowed(c, "fmi2GetReal", NS_GETTABLE) || !arrays(c, "fmi2GetReal", vr, nvr, value)
        || !typed(c, "fmi2GetReal", vr, nvr, NS_REAL))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = ns_get((ns_instance *)c, (int)vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    if (!allowed(c, "fmi2GetInteger", NS_GETTABLE) || !arrays(c, "fmi2GetInteger", vr, nvr, value)
        || !typed(c, "fmi2GetInteger", vr, nvr, NS_INTEGER))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = (fmi2Integer)ns_get((ns_instance *)c, (int)vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    size_t i;
    if (!allowed(c, "fmi2GetBoolean", NS_GETTABLE) || !arrays(c, "fmi2GetBoolean", vr, nvr, value)
        || !typed(c, "fmi2GetBoolean", vr, nvr, NS_BOOLEAN))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = ns_get((ns_instance *)c, (int)vr[i]) != 0.0 ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    if (!allowed(c, "fmi2GetString", NS_GETTABLE) || !arrays(c, "fmi2GetString", vr, nvr, value)) return fmi2Error;
    if (nvr > 0) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2GetString: the FMU has no String variables", ((ns_instance *)c)->name);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    if (!allowed(c, "fmi2SetReal", NS_SETTABLE) || !arrays(c, "fmi2SetReal", vr, nvr, value)
        || !typed(c, "fmi2SetReal", vr, nvr, NS_REAL))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (ns_set((ns_instance *)c, (int)vr[i], value[i]) != NS_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    size_t i;
    if (!allowed(c, "fmi2SetInteger", NS_SETTABLE) || !arrays(c, "fmi2SetInteger", vr, nvr, value)
        || !typed(c, "fmi2SetInteger", vr, nvr, NS_INTEGER))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (ns_set((ns_instance *)c, (int)vr[i], (double)value[i]) != NS_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    size_t i;
    if (!allowed(c, "fmi2SetBoolean", NS_SETTABLE) || !arrays(c, "fmi2SetBoolean", vr, nvr, value)
        || !typed(c, "fmi2SetBoolean", vr, nvr, NS_BOOLEAN))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (ns_set((ns_instance *)c, (int)vr[i], value[i] ? 1.0 : 0.0) != NS_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    if (!allowed(c, "fmi2SetString", NS_SETTABLE) || !arrays(c, "fmi2SetString", vr, nvr, value)) return fmi2Error;
    if (nvr > 0) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2SetString: the FMU has no String variables", ((ns_instance *)c)->name);
        return fmi2Error;
    }
    return fmi2OK;
}

/* FMU state: a copy of the instance's ns_state (ns_state.c). */

NS_FMU_STATE_FUNCTIONS(fmi2Status, fmi2Component, fmi2FMUstate, fmi2Byte, status_of, fmi2GetFMUstate,
                       fmi2SetFMUstate, fmi2FreeFMUstate, fmi2SerializedFMUstateSize, fmi2SerializeFMUstate,
                       fmi2DeSerializeFMUstate)

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    if (c != NULL) ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative is false)", ((ns_instance *)c)->name);
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    if (c != NULL) ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2SetRealInputDerivatives: canInterpolateInputs is false", ((ns_instance *)c)->name);
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    if (c != NULL) ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0", ((ns_instance *)c)->name);
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    return status_of(ns_do_step((ns_instance *)c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (!allowed(c, "fmi2CancelStep", IN(NS_STEP))) return fmi2Error;
    ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2CancelStep: doStep is synchronous; nothing to cancel", ((ns_instance *)c)->name);
    return fmi2Error;
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    if (c != NULL) ns_logf((ns_instance *)c, NS_ERROR, "%s: %s: doStep is synchronous; there is no pending status", ((ns_instance *)c)->name, function);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetStringStatus");
}
