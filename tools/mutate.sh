#!/bin/sh
# tools/mutate.sh -- the mutation check of the accuracy gates (docs/datapath.md,
# "Accuracy gates and the mutation check"; `make mutate`).
#
# Copies the tree (the files git knows, as they are in the work tree) to a scratch
# directory, builds tests/test_bittrue there once unmutated (it must pass), then
# plants one small defect at a time, rebuilds, runs test_bittrue and restores the
# file. Each mutant is a sed on one line, found by its text (not its number, so the
# script survives edits elsewhere in the file); a mutant whose text is not found
# any more is reported "not applied" and counts as a failure, so the list cannot
# silently go stale.
#
# Prints one line per mutant, "caught" or "SURVIVED", and exits non-zero if any
# mutant survived or could not be applied or built.
#   sh tools/mutate.sh            every mutant
#   sh tools/mutate.sh NAME...    only those
#   KEEP=1 sh tools/mutate.sh     keep the scratch tree (and each mutant's log in it)
#   JOBS=N                        make -jN (default 2)
set -u
src=$(cd "$(dirname "$0")/.." && pwd)
jobs=${JOBS:-2}
scratch=$(mktemp -d "${TMPDIR:-/tmp}/vxsim-mutate.XXXXXX") || exit 2
cleanup() { if [ -z "${KEEP:-}" ]; then rm -rf "$scratch"; else echo "mutate: scratch tree kept in $scratch"; fi; }
trap cleanup EXIT
trap 'exit 130' INT TERM

# name ~ file ~ sed expression (one substitution on one line) ~ what it plants
MUTANTS=$(cat <<'EOF'
readback-trunc~chips/raster_fb.c~s@return (uint8_t)rfb_rdiv((uint64_t)v \* 255u, fb->cmax);@return (uint8_t)(((uint64_t)v * 255u) / fb->cmax);@~the 8-bit read-back truncates instead of rounding (-1/2 LSB)
lut-colour-0.996~chips/volchip_tables.c~s@q\[ch\] = (uint64_t)floor(v \* SCd + 0.5);@q[ch] = (uint64_t)floor(v * 0.996 * SCd + 0.5);@~LUT colours scaled by 0.996 at download
opacity-1.003~chips/volchip_tables.c~s@q\[3\] = (uint64_t)floor(ldexp(a, x->aexp) \* SCd + 0.5);@q[3] = (uint64_t)floor(ldexp(fmin(a * 1.003, 1.0), x->aexp) * SCd + 0.5);@~corrected opacity scaled by 1.003 (saturating at 1)
blend-trunc~chips/volchip_sample.c~s@nr = dr + blend_q(sr \* f, F, uc, ae);@nr = dr + blend_q(sr * f, F, 0, ae);@~the under compositor truncates red (rounding bias dropped)
lerp-trunc~chips/volchip_sample.c~s@rnd = (WS >> 1) | ((WS >> 1) << 32);@rnd = 0;@~the trilinear lerps truncate (rounding bias dropped)
gradient-1lsb~chips/volchip_row.c~s@double dfv = ftab\[hi\[i\]\] - ftab\[lo\[i\]\];@double dfv = ftab[hi[i]] - ftab[lo[i]] + ftab[1];@~every exact gradient component one voxel LSB high
assoc-alpha-1lsb~chips/volchip_row.c~s@rdiv_pow2m1((uint64_t)(c\[2\] \* a), F), (uint64_t)a);@rdiv_pow2m1((uint64_t)(c[2] * a), F), (uint64_t)(a > 0 \&\& a < (1 << F) - 1 ? a + 1 : a));@~Q's alpha one LSB of color_bits high (non-zero, below 1)
EOF
)

want=" $* "
for name in "$@"; do
    printf '%s\n' "$MUTANTS" | grep -q "^$name~" || { echo "mutate: no mutant named $name"; exit 2; }
done
# the tree as the work tree has it: tracked and untracked-but-not-ignored files
(cd "$src" && git ls-files -z -c -o --exclude-standard | xargs -0 tar cf - 2>/dev/null) |
    (cd "$scratch" && tar xf -) || { echo "mutate: cannot copy the tree"; exit 2; }
cd "$scratch" || exit 2
log="$scratch/mutate.log"
echo "mutate: building test_bittrue in $scratch"
if ! make -j"$jobs" --no-print-directory build/tests/test_bittrue >"$log" 2>&1; then
    tail -n 30 "$log"; echo "mutate: the unmutated tree does not build"; exit 2
fi
if ! ./build/tests/test_bittrue >"$scratch/base.out" 2>&1; then
    tail -n 30 "$scratch/base.out"; echo "mutate: test_bittrue fails on the unmutated tree"; exit 2
fi

bad=0; n=0
printf '%s\n' "$MUTANTS" | {
while IFS='~' read -r name file expr what; do
    [ -z "$name" ] && continue
    if [ "$want" != "  " ]; then case "$want" in *" $name "*) ;; *) continue ;; esac; fi
    n=$((n + 1))
    cp -p "$file" "$file.orig"
    sed -e "$expr" "$file.orig" >"$file"
    if cmp -s "$file" "$file.orig"; then
        printf '%-18s not applied  (%s: text not found)\n' "$name" "$file"
        mv "$file.orig" "$file"; bad=$((bad + 1)); continue
    fi
    out="$scratch/$name.out"
    if ! make -j"$jobs" --no-print-directory build/tests/test_bittrue >"$out" 2>&1; then
        printf '%-18s not built    (%s)\n' "$name" "$what"
        bad=$((bad + 1))
    elif ./build/tests/test_bittrue >>"$out" 2>&1; then
        printf '%-18s SURVIVED     (%s)\n' "$name" "$what"
        bad=$((bad + 1))
    else
        # the suites' tests that failed, for the record
        why=$(sed -n 's/^\[  FAILED  \] \(test_[a-z_0-9]*\).*/\1/p' "$out" | sort -u | tr '\n' ' ')
        printf '%-18s caught       (%s) by: %s\n' "$name" "$what" "$why"
    fi
    mv "$file.orig" "$file"
    touch "$file"                       # newer than the mutant's object: rebuilt next time
done
if [ "$bad" -ne 0 ]; then echo "mutate: $bad of $n mutants not caught"; exit 1; fi
echo "mutate: all $n mutants caught"
}
