/*
** chips/volchip_ctx.h -- the draw context that the volume chip model's two
** halves share: chips/volchip_datapath.c computes the bit-true image,
** chips/volchip_count.c the work counts alone (timing-only mode). Private:
** included by those two files only; the public interface is
** chips/volchip_datapath.h.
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

#define DP_MAX_THREADS   2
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

typedef struct dp_thread {
    int       tid;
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
} dp_thread;

typedef struct dp_decoded {
    int      b;
    uint8_t *buf;
    uint64_t use;
} dp_decoded;

typedef struct dp_ctx dp_ctx;

/* One worker thread: phases are published by bumping gen; each side spins briefly
** (phases are short and frequent) and then sleeps on a condition variable, so a
** waiting thread never takes the CPU from a working one on a loaded machine. */
typedef struct dp_pool {
    pthread_t       th;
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
    int                  nt;            /* threads */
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
    uint64_t            *lutq;          /* straight rgb + corrected alpha, lut_bits */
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
    /* fragments */
    rfb_ops              ops, ops_acc, ops_final;
    raster_fb           *acc;           /* accumulation path */
    int                  mode, zmode, zle;
    uint32_t             WS;            /* 1 << weight_bits */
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

/* ---- shared by the two halves (chips/volchip_datapath.c) ---- */
extern const dp_options dp_default_options;
void   dp_set_err(char *err, size_t errlen, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
bool   dp_options_valid(const dp_options *o, char *err, size_t errlen);
bool   dp_work_reset(dp_work *w, int nblocks, int nchips);
/* Block number of block coordinates bc (used per ray: inline). */
static inline int dp_block_of(const dp_ctx *x, const int bc[3])
{
    return bc[0] + x->g.nbx * (bc[1] + x->g.nby * bc[2]);
}
/* Everything both modes need (geometry, rays, per-thread counters); x zeroed. */
VXenum dp_ctx_init(dp_ctx *x, const vx_state *s, const vx_block_list *bl, const dp_options *o,
                   char *err, size_t errlen);
void   dp_ctx_free(dp_ctx *x);
/* The pixels a draw visits: the viewport clipped to the drawable. */
void   dp_draw_rect(const vx_state *s, int r[4]);
/* The second host thread: start it, hand it fn (0: none), run fn here and wait. */
void     dp_pool_start(dp_ctx *x);
unsigned dp_phase_begin(dp_ctx *x, void (*fn)(dp_ctx *x, int tid));
void     dp_phase_join(dp_ctx *x, void (*fn)(dp_ctx *x, int tid), unsigned g);
/* The per-thread counts into w; false (err set) when one does not fit. */
bool   dp_collect_work(dp_ctx *x, dp_work *w, char *err, size_t errlen);

/* ---- chips/volchip_count.c ---- */
/* Free the orthographic counting set-up (NULL is fine). */
void   dp_ortho_free(struct dp_ortho *o);

#endif
