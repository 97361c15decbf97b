/* ptx_filter_fast.c: the fast quad filter and the grid entry point.
 *
 * Same rules as the reference (ptx_filter_ref.c), same results: kernels
 * are built by the same code, edge crossings go through the same
 * splitting rules, and every weighted sum is formed in the reference's
 * order, so results agree to the bit.  What is fast:
 *   - texel loops specialised by data type and channel count, instead of
 *     a conversion switch per element;
 *   - a lookup that stays inside one face skips the splitting machinery;
 *   - kernel taps four at a time, the gaussian's with the C library's
 *     expf redone in vector registers to its bits (ptx_vexpf.c);
 *   - the grid entry point: a shading grid has one face and one du x dv,
 *     so every grid column shares one u kernel and every grid row one v
 *     kernel.  Those are built once per column and row, the horizontal
 *     (u) sums of each texel row are formed once per column and reused by
 *     every grid row that needs them, and each point is a short dot
 *     product along v.  Points whose kernel leaves the face fall back to
 *     the single-lookup path. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ptx_fast.h"
#include "ptx_vexpf.h"

/* --- element conversion ----------------------------------------------------- */

#define CONV_U8(x) ((float)(x))
#define CONV_U16(x) ((float)(x))
/* Texel rows are fetched as non-temporal: a lookup reads its few lines
 * once, and a texture larger than the caches brings new ones every
 * lookup.  Fetched the ordinary way they push out of L2 what every lookup
 * does reuse (face records, slot tables, kernel tables).  Measured on the
 * issue 4 benchmark (AMD EPYC, 86 MB of face data resident): box +7%,
 * bicubic +5%, bilinear +3%; no change with the texture cache-resident. */
#define PREFETCH_TEXELS(p) __builtin_prefetch((p), 0, 0)

#define CONV_H(x) ptxi_h2f(x)
#define CONV_F(x) (x)

/* Rows [v0, v0+vw) x columns [u0, u0+uw) of a W-wide texel array, row sums
 * restarted per row, added into res: the reference's order exactly. */
#define DEF_APPLY(NAME, T, CONV, N)                                                        \
    static void NAME(const void *data, int W, int ntx, int nch, int u0, int v0, int uw,   \
                     int vw, const float *ku, const float *kv, float *res)                 \
    {                                                                                      \
        const T *base = data;                                                              \
        float r[N > 0 ? N : PTXI_MAX_CHANNELS];                                            \
        const int n = N > 0 ? N : nch;                                                     \
        /* Rows lie a face width apart, so each starts a cache miss; asking for all of   \
         * them first lets the misses overlap instead of queueing row by row. */          \
        for (int j = 0; j < vw; j++) {                                                     \
            const T *p = base + ((size_t)(v0 + j) * W + u0) * ntx;                         \
            PREFETCH_TEXELS(p);                                                            \
            PREFETCH_TEXELS(p + (size_t)uw * ntx - 1);                                     \
        }                                                                                  \
        for (int j = 0; j < vw; j++) {                                                     \
            const T *p = base + ((size_t)(v0 + j) * W + u0) * ntx;                         \
            for (int c = 0; c < n; c++)                                                    \
                r[c] = CONV(p[c]) * ku[0];                                                 \
            for (int i = 1; i < uw; i++) {                                                 \
                p += ntx;                                                                  \
                for (int c = 0; c < n; c++)                                                \
                    r[c] += CONV(p[c]) * ku[i];                                            \
            }                                                                              \
            for (int c = 0; c < n; c++)                                                    \
                res[c] += r[c] * kv[j];                                                    \
        }                                                                                  \
    }

#if defined(__SSE2__)
#include <cpuid.h>
#include <immintrin.h>

/* The vector loops below put a texel's channels in the lanes of one SSE
 * register and do, lane by lane, the very multiplies and adds of the
 * scalar loop above, in its order: the same results to the bit, with one
 * conversion, multiply and add per texel instead of one per channel.
 * Each loads four channels from the texel's first, so up to 16 bytes past
 * the last texel are read (PTXI_TEXEL_PAD keeps them inside the block);
 * lanes past the channel count are never stored. */

static inline __m128 vload_h(const uint16_t *p) { return ptxi_h2f4(p); }

static inline __m128 vload_f(const float *p) { return _mm_loadu_ps(p); }

static inline __m128 vload_u16(const uint16_t *p)
{
    __m128i h = _mm_unpacklo_epi16(_mm_loadl_epi64((const __m128i *)(const void *)p),
                                   _mm_setzero_si128());
    return _mm_cvtepi32_ps(h);
}

static inline __m128 vload_u8(const uint8_t *p)
{
    int32_t w;
    memcpy(&w, p, 4);
    __m128i z = _mm_setzero_si128();
    __m128i b = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(w), z), z);
    return _mm_cvtepi32_ps(b);
}

