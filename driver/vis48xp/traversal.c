/*
** driver/vis48xp/traversal.c -- front-to-back block order and its tiles (see traversal.h).
** The centre of projection comes from the inverse of P*MV: column 2 of the
** inverse is the object-space image of clip (0,0,1,0), a point at infinity (the
** view direction) for an orthographic projection, the eye for a perspective one.
*/
#include "driver/vis48xp/traversal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/vx_math.h"

typedef struct axis_key {
    double dist, centre;
    int    index;
} axis_key;

static int cmp_key(const void *pa, const void *pb)
{
    const axis_key *a = pa, *b = pb;
    if (a->dist != b->dist)
        return a->dist < b->dist ? -1 : 1;
    if (a->centre != b->centre)
        return a->centre < b->centre ? -1 : 1;
    return a->index - b->index;
}

static int grid_n(const vx_block_geom *g, int axis)
{
    return axis == 0 ? g->nbx : axis == 1 ? g->nby : g->nbz;
}

/* The block indices of one axis in visiting order. */
static bool axis_sequence(const vx_block_geom *g, int axis, bool persp, int step, double eye,
                          int *seq)
{
    int nb = grid_n(g, axis);
    int nv = axis == 0 ? g->nx : axis == 1 ? g->ny : g->nz;
    if (!persp) {
        for (int i = 0; i < nb; i++)
            seq[i] = step > 0 ? i : nb - 1 - i;
        return true;
    }
    axis_key *k = malloc(sizeof *k * (size_t)nb);
    if (!k)
        return false;
    for (int i = 0; i < nb; i++) {
        /* The block's cells along this axis, in voxel units. */
        double lo = (double)i * g->B - 0.5;
        int top = (i + 1) * g->B < nv ? (i + 1) * g->B : nv;
        double hi = (double)top - 0.5;
        double d = 0;
        if (eye < lo)
            d = lo - eye;
        else if (eye > hi)
            d = eye - hi;
        k[i].dist = d;
        k[i].centre = fabs(0.5 * (lo + hi) - eye);
        k[i].index = i;
    }
    qsort(k, (size_t)nb, sizeof *k, cmp_key);
    for (int i = 0; i < nb; i++)
        seq[i] = k[i].index;
    free(k);
    return true;
}

/* Axes sorted by decreasing |dir|: out[0] is the most view-parallel. */
static void rank_axes(const double dir[3], int out[3])
{
    int r[3] = { 0, 1, 2 };
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (fabs(dir[r[j]]) > fabs(dir[r[i]])) {
                int t = r[i];
                r[i] = r[j];
                r[j] = t;
            }
    memcpy(out, r, sizeof r);
}

void drv_traversal_info_free(drv_traversal_info *info)
{
    if (!info)
        return;
    for (int a = 0; a < 3; a++) {
        free(info->tile_of[a]);
        info->tile_of[a] = NULL;
    }
}

/* ---------------------------------------------------------- tiles and aprons */

/* Is block coordinate c's neighbour c + d (d = -1 or +1) along axis a in another tile? */
static bool cut(const drv_traversal_info *info, int a, int c, int d)
{
    const int *t = info->tile_of[a];
    return t && t[c] != t[c + d];
}

int drv_traversal_neighbours(const drv_traversal_info *info, const vx_block_geom *g, int bi,
                             int *out)
{
    int c[3] = { bi % g->nbx, (bi / g->nbx) % g->nby, bi / g->nbx / g->nby };
    int lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
        int n = grid_n(g, a);
        lo[a] = c[a] > 0 && !cut(info, a, c[a], -1) ? c[a] - 1 : c[a];
        hi[a] = c[a] + 1 < n && !cut(info, a, c[a], 1) ? c[a] + 1 : c[a];
    }
    int n = 0;
    for (int z = lo[2]; z <= hi[2]; z++)
        for (int y = lo[1]; y <= hi[1]; y++)
            for (int x = lo[0]; x <= hi[0]; x++)
                out[n++] = x + g->nbx * (y + g->nby * z);
    return n;
}

