/* t_dice.c: the split-or-dice decision alone, and the micropolygons the
 * dicer makes on real scenes.
 * SPDX-License-Identifier: Apache-2.0
 *
 * ry_plan_decide is a pure function of a few measured numbers, so its
 * expected answers are worked out here by hand or recomputed with
 * different arithmetic (log2/ceil in double instead of a doubling loop).
 *
 * The grid tests read a RIB scene, set the objects up the way render.c
 * does (object-to-camera matrix, orientation), walk every face's split
 * tree through ry_prim_bound / ry_prim_plan / ry_prim_split exactly as the
 * bucket loop would (the decisions are per node and do not depend on the
 * bucket), dice every leaf with ry_dice and measure the micropolygons in
 * raster space.  What a grid "should" be is the RenderMan meaning of
 * ShadingRate: a micropolygon covers at most that many pixels.  The dicer
 * (dice.c) also keeps micropolygons near square: sides of at most
 * sqrt(2 rate) pixels (sqrt(rate) before it halves the rate along the
 * shorter direction, when the area allows). */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera.h"
#include "dice.h"
#include "grid.h"
#include "prim.h"
#include "rib.h"
#include "testutil.h"

/* --- ry_plan_decide --------------------------------------------------------------- */

static ry_plan decide(float ulen, float vlen, float rate, int gridsize)
{
    ry_plan_in in;
    memset(&in, 0, sizeof in);
    in.ulen = ulen;
    in.vlen = vlen;
    in.shading_rate = rate;
    in.gridsize = gridsize;
    in.max_eyesplits = 10;
    ry_plan out;
    ry_plan_decide(&in, &out);
    return out;
}

Test(plan, a_primitive_that_cannot_split_is_diced_within_the_grid_size)
{
    /* 1000 x 10 px at rate 1 wants 1024 x 16 micropolygons, past 256: it
     * splits, unless it cannot, and then it is the largest grid allowed,
     * halving the direction of the shorter micropolygon side each time
     * (1024 x 16: 0.98 and 0.63 px, so v; then u, v, u, v, u): 128 x 2,
     * sides of 7.8 and 5 px, marked coarse */
    ry_plan_in in;
    memset(&in, 0, sizeof in);
    in.ulen = 1000;
    in.vlen = 10;
    in.shading_rate = 1;
    in.gridsize = 256;
    in.max_eyesplits = 10;
    ry_plan out;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_SPLIT_U);
    in.no_split = 1;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_DICE);
    cr_assert(out.nu == 128 && out.nv == 2, "%d x %d", out.nu, out.nv);
    cr_assert(out.coarse);
    /* crossing the eye plane it cannot split away from it: dropped */
    in.crosses_eye = 1;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_EYE_DROP);
}

Test(plan, splitting_stops_at_the_depth_limit_and_at_float_precision)
{
    ry_prim p = {0, 0, 0, 1, 0, 1, 0, 0};
    cr_assert(ry_prim_can_split(&p));
    /* halving [0, 1] along u 23 times leaves [1 - 2^-23, 1], whose
     * midpoint 1 - 2^-24 is still a float; once more, [1 - 2^-24, 1] has
     * none between its ends */
    for (int k = 0; k < 24; k++) {
        cr_assert(ry_prim_can_split(&p), "after %d splits", k);
        ry_prim kids[2];
        ry_prim_split(&p, RY_PLAN_SPLIT_U, kids);
        cr_assert_eq(kids[1].depth, k + 1);
        p = kids[1];
    }
    cr_assert_eq(p.u1 - p.u0, 0x1p-24f);
    cr_assert(!ry_prim_can_split(&p), "[%a, %a] split again", p.u0, p.u1);
    ry_prim q = {0, 0, 0, 1, 0, 1, 0, RY_MAX_SPLIT_DEPTH};
    cr_assert(!ry_prim_can_split(&q));
}

Test(plan, worked_examples)
{
    /* rate 1: sides of 1 pixel; 10 px -> 10 micropolygons -> 16; 3 -> 4 */
    ry_plan p = decide(10, 3, 1, 256);
    cr_assert_eq(p.kind, RY_PLAN_DICE);
    cr_assert_eq(p.nu, 16);
    cr_assert_eq(p.nv, 4);
    /* rate 4: sides of 2 px; 10/2 = 5 -> 8; 3/2 = 1.5 -> 2 */
    p = decide(10, 3, 4, 256);
    cr_assert_eq(p.kind, RY_PLAN_DICE);
    cr_assert_eq(p.nu, 8);
    cr_assert_eq(p.nv, 2);
    /* rate 0.25: sides of 0.5 px; 10/0.5 = 20 -> 32; 6 -> 8 */
    p = decide(10, 3, 0.25f, 256);
    cr_assert_eq(p.kind, RY_PLAN_DICE);
    cr_assert_eq(p.nu, 32);
    cr_assert_eq(p.nv, 8);
    /* exact powers of two are not rounded up: 16 px at rate 1 -> 16 */
    p = decide(16, 8, 1, 256);
    cr_assert_eq(p.nu, 16);
    cr_assert_eq(p.nv, 8);
    /* a point-sized or degenerate rectangle still gets one micropolygon */
    p = decide(0, 0, 1, 256);
    cr_assert_eq(p.kind, RY_PLAN_DICE);
    cr_assert_eq(p.nu, 1);
    cr_assert_eq(p.nv, 1);
}

