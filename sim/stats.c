/*
** sim/stats.c -- the statistics registry (see stats.h).
** Entries live in an array in creation order (the order of every output) and
** are found by a hash of their name, since models bump counters per event.
** Names are dotted paths; a name may not be both a value and a group (a prefix
** of another name): the later one is refused so that the JSON nesting is total.
*/
#include "sim/stats.h"

#include "sim/component.h"

#include <cjson/cJSON.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define STATS_NAME_MAX   255
#define STATS_HIST_MAX   (1u << 20)     /* buckets; a histogram is a summary */

typedef enum { ST_U64, ST_F64, ST_STR, ST_HIST } st_kind;

struct stats_hist {
    double    lo, hi;
    size_t    n;
    uint64_t *bucket;
    uint64_t  under, over, count, nan;
    double    sum;
};

typedef struct st_entry {
    char       *name;   /* one allocation: name, then unit and doc (until replaced) */
    st_kind     kind;
    uint64_t    u;
    double      f;
    char       *str;
    stats_hist *h;
    char       *unit;   /* NULL: none */
    char       *doc;
    bool        unit_own, doc_own;  /* allocated apart (replaced by a later set) */
    bool        noted;  /* non-finite value already reported */
} st_entry;

/* Open-addressing string map to size_t, keyed by (bytes, length) with the hash
** kept beside each key. Keys are owned (copied) when own is set; otherwise they
** point into entry names, which live as long as the registry. */
typedef struct st_map {
    const char **key;
    uint32_t    *klen;
    uint64_t    *khash;
    size_t      *val;
    size_t       cap, count;
    bool         own;
} st_map;

struct stats {
    st_entry *e;
    size_t    n, cap;
    st_map    names;        /* name -> index in e (keys: the entries' names) */
    st_map    groups;       /* every proper prefix of a name ("a", "a.b" of "a.b.c") */
    st_map    refused;      /* names already complained about, to say it once (owned keys) */
};

/* ------------------------------------------------------------------ map */

#define FNV_BASIS 1469598103934665603ull
#define FNV_PRIME 1099511628211ull

static uint64_t hash_str(const char *s, size_t len)
{
    uint64_t h = FNV_BASIS;                 /* FNV-1a */
    for (size_t k = 0; k < len; k++) {
        h ^= (unsigned char)s[k];
        h *= FNV_PRIME;
    }
    return h;
}

