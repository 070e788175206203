/* The generic FMI 2.0 co-simulation layer of the native ambex FMUs; see ambex_fmi2.h. */
#include "ambex_fmi2.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ambex_guid.h" /* AMBEX_GUID, written by the build for each FMU */

/* ------------------------------------------------------------------------------------------ helpers */

void *ambex_calloc(AmbexInstance *inst, size_t n, size_t size)
{
    void *p = inst->allocate ? inst->allocate(n, size) : calloc(n, size);
    if (p)
        memset(p, 0, n * size);
    return p;
}

void ambex_free(AmbexInstance *inst, void *p)
{
    if (!p)
        return;
    if (inst->release)
        inst->release(p);
    else
        free(p);
}

static void log_message(AmbexInstance *inst, fmi2Status status, const char *category, const char *text)
{
    /* The FMI logger takes a printf format: a '%' in the text is doubled. */
    char out[1024];
    size_t i, j = 0;
    if (!inst->logger)
        return;
    for (i = 0; text[i] && j + 2 < sizeof out; ++i) {
        if (text[i] == '%')
            out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
    inst->logger(inst->environment, inst->name, status, category, out);
}

static fmi2Status fail(AmbexInstance *inst, const char *what, const char *fmt, va_list ap)
{
    char text[900];
    char line[1000];
    if (inst->previewing)
        return fmi2Error;
    vsnprintf(text, sizeof text, fmt, ap);
    if (what)
        snprintf(line, sizeof line, "%s: %s: %s", inst->name, what, text);
    else
        snprintf(line, sizeof line, "%s: %s", inst->name, text);
    log_message(inst, fmi2Error, "logStatusError", line);
    return fmi2Error;
}

fmi2Status ambex_fail(AmbexInstance *inst, const char *fmt, ...)
{
    fmi2Status status;
    va_list ap;
    va_start(ap, fmt);
    status = fail(inst, NULL, fmt, ap);
    va_end(ap);
    return status;
}

fmi2Status ambex_fail_in(AmbexInstance *inst, const char *fmt, ...)
{
    fmi2Status status;
    va_list ap;
    va_start(ap, fmt);
    status = fail(inst, inst->what, fmt, ap);
    va_end(ap);
    return status;
}

const char *ambex_repr(AmbexInstance *inst, double x)
{
    char *buf = inst->repr[inst->next_repr];
    char digits[40];
    int precision, exponent, n, i;
    inst->next_repr = (inst->next_repr + 1) % 8;
    if (isnan(x)) {
        strcpy(buf, "nan");
        return buf;
    }
    if (isinf(x)) {
        strcpy(buf, x > 0 ? "inf" : "-inf");
        return buf;
    }
    if (x == 0.0) {
        strcpy(buf, signbit(x) ? "-0.0" : "0.0");
        return buf;
    }
    /* the shortest %e that reads back to x: its digits and decimal exponent */
    for (precision = 1; precision <= 17; ++precision) {
        snprintf(digits, sizeof digits, "%.*e", precision - 1, x);
        if (strtod(digits, NULL) == x)
            break;
    }
    {
        const char *e = strchr(digits, 'e');
        char mantissa[24];
        int m = 0;
        exponent = atoi(e + 1);
        for (i = 0; digits + i < e; ++i)
            if (digits[i] >= '0' && digits[i] <= '9')
                mantissa[m++] = digits[i];
        mantissa[m] = '\0';
        while (m > 1 && mantissa[m - 1] == '0')
            mantissa[--m] = '\0';
        n = 0;
        if (x < 0)
            buf[n++] = '-';
        if (exponent < -4 || exponent >= 16) { /* Python's repr: d.ddde+XX */
            buf[n++] = mantissa[0];
            if (m > 1) {
                buf[n++] = '.';
                for (i = 1; i < m; ++i)
                    buf[n++] = mantissa[i];
            }
            snprintf(buf + n, 32 - (size_t)n, "e%c%02d", exponent < 0 ? '-' : '+', abs(exponent));
        } else if (exponent < 0) { /* 0.000ddd */
            buf[n++] = '0';
            buf[n++] = '.';
            for (i = 0; i < -exponent - 1; ++i)
                buf[n++] = '0';
            for (i = 0; i < m; ++i)
                buf[n++] = mantissa[i];
            buf[n] = '\0';
        } else { /* ddd.ddd, at least one digit after the point */
            for (i = 0; i <= exponent; ++i)
                buf[n++] = i < m ? mantissa[i] : '0';
            buf[n++] = '.';
            if (m > exponent + 1)
                for (i = exponent + 1; i < m; ++i)
                    buf[n++] = mantissa[i];
            else
                buf[n++] = '0';
            buf[n] = '\0';
        }
    }
    return buf;
}

static const char *value_text(AmbexInstance *inst, const AmbexVariable *var, double value)
{
    if (var->type == AMBEX_INTEGER) {
        char *buf = inst->repr[inst->next_repr];
        inst->next_repr = (inst->next_repr + 1) % 8;
        snprintf(buf, 32, "%.0f", value);
        return buf;
    }
    if (var->type == AMBEX_BOOLEAN)
        return value != 0.0 ? "True" : "False";
    return ambex_repr(inst, value);
}

static const char *causality_name(AmbexCausality c)
{
    switch (c) {
    case AMBEX_PARAMETER: return "parameter";
    case AMBEX_CALCULATED_PARAMETER: return "calculatedParameter";
    case AMBEX_INPUT: return "input";
    default: return "output";
    }
}

/* A component handed to us by the importer: NULL or not ours is refused without touching it further. */
static AmbexInstance *checked(fmi2Component c)
{
    AmbexInstance *inst = (AmbexInstance *)c;
    if (!inst || inst->model != &ambex_model)
        return NULL;
    return inst;
}

static void set_start_values(AmbexInstance *inst)
{
    int k;
    for (k = 0; k < ambex_model.n_variables; ++k)
        inst->v[k] = ambex_model.variables[k].start;
    memset(inst->x, 0, sizeof(double) * (size_t)(ambex_model.n_state > 0 ? ambex_model.n_state : 1));
    inst->time = 0.0;
}

static void calculate(AmbexInstance *inst)
{
    if (ambex_model.calculate)
        ambex_model.calculate(inst);
}

/* The model's optional hooks: a NULL one has nothing to do. */
static fmi2Status model_pack(AmbexInstance *inst)
{
    return ambex_model.pack ? ambex_model.pack(inst) : fmi2OK;
}

static fmi2Status model_start(AmbexInstance *inst)
{
    return ambex_model.start ? ambex_model.start(inst) : fmi2OK;
}

/* pack + start with messages suppressed: outputs in line with the values set so far (initialization). */
static void preview(AmbexInstance *inst)
{
    inst->previewing = 1;
    if (model_pack(inst) == fmi2OK)
        model_start(inst);
    inst->previewing = 0;
    calculate(inst);
}

static void free_data(AmbexInstance *inst)
{
    if (inst->free_data)
        inst->free_data(inst);
    inst->free_data = NULL;
    inst->data = NULL;
}

/* ------------------------------------------------------------------------------------------ common */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    AmbexInstance *inst = checked(c);
    (void)nCategories;
    (void)categories;
    if (!inst)
        return fmi2Error;
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    AmbexInstance probe, *inst;
    (void)fmuResourceLocation;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    probe.model = &ambex_model;
    probe.name = (char *)(instanceName ? instanceName : "?");
    if (functions) {
        probe.logger = functions->logger;
        probe.allocate = functions->allocateMemory;
        probe.release = functions->freeMemory;
        probe.environment = functions->componentEnvironment;
    }
    if (!instanceName || !instanceName[0]) {
        ambex_fail(&probe, "fmi2Instantiate: the instance name must not be empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        ambex_fail(&probe, "fmi2Instantiate: %s is a co-simulation FMU (fmuType must be fmi2CoSimulation)",
                   ambex_model.model_name);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, AMBEX_GUID) != 0) {
        ambex_fail(&probe, "fmi2Instantiate: GUID %s does not match this %s binary's %s", fmuGUID ? fmuGUID : "(null)",
                   ambex_model.model_name, AMBEX_GUID);
        return NULL;
    }
    inst = (AmbexInstance *)ambex_calloc(&probe, 1, sizeof *inst);
    if (!inst)
        return NULL;
    *inst = probe;
    inst->name = (char *)ambex_calloc(inst, strlen(instanceName) + 1, 1);
    inst->v = (double *)ambex_calloc(inst, (size_t)ambex_model.n_variables, sizeof(double));
    inst->x = (double *)ambex_calloc(inst, (size_t)(ambex_model.n_state > 0 ? ambex_model.n_state : 1),
                                     sizeof(double));
    if (!inst->name || !inst->v || !inst->x) {
        ambex_free(inst, inst->name);
        ambex_free(inst, inst->v);
        ambex_free(inst, inst->x);
        ambex_free(&probe, inst);
        return NULL;
    }
    strcpy(inst->name, instanceName);
    inst->logging_on = loggingOn ? 1 : 0;
    inst->mode = AMBEX_INSTANTIATED;
    set_start_values(inst);
    calculate(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    AmbexInstance *inst = checked(c);
    AmbexInstance copy;
    if (!inst)
        return;
    free_data(inst);
    copy = *inst;
    ambex_free(&copy, inst->name);
    ambex_free(&copy, inst->v);
    ambex_free(&copy, inst->x);
    inst->model = NULL; /* a second free of the same pointer is then ignored, not a double free */
    ambex_free(&copy, inst);
}

