/* FMI 3.0 co-simulation interface of a unit: every function of fmi3Functions.h, translated into
 * the version-independent glue (instance.h). Arrays: one value reference per variable, its
 * elements in row-major order. Model exchange, scheduled execution, clocks and the other optional
 * parts return fmi3Error and log why. */
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"

static const char *const STATUS_CATEGORY[] = {CATEGORY_EVENTS, CATEGORY_WARNING, CATEGORY_ERROR, CATEGORY_ERROR,
                                              CATEGORY_ERROR};

static void log_fmi3(const Instance *in, Status status, const char *category, const char *message) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)in->logger;
    (void)category;
    if (logger) logger(in->environment, (fmi3Status)status, STATUS_CATEGORY[status], message);
}

#define INSTANCE(i) ((Instance *)(i))
#define CHECK_INSTANCE(i) \
    if (!(i)) return fmi3Error

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_set_debug_logging(INSTANCE(instance), "fmi3SetDebugLogging", loggingOn, nCategories,
                                                  categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *in;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    in = instance_new("fmi3InstantiateCoSimulation", instanceName, instantiationToken, log_fmi3, instanceEnvironment,
                      NULL, (void *)logMessage, loggingOn);
    if (in && eventModeUsed) {
        instance_error(in, "fmi3InstantiateCoSimulation: eventModeUsed requested, but " UNIT_IDENTIFIER_STRING
                       " has no event mode (hasEventMode is false)");
        instance_free(in);
        return NULL;
    }
    if (in && nRequiredIntermediateVariables > 0) /* a request, not a condition: the unit never calls back */
        instance_log(in, STATUS_WARNING, CATEGORY_WARNING, "fmi3InstantiateCoSimulation: %u intermediate variables "
                     "requested; ignored: " UNIT_IDENTIFIER_STRING " has providesIntermediateUpdate = false and "
                     "never calls intermediateUpdate", (unsigned)nRequiredIntermediateVariables);
    return in;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, CATEGORY_ERROR,
                               "fmi3InstantiateModelExchange: " UNIT_IDENTIFIER_STRING " is a co-simulation unit only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, CATEGORY_ERROR,
                               "fmi3InstantiateScheduledExecution: " UNIT_IDENTIFIER_STRING
                               " is a co-simulation unit only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { instance_free(INSTANCE(instance)); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    CHECK_INSTANCE(instance);
    (void)toleranceDefined; (void)tolerance;
    return (fmi3Status)instance_enter_initialization(INSTANCE(instance), "fmi3EnterInitializationMode", startTime,
                                                     stopTimeDefined, stopTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_exit_initialization(INSTANCE(instance), "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3EnterEventMode", "hasEventMode is false");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_terminate(INSTANCE(instance), "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_reset(INSTANCE(instance));
}

/* ---- get/set ------------------------------------------------------------------------------------ */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_get(INSTANCE(instance), "fmi3GetFloat64", TYPE_FLOAT64, valueReferences,
                                    nValueReferences, values, nValues, 0);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_get(INSTANCE(instance), "fmi3GetInt32", TYPE_INT32, valueReferences,
                                    nValueReferences, values, nValues, 0);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_set(INSTANCE(instance), "fmi3SetFloat64", TYPE_FLOAT64, valueReferences,
                                    nValueReferences, values, nValues, 0);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_set(INSTANCE(instance), "fmi3SetInt32", TYPE_INT32, valueReferences,
                                    nValueReferences, values, nValues, 0);
}

/* Types this glue has no variables of: an empty call is fine, anything else names the type. */
#define NO_VARIABLES_OF_TYPE(function, ctype, kind)                                                         \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[],                  \
                        size_t nValueReferences, ctype values[], size_t nValues) {                          \
        CHECK_INSTANCE(instance);                                                                           \
        (void)valueReferences; (void)values; (void)nValues;                                                 \
        if (nValueReferences == 0) return fmi3OK;                                                           \
        return (fmi3Status)instance_error(INSTANCE(instance), #function ": " UNIT_IDENTIFIER_STRING         \
                                          " has no " kind " variables (value reference %u)",                \
                                          (unsigned)valueReferences[0]);                                    \
    }

