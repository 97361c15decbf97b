/* t_shaders.c: shaders, lights, Ptex lookups from shaders, displacement,
 * user shaders and the legacy nonquad scene, through the reyes binary.
 *
 * Most tests render a camera-facing plane with an orthographic camera, so
 * positions are easy: the plane x, y in [-1, 1] at camera depth 5, the
 * screen window [-1, 1]^2 on 64 x 64 pixels (pixel X covers
 * x in [-1 + X/32, -1 + (X+1)/32]; raster y runs down, so pixel row Y
 * covers y in [1 - (Y+1)/32, 1 - Y/32]).  The plane's one Ptex face has
 * (u, v) = ((x + 1)/2, (y + 1)/2).  With one unjittered sample per pixel,
 * a 1x1 box pixel filter and "constant" shading interpolation, a pixel is
 * exactly the colour its micropolygon's first grid point (lowest u and v)
 * was shaded with; with ShadingRate R the dicer puts the smallest power of
 * two >= 64 / sqrt(R) micropolygons along each side (R = 100 gives 8,
 * R = 5 gives 32), so the shaded point of pixel (X, Y) is known exactly.
 * EXR output keeps the floats as computed. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "imgout.h"
#include "ptex.h"
#include "testutil.h"

/* --- helpers ------------------------------------------------------------------ */

typedef struct img {
    int w, h, nch;
    float *p;
} img;

static const char *shader_dir(void)
{
    static char buf[1024];
    const char *e = getenv("REYES_SHADER_DIR");
    snprintf(buf, sizeof buf, "%s", e && *e ? e : "");
    if (!*buf)
        snprintf(buf, sizeof buf, "%s/shaders", tu_build());
    return buf;
}

static char *path_in(const char *dir, const char *name)
{
    char *p = malloc(strlen(dir) + strlen(name) + 2);
    sprintf(p, "%s/%s", dir, name);
    return p;
}

static void write_text(const char *dir, const char *name, const char *text)
{
    char *p = path_in(dir, name);
    cr_assert_eq(tu_write_file(p, text, strlen(text)), 0, "cannot write %s", p);
    free(p);
}

static img read_img(const char *path)
{
    img m;
    ry_err e;
    int rc = ry_img_read(path, &m.w, &m.h, &m.nch, &m.p, &e);
    cr_assert_eq(rc, 0, "cannot read %s: %s", path, e.msg);
    return m;
}

static const float *px(const img *m, int x, int y) { return m->p + ((size_t)y * m->w + x) * m->nch; }

/* Runs reyes with args; asserts exit 0 unless may_fail; returns stderr. */
static char *reyes(int may_fail, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static char *reyes(int may_fail, const char *fmt, ...)
{
    char args[6000];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    char *out = NULL, *err = NULL;
    int rc = tu_run(&out, &err, "%s %s", tu_bin("reyes"), args);
    if (!may_fail)
        cr_assert_eq(rc, 0, "reyes %s failed (%d):\n%s", args, rc, err ? err : "");
    free(out);
    return err ? err : strdup("");
}

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

/* The exact-pixel set-up described at the top.  `displays` are Display
 * lines, `body` goes inside WorldBegin before the plane's attributes end
 * (shaders, lights, attributes). */
static void plane_scene(const char *dir, const char *name, int res, float rate,
                        const char *displays, const char *body)
{
    char rib[8192];
    snprintf(rib, sizeof rib,
             "%s"
             "Format %d %d 1\n"
             "Projection \"orthographic\"\n"
             "ScreenWindow -1 1 -1 1\n"
             "PixelSamples 1 1\n"
             "PixelFilter \"box\" 1 1\n"
             "Hider \"hidden\" \"jitter\" [0]\n"
             "ShadingRate %g\n"
             "ShadingInterpolation \"constant\"\n"
             "Clipping 0.1 100\n"
             "Option \"searchpath\" \"texture\" [\".\"]\n"
             "WorldBegin\n"
             "AttributeBegin\n"
             "%s\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 5  1 -1 5  1 1 5  -1 1 5]\n"
             "AttributeEnd\n"
             "WorldEnd\n",
             displays, res, res, rate, body);
    write_text(dir, name, rib);
}

/* The micropolygon grid point that colours pixel (X, Y) of a res x res
 * image with n micropolygons a side: its (u, v). */
static void shaded_uv(int X, int Y, int res, int n, double *u, double *v)
{
    int mp = res / n; /* pixels per micropolygon */
    *u = (double)(X / mp) / n;
    *v = (double)((res - 1 - Y) / mp) / n;
}

/* A texture baked on the plane of plane_scene (the bake reads the RIB). */
static void bake(const char *dir, const char *rib, const char *out, const char *opts)
{
    char *r = path_in(dir, rib), *o = path_in(dir, out);
    char *err = reyes(0, "bake -q %s -o %s %s", r, o, opts);
    free(err);
    free(r);
    free(o);
}

/* --- Ptex through ptexcolor ----------------------------------------------------- */

Test(shaders, showuv_puts_the_faces_own_uv_on_the_expected_pixels)
{
    char *d = tu_tmpdir("sh_uv");
    plane_scene(d, "p.rib", 64, 100, "Display \"uv.exr\" \"file\" \"rgba\"\n",
                "Surface \"showuv\"");
    char *rib = path_in(d, "p.rib"), *out = path_in(d, "uv.exr");
    free(reyes(0, "render -q -o %s %s", out, rib));
    img m = read_img(out);
    cr_assert_eq(m.w, 64);
    for (int Y = 0; Y < 64; Y++)
        for (int X = 0; X < 64; X++) {
            double u, v;
            shaded_uv(X, Y, 64, 8, &u, &v);
            const float *c = px(&m, X, Y);
            cr_assert(c[0] == (float)u && c[1] == (float)v && c[2] == 0 && c[3] == 1,
                      "pixel %d %d: %g %g %g %g, want %g %g 0 1", X, Y, c[0], c[1], c[2], c[3], u,
                      v);
        }
    free(m.p);
    free(rib);
    free(out);
    free(d);
}

Test(shaders, constant_ptex_through_ptexcolor_is_exactly_that_colour)
{
    /* Under one ambient light of intensity 1, ptexcolor with Ka = 1 is
     * Os * T * 1 = T; a constant texture filters to its value under every
     * filter, so every pixel must be the texel value, as the file stores it
     * (float here: 0.25 0.5 0.75 exactly; uint8: 64/255 ...). */
    char *d = tu_tmpdir("sh_const");
    static const char *types[] = {"float", "uint8"};
    static const char *filters[] = {"bspline", "point", "box", "gaussian"};
    for (int t = 0; t < 2; t++)
        for (int f = 0; f < 4; f++) {
            char body[512];
            snprintf(body, sizeof body,
                     "LightSource \"ambientlight\" 1 \"intensity\" [1]\n"
                     "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"] \"string filter\" [\"%s\"]",
                     filters[f]);
            plane_scene(d, "p.rib", 64, 25, "Display \"c.exr\" \"file\" \"rgba\"\n", body);
            char opts[256];
            snprintf(opts, sizeof opts, "--pattern constant --color 0.25,0.5,0.75 --type %s --res 16",
                     types[t]);
            bake(d, "p.rib", "c.ptx", opts);
            char *rib = path_in(d, "p.rib"), *out = path_in(d, "c.exr");
            free(reyes(0, "render -q -o %s %s", out, rib));
            img m = read_img(out);
            float want[3] = {0.25f, 0.5f, 0.75f};
            if (t == 1)
                for (int c = 0; c < 3; c++)
                    want[c] = (float)lroundf(want[c] * 255) / 255.0f;
            for (int i = 0; i < m.w * m.h; i++)
                for (int c = 0; c < 3; c++)
                    cr_assert(m.p[i * m.nch + c] == want[c],
                              "%s %s pixel %d channel %d: %.9g, want %.9g", types[t], filters[f],
                              i, c, m.p[i * m.nch + c], want[c]);
            free(m.p);
            free(rib);
            free(out);
        }
    free(d);
}

/* A scene rendered from another directory finds the texture beside it,
 * with no texture search path (as its archives are found), and this
 * build's example shaders without --shader-path: with --strict, either
 * missing would stop the frame. */
