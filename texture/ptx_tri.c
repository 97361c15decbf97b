/* ptx_tri.c: the triangle filter (format section 19.8).
 *
 * An elliptical gaussian over the micro-triangles of a triangle face, in
 * barycentric bounds (u, v, w = 1 - u - v).  The parts of the footprint
 * beyond an edge are re-expressed in the neighbour, unfolded against the
 * shared edge, and split again there.  Texels are visited in two passes
 * (upright and inverted micro-triangles), with the quadratic form
 * evaluated incrementally along each row exactly as the public library
 * does, since bit-exact results depend on that recurrence.  The filter
 * ignores filter type, lerp, sharpness and border modes, as the reference
 * does, and is used by both implementations. */
#include <math.h>
#include <string.h>

#include "ptx_filter_int.h"

typedef struct tkernel {
    int reslog2;
    float u, v;
    float u1, v1, w1, u2, v2, w2;
    float A, B, C;
} tkernel;

typedef struct titer {
    int rowlen;
    float u, v;
    int u1, v1, w1, u2, v2, w2;
    float A, B, C;
    int valid;
    float wscale, weight;
} titer;

#define KWIDTH 3.5f

static float sq(float x) { return x * x; }

static void build(tkernel *k, float u, float v, float uw1, float vw1, float uw2, float vw2,
                  float width, float blur, int facelog2)
{
    const float sqrt3 = 1.7320508075688772f;
    float sAC = 0.25f * width * width, sB = -2.0f * sAC;
    float A = (vw1 * vw1 + vw2 * vw2) * sAC;
    float B = (uw1 * vw1 + uw2 * vw2) * sB;
    float C = (uw1 * uw1 + uw2 * uw2) * sAC;
    /* to an equilateral frame */
    float Ac = 0.75f * A;
    float Bc = (sqrt3 / 2) * (B - A);
    float Cc = 0.25f * A - 0.5f * B + C;
    const float maxecc = 15.0f;
    const float eratio = (maxecc * maxecc + 1.0f) / (maxecc * maxecc - 1.0f);
    float X = sqrtf(sq(Ac - Cc) + sq(Bc));
    float b_e = 0.5f * (eratio * X - (Ac + Cc));
    float b_t = sq(0.5f / (float)(1 << facelog2));
    float b_b = 0.25f * blur * blur;
    float b = fmaxf(b_b, fmaxf(b_e, b_t));
    Ac += b;
    Cc += b;
    float m = sqrtf(2.0f * (Ac * Cc - 0.25f * Bc * Bc) / (Ac + Cc + X));
    int r = ptxk_res_of(2.0f * m);
    k->reslog2 = r > 0 ? r : 0;
    A = (float)(4 / 3.0) * Ac;
    B = (2 / sqrt3) * Bc + A;
    C = -0.25f * A + 0.5f * B + Cc;
    float s = KWIDTH * KWIDTH;
    A *= s;
    B *= s;
    C *= s;
    float uw = fminf(sqrtf(C), 1.0f), vw = fminf(sqrtf(A), 1.0f), ww = fminf(sqrtf(A - B + C), 1.0f);
    float w = 1.0f - u - v;
    k->u = u;
    k->v = v;
    k->u1 = u - uw; k->v1 = v - vw; k->w1 = w - ww;
    k->u2 = u + uw; k->v2 = v + vw; k->w2 = w + ww;
    k->A = A; k->B = B; k->C = C;
}

/* Barycentric coordinate i of the kernel (0: w, 1: u, 2: v) as a centre
 * value and a bound pair. */
static void get_coord(const tkernel *k, int i, float *c, float *lo, float *hi)
{
    switch (i) {
    case 0: *c = 1.0f - k->u - k->v; *lo = k->w1; *hi = k->w2; break;
    case 1: *c = k->u; *lo = k->u1; *hi = k->u2; break;
    default: *c = k->v; *lo = k->v1; *hi = k->v2; break;
    }
}

/* Re-expresses the kernel in the neighbour across edge eid (its edge aeid):
 * with a, b the coordinates of the edge's start and end vertex and g the
 * one vanishing on the edge, the neighbour sees a + g = 1 - b on the vertex
 * at our edge start, b + g = 1 - a on the one at our edge end, and -g on
 * its opposite vertex. */
static void reorient(tkernel *k, int eid, int aeid)
{
    float ac, alo, ahi, bc, blo, bhi, gc, glo, ghi;
    /* vertex n's coordinate has index n: vertex 0 -> w, 1 -> u, 2 -> v */
    get_coord(k, eid % 3, &ac, &alo, &ahi);
    get_coord(k, (eid + 1) % 3, &bc, &blo, &bhi);
    get_coord(k, (eid + 2) % 3, &gc, &glo, &ghi);
    float nc[3], nlo[3], nhi[3];
    int vs = (aeid + 1) % 3, ve = aeid % 3, vo = (aeid + 2) % 3;
    nc[vs] = 1.0f - bc;  nlo[vs] = 1.0f - bhi; nhi[vs] = 1.0f - blo;
    nc[ve] = 1.0f - ac;  nlo[ve] = 1.0f - ahi; nhi[ve] = 1.0f - alo;
    nc[vo] = -gc;        nlo[vo] = -ghi;       nhi[vo] = -glo;
    k->u = nc[1];
    k->v = nc[2];
    k->w1 = nlo[0]; k->w2 = nhi[0];
    k->u1 = nlo[1]; k->u2 = nhi[1];
    k->v1 = nlo[2]; k->v2 = nhi[2];
    float A = k->A, B = k->B, C = k->C;
    switch (((aeid - eid) % 3 + 3) % 3) {
    case 1: k->A = C; k->B = 2.0f * C - B; k->C = A + C - B; break;
    case 2: k->A = A + C - B; k->B = 2.0f * A - B; k->C = A; break;
    default: break;
    }
}