static const char *const mode_names[] = {"instantiated", "initialization mode", "stepping", "terminated"};

static fmi2Status wrong_mode(AmbexInstance *inst, const char *function, const char *allowed)
{
    return ambex_fail(inst, "%s is not allowed in %s (only in %s; the FMI 2.0 order is setupExperiment, "
                      "enterInitializationMode, exitInitializationMode, doStep..., terminate)", function,
                      mode_names[inst->mode], allowed);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    AmbexInstance *inst = checked(c);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!inst)
        return fmi2Error;
    if (inst->mode != AMBEX_INSTANTIATED)
        return wrong_mode(inst, "fmi2SetupExperiment", "instantiated");
    if (!isfinite(startTime))
        return ambex_fail(inst, "fmi2SetupExperiment: start time = %s s is outside its allowed range: a finite number",
                          ambex_repr(inst, startTime));
    inst->time = startTime;
    calculate(inst);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    AmbexInstance *inst = checked(c);
    if (!inst)
        return fmi2Error;
    if (inst->mode != AMBEX_INSTANTIATED)
        return wrong_mode(inst, "fmi2EnterInitializationMode", "instantiated");
    inst->mode = AMBEX_INITIALIZATION_MODE;
    preview(inst);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    AmbexInstance *inst = checked(c);
    fmi2Status status;
    if (!inst)
        return fmi2Error;
    if (inst->mode != AMBEX_INITIALIZATION_MODE)
        return wrong_mode(inst, "fmi2ExitInitializationMode", "initialization mode");
    inst->what = "exitInitializationMode";
    status = model_pack(inst);
    if (status == fmi2OK)
        status = model_start(inst);
    calculate(inst);
    if (status != fmi2OK)
        return status; /* still in initialization mode: better values can be set and exit tried again */
    inst->initialized = 1;
    inst->mode = AMBEX_STEP_MODE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    AmbexInstance *inst = checked(c);
    if (!inst)
        return fmi2Error;
    if (inst->mode != AMBEX_STEP_MODE && inst->mode != AMBEX_INITIALIZATION_MODE)
        return wrong_mode(inst, "fmi2Terminate", "initialization mode or stepping");
    inst->mode = AMBEX_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    AmbexInstance *inst = checked(c);
    if (!inst)
        return fmi2Error;
    free_data(inst);
    inst->mode = AMBEX_INSTANTIATED;
    inst->initialized = 0;
    set_start_values(inst);
    calculate(inst);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ get */

