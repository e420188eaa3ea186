#!/bin/sh
# tools/make-precision-table.sh -- regenerate the precision table of docs/datapath.md
# ("Precision experiments") from the model: builds tests/test_precision_table, runs
# it with --print (every built-in scene at full scale, once per precision setting,
# against the float64 reference) and replaces the lines between the markers
#   <!-- precision-table begin: ... -->  and  <!-- precision-table end -->
# `make test` fails (test_precision_table) while the document differs from this.
# About a minute.
set -eu
cd "$(dirname "$0")/.."
doc=docs/datapath.md
make -j"${JOBS:-2}" --no-print-directory build/tests/test_precision_table >/dev/null
tmp=$(mktemp)
trap 'rm -f "$tmp" "$tmp.doc"' EXIT
./build/tests/test_precision_table --print >"$tmp"
grep -q '^<!-- precision-table begin' "$doc" && grep -q '^<!-- precision-table end -->' "$doc" || {
    echo "make-precision-table: $doc has no precision-table markers"; exit 1; }
awk -v table="$tmp" '
    /^<!-- precision-table begin/ { print; while ((getline line < table) > 0) print line; skip = 1; next }
    /^<!-- precision-table end -->/ { skip = 0 }
    !skip { print }' "$doc" >"$tmp.doc"
if cmp -s "$tmp.doc" "$doc"; then
    echo "make-precision-table: $doc is up to date"
else
    cat "$tmp.doc" >"$doc"
    echo "make-precision-table: $doc updated"
fi
