/* ptx_filter_ref.c: the reference separable filter for quad meshes.
 *
 * Written to be read beside ../shared/docs/ptex-format.md section 19, one
 * function per rule there: kernel construction (19.3), splitting at face
 * edges (19.4), crossing edges and corners with rotation and subface
 * adjustments (19.5, 19.6), and applying a kernel to one face (19.7).  It
 * favours plainness over speed: every texel is converted and weighted one
 * at a time, in the order the public library sums them, so its results
 * are that library's to the last bit.  The fast filter (ptx_filter_fast.c)
 * must agree with this one.  The box and bilinear kernels, the kernel of
 * one lookup and the small helpers of 19.3 are inline in
 * ptx_filter_int.h, being a large part of every lookup; the cubic and
 * gaussian kernels (ptxk_width4_axis) are here.
 *
 * A kernel is a resolution (ulog2, vlog2), a first texel (u, v) that may
 * lie outside the face, weights ku[0..uw) and kv[0..vw), and a rotation
 * count for tanvec data.  Weights always start at index 0 of the arrays,
 * so a kernel is copied by assignment. */
#include <math.h>
#include <string.h>

#include "ptx_filter_int.h"

/* --- kernel operations (19.4, 19.6) -------------------------------------------- */

/* Merging folds the weights beyond an edge without a neighbour onto the
 * last texel inside (clamp, periodic) or drops them (black). */
/* A kernel wholly beyond the edge (possible only with black borders, whose
 * lookup centre may lie outside the face) merges to nothing; with the other
 * modes all of it would land on the edge texel. */
static int merge_all(float *kw, int *n, int *start, int edge, ptx_border mode)
{
    if (mode == PTX_BORDER_BLACK) {
        *n = 0;
        return 1;
    }
    kw[0] = ptxk_sum(kw, *n);
    *n = 1;
    *start = edge;
    return 1;
}

static void merge_l(ptxk_kernel *k, ptx_border mode)
{
    int w = -k->u;
    if (w >= k->uw && merge_all(k->ku, &k->uw, &k->u, 0, mode))
        return;
    if (mode != PTX_BORDER_BLACK)
        k->ku[w] += ptxk_sum(k->ku, w);
    memmove(k->ku, k->ku + w, (size_t)(k->uw - w) * sizeof(float));
    k->uw -= w;
    k->u = 0;
}

static void merge_r(ptxk_kernel *k, ptx_border mode)
{
    int w = k->uw + k->u - (1 << k->ulog2);
    if (w >= k->uw && merge_all(k->ku, &k->uw, &k->u, (1 << k->ulog2) - 1, mode))
        return;
    float *kp = k->ku + k->uw - w;
    if (mode != PTX_BORDER_BLACK)
        kp[-1] += ptxk_sum(kp, w);
    k->uw -= w;
}

static void merge_b(ptxk_kernel *k, ptx_border mode)
{
    int w = -k->v;
    if (w >= k->vw && merge_all(k->kv, &k->vw, &k->v, 0, mode))
        return;
    if (mode != PTX_BORDER_BLACK)
        k->kv[w] += ptxk_sum(k->kv, w);
    memmove(k->kv, k->kv + w, (size_t)(k->vw - w) * sizeof(float));
    k->vw -= w;
    k->v = 0;
}

static void merge_t(ptxk_kernel *k, ptx_border mode)
{
    int w = k->vw + k->v - (1 << k->vlog2);
    if (w >= k->vw && merge_all(k->kv, &k->vw, &k->v, (1 << k->vlog2) - 1, mode))
        return;
    float *kp = k->kv + k->vw - w;
    if (mode != PTX_BORDER_BLACK)
        kp[-1] += ptxk_sum(kp, w);
    k->vw -= w;
}

/* Splitting moves the part beyond an edge into `piece`, expressed in the
 * frame of a virtual face of the same resolution across that edge.  A
 * split that would take everything moves the whole kernel and leaves this
 * one empty. */
static void split_l(ptxk_kernel *k, ptxk_kernel *piece)
{
    int w = -k->u, U = 1 << k->ulog2;
    if (w < k->uw) {
        *piece = *k;
        piece->u = U - w;
        piece->uw = w;
        memmove(k->ku, k->ku + w, (size_t)(k->uw - w) * sizeof(float));
        k->u = 0;
        k->uw -= w;
    } else {
        *piece = *k;
        piece->u += U;
        k->u = 0;
        k->uw = 0;
    }
}

