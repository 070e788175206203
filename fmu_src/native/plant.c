/* The bearing's parameters: joint checks, defect table, packing; see plant.h. */
#include "plant.h"
#include "presets.h"

#include <math.h>
#include <stdio.h>

static void free_plant(AmbexInstance *inst)
{
    ambex_free(inst, inst->data);
}

/* geometry.check (BearingGeometry) */
static fmi2Status check_geometry(AmbexInstance *inst, const AmbexPlantValues *v)
{
#define R_(x) ambex_repr(inst, x)
    if (v->n_balls < 3)
        return ambex_fail_in(inst, "n_balls = %d is outside its allowed range: an integer >= 3 (fewer balls cannot "
                             "carry a radial load in every direction)", v->n_balls);
    if (!(isfinite(v->R) && v->R > 0))
        return ambex_fail_in(inst, "R = %s is outside its allowed range: > 0 m", R_(v->R));
    if (!(isfinite(v->r) && v->r > 0))
        return ambex_fail_in(inst, "r = %s is outside its allowed range: > 0 m", R_(v->r));
    if (!(v->R > v->r))
        return ambex_fail_in(inst, "R = %s is outside its allowed range: > r = %s m (the outer race must enclose the "
                             "inner race)", R_(v->R), R_(v->r));
    if (!(isfinite(v->d_b) && v->d_b > 0))
        return ambex_fail_in(inst, "d_b = %s is outside its allowed range: > 0 m", R_(v->d_b));
    if (!(isfinite(v->D) && v->D > 0))
        return ambex_fail_in(inst, "D = %s is outside its allowed range: > 0 m", R_(v->D));
    if (!(v->d_b < v->D))
        return ambex_fail_in(inst, "d_b = %s is outside its allowed range: < D = %s m", R_(v->d_b), R_(v->D));
    if (!(isfinite(v->alpha) && 0 <= v->alpha && v->alpha < AMBEX_PI / 2))
        return ambex_fail_in(inst, "alpha = %s is outside its allowed range: 0 <= alpha < pi/2 rad (the value is in "
                             "radians)", R_(v->alpha));
    return fmi2OK;
}

static fmi2Status check_non_negative(AmbexInstance *inst, const char *name, double x, const char *unit)
{
    if (isfinite(x) && x >= 0)
        return fmi2OK;
    return ambex_fail_in(inst, "%s = %s is outside its allowed range: >= 0 %s", name, R_(x), unit);
}

static fmi2Status check_positive(AmbexInstance *inst, const char *name, double x, const char *unit)
{
    if (isfinite(x) && x > 0)
        return fmi2OK;
    return ambex_fail_in(inst, "%s = %s is outside its allowed range: > 0 %s", name, R_(x), unit);
}

static fmi2Status check_finite(AmbexInstance *inst, const char *name, double x)
{
    if (isfinite(x))
        return fmi2OK;
    return ambex_fail_in(inst, "%s = %s is outside its allowed range: a finite number", name, R_(x));
}

#define CHECK(call)                    \
    do {                               \
        fmi2Status s_ = (call);        \
        if (s_ != fmi2OK)              \
            return s_;                 \
    } while (0)

int ambex_plant_apply_preset(AmbexPlantValues *v)
{
    const AmbexPreset *start = &AMBEX_PRESETS[0], *p = NULL;
    int k;
    for (k = 0; k < AMBEX_N_PRESETS; ++k)
        if (AMBEX_PRESETS[k].number == v->bearing)
            p = &AMBEX_PRESETS[k];
    if (!p)
        return -1;
#define TAKE(field) if (v->field == start->field) v->field = p->field
    TAKE(n_balls); TAKE(R); TAKE(r); TAKE(d_b); TAKE(D); TAKE(alpha); TAKE(K_b); TAKE(r_0); TAKE(m_s); TAKE(c_s);
    TAKE(m_p); TAKE(K_p); TAKE(c_p);
#undef TAKE
    return 0;
}

fmi2Status ambex_plant_check_preset(AmbexInstance *inst, const char *prefix, double value)
{
    int k;
    for (k = 0; k < AMBEX_N_PRESETS; ++k)
        if (AMBEX_PRESETS[k].number == value)
            return fmi2OK;
    return ambex_fail(inst, "%sbearing = %.0f is outside its allowed range: " AMBEX_PRESETS_ALLOWED, prefix, value);
}

/* parameters._defect: a dent of length l on the surface of radius `radius`, depth eq. (9), arc eq. (10);
 * `name` is "" for the inner-race dent (dent_length, dent_phase) or "defect<k>". */
