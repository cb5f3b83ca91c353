#!/usr/bin/env bash
# The four figures of issue 21 (docs/performance.md, "Fast design loops"):
#   1. `cprrm simulate --no-figures --quiet` (paper case, trace.csv written), instructions
#   2. the library run without a trace (`examples/paper_case --no-trace`), instructions
#   3. one run inside `cprrm sweep --threads 1`: (9-run sweep - 2-run sweep) / 7, instructions
#   4. criterion `sim/paper_case` (the traced library run), wall time
# plus `cprrm simulate --preset ipanema1 --no-figures --quiet`, rigid and
# `--cable elastic`, instructions, and criterion's `sim/ipanema1_rigid_5s` and
# `sim/ipanema1_elastic_5s` in the same bench run as `sim/paper_case`
# (issue 17, docs/performance.md "ipanema1 closed loop").
#
# Instruction counts come from `valgrind --tool=callgrind`'s "Collected" line
# and repeat exactly for one binary; the criterion figure is wall time on
# whatever machine runs this.
#
# Usage: scripts/bench.sh [--no-build] [--no-criterion] [--cli BINARY] [--example BINARY]
#   --cli / --example measure other builds (e.g. an older commit's) instead of
#   this checkout's target/release binaries.
set -euo pipefail
cd "$(dirname "$0")/.."

build=1 criterion=1 ipanema=1
cli=target/release/cprrm
example=target/release/examples/paper_case
while [ $# -gt 0 ]; do
    case "$1" in
        --no-build) build=0 ;;
        --no-criterion) criterion=0 ;;
        --no-ipanema) ipanema=0 ;;
        --cli) cli="$2"; shift ;;
        --example) example="$2"; shift ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
    shift
done

if [ "$build" = 1 ]; then
    cargo build --release -p cprrm-cli -p cprrm-scenario --example paper_case >&2
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Instructions of one command, from callgrind's "Collected" line.
instructions() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 >/dev/null \
        | sed -n 's/.*Collected : *\([0-9]*\).*/\1/p'
}
millions() { awk -v n="$1" 'BEGIN { printf "%.1f M", n / 1e6 }'; }

sim=$(instructions "$cli" simulate --no-figures --quiet --out "$tmp/sim")
echo "cprrm simulate --no-figures --quiet (paper, trace.csv): $(millions "$sim") instructions"

if [ -x "$example" ]; then
    lib=$(instructions "$example" --no-trace)
    echo "examples/paper_case --no-trace (library run, no trace): $(millions "$lib") instructions"
fi

s9=$(instructions "$cli" sweep --vary controller.kp=40:120:9 --threads 1 --quiet --out "$tmp/s9")
s2=$(instructions "$cli" sweep --vary controller.kp=40:120:2 --threads 1 --quiet --out "$tmp/s2")
echo "one run inside cprrm sweep --threads 1 ((9 runs - 2 runs) / 7): $(millions $(( (s9 - s2) / 7 ))) instructions"

if [ "$ipanema" = 1 ]; then
    ip=$(instructions "$cli" simulate --preset ipanema1 --no-figures --quiet --out "$tmp/ip")
    echo "cprrm simulate --preset ipanema1 --no-figures --quiet: $(millions "$ip") instructions"
    ipe=$(instructions "$cli" simulate --preset ipanema1 --cable elastic --no-figures --quiet --out "$tmp/ipe")
    echo "cprrm simulate --preset ipanema1 --cable elastic --no-figures --quiet: $(millions "$ipe") instructions"
fi

if [ "$criterion" = 1 ]; then
    filter='sim/paper_case'
    [ "$ipanema" = 1 ] && filter='sim/(paper_case|ipanema1_rigid_5s|ipanema1_elastic_5s)$'
    cargo bench -p cprrm-scenario --bench sim -- --noplot "$filter" 2>/dev/null \
        | grep -E '^sim/.*time:' \
        | sed -n 's/^\(sim\/[a-z0-9_]*\).*time: *\[\([^]]*\)\].*/criterion \1: [\2] (low, estimate, high)/p'
fi
