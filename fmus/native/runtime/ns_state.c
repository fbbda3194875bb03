/* What both FMI layers (ns_fmi2.c, ns_fmi3.c) check and keep the same way: the phase a call is
 * allowed in, a variable's type, and the FMU state (a copy of the instance's ns_state), saved,
 * restored and serialised with a header naming the model by its GUID.
 *
 * The callers pass the name of their FMI function, so each message names the call that failed;
 * the FMU state functions check the phase themselves (any phase; a null instance is refused).
 * The FMU state is the only memory allocated after instantiation (never in doStep). */
#include "ns_runtime.h"

#include <stdlib.h>
#include <string.h>

static const char *const PHASES[] = {"instantiated", "initialization mode", "step mode", "terminated", "error"};

int ns_allowed(ns_instance *in, const char *function, int phases)
{
    if (in == NULL) return 0;
    if (phases & NS_IN(in->s.phase)) return 1;
    ns_logf(in, NS_ERROR, "%s: %s is not allowed in %s", in->name, function, PHASES[in->s.phase]);
    return 0;
}

int ns_check_arrays(ns_instance *in, const char *function, size_t n, const void *vr, const void *values)
{
    if (n == 0 || (vr != NULL && values != NULL)) return 1;
    ns_logf(in, NS_ERROR, "%s: %s: expected value-reference and value arrays, received a null pointer", in->name,
            function);
    return 0;
}

int ns_check_type(ns_instance *in, const char *function, int vr, int type, const char *const names[3])
{
    const ns_variable *var = &in->m->vars[vr];
    if (var->type == type) return NS_OK;
    ns_logf(in, NS_ERROR, "%s: %s: %s (value reference %d) is a%s %s, not a%s %s", in->name, function, var->name, vr,
            names[var->type][0] == 'I' ? "n" : "", names[var->type], names[type][0] == 'I' ? "n" : "", names[type]);
    return NS_ERROR;
}

void ns_unsupported(ns_instance *in, const char *function, const char *why)
{
    if (in != NULL) ns_logf(in, NS_ERROR, "%s: %s: not provided (%s)", in->name, function, why);
}

/* ---- the phases: what each FMI version's calls of the same name do ---- */

int ns_set_logging(ns_instance *in, const char *function, int on)
{
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    in->logging = on ? 1 : 0;
    return NS_OK;
}

int ns_enter_initialization(ns_instance *in, const char *function)
{
    if (!ns_allowed(in, function, NS_IN(NS_INSTANTIATED))) return NS_ERROR;
    in->s.phase = NS_INITIALIZATION;
    return NS_OK;
}

int ns_end_initialization(ns_instance *in, const char *function)
{
    if (!ns_allowed(in, function, NS_IN(NS_INITIALIZATION))) return NS_ERROR;
    if (ns_exit_initialization(in) != NS_OK) {
        in->s.phase = NS_FAILED;  /* Terminate and Reset lead out */
        return NS_ERROR;
    }
    in->s.phase = NS_STEP;
    return NS_OK;
}

int ns_terminate(ns_instance *in, const char *function)
{
    if (!ns_allowed(in, function, NS_IN(NS_STEP) | NS_IN(NS_FAILED))) return NS_ERROR;
    in->s.phase = NS_TERMINATED;
    return NS_OK;
}

int ns_reset_call(ns_instance *in, const char *function)
{
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    ns_reset(in);
    return NS_OK;
}

int ns_do_step(ns_instance *in, const char *function, double t, double h)
{
    if (!ns_allowed(in, function, NS_IN(NS_STEP))) return NS_ERROR;
    if (!(h > 0.0)) {
        ns_logf(in, NS_ERROR, "%s: %s: expected a communication step size > 0, received %g", in->name, function, h);
        return NS_ERROR;
    }
    return ns_step(in, t, h);
}

/* ---- FMU state ---- */

#define STATE_MAGIC 0x4e53534dUL  /* "NSSM" */
#define GUID_BYTES 40

typedef struct {
    unsigned long magic;
    ns_state s;
} saved_state;

