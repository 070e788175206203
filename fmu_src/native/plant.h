/* The bearing's parameters as BearingPedestal and Bearing declare them: their joint checks, the defect
 * table and the packed form the equations read (ambex_model.parameters.plant_from_named,
 * dynamics.pack_plant, catalog.bearing_characteristics). Shared by the two models, FMI-free except for
 * the error messages, which name the parameter and its allowed range as the Python build does. */
#ifndef AMBEX_PLANT_H
#define AMBEX_PLANT_H

#include "ambex_fmi2.h"
#include "physics.h"

/* Defect slots besides the inner-race dent (ambex_model.parameters.N_DEFECT_SLOTS). */
#define AMBEX_DEFECT_SLOTS 3

/* The bearing's named parameters, read from an instance's values. */
typedef struct {
    int bearing;
    int n_balls;
    double R, r, d_b, D, alpha, K_b, r_0, m_s, c_s, m_p, K_p, c_p, g, dent_length, dent_phase, shaft_speed, F_u;
    int defect_kind[AMBEX_DEFECT_SLOTS];
    double defect_length[AMBEX_DEFECT_SLOTS], defect_angle[AMBEX_DEFECT_SLOTS];
} AmbexPlantValues;

/* The values with the bearing preset applied (presets.with_preset): the preset's value for each of its
 * parameters left at its start value. 0, or -1 if `bearing` names no preset. */
int ambex_plant_apply_preset(AmbexPlantValues *v);

/* Whether `value` of the parameter `bearing` names a preset; else fmi2Error, the message naming the
 * presets as presets.require_preset does (`prefix` first). */
fmi2Status ambex_plant_check_preset(AmbexInstance *inst, const char *prefix, double value);

/* What the equations read, owned by the instance (inst->data). */
typedef struct {
    AmbexBearing bearing;
    AmbexPlantMasses masses;
    double h_stable; /* largest stable RK4 step [s], set by the model after ambex_plant_pack */
    double storage[]; /* 4 * n_balls doubles behind the bearing's ball arrays */
} AmbexPlantData;

/* Check the values together (plant_from_named, PlantParameters.check) and pack them into a new
 * inst->data; fmi2Error with the message naming the first parameter out of range. */
fmi2Status ambex_plant_pack(AmbexInstance *inst, const AmbexPlantValues *v);

/* The calculated parameters f_r, f_BPFI, f_BPFO, f_BSF, f_FTF, f_2BSF, dent_depth, dent_arc (in this order),
 * preset applied; NaN where the values admit none. */
void ambex_plant_characteristics(const AmbexPlantValues *v, double out[8]);

#endif
