/* ptx_write.c: writing Ptex files (format section 21).
 *
 * With the same zlib (1.2.13, level 6) the bytes are the public library's,
 * with one intended difference: the 8-byte metadata barrier is written
 * even when there is no metadata.  Readers always skip 8 bytes there
 * (section 5), so without it edits appended later would be misread
 * (section 14); with it a metadata-less file is 8 bytes longer than the
 * public library's.
 *
 * What happens when:
 *   - ptx_writer_face encodes level 0 at once (so only the compressed block
 *     is kept), and keeps the first reduction, made from a premultiplied
 *     copy when there is alpha (16), or, when the face gets no reductions,
 *     stores its average as the face's constant value (11.4).  A face whose
 *     texels are all byte-identical becomes a constant face (8.1).
 *   - close fills in unwritten faces (constant zero, res 0, no
 *     neighbours), makes every reduction level in reduction order (11.1),
 *     each face's next reduction from its current one and, after its last,
 *     its constant value from it; then the neighbourhood-constant flags
 *     (8.2); then writes the blocks in file order.  Every size is known
 *     before the first byte goes out, so the file is written front to back
 *     with no placeholders.
 * Argument errors leave the writer as it was; running out of memory while
 * encoding leaves it failed, and close reports the failure, since a face
 * silently missing from the file would be worse than no file. */
#define _GNU_SOURCE /* O_TMPFILE, Linux's */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ptx_int.h"
#include "ptx_wint.h"

#define TILE_BYTES 65536u             /* target tile size (section 10) */
#define MAX_FACE_BYTES ((size_t)1 << 30)
#define MAX_BLOCK ((1u << 30) - 1)    /* a FaceDataHeader has 30 bits of size */
#define MIN_REDUCTION_LOG2 2          /* reductions stop at a short side of 4 texels */

/* --- buffers and little-endian encoding ---------------------------------------------- */

int ptxw_put(ptxw_buf *b, const void *p, size_t n)
{
    if (n > b->cap - b->n) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap - b->n < n) {
            if (cap > SIZE_MAX / 2)
                return -1;
            cap *= 2;
        }
        uint8_t *np = realloc(b->p, cap);
        if (!np)
            return -1;
        b->p = np;
        b->cap = cap;
    }
    if (n)
        memcpy(b->p + b->n, p, n);
    b->n += n;
    return 0;
}

void ptxw_le32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> 8 * i);
}

void ptxw_le64(uint8_t *p, uint64_t v)
{
    ptxw_le32(p, (uint32_t)v);
    ptxw_le32(p + 4, (uint32_t)(v >> 32));
}

int ptxw_zip(ptxw_buf *b, const void *p, size_t n, int level, uint32_t *zipsize)
{
    size_t zn;
    uint8_t *z = ptxi_deflate(p, n, level, &zn);
    if (!z)
        return -1;
    int rc = zn > UINT32_MAX ? -1 : ptxw_put(b, z, zn);
    free(z);
    *zipsize = (uint32_t)zn;
    return rc;
}

void ptxw_encode_faceinfo(uint8_t *out, const ptx_faceinfo *f)
{
    out[0] = (uint8_t)f->ulog2;
    out[1] = (uint8_t)f->vlog2;
    out[2] = f->adjedges;
    out[3] = f->flags;
    for (int k = 0; k < 4; k++)
        ptxw_le32(out + 4 + 4 * k, (uint32_t)f->adjfaces[k]);
}

static int nomem(ptx_writer *w, ptx_err *err)
{
    return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
}

/* Running out of memory part way through a face: close must fail too. */
static int fail_nomem(ptx_writer *w, int faceid, ptx_err *err)
{
    if (!w->failed.code)
        ptxi_err(&w->failed, PTX_ENOMEM, "%s: out of memory while writing face %d", w->path,
                 faceid);
    return ptxi_err(err, PTX_ENOMEM, "%s", w->failed.msg);
}

/* --- checks ------------------------------------------------------------------------- */

int ptxw_check_face(ptx_writer *w, int faceid, const ptx_faceinfo *info, int flags,
                    ptx_faceinfo *out, ptx_err *err)
{
    if (faceid < 0 || faceid >= w->nfaces)
        return ptxi_err(err, PTX_ERANGE, "%s: face id %d is out of range (the file has %d faces)",
                        w->path, faceid, w->nfaces);
    if (!info)
        return ptxi_err(err, PTX_EINVAL, "%s: face %d: no face info given", w->path, faceid);
    int u = info->ulog2, v = info->vlog2, tri = w->meshtype == PTX_MESH_TRIANGLE;
    if (u < 0 || v < 0 || u > PTXI_MAX_LOG2 || v > PTXI_MAX_LOG2 || u + v > 28)
        return ptxi_err(err, PTX_ERANGE, "%s: face %d: resolution 2^%d x 2^%d is out of range "
                        "(sides up to 2^%d, at most 2^28 texels)", w->path, faceid, u, v,
                        PTXI_MAX_LOG2);
    if (((size_t)1 << (u + v)) * (size_t)w->pixelsize > MAX_FACE_BYTES)
        return ptxi_err(err, PTX_ERANGE, "%s: face %d: 2^%d x 2^%d texels of %d bytes are more "
                        "than the 1 GiB a face may hold", w->path, faceid, u, v, w->pixelsize);
    if (tri && u != v)
        return ptxi_err(err, PTX_EINVAL, "%s: face %d: triangle faces must be square, not "
                        "2^%d x 2^%d", w->path, faceid, u, v);
    for (int k = 0; k < (tri ? 3 : 4); k++) {
        int a = info->adjfaces[k];
        if (a < -1 || a >= w->nfaces)
            return ptxi_err(err, PTX_ERANGE, "%s: face %d: neighbour %d across edge %d does not "
                            "exist (the file has %d faces)", w->path, faceid, a, k, w->nfaces);
        if (tri && a >= 0 && ptx_adjedge(info, k) > 2)
            return ptxi_err(err, PTX_EINVAL, "%s: face %d: a triangle has no edge %d (the "
                            "neighbour's edge across edge %d)", w->path, faceid,
                            ptx_adjedge(info, k), k);
    }
    *out = *info;
    if (tri) {
        /* section 7: no caller flags on triangles, and no fourth edge */
        out->flags = 0;
        out->adjfaces[3] = -1;
        out->adjedges &= 0x3f;
    } else {
        out->flags &= PTX_FACE_SUBFACE;
    }
    out->flags |= (uint8_t)flags;
    return 0;
}

