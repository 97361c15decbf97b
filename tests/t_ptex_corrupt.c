/* t_ptex_corrupt.c: damaged and hostile Ptex files.
 *
 * Damaged copies of reference files are written under tu_tmpdir(): cut at
 * every offset of the header and tables and at a stride through the rest,
 * and a few thousand seeded byte flips and overwrites.  Whatever the
 * damage, opening either fails with a message naming the file, or works
 * and then every face at every resolution, every metadata entry and some
 * single texels can be read without a crash or a hang; a face that cannot
 * be read warns once (through ptx_cache_opts.warn) and comes back as the
 * fill value, zeros.  Hand-made bad headers and blocks (magic, version,
 * types, counts, resolutions, offsets past the end, zlib blocks of the
 * wrong size, metadata that does not fit) must each give a clean error at
 * once, with no large allocation: outside the sanitizers the address space
 * is capped so that a big malloc shows up as "out of memory". */
#include <criterion/criterion.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>

#include "ptex.h"
#include "testutil.h"

#if defined(__SANITIZE_ADDRESS__)
#define UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define UNDER_ASAN 1
#endif
#endif
#ifndef UNDER_ASAN
#define UNDER_ASAN 0
#endif

/* --- bytes --------------------------------------------------------------------- */

typedef struct buf {
    uint8_t *p;
    size_t n;
} buf;

static uint32_t g32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t g64(const uint8_t *p) { return g32(p) | (uint64_t)g32(p + 4) << 32; }
static void p16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static void p32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}
static void p64(uint8_t *p, uint64_t v)
{
    p32(p, (uint32_t)v);
    p32(p + 4, (uint32_t)(v >> 32));
}

static buf load_ref(const char *name)
{
    char rel[256];
    snprintf(rel, sizeof rel, "ptex-reference/%s", name);
    buf b;
    b.p = (uint8_t *)tu_read_file(tu_shared(rel), &b.n);
    cr_assert_not_null(b.p, "cannot read %s", rel);
    return b;
}

static buf bdup(const buf *b)
{
    buf o = {malloc(b->n ? b->n : 1), b->n};
    memcpy(o.p, b->p, b->n);
    return o;
}

/* b with [off, off + oldlen) replaced by ins[inslen]. */
static buf splice(const buf *b, size_t off, size_t oldlen, const void *ins, size_t inslen)
{
    buf o;
    o.n = b->n - oldlen + inslen;
    o.p = malloc(o.n);
    memcpy(o.p, b->p, off);
    memcpy(o.p + off, ins, inslen);
    memcpy(o.p + off + inslen, b->p + off + oldlen, b->n - off - oldlen);
    return o;
}

static buf zip(const void *raw, size_t n)
{
    uLongf cap = compressBound((uLong)n);
    buf o = {malloc(cap), 0};
    cr_assert_eq(compress2(o.p, &cap, raw, (uLong)n, 6), Z_OK);
    o.n = cap;
    return o;
}

static uint8_t *unzip(const uint8_t *p, size_t n, size_t outlen)
{
    uint8_t *o = malloc(outlen ? outlen : 1);
    uLongf got = (uLongf)outlen;
    cr_assert_eq(uncompress(o, &got, p, (uLong)n), Z_OK);
    cr_assert_eq(got, outlen);
    return o;
}

/* Where the blocks are (format section 5), read independently of the library. */
typedef struct layout {
    uint32_t nfaces, nlevels, ext, fisize, cdsize, lisize, mz, mm, lz, lm;
    uint64_t ldsize, lmdsize, editsize, editpos;
    size_t pos_fi, pos_cd, pos_li, pos_ld, pos_meta, pos_lmdh, pos_lmd, pos_edits, tables_end;
    int pixelsize;
} layout;

static layout parse_layout(const buf *b)
{
    layout L;
    memset(&L, 0, sizeof L);
    const uint8_t *h = b->p;
    static const int esize[] = {1, 2, 2, 4};
    L.pixelsize = esize[g32(h + 12) & 3] * (h[20] | h[21] << 8);
    L.nlevels = (uint32_t)(h[22] | h[23] << 8);
    L.nfaces = g32(h + 24);
    L.ext = g32(h + 28);
    L.fisize = g32(h + 32);
    L.cdsize = g32(h + 36);
    L.lisize = g32(h + 40);
    L.ldsize = g64(h + 48);
    L.mz = g32(h + 56);
    L.mm = g32(h + 60);
    cr_assert_geq(L.ext, 40);
    L.lz = g32(h + 64 + 8);
    L.lm = g32(h + 64 + 12);
    L.lmdsize = g64(h + 64 + 16);
    L.editsize = g64(h + 64 + 24);
    L.editpos = g64(h + 64 + 32);
    L.pos_fi = 64 + L.ext;
    L.pos_cd = L.pos_fi + L.fisize;
    L.pos_li = L.pos_cd + L.cdsize;
    L.pos_ld = L.pos_li + L.lisize;
    L.tables_end = L.pos_ld;
    L.pos_meta = L.pos_ld + L.ldsize;
    L.pos_lmdh = L.pos_meta + L.mz + 8;
    L.pos_lmd = L.pos_lmdh + L.lz;
    size_t end = L.pos_lmd + L.lmdsize;
    L.pos_edits = end > L.editpos ? end : L.editpos;
    return L;
}

/* Shifts the absolute edit position after a change of `delta` bytes before it. */
static void shift_edits(buf *b, long delta)
{
    uint64_t ep = g64(b->p + 64 + 32);
    if (ep)
        p64(b->p + 64 + 32, ep + (uint64_t)delta);
}

/* Replaces a zlib block whose compressed size is the header field at
 * zip_field (and uncompressed size at mem_field, or -1) by zlib(raw). */
static buf rezip(const buf *b, size_t pos, int zip_field, int mem_field, const void *raw,
                 size_t rawlen)
{
    uint32_t oldzip = g32(b->p + zip_field);
    buf z = zip(raw, rawlen);
    buf o = splice(b, pos, oldzip, z.p, z.n);
    p32(o.p + zip_field, (uint32_t)z.n);
    if (mem_field >= 0)
        p32(o.p + mem_field, (uint32_t)rawlen);
    shift_edits(&o, (long)z.n - (long)oldzip);
    free(z.p);
    return o;
}

/* Replaces level 0's block of `face` by blk with encoding enc, fixing the
 * face headers, the level table and the header. */
