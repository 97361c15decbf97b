/* ptx_int.h: private declarations shared by the files of the Ptex library.
 *
 * Memory model of the cache (ptx_cache.c holds the details):
 *   - Every open texture keeps, per face, a table of resident face data with
 *     one slot per resolution (made when the face is first used), so a
 *     lookup is two loads and no lock.
 *   - Entries are added and evicted under the cache mutex only.  An evicted
 *     entry is unlinked at once but freed only once every registered reader
 *     has passed a quiescent point after the unlinking (quiescent-state
 *     based reclamation): a reader announces the cache epoch at the start of
 *     each lookup, and entries retired at an epoch older than every
 *     announced one are freed.
 *   - Eviction is the CLOCK approximation of least-recently-used: a hit sets
 *     the entry's referenced bit; the hand gives set entries a second
 *     chance and evicts the first clear one. */
#ifndef PTX_INT_H
#define PTX_INT_H

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "ptex.h"

#define PTXI_MAX_LOG2 20         /* largest face side: 2^20 texels */
#define PTXI_MAX_TEXELS (1u << 28)
#define PTXI_MAX_CHANNELS 1024
#define PTXI_ZLIB_RATIO 1100u    /* deflate never exceeds 1032:1 */

enum { PTXI_ENC_CONSTANT = 0, PTXI_ENC_ZIPPED = 1, PTXI_ENC_DIFFZIPPED = 2, PTXI_ENC_TILED = 3 };

/* --- face data entries ------------------------------------------------------ */

enum { PTXI_FD_CONST, PTXI_FD_PACKED, PTXI_FD_TILED };

typedef struct ptxi_fdata ptxi_fdata;
struct ptxi_fdata {
    int8_t ulog2, vlog2;        /* the key: (-1, -1) for the constant value */
    uint8_t kind;
    atomic_uchar referenced;    /* CLOCK bit */
    int8_t tulog2, tvlog2;      /* tiled: tile resolution */
    int ntu, ntv;
    uint8_t *data;              /* CONST: one pixel; PACKED: texels */
    uint8_t **tile;             /* TILED: per tile, a pixel or texels */
    uint8_t *tile_const;        /* TILED: 1 where the tile is constant */
    size_t bytes;
    /* cache bookkeeping, under the cache mutex */
    ptx_texture *tex;
    int faceid;
    ptxi_fdata *rprev, *rnext;  /* the CLOCK ring of resident entries */
    uint64_t retired_at;
    ptxi_fdata *retired_next;
};

/* Where a packed entry's texels are: right after its header, in the same
 * allocation.  The filters use this instead of loading `data`, so the
 * texel addresses do not wait for the header's cache miss and the two
 * misses overlap. */
static inline uint8_t *ptxi_fd_texels(const ptxi_fdata *fd) { return (uint8_t *)(uintptr_t)(fd + 1); }

/* Bytes kept readable after every block of texels (entries and tiles,
 * constant ones too): the filters load a texel's channels as one 16-byte
 * vector, which may run past the last texel. */
#define PTXI_TEXEL_PAD 16

/* A face's slots: resolution (u, v) for 0 <= u < nu, 0 <= v < nv at
 * u * nv + v, then one slot for the constant value and one shared by
 * requests for resolutions the face does not have (zeros). */
typedef struct ptxi_fslots {
    int nu, nv;
    _Atomic(ptxi_fdata *) slot[];
} ptxi_fslots;

static inline int ptxi_slot_of(const ptxi_fslots *s, int ulog2, int vlog2)
{
    if (ulog2 == -1 && vlog2 == -1)
        return s->nu * s->nv;
    if (ulog2 < 0 || vlog2 < 0 || ulog2 >= s->nu || vlog2 >= s->nv)
        return s->nu * s->nv + 1;
    return ulog2 * s->nv + vlog2;
}