static char *dup_n(const char *s, size_t n)
{
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

static char *dup_str(const char *s)
{
    return s ? dup_n(s, strlen(s)) : NULL;
}

static size_t map_slot(const st_map *m, const char *key, size_t len, uint64_t h)
{
    size_t i = (size_t)h & (m->cap - 1);
    while (m->key[i] && !(m->khash[i] == h && m->klen[i] == len && memcmp(m->key[i], key, len) == 0))
        i = (i + 1) & (m->cap - 1);
    return i;
}

static bool map_get(const st_map *m, const char *key, size_t len, uint64_t h, size_t *val)
{
    if (m->cap == 0)
        return false;
    size_t i = map_slot(m, key, len, h);
    if (!m->key[i])
        return false;
    if (val)
        *val = m->val[i];
    return true;
}

static bool map_grow(st_map *m)
{
    size_t ncap = m->cap ? m->cap * 2 : 64;
    st_map n = { calloc(ncap, sizeof(char *)), calloc(ncap, sizeof(uint32_t)),
                 calloc(ncap, sizeof(uint64_t)), calloc(ncap, sizeof(size_t)), ncap, m->count, m->own };
    if (!n.key || !n.klen || !n.khash || !n.val) {
        free(n.key);
        free(n.klen);
        free(n.khash);
        free(n.val);
        return false;
    }
    for (size_t k = 0; k < m->cap; k++)
        if (m->key[k]) {
            size_t i = map_slot(&n, m->key[k], m->klen[k], m->khash[k]);
            n.key[i] = m->key[k];
            n.klen[i] = m->klen[k];
            n.khash[i] = m->khash[k];
            n.val[i] = m->val[k];
        }
    free(m->key);
    free(m->klen);
    free(m->khash);
    free(m->val);
    *m = n;
    return true;
}

/* key[0..len) (len < 2^32) with hash h = hash_str(key, len). */
static bool map_put(st_map *m, const char *key, size_t len, uint64_t h, size_t val)
{
    if ((m->count + 1) * 10 > m->cap * 7 && !map_grow(m))
        return false;
    size_t i = map_slot(m, key, len, h);
    if (!m->key[i]) {
        if (m->own && !(key = dup_n(key, len)))
            return false;
        m->key[i] = key;
        m->klen[i] = (uint32_t)len;
        m->khash[i] = h;
        m->count++;
    }
    m->val[i] = val;
    return true;
}

static void map_free(st_map *m)
{
    if (m->own)
        for (size_t k = 0; k < m->cap; k++)
            free((char *)m->key[k]);
    free(m->key);
    free(m->klen);
    free(m->khash);
    free(m->val);
}

/* ------------------------------------------------------------- registry */

stats *stats_create(void)
{
    stats *s = calloc(1, sizeof(stats));
    if (s)
        s->refused.own = true;
    return s;
}

/* Room for a whole report at once: the maps at their final size (load <= 0.7),
** so a registry rebuilt every frame never grows and rehashes on the way. */
static bool map_reserve(st_map *m, size_t n)
{
    while ((n + 1) * 10 > m->cap * 7)
        if (!map_grow(m))
            return false;
    return true;
}

stats *stats_create_sized(size_t entries)
{
    stats *s = stats_create();
    if (!s || entries == 0)
        return s;
    if (entries > ((size_t)1 << 24))
        entries = (size_t)1 << 24;
    /* Best effort: without memory the registry simply grows as it goes. */
    st_entry *e = malloc(entries * sizeof *e);
    if (e) {
        s->e = e;
        s->cap = entries;
    }
    map_reserve(&s->names, entries);
    map_reserve(&s->groups, entries / 2);
    return s;
}

void stats_destroy(stats *s)
{
    if (!s)
        return;
    for (size_t k = 0; k < s->n; k++) {
        st_entry *e = &s->e[k];
        free(e->name);
        free(e->str);
        if (e->unit_own)
            free(e->unit);
        if (e->doc_own)
            free(e->doc);
        if (e->h)
            free(e->h->bucket);
        free(e->h);
    }
    free(s->e);
    map_free(&s->names);
    map_free(&s->groups);
    map_free(&s->refused);
    free(s);
}

/* Complain once per name and reason; later uses are dropped silently, since
** models may repeat a bad update per event. */
static void refuse(stats *s, const char *name, const char *why)
{
    size_t ln = strlen(name), lw = strlen(why);
    char *key = malloc(ln + lw + 2);
    if (key) {
        memcpy(key, name, ln);
        key[ln] = '\n';            /* never part of a valid name */
        memcpy(key + ln + 1, why, lw + 1);
        uint64_t h = hash_str(key, ln + lw + 1);
        bool seen = map_get(&s->refused, key, ln + lw + 1, h, NULL);
        if (!seen)
            map_put(&s->refused, key, ln + lw + 1, h, 0);
        free(key);
        if (seen)
            return;
    }
    fprintf(stderr, "stats: \"%s\" refused: %s\n", name, why);
}

static bool valid_name(const char *name)
{
    size_t len = strlen(name), seg = 0;
    if (len == 0 || len > STATS_NAME_MAX)
        return false;
    for (size_t k = 0; k < len; k++) {
        char c = name[k];
        if (c == '.') {
            if (seg == 0)
                return false;
            seg = 0;
        } else if ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_') {
            seg++;
        } else {
            return false;
        }
    }
    return seg > 0;
}

static st_entry *find(const stats *s, const char *name)
{
    size_t i, len;
    if (!s || !name)
        return NULL;
    len = strlen(name);
    if (!map_get(&s->names, name, len, hash_str(name, len), &i))
        return NULL;
    return &s->e[i];
}

