/* FMI 2.0 Co-Simulation interface of the WheelRailTrack model (wheelrail.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "wheelrail.h"

typedef struct {
    char *name;
    fmi2CallbackFunctions cb;
    WRModel *model;
    WRStatus last; /* for fmi2GetStatus */
} Instance;

static void logger(void *env, WRStatus status, const char *category, const char *message) {
    Instance *inst = env;
    if (inst->cb.logger)
        inst->cb.logger(inst->cb.componentEnvironment, inst->name, (fmi2Status)status, category,
                        message);
}

/* A file:// URI (file:///p, file:/p, file://localhost/p, %-escapes) to a path. */
static char *uri_to_path(const char *uri) {
    if (!uri) return NULL;
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0)
        p += 16;
    else if (strncmp(p, "file:///", 8) == 0)
        p += 7;
    else if (strncmp(p, "file:/", 6) == 0)
        p += 5;
    else if (strstr(p, "://"))
        return NULL;
    char *path = malloc(strlen(p) + 1), *q = path;
    if (!path) return NULL;
    for (; *p; p++) {
        unsigned int c;
        if (p[0] == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &c) == 1) {
            *q++ = (char)c;
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = '\0';
    size_t n = strlen(path); /* no trailing slash: paths are joined with '/' */
    while (n > 1 && path[n - 1] == '/') path[--n] = '\0';
    return path;
}

#define INSTANCE(c, status)                                                                    \
    Instance *inst = (Instance *)(c);                                                          \
    if (!inst || !inst->model) return fmi2Error;                                               \
    WRModel *m = inst->model;                                                                  \
    (void)m

static fmi2Status done(Instance *inst, WRStatus status) {
    inst->last = status;
    return (fmi2Status)status;
}

/* ------------------------------------------------------------------ common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    INSTANCE(c, fmi2Error);
    (void)nCategories;
    (void)categories;
    m->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)visible;
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->name = strdup(instanceName ? instanceName : "WheelRailTrack");
    if (functions) inst->cb = *functions;
    if (fmuType != fmi2CoSimulation) {
        logger(inst, WR_ERROR, "logStatusError", "WheelRailTrack supports Co-Simulation only");
    } else {
        char *dir = uri_to_path(fmuResourceLocation);
        if (!dir && fmuResourceLocation)
            logger(inst, WR_ERROR, "logStatusError",
                   "fmuResourceLocation must be a file:// URI to the resources folder");
        else
            inst->model = wr_new(dir, fmuGUID, logger, inst, loggingOn);
        free(dir);
    }
    if (!inst->model) {
        free(inst->name);
        free(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = c;
    if (!inst) return;
    wr_free(inst->model);
    free(inst->name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    INSTANCE(c, fmi2Error);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    return done(inst, wr_setup(m, startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE(c, fmi2Error);
    return done(inst, wr_enter_initialization(m));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE(c, fmi2Error);
    return done(inst, wr_exit_initialization(m));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE(c, fmi2Error);
    return done(inst, wr_terminate(m));
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE(c, fmi2Error);
    return done(inst, wr_reset(m));
}

/* ------------------------------------------------------------------ variables */

#define LOOP(call)                                                                             \
    for (size_t i = 0; i < nvr; i++) {                                                         \
        WRStatus s_ = (call);                                                                  \
        if (s_ != WR_OK) return done(inst, s_);                                                \
    }                                                                                          \
    return done(inst, WR_OK)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_get_real(m, vr[i], &value[i]));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_get_integer(m, vr[i], &value[i]));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_get_boolean(m, vr[i], &value[i]));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_get_string(m, vr[i], &value[i]));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_set_real(m, vr[i], value[i]));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_set_integer(m, vr[i], value[i]));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_set_boolean(m, vr[i], value[i]));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_set_string(m, vr[i], value[i]));
}

/* ------------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    INSTANCE(c, fmi2Error);
    WRSnapshot *snap = *state ? (WRSnapshot *)*state : wr_snapshot_new(m);
    if (!snap) {
        wr_log(m, WR_ERROR, "logStatusError", "getFMUstate: out of memory");
        return done(inst, WR_ERROR);
    }
    wr_snapshot_take(m, snap);
    *state = snap;
    return done(inst, WR_OK);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    INSTANCE(c, fmi2Error);
    if (!state) {
        wr_log(m, WR_ERROR, "logStatusError", "setFMUstate: no state given");
        return done(inst, WR_ERROR);
    }
    return done(inst, wr_snapshot_restore(m, (WRSnapshot *)state));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state) {
        wr_snapshot_free((WRSnapshot *)*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    INSTANCE(c, fmi2Error);
    (void)state;
    *size = wr_snapshot_size(m);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    INSTANCE(c, fmi2Error);
    if (!state || size < wr_snapshot_size(m)) {
        wr_log(m, WR_ERROR, "logStatusError", "serializeFMUstate: no state or buffer too small");
        return done(inst, WR_ERROR);
    }
    wr_snapshot_serialize((const WRSnapshot *)state, bytes);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    INSTANCE(c, fmi2Error);
    WRSnapshot *snap = wr_snapshot_new(m);
    if (!snap) return done(inst, WR_ERROR);
    WRStatus status = wr_snapshot_deserialize(m, bytes, size, snap);
    if (status != WR_OK) {
        wr_snapshot_free(snap);
        return done(inst, status);
    }
    *state = snap;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    INSTANCE(c, fmi2Error);
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    wr_log(m, WR_ERROR, "logStatusError", "getDirectionalDerivative is not provided");
    return done(inst, WR_ERROR);
}

/* ------------------------------------------------------------------ co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    INSTANCE(c, fmi2Error);
    LOOP(wr_set_real_derivative(m, vr[i], order[i], value[i]));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    INSTANCE(c, fmi2Error);
    (void)vr, (void)nvr, (void)order, (void)value;
    wr_log(m, WR_ERROR, "logStatusError", "output derivatives are not provided "
           "(maxOutputDerivativeOrder = 0)");
    return done(inst, WR_ERROR);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    INSTANCE(c, fmi2Error);
    (void)noSetFMUStatePriorToCurrentPoint;
    return done(inst, wr_do_step(m, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    INSTANCE(c, fmi2Error);
    wr_log(m, WR_ERROR, "logStatusError", "cancelStep: doStep is synchronous");
    return done(inst, WR_ERROR);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE(c, fmi2Error);
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = (fmi2Status)inst->last;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(c, fmi2Error);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->s.start_time + (double)m->s.step * m->dt;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(c, fmi2Error);
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
