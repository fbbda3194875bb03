/* What both FMI layers (ns_fmi2.c, ns_fmi3.c) check and keep the same way: the phase a call is
 * allowed in, a variable's type, and the FMU state (a copy of the instance's ns_state), saved,
 * restored and serialised with a header naming the model by its GUID.
 *
 * The callers pass the name of their FMI function, so each message names the call that failed.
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

int ns_state_get(ns_instance *in, const char *function, void **state)
{
    saved_state *saved;
    if (state == NULL) {
        ns_logf(in, NS_ERROR, "%s: %s: expected a pointer to an FMU state, received a null pointer", in->name, function);
        return NS_ERROR;
    }
    if (*state != NULL && !ours(*state)) {
        ns_logf(in, NS_ERROR, "%s: %s: not an FMU state of this FMU", in->name, function);
        return NS_ERROR;
    }
    saved = (saved_state *)*state;
    if (saved == NULL) {
        saved = (saved_state *)malloc(sizeof *saved);
        if (saved == NULL) {
            ns_logf(in, NS_ERROR, "%s: %s: out of memory", in->name, function);
            return NS_ERROR;
        }
        *state = saved;
    }
    saved->magic = STATE_MAGIC;
    saved->s = in->s;
    return NS_OK;
}

int ns_state_set(ns_instance *in, const char *function, const void *state)
{
    if (!ours(state)) {
        ns_logf(in, NS_ERROR, "%s: %s: not an FMU state of this FMU", in->name, function);
        return NS_ERROR;
    }
    in->s = ((const saved_state *)state)->s;
    return NS_OK;
}

void ns_state_free(void **state)
{
    if (state == NULL) return;
    free(*state);
    *state = NULL;
}

size_t ns_state_size(void) { return GUID_BYTES + sizeof(ns_state); }

static void guid_header(const ns_instance *in, unsigned char out[GUID_BYTES])
{
    memset(out, 0, GUID_BYTES);
    strncpy((char *)out, in->m->guid, GUID_BYTES - 1);
}

int ns_state_serialize(ns_instance *in, const char *function, const void *state, unsigned char *bytes, size_t size)
{
    if (!ours(state) || bytes == NULL || size < ns_state_size()) {
        ns_logf(in, NS_ERROR, "%s: %s: expected an FMU state of this FMU and %lu bytes", in->name, function,
                (unsigned long)ns_state_size());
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
    guid_header(in, guid);
    if (state == NULL || bytes == NULL || size != ns_state_size() || memcmp(bytes, guid, GUID_BYTES) != 0
        || (*state != NULL && !ours(*state))) {
        ns_logf(in, NS_ERROR, "%s: %s: not a serialised state of this FMU (GUID %s, %lu bytes)", in->name, function,
                in->m->guid, (unsigned long)ns_state_size());
        return NS_ERROR;
    }
    saved = (saved_state *)*state;
    if (saved == NULL) {
        saved = (saved_state *)malloc(sizeof *saved);
        if (saved == NULL) {
            ns_logf(in, NS_ERROR, "%s: %s: out of memory", in->name, function);
            return NS_ERROR;
        }
        *state = saved;
    }
    saved->magic = STATE_MAGIC;
    memcpy(&saved->s, bytes + GUID_BYTES, sizeof(ns_state));
    return NS_OK;
}
