/*
** traces/trace_codec.c -- the bytes the writer and the reader share: the magic
** numbers, chunk names, the BLOB/CALL prefix, growable buffers and the record
** encoding (docs/trace-format.md, "CALL -- records"). The decoder trusts
** nothing: a record that runs past its body or names a blob not yet defined is
** refused with the reason.
*/
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>
#include "sim/alloc.h"
#include "sim/error.h"
#include "traces/trace_private.h"

const uint8_t trace_magic[TRACE_MAGIC_BYTES] = { 0x89, 'V', 'X', 'T', '\r', '\n', 0x1a, '\n' };
const uint8_t trace_trailer_magic[8] = { 'V', 'X', 'T', 'I', 'N', 'D', 'E', 'X' };

/* ---- chunk types ---- */

bool trace_chunk_known(uint32_t type)
{
    return type == TRACE_CHUNK_HEAD || type == TRACE_CHUNK_BLOB || type == TRACE_CHUNK_CALL ||
           type == TRACE_CHUNK_FRAME || type == TRACE_CHUNK_INDEX;
}

const char *trace_chunk_name(uint32_t type)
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

void trace_body_prefix(uint8_t p[BODY_PREFIX], uint64_t first, uint32_t count, uint64_t raw)
{
    put64(p, first);
    put32(p + 8, count);
    put32(p + 12, 0);
    put64(p + 16, raw);
}

/* ---- growable byte buffers ---- */

bool trace_buf_reserve(trace_buf *b, size_t extra)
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
    uint8_t *q = sim_realloc(b->p, cap);
    if (!q) {
        b->oom = true;
        return false;
    }
    b->p = q;
    b->cap = cap;
    return true;
}

void trace_buf_put(trace_buf *b, const void *d, size_t n)
{
    if (n && trace_buf_reserve(b, n)) {
        memcpy(b->p + b->n, d, n);
        b->n += n;
    }
}

void trace_buf_zero(trace_buf *b, size_t n)
{
    if (n && trace_buf_reserve(b, n)) {
        memset(b->p + b->n, 0, n);
        b->n += n;
    }
}

void trace_buf_u8(trace_buf *b, uint8_t v) { trace_buf_put(b, &v, 1); }
void trace_buf_u16(trace_buf *b, uint16_t v) { uint8_t t[2]; put16(t, v); trace_buf_put(b, t, 2); }
void trace_buf_u32(trace_buf *b, uint32_t v) { uint8_t t[4]; put32(t, v); trace_buf_put(b, t, 4); }
void trace_buf_u64(trace_buf *b, uint64_t v) { uint8_t t[8]; put64(t, v); trace_buf_put(b, t, 8); }

void trace_buf_var(trace_buf *b, uint64_t v)
{
    uint8_t t[10];
    int k = 0;
    do {
        uint8_t byte = v & 0x7f;
        v >>= 7;
        t[k++] = byte | (v ? 0x80 : 0);
    } while (v);
    trace_buf_put(b, t, (size_t)k);
}

void trace_buf_free(trace_buf *b)
{
    free(b->p);
    memset(b, 0, sizeof *b);
}

/* ---- records ---- */

void trace_record_encode(trace_buf *b, uint32_t op, uint64_t context, const int64_t i[8],
                         const double d[16], const uint64_t *blobs, uint32_t nblobs)
{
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
    trace_buf_var(b, op);
    trace_buf_var(b, context);
    trace_buf_u8(b, imask);
    trace_buf_u16(b, dmask);
    for (int k = 0; k < 8; k++)
        if (imask & (1u << k)) {
            uint64_t u = (uint64_t)i[k];
            trace_buf_var(b, (u << 1) ^ (uint64_t)(i[k] >> 63));   /* zigzag: small negatives stay short */
        }
    for (int k = 0; k < 16; k++)
        if (dmask & (1u << k))
            trace_buf_u64(b, dbits[k]);
    trace_buf_var(b, nblobs);
    for (uint32_t k = 0; k < nblobs; k++)
        trace_buf_var(b, blobs[k]);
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

bool trace_record_decode(const uint8_t *p, uint64_t n, uint64_t *at, uint64_t blobs_before,
                         trace_call *c, uint64_t **ids, size_t *idcap, char *why, size_t whylen)
{
    uint64_t pos = *at, v;
    memset(c, 0, sizeof *c);
    if (!get_var(p, n, &pos, &v))
        return sim_errf(why, whylen, "truncated opcode");
    if (v > UINT32_MAX || !trace_op_known((uint32_t)v))
        return sim_errf(why, whylen, "unknown opcode %" PRIu64, v);
    c->op = (uint32_t)v;
    if (!get_var(p, n, &pos, &c->context))
        return sim_errf(why, whylen, "truncated context");
    if (c->context > TRACE_MAX_CONTEXT)
        return sim_errf(why, whylen, "context id %" PRIu64 " is absurd", c->context);
    if (n - pos < 3)
        return sim_errf(why, whylen, "truncated masks");
    uint8_t imask = p[pos];
    uint16_t dmask = get16(p + pos + 1);
    pos += 3;
    for (int k = 0; k < 8; k++)
        if (imask & (1u << k)) {
            if (!get_var(p, n, &pos, &v))
                return sim_errf(why, whylen, "truncated integer argument %d", k);
            c->i[k] = (int64_t)(v >> 1) ^ -(int64_t)(v & 1);
        }
    for (int k = 0; k < 16; k++)
        if (dmask & (1u << k)) {
            if (n - pos < 8)
                return sim_errf(why, whylen, "truncated double argument %d", k);
            uint64_t bits = get64(p + pos);
            memcpy(&c->d[k], &bits, sizeof bits);
            pos += 8;
        }
    if (!get_var(p, n, &pos, &v))
        return sim_errf(why, whylen, "truncated blob count");
    if (v > n - pos)
        return sim_errf(why, whylen, "%" PRIu64 " blobs cannot fit in the %" PRIu64 " bytes left",
                        v, n - pos);
    if (v > *idcap) {
        uint64_t *q = sim_realloc(*ids, (size_t)v * sizeof *q);
        if (!q)
            return sim_errf(why, whylen, "out of memory for %" PRIu64 " blob ids", v);
        *ids = q;
        *idcap = (size_t)v;
    }
    c->nblobs = (uint32_t)v;
    for (uint32_t k = 0; k < c->nblobs; k++) {
        if (!get_var(p, n, &pos, &(*ids)[k]))
            return sim_errf(why, whylen, "truncated blob id %u", k);
        if ((*ids)[k] > blobs_before)
            return sim_errf(why, whylen, "%s refers to blob %" PRIu64 ", which does not exist (%" PRIu64
                            " blobs precede this chunk)", trace_op_name(c->op), (*ids)[k], blobs_before);
    }
    c->blobs = *ids;
    *at = pos;
    return true;
}
