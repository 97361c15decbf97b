/* ptx_api.c: the public accessors of an open texture: header, faces,
 * constants, metadata, face data and single texels. */
#include <stdlib.h>
#include <string.h>

#include "ptx_int.h"

const ptx_info *ptx_texture_info(const ptx_texture *t) { return &t->info; }
const char *ptx_texture_path(const ptx_texture *t) { return t->path; }

const ptx_faceinfo *ptx_texture_face(const ptx_texture *t, int faceid)
{
    return faceid >= 0 && faceid < t->info.nfaces ? &t->faces[faceid] : NULL;
}

const void *ptx_texture_const(const ptx_texture *t, int faceid)
{
    return faceid >= 0 && faceid < t->info.nfaces ? t->constdata + (size_t)faceid * t->pixelsize
                                                   : NULL;
}

int ptx_meta_count(ptx_texture *t)
{
    ptx_err e;
    if (ptxi_load_meta(t, &e) == 0)
        return t->nmeta;
    /* a count cannot carry an error: it is said once, as damaged face data
     * is, rather than passed off as a file without metadata */
    pthread_mutex_lock(&t->meta_mu);
    int first = !t->meta_warned;
    t->meta_warned = 1;
    pthread_mutex_unlock(&t->meta_mu);
    if (first) {
        atomic_fetch_add(&t->damage, 1);
        ptxi_warn(t->cache, "%s (its metadata is ignored)", e.msg);
    }
    return 0;
}

int ptx_texture_damage(const ptx_texture *t)
{
    return atomic_load(&((ptx_texture *)t)->damage);
}

static const int meta_esize[] = {1, 1, 2, 4, 4, 8};

int ptx_meta_get(ptx_texture *t, int i, ptx_meta *m, ptx_err *err)
{
    int rc = ptxi_load_meta(t, err);
    if (rc)
        return rc;
    if (i < 0 || i >= t->nmeta)
        return ptxi_err(err, PTX_ERANGE, "%s: no metadata entry %d", t->path, i);
    ptxi_meta_entry *e = &t->meta[i];
    pthread_mutex_lock(&t->meta_mu);
    if (!e->data) {
        uint8_t *d = malloc((size_t)e->size + 1); /* NUL after the value, as for small ones */
        pthread_mutex_lock(&t->io_mu);
        rc = d ? ptxi_read_zip(t, e->pos, e->zipsize, d, e->size, err)
               : ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
        pthread_mutex_unlock(&t->io_mu);
        if (rc) {
            free(d);
        } else {
            d[e->size] = 0;
            e->data = d;
        }
    }
    pthread_mutex_unlock(&t->meta_mu);
    if (rc)
        return rc;
    m->key = e->key;
    m->type = e->type;
    m->count = (int)(e->size / (uint32_t)meta_esize[e->type]);
    m->data = e->data;
    return 0;
}

int ptx_meta_find(ptx_texture *t, const char *key, ptx_meta *m, ptx_err *err)
{
    int rc = ptxi_load_meta(t, err);
    if (rc)
        return rc;
    for (int i = 0; i < t->nmeta; i++)
        if (!strcmp(t->meta[i].key, key))
            return ptx_meta_get(t, i, m, err);
    return ptxi_err(err, PTX_ERANGE, "%s: no metadata \"%s\"", t->path, key);
}

int ptx_texture_data(ptx_texture *t, int faceid, int ulog2, int vlog2, void *buffer, int stride,
                     ptx_data_kind *kind, ptx_err *err)
{
    if (faceid < 0 || faceid >= t->info.nfaces)
        return ptxi_err(err, PTX_ERANGE, "%s: no face %d (the file has %d)", t->path, faceid,
                        t->info.nfaces);
    const ptx_faceinfo *fi = &t->faces[faceid];
    if (ulog2 < 0 || vlog2 < 0 || ulog2 > fi->ulog2 || vlog2 > fi->vlog2)
        return ptxi_err(err, PTX_ERANGE, "%s: face %d has no resolution %d,%d (full is %d,%d)",
                        t->path, faceid, ulog2, vlog2, fi->ulog2, fi->vlog2);
    ptxi_reader *r = ptxi_reader_join(t->cache);
    if (!r)
        return ptxi_err(err, PTX_ENOMEM, "out of memory");
    int ps = t->pixelsize, w = 1 << ulog2, h = 1 << vlog2;
    if (stride == 0)
        stride = w * ps;
    const ptxi_fdata *fd = ptxi_get(t, r, faceid, ulog2, vlog2);
    if (kind) {
        kind->constant = fd->kind == PTXI_FD_CONST;
        kind->tiled = fd->kind == PTXI_FD_TILED;
    }
    if (fd->kind == PTXI_FD_CONST) {
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                memcpy((uint8_t *)buffer + (size_t)y * stride + (size_t)x * ps, fd->data, (size_t)ps);
    } else {
        ptxi_fd_copy_out(fd, ps, buffer, stride);
    }
    ptxi_reader_leave(t->cache, r);
    return 0;
}

int ptx_texture_texel(ptx_texture *t, int faceid, int u, int v, int ulog2, int vlog2,
                      int firstchan, int nchan, float *result, ptx_err *err)
{
    if (faceid < 0 || faceid >= t->info.nfaces)
        return ptxi_err(err, PTX_ERANGE, "%s: no face %d", t->path, faceid);
    const ptx_faceinfo *fi = &t->faces[faceid];
    if (ulog2 < 0 || vlog2 < 0 || ulog2 > fi->ulog2 || vlog2 > fi->vlog2 || u < 0 || v < 0 ||
        u >= (1 << ulog2) || v >= (1 << vlog2))
        return ptxi_err(err, PTX_ERANGE, "%s: face %d has no texel %d,%d at resolution %d,%d",
                        t->path, faceid, u, v, ulog2, vlog2);
    if (firstchan < 0 || firstchan >= t->info.nchannels)
        return ptxi_err(err, PTX_ERANGE, "%s: no channel %d", t->path, firstchan);
    if (nchan > t->info.nchannels - firstchan)
        nchan = t->info.nchannels - firstchan;
    ptxi_reader *r = ptxi_reader_join(t->cache);
    if (!r)
        return ptxi_err(err, PTX_ENOMEM, "out of memory");
    const ptxi_fdata *fd = ptxi_get(t, r, faceid, ulog2, vlog2);
    int es = ptx_dtype_size(t->info.datatype), ps = t->pixelsize;
    const uint8_t *p;
    if (fd->kind == PTXI_FD_CONST) {
        p = fd->data;
    } else if (fd->kind == PTXI_FD_PACKED) {
        p = fd->data + ((size_t)v * (1 << ulog2) + u) * ps;
    } else {
        int tw = 1 << fd->tulog2, th = 1 << fd->tvlog2;
        int ti = (v / th) * fd->ntu + u / tw;
        p = fd->tile_const[ti] ? fd->tile[ti]
                               : fd->tile[ti] + ((size_t)(v % th) * tw + (u % tw)) * ps;
    }
    ptxi_to_float(result, p + (size_t)firstchan * es, t->info.datatype, nchan);
    ptxi_reader_leave(t->cache, r);
    return 0;
}
