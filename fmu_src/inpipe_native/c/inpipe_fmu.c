/* The FMI runtime shared by both interfaces (see inpipe_fmu.h). */
#include "inpipe_fmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI_2 1.57079632679489661923

const char *const INPIPE_CATEGORIES[5] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                          "logStatusFatal", "logAll"};

static const char *const STATE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode (step complete)",
                                          "Step Failed (after a discarded step)", "Terminated", "Error"};

/* ------------------------------------------------------------------ logging */

void inpipe_fmu_log(inpipe_fmu *f, inpipe_status status, const char *fmt, ...)
{
    char msg[1024];
    int cat;
    va_list ap;
    if (f == NULL || f->log == NULL)
        return;
    switch (status) {
    case INPIPE_WARNING: cat = 0; break;
    case INPIPE_DISCARD: cat = 1; break;
    case INPIPE_ERROR: cat = 2; break;
    case INPIPE_FATAL: cat = 3; break;
    default: cat = 4; break;
    }
    if (status == INPIPE_OK || status == INPIPE_WARNING)
        if (!f->logging_on || !f->category_on[cat])
            return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    f->log(f->host, f->instance_name, (int)status, INPIPE_CATEGORIES[cat], msg);
}

int inpipe_fmu_allowed(inpipe_fmu *f, const char *fn, unsigned allowed)
{
    if (allowed & INPIPE_IN(f->state))
        return 1;
    inpipe_fmu_log(f, INPIPE_ERROR, "%s may not be called in state %s", fn, STATE_NAMES[f->state]);
    return 0;
}

inpipe_status inpipe_fmu_unsupported(inpipe_fmu *f, const char *fn)
{
    inpipe_fmu_log(f, INPIPE_ERROR, "%s is not supported by this FMU (Co-Simulation only, no events, "
                                    "no directional derivatives)", fn);
    return INPIPE_ERROR;
}

inpipe_status inpipe_fmu_set_debug_logging(inpipe_fmu *f, int on, size_t n, const char *const categories[])
{
    size_t i;
    int c, hit;
    if (n > 0 && categories == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "SetDebugLogging: %zu categories but no array", n);
        return INPIPE_ERROR;
    }
    for (i = 0; i < n; i++) {
        hit = 0;
        for (c = 0; c < 5 && categories[i]; c++)
            hit |= strcmp(categories[i], INPIPE_CATEGORIES[c]) == 0;
        if (!hit) {
            inpipe_fmu_log(f, INPIPE_ERROR, "SetDebugLogging: unknown log category '%.64s'; expected one of "
                                            "logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, "
                                            "logAll", categories[i] ? categories[i] : "(null)");
            return INPIPE_ERROR;
        }
    }
    f->logging_on = on != 0;
    for (c = 0; c < 5; c++) {
        int sel = n == 0;
        for (i = 0; i < n; i++)
            sel |= strcmp(categories[i], INPIPE_CATEGORIES[c]) == 0;
        f->category_on[c] = sel;
    }
    return INPIPE_OK;
}

/* ------------------------------------------------------------------ lifecycle */

static void start_values(inpipe_fmu *f)
{
    int vr;
    for (vr = 0; vr < INPIPE_N_VARS; vr++) {
        const inpipe_var_info *v = &INPIPE_VARS[vr];
        f->real[vr] = v->start_real;
        f->integer[vr] = v->start_integer;
        f->string[vr][0] = '\0';
        if (v->start_string)
            snprintf(f->string[vr], INPIPE_STRING_MAX, "%s", v->start_string);
    }
    f->start_time = INPIPE_DEFAULT_START_TIME;
    f->rtol = INPIPE_DEFAULT_TOLERANCE;
    f->state = INPIPE_INSTANTIATED;
    memset(&f->plant, 0, sizeof f->plant);
}

static char *dup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

