/* WheelRailTrack: wheel/rail vertical interaction on a Green matrix (Mazilu 2007, sec. 4).
 *
 * The model behind the common FMI glue (fmu/src, model.h): the resource file, the
 * per-lag convolution weights of eq. (40), the contact solve and the time step, the
 * variables by value reference, and the state as bytes.
 *
 * A straight port of wheelrail_ros/model/stepper.py (_advance, _solve_contact,
 * convolution_weights, Stepper.reset) with the same operation order. SI units;
 * every displacement and the force are positive DOWNWARD, the irregularity z_r is
 * positive for a DIP of the rail surface: P = C_H [z_w - w - z_r]_+^(3/2).
 */

/* posix_memalign, madvise(MADV_HUGEPAGE), stat and pthreads are not C11: ask for them. */
#if defined(__linux__) && !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE
#endif
#if defined(__unix__) || defined(__APPLE__)
#define WR_POSIX 1
#include <pthread.h>
#include <sys/stat.h>
#else
#define WR_POSIX 0
#endif
#if defined(__linux__)
#include <sys/mman.h>
#endif
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "model.h"

#define WR_MAGIC "WRGM"
#define WR_VERSION 5u         /* the weight rows and the row provider's tables */
#ifndef WR_VARYING_SPEED
#define WR_VARYING_SPEED 0
#endif
#define WR_HASH_LEN 64        /* fixed-length ASCII field of the resource header */
#define WR_CRC_OFFSET 104     /* 4 + 3*4 + 3*8 + 64 bytes, then the CRC-32 and 4 bytes */
#define WR_HEADER_SIZE 112
#define WR_MAX_ITERATIONS 60

/* The number of wheels is fixed when the FMU is built (config.h); wheel i's variables
 * are the single wheel's value references + WR_WHEEL_STRIDE i (below 1000: FMI 3 time). */
#ifndef WR_N_WHEELS
#define WR_N_WHEELS 1
#endif
#define NW WR_N_WHEELS
#define WR_WHEEL_STRIDE 100u
#if NW < 1 || NW > 9
#error "WR_N_WHEELS must be 1 to 9"
#endif

/* Value references: the modelDescription templates use the same numbers. */
enum {
    /* Real inputs (per wheel) */
    VR_IRREGULARITY = 0,
    VR_STATIC_LOAD = 1,
    VR_WHEEL_DISPLACEMENT = 2,
    VR_SPEED_IN = 5, /* the speed input of a varying-speed FMU (shared) */
    /* Real outputs (per wheel, except the sleeper: one wheel only) */
    VR_CONTACT_FORCE = 10,
    VR_WHEEL_DISPLACEMENT_OUT = 11,
    VR_RAIL_DISPLACEMENT = 12,
    VR_SLEEPER_DISPLACEMENT = 13,
    VR_POSITION = 14,
    VR_WHEEL_VELOCITY = 15,
    VR_OFFSET = 16, /* constant, N > 1 only */
    /* Real parameters (per wheel, except the start position of the leading wheel) */
    VR_WHEEL_MASS = 20,
    VR_HERTZ_CONSTANT = 21,
    VR_LINEAR_STIFFNESS = 22,
    VR_START_POSITION = 23,
    /* Real constants */
    VR_SPEED = 30,
    VR_DT = 31,
    VR_SPACING = 32,
    VR_SPEED_MIN = 33, /* varying speed: the range */
    VR_SPEED_MAX = 34,
    /* Integer / enumeration */
    VR_COUPLING = 40,
    VR_CONTACT_LAW = 41,
    VR_INITIAL_STATE = 42,
    VR_N_POSITIONS = 43,
    VR_N_LAGS = 44,
    VR_SPEED_REJECTIONS = 45, /* varying speed: speed inputs refused */
    /* Boolean: the output (per wheel), and the enumerations again as Booleans (every
     * importer can set a Boolean; OSP libcosim ignores FMI 2 Enumeration variables) */
    VR_CONTACT_LOSS = 50,
    VR_WHEEL_INSIDE = 51,   /* coupling == 0 */
    VR_PRELOADED = 52,      /* initial_state == 1 */
    VR_LINEAR_CONTACT = 53, /* contact_law == 1 */
    /* String */
    VR_PROFILE_FILE = 60,
    VR_PARAMETER_HASH = 61
};

enum { WR_N_INPUTS = 3 };

/* Whether `kind` (a single-wheel value reference) exists once per wheel. */
static int per_wheel(uint32_t kind) {
    switch (kind) {
    case VR_IRREGULARITY: case VR_STATIC_LOAD: case VR_WHEEL_DISPLACEMENT:
    case VR_CONTACT_FORCE: case VR_WHEEL_DISPLACEMENT_OUT: case VR_RAIL_DISPLACEMENT:
    case VR_POSITION: case VR_WHEEL_VELOCITY: case VR_WHEEL_MASS: case VR_HERTZ_CONSTANT:
    case VR_LINEAR_STIFFNESS: case VR_CONTACT_LOSS:
        return 1;
    case VR_OFFSET: return NW > 1;
    default: return 0;
    }
}

/* Split a value reference into (wheel, kind); 0 if it names no variable of this FMU. */
static int decode(uint32_t vr, uint32_t *wheel, uint32_t *kind) {
    *wheel = vr / WR_WHEEL_STRIDE;
    *kind = vr % WR_WHEEL_STRIDE;
    if (*wheel >= NW) return 0;
    switch (*kind) {
    case VR_SLEEPER_DISPLACEMENT: return NW == 1 && !WR_VARYING_SPEED;
    case VR_OFFSET: return NW > 1;
    case VR_SPEED: return !WR_VARYING_SPEED;
    case VR_SPEED_IN: case VR_SPEED_MIN: case VR_SPEED_MAX: case VR_SPEED_REJECTIONS:
        return WR_VARYING_SPEED && *wheel == 0;
    default: return *wheel == 0 || per_wheel(*kind);
    }
}

/* Everything that changes while stepping, without pointers: a snapshot is this
 * struct plus a copy of the force histories and the past positions. Arrays are per wheel. */
typedef struct {
    Mode mode;
    double start_time;      /* s, of setupExperiment; time = start_time + step dt */
    int64_t step;           /* steps taken since t = 0 */
    int64_t head;           /* newest force of wheel i is buf_i[head] (and buf_i[head + n_lags]) */
    int64_t row0;           /* periodic rows: matrix row of the start position */
    int64_t xhead;          /* the leading contact point of this step is xs[xhead] */
    double v_lead;          /* the speed of the last step (the initial speed before), m/s */
    /* wheel displacement, velocity, force, static load, rail */
    double z[NW], v[NW], p[NW], p0[NW], w[NW];
    int contact_loss[NW];   /* P = 0 at a sub-step of the last communication step */
    /* parameters */
    double mass[NW], hertz[NW], k_lin_param[NW], start;
    int coupling, law, initial;
    /* derived at initialization (Stepper._params) */
    double k_lin[NW], p_ref[NW], d_ref[NW];
    /* inputs and their first time derivatives (valid for the next doStep) */
    double u[NW][WR_N_INPUTS], du[NW][WR_N_INPUTS];
    double speed_in, dspeed_in; /* the speed input (varying-speed FMU), m/s, and its slope */
    int64_t speed_rejections;   /* speed inputs outside the range, refused */
} WRState;

/* A stack of weight rows as model/_history.py's WeightRows: lag m of row r weighs
 * head[r][m] for m < split[r]; scale[r] body[r][m] (int16) or tail[r][m] (float32) for
 * split[r] <= m < n_lags - last_w; last[r][m - (n_lags - last_w)] after. Convolution
 * weights of eq. (40), m/N. "decimated" (dec = D > 1): the lags from split on are
 * sum_k c_k h[m - k D] plus the corrections in head and last, c_k = tail[r][k - first]
 * (k = first .. first + tail_w - 1) against Q_j = sum_i h[i] P_{j-i}, h = kernel. */
typedef struct {
    size_t n_rows, head_w, body_w, tail_w, last_w, kernel_w;
    int64_t dec, first;
    const double *head, *scale, *last, *kernel;
    const int16_t *body;
    const float *tail;
    const int64_t *split;
} Rows;

#define WR_MAX_SLOTS 64   /* term slots (lag ranges) of a row provider */
#define WR_MAX_BLOCKS 16  /* lag blocks of the varying-speed rows */
#define WR_MAX_SPEEDS 512 /* speeds of their grid */

/* Which rows each receiver/source pair takes per step (model/green_rows.py, speed_rows.py):
 * term slot l covers the lags lo[l] <= m < hi[l] with coefficient coef times row `row` of
 * the stack. kind 0: PeriodicRows (one speed, the pair tables of VehicleGreen: row
 * (n + shift) mod n_rows of matrix pair_index); kind 1: SpeedRows (matrices at the speeds
 * of a grid on a fixed position grid, bilinear in speed and position, per lag block at the
 * block's effective speed). */
typedef struct {
    int kind;
    uint32_t n_rows;                  /* rows per matrix: N_g, or N_p of the position grid */
    uint32_t n_slots, n_speeds, n_blocks;
    int64_t lo[WR_MAX_SLOTS], hi[WR_MAX_SLOTS];
    int64_t mid[WR_MAX_BLOCKS];       /* the lag whose effective speed a block takes */
    double speeds[WR_MAX_SPEEDS];     /* m/s, ascending */
    int64_t pair_index[NW][NW];       /* periodic: the matrix; speed: the Delta key; -1 */
    int64_t pair_shift[NW][NW];       /* periodic: the row shift */
} Provider;

typedef struct {
    int64_t row[NW][NW][WR_MAX_SLOTS];
    double coef[NW][NW][WR_MAX_SLOTS];
} Terms;

typedef struct Weights Weights;

struct Model {
    /* the resource */
    uint32_t n_rows, n_lags;
    double speed, dt, spacing;        /* speed: of the matrix, or the initial speed */
    char hash[WR_HASH_LEN + 1];
    Weights *wt;                      /* the shared weights these pointers are into */
    const Rows *rail;                 /* the rail stack */
    const Rows *sleeper;              /* one wheel, one speed: the sleeper's, else NULL */
    const Provider *rows;
    double offset[NW];                /* a_i, m behind the leading wheel */
    double *buf;                      /* NW x 2 n_lags force histories, N */
    double *xs;                       /* n_lags past leading contact points (a ring), m */
    double *ext;                      /* scratch: n_lags + 2 positions (the preload) */
    /* "decimated": per wheel and phase n mod D, a ring of the filtered forces Q (q_len
     * slots, stored twice), newest at qhead[phase]; derived from buf (rebuilt at reset
     * and restore), so not part of the state bytes */
    double *qbuf;
    int64_t *qhead;
    int64_t q_len;
    Terms wt_terms;                   /* scratch: the terms of a step */
    /* the optional profile, x (m) increasing, z_r (m) */
    char *profile_file;
    char *resource_dir;
    size_t n_profile;
    double *px, *pz;
    const LogSink *sink; /* the instance's (cosimulation.h) */
    int stale;           /* before stepping: the initial state must be built again */
    int diverged;        /* a doStep found a runaway state: only reset helps */
    double zr_last[NW];  /* the irregularity of the last sub-step, m */
    WRState s;
};

/* The contact law of one wheel (Stepper._params). */
typedef struct {
    int linear;
    double hertz, k_lin, p_ref, d_ref;
} Law;

static Law law_of(const WRState *s, int i) {
    Law l = {s->law == 1, s->hertz[i], s->k_lin[i], s->p_ref[i], s->d_ref[i]};
    return l;
}



/* ============================================================== the kernel (stepper.py) */

/* _solve_contact(): the force P for the approach `free` (m) and compliance (m/N),
 * P = law(free - compliance P). Hertz: delta + c C_H delta^1.5 = free is convex and
 * increasing in delta, so Newton from delta = free decreases monotonically to the root;
 * bisection if it ever fails to. P = 0 exactly on loss of contact. */
