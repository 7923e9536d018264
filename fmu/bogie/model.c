/* BogieVehicle: a vertical bogie (two wheels, a frame with bounce and pitch) for
 * co-simulation with the two-wheel WheelRailTrack.
 *
 * What rides on one rail, positive DOWNWARD (wheelrail_ros/model/bogie.py): the frame
 * (mass M_f, pitch inertia J; bounce z_b, pitch theta nose down), a primary suspension
 * (k, c) per wheel, the wheels (M_u each) 0 (leading) and 1 (trailing, L behind), and
 * the car body's constant load Q on the frame's centre. With e_0 = L/2, e_1 = -L/2,
 *   F_i = F_0 + k (z_b + e_i theta - z_u,i) + c (v_b + e_i omega - v_u,i),
 *   F_0 = (M_f g + Q) / 2.
 * Coupling 0 (displacement): state z_b, v_b, theta, omega, z_u,0, v_u,0, z_u,1, v_u,1;
 *   inputs the contact forces P_i; outputs z_u,i, v_u,i.
 * Coupling 1 (wheels inside the track): state z_b, v_b, theta, omega; inputs z_u,i, v_u,i;
 *   outputs the loads on the wheels M_u g + F_i (direct feedthrough of the inputs).
 * Each doStep(h) integrates exactly with the inputs held: the augmented system
 * [[A, B], [0, 0]] h is exponentiated by a [6/6] Pade approximant with scaling and
 * squaring (any h; the matrices are cached for the last h), as fmu/vehicle/model.c.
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
    VR_CONTACT_FORCE_0 = 0,        /* inputs, coupling 0 */
    VR_CONTACT_FORCE_1 = 1,
    VR_WHEEL_DISPLACEMENT_IN_0 = 2, /* inputs, coupling 1 */
    VR_WHEEL_VELOCITY_IN_0 = 3,
    VR_WHEEL_DISPLACEMENT_IN_1 = 4,
    VR_WHEEL_VELOCITY_IN_1 = 5,
    VR_WHEEL_DISPLACEMENT_0 = 10,  /* outputs */
    VR_WHEEL_VELOCITY_0 = 11,
    VR_WHEEL_DISPLACEMENT_1 = 12,
    VR_WHEEL_VELOCITY_1 = 13,
    VR_WHEEL_LOAD_0 = 14,          /* M_u g + F_i */
    VR_WHEEL_LOAD_1 = 15,
    VR_FRAME_DISPLACEMENT = 16,
    VR_FRAME_VELOCITY = 17,
    VR_FRAME_PITCH = 18,
    VR_FRAME_PITCH_RATE = 19,
    VR_FRAME_MASS = 20,            /* parameters */
    VR_FRAME_PITCH_INERTIA = 21,
    VR_WHEELBASE = 22,
    VR_UNSPRUNG_MASS = 23,
    VR_STIFFNESS = 24,
    VR_DAMPING = 25,
    VR_BODY_LOAD = 26,
    VR_GRAVITY = 27,
    VR_INITIAL_DISPLACEMENT_0 = 28,
    VR_INITIAL_DISPLACEMENT_1 = 29,
    VR_INITIAL_VELOCITY_0 = 30,
    VR_INITIAL_VELOCITY_1 = 31
    /* VR_COUPLING = 40, VR_WHEEL_INSIDE = 51: vehicle_fmu.h */
};

#define BG_NP 12 /* real parameters */
#define BG_MAX 11 /* augmented system size: 8 states + 3 inputs (coupling 0) */

/* Everything that changes, without pointers: the FMU state is these bytes. */
typedef struct {
    Mode mode;
    double start_time, time;
    double p[BG_NP]; /* the parameters, in value-reference order from VR_FRAME_MASS */
    int coupling;
    double x[8];    /* z_b, v_b, theta, omega, z_u,0, v_u,0, z_u,1, v_u,1 (coupling 1: 4) */
    double p_in[2]; /* inputs of coupling 0: P_0, P_1 */
    double w_in[4]; /* inputs of coupling 1: z_u,0, v_u,0, z_u,1, v_u,1 */
    double h_cached; /* step of the cached hold matrices (0: none) */
    double F[8][8], G[8][5];
} BGState;

