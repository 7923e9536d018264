/* QuarterVehicle model: see vehicle.h. */
#include "vehicle.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

/* ------------------------------------------------------------------ matrix exponential */

static void matmul(int n, const double *a, const double *b, double *c) {
    double t[QV_MAX * QV_MAX];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int l = 0; l < n; l++) s += a[i * n + l] * b[l * n + j];
            t[i * n + j] = s;
        }
    memcpy(c, t, sizeof(double) * (size_t)(n * n));
}

/* Solve d x = b for x (n x n, partial pivoting), b overwritten by x; d destroyed. */
static void solve(int n, double *d, double *b) {
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int r = col + 1; r < n; r++)
            if (fabs(d[r * n + col]) > fabs(d[piv * n + col])) piv = r;
        if (piv != col)
            for (int j = 0; j < n; j++) {
                double t = d[col * n + j];
                d[col * n + j] = d[piv * n + j];
                d[piv * n + j] = t;
                t = b[col * n + j];
                b[col * n + j] = b[piv * n + j];
                b[piv * n + j] = t;
            }
        for (int r = col + 1; r < n; r++) {
            double f = d[r * n + col] / d[col * n + col];
            for (int j = col; j < n; j++) d[r * n + j] -= f * d[col * n + j];
            for (int j = 0; j < n; j++) b[r * n + j] -= f * b[col * n + j];
        }
    }
    for (int col = n - 1; col >= 0; col--)
        for (int j = 0; j < n; j++) {
            double s = b[col * n + j];
            for (int l = col + 1; l < n; l++) s -= d[col * n + l] * b[l * n + j];
            b[col * n + j] = s / d[col * n + col];
        }
}

/* expm(a) by the [6/6] Pade approximant of a / 2^s (infinity norm <= 0.5), squared s times. */
void qv_expm(int n, const double *a, double *e) {
    double norm = 0.0;
    for (int i = 0; i < n; i++) {
        double row = 0.0;
        for (int j = 0; j < n; j++) row += fabs(a[i * n + j]);
        if (row > norm) norm = row;
    }
    int s = 0;
    if (norm > 0.5) s = (int)ceil(log2(norm / 0.5));
    double scale = ldexp(1.0, -s);
    double x[QV_MAX * QV_MAX], p[QV_MAX * QV_MAX], num[QV_MAX * QV_MAX], den[QV_MAX * QV_MAX];
    for (int i = 0; i < n * n; i++) x[i] = a[i] * scale;
    double c = 1.0;
    for (int i = 0; i < n * n; i++) num[i] = den[i] = 0.0;
    for (int i = 0; i < n; i++) num[i * n + i] = den[i * n + i] = 1.0;
    memcpy(p, x, sizeof p);
    for (int j = 1; j <= 6; j++) {
        c *= (double)(6 - j + 1) / (double)(j * (12 - j + 1));
        double sign = (j % 2) ? -1.0 : 1.0;
        for (int i = 0; i < n * n; i++) {
            num[i] += c * p[i];
            den[i] += sign * c * p[i];
        }
        if (j < 6) matmul(n, p, x, p);
    }
    solve(n, den, num);
    for (int i = 0; i < s; i++) matmul(n, num, num, num);
    memcpy(e, num, sizeof(double) * (size_t)(n * n));
}

/* ------------------------------------------------------------------ the model */

void qv_log(const QVModel *m, QVStatus status, const char *category, const char *message) {
    if (m->logger && (status != QV_OK || m->logging_on)) m->logger(m->log_env, status, category, message);
}

#define LOG_ERROR(m, ...)                                                                      \
    do {                                                                                       \
        char buf_[512];                                                                        \
        snprintf(buf_, sizeof buf_, __VA_ARGS__);                                              \
        qv_log(m, QV_ERROR, "logStatusError", buf_);                                           \
    } while (0)

void qv_set_defaults(QVModel *m) {
    m->mode = QV_INSTANTIATED;
    m->start_time = m->time = 0.0;
    m->ms = QV_DEFAULT_SPRUNG_MASS;
    m->mu = QV_DEFAULT_UNSPRUNG_MASS;
    m->k = QV_DEFAULT_STIFFNESS;
    m->c = QV_DEFAULT_DAMPING;
    m->g = QV_DEFAULT_GRAVITY;
    m->z0 = 0.0;
    m->coupling = QV_DEFAULT_COUPLING;
    memset(m->x, 0, sizeof m->x);
    m->p_in = (m->ms + m->mu) * m->g;
    m->zu_in = m->vu_in = 0.0;
    m->h_cached = 0.0;
}

