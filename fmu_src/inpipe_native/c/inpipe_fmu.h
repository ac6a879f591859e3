/* The FMI runtime shared by the FMI 2.0 and FMI 3.0 interfaces of the native plant.
 *
 * Everything that does not depend on the FMI version lives here: the variable
 * store (values by value reference, from the generated table), the calling-
 * sequence state machine, logging through the host's callback, the mapping of
 * variables onto the plant, and FMU states (taken, validated, restored
 * atomically, serialized). fmi2_interface.c and fmi3_interface.c only translate
 * the function signatures. All state lives in the instance: no globals.
 */
#ifndef INPIPE_FMU_H
#define INPIPE_FMU_H

#include <stddef.h>

#include "inpipe_plant.h"
#include "inpipe_plant_vars_gen.h"

/* Status codes, numerically equal to fmi2Status and fmi3Status. */
typedef enum { INPIPE_OK = 0, INPIPE_WARNING = 1, INPIPE_DISCARD = 2, INPIPE_ERROR = 3, INPIPE_FATAL = 4 } inpipe_status;

/* Calling-sequence states (FMI 2.0 Co-Simulation state machine; FMI 3.0 Step Mode = STEP_COMPLETE). */
typedef enum {
    INPIPE_INSTANTIATED = 0,
    INPIPE_INITIALIZATION = 1,
    INPIPE_STEP_COMPLETE = 2,
    INPIPE_STEP_DISCARDED = 3, /* the last doStep returned Discard: only getters, terminate, reset, set state */
    INPIPE_TERMINATED = 4,
    INPIPE_ERROR_STATE = 5  /* an Error was returned: only getters, reset, set state, free */
} inpipe_fmu_state;

/* The host's logger: status as above, category one of the model description's LogCategories. */
typedef void (*inpipe_log_fn)(void *host, const char *instance_name, int status, const char *category,
                              const char *message);

#define INPIPE_STRING_MAX 64 /* longest String value accepted, NUL included */

typedef struct {
    char *instance_name;
    char *token;              /* GUID (FMI 2.0) or instantiationToken (FMI 3.0) */
    inpipe_log_fn log;
    void *host;
    int logging_on;           /* debug logging (categories logStatusWarning and logAll) */
    int category_on[5];       /* per category of INPIPE_CATEGORIES */
    inpipe_fmu_state state;
    /* the variable store, by value reference */
    double real[INPIPE_N_VARS];
    int integer[INPIPE_N_VARS];
    char string[INPIPE_N_VARS][INPIPE_STRING_MAX];
    /* experiment */
    double start_time;
    double rtol;
    /* the plant, valid from exitInitializationMode on */
    inpipe_plant plant;
} inpipe_fmu;

extern const char *const INPIPE_CATEGORIES[5];

/* A new instance with the start values, or NULL (out of memory, or a NULL name / token). */
inpipe_fmu *inpipe_fmu_new(const char *instance_name, const char *token, const char *expected_token,
                           inpipe_log_fn log, void *host, int logging_on);
void inpipe_fmu_free(inpipe_fmu *f);

/* printf-style message to the host's logger; Error, Discard and Fatal always reach it, Warning and
 * OK only with debug logging on and their category enabled. */
void inpipe_fmu_log(inpipe_fmu *f, inpipe_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Check that `fn` may be called in the current state (mask of allowed states); log an Error
 * naming the function and the state otherwise. Returns 1 if allowed. */
#define INPIPE_IN(s) (1u << (s))
int inpipe_fmu_allowed(inpipe_fmu *f, const char *fn, unsigned allowed);

inpipe_status inpipe_fmu_set_debug_logging(inpipe_fmu *f, int on, size_t n, const char *const categories[]);
inpipe_status inpipe_fmu_setup(inpipe_fmu *f, int tolerance_defined, double tolerance, double start_time);
inpipe_status inpipe_fmu_enter_initialization(inpipe_fmu *f);
inpipe_status inpipe_fmu_exit_initialization(inpipe_fmu *f);
inpipe_status inpipe_fmu_do_step(inpipe_fmu *f, double t, double h);
inpipe_status inpipe_fmu_terminate(inpipe_fmu *f);
inpipe_status inpipe_fmu_reset(inpipe_fmu *f);

/* Getters and setters by kind; `fn` names the FMI function in messages. */
inpipe_status inpipe_fmu_get_real(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, double *v);
inpipe_status inpipe_fmu_set_real(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const double *v);
inpipe_status inpipe_fmu_get_integer(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, int *v);
inpipe_status inpipe_fmu_set_integer(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const int *v);
inpipe_status inpipe_fmu_get_string(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const char **v);
inpipe_status inpipe_fmu_set_string(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n,
                                    const char *const *v);
/* Error for a variable type the plant has none of (Boolean, Float32, Binary, ...). */
inpipe_status inpipe_fmu_no_such_type(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n);

/* FMU states: an opaque heap buffer in the serialized format (see inpipe_fmu.c), so that a state
 * got, a state serialized and a state deserialized are one thing, validated the same way. */
inpipe_status inpipe_fmu_get_state(inpipe_fmu *f, void **state);
inpipe_status inpipe_fmu_set_state(inpipe_fmu *f, const void *state);
inpipe_status inpipe_fmu_free_state(inpipe_fmu *f, void **state);
inpipe_status inpipe_fmu_state_size(inpipe_fmu *f, const void *state, size_t *size);
inpipe_status inpipe_fmu_serialize(inpipe_fmu *f, const void *state, unsigned char *bytes, size_t size);
inpipe_status inpipe_fmu_deserialize(inpipe_fmu *f, const unsigned char *bytes, size_t size, void **state);

/* Log an Error for a function this FMU does not provide. */
inpipe_status inpipe_fmu_unsupported(inpipe_fmu *f, const char *fn);

#endif
