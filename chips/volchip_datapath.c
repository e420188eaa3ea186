/*
** chips/volchip_datapath.c -- the volume chip's datapath, bit-true in fixed point
** (docs/datapath.md is the specification of every width and rounding).
**
** Structure of a draw:
**   1. validate everything that could fail (so a failing draw changes nothing);
**   2. compile the state into fixed-point tables (LUT at lut_bits with corrected
**      alpha, lighting constants, specular table, fragment operations);
**   3. per image tile: set up every pixel's ray (api/vx_rays.c, the shared
**      definition), queue each ray at the block holding its first sample;
**   4. visit the blocks in a view-consistent order; for a block whose queue holds
**      a live ray, compute Q of the block + halo into a block-local buffer, then run
**      every queued ray's samples inside the block (its "segment") and move the ray
**      to the queue of the block of its next sample;
**   5. a ray whose next block was already visited (possible only in degenerate
**      views) is finished afterwards, ray by ray, with a small LRU of classified
**      blocks: per-pixel fragment order is always the sample order.
** The segments are a pure function of the ray, so dp_count_work (ray by ray, no
** colours: chips/volchip_count.c) produces the same per-block counts. The draw
** context both share is chips/volchip_ctx.h.
**
** Threads: at most 2. Classification splits a block's slices, the ray phase
** splits the block's queue; a pixel is only ever touched by its own ray, and Q is
** a pure function of the voxel, so the image does not depend on scheduling.
*/
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include "chips/volchip_ctx.h"
#include "api/vx_blocks.h"
#include "api/vx_math.h"
#include "api/vx_rays.h"

static const uint64_t DP_LANES = 0x0000FFFF0000FFFFull;

/* ======================= precision section ======================= */

static const cfg_param dp_prec_table[] = {
    { "voxel_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, voxel_bits), 16, 1, 16, NULL,
      "intensity bits used, the top bits of the data (more than the format has = all of them); "
      "assumption: the chip reads all 16 (paper s3: 8/12/16-bit data)" },
    { "gradient_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, gradient_bits), 18, 4, 18, NULL,
      "signed bits of each central-difference gradient component; 18 holds 16-bit differences "
      "exactly (assumption: exact, so LUT addresses match the float64 reference)" },
    { "normal_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, normal_bits), 18, 4, 20, NULL,
      "signed bits of each eye-space normal, light and half vector component (1.0 = 2^(n-2)); "
      "assumption: 2^-16 steps keep a shininess-128 highlight within 1 LSB of 8 bits" },
    { "lut_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, lut_bits), 16, 4, 16, NULL,
      "classification LUT entry bits per channel (colour and opacity-corrected alpha); assumption: "
      "16 keeps the error of 1% opacities over 100 samples < 0.1 LSB; 12 (VolumePro 500, "
      "hardware-facts.md) is a precision experiment" },
    { "light_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, light_bits), 16, 4, 20, NULL,
      "fraction bits of the lighting coefficients (N.L, specular, light colours, intensities; "
      "1.0 = 2^n, saturating at +-256); assumption: as lut_bits" },
    { "weight_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, weight_bits), 12, 1, 15, NULL,
      "trilinear weight fraction bits (1.0 = 2^w); assumption: 1/8192-voxel position error, "
      "< 0.05 LSB of 8 bits on a unit step" },
    { "color_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, color_bits), 16, 4, 16, NULL,
      "sample, accumulator and frame-buffer colour bits per channel (the precision blending works "
      "in); assumption: 16 meets 2 LSB / 48 dB against float64; the stock VISUALIZE-48XP has 8-bit "
      "colour planes (24-bit colour), so 8 is a precision experiment" },
    { "z_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, z_bits), 24, 8, 32, NULL,
      "depth buffer bits; the VISUALIZE-48XP's unified frame buffer keeps 24-bit z "
      "(assumption: the usual workstation z depth of 1997)" },
    { "subpixel_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, subpixel_bits), 16, 1, 16, NULL,
      "fraction bits of window x,y after the concentrator's float-to-fixed conversion; assumption: "
      "16 keeps triangle coverage identical to float64 except within 2^-17 px of an edge" },
};

const cfg_section dp_precision_section = {
    "precision", "bit widths of the volume chip datapath and the rasterizers' frame buffer (bit-true model)",
    dp_prec_table, sizeof dp_prec_table / sizeof dp_prec_table[0], sizeof(dp_precision)
};

