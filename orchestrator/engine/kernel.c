/* The compiled inner loop of the fixed-step master (orchestrator/engine/kernel.py plans it).
 *
 * Same semantics as the Python loops of orchestrator/engine/simulator.py, call for call:
 * per step t_k = t0 + k*h, per component in order (Gauss-Seidel), or all sets, all doSteps,
 * all gets (Jacobi); a step ending on the output grid reads every planned value, the others
 * only the first n_step of each get; after every step the Real buffer is checked for NaN/inf,
 * then the grid row is recorded. It returns at the end of the steps asked for, or at the first
 * call that returns discard, error or fatal, or the first non-finite Real, saying where.
 *
 * The FMI types are declared here with the sizes the standards fix (fmi2Integer and
 * fmi2Boolean are int, fmi3Boolean is bool), so that no FMI header is needed to build it.
 * Compiled with -ffp-contract=off: t0 + k*h must round as Python's does.
 */

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

enum { KIND_REAL = 0, KIND_INTEGER = 1, KIND_BOOLEAN = 2, N_KINDS = 3 };
enum { STATUS_WARNING = 1 };
enum { STOP_DONE = 0, STOP_CALL = 1, STOP_NONFINITE = 2 };

typedef int (*fmi2_set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*fmi2_set_int)(void *, const unsigned int *, size_t, const int *);
typedef int (*fmi2_get_real)(void *, const unsigned int *, size_t, double *);
typedef int (*fmi2_get_int)(void *, const unsigned int *, size_t, int *);
typedef int (*fmi2_do_step)(void *, double, double, int);
typedef int (*fmi3_set_real)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*fmi3_set_int)(void *, const uint32_t *, size_t, const int32_t *, size_t);
typedef int (*fmi3_set_bool)(void *, const uint32_t *, size_t, const bool *, size_t);
typedef int (*fmi3_get_real)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*fmi3_get_int)(void *, const uint32_t *, size_t, int32_t *, size_t);
typedef int (*fmi3_get_bool)(void *, const uint32_t *, size_t, bool *, size_t);
typedef int (*fmi3_do_step)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* One set or get call of one API kind. A set gathers its values from the value buffer at
 * sources[i] into the scratch buffer; a get writes into the value buffer from slot on. */
typedef struct {
    void (*function)(void);
    const uint32_t *vr;
    const int64_t *sources; /* sets only */
    int64_t n;              /* values set, or read on a grid step */
    int64_t n_step;         /* gets: values read on a step inside an output interval */
    int64_t slot;           /* gets: first slot in the value buffer */
    int32_t kind;
    int32_t fmi3;
} ck_op;

typedef struct {
    void *instance;
    void (*do_step)(void);
    const ck_op *sets;
    const ck_op *gets;
    int32_t n_sets;
    int32_t n_gets;
    int32_t fmi3;
    int32_t padding;
} ck_component;

typedef struct {
    double t0;
    double h;
    int64_t every;              /* steps per output interval */
    const ck_component *components;
    int32_t n_components;
    int32_t jacobi;
    void *values[N_KINDS];      /* double, int32, int32 */
    int64_t n_values[N_KINDS];
    void *records[N_KINDS];     /* rows of n_record[kind] values, row 0 = t0 */
    const int64_t *record_slots[N_KINDS];
    int64_t n_record[N_KINDS];
    double *scratch_real;       /* at least as long as the longest op */
    int32_t *scratch_int;
    bool *scratch_bool;
} ck_plan;

typedef struct {
    int64_t k;           /* the step that stopped (STOP_DONE: the next step to take) */
    int32_t reason;      /* STOP_* */
    int32_t component;   /* index into components */
    int32_t op;          /* -1: doStep; 0..n_sets-1: a set; n_sets + i: get i */
    int32_t status;
} ck_stop;

static int set_values(const ck_plan *plan, const ck_component *c, const ck_op *op)
{
    int64_t i;
    size_t n = (size_t)op->n;
    if (op->kind == KIND_REAL) {
        const double *values = plan->values[KIND_REAL];
        for (i = 0; i < op->n; i++)
            plan->scratch_real[i] = values[op->sources[i]];
        return op->fmi3 ? ((fmi3_set_real)op->function)(c->instance, op->vr, n, plan->scratch_real, n)
                        : ((fmi2_set_real)op->function)(c->instance, op->vr, n, plan->scratch_real);
    }
    {
        const int32_t *values = plan->values[op->kind];
        for (i = 0; i < op->n; i++)
            plan->scratch_int[i] = values[op->sources[i]];
        if (!op->fmi3)
            return ((fmi2_set_int)op->function)(c->instance, op->vr, n, (const int *)plan->scratch_int);
        if (op->kind == KIND_INTEGER)
            return ((fmi3_set_int)op->function)(c->instance, op->vr, n, plan->scratch_int, n);
        for (i = 0; i < op->n; i++)
            plan->scratch_bool[i] = plan->scratch_int[i] != 0;
        return ((fmi3_set_bool)op->function)(c->instance, op->vr, n, plan->scratch_bool, n);
    }
}

