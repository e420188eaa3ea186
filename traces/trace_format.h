/*
** traces/trace_format.h -- the Voxelator trace file (docs/trace-format.md): a
** magic number, then chunks {u32 type, u32 flags, u64 length, u32 crc, payload},
** the first a HEAD with the version, then BLOB (content-addressed application
** memory, stored once), CALL (encoded API calls), FRAM (frame boundaries) and,
** when the capture ended cleanly, an INDX chunk and a fixed trailer pointing
** to it. Payloads of BLOB, CALL and INDX are zstd frames.
**
** This module knows the bytes only: it never calls the API, so the libFuzzer
** harness (traces/fuzz_reader.c) links its reader alone. One job per file:
** trace_codec.c (shared bytes, the record encoding), trace_checksum.c (CRC-32,
** content hash), trace_opcodes.c (the opcode tables), trace_writer.c,
** trace_index.c (opening: the tables), trace_reader.c (chunks, blobs, records),
** trace_check.c and trace_cut.c; traces/trace_private.h is what they share.
** The writer is used by the recorder (traces/capture.c) and by `vxtrace cut`;
** the reader by the replayer (traces/replay.c) and the vxtrace command. Neither
** is thread-safe: the recorder serialises its writer with a mutex.
**
** Every length and count read from a file is checked against the bytes that
** remain and against the limits in trace_reader_opts before anything is
** allocated; every error names the file offset and the reason.
*/
#ifndef TRACE_FORMAT_H
#define TRACE_FORMAT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_capture_hooks.h"

#define TRACE_VERSION_MAJOR 1
#define TRACE_VERSION_MINOR 0

/* Chunk types: four ASCII characters read as a little-endian u32. */
#define TRACE_CHUNK_HEAD  0x44414548u   /* "HEAD" */
#define TRACE_CHUNK_BLOB  0x424f4c42u   /* "BLOB" */
#define TRACE_CHUNK_CALL  0x4c4c4143u   /* "CALL" */
#define TRACE_CHUNK_FRAME 0x4d415246u   /* "FRAM" */
#define TRACE_CHUNK_INDEX 0x58444e49u   /* "INDX" */
#define TRACE_CHUNK_ZSTD  1u            /* flags bit 0: the body is one zstd frame */

enum {
    TRACE_MAGIC_BYTES = 8,
    TRACE_CHUNK_HEADER = 20,
    TRACE_TRAILER_BYTES = 32
};

/* Records the recorder adds to the call stream beside the API's opcodes, listed
** once as api/vx_opcodes.h lists those: X(enum, number, name, kinds), kinds as
** there. Numbered from TRACE_REC_FIRST so they never meet an API opcode. */
#define TRACE_REC_FIRST    0x8000u
#define TRACE_REC_LIST(X)                                                                   \
    /* i0 context id, i1 block edge, i2 LUT size, i3 width, i4 height: the machine a       \
       context was captured on; blob: its renderer name with the NUL. Precedes the         \
       context's VX_OP_CREATE_CONTEXT record. */                                            \
    X(TRACE_REC_CONTEXT,  0x8000, "trace.context",  "uiiii")                                \
    /* i0 context id: the records that follow recreate a context that existed before      \
       vxBeginCapture */                                                                    \
    X(TRACE_REC_SNAPSHOT, 0x8001, "trace.snapshot", "u")                                    \
    /* i0 1: begin, 0: end of the calls `vxtrace cut` carried over from before its first   \
       frame (replayed, not checked) */                                                     \
    X(TRACE_REC_CARRY,    0x8002, "trace.carry",    "f")

#define TRACE_REC_ENUM_ENTRY(rec, number, name, kinds) rec = number,
enum trace_rec {
    TRACE_REC_LIST(TRACE_REC_ENUM_ENTRY)
    TRACE_REC_END                   /* one more than the last recorder record */
};
#undef TRACE_REC_ENUM_ENTRY

/* One record: an API call (op < TRACE_REC_FIRST, a vx_opcode) or a recorder
** record, with vx_capture_args' slots and the ids of its blobs (0: empty). */
typedef struct trace_call {
    uint32_t        op;
    uint64_t        context;
    int64_t         i[8];
    double          d[16];
    uint32_t        nblobs;
    const uint64_t *blobs;          /* reader: valid until the next trace_reader_next */
    /* filled by the reader: */
    uint64_t        index;          /* record number, from 0 */
    uint64_t        chunk_offset;   /* file offset of its CALL chunk */
    uint64_t        body_offset;    /* offset of the record inside the chunk's body */
} trace_call;

