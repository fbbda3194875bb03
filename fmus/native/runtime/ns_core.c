/* The native runtime's core: parameter checks, the plant's RK4, the sliding laws, the LQR step (its gain: ns_numeric.c).
 *
 * Each function mirrors one Python source, named beside it, operation for operation where the
 * order of floating-point operations matters, so that a native twin follows its pythonfmu FMU
 * to round-off. */
#include "ns_runtime.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define V(in, which) ((in)->s.v[(in)->m->role[which]])

void ns_logf(ns_instance *in, int status, const char *fmt, ...)
{
    char text[NS_MESSAGE];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    /* errors reach the host whether or not logging is on (as the Python FMUs' do) */
    if (in->log != NULL && (in->logging || status >= NS_ERROR))
        in->log(in, status, status >= NS_ERROR ? "logStatusError" : "logAll", text);
}

static void value_text(const ns_instance *in, int vr, char *out, size_t size)
{
    const ns_variable *var = &in->m->vars[vr];
    double value = in->s.v[vr];
    if (var->type == NS_BOOLEAN) snprintf(out, size, value != 0.0 ? "True" : "False");
    else if (var->type == NS_INTEGER) snprintf(out, size, "%d", (int)value);
    else ns_repr(value, out, size);
}

static int passes(const ns_check *c, double value)
{
    if (!isfinite(value)) return 0;  /* NaN and inf, as Interval.__contains__ */
    if (c->has_low && (c->low_open ? !(value > c->low) : !(value >= c->low))) return 0;
    if (c->has_high && (c->high_open ? !(value < c->high) : !(value <= c->high))) return 0;
    return 1;
}

static int run_checks(ns_instance *in)
{
    int k;
    for (k = 0; k < in->m->n_checks; k++) {
        const ns_check *c = &in->m->checks[k];
        char value[48];
        if (passes(c, in->s.v[c->vr])) continue;
        value_text(in, c->vr, value, sizeof value);
        ns_logf(in, NS_ERROR, "%s: %s must be %s, received %s", in->name, c->label, c->expected, value);
        return NS_ERROR;
    }
    return NS_OK;
}

/* ---- the plant: fmus/integrate.py rk4, fmus/slave.py PlantAdapter ---- */

static int substeps(double dt, double max_substep)
{
    double n = ceil(dt / max_substep * (1.0 - 1e-9));
    return n < 1.0 ? 1 : (int)n;
}

static int plant_step(ns_instance *in, double t, double dt)
{
    const ns_model *m = in->m;
    int n = m->n_states, steps, i, j;
    double y[NS_MAX_STATES], k1[NS_MAX_STATES], k2[NS_MAX_STATES], k3[NS_MAX_STATES], k4[NS_MAX_STATES];
    double w[NS_MAX_STATES], h, half, sixth, u = in->s.v[m->u];
    if (!(dt >= 0.0)) {
        ns_logf(in, NS_ERROR, "%s: step size %g s: expected >= 0", in->name, dt);
        return NS_ERROR;
    }
    steps = n ? substeps(dt, V(in, NS_MAX_SUBSTEP)) : 0;  /* a stateless plant has no max_substep */
    h = dt / (steps ? steps : 1);
    half = 0.5 * h;
    sixth = h / 6.0;
    memcpy(y, in->s.x, sizeof(double) * (size_t)n);
    for (i = 0; i < steps; i++) {
        m->rhs(in->s.p, y, u, k1);
        for (j = 0; j < n; j++) w[j] = y[j] + half * k1[j];
        m->rhs(in->s.p, w, u, k2);
        for (j = 0; j < n; j++) w[j] = y[j] + half * k2[j];
        m->rhs(in->s.p, w, u, k3);
        for (j = 0; j < n; j++) w[j] = y[j] + h * k3[j];
        m->rhs(in->s.p, w, u, k4);
        for (j = 0; j < n; j++) y[j] = y[j] + sixth * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
    }
    for (j = 0; j < n; j++) {
        if (!isfinite(y[j])) {  /* fmus/slave.py check_finite: the old state stays */
            char time[40], listing[NS_MESSAGE / 2], value[40];
            size_t used = 0;
            int k;
            listing[0] = '\0';
            for (k = 0; k < n; k++) {
                ns_repr(y[k], value, sizeof value);
                used += (size_t)snprintf(listing + used, used < sizeof listing ? sizeof listing - used : 0, "%s%s = %s",
                                         k ? ", " : "", m->vars[m->state[k]].name, value);
                if (used >= sizeof listing) break;
            }
            ns_repr(t + dt, time, sizeof time);
            ns_logf(in, NS_ERROR, "%s: non-finite state at t = %s s: %s", in->name, time, listing);
            return NS_DISCARD;
        }
    }
    memcpy(in->s.x, y, sizeof(double) * (size_t)n);
    if (m->feedthrough != NULL) in->s.v[m->role[NS_OUT_Y]] = m->feedthrough(in->s.p, u);
    return NS_OK;
}

