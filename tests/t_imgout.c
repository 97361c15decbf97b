/* t_imgout.c: the image writer (imgout.c), for OpenEXR through OpenEXRCore.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Images are written with ry_img_write and read back through OpenImageIO
 * (ry_img_read), a different library from the one that wrote them; the
 * header's windows and attributes are read byte by byte (tu_exr_attr).
 * Pixel values are multiples of 1/1024 below 2, which half floats hold
 * exactly, so every comparison is exact. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "imgout.h"
#include "testutil.h"

enum { W = 21, H = 37, NCH = 3 };

static float value(int x, int y, int c) { return (float)(x + W * y) / 1024.f + 0.25f * c; }

static char *join(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *p = malloc(n);
    snprintf(p, n, "%s/%s", dir, name);
    return p;
}

/* The directory holds exactly these names (`ls -A`, one a line). */
static void assert_listing(const char *dir, const char *want)
{
    char *out = NULL;
    tu_run(&out, NULL, "ls -A '%s'", dir);
    cr_assert_str_eq(out, want, "%s holds: %s", dir, out);
    free(out);
}

static int32_t le32(const unsigned char *v) { return (int32_t)(v[0] | v[1] << 8 | v[2] << 16 | (uint32_t)v[3] << 24); }

/* A spec of w x h pixels, nch channels, no alpha or depth channel. */
static ry_img_spec plain_spec(int w, int h, int nch, ry_pixtype type, int threads,
                              const char *comp)
{
    ry_img_spec spec;
    memset(&spec, 0, sizeof spec);
    spec.width = w;
    spec.height = h;
    spec.nchannels = nch;
    spec.alpha_channel = spec.z_channel = -1;
    spec.type = type;
    spec.threads = threads;
    spec.compression = comp;
    return spec;
}

/* Writes px as spec says to path and reads it back through OpenImageIO. */
static float *write_read(const char *path, const ry_img_spec *spec, const float *px, int *w,
                         int *h, int *nch)
{
    ry_err err;
    cr_assert_eq(ry_img_write(path, spec, px, &err), 0, "%s", err.msg);
    float *back = NULL;
    cr_assert_eq(ry_img_read(path, w, h, nch, &back, &err), 0, "%s", err.msg);
    return back;
}

/* Writes the test image as `type` on `threads` threads, with compression
 * `comp` (NULL: the default, ZIP) whose header byte is `comp_byte`:
 * channels named out of alphabetical order (EXR stores them sorted), rows
 * not a multiple of a chunk, placed at (5, 7) inside a 40 x 50 display
 * window.  Pixels must come back within tol (0 for lossless). */
