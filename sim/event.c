/*
** sim/event.c -- the discrete-event kernel.
**
** The pending set is a radix queue over time, which suits a simulator because
** time never runs backwards: nothing is ever scheduled before `now`.
**
**   front    every pending entry with time <= `last`, ordered exactly by
**            (time, priority, sequence): the last bucket poured in, sorted,
**            plus a small 4-ary min-heap for anything else;
**   buckets  every entry with time > `last`, filed by the highest base-256
**            digit in which its time differs from `last` (the level) and by the
**            value of that digit: 8 levels x 256 unsorted buckets, with a bitmap
**            of the non-empty buckets of each level.
**
** Every bucket entry is later than every front entry, and a lower (level,
** digit) bucket holds only earlier times than a higher one. When the front runs
** dry, the earliest bucket is either poured into the front whole (when small;
** `last` becomes its latest time) or split one level down (`last` becomes the
** start of its time range). Either way no other bucket changes, and an entry
** moves at most once per level -- two or three moves per event in practice --
** instead of costing log n dependent cache misses in a heap. Exact ordering is
** needed only inside the front, where ties in time are broken by priority and
** then by insertion order.
**
** Bucket storage is a pool of fixed chunks reused LIFO, so a bucket being split
** hands its chunks, still in cache, straight to the buckets it fills; and all
** allocation happens before any entry moves, so running out of memory never
** leaves the queue half rearranged.
**
** Events live in a slab of records (handler, context, argument, sequence)
** reused LIFO. Cancel and reschedule are lazy: the record stops claiming its
** queue entry (by sequence number, 64 bits, never reused), the entry becomes
** garbage and is dropped when it reaches the front; once garbage outnumbers the
** live events it is filtered out in place. Ids are generation << 32 | slot+1; a
** slot's generation advances whenever it is freed, so a stale id never matches,
** and a slot whose generation would wrap is retired instead of reused.
*/
#include "sim/event.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EV_BITS        8                /* bits per radix digit */
#define EV_NB          (1 << EV_BITS)   /* buckets per level */
#define EV_LEVELS      (64 / EV_BITS)
#define EV_WORDS       (EV_NB / 64)     /* bitmap words per level */
#define EV_CHUNK       16               /* entries per chunk */
#define EV_POUR_LEVEL  2                /* pour only buckets spanning <= 2^16 ps ... */
#define EV_POUR_MAX    64               /* ... and holding at most this many entries */
#define EV_MIN_GARBAGE 1024             /* below this, never bother filtering */
#define EV_NIL         UINT32_MAX

typedef struct ev_ent {
    sim_time time;
    uint64_t seq;                       /* insertion order: unique, never reused */
    uint32_t slot;
    int32_t  prio;
} ev_ent;

typedef struct ev_chunk {
    ev_ent   e[EV_CHUNK];
    uint32_t next;                      /* older chunk of the bucket, or free-list link */
} ev_chunk;

typedef struct ev_bucket {
    ev_ent  *tail, *end;                /* free space in the head chunk; equal when full or empty */
    uint32_t head;                      /* newest chunk (the only partial one); EV_NIL when empty */
    uint32_t count;                     /* entries in the bucket */
} ev_bucket;

typedef struct ev_rec {
    sim_handler fn;                     /* NULL: slot free or retired */
    void       *ctx;
    uint64_t    arg;                    /* free-list link while the slot is free */
    uint64_t    seq;                    /* the queue entry this event owns */
    uint32_t    gen;                    /* high half of the id */
    int32_t     prio;
} ev_rec;

struct sim_kernel {
    ev_ent    *top;                     /* earliest front entry; NULL when the front is empty */
    ev_ent     run[EV_POUR_MAX];        /* front, part 1: a poured bucket, sorted */
    uint32_t   run_pos, run_n;
    ev_ent    *front;                   /* front, part 2: a 4-ary heap of the rest */
    size_t     nfront, front_cap;
    sim_time   last;                    /* front: time <= last; buckets: time > last */
    uint32_t   levels;                  /* levels with a non-empty bucket */
    uint64_t   occ[EV_LEVELS][EV_WORDS];  /* non-empty buckets of each level */
    ev_bucket  bucket[EV_LEVELS][EV_NB];
    ev_chunk  *chunk;
    uint32_t   nchunk, chunk_cap, chunk_free, nfree;