void dp_set_err(char *err, size_t errlen, const char *fmt, ...)
{
    if (!err || errlen == 0)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

void dp_precision_default(dp_precision *p)
{
    for (size_t i = 0; i < dp_precision_section.nparams; i++) {
        const cfg_param *q = &dp_prec_table[i];
        *(uint64_t *)((char *)p + q->offset) = (uint64_t)q->def;
    }
}

bool dp_precision_check(const dp_precision *p, char *err, size_t errlen)
{
    if (!p) {
        dp_set_err(err, errlen, "precision: NULL");
        return false;
    }
    for (size_t i = 0; i < dp_precision_section.nparams; i++) {
        const cfg_param *q = &dp_prec_table[i];
        uint64_t v = *(const uint64_t *)((const char *)p + q->offset);
        if ((double)v < q->min || (double)v > q->max) {
            dp_set_err(err, errlen, "precision.%s = %llu bits outside %g..%g", q->key,
                    (unsigned long long)v, q->min, q->max);
            return false;
        }
    }
    return true;
}

raster_fb *dp_fb_create(const dp_precision *p, int w, int h, char *err, size_t errlen)
{
    if (!dp_precision_check(p, err, errlen))
        return NULL;
    return rfb_create(w, h, (int)p->color_bits, (int)p->z_bits, (int)p->subpixel_bits, err, errlen);
}

/* ======================= fixed-point helpers ======================= */

uint32_t dp_lerp(uint32_t a, uint32_t b, uint32_t w, int weight_bits)
{
    uint32_t one = 1u << weight_bits;
    return (a * (one - w) + b * w + (one >> 1)) >> weight_bits;
}

/* The hot loops call this static copy: the exported one may be interposed (-fPIC),
** so the compiler would never inline it. */
static inline uint64_t rdiv_pow2m1(uint64_t x, int F)
{
    /* floor(y / (2^F-1)) = (y + (y >> F) + 1) >> F for y <= M(M+1)-1, with y = x + (M-1)/2 */
    uint64_t y = x + ((1ull << (F - 1)) - 1);
    return (y + (y >> F) + 1) >> F;
}

uint64_t dp_rdiv_pow2m1(uint64_t x, int F)
{
    return rdiv_pow2m1(x, F);
}

/* floor(x / m + 1/2) for any int64 x (|x| < 2^61) and m > 0: a float64 estimate,
** then exact integer correction (so the result is the true rounded quotient). */
static inline int64_t rdiv_s(int64_t x, int64_t m, double inv_m)
{
    double t = (double)x * inv_m + 0.5;
    int64_t q = (int64_t)t;
    if ((double)q > t)
        q--;
    int64_t r = 2 * (x - q * m) + m;     /* in [0, 2m) for the right q */
    if (r < 0)
        q--;
    else if (r >= 2 * m)
        q++;
    return q;
}

/* floor(x / 2^sh + 1/2) for any |x| < 2^61: shifts of a value made non-negative by a
** multiple of 2^sh, so no implementation-defined shift of a negative number. */
static inline int64_t rshift_round(int64_t x, int sh)
{
    const int64_t off = (int64_t)1 << 61;
    return ((x + ((int64_t)1 << (sh - 1)) + off) >> sh) - (off >> sh);
}

/* x * 2^-sh, rounded (sh > 0) or exact (sh <= 0): a change of fixed-point scale. */
static inline int64_t rescale(int64_t x, int sh)
{
    return sh > 0 ? rshift_round(x, sh) : x * ((int64_t)1 << -sh);
}

/* floor(v + 1/2) of a double with |v| < 2^40 */
static inline int64_t round_d(double v)
{
    const double off = 1099511627776.0;        /* 2^40 */
    return (int64_t)(v + 0.5 + off) - (int64_t)off;
}

static int64_t sat_i64(int64_t v, int64_t lim)
{
    return v > lim ? lim : v < -lim ? -lim : v;
}

/* ======================= the two-thread pool ======================= */

/* Spins before sleeping: the serial work between two phases (decode, queueing) outlasts
** a few thousand, and a futex wake-up costs far more than spinning through it. */
#define DP_SPINS 200000

/* Wait until *v != old (worker) or *v == want (main); false if told to quit. */
static bool pool_wait_change(dp_pool *p, atomic_uint *v, unsigned old)
{
    for (int i = 0; i < DP_SPINS; i++) {
        if (atomic_load_explicit(&p->quit, memory_order_acquire))
            return false;
        if (atomic_load_explicit(v, memory_order_acquire) != old)
            return true;
    }
    pthread_mutex_lock(&p->mu);
    while (atomic_load_explicit(v, memory_order_acquire) == old &&
           !atomic_load_explicit(&p->quit, memory_order_acquire))
        pthread_cond_wait(&p->go, &p->mu);
    pthread_mutex_unlock(&p->mu);
    return !atomic_load_explicit(&p->quit, memory_order_acquire);
}

static void pool_wait_done(dp_pool *p, unsigned want)
{
    for (int i = 0; i < DP_SPINS; i++)
        if (atomic_load_explicit(&p->done, memory_order_acquire) == want)
            return;
    pthread_mutex_lock(&p->mu);
    while (atomic_load_explicit(&p->done, memory_order_acquire) != want)
        pthread_cond_wait(&p->fin, &p->mu);
    pthread_mutex_unlock(&p->mu);
}

static void *pool_main(void *arg)
{
    dp_pool *p = arg;
    unsigned seen = 0;
    while (pool_wait_change(p, &p->gen, seen)) {
        seen = atomic_load_explicit(&p->gen, memory_order_acquire);
        p->fn(p->x, 1);
        pthread_mutex_lock(&p->mu);
        atomic_store_explicit(&p->done, seen, memory_order_release);
        pthread_cond_signal(&p->fin);
        pthread_mutex_unlock(&p->mu);
    }
    return NULL;
}

/* Run fn on every thread (tid 0 here) and wait for all. */
/* Hand fn to the worker (thread 1) and return at once; 0 when there is none. */
unsigned dp_phase_begin(dp_ctx *x, void (*fn)(dp_ctx *x, int tid))
{
    if (x->nt < 2 || !x->pool.started)
        return 0;
    dp_pool *p = &x->pool;
    p->fn = fn;
    p->x = x;
    unsigned g = atomic_load_explicit(&p->gen, memory_order_relaxed) + 1;
    pthread_mutex_lock(&p->mu);
    atomic_store_explicit(&p->gen, g, memory_order_release);
    pthread_cond_signal(&p->go);
    pthread_mutex_unlock(&p->mu);
    return g;
}

/* Run fn as thread 0, then wait for the worker's run g (dp_phase_begin's). */
void dp_phase_join(dp_ctx *x, void (*fn)(dp_ctx *x, int tid), unsigned g)
{
    fn(x, 0);
    if (g)
        pool_wait_done(&x->pool, g);
}

static void run_phase(dp_ctx *x, void (*fn)(dp_ctx *x, int tid))
{
    dp_phase_join(x, fn, dp_phase_begin(x, fn));
}

void dp_pool_start(dp_ctx *x)
{
    dp_pool *p = &x->pool;
    atomic_init(&p->gen, 0);
    atomic_init(&p->done, 0);
    atomic_init(&p->quit, false);
    p->started = false;
    if (x->nt < 2)
        return;
    if (pthread_mutex_init(&p->mu, NULL) != 0) {
        x->nt = 1;
        return;
    }
    if (pthread_cond_init(&p->go, NULL) != 0) {
        pthread_mutex_destroy(&p->mu);
        x->nt = 1;
        return;
    }
    if (pthread_cond_init(&p->fin, NULL) != 0) {
        pthread_cond_destroy(&p->go);
        pthread_mutex_destroy(&p->mu);
        x->nt = 1;
        return;
    }
    if (pthread_create(&p->th, NULL, pool_main, p) == 0) {
        p->started = true;
    } else {
        pthread_cond_destroy(&p->fin);
        pthread_cond_destroy(&p->go);
        pthread_mutex_destroy(&p->mu);
        x->nt = 1;                  /* no second thread: same image, slower */
    }
}

static void pool_stop(dp_ctx *x)
{
    dp_pool *p = &x->pool;
    if (!p->started)
        return;
    pthread_mutex_lock(&p->mu);
    atomic_store_explicit(&p->quit, true, memory_order_release);
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    pthread_join(p->th, NULL);
    pthread_cond_destroy(&p->fin);
    pthread_cond_destroy(&p->go);
    pthread_mutex_destroy(&p->mu);
    p->started = false;
}

/* ======================= validation ======================= */

static bool state_valid(const vx_state *s, char *err, size_t errlen)
{
    if (!vx_volume_state_check(s, "volchip", err, errlen))
        return false;
    if (s->width < 1 || s->height < 1 || s->width > RFB_MAX_DIM || s->height > RFB_MAX_DIM) {
        dp_set_err(err, errlen, "volchip: drawable %dx%d outside 1..%d", s->width, s->height,
                RFB_MAX_DIM);
        return false;
    }
    return true;
}

static bool blocks_valid(const vx_state *s, const vx_block_geom *g, const vx_block_list *bl,
                         char *err, size_t errlen)
{
    return vx_block_list_check(g, s->format, bl, "volchip", err, errlen);
}

bool dp_options_valid(const dp_options *o, char *err, size_t errlen)
{
    if (o->path != DP_PATH_RASTERIZER && o->path != DP_PATH_ACCUMULATION) {
        dp_set_err(err, errlen, "volchip: unknown fragment path %d", (int)o->path);
        return false;
    }
    if (o->threads < 0 || o->threads > DP_MAX_THREADS) {
        dp_set_err(err, errlen, "volchip: threads %d outside 0..%d", o->threads, DP_MAX_THREADS);
        return false;
    }
    if (o->interleave && (o->interleave->nchips < 1 || o->interleave->nchips > 65535)) {
        dp_set_err(err, errlen, "volchip: interleave of %d chips outside 1..65535",
                o->interleave->nchips);
        return false;
    }
    return true;
}

/* ======================= work counts ======================= */

void dp_work_free(dp_work *w)
{
    if (!w)
        return;
    free(w->blocks);
    free(w->frag_storage);
    memset(w, 0, sizeof *w);
}

bool dp_work_reset(dp_work *w, int nblocks, int nchips)
{
    if (w->nblocks != nblocks || w->nchips != nchips || !w->blocks) {
        dp_work_free(w);
        w->blocks = calloc((size_t)(nblocks > 0 ? nblocks : 1), sizeof *w->blocks);
        w->frag_storage = calloc((size_t)(nblocks > 0 ? nblocks : 1) * (size_t)nchips,
                                 sizeof *w->frag_storage);
        if (!w->blocks || !w->frag_storage) {
            dp_work_free(w);
            return false;
        }
        w->nblocks = nblocks;
        w->nchips = nchips;
    }
    memset(w->frag_storage, 0, (size_t)(nblocks > 0 ? nblocks : 1) * (size_t)nchips *
           sizeof *w->frag_storage);
    for (int b = 0; b < nblocks; b++) {
        w->blocks[b].block = b;
        w->blocks[b].voxels = 0;
        w->blocks[b].samples = 0;
        w->blocks[b].frags_per_chip = w->frag_storage + (size_t)b * (size_t)nchips;
    }
    w->voxels = w->samples = w->fragments = w->rays = 0;
    w->classified_blocks = w->fallback_rays = w->terminated_rays = 0;
    w->ortho_rays = w->ortho_refetched = 0;
    return true;
}

/* ======================= ray walking ======================= */

/* Cell (trilinear) or voxel (nearest) index of sample k along axis c, exactly as
** the interpolation stage computes it (docs/pipeline.md step 6). */
static inline int cell_index(const dp_ctx *x, const dp_ray *r, int c, long k)
{
    double t = (double)k * x->rs.d;
    double u = (r->a[c] + t * r->dir[c]) / x->sp[c];
    int i;
    if (x->trilinear)
        i = u >= 0 ? (int)u : 0;
    else
        i = u + 0.5 >= 0 ? (int)(u + 0.5) : 0;
    return i > x->cmaxi[c] ? x->cmaxi[c] : i;
}

/* Sample k of the ray leaves the block along axis c (given the motion sign m). */
static inline bool axis_out(const dp_ctx *x, const dp_ray *r, int c, long k, int m, int blo, int bhi)
{
    int i = cell_index(x, r, c, k);
    return m > 0 ? i > bhi : i < blo;
}

/* First k after kcur (walk direction step) up to kend where the ray leaves the
** block [blo, bhi] along axis c; kend + step if it never does. The predicate is
** monotone along the walk (coordinates are monotone in k), so an estimate from
** the plane equation plus exact checks gives the true answer. */
static long axis_exit(const dp_ctx *x, const dp_ray *r, int c, long kcur, long kend, int blo, int bhi)
{
    int step = x->step;
    long never = kend + step;
    if (r->dir[c] == 0.0 || kcur == kend)
        return never;
    int m = (r->dir[c] > 0 ? 1 : -1) * step;
    if (m > 0 && bhi >= x->cmaxi[c])
        return never;
    if (m < 0 && blo <= 0)
        return never;
    long N = step > 0 ? kend - kcur : kcur - kend;      /* candidates s = 1..N */
    /* boundary in u, then in k */
    double ub;
    if (x->trilinear)
        ub = m > 0 ? bhi + 1.0 : (double)blo;
    else
        ub = m > 0 ? bhi + 0.5 : blo - 0.5;
    double kst = (ub * x->sp[c] - r->a[c]) / (x->rs.d * r->dir[c]);
    double sd = step > 0 ? kst - (double)kcur : (double)kcur - kst;
    long se;
    if (!(sd >= 1.0))
        se = 1;
    else if (sd >= (double)N)
        se = N;
    else
        se = (long)sd;
    /* answer: smallest s in [1, N] with out(kcur + step*s), N+1 if none */
    long lo = 1, hi = N + 1;       /* answer in [lo, hi] */
    if (axis_out(x, r, c, kcur + step * se, m, blo, bhi)) {
        hi = se;
        if (se == 1 || !axis_out(x, r, c, kcur + step * (se - 1), m, blo, bhi))
            return kcur + step * se;
        hi = se - 1;
    } else {
        lo = se + 1;
        if (se + 1 <= N && axis_out(x, r, c, kcur + step * (se + 1), m, blo, bhi))
            return kcur + step * (se + 1);
        lo = se + 2;
    }
    while (lo < hi) {
        long mid = lo + (hi - lo) / 2;
        if (axis_out(x, r, c, kcur + step * mid, m, blo, bhi))
            hi = mid;
        else
            lo = mid + 1;
    }
    if (lo > N)
        return never;
    return kcur + step * lo;
}

static inline long walk_end(const dp_ctx *x, const dp_ray *r)
{
    return x->step > 0 ? r->k1 : r->k0;
}

static void block_range(const dp_ctx *x, int c, int bcoord, int *blo, int *bhi)
{
    int B = x->g.B;
    *blo = bcoord * B;
    int h = bcoord * B + B - 1;
    *bhi = h > x->cmaxi[c] ? x->cmaxi[c] : h;
}

/* Enter the block holding sample w->kcur: its coordinates and every axis's exit. */
static void walk_enter(const dp_ctx *x, const dp_ray *r, dp_walk *w, const bool recompute[3])
{
    long kend = walk_end(x, r);
    for (int c = 0; c < 3; c++) {
        if (!recompute[c])
            continue;
        w->bc[c] = cell_index(x, r, c, w->kcur) / x->g.B;
        int blo, bhi;
        block_range(x, c, w->bc[c], &blo, &bhi);
        w->xk[c] = axis_exit(x, r, c, w->kcur, kend, blo, bhi);
    }
}

static void walk_start(const dp_ctx *x, const dp_ray *r, dp_walk *w)
{
    static const bool all[3] = { true, true, true };
    w->kcur = x->step > 0 ? r->k0 : r->k1;
    walk_enter(x, r, w, all);
}

/* The current segment's end (exclusive, walk order). */
static inline long walk_exit(const dp_ctx *x, const dp_walk *w)
{
    long e = w->xk[0];
    for (int c = 1; c < 3; c++)
        if (x->step > 0 ? w->xk[c] < e : w->xk[c] > e)
            e = w->xk[c];
    return e;
}

/* Move past the segment ending at kexit; false when the ray is finished. */
static bool walk_advance(const dp_ctx *x, const dp_ray *r, dp_walk *w, long kexit)
{
    long kend = walk_end(x, r);
    if (x->step > 0 ? kexit > kend : kexit < kend)
        return false;
    bool re[3];
    for (int c = 0; c < 3; c++)
        re[c] = w->xk[c] == kexit;
    w->kcur = kexit;
    walk_enter(x, r, w, re);
    return true;
}

/* ======================= traversal order ======================= */

typedef struct dp_key {
    double d;
    int    j;
} dp_key;

static int key_cmp(const void *a, const void *b)
{
    const dp_key *p = a, *q = b;
    if (p->d != q->d)
        return p->d < q->d ? -1 : 1;
    return p->j - q->j;
}

/* Blocks in three nested loops, each axis from the eye outward (perspective: by
** distance of the block's cells to the eye; orthographic: in the sign of the view
** direction), slowest axis the most view-parallel: a ray then meets its blocks in
** this order (docs/datapath.md, "Traversal"). Back to front reverses it. */
static bool compute_order(dp_ctx *x)
{
    const vx_block_geom *g = &x->g;
    int nb[3] = { g->nbx, g->nby, g->nbz };
    double cop[4], in[4] = { 0, 0, 1, 0 };
    vx_mat_apply(x->rs.inv_mvp, in, cop);
    double big = fmax(fabs(cop[0]), fmax(fabs(cop[1]), fabs(cop[2])));
    bool persp = fabs(cop[3]) > 1e-12 * big && isfinite(cop[3]);
    /* view direction: the centre pixel's ray */
    vx_ray cr;
    vx_ray_for_pixel(&x->rs, x->s->viewport[0] + x->s->viewport[2] / 2,
                     x->s->viewport[1] + x->s->viewport[3] / 2, &cr);
    double D[3] = { cr.dir[0], cr.dir[1], cr.dir[2] };
    double E[3] = { 0, 0, 0 };
    if (persp) {
        for (int c = 0; c < 3; c++)
            E[c] = cop[c] / cop[3] / x->sp[c];          /* in voxel units */
        for (int c = 0; c < 3; c++)
            D[c] = (x->n[c] - 1) * 0.5 - E[c];
    }
    int *seq[3] = { NULL, NULL, NULL };
    dp_key *keys = NULL;
    int maxnb = nb[0] > nb[1] ? (nb[0] > nb[2] ? nb[0] : nb[2]) : (nb[1] > nb[2] ? nb[1] : nb[2]);
    keys = malloc((size_t)maxnb * sizeof *keys);
    bool ok = keys != NULL;
    for (int c = 0; c < 3 && ok; c++) {
        seq[c] = malloc((size_t)nb[c] * sizeof(int));
        if (!seq[c]) {
            ok = false;
            break;
        }
        for (int j = 0; j < nb[c]; j++) {
            keys[j].j = j;
            if (persp) {
                double lo = (double)j * g->B, hi = lo + g->B;
                keys[j].d = E[c] < lo ? lo - E[c] : E[c] > hi ? E[c] - hi : 0.0;
            } else {
                keys[j].d = D[c] >= 0 ? j : -j;
            }
        }
        qsort(keys, (size_t)nb[c], sizeof *keys, key_cmp);
        for (int j = 0; j < nb[c]; j++)
            seq[c][j] = keys[j].j;
    }
    if (ok) {
        int slow = 0, fast = 0;
        for (int c = 1; c < 3; c++) {
            if (fabs(D[c]) > fabs(D[slow])) slow = c;
            if (fabs(D[c]) < fabs(D[fast])) fast = c;
        }
        if (fast == slow)
            fast = (slow + 1) % 3;
        int mid = 3 - slow - fast;
        int o = 0;
        int bc[3];
        for (int a = 0; a < nb[slow]; a++) {
            bc[slow] = seq[slow][a];
            for (int m = 0; m < nb[mid]; m++) {
                bc[mid] = seq[mid][m];
                for (int f = 0; f < nb[fast]; f++) {
                    bc[fast] = seq[fast][f];
                    x->order[o++] = dp_block_of(x, bc);
                }
            }
        }
        if ((x->step < 0) != x->opt.reverse_order)
            for (int i = 0; i < g->count / 2; i++) {
                int t = x->order[i];
                x->order[i] = x->order[g->count - 1 - i];
                x->order[g->count - 1 - i] = t;
            }
        for (int i = 0; i < g->count; i++)
            x->opos[x->order[i]] = i;
    }
    for (int c = 0; c < 3; c++)
        free(seq[c]);
    free(keys);
    return ok;
}

/* ======================= classification tables ======================= */

static uint64_t pack4(uint64_t r, uint64_t g, uint64_t b, uint64_t a)
{
    return r | (g << 16) | (b << 32) | (a << 48);
}

/* A lighting constant: floor(v * one + 1/2), saturated at +-sat. */
static int64_t quant_frac(double v, int64_t one, double sat)
{
    double x = v * (double)one;
    double lim = sat * (double)one;
    if (!(x <= lim)) x = lim;               /* also NaN */
    if (x < -lim) x = -lim;
    return round_d(x);
}

/* A unit vector's components at normal_bits: floor(v * 2^nb2 + 1/2). */
static inline void quant_vec(const double v[3], double SN, int64_t out[3])
{
    for (int c = 0; c < 3; c++)
        out[c] = round_d(v[c] * SN);
}

static bool build_tables(dp_ctx *x, char *err, size_t errlen)
{
    const vx_state *s = x->s;
    const dp_precision *p = &x->p;
    /* voxels */
    x->vb = (int)p->voxel_bits < s->bits ? (int)p->voxel_bits : s->bits;
    x->in_shift = s->bits - x->vb;
    x->vmask = s->bits == 12 ? 0x0fff : 0xffff;
    x->maxval = ldexp(1.0, x->vb) - 1.0;
    size_t nv = (size_t)1 << x->vb;
    x->ftab = malloc(nv * sizeof *x->ftab);
    if (!x->ftab)
        goto oom;
    for (size_t v = 0; v < nv; v++)
        x->ftab[v] = (double)v / x->maxval;        /* f = raw / (2^bits - 1), as the reference */
    /* fields: intensity and index are left-aligned shifts, the gradient quantizer is
    ** the spec's float64 formula (so LUT addresses equal the reference's) */
    const vx_field *fi = &s->field[VX_FIELD_INTENSITY], *fg = &s->field[VX_FIELD_GRADIENT];
    const vx_field *fx = &s->field[VX_FIELD_INDEX];
    if (fi->width > 0) {
        x->fi_rs = fi->width <= x->vb ? x->vb - fi->width : 0;
        x->fi_ls = fi->width > x->vb ? fi->width - x->vb : 0;
    } else {
        x->fi_rs = 31;
        x->fi_ls = 0;
    }
    x->fi_sh = fi->shift;
    x->fg_w = fg->width;
    x->fg_sh = fg->shift;
    x->gtop = fg->width > 0 ? ldexp(1.0, fg->width) - 1.0 : 0.0;
    if (fx->width > 0 && s->has_index) {
        x->fx_rs = fx->width <= 8 ? 8 - fx->width : 0;
        x->fx_ls = fx->width > 8 ? fx->width - 8 : 0;
    } else {
        x->fx_rs = 31;
        x->fx_ls = 0;
    }
    x->fx_sh = fx->width > 0 ? fx->shift : 0;
    x->gscale = s->gradient_scale;
    x->geps = s->gradient_epsilon;
    bool need_grad = fg->width > 0 || s->lighting;
    x->grad_drop = (x->vb + 2) > (int)p->gradient_bits ? x->vb + 2 - (int)p->gradient_bits : 0;
    x->gmode = !need_grad ? DP_G_NONE : x->grad_drop == 0 ? DP_G_EXACT : DP_G_QUANT;

    /* LUT at lut_bits: straight colour and opacity-corrected alpha (the host corrects
    ** the table when it downloads it, in float64) */
    x->SC = ((int64_t)1 << p->lut_bits) - 1;
    x->SF = ((int64_t)1 << p->color_bits) - 1;
    x->inv_SC2 = 1.0 / ((double)x->SC * (double)x->SC);
    x->same_bits = p->lut_bits == p->color_bits;
    x->inv_SC = 1.0 / (double)x->SC;
    x->lutq = malloc((size_t)s->lut_size * sizeof *x->lutq);
    if (!x->lutq)
        goto oom;
    double SCd = (double)x->SC;
    double expo = s->sample_distance / s->lut_ref_distance;
    for (int e = 0; e < s->lut_size; e++) {
        const float *L = s->lut + 4 * (size_t)e;
        /* pow(y, 1) is y exactly (a correctly rounded pow), so d == d0 needs no call */
        double a = 1.0 - (expo == 1.0 ? 1.0 - (double)L[3] : pow(1.0 - (double)L[3], expo));
        uint64_t q[4];
        for (int ch = 0; ch < 3; ch++) {
            double v = L[ch];
            v = v < 0 ? 0 : v > 1 ? 1 : v;
            q[ch] = (uint64_t)floor(v * SCd + 0.5);
        }
        a = !(a > 0) ? 0 : a > 1 ? 1 : a;
        q[3] = (uint64_t)floor(a * SCd + 0.5);
        x->lutq[e] = pack4(q[0], q[1], q[2], q[3]);
    }
    /* intensity values whose every reachable entry is transparent (fields disjoint);
    ** otherwise a one-entry table that never skips */
    x->int_zero_mask = 0;
    x->int_zero = calloc(1, 1);
    x->zero_row = calloc((size_t)x->g.B + 2, 1);
    if (!x->int_zero || !x->zero_row)
        goto oom;
    if (fi->width <= 20) {
        uint64_t mi = fi->width > 0 ? (((uint64_t)1 << fi->width) - 1) << fi->shift : 0;
        uint64_t mg = fg->width > 0 ? (((uint64_t)1 << fg->width) - 1) << fg->shift : 0;
        uint64_t mx = fx->width > 0 ? (((uint64_t)1 << fx->width) - 1) << fx->shift : 0;
        if (!(mi & mg) && !(mi & mx) && !(mg & mx)) {
            uint32_t nz = fi->width > 0 ? 1u << fi->width : 1u;
            free(x->int_zero);
            x->int_zero = malloc(nz);
            if (!x->int_zero)
                goto oom;
            x->int_zero_mask = nz - 1;
            memset(x->int_zero, 1, nz);
            for (int e = 0; e < s->lut_size; e++)
                if (x->lutq[e] >> 48)
                    x->int_zero[fi->width > 0 ? ((uint64_t)e & mi) >> fi->shift : 0] = 0;
        }
    }
    /* lighting */
    x->lmode = DP_L_NONE;
    if (s->lighting) {
        /* lighting coefficients and unit vectors have headroom (saturate at +-256, |v| <= 1),
        ** so 1.0 is a power of two and every lighting rounding is a shift */
        x->lb = (int)p->light_bits;
        x->SL = (int64_t)1 << x->lb;
        x->nb2 = (int)p->normal_bits - 2;
        x->SN = (int64_t)1 << x->nb2;
        x->dSN = (double)x->SN;
        if (!vx_mat_normal_matrix(x->nm, s->modelview))
            memset(x->nm, 0, sizeof x->nm);
        size_t ns = ((size_t)1 << DP_SPEC_BITS) + 2;
        x->spec = malloc(ns * sizeof *x->spec);
        if (!x->spec)
            goto oom;
        for (size_t i = 0; i <= ((size_t)1 << DP_SPEC_BITS); i++) {
            double v = pow(ldexp((double)i, -DP_SPEC_BITS), s->mat_shininess);
            x->spec[i] = (uint32_t)floor(v * (double)x->SL + 0.5);
        }
        x->spec[ns - 1] = x->spec[ns - 2];
        bool fast = !s->local_viewer;
        x->nlights = 0;
        for (int l = 0; l < VX_NUM_LIGHTS; l++) {
            const vx_light *lt = &s->light[l];
            if (!lt->enabled)
                continue;
            dp_light_fx *f = &x->lt[x->nlights++];
            memset(f, 0, sizeof *f);
            f->positional = lt->position[3] != 0.0;
            if (f->positional)
                fast = false;
            memcpy(f->pos, lt->position, sizeof f->pos);
            memcpy(f->att, lt->attenuation, sizeof f->att);
            for (int ch = 0; ch < 3; ch++) {
                f->amb[ch] = quant_frac(lt->ambient[ch], x->SL, DP_KSAT);
                f->dif[ch] = quant_frac(lt->diffuse[ch], x->SL, DP_KSAT);
                f->spc[ch] = quant_frac(lt->specular[ch] * s->mat_specular[ch], x->SL, DP_KSAT);
            }
            if (!f->positional) {
                double L[3] = { lt->position[0], lt->position[1], lt->position[2] };
                vx_normalize3(L);
                memcpy(f->Ld, L, sizeof L);
                double H[3] = { L[0], L[1], L[2] + 1.0 };
                vx_normalize3(H);
                quant_vec(L, x->dSN, f->L);
                quant_vec(H, x->dSN, f->H);
            }
        }
        for (int ch = 0; ch < 3; ch++) {
            x->em[ch] = quant_frac(s->mat_emission[ch], x->SC, DP_KSAT);
            x->lma[ch] = quant_frac(s->light_model_ambient[ch], x->SL, DP_KSAT);
        }
        for (int ch = 0; ch < 3; ch++) {
            x->kad0[ch] = x->lma[ch] * x->SL;
            for (int l = 0; l < x->nlights; l++)
                x->kad0[ch] += x->lt[l].amb[ch] * x->SL;
        }
        x->lmode = fast ? DP_L_FAST : DP_L_GENERAL;
    }
    return true;
oom:
    dp_set_err(err, errlen, "volchip: out of memory for the classification tables");
    return false;
}

/* ======================= lighting (per voxel) ======================= */

static inline uint32_t spec_lookup(const dp_ctx *x, int64_t nh)
{
    int64_t lim = (int64_t)1 << (DP_SPEC_BITS + DP_SPEC_FRAC);
    /* max(N.H, 0) at DP_SPEC_BITS + DP_SPEC_FRAC fraction bits: nh / 2^(2 nb2) rounded */
    int64_t t = rescale(nh, 2 * x->nb2 - (DP_SPEC_BITS + DP_SPEC_FRAC));
    t = t < 0 ? 0 : t > lim ? lim : t;
    int64_t i = t >> DP_SPEC_FRAC, f = t & ((1 << DP_SPEC_FRAC) - 1);
    return (uint32_t)(((int64_t)x->spec[i] * ((1 << DP_SPEC_FRAC) - f) + (int64_t)x->spec[i + 1] * f +
                       (1 << (DP_SPEC_FRAC - 1))) >> DP_SPEC_FRAC);
}

static inline int64_t dot3i(const int64_t a[3], const int64_t b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Step 4 for directional lights and an infinite viewer (V = (0,0,1), so L and H are
** per-draw constants), every intermediate in a register. */
/* The normal unit: N = round(2^nb2 * NM(-g) / |NM(-g)|); zero at or below the
** gradient epsilon (ambient and emission only, never a NaN). */
static inline void normal_q(const dp_ctx *x, const double g[3], double gmag, int64_t N[3])
{
    N[0] = N[1] = N[2] = 0;
    if (gmag > x->geps) {
        const double *m = x->nm;
        double n0 = -(m[0] * g[0] + m[1] * g[1] + m[2] * g[2]);
        double n1 = -(m[3] * g[0] + m[4] * g[1] + m[5] * g[2]);
        double n2 = -(m[6] * g[0] + m[7] * g[1] + m[8] * g[2]);
        double len2 = n0 * n0 + n1 * n1 + n2 * n2;
        if (len2 > 0 && isfinite(len2)) {
            double inv = x->dSN / sqrt(len2);       /* normalise and scale: one reciprocal */
            N[0] = round_d(n0 * inv);
            N[1] = round_d(n1 * inv);
            N[2] = round_d(n2 * inv);
        }
    }
}

/* The per-draw constants of light_fast, copied to the stack once per row: stores of
** Q (uint64_t) could otherwise alias the context's int64_t fields, forcing reloads. */
typedef struct dp_lfast {
    bool            two_side;
    int             nlights, shd, lb, ssh;
    int64_t         SL, SC, lim, kad0[3], emSL[3];
    int64_t         L[VX_NUM_LIGHTS][3], H[VX_NUM_LIGHTS][3];
    int64_t         dif[VX_NUM_LIGHTS][3], spc[VX_NUM_LIGHTS][3];
    const uint32_t *spec;
} dp_lfast;

static void lfast_init(const dp_ctx *x, dp_lfast *k)
{
    k->two_side = x->s->two_side;
    k->nlights = x->nlights;
    k->shd = 2 * x->nb2 - x->lb;
    k->lb = x->lb;
    k->ssh = 2 * x->nb2 - (DP_SPEC_BITS + DP_SPEC_FRAC);
    k->SL = x->SL;
    k->SC = x->SC;
    k->lim = (int64_t)(DP_KSAT * (double)x->SL);
    k->spec = x->spec;
    for (int ch = 0; ch < 3; ch++) {
        k->kad0[ch] = x->kad0[ch];
        k->emSL[ch] = x->em[ch] * x->SL;
    }
    for (int l = 0; l < x->nlights; l++)
        for (int ch = 0; ch < 3; ch++) {
            k->L[l][ch] = x->lt[l].L[ch];
            k->H[l][ch] = x->lt[l].H[ch];
            k->dif[l][ch] = x->lt[l].dif[ch];
            k->spc[l][ch] = x->lt[l].spc[ch];
        }
}

/* spec_lookup with the constants of k */
static inline uint32_t spec_lookup_k(const dp_lfast *k, int64_t nh)
{
    int64_t lim = (int64_t)1 << (DP_SPEC_BITS + DP_SPEC_FRAC);
    int64_t t = rescale(nh, k->ssh);
    t = t < 0 ? 0 : t > lim ? lim : t;
    int64_t i = t >> DP_SPEC_FRAC, f = t & ((1 << DP_SPEC_FRAC) - 1);
    return (uint32_t)(((int64_t)k->spec[i] * ((1 << DP_SPEC_FRAC) - f) + (int64_t)k->spec[i + 1] * f +
                       (1 << (DP_SPEC_FRAC - 1))) >> DP_SPEC_FRAC);
}

static inline __attribute__((always_inline))
void light_fast_k(const dp_lfast *k, const int64_t N[3], const int64_t crgb[3], int64_t out[3])
{
    int64_t N0 = N[0], N1 = N[1], N2 = N[2];
    if (k->two_side && N2 < 0) {
        N0 = -N0; N1 = -N1; N2 = -N2;
    }
    const int64_t SL = k->SL;
    const int shd = k->shd;
    int64_t k0 = k->kad0[0], k1 = k->kad0[1], k2 = k->kad0[2], s0 = 0, s1 = 0, s2 = 0;
    for (int l = 0; l < k->nlights; l++) {
        int64_t nl = N0 * k->L[l][0] + N1 * k->L[l][1] + N2 * k->L[l][2];
        if (nl <= 0)
            continue;                   /* back-facing: no diffuse, no specular */
        int64_t nh = N0 * k->H[l][0] + N1 * k->H[l][1] + N2 * k->H[l][2];
        int64_t dq = rescale(nl, shd);
        dq = dq > SL ? SL : dq;
        int64_t sq = spec_lookup_k(k, nh);
        k0 += dq * k->dif[l][0]; k1 += dq * k->dif[l][1]; k2 += dq * k->dif[l][2];
        s0 += sq * k->spc[l][0]; s1 += sq * k->spc[l][1]; s2 += sq * k->spc[l][2];
    }
    const int64_t lim = k->lim;
    const int lb = k->lb;
    int64_t kk[3] = { k0, k1, k2 }, ss[3] = { s0, s1, s2 };
    for (int ch = 0; ch < 3; ch++) {
        int64_t kad = sat_i64(rshift_round(kk[ch], lb), lim);
        int64_t ks = sat_i64(rshift_round(ss[ch], lb), lim);
        int64_t c = rshift_round(k->emSL[ch] + crgb[ch] * kad + ks * k->SC, lb);
        out[ch] = c < 0 ? 0 : c > k->SC ? k->SC : c;
    }
}

static void light_fast(const dp_ctx *x, const int64_t N[3], const int64_t crgb[3], int64_t out[3])
{
    dp_lfast k;
    lfast_init(x, &k);
    light_fast_k(&k, N, crgb, out);
}

/* Step 4 in fixed point: colour c (lut_bits) of a voxel with straight colour crgb,
** gradient g (|g| = gmag) at voxel (i,j,k). */
static void shade_voxel(const dp_ctx *x, const double g[3], double gmag, int i, int j, int k,
                        const int64_t crgb[3], int64_t out[3])
{
    int64_t N[3];
    normal_q(x, g, gmag, N);
    if (x->lmode == DP_L_FAST) {
        light_fast(x, N, crgb, out);
        return;
    }
    const vx_state *s = x->s;
    int64_t Kad[3], Ks[3];
    for (int ch = 0; ch < 3; ch++) {
        Kad[ch] = x->lma[ch] * x->SL;           /* light_bits^2 scale */
        Ks[ch] = 0;
    }
    int64_t SL = x->SL;
    {
        /* local viewer or positional lights: the vector unit delivers V, L, H and the
        ** attenuation per voxel, each correctly rounded (computed here in float64) */
        double obj[4] = { i * s->spacing[0], j * s->spacing[1], k * s->spacing[2], 1.0 }, pe[4];
        vx_mat_apply(s->modelview, obj, pe);
        double V[3] = { 0.0, 0.0, 1.0 };
        if (s->local_viewer) {
            V[0] = -pe[0]; V[1] = -pe[1]; V[2] = -pe[2];
            vx_normalize3(V);
        }
        int64_t Vq[3];
        quant_vec(V, x->dSN, Vq);
        if (s->two_side && dot3i(N, Vq) < 0) {
            N[0] = -N[0]; N[1] = -N[1]; N[2] = -N[2];
        }
        for (int l = 0; l < x->nlights; l++) {
            const dp_light_fx *f = &x->lt[l];
            double L[3], att = 1.0;
            if (!f->positional) {
                memcpy(L, f->Ld, sizeof L);
            } else {
                for (int a = 0; a < 3; a++)
                    L[a] = f->pos[a] / f->pos[3] - pe[a];
                double dist = vx_normalize3(L);
                double den = f->att[0] + f->att[1] * dist + f->att[2] * dist * dist;
                att = den > 0 ? 1.0 / den : 1.0;
            }
            double H[3] = { L[0] + V[0], L[1] + V[1], L[2] + V[2] };
            vx_normalize3(H);
            int64_t Lq[3], Hq[3];
            quant_vec(L, x->dSN, Lq);
            quant_vec(H, x->dSN, Hq);
            int64_t nl = dot3i(N, Lq);
            int64_t dq = 0, sq = 0;
            if (nl > 0) {
                dq = rescale(nl, 2 * x->nb2 - x->lb);
                if (dq > SL)
                    dq = SL;
                sq = spec_lookup(x, dot3i(N, Hq));
            }
            if (!f->positional) {
                for (int ch = 0; ch < 3; ch++) {
                    Kad[ch] += f->amb[ch] * SL + dq * f->dif[ch];
                    Ks[ch] += sq * f->spc[ch];
                }
            } else {
                int64_t aq = quant_frac(att, SL, DP_KSAT);
                for (int ch = 0; ch < 3; ch++) {
                    int64_t ta = rshift_round(f->amb[ch] * SL + dq * f->dif[ch], x->lb);
                    int64_t ts = rshift_round(sq * f->spc[ch], x->lb);
                    Kad[ch] += aq * ta;
                    Ks[ch] += aq * ts;
                }
            }
        }
    }
    int64_t lim = (int64_t)(DP_KSAT * (double)SL);
    for (int ch = 0; ch < 3; ch++) {
        int64_t kad = sat_i64(rshift_round(Kad[ch], x->lb), lim);
        int64_t ks = sat_i64(rshift_round(Ks[ch], x->lb), lim);
        int64_t c = rshift_round(x->em[ch] * SL + crgb[ch] * kad + ks * x->SC, x->lb);
        out[ch] = c < 0 ? 0 : c > x->SC ? x->SC : c;
    }
}

/* ======================= classification (per block) ======================= */

/* Raw voxel bytes of block b for the gather: application memory for uncompressed
** blocks, the decode cache for compressed ones, NULL (zeros) for skipped ones. */
static const uint8_t *block_bytes(dp_ctx *x, int b)
{
    VXenum act = x->bl->action[b];
    if (act == VX_SKIP)
        return NULL;
    if (act == VX_RENDER_UNCOMPRESSED)
        return x->bl->ptr[b];
    int slot = x->decslot[b];
    return slot >= 0 ? x->dec[slot].buf : NULL;
}

/* Make every compressed block in the 3x3x3 neighbourhood of b resident (serial). */
static bool decode_neighbours(dp_ctx *x, int b)
{
    if (!x->dec)
        return true;
    int lo[3], dim[3];
    vx_block_extent(&x->g, b, lo, dim);
    int bc[3] = { lo[0] / x->g.B, lo[1] / x->g.B, lo[2] / x->g.B }, nb[3] = { x->g.nbx, x->g.nby, x->g.nbz };
    int want[27], nw = 0;
    for (int dz = -1; dz <= 1; dz++)
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                int c[3] = { bc[0] + dx, bc[1] + dy, bc[2] + dz };
                if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= nb[0] || c[1] >= nb[1] || c[2] >= nb[2])
                    continue;
                int q = dp_block_of(x, c);
                if (x->bl->action[q] == VX_RENDER_COMPRESSED)
                    want[nw++] = q;
            }
    uint64_t pin = ++x->tick;
    for (int i = 0; i < nw; i++)
        if (x->decslot[want[i]] >= 0)
            x->dec[x->decslot[want[i]]].use = pin;
    for (int i = 0; i < nw; i++) {
        int q = want[i];
        if (x->decslot[q] >= 0)
            continue;
        int victim = 0;
        for (int e = 1; e < x->ndec; e++)
            if (x->dec[e].use < x->dec[victim].use)
                victim = e;
        if (x->dec[victim].b >= 0)
            x->decslot[x->dec[victim].b] = -1;
        x->dec[victim].b = -1;
        int qlo[3], qdim[3];
        vx_block_extent(&x->g, q, qlo, qdim);
        size_t nvox = (size_t)qdim[0] * qdim[1] * qdim[2];
        const char *why = NULL;
        size_t where = 0;
        if (!vx_codec_decompress(x->s->format, nvox, x->bl->ptr[q], (size_t)x->bl->size[q],
                                 x->dec[victim].buf, &why, &where))
            return false;           /* validated before the draw: cannot happen */
        x->dec[victim].b = q;
        x->dec[victim].use = pin;
        x->decslot[q] = victim;
    }
    return true;
}

