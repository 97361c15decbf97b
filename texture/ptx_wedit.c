/* ptx_wedit.c: incremental edits (format section 14), as the public
 * library's incremental writer makes them.
 *
 * Faces and metadata given to an edit writer become edit records appended
 * to the file: one face-data record per face call, in call order (a face
 * edited twice gets two records and readers apply both, so the last
 * wins), then one metadata record with every item of this edit.  Records
 * are compressed at zlib level 0, as the public library's are.  The
 * original file is never written to: close copies it to a temporary next
 * to it, appends the records, updates editdatasize in the extended header
 * and renames the copy over the original, so a failure at any point leaves
 * the original as it was.
 *
 * A file written without the metadata barrier (the public library's files
 * without metadata, section 14) would have its records misread: readers
 * start looking 8 bytes past editdatapos.  When such a file has no edits
 * yet, 8 zero bytes go first so the records start where readers look. */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ptx_int.h"
#include "ptx_wint.h"

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t rd64(const uint8_t *p) { return rd32(p) | (uint64_t)rd32(p + 4) << 32; }

static int read_at(int fd, uint64_t pos, void *buf, size_t n)
{
    size_t done = 0;
    while (done < n) {
        ssize_t k = pread(fd, (uint8_t *)buf + done, n - done, (off_t)(pos + done));
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return -1;
        done += (size_t)k;
    }
    return 0;
}

/* The header fields an edit needs (sections 3-5), with the checks that
 * make the records meaningful to readers of this file. */
static int read_header(ptx_writer *w, ptx_err *err)
{
    uint8_t h[64], x[40];
    memset(x, 0, sizeof x);
    if (w->filesize < 64 || read_at(w->srcfd, 0, h, 64))
        return ptxi_err(err, PTX_EFORMAT, "%s: too short to be a Ptex file", w->path);
    if (rd32(h) != 0x78657450)
        return ptxi_err(err, PTX_EFORMAT, "%s: not a Ptex file (bad magic)", w->path);
    if (rd32(h + 4) != 1)
        return ptxi_err(err, PTX_EFORMAT, "%s: Ptex format version %u is not supported (only 1)",
                        w->path, rd32(h + 4));
    uint32_t mt = rd32(h + 8), dt = rd32(h + 12);
    int nch = h[20] | h[21] << 8;
    uint32_t nfaces = rd32(h + 24);
    if (mt > 1 || dt > 3 || nch < 1 || nch > PTXI_MAX_CHANNELS || nfaces < 1 ||
        nfaces > (1u << 28))
        return ptxi_err(err, PTX_EFORMAT, "%s: damaged header (mesh type %u, data type %u, %d "
                        "channels, %u faces)", w->path, mt, dt, nch, nfaces);
    w->meshtype = (ptx_meshtype)mt;
    w->dt = (ptx_dtype)dt;
    w->nchannels = nch;
    w->alphachan = (int32_t)rd32(h + 16);
    w->nfaces = (int)nfaces;
    w->pixelsize = ptx_dtype_size(w->dt) * nch;
    w->extheadersize = rd32(h + 28);
    uint32_t xs = w->extheadersize < 40 ? w->extheadersize : 40;
    if (xs && read_at(w->srcfd, 64, x, xs))
        return ptxi_err(err, PTX_EFORMAT, "%s: truncated extended header", w->path);
    w->editdatasize = rd64(x + 24);
    w->editdatapos = rd64(x + 32);
    /* where readers start looking for records (section 5) */
    uint64_t start = 64 + (uint64_t)w->extheadersize + rd32(h + 32) + rd32(h + 36) +
                     rd32(h + 40) + rd64(h + 48) + rd32(h + 56) + 8 + rd32(x + 8) + rd64(x + 16);
    if (w->editdatapos > start)
        start = w->editdatapos;
    if (w->editdatasize == 0 && start > w->filesize && start - w->filesize <= 8)
        w->pad = (int)(start - w->filesize);
    return 0;
}

int ptx_writer_edit(const char *path, ptx_writer **out, ptx_err *err)
{
    if (out)
        *out = NULL;
    if (!path || !*path || !out)
        return ptxi_err(err, PTX_EINVAL, "ptx_writer_edit: a path and a result are needed");
    ptx_writer *w = calloc(1, sizeof *w);
    if (!w)
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", path);
    w->fd = -1;
    w->edit = 1;
    w->zlevel = 0;
    w->path = strdup(path);
    if (!w->path) {
        free(w);
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", path);
    }
    struct stat st;
    int rc = 0;
    w->srcfd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK); /* a FIFO: refused below, not waited on */
    if (w->srcfd < 0)
        rc = ptxi_err(err, PTX_EIO, "%s: cannot open: %s", path, strerror(errno));
    else if (fstat(w->srcfd, &st) != 0 || !S_ISREG(st.st_mode))
        rc = ptxi_err(err, PTX_EIO, "%s: not a regular file", path);
    if (!rc) {
        w->filesize = (uint64_t)st.st_size;
        w->mode = (unsigned)st.st_mode & 07777;
        rc = read_header(w, err);
    }
    if (!rc)
        rc = ptxw_create_tmp(w, err);
    if (rc) {
        ptxw_free(w);
        return rc;
    }
    *out = w;
    return 0;
}

/* u8 type, u32 size, then u32 faceid, FaceInfo, u32 FaceDataHeader and the
 * constant value: the 33 + pixelsize bytes before a face record's data. */
