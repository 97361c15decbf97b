/* ptx_filter_int.h: what the filter implementations share: the separable
 * kernel, the per-lookup context, and kernel construction (19.3), which
 * the reference and the fast filter build identically. */
#ifndef PTX_FILTER_INT_H
#define PTX_FILTER_INT_H

#include <math.h>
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
    float cubic[7];
    /* ku[j] = kernel function at x1 + j * step, 0 <= j < n: ptxk_taps, or
     * the fast filter's vector form of it (same bits), which may write
     * up to 3 more; ku is a kernel's PTXK_MAX array */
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
void ptxk_build(const ptxk_filter *f, ptxk_kernel *k, float u, float v, float uw, float vw,
                int fulog2, int fvlog2);
/* The kernel of one lookup on face f (19.2-19.3): footprint widths uw, vw
 * scaled by width and widened by blur, subfaces handled, zero taps
 * stripped.  Both filters start here. */
void ptxk_lookup_kernel(const ptxk_filter *kf, const ptx_faceinfo *f, ptxk_kernel *k, float u,
                        float v, float uw, float vw, float width, float blur);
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
static inline float ptxk_weight(const ptxk_kernel *k) { return ptxk_sum(k->ku, k->uw) * ptxk_sum(k->kv, k->vw); }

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
void ptxk_upres_u(ptxk_kernel *k);

#endif
