/* ptx_filter_int.h: what the filter implementations share: the separable
 * kernel, the per-lookup context, and kernel construction (19.3), which
 * the reference and the fast filter build identically. */
#ifndef PTX_FILTER_INT_H
#define PTX_FILTER_INT_H

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "ptx_int.h"

#define PTXK_MAX 32       /* kernel taps per axis, with room for up-res */
#define PTXK_MAX_DEPTH 64 /* nested edge crossings (guards damaged adjacency) */

typedef struct ptxk_kernel {
    int ulog2, vlog2; /* the resolution the kernel addresses */
    int u, v;         /* first texel, may lie outside the face */
    int uw, vw;       /* taps */
    int rot;          /* quarter turns accumulated crossing edges (tanvec) */
    float ku[PTXK_MAX], kv[PTXK_MAX];
} ptxk_kernel;

/* A filter's fixed settings. */
typedef struct ptxk_filter ptxk_filter;
struct ptxk_filter {
    ptx_filter_type type;
    int lerp, noedgeblend, gaussian;
    int expf_form; /* the fast filter's gaussian taps: PTXV_EXPF_* (ptx_vexpf.h) */
    float cubic[7];
    /* ku[j] = kernel function at x1 + j * step, 0 <= j < n: ptxk_taps, or
     * the fast filter's vector form of it (same bits), which may write
     * up to 8 entries or n rounded up to 4; ku is a kernel's PTXK_MAX
     * array */
    void (*taps)(const ptxk_filter *f, float x1, float step, int n, float *ku);
};

void ptxk_taps(const ptxk_filter *f, float x1, float step, int n, float *ku);

/* One lookup in progress. */
typedef struct ptxk_ctx ptxk_ctx;
struct ptxk_ctx {
    /* applies a kernel piece to one face (19.7): the reference's loops or
     * the fast filter's */
    void (*apply)(ptxk_ctx *c, ptxk_kernel *k, int faceid);
    int isa;            /* the fast filter's texel loops (ptx_fast.h) */
    ptx_texture *tex;
    ptxi_reader *reader;
    ptx_dtype dt;
    int ntxchan, firstchan, nchan;
    ptx_border umode, vmode;
    int tanvec, noedgeblend;
    int depth;
    float weight;
    float *result;
    float acc[PTXI_MAX_CHANNELS];
};

/* 19.4/19.5: split at edges, cross to neighbours and corners, apply. */
void ptxk_split_and_apply(ptxk_ctx *c, ptxk_kernel *k, int faceid);
void ptxk_apply_ref(ptxk_ctx *c, ptxk_kernel *k, int faceid);
void ptxk_filter_init(ptxk_filter *f, const ptx_filter_opts *o);
/* Fills the lookup context; returns 0 when the lookup is already done:
 * nothing to write, or a neighbourhood-constant face, whose value it
 * writes to result. */
int ptxk_prepare(ptx_filter *flt, const ptxk_filter *kf, ptxk_ctx *c, float *result, int firstchan,
                 int nchan, int faceid);
/* 19.2 step 2 for the lookup centre; returns 1 for a black-border miss. */
int ptxk_border_centre(const ptxk_ctx *c, float *u, float *v);
void ptxk_width4_axis(const ptxk_filter *f, float u, float w, int facelog2, int *reslog2, int *k0,
                      int *kw, float *ku);
void ptxk_cubic_coeffs(float sharpness, float c[7]);

/* The small helpers below run a few dozen times per lookup, so they are
 * inline. */

/* The kernel function: the gaussian, or the cubic of f->cubic. */
static inline float ptxk_kfn(const ptxk_filter *f, float x)
{
    if (f->gaussian)
        return expf(-2.0f * x * x);
    const float *c = f->cubic;
    x = fabsf(x);
    if (x < 1.0f)
        return (c[0] * x + c[1]) * x * x + c[2];
    if (x < 2.0f)
        return ((c[3] * x + c[4]) * x + c[5]) * x + c[6];
    return 0.0f;
}

/* Weights summed in order, as the reference adds them. */
static inline float ptxk_sum(const float *p, int n)
{
    float r = 0;
    for (int i = 0; i < n; i++)
        r += p[i];
    return r;
}

