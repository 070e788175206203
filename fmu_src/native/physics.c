/* Physics of the ambex model in C99; see physics.h. Each function names the Python function it ports. */
#include "physics.h"

#include <complex.h>
#include <math.h>

/* ---------------------------------------------------------------- kinematics */

/* Cage angular speed omega_c = omega_s r / (R + r) [rad/s], eq. (3) (kinematics.cage_speed). */
double ambex_cage_speed(double shaft_speed_rad_s, double inner_race_radius_m, double outer_race_radius_m)
{
    return shaft_speed_rad_s * inner_race_radius_m / (outer_race_radius_m + inner_race_radius_m);
}

/* BPFI by eq. (27); BPFO, BSF, FTF by the standard formulas (kinematics.fault_frequencies). */
AmbexFaultFrequencies ambex_fault_frequencies(int n_balls, double ball_diameter_m, double pitch_diameter_m,
                                              double contact_angle_rad, double shaft_hz)
{
    const double ratio = ball_diameter_m / pitch_diameter_m * cos(contact_angle_rad);
    const double n = (double)n_balls;
    AmbexFaultFrequencies f;
    f.shaft_hz = shaft_hz;
    f.bpfi_hz = 0.5 * shaft_hz * (1.0 + ratio) * n;
    f.bpfo_hz = 0.5 * shaft_hz * (1.0 - ratio) * n;
    f.bsf_hz = 0.5 * shaft_hz * pitch_diameter_m / ball_diameter_m * (1.0 - ratio * ratio);
    f.ftf_hz = 0.5 * shaft_hz * (1.0 - ratio);
    return f;
}

/* ---------------------------------------------------------------- the dent (eqs. 9-13) */

/* d = r_b - sqrt(r_b^2 - (l/2)^2) [m], eq. (9) (defects.dent_depth; Python's x ** 2 is pow). */
double ambex_dent_depth(double ball_radius_m, double dent_length_m)
{
    return ball_radius_m - sqrt(pow(ball_radius_m, 2.0) - pow(0.5 * dent_length_m, 2.0));
}

/* phi = 2 asin(l / 2r) [rad], eq. (10) (defects.dent_arc). */
double ambex_dent_arc(double race_radius_m, double dent_length_m)
{
    return 2.0 * asin(dent_length_m / (2.0 * race_radius_m));
}

/* Python's float modulo: the result takes the sign of the divisor (CPython's float_rem). */
static double python_mod(double a, double b)
{
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0.0) != (mod < 0.0))
            mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

/* The angle brought into [-pi, pi) (defects.wrap_angle). */
double ambex_wrap_angle(double angle_rad)
{
    return python_mod(angle_rad + AMBEX_PI, 2.0 * AMBEX_PI) - AMBEX_PI;
}

/* Delta d of eq. (11) for a ball offset_rad from the dent's centre, as d cos(pi offset / phi) within
 * phi/2 of the centre (defects.clearance_increment, which explains the form). */
double ambex_clearance_increment(double offset_rad, double depth_m, double arc_rad)
{
    if (arc_rad > 0.0 && fabs(offset_rad) < 0.5 * arc_rad)
        return depth_m * cos(AMBEX_PI * offset_rad / arc_rad);
    return 0.0;
}

/* ---------------------------------------------------------------- Hertz contact (eqs. 1, 4-7, 14-17) */

/* F = gamma K_b delta^1.5 [N], eqs. (4)-(5): compression only (contact.hertz_force). */
double ambex_hertz_force(double deformation_m, double contact_stiffness)
{
    if (deformation_m > 0.0)
        return contact_stiffness * deformation_m * sqrt(deformation_m);
    return 0.0;
}

/* The balls' fixed spacing 2 pi (i-1)/N of eq. (2), with cos and sin (dynamics.ball_offsets). */
void ambex_ball_offsets(AmbexBearing *b)
{
    int i;
    for (i = 0; i < b->n_balls; ++i) {
        const double phase = 2.0 * AMBEX_PI * (double)i / (double)b->n_balls;
        b->ball_angle[i] = phase;
        b->ball_cos[i] = cos(phase);
        b->ball_sin[i] = sin(phase);
    }
}

