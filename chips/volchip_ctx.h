/*
** chips/volchip_ctx.h -- the draw context that the volume chip model's modules
** share, and what each module offers the others. The image path is
** chips/volchip_datapath.c (entry point) with volchip_{ctx,pool,tables,decode,
** classify,row,order,walk,tile,sample}.c; chips/volchip_count.c computes the
** work counts alone (timing-only mode). Private: included by chips/volchip_*.c
** only; the public interface is chips/volchip_datapath.h, the fixed-point
** roundings are chips/volchip_fixed.h.
*/
#ifndef CHIPS_VOLCHIP_CTX_H
#define CHIPS_VOLCHIP_CTX_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include "chips/volchip_datapath.h"
#include "api/vx_blocks.h"
#include "api/vx_rays.h"

#define DP_MAX_THREADS   DP_THREADS_MAX
#define DP_DEFAULT_THREADS 2     /* dp_options.threads = 0 */
#define DP_SPEC_BITS     12         /* specular table: 2^12 intervals of N.H */
#define DP_SPEC_FRAC     8          /* interpolation fraction bits inside an interval */
#define DP_TILE          512        /* image tiles of at most 512x512 pixels */
#define DP_LRU_MAX       8          /* classified blocks kept for out-of-order rays */
#define DP_LRU_BYTES     (64u << 20)
#define DP_DECODE_BYTES  (64u << 20)/* decoded compressed blocks kept for halos */
#define DP_CHUNK         32         /* rays per work item in the ray phase */
#define DP_SLICES        4          /* block slices per work item in classification */
#define DP_KSAT          256.0      /* lighting sums saturate at +-256 (in units of 1.0) */

enum { DP_I_NEAREST = 0, DP_I_TRILINEAR = 1 };
enum { DP_M_UNDER = 0, DP_M_OVER = 1, DP_M_MAX = 2, DP_M_GENERIC = 3 };
enum { DP_Z_NONE = 0, DP_Z_TEST = 1, DP_Z_TRACK = 2 };
enum { DP_L_NONE = 0, DP_L_FAST = 1, DP_L_GENERAL = 2 };
enum { DP_G_NONE = 0, DP_G_EXACT = 1, DP_G_QUANT = 2 };

/* ray flags */
#define DP_F_LIVE   1u              /* still compositing (not terminated) */
#define DP_F_DONE   2u              /* walked past its last sample */
#define DP_F_ZSET   4u              /* accumulation: zfirst holds a contributing sample's z */


typedef struct dp_ray {
    double a[3], dir[3];            /* as vx_ray */
    long   k0, k1;
    int16_t rem[4];                 /* under/over with aexp > 0: the accumulator's bits below
                                       the frame buffer's (value - (pixel << aexp)), per channel */
} dp_ray;

/* Walk state of a ray: the next sample, its block, and per axis the first k (in
** walk order) at which the cell index leaves the current block. */
typedef struct dp_walk {
    long kcur;
    long xk[3];
    int  bc[3];
} dp_walk;

/* A classified block: Q (packed RGBA, 16 bits a channel, at color_bits) of the
** block and its halo. */
typedef struct dp_qbuf {
    int       b;
    int       lo[3], qd[3];
    size_t    sy, sz;
    bool      zero;                 /* every Q is (0,0,0,0) */
    uint64_t *q;
    uint64_t  use;
} dp_qbuf;

typedef struct dp_light_fx {
    bool    positional;
    int64_t L[3], H[3];             /* directional, infinite viewer: quantized (normal_bits) */
    int64_t amb[3], dif[3], spc[3]; /* light_bits fractions; spc includes mat_specular */
    double  pos[4], att[3];
    double  Ld[3];                  /* directional: unit L in double */
} dp_light_fx;