static void split_r(ptxk_kernel *k, ptxk_kernel *piece)
{
    int U = 1 << k->ulog2, w = k->u + k->uw - U;
    if (w < k->uw) {
        *piece = *k;
        piece->u = 0;
        piece->uw = w;
        memmove(piece->ku, k->ku + k->uw - w, (size_t)w * sizeof(float));
        k->uw -= w;
    } else {
        *piece = *k;
        piece->u -= U;
        k->u = 0;
        k->uw = 0;
    }
}

static void split_b(ptxk_kernel *k, ptxk_kernel *piece)
{
    int w = -k->v, V = 1 << k->vlog2;
    if (w < k->vw) {
        *piece = *k;
        piece->v = V - w;
        piece->vw = w;
        memmove(k->kv, k->kv + w, (size_t)(k->vw - w) * sizeof(float));
        k->v = 0;
        k->vw -= w;
    } else {
        *piece = *k;
        piece->v += V;
        k->v = 0;
        k->vw = 0;
    }
}

static void split_t(ptxk_kernel *k, ptxk_kernel *piece)
{
    int V = 1 << k->vlog2, w = k->v + k->vw - V;
    if (w < k->vw) {
        *piece = *k;
        piece->v = 0;
        piece->vw = w;
        memmove(piece->kv, k->kv + k->vw - w, (size_t)w * sizeof(float));
        k->vw -= w;
    } else {
        *piece = *k;
        piece->v -= V;
        k->v = 0;
        k->vw = 0;
    }
}

static void reverse(float *p, int n)
{
    for (int i = 0, j = n - 1; i < j; i++, j--) {
        float t = p[i];
        p[i] = p[j];
        p[j] = t;
    }
}

static void flip_u(ptxk_kernel *k)
{
    k->u = (1 << k->ulog2) - k->u - k->uw;
    reverse(k->ku, k->uw);
}

static void flip_v(ptxk_kernel *k)
{
    k->v = (1 << k->vlog2) - k->v - k->vw;
    reverse(k->kv, k->vw);
}

static void swap_uv(ptxk_kernel *k)
{
    int t = k->ulog2; k->ulog2 = k->vlog2; k->vlog2 = t;
    t = k->u; k->u = k->v; k->v = t;
    t = k->uw; k->uw = k->vw; k->vw = t;
    float tmp[PTXK_MAX];
    memcpy(tmp, k->ku, sizeof tmp);
    memcpy(k->ku, k->kv, sizeof tmp);
    memcpy(k->kv, tmp, sizeof tmp);
}

/* Quarter turns counter-clockwise. */
void ptxk_rotate(ptxk_kernel *k, int r)
{
    switch (r & 3) {
    default: return;
    case 1: flip_u(k); swap_uv(k); break;
    case 2: flip_u(k); flip_v(k); break;
    case 3: flip_v(k); swap_uv(k); break;
    }
    k->rot = (k->rot + r) & 3;
}

void ptxk_downres_u(ptxk_kernel *k)
{
    float *src = k->ku, *dst = k->ku;
    int uw = k->uw;
    if (k->u & 1) { /* an odd leading weight stays its own texel */
        dst++;
        src++;
        uw--;
    }
    for (int i = uw / 2; i > 0; i--) {
        *dst++ = src[0] + src[1];
        src += 2;
    }
    if (uw & 1)
        *dst++ = *src++;
    k->u /= 2;
    k->uw = (int)(dst - k->ku);
    k->ulog2--;
}

void ptxk_downres_v(ptxk_kernel *k)
{
    float *src = k->kv, *dst = k->kv;
    int vw = k->vw;
    if (k->v & 1) {
        dst++;
        src++;
        vw--;
    }
    for (int i = vw / 2; i > 0; i--) {
        *dst++ = src[0] + src[1];
        src += 2;
    }
    if (vw & 1)
        *dst++ = *src++;
    k->v /= 2;
    k->vw = (int)(dst - k->kv);
    k->vlog2--;
}

/* 19.6 main -> sub for edge e: returns whether the piece lands on the
 * primary subface. */
