/*
** driver/vis48xp/driver.h -- the host driver of the simulated VISUALIZE-48XP volume board:
** implements the Voxelator backend interface against the chip and bus models.
*/
#ifndef DRV_DRIVER_H
#define DRV_DRIVER_H

#include "api/vx_backend.h"

/* machine: "vis48xp" (built-in defaults) or a path to an INI machine description;
** settings: NULL-terminated "section.key=value" overrides. NULL with err on failure. */
vx_backend *drv_backend_create(const char *machine, int width, int height,
                               const char *const *settings, char *err, size_t errlen);

#endif