    ev_rec    *rec;
    uint32_t   nrec, rec_cap, free_head;

    size_t     live;                    /* pending events */
    size_t     garbage;                 /* queue entries no event owns any more */
    uint64_t   next_seq;
    uint32_t   pour_max, gen_limit;
    size_t     min_garbage;
    uint32_t   fail_alloc;              /* tests: the fail_alloc-th next allocation fails */

    sim_time   now;
    uint64_t   events_run;
    int        in_handler, stop, broken;
    char       err[192];
    char       overflow[192];           /* the first overflow of simulated time, kept */
};


/* ---- errors ------------------------------------------------------------ */

void sim_set_error(sim_kernel *k, const char *fmt, ...)
{
    va_list ap;
    if (!k) return;
    va_start(ap, fmt);
    vsnprintf(k->err, sizeof k->err, fmt, ap);
    va_end(ap);
}

const char *sim_error(const sim_kernel *k)
{
    return k ? k->err : "sim: no kernel";
}

/* The first overflow only: later ones follow from it. */
static void ev_note_overflow(sim_kernel *k, const char *msg)
{
    if (!k->overflow[0])
        snprintf(k->overflow, sizeof k->overflow, "%s", msg);
}

const char *sim_overflow(const sim_kernel *k)
{
    return k ? k->overflow : "";
}

/* Every growth goes through here, so tests can make one fail. */
static void *ev_realloc(sim_kernel *k, void *p, size_t bytes)
{
    if (k->fail_alloc && --k->fail_alloc == 0) return NULL;
    return realloc(p, bytes);
}

/* ---- the front heap -------------------------------------------------- */

static inline int ev_less(const ev_ent *a, const ev_ent *b)
{
    if (a->time != b->time) return a->time < b->time;
    if (a->prio != b->prio) return a->prio < b->prio;
    return a->seq < b->seq;
}

static void ev_retop(sim_kernel *k);

static int ev_front_grow(sim_kernel *k, size_t extra)
{
    size_t ncap = k->front_cap ? k->front_cap : 64;
    while (ncap < k->nfront + extra) {
        if (ncap > ((size_t)1 << 40)) return 0;
        ncap *= 2;
    }
    ev_ent *nf = ev_realloc(k, k->front, ncap * sizeof *nf);
    if (!nf) return 0;
    k->front = nf;
    k->front_cap = ncap;
    ev_retop(k);                        /* top may have pointed into the old heap */
    return 1;
}

static inline int ev_front_reserve(sim_kernel *k, size_t extra)
{
    return k->nfront + extra <= k->front_cap || ev_front_grow(k, extra);
}

/* Caller has reserved room. */
static inline void ev_front_push(sim_kernel *k, const ev_ent *e)
{
    ev_ent *h = k->front;
    size_t i = k->nfront++;
    while (i > 0) {
        size_t p = (i - 1) >> 2;
        if (!ev_less(e, &h[p])) break;
        h[i] = h[p];
        i = p;
    }
    h[i] = *e;
}

static void ev_front_sift_down(ev_ent *h, size_t n, size_t i, ev_ent x)
{
    for (;;) {
        size_t c = 4 * i + 1;
        if (c >= n) break;
        size_t end = c + 4 < n ? c + 4 : n, m = c;
        for (size_t j = c + 1; j < end; j++)
            if (ev_less(&h[j], &h[m])) m = j;
        if (!ev_less(&h[m], &x)) break;
        h[i] = h[m];
        i = m;
    }
    h[i] = x;
}

/* Point k->top at the earlier of the run's next entry and the heap's root. */
static void ev_retop(sim_kernel *k)
{
    if (k->run_pos < k->run_n)
        k->top = k->nfront && ev_less(&k->front[0], &k->run[k->run_pos])
                 ? &k->front[0] : &k->run[k->run_pos];
    else
        k->top = k->nfront ? &k->front[0] : NULL;
}

static inline void ev_heap_pop(sim_kernel *k)
{
    size_t n = --k->nfront;
    if (n > 0) ev_front_sift_down(k->front, n, 0, k->front[n]);
}

/* Remove k->top. */
static inline void ev_front_pop(sim_kernel *k)
{
    if (k->nfront && k->top == k->front)
        ev_heap_pop(k);
    else
        k->run_pos++;
    ev_retop(k);
}

