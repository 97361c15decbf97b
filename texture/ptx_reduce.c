/* ptx_reduce.c: texel arithmetic that must match the public library bit for
 * bit: difference coding, interleaving, alpha multiply and divide, the
 * 2x2 / pair / triangle reductions, face averages and the reduction order
 * (format sections 10, 11, 16).
 *
 * Each operation is written once per element type with a macro, in the
 * reference's evaluation order: integer sums in int then shifted, float
 * sums left to right in float32, half via float32 and ptx_float_to_half. */
#include <stdlib.h>
#include <string.h>

#include "ptx_int.h"

int ptx_dtype_size(ptx_dtype dt)
{
    static const int s[] = {1, 2, 2, 4};
    return (unsigned)dt < 4 ? s[dt] : 0;
}

const char *ptx_dtype_name(ptx_dtype dt)
{
    static const char *n[] = {"uint8", "uint16", "float16", "float32"};
    return (unsigned)dt < 4 ? n[dt] : "unknown";
}

const char *ptx_border_name(ptx_border b)
{
    static const char *n[] = {"clamp", "black", "periodic"};
    return (unsigned)b < 3 ? n[b] : "unknown";
}

const char *ptx_meta_type_name(ptx_metatype t)
{
    static const char *n[] = {"string", "int8", "int16", "int32", "float", "double"};
    return (unsigned)t < 6 ? n[t] : "unknown";
}

static float one_inv(ptx_dtype dt)
{
    return dt == PTX_DT_UINT8 ? 1.0f / 255.0f : dt == PTX_DT_UINT16 ? 1.0f / 65535.0f : 1.0f;
}

/* --- element access ------------------------------------------------------------ */

/* Read element i as float (raw, not normalised) and store a float back in
 * the element type the way the reference's T(float) does. */
static inline float get_u8(const void *p, size_t i) { return (float)((const uint8_t *)p)[i]; }
static inline float get_u16(const void *p, size_t i) { return (float)((const uint16_t *)p)[i]; }
static inline float get_h(const void *p, size_t i) { return ptx_half_to_float(((const uint16_t *)p)[i]); }
static inline float get_f(const void *p, size_t i) { return ((const float *)p)[i]; }
static inline void put_u8(void *p, size_t i, float v) { ((uint8_t *)p)[i] = (uint8_t)(int)v; }
static inline void put_u16(void *p, size_t i, float v) { ((uint16_t *)p)[i] = (uint16_t)(int)v; }
static inline void put_h(void *p, size_t i, float v) { ((uint16_t *)p)[i] = ptx_float_to_half(v); }
static inline void put_f(void *p, size_t i, float v) { ((float *)p)[i] = v; }

void ptxi_to_float(float *out, const void *src, ptx_dtype dt, int n)
{
    switch (dt) {
    case PTX_DT_UINT8:
        for (int i = 0; i < n; i++)
            out[i] = (float)((const uint8_t *)src)[i] * (1.0f / 255.0f);
        break;
    case PTX_DT_UINT16:
        for (int i = 0; i < n; i++)
            out[i] = (float)((const uint16_t *)src)[i] * (1.0f / 65535.0f);
        break;
    case PTX_DT_HALF:
        for (int i = 0; i < n; i++)
            out[i] = ptx_half_to_float(((const uint16_t *)src)[i]);
        break;
    default:
        memcpy(out, src, (size_t)n * sizeof(float));
        break;
    }
}

void ptx_to_float(float *out, const void *src, ptx_dtype dt, int n) { ptxi_to_float(out, src, dt, n); }

/* --- difference coding and interleaving ------------------------------------------- */

void ptxi_decode_diff(void *data, size_t nbytes, ptx_dtype dt)
{
    if (dt == PTX_DT_UINT8) {
        uint8_t *p = data, prev = 0;
        for (size_t i = 0; i < nbytes; i++)
            p[i] = prev = (uint8_t)(prev + p[i]);
    } else if (dt == PTX_DT_UINT16) {
        uint16_t *p = data, prev = 0;
        for (size_t i = 0; i < nbytes / 2; i++)
            p[i] = prev = (uint16_t)(prev + p[i]);
    }
}

void ptxi_encode_diff(void *data, size_t nbytes, ptx_dtype dt)
{
    if (dt == PTX_DT_UINT8) {
        uint8_t *p = data, prev = 0;
        for (size_t i = 0; i < nbytes; i++) {
            uint8_t v = p[i];
            p[i] = (uint8_t)(v - prev);
            prev = v;
        }
    } else if (dt == PTX_DT_UINT16) {
        uint16_t *p = data, prev = 0;
        for (size_t i = 0; i < nbytes / 2; i++) {
            uint16_t v = p[i];
            p[i] = (uint16_t)(v - prev);
            prev = v;
        }
    }
}

