/* ptx_read.c: opening Ptex files and decoding their blocks.
 *
 * Opening reads the 64-byte header, the extended header (any size: older
 * files have 0 or 24 bytes of it), the face table, the constant block, the
 * level table and the edit records; nothing else.  Level face headers,
 * face data and metadata are read on first use.  Every size and offset is
 * checked against the file size and against what zlib can possibly inflate
 * before anything is allocated, so a damaged or hostile file gives an
 * error, never a crash or a huge allocation.  Block positions are found by
 * summing sizes, as the public library does (format section 5). */
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ptx_int.h"

static uint16_t rd16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t rd64(const uint8_t *p) { return rd32(p) | (uint64_t)rd32(p + 4) << 32; }

static void decode_faceinfo(const uint8_t *p, ptx_faceinfo *f)
{
    f->ulog2 = (int8_t)p[0];
    f->vlog2 = (int8_t)p[1];
    f->adjedges = p[2];
    f->flags = p[3];
    for (int k = 0; k < 4; k++)
        f->adjfaces[k] = (int32_t)rd32(p + 4 + 4 * k);
}

/* A face of a plausible size, with neighbours that exist. */
static int check_face(ptx_texture *t, int id, ptx_faceinfo *f, ptx_err *err)
{
    if (f->ulog2 < 0 || f->vlog2 < 0 || f->ulog2 > PTXI_MAX_LOG2 || f->vlog2 > PTXI_MAX_LOG2 ||
        f->ulog2 + f->vlog2 > 28)
        return ptxi_err(err, PTX_EFORMAT, "%s: face %d has an impossible resolution 2^%d x 2^%d",
                        t->path, id, f->ulog2, f->vlog2);
    /* Triangle texels are a square array (section 12); the triangle
     * reduction reads it as one and would run past a shorter face. */
    if (t->info.meshtype == PTX_MESH_TRIANGLE && f->ulog2 != f->vlog2)
        return ptxi_err(err, PTX_EFORMAT, "%s: triangle face %d is not square (2^%d x 2^%d)",
                        t->path, id, f->ulog2, f->vlog2);
    for (int k = 0; k < 4; k++)
        if (f->adjfaces[k] < -1 || f->adjfaces[k] >= t->info.nfaces) {
            /* a neighbour that does not exist: a border, said once a file */
            if (t->bad_adjacent++ == 0) {
                atomic_fetch_add(&t->damage, 1);
                ptxi_warn(t->cache, "%s: face %d's neighbour across edge %d is face %d, which "
                          "does not exist (the file has %d); such edges are read as borders",
                          t->path, id, k, (int)f->adjfaces[k], t->info.nfaces);
            }
            f->adjfaces[k] = -1;
        }
    if (t->info.meshtype == PTX_MESH_TRIANGLE)
        f->adjfaces[3] = -1;
    return 0;
}

