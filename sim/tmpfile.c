/* sim/tmpfile.c -- writing beside the target, then renaming (see tmpfile.h). */
/* realpath (a symlinked target is replaced where it points) is XSI, not base POSIX. */
#define _XOPEN_SOURCE 700
#include "sim/tmpfile.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* A new name beside target, opened O_EXCL: a clash is retried, never shared.
** mkstemp would do, but creates 0600 whatever the umask says. */
static int create_tmp(const char *target, mode_t mode, char *tmp, size_t tmplen)
{
    static unsigned counter;
    static const char digits[] = "abcdefghijklmnopqrstuvwxyz0123456789";
    const char *slash = strrchr(target, '/');
    int dlen = slash ? (int)(slash - target) : 1;
    const char *dir = slash ? target : ".", *base = slash ? slash + 1 : target;
    if (!*base) {
        errno = EISDIR;
        return -1;
    }
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t x = (uint64_t)ts.tv_nsec ^ ((uint64_t)getpid() << 32);
    for (int attempt = 0; attempt < 100; attempt++) {
        uint64_t v = x + (uint64_t)(++counter) * 0x9E3779B97F4A7C15u;
        char suffix[7];
        for (int k = 0; k < 6; k++, v /= 36)
            suffix[k] = digits[v % 36];
        suffix[6] = '\0';
        int n = snprintf(tmp, tmplen, "%.*s/.%s.%s", dlen, dir, base, suffix);
        if (n < 0 || (size_t)n >= tmplen) {
            errno = ENAMETOOLONG;
            return -1;
        }
        int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, mode);
        if (fd >= 0 || errno != EEXIST)
            return fd;
    }
    return -1;
}

FILE *sim_tmpfile_open(const char *path, const char *fmode, char *target, size_t tlen,
                       char *tmp, size_t tmplen)
{
    tmp[0] = '\0';
    snprintf(target, tlen, "%s", path);
    struct stat st;
    bool exists = stat(path, &st) == 0;
    if (exists && !S_ISREG(st.st_mode))
        return fopen(path, fmode);      /* nothing to rename over */
    struct stat lst;
    char real[PATH_MAX];
    if (lstat(path, &lst) == 0 && S_ISLNK(lst.st_mode) && realpath(path, real))
        snprintf(target, tlen, "%s", real);     /* replace what the link points at */
    int fd = create_tmp(target, 0666, tmp, tmplen);
    if (fd < 0) {
        tmp[0] = '\0';
        return NULL;
    }
    if (exists)
        (void)fchmod(fd, st.st_mode & 07777);   /* the file keeps its mode */
    FILE *f = fdopen(fd, fmode);
    if (!f) {
        int e = errno;
        close(fd);
        unlink(tmp);
        tmp[0] = '\0';
        errno = e;
    }
    return f;
}