static fmi2Status get_values(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, AmbexType type,
                             const char *function, fmi2Real *reals, fmi2Integer *ints, fmi2Boolean *bools)
{
    AmbexInstance *inst = checked(c);
    size_t k;
    if (!inst)
        return fmi2Error;
    if (nvr > 0 && (!vr || (!reals && !ints && !bools)))
        return ambex_fail(inst, "%s: NULL value reference or value array", function);
    for (k = 0; k < nvr; ++k) {
        const fmi2ValueReference r = vr[k];
        if (r >= (fmi2ValueReference)ambex_model.n_variables || ambex_model.variables[r].type != type)
            return ambex_fail(inst, "%s: no %s variable has valueReference %u", function,
                              type == AMBEX_REAL ? "Real" : type == AMBEX_INTEGER ? "Integer" : "Boolean", r);
        if (reals && !isfinite(inst->v[r])) /* never a non-finite number with fmi2OK */
            return ambex_fail(inst, "%s: %s = %s%s%s is not a finite number; the parameters or inputs it follows from "
                              "admit no value", function, ambex_model.variables[r].name, ambex_repr(inst, inst->v[r]),
                              ambex_model.variables[r].unit[0] ? " " : "", ambex_model.variables[r].unit);
        if (reals)
            reals[k] = inst->v[r];
        else if (ints)
            ints[k] = (fmi2Integer)inst->v[r];
        else
            bools[k] = inst->v[r] != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    /* the hot path of every communication step */
    AmbexInstance *inst = (AmbexInstance *)c;
    size_t k;
    if (inst && inst->model == &ambex_model && vr && value) {
        const AmbexVariable *vars = ambex_model.variables;
        for (k = 0; k < nvr; ++k) {
            const fmi2ValueReference r = vr[k];
            if (r >= (fmi2ValueReference)ambex_model.n_variables || vars[r].type != AMBEX_REAL || !isfinite(inst->v[r]))
                break;
            value[k] = inst->v[r];
        }
        if (k == nvr)
            return fmi2OK;
    }
    return get_values(c, vr, nvr, AMBEX_REAL, "fmi2GetReal", value, NULL, NULL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_values(c, vr, nvr, AMBEX_INTEGER, "fmi2GetInteger", NULL, value, NULL);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_values(c, vr, nvr, AMBEX_BOOLEAN, "fmi2GetBoolean", NULL, NULL, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    AmbexInstance *inst = checked(c);
    (void)vr;
    (void)value;
    if (!inst)
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    return ambex_fail(inst, "fmi2GetString: this FMU has no String variables");
}

/* ------------------------------------------------------------------------------------------ set */

/* Whether `value` is in the range of the parameter or input `var`; else the error, naming both and the range
 * (the checks of every set, also applied to each value of a restored FMU state). `prefix` starts the message. */
static fmi2Status check_value(AmbexInstance *inst, const char *prefix, const AmbexVariable *var, double value)
{
    const char *unit = var->unit;
    const char *space = unit[0] ? " " : "";
    if (var->type == AMBEX_BOOLEAN)
        return fmi2OK;
    if (!isfinite(value))
        return ambex_fail(inst, "%s%s = %s%s%s is outside its allowed range: a finite number", prefix, var->name,
                          value_text(inst, var, value), space, unit);
    if (inst->model->check && inst->model->check(inst, prefix, (int)(var - inst->model->variables), value) != fmi2OK)
        return fmi2Error;
    if (var->bound == AMBEX_AT_LEAST && value < var->min)
        return ambex_fail(inst, "%s%s = %s%s%s is outside its allowed range: >= %s%s%s", prefix, var->name,
                          value_text(inst, var, value), space, unit, value_text(inst, var, var->min), space, unit);
    if (var->bound == AMBEX_POSITIVE && !(value > 0.0))
        return ambex_fail(inst, "%s%s = %s%s%s is outside its allowed range: > 0.0%s%s", prefix, var->name,
                          value_text(inst, var, value), space, unit, space, unit);
    if (var->has_max && value > var->max)
        return ambex_fail(inst, "%s%s = %s%s%s is outside its allowed range: <= %s%s%s", prefix, var->name,
                          value_text(inst, var, value), space, unit, value_text(inst, var, var->max), space, unit);
    return fmi2OK;
}

/* Whether `var` may be set now with `value`; else the error, naming the variable and its range. */
static fmi2Status check_set(AmbexInstance *inst, const char *function, const AmbexVariable *var, double value)
{
    if (var->causality != AMBEX_PARAMETER && var->causality != AMBEX_INPUT)
        return ambex_fail(inst, "%s is %s %s and cannot be set", var->name,
                          var->causality == AMBEX_OUTPUT ? "an" : "a", causality_name(var->causality));
    if (inst->mode == AMBEX_TERMINATED)
        return ambex_fail(inst, "%s is not allowed after fmi2Terminate (%s cannot be set; fmi2Reset first)", function,
                          var->name);
    if (var->variability == AMBEX_FIXED && inst->initialized)
        return ambex_fail(inst, "%s is a fixed parameter and can only be set before initialization ends", var->name);
    return check_value(inst, "", var, value);
}

#define AMBEX_SET_BATCH 64

static fmi2Status set_values(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, AmbexType type,
                             const char *function, const fmi2Real *reals, const fmi2Integer *ints,
                             const fmi2Boolean *bools)
{
    AmbexInstance *inst = checked(c);
    double previous[AMBEX_SET_BATCH];
    size_t k;
    fmi2Status status = fmi2OK;
    if (!inst)
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (!vr || (!reals && !ints && !bools))
        return ambex_fail(inst, "%s: NULL value reference or value array", function);
    if (nvr > AMBEX_SET_BATCH) { /* set in batches, each checked and applied on its own */
        for (k = 0; k < nvr && status == fmi2OK; k += AMBEX_SET_BATCH) {
            const size_t n = nvr - k < AMBEX_SET_BATCH ? nvr - k : AMBEX_SET_BATCH;
            status = set_values(c, vr + k, n, type, function, reals ? reals + k : NULL, ints ? ints + k : NULL,
                                bools ? bools + k : NULL);
        }
        return status;
    }
    /* every value is checked before any is kept */
    for (k = 0; k < nvr; ++k) {
        const fmi2ValueReference r = vr[k];
        const double value = reals ? reals[k] : ints ? (double)ints[k] : (bools[k] ? 1.0 : 0.0);
        if (r >= (fmi2ValueReference)ambex_model.n_variables || ambex_model.variables[r].type != type)
            return ambex_fail(inst, "%s: no %s variable has valueReference %u", function,
                              type == AMBEX_REAL ? "Real" : type == AMBEX_INTEGER ? "Integer" : "Boolean", r);
        status = check_set(inst, function, &ambex_model.variables[r], value);
        if (status != fmi2OK)
            return status;
    }
    for (k = 0; k < nvr; ++k) {
        previous[k] = inst->v[vr[k]];
        inst->v[vr[k]] = reals ? reals[k] : ints ? (double)ints[k] : (bools[k] ? 1.0 : 0.0);
    }
    if (!inst->initialized) {
        preview(inst);
        return fmi2OK;
    }
    if (ambex_model.on_set)
        status = ambex_model.on_set(inst, vr, nvr);
    if (status != fmi2OK) {
        /* refused: the instance stays as it was before the call */
        for (k = nvr; k-- > 0;)
            inst->v[vr[k]] = previous[k];
        inst->previewing = 1;
        ambex_model.on_set(inst, vr, nvr);
        inst->previewing = 0;
    }
    calculate(inst);
    return status;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values(c, vr, nvr, AMBEX_REAL, "fmi2SetReal", value, NULL, NULL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_values(c, vr, nvr, AMBEX_INTEGER, "fmi2SetInteger", NULL, value, NULL);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_values(c, vr, nvr, AMBEX_BOOLEAN, "fmi2SetBoolean", NULL, NULL, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    AmbexInstance *inst = checked(c);
    (void)vr;
    (void)value;
    if (!inst)
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    return ambex_fail(inst, "fmi2SetString: this FMU has no String variables");
}

/* ------------------------------------------------------------------------------------------ FMU state
 *
 * One byte format for the in-memory state and its serialization, little-endian as the machine's doubles:
 *   magic "AMBEXST\0" | u32 format version | u32 total length | char[32] model name | u32 n_variables |
 *   u32 n_state | f64 time | f64 values[n_variables] | f64 state[n_state] | u64 FNV-1a of all before.
 * The mode is not part of it: restoring a state does not undo exitInitializationMode.
 */
#define STATE_MAGIC "AMBEXST"
/* every refusal of a state says that nothing of it was applied, as the Python build does */
#define REFUSED "refused, nothing restored: "
#define STATE_VERSION 1u
#define STATE_NAME 32
#define STATE_HEADER (8 + 4 + 4 + STATE_NAME + 4 + 4)

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 14695981039346656037ull; /* the FNV-1a 64-bit offset basis */
    size_t i;
    for (i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

static size_t state_size(void)
{
    return STATE_HEADER + 8 * (1 + (size_t)ambex_model.n_variables + (size_t)ambex_model.n_state) + 8;
}

static void put_u32(unsigned char *p, uint32_t v) { memcpy(p, &v, 4); }
static uint32_t get_u32(const unsigned char *p) { uint32_t v; memcpy(&v, p, 4); return v; }

static void write_state(AmbexInstance *inst, unsigned char *p)
{
    const size_t size = state_size();
    uint64_t sum;
    memset(p, 0, STATE_HEADER);
    memcpy(p, STATE_MAGIC, 8);
    put_u32(p + 8, STATE_VERSION);
    put_u32(p + 12, (uint32_t)size);
    strncpy((char *)p + 16, ambex_model.model_name, STATE_NAME - 1);
    put_u32(p + 16 + STATE_NAME, (uint32_t)ambex_model.n_variables);
    put_u32(p + 20 + STATE_NAME, (uint32_t)ambex_model.n_state);
    memcpy(p + STATE_HEADER, &inst->time, 8);
    memcpy(p + STATE_HEADER + 8, inst->v, 8 * (size_t)ambex_model.n_variables);
    memcpy(p + STATE_HEADER + 8 + 8 * (size_t)ambex_model.n_variables, inst->x, 8 * (size_t)ambex_model.n_state);
    sum = fnv1a(p, size - 8);
    memcpy(p + size - 8, &sum, 8);
}

static void read_state(AmbexInstance *inst, const unsigned char *p)
{
    memcpy(&inst->time, p + STATE_HEADER, 8);
    memcpy(inst->v, p + STATE_HEADER + 8, 8 * (size_t)ambex_model.n_variables);
    memcpy(inst->x, p + STATE_HEADER + 8 + 8 * (size_t)ambex_model.n_variables, 8 * (size_t)ambex_model.n_state);
}

/* Whether `p` (of `size` bytes) is a state of this model; else the error, saying what is wrong. */
static fmi2Status check_state(AmbexInstance *inst, const char *function, const unsigned char *p, size_t size)
{
    char name[STATE_NAME + 1];
    uint64_t sum;
    if (!p || size < STATE_HEADER + 16 || memcmp(p, STATE_MAGIC, 8) != 0)
        return ambex_fail(inst, "%s: " REFUSED "not an ambex FMU state (%s)", function,
                          !p ? "NULL" : size < STATE_HEADER + 16 ? "too short" : "no ambex header");
    if (get_u32(p + 8) != STATE_VERSION)
        return ambex_fail(inst, "%s: " REFUSED "not an ambex FMU state of format version %u (it has version %u)",
                          function, STATE_VERSION, get_u32(p + 8));
    if (get_u32(p + 12) != size)
        return ambex_fail(inst, "%s: " REFUSED "not an ambex FMU state: %lu bytes where its header says %lu "
                          "(truncated?)", function, (unsigned long)size, (unsigned long)get_u32(p + 12));
    memcpy(&sum, p + size - 8, 8);
    if (sum != fnv1a(p, size - 8))
        return ambex_fail(inst, "%s: " REFUSED "not an ambex FMU state: checksum mismatch (the bytes were changed)",
                          function);
    memcpy(name, p + 16, STATE_NAME);
    name[STATE_NAME] = '\0';
    if (strcmp(name, ambex_model.model_name) != 0)
        return ambex_fail(inst, "%s: " REFUSED "the state belongs to '%s', not '%s'", function, name,
                          ambex_model.model_name);
    if (get_u32(p + 16 + STATE_NAME) != (uint32_t)ambex_model.n_variables ||
        get_u32(p + 20 + STATE_NAME) != (uint32_t)ambex_model.n_state || size != state_size())
        return ambex_fail(inst, "%s: " REFUSED "the state of '%s' has another layout (%u values, %u state) than this "
                          "build (%d, %d)", function, name, get_u32(p + 16 + STATE_NAME), get_u32(p + 20 + STATE_NAME),
                          ambex_model.n_variables, ambex_model.n_state);
    return fmi2OK;
}

/* Whether every value of the state `p` (already checked by check_state) passes the checks of a set, its other
 * numbers are finite and each Integer or Boolean is one; else the error naming the first that does not. */
static fmi2Status check_state_values(AmbexInstance *inst, const unsigned char *p)
{
    static const char *const prefix = "fmi2SetFMUstate: " REFUSED;
    const AmbexVariable *vars = ambex_model.variables;
    double time, value;
    int k;
    memcpy(&time, p + STATE_HEADER, 8);
    if (!isfinite(time))
        return ambex_fail(inst, "%stime = %s s is not a finite number", prefix, ambex_repr(inst, time));
    for (k = 0; k < ambex_model.n_variables; ++k) {
        const AmbexVariable *var = &vars[k];
        memcpy(&value, p + STATE_HEADER + 8 + 8 * (size_t)k, 8);
        if ((var->type == AMBEX_INTEGER && !(fabs(value) <= 2147483647.0 && value == floor(value))) ||
            (var->type == AMBEX_BOOLEAN && value != 0.0 && value != 1.0))
            return ambex_fail(inst, "%s%s = %s is not a %s", prefix, var->name, ambex_repr(inst, value),
                              var->type == AMBEX_INTEGER ? "Integer" : "Boolean");
        if (var->causality == AMBEX_PARAMETER || var->causality == AMBEX_INPUT) {
            if (check_value(inst, prefix, var, value) != fmi2OK)
                return fmi2Error;
        } else if (!isfinite(value)) {
            return ambex_fail(inst, "%s%s = %s is not a finite number", prefix, var->name, ambex_repr(inst, value));
        }
    }
    for (k = 0; k < ambex_model.n_state; ++k) {
        memcpy(&value, p + STATE_HEADER + 8 * (1 + (size_t)ambex_model.n_variables + (size_t)k), 8);
        if (!isfinite(value))
            return ambex_fail(inst, "%sthe internal state holds values that are not finite", prefix);
    }
    return fmi2OK;
}

/* The in-memory FMU state: the bytes, behind a tag that says who made it and how long it is. */
typedef struct {
    char tag[8]; /* "AMBEXFS" */
    size_t size;
    unsigned char bytes[];
} StateBox;

static StateBox *new_box(AmbexInstance *inst, size_t size)
{
    StateBox *box = (StateBox *)ambex_calloc(inst, 1, sizeof(StateBox) + size);
    if (box) {
        memcpy(box->tag, "AMBEXFS", 8);
        box->size = size;
    }
    return box;
}

static StateBox *as_box(fmi2FMUstate s)
{
    StateBox *box = (StateBox *)s;
    return (box && memcmp(box->tag, "AMBEXFS", 8) == 0) ? box : NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    AmbexInstance *inst = checked(c);
    StateBox *box;
    if (!inst)
        return fmi2Error;
    if (!FMUstate)
        return ambex_fail(inst, "fmi2GetFMUstate: NULL FMUstate pointer");
    box = as_box(*FMUstate);
    if (!box || box->size != state_size()) {
        box = new_box(inst, state_size());
        if (!box)
            return ambex_fail(inst, "fmi2GetFMUstate: out of memory");
    }
    write_state(inst, box->bytes);
    *FMUstate = box;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    AmbexInstance *inst = checked(c);
    StateBox *box = as_box(FMUstate);
    fmi2Status status;
    if (!inst)
        return fmi2Error;
    if (!box)
        return ambex_fail(inst, "fmi2SetFMUstate: not an ambex FMU state");
    status = check_state(inst, "fmi2SetFMUstate", box->bytes, box->size);
    if (status == fmi2OK)
        status = check_state_values(inst, box->bytes);
    if (status != fmi2OK)
        return status;
    if (inst->initialized) { /* the model's checks of the values together, on the restored values */
        StateBox *previous = new_box(inst, state_size());
        if (!previous)
            return ambex_fail(inst, "fmi2SetFMUstate: " REFUSED "out of memory");
        write_state(inst, previous->bytes);
        read_state(inst, box->bytes);
        inst->what = "fmi2SetFMUstate: refused, nothing restored";
        status = model_pack(inst);
        if (status != fmi2OK) { /* back to the values before the call, and what pack derives from them */
            read_state(inst, previous->bytes);
            inst->previewing = 1;
            model_pack(inst);
            inst->previewing = 0;
        }
        ambex_free(inst, previous);
        inst->what = "fmi2SetFMUstate";
    } else {
        read_state(inst, box->bytes);
    }
    calculate(inst);
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    AmbexInstance *inst = checked(c);
    if (!inst)
        return fmi2Error;
    if (!FMUstate || !*FMUstate)
        return fmi2OK;
    if (!as_box(*FMUstate))
        return ambex_fail(inst, "fmi2FreeFMUstate: not an ambex FMU state");
    memset(((StateBox *)*FMUstate)->tag, 0, 8);
    ambex_free(inst, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    AmbexInstance *inst = checked(c);
    StateBox *box = as_box(FMUstate);
    if (!inst)
        return fmi2Error;
    if (!box || !size)
        return ambex_fail(inst, "fmi2SerializedFMUstateSize: not an ambex FMU state");
    *size = box->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    AmbexInstance *inst = checked(c);
    StateBox *box = as_box(FMUstate);
    if (!inst)
        return fmi2Error;
    if (!box || !serializedState)
        return ambex_fail(inst, "fmi2SerializeFMUstate: not an ambex FMU state");
    if (size < box->size)
        return ambex_fail(inst, "fmi2SerializeFMUstate: size = %lu bytes is outside its allowed range: >= %lu",
                          (unsigned long)size, (unsigned long)box->size);
    memcpy(serializedState, box->bytes, box->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    AmbexInstance *inst = checked(c);
    StateBox *box;
    fmi2Status status;
    if (!inst)
        return fmi2Error;
    if (!FMUstate)
        return ambex_fail(inst, "fmi2DeSerializeFMUstate: NULL FMUstate pointer");
    status = check_state(inst, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size);
    if (status != fmi2OK)
        return status;
    box = new_box(inst, size);
    if (!box)
        return ambex_fail(inst, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(box->bytes, serializedState, size);
    *FMUstate = box;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    AmbexInstance *inst = checked(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    if (!inst)
        return fmi2Error;
    return ambex_fail(inst, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)");
}

/* ------------------------------------------------------------------------------------------ co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    AmbexInstance *inst = checked(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    if (!inst)
        return fmi2Error;
    return ambex_fail(inst, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    AmbexInstance *inst = checked(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    if (!inst)
        return fmi2Error;
    return ambex_fail(inst, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    AmbexInstance *inst = checked(c);
    double t;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst)
        return fmi2Error;
    if (!inst->initialized || inst->mode != AMBEX_STEP_MODE) {
        if (inst->mode == AMBEX_INITIALIZATION_MODE)
            return ambex_fail(inst, "doStep before initialization ended successfully (see the earlier error)");
        return wrong_mode(inst, "fmi2DoStep", "stepping");
    }
    if (!(isfinite(communicationStepSize) && communicationStepSize > 0.0))
        return ambex_fail(inst, "communication step size = %s s is outside its allowed range: > 0 s",
                          ambex_repr(inst, communicationStepSize));
    if (!isfinite(currentCommunicationPoint))
        return ambex_fail(inst, "communication point = %s s is outside its allowed range: a finite number",
                          ambex_repr(inst, currentCommunicationPoint));
    if (!(fabs(currentCommunicationPoint - inst->time) <= 1e-9 * (fabs(inst->time) > 1.0 ? fabs(inst->time) : 1.0)))
        return ambex_fail(inst, "doStep at t = %s s, but the FMU is at t = %s s (restore a saved FMU state to go back "
                          "in time)", ambex_repr(inst, currentCommunicationPoint), ambex_repr(inst, inst->time));
    t = inst->time;
    inst->what = "doStep";
    inst->time = currentCommunicationPoint + communicationStepSize;
    status = ambex_model.step ? ambex_model.step(inst, t, communicationStepSize) : fmi2OK;
    if (status != fmi2OK)
        inst->time = t; /* the model left its state as it was */
    calculate(inst);
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    AmbexInstance *inst = checked(c);
    if (!inst)
        return fmi2Error;
    return ambex_fail(inst, "fmi2CancelStep: no step is in progress (fmi2DoStep always completes)");
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    AmbexInstance *inst = checked(c);
    if (!inst)
        return fmi2Error;
    /* fmi2DoStep never returns fmi2Pending, so there is no asynchronous status to report */
    return ambex_fail(inst, "%s: no status to report (fmi2DoStep never returns fmi2Pending)", function);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    AmbexInstance *inst = checked(c);
    if (inst && s == fmi2LastSuccessfulTime && value) {
        *value = inst->time;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    AmbexInstance *inst = checked(c);
    if (inst && s == fmi2Terminated && value) {
        *value = fmi2False; /* the FMUs never ask to stop the simulation */
        return fmi2OK;
    }
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetStringStatus");
}

/* ------------------------------------------------------------------------------------------ not FMI */

/* The variable table, for the test that checks it against the modelDescription (no importer needs it). */
FMI2_Export const AmbexVariable *ambexVariables(int *n)
{
    if (n)
        *n = ambex_model.n_variables;
    return ambex_model.variables;
}
