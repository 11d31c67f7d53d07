/* Stair: a minimal FMI 2.0 co-simulation FMU in C, written for the kernel's tests.
 *
 * counter (Integer output) is 1 + the whole seconds elapsed, as in the Modelica Reference FMU "Stair"; x (Real
 * output) = counter. The FMU ends the simulation itself at stop_at (Real parameter, default 9 s, where the
 * Reference FMU's counter reaches 10): the step that reaches or passes stop_at advances to stop_at only and
 * returns fmi2Discard; fmi2GetBooleanStatus(fmi2Terminated) then answers fmi2True and
 * fmi2GetRealStatus(fmi2LastSuccessfulTime) stop_at, and the outputs are those at stop_at (fmpy.simulate_fmu
 * records them as its last row: (9, 10)). Every function the kernel may call is here; the Model Exchange ones
 * are absent (CS only).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_COUNTER = 1, VR_X = 2, VR_STOP_AT = 3 };

typedef struct {
    fmi2CallbackFunctions cb;
    double time, stop_at, last_ok;
    int counter, terminated;
} Stair;

static fmi2Status log_error(Stair *s, fmi2String what) {
    if (s->cb.logger) s->cb.logger(s->cb.componentEnvironment, "stair", fmi2Error, "logStatusError", "%s", what);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)name; (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || cb == NULL) return NULL;
    Stair *s = calloc(1, sizeof(Stair));
    if (s == NULL) return NULL;
    s->cb = *cb;
    s->stop_at = 9.0;
    s->counter = 1;
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start, fmi2Boolean stopDef,
                               fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    Stair *s = c;
    s->time = s->last_ok = start;
    s->counter = 1 + (int)floor(start + 1e-9);
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Stair *s = c;
    s->time = s->last_ok = 0.0;
    s->counter = 1;
    s->terminated = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Stair *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_X) v[i] = s->counter;
        else if (vr[i] == VR_STOP_AT) v[i] = s->stop_at;
        else return log_error(s, "fmi2GetReal: no such Real");
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Stair *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_COUNTER) return log_error(s, "fmi2GetInteger: no such Integer");
        v[i] = s->counter;
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Stair *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_STOP_AT) return log_error(s, "fmi2SetReal: only stop_at can be set");
        s->stop_at = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v;
    return n ? log_error(c, "fmi2GetBoolean: no Boolean") : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v;
    return n ? log_error(c, "fmi2GetString: no String") : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr; (void)v;
    return n ? log_error(c, "fmi2SetInteger: no Integer input") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v;
    return n ? log_error(c, "fmi2SetBoolean: no Boolean input") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v;
    return n ? log_error(c, "fmi2SetString: no String input") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Stair *s = c;
    (void)noPrior;
    if (s->terminated) return log_error(s, "fmi2DoStep: the simulation has ended");
    int ends = t + h >= s->stop_at - 1e-9; /* the simulation ends at stop_at: a normal end, not an error */
    s->time = ends ? s->stop_at : t + h;
    s->last_ok = s->time;
    s->counter = 1 + (int)floor(s->time + 1e-9);
    if (ends) {
        s->terminated = 1;
        return fmi2Discard;
    }
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)k; (void)v; return log_error(c, "fmi2GetStatus"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return log_error(c, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *v = ((Stair *)c)->last_ok;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; return log_error(c, "fmi2GetIntegerStatus"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (k != fmi2Terminated) return log_error(c, "fmi2GetBooleanStatus: only fmi2Terminated");
    *v = ((Stair *)c)->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; return log_error(c, "fmi2GetStringStatus"); }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)st; return log_error(c, "no FMU state"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { (void)st; return log_error(c, "no FMU state"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)st; return log_error(c, "no FMU state"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) { (void)st; (void)n; return log_error(c, "no FMU state"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) { (void)st; (void)b; (void)n; return log_error(c, "no FMU state"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st) { (void)b; (void)n; (void)st; return log_error(c, "no FMU state"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return log_error(c, "no directional derivatives");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    return log_error(c, "no input derivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    return log_error(c, "no output derivatives");
}
