/* t_ptex_write.c: the Ptex writer against the public library's files.
 *
 * The independent truth is ../shared/ptex-reference: the files the public
 * library wrote, what it reported about them (info.json) and the hashes of
 * what its reader returns (levels.tsv).  Every reference file is read and
 * written again through our writer; the rewrite must read back with the
 * same header, faces and flags, the same data at every listed resolution
 * in both premultiply settings, and, where the bytes can be the same (same
 * zlib at the same level), the same bytes.  Edit mode is checked by
 * rebuilding the edits file byte for byte: its unedited state written
 * fresh, then the same edits appended.  Some checks decode file bytes here
 * in the test, by the format notes, rather than through the reader. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "json.h"
#include "ptex.h"
#include "testutil.h"

/* --- helpers -------------------------------------------------------------------------- */

static const char *ref_path(char *buf, size_t n, const char *name, const char *ext)
{
    snprintf(buf, n, "%s%s.%s", tu_shared("ptex-reference/"), name, ext);
    return buf;
}

static ptx_cache *new_cache(int premult)
{
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.premultiply = premult;
    ptx_cache *c;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&o, &c, &e), 0, "%s", e.msg);
    return c;
}

static ptx_texture *get(ptx_cache *c, const char *path)
{
    ptx_texture *t;
    ptx_err e;
    cr_assert_eq(ptx_cache_get(c, path, &t, &e), 0, "%s", e.msg);
    return t;
}

static int pixelsize(const ptx_info *in) { return ptx_dtype_size(in->datatype) * in->nchannels; }

static uint64_t fnv1a64(const uint8_t *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

static uint8_t *face_data(ptx_texture *t, int f, int u, int v, ptx_data_kind *kind)
{
    size_t n = ((size_t)1 << (u + v)) * pixelsize(ptx_texture_info(t));
    uint8_t *buf = malloc(n);
    ptx_err e;
    cr_assert_eq(ptx_texture_data(t, f, u, v, buf, 0, kind, &e), 0, "%s", e.msg);
    return buf;
}

static ptx_writer_opts opts_of(const ptx_info *in)
{
    ptx_writer_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.meshtype = in->meshtype;
    o.datatype = in->datatype;
    o.nchannels = in->nchannels;
    o.alphachan = in->alphachan;
    o.nfaces = in->nfaces;
    o.mipmaps = in->nlevels > 1;
    o.uborder = in->uborder;
    o.vborder = in->vborder;
    o.edgemode = in->edgemode;
    return o;
}

/* Face f of t as the writer's input: constant value or full-res data. */
static void copy_face(ptx_writer *w, ptx_texture *t, int f)
{
    const ptx_faceinfo *fi = ptx_texture_face(t, f);
    ptx_err e;
    if (fi->flags & PTX_FACE_CONSTANT) {
        cr_assert_eq(ptx_writer_const_face(w, f, fi, ptx_texture_const(t, f), &e), 0, "%s", e.msg);
    } else {
        uint8_t *buf = face_data(t, f, fi->ulog2, fi->vlog2, NULL);
        cr_assert_eq(ptx_writer_face(w, f, fi, buf, 0, &e), 0, "%s", e.msg);
        free(buf);
    }
}

static void copy_meta(ptx_writer *w, ptx_texture *t, int from, int to)
{
    for (int i = from; i < to; i++) {
        ptx_meta m;
        ptx_err e;
        cr_assert_eq(ptx_meta_get(t, i, &m, &e), 0, "%s", e.msg);
        cr_assert_eq(ptx_writer_meta(w, m.key, m.type, m.data, m.count, &e), 0, "%s", e.msg);
    }
}

/* Reads src with premultiply off and writes it to dst: same options, face
 * infos, full-resolution data, constants and metadata. */
static void rewrite(const char *src, const char *dst)
{
    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, src);
    const ptx_info *in = ptx_texture_info(t);
    ptx_writer_opts o = opts_of(in);
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(dst, &o, &w, &e), 0, "%s", e.msg);
    for (int f = 0; f < in->nfaces; f++)
        copy_face(w, t, f);
    copy_meta(w, t, 0, ptx_meta_count(t));
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    ptx_texture_release(t);
    ptx_cache_free(c);
}

static uint16_t rd16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t rd64(const uint8_t *p) { return rd32(p) | (uint64_t)rd32(p + 4) << 32; }

static uint8_t *read_all(const char *path, size_t *len)
{
    uint8_t *d = (uint8_t *)tu_read_file(path, len);
    cr_assert_not_null(d, "cannot read %s", path);
    return d;
}

static void assert_same_bytes(const uint8_t *a, size_t na, const uint8_t *b, size_t nb,
                              const char *what)
{
    size_t i = 0;
    while (i < na && i < nb && a[i] == b[i])
        i++;
    cr_assert(i == na && na == nb, "%s: sizes %zu and %zu, first difference at byte %zu", what,
              na, nb, i);
}

/* --- decoding file bytes in the test (format sections 3-10) ------------------------------ */

typedef struct rawptx {
    const uint8_t *d;
    size_t len;
    int nfaces, nlevels, nch, dt, ps;
    size_t pos_fi, pos_cd, pos_li, pos_ld;
} rawptx;

static void raw_open(rawptx *r, const uint8_t *d, size_t len)
{
    cr_assert(len >= 104 && rd32(d) == 0x78657450, "not a Ptex file");
    r->d = d;
    r->len = len;
    r->dt = (int)rd32(d + 12);
    r->nch = rd16(d + 20);
    r->nlevels = rd16(d + 22);
    r->nfaces = (int)rd32(d + 24);
    r->ps = r->nch * (r->dt == 0 ? 1 : r->dt == 3 ? 4 : 2);
    r->pos_fi = 64 + rd32(d + 28);
    r->pos_cd = r->pos_fi + rd32(d + 32);
    r->pos_li = r->pos_cd + rd32(d + 36);
    r->pos_ld = r->pos_li + rd32(d + 40);
}

static uint8_t *raw_inflate(const rawptx *r, size_t pos, size_t zip, size_t mem)
{
    cr_assert(pos + zip <= r->len, "block past the end");
    uint8_t *out = malloc(mem ? mem : 1);
    uLongf n = mem;
    cr_assert_eq(uncompress(out, &n, r->d + pos, zip), Z_OK, "bad zlib block at %zu", pos);
    cr_assert_eq(n, mem);
    return out;
}

/* The face headers of a level, and where its first face block starts. */
static uint32_t *raw_level(const rawptx *r, int level, size_t *blocks, int *nfaces)
{
    size_t pos = r->pos_ld;
    for (int i = 0; i < level; i++)
        pos += rd64(r->d + r->pos_li + 16 * i);
    const uint8_t *li = r->d + r->pos_li + 16 * level;
    *nfaces = (int)rd32(li + 12);
    uint8_t *raw = raw_inflate(r, pos, rd32(li + 8), (size_t)*nfaces * 4);
    uint32_t *fdh = malloc((size_t)*nfaces * 4);
    for (int i = 0; i < *nfaces; i++)
        fdh[i] = rd32(raw + 4 * i);
    free(raw);
    *blocks = pos + rd32(li + 8);
    return fdh;
}