/* The kernel's total weight. */
static inline float ptxk_weight(const ptxk_kernel *k)
{
    return ptxk_sum(k->ku, k->uw) * ptxk_sum(k->kv, k->vw);
}

/* The smoothstep blend of the large-footprint kernels. */
static inline float ptxk_smooth(float x)
{
    x = fabsf(x);
    return x < 1.0f ? (2.0f * x - 3.0f) * x * x + 1.0f : 0.0f;
}

/* The resolution (log2) whose texel is w wide: minus w's binary exponent. */
static inline int ptxk_res_of(float w)
{
    uint32_t bits;
    memcpy(&bits, &w, 4);
    return 127 - (int)((bits >> 23) & 0xff);
}

/* 2^-n, exactly. */
static inline float ptxk_recip_pow2(int n)
{
    uint32_t bits = (uint32_t)(127 - n) << 23;
    float f;
    memcpy(&f, &bits, 4);
    return f;
}

/* floorf and ceilf, exactly (signed zeros, NaN and infinities too), without
 * the call into libm that baseline x86-64 makes for them.  Past 2^23
 * every float is an integer. */
static inline float ptxk_floor(float x)
{
    if (!(fabsf(x) < 0x1p23f) || x == 0)
        return x;
    float t = (float)(int)x;
    return t > x ? t - 1.0f : t;
}

static inline float ptxk_ceil(float x)
{
    if (!(fabsf(x) < 0x1p23f) || x == 0)
        return x;
    float t = (float)(int)x, r = t < x ? t + 1.0f : t;
    return r == 0 ? copysignf(0.0f, x) : r;
}

/* fmaxf(w, m) and fminf(w, m) for a bound m that is not NaN (NaN w gives
 * m, as fmaxf and fminf do), without the call into libm. */
static inline float ptxk_at_least(float w, float m) { return w > m ? w : m; }
static inline float ptxk_at_most(float w, float m) { return w < m ? w : m; }
void ptxk_rotate(ptxk_kernel *k, int r);
void ptxk_downres_u(ptxk_kernel *k);
void ptxk_downres_v(ptxk_kernel *k);

/* --- kernel construction (19.3), inline: a third of every lookup
 * --------------- */

/* Drops zero weights at either end of both axes. */
static inline void ptxk_strip_zeros(ptxk_kernel *k)
{
    int s = 0;
    while (s < k->uw && k->ku[s] == 0)
        s++;
    if (s) {
        memmove(k->ku, k->ku + s, (size_t)(k->uw - s) * sizeof(float));
        k->u += s;
        k->uw -= s;
    }
    while (k->uw > 0 && k->ku[k->uw - 1] == 0)
        k->uw--;
    s = 0;
    while (s < k->vw && k->kv[s] == 0)
        s++;
    if (s) {
        memmove(k->kv, k->kv + s, (size_t)(k->vw - s) * sizeof(float));
        k->v += s;
        k->vw -= s;
    }
    while (k->vw > 0 && k->kv[k->vw - 1] == 0)
        k->vw--;
}

/* Twice the resolution along u (v): each weight split over two texels. */
static inline void ptxk_upres_u(ptxk_kernel *k)
{
    for (int i = k->uw - 1; i >= 0; i--)
        k->ku[2 * i] = k->ku[2 * i + 1] = k->ku[i] / 2;
    k->uw *= 2;
    k->u *= 2;
    k->ulog2++;
}

static inline void ptxk_upres_v(ptxk_kernel *k)
{
    for (int i = k->vw - 1; i >= 0; i--)
        k->kv[2 * i] = k->kv[2 * i + 1] = k->kv[i] / 2;
    k->vw *= 2;
    k->v *= 2;
    k->vlog2++;
}

/* One axis of a box kernel: whole texels weigh 1, the partly covered ends
 * their covered fraction. */