/* Caller has reserved room. */
static inline void ev_front_add(sim_kernel *k, const ev_ent *e)
{
    ev_front_push(k, e);
    ev_retop(k);
}

/* Sort a poured bucket (at most EV_POUR_MAX entries): insertion sort, as
** buckets are small and often nearly in order already. */
static void ev_sort_run(ev_ent *v, uint32_t n)
{
    for (uint32_t i = 1; i < n; i++) {
        ev_ent x = v[i];
        uint32_t j = i;
        while (j > 0 && ev_less(&x, &v[j - 1])) {
            v[j] = v[j - 1];
            j--;
        }
        v[j] = x;
    }
}

/* ---- buckets ------------------------------------------------------------- */

static inline int ev_level_used(const sim_kernel *k, unsigned level)
{
    uint64_t any = 0;
    for (unsigned w = 0; w < EV_WORDS; w++) any |= k->occ[level][w];
    return any != 0;
}

/* Make sure `need` chunks are free. Called before any entry moves. */
static int ev_chunk_grow(sim_kernel *k, uint32_t need)
{
    if (need > UINT32_MAX / 4 - k->nchunk) return 0;
    uint32_t want = k->nchunk + (need - k->nfree);
    if (want > k->chunk_cap) {
        uint32_t ncap = k->chunk_cap ? k->chunk_cap : 64;
        while (ncap < want) ncap *= 2;
        /* Buckets point into the pool: note their fill, move, re-point. */
        uint8_t fill[EV_LEVELS][EV_NB];
        for (unsigned l = 0; l < EV_LEVELS; l++)
            for (unsigned d = 0; d < EV_NB; d++) {
                ev_bucket *b = &k->bucket[l][d];
                fill[l][d] = b->head == EV_NIL ? 0 : (uint8_t)(b->tail - k->chunk[b->head].e);
            }
        ev_chunk *nc = ev_realloc(k, k->chunk, (size_t)ncap * sizeof *nc);
        if (!nc) return 0;
        k->chunk = nc;
        k->chunk_cap = ncap;
        for (unsigned l = 0; l < EV_LEVELS; l++)
            for (unsigned d = 0; d < EV_NB; d++) {
                ev_bucket *b = &k->bucket[l][d];
                if (b->head == EV_NIL) continue;
                b->tail = nc[b->head].e + fill[l][d];
                b->end = nc[b->head].e + EV_CHUNK;
            }
    }
    while (k->nfree < need) {
        uint32_t c = k->nchunk++;
        k->chunk[c].next = k->chunk_free;
        k->chunk_free = c;
        k->nfree++;
    }
    return 1;
}

static inline int ev_chunk_reserve(sim_kernel *k, uint32_t need)
{
    return k->nfree >= need || ev_chunk_grow(k, need);
}

static inline void ev_chunk_release(sim_kernel *k, uint32_t c)
{
    k->chunk[c].next = k->chunk_free;
    k->chunk_free = c;
    k->nfree++;
}

/* Append e to bucket (level, digit); the caller has reserved a chunk. */
static inline void ev_file_at(sim_kernel *k, unsigned level, unsigned digit, const ev_ent *e)
{
    ev_bucket *b = &k->bucket[level][digit];
    if (b->tail == b->end) {
        uint32_t c = k->chunk_free;
        ev_chunk *ch = &k->chunk[c];
        k->chunk_free = ch->next;
        k->nfree--;
        ch->next = b->head;
        b->head = c;
        b->tail = ch->e;
        b->end = ch->e + EV_CHUNK;
        k->occ[level][digit / 64] |= 1ull << (digit % 64);
        k->levels |= 1u << level;
    }
    *b->tail++ = *e;
    b->count++;
}

/* File e (time > last) in its bucket. */
static inline void ev_file(sim_kernel *k, sim_time last, const ev_ent *e)
{
    unsigned level = (unsigned)(63 - __builtin_clzll(e->time ^ last)) / EV_BITS;
    unsigned digit = (unsigned)(e->time >> (EV_BITS * level)) & (EV_NB - 1);
    ev_file_at(k, level, digit, e);
}