/* Allocation helpers for entries (one malloc per entry). */
ptxi_fdata *ptxi_fd_const(int pixelsize, const void *pixel);
ptxi_fdata *ptxi_fd_packed(int ulog2, int vlog2, int pixelsize);
ptxi_fdata *ptxi_fd_tiled(int ulog2, int vlog2, int tulog2, int tvlog2, int pixelsize);
/* Sets tile t of a tiled entry (copies the bytes; const tiles one pixel). */
int ptxi_fd_set_tile(ptxi_fdata *fd, int t, int is_const, const void *src, int pixelsize);
void ptxi_fd_free(ptxi_fdata *fd);
/* Writes the whole face into a packed buffer (stride in bytes). */
void ptxi_fd_copy_out(const ptxi_fdata *fd, int pixelsize, void *dst, int stride);

/* --- textures ------------------------------------------------------------------ */

typedef struct ptxi_level {
    uint64_t datasize;
    uint32_t headersize;
    uint32_t nfaces;
    uint64_t pos;              /* file offset of this level's header block */
    _Atomic(uint32_t *) fdh;   /* face data headers, loaded on first use */
    uint64_t *offsets;         /* file offset of each face block (with fdh) */
} ptxi_level;

typedef struct ptxi_edit {
    uint64_t datapos;          /* file offset of the data block */
    uint32_t fdh;              /* its header word (0 for a constant face) */
} ptxi_edit;

typedef struct ptxi_meta_entry {
    char *key;
    ptx_metatype type;
    uint32_t size;             /* bytes */
    uint8_t *data;             /* NULL for a large value not read yet */
    uint64_t pos;              /* large values: file offset of the zlib block */
    uint32_t zipsize;
} ptxi_meta_entry;

typedef struct ptxi_reader ptxi_reader;
struct ptxi_reader {
    _Atomic uint64_t epoch;    /* announced at each quiescent point */
    _Atomic uint64_t hits, misses; /* written by the owner only (relaxed) */
    ptxi_reader *next;
};

struct ptx_texture {
    ptx_cache *cache;
    char *path;
    atomic_int refs;
    ptx_texture *next;         /* the cache's list */
    int failed;
    ptx_err fail;              /* remembered failure */

    ptx_info info;
    int pixelsize;
    uint64_t filesize;
    uint32_t faceinfosize, constdatasize, levelinfosize, metazip, metamem;
    uint32_t lmdheaderzip, lmdheadermem;
    uint64_t leveldatasize, lmddatasize, editdatasize, editdatapos;
    uint64_t pos_faceinfo, pos_const, pos_levelinfo, pos_leveldata, pos_meta, pos_lmdheader,
        pos_lmddata, pos_edits;

    ptx_faceinfo *faces;       /* edits applied */
    uint8_t *constdata;        /* premultiplied if the cache premultiplies */
    uint32_t *rfaceid;         /* slot in the reduction order */
    ptxi_level *levels;
    int32_t *edit_of;          /* per face: index into edits, -1 */
    ptxi_edit *edits;
    int nedits;
    /* metadata from edit records, kept until the metadata is loaded */
    uint8_t *editmeta;
    size_t editmeta_len;

    pthread_mutex_t meta_mu;
    int meta_loaded;
    int meta_warned;           /* a damaged metadata block was reported (ptx_meta_count) */
    int bad_adjacent;          /* neighbours naming faces that do not exist (warned once) */
    ptxi_meta_entry *meta;
    int nmeta;

    pthread_mutex_t io_mu;     /* file handle and reads */
    int fd;                    /* -1 when closed by the open-file limit */
    ptx_texture *fd_prev, *fd_next; /* open-file LRU, under the cache mutex */

    _Atomic(ptxi_fslots *) *facedata; /* per face, made on first insert */
    /* per face: its full-resolution entry when resident, also in its slot.
     * Most lookups want that one, and this flat array stays in cache, so
     * they reach the entry with one cache miss instead of two. */
    _Atomic(ptxi_fdata *) *native;
    atomic_uchar *warned;      /* per face: damage reported */
    /* damage reported so far (a face read as zeros, neighbours that do not
     * exist, damaged metadata): ptx_texture_damage */
    atomic_int damage;
};

/* --- cache internals ---------------------------------------------------------------- */

