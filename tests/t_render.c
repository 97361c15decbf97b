/* t_render.c: whole renders through bin/reyes, judged by analytic answers,
 * by an independent projection of the limit surface, by bit-exact
 * comparisons between runs, and by what is left on disk after failures.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Scenes are written inline, small (at most 200 x 150 pixels) so the file
 * stays fast under the sanitizers.  Images are read back through the
 * image shim (ry_img_read: floats, channels in file order as OpenImageIO
 * presents them: R G B A then Z); EXR window metadata and PNG headers are
 * parsed here byte by byte, so those checks do not rest on the library
 * that wrote them.
 *
 * Where a number comes from:
 *   - orthographic views with ScreenWindow chosen so that one scene unit
 *     is exactly 100 pixels make areas and depths plain arithmetic;
 *   - jittered stratified sampling estimates coverage without bias, each
 *     stratum an edge crosses adding at most 1/(samples) of error with a
 *     random sign, which bounds the alpha sums;
 *   - the silhouette test projects the OpenSubdiv limit surface itself,
 *     with camera maths written here (not camera.c). */
#include <criterion/criterion.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <dirent.h>
#include <unistd.h>

#include "camera.h"
#include "imgout.h"
#include "json.h"
#include "osd.h"
#include "testutil.h"

/* --- helpers ------------------------------------------------------------------- */

typedef struct img {
    int w, h, nch;
    float *px;
} img;

static void img_load(img *im, const char *path)
{
    ry_err err;
    memset(im, 0, sizeof *im);
    int rc = ry_img_read(path, &im->w, &im->h, &im->nch, &im->px, &err);
    cr_assert_eq(rc, 0, "cannot read %s: %s", path, err.msg);
}

static float at(const img *im, int x, int y, int c) { return im->px[((size_t)y * im->w + x) * im->nch + c]; }

static char *cat(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *p = malloc(n);
    snprintf(p, n, "%s/%s", dir, name);
    return p;
}

/* Loads dir/name (it must read). */
static void img_load_in(img *im, const char *dir, const char *name)
{
    char *p = cat(dir, name);
    img_load(im, p);
    free(p);
}

/* Writes text to dir/name; returns the malloc'd path. */
static char *put(const char *dir, const char *name, const char *text)
{
    char *p = cat(dir, name);
    cr_assert_eq(tu_write_file(p, text, strlen(text)), 0, "cannot write %s", p);
    return p;
}