Test(shaders, textures_beside_the_scene_and_the_builds_shaders_are_found_from_anywhere)
{
    char *d = tu_tmpdir("sh_beside");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Format 16 16 1\nProjection \"orthographic\"\nScreenWindow -1 1 -1 1\n"
             "PixelSamples 1 1\nPixelFilter \"box\" 1 1\nClipping 0.1 100\nWorldBegin\n"
             "LightSource \"ambientlight\" 1 \"intensity\" [1]\n"
             "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 5  1 -1 5  1 1 5  -1 1 5]\nWorldEnd\n");
    write_text(d, "p.rib", rib);
    bake(d, "p.rib", "c.ptx", "--pattern constant --color 0.25,0.5,0.75 --type float --res 8");
    char *scene = path_in(d, "p.rib"), *out = path_in(d, "c.exr");
    /* the test runs in the project root, not in d */
    free(reyes(0, "render -q --strict -o %s %s", out, scene));
    img m = read_img(out);
    for (int i = 0; i < m.w * m.h; i++)
        cr_assert(m.p[i * m.nch] == 0.25f && m.p[i * m.nch + 1] == 0.5f &&
                      m.p[i * m.nch + 2] == 0.75f,
                  "pixel %d is not the texture's colour", i);
    free(m.p);
    /* two archives in two directories, each naming its own c.ptx: each
     * object gets the one beside its archive, also with a c.ptx in the
     * working directory of the render */
    static const char *const sub[2] = {"a", "b"};
    static const char *const colour[2] = {"1,0,0", "0,0,1"};
    for (int k = 0; k < 2; k++) {
        char *sd = path_in(d, sub[k]);
        cr_assert_eq(tu_run(NULL, NULL, "mkdir -p '%s'", sd), 0);
        snprintf(rib, sizeof rib,
                 "AttributeBegin\nSurface \"ptexcolor\" \"string mapname\" [\"c.ptx\"]\n"
                 "Translate %s 0 0\n"
                 "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0]\n"
                 "AttributeEnd\n", k ? "1" : "-1");
        write_text(sd, "obj.rib", rib);
        write_text(sd, "bake.rib", "WorldBegin\nReadArchive \"obj.rib\"\nWorldEnd\n");
        char opts[128];
        snprintf(opts, sizeof opts, "--pattern constant --type float --res 8 --color %s",
                 colour[k]);
        bake(sd, "bake.rib", "c.ptx", opts);
        free(sd);
    }
    bake(d, "a/bake.rib", "c.ptx", "--pattern constant --type float --res 8 --color 0,1,0");
    snprintf(rib, sizeof rib,
             "Format 16 8 1\nProjection \"orthographic\"\nScreenWindow -2 2 -1 1\n"
             "PixelSamples 1 1\nPixelFilter \"box\" 1 1\nTranslate 0 0 5\nWorldBegin\n"
             "LightSource \"ambientlight\" 1 \"intensity\" [1]\n"
             "ReadArchive \"a/obj.rib\"\nReadArchive \"b/obj.rib\"\nWorldEnd\n");
    write_text(d, "two.rib", rib);
    char *two = path_in(d, "two.rib");
    char bin[4096];
    cr_assert(realpath(tu_bin("reyes"), bin));
    char *err2 = NULL;
    cr_assert_eq(tu_run(NULL, &err2, "cd '%s' && '%s' render -q --strict -o c.exr two.rib", d, bin),
                 0, "%s", err2);
    free(err2);
    m = read_img(out);
    for (int y = 0; y < m.h; y++)
        for (int x = 0; x < m.w; x++) {
            const float *c = px(&m, x, y);
            int right = x >= m.w / 2;
            cr_assert(c[0] == (right ? 0.0f : 1.0f) && c[1] == 0 && c[2] == (right ? 1.0f : 0.0f),
                      "pixel %d %d: %g %g %g: not the c.ptx beside its archive", x, y, c[0], c[1],
                      c[2]);
        }
    free(m.p);
    free(two);
    snprintf(rib, sizeof rib,
             "Format 8 8 1\nWorldBegin\nSurface \"uv\"\nTranslate 0 0 5\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0]\nWorldEnd\n");
    write_text(d, "u.rib", rib);
    char *uscene = path_in(d, "u.rib"), *err = reyes(0, "render --strict -o %s %s", out, uscene);
    cr_assert(!strstr(err, "unknown"), "%s", err);
    free(err);
    free(uscene);
    free(scene);
    free(out);
    tu_run(NULL, NULL, "rm -rf '%s'", d);
    free(d);
}

Test(shaders, constant_ptex_survives_the_gaussian_pixel_filter)
{
    /* The same through 3x3 jittered samples and a gaussian 2x2 filter:
     * normalised weights of equal values give that value up to the
     * rounding of some 40 float products and sums (1e-5 is ample; a wrong
     * texel or a light term would be off by far more). */
    char *d = tu_tmpdir("sh_constg");
    write_text(d, "p.rib",
               "Format 48 32 1\nPixelSamples 3 3\nPixelFilter \"gaussian\" 2 2\n"
               "Projection \"perspective\" \"fov\" [40]\nOption \"searchpath\" \"texture\" [\".\"]\n"
               "WorldBegin\nLightSource \"ambientlight\" 1\n"
               "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"]\n"
               "PointsPolygons [4 4] [0 1 4 3  1 2 5 4] \"P\" [-9 -9 10  0 -9 10  9 -9 10  "
               "-9 9 10  0 9 12  9 9 10]\nWorldEnd\n");
    bake(d, "p.rib", "c.ptx", "--pattern constant --color 0.2,0.4,0.6 --type half --res 8");
    char *rib = path_in(d, "p.rib"), *out = path_in(d, "c.exr");
    free(reyes(0, "render -q -o %s %s", out, rib));
    img m = read_img(out);
    float want[3] = {ptx_half_to_float(ptx_float_to_half(0.2f)),
                     ptx_half_to_float(ptx_float_to_half(0.4f)),
                     ptx_half_to_float(ptx_float_to_half(0.6f))};
    for (int i = 0; i < m.w * m.h; i++)
        for (int c = 0; c < 3; c++)
            cr_assert_float_eq(m.p[i * m.nch + c], want[c], 1e-5f, "pixel %d channel %d: %.9g", i,
                               c, m.p[i * m.nch + c]);
    free(m.p);
    free(rib);
    free(out);
    free(d);
}

/* --- texel grids ----------------------------------------------------------------- */

Test(shaders, point_filtered_checker_has_its_texel_edges_on_the_grid_lines)
{
    /* A per-texel checker of 8 x 8 texels on a face diced 8 x 8: grid point
     * (i, j) sits on the corner of texel (i, j), so with the point filter
     * every micropolygon is one texel: 8-pixel squares, white where
     * i + j is even (bake's first colour), black where odd, each edge on
     * a multiple of 8 pixels. */
    char *d = tu_tmpdir("sh_check");
    plane_scene(d, "p.rib", 64, 100, "Display \"c.exr\" \"file\" \"rgba\"\n",
                "LightSource \"ambientlight\" 1\n"
                "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"] \"string filter\" [\"point\"]");
    bake(d, "p.rib", "c.ptx", "--pattern checker --checks 0 --res 8 --type float");
    char *rib = path_in(d, "p.rib"), *out = path_in(d, "c.exr");
    free(reyes(0, "render -q -o %s %s", out, rib));
    img m = read_img(out);
    for (int Y = 0; Y < 64; Y++)
        for (int X = 0; X < 64; X++) {
            int i = X / 8, j = (63 - Y) / 8;
            float want = (i + j) & 1 ? 0.0f : 1.0f;
            cr_assert(px(&m, X, Y)[0] == want, "pixel %d %d (texel %d %d): %g, want %g", X, Y, i,
                      j, px(&m, X, Y)[0], want);
        }
    free(m.p);
    free(rib);
    free(out);
    free(d);
}

Test(shaders, showtexels_draws_the_level_the_filter_reads_one_texel_per_micropolygon)
{
    /* A 64 x 64 texture with its reductions.  At 64 pixels the face is
     * diced 8 x 8 (du = 1/8): a box filter of width du reads the level
     * whose texels are just smaller than du, 8 x 8, so showtexels must
     * show one texel per micropolygon, bright where i + j is odd and half
     * as bright where even.  At 128 pixels (du = 1/16) the level is 16 x 16
     * and again one texel per micropolygon.  Were the level one too fine,
     * grid points would all land on even texels (one flat colour); one too
     * coarse, squares would pair up. */
    char *d = tu_tmpdir("sh_texels");
    static const int sizes[] = {64, 128};
    static const char *filters[] = {"box", "bspline", "bilinear"};
    for (int s = 0; s < 2; s++)
        for (int f = 0; f < 3; f++) {
            int res = sizes[s], n = res / 8;
            char body[512];
            snprintf(body, sizeof body,
                     "Surface \"showtexels\" \"string mapname\" [\"t.ptx\"] \"string filter\" [\"%s\"]",
                     filters[f]);
            plane_scene(d, "p.rib", res, 100, "Display \"t.exr\" \"file\" \"rgba\"\n", body);
            if (s == 0 && f == 0)
                bake(d, "p.rib", "t.ptx", "--pattern noise --res 64");
            char *rib = path_in(d, "p.rib"), *out = path_in(d, "t.exr");
            free(reyes(0, "render -q -o %s %s", out, rib));
            img m = read_img(out);
            const float *c00 = px(&m, 0, res - 1); /* texel (0, 0): even, the dark one */
            for (int Y = 0; Y < res; Y++)
                for (int X = 0; X < res; X++) {
                    int i = X / 8, j = (res - 1 - Y) / 8;
                    const float *c = px(&m, X, Y);
                    float k = (i + j) & 1 ? 2.0f : 1.0f;
                    for (int ch = 0; ch < 3; ch++)
                        cr_assert(c[ch] == c00[ch] * k,
                                  "%s at %d px: pixel %d %d (texel %d %d of %d) channel %d: %g, "
                                  "want %g", filters[f], res, X, Y, i, j, n, ch, c[ch],
                                  c00[ch] * k);
                }
            free(m.p);
            free(rib);
            free(out);
        }
    free(d);
}

