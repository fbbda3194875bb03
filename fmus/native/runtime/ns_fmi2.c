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

/* The phases each call is allowed in, as bits of 1 << enum ns_phase. */
#define IN(p) (1 << (p))
#define ANY_BUT_NOTHING (IN(NS_INSTANTIATED) | IN(NS_INITIALIZATION) | IN(NS_STEP) | IN(NS_TERMINATED) | IN(NS_FAILED))
#define GETTABLE (IN(NS_INITIALIZATION) | IN(NS_STEP) | IN(NS_TERMINATED) | IN(NS_FAILED))
#define SETTABLE (IN(NS_INSTANTIATED) | IN(NS_INITIALIZATION) | IN(NS_STEP))

static const char *const PHASES[] = {"instantiated", "initialization mode", "step mode", "terminated", "error"};

static int allowed(fmi2Component c, const char *function, int phases)
{
    ns_instance *in = (ns_instance *)c;
    if (c == NULL) return 0;
    if (phases & IN(in->s.phase)) return 1;
    ns_logf(in, NS_ERROR, "%s: %s is not allowed in %s", in->name, function, PHASES[in->s.phase]);
    return 0;
}

static int arrays(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                  const void *values)
{
    ns_instance *in = (ns_instance *)c;
    size_t i;
    if (nvr == 0) return 1;
    if (vr == NULL || values == NULL) {
        ns_logf(in, NS_ERROR, "%s: %s: expected value-reference and value arrays, received a null pointer", in->name,
                function);
        return 0;
    }
    for (i = 0; i < nvr; i++)
        if (ns_check_vr(in, function, (int)vr[i], nvr) != NS_OK) return 0;
    return 1;
}