static double solve_contact(double free, double compliance, const Law *law, int *iterations) {
    if (law->linear) { /* linearised about (P_ref, delta_ref), no tension */
        double k = law->k_lin;
        double p = (law->p_ref + k * (free - law->d_ref)) / (1.0 + k * compliance);
        *iterations = 1;
        return p > 0.0 ? p : 0.0;
    }
    if (free <= 0.0) {
        *iterations = 0;
        return 0.0;
    }
    double ch = law->hertz;
    double cc = compliance * ch;
    double lo = 0.0, hi = free, delta = free;
    int it = 0;
    while (it < WR_MAX_ITERATIONS) {
        it++;
        double root = sqrt(delta);
        double h = delta + cc * delta * root - free;
        if (h > 0.0)
            hi = delta;
        else
            lo = delta;
        if (h == 0.0) break;
        double next = delta - h / (1.0 + 1.5 * cc * root);
        if (!(lo < next && next < hi)) next = 0.5 * (lo + hi);
        /* converged when the update is at the round-off of delta */
        if (fabs(next - delta) <= 4e-16 * delta || next == delta) {
            delta = next;
            break;
        }
        delta = next;
    }
    *iterations = it;
    return ch * delta * sqrt(delta);
}

/* ---------------------------------------- the coupled solve (coupled_contact.py) */

/* _law(): contact force and its slope at the contact deflection delta. */
static double law_force(double delta, const Law *law, double *slope) {
    if (law->linear) {
        double p = law->p_ref + law->k_lin * (delta - law->d_ref);
        if (p > 0.0) {
            *slope = law->k_lin;
            return p;
        }
        *slope = 0.0;
        return 0.0;
    }
    if (delta <= 0.0) {
        *slope = 0.0;
        return 0.0;
    }
    double root = sqrt(delta);
    double ch = law->hertz;
    *slope = 1.5 * ch * root;
    return ch * delta * root;
}

static double max2(double a, double b) { return a > b ? a : (b > a ? b : a); }

/* _residual(): R = delta + C h(delta) - f into res, h into p, h' into slope; max |R|. */
static double residual(int n, const double *delta, const double *f, double comp[][NW],
                       const Law *laws, double *p, double *res, double *slope) {
    for (int j = 0; j < n; j++) p[j] = law_force(delta[j], &laws[j], &slope[j]);
    double worst = 0.0;
    for (int i = 0; i < n; i++) {
        double s = delta[i] - f[i];
        for (int j = 0; j < n; j++) s += comp[i][j] * p[j];
        res[i] = s;
        worst = max2(worst, fabs(s));
    }
    return worst;
}

/* _lin_solve(): jac x = rhs in place (x into rhs), Gaussian elimination with pivoting. */
static int lin_solve(int n, double jac[][NW], double *rhs) {
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(jac[r][c]) > fabs(jac[piv][c])) piv = r;
        if (jac[piv][c] == 0.0 || !isfinite(jac[piv][c])) return 0;
        if (piv != c) {
            for (int k = 0; k < n; k++) {
                double t = jac[c][k];
                jac[c][k] = jac[piv][k];
                jac[piv][k] = t;
            }
            double t = rhs[c];
            rhs[c] = rhs[piv];
            rhs[piv] = t;
        }
        for (int r = c + 1; r < n; r++) {
            double mult = jac[r][c] / jac[c][c];
            for (int k = c; k < n; k++) jac[r][k] -= mult * jac[c][k];
            rhs[r] -= mult * rhs[c];
        }
    }
    for (int c = n - 1; c >= 0; c--) {
        double s = rhs[c];
        for (int k = c + 1; k < n; k++) s -= jac[c][k] * rhs[k];
        rhs[c] = s / jac[c][c];
    }
    return 1;
}

/* _newton_step(): (I + C diag(h')) step = -R into step (Cramer's rule for two); 0 if
 * singular. */
static int newton_step(int n, double jac[][NW], double comp[][NW], const double *slope,
                       const double *res, double *step) {
    if (n == 2) {
        double a = 1.0 + comp[0][0] * slope[0];
        double b = comp[0][1] * slope[1];
        double c = comp[1][0] * slope[0];
        double d = 1.0 + comp[1][1] * slope[1];
        double det = a * d - b * c;
        if (det == 0.0 || !isfinite(det)) return 0;
        step[0] = (-res[0] * d + res[1] * b) / det;
        step[1] = (-res[1] * a + res[0] * c) / det;
        return 1;
    }
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) jac[i][j] = comp[i][j] * slope[j];
        jac[i][i] += 1.0;
        step[i] = -res[i];
    }
    return lin_solve(n, jac, step);
}

/* _solve_coupled() and _solve_newton(): P_i = law_i(f_i - sum_j comp_ij P_j) into p. On
 * entry p holds the forces' prediction (the last step's). Without coupling each wheel is
 * its scalar solve; with coupling, Newton on the contact deflections from the ones the
 * prediction gives, with an active set, backtracking, and nonlinear Gauss-Seidel sweeps
 * as the safeguard. (Python writes two Hertz wheels out in scalars, _solve_pair: the same
 * operations, so the same iteration as here.) */
static void solve_coupled(int n, const double *f, double comp[][NW], const Law *laws, double *p,
                          int *iters) {
    double delta[NW], res[NW], trial[NW], step[NW], slope[NW], jac[NW][NW], unused;
    int coupled = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            if (j != i && comp[i][j] != 0.0) coupled = 1;
    if (!coupled) { /* each wheel is exactly a single wheel */
        for (int i = 0; i < n; i++) p[i] = solve_contact(f[i], comp[i][i], &laws[i], &iters[i]);
        return;
    }
    double scale = 0.0;
    for (int i = 0; i < n; i++) {
        double s = f[i];
        for (int j = 0; j < n; j++) s -= comp[i][j] * p[j];
        delta[i] = s;
        scale = max2(scale, max2(fabs(f[i]), fabs(s)));
    }
    double tol = 1e-14 * scale;
    double norm = residual(n, delta, f, comp, laws, p, res, slope);
    int extra = 0;
    while (norm > tol && extra < WR_MAX_ITERATIONS) {
        extra++;
        int accepted = 0;
        double next = norm;
        if (newton_step(n, jac, comp, slope, res, step)) {
            double t = 1.0;
            for (int k = 0; k < 40; k++) {
                for (int i = 0; i < n; i++) trial[i] = delta[i] + t * step[i];
                next = residual(n, trial, f, comp, laws, p, res, slope);
                if (next < norm) {
                    accepted = 1;
                    break;
                }
                t *= 0.5;
            }
        }
        if (accepted) {
            double moved = 0.0;
            for (int i = 0; i < n; i++) {
                moved = max2(moved, fabs(trial[i] - delta[i]));
                delta[i] = trial[i];
            }
            norm = next;
            if (moved <= 4e-16 * scale) break;
            continue;
        }
        /* safeguard: one nonlinear Gauss-Seidel sweep of exact scalar solves */
        for (int i = 0; i < n; i++) {
            double s = f[i];
            for (int j = 0; j < n; j++)
                if (j != i) s -= comp[i][j] * law_force(delta[j], &laws[j], &unused);
            int it;
            double pi = solve_contact(s, comp[i][i], &laws[i], &it);
            delta[i] = s - comp[i][i] * pi;
        }
        next = residual(n, delta, f, comp, laws, p, res, slope);
        if (!(next < norm)) {
            norm = next;
            break; /* at round-off: nothing decreases any more */
        }
        norm = next;
    }
    residual(n, delta, f, comp, laws, p, res, slope);
    for (int i = 0; i < n; i++) iters[i] = extra;
}

/* ---------------------------------------- the history sums (model/_history.py) */

/* sum_k w[k] x[k]: a part of the known sum of eq. (40). Each sub-step streams one weight
 * row per pair. A single running sum would be bound by the latency of the floating-point
 * add; WR_LANES independent partial sums (added pairwise at the end) let gcc -O3
 * vectorise the loop without relaxing any floating-point rule. The order of the sum
 * differs from numba's (which reassociates it too): results agree to round-off. */
#define WR_LANES 8
/* gcc on x86-64 Linux: an AVX2 clone picked at load time (the lanes, hence the result,
 * are the same; -ffp-contract=off keeps FMA out). Halves the instructions per row. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define WR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define WR_CLONES
#endif
#define WR_DOT(name, type, lanes)                                                            \
    WR_CLONES static double name(const type *restrict w, const double *restrict x, size_t n) { \
        double acc[lanes] = {0.0};                                                           \
        size_t k = 0;                                                                        \
        for (; k + lanes <= n; k += lanes)                                                   \
            for (size_t j = 0; j < lanes; j++) acc[j] += (double)w[k + j] * x[k + j];        \
        for (; k < n; k++) acc[0] += (double)w[k] * x[k];                                    \
        for (size_t width = lanes / 2; width > 0; width /= 2)                                \
            for (size_t j = 0; j < width; j++) acc[j] += acc[j + width];                     \
        return acc[0];                                                                       \
    }
WR_DOT(dot_f64, double, WR_LANES)
WR_DOT(dot_f32, float, WR_LANES)
/* int16 rows (shaped16): the conversion lengthens each lane's chain; twice the lanes ran
 * 1.5x faster on the default matrix (1.57 -> 1.04 us per step, load ~1.7) */
WR_DOT(dot_i16, int16_t, 2 * WR_LANES)

static int64_t max64(int64_t a, int64_t b) { return a > b ? a : b; }
static int64_t min64(int64_t a, int64_t b) { return a < b ? a : b; }
static int64_t wrap(int64_t a, int64_t n) { return ((a % n) + n) % n; }

/* ceil(a / d) for d > 0 (C's division truncates toward zero). */
static int64_t ceil_div(int64_t a, int64_t d) { return a / d + (a % d > 0); }

/* history_range(): sum_{lo <= m < hi, m >= 1} W[row, m] window[m - 1], window[m - 1] =
 * P_{n-m}, for any representation (exact, mixed: float32 tail, shaped16: int16 body,
 * decimated: qwin[k - 1] = Q_{n-kD}; a lag range takes the coefficients whose kernel is
 * centred in it, lag k D + L / 2, as _history.history_rows_decimated, so that ranges
 * that tile the lags tile the sum). */
static double history_range(const Rows *w, int64_t n_lags, int64_t row, int64_t lo, int64_t hi,
                            const double *window, const double *qwin) {
    lo = max64(lo, 1);
    hi = min64(hi, n_lags);
    int64_t split = w->split[row], end = n_lags - (int64_t)w->last_w;
    double total = 0.0;
    if (min64(hi, split) > lo)
        total += dot_f64(w->head + row * (int64_t)w->head_w + lo, window + lo - 1,
                         (size_t)(min64(hi, split) - lo));
    int64_t a = max64(lo, split), b = min64(hi, end);
    if (w->dec > 1) {
        int64_t half = (int64_t)w->kernel_w / 2;
        int64_t k0 = max64(w->first, ceil_div(lo - half, w->dec));
        int64_t k1 = min64(w->first + (int64_t)w->tail_w, ceil_div(hi - half, w->dec));
        if (k1 > k0)
            total += dot_f32(w->tail + row * (int64_t)w->tail_w + (k0 - w->first), qwin + k0 - 1,
                             (size_t)(k1 - k0));
    } else if (b > a) {
        if (w->body_w)
            total += w->scale[row] * dot_i16(w->body + row * (int64_t)w->body_w + a,
                                             window + a - 1, (size_t)(b - a));
        else
            total += dot_f32(w->tail + row * (int64_t)w->tail_w + a, window + a - 1,
                             (size_t)(b - a));
    }
    int64_t c = max64(lo, end);
    if (hi > c)
        total += dot_f64(w->last + row * (int64_t)w->last_w + (c - end), window + c - 1,
                         (size_t)(hi - c));
    return total;
}

