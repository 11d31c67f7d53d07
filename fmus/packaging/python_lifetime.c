/*
 * The embedded interpreter's lifetime, and why hosts crashed at exit (part of the status shim, linux64).
 *
 * pythonfmu 0.7.0's binary (PySlaveInstance.cpp) keeps the object that starts and finalizes its interpreter
 * in a namespace-scope static, `std::shared_ptr<PyState> pyState`, created by the first fmi2Instantiate
 * (make_shared: one 128-byte heap block holding the control block and the PyState). Two things release
 * that static when the process exits, in this order:
 *
 *   1. its C++ destructor, which the compiler registered with __cxa_atexit when the binary was loaded:
 *      exit() runs it with the atexit handlers. It drops the last reference, deletes the PyState (joining
 *      its thread, which calls Py_Finalize if that PyState started the interpreter) and frees the block,
 *      but leaves the static's pointers as they were;
 *   2. the binary's __attribute__((destructor)) onLibraryUnload, run later by _dl_fini, after every atexit
 *      handler: it calls finalizePythonInterpreter(), `pyState = nullptr`, which releases the same control
 *      block a second time: it decrements the use count 8 bytes into the freed block (valgrind, the C test
 *      host without this file: "Invalid read of size 4 at finalizePythonInterpreter ... 8 bytes inside a
 *      block of size 128 free'd ... by __run_exit_handlers"). In a freed chunk glibc keeps its free-list
 *      pointers there, so the decrement corrupts the heap, and the next free() that walks that list aborts
 *      the process (status 134): "free(): corrupted unsorted chunks" or "corrupted double-linked list",
 *      found in whatever runs next at exit (libgfortran's unit cleanup of scipy, OpenBLAS's
 *      blas_thread_shutdown_). Whether it aborts depends on which list the block went to (the tcache or
 *      the unsorted bin), hence "in 2 of 5 runs"; it is the same in a Python host (the CLI, pytest).
 *
 * The binary is never unloaded before exit: it has STB_GNU_UNIQUE symbols, which make glibc ignore dlclose
 * of it, so 1 and 2 always run at process exit, in that order.
 *
 * The fix, in the shim that loads the binary:
 *
 *   - lifetime_adopt() registers lifetime_release() with atexit() right after the binary is loaded. atexit
 *     handlers run last-registered first, so it runs before 1. It calls the binary's own exported
 *     finalizePythonInterpreter() once: the static becomes empty while everything is alive, and 1 and 2
 *     then find an empty pointer and do nothing. (Registered by the shim's library, the handler also runs
 *     if the host unloads the shim, before it is unmapped; the shim's destructor calls it too.)
 *
 *   - releasing that object must not finalize the interpreter: at exit it would run Python's finalization
 *     inside the host's exit(), and at the unload of one FMU it would pull the interpreter from under the
 *     others (all pythonfmu FMUs of a process share one). So the shim starts the interpreter itself, before
 *     pythonfmu's first fmi2Instantiate, when none runs in the process (a C or C++ host):
 *     Py_InitializeEx(0) (no signal handlers: Ctrl-C stays the host's; UTF-8 mode where the python program
 *     would use it: wants_utf8_mode), then PyEval_SaveThread to release
 *     the GIL, which pythonfmu takes with PyGILState_Ensure on every call. pythonfmu's PyState then finds an
 *     interpreter running, owns nothing, and its thread ends at once. The interpreter is deliberately never
 *     finalized: it lives until the process ends, like the host's other libraries; Python-level atexit
 *     functions and unflushed Python file buffers of a model are not run or written (the models of this
 *     project write no files and log through FMI). In a Python host (fmpy, the tailsitter CLI) the
 *     interpreter is the host's: nothing is started, and the release only joins pythonfmu's ended thread.
 *
 * Python's functions are looked up at run time (dlsym): the shim is not linked to libpython, so it loads
 * and reports a missing libpython through the FMI logger like the rest.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "python_lifetime.h"

static void (*finalize_owner)(void) = NULL; /* pythonfmu's finalizePythonInterpreter */
static void *binary = NULL;
static int released = 0;
static pthread_mutex_t mutex = PTHREAD_MUTEX_INITIALIZER;

static void *python_symbol(const char *name) {
    void *f = dlsym(RTLD_DEFAULT, name); /* libpython is global: LD_PRELOAD or --embed-python's helper */
    return f ? f : (binary ? dlsym(binary, name) : NULL);
}

void lifetime_release(void) {
    pthread_mutex_lock(&mutex);
    if (finalize_owner && !released) {
        released = 1;
        finalize_owner();
    }
    pthread_mutex_unlock(&mutex);
}

static void release_at_exit(void) { lifetime_release(); }

void lifetime_adopt(void *pythonfmu_binary) {
    pthread_mutex_lock(&mutex);
    binary = pythonfmu_binary;
    finalize_owner = (void (*)(void))dlsym(pythonfmu_binary, "finalizePythonInterpreter");
    pthread_mutex_unlock(&mutex);
    if (finalize_owner) atexit(release_at_exit);
}

/* The python program's rule (PEP 540): UTF-8 mode in the C or POSIX locale, or as PYTHONUTF8 says. An
   embedded interpreter (Py_InitializeEx) ignores PYTHONUTF8 and the C locale and decodes file names as
   ASCII, so a C host with no locale set failed on a resources folder named "é". */
static int wants_utf8_mode(void) {
    static const char *const LOCALE[] = {"LC_ALL", "LC_CTYPE", "LANG"};
    const char *env = getenv("PYTHONUTF8"), *locale = NULL;
    if (env && *env) return strcmp(env, "0") != 0;
    for (size_t i = 0; i < sizeof LOCALE / sizeof *LOCALE && !locale; i++) {
        const char *v = getenv(LOCALE[i]);
        if (v && *v) locale = v;
    }
    return !locale || strcmp(locale, "C") == 0 || strcmp(locale, "POSIX") == 0;
}

void lifetime_start_interpreter(void) {
    int (*initialized)(void) = (int (*)(void))python_symbol("Py_IsInitialized");
    void (*initialize)(int) = (void (*)(int))python_symbol("Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))python_symbol("PyEval_SaveThread");
    if (!initialized || !initialize || !save_thread) return; /* pythonfmu will say what is missing */
    pthread_mutex_lock(&mutex);
    if (!initialized()) {
        int *utf8_mode = (int *)python_symbol("Py_UTF8Mode");
        if (utf8_mode && wants_utf8_mode()) *utf8_mode = 1;
        initialize(0);
        (void)save_thread(); /* the main thread state stays, unused, for the life of the process */
    }
    pthread_mutex_unlock(&mutex);
}