/* Each thread's own: cache-line aligned, so one thread's counters (written per
** segment) never share a line with the other thread's pointers; at 136 bytes the
** two used to share one. */
typedef struct dp_thread {
    _Alignas(64) int tid;
    uint16_t *raw;                  /* gather buffer (intensity, voxel_bits values) */
    uint8_t  *idx;                  /* gather buffer (labels) */
    uint8_t  *mrow;                 /* one row's visible-and-not-skipped flags */
    int      *lit_i;                /* one row's voxels to light: offset, gradient, |g|, LUT entry */
    double   *lit_g, *lit_gm;
    uint64_t *lit_e;
    int64_t  *lit_n;
    uint64_t *bsamples;             /* per block */
    uint64_t *bfrags;               /* per block per chip (64 bits: checked when collected) */
    uint64_t  terminated;
    uint64_t  rays_hit;
    uint64_t  ortho_rays, ortho_refetched;  /* counting: see dp_work */
    uint64_t  qany;                 /* OR of the Q this thread classified for the block */
    uint64_t  segments;             /* segments sampled (which specialisation ran: dp_work) */
} dp_thread;

typedef struct dp_decoded {
    int      b;
    uint8_t *buf;
    uint64_t use;
} dp_decoded;

typedef struct dp_ctx dp_ctx;

/* A row of voxels to classify (steps 2-5), with its neighbours for the gradient. */
typedef struct dp_rowctx {
    const uint16_t *xr, *ym, *yp, *zm, *zp;     /* rows: own, y-/y+, z-/z+ */
    const uint8_t  *ir;                         /* labels */
    double          ydiv, zdiv, ymul, zmul;
    bool            y1s, z1s;                   /* one-sided (quantized mode) */
    int             j, k, i0, len;              /* voxel coordinates of the row start */
    int             xoff;                       /* offset of voxel i0 in the raw row */
    const uint8_t  *m;                          /* per voxel: visible and not skipped */
    uint64_t       *out;
    dp_thread      *t;
} dp_rowctx;

/* One ray's segment in one classified block (steps 6-9). */
typedef struct dp_segctx {
    dp_ctx        *x;
    dp_thread     *t;
    const dp_qbuf *q;
    size_t         pix;             /* tile pixel */
    int            px, py;          /* drawable pixel */
} dp_segctx;

/* The specialised loops (chips/volchip_row.c, chips/volchip_sample.c). */
typedef void (*dp_row_fn)(dp_ctx *x, const dp_rowctx *rc);
typedef void (*dp_segment_fn)(const dp_segctx *sc, long ka, long kb);

/* The worker threads (tids 1 .. nt-1): phases are published by bumping gen; each
** side spins briefly (phases are short and frequent) and then sleeps on a condition
** variable, so a waiting thread never takes the CPU from a working one on a loaded
** machine. done counts the workers that finished the current phase. */
typedef struct dp_worker {
    struct dp_pool *p;
    int             tid;
} dp_worker;

typedef struct dp_pool {
    pthread_t       th[DP_MAX_THREADS - 1];
    dp_worker       wk[DP_MAX_THREADS - 1];
    int             nworkers;       /* started */
    bool            started;
    atomic_uint     gen, done;
    atomic_bool     quit;
    pthread_mutex_t mu;
    pthread_cond_t  go, fin;
    void          (*fn)(dp_ctx *x, int tid);
    dp_ctx         *x;
} dp_pool;