int ptxw_is_constant(const uint8_t *data, int stride, int uw, int vw, int ps)
{
    size_t row = (size_t)uw * ps;
    for (int x = 1; x < uw; x++)
        if (memcmp(data + (size_t)x * ps, data, (size_t)ps))
            return 0;
    for (int y = 1; y < vw; y++)
        if (memcmp(data + (size_t)y * stride, data, row))
            return 0;
    return 1;
}

/* --- face data blocks (section 10) ----------------------------------------------------- */

/* One zipped (half, float) or diff-zipped (integers) block of planar texels. */
static int encode_block(ptx_writer *w, const uint8_t *data, int stride, int uw, int vw,
                        ptxw_buf *out, uint32_t *fdh, ptx_err *err)
{
    int ps = w->pixelsize;
    size_t row = (size_t)uw * ps, n = row * vw;
    uint8_t *planar = malloc(n), *packed = NULL;
    const uint8_t *src = data;
    if (planar && (size_t)stride != row) {
        packed = malloc(n);
        if (packed)
            for (int y = 0; y < vw; y++)
                memcpy(packed + y * row, data + (size_t)y * stride, row);
        src = packed;
    }
    if (!planar || !src) {
        free(planar);
        return nomem(w, err);
    }
    ptxi_deinterleave(src, planar, uw * vw, w->dt, w->nchannels);
    free(packed);
    int diff = w->dt == PTX_DT_UINT8 || w->dt == PTX_DT_UINT16;
    if (diff)
        ptxi_encode_diff(planar, n, w->dt);
    uint32_t zn;
    size_t before = out->n;
    int rc = ptxw_zip(out, planar, n, w->zlevel, &zn);
    free(planar);
    if (rc)
        return nomem(w, err);
    if (zn > MAX_BLOCK) {
        out->n = before;
        return ptxi_err(err, PTX_ERANGE, "%s: a face block compresses to %u bytes, more than "
                        "the format's 2^30 - 1", w->path, zn);
    }
    *fdh = zn | (uint32_t)(diff ? PTXI_ENC_DIFFZIPPED : PTXI_ENC_ZIPPED) << 30;
    return 0;
}

static int floor_log2(uint64_t x)
{
    int n = 0;
    while (x >>= 1)
        n++;
    return n;
}

int ptxw_encode_face(ptx_writer *w, const uint8_t *data, int stride, int ulog2, int vlog2,
                     ptxw_buf *out, uint32_t *fdh, ptx_err *err)
{
    int ps = w->pixelsize;
    uint64_t bytes = ((uint64_t)1 << (ulog2 + vlog2)) * (uint64_t)ps;
    int k = floor_log2(bytes / TILE_BYTES);
    if (k == 0)
        return encode_block(w, data, stride, 1 << ulog2, 1 << vlog2, out, fdh, err);

    /* The tile shape rule: 2^k tiles wanted, split as evenly as the face allows. */
    int n = ulog2 + vlog2 - k;
    int tu = (n + 1) / 2 < ulog2 ? (n + 1) / 2 : ulog2;
    int tv = n - tu < vlog2 ? n - tu : vlog2;
    if (ulog2 - tu + vlog2 - tv > 16)
        return ptxi_err(err, PTX_ERANGE, "%s: a 2^%d x 2^%d face would need 2^%d tiles, more "
                        "than readers accept", w->path, ulog2, vlog2, ulog2 - tu + vlog2 - tv);
    int ntu = 1 << (ulog2 - tu), ntv = 1 << (vlog2 - tv), nt = ntu * ntv;
    int tw = 1 << tu, th = 1 << tv;
    uint8_t *hdr = malloc((size_t)nt * 4);
    ptxw_buf tiles = {0}, zhdr = {0};
    int rc = hdr ? 0 : nomem(w, err);
    for (int t = 0; !rc && t < nt; t++) {
        const uint8_t *p = data + (size_t)(t / ntu) * th * stride + (size_t)(t % ntu) * tw * ps;
        uint32_t h = 0;
        if (ptxw_is_constant(p, stride, tw, th, ps)) {
            h = (uint32_t)ps | (uint32_t)PTXI_ENC_CONSTANT << 30;
            rc = ptxw_put(&tiles, p, (size_t)ps) ? nomem(w, err) : 0;
        } else {
            rc = encode_block(w, p, stride, tw, th, &tiles, &h, err);
        }
        ptxw_le32(hdr + 4 * t, h);
    }
    uint32_t zn = 0;
    if (!rc && ptxw_zip(&zhdr, hdr, (size_t)nt * 4, w->zlevel, &zn))
        rc = nomem(w, err);
    uint64_t total = 6 + (uint64_t)zn + tiles.n;
    if (!rc && total > MAX_BLOCK)
        rc = ptxi_err(err, PTX_ERANGE, "%s: a tiled face compresses to %llu bytes, more than the "
                      "format's 2^30 - 1", w->path, (unsigned long long)total);
    if (!rc && (ptxw_put8(out, (uint8_t)tu) || ptxw_put8(out, (uint8_t)tv) || ptxw_put32(out, zn) ||
                ptxw_put(out, zhdr.p, zhdr.n) || ptxw_put(out, tiles.p, tiles.n)))
        rc = nomem(w, err);
    if (!rc)
        *fdh = (uint32_t)total | (uint32_t)PTXI_ENC_TILED << 30;
    free(hdr);
    free(tiles.p);
    free(zhdr.p);
    return rc;
}

