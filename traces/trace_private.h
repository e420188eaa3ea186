/*
** traces/trace_private.h -- what the files of the trace format share and nobody
** else sees (trace_codec, trace_checksum, trace_writer, trace_index, trace_reader,
** trace_check): the layout's sizes and limits, little-endian fields, growable
** buffers, the record codec and the reader's tables. The public interface is
** traces/trace_format.h.
*/
#ifndef TRACE_PRIVATE_H
#define TRACE_PRIVATE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <zstd.h>
#include "traces/trace_format.h"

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

extern const uint8_t trace_magic[TRACE_MAGIC_BYTES];    /* "\x89VXT\r\n\x1a\n" */
extern const uint8_t trace_trailer_magic[8];            /* "VXTINDEX" */

/* ---- little-endian fields (inline: the CRC and hash loops read them) ---- */

static inline void put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void put32(uint8_t *p, uint32_t v) { for (int k = 0; k < 4; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static inline void put64(uint8_t *p, uint64_t v) { for (int k = 0; k < 8; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static inline uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static inline uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static inline uint64_t get64(const uint8_t *p)
{
    return (uint64_t)get32(p) | ((uint64_t)get32(p + 4) << 32);
}

static inline uint64_t align16(uint64_t v) { return (v + 15) & ~(uint64_t)15; }

/* ---- the codec (trace_codec.c) ---- */

bool        trace_chunk_known(uint32_t type);
const char *trace_chunk_name(uint32_t type);       /* "HEAD", ..., "unknown" */
/* The BLOB/CALL prefix: u64 first, u32 count, u32 0, u64 body size. */
void        trace_body_prefix(uint8_t p[BODY_PREFIX], uint64_t first, uint32_t count, uint64_t raw);

/* A growable byte buffer; once an allocation fails, oom is set and it stops growing. */
typedef struct trace_buf {
    uint8_t *p;
    size_t   n, cap;
    bool     oom;
} trace_buf;

bool trace_buf_reserve(trace_buf *b, size_t extra);
void trace_buf_put(trace_buf *b, const void *d, size_t n);
void trace_buf_zero(trace_buf *b, size_t n);
void trace_buf_u8(trace_buf *b, uint8_t v);
void trace_buf_u16(trace_buf *b, uint16_t v);
void trace_buf_u32(trace_buf *b, uint32_t v);
void trace_buf_u64(trace_buf *b, uint64_t v);
void trace_buf_var(trace_buf *b, uint64_t v);      /* LEB128 */
void trace_buf_free(trace_buf *b);

/* One record as the CALL body holds it (the caller has checked the blob ids). */
void trace_record_encode(trace_buf *b, uint32_t op, uint64_t context, const int64_t i[8],
                         const double d[16], const uint64_t *blobs, uint32_t nblobs);
/* The record at *at of a body of n bytes; *at moves past it. Blob ids go into
** *ids (grown as needed) and must be at most blobs_before. False with the
** reason in why; c's index and offsets are the caller's to fill. */
bool trace_record_decode(const uint8_t *p, uint64_t n, uint64_t *at, uint64_t blobs_before,
                         trace_call *c, uint64_t **ids, size_t *idcap, char *why, size_t whylen);

/* ---- the reader's tables (filled by trace_index.c, read by trace_reader.c) ---- */

typedef struct trace_rd_chunk {
    uint64_t  offset;               /* of the chunk header */
    uint32_t  type, flags;
    uint64_t  length;               /* payload bytes */
    uint64_t  first, count;         /* CALL: first record, count; BLOB: first id, count */
    uint64_t  raw;                  /* decompressed body bytes */
    uint64_t  blobs_before;         /* CALL: blobs defined by earlier chunks */
    uint8_t  *body;                 /* BLOB: decompressed, kept until close */
    uint64_t *boff;                 /* BLOB: data offset of each blob in body */
} trace_rd_chunk;

struct trace_reader {
    int                fd;
    const uint8_t     *mem;
    uint64_t           size;
    char               name[200];
    trace_reader_opts  o;
    trace_info         info;
    trace_rd_chunk    *ch;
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

typedef struct trace_chunk_hdr {
    uint32_t type, flags, crc;
    uint64_t length;
    uint8_t  raw[16];
} trace_chunk_hdr;

/* The reader's one error formatter: "<file>: offset <off>: <reason>" into r->err. */
bool trace_rd_fail(trace_reader *r, uint64_t off, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Reads n bytes at off (the caller checked off + n <= size). */
bool           trace_rd_read(trace_reader *r, uint64_t off, void *dst, size_t n);
/* The payload of a chunk: in place for memory, else read into scratch. */
const uint8_t *trace_rd_payload(trace_reader *r, uint64_t off, uint64_t len);
void           trace_hdr_parse(const uint8_t b[TRACE_CHUNK_HEADER], trace_chunk_hdr *h);
bool           trace_hdr_crc(trace_reader *r, uint64_t off, const trace_chunk_hdr *h,
                             const uint8_t *payload);
bool           trace_hdr_flags(trace_reader *r, uint64_t off, const trace_chunk_hdr *h);
/* Decompresses (or copies) a body whose prefix declared raw bytes, within the limits. */
bool           trace_rd_body(trace_reader *r, uint64_t off, const trace_chunk_hdr *h,
                             const uint8_t *src, uint64_t srclen, uint64_t raw, bool charge,
                             uint8_t **out);
/* A BLOB chunk's body and blob offsets, loaded once and checked against the hashes. */
bool           trace_rd_load_blobs(trace_reader *r, trace_rd_chunk *c);
/* A FRAM payload: frame `expect`, its fields into f. */
bool           trace_rd_frame_payload(trace_reader *r, uint64_t off, const uint8_t *p,
                                      uint64_t len, uint64_t expect, trace_frame *f);

#endif