static int record_head(ptx_writer *w, ptxw_buf *b, int faceid, const ptx_faceinfo *fi,
                       uint32_t fdh, uint32_t blocksize, const uint8_t *pixel)
{
    uint8_t r[33];
    r[0] = 0;
    ptxw_le32(r + 1, 28u + (uint32_t)w->pixelsize + blocksize);
    ptxw_le32(r + 5, (uint32_t)faceid);
    ptxw_encode_faceinfo(r + 9, fi);
    ptxw_le32(r + 29, fdh);
    return ptxw_put(b, r, sizeof r) || ptxw_put(b, pixel, (size_t)w->pixelsize);
}

int ptxw_edit_const(ptx_writer *w, int faceid, const ptx_faceinfo *fi, const void *pixel,
                    ptx_err *err)
{
    ptxw_buf rec = {0};
    int rc = record_head(w, &rec, faceid, fi, 0, 0, pixel) || ptxw_put(&w->records, rec.p, rec.n);
    free(rec.p);
    return rc ? ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path) : 0;
}

int ptxw_edit_face(ptx_writer *w, int faceid, const ptx_faceinfo *fi, const uint8_t *data,
                   int stride, ptx_err *err)
{
    int ps = w->pixelsize, uw = 1 << fi->ulog2, vw = 1 << fi->vlog2;
    size_t row = (size_t)uw * ps;
    /* the record's constant value: the average of the full-resolution data,
     * premultiplied and divided again when there is alpha (section 14) */
    uint8_t pixel[PTXI_MAX_CHANNELS * 4];
    if (w->alphachan >= 0 && w->alphachan < w->nchannels) {
        uint8_t *pm = malloc(row * vw);
        if (!pm)
            return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
        for (int y = 0; y < vw; y++)
            memcpy(pm + y * row, data + (size_t)y * stride, row);
        ptxi_multalpha(pm, uw * vw, w->dt, w->nchannels, w->alphachan);
        ptxi_average(pm, (int)row, uw, vw, pixel, w->dt, w->nchannels);
        ptxi_divalpha(pixel, 1, w->dt, w->nchannels, w->alphachan);
        free(pm);
    } else {
        ptxi_average(data, stride, uw, vw, pixel, w->dt, w->nchannels);
    }
    ptxw_buf blk = {0}, rec = {0};
    uint32_t fdh;
    int rc = ptxw_encode_face(w, data, stride, fi->ulog2, fi->vlog2, &blk, &fdh, err);
    if (!rc && (record_head(w, &rec, faceid, fi, fdh, (uint32_t)blk.n, pixel) ||
                ptxw_put(&rec, blk.p, blk.n) || ptxw_put(&w->records, rec.p, rec.n)))
        rc = ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
    free(blk.p);
    free(rec.p);
    return rc;
}

/* Copies the original into the temporary, checking it did not change. */
static int copy_original(ptx_writer *w, ptx_err *err)
{
    struct stat st;
    if (fstat(w->srcfd, &st) != 0 || (uint64_t)st.st_size != w->filesize)
        return ptxi_err(err, PTX_EIO, "%s: the file changed size while it was being edited",
                        w->path);
    size_t bufsize = 1 << 16;
    uint8_t *buf = malloc(bufsize);
    if (!buf)
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
    int rc = 0;
    for (uint64_t pos = 0; !rc && pos < w->filesize; pos += bufsize) {
        size_t n = w->filesize - pos < bufsize ? (size_t)(w->filesize - pos) : bufsize;
        if (read_at(w->srcfd, pos, buf, n))
            rc = ptxi_err(err, PTX_EIO, "%s: read failed at offset %llu: %s", w->path,
                          (unsigned long long)pos, strerror(errno));
        else
            rc = ptxw_write(w, buf, n, err);
    }
    free(buf);
    return rc;
}

int ptxw_edit_close(ptx_writer *w, ptx_err *err)
{
    /* nothing edited: leave the file alone */
    if (w->records.n == 0 && w->nmeta == 0)
        return 0;
    ptxw_buf meta = {0}, rec = {0};
    uint8_t zero[8] = {0};
    int rc = 0;
    if (w->nmeta) {
        /* one record with every item: no small/large split in edits */
        uint32_t zs = 0;
        uint8_t h[13];
        if (ptxw_meta_records(w, &meta, -1, 0) || meta.n > UINT32_MAX ||
            ptxw_zip(&rec, meta.p, meta.n, w->zlevel, &zs))
            rc = ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
        h[0] = 1;
        ptxw_le32(h + 1, 8 + zs);
        ptxw_le32(h + 5, zs);
        ptxw_le32(h + 9, (uint32_t)meta.n);
        if (!rc && (ptxw_put(&w->records, h, sizeof h) || ptxw_put(&w->records, rec.p, rec.n)))
            rc = ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
    }
    free(meta.p);
    free(rec.p);
    if (!rc)
        rc = copy_original(w, err);
    if (!rc && w->pad)
        rc = ptxw_write(w, zero, (size_t)w->pad, err);
    if (!rc)
        rc = ptxw_write(w, w->records.p, w->records.n, err);
    /* editdatasize covers every record from editdatapos to the end; files
     * from before editdatapos existed are read to their end instead */
    if (!rc && w->editdatapos && w->extheadersize >= 32) {
        uint8_t sz[8];
        ptxw_le64(sz, w->filesize + (uint64_t)w->pad + w->records.n - w->editdatapos);
        if (pwrite(w->fd, sz, 8, 64 + 24) != 8)
            rc = ptxi_err(err, PTX_EIO, "%s: cannot write %s: %s", w->path, ptxw_tmp_name(w),
                          strerror(errno));
    }
    if (!rc && fchmod(w->fd, (mode_t)w->mode) != 0)
        rc = ptxi_err(err, PTX_EIO, "%s: cannot set the mode of %s: %s", w->path, ptxw_tmp_name(w),
                      strerror(errno));
    if (!rc)
        rc = ptxw_commit(w, err);
    return rc;
}