/* What the opcode lists (api/vx_opcodes.h, TRACE_REC_LIST) say about one op;
** the tables are generated from them (traces/trace_opcodes.c). */
typedef struct trace_opinfo {
    uint32_t    op;
    const char *name;               /* "vxDrawVolume", "trace.context" */
    bool        recorded;           /* a trace may hold it */
    const char *kinds;              /* the replay's integer slot kinds */
    bool        draws;
    const char *dump;               /* vxtrace dump's argument layout; NULL: its own printer */
} trace_opinfo;

/* The entry of an API opcode (1..VX_OP_COUNT-1) or a recorder record; NULL otherwise. */
const trace_opinfo *trace_op_info(uint32_t op);
/* "vxDrawVolume", "trace.context", ...; "?" for an unknown op. */
const char *trace_op_name(uint32_t op);
/* True for the ops a trace may hold (recorded API calls and recorder records). */
bool        trace_op_known(uint32_t op);
/* Calls that draw or end a frame (clear, volumes, triangles, read-back, finish,
** swap): skipped when state is carried over to a later first frame. */
bool        trace_op_draws(uint32_t op);

/* The CRC-32 of zlib/PNG (reflected 0xEDB88320), continued from crc (0 to start). */
uint32_t trace_crc32(uint32_t crc, const void *data, size_t n);
/* The 128-bit content hash that keys blobs (not cryptographic). */
void     trace_hash128(const void *data, size_t n, uint64_t out[2]);

/* ---- writing ---- */

typedef struct trace_writer trace_writer;

typedef struct trace_writer_opts {
    int         level;          /* zstd level 1..19; 0: store bodies uncompressed; default 3 */
    const char *producer;       /* who wrote it, at most 63 chars; NULL: "vxsim" */
    size_t      flush_bytes;    /* buffered calls/blobs that force a chunk before the
                                   frame ends; 0: 4 MiB */
    bool        atomic;         /* the trace replaces path only at a successful close
                                   (vxtrace cut); false (a capture): at its first complete
                                   frame, so a crash later leaves it readable at path */
} trace_writer_opts;

void          trace_writer_opts_default(trace_writer_opts *o);
/* Writes the magic and HEAD into a temporary file beside path, which is renamed
** over path at the first complete frame, or with opts.atomic at a successful
** close: until then an existing file at path is untouched. A path that exists and
** is not a regular file (/dev/full) is written directly. NULL with err. */
trace_writer *trace_writer_create(const char *path, const trace_writer_opts *o,
                                  char *err, size_t errlen);
/* Adds application memory; identical bytes get the same id (stored once).
** bytes == 0 gives id 0. False once the writer has failed (trace_writer_error). */
bool          trace_writer_blob(trace_writer *w, const void *data, size_t bytes, uint64_t *id);
/* Appends one record; blobs are ids from trace_writer_blob. *index gets its
** record number (may be NULL). */
bool          trace_writer_record(trace_writer *w, uint32_t op, uint64_t context,
                                  const int64_t i[8], const double d[16],
                                  const uint64_t *blobs, uint32_t nblobs, uint64_t *index);
/* The last record written (a vxSwapBuffers of `context`) ends a frame: writes
** the buffered blobs and calls, the FRAM chunk, and flushes the file, so a
** crash later loses nothing before it. image_blob: 0, or a w*h RGBA8 blob. */
bool          trace_writer_frame(trace_writer *w, uint64_t context, uint64_t image_blob,
                                 uint32_t image_w, uint32_t image_h);
/* A chunk of a type this version does not define (an extension, or a test of
** forward compatibility): written and indexed as is; readers that do not know
** the type skip it. The type must not be one of the TRACE_CHUNK_ types. */
bool          trace_writer_extension(trace_writer *w, uint32_t type, uint32_t flags,
                                     const void *payload, size_t bytes);
uint64_t      trace_writer_records(const trace_writer *w);
uint64_t      trace_writer_frames(const trace_writer *w);
const char   *trace_writer_error(const trace_writer *w);    /* "" while healthy */
/* Writes what is buffered, the index and the trailer; frees w in every case.
** False with err if anything failed (then or before). */
bool          trace_writer_close(trace_writer *w, char *err, size_t errlen);
/* Frees w without finishing the file: removes the temporary when the trace has not
** replaced path yet, else leaves path a cut-short trace. */
void          trace_writer_abandon(trace_writer *w);

/* ---- reading ---- */

