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
# The trace reader's fuzz harness, briefly, on a copy of the seed corpus (libFuzzer
# writes new inputs into its corpus directory). A crash fails the run.
fz=build-fuzz/fuzz_reader
if [ -x "$fz" ] && [ "${FUZZ_SECONDS:-0}" -gt 0 ]; then
  corpus=$(mktemp -d)
  cp traces/fuzz-corpus/* "$corpus"/ 2>/dev/null
  if "$fz" -max_total_time="$FUZZ_SECONDS" -print_final_stats=1 "$corpus" >"$log" 2>&1; then
    pass=$((pass + 1))
    echo "ok   $fz ($(sed -n 's/^stat::number_of_executed_units: *//p' "$log") executions in ${FUZZ_SECONDS} s, no crash)"
  else
    fail=$((fail + 1)); bad="$bad $fz"
    echo "---- FAILED: $fz"; tail -n 40 "$log"
  fi
  rm -rf "$corpus"
fi
rm -f "$log"
[ -n "$bad" ] && echo "failed suites:$bad"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ] && [ "$pass" -gt 0 ]