static buf replace_l0_block(const buf *b, int face, const void *blk, size_t blklen, uint32_t enc)
{
    layout L = parse_layout(b);
    const uint8_t *li = b->p + L.pos_li;
    uint64_t ds0 = g64(li);
    uint32_t hs0 = g32(li + 8), nf0 = g32(li + 12);
    uint8_t *fdh = unzip(b->p + L.pos_ld, hs0, (size_t)nf0 * 4);
    size_t off = L.pos_ld + hs0;
    for (int i = 0; i < face; i++)
        off += g32(fdh + 4 * i) & 0x3fffffff;
    uint32_t oldsize = g32(fdh + 4 * face) & 0x3fffffff;
    p32(fdh + 4 * face, enc << 30 | (uint32_t)blklen);
    buf z = zip(fdh, (size_t)nf0 * 4);
    buf t1 = splice(b, off, oldsize, blk, blklen);
    buf o = splice(&t1, L.pos_ld, hs0, z.p, z.n);
    long delta = (long)z.n - (long)hs0 + (long)blklen - (long)oldsize;
    uint8_t *nli = o.p + L.pos_li;
    p64(nli, ds0 + (uint64_t)delta);
    p32(nli + 8, (uint32_t)z.n);
    p64(o.p + 48, L.ldsize + (uint64_t)delta);
    shift_edits(&o, delta);
    free(t1.p);
    free(z.p);
    free(fdh);
    return o;
}

/* File offset of level 0's block of `face` and its header word. */
static size_t l0_block(const buf *b, int face, uint32_t *fdh_out)
{
    layout L = parse_layout(b);
    const uint8_t *li = b->p + L.pos_li;
    uint32_t hs0 = g32(li + 8), nf0 = g32(li + 12);
    uint8_t *fdh = unzip(b->p + L.pos_ld, hs0, (size_t)nf0 * 4);
    size_t off = L.pos_ld + hs0;
    for (int i = 0; i < face; i++)
        off += g32(fdh + 4 * i) & 0x3fffffff;
    *fdh_out = g32(fdh + 4 * face);
    free(fdh);
    return off;
}

/* --- exercising a file ---------------------------------------------------------------- */

typedef struct wlog {
    const char *path;
    int n, nfaces, bad_name, bad_face, oom;
    int meta, adjacent; /* the once-a-file warnings: metadata ignored, neighbours that are not */
    int *per_face;
    char first[512];
} wlog;

static void on_warn(void *ud, const char *msg)
{
    wlog *w = ud;
    if (!w->n++)
        snprintf(w->first, sizeof w->first, "%s", msg);
    if (!strstr(msg, w->path))
        w->bad_name++;
    if (strstr(msg, "out of memory"))
        w->oom++;
    if (strstr(msg, "(its metadata is ignored)")) {
        w->meta++;
        return;
    }
    if (strstr(msg, "which does not exist") && strstr(msg, "such edges are read as borders")) {
        w->adjacent++;
        return;
    }
    const char *f = strstr(msg, "face ");
    int id = -1;
    while (f && sscanf(f, "face %d is filled", &id) != 1)
        f = strstr(f + 1, "face ");
    if (id >= 0 && id < w->nfaces && w->per_face)
        w->per_face[id]++;
    else
        w->bad_face++;
}

typedef struct outcome {
    int opened;
    int code;
    int warnings;
    int meta_errors;
    char msg[600];
} outcome;

static const int meta_esize[] = {1, 1, 2, 4, 4, 8};

/* Opens path through a fresh cache and reads everything; checks the
 * invariants of the file header comment.  `label` says what was done. */
static outcome exercise(const char *path, const char *label, int premult)
{
    outcome oc;
    memset(&oc, 0, sizeof oc);
    wlog w;
    memset(&w, 0, sizeof w);
    w.path = path;
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_bytes = 2u << 20;
    o.premultiply = premult;
    o.warn = on_warn;
    o.warn_ud = &w;
    ptx_cache *c;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&o, &c, &e), 0);
    ptx_texture *t = NULL;
    e.msg[0] = 0;
    int rc = ptx_cache_get(c, path, &t, &e);
    if (rc) {
        cr_assert_lt(rc, 0, "%s", label);
        cr_assert_null(t, "%s", label);
        cr_assert(strstr(e.msg, path), "%s: the error does not name the file: %s", label, e.msg);
        oc.code = rc;
        snprintf(oc.msg, sizeof oc.msg, "%s", e.msg);
        ptx_cache_free(c);
        return oc;
    }
    oc.opened = 1;
    const ptx_info *in = ptx_texture_info(t);
    cr_assert(in->nfaces > 0 && in->nchannels > 0 && in->nlevels > 0, "%s", label);
    cr_assert((unsigned)in->datatype <= PTX_DT_FLOAT && (unsigned)in->meshtype <= 1, "%s", label);
    int ps = ptx_dtype_size(in->datatype) * in->nchannels;
    w.nfaces = in->nfaces;
    w.per_face = calloc((size_t)in->nfaces, sizeof *w.per_face);

    int nm = ptx_meta_count(t);
    cr_assert_geq(nm, 0);
    for (int k = 0; k < nm; k++) {
        ptx_meta m;
        ptx_err me;
        if (ptx_meta_get(t, k, &m, &me)) {
            cr_assert(strstr(me.msg, path), "%s: meta error does not name the file: %s", label,
                      me.msg);
            oc.meta_errors++;
            continue;
        }
        cr_assert(m.key && m.count >= 0 && (unsigned)m.type <= PTX_MT_DOUBLE, "%s", label);
        size_t bytes = (size_t)m.count * (size_t)meta_esize[m.type];
        unsigned sum = 0;
        for (size_t i = 0; i < bytes; i++)
            sum += ((const uint8_t *)m.data)[i];
        (void)sum;
        ptx_meta m2;
        cr_assert_eq(ptx_meta_find(t, m.key, &m2, &me), 0, "%s: %s", label, me.msg);
    }
    if (nm == 0) {
        ptx_meta m;
        ptx_err me;
        if (ptx_meta_get(t, 0, &m, &me) != 0)
            cr_assert(strstr(me.msg, path), "%s: %s", label, me.msg);
    }

    const size_t maxbuf = 8u << 20;
    uint8_t *data = malloc(maxbuf);
    float px[1024];
    for (int f = 0; f < in->nfaces; f++) {
        const ptx_faceinfo *fi = ptx_texture_face(t, f);
        cr_assert_not_null(fi);
        cr_assert(fi->ulog2 >= 0 && fi->vlog2 >= 0 && fi->ulog2 <= 20 && fi->vlog2 <= 20, "%s",
                  label);
        for (int u = fi->ulog2; u >= 0; u--)
            for (int v = fi->vlog2; v >= 0; v--) {
                size_t bytes = ((size_t)1 << (u + v)) * (size_t)ps;
                int before = w.per_face[f];
                ptx_err de;
                if (bytes <= maxbuf) {
                    ptx_data_kind kind;
                    rc = ptx_texture_data(t, f, u, v, data, 0, &kind, &de);
                    cr_assert_eq(rc, 0, "%s: face %d res %d,%d: %s", label, f, u, v, de.msg);
                    if (w.per_face[f] > before) {
                        cr_assert(kind.constant, "%s: damaged face %d is not a fill", label, f);
                        for (size_t i = 0; i < bytes; i++)
                            cr_assert_eq(data[i], 0, "%s: damaged face %d res %d,%d not zero-filled",
                                         label, f, u, v);
                    }
                }
                int nc = in->nchannels < 1024 ? in->nchannels : 1024;
                rc = ptx_texture_texel(t, f, (1 << u) - 1, (1 << v) / 2, u, v, 0, nc, px, &de);
                cr_assert_eq(rc, 0, "%s: texel of face %d: %s", label, f, de.msg);
                cr_assert_leq(w.per_face[f], 1, "%s: face %d warned %d times", label, f,
                              w.per_face[f]);
            }
        rc = ptx_texture_texel(t, f, 0, 0, fi->ulog2 + 1, 0, 0, 1, px, &e);
        cr_assert_eq(rc, PTX_ERANGE, "%s", label);
    }
    free(data);
    cr_assert_eq(w.bad_name, 0, "%s: a warning does not name the file: %s", label, w.first);
    cr_assert_eq(w.bad_face, 0, "%s: a warning does not name its face: %s", label, w.first);
    cr_assert_leq(w.meta, 1, "%s: damaged metadata said %d times", label, w.meta);
    cr_assert_leq(w.adjacent, 1, "%s: bad neighbours said %d times", label, w.adjacent);
    cr_assert_leq(w.n - w.meta - w.adjacent, in->nfaces, "%s: %d warnings for %d faces", label,
                  w.n, in->nfaces);
    /* every warning here is one piece of damage, which the texture counts
     * for callers that refuse damaged data (reyes --strict) */
    cr_assert_eq(ptx_texture_damage(t), w.n, "%s: ptx_texture_damage says %d, %d warnings", label,
                 ptx_texture_damage(t), w.n);
    oc.warnings = w.n;
    if (w.oom)
        snprintf(oc.msg, sizeof oc.msg, "out of memory: %s", w.first);
    else if (w.n)
        snprintf(oc.msg, sizeof oc.msg, "%s", w.first);
    free(w.per_face);
    ptx_texture_release(t);
    ptx_cache_free(c);
    return oc;
}

