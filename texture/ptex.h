/* ptex.h: a Ptex texture library in C: reader, writer, cache and filters.
 *
 * Byte-compatible with the public Ptex library's file format 1.4 (and the
 * older version-1 layouts); ../shared/docs/ptex-format.md is the
 * specification this follows, section by section.  The library is
 * standalone: it depends on zlib and the C library only, keeps no global
 * state, and reports every failure as a value with a message.
 *
 * Ownership and threads
 *   - A ptx_cache owns open textures and their face data, within a memory
 *     limit and an open-file limit.  All cache and texture functions are
 *     safe to call from many threads at once.
 *   - ptx_cache_get returns a counted reference to a texture; give it back
 *     with ptx_texture_release.  Pointers returned by ptx_texture_*
 *     accessors stay valid while you hold the reference.
 *   - A ptx_filter is one thread's lookup state: create one per thread.
 *     Once the face data a lookup needs is resident, a lookup takes no lock
 *     and allocates nothing.  A filter that sits unused holds back the
 *     freeing of evicted memory a little; free filters you are done with.
 *
 * Texel addressing follows the format: resolutions are log2 per axis,
 * texel (u, v) of a face at index v * width + u, channels interleaved. */
#ifndef PTEX_H
#define PTEX_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* --- errors --------------------------------------------------------------- */

enum {
    PTX_OK = 0,
    PTX_EIO = -1,     /* cannot open, read, write or rename */
    PTX_EFORMAT = -2, /* not a Ptex file, or damaged */
    PTX_ENOMEM = -3,
    PTX_EINVAL = -4,  /* a bad argument */
    PTX_ERANGE = -5   /* a face id or resolution out of range */
};

typedef struct ptx_err {
    int code;
    char msg[512];
} ptx_err;

/* --- format enums ---------------------------------------------------------- */

typedef enum { PTX_DT_UINT8 = 0, PTX_DT_UINT16 = 1, PTX_DT_HALF = 2, PTX_DT_FLOAT = 3 } ptx_dtype;
typedef enum { PTX_MESH_TRIANGLE = 0, PTX_MESH_QUAD = 1 } ptx_meshtype;
typedef enum { PTX_BORDER_CLAMP = 0, PTX_BORDER_BLACK = 1, PTX_BORDER_PERIODIC = 2 } ptx_border;
typedef enum { PTX_EDGE_NONE = 0, PTX_EDGE_TANVEC = 1 } ptx_edgemode;
typedef enum {
    PTX_MT_STRING = 0, PTX_MT_INT8 = 1, PTX_MT_INT16 = 2, PTX_MT_INT32 = 3,
    PTX_MT_FLOAT = 4, PTX_MT_DOUBLE = 5
} ptx_metatype;

/* FaceInfo flag bits (as stored, plus the reader's in-memory has-edits bit). */
enum {
    PTX_FACE_CONSTANT = 1,
    PTX_FACE_HASEDITS = 2,
    PTX_FACE_NBCONSTANT = 4,
    PTX_FACE_SUBFACE = 8
};

typedef struct ptx_faceinfo {
    int8_t ulog2, vlog2;
    uint8_t adjedges; /* 2 bits per edge: edge k in bits 2k..2k+1 */
    uint8_t flags;
    int32_t adjfaces[4];
} ptx_faceinfo;

static inline int ptx_adjedge(const ptx_faceinfo *f, int e) { return (f->adjedges >> (2 * e)) & 3; }

/* Header values as the public library reports them. */
typedef struct ptx_info {
    int version, minorversion;
    ptx_meshtype meshtype;
    ptx_dtype datatype;
    int alphachan;   /* -1: none */
    int nchannels;
    int nlevels;
    int nfaces;
    ptx_border uborder, vborder;
    ptx_edgemode edgemode;
    int has_edits;   /* the file has edit records */
    int has_mipmaps; /* nlevels > 1 */
} ptx_info;

int ptx_dtype_size(ptx_dtype dt);
const char *ptx_dtype_name(ptx_dtype dt);     /* "uint8" "uint16" "float16" "float32" */
const char *ptx_border_name(ptx_border b);    /* "clamp" "black" "periodic" */
const char *ptx_meta_type_name(ptx_metatype t); /* "string" "int8" ... "double" */

/* n values of type dt to float, normalised (uint8 / 255, uint16 / 65535). */
void ptx_to_float(float *out, const void *src, ptx_dtype dt, int n);

/* --- half floats (format section 15) ---------------------------------------- */

float ptx_half_to_float(uint16_t h);
uint16_t ptx_float_to_half(float f); /* the reference library's rounding */

/* --- cache and textures ------------------------------------------------------ */

typedef struct ptx_cache ptx_cache;
typedef struct ptx_texture ptx_texture;