static int ours(const void *state)
{
    return state != NULL && ((const saved_state *)state)->magic == STATE_MAGIC;
}

/* The saved state *state (a state of this FMU, or NULL: allocated here); NULL if neither, logged. */
static saved_state *slot(ns_instance *in, const char *function, void **state)
{
    saved_state *saved;
    if (state == NULL) {
        ns_logf(in, NS_ERROR, "%s: %s: expected a pointer to an FMU state, received a null pointer", in->name, function);
        return NULL;
    }
    if (*state != NULL && !ours(*state)) {
        ns_logf(in, NS_ERROR, "%s: %s: not an FMU state of this FMU", in->name, function);
        return NULL;
    }
    saved = (saved_state *)*state;
    if (saved == NULL) {
        saved = (saved_state *)malloc(sizeof *saved);
        if (saved == NULL) {
            ns_logf(in, NS_ERROR, "%s: %s: out of memory", in->name, function);
            return NULL;
        }
        saved->magic = STATE_MAGIC;
        *state = saved;
    }
    return saved;
}

int ns_state_get(ns_instance *in, const char *function, void **state)
{
    saved_state *saved;
    if (!ns_allowed(in, function, NS_ANY_PHASE) || (saved = slot(in, function, state)) == NULL) return NS_ERROR;
    saved->s = in->s;
    return NS_OK;
}

int ns_state_set(ns_instance *in, const char *function, const void *state)
{
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    if (!ours(state)) {
        ns_logf(in, NS_ERROR, "%s: %s: not an FMU state of this FMU", in->name, function);
        return NS_ERROR;
    }
    in->s = ((const saved_state *)state)->s;
    return ns_restored(in);  /* what the restored state needs beyond its bytes (the shaped reference) */
}

int ns_state_free(ns_instance *in, const char *function, void **state)
{
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    if (state == NULL) return NS_OK;
    free(*state);
    *state = NULL;
    return NS_OK;
}

#define SERIALIZED (GUID_BYTES + sizeof(ns_state))

int ns_state_size(ns_instance *in, const char *function, const void *state, size_t *size)
{
    (void)state;  /* every state serialises to the same size */
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    if (size == NULL) {
        ns_logf(in, NS_ERROR, "%s: %s: expected a pointer to the size, received a null pointer", in->name, function);
        return NS_ERROR;
    }
    *size = SERIALIZED;
    return NS_OK;
}

static void guid_header(const ns_instance *in, unsigned char out[GUID_BYTES])
{
    memset(out, 0, GUID_BYTES);
    strncpy((char *)out, in->m->guid, GUID_BYTES - 1);
}

int ns_state_serialize(ns_instance *in, const char *function, const void *state, unsigned char *bytes, size_t size)
{
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    if (!ours(state) || bytes == NULL || size < SERIALIZED) {
        ns_logf(in, NS_ERROR, "%s: %s: expected an FMU state of this FMU and %lu bytes", in->name, function,
                (unsigned long)SERIALIZED);
        return NS_ERROR;
    }
    guid_header(in, bytes);
    memcpy(bytes + GUID_BYTES, &((const saved_state *)state)->s, sizeof(ns_state));
    return NS_OK;
}

int ns_state_deserialize(ns_instance *in, const char *function, const unsigned char *bytes, size_t size, void **state)
{
    unsigned char guid[GUID_BYTES];
    saved_state *saved;
    if (!ns_allowed(in, function, NS_ANY_PHASE)) return NS_ERROR;
    guid_header(in, guid);
    if (bytes == NULL || size != SERIALIZED || memcmp(bytes, guid, GUID_BYTES) != 0) {
        ns_logf(in, NS_ERROR, "%s: %s: not a serialised state of this FMU (GUID %s, %lu bytes)", in->name, function,
                in->m->guid, (unsigned long)SERIALIZED);
        return NS_ERROR;
    }
    if ((saved = slot(in, function, state)) == NULL) return NS_ERROR;
    memcpy(&saved->s, bytes + GUID_BYTES, sizeof(ns_state));
    return NS_OK;
}