/* Face f as the file stores it at level 0 (a uint8, untiled face): info,
 * constant-block value and, unless constant, the interleaved texels. */
static uint8_t *raw_face(const rawptx *r, int f, ptx_faceinfo *fi, uint8_t *cval)
{
    cr_assert_eq(r->dt, 0, "raw_face decodes uint8 only");
    uint8_t *fib = raw_inflate(r, r->pos_fi, rd32(r->d + 32), (size_t)r->nfaces * 20);
    const uint8_t *p = fib + 20 * f;
    fi->ulog2 = (int8_t)p[0];
    fi->vlog2 = (int8_t)p[1];
    fi->adjedges = p[2];
    fi->flags = p[3];
    for (int k = 0; k < 4; k++)
        fi->adjfaces[k] = (int32_t)rd32(p + 4 + 4 * k);
    free(fib);
    uint8_t *cd = raw_inflate(r, r->pos_cd, rd32(r->d + 36), (size_t)r->nfaces * r->ps);
    memcpy(cval, cd + (size_t)f * r->ps, (size_t)r->ps);
    free(cd);
    if (fi->flags & PTX_FACE_CONSTANT)
        return NULL;
    size_t pos;
    int n;
    uint32_t *fdh = raw_level(r, 0, &pos, &n);
    for (int i = 0; i < f; i++)
        pos += fdh[i] & 0x3fffffff;
    cr_assert_eq(fdh[f] >> 30, 2u, "face %d: expected a diff-zipped block", f);
    size_t npix = (size_t)1 << (fi->ulog2 + fi->vlog2), nb = npix * r->ps;
    uint8_t *planar = raw_inflate(r, pos, fdh[f] & 0x3fffffff, nb);
    free(fdh);
    uint8_t *out = malloc(nb), prev = 0;
    for (size_t i = 0; i < nb; i++)
        planar[i] = prev = (uint8_t)(prev + planar[i]);
    for (int c = 0; c < r->nch; c++)
        for (size_t i = 0; i < npix; i++)
            out[i * r->nch + c] = planar[c * npix + i];
    free(planar);
    return out;
}

/* --- checks against the reference -------------------------------------------------------- */

/* Header and faces of `path` against NAME.info.json; flag bits in
 * `flagmask` only (the has-edits bit is in-memory, not written). */
static void check_info(const char *path, const char *name, int flagmask)
{
    char jp[1024], msg[256];
    json_value *j = json_parse_file(ref_path(jp, sizeof jp, name, "info.json"), msg, sizeof msg);
    cr_assert_not_null(j, "%s: %s", jp, msg);
    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    const ptx_info *in = ptx_texture_info(t);
    cr_assert_str_eq(in->meshtype == PTX_MESH_QUAD ? "quad" : "triangle",
                     json_str(json_get(j, "meshType")));
    cr_assert_str_eq(ptx_dtype_name(in->datatype), json_str(json_get(j, "dataType")));
    cr_assert_eq(in->nchannels, (int)json_num(json_get(j, "numChannels"), -9));
    cr_assert_eq(in->alphachan, (int)json_num(json_get(j, "alphaChannel"), -9));
    cr_assert_eq(in->nfaces, (int)json_num(json_get(j, "numFaces"), -9));
    cr_assert_str_eq(ptx_border_name(in->uborder), json_str(json_get(j, "uBorderMode")));
    cr_assert_str_eq(ptx_border_name(in->vborder), json_str(json_get(j, "vBorderMode")));
    cr_assert_str_eq(in->edgemode == PTX_EDGE_TANVEC ? "tanvec" : "none",
                     json_str(json_get(j, "edgeFilterMode")));
    cr_assert_eq(in->has_mipmaps, json_bool(json_get(j, "hasMipMaps"), -1));
    cr_assert_eq(in->has_edits, 0, "a rewrite has no edit records");
    const json_value *faces = json_get(j, "faces");
    cr_assert_eq(json_len(faces), in->nfaces);
    for (int f = 0; f < in->nfaces; f++) {
        const json_value *jf = json_at(faces, f);
        const ptx_faceinfo *fi = ptx_texture_face(t, f);
        cr_assert_eq(fi->ulog2, (int)json_num(json_get(jf, "ulog2"), -9), "%s face %d", name, f);
        cr_assert_eq(fi->vlog2, (int)json_num(json_get(jf, "vlog2"), -9), "%s face %d", name, f);
        cr_assert_eq(fi->adjedges, (int)json_num(json_get(jf, "adjedges_byte"), -9),
                     "%s face %d", name, f);
        cr_assert_eq(fi->flags, (int)json_num(json_get(jf, "flags"), -9) & flagmask,
                     "%s face %d flags", name, f);
        for (int k = 0; k < 4; k++)
            cr_assert_eq(fi->adjfaces[k], (int)json_num(json_at(json_get(jf, "adjfaces"), k), -9),
                         "%s face %d edge %d", name, f, k);
    }
    const json_value *meta = json_get(j, "meta");
    cr_assert_eq(ptx_meta_count(t), json_len(meta), "%s metadata count", name);
    for (int i = 0; i < json_len(meta); i++) {
        ptx_meta m;
        ptx_err e;
        cr_assert_eq(ptx_meta_get(t, i, &m, &e), 0, "%s", e.msg);
        const json_value *jm = json_at(meta, i);
        cr_assert_str_eq(m.key, json_str(json_get(jm, "key")));
        cr_assert_str_eq(ptx_meta_type_name(m.type), json_str(json_get(jm, "type")));
        cr_assert_eq(m.count, (int)json_num(json_get(jm, "count"), -9), "%s", m.key);
    }
    ptx_texture_release(t);
    ptx_cache_free(c);
    json_free(j);
}

/* Every NAME.levels.tsv row: data kind and FNV-1a of what the reader
 * returns for `path`, in both premultiply settings.  Rows for faces that
 * `skip` (if given) marks are left out. */
static int check_levels(const char *path, const char *name, const uint8_t *skip)
{
    char tp[1024];
    size_t len;
    char *text = tu_read_file(ref_path(tp, sizeof tp, name, "levels.tsv"), &len);
    cr_assert_not_null(text, "cannot read %s", tp);
    ptx_cache *cs[2] = {new_cache(0), new_cache(1)};
    ptx_texture *ts[2] = {get(cs[0], path), get(cs[1], path)};
    int rows = 0;
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        int f, u, v, pm, kc, kt;
        unsigned long long hash;
        if (sscanf(line, "%d %d %d %d %d %d %llx", &f, &u, &v, &pm, &kc, &kt, &hash) != 7)
            continue; /* the comment and the column names */
        const ptx_faceinfo *fi = ptx_texture_face(ts[0], f);
        cr_assert_not_null(fi, "%s: no face %d", name, f);
        if (skip && skip[f] && (u != fi->ulog2 || v != fi->vlog2))
            continue;
        ptx_data_kind kind;
        uint8_t *buf = face_data(ts[pm], f, u, v, &kind);
        size_t n = ((size_t)1 << (u + v)) * pixelsize(ptx_texture_info(ts[0]));
        cr_assert_eq(fnv1a64(buf, n), (uint64_t)hash, "%s face %d at %d,%d premult %d", name, f,
                     u, v, pm);
        cr_assert_eq(kind.constant, kc, "%s face %d at %d,%d: constant block", name, f, u, v);
        cr_assert_eq(kind.tiled, kt, "%s face %d at %d,%d: tiled block", name, f, u, v);
        free(buf);
        rows++;
    }
    for (int k = 0; k < 2; k++) {
        ptx_texture_release(ts[k]);
        ptx_cache_free(cs[k]);
    }
    free(text);
    return rows;
}