uint64_t drv_traversal_apron_voxels(const drv_traversal_info *info, const vx_block_geom *g, int bi)
{
    if (info->ntiles <= 1)
        return 0;
    int c[3] = { bi % g->nbx, (bi / g->nbx) % g->nby, bi / g->nbx / g->nby };
    int nv[3] = { g->nx, g->ny, g->nz };
    /* Per axis, the voxels read in the low neighbour, the block, the high neighbour. */
    int64_t part[3][3];
    bool far[3][3];     /* that part lies in another tile */
    for (int a = 0; a < 3; a++) {
        int64_t b0 = (int64_t)c[a] * g->B, b1 = b0 + g->B < nv[a] ? b0 + g->B : nv[a];
        int64_t r0 = b0 - info->apron_lo, r1 = b1 + info->apron_hi;
        if (r0 < 0)
            r0 = 0;
        if (r1 > nv[a])
            r1 = nv[a];
        part[a][0] = b0 - r0;
        part[a][1] = b1 - b0;
        part[a][2] = r1 - b1;
        far[a][0] = part[a][0] > 0 && cut(info, a, c[a], -1);
        far[a][1] = false;
        far[a][2] = part[a][2] > 0 && cut(info, a, c[a], 1);
    }
    uint64_t v = 0;
    for (int z = 0; z < 3; z++)
        for (int y = 0; y < 3; y++)
            for (int x = 0; x < 3; x++)
                if (far[0][x] || far[1][y] || far[2][z])
                    v += (uint64_t)(part[0][x] * part[1][y] * part[2][z]);
    return v;
}

static uint64_t block_voxels(const vx_block_geom *g, int bi)
{
    int lo[3], dim[3];
    vx_block_extent(g, bi, lo, dim);
    return (uint64_t)dim[0] * (uint64_t)dim[1] * (uint64_t)dim[2];
}

/* ------------------------------------------------------------ the LRU estimate */

uint64_t drv_traversal_lru_fetches(const drv_traversal_info *info, const vx_block_geom *g,
                                   const int *order, const uint8_t *kind, uint64_t capacity,
                                   uint64_t *bytes)
{
    size_t n = (size_t)g->count;
    /* Every block that can be referenced fits: nothing is ever evicted, so the
    ** steady pass fetches nothing (exactly what the walk below would find). */
    uint64_t can = 0;
    for (size_t i = 0; i < n; i++)
        can += !kind || kind[i] != DRV_BLOCK_SKIP;
    if (can <= capacity) {
        if (bytes)
            *bytes = 0;
        return 0;
    }
    int32_t *prev = malloc(sizeof *prev * n), *next = malloc(sizeof *next * n);
    uint8_t *in = calloc(n, 1);
    if (!prev || !next || !in) {
        free(prev);
        free(next);
        free(in);
        return UINT64_MAX;
    }
    int32_t head = -1, tail = -1;       /* head: most recently used */
    uint64_t size = 0, fetches = 0, fbytes = 0;
    int nb[27];
    for (int pass = 0; pass < 2; pass++)
        for (size_t i = 0; i < n; i++) {
            if (kind && kind[order[i]] != DRV_BLOCK_PROCESS)
                continue;
            int k = drv_traversal_neighbours(info, g, order[i], nb);
            for (int j = 0; j < k; j++) {
                int32_t b = nb[j];
                if (kind && kind[b] == DRV_BLOCK_SKIP)
                    continue;
                if (in[b]) {
                    if (b == head)
                        continue;
                    next[prev[b]] = next[b];    /* unlink (b is not the head) */
                    if (next[b] >= 0)
                        prev[next[b]] = prev[b];
                    else
                        tail = prev[b];
                } else {
                    in[b] = 1;
                    size++;
                    if (pass) {
                        fetches++;
                        fbytes += (block_voxels(g, b) + drv_traversal_apron_voxels(info, g, b)) *
                                  info->voxel_bytes;
                    }
                }
                prev[b] = -1;
                next[b] = head;
                if (head >= 0)
                    prev[head] = b;
                head = b;
                if (tail < 0)
                    tail = b;
                if (size > capacity) {          /* evict the least recently used */
                    int32_t v = tail;
                    tail = prev[v];
                    next[tail] = -1;
                    in[v] = 0;
                    size--;
                }
            }
        }
    free(prev);
    free(next);
    free(in);
    if (bytes)
        *bytes = fbytes;
    return fetches;
}

/* ------------------------------------------------------------------ orders */