struct dp_ctx {
    const vx_state      *s;
    const vx_block_list *bl;
    vx_block_geom        g;
    vx_ray_setup         rs;
    dp_precision         p;
    dp_options           opt;
    raster_fb           *fb;            /* NULL: counting only */
    bool                 render;
    int                  nt;            /* threads running the phases */
    int                  nalloc;        /* threads with their own buffers (>= nt) */
    int                  nchips;
    /* geometry of sampling */
    int                  n[3];
    double               sp[3];
    double               sprec[3];      /* 1/sp: exact when every spacing is a power of two */
    int                  umul;
    int                  cmaxi[3];      /* largest cell index per axis */
    bool                 trilinear;
    bool                 count_fast;    /* counting may prove exits from estimates (count_bound) */
    double               ccon[3];       /* count_bound's constant per axis */
    struct dp_ortho     *orth;          /* counting's fast set-up of orthographic views, or NULL */
    int                  rect[4];       /* counting: the pixels drawn (draw_rect) */
    unsigned             count_gen;     /* counting: the worker's run (phase_begin), 0: none */
    int                  step;          /* +1 front to back, -1 back to front */
    /* traversal */
    int                 *order, *opos;
    /* tile */
    int                  tx0, ty0, tw, th;
    size_t               np;
    dp_ray              *rays;
    dp_walk             *walk;
    uint8_t             *flags;
    int32_t             *qnext;
    uint16_t            *chipmap;
    uint32_t            *zfirst;
    int32_t             *qhead, *qtail;
    int32_t             *rlist, *rnext; /* current block's rays and their next block */
    int                  nr;
    atomic_int           chunk;
    /* classification (render only) */
    int                  vb, in_shift;  /* voxel_bits used; raw >> in_shift */
    uint16_t             vmask;
    double               maxval;
    double              *ftab;
    uint64_t            *lutq;          /* straight rgb + corrected alpha * 2^aexp, lut_bits */
    int                  aexp;          /* alpha exponent: Q holds (c a, a) * 2^aexp (alpha_scale_bits) */
    int                  aexp_wanted;   /* the exponent the sample distance asked for (aexp <= it) */
    uint8_t             *int_zero;      /* per intensity code: every reachable entry transparent */
    uint32_t             int_zero_mask; /* table size - 1 (0: one entry, 0 = never skip) */
    uint8_t             *zero_row;      /* labels of a format without an index plane */
    int                  fi_rs, fi_ls, fi_sh, fg_w, fg_sh, fx_rs, fx_ls, fx_sh;
    int                  gmode, lmode;
    int                  grad_drop;
    double               gscale, geps, gtop;
    double               nm[9];
    int64_t              SC, SF;        /* colours: 2^bits - 1 is 1.0 */
    int                  lb, nb2;       /* lighting 1.0 = 2^lb; normals 1.0 = 2^nb2 */
    int64_t              SL, SN;
    double               inv_SC2, inv_SC, dSN;
    uint32_t            *spec;
    int                  nlights;
    dp_light_fx          lt[VX_NUM_LIGHTS];
    int64_t              em[3], lma[3];
    int64_t              kad0[3];       /* fast path: lma + sum of light ambients, light_bits^2 */
    bool                 same_bits;     /* lut_bits == color_bits: Q = rdiv(c*a, 2^F-1) by shifts */
    dp_row_fn            classify_row;  /* the row loop for gmode, lmode, same_bits */
    int                  classify_spec; /* its index (dp_classify_spec_name) */
    /* fragments */
    rfb_ops              ops, ops_acc, ops_final;
    raster_fb           *acc;           /* accumulation path */
    int                  mode, zmode, zle;
    uint32_t             WS;            /* 1 << weight_bits */
    dp_segment_fn        segment;       /* the sample loop for trilinear, mode, zmode, umul */
    int                  segment_spec;  /* its index (dp_segment_spec_name) */
    /* buffers */
    dp_qbuf              cur;
    dp_qbuf              lru[DP_LRU_MAX];
    int                  nlru;
    uint64_t             tick;
    dp_decoded          *dec;
    int                  ndec;
    int32_t             *decslot;
    size_t               block_raw_max;
    dp_thread            thr[DP_MAX_THREADS];
    dp_pool              pool;
    int                  phase_b;       /* block of the running phase */
    dp_qbuf             *phase_q;
    /* results */
    uint64_t             rays_hit, classified, fallback;
    bool                 oom;
};

/* Window z code of the sample at p (step 7): the operations of vx_ray_sample. */
static inline uint32_t dp_window_z(const dp_ctx *x, double p0, double p1, double p2)
{
    const double *m = x->rs.mvp;
    double c2 = m[2] * p0 + m[6] * p1 + m[10] * p2 + m[14] * 1.0;
    double c3 = m[3] * p0 + m[7] * p1 + m[11] * p2 + m[15] * 1.0;
    double zn = c2 / c3;
    double zw = (x->rs.dr[1] - x->rs.dr[0]) * 0.5 * zn + (x->rs.dr[0] + x->rs.dr[1]) * 0.5;
    double v = zw * (double)x->fb->zmax + 0.5;
    if (!(v > 0))
        return 0;
    if (v >= (double)x->fb->zmax)
        return x->fb->zmax;
    return (uint32_t)v;
}

