/* FMI 2.0 co-simulation interface of a unit: every function of fmi2Functions.h, translated into
 * the version-independent glue (instance.h). Model-exchange functions and the ones this glue does
 * not provide return fmi2Error and log why. */
#include <stdarg.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

static const char *const STATUS_CATEGORY[] = {CATEGORY_EVENTS, CATEGORY_WARNING, CATEGORY_ERROR, CATEGORY_ERROR,
                                              CATEGORY_ERROR};

static void log_fmi2(const Instance *in, Status status, const char *category, const char *message) {
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)in->callbacks;
    (void)category;
    if (cb && cb->logger) cb->logger(cb->componentEnvironment, in->name, (fmi2Status)status,
                                     STATUS_CATEGORY[status], "%s", message);
}

#define INSTANCE(c) ((Instance *)(c))
#define CHECK_INSTANCE(c) \
    if (!(c)) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_set_debug_logging(INSTANCE(c), "fmi2SetDebugLogging", loggingOn, nCategories,
                                                  categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *in;
    (void)fmuResourceLocation;
    (void)visible;
    in = instance_new("fmi2Instantiate", instanceName, fmuGUID, log_fmi2, NULL, functions, NULL, loggingOn);
    if (in && fmuType != fmi2CoSimulation) {
        instance_error(in, "fmi2Instantiate: " UNIT_IDENTIFIER_STRING " is a co-simulation unit only, "
                       "model exchange was requested");
        instance_free(in);
        return NULL;
    }
    return in;
}

void fmi2FreeInstance(fmi2Component c) { instance_free(INSTANCE(c)); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CHECK_INSTANCE(c);
    (void)toleranceDefined;
    (void)tolerance;
    if (instance_check_mode(INSTANCE(c), "fmi2SetupExperiment", MASK(MODE_INSTANTIATED))) return fmi2Error;
    INSTANCE(c)->now.time = startTime;
    INSTANCE(c)->now.stop_defined = stopTimeDefined != fmi2False;
    INSTANCE(c)->now.stop_time = stopTimeDefined ? stopTime : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK_INSTANCE(c);
    {
    Instance *in = INSTANCE(c);
    return (fmi2Status)instance_enter_initialization(in, "fmi2EnterInitializationMode", in->now.time,
                                                     in->now.stop_defined, in->now.stop_time);
    }
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_exit_initialization(INSTANCE(c), "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_terminate(INSTANCE(c), "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_reset(INSTANCE(c));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_get(INSTANCE(c), "fmi2GetReal", TYPE_FLOAT64, vr, nvr, value, nvr, 1);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_get(INSTANCE(c), "fmi2GetInteger", TYPE_INT32, vr, nvr, value, nvr, 1);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    CHECK_INSTANCE(c);
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)instance_error(INSTANCE(c), "fmi2GetBoolean: " UNIT_IDENTIFIER_STRING " has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    CHECK_INSTANCE(c);
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)instance_error(INSTANCE(c), "fmi2GetString: " UNIT_IDENTIFIER_STRING " has no String variables");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_set(INSTANCE(c), "fmi2SetReal", TYPE_FLOAT64, vr, nvr, value, nvr, 1);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_set(INSTANCE(c), "fmi2SetInteger", TYPE_INT32, vr, nvr, value, nvr, 1);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    CHECK_INSTANCE(c);
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)instance_error(INSTANCE(c), "fmi2SetBoolean: " UNIT_IDENTIFIER_STRING " has no Boolean variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    CHECK_INSTANCE(c);
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)instance_error(INSTANCE(c), "fmi2SetString: " UNIT_IDENTIFIER_STRING " has no String variables");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_get_state(INSTANCE(c), "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_set_state(INSTANCE(c), "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_free_state(INSTANCE(c), FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    CHECK_INSTANCE(c);
    (void)FMUstate;
    if (!size) return (fmi2Status)instance_error(INSTANCE(c), "fmi2SerializedFMUstateSize: null size pointer");
    *size = instance_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_serialize(INSTANCE(c), "fmi2SerializeFMUstate", FMUstate,
                                          (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_deserialize(INSTANCE(c), "fmi2DeSerializeFMUstate",
                                            (const unsigned char *)serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    CHECK_INSTANCE(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetDirectionalDerivative",
                                            "providesDirectionalDerivative is false");
}

/* ---- model exchange: not provided --------------------------------------------------------------- */

#define NOT_MODEL_EXCHANGE(function) \
    instance_unsupported(INSTANCE(c), function, "this is a co-simulation unit, not a model-exchange unit")

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    CHECK_INSTANCE(c);
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    CHECK_INSTANCE(c);
    (void)eventInfo;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    CHECK_INSTANCE(c);
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    CHECK_INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    CHECK_INSTANCE(c);
    (void)time;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    CHECK_INSTANCE(c);
    (void)x; (void)nx;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    CHECK_INSTANCE(c);
    (void)derivatives; (void)nx;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    CHECK_INSTANCE(c);
    (void)eventIndicators; (void)ni;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    CHECK_INSTANCE(c);
    (void)x; (void)nx;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    CHECK_INSTANCE(c);
    (void)x_nominal; (void)nx;
    return (fmi2Status)NOT_MODEL_EXCHANGE("fmi2GetNominalsOfContinuousStates");
}

/* ---- co-simulation ------------------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    CHECK_INSTANCE(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2SetRealInputDerivatives",
                                            "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    CHECK_INSTANCE(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetRealOutputDerivatives",
                                            "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    CHECK_INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)instance_do_step(INSTANCE(c), "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    CHECK_INSTANCE(c);
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2CancelStep", "doStep never runs asynchronously");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    CHECK_INSTANCE(c);
    (void)s; (void)value;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetStatus", "doStep never runs asynchronously");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK_INSTANCE(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = INSTANCE(c)->now.time;
        return fmi2OK;
    }
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is provided");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    CHECK_INSTANCE(c);
    (void)s; (void)value;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetIntegerStatus", "doStep never runs asynchronously");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK_INSTANCE(c);
    (void)s; (void)value;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetBooleanStatus", "doStep never runs asynchronously");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    CHECK_INSTANCE(c);
    (void)s; (void)value;
    return (fmi2Status)instance_unsupported(INSTANCE(c), "fmi2GetStringStatus", "doStep never runs asynchronously");
}
