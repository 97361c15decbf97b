/* hider.c: jittered samples, micropolygon sampling, compositing, pixel filter.
 *
 * Storage is structure-of-arrays over the region's sample lattice
 * (sw = w*xs columns by sh = h*ys rows, row-major), so a micropolygon's
 * raster box maps straight to a rectangle of lattice cells and only those
 * samples are tested.  Transparent hits go to a fragment pool linked per
 * sample; the pool only grows and is reused bucket after bucket.
 *
 * Micropolygons are split into two triangles (a b c) and (a c d) along the
 * same diagonal in every grid; coverage uses edge functions with a top-left
 * rule so a sample on an edge shared by two micropolygons is hit once. */
#include "hider.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "err.h"

typedef struct frag {
    float z;
    float C[3], O[3];
    int32_t next;
    int32_t matte;
} frag;

struct ry_samples {
    ry_hider_cfg cfg;
    int x0, y0, w, h, sw, sh, n, cap;
    float *sx, *sy;       /* sample positions, raster */
    float *z, *z2;        /* nearest opaque depth; second nearest (midpoint filter) */
    float *C, *O;         /* nearest opaque colour and opacity, 3 per sample */
    uint8_t *matte;
    float *aov;           /* naov per sample, of the nearest hit */
    float *aovz;          /* depth of the hit whose AOVs are held */
    int32_t *head;        /* transparent fragments in front, -1 = none */
    frag *pool;
    int npool, cappool;
};

/* splitmix64-style finaliser: a well-mixed 64-bit hash of the sample id. */
static uint64_t mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    x ^= x >> 31;
    return x;
}

void ry_sample_jitter(int x, int y, int k, int frame, float *jx, float *jy)
{
    uint64_t key = ((uint64_t)(uint32_t)x << 32) ^ (uint32_t)y;
    uint64_t h = mix64(key ^ mix64(((uint64_t)(uint32_t)k << 32 | (uint32_t)frame) + 0x9e3779b97f4a7c15ull));
    /* 24 bits each: exactly representable floats in [0, 1). */
    *jx = (float)(h & 0xffffff) * (1.0f / 16777216.0f);
    *jy = (float)((h >> 24) & 0xffffff) * (1.0f / 16777216.0f);
}

ry_samples *ry_samples_new(const ry_hider_cfg *cfg)
{
    ry_samples *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->cfg = *cfg;
    if (s->cfg.xs < 1) s->cfg.xs = 1;
    if (s->cfg.ys < 1) s->cfg.ys = 1;
    return s;
}

void ry_samples_free(ry_samples *s)
{
    if (!s)
        return;
    free(s->sx); free(s->sy); free(s->z); free(s->z2); free(s->C); free(s->O);
    free(s->matte); free(s->aov); free(s->aovz); free(s->head); free(s->pool);
    free(s);
}

static int grow(ry_samples *s, int n)
{
    if (n <= s->cap)
        return 0;
    int na = s->cfg.naov;
#define RE(p, cnt) do { void *q = realloc((p), (size_t)(cnt) * sizeof *(p)); if (!q) return RY_ENOMEM; (p) = q; } while (0)
    RE(s->sx, n); RE(s->sy, n); RE(s->z, n); RE(s->z2, n); RE(s->C, 3 * n); RE(s->O, 3 * n);
    RE(s->matte, n); RE(s->head, n); RE(s->aovz, n);
    if (na > 0)
        RE(s->aov, (size_t)na * n);
#undef RE
    s->cap = n;
    return 0;
}