static inline __attribute__((always_inline)) void
ptxk_box_axis(float u, float w, int facelog2, int *reslog2, int *k0, int *kw, float *ku)
{
    w = ptxk_at_most(w, 1.0f);
    w = ptxk_at_least(w, ptxk_recip_pow2(facelog2));
    int r = ptxk_res_of(w);
    float R = (float)(1 << r);
    *reslog2 = r;
    float p = u * R, q = w * R;
    float a = p - 0.5f * q, b = p + 0.5f * q;
    float af = ptxk_floor(a), bc = ptxk_ceil(b);
    *k0 = (int)af;
    *kw = (int)bc - *k0;
    float f1 = 1.0f - (a - af), f2 = 1.0f - (bc - b);
    /* q = w R is in [1, 2) (w is clamped to [2^-facelog2, 1] and R is the
     * power of two that puts it there), so the kernel spans 1 to 3 texels,
     * 4 at most after rounding: written without the loop, whose trip count
     * is a coin toss from lookup to lookup.  The inner ones are written
     * for any width, before the end weight that may replace one (ku is
     * PTXK_MAX long); the loop stays for widths that cannot happen. */
    float first = *kw == 1 ? f1 + f2 - 1.0f : f1;
    ku[1] = ku[2] = 1.0f;
    for (int i = 3; i < *kw - 1; i++)
        ku[i] = 1.0f;
    ku[*kw - 1] = f2;
    ku[0] = first;
}

/* One axis of a bilinear kernel: the two texels around u, by distance. */
static inline __attribute__((always_inline)) void
ptxk_bilinear_axis(float u, float w, int facelog2, int *reslog2, int *k0, int *kw, float *ku)
{
    w = ptxk_at_most(w, 1.0f);
    w = ptxk_at_least(w, ptxk_recip_pow2(facelog2));
    int r = ptxk_res_of(w);
    *reslog2 = r;
    float p = u * (float)(1 << r) - 0.5f;
    float pf = ptxk_floor(p);
    *k0 = (int)pf;
    *kw = 2;
    float frac = p - pf;
    ku[0] = 1.0f - frac;
    ku[1] = frac;
}

/* The kernel of filter f at (u, v) with footprint (uw, vw) on a face of
 * 2^fulog2 x 2^fvlog2 texels. */
static inline __attribute__((always_inline)) void ptxk_build(const ptxk_filter *f, ptxk_kernel *k,
                                                             float u, float v, float uw, float vw,
                                                             int fulog2, int fvlog2)
{
    /* the weights past uw and vw are never read */
    memset(k, 0, offsetof(ptxk_kernel, ku));
    if (f->type == PTX_F_BOX) {
        ptxk_box_axis(u, uw, fulog2, &k->ulog2, &k->u, &k->uw, k->ku);
        ptxk_box_axis(v, vw, fvlog2, &k->vlog2, &k->v, &k->vw, k->kv);
    } else if (f->type == PTX_F_BILINEAR) {
        ptxk_bilinear_axis(u, uw, fulog2, &k->ulog2, &k->u, &k->uw, k->ku);
        ptxk_bilinear_axis(v, vw, fvlog2, &k->vlog2, &k->v, &k->vw, k->kv);
    } else {
        ptxk_width4_axis(f, u, uw, fulog2, &k->ulog2, &k->u, &k->uw, k->ku);
        ptxk_width4_axis(f, v, vw, fvlog2, &k->vlog2, &k->v, &k->vw, k->kv);
    }
}

/* The kernel of one lookup on face f (19.2-19.3): footprint widths uw, vw
 * scaled by width and widened by blur, subfaces handled, zero taps
 * stripped.  Both filters start here. */
static inline __attribute__((always_inline)) void
ptxk_lookup_kernel(const ptxk_filter *kf, const ptx_faceinfo *f, ptxk_kernel *k, float u, float v,
                   float uw, float vw, float width, float blur)
{
    if (f->flags & PTX_FACE_SUBFACE) {
        /* a subface is filtered as half of its parent quad, at twice its
         * resolution, then addressed back at its own */
        uw = uw * width + blur * 2.0f;
        vw = vw * width + blur * 2.0f;
        ptxk_build(kf, k, u * 0.5f, v * 0.5f, uw * 0.5f, vw * 0.5f, f->ulog2 + 1, f->vlog2 + 1);
        if (k->ulog2 == 0)
            ptxk_upres_u(k);
        if (k->vlog2 == 0)
            ptxk_upres_v(k);
        k->ulog2--;
        k->vlog2--;
    } else {
        uw = uw * width + blur;
        vw = vw * width + blur;
        ptxk_build(kf, k, u, v, uw, vw, f->ulog2, f->vlog2);
    }
    ptxk_strip_zeros(k);
}

#endif