static int read_header(ptx_texture *t, ptx_err *err)
{
    uint8_t h[64], x[40];
    memset(x, 0, sizeof x);
    if (t->filesize < 64)
        return ptxi_err(err, PTX_EFORMAT, "%s: too short to be a Ptex file (%llu bytes)", t->path,
                        (unsigned long long)t->filesize);
    int rc = ptxi_pread(t, 0, h, 64, err);
    if (rc)
        return rc;
    if (rd32(h) != 0x78657450)
        return ptxi_err(err, PTX_EFORMAT, "%s: not a Ptex file (bad magic)", t->path);
    ptx_info *in = &t->info;
    in->version = (int)rd32(h + 4);
    if (in->version != 1)
        return ptxi_err(err, PTX_EFORMAT, "%s: Ptex format version %d is not supported (only 1)",
                        t->path, in->version);
    uint32_t meshtype = rd32(h + 8), datatype = rd32(h + 12);
    if (meshtype > 1)
        return ptxi_err(err, PTX_EFORMAT, "%s: bad mesh type %u", t->path, meshtype);
    if (datatype > 3)
        return ptxi_err(err, PTX_EFORMAT, "%s: bad data type %u", t->path, datatype);
    in->meshtype = (ptx_meshtype)meshtype;
    in->datatype = (ptx_dtype)datatype;
    in->alphachan = (int32_t)rd32(h + 16);
    in->nchannels = rd16(h + 20);
    in->nlevels = rd16(h + 22);
    uint32_t nfaces = rd32(h + 24);
    uint32_t extsize = rd32(h + 28);
    t->faceinfosize = rd32(h + 32);
    t->constdatasize = rd32(h + 36);
    t->levelinfosize = rd32(h + 40);
    in->minorversion = (int)rd32(h + 44);
    t->leveldatasize = rd64(h + 48);
    t->metazip = rd32(h + 56);
    t->metamem = rd32(h + 60);
    if (in->nchannels < 1 || in->nchannels > PTXI_MAX_CHANNELS)
        return ptxi_err(err, PTX_EFORMAT, "%s: bad channel count %d", t->path, in->nchannels);
    if (in->nlevels < 1 || in->nlevels > PTXI_MAX_LOG2 + 1)
        return ptxi_err(err, PTX_EFORMAT, "%s: bad level count %d", t->path, in->nlevels);
    if (t->levelinfosize != 16u * (uint32_t)in->nlevels)
        return ptxi_err(err, PTX_EFORMAT, "%s: level table size %u does not match %d levels",
                        t->path, t->levelinfosize, in->nlevels);
    if (extsize > t->filesize)
        return ptxi_err(err, PTX_EFORMAT, "%s: bad extended header size %u", t->path, extsize);
    if (nfaces == 0 || (uint64_t)nfaces * 20 > (uint64_t)t->faceinfosize * PTXI_ZLIB_RATIO + 64 ||
        nfaces > (1u << 28))
        return ptxi_err(err, PTX_EFORMAT, "%s: face count %u does not fit a %u-byte face table",
                        t->path, nfaces, t->faceinfosize);
    in->nfaces = (int)nfaces;
    t->pixelsize = ptx_dtype_size(in->datatype) * in->nchannels;
    if (extsize) {
        rc = ptxi_pread(t, 64, x, extsize < 40 ? extsize : 40, err);
        if (rc)
            return rc;
    }
    in->uborder = (ptx_border)rd16(x);
    in->vborder = (ptx_border)rd16(x + 4);
    in->edgemode = (ptx_edgemode)rd16(x + 6);
    if ((unsigned)in->uborder > 2 || (unsigned)in->vborder > 2)
        return ptxi_err(err, PTX_EFORMAT, "%s: bad border mode %d/%d", t->path, in->uborder,
                        in->vborder);
    if ((unsigned)in->edgemode > 1)
        in->edgemode = PTX_EDGE_NONE;
    t->lmdheaderzip = rd32(x + 8);
    t->lmdheadermem = rd32(x + 12);
    t->lmddatasize = rd64(x + 16);
    t->editdatasize = rd64(x + 24);
    t->editdatapos = rd64(x + 32);
    in->has_mipmaps = in->nlevels > 1;

    /* Section 5: positions by summing sizes (the barrier is always skipped). */
    uint64_t pos = 64 + (uint64_t)extsize;
    t->pos_faceinfo = pos;
    pos += t->faceinfosize;
    t->pos_const = pos;
    pos += t->constdatasize;
    t->pos_levelinfo = pos;
    pos += t->levelinfosize;
    t->pos_leveldata = pos;
    if (t->leveldatasize > t->filesize)
        return ptxi_err(err, PTX_EFORMAT, "%s: the header's level data size, %llu bytes, is "
                        "more than the whole file (%llu bytes): truncated or damaged", t->path,
                        (unsigned long long)t->leveldatasize, (unsigned long long)t->filesize);
    pos += t->leveldatasize;
    t->pos_meta = pos;
    pos += t->metazip;
    pos += 8;
    t->pos_lmdheader = pos;
    pos += t->lmdheaderzip;
    t->pos_lmddata = pos;
    if (t->lmddatasize > t->filesize)
        return ptxi_err(err, PTX_EFORMAT, "%s: the header's large metadata size, %llu bytes, is "
                        "more than the whole file (%llu bytes): truncated or damaged", t->path,
                        (unsigned long long)t->lmddatasize, (unsigned long long)t->filesize);
    pos += t->lmddatasize;
    t->pos_edits = pos > t->editdatapos ? pos : t->editdatapos;
    if (t->pos_leveldata > t->filesize)
        return ptxi_err(err, PTX_EFORMAT, "%s: truncated (the header describes %llu bytes before "
                        "the face data, the file has %llu)", t->path,
                        (unsigned long long)t->pos_leveldata, (unsigned long long)t->filesize);
    return 0;
}

