/*
 * A minimal FMI 2.0 co-simulation master in C: a feedback loop of two FMUs.
 *
 * It proves that the project's FMUs run in a host that is not Python (tests/test_hosts.py
 * builds it with the system C compiler). It dlopens each FMU's binary the way C/C++ tools
 * do (RTLD_NOW | RTLD_LOCAL), instantiates both, sets the plant's start values, and steps
 * with Gauss-Seidel order (controller, plant): the controller samples the plant's outputs
 * at t_k, the plant integrates the controller's outputs over [t_k, t_k + h].
 *
 * usage: cosim_host CTRL_DIR CTRL_ID CTRL_GUID PLANT_DIR PLANT_ID PLANT_GUID H N
 *                   PLANT_OUT CTRL_IN CTRL_OUT PLANT_IN [VR=VALUE ...]
 *   *_DIR    folder the FMU was extracted to; *_ID its model identifier; *_GUID its guid
 *   H, N     communication step [s] and number of steps, from t = 0
 *   PLANT_OUT, CTRL_IN    comma-separated value references, pairwise connected
 *   CTRL_OUT, PLANT_IN    comma-separated value references, pairwise connected
 *   VR=VALUE              Real start values of the plant
 * Prints CSV to stdout: t, the plant's outputs, the controller's outputs (held over the step
 * that ended at t), one row for t = 0 and one per step, with 17 significant digits.
 * With COSIM_HOST_TIMING set in the environment it prints no rows but the loop's wall-clock
 * time per step [s] (benchmarks/native_fmu_cost.py).
 * Exit status: 0 ok, 1 an FMI call failed, 2 usage or loading error (dlerror() on stderr).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

#define MAX_VRS 64

typedef struct {
    const char *name;
    void *library;
    fmi2Component component;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s status %d %s] ", instance ? instance : "?", (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void *symbol(Fmu *fmu, const char *name) {
    void *f = dlsym(fmu->library, name);
    if (!f) {
        fprintf(stderr, "cosim_host: %s: missing %s: %s\n", fmu->name, name, dlerror());
        exit(2);
    }
    return f;
}

static void load(Fmu *fmu, const char *dir, const char *id, const char *guid, const char *name,
                 const fmi2CallbackFunctions *callbacks) {
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    fmu->name = name;
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu->library) {
        fprintf(stderr, "cosim_host: cannot load %s: %s\n", path, dlerror());
        exit(2);
    }
    fmu->instantiate = symbol(fmu, "fmi2Instantiate");
    fmu->free_instance = symbol(fmu, "fmi2FreeInstance");
    fmu->setup_experiment = symbol(fmu, "fmi2SetupExperiment");
    fmu->enter_initialization_mode = symbol(fmu, "fmi2EnterInitializationMode");
    fmu->exit_initialization_mode = symbol(fmu, "fmi2ExitInitializationMode");
    fmu->terminate = symbol(fmu, "fmi2Terminate");
    fmu->set_real = symbol(fmu, "fmi2SetReal");
    fmu->get_real = symbol(fmu, "fmi2GetReal");
    fmu->do_step = symbol(fmu, "fmi2DoStep");
    fmu->component = fmu->instantiate(name, fmi2CoSimulation, guid, resources, callbacks, fmi2False, fmi2True);
    if (!fmu->component) {
        fprintf(stderr, "cosim_host: %s: fmi2Instantiate failed\n", name);
        exit(1);
    }
}

static void check(fmi2Status status, const Fmu *fmu, const char *call, double t) {
    if (status > fmi2Warning) {
        fprintf(stderr, "cosim_host: %s: %s returned status %d at t = %.17g\n", fmu->name, call, (int)status, t);
        exit(1);
    }
}

/* Parse "1,2,3" into vrs; return the count. */
static size_t parse_vrs(const char *text, fmi2ValueReference *vrs) {
    size_t n = 0;
    char *end;
    while (*text && n < MAX_VRS) {
        vrs[n++] = (fmi2ValueReference)strtoul(text, &end, 10);
        text = *end == ',' ? end + 1 : end;
    }
    return n;
}

static void print_row(double t, const double *y, size_t ny, const double *u, size_t nu) {
    size_t i;
    printf("%.17g", t);
    for (i = 0; i < ny; i++) printf(",%.17g", y[i]);
    for (i = 0; i < nu; i++) printf(",%.17g", u[i]);
    putchar('\n');
}

