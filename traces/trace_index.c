/*
** traces/trace_index.c -- opens a trace and builds the reader's tables of
** chunks, frames, records and blobs: through the INDX chunk the trailer points
** to, every entry checked against the others and the file, or, without a usable
** trailer, by scanning every chunk (the warning then says where the file ends
** and why). Nothing read sizes an allocation before it is checked.
*/
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "sim/alloc.h"
#include "sim/error.h"
#include "traces/trace_private.h"

void trace_reader_opts_default(trace_reader_opts *o)
{
    memset(o, 0, sizeof *o);
    o->verify = true;
    o->max_body = TRACE_MAX_BLOB;
    o->max_memory = (uint64_t)8 << 30;
}

static bool add_chunk(trace_reader *r, const trace_rd_chunk *c)
{
    if (r->nch == r->capch) {
        size_t n = r->capch ? r->capch * 2 : 64;
        trace_rd_chunk *p = sim_realloc(r->ch, n * sizeof *p);
        if (!p)
            return trace_rd_fail(r, c->offset, "out of memory for the chunk list");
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
        trace_frame *p = sim_realloc(r->frames, (size_t)n * sizeof *p);
        if (!p)
            return trace_rd_fail(r, off, "out of memory for the frame list");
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
static bool body_chunk(trace_reader *r, trace_rd_chunk *c, const uint8_t pre[BODY_PREFIX])
{
    const char *what = trace_chunk_name(c->type);
    if (c->length < BODY_PREFIX)
        return trace_rd_fail(r, c->offset, "%s chunk of %" PRIu64 " bytes is shorter than its %d-byte prefix",
                             what, c->length, BODY_PREFIX);
    c->first = get64(pre);
    c->count = get32(pre + 8);
    c->raw = get64(pre + 16);
    if (get32(pre + 12) != 0)
        return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER + 12,
                             "%s chunk: reserved field is not 0", what);
    if (c->count == 0)
        return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER + 8, "%s chunk with no entries", what);
    if (c->raw > r->o.max_body)
        return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER + 16, "%s chunk: body of %" PRIu64
                             " bytes exceeds the %" PRIu64 "-byte limit", what, c->raw, r->o.max_body);
    if (c->type == TRACE_CHUNK_CALL) {
        if (c->first != r->records)
            return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER, "CALL chunk starts at record %" PRIu64
                                 ", expected %" PRIu64, c->first, r->records);
        if (c->count > c->raw / MIN_RECORD)
            return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER + 8, "CALL chunk: %" PRIu64 " records "
                                 "cannot fit in %" PRIu64 " bytes", c->count, c->raw);
        c->blobs_before = r->blobs;
        r->records += c->count;
    } else {
        if (c->first != r->blobs + 1)
            return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER, "BLOB chunk starts at blob %" PRIu64
                                 ", expected %" PRIu64, c->first, r->blobs + 1);
        if (c->count > c->raw / BLOB_ENTRY)
            return trace_rd_fail(r, c->offset + TRACE_CHUNK_HEADER + 8, "BLOB chunk: %" PRIu64 " blobs "
                                 "cannot fit in %" PRIu64 " bytes", c->count, c->raw);
        r->blobs += c->count;
    }
    return true;
}

bool trace_rd_frame_payload(trace_reader *r, uint64_t off, const uint8_t *p, uint64_t len,
                            uint64_t expect, trace_frame *f)
{
    if (len < FRAME_PAYLOAD)
        return trace_rd_fail(r, off, "FRAM chunk of %" PRIu64 " bytes, expected %d", len, FRAME_PAYLOAD);
    uint64_t n = get64(p);
    f->last_record = get64(p + 8);
    f->context = get64(p + 16);
    f->image_blob = get64(p + 24);
    f->image_w = get32(p + 32);
    f->image_h = get32(p + 36);
    uint32_t fmt = get32(p + 40);
    if (n != expect)
        return trace_rd_fail(r, off, "FRAM chunk for frame %" PRIu64 ", expected frame %" PRIu64, n, expect);
    if ((fmt != 0 && fmt != 1) || (fmt == 1) != (f->image_blob != 0))
        return trace_rd_fail(r, off + 40, "FRAM chunk: image format %u does not match image blob %" PRIu64,
                             fmt, f->image_blob);
    return true;
}