Test(shaders, ptexcolor_filters_with_the_grids_own_du_dv)
{
    /* Noise at 64 x 64 with reductions, bspline filter, 8 x 8 grid: each
     * grid point's colour must be the library's own lookup at that point's
     * (u, v) with footprint du = dv = 1/8 (reference filter).  The noise
     * differs level to level, so a footprint off by a factor of two (or a
     * lookup at the wrong point) shows. */
    char *d = tu_tmpdir("sh_du");
    plane_scene(d, "p.rib", 64, 100, "Display \"c.exr\" \"file\" \"rgba\"\n",
                "LightSource \"ambientlight\" 1\n"
                "Surface \"ptexcolor\" \"string mapname\" [\"n.ptx\"]");
    bake(d, "p.rib", "n.ptx", "--pattern noise --res 64 --type float --scale 0.3");
    char *rib = path_in(d, "p.rib"), *out = path_in(d, "c.exr"), *tex = path_in(d, "n.ptx");
    free(reyes(0, "render -q -o %s %s", out, rib));
    img m = read_img(out);
    ptx_cache_opts co;
    memset(&co, 0, sizeof co);
    co.size = sizeof co;
    co.premultiply = 1;
    ptx_cache *cache;
    ptx_texture *t;
    ptx_filter *flt, *wide;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&co, &cache, &e), 0);
    cr_assert_eq(ptx_cache_get(cache, tex, &t, &e), 0, "%s", e.msg);
    ptx_filter_opts fo = {sizeof fo, PTX_F_BSPLINE, 0, 0, 0};
    cr_assert_eq(ptx_filter_new(t, &fo, PTX_IMPL_REFERENCE, &flt, &e), 0);
    cr_assert_eq(ptx_filter_new(t, &fo, PTX_IMPL_REFERENCE, &wide, &e), 0);
    int differs = 0;
    for (int Y = 0; Y < 64; Y += 8)
        for (int X = 0; X < 64; X += 8) {
            double u, v;
            shaded_uv(X, Y, 64, 8, &u, &v);
            float want[3], other[3];
            ptx_filter_eval(flt, want, 0, 3, 0, (float)u, (float)v, 0.125f, 0, 0, 0.125f, 1, 0);
            ptx_filter_eval(wide, other, 0, 3, 0, (float)u, (float)v, 0.25f, 0, 0, 0.25f, 1, 0);
            for (int c = 0; c < 3; c++) {
                cr_assert_float_eq(px(&m, X, Y)[c], want[c], 1e-6f,
                                   "pixel %d %d (u %g v %g) channel %d: %.9g, want %.9g", X, Y, u,
                                   v, c, px(&m, X, Y)[c], want[c]);
                differs += fabsf(other[c] - want[c]) > 1e-3f;
            }
        }
    cr_assert_gt(differs, 20, "the test cannot tell footprints apart (%d differences)", differs);
    ptx_filter_free(flt);
    ptx_filter_free(wide);
    ptx_texture_release(t);
    ptx_cache_free(cache);
    free(m.p);
    free(rib);
    free(out);
    free(tex);
    free(d);
}

Test(shaders, filter_level_follows_the_footprint_rule)
{
    /* ptx_filter_level against the rule of format section 19.3 written
     * out independently: a footprint w = du * width + blur (blur twice for
     * subfaces, which are filtered on their parent's doubled grid) reads
     * level clamp(-floor(log2 w), 0, face level) for every separable
     * filter; the point filter reads the face's own level.  The legacy
     * file has quads at 128 and subfaces at 64. */
    ptx_cache_opts co;
    memset(&co, 0, sizeof co);
    co.size = sizeof co;
    ptx_cache *cache;
    ptx_texture *t;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&co, &cache, &e), 0);
    cr_assert_eq(ptx_cache_get(cache, tu_shared("ptex-legacy/nonquad/test/pPlane1Unsub.ptx"), &t, &e),
                 0, "%s", e.msg);
    static const ptx_filter_type types[] = {PTX_F_BOX, PTX_F_BILINEAR, PTX_F_GAUSSIAN,
                                            PTX_F_BICUBIC, PTX_F_BSPLINE, PTX_F_POINT};
    uint32_t seed = 12345;
    for (size_t k = 0; k < sizeof types / sizeof *types; k++) {
        ptx_filter_opts fo = {sizeof fo, types[k], 0, 0, 0};
        ptx_filter *f;
        cr_assert_eq(ptx_filter_new(t, &fo, PTX_IMPL_FAST, &f, &e), 0);
        for (int q = 0; q < 4000; q++) {
            seed = seed * 1664525u + 1013904223u;
            int face = (int)(seed >> 8) % 21;
            seed = seed * 1664525u + 1013904223u;
            double du = pow(2.0, -10.0 * (double)(seed >> 8) / 16777216.0) * 1.5;
            seed = seed * 1664525u + 1013904223u;
            double dv = pow(2.0, -10.0 * (double)(seed >> 8) / 16777216.0) * 1.5;
            float blur = q % 3 == 0 ? 0.01f : 0;
            float width = q % 5 == 0 ? 2.0f : 1.0f;
            const ptx_faceinfo *fi = ptx_texture_face(t, face);
            int sub = (fi->flags & PTX_FACE_SUBFACE) != 0;
            int ul, vl;
            int rc = ptx_filter_level(f, face, (float)du, (float)dv, width, blur, &ul, &vl);
            cr_assert_eq(rc, 0);
            int wu, wv;
            if (types[k] == PTX_F_POINT) {
                wu = fi->ulog2;
                wv = fi->vlog2;
            } else {
                float bl = sub ? 2 * blur : blur;
                float w1 = (float)du * width + bl, w2 = (float)dv * width + bl;
                wu = -(int)floor(log2((double)w1));
                wv = -(int)floor(log2((double)w2));
                wu = wu < 0 ? 0 : wu > fi->ulog2 ? fi->ulog2 : wu;
                wv = wv < 0 ? 0 : wv > fi->vlog2 ? fi->vlog2 : wv;
            }
            cr_assert(ul == wu && vl == wv, "filter %d face %d (%s, %dx%d) du %g dv %g width %g "
                      "blur %g: level %d %d, the rule says %d %d", (int)types[k], face,
                      sub ? "subface" : "quad", fi->ulog2, fi->vlog2, du, dv, width, blur, ul, vl,
                      wu, wv);
        }
        cr_assert_eq(ptx_filter_level(f, 21, 0.1f, 0.1f, 1, 0, &(int){0}, &(int){0}), PTX_ERANGE);
        ptx_filter_free(f);
    }
    ptx_texture_release(t);
    cr_assert_eq(ptx_cache_get(cache, tu_shared("ptex-legacy/tri/tri.ptx"), &t, &e), 0, "%s", e.msg);
    ptx_filter_opts fo = {sizeof fo, PTX_F_BOX, 0, 0, 0};
    ptx_filter *f;
    cr_assert_eq(ptx_filter_new(t, &fo, PTX_IMPL_FAST, &f, &e), 0);
    cr_assert_eq(ptx_filter_level(f, 0, 0.1f, 0.1f, 1, 0, &(int){0}, &(int){0}), PTX_EINVAL,
                 "triangle meshes are not described");
    ptx_filter_free(f);
    ptx_texture_release(t);
    ptx_cache_free(cache);
}

Test(shaders, showlevel_colours_the_chosen_level)
{
    /* 64 x 64 faces, 8 x 8 grid: a box filter reads level 3 (palette[3],
     * green (0, 0.8, 0)); the point filter reads the face's own level 6,
     * palette[6] (1, 0.55, 0) halved because the filter cannot go finer. */
    char *d = tu_tmpdir("sh_level");
    static const char *filters[] = {"box", "point"};
    static const float want[2][3] = {{0, 0.8f, 0}, {0.5f, 0.275f, 0}};
    for (int f = 0; f < 2; f++) {
        char body[256];
        snprintf(body, sizeof body,
                 "Surface \"showlevel\" \"string mapname\" [\"t.ptx\"] \"string filter\" [\"%s\"]",
                 filters[f]);
        plane_scene(d, "p.rib", 64, 100, "Display \"l.exr\" \"file\" \"rgba\"\n", body);
        if (f == 0)
            bake(d, "p.rib", "t.ptx", "--pattern noise --res 64");
        char *rib = path_in(d, "p.rib"), *out = path_in(d, "l.exr");
        free(reyes(0, "render -q -o %s %s", out, rib));
        img m = read_img(out);
        for (int i = 0; i < m.w * m.h; i++)
            for (int c = 0; c < 3; c++)
                cr_assert_float_eq(m.p[i * m.nch + c], want[f][c], 1e-6f, "%s pixel %d: %g",
                                   filters[f], i, m.p[i * m.nch + c]);
        free(m.p);
        free(rib);
        free(out);
    }
    free(d);
}

