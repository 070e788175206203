/* BiasCurrent: the simplest AMB controller, both coils at a constant bias current once switched on.
 * The native twin of fmu_src/ambex_bias_current.py. */
#include "ambex_fmi2.h"

/* value references, in the order of the modelDescription */
enum { V_i_bias, V_t_on, V_enabled, V_i1, V_i2, N_VARIABLES };

static const AmbexVariable variables[N_VARIABLES] = {
    {"i_bias", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_TUNABLE, "A", 1.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"t_on", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_TUNABLE, "s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"enabled", AMBEX_BOOLEAN, AMBEX_PARAMETER, AMBEX_TUNABLE, "", 1.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"i1", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_DISCRETE, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"i2", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_DISCRETE, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
};

/* Communication points are t0 + k h in floating point: a point meant to be t_on may land an ulp or two below
 * it (ambex_model.amb.SWITCH_ON_TOLERANCE_S). */
#define SWITCH_ON_TOLERANCE_S 1e-12

/* i = i_bias from t_on on, if enabled; 0 otherwise (ambex_model.amb.bias_current) */
static void calculate(AmbexInstance *inst)
{
    double *v = inst->v;
    const double i = (v[V_enabled] != 0.0 && inst->time >= v[V_t_on] - SWITCH_ON_TOLERANCE_S) ? v[V_i_bias] : 0.0;
    v[V_i1] = i;
    v[V_i2] = i;
}

const AmbexModel ambex_model = {"BiasCurrent", variables, N_VARIABLES, 0, NULL, NULL, NULL, NULL, calculate, NULL};
