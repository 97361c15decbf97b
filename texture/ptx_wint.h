/* ptx_wint.h: private declarations shared by the writer's two files,
 * ptx_write.c (new files, and what both modes share) and ptx_wedit.c
 * (incremental edits appended to an existing file).
 *
 * A writer holds everything it will write in memory until close: faces
 * are encoded (compressed) as they arrive, so what is kept is roughly the
 * compressed file plus, with mipmaps, each face's first reduction.  The
 * only file it creates is its temporary, made at open so that an
 * unwritable directory fails at once rather than after all the work;
 * close fills it, syncs it and renames it over the target.  A writer is
 * used by one thread at a time. */
#ifndef PTX_WINT_H
#define PTX_WINT_H

#include <stddef.h>
#include <stdint.h>

#include "ptex.h"

/* A growing byte buffer.  p is NULL until the first byte. */
typedef struct ptxw_buf {
    uint8_t *p;
    size_t n, cap;
} ptxw_buf;

typedef struct ptxw_meta {
    char *key;
    ptx_metatype type;
    uint8_t *data;
    uint32_t size;              /* bytes */
} ptxw_meta;

struct ptx_writer {
    int edit;                   /* incremental: append edit records */
    char *path, *tmppath;       /* tmppath: NULL while the temporary has no name */
    int fd;                     /* the temporary, open for writing */
    int anon;                   /* the temporary was made unnamed (O_TMPFILE) */
    ptx_meshtype meshtype;
    ptx_dtype dt;
    int nchannels, alphachan, nfaces, mipmaps;
    ptx_border uborder, vborder;
    ptx_edgemode edgemode;
    int pixelsize;
    int zlevel;                 /* 6 for new files, 0 for edit records */
    ptx_err failed;             /* a sticky failure (code != 0): close reports it */

    /* new files */
    ptx_faceinfo *faces;
    uint8_t *written;           /* per face: 1 once written */
    uint8_t *constdata;         /* nfaces * pixelsize, unpremultiplied */
    ptxw_buf *level0;           /* per face: its encoded level-0 block */
    uint32_t *fdh0;             /* per face: its FaceDataHeader word */
    uint8_t **red;              /* per face: next reduction, premultiplied */

    /* edit mode */
    ptxw_buf records;           /* face-data edit records in call order */
    uint64_t filesize, editdatapos, editdatasize;
    uint32_t extheadersize;
    int pad;                    /* zero bytes to put before the first record (a missing barrier) */
    int srcfd;                  /* the file being edited, open since ptx_writer_edit */
    unsigned mode;              /* its permission bits, given to the new copy */

    ptxw_meta *meta;
    int nmeta;
};

int ptxw_put(ptxw_buf *b, const void *p, size_t n);
void ptxw_le32(uint8_t *p, uint32_t v);
void ptxw_le64(uint8_t *p, uint64_t v);
static inline int ptxw_put8(ptxw_buf *b, uint8_t v) { return ptxw_put(b, &v, 1); }
static inline int ptxw_put32(ptxw_buf *b, uint32_t v)
{
    uint8_t p[4];
    ptxw_le32(p, v);
    return ptxw_put(b, p, 4);
}
/* Appends zlib(p[0..n)) at level; *zipsize gets its size. */
int ptxw_zip(ptxw_buf *b, const void *p, size_t n, int level, uint32_t *zipsize);
void ptxw_encode_faceinfo(uint8_t *out, const ptx_faceinfo *f);

/* Checks a face's id and info and returns the info to store: flags
 * reduced to what the caller may set (section 7), plus `flags`. */
int ptxw_check_face(ptx_writer *w, int faceid, const ptx_faceinfo *info, int flags,
                    ptx_faceinfo *out, ptx_err *err);
/* 1 if every texel of the uw x vw block is byte-identical to the first. */
int ptxw_is_constant(const uint8_t *data, int stride, int uw, int vw, int ps);
/* Encodes face data as level-0/reduction data (section 10): zipped or
 * diff-zipped, tiled when big; appends the block, sets *fdh. */
int ptxw_encode_face(ptx_writer *w, const uint8_t *data, int stride, int ulog2, int vlog2,
                     ptxw_buf *out, uint32_t *fdh, ptx_err *err);
/* The small-metadata record format (13.1) of every entry, or of the
 * entries of at most `limit` bytes (large = 0) / more (large = 1) when
 * limit >= 0. */
int ptxw_meta_records(const ptx_writer *w, ptxw_buf *out, long limit, int large);
/* The metadata section of a new file (13.2, 13.3): zlib(small records) if
 * any, the barrier (always), zlib(large headers) and each large value's
 * block; the sizes for the headers come back through the pointers. */
int ptxw_encode_meta(ptx_writer *w, ptxw_buf *out, uint32_t *zip, uint32_t *mem, uint32_t *lzip,
                     uint32_t *lmem, uint64_t *ldata);

/* Writes all of p or fails with a message naming the temporary. */
int ptxw_write(ptx_writer *w, const void *p, size_t n, ptx_err *err);
/* Creates the temporary in w->path's directory (mode from the umask):
 * unnamed where the file system allows, so a killed process leaves none. */
int ptxw_create_tmp(ptx_writer *w, ptx_err *err);
/* The temporary as messages name it. */
const char *ptxw_tmp_name(const ptx_writer *w);
/* Syncs, closes and renames the temporary into place; on failure removes it. */
int ptxw_commit(ptx_writer *w, ptx_err *err);
/* Frees the writer; removes the temporary if it is still there. */
void ptxw_free(ptx_writer *w);

/* Edit mode (ptx_wedit.c); fi has been checked by ptxw_check_face. */
int ptxw_edit_face(ptx_writer *w, int faceid, const ptx_faceinfo *fi, const uint8_t *data,
                   int stride, ptx_err *err);
int ptxw_edit_const(ptx_writer *w, int faceid, const ptx_faceinfo *fi, const void *pixel,
                    ptx_err *err);
int ptxw_edit_close(ptx_writer *w, ptx_err *err);

#endif