static int read_tables(ptx_texture *t, ptx_err *err)
{
    int nf = t->info.nfaces, ps = t->pixelsize;
    size_t fisize = (size_t)nf * 20;
    uint8_t *raw = malloc(fisize);
    t->faces = calloc((size_t)nf, sizeof *t->faces);
    t->rfaceid = malloc((size_t)nf * sizeof *t->rfaceid);
    t->edit_of = malloc((size_t)nf * sizeof *t->edit_of);
    t->facedata = calloc((size_t)nf, sizeof *t->facedata);
    t->native = calloc((size_t)nf, sizeof *t->native);
    t->warned = calloc((size_t)nf, sizeof *t->warned);
    t->levels = calloc((size_t)t->info.nlevels, sizeof *t->levels);
    if ((uint64_t)nf * ps > (uint64_t)t->constdatasize * PTXI_ZLIB_RATIO + 64) {
        free(raw);
        return ptxi_err(err, PTX_EFORMAT, "%s: constant block of %u bytes cannot hold %d faces",
                        t->path, t->constdatasize, nf);
    }
    t->constdata = malloc((size_t)nf * ps);
    if (!raw || !t->faces || !t->rfaceid || !t->edit_of || !t->facedata || !t->native ||
        !t->warned || !t->levels || !t->constdata) {
        free(raw);
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory for %d faces", t->path, nf);
    }
    int rc = ptxi_read_zip(t, t->pos_faceinfo, t->faceinfosize, raw, fisize, err);
    if (!rc)
        for (int i = 0; i < nf && !rc; i++) {
            decode_faceinfo(raw + 20 * i, &t->faces[i]);
            t->faces[i].flags &= (uint8_t)~PTX_FACE_HASEDITS; /* only edits set it */
            rc = check_face(t, i, &t->faces[i], err);
        }
    free(raw);
    if (rc)
        return rc;
    for (int i = 0; i < nf; i++)
        t->edit_of[i] = -1;
    ptxi_rfaceids(t->faces, nf, t->rfaceid, NULL);
    rc = ptxi_read_zip(t, t->pos_const, t->constdatasize, t->constdata, (size_t)nf * ps, err);
    if (rc)
        return rc;
    if (t->cache->opts.premultiply)
        ptxi_multalpha(t->constdata, nf, t->info.datatype, t->info.nchannels, t->info.alphachan);

    uint8_t li[16 * (PTXI_MAX_LOG2 + 1)];
    rc = ptxi_pread(t, t->pos_levelinfo, li, t->levelinfosize, err);
    if (rc)
        return rc;
    uint64_t pos = t->pos_leveldata, total = 0;
    for (int l = 0; l < t->info.nlevels; l++) {
        ptxi_level *lv = &t->levels[l];
        lv->datasize = rd64(li + 16 * l);
        lv->headersize = rd32(li + 16 * l + 8);
        lv->nfaces = rd32(li + 16 * l + 12);
        lv->pos = pos;
        if (lv->datasize > t->leveldatasize - total || lv->headersize > lv->datasize ||
            lv->nfaces > (uint32_t)nf || (l == 0 && lv->nfaces != (uint32_t)nf))
            return ptxi_err(err, PTX_EFORMAT, "%s: level %d of the level table (at offset %llu) "
                            "is inconsistent: %llu bytes of data with a %u-byte header for %u "
                            "faces, where the header gives %llu bytes of level data and %d faces",
                            t->path, l, (unsigned long long)(t->pos_levelinfo + 16 * (uint64_t)l),
                            (unsigned long long)lv->datasize, lv->headersize, lv->nfaces,
                            (unsigned long long)t->leveldatasize, nf);
        pos += lv->datasize;
        total += lv->datasize;
    }
    return 0;
}