static char *tmp_file(const char *dir, const char *name)
{
    char *p = malloc(strlen(dir) + strlen(name) + 2);
    sprintf(p, "%s/%s", dir, name);
    return p;
}

static void write_buf(const char *path, const buf *b)
{
    cr_assert_eq(tu_write_file(path, b->p, b->n), 0, "cannot write %s", path);
}

/* --- truncation and random damage ---------------------------------------------------------- */

static const char *damage_files[] = {
    "cube_u8_rgb_mip.ptx",            /* tiled face, large metadata, every metadata type */
    "grid4x4_u8_rgb_edits.ptx",       /* edit records */
    "icosa_tri_u8_1ch_mip.ptx",       /* triangles, no metadata */
    "mixed_tri_pent_u8_rgba_mip.ptx", /* alpha, subfaces */
};

Test(ptex_corrupt, truncated_files_fail_or_read_cleanly, .timeout = 120)
{
    char *dir = tu_tmpdir("ptex_trunc");
    cr_assert_not_null(dir);
    int total = 0, opened = 0;
    for (size_t k = 0; k < sizeof damage_files / sizeof *damage_files; k++) {
        buf b = load_ref(damage_files[k]);
        layout L = parse_layout(&b);
        char *path = tmp_file(dir, damage_files[k]);
        write_buf(path, &b);
        /* cut points, longest first so that one file shrinks step by step */
        size_t stride = (b.n - L.tables_end) / 160 + 1;
        size_t *cuts = malloc((L.tables_end + 400) * sizeof *cuts);
        int n = 0;
        cuts[n++] = b.n - 1;
        cuts[n++] = b.n - 8;
        for (size_t off = b.n - 9; off > L.tables_end; off -= stride < off - L.tables_end ? stride : off - L.tables_end)
            cuts[n++] = off;
        for (size_t off = L.tables_end + 1; off-- > 0;)
            cuts[n++] = off;
        int fd = open(path, O_WRONLY);
        cr_assert_geq(fd, 0);
        for (int i = 0; i < n; i++) {
            cr_assert_eq(ftruncate(fd, (off_t)cuts[i]), 0);
            char label[512];
            snprintf(label, sizeof label, "%s cut at %zu of %zu", damage_files[k], cuts[i], b.n);
            outcome oc = exercise(path, label, i & 1);
            opened += oc.opened;
            total++;
            if (cuts[i] < L.tables_end)
                cr_assert(!oc.opened, "%s: opened without its tables", label);
            cr_assert(!strstr(oc.msg, "out of memory"), "%s: %s", label, oc.msg);
        }
        close(fd);
        unlink(path);
        free(cuts);
        free(path);
        free(b.p);
    }
    cr_assert_gt(opened, 0);
    cr_log_info("truncation: %d cuts, %d opened", total, opened);
    rmdir(dir);
    free(dir);
}

static uint64_t rng_next(uint64_t *s)
{
    uint64_t x = *s;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return *s = x;
}

