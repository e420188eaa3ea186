#!/bin/sh
# The libFuzzer harnesses (docs/fuzzing.md), after `make fuzz`:
#   sh tools/fuzz.sh brief SECONDS   each harness SECONDS on a copy of its corpus (make test);
#                                    one line per harness, then "fuzz: N passed, N failed"
#   sh tools/fuzz.sh long SECONDS    each harness SECONDS on build-fuzz/corpus/NAME (kept
#                                    between runs), then what adds coverage is merged into
#                                    the committed corpus tests/fuzz/NAME/ (make fuzz-long)
#   sh tools/fuzz.sh runs N          the same, N executions each instead of a time
#   sh tools/fuzz.sh merge 0         only the merge of build-fuzz/corpus/NAME, no run
# NAME may follow to run one harness only. A crash stops the harness: its input is
# left in build-fuzz/crash-NAME-* and the run fails (exit 1).
set -u
mode=${1:-}; amount=${2:-}; only=${3:-}
case "$mode" in brief|long|runs|merge) ;; *) echo "usage: tools/fuzz.sh brief|long|runs|merge N [NAME]" >&2; exit 2 ;; esac
case "$amount" in ''|*[!0-9]*) echo "tools/fuzz.sh: \"$amount\" is not a whole number" >&2; exit 2 ;; esac
FZ=build-fuzz
# A harness's corpus: its committed directory; the two trace harnesses also share
# the seed traces tools/make-traces.sh writes and each other's corpus, so that each
# commits only what the other's inputs do not already cover for it.
seeds() {
  echo "tests/fuzz/$1"
  case "$1" in
    reader) echo traces/fuzz-corpus tests/fuzz/replay ;;
    replay) echo traces/fuzz-corpus tests/fuzz/reader ;;
  esac
}
# Longest input each harness is given (libFuzzer's -max_len): keeps executions fast and
# the committed corpora small.
max_len() {
  case "$1" in config) echo 2048 ;; codec) echo 4096 ;; *) echo 8192 ;; esac
}
# Copies into tests/fuzz/NAME only the inputs of a working corpus that add coverage to
# what the harness already has (the committed corpus and the seeds): libFuzzer's
# -merge=1 into a directory that starts with those, keeping what it added. Coverage
# here is edges only (-use_counters=0, not hit counts): one input per new edge keeps
# the committed corpora small; the working corpus keeps everything.
merge() {
  out=$(mktemp -d)
  for d in $(seeds "$2"); do cp "$d"/* "$out"/ 2>/dev/null; done
  ls "$out" | sort > "$out.before"
  if "$1" -merge=1 -use_counters=0 -max_len="$(max_len "$2")" "$out" "$3" >"$log" 2>&1; then
    ls "$out" | sort | comm -13 "$out.before" - | while read -r f; do cp "$out/$f" "tests/fuzz/$2/"; done
  else
    echo "---- merge failed: $1"; tail -n 20 "$log"
  fi
  rm -rf "$out" "$out.before"
}
pass=0; fail=0
log=$(mktemp)
for fz in "$FZ"/fuzz_*; do
  [ -x "$fz" ] || continue
  name=${fz#"$FZ"/fuzz_}
  [ -n "$only" ] && [ "$only" != "$name" ] && continue
  if [ "$mode" = brief ]; then work=$(mktemp -d); else work=$FZ/corpus/$name; fi
  mkdir -p "$work" "tests/fuzz/$name"
  for d in $(seeds "$name"); do cp "$d"/* "$work"/ 2>/dev/null; done
  if [ "$mode" = merge ]; then
    merge "$fz" "$name" "$work"
    echo "     tests/fuzz/$name: $(ls "tests/fuzz/$name" | wc -l) inputs, $(cat "tests/fuzz/$name"/* 2>/dev/null | wc -c) bytes"
    continue
  fi
  if [ "$mode" = runs ]; then limit="-runs=$amount"; else limit="-max_total_time=$amount"; fi
  if "$fz" $limit -max_len="$(max_len "$name")" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$FZ/crash-$name-" "$work" >"$log" 2>&1; then
    n=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    secs=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log")
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
    pass=$((pass + 1))
    echo "ok   $fz ($n executions in ${secs:-$amount} s, $rate exec/s, no crash)"
    if [ "$mode" != brief ]; then
      merge "$fz" "$name" "$work"
      echo "     tests/fuzz/$name: $(ls "tests/fuzz/$name" | wc -l) inputs, $(cat "tests/fuzz/$name"/* 2>/dev/null | wc -c) bytes"
    fi
  else
    fail=$((fail + 1))
    echo "---- FAILED: $fz (the input is in $FZ/crash-$name-*)"; tail -n 40 "$log"
  fi
  [ "$mode" = brief ] && rm -rf "$work"
done
rm -f "$log"
echo "fuzz: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
