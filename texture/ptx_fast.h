/* ptx_fast.h: per-filter state of the fast filter (ptx_filter_fast.c).
 *
 * The grid entry point keeps its per-column and per-row kernels and its
 * table of horizontal sums here; they only grow, so a warm filter
 * allocates nothing per grid. */
#ifndef PTX_FAST_H
#define PTX_FAST_H

#include "ptx_filter_int.h"

/* One axis of a separable kernel. */
typedef struct ptxf_axis {
    int reslog2, k0, kw;
    int centre_ok;       /* 0: black-border miss at this position */
    float sum;           /* sum of the weights, as the reference adds them */
    float w[PTXK_MAX];
} ptxf_axis;

/* Which texel loops the fast filter runs: all give the same bits. */
enum { PTXF_ISA_SCALAR, PTXF_ISA_SSE2, PTXF_ISA_F16C };

typedef struct ptxf_state {
    int isa;             /* PTXF_ISA_*, the best this CPU has unless set */
    const ptxk_filter *kf;
    ptx_texture *tex;
    ptxf_axis *cols, *rows;
    int ncols, nrows;
    float *hsum;         /* horizontal sums: texel rows x columns x channels */
    size_t nhsum;
} ptxf_state;

void ptxf_init(ptxf_state *s, const ptxk_filter *kf, ptx_texture *t);
void ptxf_release(ptxf_state *s);
ptxf_state *ptxi_fast_state(ptx_filter *f);
int ptxf_isa_best(void);
/* A fast filter's texel loops and kernel taps: the best the CPU has (set
 * when the filter is made), or for tests a lesser instruction set
 * (clamped to what the CPU has). */
void ptxf_set_isa(ptx_filter *f, int isa);

#endif