Test(shaders, showfaces_tells_faces_apart_and_draws_their_edges)
{
    /* Two faces side by side, 32 x 64 pixels each, diced 8 x 16 (4-pixel
     * micropolygons): without shading and edges each face is one flat
     * colour, the two different; with edgewidth 0.2 the grid points with
     * u or v below 0.2 or above 0.8 are black: u = i/8 for i = 0, 1, 7 and
     * v = j/16 for j = 0..3 and 13..15. */
    char *d = tu_tmpdir("sh_faces");
    for (int pass = 0; pass < 2; pass++) {
        char rib[2048];
        snprintf(rib, sizeof rib,
                 "Format 64 64 1\nProjection \"orthographic\"\nPixelSamples 1 1\n"
                 "PixelFilter \"box\" 1 1\nHider \"hidden\" \"jitter\" [0]\nShadingRate 16\n"
                 "ShadingInterpolation \"constant\"\nWorldBegin\n"
                 "Surface \"showfaces\" \"float shade\" [0] \"float edgewidth\" [%g]\n"
                 "PointsPolygons [4 4] [0 1 4 3  1 2 5 4] \"P\" [-1 -1 5  0 -1 5  1 -1 5  "
                 "-1 1 5  0 1 5  1 1 5]\nWorldEnd\n", pass ? 0.2 : 0.0);
        write_text(d, "f.rib", rib);
        char *r = path_in(d, "f.rib"), *out = path_in(d, "f.exr");
        free(reyes(0, "render -q -o %s %s", out, r));
        img m = read_img(out);
        const float *a = px(&m, 16, 32), *b = px(&m, 48, 32);
        for (int Y = 0; Y < 64; Y++)
            for (int X = 0; X < 64; X++) {
                const float *c = px(&m, X, Y), *want = X < 32 ? a : b;
                int i = (X % 32) / 4, j = (63 - Y) / 4;
                int edge = pass && (i <= 1 || i == 7 || j <= 3 || j >= 13);
                for (int ch = 0; ch < 3; ch++)
                    cr_assert(edge ? c[ch] == 0 : c[ch] == want[ch],
                              "pass %d pixel %d %d channel %d: %g", pass, X, Y, ch, c[ch]);
            }
        cr_assert(a[0] != b[0] || a[1] != b[1] || a[2] != b[2], "faces 0 and 1 look alike");
        free(m.p);
        free(r);
        free(out);
    }
    free(d);
}

/* --- lights ----------------------------------------------------------------------- */

/* matte with Ka 0, Kd 1 on a white plane: Ci = sum Cl * max(0, Nf.L), Nf
 * the normal turned toward the camera, (0, 0, -1).  32 x 32 micropolygons
 * (ShadingRate 5), so pixel (X, Y) shows grid point
 * (x, y) = (-1 + 2u, -1 + 2v) of shaded_uv. */
static img light_render(const char *dir, const char *light)
{
    char body[1024];
    snprintf(body, sizeof body, "%s\nSurface \"matte\" \"float Ka\" [0] \"float Kd\" [1]", light);
    plane_scene(dir, "l.rib", 64, 5, "Display \"l.exr\" \"file\" \"rgba\"\n", body);
    char *rib = path_in(dir, "l.rib"), *out = path_in(dir, "l.exr");
    free(reyes(0, "render -q -o %s %s", out, rib));
    img m = read_img(out);
    free(rib);
    free(out);
    return m;
}

static double smoothstep(double a, double b, double x)
{
    if (x <= a)
        return 0;
    if (x >= b)
        return 1;
    double t = (x - a) / (b - a);
    return t * t * (3 - 2 * t);
}

Test(shaders, lights_match_their_formulas_on_a_plane)
{
    char *d = tu_tmpdir("sh_lights");
    /* pointlight: Cl = intensity / d^2, here 2 / |from - P|^2 */
    img m = light_render(d, "LightSource \"pointlight\" 1 \"intensity\" [2] \"from\" [0.3 -0.2 3]");
    for (int Y = 0; Y < 64; Y++)
        for (int X = 0; X < 64; X++) {
            double u, v;
            shaded_uv(X, Y, 64, 32, &u, &v);
            double x = 2 * u - 1, y = 2 * v - 1;
            double dx = 0.3 - x, dy = -0.2 - y, dz = 3.0 - 5.0;
            double len = sqrt(dx * dx + dy * dy + dz * dz);
            double want = 2 / (len * len) * (-dz / len);
            for (int c = 0; c < 3; c++)
                cr_assert_float_eq(px(&m, X, Y)[c], want, 2e-5 * want, "point light at %d %d: %.8g, "
                                   "want %.8g", X, Y, px(&m, X, Y)[c], want);
        }
    free(m.p);

    /* spotlight: Cl = intensity * cos^beam / d^2 * smoothstep(cos(cone),
     * cos(cone - delta), cos), cos the angle off the axis from -> to */
    m = light_render(d, "LightSource \"spotlight\" 1 \"intensity\" [3] \"from\" [0.1 0.1 2] "
                        "\"to\" [0.1 0.1 5] \"coneangle\" [0.35] \"conedeltaangle\" [0.1] "
                        "\"beamdistribution\" [2]");
    int dark = 0, edge = 0, full = 0;
    for (int Y = 0; Y < 64; Y++)
        for (int X = 0; X < 64; X++) {
            double u, v;
            shaded_uv(X, Y, 64, 32, &u, &v);
            double x = 2 * u - 1, y = 2 * v - 1;
            double dx = x - 0.1, dy = y - 0.1, dz = 3.0;
            double len = sqrt(dx * dx + dy * dy + dz * dz), cosang = dz / len;
            double cone = smoothstep(cos(0.35), cos(0.25), cosang);
            double want = 3 * cosang * cosang / (len * len) * cone * (dz / len);
            dark += cone == 0;
            edge += cone > 0 && cone < 1;
            full += cone == 1;
            for (int c = 0; c < 3; c++)
                cr_assert_float_eq(px(&m, X, Y)[c], want, 2e-5 * want + 1e-7, "spot light at %d %d "
                                   "(cone %g): %.8g, want %.8g", X, Y, cone, px(&m, X, Y)[c], want);
        }
    cr_assert(dark > 50 && edge > 500 && full > 500, "the plane must show the cone's inside (%d), "
              "its soft edge (%d) and the outside (%d)", full, edge, dark);
    free(m.p);

    /* distantlight: Cl = intensity along from - to */
    m = light_render(d, "LightSource \"distantlight\" 1 \"intensity\" [0.8] \"from\" [0 0 0] "
                        "\"to\" [1 2 4]");
    double want = 0.8 * 4 / sqrt(21.0);
    for (int i = 0; i < m.w * m.h; i++)
        cr_assert_float_eq(m.p[i * m.nch], want, 2e-6, "distant light pixel %d: %.8g", i,
                           m.p[i * m.nch]);
    free(m.p);

    /* lights add: ambient 0.25 with Ka 1 plus the distant light */
    plane_scene(d, "a.rib", 64, 100, "Display \"a.exr\" \"file\" \"rgba\"\n",
                "LightSource \"ambientlight\" 1 \"intensity\" [0.25] \"lightcolor\" [1 0.5 0.2]\n"
                "LightSource \"distantlight\" 2 \"intensity\" [0.8] \"from\" [0 0 0] \"to\" [1 2 4]\n"
                "Surface \"matte\"");
    char *rib = path_in(d, "a.rib"), *out = path_in(d, "a.exr");
    free(reyes(0, "render -q -o %s %s", out, rib));
    m = read_img(out);
    static const float lc[3] = {1, 0.5f, 0.2f};
    for (int i = 0; i < m.w * m.h; i++)
        for (int c = 0; c < 3; c++)
            cr_assert_float_eq(m.p[i * m.nch + c], 0.25 * lc[c] + want, 2e-6, "pixel %d: %.8g", i,
                               m.p[i * m.nch + c]);
    free(m.p);
    free(rib);
    free(out);
    free(d);
}

/* --- displacement ----------------------------------------------------------------- */

/* ptexdisp on the 8 x 8 plane: channel 0 of a uv texture (8 x 8 texels,
 * texel centres (i + 0.5)/8) through the bilinear filter at grid point
 * u = i/8, footprint 1/8: the two texels either side, weight 1/2 each,
 * which gives i/8 inside the face; at u = 0 and 1 the weight beyond the
 * edge (no neighbour, clamp) folds onto the edge texel: 1/16 and 15/16.
 * So d_i = 0.1 + 0.5 * clamp(i/8, 1/16, 15/16).  The plane's normal is
 * dPdu x dPdv = +z (the object is not mirrored), away from the camera. */
static double disp_at(int i)
{
    double t = i / 8.0;
    t = t < 1.0 / 16 ? 1.0 / 16 : t > 15.0 / 16 ? 15.0 / 16 : t;
    return 0.1 + 0.5 * t;
}

