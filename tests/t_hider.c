/* t_hider.c: pixel filters, sample positions, and the hider on hand-made
 * micropolygon grids.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Expected values come from the filter formulas of the RenderMan
 * specification worked out by hand, from counting samples (no jitter puts
 * them at stratum centres, so which ones a micropolygon covers is plain
 * arithmetic), from the stratification bound (with jitter, only the strata
 * an edge crosses can go either way), and from compositing algebra. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "err.h"
#include "hider.h"
#include "pixfilter.h"

/* --- pixel filters ---------------------------------------------------------------- */

static const ry_pixfilter_kind all_kinds[] = {RY_PF_BOX, RY_PF_TRIANGLE, RY_PF_GAUSSIAN,
                                              RY_PF_CATMULLROM, RY_PF_MITCHELL,
                                              RY_PF_BLACKMANHARRIS, RY_PF_SINC};

Test(pixfilter, names_round_trip)
{
    static const char *names[] = {"box", "triangle", "gaussian", "catmull-rom", "mitchell",
                                  "blackman-harris", "sinc"};
    for (int k = 0; k < 7; k++) {
        cr_assert_eq(ry_pixfilter_parse(names[k]), all_kinds[k], "%s", names[k]);
        cr_assert_str_eq(ry_pixfilter_name(all_kinds[k]), names[k]);
        /* PRMan's separable forms are these filters (all are separable) */
        char sep[40];
        snprintf(sep, sizeof sep, "separable-%s", names[k]);
        cr_assert_eq(ry_pixfilter_parse(sep), all_kinds[k], "%s", sep);
    }
    cr_assert_eq(ry_pixfilter_parse("RiGaussianFilter"), RY_PF_GAUSSIAN);
    cr_assert_eq(ry_pixfilter_parse("RiCatmullRomFilter"), RY_PF_CATMULLROM);
    cr_assert_eq(ry_pixfilter_parse("Gaussian"), RY_PF_UNKNOWN);
    cr_assert_eq(ry_pixfilter_parse(""), RY_PF_UNKNOWN);
}

Test(pixfilter, zero_past_the_radius_and_symmetric)
{
    static const float widths[] = {1, 2, 2.5f, 3, 4, 6.3f};
    for (int k = 0; k < 7; k++)
        for (int wi = 0; wi < 6; wi++) {
            float w = widths[wi], h = 0.5f * w;
            for (int i = 1; i <= 200; i++) {
                float x = h * (1 + i * 0.01f);
                cr_assert_eq(ry_pixfilter_1d(all_kinds[k], x, w), 0, "kind %d w %g x %g", k, w, x);
                cr_assert_eq(ry_pixfilter_1d(all_kinds[k], -x, w), 0);
            }
            for (int i = 0; i <= 100; i++) {
                float x = h * i * 0.01f;
                float a = ry_pixfilter_1d(all_kinds[k], x, w), b = ry_pixfilter_1d(all_kinds[k], -x, w);
                /* to rounding: blackman-harris goes through cos(2 pi s)
                 * with s = (t + 1) / 2, which is symmetric only to an ulp
                 * (the hider only ever asks for |x|, so nothing shows) */
                cr_assert_float_eq(a, b, 1e-6, "kind %d w %g: f(%g) %g != f(-x) %g", k, w, x, a, b);
                cr_assert(isfinite(a));
            }
        }
    /* a zero or negative width has no support */
    for (int k = 0; k < 7; k++) {
        cr_assert_eq(ry_pixfilter_1d(all_kinds[k], 0, 0), 0);
        cr_assert_eq(ry_pixfilter_1d(all_kinds[k], 0, -2), 0);
    }
}

Test(pixfilter, worked_values)
{
    const float e = 1e-6f;
    /* box: 1 over the support */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_BOX, 0.49f, 1), 1, e);
    /* triangle of width 2: 1 - |x| */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_TRIANGLE, 0, 2), 1, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_TRIANGLE, 0.5f, 2), 0.5f, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_TRIANGLE, 0.75f, 3), 0.5f, e);
    /* RiGaussianFilter: exp(-2 (2x/w)^2) */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_GAUSSIAN, 0, 2), 1, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_GAUSSIAN, 0.5f, 2), expf(-0.5f), e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_GAUSSIAN, 1, 4), expf(-0.5f), e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_GAUSSIAN, 1, 2), expf(-2), e);
    /* Catmull-Rom (B 0, C 1/2) over [-2, 2] at width 4: 1 at 0, 0 at 1,
     * 9/16 at 1/2 ((9/8 - 15/4 + 6) / 6), -1/16 at 3/2 */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_CATMULLROM, 0, 4), 1, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_CATMULLROM, 1, 4), 0, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_CATMULLROM, 0.5f, 4), 0.5625f, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_CATMULLROM, 1.5f, 4), -0.0625f, e);
    /* ... scaled to width 2: the same shape at half the offsets */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_CATMULLROM, 0.25f, 2), 0.5625f, e);
    /* Mitchell (B = C = 1/3): 8/9 at 0, 1/18 at 1 */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_MITCHELL, 0, 4), 8.0f / 9, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_MITCHELL, 1, 4), 1.0f / 18, e);
    /* Blackman-Harris 4-term over the width: the sum of the coefficients
     * at the centre, a0 - a1 + a2 - a3 at the ends */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_BLACKMANHARRIS, 0, 3), 1.0f, 1e-5);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_BLACKMANHARRIS, 1.5f, 3),
                       0.35875f - 0.48829f + 0.14128f - 0.01168f, 1e-6);
    /* sinc with a Lanczos window over the width: sin(pi x)/(pi x) times
     * sin(pi t)/(pi t), t = x / (w/2) */
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_SINC, 0, 4), 1, e);
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_SINC, 1, 4), 0, 1e-6);
    double s = (sin(M_PI * 0.5) / (M_PI * 0.5)) * (sin(M_PI * 0.25) / (M_PI * 0.25));
    cr_assert_float_eq(ry_pixfilter_1d(RY_PF_SINC, 0.5f, 4), (float)s, 1e-6);
}

Test(pixfilter, partition_of_unity)
{
    /* box 1, triangle 2 and every Mitchell-Netravali cubic at width 4
     * (Catmull-Rom, Mitchell) sum to 1 over unit shifts, which is why a
     * constant stays constant even before normalisation */
    struct { ry_pixfilter_kind k; float w; } f[] = {
        {RY_PF_BOX, 1}, {RY_PF_TRIANGLE, 2}, {RY_PF_CATMULLROM, 4}, {RY_PF_MITCHELL, 4}};
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 97; j++) {
            float x = 0.003f + j * 0.0102f; /* avoids the box's closed ends at +-0.5 */
            double sum = 0;
            for (int k = -4; k <= 4; k++)
                sum += ry_pixfilter_1d(f[i].k, x + (float)k, f[i].w);
            cr_assert_float_eq(sum, 1.0, 1e-5, "kind %d at %g: %g", f[i].k, x, sum);
        }
}

