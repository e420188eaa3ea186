/*
** traces/trace_writer.c -- writes a trace (docs/trace-format.md): the magic and
** HEAD, then blobs (deduplicated by content hash) and records buffered until a
** frame ends or the buffer is full, each group as BLOB, CALL and FRAM chunks,
** flushed so a crash loses nothing before the last frame; at close the INDX
** chunk and the trailer. The first failure sticks: every later call returns
** false and trace_writer_error says why.
**
** The bytes go to a temporary file beside the target, renamed over it at the
** first complete frame (or, atomic, at close), so an existing file is never
** truncated by a writer that then fails: a capture that dies before its first
** frame, or a cut that fails, leaves the old file and removes its temporary.
*/
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zstd.h>
#include "sim/alloc.h"
#include "sim/error.h"
#include "sim/tmpfile.h"
#include "traces/trace_private.h"

typedef struct blob_slot {
    uint64_t h0, h1, len, id;       /* id 0: empty slot */
} blob_slot;

struct trace_writer {
    FILE       *f;
    char        name[256];
    char        target[4096];       /* what the trace replaces (a symlink resolved) */
    char        tmp[4096];          /* the temporary until it replaces target; "" after */
    bool        atomic;
    uint64_t    off;                /* bytes written */
    int         level;
    size_t      flush_bytes;
    ZSTD_CCtx  *cctx;
    trace_buf   calls;              /* encoded records not yet in a chunk */
    uint64_t    calls_first, calls_n;
    trace_buf   btab, bdata;        /* blob table and data not yet in a chunk */
    uint64_t    blobs_first, blobs_n;
    uint64_t    records, blobs, frames;
    blob_slot  *slots;
    size_t      nslots, used;
    trace_buf   idx_chunks, idx_frames;
    uint64_t    idx_n;
    trace_buf   body, z;            /* chunk assembly */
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
        if (!trace_buf_reserve(&w->z, bound))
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
        trace_buf_u64(&w->idx_chunks, at);
        trace_buf_u32(&w->idx_chunks, type);
        trace_buf_u32(&w->idx_chunks, flags);
        trace_buf_u64(&w->idx_chunks, length);
        trace_buf_u64(&w->idx_chunks, first);
        trace_buf_u64(&w->idx_chunks, count);
        trace_buf_u64(&w->idx_chunks, blen);
        w->idx_n++;
        if (w->idx_chunks.oom)
            return w_fail(w, "out of memory for the index");
    }
    return true;
}

static bool w_flush_blobs(trace_writer *w)
{
    if (w->blobs_n == 0 || w->failed)
        return !w->failed;
    w->body.n = 0;
    trace_buf_put(&w->body, w->btab.p, w->btab.n);
    trace_buf_zero(&w->body, (size_t)(align16(w->btab.n) - w->btab.n));
    trace_buf_put(&w->body, w->bdata.p, w->bdata.n);
    if (w->body.oom)
        return w_fail(w, "out of memory assembling a BLOB chunk");
    uint8_t pre[BODY_PREFIX];
    trace_body_prefix(pre, w->blobs_first, (uint32_t)w->blobs_n, w->body.n);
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
    trace_body_prefix(pre, w->calls_first, (uint32_t)w->calls_n, w->calls.n);
    bool ok = w_chunk(w, TRACE_CHUNK_CALL, pre, sizeof pre, w->calls.p, w->calls.n, true,
                      w->calls_first, w->calls_n);
    w->calls.n = 0;
    w->calls_first += w->calls_n;
    w->calls_n = 0;
    return ok;
}

/* Opens w->f beside the target (sim/tmpfile.h): a temporary renamed over path on
** success, or the path itself when it exists and is not a regular file. */
static bool w_open(trace_writer *w, const char *path)
{
    w->f = sim_tmpfile_open(path, "wb", w->target, sizeof w->target, w->tmp, sizeof w->tmp);
    return w->f != NULL;
}

/* The temporary, synced, takes the target's name; from now on the trace is at path. */
static bool w_publish(trace_writer *w)
{
    if (!w->tmp[0] || w->failed)
        return !w->failed;
    if (fflush(w->f) != 0 || fsync(fileno(w->f)) != 0)
        return w_fail(w, "flush failed at offset %" PRIu64 ": %s", w->off, strerror(errno));
    if (rename(w->tmp, w->target) != 0)
        return w_fail(w, "cannot replace %s with %s: %s", w->target, w->tmp, strerror(errno));
    w->tmp[0] = '\0';
    return true;
}

/* A writer that failed or was abandoned before replacing its target removes
** its temporary, and only that. */
static void w_drop_tmp(trace_writer *w)
{
    if (w->tmp[0])
        unlink(w->tmp);
    w->tmp[0] = '\0';
}

