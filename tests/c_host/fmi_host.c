/*
 * A minimal FMI 2.0 co-simulation host in C, for the tests: no Python in this process.
 *
 * usage: fmi_host [--cycles N] [--unload] FMU [--and FMU]...
 *   FMU: [--string VR=VALUE]... <binary.so> <model identifier> <guid> <resource URI> <steps> <step size> [vr...]
 *
 * It reports whether a Python interpreter (or any libpython) is in the process before it loads the FMUs,
 * dlopens every FMU binary, then N times (--cycles, default 1): instantiates every FMU (all of them alive
 * at once), sets the String values given (fmi2SetString), runs fmi2SetupExperiment,
 * fmi2EnterInitializationMode and fmi2ExitInitializationMode of each, then <steps> rounds in which each
 * FMU takes one fmi2DoStep and is read with fmi2GetReal of its value references (one line per FMU and
 * step: "<identifier> <cycle> t v1 v2 ..."), then fmi2Terminate and fmi2FreeInstance of each.
 * With --unload it dlcloses the binaries before it leaves, as fmpy does; without, they stay loaded until
 * exit, as in most C++ hosts.
 *
 * It returns from main, so every atexit handler and library destructor runs (where pythonfmu 0.7.0's
 * binary corrupted the heap before the status shim's fix, fmus/packaging/python_lifetime.c). Exit status:
 * 0 on success, 1 on bad usage, 2 if a dlopen fails (dlerror() is printed), 3 if a call fails (the other
 * instances are freed first; after fmi2Fatal an instance is not called again).
 *
 * Its logger is strict: it treats the message as the standard's printf-style format and aborts (exit
 * status 134) if an FMU hands it a NULL instance name, category or message, as hosts that print them do.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                     fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*OneArg)(fmi2Component);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
typedef void (*FreeInstance)(fmi2Component);

typedef struct {
    const char *binary, *ident, *guid, *uri;
    int steps;
    double h;
    size_t nvr, nstr;
    fmi2ValueReference *vr, *str_vr;
    fmi2Real *values;
    const char **str_value;
    void *lib;
    Instantiate instantiate;
    SetupExperiment setup;
    OneArg enter, exit_init, terminate;
    DoStep do_step;
    GetReal get_real;
    SetString set_string;
    FreeInstance free_instance;
    fmi2Component c; /* NULL when not instantiated, or dead after fmi2Fatal */
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) __attribute__((format(printf, 5, 6)));

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    if (!name || !category || !message) {
        fprintf(stderr, "fmi_host: the FMU passed the logger a NULL %s (status %d)\n",
                !name ? "instance name" : !category ? "category" : "message", (int)status);
        abort();
    }
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s] %s (status %d): ", category, name, (int)status);
    vfprintf(stderr, message, args); /* the standard's logger: the message is a printf format */
    fputc('\n', stderr);
    va_end(args);
}

/* Is a libpython mapped into this process? */
static const char *libpython_mapped(void) {
    FILE *maps = fopen("/proc/self/maps", "r");
    char line[4096];
    const char *found = "no";
    if (!maps) return "unknown";
    while (fgets(line, sizeof line, maps))
        if (strstr(line, "libpython")) {
            found = "yes";
            break;
        }
    fclose(maps);
    return found;
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        const char *why = dlerror();
        fprintf(stderr, "missing symbol %s: %s\n", name, why ? why : "(no reason given)");
    }
    return f;
}

static int load(Fmu *f) {
    f->lib = dlopen(f->binary, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        const char *why = dlerror();
        printf("dlopen failed: %s\n", why ? why : "(no reason given)");
        return 0;
    }
    f->instantiate = (Instantiate)symbol(f->lib, "fmi2Instantiate");
    f->setup = (SetupExperiment)symbol(f->lib, "fmi2SetupExperiment");
    f->enter = (OneArg)symbol(f->lib, "fmi2EnterInitializationMode");
    f->exit_init = (OneArg)symbol(f->lib, "fmi2ExitInitializationMode");
    f->do_step = (DoStep)symbol(f->lib, "fmi2DoStep");
    f->get_real = (GetReal)symbol(f->lib, "fmi2GetReal");
    f->set_string = (SetString)symbol(f->lib, "fmi2SetString");
    f->terminate = (OneArg)symbol(f->lib, "fmi2Terminate");
    f->free_instance = (FreeInstance)symbol(f->lib, "fmi2FreeInstance");
    return f->instantiate && f->setup && f->enter && f->exit_init && f->do_step && f->get_real && f->set_string &&
           f->terminate && f->free_instance;
}

/* Parse one FMU's arguments from argv[*i] up to the next "--and" or the end; 0 on bad usage. */
static int parse_fmu(Fmu *f, int argc, char **argv, int *i) {
    int first = *i, n;
    memset(f, 0, sizeof *f);
    while (*i + 1 < argc && strcmp(argv[*i], "--string") == 0) *i += 2;
    f->nstr = (size_t)(*i - first) / 2;
    f->str_vr = calloc(f->nstr + 1, sizeof *f->str_vr);
    f->str_value = calloc(f->nstr + 1, sizeof *f->str_value);
    for (size_t k = 0; k < f->nstr; k++) {
        char *arg = argv[first + 2 * (int)k + 1], *eq = strchr(arg, '=');
        if (!eq) return 0;
        f->str_vr[k] = (fmi2ValueReference)strtoul(arg, NULL, 10);
        f->str_value[k] = eq + 1;
    }
    for (n = 0; *i + n < argc && strcmp(argv[*i + n], "--and") != 0; n++) {}
    if (n < 6) return 0;
    f->binary = argv[*i];
    f->ident = argv[*i + 1];
    f->guid = argv[*i + 2];
    f->uri = argv[*i + 3];
    f->steps = atoi(argv[*i + 4]);
    f->h = atof(argv[*i + 5]);
    f->nvr = (size_t)(n - 6);
    f->vr = calloc(f->nvr + 1, sizeof *f->vr);
    f->values = calloc(f->nvr + 1, sizeof *f->values);
    for (size_t k = 0; k < f->nvr; k++) f->vr[k] = (fmi2ValueReference)strtoul(argv[*i + 6 + (int)k], NULL, 10);
    *i += n;
    return 1;
}

