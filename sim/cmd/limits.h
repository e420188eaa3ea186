/*
** sim/cmd/limits.h -- the replay limits on the command line, shared by
** `vxsim replay` and `vxtrace verify`: --max-work N, --max-memory SIZE (B, KiB,
** MiB, GiB; 0: no limit), --max-seconds S (docs/trace-format.md, "Replay limits").
*/
#ifndef VXS_LIMITS_H
#define VXS_LIMITS_H

#include <stdbool.h>
#include <stddef.h>
#include "traces/replay.h"

/* Is opt one of the limit options? */
bool vxs_is_limit_option(const char *opt);
/* Apply opt's value to o; false with the reason in err (the value names itself). */
bool vxs_parse_limit(const char *opt, const char *val, trace_replay_opts *o, char *err, size_t errlen);

#define VXS_LIMITS_HELP \
"  --max-work N        replay: stop past N units of recorded work (default 2^40; 0: none)\n" \
"  --max-memory SIZE   replay: stop past SIZE of buffers the trace asks for (default 8GiB)\n" \
"  --max-seconds S     replay: stop after S seconds of wall time (default 3600; 0: none)\n"

#endif