/* sum_k c_k sum_i h[i]: the decimated lags' weights of a row, summed (WeightRows.row_sums). */
static double decimated_sum(const Rows *w, int64_t row) {
    double h = 0.0, c = 0.0;
    for (size_t i = 0; i < w->kernel_w; i++) h += w->kernel[i];
    for (size_t k = 0; k < w->tail_w; k++) c += (double)w->tail[row * (int64_t)w->tail_w + k];
    return c * h;
}

/* The represented weight of lag k of a decimated row (_decimation.represented): w~[k]
 * (the kernels of the coefficients covering k, in order), plus head or last. */
static double decimated_at(const Rows *w, int64_t n_lags, int64_t row, int64_t k) {
    int64_t d = w->dec, taps = (int64_t)w->kernel_w, end = n_lags - (int64_t)w->last_w;
    if (k == 0) return w->head[row * (int64_t)w->head_w];
    int64_t j0 = max64(w->first, ceil_div(k - taps + 1, d));
    int64_t j1 = min64(w->first + (int64_t)w->tail_w - 1, k / d);
    double total = 0.0;
    for (int64_t j = j0; j <= j1; j++)
        total += (double)w->tail[row * (int64_t)w->tail_w + (j - w->first)] * w->kernel[k - j * d];
    if (k < (int64_t)w->head_w) total += w->head[row * (int64_t)w->head_w + k];
    if (k >= end) total += w->last[row * (int64_t)w->last_w + (k - end)];
    return total;
}

/* The represented weight of lag k of a row (WeightRows.row). */
static double weight_at(const Rows *w, int64_t n_lags, int64_t row, int64_t k) {
    if (w->dec > 1) return decimated_at(w, n_lags, row, k);
    int64_t split = w->split[row], end = n_lags - (int64_t)w->last_w;
    if (k < split) return w->head[row * (int64_t)w->head_w + k];
    if (k >= end) return w->last[row * (int64_t)w->last_w + (k - end)];
    if (w->body_w) return (double)w->body[row * (int64_t)w->body_w + k] * w->scale[row];
    return (double)w->tail[row * (int64_t)w->tail_w + k];
}

/* sum_{lo <= m < hi} W[row, m] (the preloaded start's row sums). */
static double weight_sum(const Rows *w, int64_t n_lags, int64_t row, int64_t lo, int64_t hi) {
    double total = 0.0;
    if (w->dec > 1 && lo <= 0 && hi >= n_lags) { /* WeightRows.row_sums: every kernel inside */
        for (size_t k = 0; k < w->head_w; k++) total += w->head[row * (int64_t)w->head_w + k];
        for (size_t k = 0; k < w->last_w; k++) total += w->last[row * (int64_t)w->last_w + k];
        return total + decimated_sum(w, row);
    }
    for (int64_t k = lo; k < hi; k++) total += weight_at(w, n_lags, row, k);
    return total;
}

/* ---------------------------------------- the filtered forces of "decimated" rows */

/* Q_j = sum_i h[i] P_{j-i} from x[i] = P_{j-i}: one sum for the push and the rebuild. */
static double q_of(const Rows *w, const double *x) { return dot_f64(w->kernel, x, w->kernel_w); }

/* The Q ring of wheel i and phase p: q_len slots, stored twice. */
static double *q_ring(const Model *m, int i, int64_t p) {
    return m->qbuf + ((int64_t)i * m->rail->dec + p) * 2 * m->q_len;
}

/* After step n (its forces in buf): push each wheel's Q_n into the ring of phase n mod D. */
static void q_push(Model *m, int64_t n) {
    const Rows *w = m->rail;
    int64_t p = n % w->dec;
    int64_t at = m->qhead[p] = m->qhead[p] > 0 ? m->qhead[p] - 1 : m->q_len - 1;
    for (int i = 0; i < NW; i++) {
        double q = q_of(w, m->buf + 2 * (int64_t)m->n_lags * i + m->s.head);
        double *ring = q_ring(m, i, p);
        ring[at] = ring[at + m->q_len] = q;
    }
}

/* The rings as q_push would have left them after step n = step, from the force histories
 * (buf_i[head + k] = P_{n-k}, k < n_lags): at reset and when a state is restored. Slot k of
 * phase p holds Q_{n_p - kD}, n_p the last step <= n of that phase; a slot whose Q reaches
 * past the history is never read (0). */
static void q_rebuild(Model *m) {
    const Rows *w = m->rail;
    if (w->dec <= 1) return;
    const int64_t n = m->s.step, d = w->dec, lags = m->n_lags, width = (int64_t)w->kernel_w;
    for (int64_t p = 0; p < d; p++) {
        m->qhead[p] = 0;
        int64_t np = n - wrap(n - p, d);
        for (int i = 0; i < NW; i++) {
            const double *hist = m->buf + 2 * lags * i + m->s.head;
            double *ring = q_ring(m, i, p);
            for (int64_t k = 0; k < m->q_len; k++) {
                int64_t lag = n - (np - k * d);
                ring[k] = ring[k + m->q_len] = lag + width <= lags ? q_of(w, hist + lag) : 0.0;
            }
        }
    }
}

/* The Q window of wheel i for step n before its push: qwin[k - 1] = Q_{n-kD}. */
static const double *q_window(const Model *m, int i, int64_t n) {
    if (m->rail->dec <= 1) return NULL;
    int64_t p = n % m->rail->dec;
    return q_ring(m, i, p) + m->qhead[p];
}

/* ---------------------------------------- the rows of a step (green_rows, speed_rows) */


#define WR_SNAP 1e-9 /* speed_rows._SNAP: interpolation weights this close to 0 or 1 snap */

static double snap(double t) { return t < WR_SNAP ? 0.0 : (t > 1.0 - WR_SNAP ? 1.0 : t); }

static double clip01(double t) { return t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t); }

/* The terms of one step: periodic rows from the step index `index` (start index + n),
 * varying-speed rows from the leading contact point x_lead and, per lag block, the point
 * x_mid[b] where it was mid[b] steps before. */
static void make_terms(const Model *m, int64_t index, double x_lead, const double *x_mid,
                       Terms *t) {
    const Provider *pv = m->rows;
    const int64_t n_rows = pv->n_rows;
    for (int i = 0; i < NW; i++)
        for (int j = 0; j < NW; j++)
            for (uint32_t l = 0; l < pv->n_slots; l++) t->row[i][j][l] = -1;
    if (pv->kind == 0) {
        for (int i = 0; i < NW; i++)
            for (int j = 0; j < NW; j++) {
                int64_t q = pv->pair_index[i][j];
                if (q < 0) continue;
                t->row[i][j][0] = q * n_rows + wrap(index + pv->pair_shift[i][j], n_rows);
                t->coef[i][j][0] = 1.0;
            }
        return;
    }
    const int64_t n_v = pv->n_speeds;
    int64_t sv[WR_MAX_BLOCKS], sv1[WR_MAX_BLOCKS];
    double tv[WR_MAX_BLOCKS];
    for (uint32_t b = 0; b < pv->n_blocks; b++) {
        double v = (x_lead - x_mid[b]) / ((double)pv->mid[b] * m->dt); /* effective speed */
        int64_t below = 0; /* searchsorted(speeds, v, "right") */
        while (below < n_v && pv->speeds[below] <= v) below++;
        int64_t k = min64(max64(below - 1, 0), max64(0, n_v - 2));
        double frac = 0.0;
        if (n_v > 1) frac = clip01((v - pv->speeds[k]) / (pv->speeds[k + 1] - pv->speeds[k]));
        sv[b] = k;
        sv1[b] = min64(k + 1, n_v - 1);
        tv[b] = snap(frac);
    }
    const double h = m->spacing / (double)n_rows;
    for (int i = 0; i < NW; i++) {
        double g = (x_lead - m->offset[i]) / h;
        double r0f = floor(g);
        double tx = snap(g - r0f);
        int64_t r0 = wrap((int64_t)r0f, n_rows), r1 = (r0 + 1) % n_rows;
        for (int j = 0; j < NW; j++) {
            int64_t q = pv->pair_index[i][j];
            if (q < 0) continue;
            int64_t base = q * n_v;
            for (uint32_t b = 0; b < pv->n_blocks; b++) {
                const int64_t srow[4] = {sv[b], sv[b], sv1[b], sv1[b]};
                const int64_t prow[4] = {r0, r1, r0, r1};
                const double ws[4] = {1.0 - tv[b], 1.0 - tv[b], tv[b], tv[b]};
                const double wx[4] = {1.0 - tx, tx, 1.0 - tx, tx};
                for (int e = 0; e < 4; e++) {
                    double c = ws[e] * wx[e];
                    t->row[i][j][4 * b + e] = c != 0.0 ? (base + srow[e]) * n_rows + prow[e] : -1;
                    t->coef[i][j][4 * b + e] = c;
                }
            }
        }
    }
}

/* The leading contact point `lag` steps before the present one. */
static double x_back(const Model *m, int64_t lag) {
    return m->xs[wrap(m->s.xhead - lag, m->n_lags)];
}

/* _advance_vehicle() for one step of dt with the inputs of each wheel at the new time:
 * roughness zr (m), static load p0 (N, coupling wheel), wheel displacement zw (m,
 * coupling displacement), the new leading contact point x_lead (m). (1) the weight terms
 * of every receiver/source pair, (2) the known history sums, (3) the wheels and the
 * coupled contact laws, (4) the new state and the ring buffers (one per wheel, sharing
 * the head). */
static void advance(Model *m, const double *zr, const double *p0, const double *zw,
                    double x_lead) {
    WRState *s = &m->s;
    const int64_t n_lags = m->n_lags;
    const double dt = m->dt;
    const int displacement = s->coupling == 1;
    const Provider *pv = m->rows;
    int64_t n = s->step + 1;
    int64_t head = s->head;
    double x_mid[WR_MAX_BLOCKS];
    for (uint32_t b = 0; b < pv->n_blocks; b++) x_mid[b] = x_back(m, pv->mid[b] - 1);
    Terms *t = &m->wt_terms;
    make_terms(m, s->row0 + n, x_lead, x_mid, t);
    double b[NW], amat[NW][NW], comp[NW][NW], zfree[NW], cw[NW], f[NW], p[NW];
    int iters[NW];
    Law laws[NW];
    for (int i = 0; i < NW; i++) {
        double total = 0.0;
        for (int j = 0; j < NW; j++) {
            const double *window = m->buf + 2 * n_lags * j + head; /* [m - 1] = P_j,n-m */
            const double *qwin = q_window(m, j, n);
            double a0 = 0.0;
            for (uint32_t l = 0; l < pv->n_slots; l++) {
                int64_t r = t->row[i][j][l];
                if (r < 0) continue;
                double c = t->coef[i][j][l];
                double part = history_range(m->rail, n_lags, r, pv->lo[l], pv->hi[l], window,
                                            qwin);
                total += c == 1.0 ? part : c * part;
                if (pv->lo[l] == 0) {
                    double w0 = m->rail->head[r * (int64_t)m->rail->head_w];
                    a0 += c == 1.0 ? w0 : c * w0;
                }
            }
            amat[i][j] = a0;
        }
        b[i] = total;
    }
    for (int i = 0; i < NW; i++) {
        double mass = s->mass[i];
        if (displacement) {
            zfree[i] = zw[i];
            cw[i] = 0.0;
        } else {
            zfree[i] = s->z[i] + s->v[i] * dt +
                       0.5 * dt * dt / mass * ((p0[i] + 2.0 * s->p0[i]) - 2.0 * s->p[i]) / 3.0;
            cw[i] = dt * dt / (6.0 * mass);
        }
        f[i] = zfree[i] - b[i] - zr[i];
        for (int j = 0; j < NW; j++) comp[i][j] = amat[i][j];
        comp[i][i] = amat[i][i] + cw[i];
        laws[i] = law_of(s, i);
        p[i] = s->p[i]; /* the prediction the coupled solve starts from */
    }
    solve_coupled(NW, f, comp, laws, p, iters);
    head = (head - 1 + n_lags) % n_lags;
    for (int i = 0; i < NW; i++) {
        double w = amat[i][i] * p[i] + b[i]; /* the single-wheel stepper's expression */
        for (int j = 0; j < NW; j++)
            if (j != i) w += amat[i][j] * p[j];
        double z, v;
        if (displacement) {
            z = zfree[i];
            v = n == 1 ? 0.0 : (z - s->z[i]) / dt;
        } else {
            double mass = s->mass[i];
            z = zfree[i] - cw[i] * p[i];
            v = s->v[i] + dt / mass * (0.5 * (p0[i] + s->p0[i]) - 0.5 * (p[i] + s->p[i]));
        }
        double *buf = m->buf + 2 * n_lags * i;
        buf[head] = p[i];
        buf[head + n_lags] = p[i];
        s->z[i] = z;
        s->v[i] = v;
        s->p[i] = p[i];
        s->p0[i] = p0[i];
        s->w[i] = w;
        if (p[i] == 0.0) s->contact_loss[i] = 1;
    }
    s->head = head;
    s->step = n;
    if (m->rail->dec > 1) q_push(m, n);
    s->xhead = (s->xhead + 1) % n_lags;
    m->xs[s->xhead] = x_lead;
}

