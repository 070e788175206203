/* Bearing: the shaft (eqs. 18-19) in the ball bearing with an inner-race dent (eqs. 1-17), against a
 * given pedestal motion; the plant of BearingPedestal cut at the bearing. The native twin of
 * fmu_src/ambex_bearing.py (which explains the first-order hold of the pedestal motion). */
#include <math.h>
#include <string.h>

#include "ambex_fmi2.h"
#include "physics.h"
#include "plant.h"

/* value references, in the order of the modelDescription */
enum { V_bearing, V_n_balls, V_R, V_r, V_d_b, V_D, V_alpha, V_K_b, V_r_0, V_m_s, V_c_s, V_g, V_dent_length, V_dent_phase, V_defect1_kind, V_defect1_length, V_defect1_angle, V_defect2_kind, V_defect2_length,
    V_defect2_angle, V_defect3_kind, V_defect3_length, V_defect3_angle,
    V_shaft_speed, V_F_u, V_h_max, V_pedestal_linear, V_x_s0, V_y_s0, V_f_r, V_f_BPFI, V_f_BPFO, V_f_BSF, V_f_FTF, V_f_2BSF,
    V_dent_depth, V_dent_arc, V_x_p, V_y_p, V_v_x_p, V_v_y_p, V_F_MX, V_F_MY, V_F_bx, V_F_by, V_x_s, V_y_s, V_v_x_s,
    V_v_y_s, V_dx_sp, V_dy_sp, V_v_dx_sp, V_v_dy_sp, N_VARIABLES };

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
    {"pedestal_linear", AMBEX_BOOLEAN, AMBEX_PARAMETER, AMBEX_FIXED, "", 1.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_s0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_s0", AMBEX_REAL, AMBEX_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_r", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_BPFI", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_BPFO", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_BSF", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_FTF", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"f_2BSF", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "Hz", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dent_depth", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dent_arc", AMBEX_REAL, AMBEX_CALCULATED_PARAMETER, AMBEX_FIXED, "rad", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_p", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_p", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_x_p", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_y_p", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_MX", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_MY", AMBEX_REAL, AMBEX_INPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_bx", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"F_by", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "N", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"x_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"y_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_x_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_y_s", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dx_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"dy_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_dx_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
    {"v_dy_sp", AMBEX_REAL, AMBEX_OUTPUT, AMBEX_CONTINUOUS, "m/s", 0.0, AMBEX_ANY, 0.0, 0, 0.0},
};

/* internal state: ys = [x_s, y_s, vx_s, vy_s], then F_bx, F_by and the pedestal position they were
 * computed with */
#define N_STATE 8

/* The pedestal's parameters are the Pedestal FMU's; the contact law does not read them. */
static AmbexPlantValues plant_values(const double *v)
{
    AmbexPlantValues p;
    int k;
    p.bearing = (int)v[V_bearing];
    p.n_balls = (int)v[V_n_balls];
    p.R = v[V_R]; p.r = v[V_r]; p.d_b = v[V_d_b]; p.D = v[V_D]; p.alpha = v[V_alpha]; p.K_b = v[V_K_b];
    p.r_0 = v[V_r_0]; p.m_s = v[V_m_s]; p.c_s = v[V_c_s]; p.g = v[V_g]; p.dent_length = v[V_dent_length];
    p.dent_phase = v[V_dent_phase]; p.shaft_speed = v[V_shaft_speed]; p.F_u = v[V_F_u];
    for (k = 0; k < AMBEX_DEFECT_SLOTS; ++k) { /* the slots' variables are consecutive: kind, length, angle */
        p.defect_kind[k] = (int)v[V_defect1_kind + 3 * k];
        p.defect_length[k] = v[V_defect1_length + 3 * k];
        p.defect_angle[k] = v[V_defect1_angle + 3 * k];
    }
    p.m_p = 2.0;    /* PLANT_DEFAULTS */
    p.K_p = 1.5e7;
    p.c_p = 3000.0;
    return p;
}

static fmi2Status pack(AmbexInstance *inst)
{
    const AmbexPlantValues p = plant_values(inst->v);
    const fmi2Status status = ambex_plant_pack(inst, &p);
    if (status == fmi2OK) { /* the shaft's damping alone (preset applied): the pedestal is another FMU */
        AmbexPlantData *d = (AmbexPlantData *)inst->data;
        d->h_stable = ambex_rk4_stable_step(d->masses.shaft_mass_kg, 0.0, d->masses.bearing_damping);
    }
    return status;
}

static void outputs(AmbexInstance *inst)
{
    double *v = inst->v;
    const double *x = inst->x;
    v[V_F_bx] = x[4];
    v[V_F_by] = x[5];
    v[V_x_s] = x[0];
    v[V_y_s] = x[1];
    v[V_v_x_s] = x[2];
    v[V_v_y_s] = x[3];
    v[V_dx_sp] = x[0] - x[6];
    v[V_dy_sp] = x[1] - x[7];
    v[V_v_dx_sp] = x[2] - v[V_v_x_p]; /* what an AMB controller's velocity sensor sees */
    v[V_v_dy_sp] = x[3] - v[V_v_y_p];
}