inpipe_fmu *inpipe_fmu_new(const char *instance_name, const char *token, const char *expected_token,
                           inpipe_log_fn log, void *host, int logging_on)
{
    inpipe_fmu *f;
    int c;
    if (instance_name == NULL || token == NULL) {
        if (log)
            log(host, instance_name ? instance_name : "?", INPIPE_ERROR, "logStatusError",
                "Instantiate: the instance name and the GUID / instantiation token must not be NULL");
        return NULL;
    }
    if (strcmp(token, expected_token) != 0) {
        if (log) {
            char msg[256];
            snprintf(msg, sizeof msg, "Instantiate: token '%.64s' is not this FMU's ('%s'): the binary and "
                                      "modelDescription.xml do not belong together", token, expected_token);
            log(host, instance_name, INPIPE_ERROR, "logStatusError", msg);
        }
        return NULL;
    }
    f = calloc(1, sizeof *f);
    if (f == NULL)
        return NULL;
    f->instance_name = dup(instance_name);
    f->token = dup(token);
    if (f->instance_name == NULL || f->token == NULL) {
        inpipe_fmu_free(f);
        return NULL;
    }
    f->log = log;
    f->host = host;
    f->logging_on = logging_on != 0;
    for (c = 0; c < 5; c++)
        f->category_on[c] = 1;
    start_values(f);
    return f;
}

void inpipe_fmu_free(inpipe_fmu *f)
{
    if (f == NULL)
        return;
    free(f->instance_name);
    free(f->token);
    free(f);
}