/* Section 14: face and metadata edit records appended by incremental saves. */
static int read_edits(ptx_texture *t, ptx_err *err)
{
    uint64_t pos = t->pos_edits;
    uint64_t end = t->editdatapos > 0 ? pos + t->editdatasize : t->filesize;
    if (end > t->filesize)
        end = t->filesize;
    int ps = t->pixelsize;
    while (pos + 5 <= end) {
        uint8_t h[5];
        if (ptxi_pread(t, pos, h, 5, NULL) != 0)
            break;
        uint32_t size = rd32(h + 1);
        if (size == 0)
            break;
        t->info.has_edits = 1;
        uint64_t body = pos + 5;
        if (size > end - body)
            break; /* a record cut short: the rest is lost, as in the reference */
        if (h[0] == 0) {
            uint8_t r[28];
            if (size < 28u + (uint32_t)ps || ptxi_pread(t, body, r, 28, err))
                break;
            uint32_t faceid = rd32(r);
            if (faceid >= (uint32_t)t->info.nfaces)
                break;
            ptx_faceinfo fi;
            decode_faceinfo(r + 4, &fi);
            if (check_face(t, (int)faceid, &fi, err) != 0)
                return PTX_EFORMAT;
            fi.flags |= PTX_FACE_HASEDITS;
            t->faces[faceid] = fi;
            uint8_t *cd = t->constdata + (size_t)faceid * ps;
            if (ptxi_pread(t, body + 28, cd, (size_t)ps, err))
                return PTX_EFORMAT;
            if (t->cache->opts.premultiply)
                ptxi_multalpha(cd, 1, t->info.datatype, t->info.nchannels, t->info.alphachan);
            if (!(fi.flags & PTX_FACE_CONSTANT)) {
                ptxi_edit *ne = realloc(t->edits, (size_t)(t->nedits + 1) * sizeof *ne);
                if (!ne)
                    return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
                t->edits = ne;
                ne[t->nedits].datapos = body + 28 + (uint64_t)ps;
                ne[t->nedits].fdh = rd32(r + 24);
                t->edit_of[faceid] = t->nedits++;
            } else {
                t->edit_of[faceid] = -1;
            }
        } else if (h[0] == 1) {
            uint8_t r[8];
            if (size < 8 || ptxi_pread(t, body, r, 8, err))
                break;
            uint32_t zip = rd32(r), mem = rd32(r + 4);
            if (zip > size - 8 || (uint64_t)mem > (uint64_t)zip * PTXI_ZLIB_RATIO + 64)
                break;
            uint8_t *nm = realloc(t->editmeta, t->editmeta_len + mem + 4);
            if (!nm)
                return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
            t->editmeta = nm;
            /* kept as length-prefixed blocks, parsed with the rest of the metadata */
            nm[t->editmeta_len] = (uint8_t)mem;
            nm[t->editmeta_len + 1] = (uint8_t)(mem >> 8);
            nm[t->editmeta_len + 2] = (uint8_t)(mem >> 16);
            nm[t->editmeta_len + 3] = (uint8_t)(mem >> 24);
            if (ptxi_read_zip(t, body + 8, zip, nm + t->editmeta_len + 4, mem, NULL) != 0)
                break;
            t->editmeta_len += mem + 4;
        }
        pos = body + size;
    }
    return 0;
}

