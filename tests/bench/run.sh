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
# (to be added here: the renderer benchmark of issue 6, using $BIN/reyes and
#  the scene from $B/bench/torus_rib)
# --- end of renderer benchmark -----------------------------------------------

exit $status
