/* ptex_queries.h: random Ptex filter queries of the kinds the reference
 * data uses, and the reference data's list of filter configurations.
 *
 * Shared by tests/t_ptex_filter.c (fast vs reference, grids) and
 * tests/bench/ptex_filter_bench.c (--compare), so the bound the test
 * checks and the figure the benchmark reports come from the same queries.
 * Everything is static and deterministic per seed; the classes follow
 * ../shared/ptex-reference/README.md ("qclass"): positions interior, near
 * an edge, near a corner, exactly on 0 or 1, outside [0, 1], anywhere;
 * footprints zero, sub-texel, 1-4 texels, medium, large, near 1, over 1
 * and rotated anisotropic ones; about 12 % with width != 1, 12 % with
 * blur > 0, a quarter on a channel subset and a few over-requesting. */
#ifndef PTEX_QUERIES_H
#define PTEX_QUERIES_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "ptex.h"

/* --- random numbers ----------------------------------------------------------- */

typedef struct pq_rng {
    uint64_t s;
} pq_rng;

static inline uint64_t pq_next(pq_rng *r) /* splitmix64 */
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static inline float pq_unit(pq_rng *r) { return (float)((pq_next(r) >> 40) * (1.0 / 16777216.0)); }
static inline float pq_range(pq_rng *r, float a, float b) { return a + (b - a) * pq_unit(r); }
static inline int pq_int(pq_rng *r, int n) { return (int)(pq_next(r) % (uint64_t)n); }

/* --- configurations ----------------------------------------------------------- */

typedef struct pq_config {
    ptx_filter_type type;
    float sharpness;
    int lerp, noedgeblend, premult;
} pq_config;

#define PQ_MAX_CONFIGS 24

/* The configurations of the reference README in its order: point;
 * bilinear; box; gaussian lerp 0/1; bicubic sharpness 0, 0.5, 1 with lerp
 * 0/1; bspline, catmullrom, mitchell with lerp 0/1; box noedgeblend;
 * catmullrom lerp 1 noedgeblend; with an alpha channel also box and
 * mitchell lerp 1 through a cache that does not premultiply.  Returns the
 * count. */
static inline int pq_configs(int has_alpha, pq_config *out)
{
    static const pq_config std[] = {
        {PTX_F_POINT, 0, 0, 0, 1},      {PTX_F_BILINEAR, 0, 0, 0, 1},   {PTX_F_BOX, 0, 0, 0, 1},
        {PTX_F_GAUSSIAN, 0, 0, 0, 1},   {PTX_F_GAUSSIAN, 0, 1, 0, 1},   {PTX_F_BICUBIC, 0, 0, 0, 1},
        {PTX_F_BICUBIC, 0, 1, 0, 1},    {PTX_F_BICUBIC, 0.5f, 0, 0, 1}, {PTX_F_BICUBIC, 0.5f, 1, 0, 1},
        {PTX_F_BICUBIC, 1, 0, 0, 1},    {PTX_F_BICUBIC, 1, 1, 0, 1},    {PTX_F_BSPLINE, 0, 0, 0, 1},
        {PTX_F_BSPLINE, 0, 1, 0, 1},    {PTX_F_CATMULLROM, 0, 0, 0, 1}, {PTX_F_CATMULLROM, 0, 1, 0, 1},
        {PTX_F_MITCHELL, 0, 0, 0, 1},   {PTX_F_MITCHELL, 0, 1, 0, 1},   {PTX_F_BOX, 0, 0, 1, 1},
        {PTX_F_CATMULLROM, 0, 1, 1, 1},
    };
    int n = 0;
    for (size_t i = 0; i < sizeof std / sizeof *std; i++)
        out[n++] = std[i];
    if (has_alpha) {
        out[n++] = (pq_config){PTX_F_BOX, 0, 0, 0, 0};
        out[n++] = (pq_config){PTX_F_MITCHELL, 0, 1, 0, 0};
    }
    return n;
}

static inline const char *pq_config_name(const pq_config *c, char *buf, size_t n)
{
    snprintf(buf, n, "%s sharpness %g lerp %d noedgeblend %d premult %d",
             ptx_filter_type_name(c->type), (double)c->sharpness, c->lerp, c->noedgeblend,
             c->premult);
    return buf;
}

static inline ptx_filter_opts pq_opts(const pq_config *c)
{
    ptx_filter_opts o = {sizeof o, c->type, c->lerp, c->sharpness, c->noedgeblend};
    return o;
}

/* --- queries --------------------------------------------------------------------- */

typedef struct pq_query {
    int face;
    float u, v, uw1, vw1, uw2, vw2, width, blur;
    int first, nchan;
} pq_query;