Test(ptex_corrupt, random_byte_damage_fails_or_reads_cleanly, .timeout = 180)
{
    char *dir = tu_tmpdir("ptex_flip");
    cr_assert_not_null(dir);
    const int per_file = 500;
    int total = 0, opened = 0, warned = 0;
    for (size_t k = 0; k < sizeof damage_files / sizeof *damage_files; k++) {
        buf b = load_ref(damage_files[k]);
        layout L = parse_layout(&b);
        char *path = tmp_file(dir, damage_files[k]);
        write_buf(path, &b);
        int fd = open(path, O_WRONLY);
        cr_assert_geq(fd, 0);
        uint64_t seed = 0x2545f4914f6cdd1dull + k;
        static const uint32_t words[] = {0, 1, 0xffffffffu, 0x7fffffffu, 0x80000000u, 0x40000000u,
                                         0xc0000000u, 0x3fffffffu, 0x100u, 0xffffu, 0x10000u};
        for (int i = 0; i < per_file; i++) {
            uint64_t r = rng_next(&seed);
            /* half in the header and tables, half anywhere (edit records included) */
            size_t off = (r & 1) ? (size_t)(r >> 8) % L.tables_end : (size_t)(r >> 8) % b.n;
            uint8_t patch[4];
            size_t len = 1;
            int kind = (int)((r >> 1) % 4);
            if (kind == 0) {
                patch[0] = (uint8_t)(b.p[off] ^ (1u << ((r >> 3) & 7)));
            } else if (kind == 1) {
                patch[0] = (uint8_t)(r >> 40);
            } else if (kind == 2) {
                patch[0] = (r >> 4) & 1 ? 0xff : 0x00;
            } else {
                off &= ~(size_t)3;
                len = off + 4 <= b.n ? 4 : 1;
                p32(patch, words[(r >> 40) % (sizeof words / sizeof *words)]);
            }
            cr_assert_eq(pwrite(fd, patch, len, (off_t)off), (ssize_t)len);
            char label[512];
            snprintf(label, sizeof label, "%s: %zu byte(s) at offset %zu set to %02x.. (case %d)",
                     damage_files[k], len, off, patch[0], i);
            outcome oc = exercise(path, label, i & 1);
            cr_assert(!strstr(oc.msg, "out of memory"), "%s: %s", label, oc.msg);
            opened += oc.opened;
            warned += oc.warnings > 0;
            total++;
            cr_assert_eq(pwrite(fd, b.p + off, len, (off_t)off), (ssize_t)len);
        }
        close(fd);
        /* restored: reads cleanly again */
        outcome oc = exercise(path, damage_files[k], 0);
        cr_assert(oc.opened && oc.warnings == 0, "%s after restoring: %s", damage_files[k], oc.msg);
        unlink(path);
        free(path);
        free(b.p);
    }
    cr_log_info("random damage: %d cases, %d opened, %d with damaged faces", total, opened, warned);
    /* both halves of "fails or reads cleanly" ran: some damaged files
     * opened, and some of those read around damage with a warning */
    cr_assert_gt(opened, 0, "no damaged file opened, so nothing was read around");
    cr_assert_gt(warned, 0, "no damaged file warned");
    cr_assert_lt(opened, total, "every damaged file opened: was any damage done?");
    rmdir(dir);
    free(dir);
}

/* --- hand-made bad files ---------------------------------------------------------------------- */

/* Outside the sanitizers, caps the address space a little above what the
 * process uses, so that any large allocation fails (and shows). */
static void cap_memory(void)
{
    if (UNDER_ASAN)
        return;
    FILE *f = fopen("/proc/self/statm", "r");
    unsigned long pages = 0;
    if (f) {
        if (fscanf(f, "%lu", &pages) != 1)
            pages = 0;
        fclose(f);
    }
    if (!pages)
        return;
    rlim_t cur = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE);
    struct rlimit rl = {cur + (256u << 20), cur + (256u << 20)};
    setrlimit(RLIMIT_AS, &rl);
}

typedef struct hcase {
    char name[128];
    buf b;
} hcase;

static void expect_open_fails(const char *dir, hcase *h)
{
    char *path = tmp_file(dir, "bad.ptx");
    write_buf(path, &h->b);
    outcome oc = exercise(path, h->name, 0);
    cr_expect(!oc.opened, "%s: opened", h->name);
    cr_expect_eq(oc.code, PTX_EFORMAT, "%s: code %d (%s), want a format error", h->name, oc.code,
                 oc.msg);
    cr_log_info("%-40s -> %s", h->name, oc.msg);
    unlink(path);
    free(path);
    free(h->b.p);
}

static hcase hdr(const buf *b, const char *name, int off, int width, uint64_t v)
{
    hcase h;
    snprintf(h.name, sizeof h.name, "%s", name);
    h.b = bdup(b);
    if (width == 2)
        p16(h.b.p + off, (uint32_t)v);
    else if (width == 4)
        p32(h.b.p + off, (uint32_t)v);
    else
        p64(h.b.p + off, v);
    return h;
}

static hcase faceinfo_case(const buf *b, const char *name, int face, int field, int value)
{
    layout L = parse_layout(b);
    uint8_t *fi = unzip(b->p + L.pos_fi, L.fisize, (size_t)L.nfaces * 20);
    fi[20 * face + field] = (uint8_t)value;
    hcase h;
    snprintf(h.name, sizeof h.name, "%s", name);
    h.b = rezip(b, L.pos_fi, 32, -1, fi, (size_t)L.nfaces * 20);
    free(fi);
    return h;
}