/* --- opening ---------------------------------------------------------------------------- */

/* The kernel's rule for following links (fs.protected_symlinks), which
 * following them by hand would bypass: a link in a sticky world-writable
 * directory (/tmp) is followed only if it is the caller's own or that
 * directory owner's. */
/* The directory part of a path ("." for none), malloc'd. */
static char *dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    size_t n = !slash ? 1 : slash == path ? 1 : (size_t)(slash - path);
    char *dir = malloc(n + 1);
    if (!dir)
        return NULL;
    if (!slash)
        memcpy(dir, ".", 2);
    else {
        memcpy(dir, path, n);
        dir[n] = 0;
    }
    return dir;
}

static int link_is_safe(const char *link, const struct stat *lst)
{
    char *dir = dir_of(link);
    if (!dir)
        return 0;
    struct stat ds;
    int ok = stat(dir, &ds) == 0 &&
             (!((ds.st_mode & S_ISVTX) && (ds.st_mode & S_IWOTH)) || lst->st_uid == geteuid() ||
              lst->st_uid == ds.st_uid);
    free(dir);
    return ok;
}

/* The finished file is renamed over w->path, which would replace a
 * symbolic link with the file (leaving the link's target as it was) and a
 * device or FIFO with a regular file (as root, /dev/null).  So a link is
 * followed, and the file written where it points (which may not exist
 * yet), and anything else that is not a regular file is refused, before
 * a bake spends its time (a directory would fail only at the rename). */
static int final_path(ptx_writer *w, ptx_err *err)
{
    struct stat st;
    for (int hops = 0;; hops++) {
        if (lstat(w->path, &st) != 0)
            return 0; /* nothing there yet (or nothing to see: the write will say) */
        if (!S_ISLNK(st.st_mode))
            break;
        if (!link_is_safe(w->path, &st))
            return ptxi_err(err, PTX_EIO, "%s: not followed: a symbolic link of another user in a "
                            "shared (sticky, world-writable) directory", w->path);
        char *to = NULL, *next = NULL;
        size_t cap = (size_t)st.st_size + 1;
        ssize_t len = hops < 16 && (to = malloc(cap)) ? readlink(w->path, to, cap) : -1;
        if (len < 0 || (size_t)len >= cap) {
            free(to);
            return ptxi_err(err, PTX_EIO, "%s: cannot follow the symbolic link", w->path);
        }
        to[len] = 0;
        const char *slash = strrchr(w->path, '/');
        size_t keep = to[0] == '/' || !slash ? 0 : (size_t)(slash - w->path) + 1;
        next = malloc(keep + (size_t)len + 1);
        if (!next) {
            free(to);
            return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
        }
        memcpy(next, w->path, keep);
        memcpy(next + keep, to, (size_t)len + 1);
        free(to);
        free(w->path);
        w->path = next;
    }
    if (S_ISDIR(st.st_mode))
        return ptxi_err(err, PTX_EIO, "%s: cannot write it: it is a directory", w->path);
    if (!S_ISREG(st.st_mode))
        return ptxi_err(err, PTX_EIO, "%s: cannot write it: it is not a regular file (a device, "
                        "FIFO or socket), which the finished file would replace", w->path);
    return 0;
}

const char *ptx_writer_tmp_path(const ptx_writer *w) { return w->tmppath; }

const char *ptxw_tmp_name(const ptx_writer *w)
{
    return w->tmppath ? w->tmppath : "its unnamed temporary file";
}

/* Gives the temporary a name beside w->path that no one else picks (our
 * pid, this writer, a retry count): by creating it (fd < 0) or, for the
 * unnamed file open at fd, by linking it there.  The name goes to
 * w->tmppath. */
