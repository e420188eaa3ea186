/*
** sim/tmpfile.h -- the one way a tool writes a file without risking the old one:
** a temporary beside the target (same directory, so the final rename is atomic),
** created with O_EXCL (never someone else's file) and with the mode the target
** has, or 0666 less the umask for a new one. The caller writes it, then syncs it
** and renames it over the target, or removes it (sim/cmd/outfile.c, the trace writer).
*/
#ifndef SIM_TMPFILE_H
#define SIM_TMPFILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

/* Open path for writing. A path that exists and is not a regular file (a device,
** a FIFO) is opened itself: tmp is then "" and there is nothing to publish. Else
** target gets what will be replaced (path, or where a symlink points) and tmp the
** temporary's name. fmode is fdopen's ("w", "wb"). NULL with errno set on failure
** (EISDIR for a path ending in '/'), and no file left behind. */
FILE *sim_tmpfile_open(const char *path, const char *fmode, char *target, size_t tlen,
                       char *tmp, size_t tmplen);

#endif
