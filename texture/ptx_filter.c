/* ptx_filter.c: the filter front end: creation, dispatch by mesh type,
 * filter type and implementation, and the point filters (19.1, 19.9).
 *
 * Every lookup starts with a quiescent point of the filter's cache reader
 * (see ptx_int.h): data pointers from earlier lookups are no longer held,
 * so memory the cache evicted meanwhile can be freed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ptx_filter_int.h"
#include "ptx_fast.h"

static const char *const names[] = {"point", "bilinear", "box", "gaussian", "bicubic",
                                    "bspline", "catmullrom", "mitchell"};

int ptx_filter_type_parse(const char *name)
{
    for (int k = 0; k < 8; k++)
        if (!strcmp(names[k], name))
            return k;
    if (!strcmp(name, "catmull-rom"))
        return PTX_F_CATMULLROM;
    return -1;
}

const char *ptx_filter_type_name(ptx_filter_type t)
{
    return (unsigned)t < 8 ? names[t] : "unknown";
}

typedef struct filter_box {
    ptx_filter f;
    ptxk_filter k;
    ptxf_state fast;
} filter_box;

int ptx_filter_new(ptx_texture *t, const ptx_filter_opts *opts, ptx_filter_impl impl,
                   ptx_filter **out, ptx_err *err)
{
    *out = NULL;
    if (!t || !opts)
        return ptxi_err(err, PTX_EINVAL, "a filter needs a texture and options");
    if ((unsigned)opts->type > PTX_F_MITCHELL)
        return ptxi_err(err, PTX_EINVAL, "unknown filter type %d", (int)opts->type);
    filter_box *b = calloc(1, sizeof *b);
    if (!b)
        return ptxi_err(err, PTX_ENOMEM, "out of memory for a filter");
    b->f.tex = t;
    size_t n = opts->size && opts->size < sizeof b->f.opts ? opts->size : sizeof b->f.opts;
    memcpy(&b->f.opts, opts, n);
    b->f.impl = impl;
    b->f.reader = ptxi_reader_join(t->cache);
    if (!b->f.reader) {
        free(b);
        return ptxi_err(err, PTX_ENOMEM, "out of memory for a filter");
    }
    ptxk_filter_init(&b->k, &b->f.opts);
    b->f.scratch = &b->k;
    ptxf_init(&b->fast, &b->k, t);
    if (impl == PTX_IMPL_FAST)
        ptxf_set_isa(&b->f, ptxf_isa_best());
    *out = &b->f;
    return 0;
}

void ptx_filter_free(ptx_filter *f)
{
    if (!f)
        return;
    filter_box *b = (filter_box *)f;
    ptxf_release(&b->fast);
    ptxi_reader_leave(f->tex->cache, f->reader);
    free(b);
}

ptxf_state *ptxi_fast_state(ptx_filter *f) { return &((filter_box *)f)->fast; }

/* int(x) clamped to [0, n-1], without undefined behaviour for huge x. */
static inline __attribute__((always_inline)) int texel_index(float x, int n)
{
    if (!(x > -1.0f))
        return 0;
    if (!(x < (float)n))
        return n - 1;
    int i = (int)x;
    return i < 0 ? 0 : i > n - 1 ? n - 1 : i;
}

#if defined(__SSE2__)
/* The first n (1 to 4) lanes of v to out, and nothing past them. */
static inline __attribute__((always_inline)) void store_lanes(float *out, __m128 v, int n)
{
    switch (n) {
    case 4: _mm_storeu_ps(out, v); break;
    case 3:
        _mm_storel_pi((__m64 *)(void *)out, v);
        _mm_store_ss(out + 2, _mm_movehl_ps(v, v));
        break;
    case 2: _mm_storel_pi((__m64 *)(void *)out, v); break;
    default: _mm_store_ss(out, v); break;
    }
}
#endif

/* A texel's channels as floats, in the reference's normalisation; f16c:
 * the CPU has F16C (ptx_filter.f16c). */
static inline __attribute__((always_inline)) void texel_to_float(float *out, const uint8_t *p,
                                                                ptx_dtype dt, int n, int f16c)
{
    switch (dt) {
    case PTX_DT_HALF:
#if defined(__SSE2__)
        if (n <= 4) {
            /* four at once, stored as far as n (texels are padded) */
            const uint16_t *h = (const uint16_t *)(const void *)p;
            store_lanes(out, f16c ? ptxi_h2f4_f16c(h) : ptxi_h2f4(h), n);
            break;
        }
#endif
        for (int i = 0; i < n; i++)
            out[i] = ptxi_h2f(((const uint16_t *)(const void *)p)[i]);
        break;
    case PTX_DT_UINT8:
        for (int i = 0; i < n; i++)
            out[i] = (float)p[i] * (1.0f / 255.0f);
        break;
    case PTX_DT_UINT16:
        for (int i = 0; i < n; i++)
            out[i] = (float)((const uint16_t *)(const void *)p)[i] * (1.0f / 65535.0f);
        break;
    default:
        memcpy(out, p, (size_t)n * sizeof(float));
        break;
    }
}