int ptxi_open(ptx_cache *c, ptx_texture *t, ptx_err *err)
{
    t->cache = c;
    t->fd = -1;
    pthread_mutex_init(&t->io_mu, NULL);
    pthread_mutex_init(&t->meta_mu, NULL);
    /* O_NONBLOCK: opening a FIFO would otherwise wait for a writer, before
     * fstat could refuse it (on a regular file the flag changes nothing) */
    int fd = open(t->path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0)
        return ptxi_err(err, PTX_EIO, "%s: cannot open: %s", t->path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return ptxi_err(err, PTX_EIO, "%s: not a regular file", t->path);
    }
    t->filesize = (uint64_t)st.st_size;
    ptxi_add_fd(c, t, fd); /* within the open-file limit */
    atomic_fetch_add(&c->files_opened, 1);
    pthread_mutex_lock(&t->io_mu);
    int rc = read_header(t, err);
    if (!rc)
        rc = read_tables(t, err);
    if (!rc)
        rc = read_edits(t, err);
    pthread_mutex_unlock(&t->io_mu);
    return rc;
}

void ptxi_texture_free(ptx_texture *t)
{
    if (t->facedata)
        for (int i = 0; i < t->info.nfaces; i++) {
            ptxi_fslots *sl = atomic_load(&t->facedata[i]);
            if (!sl)
                continue;
            for (int k = 0; k < sl->nu * sl->nv + 2; k++)
                ptxi_fd_free(atomic_load(&sl->slot[k]));
            free(sl);
        }
    if (t->levels)
        for (int l = 0; l < t->info.nlevels; l++) {
            free(atomic_load(&t->levels[l].fdh));
            free(t->levels[l].offsets);
        }
    for (int k = 0; k < t->nmeta; k++) {
        free(t->meta[k].key);
        free(t->meta[k].data);
    }
    free(t->meta);
    free(t->levels);
    free(t->faces);
    free(t->constdata);
    free(t->rfaceid);
    free(t->edit_of);
    free(t->edits);
    free(t->editmeta);
    free((void *)t->facedata);
    free((void *)t->native);
    free((void *)t->warned);
    free(t->path);
    pthread_mutex_destroy(&t->io_mu);
    pthread_mutex_destroy(&t->meta_mu);
    free(t);
}

/* --- level headers and face blocks ---------------------------------------------------- */

/* Loads the face headers of a level (I/O mutex held). */
static int load_level(ptx_texture *t, int l, ptx_err *err)
{
    ptxi_level *lv = &t->levels[l];
    if (atomic_load(&lv->fdh))
        return 0;
    uint32_t n = lv->nfaces;
    uint32_t *fdh = malloc((size_t)(n ? n : 1) * 4);
    uint64_t *off = malloc((size_t)(n ? n : 1) * 8);
    if (!fdh || !off) {
        free(fdh);
        free(off);
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
    }
    uint8_t *raw = malloc((size_t)(n ? n : 1) * 4);
    int rc = raw ? ptxi_read_zip(t, lv->pos, lv->headersize, raw, (size_t)n * 4, err)
                 : ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
    uint64_t pos = lv->pos + lv->headersize, end = lv->pos + lv->datasize;
    for (uint32_t i = 0; !rc && i < n; i++) {
        fdh[i] = rd32(raw + 4 * i);
        off[i] = pos;
        pos += fdh[i] & 0x3fffffff;
        if (pos > end)
            rc = ptxi_err(err, PTX_EFORMAT, "%s: level %d face blocks overrun the level", t->path, l);
    }
    free(raw);
    if (rc) {
        free(fdh);
        free(off);
        return rc;
    }
    if (l == 0)
        for (int f = 0; f < t->info.nfaces; f++)
            if (t->edit_of[f] >= 0) {
                fdh[f] = t->edits[t->edit_of[f]].fdh;
                off[f] = t->edits[t->edit_of[f]].datapos;
            }
    lv->offsets = off;
    atomic_store(&lv->fdh, fdh);
    return 0;
}