static void remove_dir(char *dir)
{
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    cr_assert_eq(system(cmd), 0);
    free(dir);
}

/* --- round trips of every reference file ------------------------------------------------- */

enum { BYTES_SAME, BYTES_NO_BARRIER, BYTES_EDITS_FOLDED };

static void round_trip(const char *name, int bytes)
{
    char src[1024], dst[1400];
    char *dir = tu_tmpdir("ptexw");
    cr_assert_not_null(dir);
    ref_path(src, sizeof src, name, "ptx");
    snprintf(dst, sizeof dst, "%s/%s.ptx", dir, name);
    rewrite(src, dst);

    /* the edits file: rewriting folds the edits in (section 14), so edited
     * faces get stored reductions and a constant value made from them,
     * where the reference reader made reductions on the fly and the edit
     * record's average from full resolution; those rows cannot match */
    uint8_t skip[64] = {0};
    int flagmask = 0xff;
    if (bytes == BYTES_EDITS_FOLDED) {
        ptx_cache *c = new_cache(0);
        ptx_texture *t = get(c, src);
        for (int f = 0; f < ptx_texture_info(t)->nfaces && f < 64; f++) {
            const ptx_faceinfo *fi = ptx_texture_face(t, f);
            skip[f] = (fi->flags & PTX_FACE_HASEDITS) && !(fi->flags & PTX_FACE_CONSTANT);
        }
        ptx_texture_release(t);
        ptx_cache_free(c);
        flagmask = ~PTX_FACE_HASEDITS;
    }
    check_info(dst, name, flagmask);
    int rows = check_levels(dst, name, skip);
    cr_assert(rows > 20, "%s: only %d rows checked", name, rows);

    size_t na, nb;
    uint8_t *a = read_all(src, &na), *b = read_all(dst, &nb);
    if (bytes == BYTES_SAME) {
        assert_same_bytes(b, nb, a, na, name);
    } else if (bytes == BYTES_NO_BARRIER) {
        /* The reference has no metadata and so no barrier; ours always has
         * one (section 14).  Take our 8 zero bytes out where the metadata
         * would be, and editdatapos back by 8: the rest must be the same. */
        cr_assert_eq(nb, na + 8);
        uint64_t at = rd64(b + 96) - 8;
        cr_assert_eq(rd32(b + 56), 0u, "no small metadata");
        cr_assert_eq(at, na, "the barrier is the last thing in a metadata-less file");
        for (int i = 0; i < 8; i++)
            cr_assert_eq(b[at + i], 0);
        uint8_t pos[8];
        for (int i = 0; i < 8; i++)
            pos[i] = (uint8_t)(at >> 8 * i);
        memcpy(b + 96, pos, 8);
        assert_same_bytes(b, nb - 8, a, na, name);
    }
    free(a);
    free(b);
    remove_dir(dir);
}

Test(ptex_write, round_trip_cube_u8_rgb_mip) { round_trip("cube_u8_rgb_mip", BYTES_SAME); }
Test(ptex_write, round_trip_cube_u8_rgb_nomip) { round_trip("cube_u8_rgb_nomip", BYTES_SAME); }
Test(ptex_write, round_trip_cube_half_rgb_tanvec)
{
    round_trip("cube_half_rgb_tanvec", BYTES_SAME);
}
Test(ptex_write, round_trip_grid4x4_u16_1ch_mip) { round_trip("grid4x4_u16_1ch_mip", BYTES_SAME); }
Test(ptex_write, round_trip_grid4x4_half_rgba_black_periodic)
{
    round_trip("grid4x4_half_rgba_black_periodic", BYTES_SAME);
}
Test(ptex_write, round_trip_fan5_f32_rgba_mip) { round_trip("fan5_f32_rgba_mip", BYTES_SAME); }
Test(ptex_write, round_trip_mixed_tri_pent_u8_rgba_mip)
{
    round_trip("mixed_tri_pent_u8_rgba_mip", BYTES_SAME);
}
Test(ptex_write, round_trip_mixed_tri_pent_half_1ch_nomip)
{
    round_trip("mixed_tri_pent_half_1ch_nomip", BYTES_SAME);
}
Test(ptex_write, round_trip_tetra_tri_f32_rgb_mip)
{
    round_trip("tetra_tri_f32_rgb_mip", BYTES_SAME);
}
Test(ptex_write, round_trip_icosa_tri_u16_rgba_nomip)
{
    round_trip("icosa_tri_u16_rgba_nomip", BYTES_SAME);
}
Test(ptex_write, round_trip_icosa_tri_u8_1ch_mip_differs_only_by_the_barrier)
{
    round_trip("icosa_tri_u8_1ch_mip", BYTES_NO_BARRIER);
}
/* Bytes differ by design: the rewrite folds the edits in. */
Test(ptex_write, round_trip_grid4x4_u8_rgb_edits_folds_the_edits)
{
    round_trip("grid4x4_u8_rgb_edits", BYTES_EDITS_FOLDED);
}

/* --- edit mode ------------------------------------------------------------------------------ */

/* The edits file is its unedited state followed by edit records.  Rebuild
 * the unedited state from the original blocks of the edited faces (still
 * in the file, decoded here) and everything else through the reader, which
 * must give the file's bytes up to editdatapos; then make the same edits
 * (face 5 new data at 16 x 32, face 6 a constant, two metadata items) with
 * ptx_writer_edit, which must give the whole file. */
