/* FMI 2.0 Co-Simulation interface of the QuarterVehicle model (vehicle.c); the design of
 * fmu/src/fmi2.c (WheelRailTrack), without FMU state and input derivatives. */
#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "fmi2Functions.h"
#include "vehicle.h"

typedef struct {
    char *name;
    fmi2CallbackFunctions cb;
    QVModel *model;
    QVStatus last;
} Instance;

/* The message is passed as the logger's format string: double every '%'. */
static void logger(void *env, QVStatus status, const char *category, const char *message) {
    Instance *inst = env;
    if (!inst->cb.logger) return;
    char buf[1024];
    size_t j = 0;
    for (size_t i = 0; message[i] && j + 2 < sizeof buf; i++) {
        if (message[i] == '%') buf[j++] = '%';
        buf[j++] = message[i];
    }
    buf[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, (fmi2Status)status, category, buf);
}

#define INSTANCE(c)                                                                            \
    Instance *inst = (Instance *)(c);                                                          \
    if (!inst || !inst->model) return fmi2Error;                                               \
    QVModel *m = inst->model;                                                                  \
    (void)m

static fmi2Status done(Instance *inst, QVStatus status) {
    inst->last = status;
    return (fmi2Status)status;
}

static fmi2Status unsupported(Instance *inst, const char *what) {
    qv_log(inst->model, QV_ERROR, "logStatusError", what);
    return done(inst, QV_ERROR);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    INSTANCE(c);
    (void)nCategories, (void)categories;
    m->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)visible, (void)fmuResourceLocation;
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->name = strdup(instanceName ? instanceName : "QuarterVehicle");
    if (functions) inst->cb = *functions;
    if (fmuType != fmi2CoSimulation) {
        logger(inst, QV_ERROR, "logStatusError", "QuarterVehicle supports Co-Simulation only");
    } else if (!fmuGUID || strcmp(fmuGUID, QV_GUID) != 0) {
        logger(inst, QV_ERROR, "logStatusError", "wrong GUID: this binary is " QV_GUID);
    } else {
        inst->model = qv_new(logger, inst, loggingOn);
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
    qv_free(inst->model);
    free(inst->name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    INSTANCE(c);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    return done(inst, qv_setup(m, startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE(c);
    return done(inst, qv_enter_initialization(m));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE(c);
    return done(inst, qv_exit_initialization(m));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE(c);
    m->mode = QV_TERMINATED;
    return done(inst, QV_OK);
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE(c);
    qv_set_defaults(m);
    return done(inst, QV_OK);
}

#define LOOP(call)                                                                             \
    for (size_t i = 0; i < nvr; i++) {                                                         \
        QVStatus s_ = (call);                                                                  \
        if (s_ != QV_OK) return done(inst, s_);                                                \
    }                                                                                          \
    return done(inst, QV_OK)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    INSTANCE(c);
    LOOP(qv_get_real(m, vr[i], &value[i]));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    INSTANCE(c);
    LOOP(qv_set_real(m, vr[i], value[i]));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    INSTANCE(c);
    LOOP(qv_get_integer(m, vr[i], &value[i]));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    INSTANCE(c);
    LOOP(qv_set_integer(m, vr[i], value[i]));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    INSTANCE(c);
    (void)vr, (void)value;
    return nvr ? unsupported(inst, "getBoolean: no Boolean variables") : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    INSTANCE(c);
    (void)vr, (void)value;
    return nvr ? unsupported(inst, "setBoolean: no Boolean variables") : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    INSTANCE(c);
    (void)vr, (void)value;
    return nvr ? unsupported(inst, "getString: no String variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    INSTANCE(c);
    (void)vr, (void)value;
    return nvr ? unsupported(inst, "setString: no String variables") : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    INSTANCE(c);
    (void)state;
    return unsupported(inst, "getFMUstate: not provided (canGetAndSetFMUstate = false)");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    INSTANCE(c);
    (void)state;
    return unsupported(inst, "setFMUstate: not provided (canGetAndSetFMUstate = false)");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c, (void)state;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    INSTANCE(c);
    (void)state, (void)size;
    return unsupported(inst, "serializedFMUstateSize: not provided");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    INSTANCE(c);
    (void)state, (void)bytes, (void)size;
    return unsupported(inst, "serializeFMUstate: not provided");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    INSTANCE(c);
    (void)bytes, (void)size, (void)state;
    return unsupported(inst, "deSerializeFMUstate: not provided");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    INSTANCE(c);
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(inst, "getDirectionalDerivative: not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    INSTANCE(c);
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(inst, "setRealInputDerivatives: the inputs are held over a step "
                             "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    INSTANCE(c);
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(inst, "getRealOutputDerivatives: not provided");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return done(inst, qv_do_step(m, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    INSTANCE(c);
    return unsupported(inst, "cancelStep: doStep is synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE(c);
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = (fmi2Status)inst->last;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(c);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(c);
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