/* The order of a candidate: tiles (along info's tiled axes), then slow, mid, fast
** inside the tile, each over the axis ranks. */
static void build_order(const drv_traversal_info *info, const vx_block_geom *g, int *const seq[3],
                        int *order)
{
    int ax[3] = { info->slow, info->mid, info->fast };
    int n[3], w[3];
    for (int i = 0; i < 3; i++) {
        n[i] = grid_n(g, ax[i]);
        w[i] = info->tile_w[ax[i]];
    }
    size_t at = 0;
    for (int t0 = 0; t0 * w[0] < n[0]; t0++)
        for (int t1 = 0; t1 * w[1] < n[1]; t1++)
            for (int t2 = 0; t2 * w[2] < n[2]; t2++) {
                int e0 = (t0 + 1) * w[0] < n[0] ? (t0 + 1) * w[0] : n[0];
                int e1 = (t1 + 1) * w[1] < n[1] ? (t1 + 1) * w[1] : n[1];
                int e2 = (t2 + 1) * w[2] < n[2] ? (t2 + 1) * w[2] : n[2];
                for (int i = t0 * w[0]; i < e0; i++)
                    for (int j = t1 * w[1]; j < e1; j++)
                        for (int k = t2 * w[2]; k < e2; k++) {
                            int c[3];
                            c[ax[0]] = seq[ax[0]][i];
                            c[ax[1]] = seq[ax[1]][j];
                            c[ax[2]] = seq[ax[2]][k];
                            order[at++] = c[0] + g->nbx * (c[1] + g->nby * c[2]);
                        }
            }
}

/* Set the tiles of info: w[a] blocks per tile along axis a (by rank; the grid
** when untiled); the slot and capacity follow. False when out of memory. */
static bool set_tiles(drv_traversal_info *info, const vx_block_geom *g, int *const seq[3],
                      const int w[3], uint64_t cache_bytes)
{
    drv_traversal_info_free(info);
    info->ntiles = 1;
    for (int a = 0; a < 3; a++) {
        int n = grid_n(g, a);
        info->tile_w[a] = w[a] < 1 ? 1 : w[a] > n ? n : w[a];
        if (info->tile_w[a] == n)
            continue;
        info->tile_of[a] = malloc(sizeof(int) * (size_t)n);
        if (!info->tile_of[a])
            return false;
        for (int r = 0; r < n; r++)
            info->tile_of[a][seq[a][r]] = r / info->tile_w[a];
        info->ntiles *= (n + info->tile_w[a] - 1) / info->tile_w[a];
    }
    uint64_t most = (uint64_t)g->B * g->B * g->B;     /* a slot holds a whole block */
    for (int bi = 0; info->ntiles > 1 && bi < g->count; bi++) {
        uint64_t v = block_voxels(g, bi) + drv_traversal_apron_voxels(info, g, bi);
        if (v > most)
            most = v;
    }
    info->slot_bytes = most * info->voxel_bytes;
    info->capacity = info->slot_bytes ? cache_bytes / info->slot_bytes : 0;
    return true;
}

/* A three-loop candidate with the given slowest axis (mid, fast by view rank). */
static void set_loops(drv_traversal_info *info, const int rank[3], int slow)
{
    int mid = -1, fast = -1;
    for (int i = 0; i < 3; i++) {
        if (rank[i] == slow)
            continue;
        if (mid < 0)
            mid = rank[i];
        else
            fast = rank[i];
    }
    info->slow = slow;
    info->mid = mid;
    info->fast = fast;
}

/* The tile candidate: the cache candidate's slowest axis (`thin`), tiles along
** the other axis with the most blocks (ties: the more view-parallel), the loops
** inside a tile as `cache` nests them. Untiled when that loads every needed
** block at most once per frame; else every distinct tile width along that axis
** is estimated and the one moving the fewest bytes is taken; when none streams
** once (a cross-section too large even one block wide), k x k tiles across both
** other axes are tried too. False when out of memory. */
static bool choose_tiles(drv_traversal_info *info, const vx_block_geom *g, int *const seq[3],
                         const int rank[3], int thin, uint64_t cache_bytes, const uint8_t *kind,
                         int *order)
{
    int nb[3] = { g->nbx, g->nby, g->nbz };
    set_loops(info, rank, thin);
    int m = nb[info->fast] > nb[info->mid] ? info->fast : info->mid;
    int f = m == info->mid ? info->fast : info->mid;
    uint64_t needed = 0;        /* blocks that may have to be resident */
    for (int bi = 0; bi < g->count; bi++)
        needed += !kind || kind[bi] != DRV_BLOCK_SKIP;
    int best_w[3] = { nb[0], nb[1], nb[2] };
    uint64_t best_bytes = UINT64_MAX, best_fetch = UINT64_MAX;
    bool once = false;
    int tries = 0;
    for (int phase = 0; phase < 3 && !once; phase++) {
        int kmax = phase == 0 ? 1 : phase == 1 ? nb[m] : (nb[m] > nb[f] ? nb[m] : nb[f]);
        int last[2] = { -1, -1 };
        for (int k = phase == 0 ? 1 : 2; k <= kmax && tries < 64; k++) {
            int w[3] = { nb[0], nb[1], nb[2] };
            if (phase >= 1)
                w[m] = (nb[m] + k - 1) / k;
            if (phase == 2)
                w[f] = (nb[f] + k - 1) / k;
            if (w[m] == last[0] && w[f] == last[1])
                continue;       /* the same tiles as k - 1 */
            last[0] = w[m];
            last[1] = w[f];
            tries++;
            if (!set_tiles(info, g, seq, w, cache_bytes))
                return false;
            if (info->capacity < 27)
                continue;
            build_order(info, g, seq, order);
            uint64_t bytes = 0;
            uint64_t fetch = drv_traversal_lru_fetches(info, g, order, kind, info->capacity, &bytes);
            if (fetch == UINT64_MAX)
                return false;
            if (bytes < best_bytes) {
                best_bytes = bytes;
                best_fetch = fetch;
                memcpy(best_w, info->tile_w, sizeof best_w);
            }
            once = once || fetch <= needed;
        }
    }
    if (!set_tiles(info, g, seq, best_w, cache_bytes))
        return false;
    info->fetches = best_fetch;
    info->fetch_bytes = best_bytes;
    return true;
}

