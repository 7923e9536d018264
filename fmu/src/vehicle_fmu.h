/* What the vehicle FMUs (fmu/vehicle: QuarterVehicle, fmu/bogie: BogieVehicle) have in
 * common behind model.h: a linear model with a `coupling` enumeration (0 displacement,
 * 1 wheel inside, also the Boolean `wheel_inside`), held inputs, an exact hold over each
 * communication step (expm of the augmented system, expm.h), no strings, no input
 * derivatives and a state without pointers. Each model.c keeps its physics (system
 * matrix, start values, variables); this file has the rest once.
 *
 * Include it once, in the model.c of a vehicle FMU, after defining its state type (a
 * struct without pointers with at least the members Mode mode; double start_time, time;
 * int coupling) and `#define VEHICLE_STATE <that type>`. It defines struct Model (the
 * log sink and the state `s`, whose bytes are the FMU state), the value references of
 * the coupling, the model.h functions model_new, model_free, model_mode, model_time,
 * model_set_mode, model_setup, model_get/set_integer, model_get/set_boolean,
 * model_get/set_string, model_set_input_derivative, model_state_size/save/restore, and
 * the helpers below for the rest (model_reset, model_exit_initialization,
 * model_do_step, model_get/set_float64 and model_variable_type stay in model.c).
 */
#ifndef WHEELRAIL_VEHICLE_FMU_H
#define WHEELRAIL_VEHICLE_FMU_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "expm.h"
#include "model.h"

struct Model {
    const LogSink *sink;
    VEHICLE_STATE s;
};

/* The value references of the coupling parameter, the same in every vehicle FMU's
 * modelDescription. */
enum {
    VR_COUPLING = 40,    /* enumeration parameter: 0 displacement, 1 wheel inside */
    VR_WHEEL_INSIDE = 51 /* the same as a Boolean (coupling == 1) */
};

/* ------------------------------------------------------------------ helpers */

static int vehicle_in_setup(const Model *m) {
    return m->s.mode == MODE_INSTANTIATED || m->s.mode == MODE_INITIALIZATION;
}

static Status no_variable(Model *m, const char *what, uint32_t vr) {
    LOG_ERROR(m->sink, "%s: no such variable (value reference %u)", what, vr);
    return STATUS_ERROR;
}

/* The min/max of the modelDescription: an input outside is used, with a warning. */
static Status input_range(Model *m, const char *name, double value, double lo, double hi) {
    if (value >= lo && value <= hi) return STATUS_OK;
    if (isfinite(value))
        LOG_WARNING(m->sink, "input %s = %g is outside its range [%g, %g]", name, value, lo, hi);
    return isfinite(value) ? STATUS_WARNING : STATUS_OK; /* not finite: doStep refuses it */
}

/* Setting a fixed parameter while stepping is an error. */
static Status fixed_parameter(Model *m, const char *name) {
    if (vehicle_in_setup(m)) return STATUS_OK;
    LOG_ERROR(m->sink, "setReal: %s is a fixed parameter: set it before exitInitializationMode",
              name);
    return STATUS_ERROR;
}

/* Check doStep's arguments and the held inputs u[1 .. ni-1] (u[0] = 1, the constant). */
static Status check_step(Model *m, double current_time, double h, const double *u, int ni) {
    if (!isfinite(current_time) || fabs(current_time - m->s.time) > 1e-9 * (fabs(h) + 1e-300) + 1e-12) {
        LOG_ERROR(m->sink, "doStep: currentCommunicationPoint %.17g s is not the FMU's time %.17g s",
                  current_time, m->s.time);
        return STATUS_ERROR;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        LOG_ERROR(m->sink, "doStep: communicationStepSize %.17g s must be finite and > 0", h);
        return STATUS_ERROR;
    }
    for (int j = 1; j < ni; j++)
        if (!isfinite(u[j])) {
            LOG_ERROR(m->sink, "doStep: an input is not finite; nothing was advanced");
            return STATUS_ERROR;
        }
    return STATUS_OK;
}

/* The hold matrices over h from the augmented system a = [[A, B], [0, 0]] (n = ns + ni,
 * row-major, overwritten): [F G] = the first ns rows of expm(a h); F is ns x ns with row
 * stride ldf, G ns x ni with row stride ldg. */