static int name_tmp(ptx_writer *w, int fd, ptx_err *err)
{
    size_t n = strlen(w->path) + 64;
    char *tmp = malloc(n), proc[64];
    if (!tmp)
        return nomem(w, err);
    snprintf(proc, sizeof proc, "/proc/self/fd/%d", fd);
    for (int attempt = 0; attempt < 100; attempt++) {
        snprintf(tmp, n, "%s.tmp%ld.%lx.%d", w->path, (long)getpid(),
                 (unsigned long)(uintptr_t)w & 0xffffffu, attempt);
        int ok = fd < 0 ? (w->fd = open(tmp, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666)) >= 0
                        : linkat(AT_FDCWD, proc, AT_FDCWD, tmp, AT_SYMLINK_FOLLOW) == 0;
        if (ok) {
            w->tmppath = tmp;
            return 0;
        }
        if (errno != EEXIST)
            break;
    }
    int e = errno;
    ptxi_err(err, PTX_EIO, "%s: cannot %s the temporary file %s: %s", w->path,
             fd < 0 ? "create" : "name", tmp, strerror(e));
    free(tmp);
    return PTX_EIO;
}

int ptxw_create_tmp(ptx_writer *w, ptx_err *err)
{
    int rc = final_path(w, err);
    if (rc)
        return rc;
#ifdef O_TMPFILE
    /* An unnamed file in the output's directory, if its file system has
     * them: if the process dies before the commit, by any means (SIGKILL,
     * the OOM killer, a crash), the kernel frees it and nothing is left
     * beside the output.  The commit names it through /proc/self/fd, so
     * that must be there too; else a named temporary, as below. */
    char *dir = dir_of(w->path), proc[64];
    int fd = dir ? open(dir, O_TMPFILE | O_RDWR | O_CLOEXEC, 0666) : -1;
    free(dir);
    if (fd >= 0) {
        struct stat st;
        snprintf(proc, sizeof proc, "/proc/self/fd/%d", fd);
        if (stat(proc, &st) == 0) {
            w->fd = fd;
            w->anon = 1;
            return 0;
        }
        close(fd);
    }
#endif
    return name_tmp(w, -1, err);
}

static int check_opts(const ptx_writer_opts *o, const char *path, ptx_err *err)
{
    if ((unsigned)o->meshtype > 1)
        return ptxi_err(err, PTX_EINVAL, "%s: bad mesh type %d", path, (int)o->meshtype);
    if ((unsigned)o->datatype > 3)
        return ptxi_err(err, PTX_EINVAL, "%s: bad data type %d", path, (int)o->datatype);
    if (o->nchannels < 1 || o->nchannels > PTXI_MAX_CHANNELS)
        return ptxi_err(err, PTX_EINVAL, "%s: %d channels (1 to %d are supported)", path,
                        o->nchannels, PTXI_MAX_CHANNELS);
    if (o->alphachan < -1 || o->alphachan >= o->nchannels)
        return ptxi_err(err, PTX_EINVAL, "%s: alpha channel %d does not exist (%d channels; -1 "
                        "for none)", path, o->alphachan, o->nchannels);
    if (o->nfaces < 1 || o->nfaces > (1 << 28))
        return ptxi_err(err, PTX_EINVAL, "%s: %d faces (1 to 2^28 are supported)", path,
                        o->nfaces);
    if ((unsigned)o->uborder > 2 || (unsigned)o->vborder > 2)
        return ptxi_err(err, PTX_EINVAL, "%s: bad border mode %d/%d", path, (int)o->uborder,
                        (int)o->vborder);
    if ((unsigned)o->edgemode > 1)
        return ptxi_err(err, PTX_EINVAL, "%s: bad edge filter mode %d", path, (int)o->edgemode);
    return 0;
}

int ptx_writer_open(const char *path, const ptx_writer_opts *opts, ptx_writer **out,
                    ptx_err *err)
{
    if (out)
        *out = NULL;
    if (!path || !*path || !opts || !out)
        return ptxi_err(err, PTX_EINVAL, "ptx_writer_open: needs a path, options and a result");
    /* the size field lets the options grow: missing fields read as 0 */
    ptx_writer_opts o;
    memset(&o, 0, sizeof o);
    memcpy(&o, opts, opts->size && opts->size < sizeof o ? opts->size : sizeof o);
    int rc = check_opts(&o, path, err);
    if (rc)
        return rc;
    ptx_writer *w = calloc(1, sizeof *w);
    if (!w)
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", path);
    w->fd = w->srcfd = -1;
    w->meshtype = o.meshtype;
    w->dt = o.datatype;
    w->nchannels = o.nchannels;
    w->alphachan = o.alphachan;
    w->nfaces = o.nfaces;
    w->mipmaps = o.mipmaps != 0;
    w->uborder = o.uborder;
    w->vborder = o.vborder;
    w->edgemode = o.edgemode;
    w->pixelsize = ptx_dtype_size(o.datatype) * o.nchannels;
    w->zlevel = 6;
    size_t nf = (size_t)o.nfaces;
    w->path = strdup(path);
    w->faces = calloc(nf, sizeof *w->faces);
    w->written = calloc(nf, 1);
    w->constdata = calloc(nf, (size_t)w->pixelsize);
    w->level0 = calloc(nf, sizeof *w->level0);
    w->fdh0 = calloc(nf, sizeof *w->fdh0);
    w->red = calloc(nf, sizeof *w->red);
    if (!w->path || !w->faces || !w->written || !w->constdata || !w->level0 || !w->fdh0 ||
        !w->red) {
        ptxw_free(w);
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", path);
    }
    rc = ptxw_create_tmp(w, err);
    if (rc) {
        ptxw_free(w);
        return rc;
    }
    *out = w;
    return 0;
}