/* Estimate an untiled candidate; false when out of memory. */
static bool estimate_loops(drv_traversal_info *info, const vx_block_geom *g, int *const seq[3],
                           uint64_t cache_bytes, const uint8_t *kind, int *order)
{
    int w[3] = { g->nbx, g->nby, g->nbz };
    if (!set_tiles(info, g, seq, w, cache_bytes))
        return false;
    build_order(info, g, seq, order);
    info->fetches = drv_traversal_lru_fetches(info, g, order, kind,
                                              info->capacity > 27 ? info->capacity : 27,
                                              &info->fetch_bytes);
    return info->fetches != UINT64_MAX;
}

/* ---------------------------------------------------------------- the memo */

void drv_traversal_memo_free(drv_traversal_memo *m)
{
    if (!m)
        return;
    free(m->kind);
    free(m->order);
    drv_traversal_info_free(&m->info);
    bool off = m->off;
    uint64_t reuses = m->reuses;
    memset(m, 0, sizeof *m);
    m->off = off;
    m->reuses = reuses;
}

/* Does the memo hold the answer for this orthographic draw? */
static bool memo_matches(const drv_traversal_memo *m, const vx_block_geom *g, const drv_traversal_cfg *cfg,
                         const int step[3], const int rank[3], bool reversed)
{
    if (!m->valid || m->off || m->policy != cfg->policy || m->cache_bytes != cfg->cache_bytes ||
        m->voxel_bytes != cfg->voxel_bytes || m->apron_lo != cfg->apron_lo || m->apron_hi != cfg->apron_hi ||
        m->nx != g->nx || m->ny != g->ny || m->nz != g->nz || m->B != g->B || m->reversed != reversed ||
        m->count != (size_t)g->count || m->has_kind != (cfg->kind != NULL))
        return false;
    for (int a = 0; a < 3; a++)
        if (m->step[a] != step[a] || m->rank[a] != rank[a])
            return false;
    return !cfg->kind || memcmp(m->kind, cfg->kind, m->count) == 0;
}

/* A copy of info's tile arrays (grid_n(g, a) each); false without memory. */
static bool copy_tiles(drv_traversal_info *dst, const drv_traversal_info *src, const vx_block_geom *g)
{
    for (int a = 0; a < 3; a++)
        dst->tile_of[a] = NULL;         /* never the source's: dst is freed on failure */
    for (int a = 0; a < 3; a++) {
        if (!src->tile_of[a])
            continue;
        size_t n = (size_t)grid_n(g, a);
        dst->tile_of[a] = malloc(sizeof(int) * n);
        if (!dst->tile_of[a])
            return false;
        memcpy(dst->tile_of[a], src->tile_of[a], sizeof(int) * n);
    }
    return true;
}