inpipe_status inpipe_fmu_setup(inpipe_fmu *f, int tolerance_defined, double tolerance, double start_time)
{
    char a[40];
    if (!isfinite(start_time)) {
        inpipe_format_double(a, sizeof a, start_time);
        inpipe_fmu_log(f, INPIPE_ERROR, "start time = %s s: expected a finite number", a);
        return INPIPE_ERROR;
    }
    if (tolerance_defined) {
        if (!(isfinite(tolerance) && tolerance > 0.0 && tolerance < 1.0)) {
            inpipe_format_double(a, sizeof a, tolerance);
            inpipe_fmu_log(f, INPIPE_ERROR, "tolerance = %s: expected 0 < tolerance < 1", a);
            return INPIPE_ERROR;
        }
        f->rtol = tolerance;
    }
    f->start_time = start_time;
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_enter_initialization(inpipe_fmu *f)
{
    f->state = INPIPE_INITIALIZATION;
    return INPIPE_OK;
}

static void config_from_store(const inpipe_fmu *f, inpipe_plant_config *cfg)
{
    const double *r = f->real;
    cfg->p.m_wheel = r[VR_m_wheel];
    cfg->p.M_hull = r[VR_M_hull];
    cfg->p.M_motor = r[VR_M_motor];
    cfg->p.r_wheel = r[VR_r_wheel];
    cfg->p.b_leg = r[VR_b_leg];
    cfg->p.F_N = r[VR_F_N];
    cfg->p.mu = r[VR_mu];
    cfg->p.I_B = r[VR_I_B];
    cfg->p.I_wz = r[VR_I_wz];
    cfg->p.I_wx = r[VR_I_wx];
    cfg->p.g = r[VR_g];
    cfg->p.n_wheels = f->integer[VR_n_wheels];
    cfg->p.I_wheel = r[VR_I_wheel];
    cfg->x0[0] = r[VR_phi_0];
    cfg->x0[1] = r[VR_phi_dot_0];
    cfg->x0[2] = r[VR_alpha_0];
    cfg->x0[3] = r[VR_alpha_dot_0];
    cfg->z0 = r[VR_z_0];
    cfg->alpha_op = r[VR_alpha_op];
    cfg->alpha_max = r[VR_alpha_max];
    cfg->rtol = f->rtol;
    cfg->t0 = f->start_time;
    cfg->equations = f->string[VR_equations];
    cfg->integrator = f->string[VR_integrator];
}

/* Outputs from the plant (after initialization). */
static void publish(inpipe_fmu *f)
{
    const inpipe_plant *p = &f->plant;
    f->real[VR_phi] = p->y[0];
    f->real[VR_phi_dot] = p->y[1];
    f->real[VR_alpha] = p->y[2];
    f->real[VR_alpha_dot] = p->y[3];
    f->real[VR_z] = p->y[4];
    f->real[VR_z_dot] = p->z_dot;
    f->real[VR_E_mech] = p->E_mech;
}

/* Outputs from the start values (during initialization): the initial state, z_dot by Eq. 3 and
 * E_mech by Eq. 7, 9 from the parameters as they are now. */
static void outputs_from_start_values(inpipe_fmu *f)
{
    inpipe_plant_config cfg;
    inpipe_coef c;
    double y[INPIPE_N_STATES];
    int i;
    config_from_store(f, &cfg);
    inpipe_coef_from_table1(&cfg.p, cfg.alpha_op, &c);
    for (i = 0; i < 4; i++)
        y[i] = cfg.x0[i];
    y[4] = cfg.z0;
    f->real[VR_phi] = y[0];
    f->real[VR_phi_dot] = y[1];
    f->real[VR_alpha] = y[2];
    f->real[VR_alpha_dot] = y[3];
    f->real[VR_z] = y[4];
    f->real[VR_z_dot] = fabs(y[2]) < PI_2 ? c.R * tan(y[2]) * y[1] : 0.0;
    f->real[VR_E_mech] = inpipe_mechanical_energy(&c, y);
}

inpipe_status inpipe_fmu_exit_initialization(inpipe_fmu *f)
{
    inpipe_plant_config cfg;
    char msg[512];
    config_from_store(f, &cfg);
    if (inpipe_plant_init(&f->plant, &cfg, msg, sizeof msg)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "invalid parameter: %s", msg);
        f->state = INPIPE_ERROR_STATE;
        return INPIPE_ERROR;
    }
    publish(f);
    f->state = INPIPE_STEP_COMPLETE;
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_do_step(inpipe_fmu *f, double t, double h)
{
    char msg[768];
    switch (inpipe_plant_step(&f->plant, t, h, f->real[VR_T_m], f->real[VR_T_s], msg, sizeof msg)) {
    case INPIPE_PLANT_OK:
        publish(f);
        return INPIPE_OK;
    case INPIPE_PLANT_BAD_CALL:
        inpipe_fmu_log(f, INPIPE_ERROR, "illegal call: %s", msg);
        return INPIPE_ERROR;
    case INPIPE_PLANT_BAD_INPUT:
        inpipe_fmu_log(f, INPIPE_DISCARD, "bad input: %s", msg);
        break;
    default:
        inpipe_fmu_log(f, INPIPE_DISCARD, "step [%.9g, %.9g] s failed: %s", t, t + h, msg);
        break;
    }
    f->state = INPIPE_STEP_DISCARDED;
    return INPIPE_DISCARD;
}

inpipe_status inpipe_fmu_terminate(inpipe_fmu *f)
{
    f->state = INPIPE_TERMINATED;
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_reset(inpipe_fmu *f)
{
    start_values(f);
    return INPIPE_OK;
}

/* ------------------------------------------------------------------ variables */

static const char *KIND_NAMES[] = {"Real", "Integer", "Boolean", "String"};

/* Check the value references of a get or set of `kind`; for a set, also that each may be set now. */
static int check_refs(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const void *values,
                      inpipe_var_kind kind, int setting)
{
    size_t i;
    if (n > 0 && (vr == NULL || values == NULL)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: %zu values but a NULL array", fn, n);
        return 0;
    }
    for (i = 0; i < n; i++) {
        const inpipe_var_info *v;
        if (vr[i] >= INPIPE_N_VARS) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: value reference %u is not a variable of this FMU (0 to %d)", fn,
                           vr[i], INPIPE_N_VARS - 1);
            return 0;
        }
        v = &INPIPE_VARS[vr[i]];
        if (v->kind != kind) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: value reference %u is %s, a %s, not a %s", fn, vr[i], v->name,
                           KIND_NAMES[v->kind], KIND_NAMES[kind]);
            return 0;
        }
        if (!setting)
            continue;
        if (v->causality == INPIPE_OUTPUT) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: %s is an output: it cannot be set", fn, v->name);
            return 0;
        }
        if (v->causality == INPIPE_PARAMETER && f->state != INPIPE_INSTANTIATED && f->state != INPIPE_INITIALIZATION) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: %s is a fixed parameter: it can be set only before "
                                            "ExitInitializationMode (the state is %s)", fn, v->name,
                           STATE_NAMES[f->state]);
            return 0;
        }
    }
    return 1;
}

