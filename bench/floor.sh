#!/usr/bin/env bash
# The closed-loop benchmark in one run, each case per 1 ms tick and over the
# bare floor loop of its vehicle (issue 16's table): runs
# `cargo bench -p firmware-sim --bench closed_loop` (criterion medians).
#   bench/floor.sh [FILTER]      e.g. bench/floor.sh hover
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -p firmware-sim --bench closed_loop -- --noplot "$@" 2>/dev/null | awk '
  function us(v, unit) { return unit == "ms" ? v * 1000 : unit == "s" ? v * 1e6 : unit == "ns" ? v / 1000 : v }
  /^closed_loop\// { name = $1; sub(/^closed_loop\//, "", name) }
  /time:/ {
    for (i = 1; i <= NF; i++) if ($i == "time:") { v = $(i + 3); u = $(i + 4) }
    secs = name; sub(/^[a-z]+_/, "", secs); sub(/s.*/, "", secs)
    tick[name] = us(v, u) / (secs * 1000); order[++n] = name
  }
  END {
    printf "%-24s %12s %10s\n", "case", "us per tick", "x floor"
    for (k = 1; k <= n; k++) {
      c = order[k]; rotors = c; f = "floor_10s"
      if (c ~ /_6_rotors$/) f = "floor_10s_6_rotors"; else if (c ~ /_12_rotors$/) f = "floor_10s_12_rotors"
      ratio = (f in tick) ? sprintf("%.2f", tick[c] / tick[f]) : "-"
      printf "%-24s %12.3f %10s\n", c, tick[c], ratio
    }
  }'