QVModel *qv_new(QVLogger logger, void *log_env, int logging_on) {
    QVModel *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->logger = logger;
    m->log_env = log_env;
    m->logging_on = logging_on;
    qv_set_defaults(m);
    return m;
}

void qv_free(QVModel *m) { free(m); }

QVStatus qv_setup(QVModel *m, double start_time) {
    if (m->mode != QV_INSTANTIATED) {
        LOG_ERROR(m, "setupExperiment: only after instantiation");
        return QV_ERROR;
    }
    m->start_time = m->time = start_time;
    return QV_OK;
}

QVStatus qv_enter_initialization(QVModel *m) {
    if (m->mode != QV_INSTANTIATED) {
        LOG_ERROR(m, "enterInitializationMode: only after instantiation");
        return QV_ERROR;
    }
    m->mode = QV_INITIALIZATION;
    return QV_OK;
}

QVStatus qv_exit_initialization(QVModel *m) {
    if (m->mode != QV_INITIALIZATION) {
        LOG_ERROR(m, "exitInitializationMode: not in initialization mode");
        return QV_ERROR;
    }
    const double v[] = {m->ms, m->mu, m->k, m->c, m->g, m->z0};
    const char *names[] = {"sprung_mass", "unsprung_mass", "stiffness", "damping", "gravity",
                           "initial_displacement"};
    for (int i = 0; i < 6; i++)
        if (!isfinite(v[i]) || (i < 2 ? v[i] <= 0.0 : (i < 5 && v[i] < 0.0))) {
            LOG_ERROR(m, "%s = %g must be finite and %s", names[i], v[i], i < 2 ? "> 0" : ">= 0");
            return QV_ERROR;
        }
    /* static equilibrium at rest with the wheel at z0: z_s = z_u = z0 */
    m->x[0] = m->z0;
    m->x[1] = 0.0;
    m->x[2] = m->coupling == 0 ? m->z0 : 0.0;
    m->x[3] = 0.0;
    m->h_cached = 0.0;
    m->mode = QV_STEPPING;
    return QV_OK;
}