/* The entry called name, created as `kind` if new; NULL (with one message)
** when the name is invalid or clashes with a group or value. */
static st_entry *get_or_create(stats *s, const char *name, st_kind kind, const char *unit,
                               const char *doc, bool *created)
{
    *created = false;
    if (!s)
        return NULL;
    if (!name) {
        fprintf(stderr, "stats: NULL name refused\n");
        return NULL;
    }
    /* One FNV-1a pass gives the name's hash and, at each '.', its prefix's
    ** (the hash of a prefix is the running state there). */
    size_t len = strlen(name), ndots = 0;
    uint64_t h = FNV_BASIS, pre[STATS_NAME_MAX / 2 + 1];
    for (size_t k = 0; k < len; k++) {
        if (name[k] == '.' && ndots < sizeof pre / sizeof pre[0])
            pre[ndots++] = h;
        h ^= (unsigned char)name[k];
        h *= FNV_PRIME;
    }
    size_t idx;
    if (map_get(&s->names, name, len, h, &idx))
        return &s->e[idx];
    char why[STATS_NAME_MAX + 128];
    if (!valid_name(name)) {
        refuse(s, name, "names are segments of [a-z0-9_] joined by '.' (at most 255 chars)");
        return NULL;
    }
    /* A valid name has at most 127 dots, so every prefix hash was kept. */
    if (map_get(&s->groups, name, len, h, NULL)) {
        snprintf(why, sizeof why, "already a group of other entries (\"%s.*\"); the first kept", name);
        refuse(s, name, why);
        return NULL;
    }
    for (size_t k = 0, d = 0; k < len; k++)
        if (name[k] == '.' && map_get(&s->names, name, k, pre[d++], NULL)) {
            snprintf(why, sizeof why, "\"%.*s\" is already a value, so it cannot be a group; the first kept",
                     (int)k, name);
            refuse(s, name, why);
            return NULL;
        }
    if (s->n == s->cap) {
        size_t ncap = s->cap ? s->cap * 2 : 32;
        st_entry *ne = realloc(s->e, ncap * sizeof *ne);
        if (!ne)
            return NULL;
        s->e = ne;
        s->cap = ncap;
    }
    /* Name, unit and doc in one allocation: most entries never change them. */
    size_t lu = unit && *unit ? strlen(unit) + 1 : 0, ld = strlen(doc ? doc : "") + 1;
    char *blk = malloc(len + 1 + lu + ld);
    if (!blk)
        return NULL;
    memcpy(blk, name, len + 1);
    if (lu)
        memcpy(blk + len + 1, unit, lu);
    memcpy(blk + len + 1 + lu, doc ? doc : "", ld);
    st_entry *e = &s->e[s->n];
    memset(e, 0, sizeof *e);
    e->kind = kind;
    e->name = blk;
    e->unit = lu ? blk + len + 1 : NULL;
    e->doc = blk + len + 1 + lu;
    if (!map_put(&s->names, e->name, len, h, s->n)) {
        free(blk);
        return NULL;
    }
    for (size_t k = 0, d = 0; k < len; k++)
        if (name[k] == '.')
            map_put(&s->groups, e->name, k, pre[d++], 0);
    s->n++;
    *created = true;
    return e;
}

/* A later set may fill in a unit or doc the first one lacked, or change them. */
static void update_meta(st_entry *e, const char *unit, const char *doc)
{
    if (unit && *unit && (!e->unit || strcmp(e->unit, unit) != 0)) {
        char *u = dup_str(unit);
        if (u) {
            if (e->unit_own)
                free(e->unit);
            e->unit = u;
            e->unit_own = true;
        }
    }
    if (doc && *doc && strcmp(e->doc, doc) != 0) {
        char *d = dup_str(doc);
        if (d) {
            if (e->doc_own)
                free(e->doc);
            e->doc = d;
            e->doc_own = true;
        }
    }
}

static st_entry *scalar(stats *s, const char *name, st_kind kind, const char *unit, const char *doc)
{
    bool created;
    st_entry *e = get_or_create(s, name, kind, unit, doc, &created);
    if (!e)
        return NULL;
    if (e->kind == ST_HIST) {
        refuse(s, name, "is a histogram, not a scalar");
        return NULL;
    }
    if (!created)
        update_meta(e, unit, doc);
    if (e->kind != kind) {      /* "set" overwrites, type included */
        free(e->str);
        e->str = NULL;
        e->kind = kind;
    }
    return e;
}

void stats_set_u64(stats *s, const char *name, uint64_t v, const char *unit, const char *doc)
{
    st_entry *e = scalar(s, name, ST_U64, unit, doc);
    if (e)
        e->u = v;
}

void stats_set_f64(stats *s, const char *name, double v, const char *unit, const char *doc)
{
    st_entry *e = scalar(s, name, ST_F64, unit, doc);
    if (!e)
        return;
    e->f = v;
    if (!isfinite(v) && !e->noted) {
        e->noted = true;
        fprintf(stderr, "stats: %s = %g is not finite (JSON: null)\n", name, v);
    }
}

