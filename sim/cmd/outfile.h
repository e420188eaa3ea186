/*
** sim/cmd/outfile.h -- the commands' output files, written so a user's file is
** never lost: the data goes to a temporary file beside the target and is renamed
** over it only when everything was written (a failure leaves the old file as it
** was and no temporary behind), and an output that names an input, or another
** output, is refused before anything runs.
**
**   vxs_outfile o;
**   if (!vxs_outfile_open(&o, "out.json", err, sizeof err)) ...;   // the temp exists now
**   fputs(text, o.f);
**   if (!vxs_outfile_commit(&o, err, sizeof err)) ...;             // renamed over out.json
**   // or vxs_outfile_abort(&o): removes the temporary only
**
** A target that exists and is not a regular file (/dev/stdout, /dev/full, a FIFO)
** is written directly: there is nothing to rename over.
*/
#ifndef SIM_CMD_OUTFILE_H
#define SIM_CMD_OUTFILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

typedef struct vxs_outfile {
    FILE *f;                    /* NULL when not open */
    char  name[1024];           /* the path as given, for messages */
    char  target[4096];         /* what is replaced: the path, a symlink resolved */
    char  tmp[4096];            /* the temporary beside target; "" when written directly */
} vxs_outfile;

/* True when a and b name one file: the same device and inode when both exist,
** else the same directory (resolved) and name. Neither may be NULL. */
bool vxs_same_file(const char *a, const char *b);

/* The first of names[0..n) (NULL entries are skipped) that names the same file as
** path, or NULL. For refusing an output that is an input or another output. */
const char *vxs_same_file_any(const char *path, const char *const *names, size_t n);

/* Creates the temporary beside path (the directory must exist and be writable)
** with the mode the file will keep: the old file's, or 0666 less the umask.
** False with err naming the path and why. */
bool vxs_outfile_open(vxs_outfile *o, const char *path, char *err, size_t errlen);

/* Flushes, syncs, closes and renames the temporary over the target. On any
** failure the temporary is removed, the target is untouched, and err says why.
** Always leaves o closed. */
bool vxs_outfile_commit(vxs_outfile *o, char *err, size_t errlen);

/* Closes and removes the temporary (never the target). Safe on a closed o. */
void vxs_outfile_abort(vxs_outfile *o);

#endif