struct ptx_cache {
    ptx_cache_opts opts;
    char *search_path;
    pthread_mutex_t mu;        /* textures, entries, readers, fds */
    ptx_texture *textures;
    /* resident entries */
    ptxi_fdata *ring;          /* the CLOCK hand */
    size_t resident, peak;
    ptxi_fdata *retired;
    _Atomic uint64_t epoch;
    ptxi_reader *readers;
    uint64_t gone_hits, gone_misses; /* from readers that have left */
    /* open files */
    ptx_texture *fd_lru;       /* most recent first */
    int nopen;
    /* counters (under mu, or atomics for I/O) */
    _Atomic uint64_t files_opened, files_reopened, files_closed, read_calls, bytes_read,
        blocks_inflated, evictions;
};

/* Readers: a registered slot per filter (or per API call). */
ptxi_reader *ptxi_reader_join(ptx_cache *c);
void ptxi_reader_leave(ptx_cache *c, ptxi_reader *r);
static inline void ptxi_count(_Atomic uint64_t *n)
{
    atomic_store_explicit(n, atomic_load_explicit(n, memory_order_relaxed) + 1,
                          memory_order_relaxed);
}
static inline void ptxi_reader_quiesce(ptx_cache *c, ptxi_reader *r)
{
    atomic_store_explicit(&r->epoch, atomic_load_explicit(&c->epoch, memory_order_acquire),
                          memory_order_release);
}

#if defined(__SSE2__)
#include <emmintrin.h>

/* Four halves to floats, exactly (zeros, subnormals, inf and NaN too), in
 * one SSE2 register; reads 8 bytes (PTXI_TEXEL_PAD keeps them readable). */
static inline __m128 ptxi_h2f4(const uint16_t *p)
{
    __m128i h = _mm_unpacklo_epi16(_mm_loadl_epi64((const __m128i *)(const void *)p),
                                   _mm_setzero_si128());
    __m128i sign = _mm_slli_epi32(_mm_and_si128(h, _mm_set1_epi32(0x8000)), 16);
    __m128i em = _mm_and_si128(h, _mm_set1_epi32(0x7fff));
    /* normal: rebias the exponent; inf/NaN: rebias twice, to all ones */
    __m128i bias = _mm_add_epi32(
        _mm_set1_epi32(0x38000000),
        _mm_and_si128(_mm_cmpgt_epi32(em, _mm_set1_epi32(0x7bff)), _mm_set1_epi32(0x38000000)));
    __m128i normal = _mm_add_epi32(_mm_slli_epi32(em, 13), bias);
    /* subnormal (and zero): mantissa x 2^-24, exact in float */
    __m128i sub = _mm_castps_si128(_mm_mul_ps(_mm_cvtepi32_ps(em), _mm_set1_ps(0x1p-24f)));
    __m128i is_sub = _mm_cmplt_epi32(em, _mm_set1_epi32(0x0400));
    __m128i bits = _mm_or_si128(_mm_andnot_si128(is_sub, normal), _mm_and_si128(is_sub, sub));
    return _mm_castsi128_ps(_mm_or_si128(bits, sign));
}

/* The same with F16C's vcvtph2ps, only for a CPU that has it (the point
 * filter asks ptx_filter.f16c).  Written as assembly so its callers need
 * not be compiled for F16C: the binary still runs on any x86-64. */
typedef uint64_t __attribute__((may_alias, aligned(1))) ptxi_u64u;
static inline __m128 ptxi_h2f4_f16c(const uint16_t *p)
{
    __m128 v;
    __asm__("vcvtph2ps %1, %0" : "=x"(v) : "m"(*(const ptxi_u64u *)(const void *)p));
    return v;
}

#endif

/* ptxi_get's answer when it is not resident: loaded or computed. */
const ptxi_fdata *ptxi_get_miss(ptx_texture *t, ptxi_reader *r, int faceid, int ulog2, int vlog2);

/* The face's entry at a resolution if it is resident, else NULL; no
 * counting, no CLOCK bit (ptxi_get does both). */