/* --- sample positions ------------------------------------------------------------ */

Test(jitter, range_determinism_and_spread)
{
    enum { B = 16 };
    long hist[B][B];
    memset(hist, 0, sizeof hist);
    long n = 0;
    for (int y = -3; y < 61; y++)
        for (int x = -5; x < 59; x++)
            for (int k = 0; k < 16; k++) {
                float jx, jy, jx2, jy2;
                ry_sample_jitter(x, y, k, 1, &jx, &jy);
                cr_assert(jx >= 0 && jx < 1 && jy >= 0 && jy < 1);
                /* 24-bit values: exact floats */
                cr_assert_eq(jx * 16777216.0f, floorf(jx * 16777216.0f));
                ry_sample_jitter(x, y, k, 1, &jx2, &jy2);
                cr_assert(jx == jx2 && jy == jy2, "not a function of its arguments");
                hist[(int)(jx * B)][(int)(jy * B)]++;
                n++;
            }
    /* joint uniformity: chi-square over 256 cells, 255 degrees of
     * freedom (mean 255, sd 22.6); 400 is over 6 sd */
    double expect = (double)n / (B * B), chi = 0;
    for (int i = 0; i < B; i++)
        for (int j = 0; j < B; j++)
            chi += (hist[i][j] - expect) * (hist[i][j] - expect) / expect;
    cr_assert_lt(chi, 400, "chi-square %g", chi);
}

/* The buffer places its samples by rows of four, apart from the hash:
 * every sample must still be where the definition puts it, for any
 * region corner (negative too), width (not a multiple of four) and
 * strata, with and without jitter. */
Test(jitter, the_buffer_places_each_sample_where_the_hash_says)
{
    const struct { int xs, ys, jitter, frame, x0, y0, w, h; } cases[] = {
        {4, 4, 1, 0, 0, 0, 34, 34}, {3, 2, 1, 5, -7, -3, 13, 5}, {1, 1, 1, 2, 100, 40, 7, 3},
        {5, 3, 0, 0, -2, 9, 6, 4},  {2, 7, 1, 1, 61, -20, 3, 9},
    };
    for (size_t c = 0; c < sizeof cases / sizeof *cases; c++) {
        ry_hider_cfg cfg;
        memset(&cfg, 0, sizeof cfg);
        cfg.xs = cases[c].xs;
        cfg.ys = cases[c].ys;
        cfg.jitter = cases[c].jitter;
        cfg.frame = cases[c].frame;
        cfg.othreshold = 0.996f;
        cfg.filter = RY_PF_BOX;
        cfg.xwidth = cfg.ywidth = 1;
        ry_samples *s = ry_samples_new(&cfg);
        cr_assert_not_null(s);
        /* twice: the second region reuses the buffer's scratch */
        for (int pass = 0; pass < 2; pass++) {
            int x0 = cases[c].x0 + pass, y0 = cases[c].y0 - pass;
            int w = cases[c].w + pass, h = cases[c].h;
            cr_assert_eq(ry_samples_begin(s, x0, y0, w, h), 0);
            for (int py = 0; py < h; py++)
                for (int px = 0; px < w; px++)
                    for (int k = 0; k < cfg.xs * cfg.ys; k++) {
                        float jx = 0.5f, jy = 0.5f, x, y;
                        if (cfg.jitter)
                            ry_sample_jitter(x0 + px, y0 + py, k, cfg.frame, &jx, &jy);
                        /* one sample at a time, as the buffer used to place them */
                        float ix = 1.0f / (float)cfg.xs, iy = 1.0f / (float)cfg.ys;
                        float wx = (float)(x0 + px) + ((float)(k % cfg.xs) + jx) * ix;
                        float wy = (float)(y0 + py) + ((float)(k / cfg.xs) + jy) * iy;
                        ry_samples_position(s, px, py, k, &x, &y);
                        cr_assert(x == wx && y == wy,
                                  "case %zu pixel (%d, %d) sample %d at (%.9g, %.9g), want "
                                  "(%.9g, %.9g)",
                                  c, px, py, k, x, y, wx, wy);
                    }
        }
        ry_samples_free(s);
    }
}

Test(jitter, every_argument_changes_the_position)
{
    float ax, ay, bx, by;
    int same[4] = {0, 0, 0, 0};
    for (int i = 0; i < 1000; i++) {
        int x = i % 37, y = i / 37, k = i % 7, f = i % 3;
        ry_sample_jitter(x, y, k, f, &ax, &ay);
        ry_sample_jitter(x + 1, y, k, f, &bx, &by);
        same[0] += ax == bx && ay == by;
        ry_sample_jitter(x, y + 1, k, f, &bx, &by);
        same[1] += ax == bx && ay == by;
        ry_sample_jitter(x, y, k + 1, f, &bx, &by);
        same[2] += ax == bx && ay == by;
        ry_sample_jitter(x, y, k, f + 1, &bx, &by);
        same[3] += ax == bx && ay == by;
    }
    for (int a = 0; a < 4; a++)
        cr_assert_eq(same[a], 0, "argument %d does not move the sample", a);
    /* swapping x and y is not the same pixel */
    int sym = 0;
    for (int i = 0; i < 200; i++) {
        ry_sample_jitter(i, i + 3, 0, 0, &ax, &ay);
        ry_sample_jitter(i + 3, i, 0, 0, &bx, &by);
        sym += ax == bx && ay == by;
    }
    cr_assert_eq(sym, 0);
}

/* --- hand-made grids ------------------------------------------------------------- */

typedef struct tgrid {
    ry_mpgrid g;
    ry_vec3 *R, *C, *O;
    float *aov;
} tgrid;

/* A flat nu x nv grid over raster [x0,x1] x [y0,y1] (point j*(nu+1)+i at
 * x0 + i*(x1-x0)/nu, y0 + j*(y1-y0)/nv) at depth z. */
