/*
** traces/trace_format.c -- writer and reader of the chunked trace file
** (docs/trace-format.md). Layout, in short:
**   magic "\x89VXT\r\n\x1a\n" | HEAD | (BLOB | CALL | FRAM | unknown)* | INDX | trailer
** chunk = u32 type, u32 flags, u64 length, u32 crc, payload[length]; the crc covers
** the first 16 header bytes and the payload, so a flipped type bit cannot turn a
** chunk into an "unknown" one that a reader would skip in silence.
**
** The reader trusts nothing: every length is checked against what remains of
** the file and against trace_reader_opts' limits before it sizes an allocation,
** and every error message names the offset.
*/
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>
#include "traces/trace_format.h"

static const uint8_t trace_magic[TRACE_MAGIC_BYTES] = { 0x89, 'V', 'X', 'T', '\r', '\n', 0x1a, '\n' };
static const uint8_t trailer_magic[8] = { 'V', 'X', 'T', 'I', 'N', 'D', 'E', 'X' };

enum {
    HEAD_FIXED = 12,                /* u16 major, u16 minor, u32 flags, u32 producer length */
    BODY_PREFIX = 24,               /* BLOB/CALL: u64 first, u32 count, u32 0, u64 raw size */
    INDEX_PREFIX = 40,              /* u64 chunks, frames, records, blobs, raw size */
    INDEX_CHUNK_ENTRY = 48,
    INDEX_FRAME_ENTRY = 32,
    FRAME_PAYLOAD = 48,
    BLOB_ENTRY = 24,                /* u64 hash lo, hash hi, length */
    MIN_RECORD = 6,                 /* op, context, imask, dmask (2), nblobs */
    MAX_PRODUCER = 63,
    MAX_IMAGE_EDGE = 4096
};

#define TRACE_MAX_BLOB      ((uint64_t)1 << 30)     /* one blob, and a chunk body by default */
#define TRACE_MAX_CONTEXT   ((uint64_t)1 << 40)     /* context ids are creation counters */
#define TRACE_ZSTD_RATIO    32768u                  /* zstd cannot expand more: 128 KiB per 4-byte RLE block */

static bool chunk_known(uint32_t type)
{
    return type == TRACE_CHUNK_HEAD || type == TRACE_CHUNK_BLOB || type == TRACE_CHUNK_CALL ||
           type == TRACE_CHUNK_FRAME || type == TRACE_CHUNK_INDEX;
}

static const char *chunk_name(uint32_t type)
{
    switch (type) {
    case TRACE_CHUNK_HEAD:  return "HEAD";
    case TRACE_CHUNK_BLOB:  return "BLOB";
    case TRACE_CHUNK_CALL:  return "CALL";
    case TRACE_CHUNK_FRAME: return "FRAM";
    case TRACE_CHUNK_INDEX: return "INDX";
    default:                return "unknown";
    }
}

/* ---- little-endian fields ---- */

