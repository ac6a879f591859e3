/* Timing host for the native plant (FMI 2.0), with no Python in the process.
 *
 *   bench_native_host BINARY GUID EQUATIONS I_WHEEL TOLERANCE TORQUES REPS
 *
 * TORQUES is a text file of "T_m T_s" lines, one per 1 ms communication step. The host
 * instantiates the plant with the given equations, I_wheel and tolerance, saves the FMU state
 * after initialization, and REPS times restores it and runs the whole torque sequence (setReal,
 * doStep, getReal of the six outputs per step: what a co-simulation master does). It prints
 *   us_per_step MIN MEDIAN
 * (the wall time per step of the fastest and the median repetition, CLOCK_MONOTONIC), then the
 * outputs phi phi_dot alpha alpha_dot z of the last repetition, one line per point, %.17g.
 * Built by scripts/bench_native.py: cc -O2 bench_native_host.c -ldl.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *instance, fmi2Status status, const char *category, const char *message,
                   ...)
{
    va_list ap;
    (void)env, (void)category;
    va_start(ap, message);
    fprintf(stderr, "[%s %d] ", instance, status);
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void *lib;
static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "no symbol %s\n", name);
        exit(3);
    }
    return f;
}

#define OK(call)                                                                                                    \
    do {                                                                                                            \
        if ((call) != 0) {                                                                                          \
            fprintf(stderr, "%s failed\n", #call);                                                                  \
            exit(4);                                                                                                \
        }                                                                                                           \
    } while (0)

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *, int,
                                 int);
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double);
    fmi2Status (*enter)(fmi2Component);
    fmi2Status (*exit_)(fmi2Component);
    fmi2Status (*setReal)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
    fmi2Status (*getReal)(fmi2Component, const fmi2ValueReference *, size_t, double *);
    fmi2Status (*setString)(fmi2Component, const fmi2ValueReference *, size_t, const char *const *);
    fmi2Status (*doStep)(fmi2Component, double, double, int);
    fmi2Status (*getState)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*setState)(fmi2Component, fmi2FMUstate);
    void (*freeInstance)(fmi2Component);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const fmi2ValueReference vin[2] = {0, 1}, vout[6] = {2, 3, 4, 5, 6, 7}, vr_eq = 29, vr_iw = 21;
    fmi2Component c;
    fmi2FMUstate s0 = NULL;
    double *u, *y, *per_step, iw, tol;
    const char *eq;
    int n = 0, cap = 1024, reps, r, k;
    FILE *f;

    if (argc != 8) {
        fprintf(stderr, "usage: %s BINARY GUID EQUATIONS I_WHEEL TOLERANCE TORQUES REPS\n", argv[0]);
        return 2;
    }
    eq = argv[3];
    iw = strtod(argv[4], NULL);
    tol = strtod(argv[5], NULL);
    reps = atoi(argv[7]);
    f = fopen(argv[6], "r");
    if (f == NULL || reps < 1) {
        fprintf(stderr, "cannot read %s (or REPS < 1)\n", argv[6]);
        return 2;
    }
    u = malloc(2 * cap * sizeof *u);
    while (fscanf(f, "%lf %lf", &u[2 * n], &u[2 * n + 1]) == 2) {
        if (++n == cap) {
            cap *= 2;
            u = realloc(u, 2 * cap * sizeof *u);
        }
    }
    fclose(f);
    y = malloc(6 * (size_t)(n + 1) * sizeof *y);
    per_step = malloc(reps * sizeof *per_step);

    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 3;
    }
    instantiate = sym("fmi2Instantiate");
    setup = sym("fmi2SetupExperiment");
    enter = sym("fmi2EnterInitializationMode");
    exit_ = sym("fmi2ExitInitializationMode");
    setReal = sym("fmi2SetReal");
    getReal = sym("fmi2GetReal");
    setString = sym("fmi2SetString");
    doStep = sym("fmi2DoStep");
    getState = sym("fmi2GetFMUstate");
    setState = sym("fmi2SetFMUstate");
    freeInstance = sym("fmi2FreeInstance");

    c = instantiate("bench", 1, argv[2], "", &cb, 0, 0);
    if (c == NULL)
        return 4;
    OK(setup(c, 1, tol, 0.0, 0, 0.0));
    OK(enter(c));
    OK(setString(c, &vr_eq, 1, &eq));
    OK(setReal(c, &vr_iw, 1, &iw));
    OK(exit_(c));
    OK(getState(c, &s0));
    for (r = 0; r < reps; r++) {
        struct timespec a, b;
        OK(setState(c, s0));
        OK(getReal(c, vout, 6, y));
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < n; k++) {
            OK(setReal(c, vin, 2, &u[2 * k]));
            OK(doStep(c, k * 1e-3, 1e-3, 1));
            OK(getReal(c, vout, 6, &y[6 * (k + 1)]));
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        per_step[r] = ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)) / n * 1e6;
    }
    qsort(per_step, reps, sizeof *per_step, cmp);
    printf("us_per_step %.6g %.6g\n", per_step[0], per_step[reps / 2]);
    for (k = 0; k <= n; k++)
        printf("%.17g %.17g %.17g %.17g %.17g\n", y[6 * k], y[6 * k + 1], y[6 * k + 2], y[6 * k + 3], y[6 * k + 4]);
    freeInstance(c);
    dlclose(lib);
    free(u);
    free(y);
    free(per_step);
    return 0;
}