typedef struct trace_reader trace_reader;

typedef struct trace_reader_opts {
    bool     verify;            /* check CRCs and blob hashes (default true; the
                                   fuzz harness turns it off to reach the parsers) */
    uint64_t max_body;          /* largest decompressed chunk body; default 1 GiB */
    uint64_t max_memory;        /* decompressed bytes held at once; default 8 GiB */
} trace_reader_opts;

typedef struct trace_chunk_stats {
    uint64_t count;             /* chunks */
    uint64_t stored;            /* bytes in the file, headers included */
    uint64_t raw;               /* bytes of their bodies once decompressed */
} trace_chunk_stats;

typedef struct trace_info {
    unsigned          version_major, version_minor;
    char              producer[64];
    uint64_t          file_size;
    bool              complete;     /* index and trailer present and valid */
    uint64_t          end_offset;   /* bytes in use: file_size, or where a cut-short trace ends */
    char              warning[400]; /* why a trace is incomplete; "" when complete */
    trace_chunk_stats head, blob, call, frame, index, unknown;
    uint64_t          records;      /* readable records (up to the last complete frame
                                       when the trace was cut short) */
    uint64_t          frames, blobs, images;
} trace_info;

typedef struct trace_frame {
    uint64_t first_record;      /* the frame's first record */
    uint64_t last_record;       /* its vxSwapBuffers */
    uint64_t context;           /* the context that swapped */
    uint64_t image_blob;        /* 0, or a stored RGBA8 image */
    uint32_t image_w, image_h;
} trace_frame;

void          trace_reader_opts_default(trace_reader_opts *o);
/* Opens through the index when the trailer is there; otherwise rebuilds it by
** scanning (trace_info.warning then says where the file ends and why). NULL
** with err (naming the offset and the reason) when the file is not readable. */
trace_reader *trace_reader_open(const char *path, const trace_reader_opts *o,
                                char *err, size_t errlen);
/* The same over bytes in memory (not copied: they must outlive the reader). */
trace_reader *trace_reader_open_mem(const void *data, size_t size, const char *name,
                                    const trace_reader_opts *o, char *err, size_t errlen);
void          trace_reader_close(trace_reader *r);
const trace_info *trace_reader_info(const trace_reader *r);
/* The reason of the last failed call, naming the file offset. */
const char   *trace_reader_error(const trace_reader *r);
const char   *trace_reader_name(const trace_reader *r);     /* the path, for messages */

bool          trace_reader_frame(const trace_reader *r, uint64_t n, trace_frame *out);
/* Positions the record stream at record n (0 <= n <= records). */
bool          trace_reader_seek(trace_reader *r, uint64_t n);
/* The next record: 1, 0 at the end, -1 on an error (trace_reader_error). */
int           trace_reader_next(trace_reader *r, trace_call *out);
/* Blob id's bytes (16-byte aligned, valid until the reader is closed). Id 0 is
** the empty blob: *data NULL, *bytes 0. False on an unknown id or a bad chunk. */
bool          trace_reader_blob(trace_reader *r, uint64_t id, const void **data, size_t *bytes);

/* What trace_reader_check counted while reading everything. */
typedef struct trace_check {
    uint64_t calls;                 /* API calls (records below TRACE_REC_FIRST) */
    uint64_t op_count[VX_OP_COUNT];
    uint64_t rec_count[TRACE_REC_END - TRACE_REC_FIRST];
    uint64_t contexts;              /* vxCreateContext calls that succeeded */
    uint64_t blob_bytes;            /* distinct blob bytes, each stored once */
    uint64_t largest_blob;
    uint64_t blob_refs;             /* references from records and frames (non-empty) */
    uint64_t ref_bytes;             /* the bytes those references stand for */
} trace_check;

/* Reads and checks every chunk, record and blob (CRCs, hashes, references,
** frame boundaries at vxSwapBuffers). st may be NULL. False with the error. */
bool          trace_reader_check(trace_reader *r, trace_check *st);

/* ---- cutting ---- */

/* Writes frames [first, last] of in as a new trace that replays by itself: the
** calls before `first` are carried over without their drawing calls (between
** TRACE_REC_CARRY records), the frames are renumbered from 0, their stored
** images kept; the calls after the trace's last frame come along when `last`
** is that frame. last = UINT64_MAX: to the end. o may be NULL. */
bool          trace_cut(trace_reader *in, uint64_t first, uint64_t last, const char *out_path,
                        const trace_writer_opts *o, char *err, size_t errlen);

#endif
