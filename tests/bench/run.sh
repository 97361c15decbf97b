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
    # of CPU and ~120 MB to load) is never loaded.  The runs go round five
    # times and each kind keeps its fastest: wall times on a shared VM swing
    # by up to 2x, and the slow runs are the machine, not the renderer.
    #
    # A speed-up is only as good as the second vCPU: on this machine kind
    # one vCPU is at times some 40 % slower than the other, alone or not
    # (taskset -c 1 on one thread: 1.01-1.06 s while -c 0 took 0.74-0.80),
    # and which one, and for how long, changes from second to second; then
    # no program reaches 1.8x.  So each round also renders the frame twice
    # at once, one thread pinned to each vCPU (the "cpuN" rows): two
    # processes that share nothing are what two threads could do at best
    # in that round, and "reached" is the share of it the two-thread run
    # got, which is the renderer's own scaling.
    REPS=${REYES_BENCH_REPS:-5}
    pair=
    if command -v taskset > /dev/null 2>&1 && [ "$(nproc 2> /dev/null)" = 2 ]; then
        pair=yes
    fi
    rounds=$D/rounds.txt
    : > "$rounds"
    # keep RUN SECONDS: the run's figures if it is the fastest of its kind
    keep() {
        j=$D/stats_$1.json
        # the frame's own clock: total, and output (writing the image)
        tot=$(grep '"times"' "$j" | sed -n 's/.*"total": \([0-9.]*\).*/\1/p')
        out=$(grep '"times"' "$j" | sed -n 's/.*"output": \([0-9.]*\).*/\1/p')
        loop=$(awk -v a="$tot" -v b="$out" 'BEGIN { printf "%.3f", a - b }')
        eval "best=\${wall_$1:-}"
        if [ -z "$best" ] || awk -v a="$2" -v b="$best" 'BEGIN { exit !(a < b) }'; then
            eval "wall_$1=$2 loop_$1=$loop out_$1=$out"
            eval "mp_$1=$(sed -n 's/.*"micropolygons": \([0-9]*\).*/\1/p' "$j")"
            eval "gr_$1=$(sed -n 's/.*"grids": \([0-9]*\).*/\1/p' "$j")"
            eval "rss_$1=$(sed -n 's/.*"peak_rss_bytes": \([0-9]*\).*/\1/p' "$j")"
        fi
    }
    # render RUN THREADS [PIN...]: one timed render; prints its seconds
    render() {
        r=$1 th=$2
        shift 2
        t0=$(date +%s.%N)
        if ! (cd "$D" && "$@" "$OLDPWD/$BIN/reyes" render -q --threads $th -o "torus_$r.exr" \
                --stats-json "stats_$r.json" torus.rib); then
            echo "== renderer FAILED ($r)" >&2
            echo "-"
            return 1
        fi
        awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { printf "%.3f\n", a - b }'
    }
    for rep in $(seq "$REPS"); do
        line=$rep
        for run in 1 2; do
            t=$(render $run $run) || status=1
            line="$line $t"
            [ "$t" = - ] || keep $run "$t"
        done
        if [ -n "$pair" ]; then
            render cpu0 1 taskset -c 0 > "$D/t_cpu0" &
            render cpu1 1 taskset -c 1 > "$D/t_cpu1" || status=1
            wait $! || status=1
            for run in cpu0 cpu1; do
                t=$(cat "$D/t_$run")
                line="$line $t"
                [ "$t" = - ] || keep $run "$t"
            done
        fi
        echo "$line" >> "$rounds"
    done
    printf '%-8s %9s %9s %9s %10s %12s %9s\n' threads wall_s loop_s output_s grids mpolys/s peak_MB
    for run in 1 2 ${pair:+cpu0 cpu1}; do
        eval "t=\${wall_$run:-}"
        [ -n "$t" ] || continue
        eval "l=\$loop_$run o=\$out_$run mp=\$mp_$run gr=\$gr_$run rss=\$rss_$run"
        label=$run
        case $run in cpu*) label="1 ($run)" ;; esac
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
    if [ -n "$pair" ]; then
        # per round: the pair's two rates added (1 / (1/cpu0 + 1/cpu1)),
        # that as a speed-up over the faster vCPU, and what two threads reached of it
        echo "per round, s: 1 thread, 2 threads; the pair at once on cpu0, cpu1 | 2 threads at best | reached"
        awk 'NF == 5 && $2 != "-" && $3 != "-" && $4 != "-" && $5 != "-" {
                best = 1 / (1 / $4 + 1 / $5); fast = $4 < $5 ? $4 : $5
                r = best / $3; n++; sum += r; if (n == 1 || r < lo) lo = r; if (r > hi) hi = r
                printf "  round %d: %5.2f %5.2f %5.2f %5.2f | %5.2f (%.2fx) | %3.0f %%\n",
                       $1, $2, $3, $4, $5, best, fast / best, 100 * r }
             END { if (n) printf "two threads reached %.0f-%.0f %% (mean %.0f %%) of the pair, its two rates added;\n" \
                                 "1.8x needs 90 %% of two equal vCPUs\n", 100 * lo, 100 * hi, 100 * sum / n }' "$rounds"
    fi
    [ -n "$t1" ] && awk -v a="$t1" \
        'BEGIN { printf "one thread vs Pixie (1.8 s): %.2fx its time (target 0.5x)\n", a / 1.8 }'
    echo
else
    echo "== renderer benchmark: $B/bench/torus_rib or $BIN/reyes not built, skipped" >&2
    status=1
fi
# --- end of renderer benchmark -----------------------------------------------

exit $status