static const unsigned GETTABLE = INPIPE_IN(INPIPE_INITIALIZATION) | INPIPE_IN(INPIPE_STEP_COMPLETE) |
                                 INPIPE_IN(INPIPE_STEP_DISCARDED) | INPIPE_IN(INPIPE_TERMINATED) |
                                 INPIPE_IN(INPIPE_ERROR_STATE);
static const unsigned SETTABLE = INPIPE_IN(INPIPE_INSTANTIATED) | INPIPE_IN(INPIPE_INITIALIZATION) |
                                 INPIPE_IN(INPIPE_STEP_COMPLETE);

inpipe_status inpipe_fmu_get_real(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, double *v)
{
    size_t i;
    if (!inpipe_fmu_allowed(f, fn, GETTABLE) || !check_refs(f, fn, vr, n, v, INPIPE_REAL, 0))
        return INPIPE_ERROR;
    if (f->state == INPIPE_INITIALIZATION)
        outputs_from_start_values(f);
    for (i = 0; i < n; i++)
        v[i] = f->real[vr[i]];
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_set_real(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const double *v)
{
    size_t i;
    if (!inpipe_fmu_allowed(f, fn, SETTABLE) || !check_refs(f, fn, vr, n, v, INPIPE_REAL, 1))
        return INPIPE_ERROR;
    for (i = 0; i < n; i++)
        f->real[vr[i]] = v[i];
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_get_integer(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, int *v)
{
    size_t i;
    if (!inpipe_fmu_allowed(f, fn, GETTABLE) || !check_refs(f, fn, vr, n, v, INPIPE_INTEGER, 0))
        return INPIPE_ERROR;
    for (i = 0; i < n; i++)
        v[i] = f->integer[vr[i]];
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_set_integer(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const int *v)
{
    size_t i;
    if (!inpipe_fmu_allowed(f, fn, SETTABLE) || !check_refs(f, fn, vr, n, v, INPIPE_INTEGER, 1))
        return INPIPE_ERROR;
    for (i = 0; i < n; i++)
        f->integer[vr[i]] = v[i];
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_get_string(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n, const char **v)
{
    size_t i;
    if (!inpipe_fmu_allowed(f, fn, GETTABLE) || !check_refs(f, fn, vr, n, v, INPIPE_STRING, 0))
        return INPIPE_ERROR;
    for (i = 0; i < n; i++)
        v[i] = f->string[vr[i]];
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_set_string(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n,
                                    const char *const *v)
{
    size_t i;
    if (!inpipe_fmu_allowed(f, fn, SETTABLE) || !check_refs(f, fn, vr, n, v, INPIPE_STRING, 1))
        return INPIPE_ERROR;
    for (i = 0; i < n; i++) {
        if (v[i] == NULL) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: %s = NULL: expected a string", fn, INPIPE_VARS[vr[i]].name);
            return INPIPE_ERROR;
        }
        if (strlen(v[i]) >= INPIPE_STRING_MAX) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: %s: a string of %zu characters, expected at most %d", fn,
                           INPIPE_VARS[vr[i]].name, strlen(v[i]), INPIPE_STRING_MAX - 1);
            return INPIPE_ERROR;
        }
    }
    for (i = 0; i < n; i++)
        snprintf(f->string[vr[i]], INPIPE_STRING_MAX, "%s", v[i]);
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_no_such_type(inpipe_fmu *f, const char *fn, const unsigned *vr, size_t n)
{
    if (n == 0)
        return INPIPE_OK;
    if (vr != NULL && vr[0] < INPIPE_N_VARS)
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: value reference %u is %s, a %s: this FMU has no variable of this type",
                       fn, vr[0], INPIPE_VARS[vr[0]].name, KIND_NAMES[INPIPE_VARS[vr[0]].kind]);
    else
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: this FMU has no variable of this type", fn);
    return INPIPE_ERROR;
}

/* ------------------------------------------------------------------ FMU states
 *
 * Serialized format, version 1 (host byte order; refused on a host of the other order):
 *   magic "INPIPEST", uint32 version, uint32 byte-order mark 0x01020304, uint32 total size,
 *   uint32 reserved, uint64 FNV-1a checksum of everything after the header, then the payload:
 *   the token, the calling-sequence state, the experiment, every variable value, and the plant's
 *   time, state, held torques and integrator memory.
 * A state carries every variable, parameters included: restoring it restores all of them, so a
 * state taken from an instance with other parameters is applied whole, never half.
 */

#define STATE_MAGIC "INPIPEST"
#define STATE_VERSION 1u
#define STATE_BOM 0x01020304u

typedef struct {
    char magic[8];
    uint32_t version, bom, size, reserved;
    uint64_t checksum;
} state_header;

typedef struct {
    char token[64];
    int32_t fmu_state;
    int32_t mode;
    int64_t mode_age;
    double start_time, rtol;
    double real[INPIPE_N_VARS];
    int32_t integer[INPIPE_N_VARS];
    char string[INPIPE_N_VARS][INPIPE_STRING_MAX];
    double t, y[INPIPE_N_STATES], T_m, T_s, h;
} state_payload;

typedef struct {
    state_header head;
    state_payload body;
} state_blob;

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

static int initialized(int fmu_state)
{
    return fmu_state == INPIPE_STEP_COMPLETE || fmu_state == INPIPE_STEP_DISCARDED || fmu_state == INPIPE_TERMINATED;
}

static void capture(const inpipe_fmu *f, state_blob *s)
{
    int vr;
    memset(s, 0, sizeof *s);
    memcpy(s->head.magic, STATE_MAGIC, 8);
    s->head.version = STATE_VERSION;
    s->head.bom = STATE_BOM;
    s->head.size = (uint32_t)sizeof *s;
    snprintf(s->body.token, sizeof s->body.token, "%s", f->token);
    s->body.fmu_state = (int32_t)f->state;
    s->body.start_time = f->start_time;
    s->body.rtol = f->rtol;
    for (vr = 0; vr < INPIPE_N_VARS; vr++) {
        s->body.real[vr] = f->real[vr];
        s->body.integer[vr] = f->integer[vr];
        memcpy(s->body.string[vr], f->string[vr], INPIPE_STRING_MAX);
    }
    if (initialized(f->state) || f->state == INPIPE_ERROR_STATE) {
        s->body.t = f->plant.t;
        memcpy(s->body.y, f->plant.y, sizeof s->body.y);
        s->body.T_m = f->plant.T_m;
        s->body.T_s = f->plant.T_s;
        s->body.h = f->plant.integ.h;
        s->body.mode = f->plant.integ.mode;
        s->body.mode_age = f->plant.integ.mode_age;
    }
    s->head.checksum = fnv1a((const unsigned char *)&s->body, sizeof s->body);
}

/* Check `s` completely; on success fill `plant` (if the state is past initialization). */
static int validate(inpipe_fmu *f, const char *fn, const state_blob *s, inpipe_plant *plant)
{
    const state_payload *b = &s->body;
    inpipe_fmu tmp;
    inpipe_plant_config cfg;
    char msg[512];
    int vr, i;
    if (memcmp(s->head.magic, STATE_MAGIC, 8) != 0) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: not a state of this FMU (no 'INPIPEST' header)", fn);
        return 0;
    }
    if (s->head.bom != STATE_BOM) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state was written on a host of another byte order", fn);
        return 0;
    }
    if (s->head.version != STATE_VERSION || s->head.size != sizeof *s) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: state format version %u of %u bytes; this FMU reads version %u of "
                                        "%zu bytes", fn, s->head.version, s->head.size, STATE_VERSION, sizeof *s);
        return 0;
    }
    if (fnv1a((const unsigned char *)b, sizeof *b) != s->head.checksum) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state is corrupt (checksum mismatch)", fn);
        return 0;
    }
    if (memchr(b->token, '\0', sizeof b->token) == NULL || strcmp(b->token, f->token) != 0) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state belongs to another FMU (token '%.64s', this FMU's is '%s')",
                       fn, memchr(b->token, '\0', sizeof b->token) ? b->token : "?", f->token);
        return 0;
    }
    if (b->fmu_state < INPIPE_INSTANTIATED || b->fmu_state > INPIPE_ERROR_STATE) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: calling-sequence state %d out of range", fn, (int)b->fmu_state);
        return 0;
    }
    for (vr = 0; vr < INPIPE_N_VARS; vr++) {
        if (memchr(b->string[vr], '\0', INPIPE_STRING_MAX) == NULL) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's value of %s is not a terminated string", fn,
                           INPIPE_VARS[vr].name);
            return 0;
        }
    }
    if (!isfinite(b->start_time) || !(isfinite(b->rtol) && b->rtol > 0.0 && b->rtol < 1.0)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's start time %g s or tolerance %g is invalid", fn,
                       b->start_time, b->rtol);
        return 0;
    }
    if (!initialized(b->fmu_state))
        return 1;
    /* The plant: its parameters must pass the checks of initialization, its state must be finite. */
    tmp = *f;
    memcpy(tmp.real, b->real, sizeof tmp.real);
    for (vr = 0; vr < INPIPE_N_VARS; vr++) {
        tmp.integer[vr] = b->integer[vr];
        memcpy(tmp.string[vr], b->string[vr], INPIPE_STRING_MAX);
    }
    tmp.start_time = b->start_time;
    tmp.rtol = b->rtol;
    config_from_store(&tmp, &cfg);
    if (inpipe_plant_init(plant, &cfg, msg, sizeof msg)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state holds an invalid parameter: %s", fn, msg);
        return 0;
    }
    for (i = 0; i < INPIPE_N_STATES; i++) {
        if (!isfinite(b->y[i])) {
            inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's y[%d] = %g: expected a finite number", fn, i, b->y[i]);
            return 0;
        }
    }
    /* the plant's time is the host's t + h, and doStep accepts a t within 1e-12 of the plant's */
    if (!(isfinite(b->t) && b->t >= b->start_time - 1e-12 * fmax(1.0, fabs(b->start_time)) && isfinite(b->T_m) &&
          isfinite(b->T_s))) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's time %g s (start %g s) or torques (%g, %g) N.m are not "
                                        "finite and in order", fn, b->t, b->start_time, b->T_m, b->T_s);
        return 0;
    }
    if (!(fabs(b->y[2]) < cfg.alpha_max)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's |alpha| = %g rad is not below alpha_max = %g rad", fn,
                       fabs(b->y[2]), cfg.alpha_max);
        return 0;
    }
    if (!(isfinite(b->h) && b->h >= 0.0 && /* any h: the next step uses min(h, its step size) */
          (b->mode == INPIPE_MODE_EXPLICIT || b->mode == INPIPE_MODE_EXPONENTIAL) &&
          (plant->integ.method == INPIPE_METHOD_AUTO || b->mode == (plant->integ.method == INPIPE_METHOD_EXPONENTIAL)) &&
          b->mode_age >= 0 && b->mode_age <= 2000000000)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's integrator memory (h = %g s, mode %d, age %lld) is invalid",
                       fn, b->h, (int)b->mode, (long long)b->mode_age);
        return 0;
    }
    plant->t = b->t;
    memcpy(plant->y, b->y, sizeof plant->y);
    plant->T_m = b->T_m;
    plant->T_s = b->T_s;
    plant->integ.h = b->h;
    plant->integ.mode = b->mode;
    plant->integ.mode_age = (long)b->mode_age;
    if (inpipe_plant_outputs(plant)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "%s: the state's outputs z_dot = %g m/s, E_mech = %g J are not finite", fn,
                       plant->z_dot, plant->E_mech);
        return 0;
    }
    return 1;
}