/* (F_bx, F_by) [N] on the pedestal from all balls at time t for the shaft-pedestal displacement
 * (dx, dy), eqs. (2), (11)-(17) (dynamics.contact_forces): ball angles theta_i = omega_c t + offset_i
 * rotated from one sin/cos of omega_c t, deformation delta_i of eqs. (1), (16)-(17) against the actual
 * clearance r_0 + Delta d (eqs. 12-13), the deepest dent at a ball setting its Delta d. */
void ambex_contact_forces(double t, double dx, double dy, AmbexBearing *b, double *fx_out, double *fy_out)
{
    const double omega_c_t = b->cage_speed_rad_s * t;
    const double ct = cos(omega_c_t);
    const double st = sin(omega_c_t);
    const int n_balls = b->n_balls;
    double *extra = b->extra;
    double fx = 0.0, fy = 0.0;
    int i, k;
    for (i = 0; i < n_balls; ++i)
        extra[i] = 0.0;
    for (k = 0; k < b->n_defects; ++k) {
        const AmbexDefect *d = &b->defects[k];
        double centre = d->phase_rad;
        double offset0;
        if (d->kind == AMBEX_BALL) { /* on ball 1, spinning: it meets the outer race at spin 0, the inner at pi */
            const double spin = d->phase_rad + b->ball_spin_rad_s * t;
            const double outer = ambex_clearance_increment(ambex_wrap_angle(spin), d->depth_m, d->arc_rad);
            const double inner = ambex_clearance_increment(ambex_wrap_angle(spin - AMBEX_PI), d->depth_m, d->arc_rad);
            const double inc = inner > outer ? inner : outer; /* Python's max(outer, inner) */
            if (inc > extra[0])
                extra[0] = inc;
            continue;
        }
        if (d->kind == AMBEX_INNER_RACE)  /* the dent turns with the shaft */
            centre += b->shaft_speed_rad_s * t;
        offset0 = ambex_wrap_angle(omega_c_t - centre);
        for (i = 0; i < n_balls; ++i) {
            double offset = offset0 + b->ball_angle[i];
            double inc;
            if (offset >= AMBEX_PI)
                offset -= 2.0 * AMBEX_PI;
            inc = ambex_clearance_increment(offset, d->depth_m, d->arc_rad);
            if (inc > extra[i])
                extra[i] = inc;
        }
    }
    for (i = 0; i < n_balls; ++i) {
        const double cos_th = ct * b->ball_cos[i] - st * b->ball_sin[i];
        const double sin_th = st * b->ball_cos[i] + ct * b->ball_sin[i];
        const double f = ambex_hertz_force(dx * cos_th + dy * sin_th - b->radial_clearance_m - extra[i],
                                           b->contact_stiffness);
        fx += f * cos_th;
        fy += f * sin_th;
    }
    *fx_out = fx;
    *fy_out = fy;
}

/* ---------------------------------------------------------------- AMB (eqs. 22-26) */

/* Air gaps of magnets 1 and 2 [m], eqs. (23)-(24) (amb.air_gaps). */
void ambex_air_gaps(double dx_m, double dy_m, double nominal_gap_m, double beta_rad, double *gap1, double *gap2)
{
    const double c = cos(2.0 * beta_rad);
    const double s = sin(2.0 * beta_rad);
    *gap1 = nominal_gap_m + dy_m * c + dx_m * s;
    *gap2 = nominal_gap_m + dy_m * c - dx_m * s;
}

/* F = mu_0 n_a^2 A i^2 cos(beta) / (4 gap^2) [N], eq. (22) (amb.magnet_force). */
double ambex_magnet_force(double current_a, double gap_m, double windings, double pole_area_m2, double beta_rad,
                          double permeability)
{
    return permeability * windings * windings * pole_area_m2 * current_a * current_a * cos(beta_rad) /
           (4.0 * gap_m * gap_m);
}

/* (F_MX, F_MY, F_M1, F_M2, gap1, gap2) on the shaft, eqs. (23)-(26) (amb.amb_forces). */
AmbexAmbForces ambex_amb_forces(double dx_m, double dy_m, double i1_a, double i2_a, double nominal_gap_m,
                                double pole_area_m2, double windings, double beta_rad, double permeability)
{
    AmbexAmbForces r;
    double s, c;
    ambex_air_gaps(dx_m, dy_m, nominal_gap_m, beta_rad, &r.gap1, &r.gap2);
    r.f1 = ambex_magnet_force(i1_a, r.gap1, windings, pole_area_m2, beta_rad, permeability);
    r.f2 = ambex_magnet_force(i2_a, r.gap2, windings, pole_area_m2, beta_rad, permeability);
    s = sin(2.0 * beta_rad);
    c = cos(2.0 * beta_rad);
    r.fx = -(r.f1 * s - r.f2 * s);  /* eq. (25) */
    r.fy = -(r.f1 * c + r.f2 * c);  /* eq. (26) */
    return r;
}