Test(ptex_write, edits_file_rebuilt_byte_for_byte)
{
    char src[1024], base[1400];
    char *dir = tu_tmpdir("ptexw");
    ref_path(src, sizeof src, "grid4x4_u8_rgb_edits", "ptx");
    snprintf(base, sizeof base, "%s/edits.ptx", dir);
    size_t na;
    uint8_t *a = read_all(src, &na);
    rawptx r;
    raw_open(&r, a, na);
    uint64_t editdatapos = rd64(a + 96);
    cr_assert(editdatapos > 0 && editdatapos < na);

    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, src);
    const ptx_info *in = ptx_texture_info(t);
    ptx_writer_opts o = opts_of(in);
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(base, &o, &w, &e), 0, "%s", e.msg);
    int edited[2], nedited = 0;
    for (int f = 0; f < in->nfaces; f++) {
        if (!(ptx_texture_face(t, f)->flags & PTX_FACE_HASEDITS)) {
            copy_face(w, t, f);
            continue;
        }
        cr_assert_lt(nedited, 2);
        edited[nedited++] = f;
        ptx_faceinfo fi;
        uint8_t cval[16];
        uint8_t *data = raw_face(&r, f, &fi, cval);
        if (data)
            cr_assert_eq(ptx_writer_face(w, f, &fi, data, 0, &e), 0, "%s", e.msg);
        else
            cr_assert_eq(ptx_writer_const_face(w, f, &fi, cval, &e), 0, "%s", e.msg);
        free(data);
    }
    cr_assert_eq(nedited, 2, "the README's two edited faces");
    int nmeta = ptx_meta_count(t);
    copy_meta(w, t, 0, nmeta - 2); /* the README: the edit added two items */
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);

    size_t nb;
    uint8_t *b = read_all(base, &nb);
    uint8_t *expect = malloc(editdatapos);
    memcpy(expect, a, editdatapos);
    memset(expect + 88, 0, 8); /* editdatasize: no edits yet */
    assert_same_bytes(b, nb, expect, editdatapos, "unedited state");
    free(b);
    free(expect);

    cr_assert_eq(ptx_writer_edit(base, &w, &e), 0, "%s", e.msg);
    for (int i = 0; i < nedited; i++)
        copy_face(w, t, edited[i]);
    copy_meta(w, t, nmeta - 2, nmeta);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    b = read_all(base, &nb);
    assert_same_bytes(b, nb, a, na, "edited file");
    free(a);
    free(b);
    ptx_texture_release(t);
    ptx_cache_free(c);
    remove_dir(dir);
}

static uint8_t noise(int f, int x, int y, int ch)
{
    uint32_t h = (uint32_t)f * 73856093u ^ (uint32_t)x * 19349663u ^ (uint32_t)y * 83492791u ^
                 (uint32_t)ch * 2654435761u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return (uint8_t)h;
}

static uint8_t *noise_face(int f, int u, int v, int nch)
{
    int uw = 1 << u, vw = 1 << v;
    uint8_t *d = malloc((size_t)uw * vw * nch);
    for (int y = 0; y < vw; y++)
        for (int x = 0; x < uw; x++)
            for (int ch = 0; ch < nch; ch++)
                d[((size_t)y * uw + x) * nch + ch] = noise(f, x, y, ch);
    return d;
}

/* Face f of an n x n grid of quads, ids row by row (as the reference grids). */
static ptx_faceinfo grid_face_n(int n, int f, int u, int v)
{
    int row = f / n, col = f % n;
    ptx_faceinfo fi;
    memset(&fi, 0, sizeof fi);
    fi.ulog2 = (int8_t)u;
    fi.vlog2 = (int8_t)v;
    int nb[4] = {row > 0 ? f - n : -1, col < n - 1 ? f + 1 : -1, row < n - 1 ? f + n : -1,
                 col > 0 ? f - 1 : -1};
    for (int k = 0; k < 4; k++) {
        fi.adjfaces[k] = nb[k];
        if (nb[k] >= 0)
            fi.adjedges |= (uint8_t)(((k + 2) % 4) << (2 * k));
    }
    return fi;
}

static ptx_faceinfo grid_face(int f, int u, int v) { return grid_face_n(4, f, u, v); }

static void write_grid(const char *path, int with_meta)
{
    ptx_writer_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.meshtype = PTX_MESH_QUAD;
    o.datatype = PTX_DT_UINT8;
    o.nchannels = 3;
    o.alphachan = -1;
    o.nfaces = 16;
    o.mipmaps = 1;
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    for (int f = 0; f < 16; f++) {
        ptx_faceinfo fi = grid_face(f, 5, 5);
        uint8_t *d = noise_face(f, 5, 5, 3);
        cr_assert_eq(ptx_writer_face(w, f, &fi, d, 0, &e), 0, "%s", e.msg);
        free(d);
    }
    if (with_meta)
        cr_assert_eq(ptx_writer_meta(w, "PtexRef:file", PTX_MT_STRING, "grid", 5, &e), 0, "%s",
                     e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
}

/* The edits of the reference edits file, on a grid of our own. */
static void edit_grid(const char *path)
{
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_edit(path, &w, &e), 0, "%s", e.msg);
    ptx_faceinfo f5 = grid_face(5, 4, 5), f6 = grid_face(6, 3, 3);
    uint8_t *d = noise_face(105, 4, 5, 3);
    cr_assert_eq(ptx_writer_face(w, 5, &f5, d, 0, &e), 0, "%s", e.msg);
    free(d);
    uint8_t px[3] = {10, 20, 30};
    cr_assert_eq(ptx_writer_const_face(w, 6, &f6, px, &e), 0, "%s", e.msg);
    int32_t seven = 7;
    cr_assert_eq(ptx_writer_meta(w, "PtexRef:edit", PTX_MT_STRING, "an edit", 8, &e), 0, "%s",
                 e.msg);
    cr_assert_eq(ptx_writer_meta(w, "edit_int32", PTX_MT_INT32, &seven, 1, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
}

/* What the reader must show after edit_grid (format sections 14, 17). */
static void check_grid_edits(const char *path, int had_meta)
{
    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    const ptx_info *in = ptx_texture_info(t);
    cr_assert(in->has_edits);
    const ptx_faceinfo *f5 = ptx_texture_face(t, 5), *f6 = ptx_texture_face(t, 6);
    cr_assert_eq(f5->flags, PTX_FACE_HASEDITS);
    cr_assert_eq(f5->ulog2, 4);
    cr_assert_eq(f5->vlog2, 5);
    cr_assert_eq(f6->flags, PTX_FACE_HASEDITS | PTX_FACE_CONSTANT);
    cr_assert_eq(f6->ulog2, 3);
    cr_assert_eq(f6->vlog2, 3);
    const uint8_t *c6 = ptx_texture_const(t, 6);
    cr_assert(c6[0] == 10 && c6[1] == 20 && c6[2] == 30);
    cr_assert_eq(ptx_texture_face(t, 4)->flags, 0, "unedited faces keep their flags");

    uint8_t *edit = noise_face(105, 4, 5, 3);
    uint8_t *full = face_data(t, 5, 4, 5, NULL);
    cr_assert_eq(memcmp(full, edit, 16 * 32 * 3), 0, "full resolution is the edit's data");
    /* (3,4): equal steps in u and v, target ulog2 odd: pairs in u of the
     * (4,4) reduction, itself pairs in v of full resolution (section 17);
     * a stored level would hold the old 32 x 32 face instead. */
    uint8_t hv[16 * 16 * 3], expect[8 * 16 * 3];
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16 * 3; x++)
            hv[y * 48 + x] = (uint8_t)((edit[2 * y * 48 + x] + edit[(2 * y + 1) * 48 + x]) >> 1);
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 8; x++)
            for (int ch = 0; ch < 3; ch++) {
                const uint8_t *p = hv + y * 48 + 2 * x * 3 + ch;
                expect[(y * 8 + x) * 3 + ch] = (uint8_t)((p[0] + p[3]) >> 1);
            }
    uint8_t *r34 = face_data(t, 5, 3, 4, NULL);
    cr_assert_eq(memcmp(r34, expect, sizeof expect), 0, "reduction made from the edit data");
    /* (0,0) is the record's constant: the average of full resolution (11.4) */
    float acc[3] = {0, 0, 0};
    for (int i = 0; i < 16 * 32; i++)
        for (int ch = 0; ch < 3; ch++)
            acc[ch] += (float)edit[i * 3 + ch];
    const uint8_t *c5 = ptx_texture_const(t, 5);
    for (int ch = 0; ch < 3; ch++)
        cr_assert_eq(c5[ch], (uint8_t)(int)(acc[ch] * (1.0f / 512.0f)), "channel %d", ch);
    free(edit);
    free(full);
    free(r34);

    /* an unedited face still reads its own data, stored levels included */
    uint8_t *d4 = noise_face(4, 5, 5, 3), *g4 = face_data(t, 4, 5, 5, NULL);
    cr_assert_eq(memcmp(d4, g4, 32 * 32 * 3), 0);
    free(d4);
    free(g4);

    /* metadata: the file's own first, then the edit's, in order */
    int n = ptx_meta_count(t);
    cr_assert_eq(n, had_meta + 2);
    ptx_meta m;
    ptx_err e;
    cr_assert_eq(ptx_meta_get(t, had_meta, &m, &e), 0, "%s", e.msg);
    cr_assert_str_eq(m.key, "PtexRef:edit");
    cr_assert_str_eq((const char *)m.data, "an edit");
    cr_assert_eq(ptx_meta_get(t, had_meta + 1, &m, &e), 0, "%s", e.msg);
    cr_assert_str_eq(m.key, "edit_int32");
    cr_assert_eq(m.type, PTX_MT_INT32);
    cr_assert_eq(m.count, 1);
    cr_assert_eq(*(const int32_t *)m.data, 7);
    ptx_texture_release(t);
    ptx_cache_free(c);
}

