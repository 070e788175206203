/* BearingPedestal: the 4-DOF bearing-pedestal plant of eqs. (1)-(21) with localized defects, RK4.
 * The native twin of fmu_src/ambex_bearing_pedestal.py: only its variable table and how its values map
 * onto the equations of physics.c (parameter checks and packing in plant.c). */
#include <string.h>

#include "ambex_fmi2.h"
#include "physics.h"
#include "plant.h"

/* value references, in the order of the modelDescription */
enum { V_bearing, V_n_balls, V_R, V_r, V_d_b, V_D, V_alpha, V_K_b, V_r_0, V_m_s, V_c_s, V_m_p, V_K_p, V_c_p, V_g,
    V_dent_length, V_dent_phase, V_defect1_kind, V_defect1_length, V_defect1_angle, V_defect2_kind, V_defect2_length,
    V_defect2_angle, V_defect3_kind, V_defect3_length, V_defect3_angle, V_shaft_speed, V_F_u, V_h_max, V_x_s0, V_y_s0, V_x_p0, V_y_p0, V_f_r, V_f_BPFI,
    V_f_BPFO, V_f_BSF, V_f_FTF, V_f_2BSF, V_dent_depth, V_dent_arc, V_F_MX, V_F_MY, V_x_s, V_y_s, V_x_p, V_y_p, V_v_x_s,
    V_v_y_s, V_v_x_p, V_v_y_p, V_a_x_p, V_a_y_p, V_F_bx, V_F_by, V_dx_sp, V_dy_sp, V_v_dx_sp,
    V_v_dy_sp, N_VARIABLES };