/* Decodes one block (a face or a tile) of resolution ulog2 x vlog2. */
static ptxi_fdata *decode_block(ptx_texture *t, uint64_t pos, uint32_t fdh, int ulog2, int vlog2,
                                int premult, int allow_tiles, ptx_err *err)
{
    int ps = t->pixelsize, nch = t->info.nchannels;
    ptx_dtype dt = t->info.datatype;
    uint32_t size = fdh & 0x3fffffff;
    int enc = (int)(fdh >> 30);
    size_t npix = ((size_t)1 << ulog2) * ((size_t)1 << vlog2);
    if (enc == PTXI_ENC_CONSTANT) {
        ptxi_fdata *fd = ptxi_fd_const(ps, NULL);
        if (!fd) {
            ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
            return NULL;
        }
        if (ptxi_pread(t, pos, fd->data, (size_t)ps, err)) {
            ptxi_fd_free(fd);
            return NULL;
        }
        if (premult)
            ptxi_multalpha(fd->data, 1, dt, nch, t->info.alphachan);
        return fd;
    }
    if (enc == PTXI_ENC_TILED) {
        uint8_t h[6];
        if (!allow_tiles || size < 6) {
            ptxi_err(err, PTX_EFORMAT, "%s: bad tiled block at offset %llu", t->path,
                     (unsigned long long)pos);
            return NULL;
        }
        if (ptxi_pread(t, pos, h, 6, err))
            return NULL;
        int tu = (int8_t)h[0], tv = (int8_t)h[1];
        uint32_t ths = rd32(h + 2);
        if (tu < 0 || tv < 0 || tu > ulog2 || tv > vlog2 || ulog2 - tu + vlog2 - tv > 16 ||
            ths > size - 6) {
            ptxi_err(err, PTX_EFORMAT, "%s: bad tile layout at offset %llu", t->path,
                     (unsigned long long)pos);
            return NULL;
        }
        ptxi_fdata *fd = ptxi_fd_tiled(ulog2, vlog2, tu, tv, ps);
        int nt = fd ? fd->ntu * fd->ntv : 0;
        uint8_t *raw = fd ? malloc((size_t)nt * 4) : NULL;
        if (!raw || ptxi_read_zip(t, pos + 6, ths, raw, (size_t)nt * 4, err)) {
            if (!raw)
                ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
            free(raw);
            ptxi_fd_free(fd);
            return NULL;
        }
        uint64_t tpos = pos + 6 + ths, end = pos + size;
        for (int i = 0; i < nt; i++) {
            uint32_t th = rd32(raw + 4 * i);
            uint32_t tsize = th & 0x3fffffff;
            if (tsize > end - tpos) {
                ptxi_err(err, PTX_EFORMAT, "%s: tile %d overruns its face block", t->path, i);
                goto tile_fail;
            }
            ptxi_fdata *tile = decode_block(t, tpos, th, tu, tv, premult, 0, err);
            if (!tile)
                goto tile_fail;
            int is_const = tile->kind == PTXI_FD_CONST;
            int bad = ptxi_fd_set_tile(fd, i, is_const, tile->data, ps);
            ptxi_fd_free(tile);
            if (bad) {
                ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
                goto tile_fail;
            }
            tpos += tsize;
        }
        free(raw);
        return fd;
    tile_fail:
        free(raw);
        ptxi_fd_free(fd);
        return NULL;
    }
    /* zipped, diff-zipped: planar texels */
    size_t nbytes = npix * (size_t)ps;
    if (pos > t->filesize || size > t->filesize - pos) {
        /* edit records' sizes are not bounded by a level: check before allocating */
        ptxi_err(err, PTX_EFORMAT, "%s: a %u-byte block at offset %llu lies past the end of the "
                 "file", t->path, size, (unsigned long long)pos);
        return NULL;
    }
    if (nbytes > (size_t)size * PTXI_ZLIB_RATIO + 64) {
        ptxi_err(err, PTX_EFORMAT, "%s: a %u-byte block at offset %llu cannot hold a 2^%d x 2^%d "
                 "face", t->path, size, (unsigned long long)pos, ulog2, vlog2);
        return NULL;
    }
    uint8_t *planar = malloc(nbytes);
    ptxi_fdata *fd = ptxi_fd_packed(ulog2, vlog2, ps);
    if (!planar || !fd) {
        free(planar);
        ptxi_fd_free(fd);
        ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
        return NULL;
    }
    if (ptxi_read_zip(t, pos, size, planar, nbytes, err)) {
        free(planar);
        ptxi_fd_free(fd);
        return NULL;
    }
    if (enc == PTXI_ENC_DIFFZIPPED)
        ptxi_decode_diff(planar, nbytes, dt);
    ptxi_interleave(planar, fd->data, (int)npix, dt, nch);
    free(planar);
    if (premult)
        ptxi_multalpha(fd->data, (int)npix, dt, nch, t->info.alphachan);
    return fd;
}