/* The front is empty and some bucket is not: bring the earliest bucket
** forward. Returns 0 (having moved nothing) when memory runs out. */
static int ev_advance(sim_kernel *k)
{
    unsigned level = (unsigned)__builtin_ctz(k->levels);
    unsigned w = 0;
    while (!k->occ[level][w]) w++;
    unsigned digit = w * 64 + (unsigned)__builtin_ctzll(k->occ[level][w]);
    ev_bucket *b = &k->bucket[level][digit];
    uint32_t n = b->count;
    int pour = level == 0 || (level <= EV_POUR_LEVEL && n <= k->pour_max);
    int to_run = pour && n <= EV_POUR_MAX;  /* the front is empty, so the run is free */
    /* A split fills at most EV_NB buckets in each lower level, and each takes
    ** at most one chunk beyond its share of the entries. */
    if ((pour && !to_run && !ev_front_reserve(k, n)) ||
        (!pour && !ev_chunk_reserve(k, n / EV_CHUNK + 1 + (n < EV_NB * level ? n : EV_NB * level))))
        return 0;
    k->occ[level][w] &= ~(1ull << (digit % 64));
    if (!ev_level_used(k, level)) k->levels &= ~(1u << level);
    uint32_t c = b->head, cn = (uint32_t)(b->tail - k->chunk[c].e);
    b->head = EV_NIL;
    b->tail = b->end = NULL;
    b->count = 0;

    if (pour) {
        /* Small (or single-time) bucket: pour it into the front whole. */
        sim_time hi = k->last;
        uint32_t m = 0;
        while (c != EV_NIL) {
            ev_chunk *ch = &k->chunk[c];
            for (uint32_t j = 0; j < cn; j++) {
                if (ch->e[j].time > hi) hi = ch->e[j].time;
                __builtin_prefetch(&k->rec[ch->e[j].slot]);     /* wanted when it runs */
                if (to_run)
                    k->run[m++] = ch->e[j];
                else
                    ev_front_push(k, &ch->e[j]);
            }
            uint32_t next = ch->next;
            ev_chunk_release(k, c);
            c = next;
            cn = EV_CHUNK;
        }
        if (to_run) {
            ev_sort_run(k->run, m);
            k->run_pos = 0;
            k->run_n = m;
        }
        k->last = hi;
        ev_retop(k);
        return 1;
    }
    /* Split: re-file relative to the start of the bucket's time range; every
    ** entry lands in a lower level. Entries at exactly the new `last` go to
    ** level-0 bucket (last & 255), which no later time can use and which comes
    ** first; the next advance pours it into the front. */
    unsigned shift = EV_BITS * level;
    sim_time keep = shift + EV_BITS >= 64 ? 0 : ~0ull << (shift + EV_BITS);
    sim_time last = (k->chunk[c].e[0].time & keep) | ((sim_time)digit << shift);
    k->last = last;
    while (c != EV_NIL) {
        ev_chunk *ch = &k->chunk[c];
        for (uint32_t j = 0; j < cn; j++) {
            if (ch->e[j].time != last)
                ev_file(k, last, &ch->e[j]);
            else
                ev_file_at(k, 0, (unsigned)last & (EV_NB - 1), &ch->e[j]);
        }
        uint32_t next = ch->next;
        ev_chunk_release(k, c);
        c = next;
        cn = EV_CHUNK;
    }
    return 1;
}

/* ---- records --------------------------------------------------------- */

static uint32_t ev_slot_grow(sim_kernel *k)
{
    if (k->nrec == k->rec_cap) {
        if (k->rec_cap >= UINT32_MAX / 2) return EV_NIL;
        uint32_t ncap = k->rec_cap ? k->rec_cap * 2 : 256;
        ev_rec *nr = ev_realloc(k, k->rec, (size_t)ncap * sizeof *nr);
        if (!nr) return EV_NIL;
        k->rec = nr;
        k->rec_cap = ncap;
    }
    k->rec[k->nrec].gen = 0;
    return k->nrec++;
}

static inline uint32_t ev_slot_alloc(sim_kernel *k)
{
    uint32_t s = k->free_head;
    if (s == EV_NIL) return ev_slot_grow(k);
    k->free_head = (uint32_t)k->rec[s].arg;
    return s;
}

static inline void ev_slot_free(sim_kernel *k, ev_rec *r, uint32_t s)
{
    r->fn = NULL;
    if (r->gen >= k->gen_limit - 1) {
        r->gen = k->gen_limit;          /* retired: no id can match it again */
        return;
    }
    r->gen++;
    r->arg = k->free_head;
    k->free_head = s;
}