/* ---- references: ns_shaping.c (controllers/reference.py, controllers/shaping.py) ---- */

#define STEP_SMOOTHNESS 6  /* controllers/reference.py: the smooth step is C6 */

static void reference(ns_instance *in, double t, double r[5])
{
    if (in->shaped != NULL) ns_shaped_jet(in->shaped, &in->s.ref, t, r);
    else if (in->s.forward.on) ns_forward_jet(&in->s.forward, &in->s.ref, in->m->zero_dynamics, in->s.p, t, r);
    else ns_reference_jet(&in->s.ref, t, r);
}

/* ref_target 0: y* shaped so that q_1 follows x* (regular_form.law); 1, or a constant: the reference itself */
static int wants_shaping(const ns_instance *in)
{
    const ns_reference *ref = &in->s.ref;
    return in->m->role[NS_REF_TARGET] >= 0 && V(in, NS_REF_TARGET) == 0.0 && in->m->zero_dynamics != NULL
           && ref->shape != 0 && ref->amplitude != 0.0;
}

static int shape(ns_instance *in)
{
    char error[NS_MESSAGE];
    ns_shaped_free(in->shaped);
    in->shaped = NULL;
    memset(&in->s.forward, 0, sizeof in->s.forward);
    if (!wants_shaping(in)) return NS_OK;
    if (ns_forward_start(&in->s.forward, &in->s.ref, in->m->zero_dynamics, in->s.p)) return NS_OK;
    in->shaped = ns_shape(&in->s.ref, in->m->zero_dynamics, in->s.p, error, sizeof error);
    if (in->shaped == NULL) {
        ns_logf(in, NS_ERROR, "%s: %s", in->name, error);
        return NS_ERROR;
    }
    in->shaped_ref = in->s.ref;
    memcpy(in->shaped_p, in->s.p, sizeof in->shaped_p);
    return NS_OK;
}

static int reference_start(ns_instance *in)
{
    const ns_model *m = in->m;
    ns_reference_init(&in->s.ref, (int)V(in, NS_REF_SHAPE), V(in, NS_Y_REF), V(in, NS_REF_AMPLITUDE),
                      V(in, NS_REF_PERIOD), V(in, NS_REF_START), STEP_SMOOTHNESS);
    if (m->role[NS_REF_TARGET] >= 0 && V(in, NS_REF_TARGET) == 0.0 && m->zero_dynamics == NULL
        && m->shaping_refusal != NULL) {
        ns_logf(in, NS_ERROR, "%s: %s", in->name, m->shaping_refusal);
        return NS_ERROR;
    }
    return shape(in);
}

int ns_restored(ns_instance *in)
{
    int ready = in->s.phase == NS_STEP || in->s.phase == NS_TERMINATED;
    if (in->m->kind == NS_PLANT) return NS_OK;
    if (ready && in->s.forward.on && in->m->zero_dynamics != NULL && in->m->zero_dynamics->jet != NULL) {
        /* a centre's step: the state's memo came with it, a cache of its own x* and p; nothing to shape */
        ns_shaped_free(in->shaped);
        in->shaped = NULL;
        return NS_OK;
    }
    if (ready && wants_shaping(in) && in->shaped != NULL && memcmp(&in->shaped_ref, &in->s.ref, sizeof in->s.ref) == 0
        && memcmp(in->shaped_p, in->s.p, sizeof in->shaped_p) == 0)
        return NS_OK;
    if (!ready) {
        ns_shaped_free(in->shaped);
        in->shaped = NULL;
        return NS_OK;
    }
    return shape(in);
}

/* ---- fixed-time functions: controllers/fixed_time.py ---- */

static double sign(double s) { return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0); }

static void exponents(double a, double mu, double eta, double *kappa, double *gamma)
{
    if (a < 1.0) { *kappa = 1.0; *gamma = eta; }
    else if (a > 1.0) { *kappa = mu; *gamma = mu; }
    else { *kappa = 0.5 * (mu + 1.0); *gamma = 0.5 * (mu + eta); }
}