static char *disp_render(const char *dir, float bound)
{
    char body[1024];
    snprintf(body, sizeof body,
             "Attribute \"identifier\" \"name\" [\"dplane\"]\n"
             "Attribute \"displacementbound\" \"sphere\" [%g]\n"
             "Displacement \"ptexdisp\" \"string mapname\" [\"uv.ptx\"] \"string filter\" [\"bilinear\"] "
             "\"float scale\" [0.5] \"float offset\" [0.1]\n"
             "Surface \"constant\"", bound);
    char displays[3000];
    snprintf(displays, sizeof displays,
             "Display \"%s/d.exr\" \"file\" \"z\"\nDisplay \"+%s/p.exr\" \"file\" \"P\"\n"
             "Display \"+%s/n.exr\" \"file\" \"N\"\n", dir, dir, dir);
    plane_scene(dir, "d.rib", 64, 100, displays, body);
    char *uv = path_in(dir, "uv.ptx");
    if (!tu_exists(uv))
        bake(dir, "d.rib", "uv.ptx", "--pattern uv --res 8 --type float");
    free(uv);
    char *rib = path_in(dir, "d.rib");
    char *err = reyes(0, "render %s", rib);
    free(rib);
    return err;
}

Test(shaders, displaced_plane_puts_points_where_the_formula_says)
{
    char *d = tu_tmpdir("sh_disp");
    char *err = disp_render(d, 0.7f);
    cr_assert_eq(count(err, "displacement bound"), 0, "the bound holds, yet:\n%s", err);
    free(err);
    char *zp = path_in(d, "d.exr"), *pp = path_in(d, "p.exr"), *np = path_in(d, "n.exr");
    img z = read_img(zp), P = read_img(pp), N = read_img(np);
    cr_assert_eq(z.nch, 1);
    cr_assert_eq(P.nch, 3);
    for (int Y = 0; Y < 64; Y++)
        for (int X = 0; X < 64; X++) {
            /* the pixel centre's u, between grid points i and i + 1; depth
             * is interpolated linearly across each micropolygon */
            double uc = (X + 0.5) / 64, s = uc * 8;
            int i = (int)floor(s);
            double t = s - i, want = 5 + (1 - t) * disp_at(i) + t * disp_at(i + 1);
            cr_assert_float_eq(px(&z, X, Y)[0], want, 1e-5, "depth at %d %d: %.7g, want %.7g", X,
                               Y, px(&z, X, Y)[0], want);
            cr_assert_float_eq(px(&P, X, Y)[2], want, 1e-5, "P.z at %d %d: %.7g, want %.7g", X, Y,
                               px(&P, X, Y)[2], want);
            cr_assert_float_eq(px(&P, X, Y)[0], 2 * uc - 1, 1e-5, "P.x at %d %d moved", X, Y);
            /* inside, the displaced plane rises 0.5 per unit u, 0.25 per
             * unit x: its normal is (-0.25, 0, 1) normalised, which the
             * renderer must have recomputed from the displaced points */
            if (i >= 2 && i <= 5) {
                double l = sqrt(0.0625 + 1);
                cr_assert_float_eq(px(&N, X, Y)[0], -0.25 / l, 1e-5, "N.x at %d %d: %g", X, Y,
                                   px(&N, X, Y)[0]);
                cr_assert_float_eq(px(&N, X, Y)[2], 1 / l, 1e-5, "N.z at %d %d: %g", X, Y,
                                   px(&N, X, Y)[2]);
            }
        }
    free(z.p);
    free(P.p);
    free(N.p);
    free(zp);
    free(pp);
    free(np);
    free(d);
}

Test(shaders, displacement_past_its_bound_is_reported_once)
{
    /* the largest displacement is 0.1 + 0.5 * 15/16 = 0.57 */
    char *d = tu_tmpdir("sh_dbound");
    char *err = disp_render(d, 0.2f);
    cr_assert_eq(count(err, "displacement moves points past its displacement bound"), 1,
                 "want one warning, got:\n%s", err);
    cr_assert(strstr(err, "dplane"), "the warning names the object:\n%s", err);
    free(err);
    free(d);
}

/* --- user shaders ------------------------------------------------------------------- */

/* stripes.so (shaders/examples/stripes.c) with frequency 4 and Kd 0 under
 * an ambient light of 1: grid point i of the 8 x 8 plane has u = i/8,
 * frac(4u) = 0 for even i (color1) and 0.5 for odd i (color2). */
static void check_stripes(const char *out)
{
    img m = read_img(out);
    static const float c1[3] = {0.9f, 0.9f, 0.85f}, c2[3] = {0.2f, 0.3f, 0.6f};
    for (int Y = 0; Y < 64; Y++)
        for (int X = 0; X < 64; X++) {
            const float *want = (X / 8) % 2 ? c2 : c1;
            for (int c = 0; c < 3; c++)
                cr_assert(px(&m, X, Y)[c] == want[c], "pixel %d %d channel %d: %g, want %g", X, Y,
                          c, px(&m, X, Y)[c], want[c]);
        }
    free(m.p);
}

Test(shaders, example_user_shader_loads_by_name_from_the_search_path)
{
    char *d = tu_tmpdir("sh_user");
    const char *body = "LightSource \"ambientlight\" 1\n"
                       "Surface \"stripes\" \"float frequency\" [4] \"float Kd\" [0]";
    plane_scene(d, "s.rib", 64, 100, "", body);
    char *rib = path_in(d, "s.rib"), *out = path_in(d, "s.exr");
    /* through --shader-path */
    char *err = reyes(0, "render -o %s --shader-path %s %s", out, shader_dir(), rib);
    cr_assert_eq(count(err, "shader"), 0, "no shader warnings expected:\n%s", err);
    free(err);
    check_stripes(out);
    /* -v names the file the class came from */
    err = reyes(0, "render -v -o %s --shader-path %s %s", out, shader_dir(), rib);
    char want[4200];
    snprintf(want, sizeof want, "shader \"stripes\": loaded %s/stripes.so", shader_dir());
    cr_assert_eq(count(err, want), 1, "no \"%s\" once in:\n%s", want, err);
    free(err);
    /* through Option "searchpath" "shader" (absolute here; relative entries
     * are the RIB reader's business) */
    char absdir[4096], opt[4200];
    cr_assert(realpath(shader_dir(), absdir), "no shader directory %s", shader_dir());
    snprintf(opt, sizeof opt, "Option \"searchpath\" \"shader\" [\"%s\"]\n", absdir);
    plane_scene(d, "s.rib", 64, 100, opt, body);
    free(reyes(0, "render -q -o %s %s", out, rib));
    check_stripes(out);
    free(rib);
    free(out);
    free(d);
}

Test(shaders, missing_shader_is_one_warning_and_the_default_surface)
{
    /* Two objects name a shader nobody has: one warning, exit 0, and the
     * default surface, Ci = Cs * (0.2 + 0.8 |Nf.V|) = 1 on a white plane
     * facing an orthographic camera. */
    char *d = tu_tmpdir("sh_missing");
    write_text(d, "m.rib",
               "Format 32 32 1\nProjection \"orthographic\"\nPixelSamples 1 1\n"
               "PixelFilter \"box\" 1 1\nHider \"hidden\" \"jitter\" [0]\nWorldBegin\n"
               "Surface \"nosuchshader\" \"float Kd\" [1]\n"
               "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 5  0 -1 5  0 1 5  -1 1 5]\n"
               "PointsPolygons [4] [0 1 2 3] \"P\" [0 -1 5  1 -1 5  1 1 5  0 1 5]\n"
               "Displacement \"nosuchdisp\"\n"
               "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 6  1 -1 6  1 1 6  -1 1 6]\n"
               "WorldEnd\n");
    char *rib = path_in(d, "m.rib"), *out = path_in(d, "m.exr");
    char *err = reyes(0, "render -o %s %s", out, rib);
    cr_assert_eq(count(err, "unknown surface shader \"nosuchshader\""), 1, "%s", err);
    cr_assert_eq(count(err, "unknown displacement shader \"nosuchdisp\""), 1, "%s", err);
    free(err);
    img m = read_img(out);
    for (int i = 0; i < m.w * m.h; i++)
        for (int c = 0; c < 4; c++)
            cr_assert_float_eq(m.p[i * m.nch + c], 1.0f, 1e-6f, "pixel %d channel %d: %g", i, c,
                               m.p[i * m.nch + c]);
    free(m.p);
    free(rib);
    free(out);
    free(d);
}

/* --- --strict ---------------------------------------------------------------------------- */

/* The 1-based line of the first line of file `path` that holds `needle`. */
static int line_of(const char *path, const char *needle)
{
    char *t = tu_read_file(path, NULL);
    cr_assert_not_null(t, "cannot read %s", path);
    const char *at = strstr(t, needle);
    cr_assert_not_null(at, "%s: no \"%s\"", path, needle);
    int line = 1;
    for (const char *q = t; q < at; q++)
        line += *q == '\n';
    free(t);
    return line;
}

/* A strict render that must fail: exit status 1, the message naming
 * `place` and `what`, and neither the image (strict.exr) nor a temporary
 * of it (strict.tmp-PID.exr) left in the directory. */
