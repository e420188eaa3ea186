/* sim/cmd/limits.c -- replay limit options (see limits.h). */
#include "sim/cmd/limits.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

bool vxs_is_limit_option(const char *opt)
{
    return strcmp(opt, "--max-work") == 0 || strcmp(opt, "--max-memory") == 0 ||
           strcmp(opt, "--max-seconds") == 0;
}

/* A whole number with an optional binary size suffix. */
static bool parse_u64(const char *s, bool sizes, uint64_t *out)
{
    char *end;
    errno = 0;
    if (*s == '-' || *s == '+')
        return false;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || end == s)
        return false;
    uint64_t mul = 1;
    if (*end && sizes) {
        if (strcmp(end, "B") == 0) mul = 1;
        else if (strcmp(end, "KiB") == 0) mul = 1ull << 10;
        else if (strcmp(end, "MiB") == 0) mul = 1ull << 20;
        else if (strcmp(end, "GiB") == 0) mul = 1ull << 30;
        else return false;
    } else if (*end) {
        return false;
    }
    if (v > UINT64_MAX / mul)
        return false;
    *out = (uint64_t)v * mul;
    return true;
}

bool vxs_parse_limit(const char *opt, const char *val, trace_replay_opts *o, char *err, size_t errlen)
{
    if (strcmp(opt, "--max-seconds") == 0) {
        char *end;
        errno = 0;
        double s = strtod(val, &end);
        if (errno || end == val || *end || !isfinite(s) || s < 0 || s > 1e9) {
            snprintf(err, errlen, "--max-seconds %s: expected seconds, 0 to 1e9 (0: no limit)", val);
            return false;
        }
        o->max_seconds = s;
        return true;
    }
    bool mem = strcmp(opt, "--max-memory") == 0;
    uint64_t v;
    if (!parse_u64(val, mem, &v)) {
        snprintf(err, errlen, "%s %s: expected %s (0: no limit)", opt, val,
                 mem ? "a size such as 512MiB or 8GiB" : "a whole number");
        return false;
    }
    if (mem)
        o->max_memory = v;
    else
        o->max_work = v;
    return true;
}