typedef struct { double alpha, beta, mu, eta, rho, eps, chi_bar, varsigma; } fixed_time;

static fixed_time gains_of(const ns_instance *in, int first)
{
    fixed_time g;
    const ns_state *s = &in->s;
    const int *role = in->m->role;
    g.alpha = s->v[role[first]]; g.beta = s->v[role[first + 1]]; g.mu = s->v[role[first + 2]];
    g.eta = s->v[role[first + 3]]; g.rho = s->v[role[first + 4]]; g.eps = s->v[role[first + 5]];
    g.chi_bar = (g.eta * pow(g.rho, g.eta) - g.eps * pow(g.rho, g.eta)) / (g.rho * cos(g.rho) - g.eps * sin(g.rho));
    g.varsigma = (g.eta * pow(g.rho, g.eta - 1.0) - g.chi_bar * cos(g.rho)) / (g.eps * pow(g.rho, g.eps - 1.0));
    return g;
}

static void chi(double s, const fixed_time *g, double out[3])
{
    double a = fabs(s), sg = sign(s);
    if (a >= g->rho) {
        double kappa, gamma;
        exponents(a, g->mu, g->eta, &kappa, &gamma);
        out[0] = pow(a, gamma) * sg;
        out[1] = gamma * pow(a, gamma - 1.0);
        out[2] = a > 0.0 ? gamma * (gamma - 1.0) * pow(a, gamma - 2.0) * sg : 0.0;
        return;
    }
    {
        double d2_power = a > 0.0 ? g->varsigma * g->eps * (g->eps - 1.0) * pow(a, g->eps - 2.0) * sg : 0.0;
        out[0] = g->chi_bar * sin(s) + g->varsigma * pow(a, g->eps) * sg;
        out[1] = g->chi_bar * cos(s) + g->varsigma * g->eps * pow(a, g->eps - 1.0);
        out[2] = -g->chi_bar * sin(s) + d2_power;
    }
}

static void phi(double s, const fixed_time *g, double out[3])
{
    double a = fabs(s), sg = sign(s), kappa, gamma, c[3], power[3];
    exponents(a, g->mu, g->eta, &kappa, &gamma);
    chi(s, g, c);
    if (kappa == 1.0) { power[0] = s; power[1] = 1.0; power[2] = 0.0; }
    else {
        power[0] = pow(a, kappa) * sg;
        power[1] = kappa * pow(a, kappa - 1.0);
        power[2] = kappa * (kappa - 1.0) * pow(a, kappa - 2.0) * sg;
    }
    out[0] = g->alpha * power[0] + g->beta * c[0];
    out[1] = g->alpha * power[1] + g->beta * c[1];
    out[2] = g->alpha * power[2] + g->beta * c[2];
}

static double reaching_law(double s, const ns_instance *in)
{
    double a = fabs(s), kappa, gamma, sg = sign(s);
    exponents(a, V(in, NS_MU_BAR), V(in, NS_ETA_BAR), &kappa, &gamma);
    return -V(in, NS_ALPHA_BAR) * pow(a, kappa) * sg - V(in, NS_BETA_BAR) * pow(a, gamma) * sg;
}

/* controllers/cart_pendulum/law.py saturate: limit <= 0 is no limit */
static double saturate(double value, double limit)
{
    if (limit <= 0.0) return value;
    return fmin(fmax(value, -limit), limit);
}

/* ---- the RBF estimator: controllers/rbf.py ---- */

static void rbf_start(ns_instance *in)
{
    int nodes = (int)V(in, NS_RBF_NODES), i;
    in->s.rbf_n = nodes * nodes;
    for (i = 0; i < nodes; i++)  /* numpy.linspace(-1, 1, nodes) */
        in->s.rbf_axis[i] = nodes > 1 ? (i == nodes - 1 ? 1.0 : -1.0 + i * (2.0 / (nodes - 1))) : 0.0;
    memset(in->s.w_f, 0, sizeof in->s.w_f);
    memset(in->s.w_g, 0, sizeof in->s.w_g);
}

