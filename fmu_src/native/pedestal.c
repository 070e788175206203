/* Pedestal: the bearing pedestal of eqs. (20)-(21), a 2-DOF mass on springs and dampers under gravity,
 * driven by the bearing force; m_p, K_p, c_p from the preset `bearing` where left at their start values.
 * The native twin of fmu_src/ambex_pedestal.py. */
#include <math.h>
#include <string.h>

#include "ambex_fmi2.h"
#include "physics.h"
#include "plant.h"
#include "presets.h"

/* value references, in the order of the modelDescription */
enum { V_bearing, V_m_p, V_K_p, V_c_p, V_g, V_h_max, V_x_p0, V_y_p0, V_f_n, V_F_bx, V_F_by, V_x_p, V_y_p, V_v_x_p, V_v_y_p,
    V_a_x_p, V_a_y_p, N_VARIABLES };

static const AmbexVariable variables[N_VARIABLES] = {
    {"bearing", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 61901.0, AMBEX_AT_LEAST, 6205.0, 1, 61901.0},
    {"m_p", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "kg", 2.0, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"K_p", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N/m", 15000000.0, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"c_p", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N.s/m", 3000.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"g", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m/s2", 9.81, AMBEX_ANY, 0.0, 0, 0.0},
    {"h_max", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "s", 5e-06, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"x_p0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_p0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_n", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_bx", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_by", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_x_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_y_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"a_x_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s2", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"a_y_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s2", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
};

/* internal state: yp = [x_p, y_p, vx_p, vy_p], then a_x_p, a_y_p */
#define N_STATE 6

typedef struct {
    AmbexPlantMasses masses;
    double h_stable; /* largest stable RK4 step [s] for m_p, K_p, c_p */
} PedestalData;

static void free_pedestal(AmbexInstance *inst)
{
    ambex_free(inst, inst->data);
}

/* m_p [kg], K_p [N/m], c_p [N s/m] with the preset applied (presets.with_preset); -1 if `bearing` names none */
static int pedestal_values(const double *v, double *m_p, double *k_p, double *c_p)
{
    AmbexPlantValues p;
    memset(&p, 0, sizeof p); /* the bearing's parameters are Bearing.fmu's: only the pedestal's are read */
    p.bearing = (int)v[V_bearing];
    p.m_p = v[V_m_p];
    p.K_p = v[V_K_p];
    p.c_p = v[V_c_p];
    if (ambex_plant_apply_preset(&p) != 0)
        return -1;
    *m_p = p.m_p;
    *k_p = p.K_p;
    *c_p = p.c_p;
    return 0;
}

static fmi2Status pack(AmbexInstance *inst)
{
    const double *v = inst->v;
    PedestalData *d;
    double m_p, k_p, c_p;
    if (!isfinite(v[V_g]))
        return ambex_fail(inst, "g = %s m/s2 is outside its allowed range: a finite number", ambex_repr(inst, v[V_g]));
    if (!inst->data) {
        inst->data = ambex_calloc(inst, 1, sizeof(PedestalData));
        if (!inst->data)
            return ambex_fail_in(inst, "out of memory");
        inst->free_data = free_pedestal;
    }
    if (pedestal_values(v, &m_p, &k_p, &c_p) != 0)
        return ambex_fail_in(inst, "bearing = %d is outside its allowed range: " AMBEX_PRESETS_ALLOWED,
                             (int)v[V_bearing]);
    d = (PedestalData *)inst->data;
    memset(&d->masses, 0, sizeof d->masses);
    d->masses.pedestal_mass_kg = m_p;
    d->masses.pedestal_stiffness = k_p;
    d->masses.pedestal_damping = c_p;
    d->masses.gravity = v[V_g];
    d->h_stable = ambex_rk4_stable_step(m_p, k_p, c_p);
    return fmi2OK;
}

static void outputs(AmbexInstance *inst)
{
    double *v = inst->v;
    double *x = inst->x;
    PedestalData *d = (PedestalData *)inst->data;
    ambex_pedestal_acceleration(x, &d->masses, v[V_F_bx], v[V_F_by], &x[4], &x[5]);
    v[V_x_p] = x[0];
    v[V_y_p] = x[1];
    v[V_v_x_p] = x[2];
    v[V_v_y_p] = x[3];
    v[V_a_x_p] = x[4];
    v[V_a_y_p] = x[5];
}

static fmi2Status start(AmbexInstance *inst)
{
    double *x = inst->x;
    memset(x, 0, sizeof(double) * N_STATE);
    x[0] = inst->v[V_x_p0];
    x[1] = inst->v[V_y_p0];
    outputs(inst);
    return fmi2OK;
}

static fmi2Status on_set(AmbexInstance *inst, const fmi2ValueReference vr[], size_t n)
{
    (void)vr;
    (void)n;
    outputs(inst);
    return fmi2OK;
}

static fmi2Status step(AmbexInstance *inst, double t, double step_size)
{
    PedestalData *d = (PedestalData *)inst->data;
    const double *v = inst->v;
    const double h_max = v[V_h_max];
    long n;
    double h;
    if (!ambex_substeps(step_size, h_max, &n, &h))
        return ambex_fail_in(inst, "communication step size = %s is outside its allowed range: <= 1e+06 internal steps "
                             "of h_max = %s s, i.e. <= %.6g s", ambex_repr(inst, step_size), ambex_repr(inst, h_max),
                             AMBEX_MAX_SUBSTEPS * h_max);
    if (h > d->h_stable) /* RK4 would amplify the pedestal's motion: numbers, not physics */
        return ambex_fail_in(inst, "internal step h = %s s is outside its allowed range: <= %.6g s, where RK4 is "
                             "stable for m_p = %s kg, K_p = %s N/m, c_p = %s N.s/m; reduce h_max (now %s s)",
                             ambex_repr(inst, h), d->h_stable, ambex_repr(inst, d->masses.pedestal_mass_kg),
                             ambex_repr(inst, d->masses.pedestal_stiffness),
                             ambex_repr(inst, d->masses.pedestal_damping), ambex_repr(inst, h_max));
    if (ambex_advance_pedestal(inst->x, n, h, &d->masses, v[V_F_bx], v[V_F_by]) != 0)
        return ambex_fail(inst, "the state stopped being finite between t = %s s and %s s; check the inputs "
                          "(F_bx = %s N, F_by = %s N)", ambex_repr(inst, t), ambex_repr(inst, t + step_size),
                          ambex_repr(inst, v[V_F_bx]), ambex_repr(inst, v[V_F_by]));
    outputs(inst);
    return fmi2OK;
}

/* f_n = sqrt(K_p / m_p) / (2 pi), preset applied; NaN if `bearing` names no preset */
static void calculate(AmbexInstance *inst)
{
    double m_p, k_p, c_p;
    inst->v[V_f_n] = pedestal_values(inst->v, &m_p, &k_p, &c_p) == 0 ? sqrt(k_p / m_p) / (2.0 * AMBEX_PI) : NAN;
}

/* `bearing` names a preset (a range cannot say which numbers are presets) */
static fmi2Status check(AmbexInstance *inst, const char *prefix, int vr, double value)
{
    return vr == V_bearing ? ambex_plant_check_preset(inst, prefix, value) : fmi2OK;
}

const AmbexModel ambex_model = {"Pedestal", variables, N_VARIABLES, N_STATE, pack, start, on_set, step, calculate,
    check};
