/*
** traces/trace_check.c -- trace_reader_check: reads and checks everything once
** (chunk CRCs, FRAM chunks against the frame table, blob hashes and sizes, every
** record, frames ending exactly at vxSwapBuffers) and counts what it saw, for
** `vxtrace info` and `verify`.
*/
#include <inttypes.h>
#include <string.h>
#include "traces/trace_private.h"

bool trace_reader_check(trace_reader *r, trace_check *st)
{
    trace_check local;
    if (!st)
        st = &local;
    memset(st, 0, sizeof *st);
    /* Every chunk: CRC, and the FRAM chunks agree with the frame table. */
    uint64_t fk = 0;
    for (size_t k = 0; k < r->nch; k++) {
        trace_rd_chunk *c = &r->ch[k];
        if (c->type == TRACE_CHUNK_BLOB) {
            if (!trace_rd_load_blobs(r, c))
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
        if (!trace_rd_read(r, c->offset, b, sizeof b))
            return false;
        trace_chunk_hdr h;
        trace_hdr_parse(b, &h);
        if (h.type != c->type || h.flags != c->flags || h.length != c->length)
            return trace_rd_fail(r, c->offset, "chunk header differs from the index");
        const uint8_t *p = trace_rd_payload(r, c->offset + TRACE_CHUNK_HEADER, c->length);
        if (!p || !trace_hdr_crc(r, c->offset, &h, p))
            return false;
        if (c->type == TRACE_CHUNK_FRAME) {
            trace_frame f;
            memset(&f, 0, sizeof f);
            if (!trace_rd_frame_payload(r, c->offset + TRACE_CHUNK_HEADER, p, c->length, fk, &f))
                return false;
            if (fk < r->nframes && (f.last_record != r->frames[fk].last_record ||
                                    f.context != r->frames[fk].context ||
                                    f.image_blob != r->frames[fk].image_blob ||
                                    f.image_w != r->frames[fk].image_w ||
                                    f.image_h != r->frames[fk].image_h))
                return trace_rd_fail(r, c->offset,
                                     "FRAM chunk of frame %" PRIu64 " differs from the index", fk);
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
            return trace_rd_fail(r, r->info.end_offset,
                                 "frame %" PRIu64 ": image blob %" PRIu64 " has %zu bytes, "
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
            return trace_rd_fail(r, c.chunk_offset, "CALL chunk, body byte %" PRIu64 ", record %" PRIu64
                                 ": %s %s", c.body_offset, c.index, trace_op_name(c.op),
                                 boundary ? "where the frame table has a vxSwapBuffers"
                                 : "is not in the frame table");
        if (boundary && c.context != r->frames[fk].context)
            return trace_rd_fail(r, c.chunk_offset, "record %" PRIu64 ": vxSwapBuffers of context %"
                                 PRIu64 ", the frame table says %" PRIu64, c.index, c.context,
                                 r->frames[fk].context);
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