/* The reference's getPixel: zeros for every requested channel past the
 * texture's, the texel's channels that exist.  The point filter is a
 * handful of loads, so everything here is inline: the fewer instructions
 * a lookup takes, the more of the next lookups' cache misses the CPU
 * overlaps with this one's. */
static inline __attribute__((always_inline)) void get_pixel(ptx_filter *f, int faceid, int ui,
                                                           int vi, float *result, int firstchan,
                                                           int nchan)
{
    ptx_texture *t = f->tex;
    int have = t->info.nchannels - firstchan;
    if (have < nchan) {
        memset(result + (have > 0 ? have : 0), 0,
               (size_t)(nchan - (have > 0 ? have : 0)) * sizeof(float));
        nchan = have;
    }
    if (nchan <= 0)
        return;
    const ptx_faceinfo *fi = &t->faces[faceid];
    const ptxi_fdata *fd = ptxi_get(t, f->reader, faceid, fi->ulog2, fi->vlog2);
    int ps = t->pixelsize, es = ptxi_esize(t->info.datatype);
    const uint8_t *p;
    if (fd->kind == PTXI_FD_PACKED) {
        /* addressed from the entry and the face, not from the entry's
         * fields: the texel's cache miss need not wait for the header's */
        p = ptxi_fd_texels(fd) + ((size_t)vi * ((size_t)1 << fi->ulog2) + (size_t)ui) * ps;
    } else if (fd->kind == PTXI_FD_CONST) {
        p = fd->data;
    } else {
        int tw = 1 << fd->tulog2, th = 1 << fd->tvlog2, ti = (vi / th) * fd->ntu + ui / tw;
        p = fd->tile_const[ti] ? fd->tile[ti]
                               : fd->tile[ti] + ((size_t)(vi % th) * tw + (size_t)(ui % tw)) * ps;
    }
    texel_to_float(result, p + (size_t)firstchan * es, t->info.datatype, nchan, f->f16c);
}

/* quad_point's common case, where it returns 1: half texels, at most four
 * channels, all of them in the texture, the face's full resolution
 * resident and not constant.  No calls and few registers, so the lookup
 * saves none (a point lookup is so short that the next lookups' cache
 * misses overlap with it only if it is); anything else returns 0 having
 * done nothing. */
static inline __attribute__((always_inline)) int quad_point_half(ptx_filter *f, float *result,
                                                                int firstchan, int nchan,
                                                                int faceid, float u, float v)
{
#if defined(__SSE2__)
    ptx_texture *t = f->tex;
    if (t->info.datatype != PTX_DT_HALF || nchan > 4 || nchan > t->info.nchannels - firstchan)
        return 0;
    const ptx_faceinfo *fi = &t->faces[faceid];
    if ((fi->flags & PTX_FACE_CONSTANT) || (fi->ulog2 == 0 && fi->vlog2 == 0))
        return 0;
    ptxi_fdata *fd = atomic_load_explicit(&t->native[faceid], memory_order_acquire);
    if (!fd || fd->kind != PTXI_FD_PACKED)
        return 0;
    /* what ptxi_get does for a resident entry */
    if (!atomic_load_explicit(&fd->referenced, memory_order_relaxed))
        atomic_store_explicit(&fd->referenced, 1, memory_order_relaxed);
    if (f->reader)
        ptxi_count(&f->reader->hits);
    int ru = 1 << fi->ulog2, rv = 1 << fi->vlog2;
    int ui = texel_index(u * (float)ru, ru), vi = texel_index(v * (float)rv, rv);
    const uint16_t *h = (const uint16_t *)(const void *)ptxi_fd_texels(fd) +
                        ((size_t)vi * (size_t)ru + (size_t)ui) * (size_t)t->info.nchannels +
                        firstchan;
    store_lanes(result, f->f16c ? ptxi_h2f4_f16c(h) : ptxi_h2f4(h), nchan);
    return 1;
#else
    (void)f, (void)result, (void)firstchan, (void)nchan, (void)faceid, (void)u, (void)v;
    return 0;
#endif
}

static inline __attribute__((always_inline)) void quad_point(ptx_filter *f, float *result,
                                                            int firstchan, int nchan, int faceid,
                                                            float u, float v)
{
    const ptx_faceinfo *fi = &f->tex->faces[faceid];
    int ru = 1 << fi->ulog2, rv = 1 << fi->vlog2;
    get_pixel(f, faceid, texel_index(u * (float)ru, ru), texel_index(v * (float)rv, rv), result,
              firstchan, nchan);
}

/* Every other quad point lookup, out of line so the common one saves no
 * registers for it. */
static __attribute__((noinline)) void quad_point_any(ptx_filter *f, float *result, int firstchan,
                                                     int nchan, int faceid, float u, float v)
{
    quad_point(f, result, firstchan, nchan, faceid, u, v);
}

