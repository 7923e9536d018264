/* QuarterVehicle: a vertical quarter vehicle for co-simulation with WheelRailTrack.
 *
 * Sprung mass M_s on a primary suspension (k, c) on the unsprung mass M_u, positive
 * DOWNWARD (wheelrail_ros/vehicle.py). The suspension force on the wheel is
 *   F_s = M_s g + k (z_s - z_u) + c (v_s - v_u).
 * Coupling 0 (displacement): state z_s, v_s, z_u, v_u; input the contact force P;
 *   outputs z_u, v_u.
 * Coupling 1 (wheel inside the track): state z_s, v_s; inputs z_u, v_u; output the
 *   load on the wheel P0 = M_u g + F_s (direct feedthrough of z_u, v_u).
 * Each doStep(h) integrates exactly with the inputs held (zero-order hold): the
 * augmented system [[A, B], [0, 0]] h is exponentiated by a [6/6] Pade approximant with
 * scaling and squaring (any h; the matrices are cached for the last h).
 * No FMI types here; fmi2.c maps the FMI API onto these functions.
 */
#ifndef QV_VEHICLE_H
#define QV_VEHICLE_H

#include <stdint.h>

typedef enum { QV_OK = 0, QV_WARNING = 1, QV_DISCARD = 2, QV_ERROR = 3, QV_FATAL = 4 } QVStatus;
typedef enum { QV_INSTANTIATED, QV_INITIALIZATION, QV_STEPPING, QV_TERMINATED } QVMode;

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
    VR_INITIAL_DISPLACEMENT = 25,
    VR_COUPLING = 40             /* enumeration parameter */
};

#define QV_MAX 6 /* augmented system size: 4 states + 2 inputs (coupling 0) */

typedef void (*QVLogger)(void *env, QVStatus status, const char *category, const char *message);

typedef struct {
    QVMode mode;
    double start_time, time;
    double ms, mu, k, c, g, z0;
    int coupling;
    double x[4];                  /* z_s, v_s, z_u, v_u (coupling 1: z_s, v_s) */
    double p_in, zu_in, vu_in;    /* inputs */
    double h_cached;              /* step of the cached hold matrices (0: none) */
    double F[4][4], G[4][3];
    QVLogger logger;
    void *log_env;
    int logging_on;
} QVModel;

void qv_expm(int n, const double *a, double *e); /* e = expm(a), n x n row-major, n <= QV_MAX */

QVModel *qv_new(QVLogger logger, void *log_env, int logging_on);
void qv_free(QVModel *m);
void qv_set_defaults(QVModel *m);
void qv_log(const QVModel *m, QVStatus status, const char *category, const char *message);
QVStatus qv_setup(QVModel *m, double start_time);
QVStatus qv_enter_initialization(QVModel *m);
QVStatus qv_exit_initialization(QVModel *m);
QVStatus qv_do_step(QVModel *m, double current_time, double h);
QVStatus qv_get_real(QVModel *m, uint32_t vr, double *value);
QVStatus qv_set_real(QVModel *m, uint32_t vr, double value);
QVStatus qv_get_integer(QVModel *m, uint32_t vr, int *value);
QVStatus qv_set_integer(QVModel *m, uint32_t vr, int value);

#endif
