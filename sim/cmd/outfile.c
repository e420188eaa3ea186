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

/* A name no other writer is using: open with O_EXCL, so a clash is retried,
** never shared. mkstemp would do, but creates 0600 whatever the umask says. */
static int create_tmp(vxs_outfile *o, const char *dir, const char *base, mode_t mode)
{
    static unsigned counter;
    static const char digits[] = "abcdefghijklmnopqrstuvwxyz0123456789";
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t x = (uint64_t)ts.tv_nsec ^ ((uint64_t)getpid() << 32);
    for (int attempt = 0; attempt < 100; attempt++) {
        uint64_t v = x + (uint64_t)(++counter) * 0x9E3779B97F4A7C15u;
        char suffix[7];
        for (int k = 0; k < 6; k++, v /= 36)
            suffix[k] = digits[v % 36];
        suffix[6] = '\0';
        int n = snprintf(o->tmp, sizeof o->tmp, "%s/.%s.%s", dir, base, suffix);
        if (n < 0 || (size_t)n >= sizeof o->tmp) {
            errno = ENAMETOOLONG;
            return -1;
        }
        int fd = open(o->tmp, O_WRONLY | O_CREAT | O_EXCL, mode);
        if (fd >= 0 || errno != EEXIST)
            return fd;
    }
    return -1;
}

bool vxs_outfile_open(vxs_outfile *o, const char *path, char *err, size_t errlen)
{
    memset(o, 0, sizeof *o);
    snprintf(o->name, sizeof o->name, "%s", path);
    snprintf(o->target, sizeof o->target, "%s", path);
    struct stat st;
    bool exists = stat(path, &st) == 0;
    if (exists && !S_ISREG(st.st_mode)) {
        /* A device or a pipe: nothing to replace, write it as it is. */
        o->f = fopen(path, "w");
        if (!o->f) {
            snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
            return false;
        }
        return true;
    }
    struct stat lst;
    char real[PATH_MAX];
    if (lstat(path, &lst) == 0 && S_ISLNK(lst.st_mode) && realpath(path, real))
        snprintf(o->target, sizeof o->target, "%s", real);  /* replace what the link points at */
    char dir[4096];
    const char *base;
    split(o->target, dir, sizeof dir, &base);
    if (!*base) {
        snprintf(err, errlen, "cannot write %s: names a directory, not a file", path);
        return false;
    }
    int fd = create_tmp(o, dir, base, 0666);
    if (fd < 0) {
        snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        o->tmp[0] = '\0';
        return false;
    }
    /* The file keeps the mode it had; a new one gets 0666 less the umask (open's). */
    if (exists)
        (void)fchmod(fd, st.st_mode & 07777);
    o->f = fdopen(fd, "w");
    if (!o->f) {
        snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        close(fd);
        unlink(o->tmp);
        o->tmp[0] = '\0';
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