static tgrid *plane(int nu, int nv, float x0, float y0, float x1, float y1, float z, ry_vec3 c,
                    ry_vec3 o)
{
    tgrid *t = calloc(1, sizeof *t);
    int np = (nu + 1) * (nv + 1);
    t->R = malloc(np * sizeof *t->R);
    t->C = malloc(np * sizeof *t->C);
    t->O = malloc(np * sizeof *t->O);
    t->aov = calloc(np * 4, sizeof *t->aov);
    for (int j = 0; j <= nv; j++)
        for (int i = 0; i <= nu; i++) {
            int k = j * (nu + 1) + i;
            t->R[k] = ry_v3(x0 + (x1 - x0) * i / nu, y0 + (y1 - y0) * j / nv, z);
            t->C[k] = ry_v3(c.x * o.x, c.y * o.y, c.z * o.z); /* premultiplied, as shaders write */
            t->O[k] = o;
        }
    t->g.nu = nu;
    t->g.nv = nv;
    t->g.R = t->R;
    t->g.C = t->C;
    t->g.O = t->O;
    t->g.smooth = 1;
    t->g.back_sign = -1;
    t->g.near_clip = 1e-4f;
    t->g.far_clip = 1e30f;
    return t;
}

static void tgrid_free(tgrid *t)
{
    free(t->R);
    free(t->C);
    free(t->O);
    free(t->aov);
    free(t);
}

typedef struct setup {
    ry_hider_cfg cfg;
    ry_samples *s;
    ry_pixels px;
    int m;
} setup;

/* Samples for pixels [0,w) x [0,h) plus the filter's margin. */
static void begin(setup *S, int xs, int ys, int jitter, ry_pixfilter_kind f, float fw, int w, int h)
{
    memset(S, 0, sizeof *S);
    S->cfg.xs = xs;
    S->cfg.ys = ys;
    S->cfg.jitter = jitter;
    S->cfg.frame = 0;
    S->cfg.othreshold = 0.996f;
    S->cfg.depthfilter = RY_DEPTH_MIN;
    S->cfg.filter = f;
    S->cfg.xwidth = S->cfg.ywidth = fw;
    S->m = (int)ceilf(0.5f * fw);
    S->px.x0 = 0;
    S->px.y0 = 0;
    S->px.w = w;
    S->px.h = h;
}

static void start(setup *S)
{
    S->s = ry_samples_new(&S->cfg);
    cr_assert_not_null(S->s);
    cr_assert_eq(ry_samples_begin(S->s, -S->m, -S->m, S->px.w + 2 * S->m, S->px.h + 2 * S->m), 0);
    S->px.rgba = calloc(4 * S->px.w * S->px.h, sizeof(float));
    S->px.z = calloc(S->px.w * S->px.h, sizeof(float));
    S->px.aov = S->cfg.naov ? calloc(S->cfg.naov * S->px.w * S->px.h, sizeof(float)) : NULL;
}

static void finish(setup *S, const uint8_t *nearest)
{
    cr_assert_eq(ry_samples_filter(S->s, nearest, &S->px), 0);
}

static void done(setup *S)
{
    ry_samples_free(S->s);
    free(S->px.rgba);
    free(S->px.z);
    free(S->px.aov);
}

static const float *pix(const setup *S, int x, int y) { return &S->px.rgba[4 * (y * S->px.w + x)]; }

/* The renderer drops a grid's opacity when every point's is exactly
 * (1, 1, 1) and hands the hider O = NULL.  That must hide exactly as the
 * explicit ones do, on every path: smooth and constant shading, the
 * midpoint depth filter, AOVs, matte, and a threshold above 1 (where
 * opacity 1 is not opaque). */
Test(hider, null_opacity_hides_as_all_ones)
{
    int cases = 0;
    for (int smooth = 0; smooth < 2; smooth++)
        for (int mid = 0; mid < 2; mid++)
            for (int na = 0; na < 2; na++)
                for (int matte = 0; matte < 2; matte++)
                    for (int th = 0; th < 2; th++) {
                        float out[2][4 * 7 * 6 + 7 * 6 + 7 * 6];
                        for (int pass = 0; pass < 2; pass++) {
                            setup S;
                            begin(&S, 3, 3, 1, RY_PF_GAUSSIAN, 2, 7, 6);
                            S.cfg.depthfilter = mid ? RY_DEPTH_MIDPOINT : RY_DEPTH_MIN;
                            S.cfg.naov = na;
                            S.cfg.othreshold = th ? 1.5f : 0.996f;
                            start(&S);
                            /* two overlapping, slanted grids, so depths compete */
                            for (int gi = 0; gi < 2; gi++) {
                                tgrid *t = plane(6, 5, -2.3f + gi, -1.7f, 7.9f - gi, 7.1f,
                                                 2.0f + gi, ry_v3(0.3f, 0.5f + 0.2f * gi, 0.7f),
                                                 ry_v3(1, 1, 1));
                                for (int k = 0; k < 7 * 6; k++) {
                                    t->R[k].z += 0.37f * (float)(k % 5) - 0.3f * (float)gi;
                                    t->R[k].x += 0.11f * (float)(k % 3);
                                    t->aov[k] = (float)k * 0.25f;
                                }
                                t->g.smooth = smooth;
                                t->g.matte = matte && gi == 1;
                                t->g.aov = na ? t->aov : NULL;
                                if (pass == 1)
                                    t->g.O = NULL;
                                ry_hide_grid(S.s, &t->g);
                                tgrid_free(t);
                            }
                            finish(&S, NULL);
                            int n = S.px.w * S.px.h;
                            memcpy(out[pass], S.px.rgba, 4 * n * sizeof(float));
                            memcpy(out[pass] + 4 * n, S.px.z, n * sizeof(float));
                            if (na)
                                memcpy(out[pass] + 5 * n, S.px.aov, n * sizeof(float));
                            else
                                memset(out[pass] + 5 * n, 0, n * sizeof(float));
                            done(&S);
                        }
                        cr_expect(!memcmp(out[0], out[1], sizeof out[0]),
                                  "smooth %d midpoint %d aov %d matte %d threshold %s: O = NULL "
                                  "hides differently from O = 1", smooth, mid, na, matte,
                                  th ? "1.5" : "0.996");
                        cases++;
                    }
    cr_assert_eq(cases, 32);
}

Test(hider, full_cover_gives_the_colour)
{
    setup S;
    begin(&S, 3, 3, 1, RY_PF_GAUSSIAN, 2, 6, 5);
    start(&S);
    tgrid *t = plane(5, 4, -3, -3, 9, 8, 2, ry_v3(0.2f, 0.4f, 0.8f), ry_v3(1, 1, 1));
    t->g.smooth = 0;
    long hits = ry_hide_grid(S.s, &t->g);
    /* every sample of the region lies inside: (6+2)*(5+2) pixels * 9 */
    cr_assert_eq(hits, 8 * 7 * 9);
    finish(&S, NULL);
    for (int y = 0; y < 5; y++)
        for (int x = 0; x < 6; x++) {
            const float *p = pix(&S, x, y);
            cr_assert_float_eq(p[0], 0.2f, 1e-6);
            cr_assert_float_eq(p[1], 0.4f, 1e-6);
            cr_assert_float_eq(p[2], 0.8f, 1e-6);
            cr_assert_float_eq(p[3], 1.0f, 1e-6);
            cr_assert_float_eq(S.px.z[y * 6 + x], 2.0f, 1e-6);
        }
    tgrid_free(t);
    done(&S);
}

