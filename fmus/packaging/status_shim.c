/*
 * Status shim in front of the pythonfmu 0.7 binary of an FMU (linux64).
 *
 * pythonfmu turns every Python exception into fmi2Fatal and frees the instance's
 * Python objects, after which any further call (fmi2Terminate included) crashes the
 * host. A model that refuses a parameter or a step must be able to say fmi2Error and
 * stay alive, as FMI 2.0 asks. This library is the FMU's binary; it loads the
 * pythonfmu binary shipped beside it (<modelIdentifier>_pythonfmu.so), forwards every
 * fmi2 call to it and:
 *   - returns fmi2Error (fmi2Warning) from a call during which the model logged an
 *     error (warning) but pythonfmu returned fmi2OK: the Python models report
 *     refusals by logging them (fmus/common/slave.py);
 *   - after fmi2Fatal, answers every call with fmi2Error without entering the dead
 *     instance, and frees only its own data;
 *   - always instantiates pythonfmu with logging on, forwarding to the host every
 *     message of status warning or worse and the others when the host asked for them,
 *     verbatim, with the standard's category name where pythonfmu gives none;
 *   - decodes the resource URI for pythonfmu, and refuses one where it would find no
 *     model (it segfaults then: resource_uri.c);
 *   - in a host without Python, starts the interpreter itself and never finalizes it, and
 *     releases pythonfmu's interpreter owner before pythonfmu's own exit-time code would
 *     free it twice and corrupt the heap (python_lifetime.c: the crash at exit of C hosts).
 * It is written for this project; it uses only the FMI 2.0 headers that fmpy ships.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "python_lifetime.h"
#include "resource_uri.h"

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;
    fmi2CallbackFunctions mine;
    fmi2Status worst;  /* worst status logged during the current call */
    int dead;          /* the inner instance returned fmi2Fatal */
    int logging_on;    /* what the host asked for */
    char *name;        /* the instance name, for the shim's own messages */
} Shim;

static void *lib = NULL;

#define X(name) static name##TYPE *real_##name = NULL;
#define FMI2_FUNCTIONS                                                                              \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate)              \
    X(fmi2FreeInstance) X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)                       \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger)    \
    X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean)           \
    X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate)                      \
    X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate)                \
    X(fmi2GetDirectionalDerivative) X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives)  \
    X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus)   \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)
FMI2_FUNCTIONS
#undef X

static const char INNER_SUFFIX[] = "_pythonfmu.so";

/* Load <this binary without ".so">_pythonfmu.so, the pythonfmu binary shipped beside it. */
static int load(void) {
    Dl_info info;
    char path[4096];
    size_t stem;
    if (lib) return 1;
    if (!dladdr((void *)&load, &info) || !info.dli_fname) return 0;
    stem = strlen(info.dli_fname);
    if (stem < 3 || strcmp(info.dli_fname + stem - 3, ".so") != 0) return 0;
    stem -= 3;
    if (stem + sizeof INNER_SUFFIX > sizeof path) return 0;
    memcpy(path, info.dli_fname, stem);
    memcpy(path + stem, INNER_SUFFIX, sizeof INNER_SUFFIX); /* with its terminating NUL */
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return 0;
    lifetime_adopt(lib);
#define X(name) real_##name = (name##TYPE *)dlsym(lib, #name);
    FMI2_FUNCTIONS
#undef X
    return real_fmi2Instantiate != NULL;
}

/* The host unloads this binary: release pythonfmu's interpreter owner first (python_lifetime.c), then
   close pythonfmu's binary (which glibc keeps mapped anyway: it has STB_GNU_UNIQUE symbols). */
__attribute__((destructor)) static void unload(void) {
    if (lib) {
        lifetime_release();
        dlclose(lib);
        lib = NULL;
    }
}

/* The category the FMI 2.0 standard names for a message of this status (section 2.1.5, "logStatus..." and
   "logAll"): pythonfmu passes category NULL for its own messages (a model that cannot start, a Python
   exception), and a host may not print a NULL. */
static const char *standard_category(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    case fmi2Pending: return "logStatusPending";
    default: return "logAll";
    }
}

/* pythonfmu's logger passes the message text as the format argument, with no arguments after it
   (pythonfmu 0.7.0, fmi2.cpp: Fmi2Logger::debugLog). The text is the model's, and it quotes whatever the
   user set (file names, law names, any String parameter), so it is never read as a format here: it goes
   to the host verbatim, as the one argument of a "%s" format, without a copy (so without a length limit). */
static void shim_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    if (!s) return;
    if (status > s->worst && status <= fmi2Fatal) s->worst = status;
    if (!s->host.logger || !(s->logging_on || status >= fmi2Warning)) return;
    s->host.logger(s->host.componentEnvironment, instance ? instance : s->name, status,
                   category && *category ? category : standard_category(status), "%s", message ? message : "");
}

static void say(Shim *s, fmi2Status status, const char *what) {
    if (s && s->host.logger)
        s->host.logger(s->host.componentEnvironment, s->name, status, "logStatusError", "%s", what);
}

static fmi2Status merge(Shim *s, fmi2Status returned) {
    fmi2Status out = returned;
    if (returned == fmi2Fatal) {
        s->dead = 1;
        return fmi2Fatal;
    }
    if (returned == fmi2OK && s->worst >= fmi2Error) out = fmi2Error;
    else if (returned == fmi2OK && s->worst == fmi2Warning) out = fmi2Warning;
    else if (returned == fmi2Discard && s->worst >= fmi2Error) out = fmi2Error;
    return out;
}