int ry_samples_begin(ry_samples *s, int x0, int y0, int w, int h)
{
    int xs = s->cfg.xs, ys = s->cfg.ys;
    if (w < 1 || h < 1)
        return RY_EINVAL;
    int n = w * xs * h * ys;
    if (grow(s, n))
        return RY_ENOMEM;
    s->x0 = x0; s->y0 = y0; s->w = w; s->h = h;
    s->sw = w * xs; s->sh = h * ys; s->n = n;
    s->npool = 0;
    for (int gy = 0; gy < s->sh; gy++) {
        int py = y0 + gy / ys, ky = gy % ys;
        for (int gx = 0; gx < s->sw; gx++) {
            int px = x0 + gx / xs, kx = gx % xs;
            float jx = 0.5f, jy = 0.5f;
            if (s->cfg.jitter)
                ry_sample_jitter(px, py, ky * xs + kx, s->cfg.frame, &jx, &jy);
            int i = gy * s->sw + gx;
            s->sx[i] = (float)px + ((float)kx + jx) / (float)xs;
            s->sy[i] = (float)py + ((float)ky + jy) / (float)ys;
        }
    }
    for (int i = 0; i < n; i++) {
        s->z[i] = s->z2[i] = INFINITY;
        s->aovz[i] = INFINITY;
        s->head[i] = -1;
        s->matte[i] = 0;
    }
    memset(s->C, 0, (size_t)3 * n * sizeof *s->C);
    memset(s->O, 0, (size_t)3 * n * sizeof *s->O);
    if (s->cfg.naov)
        memset(s->aov, 0, (size_t)s->cfg.naov * n * sizeof *s->aov);
    return 0;
}

static int push_frag(ry_samples *s)
{
    if (s->npool == s->cappool) {
        int nc = s->cappool ? 2 * s->cappool : 4096;
        frag *np = realloc(s->pool, (size_t)nc * sizeof *np);
        if (!np)
            return -1;
        s->pool = np;
        s->cappool = nc;
    }
    return s->npool++;
}

/* One hit at sample i, with barycentric weights over vertex indices. */
typedef struct hit {
    float z;
    float C[3], O[3];
} hit;

static void record(ry_samples *s, const ry_mpgrid *g, int i, const hit *h, const int *vi,
                   const float *bw)
{
    int na = s->cfg.naov;
    int opaque = h->O[0] >= s->cfg.othreshold && h->O[1] >= s->cfg.othreshold &&
                 h->O[2] >= s->cfg.othreshold;
    if (!(h->z < s->z[i])) {
        if (s->cfg.depthfilter == RY_DEPTH_MIDPOINT && opaque && h->z < s->z2[i])
            s->z2[i] = h->z;
        return;
    }
    if (opaque) {
        s->z2[i] = s->z[i];
        s->z[i] = h->z;
        memcpy(&s->C[3 * i], h->C, sizeof h->C);
        memcpy(&s->O[3 * i], h->O, sizeof h->O);
        s->matte[i] = (uint8_t)g->matte;
    } else {
        int f = push_frag(s);
        if (f < 0)
            return; /* out of memory: the transparent hit is lost, nothing worse */
        frag *fr = &s->pool[f];
        fr->z = h->z;
        memcpy(fr->C, h->C, sizeof h->C);
        memcpy(fr->O, h->O, sizeof h->O);
        fr->matte = g->matte;
        fr->next = s->head[i];
        s->head[i] = f;
    }
    /* AOVs are those of the nearest hit, opaque or not. */
    if (na && g->aov && h->z < s->aovz[i]) {
        s->aovz[i] = h->z;
        float *dst = &s->aov[(size_t)i * na];
        for (int c = 0; c < na; c++)
            dst[c] = bw[0] * g->aov[(size_t)vi[0] * na + c] +
                     bw[1] * g->aov[(size_t)vi[1] * na + c] +
                     bw[2] * g->aov[(size_t)vi[2] * na + c];
    }
}

/* Top-left rule on a counter-clockwise (in raster x-right, y-down terms:
 * positive edge function inside) triangle. */
static inline int edge_in(float e, float dx, float dy)
{
    return e > 0 || (e == 0 && (dy > 0 || (dy == 0 && dx < 0)));
}

