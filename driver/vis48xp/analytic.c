/*
** driver/vis48xp/analytic.c -- the analytic fidelity (see analytic.h). Not
** built yet: a context asking for it is refused with that reason.
*/
#include "driver/vis48xp/analytic.h"

#include <stdio.h>

drv_analytic *drv_an_create(drv_machine *m, char *err, size_t errlen)
{
    (void)m;
    snprintf(err, errlen, "vis48xp: run.fidelity=analytic is not built yet");
    return NULL;
}

void drv_an_destroy(drv_analytic *a)
{
    (void)a;
}

void drv_an_clear(drv_analytic *a, int width, int height)
{
    (void)a, (void)width, (void)height;
}

bool drv_an_triangles(drv_analytic *a, const vx_state *s, const vx_tri_batch *t, char *err, size_t errlen)
{
    (void)a, (void)s, (void)t, (void)err, (void)errlen;
    return false;
}

void drv_an_volume(drv_analytic *a, const drv_draw *d)
{
    (void)a, (void)d;
}

sim_time drv_an_frame_time(drv_analytic *a, const drv_frame_info *fi)
{
    (void)a, (void)fi;
    return 0;
}

void drv_an_report(drv_analytic *a, stats *s, const drv_frame_info *fi)
{
    (void)a, (void)s, (void)fi;
}

void drv_an_frame_reset(drv_analytic *a)
{
    (void)a;
}
