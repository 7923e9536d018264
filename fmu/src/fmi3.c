/* FMI 3.0 Co-Simulation interface of the WheelRailTrack model (wheelrail.c).
 *
 * The same model functions as fmi2.c. What differs from FMI 2:
 * - the resource location is a native path (with a trailing separator), not a URI;
 * - the start time comes with fmi3EnterInitializationMode (no setupExperiment);
 * - enumerations are read and written with fmi3GetInt64/fmi3SetInt64, the Integer
 *   constants n_positions, n_lags with fmi3GetInt32;
 * - FMI 3.0 has no input derivatives (fmi2SetRealInputDerivatives was dropped from the
 *   standard, and canInterpolateInputs with it): the inputs are held over a
 *   communication step;
 * - the logger's message is plain text, not a printf format: the '%' the model doubles
 *   for FMI 2 is undoubled here;
 * - no Event Mode, no early return, no intermediate update, no clocks, Co-Simulation
 *   only: those functions exist (every fmi3Functions.h symbol is exported) and return
 *   fmi3Error with a logged message.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "wheelrail.h"

/* The independent variable FMI 3 requires (no FMI 2 counterpart; not in the model). */
#define VR_TIME 1000u

typedef struct {
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log_message;
    WRModel *model;
} Instance;

static void logger(void *env, WRStatus status, const char *category, const char *message) {
    Instance *inst = env;
    if (!inst->log_message) return;
    /* wr_log doubles every '%' (FMI 2 treats the message as a format); FMI 3 does not */
    size_t n = strlen(message);
    char *plain = malloc(n + 1);
    if (!plain) {
        inst->log_message(inst->env, (fmi3Status)status, category, message);
        return;
    }
    size_t j = 0;
    for (size_t i = 0; i < n; i++) {
        plain[j++] = message[i];
        if (message[i] == '%' && message[i + 1] == '%') i++;
    }
    plain[j] = '\0';
    inst->log_message(inst->env, (fmi3Status)status, category, plain);
    free(plain);
}

/* A log message before (or without) a model instance, through the same callback. */
static void early_log(fmi3InstanceEnvironment env, fmi3LogMessageCallback cb, const char *msg) {
    if (cb) cb(env, fmi3Error, "logStatusError", msg);
}

/* The resource path (FMI 3: an absolute native path ending in a separator) without the
 * trailing separators: the model joins paths with '/'. */
static char *resource_dir(const char *path) {
    if (!path || !*path) return NULL;
    char *dir = strdup(path);
    if (!dir) return NULL;
    size_t n = strlen(dir);
    while (n > 1 && (dir[n - 1] == '/' || dir[n - 1] == '\\')) dir[--n] = '\0';
    return dir;
}

#define INSTANCE(instance)                                                                     \
    Instance *inst = (Instance *)(instance);                                                   \
    if (!inst || !inst->model) return fmi3Error;                                               \
    WRModel *m = inst->model;                                                                  \
    (void)m

static fmi3Status unsupported(Instance *inst, const char *what) {
    wr_log(inst->model, WR_ERROR, "logStatusError",
           "%s is not supported by WheelRailTrack (FMI 3.0 Co-Simulation without event mode, "
           "clocks, intermediate update or derivatives)", what);
    return fmi3Error;
}

#define UNSUPPORTED(instance, name)                                                            \
    do {                                                                                       \
        INSTANCE(instance);                                                                    \
        return unsupported(inst, name);                                                        \
    } while (0)

/* Every variable is a scalar: nValues must equal nValueReferences. */
static int scalar_counts(Instance *inst, const char *what, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return 1;
    wr_log(inst->model, WR_ERROR, "logStatusError",
           "%s: nValues = %zu must equal nValueReferences = %zu (all variables are scalars)",
           what, nvalues, nvr);
    return 0;
}

#define LOOP(call)                                                                             \
    for (size_t i = 0; i < nvr; i++) {                                                         \
        WRStatus s_ = (call);                                                                  \
        if (s_ != WR_OK) return (fmi3Status)s_;                                                \
    }                                                                                          \
    return fmi3OK

