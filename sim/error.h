/*
** sim/error.h -- the one way a model, the kernel or a driver reports why a call
** failed: a formatted message into a caller-owned buffer. Every error path that
** fills a (char *err, size_t errlen) pair uses it, so a NULL buffer, a zero
** length and truncation behave the same everywhere.
*/
#ifndef SIM_ERROR_H
#define SIM_ERROR_H

#include <stdbool.h>
#include <stddef.h>

/* Format into err (NULL or errlen 0: nothing is written; longer messages are cut
** at errlen - 1 and stay NUL-terminated). Returns false, so a failing check can
** end with `return sim_errf(err, errlen, "...", ...);`. */
bool sim_errf(char *err, size_t errlen, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif
