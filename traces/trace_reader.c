/*
** traces/trace_reader.c -- reads what the reader's tables (traces/trace_index.c)
** point to: chunk headers and payloads, each checked against the tables and
** its CRC, bodies decompressed within the limits, blobs checked against their
** hashes, and the record stream. Every failure goes through trace_rd_fail,
** which names the file and the offset.
*/
#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zstd.h>
#include "sim/alloc.h"
#include "traces/trace_private.h"

bool trace_rd_fail(trace_reader *r, uint64_t off, const char *fmt, ...)
{
    int k = snprintf(r->err, sizeof r->err, "%.200s: offset %" PRIu64 ": ", r->name, off);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->err + k, sizeof r->err - (size_t)k, fmt, ap);
    va_end(ap);
    return false;
}

/* Reads n bytes at off (the caller checked off + n <= size). */
bool trace_rd_read(trace_reader *r, uint64_t off, void *dst, size_t n)
{
    if (r->mem) {
        memcpy(dst, r->mem + off, n);
        return true;
    }
    uint8_t *p = dst;
    while (n) {
        ssize_t got = pread(r->fd, p, n, (off_t)off);
        if (got <= 0)
            return trace_rd_fail(r, off, "read failed: %s",
                                 got < 0 ? strerror(errno) : "unexpected end of file");
        p += got;
        off += (uint64_t)got;
        n -= (size_t)got;
    }
    return true;
}

/* The payload of a chunk: in place for memory, else read into scratch. */
const uint8_t *trace_rd_payload(trace_reader *r, uint64_t off, uint64_t len)
{
    if (r->mem)
        return r->mem + off;
    if (len > SIZE_MAX) {
        trace_rd_fail(r, off, "payload of %" PRIu64 " bytes too large", len);
        return NULL;
    }
    if (len > r->paycap) {
        uint8_t *p = sim_realloc(r->pay, (size_t)len ? (size_t)len : 1);
        if (!p) {
            trace_rd_fail(r, off, "out of memory for a payload of %" PRIu64 " bytes", len);
            return NULL;
        }
        r->pay = p;
        r->paycap = (size_t)len;
    }
    return trace_rd_read(r, off, r->pay, (size_t)len) ? r->pay : NULL;
}

void trace_hdr_parse(const uint8_t b[TRACE_CHUNK_HEADER], trace_chunk_hdr *h)
{
    memcpy(h->raw, b, 16);
    h->type = get32(b);
    h->flags = get32(b + 4);
    h->length = get64(b + 8);
    h->crc = get32(b + 16);
}

bool trace_hdr_crc(trace_reader *r, uint64_t off, const trace_chunk_hdr *h, const uint8_t *payload)
{
    if (!r->o.verify)
        return true;
    uint32_t c = trace_crc32(trace_crc32(0, h->raw, 16), payload, (size_t)h->length);
    if (c != h->crc)
        return trace_rd_fail(r, off, "%s chunk of %" PRIu64 " payload bytes: CRC mismatch (stored 0x%08x, "
                             "computed 0x%08x)", trace_chunk_name(h->type), h->length, h->crc, c);
    return true;
}

bool trace_hdr_flags(trace_reader *r, uint64_t off, const trace_chunk_hdr *h)
{
    if (!trace_chunk_known(h->type))
        return true;            /* a newer writer's chunk: its flags are its own business */
    uint32_t allowed = (h->type == TRACE_CHUNK_BLOB || h->type == TRACE_CHUNK_CALL ||
                        h->type == TRACE_CHUNK_INDEX) ? TRACE_CHUNK_ZSTD : 0;
    if (h->flags & ~allowed)
        return trace_rd_fail(r, off, "%s chunk: unknown flags 0x%x", trace_chunk_name(h->type), h->flags);
    return true;
}

/* Decompresses (or copies) a body whose prefix declared raw bytes. The caller
** frees *out; memory is charged to r->memory when charge is set. */
bool trace_rd_body(trace_reader *r, uint64_t off, const trace_chunk_hdr *h, const uint8_t *src,
                   uint64_t srclen, uint64_t raw, bool charge, uint8_t **out)
{
    *out = NULL;
    const char *what = trace_chunk_name(h->type);
    if (raw > r->o.max_body)
        return trace_rd_fail(r, off, "%s chunk: body of %" PRIu64 " bytes exceeds the %" PRIu64 "-byte limit",
                             what, raw, r->o.max_body);
    if (!(h->flags & TRACE_CHUNK_ZSTD) && raw != srclen)
        return trace_rd_fail(r, off, "%s chunk: body declared %" PRIu64 " bytes, the payload holds %" PRIu64,
                             what, raw, srclen);
    if ((h->flags & TRACE_CHUNK_ZSTD) && raw / TRACE_ZSTD_RATIO > srclen + 64)
        return trace_rd_fail(r, off, "%s chunk: body of %" PRIu64 " bytes cannot come from %" PRIu64
                             " compressed bytes", what, raw, srclen);
    if (charge && raw > r->o.max_memory - (r->memory < r->o.max_memory ? r->memory : r->o.max_memory))
        return trace_rd_fail(r, off, "%s chunk: holding %" PRIu64 " more bytes would exceed the %" PRIu64
                             "-byte memory limit", what, raw, r->o.max_memory);
    uint8_t *dst = sim_malloc(raw ? (size_t)raw : 1);
    if (!dst)
        return trace_rd_fail(r, off, "%s chunk: out of memory for %" PRIu64 " bytes", what, raw);
    if (h->flags & TRACE_CHUNK_ZSTD) {
        unsigned long long fcs = ZSTD_getFrameContentSize(src, (size_t)srclen);
        size_t fsize = ZSTD_findFrameCompressedSize(src, (size_t)srclen);
        if (fcs == ZSTD_CONTENTSIZE_ERROR || fcs == ZSTD_CONTENTSIZE_UNKNOWN || ZSTD_isError(fsize)) {
            free(dst);
            return trace_rd_fail(r, off, "%s chunk: the body is not a zstd frame with a content size", what);
        }
        if (fcs != raw || fsize != srclen) {
            free(dst);
            return trace_rd_fail(r, off, "%s chunk: zstd frame of %zu bytes holds %llu, the chunk declares "
                                 "%" PRIu64 " in %" PRIu64, what, fsize, fcs, raw, srclen);
        }
        if (!r->dctx && !(r->dctx = ZSTD_createDCtx())) {
            free(dst);
            return trace_rd_fail(r, off, "%s chunk: out of memory for a zstd context", what);
        }
        size_t got = ZSTD_decompressDCtx(r->dctx, dst, (size_t)raw, src, (size_t)srclen);
        if (ZSTD_isError(got) || got != raw) {
            free(dst);
            return trace_rd_fail(r, off, "%s chunk: zstd: %s", what,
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
bool trace_rd_load_body(trace_reader *r, trace_rd_chunk *c, bool charge, uint8_t **body)
{
    uint8_t b[TRACE_CHUNK_HEADER];
    if (!trace_rd_read(r, c->offset, b, sizeof b))
        return false;
    trace_chunk_hdr h;
    trace_hdr_parse(b, &h);
    if (h.type != c->type || h.flags != c->flags || h.length != c->length)
        return trace_rd_fail(r, c->offset,
                             "chunk header (%s, flags 0x%x, %" PRIu64 " bytes) differs from the "
                             "index (%s, flags 0x%x, %" PRIu64 " bytes)", trace_chunk_name(h.type),
                             h.flags, h.length, trace_chunk_name(c->type), c->flags, c->length);
    const uint8_t *p = trace_rd_payload(r, c->offset + TRACE_CHUNK_HEADER, c->length);
    if (!p || !trace_hdr_crc(r, c->offset, &h, p))
        return false;
    if (get64(p) != c->first || get32(p + 8) != c->count || get64(p + 16) != c->raw)
        return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER, "%s chunk prefix differs from the index",
                             trace_chunk_name(c->type));
    return trace_rd_body(r, c->offset, &h, p + BODY_PREFIX, c->length - BODY_PREFIX, c->raw, charge, body);
}

bool trace_rd_load_blobs(trace_reader *r, trace_rd_chunk *c)
{
    if (c->body)
        return true;
    uint8_t *body;
    if (!trace_rd_load_body(r, c, true, &body))
        return false;
    uint64_t *off = sim_malloc((size_t)c->count * sizeof *off);
    if (!off) {
        free(body);
        r->memory -= c->raw;
        return trace_rd_fail(r, c->offset, "out of memory for %" PRIu64 " blob offsets", c->count);
    }
    uint64_t pos = align16(c->count * BLOB_ENTRY);
    bool ok = pos <= c->raw;
    if (!ok)
        trace_rd_fail(r, c->offset, "BLOB chunk: table of %" PRIu64 " entries overruns the %" PRIu64
                      "-byte body", c->count, c->raw);
    for (uint64_t k = 0; k < c->count && ok; k++) {
        const uint8_t *e = body + k * BLOB_ENTRY;
        uint64_t len = get64(e + 16);
        if (len == 0 || len > c->raw - pos) {
            ok = trace_rd_fail(r, c->offset,
                               "BLOB chunk: blob %" PRIu64 " of %" PRIu64 " bytes at body byte %"
                               PRIu64 " overruns the %" PRIu64 "-byte body", c->first + k, len, pos, c->raw);
            break;
        }
        off[k] = pos;
        if (r->o.verify) {
            uint64_t hh[2];
            trace_hash128(body + pos, (size_t)len, hh);
            if (hh[0] != get64(e) || hh[1] != get64(e + 8)) {
                ok = trace_rd_fail(r, c->offset,
                                   "BLOB chunk: blob %" PRIu64 " (%" PRIu64 " bytes at body byte %"
                                   PRIu64 ") does not match its hash", c->first + k, len, pos);
                break;
            }
        }
        pos = align16(pos + len);
        if (pos > c->raw && k + 1 < c->count) {
            ok = trace_rd_fail(r, c->offset,
                               "BLOB chunk: blob %" PRIu64 " padding overruns the body", c->first + k);
            break;
        }
    }
    if (ok && pos != c->raw)
        ok = trace_rd_fail(r, c->offset, "BLOB chunk: %" PRIu64 " bytes of body after the last blob",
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
        return trace_rd_fail(r, r->info.end_offset,
                             "blob %" PRIu64 " does not exist (the trace has %" PRIu64 ")",
                             id, r->blobs);
    size_t lo = 0, hi = r->nblobc;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (r->ch[r->blobc[mid]].first <= id)
            lo = mid;
        else
            hi = mid;
    }
    trace_rd_chunk *c = &r->ch[r->blobc[lo]];
    if (!trace_rd_load_blobs(r, c))
        return false;
    uint64_t k = id - c->first;
    *data = c->body + c->boff[k];
    *bytes = (size_t)get64(c->body + k * BLOB_ENTRY + 16);
    return true;
}

bool trace_reader_seek(trace_reader *r, uint64_t n)
{
    if (n > r->records)
        return trace_rd_fail(r, r->info.end_offset,
                             "record %" PRIu64 " is past the end (%" PRIu64 " records)",
                             n, r->records);
    r->next = n;
    return true;
}

/* Decodes the record at r->cpos of the loaded chunk. */
static bool decode(trace_reader *r, trace_call *c)
{
    const trace_rd_chunk *ch = &r->ch[r->calls[r->cur]];
    uint64_t at = r->cpos;
    char why[240];
    if (!trace_record_decode(r->cbody, r->craw, &r->cpos, ch->blobs_before, c, &r->ids, &r->idcap,
        why, sizeof why))
        return trace_rd_fail(r, ch->offset, "CALL chunk, body byte %" PRIu64 ", record %" PRIu64 ": %s",
                             at, r->crec, why);
    c->index = r->crec;
    c->chunk_offset = ch->offset;
    c->body_offset = at;
    r->crec++;
    return true;
}

/* Makes the chunk holding record n current, positioned at n. */
static bool goto_record(trace_reader *r, uint64_t n)
{
    size_t lo = 0, hi = r->ncalls;
    if (hi == 0)
        return trace_rd_fail(r, r->info.end_offset, "record %" PRIu64 ": the trace has no CALL chunk", n);
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (r->ch[r->calls[mid]].first <= n)
            lo = mid;
        else
            hi = mid;
    }
    trace_rd_chunk *c = &r->ch[r->calls[lo]];
    if (r->cur != lo || r->crec > n) {
        free(r->cbody);
        r->cbody = NULL;
        r->cur = SIZE_MAX;
        if (!trace_rd_load_body(r, c, false, &r->cbody))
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
    const trace_rd_chunk *c = &r->ch[r->calls[r->cur]];
    if (r->crec == c->first + c->count && r->cpos != r->craw) {
        trace_rd_fail(r, c->offset, "CALL chunk: %" PRIu64 " bytes after its last record", r->craw - r->cpos);
        return -1;
    }
    r->next++;
    return 1;
}