static inline __attribute__((always_inline)) ptxi_fdata *ptxi_resident(ptx_texture *t, int faceid,
                                                                      int ulog2, int vlog2)
{
    const ptx_faceinfo *fi = &t->faces[faceid];
    int is_const = (fi->flags & PTX_FACE_CONSTANT) || (ulog2 == 0 && vlog2 == 0);
    if (!is_const && ulog2 == fi->ulog2 && vlog2 == fi->vlog2)
        return atomic_load_explicit(&t->native[faceid], memory_order_acquire);
    const ptxi_fslots *sl = atomic_load_explicit(&t->facedata[faceid], memory_order_acquire);
    if (!sl)
        return NULL;
    int k = is_const ? sl->nu * sl->nv : ptxi_slot_of(sl, ulog2, vlog2);
    return atomic_load_explicit(&sl->slot[k], memory_order_acquire);
}

/* The face's data at a resolution, loaded or computed on a miss.  Never
 * NULL: a damaged face gives a constant zero entry (and one warning).
 * Valid until the reader's next quiescent point.  The resident case is
 * inline: it is a part of every lookup. */
static inline __attribute__((always_inline)) const ptxi_fdata *
ptxi_get(ptx_texture *t, ptxi_reader *r, int faceid, int ulog2, int vlog2)
{
    ptxi_fdata *fd = ptxi_resident(t, faceid, ulog2, vlog2);
    if (!fd)
        return ptxi_get_miss(t, r, faceid, ulog2, vlog2);
    if (!atomic_load_explicit(&fd->referenced, memory_order_relaxed))
        atomic_store_explicit(&fd->referenced, 1, memory_order_relaxed);
    if (r)
        ptxi_count(&r->hits);
    return fd;
}

/* ptx_dtype_size for a texture's (checked) data type, inline. */
static inline int ptxi_esize(ptx_dtype dt)
{
    return (int)(0x4221u >> (4 * ((unsigned)dt & 3)) & 0xf); /* 1, 2, 2, 4 */
}

/* half -> float, exact; the common case (normal numbers) without a call. */
static inline float ptxi_h2f(uint16_t h)
{
    uint32_t e = h & 0x7c00u;
    if (e == 0 || e == 0x7c00u)
        return ptx_half_to_float(h);
    uint32_t bits =
        ((uint32_t)(h & 0x8000u) << 16) | (((uint32_t)(h & 0x7fffu) << 13) + 0x38000000u);
    float f;
    memcpy(&f, &bits, 4);
    return f;
}

/* Puts a new entry on the face's list (or returns the one another thread
 * put there first, freeing fd) and evicts as needed. */