/* Block number of block coordinates bc (used per ray: inline). */
static inline int dp_block_of(const dp_ctx *x, const int bc[3])
{
    return bc[0] + x->g.nbx * (bc[1] + x->g.nby * bc[2]);
}

/* ---- chips/volchip_ctx.c: shared by the image and the counting ---- */
extern const dp_options dp_default_options;
bool   dp_options_valid(const dp_options *o, char *err, size_t errlen);
bool   dp_work_reset(dp_work *w, int nblocks, int nchips);
/* Everything both modes need (geometry, rays, per-thread counters); x zeroed. */
VXenum dp_ctx_init(dp_ctx *x, const vx_state *s, const vx_block_list *bl, const dp_options *o,
                   char *err, size_t errlen);
void   dp_ctx_free(dp_ctx *x);
/* A zeroed context at its type's alignment (the threads' parts are cache-line
** aligned, which calloc does not promise); release with free after dp_ctx_free. */
dp_ctx *dp_ctx_alloc(void);
/* The pixels a draw visits: the viewport clipped to the drawable. */
void   dp_draw_rect(const vx_state *s, int r[4]);
/* The per-thread counts into w; false (err set) when one does not fit. */
bool   dp_collect_work(dp_ctx *x, dp_work *w, char *err, size_t errlen);

/* ---- chips/volchip_pool.c: the second host thread ---- */
/* Start it (x->nt drops to 1 if it cannot), hand it fn (0: none), run fn here
** and wait; dp_run_phase does both; dp_pool_stop joins it. */
void     dp_pool_start(dp_ctx *x);
unsigned dp_phase_begin(dp_ctx *x, void (*fn)(dp_ctx *x, int tid));
void     dp_phase_join(dp_ctx *x, void (*fn)(dp_ctx *x, int tid), unsigned g);
void     dp_run_phase(dp_ctx *x, void (*fn)(dp_ctx *x, int tid));
void     dp_pool_stop(dp_ctx *x);

/* ---- the image path's modules ---- */
/* chips/volchip_tables.c: the state as fixed-point tables (sets gmode, lmode). */
bool   dp_build_tables(dp_ctx *x, char *err, size_t errlen);
/* chips/volchip_order.c: x->order and x->opos, the blocks in visiting order. */
bool   dp_compute_order(dp_ctx *x);
/* chips/volchip_decode.c: decode every compressed block once (errors name it),
** keep b's 3x3x3 neighbourhood resident, gather the box [r0, r1) (dims rd). */
VXenum dp_prepare_decode(dp_ctx *x, char *err, size_t errlen);
bool   dp_decode_neighbours(dp_ctx *x, int b);
void   dp_gather(dp_ctx *x, dp_thread *t, const int r0[3], const int r1[3], const int rd[3]);
/* chips/volchip_classify.c: Q of block b into q (both threads if parallel). */
void   dp_classify_block(dp_ctx *x, int b, dp_qbuf *q, bool parallel);
/* chips/volchip_row.c, chips/volchip_sample.c: pick the specialised loop for the
** draw's modes (false: none matches, a bug); their lists give the names. */
bool   dp_row_select(dp_ctx *x);
bool   dp_segment_select(dp_ctx *x);
/* chips/volchip_walk.c: a ray's walk on the image path, segment by segment. */
void   dp_walk_start(const dp_ctx *x, const dp_ray *r, dp_walk *w);
long   dp_walk_exit(const dp_ctx *x, const dp_walk *w);
bool   dp_walk_advance(const dp_ctx *x, const dp_ray *r, dp_walk *w, long kexit);
/* chips/volchip_tile.c: the tile arrays, the tile's chip map, one tile drawn. */
bool   dp_tile_arrays(dp_ctx *x, int maxw, int maxh);
void   dp_tile_chipmap(dp_ctx *x);
void   dp_render_tile(dp_ctx *x, int32_t *defer);

/* ---- chips/volchip_count.c ---- */
/* Free the orthographic counting set-up (NULL is fine). */
void   dp_ortho_free(struct dp_ortho *o);

#endif
