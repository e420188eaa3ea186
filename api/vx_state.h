/*
** api/vx_state.h -- the complete rendering state of a context, as plain data.
** This is what a backend (the float64 reference renderer, the simulated board's
** driver, later other machines) receives with each draw: it depends on nothing
** but these types. The API layer (api/voxelator.c) owns and validates it; a
** backend only reads it.
*/
#ifndef VX_STATE_H
#define VX_STATE_H

#include <stdbool.h>
#include "api/voxelator.h"

#define VX_NUM_LIGHTS      8
#define VX_STACK_DEPTH     32
#define VX_FIELD_INTENSITY 0
#define VX_FIELD_GRADIENT  1
#define VX_FIELD_INDEX     2

typedef struct vx_light {
    bool   enabled;
    double ambient[4], diffuse[4], specular[4];
    double position[4];             /* eye coordinates (w = 0: directional) */
    double attenuation[3];          /* constant, linear, quadratic */
} vx_light;

typedef struct vx_field {
    int width, shift;               /* bits; width 0 = field unused */
} vx_field;

typedef struct vx_state {
    /* drawable */
    int      width, height;
    /* volume data definition */
    int      nx, ny, nz;
    double   spacing[3];
    VXenum   format;
    int      bits;                  /* 8, 12 or 16 (derived from format) */
    bool     has_index;             /* derived from format */
    int      block;                 /* the machine's block edge */
    /* visibility */
    bool           visibility_test;
    const VXubyte *mask;            /* borrowed; NULL = all visible */
    /* gradients */
    double   gradient_scale, gradient_epsilon;
    /* classification */
    vx_field field[3];              /* VX_FIELD_INTENSITY, _GRADIENT, _INDEX */
    int      lut_size;              /* entries */
    float   *lut;                   /* lut_size * 4 floats, straight RGBA in [0,1] */
    double   lut_ref_distance;
    /* lighting */
    bool     lighting;
    vx_light light[VX_NUM_LIGHTS];
    double   light_model_ambient[4];
    bool     local_viewer, two_side;
    double   mat_specular[4], mat_emission[4], mat_shininess;
    bool     color_material;
    /* projection (column-major, as OpenGL) */
    double   modelview[16], projection[16];
    int      viewport[4];
    double   depth_range[2];
    /* sampling, interpolation, ordering */
    double   sample_distance;
    VXenum   interpolation;         /* VX_NEAREST or VX_TRILINEAR */
    VXenum   ordering;              /* VX_FRONT_TO_BACK or VX_BACK_TO_FRONT */
    bool     early_termination;
    double   termination_threshold;
    /* fragment operations */
    bool     depth_test;
    VXenum   depth_func;
    bool     depth_mask;
    bool     alpha_test;
    VXenum   alpha_func;
    double   alpha_ref;
    bool     blend;
    VXenum   blend_src, blend_dst, blend_equation;
    bool     color_mask[4];
    /* geometry and clears */
    VXenum   shade_model;
    double   clear_color[4], clear_depth;
} vx_state;

/* The blocks handed to one vxDrawVolume, validated by the API layer:
** count == number of blocks of the defined volume; every action valid; sizes
** non-NULL when any block is compressed. */
typedef struct vx_block_list {
    int                 count;
    const void *const  *ptr;
    const VXenum       *action;
    const VXsizei      *size;       /* may be NULL when nothing is compressed */
} vx_block_list;

/* A triangle batch handed to one vxDrawTriangles (arrays of `count` vertices,
** normals/colours already defaulted by the API layer when the caller gave NULL). */
typedef struct vx_tri_batch {
    VXenum        mode;             /* VX_TRIANGLES or VX_TRIANGLE_STRIP */
    int           count;
    const float  *pos, *nrm, *col;
} vx_tri_batch;

/* What a machine offers; the API layer answers capability queries from it. */
typedef struct vx_caps {
    const char *renderer;
    int         block;              /* block edge */
    int         lut_size;
    int         max_volume_dim;
    int64_t     max_volume_voxels;
    int         max_viewport[2];
    bool        timing_only;        /* this instance computes no image (VX_TIMING_ONLY) */
} vx_caps;

#endif
