#!/bin/sh
# mk/deps.sh: make sure the build's libraries and tools are on this machine.
# Run by every top-level make goal. When something is missing it installs the
# Debian packages as root, or prints the exact command for a user who is not.
# Silent when everything is present, so it costs nothing on a set-up machine.
# `mk/deps.sh fuzz` (make fuzz) also wants clang with its libFuzzer runtime.
PKGS="libosd-dev libopenimageio-dev libopenexr-dev openimageio-tools zlib1g-dev libdeflate-dev libcriterion-dev"
[ "${1:-}" = fuzz ] && PKGS="$PKGS clang libclang-rt-dev"
INSTALL="apt-get update && apt-get install -y --no-install-recommends $PKGS"

missing=""
have_header() { [ -f "/usr/include/$1" ] || [ -f "/usr/local/include/$1" ]; }
have_header opensubdiv/far/topologyRefiner.h || missing="$missing OpenSubdiv"
have_header OpenImageIO/imageio.h            || missing="$missing OpenImageIO"
have_header OpenEXR/openexr.h                || missing="$missing OpenEXR"
have_header zlib.h                           || missing="$missing zlib"
have_header libdeflate.h                     || missing="$missing libdeflate"
have_header criterion/criterion.h            || missing="$missing Criterion"
command -v oiiotool >/dev/null 2>&1          || missing="$missing oiiotool"
command -v idiff >/dev/null 2>&1             || missing="$missing idiff"
if [ "${1:-}" = fuzz ]; then
    if ! command -v clang >/dev/null 2>&1; then
        missing="$missing clang"
    elif [ ! -f "$(clang -print-resource-dir)/lib/linux/libclang_rt.fuzzer-$(uname -m).a" ]; then
        missing="$missing libFuzzer"
    fi
fi

[ -z "$missing" ] && exit 0

echo "deps: missing:$missing" >&2
if [ "$(id -u)" = 0 ]; then
    echo "deps: installing: $INSTALL" >&2
    sh -c "$INSTALL" || { echo "deps: apt-get failed; see its output above" >&2; exit 1; }
    exit 0
fi
echo "deps: run this as root, then run make again:" >&2
echo "  $INSTALL" >&2
exit 1
