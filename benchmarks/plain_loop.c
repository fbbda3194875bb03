/* The floor of a fixed-step master: a plain C loop over FMI 2.0 FMUs, Real connections only.
 *
 * Per step, per FMU in order: fmi2SetReal of its inputs from the value buffer, fmi2DoStep,
 * fmi2GetReal of its outputs into the buffer; statuses checked, nothing recorded. The FMUs
 * are instantiated and initialized by fmpy (benchmarks/master_floor.py); only the steps are
 * timed, as a master written in C would take them.
 */

#include <stddef.h>
#include <stdint.h>

typedef int (*set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*get_real)(void *, const unsigned int *, size_t, double *);
typedef int (*do_step)(void *, double, double, int);

typedef struct {
    void *instance;
    void (*set)(void);
    void (*get)(void);
    void (*step)(void);
    const unsigned int *in_vr;
    const int64_t *in_slot;
    const unsigned int *out_vr;
    int64_t n_in;
    int64_t n_out;
    int64_t out_slot; /* its outputs are values[out_slot .. out_slot + n_out - 1] */
} plain_fmu;

int plain_loop(const plain_fmu *fmus, int n_fmus, double *values, double *inputs, double t0, double h, int64_t steps)
{
    int64_t k, j;
    int i;
    for (k = 0; k < steps; k++) {
        double t = t0 + (double)k * h;
        for (i = 0; i < n_fmus; i++) {
            const plain_fmu *f = &fmus[i];
            for (j = 0; j < f->n_in; j++)
                inputs[j] = values[f->in_slot[j]];
            if (((set_real)f->set)(f->instance, f->in_vr, (size_t)f->n_in, inputs) > 1)
                return 1;
            if (((do_step)f->step)(f->instance, t, h, 1) > 1)
                return 2;
            if (((get_real)f->get)(f->instance, f->out_vr, (size_t)f->n_out, values + f->out_slot) > 1)
                return 3;
        }
    }
    return 0;
}
