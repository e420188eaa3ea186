/*
** sim/cmd/outfile.c -- output files that replace their target only once they
** are complete (outfile.h). The temporary sits in the target's own directory so
** the final rename stays on one file system and is atomic.
*/
/* realpath (a symlinked target is replaced where it points) is XSI, not base POSIX. */
#define _XOPEN_SOURCE 700
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include "sim/cmd/outfile.h"
#include "sim/tmpfile.h"

/* path's directory ("." when it has none) and its last component. */
static void split(const char *path, char *dir, size_t dlen, const char **base)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        snprintf(dir, dlen, ".");
        *base = path;
    } else if (slash == path) {
        snprintf(dir, dlen, "/");
        *base = slash + 1;
    } else {
        snprintf(dir, dlen, "%.*s", (int)(slash - path), path);
        *base = slash + 1;
    }
}

/* The resolved directory and name of a path that may not exist yet: realpath
** of its directory, then the name; the path itself if the directory is missing. */
static void resolved_name(const char *path, char *out, size_t n)
{
    char dir[4096], real[PATH_MAX];
    const char *base;
    split(path, dir, sizeof dir, &base);
    if (realpath(dir, real))
        snprintf(out, n, "%s/%s", strcmp(real, "/") == 0 ? "" : real, base);
    else
        snprintf(out, n, "%s", path);
}

bool vxs_same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    bool ea = stat(a, &sa) == 0, eb = stat(b, &sb) == 0;
    if (ea && eb)
        return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    if (ea != eb)
        return false;           /* one exists and the other does not */
    char ra[4200], rb[4200];
    resolved_name(a, ra, sizeof ra);
    resolved_name(b, rb, sizeof rb);
    return strcmp(ra, rb) == 0;
}

const char *vxs_same_file_any(const char *path, const char *const *names, size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (names[k] && vxs_same_file(path, names[k]))
            return names[k];
    return NULL;
}

bool vxs_outfile_open(vxs_outfile *o, const char *path, char *err, size_t errlen)
{
    memset(o, 0, sizeof *o);
    snprintf(o->name, sizeof o->name, "%s", path);
    o->f = sim_tmpfile_open(path, "w", o->target, sizeof o->target, o->tmp, sizeof o->tmp);
    if (!o->f) {
        if (errno == EISDIR)
            snprintf(err, errlen, "cannot write %s: names a directory, not a file", path);
        else
            snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        return false;
    }
    return true;
}

bool vxs_outfile_commit(vxs_outfile *o, char *err, size_t errlen)
{
    if (!o->f) {
        snprintf(err, errlen, "cannot write %s: not open", o->name);
        return false;
    }
    FILE *f = o->f;
    o->f = NULL;
    int e = 0;
    errno = 0;
    if (fflush(f) != 0 || ferror(f))
        e = errno ? errno : EIO;
    /* Synced before the rename, so a crash cannot leave the name on an empty file. */
    if (!e && o->tmp[0] && fsync(fileno(f)) != 0)
        e = errno;
    if (fclose(f) != 0 && !e)
        e = errno ? errno : EIO;
    if (!e && o->tmp[0] && rename(o->tmp, o->target) != 0)
        e = errno;
    if (e) {
        snprintf(err, errlen, "cannot write %s: %s", o->name, strerror(e));
        if (o->tmp[0])
            unlink(o->tmp);
        o->tmp[0] = '\0';
        return false;
    }
    o->tmp[0] = '\0';
    return true;
}

void vxs_outfile_abort(vxs_outfile *o)
{
    if (o->f)
        fclose(o->f);
    o->f = NULL;
    if (o->tmp[0])
        unlink(o->tmp);         /* ours: the target is never touched */
    o->tmp[0] = '\0';
}
