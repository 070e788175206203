/* ExampleController: an example of a controller of your own in BiasCurrent's slot, i1 = i_0 + i_c and
 * i2 = i_0 - i_c (constant currents, no sensor input). The native twin of fmu_src/ambex_example_controller.py. */
#include "ambex_fmi2.h"

/* value references, in the order of the modelDescription */
enum { V_i_0, V_i_c, V_i1, V_i2, N_VARIABLES };

static const AmbexVariable variables[N_VARIABLES] = {
    {"i_0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_TUNABLE, "A", 0.5, AMBEX_ANY, 0.0, 0, 0.0},
    {"i_c", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_TUNABLE, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"i1", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_DISCRETE, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"i2", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_DISCRETE, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
};

static void calculate(AmbexInstance *inst)
{
    double *v = inst->v;
    v[V_i1] = v[V_i_0] + v[V_i_c];
    v[V_i2] = v[V_i_0] - v[V_i_c];
}

const AmbexModel ambex_model = {"ExampleController", variables, N_VARIABLES, 0, NULL, NULL, NULL, NULL,
                                calculate, NULL};
