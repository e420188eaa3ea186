/*
** chips/texchip.c -- texture RAM as a block cache (see texchip.h).
** Slots are filled in index order and never emptied, so the free ones are a
** suffix. The evictable slots (unpinned, not loading) are kept in an indexed
** min-heap by their policy key (lru: last unpin tick, fifo: load tick; ticks are
** unique) or, for random, counted in a Fenwick tree so the k-th in index order is
** found in O(log slots): the victim is the one a scan of every slot would pick,
** without the scan per miss (a streamed volume misses on every block).
*/
#include "chips/texchip.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/clock.h"
#include "sim/error.h"

#define OFF(f) offsetof(texchip_params, f)

static const cfg_param texchip_param_table[] = {
    { "chips", CFG_U64, CFG_UNIT_NONE, OFF(chips), 2, 1, TEXCHIP_MAX_CHIPS, NULL,
      "texture-mapping chips, each with its own RAM and a copy of every block; paper s5 (2 chips)" },
    { "ram", CFG_U64, CFG_UNIT_BYTES, OFF(ram_bytes), 32.0 * 1024 * 1024, 64.0 * 1024,
      64.0 * 1024 * 1024 * 1024, NULL,
      "texture RAM of all chips together; paper s5: 32 MB" },
    { "copies", CFG_U64, CFG_UNIT_NONE, OFF(copies), 2, 1, TEXCHIP_MAX_CHIPS, NULL,
      "times each block is stored (effective cache = ram / copies); paper s5: stored twice, 16 MB" },
    { "clock", CFG_U64, CFG_UNIT_HZ, OFF(clock_hz), 100e6, 1e6, 10e9, NULL,
      "texture RAM clock; assumption: 100 MHz SDRAM (design default)" },
    { "width", CFG_U64, CFG_UNIT_BITS, OFF(width_bits), 64, 8, 1024, NULL,
      "RAM data path per chip, multiple of 8; assumption: 64 bits (2 x 64-bit x 100 MHz = 1.6 GB/s)" },
    { "policy", CFG_ENUM, CFG_UNIT_NONE, OFF(policy), TEX_LRU, 0, 2, "lru|fifo|random",
      "replacement among unpinned blocks; assumption: lru (patent 5,790,130: least recently used)" },
    { "seed", CFG_U64, CFG_UNIT_NONE, OFF(seed), 1, 0, 4294967295.0, NULL,
      "seed of the random policy (deterministic); assumption" },
};

const cfg_section texchip_section = {
    "texchip", "texture chips and texture RAM, used as the volume block cache",
    texchip_param_table, sizeof texchip_param_table / sizeof texchip_param_table[0],
    sizeof(texchip_params)
};

typedef struct tex_slot {
    const void *tag_ptr;
    int         tag_block;          /* -1: empty */
    int         state;              /* texchip_state */
    uint32_t    pins;
    uint64_t    used, loaded;       /* ticks: last unpin, load */
} tex_slot;

struct texchip {
    sim_kernel     *k;
    texchip_params  p;
    uint64_t        block_bytes, capacity;
    tex_slot       *slot;
    int32_t        *ht;             /* tag -> slot, open addressing; -1 empty */
    uint64_t        ht_mask;
    uint64_t        filled;         /* slots [0, filled) hold a tag, the rest are free */
    /* evictable slots: lru/fifo heap (slot numbers; pos[slot] its place, -1 if
    ** out) or random Fenwick tree (fen[1..capacity]); nev of them */
    int32_t        *heap, *pos, *fen;
    uint64_t        nheap, nev, fen_top;
    uint64_t        tick, rng, pinned;
    sim_clock       clk;
    sim_component   comp[TEXCHIP_MAX_CHIPS];
    sim_time        ram_free[TEXCHIP_MAX_CHIPS];
    sim_time        t0;             /* window start */
    texchip_counts  n;
};

void texchip_params_default(texchip_params *p)
{
    cfg_section_defaults(&texchip_section, p);
}

