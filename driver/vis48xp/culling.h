/*
** driver/vis48xp/culling.h -- the board's modelled culling of whole blocks before
** they are fetched (docs/driver.md, "Culling"), each a [driver] parameter:
**   frustum (driver.frustum_cull): the block's sampling box lies outside one plane
**            of the view frustum (the drawn pixel rectangle, near and far);
**   depth   (driver.depth_cull): every pixel of the box's footprint holds geometry
**            nearer than the box's nearest point, so each of its fragments fails
**            the draw's depth test (LESS or LEQUAL, rasterizer path).
** Both tests are conservative: a culled block has no sample on any ray (frustum)
** or no fragment that could pass (depth), so the image never changes. They read
** only the state and the geometry's depth, never the volume's colours, so a
** timing-only run culls exactly what an image run culls.
*/
#ifndef DRV_CULLING_H
#define DRV_CULLING_H

#include <stdbool.h>
#include "api/vx_state.h"
#include "chips/raster_fb.h"

/* What a draw's tests need, set up once per draw. */
typedef struct drv_cull_view {
    bool   ok;                  /* finite matrices and a pixel to draw; false: cull nothing */
    double mvp[16];             /* projection * modelview, column-major */
    double plane[6][4];         /* clip-space half-spaces p . (x,y,z,w) >= 0 of the drawn pixels */
    double vp[4], dr[2];        /* viewport, depth range */
    int    rect[4];             /* drawn pixels [x0,x1) x [y0,y1) (dp_draw_rect) */
    double spacing[3];
} drv_cull_view;

void drv_cull_view_init(drv_cull_view *v, const vx_state *s);

/* The block at voxel lo with dim voxels per axis lies wholly outside the frustum. */
bool drv_cull_frustum(const drv_cull_view *v, const int lo[3], const int dim[3]);

/* Every fragment the block could send fails depth test func (VX_LESS or VX_LEQUAL;
** anything else: false) against fb's depth. */
bool drv_cull_depth(const drv_cull_view *v, const raster_fb *fb, VXenum func, const int lo[3],
                    const int dim[3]);

#endif