/* --- faces ------------------------------------------------------------------------------ */

static int has_alpha(const ptx_writer *w)
{
    return w->alphachan >= 0 && w->alphachan < w->nchannels;
}

/* Section 11.4: the average, of premultiplied data, divided by alpha again. */
static void store_const(ptx_writer *w, uint8_t *dst, const uint8_t *data, int stride, int uw,
                        int vw)
{
    ptxi_average(data, stride, uw, vw, dst, w->dt, w->nchannels);
    if (has_alpha(w))
        ptxi_divalpha(dst, 1, w->dt, w->nchannels, w->alphachan);
}

static void reduce(const ptx_writer *w, const uint8_t *src, int sstride, int uw, int vw,
                   uint8_t *dst)
{
    int dstride = uw / 2 * w->pixelsize;
    if (w->meshtype == PTX_MESH_TRIANGLE)
        ptxi_reduce_tri(src, sstride, uw, vw, dst, dstride, w->dt, w->nchannels);
    else
        ptxi_reduce(src, sstride, uw, vw, dst, dstride, w->dt, w->nchannels);
}

static void drop_face(ptx_writer *w, int f)
{
    free(w->level0[f].p);
    memset(&w->level0[f], 0, sizeof w->level0[f]);
    w->fdh0[f] = 0;
    free(w->red[f]);
    w->red[f] = NULL;
}

int ptx_writer_const_face(ptx_writer *w, int faceid, const ptx_faceinfo *info, const void *pixel,
                          ptx_err *err)
{
    if (!w)
        return ptxi_err(err, PTX_EINVAL, "ptx_writer_const_face: no writer");
    if (w->failed.code)
        return ptxi_err(err, w->failed.code, "%s", w->failed.msg);
    if (!pixel)
        return ptxi_err(err, PTX_EINVAL, "%s: face %d: no value given", w->path, faceid);
    ptx_faceinfo fi;
    int rc = ptxw_check_face(w, faceid, info, PTX_FACE_CONSTANT, &fi, err);
    if (rc)
        return rc;
    if (w->edit)
        return ptxw_edit_const(w, faceid, &fi, pixel, err);
    /* written again: the last one counts, as in the public library */
    drop_face(w, faceid);
    memcpy(w->constdata + (size_t)faceid * w->pixelsize, pixel, (size_t)w->pixelsize);
    w->faces[faceid] = fi;
    w->written[faceid] = 1;
    return 0;
}

int ptx_writer_face(ptx_writer *w, int faceid, const ptx_faceinfo *info, const void *data,
                    int stride, ptx_err *err)
{
    if (!w)
        return ptxi_err(err, PTX_EINVAL, "ptx_writer_face: no writer");
    if (w->failed.code)
        return ptxi_err(err, w->failed.code, "%s", w->failed.msg);
    if (!data)
        return ptxi_err(err, PTX_EINVAL, "%s: face %d: no data given", w->path, faceid);
    ptx_faceinfo fi;
    int rc = ptxw_check_face(w, faceid, info, 0, &fi, err);
    if (rc)
        return rc;
    int ps = w->pixelsize, uw = 1 << fi.ulog2, vw = 1 << fi.vlog2;
    size_t row = (size_t)uw * ps;
    if (stride == 0)
        stride = (int)row;
    else if (stride < 0 || (size_t)stride < row)
        return ptxi_err(err, PTX_EINVAL, "%s: face %d: row stride %d is less than a row (%zu "
                        "bytes)", w->path, faceid, stride, row);
    if (ptxw_is_constant(data, stride, uw, vw, ps))
        return ptx_writer_const_face(w, faceid, info, data, err);
    if (w->edit) {
        rc = ptxw_edit_face(w, faceid, &fi, data, stride, err);
        return rc == PTX_ENOMEM ? fail_nomem(w, faceid, err) : rc;
    }

    ptxw_buf blk = {0};
    uint32_t fdh;
    rc = ptxw_encode_face(w, data, stride, fi.ulog2, fi.vlog2, &blk, &fdh, err);
    if (rc) {
        free(blk.p);
        return rc == PTX_ENOMEM ? fail_nomem(w, faceid, err) : rc;
    }
    /* reductions and averages are made from premultiplied data (16) */
    const uint8_t *src = data;
    int sstride = stride;
    uint8_t *pm = NULL, *red = NULL;
    if (has_alpha(w)) {
        pm = malloc(row * vw);
        if (!pm)
            goto oom;
        for (int y = 0; y < vw; y++)
            memcpy(pm + y * row, (const uint8_t *)data + (size_t)y * stride, row);
        ptxi_multalpha(pm, uw * vw, w->dt, w->nchannels, w->alphachan);
        src = pm;
        sstride = (int)row;
    }
    int reduces = w->mipmaps && fi.ulog2 > MIN_REDUCTION_LOG2 && fi.vlog2 > MIN_REDUCTION_LOG2;
    if (reduces) {
        red = malloc(row * vw / 4);
        if (!red)
            goto oom;
        reduce(w, src, sstride, uw, vw, red);
    }
    drop_face(w, faceid);
    if (!reduces)
        store_const(w, w->constdata + (size_t)faceid * ps, src, sstride, uw, vw);
    free(pm);
    w->level0[faceid] = blk;
    w->fdh0[faceid] = fdh;
    w->red[faceid] = red;
    w->faces[faceid] = fi;
    w->written[faceid] = 1;
    return 0;
oom:
    free(pm);
    free(blk.p);
    return fail_nomem(w, faceid, err);
}

