/*
** api/vx_machine.h -- the machine registry: the names vxCreateContext accepts.
**
** A machine string is one of
**   NULL or "reference"   the float64 reference renderer;
**   NAME                  a registered machine with its built-in defaults ("vxsim machines");
**   NAME:FILE             that machine, then the INI file FILE over its defaults;
**   FILE                  an INI file; its [machine] kind = NAME picks the machine (without
**                         one, the default timed machine, vx_machine_default()).
** then the context's settings ("section.key=value") over all of it.
**
** The built-in machines are one constant table in the composition root
** (driver/machines.c), the only file that names them; a program or a test can add
** its own with vx_machine_register (docs/architecture.md, "Adding a machine").
** The registry is safe to use from several threads at once.
*/
#ifndef VX_MACHINE_H
#define VX_MACHINE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include "api/vx_backend.h"

typedef struct vx_machine_desc vx_machine_desc;

struct vx_machine_desc {
    const char *name;           /* [a-z0-9_]+, unique */
    const char *description;    /* one line, for `vxsim machines` */
    const char *ini;            /* its shipped INI (in sim/configs/, installed in share/vxsim/configs/),
                                   or NULL */
    const char *base;           /* INI text over the model tables' defaults before any file
                                   (a variant of another machine: one bus key, say), or NULL */
    /* Build an instance: ini_path (may be NULL) over the defaults, then settings. */
    vx_backend *(*create)(const vx_machine_desc *d, const char *ini_path, int width, int height,
                          const char *const *settings, char *err, size_t errlen);
    /* Write the effective configuration as INI (may be NULL: no configuration). */
    bool (*dump_config)(const vx_machine_desc *d, const char *ini_path,
                        const char *const *settings, FILE *out, char *err, size_t errlen);
};

/* Defined by the composition root (driver/machines.c): the built-in machines and
** the kind an INI file without [machine] kind describes. */
extern const vx_machine_desc *const vx_builtin_machines[];
extern const size_t vx_builtin_machine_count;
extern const char *const vx_default_machine_kind;

/* Add a machine (borrowed: it must outlive every use). False with the reason for
** a bad or taken name or a missing create. */
bool vx_machine_register(const vx_machine_desc *d, char *err, size_t errlen);

/* Built-in machines first, then registered ones in registration order. */
size_t                 vx_machine_count(void);
const vx_machine_desc *vx_machine_at(size_t i);
const vx_machine_desc *vx_machine_find(const char *name);
const vx_machine_desc *vx_machine_default(void);

/* A machine string resolved: *d the machine, ini_path the INI file to load over it
** (empty for none). False with the reason in err. */
bool vx_machine_resolve(const char *machine, const vx_machine_desc **d, char *ini_path,
                        size_t ini_len, char *err, size_t errlen);

/* vxCreateContext's backend for a machine string. NULL with the reason in err. */
vx_backend *vx_machine_create(const char *machine, int width, int height,
                              const char *const *settings, char *err, size_t errlen);

#endif
