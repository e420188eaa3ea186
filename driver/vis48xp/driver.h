/*
** driver/vis48xp/driver.h -- the host driver of the simulated VISUALIZE-48XP volume board:
** implements the Voxelator backend interface against the chip and bus models.
*/
#ifndef DRV_DRIVER_H
#define DRV_DRIVER_H

#include <stdbool.h>
#include <stdio.h>

#include "api/vx_backend.h"

/* The board configured from its tables' defaults, then the INI text base (a
** registered variant's, e.g. gsc1x; may be NULL), then the INI file ini_path
** (may be NULL), then settings (NULL-terminated "section.key=value"; may be
** NULL). NULL with the reason in err on failure. The machine registry
** (driver/machines.c) is its caller. */
vx_backend *drv_backend_create(const char *base, const char *ini_path, int width, int height,
                               const char *const *settings, char *err, size_t errlen);

/* Writes the effective configuration as reloadable INI (vxsim config --dump);
** the same layering as drv_backend_create. False with the reason in err. */
bool drv_dump_config(const char *base, const char *ini_path, const char *const *settings,
                     FILE *out, char *err, size_t errlen);

#endif