/* Checks a frame entry against what precedes it: records, blobs, the last frame. */
static bool frame_check(trace_reader *r, uint64_t off, trace_frame *f, uint64_t records,
                        uint64_t blobs)
{
    uint64_t prev = r->nframes ? r->frames[r->nframes - 1].last_record : 0;
    if (r->nframes && f->last_record <= prev)
        return trace_rd_fail(r, off, "frame %" PRIu64 " ends at record %" PRIu64 ", not after frame %"
                             PRIu64 "'s %" PRIu64, r->nframes, f->last_record, r->nframes - 1, prev);
    if (f->last_record >= records)
        return trace_rd_fail(r, off, "frame %" PRIu64 " ends at record %" PRIu64 ", only %" PRIu64
                             " records precede it", r->nframes, f->last_record, records);
    if (f->context > TRACE_MAX_CONTEXT)
        return trace_rd_fail(r, off, "frame %" PRIu64 ": context id %" PRIu64 " is absurd",
                             r->nframes, f->context);
    if (f->image_blob > blobs)
        return trace_rd_fail(r, off, "frame %" PRIu64 ": image blob %" PRIu64 " does not exist (%" PRIu64
                             " blobs precede it)", r->nframes, f->image_blob, blobs);
    if (f->image_blob && (f->image_w < 1 || f->image_w > MAX_IMAGE_EDGE || f->image_h < 1 ||
                          f->image_h > MAX_IMAGE_EDGE))
        return trace_rd_fail(r, off, "frame %" PRIu64 ": image of %ux%u pixels", r->nframes, f->image_w,
                             f->image_h);
    if (!f->image_blob && (f->image_w || f->image_h))
        return trace_rd_fail(r, off, "frame %" PRIu64 ": image size without an image", r->nframes);
    f->first_record = r->nframes ? prev + 1 : 0;
    return add_frame(r, off, f);
}

