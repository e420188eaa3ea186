/*
** api/vx_machine.c -- the machine registry (see vx_machine.h): resolving a machine
** string and the list of machines. It names no machine: the built-in ones come
** from the composition root's table, others from vx_machine_register.
*/
#include "api/vx_machine.h"

#include <errno.h>
#include <ini.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

enum { VX_MAX_REGISTERED = 64 };

static pthread_mutex_t reg_lock = PTHREAD_MUTEX_INITIALIZER;
static const vx_machine_desc *registered[VX_MAX_REGISTERED];
static size_t nregistered;

static bool valid_name(const char *s, size_t n)
{
    if (n == 0 || n >= 64)
        return false;
    for (size_t i = 0; i < n; i++)
        if (!((s[i] >= 'a' && s[i] <= 'z') || (s[i] >= '0' && s[i] <= '9') || s[i] == '_'))
            return false;
    return true;
}

static const vx_machine_desc *find_n(const char *name, size_t n)
{
    for (size_t i = 0; i < vx_builtin_machine_count; i++)
        if (strlen(vx_builtin_machines[i]->name) == n && memcmp(vx_builtin_machines[i]->name, name, n) == 0)
            return vx_builtin_machines[i];
    const vx_machine_desc *found = NULL;
    pthread_mutex_lock(&reg_lock);
    for (size_t i = 0; i < nregistered && !found; i++)
        if (strlen(registered[i]->name) == n && memcmp(registered[i]->name, name, n) == 0)
            found = registered[i];
    pthread_mutex_unlock(&reg_lock);
    return found;
}

bool vx_machine_register(const vx_machine_desc *d, char *err, size_t errlen)
{
    if (!d || !d->name || !d->create) {
        snprintf(err, errlen, "vx_machine_register: a machine needs a name and a create operation");
        return false;
    }
    if (!valid_name(d->name, strlen(d->name))) {
        snprintf(err, errlen, "vx_machine_register: \"%s\" is not a machine name ([a-z0-9_], 1..63)",
                 d->name);
        return false;
    }
    if (find_n(d->name, strlen(d->name))) {
        snprintf(err, errlen, "vx_machine_register: machine \"%s\" exists already", d->name);
        return false;
    }
    pthread_mutex_lock(&reg_lock);
    bool ok = nregistered < VX_MAX_REGISTERED;
    if (ok)
        registered[nregistered++] = d;
    pthread_mutex_unlock(&reg_lock);
    if (!ok)
        snprintf(err, errlen, "vx_machine_register: at most %d machines can be registered",
                 VX_MAX_REGISTERED);
    return ok;
}

size_t vx_machine_count(void)
{
    pthread_mutex_lock(&reg_lock);
    size_t n = nregistered;
    pthread_mutex_unlock(&reg_lock);
    return vx_builtin_machine_count + n;
}

const vx_machine_desc *vx_machine_at(size_t i)
{
    if (i < vx_builtin_machine_count)
        return vx_builtin_machines[i];
    i -= vx_builtin_machine_count;
    pthread_mutex_lock(&reg_lock);
    const vx_machine_desc *d = i < nregistered ? registered[i] : NULL;
    pthread_mutex_unlock(&reg_lock);
    return d;
}

const vx_machine_desc *vx_machine_find(const char *name)
{
    return name ? find_n(name, strlen(name)) : NULL;
}

const vx_machine_desc *vx_machine_default(void)
{
    return vx_machine_find(vx_default_machine_kind);
}

/* [machine] kind of an INI file, read before the machine's own loader sees it
** (that loader reports the file's other errors with their lines). */
typedef struct kind_scan {
    char kind[64];
    bool found, bad;
} kind_scan;

static int kind_handler(void *user, const char *section, const char *name, const char *value)
{
    kind_scan *k = user;
    if (strcmp(section, "machine") == 0 && strcmp(name, "kind") == 0) {
        k->found = true;
        k->bad = !valid_name(value, strlen(value));
        snprintf(k->kind, sizeof k->kind, "%s", value);
    }
    return 1;
}

bool vx_machine_resolve(const char *machine, const vx_machine_desc **d, char *ini_path,
                        size_t ini_len, char *err, size_t errlen)
{
    *d = NULL;
    if (ini_len)
        ini_path[0] = '\0';
    if (!machine)
        machine = "reference";
    if (!*machine) {
        snprintf(err, errlen, "empty machine name (NULL, a machine name from `vxsim machines`,"
                 " NAME:FILE.ini, or an INI path)");
        return false;
    }
    const char *colon = strchr(machine, ':');
    if (colon && valid_name(machine, (size_t)(colon - machine))) {
        *d = find_n(machine, (size_t)(colon - machine));
        if (!*d) {
            snprintf(err, errlen, "machine \"%.*s\" in \"%s\": no such machine (see `vxsim machines`)",
                     (int)(colon - machine), machine, machine);
            return false;
        }
        if (!colon[1] || strlen(colon + 1) >= ini_len) {
            snprintf(err, errlen, "machine \"%s\": no INI path after the ':' (or a path too long)", machine);
            return false;
        }
        snprintf(ini_path, ini_len, "%s", colon + 1);
        return true;
    }
    if ((*d = vx_machine_find(machine)))
        return true;
    FILE *f = fopen(machine, "r");
    if (!f) {
        snprintf(err, errlen, "machine \"%s\": not a machine name (see `vxsim machines`) and not a"
                 " readable INI file (%s)", machine, strerror(errno));
        return false;
    }
    kind_scan k;
    memset(&k, 0, sizeof k);
    ini_parse_file(f, kind_handler, &k);
    fclose(f);
    if (k.found && k.bad) {
        snprintf(err, errlen, "%s: [machine] kind = \"%s\": not a machine name", machine, k.kind);
        return false;
    }
    *d = k.found ? vx_machine_find(k.kind) : vx_machine_default();
    if (!*d) {
        snprintf(err, errlen, "%s: [machine] kind = %s: no such machine (see `vxsim machines`)", machine,
                 k.found ? k.kind : vx_default_machine_kind);
        return false;
    }
    if (strlen(machine) >= ini_len) {
        snprintf(err, errlen, "machine \"%s\": path too long", machine);
        return false;
    }
    snprintf(ini_path, ini_len, "%s", machine);
    return true;
}

vx_backend *vx_machine_create(const char *machine, int width, int height,
                              const char *const *settings, char *err, size_t errlen)
{
    const vx_machine_desc *d;
    char ini[4096];
    if (!vx_machine_resolve(machine, &d, ini, sizeof ini, err, errlen))
        return NULL;
    return d->create(d, ini[0] ? ini : NULL, width, height, settings, err, errlen);
}