static void hold_matrices_of(int ns, int ni, double *a, double h, double *f, int ldf, double *g,
                             int ldg) {
    int n = ns + ni;
    double e[EXPM_MAX * EXPM_MAX];
    for (int i = 0; i < n * n; i++) a[i] *= h;
    expm(n, a, e);
    for (int i = 0; i < ns; i++) {
        for (int j = 0; j < ns; j++) f[i * ldf + j] = e[i * n + j];
        for (int j = 0; j < ni; j++) g[i * ldg + j] = e[i * n + ns + j];
    }
}

/* x <- F x + G u (the exact hold with u held), then the FMU's time is t + h. */
static void hold_advance(Model *m, int ns, int ni, const double *f, int ldf, const double *g,
                         int ldg, double *x, const double *u, double t, double h) {
    double y[EXPM_MAX];
    for (int i = 0; i < ns; i++) {
        double s = 0.0;
        for (int j = 0; j < ns; j++) s += f[i * ldf + j] * x[j];
        double r = 0.0;
        for (int j = 0; j < ni; j++) r += g[i * ldg + j] * u[j];
        y[i] = s + r;
    }
    memcpy(x, y, sizeof(double) * (size_t)ns);
    m->s.time = t + h;
}

/* ------------------------------------------------------------------ model.h */

Model *model_new(const char *resource_dir, const LogSink *sink) {
    (void)resource_dir; /* no resources */
    Model *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->sink = sink;
    model_reset(m);
    return m;
}

void model_free(Model *m) { free(m); }

Mode model_mode(const Model *m) { return m->s.mode; }

double model_time(const Model *m) { return m->s.time; }

void model_set_mode(Model *m, Mode mode) { m->s.mode = mode; }

Status model_setup(Model *m, double start_time) {
    m->s.start_time = m->s.time = start_time;
    return STATUS_OK;
}

Status model_get_integer(Model *m, uint32_t vr, int64_t *value) {
    if (vr != VR_COUPLING) return no_variable(m, "getInteger", vr);
    *value = m->s.coupling;
    return STATUS_OK;
}

Status model_set_integer(Model *m, uint32_t vr, int64_t value) {
    if (vr != VR_COUPLING) return no_variable(m, "setInteger", vr);
    if (!vehicle_in_setup(m)) {
        LOG_ERROR(m->sink, "coupling is a fixed parameter: set it before exitInitializationMode");
        return STATUS_ERROR;
    }
    if (value != 0 && value != 1) {
        LOG_ERROR(m->sink, "coupling must be 0 (displacement) or 1 (wheel inside), got %lld",
                  (long long)value);
        return STATUS_ERROR;
    }
    m->s.coupling = (int)value;
    return STATUS_OK;
}

Status model_get_boolean(Model *m, uint32_t vr, int *value) {
    if (vr != VR_WHEEL_INSIDE) return no_variable(m, "getBoolean", vr);
    *value = m->s.coupling == 1;
    return STATUS_OK;
}

Status model_set_boolean(Model *m, uint32_t vr, int value) { /* wheel_inside: the coupling */
    return vr == VR_WHEEL_INSIDE ? model_set_integer(m, VR_COUPLING, value != 0)
                                 : no_variable(m, "setBoolean", vr);
}

Status model_get_string(Model *m, uint32_t vr, const char **value) {
    (void)value;
    return no_variable(m, "getString", vr);
}

Status model_set_string(Model *m, uint32_t vr, const char *value) {
    (void)value;
    return no_variable(m, "setString", vr);
}

Status model_set_input_derivative(Model *m, uint32_t vr, int order, double value) {
    (void)vr, (void)order, (void)value;
    LOG_ERROR(m->sink, "setRealInputDerivatives: the inputs are held over a step "
              "(canInterpolateInputs = false)");
    return STATUS_ERROR;
}

/* The FMU state: the bytes of m->s (cosimulation.c adds a version, the FMU's token and
 * a checksum when serializing). */
size_t model_state_size(const Model *m) { return sizeof m->s; }

void model_state_save(const Model *m, unsigned char *bytes) { memcpy(bytes, &m->s, sizeof m->s); }

Status model_state_restore(Model *m, const unsigned char *bytes, size_t size) {
    if (size != sizeof m->s) {
        LOG_ERROR(m->sink, "setFMUstate: not a state of this FMU (%zu bytes)", size);
        return STATUS_ERROR;
    }
    memcpy(&m->s, bytes, sizeof m->s);
    return STATUS_OK;
}

#endif
