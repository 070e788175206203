/* AmbActuator: the two bottom horseshoe magnets of the AMB pulling on the shaft, eqs. (22)-(26).
 * Stateless and algebraic: every output follows from the inputs at the same instant (direct feedthrough).
 * The native twin of fmu_src/ambex_amb_actuator.py: only its variable table and equations. */
#include <math.h>

#include "ambex_fmi2.h"
#include "physics.h"

/* value references, in the order of the modelDescription */
enum { V_s, V_A, V_n_a, V_beta, V_mu_0, V_i1, V_i2, V_dx, V_dy, V_F_MX, V_F_MY, V_F_M1, V_F_M2, V_gap1, V_gap2, N_VARIABLES };

static const AmbexVariable variables[N_VARIABLES] = {
    {"s", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.00028, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"A", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m2", 0.0002, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"n_a", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 240.0, AMBEX_AT_LEAST, 1.0, 0, 0.0},
    {"beta", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rad", 0.39269908169872414, AMBEX_ANY, 0.0, 0, 0.0},
    {"mu_0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "H/m", 1.2566370614359173e-06, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"i1", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"i2", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "A", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dx", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dy", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_MX", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_MY", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_M1", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_M2", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"gap1", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"gap2", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
};

/* amb_from_named: the parameters together (AmbParameters.check) */
static fmi2Status pack(AmbexInstance *inst)
{
    const double *v = inst->v;
    if (!(isfinite(v[V_s]) && v[V_s] > 0))
        return ambex_fail_in(inst, "s = %s is outside its allowed range: > 0 m", ambex_repr(inst, v[V_s]));
    if (!(isfinite(v[V_A]) && v[V_A] > 0))
        return ambex_fail_in(inst, "A = %s is outside its allowed range: > 0 m2", ambex_repr(inst, v[V_A]));
    if (!(v[V_n_a] >= 1))
        return ambex_fail_in(inst, "n_a = %.0f is outside its allowed range: an integer >= 1", v[V_n_a]);
    if (!(isfinite(v[V_beta]) && 0 < v[V_beta] && v[V_beta] < AMBEX_PI / 4))
        return ambex_fail_in(inst, "beta = %s is outside its allowed range: 0 < beta < pi/4 rad (the value is in "
                             "radians; 22.5 deg = 0.392699 rad)", ambex_repr(inst, v[V_beta]));
    if (!(isfinite(v[V_mu_0]) && v[V_mu_0] > 0))
        return ambex_fail_in(inst, "mu_0 = %s is outside its allowed range: > 0 H/m", ambex_repr(inst, v[V_mu_0]));
    return fmi2OK;
}

/* The magnets' forces for the present inputs, eqs. (22)-(26); a closed air gap is refused. */
static fmi2Status evaluate(AmbexInstance *inst)
{
    double *v = inst->v;
    const AmbexAmbForces f = ambex_amb_forces(v[V_dx], v[V_dy], v[V_i1], v[V_i2], v[V_s], v[V_A], v[V_n_a], v[V_beta],
                                              v[V_mu_0]);
    if (!(f.gap1 > 0.0 && f.gap2 > 0.0)) {
        const int k = f.gap1 > 0.0 ? 2 : 1;
        return ambex_fail(inst, "gap%d = %s m is outside its allowed range: > 0 m (the rotor touches magnet %d; "
                          "dx = %s m, dy = %s m, nominal gap s = %s m)", k, ambex_repr(inst, k == 1 ? f.gap1 : f.gap2),
                          k, ambex_repr(inst, v[V_dx]), ambex_repr(inst, v[V_dy]), ambex_repr(inst, v[V_s]));
    }
    {
        static const char *const names[6] = {"F_MX", "F_MY", "F_M1", "F_M2", "gap1", "gap2"};
        const double values[6] = {f.fx, f.fy, f.f1, f.f2, f.gap1, f.gap2};
        int k;
        for (k = 0; k < 6; ++k)
            if (!(fabs(values[k]) < 1e300)) /* not finite, or about to overflow in the importer's arithmetic */
                return ambex_fail(inst, "%s = %s is not a finite number for i1 = %s A, i2 = %s A, dx = %s m, dy = %s m "
                                  "(gaps %s, %s m): the currents are too large or the gaps too small for eqs. "
                                  "(23)-(24)", names[k], ambex_repr(inst, values[k]), ambex_repr(inst, v[V_i1]),
                                  ambex_repr(inst, v[V_i2]), ambex_repr(inst, v[V_dx]), ambex_repr(inst, v[V_dy]),
                                  ambex_repr(inst, f.gap1), ambex_repr(inst, f.gap2));
    }
    v[V_F_MX] = f.fx;
    v[V_F_MY] = f.fy;
    v[V_F_M1] = f.f1;
    v[V_F_M2] = f.f2;
    v[V_gap1] = f.gap1;
    v[V_gap2] = f.gap2;
    return fmi2OK;
}

static fmi2Status on_set(AmbexInstance *inst, const fmi2ValueReference vr[], size_t n)
{
    (void)vr;
    (void)n;
    return evaluate(inst);
}

const AmbexModel ambex_model = {"AmbActuator", variables, N_VARIABLES, 0, pack, evaluate, on_set, NULL, NULL, NULL};