/* outputs at the current time from the state and the displacement inputs (direct feedthrough); a force that
 * is not finite (or about to overflow in the importer's arithmetic) is refused, the state unchanged */
static fmi2Status contact(AmbexInstance *inst)
{
    AmbexPlantData *d = (AmbexPlantData *)inst->data;
    double *x = inst->x;
    double fbx, fby;
    ambex_shaft_contact(inst->time, x, inst->v[V_x_p], inst->v[V_y_p], &d->bearing, &fbx, &fby);
    if (!(fabs(fbx) + fabs(fby) < 1e300))
        return ambex_fail(inst, "F_bx, F_by = %s, %s N are not finite for the pedestal at x_p = %s m, y_p = %s m "
                          "(shaft at %s, %s m): check the inputs", ambex_repr(inst, fbx), ambex_repr(inst, fby),
                          ambex_repr(inst, inst->v[V_x_p]), ambex_repr(inst, inst->v[V_y_p]), ambex_repr(inst, x[0]),
                          ambex_repr(inst, x[1]));
    x[4] = fbx;
    x[5] = fby;
    x[6] = inst->v[V_x_p];
    x[7] = inst->v[V_y_p];
    outputs(inst);
    return fmi2OK;
}

static fmi2Status start(AmbexInstance *inst)
{
    double *x = inst->x;
    memset(x, 0, sizeof(double) * N_STATE);
    x[0] = inst->v[V_x_s0];
    x[1] = inst->v[V_y_s0];
    return contact(inst);
}

static fmi2Status on_set(AmbexInstance *inst, const fmi2ValueReference vr[], size_t n)
{
    size_t k;
    int moved = 0, velocity = 0;
    for (k = 0; k < n; ++k) {
        moved |= vr[k] == V_x_p || vr[k] == V_y_p;
        velocity |= vr[k] == V_v_x_p || vr[k] == V_v_y_p;
    }
    if (moved)
        return contact(inst);
    if (velocity) /* v_dx_sp, v_dy_sp follow the velocity inputs at once (direct feedthrough) */
        outputs(inst);
    return fmi2OK;
}

static fmi2Status step(AmbexInstance *inst, double t, double step_size)
{
    AmbexPlantData *d = (AmbexPlantData *)inst->data;
    const double *v = inst->v;
    const double h_max = v[V_h_max];
    const double motion[4] = {v[V_x_p], v[V_y_p], v[V_v_x_p], v[V_v_y_p]};
    long n;
    double h, before[N_STATE];
    int status;
    if (!ambex_substeps(step_size, h_max, &n, &h))
        return ambex_fail_in(inst, "communication step size = %s is outside its allowed range: <= 1e+06 internal steps "
                             "of h_max = %s s, i.e. <= %.6g s", ambex_repr(inst, step_size), ambex_repr(inst, h_max),
                             AMBEX_MAX_SUBSTEPS * h_max);
    if (h > d->h_stable) /* RK4 would amplify the shaft's motion: numbers, not physics */
        return ambex_fail_in(inst, "internal step h = %s s is outside its allowed range: <= %.6g s, where RK4 is "
                             "stable for the shaft's damping (m_s = %s kg, c_s = %s N.s/m); reduce h_max (now %s s)",
                             ambex_repr(inst, h), d->h_stable, ambex_repr(inst, d->masses.shaft_mass_kg),
                             ambex_repr(inst, d->masses.bearing_damping), ambex_repr(inst, h_max));
    memcpy(before, inst->x, sizeof before);
    status = ambex_advance_shaft(inst->x, t, n, h, &d->bearing, &d->masses, motion,
                                 v[V_pedestal_linear] != 0.0 ? 1.0 : 0.0, v[V_F_MX], v[V_F_MY], inst->x + 4);
    if (status == 0 && !(fabs(inst->x[4]) + fabs(inst->x[5]) < 1e300)) { /* a finite state, an overflowing force */
        const double fbx = inst->x[4], fby = inst->x[5];
        memcpy(inst->x, before, sizeof before);
        return ambex_fail(inst, "F_bx, F_by = %s, %s N are not finite at t = %s s for the pedestal at x_p = %s m, "
                          "y_p = %s m: check the inputs", ambex_repr(inst, fbx), ambex_repr(inst, fby),
                          ambex_repr(inst, t + step_size), ambex_repr(inst, v[V_x_p]), ambex_repr(inst, v[V_y_p]));
    }
    if (status != 0) /* the kernel leaves the state as it was */
        return ambex_fail(inst, "the state stopped being finite between t = %s s and %s s; reduce h_max (now %s s) or "
                          "the communication step, or check the inputs (x_p = %s m, y_p = %s m)", ambex_repr(inst, t),
                          ambex_repr(inst, t + step_size), ambex_repr(inst, h_max), ambex_repr(inst, v[V_x_p]),
                          ambex_repr(inst, v[V_y_p]));
    outputs(inst);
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

const AmbexModel ambex_model = {"Bearing", variables, N_VARIABLES, N_STATE, pack, start, on_set, step, calculate,
    check};
