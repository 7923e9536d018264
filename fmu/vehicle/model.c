/* QuarterVehicle: a vertical quarter vehicle for co-simulation with WheelRailTrack.
 *
 * Sprung mass M_s on a primary suspension (k, c) on the unsprung mass M_u, positive
 * DOWNWARD (wheelrail_ros/model/vehicle.py). The suspension force on the wheel is
 *   F_s = M_s g + k (z_s - z_u) + c (v_s - v_u).
 * Coupling 0 (displacement): state z_s, v_s, z_u, v_u; input the contact force P;
 *   outputs z_u, v_u.
 * Coupling 1 (wheel inside the track): state z_s, v_s; inputs z_u, v_u; output the
 *   load on the wheel P0 = M_u g + F_s (direct feedthrough of z_u, v_u).
 * Each doStep(h) integrates exactly with the inputs held (zero-order hold): the
 * augmented system [[A, B], [0, 0]] h is exponentiated by a [6/6] Pade approximant with
 * scaling and squaring (any h; the matrices are cached for the last h).
 * The model behind the common FMI glue (fmu/src, model.h), with what the vehicle FMUs
 * share in fmu/src/vehicle_fmu.h.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "model.h"

/* Value references (the modelDescription template uses the same numbers). */
enum {
    VR_CONTACT_FORCE = 0,        /* input, coupling 0 */
    VR_WHEEL_DISPLACEMENT_IN = 1, /* input, coupling 1 */
    VR_WHEEL_VELOCITY_IN = 2,     /* input, coupling 1 */
    VR_WHEEL_DISPLACEMENT = 10,   /* output */
    VR_WHEEL_VELOCITY = 11,       /* output */
    VR_WHEEL_LOAD = 12,           /* output: M_u g + F_s */
    VR_SPRUNG_DISPLACEMENT = 13,  /* output */
    VR_SPRUNG_VELOCITY = 14,      /* output */
    VR_SPRUNG_MASS = 20,          /* parameters */
    VR_UNSPRUNG_MASS = 21,
    VR_STIFFNESS = 22,
    VR_DAMPING = 23,
    VR_GRAVITY = 24,
    VR_INITIAL_DISPLACEMENT = 25
    /* VR_COUPLING = 40, VR_WHEEL_INSIDE = 51: vehicle_fmu.h */
};

#define QV_MAX 6 /* augmented system size: 4 states + 2 inputs (coupling 0) */

/* Everything that changes, without pointers: the FMU state is these bytes. */
typedef struct {
    Mode mode;
    double start_time, time;
    double ms, mu, k, c, g, z0;
    int coupling;
    double x[4];                  /* z_s, v_s, z_u, v_u (coupling 1: z_s, v_s) */
    double p_in, zu_in, vu_in;    /* inputs */
    double h_cached;              /* step of the cached hold matrices (0: none) */
    double F[4][4], G[4][3];
} QVState;

#define VEHICLE_STATE QVState /* struct Model's state, in vehicle_fmu.h */
#include "vehicle_fmu.h"

/* ------------------------------------------------------------------ the model */

/* The real parameters, in value-reference order from VR_SPRUNG_MASS. */
static const char *const PARAMETER_NAMES[] = {"sprung_mass", "unsprung_mass", "stiffness",
                                              "damping", "gravity", "initial_displacement"};

void model_reset(Model *m) {
    m->s.mode = MODE_INSTANTIATED;
    m->s.start_time = m->s.time = 0.0;
    m->s.ms = QV_DEFAULT_SPRUNG_MASS;
    m->s.mu = QV_DEFAULT_UNSPRUNG_MASS;
    m->s.k = QV_DEFAULT_STIFFNESS;
    m->s.c = QV_DEFAULT_DAMPING;
    m->s.g = QV_DEFAULT_GRAVITY;
    m->s.z0 = 0.0;
    m->s.coupling = QV_DEFAULT_COUPLING;
    memset(m->s.x, 0, sizeof m->s.x);
    m->s.p_in = (m->s.ms + m->s.mu) * m->s.g;
    m->s.zu_in = m->s.vu_in = 0.0;
    m->s.h_cached = 0.0;
}