/* A kernel row is 1 to 8 taps wide, and its width changes from lookup to
 * lookup, so a loop over the taps mispredicts its exit about once per
 * texel row.  Each width gets its own unrolled row loop instead: one
 * indirect jump per lookup picks it.  The sums are formed in the same
 * order, so the bits do not change. */
#define DEF_APPLY_V(ATTR, NAME, T, VLOAD, N)                                               \
    static inline __attribute__((always_inline)) ATTR __m128 NAME##_rows(                  \
        const T *base, int W, int ntx, int u0, int v0, int uw, int vw, const float *ku,    \
        const float *kv, __m128 a)                                                         \
    {                                                                                      \
        for (int j = 0; j < vw; j++) {                                                     \
            const T *p = base + ((size_t)(v0 + j) * W + u0) * ntx;                         \
            __m128 r = _mm_mul_ps(VLOAD(p), _mm_set1_ps(ku[0]));                           \
            _Pragma("GCC unroll 8") for (int i = 1; i < uw; i++)                           \
            {                                                                              \
                p += ntx;                                                                  \
                r = _mm_add_ps(r, _mm_mul_ps(VLOAD(p), _mm_set1_ps(ku[i])));               \
            }                                                                              \
            a = _mm_add_ps(a, _mm_mul_ps(r, _mm_set1_ps(kv[j])));                          \
        }                                                                                  \
        return a;                                                                          \
    }                                                                                      \
    ATTR static void NAME(const void *data, int W, int ntx, int nch, int u0, int v0, int uw,   \
                          int vw, const float *ku, const float *kv, float *res)            \
    {                                                                                      \
        (void)nch;                                                                         \
        const T *base = data;                                                              \
        /* the cubics' 4 to 8 rows as 8, the last one repeated, so the trip count is the  \
         * same from lookup to lookup and the loop's exit is predicted; box and bilinear   \
         * kernels' 1 to 3 rows, and the grid's one at a time, as they are */              \
        const T *pf = base + ((size_t)v0 * W + u0) * ntx;                                  \
        const size_t stride = (size_t)W * ntx, tail = (size_t)uw * ntx - 1;                \
        const int npf = vw <= 3 || vw > 8 ? vw : 8;                                        \
        _Pragma("GCC unroll 8") for (int j = 0; j < npf; j++)                              \
        {                                                                                  \
            PREFETCH_TEXELS(pf);                                                           \
            PREFETCH_TEXELS(pf + tail);                                                    \
            pf += stride & -(size_t)(j + 1 < vw);                                          \
        }                                                                                  \
        float io[4] = {0, 0, 0, 0};                                                        \
        memcpy(io, res, N * sizeof(float));                                                \
        __m128 a = _mm_loadu_ps(io);                                                       \
        switch (uw) {                                                                      \
        case 1: a = NAME##_rows(base, W, ntx, u0, v0, 1, vw, ku, kv, a); break;            \
        case 2: a = NAME##_rows(base, W, ntx, u0, v0, 2, vw, ku, kv, a); break;            \
        case 3: a = NAME##_rows(base, W, ntx, u0, v0, 3, vw, ku, kv, a); break;            \
        case 4: a = NAME##_rows(base, W, ntx, u0, v0, 4, vw, ku, kv, a); break;            \
        case 5: a = NAME##_rows(base, W, ntx, u0, v0, 5, vw, ku, kv, a); break;            \
        case 6: a = NAME##_rows(base, W, ntx, u0, v0, 6, vw, ku, kv, a); break;            \
        case 7: a = NAME##_rows(base, W, ntx, u0, v0, 7, vw, ku, kv, a); break;            \
        case 8: a = NAME##_rows(base, W, ntx, u0, v0, 8, vw, ku, kv, a); break;            \
        default: a = NAME##_rows(base, W, ntx, u0, v0, uw, vw, ku, kv, a); break;          \
        }                                                                                  \
        _mm_storeu_ps(io, a);                                                              \
        memcpy(res, io, N * sizeof(float));                                                \
    }

/* The F16C instruction converts four halves in one step; it is used only
 * where the CPU has it (ptxf_isa_best), so the binary still runs on any
 * x86-64. */
static inline __attribute__((target("avx,f16c"))) __m128 vload_hc(const uint16_t *p)
{
    return _mm_cvtph_ps(_mm_loadl_epi64((const __m128i *)(const void *)p));
}
#define F16C_ATTR __attribute__((target("avx,f16c")))