/* The slot of a pending event, or EV_NIL when id is stale or bogus. */
static uint32_t ev_lookup(const sim_kernel *k, sim_event_id id)
{
    uint32_t s1 = (uint32_t)id;
    if (s1 == 0 || s1 > k->nrec) return EV_NIL;
    const ev_rec *r = &k->rec[s1 - 1];
    if (r->fn == NULL || r->gen != (uint32_t)(id >> 32)) return EV_NIL;
    return s1 - 1;
}

static inline int ev_owned(const sim_kernel *k, const ev_ent *e)
{
    const ev_rec *r = &k->rec[e->slot];
    return r->fn != NULL && r->seq == e->seq;
}

/* ---- keeping the front top live ------------------------------------- */

/* Invariant whenever user code runs (handlers included): the front is empty
** only when nothing is pending, and its top is a live event. */
static void ev_settle_slow(sim_kernel *k)
{
    while (!k->broken) {
        if (!k->top) {
            if (k->levels == 0) return;
            if (!ev_advance(k)) {
                k->broken = 1;
                sim_set_error(k, "sim kernel: out of memory moving %zu pending events; "
                              "the queue is unusable", k->live);
            }
            continue;
        }
        if (ev_owned(k, k->top)) return;
        ev_front_pop(k);
        k->garbage--;
    }
}

static inline void ev_settle(sim_kernel *k)
{
    if (k->top ? k->garbage && !ev_owned(k, k->top) : k->levels != 0)
        ev_settle_slow(k);
}

/* Drop garbage from every bucket and the front, in place: no entry changes
** bucket, so nothing is allocated. O(entries), after at least as many cancels. */
static void ev_filter(sim_kernel *k)
{
    for (unsigned l = 0; l < EV_LEVELS; l++) {
      for (unsigned w = 0; w < EV_WORDS; w++) {
        uint64_t occ = k->occ[l][w];
        while (occ) {
            unsigned d = w * 64 + (unsigned)__builtin_ctzll(occ);
            occ &= occ - 1;
            ev_bucket *b = &k->bucket[l][d];
            /* Read and write cursors walk the chain together; writing never
            ** overtakes reading, so nothing unread is overwritten. */
            uint32_t wc = b->head, wp = EV_NIL, wn = 0, count = 0;
            uint32_t rc = b->head, rn = (uint32_t)(b->tail - k->chunk[b->head].e);
            while (rc != EV_NIL) {
                ev_chunk *r = &k->chunk[rc];
                for (uint32_t j = 0; j < rn; j++) {
                    if (!ev_owned(k, &r->e[j])) continue;
                    if (wn == EV_CHUNK) {
                        wp = wc;
                        wc = k->chunk[wc].next;
                        wn = 0;
                    }
                    k->chunk[wc].e[wn++] = r->e[j];
                    count++;
                }
                rc = r->next;
                rn = EV_CHUNK;
            }
            if (count == 0) {
                rc = b->head;
                b->head = EV_NIL;
                b->tail = b->end = NULL;
                k->occ[l][w] &= ~(1ull << (d % 64));
            } else {
                /* Release the chunks past the write cursor, and move the one
                ** partial chunk to the head, where ev_file expects it. */
                rc = k->chunk[wc].next;
                if (wp != EV_NIL) {
                    k->chunk[wp].next = EV_NIL;
                    k->chunk[wc].next = b->head;
                    b->head = wc;
                } else {
                    k->chunk[wc].next = EV_NIL;
                }
                b->tail = k->chunk[b->head].e + wn;
                b->end = k->chunk[b->head].e + EV_CHUNK;
            }
            while (rc != EV_NIL) {
                uint32_t next = k->chunk[rc].next;
                ev_chunk_release(k, rc);
                rc = next;
            }
            b->count = count;
        }
      }
        if (!ev_level_used(k, l)) k->levels &= ~(1u << l);
    }
    uint32_t r = 0;
    for (uint32_t j = k->run_pos; j < k->run_n; j++)
        if (ev_owned(k, &k->run[j])) k->run[r++] = k->run[j];
    k->run_pos = 0;
    k->run_n = r;
    size_t m = 0;
    for (size_t j = 0; j < k->nfront; j++)
        if (ev_owned(k, &k->front[j])) k->front[m++] = k->front[j];
    k->nfront = m;
    for (size_t i = m > 1 ? (m - 2) / 4 + 1 : 0; i-- > 0;)
        ev_front_sift_down(k->front, m, i, k->front[i]);
    ev_retop(k);
    k->garbage = 0;
    ev_settle(k);
}

