/* t_polytri.c: triangles of polygons with holes (reyes/polytri.c).
 *
 * Every check is geometric and independent of how the cut is made: the
 * triangles' areas add up to the polygon's (outer area minus holes'), each
 * keeps the outer loop's orientation, none has a corner inside a hole or
 * its centroid outside the polygon, and there are corners + 2 holes - 2 of
 * them (any triangulation of a polygon with h holes has that many). */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "polytri.h"

/* Signed area of the loop's projection on z (the tests' loops lie in
 * planes z = const, or are turned into x-z). */
static double loop_area(const double (*p)[2], int n)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1];
    return s / 2;
}

static int inside(const double (*p)[2], int n, double x, double y)
{
    int c = 0;
    for (int i = 0, j = n - 1; i < n; j = i++)
        if ((p[i][1] > y) != (p[j][1] > y) &&
            x < (p[j][0] - p[i][0]) * (y - p[i][1]) / (p[j][1] - p[i][1]) + p[i][0])
            c = !c;
    return c;
}

/* Triangulates the loops (2D, in the plane z = 0) and checks the rules
 * above; want_clean: what *clean must say. */
static void check(const double (*const *loops)[2], const int *n, int nloops, int want_clean)
{
    int total = 0;
    for (int l = 0; l < nloops; l++)
        total += n[l];
    float *pts = malloc(sizeof(float) * 3 * (size_t)total);
    double (*flat)[2] = malloc(sizeof *flat * (size_t)total);
    for (int l = 0, c = 0; l < nloops; l++)
        for (int i = 0; i < n[l]; i++, c++) {
            pts[3 * c] = (float)loops[l][i][0];
            pts[3 * c + 1] = (float)loops[l][i][1];
            pts[3 * c + 2] = 0;
            flat[c][0] = pts[3 * c];
            flat[c][1] = pts[3 * c + 1];
        }
    int *tri = malloc(sizeof(int) * 3 * (size_t)(total + 2 * nloops));
    int clean = -1;
    int nt = ry_polytri(pts, nloops, n, tri, &clean);
    cr_assert_eq(clean, want_clean, "clean %d, expected %d", clean, want_clean);
    if (!want_clean)
        goto out;
    cr_assert_eq(nt, total + 2 * (nloops - 1) - 2, "%d triangles for %d corners, %d holes", nt,
                 total, nloops - 1);
    double want = fabs(loop_area(loops[0], n[0])), sum = 0;
    for (int l = 1; l < nloops; l++)
        want -= fabs(loop_area(loops[l], n[l]));
    double orient = loop_area(loops[0], n[0]) > 0 ? 1 : -1;
    for (int t = 0; t < nt; t++) {
        double tp[3][2];
        for (int k = 0; k < 3; k++) {
            int c = tri[3 * t + k];
            cr_assert(c >= 0 && c < total, "corner %d", c);
            memcpy(tp[k], flat[c], sizeof tp[k]);
        }
        double a = loop_area((const double(*)[2])tp, 3) * orient;
        cr_assert_geq(a, -1e-9, "triangle %d turns the other way (area %g)", t, a);
        sum += a;
        double cx = (tp[0][0] + tp[1][0] + tp[2][0]) / 3, cy = (tp[0][1] + tp[1][1] + tp[2][1]) / 3;
        if (a > 1e-9) {
            cr_assert(inside(loops[0], n[0], cx, cy), "triangle %d lies outside the polygon", t);
            for (int l = 1; l < nloops; l++)
                cr_assert(!inside(loops[l], n[l], cx, cy), "triangle %d lies in hole %d", t, l);
        }
    }
    cr_assert_float_eq(sum, want, 1e-6 * fabs(want), "triangles cover %g, the polygon %g", sum, want);
out:
    free(tri);
    free(flat);
    free(pts);
}

Test(polytri, a_concave_polygon)
{
    static const double L[6][2] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
    const double (*loops[1])[2] = {L};
    int n[1] = {6};
    check(loops, n, 1, 1);
    /* the same, clockwise */
    static const double R[6][2] = {{0, 2}, {1, 2}, {1, 1}, {2, 1}, {2, 0}, {0, 0}};
    loops[0] = R;
    check(loops, n, 1, 1);
}