static void iterators(const tkernel *k, titer *ke, titer *ko)
{
    int R = 1 << k->reslog2;
    float Rf = (float)R;
    float Finv = 1.0f / (Rf * Rf * (k->A * k->C - 0.25f * k->B * k->B));
    float Ak = k->A * Finv, Bk = k->B * Finv, Ck = k->C * Finv;
    const float third = (float)(1.0 / 3.0);
    ke->rowlen = R;
    ke->wscale = 1.0f / (Rf * Rf);
    ke->u = k->u * Rf - third;
    ke->v = k->v * Rf - third;
    ke->u1 = (int)ceilf(k->u1 * Rf - third);
    ke->v1 = (int)ceilf(k->v1 * Rf - third);
    ke->w1 = (int)ceilf(k->w1 * Rf - third);
    ke->u2 = (int)ceilf(k->u2 * Rf - third);
    ke->v2 = (int)ceilf(k->v2 * Rf - third);
    ke->w2 = (int)ceilf(k->w2 * Rf - third);
    ke->A = Ak; ke->B = Bk; ke->C = Ck;
    ke->valid = ke->u2 > ke->u1 && ke->v2 > ke->v1 && ke->w2 > ke->w1;
    ke->weight = 0;
    /* inverted micro-triangles: the kernel reflected by u -> 1-v, v -> 1-u, w -> -w */
    ko->rowlen = R;
    ko->wscale = ke->wscale;
    ko->u = (1.0f - k->v) * Rf - third;
    ko->v = (1.0f - k->u) * Rf - third;
    ko->u1 = (int)ceilf((1.0f - k->v2) * Rf - third);
    ko->v1 = (int)ceilf((1.0f - k->u2) * Rf - third);
    ko->w1 = (int)ceilf((-k->w2) * Rf - third);
    ko->u2 = (int)ceilf((1.0f - k->v1) * Rf - third);
    ko->v2 = (int)ceilf((1.0f - k->u1) * Rf - third);
    ko->w2 = (int)ceilf((-k->w1) * Rf - third);
    ko->A = Ck; ko->B = Bk; ko->C = Ak;
    ko->valid = ko->u2 > ko->u1 && ko->v2 > ko->v1 && ko->w2 > ko->w1;
    ko->weight = 0;
}

static float elem(const uint8_t *p, ptx_dtype dt, size_t i)
{
    switch (dt) {
    case PTX_DT_UINT8: return (float)p[i];
    case PTX_DT_UINT16: return (float)((const uint16_t *)(const void *)p)[i];
    case PTX_DT_HALF: return ptx_half_to_float(((const uint16_t *)(const void *)p)[i]);
    default: return ((const float *)(const void *)p)[i];
    }
}

/* One pass over texels; data NULL means constant (weights only). */
static void iter_apply(ptxk_ctx *c, titer *k, const uint8_t *data, const uint8_t *cpixel)
{
    int es = ptx_dtype_size(c->dt);
    float DDQ = 2.0f * k->A;
    for (int vi = k->v1; vi < k->v2; vi++) {
        int xw = k->rowlen - vi;
        int x1 = k->u1 > xw - k->w2 ? k->u1 : xw - k->w2;
        int x2 = k->u2 < xw - k->w1 ? k->u2 : xw - k->w1;
        float U = (float)x1 - k->u, V = (float)vi - k->v;
        float DQ = k->A * (2.0f * U + 1.0f) + k->B * V;
        float Q = k->A * U * U + (k->B * U + k->C * V) * V;
        for (int x = x1; x < x2; x++) {
            if (Q < 1.0f) {
                float w = expf(-0.5f * KWIDTH * KWIDTH * Q) * k->wscale;
                k->weight += w;
                if (data) {
                    size_t t0 = ((size_t)vi * k->rowlen + x) * c->ntxchan + c->firstchan;
                    for (int ch = 0; ch < c->nchan; ch++)
                        c->result[ch] += elem(data, c->dt, t0 + ch) * w;
                }
            }
            Q += DQ;
            DQ += DDQ;
        }
    }
    if (!data) {
        const uint8_t *p = cpixel + (size_t)c->firstchan * es;
        for (int ch = 0; ch < c->nchan; ch++)
            c->result[ch] += k->weight * elem(p, c->dt, (size_t)ch);
    }
}