Test(ptex_corrupt, bad_headers_fail_cleanly_at_once, .timeout = 30)
{
    cap_memory();
    char *dir = tu_tmpdir("ptex_bad");
    cr_assert_not_null(dir);
    buf b = load_ref("cube_u8_rgb_mip.ptx");
    layout L = parse_layout(&b);
    hcase cases[64];
    int n = 0;
    cases[n++] = hdr(&b, "wrong magic", 0, 4, 0x78657451);
    cases[n++] = hdr(&b, "version 2", 4, 4, 2);
    cases[n++] = hdr(&b, "version 0", 4, 4, 0);
    cases[n++] = hdr(&b, "meshtype 7", 8, 4, 7);
    cases[n++] = hdr(&b, "datatype 9", 12, 4, 9);
    cases[n++] = hdr(&b, "nchannels 0", 20, 2, 0);
    cases[n++] = hdr(&b, "nchannels 65535", 20, 2, 65535);
    cases[n++] = hdr(&b, "nlevels 0", 22, 2, 0);
    cases[n++] = hdr(&b, "nlevels 60000", 22, 2, 60000);
    cases[n++] = hdr(&b, "nfaces 0", 24, 4, 0);
    cases[n++] = hdr(&b, "nfaces 2^32-1, tiny face table", 24, 4, 0xffffffffu);
    cases[n++] = hdr(&b, "nfaces 2^28, tiny face table", 24, 4, 1u << 28);
    cases[n++] = hdr(&b, "nfaces 10 million, tiny face table", 24, 4, 10000000);
    cases[n++] = hdr(&b, "nfaces 7 (one more than stored)", 24, 4, 7);
    cases[n++] = hdr(&b, "extheadersize past the end", 28, 4, 0xfffffff0u);
    cases[n++] = hdr(&b, "faceinfosize past the end", 32, 4, 0xfffffff0u);
    cases[n++] = hdr(&b, "faceinfosize 0", 32, 4, 0);
    cases[n++] = hdr(&b, "constdatasize past the end", 36, 4, 0x7fffffffu);
    cases[n++] = hdr(&b, "levelinfosize not 16 x nlevels", 40, 4, 16 * L.nlevels + 16);
    cases[n++] = hdr(&b, "leveldatasize 2^63", 48, 8, 1ull << 63);
    cases[n++] = hdr(&b, "leveldatasize past the end", 48, 8, L.ldsize + b.n);
    cases[n++] = hdr(&b, "lmddatasize 2^62", 64 + 16, 8, 1ull << 62);
    cases[n++] = hdr(&b, "border mode 9", 64, 2, 9);
    cases[n++] = hdr(&b, "level 0 size 2^40", (int)L.pos_li, 8, 1ull << 40);
    cases[n++] = hdr(&b, "level 0 face count 5", (int)L.pos_li + 12, 4, 5);
    cases[n++] = hdr(&b, "level 1 face count 2^31", (int)L.pos_li + 16 + 12, 4, 1u << 31);
    cases[n++] = hdr(&b, "level 1 header size past its level", (int)L.pos_li + 16 + 8, 4, 0xffffff00u);
    cases[n++] = faceinfo_case(&b, "face 2 ulog2 = 40", 2, 0, 40);
    cases[n++] = faceinfo_case(&b, "face 2 vlog2 = -3", 2, 1, (uint8_t)-3);
    cases[n++] = faceinfo_case(&b, "face 0 ulog2 = 21", 0, 0, 21);
    {
        /* 2^20 x 2^20: each side allowed, the area not */
        uint8_t *fi = unzip(b.p + L.pos_fi, L.fisize, (size_t)L.nfaces * 20);
        fi[20 * 1] = 20;
        fi[20 * 1 + 1] = 20;
        hcase h = {"face 1 at 2^20 x 2^20", rezip(&b, L.pos_fi, 32, -1, fi, (size_t)L.nfaces * 20)};
        cases[n++] = h;
        /* the face table inflating to 20 bytes short, and 20 bytes long */
        hcase s = {"face table 20 bytes short", rezip(&b, L.pos_fi, 32, -1, fi, (size_t)(L.nfaces - 1) * 20)};
        cases[n++] = s;
        uint8_t *big = calloc((size_t)(L.nfaces + 1), 20);
        memcpy(big, fi, (size_t)L.nfaces * 20);
        hcase g = {"face table 20 bytes long", rezip(&b, L.pos_fi, 32, -1, big, (size_t)(L.nfaces + 1) * 20)};
        cases[n++] = g;
        free(big);
        free(fi);
        uint8_t *cd = unzip(b.p + L.pos_cd, L.cdsize, (size_t)L.nfaces * L.pixelsize);
        hcase c1 = {"constant block 1 byte short", rezip(&b, L.pos_cd, 36, -1, cd, (size_t)L.nfaces * L.pixelsize - 1)};
        cases[n++] = c1;
        free(cd);
        /* not zlib at all */
        hcase c2 = {"face table is not zlib", bdup(&b)};
        memset(c2.b.p + L.pos_fi, 0x5a, L.fisize);
        cases[n++] = c2;
    }
    {
        hcase z = {"empty file", {malloc(1), 0}};
        cases[n++] = z;
        hcase h63 = {"63 bytes", bdup(&b)};
        h63.b.n = 63;
        cases[n++] = h63;
        hcase tab = {"cut inside the level table", bdup(&b)};
        tab.b.n = L.pos_li + 20;
        cases[n++] = tab;
    }
    cr_assert_leq(n, 64);
    for (int i = 0; i < n; i++)
        expect_open_fails(dir, &cases[i]);

    /* a triangle file with a face that is not square (format section 7) */
    buf tb = load_ref("icosa_tri_u16_rgba_nomip.ptx");
    layout TL = parse_layout(&tb);
    uint8_t *fi = unzip(tb.p + TL.pos_fi, TL.fisize, (size_t)TL.nfaces * 20);
    cr_assert(fi[20] == 4 && fi[21] == 4, "face 1 of the icosahedron is 16 x 16");
    fi[21] = 3;
    buf t1 = rezip(&tb, TL.pos_fi, 32, -1, fi, (size_t)TL.nfaces * 20);
    size_t nb = 16 * 8 * (size_t)TL.pixelsize;
    uint8_t *texels = malloc(nb);
    for (size_t i = 0; i < nb; i++)
        texels[i] = (uint8_t)(i * 7);
    buf z = zip(texels, nb);
    hcase tri = {"triangle face 16 x 8", replace_l0_block(&t1, 1, z.p, z.n, 2)};
    expect_open_fails(dir, &tri);
    free(z.p);
    free(texels);
    free(t1.p);
    free(fi);
    free(tb.p);
    free(b.p);
    rmdir(dir);
    free(dir);
}

/* Opens (must work) and reads everything; returns the outcome. */
static outcome expect_opens(const char *dir, const char *name, buf *b)
{
    char *path = tmp_file(dir, "bad.ptx");
    write_buf(path, b);
    outcome oc = exercise(path, name, 0);
    cr_assert(oc.opened, "%s: did not open: %s", name, oc.msg);
    cr_assert(!strstr(oc.msg, "out of memory"), "%s: %s", name, oc.msg);
    cr_log_info("%-40s -> %d warnings, %d metadata errors %s", name, oc.warnings, oc.meta_errors,
                oc.msg);
    unlink(path);
    free(path);
    free(b->p);
    b->p = NULL;
    return oc;
}

static void ignore_warn(void *ud, const char *msg)
{
    (void)ud;
    (void)msg;
}

/* The metadata error a file gives (opened through a fresh cache). */
static int meta_error(const char *dir, buf *b, char *msg, size_t cap)
{
    char *path = tmp_file(dir, "meta.ptx");
    write_buf(path, b);
    ptx_cache *c;
    ptx_err e;
    /* the count's warning is exercise()'s to check; here it is the error */
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.warn = ignore_warn;
    cr_assert_eq(ptx_cache_new(&o, &c, &e), 0);
    ptx_texture *t;
    cr_assert_eq(ptx_cache_get(c, path, &t, &e), 0, "%s", e.msg);
    int n = ptx_meta_count(t);
    int rc = 0;
    ptx_meta m;
    for (int i = 0; i < (n ? n : 1) && !rc; i++)
        rc = ptx_meta_get(t, i, &m, &e);
    snprintf(msg, cap, "%s", rc ? e.msg : "");
    if (rc)
        cr_assert(strstr(e.msg, path), "%s", e.msg);
    ptx_texture_release(t);
    ptx_cache_free(c);
    unlink(path);
    free(path);
    return rc;
}