/* ------------------------------------------------------------------ common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    INSTANCE(instance);
    (void)nCategories;
    (void)categories;
    m->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible;
    (void)loggingOn;
    early_log(instanceEnvironment, logMessage, "WheelRailTrack supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible;
    (void)loggingOn, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    early_log(instanceEnvironment, logMessage, "WheelRailTrack supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    /* earlyReturnAllowed: doStep never returns early; intermediate update is not provided */
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed) {
        early_log(instanceEnvironment, logMessage,
                  "eventModeUsed = true, but WheelRailTrack has no event mode (hasEventMode = "
                  "false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        early_log(instanceEnvironment, logMessage,
                  "requiredIntermediateVariables given, but WheelRailTrack provides no "
                  "intermediate update");
        return NULL;
    }
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->name = strdup(instanceName ? instanceName : "WheelRailTrack");
    inst->env = instanceEnvironment;
    inst->log_message = logMessage;
    char *dir = resource_dir(resourcePath);
    if (inst->name && (dir || !resourcePath))
        inst->model = wr_new(dir, instantiationToken, logger, inst, loggingOn);
    free(dir);
    if (!inst->model) {
        free(inst->name);
        free(inst);
        return NULL;
    }
    return inst;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = instance;
    if (!inst) return;
    wr_free(inst->model);
    free(inst->name);
    free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE(instance);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (m->s.mode != WR_INSTANTIATED) {
        wr_log(m, WR_ERROR, "logStatusError",
               "enterInitializationMode is only allowed after instantiation (or reset)");
        return fmi3Error;
    }
    WRStatus status = wr_setup(m, startTime);
    if (status != WR_OK) return (fmi3Status)status;
    return (fmi3Status)wr_enter_initialization(m);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE(instance);
    return (fmi3Status)wr_exit_initialization(m); /* then Step Mode (no event mode) */
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    UNSUPPORTED(instance, "enterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE(instance);
    return (fmi3Status)wr_terminate(m);
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE(instance);
    return (fmi3Status)wr_reset(m);
}

/* ------------------------------------------------------------------ variables */

static int is_enumeration(uint32_t vr) {
    return vr == VR_COUPLING || vr == VR_CONTACT_LAW || vr == VR_INITIAL_STATE;
}

static int is_int32(uint32_t vr) { return vr == VR_N_POSITIONS || vr == VR_N_LAGS; }

static WRStatus wrong_type(WRModel *m, const char *what, uint32_t vr) {
    wr_log(m, WR_ERROR, "logStatusError", "%s: value reference %u is not a variable of this type",
           what, vr);
    return WR_ERROR;
}

static WRStatus get_int32(WRModel *m, uint32_t vr, fmi3Int32 *value) {
    if (!is_int32(vr)) return wrong_type(m, "getInt32", vr);
    int v;
    WRStatus s = wr_get_integer(m, vr, &v);
    if (s == WR_OK) *value = v;
    return s;
}

static WRStatus set_int32(WRModel *m, uint32_t vr, fmi3Int32 value) {
    if (!is_int32(vr)) return wrong_type(m, "setInt32", vr);
    return wr_set_integer(m, vr, value); /* constants: an error */
}

static WRStatus get_int64(WRModel *m, uint32_t vr, fmi3Int64 *value) {
    if (!is_enumeration(vr)) return wrong_type(m, "getInt64", vr);
    int v;
    WRStatus s = wr_get_integer(m, vr, &v);
    if (s == WR_OK) *value = v;
    return s;
}

static WRStatus set_int64(WRModel *m, uint32_t vr, fmi3Int64 value) {
    if (!is_enumeration(vr)) return wrong_type(m, "setInt64", vr);
    if (value < INT32_MIN || value > INT32_MAX) {
        wr_log(m, WR_ERROR, "logStatusError", "setInt64: value %lld of value reference %u is "
               "not an item of its enumeration (0 or 1)", (long long)value, vr);
        return WR_ERROR;
    }
    return wr_set_integer(m, vr, (int)value); /* checks the mode and 0 or 1 */
}

static WRStatus get_boolean(WRModel *m, uint32_t vr, fmi3Boolean *value) {
    int v;
    WRStatus s = wr_get_boolean(m, vr, &v);
    if (s == WR_OK) *value = v != 0;
    return s;
}