static void apply_iter(ptxk_ctx *c, titer *k, const ptxi_fdata *fd)
{
    if (fd->kind == PTXI_FD_CONST) {
        iter_apply(c, k, NULL, fd->data);
        c->weight += k->weight;
        return;
    }
    if (fd->kind == PTXI_FD_PACKED) {
        iter_apply(c, k, fd->data, NULL);
        c->weight += k->weight;
        return;
    }
    int TU = 1 << fd->tulog2, TV = 1 << fd->tvlog2;
    titer kt = *k;
    kt.rowlen = TU;
    int wbase = k->rowlen - TU;
    for (int tv = k->v1 / TV, tve = (k->v2 - 1) / TV; tv <= tve; tv++) {
        int vo = tv * TV;
        kt.v = k->v - (float)vo;
        kt.v1 = k->v1 - vo > 0 ? k->v1 - vo : 0;
        kt.v2 = k->v2 - vo < TV ? k->v2 - vo : TV;
        for (int tu = k->u1 / TU, tue = (k->u2 - 1) / TU; tu <= tue; tu++) {
            int uo = tu * TU, wo = wbase - uo - vo;
            kt.u = k->u - (float)uo;
            kt.u1 = k->u1 - uo > 0 ? k->u1 - uo : 0;
            kt.u2 = k->u2 - uo < TU ? k->u2 - uo : TU;
            kt.w1 = k->w1 - wo;
            kt.w2 = k->w2 - wo;
            int ti = tv * fd->ntu + tu;
            if (ti < 0 || ti >= fd->ntu * fd->ntv)
                continue;
            kt.weight = 0;
            if (fd->tile_const[ti])
                iter_apply(c, &kt, NULL, fd->tile[ti]);
            else
                iter_apply(c, &kt, fd->tile[ti], NULL);
            c->weight += kt.weight;
        }
    }
}

static void apply(ptxk_ctx *c, tkernel *k, int faceid)
{
    const ptx_faceinfo *f = &c->tex->faces[faceid];
    if (k->reslog2 > f->ulog2)
        k->reslog2 = f->ulog2;
    k->u1 = fmaxf(k->u1, 0.0f);
    k->v1 = fmaxf(k->v1, 0.0f);
    k->w1 = fmaxf(k->w1, 0.0f);
    k->u2 = fminf(k->u2, 1.0f - (k->v1 + k->w1));
    k->v2 = fminf(k->v2, 1.0f - (k->w1 + k->u1));
    k->w2 = fminf(k->w2, 1.0f - (k->u1 + k->v1));
    titer ke, ko;
    iterators(k, &ke, &ko);
    if (!ke.valid && !ko.valid)
        return;
    const ptxi_fdata *fd = ptxi_get(c->tex, c->reader, faceid, k->reslog2, k->reslog2);
    if (ke.valid)
        apply_iter(c, &ke, fd);
    if (ko.valid)
        apply_iter(c, &ko, fd);
}

static void split_and_apply(ptxk_ctx *c, tkernel *k, int faceid)
{
    const ptx_faceinfo *f = &c->tex->faces[faceid];
    if (++c->depth > PTXK_MAX_DEPTH) {
        c->depth--;
        return;
    }
    static const int edge_of[3] = {2, 0, 1}; /* u < 0 crosses edge 2, v < 0 edge 0, w < 0 edge 1 */
    for (int i = 0; i < 3; i++) {
        int e = edge_of[i];
        float lo = i == 0 ? k->u1 : i == 1 ? k->v1 : k->w1;
        if (!(lo < 0) || f->adjfaces[e] < 0)
            continue;
        tkernel ka = *k;
        if (i == 0) { k->u1 = 0; ka.u2 = 0; }
        else if (i == 1) { k->v1 = 0; ka.v2 = 0; }
        else { k->w1 = 0; ka.w2 = 0; }
        reorient(&ka, e, ptx_adjedge(f, e));
        split_and_apply(c, &ka, f->adjfaces[e]);
    }
    apply(c, k, faceid);
    c->depth--;
}

void ptxi_tri_eval(ptx_filter *flt, float *result, int firstchan, int nchan, int faceid, float u,
                   float v, float uw1, float vw1, float uw2, float vw2, float width, float blur)
{
    const ptxk_filter *kf = flt->scratch;
    ptxk_ctx c;
    if (!ptxk_prepare(flt, kf, &c, result, firstchan, nchan, faceid))
        return;
    ptx_texture *t = flt->tex;
    const ptx_faceinfo *f = &t->faces[faceid];
    u = u < 0.0f ? 0.0f : u > 1.0f ? 1.0f : u;
    v = v < 0.0f ? 0.0f : v > 1.0f ? 1.0f : v;
    tkernel k;
    build(&k, u, v, uw1, vw1, uw2, vw2, width, blur, f->ulog2);
    c.weight = 0;
    split_and_apply(&c, &k, faceid);
    float scale = 1.0f / (c.weight * ptxi_one_value(c.dt));
    for (int ch = 0; ch < c.nchan; ch++)
        result[ch] = c.result[ch] * scale;
}