/* ---------------------------------------------------------------- RK4 */

/* dynamics.substeps: equal steps tiling the communication step, none longer than the maximum. */
int ambex_substeps(double step_size_s, double max_internal_step_s, long *n, double *h)
{
    const double ratio = step_size_s / max_internal_step_s * (1.0 - 1e-12);
    double steps;
    if (!(ratio <= AMBEX_MAX_SUBSTEPS))
        return 0;
    steps = ceil(ratio);
    if (steps < 1.0)
        steps = 1.0;
    *n = (long)steps;
    *h = step_size_s / (double)*n;
    return 1;
}

/* out = y + ch k: the argument of the next RK4 stage (dynamics.rk4_stage). */
void ambex_rk4_stage(int n, const double *y, const double *k, double ch, double *out)
{
    int j;
    for (j = 0; j < n; ++j)
        out[j] = y[j] + ch * k[j];
}

/* y += h/6 (k1 + 2 k2 + 2 k3 + k4) in place; 0 if the result is not finite (dynamics.rk4_combine). */
int ambex_rk4_combine(int n, double *y, const double *k1, const double *k2, const double *k3, const double *k4,
                      double h)
{
    int j, finite = 1;
    for (j = 0; j < n; ++j) {
        y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        if (!isfinite(y[j]))
            finite = 0;
    }
    return finite;
}

/* ---------------------------------------------------------------- the 4-DOF plant (eqs. 18-21) */

/* The unbalance force F_u (cos wt, sin wt) of eqs. (18)-(19). Without unbalance (the paper's case) the
 * terms are zeros and their sine and cosine are not computed: adding a zero of either sign to the
 * other forces changes no nonzero value, so the results are the Python ones to the bit. */
static void unbalance(const AmbexPlantMasses *m, double wt, double *ux, double *uy)
{
    if (m->unbalance_force_n == 0.0) {
        *ux = *uy = 0.0;
        return;
    }
    *ux = m->unbalance_force_n * cos(wt);
    *uy = m->unbalance_force_n * sin(wt);
}

/* dy/dt of eqs. (18)-(21) into dydt; returns (F_bx, F_by) (dynamics.derivatives_into). */
static void plant_derivatives(double t, const double *y, AmbexBearing *b, const AmbexPlantMasses *m, double fmx,
                              double fmy, double *dydt, double *fbx, double *fby)
{
    const double ms = m->shaft_mass_kg;
    const double mp = m->pedestal_mass_kg;
    double ux, uy;
    unbalance(m, b->shaft_speed_rad_s * t, &ux, &uy);
    ambex_contact_forces(t, y[0] - y[2], y[1] - y[3], b, fbx, fby);
    dydt[0] = y[4];
    dydt[1] = y[5];
    dydt[2] = y[6];
    dydt[3] = y[7];
    dydt[4] = (ux + fmx - m->bearing_damping * y[4] - *fbx) / ms;                                      /* (18) */
    dydt[5] = (uy - ms * m->gravity + fmy - m->bearing_damping * y[5] - *fby) / ms;                    /* (19) */
    dydt[6] = (*fbx - m->pedestal_damping * y[6] - m->pedestal_stiffness * y[2]) / mp;                   /* (20) */
    dydt[7] = (*fby - m->pedestal_damping * y[7] - m->pedestal_stiffness * y[3] - mp * m->gravity) / mp; /* (21) */
}

