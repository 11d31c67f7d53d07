/* The embedded interpreter's lifetime and the exit order of pythonfmu 0.7.0's binary: see python_lifetime.c. */
#ifndef TAILSITTER_PYTHON_LIFETIME_H
#define TAILSITTER_PYTHON_LIFETIME_H

/* Call once pythonfmu's binary is loaded (its handle): makes its exit-time release safe. */
void lifetime_adopt(void *pythonfmu_binary);
/* Call before every fmi2Instantiate of pythonfmu: in a host without Python, start the interpreter here. */
void lifetime_start_interpreter(void);
/* Release pythonfmu's interpreter owner now (idempotent); before pythonfmu's binary may be unloaded. */
void lifetime_release(void);

#endif