Test(hider, shared_edges_hit_each_sample_once)
{
    /* One sample per pixel at its centre (no jitter): centres at k + 0.5.
     * Three half-transparent grids tile [0.5, 4.5] x [-0.5, 3.5] with
     * 2 x 2 pixel micropolygons whose corners are centres, so grid edges,
     * shared micropolygon edges and every triangle diagonal run through
     * sample positions, and (2.5, 1.5) is a corner of six triangles.  A
     * sample hit twice would composite two layers: alpha 0.75 instead of
     * 0.5.  So every pixel is 0 or 0.5, the nine strictly inside are 0.5,
     * and the hit count equals the number of 0.5 pixels. */
    setup S;
    begin(&S, 1, 1, 0, RY_PF_BOX, 1, 6, 5);
    start(&S);
    ry_vec3 c = ry_v3(1, 1, 1), o = ry_v3(0.5f, 0.5f, 0.5f);
    tgrid *a = plane(1, 1, 0.5f, -0.5f, 2.5f, 1.5f, 1, c, o);
    tgrid *b = plane(1, 1, 2.5f, -0.5f, 4.5f, 1.5f, 1, c, o);
    tgrid *d = plane(2, 1, 0.5f, 1.5f, 4.5f, 3.5f, 1, c, o);
    long hits = ry_hide_grid(S.s, &a->g) + ry_hide_grid(S.s, &b->g) + ry_hide_grid(S.s, &d->g);
    finish(&S, NULL);
    int lit = 0;
    for (int y = 0; y < 5; y++)
        for (int x = 0; x < 6; x++) {
            float cx = x + 0.5f, cy = y + 0.5f, al = pix(&S, x, y)[3];
            cr_assert(al == 0 || fabsf(al - 0.5f) < 1e-6f, "pixel %d %d: alpha %g", x, y, al);
            lit += al != 0;
            if (cx > 0.5f && cx < 4.5f && cy > -0.5f && cy < 3.5f)
                cr_assert_float_eq(al, 0.5f, 1e-6, "pixel %d %d inside is not covered", x, y);
            if (cx < 0.5f || cx > 4.5f || cy > 3.5f)
                cr_assert_eq(al, 0, "pixel %d %d outside is covered", x, y);
        }
    /* the pixel rows start at y = 0: centres 0.5 .. 2.5 are inside, 3.5 is
     * on the bottom edge; the hit count also includes the margin row at
     * y = -0.5 (the top edge), so count it from the samples only */
    cr_assert_geq(lit, 9);
    long margin_hits = 0;
    {
        /* the top edge y = -0.5 lies on the margin row's centres: hide the
         * same grids into a region made of that row alone */
        setup T;
        begin(&T, 1, 1, 0, RY_PF_BOX, 1, 6, 1);
        T.s = ry_samples_new(&T.cfg);
        cr_assert_eq(ry_samples_begin(T.s, -1, -1, 8, 1), 0);
        margin_hits = ry_hide_grid(T.s, &a->g) + ry_hide_grid(T.s, &b->g) + ry_hide_grid(T.s, &d->g);
        ry_samples_free(T.s);
    }
    cr_assert_leq(margin_hits, 5);
    cr_assert_eq(hits, lit + margin_hits, "%ld hits for %d covered pixels and %ld margin samples",
                 hits, lit, margin_hits);
    tgrid_free(a);
    tgrid_free(b);
    tgrid_free(d);
    done(&S);
}

/* A curved-looking grid: interior points moved by up to a quarter of the
 * spacing, edge points only along their edge, so the outline stays the
 * rectangle [1.3, 14.7] x [1.2, 13.8].  Half transparent, so every cover
 * of a sample is recorded (as a fragment) and counted.  Tiling means each
 * sample strictly inside is covered exactly once and none outside: the
 * count must equal the samples inside, worked out from the documented
 * sample positions.  Micropolygons of 0.8 px take the hider's four-cells-
 * at-a-time path, of 4.5 px the cell-by-cell one. */
static void perturbed_cover(int n)
{
    setup S;
    begin(&S, 4, 4, 1, RY_PF_BOX, 1, 16, 16);
    start(&S);
    const float x0 = 1.3f, x1 = 14.7f, y0 = 1.2f, y1 = 13.8f;
    tgrid *t = plane(n, n, x0, y0, x1, y1, 1, ry_v3(1, 1, 1), ry_v3(0.5f, 0.5f, 0.5f));
    uint32_t r = 12345;
    float hx = (x1 - x0) / n * 0.25f, hy = (y1 - y0) / n * 0.25f;
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++) {
            r = r * 1664525u + 1013904223u;
            float dx = ((float)(r >> 8) / 16777216.0f - 0.5f) * 2 * hx;
            r = r * 1664525u + 1013904223u;
            float dy = ((float)(r >> 8) / 16777216.0f - 0.5f) * 2 * hy;
            ry_vec3 *p = &t->R[j * (n + 1) + i];
            if (i > 0 && i < n)
                p->x += dx;
            if (j > 0 && j < n)
                p->y += dy;
        }
    long hits = ry_hide_grid(S.s, &t->g);
    long inside = 0;
    int in_pixel[16][16] = {{0}};
    for (int Y = -1; Y < 17; Y++)
        for (int X = -1; X < 17; X++)
            for (int k = 0; k < 16; k++) {
                float jx, jy;
                ry_sample_jitter(X, Y, k, 0, &jx, &jy);
                float sx = (float)X + ((float)(k % 4) + jx) * 0.25f;
                float sy = (float)Y + ((float)(k / 4) + jy) * 0.25f;
                int in = sx > x0 && sx < x1 && sy > y0 && sy < y1;
                inside += in;
                if (X >= 0 && X < 16 && Y >= 0 && Y < 16)
                    in_pixel[Y][X] += in;
            }
    cr_assert_eq(hits, inside, "%d x %d grid: %ld covers for %ld samples inside", n, n, hits,
                 inside);
    /* and sample by sample, not just in total: at opacity 0.5 a sample
     * covered twice has alpha 0.75 and one missed 0, so a pixel's box-
     * filtered alpha is 0.5 x its samples inside / 16 only if each of
     * them was covered once */
    finish(&S, NULL);
    for (int Y = 0; Y < 16; Y++)
        for (int X = 0; X < 16; X++)
            cr_assert_float_eq(pix(&S, X, Y)[3], 0.5f * (float)in_pixel[Y][X] / 16.0f, 1e-6f,
                               "%d x %d grid: pixel (%d, %d) alpha %.9g, %d samples inside", n,
                               n, X, Y, pix(&S, X, Y)[3], in_pixel[Y][X]);
    tgrid_free(t);
    done(&S);
}