void stats_set_str(stats *s, const char *name, const char *v, const char *doc)
{
    st_entry *e = scalar(s, name, ST_STR, NULL, doc);
    if (!e)
        return;
    char *d = dup_str(v ? v : "");
    if (d) {
        free(e->str);
        e->str = d;
    }
}

void stats_add_u64(stats *s, const char *name, uint64_t delta, const char *unit, const char *doc)
{
    bool created;
    st_entry *e = get_or_create(s, name, ST_U64, unit, doc, &created);
    if (!e)
        return;
    if (e->kind != ST_U64) {
        refuse(s, name, "stats_add_u64 on an entry that is not a u64 counter");
        return;
    }
    /* Saturate: a wrapped counter would be a plausible-looking wrong figure. */
    e->u = delta > UINT64_MAX - e->u ? UINT64_MAX : e->u + delta;
}

bool stats_get_f64(const stats *s, const char *name, double *out)
{
    const st_entry *e = find(s, name);
    if (!e || (e->kind != ST_U64 && e->kind != ST_F64))
        return false;
    if (out)
        *out = e->kind == ST_U64 ? (double)e->u : e->f;
    return true;
}

bool stats_get_u64(const stats *s, const char *name, uint64_t *out)
{
    const st_entry *e = find(s, name);
    if (!e || e->kind != ST_U64)
        return false;
    if (out)
        *out = e->u;
    return true;
}

const char *stats_get_str(const stats *s, const char *name)
{
    const st_entry *e = find(s, name);
    return e && e->kind == ST_STR ? e->str : NULL;
}

size_t stats_count(const stats *s)
{
    return s ? s->n : 0;
}

bool stats_entry_at(const stats *s, size_t i, stats_entry_view *out)
{
    if (!s || i >= s->n)
        return false;
    const st_entry *e = &s->e[i];
    static const stats_kind kinds[] = { STATS_U64, STATS_F64, STATS_STR, STATS_HIST };
    out->name = e->name;
    out->unit = e->unit;
    out->doc = e->doc;
    out->kind = kinds[e->kind];
    out->u = e->kind == ST_U64 ? e->u : 0;
    out->f = e->kind == ST_U64 ? (double)e->u : e->kind == ST_F64 ? e->f : 0;
    out->str = e->kind == ST_STR ? e->str : NULL;
    return true;
}

long stats_index_of(const stats *s, const char *name)
{
    const st_entry *e = s && name ? find(s, name) : NULL;
    return e ? (long)(e - s->e) : -1;
}

void stats_component(stats *s, const char *prefix, const struct sim_component *c, uint64_t span_ps)
{
    if (!s || !c)
        return;
    char name[STATS_NAME_MAX + 32];
    int n = snprintf(name, STATS_NAME_MAX + 1, "%s%.*s", prefix ? prefix : "", (int)sizeof c->name, c->name);
    if (n < 0 || n >= STATS_NAME_MAX + 1) {
        fprintf(stderr, "stats: component name \"%s%.*s\" too long\n", prefix ? prefix : "",
                (int)sizeof c->name, c->name);
        return;
    }
    /* Straight from the accounting fields (after sim_comp_finish), so the
    ** registry does not depend on how the component module computes them. */
    double busy = 0, stalled = 0;
    if (span_ps > 0) {
        busy = (double)c->busy_ps / (double)span_ps;
        stalled = (double)c->stalled_ps / (double)span_ps;
    }
    /* The suffixes go after the base in place (it leaves 31 bytes for them). */
    char *sfx = name + n;
    memcpy(sfx, ".busy_frac", sizeof ".busy_frac");
    stats_set_f64(s, name, busy, "fraction", "fraction of the run spent busy");
    memcpy(sfx, ".stalled_frac", sizeof ".stalled_frac");
    stats_set_f64(s, name, stalled, "fraction", "fraction of the run spent stalled (waiting on another part)");
    memcpy(sfx, ".idle_frac", sizeof ".idle_frac");
    stats_set_f64(s, name, 1.0 - busy - stalled, "fraction", "fraction of the run spent idle");
    memcpy(sfx, ".work_items", sizeof ".work_items");
    stats_set_u64(s, name, c->work_items, "count", "transactions completed");
}

/* ----------------------------------------------------------- histograms */