Status model_exit_initialization(Model *m) {
    const double v[] = {m->s.ms, m->s.mu, m->s.k, m->s.c, m->s.g, m->s.z0};
    for (int i = 0; i < 6; i++)
        if (!isfinite(v[i]) || (i < 2 ? v[i] <= 0.0 : (i < 5 && v[i] < 0.0))) {
            LOG_ERROR(m->sink, "%s = %g must be finite and %s", PARAMETER_NAMES[i], v[i],
                      i < 2 ? "> 0" : ">= 0");
            return STATUS_ERROR;
        }
    /* static equilibrium at rest with the wheel at z0: z_s = z_u = z0 */
    m->s.x[0] = m->s.z0;
    m->s.x[1] = 0.0;
    m->s.x[2] = m->s.coupling == 0 ? m->s.z0 : 0.0;
    m->s.x[3] = 0.0;
    m->s.h_cached = 0.0;
    m->s.mode = MODE_STEPPING;
    return STATUS_OK;
}

/* The hold matrices F, G over h: expm([[A, B], [0, 0]] h) (vehicle.py _system). */
static void hold_matrices(Model *m, double h) {
    double a[QV_MAX * QV_MAX] = {0.0};
    double ms = m->s.ms, mu = m->s.mu, k = m->s.k, c = m->s.c, g = m->s.g;
    int ns = m->s.coupling == 0 ? 4 : 2, ni = m->s.coupling == 0 ? 2 : 3, n = ns + ni;
#define A(i, j) a[(i) * n + (j)]
    if (m->s.coupling == 0) {
        A(0, 1) = 1.0;
        A(1, 0) = -k / ms, A(1, 1) = -c / ms, A(1, 2) = k / ms, A(1, 3) = c / ms;
        A(2, 3) = 1.0;
        A(3, 0) = k / mu, A(3, 1) = c / mu, A(3, 2) = -k / mu, A(3, 3) = -c / mu;
        A(3, 4) = g * (1.0 + ms / mu), A(3, 5) = -1.0 / mu; /* u = (1, P) */
    } else {
        A(0, 1) = 1.0;
        A(1, 0) = -k / ms, A(1, 1) = -c / ms;
        A(1, 3) = k / ms, A(1, 4) = c / ms; /* u = (1, z_u, v_u) */
    }
#undef A
    hold_matrices_of(ns, ni, a, h, &m->s.F[0][0], 4, &m->s.G[0][0], 3);
    m->s.h_cached = h;
}

Status model_do_step(Model *m, double current_time, double h) {
    int ns = m->s.coupling == 0 ? 4 : 2, ni = m->s.coupling == 0 ? 2 : 3;
    double u[3];
    if (m->s.coupling == 0)
        u[0] = 1.0, u[1] = m->s.p_in, u[2] = 0.0;
    else
        u[0] = 1.0, u[1] = m->s.zu_in, u[2] = m->s.vu_in;
    Status st = check_step(m, current_time, h, u, ni);
    if (st != STATUS_OK) return st;
    if (h != m->s.h_cached) hold_matrices(m, h);
    hold_advance(m, ns, ni, &m->s.F[0][0], 4, &m->s.G[0][0], 3, m->s.x, u, current_time, h);
    return STATUS_OK;
}

/* M_u g + F_s, F_s = M_s g + k (z_s - z_u) + c (v_s - v_u). */
static double wheel_load(const Model *m, double zs, double vs, double zu, double vu) {
    return m->s.mu * m->s.g + (m->s.ms * m->s.g + m->s.k * (zs - zu) + m->s.c * (vs - vu));
}