static fmi2Status make_defect(AmbexInstance *inst, const AmbexPlantValues *v, AmbexDefectKind kind, double length,
                              double angle, const char *name, AmbexDefect *out)
{
    const double r_b = 0.5 * v->d_b;
    const double radius = kind == AMBEX_INNER_RACE ? v->r : (kind == AMBEX_OUTER_RACE ? v->R : r_b);
    char length_name[32], angle_name[32];
    if (name[0]) {
        snprintf(length_name, sizeof length_name, "%s_length", name);
        snprintf(angle_name, sizeof angle_name, "%s_angle", name);
    } else {
        snprintf(length_name, sizeof length_name, "dent_length");
        snprintf(angle_name, sizeof angle_name, "dent_phase");
    }
    if (!(isfinite(length) && 0 <= length && length < v->d_b))
        return ambex_fail_in(inst, "%s = %s is outside its allowed range: 0 <= %s < d_b = %s m (a dent longer than the "
                             "ball diameter has no bottom the ball can reach, eq. (9))", length_name, R_(length),
                             length_name, R_(v->d_b));
    if (!(length < 2 * radius))
        return ambex_fail_in(inst, "%s = %s is outside its allowed range: < 2 x %s m (eq. (10))", length_name,
                             R_(length), R_(radius));
    CHECK(check_finite(inst, angle_name, angle));
    out->kind = kind;
    out->depth_m = ambex_dent_depth(r_b, length);
    out->arc_rad = ambex_dent_arc(radius, length);
    out->phase_rad = angle;
    return fmi2OK;
}