#define DEF_VECTOR(SUF, T, VLOAD, ATTR)                                                    \
    DEF_APPLY_V(ATTR, apply_##SUF##_2, T, VLOAD, 2)                                        \
    DEF_APPLY_V(ATTR, apply_##SUF##_3, T, VLOAD, 3)                                        \
    DEF_APPLY_V(ATTR, apply_##SUF##_4, T, VLOAD, 4)
DEF_VECTOR(u8, uint8_t, vload_u8, )
DEF_VECTOR(u16, uint16_t, vload_u16, )
DEF_VECTOR(h, uint16_t, vload_h, )
DEF_VECTOR(f, float, vload_f, )
DEF_VECTOR(hc, uint16_t, vload_hc, F16C_ATTR)
#endif

/* The scalar loops: every channel count, and the reference point for the
 * vector ones (ptxf_set_isa lets tests compare them). */
#define DEF_TYPE(SUF, T, CONV)                                                             \
    DEF_APPLY(apply_##SUF##_1, T, CONV, 1)                                                 \
    DEF_APPLY(apply_##SUF##_2s, T, CONV, 2)                                                \
    DEF_APPLY(apply_##SUF##_3s, T, CONV, 3)                                                \
    DEF_APPLY(apply_##SUF##_4s, T, CONV, 4)                                                \
    DEF_APPLY(apply_##SUF##_n, T, CONV, 0)
DEF_TYPE(u8, uint8_t, CONV_U8)
DEF_TYPE(u16, uint16_t, CONV_U16)
DEF_TYPE(h, uint16_t, CONV_H)
DEF_TYPE(f, float, CONV_F)

#if !defined(__SSE2__)
#define apply_u8_2 apply_u8_2s
#define apply_u8_3 apply_u8_3s
#define apply_u8_4 apply_u8_4s
#define apply_u16_2 apply_u16_2s
#define apply_u16_3 apply_u16_3s
#define apply_u16_4 apply_u16_4s
#define apply_h_2 apply_h_2s
#define apply_h_3 apply_h_3s
#define apply_h_4 apply_h_4s
#define apply_f_2 apply_f_2s
#define apply_f_3 apply_f_3s
#define apply_f_4 apply_f_4s
#define apply_hc_2 apply_h_2s
#define apply_hc_3 apply_h_3s
#define apply_hc_4 apply_h_4s
#endif

typedef void (*apply_fn)(const void *, int, int, int, int, int, int, int, const float *,
                         const float *, float *);

/* [scalar, vector][data type][channels: n, 1, 2, 3, 4]; with F16C only the
 * half loops change. */
static const apply_fn apply_table[2][4][5] = {
    {
        {apply_u8_n, apply_u8_1, apply_u8_2s, apply_u8_3s, apply_u8_4s},
        {apply_u16_n, apply_u16_1, apply_u16_2s, apply_u16_3s, apply_u16_4s},
        {apply_h_n, apply_h_1, apply_h_2s, apply_h_3s, apply_h_4s},
        {apply_f_n, apply_f_1, apply_f_2s, apply_f_3s, apply_f_4s},
    },
    {
        {apply_u8_n, apply_u8_1, apply_u8_2, apply_u8_3, apply_u8_4},
        {apply_u16_n, apply_u16_1, apply_u16_2, apply_u16_3, apply_u16_4},
        {apply_h_n, apply_h_1, apply_h_2, apply_h_3, apply_h_4},
        {apply_f_n, apply_f_1, apply_f_2, apply_f_3, apply_f_4},
    },
};
static const apply_fn apply_half_f16c[5] = {apply_h_n, apply_h_1, apply_hc_2, apply_hc_3,
                                            apply_hc_4};

static apply_fn pick(int isa, ptx_dtype dt, int nch)
{
    int k = nch >= 1 && nch <= 4 ? nch : 0;
    if (isa == PTXF_ISA_F16C && dt == PTX_DT_HALF)
        return apply_half_f16c[k];
    return apply_table[isa != PTXF_ISA_SCALAR][dt][k];
}

#if defined(__SSE2__)
static inline __m128 c3x(__m128 c3, __m128 c4, __m128 c5, __m128 x)
{
    return _mm_mul_ps(_mm_add_ps(_mm_mul_ps(_mm_add_ps(_mm_mul_ps(c3, x), c4), x), c5), x);
}

/* ptxk_taps for the cubics, four taps at a time: lane by lane the same
 * operations as ptxk_kfn, both pieces computed and the right one kept. */
static void cubic_taps_sse2(const ptxk_filter *f, float x1, float step, int n, float *ku)
{
    const float *c = f->cubic;
    const __m128 absmask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
    const __m128 one = _mm_set1_ps(1.0f), two = _mm_set1_ps(2.0f);
    const __m128 vx1 = _mm_set1_ps(x1), vstep = _mm_set1_ps(step);
    const __m128 c0 = _mm_set1_ps(c[0]), c1 = _mm_set1_ps(c[1]), c2 = _mm_set1_ps(c[2]);
    const __m128 c3 = _mm_set1_ps(c[3]), c4 = _mm_set1_ps(c[4]), c5 = _mm_set1_ps(c[5]);
    const __m128 c6 = _mm_set1_ps(c[6]);
    /* 4 to 8 taps for the benchmark's footprints: both blocks of four are
     * computed whenever n <= 8, so the loop's trip count does not change
     * from lookup to lookup and its exit is predicted */
    const int nb = n <= 8 ? 8 : n;
    for (int j = 0; j < nb; j += 4) {
        __m128 jf = _mm_cvtepi32_ps(_mm_add_epi32(_mm_set1_epi32(j), _mm_setr_epi32(0, 1, 2, 3)));
        __m128 x = _mm_and_ps(_mm_add_ps(vx1, _mm_mul_ps(jf, vstep)), absmask);
        /* (c0 x + c1) x x + c2 below 1, ((c3 x + c4) x + c5) x + c6 below 2 */
        __m128 near =
            _mm_add_ps(_mm_mul_ps(_mm_mul_ps(_mm_add_ps(_mm_mul_ps(c0, x), c1), x), x), c2);
        __m128 far = _mm_add_ps(c3x(c3, c4, c5, x), c6);
        __m128 lt1 = _mm_cmplt_ps(x, one), lt2 = _mm_cmplt_ps(x, two);
        __m128 r = _mm_or_ps(_mm_and_ps(lt1, near), _mm_andnot_ps(lt1, _mm_and_ps(lt2, far)));
        _mm_storeu_ps(ku + j, r); /* past n: ku has room (PTXK_MAX) */
    }
}

/* ptxk_taps for the gaussian, four taps at a time: the arguments formed as
 * ptxk_kfn forms them, their exponentials by the form of the C library's
 * expf that gives its bits (ptx_vexpf.c). */
static void gauss_taps_sse2(const ptxk_filter *f, float x1, float step, int n, float *ku)
{
    const __m128 vx1 = _mm_set1_ps(x1), vstep = _mm_set1_ps(step), m2 = _mm_set1_ps(-2.0f);
    const int nb = n <= 8 ? 8 : n; /* as for the cubics */
    float arg[PTXK_MAX + 4];
    for (int j = 0; j < nb; j += 4) {
        __m128 jf = _mm_cvtepi32_ps(_mm_add_epi32(_mm_set1_epi32(j), _mm_setr_epi32(0, 1, 2, 3)));
        __m128 x = _mm_add_ps(vx1, _mm_mul_ps(jf, vstep));
        _mm_storeu_ps(arg + j, _mm_mul_ps(_mm_mul_ps(m2, x), x));
    }
    /* eight at a time (the usual kernel is one call), then fours */
    int j = 0;
    for (; j + 8 <= nb; j += 8)
        ptxv_expf8(f->expf_form, arg + j, ku + j);
    for (; j < nb; j += 4)
        ptxv_expf4(f->expf_form, arg + j, ku + j);
}
#endif

/* The kernel taps a filter of this instruction set computes with. */
static void set_taps(ptxk_filter *kf, int isa)
{
    kf->taps = ptxk_taps;
#if defined(__SSE2__)
    if (isa >= PTXF_ISA_SSE2 && !kf->gaussian)
        kf->taps = cubic_taps_sse2;
    if (isa >= PTXF_ISA_SSE2 && kf->gaussian) {
        kf->expf_form = ptxv_expf_form();
        if (kf->expf_form != PTXV_EXPF_LIBM)
            kf->taps = gauss_taps_sse2;
    }
#else
    (void)isa;
#endif
}

int ptxf_isa_best(void)
{
#if defined(__SSE2__) && defined(__GNUC__)
    /* F16C from CPUID itself: clang's __builtin_cpu_supports has no
     * "f16c" (so the fuzz build, which is clang's, would not compile).
     * "avx" says the OS saves the vector registers F16C's VEX form uses. */
    unsigned a, b, c, d;
    if (__builtin_cpu_supports("avx") && __get_cpuid(1, &a, &b, &c, &d) && (c & bit_F16C))
        return PTXF_ISA_F16C;
    return PTXF_ISA_SSE2;
#else
    return PTXF_ISA_SCALAR;
#endif
}

static float elem_at(const uint8_t *p, ptx_dtype dt, int i)
{
    switch (dt) {
    case PTX_DT_UINT8: return (float)p[i];
    case PTX_DT_UINT16: return (float)((const uint16_t *)(const void *)p)[i];
    case PTX_DT_HALF: return ptxi_h2f(((const uint16_t *)(const void *)p)[i]);
    default: return ((const float *)(const void *)p)[i];
    }
}

static void add_const(const ptxk_ctx *c, const uint8_t *pixel, float w, float *res)
{
    const uint8_t *p = pixel + (size_t)c->firstchan * ptxi_esize(c->dt);
    for (int ch = 0; ch < c->nchan; ch++)
        res[ch] += w * elem_at(p, c->dt, ch);
}

/* 19.7 for one face, with the specialised loops. */
static void fast_apply(ptxk_ctx *c, ptxk_kernel *k, int faceid)
{
    if (k->uw <= 0 || k->vw <= 0)
        return;
    const ptx_faceinfo *fi = &c->tex->faces[faceid];
    while (k->ulog2 > fi->ulog2)
        ptxk_downres_u(k);
    while (k->vlog2 > fi->vlog2)
        ptxk_downres_v(k);
    const ptxi_fdata *fd = ptxi_get(c->tex, c->reader, faceid, k->ulog2, k->vlog2);
    if (fd->kind == PTXI_FD_CONST) {
        add_const(c, fd->data, ptxk_weight(k), c->result);
        return;
    }
    int tanvec = c->tanvec && c->nchan >= 2 && k->rot > 0;
    float tmp[PTXI_MAX_CHANNELS];
    float *res = c->result;
    if (tanvec) {
        memset(tmp, 0, (size_t)c->nchan * sizeof(float));
        res = tmp;
    }
    apply_fn fn = pick(c->isa, c->dt, c->nchan);
    size_t off = (size_t)c->firstchan * ptxi_esize(c->dt);
    if (fd->kind == PTXI_FD_PACKED) {
        fn(ptxi_fd_texels(fd) + off, 1 << k->ulog2, c->ntxchan, c->nchan, k->u, k->v, k->uw, k->vw, k->ku,
           k->kv, res);
    } else {
        int TU = 1 << fd->tulog2, TV = 1 << fd->tvlog2;
        for (int v = k->v, vw = k->vw; vw > 0;) {
            int tv = v / TV, kvv = v % TV, kvw = vw < TV - kvv ? vw : TV - kvv;
            const float *kv = k->kv + (v - k->v);
            for (int u = k->u, uw = k->uw; uw > 0;) {
                int tu = u / TU, kuu = u % TU, kuw = uw < TU - kuu ? uw : TU - kuu;
                const float *ku = k->ku + (u - k->u);
                int ti = tv * fd->ntu + tu;
                if (fd->tile_const[ti])
                    add_const(c, fd->tile[ti], ptxk_sum(ku, kuw) * ptxk_sum(kv, kvw), res);
                else
                    fn(fd->tile[ti] + off, TU, c->ntxchan, c->nchan, kuu, kvv, kuw, kvw, ku, kv,
                       res);
                uw -= kuw;
                u += kuw;
            }
            vw -= kvw;
            v += kvw;
        }
    }
    if (tanvec) {
        float *r = c->result;
        switch (k->rot) {
        case 1: r[0] -= tmp[1]; r[1] += tmp[0]; break;
        case 2: r[0] -= tmp[0]; r[1] -= tmp[1]; break;
        case 3: r[0] += tmp[1]; r[1] -= tmp[0]; break;
        }
        for (int ch = 2; ch < c->nchan; ch++)
            r[ch] += tmp[ch];
    }
}

/* --- single lookups ------------------------------------------------------------ */

/* The centre rule of 19.2 on one axis; returns 0 for a black-border miss. */
static inline int border_axis(ptx_border mode, float *x)
{
    switch (mode) {
    case PTX_BORDER_CLAMP: *x = *x < 0.0f ? 0.0f : *x > 1.0f ? 1.0f : *x; return 1;
    case PTX_BORDER_PERIODIC: *x = *x - floorf(*x); return 1;
    default: return !(*x <= -1.0f || *x >= 2.0f);
    }
}

static void ctx_init(ptxk_ctx *c, ptx_filter *f, int firstchan, int nchan)
{
    ptx_texture *t = f->tex;
    const ptxk_filter *kf = f->scratch;
    c->apply = fast_apply;
    c->isa = ptxi_fast_state(f)->isa;
    c->tex = t;
    c->reader = f->reader;
    c->dt = t->info.datatype;
    c->ntxchan = t->info.nchannels;
    c->firstchan = firstchan;
    c->nchan = nchan;
    c->umode = t->info.uborder;
    c->vmode = t->info.vborder;
    c->tanvec = t->info.edgemode == PTX_EDGE_TANVEC;
    c->noedgeblend = kf->noedgeblend;
    c->depth = 0;
    c->weight = 0;
    c->result = c->acc;
    memset(c->acc, 0, (size_t)nchan * sizeof(float));
}

/* The resolution ptxk_build picks for a filter width w on a face side of
 * 2^L texels (every kernel type: w below one texel takes the face's own,
 * at or above a quarter of the face the kernels go to levels 2, 1, 0). */
static int level_for(float w, int L)
{
    int r = ptxk_res_of(ptxk_at_least(w, ptxk_recip_pow2(L)));
    return r < 0 ? 0 : r > L ? L : r;
}

/* A lookup spends a few hundred cycles building its kernel before it
 * touches the face data, which is a chain of cache misses (slot table,
 * entry, texel rows) on a texture larger than the cache.  Starting that
 * chain first lets the misses run while the weights are computed.  Only
 * loads and prefetches: a guess that turns out wrong costs nothing but
 * bandwidth.  (Subfaces pick their level differently and are left out.) */
static void warm_up(ptx_texture *t, const ptx_faceinfo *fi, int faceid, float u, float v,
                    float wu, float wv, int rows)
{
    if (fi->flags & PTX_FACE_CONSTANT)
        return;
    int lu = level_for(wu, fi->ulog2), lv = level_for(wv, fi->vlog2);
    const ptxi_fdata *fd = ptxi_resident(t, faceid, lu, lv);
    if (!fd)
        return;
    __builtin_prefetch(fd);
    /* the rows around the lookup's centre, as if the entry were packed */
    size_t px = (size_t)t->pixelsize;
    int W = 1 << lu, H = 1 << lv;
    int uc = (int)(u * (float)W), vc = (int)(v * (float)H);
    int u0 = uc - rows < 0 ? 0 : uc - rows, u1 = uc + rows >= W ? W - 1 : uc + rows;
    int j0 = vc - rows < 0 ? 0 : vc - rows, j1 = vc + rows >= H ? H - 1 : vc + rows;
    const uint8_t *base = ptxi_fd_texels(fd);
    /* 2 rows + 1 every time, the rows past j1 clamped to it, so the trip
     * count is the same for every lookup of a filter and the loop's exit is
     * predicted */
    const size_t stride = (size_t)W * px;
    const uint8_t *p0 = base + (size_t)j0 * stride + (size_t)u0 * px;
    const uint8_t *p1 = base + (size_t)j0 * stride + (size_t)u1 * px + px - 1;
    for (int j = j0; j <= j0 + 2 * rows; j++) {
        PREFETCH_TEXELS(p0);
        PREFETCH_TEXELS(p1);
        size_t step = stride & -(size_t)(j < j1);
        p0 += step;
        p1 += step;
    }
}

void ptxi_fast_eval(ptx_filter *f, float *result, int firstchan, int nchan, int faceid, float u,
                    float v, float uw1, float vw1, float uw2, float vw2, float width, float blur)
{
    ptx_texture *t = f->tex;
    const ptxk_filter *kf = f->scratch;
    if (nchan > t->info.nchannels - firstchan)
        nchan = t->info.nchannels - firstchan;
    if (nchan <= 0)
        return;
    if (nchan > PTXI_MAX_CHANNELS)
        nchan = PTXI_MAX_CHANNELS;
    const ptx_faceinfo *fi = &t->faces[faceid];
    if (fi->flags & PTX_FACE_NBCONSTANT) {
        ptx_to_float(result, t->constdata + (size_t)faceid * t->pixelsize +
                                 (size_t)firstchan * ptxi_esize(t->info.datatype),
                     t->info.datatype, nchan);
        return;
    }
    float uw = fabsf(uw1) + fabsf(uw2), vw = fabsf(vw1) + fabsf(vw2);
    if (!border_axis(t->info.uborder, &u) || !border_axis(t->info.vborder, &v)) {
        memset(result, 0, (size_t)nchan * sizeof(float));
        return;
    }
    if (!(fi->flags & PTX_FACE_SUBFACE))
        /* box and bilinear kernels reach a texel from the centre, the
         * others up to 4 (2q taps each side, q = footprint in texels < 2) */
        warm_up(t, fi, faceid, u, v, uw * width + blur, vw * width + blur,
                kf->type == PTX_F_BOX || kf->type == PTX_F_BILINEAR ? 1 : 4);
    ptxk_kernel k;
    ptxk_lookup_kernel(kf, fi, &k, u, v, uw, vw, width, blur);
    if (k.uw <= 0 || k.vw <= 0)
        return;
    float weight = ptxk_weight(&k), one = ptxi_one_value(t->info.datatype);
    int inside =
        k.u >= 0 && k.v >= 0 && k.u + k.uw <= (1 << k.ulog2) && k.v + k.vw <= (1 << k.vlog2);
    if (inside && nchan <= 4) {
        /* the common case, without a lookup context: fast_apply's packed
         * branch for one face (no edge, so no rotation) */
        while (k.ulog2 > fi->ulog2)
            ptxk_downres_u(&k);
        while (k.vlog2 > fi->vlog2)
            ptxk_downres_v(&k);
        const ptxi_fdata *fd = ptxi_get(t, f->reader, faceid, k.ulog2, k.vlog2);
        if (fd->kind == PTXI_FD_PACKED) {
            float acc[4] = {0, 0, 0, 0};
            pick(ptxi_fast_state(f)->isa, t->info.datatype, nchan)(
                ptxi_fd_texels(fd) + (size_t)firstchan * ptxi_esize(t->info.datatype),
                1 << k.ulog2, t->info.nchannels, nchan, k.u, k.v, k.uw, k.vw, k.ku, k.kv, acc);
            float scale = 1.0f / (weight * one);
            for (int ch = 0; ch < nchan; ch++)
                result[ch] = acc[ch] * scale;
            return;
        }
    }
    ptxk_ctx c;
    ctx_init(&c, f, firstchan, nchan);
    c.weight = weight;
    if (inside)
        fast_apply(&c, &k, faceid); /* inside the face: nothing to split */
    else
        ptxk_split_and_apply(&c, &k, faceid);
    float scale = 1.0f / (c.weight * one);
    for (int ch = 0; ch < nchan; ch++)
        result[ch] = c.acc[ch] * scale;
}

/* --- the grid --------------------------------------------------------------------- */

void ptxf_init(ptxf_state *s, const ptxk_filter *kf, ptx_texture *t)
{
    memset(s, 0, sizeof *s);
    s->kf = kf;
    s->tex = t;
    s->isa = ptxf_isa_best();
}

void ptxf_set_isa(ptx_filter *f, int isa)
{
    int best = ptxf_isa_best();
    ptxf_state *s = ptxi_fast_state(f);
    s->isa = isa < 0 ? 0 : isa > best ? best : isa;
    set_taps(f->scratch, s->isa);
    f->f16c = s->isa >= PTXF_ISA_F16C;
}

void ptxf_release(ptxf_state *s)
{
    free(s->cols);
    free(s->rows);
    free(s->hsum);
    memset(s, 0, sizeof *s);
}

static int grow(void **p, size_t *cap, size_t n, size_t esize)
{
    if (n <= *cap)
        return 0;
    void *q = realloc(*p, n * esize);
    if (!q)
        return -1;
    *p = q;
    *cap = n;
    return 0;
}

/* One axis of the kernel a lookup at x with footprint w would build. */
static void build_axis(const ptxk_filter *kf, float x, float w, int facelog2, int sub,
                       ptxf_axis *a)
{
    ptxk_kernel k;
    memset(&k, 0, sizeof k);
    /* build both axes identically and keep u: the builders are per axis */
    if (sub)
        ptxk_build(kf, &k, x * 0.5f, x * 0.5f, w * 0.5f, w * 0.5f, facelog2 + 1, facelog2 + 1);
    else
        ptxk_build(kf, &k, x, x, w, w, facelog2, facelog2);
    if (sub) {
        if (k.ulog2 == 0)
            ptxk_upres_u(&k);
        k.ulog2--;
    }
    int s = 0;
    while (s < k.uw && k.ku[s] == 0)
        s++;
    int e = k.uw;
    while (e > s && k.ku[e - 1] == 0)
        e--;
    a->reslog2 = k.ulog2;
    a->k0 = k.u + s;
    a->kw = e - s;
    memcpy(a->w, k.ku + s, (size_t)a->kw * sizeof(float));
    a->sum = ptxk_sum(a->w, a->kw);
}

/* A grid point whose kernel leaves the face: the column's and row's axis
 * kernels are exactly what a single lookup there would build, so they go
 * straight to the edge rules without being built again. */
static void edge_point(ptx_filter *f, const ptxf_state *s, const ptx_grid_query *q, int i, int j,
                       int nch, float *o)
{
    const ptxf_axis *cl = &s->cols[i], *r = &s->rows[j];
    if (!cl->centre_ok || !r->centre_ok) {
        memset(o, 0, (size_t)nch * sizeof(float)); /* outside a black border */
        return;
    }
    if (cl->kw <= 0 || r->kw <= 0)
        return;
    ptxk_ctx c;
    ctx_init(&c, f, q->firstchan, nch);
    ptxk_kernel k;
    k.ulog2 = cl->reslog2;
    k.vlog2 = r->reslog2;
    k.u = cl->k0;
    k.v = r->k0;
    k.uw = cl->kw;
    k.vw = r->kw;
    k.rot = 0;
    memcpy(k.ku, cl->w, (size_t)cl->kw * sizeof(float));
    memcpy(k.kv, r->w, (size_t)r->kw * sizeof(float));
    c.weight = ptxk_weight(&k);
    ptxk_split_and_apply(&c, &k, q->faceid);
    float scale = 1.0f / (c.weight * ptxi_one_value(c.dt));
    for (int ch = 0; ch < nch; ch++)
        o[ch] = c.acc[ch] * scale;
}

int ptxi_fast_grid(ptx_filter *f, const ptx_grid_query *q, int nch, float *out)
{
    ptxf_state *s = ptxi_fast_state(f);
    ptx_texture *t = f->tex;
    const ptxk_filter *kf = f->scratch;
    const ptx_faceinfo *fi = &t->faces[q->faceid];
    int nu = q->nu + 1, nv = q->nv + 1;
    if (nch > PTXI_MAX_CHANNELS)
        nch = PTXI_MAX_CHANNELS;
    size_t np = (size_t)nu * nv;
    if (fi->flags & PTX_FACE_NBCONSTANT) {
        float val[PTXI_MAX_CHANNELS];
        ptx_to_float(val, t->constdata + (size_t)q->faceid * t->pixelsize +
                              (size_t)q->firstchan * ptxi_esize(t->info.datatype),
                     t->info.datatype, nch);
        for (size_t p = 0; p < np; p++)
            memcpy(out + p * nch, val, (size_t)nch * sizeof(float));
        return nch;
    }
    size_t cc = (size_t)s->ncols, rc = (size_t)s->nrows;
    if (grow((void **)&s->cols, &cc, (size_t)nu, sizeof *s->cols) ||
        grow((void **)&s->rows, &rc, (size_t)nv, sizeof *s->rows))
        goto per_point;
    s->ncols = (int)cc;
    s->nrows = (int)rc;
    int sub = (fi->flags & PTX_FACE_SUBFACE) != 0;
    float bl = sub ? q->blur * 2.0f : q->blur;
    float uw = fabsf(q->du) * q->width + bl, vw = fabsf(q->dv) * q->width + bl;
    for (int i = 0; i < nu; i++) {
        float u = q->u0 + (float)i * q->du;
        s->cols[i].centre_ok = border_axis(t->info.uborder, &u);
        build_axis(kf, u, uw, fi->ulog2, sub, &s->cols[i]);
    }
    for (int j = 0; j < nv; j++) {
        float v = q->v0 + (float)j * q->dv;
        s->rows[j].centre_ok = border_axis(t->info.vborder, &v);
        build_axis(kf, v, vw, fi->vlog2, sub, &s->rows[j]);
    }
    int ru = s->cols[0].reslog2, rv = s->rows[0].reslog2;
    if (ru > fi->ulog2 || rv > fi->vlog2)
        goto per_point; /* a kernel coarser than the face: the general path down-reses it */
    int U = 1 << ru, V = 1 << rv;
    const ptxi_fdata *fd = ptxi_get(t, f->reader, q->faceid, ru, rv);
    if (fd->kind == PTXI_FD_TILED)
        goto per_point;
    /* the texel rows interior grid rows need */
    int tr0 = V, tr1 = -1;
    for (int j = 0; j < nv; j++) {
        const ptxf_axis *r = &s->rows[j];
        if (r->centre_ok && r->k0 >= 0 && r->k0 + r->kw <= V) {
            if (r->k0 < tr0) tr0 = r->k0;
            if (r->k0 + r->kw - 1 > tr1) tr1 = r->k0 + r->kw - 1;
        }
    }
    int ntr = tr1 >= tr0 ? tr1 - tr0 + 1 : 0;
    size_t hn = (size_t)ntr * nu * nch;
    if (grow((void **)&s->hsum, &s->nhsum, hn ? hn : 1, sizeof *s->hsum))
        goto per_point;
    ptx_dtype dt = t->info.datatype;
    int ntx = t->info.nchannels, es = ptxi_esize(dt);
    float one = ptxi_one_value(dt);
    float cval[PTXI_MAX_CHANNELS];
    if (fd->kind == PTXI_FD_CONST) {
        for (int c = 0; c < nch; c++)
            cval[c] = elem_at(fd->data + (size_t)q->firstchan * es, dt, c);
    } else if (ntr > 0) {
        apply_fn fn = pick(s->isa, dt, nch);
        const uint8_t *base = fd->data + (size_t)q->firstchan * es;
        float kv1 = 1.0f;
        for (int i = 0; i < nu; i++) {
            const ptxf_axis *cl = &s->cols[i];
            if (!(cl->centre_ok && cl->k0 >= 0 && cl->k0 + cl->kw <= U))
                continue;
            for (int r = 0; r < ntr; r++) {
                float *h = s->hsum + ((size_t)r * nu + i) * nch;
                memset(h, 0, (size_t)nch * sizeof(float));
                /* one texel row with kv = 1: h = row sum exactly */
                fn(base, U, ntx, nch, cl->k0, tr0 + r, cl->kw, 1, cl->w, &kv1, h);
            }
        }
    }
    for (int j = 0; j < nv; j++) {
        const ptxf_axis *r = &s->rows[j];
        int rin = r->centre_ok && r->k0 >= 0 && r->k0 + r->kw <= V;
        for (int i = 0; i < nu; i++) {
            const ptxf_axis *cl = &s->cols[i];
            float *o = out + ((size_t)j * nu + i) * nch;
            int in = rin && cl->centre_ok && cl->k0 >= 0 && cl->k0 + cl->kw <= U;
            if (!in) {
                edge_point(f, s, q, i, j, nch, o);
                continue;
            }
            float w = cl->sum * r->sum;
            float scale = 1.0f / (w * one);
            if (fd->kind == PTXI_FD_CONST) {
                for (int c = 0; c < nch; c++)
                    o[c] = (0.0f + w * cval[c]) * scale;
                continue;
            }
            float acc[PTXI_MAX_CHANNELS];
            for (int c = 0; c < nch; c++)
                acc[c] = 0;
            for (int l = 0; l < r->kw; l++) {
                const float *h = s->hsum + ((size_t)(r->k0 + l - tr0) * nu + i) * nch;
                for (int c = 0; c < nch; c++)
                    acc[c] += h[c] * r->w[l];
            }
            for (int c = 0; c < nch; c++)
                o[c] = acc[c] * scale;
        }
    }
    return nch;
per_point:
    for (int j = 0; j < nv; j++)
        for (int i = 0; i < nu; i++) {
            float u = q->u0 + (float)i * q->du, v = q->v0 + (float)j * q->dv;
            ptxi_fast_eval(f, out + ((size_t)j * nu + i) * nch, q->firstchan, nch, q->faceid, u,
                           v, q->du, 0, 0, q->dv, q->width, q->blur);
        }
    return nch;
}
