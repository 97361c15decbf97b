/* ptx_filter_int.h: what the filter implementations share: the separable
 * kernel, the per-lookup context, and kernel construction (19.3), which
 * the reference and the fast filter build identically. */
#ifndef PTX_FILTER_INT_H
#define PTX_FILTER_INT_H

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
typedef struct ptxk_filter {
    ptx_filter_type type;
    int lerp, noedgeblend, gaussian;
    float cubic[7];
} ptxk_filter;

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
float ptxk_kfn(const ptxk_filter *f, float x);
float ptxk_smooth(float x);
void ptxk_cubic_coeffs(float sharpness, float c[7]);
int ptxk_res_of(float w);
float ptxk_recip_pow2(int n);
float ptxk_weight(const ptxk_kernel *k);
void ptxk_rotate(ptxk_kernel *k, int r);
void ptxk_downres_u(ptxk_kernel *k);
void ptxk_downres_v(ptxk_kernel *k);
void ptxk_upres_u(ptxk_kernel *k);

#endif