static double model_time(const WRModel *m) {
    return m->s.start_time + (double)m->s.step * m->dt;
}

static WRStatus get_float64(WRModel *m, uint32_t vr, fmi3Float64 *value) {
    if (vr != VR_TIME) return wr_get_real(m, vr, value);
    *value = model_time(m);
    return WR_OK;
}

static WRStatus set_float64(WRModel *m, uint32_t vr, fmi3Float64 value) {
    if (vr != VR_TIME) return wr_set_real(m, vr, value);
    wr_log(m, WR_ERROR, "logStatusError", "setFloat64: time is the independent variable");
    return WR_ERROR;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "getFloat64", nvr, nValues)) return fmi3Error;
    LOOP(get_float64(m, vr[i], &values[i]));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "setFloat64", nvr, nValues)) return fmi3Error;
    LOOP(set_float64(m, vr[i], values[i]));
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "getInt32", nvr, nValues)) return fmi3Error;
    LOOP(get_int32(m, vr[i], &values[i]));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "setInt32", nvr, nValues)) return fmi3Error;
    LOOP(set_int32(m, vr[i], values[i]));
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int64 values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "getInt64", nvr, nValues)) return fmi3Error;
    LOOP(get_int64(m, vr[i], &values[i]));
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int64 values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "setInt64", nvr, nValues)) return fmi3Error;
    LOOP(set_int64(m, vr[i], values[i]));
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "getBoolean", nvr, nValues)) return fmi3Error;
    LOOP(get_boolean(m, vr[i], &values[i]));
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "setBoolean", nvr, nValues)) return fmi3Error;
    LOOP(wr_set_boolean(m, vr[i], values[i]));
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "getString", nvr, nValues)) return fmi3Error;
    LOOP(wr_get_string(m, vr[i], &values[i]));
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    INSTANCE(instance);
    if (!scalar_counts(inst, "setString", nvr, nValues)) return fmi3Error;
    LOOP(wr_set_string(m, vr[i], values[i]));
}

/* The types without variables: any value reference is an error (none is not). */
#define NO_VARIABLES(fname, ctype, what, constness)                                            \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,         \
                     constness ctype values[], size_t nValues) {                               \
        INSTANCE(instance);                                                                    \
        (void)values, (void)nValues;                                                           \
        if (nvr == 0) return fmi3OK;                                                           \
        return (fmi3Status)wrong_type(m, what, vr[0]);                                         \
    }

NO_VARIABLES(fmi3GetFloat32, fmi3Float32, "getFloat32", )
NO_VARIABLES(fmi3GetInt8, fmi3Int8, "getInt8", )
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, "getUInt8", )
NO_VARIABLES(fmi3GetInt16, fmi3Int16, "getInt16", )
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, "getUInt16", )
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, "getUInt32", )
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64, "getUInt64", )
NO_VARIABLES(fmi3SetFloat32, fmi3Float32, "setFloat32", const)
NO_VARIABLES(fmi3SetInt8, fmi3Int8, "setInt8", const)
NO_VARIABLES(fmi3SetUInt8, fmi3UInt8, "setUInt8", const)
NO_VARIABLES(fmi3SetInt16, fmi3Int16, "setInt16", const)
NO_VARIABLES(fmi3SetUInt16, fmi3UInt16, "setUInt16", const)
NO_VARIABLES(fmi3SetUInt32, fmi3UInt32, "setUInt32", const)
NO_VARIABLES(fmi3SetUInt64, fmi3UInt64, "setUInt64", const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    INSTANCE(instance);
    (void)valueSizes, (void)values, (void)nValues;
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)wrong_type(m, "getBinary", vr[0]);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    INSTANCE(instance);
    (void)valueSizes, (void)values, (void)nValues;
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)wrong_type(m, "setBinary", vr[0]);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    UNSUPPORTED(instance, "getClock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    UNSUPPORTED(instance, "setClock");
}