/* What the table's ranges cannot say: a texture is stored at most once per chip,
** and each chip's RAM port moves whole bytes. */
static bool texchip_relations(const void *params, char *err, size_t errlen)
{
    const texchip_params *p = params;
    if (p->copies > p->chips)
        return sim_errf(err, errlen, "texchip.copies = %llu is more than texchip.chips = %llu",
                        (unsigned long long)p->copies, (unsigned long long)p->chips);
    if (p->width_bits % 8)
        return sim_errf(err, errlen, "texchip.width = %llu bits is not a whole number of bytes",
                        (unsigned long long)p->width_bits);
    return true;
}

bool texchip_params_check(const texchip_params *p, char *err, size_t errlen)
{
    return sim_model_check(&texchip_model, p, err, errlen);
}

uint64_t texchip_slots(const texchip_params *p, uint64_t block_bytes)
{
    if (!block_bytes || !p->copies)
        return 0;
    return p->ram_bytes / p->copies / block_bytes;
}

texchip *texchip_create(sim_kernel *k, const texchip_params *p, uint64_t block_bytes,
                        char *err, size_t errlen)
{
    if (!texchip_params_check(p, err, errlen))
        return NULL;
    uint64_t cap = texchip_slots(p, block_bytes);
    if (cap < TEXCHIP_MIN_SLOTS) {
        /* A command's neighbourhood could never be held at once: say what would do. */
        sim_errf(err, errlen, "texchip.ram = %llu B / texchip.copies = %llu holds %llu blocks of %llu B;"
                 " a block and its 26 neighbours need %d, i.e. texchip.ram >= %llu B",
                 (unsigned long long)p->ram_bytes, (unsigned long long)p->copies,
                 (unsigned long long)cap, (unsigned long long)block_bytes, TEXCHIP_MIN_SLOTS,
                 (unsigned long long)(TEXCHIP_MIN_SLOTS * block_bytes * p->copies));
        return NULL;
    }
    if (cap > (1u << 26)) {
        sim_errf(err, errlen, "texchip: %llu slots is beyond the model's limit of 2^26",
                 (unsigned long long)cap);
        return NULL;
    }
    uint64_t hsize = 1;
    while (hsize < 2 * cap)
        hsize <<= 1;
    texchip *t = calloc(1, sizeof *t);
    if (!t || !(t->slot = calloc((size_t)cap, sizeof *t->slot)) ||
        !(t->ht = malloc(sizeof *t->ht * (size_t)hsize)) ||
        !(t->heap = malloc(sizeof *t->heap * (size_t)cap)) ||
        !(t->pos = malloc(sizeof *t->pos * (size_t)cap)) ||
        !(t->fen = calloc((size_t)cap + 1, sizeof *t->fen))) {
        texchip_destroy(t);
        sim_errf(err, errlen, "texchip: out of memory for %llu slots", (unsigned long long)cap);
        return NULL;
    }
    for (uint64_t i = 0; i < cap; i++)
        t->pos[i] = -1;
    t->fen_top = 1;
    while (t->fen_top * 2 <= cap)
        t->fen_top *= 2;
    t->ht_mask = hsize - 1;
    for (uint64_t i = 0; i < hsize; i++)
        t->ht[i] = -1;
    t->k = k;
    t->p = *p;
    t->block_bytes = block_bytes;
    t->capacity = cap;
    for (uint64_t i = 0; i < cap; i++)
        t->slot[i].tag_block = -1;
    t->rng = p->seed ^ 0x2545f4914f6cdd1dull;
    if (!t->rng)
        t->rng = 0x2545f4914f6cdd1dull;
    sim_clock_init(&t->clk, "texchip", p->clock_hz);
    for (uint64_t c = 0; c < p->chips; c++) {
        char name[32];
        snprintf(name, sizeof name, "texchip%llu", (unsigned long long)c);
        sim_comp_init(&t->comp[c], name, "texture_chip", p->clock_hz);
    }
    return t;
}

void texchip_destroy(texchip *t)
{
    if (!t)
        return;
    free(t->slot);
    free(t->ht);
    free(t->heap);
    free(t->pos);
    free(t->fen);
    free(t);
}

uint64_t texchip_capacity(const texchip *t)
{
    return t->capacity;
}

const texchip_params *texchip_get_params(const texchip *t)
{
    return &t->p;
}

/* ---- the tag table: linear probing, backward-shift deletion (no tombstones) ---- */