Status model_get_float64(Model *m, uint32_t vr, double *value) {
    int init = vehicle_in_setup(m);
    double zs = init ? m->s.z0 : m->s.x[0], vs = init ? 0.0 : m->s.x[1];
    switch (vr) {
    case VR_CONTACT_FORCE: *value = m->s.p_in; return STATUS_OK;
    case VR_WHEEL_DISPLACEMENT_IN: *value = m->s.zu_in; return STATUS_OK;
    case VR_WHEEL_VELOCITY_IN: *value = m->s.vu_in; return STATUS_OK;
    case VR_WHEEL_DISPLACEMENT:
        *value = m->s.coupling == 1 ? m->s.zu_in : (init ? m->s.z0 : m->s.x[2]);
        return STATUS_OK;
    case VR_WHEEL_VELOCITY:
        *value = m->s.coupling == 1 ? m->s.vu_in : (init ? 0.0 : m->s.x[3]);
        return STATUS_OK;
    case VR_WHEEL_LOAD:
        if (m->s.coupling == 1)
            *value = wheel_load(m, zs, vs, m->s.zu_in, m->s.vu_in);
        else
            *value = wheel_load(m, zs, vs, init ? m->s.z0 : m->s.x[2], init ? 0.0 : m->s.x[3]);
        return STATUS_OK;
    case VR_SPRUNG_DISPLACEMENT: *value = zs; return STATUS_OK;
    case VR_SPRUNG_VELOCITY: *value = vs; return STATUS_OK;
    case VR_SPRUNG_MASS: *value = m->s.ms; return STATUS_OK;
    case VR_UNSPRUNG_MASS: *value = m->s.mu; return STATUS_OK;
    case VR_STIFFNESS: *value = m->s.k; return STATUS_OK;
    case VR_DAMPING: *value = m->s.c; return STATUS_OK;
    case VR_GRAVITY: *value = m->s.g; return STATUS_OK;
    case VR_INITIAL_DISPLACEMENT: *value = m->s.z0; return STATUS_OK;
    default: LOG_ERROR(m->sink, "getReal: no such variable (value reference %u)", vr); return STATUS_ERROR;
    }
}

Status model_set_float64(Model *m, uint32_t vr, double value) {
    double *p = NULL;
    switch (vr) {
    case VR_CONTACT_FORCE:
        m->s.p_in = value;
        return input_range(m, "contact_force", value, 0.0, QV_MAX_CONTACT_FORCE);
    case VR_WHEEL_DISPLACEMENT_IN:
        m->s.zu_in = value;
        return input_range(m, "wheel_displacement_in", value, -QV_MAX_DISPLACEMENT,
                           QV_MAX_DISPLACEMENT);
    case VR_WHEEL_VELOCITY_IN:
        m->s.vu_in = value;
        return input_range(m, "wheel_velocity_in", value, -QV_MAX_WHEEL_VELOCITY,
                           QV_MAX_WHEEL_VELOCITY);
    case VR_SPRUNG_MASS: p = &m->s.ms; break;
    case VR_UNSPRUNG_MASS: p = &m->s.mu; break;
    case VR_STIFFNESS: p = &m->s.k; break;
    case VR_DAMPING: p = &m->s.c; break;
    case VR_GRAVITY: p = &m->s.g; break;
    case VR_INITIAL_DISPLACEMENT: p = &m->s.z0; break;
    default: LOG_ERROR(m->sink, "setReal: no such variable or not settable (value reference %u)", vr);
        return STATUS_ERROR;
    }
    Status st = fixed_parameter(m, PARAMETER_NAMES[vr - VR_SPRUNG_MASS]);
    if (st == STATUS_OK) *p = value;
    return st;
}

VariableType model_variable_type(uint32_t vr) {
    switch (vr) {
    case VR_CONTACT_FORCE: case VR_WHEEL_DISPLACEMENT_IN: case VR_WHEEL_VELOCITY_IN:
    case VR_WHEEL_DISPLACEMENT: case VR_WHEEL_VELOCITY: case VR_WHEEL_LOAD:
    case VR_SPRUNG_DISPLACEMENT: case VR_SPRUNG_VELOCITY: case VR_SPRUNG_MASS:
    case VR_UNSPRUNG_MASS: case VR_STIFFNESS: case VR_DAMPING: case VR_GRAVITY:
    case VR_INITIAL_DISPLACEMENT:
        return TYPE_FLOAT64;
    case VR_COUPLING: return TYPE_ENUMERATION;
    case VR_WHEEL_INSIDE: return TYPE_BOOLEAN;
    default: return TYPE_NONE;
    }
}
