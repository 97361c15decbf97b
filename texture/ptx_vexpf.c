/* ptx_vexpf.c: expf four lanes at a time, to the bit of the C library's.
 *
 * A gaussian kernel tap is expf(-2 x^2), and the reference filter calls
 * the C library for each one: a call per tap, a third of a gaussian
 * lookup.  glibc's expf (2.28 on, from ARM's optimized routines) is a short
 * branch-free sequence in double precision: x N / ln 2 = k + r with N = 32,
 * 2^(k/N) from a table of 32, a cubic in r.  Done lane by lane with the
 * same constants and the same roundings it gives the same floats.  glibc
 * picks one of two forms at load time, with fused multiply-adds or
 * without, and the two round differently, so both are here.
 *
 * Nothing here assumes which C library is linked: ptxv_expf_form() tries
 * the forms against expf() and returns one that matches on every argument
 * tried, or PTXV_EXPF_LIBM, in which case callers use expf() itself.  The
 * arguments include 24 where glibc's expf is not correctly rounded, which
 * any other way of computing it, a correctly rounded one above all, would
 * round differently.  glibc's own two forms differ only rarely (on one
 * float in 6 x 10^8, in a sweep of every seventh), so the one tried first
 * is the one glibc picks on the same CPU: fused where AVX2 and FMA are.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "ptx_vexpf.h"

#if defined(__SSE2__)
#include <immintrin.h>

/* tab[i] = bits of 2^(i/32) - (i << 52) / 32: adding k << 47 to an entry
 * gives 2^(k/32) for any integer k with k mod 32 = i. */
static const uint64_t expf_tab[32] = {
    0x3ff0000000000000, 0x3fefd9b0d3158574, 0x3fefb5586cf9890f, 0x3fef9301d0125b51,
    0x3fef72b83c7d517b, 0x3fef54873168b9aa, 0x3fef387a6e756238, 0x3fef1e9df51fdee1,
    0x3fef06fe0a31b715, 0x3feef1a7373aa9cb, 0x3feedea64c123422, 0x3feece086061892d,
    0x3feebfdad5362a27, 0x3feeb42b569d4f82, 0x3feeab07dd485429, 0x3feea47eb03a5585,
    0x3feea09e667f3bcd, 0x3fee9f75e8ec5f74, 0x3feea11473eb0187, 0x3feea589994cce13,
    0x3feeace5422aa0db, 0x3feeb737b0cdc5e5, 0x3feec49182a3f090, 0x3feed503b23e255d,
    0x3feee89f995ad3ad, 0x3feeff76f2fb5e47, 0x3fef199bdd85529c, 0x3fef3720dcef9069,
    0x3fef5818dcfba487, 0x3fef7c97337b9b5f, 0x3fefa4afa2a490da, 0x3fefd0765b6e4540,
};
#define INVLN2N 0x1.71547652b82fep+5 /* 32 / ln 2 */
#define SHIFT 0x1.8p+52              /* adding it rounds to an integer, kept in the low bits */
#define C0 0x1.c6af84b912394p-20     /* 2^(r/32) ~ C0 r^3 + C1 r^2 + C2 r + 1 */
#define C1 0x1.ebfce50fac4f3p-13
#define C2 0x1.62e42ff0c52d6p-6

/* 2^(k/32) for the two integers k whose bits are the low halves of ki's
 * lanes (kd + SHIFT, as the library forms it). */
static inline __m128d scale2(__m128i ki)
{
    __m128i idx = _mm_and_si128(ki, _mm_set1_epi64x(31));
    int i0 = _mm_cvtsi128_si32(idx), i1 = _mm_cvtsi128_si32(_mm_unpackhi_epi64(idx, idx));
    __m128i t = _mm_set_epi64x((long long)expf_tab[i1], (long long)expf_tab[i0]);
    return _mm_castsi128_pd(_mm_add_epi64(t, _mm_slli_epi64(ki, 47)));
}