/* A region whose sample count does not fit an int (1026 x 1026 pixels at
 * 64 x 64 samples is 4.3e9) is refused, not wrapped around into a small
 * buffer that the samples then overrun. */
Test(hider, a_region_too_large_for_its_samples_is_refused)
{
    setup S;
    begin(&S, 64, 64, 1, RY_PF_BOX, 1, 16, 16);
    S.s = ry_samples_new(&S.cfg);
    cr_assert_not_null(S.s);
    cr_assert_eq(ry_samples_begin(S.s, 0, 0, 1026, 1026), RY_ENOMEM);
    cr_assert_eq(ry_samples_begin(S.s, 0, 0, 65, 64), RY_ENOMEM, "just past 2^24");
    cr_assert_eq(ry_samples_begin(S.s, 0, 0, 8, 8), 0, "a small one still works");
    ry_samples_free(S.s);
}

Test(hider, perturbed_grids_cover_each_sample_once)
{
    perturbed_cover(16); /* 0.84 px micropolygons */
    perturbed_cover(3);  /* 4.5 px */
}

/* ry_samples_begin_for hides only into the cells the filter weighs; the
 * pixels must come out exactly as from the whole margin, for filters
 * whose reach ends inside a margin pixel (the usual case: gaussian 2,
 * catmull-rom 3, box 3), while the first records fewer hits. */
Test(hider, begin_for_filters_the_same_pixels)
{
    static const struct { ry_pixfilter_kind f; float w; } cases[] = {
        {RY_PF_GAUSSIAN, 2}, {RY_PF_CATMULLROM, 3}, {RY_PF_BOX, 3}};
    for (int c = 0; c < 3; c++) {
        long hits[2];
        float *rgba[2], *z[2];
        for (int r = 0; r < 2; r++) {
            setup S;
            begin(&S, 4, 4, 1, cases[c].f, cases[c].w, 10, 9);
            S.s = ry_samples_new(&S.cfg);
            cr_assert_not_null(S.s);
            int rc = r ? ry_samples_begin_for(S.s, 0, 0, 10, 9)
                       : ry_samples_begin(S.s, -S.m, -S.m, 10 + 2 * S.m, 9 + 2 * S.m);
            cr_assert_eq(rc, 0);
            S.px.rgba = calloc(4 * 10 * 9, sizeof(float));
            S.px.z = calloc(10 * 9, sizeof(float));
            /* two overlapping planes with a slope across the margins */
            tgrid *a = plane(13, 11, -2.3f, -1.7f, 12.4f, 10.9f, 2, ry_v3(0.9f, 0.2f, 0.1f),
                             ry_v3(1, 1, 1));
            tgrid *b = plane(7, 9, 3.1f, -3.2f, 9.8f, 11.6f, 1.5f, ry_v3(0.1f, 0.3f, 0.8f),
                             ry_v3(1, 1, 1));
            for (int k = 0; k < 14 * 12; k++)
                a->R[k].z += 0.01f * a->R[k].x;
            hits[r] = ry_hide_grid(S.s, &a->g) + ry_hide_grid(S.s, &b->g);
            finish(&S, NULL);
            rgba[r] = S.px.rgba;
            z[r] = S.px.z;
            S.px.rgba = S.px.z = NULL;
            tgrid_free(a);
            tgrid_free(b);
            done(&S);
        }
        cr_assert_eq(memcmp(rgba[0], rgba[1], 4 * 10 * 9 * sizeof(float)), 0,
                     "case %d: colours differ", c);
        cr_assert_eq(memcmp(z[0], z[1], 10 * 9 * sizeof(float)), 0, "case %d: depths differ", c);
        cr_assert_lt(hits[1], hits[0], "case %d: %ld hits, %ld with the whole margin", c, hits[1],
                     hits[0]);
        for (int r = 0; r < 2; r++) {
            free(rgba[r]);
            free(z[r]);
        }
    }
}

/* render.c skips buckets where nothing hit a sample and never puts them
 * in the frame buffer, where such a bucket reads as colour, alpha and AOVs
 * +0, depth +inf.  That is only right if filtering no hits gives exactly those bits,
 * for every filter (negative lobes included: -0 would differ) and every
 * depth filter. */
Test(hider, no_hits_filter_to_the_cleared_frame_buffer)
{
    static const ry_pixfilter_kind kinds[] = {RY_PF_BOX, RY_PF_TRIANGLE, RY_PF_GAUSSIAN,
                                              RY_PF_CATMULLROM, RY_PF_MITCHELL,
                                              RY_PF_BLACKMANHARRIS, RY_PF_SINC};
    static const int depths[] = {RY_DEPTH_MIN, RY_DEPTH_MAX, RY_DEPTH_AVERAGE, RY_DEPTH_MIDPOINT};
    static const uint8_t nearest[2] = {0, 1};
    for (int k = 0; k < 7; k++)
        for (int d = 0; d < 4; d++) {
            setup S;
            begin(&S, 3, 2, 1, kinds[k], 4, 7, 5);
            S.cfg.depthfilter = depths[d];
            S.cfg.naov = 2;
            start(&S);
            int np = 7 * 5;
            for (int i = 0; i < 4 * np; i++)
                S.px.rgba[i] = 7.0f; /* anything the filter must overwrite */
            for (int i = 0; i < np; i++)
                S.px.z[i] = 7.0f;
            for (int i = 0; i < 2 * np; i++)
                S.px.aov[i] = 7.0f;
            finish(&S, nearest);
            static const float zero[4] = {0, 0, 0, 0};
            for (int i = 0; i < np; i++) {
                cr_assert_eq(memcmp(&S.px.rgba[4 * i], zero, sizeof zero), 0,
                             "filter %d depth %d pixel %d: colour %g %g %g %g, not +0", k, d, i,
                             S.px.rgba[4 * i], S.px.rgba[4 * i + 1], S.px.rgba[4 * i + 2],
                             S.px.rgba[4 * i + 3]);
                cr_assert(S.px.z[i] == INFINITY, "filter %d depth %d pixel %d: z %g", k, d, i,
                          S.px.z[i]);
                cr_assert_eq(memcmp(&S.px.aov[2 * i], zero, 2 * sizeof(float)), 0,
                             "filter %d depth %d pixel %d: AOVs %g %g, not +0", k, d, i,
                             S.px.aov[2 * i], S.px.aov[2 * i + 1]);
            }
            done(&S);
        }
}