Test(ptex_write, edit_a_fresh_grid_like_the_reference_edits)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/grid.ptx", dir);
    write_grid(path, 1);
    size_t n0;
    uint8_t *before = read_all(path, &n0);
    edit_grid(path);
    check_grid_edits(path, 1);
    /* the edit appended, and changed nothing else but editdatasize */
    size_t n1;
    uint8_t *after = read_all(path, &n1);
    cr_assert_gt(n1, n0);
    cr_assert_eq(rd64(after + 88), n1 - n0);
    memcpy(after + 88, before + 88, 8);
    cr_assert_eq(memcmp(after, before, n0), 0);
    free(before);
    free(after);
    remove_dir(dir);
}

/* Our files always carry the barrier, so edits to a file without metadata
 * are read back (with the public library's writer they would be lost). */
Test(ptex_write, edit_a_file_without_metadata)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/grid.ptx", dir);
    write_grid(path, 0);
    size_t n;
    uint8_t *d = read_all(path, &n);
    cr_assert_eq(rd32(d + 56), 0u, "no small metadata");
    cr_assert_eq(rd64(d + 96), n, "editdatapos is the end of the file");
    for (size_t i = n - 8; i < n; i++)
        cr_assert_eq(d[i], 0, "the barrier ends the file");
    free(d);
    edit_grid(path);
    check_grid_edits(path, 0);
    remove_dir(dir);
}

/* A file with no barrier (as the public library writes a file without
 * metadata): the edit writer puts the 8 bytes readers skip before its
 * records. */
Test(ptex_write, edit_a_file_without_a_barrier)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/grid.ptx", dir);
    write_grid(path, 0);
    size_t n;
    uint8_t *d = read_all(path, &n);
    n -= 8; /* drop the barrier: it is the last 8 bytes */
    for (int i = 0; i < 8; i++)
        d[96 + i] = (uint8_t)(n >> 8 * i);
    cr_assert_eq(tu_write_file(path, d, n), 0);
    free(d);
    edit_grid(path);
    check_grid_edits(path, 0);
    size_t n2;
    d = read_all(path, &n2);
    for (size_t i = n; i < n + 8; i++)
        cr_assert_eq(d[i], 0, "8 zero bytes where readers expect the barrier");
    cr_assert_eq(d[n + 8], 0, "then the first face record");
    cr_assert_eq(rd64(d + 88), n2 - n, "editdatasize counts the padding");
    free(d);
    remove_dir(dir);
}

Test(ptex_write, edit_mode_rejects_what_is_not_a_ptex_file)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    ptx_writer *w = (ptx_writer *)1;
    ptx_err e;
    snprintf(path, sizeof path, "%s/none.ptx", dir);
    cr_assert_eq(ptx_writer_edit(path, &w, &e), PTX_EIO);
    cr_assert_null(w);
    cr_assert(strstr(e.msg, "none.ptx"), "%s", e.msg);
    snprintf(path, sizeof path, "%s/text.ptx", dir);
    const char *junk = "this is not a texture, but it is longer than a Ptex header would be....";
    cr_assert_eq(tu_write_file(path, junk, strlen(junk)), 0);
    cr_assert_eq(ptx_writer_edit(path, &w, &e), PTX_EFORMAT);
    cr_assert(strstr(e.msg, "not a Ptex file"), "%s", e.msg);
    remove_dir(dir);
}

/* --- failures: nothing is left behind ------------------------------------------------------ */

static ptx_writer_opts small_opts(void)
{
    ptx_writer_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.meshtype = PTX_MESH_QUAD;
    o.datatype = PTX_DT_UINT8;
    o.nchannels = 3;
    o.alphachan = -1;
    o.nfaces = 2;
    o.mipmaps = 1;
    return o;
}

static int dir_entries(const char *dir)
{
    char *out = NULL;
    int rc = tu_run(&out, NULL, "ls -A '%s' | wc -l", dir);
    int n = rc == 0 && out ? atoi(out) : -1;
    free(out);
    return n;
}

Test(ptex_write, unwritable_places_fail_at_open_with_a_message)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    ptx_writer_opts o = small_opts();
    ptx_writer *w;
    ptx_err e;
    snprintf(path, sizeof path, "%s/no/such/dir/x.ptx", dir);
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), PTX_EIO);
    cr_assert_null(w);
    cr_assert(strstr(e.msg, "x.ptx") && strstr(e.msg, "No such file"), "%s", e.msg);
    /* a regular file where a directory should be: unwritable even for root */
    snprintf(path, sizeof path, "%s/plain", dir);
    cr_assert_eq(tu_write_file(path, "x", 1), 0);
    snprintf(path, sizeof path, "%s/plain/x.ptx", dir);
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), PTX_EIO);
    cr_assert(strstr(e.msg, "Not a directory"), "%s", e.msg);
    if (geteuid() != 0) {
        char ro[1200];
        snprintf(ro, sizeof ro, "%s/ro", dir);
        cr_assert_eq(mkdir(ro, 0555), 0);
        snprintf(path, sizeof path, "%s/x.ptx", ro);
        cr_assert_eq(ptx_writer_open(path, &o, &w, &e), PTX_EIO);
        cr_assert(strstr(e.msg, "Permission denied"), "%s", e.msg);
        cr_assert_eq(dir_entries(ro), 0);
        chmod(ro, 0755);
    }
    cr_assert_eq(dir_entries(dir), 1, "only the plain file");
    remove_dir(dir);
}