/* dynamics.advance with the external force held (the co-simulation case). */
int ambex_advance_plant(double *y, double t0, long n, double h, AmbexBearing *b, const AmbexPlantMasses *m,
                        double fmx, double fmy, double out[4])
{
    double k1[8], k2[8], k3[8], k4[8], tmp[8], y0[8], fbx, fby, t_end;
    long step;
    int j;
    for (j = 0; j < 8; ++j)
        y0[j] = y[j];
    for (step = 0; step < n; ++step) {
        const double t = t0 + (double)step * h;
        plant_derivatives(t, y, b, m, fmx, fmy, k1, &fbx, &fby);
        ambex_rk4_stage(8, y, k1, 0.5 * h, tmp);
        plant_derivatives(t + 0.5 * h, tmp, b, m, fmx, fmy, k2, &fbx, &fby);
        ambex_rk4_stage(8, y, k2, 0.5 * h, tmp);
        plant_derivatives(t + 0.5 * h, tmp, b, m, fmx, fmy, k3, &fbx, &fby);
        ambex_rk4_stage(8, y, k3, h, tmp);
        plant_derivatives(t + h, tmp, b, m, fmx, fmy, k4, &fbx, &fby);
        if (!ambex_rk4_combine(8, y, k1, k2, k3, k4, h)) {
            for (j = 0; j < 8; ++j)
                y[j] = y0[j];  /* leave the caller's state as it was */
            return 1;
        }
    }
    t_end = t0 + (double)n * h;
    plant_derivatives(t_end, y, b, m, fmx, fmy, k1, &fbx, &fby);
    out[0] = k1[6];
    out[1] = k1[7];
    out[2] = fbx;
    out[3] = fby;
    return 0;
}

/* ---------------------------------------------------------------- the plant cut at the bearing */

/* (x_p, y_p) at t from the motion at t0 (split.pedestal_position). */
static void pedestal_position(double t, double t0, const double *motion, double linear, double *xp, double *yp)
{
    const double tau = (t - t0) * linear;
    *xp = motion[0] + motion[2] * tau;
    *yp = motion[1] + motion[3] * tau;
}

/* d/dt [x_s, y_s, vx_s, vy_s] of eqs. (18)-(19) against the given pedestal motion
 * (split.shaft_derivatives_into). */
static void shaft_derivatives(double t, const double *y, double t0, const double *motion, double linear,
                              AmbexBearing *b, const AmbexPlantMasses *m, double fmx, double fmy, double *dydt,
                              double *fbx, double *fby)
{
    double xp, yp;
    const double ms = m->shaft_mass_kg;
    double ux, uy;
    unbalance(m, b->shaft_speed_rad_s * t, &ux, &uy);
    pedestal_position(t, t0, motion, linear, &xp, &yp);
    ambex_contact_forces(t, y[0] - xp, y[1] - yp, b, fbx, fby);
    dydt[0] = y[2];
    dydt[1] = y[3];
    dydt[2] = (ux + fmx - m->bearing_damping * y[2] - *fbx) / ms;                                      /* (18) */
    dydt[3] = (uy - ms * m->gravity + fmy - m->bearing_damping * y[3] - *fby) / ms;                    /* (19) */
}

/* split.advance_shaft */
int ambex_advance_shaft(double *y, double t0, long n, double h, AmbexBearing *b, const AmbexPlantMasses *m,
                        const double motion[4], double linear, double fmx, double fmy, double out[4])
{
    double k1[4], k2[4], k3[4], k4[4], tmp[4], y0[4], fbx, fby, t_end, xp, yp;
    long step;
    int j;
    for (j = 0; j < 4; ++j)
        y0[j] = y[j];
    for (step = 0; step < n; ++step) {
        const double t = t0 + (double)step * h;
        shaft_derivatives(t, y, t0, motion, linear, b, m, fmx, fmy, k1, &fbx, &fby);
        ambex_rk4_stage(4, y, k1, 0.5 * h, tmp);
        shaft_derivatives(t + 0.5 * h, tmp, t0, motion, linear, b, m, fmx, fmy, k2, &fbx, &fby);
        ambex_rk4_stage(4, y, k2, 0.5 * h, tmp);
        shaft_derivatives(t + 0.5 * h, tmp, t0, motion, linear, b, m, fmx, fmy, k3, &fbx, &fby);
        ambex_rk4_stage(4, y, k3, h, tmp);
        shaft_derivatives(t + h, tmp, t0, motion, linear, b, m, fmx, fmy, k4, &fbx, &fby);
        if (!ambex_rk4_combine(4, y, k1, k2, k3, k4, h)) {
            for (j = 0; j < 4; ++j)
                y[j] = y0[j];
            return 1;
        }
    }
    t_end = t0 + (double)n * h;
    shaft_derivatives(t_end, y, t0, motion, linear, b, m, fmx, fmy, k1, &fbx, &fby);
    pedestal_position(t_end, t0, motion, linear, &xp, &yp);
    out[0] = fbx;
    out[1] = fby;
    out[2] = xp;
    out[3] = yp;
    return 0;
}

