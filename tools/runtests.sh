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
rm -f "$log"
[ -n "$bad" ] && echo "failed suites:$bad"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ] && [ "$pass" -gt 0 ]