static void apply(inpipe_fmu *f, const state_blob *s, const inpipe_plant *plant)
{
    const state_payload *b = &s->body;
    int vr;
    for (vr = 0; vr < INPIPE_N_VARS; vr++) {
        f->real[vr] = b->real[vr];
        f->integer[vr] = b->integer[vr];
        memcpy(f->string[vr], b->string[vr], INPIPE_STRING_MAX);
    }
    f->start_time = b->start_time;
    f->rtol = b->rtol;
    f->state = (inpipe_fmu_state)b->fmu_state;
    if (initialized(b->fmu_state)) {
        inpipe_plant_copy(&f->plant, plant);
        publish(f);
    } else {
        memset(&f->plant, 0, sizeof f->plant);
    }
}

inpipe_status inpipe_fmu_get_state(inpipe_fmu *f, void **state)
{
    state_blob *s;
    if (state == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "GetFMUState: NULL pointer for the state");
        return INPIPE_ERROR;
    }
    s = *state ? (state_blob *)*state : malloc(sizeof *s);
    if (s == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "GetFMUState: out of memory");
        return INPIPE_ERROR;
    }
    if (*state && !validate(f, "GetFMUState (overwriting a given state)", s, &(inpipe_plant){0})) {
        /* FMI allows reusing a state given back; only ever overwrite one of ours */
        return INPIPE_ERROR;
    }
    capture(f, s);
    *state = s;
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_set_state(inpipe_fmu *f, const void *state)
{
    inpipe_plant plant;
    if (state == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "SetFMUState: NULL state");
        return INPIPE_ERROR;
    }
    if (!validate(f, "SetFMUState", (const state_blob *)state, &plant))
        return INPIPE_ERROR;
    apply(f, (const state_blob *)state, &plant);
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_free_state(inpipe_fmu *f, void **state)
{
    (void)f;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_state_size(inpipe_fmu *f, const void *state, size_t *size)
{
    if (state == NULL || size == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "SerializedFMUStateSize: NULL state or size");
        return INPIPE_ERROR;
    }
    *size = sizeof(state_blob);
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_serialize(inpipe_fmu *f, const void *state, unsigned char *bytes, size_t size)
{
    if (state == NULL || bytes == NULL || size < sizeof(state_blob)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "SerializeFMUState: need a state and a buffer of %zu bytes (got %zu)",
                       sizeof(state_blob), size);
        return INPIPE_ERROR;
    }
    memcpy(bytes, state, sizeof(state_blob));
    return INPIPE_OK;
}

inpipe_status inpipe_fmu_deserialize(inpipe_fmu *f, const unsigned char *bytes, size_t size, void **state)
{
    state_blob *s;
    inpipe_plant plant;
    if (bytes == NULL || state == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "DeserializeFMUState: NULL bytes or state");
        return INPIPE_ERROR;
    }
    if (size != sizeof(state_blob)) {
        inpipe_fmu_log(f, INPIPE_ERROR, "DeserializeFMUState: %zu bytes, but a state of this FMU has %zu", size,
                       sizeof(state_blob));
        return INPIPE_ERROR;
    }
    s = malloc(sizeof *s);
    if (s == NULL) {
        inpipe_fmu_log(f, INPIPE_ERROR, "DeserializeFMUState: out of memory");
        return INPIPE_ERROR;
    }
    memcpy(s, bytes, sizeof *s);
    if (!validate(f, "DeserializeFMUState", s, &plant)) {
        free(s);
        return INPIPE_ERROR;
    }
    *state = s;
    return INPIPE_OK;
}