/* 19.9: the micro-triangle under (u, v) */
static __attribute__((noinline)) void tri_point(ptx_filter *f, float *result, int firstchan,
                                                int nchan, int faceid, float u, float v)
{
    const ptx_faceinfo *fi = &f->tex->faces[faceid];
    int res = 1 << fi->ulog2, m1 = res - 1;
    float ut = u * (float)res, vt = v * (float)res;
    int ui = texel_index(ut, res), vi = texel_index(vt, res);
    float uf = ut - (float)ui, vf = vt - (float)vi;
    if (uf + vf <= 1.0f)
        get_pixel(f, faceid, ui, vi, result, firstchan, nchan);
    else
        get_pixel(f, faceid, m1 - vi, m1 - ui, result, firstchan, nchan);
}

/* A point lookup, its own function: ptx_filter_eval then only tests and
 * jumps, and the common case here saves no registers. */
static __attribute__((noinline)) void point_lookup(ptx_filter *f, float *result, int firstchan,
                                                   int nchan, int faceid, float u, float v)
{
    if (f->tex->info.meshtype != PTX_MESH_QUAD)
        tri_point(f, result, firstchan, nchan, faceid, u, v);
    else if (!quad_point_half(f, result, firstchan, nchan, faceid, u, v))
        quad_point_any(f, result, firstchan, nchan, faceid, u, v);
}

void ptx_filter_eval(ptx_filter *f, float *result, int firstchan, int nchan, int faceid, float u,
                     float v, float uw1, float vw1, float uw2, float vw2, float width, float blur)
{
    ptx_texture *t = f->tex;
    if (nchan <= 0 || faceid < 0 || faceid >= t->info.nfaces || firstchan < 0)
        return;
    ptxi_reader_quiesce(t->cache, f->reader);
    if (f->opts.type == PTX_F_POINT) {
        point_lookup(f, result, firstchan, nchan, faceid, u, v);
    } else if (t->info.meshtype == PTX_MESH_TRIANGLE) {
        ptxi_tri_eval(f, result, firstchan, nchan, faceid, u, v, uw1, vw1, uw2, vw2, width, blur);
    } else if (f->impl == PTX_IMPL_FAST) {
        ptxi_fast_eval(f, result, firstchan, nchan, faceid, u, v, uw1, vw1, uw2, vw2, width, blur);
    } else {
        ptxi_ref_eval(f, result, firstchan, nchan, faceid, u, v, uw1, vw1, uw2, vw2, width, blur);
    }
}

int ptx_filter_grid(ptx_filter *f, const ptx_grid_query *q, float *out)
{
    ptx_texture *t = f->tex;
    if (!q || q->nchan <= 0 || q->faceid < 0 || q->faceid >= t->info.nfaces || q->firstchan < 0 ||
        q->firstchan >= t->info.nchannels || q->nu < 0 || q->nv < 0)
        return 0;
    int nch = q->nchan < t->info.nchannels - q->firstchan ? q->nchan
                                                          : t->info.nchannels - q->firstchan;
    ptxi_reader_quiesce(t->cache, f->reader);
    if (f->impl == PTX_IMPL_FAST && t->info.meshtype == PTX_MESH_QUAD &&
        f->opts.type != PTX_F_POINT)
        return ptxi_fast_grid(f, q, nch, out);
    /* everything else: one lookup per point, with the grid's footprint */
    int w = q->nu + 1;
    for (int j = 0; j <= q->nv; j++)
        for (int i = 0; i < w; i++) {
            float u = q->u0 + (float)i * q->du, v = q->v0 + (float)j * q->dv;
            float *o = out + ((size_t)j * w + i) * (size_t)nch;
            ptx_filter_eval(f, o, q->firstchan, nch, q->faceid, u, v, q->du, 0, 0, q->dv,
                            q->width, q->blur);
        }
    return nch;
}

int ptx_filter_level(ptx_filter *f, int faceid, float uw, float vw, float width, float blur,
                     int *ulog2, int *vlog2)
{
    ptx_texture *t = f->tex;
    if (faceid < 0 || faceid >= t->info.nfaces)
        return PTX_ERANGE;
    if (t->info.meshtype != PTX_MESH_QUAD)
        return PTX_EINVAL;
    const ptx_faceinfo *fi = &t->faces[faceid];
    if (f->opts.type == PTX_F_POINT) {
        *ulog2 = fi->ulog2;
        *vlog2 = fi->vlog2;
        return 0;
    }
    if (fi->flags & PTX_FACE_NBCONSTANT) {
        *ulog2 = *vlog2 = 0;
        return 1;
    }
    /* The kernel both filters would build; its position does not change
     * its level, so any centre serves. */
    ptxk_kernel k;
    ptxk_lookup_kernel(f->scratch, fi, &k, 0.5f, 0.5f, fabsf(uw), fabsf(vw), width, blur);
    *ulog2 = k.ulog2;
    *vlog2 = k.vlog2;
    return 0;
}