static uint64_t tag_hash(texchip_tag g)
{
    uint64_t h = (uint64_t)(uintptr_t)g.ptr * 0x9e3779b97f4a7c15ull ^ (uint64_t)(uint32_t)g.block;
    h ^= h >> 29;
    h *= 0xbf58476d1ce4e5b9ull;
    h ^= h >> 32;
    return h;
}

static bool tag_eq(const tex_slot *s, texchip_tag g)
{
    return s->tag_block == g.block && s->tag_ptr == g.ptr;
}

static long find_slot(const texchip *t, texchip_tag g)
{
    if (g.block < 0)
        return -1;
    for (uint64_t i = tag_hash(g) & t->ht_mask;; i = (i + 1) & t->ht_mask) {
        int32_t v = t->ht[i];
        if (v < 0)
            return -1;
        if (tag_eq(&t->slot[v], g))
            return v;
    }
}

static void ht_insert(texchip *t, long slot)
{
    const tex_slot *s = &t->slot[slot];
    texchip_tag g = { s->tag_ptr, s->tag_block };
    uint64_t i = tag_hash(g) & t->ht_mask;
    while (t->ht[i] >= 0)
        i = (i + 1) & t->ht_mask;
    t->ht[i] = (int32_t)slot;
}

static void ht_erase(texchip *t, long slot)
{
    const tex_slot *s = &t->slot[slot];
    texchip_tag g = { s->tag_ptr, s->tag_block };
    uint64_t p = tag_hash(g) & t->ht_mask;
    while (t->ht[p] != (int32_t)slot) {
        if (t->ht[p] < 0)
            return;
        p = (p + 1) & t->ht_mask;
    }
    t->ht[p] = -1;
    /* Pull later members of the probe run back over the hole. */
    for (uint64_t j = (p + 1) & t->ht_mask; t->ht[j] >= 0; j = (j + 1) & t->ht_mask) {
        const tex_slot *q = &t->slot[t->ht[j]];
        texchip_tag h = { q->tag_ptr, q->tag_block };
        uint64_t home = tag_hash(h) & t->ht_mask;
        bool movable = p <= j ? (home <= p || home > j) : (home <= p && home > j);
        if (movable) {
            t->ht[p] = t->ht[j];
            t->ht[j] = -1;
            p = j;
        }
    }
}

texchip_state texchip_block_state(const texchip *t, texchip_tag tag)
{
    long v = find_slot(t, tag);
    return v < 0 ? TEX_ABSENT : (texchip_state)t->slot[v].state;
}

static bool evictable(const tex_slot *s)
{
    return s->pins == 0 && s->state != TEX_LOADING;
}

/* ---- the evictable set ---- */

static uint64_t ev_key(const texchip *t, int32_t slot)
{
    return t->p.policy == TEX_FIFO ? t->slot[slot].loaded : t->slot[slot].used;
}

static void heap_put(texchip *t, uint64_t at, int32_t slot)
{
    t->heap[at] = slot;
    t->pos[slot] = (int32_t)at;
}

static void heap_up(texchip *t, uint64_t at)
{
    int32_t x = t->heap[at];
    uint64_t k = ev_key(t, x);
    while (at > 0) {
        uint64_t up = (at - 1) / 2;
        if (ev_key(t, t->heap[up]) <= k)
            break;
        heap_put(t, at, t->heap[up]);
        at = up;
    }
    heap_put(t, at, x);
}

static void heap_down(texchip *t, uint64_t at)
{
    int32_t x = t->heap[at];
    uint64_t k = ev_key(t, x);
    for (;;) {
        uint64_t c = 2 * at + 1;
        if (c >= t->nheap)
            break;
        if (c + 1 < t->nheap && ev_key(t, t->heap[c + 1]) < ev_key(t, t->heap[c]))
            c++;
        if (ev_key(t, t->heap[c]) >= k)
            break;
        heap_put(t, at, t->heap[c]);
        at = c;
    }
    heap_put(t, at, x);
}

static void fen_add(texchip *t, int32_t slot, int32_t d)
{
    for (uint64_t i = (uint64_t)slot + 1; i <= t->capacity; i += i & (~i + 1))
        t->fen[i] += d;
}