#define VEHICLE_STATE BGState /* struct Model's state, in vehicle_fmu.h */
#include "vehicle_fmu.h"

enum { P_MF, P_J, P_L, P_MU, P_K, P_C, P_Q, P_G, P_Z0, P_Z1, P_V0, P_V1 };

/* ------------------------------------------------------------------ the model */

static double preload(const Model *m) { return 0.5 * (m->s.p[P_MF] * m->s.p[P_G] + m->s.p[P_Q]); }

static int n_states(const Model *m) { return m->s.coupling == 0 ? 8 : 4; }
static int n_inputs(const Model *m) { return m->s.coupling == 0 ? 3 : 5; }

/* The held input vector u of the hold map (coupling 0: 1, P_0, P_1; 1: 1, z_u,i, v_u,i). */
static void held_inputs(const Model *m, double *u) {
    u[0] = 1.0;
    if (m->s.coupling == 0)
        u[1] = m->s.p_in[0], u[2] = m->s.p_in[1];
    else
        memcpy(u + 1, m->s.w_in, sizeof m->s.w_in);
}

void model_reset(Model *m) {
    const double defaults[BG_NP] = {
        BG_DEFAULT_FRAME_MASS, BG_DEFAULT_FRAME_PITCH_INERTIA, BG_DEFAULT_WHEELBASE,
        BG_DEFAULT_UNSPRUNG_MASS, BG_DEFAULT_STIFFNESS, BG_DEFAULT_DAMPING,
        BG_DEFAULT_BODY_LOAD, BG_DEFAULT_GRAVITY, 0.0, 0.0, 0.0, 0.0};
    m->s.mode = MODE_INSTANTIATED;
    m->s.start_time = m->s.time = 0.0;
    memcpy(m->s.p, defaults, sizeof defaults);
    m->s.coupling = BG_DEFAULT_COUPLING;
    memset(m->s.x, 0, sizeof m->s.x);
    m->s.p_in[0] = m->s.p_in[1] = m->s.p[P_MU] * m->s.p[P_G] + preload(m);
    memset(m->s.w_in, 0, sizeof m->s.w_in);
    m->s.h_cached = 0.0;
}

static const char *const PARAMETER_NAMES[BG_NP] = {
    "frame_mass", "frame_pitch_inertia", "wheelbase", "unsprung_mass", "stiffness", "damping",
    "body_load", "gravity", "initial_displacement_0", "initial_displacement_1",
    "initial_velocity_0", "initial_velocity_1"};

/* The static equilibrium with the wheels at z0, z1: the frame sits on both, at rest; in
 * coupling 0 the wheels move with the track's initial velocities v0, v1 (a preloaded wheel
 * follows the static deflection line along the bay). */
static void static_state(Model *m) {
    double z0 = m->s.p[P_Z0], z1 = m->s.p[P_Z1];
    memset(m->s.x, 0, sizeof m->s.x);
    m->s.x[0] = 0.5 * (z0 + z1);
    m->s.x[2] = (z0 - z1) / m->s.p[P_L];
    if (m->s.coupling == 0)
        m->s.x[4] = z0, m->s.x[5] = m->s.p[P_V0], m->s.x[6] = z1, m->s.x[7] = m->s.p[P_V1];
}

Status model_exit_initialization(Model *m) {
    for (int i = 0; i < BG_NP; i++) {
        double v = m->s.p[i];
        int positive = i <= P_MU, signed_ok = i >= P_Z0;
        if (!isfinite(v) || (positive ? v <= 0.0 : (!signed_ok && v < 0.0))) {
            LOG_ERROR(m->sink, "%s = %g must be finite%s", PARAMETER_NAMES[i], v,
                      positive ? " and > 0" : signed_ok ? "" : " and >= 0");
            return STATUS_ERROR;
        }
    }
    static_state(m);
    m->s.h_cached = 0.0;
    m->s.mode = MODE_STEPPING;
    return STATUS_OK;
}