static void expect_strict_failure(const char *dir, const char *rib, const char *place,
                                  const char *what)
{
    char *out = path_in(dir, "strict.exr");
    char *err = NULL;
    int rc = tu_run(NULL, &err, "%s render --strict -o %s %s", tu_bin("reyes"), out, rib);
    cr_assert_eq(rc, 1, "--strict exit %d, want 1:\n%s", rc, err);
    cr_assert_not_null(strstr(err, place), "the error does not name %s:\n%s", place, err);
    cr_assert_not_null(strstr(err, what), "the error does not say \"%s\":\n%s", what, err);
    cr_assert_not_null(strstr(err, "--strict"), "the error does not name --strict:\n%s", err);
    cr_assert(!tu_exists(out), "--strict left %s", out);
    tu_list l = {0};
    tu_find_files(dir, ".exr", &l);
    for (int i = 0; i < l.n; i++) {
        const char *base = strrchr(l.v[i], '/');
        cr_assert(!strstr(base ? base + 1 : l.v[i], "strict"), "--strict left %s", l.v[i]);
    }
    tu_list_free(&l);
    free(err);
    free(out);
}

Test(shaders, strict_makes_a_missing_texture_an_error_that_writes_no_image)
{
    /* Without --strict the frame renders (the missing colour, exit 0), as
     * the manual says; with it the same scene is an error at the Surface
     * request that named the texture. */
    char *d = tu_tmpdir("sh_strict_tex");
    plane_scene(d, "p.rib", 32, 16, "",
                "Surface \"ptexcolor\" \"string mapname\" [\"nosuch.ptx\"]");
    char *rib = path_in(d, "p.rib"), *out = path_in(d, "plain.exr");
    char *err = reyes(0, "render -o %s %s", out, rib);
    cr_assert_not_null(strstr(err, "nosuch.ptx"), "no warning about the texture:\n%s", err);
    cr_assert(tu_exists(out), "the render without --strict wrote no image");
    char place[1100];
    snprintf(place, sizeof place, "%s:%d:", rib, line_of(rib, "Surface"));
    expect_strict_failure(d, rib, place, "texture \"nosuch.ptx\"");
    free(err);
    free(rib);
    free(out);
    free(d);
}

/* XORs the first bytes of the file's first level-0 face block (format
 * section 5: 64 header bytes, the extended header, the zipped face info
 * and constant data, the level info, then level 0: its zipped face data
 * headers, then the blocks), so that block no longer inflates. */
static void damage_first_face(const char *path)
{
    size_t n;
    unsigned char *b = (unsigned char *)tu_read_file(path, &n);
    cr_assert(b && n > 100, "cannot read %s", path);
#define G32(p) ((uint32_t)(p)[0] | (uint32_t)(p)[1] << 8 | (uint32_t)(p)[2] << 16 | (uint32_t)(p)[3] << 24)
    size_t li = 64 + G32(b + 28) + G32(b + 32) + G32(b + 36);
    size_t ld = li + G32(b + 40);
    size_t block = ld + G32(b + li + 8); /* past level 0's face data headers */
#undef G32
    cr_assert_lt(block + 16, n, "%s: level 0 past the end", path);
    for (int k = 0; k < 16; k++)
        b[block + k] ^= 0x5a;
    cr_assert_eq(tu_write_file(path, b, n), 0);
    free(b);
}

Test(shaders, strict_makes_damaged_or_mismatched_texture_data_an_error_and_passes_a_sound_file)
{
    /* micropolygons of a pixel, 32 a side: the filter reads the face's
     * 16 x 16 level 0, the one damaged below */
    char *d = tu_tmpdir("sh_strict_damage");
    plane_scene(d, "p.rib", 32, 1, "",
                "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"]");
    bake(d, "p.rib", "c.ptx", "--pattern checker --res 16");
    char *rib = path_in(d, "p.rib"), *out = path_in(d, "sound.exr");
    /* a sound file: --strict changes nothing, the image is the plain one's */
    char *err = reyes(0, "render --strict -o %s %s", out, rib);
    cr_assert(tu_exists(out), "--strict refused a sound texture:\n%s", err);
    free(err);
    char *plain = path_in(d, "plain.exr");
    free(reyes(0, "render -q -o %s %s", plain, rib));
    img a = read_img(out), b = read_img(plain);
    cr_assert(a.w == b.w && a.h == b.h && a.nch == b.nch &&
              !memcmp(a.p, b.p, (size_t)a.w * a.h * a.nch * sizeof(float)),
              "--strict changed the image of a sound texture");
    free(a.p);
    free(b.p);
    free(plain);
    char *ptx = path_in(d, "c.ptx");
    damage_first_face(ptx);
    /* the damage is read: without --strict, a warning and zeros, exit 0 */
    err = reyes(0, "render -o %s %s", out, rib);
    cr_assert_not_null(strstr(err, "filled with zeros"), "the damage is not read:\n%s", err);
    free(err);
    char place[1100];
    snprintf(place, sizeof place, "%s:%d:", rib, line_of(rib, "Surface"));
    expect_strict_failure(d, rib, place, "texture \"c.ptx\" is damaged");
    /* a texture made for another mesh: its one face, asked for face 5 */
    bake(d, "p.rib", "c.ptx", "--pattern checker --res 16");
    plane_scene(d, "p.rib", 32, 1, "",
                "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"] \"float faceoffset\" [5]");
    err = reyes(0, "render -o %s %s", out, rib);
    cr_assert_not_null(strstr(err, place), "the warning has no place:\n%s", err);
    cr_assert_not_null(strstr(err, "face 5 channel 0 is out of range"), "%s", err);
    free(err);
    expect_strict_failure(d, rib, place, "face 5 channel 0 is out of range");
    /* a texture with fewer channels than the shader reads (ptexcolor: 3) */
    bake(d, "p.rib", "c.ptx", "--pattern checker --res 16 --channels 2");
    plane_scene(d, "p.rib", 32, 1, "", "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"]");
    free(reyes(0, "render -q -o %s %s", out, rib));
    expect_strict_failure(d, rib, place, "texture \"c.ptx\" has 2 channels; the shader reads 3");
    /* ptextest reads up to three (nchan -3): a one-channel texture is its
     * grey, also with --strict */
    bake(d, "p.rib", "c.ptx", "--pattern constant --color 0.5 --type float --res 8 --channels 1");
    /* (its facing ratio is not faceforwarded: the plane turned to face the eye) */
    plane_scene(d, "p.rib", 8, 1, "",
                "ReverseOrientation\nSurface \"ptextest\" \"string mapname\" [\"c.ptx\"]");
    free(reyes(0, "render -q --strict -o %s %s", out, rib));
    img g1 = read_img(out);
    for (int i = 0; i < g1.w * g1.h; i++)
        cr_assert(g1.p[i * g1.nch] > 0 && g1.p[i * g1.nch] == g1.p[i * g1.nch + 1] &&
                      g1.p[i * g1.nch] == g1.p[i * g1.nch + 2],
                  "pixel %d: %g %g %g is not a grey", i, g1.p[i * g1.nch], g1.p[i * g1.nch + 1],
                  g1.p[i * g1.nch + 2]);
    free(g1.p);
    bake(d, "p.rib", "c.ptx", "--pattern checker --res 16");
    /* an offset past an int is clamped to 2^30, not converted into garbage */
    plane_scene(d, "p.rib", 32, 1, "",
                "Surface \"ptexcolor\" \"string mapname\" [\"c.ptx\"] \"float faceoffset\" [1e30]");
    err = reyes(0, "render -o %s %s", out, rib);
    cr_assert_not_null(strstr(err, "face 1073741824 channel 0 is out of range"), "%s", err);
    free(err);
    free(ptx);
    free(rib);
    free(out);
    free(d);
}

Test(shaders, strict_makes_an_unknown_or_wrong_kind_shader_an_error)
{
    char *d = tu_tmpdir("sh_strict_shader");
    static const char *body[] = {"Surface \"nosuchshader\"", "Displacement \"nosuchdisp\"",
                                 "Surface \"pointlight\""};
    static const char *what[] = {"unknown surface shader \"nosuchshader\"",
                                 "unknown displacement shader \"nosuchdisp\"",
                                 "shader \"pointlight\" is a light shader, not a surface shader"};
    for (int k = 0; k < 3; k++) {
        plane_scene(d, "p.rib", 32, 16, "", body[k]);
        char *rib = path_in(d, "p.rib");
        char place[1100];
        snprintf(place, sizeof place, "%s:%d:", rib, line_of(rib, body[k]));
        expect_strict_failure(d, rib, place, what[k]);
        free(rib);
    }
    free(d);
}

/* --- the legacy nonquad scene ------------------------------------------------------------ */

/* The comparison with ../shared/ptex-legacy/nonquad/test/preview.png
 * (148 x 148 RGB, the original RenderMan render, on white):
 *   - our scenes/nonquad/nonquad.rib renders 592 x 592 RGBA, composited
 *     over white and reduced by 4 x 4 box averages to the preview's grid;
 *   - MAD: mean absolute difference over all pixels and channels;
 *   - interior mean: the mean colour of the pixels at least 2 pixels
 *     inside the plane in both images (the texture's brightness times the
 *     facing ratio; the camera fit used only the silhouette's corners, so
 *     this is a prediction, not a fit);
 *   - texture spectrum correlation: Pearson correlation of the 2-D DFT
 *     magnitudes (DC dropped) of a Hann-windowed 32 x 32 patch at the
 *     centre, per channel: the direction and spacing of the texture's
 *     lines, insensitive to the sub-pixel phase a fitted camera cannot
 *     get right.
 * Baselines that give the figures meaning: a flat grey image (MAD), our
 * own render mirrored left to right (same statistics, wrong geometry and
 * wrong line direction). */