const ptxi_fdata *ptxi_cache_insert(ptx_texture *t, int faceid, ptxi_fdata *fd);
void ptxi_warn(ptx_cache *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* --- file reading (ptx_io.c) ------------------------------------------------------- */

/* Reads len bytes at pos; the texture's I/O mutex must be held.  Reopens
 * the file when the open-file limit closed it. */
int ptxi_pread(ptx_texture *t, uint64_t pos, void *buf, size_t len, ptx_err *err);
/* Reads and inflates a zlib block of zipsize bytes that must inflate to
 * exactly memsize bytes. */
int ptxi_read_zip(ptx_texture *t, uint64_t pos, uint32_t zipsize, void *out, size_t memsize,
                  ptx_err *err);
/* 0 when in inflates to exactly outlen bytes; -2 when it ends short (*got
 * bytes), -3 when it holds more, -1 when it is not zlib data. */
int ptxi_inflate(const void *in, size_t inlen, void *out, size_t outlen, size_t *got);
/* Deflates at level; returns malloc'd bytes and their count, or NULL. */
uint8_t *ptxi_deflate(const void *in, size_t inlen, int level, size_t *outlen);
int ptxi_err(ptx_err *e, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
void ptxi_close_fd(ptx_cache *c, ptx_texture *t); /* cache mutex held */
/* Registers a descriptor t has just opened, first closing the least
 * recently used others if the open-file limit is reached (takes the cache
 * mutex). */
void ptxi_add_fd(ptx_cache *c, ptx_texture *t, int fd);

/* --- decoding (ptx_read.c) -----------------------------------------------------------*/

int ptxi_open(ptx_cache *c, ptx_texture *t, ptx_err *err);
void ptxi_texture_free(ptx_texture *t);
/* Loads a face block (level 0 or a stored reduction) into a new entry. */
ptxi_fdata *ptxi_read_face(ptx_texture *t, int level, int faceid, int ulog2, int vlog2,
                           ptx_err *err);
int ptxi_load_meta(ptx_texture *t, ptx_err *err);

/* --- data conversions (ptx_reduce.c) --------------------------------------------------- */

void ptxi_decode_diff(void *data, size_t nbytes, ptx_dtype dt);
void ptxi_encode_diff(void *data, size_t nbytes, ptx_dtype dt);
void ptxi_interleave(const void *planar, void *out, int npix, ptx_dtype dt, int nchan);
void ptxi_deinterleave(const void *inter, void *out, int npix, ptx_dtype dt, int nchan);
void ptxi_multalpha(void *data, int npix, ptx_dtype dt, int nchan, int alphachan);
void ptxi_divalpha(void *data, int npix, ptx_dtype dt, int nchan, int alphachan);
/* Reductions; strides in bytes; uw, vw the source size. */
void ptxi_reduce(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                 ptx_dtype dt, int nchan);
void ptxi_reduce_u(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                   ptx_dtype dt, int nchan);
void ptxi_reduce_v(const void *src, int sstride, int uw, int vw, void *dst, int dstride,
                   ptx_dtype dt, int nchan);
void ptxi_reduce_tri(const void *src, int sstride, int w, int vw, void *dst, int dstride,
                     ptx_dtype dt, int nchan);
/* Average of a face (section 11.4) into one pixel. */
void ptxi_average(const void *src, int sstride, int uw, int vw, void *dst, ptx_dtype dt,
                  int nchan);
/* Converts n values to float (normalised). */
void ptxi_to_float(float *out, const void *src, ptx_dtype dt, int n);
/* The value a texel of full intensity stores: 255, 65535, or 1 for half
 * and float.  Inline: every filter lookup divides by it. */
static inline float ptxi_one_value(ptx_dtype dt)
{
    return dt == PTX_DT_UINT8 ? 255.0f : dt == PTX_DT_UINT16 ? 65535.0f : 1.0f;
}
/* Reduction order (section 11.1): rfaceid[face] = slot. */
void ptxi_rfaceids(const ptx_faceinfo *faces, int nfaces, uint32_t *rfaceid, uint32_t *order);
/* Computes a face's data at a resolution from the next larger one. */
ptxi_fdata *ptxi_reduce_face(ptx_texture *t, const ptxi_fdata *src, int ulog2, int vlog2,
                             int which /* 0 both/tri, 1 u, 2 v */);

/* --- filters --------------------------------------------------------------------------------- */

struct ptx_filter {
    ptx_texture *tex;
    ptx_filter_opts opts;
    ptx_filter_impl impl;
    ptxi_reader *reader;
    void *scratch;             /* per implementation */
    int f16c;                  /* the point filter converts halves with F16C (ptxf_set_isa) */
};

/* The reference implementations (ptx_filter_ref.c, ptx_tri.c). */
void ptxi_ref_eval(ptx_filter *f, float *result, int firstchan, int nchan, int faceid, float u,
                   float v, float uw1, float vw1, float uw2, float vw2, float width, float blur);
void ptxi_tri_eval(ptx_filter *f, float *result, int firstchan, int nchan, int faceid, float u,
                   float v, float uw1, float vw1, float uw2, float vw2, float width, float blur);
/* The fast implementation (ptx_filter_fast.c). */
void ptxi_fast_eval(ptx_filter *f, float *result, int firstchan, int nchan, int faceid, float u,
                    float v, float uw1, float vw1, float uw2, float vw2, float width, float blur);
int ptxi_fast_grid(ptx_filter *f, const ptx_grid_query *q, int nch, float *out);

#endif