static void ev_maybe_filter(sim_kernel *k)
{
    if (k->garbage > k->min_garbage && k->garbage > k->live) ev_filter(k);
}

/* Queue an entry for slot s, whose record is filled in. 0 when out of memory. */
static inline __attribute__((always_inline)) int ev_insert(sim_kernel *k, sim_time when, uint32_t s)
{
    const ev_rec *r = &k->rec[s];
    ev_ent e = { when, r->seq, s, r->prio };
    if (when <= k->last) {
        if (!ev_front_reserve(k, 1)) return 0;
        ev_front_add(k, &e);
    } else {
        if (!ev_chunk_reserve(k, 1)) return 0;
        ev_file(k, k->last, &e);
    }
    return 1;
}

/* ---- public API -------------------------------------------------------- */

sim_kernel *sim_create(void)
{
    sim_kernel *k = calloc(1, sizeof *k);
    if (!k) return NULL;
    k->free_head = EV_NIL;
    k->chunk_free = EV_NIL;
    k->pour_max = EV_POUR_MAX;
    k->gen_limit = UINT32_MAX;
    k->min_garbage = EV_MIN_GARBAGE;
    for (unsigned l = 0; l < EV_LEVELS; l++)
        for (unsigned d = 0; d < EV_NB; d++) {
            k->bucket[l][d].head = EV_NIL;
        }
    return k;
}

void sim_destroy(sim_kernel *k)
{
    if (!k) return;
    free(k->chunk);
    free(k->front);
    free(k->rec);
    free(k);
}

void sim_debug_limits(sim_kernel *k, uint32_t pour_max, uint32_t gen_limit, size_t min_garbage)
{
    if (!k) return;
    k->pour_max = pour_max < EV_POUR_MAX ? pour_max : EV_POUR_MAX;
    k->gen_limit = gen_limit >= 2 ? gen_limit : UINT32_MAX;
    k->min_garbage = min_garbage;
}

void sim_debug_fail_alloc(sim_kernel *k, uint32_t after)
{
    if (k) k->fail_alloc = after + 1;
}

/* The body of both schedule calls, inlined into each: with -fPIC one public
** function cannot inline another. */
static inline sim_event_id ev_schedule(sim_kernel *k, sim_time when, int priority,
                                       sim_handler fn, void *ctx, uint64_t arg)
{
    if (k->broken) return 0;
    if (!fn) {
        sim_set_error(k, "sim_schedule: NULL handler (for t=%llu ps)", (unsigned long long)when);
        return 0;
    }
    if (when < k->now) {
        sim_set_error(k, "sim_schedule_at: time %llu ps is before now (%llu ps)",
                      (unsigned long long)when, (unsigned long long)k->now);
        return 0;
    }
    uint32_t s = ev_slot_alloc(k);
    if (s == EV_NIL) {
        sim_set_error(k, "sim_schedule: out of memory for event records (%u in use)", k->nrec);
        return 0;
    }
    ev_rec *r = &k->rec[s];
    r->fn = fn;
    r->ctx = ctx;
    r->arg = arg;
    r->seq = k->next_seq++;
    r->prio = priority;
    if (!ev_insert(k, when, s)) {
        ev_slot_free(k, r, s);
        sim_set_error(k, "sim_schedule: out of memory queueing an event for t=%llu ps",
                      (unsigned long long)when);
        return 0;
    }
    k->live++;
    ev_settle(k);
    return (uint64_t)r->gen << 32 | ((uint64_t)s + 1);
}

sim_event_id sim_schedule_at(sim_kernel *k, sim_time when, int priority,
                             sim_handler fn, void *ctx, uint64_t arg)
{
    return k ? ev_schedule(k, when, priority, fn, ctx, arg) : 0;
}