stats_hist *stats_hist_create(stats *s, const char *name, double lo, double hi,
                              size_t nbuckets, const char *unit, const char *doc)
{
    if (!s)
        return NULL;
    if (!isfinite(lo) || !isfinite(hi) || !(lo < hi) || nbuckets == 0 || nbuckets > STATS_HIST_MAX) {
        fprintf(stderr, "stats: histogram \"%s\" refused: needs finite lo < hi and 1..%u buckets "
                "(got %g, %g, %zu)\n", name ? name : "(null)", STATS_HIST_MAX, lo, hi, nbuckets);
        return NULL;
    }
    bool created;
    st_entry *e = get_or_create(s, name, ST_HIST, unit, doc, &created);
    if (!e)
        return NULL;
    if (!created) {
        /* Asking again for the same histogram is harmless; anything else is a clash. */
        if (e->kind == ST_HIST && e->h->lo == lo && e->h->hi == hi && e->h->n == nbuckets)
            return e->h;
        refuse(s, name, "already exists with another kind or shape");
        return NULL;
    }
    stats_hist *h = calloc(1, sizeof *h);
    uint64_t *b = calloc(nbuckets, sizeof *b);
    if (!h || !b) {
        free(h);
        free(b);
        return NULL;    /* the entry stays, empty: output shows it as null */
    }
    h->lo = lo;
    h->hi = hi;
    h->n = nbuckets;
    h->bucket = b;
    e->h = h;
    return h;
}

/* Lower edge of bucket i, computed one way everywhere so edges are exact. */
static double hist_edge(const stats_hist *h, size_t i)
{
    if (i >= h->n)
        return h->hi;
    return h->lo + (h->hi - h->lo) * (double)i / (double)h->n;
}

void stats_hist_add(stats_hist *h, double v)
{
    if (!h)
        return;
    if (isnan(v)) {
        h->nan++;       /* not a sample: keeps count and mean meaningful */
        return;
    }
    h->count++;
    h->sum += v;
    if (v < h->lo) {
        h->under++;
        return;
    }
    if (v >= h->hi) {
        h->over++;
        return;
    }
    double x = (v - h->lo) / (h->hi - h->lo) * (double)h->n;
    size_t i = x < (double)h->n ? (size_t)x : h->n - 1;
    /* Rounding may put a value on an edge one bucket off: settle by the edges. */
    while (i > 0 && v < hist_edge(h, i))
        i--;
    while (i + 1 < h->n && v >= hist_edge(h, i + 1))
        i++;
    h->bucket[i]++;
}

/* ------------------------------------------------------------- printing */

/* Integers exactly; fractions to 3 decimals; big values with an SI prefix. */
static void human_f64(double v, char *buf, size_t len)
{
    static const char *const si[] = { "k", "M", "G", "T", "P", "E" };
    double a = fabs(v);
    if (isnan(v))
        snprintf(buf, len, "nan");
    else if (isinf(v))
        snprintf(buf, len, "%s", v < 0 ? "-inf" : "inf");
    else if (v == 0)
        snprintf(buf, len, "0");
    else if (a >= 1e21 || a < 1e-3)
        snprintf(buf, len, "%.3e", v);
    else if (a >= 1e6) {
        int k = 0;
        double m = v / 1e3;
        while (fabs(m) >= 999.95 && k < 5) {
            m /= 1e3;
            k++;
        }
        snprintf(buf, len, "%.1f %s", m, si[k]);
    } else if (v == floor(v))
        snprintf(buf, len, "%.0f", v);      /* a whole number stays whole */
    else if (a >= 1e3)
        snprintf(buf, len, "%.1f", v);
    else
        snprintf(buf, len, "%.3f", v);
}

static void table_value(const st_entry *e, char *buf, size_t len)
{
    switch (e->kind) {
    case ST_U64:
        snprintf(buf, len, "%" PRIu64, e->u);
        break;
    case ST_F64:
        human_f64(e->f, buf, len);
        break;
    case ST_STR: {
        /* One row per entry: show line breaks as \n, other controls as '?'. */
        size_t o = 0;
        for (const char *p = e->str ? e->str : ""; *p && o + 3 < len; p++) {
            if (*p == '\n') {
                buf[o++] = '\\';
                buf[o++] = 'n';
            } else {
                buf[o++] = (unsigned char)*p < 0x20 ? '?' : *p;
            }
        }
        buf[o] = '\0';
        break;
    }
    case ST_HIST:
        snprintf(buf, len, "n=%" PRIu64, e->h ? e->h->count : 0);
        break;
    }
}

