/* A minimal FMI 2.0 Co-Simulation host with no Python in it, to check how a tool that is not
 * Python loads a pythonfmu FMU (docs/using-the-fmus.md, "A tool without Python").
 *
 *   gcc -o /tmp/native_fmu_host scripts/native_fmu_host.c -ldl
 *   unzip -q build/InPipePlant.fmu -d /tmp/plant
 *   GUID=$(grep -o 'guid="[^"]*"' /tmp/plant/modelDescription.xml | cut -d'"' -f2)
 *   LD_PRELOAD=/path/to/libpython3.11.so.1.0 \
 *     /tmp/native_fmu_host /tmp/plant/binaries/linux64/InPipePlant.so "$GUID" file:///tmp/plant/resources
 *
 * It dlopens the binary with RTLD_NOW (every symbol resolved at load, as most tools do),
 * instantiates, initializes with the start values, takes 10 steps of 1 ms with zero inputs,
 * terminates and frees. Exit code: 0 if all of that succeeded.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *instance, int status, const char *category, const char *message, ...)
{
    va_list ap;
    (void)env;
    (void)category;
    va_start(ap, message);
    printf("[%s, status %d] ", instance, status);
    vprintf(message, ap);
    printf("\n");
    va_end(ap);
}

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        printf("no symbol %s\n", name);
        exit(3);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        printf("usage: %s BINARY.so GUID RESOURCE_URI\n", argv[0]);
        return 4;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 1;
    }
    printf("dlopen: ok\n");
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *,
                                 int, int) = symbol(lib, "fmi2Instantiate");
    int (*setup)(fmi2Component, int, double, double, int, double) = symbol(lib, "fmi2SetupExperiment");
    int (*enter)(fmi2Component) = symbol(lib, "fmi2EnterInitializationMode");
    int (*leave)(fmi2Component) = symbol(lib, "fmi2ExitInitializationMode");
    int (*step)(fmi2Component, double, double, int) = symbol(lib, "fmi2DoStep");
    int (*terminate)(fmi2Component) = symbol(lib, "fmi2Terminate");
    void (*free_instance)(fmi2Component) = symbol(lib, "fmi2FreeInstance");
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    fmi2Component c = instantiate("fmu", 1 /* fmi2CoSimulation */, argv[2], argv[3], &callbacks, 0, 1);
    if (!c) {
        printf("fmi2Instantiate failed\n");
        return 2;
    }
    int status = setup(c, 0, 0.0, 0.0, 0, 0.0) | enter(c) | leave(c);
    printf("initialization: status %d\n", status);
    for (int k = 0; k < 10 && status == 0; k++)
        status = step(c, k * 1e-3, 1e-3, 1);
    printf("10 steps: status %d\n", status);
    printf("fmi2Terminate: status %d\n", terminate(c));
    free_instance(c);
    printf("fmi2FreeInstance: done\n");
    return status;
}
