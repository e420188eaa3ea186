/*
** traces/trace_cut.c -- trace_cut (`vxtrace cut`): frames A..B of a trace as a
** new trace that replays by itself, the state set before A carried over without
** its drawing calls. A client of the reader and the writer, through their
** public interfaces only.
*/
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include "sim/alloc.h"
#include "sim/error.h"
#include "traces/trace_format.h"

static bool copy_record(trace_reader *in, trace_writer *w, const trace_call *c, uint64_t **ids,
                        size_t *cap, char *err, size_t errlen)
{
    if (c->nblobs > *cap) {
        uint64_t *p = sim_realloc(*ids, c->nblobs * sizeof *p);
        if (!p) {
            sim_errf(err, errlen, "cut: out of memory");
            return false;
        }
        *ids = p;
        *cap = c->nblobs;
    }
    for (uint32_t k = 0; k < c->nblobs; k++) {
        const void *d;
        size_t n;
        if (!trace_reader_blob(in, c->blobs[k], &d, &n)) {
            sim_errf(err, errlen, "%s", trace_reader_error(in));
            return false;
        }
        if (!trace_writer_blob(w, d, n, &(*ids)[k])) {
            sim_errf(err, errlen, "%s", trace_writer_error(w));
            return false;
        }
    }
    if (!trace_writer_record(w, c->op, c->context, c->i, c->d, *ids, c->nblobs, NULL)) {
        sim_errf(err, errlen, "%s", trace_writer_error(w));
        return false;
    }
    return true;
}

static bool carry_mark(trace_writer *w, int64_t begin, char *err, size_t errlen)
{
    int64_t i[8] = { begin, 0, 0, 0, 0, 0, 0, 0 };
    double d[16] = { 0 };
    if (!trace_writer_record(w, TRACE_REC_CARRY, 0, i, d, NULL, 0, NULL)) {
        sim_errf(err, errlen, "%s", trace_writer_error(w));
        return false;
    }
    return true;
}

bool trace_cut(trace_reader *in, uint64_t first, uint64_t last, const char *out_path,
               const trace_writer_opts *o, char *err, size_t errlen)
{
    /* The input is read while the output is written: one file cannot be both
    ** (the same device and inode, whatever the names: ./t.vxt, a hard or
    ** symbolic link). A new output cannot be the input. */
    struct stat si, so;
    if (out_path && stat(trace_reader_name(in), &si) == 0 && stat(out_path, &so) == 0 &&
        si.st_dev == so.st_dev && si.st_ino == so.st_ino) {
        sim_errf(err, errlen, "cut: the output %s is the input trace %s", out_path, trace_reader_name(in));
        return false;
    }
    /* Written whole or not at all: a failed cut leaves an existing file as it was. */
    trace_writer_opts wo;
    if (o)
        wo = *o;
    else
        trace_writer_opts_default(&wo);
    wo.atomic = true;
    const trace_info *info = trace_reader_info(in);
    uint64_t nf = info->frames;
    if (nf == 0) {
        sim_errf(err, errlen, "cut: %s has no complete frame", trace_reader_name(in));
        return false;
    }
    if (last == UINT64_MAX)
        last = nf - 1;
    if (first > last || last >= nf) {
        sim_errf(err, errlen, "cut: frames %" PRIu64 "-%" PRIu64 " outside the trace's 0-%" PRIu64,
                 first, last, nf - 1);
        return false;
    }
    trace_frame ff, lf;
    trace_reader_frame(in, first, &ff);
    trace_reader_frame(in, last, &lf);
    uint64_t start = ff.first_record;
    uint64_t end = last == nf - 1 ? info->records : lf.last_record + 1;
    trace_writer *w = trace_writer_create(out_path, &wo, err, errlen);
    if (!w)
        return false;
    uint64_t *ids = NULL;
    size_t cap = 0;
    uint64_t fk = first;
    bool ok = trace_reader_seek(in, 0);
    if (!ok)
        sim_errf(err, errlen, "%s", trace_reader_error(in));
    if (ok && start > 0)
        ok = carry_mark(w, 1, err, errlen);
    trace_call c;
    for (uint64_t n = 0; ok && n < end; n++) {
        int got = trace_reader_next(in, &c);
        if (got != 1) {
            sim_errf(err, errlen, "%s", got < 0 ? trace_reader_error(in) : "cut: the trace ended early");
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
        trace_frame fr;
        if (ok && fk <= last && trace_reader_frame(in, fk, &fr) && n == fr.last_record) {
            const trace_frame *f = &fr;
            uint64_t img = 0;
            if (f->image_blob) {
                const void *d;
                size_t bytes;
                ok = trace_reader_blob(in, f->image_blob, &d, &bytes);
                if (!ok)
                    sim_errf(err, errlen, "%s", trace_reader_error(in));
                else if (!trace_writer_blob(w, d, bytes, &img)) {
                    sim_errf(err, errlen, "%s", trace_writer_error(w));
                    ok = false;
                }
            }
            if (ok && !trace_writer_frame(w, f->context, img, f->image_w, f->image_h)) {
                sim_errf(err, errlen, "%s", trace_writer_error(w));
                ok = false;
            }
            fk++;
        }
    }
    free(ids);
    if (!ok) {
        trace_writer_abandon(w);    /* removes its temporary; out_path was never touched */
        return false;
    }
    return trace_writer_close(w, err, errlen);
}