/* Group of a name: its first segment, or "" for a one-segment name. */
static size_t group_len(const char *name)
{
    const char *dot = strchr(name, '.');
    return dot ? (size_t)(dot - name) : 0;
}

void stats_print_table(const stats *s, FILE *out)
{
    if (!s || !out)
        return;
    int wname = 4, wval = 5, wunit = 4;
    char val[320];
    for (size_t k = 0; k < s->n; k++) {
        const st_entry *e = &s->e[k];
        size_t g = group_len(e->name);
        int nl = (int)strlen(e->name + (g ? g + 1 : 0)) + 2;
        table_value(e, val, sizeof val);
        int vl = (int)strlen(val);
        if (nl > wname)
            wname = nl;
        if (vl > wval && vl <= 24)      /* long strings overflow rather than widen */
            wval = vl;
        if (e->unit && (int)strlen(e->unit) > wunit)
            wunit = (int)strlen(e->unit);
    }
    fprintf(out, "%-*s  %*s  %-*s  %s\n", wname, "name", wval, "value", wunit, "unit", "meaning");
    bool *done = calloc(s->n ? s->n : 1, sizeof *done);
    if (!done)
        return;
    /* Groups in order of first appearance, entries in creation order within. */
    for (size_t k = 0; k < s->n; k++) {
        if (done[k])
            continue;
        const char *gname = s->e[k].name;
        size_t g = group_len(gname);
        if (g)
            fprintf(out, "%.*s\n", (int)g, gname);
        for (size_t j = k; j < s->n; j++) {
            const st_entry *e = &s->e[j];
            if (done[j] || group_len(e->name) != g || strncmp(e->name, gname, g) != 0)
                continue;
            done[j] = true;
            table_value(e, val, sizeof val);
            const char *shown = e->name + (g ? g + 1 : 0);
            fprintf(out, "%s%-*s  %*s  %-*s  ", g ? "  " : "", wname - (g ? 2 : 0), shown,
                    e->kind == ST_STR ? -wval : wval, val, wunit, e->unit ? e->unit : "");
            for (const char *d = e->doc; *d; d++)
                fputc((unsigned char)*d < 0x20 ? ' ' : *d, out);
            fputc('\n', out);
            if (e->kind == ST_HIST && e->h) {
                const stats_hist *h = e->h;
                char lo[32], hi[32], mean[32];
                human_f64(h->lo, lo, sizeof lo);
                human_f64(h->hi, hi, sizeof hi);
                human_f64(h->count ? h->sum / (double)h->count : NAN, mean, sizeof mean);
                fprintf(out, "%*s[%s, %s) in %zu: under %" PRIu64 " |", g ? 4 : 2, "", lo, hi, h->n, h->under);
                for (size_t b = 0; b < h->n && b < 64; b++)
                    fprintf(out, " %" PRIu64, h->bucket[b]);
                fprintf(out, "%s | over %" PRIu64 ", mean %s\n", h->n > 64 ? " ..." : "", h->over, mean);
            }
        }
    }
    free(done);
}

/* Shortest %g that reads back to the same double. */
static void exact_f64(double v, char *buf, size_t len)
{
    if (isnan(v)) {
        snprintf(buf, len, "nan");
        return;
    }
    if (isinf(v)) {
        snprintf(buf, len, "%s", v < 0 ? "-inf" : "inf");
        return;
    }
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(buf, len, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            return;
    }
}

static cJSON *number_or_null(double v)
{
    return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull();
}

static cJSON *hist_json(const stats_hist *h)
{
    cJSON *o = cJSON_CreateObject(), *b = cJSON_CreateArray();
    if (!o || !b) {
        cJSON_Delete(o);
        cJSON_Delete(b);
        return NULL;
    }
    cJSON_AddItemToObject(o, "lo", cJSON_CreateNumber(h->lo));
    cJSON_AddItemToObject(o, "hi", cJSON_CreateNumber(h->hi));
    for (size_t k = 0; k < h->n; k++)
        cJSON_AddItemToArray(b, cJSON_CreateNumber((double)h->bucket[k]));
    cJSON_AddItemToObject(o, "buckets", b);
    cJSON_AddItemToObject(o, "underflow", cJSON_CreateNumber((double)h->under));
    cJSON_AddItemToObject(o, "overflow", cJSON_CreateNumber((double)h->over));
    cJSON_AddItemToObject(o, "count", cJSON_CreateNumber((double)h->count));
    cJSON_AddItemToObject(o, "mean", h->count ? number_or_null(h->sum / (double)h->count) : cJSON_CreateNull());
    return o;
}

