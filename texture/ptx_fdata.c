/* ptx_fdata.c: face data entries: constant, packed and tiled layouts.
 *
 * One entry holds one face at one resolution.  Packed data is interleaved
 * texels, rows of constant v; a tiled entry holds per tile either one
 * pixel (a constant tile) or the tile's packed texels.  Packed texels
 * follow the entry's header in the same block (ptxi_fd_texels).  `bytes` counts
 * what the entry holds, for the cache's memory limit. */
#include <stdlib.h>
#include <string.h>

#include "ptx_int.h"

static ptxi_fdata *fd_new(size_t extra)
{
    ptxi_fdata *fd = calloc(1, sizeof *fd + extra);
    if (fd)
        fd->bytes = sizeof *fd + extra;
    return fd;
}

ptxi_fdata *ptxi_fd_const(int pixelsize, const void *pixel)
{
    ptxi_fdata *fd = fd_new((size_t)pixelsize + PTXI_TEXEL_PAD);
    if (!fd)
        return NULL;
    fd->kind = PTXI_FD_CONST;
    fd->data = (uint8_t *)(fd + 1);
    if (pixel)
        memcpy(fd->data, pixel, (size_t)pixelsize);
    return fd;
}

ptxi_fdata *ptxi_fd_packed(int ulog2, int vlog2, int pixelsize)
{
    size_t n = ((size_t)1 << ulog2) * ((size_t)1 << vlog2) * (size_t)pixelsize;
    ptxi_fdata *fd = fd_new(n + PTXI_TEXEL_PAD);
    if (!fd)
        return NULL;
    fd->data = ptxi_fd_texels(fd);
    fd->kind = PTXI_FD_PACKED;
    fd->ulog2 = (int8_t)ulog2;
    fd->vlog2 = (int8_t)vlog2;
    return fd;
}

ptxi_fdata *ptxi_fd_tiled(int ulog2, int vlog2, int tulog2, int tvlog2, int pixelsize)
{
    int ntu = 1 << (ulog2 - tulog2), ntv = 1 << (vlog2 - tvlog2);
    size_t nt = (size_t)ntu * ntv;
    ptxi_fdata *fd = fd_new(nt * (sizeof(uint8_t *) + 1));
    if (!fd)
        return NULL;
    fd->kind = PTXI_FD_TILED;
    fd->ulog2 = (int8_t)ulog2;
    fd->vlog2 = (int8_t)vlog2;
    fd->tulog2 = (int8_t)tulog2;
    fd->tvlog2 = (int8_t)tvlog2;
    fd->ntu = ntu;
    fd->ntv = ntv;
    fd->tile = (uint8_t **)(fd + 1);
    fd->tile_const = (uint8_t *)(fd->tile + nt);
    (void)pixelsize;
    return fd;
}

int ptxi_fd_set_tile(ptxi_fdata *fd, int t, int is_const, const void *src, int pixelsize)
{
    size_t n = is_const ? (size_t)pixelsize
                        : ((size_t)1 << fd->tulog2) * ((size_t)1 << fd->tvlog2) * (size_t)pixelsize;
    uint8_t *p = calloc(1, n + PTXI_TEXEL_PAD);
    if (!p)
        return -1;
    if (src)
        memcpy(p, src, n);
    free(fd->tile[t]);
    fd->tile[t] = p;
    fd->tile_const[t] = (uint8_t)is_const;
    fd->bytes += n + PTXI_TEXEL_PAD;
    return 0;
}

void ptxi_fd_free(ptxi_fdata *fd)
{
    if (!fd)
        return;
    if (fd->kind == PTXI_FD_TILED)
        for (int t = 0; t < fd->ntu * fd->ntv; t++)
            free(fd->tile[t]);
    free(fd);
}

static void fill(uint8_t *dst, int stride, int w, int h, const uint8_t *pixel, int pixelsize)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            memcpy(dst + (size_t)y * stride + (size_t)x * pixelsize, pixel, (size_t)pixelsize);
}

void ptxi_fd_copy_out(const ptxi_fdata *fd, int pixelsize, void *dst, int stride)
{
    int w = 1 << fd->ulog2, h = 1 << fd->vlog2;
    uint8_t *d = dst;
    if (fd->kind == PTXI_FD_CONST) {
        /* the caller gives the size through stride/ulog2 of the request */
        return;
    }
    if (fd->kind == PTXI_FD_PACKED) {
        size_t row = (size_t)w * pixelsize;
        for (int y = 0; y < h; y++)
            memcpy(d + (size_t)y * stride, fd->data + (size_t)y * row, row);
        return;
    }
    int tw = 1 << fd->tulog2, th = 1 << fd->tvlog2;
    for (int tv = 0; tv < fd->ntv; tv++)
        for (int tu = 0; tu < fd->ntu; tu++) {
            int t = tv * fd->ntu + tu;
            uint8_t *o = d + (size_t)(tv * th) * stride + (size_t)(tu * tw) * pixelsize;
            if (fd->tile_const[t]) {
                fill(o, stride, tw, th, fd->tile[t], pixelsize);
            } else {
                size_t row = (size_t)tw * pixelsize;
                for (int y = 0; y < th; y++)
                    memcpy(o + (size_t)y * stride, fd->tile[t] + (size_t)y * row, row);
            }
        }
}