/* dr[i] = sr[i] >> sh for n 8-bit voxels: sixteen at a time where SSE2 exists. */
static void widen_u8(uint16_t *dr, const uint8_t *sr, int n, int sh)
{
    int i = 0;
#ifdef __SSE2__
    const __m128i zero = _mm_setzero_si128(), cnt = _mm_cvtsi32_si128(sh);
    for (; i + 16 <= n; i += 16) {
        __m128i v = _mm_loadu_si128((const __m128i *)(const void *)(sr + i));
        __m128i lo = _mm_srl_epi16(_mm_unpacklo_epi8(v, zero), cnt);
        __m128i hi = _mm_srl_epi16(_mm_unpackhi_epi8(v, zero), cnt);
        _mm_storeu_si128((__m128i *)(void *)(dr + i), lo);
        _mm_storeu_si128((__m128i *)(void *)(dr + i + 8), hi);
    }
#endif
    for (; i < n; i++)
        dr[i] = (uint16_t)(sr[i] >> sh);
}

/* Copy raw intensities (masked, >> in_shift) and labels of the box [r0, r1) from
** every block it touches into the thread's gather buffer (dims rd). */
static void gather(dp_ctx *x, dp_thread *t, const int r0[3], const int r1[3], const int rd[3])
{
    int B = x->g.B;
    int vbytes = vx_format_voxel_bytes(x->s->format);
    bool hasidx = x->s->has_index;
    for (int bz = r0[2] / B; bz <= (r1[2] - 1) / B; bz++)
        for (int by = r0[1] / B; by <= (r1[1] - 1) / B; by++)
            for (int bx = r0[0] / B; bx <= (r1[0] - 1) / B; bx++) {
                int bc[3] = { bx, by, bz };
                int q = dp_block_of(x, bc);
                int lo[3], dim[3];
                vx_block_extent(&x->g, q, lo, dim);
                int o0[3], o1[3];
                for (int c = 0; c < 3; c++) {
                    o0[c] = r0[c] > lo[c] ? r0[c] : lo[c];
                    o1[c] = r1[c] < lo[c] + dim[c] ? r1[c] : lo[c] + dim[c];
                }
                const uint8_t *src = block_bytes(x, q);
                size_t nvox = (size_t)dim[0] * dim[1] * dim[2];
                int len = o1[0] - o0[0];
                for (int z = o0[2]; z < o1[2]; z++)
                    for (int y = o0[1]; y < o1[1]; y++) {
                        size_t d = (size_t)(o0[0] - r0[0]) + (size_t)rd[0] *
                                   ((size_t)(y - r0[1]) + (size_t)rd[1] * (size_t)(z - r0[2]));
                        uint16_t *dr = t->raw + d;
                        if (!src) {
                            memset(dr, 0, (size_t)len * sizeof *dr);
                            if (hasidx)
                                memset(t->idx + d, 0, (size_t)len);
                            continue;
                        }
                        size_t so = (size_t)(o0[0] - lo[0]) + (size_t)dim[0] *
                                    ((size_t)(y - lo[1]) + (size_t)dim[1] * (size_t)(z - lo[2]));
                        if (vbytes == 1) {
                            widen_u8(dr, src + so, len, x->in_shift);
                        } else {
                            const uint8_t *sr = src + 2 * so;
                            for (int i = 0; i < len; i++) {
                                uint16_t v;
                                memcpy(&v, sr + 2 * i, 2);
                                dr[i] = (uint16_t)((v & x->vmask) >> x->in_shift);
                            }
                        }
                        if (hasidx)
                            memcpy(t->idx + d, src + nvox * (size_t)vbytes + so, (size_t)len);
                    }
            }
}