/* (F_bx, F_by) for the shaft state ys and the pedestal at (xp, yp) at time t (split.shaft_contact). */
void ambex_shaft_contact(double t, const double *ys, double xp, double yp, AmbexBearing *b, double *fx, double *fy)
{
    ambex_contact_forces(t, ys[0] - xp, ys[1] - yp, b, fx, fy);
}

/* d/dt [x_p, y_p, vx_p, vy_p] of eqs. (20)-(21) (split.pedestal_derivatives_into). */
static void pedestal_derivatives(const double *y, const AmbexPlantMasses *m, double fbx, double fby, double *dydt)
{
    const double mp = m->pedestal_mass_kg;
    dydt[0] = y[2];
    dydt[1] = y[3];
    dydt[2] = (fbx - m->pedestal_damping * y[2] - m->pedestal_stiffness * y[0]) / mp;
    dydt[3] = (fby - m->pedestal_damping * y[3] - m->pedestal_stiffness * y[1] - mp * m->gravity) / mp;
}

/* (a_x_p, a_y_p) of eqs. (20)-(21) (split.pedestal_acceleration). */
void ambex_pedestal_acceleration(const double *y, const AmbexPlantMasses *m, double fbx, double fby, double *ax,
                                 double *ay)
{
    const double mp = m->pedestal_mass_kg;
    *ax = (fbx - m->pedestal_damping * y[2] - m->pedestal_stiffness * y[0]) / mp;
    *ay = (fby - m->pedestal_damping * y[3] - m->pedestal_stiffness * y[1] - mp * m->gravity) / mp;
}

/* split.advance_pedestal */
int ambex_advance_pedestal(double *y, long n, double h, const AmbexPlantMasses *m, double fbx, double fby)
{
    double k1[4], k2[4], k3[4], k4[4], tmp[4], y0[4];
    long step;
    int j;
    for (j = 0; j < 4; ++j)
        y0[j] = y[j];
    for (step = 0; step < n; ++step) {
        pedestal_derivatives(y, m, fbx, fby, k1);
        ambex_rk4_stage(4, y, k1, 0.5 * h, tmp);
        pedestal_derivatives(tmp, m, fbx, fby, k2);
        ambex_rk4_stage(4, y, k2, 0.5 * h, tmp);
        pedestal_derivatives(tmp, m, fbx, fby, k3);
        ambex_rk4_stage(4, y, k3, h, tmp);
        pedestal_derivatives(tmp, m, fbx, fby, k4);
        if (!ambex_rk4_combine(4, y, k1, k2, k3, k4, h)) {
            for (j = 0; j < 4; ++j)
                y[j] = y0[j];
            return 1;
        }
    }
    return 0;
}

/* RK4's growth factor per step for dy/dt = lambda y, z = lambda h: the Taylor polynomial of exp(z) to z^4. */
static double complex rk4_amplification(double complex z)
{
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)));
}

/* The modes are lambda = (-c +- sqrt(c^2 - 4 m k)) / (2 m); an overdamped mode (c^2 >> 4 m k) has lambda ~ -c/m,
 * so the bound tends to 2.785 m/c, an undamped one to 2 sqrt(2) sqrt(m/k). */
double ambex_rk4_stable_step(double mass_kg, double stiffness_n_per_m, double damping_n_s_per_m)
{
    const double complex root = csqrt(damping_n_s_per_m * damping_n_s_per_m - 4.0 * mass_kg * stiffness_n_per_m +
                                      0.0 * I);
    const double complex all[2] = {(-damping_n_s_per_m + root) / (2.0 * mass_kg),
                                   (-damping_n_s_per_m - root) / (2.0 * mass_kg)};
    double complex modes[2];
    double lo = 0.0, hi, fastest = 0.0;
    int n = 0, i, k;
    for (i = 0; i < 2; ++i)
        if (cabs(all[i]) > 0.0)
            modes[n++] = all[i];
    if (n == 0)
        return INFINITY;
    for (i = 0; i < n; ++i)
        if (cabs(modes[i]) > fastest)
            fastest = cabs(modes[i]);
    hi = 4.0 / fastest; /* beyond |z| = 3 RK4 is unstable in every direction */
    for (k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        int stable = 1;
        for (i = 0; i < n; ++i)
            if (!(cabs(rk4_amplification(modes[i] * mid)) <= 1.0 + 1e-12))
                stable = 0;
        if (stable)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}
