/* The native FMUs' runtime: one hand-written core shared by every plant and controller FMU.
 *
 * The core knows no FMI version: ns_fmi2.c and ns_fmi3.c (with ns_fmi3_absent.c) wrap it in
 * the entry points of one version, over what both check alike (ns_state.c). What is plant-specific (the expressions from the sympy derivation and the
 * variable tables from the Python declarations) comes in as one const ns_model, written by
 * fmus/native/ccode.py into model.c. Every value lives in the instance (ns_instance); the
 * core allocates nothing after instantiation. C99, no dependency but libc and libm.
 */
#ifndef NS_RUNTIME_H
#define NS_RUNTIME_H

#include <stddef.h>

#define NS_MAX_VARS 160       /* value references 0 .. n_vars - 1 */
#define NS_MAX_STATES 8
#define NS_MAX_PARAMS 24
#define NS_RBF_MAX_NODES 16   /* rbf_nodes per input, its declared max (controllers/rbf.py RBF_NODES) */
#define NS_RBF_MAX_WEIGHTS (NS_RBF_MAX_NODES * NS_RBF_MAX_NODES)
#define NS_MESSAGE 1024

enum ns_type { NS_REAL, NS_INTEGER, NS_BOOLEAN };
enum ns_causality { NS_PARAMETER, NS_INPUT, NS_OUTPUT };
enum ns_kind { NS_PLANT, NS_NSTSMC, NS_SMC, NS_LQR };
enum ns_status { NS_OK = 0, NS_WARNING = 1, NS_DISCARD = 2, NS_ERROR = 3, NS_FATAL = 4 };

typedef struct {
    const char *name;
    int type;          /* enum ns_type */
    int causality;     /* enum ns_causality */
    double start;
} ns_variable;

typedef struct {
    int vr;            /* the value checked */
    const char *label; /* the refusal, as controllers/interval.py refusal words it: */
    const char *expected; /* "<label> must be <expected>, received <value>"; NaN and inf always refused */
    int has_low, low_open, has_high, high_open;
    double low, high;
} ns_check;

typedef struct {
    int state;         /* index into the state */
    int bounded;       /* 0: any finite value */
    double low, high;
} ns_domain;

/* The values of the sliding chain, stage by stage (fmus/native/ccode.py writes the stages). */
typedef struct {
    double psi, y, xi, dxi;                   /* stage 1 */
    double p1[3];                              /* runtime: phi_1(xi) and its derivatives */
    double varpi, ups1;                        /* stage 2 */
    double p2[3];                              /* runtime: phi_2(Upsilon_1) */
    double dups1, e, ups2, a, b, d, fbar_n, gbar_n; /* stage 3 */
} ns_chain;

/* Roles: the value reference of each variable the core reads or writes by meaning (-1: absent). */
enum ns_role {
    NS_MAX_SUBSTEP,
    NS_SAMPLE_PERIOD, NS_Y_REF, NS_REF_SHAPE, NS_REF_AMPLITUDE, NS_REF_PERIOD, NS_REF_START, NS_U_MAX,
    NS_ALPHA1, NS_BETA1, NS_MU1, NS_ETA1, NS_RHO1, NS_EPS1,
    NS_ALPHA2, NS_BETA2, NS_MU2, NS_ETA2, NS_RHO2, NS_EPS2,
    NS_ALPHA_BAR, NS_BETA_BAR, NS_MU_BAR, NS_ETA_BAR,
    NS_RBF_ON, NS_RBF_NODES, NS_RBF_SPAN_Z, NS_RBF_SPAN_ZD, NS_RBF_WIDTH, NS_RBF_GAMMA_F, NS_RBF_GAMMA_G,
    NS_RBF_SIGMA, NS_RBF_W_MAX, NS_RBF_G_LOW, NS_RBF_G_HIGH,
    NS_LAMBDA1, NS_LAMBDA2, NS_K, NS_Q, NS_BOUNDARY,
    NS_Q_W0, NS_Q_W1, NS_Q_W2, NS_Q_W3, NS_R_U,
    NS_OUT_Y, NS_OUT_XI, NS_OUT_VARPI, NS_OUT_UPS1, NS_OUT_UPS2, NS_OUT_REACHING, NS_OUT_D, NS_OUT_E,
    NS_OUT_F_HAT, NS_OUT_G_HAT, NS_OUT_ERROR,
    NS_REF_TARGET,
    NS_ROLES
};