trace_writer *trace_writer_create(const char *path, const trace_writer_opts *o,
                                  char *err, size_t errlen)
{
    trace_writer_opts def;
    trace_writer_opts_default(&def);
    if (!o)
        o = &def;
    if (!path || !*path) {
        sim_errf(err, errlen, "trace: no output path");
        return NULL;
    }
    if (o->level < 0 || o->level > 19) {
        sim_errf(err, errlen, "trace: zstd level %d outside 0..19", o->level);
        return NULL;
    }
    const char *producer = o->producer ? o->producer : "vxsim";
    size_t plen = strlen(producer);
    if (plen > MAX_PRODUCER)
        plen = MAX_PRODUCER;
    trace_writer *w = sim_calloc(1, sizeof *w);
    if (!w) {
        sim_errf(err, errlen, "trace: out of memory");
        return NULL;
    }
    snprintf(w->name, sizeof w->name, "%s", path);
    w->level = o->level;
    w->flush_bytes = o->flush_bytes ? o->flush_bytes : (4u << 20);
    w->blobs_first = 1;
    w->nslots = 1024;
    w->slots = sim_calloc(w->nslots, sizeof *w->slots);
    w->atomic = o->atomic;
    w->cctx = ZSTD_createCCtx();
    if (w->slots && w->cctx && !w_open(w, path)) {
        sim_errf(err, errlen, "%s: cannot create: %s", path, strerror(errno));
        ZSTD_freeCCtx(w->cctx);
        free(w->slots);
        free(w);
        return NULL;
    }
    if (!w->slots || !w->cctx) {
        sim_errf(err, errlen, "%s: cannot create: out of memory", path);
        if (w->f)
            fclose(w->f);
        w_drop_tmp(w);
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
        sim_errf(err, errlen, "%s", w->err);
        trace_writer_abandon(w);
        return NULL;
    }
    return w;
}

static bool w_slot_grow(trace_writer *w)
{
    size_t n = w->nslots * 2;
    blob_slot *s = sim_calloc(n, sizeof *s);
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
    trace_buf_u64(&w->btab, h[0]);
    trace_buf_u64(&w->btab, h[1]);
    trace_buf_u64(&w->btab, bytes);
    trace_buf_put(&w->bdata, data, bytes);
    trace_buf_zero(&w->bdata, (size_t)(align16(bytes) - bytes));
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
    for (uint32_t k = 0; k < nblobs; k++)
        if (blobs[k] > w->blobs)
            return w_fail(w, "record %" PRIu64 " refers to blob %" PRIu64 ", only %" PRIu64 " exist",
                          w->records, blobs[k], w->blobs);
    trace_buf *b = &w->calls;
    trace_record_encode(b, op, context, i, d, blobs, nblobs);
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
    trace_buf_u64(&w->idx_frames, w->records - 1);
    trace_buf_u64(&w->idx_frames, context);
    trace_buf_u64(&w->idx_frames, image_blob);
    trace_buf_u32(&w->idx_frames, image_blob ? image_w : 0);
    trace_buf_u32(&w->idx_frames, image_blob ? image_h : 0);
    if (w->idx_frames.oom)
        return w_fail(w, "out of memory for the index");
    w->frames++;
    if (fflush(w->f) != 0)
        return w_fail(w, "flush failed at offset %" PRIu64 ": %s", w->off, strerror(errno));
    /* A capture is readable at its path from its first complete frame on. */
    if (!w->atomic && w->tmp[0])
        return w_publish(w);
    return true;
}

bool trace_writer_extension(trace_writer *w, uint32_t type, uint32_t flags, const void *payload,
                            size_t bytes)
{
    if (w->failed)
        return false;
    if (trace_chunk_known(type))
        return w_fail(w, "extension chunk type 0x%08x is a %s chunk", type, trace_chunk_name(type));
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
    trace_buf_u64(&w->idx_chunks, at);
    trace_buf_u32(&w->idx_chunks, type);
    trace_buf_u32(&w->idx_chunks, flags);
    trace_buf_u64(&w->idx_chunks, bytes);
    trace_buf_u64(&w->idx_chunks, 0);
    trace_buf_u64(&w->idx_chunks, 0);
    trace_buf_u64(&w->idx_chunks, bytes);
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
    trace_buf_free(&w->calls);
    trace_buf_free(&w->btab);
    trace_buf_free(&w->bdata);
    trace_buf_free(&w->idx_chunks);
    trace_buf_free(&w->idx_frames);
    trace_buf_free(&w->body);
    trace_buf_free(&w->z);
    free(w);
}

void trace_writer_abandon(trace_writer *w)
{
    if (!w)
        return;
    if (w->f)
        fclose(w->f);
    w_drop_tmp(w);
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
        trace_buf_put(&w->body, w->idx_chunks.p, w->idx_chunks.n);
        trace_buf_put(&w->body, w->idx_frames.p, w->idx_frames.n);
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
            memcpy(t, trace_trailer_magic, 8);
            put64(t + 8, at);
            put64(t + 16, w->off + TRACE_TRAILER_BYTES);
            put32(t + 24, 0);
            put32(t + 28, trace_crc32(0, t, 28));
            w_write(w, t, sizeof t);
        }
    }
    if (!w->failed && w->tmp[0] && (fflush(w->f) != 0 || fsync(fileno(w->f)) != 0))
        w_fail(w, "flush failed at offset %" PRIu64 ": %s", w->off, strerror(errno));
    if (fclose(w->f) != 0)
        w_fail(w, "close failed: %s", strerror(errno));
    w->f = NULL;
    if (!w->failed && w->tmp[0] && rename(w->tmp, w->target) != 0)
        w_fail(w, "cannot replace %s with %s: %s", w->target, w->tmp, strerror(errno));
    w_drop_tmp(w);              /* failed before replacing the target: the old file stays */
    bool ok = !w->failed;
    if (!ok)
        sim_errf(err, errlen, "%s", w->err);
    w_free(w);
    return ok;
}