/* Contact deflection of wheel i's contact law under `load` (Stepper.hertz_deflection). */
static double deflection(const WRState *s, int i, double load) {
    if (s->law == 1) return s->d_ref[i] + (load - s->p_ref[i]) / s->k_lin[i];
    return pow((load > 0.0 ? load : 0.0) / s->hertz[i], 2.0 / 3.0);
}

/* VehicleStepper._row_sums(): sum_m W_ij[m] per pair, the terms of a step whose leading
 * point is ext[n_lags] (lag k at ext[n_lags - k]) and step index `index`. */
static void row_sums(Model *m, const double *ext, int64_t index, double sums[][NW]) {
    const Provider *pv = m->rows;
    double x_mid[WR_MAX_BLOCKS];
    for (uint32_t b = 0; b < pv->n_blocks; b++) x_mid[b] = ext[m->n_lags - pv->mid[b]];
    Terms *t = &m->wt_terms;
    make_terms(m, index, ext[m->n_lags], x_mid, t);
    for (int i = 0; i < NW; i++)
        for (int j = 0; j < NW; j++) {
            sums[i][j] = 0.0;
            for (uint32_t l = 0; l < pv->n_slots; l++) {
                int64_t r = t->row[i][j][l];
                if (r < 0) continue;
                sums[i][j] += t->coef[i][j][l] * weight_sum(m->rail, m->n_lags, r, pv->lo[l],
                                                            pv->hi[l]);
            }
        }
}

/* VehicleStepper.reset() (one wheel: Stepper.reset()): t = 0 at rest (geometric contact,
 * P = 0), or preloaded (every wheel's force history is its P0 over the whole memory, with
 * the static deflections of all wheels together). roughness: z_r under each wheel. The
 * history before t = 0 is at the initial speed. */
static void reset_state(Model *m, const double *roughness) {
    WRState *s = &m->s;
    const int64_t n_lags = m->n_lags;
    const double l = s->v_lead * m->dt;
    memset(m->buf, 0, NW * 2 * (size_t)n_lags * sizeof(double));
    s->step = 0;
    s->head = 0;
    /* x_{-(n_lags-1)} .. x_0 = start, at the initial speed */
    for (int64_t k = 0; k < n_lags; k++) m->xs[k] = s->start - l * (double)(n_lags - 1 - k);
    s->xhead = n_lags - 1;
    for (int i = 0; i < NW; i++) {
        s->z[i] = s->v[i] = s->p[i] = s->w[i] = 0.0;
        s->p0[i] = s->u[i][1];
    }
    if (s->initial == 1) {
        for (int i = 0; i < NW; i++)
            for (int64_t k = 0; k < 2 * n_lags; k++) m->buf[2 * n_lags * i + k] = s->p0[i];
        /* x_{-n_lags} .. x_1: step 0 (now) and step 1 (ahead) */
        double *ext = m->ext;
        for (int64_t k = 0; k < n_lags + 2; k++) ext[k] = s->start - l * (double)(n_lags - k);
        ext[n_lags] = s->start;
        double now[NW][NW], nxt[NW][NW];
        row_sums(m, ext, s->row0, now);
        row_sums(m, ext + 1, s->row0 + 1, nxt);
        for (int i = 0; i < NW; i++) {
            double w0 = 0.0, ahead = 0.0;
            for (int j = 0; j < NW; j++) {
                w0 += now[i][j] * s->p0[j];
                ahead += nxt[i][j] * s->p0[j];
            }
            s->w[i] = w0;
            s->p[i] = s->p0[i];
            s->z[i] = w0 + deflection(s, i, s->p0[i]) + roughness[i];
            /* the wheel follows the static deflection line along the bay */
            s->v[i] = (ahead - w0) / m->dt;
        }
    }
    for (int i = 0; i < NW; i++) s->contact_loss[i] = s->p[i] == 0.0;
    q_rebuild(m);
}

/* Sleeper displacement at the current step (one wheel, one speed), computed on demand (it
 * feeds nothing back): the sleeper row's weights against the force history, as
 * Stepper(sleeper=True). */
static double sleeper_displacement(const Model *m) {
    const WRState *s = &m->s;
    const Rows *w = m->sleeper;
    const int64_t n_lags = m->n_lags;
    if (!w) return 0.0;
    if (s->step == 0) {
        if (s->initial != 1) return 0.0;
        return s->p0[0] * weight_sum(w, n_lags, s->row0, 0, n_lags);
    }
    int64_t row = (s->row0 + s->step) % (int64_t)m->n_rows;
    /* decimated: after the push, slot k of this step's phase is Q_{n-kD} */
    const double *qwin = NULL;
    if (w->dec > 1) {
        int64_t p = s->step % w->dec;
        qwin = q_ring(m, 0, p) + m->qhead[p] + 1;
    }
    double bs = history_range(w, n_lags, row, 0, n_lags, m->buf + s->head + 1, qwin);
    return w->head[row * (int64_t)w->head_w] * s->p[0] + bs;
}

/* ============================================================== the resource file */

static char *join_path(const char *dir, const char *name) {
    size_t n = strlen(dir) + strlen(name) + 2;
    char *path = malloc(n);
    if (path) snprintf(path, n, "%s/%s", dir, name);
    return path;
}

/* The weight rows are streamed row by row, 32 MB per matrix for the default one: on
 * Linux ask for transparent huge pages (as numpy does for large arrays), which spares
 * the TLB misses of 4 KB pages. The resource is made read-only once checked. */
#if defined(__linux__) && defined(MADV_HUGEPAGE)
#define WR_HUGE ((size_t)2 << 20)
#endif

static size_t padded_bytes(size_t bytes) {
#ifdef WR_HUGE
    if (bytes >= WR_HUGE) bytes = (bytes + WR_HUGE - 1) / WR_HUGE * WR_HUGE;
#endif
    return bytes;
}

static unsigned char *alloc_bytes(size_t n) {
#ifdef WR_HUGE
    size_t bytes = padded_bytes(n);
    if (bytes >= WR_HUGE) {
        void *p = NULL;
        if (posix_memalign(&p, WR_HUGE, bytes) != 0) return NULL;
        madvise(p, bytes, MADV_HUGEPAGE);
        return p;
    }
#endif
    return malloc(n ? n : 1);
}

/* Read-only (1) or writable again before free (0): a stray write faults. */
static void protect_bytes(unsigned char *p, size_t n, int read_only) {
#ifdef WR_HUGE
    size_t bytes = padded_bytes(n);
    if (p && bytes >= WR_HUGE) mprotect(p, bytes, read_only ? PROT_READ : PROT_READ | PROT_WRITE);
#else
    (void)p, (void)n, (void)read_only;
#endif
}

static int little_endian(void) {
    const uint16_t one = 1;
    return *(const uint8_t *)&one == 1;
}