/* --- close --------------------------------------------------------------------------------- */

static int matches(const ptx_writer *w, int f, int a)
{
    int ps = w->pixelsize;
    return (w->faces[a].flags & PTX_FACE_CONSTANT) &&
           !memcmp(w->constdata + (size_t)f * ps, w->constdata + (size_t)a * ps, (size_t)ps);
}

/* Section 8.2, step for step: the public library's walk around each
 * corner, with its two oddities (the counter-clockwise walk starts from
 * the edge the boundary's stored adjedge names, and its subface step
 * looks up the face just left). */
static int nb_constant(const ptx_writer *w, int f)
{
    const ptx_faceinfo *fs = w->faces, *F = &fs[f];
    int tri = w->meshtype == PTX_MESH_TRIANGLE, n = tri ? 3 : 4;
    for (int eid = 0; eid < n; eid++) {
        int prevsub = (F->flags & PTX_FACE_SUBFACE) != 0, prev = f;
        int a = F->adjfaces[eid], ae = ptx_adjedge(F, eid), count = 0;
        while (a != f && a >= 0 && ++count < 10) {
            const ptx_faceinfo *A = &fs[a];
            if (!matches(w, f, a))
                return 0;
            int sub = (A->flags & PTX_FACE_SUBFACE) != 0;
            if (!tri && prevsub && !sub && A->adjfaces[ae] == prev)
                break; /* a T vertex between a subface pair and a whole face */
            prevsub = sub;
            prev = a;
            ae = (ae + 1) % n;
            a = A->adjfaces[ae];
            ae = ptx_adjedge(A, ae);
        }
        if (a >= 0)
            continue;
        if (w->uborder != PTX_BORDER_CLAMP || w->vborder != PTX_BORDER_CLAMP)
            return 0;
        ae = (ae - 1 + n) % n;
        a = F->adjfaces[ae];
        ae = ptx_adjedge(F, ae);
        count = 0;
        while (a != f && a >= 0 && ++count < 10) {
            const ptx_faceinfo *A = &fs[a];
            if (!matches(w, f, a))
                return 0;
            ae = (ae - 1 + n) % n;
            a = A->adjfaces[ae];
            ae = ptx_adjedge(A, ae);
            int sub = (A->flags & PTX_FACE_SUBFACE) != 0;
            if (sub && !prevsub) {
                ae = (ae + 3) % 4;
                a = A->adjfaces[ae];
                ae = (ptx_adjedge(A, ae) + 3) % 4;
            }
            prevsub = sub;
        }
    }
    return 1;
}

typedef struct level {
    int nfaces;
    uint32_t *fdh;          /* levels >= 1; level 0 uses the writer's fdh0 */
    ptxw_buf data;          /* levels >= 1: the face blocks, back to back */
    ptxw_buf hdr;           /* zlib of the face headers */
    uint32_t hzip;
    uint64_t size;          /* header block plus face blocks */
} level;

static int short_side(const ptx_faceinfo *f)
{
    if (f->flags & PTX_FACE_CONSTANT)
        return 1;
    return f->ulog2 < f->vlog2 ? f->ulog2 : f->vlog2;
}

/* Section 11.1: level i holds the faces of short side >= i + 2, which is
 * a prefix of the reduction order.  Returns the number of levels. */
static int plan_levels(const ptx_writer *w, level *lv, const uint32_t *order)
{
    int nf = w->nfaces, top = short_side(&w->faces[order[0]]);
    int nlevels = w->mipmaps && top > MIN_REDUCTION_LOG2 ? top - MIN_REDUCTION_LOG2 + 1 : 1;
    lv[0].nfaces = nf;
    for (int i = 1; i < nlevels; i++)
        for (int r = 0; r < nf && short_side(&w->faces[order[r]]) >= i + 2; r++)
            lv[i].nfaces = r + 1;
    return nlevels;
}

/* Section 21.3: every reduction level, each face's next reduction made
 * from its current one, and after its last its constant value (11.4). */