/* A reference with its derivatives up to NS_ORDER (controllers/reference.py Reference): shape 0 constant,
 * 1 sine, 2 the smooth step C^smoothness; step holds that polynomial's monomial coefficients. */
#define NS_ORDER 4
#define NS_MAX_SMOOTHNESS 12
typedef struct {
    int shape, smoothness;
    double offset, amplitude, period, start;
    double step[2 * NS_MAX_SMOOTHNESS + 2];
} ns_reference;

/* What shaping needs of a plant (controllers/regular_form.py zero_dynamics, from the generated
 * zero_dynamics, zero_dynamics_rest and psi_jet), at the nominal parameters p: psi_1(z) of (4); z'' while q_1
 * moves on x*(t), x = (x*, x*', z, z'), q1dd = x*''; a^2 (> 0 a saddle, < 0 a centre); z at rest,
 * from which the grid solves for w = z - z*; and psi_1(z(t)) with its four time derivatives along the zero
 * dynamics, arg = (z, z', x*, x*', x*'', x*''', x*''''), for a centre's step (NULL: psi_1 has no closed form). */
typedef struct {
    double (*psi)(const double *p, double z);
    double (*accel)(const double *p, const double *x, double q1dd);
    double (*a2)(const double *p);
    double rest;
    void (*jet)(const double *p, const double *arg, double out[NS_ORDER + 1]);
} ns_zero_dynamics;

/* A centre's step shaped forward in time (ns_shaping.c, controllers/shaping.py ForwardShapedReference): RK4 on
 * the grid t_j = start + j step from rest, and the memo of its last grid point (j, w = z - z*, w'). */
typedef struct {
    int on;            /* 0: not this shaping */
    double step, j, w, dw;
} ns_forward;

/* y* shaped so that q1 follows x* (ns_shaping.c): allocated by ns_shape, released by ns_shaped_free */
typedef struct ns_shaped ns_shaped;

typedef struct ns_model {
    const char *name;          /* model identifier */
    const char *guid;
    int kind;                  /* enum ns_kind */
    int n_vars;
    const ns_variable *vars;   /* indexed by value reference */
    int n_checks;
    const ns_check *checks;    /* in the order the Python FMU checks */
    int n_states;
    const int *state;          /* plant: the outputs; controller: the inputs (state order) */
    const int *initial;        /* plant: <state>0 */
    int n_params;
    const int *param;          /* plant: the physical parameters; controller: the nominal model */
    int u;                     /* plant: the input; controller: its output */
    int role[NS_ROLES];
    /* plant */
    void (*rhs)(const double *p, const double *x, double u, double *dx);
    /* sliding controllers: the chain, staged as the Python runtime's */
    void (*stage1)(const double *p, const double *x, const double *r, ns_chain *c);
    void (*stage2)(const double *p, const double *x, const double *r, ns_chain *c);
    void (*stage3)(const double *p, const double *x, const double *r, ns_chain *c);
    /* LQR: A (row-major n x n), B (n) at the equilibrium, the input holding it, the equilibrium */
    void (*linearisation)(const double *p, double *a, double *b);
    double (*u_eq)(const double *p);
    const double *equilibrium; /* of the state */
    int n_domain;
    const ns_domain *domain;
    /* plant: an output computed from the input held over the step, y = feedthrough(p, u), written to
     * the NS_OUT_Y role at each step (NULL: the outputs are the states) */
    double (*feedthrough)(const double *p, double u);
    /* controller: reference shaping for ref_target 0 (NS_REF_TARGET), the plant's zero dynamics, or NULL and
     * the message that refuses it (NULL: no ref_target) */
    const ns_zero_dynamics *zero_dynamics;
    const char *shaping_refusal;
} ns_model;