/* One axis's gradient (step 2) at row offset i: central difference inside, one-sided
** at the faces; hi/lo are the rows (or the row itself) and div the divisor. */
static inline double grad_comp(const double *ftab, const uint16_t *hi, const uint16_t *lo, size_t i,
                               double div, double mul)
{
    double dfv = ftab[hi[i]] - ftab[lo[i]];
    /* a division by a power of two is exactly a multiplication by its reciprocal */
    return mul != 0.0 ? dfv * mul : dfv / div;
}

/* The same from rounded integer differences (gradient_bits < exact). */
static inline double grad_comp_q(const dp_ctx *x, const uint16_t *hi, const uint16_t *lo, size_t i,
                                 bool onesided, double sp)
{
    int64_t d = (int64_t)hi[i] - (int64_t)lo[i];
    if (onesided)
        d *= 2;                         /* units of 1/(2 sp maxval) on every voxel */
    int64_t unit = (int64_t)1 << x->grad_drop;
    int64_t q = d >= 0 ? (d + unit / 2) >> x->grad_drop : -((-d + unit / 2) >> x->grad_drop);
    return (double)(q * unit) / (2.0 * sp * x->maxval);
}

/* 1/v when v is a power of two (then x/v == x*(1/v) exactly), else 0 */
static double pow2_recip(double v)
{
    int e;
    double m = frexp(v, &e);
    return m == 0.5 ? 1.0 / v : 0.0;
}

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

/* Step 5: associated colour, rounded once to color_bits: c*a*SF / SC^2. */
static inline __attribute__((always_inline))
uint64_t assoc(const dp_ctx *x, const int64_t c[3], int64_t a, const int same)
{
    if (same) {                         /* c*a*SF/SC^2 = c*a/SC, by shifts */
        int F = (int)x->p.color_bits;
        return pack4(rdiv_pow2m1((uint64_t)(c[0] * a), F), rdiv_pow2m1((uint64_t)(c[1] * a), F),
                     rdiv_pow2m1((uint64_t)(c[2] * a), F), (uint64_t)a);
    }
    uint64_t q[4];
    for (int ch = 0; ch < 3; ch++)
        q[ch] = (uint64_t)rdiv_s(c[ch] * a * x->SF, x->SC * x->SC, x->inv_SC2);
    q[3] = (uint64_t)rdiv_s(a * x->SF, x->SC, x->inv_SC);
    return pack4(q[0], q[1], q[2], q[3]);
}