fmi2Status ambex_plant_pack(AmbexInstance *inst, const AmbexPlantValues *given)
{
    AmbexDefect defects[AMBEX_MAX_DEFECTS];
    int n_defects = 0, k;
    double omega_s;
    AmbexPlantData *data;
    AmbexBearing *b;
    AmbexPlantValues preset = *given;
    const AmbexPlantValues *v = &preset;
    const double length = v->dent_length;

    /* plant_from_named: the preset, the geometry, then the defects that make the defect table */
    if (ambex_plant_apply_preset(&preset) != 0)
        return ambex_fail_in(inst, "bearing = %d is outside its allowed range: " AMBEX_PRESETS_ALLOWED, given->bearing);
    CHECK(check_geometry(inst, v));
    {
        AmbexDefect dent;
        CHECK(make_defect(inst, v, AMBEX_INNER_RACE, length, v->dent_phase, "", &dent));
        if (length > 0)
            defects[n_defects++] = dent;
    }
    for (k = 0; k < AMBEX_DEFECT_SLOTS; ++k) {
        char name[16];
        AmbexDefect d;
        snprintf(name, sizeof name, "defect%d", k + 1);
        if (!(v->defect_kind[k] >= 0 && v->defect_kind[k] <= 2))
            return ambex_fail_in(inst, "%s_kind = %d is outside its allowed range: 0 (inner race), 1 (outer race) or 2 "
                                 "(ball)", name, v->defect_kind[k]);
        CHECK(make_defect(inst, v, (AmbexDefectKind)v->defect_kind[k], v->defect_length[k], v->defect_angle[k], name,
                          &d));
        if (v->defect_length[k] > 0)
            defects[n_defects++] = d;
    }
    if (!(isfinite(v->shaft_speed) && v->shaft_speed >= 0))
        return ambex_fail_in(inst, "shaft_speed = %s is outside its allowed range: >= 0 rpm", R_(v->shaft_speed));
    omega_s = v->shaft_speed * AMBEX_RPM;

    /* PlantParameters.check */
    CHECK(check_geometry(inst, v));
    CHECK(check_positive(inst, "K_b", v->K_b, "N/m^1.5"));
    if (!(isfinite(v->r_0) && 0 <= v->r_0 && v->r_0 < v->d_b))
        return ambex_fail_in(inst, "r_0 = %s is outside its allowed range: 0 <= r_0 < d_b = %s m", R_(v->r_0),
                             R_(v->d_b));
    CHECK(check_positive(inst, "m_s", v->m_s, "kg"));
    CHECK(check_non_negative(inst, "c_s", v->c_s, "N s/m"));
    CHECK(check_positive(inst, "m_p", v->m_p, "kg"));
    CHECK(check_positive(inst, "K_p", v->K_p, "N/m"));
    CHECK(check_non_negative(inst, "c_p", v->c_p, "N s/m"));
    CHECK(check_finite(inst, "g", v->g));
    CHECK(check_non_negative(inst, "shaft speed", omega_s, "rad/s"));
    CHECK(check_finite(inst, "F_u", v->F_u));
    for (k = 0; k < n_defects; ++k) {
        const double widest = defects[k].kind == AMBEX_BALL ? AMBEX_PI : 2 * AMBEX_PI / v->n_balls;
        char name[32];
        snprintf(name, sizeof name, "defect[%d].depth", k);
        CHECK(check_non_negative(inst, name, defects[k].depth_m, "m"));
        if (!(isfinite(defects[k].arc_rad) && 0 <= defects[k].arc_rad && defects[k].arc_rad < widest))
            return ambex_fail_in(inst, "defect[%d].arc = %s is outside its allowed range: 0 <= arc < %.6g rad (a dent "
                                 "wider than the ball spacing (on a race) or than half the ball is not a localized "
                                 "defect)", k, R_(defects[k].arc_rad), widest);
        snprintf(name, sizeof name, "defect[%d].phase", k);
        CHECK(check_finite(inst, name, defects[k].phase_rad));
    }

    /* pack_plant + ball_offsets */
    if (inst->free_data)
        inst->free_data(inst);
    inst->data = NULL;
    inst->free_data = NULL;
    data = (AmbexPlantData *)ambex_calloc(inst, 1, sizeof(AmbexPlantData) + 4 * (size_t)v->n_balls * sizeof(double));
    if (!data)
        return ambex_fail_in(inst, "out of memory for %d balls", v->n_balls);
    inst->data = data;
    inst->free_data = free_plant;
    b = &data->bearing;
    b->n_balls = v->n_balls;
    b->contact_stiffness = v->K_b;
    b->radial_clearance_m = v->r_0;
    b->shaft_speed_rad_s = omega_s;
    b->cage_speed_rad_s = ambex_cage_speed(omega_s, v->r, v->R);
    b->ball_spin_rad_s = b->cage_speed_rad_s * v->R / (0.5 * v->d_b);
    b->n_defects = n_defects;
    for (k = 0; k < n_defects; ++k)
        b->defects[k] = defects[k];
    b->ball_angle = data->storage;
    b->ball_cos = data->storage + v->n_balls;
    b->ball_sin = data->storage + 2 * v->n_balls;
    b->extra = data->storage + 3 * v->n_balls;
    ambex_ball_offsets(b);
    data->masses.shaft_mass_kg = v->m_s;
    data->masses.bearing_damping = v->c_s;
    data->masses.pedestal_mass_kg = v->m_p;
    data->masses.pedestal_stiffness = v->K_p;
    data->masses.pedestal_damping = v->c_p;
    data->masses.gravity = v->g;
    data->masses.unbalance_force_n = v->F_u;
    return fmi2OK;
#undef R_
}

void ambex_plant_characteristics(const AmbexPlantValues *given, double out[8])
{
    AmbexPlantValues preset = *given;
    const AmbexPlantValues *v = &preset;
    AmbexFaultFrequencies f;
    const double length = v->dent_length;
    int k, slots_ok = 1;
    for (k = 0; k < 8; ++k)
        out[k] = NAN;
    if (ambex_plant_apply_preset(&preset) != 0 || !(v->D != 0.0))
        return;
    f = ambex_fault_frequencies(v->n_balls, v->d_b, v->D, v->alpha, v->shaft_speed / 60.0);
    out[0] = f.shaft_hz;
    out[1] = f.bpfi_hz;
    out[2] = f.bpfo_hz;
    out[3] = f.bsf_hz;
    out[4] = f.ftf_hz;
    out[5] = 2.0 * f.bsf_hz;
    for (k = 0; k < AMBEX_DEFECT_SLOTS; ++k)  /* catalog.bearing_characteristics: no dent values if a slot is bad */
        if (!(v->defect_kind[k] >= 0 && v->defect_kind[k] <= 2) || !isfinite(v->defect_angle[k]))
            slots_ok = 0;
    if (slots_ok && isfinite(length) && 0 <= length && length < v->d_b && length < 2.0 * v->r && isfinite(v->dent_phase)
        && length > 0) {
        out[6] = ambex_dent_depth(0.5 * v->d_b, length);
        out[7] = ambex_dent_arc(v->r, length);
    } else if (slots_ok && length == 0.0 && isfinite(v->dent_phase)) {
        out[6] = out[7] = 0.0;
    }
}