ptxi_fdata *ptxi_read_face(ptx_texture *t, int level, int faceid, int ulog2, int vlog2,
                           ptx_err *err)
{
    pthread_mutex_lock(&t->io_mu);
    ptxi_fdata *fd = NULL;
    if (load_level(t, level, err) == 0) {
        const ptxi_level *lv = &t->levels[level];
        uint32_t idx = level == 0 ? (uint32_t)faceid : t->rfaceid[faceid];
        if (idx >= lv->nfaces) {
            ptxi_err(err, PTX_EFORMAT, "%s: face %d is missing from level %d", t->path, faceid,
                     level);
        } else {
            int premult = level == 0 && t->cache->opts.premultiply;
            fd = decode_block(t, lv->offsets[idx], atomic_load(&lv->fdh)[idx], ulog2, vlog2,
                              premult, 1, err);
        }
    }
    pthread_mutex_unlock(&t->io_mu);
    return fd;
}

/* --- metadata (section 13) ------------------------------------------------------------------ */

static int meta_add(ptx_texture *t, const char *key, int type, uint32_t size, const uint8_t *data,
                    uint64_t pos, uint32_t zipsize)
{
    if (type < 0 || type > 5 || size > INT32_MAX) /* counts are ints */
        return -1;
    for (int k = 0; k < t->nmeta; k++)
        if (!strcmp(t->meta[k].key, key)) {
            ptxi_meta_entry *e = &t->meta[k];
            free(e->data);
            e->type = (ptx_metatype)type;
            e->size = size;
            e->data = NULL;
            e->pos = pos;
            e->zipsize = zipsize;
            if (data) {
                e->data = malloc((size_t)size + 1);
                if (!e->data)
                    return -1;
                memcpy(e->data, data, size);
                e->data[size] = 0;
            }
            return 0;
        }
    ptxi_meta_entry *nm = realloc(t->meta, (size_t)(t->nmeta + 1) * sizeof *nm);
    if (!nm)
        return -1;
    t->meta = nm;
    ptxi_meta_entry *e = &nm[t->nmeta];
    memset(e, 0, sizeof *e);
    e->key = strdup(key);
    e->type = (ptx_metatype)type;
    e->size = size;
    e->pos = pos;
    e->zipsize = zipsize;
    if (data) {
        e->data = malloc((size_t)size + 1);
        if (e->data) {
            memcpy(e->data, data, size);
            e->data[size] = 0;
        }
    }
    if (!e->key || (data && !e->data)) {
        free(e->key);
        free(e->data);
        return -1;
    }
    t->nmeta++;
    return 0;
}

/* Small-format records: u8 keysize, key with NUL, u8 type, u32 size, data.
 * Values are kept with one NUL byte after them, so that a string whose
 * stored NUL was lost still ends within its buffer. */