typedef struct ptx_cache_opts {
    size_t size;              /* sizeof(ptx_cache_opts) */
    size_t max_bytes;         /* face data memory limit; 0 = 256 MiB */
    int max_open_files;       /* 0 = 100 */
    int premultiply;          /* multiply colour by alpha as data is loaded (renderers: 1) */
    const char *search_path;  /* ':'-separated directories for relative names; may be NULL */
    /* Warnings about damaged faces (one per face); NULL prints to stderr. */
    void (*warn)(void *ud, const char *msg);
    void *warn_ud;
} ptx_cache_opts;

typedef struct ptx_cache_stats {
    uint64_t files_opened, files_reopened, files_closed;
    uint64_t read_calls, bytes_read, blocks_inflated;
    uint64_t hits, misses, evictions;
    uint64_t resident_bytes, peak_bytes;
    uint64_t open_files;
} ptx_cache_stats;

int ptx_cache_new(const ptx_cache_opts *opts, ptx_cache **out, ptx_err *err);
/* Frees the cache.  Every texture reference and filter must be gone. */
void ptx_cache_free(ptx_cache *c);
void ptx_cache_stats_get(ptx_cache *c, ptx_cache_stats *out);

/* Opens (or finds already open) a texture.  Only the header, face table,
 * constant data, level table and edit index are read here; face data is
 * read on first use.  A file that failed to open is remembered and fails
 * again at once with the same message. */
int ptx_cache_get(ptx_cache *c, const char *path, ptx_texture **out, ptx_err *err);
void ptx_texture_release(ptx_texture *t);

const ptx_info *ptx_texture_info(const ptx_texture *t);
const char *ptx_texture_path(const ptx_texture *t);
/* How much damage the cache has read around in this texture so far: each
 * face read as zeros, a face table naming neighbours that do not exist,
 * damaged metadata, counting 1 each (each was said once through the
 * cache's warn callback).  0 for a sound file; lets a caller that must not
 * use damaged data (reyes --strict) refuse it. */
int ptx_texture_damage(const ptx_texture *t);
/* NULL when faceid is out of range. */
const ptx_faceinfo *ptx_texture_face(const ptx_texture *t, int faceid);
/* The face's constant (or average) value in the native type, premultiplied
 * if the cache premultiplies; NULL when faceid is out of range. */
const void *ptx_texture_const(const ptx_texture *t, int faceid);

/* Metadata, in the public library's order (format section 13.4). */
typedef struct ptx_meta {
    const char *key;
    ptx_metatype type;
    int count;        /* elements; strings count their terminating NUL */
    const void *data; /* little-endian values already in host order, then a NUL byte */
} ptx_meta;
int ptx_meta_count(ptx_texture *t);
/* Fills m with entry i (large values are read on first access).
 * Returns 0 or an error. */
int ptx_meta_get(ptx_texture *t, int i, ptx_meta *m, ptx_err *err);
int ptx_meta_find(ptx_texture *t, const char *key, ptx_meta *m, ptx_err *err);

/* What a data request was served from (the public library's getData). */
typedef struct ptx_data_kind {
    int constant; /* a constant block */
    int tiled;    /* a tiled block */
} ptx_data_kind;

/* Face data at resolution (ulog2, vlog2) <= the face's, into buffer with
 * row stride `stride` bytes (0 = packed): native type, interleaved.  Any
 * resolution is served: stored levels, reductions made on the fly, the
 * constant value.  A damaged face fills zeros, warns once and returns 0;
 * bad arguments return PTX_ERANGE. */
int ptx_texture_data(ptx_texture *t, int faceid, int ulog2, int vlog2, void *buffer, int stride,
                     ptx_data_kind *kind, ptx_err *err);
/* One texel converted to float (normalised for integer types), channels
 * [firstchan, firstchan + nchan) clipped to the file's. */
int ptx_texture_texel(ptx_texture *t, int faceid, int u, int v, int ulog2, int vlog2,
                      int firstchan, int nchan, float *result, ptx_err *err);

/* --- filters (format section 19) ----------------------------------------------- */

typedef enum {
    PTX_F_POINT, PTX_F_BILINEAR, PTX_F_BOX, PTX_F_GAUSSIAN, PTX_F_BICUBIC,
    PTX_F_BSPLINE, PTX_F_CATMULLROM, PTX_F_MITCHELL
} ptx_filter_type;

typedef enum { PTX_IMPL_REFERENCE, PTX_IMPL_FAST } ptx_filter_impl;

typedef struct ptx_filter_opts {
    size_t size;          /* sizeof(ptx_filter_opts) */
    ptx_filter_type type;
    int lerp;             /* blend toward the next coarser level (width-4 filters) */
    float sharpness;      /* bicubic: 0 = B-spline, 2/3 = Mitchell, 1 = Catmull-Rom */
    int noedgeblend;      /* do not filter across face edges */
} ptx_filter_opts;

/* "point" "bilinear" "box" "gaussian" "bicubic" "bspline" "catmullrom"
 * "mitchell"; -1 if unknown. */