static void write_and_check_as(ry_pixtype type, int threads, const char *comp, int comp_byte,
                               float tol)
{
    char *dir = tu_tmpdir("exr");
    char *path = join(dir, "t.exr");
    float *px = malloc(sizeof(float) * W * H * NCH);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < NCH; c++)
                px[(y * W + x) * NCH + c] = value(x, y, c);
    static const char *const names[NCH] = {"u", "t", "s"};
    static const ry_img_meta meta[] = {{"reyes:test", "hello"}, {"Software", "t_imgout"}};
    ry_img_spec spec = plain_spec(W, H, NCH, type, threads, comp);
    spec.full_width = 40;
    spec.full_height = 50;
    spec.x_origin = 5;
    spec.y_origin = 7;
    spec.channel_names = names;
    spec.meta = meta;
    spec.nmeta = 2;
    int w, h, nch;
    float *back = write_read(path, &spec, px, &w, &h, &nch);
    cr_assert_eq(w, W);
    cr_assert_eq(h, H);
    cr_assert_eq(nch, NCH);
    /* in the file, and so as OpenImageIO reads them: s t u */
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < NCH; c++) {
                float got = back[(y * W + x) * NCH + c], want = value(x, y, NCH - 1 - c);
                cr_assert(fabsf(got - want) <= tol, "%s: pixel %d %d channel %s: %g, wrote %g",
                          comp ? comp : "default", x, y, names[NCH - 1 - c], got, want);
            }

    size_t len;
    unsigned char *b = (unsigned char *)tu_read_file(path, &len);
    cr_assert_not_null(b);
    const char *ty;
    unsigned size;
    const unsigned char *v = tu_exr_attr(b, len, "dataWindow", &ty, &size);
    cr_assert(v && size == 16);
    cr_assert_eq(le32(v), 5);
    cr_assert_eq(le32(v + 4), 7);
    cr_assert_eq(le32(v + 8), 5 + W - 1);
    cr_assert_eq(le32(v + 12), 7 + H - 1);
    v = tu_exr_attr(b, len, "displayWindow", &ty, &size);
    cr_assert(v && size == 16);
    cr_assert_eq(le32(v + 8), 39);
    cr_assert_eq(le32(v + 12), 49);
    v = tu_exr_attr(b, len, "compression", &ty, &size);
    cr_assert(v && size == 1);
    cr_assert_eq(v[0], comp_byte, "compression %d, not %d (%s)", v[0], comp_byte,
                 comp ? comp : "default");
    v = tu_exr_attr(b, len, "reyes:test", &ty, &size);
    cr_assert(v, "the metadata is missing");
    cr_assert_str_eq(ty, "string");
    cr_assert(size == 5 && !memcmp(v, "hello", 5));
    /* channel list: name\0, int32 type (1 half, 2 float), then 12 bytes */
    v = tu_exr_attr(b, len, "channels", &ty, &size);
    cr_assert(v);
    cr_assert_str_eq((const char *)v, "s");
    cr_assert_eq(le32(v + 2), type == RY_PIX_HALF ? 1 : 2);

    free(b);
    free(back);
    free(px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

static void write_and_check(ry_pixtype type, int threads)
{
    write_and_check_as(type, threads, NULL, 3 /* ZIP */, 0);
}

Test(imgout, exr_half_round_trips_pixels_windows_and_metadata) { write_and_check(RY_PIX_HALF, 1); }

Test(imgout, exr_float_on_three_threads_round_trips) { write_and_check(RY_PIX_FLOAT, 3); }

/* The Display "compression" names, with their header bytes (the OpenEXR
 * file layout's enum).  The lossless ones give back every bit; PXR24 keeps
 * halves whole and floats to 15 fraction bits (under 2^-15 of values
 * below 2); B44 packs 4x4 blocks of halves lossily, close on this smooth
 * ramp. */
Test(imgout, exr_compressions_round_trip)
{
    static const struct { const char *name; int byte; float tol_half, tol_float; } cases[] = {
        {"none", 0, 0, 0}, {"rle", 1, 0, 0},   {"zips", 2, 0, 0},
        {"ZIP", 3, 0, 0},  {"piz", 4, 0, 0},   {"pxr24", 5, 0, 1.0f / 32768},
        {"b44", 6, 0.01f, -1}, {"b44a", 7, 0.01f, -1},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        write_and_check_as(RY_PIX_HALF, 2, cases[k].name, cases[k].byte, cases[k].tol_half);
        if (cases[k].tol_float >= 0) /* B44 compresses only halves */
            write_and_check_as(RY_PIX_FLOAT, 2, cases[k].name, cases[k].byte, cases[k].tol_float);
    }
}

/* A ZIP chunk that would not shrink is stored as packed (readers tell by
 * its size), so noise must come back whole from a file a little larger
 * than its pixels, and a file of noise rows above smooth ones must mix
 * both kinds of chunk.  Floats from random bits do not compress. */
static float noise(uint32_t i)
{
    uint32_t h = i * 0x9e3779b1u;
    h ^= h >> 15;
    h *= 0x85ebca77u;
    h ^= h >> 13;
    return ldexpf((float)(h & 0xffffff), -(int)(h >> 28) - 20);
}

/* The scan-line chunks of a single-part EXR file: each one's first row
 * and the size of its stored data (the header, then the offset table,
 * then per chunk: int32 y, int32 size, data; OpenEXR's file layout). */
static int exr_chunks(const unsigned char *b, size_t len, int nchunks, int *y, int *size)
{
    size_t p = 8; /* magic, version */
    while (p < len && b[p]) {
        p += strlen((const char *)b + p) + 1;             /* name */
        p += strlen((const char *)b + p) + 1;             /* type */
        if (p + 4 > len)
            return -1;
        p += 4 + (size_t)(uint32_t)le32(b + p);           /* size, value */
    }
    p++; /* the header's end */
    for (int k = 0; k < nchunks; k++) {
        if (p + 8 * (size_t)(k + 1) > len)
            return -1;
        uint64_t off = (uint64_t)(uint32_t)le32(b + p + 8 * k) |
                       (uint64_t)(uint32_t)le32(b + p + 8 * k + 4) << 32;
        if (off + 8 > len)
            return -1;
        y[k] = le32(b + off);
        size[k] = le32(b + off + 4);
    }
    return 0;
}

static void noise_round_trip(const char *comp, int noisy_rows)
{
    enum { NW = 50, NH = 40, NC = 4 };
    char *dir = tu_tmpdir("exrnoise");
    char *path = join(dir, "n.exr");
    float *px = malloc(sizeof(float) * NW * NH * NC);
    for (int i = 0; i < NW * NH * NC; i++)
        px[i] = i / (NW * NC) < noisy_rows ? noise((uint32_t)i) : (float)(i % 7) / 8;
    ry_img_spec spec = plain_spec(NW, NH, NC, RY_PIX_FLOAT, 2, comp);
    spec.alpha_channel = 3;
    int w, h, nch;
    float *back = write_read(path, &spec, px, &w, &h, &nch);
    cr_assert(w == NW && h == NH && nch == NC);
    for (int i = 0; i < NW * NH * NC; i++)
        cr_assert(back[i] == px[i], "%s: value %d: %.9g, wrote %.9g", comp, i, back[i], px[i]);
    size_t len;
    char *b = tu_read_file(path, &len);
    cr_assert_not_null(b);
    /* each chunk of noise rows only is stored at its raw size; each of
     * smooth rows only is smaller (ZIP: 16 rows a chunk, ZIPS: 1) */
    int rows = !strcmp(comp, "zips") ? 1 : 16, nchunks = (NH + rows - 1) / rows;
    int y[NH], size[NH], noise_chunks = 0, smooth_chunks = 0;
    cr_assert_eq(exr_chunks((const unsigned char *)b, len, nchunks, y, size), 0, "%s: bad layout",
                 comp);
    for (int k = 0; k < nchunks; k++) {
        int n = NH - y[k] < rows ? NH - y[k] : rows, raw = n * NW * NC * (int)sizeof(float);
        cr_assert_eq(y[k], k * rows, "%s: chunk %d starts at row %d", comp, k, y[k]);
        if (y[k] + n <= noisy_rows) {
            noise_chunks++;
            cr_assert_eq(size[k], raw, "%s: chunk %d of noise holds %d bytes, raw %d", comp, k,
                         size[k], raw);
        } else if (y[k] >= noisy_rows) {
            smooth_chunks++;
            cr_assert_lt(size[k], raw, "%s: smooth chunk %d holds %d bytes, raw %d", comp, k,
                         size[k], raw);
        }
    }
    cr_assert_gt(noise_chunks, 0, "%s", comp);
    cr_assert_eq(smooth_chunks > 0, noisy_rows < NH - rows, "%s", comp);
    free(b);
    free(back);
    free(px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

Test(imgout, exr_zip_chunks_that_do_not_shrink_are_stored_whole)
{
    noise_round_trip("zip", 40);
    noise_round_trip("zips", 40);
    noise_round_trip("zip", 20);
    noise_round_trip("zips", 20);
}

Test(imgout, unknown_and_unwritable_exr_compressions_are_refused)
{
    ry_err err;
    cr_assert_eq(ry_img_check_compression("a.exr", NULL, "zip", &err), 0);
    cr_assert_eq(ry_img_check_compression("a.exr", NULL, NULL, &err), 0);
    cr_assert_eq(ry_img_check_compression("a.png", NULL, "lzw", &err), 0,
                 "other formats' names are OpenImageIO's to judge");
    cr_assert_neq(ry_img_check_compression("a.exr", NULL, "zipp", &err), 0);
    cr_assert(strstr(err.msg, "a.exr") && strstr(err.msg, "zipp") && strstr(err.msg, "piz"),
              "%s", err.msg);
    cr_assert_neq(ry_img_check_compression("a.exr", NULL, "dwaa", &err), 0);
    cr_assert(strstr(err.msg, "cannot write"), "%s", err.msg);
}

static int fail_second_strip(void *ud, int y0, int nrows, void *buf)
{
    (void)ud;
    memset(buf, 0, (size_t)nrows * 64 * 4 * sizeof(float));
    return y0 > 0 ? -1 : 0;
}

Test(imgout, a_failed_exr_write_leaves_no_file)
{
    char *dir = tu_tmpdir("exrfail");
    char *path = join(dir, "never.exr");
    ry_img_spec spec;
    memset(&spec, 0, sizeof spec);
    spec.width = 64;
    spec.height = 500; /* several strips: the first is written before the failure */
    spec.nchannels = 4;
    spec.alpha_channel = 3;
    spec.z_channel = -1;
    spec.type = RY_PIX_HALF;
    spec.threads = 2;
    ry_err err;
    int rc = ry_img_write_strips(path, &spec, fail_second_strip, NULL, &err);
    cr_assert_neq(rc, 0);
    cr_assert(strstr(err.msg, path), "the message does not name the file: %s", err.msg);
    assert_listing(dir, "");
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

/* A final name taken by a directory: the image goes to its temporary
 * name, the rename fails, and the temporary file must not stay behind. */
Test(imgout, a_failed_rename_leaves_no_temporary_file)
{
    char *dir = tu_tmpdir("exrren");
    char *path = join(dir, "taken.exr");
    cr_assert_eq(tu_run(NULL, NULL, "mkdir '%s' && touch '%s/inside'", path, path), 0);
    ry_img_spec spec = plain_spec(W, H, NCH, RY_PIX_HALF, 1, NULL);
    float *px = calloc((size_t)W * H * NCH, sizeof(float));
    ry_err err;
    cr_assert_neq(ry_img_write(path, &spec, px, &err), 0, "the rename onto a directory worked");
    cr_assert(strstr(err.msg, path), "the message does not name the file: %s", err.msg);
    assert_listing(dir, "taken.exr\n");
    free(px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

Test(imgout, destinations_are_checked_before_anything_is_written)
{
    char *dir = tu_tmpdir("dest");
    char *file = join(dir, "plain");
    char *taken = join(dir, "taken.exr");
    cr_assert_eq(tu_run(NULL, NULL, "touch '%s' && mkdir '%s'", file, taken), 0);
    char *ok = join(dir, "a.exr"), *missing = join(dir, "no/such/a.exr");
    char *under_file = join(dir, "plain/a.exr");
    ry_err err;
    cr_assert_eq(ry_img_check_destination(ok, &err), 0, "%s", err.msg);
    cr_assert_eq(ry_img_check_destination("a.exr", &err), 0, "the current directory: %s",
                 err.msg);
    struct { const char *path, *says; } bad[] = {
        {missing, "No such file"},
        {under_file, "not a directory"},
        {taken, "is a directory"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        cr_assert_neq(ry_img_check_destination(bad[k].path, &err), 0, "%s was accepted",
                      bad[k].path);
        cr_assert(strstr(err.msg, bad[k].path) && strstr(err.msg, bad[k].says),
                  "%s: expected \"%s\" in: %s", bad[k].path, bad[k].says, err.msg);
    }
    assert_listing(dir, "plain\ntaken.exr\n"); /* the check wrote nothing */
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(under_file);
    free(missing);
    free(ok);
    free(taken);
    free(file);
    free(dir);
}

/* A final name is where the temporary is renamed to: a symbolic link is
 * followed (to a file that may not exist yet), so the link stays; a FIFO
 * (as a device would be) is refused, as the rename would replace it. */
Test(imgout, final_paths_follow_links_and_refuse_what_is_not_a_file)
{
    char *dir = tu_tmpdir("final");
    cr_assert_eq(tu_run(NULL, NULL,
                        "cd '%s' && touch real.exr && ln -s real.exr link.exr && "
                        "ln -s link.exr chain.exr && ln -s new.exr ahead.exr && mkfifo fifo.exr && "
                        "ln -s fifo.exr tofifo.exr && mkdir sub && ln -s ../real.exr sub/up.exr",
                        dir),
                 0);
    struct { const char *name, *want; } good[] = {
        {"real.exr", "real.exr"}, {"none.exr", "none.exr"},  {"link.exr", "real.exr"},
        {"chain.exr", "real.exr"}, {"ahead.exr", "new.exr"}, {"sub/up.exr", "sub/../real.exr"},
    };
    for (size_t k = 0; k < sizeof good / sizeof *good; k++) {
        char *path = join(dir, good[k].name), *want = join(dir, good[k].want), out[4096];
        ry_err err;
        cr_assert_eq(ry_out_final_path(path, out, sizeof out, &err), 0, "%s: %s", path, err.msg);
        cr_assert_str_eq(out, want);
        free(path);
        free(want);
    }
    static const char *const bad[] = {"fifo.exr", "tofifo.exr", "sub"};
    for (size_t k = 0; k < 3; k++) {
        char *path = join(dir, bad[k]), out[4096];
        ry_err err;
        cr_assert_neq(ry_out_final_path(path, out, sizeof out, &err), 0, "%s was accepted", path);
        cr_assert(strstr(err.msg, path), "%s", err.msg);
        cr_assert_neq(ry_img_check_destination(path, &err), 0, "%s was accepted", path);
        free(path);
    }
    /* the kernel's protected_symlinks rule, which following by hand must
     * keep: another user's link in a sticky world-writable directory is
     * not followed (making one needs root, as CI is; else this part waits) */
    if (geteuid() == 0) {
        char *shared = join(dir, "shared"), *theirs = join(dir, "shared/theirs.exr");
        char *mine = join(dir, "shared/mine.exr"), out[4096];
        cr_assert_eq(tu_run(NULL, NULL, "mkdir '%s' && chmod 1777 '%s' && ln -s ../real.exr '%s' && "
                            "chown -h 12345 '%s' && ln -s ../real.exr '%s'", shared, shared,
                            theirs, theirs, mine), 0);
        ry_err err;
        cr_assert_neq(ry_out_final_path(theirs, out, sizeof out, &err), 0, "%s was followed", theirs);
        cr_assert(strstr(err.msg, theirs) && strstr(err.msg, "not followed"), "%s", err.msg);
        cr_assert_eq(ry_out_final_path(mine, out, sizeof out, &err), 0, "%s", err.msg);
        free(shared);
        free(theirs);
        free(mine);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The point of writing EXR without OpenImageIO is never loading it: some
 * 260 libraries and about 120 MB.  The dynamic loader says what it maps. */
Test(imgout, an_exr_render_does_not_load_openimageio)
{
    char *dir = tu_tmpdir("exrlib");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Format 32 24 1\nPixelSamples 1 1\nWorldBegin\nSurface \"constant\"\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\nWorldEnd\n");
    char *path = join(dir, "s.rib");
    cr_assert_eq(tu_write_file(path, rib, strlen(rib)), 0);
    const char *outs[2] = {"o.exr", "o.png"};
    for (int k = 0; k < 2; k++) {
        char *err = NULL;
        int rc = tu_run(NULL, &err, "LD_DEBUG=files %s render -q -o '%s/%s' '%s'", tu_bin("reyes"),
                        dir, outs[k], path);
        cr_assert_eq(rc, 0, "%s", err);
        int loaded = strstr(err, "libOpenImageIO") != NULL;
        /* the PNG render is the control: it must load the library */
        cr_assert_eq(loaded, k == 1, "%s: OpenImageIO %s", outs[k],
                     loaded ? "was loaded" : "was not loaded, so the check sees nothing");
        free(err);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

/* Two channels of one name are an error with OpenEXRCore's reason, not a
 * hang: the library reports it with its context locked, and our handler
 * used to ask that context for its user data, taking the lock again (a
 * "Ci,Ci" display hung the render for good).  A criterion timeout would
 * catch a hang here too. */
Test(imgout, duplicate_exr_channel_names_are_an_error_not_a_hang, .timeout = 20)
{
    char *dir = tu_tmpdir("exrdup");
    char *path = join(dir, "d.exr");
    float px[4 * 4 * 2] = {0};
    static const char *const names[2] = {"R", "R"};
    ry_img_spec spec = plain_spec(4, 4, 2, RY_PIX_FLOAT, 1, NULL);
    spec.channel_names = names;
    ry_err err;
    int rc = ry_img_write(path, &spec, px, &err);
    cr_expect_neq(rc, 0);
    cr_expect(strstr(err.msg, "d.exr"), "%s", err.msg);
    cr_expect(access(path, F_OK) != 0, "no file is left behind");
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}