/* Everything an instance changes after instantiation: FMU state = one copy of this struct. */
typedef struct {
    double v[NS_MAX_VARS];     /* every variable's value by value reference (Integers, Booleans exactly) */
    int phase;
    /* plant */
    double x[NS_MAX_STATES];
    int has_state;
    double p[NS_MAX_PARAMS];   /* the physical parameters or the nominal model, checked */
    /* controller */
    double next_sample;
    int rbf_n;                 /* weights per vector (0: estimator off) */
    double rbf_axis[NS_RBF_MAX_NODES];
    double w_f[NS_RBF_MAX_WEIGHTS], w_g[NS_RBF_MAX_WEIGHTS];
    double gain[NS_MAX_STATES];/* LQR */
    double u_eq;
    double time;               /* the last communication point (FMI 3.0's independent variable) */
    ns_reference ref;          /* the reference of the parameters (x* with ref_target 0, else y*) */
    /* a centre's step: its memo changes as time advances, so it lives here. It is a cache (the shaped y*(t) is a
     * pure function of t, ref and p, which travel with it): an FMU state copies it harmlessly, and a state set
     * back to an earlier t only restarts the grid from the step's start. */
    ns_forward forward;
} ns_state;

typedef void (*ns_logger)(void *instance, int status, const char *category, const char *message);

typedef struct {
    const ns_model *m;
    char name[256];
    ns_logger log;             /* the FMI layer's: it knows the host's callback */
    void *host;                /* the FMI layer's own data (its callbacks) */
    int logging;
    ns_state s;
    /* y* shaped from s.ref at the nominal parameters shaped_p (NULL: unshaped); outside ns_state: an FMU state
     * restored with other parameters shapes again (ns_restored) */
    ns_shaped *shaped;
    ns_reference shaped_ref;
    double shaped_p[NS_MAX_PARAMS];
} ns_instance;

/* Phases of the state machine (FMI 2 names; FMI 3 maps its own onto them). */
enum ns_phase { NS_INSTANTIATED, NS_INITIALIZATION, NS_STEP, NS_TERMINATED, NS_FAILED };
/* The phases a call is allowed in, as bits of 1 << enum ns_phase (ns_allowed). */
#define NS_IN(p) (1 << (p))
#define NS_ANY_PHASE (NS_IN(NS_INSTANTIATED) | NS_IN(NS_INITIALIZATION) | NS_IN(NS_STEP) | NS_IN(NS_TERMINATED) \
                      | NS_IN(NS_FAILED))
#define NS_GETTABLE (NS_IN(NS_INITIALIZATION) | NS_IN(NS_STEP) | NS_IN(NS_TERMINATED) | NS_IN(NS_FAILED))
#define NS_SETTABLE (NS_IN(NS_INSTANTIATED) | NS_IN(NS_INITIALIZATION) | NS_IN(NS_STEP))

extern const ns_model NS_MODEL;

/* core */
void ns_init(ns_instance *in, const ns_model *m, const char *name, ns_logger log, void *host);
void ns_reset(ns_instance *in);
void ns_release(ns_instance *in);                    /* what the instance allocated: before it is freed */
int ns_restored(ns_instance *in);                    /* after an FMU state is set: the reference it needs */
int ns_exit_initialization(ns_instance *in);
int ns_step(ns_instance *in, double t, double h);
double ns_get(const ns_instance *in, int vr);
int ns_set(ns_instance *in, int vr, double value);   /* NS_ERROR (logged) if not settable now */
int ns_check_vr(ns_instance *in, const char *function, int vr, size_t n);
void ns_logf(ns_instance *in, int status, const char *fmt, ...);
void ns_repr(double value, char *out, size_t size);  /* Python's repr of a float */
/* K of u = -K x for (A, B, Q = diag(q), R = r), n states; 0 when no stabilising solution is found */
int ns_lqr_gain(const double *a, const double *b, const double *q, double r, int n, double *gain);