#define NQ 148
#define WIN 32

static float *to_preview_grid(const img *m)
{
    int f = m->w / NQ;
    cr_assert(m->w == NQ * f && m->h == NQ * f, "%dx%d is not a multiple of %d", m->w, m->h, NQ);
    float *o = malloc((size_t)NQ * NQ * 3 * sizeof *o);
    for (int y = 0; y < NQ; y++)
        for (int x = 0; x < NQ; x++)
            for (int c = 0; c < 3; c++) {
                double acc = 0;
                for (int j = 0; j < f; j++)
                    for (int i = 0; i < f; i++) {
                        const float *q = px(m, x * f + i, y * f + j);
                        float a = m->nch >= 4 ? q[3] : 1;
                        acc += q[c] + (1 - a); /* premultiplied, over white */
                    }
                o[((size_t)y * NQ + x) * 3 + c] = (float)(acc / (f * f));
            }
    return o;
}

static double mad(const float *a, const float *b)
{
    double s = 0;
    for (int i = 0; i < NQ * NQ * 3; i++)
        s += fabs((double)a[i] - b[i]);
    return s / (NQ * NQ * 3);
}

/* Mean over pixels with no near-white pixel within 2 in either image. */
static void interior_means(const float *a, const float *b, double *ma, double *mb)
{
    double sa = 0, sb = 0;
    long n = 0;
    for (int y = 2; y < NQ - 2; y++)
        for (int x = 2; x < NQ - 2; x++) {
            int in = 1;
            for (int j = -2; j <= 2 && in; j++)
                for (int i = -2; i <= 2 && in; i++)
                    for (int c = 0; c < 3; c++) {
                        size_t k = ((size_t)(y + j) * NQ + x + i) * 3 + c;
                        if (a[k] > 0.6f || b[k] > 0.6f)
                            in = 0;
                    }
            if (!in)
                continue;
            for (int c = 0; c < 3; c++) {
                sa += a[((size_t)y * NQ + x) * 3 + c];
                sb += b[((size_t)y * NQ + x) * 3 + c];
                n++;
            }
        }
    cr_assert_gt(n, 3 * 2500, "the plane covers too few pixels (%ld)", n / 3);
    *ma = sa / n;
    *mb = sb / n;
}

static void spectrum(const float *a, int ch, double *mag)
{
    static double v[WIN][WIN];
    double mean = 0;
    for (int j = 0; j < WIN; j++)
        for (int i = 0; i < WIN; i++) {
            v[j][i] = a[((size_t)(NQ / 2 - WIN / 2 + j) * NQ + NQ / 2 - WIN / 2 + i) * 3 + ch];
            mean += v[j][i];
        }
    mean /= WIN * WIN;
    for (int j = 0; j < WIN; j++)
        for (int i = 0; i < WIN; i++) {
            double h = (0.5 - 0.5 * cos(2 * M_PI * (i + 0.5) / WIN)) *
                       (0.5 - 0.5 * cos(2 * M_PI * (j + 0.5) / WIN));
            v[j][i] = (v[j][i] - mean) * h;
        }
    for (int q = 0; q < WIN; q++)
        for (int p = 0; p < WIN; p++) {
            double re = 0, im = 0;
            for (int j = 0; j < WIN; j++)
                for (int i = 0; i < WIN; i++) {
                    double t = -2 * M_PI * ((double)p * i / WIN + (double)q * j / WIN);
                    re += v[j][i] * cos(t);
                    im += v[j][i] * sin(t);
                }
            mag[q * WIN + p] = sqrt(re * re + im * im);
        }
}

static double spectrum_corr(const float *a, const float *b)
{
    static double ma[WIN * WIN], mb[WIN * WIN];
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    int n = 0;
    for (int ch = 0; ch < 3; ch++) {
        spectrum(a, ch, ma);
        spectrum(b, ch, mb);
        for (int k = 1; k < WIN * WIN; k++) {
            sa += ma[k];
            sb += mb[k];
            saa += ma[k] * ma[k];
            sbb += mb[k] * mb[k];
            sab += ma[k] * mb[k];
            n++;
        }
    }
    double mx = sa / n, my = sb / n;
    return (sab / n - mx * my) / sqrt((saa / n - mx * mx) * (sbb / n - my * my));
}

Test(shaders, legacy_nonquad_scene_compares_with_its_renderman_preview, .timeout = 120)
{
    char *d = tu_tmpdir("sh_nonquad");
    char *out = path_in(d, "nq.png");
    char *err = reyes(0, "render -o %s --shader-path %s scenes/nonquad/nonquad.rib", out,
                      shader_dir());
    cr_assert_eq(count(err, "warning"), 0, "%s", err);
    free(err);
    img ours = read_img(out), prev = read_img(tu_shared("ptex-legacy/nonquad/test/preview.png"));
    cr_assert(prev.w == NQ && prev.h == NQ && prev.nch == 3);
    float *a = to_preview_grid(&ours), *b = prev.p;
    float *mirror = malloc((size_t)NQ * NQ * 3 * sizeof *mirror);
    float *grey = malloc((size_t)NQ * NQ * 3 * sizeof *grey);
    for (int y = 0; y < NQ; y++)
        for (int x = 0; x < NQ; x++)
            for (int c = 0; c < 3; c++) {
                mirror[((size_t)y * NQ + x) * 3 + c] = a[((size_t)y * NQ + NQ - 1 - x) * 3 + c];
                grey[((size_t)y * NQ + x) * 3 + c] = 0.5f;
            }
    double m_ours = mad(a, b), m_grey = mad(grey, b), m_mirror = mad(mirror, b);
    double mean_ours, mean_prev;
    interior_means(a, b, &mean_ours, &mean_prev);
    double s_ours = spectrum_corr(a, b), s_mirror = spectrum_corr(mirror, b);
    cr_log_info("nonquad vs preview.png: MAD %.4f (flat grey %.4f, mirrored %.4f); interior mean "
                "%.4f vs %.4f; texture spectrum correlation %.3f (mirrored %.3f)",
                m_ours, m_grey, m_mirror, mean_ours, mean_prev, s_ours, s_mirror);
    /* Measured when written: MAD 0.060 (grey 0.484, mirrored 0.080),
     * interior means 0.067 and 0.067, spectrum correlation 0.62 (mirrored
     * 0.32; a view with the texture turned 90 degrees gave 0.02). */
    cr_assert_lt(m_ours, 0.25 * m_grey, "MAD %.4f: not much better than flat grey (%.4f)", m_ours,
                 m_grey);
    cr_assert_lt(m_ours, m_mirror - 0.01, "MAD %.4f: the plane is not where the preview has it "
                 "(mirrored image: %.4f)", m_ours, m_mirror);
    cr_assert_lt(fabs(mean_ours - mean_prev), 0.01, "interior mean %.4f vs the preview's %.4f: "
                 "texture or facing ratio off", mean_ours, mean_prev);
    cr_assert_gt(s_ours, 0.45, "texture spectrum correlation %.3f: the lines do not run as in the "
                 "preview", s_ours);
    cr_assert_gt(s_ours, s_mirror + 0.15, "spectrum correlation %.3f, mirrored %.3f", s_ours,
                 s_mirror);
    free(a);
    free(mirror);
    free(grey);
    free(ours.p);
    free(prev.p);
    free(out);
    free(d);
}

Test(shaders, legacy_nonquad_ribs_render_as_they_are, .timeout = 120)
{
    /* tritest.rib and uv.rib unchanged, with our shaders and the texture
     * folder on the paths: they render (warning about the Maya options
     * they carry), find their shaders, and tritest.rib's
     * test5/pPlane1Unsub.ptx is found by its file name in test/. */
    char *d = tu_tmpdir("sh_legacy");
    char out[1200];
    snprintf(out, sizeof out, "%s/tritest.exr", d);
    char *err = reyes(0, "render --res 256x256 -o %s --shader-path %s --texture-path %s %s", out,
                      shader_dir(), tu_shared("ptex-legacy/nonquad/test"),
                      tu_shared("ptex-legacy/nonquad/tritest.rib"));
    cr_assert_eq(count(err, "unknown surface shader"), 0, "%s", err);
    cr_assert_eq(count(err, "found by its file name"), 1, "%s", err);
    /* said at the Surface request that names the texture (line 92) */
    cr_assert(strstr(err, "tritest.rib:92: warning: texture \"test5/pPlane1Unsub.ptx\""), "%s", err);
    free(err);
    img m = read_img(out);
    int covered = 0;
    for (int i = 0; i < m.w * m.h; i++) {
        const float *c = &m.p[i * m.nch];
        covered += c[3] > 0.999f;
        /* the missing-texture colour is magenta */
        cr_assert(!(c[0] > 0.5f && c[2] > 0.5f && c[1] < 0.1f), "pixel %d looks missing: %g %g %g",
                  i, c[0], c[1], c[2]);
    }
    cr_assert_gt(covered, m.w * m.h / 2, "the crop window should be mostly plane");
    free(m.p);

    /* uv.rib: Ci = (u, v, 0) times the facing ratio */
    snprintf(out, sizeof out, "%s/uv.exr", d);
    err = reyes(0, "render --res 128x128 -o %s --shader-path %s %s", out, shader_dir(),
                tu_shared("ptex-legacy/nonquad/uv.rib"));
    cr_assert_eq(count(err, "unknown surface shader"), 0, "%s", err);
    free(err);
    m = read_img(out);
    float rmax = 0, gmax = 0;
    for (int i = 0; i < m.w * m.h; i++) {
        const float *c = &m.p[i * m.nch];
        if (c[3] < 0.999f)
            continue;
        cr_assert_eq(c[2], 0, "blue at pixel %d: %g", i, c[2]);
        rmax = fmaxf(rmax, c[0]);
        gmax = fmaxf(gmax, c[1]);
    }
    cr_assert(rmax > 0.5f && gmax > 0.5f, "u and v should reach across [0, 1]: %g %g", rmax, gmax);
    free(m.p);
    free(d);
}