Test(hider, edge_coverage_within_the_stratification_bound)
{
    /* 8 x 8 jittered samples, box filter: a micropolygon that covers x < f
     * of a pixel leaves every stratum column left of f wholly in and right
     * of it wholly out; only the column f falls in can go either way, so
     * alpha is in [floor(8f), ceil(8f)] / 8 */
    for (int i = 0; i < 40; i++) {
        float f = 0.013f + i * 0.0247f;
        setup S;
        begin(&S, 8, 8, 1, RY_PF_BOX, 1, 3, 3);
        start(&S);
        tgrid *t = plane(1, 1, -1, -1, 1 + f, 4, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        ry_hide_grid(S.s, &t->g);
        finish(&S, NULL);
        for (int y = 0; y < 3; y++) {
            float a = pix(&S, 1, y)[3];
            cr_assert_geq(a, floorf(8 * f) / 8 - 1e-6f, "f %g: alpha %g", f, a);
            cr_assert_leq(a, ceilf(8 * f) / 8 + 1e-6f, "f %g: alpha %g", f, a);
            cr_assert_float_eq(pix(&S, 0, y)[3], 1, 1e-6);
            cr_assert_eq(pix(&S, 2, y)[3], 0);
        }
        tgrid_free(t);
        done(&S);
    }
}

static void render_two(setup *S, tgrid *first, tgrid *second)
{
    start(S);
    ry_hide_grid(S->s, &first->g);
    ry_hide_grid(S->s, &second->g);
    finish(S, NULL);
}

Test(hider, nearest_opaque_wins_in_either_order)
{
    tgrid *nearg = plane(3, 3, -1, -1, 3, 3, 2, ry_v3(1, 0, 0), ry_v3(1, 1, 1));
    tgrid *farg = plane(3, 3, 1, -1, 5, 5, 5, ry_v3(0, 1, 0), ry_v3(1, 1, 1));
    setup A, B;
    begin(&A, 4, 4, 1, RY_PF_GAUSSIAN, 2, 4, 4);
    begin(&B, 4, 4, 1, RY_PF_GAUSSIAN, 2, 4, 4);
    render_two(&A, nearg, farg);
    render_two(&B, farg, nearg);
    cr_assert(memcmp(A.px.rgba, B.px.rgba, 4 * 16 * sizeof(float)) == 0);
    cr_assert(memcmp(A.px.z, B.px.z, 16 * sizeof(float)) == 0);
    /* pixel (1, 1): filter support [0.5, 2.5]^2, inside the red grid,
     * which is nearer than the green one wherever they overlap */
    const float *p = pix(&A, 1, 1);
    cr_assert_float_eq(p[0], 1, 1e-5);
    cr_assert_float_eq(p[1], 0, 1e-6);
    cr_assert_float_eq(A.px.z[1 * 4 + 1], 2, 1e-6);
    /* pixel (2, 2): support [1.5, 3.5]^2 crosses the red grid's edges at
     * x = 3 and y = 3; green fills the rest */
    p = pix(&A, 2, 2);
    cr_assert_gt(p[0], 0.05f);
    cr_assert_gt(p[1], 0.05f);
    cr_assert_float_eq(p[0] + p[1], 1, 1e-5);
    tgrid_free(nearg);
    tgrid_free(farg);
    done(&A);
    done(&B);
}

Test(hider, transparent_layers_composite_front_to_back)
{
    ry_vec3 half = ry_v3(0.5f, 0.5f, 0.5f);
    ry_vec3 cf = ry_v3(1, 0.5f, 0), cb = ry_v3(0, 0.25f, 1);
    tgrid *front = plane(2, 2, -2, -2, 4, 4, 1, cf, half);
    tgrid *back = plane(2, 2, -2, -2, 4, 4, 3, cb, ry_v3(1, 1, 1));
    setup A, B;
    begin(&A, 2, 2, 1, RY_PF_BOX, 1, 2, 2);
    begin(&B, 2, 2, 1, RY_PF_BOX, 1, 2, 2);
    render_two(&A, front, back);
    render_two(&B, back, front);
    /* Cf Of + (1 - Of) Cb: (0.5, 0.25, 0) + 0.5 (0, 0.25, 1) */
    for (int y = 0; y < 2; y++)
        for (int x = 0; x < 2; x++) {
            const float *p = pix(&A, x, y), *q = pix(&B, x, y);
            cr_assert_float_eq(p[0], 0.5f, 1e-6);
            cr_assert_float_eq(p[1], 0.375f, 1e-6);
            cr_assert_float_eq(p[2], 0.5f, 1e-6);
            cr_assert_float_eq(p[3], 1.0f, 1e-6);
            cr_assert(memcmp(p, q, 4 * sizeof(float)) == 0, "order changed the result");
        }
    done(&A);
    done(&B);
    /* three half-transparent layers and nothing behind: alpha 1 - 0.5^3 */
    setup C;
    begin(&C, 2, 2, 1, RY_PF_BOX, 1, 2, 2);
    start(&C);
    for (int k = 0; k < 3; k++) {
        tgrid *t = plane(1, 1, -2, -2, 4, 4, 1 + k, ry_v3(1, 1, 1), half);
        ry_hide_grid(C.s, &t->g);
        tgrid_free(t);
    }
    finish(&C, NULL);
    cr_assert_float_eq(pix(&C, 0, 0)[3], 0.875f, 1e-6);
    /* colour 0.5 + 0.25 + 0.125 of white */
    cr_assert_float_eq(pix(&C, 0, 0)[0], 0.875f, 1e-6);
    done(&C);
    tgrid_free(front);
    tgrid_free(back);
}

Test(hider, opacity_threshold_makes_a_layer_opaque)
{
    /* 0.999 >= the 0.996 threshold: the layer is opaque and what is
     * behind it does not show at all */
    tgrid *front = plane(1, 1, -2, -2, 4, 4, 1, ry_v3(1, 0, 0), ry_v3(0.999f, 0.999f, 0.999f));
    tgrid *back = plane(1, 1, -2, -2, 4, 4, 3, ry_v3(0, 1, 0), ry_v3(1, 1, 1));
    setup A;
    begin(&A, 2, 2, 1, RY_PF_BOX, 1, 2, 2);
    render_two(&A, back, front);
    const float *p = pix(&A, 0, 0);
    cr_assert_float_eq(p[0], 0.999f, 1e-6);
    cr_assert_eq(p[1], 0, "the layer behind shows through an opaque one");
    done(&A);
    tgrid_free(front);
    tgrid_free(back);
}

Test(hider, matte_holds_out)
{
    tgrid *matte = plane(1, 1, -2, -2, 1, 4, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
    matte->g.matte = 1;
    tgrid *back = plane(1, 1, -2, -2, 4, 4, 3, ry_v3(0, 1, 0), ry_v3(1, 1, 1));
    setup A;
    begin(&A, 2, 2, 1, RY_PF_BOX, 1, 2, 2);
    render_two(&A, matte, back);
    /* pixel 0 (x in [0,1)): behind the matte, so no colour, no alpha */
    for (int y = 0; y < 2; y++) {
        const float *p = pix(&A, 0, y), *q = pix(&A, 1, y);
        cr_assert_eq(p[0], 0);
        cr_assert_eq(p[1], 0);
        cr_assert_eq(p[3], 0);
        cr_assert_float_eq(q[1], 1, 1e-6);
        cr_assert_float_eq(q[3], 1, 1e-6);
    }
    done(&A);
    tgrid_free(matte);
    tgrid_free(back);
}

Test(hider, sides_one_culls_by_raster_orientation)
{
    /* plane() lays i along +x and j along +y (down): (c-a) x (d-b) > 0 */
    for (int mode = 0; mode < 3; mode++) {
        setup A;
        begin(&A, 2, 2, 0, RY_PF_BOX, 1, 2, 2);
        start(&A);
        tgrid *t = plane(2, 2, -1, -1, 3, 3, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        t->g.cull_back = mode != 0;
        t->g.back_sign = mode == 2 ? 1 : -1;
        long hits = ry_hide_grid(A.s, &t->g);
        if (mode == 2)
            cr_assert_eq(hits, 0, "a back-facing grid was drawn with Sides 1");
        else
            cr_assert_eq(hits, 4 * 4 * 4, "mode %d: %ld hits", mode, hits); /* 4x4 px region, 2x2 each */
        tgrid_free(t);
        done(&A);
    }
}

Test(hider, depth_filters)
{
    /* 2 x 2 samples at stratum centres: x = 0.25 and 0.75 in the pixel.
     * Left half at depth 1, right half at depth 3. */
    static const ry_depthfilter dfs[] = {RY_DEPTH_MIN, RY_DEPTH_MAX, RY_DEPTH_AVERAGE};
    static const float expect[] = {1, 3, 2};
    for (int k = 0; k < 3; k++) {
        setup A;
        begin(&A, 2, 2, 0, RY_PF_BOX, 1, 1, 1);
        A.cfg.depthfilter = dfs[k];
        tgrid *l = plane(1, 1, -1, -1, 0.5f, 2, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        tgrid *r = plane(1, 1, 0.5f, -1, 2, 2, 3, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        render_two(&A, l, r);
        cr_assert_float_eq(A.px.z[0], expect[k], 1e-6, "filter %d: %g", k, A.px.z[0]);
        tgrid_free(l);
        tgrid_free(r);
        done(&A);
    }
    /* midpoint: halfway between the nearest and the second nearest
     * surface of each sample; with one surface, that surface */
    setup M;
    begin(&M, 2, 2, 1, RY_PF_BOX, 1, 2, 1);
    M.cfg.depthfilter = RY_DEPTH_MIDPOINT;
    tgrid *a = plane(1, 1, -1, -1, 3, 2, 2, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
    tgrid *b = plane(1, 1, -1, -1, 1, 2, 6, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
    render_two(&M, b, a);
    cr_assert_float_eq(M.px.z[0], 4, 1e-6, "midpoint of 2 and 6: %g", M.px.z[0]);
    cr_assert_float_eq(M.px.z[1], 2, 1e-6, "one surface: %g", M.px.z[1]);
    tgrid_free(a);
    tgrid_free(b);
    done(&M);
    /* nothing hit: +inf */
    setup E;
    begin(&E, 2, 2, 1, RY_PF_BOX, 1, 1, 1);
    start(&E);
    finish(&E, NULL);
    cr_assert(isinf(E.px.z[0]) && E.px.z[0] > 0);
    cr_assert_eq(pix(&E, 0, 0)[3], 0);
    done(&E);
}

Test(hider, smooth_interpolation_reproduces_linear_fields)
{
    /* a linear colour field r = x / 8, g = y / 8 over a skewed grid:
     * barycentric interpolation is exact for linear fields, so every
     * sample (hence every box-filtered pixel) sees the mean of its own
     * samples' positions; with no jitter those are the pixel centres */
    setup A;
    begin(&A, 2, 2, 0, RY_PF_BOX, 1, 6, 6);
    start(&A);
    tgrid *t = plane(4, 4, -1, -1, 7, 7, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
    for (int k = 0; k < 25; k++) {
        /* skew the lattice a little (still covering the region) */
        t->R[k].x += 0.13f * (float)((k * 7) % 5 - 2) * ((k % 5) && (k % 5) != 4);
        t->R[k].y += 0.11f * (float)((k * 3) % 5 - 2) * (k > 4 && k < 20);
        t->C[k] = ry_v3(t->R[k].x / 8, t->R[k].y / 8, 0);
    }
    ry_hide_grid(A.s, &t->g);
    finish(&A, NULL);
    for (int y = 0; y < 6; y++)
        for (int x = 0; x < 6; x++) {
            const float *p = pix(&A, x, y);
            cr_assert_float_eq(p[0], (x + 0.5f) / 8, 2e-5, "pixel %d %d r %g", x, y, p[0]);
            cr_assert_float_eq(p[1], (y + 0.5f) / 8, 2e-5, "pixel %d %d g %g", x, y, p[1]);
        }
    tgrid_free(t);
    done(&A);
}

Test(hider, constant_interpolation_uses_one_colour_per_micropolygon)
{
    /* ShadingInterpolation constant: a micropolygon takes the colour of
     * its first point (i, j), whatever the others are */
    setup A;
    begin(&A, 4, 4, 1, RY_PF_BOX, 1, 4, 1);
    start(&A);
    tgrid *t = plane(4, 1, 0, -1, 4, 2, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
    t->g.smooth = 0;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i <= 4; i++)
            t->C[j * 5 + i] = ry_v3(0.1f * i + 0.05f * j, 0, 0);
    ry_hide_grid(A.s, &t->g);
    finish(&A, NULL);
    for (int x = 0; x < 4; x++)
        cr_assert_float_eq(pix(&A, x, 0)[0], 0.1f * x, 1e-6, "pixel %d: %g", x, pix(&A, x, 0)[0]);
    tgrid_free(t);
    done(&A);
}

Test(hider, aovs_filtered_or_nearest)
{
    /* near grid with AOV 3 over the left half (depth 1), far grid with
     * AOV 7 over everything (depth 5); 2 x 2 samples at stratum centres */
    for (int nearest = 0; nearest < 2; nearest++) {
        setup A;
        begin(&A, 2, 2, 0, RY_PF_BOX, 1, 1, 1);
        A.cfg.naov = 1;
        tgrid *l = plane(1, 1, -1, -1, 0.5f, 2, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        tgrid *f = plane(1, 1, -1, -1, 2, 2, 5, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        for (int k = 0; k < 4; k++) {
            l->aov[k] = 3;
            f->aov[k] = 7;
        }
        l->g.aov = l->aov;
        f->g.aov = f->aov;
        render_two(&A, f, l);
        uint8_t nn[1] = {(uint8_t)nearest};
        /* render_two already filtered without the flag; filter again */
        finish(&A, nn);
        float v = A.px.aov[0];
        if (nearest)
            cr_assert_eq(v, 3, "nearest sample's value expected, got %g", v);
        else
            cr_assert_float_eq(v, 5, 1e-5, "mean of 3 3 7 7 expected, got %g", v);
        tgrid_free(l);
        tgrid_free(f);
        done(&A);
    }
}

/* The normalised filter of one pixel over samples at stratum centres,
 * computed here from the formula: the fraction of weight on samples in
 * pixel column `lit` as seen from pixel column `at`. */
static double weight_share(double (*f)(double d), int xs, int at, int lit, int reach)
{
    double all = 0, part = 0;
    for (int px = at - reach; px <= at + reach; px++)
        for (int k = 0; k < xs; k++) {
            double sx = px + (k + 0.5) / xs, d = sx - (at + 0.5);
            double w = f(d);
            all += w;
            if (px == lit)
                part += w;
        }
    return part / all;
}

static double tri2(double d) { return fabs(d) <= 1 ? 1 - fabs(d) : 0; }
static double gauss2(double d) { return fabs(d) <= 1 ? exp(-2 * d * d) : 0; }
static double box3(double d) { return fabs(d) <= 1.5 ? 1 : 0; }

Test(hider, filter_reaches_the_neighbouring_pixels)
{
    /* an opaque column exactly over pixel column 5 (x in [5, 6], all
     * rows): the y weights factor out, so a pixel's alpha is the share of
     * x weight on column 5's samples.  The hider reads its filter from a
     * table of 1024 entries per half width: 1e-3 covers that. */
    struct { ry_pixfilter_kind k; float w; double (*f)(double); } cases[] = {
        {RY_PF_TRIANGLE, 2, tri2}, {RY_PF_GAUSSIAN, 2, gauss2}, {RY_PF_BOX, 3, box3}};
    for (int c = 0; c < 3; c++) {
        setup A;
        begin(&A, 4, 4, 0, cases[c].k, cases[c].w, 10, 3);
        start(&A);
        tgrid *t = plane(1, 1, 5, -4, 6, 8, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        ry_hide_grid(A.s, &t->g);
        finish(&A, NULL);
        for (int x = 0; x < 10; x++) {
            double e = weight_share(cases[c].f, 4, x, 5, 3);
            cr_assert_float_eq(pix(&A, x, 1)[3], e, 1e-3, "filter %d pixel %d: %g, expected %g", c, x,
                               pix(&A, x, 1)[3], e);
        }
        tgrid_free(t);
        done(&A);
    }
}

/* Point-in-quad in double precision: 1 if (x, y) is strictly inside the
 * convex quad a b c d (either orientation). */
static int in_quad(const ry_vec3 q[4], double x, double y)
{
    int pos = 0, neg = 0;
    for (int k = 0; k < 4; k++) {
        const ry_vec3 *p = &q[k], *r = &q[(k + 1) % 4];
        double e = ((double)r->x - p->x) * (y - p->y) - ((double)r->y - p->y) * (x - p->x);
        pos += e > 0;
        neg += e < 0;
    }
    return pos == 4 || neg == 4;
}

/* A micropolygon is cut into (a b c) and (a c d); a sample within
 * rounding of the diagonal a-c must still be hit exactly once, so the two
 * triangles have to evaluate the diagonal's edge function identically
 * (with opposite signs).  Before hider.c did that (fd54935) about 3 % of
 * these quads lost their sample; the first one was a (76.8793488,
 * 34.1206474), b (77.7419434, 34.0585861), c (77.8456268, 33.1543732),
 * d (77.003479, 33.1889343) with the sample at (77.5, 33.5). */
Test(hider, samples_near_a_diagonal_are_hit_once)
{
    uint64_t st = 12345;
    int lost = 0, inside = 0;
    for (int it = 0; it < 20000; it++) {
        st = st * 6364136223846793005ull + 1442695040888963407ull;
        double r1 = (double)(st >> 11) * (1.0 / 9007199254740992.0);
        st = st * 6364136223846793005ull + 1442695040888963407ull;
        double r2 = (double)(st >> 11) * (1.0 / 9007199254740992.0);
        int px = 10 + (int)(r1 * 80), py = 10 + (int)(r2 * 80);
        float cx = (float)px + 0.5f, cy = (float)py + 0.5f;
        float t = 0.2f + 0.5f * (float)r1, s = 0.2f + 0.5f * (float)r2;
        setup A;
        begin(&A, 1, 1, 0, RY_PF_BOX, 1, 1, 1);
        A.s = ry_samples_new(&A.cfg);
        cr_assert_eq(ry_samples_begin(A.s, px, py, 1, 1), 0);
        tgrid *g = plane(1, 1, 0, 0, 1, 1, 1, ry_v3(1, 1, 1), ry_v3(1, 1, 1));
        /* points 0 1 3 2 are a b c d; the diagonal a-c runs through the
         * pixel centre (to float rounding of a and c) */
        g->R[0] = ry_v3(cx - t, cy + t, 1);
        g->R[1] = ry_v3(cx + 0.7f * s, cy + 0.9f * t, 1);
        g->R[3] = ry_v3(cx + s, cy - s, 1);
        g->R[2] = ry_v3(cx - 0.8f * t, cy - 0.9f * s, 1);
        ry_vec3 q[4] = {g->R[0], g->R[1], g->R[3], g->R[2]};
        if (in_quad(q, cx, cy)) {
            inside++;
            long h = ry_hide_grid(A.s, &g->g);
            lost += h == 0;
            cr_expect_eq(h, 1, "quad a (%.9g, %.9g) b (%.9g, %.9g) c (%.9g, %.9g) d (%.9g, %.9g): "
                         "%ld hits on the sample at (%g, %g)", q[0].x, q[0].y, q[1].x, q[1].y,
                         q[2].x, q[2].y, q[3].x, q[3].y, h, cx, cy);
        }
        tgrid_free(g);
        ry_samples_free(A.s);
        if (lost > 5)
            break;
    }
    cr_assert_gt(inside, 100, "only %d samples fell inside: the check saw too little", inside);
    cr_assert_eq(lost, 0, "%d samples lost (of %d inside)", lost, inside);
}