/* glibc's __expf_sse2 on two lanes. */
static inline __m128d expf2_plain(__m128d xd)
{
    const __m128d shift = _mm_set1_pd(SHIFT);
    __m128d z = _mm_mul_pd(_mm_set1_pd(INVLN2N), xd);
    __m128d kd = _mm_add_pd(z, shift);
    __m128d s = scale2(_mm_castpd_si128(kd));
    kd = _mm_sub_pd(kd, shift);
    __m128d r = _mm_sub_pd(z, kd);
    __m128d y1 = _mm_add_pd(_mm_mul_pd(_mm_set1_pd(C2), r), _mm_set1_pd(1.0));
    __m128d p = _mm_add_pd(_mm_mul_pd(_mm_set1_pd(C0), r), _mm_set1_pd(C1));
    __m128d y = _mm_add_pd(_mm_mul_pd(p, _mm_mul_pd(r, r)), y1);
    return _mm_mul_pd(y, s);
}

#define FMA_ATTR __attribute__((target("avx,fma")))
#define AVX2_ATTR __attribute__((target("avx2,fma")))

/* glibc's __expf_fma: the same steps, fused where it fuses, on a vector of
 * doubles VD with intrinsics prefixed P (_mm: two lanes, _mm256: four);
 * SCALE(kd) gives 2^(k/32) for the integers in kd's low bits. */
#define DEF_EXPF_FUSED(NAME, ATTR, VD, P, SCALE)                                           \
    static inline ATTR VD NAME(VD xd)                                                      \
    {                                                                                      \
        const VD shift = P##_set1_pd(SHIFT), invln2n = P##_set1_pd(INVLN2N);               \
        VD kd = P##_fmadd_pd(invln2n, xd, shift);                                          \
        VD s = SCALE(kd);                                                                  \
        kd = P##_sub_pd(kd, shift);                                                        \
        VD r = P##_fmsub_pd(invln2n, xd, kd);                                              \
        VD p = P##_fmadd_pd(r, P##_set1_pd(C0), P##_set1_pd(C1));                          \
        VD y1 = P##_fmadd_pd(r, P##_set1_pd(C2), P##_set1_pd(1.0));                        \
        VD y = P##_fmadd_pd(p, P##_mul_pd(r, r), y1);                                      \
        return P##_mul_pd(y, s);                                                           \
    }

static inline __m128d scale2_of(__m128d kd) { return scale2(_mm_castpd_si128(kd)); }

/* four lanes: the table read by one gather */
static inline AVX2_ATTR __m256d scale4_of(__m256d kd)
{
    __m256i ki = _mm256_castpd_si256(kd);
    __m256i t = _mm256_i64gather_epi64((const long long *)expf_tab,
                                       _mm256_and_si256(ki, _mm256_set1_epi64x(31)), 8);
    return _mm256_castsi256_pd(_mm256_add_epi64(t, _mm256_slli_epi64(ki, 47)));
}

DEF_EXPF_FUSED(expf2_fused, FMA_ATTR, __m128d, _mm, scale2_of)
DEF_EXPF_FUSED(expf4d_fused, AVX2_ATTR, __m256d, _mm256, scale4_of)

/* The library's branch-free path: |x| below 88, by its test on the top
 * 12 bits.  Beyond, and for NaN and infinities, it takes branches this
 * does not, so such arguments go to expf(). */
static inline int in_range4(__m128 x)
{
    __m128i top = _mm_and_si128(_mm_srli_epi32(_mm_castps_si128(x), 20), _mm_set1_epi32(0x7ff));
    return _mm_movemask_epi8(_mm_cmpgt_epi32(top, _mm_set1_epi32(0x42a))) == 0;
}

static void expf4_libm(const float *x, float *out)
{
    for (int i = 0; i < 4; i++)
        out[i] = expf(x[i]);
}

/* Four floats by a two-lane form, or by expf() when one is out of its
 * range. */
#define DEF_EXPF4(NAME, ATTR, EXPF2)                                                       \
    static ATTR void NAME(const float *x, float *out)                                      \
    {                                                                                      \
        __m128 xf = _mm_loadu_ps(x);                                                       \
        if (!in_range4(xf)) {                                                              \
            expf4_libm(x, out);                                                            \
            return;                                                                        \
        }                                                                                  \
        __m128 lo = _mm_cvtpd_ps(EXPF2(_mm_cvtps_pd(xf)));                                 \
        __m128 hi = _mm_cvtpd_ps(EXPF2(_mm_cvtps_pd(_mm_movehl_ps(xf, xf))));              \
        _mm_storeu_ps(out, _mm_movelh_ps(lo, hi));                                         \
    }
DEF_EXPF4(expf4_plain, , expf2_plain)
DEF_EXPF4(expf4_fused, FMA_ATTR, expf2_fused)