static int main_to_sub(ptxk_kernel *k, int e)
{
    if (k->ulog2 == 0)
        ptxk_upres_u(k);
    if (k->vlog2 == 0)
        ptxk_upres_v(k);
    if (k->ulog2 > 0)
        k->ulog2--;
    if (k->vlog2 > 0)
        k->vlog2--;
    int U = 1 << k->ulog2, V = 1 << k->vlog2, primary = 0;
    switch (e & 3) {
    case 0:
        primary = k->u < U;
        k->v -= V;
        if (!primary)
            k->u -= U;
        break;
    case 1:
        primary = k->v < V;
        if (!primary)
            k->v -= V;
        break;
    case 2:
        primary = k->u >= U;
        if (primary)
            k->u -= U;
        break;
    case 3:
        primary = k->v >= V;
        k->u -= U;
        if (primary)
            k->v -= V;
        break;
    }
    return primary;
}

static void sub_to_main(ptxk_kernel *k, int e)
{
    switch (e & 3) {
    case 0: k->v += 1 << k->vlog2; break;
    case 1: break;
    case 2: k->u += 1 << k->ulog2; break;
    case 3: k->u += 1 << k->ulog2; k->v += 1 << k->vlog2; break;
    }
    k->ulog2++;
    k->vlog2++;
}

/* 19.6 make symmetric: for a corner kernel rotated to its origin. */
static float make_symmetric(ptxk_kernel *k, float initial)
{
    while (k->ulog2 > k->vlog2)
        ptxk_downres_u(k);
    while (k->vlog2 > k->ulog2)
        ptxk_downres_v(k);
    int n = k->uw < k->vw ? k->uw : k->vw;
    k->uw = k->vw = n;
    for (int i = 0; i < n; i++) {
        float s = k->ku[i] + k->kv[i];
        k->ku[i] = k->kv[i] = s;
    }
    float nw = ptxk_weight(k);
    float scale = nw == 0 ? 1.0f : initial / nw;
    if (scale < 1) {
        if (scale < -1) {
            for (int i = 0; i < n; i++)
                k->ku[i] = -k->ku[i];
            nw = -nw;
        } else {
            for (int i = 0; i < n; i++)
                k->ku[i] *= scale;
            nw = initial;
        }
    }
    return nw;
}

/* --- kernel construction (19.3; box, bilinear and the lookup's kernel are in
 * ptx_filter_int.h) ------------------------------------------------------------ */

/* The cubic with B = 1 - sharpness, C = sharpness / 2, as coefficients. */
void ptxk_cubic_coeffs(float sharpness, float c[7])
{
    float B = 1.0f - sharpness;
    c[0] = 1.5f - B;
    c[1] = 1.5f * B - 2.5f;
    c[2] = 1.0f - (float)(1.0 / 3.0) * B;
    c[3] = (float)(1.0 / 3.0) * B - 0.5f;
    c[4] = 2.5f - 1.5f * B;
    c[5] = 2.0f * B - 4.0f;
    c[6] = 2.0f - (float)(2.0 / 3.0) * B;
}