#define SHIM(c) Shim *s = (Shim *)(c)
#define GUARD                                                                              \
    if (!s) return fmi2Error;                                                             \
    if (s->dead) {                                                                        \
        say(s, fmi2Error, "the FMU failed with fmi2Fatal before; it accepts no more calls"); \
        return fmi2Error;                                                                 \
    }                                                                                     \
    s->worst = fmi2OK;
#define FORWARD(name, args)            \
    GUARD                               \
    if (!real_##name) return fmi2Error; \
    return merge(s, real_##name args);

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Shim *s;
    char *location;
    const char *why;
    if (!functions) return NULL;
    if (!load()) {
        why = dlerror();
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Fatal,
                              "logStatusFatal", "cannot load the pythonfmu binary beside the FMU's: %s",
                              why ? why : "the FMU's binary is not named <modelIdentifier>.so");
        return NULL;
    }
    location = pythonfmu_resource_uri(resourceLocation, &why);
    if (!location) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Fatal,
                              "logStatusFatal", "cannot use the resource location %s: %s",
                              resourceLocation ? resourceLocation : "(NULL)", why);
        return NULL;
    }
    s = (Shim *)calloc(1, sizeof(Shim));
    if (s) s->name = strdup(instanceName ? instanceName : "");
    if (!s || !s->name) {
        free(s);
        free(location);
        return NULL;
    }
    s->host = *functions;
    s->mine = *functions;
    s->mine.logger = shim_logger;
    s->mine.componentEnvironment = s;
    s->logging_on = loggingOn;
    lifetime_start_interpreter(); /* a C or C++ host: the shim's interpreter, never finalized */
    /* pythonfmu builds C++ strings of these: never hand it a NULL */
    s->inner = real_fmi2Instantiate(s->name, fmuType, guid ? guid : "", location, &s->mine, visible, fmi2True);
    free(location);
    if (!s->inner) {
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    SHIM(c);
    if (!s) return;
    if (!s->dead) real_fmi2FreeInstance(s->inner); /* a dead pythonfmu instance crashes when freed */
    free(s->name);
    free(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    SHIM(c);
    GUARD
    s->logging_on = on;
    if (!real_fmi2SetDebugLogging) return fmi2OK;
    return merge(s, real_fmi2SetDebugLogging(s->inner, fmi2True, n, categories));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    SHIM(c);
    FORWARD(fmi2SetupExperiment, (s->inner, tolDef, tol, start, stopDef, stop))
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { SHIM(c); FORWARD(fmi2EnterInitializationMode, (s->inner)) }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { SHIM(c); FORWARD(fmi2ExitInitializationMode, (s->inner)) }
fmi2Status fmi2Terminate(fmi2Component c) { SHIM(c); FORWARD(fmi2Terminate, (s->inner)) }
fmi2Status fmi2Reset(fmi2Component c) { SHIM(c); FORWARD(fmi2Reset, (s->inner)) }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    SHIM(c);
    FORWARD(fmi2GetReal, (s->inner, vr, n, v))
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    SHIM(c);
    FORWARD(fmi2GetInteger, (s->inner, vr, n, v))
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    SHIM(c);
    FORWARD(fmi2GetBoolean, (s->inner, vr, n, v))
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    SHIM(c);
    FORWARD(fmi2GetString, (s->inner, vr, n, v))
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    SHIM(c);
    FORWARD(fmi2SetReal, (s->inner, vr, n, v))
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    SHIM(c);
    FORWARD(fmi2SetInteger, (s->inner, vr, n, v))
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    SHIM(c);
    FORWARD(fmi2SetBoolean, (s->inner, vr, n, v))
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    SHIM(c);
    FORWARD(fmi2SetString, (s->inner, vr, n, v))
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { SHIM(c); FORWARD(fmi2GetFMUstate, (s->inner, state)) }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { SHIM(c); FORWARD(fmi2SetFMUstate, (s->inner, state)) }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    SHIM(c);
    FORWARD(fmi2FreeFMUstate, (s->inner, state))
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    SHIM(c);
    FORWARD(fmi2SerializedFMUstateSize, (s->inner, state, size))
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    SHIM(c);
    FORWARD(fmi2SerializeFMUstate, (s->inner, state, bytes, size))
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    SHIM(c);
    FORWARD(fmi2DeSerializeFMUstate, (s->inner, bytes, size, state))
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    SHIM(c);
    FORWARD(fmi2GetDirectionalDerivative, (s->inner, u, nu, z, nz, du, dz))
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    SHIM(c);
    FORWARD(fmi2SetRealInputDerivatives, (s->inner, vr, n, order, value))
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    SHIM(c);
    FORWARD(fmi2GetRealOutputDerivatives, (s->inner, vr, n, order, value))
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    SHIM(c);
    FORWARD(fmi2DoStep, (s->inner, t, h, noSetPrior))
}
fmi2Status fmi2CancelStep(fmi2Component c) { SHIM(c); FORWARD(fmi2CancelStep, (s->inner)) }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    SHIM(c);
    FORWARD(fmi2GetStatus, (s->inner, k, v))
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    SHIM(c);
    FORWARD(fmi2GetRealStatus, (s->inner, k, v))
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    SHIM(c);
    FORWARD(fmi2GetIntegerStatus, (s->inner, k, v))
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    SHIM(c);
    FORWARD(fmi2GetBooleanStatus, (s->inner, k, v))
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    SHIM(c);
    FORWARD(fmi2GetStringStatus, (s->inner, k, v))
}