NO_VARIABLES_OF_TYPE(fmi3GetFloat32, fmi3Float32, "Float32")
NO_VARIABLES_OF_TYPE(fmi3GetInt8, fmi3Int8, "Int8")
NO_VARIABLES_OF_TYPE(fmi3GetUInt8, fmi3UInt8, "UInt8")
NO_VARIABLES_OF_TYPE(fmi3GetInt16, fmi3Int16, "Int16")
NO_VARIABLES_OF_TYPE(fmi3GetUInt16, fmi3UInt16, "UInt16")
NO_VARIABLES_OF_TYPE(fmi3GetUInt32, fmi3UInt32, "UInt32")
NO_VARIABLES_OF_TYPE(fmi3GetInt64, fmi3Int64, "Int64")
NO_VARIABLES_OF_TYPE(fmi3GetUInt64, fmi3UInt64, "UInt64")
NO_VARIABLES_OF_TYPE(fmi3GetBoolean, fmi3Boolean, "Boolean")
NO_VARIABLES_OF_TYPE(fmi3GetString, fmi3String, "String")
NO_VARIABLES_OF_TYPE(fmi3SetFloat32, const fmi3Float32, "Float32")
NO_VARIABLES_OF_TYPE(fmi3SetInt8, const fmi3Int8, "Int8")
NO_VARIABLES_OF_TYPE(fmi3SetUInt8, const fmi3UInt8, "UInt8")
NO_VARIABLES_OF_TYPE(fmi3SetInt16, const fmi3Int16, "Int16")
NO_VARIABLES_OF_TYPE(fmi3SetUInt16, const fmi3UInt16, "UInt16")
NO_VARIABLES_OF_TYPE(fmi3SetUInt32, const fmi3UInt32, "UInt32")
NO_VARIABLES_OF_TYPE(fmi3SetInt64, const fmi3Int64, "Int64")
NO_VARIABLES_OF_TYPE(fmi3SetUInt64, const fmi3UInt64, "UInt64")
NO_VARIABLES_OF_TYPE(fmi3SetBoolean, const fmi3Boolean, "Boolean")
NO_VARIABLES_OF_TYPE(fmi3SetString, const fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    return (fmi3Status)instance_error(INSTANCE(instance), "fmi3GetBinary: " UNIT_IDENTIFIER_STRING " has no Binary variables");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    return (fmi3Status)instance_error(INSTANCE(instance), "fmi3SetBinary: " UNIT_IDENTIFIER_STRING " has no Binary variables");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)values;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetClock", "the unit has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)values;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3SetClock", "the unit has no clocks");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    CHECK_INSTANCE(instance);
    (void)valueReference; (void)nDependencies;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetNumberOfVariableDependencies",
                                            "the dependencies are declared in modelDescription.xml");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    CHECK_INSTANCE(instance);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetVariableDependencies",
                                            "the dependencies are declared in modelDescription.xml");
}

/* ---- FMU state ---------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_get_state(INSTANCE(instance), "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_set_state(INSTANCE(instance), "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_free_state(INSTANCE(instance), FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    CHECK_INSTANCE(instance);
    (void)FMUState;
    if (!size) return (fmi3Status)instance_error(INSTANCE(instance), "fmi3SerializedFMUStateSize: null size pointer");
    *size = instance_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_serialize(INSTANCE(instance), "fmi3SerializeFMUState", FMUState,
                                          (unsigned char *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    CHECK_INSTANCE(instance);
    return (fmi3Status)instance_deserialize(INSTANCE(instance), "fmi3DeserializeFMUState",
                                            (const unsigned char *)serializedState, size, FMUState);
}

/* ---- derivatives, configuration, clocks, model exchange, scheduled execution: not provided ------ */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK_INSTANCE(instance);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetDirectionalDerivative",
                                            "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK_INSTANCE(instance);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetAdjointDerivative",
                                            "providesAdjointDerivatives is false");
}