/* Typed loops: a byte copy per element made reading large faces
 * memcpy-bound. */
#define INTERLEAVE(T)                                                                      \
    do {                                                                                   \
        const T *sp = planar;                                                              \
        T *dp = out;                                                                       \
        for (int c = 0; c < nchan; c++, sp += npix)                                        \
            for (int i = 0; i < npix; i++)                                                 \
                dp[(size_t)i * nchan + c] = sp[i];                                         \
    } while (0)

#define DEINTERLEAVE(T)                                                                    \
    do {                                                                                   \
        const T *sp = inter;                                                               \
        T *dp = out;                                                                       \
        for (int c = 0; c < nchan; c++, dp += npix)                                        \
            for (int i = 0; i < npix; i++)                                                 \
                dp[i] = sp[(size_t)i * nchan + c];                                         \
    } while (0)

void ptxi_interleave(const void *planar, void *out, int npix, ptx_dtype dt, int nchan)
{
    switch (ptx_dtype_size(dt)) {
    case 1: INTERLEAVE(uint8_t); break;
    case 2: INTERLEAVE(uint16_t); break;
    default: INTERLEAVE(uint32_t); break;
    }
}

void ptxi_deinterleave(const void *inter, void *out, int npix, ptx_dtype dt, int nchan)
{
    switch (ptx_dtype_size(dt)) {
    case 1: DEINTERLEAVE(uint8_t); break;
    case 2: DEINTERLEAVE(uint16_t); break;
    default: DEINTERLEAVE(uint32_t); break;
    }
}

/* --- alpha (section 16) ------------------------------------------------------------- */

#define ALPHA_LOOP(GET, PUT, BODY)                                                        \
    do {                                                                                  \
        int first = alphachan == 0 ? 1 : 0, n = alphachan == 0 ? nchan - 1 : alphachan;    \
        for (int p = 0; p < npix; p++) {                                                  \
            size_t base = (size_t)p * nchan;                                              \
            float a = GET(data, base + alphachan);                                        \
            BODY                                                                          \
            for (int c = 0; c < n; c++)                                                   \
                PUT(data, base + first + c, GET(data, base + first + c) * k);             \
        }                                                                                 \
    } while (0)

void ptxi_multalpha(void *data, int npix, ptx_dtype dt, int nchan, int alphachan)
{
    if (alphachan < 0 || alphachan >= nchan)
        return;
    float scale = one_inv(dt);
    switch (dt) {
    case PTX_DT_UINT8: ALPHA_LOOP(get_u8, put_u8, float k = scale * a;); break;
    case PTX_DT_UINT16: ALPHA_LOOP(get_u16, put_u16, float k = scale * a;); break;
    case PTX_DT_HALF: ALPHA_LOOP(get_h, put_h, float k = scale * a;); break;
    default: ALPHA_LOOP(get_f, put_f, float k = scale * a;); break;
    }
}

void ptxi_divalpha(void *data, int npix, ptx_dtype dt, int nchan, int alphachan)
{
    if (alphachan < 0 || alphachan >= nchan)
        return;
    float scale = ptxi_one_value(dt);
    /* a zero alpha leaves the texel unchanged */
    switch (dt) {
    case PTX_DT_UINT8: ALPHA_LOOP(get_u8, put_u8, if (a == 0) continue; float k = scale / a;); break;
    case PTX_DT_UINT16: ALPHA_LOOP(get_u16, put_u16, if (a == 0) continue; float k = scale / a;); break;
    case PTX_DT_HALF: ALPHA_LOOP(get_h, put_h, if (a == 0) continue; float k = scale / a;); break;
    default: ALPHA_LOOP(get_f, put_f, if (a == 0) continue; float k = scale / a;); break;
    }
}

/* --- reductions (sections 11.2, 11.3, 17) ------------------------------------------------- */

/* Integers: sum in int, shift.  Floats: left-to-right float sum times
 * 0.25 or 0.5.  Half: the float path, converted back. */
#define RED4_INT(T)                                                                       \
    do {                                                                                  \
        for (int y = 0; y < vw / 2; y++) {                                                \
            const T *r0 = (const T *)((const uint8_t *)src + (size_t)(2 * y) * sstride);  \
            const T *r1 = (const T *)((const uint8_t *)src + (size_t)(2 * y + 1) * sstride); \
            T *d = (T *)((uint8_t *)dst + (size_t)y * dstride);                           \
            for (int x = 0; x < uw / 2; x++)                                              \
                for (int c = 0; c < nchan; c++) {                                         \
                    int i0 = (2 * x) * nchan + c, i1 = i0 + nchan;                        \
                    *d++ = (T)((r0[i0] + r0[i1] + r1[i0] + r1[i1]) >> 2);                 \
                }                                                                         \
        }                                                                                 \
    } while (0)