void ptxk_width4_axis(const ptxk_filter *f, float u, float w, int facelog2, int *reslog2,
                      int *k0, int *kw, float *ku)
{
    w = ptxk_at_least(w, ptxk_recip_pow2(facelog2));
    int r = ptxk_res_of(w);
    int R = 1 << (r > 0 ? r : 0); /* r < 0 (w >= 2) takes the w >= 1 branch, which needs no R */
    float lo = 1.0f / (float)R;
    float t = f->lerp ? (w - lo) / lo : 0;
    float a = 1.0f - t;
    *reslog2 = r;
    if (w >= 0.25f) {
        if (w < 0.5f) {
            *reslog2 = 2;
            float p = u * 4.0f - 0.5f;
            int i0 = (int)ptxk_ceil(p - 2), i1 = (int)ptxk_ceil(p + 2);
            i0 = i0 & ~1;
            i1 = (i1 + 1) & ~1;
            *k0 = i0;
            *kw = i1 - i0;
            float x1 = (float)i0 - p;
            for (int j = 0; j < *kw; j += 2) {
                float xa = x1 + (float)j, xb = xa + 1.0f, xc = (xa + xb) * 0.25f;
                float s = 1.0f / (w + 0.75f);
                float ka = ptxk_kfn(f, xa), kb = ptxk_kfn(f, xb), kc = ptxk_smooth(xc * s);
                ku[j] = ka * a + kc * t;
                ku[j + 1] = kb * a + kc * t;
            }
            return;
        }
        if (w < 1) {
            *reslog2 = 1;
            float p = u * 2.0f - 0.5f;
            *k0 = (int)ptxk_floor(u - 0.5f) * 2;
            *kw = 4;
            float x1 = (float)*k0 - p;
            for (int j = 0; j < *kw; j += 2) {
                float xa = x1 + (float)j, xb = xa + 1.0f, xc = (xa + xb) * 0.5f;
                float s = 1.0f / (w * 1.5f + 0.5f);
                float ka = ptxk_smooth(xa * s), kb = ptxk_smooth(xb * s), kc = ptxk_smooth(xc * s);
                ku[j] = ka * a + kc * t;
                ku[j + 1] = kb * a + kc * t;
            }
            return;
        }
        *reslog2 = 0;
        float p = u - 0.5f;
        *kw = 2;
        float pi = ptxk_floor(p);
        *k0 = (int)pi;
        ku[0] = ptxk_smooth(p - pi);
        ku[1] = 1 - ku[0];
        return;
    }
    float p = u * (float)R - 0.5f, q = w * (float)R;
    float dp = 2.0f * q;
    int i0 = (int)ptxk_ceil(p - dp), i1 = (int)ptxk_ceil(p + dp);
    if (t != 0) {
        i0 = i0 & ~1;
        i1 = (i1 + 1) & ~1;
        *k0 = i0;
        *kw = i1 - i0;
        float step = 1.0f / q, x1 = ((float)i0 - p) * step;
        for (int j = 0; j < *kw; j += 2) {
            float xa = x1 + (float)j * step, xb = xa + step, xc = (xa + xb) * 0.5f;
            float ka = ptxk_kfn(f, xa), kb = ptxk_kfn(f, xb), kc = ptxk_kfn(f, xc);
            ku[j] = ka * a + kc * t;
            ku[j + 1] = kb * a + kc * t;
        }
    } else {
        *k0 = i0;
        *kw = i1 - i0;
        float x1 = ((float)i0 - p) / q, step = 1.0f / q;
        f->taps(f, x1, step, *kw, ku);
    }
}

void ptxk_taps(const ptxk_filter *f, float x1, float step, int n, float *ku)
{
    for (int j = 0; j < n; j++)
        ku[j] = ptxk_kfn(f, x1 + (float)j * step);
}

void ptxk_filter_init(ptxk_filter *f, const ptx_filter_opts *o)
{
    memset(f, 0, sizeof *f);
    f->taps = ptxk_taps;
    f->type = o->type;
    f->lerp = o->lerp;
    f->noedgeblend = o->noedgeblend;
    float s = o->sharpness;
    switch (o->type) {
    case PTX_F_GAUSSIAN: f->gaussian = 1; break;
    case PTX_F_BSPLINE: s = 0; break;
    case PTX_F_CATMULLROM: s = 1; break;
    case PTX_F_MITCHELL: s = 2.0f / 3.0f; break;
    default: break;
    }
    ptxk_cubic_coeffs(s, f->cubic);
}

/* --- applying to one face (19.7) --------------------------------------------------- */

static float elem(const uint8_t *p, ptx_dtype dt, size_t i)
{
    switch (dt) {
    case PTX_DT_UINT8: return (float)p[i];
    case PTX_DT_UINT16: return (float)((const uint16_t *)(const void *)p)[i];
    case PTX_DT_HALF: return ptx_half_to_float(((const uint16_t *)(const void *)p)[i]);
    default: return ((const float *)(const void *)p)[i];
    }
}

/* Rows of texels (res width W) weighted by the kernel part [u0, u0+uw) x
 * [v0, v0+vw) with weights ku, kv: row sums restart for every call. */
static void apply_texels(ptxk_ctx *c, const uint8_t *data, int W, int u0, int v0, int uw, int vw,
                         const float *ku, const float *kv, float *result)
{
    int nch = c->nchan, ntx = c->ntxchan, es = ptx_dtype_size(c->dt);
    const uint8_t *base = data + (size_t)c->firstchan * es;
    float row[PTXI_MAX_CHANNELS];
    for (int j = 0; j < vw; j++) {
        size_t t0 = ((size_t)(v0 + j) * W + u0) * ntx;
        for (int ch = 0; ch < nch; ch++)
            row[ch] = elem(base, c->dt, t0 + ch) * ku[0];
        for (int i = 1; i < uw; i++)
            for (int ch = 0; ch < nch; ch++)
                row[ch] += elem(base, c->dt, t0 + (size_t)i * ntx + ch) * ku[i];
        for (int ch = 0; ch < nch; ch++)
            result[ch] += row[ch] * kv[j];
    }
}