/* what both FMI layers check and keep alike (ns_state.c); function: the FMI call, for the messages */
int ns_allowed(ns_instance *in, const char *function, int phases);  /* 1: allowed; 0: logged (or in is NULL) */
void ns_unsupported(ns_instance *in, const char *function, const char *why);  /* logs why */
int ns_check_arrays(ns_instance *in, const char *function, size_t n, const void *vr, const void *values);  /* 1: ok */
int ns_check_type(ns_instance *in, const char *function, int vr, int type, const char *const names[3]);
/* the calls that change the phase, each checked against it */
int ns_set_logging(ns_instance *in, const char *function, int on);
int ns_enter_initialization(ns_instance *in, const char *function);
int ns_end_initialization(ns_instance *in, const char *function);  /* the checks (ns_exit_initialization) */
int ns_terminate(ns_instance *in, const char *function);
int ns_reset_call(ns_instance *in, const char *function);
int ns_do_step(ns_instance *in, const char *function, double t, double h);  /* h > 0, then ns_step */
int ns_state_get(ns_instance *in, const char *function, void **state);  /* allocates *state if NULL */
int ns_state_set(ns_instance *in, const char *function, const void *state);
int ns_state_free(ns_instance *in, const char *function, void **state);
int ns_state_size(ns_instance *in, const char *function, const void *state, size_t *size);  /* serialised */
int ns_state_serialize(ns_instance *in, const char *function, const void *state, unsigned char *bytes, size_t size);
int ns_state_deserialize(ns_instance *in, const char *function, const unsigned char *bytes, size_t size,
                         void **state);

/* The six FMU state entry points of one FMI version over the functions above: FMI 2.0's and 3.0's
 * differ only in their names and types (status_of: the version's status from an enum ns_status). */
#define NS_FMU_STATE_FUNCTIONS(Status, Instance, State, Byte, status_of, get, set, free_, size, serialize, deserialize) \
    Status get(Instance c, State *state)                                                                          \
    {                                                                                                             \
        return status_of(ns_state_get((ns_instance *)c, #get, state));                                            \
    }                                                                                                             \
    Status set(Instance c, State state)                                                                           \
    {                                                                                                             \
        return status_of(ns_state_set((ns_instance *)c, #set, state));                                            \
    }                                                                                                             \
    Status free_(Instance c, State *state)                                                                        \
    {                                                                                                             \
        return status_of(ns_state_free((ns_instance *)c, #free_, state));                                         \
    }                                                                                                             \
    Status size(Instance c, State state, size_t *n)                                                               \
    {                                                                                                             \
        return status_of(ns_state_size((ns_instance *)c, #size, state, n));                                       \
    }                                                                                                             \
    Status serialize(Instance c, State state, Byte bytes[], size_t n)                                             \
    {                                                                                                             \
        return status_of(ns_state_serialize((ns_instance *)c, #serialize, state, (unsigned char *)bytes, n));     \
    }                                                                                                             \
    Status deserialize(Instance c, const Byte bytes[], size_t n, State *state)                                    \
    {                                                                                                             \
        return status_of(ns_state_deserialize((ns_instance *)c, #deserialize, (const unsigned char *)bytes, n,    \
                                              state));                                                            \
    }
/* references and their shaping (ns_shaping.c) */
int ns_reference_init(ns_reference *r, int shape, double offset, double amplitude, double period, double start,
                      int smoothness);  /* NS_ERROR: smoothness outside NS_ORDER .. NS_MAX_SMOOTHNESS */
void ns_reference_jet(const ns_reference *r, double t, double out[NS_ORDER + 1]);
/* NULL on failure, the reason (shaping.py's GainError text) in error */
ns_shaped *ns_shape(const ns_reference *ref, const ns_zero_dynamics *zd, const double *p, char *error, size_t size);
void ns_shaped_jet(const ns_shaped *s, const ns_reference *ref, double t, double out[NS_ORDER + 1]);
/* 1: ref is a centre's step that ns_forward_jet shapes (f started from rest); 0: it is not (f->on = 0) */
int ns_forward_start(ns_forward *f, const ns_reference *ref, const ns_zero_dynamics *zd, const double *p);
void ns_forward_jet(ns_forward *f, const ns_reference *ref, const ns_zero_dynamics *zd, const double *p, double t,
                    double out[NS_ORDER + 1]);  /* advances the memo; allocates nothing */
double ns_shaped_tilt(const ns_shaped *s);
int ns_shaped_points(const ns_shaped *s);
int ns_shaped_modes(const ns_shaped *s);
void ns_shaped_free(ns_shaped *s);

/* math the generated code calls */
double ns_gauss_legendre(double (*rate)(const double *p, double q), const double *p, double from, double to,
                         int panels);

#endif
