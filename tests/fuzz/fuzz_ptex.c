/* fuzz_ptex.c: libFuzzer target for the Ptex reader and cache.
 * SPDX-License-Identifier: Apache-2.0
 *
 * The input is written to a temporary file under /tmp (mkstemp; removed
 * again) and opened through a cache with a small memory limit, as a
 * renderer would.  If it opens, every metadata entry is read, every face
 * is read at every resolution up to its own (buffers over 1 MiB are
 * skipped, their texels still looked up) and a few single texels are
 * fetched with ptx_texture_texel.  Every input must end in a clean error
 * or in data: no crash, leak, hang or undefined behaviour, and no large
 * allocation (libFuzzer's -malloc_limit_mb catches those).  The seed
 * corpus is made by tests/fuzz/make_ptex_seeds.py.
 *
 * zlib's checksums make mutations inside compressed blocks almost always
 * fail early, which would leave the face table and the constant block
 * (the two blocks read at open) out of the fuzzer's reach.  So an input
 * whose magic is "Ptx!" instead of "Ptex" holds those two blocks
 * uncompressed (nfaces * 20 and nfaces * pixelsize bytes, where the
 * header's sizes say); they are compressed, the sizes and magic fixed,
 * and the result is what gets opened. */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "ptex.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void quiet(void *ud, const char *msg)
{
    int *n = ud;
    (*n)++;
    if (!msg || !*msg)
        abort(); /* a warning must say something */
}

static int write_all(int fd, const uint8_t *p, size_t n)
{
    while (n) {
        ssize_t w = write(fd, p, n);
        if (w <= 0)
            return -1;
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

static const int esize[] = {1, 1, 2, 4, 4, 8};

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* "Ptx!" inputs: compresses the raw face table and constant block.
 * Returns a malloc'd file image, or NULL to use the input as it is. */
static uint8_t *expand_raw(const uint8_t *in, size_t n, size_t *outlen)
{
    if (n < 68 || memcmp(in, "Ptx!", 4) != 0)
        return NULL;
    static const uint32_t dsize[] = {1, 2, 2, 4};
    uint32_t nfaces = get32(in + 24), ext = get32(in + 28);
    uint64_t ps = (uint64_t)dsize[get32(in + 12) & 3] * (uint32_t)(in[20] | in[21] << 8);
    uint64_t fi = (uint64_t)nfaces * 20, cd = (uint64_t)nfaces * ps, pos = 64 + (uint64_t)ext;
    if (pos > n || fi > n - pos || cd > n - pos - fi)
        return NULL;
    uLong zfi = compressBound((uLong)fi), zcd = compressBound((uLong)cd);
    uint8_t *out = malloc(n + zfi + zcd);
    if (!out)
        return NULL;
    memcpy(out, in, (size_t)pos);
    memcpy(out, "Ptex", 4);
    if (compress2(out + pos, &zfi, in + pos, (uLong)fi, 6) != Z_OK ||
        compress2(out + pos + zfi, &zcd, in + pos + fi, (uLong)cd, 6) != Z_OK) {
        free(out);
        return NULL;
    }
    put32(out + 32, (uint32_t)zfi);
    put32(out + 36, (uint32_t)zcd);
    size_t rest = n - (size_t)(pos + fi + cd);
    memcpy(out + pos + zfi + zcd, in + pos + fi + cd, rest);
    *outlen = (size_t)pos + zfi + zcd + rest;
    return out;
}

static unsigned touch(const void *p, size_t n)
{
    unsigned s = 0;
    for (size_t i = 0; i < n; i++)
        s += ((const uint8_t *)p)[i];
    return s;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[] = "/tmp/fuzz_ptex_XXXXXX";
    int fd = mkstemp(path);
    if (fd < 0)
        return 0;
    size_t rawlen = 0;
    uint8_t *raw = expand_raw(data, size, &rawlen);
    int ok = raw ? write_all(fd, raw, rawlen) == 0 : write_all(fd, data, size) == 0;
    free(raw);
    close(fd);
    if (!ok) {
        unlink(path);
        return 0;
    }
    int nwarn = 0;
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_bytes = 1u << 20;
    o.max_open_files = 1;
    o.premultiply = (int)(size & 1);
    o.warn = quiet;
    o.warn_ud = &nwarn;
    ptx_cache *c = NULL;
    ptx_err e;
    if (ptx_cache_new(&o, &c, &e) != 0) {
        unlink(path);
        return 0;
    }
    ptx_texture *t = NULL;
    volatile unsigned sink = 0;
    if (ptx_cache_get(c, path, &t, &e) != 0) {
        if (!strstr(e.msg, path))
            abort(); /* the error must name the file */
        ptx_cache_free(c);
        unlink(path);
        return 0;
    }
    const ptx_info *in = ptx_texture_info(t);
    int ps = ptx_dtype_size(in->datatype) * in->nchannels;

    int nm = ptx_meta_count(t);
    for (int k = 0; k < nm; k++) {
        ptx_meta m;
        if (ptx_meta_get(t, k, &m, &e) != 0)
            continue;
        sink += touch(m.data, (size_t)m.count * (size_t)esize[m.type]);
        if (m.type == PTX_MT_STRING)
            sink += (unsigned)strlen(m.data);
        ptx_meta m2;
        if (ptx_meta_find(t, m.key, &m2, &e) != 0)
            abort(); /* a key that was listed must be found */
    }

    const size_t maxbuf = 1u << 20;
    uint8_t *buf = malloc(maxbuf);
    float px[1024];
    int budget = 4000; /* face-resolution pairs per input, to bound the time */
    for (int f = 0; f < in->nfaces && budget > 0; f++) {
        const ptx_faceinfo *fi = ptx_texture_face(t, f);
        sink += touch(ptx_texture_const(t, f), (size_t)ps);
        for (int u = fi->ulog2; u >= 0 && budget > 0; u--)
            for (int v = fi->vlog2; v >= 0 && budget > 0; v--, budget--) {
                size_t bytes = ((size_t)1 << (u + v)) * (size_t)ps;
                if (buf && bytes <= maxbuf) {
                    ptx_data_kind kind;
                    if (ptx_texture_data(t, f, u, v, buf, 0, &kind, &e) != 0)
                        abort(); /* valid arguments: data or a fill, never an error */
                    sink += touch(buf, bytes < 4096 ? bytes : 4096);
                }
                int w = 1 << u, h = 1 << v;
                int nc = in->nchannels < 1024 ? in->nchannels : 1024;
                if (ptx_texture_texel(t, f, w - 1, h - 1, u, v, 0, nc, px, &e) != 0 ||
                    ptx_texture_texel(t, f, w / 2, 0, u, v, in->nchannels - 1, 4, px, &e) != 0)
                    abort();
            }
        /* out of range is refused */
        if (ptx_texture_texel(t, f, 0, 0, fi->ulog2 + 1, fi->vlog2, 0, 1, px, &e) != PTX_ERANGE)
            abort();
    }
    free(buf);
    if (nwarn > in->nfaces + 2)
        abort(); /* at most one warning per face, one for the metadata, one for the neighbours */
    (void)sink;
    ptx_texture_release(t);
    ptx_cache_free(c);
    unlink(path);
    return 0;
}