static long tri(ry_samples *s, const ry_mpgrid *g, int ia, int ib, int ic, int iconst)
{
    ry_vec3 a = g->R[ia], b = g->R[ib], c = g->R[ic];
    float area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (!(area != 0))
        return 0;
    if (area < 0) { /* make the edge functions positive inside */
        ry_vec3 t = b; b = c; c = t;
        int ti = ib; ib = ic; ic = ti;
        area = -area;
    }
    float xmin = fminf(a.x, fminf(b.x, c.x)), xmax = fmaxf(a.x, fmaxf(b.x, c.x));
    float ymin = fminf(a.y, fminf(b.y, c.y)), ymax = fmaxf(a.y, fmaxf(b.y, c.y));
    int xs = s->cfg.xs, ys = s->cfg.ys;
    int gx0 = (int)floorf((xmin - (float)s->x0) * (float)xs);
    int gx1 = (int)floorf((xmax - (float)s->x0) * (float)xs);
    int gy0 = (int)floorf((ymin - (float)s->y0) * (float)ys);
    int gy1 = (int)floorf((ymax - (float)s->y0) * (float)ys);
    if (gx1 < 0 || gy1 < 0 || gx0 >= s->sw || gy0 >= s->sh)
        return 0;
    if (gx0 < 0) gx0 = 0;
    if (gy0 < 0) gy0 = 0;
    if (gx1 >= s->sw) gx1 = s->sw - 1;
    if (gy1 >= s->sh) gy1 = s->sh - 1;
    float inv = 1.0f / area;
    int vi[3] = {ia, ib, ic};
    long hits = 0;
    for (int gy = gy0; gy <= gy1; gy++) {
        for (int gx = gx0; gx <= gx1; gx++) {
            int i = gy * s->sw + gx;
            float px = s->sx[i], py = s->sy[i];
            /* e_a: edge b->c (weight of a), e_b: c->a, e_c: a->b */
            float ea = (c.x - b.x) * (py - b.y) - (c.y - b.y) * (px - b.x);
            float eb = (a.x - c.x) * (py - c.y) - (a.y - c.y) * (px - c.x);
            float ec = (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
            if (!edge_in(ea, c.x - b.x, c.y - b.y) || !edge_in(eb, a.x - c.x, a.y - c.y) ||
                !edge_in(ec, b.x - a.x, b.y - a.y))
                continue;
            float bw[3] = {ea * inv, eb * inv, ec * inv};
            hit h;
            h.z = bw[0] * a.z + bw[1] * b.z + bw[2] * c.z;
            if (g->smooth) {
                for (int k = 0; k < 3; k++) {
                    h.C[k] = bw[0] * (&g->C[ia].x)[k] + bw[1] * (&g->C[ib].x)[k] +
                             bw[2] * (&g->C[ic].x)[k];
                    h.O[k] = bw[0] * (&g->O[ia].x)[k] + bw[1] * (&g->O[ib].x)[k] +
                             bw[2] * (&g->O[ic].x)[k];
                }
            } else {
                memcpy(h.C, &g->C[iconst], sizeof h.C);
                memcpy(h.O, &g->O[iconst], sizeof h.O);
            }
            record(s, g, i, &h, vi, bw);
            hits++;
        }
    }
    return hits;
}

long ry_hide_grid(ry_samples *s, const ry_mpgrid *g)
{
    int w = g->nu + 1;
    long hits = 0;
    float rx0 = (float)s->x0, ry0 = (float)s->y0;
    float rx1 = (float)(s->x0 + s->w), ry1 = (float)(s->y0 + s->h);
    for (int j = 0; j < g->nv; j++) {
        for (int i = 0; i < g->nu; i++) {
            int ia = j * w + i, ib = ia + 1, ic = ia + w + 1, id = ia + w;
            const ry_vec3 *R = g->R;
            float zmin = fminf(fminf(R[ia].z, R[ib].z), fminf(R[ic].z, R[id].z));
            float zmax = fmaxf(fmaxf(R[ia].z, R[ib].z), fmaxf(R[ic].z, R[id].z));
            if (zmin < g->near_clip || zmin > g->far_clip || !(zmax == zmax))
                continue;
            float xmin = fminf(fminf(R[ia].x, R[ib].x), fminf(R[ic].x, R[id].x));
            float xmax = fmaxf(fmaxf(R[ia].x, R[ib].x), fmaxf(R[ic].x, R[id].x));
            float ymin = fminf(fminf(R[ia].y, R[ib].y), fminf(R[ic].y, R[id].y));
            float ymax = fmaxf(fmaxf(R[ia].y, R[ib].y), fmaxf(R[ic].y, R[id].y));
            if (xmax < rx0 || xmin >= rx1 || ymax < ry0 || ymin >= ry1)
                continue;
            if (g->cull_back) {
                float area = (R[ic].x - R[ia].x) * (R[id].y - R[ib].y) -
                             (R[ic].y - R[ia].y) * (R[id].x - R[ib].x);
                if ((area < 0 && g->back_sign < 0) || (area > 0 && g->back_sign > 0))
                    continue;
            }
            hits += tri(s, g, ia, ib, ic, ia);
            hits += tri(s, g, ia, ic, id, ia);
        }
    }
    return hits;
}

/* --- resolve and filter --------------------------------------------------- */

/* Composites sample i: transparent fragments nearer than the opaque hit,
 * front to back, then the opaque hit.  Writes premultiplied colour and
 * alpha.  Matte hits block what is behind them but add nothing. */
static void composite(ry_samples *s, int i, float out[4])
{
    float C[3] = {0, 0, 0}, T[3] = {1, 1, 1}, A = 0;
    int nf = 0;
    frag *list[64];
    for (int f = s->head[i]; f >= 0 && nf < 64; f = s->pool[f].next)
        if (s->pool[f].z < s->z[i])
            list[nf++] = &s->pool[f];
    /* insertion sort by depth; equal depths keep arrival order (the list
     * is newest first, so compare strictly and walk from the back) */
    for (int a = 1; a < nf; a++) {
        frag *x = list[a];
        int b = a - 1;
        while (b >= 0 && list[b]->z >= x->z) {
            list[b + 1] = list[b];
            b--;
        }
        list[b + 1] = x;
    }
    float thr = s->cfg.othreshold;
    for (int k = 0; k <= nf; k++) {
        const float *fc, *fo;
        int matte;
        if (k < nf) {
            fc = list[k]->C; fo = list[k]->O; matte = list[k]->matte;
        } else if (s->z[i] < INFINITY) {
            fc = &s->C[3 * i]; fo = &s->O[3 * i]; matte = s->matte[i];
        } else {
            break;
        }
        float o = (fo[0] + fo[1] + fo[2]) * (1.0f / 3);
        float tbar = (T[0] + T[1] + T[2]) * (1.0f / 3);
        if (!matte) {
            for (int c = 0; c < 3; c++)
                C[c] += T[c] * fc[c];
            A += tbar * o;
        }
        for (int c = 0; c < 3; c++)
            T[c] *= 1 - fo[c];
        if (1 - T[0] >= thr && 1 - T[1] >= thr && 1 - T[2] >= thr)
            break;
    }
    out[0] = C[0];
    out[1] = C[1];
    out[2] = C[2];
    out[3] = A;
}

static float sample_depth(const ry_samples *s, int i)
{
    if (s->cfg.depthfilter == RY_DEPTH_MIDPOINT && s->z2[i] < INFINITY)
        return 0.5f * (s->z[i] + s->z2[i]);
    return s->z[i];
}

void ry_samples_filter(ry_samples *s, ry_pixfilter_kind kind, float xwidth, float ywidth,
                       const uint8_t *aov_nearest, ry_pixels *out)
{
    int xs = s->cfg.xs, ys = s->cfg.ys, na = s->cfg.naov;
    /* Resolve every sample once; the filter reads each many times. */
    float *res = malloc((size_t)s->n * 4 * sizeof *res);
    if (!res) {
        memset(out->rgba, 0, (size_t)4 * out->w * out->h * sizeof(float));
        return;
    }
    for (int i = 0; i < s->n; i++)
        composite(s, i, &res[4 * i]);
    float hx = 0.5f * xwidth, hy = 0.5f * ywidth;
    float acc_aov[64];
    for (int py = 0; py < out->h; py++) {
        for (int px = 0; px < out->w; px++) {
            int X = out->x0 + px, Y = out->y0 + py;
            float cx = (float)X + 0.5f, cy = (float)Y + 0.5f;
            int gx0 = (int)floorf((cx - hx - (float)s->x0) * (float)xs);
            int gx1 = (int)floorf((cx + hx - (float)s->x0) * (float)xs);
            int gy0 = (int)floorf((cy - hy - (float)s->y0) * (float)ys);
            int gy1 = (int)floorf((cy + hy - (float)s->y0) * (float)ys);
            if (gx0 < 0) gx0 = 0;
            if (gy0 < 0) gy0 = 0;
            if (gx1 >= s->sw) gx1 = s->sw - 1;
            if (gy1 >= s->sh) gy1 = s->sh - 1;
            float acc[4] = {0, 0, 0, 0}, wsum = 0;
            for (int c = 0; c < na && c < 64; c++)
                acc_aov[c] = 0;
            for (int gy = gy0; gy <= gy1; gy++) {
                for (int gx = gx0; gx <= gx1; gx++) {
                    int i = gy * s->sw + gx;
                    float wgt = ry_pixfilter_1d(kind, s->sx[i] - cx, xwidth) *
                                ry_pixfilter_1d(kind, s->sy[i] - cy, ywidth);
                    if (wgt == 0)
                        continue;
                    wsum += wgt;
                    for (int c = 0; c < 4; c++)
                        acc[c] += wgt * res[4 * i + c];
                    for (int c = 0; c < na && c < 64; c++)
                        acc_aov[c] += wgt * s->aov[(size_t)i * na + c];
                }
            }
            float inv = wsum != 0 ? 1.0f / wsum : 0;
            float *dst = &out->rgba[4 * (py * out->w + px)];
            for (int c = 0; c < 4; c++)
                dst[c] = acc[c] * inv;
            /* Depth and nearest-sample AOVs from the pixel's own samples. */
            int sx0 = (X - s->x0) * xs, sy0 = (Y - s->y0) * ys;
            float zf = s->cfg.depthfilter == RY_DEPTH_MAX ? -INFINITY : INFINITY;
            double zsum = 0;
            int nearest = sy0 * s->sw + sx0;
            for (int ky = 0; ky < ys; ky++)
                for (int kx = 0; kx < xs; kx++) {
                    int i = (sy0 + ky) * s->sw + sx0 + kx;
                    float z = sample_depth(s, i);
                    if (s->cfg.depthfilter == RY_DEPTH_MAX)
                        zf = fmaxf(zf, z);
                    else
                        zf = fminf(zf, z);
                    zsum += z;
                    if (s->aovz[i] < s->aovz[nearest])
                        nearest = i;
                }
            if (s->cfg.depthfilter == RY_DEPTH_AVERAGE)
                zf = (float)(zsum / (xs * ys));
            if (out->z)
                out->z[py * out->w + px] = zf;
            if (na && out->aov) {
                float *da = &out->aov[(size_t)(py * out->w + px) * na];
                for (int c = 0; c < na; c++)
                    da[c] = aov_nearest && aov_nearest[c] ? s->aov[(size_t)nearest * na + c]
                                                          : (c < 64 ? acc_aov[c] * inv : 0);
            }
        }
    }
    free(res);
}
