/*
** traces/fuzz_reader.c -- libFuzzer harness for the trace reader
** (traces/trace_format.h): opens the input as a trace, checks every chunk,
** record and blob, walks every frame and cuts nothing (no file output).
**
**   make fuzz
**   build-fuzz/fuzz_reader -max_total_time=20 traces/fuzz-corpus
**
** Each input is read twice: with checksums off, so that mutations reach the
** parsers behind the CRCs, and with them on, as a real reader would. The
** limits are lowered so that a claimed size cannot make the fuzzer swap. A
** reader error that does not name an offset is treated as a bug (abort).
*/
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "traces/trace_format.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void must_name_offset(const char *err)
{
    if (!strstr(err, "offset ") && !strstr(err, "out of memory")) {
        fprintf(stderr, "fuzz_reader: error without an offset: %s\n", err);
        abort();
    }
}

static void read_all(const uint8_t *data, size_t size, bool verify)
{
    trace_reader_opts o;
    trace_reader_opts_default(&o);
    o.verify = verify;
    o.max_body = 16u << 20;
    o.max_memory = 64u << 20;
    char err[600];
    trace_reader *r = trace_reader_open_mem(data, size, "fuzz", &o, err, sizeof err);
    if (!r) {
        must_name_offset(err);
        return;
    }
    const trace_info *in = trace_reader_info(r);
    if (in->warning[0])
        must_name_offset(in->warning);
    trace_check st;
    if (!trace_reader_check(r, &st))
        must_name_offset(trace_reader_error(r));
    /* Seek to every frame and read it, and its image, as the replayer would. */
    for (uint64_t f = 0; f < in->frames; f++) {
        trace_frame fr;
        if (!trace_reader_frame(r, f, &fr) || !trace_reader_seek(r, fr.first_record))
            break;
        trace_call c;
        for (uint64_t n = fr.first_record; n <= fr.last_record; n++) {
            int got = trace_reader_next(r, &c);
            if (got != 1) {
                if (got < 0)
                    must_name_offset(trace_reader_error(r));
                break;
            }
            for (uint32_t k = 0; k < c.nblobs; k++) {
                const void *d;
                size_t bytes;
                if (!trace_reader_blob(r, c.blobs[k], &d, &bytes)) {
                    must_name_offset(trace_reader_error(r));
                    break;
                }
            }
        }
        const void *d;
        size_t bytes;
        if (fr.image_blob && !trace_reader_blob(r, fr.image_blob, &d, &bytes))
            must_name_offset(trace_reader_error(r));
    }
    trace_reader_close(r);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    read_all(data, size, false);
    read_all(data, size, true);
    return 0;
}