Test(ptex_corrupt, bad_metadata_fails_cleanly, .timeout = 30)
{
    cap_memory();
    char *dir = tu_tmpdir("ptex_meta");
    cr_assert_not_null(dir);
    buf b = load_ref("cube_u8_rgb_mip.ptx");
    layout L = parse_layout(&b);
    cr_assert(L.mz && L.lz, "the cube file has small and large metadata");
    struct {
        const char *name;
        buf b;
    } cases[16];
    int n = 0;
    hcase h;
    h = hdr(&b, "metadatazipsize past the end", 56, 4, 0xfffffff0u);
    cases[n].name = "metadatazipsize past the end";
    cases[n++].b = h.b;
    h = hdr(&b, "", 60, 4, 0xffffffffu);
    cases[n].name = "metadatamemsize 4 GiB";
    cases[n++].b = h.b;
    h = hdr(&b, "", 60, 4, L.mm + 1);
    cases[n].name = "metadatamemsize one byte long";
    cases[n++].b = h.b;
    h = hdr(&b, "", 64 + 12, 4, 0xfffffff0u);
    cases[n].name = "large metadata header 4 GiB";
    cases[n++].b = h.b;
    h = hdr(&b, "", 64 + 8, 4, 0xfffffff0u);
    cases[n].name = "large metadata header past the end";
    cases[n++].b = h.b;
    {
        uint8_t *m = unzip(b.p + L.pos_meta, L.mz, L.mm);
        /* first record: u8 keysize, key, u8 type, u32 datasize */
        uint8_t *m1 = malloc(L.mm);
        memcpy(m1, m, L.mm);
        p32(m1 + 1 + m1[0] + 1, L.mm); /* datasize larger than the block */
        cases[n].name = "metadata item larger than its block";
        cases[n++].b = rezip(&b, L.pos_meta, 56, 60, m1, L.mm);
        memcpy(m1, m, L.mm);
        m1[0] = 0xff; /* key runs past the block */
        cases[n].name = "metadata key past its block";
        cases[n++].b = rezip(&b, L.pos_meta, 56, 60, m1, 40);
        memcpy(m1, m, L.mm);
        m1[1 + m1[0]] = 6; /* no such type */
        cases[n].name = "metadata type 6";
        cases[n++].b = rezip(&b, L.pos_meta, 56, 60, m1, L.mm);
        memcpy(m1, m, L.mm);
        m1[m1[0]] = 'x'; /* key without its NUL */
        cases[n].name = "metadata key without NUL";
        cases[n++].b = rezip(&b, L.pos_meta, 56, 60, m1, L.mm);
        free(m1);
        free(m);
    }
    {
        uint8_t *lh = unzip(b.p + L.pos_lmdh, L.lz, L.lm);
        /* record: u8 keysize, key, u8 type, u32 datasize, u32 zipsize */
        uint8_t *l1 = malloc(L.lm);
        memcpy(l1, lh, L.lm);
        p32(l1 + 1 + l1[0] + 1, 0x7fffffffu);
        buf t1 = bdup(&b);
        /* rezip the large header: sizes are in the extended header */
        buf z = zip(l1, L.lm);
        buf t2 = splice(&t1, L.pos_lmdh, L.lz, z.p, z.n);
        p32(t2.p + 64 + 8, (uint32_t)z.n);
        cases[n].name = "large item of 2 GiB";
        cases[n++].b = t2;
        free(z.p);
        memcpy(l1, lh, L.lm);
        p32(l1 + 1 + l1[0] + 5, 0xfffffff0u);
        z = zip(l1, L.lm);
        buf t3 = splice(&t1, L.pos_lmdh, L.lz, z.p, z.n);
        p32(t3.p + 64 + 8, (uint32_t)z.n);
        cases[n].name = "large item zipsize past the end";
        cases[n++].b = t3;
        free(z.p);
        free(t1.p);
        free(l1);
        free(lh);
    }
    for (int i = 0; i < n; i++) {
        char msg[600];
        buf copy = bdup(&cases[i].b);
        int rc = meta_error(dir, &copy, msg, sizeof msg);
        free(copy.p);
        cr_expect_neq(rc, 0, "%s: metadata read without an error", cases[i].name);
        cr_expect(!strstr(msg, "out of memory"), "%s: %s", cases[i].name, msg);
        cr_expect_eq(rc, PTX_EFORMAT, "%s: code %d: %s", cases[i].name, rc, msg);
        /* and the faces still read: the only warning is the metadata's
         * (a count of entries cannot return the error, so it says it) */
        outcome oc = expect_opens(dir, cases[i].name, &cases[i].b);
        cr_expect(oc.warnings == 0 || (oc.warnings == 1 && strstr(oc.msg, "its metadata is ignored")),
                  "%s: %d warnings: %s", cases[i].name, oc.warnings, oc.msg);
    }
    free(b.p);
    rmdir(dir);
    free(dir);
}

/* FNV-1a 64 of a face at full resolution. */
static uint64_t face_hash(const char *path, int face, int *warnings)
{
    wlog w;
    memset(&w, 0, sizeof w);
    w.path = path;
    w.nfaces = 64;
    int per[64] = {0};
    w.per_face = per;
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.warn = on_warn;
    o.warn_ud = &w;
    ptx_cache *c;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&o, &c, &e), 0);
    ptx_texture *t;
    cr_assert_eq(ptx_cache_get(c, path, &t, &e), 0, "%s", e.msg);
    const ptx_info *in = ptx_texture_info(t);
    const ptx_faceinfo *fi = ptx_texture_face(t, face);
    size_t n = ((size_t)1 << (fi->ulog2 + fi->vlog2)) * (size_t)(ptx_dtype_size(in->datatype) * in->nchannels);
    uint8_t *d = malloc(n);
    cr_assert_eq(ptx_texture_data(t, face, fi->ulog2, fi->vlog2, d, 0, NULL, &e), 0);
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ d[i]) * 0x100000001b3ull;
    free(d);
    *warnings = w.n;
    ptx_texture_release(t);
    ptx_cache_free(c);
    return h;
}