#define UNSUPPORTED0(function, why)                                                          \
    fmi3Status function(fmi3Instance instance) {                                             \
        CHECK_INSTANCE(instance);                                                            \
        return (fmi3Status)instance_unsupported(INSTANCE(instance), #function, why);         \
    }

UNSUPPORTED0(fmi3EnterConfigurationMode, "the unit has no structural parameters")
UNSUPPORTED0(fmi3ExitConfigurationMode, "the unit has no structural parameters")
UNSUPPORTED0(fmi3EvaluateDiscreteStates, "this is a co-simulation unit without event mode")
UNSUPPORTED0(fmi3EnterContinuousTimeMode, "this is a co-simulation unit, not a model-exchange unit")
UNSUPPORTED0(fmi3EnterStepMode, "the unit has no event mode; it is in step mode after initialization")

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetIntervalDecimal", "the unit has no clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetIntervalFraction", "the unit has no clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetShiftDecimal", "the unit has no clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetShiftFraction", "the unit has no clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3SetIntervalDecimal", "the unit has no clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3SetIntervalFraction", "the unit has no clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3SetShiftDecimal", "the unit has no clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3SetShiftFraction", "the unit has no clocks");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    CHECK_INSTANCE(instance);
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3UpdateDiscreteStates",
                                            "this is a co-simulation unit without event mode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    CHECK_INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3CompletedIntegratorStep",
                                            "this is a co-simulation unit, not a model-exchange unit");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    CHECK_INSTANCE(instance);
    (void)time;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3SetTime",
                                            "this is a co-simulation unit, not a model-exchange unit");
}

#define NOT_MODEL_EXCHANGE_ARRAY(function, ctype)                                                       \
    fmi3Status function(fmi3Instance instance, ctype values[], size_t n) {                              \
        CHECK_INSTANCE(instance);                                                                       \
        (void)values; (void)n;                                                                          \
        return (fmi3Status)instance_unsupported(INSTANCE(instance), #function,                          \
                                                "this is a co-simulation unit, not a model-exchange unit"); \
    }

NOT_MODEL_EXCHANGE_ARRAY(fmi3SetContinuousStates, const fmi3Float64)
NOT_MODEL_EXCHANGE_ARRAY(fmi3GetContinuousStateDerivatives, fmi3Float64)
NOT_MODEL_EXCHANGE_ARRAY(fmi3GetEventIndicators, fmi3Float64)
NOT_MODEL_EXCHANGE_ARRAY(fmi3GetContinuousStates, fmi3Float64)
NOT_MODEL_EXCHANGE_ARRAY(fmi3GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    CHECK_INSTANCE(instance);
    (void)nEventIndicators;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetNumberOfEventIndicators",
                                            "this is a co-simulation unit, not a model-exchange unit");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    CHECK_INSTANCE(instance);
    (void)nContinuousStates;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetNumberOfContinuousStates",
                                            "this is a co-simulation unit, not a model-exchange unit");
}

/* ---- co-simulation ------------------------------------------------------------------------------ */

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    CHECK_INSTANCE(instance);
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3GetOutputDerivatives",
                                            "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    CHECK_INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    status = (fmi3Status)instance_do_step(INSTANCE(instance), "fmi3DoStep", currentCommunicationPoint,
                                          communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = INSTANCE(instance)->now.time;
    return status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    CHECK_INSTANCE(instance);
    (void)clockReference; (void)activationTime;
    return (fmi3Status)instance_unsupported(INSTANCE(instance), "fmi3ActivateModelPartition",
                                            "this is a co-simulation unit, not scheduled execution");
}
