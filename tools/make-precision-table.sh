#!/bin/sh
# tools/make-precision-table.sh -- regenerate the measured tables of docs/datapath.md
# from the model: builds the tests that measure them, runs each with its print flag
# and replaces the lines between its markers
#   <!-- NAME begin: ... -->  and  <!-- NAME end -->
# The tables: "precision-table" (tests/test_precision_table --print: every built-in
# scene at full scale, once per precision setting, against the float64 reference;
# "Precision experiments"), "stability-tables" (tests/test_stability --print: the
# precision sweep and the error budget) and "termination-table"
# (tests/test_stability --print-termination: early termination below 1).
# `make test` fails (test_precision_table, test_stability) while the document
# differs from these. About a minute.
set -eu
cd "$(dirname "$0")/.."
doc=docs/datapath.md
make -j"${JOBS:-2}" --no-print-directory build/tests/test_precision_table build/tests/test_stability >/dev/null
tmp=$(mktemp)
trap 'rm -f "$tmp" "$tmp.doc"' EXIT
# regen BINARY FLAG NAME: the output of `build/tests/BINARY FLAG` between NAME's markers
regen() {
    ./build/tests/"$1" "$2" >"$tmp"
    grep -q "^<!-- $3 begin" "$doc" && grep -q "^<!-- $3 end -->" "$doc" || {
        echo "make-precision-table: $doc has no $3 markers"; exit 1; }
    awk -v table="$tmp" -v name="$3" '
        index($0, "<!-- " name " begin") == 1 { print; while ((getline line < table) > 0) print line; skip = 1; next }
        index($0, "<!-- " name " end -->") == 1 { skip = 0 }
        !skip { print }' "$doc" >"$tmp.doc"
    if cmp -s "$tmp.doc" "$doc"; then
        echo "make-precision-table: $doc: $3 is up to date"
    else
        cat "$tmp.doc" >"$doc"
        echo "make-precision-table: $doc: $3 updated"
    fi
}
regen test_precision_table --print precision-table
regen test_stability --print stability-tables
regen test_stability --print-termination termination-table