sim_event_id sim_schedule(sim_kernel *k, sim_time delay, int priority,
                          sim_handler fn, void *ctx, uint64_t arg)
{
    if (!k) return 0;
    if (delay > SIM_TIME_MAX - k->now) {
        sim_set_error(k, "sim_schedule: delay %llu ps from now (%llu ps) overflows simulated time",
                      (unsigned long long)delay, (unsigned long long)k->now);
        ev_note_overflow(k, k->err);
        return 0;
    }
    return ev_schedule(k, k->now + delay, priority, fn, ctx, arg);
}

bool sim_cancel(sim_kernel *k, sim_event_id id)
{
    if (!k || k->broken) return false;
    uint32_t s = ev_lookup(k, id);
    if (s == EV_NIL) return false;
    ev_slot_free(k, &k->rec[s], s);
    k->live--;
    k->garbage++;
    ev_settle(k);
    ev_maybe_filter(k);
    return true;
}

bool sim_reschedule(sim_kernel *k, sim_event_id id, sim_time when)
{
    if (!k || k->broken) return false;
    uint32_t s = ev_lookup(k, id);
    if (s == EV_NIL) return false;
    if (when < k->now) {
        sim_set_error(k, "sim_reschedule: time %llu ps is before now (%llu ps)",
                      (unsigned long long)when, (unsigned long long)k->now);
        return false;
    }
    ev_rec *r = &k->rec[s];
    uint64_t old = r->seq;
    r->seq = k->next_seq++;             /* from here the old entry is garbage */
    k->garbage++;
    if (!ev_insert(k, when, s)) {
        r->seq = old;
        k->garbage--;
        sim_set_error(k, "sim_reschedule: out of memory queueing an event for t=%llu ps",
                      (unsigned long long)when);
        return false;
    }
    ev_settle(k);
    ev_maybe_filter(k);
    return true;
}

sim_time sim_now(const sim_kernel *k)
{
    return k ? k->now : 0;
}

size_t sim_pending(const sim_kernel *k)
{
    return k ? k->live : 0;
}

uint64_t sim_events_run(const sim_kernel *k)
{
    return k ? k->events_run : 0;
}

sim_time sim_next_time(const sim_kernel *k)
{
    if (!k || !k->top) return SIM_TIME_MAX;
    return k->top->time;
}

/* An event ran at the last representable instant: that is where every
** saturated time (a clock, a link, sim_time_from_seconds) ends up, so the run's
** times past it are meaningless. */
static void ev_note_ran_at_max(sim_kernel *k)
{
    char msg[192];
    snprintf(msg, sizeof msg, "an event ran at %llu ps, the end of simulated time (2^64 ps, about"
             " 213 days): a time saturated there", (unsigned long long)SIM_TIME_MAX);
    ev_note_overflow(k, msg);
}

/* Pop and run the front top, which ev_settle keeps live. */
static inline void ev_run_one(sim_kernel *k)
{
    uint32_t s = k->top->slot;
    ev_rec *r = &k->rec[s];
    sim_handler fn = r->fn;
    void *ctx = r->ctx;
    uint64_t arg = r->arg;
    k->now = k->top->time;
    ev_slot_free(k, r, s);              /* it is running: cancelling it now fails */
    k->live--;
    ev_front_pop(k);
    ev_settle(k);                       /* handlers see a settled queue too */
    k->in_handler++;
    fn(k, ctx, arg);
    k->in_handler--;
    k->events_run++;
}

uint64_t sim_run(sim_kernel *k, sim_time until)
{
    if (!k || k->broken) return 0;
    if (k->in_handler) {
        sim_set_error(k, "sim_run: called from inside an event handler");
        return 0;
    }
    uint64_t ran = 0;
    k->stop = 0;
    while (k->top && k->top->time <= until) {
        ev_run_one(k);
        ran++;
        if (k->stop) break;
    }
    k->stop = 0;
    if (ran && k->now == SIM_TIME_MAX)
        ev_note_ran_at_max(k);
    return ran;
}

bool sim_step(sim_kernel *k)
{
    if (!k || k->broken) return false;
    if (k->in_handler) {
        sim_set_error(k, "sim_step: called from inside an event handler");
        return false;
    }
    if (!k->top) return false;
    ev_run_one(k);
    if (k->now == SIM_TIME_MAX)
        ev_note_ran_at_max(k);
    return true;
}

void sim_stop(sim_kernel *k)
{
    if (k && k->in_handler) k->stop = 1;
}