Test(ptex_corrupt, bad_face_blocks_warn_once_and_fill, .timeout = 30)
{
    cap_memory();
    char *dir = tu_tmpdir("ptex_blocks");
    cr_assert_not_null(dir);
    char *path = tmp_file(dir, "f.ptx");
    buf b = load_ref("cube_u8_rgb_mip.ptx");
    layout L = parse_layout(&b);
    int w0;
    write_buf(path, &b);
    uint64_t good2 = face_hash(path, 2, &w0);
    cr_assert_eq(w0, 0);
    size_t face0 = 32 * 32 * (size_t)L.pixelsize;
    uint8_t *zeros = calloc(face0 + 64, 1);
    struct {
        const char *name;
        buf b;
    } cases[8];
    int n = 0;
    buf z = zip(zeros, face0 - 1);
    cases[n].name = "face 0 block inflates 1 byte short";
    cases[n++].b = replace_l0_block(&b, 0, z.p, z.n, 1);
    free(z.p);
    z = zip(zeros, face0 + 64);
    cases[n].name = "face 0 block inflates 64 bytes long";
    cases[n++].b = replace_l0_block(&b, 0, z.p, z.n, 1);
    free(z.p);
    uint8_t junk[40];
    memset(junk, 0x77, sizeof junk);
    cases[n].name = "face 0 block is not zlib";
    cases[n++].b = replace_l0_block(&b, 0, junk, sizeof junk, 2);
    /* face 0 says tiled: its first bytes become a tile header */
    uint8_t th[6 + 20];
    th[0] = 40;
    th[1] = 2;
    p32(th + 2, 20);
    memset(th + 6, 0, 20);
    cases[n].name = "face 0 tiled with tile ulog2 40";
    cases[n++].b = replace_l0_block(&b, 0, th, sizeof th, 3);
    th[0] = 0;
    th[1] = 0;
    cases[n].name = "face 0 tiled, 1024 tiles, short header";
    cases[n++].b = replace_l0_block(&b, 0, th, sizeof th, 3);
    {
        /* face 3 (tiled): its tile header claims a 1 GiB tile-header block */
        uint32_t fdh;
        size_t off = l0_block(&b, 3, &fdh);
        cr_assert_eq(fdh >> 30, 3, "face 3 is tiled");
        buf t3 = bdup(&b);
        p32(t3.p + off + 2, 0x3ffffff0u);
        cases[n].name = "face 3 tile headers 1 GiB";
        cases[n++].b = t3;
    }
    for (int i = 0; i < n; i++) {
        write_buf(path, &cases[i].b);
        int face = strstr(cases[i].name, "face 3") ? 3 : 0;
        int w;
        uint64_t h = face_hash(path, face, &w);
        cr_expect_eq(w, 1, "%s: %d warnings", cases[i].name, w);
        const ptx_faceinfo *dummy = NULL;
        (void)dummy;
        /* zeros: the hash of a zero-filled face */
        size_t nb = face == 3 ? 256 * 256 * 3 : face0;
        uint64_t zh = 0xcbf29ce484222325ull;
        for (size_t k = 0; k < nb; k++)
            zh = (zh ^ 0) * 0x100000001b3ull;
        cr_expect_eq(h, zh, "%s: the damaged face is not zero-filled", cases[i].name);
        /* other faces are untouched */
        cr_expect_eq(face_hash(path, 2, &w), good2, "%s: face 2 changed", cases[i].name);
        cr_expect_eq(w, 0);
        outcome oc = expect_opens(dir, cases[i].name, &cases[i].b);
        cr_expect_geq(oc.warnings, 1, "%s", cases[i].name);
        /* short, long and not zlib are told apart (sizes that do not match
         * point at the header, not at the data) */
        static const char *const how[3] = {"inflates to 3071 bytes where the header's sizes need 3072",
                                           "holds more than the 3072 bytes",
                                           "damaged compressed block"};
        if (i < 3)
            cr_expect(strstr(oc.msg, how[i]), "%s: the warning does not say \"%s\": %s",
                      cases[i].name, how[i], oc.msg);
    }
    /* the level-0 face headers claim a block past the level: every face
     * with data warns once, the constant face reads */
    {
        const uint8_t *li = b.p + L.pos_li;
        uint32_t hs0 = g32(li + 8);
        uint8_t *fdh = unzip(b.p + L.pos_ld, hs0, (size_t)L.nfaces * 4);
        p32(fdh + 4 * 5, (g32(fdh + 4 * 5) & 0xc0000000u) | 0x3fffffffu);
        buf zz = zip(fdh, (size_t)L.nfaces * 4);
        buf t1 = splice(&b, L.pos_ld, hs0, zz.p, zz.n);
        long delta = (long)zz.n - (long)hs0;
        p64(t1.p + L.pos_li, g64(li) + (uint64_t)delta);
        p32(t1.p + L.pos_li + 8, (uint32_t)zz.n);
        p64(t1.p + 48, L.ldsize + (uint64_t)delta);
        outcome oc = expect_opens(dir, "level 0 face 5 block of 1 GiB", &t1);
        cr_expect_eq(oc.warnings, 5, "five faces with data: %d warnings", oc.warnings);
        free(zz.p);
        free(fdh);
    }
    free(zeros);
    free(b.p);
    unlink(path);
    free(path);
    rmdir(dir);
    free(dir);
}

Test(ptex_corrupt, bad_edit_records_stay_within_the_file, .timeout = 30)
{
    cap_memory();
    char *dir = tu_tmpdir("ptex_edits");
    cr_assert_not_null(dir);
    buf b = load_ref("grid4x4_u8_rgb_edits.ptx");
    layout L = parse_layout(&b);
    cr_assert_gt(L.editsize, 0);
    /* find the first face edit record */
    size_t pos = L.pos_edits, end = L.editpos + L.editsize;
    size_t face_rec = 0;
    while (pos + 5 <= end && !face_rec) {
        uint32_t size = g32(b.p + pos + 1);
        if (b.p[pos] == 0)
            face_rec = pos;
        pos += 5 + size;
    }
    cr_assert_gt(face_rec, 0, "the edits file has a face edit");
    uint32_t faceid = g32(b.p + face_rec + 5);
    uint32_t fdh = g32(b.p + face_rec + 5 + 24);
    cr_assert_neq(fdh, 0, "the first face edit has data");

    buf c1 = bdup(&b);
    p32(c1.p + face_rec + 5 + 24, (fdh & 0xc0000000u) | 0x3fffffffu);
    outcome oc = expect_opens(dir, "edit block of 1 GiB", &c1);
    cr_expect_geq(oc.warnings, 1, "the edited face %u cannot be read", faceid);

    buf c2 = bdup(&b);
    c2.p[face_rec + 5 + 4] = 19; /* the edit's ulog2: 2^19 x 32 */
    oc = expect_opens(dir, "edit face 2^19 wide", &c2);
    cr_expect_geq(oc.warnings, 1);

    buf c3 = bdup(&b);
    p32(c3.p + face_rec + 1, 0xfffffff0u); /* record size past the end */
    oc = expect_opens(dir, "edit record size past the end", &c3);

    buf c4 = bdup(&b);
    p32(c4.p + face_rec + 5, 0x7fffffffu); /* no such face */
    oc = expect_opens(dir, "edit of face 2^31-1", &c4);

    buf c5 = bdup(&b);
    c5.p[face_rec + 5 + 4] = 60; /* an impossible resolution in the edit */
    char *path = tmp_file(dir, "e.ptx");
    write_buf(path, &c5);
    oc = exercise(path, "edit face ulog2 60", 0);
    cr_expect(!strstr(oc.msg, "out of memory"), "%s", oc.msg);
    unlink(path);
    free(path);
    free(c5.p);

    buf c6 = hdr(&b, "", 64 + 32, 8, 0xfffffffffffffff0ull).b;
    oc = expect_opens(dir, "editdatapos past the end", &c6);
    free(b.p);
    rmdir(dir);
    free(dir);
}