static void rbf_features(const ns_instance *in, double z, double zd, double *h)
{
    int nodes = (int)V(in, NS_RBF_NODES), i, j;
    double width = V(in, NS_RBF_WIDTH), k = -1.0 / (2.0 * pow(width, 2)), f0[NS_RBF_MAX_NODES], f1[NS_RBF_MAX_NODES];
    double a = z * (1.0 / V(in, NS_RBF_SPAN_Z)), b = zd * (1.0 / V(in, NS_RBF_SPAN_ZD));
    for (i = 0; i < nodes; i++) {
        double c = in->s.rbf_axis[i];
        f0[i] = exp(k * (a - c) * (a - c));
        f1[i] = exp(k * (b - c) * (b - c));
    }
    for (i = 0; i < nodes; i++)
        for (j = 0; j < nodes; j++) h[i * nodes + j] = (1.0 * f0[i]) * f1[j];
}

static void rbf_project(double *w, int n, double w_max)
{
    double total = 0.0, norm;
    int i;
    for (i = 0; i < n; i++) total += w[i] * w[i];
    norm = sqrt(total);
    if (norm > w_max)
        for (i = 0; i < n; i++) w[i] = w[i] * (w_max / norm);
}

static void rbf_update(ns_instance *in, const double *h, double sliding, double gain, double u, double dt)
{
    int i, n = in->s.rbf_n;
    double common = dt * sliding * gain;
    double rate_f = V(in, NS_RBF_GAMMA_F) * common, rate_g = V(in, NS_RBF_GAMMA_G) * common * u;
    double leak = dt * V(in, NS_RBF_SIGMA);
    for (i = 0; i < n; i++) in->s.w_f[i] = in->s.w_f[i] + (rate_f * h[i] - leak * in->s.w_f[i]);
    for (i = 0; i < n; i++) in->s.w_g[i] = in->s.w_g[i] + (rate_g * h[i] - leak * in->s.w_g[i]);
    rbf_project(in->s.w_f, n, V(in, NS_RBF_W_MAX));
    rbf_project(in->s.w_g, n, V(in, NS_RBF_W_MAX));
}

/* ---- the instance ---- */

void ns_release(ns_instance *in)
{
    ns_shaped_free(in->shaped);
    in->shaped = NULL;
}

void ns_reset(ns_instance *in)
{
    int vr;
    ns_release(in);
    memset(&in->s, 0, sizeof in->s);
    for (vr = 0; vr < in->m->n_vars; vr++) in->s.v[vr] = in->m->vars[vr].start;
    in->s.next_sample = -HUGE_VAL;
    in->s.phase = NS_INSTANTIATED;
}

void ns_init(ns_instance *in, const ns_model *m, const char *name, ns_logger log, void *host)
{
    memset(in, 0, sizeof *in);
    in->m = m;
    snprintf(in->name, sizeof in->name, "%s", name);
    in->log = log;
    in->host = host;
    ns_reset(in);
}

double ns_get(const ns_instance *in, int vr)
{
    const ns_model *m = in->m;
    if (m->kind == NS_PLANT && m->vars[vr].causality == NS_OUTPUT) {
        int i;
        for (i = 0; i < m->n_states; i++)
            if (m->state[i] == vr) return in->s.has_state ? in->s.x[i] : in->s.v[m->initial[i]];
    }
    return in->s.v[vr];
}

int ns_check_vr(ns_instance *in, const char *function, int vr, size_t n)
{
    (void)n;
    if (vr < 0 || vr >= in->m->n_vars) {
        ns_logf(in, NS_ERROR, "%s: %s: unknown value reference %d (expected 0 to %d)", in->name, function, vr,
                in->m->n_vars - 1);
        return NS_ERROR;
    }
    return NS_OK;
}

int ns_set(ns_instance *in, int vr, double value)
{
    const ns_variable *var = &in->m->vars[vr];
    if (var->causality == NS_OUTPUT) {
        ns_logf(in, NS_ERROR, "%s: %s is an output; it cannot be set", in->name, var->name);
        return NS_ERROR;
    }
    if (var->causality == NS_PARAMETER && in->s.phase != NS_INSTANTIATED && in->s.phase != NS_INITIALIZATION) {
        ns_logf(in, NS_ERROR, "%s: %s is a fixed parameter; it can be set only before initialization ends", in->name,
                var->name);
        return NS_ERROR;
    }
    in->s.v[vr] = value;
    return NS_OK;
}