Test(ptex_write, an_aborted_writer_leaves_no_file)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    /* the temporary has no name (O_TMPFILE) where the file system allows */
    cr_assert_eq(dir_entries(dir), ptx_writer_tmp_path(w) ? 1 : 0,
                 "nothing but a named temporary while writing");
    cr_assert(!tu_exists(path), "nothing at the target before close");
    ptx_faceinfo fi = grid_face(0, 3, 3);
    fi.adjfaces[1] = fi.adjfaces[2] = -1;
    fi.adjedges = 0;
    uint8_t *d = noise_face(0, 3, 3, 3);
    cr_assert_eq(ptx_writer_face(w, 0, &fi, d, 0, &e), 0, "%s", e.msg);
    free(d);
    ptx_writer_abort(w);
    cr_assert_eq(dir_entries(dir), 0);
    /* same for an edit: the original stays as it was */
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    size_t n0, n1;
    uint8_t *before = read_all(path, &n0);
    cr_assert_eq(ptx_writer_edit(path, &w, &e), 0, "%s", e.msg);
    uint8_t px[3] = {1, 2, 3};
    cr_assert_eq(ptx_writer_const_face(w, 1, &fi, px, &e), 0, "%s", e.msg);
    ptx_writer_abort(w);
    uint8_t *after = read_all(path, &n1);
    cr_assert(n0 == n1 && !memcmp(before, after, n0));
    cr_assert_eq(dir_entries(dir), 1);
    free(before);
    free(after);
    remove_dir(dir);
}

/* A failure at close (here the rename: a directory made at the name after
 * the open) removes the temporary and reports why. */
Test(ptex_write, a_failed_close_removes_the_temporary)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    cr_assert_eq(mkdir(path, 0755), 0); /* rename() never replaces a directory with a file */
    cr_assert_eq(ptx_writer_close(w, &e), PTX_EIO);
    cr_assert(strstr(e.msg, "rename"), "%s", e.msg);
    cr_assert_eq(dir_entries(dir), 1, "only the directory in the way");
    struct stat st;
    cr_assert(stat(path, &st) == 0 && S_ISDIR(st.st_mode));
    remove_dir(dir);
}

/* A directory already at the name is refused when the writer opens, not
 * after a bake's faces are written and the rename fails. */
Test(ptex_write, a_directory_at_the_name_is_refused_at_open)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    cr_assert_eq(mkdir(path, 0755), 0);
    ptx_writer_opts o = small_opts();
    ptx_writer *w = NULL;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), PTX_EIO);
    cr_assert_null(w);
    cr_assert(strstr(e.msg, "is a directory"), "%s", e.msg);
    cr_assert_eq(dir_entries(dir), 1, "nothing but the directory in the way");
    remove_dir(dir);
}

/* The file is renamed into place, so a symbolic link is followed (the
 * link stays, its target is written) and a FIFO, as a device would be, is
 * refused before anything is written. */
