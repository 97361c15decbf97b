#!/bin/sh
# run.sh: the benchmarks of `make bench`, in one run of well under a minute.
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
    # The image is EXR, written through OpenEXRCore, so OpenImageIO (0.4 s
    # of CPU and ~120 MB to load) is never loaded.  The two runs go round
    # five times and each keeps its fastest: wall times on a shared VM swing
    # by up to 2x, and the slow runs are the machine, not the renderer.
    REPS=${REYES_BENCH_REPS:-5}
    for rep in $(seq "$REPS"); do
        for run in 1 2; do
            th=$run
            t0=$(date +%s.%N)
            if ! (cd "$D" && "$OLDPWD/$BIN/reyes" render -q --threads $th \
                    --stats-json stats$run.json torus.rib); then
                echo "== renderer FAILED" >&2
                status=1
                continue
            fi
            t=$(awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { printf "%.3f", a - b }')
            j=$D/stats$run.json
            # the frame's own clock: total, and output (writing the image)
            tot=$(grep '"times"' "$j" | sed -n 's/.*"total": \([0-9.]*\).*/\1/p')
            out=$(grep '"times"' "$j" | sed -n 's/.*"output": \([0-9.]*\).*/\1/p')
            loop=$(awk -v a="$tot" -v b="$out" 'BEGIN { printf "%.3f", a - b }')
            eval "best=\${wall_$run:-}"
            if [ -z "$best" ] || awk -v a="$t" -v b="$best" 'BEGIN { exit !(a < b) }'; then
                eval "wall_$run=$t loop_$run=$loop out_$run=$out"
                eval "mp_$run=$(sed -n 's/.*"micropolygons": \([0-9]*\).*/\1/p' "$j")"
                eval "gr_$run=$(sed -n 's/.*"grids": \([0-9]*\).*/\1/p' "$j")"
                eval "rss_$run=$(sed -n 's/.*"peak_rss_bytes": \([0-9]*\).*/\1/p' "$j")"
            fi
        done
    done
    printf '%-8s %9s %9s %9s %10s %12s %9s\n' threads wall_s loop_s output_s grids mpolys/s peak_MB
    for run in 1 2; do
        eval "t=\${wall_$run:-}"
        [ -n "$t" ] || continue
        eval "l=\$loop_$run o=\$out_$run mp=\$mp_$run gr=\$gr_$run rss=\$rss_$run"
        label=$run
        awk -v th="$label" -v t="$t" -v l="$l" -v o="$o" -v gr="$gr" -v mp="$mp" -v rss="$rss" \
            'BEGIN { printf "%-8s %9.2f %9.2f %9.2f %10s %12.0f %9.1f\n", th, t, l, o, gr, mp / t, rss / 1048576 }'
    done
    t1=${wall_1:-}
    [ -n "$t1" ] && [ -n "${wall_2:-}" ] && awk -v a="$t1" -v b="$wall_2" \
        'BEGIN { printf "speed-up with 2 threads: %.2fx (target 1.8x)\n", a / b }'
    [ -n "${loop_1:-}" ] && [ -n "${loop_2:-}" ] && awk -v a="$loop_1" -v b="$loop_2" \
        'BEGIN { printf "the frame before output: %.2fx on 2 threads\n", a / b }'
    echo "(fastest of $REPS rounds each; loop_s: the frame from set-up to the last bucket;"
    echo " output_s: writing the image, compressed on as many threads as render)"
    [ -n "$t1" ] && awk -v a="$t1" \
        'BEGIN { printf "one thread vs Pixie (1.8 s): %.2fx its time (target 0.5x)\n", a / 1.8 }'
    echo
else
    echo "== renderer benchmark: $B/bench/torus_rib or $BIN/reyes not built, skipped" >&2
    status=1
fi
# --- end of renderer benchmark -----------------------------------------------

exit $status
