/*
** sim/cmd/exitcodes.h -- the exit status of vxsim and vxtrace: one table for
** both (docs/vxsim.md and docs/vxtrace.md, "Exit status"), so a script can tell
** a mistyped command from a bad file from a run that failed.
*/
#ifndef SIM_CMD_EXITCODES_H
#define SIM_CMD_EXITCODES_H

enum {
    VXS_EXIT_OK      = 0,   /* did what was asked */
    VXS_EXIT_FAILED  = 1,   /* ran and failed: an API error, frames not closed, a check failed */
    VXS_EXIT_USAGE   = 2,   /* the command line: an option, value, range, machine or configuration;
                               an output that is an input or is named twice */
    VXS_EXIT_FILE    = 3    /* a file: an input missing, unreadable or corrupt; an output
                               that cannot be created or written */
};

#endif