int main(int argc, char **argv) {
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    Fmu controller, plant;
    fmi2ValueReference plant_out[MAX_VRS], ctrl_in[MAX_VRS], ctrl_out[MAX_VRS], plant_in[MAX_VRS];
    double y[MAX_VRS], u[MAX_VRS];
    size_t ny, nu;
    double h;
    long n, k;
    int i, timing = getenv("COSIM_HOST_TIMING") != NULL;
    struct timespec start, end;

    if (argc < 13) {
        fprintf(stderr, "usage: %s CTRL_DIR CTRL_ID CTRL_GUID PLANT_DIR PLANT_ID PLANT_GUID H N "
                        "PLANT_OUT CTRL_IN CTRL_OUT PLANT_IN [VR=VALUE ...]\n", argv[0]);
        return 2;
    }
    h = atof(argv[7]);
    n = atol(argv[8]);
    ny = parse_vrs(argv[9], plant_out);
    nu = parse_vrs(argv[11], ctrl_out);
    if (parse_vrs(argv[10], ctrl_in) != ny || parse_vrs(argv[12], plant_in) != nu) {
        fprintf(stderr, "cosim_host: expected as many inputs as outputs on each side of the loop\n");
        return 2;
    }
    load(&controller, argv[1], argv[2], argv[3], "controller", &callbacks);
    load(&plant, argv[4], argv[5], argv[6], "plant", &callbacks);

    check(controller.setup_experiment(controller.component, fmi2False, 0.0, 0.0, fmi2True, n * h), &controller,
          "fmi2SetupExperiment", 0.0);
    check(plant.setup_experiment(plant.component, fmi2False, 0.0, 0.0, fmi2True, n * h), &plant,
          "fmi2SetupExperiment", 0.0);
    check(controller.enter_initialization_mode(controller.component), &controller, "fmi2EnterInitializationMode", 0.0);
    check(plant.enter_initialization_mode(plant.component), &plant, "fmi2EnterInitializationMode", 0.0);
    for (i = 13; i < argc; i++) {
        char *eq = strchr(argv[i], '=');
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        fmi2Real value;
        if (!eq) {
            fprintf(stderr, "cosim_host: start value: expected VR=VALUE, received %s\n", argv[i]);
            return 2;
        }
        value = atof(eq + 1);
        check(plant.set_real(plant.component, &vr, 1, &value), &plant, "fmi2SetReal", 0.0);
    }
    check(controller.exit_initialization_mode(controller.component), &controller, "fmi2ExitInitializationMode", 0.0);
    check(plant.exit_initialization_mode(plant.component), &plant, "fmi2ExitInitializationMode", 0.0);

    check(plant.get_real(plant.component, plant_out, ny, y), &plant, "fmi2GetReal", 0.0);
    check(controller.get_real(controller.component, ctrl_out, nu, u), &controller, "fmi2GetReal", 0.0);
    if (!timing) print_row(0.0, y, ny, u, nu);
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (k = 0; k < n; k++) {
        double t = k * h;
        check(controller.set_real(controller.component, ctrl_in, ny, y), &controller, "fmi2SetReal", t);
        check(controller.do_step(controller.component, t, h, fmi2True), &controller, "fmi2DoStep", t);
        check(controller.get_real(controller.component, ctrl_out, nu, u), &controller, "fmi2GetReal", t);
        check(plant.set_real(plant.component, plant_in, nu, u), &plant, "fmi2SetReal", t);
        check(plant.do_step(plant.component, t, h, fmi2True), &plant, "fmi2DoStep", t);
        check(plant.get_real(plant.component, plant_out, ny, y), &plant, "fmi2GetReal", t);
        if (!timing) print_row((k + 1) * h, y, ny, u, nu);
    }
    clock_gettime(CLOCK_MONOTONIC, &end);
    if (timing)
        printf("%.9g\n", ((double)(end.tv_sec - start.tv_sec) + 1e-9 * (double)(end.tv_nsec - start.tv_nsec)) / (double)n);
    check(controller.terminate(controller.component), &controller, "fmi2Terminate", n * h);
    check(plant.terminate(plant.component), &plant, "fmi2Terminate", n * h);
    controller.free_instance(controller.component);
    plant.free_instance(plant.component);
    return 0;
}