static const AmbexVariable variables[N_VARIABLES] = {
    {"bearing", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 61901.0, AMBEX_AT_LEAST, 6205.0, 1, 61901.0},
    {"n_balls", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 10.0, AMBEX_AT_LEAST, 3.0, 1, AMBEX_MAX_BALLS},
    {"R", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.01059, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"r", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.00741, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"d_b", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.00318, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"D", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.018, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"alpha", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rad", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"K_b", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N/m1.5", 2140000000.0, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"r_0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 3e-06, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"m_s", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "kg", 1.2, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"c_s", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N.s/m", 200.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"m_p", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "kg", 2.0, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"K_p", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N/m", 15000000.0, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"c_p", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N.s/m", 3000.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"g", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m/s2", 9.81, AMBEX_ANY, 0.0, 0, 0.0},
    {"dent_length", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0002, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"dent_phase", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rad", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"defect1_kind", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 1.0, AMBEX_AT_LEAST, 0.0, 1, 2.0},
    {"defect1_length", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"defect1_angle", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rad", -1.5707963267948966, AMBEX_ANY, 0.0, 0, 0.0},
    {"defect2_kind", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 1.0, AMBEX_AT_LEAST, 0.0, 1, 2.0},
    {"defect2_length", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"defect2_angle", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rad", -1.5707963267948966, AMBEX_ANY, 0.0, 0, 0.0},
    {"defect3_kind", AMBEX_INTEGER, AMBEX_PARAMETER, AMBEX_FIXED, "", 1.0, AMBEX_AT_LEAST, 0.0, 1, 2.0},
    {"defect3_length", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"defect3_angle", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rad", -1.5707963267948966, AMBEX_ANY, 0.0, 0, 0.0},
    {"shaft_speed", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "rpm", 1800.0, AMBEX_AT_LEAST, 0.0, 0, 0.0},
    {"F_u", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"h_max", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "s", 5e-06, AMBEX_POSITIVE, 0.0, 0, 0.0},
    {"x_s0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_s0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_p0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_p0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_r", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_BPFI", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_BPFO", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_BSF", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_FTF", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_2BSF", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dent_depth", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dent_arc", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "rad", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_MX", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_MY", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_x_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_y_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_x_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_y_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"a_x_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s2", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"a_y_p", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s2", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_bx", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_by", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dx_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dy_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_dx_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_dy_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
};

/* internal state: y = [x_s, y_s, x_p, y_p, vx_s, vy_s, vx_p, vy_p] */
#define N_STATE 8

static AmbexPlantValues plant_values(const double *v)
{
    AmbexPlantValues p;
    int k;
    p.bearing = (int)v[V_bearing];
    p.n_balls = (int)v[V_n_balls];
    p.R = v[V_R]; p.r = v[V_r]; p.d_b = v[V_d_b]; p.D = v[V_D]; p.alpha = v[V_alpha]; p.K_b = v[V_K_b];
    p.r_0 = v[V_r_0]; p.m_s = v[V_m_s]; p.c_s = v[V_c_s]; p.m_p = v[V_m_p]; p.K_p = v[V_K_p]; p.c_p = v[V_c_p];
    p.g = v[V_g]; p.dent_length = v[V_dent_length]; p.dent_phase = v[V_dent_phase];
    p.shaft_speed = v[V_shaft_speed]; p.F_u = v[V_F_u];
    for (k = 0; k < AMBEX_DEFECT_SLOTS; ++k) { /* the slots' variables are consecutive: kind, length, angle */
        p.defect_kind[k] = (int)v[V_defect1_kind + 3 * k];
        p.defect_length[k] = v[V_defect1_length + 3 * k];
        p.defect_angle[k] = v[V_defect1_angle + 3 * k];
    }
    return p;
}

static fmi2Status pack(AmbexInstance *inst)
{
    const AmbexPlantValues p = plant_values(inst->v);
    const fmi2Status status = ambex_plant_pack(inst, &p);
    if (status == fmi2OK) { /* the pedestal's modes and the shaft's damping, with the preset's values */
        const AmbexPlantMasses *m = &((AmbexPlantData *)inst->data)->masses;
        const double pedestal = ambex_rk4_stable_step(m->pedestal_mass_kg, m->pedestal_stiffness,
                                                      m->pedestal_damping);
        const double shaft = ambex_rk4_stable_step(m->shaft_mass_kg, 0.0, m->bearing_damping);
        ((AmbexPlantData *)inst->data)->h_stable = pedestal < shaft ? pedestal : shaft;
    }
    return status;
}

/* outputs from the state and the end-of-step accelerations and forces */
static void outputs(AmbexInstance *inst, const double out[4])
{
    double *v = inst->v;
    const double *y = inst->x;
    int k;
    for (k = 0; k < 8; ++k)
        v[V_x_s + k] = y[k];
    v[V_a_x_p] = out[0];
    v[V_a_y_p] = out[1];
    v[V_F_bx] = out[2];
    v[V_F_by] = out[3];
    v[V_dx_sp] = y[0] - y[2];
    v[V_dy_sp] = y[1] - y[3];
    v[V_v_dx_sp] = y[4] - y[6]; /* what an AMB controller's velocity sensor sees */
    v[V_v_dy_sp] = y[5] - y[7];
}

static fmi2Status advance(AmbexInstance *inst, double t, long n, double h)
{
    AmbexPlantData *d = (AmbexPlantData *)inst->data;
    double out[4];
    if (ambex_advance_plant(inst->x, t, n, h, &d->bearing, &d->masses, inst->v[V_F_MX], inst->v[V_F_MY], out) != 0)
        return fmi2Error;
    outputs(inst, out);
    return fmi2OK;
}

static fmi2Status start(AmbexInstance *inst)
{
    double *y = inst->x;
    memset(y, 0, sizeof(double) * N_STATE);
    y[0] = inst->v[V_x_s0];
    y[1] = inst->v[V_y_s0];
    y[2] = inst->v[V_x_p0];
    y[3] = inst->v[V_y_p0];
    return advance(inst, inst->time, 0, 0.0);
}

static fmi2Status step(AmbexInstance *inst, double t, double step_size)
{
    long n;
    double h;
    const double h_max = inst->v[V_h_max];
    if (!ambex_substeps(step_size, h_max, &n, &h))
        return ambex_fail_in(inst, "communication step size = %s is outside its allowed range: <= 1e+06 internal steps "
                             "of h_max = %s s, i.e. <= %.6g s", ambex_repr(inst, step_size), ambex_repr(inst, h_max),
                             AMBEX_MAX_SUBSTEPS * h_max);
    if (h > ((AmbexPlantData *)inst->data)->h_stable) /* RK4 would amplify a mode: numbers, not physics */
        return ambex_fail_in(inst, "internal step h = %s s is outside its allowed range: <= %.6g s, where RK4 is "
                             "stable for the pedestal (m_p, K_p, c_p) and the shaft's damping (m_s, c_s); reduce h_max "
                             "(now %s s)", ambex_repr(inst, h), ((AmbexPlantData *)inst->data)->h_stable,
                             ambex_repr(inst, h_max));
    if (advance(inst, t, n, h) != fmi2OK) /* the state is left as it was */
        return ambex_fail(inst, "the state stopped being finite between t = %s s and %s s; reduce h_max (now %s s) or "
                          "check the parameters", ambex_repr(inst, t), ambex_repr(inst, t + step_size),
                          ambex_repr(inst, h_max));
    return fmi2OK;
}

static void calculate(AmbexInstance *inst)
{
    const AmbexPlantValues p = plant_values(inst->v);
    ambex_plant_characteristics(&p, inst->v + V_f_r);
}

/* `bearing` names a preset (a range cannot say which numbers are presets) */
static fmi2Status check(AmbexInstance *inst, const char *prefix, int vr, double value)
{
    return vr == V_bearing ? ambex_plant_check_preset(inst, prefix, value) : fmi2OK;
}

const AmbexModel ambex_model = {"BearingPedestal", variables, N_VARIABLES, N_STATE, pack, start, NULL, step,
                                calculate, check};
