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
#ifdef __SSE__
#include <xmmintrin.h>
#endif

#include "err.h"


typedef float v4 __attribute__((vector_size(16)));
typedef int v4i __attribute__((vector_size(16)));

#define BLOCK 4 /* pixels a side of the occlusion test's coarse level */

typedef struct frag {
    float z;
    float C[3], O[3];
    int32_t next;
    int32_t matte;
} frag;

struct ry_samples {
    ry_hider_cfg cfg;
    int x0, y0, w, h, sw, sh, n, cap;
    /* the lattice cells [ux0, ux1] x [uy0, uy1] anything reads: all of
     * them, or for ry_samples_begin_for only those the filter weighs */
    int ux0, ux1, uy0, uy1;
    float *sx, *sy;       /* sample positions, raster */
    float *z, *z2;        /* nearest opaque depth; second nearest (midpoint filter) */
    float *C;             /* nearest opaque colour, 3 per sample */
    float *A;             /* its alpha, the mean of its opacity (all compositing needs
                           * of the hit nothing lies behind) */
    uint8_t *matte;
    float *aov;           /* naov per sample, of the nearest hit */
    float *aovz;          /* depth of the hit whose AOVs are held */
    float *acc_aov;       /* [naov]: one pixel's filtered AOVs */
    int32_t *head;        /* transparent fragments in front, -1 = none */
    /* per region pixel, the farthest depth among its samples, for
     * ry_samples_occluded; recomputed when stale (a grid was hidden over
     * the pixel since) */
    float *pzmax;
    uint8_t *pstale;
    int capp;
    /* the same per block of BLOCK x BLOCK pixels (bw x bh of them), so a
     * box that lies behind the bucket's near surface is settled a block
     * at a time */
    float *bzmax;
    uint8_t *bstale;
    int bw, bh, capb;
    frag *pool;
    int npool, cappool;   /* fragments in the pool; head[] is set only when npool > 0 */
    /* pixel filter: its taps, one per stratum within reach of a pixel,
     * weighted by the filter at the stratum's centre (see ry_samples_new) */
    int mx, my;           /* pixels of margin the filter reaches */
    int tx_lo, tx_hi, ty_lo, ty_hi; /* nonzero taps' offsets from a pixel's first stratum */
    int ntaps;
    int *tap_dx, *tap_dy; /* lattice offsets from the pixel's first sample */
    int *tap_off;         /* the same as array offsets for the current region */
    float *tap_w, tap_sum;
    /* the same weights as the product they are: along x (offsets gx0 ..
     * gx0 + nwx - 1 from the pixel's first sample) and along y */
    float *wx, *wy;
    int gx0, gy0, nwx, nwy;
    v4 *hrow;             /* [sh * w]: the x pass, per sample row and pixel column */
    int caph;
    float *res;           /* [4 * sw] one composited lattice row (ry_samples_filter) */
    int capf;
    /* ry_samples_begin's scratch for one lattice row, in one block from
     * rstate: each pixel's sequence state, each cell's jitter bits, its
     * pixel's x and stratum column as floats */
    uint64_t *rstate;
    uint32_t *rjx, *rjy;
    float *rX, *rkx;
    int caprow;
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

/* A pixel's samples: a splitmix64 sequence seeded by a hash of (pixel,
 * frame); sample k is the sequence's value k.  A function of the pixel
 * alone, so every bucket that covers a pixel sees the same samples. */
static uint64_t pixel_seed(int x, int y, int frame)
{
    /* the constant keeps pixel (0,0) of frame 0 off a zero seed */
    return mix64(0x2545f4914f6cdd1dull ^ (uint64_t)(uint32_t)x * 0x9e3779b97f4a7c15ull ^
                 (uint64_t)(uint32_t)y * 0xc2b2ae3d27d4eb4full ^
                 (uint64_t)(uint32_t)frame * 0xd6e8feb86659fd93ull);
}

static inline uint64_t next_sample(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static inline void jitter_of(uint64_t h, float *jx, float *jy)
{
    /* 24 bits each: exactly representable floats in [0, 1). */
    *jx = (float)(h & 0xffffff) * (1.0f / 16777216.0f);
    *jy = (float)((h >> 24) & 0xffffff) * (1.0f / 16777216.0f);
}

void ry_sample_jitter(int x, int y, int k, int frame, float *jx, float *jy)
{
    uint64_t st = pixel_seed(x, y, frame), h = 0;
    for (int i = 0; i <= k; i++)
        h = next_sample(&st);
    jitter_of(h, jx, jy);
}


/* Reconstruction weights are the filter's values at the centres of the
 * strata, not at the jittered sample positions: the jitter decides
 * visibility; weighting by stratum keeps one table of taps for every
 * pixel (and a constant normaliser), which is what makes filtering cheap.
 * Within a stratum the filter changes by a small fraction of its value. */
static int make_taps(ry_samples *s)
{
    int xs = s->cfg.xs, ys = s->cfg.ys, mx = s->mx, my = s->my;
    size_t max = (size_t)(2 * mx + 1) * xs * (2 * my + 1) * ys;
    s->tap_dx = malloc(max * sizeof(int));
    s->tap_dy = malloc(max * sizeof(int));
    s->tap_off = malloc(max * sizeof(int));
    s->tap_w = malloc(max * sizeof(float));
    if (!s->tap_dx || !s->tap_dy || !s->tap_off || !s->tap_w)
        return RY_ENOMEM;
    s->ntaps = 0;
    s->tap_sum = 0;
    s->gx0 = -mx * xs;
    s->gy0 = -my * ys;
    s->nwx = (2 * mx + 1) * xs;
    s->nwy = (2 * my + 1) * ys;
    s->wx = malloc((size_t)s->nwx * sizeof *s->wx);
    s->wy = malloc((size_t)s->nwy * sizeof *s->wy);
    if (!s->wx || !s->wy)
        return RY_ENOMEM;
    for (int i = 0; i < s->nwx; i++)
        s->wx[i] = ry_pixfilter_1d(s->cfg.filter, ((float)(s->gx0 + i) + 0.5f) / (float)xs - 0.5f,
                                   s->cfg.xwidth);
    for (int j = 0; j < s->nwy; j++)
        s->wy[j] = ry_pixfilter_1d(s->cfg.filter, ((float)(s->gy0 + j) + 0.5f) / (float)ys - 0.5f,
                                   s->cfg.ywidth);
    for (int gy = -my * ys; gy < (my + 1) * ys; gy++) {
        float y = ((float)gy + 0.5f) / (float)ys - 0.5f; /* from the pixel centre */
        float wy = ry_pixfilter_1d(s->cfg.filter, y, s->cfg.ywidth);
        for (int gx = -mx * xs; gx < (mx + 1) * xs; gx++) {
            float x = ((float)gx + 0.5f) / (float)xs - 0.5f;
            float w = ry_pixfilter_1d(s->cfg.filter, x, s->cfg.xwidth) * wy;
            if (w == 0)
                continue;
            if (s->ntaps == 0 || gx < s->tx_lo) s->tx_lo = gx;
            if (s->ntaps == 0 || gx > s->tx_hi) s->tx_hi = gx;
            if (s->ntaps == 0 || gy < s->ty_lo) s->ty_lo = gy;
            if (s->ntaps == 0 || gy > s->ty_hi) s->ty_hi = gy;
            s->tap_dx[s->ntaps] = gx;
            s->tap_dy[s->ntaps] = gy;
            s->tap_w[s->ntaps] = w;
            s->tap_sum += w;
            s->ntaps++;
        }
    }
    return 0;
}

ry_samples *ry_samples_new(const ry_hider_cfg *cfg)
{
    ry_samples *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->cfg = *cfg;
    if (s->cfg.xs < 1) s->cfg.xs = 1;
    if (s->cfg.ys < 1) s->cfg.ys = 1;
    if (!(s->cfg.xwidth > 0)) s->cfg.xwidth = 1;
    if (!(s->cfg.ywidth > 0)) s->cfg.ywidth = 1;
    s->mx = (int)ceilf(0.5f * s->cfg.xwidth);
    s->my = (int)ceilf(0.5f * s->cfg.ywidth);
    if (make_taps(s) != 0 ||
        (s->cfg.naov > 0 && !(s->acc_aov = malloc((size_t)s->cfg.naov * sizeof *s->acc_aov)))) {
        ry_samples_free(s);
        return NULL;
    }
    return s;
}

void ry_samples_free(ry_samples *s)
{
    if (!s)
        return;
    free(s->sx); free(s->sy); free(s->z); free(s->z2); free(s->C); free(s->A);
    free(s->matte); free(s->aov); free(s->aovz); free(s->acc_aov); free(s->head); free(s->pool);
    free(s->res); free(s->pzmax); free(s->pstale); free(s->bzmax); free(s->bstale);
    free(s->tap_dx); free(s->tap_dy); free(s->tap_off); free(s->tap_w);
    free(s->wx); free(s->wy); free(s->hrow);
    free(s->rstate); /* rjx, rjy, rX and rkx share its block */
    free(s);
}

static int grow(ry_samples *s, int n)
{
    if (n <= s->cap)
        return 0;
    int na = s->cfg.naov;
#define RE(p, cnt) do { void *q = realloc((p), (size_t)(cnt) * sizeof *(p)); if (!q) return RY_ENOMEM; (p) = q; } while (0)
    RE(s->sx, n + 4); RE(s->sy, n + 4); /* + 4: ry_hide_grid reads four at a time */
    /* z, C, A and matte + 4 too: opaque hits are written four at a time */
    RE(s->z, n + 4); RE(s->z2, n); RE(s->C, 3 * (n + 4)); RE(s->A, n + 4);
    RE(s->matte, n + 4); RE(s->head, n); RE(s->aovz, n);
    if (na > 0)
        RE(s->aov, (size_t)na * n);
#undef RE
    s->cap = n;
    return 0;
}

/* Sample k of pixel (X, Y) lies at X + (kx + jx) / xs, Y + (ky + jy) / ys
 * for its stratum (kx, ky) and jitter (jx, jy) = jitter_of(value k of the
 * pixel's sequence), k running along stratum rows.  Placed one lattice row
 * at a time: the hashes one by one (64-bit multiplies), then the
 * conversions and arithmetic four cells at a time, the same operations
 * lane by lane as for one sample, so the same floats. */
static int place_samples(ry_samples *s, int x0, int y0, int w, int h)
{
    int xs = s->cfg.xs, ys = s->cfg.ys, sw = s->sw;
    if (sw + 4 > s->caprow) {
        /* one block: the states (8 bytes each) first, then four arrays of 4 */
        size_t cap = (size_t)sw + 4;
        uint64_t *st = realloc(s->rstate, cap * (sizeof(uint64_t) + 4 * sizeof(uint32_t)));
        if (!st)
            return RY_ENOMEM;
        s->rstate = st;
        s->rjx = (uint32_t *)(void *)(st + cap);
        s->rjy = s->rjx + cap;
        s->rX = (float *)(void *)(s->rjy + cap);
        s->rkx = s->rX + cap;
        s->caprow = (int)cap;
    }
    for (int c = 0; c < sw + 4; c++) {
        /* past sw: padding, so the last group of four reads set values */
        s->rX[c] = c < sw ? (float)(x0 + c / xs) : 0;
        s->rkx[c] = c < sw ? (float)(c % xs) : 0;
        s->rjx[c] = s->rjy[c] = 1u << 23; /* 0.5: the stratum's centre */
    }
    const float ix = 1.0f / (float)xs, iy = 1.0f / (float)ys, unit = 1.0f / 16777216.0f;
    for (int py = 0; py < h; py++) {
        float Y = (float)(y0 + py);
        if (s->cfg.jitter)
            for (int px = 0; px < w; px++)
                s->rstate[px] = pixel_seed(x0 + px, y0 + py, s->cfg.frame);
        for (int ky = 0; ky < ys; ky++) {
            if (s->cfg.jitter)
                for (int px = 0, c = 0; px < w; px++)
                    for (int kx = 0; kx < xs; kx++, c++) {
                        /* 24 bits each (jitter_of) */
                        uint64_t hv = next_sample(&s->rstate[px]);
                        s->rjx[c] = (uint32_t)(hv & 0xffffff);
                        s->rjy[c] = (uint32_t)((hv >> 24) & 0xffffff);
                    }
            float *sx = &s->sx[(py * ys + ky) * sw], *sy = &s->sy[(py * ys + ky) * sw];
            float fky = (float)ky;
            int c = 0;
            for (; c + 4 <= sw; c += 4) {
                v4i bx, by;
                v4 X, kx;
                memcpy(&bx, &s->rjx[c], sizeof bx);
                memcpy(&by, &s->rjy[c], sizeof by);
                memcpy(&X, &s->rX[c], sizeof X);
                memcpy(&kx, &s->rkx[c], sizeof kx);
                /* the bits are below 2^24: signed conversion is exact */
                v4 jx = __builtin_convertvector(bx, v4) * unit;
                v4 jy = __builtin_convertvector(by, v4) * unit;
                v4 vx = X + (kx + jx) * ix, vy = Y + (fky + jy) * iy;
                memcpy(&sx[c], &vx, sizeof vx);
                memcpy(&sy[c], &vy, sizeof vy);
            }
            for (; c < sw; c++) {
                float jx = (float)s->rjx[c] * unit, jy = (float)s->rjy[c] * unit;
                sx[c] = s->rX[c] + (s->rkx[c] + jx) * ix;
                sy[c] = Y + (fky + jy) * iy;
            }
        }
    }
    return 0;
}

void ry_samples_position(const ry_samples *s, int px, int py, int k, float *x, float *y)
{
    int xs = s->cfg.xs, i = (py * s->cfg.ys + k / xs) * s->sw + px * xs + k % xs;
    *x = s->sx[i];
    *y = s->sy[i];
}

int ry_samples_begin(ry_samples *s, int x0, int y0, int w, int h)
{
    int xs = s->cfg.xs, ys = s->cfg.ys;
    if (w < 1 || h < 1)
        return RY_EINVAL;
    /* in 64 bits: a 1024 x 1024 bucket at 64 x 64 samples is 2^32 */
    if ((int64_t)w * xs * h * ys > RY_MAX_REGION_SAMPLES)
        return RY_ENOMEM;
    int n = w * xs * h * ys;
    if (grow(s, n))
        return RY_ENOMEM;
    if (w * h > s->capp) {
        float *pz = realloc(s->pzmax, (size_t)w * h * sizeof *pz);
        if (pz)
            s->pzmax = pz;
        uint8_t *ps = realloc(s->pstale, (size_t)w * h);
        if (ps)
            s->pstale = ps;
        if (!pz || !ps)
            return RY_ENOMEM;
        s->capp = w * h;
    }
    for (int i = 0; i < w * h; i++) {
        s->pzmax[i] = INFINITY;
        s->pstale[i] = 0;
    }
    s->bw = (w + BLOCK - 1) / BLOCK;
    s->bh = (h + BLOCK - 1) / BLOCK;
    if (s->bw * s->bh > s->capb) {
        float *bz = realloc(s->bzmax, (size_t)s->bw * s->bh * sizeof *bz);
        if (bz)
            s->bzmax = bz;
        uint8_t *bs = realloc(s->bstale, (size_t)s->bw * s->bh);
        if (bs)
            s->bstale = bs;
        if (!bz || !bs)
            return RY_ENOMEM;
        s->capb = s->bw * s->bh;
    }
    for (int i = 0; i < s->bw * s->bh; i++) {
        s->bzmax[i] = INFINITY;
        s->bstale[i] = 0;
    }
    s->x0 = x0; s->y0 = y0; s->w = w; s->h = h;
    s->sw = w * xs; s->sh = h * ys; s->n = n;
    s->ux0 = 0; s->ux1 = s->sw - 1;
    s->uy0 = 0; s->uy1 = s->sh - 1;
    s->npool = 0;
    if (place_samples(s, x0, y0, w, h))
        return RY_ENOMEM;
    for (int i = n; i < n + 4; i++) {
        s->sx[i] = s->sy[i] = 0; /* the padding ry_hide_grid reads */
        s->z[i] = INFINITY;
    }
    /* Only what is read before it is written: colour, opacity and matte
     * of a sample are read only once its depth says it was hit, and the
     * fragment lists only once there are fragments (push_frag). */
    for (int i = 0; i < n; i++)
        s->z[i] = INFINITY;
    if (s->cfg.depthfilter == RY_DEPTH_MIDPOINT)
        for (int i = 0; i < n; i++)
            s->z2[i] = INFINITY;
    if (s->cfg.naov) {
        for (int i = 0; i < n; i++)
            s->aovz[i] = INFINITY;
        memset(s->aov, 0, (size_t)s->cfg.naov * n * sizeof *s->aov);
        /* an id no surface covers is -1, not face 0 */
        const uint8_t *flat = s->cfg.aov_flat;
        for (int c = 0; flat && c < s->cfg.naov; c++)
            if (flat[c])
                for (int i = 0; i < n; i++)
                    s->aov[(size_t)i * s->cfg.naov + c] = -1;
    }
    return 0;
}

int ry_samples_begin_for(ry_samples *s, int x0, int y0, int w, int h)
{
    int rc = ry_samples_begin(s, x0 - s->mx, y0 - s->my, w + 2 * s->mx, h + 2 * s->my);
    if (rc || s->ntaps == 0)
        return rc;
    /* Of the margin pixels only the strata within the filter's reach of
     * the pixels count (for gaussian 2 2 at 4 x 4, half of each): hiding
     * into the others would be work nothing reads. */
    int xs = s->cfg.xs, ys = s->cfg.ys;
    /* the pixels' own cells always (depth and nearest AOVs read them) */
    int lo = s->tx_lo < 0 ? s->tx_lo : 0, hi = s->tx_hi > xs - 1 ? s->tx_hi : xs - 1;
    s->ux0 = s->mx * xs + lo;
    s->ux1 = (s->mx + w - 1) * xs + hi;
    lo = s->ty_lo < 0 ? s->ty_lo : 0;
    hi = s->ty_hi > ys - 1 ? s->ty_hi : ys - 1;
    s->uy0 = s->my * ys + lo;
    s->uy1 = (s->my + h - 1) * ys + hi;
    if (s->ux0 < 0) s->ux0 = 0;
    if (s->uy0 < 0) s->uy0 = 0;
    if (s->ux1 > s->sw - 1) s->ux1 = s->sw - 1;
    if (s->uy1 > s->sh - 1) s->uy1 = s->sh - 1;
    return 0;
}

static int push_frag(ry_samples *s)
{
    if (s->npool == 0) /* the region's first: the lists start empty */
        for (int i = 0; i < s->n; i++)
            s->head[i] = -1;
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

/* What a micropolygon's two triangles need per sample: edge functions
 * e = A x + B y + C, positive inside (orientation normalised), with the
 * top-left rule for samples exactly on an edge. */
typedef struct tri_setup {
    float A[3], B[3], C[3];
    int tie[3];        /* a sample with e == 0 is inside */
    /* e > thr[k] is the inside test with the tie folded in: 0, or for a
     * tie edge the largest float below zero (e > -2^-149 is e >= 0 for
     * any float, without flush-to-zero, which nothing here enables) */
    float thr[3];
    float inv;         /* 1 / twice the area */
    int v[3];          /* point indices; e[k] is the weight of v[k] */
    int ok;
    /* A, B, C, thr and inv in every lane, for covers4() and hit4_opaque():
     * broadcast once per triangle, not once per four samples */
    v4 A4[3], B4[3], C4[3], thr4[3], inv4;
} tri_setup;

/* Edge functions are computed from the edge's lower-numbered point and
 * negated when the edge runs the other way: the two triangles (or
 * micropolygons) that share an edge then get exactly opposite values for
 * every sample, so a sample on or near it is claimed by exactly one of
 * them (the top-left rule settles exact zeros). */
static inline __attribute__((always_inline)) void
setup(tri_setup *t, const ry_vec3 *R, int ia, int ib, int ic)
{
    ry_vec3 a = R[ia], b = R[ib], c = R[ic];
    float area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    t->ok = area != 0 && area == area;
    if (!t->ok)
        return;
    if (area < 0) {
        int ti = ib; ib = ic; ic = ti;
        area = -area;
    }
    t->v[0] = ia; t->v[1] = ib; t->v[2] = ic;
    t->inv = 1.0f / area;
    /* edge opposite vertex k runs p -> q */
    const int P[3] = {ib, ic, ia}, Q[3] = {ic, ia, ib};
    for (int k = 0; k < 3; k++) {
        int lo = P[k] < Q[k] ? P[k] : Q[k], hi = P[k] < Q[k] ? Q[k] : P[k];
        ry_vec3 p = R[lo], q = R[hi];
        float dx = q.x - p.x, dy = q.y - p.y;
        /* e(x, y) = dx * (y - py) - dy * (x - px), from the lower point */
        float A = -dy, B = dx, C = dy * p.x - dx * p.y;
        float sgn = lo == P[k] ? 1.0f : -1.0f;
        t->A[k] = sgn * A;
        t->B[k] = sgn * B;
        t->C[k] = sgn * C;
        t->tie[k] = sgn * dy > 0 || (dy == 0 && sgn * dx < 0);
        t->thr[k] = t->tie[k] ? -0x1p-149f : 0.0f;
        t->A4[k] = (v4){t->A[k], t->A[k], t->A[k], t->A[k]};
        t->B4[k] = (v4){t->B[k], t->B[k], t->B[k], t->B[k]};
        t->C4[k] = (v4){t->C[k], t->C[k], t->C[k], t->C[k]};
        t->thr4[k] = (v4){t->thr[k], t->thr[k], t->thr[k], t->thr[k]};
    }
    t->inv4 = (v4){t->inv, t->inv, t->inv, t->inv};
}

/* inside() for four samples at once, as a 4-bit mask: the same
 * arithmetic lane by lane (no fused multiply-adds, -ffp-contract=off),
 * so the same answers.  Edge values are finite, so no NaN case. */
static inline __attribute__((always_inline)) unsigned
covers4(const tri_setup *t, v4 x, v4 y, v4 e[2])
{
    v4i in = {-1, -1, -1, -1};
#pragma GCC unroll 3
    for (int k = 0; k < 3; k++) {
        v4 ek = t->A4[k] * x + t->B4[k] * y + t->C4[k];
        in &= ek > t->thr4[k];
        if (k < 2)
            e[k] = ek;
    }
#ifdef __SSE__
    return (unsigned)__builtin_ia32_movmskps((v4)in); /* lane sign bits: 1 instruction */
#else
    return (unsigned)(in[0] & 1) | (unsigned)(in[1] & 2) | (unsigned)(in[2] & 4) |
           (unsigned)(in[3] & 8);
#endif
}

static inline void edges(const tri_setup *t, float x, float y, float e[3])
{
    e[0] = t->A[0] * x + t->B[0] * y + t->C[0];
    e[1] = t->A[1] * x + t->B[1] * y + t->C[1];
    e[2] = t->A[2] * x + t->B[2] * y + t->C[2];
}

/* A hit's weights need edges 0 and 1 only (the third is 1 minus them). */
static inline void edges01(const tri_setup *t, float x, float y, float e[3])
{
    e[0] = t->A[0] * x + t->B[0] * y + t->C[0];
    e[1] = t->A[1] * x + t->B[1] * y + t->C[1];
    e[2] = 0;
}

/* (thr holds the top-left rule, and the reach of border edges: widen) */
static inline int inside(const tri_setup *t, float x, float y, float e[3])
{
    edges(t, x, y, e);
    return e[0] > t->thr[0] && e[1] > t->thr[1] && e[2] > t->thr[2];
}

/* Grids meet along edges whose points each grid evaluates for itself,
 * equal only to rounding, and a stitched point lies on its neighbour's
 * chord only to rounding: a sample in the sliver between two grids is
 * inside neither, a pinhole (single samples on OpenSubdiv's cube at
 * ShadingRate 1, on Loop surfaces, on displaced ones).  So the edge of
 * t from point p to point q, on the grid's border, reaches eps pixels
 * beyond the line (e is the distance times the edge's length).  A sample
 * that close to a border may then be hit by both grids, and the nearer
 * wins.  Only where the micropolygon is opaque: a translucent one would
 * be composited twice there (a few samples a frame on a half-transparent
 * cylinder, as many as the pinholes it closes). */
static void widen(tri_setup *t, int p, int q, const ry_vec3 *R, float eps)
{
    for (int k = 0; k < 3; k++) {
        int a = t->v[(k + 1) % 3], b = t->v[(k + 2) % 3];
        if ((a == p && b == q) || (a == q && b == p)) {
            float dx = R[q].x - R[p].x, dy = R[q].y - R[p].y;
            t->thr[k] = -eps * sqrtf(dx * dx + dy * dy);
            t->thr4[k] = (v4){t->thr[k], t->thr[k], t->thr[k], t->thr[k]};
        }
    }
}

/* The common case of hit(): an opaque micropolygon, smooth shading, no
 * AOVs, no midpoint depth, with the same arithmetic.  A hit at sample i
 * has weights e[0], e[1] over t->v[0], t->v[1], unnormalised (times the
 * inverse of twice the area, which setup() keeps), and 1 minus them over
 * t->v[2].  `unit` says every
 * corner's opacity is exactly 1, so the alpha is too.  Inlining is
 * forced (as for setup): called from two loops, the compiler kept an
 * out-of-line copy and paid a call per hit (hide stage about 7% slower). */
static inline __attribute__((always_inline)) int
hit_opaque(ry_samples *s, const ry_mpgrid *g, int i, const tri_setup *t, const float *e, int unit)
{
    float w0 = e[0] * t->inv, w1 = e[1] * t->inv, w2 = 1.0f - w0 - w1;
    const ry_vec3 *R = g->R;
    int a = t->v[0], b = t->v[1], c = t->v[2];
    float z = w0 * R[a].z + w1 * R[b].z + w2 * R[c].z;
    if (!(z < s->z[i]))
        return 0;
    s->z[i] = z;
    const ry_vec3 *C = g->C, *O = g->O;
    float *dc = &s->C[3 * i];
    dc[0] = w0 * C[a].x + w1 * C[b].x + w2 * C[c].x;
    dc[1] = w0 * C[a].y + w1 * C[b].y + w2 * C[c].y;
    dc[2] = w0 * C[a].z + w1 * C[b].z + w2 * C[c].z;
    if (unit) {
        s->A[i] = 1;
    } else {
        float o0 = w0 * O[a].x + w1 * O[b].x + w2 * O[c].x;
        float o1 = w0 * O[a].y + w1 * O[b].y + w2 * O[c].y;
        float o2 = w0 * O[a].z + w1 * O[b].z + w2 * O[c].z;
        s->A[i] = (o0 + o1 + o2) * (1.0f / 3);
    }
    s->matte[i] = 0;
    return 1;
}

/* Per 4-bit lane mask m: [0] the lanes, [1..3] the same spread over three
 * samples' interleaved colours (lanes 0 0 0 1 | 1 1 2 2 | 2 3 3 3). */
#define LANE(m, l) (-(int)(((m) >> (l)) & 1))
#define LANE_MASKS(m)                                                                      \
    {{LANE(m, 0), LANE(m, 1), LANE(m, 2), LANE(m, 3)},                                     \
     {LANE(m, 0), LANE(m, 0), LANE(m, 0), LANE(m, 1)},                                     \
     {LANE(m, 1), LANE(m, 1), LANE(m, 2), LANE(m, 2)},                                     \
     {LANE(m, 2), LANE(m, 3), LANE(m, 3), LANE(m, 3)}}
static const v4i lane_masks[16][4] = {
    LANE_MASKS(0),  LANE_MASKS(1),  LANE_MASKS(2),  LANE_MASKS(3),
    LANE_MASKS(4),  LANE_MASKS(5),  LANE_MASKS(6),  LANE_MASKS(7),
    LANE_MASKS(8),  LANE_MASKS(9),  LANE_MASKS(10), LANE_MASKS(11),
    LANE_MASKS(12), LANE_MASKS(13), LANE_MASKS(14), LANE_MASKS(15),
};
/* the same for four bytes (matte), little-endian */
#define BYTE_MASK(m)                                                                       \
    ((((m) & 1u) ? 0xffu : 0u) | (((m) & 2u) ? 0xff00u : 0u) | (((m) & 4u) ? 0xff0000u : 0u) | \
     (((m) & 8u) ? 0xff000000u : 0u))
static const uint32_t byte_masks[16] = {
    BYTE_MASK(0u),  BYTE_MASK(1u),  BYTE_MASK(2u),  BYTE_MASK(3u),  BYTE_MASK(4u),  BYTE_MASK(5u),
    BYTE_MASK(6u),  BYTE_MASK(7u),  BYTE_MASK(8u),  BYTE_MASK(9u),  BYTE_MASK(10u), BYTE_MASK(11u),
    BYTE_MASK(12u), BYTE_MASK(13u), BYTE_MASK(14u), BYTE_MASK(15u),
};
#undef LANE
#undef LANE_MASKS
#undef BYTE_MASK

/* a where m is set, else b */
static inline v4 blend4(v4i m, v4 a, v4 b) { return (v4)((m & (v4i)a) | (~m & (v4i)b)); }

/* hit_opaque() for the samples k .. k + 3 of one lattice row that mask m
 * says t covers, given their edge values e[0], e[1] from covers4(): the
 * same arithmetic lane by lane, so the same floats.  The depth test is
 * four wide, and so are the writes of the samples that pass. */
static inline __attribute__((always_inline)) int
hit4_opaque(ry_samples *s, const ry_mpgrid *g, int k, const tri_setup *t, const v4 e[2],
            unsigned m, int unit)
{
    v4 w0 = e[0] * t->inv4, w1 = e[1] * t->inv4, w2 = 1.0f - w0 - w1;
    const ry_vec3 *R = g->R;
    int a = t->v[0], b = t->v[1], c = t->v[2];
    v4 z = w0 * R[a].z + w1 * R[b].z + w2 * R[c].z, zbuf;
    memcpy(&zbuf, &s->z[k], sizeof zbuf);
#ifdef __SSE__
    m &= (unsigned)__builtin_ia32_movmskps((v4)(z < zbuf));
#else
    v4i closer = z < zbuf;
    m &= (unsigned)(closer[0] & 1) | (unsigned)(closer[1] & 2) | (unsigned)(closer[2] & 4) |
         (unsigned)(closer[3] & 8);
#endif
    if (!m)
        return 0;
    const ry_vec3 *C = g->C, *O = g->O;
    v4 cr = w0 * C[a].x + w1 * C[b].x + w2 * C[c].x;
    v4 cg = w0 * C[a].y + w1 * C[b].y + w2 * C[c].y;
    v4 cb = w0 * C[a].z + w1 * C[b].z + w2 * C[c].z;
    v4 alpha = {1, 1, 1, 1};
    if (!unit) {
        v4 o0 = w0 * O[a].x + w1 * O[b].x + w2 * O[c].x;
        v4 o1 = w0 * O[a].y + w1 * O[b].y + w2 * O[c].y;
        v4 o2 = w0 * O[a].z + w1 * O[b].z + w2 * O[c].z;
        alpha = (o0 + o1 + o2) * (1.0f / 3);
    }
#ifdef __SSE__
    /* Written four at a time, blended into what the samples held: how
     * many of the four are hit is a coin toss no branch predictor learns,
     * so no loop over them.  Colour is interleaved (r g b per sample): the
     * four colours become three vectors r0 g0 b0 r1 | g1 b1 r2 g2 |
     * b2 r3 g3 b3, blended under the hit mask spread the same way.  The
     * lanes past the hits are written back as read (grow() pads every
     * array for the four). */
    const v4i *lm = lane_masks[m];
    v4 old;
    memcpy(&old, &s->z[k], sizeof old);
    old = blend4(lm[0], z, old);
    memcpy(&s->z[k], &old, sizeof old);
    memcpy(&old, &s->A[k], sizeof old);
    old = blend4(lm[0], alpha, old);
    memcpy(&s->A[k], &old, sizeof old);
    uint32_t mat;
    memcpy(&mat, &s->matte[k], sizeof mat);
    mat &= ~byte_masks[m];
    memcpy(&s->matte[k], &mat, sizeof mat);
    __m128 t0 = _mm_unpacklo_ps(cr, cg), t1 = _mm_unpackhi_ps(cr, cg); /* r0 g0 r1 g1, r2 g2 r3 g3 */
    __m128 v0 = _mm_shuffle_ps(t0, _mm_shuffle_ps(cb, t0, _MM_SHUFFLE(2, 2, 0, 0)),
                               _MM_SHUFFLE(2, 0, 1, 0));
    __m128 v1 = _mm_shuffle_ps(_mm_shuffle_ps(t0, cb, _MM_SHUFFLE(1, 1, 3, 3)), t1,
                               _MM_SHUFFLE(1, 0, 2, 0));
    __m128 v2 = _mm_shuffle_ps(_mm_shuffle_ps(cb, t1, _MM_SHUFFLE(2, 2, 2, 2)),
                               _mm_shuffle_ps(t1, cb, _MM_SHUFFLE(3, 3, 3, 3)),
                               _MM_SHUFFLE(2, 0, 2, 0));
    float *dc = &s->C[3 * k];
    v4 c0, c1, c2;
    memcpy(&c0, dc, sizeof c0);
    memcpy(&c1, dc + 4, sizeof c1);
    memcpy(&c2, dc + 8, sizeof c2);
    c0 = blend4(lm[1], (v4)v0, c0);
    c1 = blend4(lm[2], (v4)v1, c1);
    c2 = blend4(lm[3], (v4)v2, c2);
    memcpy(dc, &c0, sizeof c0);
    memcpy(dc + 4, &c1, sizeof c1);
    memcpy(dc + 8, &c2, sizeof c2);
    /* the hits: m's bits counted from a table of nibbles (baseline x86-64
     * has no POPCNT, so __builtin_popcount is a call into libgcc) */
    return (int)((0x4332322132212110ull >> (4 * m)) & 15);
#else
    int n = 0;
    for (; m; m &= m - 1, n++) {
        int l = __builtin_ctz(m), i = k + l;
        s->z[i] = z[l];
        float *dc = &s->C[3 * i];
        dc[0] = cr[l];
        dc[1] = cg[l];
        dc[2] = cb[l];
        s->A[i] = alpha[l];
        s->matte[i] = 0;
    }
    return n;
#endif
}

/* For the midpoint filter: a hit within a few float steps of the
 * nearest one is that surface again, not the one behind it: a sample on
 * a border two grids share is hit by both (widen), and midpoint depth
 * there came out as the front depth, specks of the front surface in a
 * shadow map (718 pixels of an orthographic sphere, 600 x 600). */
static inline int same_surface(float z, float z1) { return fabsf(z - z1) <= 1e-5f * fabsf(z1); }

static int hit(ry_samples *s, const ry_mpgrid *g, int i, const tri_setup *t, const float *e,
               int iconst, int opaque)
{
    float w0 = e[0] * t->inv, w1 = e[1] * t->inv, w2 = 1.0f - w0 - w1;
    const ry_vec3 *R = g->R;
    int a = t->v[0], b = t->v[1], c = t->v[2];
    float z = w0 * R[a].z + w1 * R[b].z + w2 * R[c].z;
    int mid = s->cfg.depthfilter == RY_DEPTH_MIDPOINT;
    if (opaque && !(z < s->z[i])) {
        if (mid && z < s->z2[i] && !same_surface(z, s->z[i]))
            s->z2[i] = z;
        return 0;
    }
    float C[3], O[3];
    if (g->smooth) {
        C[0] = w0 * g->C[a].x + w1 * g->C[b].x + w2 * g->C[c].x;
        C[1] = w0 * g->C[a].y + w1 * g->C[b].y + w2 * g->C[c].y;
        C[2] = w0 * g->C[a].z + w1 * g->C[b].z + w2 * g->C[c].z;
        if (g->O) {
            O[0] = w0 * g->O[a].x + w1 * g->O[b].x + w2 * g->O[c].x;
            O[1] = w0 * g->O[a].y + w1 * g->O[b].y + w2 * g->O[c].y;
            O[2] = w0 * g->O[a].z + w1 * g->O[b].z + w2 * g->O[c].z;
        } else {
            /* the same sum with every opacity 1 (x * 1 is x) */
            O[0] = O[1] = O[2] = w0 + w1 + w2;
        }
    } else {
        C[0] = g->C[iconst].x; C[1] = g->C[iconst].y; C[2] = g->C[iconst].z;
        if (g->O) {
            O[0] = g->O[iconst].x; O[1] = g->O[iconst].y; O[2] = g->O[iconst].z;
        } else {
            O[0] = O[1] = O[2] = 1;
        }
    }
    float thr = s->cfg.othreshold;
    if (!opaque)
        opaque = O[0] >= thr && O[1] >= thr && O[2] >= thr;
    if (opaque) {
        if (!(z < s->z[i])) {
            if (mid && z < s->z2[i] && !same_surface(z, s->z[i]))
                s->z2[i] = z;
            return 0;
        }
        if (mid && !same_surface(z, s->z[i]))
            s->z2[i] = s->z[i];
        s->z[i] = z;
        float *dc = &s->C[3 * i];
        dc[0] = C[0]; dc[1] = C[1]; dc[2] = C[2];
        s->A[i] = (O[0] + O[1] + O[2]) * (1.0f / 3);
        s->matte[i] = (uint8_t)g->matte;
    } else {
        if (!(z < s->z[i]))
            return 0;
        int f = push_frag(s);
        if (f < 0)
            return 0; /* out of memory: the transparent hit is lost, nothing worse */
        frag *fr = &s->pool[f];
        fr->z = z;
        memcpy(fr->C, C, sizeof C);
        memcpy(fr->O, O, sizeof O);
        fr->matte = g->matte;
        fr->next = s->head[i];
        s->head[i] = f;
    }
    /* AOVs are those of the nearest hit, opaque or not. */
    int na = s->cfg.naov;
    if (na && g->aov && z < s->aovz[i]) {
        s->aovz[i] = z;
        float *dst = &s->aov[(size_t)i * na];
        const uint8_t *flat = s->cfg.aov_flat;
        for (int k = 0; k < na; k++)
            dst[k] = flat && flat[k] ? g->aov[(size_t)iconst * na + k]
                                     : w0 * g->aov[(size_t)a * na + k] +
                                           w1 * g->aov[(size_t)b * na + k] +
                                           w2 * g->aov[(size_t)c * na + k];
    }
    return 1;
}

long ry_hide_grid(ry_samples *s, const ry_mpgrid *g)
{
    int w = g->nu + 1, xs = s->cfg.xs, ys = s->cfg.ys, sw = s->sw, na = s->cfg.naov;
    long hits = 0;
    float rx0 = (float)s->x0, ry0 = (float)s->y0;
    /* the raster box of the cells anything reads */
    float bx0 = rx0 + (float)s->ux0 / (float)xs, bx1 = rx0 + (float)(s->ux1 + 1) / (float)xs;
    float by0 = ry0 + (float)s->uy0 / (float)ys, by1 = ry0 + (float)(s->uy1 + 1) / (float)ys;
    float thr = s->cfg.othreshold;
    int unit_opaque = !g->matte && 1.0f >= thr; /* the opaque test when g->O is NULL */
    const ry_vec3 *R = g->R;
    int tx0 = sw, tx1 = -1, ty0 = s->sh, ty1 = -1; /* lattice cells tested */
    /* widen()'s reach: a few float steps of the raster coordinates, and
     * not less than 1/1024 pixel */
    float far = ry_maxf(ry_maxf(fabsf(g->x0), fabsf(g->x1)), ry_maxf(fabsf(g->y0), fabsf(g->y1)));
    float eps = ry_maxf(0x1p-10f, far * 0x1p-20f);

    for (int j = 0; j < g->nv; j++) {
        /* skip rows of micropolygons wholly above or below the region */
        if (g->row_y && (g->row_y[2 * j + 1] + eps < by0 || g->row_y[2 * j] - eps >= by1))
            continue;
        for (int i = 0; i < g->nu; i++) {
            int ia = j * w + i, ib = ia + 1, ic = ia + w + 1, id = ia + w;
            ry_vec3 a = R[ia], b = R[ib], c = R[ic], d = R[id];
            float xmin = ry_minf(ry_minf(a.x, b.x), ry_minf(c.x, d.x));
            float xmax = ry_maxf(ry_maxf(a.x, b.x), ry_maxf(c.x, d.x));
            float ymin = ry_minf(ry_minf(a.y, b.y), ry_minf(c.y, d.y));
            float ymax = ry_maxf(ry_maxf(a.y, b.y), ry_maxf(c.y, d.y));
            int border = i == 0 || i == g->nu - 1 || j == 0 || j == g->nv - 1;
            if (border) {
                xmin -= eps; xmax += eps;
                ymin -= eps; ymax += eps;
            }
            if (!(xmax >= bx0 && xmin < bx1 && ymax >= by0 && ymin < by1))
                continue;
            float zmin = ry_minf(ry_minf(a.z, b.z), ry_minf(c.z, d.z));
            float zmax = ry_maxf(ry_maxf(a.z, b.z), ry_maxf(c.z, d.z));
            if (!(zmin >= g->near_clip) || zmin > g->far_clip || !(zmax == zmax))
                continue;
            if (g->cull_back) {
                float area = (c.x - a.x) * (d.y - b.y) - (c.y - a.y) * (d.x - b.x);
                if ((area < 0 && g->back_sign < 0) || (area > 0 && g->back_sign > 0))
                    continue;
            }
            /* clamped as floats, before the conversion: a point far off
             * the raster (near the near plane) is beyond any int */
            float fx0 = floorf((xmin - rx0) * (float)xs), fx1 = floorf((xmax - rx0) * (float)xs);
            float fy0 = floorf((ymin - ry0) * (float)ys), fy1 = floorf((ymax - ry0) * (float)ys);
            int gx0 = fx0 < (float)s->ux0 ? s->ux0 : (int)fx0;
            int gx1 = fx1 > (float)s->ux1 ? s->ux1 : (int)fx1;
            int gy0 = fy0 < (float)s->uy0 ? s->uy0 : (int)fy0;
            int gy1 = fy1 > (float)s->uy1 ? s->uy1 : (int)fy1;
            if (gx0 > gx1 || gy0 > gy1)
                continue;
            tri_setup t1, t2;
            setup(&t1, R, ia, ib, ic);
            setup(&t2, R, ia, ic, id);
            if (!t1.ok && !t2.ok)
                continue;
            tx0 = gx0 < tx0 ? gx0 : tx0; tx1 = gx1 > tx1 ? gx1 : tx1;
            ty0 = gy0 < ty0 ? gy0 : ty0; ty1 = gy1 > ty1 ? gy1 : ty1;
            const ry_vec3 *O = g->O;
            int opaque = unit_opaque, unit = 1;
            if (O) {
                opaque = !g->matte && O[ia].x >= thr && O[ia].y >= thr && O[ia].z >= thr &&
                         O[ib].x >= thr && O[ib].y >= thr && O[ib].z >= thr &&
                         O[ic].x >= thr && O[ic].y >= thr && O[ic].z >= thr &&
                         O[id].x >= thr && O[id].y >= thr && O[id].z >= thr;
                unit = O[ia].x == 1 && O[ia].y == 1 && O[ia].z == 1 && O[ib].x == 1 &&
                       O[ib].y == 1 && O[ib].z == 1 && O[ic].x == 1 && O[ic].y == 1 &&
                       O[ic].z == 1 && O[id].x == 1 && O[id].y == 1 && O[id].z == 1;
            }
            if (border && opaque) {
                if (j == 0 && t1.ok)
                    widen(&t1, ia, ib, R, eps);
                if (i == g->nu - 1 && t1.ok)
                    widen(&t1, ib, ic, R, eps);
                if (j == g->nv - 1 && t2.ok)
                    widen(&t2, ic, id, R, eps);
                if (i == 0 && t2.ok)
                    widen(&t2, id, ia, R, eps);
            }
            int fast = opaque && g->smooth && !na && s->cfg.depthfilter != RY_DEPTH_MIDPOINT;
            int ncol = gx1 - gx0 + 1;
            if (fast && ncol <= 16 && ncol * (gy1 - gy0 + 1) <= 64) {
                /* The usual micropolygon, a few cells a side, opaque:
                 * which triangle covers each cell, four cells at a time,
                 * then depth and colour for the cells it covers, four at a
                 * time too.  Whether a sample is hit is a coin toss no
                 * branch predictor learns; this way the branches are per
                 * four cells.  The sample rows are padded (grow), so
                 * reading past gx1 is safe. */
                int ngroups = (ncol + 3) >> 2;
                unsigned tail = (1u << (((ncol - 1) & 3) + 1)) - 1; /* lanes of the last group */
                for (int gy = gy0; gy <= gy1; gy++) {
                    int k = gy * sw + gx0;
                    for (int gi = 1; gi <= ngroups; gi++, k += 4) {
                        v4 x, y, e[2];
                        memcpy(&x, &s->sx[k], sizeof x);
                        memcpy(&y, &s->sy[k], sizeof y);
                        unsigned lanes = gi < ngroups ? 15u : tail;
                        unsigned c1 = t1.ok ? covers4(&t1, x, y, e) & lanes : 0;
                        if (c1)
                            hits += hit4_opaque(s, g, k, &t1, e, c1, unit);
                        if (c1 != lanes && t2.ok) {
                            unsigned c2 = covers4(&t2, x, y, e) & lanes & ~c1;
                            if (c2)
                                hits += hit4_opaque(s, g, k, &t2, e, c2, unit);
                        }
                    }
                }
                continue;
            }
            if (ncol <= 16 && ncol * (gy1 - gy0 + 1) <= 64) {
                /* The same for the other cases: the cells each triangle
                 * covers into bit masks, then only the hits, one by one
                 * (a branch per hit, not per cell). */
                uint64_t in1 = 0, in2 = 0;
                for (int gy = gy0, bit = 0; gy <= gy1; gy++, bit += ncol) {
                    const float *sx = &s->sx[gy * sw], *sy = &s->sy[gy * sw];
                    for (int col = 0; col < ncol; col += 4) {
                        v4 x, y, e[2];
                        memcpy(&x, &sx[gx0 + col], sizeof x);
                        memcpy(&y, &sy[gx0 + col], sizeof y);
                        unsigned lanes = ncol - col >= 4 ? 15u : (1u << (ncol - col)) - 1;
                        unsigned c1 = t1.ok ? covers4(&t1, x, y, e) & lanes : 0;
                        unsigned c2 =
                            t2.ok && c1 != lanes ? covers4(&t2, x, y, e) & lanes & ~c1 : 0;
                        in1 |= (uint64_t)c1 << (bit + col);
                        in2 |= (uint64_t)c2 << (bit + col);
                    }
                }
                /* row by row, so a cell's sample needs no division */
                uint64_t any = in1 | in2, row_bits = (1ull << ncol) - 1;
                for (int gy = gy0, bit = 0; bit < 64 && (any >> bit); gy++, bit += ncol) {
                    const int base = gy * sw + gx0;
                    for (unsigned m = (unsigned)((any >> bit) & row_bits); m; m &= m - 1) {
                        int col = __builtin_ctz(m), k = base + col;
                        const tri_setup *t = (in1 >> (bit + col)) & 1 ? &t1 : &t2;
                        float e[3];
                        edges01(t, s->sx[k], s->sy[k], e);
                        hits += hit(s, g, k, t, e, ia, opaque);
                    }
                }
                continue;
            }
            for (int gy = gy0; gy <= gy1; gy++)
                for (int gx = gx0; gx <= gx1; gx++) {
                    int k = gy * sw + gx;
                    float px = s->sx[k], py = s->sy[k], e[3];
                    const tri_setup *t = t1.ok && inside(&t1, px, py, e)   ? &t1
                                         : t2.ok && inside(&t2, px, py, e) ? &t2
                                                                           : NULL;
                    if (!t)
                        continue;
                    if (fast)
                        hits += hit_opaque(s, g, k, t, e, unit);
                    else
                        hits += hit(s, g, k, t, e, ia, opaque);
                }
        }
    }
    for (int py = ty0 / ys; py <= ty1 / ys && ty1 >= 0; py++)
        memset(&s->pstale[py * s->w + tx0 / xs], 1, (size_t)(tx1 / xs - tx0 / xs + 1));
    for (int by = ty0 / ys / BLOCK; by <= ty1 / ys / BLOCK && ty1 >= 0; by++)
        memset(&s->bstale[by * s->bw + tx0 / xs / BLOCK], 1,
               (size_t)(tx1 / xs / BLOCK - tx0 / xs / BLOCK + 1));
    return hits;
}

/* The farthest depth among pixel (px, py)'s cells that are read (a
 * margin pixel's others are never hidden into), recomputed if stale. */
static float pixel_zmax(ry_samples *s, int px, int py)
{
    int p = py * s->w + px;
    if (s->pstale[p]) {
        int xs = s->cfg.xs, ys = s->cfg.ys;
        int c0 = px * xs < s->ux0 ? s->ux0 : px * xs;
        int c1 = px * xs + xs - 1 > s->ux1 ? s->ux1 : px * xs + xs - 1;
        int r0 = py * ys < s->uy0 ? s->uy0 : py * ys;
        int r1 = py * ys + ys - 1 > s->uy1 ? s->uy1 : py * ys + ys - 1;
        float m = -INFINITY;
        for (int r = r0; r <= r1; r++) {
            const float *z = &s->z[r * s->sw];
            for (int c = c0; c <= c1; c++)
                m = z[c] > m ? z[c] : m;
        }
        s->pzmax[p] = m;
        s->pstale[p] = 0;
    }
    return s->pzmax[p];
}

int ry_samples_occluded(ry_samples *s, float x0, float x1, float y0, float y1, float zmin)
{
    if (s->cfg.depthfilter == RY_DEPTH_MIDPOINT || !(zmin == zmin))
        return 0;
    /* the lattice cells ry_hide_grid would visit for a box this size */
    float rx0 = (float)s->x0, ry0 = (float)s->y0;
    float fx0 = floorf((x0 - rx0) * (float)s->cfg.xs), fx1 = floorf((x1 - rx0) * (float)s->cfg.xs);
    float fy0 = floorf((y0 - ry0) * (float)s->cfg.ys), fy1 = floorf((y1 - ry0) * (float)s->cfg.ys);
    if (!(fx1 >= (float)s->ux0 && fy1 >= (float)s->uy0 && fx0 <= (float)s->ux1 &&
          fy0 <= (float)s->uy1))
        return 2; /* misses the cells read: nothing to change (NaN boxes fail this and are kept) */
    int gx0 = fx0 < (float)s->ux0 ? s->ux0 : (int)fx0;
    int gx1 = fx1 > (float)s->ux1 ? s->ux1 : (int)fx1;
    int gy0 = fy0 < (float)s->uy0 ? s->uy0 : (int)fy0;
    int gy1 = fy1 > (float)s->uy1 ? s->uy1 : (int)fy1;
    /* Interpolated depths stay within a few ulps of the corners' range;
     * the margin keeps a sample whose depth ties the bound.  Whole pixels
     * are tested: a superset of the cells, so still exact. */
    float limit = zmin - 1e-5f * fabsf(zmin);
    int xs = s->cfg.xs, ys = s->cfg.ys;
    int px0 = gx0 / xs, px1 = gx1 / xs, py0 = gy0 / ys, py1 = gy1 / ys;
    for (int by = py0 / BLOCK; by <= py1 / BLOCK; by++)
        for (int bx = px0 / BLOCK; bx <= px1 / BLOCK; bx++) {
            /* a block's farthest depth bounds that of its pixels in the box */
            int b = by * s->bw + bx;
            if (s->bstale[b]) {
                float m = -INFINITY;
                for (int py = by * BLOCK; py < by * BLOCK + BLOCK && py < s->h; py++)
                    for (int px = bx * BLOCK; px < bx * BLOCK + BLOCK && px < s->w; px++)
                        m = ry_maxf(m, pixel_zmax(s, px, py));
                s->bzmax[b] = m;
                s->bstale[b] = 0;
            }
            if (s->bzmax[b] < limit)
                continue;
            /* else its pixels that the box covers, one by one */
            int qy0 = by * BLOCK > py0 ? by * BLOCK : py0;
            int qy1 = by * BLOCK + BLOCK - 1 < py1 ? by * BLOCK + BLOCK - 1 : py1;
            int qx0 = bx * BLOCK > px0 ? bx * BLOCK : px0;
            int qx1 = bx * BLOCK + BLOCK - 1 < px1 ? bx * BLOCK + BLOCK - 1 : px1;
            for (int py = qy0; py <= qy1; py++)
                for (int px = qx0; px <= qx1; px++)
                    if (!(pixel_zmax(s, px, py) < limit))
                        return 0;
        }
    return 1;
}

/* --- resolve and filter --------------------------------------------------- */

/* Composites sample i: transparent fragments nearer than the opaque hit,
 * front to back, then the opaque hit.  Writes premultiplied colour and
 * alpha.  Matte hits block what is behind them but add nothing. */
static void composite(const ry_samples *s, int i, float out[4])
{
    if (s->head[i] < 0) {
        /* the common case: at most one opaque hit */
        if (s->z[i] < INFINITY && !s->matte[i]) {
            const float *c = &s->C[3 * i];
            out[0] = c[0];
            out[1] = c[1];
            out[2] = c[2];
            out[3] = s->A[i];
        } else {
            out[0] = out[1] = out[2] = out[3] = 0;
        }
        return;
    }
    float C[3] = {0, 0, 0}, T[3] = {1, 1, 1}, A = 0;
    int nf = 0;
    const frag *list[64];
    for (int f = s->head[i]; f >= 0 && nf < 64; f = s->pool[f].next)
        if (s->pool[f].z < s->z[i])
            list[nf++] = &s->pool[f];
    /* The list is newest first; sort by depth, equal depths in arrival
     * order (oldest first), so the result does not depend on threads. */
    for (int a = 0, b = nf - 1; a < b; a++, b--) {
        const frag *t = list[a];
        list[a] = list[b];
        list[b] = t;
    }
    for (int a = 1; a < nf; a++) {
        const frag *x = list[a];
        int b = a - 1;
        while (b >= 0 && list[b]->z > x->z) {
            list[b + 1] = list[b];
            b--;
        }
        list[b + 1] = x;
    }
    float thr = s->cfg.othreshold;
    int k = 0;
    for (; k < nf; k++) {
        const float *fc = list[k]->C, *fo = list[k]->O;
        float o = (fo[0] + fo[1] + fo[2]) * (1.0f / 3);
        float tbar = (T[0] + T[1] + T[2]) * (1.0f / 3);
        if (!list[k]->matte) {
            for (int c = 0; c < 3; c++)
                C[c] += T[c] * fc[c];
            A += tbar * o;
        }
        for (int c = 0; c < 3; c++)
            T[c] *= 1 - fo[c];
        if (1 - T[0] >= thr && 1 - T[1] >= thr && 1 - T[2] >= thr)
            break;
    }
    /* the opaque hit behind them, unless they already add up to opaque */
    if (k == nf && s->z[i] < INFINITY && !s->matte[i]) {
        const float *fc = &s->C[3 * i];
        float tbar = (T[0] + T[1] + T[2]) * (1.0f / 3);
        for (int c = 0; c < 3; c++)
            C[c] += T[c] * fc[c];
        A += tbar * s->A[i];
    }
    out[0] = C[0];
    out[1] = C[1];
    out[2] = C[2];
    out[3] = A;
}

/* Composites cells [c0, c1] of the lattice row starting at sample `first`
 * into row[c0 .. c1], premultiplied rgba. */
static void composite_row(const ry_samples *s, int first, int c0, int c1, v4 *row)
{
    if (s->npool) {
        for (int c = c0; c <= c1; c++)
            composite(s, first + c, (float *)(void *)&row[c]);
        return;
    }
    /* no fragments: composite()'s common case, at most one opaque hit */
    for (int c = c0; c <= c1; c++) {
        int i = first + c;
        if (s->z[i] < INFINITY && !s->matte[i]) {
            const float *col = &s->C[3 * i];
            row[c] = (v4){col[0], col[1], col[2], s->A[i]};
        } else {
            row[c] = (v4){0, 0, 0, 0};
        }
    }
}

static float sample_depth(const ry_samples *s, int i)
{
    if (s->cfg.depthfilter == RY_DEPTH_MIDPOINT && s->z2[i] < INFINITY)
        return 0.5f * (s->z[i] + s->z2[i]);
    return s->z[i];
}

int ry_samples_filter(ry_samples *s, const uint8_t *aov_nearest, ry_pixels *out)
{
    int xs = s->cfg.xs, ys = s->cfg.ys, na = s->cfg.naov;
    /* the composited row the x pass reads, one lattice row at a time */
    if (s->sw > s->capf) {
        float *r = realloc(s->res, (size_t)s->sw * 4 * sizeof *r);
        if (!r)
            return RY_ENOMEM;
        s->res = r;
        s->capf = s->sw;
    }
    /* The taps of this region's lattice: sample offsets from a pixel's
     * first sample and their weights (the filter at the strata centres). */
    int *tap = s->tap_off;
    for (int t = 0; t < s->ntaps; t++)
        tap[t] = s->tap_dy[t] * s->sw + s->tap_dx[t];
    v4 *row = (v4 *)(void *)s->res;
    float inv = s->tap_sum != 0 ? 1.0f / s->tap_sum : 0;
    float *acc_aov = s->acc_aov;
    /* Colour and alpha in two passes, the weights being a product: along
     * x for every sample row the pixels reach, then along y. */
    int W = out->w, rx0 = out->x0 - s->x0, ry0 = out->y0 - s->y0;
    /* only the taps that weigh anything: [tx_lo, tx_hi] x [ty_lo, ty_hi] */
    int nx = s->ntaps ? s->tx_hi - s->tx_lo + 1 : 0, ny = s->ntaps ? s->ty_hi - s->ty_lo + 1 : 0;
    const float *wx = s->wx + (s->tx_lo - s->gx0), *wy = s->wy + (s->ty_lo - s->gy0);
    int r0 = ry0 * ys + s->ty_lo, r1 = (ry0 + out->h - 1) * ys + s->ty_lo + ny; /* rows [r0, r1) */
    if (r1 > r0 && (size_t)(r1 - r0) * W > (size_t)s->caph) {
        v4 *h = realloc(s->hrow, (size_t)(r1 - r0) * W * sizeof *h);
        if (!h)
            return RY_ENOMEM;
        s->hrow = h;
        s->caph = (r1 - r0) * W;
    }
    /* the cells the x pass reads in a row: [cx0, cx1] */
    int cx0 = rx0 * xs + s->tx_lo, cx1 = (rx0 + W - 1) * xs + s->tx_lo + nx - 1;
    for (int r = r0; r < r1; r++) {
        composite_row(s, r * s->sw, cx0, cx1, row);
        for (int px = 0; px < W; px++) {
            const v4 *src = &row[(rx0 + px) * xs + s->tx_lo];
            v4 acc = {0, 0, 0, 0};
            for (int i = 0; i < nx; i++)
                acc += src[i] * wx[i];
            s->hrow[(r - r0) * W + px] = acc;
        }
    }
    for (int py = 0; py < out->h; py++)
        for (int px = 0; px < W; px++) {
            const v4 *src = &s->hrow[(size_t)(py * ys) * W + px];
            v4 acc = {0, 0, 0, 0};
            for (int j = 0; j < ny; j++)
                acc += src[(size_t)j * W] * wy[j];
            float *dst = &out->rgba[4 * (py * W + px)];
            for (int c = 0; c < 4; c++)
                dst[c] = acc[c] * inv;
        }
    for (int py = 0; py < out->h; py++) {
        int Y = out->y0 + py, ry = Y - s->y0;
        for (int px = 0; px < out->w; px++) {
            int X = out->x0 + px, rx = X - s->x0;
            int own0 = ry * ys * s->sw + rx * xs;
            for (int c = 0; c < na; c++) {
                float a = 0;
                for (int t = 0; t < s->ntaps; t++)
                    a += s->tap_w[t] * s->aov[(size_t)(own0 + tap[t]) * na + c];
                acc_aov[c] = a;
            }
            if (!out->z && !(na && out->aov))
                continue;
            /* Depth and nearest-sample AOVs from the pixel's own samples. */
            float zf = s->cfg.depthfilter == RY_DEPTH_MAX ? -INFINITY : INFINITY;
            double zsum = 0;
            int nearest = own0;
            for (int ky = 0; ky < ys; ky++)
                for (int kx = 0; kx < xs; kx++) {
                    int i = own0 + ky * s->sw + kx;
                    float z = sample_depth(s, i);
                    if (s->cfg.depthfilter == RY_DEPTH_MAX)
                        zf = ry_maxf(zf, z);
                    else
                        zf = ry_minf(zf, z);
                    zsum += z;
                    if (na && s->aovz[i] < s->aovz[nearest])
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
                                                          : acc_aov[c] * inv;
            }
        }
    }
    return 0;
}
