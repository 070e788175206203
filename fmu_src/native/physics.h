/* Physics of the ambex bearing-pedestal-AMB model (Xu, Zhou, Jin) in C99, free of any FMI.
 *
 * A port of the Python package fmu_src/ambex_model, which stays the readable reference and the oracle
 * of the tests: every function here does the same floating-point operations in the same order as its
 * Python counterpart (named in its comment), so that the two agree to rounding. Build without
 * -ffast-math and with -ffp-contract=off (a fused multiply-add rounds differently).
 */
#ifndef AMBEX_PHYSICS_H
#define AMBEX_PHYSICS_H

#include <stddef.h>

#define AMBEX_PI 3.141592653589793
/* rad/s per rpm, as ambex_model.parameters.RPM */
#define AMBEX_RPM (2.0 * AMBEX_PI / 60.0)
/* Largest number of RK4 steps in one communication step (ambex_model.dynamics.MAX_SUBSTEPS). */
#define AMBEX_MAX_SUBSTEPS 1000000.0
/* Most balls a bearing may have (ambex_model.parameters.MAX_BALLS): keeps one internal step, and the
 * memory of an instance, bounded. */
#define AMBEX_MAX_BALLS 200.0
/* Room in the defect table; a model declares at most this many localized defects. */
#define AMBEX_MAX_DEFECTS 8

/* Where a localized defect sits (ambex_model.parameters.DefectKind). */
typedef enum { AMBEX_INNER_RACE = 0, AMBEX_OUTER_RACE = 1, AMBEX_BALL = 2 } AmbexDefectKind;

/* One row of the defect table (a row of dynamics.pack_plant's defects): a half-sine clearance bump. */
typedef struct {
    AmbexDefectKind kind;
    double phase_rad;  /* angle of the centre at t = 0, measured like the ball angles of eq. (2) */
    double arc_rad;    /* central angle phi, eq. (10) */
    double depth_m;    /* largest clearance increment d, eq. (9) */
} AmbexDefect;

/* The bearing as the contact law reads it (dynamics.pack_plant + dynamics.ball_offsets). */
typedef struct {
    int n_balls;
    double contact_stiffness;   /* K_b [N/m^1.5] */
    double radial_clearance_m;  /* r_0 */
    double shaft_speed_rad_s;   /* omega_s */
    double cage_speed_rad_s;    /* omega_c, eq. (3) */
    double ball_spin_rad_s;     /* omega_b = omega_c R / r_b (kinematics.ball_spin_speed) */
    int n_defects;
    AmbexDefect defects[AMBEX_MAX_DEFECTS];
    /* per ball: fixed spacing 2 pi (i-1)/N of eq. (2), its cos and sin, and scratch for Delta d */
    double *ball_angle, *ball_cos, *ball_sin, *extra;
} AmbexBearing;

/* Shaft and pedestal (eqs. 18-21). */
typedef struct {
    double shaft_mass_kg, bearing_damping, pedestal_mass_kg, pedestal_stiffness, pedestal_damping, gravity;
    double unbalance_force_n;
} AmbexPlantMasses;

/* ---------------------------------------------------------------- kinematics, dents (eqs. 2-3, 9-11) */
double ambex_cage_speed(double shaft_speed_rad_s, double inner_race_radius_m, double outer_race_radius_m);
double ambex_dent_depth(double ball_radius_m, double dent_length_m);
double ambex_dent_arc(double race_radius_m, double dent_length_m);
double ambex_wrap_angle(double angle_rad);
double ambex_clearance_increment(double offset_rad, double depth_m, double arc_rad);

/* Characteristic frequencies [Hz] (kinematics.fault_frequencies). */
typedef struct { double shaft_hz, bpfi_hz, bpfo_hz, bsf_hz, ftf_hz; } AmbexFaultFrequencies;
AmbexFaultFrequencies ambex_fault_frequencies(int n_balls, double ball_diameter_m, double pitch_diameter_m,
                                              double contact_angle_rad, double shaft_hz);

/* ---------------------------------------------------------------- contact (eqs. 1, 4-7, 14-17) */
double ambex_hertz_force(double deformation_m, double contact_stiffness);
/* Fills ball_angle/cos/sin for b->n_balls balls; the four arrays must hold n_balls doubles each. */
void ambex_ball_offsets(AmbexBearing *b);
void ambex_contact_forces(double t, double dx, double dy, AmbexBearing *b, double *fx, double *fy);

/* ---------------------------------------------------------------- AMB (eqs. 22-26) */
void ambex_air_gaps(double dx_m, double dy_m, double nominal_gap_m, double beta_rad, double *gap1, double *gap2);
double ambex_magnet_force(double current_a, double gap_m, double windings, double pole_area_m2, double beta_rad,
                          double permeability);
typedef struct { double fx, fy, f1, f2, gap1, gap2; } AmbexAmbForces;
AmbexAmbForces ambex_amb_forces(double dx_m, double dy_m, double i1_a, double i2_a, double nominal_gap_m,
                                double pole_area_m2, double windings, double beta_rad, double permeability);

/* ---------------------------------------------------------------- RK4 and the equations of motion */
/* Number of RK4 steps and their length tiling a communication step (dynamics.substeps); 0 if more
 * than AMBEX_MAX_SUBSTEPS would be needed. */
int ambex_substeps(double step_size_s, double max_internal_step_s, long *n, double *h);
void ambex_rk4_stage(int n, const double *y, const double *k, double ch, double *out);
int ambex_rk4_combine(int n, double *y, const double *k1, const double *k2, const double *k3, const double *k4,
                      double h);

/* The 4-DOF plant, y = [x_s, y_s, x_p, y_p, vx_s, vy_s, vx_p, vy_p] (dynamics.advance with no AMB):
 * advances y in place by n RK4 steps of h from t0 under the held force (fmx, fmy); out receives
 * a_x_p, a_y_p, F_bx, F_by at the end. Returns 0, or 1 if the state stopped being finite (y unchanged). */
int ambex_advance_plant(double *y, double t0, long n, double h, AmbexBearing *b, const AmbexPlantMasses *m,
                        double fmx, double fmy, double out[4]);

/* The shaft against a given pedestal motion (split.advance_shaft); motion = [x_p, y_p, vx_p, vy_p] at t0,
 * linear = 1 for a first-order hold. out receives F_bx, F_by and the pedestal position at the end. */
int ambex_advance_shaft(double *ys, double t0, long n, double h, AmbexBearing *b, const AmbexPlantMasses *m,
                        const double motion[4], double linear, double fmx, double fmy, double out[4]);
void ambex_shaft_contact(double t, const double *ys, double xp, double yp, AmbexBearing *b, double *fx,
                         double *fy);

/* The pedestal under a held bearing force (split.advance_pedestal, split.pedestal_acceleration). */
int ambex_advance_pedestal(double *yp, long n, double h, const AmbexPlantMasses *m, double fbx, double fby);
void ambex_pedestal_acceleration(const double *yp, const AmbexPlantMasses *m, double fbx, double fby,
                                 double *ax, double *ay);

/* Largest internal step [s] for which RK4 does not amplify the modes of m x'' + c x' + k x = 0
 * (ambex_model.dynamics.rk4_stable_step): bisection on |R(lambda h)| <= 1 for both modes; INFINITY if neither
 * mode moves. */
double ambex_rk4_stable_step(double mass_kg, double stiffness_n_per_m, double damping_n_s_per_m);

#endif
