/* ptx_data.c: serving a face at any resolution (format section 17).
 *
 * ptxi_get answers "face f at (ulog2, vlog2)" the way the public reader
 * does, which the reference filter numbers depend on:
 *   1. a constant face, or (0,0): the constant block value;
 *   2. full resolution: level 0 (or the face's edit record);
 *   3. an isotropic reduction that a stored level holds (faces without
 *      edits only): that level;
 *   4. otherwise computed from the next larger resolution, reducing in u
 *      or v by the reference's rule, and cached like stored data.
 * The lookup reads the face's slot for the resolution without a lock;
 * misses go to the cache, which may evict other entries. */
#include <stdlib.h>
#include <string.h>

#include "ptx_int.h"

static const ptxi_fdata *zero_face(ptx_texture *t, int faceid, int ulog2, int vlog2)
{
    ptxi_fdata *fd = ptxi_fd_const(t->pixelsize, NULL);
    if (!fd)
        return NULL;
    memset(fd->data, 0, (size_t)t->pixelsize);
    fd->ulog2 = (int8_t)ulog2;
    fd->vlog2 = (int8_t)vlog2;
    return ptxi_cache_insert(t, faceid, fd);
}

static void report(ptx_texture *t, int faceid, const ptx_err *e)
{
    if (atomic_exchange(&t->warned[faceid], 1) == 0) {
        atomic_fetch_add(&t->damage, 1);
        ptxi_warn(t->cache, "%s (face %d is filled with zeros)", e->msg, faceid);
    }
}

/* Reduces src (one resolution step larger) to (ulog2, vlog2). */
static ptxi_fdata *reduce_packed(ptx_texture *t, const uint8_t *src, int su, int sv, int ulog2,
                                 int vlog2, int which)
{
    ptxi_fdata *fd = ptxi_fd_packed(ulog2, vlog2, t->pixelsize);
    if (!fd)
        return NULL;
    int ps = t->pixelsize, nch = t->info.nchannels;
    ptx_dtype dt = t->info.datatype;
    int sstride = (1 << su) * ps, dstride = (1 << ulog2) * ps;
    if (which == 0)
        ptxi_reduce_tri(src, sstride, 1 << su, 1 << sv, fd->data, dstride, dt, nch);
    else if (which == 1)
        ptxi_reduce_u(src, sstride, 1 << su, 1 << sv, fd->data, dstride, dt, nch);
    else
        ptxi_reduce_v(src, sstride, 1 << su, 1 << sv, fd->data, dstride, dt, nch);
    return fd;
}

static void fill_rect(uint8_t *dst, int dstride, int w, int h, const uint8_t *pix, int ps)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            memcpy(dst + (size_t)y * dstride + (size_t)x * ps, pix, (size_t)ps);
}

/* Reduces each source tile into its part of dst (dst covers nu x nv source
 * tiles); constant tiles are copied, not averaged, as the reference does. */
static void reduce_tiles_into(ptx_texture *t, const ptxi_fdata *src, int t0u, int t0v, int nu,
                              int nv, uint8_t *dst, int dw, int dh, int which)
{
    int ps = t->pixelsize, nch = t->info.nchannels;
    ptx_dtype dt = t->info.datatype;
    int stw = 1 << src->tulog2, sth = 1 << src->tvlog2;
    int dstride = dw * ps, pw = dw / nu, ph = dh / nv;
    for (int j = 0; j < nv; j++)
        for (int i = 0; i < nu; i++) {
            int st = (t0v + j) * src->ntu + (t0u + i);
            uint8_t *o = dst + (size_t)(j * ph) * dstride + (size_t)(i * pw) * ps;
            if (src->tile_const[st])
                fill_rect(o, dstride, pw, ph, src->tile[st], ps);
            else if (which == 1)
                ptxi_reduce_u(src->tile[st], stw * ps, stw, sth, o, dstride, dt, nch);
            else if (which == 2)
                ptxi_reduce_v(src->tile[st], stw * ps, stw, sth, o, dstride, dt, nch);
            else
                ptxi_reduce(src->tile[st], stw * ps, stw, sth, o, dstride, dt, nch);
        }
}

static int all_const_same(const ptxi_fdata *src, int t0u, int t0v, int nu, int nv, int ps)
{
    const uint8_t *first = NULL;
    for (int j = 0; j < nv; j++)
        for (int i = 0; i < nu; i++) {
            int st = (t0v + j) * src->ntu + (t0u + i);
            if (!src->tile_const[st])
                return 0;
            if (!first)
                first = src->tile[st];
            else if (memcmp(first, src->tile[st], (size_t)ps) != 0)
                return 0;
        }
    return 1;
}