/* The hold matrices F, G over h: expm([[A, B], [0, 0]] h) (bogie.py system()). */
static void hold_matrices(Model *m, double h) {
    double a[BG_MAX * BG_MAX] = {0.0};
    double k = m->s.p[P_K], c = m->s.p[P_C], mu = m->s.p[P_MU], g = m->s.p[P_G];
    double inertia[2] = {m->s.p[P_MF], m->s.p[P_J]};
    double lever[2] = {0.5 * m->s.p[P_L], -0.5 * m->s.p[P_L]};
    int inside = m->s.coupling == 1, ns = n_states(m), ni = n_inputs(m), n = ns + ni;
#define A(i, j) a[(i) * n + (j)]
    A(0, 1) = A(2, 3) = 1.0;
    for (int w = 0; w < 2; w++) {
        double t[2] = {1.0, lever[w]}; /* the frame point above wheel w: t . (z_b, theta) */
        for (int r = 0; r < 2; r++) {
            int row = 2 * r + 1;
            for (int s = 0; s < 2; s++) {
                A(row, 2 * s) -= k * t[r] * t[s] / inertia[r];
                A(row, 2 * s + 1) -= c * t[r] * t[s] / inertia[r];
            }
            if (inside) { /* inputs z_u,w and v_u,w at columns ns + 1 + 2 w, ns + 2 + 2 w */
                A(row, ns + 1 + 2 * w) += k * t[r] / inertia[r];
                A(row, ns + 2 + 2 * w) += c * t[r] / inertia[r];
            } else {
                A(row, 4 + 2 * w) += k * t[r] / inertia[r];
                A(row, 5 + 2 * w) += c * t[r] / inertia[r];
            }
        }
        if (!inside) {
            int zi = 4 + 2 * w, vi = 5 + 2 * w;
            A(zi, vi) = 1.0;
            for (int s = 0; s < 2; s++) {
                A(vi, 2 * s) += k * t[s] / mu;
                A(vi, 2 * s + 1) += c * t[s] / mu;
            }
            A(vi, zi) -= k / mu;
            A(vi, vi) -= c / mu;
            A(vi, ns) = g + preload(m) / mu; /* u = (1, P_0, P_1) */
            A(vi, ns + 1 + w) = -1.0 / mu;
        }
    }
#undef A
    hold_matrices_of(ns, ni, a, h, &m->s.F[0][0], 8, &m->s.G[0][0], 5);
    m->s.h_cached = h;
}

Status model_do_step(Model *m, double current_time, double h) {
    int ns = n_states(m), ni = n_inputs(m);
    double u[5];
    held_inputs(m, u);
    Status st = check_step(m, current_time, h, u, ni);
    if (st != STATUS_OK) return st;
    if (h != m->s.h_cached) hold_matrices(m, h);
    hold_advance(m, ns, ni, &m->s.F[0][0], 8, &m->s.G[0][0], 5, m->s.x, u, current_time, h);
    return STATUS_OK;
}

/* The wheel's displacement and velocity: the state (coupling 0) or the inputs (1). */
static void wheel(const Model *m, int w, double *z, double *v) {
    if (m->s.coupling == 0) {
        *z = m->s.x[4 + 2 * w], *v = m->s.x[5 + 2 * w];
    } else {
        *z = m->s.w_in[2 * w], *v = m->s.w_in[2 * w + 1];
    }
}

static double wheel_load(const Model *m, int w) {
    double lever = w == 0 ? 0.5 * m->s.p[P_L] : -0.5 * m->s.p[P_L], z, v;
    wheel(m, w, &z, &v);
    return m->s.p[P_MU] * m->s.p[P_G] + (preload(m) + m->s.p[P_K] * (m->s.x[0] + lever * m->s.x[2] - z)
                                          + m->s.p[P_C] * (m->s.x[1] + lever * m->s.x[3] - v));
}