struct cJSON *stats_to_json(const stats *s)
{
    if (!s)
        return NULL;
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return NULL;
    for (size_t k = 0; k < s->n; k++) {
        const st_entry *e = &s->e[k];
        cJSON *parent = root;
        const char *seg = e->name;
        char part[STATS_NAME_MAX + 1];
        /* Walk/create the groups; the creation rule guarantees they are objects. */
        for (const char *dot; (dot = strchr(seg, '.')) != NULL; seg = dot + 1) {
            snprintf(part, sizeof part, "%.*s", (int)(dot - seg), seg);
            cJSON *child = cJSON_GetObjectItemCaseSensitive(parent, part);
            if (!child) {
                child = cJSON_CreateObject();
                if (!child || !cJSON_AddItemToObject(parent, part, child)) {
                    cJSON_Delete(child);
                    cJSON_Delete(root);
                    return NULL;
                }
            }
            parent = child;
        }
        cJSON *item = NULL;
        switch (e->kind) {
        case ST_U64:  item = cJSON_CreateNumber((double)e->u); break;
        case ST_F64:  item = number_or_null(e->f); break;
        case ST_STR:  item = cJSON_CreateString(e->str ? e->str : ""); break;
        case ST_HIST: item = e->h ? hist_json(e->h) : cJSON_CreateNull(); break;
        }
        if (!item || !cJSON_AddItemToObject(parent, seg, item)) {
            cJSON_Delete(item);
            cJSON_Delete(root);
            return NULL;
        }
    }
    return root;
}

/* RFC 4180: a field with a comma, quote or line break is quoted, quotes doubled. */
static void csv_field(const char *s, bool force, FILE *out)
{
    if (!force && !strpbrk(s, ",\"\r\n")) {
        fputs(s, out);
        return;
    }
    fputc('"', out);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', out);
        fputc(*s, out);
    }
    fputc('"', out);
}

static void csv_row(FILE *out, const char *name, const char *suffix, const char *value,
                    bool quote, const char *unit)
{
    fprintf(out, "%s%s,", name, suffix);
    csv_field(value, quote, out);
    fputc(',', out);
    csv_field(unit ? unit : "", false, out);
    fputc('\n', out);
}

void stats_write_csv(const stats *s, FILE *out)
{
    if (!s || !out)
        return;
    fputs("name,value,unit\n", out);
    char v[64], suffix[40];
    for (size_t k = 0; k < s->n; k++) {
        const st_entry *e = &s->e[k];
        switch (e->kind) {
        case ST_U64:
            snprintf(v, sizeof v, "%" PRIu64, e->u);
            csv_row(out, e->name, "", v, false, e->unit);
            break;
        case ST_F64:
            exact_f64(e->f, v, sizeof v);
            csv_row(out, e->name, "", v, false, e->unit);
            break;
        case ST_STR:
            csv_row(out, e->name, "", e->str ? e->str : "", true, NULL);
            break;
        case ST_HIST: {
            const stats_hist *h = e->h;
            if (!h)
                break;
            snprintf(v, sizeof v, "%" PRIu64, h->count);
            csv_row(out, e->name, ".count", v, false, NULL);
            exact_f64(h->count ? h->sum / (double)h->count : NAN, v, sizeof v);
            csv_row(out, e->name, ".mean", v, false, e->unit);
            snprintf(v, sizeof v, "%" PRIu64, h->under);
            csv_row(out, e->name, ".underflow", v, false, NULL);
            snprintf(v, sizeof v, "%" PRIu64, h->over);
            csv_row(out, e->name, ".overflow", v, false, NULL);
            for (size_t b = 0; b < h->n; b++) {
                snprintf(suffix, sizeof suffix, ".bucket%zu", b);
                snprintf(v, sizeof v, "%" PRIu64, h->bucket[b]);
                csv_row(out, e->name, suffix, v, false, NULL);
            }
            break;
        }
        }
    }
}