/* --- reyes bake ------------------------------------------------------------------------------ */

static ptx_texture *open_tex(ptx_cache *c, const char *path)
{
    ptx_texture *t;
    ptx_err e;
    cr_assert_eq(ptx_cache_get(c, path, &t, &e), 0, "%s: %s", path, e.msg);
    return t;
}

Test(shaders, bake_gives_the_face_tables_the_original_ptex_tools_wrote, .timeout = 60)
{
    /* The legacy textures were written by the Ptex authors' own tools for
     * these meshes: a baked file must number, flag and connect its faces
     * the same way (adjacent faces and edges, subface bits), or filters
     * would cross edges into the wrong faces.  pPlane1Unsub.ptx has 128 x
     * 128 quads and 64 x 64 subfaces, which is what --res 128 gives. */
    static const struct { const char *mesh, *ptx; int res; } cases[] = {
        {"ptex-legacy/nonquad/tritest.obj", "ptex-legacy/nonquad/test/pPlane1Unsub.ptx", 128},
        {"ptex-legacy/nonquad/tritestsub.obj", "ptex-legacy/nonquad/test/pPlane1.ptx", 0},
        {"ptex-legacy/cube/cube.obj", "ptex-legacy/cube/text/cube.ptx", 0},
        {"ptex-legacy/tri/triangle.rib", "ptex-legacy/tri/tri.ptx", 0},
    };
    char *d = tu_tmpdir("sh_bake");
    ptx_cache_opts co;
    memset(&co, 0, sizeof co);
    co.size = sizeof co;
    ptx_cache *cache;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&co, &cache, &e), 0);
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        char out[1200];
        snprintf(out, sizeof out, "%s/%zu.ptx", d, k);
        free(reyes(0, "bake -q %s --res %d -o %s", tu_shared(cases[k].mesh),
                   cases[k].res ? cases[k].res : 4, out));
        ptx_texture *a = open_tex(cache, out), *b = open_tex(cache, tu_shared(cases[k].ptx));
        const ptx_info *ia = ptx_texture_info(a), *ib = ptx_texture_info(b);
        cr_assert_eq(ia->nfaces, ib->nfaces, "%s: %d faces, the original has %d", cases[k].mesh,
                     ia->nfaces, ib->nfaces);
        cr_assert_eq(ia->meshtype, ib->meshtype, "%s: mesh type", cases[k].mesh);
        for (int f = 0; f < ia->nfaces; f++) {
            const ptx_faceinfo *fa = ptx_texture_face(a, f), *fb = ptx_texture_face(b, f);
            int na = ia->meshtype == PTX_MESH_TRIANGLE ? 3 : 4;
            for (int eid = 0; eid < na; eid++) {
                cr_assert_eq(fa->adjfaces[eid], fb->adjfaces[eid], "%s face %d edge %d: neighbour "
                             "%d, the original has %d", cases[k].mesh, f, eid, fa->adjfaces[eid],
                             fb->adjfaces[eid]);
                if (fb->adjfaces[eid] >= 0)
                    cr_assert_eq(ptx_adjedge(fa, eid), ptx_adjedge(fb, eid), "%s face %d edge %d: "
                                 "neighbour's edge", cases[k].mesh, f, eid);
            }
            cr_assert_eq(fa->flags & PTX_FACE_SUBFACE, fb->flags & PTX_FACE_SUBFACE,
                         "%s face %d: subface flag", cases[k].mesh, f);
            if (cases[k].res)
                cr_assert(fa->ulog2 == fb->ulog2 && fa->vlog2 == fb->vlog2, "%s face %d: %dx%d, "
                          "the original %dx%d", cases[k].mesh, f, 1 << fa->ulog2, 1 << fa->vlog2,
                          1 << fb->ulog2, 1 << fb->vlog2);
        }
        ptx_texture_release(a);
        ptx_texture_release(b);
    }
    ptx_cache_free(cache);
    free(d);
}

/* A bake ended while it writes leaves nothing: by SIGTERM (a farm's kill)
 * and by SIGKILL, which no handler sees.  Its temporary is an unnamed file
 * (O_TMPFILE) the kernel frees, or on a file system without those a named
 * one its signal handler removes (SIGTERM only).  The test waits until the
 * bake has its temporary open, so the signal comes mid-write. */
Test(shaders, a_bake_killed_mid_write_leaves_nothing, .timeout = 90)
{
    char *d = tu_tmpdir("sh_bakekill");
    char bin[4096], mesh[4096];
    cr_assert(realpath(tu_bin("reyes"), bin) && realpath(tu_shared("meshes/catmark_cube.obj"), mesh));
    static const struct { const char *sig; const char *status; } kills[] = {
        {"TERM", "status=143"}, {"KILL", "status=137"}};
    for (int k = 0; k < 2; k++) {
        char *out = NULL;
        int rc = tu_run(&out, NULL,
                        "cd '%s' && { '%s' bake -q '%s' --res 4096 -o big.ptx & pid=$!; "
                        "for i in $(seq 200); do "
                        "  if ls big.ptx.tmp* >/dev/null 2>&1; then echo tmp-seen named-tmp; break; fi; "
                        "  ls -l /proc/$pid/fd 2>/dev/null | grep -qF \"$(pwd -P)/#\" "
                        "    && echo tmp-seen && break; sleep 0.05; "
                        "done; kill -%s $pid; wait $pid; echo status=$?; ls -A; }",
                        d, bin, mesh, kills[k].sig);
        cr_assert_eq(rc, 0, "%s", out);
        cr_assert_not_null(strstr(out, "tmp-seen"), "the bake never opened its temporary: %s",
                           out);
        if (k == 1 && strstr(out, "named-tmp")) {
            /* no O_TMPFILE here: a named temporary, which no handler can
             * remove after SIGKILL; nothing to judge */
            free(out);
            continue;
        }
        const char *listing = strstr(out, kills[k].status);
        cr_assert_not_null(listing, "not ended by SIG%s: %s", kills[k].sig, out);
        cr_assert(!strstr(listing, "big.ptx"), "SIG%s left behind: %s", kills[k].sig, listing);
        free(out);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", d);
    free(d);
}

Test(shaders, bake_density_follows_the_surface_size)
{
    /* A flat 4 x 1 rectangle (bilinear: the limit surface is the polygon,
     * dP/du = 4, dP/dv = 1) at 10 texels per unit needs 40 and 10 texels:
     * rounded up to 64 x 16.  A 1 x 1 square next to it: 16 x 16. */
    char *d = tu_tmpdir("sh_density");
    write_text(d, "r.rib",
               "WorldBegin\nPointsPolygons [4 4] [0 1 2 3  1 4 5 2] \"P\" [0 0 0  4 0 0  4 1 0  "
               "0 1 0  5 0 0  5 1 0]\nWorldEnd\n");
    bake(d, "r.rib", "r.ptx", "--density 10 --pattern faces");
    ptx_cache_opts co;
    memset(&co, 0, sizeof co);
    co.size = sizeof co;
    ptx_cache *cache;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&co, &cache, &e), 0);
    char *p = path_in(d, "r.ptx");
    ptx_texture *t = open_tex(cache, p);
    const ptx_faceinfo *f0 = ptx_texture_face(t, 0), *f1 = ptx_texture_face(t, 1);
    cr_assert(f0->ulog2 == 6 && f0->vlog2 == 4, "4 x 1 face: %dx%d", 1 << f0->ulog2,
              1 << f0->vlog2);
    cr_assert(f1->ulog2 == 4 && f1->vlog2 == 4, "1 x 1 face: %dx%d", 1 << f1->ulog2,
              1 << f1->vlog2);
    cr_assert_eq(f0->adjfaces[1], 1, "the faces share edge 1 of face 0");
    ptx_texture_release(t);
    ptx_cache_free(cache);
    free(p);
    free(d);
}