Test(plan, grid_size_limit)
{
    /* 16 x 16 = 256 is exactly the default limit: dice */
    ry_plan p = decide(16, 16, 1, 256);
    cr_assert_eq(p.kind, RY_PLAN_DICE);
    /* 17 px -> 32 x 16 = 512 > 256: split across the longer direction (u) */
    p = decide(17, 16, 1, 256);
    cr_assert_eq(p.kind, RY_PLAN_SPLIT_U);
    p = decide(16, 17, 1, 256);
    cr_assert_eq(p.kind, RY_PLAN_SPLIT_V);
    /* a tie in micropolygon counts splits in u */
    p = decide(30, 30, 1, 256);
    cr_assert_eq(p.kind, RY_PLAN_SPLIT_U);
    /* the decision compares micropolygon counts, not raw lengths: 9 px in
     * u needs 16, 15 px in v needs 16 too, so the tie rule applies */
    p = decide(9, 15, 1, 64);
    cr_assert_eq(p.kind, RY_PLAN_SPLIT_U);
    /* a smaller limit: 8 x 8 = 64 fits 64, not 32 */
    cr_assert_eq(decide(8, 8, 1, 64).kind, RY_PLAN_DICE);
    cr_assert_eq(decide(8, 8, 1, 32).kind, RY_PLAN_SPLIT_U);
    /* gridsize 0 means the default 256 */
    cr_assert_eq(decide(16, 16, 1, 0).kind, RY_PLAN_DICE);
    cr_assert_eq(decide(32, 16, 1, 0).kind, RY_PLAN_SPLIT_U);
    /* a long thin strip: 1000 x 0.5 px needs 1024 x 1: split in u */
    cr_assert_eq(decide(1000, 0.5f, 1, 256).kind, RY_PLAN_SPLIT_U);
}

Test(plan, cull_and_eye_plane)
{
    ry_plan_in in;
    memset(&in, 0, sizeof in);
    ry_plan out;
    in.ulen = in.vlen = 5;
    in.shading_rate = 1;
    in.max_eyesplits = 3;
    in.culled = 1;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_CULL);
    /* culling wins over crossing the eye plane */
    in.crosses_eye = 1;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_CULL);
    in.culled = 0;
    /* crossing the eye plane splits whatever the size (lengths are in
     * camera units then), the longer way */
    in.ulen = 0.01f;
    in.vlen = 0.02f;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_SPLIT_V);
    in.ulen = 0.03f;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_SPLIT_U);
    /* ... until the allowed eye splits are used up: then drop */
    in.eyesplits = 2;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_SPLIT_U);
    in.eyesplits = 3;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_EYE_DROP);
    in.max_eyesplits = 0;
    in.eyesplits = 0;
    ry_plan_decide(&in, &out);
    cr_assert_eq(out.kind, RY_PLAN_EYE_DROP);
}

/* A deterministic generator for the property sweep. */
static uint64_t lcg_state = 88172645463325252ull;
static double urand(void)
{
    lcg_state ^= lcg_state << 13;
    lcg_state ^= lcg_state >> 7;
    lcg_state ^= lcg_state << 17;
    return (double)(lcg_state >> 11) * (1.0 / 9007199254740992.0);
}

/* Smallest power of two >= x, by logarithms (x > 0), at least 1. */
static long pow2_ceil(double x)
{
    if (x <= 1)
        return 1;
    long n = 1L << (int)ceil(log2(x));
    /* log2 of an exact power of two may round up: step back if half fits */
    if (n / 2 >= x)
        n /= 2;
    return n;
}

Test(plan, properties_over_random_inputs)
{
    static const int sizes[] = {16, 64, 256, 1024};
    for (int it = 0; it < 200000; it++) {
        float ulen = (float)(pow(10, urand() * 5 - 1.5) * (urand() < 0.05 ? 0 : 1));
        float vlen = (float)pow(10, urand() * 5 - 1.5);
        float rate = (float)pow(10, urand() * 3 - 1.5);
        int gs = sizes[it % 4];
        if (it & 1) {
            float t = ulen;
            ulen = vlen;
            vlen = t;
        }
        ry_plan p = decide(ulen, vlen, rate, gs);
        /* the side that ry_plan_decide uses, in the same float arithmetic,
         * so the comparison below is about the rounding rule only */
        float side = sqrtf(rate);
        long nu = pow2_ceil((double)(ulen / side)), nv = pow2_ceil((double)(vlen / side));
        if (nu > 65536) nu = 65536;
        if (nv > 65536) nv = 65536;
        if (nu * nv > gs) {
            cr_assert(p.kind == (nu >= nv ? RY_PLAN_SPLIT_U : RY_PLAN_SPLIT_V),
                      "ulen %g vlen %g rate %g gs %d: expected a split (%ld x %ld), got kind %d",
                      ulen, vlen, rate, gs, nu, nv, p.kind);
            continue;
        }
        cr_assert_eq(p.kind, RY_PLAN_DICE, "ulen %g vlen %g rate %g gs %d", ulen, vlen, rate, gs);
        cr_assert_eq(p.nu, nu, "ulen %g rate %g: nu %d, expected %ld", ulen, rate, p.nu, nu);
        cr_assert_eq(p.nv, nv, "vlen %g rate %g: nv %d, expected %ld", vlen, rate, p.nv, nv);
        /* the rule itself: powers of two, within the grid size, sides at
         * most sqrt(rate) on average, and no finer than needed */
        cr_assert((p.nu & (p.nu - 1)) == 0 && (p.nv & (p.nv - 1)) == 0);
        cr_assert((long)p.nu * p.nv <= gs);
        cr_assert(ulen / p.nu <= side * 1.000001f && vlen / p.nv <= side * 1.000001f);
        cr_assert(p.nu == 1 || ulen / (p.nu / 2) > side * 0.999999f);
        cr_assert(p.nv == 1 || vlen / (p.nv / 2) > side * 0.999999f);
    }
}

/* --- scenes and split trees ---------------------------------------------------------- */

typedef struct leaf {
    int obj, face;
    float u0, u1, v0, v1;
    int nu, nv;
} leaf;

typedef struct world {
    ry_scene *scene;
    ry_camera cam;
    ry_robj *objs;
    int nobjs;
    float margin;
    leaf *leaves;
    int nleaves, capleaves;
    int dropped;      /* eye-dropped or failed nodes */
} world;

