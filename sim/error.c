/* sim/error.c -- sim_errf (see error.h). */
#include "sim/error.h"

#include <stdarg.h>
#include <stdio.h>

bool sim_errf(char *err, size_t errlen, const char *fmt, ...)
{
    if (!err || !errlen)
        return false;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
    return false;
}
