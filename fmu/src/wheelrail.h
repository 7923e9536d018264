/* WheelRailTrack: wheel/rail vertical interaction on a Green matrix (Mazilu 2007, sec. 4).
 *
 * The model, independent of any FMI version: the resource file, the per-lag
 * convolution weights of eq. (40), the contact solve and the time step, the
 * variables by value reference, and the state snapshots. fmi2.c (and fmi3.c)
 * map the FMI API onto these functions.
 *
 * A straight port of wheelrail_ros/stepper.py (_advance, _solve_contact,
 * convolution_weights, Stepper.reset) with the same operation order. SI units;
 * every displacement and the force are positive DOWNWARD, the irregularity z_r is
 * positive for a DIP of the rail surface: P = C_H [z_w - w - z_r]_+^(3/2).
 */
#ifndef WHEELRAIL_H
#define WHEELRAIL_H

#include <stddef.h>
#include <stdint.h>

#define WR_MAGIC "WRGM"
#define WR_VERSION 1u
#define WR_HASH_LEN 64        /* fixed-length ASCII field of the resource header */
#define WR_HEADER_SIZE 104    /* 4 + 3*4 + 3*8 + 64 bytes */
#define WR_MAX_ITERATIONS 60

/* Status codes; the values are those of fmi2Status and fmi3Status. */
typedef enum { WR_OK = 0, WR_WARNING = 1, WR_DISCARD = 2, WR_ERROR = 3, WR_FATAL = 4 } WRStatus;

typedef enum { WR_INSTANTIATED, WR_INITIALIZATION, WR_STEPPING, WR_TERMINATED } WRMode;

/* Value references: the modelDescription templates use the same numbers. */
enum {
    /* Real inputs */
    VR_IRREGULARITY = 0,
    VR_STATIC_LOAD = 1,
    VR_WHEEL_DISPLACEMENT = 2,
    /* Real outputs */
    VR_CONTACT_FORCE = 10,
    VR_WHEEL_DISPLACEMENT_OUT = 11,
    VR_RAIL_DISPLACEMENT = 12,
    VR_SLEEPER_DISPLACEMENT = 13,
    VR_POSITION = 14,
    VR_WHEEL_VELOCITY = 15,
    /* Real parameters */
    VR_WHEEL_MASS = 20,
    VR_HERTZ_CONSTANT = 21,
    VR_LINEAR_STIFFNESS = 22,
    VR_START_POSITION = 23,
    /* Real constants */
    VR_SPEED = 30,
    VR_DT = 31,
    VR_SPACING = 32,
    /* Integer / enumeration */
    VR_COUPLING = 40,
    VR_CONTACT_LAW = 41,
    VR_INITIAL_STATE = 42,
    VR_N_POSITIONS = 43,
    VR_N_LAGS = 44,
    /* Boolean */
    VR_CONTACT_LOSS = 50,
    /* String */
    VR_PROFILE_FILE = 60,
    VR_PARAMETER_HASH = 61
};

enum { WR_N_INPUTS = 3 };

typedef void (*WRLogger)(void *env, WRStatus status, const char *category, const char *message);

/* Everything that changes while stepping, without pointers: a snapshot is this
 * struct plus a copy of the force history. */
typedef struct {
    WRMode mode;
    double start_time;      /* s, of setupExperiment; time = start_time + step dt */
    int64_t step;           /* steps taken since t = 0 */
    int64_t head;           /* newest force is buf[head] (and buf[head + n_lags]) */
    int64_t row0;           /* matrix row of the start position */
    double z, v, p, p0, w;  /* wheel displacement, velocity, force, static load, rail */
    int contact_loss;       /* P = 0 at a sub-step of the last communication step */
    /* parameters */
    double mass, hertz, k_lin_param, start;
    int coupling, law, initial;
    /* derived at initialization (Stepper._params) */
    double k_lin, p_ref, d_ref;
    /* inputs and their first time derivatives (valid for the next doStep) */
    double u[WR_N_INPUTS], du[WR_N_INPUTS];
} WRState;

typedef struct {
    /* the resource */
    uint32_t n_rows, n_lags;
    double speed, dt, spacing;
    char hash[WR_HASH_LEN + 1];
    double *rail_w, *sleeper_w;   /* convolution weights, n_rows x n_lags, m/N */
    size_t split;                 /* rail lags below split are read as doubles, */
    float *rail_tail;             /* the rest from this float32 copy (or NULL) */
    double *buf;                  /* 2 n_lags force history, N */
    /* the optional profile, x (m) increasing, z_r (m) */
    char *profile_file;
    char *resource_dir;
    size_t n_profile;
    double *px, *pz;
    /* logging */
    WRLogger logger;
    void *log_env;
    int logging_on;
    WRState s;
} WRModel;

/* Snapshot for get/set FMU state and serialization. */
typedef struct {
    WRState s;
    uint32_t n_lags;
    double *buf;
} WRSnapshot;

/* -- kernel (stepper.py) ---------------------------------------------------------- */
void wr_convolution_weights(const double *green, double *weights, size_t n_rows, size_t n_lags,
                            double dt);
double wr_solve_contact(double free, double compliance, const WRState *s, int *iterations);

/* -- the instance ----------------------------------------------------------------- */
WRModel *wr_new(const char *resource_dir, const char *expected_guid, WRLogger logger,
                void *log_env, int logging_on);
void wr_free(WRModel *m);
void wr_log(const WRModel *m, WRStatus status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
void wr_set_defaults(WRModel *m);
WRStatus wr_setup(WRModel *m, double start_time);
WRStatus wr_enter_initialization(WRModel *m);
WRStatus wr_exit_initialization(WRModel *m);
WRStatus wr_do_step(WRModel *m, double current_time, double h);
WRStatus wr_terminate(WRModel *m);
WRStatus wr_reset(WRModel *m);

WRStatus wr_get_real(WRModel *m, uint32_t vr, double *value);
WRStatus wr_set_real(WRModel *m, uint32_t vr, double value);
WRStatus wr_set_real_derivative(WRModel *m, uint32_t vr, int order, double value);
WRStatus wr_get_integer(WRModel *m, uint32_t vr, int *value);
WRStatus wr_set_integer(WRModel *m, uint32_t vr, int value);
WRStatus wr_get_boolean(WRModel *m, uint32_t vr, int *value);
WRStatus wr_set_boolean(WRModel *m, uint32_t vr, int value);
WRStatus wr_get_string(WRModel *m, uint32_t vr, const char **value);
WRStatus wr_set_string(WRModel *m, uint32_t vr, const char *value);

WRSnapshot *wr_snapshot_new(const WRModel *m);
void wr_snapshot_take(const WRModel *m, WRSnapshot *snap);
WRStatus wr_snapshot_restore(WRModel *m, const WRSnapshot *snap);
void wr_snapshot_free(WRSnapshot *snap);
size_t wr_snapshot_size(const WRModel *m);
void wr_snapshot_serialize(const WRSnapshot *snap, char *bytes);
WRStatus wr_snapshot_deserialize(const WRModel *m, const char *bytes, size_t size,
                                 WRSnapshot *snap);

#endif