static inline __attribute__((always_inline))
void classify_row_t(dp_ctx *x, const dp_rowctx *rc, const int gmode, const int lmode, const int same)
{
    const vx_state *s = x->s;
    int nx = x->n[0];
    double dx2 = 2.0 * s->spacing[0], dx1 = s->spacing[0];
    double mx2 = pow2_recip(dx2), mx1 = pow2_recip(dx1);
    /* the context's fields in locals: the stores of Q could alias them, forcing reloads */
    const double *ftab = x->ftab;
    const uint64_t *lutq = x->lutq;
    const uint8_t *int_zero = x->int_zero;
    const uint32_t int_zero_mask = x->int_zero_mask;
    const int fi_rs = x->fi_rs, fi_ls = x->fi_ls, fi_sh = x->fi_sh, fg_sh = x->fg_sh;
    const int fx_rs = x->fx_rs, fx_ls = x->fx_ls, fx_sh = x->fx_sh;
    const double gscale = x->gscale, gtop = x->gtop;
    const uint16_t *xr = rc->xr, *yp = rc->yp, *ym = rc->ym, *zp = rc->zp, *zm = rc->zm;
    const uint8_t *ir = rc->ir, *m = rc->m;
    uint64_t *out = rc->out;
    const int i0 = rc->i0, len = rc->len, xoff = rc->xoff;
    const double ydiv = rc->ydiv, ymul = rc->ymul, zdiv = rc->zdiv, zmul = rc->zmul;
    int nlit = 0;
    for (int ii = 0; ii < len; ii++) {
        int i = i0 + ii;
        size_t o = (size_t)(xoff + ii);
        uint64_t qv = 0;
        if (!m[ii])
            goto store;
        uint32_t r = xr[o];
        uint32_t qi = (r >> fi_rs) << fi_ls;
        if (int_zero[qi & int_zero_mask])
            goto store;
        uint32_t idx = qi << fi_sh;
        double g[3] = { 0, 0, 0 }, gmag = 0;
        if (gmode != DP_G_NONE) {
            if (gmode == DP_G_EXACT) {
                if (nx == 1)
                    g[0] = 0.0;
                else if (i == 0)
                    g[0] = grad_comp(ftab, xr + 1, xr, o, dx1, mx1);
                else if (i == nx - 1)
                    g[0] = grad_comp(ftab, xr, xr - 1, o, dx1, mx1);
                else
                    g[0] = grad_comp(ftab, xr + 1, xr - 1, o, dx2, mx2);
                g[1] = grad_comp(ftab, yp, ym, o, ydiv, ymul);
                g[2] = grad_comp(ftab, zp, zm, o, zdiv, zmul);
            } else {
                if (nx == 1)
                    g[0] = 0.0;
                else if (i == 0)
                    g[0] = grad_comp_q(x, xr + 1, xr, o, true, dx1);
                else if (i == nx - 1)
                    g[0] = grad_comp_q(x, xr, xr - 1, o, true, dx1);
                else
                    g[0] = grad_comp_q(x, xr + 1, xr - 1, o, false, dx1);
                g[1] = grad_comp_q(x, yp, ym, o, rc->y1s, s->spacing[1]);
                g[2] = grad_comp_q(x, zp, zm, o, rc->z1s, s->spacing[2]);
            }
            gmag = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
            double v = gmag * gscale;            /* gtop = 0 when the field is unused */
            v = !(v < 1.0) ? 1.0 : !(v > 0.0) ? 0.0 : v;
            idx |= (uint32_t)(v * gtop + 0.5) << fg_sh;
        }
        /* labels (a zero row without an index plane; fx_rs = 31 when the field is unused) */
        idx |= (((uint32_t)ir[o] >> fx_rs) << fx_ls) << fx_sh;
        uint64_t e = lutq[idx];
        int64_t a = (int64_t)(e >> 48);
        if (a == 0)
            goto store;
        if (lmode != DP_L_NONE) {
            /* lit later, in a second pass: the voxels' lighting chains then overlap */
            dp_thread *t = rc->t;
            t->lit_i[nlit] = ii;
            memcpy(t->lit_g + 3 * nlit, g, sizeof g);
            t->lit_gm[nlit] = gmag;
            t->lit_e[nlit] = e;
            nlit++;
            goto store;
        }
        {
            int64_t c[3] = { (int64_t)(e & 0xffff), (int64_t)((e >> 16) & 0xffff),
                             (int64_t)((e >> 32) & 0xffff) };
            qv = assoc(x, c, a, same);
        }
store:
        out[ii] = qv;
    }
    const dp_thread *t = rc->t;
    dp_lfast lk;
    if (lmode == DP_L_FAST && nlit > 0)
        lfast_init(x, &lk);
    if (lmode == DP_L_FAST)             /* the normals first: independent square roots pipeline */
        for (int n = 0; n < nlit; n++)
            normal_q(x, t->lit_g + 3 * n, t->lit_gm[n], t->lit_n + 3 * n);
    for (int n = 0; n < nlit; n++) {
        uint64_t e = t->lit_e[n];
        int64_t c[3] = { (int64_t)(e & 0xffff), (int64_t)((e >> 16) & 0xffff),
                         (int64_t)((e >> 32) & 0xffff) }, lit[3];
        if (lmode == DP_L_FAST)
            light_fast_k(&lk, t->lit_n + 3 * n, c, lit);
        else
            shade_voxel(x, t->lit_g + 3 * n, t->lit_gm[n], i0 + t->lit_i[n], rc->j, rc->k, c, lit);
        out[t->lit_i[n]] = assoc(x, lit, (int64_t)(e >> 48), same);
    }
}

/* One instantiation per (gradient mode, lighting mode, lut_bits == color_bits). */
static void classify_row(dp_ctx *x, const dp_rowctx *rc)
{
    switch ((x->gmode * 3 + x->lmode) * 2 + (x->same_bits ? 1 : 0)) {
    case (DP_G_NONE * 3 + DP_L_NONE) * 2 + 1: classify_row_t(x, rc, DP_G_NONE, DP_L_NONE, 1); break;
    case (DP_G_NONE * 3 + DP_L_NONE) * 2 + 0: classify_row_t(x, rc, DP_G_NONE, DP_L_NONE, 0); break;
    case (DP_G_EXACT * 3 + DP_L_NONE) * 2 + 1: classify_row_t(x, rc, DP_G_EXACT, DP_L_NONE, 1); break;
    case (DP_G_EXACT * 3 + DP_L_NONE) * 2 + 0: classify_row_t(x, rc, DP_G_EXACT, DP_L_NONE, 0); break;
    case (DP_G_EXACT * 3 + DP_L_FAST) * 2 + 1: classify_row_t(x, rc, DP_G_EXACT, DP_L_FAST, 1); break;
    case (DP_G_EXACT * 3 + DP_L_FAST) * 2 + 0: classify_row_t(x, rc, DP_G_EXACT, DP_L_FAST, 0); break;
    case (DP_G_EXACT * 3 + DP_L_GENERAL) * 2 + 1: classify_row_t(x, rc, DP_G_EXACT, DP_L_GENERAL, 1); break;
    case (DP_G_EXACT * 3 + DP_L_GENERAL) * 2 + 0: classify_row_t(x, rc, DP_G_EXACT, DP_L_GENERAL, 0); break;
    case (DP_G_QUANT * 3 + DP_L_NONE) * 2 + 1: classify_row_t(x, rc, DP_G_QUANT, DP_L_NONE, 1); break;
    case (DP_G_QUANT * 3 + DP_L_NONE) * 2 + 0: classify_row_t(x, rc, DP_G_QUANT, DP_L_NONE, 0); break;
    case (DP_G_QUANT * 3 + DP_L_FAST) * 2 + 1: classify_row_t(x, rc, DP_G_QUANT, DP_L_FAST, 1); break;
    case (DP_G_QUANT * 3 + DP_L_FAST) * 2 + 0: classify_row_t(x, rc, DP_G_QUANT, DP_L_FAST, 0); break;
    case (DP_G_QUANT * 3 + DP_L_GENERAL) * 2 + 1: classify_row_t(x, rc, DP_G_QUANT, DP_L_GENERAL, 1); break;
    case (DP_G_QUANT * 3 + DP_L_GENERAL) * 2 + 0: classify_row_t(x, rc, DP_G_QUANT, DP_L_GENERAL, 0); break;
    default: break;     /* lighting always has a gradient mode */
    }
}

static void qbuf_geometry(const dp_ctx *x, int b, dp_qbuf *q)
{
    int lo[3], dim[3];
    vx_block_extent(&x->g, b, lo, dim);
    int halo = x->trilinear ? 1 : 0;
    for (int c = 0; c < 3; c++) {
        q->lo[c] = lo[c];
        int hi = lo[c] + dim[c] + halo;
        q->qd[c] = (hi > x->n[c] ? x->n[c] : hi) - lo[c];
    }
    q->sy = (size_t)q->qd[0];
    q->sz = (size_t)q->qd[0] * (size_t)q->qd[1];
    q->b = b;
}

/* Q of slices [z0, z1) (block-local) of block q->b. */
static void classify_slices(dp_ctx *x, dp_thread *t, dp_qbuf *q, int z0, int z1)
{
    if (z0 >= z1)
        return;
    const vx_state *s = x->s;
    int B = x->g.B;
    int r0[3], r1[3], rd[3];
    for (int c = 0; c < 3; c++) {
        int a = c == 2 ? q->lo[2] + z0 : q->lo[c];
        int b = c == 2 ? q->lo[2] + z1 : q->lo[c] + q->qd[c];
        r0[c] = a - 1 < 0 ? 0 : a - 1;
        r1[c] = b + 1 > x->n[c] ? x->n[c] : b + 1;
        rd[c] = r1[c] - r0[c];
    }
    gather(x, t, r0, r1, rd);
    uint8_t *mp = t->mrow;
    int bxo = q->lo[0] / B;
    bool vis = s->visibility_test && s->mask;
    for (int kk = z0; kk < z1; kk++) {
        int k = q->lo[2] + kk;
        for (int jj = 0; jj < q->qd[1]; jj++) {
            int j = q->lo[1] + jj;
            dp_rowctx rc;
            size_t rowstride = (size_t)rd[0], plane = (size_t)rd[0] * rd[1];
            const uint16_t *base = t->raw;
            size_t own = (size_t)(j - r0[1]) * rowstride + (size_t)(k - r0[2]) * plane;
            rc.xr = base + own;
            rc.ir = s->has_index ? t->idx + own : x->zero_row;   /* indices o < B + 2 */
            int ny = x->n[1], nz = x->n[2];
            double sy = s->spacing[1], sz = s->spacing[2];
            if (ny == 1) {
                rc.yp = rc.ym = rc.xr; rc.ydiv = sy; rc.y1s = true;
            } else if (j == 0) {
                rc.yp = rc.xr + rowstride; rc.ym = rc.xr; rc.ydiv = sy; rc.y1s = true;
            } else if (j == ny - 1) {
                rc.yp = rc.xr; rc.ym = rc.xr - rowstride; rc.ydiv = sy; rc.y1s = true;
            } else {
                rc.yp = rc.xr + rowstride; rc.ym = rc.xr - rowstride; rc.ydiv = 2.0 * sy; rc.y1s = false;
            }
            if (nz == 1) {
                rc.zp = rc.zm = rc.xr; rc.zdiv = sz; rc.z1s = true;
            } else if (k == 0) {
                rc.zp = rc.xr + plane; rc.zm = rc.xr; rc.zdiv = sz; rc.z1s = true;
            } else if (k == nz - 1) {
                rc.zp = rc.xr; rc.zm = rc.xr - plane; rc.zdiv = sz; rc.z1s = true;
            } else {
                rc.zp = rc.xr + plane; rc.zm = rc.xr - plane; rc.zdiv = 2.0 * sz; rc.z1s = false;
            }
            rc.ymul = pow2_recip(rc.ydiv);
            rc.zmul = pow2_recip(rc.zdiv);
            rc.j = j;
            rc.k = k;
            rc.i0 = q->lo[0];
            rc.len = q->qd[0];
            rc.xoff = q->lo[0] - r0[0];
            /* m: skipped blocks classify to 0; visibility mask bit */
            int by = j / B, bz = k / B;
            int bc0[3] = { bxo, by, bz };
            bool skip0 = x->bl->action[dp_block_of(x, bc0)] == VX_SKIP, skip1 = skip0;
            if (bxo + 1 < x->g.nbx) {
                int bc1[3] = { bxo + 1, by, bz };
                skip1 = x->bl->action[dp_block_of(x, bc1)] == VX_SKIP;
            }
            int xsplit = (bxo + 1) * B;         /* first voxel of the x-neighbour (halo) */
            for (int ii = 0; ii < q->qd[0]; ii++) {
                int i = q->lo[0] + ii;
                bool sk = i < xsplit ? skip0 : skip1;
                bool v = true;
                if (vis) {
                    uint64_t bit = (uint64_t)i + (uint64_t)x->n[0] *
                                   ((uint64_t)j + (uint64_t)x->n[1] * (uint64_t)k);
                    v = ((s->mask[bit >> 3] >> (bit & 7)) & 1) != 0;
                }
                mp[ii] = v && !sk;
            }
            rc.m = mp;
            rc.t = t;
            rc.out = q->q + (size_t)jj * q->sy + (size_t)kk * q->sz;
            classify_row(x, &rc);
            uint64_t any = 0;           /* the row is still in cache: no serial scan later */
            for (int ii = 0; ii < rc.len; ii++)
                any |= rc.out[ii];
            t->qany |= any;
        }
    }
}

static void finish_qbuf(dp_ctx *x, dp_qbuf *q)
{
    uint64_t any = 0;
    for (int i = 0; i < DP_MAX_THREADS; i++)
        any |= x->thr[i].qany;
    q->zero = any == 0;
}

/* Slices are handed out in chunks (each gathers its own halo), so the threads stay
** balanced when the lit voxels sit in one part of the block. */
static void phase_classify(dp_ctx *x, int tid)
{
    dp_qbuf *q = x->phase_q;
    int nz = q->qd[2];
    for (;;) {
        int z0 = atomic_fetch_add_explicit(&x->chunk, DP_SLICES, memory_order_relaxed);
        if (z0 >= nz)
            break;
        classify_slices(x, &x->thr[tid], q, z0, z0 + DP_SLICES < nz ? z0 + DP_SLICES : nz);
    }
}

/* Q of block b into q (all threads). */
static void classify_block(dp_ctx *x, int b, dp_qbuf *q, bool parallel)
{
    qbuf_geometry(x, b, q);
    decode_neighbours(x, b);
    x->classified++;
    for (int i = 0; i < DP_MAX_THREADS; i++)
        x->thr[i].qany = 0;
    if (parallel) {
        x->phase_q = q;
        atomic_store_explicit(&x->chunk, 0, memory_order_relaxed);
        run_phase(x, phase_classify);
    } else {
        classify_slices(x, &x->thr[0], q, 0, q->qd[2]);
    }
    finish_qbuf(x, q);
}

/* ======================= sampling kernel ======================= */

typedef struct dp_segctx {
    dp_ctx        *x;
    dp_thread     *t;
    const dp_qbuf *q;
    size_t         pix;             /* tile pixel */
    int            px, py;          /* drawable pixel */
} dp_segctx;

static inline uint64_t lerp2(uint64_t a, uint64_t b, uint64_t w, uint64_t wc, int W, uint64_t rnd)
{
    return ((a * wc + b * w + rnd) >> W) & DP_LANES;
}

static inline uint32_t window_z(const dp_ctx *x, double p0, double p1, double p2)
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