ptxi_fdata *ptxi_reduce_face(ptx_texture *t, const ptxi_fdata *src, int ulog2, int vlog2,
                             int which)
{
    int ps = t->pixelsize;
    if (src->kind == PTXI_FD_CONST) {
        ptxi_fdata *fd = ptxi_fd_const(ps, src->data);
        if (fd) {
            fd->ulog2 = (int8_t)ulog2;
            fd->vlog2 = (int8_t)vlog2;
        }
        return fd;
    }
    if (src->kind == PTXI_FD_PACKED)
        return reduce_packed(t, src->data, src->ulog2, src->vlog2, ulog2, vlog2, which);
    /* tiled */
    int tri = t->info.meshtype == PTX_MESH_TRIANGLE;
    int ntiles_src = src->ntu * src->ntv;
    if (tri) {
        /* triangle reductions work on the reassembled face */
        if (all_const_same(src, 0, 0, src->ntu, src->ntv, ps)) {
            ptxi_fdata *fd = ptxi_fd_const(ps, src->tile[0]);
            if (fd) {
                fd->ulog2 = (int8_t)ulog2;
                fd->vlog2 = (int8_t)vlog2;
            }
            return fd;
        }
        size_t n = ((size_t)1 << src->ulog2) * ((size_t)1 << src->vlog2) * ps;
        uint8_t *tmp = malloc(n);
        if (!tmp)
            return NULL;
        ptxi_fd_copy_out(src, ps, tmp, (1 << src->ulog2) * ps);
        ptxi_fdata *fd = reduce_packed(t, tmp, src->ulog2, src->vlog2, ulog2, vlog2, 0);
        free(tmp);
        return fd;
    }
    int tu = src->tulog2 < ulog2 ? src->tulog2 : ulog2;
    int tv = src->tvlog2 < vlog2 ? src->tvlog2 : vlog2;
    int ntu = 1 << (ulog2 - tu), ntv = 1 << (vlog2 - tv);
    if (ntu * ntv == 1) {
        if (all_const_same(src, 0, 0, src->ntu, src->ntv, ps)) {
            ptxi_fdata *fd = ptxi_fd_const(ps, src->tile[0]);
            if (fd) {
                fd->ulog2 = (int8_t)ulog2;
                fd->vlog2 = (int8_t)vlog2;
            }
            return fd;
        }
        ptxi_fdata *fd = ptxi_fd_packed(ulog2, vlog2, ps);
        if (fd)
            reduce_tiles_into(t, src, 0, 0, src->ntu, src->ntv, fd->data, 1 << ulog2, 1 << vlog2,
                              which);
        return fd;
    }
    (void)ntiles_src;
    ptxi_fdata *fd = ptxi_fd_tiled(ulog2, vlog2, tu, tv, ps);
    if (!fd)
        return NULL;
    int pu = src->ntu / ntu, pv = src->ntv / ntv; /* source tiles per new tile */
    size_t tbytes = ((size_t)1 << tu) * ((size_t)1 << tv) * ps;
    uint8_t *tmp = malloc(tbytes);
    if (!tmp) {
        ptxi_fd_free(fd);
        return NULL;
    }
    for (int j = 0; j < ntv; j++)
        for (int i = 0; i < ntu; i++) {
            int nt = j * ntu + i, rc;
            if (all_const_same(src, i * pu, j * pv, pu, pv, ps)) {
                rc = ptxi_fd_set_tile(fd, nt, 1, src->tile[(j * pv) * src->ntu + i * pu], ps);
            } else {
                reduce_tiles_into(t, src, i * pu, j * pv, pu, pv, tmp, 1 << tu, 1 << tv, which);
                rc = ptxi_fd_set_tile(fd, nt, 0, tmp, ps);
            }
            if (rc) {
                free(tmp);
                ptxi_fd_free(fd);
                return NULL;
            }
        }
    free(tmp);
    return fd;
}

const ptxi_fdata *ptxi_get_miss(ptx_texture *t, ptxi_reader *r, int faceid, int ulog2, int vlog2)
{
    const ptx_faceinfo *fi = &t->faces[faceid];
    int is_const = (fi->flags & PTX_FACE_CONSTANT) || (ulog2 == 0 && vlog2 == 0);
    int ku = is_const ? -1 : ulog2, kv = is_const ? -1 : vlog2;
    if (r)
        ptxi_count(&r->misses);
    ptx_err err;
    ptxi_fdata *made = NULL;
    if (is_const) {
        made = ptxi_fd_const(t->pixelsize, t->constdata + (size_t)faceid * t->pixelsize);
    } else if (ulog2 < 0 || vlog2 < 0 || ulog2 > fi->ulog2 || vlog2 > fi->vlog2) {
        /* below one texel or above full resolution: the reference's error texel */
        return zero_face(t, faceid, ulog2, vlog2);
    } else if (ulog2 == fi->ulog2 && vlog2 == fi->vlog2) {
        made = ptxi_read_face(t, 0, faceid, ulog2, vlog2, &err);
        if (!made) {
            report(t, faceid, &err);
            return zero_face(t, faceid, ulog2, vlog2);
        }
    } else {
        int du = fi->ulog2 - ulog2, dv = fi->vlog2 - vlog2;
        if (du == dv && !(fi->flags & PTX_FACE_HASEDITS) && du < t->info.nlevels &&
            t->rfaceid[faceid] < t->levels[du].nfaces) {
            made = ptxi_read_face(t, du, faceid, ulog2, vlog2, &err);
            if (!made) {
                report(t, faceid, &err);
                return zero_face(t, faceid, ulog2, vlog2);
            }
        } else {
            int which, su = ulog2, sv = vlog2;
            if (t->info.meshtype == PTX_MESH_TRIANGLE) {
                if (du != dv)
                    return zero_face(t, faceid, ulog2, vlog2);
                which = 0;
                su++;
                sv++;
            } else {
                int blendu = du == dv ? (ulog2 & 1) : du > dv;
                which = blendu ? 1 : 2;
                if (blendu)
                    su++;
                else
                    sv++;
            }
            const ptxi_fdata *src = ptxi_get(t, r, faceid, su, sv);
            made = ptxi_reduce_face(t, src, ulog2, vlog2, which);
        }
    }
    if (!made) { /* out of memory for the block or its reduction: said, as damage is */
        ptxi_err(&err, PTX_ENOMEM, "%s: out of memory for face %d at 2^%d x 2^%d", t->path,
                 faceid, ulog2, vlog2);
        report(t, faceid, &err);
        return zero_face(t, faceid, ulog2, vlog2);
    }
    made->ulog2 = (int8_t)ku;
    made->vlog2 = (int8_t)kv;
    return ptxi_cache_insert(t, faceid, made);
}