static int make_levels(ptx_writer *w, level *lv, int nlevels, const uint32_t *order, ptx_err *err)
{
    int ps = w->pixelsize;
    for (int i = 1; i < nlevels; i++) {
        int next = i + 1 < nlevels ? lv[i + 1].nfaces : 0;
        lv[i].fdh = malloc((size_t)lv[i].nfaces * 4);
        if (!lv[i].fdh)
            return nomem(w, err);
        for (int r = 0; r < lv[i].nfaces; r++) {
            int f = (int)order[r];
            int u = w->faces[f].ulog2 - i, v = w->faces[f].vlog2 - i;
            int uw = 1 << u, vw = 1 << v, stride = uw * ps;
            int rc = ptxw_encode_face(w, w->red[f], stride, u, v, &lv[i].data, &lv[i].fdh[r], err);
            if (rc)
                return rc;
            if (r < next) {
                uint8_t *nr = malloc((size_t)stride * vw / 4);
                if (!nr)
                    return nomem(w, err);
                reduce(w, w->red[f], stride, uw, vw, nr);
                free(w->red[f]);
                w->red[f] = nr;
            } else {
                store_const(w, w->constdata + (size_t)f * ps, w->red[f], stride, uw, vw);
                free(w->red[f]);
                w->red[f] = NULL;
            }
        }
    }
    return 0;
}

/* Each level's zlib'd face headers, its size, and the level-info table. */
static int encode_level_table(ptx_writer *w, level *lv, int nlevels, ptxw_buf *out)
{
    uint8_t *words = malloc((size_t)w->nfaces * 4);
    int rc = words ? 0 : -1;
    for (int i = 0; !rc && i < nlevels; i++) {
        const uint32_t *fdh = i == 0 ? w->fdh0 : lv[i].fdh;
        for (int r = 0; r < lv[i].nfaces; r++)
            ptxw_le32(words + 4 * r, fdh[r]);
        rc = ptxw_zip(&lv[i].hdr, words, (size_t)lv[i].nfaces * 4, w->zlevel, &lv[i].hzip);
        lv[i].size = lv[i].hzip + lv[i].data.n;
        for (int f = 0; i == 0 && f < w->nfaces; f++)
            lv[i].size += w->level0[f].n;
        uint8_t li[16];
        ptxw_le64(li, lv[i].size);
        ptxw_le32(li + 8, lv[i].hzip);
        ptxw_le32(li + 12, (uint32_t)lv[i].nfaces);
        rc = rc || ptxw_put(out, li, 16);
    }
    free(words);
    return rc;
}

typedef struct sizes {
    uint32_t fizip, cdzip, mzip, mmem, lzip, lmem;
    uint64_t leveldata, ldata, total;
} sizes;

/* Sections 3 and 4: the header and the extended header. */
static void encode_header(const ptx_writer *w, int nlevels, const sizes *s, uint8_t h[104])
{
    memset(h, 0, 104);
    ptxw_le32(h, 0x78657450);
    ptxw_le32(h + 4, 1);
    ptxw_le32(h + 8, (uint32_t)w->meshtype);
    ptxw_le32(h + 12, (uint32_t)w->dt);
    ptxw_le32(h + 16, (uint32_t)w->alphachan);
    h[20] = (uint8_t)w->nchannels;
    h[21] = (uint8_t)(w->nchannels >> 8);
    h[22] = (uint8_t)nlevels;
    ptxw_le32(h + 24, (uint32_t)w->nfaces);
    ptxw_le32(h + 28, 40);
    ptxw_le32(h + 32, s->fizip);
    ptxw_le32(h + 36, s->cdzip);
    ptxw_le32(h + 40, 16u * (uint32_t)nlevels);
    ptxw_le32(h + 44, 4); /* minor version */
    ptxw_le64(h + 48, s->leveldata);
    ptxw_le32(h + 56, s->mzip);
    ptxw_le32(h + 60, s->mmem);
    h[64] = (uint8_t)w->uborder;
    h[68] = (uint8_t)w->vborder;
    h[70] = (uint8_t)w->edgemode;
    ptxw_le32(h + 72, s->lzip);
    ptxw_le32(h + 76, s->lmem);
    ptxw_le64(h + 80, s->ldata);
    /* editdatasize 0; editdatapos: the end of the file */
    ptxw_le64(h + 96, s->total);
}