/* Samples k = ka .. kb (walk order) of one ray inside one classified block. */
static inline __attribute__((always_inline))
void segment_t(const dp_segctx *sc, long ka, long kb, const int interp, const int mode, const int zmode,
               const int umul)
{
    dp_ctx *x = sc->x;
    const dp_qbuf *q = sc->q;
    const dp_ray *r = &x->rays[sc->pix];
    uint8_t *flag = &x->flags[sc->pix];
    raster_fb *tgt = x->acc ? x->acc : x->fb;
    const rfb_ops *ops = x->acc ? &x->ops_acc : &x->ops;
    int tx = x->acc ? (int)(sc->pix % (size_t)x->tw) : sc->px;
    int ty = x->acc ? (int)(sc->pix / (size_t)x->tw) : sc->py;
    size_t tn = (size_t)ty * (size_t)tgt->w + (size_t)tx;
    uint16_t *dst = tgt->rgba + 4 * tn;
    const uint32_t M = tgt->cmax;
    const int F = tgt->color_bits;
    const uint32_t term_q = ops->term_q;
    const int W = (int)x->p.weight_bits;
    const uint64_t WS = x->WS, rnd = (WS >> 1) | ((WS >> 1) << 32);
    const double d = x->rs.d;
    const double a0 = r->a[0], a1 = r->a[1], a2 = r->a[2];
    const double e0 = r->dir[0], e1 = r->dir[1], e2 = r->dir[2];
    const double s0 = x->sp[0], s1 = x->sp[1], s2 = x->sp[2];
    const double r0 = x->sprec[0], r1 = x->sprec[1], r2 = x->sprec[2];
    const int hi0 = x->cmaxi[0], hi1 = x->cmaxi[1], hi2 = x->cmaxi[2];
    const int lo0 = q->lo[0], lo1 = q->lo[1], lo2 = q->lo[2];
    const size_t sy = q->sy, sz = q->sz;
    const size_t ox = x->n[0] > 1 ? 1 : 0, oy = x->n[1] > 1 ? sy : 0, oz = x->n[2] > 1 ? sz : 0;
    /* local cell bounds: the segment keeps cells inside the block; the clamp (leaving room
    ** for the +1 corner) only guarantees that nothing outside the buffer is ever read */
    const int tri = interp == DP_I_TRILINEAR;
    const int lmax0 = q->qd[0] - 1 - (tri && ox), lmax1 = q->qd[1] - 1 - (tri && oy);
    const int lmax2 = q->qd[2] - 1 - (tri && oz);
    const uint64_t *Q = q->q;
    const int step = x->step;
    const bool noop = mode != DP_M_GENERIC || ops->zero_noop;  /* fast modes require it */
    const uint32_t zd = tgt->depth[tn];
    const int64_t zle = x->zle;
    uint32_t dr = dst[0], dg = dst[1], db = dst[2], da = dst[3];
    if (mode != DP_M_GENERIC && da >= term_q) {
        *flag &= (uint8_t)~DP_F_LIVE;
        sc->t->terminated++;
        return;
    }
    for (long k = ka;; k += step) {
        double t = (double)k * d;
        double p0 = a0 + t * e0, p1 = a1 + t * e1, p2 = a2 + t * e2;
        /* u = p / spacing (step 6); by the exact reciprocal when spacings are powers of two.
        ** Samples lie in the closed box, so u >= 0 and truncation is floor. */
        double u0 = umul ? p0 * r0 : p0 / s0, u1 = umul ? p1 * r1 : p1 / s1;
        double u2 = umul ? p2 * r2 : p2 / s2;
        uint64_t lo, hi;            /* channels 0,2 and 1,3 in 32-bit lanes */
        if (interp == DP_I_TRILINEAR) {
            int i0 = (int)u0, i1 = (int)u1, i2 = (int)u2;
            i0 = i0 > hi0 ? hi0 : i0;
            i1 = i1 > hi1 ? hi1 : i1;
            i2 = i2 > hi2 ? hi2 : i2;
            uint64_t w0 = (uint64_t)((u0 - i0) * (double)WS + 0.5);
            uint64_t w1 = (uint64_t)((u1 - i1) * (double)WS + 0.5);
            uint64_t w2 = (uint64_t)((u2 - i2) * (double)WS + 0.5);
            w0 = w0 > WS ? WS : w0;
            w1 = w1 > WS ? WS : w1;
            w2 = w2 > WS ? WS : w2;
            int l0 = i0 - lo0, l1 = i1 - lo1, l2 = i2 - lo2;
            l0 = l0 < 0 ? 0 : l0 > lmax0 ? lmax0 : l0;
            l1 = l1 < 0 ? 0 : l1 > lmax1 ? lmax1 : l1;
            l2 = l2 < 0 ? 0 : l2 > lmax2 ? lmax2 : l2;
            const uint64_t *c = Q + (size_t)l0 + (size_t)l1 * sy + (size_t)l2 * sz;
            uint64_t q000 = c[0], q100 = c[ox], q010 = c[oy], q110 = c[oy + ox];
            uint64_t q001 = c[oz], q101 = c[oz + ox], q011 = c[oz + oy], q111 = c[oz + oy + ox];
            if (noop && (q000 | q100 | q010 | q110 | q001 | q101 | q011 | q111) == 0)
                goto next;
            uint64_t c0 = WS - w0, c1 = WS - w1, c2 = WS - w2;
            uint64_t x00l = lerp2(q000 & DP_LANES, q100 & DP_LANES, w0, c0, W, rnd);
            uint64_t x10l = lerp2(q010 & DP_LANES, q110 & DP_LANES, w0, c0, W, rnd);
            uint64_t x01l = lerp2(q001 & DP_LANES, q101 & DP_LANES, w0, c0, W, rnd);
            uint64_t x11l = lerp2(q011 & DP_LANES, q111 & DP_LANES, w0, c0, W, rnd);
            uint64_t x00h = lerp2((q000 >> 16) & DP_LANES, (q100 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t x10h = lerp2((q010 >> 16) & DP_LANES, (q110 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t x01h = lerp2((q001 >> 16) & DP_LANES, (q101 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t x11h = lerp2((q011 >> 16) & DP_LANES, (q111 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t y0l = lerp2(x00l, x10l, w1, c1, W, rnd), y1l = lerp2(x01l, x11l, w1, c1, W, rnd);
            uint64_t y0h = lerp2(x00h, x10h, w1, c1, W, rnd), y1h = lerp2(x01h, x11h, w1, c1, W, rnd);
            lo = lerp2(y0l, y1l, w2, c2, W, rnd);
            hi = lerp2(y0h, y1h, w2, c2, W, rnd);
        } else {
            int i0 = (int)(u0 + 0.5), i1 = (int)(u1 + 0.5), i2 = (int)(u2 + 0.5);
            i0 = i0 > hi0 ? hi0 : i0;
            i1 = i1 > hi1 ? hi1 : i1;
            i2 = i2 > hi2 ? hi2 : i2;
            int l0 = i0 - lo0, l1 = i1 - lo1, l2 = i2 - lo2;
            l0 = l0 < 0 ? 0 : l0 > lmax0 ? lmax0 : l0;
            l1 = l1 < 0 ? 0 : l1 > lmax1 ? lmax1 : l1;
            l2 = l2 < 0 ? 0 : l2 > lmax2 ? lmax2 : l2;
            uint64_t v = Q[(size_t)l0 + (size_t)l1 * sy + (size_t)l2 * sz];
            if (noop && v == 0)
                goto next;
            lo = v & DP_LANES;
            hi = (v >> 16) & DP_LANES;
        }
        {
            uint32_t sr = (uint32_t)(lo & 0xffff), sb = (uint32_t)(lo >> 32);
            uint32_t sg = (uint32_t)(hi & 0xffff), sa = (uint32_t)(hi >> 32);
            uint32_t z = 0;
            if (zmode != DP_Z_NONE)
                z = window_z(x, p0, p1, p2);
            if (mode == DP_M_UNDER || mode == DP_M_OVER) {
                if (zmode == DP_Z_TEST && !((int64_t)z < (int64_t)zd + zle))
                    goto next;
                /* the same blend both ways: the destination in front under, the sample over */
                const int under = mode == DP_M_UNDER;
                uint64_t fr = under ? dr : sr, fg = under ? dg : sg, fb = under ? db : sb;
                uint64_t fa = under ? da : sa;
                uint64_t br = under ? sr : dr, bg = under ? sg : dg, bb = under ? sb : db;
                uint64_t ba = under ? sa : da;
                uint64_t f = M - fa;
                uint64_t nr = fr + rdiv_pow2m1(br * f, F), ng = fg + rdiv_pow2m1(bg * f, F);
                uint64_t nb = fb + rdiv_pow2m1(bb * f, F), na = fa + rdiv_pow2m1(ba * f, F);
                dr = (uint32_t)(nr > M ? M : nr);
                dg = (uint32_t)(ng > M ? M : ng);
                db = (uint32_t)(nb > M ? M : nb);
                da = (uint32_t)(na > M ? M : na);
                if (zmode == DP_Z_TRACK && sa > 0 && (step < 0 || !(*flag & DP_F_ZSET))) {
                    x->zfirst[sc->pix] = z;
                    *flag |= DP_F_ZSET;
                }
                if (da >= term_q) {
                    *flag &= (uint8_t)~DP_F_LIVE;
                    sc->t->terminated++;
                    break;
                }
            } else if (mode == DP_M_MAX) {
                if (zmode == DP_Z_TEST && !((int64_t)z < (int64_t)zd + zle))
                    goto next;
                dr = sr > dr ? sr : dr;
                dg = sg > dg ? sg : dg;
                db = sb > db ? sb : db;
                da = sa > da ? sa : da;
                if (zmode == DP_Z_TRACK && sa > 0 && (step < 0 || !(*flag & DP_F_ZSET))) {
                    x->zfirst[sc->pix] = z;
                    *flag |= DP_F_ZSET;
                }
                /* no termination test: MAX never terminates (term_q is out of reach) */
            } else {
                if (ops->terminate && dst[3] >= term_q) {
                    *flag &= (uint8_t)~DP_F_LIVE;
                    sc->t->terminated++;
                    break;
                }
                uint32_t c4[4] = { sr, sg, sb, sa };
                rfb_fragment(tgt, ops, tx, ty, c4, z);
                if (zmode == DP_Z_TRACK && sa > 0 && rfb_alpha_pass(ops, sa) &&
                    (step < 0 || !(*flag & DP_F_ZSET))) {
                    x->zfirst[sc->pix] = z;
                    *flag |= DP_F_ZSET;
                }
            }
        }
next:
        if (k == kb)
            break;
    }
    if (mode != DP_M_GENERIC) {
        dst[0] = (uint16_t)dr;
        dst[1] = (uint16_t)dg;
        dst[2] = (uint16_t)db;
        dst[3] = (uint16_t)da;
    }
}

/* One instantiation per (interpolation, fragment mode, depth mode, reciprocal
** spacing): no configuration branch inside the sample loop. */
static void run_segment(const dp_segctx *sc, long ka, long kb)
{
    const dp_ctx *x = sc->x;
    switch (x->umul * 24 + (x->trilinear ? 1 : 0) * 12 + x->mode * 3 + x->zmode) {
    case 0: segment_t(sc, ka, kb, 0, 0, 0, 0); break;
    case 1: segment_t(sc, ka, kb, 0, 0, 1, 0); break;
    case 2: segment_t(sc, ka, kb, 0, 0, 2, 0); break;
    case 3: segment_t(sc, ka, kb, 0, 1, 0, 0); break;
    case 4: segment_t(sc, ka, kb, 0, 1, 1, 0); break;
    case 5: segment_t(sc, ka, kb, 0, 1, 2, 0); break;
    case 6: segment_t(sc, ka, kb, 0, 2, 0, 0); break;
    case 7: segment_t(sc, ka, kb, 0, 2, 1, 0); break;
    case 8: segment_t(sc, ka, kb, 0, 2, 2, 0); break;
    case 9: segment_t(sc, ka, kb, 0, 3, 0, 0); break;
    case 10: segment_t(sc, ka, kb, 0, 3, 1, 0); break;
    case 11: segment_t(sc, ka, kb, 0, 3, 2, 0); break;
    case 12: segment_t(sc, ka, kb, 1, 0, 0, 0); break;
    case 13: segment_t(sc, ka, kb, 1, 0, 1, 0); break;
    case 14: segment_t(sc, ka, kb, 1, 0, 2, 0); break;
    case 15: segment_t(sc, ka, kb, 1, 1, 0, 0); break;
    case 16: segment_t(sc, ka, kb, 1, 1, 1, 0); break;
    case 17: segment_t(sc, ka, kb, 1, 1, 2, 0); break;
    case 18: segment_t(sc, ka, kb, 1, 2, 0, 0); break;
    case 19: segment_t(sc, ka, kb, 1, 2, 1, 0); break;
    case 20: segment_t(sc, ka, kb, 1, 2, 2, 0); break;
    case 21: segment_t(sc, ka, kb, 1, 3, 0, 0); break;
    case 22: segment_t(sc, ka, kb, 1, 3, 1, 0); break;
    case 23: segment_t(sc, ka, kb, 1, 3, 2, 0); break;
    case 24: segment_t(sc, ka, kb, 0, 0, 0, 1); break;
    case 25: segment_t(sc, ka, kb, 0, 0, 1, 1); break;
    case 26: segment_t(sc, ka, kb, 0, 0, 2, 1); break;
    case 27: segment_t(sc, ka, kb, 0, 1, 0, 1); break;
    case 28: segment_t(sc, ka, kb, 0, 1, 1, 1); break;
    case 29: segment_t(sc, ka, kb, 0, 1, 2, 1); break;
    case 30: segment_t(sc, ka, kb, 0, 2, 0, 1); break;
    case 31: segment_t(sc, ka, kb, 0, 2, 1, 1); break;
    case 32: segment_t(sc, ka, kb, 0, 2, 2, 1); break;
    case 33: segment_t(sc, ka, kb, 0, 3, 0, 1); break;
    case 34: segment_t(sc, ka, kb, 0, 3, 1, 1); break;
    case 35: segment_t(sc, ka, kb, 0, 3, 2, 1); break;
    case 36: segment_t(sc, ka, kb, 1, 0, 0, 1); break;
    case 37: segment_t(sc, ka, kb, 1, 0, 1, 1); break;
    case 38: segment_t(sc, ka, kb, 1, 0, 2, 1); break;
    case 39: segment_t(sc, ka, kb, 1, 1, 0, 1); break;
    case 40: segment_t(sc, ka, kb, 1, 1, 1, 1); break;
    case 41: segment_t(sc, ka, kb, 1, 1, 2, 1); break;
    case 42: segment_t(sc, ka, kb, 1, 2, 0, 1); break;
    case 43: segment_t(sc, ka, kb, 1, 2, 1, 1); break;
    case 44: segment_t(sc, ka, kb, 1, 2, 2, 1); break;
    case 45: segment_t(sc, ka, kb, 1, 3, 0, 1); break;
    case 46: segment_t(sc, ka, kb, 1, 3, 1, 1); break;
    case 47: segment_t(sc, ka, kb, 1, 3, 2, 1); break;
    default: break;
    }
}

/* ======================= per-ray processing ======================= */

static inline int pixel_chip(const dp_ctx *x, size_t pix)
{
    return x->chipmap ? x->chipmap[pix] : 0;
}

/* Window z of the ray's nearest sample (accumulation path without a contribution). */
static uint32_t nearest_z(const dp_ctx *x, const dp_ray *r)
{
    double t = (double)r->k0 * x->rs.d;
    return window_z(x, r->a[0] + t * r->dir[0], r->a[1] + t * r->dir[1], r->a[2] + t * r->dir[2]);
}

/* The ray's last segment is done: on the accumulation path its pixel leaves the
** accumulator as one fragment, counted at the block of its last sample. */
static void ray_finished(dp_ctx *x, dp_thread *t, size_t pix, int b)
{
    x->flags[pix] |= DP_F_DONE;
    if (x->opt.path != DP_PATH_ACCUMULATION)
        return;
    t->bfrags[(size_t)b * (size_t)x->nchips + (size_t)pixel_chip(x, pix)]++;
    if (!x->render)
        return;
    const uint16_t *a = x->acc->rgba + 4 * pix;
    uint32_t c[4] = { a[0], a[1], a[2], a[3] };
    uint32_t z = 0;
    if (x->ops_final.depth_test)
        z = (x->flags[pix] & DP_F_ZSET) ? x->zfirst[pix] : nearest_z(x, &x->rays[pix]);
    int px = x->tx0 + (int)(pix % (size_t)x->tw), py = x->ty0 + (int)(pix / (size_t)x->tw);
    rfb_fragment(x->fb, &x->ops_final, px, py, c, z);
}

/* The ray's segment in its current block (classified into q, or NULL when only
** counting): count it, sample it if the ray is live, step to the next block.
** Returns that block, or -1 when the ray is finished. */
static int ray_block(dp_ctx *x, dp_thread *t, size_t pix, const dp_qbuf *q)
{
    const dp_ray *r = &x->rays[pix];
    dp_walk *w = &x->walk[pix];
    int b = dp_block_of(x, w->bc);
    long kexit = walk_exit(x, w);
    long ka = w->kcur, kb = kexit - x->step;
    uint64_t n = (uint64_t)(x->step > 0 ? kb - ka + 1 : ka - kb + 1);
    t->bsamples[b] += n;
    if (x->opt.path == DP_PATH_RASTERIZER)
        t->bfrags[(size_t)b * (size_t)x->nchips + (size_t)pixel_chip(x, pix)] += n;
    if (x->render && q && (x->flags[pix] & DP_F_LIVE) &&
        !(q->zero && (x->acc ? x->ops_acc.zero_noop : x->ops.zero_noop))) {
        dp_segctx sc = { x, t, q, pix, x->tx0 + (int)(pix % (size_t)x->tw),
                         x->ty0 + (int)(pix / (size_t)x->tw) };
        run_segment(&sc, ka, kb);
    }
    if (!walk_advance(x, r, w, kexit)) {
        ray_finished(x, t, pix, b);
        return -1;
    }
    return dp_block_of(x, w->bc);
}

static void phase_segments(dp_ctx *x, int tid)
{
    dp_thread *t = &x->thr[tid];
    for (;;) {
        int c = atomic_fetch_add_explicit(&x->chunk, DP_CHUNK, memory_order_relaxed);
        if (c >= x->nr)
            break;
        int e = c + DP_CHUNK < x->nr ? c + DP_CHUNK : x->nr;
        for (int i = c; i < e; i++)
            x->rnext[i] = ray_block(x, t, (size_t)x->rlist[i], x->phase_q);
    }
}

/* Rays of the tile: the shared definition (api/vx_rays.c), then the first block. */
static void phase_setup(dp_ctx *x, int tid)
{
    dp_thread *t = &x->thr[tid];
    int y0 = x->th * tid / x->nt, y1 = x->th * (tid + 1) / x->nt;
    for (int ty = y0; ty < y1; ty++)
        for (int tx = 0; tx < x->tw; tx++) {
            size_t pix = (size_t)ty * (size_t)x->tw + (size_t)tx;
            vx_ray vr;
            vx_ray_for_pixel(&x->rs, x->tx0 + tx, x->ty0 + ty, &vr);
            dp_ray *r = &x->rays[pix];
            memcpy(r->a, vr.a, sizeof r->a);
            memcpy(r->dir, vr.dir, sizeof r->dir);
            r->k0 = vr.k0;
            r->k1 = vr.k1;
            x->qnext[pix] = -1;
            if (vr.k1 < vr.k0) {
                x->flags[pix] = DP_F_DONE;
                continue;
            }
            x->flags[pix] = DP_F_LIVE;
            t->rays_hit++;
            walk_start(x, r, &x->walk[pix]);
        }
}

static void enqueue(dp_ctx *x, int b, int32_t pix)
{
    x->qnext[pix] = -1;
    if (x->qtail[b] >= 0)
        x->qnext[x->qtail[b]] = pix;
    else
        x->qhead[b] = pix;
    x->qtail[b] = pix;
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t p = *(const int32_t *)a, q = *(const int32_t *)b;
    return (p > q) - (p < q);
}

/* The classified block b from the small LRU (classified on a miss, one thread). */
static dp_qbuf *lru_get(dp_ctx *x, int b)
{
    int victim = 0;
    for (int i = 0; i < x->nlru; i++) {
        if (x->lru[i].b == b) {
            x->lru[i].use = ++x->tick;
            return &x->lru[i];
        }
        if (x->lru[i].use < x->lru[victim].use)
            victim = i;
    }
    dp_qbuf *q = &x->lru[victim];
    classify_block(x, b, q, false);
    q->use = ++x->tick;
    return q;
}

/* One tile: set up rays, then blocks in traversal order, then out-of-order rays. */
static void render_tile(dp_ctx *x, int32_t *defer)
{
    run_phase(x, phase_setup);
    if (x->acc) {
        uint16_t v = (x->s->blend && x->s->blend_equation == VX_MIN) ? (uint16_t)x->acc->cmax : 0;
        for (size_t i = 0; i < 4 * x->np; i++)
            x->acc->rgba[i] = v;
    }
    for (int b = 0; b < x->g.count; b++)
        x->qhead[b] = x->qtail[b] = -1;
    for (size_t pix = 0; pix < x->np; pix++)
        if (!(x->flags[pix] & DP_F_DONE))
            enqueue(x, dp_block_of(x, x->walk[pix].bc), (int32_t)pix);
    int ndefer = 0;
    for (int oi = 0; oi < x->g.count && !x->oom; oi++) {
        int b = x->order[oi];
        if (x->qhead[b] < 0)
            continue;
        x->nr = 0;
        bool live = false;
        for (int32_t r = x->qhead[b]; r >= 0; r = x->qnext[r]) {
            x->rlist[x->nr++] = r;
            live |= (x->flags[r] & DP_F_LIVE) != 0;
        }
        x->qhead[b] = x->qtail[b] = -1;
        x->phase_q = NULL;
        if (live) {
            classify_block(x, b, &x->cur, true);
            x->phase_q = &x->cur;
        }
        atomic_store_explicit(&x->chunk, 0, memory_order_relaxed);
        run_phase(x, phase_segments);
        for (int i = 0; i < x->nr; i++) {
            int nb = x->rnext[i];
            if (nb < 0)
                continue;
            if (x->opos[nb] > oi)
                enqueue(x, nb, x->rlist[i]);
            else
                defer[ndefer++] = x->rlist[i];      /* its next block was visited already */
        }
    }
    /* Rays whose blocks came out of order (degenerate views) finish ray by ray. */
    qsort(defer, (size_t)ndefer, sizeof *defer, cmp_i32);
    x->fallback += (uint64_t)ndefer;
    for (int i = 0; i < ndefer && !x->oom; i++) {
        size_t pix = (size_t)defer[i];
        while (!(x->flags[pix] & DP_F_DONE)) {
            const dp_qbuf *q = NULL;
            if (x->flags[pix] & DP_F_LIVE)
                q = lru_get(x, dp_block_of(x, x->walk[pix].bc));
            ray_block(x, &x->thr[0], pix, q);
        }
    }
}

/* ======================= draw set-up and tear-down ======================= */

void dp_ctx_free(dp_ctx *x)
{
    pool_stop(x);
    dp_ortho_free(x->orth);
    free(x->order);
    free(x->opos);
    free(x->rays);
    free(x->walk);
    free(x->flags);
    free(x->qnext);
    free(x->chipmap);
    free(x->zfirst);
    free(x->qhead);
    free(x->qtail);
    free(x->rlist);
    free(x->rnext);
    free(x->ftab);
    free(x->lutq);
    free(x->int_zero);
    free(x->zero_row);
    free(x->spec);
    rfb_destroy(x->acc);
    free(x->cur.q);
    for (int i = 0; i < DP_LRU_MAX; i++)
        free(x->lru[i].q);
    if (x->dec)
        for (int i = 0; i < x->ndec; i++)
            free(x->dec[i].buf);
    free(x->dec);
    free(x->decslot);
    for (int t = 0; t < DP_MAX_THREADS; t++) {
        free(x->thr[t].raw);
        free(x->thr[t].idx);
        free(x->thr[t].mrow);
        free(x->thr[t].lit_i);
        free(x->thr[t].lit_g);
        free(x->thr[t].lit_gm);
        free(x->thr[t].lit_e);
        free(x->thr[t].lit_n);
        free(x->thr[t].bsamples);
        free(x->thr[t].bfrags);
    }
}

/* Everything both modes need: geometry, rays, tile arrays, per-thread counters. */
VXenum dp_ctx_init(dp_ctx *x, const vx_state *s, const vx_block_list *bl, const dp_options *o,
                       char *err, size_t errlen)
{
    x->s = s;
    x->bl = bl;
    x->opt = *o;
    x->nt = o->threads == 0 ? DP_MAX_THREADS : o->threads;
    x->nchips = o->interleave ? o->interleave->nchips : 1;
    if (!state_valid(s, err, errlen))
        return VX_INVALID_OPERATION;
    if (!vx_block_geom_init(&x->g, s->nx, s->ny, s->nz, s->block)) {
        dp_set_err(err, errlen, "volchip: bad block geometry (%dx%dx%d, block edge %d)", s->nx, s->ny,
                s->nz, s->block);
        return VX_INVALID_OPERATION;
    }
    if (!blocks_valid(s, &x->g, bl, err, errlen))
        return VX_INVALID_OPERATION;
    x->n[0] = s->nx; x->n[1] = s->ny; x->n[2] = s->nz;
    x->trilinear = s->interpolation != VX_NEAREST;
    x->umul = 1;
    for (int c = 0; c < 3; c++) {
        x->sp[c] = s->spacing[c];
        x->sprec[c] = 1.0 / s->spacing[c];
        int e;
        if (frexp(s->spacing[c], &e) != 0.5)
            x->umul = 0;
        x->cmaxi[c] = x->trilinear ? (x->n[c] > 1 ? x->n[c] - 2 : 0) : x->n[c] - 1;
    }
    x->step = s->ordering == VX_FRONT_TO_BACK ? 1 : -1;
    vx_rays_init(&x->rs, s);
    /* the ranges count_bound's error model needs (no underflow, no overflow) */
    x->count_fast = !o->exact_exits && x->rs.d >= 0x1p-100 && x->rs.d <= 0x1p30;
    for (int c = 0; c < 3; c++) {
        x->count_fast = x->count_fast && x->sp[c] >= 0x1p-100 && x->sp[c] <= 0x1p100;
        x->ccon[c] = x->sp[c] * ((double)x->cmaxi[c] + 2.0 * x->g.B + 2.0);
        /* no block skipped in one sample: v moves at most d |dir| / sp (1 + del) <= d / sp
        ** (1 + 2^-9) a sample (|dir| <= 1 + 3u), under B (the walk steps block by block) */
        x->count_fast = x->count_fast && x->rs.d * x->sprec[c] * (1.0 + 0x1p-9) + 0x1p-30 < (double)x->g.B;
    }
    int nb = x->g.count;
    for (int t = 0; t < DP_MAX_THREADS; t++) {
        x->thr[t].tid = t;
        x->thr[t].bsamples = calloc((size_t)nb, sizeof *x->thr[t].bsamples);
        x->thr[t].bfrags = calloc((size_t)nb * (size_t)x->nchips, sizeof *x->thr[t].bfrags);
        if (!x->thr[t].bsamples || !x->thr[t].bfrags)
            goto oom;
    }
    x->order = malloc((size_t)nb * sizeof *x->order);
    x->opos = malloc((size_t)nb * sizeof *x->opos);
    x->qhead = malloc((size_t)nb * sizeof *x->qhead);
    x->qtail = malloc((size_t)nb * sizeof *x->qtail);
    if (!x->order || !x->opos || !x->qhead || !x->qtail)
        goto oom;
    return VX_NO_ERROR;
oom:
    dp_set_err(err, errlen, "volchip: out of memory for %d blocks", nb);
    return VX_OUT_OF_MEMORY;
}

static bool tile_arrays(dp_ctx *x, int maxw, int maxh)
{
    size_t np = (size_t)maxw * (size_t)maxh;
    x->rays = malloc(np * sizeof *x->rays);
    x->walk = malloc(np * sizeof *x->walk);
    x->flags = malloc(np);
    x->qnext = malloc(np * sizeof *x->qnext);
    x->rlist = malloc(np * sizeof *x->rlist);
    x->rnext = malloc(np * sizeof *x->rnext);
    if (x->opt.interleave)
        x->chipmap = malloc(np * sizeof *x->chipmap);
    return x->rays && x->walk && x->flags && x->qnext && x->rlist && x->rnext &&
           (!x->opt.interleave || x->chipmap);
}

static void tile_chipmap(dp_ctx *x)
{
    if (!x->chipmap)
        return;
    const rfb_interleave *il = x->opt.interleave;
    for (int ty = 0; ty < x->th; ty++)
        for (int tx = 0; tx < x->tw; tx++) {
            int c = il->chip_of ? il->chip_of(il->ctx, x->tx0 + tx, x->ty0 + ty) : 0;
            x->chipmap[(size_t)ty * (size_t)x->tw + (size_t)tx] =
                (uint16_t)(c < 0 ? 0 : c >= il->nchips ? il->nchips - 1 : c);
        }
}

/* Sum the threads' counters into the work record. */
/* The counts into w; false (err set) when a block's fragments for one chip do
** not fit the timing model's 32-bit count: a sample distance absurdly small for
** the view, never silently wrapped. */
bool dp_collect_work(dp_ctx *x, dp_work *w, char *err, size_t errlen)
{
    for (int b = 0; b < x->g.count; b++) {
        dp_block_work *bw = &w->blocks[b];
        int lo[3], dim[3];
        vx_block_extent(&x->g, b, lo, dim);
        bw->voxels = x->bl->action[b] == VX_SKIP ? 0 : (uint64_t)dim[0] * dim[1] * dim[2];
        w->voxels += bw->voxels;
        for (int c = 0; c < x->nchips; c++) {
            uint64_t f = 0;
            for (int t = 0; t < DP_MAX_THREADS; t++)
                f += x->thr[t].bfrags[(size_t)b * (size_t)x->nchips + (size_t)c];
            if (f > UINT32_MAX) {
                dp_set_err(err, errlen, "volchip: block %d sends %llu fragments to rasterizer chip %d, "
                        "more than the 2^32 - 1 a block's count holds (sample distance %g too small "
                        "for this view)", b, (unsigned long long)f, c, x->rs.d);
                return false;
            }
            bw->frags_per_chip[c] = (uint32_t)f;
            w->fragments += f;
        }
        for (int t = 0; t < DP_MAX_THREADS; t++)
            bw->samples += x->thr[t].bsamples[b];
        w->samples += bw->samples;
    }
    for (int t = 0; t < DP_MAX_THREADS; t++) {
        w->rays += x->thr[t].rays_hit;
        w->terminated_rays += x->thr[t].terminated;
        w->ortho_rays += x->thr[t].ortho_rays;
        w->ortho_refetched += x->thr[t].ortho_refetched;
    }
    w->classified_blocks = x->classified;
    w->fallback_rays = x->fallback;
    return true;
}

/* The pixels a draw visits: the viewport clipped to the drawable. */
void dp_draw_rect(const vx_state *s, int r[4])
{
    int64_t x0 = s->viewport[0], y0 = s->viewport[1];
    int64_t x1 = x0 + s->viewport[2], y1 = y0 + s->viewport[3];
    r[0] = (int)(x0 < 0 ? 0 : x0);
    r[1] = (int)(y0 < 0 ? 0 : y0);
    r[2] = (int)(x1 > s->width ? s->width : x1);
    r[3] = (int)(y1 > s->height ? s->height : y1);
}

/* Fast fragment path for the state, or generic (docs/datapath.md, "Fragment paths"). */
static int choose_mode(const rfb_ops *o, bool generic)
{
    if (generic || o->alpha_test || o->depth_write || !o->blend || !o->zero_noop)
        return DP_M_GENERIC;
    if (!(o->mask[0] && o->mask[1] && o->mask[2] && o->mask[3]))
        return DP_M_GENERIC;
    if (o->depth_test && o->depth_func != VX_LESS && o->depth_func != VX_LEQUAL &&
        o->depth_func != VX_ALWAYS)
        return DP_M_GENERIC;
    if (o->eq == VX_MAX)
        return DP_M_MAX;
    if (o->eq == VX_FUNC_ADD && o->src == VX_ONE_MINUS_DST_ALPHA && o->dst == VX_ONE)
        return DP_M_UNDER;
    if (o->eq == VX_FUNC_ADD && o->src == VX_ONE && o->dst == VX_ONE_MINUS_SRC_ALPHA)
        return DP_M_OVER;
    return DP_M_GENERIC;
}

/* Decode every compressed block once, so a malformed one fails the draw before
** anything is written; also sizes the decode cache. */
static VXenum prepare_decode(dp_ctx *x, char *err, size_t errlen)
{
    const vx_state *s = x->s;
    int ncomp = 0;
    size_t maxraw = 0;
    for (int b = 0; b < x->g.count; b++) {
        int lo[3], dim[3];
        vx_block_extent(&x->g, b, lo, dim);
        size_t raw = vx_format_raw_bytes(s->format, (size_t)dim[0] * dim[1] * dim[2]);
        if (raw > maxraw)
            maxraw = raw;
        if (x->bl->action[b] == VX_RENDER_COMPRESSED)
            ncomp++;
    }
    x->block_raw_max = maxraw;
    if (ncomp == 0)
        return VX_NO_ERROR;
    uint8_t *tmp = malloc(maxraw ? maxraw : 1);
    if (!tmp)
        goto oom;
    for (int b = 0; b < x->g.count; b++) {
        if (x->bl->action[b] != VX_RENDER_COMPRESSED)
            continue;
        int lo[3], dim[3];
        vx_block_extent(&x->g, b, lo, dim);
        const char *why = NULL;
        size_t where = 0;
        if (!vx_codec_decompress(s->format, (size_t)dim[0] * dim[1] * dim[2], x->bl->ptr[b],
                                 (size_t)x->bl->size[b], tmp, &why, &where)) {
            dp_set_err(err, errlen, "volchip: block %d does not decode: %s at byte %zu", b,
                    why ? why : "?", where);
            free(tmp);
            return VX_INVALID_OPERATION;
        }
    }
    free(tmp);
    /* two slabs of the inner loops' blocks, at least a 3x3x3 neighbourhood */
    int nbmax = x->g.nbx * x->g.nby;
    if (x->g.nby * x->g.nbz > nbmax) nbmax = x->g.nby * x->g.nbz;
    if (x->g.nbx * x->g.nbz > nbmax) nbmax = x->g.nbx * x->g.nbz;
    int cap = 2 * nbmax + 27;
    int bycap = (int)(DP_DECODE_BYTES / (maxraw ? maxraw : 1));
    if (cap > bycap) cap = bycap;
    if (cap < 27) cap = 27;
    if (cap > ncomp) cap = ncomp;
    x->ndec = cap;
    x->dec = calloc((size_t)cap, sizeof *x->dec);
    x->decslot = malloc((size_t)x->g.count * sizeof *x->decslot);
    if (!x->dec || !x->decslot)
        goto oom;
    for (int b = 0; b < x->g.count; b++)
        x->decslot[b] = -1;
    for (int i = 0; i < cap; i++) {
        x->dec[i].b = -1;
        x->dec[i].buf = malloc(maxraw);
        if (!x->dec[i].buf)
            goto oom;
    }
    return VX_NO_ERROR;
oom:
    dp_set_err(err, errlen, "volchip: out of memory for decoded blocks");
    return VX_OUT_OF_MEMORY;
}

const dp_options dp_default_options = { DP_PATH_RASTERIZER, 0, NULL, false, false, false, false };

VXenum dp_render_volume(raster_fb *fb, const vx_state *s, const vx_block_list *bl,
                        const dp_precision *p, const dp_options *opt, dp_work *work,
                        char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!fb || !s || !bl || !p) {
        dp_set_err(err, errlen, "volchip: NULL frame buffer, state, block list or precision");
        return VX_INVALID_VALUE;
    }
    const dp_options *o = opt ? opt : &dp_default_options;
    if (!dp_precision_check(p, err, errlen) || !dp_options_valid(o, err, errlen))
        return VX_INVALID_VALUE;
    if (fb->color_bits != (int)p->color_bits || fb->z_bits != (int)p->z_bits) {
        dp_set_err(err, errlen, "volchip: frame buffer has %d colour / %d z bits, precision says"
                " %d / %d", fb->color_bits, fb->z_bits, (int)p->color_bits, (int)p->z_bits);
        return VX_INVALID_VALUE;
    }
    dp_ctx *x = calloc(1, sizeof *x);
    if (!x) {
        dp_set_err(err, errlen, "volchip: out of memory");
        return VX_OUT_OF_MEMORY;
    }
    x->p = *p;
    x->fb = fb;
    x->render = true;
    x->cur.b = -1;
    VXenum e = dp_ctx_init(x, s, bl, o, err, errlen);
    if (e == VX_NO_ERROR && (fb->w != s->width || fb->h != s->height)) {
        dp_set_err(err, errlen, "volchip: frame buffer %dx%d is not the drawable %dx%d", fb->w, fb->h,
                s->width, s->height);
        e = VX_INVALID_VALUE;
    }
    if (e == VX_NO_ERROR)
        e = prepare_decode(x, err, errlen);
    if (e == VX_NO_ERROR && work && !dp_work_reset(work, x->g.count, x->nchips)) {
        dp_set_err(err, errlen, "volchip: out of memory for the work counts");
        e = VX_OUT_OF_MEMORY;
    }
    if (e != VX_NO_ERROR) {
        dp_ctx_free(x);
        free(x);
        return e;
    }
    int rect[4];
    dp_draw_rect(s, rect);
    bool any = x->rs.ok && rect[0] < rect[2] && rect[1] < rect[3];
    if (any) {
        if (!build_tables(x, err, errlen) || !compute_order(x)) {
            e = VX_OUT_OF_MEMORY;
            dp_set_err(err, errlen, "volchip: out of memory for the draw tables");
            goto done;
        }
        x->WS = 1u << p->weight_bits;
        rfb_ops_init(&x->ops, fb, s);
        int tw = rect[2] - rect[0] < DP_TILE ? rect[2] - rect[0] : DP_TILE;
        int th = rect[3] - rect[1] < DP_TILE ? rect[3] - rect[1] : DP_TILE;
        if (o->path == DP_PATH_ACCUMULATION) {
            vx_state sa = *s;
            sa.depth_test = false;
            for (int c = 0; c < 4; c++)
                sa.color_mask[c] = true;
            x->acc = rfb_create(tw, th, fb->color_bits, fb->z_bits, fb->subpixel_bits, NULL, 0);
            x->zfirst = malloc((size_t)tw * (size_t)th * sizeof *x->zfirst);
            if (!x->acc || !x->zfirst) {
                e = VX_OUT_OF_MEMORY;
                dp_set_err(err, errlen, "volchip: out of memory for the accumulation buffer");
                goto done;
            }
            rfb_ops_init(&x->ops_acc, x->acc, &sa);
            x->ops_final = x->ops;
            x->ops_final.alpha_test = false;
            x->ops_final.terminate = false;
            x->mode = choose_mode(&x->ops_acc, o->generic_fragments);
            x->zmode = x->ops_final.depth_test ? DP_Z_TRACK : DP_Z_NONE;
        } else {
            x->mode = choose_mode(&x->ops, o->generic_fragments);
            if (!x->ops.depth_test)
                x->zmode = DP_Z_NONE;
            else if (x->mode == DP_M_GENERIC)
                x->zmode = DP_Z_TEST;
            else
                x->zmode = x->ops.depth_func == VX_ALWAYS ? DP_Z_NONE : DP_Z_TEST;
            x->zle = x->ops.depth_func == VX_LEQUAL ? 1 : 0;
        }
        /* buffers bounded by the blocks in flight */
        int B = x->g.B;
        size_t qcap = (size_t)(B + 1) * (B + 1) * (B + 1);
        size_t rcap = (size_t)(B + 3) * (B + 3) * (B + 3);
        x->cur.q = malloc(qcap * sizeof *x->cur.q);
        if (!x->cur.q || !tile_arrays(x, tw, th))
            goto oom;
        x->nlru = (int)(DP_LRU_BYTES / (qcap * sizeof(uint64_t)));
        if (x->nlru < 1) x->nlru = 1;
        if (x->nlru > DP_LRU_MAX) x->nlru = DP_LRU_MAX;
        for (int i = 0; i < x->nlru; i++) {
            x->lru[i].b = -1;
            x->lru[i].q = malloc(qcap * sizeof *x->lru[i].q);
            if (!x->lru[i].q)
                goto oom;
        }
        for (int t = 0; t < x->nt; t++) {
            x->thr[t].raw = malloc(rcap * sizeof *x->thr[t].raw);
            x->thr[t].idx = malloc(rcap);
            x->thr[t].mrow = malloc((size_t)B + 2);
            x->thr[t].lit_i = malloc(((size_t)B + 2) * sizeof(int));
            x->thr[t].lit_g = malloc(((size_t)B + 2) * 3 * sizeof(double));
            x->thr[t].lit_gm = malloc(((size_t)B + 2) * sizeof(double));
            x->thr[t].lit_e = malloc(((size_t)B + 2) * sizeof(uint64_t));
            x->thr[t].lit_n = malloc(((size_t)B + 2) * 3 * sizeof(int64_t));
            if (!x->thr[t].raw || !x->thr[t].idx || !x->thr[t].mrow || !x->thr[t].lit_i ||
                !x->thr[t].lit_g || !x->thr[t].lit_gm || !x->thr[t].lit_e || !x->thr[t].lit_n)
                goto oom;
        }
        int32_t *defer = malloc((size_t)tw * (size_t)th * sizeof *defer);
        if (!defer)
            goto oom;
        dp_pool_start(x);
        for (int y = rect[1]; y < rect[3] && !x->oom; y += DP_TILE)
            for (int xx = rect[0]; xx < rect[2] && !x->oom; xx += DP_TILE) {
                x->tx0 = xx;
                x->ty0 = y;
                x->tw = rect[2] - xx < DP_TILE ? rect[2] - xx : DP_TILE;
                x->th = rect[3] - y < DP_TILE ? rect[3] - y : DP_TILE;
                x->np = (size_t)x->tw * (size_t)x->th;
                if (x->acc) {       /* the accumulator covers the tile */
                    x->acc->w = x->tw;
                    x->acc->h = x->th;
                }
                tile_chipmap(x);
                render_tile(x, defer);
            }
        pool_stop(x);
        free(defer);
        if (x->oom)
            goto oom;
    }
    if (work && !dp_collect_work(x, work, err, errlen))
        e = VX_INVALID_VALUE;
    goto done;
oom:
    e = VX_OUT_OF_MEMORY;
    dp_set_err(err, errlen, "volchip: out of memory for the block buffers");
done:
    dp_ctx_free(x);
    free(x);
    return e;
}