/* Keep this draw's answer (nothing kept without memory: the next draw estimates). */
static void memo_keep(drv_traversal_memo *m, const vx_block_geom *g, const drv_traversal_cfg *cfg,
                      const int step[3], const int rank[3], bool reversed, const int *order,
                      const drv_traversal_info *info)
{
    size_t n = (size_t)g->count;
    m->valid = false;
    drv_traversal_info_free(&m->info);
    if (n > m->order_cap) {
        int *o = realloc(m->order, sizeof *o * n);
        if (!o)
            return;
        m->order = o;
        m->order_cap = n;
    }
    if (cfg->kind && n > m->kind_cap) {
        uint8_t *k = realloc(m->kind, n);
        if (!k)
            return;
        m->kind = k;
        m->kind_cap = n;
    }
    m->info = *info;
    if (!copy_tiles(&m->info, info, g)) {
        drv_traversal_info_free(&m->info);
        return;
    }
    memcpy(m->order, order, sizeof *order * n);
    if (cfg->kind)
        memcpy(m->kind, cfg->kind, n);
    m->policy = cfg->policy;
    m->cache_bytes = cfg->cache_bytes;
    m->voxel_bytes = cfg->voxel_bytes;
    m->apron_lo = cfg->apron_lo;
    m->apron_hi = cfg->apron_hi;
    m->nx = g->nx;
    m->ny = g->ny;
    m->nz = g->nz;
    m->B = g->B;
    memcpy(m->step, step, sizeof m->step);
    memcpy(m->rank, rank, sizeof m->rank);
    m->reversed = reversed;
    m->has_kind = cfg->kind != NULL;
    m->count = n;
    m->valid = true;
}