static void free_all(Fmu *fmus, int count) {
    for (int j = 0; j < count; j++)
        if (fmus[j].c) {
            fmus[j].free_instance(fmus[j].c);
            fmus[j].c = NULL;
        }
}

/* A failed call: say so, forget a dead (fmi2Fatal) instance, free the others; 0 if it failed. */
static int ok(fmi2Status status, Fmu *f, const char *what, Fmu *fmus, int count) {
    if (status <= fmi2Warning) return 1;
    fprintf(stderr, "%s: %s failed with status %d\n", f->ident, what, (int)status);
    if (status == fmi2Fatal) f->c = NULL;
    free_all(fmus, count);
    return 0;
}

static int run(Fmu *fmus, int count, int cycle) {
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    int rounds = 0;
    for (int j = 0; j < count; j++) {
        Fmu *f = &fmus[j];
        f->c = f->instantiate(f->ident, fmi2CoSimulation, f->guid, f->uri, &callbacks, 0, 0);
        if (!f->c) {
            fprintf(stderr, "%s: fmi2Instantiate failed\n", f->ident);
            free_all(fmus, count);
            return 3;
        }
        if (f->steps > rounds) rounds = f->steps;
    }
    for (int j = 0; j < count; j++) {
        Fmu *f = &fmus[j];
        for (size_t k = 0; k < f->nstr; k++)
            if (!ok(f->set_string(f->c, &f->str_vr[k], 1, &f->str_value[k]), f, "fmi2SetString", fmus, count))
                return 3;
        if (!ok(f->setup(f->c, 0, 0.0, 0.0, 1, f->steps * f->h), f, "fmi2SetupExperiment", fmus, count) ||
            !ok(f->enter(f->c), f, "fmi2EnterInitializationMode", fmus, count) ||
            !ok(f->exit_init(f->c), f, "fmi2ExitInitializationMode", fmus, count))
            return 3;
    }
    for (int k = 0; k < rounds; k++)
        for (int j = 0; j < count; j++) {
            Fmu *f = &fmus[j];
            if (k >= f->steps) continue;
            if (!ok(f->do_step(f->c, k * f->h, f->h, 1), f, "fmi2DoStep", fmus, count) ||
                !ok(f->get_real(f->c, f->vr, f->nvr, f->values), f, "fmi2GetReal", fmus, count))
                return 3;
            printf("%s %d %.17g", f->ident, cycle, (k + 1) * f->h);
            for (size_t i = 0; i < f->nvr; i++) printf(" %.17g", f->values[i]);
            printf("\n");
        }
    for (int j = 0; j < count; j++)
        if (!ok(fmus[j].terminate(fmus[j].c), &fmus[j], "fmi2Terminate", fmus, count)) return 3;
    free_all(fmus, count);
    return 0;
}

int main(int argc, char **argv) {
    int cycles = 1, unload = 0, count = 0, i = 1, code = 0;
    Fmu *fmus = calloc((size_t)argc, sizeof *fmus);
    for (; i < argc && argv[i][0] == '-' && argv[i][1] == '-'; i++) {
        if (strcmp(argv[i], "--cycles") == 0 && i + 1 < argc) cycles = atoi(argv[++i]);
        else if (strcmp(argv[i], "--unload") == 0) unload = 1;
        else if (strcmp(argv[i], "--string") == 0) break;
        else {
            fprintf(stderr, "unknown option %s\n", argv[i]);
            return 1;
        }
    }
    while (i < argc) {
        if (!parse_fmu(&fmus[count++], argc, argv, &i)) {
            fprintf(stderr, "usage: %s [--cycles N] [--unload] [--string VR=VALUE]... binary identifier guid "
                            "resourceURI steps h [vr...] [--and ...]\n", argv[0]);
            return 1;
        }
        if (i < argc) i++; /* "--and" */
    }
    if (count == 0) {
        fprintf(stderr, "usage: %s [--cycles N] [--unload] FMU [--and FMU]...\n", argv[0]);
        return 1;
    }
    /* Before the FMUs are loaded: is any Python interpreter in this process? */
    printf("python before dlopen: %s\n", dlsym(RTLD_DEFAULT, "Py_IsInitialized") ? "yes" : "no");
    printf("libpython mapped before dlopen: %s\n", libpython_mapped());
    for (int j = 0; j < count; j++)
        if (!load(&fmus[j])) return 2;
    for (int cycle = 0; cycle < cycles && code == 0; cycle++) code = run(fmus, count, cycle);
    printf("libpython mapped after the run: %s\n", libpython_mapped());
    if (unload)
        for (int j = 0; j < count; j++) dlclose(fmus[j].lib);
    for (int j = 0; j < count; j++) {
        free(fmus[j].vr);
        free(fmus[j].values);
        free(fmus[j].str_vr);
        free(fmus[j].str_value);
    }
    free(fmus);
    if (code == 0) printf("ok\n");
    return code;
}