/* The HEAD chunk at offset 8; returns the offset after it, 0 on error. */
static uint64_t read_head(trace_reader *r)
{
    uint8_t b[TRACE_CHUNK_HEADER];
    uint64_t off = TRACE_MAGIC_BYTES;
    if (r->size - off < TRACE_CHUNK_HEADER) {
        trace_rd_fail(r, off, "the file ends before its HEAD chunk (%" PRIu64 " bytes)", r->size);
        return 0;
    }
    if (!trace_rd_read(r, off, b, sizeof b))
        return 0;
    trace_chunk_hdr h;
    trace_hdr_parse(b, &h);
    if (h.type != TRACE_CHUNK_HEAD) {
        trace_rd_fail(r, off, "the first chunk is %s (0x%08x), not HEAD", trace_chunk_name(h.type), h.type);
        return 0;
    }
    if (h.length < HEAD_FIXED || h.length > 4096 || h.length > r->size - off - TRACE_CHUNK_HEADER) {
        trace_rd_fail(r, off, "HEAD chunk of %" PRIu64 " bytes (file %" PRIu64 " bytes)", h.length, r->size);
        return 0;
    }
    if (!trace_hdr_flags(r, off, &h))
        return 0;
    const uint8_t *p = trace_rd_payload(r, off + TRACE_CHUNK_HEADER, h.length);
    if (!p || !trace_hdr_crc(r, off, &h, p))
        return 0;
    unsigned major = get16(p), minor = get16(p + 2);
    uint32_t plen = get32(p + 8);
    if (major != TRACE_VERSION_MAJOR) {
        trace_rd_fail(r, off + TRACE_CHUNK_HEADER, "trace format version %u.%u: this reader reads %d.x",
                      major, minor, TRACE_VERSION_MAJOR);
        return 0;
    }
    if (plen > MAX_PRODUCER || plen > h.length - HEAD_FIXED) {
        trace_rd_fail(r, off + TRACE_CHUNK_HEADER + 8, "HEAD chunk: producer of %u bytes", plen);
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
        return trace_rd_fail(r, toff, "trailer: CRC mismatch");
    uint64_t ioff = get64(t + 8), fsize = get64(t + 16);
    if (fsize != r->size)
        return trace_rd_fail(r, toff + 16, "trailer says the file has %" PRIu64 " bytes, it has %" PRIu64,
                             fsize, r->size);
    if (get32(t + 24) != 0)
        return trace_rd_fail(r, toff + 24, "trailer: reserved field is not 0");
    if (ioff < head_end || ioff > toff || toff - ioff < TRACE_CHUNK_HEADER + INDEX_PREFIX)
        return trace_rd_fail(r, toff + 8, "trailer points to the index at offset %" PRIu64
                             ", outside %" PRIu64 "..%" PRIu64, ioff, head_end, toff);
    uint8_t b[TRACE_CHUNK_HEADER];
    if (!trace_rd_read(r, ioff, b, sizeof b))
        return false;
    trace_chunk_hdr h;
    trace_hdr_parse(b, &h);
    if (h.type != TRACE_CHUNK_INDEX)
        return trace_rd_fail(r, ioff, "the trailer points to a %s chunk, not INDX", trace_chunk_name(h.type));
    if (h.length != toff - ioff - TRACE_CHUNK_HEADER)
        return trace_rd_fail(r, ioff, "INDX chunk of %" PRIu64 " bytes does not end at the trailer (%" PRIu64
                             " bytes there)", h.length, toff - ioff - TRACE_CHUNK_HEADER);
    if (!trace_hdr_flags(r, ioff, &h))
        return false;
    const uint8_t *p = trace_rd_payload(r, ioff + TRACE_CHUNK_HEADER, h.length);
    if (!p || !trace_hdr_crc(r, ioff, &h, p))
        return false;
    uint64_t nch = get64(p), nfr = get64(p + 8), nrec = get64(p + 16), nblob = get64(p + 24);
    uint64_t raw = get64(p + 32);
    uint64_t pre = ioff + TRACE_CHUNK_HEADER;
    if (nch > raw / INDEX_CHUNK_ENTRY || nfr > raw / INDEX_FRAME_ENTRY ||
        nch * INDEX_CHUNK_ENTRY + nfr * INDEX_FRAME_ENTRY != raw)
        return trace_rd_fail(r, pre, "INDX: %" PRIu64 " chunks and %" PRIu64 " frames do not make a body of %"
                             PRIu64 " bytes", nch, nfr, raw);
    uint8_t *body;
    if (!trace_rd_body(r, ioff, &h, p + INDEX_PREFIX, h.length - INDEX_PREFIX, raw, false, &body))
        return false;
    /* Chunks must tile the file from the HEAD to the INDX, in order. */
    uint64_t at = head_end, nframe_chunks = 0;
    bool ok = true;
    const uint8_t *fe = body + nch * INDEX_CHUNK_ENTRY;
    for (uint64_t k = 0; k < nch && ok; k++) {
        const uint8_t *e = body + k * INDEX_CHUNK_ENTRY;
        trace_rd_chunk c;
        memset(&c, 0, sizeof c);
        c.offset = get64(e);
        c.type = get32(e + 8);
        c.flags = get32(e + 12);
        c.length = get64(e + 16);
        uint64_t eoff = pre + INDEX_PREFIX;   /* entries live in the compressed body */
        if (c.offset != at || c.length > ioff - at - TRACE_CHUNK_HEADER || ioff - at < TRACE_CHUNK_HEADER) {
            ok = trace_rd_fail(r, eoff, "INDX entry %" PRIu64 ": chunk at offset %" PRIu64 " of %" PRIu64
                               " bytes, expected one at %" PRIu64 " ending by %" PRIu64, k, c.offset,
                               c.length, at, ioff);
            break;
        }
        trace_chunk_hdr ch = { c.type, c.flags, 0, c.length, { 0 } };
        if (!trace_hdr_flags(r, c.offset, &ch)) {
            ok = false;
            break;
        }
        at = c.offset + TRACE_CHUNK_HEADER + c.length;
        trace_chunk_stats *st = stats_of(&r->info, c.type);
        st->count++;
        st->stored += TRACE_CHUNK_HEADER + c.length;
        if (c.type == TRACE_CHUNK_BLOB || c.type == TRACE_CHUNK_CALL) {
            uint8_t pb[BODY_PREFIX];
            trace_body_prefix(pb, get64(e + 24), (uint32_t)get64(e + 32), get64(e + 40));
            if (get64(e + 32) > UINT32_MAX) {
                ok = trace_rd_fail(r, eoff, "INDX entry %" PRIu64 ": count %" PRIu64, k, get64(e + 32));
                break;
            }
            if (!body_chunk(r, &c, pb)) {
                ok = false;
                break;
            }
            st->raw += c.raw;
        } else if (c.type == TRACE_CHUNK_FRAME) {
            if (nframe_chunks >= nfr) {
                ok = trace_rd_fail(r, c.offset, "more FRAM chunks than the %" PRIu64 " frames indexed", nfr);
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
            ok = trace_rd_fail(r, c.offset, "a second %s chunk", trace_chunk_name(c.type));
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
        return trace_rd_fail(r, at, "the index lists chunks up to offset %" PRIu64 ", the INDX chunk is at %"
                             PRIu64, at, ioff);
    if (nframe_chunks != nfr || nrec != r->records || nblob != r->blobs)
        return trace_rd_fail(r, pre, "INDX totals (%" PRIu64 " frames, %" PRIu64 " records, %" PRIu64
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
            sim_errf(why, sizeof why, "the file ends %" PRIu64 " bytes into the chunk header at offset %"
                     PRIu64, left, off);
            break;
        }
        uint8_t b[TRACE_CHUNK_HEADER];
        if (!trace_rd_read(r, off, b, sizeof b))
            return false;
        trace_chunk_hdr h;
        trace_hdr_parse(b, &h);
        if (h.length > left - TRACE_CHUNK_HEADER) {
            sim_errf(why, sizeof why, "the %s chunk at offset %" PRIu64 " declares %" PRIu64
                     " payload bytes, only %" PRIu64 " remain", trace_chunk_name(h.type), off, h.length,
                     left - TRACE_CHUNK_HEADER);
            break;
        }
        if (!trace_hdr_flags(r, off, &h))
            return false;
        const uint8_t *p = trace_rd_payload(r, off + TRACE_CHUNK_HEADER, h.length);
        if (!p || !trace_hdr_crc(r, off, &h, p))
            return false;
        trace_rd_chunk c;
        memset(&c, 0, sizeof c);
        c.offset = off;
        c.type = h.type;
        c.flags = h.flags;
        c.length = h.length;
        trace_chunk_stats *st = stats_of(&r->info, h.type);
        if (h.type == TRACE_CHUNK_HEAD)
            return trace_rd_fail(r, off, "a second HEAD chunk");
        if (h.type == TRACE_CHUNK_INDEX) {
            uint64_t after = off + TRACE_CHUNK_HEADER + h.length;
            uint64_t rest = r->size - after;
            if (rest >= TRACE_TRAILER_BYTES)
                return trace_rd_fail(r, after, rest == TRACE_TRAILER_BYTES
                                     ? "the trailer after the INDX chunk is damaged (bad magic)"
                                     : "%" PRIu64 " bytes follow the INDX chunk", rest);
            st->count++;
            st->stored += TRACE_CHUNK_HEADER + h.length + rest;
            sim_errf(why, sizeof why, "the trailer at offset %" PRIu64 " is cut short (%" PRIu64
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
            if (!trace_rd_frame_payload(r, off + TRACE_CHUNK_HEADER, p, h.length, r->nframes, &f) ||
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
        sim_errf(why, sizeof why, "the file ends at offset %" PRIu64 " after a complete chunk, with no "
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
    r->calls = sim_malloc((r->nch ? r->nch : 1) * sizeof *r->calls);
    r->blobc = sim_malloc((r->nch ? r->nch : 1) * sizeof *r->blobc);
    if (!r->calls || !r->blobc)
        return trace_rd_fail(r, 0, "out of memory for the chunk lists");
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
        ok = trace_rd_fail(r, 0, "a file of %" PRIu64 " bytes is too short to be a trace", r->size);
    if (ok)
        ok = trace_rd_read(r, 0, m, sizeof m);
    if (ok && memcmp(m, trace_magic, sizeof m) != 0)
        ok = trace_rd_fail(r, 0, "not a Voxelator trace (bad magic number)");
    uint64_t head_end = ok ? read_head(r) : 0;
    ok = ok && head_end != 0;
    if (ok) {
        uint8_t t[TRACE_TRAILER_BYTES];
        bool trailer = false;
        if (r->size - head_end >= TRACE_TRAILER_BYTES + TRACE_CHUNK_HEADER) {
            ok = trace_rd_read(r, r->size - TRACE_TRAILER_BYTES, t, sizeof t);
            trailer = ok && memcmp(t, trace_trailer_magic, 8) == 0;
        }
        if (ok)
            ok = trailer ? read_index(r, head_end, t) : scan(r, head_end);
    }
    ok = ok && build_lists(r);
    if (!ok) {
        sim_errf(err, errlen, "%s", r->err);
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
    trace_reader *r = sim_calloc(1, sizeof *r);
    if (!r) {
        sim_errf(err, errlen, "trace: out of memory");
        return NULL;
    }
    snprintf(r->name, sizeof r->name, "%s", path ? path : "(null)");
    r->fd = path ? open(path, O_RDONLY) : -1;
    struct stat sb;
    if (r->fd < 0 || fstat(r->fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        sim_errf(err, errlen, "%s: cannot open: %s", r->name,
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
    trace_reader *r = sim_calloc(1, sizeof *r);
    if (!r) {
        sim_errf(err, errlen, "trace: out of memory");
        return NULL;
    }
    static const uint8_t none[1];
    snprintf(r->name, sizeof r->name, "%s", name ? name : "(memory)");
    r->fd = -1;
    r->mem = data ? data : none;
    r->size = data ? size : 0;
    return r_open(r, o, err, errlen);
}