static void apply_const(ptxk_ctx *c, const uint8_t *pixel, float w, float *result)
{
    int es = ptx_dtype_size(c->dt);
    const uint8_t *base = pixel + (size_t)c->firstchan * es;
    for (int ch = 0; ch < c->nchan; ch++)
        result[ch] += w * elem(base, c->dt, (size_t)ch);
}

void ptxk_apply_ref(ptxk_ctx *c, ptxk_kernel *k, int faceid)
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
        apply_const(c, fd->data, ptxk_weight(k), c->result);
        return;
    }
    int tanvec = c->tanvec && c->nchan >= 2 && k->rot > 0;
    float tmp[PTXI_MAX_CHANNELS];
    float *res = c->result;
    if (tanvec) {
        memset(tmp, 0, (size_t)c->nchan * sizeof(float));
        res = tmp;
    }
    if (fd->kind == PTXI_FD_PACKED) {
        apply_texels(c, fd->data, 1 << k->ulog2, k->u, k->v, k->uw, k->vw, k->ku, k->kv, res);
    } else {
        int TU = 1 << fd->tulog2, TV = 1 << fd->tvlog2;
        for (int v = k->v, vw = k->vw; vw > 0;) {
            int tv = v / TV, kvv = v % TV;
            int kvw = vw < TV - kvv ? vw : TV - kvv;
            const float *kv = k->kv + (v - k->v);
            for (int u = k->u, uw = k->uw; uw > 0;) {
                int tu = u / TU, kuu = u % TU;
                int kuw = uw < TU - kuu ? uw : TU - kuu;
                const float *ku = k->ku + (u - k->u);
                int ti = tv * fd->ntu + tu;
                if (fd->tile_const[ti])
                    apply_const(c, fd->tile[ti], ptxk_sum(ku, kuw) * ptxk_sum(kv, kvw), res);
                else
                    apply_texels(c, fd->tile[ti], TU, kuu, kvv, kuw, kvw, ku, kv, res);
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

/* --- crossing edges and corners (19.4, 19.5) ---------------------------------------- */

static int is_sub(const ptx_faceinfo *f) { return (f->flags & PTX_FACE_SUBFACE) != 0; }

/* A piece carried to a neighbour is applied there as it is (19.5), which
 * assumes it fits.  It does not when a black-border lookup is centred
 * outside the face (19.2 lets u and v reach -1 and 2), so the kernel can
 * reach past the neighbour too; the public library then reads beyond the
 * neighbour's texels.  Such a piece is split again at the neighbour and
 * carried on, which changes nothing for pieces that fit. */
static int inside(const ptxk_kernel *k)
{
    return k->u >= 0 && k->v >= 0 && k->u + k->uw <= (1 << k->ulog2) &&
           k->v + k->vw <= (1 << k->vlog2);
}

static void apply_across_edge(ptxk_ctx *c, ptxk_kernel *k, int faceid, int eid)
{
    const ptx_faceinfo *f = &c->tex->faces[faceid];
    int af = f->adjfaces[eid], ae = ptx_adjedge(f, eid);
    const ptx_faceinfo *a = &c->tex->faces[af];
    int rot = eid - ae + 2;
    if (is_sub(f) != is_sub(a)) {
        if (is_sub(a)) {
            if (!main_to_sub(k, eid)) {
                /* the secondary subface, one step round from the primary */
                int ne = (ae + 3) % 4;
                af = a->adjfaces[ne];
                ae = ptx_adjedge(a, ne);
                if (af < 0)
                    return;
                a = &c->tex->faces[af];
                rot += ne - ae + 2;
            }
        } else {
            int primary = a->adjfaces[ae] == faceid;
            sub_to_main(k, eid - primary);
        }
    }
    ptxk_rotate(k, rot);
    if (is_sub(a) || !inside(k))
        ptxk_split_and_apply(c, k, af);
    else
        c->apply(c, k, af);
}

static void apply_to_corner_face(ptxk_ctx *c, ptxk_kernel *k, const ptx_faceinfo *f, int eid,
                                 int cf, int ce)
{
    const ptx_faceinfo *cfi = &c->tex->faces[cf];
    if (is_sub(f) != is_sub(cfi)) {
        if (is_sub(cfi))
            main_to_sub(k, eid + 3);
        else
            sub_to_main(k, eid + 3);
    }
    ptxk_rotate(k, eid - ce + 2);
    if (is_sub(cfi) || !inside(k))
        ptxk_split_and_apply(c, k, cf);
    else
        c->apply(c, k, cf);
}

#define MAX_VALENCE 10

static void apply_to_corner(ptxk_ctx *c, ptxk_kernel *k, int faceid, int eid)
{
    const ptx_faceinfo *f = &c->tex->faces[faceid];
    int af = faceid, ae = eid;
    const ptx_faceinfo *a = f;
    int prev_sub = is_sub(a);
    int cface[MAX_VALENCE], cedge[MAX_VALENCE];
    int ncorners = 0;
    for (int i = 0; i < MAX_VALENCE; i++) {
        int prev = af;
        int next = a->adjfaces[ae];
        ae = (ptx_adjedge(a, ae) + 1) % 4;
        af = next;
        if (af < 0 || (af == faceid && ae == eid)) {
            ncorners = i - 2;
            break;
        }
        a = &c->tex->faces[af];
        cface[i] = af;
        cedge[i] = ae;
        int sub = is_sub(a);
        if (prev_sub && !sub && a->adjfaces[(ae + 3) % 4] == prev) {
            /* a T where a subface pair meets a whole face */
            int primary = i == 1;
            sub_to_main(k, eid + primary * 2);
            ptxk_rotate(k, eid - ae + 3 - primary);
            ptxk_split_and_apply(c, k, af);
            return;
        }
        prev_sub = sub;
    }
    if (ncorners == 1) {
        apply_to_corner_face(c, k, f, eid, cface[1], cedge[1]);
    } else if (ncorners > 1) {
        ptxk_rotate(k, eid + 2);
        float initial = ptxk_weight(k);
        float nw = make_symmetric(k, initial);
        for (int i = 1; i <= ncorners; i++) {
            ptxk_kernel kc = *k;
            apply_to_corner_face(c, &kc, f, 2, cface[i], cedge[i]);
        }
        c->weight += nw * (float)ncorners - initial;
    } else {
        c->weight -= ptxk_weight(k);
    }
}

void ptxk_split_and_apply(ptxk_ctx *c, ptxk_kernel *k, int faceid)
{
    const ptx_faceinfo *f = &c->tex->faces[faceid];
    if (++c->depth > PTXK_MAX_DEPTH) { /* damaged adjacency can loop: stop */
        c->depth--;
        return;
    }
    int U = 1 << k->ulog2, V = 1 << k->vlog2;
    int sr = k->u + k->uw > U, sl = k->u < 0, st = k->v + k->vw > V, sb = k->v < 0;
    if (c->noedgeblend) {
        if (sr) merge_r(k, c->umode);
        if (sl) merge_l(k, c->umode);
        if (st) merge_t(k, c->vmode);
        if (sb) merge_b(k, c->vmode);
        c->apply(c, k, faceid);
        c->depth--;
        return;
    }
    ptxk_kernel ka, kc;
    if (sr) {
        if (f->adjfaces[1] >= 0) {
            split_r(k, &ka);
            if (st) {
                if (f->adjfaces[2] >= 0) {
                    split_t(&ka, &kc);
                    apply_to_corner(c, &kc, faceid, 2);
                } else {
                    merge_t(&ka, c->vmode);
                }
            }
            if (sb) {
                if (f->adjfaces[0] >= 0) {
                    split_b(&ka, &kc);
                    apply_to_corner(c, &kc, faceid, 1);
                } else {
                    merge_b(&ka, c->vmode);
                }
            }
            apply_across_edge(c, &ka, faceid, 1);
        } else {
            merge_r(k, c->umode);
        }
    }
    if (sl) {
        if (f->adjfaces[3] >= 0) {
            split_l(k, &ka);
            if (st) {
                if (f->adjfaces[2] >= 0) {
                    split_t(&ka, &kc);
                    apply_to_corner(c, &kc, faceid, 3);
                } else {
                    merge_t(&ka, c->vmode);
                }
            }
            if (sb) {
                if (f->adjfaces[0] >= 0) {
                    split_b(&ka, &kc);
                    apply_to_corner(c, &kc, faceid, 0);
                } else {
                    merge_b(&ka, c->vmode);
                }
            }
            apply_across_edge(c, &ka, faceid, 3);
        } else {
            merge_l(k, c->umode);
        }
    }
    if (st) {
        if (f->adjfaces[2] >= 0) {
            split_t(k, &ka);
            apply_across_edge(c, &ka, faceid, 2);
        } else {
            merge_t(k, c->vmode);
        }
    }
    if (sb) {
        if (f->adjfaces[0] >= 0) {
            split_b(k, &ka);
            apply_across_edge(c, &ka, faceid, 0);
        } else {
            merge_b(k, c->vmode);
        }
    }
    c->apply(c, k, faceid);
    c->depth--;
}

/* --- the lookup (19.2) ---------------------------------------------------------------- */

int ptxk_prepare(ptx_filter *flt, const ptxk_filter *kf, ptxk_ctx *c, float *result, int firstchan,
                 int nchan, int faceid)
{
    ptx_texture *t = flt->tex;
    if (nchan <= 0 || faceid < 0 || faceid >= t->info.nfaces)
        return 0;
    memset(c, 0, sizeof *c);
    c->tex = t;
    c->reader = flt->reader;
    c->dt = t->info.datatype;
    c->ntxchan = t->info.nchannels;
    c->firstchan = firstchan;
    c->nchan = nchan < t->info.nchannels - firstchan ? nchan : t->info.nchannels - firstchan;
    if (c->nchan > PTXI_MAX_CHANNELS)
        c->nchan = PTXI_MAX_CHANNELS;
    c->umode = t->info.uborder;
    c->vmode = t->info.vborder;
    c->tanvec = t->info.edgemode == PTX_EDGE_TANVEC;
    c->noedgeblend = kf->noedgeblend;
    c->result = c->acc;
    if (c->nchan <= 0)
        return 0;
    if (t->faces[faceid].flags & PTX_FACE_NBCONSTANT) {
        /* the face and all its neighbours hold one value: any kernel gives it */
        ptx_to_float(result, t->constdata + (size_t)faceid * t->pixelsize +
                                 (size_t)firstchan * ptx_dtype_size(c->dt), c->dt, c->nchan);
        return 0;
    }
    return 1;
}

void ptxi_ref_eval(ptx_filter *flt, float *result, int firstchan, int nchan, int faceid, float u,
                   float v, float uw1, float vw1, float uw2, float vw2, float width, float blur)
{
    const ptxk_filter *kf = flt->scratch;
    ptxk_ctx c;
    if (!ptxk_prepare(flt, kf, &c, result, firstchan, nchan, faceid))
        return;
    const ptx_faceinfo *f = &flt->tex->faces[faceid];
    float uw = fabsf(uw1) + fabsf(uw2), vw = fabsf(vw1) + fabsf(vw2);
    if (ptxk_border_centre(&c, &u, &v)) {
        memset(result, 0, (size_t)c.nchan * sizeof(float));
        return;
    }
    ptxk_kernel k;
    ptxk_lookup_kernel(kf, f, &k, u, v, uw, vw, width, blur);
    if (k.uw <= 0 || k.vw <= 0)
        return;
    c.weight = ptxk_weight(&k);
    c.apply = ptxk_apply_ref;
    ptxk_split_and_apply(&c, &k, faceid);
    float scale = 1.0f / (c.weight * ptxi_one_value(c.dt));
    for (int ch = 0; ch < c.nchan; ch++)
        result[ch] = c.result[ch] * scale;
}

int ptxk_border_centre(const ptxk_ctx *c, float *u, float *v)
{
    switch (c->umode) {
    case PTX_BORDER_CLAMP: *u = *u < 0.0f ? 0.0f : *u > 1.0f ? 1.0f : *u; break;
    case PTX_BORDER_PERIODIC: *u = *u - floorf(*u); break;
    default:
        if (*u <= -1.0f || *u >= 2.0f)
            return 1;
        break;
    }
    switch (c->vmode) {
    case PTX_BORDER_CLAMP: *v = *v < 0.0f ? 0.0f : *v > 1.0f ? 1.0f : *v; break;
    case PTX_BORDER_PERIODIC: *v = *v - floorf(*v); break;
    default:
        if (*v <= -1.0f || *v >= 2.0f)
            return 1;
        break;
    }
    return 0;
}