Test(ptex_corrupt, a_string_that_lost_its_nul_still_ends_in_its_buffer)
{
    char *dir = tu_tmpdir("ptex_nul");
    cr_assert_not_null(dir);
    buf b = load_ref("cube_u8_rgb_mip.ptx");
    layout L = parse_layout(&b);
    uint8_t *m = unzip(b.p + L.pos_meta, L.mz, L.mm);
    uint32_t ks = m[0], size = g32(m + 1 + ks + 1);
    cr_assert_eq(m[1 + ks], PTX_MT_STRING, "the first item is a string");
    uint8_t *val = m + 1 + ks + 1 + 4;
    cr_assert_eq(val[size - 1], 0);
    val[size - 1] = 'x';
    char key[256];
    memcpy(key, m + 1, ks);
    buf bad = rezip(&b, L.pos_meta, 56, 60, m, L.mm);
    char *path = tmp_file(dir, "nul.ptx");
    write_buf(path, &bad);
    ptx_cache *c;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(NULL, &c, &e), 0);
    ptx_texture *t;
    cr_assert_eq(ptx_cache_get(c, path, &t, &e), 0, "%s", e.msg);
    ptx_meta mt;
    cr_assert_eq(ptx_meta_find(t, key, &mt, &e), 0, "%s", e.msg);
    cr_assert_eq(mt.count, (int)size);
    cr_assert_eq(((const char *)mt.data)[size - 1], 'x');
    cr_assert_not_null(memchr(mt.data, 0, (size_t)mt.count + 1), "no NUL after the value");
    cr_assert_eq(strlen(mt.data), size);
    /* the same for every large item (read lazily) */
    for (int i = 0; i < ptx_meta_count(t); i++) {
        cr_assert_eq(ptx_meta_get(t, i, &mt, &e), 0, "%s", e.msg);
        static const int es[] = {1, 1, 2, 4, 4, 8};
        cr_assert_eq(((const uint8_t *)mt.data)[(size_t)mt.count * (size_t)es[mt.type]], 0,
                     "item %s", mt.key);
    }
    ptx_texture_release(t);
    ptx_cache_free(c);
    unlink(path);
    free(path);
    free(bad.p);
    free(m);
    free(b.p);
    rmdir(dir);
    free(dir);
}

/* Damage the reader reads around (a neighbour that does not exist, a
 * metadata block that does not parse, a face block that does not inflate)
 * is said once, naming the file and the place; the `ptex` tool still
 * prints what it read but exits 1, so a script cannot take a damaged
 * file's output for a good one's.  The undamaged file is the control. */
Test(ptex_corrupt, the_ptex_tool_exits_1_on_damage_it_reads_around, .timeout = 60)
{
    char *dir = tu_tmpdir("ptex_tool_damage");
    cr_assert_not_null(dir);
    buf b = load_ref("cube_u8_rgb_mip.ptx");
    layout L = parse_layout(&b);
    typedef struct { const char *name, *cmd, *says; buf b; } dcase;
    dcase cases[4];
    cases[0] = (dcase){"undamaged", "info", NULL, bdup(&b)};
    /* face 0's neighbour across edge 1 (bytes 8..11 of its record): 240 of 6 */
    hcase h = faceinfo_case(&b, "", 0, 8, 240);
    cases[1] = (dcase){"neighbour", "info",
                                  "face 0's neighbour across edge 1 is face 240, which does not exist",
                                  h.b};
    uint8_t *m = unzip(b.p + L.pos_meta, L.mz, L.mm);
    p32(m + 1 + m[0] + 1, L.mm); /* the first item's size: larger than the block */
    cases[2] = (dcase){"metadata", "info", "its metadata is ignored",
                                  rezip(&b, L.pos_meta, 56, 60, m, L.mm)};
    free(m);
    uint8_t junk[40];
    memset(junk, 0x77, sizeof junk);
    cases[3] = (dcase){"face block", "levels", "(face 0 is filled with zeros)",
                                  replace_l0_block(&b, 0, junk, sizeof junk, 2)};
    for (int k = 0; k < 4; k++) {
        char *path = tmp_file(dir, "d.ptx");
        write_buf(path, &cases[k].b);
        char *out = NULL, *err = NULL;
        int rc = tu_run(&out, &err, "'%s' %s '%s'", tu_bin("ptex"), cases[k].cmd, path);
        cr_assert(out && strlen(out) > 100, "%s: %s printed nothing", cases[k].name, cases[k].cmd);
        if (!cases[k].says) {
            cr_assert_eq(rc, 0, "%s: exit %d: %s", cases[k].name, rc, err);
            cr_assert_null(strstr(err, "warning"), "%s: %s", cases[k].name, err);
        } else {
            cr_assert_eq(rc, 1, "%s: exit %d: %s", cases[k].name, rc, err);
            char *at = strstr(err, path);
            cr_assert(at && strstr(at, cases[k].says), "%s: \"%s\" after the path not in: %s",
                      cases[k].name, cases[k].says, err);
            cr_assert_not_null(strstr(err, "the file is damaged"), "%s: %s", cases[k].name, err);
            /* "(N warnings above)" counts the lines printed above it */
            int printed = 0;
            for (const char *p = err; (p = strstr(p, "ptex: warning: ")); p++)
                printed++;
            char says[64];
            snprintf(says, sizeof says, "(%d warning%s above)", printed, printed > 1 ? "s" : "");
            cr_assert_not_null(strstr(err, says), "%s: no \"%s\" in: %s", cases[k].name, says,
                               err);
        }
        free(out);
        free(err);
        unlink(path);
        free(path);
        free(cases[k].b.p);
    }
    free(b.p);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

/* `ptex info` on a file whose one large metadata value block is damaged
 * (16 bytes flipped inside it) prints the header, the faces and every
 * other entry, says which entry it left out, and exits 1, as its --help
 * promises for damaged metadata. */
Test(ptex_corrupt, info_leaves_out_a_damaged_metadata_value, .timeout = 30)
{
    char *dir = tu_tmpdir("ptex_infometa");
    buf b = load_ref("cube_u8_rgb_mip.ptx");
    layout L = parse_layout(&b);
    cr_assert(L.lz, "the cube file has large metadata");
    /* past the large-metadata header, inside the values: the last 1 kB */
    size_t at = b.n - 1024;
    for (int k = 0; k < 16; k++)
        b.p[at + k] ^= 0xff;
    char path[512];
    snprintf(path, sizeof path, "%s/damaged.ptx", dir);
    cr_assert_eq(tu_write_file(path, b.p, b.n), 0);
    char *out = NULL, *err = NULL;
    int st = tu_run(&out, &err, "%s info '%s'", tu_bin("ptex"), path);
    cr_expect_eq(st, 1, "exit %d: %s", st, err);
    cr_expect(out && strstr(out, "faces           6") && strstr(out, "metadata"), "%s", out);
    cr_expect(err && strstr(err, "is left out"), "%s", err);
    free(out);
    free(err);
    free(b.p);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}
