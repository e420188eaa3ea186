#!/bin/sh
# tools/make-traces.sh -- rebuild the checked-in sample traces from the sample
# applications, and the fuzz seed corpus (docs/vxtrace.md, "Sample traces").
#
#   sh tools/make-traces.sh [BUILD_DIR]        (default: build)
#
# Each traces/apps/NAME.c is built and run on the reference renderer with
# VX_TRACE=traces/NAME.vxt, VX_TRACE_IMAGES=1 (each frame's image stored, for
# `vxtrace verify` and tests/test_capture_replay.c) and VX_TRACE_LEVEL=19. Every
# trace is then verified and must stay under 1 MiB. traces/fuzz-corpus/ gets the
# small traces tests/test_trace_corrupt.c builds (TRACE_WRITE_CORPUS=DIR).
# The data are procedural and the format deterministic: rerunning this on an
# unchanged tree rewrites identical files. Run it from the repository root.
set -eu
B=${1:-build}
APPS="ct_viewer classify_edit mip_angio mixed_geometry partial_skip"
[ -f traces/trace_format.h ] || { echo "make-traces: run from the repository root" >&2; exit 2; }
make --no-print-directory B="$B" all "$B/tests/test_trace_corrupt"
for app in $APPS; do
    out="traces/$app.vxt"
    rm -f "$out"
    VX_TRACE="$out" VX_TRACE_IMAGES=1 VX_TRACE_LEVEL=19 "$B/apps/$app" > /dev/null
    "$B/vxtrace" verify "$out" > /dev/null || { echo "make-traces: $out does not verify" >&2; exit 1; }
    size=$(wc -c < "$out")
    if [ "$size" -ge 1048576 ]; then
        echo "make-traces: $out is $size bytes, over the 1 MiB budget" >&2
        exit 1
    fi
    echo "$out: $size bytes"
done
mkdir -p traces/fuzz-corpus
rm -f traces/fuzz-corpus/*.vxt
TRACE_WRITE_CORPUS=traces/fuzz-corpus "$B/tests/test_trace_corrupt" > /dev/null
for f in traces/fuzz-corpus/*.vxt; do
    echo "$f: $(wc -c < "$f") bytes"
done
