#!/bin/sh
# run.sh: the benchmarks of `make bench`, in one run of about two minutes.
#
#   sh tests/bench/run.sh BUILD_DIR BIN_DIR
#
# BUILD_DIR holds the benchmark programs (BUILD_DIR/bench/NAME, built by
# the Makefile from tests/bench/NAME.c), BIN_DIR the executables (reyes,
# ptex).  Run from the project root.  Each benchmark prints its own table;
# the exit status is non-zero if a benchmark that ran failed.

set -u
if [ $# -ne 2 ]; then
    echo "usage: sh tests/bench/run.sh BUILD_DIR BIN_DIR" >&2
    exit 2
fi
B=$1
BIN=$2
status=0

# run NAME [ARGS...]: runs BUILD_DIR/bench/NAME if it was built, timed.
run() {
    name=$1
    shift
    exe=$B/bench/$name
    if [ ! -x "$exe" ]; then
        echo "== $name: not built ($exe), skipped"
        return 0
    fi
    echo "== $name $*"
    t0=$(date +%s)
    if ! "$exe" "$@"; then
        echo "== $name FAILED" >&2
        status=1
    fi
    echo "== $name: $(($(date +%s) - t0)) s"
    echo
}

# Ptex filters (issue 4): reference, fast and grid lookups per second for
# every filter type on the 1024-face benchmark texture (~25 s).  The
# fast-vs-reference figure over 10^6 queries per file and configuration is
# `ptex_filter_bench --compare 1000000`, too long for this run.
if [ -x "$B/bench/ptex_filter_bench" ]; then
    run ptex_filter_bench
else
    echo "== ptex_filter_bench: not built ($B/bench/ptex_filter_bench)" >&2
    status=1
fi

# OpenSubdiv shim and Ptex reader, when built.
run osd_bench
run ptex_read_bench

# --- renderer benchmark ------------------------------------------------------
# Issue 6: a displaced Catmull-Clark torus (24 x 12 faces, sine displacement,
# plastic, 1920x1080, PixelSamples 4 4, ShadingRate 1, gaussian 2 2) with
# 1 and 2 threads.  Reference points measured on this machine kind: Pixie
# 1.8 s on one thread and 1.3 s on two, Aqsis 6.3 s on one; the target is at
# most half of Pixie's time on one thread and a 1.8x speed-up on two.
if [ -x "$B/bench/torus_rib" ] && [ -x "$BIN/reyes" ]; then
    D=$B/bench/torus
    mkdir -p "$D"
    "$B/bench/torus_rib" > "$D/torus.rib"
    echo "== renderer: displaced torus, 1920x1080, 4x4 samples"
    printf '%-8s %9s %10s %12s %9s\n' threads wall_s grids mpolys/s peak_MB
    t1=""
    for th in 1 2; do
        t0=$(date +%s.%N)
        if ! (cd "$D" && "$OLDPWD/$BIN/reyes" render -q --threads $th --stats-json stats$th.json torus.rib); then
            echo "== renderer FAILED" >&2
            status=1
            continue
        fi
        t=$(awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { printf "%.3f", a - b }')
        j=$D/stats$th.json
        mp=$(sed -n 's/.*"micropolygons": \([0-9]*\).*/\1/p' "$j")
        gr=$(sed -n 's/.*"grids": \([0-9]*\).*/\1/p' "$j")
        rss=$(sed -n 's/.*"peak_rss_bytes": \([0-9]*\).*/\1/p' "$j")
        awk -v th=$th -v t="$t" -v gr="$gr" -v mp="$mp" -v rss="$rss" \
            'BEGIN { printf "%-8s %9.2f %10s %12.0f %9.1f\n", th, t, gr, mp / t, rss / 1048576 }'
        [ $th = 1 ] && t1=$t
        [ $th = 2 ] && [ -n "$t1" ] && awk -v a="$t1" -v b="$t" \
            'BEGIN { printf "speed-up with 2 threads: %.2fx (target 1.8x)\n", a / b }'
    done
    [ -n "$t1" ] && awk -v a="$t1" \
        'BEGIN { printf "one thread vs Pixie (1.8 s): %.2fx its time (target 0.5x)\n", a / 1.8 }'
    echo
else
    echo "== renderer benchmark: $B/bench/torus_rib or $BIN/reyes not built, skipped" >&2
    status=1
fi
# --- end of renderer benchmark -----------------------------------------------

exit $status
