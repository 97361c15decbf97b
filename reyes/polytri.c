/* polytri.c: triangles of a planar polygon with holes (see polytri.h).
 *
 * Everything is done in the 2D projection, in double.  The bridge from a
 * hole to the outer loop goes from the hole's rightmost corner to the
 * nearest corner of the loop built so far that it can see (inside that
 * corner's interior angle, crossing no edge), and splices the hole in as
 * an excursion: ... V, M, (the hole, clockwise), M, V, ...  Ear clipping
 * then takes any corner whose triangle is strictly convex and holds no
 * other corner (corners at the same place as one of its own, the two ends
 * of a bridge, do not count). */
#include "polytri.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double x, y;
} v2;

static double cross(v2 o, v2 a, v2 b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }
static int same(v2 a, v2 b) { return a.x == b.x && a.y == b.y; }

/* The two axes to keep: the others than the one the loop's Newell normal
 * is largest along, in the order that makes the loop counter-clockwise. */
static void plane_axes(const float *pts, int n, int *ax, int *ay)
{
    double N[3] = {0, 0, 0};
    for (int i = 0; i < n; i++) {
        const float *a = pts + 3 * i, *b = pts + 3 * ((i + 1) % n);
        N[0] += ((double)a[1] - b[1]) * ((double)a[2] + b[2]);
        N[1] += ((double)a[2] - b[2]) * ((double)a[0] + b[0]);
        N[2] += ((double)a[0] - b[0]) * ((double)a[1] + b[1]);
    }
    int d = fabs(N[0]) >= fabs(N[1]) && fabs(N[0]) >= fabs(N[2]) ? 0 : fabs(N[1]) >= fabs(N[2]) ? 1 : 2;
    int u = (d + 1) % 3, v = (d + 2) % 3;
    *ax = N[d] < 0 ? v : u;
    *ay = N[d] < 0 ? u : v;
}

static double area2(const v2 *p, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += p[i].x * p[(i + 1) % n].y - p[(i + 1) % n].x * p[i].y;
    return s;
}

/* A tolerance for "turns left" at the scale of the loop's extent. */
static double eps_of(const v2 *p, int n)
{
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int i = 0; i < n; i++) {
        lo[0] = fmin(lo[0], p[i].x), hi[0] = fmax(hi[0], p[i].x);
        lo[1] = fmin(lo[1], p[i].y), hi[1] = fmax(hi[1], p[i].y);
    }
    double e = fmax(hi[0] - lo[0], hi[1] - lo[1]);
    return e * e * 1e-12;
}

int ry_poly_convex(const float *pts, int n)
{
    if (n < 3)
        return 0;
    int ax, ay;
    plane_axes(pts, n, &ax, &ay);
    v2 *p = malloc((size_t)n * sizeof *p);
    if (!p)
        return 0; /* said not convex: the caller triangulates, and fails there */
    for (int i = 0; i < n; i++)
        p[i] = (v2){pts[3 * i + ax], pts[3 * i + ay]};
    double eps = eps_of(p, n), turn = 0;
    int ok = area2(p, n) > 0;
    for (int i = 0; i < n && ok; i++) {
        v2 a = p[(i + n - 1) % n], b = p[i], c = p[(i + 1) % n];
        double cr = cross(a, b, c);
        ok = cr > -eps; /* straight corners are fine; reflex ones fold the subfaces */
        turn += atan2(cr, (b.x - a.x) * (c.x - b.x) + (b.y - a.y) * (c.y - b.y));
    }
    free(p);
    /* all left turns can still wind twice (a pentagram) */
    return ok && fabs(turn - 2 * M_PI) < 1e-3;
}

/* c lies on segment ab (collinear with it already). */
static int on_segment(v2 a, v2 b, v2 c)
{
    return fmin(a.x, b.x) <= c.x && c.x <= fmax(a.x, b.x) && fmin(a.y, b.y) <= c.y &&
           c.y <= fmax(a.y, b.y);
}

/* Segments ab and cd meet (touching counts: a bridge through a corner is
 * no bridge) unless they only share an end at the same place. */
static int crosses(v2 a, v2 b, v2 c, v2 d)
{
    if (same(a, c) || same(a, d) || same(b, c) || same(b, d))
        return 0;
    double d1 = cross(a, b, c), d2 = cross(a, b, d), d3 = cross(c, d, a), d4 = cross(c, d, b);
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
        return 1;
    return (d1 == 0 && on_segment(a, b, c)) || (d2 == 0 && on_segment(a, b, d)) ||
           (d3 == 0 && on_segment(c, d, a)) || (d4 == 0 && on_segment(c, d, b));
}

