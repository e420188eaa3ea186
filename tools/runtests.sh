#!/bin/sh
# Run every cmocka suite of the given build directories and print one closing line
# "N passed, N failed". A suite that crashes or prints no summary counts as one failure.
set -u
pass=0; fail=0; bad=""
log=$(mktemp)
for dir in "$@"; do
  for t in $(find "$dir/tests" -type f -perm -u+x -name 'test_*' 2>/dev/null | sort); do
    if "$t" >"$log" 2>&1; then rc=0; else rc=$?; fi
    p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | awk '{s+=$1} END {print s+0}')
    f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | awk '{s+=$1} END {print s+0}')
    if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then f=1; fi
    pass=$((pass + p)); fail=$((fail + f))
    if [ "$f" -ne 0 ]; then
      bad="$bad $t"; echo "---- FAILED: $t (exit $rc)"; tail -n 40 "$log"
    else
      echo "ok   $t ($p)"
    fi
    if [ -n "${VERBOSE:-}" ]; then cat "$log"; fi
  done
done
# Every fuzz harness (build-fuzz/fuzz_*, `make fuzz`), briefly, FUZZ_SECONDS each, on
# a copy of its corpus (tools/fuzz.sh, docs/fuzzing.md). A crash fails the run.
if ls build-fuzz/fuzz_* >/dev/null 2>&1 && [ "${FUZZ_SECONDS:-0}" -gt 0 ]; then
  sh tools/fuzz.sh brief "$FUZZ_SECONDS" >"$log" 2>&1
  grep -v '^fuzz: ' "$log"
  p=$(sed -n 's/^fuzz: \([0-9]*\) passed.*/\1/p' "$log"); f=$(sed -n 's/^fuzz: [0-9]* passed, \([0-9]*\) failed/\1/p' "$log")
  [ -z "$p$f" ] && f=1
  pass=$((pass + ${p:-0})); fail=$((fail + ${f:-0}))
  [ "${f:-0}" -ne 0 ] && bad="$bad fuzz"
fi
rm -f "$log"
[ -n "$bad" ] && echo "failed suites:$bad"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ] && [ "$pass" -gt 0 ]