Status model_get_float64(Model *m, uint32_t vr, double *value) {
    if (vehicle_in_setup(m))
        static_state(m); /* the outputs are valid before stepping: the equilibrium at rest */
    double z, v;
    switch (vr) {
    case VR_CONTACT_FORCE_0: case VR_CONTACT_FORCE_1:
        *value = m->s.p_in[vr - VR_CONTACT_FORCE_0];
        return STATUS_OK;
    case VR_WHEEL_DISPLACEMENT_IN_0: case VR_WHEEL_VELOCITY_IN_0:
    case VR_WHEEL_DISPLACEMENT_IN_1: case VR_WHEEL_VELOCITY_IN_1:
        *value = m->s.w_in[vr - VR_WHEEL_DISPLACEMENT_IN_0];
        return STATUS_OK;
    case VR_WHEEL_DISPLACEMENT_0: case VR_WHEEL_VELOCITY_0:
    case VR_WHEEL_DISPLACEMENT_1: case VR_WHEEL_VELOCITY_1:
        wheel(m, (int)(vr - VR_WHEEL_DISPLACEMENT_0) / 2, &z, &v);
        *value = (vr - VR_WHEEL_DISPLACEMENT_0) % 2 ? v : z;
        return STATUS_OK;
    case VR_WHEEL_LOAD_0: case VR_WHEEL_LOAD_1:
        *value = wheel_load(m, (int)(vr - VR_WHEEL_LOAD_0));
        return STATUS_OK;
    case VR_FRAME_DISPLACEMENT: case VR_FRAME_VELOCITY: case VR_FRAME_PITCH: case VR_FRAME_PITCH_RATE:
        *value = m->s.x[vr - VR_FRAME_DISPLACEMENT];
        return STATUS_OK;
    default:
        if (vr >= VR_FRAME_MASS && vr < VR_FRAME_MASS + BG_NP) {
            *value = m->s.p[vr - VR_FRAME_MASS];
            return STATUS_OK;
        }
        LOG_ERROR(m->sink, "getReal: no such variable (value reference %u)", vr);
        return STATUS_ERROR;
    }
}

Status model_set_float64(Model *m, uint32_t vr, double value) {
    static const char *const inputs[] = {"wheel_0.contact_force", "wheel_1.contact_force",
        "wheel_0.wheel_displacement_in", "wheel_0.wheel_velocity_in", "wheel_1.wheel_displacement_in",
        "wheel_1.wheel_velocity_in"};
    if (vr <= VR_CONTACT_FORCE_1) {
        m->s.p_in[vr] = value;
        return input_range(m, inputs[vr], value, 0.0, BG_MAX_CONTACT_FORCE);
    }
    if (vr <= VR_WHEEL_VELOCITY_IN_1) {
        m->s.w_in[vr - VR_WHEEL_DISPLACEMENT_IN_0] = value;
        double lim = (vr - VR_WHEEL_DISPLACEMENT_IN_0) % 2 ? BG_MAX_WHEEL_VELOCITY : BG_MAX_DISPLACEMENT;
        return input_range(m, inputs[vr], value, -lim, lim);
    }
    if (vr < VR_FRAME_MASS || vr >= VR_FRAME_MASS + BG_NP) {
        LOG_ERROR(m->sink, "setReal: no such variable or not settable (value reference %u)", vr);
        return STATUS_ERROR;
    }
    Status st = fixed_parameter(m, PARAMETER_NAMES[vr - VR_FRAME_MASS]);
    if (st == STATUS_OK) m->s.p[vr - VR_FRAME_MASS] = value;
    return st;
}

VariableType model_variable_type(uint32_t vr) {
    if (vr <= VR_WHEEL_VELOCITY_IN_1 || (vr >= VR_WHEEL_DISPLACEMENT_0 && vr < VR_FRAME_MASS + BG_NP))
        return TYPE_FLOAT64;
    if (vr == VR_COUPLING) return TYPE_ENUMERATION;
    if (vr == VR_WHEEL_INSIDE) return TYPE_BOOLEAN;
    return TYPE_NONE;
}