Test(ptex_write, a_link_is_written_through_and_a_fifo_is_refused)
{
    char *dir = tu_tmpdir("ptexw"), link[1400], target[1400], fifo[1400];
    snprintf(link, sizeof link, "%s/link.ptx", dir);
    snprintf(target, sizeof target, "%s/target.ptx", dir);
    snprintf(fifo, sizeof fifo, "%s/fifo.ptx", dir);
    cr_assert_eq(symlink("target.ptx", link), 0);
    cr_assert_eq(mkfifo(fifo, 0644), 0);
    ptx_writer_opts o = small_opts();
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(link, &o, &w, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    struct stat st;
    cr_assert(lstat(link, &st) == 0 && S_ISLNK(st.st_mode), "the link was replaced");
    cr_assert(lstat(target, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0, "no target");
    cr_assert_neq(ptx_writer_open(fifo, &o, &w, &e), 0, "a FIFO was accepted");
    cr_assert(strstr(e.msg, fifo) && strstr(e.msg, "not a regular file"), "%s", e.msg);
    cr_assert(lstat(fifo, &st) == 0 && S_ISFIFO(st.st_mode), "the FIFO was replaced");
    cr_assert_eq(dir_entries(dir), 3, "link, target and FIFO, no temporary");
    remove_dir(dir);
}

Test(ptex_write, bad_arguments_are_refused_and_the_writer_goes_on)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer *w;
    ptx_err e;
    struct {
        const char *field;
        int value;
        const char *msg;
    } bad[] = {
        {"nchannels", 0, "channels"},   {"nchannels", 2000, "channels"},
        {"alphachan", 3, "alpha"},      {"alphachan", -2, "alpha"},
        {"nfaces", 0, "faces"},         {"datatype", 4, "data type"},
        {"meshtype", 2, "mesh type"},   {"uborder", 3, "border"},
        {"edgemode", 2, "edge filter"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ptx_writer_opts o = small_opts();
        int *field = !strcmp(bad[i].field, "nchannels")   ? &o.nchannels
                     : !strcmp(bad[i].field, "alphachan") ? &o.alphachan
                     : !strcmp(bad[i].field, "nfaces")    ? &o.nfaces
                     : !strcmp(bad[i].field, "datatype")  ? (int *)&o.datatype
                     : !strcmp(bad[i].field, "meshtype")  ? (int *)&o.meshtype
                     : !strcmp(bad[i].field, "uborder")   ? (int *)&o.uborder
                                                          : (int *)&o.edgemode;
        *field = bad[i].value;
        cr_assert_eq(ptx_writer_open(path, &o, &w, &e), PTX_EINVAL, "%s = %d", bad[i].field,
                     bad[i].value);
        cr_assert(strstr(e.msg, bad[i].msg), "%s = %d: %s", bad[i].field, bad[i].value, e.msg);
    }
    cr_assert_eq(dir_entries(dir), 0);

    ptx_writer_opts o = small_opts();
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    ptx_faceinfo fi = grid_face(0, 3, 3);
    fi.adjfaces[1] = 1;
    fi.adjfaces[2] = -1;
    fi.adjedges = 3 << 2;
    uint8_t *d = noise_face(0, 3, 3, 3);
    ptx_faceinfo big = fi, nb = fi;
    big.ulog2 = 21;
    nb.adjfaces[0] = 2;
    cr_assert_eq(ptx_writer_face(w, 2, &fi, d, 0, &e), PTX_ERANGE);
    cr_assert(strstr(e.msg, "face id 2"), "%s", e.msg);
    cr_assert_eq(ptx_writer_face(w, -1, &fi, d, 0, &e), PTX_ERANGE);
    cr_assert_eq(ptx_writer_face(w, 0, &big, d, 0, &e), PTX_ERANGE);
    cr_assert(strstr(e.msg, "resolution"), "%s", e.msg);
    cr_assert_eq(ptx_writer_face(w, 0, &nb, d, 0, &e), PTX_ERANGE);
    cr_assert(strstr(e.msg, "neighbour 2"), "%s", e.msg);
    cr_assert_eq(ptx_writer_face(w, 0, &fi, d, 10, &e), PTX_EINVAL);
    cr_assert(strstr(e.msg, "stride"), "%s", e.msg);
    cr_assert_eq(ptx_writer_face(w, 0, &fi, NULL, 0, &e), PTX_EINVAL);
    cr_assert_eq(ptx_writer_face(w, 0, NULL, d, 0, &e), PTX_EINVAL);
    char key[256];
    memset(key, 'k', 255);
    key[255] = 0;
    int32_t one = 1;
    cr_assert_eq(ptx_writer_meta(w, key, PTX_MT_INT32, &one, 1, &e), PTX_EINVAL);
    cr_assert(strstr(e.msg, "254"), "%s", e.msg);
    key[254] = 0; /* 254 characters: keysize 255 still fits its u8 */
    cr_assert_eq(ptx_writer_meta(w, key, PTX_MT_INT32, &one, 1, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_meta(w, "", PTX_MT_INT32, &one, 1, &e), PTX_EINVAL);
    cr_assert_eq(ptx_writer_meta(w, "s", PTX_MT_STRING, "abc", 3, &e), PTX_EINVAL);
    cr_assert(strstr(e.msg, "NUL"), "%s", e.msg);
    cr_assert_eq(ptx_writer_meta(w, "n", PTX_MT_INT32, &one, 0, &e), PTX_EINVAL);
    cr_assert_eq(ptx_writer_meta(w, "t", (ptx_metatype)6, &one, 1, &e), PTX_EINVAL);
    /* none of that changed the writer: a good face and close still work */
    cr_assert_eq(ptx_writer_face(w, 0, &fi, d, 0, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    free(d);

    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    cr_assert_eq(ptx_meta_count(t), 1, "only the 254-character key");
    ptx_meta m;
    cr_assert_eq(ptx_meta_get(t, 0, &m, &e), 0, "%s", e.msg);
    cr_assert_eq(strlen(m.key), 254);
    ptx_texture_release(t);
    ptx_cache_free(c);

    /* triangles: square faces, three edges */
    o.meshtype = PTX_MESH_TRIANGLE;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    ptx_faceinfo tri = {3, 2, 0, 0, {-1, -1, -1, -1}};
    d = noise_face(0, 3, 3, 3);
    cr_assert_eq(ptx_writer_face(w, 0, &tri, d, 0, &e), PTX_EINVAL);
    cr_assert(strstr(e.msg, "square"), "%s", e.msg);
    tri.vlog2 = 3;
    tri.adjfaces[0] = 1;
    tri.adjedges = 3;
    cr_assert_eq(ptx_writer_face(w, 0, &tri, d, 0, &e), PTX_EINVAL);
    cr_assert(strstr(e.msg, "no edge 3"), "%s", e.msg);
    ptx_writer_abort(w);
    free(d);
    remove_dir(dir);
}

/* --- what the writer decides -------------------------------------------------------------- */

/* Unwritten faces: constant zero, res 0, no neighbours (section 7);
 * uniform data: a constant face keeping its declared res (8.1); flags
 * the caller may not set are dropped. */
Test(ptex_write, unwritten_and_uniform_faces)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    o.nfaces = 3;
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    ptx_faceinfo fi = {4, 3, 0, PTX_FACE_CONSTANT | PTX_FACE_NBCONSTANT | PTX_FACE_HASEDITS,
                       {-1, -1, -1, -1}};
    uint8_t d[16 * 8 * 3];
    for (int i = 0; i < 16 * 8; i++) {
        d[3 * i] = 200;
        d[3 * i + 1] = 100;
        d[3 * i + 2] = 50;
    }
    cr_assert_eq(ptx_writer_face(w, 1, &fi, d, 0, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);

    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    cr_assert_eq(ptx_texture_info(t)->nlevels, 1, "no face is big enough for a reduction");
    for (int f = 0; f < 3; f += 2) {
        const ptx_faceinfo *u = ptx_texture_face(t, f);
        const uint8_t *cv = ptx_texture_const(t, f);
        cr_assert_eq(u->ulog2, 0);
        cr_assert_eq(u->vlog2, 0);
        cr_assert_eq(u->flags & PTX_FACE_CONSTANT, PTX_FACE_CONSTANT);
        cr_assert(cv[0] == 0 && cv[1] == 0 && cv[2] == 0);
        for (int k = 0; k < 4; k++)
            cr_assert_eq(u->adjfaces[k], -1);
    }
    const ptx_faceinfo *f1 = ptx_texture_face(t, 1);
    /* constant; neighbourhood-constant too, as it has no neighbours and clamp borders */
    cr_assert_eq(f1->flags, PTX_FACE_CONSTANT | PTX_FACE_NBCONSTANT);
    cr_assert_eq(f1->ulog2, 4);
    cr_assert_eq(f1->vlog2, 3);
    const uint8_t *cv = ptx_texture_const(t, 1);
    cr_assert(cv[0] == 200 && cv[1] == 100 && cv[2] == 50);
    ptx_texture_release(t);
    ptx_cache_free(c);
    remove_dir(dir);
}

/* 256 x 256 float RGBA is 1 MiB: k = 4, so 16 tiles of 64 x 64 (section 10);
 * a tile of equal texels is a constant tile.  Its first reduction (256 KiB)
 * is 4 tiles; the second (64 KiB) is not tiled. */
Test(ptex_write, big_faces_are_tiled_by_the_tile_rule)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    o.datatype = PTX_DT_FLOAT;
    o.nchannels = 4;
    o.alphachan = 3;
    o.nfaces = 1;
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    float *d = malloc(256 * 256 * 4 * sizeof *d);
    for (int y = 0; y < 256; y++)
        for (int x = 0; x < 256; x++)
            for (int ch = 0; ch < 4; ch++) {
                int in_tile6 = x / 64 == 2 && y / 64 == 1; /* tile 1 * 4 + 2 */
                d[(y * 256 + x) * 4 + ch] = in_tile6 ? 0.25f : (float)noise(0, x, y, ch) / 255.0f;
            }
    ptx_faceinfo fi = {8, 8, 0, 0, {-1, -1, -1, -1}};
    cr_assert_eq(ptx_writer_face(w, 0, &fi, d, 0, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);

    size_t n;
    uint8_t *b = read_all(path, &n);
    rawptx r;
    raw_open(&r, b, n);
    cr_assert_eq(r.nlevels, 7);
    int expect_tiles[3] = {16, 4, 1};
    for (int level = 0; level < 3; level++) {
        size_t pos;
        int nf;
        uint32_t *fdh = raw_level(&r, level, &pos, &nf);
        cr_assert_eq(nf, 1);
        if (expect_tiles[level] == 1) {
            cr_assert_eq(fdh[0] >> 30, 1u, "level %d: zipped (float), not tiled", level);
            free(fdh);
            continue;
        }
        cr_assert_eq(fdh[0] >> 30, 3u, "level %d: tiled", level);
        cr_assert(b[pos] == 6 && b[pos + 1] == 6, "level %d: tiles of 64 x 64", level);
        int nt = expect_tiles[level];
        uint8_t *th = raw_inflate(&r, pos + 6, rd32(b + pos + 2), (size_t)nt * 4);
        size_t total = 6 + rd32(b + pos + 2);
        for (int i = 0; i < nt; i++) {
            uint32_t h = rd32(th + 4 * i);
            int want_const = level == 0 && i == 6;
            cr_assert_eq(h >> 30, want_const ? 0u : 1u, "level %d tile %d", level, i);
            if (want_const)
                cr_assert_eq(h & 0x3fffffff, 16u, "a constant tile holds one pixel");
            total += h & 0x3fffffff;
        }
        cr_assert_eq(total, fdh[0] & 0x3fffffff, "block size = 6 + header + tiles");
        free(th);
        free(fdh);
    }
    free(b);

    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    ptx_data_kind kind;
    uint8_t *g = face_data(t, 0, 8, 8, &kind);
    cr_assert(kind.tiled);
    cr_assert_eq(memcmp(g, d, 256 * 256 * 16), 0);
    free(g);
    free(face_data(t, 0, 7, 7, &kind));
    cr_assert(kind.tiled, "the stored first reduction is tiled");
    free(face_data(t, 0, 6, 6, &kind));
    cr_assert(!kind.tiled);
    ptx_texture_release(t);
    ptx_cache_free(c);
    free(d);
    remove_dir(dir);
}

/* The other example of section 10: 256 x 256 uint16, one channel is
 * 128 KiB, just at the threshold: 2 tiles of 256 x 128. */
Test(ptex_write, the_smallest_tiled_face)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    o.datatype = PTX_DT_UINT16;
    o.nchannels = 1;
    o.nfaces = 2;
    o.mipmaps = 0;
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    uint16_t *d = malloc(256 * 256 * 2);
    for (int i = 0; i < 256 * 256; i++)
        d[i] = (uint16_t)(noise(1, i, 0, 0) << 8 | noise(2, i, 0, 0));
    ptx_faceinfo fi = {8, 8, 0, 0, {-1, -1, -1, -1}}, fj = {8, 7, 0, 0, {-1, -1, -1, -1}};
    cr_assert_eq(ptx_writer_face(w, 0, &fi, d, 0, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_face(w, 1, &fj, d, 0, &e), 0, "%s", e.msg); /* 64 KiB: untiled */
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    size_t n, pos;
    int nf;
    uint8_t *b = read_all(path, &n);
    rawptx r;
    raw_open(&r, b, n);
    uint32_t *fdh = raw_level(&r, 0, &pos, &nf);
    cr_assert_eq(fdh[0] >> 30, 3u);
    cr_assert(b[pos] == 8 && b[pos + 1] == 7, "tiles of 256 x 128");
    cr_assert_eq(fdh[1] >> 30, 2u, "diff-zipped");
    free(fdh);
    free(b);
    free(d);
    remove_dir(dir);
}

/* Writing a key again replaces the value where it first appeared (13.1);
 * values over 1024 bytes go to the large-metadata section (13.3). */
Test(ptex_write, metadata_replaced_in_place_and_split_by_size)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    int8_t big[1025];
    for (int i = 0; i < 1025; i++)
        big[i] = (int8_t)noise(3, i, 0, 0);
    double dv[2] = {0.5, -2};
    cr_assert_eq(ptx_writer_meta(w, "a", PTX_MT_STRING, "first", 6, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_meta(w, "large", PTX_MT_INT8, big, 1025, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_meta(w, "exact", PTX_MT_INT8, big, 1024, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_meta(w, "b", PTX_MT_DOUBLE, dv, 2, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_meta(w, "a", PTX_MT_STRING, "second", 7, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);

    size_t n;
    uint8_t *b = read_all(path, &n);
    /* the large header holds one record: keysize, "large\0", type, datasize, zipsize */
    cr_assert_eq(rd32(b + 64 + 12), 1u + 6 + 1 + 4 + 4);
    /* small records: a (6 + 2 + 7), exact (6 + 6 + 1024), b (6 + 2 + 16) */
    cr_assert_eq(rd32(b + 60), (6u + 2 + 7) + (6 + 6 + 1024) + (6 + 2 + 16));
    free(b);

    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    const char *keys[] = {"a", "exact", "b", "large"}; /* small in order, then large */
    cr_assert_eq(ptx_meta_count(t), 4);
    for (int i = 0; i < 4; i++) {
        ptx_meta m;
        cr_assert_eq(ptx_meta_get(t, i, &m, &e), 0, "%s", e.msg);
        cr_assert_str_eq(m.key, keys[i]);
        if (i == 0)
            cr_assert_str_eq((const char *)m.data, "second");
        if (i == 1 || i == 3) {
            cr_assert_eq(m.count, i == 1 ? 1024 : 1025);
            cr_assert_eq(memcmp(m.data, big, (size_t)m.count), 0);
        }
        if (i == 2)
            cr_assert(((const double *)m.data)[0] == 0.5 && ((const double *)m.data)[1] == -2);
    }
    ptx_texture_release(t);
    ptx_cache_free(c);
    remove_dir(dir);
}

/* Section 8.2's first oddity: after a corner walk meets a boundary, the
 * counter-clockwise walk starts from the edge the boundary's stored
 * adjedge names (0 here, so edge 3), not from the corner being examined.
 * On a 3 x 3 grid of equal constant faces with the top-right face (8)
 * different and a slit between it and the face above the centre (7), the
 * centre's walk around its top-right corner stops at the slit and the
 * walk back starts from its left edge, so face 8 is never looked at and
 * the centre is flagged; without the slit the walk reaches face 8. */
static int centre_flags(int slit)
{
    char *dir = tu_tmpdir("ptexw"), path[1400];
    snprintf(path, sizeof path, "%s/x.ptx", dir);
    ptx_writer_opts o = small_opts();
    o.nfaces = 9;
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    for (int f = 0; f < 9; f++) {
        ptx_faceinfo fi = grid_face_n(3, f, 2, 2);
        if (slit && (f == 7 || f == 8)) {
            int k = f == 7 ? 1 : 3;
            fi.adjfaces[k] = -1;
            fi.adjedges &= (uint8_t)~(3 << (2 * k));
        }
        uint8_t px[3] = {9, 9, (uint8_t)(f == 8 ? 10 : 9)};
        cr_assert_eq(ptx_writer_const_face(w, f, &fi, px, &e), 0, "%s", e.msg);
    }
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    ptx_cache *c = new_cache(0);
    ptx_texture *t = get(c, path);
    int flags = ptx_texture_face(t, 4)->flags;
    cr_assert_eq(ptx_texture_face(t, 0)->flags, PTX_FACE_CONSTANT | PTX_FACE_NBCONSTANT,
                 "face 0 has only equal faces around its corners");
    cr_assert_eq(ptx_texture_face(t, 8)->flags, PTX_FACE_CONSTANT);
    ptx_texture_release(t);
    ptx_cache_free(c);
    remove_dir(dir);
    return flags;
}

Test(ptex_write, neighbourhood_constant_walk_keeps_the_reference_oddity)
{
    cr_assert_eq(centre_flags(0), PTX_FACE_CONSTANT, "face 8 is a corner neighbour");
    cr_assert_eq(centre_flags(1), PTX_FACE_CONSTANT | PTX_FACE_NBCONSTANT);
}