static void put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put32(uint8_t *p, uint32_t v) { for (int k = 0; k < 4; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static void put64(uint8_t *p, uint64_t v) { for (int k = 0; k < 8; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint64_t get64(const uint8_t *p)
{
    return (uint64_t)get32(p) | ((uint64_t)get32(p + 4) << 32);
}

static uint64_t align16(uint64_t v) { return (v + 15) & ~(uint64_t)15; }

/* ---- CRC-32, slice-by-8 (tables built once) ---- */

static uint32_t crc_tab[8][256];
static pthread_once_t crc_once = PTHREAD_ONCE_INIT;

static void crc_init(void)
{
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++)
            c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_tab[0][n] = c;
    }
    for (uint32_t n = 0; n < 256; n++)
        for (int t = 1; t < 8; t++)
            crc_tab[t][n] = (crc_tab[t - 1][n] >> 8) ^ crc_tab[0][crc_tab[t - 1][n] & 0xff];
}

uint32_t trace_crc32(uint32_t crc, const void *data, size_t n)
{
    pthread_once(&crc_once, crc_init);
    const uint8_t *p = data;
    uint32_t c = ~crc;
    while (n >= 8) {
        uint32_t lo = c ^ get32(p), hi = get32(p + 4);
        c = crc_tab[7][lo & 0xff] ^ crc_tab[6][(lo >> 8) & 0xff] ^ crc_tab[5][(lo >> 16) & 0xff] ^
            crc_tab[4][lo >> 24] ^ crc_tab[3][hi & 0xff] ^ crc_tab[2][(hi >> 8) & 0xff] ^
            crc_tab[1][(hi >> 16) & 0xff] ^ crc_tab[0][hi >> 24];
        p += 8;
        n -= 8;
    }
    while (n--)
        c = crc_tab[0][(c ^ *p++) & 0xff] ^ (c >> 8);
    return ~c;
}

/* ---- the content hash: four xxhash-style lanes, two murmur finalisers ---- */

#define H_P1 0x9E3779B185EBCA87ull
#define H_P2 0xC2B2AE3D27D4EB4Full
#define H_P3 0x165667B19E3779F9ull
#define H_P4 0x85EBCA77C2B2AE63ull

static uint64_t rotl64(uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
static uint64_t h_round(uint64_t acc, uint64_t w) { return rotl64(acc + w * H_P2, 31) * H_P1; }

static uint64_t fmix64(uint64_t k)
{
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ull;
    k ^= k >> 33;
    return k;
}

void trace_hash128(const void *data, size_t n, uint64_t out[2])
{
    const uint8_t *p = data;
    uint64_t a = H_P1 + H_P2, b = H_P2, c = 0, d = (uint64_t)0 - H_P1;
    size_t i = 0;
    for (; i + 32 <= n; i += 32) {
        a = h_round(a, get64(p + i));
        b = h_round(b, get64(p + i + 8));
        c = h_round(c, get64(p + i + 16));
        d = h_round(d, get64(p + i + 24));
    }
    for (; i + 8 <= n; i += 8) {
        a = h_round(a, get64(p + i));
        uint64_t t = a; a = b; b = c; c = d; d = t;
    }
    uint64_t tail = 0;
    for (size_t k = 0; i + k < n; k++)
        tail |= (uint64_t)p[i + k] << (8 * k);
    b = h_round(b, tail ^ ((uint64_t)(n - i) << 56));
    uint64_t len = (uint64_t)n;
    uint64_t m = rotl64(a, 1) + rotl64(b, 7) + rotl64(c, 12) + rotl64(d, 18);
    out[0] = fmix64(m ^ (len * H_P3));
    out[1] = fmix64((a ^ rotl64(c, 29)) + (b ^ rotl64(d, 41)) * H_P4 + len + out[0]);
}

/* ---- growable byte buffers ---- */

typedef struct tbuf {
    uint8_t *p;
    size_t   n, cap;
    bool     oom;
} tbuf;

static bool tb_reserve(tbuf *b, size_t extra)
{
    if (b->oom)
        return false;
    if (extra > SIZE_MAX - b->n) {
        b->oom = true;
        return false;
    }
    size_t need = b->n + extra;
    if (need <= b->cap)
        return true;
    size_t cap = b->cap ? b->cap : 256;
    while (cap < need)
        cap = cap > SIZE_MAX / 2 ? need : cap * 2;
    uint8_t *q = realloc(b->p, cap);
    if (!q) {
        b->oom = true;
        return false;
    }
    b->p = q;
    b->cap = cap;
    return true;
}

static void tb_put(tbuf *b, const void *d, size_t n)
{
    if (n && tb_reserve(b, n)) {
        memcpy(b->p + b->n, d, n);
        b->n += n;
    }
}

static void tb_zero(tbuf *b, size_t n)
{
    if (n && tb_reserve(b, n)) {
        memset(b->p + b->n, 0, n);
        b->n += n;
    }
}

static void tb_u8(tbuf *b, uint8_t v) { tb_put(b, &v, 1); }
static void tb_u16(tbuf *b, uint16_t v) { uint8_t t[2]; put16(t, v); tb_put(b, t, 2); }
static void tb_u32(tbuf *b, uint32_t v) { uint8_t t[4]; put32(t, v); tb_put(b, t, 4); }
static void tb_u64(tbuf *b, uint64_t v) { uint8_t t[8]; put64(t, v); tb_put(b, t, 8); }

static void tb_var(tbuf *b, uint64_t v)
{
    uint8_t t[10];
    int k = 0;
    do {
        uint8_t byte = v & 0x7f;
        v >>= 7;
        t[k++] = byte | (v ? 0x80 : 0);
    } while (v);
    tb_put(b, t, (size_t)k);
}

static void tb_free(tbuf *b)
{
    free(b->p);
    memset(b, 0, sizeof *b);
}

/* ======================================================================
** Writer
** ====================================================================== */

typedef struct blob_slot {
    uint64_t h0, h1, len, id;       /* id 0: empty slot */
} blob_slot;

struct trace_writer {
    FILE       *f;
    char        name[256];
    uint64_t    off;                /* bytes written */
    int         level;
    size_t      flush_bytes;
    ZSTD_CCtx  *cctx;
    tbuf        calls;              /* encoded records not yet in a chunk */
    uint64_t    calls_first, calls_n;
    tbuf        btab, bdata;        /* blob table and data not yet in a chunk */
    uint64_t    blobs_first, blobs_n;
    uint64_t    records, blobs, frames;
    blob_slot  *slots;
    size_t      nslots, used;
    tbuf        idx_chunks, idx_frames;
    uint64_t    idx_n;
    tbuf        body, z;            /* chunk assembly */
    bool        failed;
    char        err[320];
};

static bool w_fail(trace_writer *w, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static bool w_fail(trace_writer *w, const char *fmt, ...)
{
    if (!w->failed) {
        int k = snprintf(w->err, sizeof w->err, "%.200s: ", w->name);
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(w->err + k, sizeof w->err - (size_t)k, fmt, ap);
        va_end(ap);
        w->failed = true;
    }
    return false;
}

void trace_writer_opts_default(trace_writer_opts *o)
{
    memset(o, 0, sizeof *o);
    o->level = 3;
    o->producer = "vxsim";
    o->flush_bytes = 4u << 20;
}

static bool w_write(trace_writer *w, const void *p, size_t n)
{
    if (w->failed)
        return false;
    if (n && fwrite(p, 1, n, w->f) != n)
        return w_fail(w, "write failed at offset %" PRIu64 ": %s", w->off, strerror(errno));
    w->off += n;
    return true;
}

/* One chunk: prefix (raw) + body, the body zstd-compressed when that is smaller. */
static bool w_chunk(trace_writer *w, uint32_t type, const uint8_t *prefix, size_t plen,
                    const uint8_t *body, size_t blen, bool compressible,
                    uint64_t first, uint64_t count)
{
    if (w->failed)
        return false;
    uint32_t flags = 0;
    const uint8_t *data = body;
    size_t dlen = blen;
    if (compressible && w->level > 0 && blen > 0) {
        size_t bound = ZSTD_compressBound(blen);
        w->z.n = 0;
        if (!tb_reserve(&w->z, bound))
            return w_fail(w, "out of memory compressing %zu bytes", blen);
        size_t c = ZSTD_compressCCtx(w->cctx, w->z.p, bound, body, blen, w->level);
        if (!ZSTD_isError(c) && c < blen) {
            flags = TRACE_CHUNK_ZSTD;
            data = w->z.p;
            dlen = c;
        }
    }
    uint64_t length = (uint64_t)plen + dlen;
    uint8_t hdr[TRACE_CHUNK_HEADER];
    put32(hdr, type);
    put32(hdr + 4, flags);
    put64(hdr + 8, length);
    uint32_t crc = trace_crc32(0, hdr, 16);
    crc = trace_crc32(crc, prefix, plen);
    crc = trace_crc32(crc, data, dlen);
    put32(hdr + 16, crc);
    uint64_t at = w->off;
    if (!w_write(w, hdr, sizeof hdr) || !w_write(w, prefix, plen) || !w_write(w, data, dlen))
        return false;
    if (type != TRACE_CHUNK_HEAD && type != TRACE_CHUNK_INDEX) {
        tb_u64(&w->idx_chunks, at);
        tb_u32(&w->idx_chunks, type);
        tb_u32(&w->idx_chunks, flags);
        tb_u64(&w->idx_chunks, length);
        tb_u64(&w->idx_chunks, first);
        tb_u64(&w->idx_chunks, count);
        tb_u64(&w->idx_chunks, blen);
        w->idx_n++;
        if (w->idx_chunks.oom)
            return w_fail(w, "out of memory for the index");
    }
    return true;
}

static void body_prefix(uint8_t p[BODY_PREFIX], uint64_t first, uint32_t count, uint64_t raw)
{
    put64(p, first);
    put32(p + 8, count);
    put32(p + 12, 0);
    put64(p + 16, raw);
}

static bool w_flush_blobs(trace_writer *w)
{
    if (w->blobs_n == 0 || w->failed)
        return !w->failed;
    w->body.n = 0;
    tb_put(&w->body, w->btab.p, w->btab.n);
    tb_zero(&w->body, (size_t)(align16(w->btab.n) - w->btab.n));
    tb_put(&w->body, w->bdata.p, w->bdata.n);
    if (w->body.oom)
        return w_fail(w, "out of memory assembling a BLOB chunk");
    uint8_t pre[BODY_PREFIX];
    body_prefix(pre, w->blobs_first, (uint32_t)w->blobs_n, w->body.n);
    bool ok = w_chunk(w, TRACE_CHUNK_BLOB, pre, sizeof pre, w->body.p, w->body.n, true,
                      w->blobs_first, w->blobs_n);
    w->btab.n = w->bdata.n = 0;
    w->blobs_first += w->blobs_n;
    w->blobs_n = 0;
    return ok;
}

static bool w_flush_calls(trace_writer *w)
{
    if (w->calls_n == 0 || w->failed)
        return !w->failed;
    uint8_t pre[BODY_PREFIX];
    body_prefix(pre, w->calls_first, (uint32_t)w->calls_n, w->calls.n);
    bool ok = w_chunk(w, TRACE_CHUNK_CALL, pre, sizeof pre, w->calls.p, w->calls.n, true,
                      w->calls_first, w->calls_n);
    w->calls.n = 0;
    w->calls_first += w->calls_n;
    w->calls_n = 0;
    return ok;
}

trace_writer *trace_writer_create(const char *path, const trace_writer_opts *o,
                                  char *err, size_t errlen)
{
    trace_writer_opts def;
    trace_writer_opts_default(&def);
    if (!o)
        o = &def;
    if (!path || !*path) {
        snprintf(err, errlen, "trace: no output path");
        return NULL;
    }
    if (o->level < 0 || o->level > 19) {
        snprintf(err, errlen, "trace: zstd level %d outside 0..19", o->level);
        return NULL;
    }
    const char *producer = o->producer ? o->producer : "vxsim";
    size_t plen = strlen(producer);
    if (plen > MAX_PRODUCER)
        plen = MAX_PRODUCER;
    trace_writer *w = calloc(1, sizeof *w);
    if (!w) {
        snprintf(err, errlen, "trace: out of memory");
        return NULL;
    }
    snprintf(w->name, sizeof w->name, "%s", path);
    w->level = o->level;
    w->flush_bytes = o->flush_bytes ? o->flush_bytes : (4u << 20);
    w->blobs_first = 1;
    w->nslots = 1024;
    w->slots = calloc(w->nslots, sizeof *w->slots);
    w->cctx = ZSTD_createCCtx();
    w->f = fopen(path, "wb");
    if (!w->slots || !w->cctx || !w->f) {
        snprintf(err, errlen, "%s: cannot create: %s", path, w->f ? "out of memory" : strerror(errno));
        if (w->f)
            fclose(w->f);
        ZSTD_freeCCtx(w->cctx);
        free(w->slots);
        free(w);
        return NULL;
    }
    uint8_t head[HEAD_FIXED + MAX_PRODUCER];
    put16(head, TRACE_VERSION_MAJOR);
    put16(head + 2, TRACE_VERSION_MINOR);
    put32(head + 4, 0);
    put32(head + 8, (uint32_t)plen);
    memcpy(head + HEAD_FIXED, producer, plen);
    if (!w_write(w, trace_magic, sizeof trace_magic) ||
        !w_chunk(w, TRACE_CHUNK_HEAD, head, HEAD_FIXED + plen, NULL, 0, false, 0, 0)) {
        snprintf(err, errlen, "%s", w->err);
        trace_writer_abandon(w);
        return NULL;
    }
    return w;
}

static bool w_slot_grow(trace_writer *w)
{
    size_t n = w->nslots * 2;
    blob_slot *s = calloc(n, sizeof *s);
    if (!s)
        return false;
    for (size_t k = 0; k < w->nslots; k++) {
        if (!w->slots[k].id)
            continue;
        size_t h = (size_t)(w->slots[k].h0 & (n - 1));
        while (s[h].id)
            h = (h + 1) & (n - 1);
        s[h] = w->slots[k];
    }
    free(w->slots);
    w->slots = s;
    w->nslots = n;
    return true;
}

bool trace_writer_blob(trace_writer *w, const void *data, size_t bytes, uint64_t *id)
{
    *id = 0;
    if (w->failed)
        return false;
    if (bytes == 0)
        return true;
    if (!data)
        return w_fail(w, "blob of %zu bytes with no data", bytes);
    if ((uint64_t)bytes > TRACE_MAX_BLOB - 4096)
        return w_fail(w, "a blob of %zu bytes exceeds the %" PRIu64 "-byte limit", bytes,
                      TRACE_MAX_BLOB - 4096);
    uint64_t h[2];
    trace_hash128(data, bytes, h);
    size_t mask = w->nslots - 1, k = (size_t)(h[0] & mask);
    while (w->slots[k].id) {
        blob_slot *s = &w->slots[k];
        if (s->h0 == h[0] && s->h1 == h[1] && s->len == bytes) {
            *id = s->id;
            return true;
        }
        k = (k + 1) & mask;
    }
    if (w->blobs_n && w->bdata.n + bytes > w->flush_bytes && !w_flush_blobs(w))
        return false;
    tb_u64(&w->btab, h[0]);
    tb_u64(&w->btab, h[1]);
    tb_u64(&w->btab, bytes);
    tb_put(&w->bdata, data, bytes);
    tb_zero(&w->bdata, (size_t)(align16(bytes) - bytes));
    if (w->btab.oom || w->bdata.oom)
        return w_fail(w, "out of memory buffering a blob of %zu bytes", bytes);
    w->blobs_n++;
    w->blobs++;
    w->slots[k] = (blob_slot){ h[0], h[1], bytes, w->blobs };
    *id = w->blobs;
    if (++w->used * 2 > w->nslots && !w_slot_grow(w))
        return w_fail(w, "out of memory for the blob table");
    return true;
}

bool trace_writer_record(trace_writer *w, uint32_t op, uint64_t context,
                         const int64_t i[8], const double d[16],
                         const uint64_t *blobs, uint32_t nblobs, uint64_t *index)
{
    if (w->failed)
        return false;
    uint8_t imask = 0;
    uint16_t dmask = 0;
    uint64_t dbits[16];
    for (int k = 0; k < 8; k++)
        if (i && i[k])
            imask |= (uint8_t)(1u << k);
    for (int k = 0; k < 16; k++) {
        dbits[k] = 0;
        if (d)
            memcpy(&dbits[k], &d[k], sizeof dbits[k]);
        if (dbits[k])
            dmask |= (uint16_t)(1u << k);
    }
    tbuf *b = &w->calls;
    tb_var(b, op);
    tb_var(b, context);
    tb_u8(b, imask);
    tb_u16(b, dmask);
    for (int k = 0; k < 8; k++)
        if (imask & (1u << k)) {
            uint64_t u = (uint64_t)i[k];
            tb_var(b, (u << 1) ^ (uint64_t)(i[k] >> 63));   /* zigzag: small negatives stay short */
        }
    for (int k = 0; k < 16; k++)
        if (dmask & (1u << k))
            tb_u64(b, dbits[k]);
    tb_var(b, nblobs);
    for (uint32_t k = 0; k < nblobs; k++) {
        if (blobs[k] > w->blobs)
            return w_fail(w, "record %" PRIu64 " refers to blob %" PRIu64 ", only %" PRIu64 " exist",
                          w->records, blobs[k], w->blobs);
        tb_var(b, blobs[k]);
    }
    if (b->oom)
        return w_fail(w, "out of memory buffering calls");
    if (index)
        *index = w->records;
    w->records++;
    w->calls_n++;
    if (w->calls.n > w->flush_bytes && (!w_flush_blobs(w) || !w_flush_calls(w)))
        return false;
    return true;
}

bool trace_writer_frame(trace_writer *w, uint64_t context, uint64_t image_blob,
                        uint32_t image_w, uint32_t image_h)
{
    if (w->failed)
        return false;
    if (w->records == 0)
        return w_fail(w, "a frame with no records");
    if (image_blob > w->blobs)
        return w_fail(w, "frame image refers to blob %" PRIu64 ", only %" PRIu64 " exist",
                      image_blob, w->blobs);
    if (!w_flush_blobs(w) || !w_flush_calls(w))
        return false;
    uint8_t p[FRAME_PAYLOAD];
    put64(p, w->frames);
    put64(p + 8, w->records - 1);
    put64(p + 16, context);
    put64(p + 24, image_blob);
    put32(p + 32, image_blob ? image_w : 0);
    put32(p + 36, image_blob ? image_h : 0);
    put32(p + 40, image_blob ? 1 : 0);
    put32(p + 44, 0);
    if (!w_chunk(w, TRACE_CHUNK_FRAME, p, sizeof p, NULL, 0, false, 0, 0))
        return false;
    tb_u64(&w->idx_frames, w->records - 1);
    tb_u64(&w->idx_frames, context);
    tb_u64(&w->idx_frames, image_blob);
    tb_u32(&w->idx_frames, image_blob ? image_w : 0);
    tb_u32(&w->idx_frames, image_blob ? image_h : 0);
    if (w->idx_frames.oom)
        return w_fail(w, "out of memory for the index");
    w->frames++;
    if (fflush(w->f) != 0)
        return w_fail(w, "flush failed at offset %" PRIu64 ": %s", w->off, strerror(errno));
    return true;
}

bool trace_writer_extension(trace_writer *w, uint32_t type, uint32_t flags, const void *payload,
                            size_t bytes)
{
    if (w->failed)
        return false;
    if (chunk_known(type))
        return w_fail(w, "extension chunk type 0x%08x is a %s chunk", type, chunk_name(type));
    if (bytes && !payload)
        return w_fail(w, "extension chunk of %zu bytes with no data", bytes);
    /* Pending records go first, so the extension sits where it was written. */
    if (!w_flush_blobs(w) || !w_flush_calls(w))
        return false;
    uint64_t at = w->off;
    uint8_t hdr[TRACE_CHUNK_HEADER];
    put32(hdr, type);
    put32(hdr + 4, flags);
    put64(hdr + 8, bytes);
    put32(hdr + 16, trace_crc32(trace_crc32(0, hdr, 16), payload, bytes));
    if (!w_write(w, hdr, sizeof hdr) || !w_write(w, payload, bytes))
        return false;
    tb_u64(&w->idx_chunks, at);
    tb_u32(&w->idx_chunks, type);
    tb_u32(&w->idx_chunks, flags);
    tb_u64(&w->idx_chunks, bytes);
    tb_u64(&w->idx_chunks, 0);
    tb_u64(&w->idx_chunks, 0);
    tb_u64(&w->idx_chunks, bytes);
    w->idx_n++;
    return w->idx_chunks.oom ? w_fail(w, "out of memory for the index") : true;
}

uint64_t trace_writer_records(const trace_writer *w) { return w->records; }
uint64_t trace_writer_frames(const trace_writer *w) { return w->frames; }
const char *trace_writer_error(const trace_writer *w) { return w->failed ? w->err : ""; }

static void w_free(trace_writer *w)
{
    ZSTD_freeCCtx(w->cctx);
    free(w->slots);
    tb_free(&w->calls);
    tb_free(&w->btab);
    tb_free(&w->bdata);
    tb_free(&w->idx_chunks);
    tb_free(&w->idx_frames);
    tb_free(&w->body);
    tb_free(&w->z);
    free(w);
}

void trace_writer_abandon(trace_writer *w)
{
    if (!w)
        return;
    if (w->f)
        fclose(w->f);
    w_free(w);
}

bool trace_writer_close(trace_writer *w, char *err, size_t errlen)
{
    if (!w)
        return true;
    w_flush_blobs(w);
    w_flush_calls(w);
    if (!w->failed) {
        w->body.n = 0;
        tb_put(&w->body, w->idx_chunks.p, w->idx_chunks.n);
        tb_put(&w->body, w->idx_frames.p, w->idx_frames.n);
        uint8_t pre[INDEX_PREFIX];
        put64(pre, w->idx_n);
        put64(pre + 8, w->frames);
        put64(pre + 16, w->records);
        put64(pre + 24, w->blobs);
        put64(pre + 32, w->body.n);
        uint64_t at = w->off;
        if (w->body.oom)
            w_fail(w, "out of memory assembling the index");
        else if (w_chunk(w, TRACE_CHUNK_INDEX, pre, sizeof pre, w->body.p, w->body.n, true, 0, 0)) {
            uint8_t t[TRACE_TRAILER_BYTES];
            memcpy(t, trailer_magic, 8);
            put64(t + 8, at);
            put64(t + 16, w->off + TRACE_TRAILER_BYTES);
            put32(t + 24, 0);
            put32(t + 28, trace_crc32(0, t, 28));
            w_write(w, t, sizeof t);
        }
    }
    if (fclose(w->f) != 0)
        w_fail(w, "close failed: %s", strerror(errno));
    w->f = NULL;
    bool ok = !w->failed;
    if (!ok)
        snprintf(err, errlen, "%s", w->err);
    w_free(w);
    return ok;
}

/* ======================================================================
** Reader
** ====================================================================== */

typedef struct rd_chunk {
    uint64_t  offset;               /* of the chunk header */
    uint32_t  type, flags;
    uint64_t  length;               /* payload bytes */
    uint64_t  first, count;         /* CALL: first record, count; BLOB: first id, count */
    uint64_t  raw;                  /* decompressed body bytes */
    uint64_t  blobs_before;         /* CALL: blobs defined by earlier chunks */
    uint8_t  *body;                 /* BLOB: decompressed, kept until close */
    uint64_t *boff;                 /* BLOB: data offset of each blob in body */
} rd_chunk;

struct trace_reader {
    int                fd;
    const uint8_t     *mem;
    uint64_t           size;
    char               name[200];
    trace_reader_opts  o;
    trace_info         info;
    rd_chunk          *ch;
    size_t             nch, capch;
    size_t            *calls, ncalls;   /* chunk indexes of CALL chunks, in order */
    size_t            *blobc, nblobc;   /* chunk indexes of BLOB chunks */
    trace_frame       *frames;
    uint64_t           nframes, capframes;
    uint64_t           records, blobs;  /* readable records; blobs defined */
    ZSTD_DCtx         *dctx;
    uint8_t           *pay;             /* payload scratch */
    size_t             paycap;
    uint64_t           memory;          /* decompressed bytes held */
    /* the record stream */
    size_t             cur;             /* position in calls[], SIZE_MAX: none loaded */
    uint8_t           *cbody;
    uint64_t           craw, cpos, crec;
    uint64_t           next;            /* record number trace_reader_next returns */
    uint64_t          *ids;
    size_t             idcap;
    char               err[512];
};

static bool r_fail(trace_reader *r, uint64_t off, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static bool r_fail(trace_reader *r, uint64_t off, const char *fmt, ...)
{
    int k = snprintf(r->err, sizeof r->err, "%.200s: offset %" PRIu64 ": ", r->name, off);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->err + k, sizeof r->err - (size_t)k, fmt, ap);
    va_end(ap);
    return false;
}

void trace_reader_opts_default(trace_reader_opts *o)
{
    memset(o, 0, sizeof *o);
    o->verify = true;
    o->max_body = TRACE_MAX_BLOB;
    o->max_memory = (uint64_t)8 << 30;
}

/* Reads n bytes at off (the caller checked off + n <= size). */
static bool r_read(trace_reader *r, uint64_t off, void *dst, size_t n)
{
    if (r->mem) {
        memcpy(dst, r->mem + off, n);
        return true;
    }
    uint8_t *p = dst;
    while (n) {
        ssize_t got = pread(r->fd, p, n, (off_t)off);
        if (got <= 0)
            return r_fail(r, off, "read failed: %s", got < 0 ? strerror(errno) : "unexpected end of file");
        p += got;
        off += (uint64_t)got;
        n -= (size_t)got;
    }
    return true;
}

/* The payload of a chunk: in place for memory, else read into scratch. */
static const uint8_t *r_payload(trace_reader *r, uint64_t off, uint64_t len)
{
    if (r->mem)
        return r->mem + off;
    if (len > SIZE_MAX) {
        r_fail(r, off, "payload of %" PRIu64 " bytes too large", len);
        return NULL;
    }
    if (len > r->paycap) {
        uint8_t *p = realloc(r->pay, (size_t)len ? (size_t)len : 1);
        if (!p) {
            r_fail(r, off, "out of memory for a payload of %" PRIu64 " bytes", len);
            return NULL;
        }
        r->pay = p;
        r->paycap = (size_t)len;
    }
    return r_read(r, off, r->pay, (size_t)len) ? r->pay : NULL;
}

typedef struct chunk_hdr {
    uint32_t type, flags, crc;
    uint64_t length;
    uint8_t  raw[16];
} chunk_hdr;

static void parse_hdr(const uint8_t b[TRACE_CHUNK_HEADER], chunk_hdr *h)
{
    memcpy(h->raw, b, 16);
    h->type = get32(b);
    h->flags = get32(b + 4);
    h->length = get64(b + 8);
    h->crc = get32(b + 16);
}

static bool check_crc(trace_reader *r, uint64_t off, const chunk_hdr *h, const uint8_t *payload)
{
    if (!r->o.verify)
        return true;
    uint32_t c = trace_crc32(trace_crc32(0, h->raw, 16), payload, (size_t)h->length);
    if (c != h->crc)
        return r_fail(r, off, "%s chunk of %" PRIu64 " payload bytes: CRC mismatch (stored 0x%08x, "
                      "computed 0x%08x)", chunk_name(h->type), h->length, h->crc, c);
    return true;
}

static bool check_flags(trace_reader *r, uint64_t off, const chunk_hdr *h)
{
    if (!chunk_known(h->type))
        return true;            /* a newer writer's chunk: its flags are its own business */
    uint32_t allowed = (h->type == TRACE_CHUNK_BLOB || h->type == TRACE_CHUNK_CALL ||
                        h->type == TRACE_CHUNK_INDEX) ? TRACE_CHUNK_ZSTD : 0;
    if (h->flags & ~allowed)
        return r_fail(r, off, "%s chunk: unknown flags 0x%x", chunk_name(h->type), h->flags);
    return true;
}

/* Decompresses (or copies) a body whose prefix declared raw bytes. The caller
** frees *out; memory is charged to r->memory when charge is set. */
static bool r_body(trace_reader *r, uint64_t off, const chunk_hdr *h, const uint8_t *src,
                   uint64_t srclen, uint64_t raw, bool charge, uint8_t **out)
{
    *out = NULL;
    const char *what = chunk_name(h->type);
    if (raw > r->o.max_body)
        return r_fail(r, off, "%s chunk: body of %" PRIu64 " bytes exceeds the %" PRIu64 "-byte limit",
                      what, raw, r->o.max_body);
    if (!(h->flags & TRACE_CHUNK_ZSTD) && raw != srclen)
        return r_fail(r, off, "%s chunk: body declared %" PRIu64 " bytes, the payload holds %" PRIu64,
                      what, raw, srclen);
    if ((h->flags & TRACE_CHUNK_ZSTD) && raw / TRACE_ZSTD_RATIO > srclen + 64)
        return r_fail(r, off, "%s chunk: body of %" PRIu64 " bytes cannot come from %" PRIu64
                      " compressed bytes", what, raw, srclen);
    if (charge && raw > r->o.max_memory - (r->memory < r->o.max_memory ? r->memory : r->o.max_memory))
        return r_fail(r, off, "%s chunk: holding %" PRIu64 " more bytes would exceed the %" PRIu64
                      "-byte memory limit", what, raw, r->o.max_memory);
    uint8_t *dst = malloc(raw ? (size_t)raw : 1);
    if (!dst)
        return r_fail(r, off, "%s chunk: out of memory for %" PRIu64 " bytes", what, raw);
    if (h->flags & TRACE_CHUNK_ZSTD) {
        unsigned long long fcs = ZSTD_getFrameContentSize(src, (size_t)srclen);
        size_t fsize = ZSTD_findFrameCompressedSize(src, (size_t)srclen);
        if (fcs == ZSTD_CONTENTSIZE_ERROR || fcs == ZSTD_CONTENTSIZE_UNKNOWN || ZSTD_isError(fsize)) {
            free(dst);
            return r_fail(r, off, "%s chunk: the body is not a zstd frame with a content size", what);
        }
        if (fcs != raw || fsize != srclen) {
            free(dst);
            return r_fail(r, off, "%s chunk: zstd frame of %zu bytes holds %llu, the chunk declares "
                          "%" PRIu64 " in %" PRIu64, what, fsize, fcs, raw, srclen);
        }
        if (!r->dctx && !(r->dctx = ZSTD_createDCtx())) {
            free(dst);
            return r_fail(r, off, "%s chunk: out of memory for a zstd context", what);
        }
        size_t got = ZSTD_decompressDCtx(r->dctx, dst, (size_t)raw, src, (size_t)srclen);
        if (ZSTD_isError(got) || got != raw) {
            free(dst);
            return r_fail(r, off, "%s chunk: zstd: %s", what,
                          ZSTD_isError(got) ? ZSTD_getErrorName(got) : "short output");
        }
    } else if (raw) {
        memcpy(dst, src, (size_t)raw);
    }
    if (charge)
        r->memory += raw;
    *out = dst;
    return true;
}

static bool add_chunk(trace_reader *r, const rd_chunk *c)
{
    if (r->nch == r->capch) {
        size_t n = r->capch ? r->capch * 2 : 64;
        rd_chunk *p = realloc(r->ch, n * sizeof *p);
        if (!p)
            return r_fail(r, c->offset, "out of memory for the chunk list");
        r->ch = p;
        r->capch = n;
    }
    r->ch[r->nch++] = *c;
    return true;
}

static bool add_frame(trace_reader *r, uint64_t off, const trace_frame *f)
{
    if (r->nframes == r->capframes) {
        uint64_t n = r->capframes ? r->capframes * 2 : 64;
        trace_frame *p = realloc(r->frames, (size_t)n * sizeof *p);
        if (!p)
            return r_fail(r, off, "out of memory for the frame list");
        r->frames = p;
        r->capframes = n;
    }
    r->frames[r->nframes++] = *f;
    return true;
}

static trace_chunk_stats *stats_of(trace_info *in, uint32_t type)
{
    switch (type) {
    case TRACE_CHUNK_HEAD:  return &in->head;
    case TRACE_CHUNK_BLOB:  return &in->blob;
    case TRACE_CHUNK_CALL:  return &in->call;
    case TRACE_CHUNK_FRAME: return &in->frame;
    case TRACE_CHUNK_INDEX: return &in->index;
    default:                return &in->unknown;
    }
}

/* Checks a BLOB/CALL prefix against the running totals; fills c. */
static bool body_chunk(trace_reader *r, rd_chunk *c, const uint8_t pre[BODY_PREFIX])
{
    const char *what = chunk_name(c->type);
    if (c->length < BODY_PREFIX)
        return r_fail(r, c->offset, "%s chunk of %" PRIu64 " bytes is shorter than its %d-byte prefix",
                      what, c->length, BODY_PREFIX);
    c->first = get64(pre);
    c->count = get32(pre + 8);
    c->raw = get64(pre + 16);
    if (get32(pre + 12) != 0)
        return r_fail(r, c->offset + TRACE_CHUNK_HEADER + 12, "%s chunk: reserved field is not 0", what);
    if (c->count == 0)
        return r_fail(r, c->offset + TRACE_CHUNK_HEADER + 8, "%s chunk with no entries", what);
    if (c->raw > r->o.max_body)
        return r_fail(r, c->offset + TRACE_CHUNK_HEADER + 16, "%s chunk: body of %" PRIu64
                      " bytes exceeds the %" PRIu64 "-byte limit", what, c->raw, r->o.max_body);
    if (c->type == TRACE_CHUNK_CALL) {
        if (c->first != r->records)
            return r_fail(r, c->offset + TRACE_CHUNK_HEADER, "CALL chunk starts at record %" PRIu64
                          ", expected %" PRIu64, c->first, r->records);
        if (c->count > c->raw / MIN_RECORD)
            return r_fail(r, c->offset + TRACE_CHUNK_HEADER + 8, "CALL chunk: %" PRIu64 " records "
                          "cannot fit in %" PRIu64 " bytes", c->count, c->raw);
        c->blobs_before = r->blobs;
        r->records += c->count;
    } else {
        if (c->first != r->blobs + 1)
            return r_fail(r, c->offset + TRACE_CHUNK_HEADER, "BLOB chunk starts at blob %" PRIu64
                          ", expected %" PRIu64, c->first, r->blobs + 1);
        if (c->count > c->raw / BLOB_ENTRY)
            return r_fail(r, c->offset + TRACE_CHUNK_HEADER + 8, "BLOB chunk: %" PRIu64 " blobs "
                          "cannot fit in %" PRIu64 " bytes", c->count, c->raw);
        r->blobs += c->count;
    }
    return true;
}

static bool frame_payload(trace_reader *r, uint64_t off, const uint8_t *p, uint64_t len,
                          uint64_t expect, trace_frame *f)
{
    if (len < FRAME_PAYLOAD)
        return r_fail(r, off, "FRAM chunk of %" PRIu64 " bytes, expected %d", len, FRAME_PAYLOAD);
    uint64_t n = get64(p);
    f->last_record = get64(p + 8);
    f->context = get64(p + 16);
    f->image_blob = get64(p + 24);
    f->image_w = get32(p + 32);
    f->image_h = get32(p + 36);
    uint32_t fmt = get32(p + 40);
    if (n != expect)
        return r_fail(r, off, "FRAM chunk for frame %" PRIu64 ", expected frame %" PRIu64, n, expect);
    if ((fmt != 0 && fmt != 1) || (fmt == 1) != (f->image_blob != 0))
        return r_fail(r, off + 40, "FRAM chunk: image format %u does not match image blob %" PRIu64,
                      fmt, f->image_blob);
    return true;
}

/* Checks a frame entry against what precedes it: records, blobs, the last frame. */
static bool frame_check(trace_reader *r, uint64_t off, trace_frame *f, uint64_t records,
                        uint64_t blobs)
{
    uint64_t prev = r->nframes ? r->frames[r->nframes - 1].last_record : 0;
    if (r->nframes && f->last_record <= prev)
        return r_fail(r, off, "frame %" PRIu64 " ends at record %" PRIu64 ", not after frame %"
                      PRIu64 "'s %" PRIu64, r->nframes, f->last_record, r->nframes - 1, prev);
    if (f->last_record >= records)
        return r_fail(r, off, "frame %" PRIu64 " ends at record %" PRIu64 ", only %" PRIu64
                      " records precede it", r->nframes, f->last_record, records);
    if (f->context > TRACE_MAX_CONTEXT)
        return r_fail(r, off, "frame %" PRIu64 ": context id %" PRIu64 " is absurd", r->nframes, f->context);
    if (f->image_blob > blobs)
        return r_fail(r, off, "frame %" PRIu64 ": image blob %" PRIu64 " does not exist (%" PRIu64
                      " blobs precede it)", r->nframes, f->image_blob, blobs);
    if (f->image_blob && (f->image_w < 1 || f->image_w > MAX_IMAGE_EDGE || f->image_h < 1 ||
                          f->image_h > MAX_IMAGE_EDGE))
        return r_fail(r, off, "frame %" PRIu64 ": image of %ux%u pixels", r->nframes, f->image_w,
                      f->image_h);
    if (!f->image_blob && (f->image_w || f->image_h))
        return r_fail(r, off, "frame %" PRIu64 ": image size without an image", r->nframes);
    f->first_record = r->nframes ? prev + 1 : 0;
    return add_frame(r, off, f);
}

/* The HEAD chunk at offset 8; returns the offset after it, 0 on error. */
static uint64_t read_head(trace_reader *r)
{
    uint8_t b[TRACE_CHUNK_HEADER];
    uint64_t off = TRACE_MAGIC_BYTES;
    if (r->size - off < TRACE_CHUNK_HEADER) {
        r_fail(r, off, "the file ends before its HEAD chunk (%" PRIu64 " bytes)", r->size);
        return 0;
    }
    if (!r_read(r, off, b, sizeof b))
        return 0;
    chunk_hdr h;
    parse_hdr(b, &h);
    if (h.type != TRACE_CHUNK_HEAD) {
        r_fail(r, off, "the first chunk is %s (0x%08x), not HEAD", chunk_name(h.type), h.type);
        return 0;
    }
    if (h.length < HEAD_FIXED || h.length > 4096 || h.length > r->size - off - TRACE_CHUNK_HEADER) {
        r_fail(r, off, "HEAD chunk of %" PRIu64 " bytes (file %" PRIu64 " bytes)", h.length, r->size);
        return 0;
    }
    if (!check_flags(r, off, &h))
        return 0;
    const uint8_t *p = r_payload(r, off + TRACE_CHUNK_HEADER, h.length);
    if (!p || !check_crc(r, off, &h, p))
        return 0;
    unsigned major = get16(p), minor = get16(p + 2);
    uint32_t plen = get32(p + 8);
    if (major != TRACE_VERSION_MAJOR) {
        r_fail(r, off + TRACE_CHUNK_HEADER, "trace format version %u.%u: this reader reads %d.x",
               major, minor, TRACE_VERSION_MAJOR);
        return 0;
    }
    if (plen > MAX_PRODUCER || plen > h.length - HEAD_FIXED) {
        r_fail(r, off + TRACE_CHUNK_HEADER + 8, "HEAD chunk: producer of %u bytes", plen);
        return 0;
    }
    r->info.version_major = major;
    r->info.version_minor = minor;
    memcpy(r->info.producer, p + HEAD_FIXED, plen);
    r->info.producer[plen] = '\0';
    r->info.head.count = 1;
    r->info.head.stored = r->info.head.raw = TRACE_CHUNK_HEADER + h.length;
    return off + TRACE_CHUNK_HEADER + h.length;
}

/* Builds the tables from the INDX chunk the trailer points to. */
static bool read_index(trace_reader *r, uint64_t head_end, const uint8_t t[TRACE_TRAILER_BYTES])
{
    uint64_t toff = r->size - TRACE_TRAILER_BYTES;
    if (r->o.verify && trace_crc32(0, t, 28) != get32(t + 28))
        return r_fail(r, toff, "trailer: CRC mismatch");
    uint64_t ioff = get64(t + 8), fsize = get64(t + 16);
    if (fsize != r->size)
        return r_fail(r, toff + 16, "trailer says the file has %" PRIu64 " bytes, it has %" PRIu64,
                      fsize, r->size);
    if (get32(t + 24) != 0)
        return r_fail(r, toff + 24, "trailer: reserved field is not 0");
    if (ioff < head_end || ioff > toff || toff - ioff < TRACE_CHUNK_HEADER + INDEX_PREFIX)
        return r_fail(r, toff + 8, "trailer points to the index at offset %" PRIu64
                      ", outside %" PRIu64 "..%" PRIu64, ioff, head_end, toff);
    uint8_t b[TRACE_CHUNK_HEADER];
    if (!r_read(r, ioff, b, sizeof b))
        return false;
    chunk_hdr h;
    parse_hdr(b, &h);
    if (h.type != TRACE_CHUNK_INDEX)
        return r_fail(r, ioff, "the trailer points to a %s chunk, not INDX", chunk_name(h.type));
    if (h.length != toff - ioff - TRACE_CHUNK_HEADER)
        return r_fail(r, ioff, "INDX chunk of %" PRIu64 " bytes does not end at the trailer (%" PRIu64
                      " bytes there)", h.length, toff - ioff - TRACE_CHUNK_HEADER);
    if (!check_flags(r, ioff, &h))
        return false;
    const uint8_t *p = r_payload(r, ioff + TRACE_CHUNK_HEADER, h.length);
    if (!p || !check_crc(r, ioff, &h, p))
        return false;
    uint64_t nch = get64(p), nfr = get64(p + 8), nrec = get64(p + 16), nblob = get64(p + 24);
    uint64_t raw = get64(p + 32);
    uint64_t pre = ioff + TRACE_CHUNK_HEADER;
    if (nch > raw / INDEX_CHUNK_ENTRY || nfr > raw / INDEX_FRAME_ENTRY ||
        nch * INDEX_CHUNK_ENTRY + nfr * INDEX_FRAME_ENTRY != raw)
        return r_fail(r, pre, "INDX: %" PRIu64 " chunks and %" PRIu64 " frames do not make a body of %"
                      PRIu64 " bytes", nch, nfr, raw);
    uint8_t *body;
    if (!r_body(r, ioff, &h, p + INDEX_PREFIX, h.length - INDEX_PREFIX, raw, false, &body))
        return false;
    /* Chunks must tile the file from the HEAD to the INDX, in order. */
    uint64_t at = head_end, nframe_chunks = 0;
    bool ok = true;
    const uint8_t *fe = body + nch * INDEX_CHUNK_ENTRY;
    for (uint64_t k = 0; k < nch && ok; k++) {
        const uint8_t *e = body + k * INDEX_CHUNK_ENTRY;
        rd_chunk c;
        memset(&c, 0, sizeof c);
        c.offset = get64(e);
        c.type = get32(e + 8);
        c.flags = get32(e + 12);
        c.length = get64(e + 16);
        uint64_t eoff = pre + INDEX_PREFIX;   /* entries live in the compressed body */
        if (c.offset != at || c.length > ioff - at - TRACE_CHUNK_HEADER || ioff - at < TRACE_CHUNK_HEADER) {
            ok = r_fail(r, eoff, "INDX entry %" PRIu64 ": chunk at offset %" PRIu64 " of %" PRIu64
                        " bytes, expected one at %" PRIu64 " ending by %" PRIu64, k, c.offset,
                        c.length, at, ioff);
            break;
        }
        chunk_hdr ch = { c.type, c.flags, 0, c.length, { 0 } };
        if (!check_flags(r, c.offset, &ch)) {
            ok = false;
            break;
        }
        at = c.offset + TRACE_CHUNK_HEADER + c.length;
        trace_chunk_stats *st = stats_of(&r->info, c.type);
        st->count++;
        st->stored += TRACE_CHUNK_HEADER + c.length;
        if (c.type == TRACE_CHUNK_BLOB || c.type == TRACE_CHUNK_CALL) {
            uint8_t pb[BODY_PREFIX];
            body_prefix(pb, get64(e + 24), (uint32_t)get64(e + 32), get64(e + 40));
            if (get64(e + 32) > UINT32_MAX) {
                ok = r_fail(r, eoff, "INDX entry %" PRIu64 ": count %" PRIu64, k, get64(e + 32));
                break;
            }
            if (!body_chunk(r, &c, pb)) {
                ok = false;
                break;
            }
            st->raw += c.raw;
        } else if (c.type == TRACE_CHUNK_FRAME) {
            if (nframe_chunks >= nfr) {
                ok = r_fail(r, c.offset, "more FRAM chunks than the %" PRIu64 " frames indexed", nfr);
                break;
            }
            const uint8_t *f = fe + nframe_chunks * INDEX_FRAME_ENTRY;
            trace_frame fr;
            memset(&fr, 0, sizeof fr);
            fr.last_record = get64(f);
            fr.context = get64(f + 8);
            fr.image_blob = get64(f + 16);
            fr.image_w = get32(f + 24);
            fr.image_h = get32(f + 28);
            if (!frame_check(r, c.offset, &fr, r->records, r->blobs)) {
                ok = false;
                break;
            }
            nframe_chunks++;
            st->raw += c.length;
        } else if (c.type == TRACE_CHUNK_HEAD || c.type == TRACE_CHUNK_INDEX) {
            ok = r_fail(r, c.offset, "a second %s chunk", chunk_name(c.type));
            break;
        } else {
            st->raw += c.length;
        }
        if (!add_chunk(r, &c))
            ok = false;
    }
    free(body);
    if (!ok)
        return false;
    if (at != ioff)
        return r_fail(r, at, "the index lists chunks up to offset %" PRIu64 ", the INDX chunk is at %"
                      PRIu64, at, ioff);
    if (nframe_chunks != nfr || nrec != r->records || nblob != r->blobs)
        return r_fail(r, pre, "INDX totals (%" PRIu64 " frames, %" PRIu64 " records, %" PRIu64
                      " blobs) disagree with its entries (%" PRIu64 ", %" PRIu64 ", %" PRIu64 ")",
                      nfr, nrec, nblob, nframe_chunks, r->records, r->blobs);
    r->info.index.count = 1;
    r->info.index.stored = TRACE_CHUNK_HEADER + h.length + TRACE_TRAILER_BYTES;
    r->info.index.raw = raw;
    r->info.complete = true;
    r->info.end_offset = r->size;
    return true;
}

/* Rebuilds the tables by walking every chunk (no usable trailer). */
static bool scan(trace_reader *r, uint64_t off)
{
    char why[320] = "";
    bool have_index = false;
    while (off < r->size) {
        uint64_t left = r->size - off;
        if (left < TRACE_CHUNK_HEADER) {
            snprintf(why, sizeof why, "the file ends %" PRIu64 " bytes into the chunk header at offset %"
                     PRIu64, left, off);
            break;
        }
        uint8_t b[TRACE_CHUNK_HEADER];
        if (!r_read(r, off, b, sizeof b))
            return false;
        chunk_hdr h;
        parse_hdr(b, &h);
        if (h.length > left - TRACE_CHUNK_HEADER) {
            snprintf(why, sizeof why, "the %s chunk at offset %" PRIu64 " declares %" PRIu64
                     " payload bytes, only %" PRIu64 " remain", chunk_name(h.type), off, h.length,
                     left - TRACE_CHUNK_HEADER);
            break;
        }
        if (!check_flags(r, off, &h))
            return false;
        const uint8_t *p = r_payload(r, off + TRACE_CHUNK_HEADER, h.length);
        if (!p || !check_crc(r, off, &h, p))
            return false;
        rd_chunk c;
        memset(&c, 0, sizeof c);
        c.offset = off;
        c.type = h.type;
        c.flags = h.flags;
        c.length = h.length;
        trace_chunk_stats *st = stats_of(&r->info, h.type);
        if (h.type == TRACE_CHUNK_HEAD)
            return r_fail(r, off, "a second HEAD chunk");
        if (h.type == TRACE_CHUNK_INDEX) {
            uint64_t after = off + TRACE_CHUNK_HEADER + h.length;
            uint64_t rest = r->size - after;
            if (rest >= TRACE_TRAILER_BYTES)
                return r_fail(r, after, rest == TRACE_TRAILER_BYTES ? "the trailer after the INDX chunk "
                              "is damaged (bad magic)" : "%" PRIu64 " bytes follow the INDX chunk", rest);
            st->count++;
            st->stored += TRACE_CHUNK_HEADER + h.length + rest;
            snprintf(why, sizeof why, "the trailer at offset %" PRIu64 " is cut short (%" PRIu64
                     " of %d bytes); every record is there", after, rest, TRACE_TRAILER_BYTES);
            have_index = true;
            off = r->size;
            break;
        }
        st->count++;
        st->stored += TRACE_CHUNK_HEADER + h.length;
        if (h.type == TRACE_CHUNK_BLOB || h.type == TRACE_CHUNK_CALL) {
            if (!body_chunk(r, &c, p))
                return false;
            st->raw += c.raw;
        } else if (h.type == TRACE_CHUNK_FRAME) {
            trace_frame f;
            memset(&f, 0, sizeof f);
            if (!frame_payload(r, off + TRACE_CHUNK_HEADER, p, h.length, r->nframes, &f) ||
                !frame_check(r, off, &f, r->records, r->blobs))
                return false;
            st->raw += h.length;
        } else {
            st->raw += h.length;
        }
        if (!add_chunk(r, &c))
            return false;
        off += TRACE_CHUNK_HEADER + h.length;
    }
    if (!why[0])
        snprintf(why, sizeof why, "the file ends at offset %" PRIu64 " after a complete chunk, with no "
                 "index: the capture did not finish", off);
    r->info.complete = false;
    r->info.end_offset = off;
    /* Without an index the records after the last frame may be a frame cut in half. */
    if (!have_index)
        r->records = r->nframes ? r->frames[r->nframes - 1].last_record + 1 : 0;
    if (r->nframes)
        snprintf(r->info.warning, sizeof r->info.warning, "%.300s; readable up to frame %" PRIu64
                 " (%" PRIu64 " complete frames, %" PRIu64 " records)", why, r->nframes - 1,
                 r->nframes, r->records);
    else
        snprintf(r->info.warning, sizeof r->info.warning, "%.300s; no frame is complete (%" PRIu64
                 " records)", why, r->records);
    return true;
}

static bool build_lists(trace_reader *r)
{
    r->calls = malloc((r->nch ? r->nch : 1) * sizeof *r->calls);
    r->blobc = malloc((r->nch ? r->nch : 1) * sizeof *r->blobc);
    if (!r->calls || !r->blobc)
        return r_fail(r, 0, "out of memory for the chunk lists");
    for (size_t k = 0; k < r->nch; k++) {
        if (r->ch[k].type == TRACE_CHUNK_CALL)
            r->calls[r->ncalls++] = k;
        else if (r->ch[k].type == TRACE_CHUNK_BLOB)
            r->blobc[r->nblobc++] = k;
    }
    return true;
}

static trace_reader *r_open(trace_reader *r, const trace_reader_opts *o, char *err, size_t errlen)
{
    trace_reader_opts def;
    trace_reader_opts_default(&def);
    r->o = o ? *o : def;
    if (r->o.max_body == 0 || r->o.max_body > TRACE_MAX_BLOB)
        r->o.max_body = TRACE_MAX_BLOB;
    if (r->o.max_memory == 0)
        r->o.max_memory = def.max_memory;
    r->cur = SIZE_MAX;
    r->info.file_size = r->size;
    bool ok = true;
    uint8_t m[TRACE_MAGIC_BYTES];
    if (ok && r->size < TRACE_MAGIC_BYTES)
        ok = r_fail(r, 0, "a file of %" PRIu64 " bytes is too short to be a trace", r->size);
    if (ok)
        ok = r_read(r, 0, m, sizeof m);
    if (ok && memcmp(m, trace_magic, sizeof m) != 0)
        ok = r_fail(r, 0, "not a Voxelator trace (bad magic number)");
    uint64_t head_end = ok ? read_head(r) : 0;
    ok = ok && head_end != 0;
    if (ok) {
        uint8_t t[TRACE_TRAILER_BYTES];
        bool trailer = false;
        if (r->size - head_end >= TRACE_TRAILER_BYTES + TRACE_CHUNK_HEADER) {
            ok = r_read(r, r->size - TRACE_TRAILER_BYTES, t, sizeof t);
            trailer = ok && memcmp(t, trailer_magic, 8) == 0;
        }
        if (ok)
            ok = trailer ? read_index(r, head_end, t) : scan(r, head_end);
    }
    ok = ok && build_lists(r);
    if (!ok) {
        snprintf(err, errlen, "%s", r->err);
        trace_reader_close(r);
        return NULL;
    }
    r->info.records = r->records;
    r->info.frames = r->nframes;
    r->info.blobs = r->blobs;
    for (uint64_t k = 0; k < r->nframes; k++)
        if (r->frames[k].image_blob)
            r->info.images++;
    free(r->pay);       /* scanning may have needed a large one */
    r->pay = NULL;
    r->paycap = 0;
    return r;
}

trace_reader *trace_reader_open(const char *path, const trace_reader_opts *o, char *err, size_t errlen)
{
    trace_reader *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(err, errlen, "trace: out of memory");
        return NULL;
    }
    snprintf(r->name, sizeof r->name, "%s", path ? path : "(null)");
    r->fd = path ? open(path, O_RDONLY) : -1;
    struct stat sb;
    if (r->fd < 0 || fstat(r->fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        snprintf(err, errlen, "%s: cannot open: %s", r->name,
                 r->fd < 0 ? strerror(errno) : "not a regular file");
        if (r->fd >= 0)
            close(r->fd);
        free(r);
        return NULL;
    }
    r->size = (uint64_t)sb.st_size;
    return r_open(r, o, err, errlen);
}

trace_reader *trace_reader_open_mem(const void *data, size_t size, const char *name,
                                    const trace_reader_opts *o, char *err, size_t errlen)
{
    trace_reader *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(err, errlen, "trace: out of memory");
        return NULL;
    }
    static const uint8_t none[1];
    snprintf(r->name, sizeof r->name, "%s", name ? name : "(memory)");
    r->fd = -1;
    r->mem = data ? data : none;
    r->size = data ? size : 0;
    return r_open(r, o, err, errlen);
}

void trace_reader_close(trace_reader *r)
{
    if (!r)
        return;
    for (size_t k = 0; k < r->nch; k++) {
        free(r->ch[k].body);
        free(r->ch[k].boff);
    }
    free(r->ch);
    free(r->calls);
    free(r->blobc);
    free(r->frames);
    free(r->pay);
    free(r->cbody);
    free(r->ids);
    ZSTD_freeDCtx(r->dctx);
    if (r->fd >= 0)
        close(r->fd);
    free(r);
}

const trace_info *trace_reader_info(const trace_reader *r) { return &r->info; }
const char *trace_reader_error(const trace_reader *r) { return r->err; }
const char *trace_reader_name(const trace_reader *r) { return r->name; }

bool trace_reader_frame(const trace_reader *r, uint64_t n, trace_frame *out)
{
    if (n >= r->nframes)
        return false;
    *out = r->frames[n];
    return true;
}

/* Reads a chunk listed in the tables, checking it still matches them, and
** returns its body (caller frees unless charged to a BLOB chunk). */
static bool load_body(trace_reader *r, rd_chunk *c, bool charge, uint8_t **body)
{
    uint8_t b[TRACE_CHUNK_HEADER];
    if (!r_read(r, c->offset, b, sizeof b))
        return false;
    chunk_hdr h;
    parse_hdr(b, &h);
    if (h.type != c->type || h.flags != c->flags || h.length != c->length)
        return r_fail(r, c->offset, "chunk header (%s, flags 0x%x, %" PRIu64 " bytes) differs from the "
                      "index (%s, flags 0x%x, %" PRIu64 " bytes)", chunk_name(h.type), h.flags, h.length,
                      chunk_name(c->type), c->flags, c->length);
    const uint8_t *p = r_payload(r, c->offset + TRACE_CHUNK_HEADER, c->length);
    if (!p || !check_crc(r, c->offset, &h, p))
        return false;
    if (get64(p) != c->first || get32(p + 8) != c->count || get64(p + 16) != c->raw)
        return r_fail(r, c->offset + TRACE_CHUNK_HEADER, "%s chunk prefix differs from the index",
                      chunk_name(c->type));
    return r_body(r, c->offset, &h, p + BODY_PREFIX, c->length - BODY_PREFIX, c->raw, charge, body);
}

static bool load_blobs(trace_reader *r, rd_chunk *c)
{
    if (c->body)
        return true;
    uint8_t *body;
    if (!load_body(r, c, true, &body))
        return false;
    uint64_t *off = malloc((size_t)c->count * sizeof *off);
    if (!off) {
        free(body);
        r->memory -= c->raw;
        return r_fail(r, c->offset, "out of memory for %" PRIu64 " blob offsets", c->count);
    }
    uint64_t pos = align16(c->count * BLOB_ENTRY);
    bool ok = pos <= c->raw;
    if (!ok)
        r_fail(r, c->offset, "BLOB chunk: table of %" PRIu64 " entries overruns the %" PRIu64
               "-byte body", c->count, c->raw);
    for (uint64_t k = 0; k < c->count && ok; k++) {
        const uint8_t *e = body + k * BLOB_ENTRY;
        uint64_t len = get64(e + 16);
        if (len == 0 || len > c->raw - pos) {
            ok = r_fail(r, c->offset, "BLOB chunk: blob %" PRIu64 " of %" PRIu64 " bytes at body byte %"
                        PRIu64 " overruns the %" PRIu64 "-byte body", c->first + k, len, pos, c->raw);
            break;
        }
        off[k] = pos;
        if (r->o.verify) {
            uint64_t hh[2];
            trace_hash128(body + pos, (size_t)len, hh);
            if (hh[0] != get64(e) || hh[1] != get64(e + 8)) {
                ok = r_fail(r, c->offset, "BLOB chunk: blob %" PRIu64 " (%" PRIu64 " bytes at body byte %"
                            PRIu64 ") does not match its hash", c->first + k, len, pos);
                break;
            }
        }
        pos = align16(pos + len);
        if (pos > c->raw && k + 1 < c->count) {
            ok = r_fail(r, c->offset, "BLOB chunk: blob %" PRIu64 " padding overruns the body", c->first + k);
            break;
        }
    }
    if (ok && pos != c->raw)
        ok = r_fail(r, c->offset, "BLOB chunk: %" PRIu64 " bytes of body after the last blob",
                    c->raw > pos ? c->raw - pos : 0);
    if (!ok) {
        free(body);
        free(off);
        r->memory -= c->raw;
        return false;
    }
    c->body = body;
    c->boff = off;
    return true;
}

bool trace_reader_blob(trace_reader *r, uint64_t id, const void **data, size_t *bytes)
{
    *data = NULL;
    *bytes = 0;
    if (id == 0)
        return true;
    if (id > r->blobs)
        return r_fail(r, r->info.end_offset, "blob %" PRIu64 " does not exist (the trace has %" PRIu64 ")",
                      id, r->blobs);
    size_t lo = 0, hi = r->nblobc;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (r->ch[r->blobc[mid]].first <= id)
            lo = mid;
        else
            hi = mid;
    }
    rd_chunk *c = &r->ch[r->blobc[lo]];
    if (!load_blobs(r, c))
        return false;
    uint64_t k = id - c->first;
    *data = c->body + c->boff[k];
    *bytes = (size_t)get64(c->body + k * BLOB_ENTRY + 16);
    return true;
}

bool trace_reader_seek(trace_reader *r, uint64_t n)
{
    if (n > r->records)
        return r_fail(r, r->info.end_offset, "record %" PRIu64 " is past the end (%" PRIu64 " records)",
                      n, r->records);
    r->next = n;
    return true;
}

static bool get_var(const uint8_t *p, uint64_t n, uint64_t *pos, uint64_t *v)
{
    uint64_t x = 0;
    for (int k = 0; k < 10; k++) {
        if (*pos >= n)
            return false;
        uint8_t b = p[(*pos)++];
        if (k == 9 && b > 1)
            return false;
        x |= (uint64_t)(b & 0x7f) << (7 * k);
        if (!(b & 0x80)) {
            *v = x;
            return true;
        }
    }
    return false;
}

static bool dec_fail(trace_reader *r, uint64_t at, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static bool dec_fail(trace_reader *r, uint64_t at, const char *fmt, ...)
{
    char msg[240];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return r_fail(r, r->ch[r->calls[r->cur]].offset, "CALL chunk, body byte %" PRIu64 ", record %"
                  PRIu64 ": %s", at, r->crec, msg);
}

/* Decodes the record at r->cpos of the loaded chunk. */
static bool decode(trace_reader *r, trace_call *c)
{
    const rd_chunk *ch = &r->ch[r->calls[r->cur]];
    const uint8_t *p = r->cbody;
    uint64_t n = r->craw, pos = r->cpos, v;
    uint64_t at = pos;
    memset(c, 0, sizeof *c);
    c->index = r->crec;
    c->chunk_offset = ch->offset;
    c->body_offset = at;
    if (!get_var(p, n, &pos, &v))
        return dec_fail(r, at, "truncated opcode");
    if (v > UINT32_MAX || !trace_op_known((uint32_t)v))
        return dec_fail(r, at, "unknown opcode %" PRIu64, v);
    c->op = (uint32_t)v;
    if (!get_var(p, n, &pos, &c->context))
        return dec_fail(r, at, "truncated context");
    if (c->context > TRACE_MAX_CONTEXT)
        return dec_fail(r, at, "context id %" PRIu64 " is absurd", c->context);
    if (n - pos < 3)
        return dec_fail(r, at, "truncated masks");
    uint8_t imask = p[pos];
    uint16_t dmask = get16(p + pos + 1);
    pos += 3;
    for (int k = 0; k < 8; k++)
        if (imask & (1u << k)) {
            if (!get_var(p, n, &pos, &v))
                return dec_fail(r, at, "truncated integer argument %d", k);
            c->i[k] = (int64_t)(v >> 1) ^ -(int64_t)(v & 1);
        }
    for (int k = 0; k < 16; k++)
        if (dmask & (1u << k)) {
            if (n - pos < 8)
                return dec_fail(r, at, "truncated double argument %d", k);
            uint64_t bits = get64(p + pos);
            memcpy(&c->d[k], &bits, sizeof bits);
            pos += 8;
        }
    if (!get_var(p, n, &pos, &v))
        return dec_fail(r, at, "truncated blob count");
    if (v > n - pos)
        return dec_fail(r, at, "%" PRIu64 " blobs cannot fit in the %" PRIu64 " bytes left", v, n - pos);
    if (v > r->idcap) {
        uint64_t *ids = realloc(r->ids, (size_t)v * sizeof *ids);
        if (!ids)
            return dec_fail(r, at, "out of memory for %" PRIu64 " blob ids", v);
        r->ids = ids;
        r->idcap = (size_t)v;
    }
    c->nblobs = (uint32_t)v;
    for (uint32_t k = 0; k < c->nblobs; k++) {
        if (!get_var(p, n, &pos, &r->ids[k]))
            return dec_fail(r, at, "truncated blob id %u", k);
        if (r->ids[k] > ch->blobs_before)
            return dec_fail(r, at, "%s refers to blob %" PRIu64 ", which does not exist (%" PRIu64
                            " blobs precede this chunk)", trace_op_name(c->op), r->ids[k],
                            ch->blobs_before);
    }
    c->blobs = r->ids;
    r->cpos = pos;
    r->crec++;
    return true;
}

/* Makes the chunk holding record n current, positioned at n. */
static bool goto_record(trace_reader *r, uint64_t n)
{
    size_t lo = 0, hi = r->ncalls;
    if (hi == 0)
        return r_fail(r, r->info.end_offset, "record %" PRIu64 ": the trace has no CALL chunk", n);
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (r->ch[r->calls[mid]].first <= n)
            lo = mid;
        else
            hi = mid;
    }
    rd_chunk *c = &r->ch[r->calls[lo]];
    if (r->cur != lo || r->crec > n) {
        free(r->cbody);
        r->cbody = NULL;
        r->cur = SIZE_MAX;
        if (!load_body(r, c, false, &r->cbody))
            return false;
        r->cur = lo;
        r->craw = c->raw;
        r->cpos = 0;
        r->crec = c->first;
    }
    trace_call skip;
    while (r->crec < n)
        if (!decode(r, &skip))
            return false;
    return true;
}

int trace_reader_next(trace_reader *r, trace_call *out)
{
    if (r->next >= r->records)
        return 0;
    if (r->cur == SIZE_MAX || r->crec != r->next ||
        r->next >= r->ch[r->calls[r->cur]].first + r->ch[r->calls[r->cur]].count) {
        if (!goto_record(r, r->next))
            return -1;
    }
    if (!decode(r, out))
        return -1;
    const rd_chunk *c = &r->ch[r->calls[r->cur]];
    if (r->crec == c->first + c->count && r->cpos != r->craw) {
        r_fail(r, c->offset, "CALL chunk: %" PRIu64 " bytes after its last record", r->craw - r->cpos);
        return -1;
    }
    r->next++;
    return 1;
}

bool trace_reader_check(trace_reader *r, trace_check *st)
{
    trace_check local;
    if (!st)
        st = &local;
    memset(st, 0, sizeof *st);
    /* Every chunk: CRC, and the FRAM chunks agree with the frame table. */
    uint64_t fk = 0;
    for (size_t k = 0; k < r->nch; k++) {
        rd_chunk *c = &r->ch[k];
        if (c->type == TRACE_CHUNK_BLOB) {
            if (!load_blobs(r, c))
                return false;
            for (uint64_t b = 0; b < c->count; b++) {
                uint64_t len = get64(c->body + b * BLOB_ENTRY + 16);
                st->blob_bytes += len;
                if (len > st->largest_blob)
                    st->largest_blob = len;
            }
            continue;
        }
        if (c->type == TRACE_CHUNK_CALL)
            continue;           /* decoded below */
        uint8_t b[TRACE_CHUNK_HEADER];
        if (!r_read(r, c->offset, b, sizeof b))
            return false;
        chunk_hdr h;
        parse_hdr(b, &h);
        if (h.type != c->type || h.flags != c->flags || h.length != c->length)
            return r_fail(r, c->offset, "chunk header differs from the index");
        const uint8_t *p = r_payload(r, c->offset + TRACE_CHUNK_HEADER, c->length);
        if (!p || !check_crc(r, c->offset, &h, p))
            return false;
        if (c->type == TRACE_CHUNK_FRAME) {
            trace_frame f;
            memset(&f, 0, sizeof f);
            if (!frame_payload(r, c->offset + TRACE_CHUNK_HEADER, p, c->length, fk, &f))
                return false;
            if (fk < r->nframes && (f.last_record != r->frames[fk].last_record ||
                                    f.context != r->frames[fk].context ||
                                    f.image_blob != r->frames[fk].image_blob ||
                                    f.image_w != r->frames[fk].image_w ||
                                    f.image_h != r->frames[fk].image_h))
                return r_fail(r, c->offset, "FRAM chunk of frame %" PRIu64 " differs from the index", fk);
            fk++;
        }
    }
    /* Frame images. */
    for (uint64_t k = 0; k < r->nframes; k++) {
        const trace_frame *f = &r->frames[k];
        if (!f->image_blob)
            continue;
        const void *d;
        size_t n;
        if (!trace_reader_blob(r, f->image_blob, &d, &n))
            return false;
        if ((uint64_t)n != (uint64_t)f->image_w * f->image_h * 4)
            return r_fail(r, r->info.end_offset, "frame %" PRIu64 ": image blob %" PRIu64 " has %zu bytes, "
                          "a %ux%u RGBA8 image has %" PRIu64, k, f->image_blob, n, f->image_w,
                          f->image_h, (uint64_t)f->image_w * f->image_h * 4);
        st->blob_refs++;
        st->ref_bytes += n;
    }
    /* Every record; frames end exactly at the vxSwapBuffers records. */
    if (!trace_reader_seek(r, 0))
        return false;
    trace_call c;
    int got;
    fk = 0;
    while ((got = trace_reader_next(r, &c)) == 1) {
        if (c.op < TRACE_REC_FIRST) {
            st->calls++;
            st->op_count[c.op]++;
        } else {
            st->rec_count[c.op - TRACE_REC_FIRST]++;
        }
        if (c.op == VX_OP_CREATE_CONTEXT && c.i[4] != 0)
            st->contexts++;
        bool boundary = fk < r->nframes && r->frames[fk].last_record == c.index;
        if (boundary != (c.op == VX_OP_SWAP_BUFFERS))
            return r_fail(r, c.chunk_offset, "CALL chunk, body byte %" PRIu64 ", record %" PRIu64
                          ": %s %s", c.body_offset, c.index, trace_op_name(c.op),
                          boundary ? "where the frame table has a vxSwapBuffers"
                                   : "is not in the frame table");
        if (boundary && c.context != r->frames[fk].context)
            return r_fail(r, c.chunk_offset, "record %" PRIu64 ": vxSwapBuffers of context %" PRIu64
                          ", the frame table says %" PRIu64, c.index, c.context, r->frames[fk].context);
        if (boundary)
            fk++;
        for (uint32_t k = 0; k < c.nblobs; k++) {
            if (!c.blobs[k])
                continue;
            const void *d;
            size_t n;
            uint64_t id = c.blobs[k];
            if (!trace_reader_blob(r, id, &d, &n))
                return false;
            st->blob_refs++;
            st->ref_bytes += n;
        }
    }
    if (got < 0)
        return false;
    return trace_reader_seek(r, 0);
}

/* ======================================================================
** Cutting
** ====================================================================== */

static bool copy_record(trace_reader *in, trace_writer *w, const trace_call *c, uint64_t **ids,
                        size_t *cap, char *err, size_t errlen)
{
    if (c->nblobs > *cap) {
        uint64_t *p = realloc(*ids, c->nblobs * sizeof *p);
        if (!p) {
            snprintf(err, errlen, "cut: out of memory");
            return false;
        }
        *ids = p;
        *cap = c->nblobs;
    }
    for (uint32_t k = 0; k < c->nblobs; k++) {
        const void *d;
        size_t n;
        if (!trace_reader_blob(in, c->blobs[k], &d, &n)) {
            snprintf(err, errlen, "%s", trace_reader_error(in));
            return false;
        }
        if (!trace_writer_blob(w, d, n, &(*ids)[k])) {
            snprintf(err, errlen, "%s", trace_writer_error(w));
            return false;
        }
    }
    if (!trace_writer_record(w, c->op, c->context, c->i, c->d, *ids, c->nblobs, NULL)) {
        snprintf(err, errlen, "%s", trace_writer_error(w));
        return false;
    }
    return true;
}

static bool carry_mark(trace_writer *w, int64_t begin, char *err, size_t errlen)
{
    int64_t i[8] = { begin, 0, 0, 0, 0, 0, 0, 0 };
    double d[16] = { 0 };
    if (!trace_writer_record(w, TRACE_REC_CARRY, 0, i, d, NULL, 0, NULL)) {
        snprintf(err, errlen, "%s", trace_writer_error(w));
        return false;
    }
    return true;
}

bool trace_cut(trace_reader *in, uint64_t first, uint64_t last, const char *out_path,
               const trace_writer_opts *o, char *err, size_t errlen)
{
    uint64_t nf = in->nframes;
    if (nf == 0) {
        snprintf(err, errlen, "cut: %s has no complete frame", in->name);
        return false;
    }
    if (last == UINT64_MAX)
        last = nf - 1;
    if (first > last || last >= nf) {
        snprintf(err, errlen, "cut: frames %" PRIu64 "-%" PRIu64 " outside the trace's 0-%" PRIu64,
                 first, last, nf - 1);
        return false;
    }
    uint64_t start = in->frames[first].first_record;
    uint64_t end = last == nf - 1 ? in->records : in->frames[last].last_record + 1;
    trace_writer *w = trace_writer_create(out_path, o, err, errlen);
    if (!w)
        return false;
    uint64_t *ids = NULL;
    size_t cap = 0;
    uint64_t fk = first;
    bool ok = trace_reader_seek(in, 0);
    if (!ok)
        snprintf(err, errlen, "%s", trace_reader_error(in));
    if (ok && start > 0)
        ok = carry_mark(w, 1, err, errlen);
    trace_call c;
    for (uint64_t n = 0; ok && n < end; n++) {
        int got = trace_reader_next(in, &c);
        if (got != 1) {
            snprintf(err, errlen, "%s", got < 0 ? trace_reader_error(in) : "cut: the trace ended early");
            ok = false;
            break;
        }
        if (n < start) {
            /* Carried state: everything but the calls that draw, and old carry marks. */
            if (trace_op_draws(c.op) || c.op == TRACE_REC_CARRY)
                continue;
            ok = copy_record(in, w, &c, &ids, &cap, err, errlen);
            continue;
        }
        if (n == start && start > 0 && !carry_mark(w, 0, err, errlen)) {
            ok = false;
            break;
        }
        ok = copy_record(in, w, &c, &ids, &cap, err, errlen);
        if (ok && fk <= last && n == in->frames[fk].last_record) {
            const trace_frame *f = &in->frames[fk];
            uint64_t img = 0;
            if (f->image_blob) {
                const void *d;
                size_t bytes;
                ok = trace_reader_blob(in, f->image_blob, &d, &bytes);
                if (!ok)
                    snprintf(err, errlen, "%s", trace_reader_error(in));
                else if (!trace_writer_blob(w, d, bytes, &img)) {
                    snprintf(err, errlen, "%s", trace_writer_error(w));
                    ok = false;
                }
            }
            if (ok && !trace_writer_frame(w, f->context, img, f->image_w, f->image_h)) {
                snprintf(err, errlen, "%s", trace_writer_error(w));
                ok = false;
            }
            fk++;
        }
    }
    free(ids);
    if (!ok) {
        trace_writer_abandon(w);
        remove(out_path);
        return false;
    }
    return trace_writer_close(w, err, errlen);
}