/* The slot of the k-th (from 0) set entry in index order; k < nev. */
static int32_t fen_select(const texchip *t, uint64_t k)
{
    uint64_t at = 0;
    for (uint64_t step = t->fen_top; step; step /= 2)
        if (at + step <= t->capacity && (uint64_t)t->fen[at + step] <= k) {
            at += step;
            k -= (uint64_t)t->fen[at];
        }
    return (int32_t)at;     /* 1-based position at + 1 is slot at */
}

static bool ev_member(const texchip *t, int32_t slot)
{
    return t->pos[slot] >= 0;
}

/* Bring slot's membership up to date after its pins or state changed (its key
** changes only while it is pinned, i.e. out of the set). */
static void ev_sync(texchip *t, long slot)
{
    int32_t v = (int32_t)slot;
    bool want = t->slot[v].tag_block >= 0 && evictable(&t->slot[v]);
    if (want == ev_member(t, v))
        return;
    if (t->p.policy == TEX_RANDOM) {
        fen_add(t, v, want ? 1 : -1);
        t->pos[v] = want ? 0 : -1;
    } else if (want) {
        heap_put(t, t->nheap++, v);
        heap_up(t, t->nheap - 1);
    } else {
        /* The last entry fills the hole, then settles up or down. */
        uint64_t at = (uint64_t)t->pos[v];
        t->pos[v] = -1;
        if (at != --t->nheap) {
            int32_t last = t->heap[t->nheap];
            heap_put(t, at, last);
            heap_up(t, at);
            heap_down(t, (uint64_t)t->pos[last]);
        }
    }
    if (want)
        t->nev++;
    else
        t->nev--;
}

static uint64_t next_rand(texchip *t)
{
    /* xorshift64*: deterministic from the seed. */
    t->rng ^= t->rng >> 12;
    t->rng ^= t->rng << 25;
    t->rng ^= t->rng >> 27;
    return t->rng * 0x2545f4914f6cdd1dull;
}

/* A free slot if any (the lowest), else the policy's victim among unpinned
** slots; -1 if none. The same choice as scanning every slot in index order:
** lru/fifo the least key (keys are unique), random the k-th evictable. */
static long pick_victim(texchip *t)
{
    if (t->filled < t->capacity)
        return (long)t->filled;
    if (t->nev == 0)
        return -1;
    if (t->p.policy != TEX_RANDOM)
        return t->heap[0];
    return fen_select(t, next_rand(t) % t->nev);
}

static uint64_t evictable_count(const texchip *t, uint64_t need)
{
    uint64_t n = t->capacity - t->filled + t->nev;
    return n < need ? n : need;
}

bool texchip_reserve(texchip *t, const texchip_tag *tags, int n, int *missing, int *nmissing)
{
    return texchip_reserve_slots(t, tags, n, NULL, missing, nmissing);
}

bool texchip_reserve_slots(texchip *t, const texchip_tag *tags, int n, int32_t *slots,
                           int *missing, int *nmissing)
{
    /* All or nothing: a command holds its whole neighbourhood or none of it, so
    ** it is refused once more blocks are absent than slots could be freed (known
    ** at the first one too many: a queue waiting on a full cache asks often).
    ** Blocks it found unpinned are evictable now but are about to be its own, so
    ** they are no room: a miss must never evict a block of the same command. */
    int absent = 0;
    uint64_t own = 0, avail = evictable_count(t, UINT64_MAX);
    for (int i = 0; i < n; i++) {
        /* A guess that holds the tag is its slot (tags are unique in the table). */
        int32_t g = slots ? slots[i] : -1;
        long v = g >= 0 && (uint64_t)g < t->capacity && tags[i].block >= 0 && tag_eq(&t->slot[g], tags[i])
                 ? (long)g : find_slot(t, tags[i]);
        if (slots)
            slots[i] = (int32_t)v;
        if (v >= 0) {
            own += ev_member(t, (int32_t)v);
        } else if (tags[i].block >= 0) {
            missing[absent++] = i;      /* room for n; rewritten below */
            if ((uint64_t)absent > avail)
                break;
        }
    }
    if ((uint64_t)absent + own > avail) {
        t->n.refused++;
        *nmissing = 0;
        return false;
    }
    /* Pin what was found before choosing any victim, so victims come from other
    ** commands' blocks only (lru/fifo: the victims the interleaved order picked
    ** whenever none of them was this command's). */
    for (int i = 0, a = 0; i < n; i++) {
        if (a < absent && missing[a] == i) {
            a++;
            continue;
        }
        if (tags[i].block < 0)
            continue;
        long have = slots ? slots[i] : find_slot(t, tags[i]);
        tex_slot *s = &t->slot[have];
        if (s->pins++ == 0) {
            t->pinned++;
            ev_sync(t, have);
        }
        t->n.hits++;
    }
    int m = 0;
    for (int a = 0; a < absent; a++) {
        int i = missing[a];
        /* A duplicate of a tag inserted just now is a hit on it. */
        long v = m > 0 ? find_slot(t, tags[i]) : -1;
        if (v >= 0) {
            t->slot[v].pins++;
            t->n.hits++;
            if (slots)
                slots[i] = (int32_t)v;
            continue;
        }
        v = pick_victim(t);     /* never -1: the count above left room for every miss */
        if (slots)
            slots[i] = (int32_t)v;
        if (v < 0)
            continue;
        tex_slot *s = &t->slot[v];
        if (s->tag_block >= 0) {
            ht_erase(t, v);
            t->n.evictions++;
        } else {
            t->filled++;
        }
        s->tag_ptr = tags[i].ptr;
        s->tag_block = tags[i].block;
        s->state = TEX_LOADING;
        s->pins = 1;
        ev_sync(t, v);          /* out of the set before its key changes */
        s->loaded = ++t->tick;
        t->pinned++;
        ht_insert(t, v);
        t->n.misses++;
        missing[m++] = i;
    }
    *nmissing = m;
    return true;
}