static int controller_start(ns_instance *in)
{
    const ns_model *m = in->m;
    int i;
    for (i = 0; i < m->n_params; i++) in->s.p[i] = in->s.v[m->param[i]];
    if (reference_start(in) != NS_OK) return NS_ERROR;
    if (m->kind == NS_NSTSMC) {
        in->s.rbf_n = 0;
        if (V(in, NS_RBF_ON) != 0.0) {
            /* run_checks held rbf_nodes to its declared range; this guards the arrays' size should the two part */
            if (V(in, NS_RBF_NODES) > NS_RBF_MAX_NODES) {
                ns_logf(in, NS_ERROR, "%s: rbf_nodes must be at most %d (this runtime's arrays), received %g", in->name,
                        NS_RBF_MAX_NODES, V(in, NS_RBF_NODES));
                return NS_ERROR;
            }
            rbf_start(in);
        }
    }
    if (m->kind == NS_LQR) {
        double q[NS_MAX_STATES], a[NS_MAX_STATES * NS_MAX_STATES], b[NS_MAX_STATES], r = V(in, NS_R_U);
        for (i = 0; i < 4; i++) q[i] = in->s.v[m->role[NS_Q_W0 + i]];  /* checked: run_checks */
        m->linearisation(in->s.p, a, b);
        if (!ns_lqr_gain(a, b, q, r, m->n_states, in->s.gain)) {
            ns_logf(in, NS_ERROR, "%s: LQR: expected %d stable Hamiltonian eigenvalues (is (A, B) stabilisable and "
                    "Q >= 0?)", in->name, m->n_states);
            return NS_ERROR;
        }
        in->s.u_eq = m->u_eq(in->s.p);
    }
    return NS_OK;
}

int ns_exit_initialization(ns_instance *in)
{
    const ns_model *m = in->m;
    int i;
    if (run_checks(in) != NS_OK) return NS_ERROR;
    if (m->kind == NS_PLANT) {
        for (i = 0; i < m->n_params; i++) in->s.p[i] = in->s.v[m->param[i]];
        for (i = 0; i < m->n_states; i++) in->s.x[i] = in->s.v[m->initial[i]];
        in->s.has_state = 1;
        return NS_OK;
    }
    return controller_start(in);
}

static int outside_domain(ns_instance *in, const double *x, double t)
{
    const ns_model *m = in->m;
    int k;
    for (k = 0; k < m->n_domain; k++) {
        const ns_domain *d = &m->domain[k];
        double value = x[d->state];
        if (isfinite(value) && (!d->bounded || (value >= d->low && value <= d->high))) continue;
        {
            char v[40], time[40], range[80];
            ns_repr(value, v, sizeof v);
            ns_repr(t, time, sizeof time);
            if (d->bounded) snprintf(range, sizeof range, "[%g, %g]", d->low, d->high);
            else snprintf(range, sizeof range, "(-inf, inf)");
            ns_logf(in, NS_ERROR, "%s: %s = %s at t = %s s is outside the controller's domain %s", in->name,
                    m->vars[m->state[d->state]].name, v, time, range);
        }
        return 1;
    }
    return 0;
}

static void set_out(ns_instance *in, int role, double value)
{
    int vr = in->m->role[role];
    if (vr >= 0) in->s.v[vr] = value;
}

/* The sliding laws: the generated SlidingLaw.step (controllers/design/codegen.py), with the
 * RBF weights held while the input saturates (conditional integration, as the hand-written
 * cart-pendulum law). */