/* ------------------------------------------------------------------ dependencies */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    UNSUPPORTED(instance, "getNumberOfVariableDependencies (providesPerElementDependencies = "
                          "false)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents;
    (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    UNSUPPORTED(instance, "getVariableDependencies (providesPerElementDependencies = false)");
}

/* ------------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    INSTANCE(instance);
    if (!state) return fmi3Error;
    WRSnapshot *snap = *state ? (WRSnapshot *)*state : wr_snapshot_new(m);
    if (!snap) {
        wr_log(m, WR_ERROR, "logStatusError", "getFMUState: out of memory");
        return fmi3Error;
    }
    wr_snapshot_take(m, snap);
    *state = snap;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    INSTANCE(instance);
    if (!state) {
        wr_log(m, WR_ERROR, "logStatusError", "setFMUState: no state given");
        return fmi3Error;
    }
    return (fmi3Status)wr_snapshot_restore(m, (WRSnapshot *)state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)instance;
    if (state) {
        wr_snapshot_free((WRSnapshot *)*state);
        *state = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    INSTANCE(instance);
    (void)state;
    if (!size) return fmi3Error;
    *size = wr_snapshot_size(m);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state,
                                 fmi3Byte serializedState[], size_t size) {
    INSTANCE(instance);
    if (!state || !serializedState || size < wr_snapshot_size(m)) {
        wr_log(m, WR_ERROR, "logStatusError", "serializeFMUState: no state or buffer too small");
        return fmi3Error;
    }
    wr_snapshot_serialize((const WRSnapshot *)state, (char *)serializedState);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *state) {
    INSTANCE(instance);
    if (!serializedState || !state) return fmi3Error;
    WRSnapshot *snap = wr_snapshot_new(m);
    if (!snap) return fmi3Error;
    WRStatus status = wr_snapshot_deserialize(m, (const char *)serializedState, size, snap);
    if (status != WR_OK) {
        wr_snapshot_free(snap);
        return (fmi3Status)status;
    }
    if (*state) wr_snapshot_free((WRSnapshot *)*state); /* replace a given state */
    *state = snap;
    return fmi3OK;
}

/* ------------------------------------------------------------------ derivatives */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    UNSUPPORTED(instance, "getDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    UNSUPPORTED(instance, "getAdjointDerivative");
}

/* ------------------------------------------------------------------ configuration, clocks */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    UNSUPPORTED(instance, "enterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    UNSUPPORTED(instance, "exitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    UNSUPPORTED(instance, "getIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    UNSUPPORTED(instance, "getIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED(instance, "getShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED(instance, "getShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    UNSUPPORTED(instance, "setIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED(instance, "setIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED(instance, "setShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED(instance, "setShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    UNSUPPORTED(instance, "evaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined, (void)nextEventTime;
    UNSUPPORTED(instance, "updateDiscreteStates (no event mode)");
}

/* ------------------------------------------------------------------ Model Exchange */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    UNSUPPORTED(instance, "enterContinuousTimeMode (Model Exchange)");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    UNSUPPORTED(instance, "completedIntegratorStep (Model Exchange)");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    UNSUPPORTED(instance, "setTime (Model Exchange)");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED(instance, "setContinuousStates (Model Exchange)");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    UNSUPPORTED(instance, "getContinuousStateDerivatives (Model Exchange)");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    UNSUPPORTED(instance, "getEventIndicators (Model Exchange)");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED(instance, "getContinuousStates (Model Exchange)");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    UNSUPPORTED(instance, "getNominalsOfContinuousStates (Model Exchange)");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    INSTANCE(instance);
    if (!nEventIndicators) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    INSTANCE(instance);
    if (!nContinuousStates) return fmi3Error;
    *nContinuousStates = 0;
    return fmi3OK;
}

/* ------------------------------------------------------------------ Co-Simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    UNSUPPORTED(instance, "enterStepMode (no event mode: exitInitializationMode enters Step "
                          "Mode)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    UNSUPPORTED(instance, "getOutputDerivatives (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    /* the inputs are held over the step: their derivatives are always 0 here */
    WRStatus status = wr_do_step(m, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    /* on an error nothing moved: the time of the unchanged state */
    if (lastSuccessfulTime) *lastSuccessfulTime = model_time(m);
    return (fmi3Status)status;
}

/* ------------------------------------------------------------------ Scheduled Execution */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    UNSUPPORTED(instance, "activateModelPartition (Scheduled Execution)");
}
