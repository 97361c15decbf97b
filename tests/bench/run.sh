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
    printf '%-8s %9s %9s %9s %10s %12s %9s\n' threads wall_s loop_s output_s grids mpolys/s peak_MB
    # Runs "1" and "2" are the benchmark.  "1*" and "2*" keep OpenImageIO
    # from loading while the buckets render (REYES_NO_PRELOAD: it loads when
    # the image is written, inside output_s), to show how the bucket loop
    # itself scales: the library's load is some 0.4 s of CPU that otherwise
    # competes with the second thread.
    t1=""
    l1=""
    n1=""
    for run in 1 2 '1*' '2*'; do
        th=${run%\*}
        np=""
        [ "$run" != "$th" ] && np=1
        t0=$(date +%s.%N)
        if ! (cd "$D" && REYES_NO_PRELOAD=$np "$OLDPWD/$BIN/reyes" render -q --threads $th \
                --stats-json stats$th$np.json torus.rib); then
            echo "== renderer FAILED" >&2
            status=1
            continue
        fi
        t=$(awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { printf "%.3f", a - b }')
        j=$D/stats$th$np.json
        mp=$(sed -n 's/.*"micropolygons": \([0-9]*\).*/\1/p' "$j")
        gr=$(sed -n 's/.*"grids": \([0-9]*\).*/\1/p' "$j")
        rss=$(sed -n 's/.*"peak_rss_bytes": \([0-9]*\).*/\1/p' "$j")
        # the frame's own clock: total, and output (writing the image)
        tot=$(grep '"times"' "$j" | sed -n 's/.*"total": \([0-9.]*\).*/\1/p')
        out=$(grep '"times"' "$j" | sed -n 's/.*"output": \([0-9.]*\).*/\1/p')
        loop=$(awk -v a="$tot" -v b="$out" 'BEGIN { printf "%.3f", a - b }')
        awk -v th="$run" -v t="$t" -v l="$loop" -v o="$out" -v gr="$gr" -v mp="$mp" -v rss="$rss" \
            'BEGIN { printf "%-8s %9.2f %9.2f %9.2f %10s %12.0f %9.1f\n", th, t, l, o, gr, mp / t, rss / 1048576 }'
        case $run in
        1) t1=$t ;;
        2) [ -n "$t1" ] && awk -v a="$t1" -v b="$t" \
               'BEGIN { printf "speed-up with 2 threads: %.2fx (target 1.8x)\n", a / b }' ;;
        '1*') n1=$loop ;;
        '2*') [ -n "$n1" ] && awk -v a="$n1" -v b="$loop" \
               'BEGIN { printf "the bucket loop alone (runs 1* and 2*): %.2fx on 2 threads\n", a / b }' ;;
        esac
    done
    echo "(loop_s: the frame from set-up to the last bucket; output_s: writing the image on one"
    echo " thread, and in runs 1* and 2* loading OpenImageIO too)"
    [ -n "$t1" ] && awk -v a="$t1" \
        'BEGIN { printf "one thread vs Pixie (1.8 s): %.2fx its time (target 0.5x)\n", a / 1.8 }'
    echo
else
    echo "== renderer benchmark: $B/bench/torus_rib or $BIN/reyes not built, skipped" >&2
    status=1
fi
# --- end of renderer benchmark -----------------------------------------------

exit $status