static int sliding_step(ns_instance *in, double t, const double *x, double dt)
{
    const ns_model *m = in->m;
    double r[5], wanted, zdd, u, f_hat, g_hat, asked;
    ns_chain c;
    double h[NS_RBF_MAX_WEIGHTS];
    memset(&c, 0, sizeof c);
    reference(in, t, r);
    m->stage1(in->s.p, x, r, &c);
    if (m->kind == NS_NSTSMC) {
        fixed_time g1 = gains_of(in, NS_ALPHA1);
        phi(c.xi, &g1, c.p1);
    } else {
        double l1 = V(in, NS_LAMBDA1);
        c.p1[0] = l1 * c.xi; c.p1[1] = l1; c.p1[2] = 0.0;
    }
    m->stage2(in->s.p, x, r, &c);
    if (m->kind == NS_NSTSMC) {
        fixed_time g2 = gains_of(in, NS_ALPHA2);
        phi(c.ups1, &g2, c.p2);
    } else {
        double l2 = V(in, NS_LAMBDA2);
        c.p2[0] = l2 * c.ups1; c.p2[1] = l2; c.p2[2] = 0.0;
    }
    m->stage3(in->s.p, x, r, &c);
    if (m->kind == NS_NSTSMC) wanted = reaching_law(c.ups2, in);
    else wanted = -V(in, NS_K) * saturate(c.ups2 / V(in, NS_BOUNDARY), 1.0) - V(in, NS_Q) * c.ups2;
    zdd = (wanted - c.a) / c.b;
    f_hat = c.fbar_n;
    g_hat = c.gbar_n;
    asked = (zdd - f_hat) / g_hat;
    u = saturate(asked, V(in, NS_U_MAX));
    if (in->s.rbf_n > 0) {
        int i, n = in->s.rbf_n;
        double sf = 0.0, sg = 0.0, lo, hi;
        rbf_features(in, x[2], x[3], h);
        for (i = 0; i < n; i++) sf += in->s.w_f[i] * h[i];
        for (i = 0; i < n; i++) sg += in->s.w_g[i] * h[i];
        f_hat = c.fbar_n + sf;
        g_hat = c.gbar_n + sg;
        lo = V(in, NS_RBF_G_LOW) * c.gbar_n;
        hi = V(in, NS_RBF_G_HIGH) * c.gbar_n;
        if (lo > hi) { double s = lo; lo = hi; hi = s; }
        g_hat = fmin(fmax(g_hat, lo), hi);
        asked = (zdd - f_hat) / g_hat;
        u = saturate(asked, V(in, NS_U_MAX));
        if (u == asked) rbf_update(in, h, c.ups2, c.b, u, dt);
    }
    if (!isfinite(u)) {
        char time[40];
        ns_repr(t, time, sizeof time);
        ns_logf(in, NS_ERROR, "%s: t = %s s: the law's arithmetic failed (non-finite input %s); expected finite values: "
                "the loop has diverged", in->name, time, m->vars[m->u].name);
        return NS_DISCARD;
    }
    in->s.v[m->u] = u;
    set_out(in, NS_OUT_Y, c.y); set_out(in, NS_OUT_XI, c.xi); set_out(in, NS_OUT_VARPI, c.varpi);
    set_out(in, NS_OUT_UPS1, c.ups1); set_out(in, NS_OUT_UPS2, c.ups2); set_out(in, NS_OUT_REACHING, wanted);
    set_out(in, NS_OUT_D, c.d); set_out(in, NS_OUT_E, c.e); set_out(in, NS_OUT_F_HAT, f_hat);
    set_out(in, NS_OUT_G_HAT, g_hat);
    return NS_OK;
}

static int lqr_step(ns_instance *in, double t, const double *x)
{
    const ns_model *m = in->m;
    double r[5], e[NS_MAX_STATES], u;
    int i;
    reference(in, t, r);
    e[0] = x[0] - r[0];
    e[1] = x[1] - r[1];
    for (i = 2; i < m->n_states; i++) e[i] = x[i] - m->equilibrium[i];
    u = in->s.u_eq - (in->s.gain[0] * e[0] + in->s.gain[1] * e[1] + in->s.gain[2] * e[2] + in->s.gain[3] * e[3]);
    in->s.v[m->u] = saturate(u, V(in, NS_U_MAX));
    set_out(in, NS_OUT_ERROR, e[0]);
    return NS_OK;
}

/* fmus/controller_adapter.py ControllerAdapter.step */
static int controller_step(ns_instance *in, double t, double h)
{
    const ns_model *m = in->m;
    double period = V(in, NS_SAMPLE_PERIOD), x[NS_MAX_STATES];
    int i;
    if (period > 0.0) {
        double steps = period / h;
        if (fabs(steps - round(steps)) > 1e-9 * steps || round(steps) < 1) {
            char p[40], hh[40];
            ns_repr(period, p, sizeof p);
            ns_repr(h, hh, sizeof hh);
            ns_logf(in, NS_ERROR, "%s: sample_period = %s s is not a whole number of communication steps h = %s s; "
                    "expected a multiple of h", in->name, p, hh);
            return NS_DISCARD;
        }
        if (t < in->s.next_sample - 0.5 * h) return NS_OK;
        in->s.next_sample = t + period;
    }
    for (i = 0; i < m->n_states; i++) x[i] = in->s.v[m->state[i]];
    if (outside_domain(in, x, t)) return NS_DISCARD;
    if (m->kind == NS_LQR) return lqr_step(in, t, x);
    return sliding_step(in, t, x, period > 0.0 ? period : h);
}

int ns_step(ns_instance *in, double t, double h)
{
    if (in->m->kind == NS_PLANT) return plant_step(in, t, h);
    return controller_step(in, t, h);
}