static int parse_small(ptx_texture *t, const uint8_t *p, size_t n, ptx_err *err)
{
    size_t i = 0;
    while (i < n) {
        uint32_t ks = p[i];
        if (ks == 0 || i + 1 + ks + 5 > n || p[i + ks] != 0)
            return ptxi_err(err, PTX_EFORMAT, "%s: damaged metadata record", t->path);
        const char *key = (const char *)p + i + 1;
        int type = p[i + 1 + ks];
        uint32_t size = rd32(p + i + 2 + ks);
        size_t data = i + 6 + ks;
        if (size > n - data || meta_add(t, key, type, size, p + data, 0, 0))
            return ptxi_err(err, PTX_EFORMAT, "%s: damaged metadata record for \"%s\"", t->path, key);
        i = data + size;
    }
    return 0;
}

/* Reads a zlib block into a new buffer of memsize bytes; the sizes come
 * from the header, so a block that cannot lie in the file or cannot
 * inflate that far is refused before memsize bytes are allocated. */
static int read_zip_new(ptx_texture *t, uint64_t pos, uint32_t zipsize, size_t memsize,
                        uint8_t **out, ptx_err *err)
{
    *out = NULL;
    if (pos > t->filesize || zipsize > t->filesize - pos ||
        memsize > (size_t)zipsize * PTXI_ZLIB_RATIO + 64)
        return ptxi_err(err, PTX_EFORMAT, "%s: a %u-byte compressed block at offset %llu cannot "
                        "hold %zu bytes within the file", t->path, zipsize,
                        (unsigned long long)pos, memsize);
    uint8_t *buf = malloc(memsize ? memsize : 1);
    if (!buf)
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
    int rc = ptxi_read_zip(t, pos, zipsize, buf, memsize, err);
    if (rc)
        free(buf);
    else
        *out = buf;
    return rc;
}

int ptxi_load_meta(ptx_texture *t, ptx_err *err)
{
    pthread_mutex_lock(&t->meta_mu);
    if (t->meta_loaded) {
        pthread_mutex_unlock(&t->meta_mu);
        return 0;
    }
    int rc = 0;
    pthread_mutex_lock(&t->io_mu);
    if (t->metamem) {
        uint8_t *buf = NULL;
        rc = read_zip_new(t, t->pos_meta, t->metazip, t->metamem, &buf, err);
        if (!rc)
            rc = parse_small(t, buf, t->metamem, err);
        free(buf);
    }
    if (!rc && t->lmdheadermem) {
        uint8_t *buf = NULL;
        rc = read_zip_new(t, t->pos_lmdheader, t->lmdheaderzip, t->lmdheadermem, &buf, err);
        uint64_t pos = t->pos_lmddata, end = t->pos_lmddata + t->lmddatasize;
        size_t i = 0, n = t->lmdheadermem;
        while (!rc && i < n) {
            uint32_t ks = buf[i];
            if (ks == 0 || i + 1 + ks + 9 > n || buf[i + ks] != 0) {
                rc = ptxi_err(err, PTX_EFORMAT, "%s: damaged large metadata header", t->path);
                break;
            }
            const char *key = (const char *)buf + i + 1;
            int type = buf[i + 1 + ks];
            uint32_t size = rd32(buf + i + 2 + ks), zip = rd32(buf + i + 6 + ks);
            if (zip > end - pos || (uint64_t)size > (uint64_t)zip * PTXI_ZLIB_RATIO + 64 ||
                meta_add(t, key, type, size, NULL, pos, zip)) {
                rc = ptxi_err(err, PTX_EFORMAT, "%s: damaged large metadata \"%s\"", t->path, key);
                break;
            }
            pos += zip;
            i += 10 + ks;
        }
        free(buf);
    }
    for (size_t i = 0; !rc && i + 4 <= t->editmeta_len;) {
        uint32_t len = rd32(t->editmeta + i);
        rc = parse_small(t, t->editmeta + i + 4, len, err);
        i += 4 + len;
    }
    pthread_mutex_unlock(&t->io_mu);
    t->meta_loaded = rc == 0;
    pthread_mutex_unlock(&t->meta_mu);
    return rc;
}