static int get_values(const ck_plan *plan, const ck_component *c, const ck_op *op, size_t n)
{
    if (op->kind == KIND_REAL) {
        double *into = (double *)plan->values[KIND_REAL] + op->slot;
        return op->fmi3 ? ((fmi3_get_real)op->function)(c->instance, op->vr, n, into, n)
                        : ((fmi2_get_real)op->function)(c->instance, op->vr, n, into);
    }
    {
        int32_t *into = (int32_t *)plan->values[op->kind] + op->slot;
        int status;
        size_t i;
        if (!op->fmi3)
            return ((fmi2_get_int)op->function)(c->instance, op->vr, n, (int *)into);
        if (op->kind == KIND_INTEGER)
            return ((fmi3_get_int)op->function)(c->instance, op->vr, n, into, n);
        status = ((fmi3_get_bool)op->function)(c->instance, op->vr, n, plan->scratch_bool, n);
        for (i = 0; i < n; i++)
            into[i] = plan->scratch_bool[i];
        return status;
    }
}

static int do_step(const ck_component *c, double t, double h)
{
    if (c->fmi3) {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        return ((fmi3_do_step)c->do_step)(c->instance, t, h, true, &event, &terminate, &early, &last);
    }
    return ((fmi2_do_step)c->do_step)(c->instance, t, h, 1);
}

static int stopped(ck_stop *stop, int64_t k, int32_t reason, int32_t component, int32_t op, int32_t status)
{
    stop->k = k;
    stop->reason = reason;
    stop->component = component;
    stop->op = op;
    stop->status = status;
    return reason;
}

static int sets_of(const ck_plan *plan, int32_t i, int64_t k, ck_stop *stop)
{
    const ck_component *c = &plan->components[i];
    int32_t j;
    for (j = 0; j < c->n_sets; j++) {
        int status = set_values(plan, c, &c->sets[j]);
        if (status > STATUS_WARNING)
            return stopped(stop, k, STOP_CALL, i, j, status);
    }
    return STOP_DONE;
}

static int step_of(const ck_plan *plan, int32_t i, int64_t k, double t, ck_stop *stop)
{
    int status = do_step(&plan->components[i], t, plan->h);
    return status > STATUS_WARNING ? stopped(stop, k, STOP_CALL, i, -1, status) : STOP_DONE;
}

static int gets_of(const ck_plan *plan, int32_t i, int64_t k, bool grid, ck_stop *stop)
{
    const ck_component *c = &plan->components[i];
    int32_t j;
    for (j = 0; j < c->n_gets; j++) {
        const ck_op *op = &c->gets[j];
        int64_t n = grid ? op->n : op->n_step;
        int status;
        if (!n)
            continue;
        status = get_values(plan, c, op, (size_t)n);
        if (status > STATUS_WARNING)
            return stopped(stop, k, STOP_CALL, i, c->n_sets + j, status);
    }
    return STOP_DONE;
}

static void record_row(const ck_plan *plan, int64_t row)
{
    int kind;
    for (kind = 0; kind < N_KINDS; kind++) {
        int64_t i, n = plan->n_record[kind];
        const int64_t *slots = plan->record_slots[kind];
        if (kind == KIND_REAL) {
            const double *values = plan->values[kind];
            double *out = (double *)plan->records[kind] + row * n;
            for (i = 0; i < n; i++)
                out[i] = values[slots[i]];
        } else {
            const int32_t *values = plan->values[kind];
            int32_t *out = (int32_t *)plan->records[kind] + row * n;
            for (i = 0; i < n; i++)
                out[i] = values[slots[i]];
        }
    }
}

static bool all_finite(const ck_plan *plan)
{
    const double *values = plan->values[KIND_REAL];
    int64_t i;
    for (i = 0; i < plan->n_values[KIND_REAL]; i++)
        if (!isfinite(values[i]))
            return false;
    return true;
}

/* Take the steps k = begin .. end-1; return a STOP_* reason, with the details in *stop. */
int ck_run(const ck_plan *plan, int64_t begin, int64_t end, ck_stop *stop)
{
    int64_t k;
    int32_t i, n = plan->n_components;
    for (k = begin; k < end; k++) {
        double t = plan->t0 + (double)k * plan->h;
        bool grid = (k + 1) % plan->every == 0;
        if (plan->jacobi) {
            for (i = 0; i < n; i++)
                if (sets_of(plan, i, k, stop))
                    return stop->reason;
            for (i = 0; i < n; i++)
                if (step_of(plan, i, k, t, stop))
                    return stop->reason;
            for (i = 0; i < n; i++)
                if (gets_of(plan, i, k, grid, stop))
                    return stop->reason;
        } else {
            for (i = 0; i < n; i++)
                if (sets_of(plan, i, k, stop) || step_of(plan, i, k, t, stop) || gets_of(plan, i, k, grid, stop))
                    return stop->reason;
        }
        if (!all_finite(plan))
            return stopped(stop, k, STOP_NONFINITE, -1, 0, 0);
        if (grid)
            record_row(plan, (k + 1) / plan->every);
    }
    return stopped(stop, end, STOP_DONE, -1, 0, 0);
}
