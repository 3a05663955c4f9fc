#!/usr/bin/env bash
# The default identification as a user runs it (issue 13, bench/README.md):
# `dynacc identify MEASURED.csv --json` with every servo parameter and the
# nuisance set, on
#   blind:     the default machine with Y Kv -13 %, A Kv +6 %, A backlash
#              0.01 deg, 1 um noise, seed 4242;
#   machine-b: machine B's shipped measurement (cases/measured).
# Prints one line per case: wall time, simulations, time per simulation,
# iterations, unknowns held, RMS, converged. The sensitivity tables of the CE
# start come from the cache (run once before timing, as a user's second run
# does). usage: bench/identify_cli.sh PATH/TO/dynacc [SOURCE_DIR] [--no-screen]
set -eu
bin=${1:?usage: identify_cli.sh PATH/TO/dynacc [SOURCE_DIR] [extra identify options]}
src=${2:-$(cd "$(dirname "$0")/.." && pwd)}
shift $(( $# >= 2 ? 2 : 1 ))
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" simulate --set Y.kv*=0.87 --set A.kv*=1.06 --set A.backlash=0.01 --noise-um 1 --seed 4242 \
  --out "$tmp/blind.csv" > /dev/null
run() { # NAME [CASE] MEASURED.csv [options]
  local name=$1; shift
  case "$1" in *.yaml) "$bin" sensitivity "$1" > /dev/null 2>&1 || true ;; *) "$bin" sensitivity > /dev/null 2>&1 || true ;; esac
  local t0 t1
  t0=$(date +%s.%N)
  "$bin" identify "$@" --json > "$tmp/$name.json" || true
  t1=$(date +%s.%N)
  jq -r --arg name "$name" --arg wall "$(echo "$t1 - $t0" | bc)" \
    '"\($name): \($wall | tonumber | . * 10 | round / 10) s wall (process), \(.run.simulations) simulations, \(.run.s_per_simulation * 1000 | round) ms per simulation, \(.iterations) iterations, \(.run.held) of \(.run.unknowns) held, rms \(.rms_um * 1000 | round / 1000) um, converged \(.converged)"' \
    "$tmp/$name.json"
}
run blind "$tmp/blind.csv" "$@"
run machine-b "$src/cases/machine-b.yaml" "$src/cases/measured/machine-b-piece1.csv" "$@"
