/* The generic FMI 2.0 co-simulation layer shared by every native ambex FMU.
 *
 * A model (one C file per FMU) supplies an AmbexModel: its name, its variable table and four hooks. This
 * layer does everything FMI: instances (all state lives in them, no globals), the state machine, checked
 * getters and setters (a refused value is named with its allowed range in the log and gives fmi2Error,
 * the instance unchanged), FMU state get/set/serialize in one versioned, checksummed byte format, reset.
 *
 * Value references are the indices of the variable table, in the order of the modelDescription.
 */
#ifndef AMBEX_FMI2_H
#define AMBEX_FMI2_H

#include <stddef.h>

#include "fmi2Functions.h"

typedef enum { AMBEX_REAL, AMBEX_INTEGER, AMBEX_BOOLEAN } AmbexType;
typedef enum { AMBEX_PARAMETER, AMBEX_CALCULATED_PARAMETER, AMBEX_INPUT, AMBEX_OUTPUT } AmbexCausality;
typedef enum { AMBEX_FIXED, AMBEX_TUNABLE, AMBEX_DISCRETE, AMBEX_CONTINUOUS } AmbexVariability;
/* The range check of a settable variable besides "finite": none, value >= min, or value > 0. */
typedef enum { AMBEX_ANY, AMBEX_AT_LEAST, AMBEX_POSITIVE } AmbexBound;

typedef struct {
    const char *name;
    AmbexType type;
    AmbexCausality causality;
    AmbexVariability variability;
    const char *unit;  /* "" for none; used in messages */
    double start;      /* start value (parameters, inputs); outputs start at 0 */
    AmbexBound bound;
    double min;        /* with AMBEX_AT_LEAST */
    int has_max;       /* an inclusive maximum besides the bound (the modelDescription's max) */
    double max;
} AmbexVariable;

typedef struct AmbexInstance AmbexInstance;

typedef struct {
    const char *model_name;
    const AmbexVariable *variables;
    int n_variables;
    int n_state;  /* doubles of internal state (integrator state, held outputs) in AmbexInstance.x */
    /* Check the parameters together and derive what the equations need into inst->data (no change of
     * state). Called at exitInitializationMode and after an FMU state was restored once initialized.
     * Returns fmi2OK or fmi2Error (after ambex_fail). May be NULL: nothing to check or derive. */
    fmi2Status (*pack)(AmbexInstance *inst);
    /* After pack at exitInitializationMode: the initial state and the outputs. The two are also called,
     * with messages suppressed, after every set during initialization (importers read outputs there).
     * May be NULL: no state, and the outputs come from `calculate`. */
    fmi2Status (*start)(AmbexInstance *inst);
    /* After the values of `vr` were set once initialized (direct feedthrough); fmi2Error refuses them (the
     * layer then restores the previous values and calls it again). May be NULL. */
    fmi2Status (*on_set)(AmbexInstance *inst, const fmi2ValueReference vr[], size_t n);
    /* One communication step from t of length h; inst->time is already t + h. May be NULL: a model
     * without state (its outputs follow from the inputs, parameters and time alone). */
    fmi2Status (*step)(AmbexInstance *inst, double t, double h);
    /* Calculated parameters (and outputs that follow from parameters and time alone) from the values.
     * Called after instantiation, every set, every step, reset and state restore. May be NULL. */
    void (*calculate)(AmbexInstance *inst);
    /* The model's own check of a value for its variable `vr` (set, or in a restored FMU state), run before
     * the table's range: for values a range cannot say, such as the bearing presets. fmi2OK, or fmi2Error
     * after ambex_fail with `prefix` first in the message. May be NULL. */
    fmi2Status (*check)(AmbexInstance *inst, const char *prefix, int vr, double value);
} AmbexModel;

/* The model this library implements (defined in the model's C file). */
extern const AmbexModel ambex_model;

typedef enum { AMBEX_INSTANTIATED, AMBEX_INITIALIZATION_MODE, AMBEX_STEP_MODE, AMBEX_TERMINATED } AmbexMode;

struct AmbexInstance {
    const AmbexModel *model;
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment environment;
    char *name;
    int logging_on;
    AmbexMode mode;
    int initialized;  /* exitInitializationMode succeeded (a failed one leaves the instance in init mode) */
    int previewing;   /* pack/start called to preview outputs: failures are not reported */
    const char *what; /* the FMI function running pack or step, for messages about parameters */
    double time;
    double *v;        /* every variable's value, by value reference */
    double *x;        /* the model's internal state, n_state doubles */
    void *data;       /* what the model derives from the parameters (rebuilt by initialize); model-owned */
    void (*free_data)(AmbexInstance *inst);
    char repr[8][32]; /* ring of buffers for ambex_repr */
    int next_repr;
};

/* Log an error of this instance (prefixed with its name, unless previewing) and return fmi2Error. */
fmi2Status ambex_fail(AmbexInstance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The same, with the running FMI function named first (for a parameter set found wrong only now). */
fmi2Status ambex_fail_in(AmbexInstance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* A double as Python's repr writes it (shortest text that reads back to it: 0.0, -5e-06, 15000000.0). */
const char *ambex_repr(AmbexInstance *inst, double x);
/* Memory from the importer's allocator, zeroed. */
void *ambex_calloc(AmbexInstance *inst, size_t n, size_t size);
void ambex_free(AmbexInstance *inst, void *p);

#endif