static uint32_t read_u32(const unsigned char *b) {
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

/* The weights of one resource file, shared read-only by every instance of this FMU in
 * the process that opens the same file (same device, inode, size and mtime): four
 * wheels cost one matrix. Reference-counted under a mutex. */
struct Weights {
    struct Weights *next;
    int refs;
    unsigned long long dev, ino, mtime, size; /* the file's identity; 0: not shared */
    uint32_t n_rows, n_lags;
    double speed, dt, spacing;
    char hash[WR_HASH_LEN + 1];
    unsigned char *bytes; /* the whole resource, read-only once checked */
    size_t n_bytes;
    Rows rail, sleeper;
    int has_sleeper;
    int64_t q_len; /* decimated: slots of a Q ring, max(first + K - 1) + 1 */
    Provider rows;
    double offset[NW];
};

#if WR_POSIX
static pthread_mutex_t weights_lock = PTHREAD_MUTEX_INITIALIZER;
#define LOCK() pthread_mutex_lock(&weights_lock)
#define UNLOCK() pthread_mutex_unlock(&weights_lock)
#else
#define LOCK() (void)0
#define UNLOCK() (void)0
#endif
static Weights *weights_list = NULL;

static void free_weights(Weights *wt) {
    if (!wt) return;
    if (wt->bytes) {
        protect_bytes(wt->bytes, wt->n_bytes, 0);
        free(wt->bytes);
    }
    free(wt);
}

static void release_weights(Weights *wt) {
    if (!wt) return;
    LOCK();
    int last = --wt->refs == 0;
    if (last)
        for (Weights **p = &weights_list; *p; p = &(*p)->next)
            if (*p == wt) {
                *p = wt->next;
                break;
            }
    UNLOCK();
    if (last) free_weights(wt);
}

/* A cursor over the resource bytes: every section starts 8-byte aligned. */
typedef struct {
    const unsigned char *at, *end;
    int ok;
} Cursor;

static const void *take(Cursor *c, size_t size) {
    size_t padded = (size + 7) / 8 * 8;
    if (!c->ok || (size_t)(c->end - c->at) < padded) {
        c->ok = 0;
        return NULL;
    }
    const void *p = c->at;
    c->at += padded;
    return p;
}

static int all_finite(const double *a, size_t n) {
    int finite = 1;
    for (size_t i = 0; i < n; i++) finite &= isfinite(a[i]) != 0;
    return finite;
}

#define WR_MAX_DECIMATION 1024

/* Whether the decimated dimensions are consistent: every Q_{n-kD} the sum takes reads
 * lags 1 .. n_lags - 1 of the force history (model/_weights.py's constraints). */
static int decimated_dims_ok(const Rows *w, uint32_t n_lags) {
    int64_t d = w->dec, k = (int64_t)w->tail_w, l = (int64_t)w->kernel_w;
    return d >= 2 && d <= WR_MAX_DECIMATION && !w->body_w && k >= 1 && l >= 1 &&
           w->first >= 1 && w->head_w + w->last_w <= n_lags &&
           (w->first + k - 1) * d + l - 1 <= (int64_t)n_lags - 1;
}

/* One stack of weight rows: its dimensions, then head, body, scale, tail, last, split,
 * kernel. */
static const char *take_rows(Cursor *c, Rows *w, uint32_t n_lags) {
    const uint32_t *dims = take(c, 32);
    if (!dims) return "truncated";
    uint32_t d[8];
    for (int k = 0; k < 8; k++) d[k] = read_u32((const unsigned char *)dims + 4 * k);
    w->n_rows = d[0], w->head_w = d[1], w->body_w = d[2], w->tail_w = d[3], w->last_w = d[4];
    w->kernel_w = d[5], w->dec = d[6], w->first = d[7];
    size_t r = w->n_rows;
    int decimated = w->dec > 1;
    if (r < 1 || w->head_w < 1 || w->head_w > n_lags || (w->body_w && w->body_w != n_lags) ||
        (decimated ? !decimated_dims_ok(w, n_lags)
                   : (w->dec != 1 || w->kernel_w || w->first ||
                      (w->tail_w && w->tail_w != n_lags) || (w->body_w && w->tail_w) ||
                      (w->last_w != 0 && w->last_w != 2) || w->last_w + 1 > n_lags)))
        return "invalid weight-row dimensions";
    w->head = take(c, r * w->head_w * 8);
    w->body = take(c, r * w->body_w * 2);
    w->scale = take(c, r * 8);
    w->tail = take(c, r * w->tail_w * 4);
    w->last = take(c, r * w->last_w * 8);
    w->split = take(c, r * 8);
    w->kernel = take(c, w->kernel_w * 8);
    if (!c->ok) return "truncated";
    int finite = all_finite(w->head, r * w->head_w) && all_finite(w->scale, r) &&
                 all_finite(w->last, r * w->last_w) && all_finite(w->kernel, w->kernel_w);
    for (size_t k = 0; k < r * w->tail_w; k++) finite &= isfinite(w->tail[k]) != 0;
    if (!finite) return "non-finite weight";
    for (size_t k = 0; k < r; k++) {
        int64_t split = w->split[k];
        if (split < 1 || split > (int64_t)w->head_w || (decimated && split != (int64_t)w->head_w) ||
            (split < (int64_t)(n_lags - w->last_w) && !w->body_w && !w->tail_w))
            return "invalid split of a weight row";
    }
    return NULL;
}

/* Read resources/green.bin (layout in docs/fmu.md), check it (header, parameter hash,
 * CRC-32 of everything, sizes, finite weights, tables) and point the weights into it. */
static Weights *load_weights(const char *path, const LogSink *sink) {
    FILE *f = fopen(path, "rb");
    Weights *wt = calloc(1, sizeof *wt);
    const char *why = NULL;
    int ok = 0;
    if (!wt) goto done;
    if (!f) {
        LOG_ERROR(sink, "cannot open the Green matrix resource %s: %s", path, strerror(errno));
        goto done;
    }
    if (!little_endian()) {
        LOG_ERROR(sink, "%s: this FMU reads little-endian doubles only", path);
        goto done;
    }
    long size = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    if (size < WR_HEADER_SIZE || fseek(f, 0, SEEK_SET) != 0) {
        LOG_ERROR(sink, "%s is not a WheelRailTrack Green matrix (bad magic or truncated header)",
                  path);
        goto done;
    }
    wt->n_bytes = (size_t)size;
    wt->bytes = alloc_bytes(wt->n_bytes);
    if (!wt->bytes) {
        LOG_ERROR(sink, "out of memory for the %ld-byte resource %s", size, path);
        goto done;
    }
    if (fread(wt->bytes, 1, wt->n_bytes, f) != wt->n_bytes) {
        LOG_ERROR(sink, "%s: read error", path);
        goto done;
    }
    const unsigned char *header = wt->bytes;
    if (memcmp(header, WR_MAGIC, 4) != 0) {
        LOG_ERROR(sink, "%s is not a WheelRailTrack Green matrix (bad magic or truncated header)",
                  path);
        goto done;
    }
    uint32_t version = read_u32(header + 4);
    if (version != WR_VERSION) {
        LOG_ERROR(sink, "%s: resource format version %u, this FMU reads version %u", path,
                  version, WR_VERSION);
        goto done;
    }
    wt->n_rows = read_u32(header + 8);
    wt->n_lags = read_u32(header + 12);
    memcpy(&wt->speed, header + 16, 8);
    memcpy(&wt->dt, header + 24, 8);
    memcpy(&wt->spacing, header + 32, 8);
    memcpy(wt->hash, header + 40, WR_HASH_LEN);
    wt->hash[WR_HASH_LEN] = '\0';
    if (wt->n_rows < 1 || wt->n_lags < 2 || !(wt->dt > 0.0) || !(wt->speed > 0.0) ||
        !isfinite(wt->dt) || !isfinite(wt->speed) || !(wt->spacing > 0.0)) {
        LOG_ERROR(sink, "%s: invalid header (N_g %u, N_t %u, speed %g, dt %g)", path, wt->n_rows,
                  wt->n_lags, wt->speed, wt->dt);
        goto done;
    }
    if (strcmp(wt->hash, WR_PARAMETER_HASH) != 0) {
        LOG_ERROR(sink, "%s: parameter hash %.16s... does not match this binary's %.16s...", path,
                  wt->hash, WR_PARAMETER_HASH);
        goto done;
    }
    uint32_t stored_crc = read_u32(header + WR_CRC_OFFSET);
    uint32_t crc = checksum32(0, header, WR_CRC_OFFSET);
    crc = checksum32(crc, header + WR_CRC_OFFSET + 4, wt->n_bytes - WR_CRC_OFFSET - 4);
    if (crc != stored_crc) {
        LOG_ERROR(sink, "%s: data checksum mismatch (CRC-32 %08x, the header says %08x): the "
                  "resource is damaged", path, (unsigned)crc, (unsigned)stored_crc);
        goto done;
    }
    uint32_t n_wheels = read_u32(header + 108);
    if (n_wheels != NW) {
        LOG_ERROR(sink, "%s: a resource for %u wheels, this FMU has %d", path, n_wheels, NW);
        goto done;
    }
    Cursor c = {wt->bytes + WR_HEADER_SIZE, wt->bytes + wt->n_bytes, 1};
    Provider *pv = &wt->rows;
    const unsigned char *meta = take(&c, 24);
    uint32_t n_stacks = 0;
    if (meta) {
        pv->kind = (int)read_u32(meta);
        n_stacks = read_u32(meta + 4);
        pv->n_slots = read_u32(meta + 8);
        pv->n_speeds = read_u32(meta + 12);
        pv->n_blocks = read_u32(meta + 16);
    }
    pv->n_rows = wt->n_rows;
    if (!c.ok || pv->kind < 0 || pv->kind > 1 || n_stacks < 1 || n_stacks > 2 ||
        pv->n_slots < 1 || pv->n_slots > WR_MAX_SLOTS || pv->n_blocks > WR_MAX_BLOCKS ||
        pv->n_speeds < 1 || pv->n_speeds > WR_MAX_SPEEDS ||
        (pv->kind == 0 && (pv->n_slots != 1 || pv->n_blocks != 0)) ||
        (pv->kind == 1 && (pv->n_slots != 4 * pv->n_blocks || n_stacks != 1)) ||
        (n_stacks == 2 && NW != 1) || pv->kind != WR_VARYING_SPEED) {
        why = "invalid row-provider header (or the rows of another kind of FMU)";
        goto bad;
    }
    const double *offsets = take(&c, NW * 8);
    const int64_t *index = take(&c, NW * NW * 8), *shift = take(&c, NW * NW * 8);
    const int64_t *lo = take(&c, pv->n_slots * 8), *hi = take(&c, pv->n_slots * 8);
    const int64_t *mid = take(&c, pv->n_blocks * 8);
    const double *speeds = take(&c, pv->n_speeds * 8);
    if (!c.ok) {
        why = "truncated tables";
        goto bad;
    }
    if ((why = take_rows(&c, &wt->rail, wt->n_lags)) != NULL) goto bad;
    wt->has_sleeper = n_stacks == 2;
    if (wt->has_sleeper && (why = take_rows(&c, &wt->sleeper, wt->n_lags)) != NULL) goto bad;
    if (c.at != c.end) {
        why = "size does not match its tables";
        goto bad;
    }
    if (wt->rail.dec > 1 || (wt->has_sleeper && wt->sleeper.dec > 1)) {
        /* one set of Q rings: the same kernel for both stacks */
        const Rows *a = &wt->rail, *b = &wt->sleeper;
        if (wt->has_sleeper && (a->dec != b->dec || a->kernel_w != b->kernel_w ||
                                memcmp(a->kernel, b->kernel, a->kernel_w * 8) != 0)) {
            why = "the rail and sleeper rows are decimated with different kernels";
            goto bad;
        }
        wt->q_len = a->first + (int64_t)a->tail_w;
        if (wt->has_sleeper) wt->q_len = max64(wt->q_len, b->first + (int64_t)b->tail_w);
    }
    size_t n_mat = wt->rail.n_rows / wt->n_rows;
    if (n_mat * wt->n_rows != wt->rail.n_rows || (wt->has_sleeper && wt->sleeper.n_rows != wt->n_rows)) {
        why = "the weight rows are not whole matrices";
        goto bad;
    }
    size_t n_keys = pv->kind == 0 ? n_mat : n_mat / pv->n_speeds;
    for (int i = 0; i < NW; i++) {
        wt->offset[i] = offsets[i];
        if (!isfinite(offsets[i]) || offsets[i] < 0.0) {
            why = "invalid wheel offset";
            goto bad;
        }
        for (int j = 0; j < NW; j++) {
            pv->pair_index[i][j] = index[NW * i + j];
            pv->pair_shift[i][j] = shift[NW * i + j];
            if (pv->pair_index[i][j] < -1 || pv->pair_index[i][j] >= (int64_t)n_keys) {
                why = "a pair table names a matrix that is not there";
                goto bad;
            }
        }
    }
    for (uint32_t l = 0; l < pv->n_slots; l++) {
        pv->lo[l] = lo[l], pv->hi[l] = hi[l];
        if (lo[l] < 0 || hi[l] <= lo[l] || hi[l] > (int64_t)wt->n_lags) {
            why = "invalid lag range of a term slot";
            goto bad;
        }
    }
    for (uint32_t b = 0; b < pv->n_blocks; b++) {
        pv->mid[b] = mid[b];
        if (mid[b] < 1 || mid[b] >= (int64_t)wt->n_lags) {
            why = "invalid lag of a block";
            goto bad;
        }
    }
    for (uint32_t k = 0; k < pv->n_speeds; k++) {
        pv->speeds[k] = speeds[k];
        if (!(speeds[k] > 0.0) || !isfinite(speeds[k]) || (k && !(speeds[k] > speeds[k - 1]))) {
            why = "invalid speed grid";
            goto bad;
        }
    }
    if (pv->kind == 1 && n_keys * pv->n_speeds != n_mat) {
        why = "the matrices do not fill the speed grid";
        goto bad;
    }
    protect_bytes(wt->bytes, wt->n_bytes, 1);
    ok = 1;
    goto done;
bad:
    LOG_ERROR(sink, "%s: %s", path, why);
done:
    if (f) fclose(f);
    if (!ok) {
        free_weights(wt);
        wt = NULL;
    }
    return wt;
}

/* The weights of resource_dir/green.bin: shared if this process holds them already. */
static Weights *acquire_weights(const char *resource_dir, const LogSink *sink) {
    char *path = join_path(resource_dir, "green.bin");
    if (!path) return NULL;
    unsigned long long id[4] = {0, 0, 0, 0};
#if WR_POSIX
    struct stat st;
    if (stat(path, &st) == 0) {
        id[0] = (unsigned long long)st.st_dev, id[1] = (unsigned long long)st.st_ino;
        id[2] = (unsigned long long)st.st_mtime, id[3] = (unsigned long long)st.st_size;
    }
#endif
    Weights *wt = NULL;
    LOCK();
    for (Weights *w = weights_list; w && id[1]; w = w->next)
        if (w->dev == id[0] && w->ino == id[1] && w->mtime == id[2] && w->size == id[3]) {
            w->refs++;
            wt = w;
            break;
        }
    if (!wt) {
        wt = load_weights(path, sink);
        if (wt) {
            wt->refs = 1;
            wt->dev = id[0], wt->ino = id[1], wt->mtime = id[2], wt->size = id[3];
            if (id[1]) {
                wt->next = weights_list;
                weights_list = wt;
            }
        }
    } else {
        LOG_INFO(sink, "%s: sharing the weights loaded by another instance", path);
    }
    UNLOCK();
    free(path);
    return wt;
}

static int load_green(Model *m, const char *resource_dir) {
    Weights *wt = acquire_weights(resource_dir, m->sink);
    if (!wt) return 0;
    m->wt = wt;
    m->n_rows = wt->n_rows;
    m->n_lags = wt->n_lags;
    m->speed = wt->speed;
    m->dt = wt->dt;
    m->spacing = wt->spacing;
    memcpy(m->hash, wt->hash, sizeof m->hash);
    m->rail = &wt->rail;
    m->sleeper = wt->has_sleeper ? &wt->sleeper : NULL;
    m->rows = &wt->rows;
    memcpy(m->offset, wt->offset, sizeof m->offset);
    m->buf = calloc(NW * 2 * (size_t)m->n_lags, sizeof(double));
    m->xs = calloc((size_t)m->n_lags, sizeof(double));
    m->ext = calloc((size_t)m->n_lags + 2, sizeof(double));
    int64_t d = m->rail->dec > 1 ? m->rail->dec : 0;
    m->q_len = wt->q_len;
    m->qbuf = calloc(d ? NW * (size_t)d * 2 * (size_t)m->q_len : 1, sizeof(double));
    m->qhead = calloc(d ? (size_t)d : 1, sizeof(int64_t));
    int ok = m->buf && m->xs && m->ext && m->qbuf && m->qhead;
    if (!ok) LOG_ERROR(m->sink, "out of memory for the force history");
    return ok;
}

/* ============================================================== the profile */

static void free_profile(Model *m) {
    free(m->px);
    free(m->pz);
    m->px = m->pz = NULL;
    m->n_profile = 0;
}

/* An absolute path: /p, \\server\p or \p, or a drive letter C:\p or C:/p (Windows). */
static int is_absolute(const char *name) {
    if (name[0] == '/' || name[0] == '\\') return 1;
    int letter = (name[0] >= 'A' && name[0] <= 'Z') || (name[0] >= 'a' && name[0] <= 'z');
    return letter && name[1] == ':' && (name[2] == '\\' || name[2] == '/');
}

/* Read x, z_r (m) columns; '#' lines are comments, a non-numeric first row is a header. */
static int load_profile(Model *m, const char *name) {
    free_profile(m);
    if (!name || !name[0]) return 1;
    char *path = is_absolute(name) ? copy_string(name) : join_path(m->resource_dir, name);
    FILE *f = path ? fopen(path, "r") : NULL;
    int ok = 0, first = 1;
    size_t cap = 0, line_no = 0;
    char line[512];
    if (!f) {
        LOG_ERROR(m->sink, "profile_file: cannot open %s: %s", path ? path : name, strerror(errno));
        goto done;
    }
    while (fgets(line, sizeof line, f)) {
        line_no++;
        char *p = line;
        while (*p == ' ' || *p == '\t') p++;
        if (*p == '#' || *p == '\n' || *p == '\r' || *p == '\0') continue;
        char *end;
        double x = strtod(p, &end);
        int numeric = end != p;
        if (!numeric && first) { /* a header row */
            first = 0;
            continue;
        }
        first = 0;
        while (*end == ' ' || *end == '\t') end++;
        char *q = end;
        double z = 0.0;
        if (numeric && *q == ',') z = strtod(q + 1, &end);
        if (!numeric || *q != ',' || end == q + 1) {
            LOG_ERROR(m->sink, "profile %s, line %zu: every row must hold two numbers x, z_r (m)", path,
                      line_no);
            goto done;
        }
        if (!isfinite(x) || !isfinite(z)) {
            LOG_ERROR(m->sink, "profile %s, line %zu: samples must be finite", path, line_no);
            goto done;
        }
        if (m->n_profile > 0 && !(x > m->px[m->n_profile - 1])) {
            LOG_ERROR(m->sink, "profile %s, line %zu: x must increase strictly", path, line_no);
            goto done;
        }
        if (m->n_profile == cap) {
            cap = cap ? 2 * cap : 256;
            double *px = realloc(m->px, cap * sizeof(double));
            if (px) m->px = px;
            double *pz = realloc(m->pz, cap * sizeof(double));
            if (pz) m->pz = pz;
            if (!px || !pz) {
                LOG_ERROR(m->sink, "profile %s: out of memory", path);
                goto done;
            }
        }
        m->px[m->n_profile] = x;
        m->pz[m->n_profile] = z;
        m->n_profile++;
    }
    if (m->n_profile < 2) {
        LOG_ERROR(m->sink, "profile %s: needs at least two (x, z_r) samples", path);
        goto done;
    }
    LOG_INFO(m->sink, "profile %s: %zu samples over [%g, %g] m", path, m->n_profile, m->px[0],
             m->px[m->n_profile - 1]);
    ok = 1;
done:
    if (!ok) free_profile(m);
    if (f) fclose(f);
    free(path);
    return ok;
}

/* Linear interpolation as numpy.interp (x inside [px[0], px[n-1]], checked by the caller). */
static double profile_at(const Model *m, double x) {
    size_t n = m->n_profile;
    if (n == 0) return 0.0;
    if (x == m->px[n - 1]) return m->pz[n - 1];
    size_t lo = 0, hi = n - 1; /* px[lo] <= x < px[hi] */
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (m->px[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    if (x == m->px[lo]) return m->pz[lo];
    double slope = (m->pz[lo + 1] - m->pz[lo]) / (m->px[lo + 1] - m->px[lo]);
    return slope * (x - m->px[lo]) + m->pz[lo];
}

static int profile_covers(const Model *m, double x) {
    return m->n_profile == 0 || (x >= m->px[0] && x <= m->px[m->n_profile - 1]);
}

/* ============================================================== the instance */

/* A variable's name: `name` for one wheel, `wheel_<i>.name` for several. */
typedef struct {
    char text[64];
} Name;

static Name wheel_var(int i, const char *name) {
    Name n;
    if (NW == 1)
        snprintf(n.text, sizeof n.text, "%s", name);
    else
        snprintf(n.text, sizeof n.text, "wheel_%d.%s", i, name);
    return n;
}

static const char *input_names[WR_N_INPUTS] = {"irregularity", "static_load", "wheel_displacement"};

void model_reset(Model *m) {
    WRState *s = &m->s;
    m->stale = 1;
    m->diverged = 0;
    memset(m->zr_last, 0, sizeof m->zr_last);
    memset(s, 0, sizeof *s);
    s->mode = MODE_INSTANTIATED;
    static const double mass[NW] = {WR_DEFAULT_WHEEL_MASS};
    static const double hertz[NW] = {WR_DEFAULT_HERTZ_CONSTANT};
    static const double k_lin[NW] = {WR_DEFAULT_LINEAR_STIFFNESS};
    static const double load[NW] = {WR_DEFAULT_STATIC_LOAD};
    for (int i = 0; i < NW; i++) {
        s->mass[i] = mass[i];
        s->hertz[i] = hertz[i];
        s->k_lin_param[i] = k_lin[i];
        s->u[i][1] = load[i];
    }
    s->start = WR_DEFAULT_START_POSITION;
    s->coupling = WR_DEFAULT_COUPLING;
    s->law = WR_DEFAULT_CONTACT_LAW;
    s->initial = WR_DEFAULT_INITIAL_STATE;
    s->speed_in = WR_DEFAULT_SPEED;
    free(m->profile_file);
    m->profile_file = copy_string(WR_DEFAULT_PROFILE_FILE);
    free_profile(m);
    if (m->buf) memset(m->buf, 0, NW * 2 * (size_t)m->n_lags * sizeof(double));
}

Model *model_new(const char *resource_dir, const LogSink *sink) {
    Model *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->sink = sink;
    if (!resource_dir) {
        LOG_ERROR(m->sink,
                  "no resource location given: the Green matrix resources/green.bin is needed");
        free(m);
        return NULL;
    }
    m->resource_dir = copy_string(resource_dir);
    if (!m->resource_dir || !load_green(m, resource_dir)) {
        model_free(m);
        return NULL;
    }
    model_reset(m);
    LOG_INFO(m->sink, "Green matrix %u x %u, V = %g m/s, dt = %g s, d = %g m, %d wheel(s)",
             m->n_rows, m->n_lags, m->speed, m->dt, m->spacing, NW);
    return m;
}

void model_free(Model *m) {
    if (!m) return;
    release_weights(m->wt);
    free(m->buf);
    free(m->xs);
    free(m->ext);
    free(m->qbuf);
    free(m->qhead);
    free(m->profile_file);
    free(m->resource_dir);
    free_profile(m);
    free(m);
}

Status model_setup(Model *m, double start_time) {
    m->s.start_time = start_time;
    return STATUS_OK;
}

static int inputs_finite(const Model *m) {
    for (int i = 0; i < NW; i++)
        for (int k = 0; k < WR_N_INPUTS; k++) {
            if (!isfinite(m->s.u[i][k]) || !isfinite(m->s.du[i][k])) {
                LOG_ERROR(m->sink, "input %s (or its derivative) is not finite (%g, %g); nothing "
                          "was advanced", wheel_var(i, input_names[k]).text, m->s.u[i][k],
                          m->s.du[i][k]);
                return 0;
            }
        }
    return 1;
}

/* Track position of wheel i's contact point after `step` steps at the matrix's speed, m
 * (periodic rows; the varying-speed FMU integrates its speed input). */
static double position_at(const Model *m, int i, int64_t step) {
    return m->s.start + (double)step * (m->speed * m->dt) - m->offset[i];
}

/* The speed range of a varying-speed FMU, with the stepper's relative slack. */
static int speed_in_range(const Model *m, double v) {
    const Provider *pv = m->rows;
    return v >= pv->speeds[0] * (1.0 - 1e-9) && v <= pv->speeds[pv->n_speeds - 1] * (1.0 + 1e-9);
}

/* Check the parameters, derive the linear law's reference, load the profile and build
 * the state at the start time from the current parameters and inputs. */
static Status initial_state(Model *m) {
    WRState *s = &m->s;
    for (int i = 0; i < NW; i++) {
        if (!(s->mass[i] > 0.0) || !isfinite(s->mass[i])) {
            LOG_ERROR(m->sink, "%s must be finite and > 0 kg, got %g",
                      wheel_var(i, "wheel_mass").text, s->mass[i]);
            return STATUS_ERROR;
        }
        if (!(s->hertz[i] > 0.0) || !isfinite(s->hertz[i])) {
            LOG_ERROR(m->sink, "%s must be finite and > 0 N/m^1.5, got %g",
                      wheel_var(i, "hertz_constant").text, s->hertz[i]);
            return STATUS_ERROR;
        }
        if (!(s->k_lin_param[i] >= 0.0) || !isfinite(s->k_lin_param[i])) {
            LOG_ERROR(m->sink, "%s must be finite and >= 0 N/m (0: Hertz tangent), got %g",
                      wheel_var(i, "linear_stiffness").text, s->k_lin_param[i]);
            return STATUS_ERROR;
        }
    }
    if (!inputs_finite(m)) return STATUS_ERROR;
    for (int i = 0; i < NW; i++)
        if (s->u[i][1] < 0.0) {
            LOG_ERROR(m->sink, "%s must be >= 0 N (downward), got %g",
                      wheel_var(i, "static_load").text, s->u[i][1]);
            return STATUS_ERROR;
        }
    double step_length = m->speed * m->dt;
    double k = s->start / step_length;
    if (m->rows->kind == 0 && (!isfinite(s->start) || fabs(k - round(k)) > 1e-6)) {
        LOG_ERROR(m->sink, "start_position %.17g m must be a multiple of the step V dt = %.6g m "
                  "(nearest: %.6g m)", s->start, step_length, round(k) * step_length);
        return STATUS_ERROR;
    }
    if (!isfinite(s->start)) {
        LOG_ERROR(m->sink, "start_position must be finite, got %g", s->start);
        return STATUS_ERROR;
    }
    s->row0 = m->rows->kind == 0 ? wrap((int64_t)llround(k), m->n_rows) : 0;
    if (m->rows->kind == 1 && (!isfinite(s->speed_in) || !speed_in_range(m, s->speed_in))) {
        LOG_ERROR(m->sink, "speed %g m/s at initialization is outside the range [%g, %g] m/s",
                  s->speed_in, m->rows->speeds[0], m->rows->speeds[m->rows->n_speeds - 1]);
        return STATUS_ERROR;
    }
    s->v_lead = m->rows->kind == 0 ? m->speed : s->speed_in;
    if (!load_profile(m, m->profile_file)) return STATUS_ERROR;
    for (int i = 0; i < NW; i++)
        if (!profile_covers(m, position_at(m, i, 0))) {
            LOG_ERROR(m->sink, "start_position %g m puts wheel %d at %g m, outside the profile "
                      "[%g, %g] m", s->start, i, position_at(m, i, 0), m->px[0],
                      m->px[m->n_profile - 1]);
            return STATUS_ERROR;
        }
    /* Stepper.__init__: the linear law about each wheel's static load at initialization */
    for (int i = 0; i < NW; i++) {
        s->p_ref[i] = s->u[i][1];
        s->k_lin[i] = s->k_lin_param[i] > 0.0
                          ? s->k_lin_param[i]
                          : 1.5 * pow(s->hertz[i], 2.0 / 3.0) * pow(s->p_ref[i], 1.0 / 3.0);
        s->d_ref[i] = pow(s->p_ref[i] / s->hertz[i], 2.0 / 3.0);
        if (s->law == 1 && !(s->k_lin[i] > 0.0)) {
            LOG_ERROR(m->sink, "the linear contact law needs %s > 0 or %s > 0 (for the Hertz "
                      "tangent)", wheel_var(i, "linear_stiffness").text,
                      wheel_var(i, "static_load").text);
            return STATUS_ERROR;
        }
    }
    for (int i = 0; i < NW; i++) m->zr_last[i] = s->u[i][0] + profile_at(m, position_at(m, i, 0));
    reset_state(m, m->zr_last);
    m->stale = 0;
    return STATUS_OK;
}

Status model_exit_initialization(Model *m) {
    Status status = m->stale ? initial_state(m) : STATUS_OK;
    if (status > STATUS_WARNING) return status;
    memset(m->s.du, 0, sizeof m->s.du);
    m->s.mode = MODE_STEPPING;
    return status;
}

/* Outputs before stepping (initialization mode): the initial state of the current
 * parameters and inputs, built on demand, so that a master passing values between FMUs
 * at initialization sees the preloaded wheel. */
static Status current(Model *m) {
    if (m->s.mode != MODE_INSTANTIATED && m->s.mode != MODE_INITIALIZATION) return STATUS_OK;
    return m->stale ? initial_state(m) : STATUS_OK;
}

/* The divergence criteria of wheelrail_ros.model.coupling, at the communication point,
 * per wheel: a non-finite state, |P| > WR_MAX_FORCE_RATIO P0 (P0: the static load at
 * initialization), or a wheel/rail gap w + z_r - z_w > WR_MAX_SEPARATION. */
static Status diverged(Model *m) {
    const WRState *s = &m->s;
    double t = model_time(m);
    for (int i = 0; i < NW; i++) {
        double gap = s->w[i] + m->zr_last[i] - s->z[i];
        Name wheel = wheel_var(i, "");
        const char *who = NW == 1 ? "" : wheel.text;
        if (!isfinite(s->p[i]) || !isfinite(s->z[i]) || !isfinite(s->v[i]) || !isfinite(s->w[i]))
            LOG_ERROR(m->sink, "%snon-finite value at t = %.6g s (P = %g N, z_w = %g m, w = %g m): "
                      "the run diverged; reset the FMU", who, t, s->p[i], s->z[i], s->w[i]);
        else if (s->p_ref[i] > 0.0 && fabs(s->p[i]) > WR_MAX_FORCE_RATIO * s->p_ref[i])
            LOG_ERROR(m->sink, "%scontact force %.4g N exceeds %g P0 at t = %.6g s: the run "
                      "diverged; reset the FMU", who, fabs(s->p[i]), (double)WR_MAX_FORCE_RATIO, t);
        else if (gap > WR_MAX_SEPARATION)
            LOG_ERROR(m->sink, "%swheel/rail gap %.3g m exceeds %g m at t = %.6g s: the run "
                      "diverged; reset the FMU", who, gap, (double)WR_MAX_SEPARATION, t);
        else
            continue;
        m->diverged = 1;
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

Status model_do_step(Model *m, double current_time, double h) {
    WRState *s = &m->s;
    if (m->diverged) {
        LOG_ERROR(m->sink, "doStep: the run diverged at t = %.6g s; reset the FMU", model_time(m));
        return STATUS_ERROR;
    }
    double dt = m->dt;
    double now = s->start_time + (double)s->step * dt;
    if (!isfinite(current_time) || fabs(current_time - now) > 1e-6 * dt) {
        LOG_ERROR(m->sink, "doStep: currentCommunicationPoint %.17g s is not the FMU's time %.17g s",
                  current_time, now);
        return STATUS_ERROR;
    }
    double q = h / dt;
    double n_sub = round(q);
    if (!(h > 0.0) || !isfinite(h) || n_sub < 1.0 || fabs(q - n_sub) > 1e-9 * n_sub ||
        n_sub > 1e12) {
        LOG_ERROR(m->sink, "doStep: communicationStepSize %.17g s must be a positive whole multiple "
                  "of dt = %.17g s; nothing was advanced", h, dt);
        return STATUS_ERROR;
    }
    int64_t n = (int64_t)n_sub;
    if (!inputs_finite(m)) return STATUS_ERROR;
    const int varying = m->rows->kind == 1;
    /* the leading contact point: on the matrix's grid, or the speed input integrated by
     * the trapezoidal rule from the present speed (VehicleStepper.trajectory) */
    const double l = m->speed * dt, x0 = m->xs[s->xhead], v0 = s->v_lead;
    double x_end = s->start + (double)(s->step + n) * l;
    if (varying) {
        double v_first = s->speed_in + s->dspeed_in * dt;
        double v_last = s->speed_in + s->dspeed_in * (n_sub * dt);
        if (!isfinite(s->dspeed_in) || !isfinite(v_last) || !speed_in_range(m, v_first) ||
            !speed_in_range(m, v_last)) {
            LOG_ERROR(m->sink, "doStep: the speed %g to %g m/s over the step leaves the range "
                      "[%g, %g] m/s; nothing was advanced", v_first, v_last, m->rows->speeds[0],
                      m->rows->speeds[m->rows->n_speeds - 1]);
            return STATUS_ERROR;
        }
        double c = 0.0, v_prev = v0;
        for (int64_t k = 1; k <= n; k++) {
            double v = s->speed_in + s->dspeed_in * ((double)k * dt);
            c += 0.5 * dt * (v_prev + v);
            v_prev = v;
        }
        x_end = x0 + c;
    }
    /* the inputs are linear over the step: check both ends before touching the state */
    for (int i = 0; i < NW; i++) {
        double p0_end = s->u[i][1] + s->du[i][1] * (n_sub * dt);
        if (s->coupling == 0 && (s->u[i][1] < 0.0 || p0_end < 0.0)) {
            LOG_ERROR(m->sink, "doStep: %s must stay >= 0 N over the step (%g to %g N); nothing "
                      "was advanced", wheel_var(i, "static_load").text, s->u[i][1], p0_end);
            return STATUS_ERROR;
        }
        if (!isfinite(p0_end) || !isfinite(s->u[i][0] + s->du[i][0] * (n_sub * dt)) ||
            !isfinite(s->u[i][2] + s->du[i][2] * (n_sub * dt))) {
            LOG_ERROR(m->sink, "doStep: an extrapolated input is not finite; nothing was advanced");
            return STATUS_ERROR;
        }
        double x_first = x0 - m->offset[i], x_last = x_end - m->offset[i];
        if (!profile_covers(m, x_first) || !profile_covers(m, x_last)) {
            Name wheel = wheel_var(i, "");
            LOG_ERROR(m->sink, "doStep: %spositions %g to %g m leave the profile [%g, %g] m; "
                      "nothing was advanced", NW == 1 ? "" : wheel.text, x_first, x_last,
                      m->px[0], m->px[m->n_profile - 1]);
            return STATUS_ERROR;
        }
    }
    for (int i = 0; i < NW; i++) s->contact_loss[i] = 0;
    double zr[NW], p0[NW], zw[NW];
    double c = 0.0, v_prev = v0;
    for (int64_t k = 1; k <= n; k++) {
        double tau = (double)k * dt; /* time since the communication point */
        double x_lead;
        if (varying) {
            double v = s->speed_in + s->dspeed_in * tau;
            c += 0.5 * dt * (v_prev + v);
            v_prev = v;
            x_lead = x0 + c;
        } else {
            x_lead = s->start + (double)(s->step + 1) * l;
        }
        for (int i = 0; i < NW; i++) {
            zr[i] = s->u[i][0] + s->du[i][0] * tau;
            if (m->n_profile) zr[i] = zr[i] + profile_at(m, x_lead - m->offset[i]);
            p0[i] = s->u[i][1] + s->du[i][1] * tau;
            zw[i] = s->u[i][2] + s->du[i][2] * tau;
        }
        advance(m, zr, p0, zw, x_lead);
        memcpy(m->zr_last, zr, sizeof zr);
    }
    /* the speed the next step starts from, as the stepper takes it: the last one given (the
     * last step's chord would shift the contact point by a dt^2/4 per communication step) */
    s->v_lead = varying ? v_prev : s->v_lead;
    /* a derivative is valid for one step only (and is cleared by setting the input) */
    memset(s->du, 0, sizeof s->du);
    s->dspeed_in = 0.0;
    return diverged(m);
}

void model_set_mode(Model *m, Mode mode) { m->s.mode = mode; }

/* ============================================================== variables */

Mode model_mode(const Model *m) { return m->s.mode; }

double model_time(const Model *m) { return m->s.start_time + (double)m->s.step * m->dt; }

VariableType model_variable_type(uint32_t vr) {
    uint32_t i, k;
    if (!decode(vr, &i, &k)) return TYPE_NONE;
    switch (k) {
    case VR_IRREGULARITY: case VR_STATIC_LOAD: case VR_WHEEL_DISPLACEMENT:
    case VR_CONTACT_FORCE: case VR_WHEEL_DISPLACEMENT_OUT: case VR_RAIL_DISPLACEMENT:
    case VR_SLEEPER_DISPLACEMENT: case VR_POSITION: case VR_WHEEL_VELOCITY: case VR_OFFSET:
    case VR_WHEEL_MASS: case VR_HERTZ_CONSTANT: case VR_LINEAR_STIFFNESS:
    case VR_START_POSITION: case VR_SPEED: case VR_DT: case VR_SPACING:
    case VR_SPEED_IN: case VR_SPEED_MIN: case VR_SPEED_MAX:
        return TYPE_FLOAT64;
    case VR_COUPLING: case VR_CONTACT_LAW: case VR_INITIAL_STATE: return TYPE_ENUMERATION;
    case VR_N_POSITIONS: case VR_N_LAGS: case VR_SPEED_REJECTIONS: return TYPE_INT32;
    case VR_CONTACT_LOSS: case VR_WHEEL_INSIDE: case VR_PRELOADED: case VR_LINEAR_CONTACT:
        return TYPE_BOOLEAN;
    case VR_PROFILE_FILE: case VR_PARAMETER_HASH: return TYPE_STRING;
    default: return TYPE_NONE;
    }
}

/* The min/max of the modelDescription: an input outside is used, with a warning. */
static Status input_range(Model *m, uint32_t i, uint32_t k, double value) {
    static const double lo[WR_N_INPUTS] = {-WR_MAX_IRREGULARITY, 0.0, -WR_MAX_DISPLACEMENT};
    static const double hi[WR_N_INPUTS] = {WR_MAX_IRREGULARITY, WR_MAX_STATIC_LOAD,
                                           WR_MAX_DISPLACEMENT};
    if (!(value >= lo[k] && value <= hi[k]) && isfinite(value)) {
        LOG_WARNING(m->sink, "input %s = %g is outside its range [%g, %g]",
                    wheel_var((int)i, input_names[k]).text, value, lo[k], hi[k]);
        return STATUS_WARNING;
    }
    return STATUS_OK;
}

static Status bad_vr(Model *m, const char *what, uint32_t vr) {
    LOG_ERROR(m->sink, "%s: no such variable (value reference %u)", what, vr);
    return STATUS_ERROR;
}

static int can_set_parameter(Model *m, const char *name) {
    if (m->s.mode == MODE_INSTANTIATED || m->s.mode == MODE_INITIALIZATION) {
        m->stale = 1;
        return 1;
    }
    LOG_ERROR(m->sink, "%s is a fixed parameter: set it before exitInitializationMode", name);
    return 0;
}

Status model_get_float64(Model *m, uint32_t vr, double *value) {
    const WRState *s = &m->s;
    uint32_t i, k;
    if (!decode(vr, &i, &k)) return bad_vr(m, "getReal", vr);
    if ((k >= VR_CONTACT_FORCE && k <= VR_WHEEL_VELOCITY) || k == VR_POSITION) {
        Status status = current(m);
        if (status > STATUS_WARNING) return status;
    }
    switch (k) {
    case VR_IRREGULARITY: case VR_STATIC_LOAD: case VR_WHEEL_DISPLACEMENT:
        *value = s->u[i][k];
        break;
    case VR_CONTACT_FORCE: *value = s->p[i]; break;
    case VR_WHEEL_DISPLACEMENT_OUT: *value = s->z[i]; break;
    case VR_RAIL_DISPLACEMENT: *value = s->w[i]; break;
    case VR_SLEEPER_DISPLACEMENT: *value = sleeper_displacement(m); break;
    case VR_POSITION: *value = m->xs[s->xhead] - m->offset[i]; break;
    case VR_SPEED_IN: *value = s->speed_in; break;
    case VR_SPEED_MIN: *value = m->rows->speeds[0]; break;
    case VR_SPEED_MAX: *value = m->rows->speeds[m->rows->n_speeds - 1]; break;
    case VR_WHEEL_VELOCITY: *value = s->v[i]; break;
    case VR_OFFSET: *value = m->offset[i]; break;
    case VR_WHEEL_MASS: *value = s->mass[i]; break;
    case VR_HERTZ_CONSTANT: *value = s->hertz[i]; break;
    case VR_LINEAR_STIFFNESS: *value = s->k_lin_param[i]; break;
    case VR_START_POSITION: *value = s->start; break;
    case VR_SPEED: *value = m->speed; break;
    case VR_DT: *value = m->dt; break;
    case VR_SPACING: *value = m->spacing; break;
    default: return bad_vr(m, "getReal", vr);
    }
    return STATUS_OK;
}

Status model_set_float64(Model *m, uint32_t vr, double value) {
    WRState *s = &m->s;
    uint32_t i, k;
    if (!decode(vr, &i, &k)) return bad_vr(m, "setReal", vr);
    double *target;
    const char *name;
    switch (k) {
    case VR_IRREGULARITY:
    case VR_STATIC_LOAD:
    case VR_WHEEL_DISPLACEMENT:
        /* checked (finite, P0 >= 0) at the next doStep, which refuses it */
        s->u[i][k] = value;
        s->du[i][k] = 0.0;
        m->stale = 1;
        return input_range(m, i, k, value);
    case VR_SPEED_IN:
        /* as the node: a speed outside the range is refused (logged, counted), the FMU
         * keeps the last one it took */
        if (!isfinite(value) || !speed_in_range(m, value)) {
            s->speed_rejections++;
            LOG_WARNING(m->sink, "speed %g m/s is outside the range [%g, %g] m/s of the Green "
                        "matrices: refused (%lld so far), the FMU keeps %g m/s", value,
                        m->rows->speeds[0], m->rows->speeds[m->rows->n_speeds - 1],
                        (long long)s->speed_rejections, s->speed_in);
            return STATUS_WARNING;
        }
        s->speed_in = value;
        s->dspeed_in = 0.0;
        m->stale = 1;
        return STATUS_OK;
    case VR_WHEEL_MASS: target = &s->mass[i], name = "wheel_mass"; break;
    case VR_HERTZ_CONSTANT: target = &s->hertz[i], name = "hertz_constant"; break;
    case VR_LINEAR_STIFFNESS: target = &s->k_lin_param[i], name = "linear_stiffness"; break;
    case VR_START_POSITION: target = &s->start, name = "start_position"; break;
    case VR_CONTACT_FORCE: case VR_WHEEL_DISPLACEMENT_OUT: case VR_RAIL_DISPLACEMENT:
    case VR_SLEEPER_DISPLACEMENT: case VR_POSITION: case VR_WHEEL_VELOCITY: case VR_OFFSET:
    case VR_SPEED: case VR_DT: case VR_SPACING: case VR_SPEED_MIN: case VR_SPEED_MAX:
        LOG_ERROR(m->sink, "setReal: value reference %u is an output or a constant", vr);
        return STATUS_ERROR;
    default: return bad_vr(m, "setReal", vr);
    }
    if (!can_set_parameter(m, k == VR_START_POSITION ? name : wheel_var((int)i, name).text))
        return STATUS_ERROR;
    *target = value;
    return STATUS_OK;
}

Status model_set_input_derivative(Model *m, uint32_t vr, int order, double value) {
    uint32_t i, k;
    if (!decode(vr, &i, &k) || (k > VR_WHEEL_DISPLACEMENT && k != VR_SPEED_IN)) {
        LOG_ERROR(m->sink, "setRealInputDerivatives: value reference %u is not a Real input", vr);
        return STATUS_ERROR;
    }
    if (order != 1) {
        LOG_ERROR(m->sink, "setRealInputDerivatives: only order 1 is supported, got %d", order);
        return STATUS_ERROR;
    }
    if (k == VR_SPEED_IN)
        m->s.dspeed_in = value;
    else
        m->s.du[i][k] = value;
    return STATUS_OK;
}

Status model_get_integer(Model *m, uint32_t vr, int64_t *value) {
    switch (vr) {
    case VR_COUPLING: *value = m->s.coupling; break;
    case VR_CONTACT_LAW: *value = m->s.law; break;
    case VR_INITIAL_STATE: *value = m->s.initial; break;
    case VR_N_POSITIONS: *value = (int)m->n_rows; break;
    case VR_N_LAGS: *value = (int)m->n_lags; break;
    case VR_SPEED_REJECTIONS:
        if (!WR_VARYING_SPEED) return bad_vr(m, "getInteger", vr);
        *value = m->s.speed_rejections;
        break;
    default: return bad_vr(m, "getInteger", vr);
    }
    return STATUS_OK;
}

Status model_set_integer(Model *m, uint32_t vr, int64_t value) {
    static const char *names[] = {"coupling", "contact_law", "initial_state"};
    int *target;
    switch (vr) {
    case VR_COUPLING: target = &m->s.coupling; break;
    case VR_CONTACT_LAW: target = &m->s.law; break;
    case VR_INITIAL_STATE: target = &m->s.initial; break;
    case VR_N_POSITIONS: case VR_N_LAGS: case VR_SPEED_REJECTIONS:
        LOG_ERROR(m->sink, "setInteger: value reference %u is a constant or an output", vr);
        return STATUS_ERROR;
    default: return bad_vr(m, "setInteger", vr);
    }
    const char *name = names[vr - VR_COUPLING];
    if (!can_set_parameter(m, name)) return STATUS_ERROR;
    if (value != 0 && value != 1) {
        LOG_ERROR(m->sink, "%s must be 0 or 1, got %lld", name, (long long)value);
        return STATUS_ERROR;
    }
    *target = (int)value;
    return STATUS_OK;
}

Status model_get_boolean(Model *m, uint32_t vr, int *value) {
    uint32_t i, k;
    if (!decode(vr, &i, &k)) return bad_vr(m, "getBoolean", vr);
    switch (k) {
    case VR_CONTACT_LOSS: {
        Status status = current(m);
        if (status > STATUS_WARNING) return status;
        *value = m->s.contact_loss[i];
        break;
    }
    case VR_WHEEL_INSIDE: *value = m->s.coupling == 0; break;
    case VR_PRELOADED: *value = m->s.initial == 1; break;
    case VR_LINEAR_CONTACT: *value = m->s.law == 1; break;
    default: return bad_vr(m, "getBoolean", vr);
    }
    return STATUS_OK;
}

Status model_set_boolean(Model *m, uint32_t vr, int value) {
    static const char *names[] = {"wheel_inside", "preloaded", "linear_contact"};
    int *target;
    uint32_t i, k;
    if (!decode(vr, &i, &k)) return bad_vr(m, "setBoolean", vr);
    switch (k) {
    case VR_WHEEL_INSIDE: target = &m->s.coupling; value = !value; break;
    case VR_PRELOADED: target = &m->s.initial; value = value != 0; break;
    case VR_LINEAR_CONTACT: target = &m->s.law; value = value != 0; break;
    case VR_CONTACT_LOSS:
        LOG_ERROR(m->sink, "setBoolean: %s is an output", wheel_var((int)i, "contact_loss").text);
        return STATUS_ERROR;
    default: return bad_vr(m, "setBoolean", vr);
    }
    if (!can_set_parameter(m, names[k - VR_WHEEL_INSIDE])) return STATUS_ERROR;
    *target = value;
    return STATUS_OK;
}

Status model_get_string(Model *m, uint32_t vr, const char **value) {
    switch (vr) {
    case VR_PROFILE_FILE: *value = m->profile_file ? m->profile_file : ""; break;
    case VR_PARAMETER_HASH: *value = m->hash; break;
    default: return bad_vr(m, "getString", vr);
    }
    return STATUS_OK;
}

Status model_set_string(Model *m, uint32_t vr, const char *value) {
    if (vr == VR_PARAMETER_HASH) {
        LOG_ERROR(m->sink, "setString: parameter_hash is a constant");
        return STATUS_ERROR;
    }
    if (vr != VR_PROFILE_FILE) return bad_vr(m, "setString", vr);
    if (!can_set_parameter(m, "profile_file")) return STATUS_ERROR;
    char *copy = copy_string(value ? value : "");
    if (!copy) return STATUS_ERROR;
    free(m->profile_file);
    m->profile_file = copy;
    return STATUS_OK;
}

/* ============================================================== the state as bytes */

/* The WRState struct, then the force histories (NW x 2 n_lags doubles): for the same
 * binary (cosimulation.c adds a version, the FMU's token and a checksum when serializing). */
static size_t history_bytes(const Model *m) { return NW * 2 * (size_t)m->n_lags * sizeof(double); }

static size_t positions_bytes(const Model *m) { return (size_t)m->n_lags * sizeof(double); }

size_t model_state_size(const Model *m) {
    return sizeof(WRState) + history_bytes(m) + positions_bytes(m);
}

void model_state_save(const Model *m, unsigned char *bytes) {
    memcpy(bytes, &m->s, sizeof(WRState));
    memcpy(bytes + sizeof(WRState), m->buf, history_bytes(m));
    memcpy(bytes + sizeof(WRState) + history_bytes(m), m->xs, positions_bytes(m));
}

Status model_state_restore(Model *m, const unsigned char *bytes, size_t size) {
    if (size != model_state_size(m)) {
        LOG_ERROR(m->sink, "setFMUstate: the state belongs to an FMU with another Green matrix");
        return STATUS_ERROR;
    }
    WRState s;
    memcpy(&s, bytes, sizeof s);
    /* the profile is loaded at initialization; a stepping state needs it loaded */
    if (s.mode == MODE_STEPPING && m->s.mode != MODE_STEPPING && m->s.mode != MODE_TERMINATED) {
        LOG_ERROR(m->sink, "setFMUstate: a state taken while stepping can only be restored into "
                  "an initialized instance");
        return STATUS_ERROR;
    }
    m->s = s;
    memcpy(m->buf, bytes + sizeof(WRState), history_bytes(m));
    memcpy(m->xs, bytes + sizeof(WRState) + history_bytes(m), positions_bytes(m));
    q_rebuild(m); /* the filtered forces of decimated rows follow from the histories */
    m->stale = s.mode == MODE_INSTANTIATED || s.mode == MODE_INITIALIZATION;
    m->diverged = 0;
    return STATUS_OK;
}