/* Charge bytes on every chip's RAM from now; returns when the slowest is done. */
static sim_time book(texchip *t, uint64_t bytes_per_chip)
{
    sim_time now = sim_now(t->k), end = now;
    uint64_t wbytes = t->p.width_bits / 8;
    uint64_t cycles = (bytes_per_chip + wbytes - 1) / wbytes;
    sim_time prev = 0, done = 0;
    for (uint64_t c = 0; c < t->p.chips; c++) {
        sim_time start = t->ram_free[c] > now ? t->ram_free[c] : now;
        if (c == 0 || start != prev)        /* the chips' RAMs are mostly in step */
            done = sim_clock_after(&t->clk, start, cycles);
        prev = start;
        t->comp[c].busy_ps += done - start;
        t->comp[c].work_items++;
        t->ram_free[c] = done;
        if (done > end)
            end = done;
    }
    return end;
}

void texchip_loaded(texchip *t, texchip_tag tag, uint64_t bytes)
{
    long v = find_slot(t, tag);
    if (v < 0)
        return;
    tex_slot *s = &t->slot[v];
    if (s->state != TEX_LOADING)
        return;
    s->state = TEX_RESIDENT;
    ev_sync(t, v);
    t->n.loads++;
    t->n.bytes_loaded += bytes;
    /* Every copy is written; the chips share the copies evenly. */
    uint64_t per = (bytes * t->p.copies + t->p.chips - 1) / t->p.chips;
    book(t, per);
}

bool texchip_all_resident(const texchip *t, const texchip_tag *tags, int n)
{
    for (int i = 0; i < n; i++)
        if (texchip_block_state(t, tags[i]) != TEX_RESIDENT)
            return false;
    return true;
}

/* A pinned tag cannot be evicted, so its slot stays its own until released. */
static void unpin(texchip *t, long v)
{
    tex_slot *s = &t->slot[v];
    if (s->pins == 0)
        return;
    s->used = ++t->tick;
    if (--s->pins == 0) {
        t->pinned--;
        ev_sync(t, v);
    }
}

void texchip_release(texchip *t, const texchip_tag *tags, int n)
{
    for (int i = 0; i < n; i++) {
        long v = find_slot(t, tags[i]);
        if (v >= 0)
            unpin(t, v);
    }
}

bool texchip_slots_resident(const texchip *t, const int32_t *slots, int n)
{
    for (int i = 0; i < n; i++)
        if (slots[i] < 0 || (uint64_t)slots[i] >= t->capacity ||
            t->slot[slots[i]].state != TEX_RESIDENT)
            return false;
    return true;
}

void texchip_release_slots(texchip *t, const int32_t *slots, int n)
{
    for (int i = 0; i < n; i++)
        if (slots[i] >= 0 && (uint64_t)slots[i] < t->capacity)
            unpin(t, slots[i]);
}