void ptxv_expf4(int form, const float *x, float *out)
{
    switch (form) {
    case PTXV_EXPF_PLAIN: expf4_plain(x, out); break;
    case PTXV_EXPF_FUSED: expf4_fused(x, out); break;
    default: expf4_libm(x, out); break;
    }
}

/* The fused form is chosen only where AVX2 is (ptxv_expf_form), so eight
 * lanes can go four doubles at a time (expf4d_fused): the same operations,
 * lane by lane, as expf2_fused. */
static AVX2_ATTR void expf8_fused(const float *x, float *out)
{
    __m128 lo = _mm_loadu_ps(x), hi = _mm_loadu_ps(x + 4);
    if (!in_range4(lo) || !in_range4(hi)) {
        expf4_fused(x, out);
        expf4_fused(x + 4, out + 4);
        return;
    }
    _mm_storeu_ps(out, _mm256_cvtpd_ps(expf4d_fused(_mm256_cvtps_pd(lo))));
    _mm_storeu_ps(out + 4, _mm256_cvtpd_ps(expf4d_fused(_mm256_cvtps_pd(hi))));
}

void ptxv_expf8(int form, const float *x, float *out)
{
    if (form == PTXV_EXPF_FUSED) {
        expf8_fused(x, out);
        return;
    }
    ptxv_expf4(form, x, out);
    ptxv_expf4(form, x + 4, out + 4);
}

/* Arguments where glibc's expf is not correctly rounded: every 3500th of
 * the 83828 such floats in [-32, -2^-8], found against expl.  A library
 * that computes expf otherwise, a correctly rounded one above all, rounds
 * these differently. */
static const float witness[24] = {
    -0x1.002076p-8f, -0x1.5f947ep-8f, -0x1.a75bdp-8f,  -0x1.e90972p-8f, -0x1.49b88p-7f,
    -0x1.c4ebe4p-7f, -0x1.0b583cp-6f, -0x1.c58d82p-6f, -0x1.2305cp-5f,  -0x1.a32ce4p-5f,
    -0x1.239158p-4f, -0x1.9d50eap-4f, -0x1.246ceap-3f, -0x1.b278dap-3f, -0x1.5654ecp-2f,
    -0x1.1390c2p-1f, -0x1.b77c3ap-1f, -0x1.665cep+0f,  -0x1.09434p+1f,  -0x1.afc094p+1f,
    -0x1.5c723ap+2f, -0x1.04d778p+3f, -0x1.b05a8cp+3f, -0x1.5e3d28p+4f,
};

static int same4(int form, const float *x)
{
    float a[4];
    ptxv_expf4(form, x, a);
    for (int l = 0; l < 4; l++) {
        float e = expf(x[l]);
        if (memcmp(&e, &a[l], sizeof e))
            return 0;
    }
    return 1;
}

/* Does this form give expf's bits on the witnesses and on 4096 arguments
 * from -90 to 5 (the gaussian's are in [-32, 0]), spaced by a step that is
 * no simple fraction of the table's, so they fall everywhere between its
 * points? */
static int form_matches(int form)
{
    for (int i = 0; i < 24; i += 4)
        if (!same4(form, witness + i))
            return 0;
    float x[4];
    for (int i = 0; i < 4096; i += 4) {
        for (int l = 0; l < 4; l++)
            x[l] = -90.0f + (float)(i + l) * (95.0f / 4096.0f) * 0.99951171875f;
        if (!same4(form, x))
            return 0;
    }
    return 1;
}

int ptxv_expf_form(void)
{
#if defined(__GNUC__)
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
        form_matches(PTXV_EXPF_FUSED))
        return PTXV_EXPF_FUSED;
#endif
    if (form_matches(PTXV_EXPF_PLAIN))
        return PTXV_EXPF_PLAIN;
    return PTXV_EXPF_LIBM;
}

#else

void ptxv_expf4(int form, const float *x, float *out)
{
    (void)form;
    for (int i = 0; i < 4; i++)
        out[i] = expf(x[i]);
}

void ptxv_expf8(int form, const float *x, float *out)
{
    ptxv_expf4(form, x, out);
    ptxv_expf4(form, x + 4, out + 4);
}

int ptxv_expf_form(void) { return PTXV_EXPF_LIBM; }

#endif