static int typed(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t nvr, int type)
{
    ns_instance *in = (ns_instance *)c;
    static const char *const TYPES[] = {"Real", "Integer", "Boolean"};
    size_t i;
    for (i = 0; i < nvr; i++)
        if (in->m->vars[vr[i]].type != type) {
            ns_logf(in, NS_ERROR, "%s: %s: %s (value reference %u) is a %s, not a %s", in->name, function,
                    in->m->vars[vr[i]].name, vr[i], TYPES[in->m->vars[vr[i]].type], TYPES[type]);
            return 0;
        }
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
    if (!allowed(c, "fmi2SetDebugLogging", ANY_BUT_NOTHING)) return fmi2Error;
    ((ns_instance *)c)->logging = loggingOn ? 1 : 0;
    return fmi2OK;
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
    if (!allowed(c, "fmi2EnterInitializationMode", IN(NS_INSTANTIATED))) return fmi2Error;
    ((ns_instance *)c)->s.phase = NS_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ns_instance *in = (ns_instance *)c;
    if (!allowed(c, "fmi2ExitInitializationMode", IN(NS_INITIALIZATION))) return fmi2Error;
    if (ns_exit_initialization(in) != NS_OK) {
        in->s.phase = NS_FAILED;
        return fmi2Error;
    }
    in->s.phase = NS_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    if (!allowed(c, "fmi2Terminate", IN(NS_STEP) | IN(NS_FAILED))) return fmi2Error;
    ((ns_instance *)c)->s.phase = NS_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (!allowed(c, "fmi2Reset", ANY_BUT_NOTHING)) return fmi2Error;
    ns_reset((ns_instance *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    if (!allowed(c, "fmi2GetReal", GETTABLE) || !arrays(c, "fmi2GetReal", vr, nvr, value)
        || !typed(c, "fmi2GetReal", vr, nvr, NS_REAL))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = ns_get((ns_instance *)c, (int)vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    if (!allowed(c, "fmi2GetInteger", GETTABLE) || !arrays(c, "fmi2GetInteger", vr, nvr, value)
        || !typed(c, "fmi2GetInteger", vr, nvr, NS_INTEGER))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = (fmi2Integer)ns_get((ns_instance *)c, (int)vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    size_t i;
    if (!allowed(c, "fmi2GetBoolean", GETTABLE) || !arrays(c, "fmi2GetBoolean", vr, nvr, value)
        || !typed(c, "fmi2GetBoolean", vr, nvr, NS_BOOLEAN))
        return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = ns_get((ns_instance *)c, (int)vr[i]) != 0.0 ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    if (!allowed(c, "fmi2GetString", GETTABLE) || !arrays(c, "fmi2GetString", vr, nvr, value)) return fmi2Error;
    if (nvr > 0) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2GetString: the FMU has no String variables", ((ns_instance *)c)->name);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    if (!allowed(c, "fmi2SetReal", SETTABLE) || !arrays(c, "fmi2SetReal", vr, nvr, value)
        || !typed(c, "fmi2SetReal", vr, nvr, NS_REAL))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (ns_set((ns_instance *)c, (int)vr[i], value[i]) != NS_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    size_t i;
    if (!allowed(c, "fmi2SetInteger", SETTABLE) || !arrays(c, "fmi2SetInteger", vr, nvr, value)
        || !typed(c, "fmi2SetInteger", vr, nvr, NS_INTEGER))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (ns_set((ns_instance *)c, (int)vr[i], (double)value[i]) != NS_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    size_t i;
    if (!allowed(c, "fmi2SetBoolean", SETTABLE) || !arrays(c, "fmi2SetBoolean", vr, nvr, value)
        || !typed(c, "fmi2SetBoolean", vr, nvr, NS_BOOLEAN))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (ns_set((ns_instance *)c, (int)vr[i], value[i] ? 1.0 : 0.0) != NS_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    if (!allowed(c, "fmi2SetString", SETTABLE) || !arrays(c, "fmi2SetString", vr, nvr, value)) return fmi2Error;
    if (nvr > 0) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2SetString: the FMU has no String variables", ((ns_instance *)c)->name);
        return fmi2Error;
    }
    return fmi2OK;
}

/* FMU state: a copy of the instance's ns_state (everything it changes after instantiation). */
#define STATE_MAGIC 0x4e53534dUL  /* "NSSM" */

typedef struct {
    unsigned long magic;
    ns_state s;
} saved_state;

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    saved_state *saved;
    if (!allowed(c, "fmi2GetFMUstate", ANY_BUT_NOTHING)) return fmi2Error;
    if (state == NULL) return fmi2Error;
    saved = (saved_state *)*state;
    if (saved == NULL) {
        saved = (saved_state *)malloc(sizeof *saved);
        if (saved == NULL) return fmi2Error;
        *state = saved;
    }
    saved->magic = STATE_MAGIC;
    saved->s = ((ns_instance *)c)->s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    const saved_state *saved = (const saved_state *)state;
    if (!allowed(c, "fmi2SetFMUstate", ANY_BUT_NOTHING)) return fmi2Error;
    if (saved == NULL || saved->magic != STATE_MAGIC) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2SetFMUstate: not an FMU state of this FMU", ((ns_instance *)c)->name);
        return fmi2Error;
    }
    ((ns_instance *)c)->s = saved->s;
    return ns_restored((ns_instance *)c) == NS_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    if (!allowed(c, "fmi2FreeFMUstate", ANY_BUT_NOTHING)) return fmi2Error;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* Serialised: a header naming the model (GUID) and the ns_state's bytes. */
#define GUID_BYTES 40

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    (void)state;
    if (!allowed(c, "fmi2SerializedFMUstateSize", ANY_BUT_NOTHING) || size == NULL) return fmi2Error;
    *size = GUID_BYTES + sizeof(ns_state);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    const saved_state *saved = (const saved_state *)state;
    char guid[GUID_BYTES];
    if (!allowed(c, "fmi2SerializeFMUstate", ANY_BUT_NOTHING)) return fmi2Error;
    if (saved == NULL || saved->magic != STATE_MAGIC || bytes == NULL || size < GUID_BYTES + sizeof(ns_state)) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2SerializeFMUstate: expected an FMU state of this FMU and %lu bytes",
                ((ns_instance *)c)->name, (unsigned long)(GUID_BYTES + sizeof(ns_state)));
        return fmi2Error;
    }
    memset(guid, 0, sizeof guid);
    strncpy(guid, NS_MODEL.guid, GUID_BYTES - 1);
    memcpy(bytes, guid, GUID_BYTES);
    memcpy(bytes + GUID_BYTES, &saved->s, sizeof(ns_state));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    saved_state *saved;
    char guid[GUID_BYTES];
    if (!allowed(c, "fmi2DeSerializeFMUstate", ANY_BUT_NOTHING) || state == NULL) return fmi2Error;
    memset(guid, 0, sizeof guid);
    strncpy(guid, NS_MODEL.guid, GUID_BYTES - 1);
    if (bytes == NULL || size != GUID_BYTES + sizeof(ns_state) || memcmp(bytes, guid, GUID_BYTES) != 0) {
        ns_logf((ns_instance *)c, NS_ERROR, "%s: fmi2DeSerializeFMUstate: not a serialised state of this FMU (GUID %s, "
                "%lu bytes)", ((ns_instance *)c)->name, NS_MODEL.guid, (unsigned long)(GUID_BYTES + sizeof(ns_state)));
        return fmi2Error;
    }
    saved = (saved_state *)*state;
    if (saved == NULL) {
        saved = (saved_state *)malloc(sizeof *saved);
        if (saved == NULL) return fmi2Error;
        *state = saved;
    }
    saved->magic = STATE_MAGIC;
    memcpy(&saved->s, bytes + GUID_BYTES, sizeof(ns_state));
    return fmi2OK;
}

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
    ns_instance *in = (ns_instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(c, "fmi2DoStep", IN(NS_STEP))) return fmi2Error;
    if (!(communicationStepSize > 0.0)) {
        ns_logf(in, NS_ERROR, "%s: fmi2DoStep: expected a communication step size > 0, received %g", in->name,
                communicationStepSize);
        return fmi2Error;
    }
    switch (ns_step(in, currentCommunicationPoint, communicationStepSize)) {
    case NS_OK: return fmi2OK;
    case NS_DISCARD: return fmi2Discard;
    default: return fmi2Error;
    }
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