int ptx_filter_type_parse(const char *name);
const char *ptx_filter_type_name(ptx_filter_type t);

typedef struct ptx_filter ptx_filter;

int ptx_filter_new(ptx_texture *t, const ptx_filter_opts *opts, ptx_filter_impl impl,
                   ptx_filter **out, ptx_err *err);
void ptx_filter_free(ptx_filter *f);

/* Filters the footprint centred at (u, v) with edge vectors (uw1, vw1) and
 * (uw2, vw2) on face faceid, scaled by width and widened by blur; writes
 * min(nchan, nchannels - firstchan) results and leaves the rest of result
 * untouched.  Nothing is written for a bad face id or nchan <= 0. */
void ptx_filter_eval(ptx_filter *f, float *result, int firstchan, int nchan, int faceid, float u,
                     float v, float uw1, float vw1, float uw2, float vw2, float width, float blur);

/* A shading grid on one face: (nu+1) x (nv+1) points at u0 + i*du,
 * v0 + j*dv, each filtered with the footprint du x dv (times width, plus
 * blur).  out receives npoints * nchan floats, point j*(nu+1)+i first.
 * Returns the number of channels written (nchan clipped to the file's) or
 * 0 for a bad face id.  Kernel weights are made once per grid row and
 * column and applied separably. */
typedef struct ptx_grid_query {
    int faceid;
    int nu, nv;
    float u0, v0, du, dv;
    float width, blur;
    int firstchan, nchan;
} ptx_grid_query;
int ptx_filter_grid(ptx_filter *f, const ptx_grid_query *q, float *out);

/* The resolution a lookup reads on face faceid, for a footprint of uw x vw
 * (the sums |uw1| + |uw2| and |vw1| + |vw2| of ptx_filter_eval, or a grid's
 * du and dv) scaled by width and widened by blur: the level of the kernel
 * the filter builds there, by the same construction code, before the
 * kernel is split at the face's edges (neighbours are read at their own
 * level).  With lerp the kernel also blends in the next coarser level; the
 * finer one is reported.  The point filter reads the face's own level.
 * OUT: *ulog2, *vlog2.  Returns 0; 1 when the lookup returns the face's
 * constant value without reading texels (both levels 0); PTX_ERANGE for a
 * bad face id; PTX_EINVAL for triangle meshes, whose filter this does not
 * describe. */
int ptx_filter_level(ptx_filter *f, int faceid, float uw, float vw, float width, float blur,
                     int *ulog2, int *vlog2);

/* --- writer (format section 21) ---------------------------------------------------- */

typedef struct ptx_writer ptx_writer;

typedef struct ptx_writer_opts {
    size_t size;            /* sizeof(ptx_writer_opts) */
    ptx_meshtype meshtype;
    ptx_dtype datatype;
    int nchannels;
    int alphachan;          /* -1: none */
    int nfaces;
    int mipmaps;            /* write reduction levels */
    ptx_border uborder, vborder;
    ptx_edgemode edgemode;
} ptx_writer_opts;

/* Starts a new file.  Nothing appears at `path` until ptx_writer_close
 * succeeds: the data goes to a temporary name that is renamed at the end. */
int ptx_writer_open(const char *path, const ptx_writer_opts *opts, ptx_writer **out,
                    ptx_err *err);
/* Appends edits to an existing file (incremental save, format section 14):
 * faces and metadata given are written as edit records at close. */
int ptx_writer_edit(const char *path, ptx_writer **out, ptx_err *err);

/* A face: info gives resolution, adjacency and the subface bit (other flag
 * bits are computed).  data is native type, interleaved, with row stride
 * `stride` bytes (0 = packed); unpremultiplied. */
int ptx_writer_face(ptx_writer *w, int faceid, const ptx_faceinfo *info, const void *data,
                    int stride, ptx_err *err);
int ptx_writer_const_face(ptx_writer *w, int faceid, const ptx_faceinfo *info, const void *pixel,
                          ptx_err *err);
/* Metadata: count elements of type (strings: count includes the NUL).
 * Writing a key again replaces its value in place. */
int ptx_writer_meta(ptx_writer *w, const char *key, ptx_metatype type, const void *data, int count,
                    ptx_err *err);
/* Finishes: encodes, writes and renames into place.  Frees the writer in
 * every case; on failure the temporary file is removed. */
int ptx_writer_close(ptx_writer *w, ptx_err *err);
/* Abandons the writer and its temporary file. */
void ptx_writer_abort(ptx_writer *w);
/* The temporary file the data goes to until close, for a program that
 * must remove it when a signal ends it mid-write; NULL when it has no
 * name (an O_TMPFILE file, which the kernel frees however the process
 * ends). */
const char *ptx_writer_tmp_path(const ptx_writer *w);

#ifdef __cplusplus
}
#endif

#endif