/* Runs `reyes render ARGS`; returns the exit status, stderr in *err. */
static int reyes(char **err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int reyes(char **err, const char *fmt, ...)
{
    char args[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    char *e = NULL;
    int rc = tu_run(NULL, &e, "%s render %s", tu_bin("reyes"), args);
    if (err)
        *err = e;
    else
        free(e);
    return rc;
}

/* Renders and requires success. */
#define RENDER(...)                                                                      \
    do {                                                                                 \
        char *e_ = NULL;                                                                 \
        int rc_ = reyes(&e_, __VA_ARGS__);                                               \
        cr_assert_eq(rc_, 0, "reyes render failed (%d): %s", rc_, e_ ? e_ : "");         \
        free(e_);                                                                        \
    } while (0)

/* Writes rib to dir/name, renders it (it must succeed) and loads the
 * image it writes, dir/image. */
static void render_and_load(const char *dir, const char *name, const char *rib, const char *image,
                            img *im)
{
    char *path = put(dir, name, rib), *out = cat(dir, image);
    RENDER("-q %s", path);
    img_load(im, out);
    free(out);
    free(path);
}

/* The sum of channel c over the image: for alpha, the covered area in
 * pixels (the pixel filter's weights sum to one). */
static double channel_sum(const img *im, int c)
{
    double s = 0;
    for (long i = 0; i < (long)im->w * im->h; i++)
        s += im->px[(size_t)i * im->nch + c];
    return s;
}

/* The statistics JSON a render wrote. */
static json_value *load_stats(const char *path)
{
    char msg[256];
    json_value *v = json_parse_file(path, msg, sizeof msg);
    cr_assert_not_null(v, "%s: %s", path, msg);
    return v;
}

/* Writes rib to dir/NAME.rib, renders it with opts (to dir/NAME.exr) and
 * returns its statistics (dir/NAME.json). */
static json_value *render_stats(const char *dir, const char *name, const char *rib,
                                const char *opts)
{
    char file[64];
    snprintf(file, sizeof file, "%s.rib", name);
    char *path = put(dir, file, rib);
    snprintf(file, sizeof file, "%s.json", name);
    char *js = cat(dir, file);
    snprintf(file, sizeof file, "%s.exr", name);
    char *out = cat(dir, file);
    RENDER("-q %s --stats-json %s -o %s %s", opts, js, out, path);
    json_value *v = load_stats(js);
    free(path);
    free(js);
    free(out);
    return v;
}

static int same_pixels(const img *a, const img *b)
{
    return a->w == b->w && a->h == b->h && a->nch == b->nch &&
           memcmp(a->px, b->px, (size_t)a->w * a->h * a->nch * sizeof(float)) == 0;
}

static long differing_pixels(const img *a, const img *b)
{
    long n = 0;
    for (long i = 0; i < (long)a->w * a->h; i++)
        n += memcmp(&a->px[i * a->nch], &b->px[i * b->nch], a->nch * sizeof(float)) != 0;
    return n;
}

/* The dataWindow and displayWindow (xmin ymin xmax ymax, inclusive) of an
 * OpenEXR file, from its header. */
static void exr_windows(const char *path, int data[4], int disp[4])
{
    size_t len;
    unsigned char *b = (unsigned char *)tu_read_file(path, &len);
    cr_assert_not_null(b, "%s", path);
    static const char *const names[2] = {"dataWindow", "displayWindow"};
    for (int w = 0; w < 2; w++) {
        const char *type;
        unsigned size;
        const unsigned char *v = tu_exr_attr(b, len, names[w], &type, &size);
        cr_assert_not_null(v, "%s: no %s", path, names[w]);
        cr_assert_str_eq(type, "box2i");
        cr_assert_eq(size, 16);
        int *dst = w ? disp : data;
        for (int k = 0; k < 4; k++)
            dst[k] = (int32_t)(v[4 * k] | v[4 * k + 1] << 8 | v[4 * k + 2] << 16 |
                               (uint32_t)v[4 * k + 3] << 24);
    }
    free(b);
}

/* Names in dir that contain needle. */
static int count_substr(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

static int count_names(const char *dir, const char *needle)
{
    char *out = NULL;
    tu_run(&out, NULL, "ls -a '%s'", dir);
    int n = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n"))
        n += strstr(line, needle) != NULL;
    free(out);
    return n;
}

/* --- analytic: coverage of a unit square ------------------------------------------ */

/* 200 x 150 pixels over ScreenWindow [-1, 1] x [-0.75, 0.75]: 100 pixels
 * per unit in x and y, orthographic (the RI default projection). */
#define FRAME_100 "Format 200 150 1\nScreenWindow -1 1 -0.75 0.75\n"

static double alpha_sum(const img *im, int ach)
{
    double s = 0;
    for (int y = 0; y < im->h; y++)
        for (int x = 0; x < im->w; x++)
            s += at(im, x, y, ach);
    return s;
}

/* One RIB, one frame per case (the image library costs half a second to
 * load per process, so cases share a process). */
typedef struct frames {
    char *dir, *rib;
    size_t len, cap;
    int n;
} frames;

static void frames_begin(frames *f, const char *tag)
{
    memset(f, 0, sizeof *f);
    f->dir = tu_tmpdir(tag);
    cr_assert_not_null(f->dir);
}

static void frames_add(frames *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void frames_add(frames *f, const char *fmt, ...)
{
    char body[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(body, sizeof body, fmt, ap);
    va_end(ap);
    char head[1200];
    f->n++;
    snprintf(head, sizeof head, "FrameBegin %d\nDisplay \"%s/f%d.exr\" \"file\" \"rgba\"\n", f->n,
             f->dir, f->n);
    size_t need = f->len + strlen(head) + strlen(body) + 32;
    if (need > f->cap) {
        f->cap = 2 * need;
        f->rib = realloc(f->rib, f->cap);
    }
    f->len += (size_t)sprintf(f->rib + f->len, "%s%sFrameEnd\n", head, body);
}

static void frames_render(frames *f, const char *extra)
{
    char *path = put(f->dir, "frames.rib", f->rib);
    RENDER("-q %s %s", extra ? extra : "", path);
    free(path);
}

static void frames_load(const frames *f, int k, img *im)
{
    char name[64];
    snprintf(name, sizeof name, "f%d.exr", k);
    char *p = cat(f->dir, name);
    img_load(im, p);
    free(p);
}

static void frames_end(frames *f)
{
    free(f->rib);
    free(f->dir);
}

Test(render, unit_square_covers_its_area)
{
    /* offset so that no edge falls on a pixel or stratum boundary */
    static const char axis[] =
        "-0.3766 -0.4433 1  0.6234 -0.4433 1  0.6234 0.5567 1  -0.3766 0.5567 1";
    /* the same size turned 27 degrees about (0.1, 0.05): corners
     * c + R(+-0.5, +-0.5), every edge crossing strata slantwise */
    double c = cos(27 * M_PI / 180), s = sin(27 * M_PI / 180);
    double q[4][2] = {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
    char turned[512] = "";
    for (int k = 0; k < 4; k++) {
        char one[96];
        snprintf(one, sizeof one, "%.9g %.9g 1  ", 0.1 + c * q[k][0] - s * q[k][1],
                 0.05 + s * q[k][0] + c * q[k][1]);
        strcat(turned, one);
    }
    static const char *filters[] = {"\"box\" 1 1", "\"gaussian\" 2 2"};
    frames f;
    frames_begin(&f, "square");
    for (int k = 0; k < 4; k++)
        frames_add(&f,
                   FRAME_100 "PixelSamples 4 4\nPixelFilter %s\n"
                   "WorldBegin\nSurface \"constant\"\n"
                   "PointsPolygons [4] [0 1 2 3] \"P\" [%s]\nWorldEnd\n",
                   filters[k % 2], k < 2 ? axis : turned);
    frames_render(&f, NULL);
    for (int k = 0; k < 4; k++) {
        img im;
        frames_load(&f, k + 1, &im);
        cr_assert_eq(im.w, 200);
        cr_assert_eq(im.h, 150);
        cr_assert_eq(im.nch, 4);
        /* A unit square is 100 x 100 = 10000 pixels wherever it lies; 0.1 %
         * is 10 pixels.  With the box filter each pixel's alpha is the
         * fraction of its 16 jittered samples inside: unbiased, the only
         * uncertain samples being those in strata an edge crosses, each
         * off by at most 1/16 with a random sign: about 4 x 100 x 4
         * strata, sd near 0.5 * sqrt(1600) / 16 = 1.25 px.  The
         * normalised gaussian spreads an edge over 2 pixels but keeps the
         * integral up to the ripple of its weight sum over sample offsets,
         * which averages out along an edge the same way. */
        double sum = alpha_sum(&im, 3);
        cr_assert(fabs(sum - 10000) <= 10, "case %d (%s, %s): alpha sum %.3f, expected 10000 +- 10",
                  k, filters[k % 2], k < 2 ? "axis-aligned" : "turned", sum);
        for (long i = 0; i < 200L * 150; i++)
            cr_assert(im.px[4 * i + 3] >= -1e-4f && im.px[4 * i + 3] <= 1.0001f);
        free(im.px);
    }
    frames_end(&f);
}

/* --- analytic: a constant plane under every filter --------------------------------- */

static const char *const every_filter[] = {
    "\"box\" 1 1", "\"triangle\" 2 2", "\"gaussian\" 2 2", "\"catmull-rom\" 4 4",
    "\"mitchell\" 4 4", "\"blackman-harris\" 3 3", "\"sinc\" 4 4",
    /* odd and unequal widths */
    "\"sinc\" 3.3 2.7", "\"gaussian\" 1.7 3.1", "\"catmull-rom\" 3 5", "\"box\" 2 1"};
#define NFILTERS (int)(sizeof every_filter / sizeof *every_filter)

Test(render, constant_plane_is_constant_under_every_filter)
{
    /* the plane reaches 1.5 units past the frame on every side, more than
     * any filter radius here (3 px = 0.1 units) */
    frames f;
    frames_begin(&f, "plane");
    for (int interp = 0; interp < 2; interp++)
        for (int k = 0; k < NFILTERS; k++)
            frames_add(&f,
                       "Format 96 64 1\nScreenWindow -1.5 1.5 -1 1\nPixelSamples 3 3\n"
                       "PixelFilter %s\nWorldBegin\nSurface \"constant\"\n"
                       "ShadingInterpolation \"%s\"\nColor [0.25 0.5 0.75]\n"
                       "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\n"
                       "WorldEnd\n",
                       every_filter[k], interp ? "smooth" : "constant");
    frames_render(&f, NULL);
    static const float want[4] = {0.25f, 0.5f, 0.75f, 1};
    for (int interp = 0; interp < 2; interp++)
        for (int k = 0; k < NFILTERS; k++) {
            /* Constant interpolation: every sample carries the colour
             * exactly, so a pixel is c * sum(w) / sum(w), a few float
             * roundings of sums of at most ~800 weights: 1e-5.  Smooth:
             * barycentric weights come from edge functions in raster
             * coordinates (up to ~100 here), each with an absolute error
             * near 100 * 2^-24 / (2 * a 1-px micropolygon's area), about
             * 1e-5, and the hider does not renormalise them, so the
             * interpolated constant is good to about 3e-5 here: 1e-4.
             * (It grows with the frame: see
             * smooth_constants_are_exact_on_large_frames.) */
            double tol = interp ? 1e-4 : 1e-5;
            img im;
            frames_load(&f, interp * NFILTERS + k + 1, &im);
            cr_assert_eq(im.nch, 4);
            cr_assert_eq(im.w, 96);
            double worst = 0;
            for (long i = 0; i < (long)im.w * im.h; i++)
                for (int c = 0; c < 4; c++)
                    worst = fmax(worst, fabs(im.px[4 * i + c] - want[c]) / want[c]);
            cr_assert_leq(worst, tol, "%s, %s interpolation: relative error %g", every_filter[k],
                          interp ? "smooth" : "constant", worst);
            free(im.px);
        }
    frames_end(&f);
}

/* --- analytic: depth of a tilted plane ---------------------------------------------- */

/* The plane z = 5 + 0.5 x + 0.25 y in camera space (orthographic: camera z
 * is depth), corners (+-2, +-2), well past the 2 x 1.5 unit frame. */
static const char tilted_plane[] =
    "PointsPolygons [4] [0 1 2 3] \"P\" [-2 -2 3.5  2 -2 5.5  2 2 6.5  -2 2 4.5]\n";

static double plane_z(double x, double y) { return 5 + 0.5 * x + 0.25 * y; }

/* Camera x, y of a raster position in FRAME_100 (raster y runs down). */
static double cam_x(double rx) { return rx / 100.0 - 1; }
static double cam_y(double ry) { return 0.75 - ry / 100.0; }

Test(render, z_of_a_tilted_plane_at_pixel_centres)
{
    char *dir = tu_tmpdir("zplane");
    char *zout = cat(dir, "z.exr"), *sec = cat(dir, "zonly.exr");
    char rib[2048];
    /* one sample per pixel, not jittered: it lies at the pixel centre */
    snprintf(rib, sizeof rib,
             FRAME_100 "PixelSamples 1 1\nHider \"hidden\" \"jitter\" [0]\nPixelFilter \"box\" 1 1\n"
             "Display \"%s\" \"file\" \"rgbaz\"\nDisplay \"+%s\" \"file\" \"z\"\n"
             "WorldBegin\nSurface \"constant\"\n%sWorldEnd\n",
             zout, sec, tilted_plane);
    char *path = put(dir, "z.rib", rib);
    RENDER("-q %s", path);
    img im, zi;
    img_load(&im, zout);
    img_load(&zi, sec);
    cr_assert_eq(im.nch, 5, "rgbaz: R G B A Z");
    cr_assert_eq(zi.nch, 1, "the secondary display holds z alone");
    cr_assert_eq(zi.w, 200);
    cr_assert_eq(zi.h, 150);
    /* the depth is linear in raster position, so interpolating it over
     * the micropolygons is exact but for rounding: the barycentric weights
     * (see the smooth-interpolation test) put about 3e-5 of relative error
     * on z, and the plane's points are exact floats to 1e-7.  1e-4 * z. */
    double worst = 0;
    for (int y = 0; y < 150; y++)
        for (int x = 0; x < 200; x++) {
            double want = plane_z(cam_x(x + 0.5), cam_y(y + 0.5));
            double got = at(&im, x, y, 4);
            worst = fmax(worst, fabs(got - want) / want);
            cr_assert_eq(at(&im, x, y, 4), at(&zi, x, y, 0),
                         "rgbaz and the z display disagree at %d %d", x, y);
        }
    cr_assert_leq(worst, 1e-4, "relative depth error %g", worst);
    free(im.px);
    free(zi.px);
    free(path);
    free(zout);
    free(sec);
    free(dir);
}

Test(render, z_min_filter_with_jitter_stays_within_the_pixel)
{
    /* 4 x 4 jittered samples and the default "min" depth filter: a
     * pixel's z is the smallest depth among its samples.  Each lies in
     * its own stratum, so it is at least the plane's minimum over the
     * pixel (at a corner, a plane being linear) and at most the minimum
     * over the stratum holding that corner plus the plane's change across
     * one stratum: (|dz/dx| + |dz/dy|) / 4 pixels. */
    char *dir = tu_tmpdir("zmin");
    char *out = cat(dir, "z.exr");
    char rib[2048];
    snprintf(rib, sizeof rib,
             FRAME_100 "PixelSamples 4 4\nPixelFilter \"gaussian\" 2 2\n"
             "Display \"%s\" \"file\" \"z\"\nWorldBegin\nSurface \"constant\"\n%sWorldEnd\n", out,
             tilted_plane);
    char *path = put(dir, "z.rib", rib);
    RENDER("-q %s", path);
    img im;
    img_load(&im, out);
    cr_assert_eq(im.nch, 1);
    /* per pixel: dz = 0.5 / 100 in x, 0.25 / 100 in (camera) y */
    double step = (0.005 + 0.0025) / 4;
    for (int y = 0; y < 150; y++)
        for (int x = 0; x < 200; x++) {
            double lo = plane_z(cam_x(x), cam_y(y + 1)); /* smallest corner: left, bottom */
            double got = at(&im, x, y, 0);
            cr_assert(got >= lo - 1e-4 * lo && got <= lo + step + 1e-4 * lo,
                      "pixel %d %d: z %.6f not in [%.6f, %.6f]", x, y, got, lo, lo + step);
        }
    free(im.px);
    free(path);
    free(out);
    free(dir);
}

Test(render, z_of_a_tilted_plane_in_perspective)
{
    /* Perspective: the ray through raster (rx, ry) is (X, Y, 1) * z with
     * X = xs / c, Y = ys / c (screen position over cot(fov/2)); on the
     * plane z = z0 + a x + b y it meets z = z0 / (1 - a X - b Y).  Depth is
     * not linear in raster space now, and the hider interpolates it
     * linearly over each micropolygon: the error is at most h^2 / 2 times
     * the largest second derivative of z along raster lines (h the
     * micropolygon's diameter).  With 1 - aX - bY >= 0.5 (0.64 in view,
     * see below) the second derivative in pixels is below
     * 2 z0 (|a| + |b|)^2 / (c * 50)^2 / 0.5^3 = 0.0042.  Micropolygons at
     * rate 1 should have sides <= 1 px; the dicer overshoots that by up to
     * 1.9x (t_dice perspective_micropolygons_within_rate), so h <= 3 px
     * and the error stays under 0.019, plus rounding. */
    char *dir = tu_tmpdir("zpersp");
    char *out = cat(dir, "z.exr");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Format 100 100 1\nProjection \"perspective\" \"fov\" [60]\nPixelSamples 1 1\n"
             "Hider \"hidden\" \"jitter\" [0]\nPixelFilter \"box\" 1 1\n"
             "Display \"%s\" \"file\" \"rgbaz\"\nWorldBegin\nSurface \"constant\"\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-6 -6 1.25  6 -6 7.25  6 6 8.75  -6 6 2.75]\n"
             "WorldEnd\n",
             out);
    /* those corners lie on z = 5 + 0.5 x + 0.125 y; inside the frustum
     * (|x|, |y| <= z tan 30) 1 - aX - bY >= 1 - 0.625 tan 30 = 0.64 and z
     * stays in 3.7 .. 7.8, so the quad (|x|, |y| <= 6) covers the view */
    char *path = put(dir, "z.rib", rib);
    RENDER("-q %s", path);
    img im;
    img_load(&im, out);
    double c = 1 / tan(30 * M_PI / 180), z0 = 5, a = 0.5, b = 0.125;
    double d2 = 2 * z0 * (a + b) * (a + b) / ((c * 50) * (c * 50)) / (0.5 * 0.5 * 0.5);
    double tol = 0.5 * 9 * d2 + 1e-4 * 8; /* h^2/2 * z'' (h = 3 px) + rounding at z <= 8 */
    double worst = 0;
    for (int y = 0; y < 100; y++)
        for (int x = 0; x < 100; x++) {
            double xs = (x + 0.5) / 50 - 1, ys = 1 - (y + 0.5) / 50; /* square frame: [-1, 1] */
            double want = z0 / (1 - a * xs / c - b * ys / c);
            worst = fmax(worst, fabs(at(&im, x, y, 4) - want));
        }
    cr_assert_leq(worst, tol, "depth error %g, bound %g", worst, tol);
    free(im.px);
    free(path);
    free(out);
    free(dir);
}

/* Planes that cover the whole frame must leave no sample uncovered, also
 * where shared micropolygon edges pass within rounding of a sample.  Both
 * scenes showed holes before hider.c gave shared edges exactly opposite
 * edge functions (fd54935):
 *  1. a perspective plane whose diagonal x + y = 100 runs through pixel
 *     centres, one unjittered sample per pixel: 4 of 10000 pixels, (66,33)
 *     (24,75) (23,76) (18,81), came out empty;
 *  2. a constant plane over a 640 x 480 orthographic frame, 2 x 2 jittered
 *     samples, gaussian 2 2: 84 pixels lost part of their alpha, down to
 *     0.866 (one of a pixel's 4 samples lost, e.g. at (182, 48)); the
 *     rounding grows with the raster coordinates, so small frames rarely
 *     show it.
 * (hider samples_near_a_diagonal_are_hit_once is the unit-level case.) */
Test(render, frame_filling_planes_have_no_holes)
{
    frames f;
    frames_begin(&f, "holes");
    frames_add(&f, "Format 100 100 1\nProjection \"perspective\" \"fov\" [60]\nPixelSamples 1 1\n"
                   "Hider \"hidden\" \"jitter\" [0]\nPixelFilter \"box\" 1 1\n"
                   "WorldBegin\nSurface \"constant\"\n"
                   "PointsPolygons [4] [0 1 2 3] \"P\" [-6 -6 1.25  6 -6 7.25  6 6 8.75  -6 6 2.75]\n"
                   "WorldEnd\n");
    frames_add(&f, "Format 640 480 1\nScreenWindow -1.333 1.333 -1 1\nPixelSamples 2 2\n"
                   "WorldBegin\nSurface \"constant\"\n"
                   "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\n"
                   "WorldEnd\n");
    frames_render(&f, NULL);
    for (int k = 1; k <= 2; k++) {
        img im;
        frames_load(&f, k, &im);
        int holes = 0;
        for (int y = 0; y < im.h; y++)
            for (int x = 0; x < im.w; x++)
                if (at(&im, x, y, 3) < 0.999f) {
                    if (holes++ < 8)
                        cr_log_error("scene %d pixel %d %d: alpha %g", k, x, y, at(&im, x, y, 3));
                }
        cr_expect_eq(holes, 0, "scene %d: %d pixels of a plane that covers the frame are not covered",
                     k, holes);
        free(im.px);
    }
    frames_end(&f);
}

/* BUG (reyes/hider.c, hit): smooth interpolation weights are e_k / (2
 * area) from edge functions evaluated at raster coordinates, and nothing
 * makes them sum to 1, so a constant (colour, opacity, depth) comes back
 * scaled by 1 + O(coordinate * 2^-24 / micropolygon size).  At 96 x 64
 * that is 5e-6 (constant_plane_is_constant_under_every_filter allows
 * it); at 640 x 480 alpha reaches 1.000095 and 0.99989, and in the
 * default scene's PNG (make render) 247 pixels inside opaque surfaces
 * quantize to alpha 254.  A fix: w2 = 1 - w0 - w1, or divide by the
 * sum. */
Test(render, smooth_constants_are_exact_on_large_frames)
{
    frames f;
    frames_begin(&f, "smooth");
    frames_add(&f, "Format 640 480 1\nScreenWindow -1.333 1.333 -1 1\nPixelSamples 2 2\n"
                   "WorldBegin\nSurface \"constant\"\nColor [0.25 0.55 0.8]\n"
                   "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\n"
                   "WorldEnd\n");
    frames_render(&f, NULL);
    img im;
    frames_load(&f, 1, &im);
    static const float want[4] = {0.25f, 0.55f, 0.8f, 1};
    double worst = 0;
    for (long i = 0; i < (long)im.w * im.h; i++) {
        for (int c = 0; c < 4; c++)
            worst = fmax(worst, fabs(im.px[4 * i + c] - want[c]) / want[c]);
    }
    cr_assert_leq(worst, 1e-5, "relative error %g", worst);
    free(im.px);
    frames_end(&f);
}

/* --- the subdivided cube against its limit surface (issue 2) ------------------------ */

/* The default scene's creased cube (6 quads, 12 creases of sharpness 1.6),
 * turned by a rotation applied here to its control points, 5 units in
 * front of a perspective camera (fov 40) that looks down +z. */
static const int cube_fv[24] = {0, 1, 3, 2, 2, 3, 5, 4, 4, 5, 7, 6, 6, 7, 1, 0, 1, 7, 5, 3, 6, 0, 2, 4};
static const int cube_creases[24] = {0, 1, 1, 3, 3, 2, 2, 0, 4, 5, 5, 7,
                                     7, 6, 6, 4, 0, 6, 1, 7, 2, 4, 3, 5};
static const float cube_cage[8][3] = {{-1, -1, 1}, {1, -1, 1}, {-1, 1, 1}, {1, 1, 1},
                                      {-1, 1, -1}, {1, 1, -1}, {-1, -1, -1}, {1, -1, -1}};
#define CUBE_W 200
#define CUBE_H 150
#define CUBE_FOV 40.0
#define CUBE_DIST 5.0f

/* Control points after the rotation, as the RIB will carry them (printed
 * with %.9g and read back, so the floats are the same on both sides). */
static void cube_points(float P[8][3], char *text, size_t n)
{
    double ax = 25 * M_PI / 180, ay = 35 * M_PI / 180;
    text[0] = 0;
    for (int k = 0; k < 8; k++) {
        double x = cube_cage[k][0], y = cube_cage[k][1], z = cube_cage[k][2];
        double x1 = cos(ay) * x + sin(ay) * z, z1 = -sin(ay) * x + cos(ay) * z; /* about y */
        double y2 = cos(ax) * y - sin(ax) * z1, z2 = sin(ax) * y + cos(ax) * z1; /* about x */
        char one[128];
        snprintf(one, sizeof one, "%.9g %.9g %.9g  ", x1, y2, z2);
        strncat(text, one, n - strlen(text) - 1);
        char *e = one;
        for (int c = 0; c < 3; c++)
            P[k][c] = strtof(e, &e);
    }
}

static void cube_rib(char *rib, size_t n, const char *display, const char *filter, const char *pts)
{
    char tags[1024] = "", ints[512] = "", creases[512] = "", sharp[512] = "";
    for (int k = 0; k < 12; k++) {
        strcat(tags, "\"crease\" ");
        strcat(ints, "2 1  ");
        char one[32];
        snprintf(one, sizeof one, "%d %d  ", cube_creases[2 * k], cube_creases[2 * k + 1]);
        strcat(creases, one);
        strcat(sharp, "1.6 ");
    }
    char fv[256] = "";
    for (int k = 0; k < 24; k++) {
        char one[16];
        snprintf(one, sizeof one, "%d ", cube_fv[k]);
        strcat(fv, one);
    }
    snprintf(rib, n,
             "Display \"%s\" \"file\" \"rgba\"\nFormat %d %d 1\nPixelSamples 4 4\n"
             "PixelFilter %s\nProjection \"perspective\" \"fov\" [%g]\nTranslate 0 0 %g\n"
             "WorldBegin\nSurface \"constant\"\n"
             "SubdivisionMesh \"catmull-clark\" [4 4 4 4 4 4] [%s] [%s] [%s] [%s] [%s] \"P\" [%s]\n"
             "WorldEnd\n",
             display, CUBE_W, CUBE_H, filter, CUBE_FOV, CUBE_DIST, fv, tags, ints, creases, sharp,
             pts);
}

/* Projection written from the RenderMan rules: screen x = x / z *
 * cot(fov / 2), the field of view on the shorter (vertical) side, the
 * screen window [-a, a] x [-1, 1] with a = W / H over the raster, y down. */
static void project(const float p[3], double *rx, double *ry)
{
    double cz = p[2] + CUBE_DIST, k = 1 / tan(CUBE_FOV * M_PI / 360) / cz;
    double a = (double)CUBE_W / CUBE_H;
    *rx = (p[0] * k + a) * CUBE_W / (2 * a);
    *ry = (1 - p[1] * k) * CUBE_H / 2.0;
}

#define SS 5 /* reference sub-samples per pixel side; odd, so the centre is one */

/* Coverage of the limit surface: evaluate every Ptex face on a dense
 * lattice, project, and rasterise the lattice's triangles at SS x SS
 * points per pixel.  cov[pixel] = covered sub-samples (0 .. SS^2). */
static void limit_coverage(const float P[8][3], unsigned char *cov, unsigned char *centre)
{
    int nverts[6] = {4, 4, 4, 4, 4, 4};
    float sharp[12];
    int cn[12];
    for (int k = 0; k < 12; k++) {
        sharp[k] = 1.6f;
        cn[k] = 2;
    }
    ry_osd_desc d;
    memset(&d, 0, sizeof d);
    d.scheme = RY_OSD_CATMARK;
    d.boundary = RY_OSD_BOUNDARY_NONE;
    d.npoints = 8;
    d.P = &P[0][0];
    d.nfaces = 6;
    d.nverts = nverts;
    d.verts = cube_fv;
    d.ncreases = 12;
    d.crease_nverts = cn;
    d.crease_verts = cube_creases;
    d.crease_sharp = sharp;
    ry_osd *osd;
    ry_err err;
    cr_assert_eq(ry_osd_new(&d, &osd, &err), 0, "%s", err.msg);
    cr_assert_eq(ry_osd_num_ptex(osd), 6);
    enum { N = 128 };
    int np = (N + 1) * (N + 1);
    float *u = malloc(np * sizeof *u), *v = malloc(np * sizeof *v), *L = malloc(3 * np * sizeof *L);
    double *X = malloc(np * sizeof *X), *Y = malloc(np * sizeof *Y);
    unsigned char *mask = calloc((size_t)CUBE_W * SS * CUBE_H * SS, 1);
    for (int j = 0; j <= N; j++)
        for (int i = 0; i <= N; i++) {
            u[j * (N + 1) + i] = (float)i / N;
            v[j * (N + 1) + i] = (float)j / N;
        }
    int MW = CUBE_W * SS, MH = CUBE_H * SS;
    for (int f = 0; f < 6; f++) {
        cr_assert_eq(ry_osd_eval(osd, f, np, u, v, L, NULL, NULL, NULL), 0);
        for (int k = 0; k < np; k++)
            project(&L[3 * k], &X[k], &Y[k]);
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                int q[4] = {j * (N + 1) + i, j * (N + 1) + i + 1, (j + 1) * (N + 1) + i + 1,
                            (j + 1) * (N + 1) + i};
                for (int t = 0; t < 2; t++) {
                    int a = q[0], b = q[1 + t], c = q[2 + t];
                    double x0 = fmin(X[a], fmin(X[b], X[c])), x1 = fmax(X[a], fmax(X[b], X[c]));
                    double y0 = fmin(Y[a], fmin(Y[b], Y[c])), y1 = fmax(Y[a], fmax(Y[b], Y[c]));
                    int sx0 = (int)floor(x0 * SS - 0.5), sx1 = (int)ceil(x1 * SS - 0.5);
                    int sy0 = (int)floor(y0 * SS - 0.5), sy1 = (int)ceil(y1 * SS - 0.5);
                    double area = (X[b] - X[a]) * (Y[c] - Y[a]) - (Y[b] - Y[a]) * (X[c] - X[a]);
                    if (area == 0)
                        continue;
                    for (int sy = sy0 < 0 ? 0 : sy0; sy <= sy1 && sy < MH; sy++)
                        for (int sx = sx0 < 0 ? 0 : sx0; sx <= sx1 && sx < MW; sx++) {
                            double px = (sx + 0.5) / SS, py = (sy + 0.5) / SS;
                            double e0 = (X[b] - X[a]) * (py - Y[a]) - (Y[b] - Y[a]) * (px - X[a]);
                            double e1 = (X[c] - X[b]) * (py - Y[b]) - (Y[c] - Y[b]) * (px - X[b]);
                            double e2 = (X[a] - X[c]) * (py - Y[c]) - (Y[a] - Y[c]) * (px - X[c]);
                            if (area > 0 ? (e0 >= 0 && e1 >= 0 && e2 >= 0)
                                         : (e0 <= 0 && e1 <= 0 && e2 <= 0))
                                mask[(size_t)sy * MW + sx] = 1;
                        }
                }
            }
    }
    for (int y = 0; y < CUBE_H; y++)
        for (int x = 0; x < CUBE_W; x++) {
            int n = 0;
            for (int j = 0; j < SS; j++)
                for (int i = 0; i < SS; i++)
                    n += mask[(size_t)(y * SS + j) * MW + x * SS + i];
            cov[y * CUBE_W + x] = (unsigned char)n;
            centre[y * CUBE_W + x] = mask[(size_t)(y * SS + SS / 2) * MW + x * SS + SS / 2];
        }
    free(mask);
    free(u);
    free(v);
    free(L);
    free(X);
    free(Y);
    ry_osd_free(osd);
}

Test(render, subdivided_cube_coverage_matches_the_limit_surface)
{
    /* Issue 2's integration test and issue 6's silhouette test in one. */
    float P[8][3];
    char pts[1024];
    cube_points(P, pts, sizeof pts);
    char *dir = tu_tmpdir("cube");
    char *box = cat(dir, "box.exr"), *gau = cat(dir, "gauss.exr");
    char rib[8192], both[16384];
    cube_rib(rib, sizeof rib, box, "\"box\" 1 1", pts);
    snprintf(both, sizeof both, "FrameBegin 1\n%sFrameEnd\n", rib);
    cube_rib(rib, sizeof rib, gau, "\"gaussian\" 2 2", pts);
    snprintf(both + strlen(both), sizeof both - strlen(both), "FrameBegin 2\n%sFrameEnd\n", rib);
    char *path = put(dir, "cube.rib", both);
    RENDER("-q %s", path);
    unsigned char *cov = malloc(CUBE_W * CUBE_H), *centre = malloc(CUBE_W * CUBE_H);
    limit_coverage(P, cov, centre);
    double area = 0;
    long inside = 0;
    for (int i = 0; i < CUBE_W * CUBE_H; i++) {
        area += cov[i] / (double)(SS * SS);
        inside += centre[i];
    }
    /* the cube fills a good part of the frame and stays inside it */
    cr_assert_gt(area, 4000);
    for (int x = 0; x < CUBE_W; x++)
        cr_assert(cov[x] == 0 && cov[(CUBE_H - 1) * CUBE_W + x] == 0);
    img ib, ig;
    img_load(&ib, box);
    img_load(&ig, gau);
    cr_assert(ib.w == CUBE_W && ib.h == CUBE_H && ib.nch == 4);
    /* Alpha sums against the limit surface's projected area.  Sources of
     * difference: sampling (about 300 px of silhouette, sd ~1 px, see
     * unit_square_covers_its_area), the reference's own 5 x 5 point
     * sampling (the same order, deterministic), the chords of
     * micropolygons of ~1 px against a silhouette whose radius of
     * curvature is >= ~10 px (sagitta h^2 / 8R <= 0.0125 px a pixel of
     * length, ~4 px in all) and the dense lattice's chords (128 per face:
     * smaller).  0.5 % of ~6000 px is ~30 px, several times all that. */
    double sb = alpha_sum(&ib, 3), sg = alpha_sum(&ig, 3);
    cr_assert(fabs(sb - area) <= 0.005 * area, "box: alpha sum %.1f, limit surface %.1f", sb, area);
    cr_assert(fabs(sg - area) <= 0.005 * area, "gaussian: alpha sum %.1f, limit surface %.1f", sg,
              area);
    /* Masks: alpha > 0.5 (box filter) against "the pixel centre is on the
     * limit surface".  A box-filtered pixel's alpha is within 7/16 of its
     * true coverage (a straight edge crosses at most 7 of the 4 x 4
     * strata), so a disagreement is only possible where the reference
     * coverage is strictly between 0 and 1: on the silhouette. */
    long mismatch = 0, boundary = 0, uni = 0, isect = 0;
    for (int y = 0; y < CUBE_H; y++)
        for (int x = 0; x < CUBE_W; x++) {
            int i = y * CUBE_W + x;
            int r = at(&ib, x, y, 3) > 0.5f, c = centre[i];
            boundary += cov[i] > 0 && cov[i] < SS * SS;
            uni += r || c;
            isect += r && c;
            if (r != c) {
                mismatch++;
                cr_assert(cov[i] > 0 && cov[i] < SS * SS,
                          "pixel %d %d: rendered %s but the limit surface covers %d/25 of it", x, y,
                          r ? "covered" : "empty", cov[i]);
            }
        }
    double iou = (double)isect / uni;
    cr_assert_gt(boundary, 100);
    /* Near 0.5 either answer is right; the pixels that close to an edge
     * are a small share of the silhouette: at most a quarter of it. */
    cr_assert_leq(mismatch, boundary / 4, "%ld of %ld silhouette pixels disagree", mismatch, boundary);
    cr_assert_geq(iou, 0.99, "IoU %.4f (%ld mismatches)", iou, mismatch);
    free(ib.px);
    free(ig.px);
    free(cov);
    free(centre);
    free(path);
    free(box);
    free(gau);
    free(dir);
}

Test(render, default_scene_writes_a_png_with_alpha)
{
    /* issue 2: the default scene writes the PNG its -o names, 640 x 480
     * (its Format) with an alpha channel; fewer samples and a coarser
     * shading rate keep it quick without changing what is checked */
    char *dir = tu_tmpdir("default");
    char *out = cat(dir, "default.png");
    RENDER("-q --samples 2 --shading-rate 4 -o %s scenes/default/default.rib", out);
    /* PNG signature, then IHDR: width, height (big-endian), bit depth,
     * colour type 6 = RGBA */
    size_t len;
    unsigned char *b = (unsigned char *)tu_read_file(out, &len);
    cr_assert_not_null(b);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    cr_assert(len > 33 && memcmp(b, sig, 8) == 0, "not a PNG");
    cr_assert(memcmp(b + 12, "IHDR", 4) == 0);
    uint32_t w = (uint32_t)b[16] << 24 | b[17] << 16 | b[18] << 8 | b[19];
    uint32_t h = (uint32_t)b[20] << 24 | b[21] << 16 | b[22] << 8 | b[23];
    cr_assert_eq(w, 640);
    cr_assert_eq(h, 480);
    cr_assert_eq(b[24], 8, "bit depth %d", b[24]);
    cr_assert_eq(b[25], 6, "colour type %d, not RGBA", b[25]);
    free(b);
    img im;
    img_load(&im, out);
    cr_assert_eq(im.nch, 4);
    /* the sky is empty (alpha 0), the ground and cube opaque (alpha 1) */
    long zero = 0, one = 0;
    for (long i = 0; i < 640L * 480; i++) {
        zero += im.px[4 * i + 3] == 0;
        one += im.px[4 * i + 3] >= 254.0f / 255;
    }
    cr_assert_gt(zero, 640L * 480 / 10, "%ld empty pixels", zero);
    cr_assert_gt(one, 640L * 480 / 4, "%ld opaque pixels", one);
    /* the top row is sky, the bottom row ground (alpha within a dither
     * step of 1: the filtered alpha may be an ulp under 1) */
    cr_assert_eq(at(&im, 320, 0, 3), 0);
    cr_assert_geq(at(&im, 320, 479, 3), 254.0f / 255);
    free(im.px);
    /* no temporary file is left beside it */
    cr_assert_eq(count_names(dir, ".tmp-"), 0);
    free(out);
    free(dir);
}

/* Imager "background" [b]: a pixel shows the background through what its
 * alpha leaves uncovered, C + (1 - A) b, before Exposure (the RenderMan
 * order), and alpha stays as rendered.  A constant surface of colour 0.3
 * covers the right half, so premultiplied C = 0.3 A; with Exposure 2 1
 * every pixel must be 2 (0.3 A + (1 - A) b), and the two halves give both
 * ends of it. */
Test(render, imager_background_shows_where_alpha_leaves_it)
{
    char *dir = tu_tmpdir("imager");
    static const char rib[] =
        "Format 64 48 1\nPixelSamples 4 4\nPixelFilter \"box\" 1 1\nExposure 2 1\n"
        "Imager \"background\" \"background\" [0.2 0.4 0.6]\n"
        "WorldBegin\nSurface \"constant\"\nColor [0.3 0.3 0.3]\n"
        "PointsPolygons [4] [0 1 2 3] \"P\" [0.1 -3 2  3 -3 2  3 3 2  0.1 3 2]\nWorldEnd\n";
    char *path = put(dir, "bg.rib", rib), *out = cat(dir, "bg.exr");
    RENDER("-q -o %s %s", out, path);
    img im;
    img_load(&im, out);
    cr_assert_eq(im.nch, 4);
    static const float bg[3] = {0.2f, 0.4f, 0.6f};
    int open = 0, covered = 0;
    for (int y = 0; y < im.h; y++)
        for (int x = 0; x < im.w; x++) {
            float A = at(&im, x, y, 3);
            open += A == 0;
            covered += A == 1;
            for (int c = 0; c < 3; c++) {
                float want = 2 * (0.3f * A + (1 - A) * bg[c]);
                cr_assert_float_eq(at(&im, x, y, c), want, 1e-5, "pixel %d %d channel %d: %g, want %g",
                                   x, y, c, at(&im, x, y, c), want);
            }
        }
    cr_assert_gt(open, 1000, "the left half is missing");
    cr_assert_gt(covered, 1000, "the right half is missing");
    free(im.px);
    free(path);
    free(out);
    free(dir);
}

Test(render, quantize_dither_and_exposure)
{
    /* A constant plane of colour (0.25, 0.55, 0.8) in four frames (255 c
     * = 63.75, 140.25, 204: no value at a rounding tie):
     *  1. PNG, Quantize "rgba" 255 0 255 0 (no dither): round(255 c) =
     *     64, 140, 204 everywhere, alpha 255;
     *  2. PNG, the default dither 0.5: 255 c + r, r uniform in [-0.5, 0.5),
     *     rounds to 63 or 64 (for 63.75) with mean 63.75: over 9600 pixels
     *     the mean is within 0.02 (sd of one value 0.43, of the mean
     *     0.0044);
     *  3. EXR, Exposure 2 1: colour doubled, alpha untouched;
     *  4. EXR, Exposure 1 2: colour^(1/2), alpha untouched. */
    frames f;
    frames_begin(&f, "quant");
    static const char *opts[4] = {"Quantize \"rgba\" 255 0 255 0\n", "", "Exposure 2 1\n",
                                  "Exposure 1 2\n"};
    for (int k = 0; k < 4; k++) {
        char body[1024];
        snprintf(body, sizeof body,
                 "%s%sFormat 120 80 1\nScreenWindow -1.5 1.5 -1 1\nPixelSamples 2 2\n"
                 "WorldBegin\nSurface \"constant\"\nShadingInterpolation \"constant\"\n"
                 "Color [0.25 0.55 0.8]\n"
                 "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\nWorldEnd\n",
                 k < 2 ? "Display \"+" : "", opts[k]);
        if (k < 2) {
            /* a PNG beside the frame's EXR: "+DIR/qK.png" */
            char line[1200];
            snprintf(line, sizeof line, "Display \"+%s/q%d.png\" \"file\" \"rgba\"\n%s", f.dir, k + 1,
                     body + strlen("Display \"+"));
            frames_add(&f, "%s", line);
        } else {
            frames_add(&f, "%s", body);
        }
    }
    frames_render(&f, NULL);
    static const float c[3] = {0.25f, 0.55f, 0.8f};
    for (int k = 0; k < 2; k++) {
        char name[32];
        snprintf(name, sizeof name, "q%d.png", k + 1);
        char *p = cat(f.dir, name);
        img im;
        img_load(&im, p);
        cr_assert_eq(im.nch, 4);
        double mean[4] = {0, 0, 0, 0};
        long n = (long)im.w * im.h;
        for (long i = 0; i < n; i++)
            for (int ch = 0; ch < 4; ch++) {
                float v = im.px[4 * i + ch] * 255;
                mean[ch] += v / n;
                if (k == 0) {
                    float want = ch < 3 ? roundf(255 * c[ch]) : 255;
                    cr_assert_eq(roundf(v), want, "no dither: channel %d is %g, expected %g", ch, v, want);
                } else if (ch < 3) {
                    cr_assert(roundf(v) == floorf(255 * c[ch]) || roundf(v) == ceilf(255 * c[ch]),
                              "dither: channel %d is %g", ch, v);
                }
            }
        if (k == 1)
            for (int ch = 0; ch < 3; ch++)
                cr_assert_float_eq(mean[ch], 255 * c[ch], 0.02, "dither: mean of channel %d is %g, expected %g",
                                   ch, mean[ch], 255 * c[ch]);
        free(im.px);
        free(p);
    }
    for (int k = 2; k < 4; k++) {
        img im;
        frames_load(&f, k + 1, &im);
        for (long i = 0; i < (long)im.w * im.h; i++) {
            for (int ch = 0; ch < 3; ch++) {
                float want = k == 2 ? 2 * c[ch] : sqrtf(c[ch]);
                cr_assert_float_eq(im.px[4 * i + ch], want, 1e-5, "frame %d channel %d: %g, expected %g",
                                   k + 1, ch, im.px[4 * i + ch], want);
            }
            cr_assert_float_eq(im.px[4 * i + 3], 1, 1e-6, "exposure changed alpha");
        }
        free(im.px);
    }
    frames_end(&f);
}

/* --- determinism ----------------------------------------------------------------- */

/* Every path that could depend on order: a creased subdivision cube
 * (plastic, two lights), a matte ground, a displaced sphere seen through
 * a half-transparent one (fragment lists), AOVs filtered (N) and nearest
 * (faceid), z. */
static void determinism_rib(const char *dir, char **path)
{
    char rib[8192];
    snprintf(rib, sizeof rib,
             "Display \"%s/a.exr\" \"file\" \"rgbaz\"\n"
             "Display \"+%s/n.exr\" \"file\" \"N\"\n"
             "Display \"+%s/id.exr\" \"file\" \"faceid\"\n"
             "Format 120 90 1\nPixelSamples 3 3\nPixelFilter \"gaussian\" 2 2\n"
             "Projection \"perspective\" \"fov\" [35]\n"
             "Translate 0 -0.9 8\nRotate -15 1 0 0\nRotate 30 0 1 0\n"
             "WorldBegin\n"
             "LightSource \"distantlight\" 1 \"intensity\" [0.9] \"from\" [-3 5 -4] \"to\" [0 0 0]\n"
             "LightSource \"ambientlight\" 2 \"intensity\" [0.1]\n"
             "AttributeBegin\nColor [0.9 0.45 0.15]\nSurface \"plastic\"\nTranslate 0 1 0\n"
             "SubdivisionMesh \"catmull-clark\" [4 4 4 4 4 4]\n"
             "  [0 1 3 2  2 3 5 4  4 5 7 6  6 7 1 0  1 7 5 3  6 0 2 4]\n"
             "  [\"crease\" \"crease\" \"crease\" \"crease\"] [2 1 2 1 2 1 2 1] [0 1 1 3 3 2 2 0]\n"
             "  [1.6 1.6 1.6 1.6]\n"
             "  \"P\" [-1 -1 1  1 -1 1  -1 1 1  1 1 1  -1 1 -1  1 1 -1  -1 -1 -1  1 -1 -1]\n"
             "AttributeEnd\n"
             "AttributeBegin\nColor [0.3 0.6 0.9]\nSurface \"plastic\"\n"
             "Attribute \"displacementbound\" \"sphere\" [0.1]\n"
             "Displacement \"sinedisp\" \"amplitude\" [0.05] \"frequency\" [6]\n"
             "Translate 2.0 0.8 0.8\nSphere 0.8 -0.8 0.8 360\nAttributeEnd\n"
             "AttributeBegin\nOpacity [0.4 0.4 0.4]\nColor [0.2 0.9 0.3]\nSurface \"matte\"\n"
             "Translate 0.3 1.2 -1.6\nSphere 0.7 -0.7 0.7 360\nAttributeEnd\n"
             "AttributeBegin\nColor [0.75 0.75 0.72]\nSurface \"matte\"\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-4 0 -4  -4 0 4  4 0 4  4 0 -4]\nAttributeEnd\n"
             "WorldEnd\n",
             dir, dir, dir);
    *path = put(dir, "scene.rib", rib);
}

typedef struct three {
    img a, n, id;
} three;

static void load_three(const char *dir, three *t)
{
    char *a = cat(dir, "a.exr"), *n = cat(dir, "n.exr"), *id = cat(dir, "id.exr");
    img_load(&t->a, a);
    img_load(&t->n, n);
    img_load(&t->id, id);
    free(a);
    free(n);
    free(id);
}

static void free_three(three *t)
{
    free(t->a.px);
    free(t->n.px);
    free(t->id.px);
}

/* PNG holds colour not multiplied by alpha (the PNG specification, 12.8).
 * A half-transparent plane of colour c with Quantize "rgba" 128 0 255 0:
 * the file must hold round(128 c) = 32, 70, 102 for colour, whatever alpha
 * is, and round(128 * 0.5) = 64 for alpha.  OpenImageIO multiplies the
 * colour back by alpha when it reads the file, so the values read are
 * 32 * 64 / 255^2 and so on.  Before, OpenImageIO divided the quantized
 * integers by alpha / 255 on writing, which doubled them here. */
Test(render, png_stores_colour_divided_by_alpha)
{
    char *dir = tu_tmpdir("unassoc");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Display \"%s/u.png\" \"file\" \"rgba\"\nQuantize \"rgba\" 128 0 255 0\n"
             "Format 40 30 1\nScreenWindow -1.5 1.5 -1 1\nPixelSamples 2 2\nWorldBegin\n"
             "Surface \"constant\"\nShadingInterpolation \"constant\"\nColor [0.25 0.55 0.8]\n"
             "Opacity [0.5 0.5 0.5]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\nWorldEnd\n",
             dir);
    img im;
    render_and_load(dir, "u.rib", rib, "u.png", &im);
    cr_assert_eq(im.nch, 4);
    static const float stored[3] = {32, 70, 102};
    for (long i = 0; i < (long)im.w * im.h; i++) {
        cr_assert_float_eq(im.px[4 * i + 3], 64 / 255.0f, 1e-6, "alpha %g", im.px[4 * i + 3]);
        for (int ch = 0; ch < 3; ch++) {
            float want = stored[ch] * 64 / (255.0f * 255.0f);
            /* a step of 8 bits: the reader forms its product in 8 bits and
             * truncates it (70 * 64 / 255 = 17.6 reads as 17) */
            cr_assert_float_eq(im.px[4 * i + ch], want, 1.0f / 255, "pixel %ld channel %d: %g, expected %g",
                               i, ch, im.px[4 * i + ch], want);
        }
    }
    free(im.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

Test(render, identical_for_any_threads_buckets_and_runs)
{
    static const char *runs[] = {
        "--threads 1 --bucket 16x16", /* the reference */
        "--threads 2 --bucket 16x16", "--threads 2 --bucket 7x13", "--threads 1 --bucket 32x32",
        "--threads 2 --bucket 32x32", "--threads 2 --bucket 16x16", /* the same again */
    };
    enum { NRUNS = sizeof runs / sizeof *runs };
    char *dirs[NRUNS];
    char cmd[8192] = "";
    for (int r = 0; r < NRUNS; r++) {
        dirs[r] = tu_tmpdir("det");
        char *path;
        determinism_rib(dirs[r], &path);
        char one[1200];
        snprintf(one, sizeof one, "%s%s render -q %s %s", r ? " && " : "", tu_bin("reyes"), runs[r],
                 path);
        strcat(cmd, one);
        free(path);
    }
    char *err = NULL;
    int rc = tu_run(NULL, &err, "%s", cmd);
    cr_assert_eq(rc, 0, "%s", err);
    free(err);
    three ref;
    load_three(dirs[0], &ref);
    cr_assert_eq(ref.a.nch, 5);
    cr_assert_eq(ref.n.nch, 3);
    cr_assert_eq(ref.id.nch, 1);
    /* the scene is not empty and the transparent sphere is there */
    long partial = 0;
    for (long i = 0; i < 120L * 90; i++)
        partial += ref.a.px[5 * i + 3] > 0.2f && ref.a.px[5 * i + 3] < 0.8f;
    cr_assert_gt(partial, 100, "the half-transparent sphere is missing");
    for (int r = 1; r < NRUNS; r++) {
        three t;
        load_three(dirs[r], &t);
        cr_assert(same_pixels(&ref.a, &t.a), "%s: rgbaz differs from %s in %ld pixels", runs[r],
                  runs[0], differing_pixels(&ref.a, &t.a));
        cr_assert(same_pixels(&ref.n, &t.n), "%s: N differs in %ld pixels", runs[r],
                  differing_pixels(&ref.n, &t.n));
        cr_assert(same_pixels(&ref.id, &t.id), "%s: faceid differs in %ld pixels", runs[r],
                  differing_pixels(&ref.id, &t.id));
        free_three(&t);
    }
    free_three(&ref);
    for (int r = 0; r < NRUNS; r++)
        free(dirs[r]);
}

/* Two planes that cross in an X seen from above, each spanning depths 3
 * to 9, and a displaced sphere poking through them: grids of one plane lie
 * partly in front of and partly behind the other's, the case a culling
 * test that is not exact gets wrong. */
static void crossing_rib(const char *dir, char **path)
{
    char rib[4096];
    snprintf(rib, sizeof rib,
             "Display \"%s/a.exr\" \"file\" \"rgbaz\"\n"
             "Display \"+%s/n.exr\" \"file\" \"N\"\n"
             "Display \"+%s/id.exr\" \"file\" \"faceid\"\n"
             "Format 120 90 1\nPixelSamples 3 3\nPixelFilter \"gaussian\" 2 2\n"
             "Projection \"perspective\" \"fov\" [40]\n"
             "WorldBegin\n"
             "LightSource \"distantlight\" 1 \"intensity\" [0.9] \"from\" [-3 5 -4] \"to\" [0 0 0]\n"
             "Surface \"matte\"\nColor [0.9 0.3 0.2]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-2 -1.5 3  2 -1.5 9  2 1.5 9  -2 1.5 3]\n"
             "Color [0.2 0.8 0.3]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-2 -1.5 9  2 -1.5 3  2 1.5 3  -2 1.5 9]\n"
             "AttributeBegin\nColor [0.3 0.5 0.9]\n"
             "Attribute \"displacementbound\" \"sphere\" [0.1]\n"
             "Displacement \"sinedisp\" \"amplitude\" [0.08] \"frequency\" [5]\n"
             "Translate 0.4 0.2 6\nSphere 1 -1 1 360\nAttributeEnd\n"
             "WorldEnd\n",
             dir, dir, dir);
    *path = put(dir, "crossing.rib", rib);
}

/* Occlusion culling (a grid wholly behind what a bucket already holds is
 * not diced, shaded or hidden there) must not change a single pixel.
 * Each scene is rendered with and without it: the determinism scene
 * (displacement, a half-transparent sphere, AOVs) and the crossing one. */
Test(render, occlusion_culling_changes_no_pixel)
{
    void (*scene[2])(const char *, char **) = {determinism_rib, crossing_rib};
    for (int sc = 0; sc < 2; sc++) {
        char *dir[2];
        three t[2];
        double occluded[2];
        for (int r = 0; r < 2; r++) {
            dir[r] = tu_tmpdir("occl");
            char *path, *js = cat(dir[r], "stats.json");
            scene[sc](dir[r], &path);
            RENDER("-q --threads 2 --bucket 8x8 %s --stats-json %s %s", r ? "--no-occlusion" : "",
                   js, path);
            json_value *v = load_stats(js);
            occluded[r] = json_num(json_get(v, "occluded"), -1);
            json_free(v);
            load_three(dir[r], &t[r]);
            free(path);
            free(js);
        }
        /* each scene hides some of itself, so culling had work to do */
        cr_assert_gt(occluded[0], 0, "scene %d: no grid visit was culled", sc);
        cr_assert_eq(occluded[1], 0, "--no-occlusion still culled %g grid visits", occluded[1]);
        cr_assert(same_pixels(&t[0].a, &t[1].a), "scene %d: rgbaz differs in %ld pixels", sc,
                  differing_pixels(&t[0].a, &t[1].a));
        cr_assert(same_pixels(&t[0].n, &t[1].n), "scene %d: N differs in %ld pixels", sc,
                  differing_pixels(&t[0].n, &t[1].n));
        cr_assert(same_pixels(&t[0].id, &t[1].id), "scene %d: faceid differs in %ld pixels", sc,
                  differing_pixels(&t[0].id, &t[1].id));
        for (int r = 0; r < 2; r++) {
            free_three(&t[r]);
            free(dir[r]);
        }
    }
}

/* A frame-filling opaque plane in front of another: every grid of the
 * back plane is culled in every bucket, so only the front plane's grids
 * are made: as many as for the front plane alone.  A half-transparent
 * front plane, or the midpoint depth filter (which records hits behind
 * the nearest), culls nothing. */
static json_value *two_planes_stats(const char *dir, const char *front_opacity, const char *opts,
                                    int back, int threads)
{
    char rib[2048];
    snprintf(rib, sizeof rib,
             FRAME_100 "PixelSamples 2 2\n%s\nWorldBegin\nSurface \"constant\"\n"
             "AttributeBegin\nOpacity %s\nColor [1 0 0]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-1.5 -1.2 2  1.5 -1.2 2  1.5 1.2 2  -1.5 1.2 2]\n"
             "AttributeEnd\n"
             "%s"
             "WorldEnd\n",
             opts, front_opacity,
             back ? "Color [0 0 1]\n"
                    "PointsPolygons [4] [0 1 2 3] \"P\" [-4 -3 5  4 -3 5  4 3 5  -4 3 5]\n"
                  : "");
    char cli[64];
    snprintf(cli, sizeof cli, "--threads %d --bucket 8x8", threads);
    return render_stats(dir, "planes", rib, cli);
}

Test(render, a_plane_hidden_behind_an_opaque_one_is_never_diced)
{
    char *dir = tu_tmpdir("occl2");
    json_value *front = two_planes_stats(dir, "[1 1 1]", "", 1, 2);
    json_value *front1 = two_planes_stats(dir, "[1 1 1]", "", 1, 1);
    json_value *alone = two_planes_stats(dir, "[1 1 1]", "", 0, 2);
    json_value *half = two_planes_stats(dir, "[0.5 0.5 0.5]", "", 1, 2);
    json_value *mid = two_planes_stats(dir, "[1 1 1]", "Hider \"hidden\" \"depthfilter\" \"midpoint\"", 1, 2);
    /* what culling skips is decided by each bucket alone: the same on
     * one thread as on two */
    static const char *same[] = {"occluded", "grids", "sample_hits", "shaded_points"};
    for (int k = 0; k < 4; k++)
        cr_assert_eq(json_num(json_get(front, same[k]), -1), json_num(json_get(front1, same[k]), -2),
                     "%s: %g on two threads, %g on one", same[k], json_num(json_get(front, same[k]), -1),
                     json_num(json_get(front1, same[k]), -2));
    json_free(front1);
    double g_front = json_num(json_get(front, "grids"), -1);
    double g_alone = json_num(json_get(alone, "grids"), -1);
    double g_half = json_num(json_get(half, "grids"), -1);
    double g_mid = json_num(json_get(mid, "grids"), -1);
    cr_assert_gt(json_num(json_get(front, "occluded"), -1), 0);
    cr_assert_eq(json_num(json_get(half, "occluded"), -1), 0);
    cr_assert_eq(json_num(json_get(mid, "occluded"), -1), 0);
    /* behind the opaque plane the back one is never diced; when it can
     * show through (or midpoint wants its depth) all of it is */
    cr_assert_eq(g_front, g_alone, "%g grids with the back plane, %g without", g_front, g_alone);
    cr_assert_gt(g_half, g_alone, "%g grids half-transparent, front alone %g", g_half, g_alone);
    cr_assert_eq(g_half, g_mid, "%g grids half-transparent, %g with midpoint", g_half, g_mid);
    json_free(alone);
    json_free(front);
    json_free(half);
    json_free(mid);
    free(dir);
}

Test(render, crop_equals_the_same_window_of_the_full_render)
{
    /* --crop 0.2 0.65 0.25 0.8 on 120 x 90: pixels ceil(120 * 0.2) = 24 to
     * ceil(120 * 0.65) - 1 = 77 and ceil(90 * 0.25) = 23 (22.5 up) to
     * ceil(90 * 0.8) - 1 = 71.  The same through RIB CropWindow. */
    char *full = tu_tmpdir("cropfull"), *crop = tu_tmpdir("crop"), *rcrop = tu_tmpdir("ribcrop");
    char *pfull, *pcrop, *prcrop;
    determinism_rib(full, &pfull);
    determinism_rib(crop, &pcrop);
    /* the RIB variant: CropWindow before WorldBegin */
    {
        determinism_rib(rcrop, &prcrop);
        size_t len;
        char *text = tu_read_file(prcrop, &len);
        cr_assert_not_null(text);
        char *wb = strstr(text, "WorldBegin");
        cr_assert_not_null(wb, "%s has no WorldBegin", prcrop);
        char *edited = malloc(len + 64);
        sprintf(edited, "%.*sCropWindow 0.2 0.65 0.25 0.8\n%s", (int)(wb - text), text, wb);
        free(prcrop);
        prcrop = put(rcrop, "scene.rib", edited);
        free(text);
        free(edited);
    }
    char *err = NULL;
    int rc = tu_run(NULL, &err, "%s render -q %s && %s render -q --crop 0.2 0.65 0.25 0.8 %s && %s render -q %s",
                    tu_bin("reyes"), pfull, tu_bin("reyes"), pcrop, tu_bin("reyes"), prcrop);
    cr_assert_eq(rc, 0, "%s", err);
    free(err);
    three F;
    load_three(full, &F);
    const char *cdirs[2] = {crop, rcrop};
    for (int v = 0; v < 2; v++) {
        three C;
        load_three(cdirs[v], &C);
        const img *fi[3] = {&F.a, &F.n, &F.id}, *ci[3] = {&C.a, &C.n, &C.id};
        static const char *names[3] = {"a.exr", "n.exr", "id.exr"};
        for (int k = 0; k < 3; k++) {
            cr_assert_eq(ci[k]->w, 78 - 24, "%s width %d", names[k], ci[k]->w);
            cr_assert_eq(ci[k]->h, 72 - 23, "%s height %d", names[k], ci[k]->h);
            cr_assert_eq(ci[k]->nch, fi[k]->nch);
            long bad = 0;
            for (int y = 0; y < ci[k]->h; y++)
                for (int x = 0; x < ci[k]->w; x++)
                    bad += memcmp(&ci[k]->px[((size_t)y * ci[k]->w + x) * ci[k]->nch],
                                  &fi[k]->px[((size_t)(y + 23) * fi[k]->w + x + 24) * fi[k]->nch],
                                  fi[k]->nch * sizeof(float)) != 0;
            cr_assert_eq(bad, 0, "%s (%s): %ld pixels differ from the full render", names[k],
                         v ? "CropWindow" : "--crop", bad);
            /* the file says where the window sits in the full image */
            char *p = cat(cdirs[v], names[k]);
            int data[4], disp[4];
            exr_windows(p, data, disp);
            cr_assert(data[0] == 24 && data[1] == 23 && data[2] == 77 && data[3] == 71,
                      "%s dataWindow %d %d %d %d", names[k], data[0], data[1], data[2], data[3]);
            cr_assert(disp[0] == 0 && disp[1] == 0 && disp[2] == 119 && disp[3] == 89,
                      "%s displayWindow %d %d %d %d", names[k], disp[0], disp[1], disp[2], disp[3]);
            free(p);
        }
        free_three(&C);
    }
    /* and the full render's own file is the whole image */
    char *p = cat(full, "a.exr");
    int data[4], disp[4];
    exr_windows(p, data, disp);
    cr_assert(data[0] == 0 && data[1] == 0 && data[2] == 119 && data[3] == 89);
    cr_assert(memcmp(data, disp, sizeof data) == 0);
    free(p);
    free_three(&F);
    free(pfull);
    free(pcrop);
    free(prcrop);
    free(full);
    free(crop);
    free(rcrop);
}

Test(render, crop_window_pixels_follow_the_decimal_rule)
{
    /* RenderMan: pixels ceil(res * min) .. ceil(res * max) - 1, with the
     * window given in decimal: 90 * 0.3 = 27 exactly, although 0.3f is a
     * little more than 0.3 (and 90 * 0.3f rounds to 27.000002) */
    struct { int xres, yres; float c[4]; int want[4]; } cases[] = {
        {90, 100, {0.3f, 0.6f, 0.3f, 0.6f}, {27, 54, 30, 60}},
        {120, 90, {0.2f, 0.65f, 0.25f, 0.8f}, {24, 78, 23, 72}},
        {640, 480, {0.1f, 0.7f, 0.9f, 1}, {64, 448, 432, 480}},
        {7, 3, {0, 0.5f, 0.34f, 0.67f}, {0, 4, 2, 3}},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        ry_options o;
        ry_options_default(&o);
        o.xres = cases[k].xres;
        o.yres = cases[k].yres;
        memcpy(o.crop, cases[k].c, sizeof o.crop);
        ry_camera cam;
        ry_err err;
        cr_assert_eq(ry_camera_setup(&cam, &o, &err), 0, "%s", err.msg);
        int got[4] = {cam.x0, cam.x1, cam.y0, cam.y1};
        cr_assert(memcmp(got, cases[k].want, sizeof got) == 0,
                  "case %zu: window %d %d %d %d, expected %d %d %d %d", k, got[0], got[1], got[2],
                  got[3], cases[k].want[0], cases[k].want[1], cases[k].want[2], cases[k].want[3]);
        ry_options_free(&o);
    }
    /* tiles 0, 0.1, ..., 1 cover every row once, for many sizes */
    for (int res = 1; res <= 1200; res++) {
        int prev = 0, total = 0;
        for (int t = 0; t < 10; t++) {
            ry_options o;
            ry_options_default(&o);
            o.xres = 16;
            o.yres = res;
            o.crop[2] = t / 10.0f;
            o.crop[3] = (t + 1) / 10.0f;
            ry_camera cam;
            ry_err err;
            if (ry_camera_setup(&cam, &o, &err) != 0) {
                ry_options_free(&o);
                continue; /* a tile with no rows: allowed */
            }
            cr_assert_eq(cam.y0, prev, "res %d tile %d starts at %d, the last ended at %d", res, t,
                         cam.y0, prev);
            prev = cam.y1;
            total += cam.y1 - cam.y0;
            ry_options_free(&o);
        }
        cr_assert_eq(total, res);
    }
}

/* --- failures ---------------------------------------------------------------------- */

/* A surface far larger on screen than float (u, v) can split (a square
 * scaled by 1e15 in front of the camera, or a unit square seen through a
 * 2e-12 wide screen window) used to split without end and overflow the
 * stack.  Splitting stops (RY_MAX_SPLIT_DEPTH, or sides whose halves are
 * no smaller floats), those parts are diced coarser than the rate with one
 * warning, and the square, which covers the whole view, covers every
 * pixel. */
Test(failure, a_surface_too_large_to_split_renders_coarser_with_one_warning)
{
    char *dir = tu_tmpdir("toolarge");
    static const char *const cams[2] = {"", "ScreenWindow -1e-12 1e-12 -1e-12 1e-12\n"};
    static const char *const xforms[2] = {"Scale 1e15 1e15 1\n", ""};
    for (int k = 0; k < 2; k++) {
        char rib[1024];
        snprintf(rib, sizeof rib,
                 "Format 32 24 1\nPixelSamples 2 2\nProjection \"perspective\" \"fov\" [40]\n%s"
                 "Translate 0 0 5\nWorldBegin\nSurface \"constant\"\n%s"
                 "SubdivisionMesh \"catmull-clark\" [4] [0 1 2 3] [\"interpolateboundary\"] [0 0] "
                 "[] [] \"P\" [-1 -1 0 1 -1 0 1 1 0 -1 1 0]\nWorldEnd\n", cams[k], xforms[k]);
        char *path = put(dir, "big.rib", rib), *out = cat(dir, "big.exr");
        char *err = NULL;
        int rc = reyes(&err, "-o %s %s", out, path);
        cr_assert_eq(rc, 0, "case %d: exit status %d: %s", k, rc, err);
        cr_assert_eq(count_substr(err, "too large on screen to split further"), 1, "case %d: %s", k,
                     err);
        img im;
        img_load(&im, out);
        for (int y = 0; y < im.h; y++)
            for (int x = 0; x < im.w; x++)
                cr_assert_float_eq(at(&im, x, y, 3), 1.0f, 1e-5, "case %d: pixel %d %d alpha %g",
                                   k, x, y, at(&im, x, y, 3));
        free(im.px);
        free(err);
        free(out);
        free(path);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

Test(failure, a_missing_rib_exits_nonzero_naming_the_file)
{
    char *dir = tu_tmpdir("nofile");
    char *path = cat(dir, "no-such-scene.rib");
    char *err = NULL;
    int rc = reyes(&err, "%s", path);
    cr_assert_eq(rc, 1, "exit status %d", rc);
    cr_assert_not_null(strstr(err, path), "the message does not name the file: %s", err);
    cr_assert_not_null(strstr(err, "No such file or directory"), "no reason given: %s", err);
    free(err);
    /* a directory by a scene's name: why it cannot be read */
    char *sub = cat(dir, "sub.rib");
    cr_assert_eq(mkdir(sub, 0755), 0);
    rc = reyes(&err, "%s", sub);
    cr_assert_eq(rc, 1, "exit status %d", rc);
    cr_assert(strstr(err, sub) && strstr(err, "Is a directory"), "%s", err);
    free(err);
    rmdir(sub);
    free(sub);
    free(path);
    free(dir);
}

Test(failure, syntax_errors_give_file_line_and_column)
{
    struct { const char *text; const char *where; } cases[] = {
        /* an array still open when the next request starts: line 4, col 1 */
        {"Format 10 10 1\nWorldBegin\n  Sphere 1 -1 1 [360\nWorldEnd\n", ":4:1:"},
        /* a stray '}' at line 3, column 21 */
        {"Format 10 10 1\nWorldBegin\n  Sphere 1 -1 1 360 }\nWorldEnd\n", ":3:21:"},
        /* a string that never ends, opened at line 3, column 11 */
        {"Format 10 10 1\nWorldBegin\n  Surface \"constant\nWorldEnd\n", ":3:11:"},
    };
    /* all three files on one command line: each is reported, the run fails */
    char *dir = tu_tmpdir("syntax");
    char *paths[3], args[4096] = "";
    for (int k = 0; k < 3; k++) {
        char name[32];
        snprintf(name, sizeof name, "bad%d.rib", k);
        paths[k] = put(dir, name, cases[k].text);
        strcat(args, paths[k]);
        strcat(args, " ");
    }
    char *out = cat(dir, "never.exr");
    char *err = NULL;
    int rc = reyes(&err, "-o %s %s", out, args);
    cr_assert_eq(rc, 1, "exit status %d", rc);
    for (int k = 0; k < 3; k++) {
        char want[1200];
        snprintf(want, sizeof want, "%s%s", paths[k], cases[k].where);
        cr_assert_not_null(strstr(err, want), "case %d: expected \"%s\" in: %s", k, want, err);
        free(paths[k]);
    }
    cr_assert(!tu_exists(out), "an image was written for a scene that did not parse");
    cr_assert_eq(count_names(dir, ".tmp-"), 0);
    free(err);
    free(out);
    free(dir);
}

static const char small_scene[] =
    "Format 64 48 1\nWorldBegin\nSurface \"constant\"\n"
    "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\nWorldEnd\n";

/* An OBJ given alone is framed by the renderer, seen from +z; a flat one
 * lying across z (a ground plane in x-z, a wall in y-z) would be edge-on,
 * an empty image, so it is turned to face the camera.  A 2 x 2 square
 * seen square-on from 3.2 radii (radius sqrt 2) at 40 degrees covers
 * about (2 / (2 * 4.5 * tan 20))^2 = 0.37 of a square image's width
 * squared; its limit surface, with no interpolateboundary tag (edge-only,
 * OpenSubdiv's), is bounded by the closed cubic B-spline of its corners,
 * 0.678 of its area (integrated numerically): 0.25, so a fifth of the
 * alpha is a safe floor; edge-on it is 0. */
Test(cli, a_flat_obj_is_turned_to_face_the_camera_and_lit)
{
    char *dir = tu_tmpdir("flatobj");
    static const char *const planes[2] = {
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nf 1 2 3 4\n",   /* x-z */
        "v 0 -1 -1\nv 0 1 -1\nv 0 1 1\nv 0 -1 1\nf 1 2 3 4\n",   /* y-z */
    };
    for (int k = 0; k < 2; k++) {
        char name[32];
        snprintf(name, sizeof name, "plane%d.obj", k);
        char *obj = put(dir, name, planes[k]);
        char *out = cat(dir, "p.exr");
        char *err = NULL;
        int rc = reyes(&err, "-q --res 48x48 -o %s %s", out, obj);
        cr_assert_eq(rc, 0, "%s: %s", name, err);
        img im;
        img_load(&im, out);
        double cover = alpha_sum(&im, 3) / (48.0 * 48.0);
        cr_assert_gt(cover, 0.2, "%s: alpha covers %.3f of the image", name, cover);
        /* and lit: the ambient light alone gives 0.15; the distant light
         * over the camera's shoulder meets the plane at cos = 2 / sqrt 6
         * and adds 0.5 (plastic's Kd) times that */
        int covered = 0;
        for (int y = 0; y < 48; y++)
            for (int x = 0; x < 48; x++)
                if (at(&im, x, y, 3) == 1) {
                    covered++;
                    cr_assert_gt(at(&im, x, y, 0), 0.5 * 0.8 + 0.15 - 0.01,
                                 "%s: pixel %d %d is %g: not lit by the distant light", name, x, y,
                                 at(&im, x, y, 0));
                }
        cr_assert_gt(covered, 100, "%s", name);
        free(im.px);
        free(err);
        free(out);
        free(obj);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Display type "file" writes TIFF whatever the name says (RenderMan's
 * rule); a name whose extension says something else gets a warning, so a
 * typo like "out.exe" is not silently a TIFF.  No extension: no warning. */
Test(failure, an_unknown_image_extension_is_written_as_tiff_with_a_warning)
{
    char *dir = tu_tmpdir("ext");
    char *path = put(dir, "s.rib", small_scene);
    const char *names[2] = {"o.xyz", "o"};
    for (int k = 0; k < 2; k++) {
        char *out = cat(dir, names[k]);
        char *err = NULL;
        int rc = reyes(&err, "-o %s %s", out, path);
        cr_assert_eq(rc, 0, "%s", err);
        int warned = strstr(err, out) && strstr(err, "writing TIFF");
        cr_assert_eq(warned, k == 0, "%s: %s", names[k], err);
        size_t len = 0;
        unsigned char *b = (unsigned char *)tu_read_file(out, &len);
        cr_assert(b && len > 8 && (!memcmp(b, "II*\0", 4) || !memcmp(b, "MM\0*", 4)),
                  "%s is not a TIFF", out);
        free(b);
        free(err);
        free(out);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

/* An output name that reaches a file which is not of the kind written (the
 * scene itself, a texture, the mesh) is refused before anything renders
 * or bakes, and the file stays as it was; an image, or an empty file, is
 * replaced as before. */
Test(failure, an_output_over_a_file_of_another_kind_is_refused)
{
    char *dir = tu_tmpdir("overwrite");
    char *scene = put(dir, "s.rib", small_scene);
    char *ptex = put(dir, "t.ptx", "Ptex\1\0\0\0 not a real one");
    char *obj = put(dir, "m.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    const char *victims[2] = {scene, ptex};
    for (int k = 0; k < 2; k++) {
        size_t n0, n1;
        char *before = tu_read_file(victims[k], &n0), *err = NULL;
        int rc = reyes(&err, "-o %s %s", victims[k], scene);
        cr_expect_eq(rc, 1, "render over %s: %s", victims[k], err);
        cr_expect(strstr(err, "not replaced"), "%s", err);
        char *after = tu_read_file(victims[k], &n1);
        cr_expect(n0 == n1 && !memcmp(before, after, n0), "%s was changed", victims[k]);
        free(before);
        free(after);
        free(err);
    }
    /* a bake over its own mesh */
    size_t n0, n1;
    char *before = tu_read_file(obj, &n0), *err = NULL;
    int rc = tu_run(NULL, &err, "%s bake -q %s -o %s", tu_bin("reyes"), obj, obj);
    cr_expect_eq(rc, 1, "%s", err);
    cr_expect(strstr(err, "not replaced"), "%s", err);
    char *after = tu_read_file(obj, &n1);
    cr_expect(n0 == n1 && !memcmp(before, after, n0), "the mesh was changed");
    free(before);
    free(after);
    free(err);
    /* a bake onto a FIFO is refused, not left blocked reading it */
    char *fifo = cat(dir, "f.ptx");
    cr_assert_eq(mkfifo(fifo, 0644), 0);
    rc = tu_run(NULL, &err, "timeout 20 %s bake -q %s -o %s", tu_bin("reyes"), obj, fifo);
    cr_expect_eq(rc, 1, "bake onto a FIFO: exit %d: %s", rc, err);
    free(err);
    free(fifo);
    /* an image another program wrote (a BigTIFF) is replaced */
    char *big = cat(dir, "b.tif");
    cr_assert_eq(tu_write_file(big, "II+\0\x08\0\0\0", 8), 0);
    cr_expect_eq(reyes(&err, "-q -o %s %s", big, scene), 0, "%s", err);
    free(err);
    free(big);
    /* an empty file, then the image now there, are replaced */
    char *image = put(dir, "i.exr", "");
    for (int k = 0; k < 2; k++) {
        cr_expect_eq(reyes(&err, "-q -o %s %s", image, scene), 0, "%s", err);
        free(err);
    }
    char *head = tu_read_file(image, &n0);
    cr_expect(head && n0 > 4 && !memcmp(head, "\x76\x2f\x31\x01", 4), "i.exr is not an EXR");
    free(head);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(image);
    free(obj);
    free(ptex);
    free(scene);
    free(dir);
}

/* A --stats-json name that cannot be written (no such directory, or a file
 * there of another kind) stops the frame before it renders: no image. */
Test(failure, an_unwritable_stats_json_is_refused_before_rendering)
{
    char *dir = tu_tmpdir("statsdest");
    char *scene = put(dir, "s.rib", small_scene);
    char *out = cat(dir, "o.exr");
    const char *names[2] = {"nodir/st.json", "s.rib"};
    for (int k = 0; k < 2; k++) {
        char *json = cat(dir, names[k]), *err = NULL;
        int rc = reyes(&err, "-o %s --stats-json %s %s", out, json, scene);
        cr_expect_eq(rc, 1, "%s", err);
        cr_expect(strstr(err, json) && strstr(err, k ? "not replaced" : "No such file"), "%s", err);
        cr_expect(!tu_exists(out), "the frame rendered before the statistics name was checked");
        free(err);
        free(json);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(out);
    free(scene);
    free(dir);
}

/* Depth in an integer file is clamped to [0, 1] by its quantization, so
 * rgbz to an 8-bit TIFF and z to a PNG each say so; z to a TIFF of its own
 * (float) and rgbz to OpenEXR do not. */
Test(failure, depth_in_an_integer_image_is_a_warning)
{
    char *dir = tu_tmpdir("zint");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Format 8 8 1\nDisplay \"%s/d.tif\" \"file\" \"rgbz\"\n"
             "Display \"+%s/z.png\" \"file\" \"z\"\nDisplay \"+%s/z.tif\" \"file\" \"z\"\n"
             "Display \"+%s/d.exr\" \"file\" \"rgbz\"\nWorldBegin\nTranslate 0 0 5\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0]\nWorldEnd\n",
             dir, dir, dir, dir);
    char *path = put(dir, "z.rib", rib), *err = NULL;
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect_eq(count_substr(err, "clamps depth to [0, 1]"), 2, "%s", err);
    cr_expect(strstr(err, "d.tif: warning") && strstr(err, "z.png: warning"), "%s", err);
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

/* An OBJ's quick look goes to NAME.png in the working directory, as a
 * RIB's relative Display name does, not beside the mesh (which may sit in
 * a shared, read-only library of models). */
Test(failure, an_obj_quick_look_is_written_in_the_working_directory)
{
    char *dir = tu_tmpdir("objcwd");
    char *lib = cat(dir, "lib"), *work = cat(dir, "work");
    cr_assert_eq(tu_run(NULL, NULL, "mkdir -p '%s' '%s'", lib, work), 0);
    char *mesh = put(lib, "m.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    char bin[4096], abs[4096], *err = NULL;
    cr_assert(realpath(tu_bin("reyes"), bin) && realpath(mesh, abs));
    int rc = tu_run(NULL, &err, "cd '%s' && '%s' render -q --res 16x16 '%s'", work, bin, abs);
    cr_assert_eq(rc, 0, "%s", err);
    char *here = cat(work, "m.png"), *beside = cat(lib, "m.png");
    cr_expect(tu_exists(here), "no %s", here);
    cr_expect(!tu_exists(beside), "%s was written beside the mesh", beside);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(err);
    free(here);
    free(beside);
    free(mesh);
    free(lib);
    free(work);
    free(dir);
}

/* The name's image extension decides the format: -o out.png on a scene
 * whose Display type is "openexr" writes PNG, not OpenEXR bytes in a .png,
 * and says the two disagree.  A name without an image extension keeps the
 * type's format, without a word. */
Test(failure, an_image_extension_decides_the_format_over_the_display_type)
{
    char *dir = tu_tmpdir("typeext");
    char rib[1024];
    snprintf(rib, sizeof rib, "Display \"%s/o.pic\" \"openexr\" \"rgba\"\n%s", dir, small_scene);
    char *path = put(dir, "s.rib", rib);
    static const struct { const char *name, *magic; size_t n; int warns; } cases[] = {
        {"o.png", "\x89PNG", 4, 0}, /* -o is how one asks for another format: no warning */
        {"o.tif", "II*", 3, 0},
        {"o.exr", "\x76\x2f\x31\x01", 4, 0},
        {NULL, "\x76\x2f\x31\x01", 4, 0}, /* the RIB's o.pic, as the type says */
    };
    for (int k = 0; k < 4; k++) {
        char *out = cat(dir, cases[k].name ? cases[k].name : "o.pic");
        /* (the RIB's own disagreeing name is the warning's case, below) */
        char *err = NULL;
        int rc = cases[k].name ? reyes(&err, "-o %s %s", out, path) : reyes(&err, "%s", path);
        cr_assert_eq(rc, 0, "%s", err);
        int warned = strstr(err, "s.rib:1:") && strstr(err, "disagree");
        cr_assert_eq(warned, cases[k].warns, "%s: %s", out, err);
        size_t len = 0;
        char *b = tu_read_file(out, &len);
        cr_assert(b && len > 8 && !memcmp(b, cases[k].magic, cases[k].n), "%s has the wrong format",
                  out);
        free(b);
        free(err);
        free(out);
    }
    /* a RIB naming x.png with type "openexr" writes PNG and says so */
    snprintf(rib, sizeof rib, "Display \"%s/x.png\" \"openexr\" \"rgba\"\n%s", dir, small_scene);
    char *path2 = put(dir, "x.rib", rib), *err = NULL, *png = cat(dir, "x.png");
    cr_assert_eq(reyes(&err, "%s", path2), 0, "%s", err);
    cr_expect(strstr(err, "x.rib:1:") && strstr(err, "disagree; writing PNG"), "%s", err);
    size_t len = 0;
    char *b = tu_read_file(png, &len);
    cr_expect(b && len > 8 && !memcmp(b, "\x89PNG", 4), "x.png is not a PNG");
    free(b);
    free(err);
    free(png);
    free(path2);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(path);
    free(dir);
}

/* A scene file that renders nothing (empty, or a fragment without
 * WorldEnd) is an error, not a silent success; with --frames it is only a
 * warning, since one file of a shot may hold none of the frames asked for. */
Test(failure, a_scene_with_no_frame_is_an_error_unless_frames_were_chosen)
{
    char *dir = tu_tmpdir("noframe");
    char *path = put(dir, "frag.rib", "Format 64 48 1\nAttributeBegin\nAttributeEnd\n");
    char *out = cat(dir, "o.exr");
    char *err = NULL;
    int rc = reyes(&err, "-o %s %s", out, path);
    cr_assert_eq(rc, 1, "exit status %d: %s", rc, err);
    cr_assert(strstr(err, path) && strstr(err, "error: no frame to render"), "%s", err);
    free(err);
    /* frame 0 is a frame number like any other (a world outside FrameBegin) */
    for (int k = 0; k < 2; k++) {
        rc = reyes(&err, "--frames %s -o %s %s", k ? "0" : "3", out, path);
        cr_assert_eq(rc, 0, "exit status %d: %s", rc, err);
        cr_assert(strstr(err, path) && strstr(err, "warning: no frame to render"), "%s", err);
        cr_assert(!tu_exists(out), "an image was written");
        free(err);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(out);
    free(path);
    free(dir);
}

/* -o and --stats-json name files that are written to a temporary name and
 * renamed: through a symbolic link to its target (the link stays), never
 * over a FIFO or a device (as root, -o /dev/null had replaced /dev/null
 * with an image); that is refused before the frame renders. */
Test(failure, outputs_follow_links_and_never_replace_a_fifo)
{
    char *dir = tu_tmpdir("outlinks");
    char *path = put(dir, "s.rib", small_scene);
    cr_assert_eq(tu_run(NULL, NULL, "cd '%s' && ln -s img.exr link.exr && ln -s st.json "
                        "slink.json && mkfifo fifo.exr", dir), 0);
    char *link = cat(dir, "link.exr"), *slink = cat(dir, "slink.json"), *fifo = cat(dir, "fifo.exr");
    char *err = NULL;
    int rc = reyes(&err, "-o %s --stats-json %s %s", link, slink, path);
    cr_assert_eq(rc, 0, "exit status %d: %s", rc, err);
    free(err);
    struct stat st;
    cr_assert(lstat(link, &st) == 0 && S_ISLNK(st.st_mode), "the -o link was replaced");
    cr_assert(lstat(slink, &st) == 0 && S_ISLNK(st.st_mode), "the --stats-json link was replaced");
    char *img_path = cat(dir, "img.exr"), *st_path = cat(dir, "st.json");
    img im;
    img_load(&im, img_path);
    cr_assert_eq(im.w, 64);
    free(im.px);
    json_free(load_stats(st_path));
    rc = reyes(&err, "--progress -o %s %s", fifo, path);
    cr_assert_eq(rc, 1, "exit status %d: %s", rc, err);
    cr_assert(strstr(err, fifo) && strstr(err, "not a regular file"), "%s", err);
    cr_assert_null(strstr(err, "R90000"), "it rendered first: %s", err);
    cr_assert(lstat(fifo, &st) == 0 && S_ISFIFO(st.st_mode), "the FIFO was replaced");
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(img_path);
    free(st_path);
    free(link);
    free(slink);
    free(fifo);
    free(path);
    free(dir);
}

/* A compression the EXR writer does not know is refused before the frame
 * renders (a typo must not cost a render), naming the image and the
 * value: --progress, which reports every 5% of the buckets, says nothing. */
Test(failure, an_unknown_display_compression_is_refused_before_rendering)
{
    char *dir = tu_tmpdir("comp");
    char rib[512];
    snprintf(rib, sizeof rib,
             "Display \"%s/c.exr\" \"file\" \"rgba\" \"string compression\" [\"zipp\"]\n%s", dir,
             small_scene);
    char *path = put(dir, "c.rib", rib);
    char *out = cat(dir, "c.exr");
    char *err = NULL;
    int rc = reyes(&err, "--progress %s", path);
    cr_assert_eq(rc, 1, "exit status %d", rc);
    cr_assert(strstr(err, "c.rib:1: ") && strstr(err, "c.exr") && strstr(err, "\"zipp\""), "%s",
              err);
    cr_assert_null(strstr(err, "R90000"), "buckets were rendered first: %s", err);
    cr_assert(!tu_exists(out), "an image was written");
    free(err);
    /* the same display with a known one renders, and says so in its header */
    snprintf(rib, sizeof rib,
             "Display \"%s/c.exr\" \"file\" \"rgba\" \"string compression\" [\"piz\"]\n%s", dir,
             small_scene);
    free(path);
    path = put(dir, "c.rib", rib);
    rc = reyes(&err, "--progress %s", path);
    cr_assert_eq(rc, 0, "%s", err);
    cr_assert_not_null(strstr(err, "R90000"), "--progress printed nothing: %s", err);
    size_t len;
    unsigned char *b = (unsigned char *)tu_read_file(out, &len);
    cr_assert_not_null(b);
    unsigned size;
    const unsigned char *v = tu_exr_attr(b, len, "compression", NULL, &size);
    cr_assert(v && size == 1 && v[0] == 4, "the header's compression is not PIZ (4)");
    free(b);
    free(err);
    free(out);
    free(path);
    free(dir);
}

/* A bucket whose samples could not be held (4.3e9 of them here) is
 * refused before the frame starts, naming the remedy. */
Test(failure, a_bucket_too_large_for_its_samples_is_refused_before_rendering)
{
    char *dir = tu_tmpdir("bigbucket");
    char *path = put(dir, "s.rib", small_scene);
    char *out = cat(dir, "o.exr");
    char *err = NULL;
    int rc = reyes(&err, "--progress --res 1024x1024 --bucket 1024x1024 --samples 64 -o %s %s",
                   out, path);
    cr_assert_eq(rc, 1, "exit status %d: %s", rc, err);
    cr_assert(strstr(err, "4311760896 samples") && strstr(err, "smaller bucket"), "%s", err);
    cr_assert_null(strstr(err, "R90000"), "buckets were rendered first: %s", err);
    cr_assert(!tu_exists(out), "an image was written");
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(out);
    free(path);
    free(dir);
}

Test(failure, an_unwritable_display_fails_cleanly)
{
    char *dir = tu_tmpdir("nodir");
    char *path = put(dir, "s.rib", small_scene);
    /* a directory that does not exist */
    char *missing = cat(dir, "no/such/dir/out.exr");
    char *err = NULL;
    /* --progress reports every 5% of the buckets: refused before any */
    int rc = reyes(&err, "--progress -o %s %s", missing, path);
    cr_assert_eq(rc, 1, "exit status %d", rc);
    cr_assert_not_null(strstr(err, missing), "the message does not name the image: %s", err);
    cr_assert_not_null(strstr(err, "No such file"), "the message does not say why: %s", err);
    cr_assert_null(strstr(err, "R90000"), "buckets were rendered first: %s", err);
    /* said once, not once by the frame buffer and again by the frame */
    cr_assert_not_null(strstr(err, "cannot write"), "%s", err);
    cr_assert_null(strstr(strstr(err, "cannot write") + 1, "cannot write"),
                   "the error is reported twice: %s", err);
    free(err);
    char *no = cat(dir, "no");
    cr_assert(!tu_exists(no), "the renderer made directories");
    /* a final name that is a directory: refused before rendering too, and
     * the directory is left as it was (t_imgout covers the rename that
     * fails if the name is taken during the render) */
    char *isdir = cat(dir, "taken.exr");
    cr_assert_eq(mkdir(isdir, 0777), 0);
    rc = reyes(&err, "--progress -o %s %s", isdir, path);
    cr_assert_eq(rc, 1, "exit status %d", rc);
    cr_assert_not_null(strstr(err, isdir), "%s", err);
    cr_assert_null(strstr(err, "R90000"), "buckets were rendered first: %s", err);
    struct stat st;
    cr_assert(stat(isdir, &st) == 0 && S_ISDIR(st.st_mode));
    cr_assert_eq(count_names(dir, ".tmp-"), 0, "a temporary file was left behind");
    free(err);
    free(isdir);
    free(no);
    free(missing);
    free(path);
    free(dir);
}

/* A scene that takes many seconds: the default scene, large and finely
 * sampled. */
#define SLOW_ARGS "--res 1280x960 --samples 8 --shading-rate 0.5 scenes/default/default.rib"

Test(failure, killed_mid_render_leaves_no_image)
{
    char *dir = tu_tmpdir("kill");
    char *out = cat(dir, "out.exr");
    char *so = NULL;
    /* alive after 0.8 s (the render takes far longer), then SIGKILL */
    int rc = tu_run(&so, NULL,
                    "( exec %s render -q -o %s " SLOW_ARGS " ) & pid=$!; sleep 0.8; "
                    "if kill -0 $pid 2>/dev/null; then kill -9 $pid; echo killed; fi; wait $pid; true",
                    tu_bin("reyes"), out);
    cr_assert_eq(rc, 0);
    cr_assert_not_null(strstr(so, "killed"), "the render finished before it could be killed");
    cr_assert(!tu_exists(out), "a killed render left %s", out);
    free(so);
    free(out);
    free(dir);
}

/* Kills the render (SIGKILL, which no handler sees) the moment it has a
 * temporary image open: an unnamed file in the directory (O_TMPFILE), or
 * NAME.tmp-PID.EXT where the file system has none.  Then every image at a
 * final name is whole, the one being written is not there, and no unnamed
 * temporary can remain. */
Test(failure, killed_while_writing_leaves_no_image_at_the_final_name)
{
    char *dir = tu_tmpdir("killw");
    /* a big, quick image: one sample per pixel of a constant plane, three
     * float EXR displays written one after another */
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/a.exr\" \"file\" \"rgbaz\"\nDisplay \"+%s/n.exr\" \"file\" \"N\"\n"
             "Display \"+%s/p.exr\" \"file\" \"P\"\n"
             "Format 900 900 1\nPixelSamples 1 1\nPixelFilter \"box\" 1 1\nShadingRate 16\n"
             "WorldBegin\nSurface \"constant\"\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\nWorldEnd\n",
             dir, dir, dir);
    char *path = put(dir, "w.rib", rib);
    char *so = NULL;
    int rc = tu_run(&so, NULL,
                    "real=$(cd %s && pwd -P); ( exec %s render -q %s ) & pid=$!; i=0; caught=0; "
                    "while [ $i -lt 4000 ]; do "
                    "  if ls -a %s | grep -q '\\.tmp-' || "
                    "     ls -l /proc/$pid/fd 2>/dev/null | grep -qF \"$real/#\"; then "
                    "    kill -9 $pid; caught=1; break; fi; "
                    "  if [ -e %s/p.exr ]; then break; fi; "
                    "  i=$((i+1)); sleep 0.002; "
                    "done; wait $pid; echo caught=$caught",
                    dir, tu_bin("reyes"), path, dir, dir);
    cr_assert_eq(rc, 0);
    if (!strstr(so, "caught=1")) {
        free(so);
        tu_run(NULL, NULL, "rm -rf '%s'", dir);
        cr_skip_test("the write finished between two looks; nothing to judge");
    }
    /* a named temporary is NAME.tmp-PID.EXT, and NAME must not exist */
    DIR *d = opendir(dir);
    cr_assert_not_null(d);
    int finals = 0;
    for (struct dirent *e; (e = readdir(d));) {
        char *t = strstr(e->d_name, ".tmp-");
        if (t) {
            char final[512];
            snprintf(final, sizeof final, "%s/%.*s", dir, (int)(t - e->d_name), e->d_name);
            cr_assert(!tu_exists(final), "%s exists beside its unfinished %s", final, e->d_name);
            continue;
        }
        size_t n = strlen(e->d_name);
        if (n < 4 || strcmp(e->d_name + n - 4, ".exr"))
            continue;
        /* an image at its final name was finished before the kill */
        char *full = cat(dir, e->d_name);
        img im;
        img_load(&im, full);
        cr_assert(im.w == 900 && im.h == 900, "%s is %dx%d", full, im.w, im.h);
        free(im.px);
        free(full);
        finals++;
    }
    closedir(d);
    cr_assert_lt(finals, 3, "all three images were there after the kill mid-write");
    tu_run(NULL, NULL, "rm -rf '%s'", dir); /* tens of MB of unfinished images */
    free(so);
    free(path);
    free(dir);
}

/* --- the command line --------------------------------------------------------------- */

Test(cli, help_is_a_manual_page)
{
    static const char *forms[] = {"--help", "-h", "render --help", "render -h"};
    for (int k = 0; k < 4; k++) {
        char *out = NULL, *err = NULL;
        int rc = tu_run(&out, &err, "%s %s", tu_bin("reyes"), forms[k]);
        cr_assert_eq(rc, 0, "%s: exit status %d", forms[k], rc);
        cr_assert_str_empty(err, "%s wrote to stderr: %s", forms[k], err);
        static const char *need[] = {
            "NAME", "SYNOPSIS", "DESCRIPTION", "OPTIONS", "EXIT STATUS", "EXAMPLES",
            "reyes render [options] FILE.rib", "-o, --output", "--res WxH", "--crop X0 X1 Y0 Y1",
            "--threads N", "--samples N", "--shading-rate R", "--bucket WxH", "--progress",
            "--stats ", "--stats-json FILE", "--strict", "-q, --quiet", "-v, --verbose",
            "-h, --help"};
        for (size_t i = 0; i < sizeof need / sizeof *need; i++)
            cr_assert_not_null(strstr(out, need[i]), "%s: \"%s\" missing from the help", forms[k],
                               need[i]);
        free(out);
        free(err);
    }
}

Test(cli, usage_errors_exit_2)
{
    char *dir = tu_tmpdir("usage");
    char *path = put(dir, "s.rib", small_scene);
    struct { const char *args; const char *says; } cases[] = {
        {"render --bogus %s", "--bogus"},
        {"render -x %s", "-x"},
        {"render", "no scene file"},
        {"frobnicate %s", "frobnicate"},
        {"render --threads 0 %s", "--threads"},
        {"render --threads many %s", "--threads"},
        {"render --res 640 %s", "--res"},
        {"render --res 0x10 %s", "--res"},
        /* a bad value is named, with what the option takes */
        {"render --res 100000x100000 %s", "\"100000x100000\" for --res (want WxH, each 1 to 65536"},
        {"render --samples 99 %s", "\"99\" for --samples (want 1 to 64)"},
        {"render --crop 0.5 0.2 0 1 %s", "--crop: 0.5 0.2 0 1 (want X0 < X1"},
        {"render --crop 0 1 0 %s", "--crop"},
        {"render --samples 0 %s", "--samples"},
        {"render --shading-rate -1 %s", "--shading-rate"},
        {"render --bucket 16 %s", "--bucket"},
        {"render %s --threads", "--threads"},
        {"render --frames 3-1 %s", "--frames"},
        {"render -o '' %s", "for -o (want a file name)"},
        /* bake's resolutions are powers of two, its cap too */
        {"bake %s -o x.ptx --res 100", "\"100\" for --res"},
        {"bake %s -o x.ptx --density 10 --max-res 100", "\"100\" for --max-res (want a power of two"},
        {"bake %s -o x.ptx --color 1,0,0,1", "--color has 4 values for 3 channels"},
        /* one value, or one per channel: RGB for RGBA would leave alpha to a guess */
        {"bake %s -o x.ptx --color 1,0.5", "--color has 2 values for 3 channels"},
        {"bake %s -o x.ptx --channels 4 --color2 1,0,0", "--color2 has 3 values for 4 channels"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        char args[1200];
        snprintf(args, sizeof args, cases[k].args, path);
        char *err = NULL;
        int rc = tu_run(NULL, &err, "%s %s", tu_bin("reyes"), args);
        cr_assert_eq(rc, 2, "reyes %s: exit status %d (%s)", args, rc, err);
        cr_assert_not_null(strstr(err, cases[k].says), "reyes %s: \"%s\" not in: %s", args,
                           cases[k].says, err);
        cr_assert_not_null(strstr(err, "usage:"), "reyes %s: no usage line", args);
        free(err);
    }
    cr_assert_eq(count_names(dir, ".exr"), 0);
    free(path);
    free(dir);
}

/* A search path naming a directory that is not there is a warning (a typo
 * would show only as a texture or shader not found); one that is, is not. */
Test(cli, search_path_directories_that_are_not_there_are_said)
{
    char *dir = tu_tmpdir("paths");
    char *scene = put(dir, "s.rib", small_scene), *out = cat(dir, "o.exr"), *err = NULL;
    cr_assert_eq(reyes(&err, "--texture-path %s:/no/such/tex --shader-path /no/such/sh -o %s %s",
                       dir, out, scene), 0, "%s", err);
    cr_expect(strstr(err, "--texture-path: /no/such/tex is not a directory"), "%s", err);
    cr_expect(strstr(err, "--shader-path: /no/such/sh is not a directory"), "%s", err);
    cr_expect_eq(count_substr(err, "is not a directory"), 2, "%s", err);
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(out);
    free(scene);
    free(dir);
}

/* A bake option the chosen pattern does not read is a warning, not a
 * silent no-op; the options it does read are not. */
Test(cli, bake_options_the_pattern_ignores_are_said)
{
    char *dir = tu_tmpdir("bakeopts");
    char *mesh = put(dir, "m.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    char *out = cat(dir, "x.ptx");
    static const struct { const char *opts, *says; } cases[] = {
        {"--pattern noise --checks 4", "--checks is for --pattern checker"},
        {"--pattern checker --scale 0.5", "--scale is for --pattern checker3d and noise"},
        {"--res 8 --max-res 64", "--max-res bounds --density"},
        {"--pattern uv --color 1", "--color is ignored"},
        {"--pattern constant --color2 1", "--color2 is ignored"},
        {"--pattern checker --checks 4 --color 1 --color2 0", NULL},
        {"--pattern noise --scale 0.5 --density 4 --max-res 64", NULL},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        char *err = NULL;
        int rc = tu_run(NULL, &err, "%s bake %s -o %s %s", tu_bin("reyes"), mesh, out,
                        cases[k].opts);
        cr_assert_eq(rc, 0, "%s: %s", cases[k].opts, err);
        if (cases[k].says)
            cr_expect(strstr(err, cases[k].says), "%s: %s", cases[k].opts, err);
        else
            cr_expect(!strstr(err, "warning"), "%s: %s", cases[k].opts, err);
        free(err);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(out);
    free(mesh);
    free(dir);
}

static const char *const stage_keys[] = {"parse", "setup", "bound", "dice", "displace", "shade",
                                         "hide", "filter", "output", "total"};

/* Renders the unit square of unit_square_covers_its_area on one thread
 * with statistics, returning the parsed JSON. */
static json_value *square_stats(const char *dir, const char *extra)
{
    char rib[1024];
    snprintf(rib, sizeof rib,
             FRAME_100 "PixelSamples 4 4\nWorldBegin\nSurface \"constant\"\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-0.3766 -0.4433 1  0.6234 -0.4433 1  "
             "0.6234 0.5567 1  -0.3766 0.5567 1]\nWorldEnd\n");
    return render_stats(dir, "sq", rib, extra);
}

Test(cli, stats_json_has_the_documented_keys_and_counts)
{
    char *dir = tu_tmpdir("stats");
    /* 16 x 16 buckets, which the counts below are worked out for */
    json_value *v = square_stats(dir, "--threads 1 --bucket 16x16");
    cr_assert_eq(v->type, JSON_OBJECT);
    const json_value *t = json_get(v, "times");
    cr_assert_eq(json_len(t), 10);
    double stages = 0;
    for (int k = 0; k < 10; k++) {
        const json_value *x = json_get(t, stage_keys[k]);
        cr_assert_not_null(x, "times.%s missing", stage_keys[k]);
        cr_assert_eq(x->type, JSON_NUMBER);
        cr_assert_geq(x->num, 0, "times.%s = %g", stage_keys[k], x->num);
        if (k < 9)
            stages += x->num;
    }
    /* one thread: the stages are parts of the total (parse happens before
     * the frame's clock starts) */
    double total = json_num(json_get(t, "total"), -1);
    cr_assert_gt(total, 0);
    cr_assert_leq(stages, total * 1.01 + 0.01, "stages %g > total %g", stages, total);
    /* Counts worked out from the scene: one face of 100 x 100 px at rate
     * 1 wants 100 micropolygons a side, 128 as a power of two; grids of
     * at most 256 are 16 x 16, so 8 x 8 = 64 grids from a binary split
     * tree of 127 rectangles (63 splits); (16+1)^2 points each; samples
     * 200 x 150 pixels x 4 x 4.  One flat square hides nothing behind it. */
    struct { const char *key; double want; } counts[] = {
        {"threads", 1}, {"primitives", 1}, {"rectangles", 127}, {"splits", 63},
        {"grids", 64}, {"micropolygons", 16384}, {"shaded_points", 64 * 17 * 17},
        {"samples", 200 * 150 * 16}, {"buckets", 13 * 10}, {"eyesplits", 0},
        {"eye_dropped", 0}, {"displacement_exceeded", 0}, {"texture_lookups", 0},
        {"occluded", 0}};
    for (size_t k = 0; k < sizeof counts / sizeof *counts; k++) {
        const json_value *x = json_get(v, counts[k].key);
        cr_assert_not_null(x, "%s missing", counts[k].key);
        cr_assert_eq(x->num, counts[k].want, "%s = %g, expected %g", counts[k].key, x->num,
                     counts[k].want);
    }
    /* Sample hits are counted per bucket over the samples it filters
     * from: its own and, around it, those within the filter's reach
     * (gaussian 2 2 at 4 x 4 weighs strata whose centres lie within 1 px
     * of the pixel centre: 2 of the 4 strata columns, and rows, of each
     * margin pixel), so a covered sample counts once for every bucket
     * that reads it.  The square covers raster [62.34, 162.34] x
     * [19.33, 119.33]; with one sample per stratum, expected hits = sum
     * over strata of (fraction covered) x (buckets reading it), up to the
     * jitter's error (0.1 %) and shared-edge ties. */
    double want = 0;
    for (int sy = 0; sy < 600; sy++)
        for (int sx = 0; sx < 800; sx++) {
            double fx = 4 * fmax(0, fmin((sx + 1) / 4.0, 162.34) - fmax(sx / 4.0, 62.34));
            double fy = 4 * fmax(0, fmin((sy + 1) / 4.0, 119.33) - fmax(sy / 4.0, 19.33));
            int mx = 0, my = 0;
            for (int b = 0; b < 13; b++)
                mx += sx >= 64 * b - 2 && sx <= 64 * b + 63 + 2;
            for (int b = 0; b < 10; b++)
                my += sy >= 64 * b - 2 && sy <= 64 * b + 63 + 2;
            want += fx * fy * mx * my;
        }
    double hits = json_num(json_get(v, "sample_hits"), -1);
    cr_assert(fabs(hits - want) <= 0.002 * want, "sample_hits %g, expected %g", hits, want);
    cr_assert_not_null(json_get(v, "culled"));
    /* memory: the grids' peak and the process's resident peak */
    double pg = json_num(json_get(v, "peak_grid_bytes"), -1), rss = json_num(json_get(v, "peak_rss_bytes"), -1);
    /* A kept grid holds raster position, colour and opacity (3 x 12
     * bytes) for each of its 17 x 17 points.  Grids are freed once no
     * later bucket needs them: buckets go row by row, each grid spans at
     * most two or three of the eight bucket rows the square covers, so
     * well under half of the 64 are ever resident at once. */
    double one_grid = 17 * 17 * 36.0;
    cr_assert_geq(pg, one_grid, "peak grid memory %g", pg);
    cr_assert_leq(pg, 0.5 * 64 * one_grid, "peak grid memory %g of %g: grids are not freed", pg,
                  64 * one_grid);
    cr_assert_gt(rss, 1 << 20);
    cr_assert_gt(rss, pg);
    /* texture-cache counters, all zero without textures */
    const json_value *tex = json_get(v, "texture");
    static const char *tk[] = {"files_opened", "files_reopened", "read_calls", "bytes_read",
                               "blocks_inflated", "hits", "misses", "evictions",
                               "resident_bytes", "peak_bytes"};
    for (int k = 0; k < 10; k++) {
        const json_value *x = json_get(tex, tk[k]);
        cr_assert_not_null(x, "texture.%s missing", tk[k]);
        cr_assert_eq(x->num, 0, "texture.%s = %g", tk[k], x->num);
    }
    json_free(v);
    free(dir);
}

/* A cube textured with a reference Ptex file (6 faces): the texture
 * counters of the run. */
/* A cube textured with a reference Ptex file under one ambient light. */
static void texture_rib(char *rib, size_t n)
{
    snprintf(rib, n,
             "Format 64 48 1\nProjection \"perspective\" \"fov\" [40]\n"
             "Translate 0 0 4\nRotate 30 1 0 0\nRotate 30 0 1 0\nTranslate -0.5 -0.5 -0.5\n"
             "WorldBegin\nLightSource \"ambientlight\" 1 \"intensity\" [1]\n"
             "Surface \"ptexcolor\" \"string mapname\" [\"%s\"]\n"
             "SubdivisionMesh \"catmull-clark\" [4 4 4 4 4 4] "
             "[0 2 3 1  4 5 7 6  0 1 5 4  2 6 7 3  0 4 6 2  1 3 7 5] [] [] [] [] "
             "\"P\" [0 0 0  1 0 0  0 1 0  1 1 0  0 0 1  1 0 1  0 1 1  1 1 1]\nWorldEnd\n",
             tu_shared("ptex-reference/cube_u8_rgb_mip.ptx"));
}

static json_value *texture_stats(const char *dir)
{
    char rib[2048];
    texture_rib(rib, sizeof rib);
    return render_stats(dir, "tex", rib, "--threads 1");
}

Test(cli, stats_json_counts_texture_use)
{
    char *dir = tu_tmpdir("texstats");
    json_value *v = texture_stats(dir);
    const json_value *tex = json_get(v, "texture");
    cr_assert_eq(json_num(json_get(tex, "files_opened"), -1), 1);
    cr_assert_gt(json_num(json_get(tex, "read_calls"), -1), 0);
    cr_assert_gt(json_num(json_get(tex, "bytes_read"), -1), 0);
    cr_assert_gt(json_num(json_get(tex, "misses"), -1), 0);
    cr_assert_gt(json_num(json_get(tex, "hits"), -1), 0);
    cr_assert_geq(json_num(json_get(tex, "peak_bytes"), -1), json_num(json_get(tex, "resident_bytes"), -1));
    json_free(v);
    free(dir);
}

/* BUG (reyes/render.c): shading contexts count their texture lookups
 * (ry_shade_ctx.texture_lookups, shade_tex.c) but the workers never add
 * them to their ry_stats, so "texture_lookups" is always 0 even when the
 * cache above reports hundreds of hits. */
Test(cli, stats_json_counts_texture_lookups)
{
    char *dir = tu_tmpdir("texlookups");
    json_value *v = texture_stats(dir);
    cr_assert_gt(json_num(json_get(v, "texture_lookups"), -1), 0);
    json_free(v);
    free(dir);
}

/* BUG (reyes/main.c / render.c): the "parse" stage time is never
 * measured (RY_T_PARSE is not set anywhere), so it reads 0 however long
 * the RIB took to read. */
Test(cli, stats_json_times_the_parse)
{
    char *dir = tu_tmpdir("parsetime");
    /* 4 MB of comment lines: reading them takes measurable time (the
     * JSON has microseconds) */
    size_t n = 4u << 20;
    char *text = malloc(n + 512);
    strcpy(text, "Format 16 16 1\n");
    size_t len = strlen(text);
    static const char pad[] = "# padding padding padding padding padding padding padding\n";
    while (len + sizeof pad < n) {
        memcpy(text + len, pad, sizeof pad - 1);
        len += sizeof pad - 1;
    }
    strcpy(text + len, "WorldBegin\nWorldEnd\n");
    json_value *v = render_stats(dir, "big", text, "");
    free(text);
    cr_assert_gt(json_num(json_get(json_get(v, "times"), "parse"), -1), 0);
    json_free(v);
    free(dir);
}

/* BUG (reyes/render.c, get_node): when two threads race to make the same
 * node both make it and one copy is dropped, but both have already
 * counted it, so rectangles, splits, grids, micropolygons and shaded
 * points come out larger, and different from run to run, with more than
 * one thread (seen: 64, 65 and 66 grids for this scene). */
Test(cli, stats_counts_do_not_depend_on_threads)
{
    char *dir = tu_tmpdir("statsthreads");
    static const char *keys[] = {"rectangles", "splits", "grids", "micropolygons", "shaded_points",
                                 "samples", "sample_hits"};
    /* small buckets: more of them share each node, more races */
    json_value *one = square_stats(dir, "--threads 1 --bucket 8x8");
    for (int r = 0; r < 4; r++) {
        json_value *two = square_stats(dir, "--threads 2 --bucket 8x8");
        for (int k = 0; k < 7; k++)
            cr_expect_eq(json_num(json_get(one, keys[k]), -1), json_num(json_get(two, keys[k]), -2),
                         "%s: %g on one thread, %g on two", keys[k],
                         json_num(json_get(one, keys[k]), -1), json_num(json_get(two, keys[k]), -2));
        json_free(two);
    }
    json_free(one);
    free(dir);
}

Test(cli, verbose_says_what_each_frame_did_with_the_stats_counts)
{
    char *dir = tu_tmpdir("verbose");
    char rib[2048];
    texture_rib(rib, sizeof rib);
    char *path = put(dir, "v.rib", rib), *js = cat(dir, "v.json"), *out = cat(dir, "v.exr");
    char *err = NULL;
    /* quiet by default: only "wrote" */
    cr_assert_eq(reyes(&err, "--threads 1 -o %s %s", out, path), 0, "%s", err);
    cr_assert_null(strstr(err, "frame 0:"), "%s", err);
    cr_assert_null(strstr(err, "textures so far"), "%s", err);
    free(err);
    cr_assert_eq(reyes(&err, "-v --threads 1 --stats-json %s -o %s %s", js, out, path), 0, "%s",
                 err);
    json_value *v = load_stats(js);
    char want[512];
    snprintf(want, sizeof want, "%s: frame 0: ", path);
    cr_assert_not_null(strstr(err, want), "no \"%s\" in:\n%s", want, err);
    /* the counts of the line are the statistics' */
    snprintf(want, sizeof want, "on 1 thread; %.0f grids, %.0f micropolygons, %.0f samples, %.0f "
             "texture lookups", json_num(json_get(v, "grids"), -1),
             json_num(json_get(v, "micropolygons"), -1), json_num(json_get(v, "samples"), -1),
             json_num(json_get(v, "texture_lookups"), -1));
    cr_assert_not_null(strstr(err, want), "no \"%s\" in:\n%s", want, err);
    snprintf(want, sizeof want, "reading %s", path);
    cr_assert_not_null(strstr(err, want), "%s", err);
    cr_assert_not_null(strstr(err, "textures so far: 1 file opened"), "%s", err);
    cr_assert_null(strstr(err, "render statistics"), "-v alone printed the summary:\n%s", err);
    free(err);
    /* -v -v adds each frame's summary */
    cr_assert_eq(reyes(&err, "-v -v --threads 1 -o %s %s", out, path), 0, "%s", err);
    cr_assert_not_null(strstr(err, "render statistics"), "%s", err);
    free(err);
    json_free(v);
    free(path);
    free(js);
    free(out);
    free(dir);
}

/* Frames written to one -o name without '#' replace each other: said
 * once; with '#', each has its own file and nothing is said.  A Display
 * exrpixeltype that is neither half nor float is said too. */
Test(cli, frames_sharing_one_output_name_are_one_warning)
{
    char *dir = tu_tmpdir("sameout");
    char *path = put(dir, "f.rib", "Format 16 12 1\nFrameBegin 1\nWorldBegin\nWorldEnd\nFrameEnd\n"
                                   "FrameBegin 2\nWorldBegin\nWorldEnd\nFrameEnd\n"
                                   "FrameBegin 3\nWorldBegin\nWorldEnd\nFrameEnd\n");
    char *one = cat(dir, "one.exr"), *each = cat(dir, "f.#.exr");
    char *err = NULL;
    cr_assert_eq(reyes(&err, "-o %s %s", one, path), 0, "%s", err);
    cr_assert_eq(count_substr(err, "has no '#' for the frame number"), 1, "%s", err);
    free(err);
    cr_assert_eq(reyes(&err, "-o %s %s", each, path), 0, "%s", err);
    cr_assert_eq(count_substr(err, "warning"), 0, "%s", err);
    free(err);
    /* every '#' run takes the frame number */
    char *runs = cat(dir, "r.#.x##.exr"), *second = cat(dir, "r.2.x02.exr");
    cr_assert_eq(reyes(&err, "-q -o %s %s", runs, path), 0, "%s", err);
    cr_assert(tu_exists(second), "no %s", second);
    free(err);
    free(runs);
    free(second);
    /* a RIB whose frames name the same Display files: one warning a file */
    char rib[1024] = "Format 16 12 1\n";
    for (int k = 1; k <= 3; k++)
        snprintf(rib + strlen(rib), sizeof rib - strlen(rib),
                 "FrameBegin %d\nDisplay \"%s/b.exr\" \"file\" \"rgba\"\n"
                 "Display \"+%s/n.exr\" \"file\" \"N\"\nWorldBegin\nWorldEnd\nFrameEnd\n",
                 k, dir, dir);
    char *same = put(dir, "fr.rib", rib);
    cr_assert_eq(reyes(&err, "%s", same), 0, "%s", err);
    cr_assert_eq(count_substr(err, "the frame before wrote this file too"), 2, "%s", err);
    cr_assert(strstr(err, "fr.rib:9:") && strstr(err, "fr.rib:10:"), "%s", err);
    free(err);
    free(same);
    char *d = put(dir, "d.rib", "Format 16 12 1\nDisplay \"d.exr\" \"openexr\" \"rgba\" "
                                "\"string exrpixeltype\" [\"double\"]\nWorldBegin\nWorldEnd\n");
    char *dout = cat(dir, "d.exr");
    cr_assert_eq(reyes(&err, "-o %s %s", dout, d), 0, "%s", err);
    cr_assert_not_null(strstr(err, "exrpixeltype \"double\" is not half or float"), "%s", err);
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dout);
    free(d);
    free(one);
    free(each);
    free(path);
    free(dir);
}

/* A Display of a variable no shader wrote (a misspelt mode) is zeros,
 * and said, where known variables are not; two Displays of one file are
 * said; an empty mode is an error. */
Test(cli, display_mistakes_are_said_a_variable_nothing_wrote_two_of_one_file_no_mode)
{
    char *dir = tu_tmpdir("aovnone");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Format 16 12 1\nDisplay \"%s/a.exr\" \"file\" \"rgba\"\n"
             "Display \"+%s/n.exr\" \"file\" \"N\"\nDisplay \"+%s/x.exr\" \"file\" \"nosuchvar\"\n"
             "WorldBegin\nSurface \"constant\"\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-3 -3 2  3 -3 2  3 3 2  -3 3 2]\nWorldEnd\n",
             dir, dir, dir);
    char *path = put(dir, "s.rib", rib);
    char *err = NULL;
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_assert_eq(count_substr(err, "warning"), 1, "%s", err);
    cr_assert_not_null(strstr(err, "s.rib:4: warning: Display mode \"nosuchvar\": no shader wrote it"),
                       "%s", err);
    free(err);
    /* two displays of one file: the later replaces the earlier, said */
    snprintf(rib, sizeof rib, "Format 16 12 1\nDisplay \"%s/a.exr\" \"file\" \"rgba\"\n"
             "Display \"+%s/a.exr\" \"file\" \"N\"\nWorldBegin\nWorldEnd\n", dir, dir);
    char *twice = put(dir, "t.rib", rib);
    cr_assert_eq(reyes(&err, "%s", twice), 0, "%s", err);
    cr_assert_not_null(strstr(err, "t.rib:3: warning: Display \""), "%s", err);
    cr_assert_not_null(strstr(err, "names the file an earlier Display writes"), "%s", err);
    free(err);
    free(twice);
    char *bad = put(dir, "b.rib", "Format 16 12 1\nDisplay \"b.exr\" \"file\" \"\"\n"
                                  "WorldBegin\nWorldEnd\n");
    cr_assert_eq(reyes(&err, "%s", bad), 1, "%s", err);
    cr_assert_not_null(strstr(err, "b.rib:2:1: Display: the image needs a mode"), "%s", err);
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(bad);
    free(path);
    free(dir);
}

Test(cli, render_version_is_the_version)
{
    char *out = NULL, *out2 = NULL;
    cr_assert_eq(tu_run(&out, NULL, "%s render --version", tu_bin("reyes")), 0);
    cr_assert_eq(tu_run(&out2, NULL, "%s --version", tu_bin("reyes")), 0);
    cr_assert_str_eq(out, out2);
    cr_assert(!strncmp(out, "reyes ", 6), "%s", out);
    free(out);
    free(out2);
}

Test(cli, progress_lines_when_not_a_terminal)
{
    char *dir = tu_tmpdir("progress");
    char *path = put(dir, "s.rib", small_scene);
    char *out = cat(dir, "o.exr");
    char *err = NULL;
    int rc = reyes(&err, "--progress -o %s %s", out, path);
    cr_assert_eq(rc, 0, "%s", err);
    /* PRMan-style "R90000 NNN%" lines ending at 100% */
    cr_assert_not_null(strstr(err, "R90000"), "%s", err);
    cr_assert_not_null(strstr(err, "100%"), "%s", err);
    free(err);
    free(out);
    free(path);
    free(dir);
}

/* --- primitive variables ------------------------------------------------------ */

/* Renders rib (which must write DIR/c.exr with mode "Cs", DIR/p.exr with
 * "P" and DIR/a.exr with "rgba") and checks, at every pixel the surface
 * covers entirely, that Cs = 0.25 (P - (0, 0, 5)) + 0.5.  The meshes give
 * each vertex (or face corner) that colour of its own position, and every
 * interpolation rule a class follows is affine-exact where it is the
 * surface's own rule: a vertex variable follows P through the same
 * subdivision, a varying one on polygons the same bilinear map.  Pixel
 * filtering is linear with weights summing to one, so the filtered colour
 * is the same affine map of the filtered position.  Returns the number of
 * pixels checked. */
static long cs_follows_p(const char *dir, const char *name, const char *rib)
{
    char *path = put(dir, name, rib);
    RENDER("-q %s", path);
    char *cp = cat(dir, "c.exr"), *pp = cat(dir, "p.exr"), *ap = cat(dir, "a.exr");
    img c, p, a;
    img_load(&c, cp);
    img_load(&p, pp);
    img_load(&a, ap);
    cr_assert(c.nch == 3 && p.nch == 3 && a.nch == 4, "%s: channels %d %d %d", name, c.nch, p.nch,
              a.nch);
    long n = 0;
    double worst = 0;
    for (int y = 0; y < a.h; y++)
        for (int x = 0; x < a.w; x++) {
            if (at(&a, x, y, 3) < 0.9999f)
                continue;
            n++;
            for (int k = 0; k < 3; k++) {
                double want = 0.25 * (at(&p, x, y, k) - (k == 2 ? 5 : 0)) + 0.5;
                worst = fmax(worst, fabs(at(&c, x, y, k) - want));
            }
        }
    /* float rounding of positions about 5 in size: a few 1e-7, and the
     * renderer's shading interpolation of both */
    cr_expect_leq(worst, 2e-4, "%s: Cs is off 0.25 (P - (0,0,5)) + 0.5 by %g", name, worst);
    free(c.px);
    free(p.px);
    free(a.px);
    free(cp);
    free(pp);
    free(ap);
    free(path);
    return n;
}

/* Appends "x y z" of each point, and then (into cs) 0.25 (P - (0,0,5)) + 0.5. */
static void points_and_colours(const double (*pt)[3], int n, char *P, char *cs, size_t cap)
{
    P[0] = cs[0] = 0;
    for (int i = 0; i < n; i++) {
        size_t lp = strlen(P), lc = strlen(cs);
        snprintf(P + lp, cap - lp, "%.9g %.9g %.9g ", pt[i][0], pt[i][1], pt[i][2]);
        snprintf(cs + lc, cap - lc, "%.9g %.9g %.9g ", 0.25 * pt[i][0] + 0.5, 0.25 * pt[i][1] + 0.5,
                 0.25 * (pt[i][2] - 5) + 0.5);
    }
}

Test(render, primvar_cs_follows_the_surface_in_every_class_and_scheme)
{
    char *dir = tu_tmpdir("pvaffine");
    char head[1024];
    snprintf(head, sizeof head,
             "Display \"%s/a.exr\" \"openexr\" \"rgba\"\nDisplay \"+%s/c.exr\" \"openexr\" \"Cs\"\n"
             "Display \"+%s/p.exr\" \"openexr\" \"P\"\nFormat 80 80 1\nProjection \"perspective\" "
             "\"fov\" 40\nPixelSamples 3 3\nWorldBegin\nSurface \"constant\"\n",
             dir, dir, dir);
    /* a cube turned to show three faces, centred on (0, 0, 5): every
     * vertex extraordinary, so the Catmull-Clark limit takes OpenSubdiv's
     * end caps and their local points */
    double cube[8][3];
    const double ca = cos(0.6), sa = sin(0.6), cb = cos(0.5), sb = sin(0.5);
    for (int i = 0; i < 8; i++) {
        double x = i & 1 ? 1 : -1, y = i & 2 ? 1 : -1, z = i & 4 ? 1 : -1;
        double x1 = ca * x + sa * z, z1 = -sa * x + ca * z; /* about y */
        double y2 = cb * y - sb * z1, z2 = sb * y + cb * z1; /* about x */
        cube[i][0] = x1, cube[i][1] = y2, cube[i][2] = z2 + 5;
    }
    static const char cube_faces[] = "[4 4 4 4 4 4] [0 2 3 1  4 5 7 6  0 1 5 4  2 6 7 3  0 4 6 2  1 3 7 5]";
    /* an octahedron for Loop (valence 4 everywhere, extraordinary: Loop's
     * regular valence is 6), and a flat
     * hexagon facing the camera, one n-gon of six subfaces */
    static const double octa[6][3] = {{1.8, 0, 5}, {-1.8, 0, 5}, {0, 1.8, 5}, {0, -1.8, 5},
                                      {0, 0, 3.2}, {0, 0, 6.8}};
    static const char octa_faces[] = "[3 3 3 3 3 3 3 3] [4 0 2  4 2 1  4 1 3  4 3 0  5 2 0  5 1 2  5 3 1  5 0 3]";
    double hex[6][3];
    for (int i = 0; i < 6; i++)
        hex[i][0] = 1.4 * cos(i * M_PI / 3 + 0.2), hex[i][1] = 1.4 * sin(i * M_PI / 3 + 0.2),
        hex[i][2] = 5 + 0.3 * hex[i][0]; /* tilted, so z varies */
    char P[1024], cs[1024], fv[2048], rib[8192];
    static const struct {
        const char *name, *what;
    } cases[] = {
        {"cube.rib", "catmull-clark vertex"}, {"octa.rib", "loop vertex"},
        {"hexv.rib", "polygon vertex"},       {"hexy.rib", "polygon varying"},
        {"hexf.rib", "polygon facevarying"},
    };
    for (int k = 0; k < 5; k++) {
        if (k == 0) {
            points_and_colours(cube, 8, P, cs, sizeof P);
            snprintf(rib, sizeof rib, "%sSubdivisionMesh \"catmull-clark\" %s [] [] [] [] \"P\" [%s] "
                     "\"vertex color Cs\" [%s]\nWorldEnd\n", head, cube_faces, P, cs);
        } else if (k == 1) {
            points_and_colours(octa, 6, P, cs, sizeof P);
            snprintf(rib, sizeof rib, "%sSubdivisionMesh \"loop\" %s [] [] [] [] \"P\" [%s] "
                     "\"vertex color Cs\" [%s]\nWorldEnd\n", head, octa_faces, P, cs);
        } else {
            points_and_colours(hex, 6, P, cs, sizeof P);
            if (k == 4) {
                /* one value per face corner, starting at the second vertex */
                static const int order[6] = {1, 2, 3, 4, 5, 0};
                double ph[6][3];
                for (int i = 0; i < 6; i++)
                    memcpy(ph[i], hex[order[i]], sizeof ph[i]);
                points_and_colours(ph, 6, fv, cs, sizeof fv);
                snprintf(rib, sizeof rib, "%sPointsPolygons [6] [1 2 3 4 5 0] \"P\" [%s] "
                         "\"facevarying color Cs\" [%s]\nWorldEnd\n", head, P, cs);
            } else {
                /* the face starts at the third vertex, so a vertex value
                 * looked up by face corner instead of by vertex is seen */
                snprintf(rib, sizeof rib, "%sPointsPolygons [6] [2 3 4 5 0 1] \"P\" [%s] "
                         "\"%s color Cs\" [%s]\nWorldEnd\n", head, P, k == 2 ? "vertex" : "varying", cs);
            }
        }
        long n = cs_follows_p(dir, cases[k].name, rib);
        /* each covers a good part of the 80 x 80 frame */
        cr_expect_geq(n, 500, "%s: only %ld pixels fully covered", cases[k].what, n);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* What only the per-face classes can say: two squares side by side share
 * an edge, and their colours jump across it.  Uniform: one colour a face.
 * Facevarying: the left square ramps red from 0 at its left edge to 1 at
 * the shared one, where the right square is blue.  "st" varying runs s
 * and t from 0 to 1 across the frame, so at a pixel centre s = (x + 0.5)
 * / 64 and t = 1 - (y + 0.5) / 32 (a linear function: filtering keeps
 * it, and samples at the strata's centres, not jittered, average to the
 * pixel's centre).  Constant "Os" 0.5 makes the front pair half opaque.
 * Checked away from the frame's edges and the shared edge (the pixel
 * filter reaches 1 pixel). */
Test(render, primvar_uniform_facevarying_st_and_constant_os)
{
    char *dir = tu_tmpdir("pvface");
    char rib[4096];
    snprintf(rib, sizeof rib,
             "Display \"%s/a.exr\" \"openexr\" \"rgba\"\nDisplay \"+%s/s.exr\" \"openexr\" \"s\"\n"
             "Display \"+%s/t.exr\" \"openexr\" \"t\"\nDisplay \"+%s/st.exr\" \"openexr\" \"st\"\n"
             "Format 64 32 1\nScreenWindow -2 2 -1 1\nProjection \"orthographic\"\nPixelSamples 3 3\n"
             "PixelFilter \"box\" 1 1\nHider \"hidden\" \"jitter\" [0]\nWorldBegin\nSurface \"constant\"\n"
             "PointsPolygons [4 4] [0 1 4 3  1 2 5 4] \"P\" [-2 -1 1  0 -1 1  2 -1 1  -2 1 1  0 1 1  2 1 1]\n"
             "  \"uniform color Cs\" [1 0 0  0 0 1] \"st\" [0 0  0.5 0  1 0  0 1  0.5 1  1 1]\n"
             "  \"constant color Os\" [0.5 0.5 0.5]\n"
             "PointsPolygons [4 4] [0 1 4 3  1 2 5 4] \"P\" [-2 -1 2  0 -1 2  2 -1 2  -2 1 2  0 1 2  2 1 2]\n"
             "  \"facevarying color Cs\" [0 0 0  1 0 0  1 0 0  0 0 0   0 0 1  0 0 1  0 0 1  0 0 1]\n"
             "WorldEnd\n",
             dir, dir, dir, dir);
    char *path = put(dir, "f.rib", rib);
    RENDER("-q %s", path);
    static const char *files[4] = {"a.exr", "s.exr", "t.exr", "st.exr"};
    img im[4];
    for (int k = 0; k < 4; k++) {
        img_load_in(&im[k], dir, files[k]);
    }
    /* the front pair, half opaque, over the back pair (ramp, then blue) */
    for (int y = 1; y < 31; y++)
        for (int x = 1; x < 63; x++) {
            if (x == 31 || x == 32)
                continue;
            double xc = -2 + (x + 0.5) / 16, left = x < 32;
            double front[3] = {left, 0, !left};
            double back[3] = {left ? (xc + 2) / 2 : 0, 0, !left};
            for (int c = 0; c < 3; c++) {
                /* premultiplied: 0.5 front + (1 - 0.5) back */
                double want = 0.5 * front[c] + 0.5 * back[c];
                cr_assert_float_eq(at(&im[0], x, y, c), want, 2e-3, "pixel %d %d channel %d: %g, expected %g",
                                   x, y, c, at(&im[0], x, y, c), want);
            }
            cr_assert_float_eq(at(&im[0], x, y, 3), 1, 1e-5, "alpha at %d %d", x, y);
            cr_assert_float_eq(at(&im[1], x, y, 0), (x + 0.5) / 64, 1e-4, "s at %d %d: %g", x, y,
                               at(&im[1], x, y, 0));
            cr_assert_float_eq(at(&im[2], x, y, 0), 1 - (y + 0.5) / 32, 1e-4, "t at %d %d: %g", x, y,
                               at(&im[2], x, y, 0));
            /* "st": the same two, in one display */
            cr_assert_eq(im[3].nch, 2);
            cr_assert_float_eq(at(&im[3], x, y, 0), at(&im[1], x, y, 0), 1e-7, "st.s at %d %d", x, y);
            cr_assert_float_eq(at(&im[3], x, y, 1), at(&im[2], x, y, 0), 1e-7, "st.t at %d %d", x, y);
        }
    for (int k = 0; k < 4; k++)
        free(im[k].px);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Attribute "visibility" "camera" 0 hides an object from the camera, and
 * so here from everything (there are no rays): a red square in front of a
 * green one, hidden, leaves the green one seen whole; the attribute ends
 * with its block. */
Test(render, visibility_camera_0_hides_the_object)
{
    char *dir = tu_tmpdir("vis");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/v.exr\" \"openexr\" \"rgba\"\nFormat 16 16 1\nProjection \"orthographic\"\n"
             "WorldBegin\nSurface \"constant\"\n"
             "AttributeBegin\nAttribute \"visibility\" \"int camera\" [0]\nColor [1 0 0]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-2 -2 1  2 -2 1  2 2 1  -2 2 1]\nAttributeEnd\n"
             "Color [0 1 0]\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-2 -2 2  2 -2 2  2 2 2  -2 2 2]\nWorldEnd\n",
             dir);
    img im;
    render_and_load(dir, "v.rib", rib, "v.exr", &im);
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16; x++) {
            cr_assert_float_eq(at(&im, x, y, 0), 0, 1e-6, "red at %d %d", x, y);
            cr_assert_float_eq(at(&im, x, y, 1), 1, 1e-5, "green at %d %d: %g", x, y, at(&im, x, y, 1));
        }
    free(im.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* "N" on polygons is the shading normal, taken to camera space by the
 * inverse transpose.  A square scaled by (2, 1, 1) with N = (x, y, -1) at
 * each vertex (x, y) of the object: interpolated bilinearly over a
 * rectangle that is affine in position, and in camera space, where x =
 * Px / 2 and normals scale by (1/2, 1, 1), N = (Px / 4, Py, -1).  The N
 * display holds it normalised at the grid's points and interpolated
 * between them: within (h^2 / 8) |n''| of normalising at the pixel centre,
 * for micropolygons h about a pixel (1/16) wide here, a few 1e-4. */
Test(render, primvar_n_on_polygons_is_the_shading_normal)
{
    char *dir = tu_tmpdir("pvn");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/n.exr\" \"openexr\" \"N\"\nFormat 32 32 1\nProjection \"orthographic\"\n"
             "PixelSamples 2 2\nPixelFilter \"box\" 1 1\nHider \"hidden\" \"jitter\" [0]\n"
             "WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\nScale 2 1 1\n"
             "PointsPolygons [4] [0 1 2 3] \"P\" [-0.5 -1 0  0.5 -1 0  0.5 1 0  -0.5 1 0]\n"
             "  \"N\" [-0.5 -1 -1  0.5 -1 -1  0.5 1 -1  -0.5 1 -1]\nWorldEnd\n",
             dir);
    img im;
    render_and_load(dir, "n.rib", rib, "n.exr", &im);
    cr_assert_eq(im.nch, 3);
    for (int y = 0; y < 32; y++)
        for (int x = 0; x < 32; x++) {
            double px = -1 + (x + 0.5) / 16, py = 1 - (y + 0.5) / 16;
            double len = sqrt(px * px / 16 + py * py + 1);
            double want[3] = {px / 4 / len, py / len, -1 / len};
            for (int c = 0; c < 3; c++)
                cr_assert_float_eq(at(&im, x, y, c), want[c], 2e-3, "N at %d %d [%d]: %g, expected %g",
                                   x, y, c, at(&im, x, y, c), want[c]);
        }
    free(im.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The default ScreenWindow spans [-1, 1] on the frame's shorter side
 * (RenderMan specification, Camera options), the frame's aspect being
 * FrameAspectRatio when given and xres * pixel aspect / yres otherwise;
 * an explicit ScreenWindow wins over both. */
Test(render, default_screen_window_follows_the_frame_aspect_ratio)
{
    static const struct {
        int xres, yres;
        float pixel_aspect, frame_aspect;
        float want[4];
    } cases[] = {
        {640, 480, 1, 0, {-4.0f / 3, 4.0f / 3, -1, 1}},
        {480, 640, 1, 0, {-1, 1, -4.0f / 3, 4.0f / 3}},
        {640, 480, 2, 0, {-8.0f / 3, 8.0f / 3, -1, 1}},
        {640, 480, 1, 2, {-2, 2, -1, 1}},
        {640, 480, 1, 0.5f, {-1, 1, -2, 2}},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        ry_options o;
        ry_options_default(&o);
        o.xres = cases[k].xres;
        o.yres = cases[k].yres;
        o.pixel_aspect = cases[k].pixel_aspect;
        o.frame_aspect = cases[k].frame_aspect;
        ry_camera cam;
        ry_err err;
        cr_assert_eq(ry_camera_setup(&cam, &o, &err), 0, "%s", err.msg);
        for (int c = 0; c < 4; c++)
            cr_expect_float_eq(cam.screen[c], cases[k].want[c], 1e-6, "case %zu [%d]: %g, expected %g",
                               k, c, cam.screen[c], cases[k].want[c]);
        o.screen_set = 1;
        float sw[4] = {-3, 1, -0.5f, 2};
        memcpy(o.screen, sw, sizeof sw);
        cr_assert_eq(ry_camera_setup(&cam, &o, &err), 0, "%s", err.msg);
        cr_expect(memcmp(cam.screen, sw, sizeof sw) == 0, "case %zu: ScreenWindow not kept", k);
        ry_options_free(&o);
    }
}

/* A shader's parameters are declared by the shader (as RenderMan reads
 * them from the compiled shader), so the RIB need not declare them: no
 * "not declared" warning for sinedisp's "frequency".  The binding checks
 * the number of values: "Kd" [0.5 0.7] is one value too many for a float
 * and is ignored with a warning saying so, where it used to be taken as
 * 0.5; a name the shader lacks is a warning too. */
Test(render, shader_parameters_are_typed_by_the_shader)
{
    char *dir = tu_tmpdir("sparam");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/s.exr\" \"openexr\" \"rgba\"\nFormat 16 16 1\nWorldBegin\n"
             "Translate 0 0 5\nAttribute \"displacementbound\" \"sphere\" [0.2]\n"
             "Displacement \"sinedisp\" \"frequency\" [4] \"amplitude\" [0.1]\n"
             "Surface \"plastic\" \"Kd\" [0.5 0.7] \"Ks\" [0.5] \"nosuch\" [1]\n"
             "Sphere 1 -1 1 360\nWorldEnd\n",
             dir);
    char *path = put(dir, "s.rib", rib), *err = NULL;
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect(!strstr(err, "not declared"), "%s", err);
    cr_expect(strstr(err, "s.rib:7: warning: shader \"plastic\" parameter \"Kd\" wants a float "
                          "(1 number), got 2 numbers; value ignored"), "%s", err);
    cr_expect(strstr(err, "s.rib:7: warning: shader \"plastic\" has no parameter \"nosuch\""), "%s",
              err);
    cr_expect(!strstr(err, "\"Ks\"") && !strstr(err, "\"frequency\""), "%s", err);
    free(err);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Instances render where their transforms put them, in the colour of the
 * instance: a unit square defined once (before the world, and again
 * inside it under a string handle), drawn red at x = -1 and blue scaled
 * 1.5 at x = 1.  Both land on pixel boundaries (16 pixels a unit), so the
 * red sum is 16 x 16 pixels and the blue 24 x 24, exactly, whatever the
 * samples and the pixel filter (its weights sum to one). */
Test(render, object_instances_are_drawn_with_their_own_transform_and_colour)
{
    char *dir = tu_tmpdir("inst");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/i.exr\" \"openexr\" \"rgba\"\nFormat 64 32 1\nProjection \"orthographic\"\n"
             "ScreenWindow -2 2 -1 1\n"
             "ObjectBegin 1\nPointsPolygons [4] [0 1 2 3] \"P\" [-0.5 -0.5 0  0.5 -0.5 0  0.5 0.5 0  -0.5 0.5 0]\n"
             "ObjectEnd\nWorldBegin\n"
             "ObjectBegin \"sq\"\nObjectInstance 1\nObjectEnd\n"
             "ObjectBegin \"sq\"\nPointsPolygons [4] [0 1 2 3] \"P\" [-0.5 -0.5 0  0.5 -0.5 0  0.5 0.5 0  -0.5 0.5 0]\n"
             "ObjectEnd\nSurface \"constant\"\nTranslate 0 0 5\n"
             "AttributeBegin\nTranslate -1 0 0\nColor [1 0 0]\nObjectInstance 1\nAttributeEnd\n"
             "AttributeBegin\nTranslate 1 0 0\nScale 1.5 1.5 1\nColor [0 0 1]\nObjectInstance \"sq\"\n"
             "AttributeEnd\nWorldEnd\n",
             dir);
    char *path = put(dir, "i.rib", rib), *out = cat(dir, "i.exr"), *err = NULL;
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    /* the first body of "sq" held a nested instance: said, and replaced */
    cr_expect(strstr(err, "inside an object definition is ignored"), "%s", err);
    img im;
    img_load(&im, out);
    double sum[4];
    for (int c = 0; c < 4; c++)
        sum[c] = channel_sum(&im, c);
    cr_expect_float_eq(sum[0], 256, 256e-4, "red covers %g pixels", sum[0]);
    cr_expect_float_eq(sum[1], 0, 1e-6, "green %g", sum[1]);
    cr_expect_float_eq(sum[2], 576, 576e-4, "blue covers %g pixels", sum[2]);
    cr_expect_float_eq(sum[3], 832, 832e-4, "alpha covers %g pixels", sum[3]);
    /* and where: the red square's centre pixel, the blue one's */
    cr_expect_float_eq(at(&im, 16, 16, 0), 1, 1e-5);
    cr_expect_float_eq(at(&im, 48, 16, 2), 1, 1e-5);
    free(im.px);
    free(err);
    free(out);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A general polygon with a hole covers the outer square less the hole: a
 * 3 x 3 square with a 1 x 1 hole, on pixel boundaries (16 pixels a unit),
 * covers 48^2 - 16^2 pixels exactly, whatever the samples and the pixel
 * filter; the hole's centre is empty and the ring is solid.  Before, the
 * hole was dropped and the square drawn whole. */
Test(render, a_general_polygon_with_a_hole_leaves_it_empty)
{
    char *dir = tu_tmpdir("hole");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/h.exr\" \"openexr\" \"rgba\"\nFormat 64 64 1\nProjection \"orthographic\"\n"
             "ScreenWindow -2 2 -2 2\nWorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n"
             "PointsGeneralPolygons [2] [4 4] [0 1 2 3  4 5 6 7] \"P\" [-1.5 -1.5 0  1.5 -1.5 0  "
             "1.5 1.5 0  -1.5 1.5 0  -0.5 -0.5 0  0.5 -0.5 0  0.5 0.5 0  -0.5 0.5 0]\nWorldEnd\n",
             dir);
    img im;
    render_and_load(dir, "h.rib", rib, "h.exr", &im);
    double sum = channel_sum(&im, 3);
    cr_expect_float_eq(sum, 2048, 2048e-4, "alpha covers %g pixels", sum);
    cr_expect_float_eq(at(&im, 32, 32, 3), 0, 1e-6, "the hole's centre");
    cr_expect_float_eq(at(&im, 12, 32, 3), 1, 1e-5, "the ring");
    free(im.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Every variable a Display can show renders on its own, whatever the
 * shader reads: a "dPdu" display with the constant shader (which reads
 * neither derivative) used to crash, the dicer making dPdu without dPdv.
 * A sphere's derivatives are not zero where it is seen. */
Test(render, every_display_variable_renders_alone)
{
    static const char *vars[] = {"N",  "Ng", "P",  "u",  "v",    "s",   "t",
                                 "st", "faceid", "Cs", "Os", "Oi", "dPdu", "dPdv"};
    char *dir = tu_tmpdir("aovalone");
    for (size_t k = 0; k < sizeof vars / sizeof *vars; k++) {
        char rib[1024];
        snprintf(rib, sizeof rib,
                 "Display \"%s/v.exr\" \"openexr\" \"%s\"\nFormat 16 16 1\nWorldBegin\nTranslate 0 0 5\n"
                 "Surface \"constant\"\nSphere 1 -1 1 360\nWorldEnd\n",
                 dir, vars[k]);
        char *path = put(dir, "v.rib", rib), *out = cat(dir, "v.exr"), *err = NULL;
        int rc = reyes(&err, "-q %s", path);
        cr_assert_eq(rc, 0, "%s: exit %d: %s", vars[k], rc, err);
        if (!strncmp(vars[k], "dPd", 3)) {
            img im;
            img_load(&im, out);
            double len = 0;
            for (int c = 0; c < im.nch; c++)
                len += (double)at(&im, 8, 8, c) * at(&im, 8, 8, c);
            cr_expect_gt(len, 1e-6, "%s is zero at the sphere's centre", vars[k]);
            free(im.px);
        }
        free(err);
        free(out);
        free(path);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A Display mode may list several parts, RenderMan's way: "Ci,a,N" is the
 * colour (Ci), alpha and the normal in one file, each channel exactly what
 * the "rgba" and "N" displays of the same frame hold. */
Test(render, a_display_mode_lists_several_parts)
{
    char *dir = tu_tmpdir("modes");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/a.exr\" \"openexr\" \"rgba\"\nDisplay \"+%s/l.exr\" \"openexr\" \"Ci,a,N\"\n"
             "Display \"+%s/n.exr\" \"openexr\" \"N\"\nFormat 24 24 1\nWorldBegin\nTranslate 0 0 5\n"
             "Surface \"plastic\"\nLightSource \"distantlight\" 1\nSphere 1 -1 1 360\nWorldEnd\n",
             dir, dir, dir);
    char *path = put(dir, "m.rib", rib);
    RENDER("-q %s", path);
    img a, l, n;
    char *pa = cat(dir, "a.exr"), *pl = cat(dir, "l.exr"), *pn = cat(dir, "n.exr");
    img_load(&a, pa);
    img_load(&l, pl);
    img_load(&n, pn);
    cr_assert(a.nch == 4 && l.nch == 7 && n.nch == 3, "channels %d %d %d", a.nch, l.nch, n.nch);
    double lit = 0;
    for (int y = 0; y < 24; y++)
        for (int x = 0; x < 24; x++) {
            for (int c = 0; c < 4; c++)
                cr_assert_eq(at(&l, x, y, c), at(&a, x, y, c), "%d %d: channel %d", x, y, c);
            for (int c = 0; c < 3; c++)
                cr_assert_eq(at(&l, x, y, 4 + c), at(&n, x, y, c), "%d %d: N[%d]", x, y, c);
            lit += at(&a, x, y, 0);
        }
    cr_expect_gt(lit, 1, "the sphere is lit");
    free(a.px);
    free(l.px);
    free(n.px);
    free(pa);
    free(pl);
    free(pn);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The quadrics cover their projected areas, from analytic geometry, seen
 * orthographically in a 4 x 4 window: a disk of radius 1 (pi), half of
 * one (pi / 2), a cylinder from the side (2 x 2), a cone from the side (a
 * triangle of base 2 and height 2), a torus from above (the annulus
 * between radii 0.75 and 1.25: pi), a paraboloid along its axis (pi) and
 * from the side (2 times the integral of sqrt z over [0, 1]: 4/3), a
 * hyperboloid of a line from (1, -1, -1) to (1, 1, 1) from the side
 * (radius sqrt(1 + t^2) over t in [-1, 1]: 2 (sqrt 2 + asinh 1)).  Curved
 * edges are antialiased by 4 x 4 samples: within 0.3 %. */
Test(render, quadrics_cover_their_projected_areas)
{
    const struct {
        const char *geom;
        double area;
    } cases[] = {
        {"Disk 0 1 360", M_PI},
        {"Disk 0 1 180", M_PI / 2},
        {"Rotate 90 1 0 0\nCylinder 1 -1 1 360", 4},
        {"Translate 0 1 0\nRotate 90 1 0 0\nCone 2 1 360", 2},
        {"Torus 1 0.25 0 360 360", M_PI},
        {"Paraboloid 1 0 1 360", M_PI},
        {"Translate 0 -0.5 0\nRotate -90 1 0 0\nParaboloid 1 0 1 360", 4.0 / 3},
        {"Rotate 90 1 0 0\nHyperboloid 1 -1 -1 1 1 1 360", 2 * (sqrt(2.0) + asinh(1.0))},
    };
    char *dir = tu_tmpdir("quadrics");
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        char rib[1024];
        snprintf(rib, sizeof rib,
                 "Display \"%s/q.exr\" \"openexr\" \"rgba\"\nFormat 128 128 1\nProjection "
                 "\"orthographic\"\nScreenWindow -2 2 -2 2\nPixelSamples 4 4\nWorldBegin\n"
                 "Surface \"constant\"\nTranslate 0 0 5\n%s\nWorldEnd\n",
                 dir, cases[k].geom);
        img im;
        render_and_load(dir, "q.rib", rib, "q.exr", &im);
        double area = channel_sum(&im, 3) * 16 / (128.0 * 128.0);
        cr_expect_float_eq(area, cases[k].area, 3e-3 * cases[k].area, "%s: covers %g, expected %g",
                           cases[k].geom, area, cases[k].area);
        free(im.px);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A quadric's varying and vertex values sit at the corners of its
 * parameter square, (u, v) = (0, 0), (1, 0), (0, 1), (1, 1), and are
 * bilinear between them.  A disk of radius 1 seen head-on, with s given
 * as [1 0 1 0] and t as [1 1 0 0], shows s = 1 - u and t = 1 - v (not
 * the defaults, u and v), which the disk's own parameterisation (the
 * RenderMan specification's: angle u times 360 degrees from +x, radius
 * 1 - v) gives at every pixel centre: s = 1 - atan2(y, x) / 2 pi and
 * t = r.  Samples at the strata's centres (no jitter) under a 1-pixel box
 * average to the pixel's centre, so the check is tight away from the seam
 * at +x, the centre and the rim.  In a second frame, a sphere's constant
 * "Cs" and a half-turn cylinder's uniform "Os" colour every pixel they
 * cover, and the instanced copy of a sphere keeps its own. */
Test(render, quadric_primvars_are_bilinear_over_the_parameter_square)
{
    char *dir = tu_tmpdir("qpv");
    char rib[4096];
    snprintf(rib, sizeof rib,
             "Display \"%s/a.exr\" \"openexr\" \"rgba\"\nDisplay \"+%s/s.exr\" \"openexr\" \"s\"\n"
             "Display \"+%s/t.exr\" \"openexr\" \"t\"\nFormat 64 64 1\nScreenWindow -1.25 1.25 "
             "-1.25 1.25\nProjection \"orthographic\"\nPixelSamples 3 3\nPixelFilter \"box\" 1 1\n"
             "Hider \"hidden\" \"jitter\" [0]\nWorldBegin\nSurface \"constant\"\n"
             "Translate 0 0 5\nDisk 0 1 360 \"varying float s\" [1 0 1 0] \"vertex float t\" [1 1 0 0]\n"
             "WorldEnd\n",
             dir, dir, dir);
    char *path = put(dir, "d.rib", rib);
    RENDER("-q %s", path);
    static const char *files[3] = {"a.exr", "s.exr", "t.exr"};
    img im[3];
    for (int k = 0; k < 3; k++) {
        img_load_in(&im[k], dir, files[k]);
    }
    int checked = 0;
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            double px = -1.25 + (x + 0.5) * 2.5 / 64, py = 1.25 - (y + 0.5) * 2.5 / 64;
            double r = hypot(px, py), th = atan2(py, px);
            if (r < 0.25 || r > 0.9 || fabs(py) < 0.1 * r + 0.05)
                continue; /* the centre, the rim, the seam (and its mirror) */
            double s = 1 - (th < 0 ? th / (2 * M_PI) + 1 : th / (2 * M_PI)), t = r;
            cr_assert_float_eq(at(&im[0], x, y, 3), 1, 1e-5, "alpha at %d %d", x, y);
            cr_assert_float_eq(at(&im[1], x, y, 0), s, 2e-3, "s at %d %d: %g, expected %g", x, y,
                               at(&im[1], x, y, 0), s);
            cr_assert_float_eq(at(&im[2], x, y, 0), t, 2e-3, "t at %d %d: %g, expected %g", x, y,
                               at(&im[2], x, y, 0), t);
            checked++;
        }
    cr_expect_gt(checked, 1000, "only %d pixels checked", checked);
    for (int k = 0; k < 3; k++)
        free(im[k].px);
    free(path);

    /* constant Cs on a sphere (and on its instance, moved right), uniform
     * Os on a cylinder seen from the side, left: each pixel wholly inside
     * one of them has its colour, and the cylinder's alpha is 0.5 */
    snprintf(rib, sizeof rib,
             "Display \"%s/b.exr\" \"openexr\" \"rgba\"\nFormat 96 32 1\nScreenWindow -3 3 -1 1\n"
             "Projection \"orthographic\"\nPixelSamples 3 3\nWorldBegin\nSurface \"constant\"\n"
             "Translate 0 0 5\nObjectBegin \"ball\"\nSphere 0.9 -0.9 0.9 360 \"constant color Cs\" "
             "[0 1 0]\nObjectEnd\nObjectInstance \"ball\"\nAttributeBegin\nTranslate 2 0 0\n"
             "ObjectInstance \"ball\"\nAttributeEnd\nAttributeBegin\nTranslate -2 0 0\n"
             "Rotate -90 1 0 0\nCylinder 0.9 -0.9 0.9 180 \"uniform color Os\" [0.5 0.5 0.5]\n"
             "AttributeEnd\nWorldEnd\n",
             dir);
    img b;
    render_and_load(dir, "b.rib", rib, "b.exr", &b);
    int n[3] = {0, 0, 0};
    for (int y = 0; y < 32; y++)
        for (int x = 0; x < 96; x++) {
            double px = -3 + (x + 0.5) / 16, py = 1 - (y + 0.5) / 16;
            for (int obj = 0; obj < 3; obj++) {
                double cx = obj == 0 ? -2 : obj == 1 ? 0 : 2;
                int inside = obj == 0 ? fabs(px - cx) < 0.75 && fabs(py) < 0.75
                                      : hypot(px - cx, py) < 0.75;
                if (!inside)
                    continue;
                /* the cylinder: white, half opaque, premultiplied */
                double want[4] = {obj == 0 ? 0.5 : 0, obj == 0 ? 0.5 : 1, obj == 0 ? 0.5 : 0,
                                  obj == 0 ? 0.5 : 1};
                for (int c = 0; c < 4; c++)
                    cr_assert_float_eq(at(&b, x, y, c), want[c], 1e-4,
                                       "object %d, pixel %d %d channel %d: %g, expected %g", obj,
                                       x, y, c, at(&b, x, y, c), want[c]);
                n[obj]++;
            }
        }
    for (int obj = 0; obj < 3; obj++)
        cr_expect_gt(n[obj], 100, "object %d: only %d pixels checked", obj, n[obj]);
    free(b.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A primitive variable named like a parameter of the object's shader sets
 * that parameter for the object (the RenderMan rule), when it has one
 * value for the object: constant, or uniform on an object of one face.
 * Under an ambient light of intensity 1, matte with Kd 0 gives Ci = Cs
 * Ka exactly, so each object's grey is the Ka it ended with: 0.25 from a
 * sphere's constant "Ka", 1 (the Surface request's) on the sphere beside
 * it, 0.5 from a one-face square's uniform "Ka", 1 on a two-face mesh,
 * whose uniform "Ka" takes a value per face and is ignored with a
 * warning, and 0.25 from a polygon with a hole's uniform "Ka" (one value,
 * though the cut repeats it on each triangle).  A name no shader has is a
 * warning naming it. */
Test(render, primitive_variables_set_the_shader_parameters_they_name)
{
    char *dir = tu_tmpdir("pvparam");
    char rib[4096];
    snprintf(rib, sizeof rib,
             "Display \"%s/p.exr\" \"openexr\" \"rgba\"\nFormat 160 32 1\nScreenWindow -4 6 -1 1\n"
             "Projection \"orthographic\"\nPixelSamples 2 2\nWorldBegin\n"
             "LightSource \"ambientlight\" 1 \"intensity\" [1]\n"
             "Surface \"matte\" \"Ka\" [1] \"Kd\" [0]\nTranslate 0 0 5\n"
             "AttributeBegin\nTranslate -3 0 0\nSphere 0.9 -0.9 0.9 360 \"constant float Ka\" [0.25] "
             "\"constant float nosuchparam\" [1]\nAttributeEnd\n"
             "AttributeBegin\nTranslate -1 0 0\nSphere 0.9 -0.9 0.9 360\nAttributeEnd\n"
             "AttributeBegin\nTranslate 1 0 0\nPolygon \"P\" [-0.9 -0.9 0  0.9 -0.9 0  0.9 0.9 0  "
             "-0.9 0.9 0] \"uniform float Ka\" [0.5]\nAttributeEnd\n"
             "AttributeBegin\nTranslate 3 0 0\nPointsPolygons [4 4] [0 1 4 3  1 2 5 4] \"P\" "
             "[-0.9 -0.9 0  0 -0.9 0  0.9 -0.9 0  -0.9 0.9 0  0 0.9 0  0.9 0.9 0] "
             "\"uniform float Ka\" [0.5 0.75]\nAttributeEnd\n"
             "AttributeBegin\nTranslate 5 0 0\nGeneralPolygon [4 4] \"P\" [-0.9 -0.9 0  0.9 -0.9 0  "
             "0.9 0.9 0  -0.9 0.9 0  -0.3 -0.3 0  -0.3 0.3 0  0.3 0.3 0  0.3 -0.3 0] "
             "\"uniform float Ka\" [0.25]\nAttributeEnd\nWorldEnd\n",
             dir);
    char *path = put(dir, "p.rib", rib), *err = NULL;
    int rc = reyes(&err, "%s", path);
    cr_assert_eq(rc, 0, "%s", err);
    cr_expect(strstr(err, "\"nosuchparam\" is not a parameter of the object's shaders"), "%s", err);
    cr_expect(strstr(err, "\"Ka\" is uniform and takes a value per face"), "%s", err);
    free(err);
    char *out = cat(dir, "p.exr");
    img im;
    img_load(&im, out);
    static const double want[5] = {0.25, 1, 0.5, 1, 0.25};
    for (int obj = 0; obj < 5; obj++) {
        /* the object's centre pixel: x = 16 + 32 obj at 16 pixels a unit;
         * the holed polygon's, off its hole */
        int x = obj < 4 ? 16 + 32 * obj : 144 - 10, y = 16;
        for (int c = 0; c < 3; c++)
            cr_expect_float_eq(at(&im, x, y, c), want[obj], 1e-5, "object %d channel %d: %g, expected %g",
                               obj, c, at(&im, x, y, c), want[obj]);
    }
    free(im.px);
    free(out);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Display "Oi" is the nearest surface's output opacity, channel by
 * channel: a square of Opacity [0.2 0.4 0.6] over an opaque one shows
 * its own, not the composite (which would be 1), and the opaque square
 * beside it shows 1; the channels are named Oi.R, Oi.G, Oi.B. */
Test(render, display_oi_is_the_nearest_surfaces_opacity)
{
    char *dir = tu_tmpdir("oi");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/o.exr\" \"openexr\" \"Oi\"\nFormat 32 16 1\nScreenWindow -2 2 -1 1\n"
             "Projection \"orthographic\"\nWorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n"
             "Polygon \"P\" [-2 -1 1  2 -1 1  2 1 1  -2 1 1]\n"
             "AttributeBegin\nOpacity [0.2 0.4 0.6]\n"
             "Polygon \"P\" [-2 -1 0  0 -1 0  0 1 0  -2 1 0]\nAttributeEnd\nWorldEnd\n",
             dir);
    char *path = put(dir, "o.rib", rib), *out = cat(dir, "o.exr");
    RENDER("-q %s", path);
    img im;
    img_load(&im, out);
    cr_assert_eq(im.nch, 3);
    static const double front[3] = {0.2, 0.4, 0.6};
    for (int c = 0; c < 3; c++) {
        cr_expect_float_eq(at(&im, 7, 8, c), front[c], 1e-5, "front, channel %d: %g", c,
                           at(&im, 7, 8, c));
        cr_expect_float_eq(at(&im, 24, 8, c), 1, 1e-5, "back, channel %d: %g", c,
                           at(&im, 24, 8, c));
    }
    char *info = NULL;
    tu_run(&info, NULL, "oiiotool --info -v '%s'", out);
    cr_expect(info && strstr(info, "Oi.R") && strstr(info, "Oi.B"), "%s", info ? info : "");
    free(info);
    free(im.px);
    free(out);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The midpoint depth filter (shadow maps) records halfway between the
 * nearest surface and the one behind it.  Seen orthographically, a
 * sphere's front and back are symmetric about its centre, so every pixel
 * well inside its disc has the centre's depth (its micropolygons' chords
 * keep the symmetry).  A sample on a border two of its grids share is hit
 * by both (their border edges reach a little beyond it), and once took the
 * second hit for the surface behind: 718 pixels came out at the front
 * depth. */
Test(render, midpoint_depth_of_a_sphere_is_its_centre)
{
    char *dir = tu_tmpdir("midpoint");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Display \"%s/m.exr\" \"openexr\" \"z\"\nFormat 600 600 1\n"
             "ScreenWindow -1.2 1.2 -1.2 1.2\nProjection \"orthographic\"\nPixelSamples 1 1\n"
             "PixelFilter \"box\" 1 1\nShadingRate 4\nHider \"hidden\" \"depthfilter\" \"midpoint\"\n"
             "Translate 0 0 5\nWorldBegin\nSurface \"constant\"\nSphere 1 -1 1 360\nWorldEnd\n",
             dir);
    char *path = put(dir, "m.rib", rib), *err = NULL, *out = cat(dir, "m.exr");
    cr_assert_eq(reyes(&err, "--no-jitter %s", path), 0, "%s", err);
    free(err);
    img im;
    img_load(&im, out);
    int inside = 0, off = 0;
    for (int y = 0; y < 600; y++)
        for (int x = 0; x < 600; x++) {
            double px = -1.2 + (x + 0.5) * 2.4 / 600, py = 1.2 - (y + 0.5) * 2.4 / 600;
            if (hypot(px, py) >= 0.95)
                continue;
            inside++;
            off += fabs(at(&im, x, y, 0) - 5) > 1e-3;
        }
    cr_expect_gt(inside, 170000);
    cr_expect_eq(off, 0, "%d of %d pixels are not at the centre's depth", off, inside);
    free(im.px);
    free(out);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A small sphere diced coarsely is a coarse polyhedron, not nothing.  Its
 * projected disc has area pi r^2 in pixels; the coarsest lattice of a
 * full sweep that still has area (4 points around the equator, the poles
 * and the equator in v) covers 2/pi of it.  The dicer used to halve the
 * rate from pole to pole down to a single row whose points all lie at
 * the poles: a sphere 13 pixels across vanished at ShadingRate 64, and
 * one 1.8 pixels across at ShadingRate 1. */
Test(render, a_small_sphere_diced_coarsely_still_covers_its_disc)
{
    char *dir = tu_tmpdir("smallsphere");
    static const struct {
        double r, d;
        int sr;
    } cases[] = {{0.05, 2.5, 64}, {0.05, 2.5, 16}, {0.05, 2.5, 1}, {0.0083, 3, 1}};
    for (int k = 0; k < 4; k++) {
        char rib[1024];
        snprintf(rib, sizeof rib,
                 "Display \"%s/s.exr\" \"openexr\" \"rgba\"\nFormat 240 240 1\nPixelSamples 8 8\n"
                 "PixelFilter \"box\" 1 1\nShadingRate %d\nProjection \"perspective\" \"fov\" [40]\n"
                 "Translate 0 0 %g\nWorldBegin\nSurface \"constant\"\nSphere %g %g %g 360\n"
                 "WorldEnd\n",
                 dir, cases[k].sr, cases[k].d, cases[k].r, -cases[k].r, cases[k].r);
        img im;
        render_and_load(dir, "s.rib", rib, "s.exr", &im);
        /* the disc of the sphere's silhouette, radius r / sqrt(d^2 - r^2) in
         * units of tan(fov / 2) = 120 pixels */
        double r = cases[k].r, d = cases[k].d;
        double rpx = 120 / tan(20 * M_PI / 180) * r / sqrt(d * d - r * r);
        double disc = M_PI * rpx * rpx, covered = channel_sum(&im, 3);
        cr_expect_geq(covered, 2 / M_PI * disc * 0.97, "case %d: covers %g pixels of its %g", k,
                      covered, disc);
        cr_expect_leq(covered, disc * 1.03, "case %d: covers %g pixels of its %g", k, covered, disc);
        free(im.px);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Where a quadric's sweep stands still (a disk's centre, a sphere's
 * pole) dPdu is zero and its lattice row collapses to one point; the
 * normal there must still be the surface's.  Undisplaced: a disk facing
 * the camera under matte lit along the view is 1 at every pixel it
 * covers, and its N is (0, 0, 1), even diced coarsely (ShadingRate 16)
 * so the centre's micropolygons are large.  Displaced: a unit sphere
 * pushed out by 0.5 everywhere (ptexdisp of a constant texture) is a
 * sphere of radius 1.5; seen pole-on, its depth (the average of the
 * pixel's samples, at their strata's centres) and N at each pixel are
 * that sphere's, the pole included (its normal used to point inward). */
Test(render, quadric_poles_and_centres_have_the_surfaces_normal)
{
    char *dir = tu_tmpdir("qpole");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/d.exr\" \"openexr\" \"rgba\"\nDisplay \"+%s/dN.exr\" \"openexr\" \"N\"\n"
             "Format 64 64 1\nScreenWindow -1.25 1.25 -1.25 1.25\nProjection \"orthographic\"\n"
             "ShadingRate 16\nWorldBegin\nLightSource \"distantlight\" 1 \"from\" [0 0 0] \"to\" [0 0 1]\n"
             "Surface \"matte\" \"Ka\" [0]\nTranslate 0 0 5\nDisk 0 1 360\nWorldEnd\n",
             dir, dir);
    img d, dn;
    render_and_load(dir, "d.rib", rib, "d.exr", &d);
    img_load_in(&dn, dir, "dN.exr");
    int n = 0;
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            if (hypot(-1.25 + (x + 0.5) / 25.6, 1.25 - (y + 0.5) / 25.6) > 0.95)
                continue;
            cr_assert_float_eq(at(&d, x, y, 0), 1, 1e-4, "disk at %d %d: %g", x, y, at(&d, x, y, 0));
            /* the disk's own normal, +z (RenderMan's), away from the camera */
            cr_assert_float_eq(at(&dn, x, y, 2), 1, 1e-4, "disk N.z at %d %d: %g", x, y,
                               at(&dn, x, y, 2));
            n++;
        }
    cr_expect_gt(n, 1500); /* of pi 0.95^2 25.6^2 = 1863 */
    free(d.px);
    free(dn.px);

    char quad[256], tex[256];
    snprintf(quad, sizeof quad, "%s/quad.obj", dir);
    snprintf(tex, sizeof tex, "%s/one.ptx", dir);
    static const char quad_obj[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    cr_assert_eq(tu_write_file(quad, quad_obj, strlen(quad_obj)), 0);
    char *err = NULL;
    int rc = tu_run(NULL, &err, "%s bake -q %s --pattern constant --channels 1 --color 1 -o %s",
                    tu_bin("reyes"), quad, tex);
    cr_assert_eq(rc, 0, "bake: %s", err);
    free(err);
    snprintf(rib, sizeof rib,
             "Display \"%s/s.exr\" \"openexr\" \"z\"\nDisplay \"+%s/sN.exr\" \"openexr\" \"N\"\n"
             "Format 64 64 1\nScreenWindow -1.6 1.6 -1.6 1.6\nProjection \"orthographic\"\n"
             "ShadingRate 4\nPixelFilter \"box\" 1 1\n"
             "Hider \"hidden\" \"jitter\" [0] \"depthfilter\" \"average\"\nWorldBegin\n"
             "Surface \"constant\"\nAttribute \"displacementbound\" \"float sphere\" [0.6]\n"
             "Displacement \"ptexdisp\" \"string mapname\" [\"%s\"] \"float scale\" [0.5]\n"
             "Translate 0 0 5\nRotate 180 1 0 0\nSphere 1 -1 1 360\nWorldEnd\n",
             dir, dir, tex);
    img s, sn;
    render_and_load(dir, "s.rib", rib, "s.exr", &s);
    img_load_in(&sn, dir, "sN.exr");
    n = 0;
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            double px = -1.6 + (x + 0.5) / 20, py = 1.6 - (y + 0.5) / 20, r = hypot(px, py);
            if (r > 0.9) /* nearer the rim, depth is too steep for a pixel's average */
                continue;
            double h = sqrt(1.5 * 1.5 - r * r);
            /* micropolygons are flat: diced for the unit sphere, then grown
             * 1.5 times, ShadingRate 4 makes them up to ~0.2 long near the
             * rim, whose chords sit up to 0.2^2 / (8 1.5) = 0.0033 inside */
            cr_assert_float_eq(at(&s, x, y, 0), 5 - h, 4e-3, "depth at %d %d: %g, expected %g", x,
                               y, at(&s, x, y, 0), 5 - h);
            /* around the pole, the outward normal of the radius-1.5 sphere,
             * toward the camera, to within the one-sided differences the
             * pole's row and the grids' borders take: off by up to half a
             * micropolygon's turn, 0.2 / (2 1.5) */
            double want[3] = {px / 1.5, py / 1.5, -h / 1.5};
            for (int c = 0; c < 3 && r < 0.3; c++)
                cr_assert_float_eq(at(&sn, x, y, c), want[c], 7e-2,
                                   "N at %d %d channel %d: %g, expected %g", x, y, c,
                                   at(&sn, x, y, c), want[c]);
            n++;
        }
    cr_expect_gt(n, 800); /* of pi 0.9^2 20^2 = 1018 */
    free(s.px);
    free(sn.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* What a format cannot hold is said before the frame renders: a PNG of
 * more than 4 channels is an error naming the Display (nothing is
 * written, not even the frame's other displays); a JPEG keeps 3 channels
 * and says which; an integer TIFF of colour and variables says it clamps
 * them.  Asking for more variables than the frame buffer holds is an
 * error naming the limit, whether one Display lists them or many do. */
Test(failure, what_an_image_format_cannot_hold_is_said_before_rendering)
{
    char *dir = tu_tmpdir("fmtchan");
    char rib[8192];
    snprintf(rib, sizeof rib,
             "Format 8 8 1\nDisplay \"%s/a.exr\" \"file\" \"rgba\"\n"
             "Display \"+%s/p.png\" \"file\" \"rgba,N\"\nWorldBegin\nTranslate 0 0 5\n"
             "Sphere 1 -1 1 360\nWorldEnd\n",
             dir, dir);
    char *path = put(dir, "p.rib", rib), *err = NULL;
    cr_expect_neq(reyes(&err, "%s", path), 0);
    cr_expect(strstr(err, "p.rib:3: Display \"") && strstr(err, "PNG holds at most 4"), "%s", err);
    free(err);
    char *a = cat(dir, "a.exr");
    cr_expect_neq(access(a, F_OK), 0, "the frame rendered and wrote %s", a);
    free(a);
    free(path);

    snprintf(rib, sizeof rib,
             "Format 8 8 1\nDisplay \"%s/j.jpg\" \"file\" \"rgba\"\n"
             "Display \"+%s/t.tif\" \"file\" \"rgba,N\"\nWorldBegin\nTranslate 0 0 5\n"
             "Sphere 1 -1 1 360\nWorldEnd\n",
             dir, dir);
    path = put(dir, "j.rib", rib);
    cr_expect_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect(strstr(err, "JPEG holds 3: only the first three (R G B)"), "%s", err);
    cr_expect(strstr(err, "t.tif: warning: its variables (N, ...) are quantized as colour is"),
              "%s", err);
    free(err);
    free(path);

    /* 33 shader outputs, in one Display's list and in 33 Displays */
    for (int many = 0; many < 2; many++) {
        int n = snprintf(rib, sizeof rib, "Format 8 8 1\nDisplay \"%s/m.exr\" \"file\" \"%s", dir,
                         many ? "rgba\"\n" : "rgba");
        for (int k = 0; k < 33; k++)
            n += many ? snprintf(rib + n, sizeof rib - (size_t)n,
                                 "Display \"+%s/v%d.exr\" \"file\" \"float v%d\"\n", dir, k, k)
                      : snprintf(rib + n, sizeof rib - (size_t)n, ",float v%d", k);
        snprintf(rib + n, sizeof rib - (size_t)n, "%sWorldBegin\nTranslate 0 0 5\n"
                 "Sphere 1 -1 1 360\nWorldEnd\n", many ? "" : "\"\n");
        path = put(dir, "m.rib", rib);
        cr_expect_neq(reyes(&err, "%s", path), 0, "%s", rib);
        cr_expect(strstr(err, "\"float v32\" is one output variable too many") &&
                  strstr(err, "may ask for 32"), "%d: %s", many, err);
        free(err);
        free(path);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A Display's own "quantize" [zero one min max] and "dither", as PRMan
 * and RenderMan for Maya write them, override Quantize for that file: a
 * full-frame grey of 0.5 is 500 of 65535 in every pixel of a display
 * quantized [0 1000 0 1000] without dither (a 16-bit TIFF), exactly 0.5
 * in one quantized [0 0 0 0] (float), and the frame's own Quantize
 * (8 bits, dithered: 127 or 128) elsewhere.  A malformed one is dropped
 * with a warning. */
Test(render, display_quantize_and_dither_override_quantize)
{
    char *dir = tu_tmpdir("dquant");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Format 16 16 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\n"
             "Display \"%s/q8.tif\" \"tiff\" \"rgba\"\n"
             "Display \"+%s/q16.tif\" \"tiff\" \"rgba\" \"float[4] quantize\" [0 1000 0 1000] "
             "\"float dither\" [0]\n"
             "Display \"+%s/qf.tif\" \"tiff\" \"rgba\" \"quantize\" [0 0 0 0]\n"
             "Display \"+%s/qb.tif\" \"tiff\" \"rgba\" \"quantize\" [0 -1 2 3]\n"
             "WorldBegin\nSurface \"constant\"\nColor [0.5 0.5 0.5]\nTranslate 0 0 5\n"
             "Polygon \"P\" [-2 -2 0  2 -2 0  2 2 0  -2 2 0]\nWorldEnd\n",
             dir, dir, dir, dir);
    char *path = put(dir, "q.rib", rib), *err = NULL;
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect(strstr(err, "q.rib:7: warning: Display \"quantize\" wants 4 numbers"), "%s", err);
    free(err);
    static const char *files[] = {"q8.tif", "q16.tif", "qf.tif", "qb.tif"};
    for (int k = 0; k < 4; k++) {
        char *p = cat(dir, files[k]);
        img im;
        img_load(&im, p);
        for (int y = 0; y < 16; y++)
            for (int x = 0; x < 16; x++) {
                float v = at(&im, x, y, 0);
                if (k == 1)
                    cr_assert_float_eq(v * 65535, 500, 1e-3, "%s at %d %d: %g", files[k], x, y, v * 65535);
                else if (k == 2)
                    cr_assert_float_eq(v, 0.5f, 1e-6, "%s at %d %d: %g", files[k], x, y, v);
                else
                    cr_assert(fabsf(v * 255 - 127) < 1e-3 || fabsf(v * 255 - 128) < 1e-3,
                              "%s at %d %d: %g", files[k], x, y, v * 255);
            }
        free(im.px);
        free(p);
    }
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Format's pixel aspect ratio is written into the image's header (EXR
 * through OpenEXRCore, TIFF through OpenImageIO), so a viewer shows the
 * frame in its shape. */
Test(render, the_pixel_aspect_ratio_reaches_the_image_header)
{
    char *dir = tu_tmpdir("paspect");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Display \"%s/p.exr\" \"file\" \"rgba\"\nDisplay \"+%s/p.tif\" \"file\" \"rgba\"\n"
             "Format 16 8 2\nWorldBegin\nTranslate 0 0 5\nSphere 1 -1 1 360\nWorldEnd\n",
             dir, dir);
    char *path = put(dir, "p.rib", rib);
    RENDER("-q %s", path);
    static const char *files[] = {"p.exr", "p.tif"};
    for (int k = 0; k < 2; k++) {
        char *info = NULL, *p = cat(dir, files[k]);
        tu_run(&info, NULL, "oiiotool --info -v '%s'", p);
        cr_expect(info && strstr(info, "PixelAspectRatio: 2"), "%s: %s", files[k], info ? info : "");
        free(info);
        free(p);
    }
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* JPEG holds 8 bits: a 16-bit Quantize is written rescaled to 255, with
 * a warning (it used to be clamped, so a grey of 0.5 came out white),
 * and a float display ("N") is written as 8 bits with a warning that
 * says so (it used to promise 16).  A string parameter given two strings
 * is a warning, not its first string taken in silence. */
Test(failure, jpeg_is_8_bits_whatever_the_quantization)
{
    char *dir = tu_tmpdir("jpeg8");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Display \"%s/g.jpg\" \"file\" \"rgb\"\nDisplay \"+%s/n.jpg\" \"file\" \"N\"\n"
             "Quantize \"rgba\" 65535 0 65535 0.5\nFormat 16 16 1\nScreenWindow -1 1 -1 1\n"
             "Projection \"orthographic\"\nWorldBegin\n"
             "Surface \"constant\"\n"
             "Color [0.5 0.5 0.5]\nTranslate 0 0 5\nPolygon \"P\" [-2 -2 0  2 -2 0  2 2 0  -2 2 0]\n"
             "WorldEnd\n",
             dir, dir);
    char *path = put(dir, "g.rib", rib), *err = NULL;
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect(strstr(err, "g.jpg: warning: JPEG files hold 8-bit integers only; the quantization "
                          "to 65535 is written scaled to 255"), "%s", err);
    cr_expect(strstr(err, "n.jpg: warning: JPEG files hold 8-bit integers only; writing them"),
              "%s", err);
    free(err);
    char *p = cat(dir, "g.jpg");
    img im;
    img_load(&im, p);
    /* 0.5 of 255, dithered by half a step, and JPEG's own loss */
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16; x++)
            cr_assert_float_eq(at(&im, x, y, 0) * 255, 127.5, 2, "at %d %d: %g", x, y,
                               at(&im, x, y, 0) * 255);
    free(im.px);
    free(p);
    free(path);

    /* the two strings: a shader binding is made in a render */
    snprintf(rib, sizeof rib,
             "Display \"%s/s.exr\" \"file\" \"rgba\"\nFormat 8 8 1\nWorldBegin\n"
             "Surface \"ptexcolor\" \"string mapname\" [\"a.ptx\" \"b.ptx\"]\nTranslate 0 0 5\n"
             "Sphere 1 -1 1 360\nWorldEnd\n",
             dir);
    path = put(dir, "s.rib", rib);
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect(strstr(err, "parameter \"mapname\" wants a string (1 string), got 2 strings"), "%s",
              err);
    free(err);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The frame buffer holds 32 variables: with 31 shader outputs ahead of
 * it, a P display is still the very P of a frame that asks for P alone,
 * in an EXR of 100 channels (rgba and 96 floats). */
Test(render, the_32nd_variable_is_written_like_the_first)
{
    char *dir = tu_tmpdir("aov32");
    char rib[8192];
    int n = snprintf(rib, sizeof rib, "Format 16 16 1\nDisplay \"%s/all.exr\" \"openexr\" \"rgba",
                     dir);
    for (int k = 0; k < 31; k++)
        n += snprintf(rib + n, sizeof rib - (size_t)n, ",color c%d", k);
    n += snprintf(rib + n, sizeof rib - (size_t)n, ",P\"\nDisplay \"+%s/p.exr\" \"openexr\" \"P\"\n",
                  dir);
    snprintf(rib + n, sizeof rib - (size_t)n,
             "WorldBegin\nTranslate 0 0 5\nSphere 1 -1 1 360\nWorldEnd\n");
    char *path = put(dir, "a.rib", rib);
    RENDER("-q %s", path);
    img all, p;
    char *fa = cat(dir, "all.exr"), *fp = cat(dir, "p.exr");
    img_load(&all, fa);
    img_load(&p, fp);
    cr_assert_eq(all.nch, 100);
    /* EXR sorts channels by name: find P.x, P.y, P.z among them */
    char *info = NULL;
    tu_run(&info, NULL, "oiiotool --info -v '%s'", fa);
    cr_assert(info && strstr(info, "P.x"), "%s", info ? info : "");
    free(info);
    /* channel order as read: the renderer's interleaving is lost, so
     * compare the P display with every triple of all.exr: one matches */
    int match = -1;
    for (int c = 0; c + 3 <= all.nch && match < 0; c++) {
        int same = 1;
        double mag = 0;
        for (int i = 0; i < 16 * 16 && same; i++)
            for (int k = 0; k < 3; k++) {
                float a = all.px[(size_t)i * all.nch + c + k], b = p.px[(size_t)i * 3 + k];
                same &= a == b;
                mag += fabsf(b);
            }
        if (same && mag > 0)
            match = c;
    }
    cr_expect_geq(match, 0, "no three channels of all.exr hold the P display's values");
    free(all.px);
    free(p.px);
    free(fa);
    free(fp);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The crack tests: a red object (`inside`, a RIB fragment) inside a
 * closed blue surface (`surface`), Surface "constant", 240 x 240 at 8 x 8
 * samples with a box filter, fov 40 from `dist` along z after the
 * requests `view`, at ShadingRate `sr`.  Returns the pixels where red
 * shows through the surface; *covered is the blue channel's sum (the
 * surface is there). */
static int red_through(const char *dir, int sr, double dist, const char *view, const char *inside,
                       const char *surface, double *covered)
{
    size_t n = strlen(view) + strlen(inside) + strlen(surface) + 1024;
    char *rib = malloc(n);
    cr_assert(rib);
    snprintf(rib, n,
             "Display \"%s/c.exr\" \"openexr\" \"rgba\"\nFormat 240 240 1\nPixelSamples 8 8\n"
             "PixelFilter \"box\" 1 1\nShadingRate %d\nProjection \"perspective\" \"fov\" [40]\n"
             "Translate 0 0 %g\n%s\nWorldBegin\nSurface \"constant\"\nSides 2\n"
             "AttributeBegin\nColor [1 0 0]\n%s\nAttributeEnd\nColor [0 0 1]\n%s\nWorldEnd\n",
             dir, sr, dist, view, inside, surface);
    img im;
    render_and_load(dir, "c.rib", rib, "c.exr", &im);
    free(rib);
    int red = 0;
    for (long i = 0; i < (long)im.w * im.h; i++)
        red += im.px[(size_t)i * im.nch] > 0;
    *covered = channel_sum(&im, 2);
    free(im.px);
    return red;
}

/* Neighbouring faces of a subdivision surface are diced at their own
 * rates, so one side of a shared edge may have more points than the
 * other; the finer side's extra points are moved onto the coarser side's
 * edge, across faces as within one.  A thin red torus lies inside the
 * tube of OpenSubdiv's closed catmark_torus (a ring of radius 0.88 in
 * y = 0; the cage's tube is 0.3 across), so any red pixel is a crack.
 * Coarse dicing (ShadingRate 16) makes the rates differ most; before the
 * faces were stitched, two of these views showed 8 to 45 red pixels. */
Test(render, a_closed_subdivision_surface_has_no_cracks_between_faces)
{
    char *dir = tu_tmpdir("cracks");
    static const char *views[] = {"Rotate 50 1 0 0\nRotate 40 0 1 0", "Rotate 80 1 0 0",
                                  "Rotate 20 0 1 0\nRotate 65 1 0 0"};
    char torus[1200];
    snprintf(torus, sizeof torus, "ReadArchive \"%s\"", tu_shared("meshes/catmark_torus.obj"));
    for (int k = 0; k < 3; k++)
        for (int sr = 4; sr <= 16; sr *= 4) {
            double covered;
            int red = red_through(dir, sr, 5, views[k],
                                  "Rotate 90 1 0 0\nTorus 0.88 0.03 0 360 360", torus, &covered);
            cr_expect_eq(red, 0, "view %d, ShadingRate %d: %d pixels show the torus inside", k, sr,
                         red);
            cr_expect_gt(covered, 1000, "view %d: the surface is not there", k);
        }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The same across the edges between a quad and an n-gon's subfaces,
 * where one quad edge meets two half edges: a closed pentagonal prism
 * (Catmull-Clark; its pentagons are five subfaces each) around a red
 * sphere, diced coarsely.  Each of these views showed red before. */
Test(render, no_cracks_between_quads_and_an_ngons_subfaces)
{
    char *dir = tu_tmpdir("ngoncracks");
    char P[512] = "", faces[256] = "", prism[1024];
    int n = 0;
    for (int z = -1; z <= 1; z += 2)
        for (int k = 0; k < 5; k++)
            n += snprintf(P + n, sizeof P - (size_t)n, "%g %g %d ", cos(2 * M_PI * k / 5),
                          sin(2 * M_PI * k / 5), z);
    /* the bottom reversed so both caps face out, then the sides */
    n = snprintf(faces, sizeof faces, "4 3 2 1 0  5 6 7 8 9 ");
    for (int k = 0; k < 5; k++)
        n += snprintf(faces + n, sizeof faces - (size_t)n, " %d %d %d %d", k, (k + 1) % 5,
                      5 + (k + 1) % 5, 5 + k);
    snprintf(prism, sizeof prism,
             "SubdivisionMesh \"catmull-clark\" [5 5 4 4 4 4 4] [%s] [] [] [] [] \"P\" [%s]", faces,
             P);
    static const struct {
        int sr;
        const char *view;
    } cases[] = {{16, "Rotate 50 1 0 0"}, {64, "Rotate 50 1 0 0"}, {16, "Rotate 80 1 0 0"}};
    for (int k = 0; k < 3; k++) {
        double covered;
        int red = red_through(dir, cases[k].sr, 5, cases[k].view, "Sphere 0.5 -0.5 0.5 360", prism,
                              &covered);
        cr_expect_eq(red, 0, "case %d: %d pixels show the sphere inside", k, red);
        cr_expect_gt(covered, 1000, "case %d: the prism is not there", k);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* The same on a Loop surface, whose triangles are diced as three quads
 * each: between a triangle's quads and across its edges, where the first
 * half of one side meets the second half of the other.  A closed
 * octahedron around a red sphere; each case showed 2 to 17 red pixels
 * before the triangles were stitched. */
Test(render, no_cracks_on_a_loop_subdivision_surface)
{
    char *dir = tu_tmpdir("loopcracks");
    static const struct {
        float dist;
        int sr;
        const char *view;
    } cases[] = {{4, 16, "Rotate 20 0 1 0\nRotate 65 1 0 0"},
                 {4, 64, "Rotate 20 0 1 0\nRotate 65 1 0 0"},
                 {2.5f, 64, "Rotate 20 0 1 0\nRotate 65 1 0 0"},
                 {2.5f, 4, "Rotate 80 1 0 0"}};
    static const char octahedron[] =
        "SubdivisionMesh \"loop\" [3 3 3 3 3 3 3 3]\n"
        "[0 2 4  2 1 4  1 3 4  3 0 4  2 0 5  1 2 5  3 1 5  0 3 5] [] [] [] []\n"
        "\"P\" [1 0 0  -1 0 0  0 1 0  0 -1 0  0 0 1  0 0 -1]";
    for (int k = 0; k < 4; k++) {
        double covered;
        int red = red_through(dir, cases[k].sr, cases[k].dist, cases[k].view,
                              "Sphere 0.3 -0.3 0.3 360", octahedron, &covered);
        cr_expect_eq(red, 0, "case %d: %d pixels show the sphere inside", k, red);
        cr_expect_gt(covered, 1000, "case %d: the octahedron is not there", k);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Stitching moves the points of the finer side of an edge onto the
 * coarser side's chords, never a grid's corners; where a neighbour's
 * corner fell inside one of a grid's segments it stayed off that chord.
 * Diced coarsely (ShadingRate 64), close up, OpenSubdiv's smoothtris0
 * (triangles, so every face is three subfaces) showed its red copy,
 * scaled by 0.97 inside it, through a sliver of 24 pixels near the
 * frame's corner.  Grids now dice finer along an edge until their
 * neighbours' corners are lattice points.  ShadingRate 1 is the control:
 * the copy is inside the surface in this view. */
Test(render, no_crack_where_a_neighbours_grid_corner_meets_a_coarser_edge)
{
    char *dir = tu_tmpdir("cornercrack");
    char mesh[1200], copy[1300];
    snprintf(mesh, sizeof mesh, "ReadArchive \"%s\"", tu_shared("meshes/catmark_smoothtris0.obj"));
    snprintf(copy, sizeof copy, "Scale 0.97 0.97 0.97\n%s", mesh);
    for (int sr = 1; sr <= 64; sr *= 64) {
        double covered;
        int red = red_through(dir, sr, 2.5, "Rotate 10 0 0 1\nRotate 200 0 1 0\nRotate -60 1 0 0",
                              copy, mesh, &covered);
        cr_expect_eq(red, 0, "ShadingRate %d: %d pixels show the copy inside", sr, red);
        cr_expect_gt(covered, 40000, "ShadingRate %d: the surface is not there", sr);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* Grids meet along edges whose points each grid evaluates itself, equal
 * only to rounding (and a stitched point is on its neighbour's chord only
 * to rounding), so a sample can fall between two opaque grids.  Each of
 * these closed surfaces showed its red inside through one sample of one
 * pixel: OpenSubdiv's cube at ShadingRate 1, smoothtris0 at 16, a Loop
 * icosahedron at 1, and a cube under sinedisp at 4. */
Test(render, no_pinholes_between_opaque_grids)
{
    char *dir = tu_tmpdir("pinholes");
    char icosa[1024], cube[512];
    static const float ico[12][3] = {{-0.525731f, 0.850651f, 0}, {0.525731f, 0.850651f, 0},
        {-0.525731f, -0.850651f, 0}, {0.525731f, -0.850651f, 0}, {0, -0.525731f, 0.850651f},
        {0, 0.525731f, 0.850651f}, {0, -0.525731f, -0.850651f}, {0, 0.525731f, -0.850651f},
        {0.850651f, 0, -0.525731f}, {0.850651f, 0, 0.525731f}, {-0.850651f, 0, -0.525731f},
        {-0.850651f, 0, 0.525731f}};
    int n = snprintf(icosa, sizeof icosa, "SubdivisionMesh \"loop\" [");
    for (int k = 0; k < 20; k++)
        n += snprintf(icosa + n, sizeof icosa - (size_t)n, "3 ");
    n += snprintf(icosa + n, sizeof icosa - (size_t)n,
                  "] [0 11 5  0 5 1  0 1 7  0 7 10  0 10 11  1 5 9  5 11 4  11 10 2  10 7 6  "
                  "7 1 8  3 9 4  3 4 2  3 2 6  3 6 8  3 8 9  4 9 5  2 4 11  6 2 10  8 6 7  "
                  "9 8 1] [] [] [] [] \"P\" [");
    for (int k = 0; k < 12; k++)
        n += snprintf(icosa + n, sizeof icosa - (size_t)n, "%g %g %g ", ico[k][0], ico[k][1],
                      ico[k][2]);
    snprintf(icosa + n, sizeof icosa - (size_t)n, "]");
    snprintf(cube, sizeof cube,
             "Attribute \"displacementbound\" \"sphere\" [0.04]\n"
             "Displacement \"sinedisp\" \"float amplitude\" [0.03] \"float frequency\" [4]\n"
             "SubdivisionMesh \"catmull-clark\" [4 4 4 4 4 4] [0 1 3 2  2 3 5 4  4 5 7 6  6 7 1 0  "
             "1 7 5 3  6 0 2 4] [] [] [] [] \"P\" [-1 -1 1  1 -1 1  -1 1 1  1 1 1  -1 1 -1  1 1 -1  "
             "-1 -1 -1  1 -1 -1]");
    char cube_obj[1200], tris_obj[1200];
    snprintf(cube_obj, sizeof cube_obj, "Scale 0.707107 0.707107 0.707107\nReadArchive \"%s\"",
             tu_shared("meshes/catmark_cube.obj"));
    snprintf(tris_obj, sizeof tris_obj, "ReadArchive \"%s\"",
             tu_shared("meshes/catmark_smoothtris0.obj"));
    static const char *rot_d = "Rotate -35 1 0 0\nRotate 135 0 1 0";
    static const char *rot_e = "Rotate 10 0 0 1\nRotate 200 0 1 0\nRotate -60 1 0 0";
    const struct {
        double dist;
        int sr;
        const char *view, *sphere, *surface;
    } cases[] = {{2.5, 1, rot_d, "Sphere 0.3 -0.3 0.3 360", cube_obj},
                 {4, 16, rot_d, "Sphere 0.5 -0.5 0.5 360", tris_obj},
                 {4, 1, rot_e, "Sphere 0.4 -0.4 0.4 360", icosa},
                 {4, 4, "Rotate 80 1 0 0", "Sphere 0.3 -0.3 0.3 360", cube}};
    for (int k = 0; k < 4; k++) {
        double covered;
        int red = red_through(dir, cases[k].sr, cases[k].dist, cases[k].view, cases[k].sphere,
                              cases[k].surface, &covered);
        cr_expect_eq(red, 0, "case %d: %d pixels show the sphere inside", k, red);
        cr_expect_gt(covered, 1000, "case %d: the surface is not there", k);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* An eye split helps only a bound that shrinks until it no longer reaches
 * the eye.  Every piece of a Loop triangle used to be bounded by the
 * whole triangle, so splitting a long Loop box around the camera split
 * every piece down to the limit, the whole binary tree of 2^10 - 1 splits
 * for each of its faces at eyesplits 10 (24552 in all, 6 s; past a
 * minute at the default 16), and dropped them all anyway.  Now a piece
 * whose bound does not shrink is dropped at its first split, with a
 * warning saying why, and a piece of a triangle is bounded by the part
 * of each patch it reaches, so far pieces leave the eye behind: well
 * under a tenth of the full trees. */
Test(render, eye_splits_stop_where_the_bound_does_not_shrink)
{
    char *dir = tu_tmpdir("eyestuck");
    char rib[2048];
    snprintf(rib, sizeof rib,
             "Display \"%s/l.exr\" \"openexr\" \"rgba\"\nFormat 120 120 1\nShadingRate 16\n"
             "Option \"limits\" \"eyesplits\" [10]\nProjection \"perspective\" \"fov\" [40]\n"
             "Translate 0.3 0.2 0\nWorldBegin\nSurface \"constant\"\nScale 1 1 20\n"
             "SubdivisionMesh \"loop\" [3 3 3 3 3 3 3 3 3 3 3 3] [0 1 3  0 3 2  2 3 5  2 5 4  "
             "4 5 7  4 7 6  6 7 1  6 1 0  1 7 5  1 5 3  6 0 2  6 2 4] [] [] [] [] \"P\" "
             "[-1 -1 1  1 -1 1  -1 1 1  1 1 1  -1 1 -1  1 1 -1  -1 -1 -1  1 -1 -1]\nWorldEnd\n",
             dir);
    char *path = put(dir, "l.rib", rib), *err = NULL, *js = cat(dir, "l.json");
    cr_assert_eq(reyes(&err, "--stats-json %s %s", js, path), 0, "%s", err);
    free(err);
    json_value *v = load_stats(js);
    double splits = json_num(json_get(v, "eyesplits"), -1);
    double faces = json_num(json_get(v, "primitives"), -1);
    cr_expect_gt(faces, 0);
    cr_expect_lt(splits, faces * 1023 / 10, "%g eye splits for %g faces", splits, faces);
    json_free(v);
    free(js);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* A ground plane 1 below a camera looking level: every pixel below the
 * horizon (row 60 of 120; fov 60 on the shorter side) sees it, the
 * bottom row at 1 / tan 30 = 1.73 ahead, the ones near the horizon up to
 * the plane's far edge 50 ahead (row 62 and below).  The part of the
 * plane beside and behind the camera crosses the eye plane; it used to
 * be split 10 times across its whole width and then dropped, taking the
 * ground 1.7 to 3.3 ahead with it.  Out-of-view pieces are now culled as
 * they are split, so the default splits reach what is seen. */
Test(render, a_ground_plane_under_the_camera_is_drawn_up_to_the_frame_edge)
{
    char *dir = tu_tmpdir("ground");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Display \"%s/g.exr\" \"openexr\" \"rgba\"\nFormat 160 120 1\n"
             "Projection \"perspective\" \"fov\" [60]\nWorldBegin\nSurface \"constant\"\n"
             "Polygon \"P\" [-50 -1 -50  -50 -1 50  50 -1 50  50 -1 -50]\nWorldEnd\n",
             dir);
    char *path = put(dir, "g.rib", rib), *err = NULL, *out = cat(dir, "g.exr");
    cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
    cr_expect(!strstr(err, "eye plane"), "%s", err);
    free(err);
    img im;
    img_load(&im, out);
    for (int y = 64; y < 120; y++)
        for (int x = 0; x < 160; x++)
            cr_assert_float_eq(at(&im, x, y, 3), 1, 1e-5, "alpha at %d %d: %g", x, y, at(&im, x, y, 3));
    free(im.px);
    free(out);
    free(path);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* "shader" space is the current transform at the Displacement request
 * (RenderMan's), so ptexdisp's distance is measured there: declared
 * inside a Scale 4 it moves a unit square 4 x 0.25 = 1; declared in world
 * space before the object's own Scale 0.5 it moves it 0.25 (the object's
 * scale does not shrink it).  Both used to move by the amount in the
 * object's space (0.25 and 0.125).  A displacementbound in "shader"
 * space is that space too: 0.3 there covers the second move without the
 * warning that the bound was exceeded. */
Test(render, displacement_is_measured_in_the_space_of_its_request)
{
    char *dir = tu_tmpdir("shspace");
    char quad[256], tex[256];
    snprintf(quad, sizeof quad, "%s/quad.obj", dir);
    snprintf(tex, sizeof tex, "%s/one.ptx", dir);
    static const char quad_obj[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    cr_assert_eq(tu_write_file(quad, quad_obj, strlen(quad_obj)), 0);
    char *err = NULL;
    int rc = tu_run(NULL, &err, "%s bake -q %s --pattern constant --channels 1 --color 1 -o %s",
                    tu_bin("reyes"), quad, tex);
    cr_assert_eq(rc, 0, "bake: %s", err);
    free(err);
    static const struct {
        const char *before, *after, *bound;
        double move;
    } cases[] = {
        {"TransformBegin\nScale 4 4 4\n", "TransformEnd\n", "\"float sphere\" [1.1]", 1.0},
        {"", "Scale 0.5 0.5 0.5\n", "\"float sphere\" [0.3] \"string coordinatesystem\" [\"shader\"]",
         0.25},
    };
    for (int k = 0; k < 2; k++) {
        char rib[2048];
        snprintf(rib, sizeof rib,
                 "Display \"%s/z.exr\" \"openexr\" \"z\"\nFormat 16 16 1\nScreenWindow -1 1 -1 1\n"
                 "Projection \"orthographic\"\nWorldBegin\nTranslate 0 0 5\n"
                 "Attribute \"displacementbound\" %s\n%sDisplacement \"ptexdisp\" \"string mapname\" "
                 "[\"%s\"] \"float scale\" [0.25]\n%s"
                 "Polygon \"P\" [-4 -4 0  4 -4 0  4 4 0  -4 4 0]\nWorldEnd\n",
                 dir, cases[k].bound, cases[k].before, tex, cases[k].after);
        char *path = put(dir, "d.rib", rib), *out = cat(dir, "z.exr");
        cr_assert_eq(reyes(&err, "%s", path), 0, "%s", err);
        cr_expect(!strstr(err, "displacement bound"), "case %d: %s", k, err);
        free(err);
        img im;
        img_load(&im, out);
        for (int y = 0; y < 16; y++)
            for (int x = 0; x < 16; x++)
                cr_assert_float_eq(fabs(at(&im, x, y, 0) - 5), cases[k].move, 1e-4,
                                   "case %d at %d %d: depth %g", k, x, y, at(&im, x, y, 0));
        free(im.px);
        free(out);
        free(path);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* faceid is -1 where no surface covers a pixel, so face 0 can be told
 * from nothing without an alpha channel: a small sphere (one face, 0) in
 * the middle of a frame of 8 x 8 buckets, most of which nothing reaches. */
Test(render, faceid_is_minus_one_where_nothing_is)
{
    char *dir = tu_tmpdir("fidempty");
    char rib[1024];
    snprintf(rib, sizeof rib,
             "Display \"%s/f.exr\" \"openexr\" \"faceid\"\nFormat 64 64 1\n"
             "Option \"limits\" \"bucketsize\" [8 8]\nScreenWindow -2 2 -2 2\n"
             "Projection \"orthographic\"\nWorldBegin\nTranslate 0 0 5\nSphere 0.5 -0.5 0.5 360\n"
             "WorldEnd\n",
             dir);
    img im;
    render_and_load(dir, "f.rib", rib, "f.exr", &im);
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            double r = hypot(-2 + (x + 0.5) / 16, 2 - (y + 0.5) / 16);
            if (r < 0.45)
                cr_assert_float_eq(at(&im, x, y, 0), 0, 0.5, "inside at %d %d: %g", x, y, at(&im, x, y, 0));
            else if (r > 0.6)
                cr_assert_float_eq(at(&im, x, y, 0), -1, 1e-6, "outside at %d %d: %g", x, y,
                                   at(&im, x, y, 0));
        }
    free(im.px);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}