/* A position of the README's classes on a face with texel sizes tu x tv. */
static inline void pq_position(pq_rng *r, int tri, float tu, float tv, float *pu, float *pv)
{
    float u, v;
    int k = pq_int(r, 4);
    switch (pq_int(r, 8)) {
    case 0: /* interior */
        u = pq_range(r, 0.2f, 0.8f), v = pq_range(r, 0.2f, 0.8f);
        if (tri && u + v > 0.9f)
            u *= 0.5f, v *= 0.5f;
        break;
    case 1: case 2: /* edgeK: within 4 texels of edge k */
        if (tri) {
            float d = pq_range(r, 0, 4 * tu), a = pq_unit(r);
            switch (k % 3) {
            case 0: u = a * (1 - d), v = d; break;                 /* v = 0 */
            case 1: u = (1 - d) * a, v = (1 - d) * (1 - a); break; /* u + v = 1 */
            default: u = d, v = a * (1 - d); break;                /* u = 0 */
            }
            break;
        }
        u = pq_unit(r), v = pq_unit(r);
        switch (k) {
        case 0: v = pq_range(r, 0, 4 * tv); break;
        case 1: u = 1 - pq_range(r, 0, 4 * tu); break;
        case 2: v = 1 - pq_range(r, 0, 4 * tv); break;
        default: u = pq_range(r, 0, 4 * tu); break;
        }
        break;
    case 3: case 4: { /* cornerK: within 4 texels of the start of edge k */
        float a = pq_range(r, 0, 4 * tu), b = pq_range(r, 0, 4 * tv);
        if (tri) {
            switch (k % 3) {
            case 0: u = a, v = b; break;
            case 1: u = 1 - a - b * 0.5f, v = b * 0.5f; break;
            default: u = a * 0.5f, v = 1 - b - a * 0.5f; break;
            }
            break;
        }
        u = (k == 1 || k == 2) ? 1 - a : a;
        v = (k >= 2) ? 1 - b : b;
        break;
    }
    case 5: /* exact: u or v exactly 0 or 1 */
        u = pq_unit(r), v = pq_unit(r);
        if (pq_next(r) & 1)
            u = (float)(pq_next(r) & 1);
        else
            v = (float)(pq_next(r) & 1);
        if (tri && u + v > 1) {
            if (u == 1)
                v = 0;
            else if (v == 1)
                u = 0;
            else
                u = 1 - v;
        }
        break;
    case 6: /* outside [0, 1] on one axis or both */
        u = pq_range(r, -0.35f, 1.35f), v = pq_range(r, -0.35f, 1.35f);
        if (u >= 0 && u <= 1 && v >= 0 && v <= 1)
            u = pq_next(r) & 1 ? -pq_range(r, 0, 0.3f) : 1 + pq_range(r, 0, 0.3f);
        break;
    default: /* any */
        u = pq_unit(r), v = pq_unit(r);
        break;
    }
    *pu = u;
    *pv = v;
}

/* A footprint of the README's width classes, in the face's texel sizes. */
static inline void pq_footprint(pq_rng *r, float tu, float tv, pq_query *q)
{
    float a, b;
    switch (pq_int(r, 8)) {
    case 0: a = b = 0; break;                                                      /* zero */
    case 1: a = pq_range(r, 0.05f, 0.9f) * tu, b = pq_range(r, 0.05f, 0.9f) * tv; break; /* subtexel */
    case 2: a = pq_range(r, 1, 4) * tu, b = pq_range(r, 1, 4) * tv; break;         /* texels1to4 */
    case 3: a = pq_range(r, 0.05f, 0.25f), b = pq_range(r, 0.05f, 0.25f); break;   /* medium */
    case 4: a = pq_range(r, 0.25f, 1), b = pq_range(r, 0.25f, 1); break;           /* large */
    case 5: a = pq_range(r, 0.8f, 1.2f), b = pq_range(r, 0.8f, 1.2f); break;       /* near1 */
    case 6: a = pq_range(r, 1, 3), b = pq_range(r, 1, 3); break;                   /* over1 */
    default: {                                                                     /* aniso */
        float ang = pq_int(r, 4) == 0 ? (float)pq_int(r, 4) * 1.5707964f : pq_range(r, 0, 6.2831853f);
        float len = pq_range(r, 2, 30), wid = pq_range(r, 0.5f, 2);
        q->uw1 = cosf(ang) * len * tu, q->vw1 = sinf(ang) * len * tv;
        q->uw2 = -sinf(ang) * wid * tu, q->vw2 = cosf(ang) * wid * tv;
        return;
    }
    }
    q->uw1 = pq_next(r) & 1 ? -a : a;
    q->vw1 = 0;
    q->uw2 = 0;
    q->vw2 = pq_next(r) & 1 ? -b : b;
    if (pq_int(r, 8) == 0) { /* the vectors in the other roles */
        q->uw2 = q->uw1, q->vw1 = q->vw2;
        q->uw1 = q->vw2 = 0;
    }
}

/* The width, blur and channel parts. */
static inline void pq_rest(pq_rng *r, int nchannels, pq_query *q)
{
    q->width = pq_unit(r) < 0.12f ? pq_range(r, 0.5f, 2.5f) : 1;
    q->blur = pq_unit(r) < 0.12f ? pq_range(r, 0, 0.1f) : 0;
    float p = pq_unit(r);
    if (p < 0.25f) { /* a subset */
        q->first = pq_int(r, nchannels);
        q->nchan = 1 + pq_int(r, nchannels - q->first);
    } else if (p < 0.30f) { /* over-requests: more channels than exist */
        q->first = pq_int(r, nchannels);
        q->nchan = nchannels - q->first + 1 + pq_int(r, 2);
    } else {
        q->first = 0;
        q->nchan = nchannels;
    }
}

static inline void pq_random(ptx_texture *t, pq_rng *r, pq_query *q)
{
    const ptx_info *in = ptx_texture_info(t);
    q->face = pq_int(r, in->nfaces);
    const ptx_faceinfo *fi = ptx_texture_face(t, q->face);
    float tu = 1.0f / (float)(1 << fi->ulog2), tv = 1.0f / (float)(1 << fi->vlog2);
    pq_position(r, in->meshtype == PTX_MESH_TRIANGLE, tu, tv, &q->u, &q->v);
    pq_footprint(r, tu, tv, q);
    pq_rest(r, in->nchannels, q);
}

#endif