/* m lies inside the interior angle at v of a counter-clockwise loop
 * ... a, v, b ... (O'Rourke's InCone). */
static int in_cone(v2 a, v2 v, v2 b, v2 m)
{
    if (cross(a, v, b) >= 0)
        return cross(a, v, m) > 0 && cross(v, b, m) > 0;
    return cross(a, v, m) > 0 || cross(v, b, m) > 0;
}

static int in_triangle(v2 q, v2 a, v2 b, v2 c)
{
    return cross(a, b, q) >= 0 && cross(b, c, q) >= 0 && cross(c, a, q) >= 0;
}

typedef struct {
    const v2 *p;
    int *poly, m;          /* the loop built so far: corner indices */
    const int *off, *n;    /* loops */
    const char *joined;    /* holes already spliced */
    int nloops;
} bridge_ctx;

/* Joins hole h (corners off[h]..; its rightmost one M) to the loop;
 * returns 0, or -1 when no corner of the loop can see M. */
static int join_hole(bridge_ctx *b, int h, int reversed)
{
    const v2 *p = b->p;
    int o = b->off[h], nh = b->n[h], mi = 0;
    for (int i = 1; i < nh; i++)
        if (p[o + i].x > p[o + mi].x || (p[o + i].x == p[o + mi].x && p[o + i].y > p[o + mi].y))
            mi = i;
    int M = o + mi, best = -1;
    /* M's neighbours going round the hole clockwise, the way that keeps
     * the polygon (outside the hole) on the left, as in_cone wants */
    int cwn = o + ((mi + (reversed ? -1 : 1)) % nh + nh) % nh;
    int cwp = o + ((mi + (reversed ? 1 : -1)) % nh + nh) % nh;
    double bestd = INFINITY;
    for (int k = 0; k < b->m; k++) {
        int V = b->poly[k];
        v2 pv = p[V], pm = p[M];
        double d = (pv.x - pm.x) * (pv.x - pm.x) + (pv.y - pm.y) * (pv.y - pm.y);
        if (d >= bestd || same(pv, pm))
            continue;
        if (!in_cone(p[b->poly[(k + b->m - 1) % b->m]], pv, p[b->poly[(k + 1) % b->m]], pm) ||
            !in_cone(p[cwp], pm, p[cwn], pv))
            continue;
        int blocked = 0;
        for (int e = 0; e < b->m && !blocked; e++) {
            v2 e0 = p[b->poly[e]], e1 = p[b->poly[(e + 1) % b->m]];
            /* a hole whose corner M lies on the outline: that edge touches
             * every bridge from M, and blocks none (in_cone keeps the
             * bridge off the edge itself) */
            if (cross(e0, e1, pm) == 0 && on_segment(e0, e1, pm))
                continue;
            blocked = crosses(pm, pv, e0, e1);
        }
        /* the holes not yet joined, this one included: a bridge from a
         * hooked hole's corner can pass through the hole itself (crosses
         * skips the two edges that meet at M) */
        for (int l = 1; l < b->nloops && !blocked; l++) {
            if ((b->joined[l] && l != h) || b->n[l] < 3)
                continue;
            for (int e = 0; e < b->n[l] && !blocked; e++)
                blocked = crosses(pm, pv, p[b->off[l] + e], p[b->off[l] + (e + 1) % b->n[l]]);
        }
        if (!blocked)
            best = k, bestd = d;
    }
    if (best < 0)
        return -1;
    /* ... V, M, the hole clockwise from M, M, V, ... */
    int ins = nh + 2, at = best + 1;
    memmove(b->poly + at + ins, b->poly + at, (size_t)(b->m - at) * sizeof *b->poly);
    for (int i = 0; i <= nh; i++) {
        int step = reversed ? -i : i;
        b->poly[at + i] = o + ((mi + step) % nh + nh) % nh;
    }
    b->poly[at + nh + 1] = b->poly[best];
    b->m += ins;
    return 0;
}

static int fan(const int *idx, int m, int *tri)
{
    int t = 0;
    for (int k = 1; k + 1 < m; k++, t++) {
        tri[3 * t] = idx[0];
        tri[3 * t + 1] = idx[k];
        tri[3 * t + 2] = idx[k + 1];
    }
    return t;
}