static int close_main(ptx_writer *w, ptx_err *err)
{
    int nf = w->nfaces, rc = 0;
    for (int f = 0; f < nf; f++)
        if (!w->written[f]) /* constant zero (constdata is zeroed), res 0, no neighbours */
            w->faces[f] = (ptx_faceinfo){0, 0, 0, PTX_FACE_CONSTANT, {-1, -1, -1, -1}};

    level lv[PTXI_MAX_LOG2 + 1];
    memset(lv, 0, sizeof lv);
    uint32_t *rfaceid = malloc((size_t)nf * 4), *order = malloc((size_t)nf * 4);
    uint8_t *fi = malloc((size_t)nf * 20);
    if (!rfaceid || !order || !fi)
        rc = nomem(w, err);
    int nlevels = 1;
    if (!rc) {
        ptxi_rfaceids(w->faces, nf, rfaceid, order);
        nlevels = plan_levels(w, lv, order);
        rc = make_levels(w, lv, nlevels, order, err);
    }
    for (int f = 0; !rc && f < nf; f++)
        if ((w->faces[f].flags & PTX_FACE_CONSTANT) && nb_constant(w, f))
            w->faces[f].flags |= PTX_FACE_NBCONSTANT;

    /* face infos, constants and the level table (head), and the metadata
     * section: then every size is known */
    ptxw_buf head = {0}, meta = {0};
    sizes s;
    memset(&s, 0, sizeof s);
    for (int f = 0; !rc && f < nf; f++)
        ptxw_encode_faceinfo(fi + (size_t)f * 20, &w->faces[f]);
    if (!rc && (ptxw_zip(&head, fi, (size_t)nf * 20, w->zlevel, &s.fizip) ||
                ptxw_zip(&head, w->constdata, (size_t)nf * w->pixelsize, w->zlevel, &s.cdzip) ||
                encode_level_table(w, lv, nlevels, &head) ||
                ptxw_encode_meta(w, &meta, &s.mzip, &s.mmem, &s.lzip, &s.lmem, &s.ldata)))
        rc = nomem(w, err);
    for (int i = 0; i < nlevels; i++)
        s.leveldata += lv[i].size;
    s.total = 104 + head.n + s.leveldata + meta.n;

    uint8_t h[104];
    encode_header(w, nlevels, &s, h);
    if (!rc)
        rc = ptxw_write(w, h, sizeof h, err);
    if (!rc)
        rc = ptxw_write(w, head.p, head.n, err);
    for (int i = 0; !rc && i < nlevels; i++) {
        rc = ptxw_write(w, lv[i].hdr.p, lv[i].hdr.n, err);
        for (int f = 0; !rc && i == 0 && f < nf; f++)
            rc = ptxw_write(w, w->level0[f].p, w->level0[f].n, err);
        if (!rc)
            rc = ptxw_write(w, lv[i].data.p, lv[i].data.n, err);
    }
    if (!rc)
        rc = ptxw_write(w, meta.p, meta.n, err);
    if (!rc)
        rc = ptxw_commit(w, err);
    for (int i = 0; i <= PTXI_MAX_LOG2; i++) {
        free(lv[i].fdh);
        free(lv[i].data.p);
        free(lv[i].hdr.p);
    }
    free(head.p);
    free(meta.p);
    free(fi);
    free(rfaceid);
    free(order);
    return rc;
}

/* --- file handling and teardown -------------------------------------------------------------- */

int ptxw_write(ptx_writer *w, const void *p, size_t n, ptx_err *err)
{
    const uint8_t *b = p;
    while (n) {
        ssize_t k = write(w->fd, b, n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return ptxi_err(err, PTX_EIO, "%s: cannot write %s: %s", w->path, ptxw_tmp_name(w),
                            k < 0 ? strerror(errno) : "no space written");
        b += k;
        n -= (size_t)k;
    }
    return 0;
}

int ptxw_commit(ptx_writer *w, ptx_err *err)
{
    int rc = 0;
    /* the data must be on disk before the name points at it */
    if (fsync(w->fd) != 0)
        rc = ptxi_err(err, PTX_EIO, "%s: cannot sync %s: %s", w->path, ptxw_tmp_name(w),
                      strerror(errno));
    /* An unnamed temporary is linked in at the output's name when nothing
     * is there, so no moment exists when a kill could leave a temporary;
     * else it gets a temporary name and is renamed over the old file, as
     * a named one is: the rename is what replaces an old file whole. */
    int placed = 0;
    if (!rc && w->anon) {
        char proc[64];
        snprintf(proc, sizeof proc, "/proc/self/fd/%d", w->fd);
        placed = linkat(AT_FDCWD, proc, AT_FDCWD, w->path, AT_SYMLINK_FOLLOW) == 0;
        if (!placed)
            rc = name_tmp(w, w->fd, err);
    }
    if (close(w->fd) != 0 && !rc)
        rc = ptxi_err(err, PTX_EIO, "%s: cannot close %s: %s", w->path, ptxw_tmp_name(w),
                      strerror(errno));
    w->fd = -1;
    if (placed)
        return rc;
    if (!rc && rename(w->tmppath, w->path) != 0)
        rc = ptxi_err(err, PTX_EIO, "%s: cannot rename %s into place: %s", w->path, w->tmppath,
                      strerror(errno));
    if (!rc) {
        free(w->tmppath);
        w->tmppath = NULL;
    }
    return rc;
}

void ptxw_free(ptx_writer *w)
{
    if (!w)
        return;
    if (w->fd >= 0)
        close(w->fd);
    if (w->srcfd >= 0)
        close(w->srcfd);
    if (w->tmppath)
        unlink(w->tmppath);
    free(w->tmppath);
    if (w->level0)
        for (int f = 0; f < w->nfaces; f++)
            free(w->level0[f].p);
    if (w->red)
        for (int f = 0; f < w->nfaces; f++)
            free(w->red[f]);
    for (int i = 0; i < w->nmeta; i++) {
        free(w->meta[i].key);
        free(w->meta[i].data);
    }
    free(w->meta);
    free(w->records.p);
    free(w->level0);
    free(w->red);
    free(w->fdh0);
    free(w->constdata);
    free(w->written);
    free(w->faces);
    free(w->path);
    free(w);
}

int ptx_writer_close(ptx_writer *w, ptx_err *err)
{
    if (!w)
        return ptxi_err(err, PTX_EINVAL, "ptx_writer_close: no writer");
    int rc;
    if (w->failed.code)
        rc = ptxi_err(err, w->failed.code, "%s", w->failed.msg);
    else
        rc = w->edit ? ptxw_edit_close(w, err) : close_main(w, err);
    ptxw_free(w);
    return rc;
}

void ptx_writer_abort(ptx_writer *w) { ptxw_free(w); }