/* The hold matrices F, G over h: expm([[A, B], [0, 0]] h) (vehicle.py _system). */
static void hold_matrices(QVModel *m, double h) {
    double a[QV_MAX * QV_MAX] = {0.0}, e[QV_MAX * QV_MAX];
    double ms = m->ms, mu = m->mu, k = m->k, c = m->c, g = m->g;
    int ns = m->coupling == 0 ? 4 : 2, ni = m->coupling == 0 ? 2 : 3, n = ns + ni;
#define A(i, j) a[(i) * n + (j)]
    if (m->coupling == 0) {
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
    for (int i = 0; i < n * n; i++) a[i] *= h;
    qv_expm(n, a, e);
    for (int i = 0; i < ns; i++) {
        for (int j = 0; j < ns; j++) m->F[i][j] = e[i * n + j];
        for (int j = 0; j < ni; j++) m->G[i][j] = e[i * n + ns + j];
    }
    m->h_cached = h;
}

QVStatus qv_do_step(QVModel *m, double current_time, double h) {
    if (m->mode != QV_STEPPING) {
        LOG_ERROR(m, "doStep: the FMU is not initialized");
        return QV_ERROR;
    }
    if (!isfinite(current_time) || fabs(current_time - m->time) > 1e-9 * (fabs(h) + 1e-300) + 1e-12) {
        LOG_ERROR(m, "doStep: currentCommunicationPoint %.17g s is not the FMU's time %.17g s",
                  current_time, m->time);
        return QV_ERROR;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        LOG_ERROR(m, "doStep: communicationStepSize %.17g s must be finite and > 0", h);
        return QV_ERROR;
    }
    int ns = m->coupling == 0 ? 4 : 2;
    double u[3];
    if (m->coupling == 0)
        u[0] = 1.0, u[1] = m->p_in, u[2] = 0.0;
    else
        u[0] = 1.0, u[1] = m->zu_in, u[2] = m->vu_in;
    if (!isfinite(u[1]) || !isfinite(u[2])) {
        LOG_ERROR(m, "doStep: an input is not finite; nothing was advanced");
        return QV_ERROR;
    }
    if (h != m->h_cached) hold_matrices(m, h);
    int ni = m->coupling == 0 ? 2 : 3;
    double x[4];
    for (int i = 0; i < ns; i++) {
        double s = 0.0;
        for (int j = 0; j < ns; j++) s += m->F[i][j] * m->x[j];
        double t = 0.0;
        for (int j = 0; j < ni; j++) t += m->G[i][j] * u[j];
        x[i] = s + t;
    }
    memcpy(m->x, x, sizeof(double) * (size_t)ns);
    m->time = current_time + h;
    return QV_OK;
}

static double wheel_load(const QVModel *m) {
    double zu = m->coupling == 0 ? m->x[2] : m->zu_in;
    double vu = m->coupling == 0 ? m->x[3] : m->vu_in;
    return m->mu * m->g + (m->ms * m->g + m->k * (m->x[0] - zu) + m->c * (m->x[1] - vu));
}

QVStatus qv_get_real(QVModel *m, uint32_t vr, double *value) {
    int init = m->mode == QV_INSTANTIATED || m->mode == QV_INITIALIZATION;
    double zs = init ? m->z0 : m->x[0], vs = init ? 0.0 : m->x[1];
    switch (vr) {
    case VR_CONTACT_FORCE: *value = m->p_in; return QV_OK;
    case VR_WHEEL_DISPLACEMENT_IN: *value = m->zu_in; return QV_OK;
    case VR_WHEEL_VELOCITY_IN: *value = m->vu_in; return QV_OK;
    case VR_WHEEL_DISPLACEMENT:
        *value = m->coupling == 1 ? m->zu_in : (init ? m->z0 : m->x[2]);
        return QV_OK;
    case VR_WHEEL_VELOCITY:
        *value = m->coupling == 1 ? m->vu_in : (init ? 0.0 : m->x[3]);
        return QV_OK;
    case VR_WHEEL_LOAD:
        if (init) {
            double zu = m->coupling == 0 ? m->z0 : m->zu_in, vu = m->coupling == 0 ? 0.0 : m->vu_in;
            *value = m->mu * m->g + (m->ms * m->g + m->k * (zs - zu) + m->c * (vs - vu));
        } else {
            *value = wheel_load(m);
        }
        return QV_OK;
    case VR_SPRUNG_DISPLACEMENT: *value = zs; return QV_OK;
    case VR_SPRUNG_VELOCITY: *value = vs; return QV_OK;
    case VR_SPRUNG_MASS: *value = m->ms; return QV_OK;
    case VR_UNSPRUNG_MASS: *value = m->mu; return QV_OK;
    case VR_STIFFNESS: *value = m->k; return QV_OK;
    case VR_DAMPING: *value = m->c; return QV_OK;
    case VR_GRAVITY: *value = m->g; return QV_OK;
    case VR_INITIAL_DISPLACEMENT: *value = m->z0; return QV_OK;
    default: LOG_ERROR(m, "getReal: no such variable (value reference %u)", vr); return QV_ERROR;
    }
}

QVStatus qv_set_real(QVModel *m, uint32_t vr, double value) {
    int param = m->mode == QV_INSTANTIATED || m->mode == QV_INITIALIZATION;
    double *p = NULL;
    switch (vr) {
    case VR_CONTACT_FORCE: m->p_in = value; return QV_OK;
    case VR_WHEEL_DISPLACEMENT_IN: m->zu_in = value; return QV_OK;
    case VR_WHEEL_VELOCITY_IN: m->vu_in = value; return QV_OK;
    case VR_SPRUNG_MASS: p = &m->ms; break;
    case VR_UNSPRUNG_MASS: p = &m->mu; break;
    case VR_STIFFNESS: p = &m->k; break;
    case VR_DAMPING: p = &m->c; break;
    case VR_GRAVITY: p = &m->g; break;
    case VR_INITIAL_DISPLACEMENT: p = &m->z0; break;
    default: LOG_ERROR(m, "setReal: no such variable or not settable (value reference %u)", vr);
        return QV_ERROR;
    }
    if (!param) {
        LOG_ERROR(m, "setReal: value reference %u is a fixed parameter: set it before "
                  "exitInitializationMode", vr);
        return QV_ERROR;
    }
    *p = value;
    return QV_OK;
}

QVStatus qv_get_integer(QVModel *m, uint32_t vr, int *value) {
    if (vr != VR_COUPLING) {
        LOG_ERROR(m, "getInteger: no such variable (value reference %u)", vr);
        return QV_ERROR;
    }
    *value = m->coupling;
    return QV_OK;
}

QVStatus qv_set_integer(QVModel *m, uint32_t vr, int value) {
    if (vr != VR_COUPLING) {
        LOG_ERROR(m, "setInteger: no such variable (value reference %u)", vr);
        return QV_ERROR;
    }
    if (m->mode != QV_INSTANTIATED && m->mode != QV_INITIALIZATION) {
        LOG_ERROR(m, "coupling is a fixed parameter: set it before exitInitializationMode");
        return QV_ERROR;
    }
    if (value != 0 && value != 1) {
        LOG_ERROR(m, "coupling must be 0 (displacement) or 1 (wheel inside), got %d", value);
        return QV_ERROR;
    }
    m->coupling = value;
    return QV_OK;
}