#define RED4_FLT(GET, PUT, ES)                                                            \
    do {                                                                                  \
        for (int y = 0; y < vw / 2; y++) {                                                \
            const uint8_t *r0 = (const uint8_t *)src + (size_t)(2 * y) * sstride;         \
            const uint8_t *r1 = r0 + sstride;                                             \
            uint8_t *d = (uint8_t *)dst + (size_t)y * dstride;                            \
            size_t o = 0;                                                                 \
            for (int x = 0; x < uw / 2; x++)                                              \
                for (int c = 0; c < nchan; c++) {                                         \
                    size_t i0 = (size_t)(2 * x) * nchan + c, i1 = i0 + nchan;             \
                    float v = ((GET(r0, i0) + GET(r0, i1)) + GET(r1, i0)) + GET(r1, i1);   \
                    PUT(d, o++, 0.25f * v);                                               \
                }                                                                         \
        }                                                                                 \
    } while (0)

void ptxi_reduce(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                 ptx_dtype dt, int nchan)
{
    switch (dt) {
    case PTX_DT_UINT8: RED4_INT(uint8_t); break;
    case PTX_DT_UINT16: RED4_INT(uint16_t); break;
    case PTX_DT_HALF: RED4_FLT(get_h, put_h, 2); break;
    default: RED4_FLT(get_f, put_f, 4); break;
    }
}

/* Pairs along u (du = 1, dv = 0) or along v (du = 0, dv = 1). */
#define RED2_INT(T)                                                                       \
    do {                                                                                  \
        for (int y = 0; y < ov; y++) {                                                    \
            const T *r0 = (const T *)((const uint8_t *)src + (size_t)(y * (1 + dv)) * sstride); \
            const T *r1 = (const T *)((const uint8_t *)r0 + (size_t)dv * sstride);       \
            T *d = (T *)((uint8_t *)dst + (size_t)y * dstride);                           \
            for (int x = 0; x < ou; x++)                                                  \
                for (int c = 0; c < nchan; c++) {                                         \
                    int i0 = (x * (1 + du)) * nchan + c, i1 = i0 + du * nchan;            \
                    *d++ = (T)((r0[i0] + r1[i1]) >> 1);                                   \
                }                                                                         \
        }                                                                                 \
    } while (0)

#define RED2_FLT(GET, PUT)                                                                \
    do {                                                                                  \
        for (int y = 0; y < ov; y++) {                                                    \
            const uint8_t *r0 = (const uint8_t *)src + (size_t)(y * (1 + dv)) * sstride;  \
            const uint8_t *r1 = r0 + (size_t)dv * sstride;                                \
            uint8_t *d = (uint8_t *)dst + (size_t)y * dstride;                            \
            size_t o = 0;                                                                 \
            for (int x = 0; x < ou; x++)                                                  \
                for (int c = 0; c < nchan; c++) {                                         \
                    size_t i0 = (size_t)(x * (1 + du)) * nchan + c, i1 = i0 + (size_t)du * nchan; \
                    PUT(d, o++, 0.5f * (GET(r0, i0) + GET(r1, i1)));                      \
                }                                                                         \
        }                                                                                 \
    } while (0)

static void reduce_pairs(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                         ptx_dtype dt, int nchan, int du, int dv)
{
    int ou = du ? uw / 2 : uw, ov = dv ? vw / 2 : vw;
    switch (dt) {
    case PTX_DT_UINT8: RED2_INT(uint8_t); break;
    case PTX_DT_UINT16: RED2_INT(uint16_t); break;
    case PTX_DT_HALF: RED2_FLT(get_h, put_h); break;
    default: RED2_FLT(get_f, put_f); break;
    }
}

void ptxi_reduce_u(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                   ptx_dtype dt, int nchan)
{
    reduce_pairs(src, sstride, uw, vw, dst, dstride, dt, nchan, 1, 0);
}

void ptxi_reduce_v(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                   ptx_dtype dt, int nchan)
{
    reduce_pairs(src, sstride, uw, vw, dst, dstride, dt, nchan, 0, 1);
}

/* Three upright children and the inverted one between them (11.3):
 * a = s(2x,2y), b = s(2x+1,2y), c = s(2x,2y+1), d = s(W-1-2y, W-1-2x). */
#define REDTRI(GETV, PUTV)                                                                \
    do {                                                                                  \
        for (int y = 0; y < w / 2; y++)                                                   \
            for (int x = 0; x < w / 2; x++)                                               \
                for (int c = 0; c < nchan; c++) {                                         \
                    float a = GETV(2 * x, 2 * y), b = GETV(2 * x + 1, 2 * y);              \
                    float cc = GETV(2 * x, 2 * y + 1), d = GETV(w - 1 - 2 * y, w - 1 - 2 * x); \
                    PUTV(x, y, a, b, cc, d);                                              \
                }                                                                         \
    } while (0)