Test(polytri, holes_either_way_round)
{
    static const double outer[4][2] = {{0, 0}, {10, 0}, {10, 6}, {0, 6}};
    static const double h1[4][2] = {{1, 1}, {3, 1}, {3, 3}, {1, 3}};      /* counter-clockwise */
    static const double h2[3][2] = {{6, 1}, {5, 4}, {8, 2}};              /* clockwise */
    static const double h3[5][2] = {{4, 4}, {5, 5}, {4.5, 5.5}, {3.5, 5.5}, {3, 5}};
    const double (*loops[4])[2] = {outer, h1, h2, h3};
    int n[4] = {4, 4, 3, 5};
    check(loops, n, 2, 1);
    check(loops, n, 4, 1);
}

Test(polytri, a_comb_with_many_teeth)
{
    /* 200 teeth: 800 corners, every other one reflex, so ears are scarce */
    enum { T = 200 };
    static double comb[4 * T + 2][2];
    int k = 0;
    for (int t = 0; t < T; t++) {
        comb[k][0] = 2 * t, comb[k++][1] = 1;
        comb[k][0] = 2 * t, comb[k++][1] = 10;
        comb[k][0] = 2 * t + 1, comb[k++][1] = 10;
        comb[k][0] = 2 * t + 1, comb[k++][1] = 1;
    }
    comb[k][0] = 2 * T, comb[k++][1] = 0;
    comb[k][0] = 0, comb[k++][1] = 0;
    /* that runs clockwise: teeth up from a base along y = 0..1 */
    const double (*loops[1])[2] = {(const double(*)[2])comb};
    int n[1] = {k};
    check(loops, n, 1, 1);
}

Test(polytri, what_cannot_be_cut_cleanly_says_so)
{
    static const double outer[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    static const double away[3][2] = {{5, 5}, {6, 5}, {5, 6}};        /* a hole outside */
    static const double bow[4][2] = {{0, 0}, {1, 1}, {1, 0}, {0, 1}}; /* self-intersecting */
    static const double flat[3][2] = {{0, 0}, {1, 0}, {2, 0}};        /* no area */
    const double (*loops[2])[2] = {outer, away};
    int n[2] = {4, 3};
    check(loops, n, 2, 0);
    loops[0] = bow;
    check(loops, n, 1, 0);
    loops[0] = flat;
    n[0] = 3;
    check(loops, n, 1, 0);
}

Test(polytri, the_plane_is_the_outer_loops_own)
{
    /* an L in the x-z plane, seen from +y and from -y: the triangles keep
     * the loop's turn about its own normal */
    static const float L[6][3] = {{0, 0, 0}, {2, 0, 0}, {2, 0, 1}, {1, 0, 1}, {1, 0, 2}, {0, 0, 2}};
    int n[1] = {6}, tri[3 * 8], clean;
    int nt = ry_polytri(&L[0][0], 1, n, tri, &clean);
    cr_assert(clean && nt == 4);
    double N[3] = {0, 0, 0}; /* the loop's normal, and each triangle's */
    for (int i = 0; i < 6; i++) {
        const float *a = L[i], *b = L[(i + 1) % 6];
        N[1] += ((double)a[2] - b[2]) * ((double)a[0] + b[0]);
    }
    for (int t = 0; t < nt; t++) {
        const float *a = L[tri[3 * t]], *b = L[tri[3 * t + 1]], *c = L[tri[3 * t + 2]];
        double ny = (double)(b[2] - a[2]) * (c[0] - a[0]) - (double)(b[0] - a[0]) * (c[2] - a[2]);
        cr_assert(ny * N[1] > 0, "triangle %d faces the other way", t);
    }
}

Test(polytri, convexity)
{
    static const float sq[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    static const float sqcw[4][3] = {{0, 1, 0}, {1, 1, 0}, {1, 0, 0}, {0, 0, 0}};
    static const float L[6][3] = {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}};
    /* a pentagon with a straight corner is still convex */
    static const float st[5][3] = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}};
    float star[5][3];
    for (int i = 0; i < 5; i++) { /* a pentagram: every turn left, winding twice */
        double a = 2 * M_PI * (2 * i % 5) / 5;
        star[i][0] = (float)cos(a), star[i][1] = (float)sin(a), star[i][2] = 0;
    }
    cr_expect(ry_poly_convex(&sq[0][0], 4));
    cr_expect(ry_poly_convex(&sqcw[0][0], 4), "orientation is the loop's own");
    cr_expect(!ry_poly_convex(&L[0][0], 6));
    cr_expect(ry_poly_convex(&st[0][0], 5));
    cr_expect(!ry_poly_convex(&star[0][0], 5));
}