static int take_scene(void *ud, ry_scene *s)
{
    world *w = ud;
    cr_assert_null(w->scene, "one frame expected");
    w->scene = s;
    return 0;
}

static float det3(const ry_mat4 *m)
{
    const float(*a)[4] = m->m;
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

static void walk(world *w, const ry_prim *p, const ry_rbound *b, float rate)
{
    const ry_robj *o = &w->objs[p->obj];
    ry_plan pl;
    int rc = ry_prim_plan(o, p, &w->cam, b, rate, w->scene->opt.gridsize,
                          w->scene->opt.eyesplits, &pl);
    cr_assert_eq(rc, 0, "plan failed on face %d", p->face);
    if (pl.kind == RY_PLAN_CULL)
        return;
    if (pl.kind == RY_PLAN_EYE_DROP) {
        w->dropped++;
        return;
    }
    if (pl.kind == RY_PLAN_DICE) {
        if (w->nleaves == w->capleaves) {
            w->capleaves = w->capleaves ? 2 * w->capleaves : 256;
            w->leaves = realloc(w->leaves, (size_t)w->capleaves * sizeof *w->leaves);
        }
        w->leaves[w->nleaves++] = (leaf){p->obj, p->face, p->u0, p->u1, p->v0, p->v1, pl.nu, pl.nv};
        return;
    }
    ry_prim kid[2];
    ry_prim_split(p, pl.kind, kid);
    for (int k = 0; k < 2; k++) {
        if (b->crosses_eye)
            kid[k].eyesplits++;
        ry_rbound kb;
        if (ry_prim_bound(o, &kid[k], &w->cam, w->margin, &kb) != 0 || kb.culled)
            continue;
        walk(w, &kid[k], &kb, rate);
    }
}

/* Reads the scene and collects the diced leaves of every face. */
static void world_load(world *w, const char *rib, float rate_override)
{
    memset(w, 0, sizeof *w);
    ry_err err;
    FILE *quiet = fopen("/dev/null", "w");
    ry_log *log = ry_log_new(quiet, RY_QUIET);
    int rc = ry_rib_read_buffer("dice.rib", rib, strlen(rib), NULL, take_scene, w, log, &err);
    ry_log_free(log);
    fclose(quiet);
    cr_assert(rc >= 0, "%s", err.msg);
    cr_assert_not_null(w->scene);
    const ry_options *opt = &w->scene->opt;
    cr_assert_eq(ry_camera_setup(&w->cam, opt, &err), 0, "%s", err.msg);
    /* render.c: margin = ceil(filter radius), bounds grown by margin + 1 */
    float fw = opt->filter_width[0] > 0 ? opt->filter_width[0] : 1;
    float fh = opt->filter_width[1] > 0 ? opt->filter_width[1] : 1;
    w->margin = ceilf(0.5f * fmaxf(fw, fh)) + 1;
    w->nobjs = w->scene->nobjects;
    w->objs = calloc((size_t)w->nobjs, sizeof *w->objs);
    for (int k = 0; k < w->nobjs; k++) {
        const ry_object *ob = &w->scene->objects[k];
        ry_robj *o = &w->objs[k];
        cr_assert_eq(ry_robj_geometry(o, ob, &err), 0, "%s", err.msg);
        o->to_camera = ry_mat_mul(&ob->attrs.object_to_world, &opt->world_to_camera);
        o->flip_normals = (det3(&o->to_camera) < 0) != (ob->attrs.reverse_orientation != 0);
        float rate = rate_override > 0 ? rate_override : ob->attrs.shading_rate;
        for (int face = 0; face < o->nfaces; face++) {
            if (o->osd && ry_osd_ptex_is_hole(o->osd, face))
                continue;
            ry_prim p = {k, face, 0, 1, 0, 1, 0, 0};
            ry_rbound b;
            if (ry_prim_bound(o, &p, &w->cam, w->margin, &b) != 0 || b.culled)
                continue;
            walk(w, &p, &b, rate);
        }
    }
}

static void world_free(world *w)
{
    for (int k = 0; k < w->nobjs; k++)
        ry_robj_release(&w->objs[k]);
    free(w->objs);
    free(w->leaves);
    ry_scene_free(w->scene);
}

/* The largest micropolygon of every diced grid, in raster space. */
typedef struct mpstats {
    double max_side;   /* longest u or v side, pixels */
    double max_area;   /* largest quad area, pixels^2 */
    long n, over_side, over_area;
    leaf worst;
} mpstats;

static double quad_area(ry_vec3 a, ry_vec3 b, ry_vec3 c, ry_vec3 d)
{
    /* shoelace over a b c d */
    double s = (double)a.x * b.y - (double)b.x * a.y + (double)b.x * c.y - (double)c.x * b.y +
               (double)c.x * d.y - (double)d.x * c.y + (double)d.x * a.y - (double)a.x * d.y;
    return fabs(0.5 * s);
}

static double dist2d(ry_vec3 a, ry_vec3 b)
{
    return hypot((double)a.x - b.x, (double)a.y - b.y);
}

/* Measures only micropolygons with a corner inside the image (those are
 * the ones the shading rate is about; grids straddle the frame edge). */
static void measure(world *w, float rate, mpstats *st)
{
    memset(st, 0, sizeof *st);
    double side = sqrt(2 * rate); /* the longest side the dicer allows */
    for (int k = 0; k < w->nleaves; k++) {
        const leaf *L = &w->leaves[k];
        const ry_robj *o = &w->objs[L->obj];
        ry_prim p = {L->obj, L->face, L->u0, L->u1, L->v0, L->v1, 0, 0};
        ry_grid g;
        cr_assert_eq(ry_dice(o, &p, &w->cam, L->nu, L->nv, RY_VAR_P, &g), 0);
        cr_assert_eq(g.nu, L->nu);
        cr_assert_eq(g.nv, L->nv);
        int W = g.nu + 1;
        ry_vec3 *R = malloc((size_t)g.npts * sizeof *R);
        for (int i = 0; i < g.npts; i++)
            R[i] = ry_camera_raster(&w->cam, g.P[i]);
        for (int j = 0; j < g.nv; j++)
            for (int i = 0; i < g.nu; i++) {
                ry_vec3 a = R[j * W + i], b = R[j * W + i + 1], c = R[(j + 1) * W + i + 1],
                        d = R[(j + 1) * W + i];
                int in = 0;
                ry_vec3 q[4] = {a, b, c, d};
                for (int m = 0; m < 4; m++)
                    in |= q[m].x >= 0 && q[m].x <= w->cam.xres && q[m].y >= 0 &&
                          q[m].y <= w->cam.yres;
                if (!in)
                    continue;
                st->n++;
                double s = fmax(fmax(dist2d(a, b), dist2d(d, c)), fmax(dist2d(a, d), dist2d(b, c)));
                double ar = quad_area(a, b, c, d);
                if (s > st->max_side) {
                    st->max_side = s;
                    st->worst = *L;
                }
                st->max_area = fmax(st->max_area, ar);
                st->over_side += s > side * 1.0001;
                st->over_area += ar > rate * 1.0001;
            }
        free(R);
        ry_grid_free(&g);
    }
}

/* A unit square facing an orthographic camera, 100 pixels a unit
 * (ScreenWindow 2 x 1.5 units over 200 x 150 pixels), at an offset that
 * puts no edge on a pixel boundary. */
static const char square_rib[] =
    "Format 200 150 1\n"
    "ScreenWindow -1 1 -0.75 0.75\n"
    "WorldBegin\n"
    "PointsPolygons [4] [0 1 2 3] \"P\" [-0.3766 -0.4433 1  0.6234 -0.4433 1  "
    "0.6234 0.5567 1  -0.3766 0.5567 1]\n"
    "WorldEnd\n";

/* The same square turned 35 degrees in the image plane and tilted 50
 * degrees away from the viewer about its own x axis: still flat and seen
 * through an affine projection, so every micropolygon of a grid is the
 * same parallelogram. */
static const char tilted_rib[] =
    "Format 200 150 1\n"
    "ScreenWindow -1 1 -0.75 0.75\n"
    "Translate 0.05 -0.02 3\n"
    "Rotate 35 0 0 1\n"
    "Rotate 50 1 0 0\n"
    "WorldBegin\n"
    "PointsPolygons [4] [0 1 2 3] \"P\" [-0.5 -0.5 0  0.5 -0.5 0  0.5 0.5 0  -0.5 0.5 0]\n"
    "WorldEnd\n";

Test(dice, square_micropolygons_match_the_shading_rate)
{
    /* 100 px a side.  Sides of at most sqrt(rate) px, the count rounded
     * up to a power of two: 100 -> 128 (rate 1), 50 -> 64 (4), 200 -> 256
     * (0.25), 70.7 -> 128 (2), 81.6 -> 128 (1.5).  Then one direction's
     * rate is halved if the micropolygon twice as long is still within the
     * area and within sqrt(2 rate) a side: 2 x 0.78125^2 = 1.22 px^2 is
     * over 1 but within 2 and 1.5 (1.5625 px < sqrt(3), sqrt(4));
     * 2 x 1.5625^2 = 4.88 > 4 and 2 x 0.390625^2 = 0.305 > 0.25. */
    static const float rates[] = {1, 4, 0.25f, 2, 1.5f};
    static const long expect_n[] = {128 * 128, 64 * 64, 256 * 256, 64 * 128, 64 * 128};
    static const double expect_side[] = {100.0 / 128, 100.0 / 64, 100.0 / 256, 100.0 / 64,
                                         100.0 / 64};
    static const double expect_area[] = {1e4 / (128 * 128), 1e4 / (64 * 64), 1e4 / (256 * 256),
                                         1e4 / (64 * 128), 1e4 / (64 * 128)};
    for (int r = 0; r < 5; r++) {
        world w;
        world_load(&w, square_rib, rates[r]);
        mpstats st;
        measure(&w, rates[r], &st);
        cr_assert_eq(w.dropped, 0);
        cr_assert_eq(st.n, expect_n[r], "rate %g: %ld micropolygons", rates[r], st.n);
        cr_assert_float_eq(st.max_side, expect_side[r], 1e-4, "rate %g: side %g, expected %g",
                           rates[r], st.max_side, expect_side[r]);
        cr_assert_float_eq(st.max_area, expect_area[r], 1e-4, "rate %g: area %g, expected %g",
                           rates[r], st.max_area, expect_area[r]);
        cr_assert_eq(st.over_side, 0);
        cr_assert_eq(st.over_area, 0);
        world_free(&w);
    }
}

Test(dice, affine_view_of_a_flat_face_never_exceeds_the_rate)
{
    /* With an affine projection the dicer's length estimate is exact, so
     * areas within the rate and sides within sqrt(2 rate) must hold
     * everywhere. */
    static const float rates[] = {1, 4, 0.25f, 0.5f};
    for (int r = 0; r < 4; r++) {
        world w;
        world_load(&w, tilted_rib, rates[r]);
        mpstats st;
        measure(&w, rates[r], &st);
        cr_assert_gt(st.n, 1000);
        cr_assert_leq(st.max_side, sqrt(2 * rates[r]) * 1.0001, "rate %g: side %g", rates[r],
                      st.max_side);
        cr_assert_leq(st.max_area, rates[r] * 1.0001, "rate %g: area %g", rates[r], st.max_area);
        world_free(&w);
    }
}

/* Scenes where the projection is not affine or the surface is curved. */
static char *default_scene_small(void)
{
    char *def = tu_read_file("scenes/default/default.rib", NULL);
    cr_assert_not_null(def);
    char *f = strstr(def, "Format 640 480 1");
    cr_assert_not_null(f, "the default scene's Format line moved");
    memcpy(f, "Format 320 240 1", 16);
    return def;
}

static const char sphere_rib[] =
    "Format 160 120 1\n"
    "Projection \"perspective\" \"fov\" [40]\n"
    "Translate 0 0 3.2\n"
    "WorldBegin\n"
    "Sphere 1 -1 1 360\n"
    "WorldEnd\n";

/* A ground plane seen at a grazing angle: 0.5 to 60 units deep. */
static const char grazing_rib[] =
    "Format 160 120 1\n"
    "Projection \"perspective\" \"fov\" [50]\n"
    "Translate 0 -1 0\n"
    "WorldBegin\n"
    "PointsPolygons [4] [0 1 2 3] \"P\" [-20 0 0.5  20 0 0.5  20 0 60  -20 0 60]\n"
    "WorldEnd\n";

/* The test grid's chords underestimate where the projected speed along a
 * row is not constant (perspective foreshortening, curvature): before the
 * dicer measured its planned lattice, the default scene at 320x240 had
 * sides up to 1.47 px and areas up to 1.35 px^2 at rate 1, the sphere sides
 * up to 1.55 px, the grazing plane 1.86 px.  ry_prim_plan now checks the
 * lattice and refines, so every area is within the rate and every side
 * within sqrt(2 rate). */
Test(dice, perspective_micropolygons_within_rate)
{
    char *def = default_scene_small();
    const char *scenes[] = {def, sphere_rib, grazing_rib};
    static const float rates[] = {1, 4, 0.25f};
    for (int s = 0; s < 3; s++)
        for (int r = 0; r < 3; r++) {
            world w;
            world_load(&w, scenes[s], rates[r]);
            mpstats st;
            measure(&w, rates[r], &st);
            cr_expect_leq(st.max_side, sqrt(2 * rates[r]) * 1.0001,
                          "scene %d rate %g: a side of %.3f px (%ld of %ld too long)", s,
                          rates[r], st.max_side, st.over_side, st.n);
            cr_expect_leq(st.max_area, rates[r] * 1.0001,
                          "scene %d rate %g: an area of %.3f px^2 (%ld of %ld too large)", s,
                          rates[r], st.max_area, st.over_area, st.n);
            world_free(&w);
        }
    free(def);
}

static int is_pow2(int n) { return n > 0 && (n & (n - 1)) == 0; }

/* 1 if x = k / 2^m for some integers with m <= 24 (float-exact dyadic). */
static int is_dyadic(float x)
{
    double s = (double)x * 16777216.0;
    return s == floor(s);
}

Test(dice, grids_are_dyadic_and_within_the_grid_size)
{
    char *def = default_scene_small();
    const char *scenes[] = {square_rib, tilted_rib, def, sphere_rib, grazing_rib};
    for (int s = 0; s < 5; s++) {
        world w;
        world_load(&w, scenes[s], 0);
        cr_assert_gt(w.nleaves, 0);
        for (int k = 0; k < w.nleaves; k++) {
            const leaf *L = &w.leaves[k];
            cr_assert(is_pow2(L->nu) && is_pow2(L->nv), "scene %d: %d x %d", s, L->nu, L->nv);
            cr_assert_leq((long)L->nu * L->nv, w.scene->opt.gridsize);
            cr_assert(L->u0 >= 0 && L->u1 <= 1 && L->v0 >= 0 && L->v1 <= 1);
            cr_assert(is_dyadic(L->u0) && is_dyadic(L->u1) && is_dyadic(L->v0) && is_dyadic(L->v1));
            /* du is constant and dyadic, so every grid line is a face
             * parameter line k * du */
            cr_assert(is_dyadic((L->u1 - L->u0) / L->nu) && is_dyadic((L->v1 - L->v0) / L->nv));
        }
        world_free(&w);
    }
    free(def);
}

/* Pairs of diced rectangles of one face that share a stretch of edge;
 * along that stretch each side has its own spacing (dv for an edge of
 * constant u, du for one of constant v). */
typedef struct edge_pairs {
    long pairs, unequal, incompatible;
} edge_pairs;

static void shared_edges(const world *w, edge_pairs *e, int check_points)
{
    memset(e, 0, sizeof *e);
    for (int a = 0; a < w->nleaves; a++)
        for (int b = 0; b < w->nleaves; b++) {
            const leaf *A = &w->leaves[a], *B = &w->leaves[b];
            if (a == b || A->obj != B->obj || A->face != B->face)
                continue;
            double sa, sb;
            if (A->u1 == B->u0 && A->v0 < B->v1 && B->v0 < A->v1) {
                sa = (double)(A->v1 - A->v0) / A->nv;
                sb = (double)(B->v1 - B->v0) / B->nv;
            } else if (A->v1 == B->v0 && A->u0 < B->u1 && B->u0 < A->u1) {
                sa = (double)(A->u1 - A->u0) / A->nu;
                sb = (double)(B->u1 - B->u0) / B->nu;
            } else {
                continue;
            }
            e->pairs++;
            e->unequal += sa != sb;
            double ratio = sa > sb ? sa / sb : sb / sa;
            e->incompatible += ratio != exp2(round(log2(ratio)));
            if (!check_points)
                continue;
            /* the points both grids put on the shared stretch are the same
             * points, to the bit */
            const ry_robj *o = &w->objs[A->obj];
            ry_prim pa = {A->obj, A->face, A->u0, A->u1, A->v0, A->v1, 0, 0};
            ry_prim pb = {B->obj, B->face, B->u0, B->u1, B->v0, B->v1, 0, 0};
            ry_grid ga, gb;
            cr_assert_eq(ry_dice(o, &pa, &w->cam, A->nu, A->nv, RY_VAR_P, &ga), 0);
            cr_assert_eq(ry_dice(o, &pb, &w->cam, B->nu, B->nv, RY_VAR_P, &gb), 0);
            int common = 0;
            for (int i = 0; i < ga.npts; i++)
                for (int j = 0; j < gb.npts; j++)
                    if (ga.u[i] == gb.u[j] && ga.v[i] == gb.v[j]) {
                        common++;
                        cr_assert(memcmp(&ga.P[i], &gb.P[j], sizeof(ry_vec3)) == 0,
                                  "face %d (%g, %g): the two grids disagree", A->face, ga.u[i],
                                  ga.v[i]);
                    }
            cr_assert_geq(common, 2, "neighbours with no common point");
            ry_grid_free(&ga);
            ry_grid_free(&gb);
        }
}

Test(dice, neighbouring_grids_of_a_face_are_compatible)
{
    /* power-of-two spacings on dyadic rectangles: every point of the
     * coarser side of a shared edge is a point of the finer side, and
     * those points are computed to the same bits */
    char *def = default_scene_small();
    char *fmt = strstr(def, "Format 320 240 1");
    memcpy(fmt, "Format 160 120 1", 16); /* the point check is quadratic in leaves */
    const char *scenes[] = {square_rib, def, sphere_rib};
    for (int s = 0; s < 3; s++) {
        world w;
        world_load(&w, scenes[s], 0);
        edge_pairs e;
        shared_edges(&w, &e, 1);
        cr_assert_gt(e.pairs, 0);
        cr_assert_eq(e.incompatible, 0, "scene %d: %ld of %ld pairs", s, e.incompatible, e.pairs);
        world_free(&w);
    }
    free(def);
}

/* Each rectangle picks nu and nv from its own measurements, so two halves
 * of one face that share an edge can dice it at different power-of-two
 * rates: a T-junction on every other point of the finer side, which cracks
 * once the surface is curved.  No rule that looks at one rectangle alone can
 * prevent that when the neighbour is split further, so the renderer
 * stitches instead (ry_stitch_edge): the finer side's in-between points
 * move onto the coarser side's raster segments, which gives both sides of
 * every shared edge the same effective rate.  This test stitches the
 * leaves exactly as render.c does and checks that each side's points lie
 * on the other side's edge polyline; unstitched, the curved scenes miss
 * by the chords' sagitta, which shows the check can fail. */
typedef struct edge_check {
    long pairs, unequal;
    double worst;   /* largest distance of a point from the other side's polyline, px */
} edge_check;

/* Raster point of the edge polyline of grid g (edge k: 0 bottom 1 top 2
 * left 3 right) at parameter t along it, by linear interpolation. */
static ry_vec3 on_edge(const ry_vec3 *R, const ry_grid *g, int k, float lo, float step, float t)
{
    int W = g->nu + 1, n = k < 2 ? g->nu : g->nv;
    int first = k == 0 ? 0 : k == 1 ? g->nv * W : k == 2 ? 0 : g->nu;
    int stride = k < 2 ? 1 : W;
    float x = (t - lo) / step;
    int j = (int)floorf(x);
    if (j < 0)
        j = 0;
    if (j >= n)
        j = n - 1;
    float f = x - (float)j;
    ry_vec3 A = R[first + j * stride], B = R[first + (j + 1) * stride];
    return ry_add(A, ry_scale(ry_sub(B, A), f));
}

static void raster(const world *w, const ry_grid *g, ry_vec3 *R)
{
    for (int i = 0; i < g->npts; i++)
        R[i] = ry_camera_raster(&w->cam, g->P[i]);
}

static void check_shared_edges(const world *w, int stitch, edge_check *ec)
{
    memset(ec, 0, sizeof *ec);
    for (int a = 0; a < w->nleaves; a++)
        for (int b = 0; b < w->nleaves; b++) {
            const leaf *A = &w->leaves[a], *B = &w->leaves[b];
            if (a == b || A->obj != B->obj || A->face != B->face)
                continue;
            int ka, kb; /* A's edge and B's edge that are shared */
            float lo, hi;
            if (A->u1 == B->u0 && A->v0 < B->v1 && B->v0 < A->v1) {
                ka = 3; kb = 2;
                lo = fmaxf(A->v0, B->v0); hi = fminf(A->v1, B->v1);
            } else if (A->v1 == B->v0 && A->u0 < B->u1 && B->u0 < A->u1) {
                ka = 1; kb = 0;
                lo = fmaxf(A->u0, B->u0); hi = fminf(A->u1, B->u1);
            } else {
                continue;
            }
            ec->pairs++;
            const ry_robj *o = &w->objs[A->obj];
            ry_prim pa = {A->obj, A->face, A->u0, A->u1, A->v0, A->v1, 0, 0};
            ry_prim pb = {B->obj, B->face, B->u0, B->u1, B->v0, B->v1, 0, 0};
            ry_grid ga, gb;
            cr_assert_eq(ry_dice(o, &pa, &w->cam, A->nu, A->nv, RY_VAR_P, &ga), 0);
            cr_assert_eq(ry_dice(o, &pb, &w->cam, B->nu, B->nv, RY_VAR_P, &gb), 0);
            ry_vec3 *Ra = malloc((size_t)ga.npts * sizeof *Ra), *Rb = malloc((size_t)gb.npts * sizeof *Rb);
            raster(w, &ga, Ra);
            raster(w, &gb, Rb);
            int vert = ka >= 2;
            float la = vert ? A->v0 : A->u0, lb = vert ? B->v0 : B->u0;
            float sa = vert ? ga.dv : ga.du, sb = vert ? gb.dv : gb.du;
            ec->unequal += sa != sb;
            if (stitch) {
                /* each side against the other, as the renderer does */
                ry_edge_seg segb = {vert ? B->v0 : B->u0, vert ? B->v1 : B->u1, sb};
                ry_edge_seg sega = {vert ? A->v0 : A->u0, vert ? A->v1 : A->u1, sa};
                int Wa = ga.nu + 1, Wb = gb.nu + 1;
                ry_stitch_edge(Ra, ka == 3 ? ga.nu : ga.nv * Wa, ka == 3 ? Wa : 1,
                               vert ? ga.nv : ga.nu, la, sa, &segb, 1);
                ry_stitch_edge(Rb, 0, kb == 2 ? Wb : 1, vert ? gb.nv : gb.nu, lb, sb, &sega, 1);
            }
            /* every point of either side on the shared stretch lies on the
             * other side's polyline */
            for (int side = 0; side < 2; side++) {
                float step = side ? sb : sa, l0 = side ? lb : la;
                for (float t = l0; t <= hi + 0.5f * step; t += step) {
                    if (t < lo - 0.5f * step || t > hi + 0.5f * step)
                        continue;
                    ry_vec3 p = side ? on_edge(Rb, &gb, kb, lb, sb, t) : on_edge(Ra, &ga, ka, la, sa, t);
                    ry_vec3 q = side ? on_edge(Ra, &ga, ka, la, sa, t) : on_edge(Rb, &gb, kb, lb, sb, t);
                    double d = hypot((double)p.x - q.x, (double)p.y - q.y);
                    if (d > ec->worst)
                        ec->worst = d;
                }
            }
            free(Ra);
            free(Rb);
            ry_grid_free(&ga);
            ry_grid_free(&gb);
        }
}

/* A sphere diced coarsely (4-pixel micropolygons) so chords visibly cut
 * the curve. */
static const char coarse_sphere_rib[] =
    "Format 160 120 1\n"
    "Projection \"perspective\" \"fov\" [40]\n"
    "ShadingRate 16\n"
    "Translate 0 0 3.2\n"
    "WorldBegin\n"
    "Sphere 1 -1 1 360\n"
    "WorldEnd\n";

Test(dice, shared_edges_of_a_face_get_equal_effective_rates_by_stitching)
{
    char *def = default_scene_small();
    char *fmt = strstr(def, "Format 320 240 1");
    memcpy(fmt, "Format 160 120 1", 16); /* the pair search is quadratic in leaves */
    const char *scenes[] = {square_rib, def, sphere_rib, coarse_sphere_rib};
    double unstitched_worst = 0;
    for (int s = 0; s < 4; s++) {
        world w;
        world_load(&w, scenes[s], 0);
        edge_check raw, st;
        check_shared_edges(&w, 0, &raw);
        check_shared_edges(&w, 1, &st);
        cr_assert_gt(st.pairs, 0);
        cr_expect_lt(st.worst, 1e-3, "scene %d: after stitching a shared edge is %g px apart "
                     "(%ld of %ld pairs diced at different rates)", s, st.worst, st.unequal, st.pairs);
        if (raw.worst > unstitched_worst)
            unstitched_worst = raw.worst;
        world_free(&w);
    }
    /* the check bites: without stitching the coarse sphere's T-junctions
     * are visibly off the neighbour's chords */
    cr_expect_gt(unstitched_worst, 0.01, "unstitched worst %g px", unstitched_worst);
    free(def);
}

Test(dice, eye_splits_terminate)
{
    /* a plane through the eye itself, tilted into view: the part around
     * the eye crosses the eye plane however finely it is split, so it is
     * split at most eyesplits times and then dropped; everything kept lies
     * in front of the eye.  (A plane below the eye stops crossing in view
     * after a few splits: the rest of its crossing is out of view and
     * culled.) */
    static const char rib[] =
        "Format 64 48 1\n"
        "Projection \"perspective\" \"fov\" [60]\n"
        "Option \"limits\" \"eyesplits\" [6]\n"
        "Rotate 10 1 0 0\n"
        "WorldBegin\n"
        "PointsPolygons [4] [0 1 2 3] \"P\" [-5 0 -5  5 0 -5  5 0 20  -5 0 20]\n"
        "WorldEnd\n";
    world w;
    world_load(&w, rib, 0);
    cr_assert_eq(w.scene->opt.eyesplits, 6);
    cr_assert_gt(w.nleaves, 0);
    cr_assert_gt(w.dropped, 0, "some part of the plane touches the eye plane");
    /* a binary tree of eye splits 6 deep has at most 2^6 dropped leaves */
    cr_assert_leq(w.dropped, 64);
    for (int k = 0; k < w.nleaves; k++) {
        const leaf *L = &w.leaves[k];
        ry_prim p = {L->obj, L->face, L->u0, L->u1, L->v0, L->v1, 0, 0};
        ry_grid g;
        cr_assert_eq(ry_dice(&w.objs[0], &p, &w.cam, L->nu, L->nv, RY_VAR_P, &g), 0);
        for (int i = 0; i < g.npts; i++)
            cr_assert_gt(g.P[i].z, 0, "a diced point behind the eye");
        ry_grid_free(&g);
    }
    world_free(&w);
}

/* The quadrics' bounds hold their surfaces: for random rectangles of each
 * kind's (u, v), every point of a dense lattice over the rectangle lies in
 * the box of the hull's points.  Shapes chosen to curve every way: a
 * half-turn torus across its inner equator, a paraboloid from its apex, a
 * hyperboloid whose line is skew to the axis. */
Test(dice, quadric_hulls_hold_the_surface)
{
    static const ry_quadric qs[] = {
        {RY_Q_CYLINDER, {1.5f, -1, 2}, 300, {0}},    {RY_Q_CONE, {2, 1}, 360, {0}},
        {RY_Q_DISK, {0.5f, 2}, -270, {0}},           {RY_Q_PARABOLOID, {1, 0, 2}, 360, {0}},
        {RY_Q_HYPERBOLOID, {1, -1, -1, 0.5f, 1, 1}, 360, {0}},
        {RY_Q_TORUS, {2, 0.5f, -90, 270}, 180, {0}},
    };
    uint64_t seed = 12345;
    for (size_t k = 0; k < sizeof qs / sizeof *qs; k++) {
        ry_object ob;
        memset(&ob, 0, sizeof ob);
        ob.kind = RY_GEOM_QUADRIC;
        ob.u.quadric = qs[k];
        ry_robj o;
        memset(&o, 0, sizeof o);
        ry_err err;
        cr_assert_eq(ry_robj_geometry(&o, &ob, &err), 0, "%s", err.msg);
        for (int r = 0; r < 200; r++) {
            float c[4];
            for (int i = 0; i < 4; i++) {
                seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                c[i] = (float)((seed >> 40) & 0xffffff) / 16777216.0f;
            }
            float u0 = fminf(c[0], c[1]), u1 = fmaxf(c[0], c[1]);
            float v0 = fminf(c[2], c[3]), v1 = fmaxf(c[2], c[3]);
            if (r % 4 == 0)
                v0 = 0; /* the apex, the tip, the centre */
            ry_vec3 hull[64];
            int nh = o.ops->hull(&o, 0, u0, u1, v0, v1, hull, 64);
            cr_assert(nh > 0 && nh <= 64);
            ry_box3 b = ry_box_empty();
            for (int h = 0; h < nh; h++)
                ry_box_add(&b, hull[h]);
            enum { N = 33 };
            float uu[N * N], vv[N * N];
            ry_vec3 P[N * N];
            for (int j = 0; j < N; j++)
                for (int i = 0; i < N; i++) {
                    uu[j * N + i] = u0 + (u1 - u0) * i / (N - 1);
                    vv[j * N + i] = v0 + (v1 - v0) * j / (N - 1);
                }
            cr_assert_eq(o.ops->eval(&o, 0, N * N, uu, vv, P, NULL, NULL), 0);
            for (int i = 0; i < N * N; i++) {
                const float e = 1e-5f;
                cr_assert(P[i].x >= b.lo.x - e && P[i].x <= b.hi.x + e && P[i].y >= b.lo.y - e &&
                              P[i].y <= b.hi.y + e && P[i].z >= b.lo.z - e && P[i].z <= b.hi.z + e,
                          "quadric %zu, rectangle [%g %g] x [%g %g]: (%g %g %g) outside the hull",
                          k, u0, u1, v0, v1, P[i].x, P[i].y, P[i].z);
            }
        }
        ry_robj_release(&o);
    }
}

/* --- normals of moved points ------------------------------------------------------ */

/* The height field z = A sin(2 pi x) sin(2 pi y), sampled on the lattices
 * of two grids side by side, x in [1/4, 3/4] and [3/4, 5/4] (8 x 8 each,
 * as a displaced face split in two; they meet where the field curves
 * most): the normals the renderer makes from the points after
 * displacement.  Its true normal is (-dz/dx, -dz/dy, 1).
 * Where the grids meet, each differences from its own side; a lighting
 * seam is the two disagreeing there.  Both grids' normals at each point
 * of the shared column must be as close to each other as the inside
 * points are to the truth (both are second-order differences); one-sided
 * first-order ones were off by half a step times the curvature, in
 * opposite directions on the two sides. */
static double angle_deg(ry_vec3 a, ry_vec3 b)
{
    double c = ry_dot(ry_norm(a), ry_norm(b));
    return acos(c > 1 ? 1 : c < -1 ? -1 : c) * 180 / M_PI;
}

static ry_vec3 height_normal(double A, double x, double y)
{
    double k = 2 * M_PI;
    return (ry_vec3){(float)(-A * k * cos(k * x) * sin(k * y)),
                     (float)(-A * k * sin(k * x) * cos(k * y)), 1};
}

Test(dice, grids_meeting_at_an_edge_make_the_same_normal_there)
{
    enum { N = 8 };
    const double A = 0.05, h = 0.5 / N;
    ry_vec3 P[2][(N + 1) * (N + 1)], Nn[2][(N + 1) * (N + 1)];
    for (int g = 0; g < 2; g++) {
        for (int j = 0; j <= N; j++)
            for (int i = 0; i <= N; i++) {
                double x = 0.25 + 0.5 * g + i * h, y = j * 2 * h;
                P[g][j * (N + 1) + i] = (ry_vec3){(float)x, (float)y,
                                                  (float)(A * sin(2 * M_PI * x) * sin(2 * M_PI * y))};
            }
        ry_grid_lattice_normals(P[g], N, N, 0, Nn[g]);
    }
    double inside = 0, border = 0, seam = 0;
    for (int g = 0; g < 2; g++)
        for (int j = 0; j <= N; j++)
            for (int i = 0; i <= N; i++) {
                double x = 0.25 + 0.5 * g + i * h, y = j * 2 * h;
                double e = angle_deg(Nn[g][j * (N + 1) + i], height_normal(A, x, y));
                int on_border = i == 0 || i == N || j == 0 || j == N;
                if (on_border && e > border)
                    border = e;
                if (!on_border && e > inside)
                    inside = e;
            }
    for (int j = 0; j <= N; j++) {
        double e = angle_deg(Nn[0][j * (N + 1) + N], Nn[1][j * (N + 1)]);
        if (e > seam)
            seam = e;
    }
    cr_expect_gt(inside, 0, "the lattice is coarse enough to differ from the truth");
    cr_expect_leq(seam, inside, "the grids' normals differ by %g degrees along their shared "
                  "edge; the inside is within %g of the truth", seam, inside);
    cr_expect_leq(border, 2 * inside, "the border is %g degrees off the truth, the inside %g",
                  border, inside);
}