void ptxi_reduce_tri(const void *src, int sstride, int w, int vw, void *dst, int dstride,
                     ptx_dtype dt, int nchan)
{
    (void)vw;
    const uint8_t *s = src;
    uint8_t *o = dst;
    switch (dt) {
    case PTX_DT_UINT8:
#define G8(X, Y) (int)s[(size_t)(Y) * sstride + (size_t)(X) * nchan + c]
#define P8(X, Y, A, B, C, D) o[(size_t)(Y) * dstride + (size_t)(X) * nchan + c] = (uint8_t)(((int)(A) + (int)(B) + (int)(C) + (int)(D)) >> 2)
        REDTRI(G8, P8);
        break;
    case PTX_DT_UINT16:
#define G16(X, Y) (int)((const uint16_t *)(s + (size_t)(Y) * sstride))[(size_t)(X) * nchan + c]
#define P16(X, Y, A, B, C, D) ((uint16_t *)(o + (size_t)(Y) * dstride))[(size_t)(X) * nchan + c] = (uint16_t)(((int)(A) + (int)(B) + (int)(C) + (int)(D)) >> 2)
        REDTRI(G16, P16);
        break;
    case PTX_DT_HALF:
#define GH(X, Y) ptx_half_to_float(((const uint16_t *)(s + (size_t)(Y) * sstride))[(size_t)(X) * nchan + c])
#define PH(X, Y, A, B, C, D) ((uint16_t *)(o + (size_t)(Y) * dstride))[(size_t)(X) * nchan + c] = ptx_float_to_half(0.25f * (((A) + (B)) + (C) + (D)))
        REDTRI(GH, PH);
        break;
    default:
#define GF(X, Y) ((const float *)(s + (size_t)(Y) * sstride))[(size_t)(X) * nchan + c]
#define PF(X, Y, A, B, C, D) ((float *)(o + (size_t)(Y) * dstride))[(size_t)(X) * nchan + c] = 0.25f * (((A) + (B)) + (C) + (D))
        REDTRI(GF, PF);
        break;
    }
}

/* --- averages (11.4) --------------------------------------------------------------------- */

void ptxi_average(const void *src, int sstride, int uw, int vw, void *dst, ptx_dtype dt,
                  int nchan)
{
    float acc[PTXI_MAX_CHANNELS];
    for (int c = 0; c < nchan; c++)
        acc[c] = 0;
    for (int y = 0; y < vw; y++) {
        const uint8_t *row = (const uint8_t *)src + (size_t)y * sstride;
        for (int x = 0; x < uw; x++)
            for (int c = 0; c < nchan; c++) {
                size_t i = (size_t)x * nchan + c;
                switch (dt) {
                case PTX_DT_UINT8: acc[c] += get_u8(row, i); break;
                case PTX_DT_UINT16: acc[c] += get_u16(row, i); break;
                case PTX_DT_HALF: acc[c] += get_h(row, i); break;
                default: acc[c] += get_f(row, i); break;
                }
            }
    }
    float scale = 1.0f / (float)(uw * vw);
    for (int c = 0; c < nchan; c++) {
        float v = acc[c] * scale;
        switch (dt) {
        case PTX_DT_UINT8: put_u8(dst, (size_t)c, v); break;
        case PTX_DT_UINT16: put_u16(dst, (size_t)c, v); break;
        case PTX_DT_HALF: put_h(dst, (size_t)c, v); break;
        default: put_f(dst, (size_t)c, v); break;
        }
    }
}

/* --- reduction order (11.1) ----------------------------------------------------------------- */

static int short_side(const ptx_faceinfo *f)
{
    if (f->flags & PTX_FACE_CONSTANT)
        return 1;
    return f->ulog2 < f->vlog2 ? f->ulog2 : f->vlog2;
}

void ptxi_rfaceids(const ptx_faceinfo *faces, int nfaces, uint32_t *rfaceid, uint32_t *order)
{
    /* A stable counting sort by decreasing short side (values 0..20). */
    int count[PTXI_MAX_LOG2 + 2] = {0};
    for (int i = 0; i < nfaces; i++) {
        int m = short_side(&faces[i]);
        count[m < 0 ? 0 : m > PTXI_MAX_LOG2 ? PTXI_MAX_LOG2 : m]++;
    }
    int start[PTXI_MAX_LOG2 + 2];
    int pos = 0;
    for (int m = PTXI_MAX_LOG2; m >= 0; m--) {
        start[m] = pos;
        pos += count[m];
    }
    for (int i = 0; i < nfaces; i++) {
        int m = short_side(&faces[i]);
        m = m < 0 ? 0 : m > PTXI_MAX_LOG2 ? PTXI_MAX_LOG2 : m;
        int slot = start[m]++;
        rfaceid[i] = (uint32_t)slot;
        if (order)
            order[slot] = (uint32_t)i;
    }
}