/* What exports write and a user meets: corners repeated at one place, a
 * straight run of corners, and a hole with an edge on the outline.  The
 * triangles still cover the polygon exactly (the count rule does not hold
 * once repeated corners are dropped, so it is not checked here). */
static void check_area(const double (*const *loops)[2], const int *n, int nloops, double want)
{
    int total = 0;
    for (int l = 0; l < nloops; l++)
        total += n[l];
    float pts[3 * 64];
    cr_assert_leq(total, 64);
    for (int l = 0, c = 0; l < nloops; l++)
        for (int i = 0; i < n[l]; i++, c++)
            pts[3 * c] = (float)loops[l][i][0], pts[3 * c + 1] = (float)loops[l][i][1], pts[3 * c + 2] = 0;
    int tri[3 * 80], clean = -1;
    int nt = ry_polytri(pts, nloops, n, tri, &clean);
    cr_assert(clean == 1 && nt > 0, "clean %d, %d triangles", clean, nt);
    double sum = 0;
    for (int t = 0; t < nt; t++) {
        const float *a = pts + 3 * tri[3 * t], *b = pts + 3 * tri[3 * t + 1], *c = pts + 3 * tri[3 * t + 2];
        double ar = 0.5 * (((double)b[0] - a[0]) * ((double)c[1] - a[1]) - ((double)b[1] - a[1]) * ((double)c[0] - a[0]));
        cr_assert_geq(ar, -1e-9, "triangle %d turns the other way", t);
        sum += ar;
    }
    cr_assert_float_eq(sum, want, 1e-6, "triangles cover %g, the polygon %g", sum, want);
}

Test(polytri, repeated_corners_straight_runs_and_holes_on_the_outline)
{
    static const double sq[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    static const double rep[6][2] = {{-1, -1}, {1, -1}, {1, -1}, {1, 1}, {-1, 1}, {-1, -1}};
    static const double line[6][2] = {{-1, -1}, {0, -1}, {1, -1}, {1, 0}, {1, 1}, {-1, 1}};
    static const double hrep[4][2] = {{-.5, -.5}, {.5, .5}, {.5, .5}, {-.5, .5}};  /* area 0.5 */
    static const double honedge[3][2] = {{0, -.5}, {.5, -1}, {-.5, -1}};           /* area 0.25 */
    static const double hcorner[3][2] = {{-1, -1}, {0, 0}, {0, -1}};               /* area 0.5 */
    const double (*l1[1])[2] = {rep};
    int n1[1] = {6};
    check_area(l1, n1, 1, 4);
    l1[0] = line;
    check_area(l1, n1, 1, 4);
    const double (*l2[2])[2] = {sq, hrep};
    int n2[2] = {4, 4};
    check_area(l2, n2, 2, 3.5);
    l2[1] = honedge;
    n2[1] = 3;
    check_area(l2, n2, 2, 3.75);
    l2[1] = hcorner;
    check_area(l2, n2, 2, 3.5);
}

/* A hooked hole whose rightmost corner's nearest outline corner lies
 * behind the hook: the bridge must go round, not through the hole (a
 * review found it went through, and the hole was filled in). */
Test(polytri, a_bridge_does_not_cross_its_own_hole)
{
    static const double outer[4][2] = {{-5, -20}, {20, -20}, {20, 5}, {-5, 5}};
    static const double hook[5][2] = {{0, 0}, {-0.6, 2}, {-4, 2}, {-4, 2.5}, {-0.1, 2.5}};
    const double (*loops[2])[2] = {outer, hook};
    int n[2] = {4, 5};
    check(loops, n, 2, 1);
}