sim_time texchip_read(texchip *t, uint64_t bytes)
{
    t->n.reads++;
    t->n.bytes_read += bytes;
    return book(t, (bytes + t->p.chips - 1) / t->p.chips);
}

uint64_t texchip_pinned(const texchip *t)
{
    return t->pinned;
}

texchip_counts texchip_get_counts(const texchip *t)
{
    return t->n;
}

double texchip_busy_frac(const texchip *t, sim_time end)
{
    if (end <= t->t0)
        return 0;
    double best = 0;
    for (uint64_t c = 0; c < t->p.chips; c++) {
        double f = (double)t->comp[c].busy_ps / (double)(end - t->t0);
        if (f > best)
            best = f;
    }
    return best > 1 ? 1 : best;
}

void texchip_report(const texchip *t, stats *s, sim_time end)
{
    sim_time span = end > t->t0 ? end - t->t0 : 0;
    for (uint64_t c = 0; c < t->p.chips; c++) {
        sim_component copy = t->comp[c];
        if (copy.busy_ps > span)
            copy.busy_ps = span;
        stats_component(s, "chips.", &copy, span);
    }
    uint64_t resident = 0;
    for (uint64_t i = 0; i < t->capacity; i++)
        if (t->slot[i].state == TEX_RESIDENT)
            resident++;
    const texchip_counts *n = &t->n;
    stats_set_u64(s, "texchip.capacity_blocks", t->capacity, "blocks",
                  "cache slots: texture RAM / copies / block bytes");
    stats_set_u64(s, "texchip.resident_blocks", resident, "blocks", "blocks resident at the end");
    stats_set_u64(s, "texchip.hits", n->hits, "blocks", "block references found in the cache");
    stats_set_u64(s, "texchip.misses", n->misses, "blocks", "block references that had to be loaded");
    stats_set_f64(s, "texchip.miss_rate", n->hits + n->misses ?
                  (double)n->misses / (double)(n->hits + n->misses) : 0, "fraction",
                  "misses / (hits + misses)");
    stats_set_u64(s, "texchip.loads", n->loads, "blocks", "blocks written through the load port");
    stats_set_u64(s, "texchip.bytes_loaded", n->bytes_loaded, "B", "bytes written through the load port");
    stats_set_u64(s, "texchip.evictions", n->evictions, "blocks", "blocks replaced");
    stats_set_u64(s, "texchip.bytes_read", n->bytes_read, "B", "bytes read by the volume chips");
    stats_set_u64(s, "texchip.refused", n->refused, "count",
                  "reservations refused because every slot was pinned");
}

void texchip_reset(texchip *t, sim_time now)
{
    memset(&t->n, 0, sizeof t->n);
    t->t0 = now;
    for (uint64_t c = 0; c < t->p.chips; c++) {
        /* RAM time already booked beyond now belongs to the new window. */
        t->comp[c].busy_ps = t->ram_free[c] > now ? t->ram_free[c] - now : 0;
        t->comp[c].stalled_ps = 0;
        t->comp[c].work_items = 0;
        t->comp[c].since = now;
    }
}

/* ------------------------------------------------------------------ model */

static void texchip_model_reset(void *inst, sim_time now)
{
    texchip_reset(inst, now);
}

/* Before the first volume draw there are no texture chips (their slots depend on
** the block size): only the figure the bottleneck reads is reported, as idle. */
static void texchip_model_report(void *inst, stats *s, sim_time t0, sim_time end)
{
    (void)t0;   /* the chips keep their own window start */
    const texchip *t = inst;
    if (t)
        texchip_report(t, s, end);
    stats_set_f64(s, "texchip.busy_frac_max", t ? texchip_busy_frac(t, end) : 0, "fraction",
                  "busy fraction of the busiest texture chip's RAM");
}

static void texchip_model_utilization(const void *inst, const stats *s, sim_util *out)
{
    (void)inst;
    out->busy = sim_model_stat(s, "texchip.busy_frac_max");
    snprintf(out->cause, sizeof out->cause, "texture RAM (read bandwidth to the volume chips)");
}

const sim_model texchip_model = {
    "texchip", &texchip_section, texchip_relations,
    texchip_model_reset, texchip_model_report, texchip_model_utilization
};