bool drv_traversal_order(const vx_state *s, const vx_block_geom *g, const drv_traversal_cfg *cfg,
                         int *order, drv_traversal_info *info, char *err, size_t errlen)
{
    drv_traversal_info tmp;
    bool own = !info;
    if (own)
        info = &tmp;
    memset(info, 0, sizeof *info);
    info->ntiles = 1;
    info->chosen = DRV_TRAV_VIEW;
    drv_trav_policy policy = cfg->policy;
    if (policy != DRV_TRAV_AUTO && policy != DRV_TRAV_VIEW && policy != DRV_TRAV_CACHE &&
        policy != DRV_TRAV_TILE) {
        snprintf(err, errlen, "traversal: unknown policy %d (choices " DRV_TRAV_CHOICES ")",
                 (int)policy);
        return false;
    }
    if (cfg->voxel_bytes < 1 || cfg->apron_lo < 0 || cfg->apron_hi < 0 || cfg->apron_lo > g->B ||
        cfg->apron_hi > g->B) {
        snprintf(err, errlen, "traversal: voxel bytes %llu, apron %d/%d voxels out of range"
                 " (>= 1; 0 to the block edge %d)", (unsigned long long)cfg->voxel_bytes,
                 cfg->apron_lo, cfg->apron_hi, g->B);
        return false;
    }
    info->voxel_bytes = cfg->voxel_bytes;
    info->apron_lo = cfg->apron_lo;
    info->apron_hi = cfg->apron_hi;
    info->slot_bytes = (uint64_t)g->B * g->B * g->B * cfg->voxel_bytes;
    info->capacity = cfg->cache_bytes / info->slot_bytes;
    for (int a = 0; a < 3; a++)
        info->tile_w[a] = grid_n(g, a);
    double mvp[16], inv[16];
    vx_mat_mul(mvp, s->projection, s->modelview);
    if (!vx_mat_invert(inv, mvp)) {
        snprintf(err, errlen, "traversal: projection * modelview is singular");
        return false;
    }
    double sp[3] = { s->spacing[0], s->spacing[1], s->spacing[2] };
    double cop[4] = { inv[8], inv[9], inv[10], inv[11] };
    bool persp = !(mvp[3] == 0 && mvp[7] == 0 && mvp[11] == 0) && cop[3] != 0;
    double dir[3];
    double eye[3] = { 0, 0, 0 };
    if (persp) {
        double centre[3] = { 0.5 * (s->nx - 1) * sp[0], 0.5 * (s->ny - 1) * sp[1],
                             0.5 * (s->nz - 1) * sp[2] };
        for (int a = 0; a < 3; a++) {
            double e = cop[a] / cop[3];
            dir[a] = centre[a] - e;
            eye[a] = e / sp[a];                     /* voxel units */
            info->eye_block[a] = (eye[a] + 0.5) / g->B;
        }
    } else {
        /* NDC z grows away from the viewer; the sign of w keeps the orientation. */
        double w = mvp[15] != 0 ? mvp[15] : 1;
        for (int a = 0; a < 3; a++)
            dir[a] = cop[a] * (w > 0 ? 1 : -1);
    }
    double len = vx_len3(dir);
    if (!(len > 0) || !isfinite(len)) {
        dir[0] = 0; dir[1] = 0; dir[2] = 1;
        len = 1;
    }
    for (int a = 0; a < 3; a++)
        info->view_dir[a] = dir[a] / len;
    for (int a = 0; a < 3; a++)
        info->step[a] = persp ? 0 : (dir[a] < 0 ? -1 : 1);
    info->perspective = persp;
    info->reversed = s->ordering == VX_BACK_TO_FRONT;

    int nb[3] = { g->nbx, g->nby, g->nbz };
    int *seq[3] = { NULL, NULL, NULL };
    bool ok = true;
    for (int a = 0; a < 3 && ok; a++) {
        seq[a] = malloc(sizeof(int) * (size_t)nb[a]);
        ok = seq[a] && axis_sequence(g, a, persp, info->step[a], eye[a], seq[a]);
    }

    int rank[3];
    rank_axes(info->view_dir, rank);
    drv_traversal_memo *memo = persp ? NULL : cfg->memo;
    if (memo && memo_matches(memo, g, cfg, info->step, rank, info->reversed)) {
        /* The last draw's answer: the same order and estimates; this view's direction. */
        double vd[3];
        memcpy(vd, info->view_dir, sizeof vd);
        drv_traversal_info kept = memo->info;
        if (copy_tiles(&kept, &memo->info, g)) {
            *info = kept;
            memcpy(info->view_dir, vd, sizeof vd);
            memcpy(order, memo->order, sizeof *order * (size_t)g->count);
            memo->reuses++;
            for (int a = 0; a < 3; a++)
                free(seq[a]);
            if (own)
                drv_traversal_info_free(info);
            return true;
        }
        drv_traversal_info_free(&kept);     /* no memory for the copy: estimate afresh */
        memcpy(info->view_dir, vd, sizeof vd);
    }
    /* The cache candidate: the axis with the most blocks; ties go to the more
    ** view-parallel one. */
    int thin = rank[0];
    for (int i = 1; i < 3; i++)
        if (nb[rank[i]] > nb[thin])
            thin = rank[i];
    drv_trav_policy pick = policy;
    int cw[DRV_TRAV_NPOLICIES][3], cl[DRV_TRAV_NPOLICIES][3];
    uint64_t cf[DRV_TRAV_NPOLICIES];
    for (int p = DRV_TRAV_VIEW; p <= DRV_TRAV_TILE && ok; p++) {
        if (policy != DRV_TRAV_AUTO && p != (int)policy)
            continue;
        if (p == DRV_TRAV_TILE) {
            ok = choose_tiles(info, g, seq, rank, thin, cfg->cache_bytes, cfg->kind, order);
        } else {
            set_loops(info, rank, p == DRV_TRAV_VIEW ? rank[0] : thin);
            ok = estimate_loops(info, g, seq, cfg->cache_bytes, cfg->kind, order);
        }
        info->cost[p] = info->fetch_bytes;
        cf[p] = info->fetches;
        memcpy(cw[p], info->tile_w, sizeof cw[p]);
        cl[p][0] = info->slow;
        cl[p][1] = info->mid;
        cl[p][2] = info->fast;
    }
    if (ok && policy == DRV_TRAV_AUTO) {
        /* The candidate moving the fewest bytes per frame (ties: the first). */
        pick = DRV_TRAV_VIEW;
        for (int p = DRV_TRAV_CACHE; p <= DRV_TRAV_TILE; p++)
            if (info->cost[p] < info->cost[pick])
                pick = (drv_trav_policy)p;
    }
    if (ok) {
        info->chosen = pick;
        info->slow = cl[pick][0];
        info->mid = cl[pick][1];
        info->fast = cl[pick][2];
        ok = set_tiles(info, g, seq, cw[pick], cfg->cache_bytes);
        info->fetches = cf[pick];
        info->fetch_bytes = info->cost[pick];
    }
    if (ok)
        build_order(info, g, seq, order);
    for (int a = 0; a < 3; a++)
        free(seq[a]);
    if (!ok) {
        snprintf(err, errlen, "traversal: out of memory");
        drv_traversal_info_free(info);
        return false;
    }
    size_t n = (size_t)g->count;
    if (info->reversed)
        for (size_t i = 0, j = n - 1; i < j; i++, j--) {
            int t = order[i];
            order[i] = order[j];
            order[j] = t;
        }
    if (memo && !memo->off)
        memo_keep(memo, g, cfg, info->step, rank, info->reversed, order, info);
    if (own)
        drv_traversal_info_free(info);
    return true;
}