int ry_polytri(const float *pts, int nloops, const int *n, int *tri, int *clean)
{
    *clean = 1;
    int total = 0;
    for (int l = 0; l < nloops; l++)
        total += n[l];
    if (nloops < 1 || n[0] < 3) {
        *clean = 0;
        return 0;
    }
    if (total > RY_POLYTRI_MAX) {
        int *idx = malloc((size_t)n[0] * sizeof *idx);
        if (!idx)
            return -1;
        for (int k = 0; k < n[0]; k++)
            idx[k] = k;
        int t = fan(idx, n[0], tri);
        free(idx);
        *clean = 0;
        return t;
    }
    int ax, ay;
    plane_axes(pts, n[0], &ax, &ay);
    int cap = total + 2 * (nloops - 1);
    v2 *p = malloc((size_t)total * sizeof *p);
    int *poly = malloc((size_t)cap * sizeof *poly), *off = malloc((size_t)nloops * sizeof *off);
    char *joined = calloc((size_t)nloops, 1);
    if (!p || !poly || !off || !joined) {
        free(p), free(poly), free(off), free(joined);
        return -1;
    }
    /* each loop without corners repeated at one place (exports write
     * them): a zero-length edge has no direction for the tests below.
     * orig[] takes a kept corner back to the caller's numbering. */
    int *orig = malloc((size_t)total * sizeof *orig), *nk = malloc((size_t)nloops * sizeof *nk);
    if (!orig || !nk) {
        free(p), free(poly), free(off), free(joined), free(orig), free(nk);
        return -1;
    }
    int kept = 0;
    for (int l = 0, o = 0; l < nloops; o += n[l], l++) {
        off[l] = kept;
        for (int i = 0; i < n[l]; i++) {
            v2 x = {pts[3 * (o + i) + ax], pts[3 * (o + i) + ay]};
            if (kept > off[l] && same(x, p[kept - 1]))
                continue;
            p[kept] = x;
            orig[kept++] = o + i;
        }
        while (kept - off[l] > 1 && same(p[kept - 1], p[off[l]]))
            kept--;
        nk[l] = kept - off[l];
    }
    n = nk;
    total = kept;
    bridge_ctx b = {p, poly, n[0], off, n, joined, nloops};
    for (int k = 0; k < n[0]; k++)
        poly[k] = k;
    if (!(area2(p, n[0]) > 0))
        *clean = 0; /* no area, or a loop that turns the other way in its own plane */
    /* holes from the rightmost inwards, so a later bridge never has to
     * cross an earlier hole */
    for (;;) {
        int h = -1;
        double hx = -INFINITY;
        for (int l = 1; l < nloops; l++) {
            if (joined[l] || n[l] < 3)
                continue;
            for (int i = 0; i < n[l]; i++)
                if (p[off[l] + i].x > hx)
                    hx = p[off[l] + i].x, h = l;
        }
        if (h < 0)
            break;
        joined[h] = 1;
        if (join_hole(&b, h, area2(p + off[h], n[h]) > 0) != 0)
            *clean = 0; /* a hole nothing sees: outside, or crossing the loop */
    }
    for (int l = 1; l < nloops; l++)
        if (n[l] > 0 && n[l] < 3)
            *clean = 0;
    double eps = eps_of(p, total);
    int m = b.m, t = 0, from = 0;
    while (m > 3) {
        int found = -1;
        /* on from where the last ear was: the corners before it were not
         * ears then, and mostly are not now */
        for (int s = 0; s < m && found < 0; s++) {
            int i = (from + s) % m;
            v2 a = p[poly[(i + m - 1) % m]], v = p[poly[i]], c = p[poly[(i + 1) % m]];
            if (!(cross(a, v, c) > eps))
                continue;
            int inside = 0;
            for (int j = 0; j < m && !inside; j++) {
                v2 q = p[poly[j]];
                if (same(q, a) || same(q, v) || same(q, c))
                    continue;
                inside = in_triangle(q, a, v, c);
            }
            if (!inside)
                found = i;
        }
        if (found < 0) {
            /* what is left has no area (corners in a line), and fanning it
             * adds nothing; or it crosses itself, and the fan is a guess */
            double rest = 0;
            for (int i = 0; i < m; i++)
                rest += p[poly[i]].x * p[poly[(i + 1) % m]].y - p[poly[(i + 1) % m]].x * p[poly[i]].y;
            if (fabs(rest) > 1e-9 * fabs(area2(p, n[0])))
                *clean = 0;
            break;
        }
        tri[3 * t] = poly[(found + m - 1) % m];
        tri[3 * t + 1] = poly[found];
        tri[3 * t + 2] = poly[(found + 1) % m];
        t++;
        memmove(poly + found, poly + found + 1, (size_t)(m - found - 1) * sizeof *poly);
        m--;
        from = found > 0 ? found - 1 : 0;
    }
    t += fan(poly, m, tri + 3 * t);
    for (int k = 0; k < 3 * t; k++)
        tri[k] = orig[tri[k]];
    free(p), free(poly), free(off), free(joined), free(orig), free(nk);
    return t;
}
