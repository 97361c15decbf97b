/* t_ptex_read.c: the Ptex reader and cache against the public library's
 * own readings of every reference and legacy file.
 *
 * Every *.ptx under ../shared/ptex-reference and ../shared/ptex-legacy is
 * found by walking the directories (so held-out files of the same kinds
 * are covered too).  For each one: `ptex info --json` must equal
 * NAME.info.json field for field, and every row of NAME.levels.tsv (face,
 * resolution, premultiply) must give the same FNV-1a 64 hash, block kind
 * and sample texels through ptx_texture_data.  The cache tests then stream
 * the same rows through small memory and open-file limits and several
 * threads: the numbers must not change, and the limits must hold. */
#include <criterion/criterion.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "json.h"
#include "ptex.h"
#include "testutil.h"

/* --- files ------------------------------------------------------------------ */

/* Every .ptx under ../shared/<sub>, sorted. */
static tu_list find_ptx(const char *sub)
{
    tu_list l = {0};
    tu_find_files(tu_shared(sub), ".ptx", &l);
    return l;
}

/* NAME.ptx -> NAME<ext> (malloc'd). */
static char *sidecar(const char *ptx, const char *ext)
{
    size_t n = strlen(ptx) - 4;
    char *s = malloc(n + strlen(ext) + 1);
    memcpy(s, ptx, n);
    strcpy(s + n, ext);
    return s;
}

static long file_size(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 ? (long)st.st_size : -1;
}

/* --- levels.tsv -------------------------------------------------------------- */

#define MAXCH 16

typedef struct lvrow {
    int face, u, v, pm, cblk, tblk;
    uint64_t hash;
    int n00, nmid;
    double t00[MAXCH], tmid[MAXCH];
} lvrow;

typedef struct lvtable {
    lvrow *r;
    int n;
} lvtable;

static int parse_floats(const char *s, double *out)
{
    int n = 0;
    while (*s && n < MAXCH) {
        char *end;
        out[n++] = strtod(s, &end);
        if (end == s)
            return -1;
        s = end;
        if (*s == ',')
            s++;
        else
            break;
    }
    return n;
}

/* Parses the rows of a levels.tsv text (the file or `ptex levels` output). */
static lvtable parse_levels(const char *text)
{
    lvtable t = {0};
    int cap = 0;
    const char *p = text;
    while (p && *p) {
        const char *nl = strchr(p, '\n');
        size_t len = nl ? (size_t)(nl - p) : strlen(p);
        char line[4096];
        if (len >= sizeof line)
            len = sizeof line - 1;
        memcpy(line, p, len);
        line[len] = 0;
        p = nl ? nl + 1 : NULL;
        if (!line[0] || line[0] == '#' || !strncmp(line, "faceid", 6))
            continue;
        char *col[9];
        int nc = 0;
        for (char *s = line; nc < 9;) {
            col[nc++] = s;
            char *tab = strchr(s, '\t');
            if (!tab)
                break;
            *tab = 0;
            s = tab + 1;
        }
        cr_assert_eq(nc, 9, "levels row with %d columns", nc);
        if (t.n == cap) {
            cap = cap ? 2 * cap : 256;
            t.r = realloc(t.r, (size_t)cap * sizeof *t.r);
        }
        lvrow *r = &t.r[t.n++];
        r->face = atoi(col[0]);
        r->u = atoi(col[1]);
        r->v = atoi(col[2]);
        r->pm = atoi(col[3]);
        r->cblk = atoi(col[4]);
        r->tblk = atoi(col[5]);
        r->hash = strtoull(col[6], NULL, 16);
        r->n00 = parse_floats(col[7], r->t00);
        r->nmid = parse_floats(col[8], r->tmid);
    }
    return t;
}

static lvtable read_levels(const char *ptx)
{
    char *path = sidecar(ptx, ".levels.tsv");
    char *text = tu_read_file(path, NULL);
    cr_assert_not_null(text, "cannot read %s", path);
    lvtable t = parse_levels(text);
    cr_assert_gt(t.n, 0, "%s has no rows", path);
    free(text);
    free(path);
    return t;
}

static uint64_t fnv1a64(const uint8_t *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

/* --- caches and warnings ---------------------------------------------------------- */

typedef struct warnings {
    pthread_mutex_t mu;
    int n;
    char first[512];
} warnings;

static void on_warn(void *ud, const char *msg)
{
    warnings *w = ud;
    pthread_mutex_lock(&w->mu);
    if (!w->n++)
        snprintf(w->first, sizeof w->first, "%s", msg);
    pthread_mutex_unlock(&w->mu);
}

static ptx_cache *new_cache(int premult, size_t max_bytes, int max_files, const char *search,
                            warnings *w)
{
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_bytes = max_bytes;
    o.max_open_files = max_files;
    o.premultiply = premult;
    o.search_path = search;
    o.warn = on_warn;
    o.warn_ud = w;
    ptx_cache *c = NULL;
    ptx_err e;
    int rc = ptx_cache_new(&o, &c, &e);
    cr_assert_eq(rc, 0, "ptx_cache_new: %s", e.msg);
    return c;
}

static ptx_texture *open_tex(ptx_cache *c, const char *path)
{
    ptx_texture *t = NULL;
    ptx_err e;
    int rc = ptx_cache_get(c, path, &t, &e);
    cr_assert_eq(rc, 0, "%s: %s", path, e.msg);
    cr_assert_not_null(t);
    return t;
}

static int pixel_size(const ptx_texture *t)
{
    const ptx_info *in = ptx_texture_info(t);
    return ptx_dtype_size(in->datatype) * in->nchannels;
}

/* Reads one row's data; returns the hash, fills kind and the two texels. */
static uint64_t row_hash(ptx_texture *t, const lvrow *r, ptx_data_kind *kind, float *t00,
                         float *tmid)
{
    const ptx_info *in = ptx_texture_info(t);
    int ps = pixel_size(t), w = 1 << r->u, h = 1 << r->v;
    size_t bytes = (size_t)w * h * ps;
    uint8_t *buf = malloc(bytes);
    cr_assert_not_null(buf);
    memset(buf, 0xa5, bytes);
    ptx_err e;
    int rc = ptx_texture_data(t, r->face, r->u, r->v, buf, 0, kind, &e);
    cr_assert_eq(rc, 0, "%s face %d res %d,%d: %s", ptx_texture_path(t), r->face, r->u, r->v, e.msg);
    uint64_t hash = fnv1a64(buf, bytes);
    if (t00)
        ptx_to_float(t00, buf, in->datatype, in->nchannels);
    if (tmid)
        ptx_to_float(tmid, buf + ((size_t)(h / 2) * w + (size_t)(w / 2)) * ps, in->datatype,
                     in->nchannels);
    free(buf);
    return hash;
}

static int close_enough(float got, double want)
{
    if (isnan(want))
        return isnan(got);
    return fabs((double)got - want) <= 1e-7;
}

/* Checks one row fully; returns 0 or 1 (a mismatch, reported). */
static int check_row(ptx_texture *t, const char *path, const lvrow *r)
{
    const ptx_info *in = ptx_texture_info(t);
    ptx_data_kind kind;
    float t00[1024], tmid[1024];
    uint64_t h = row_hash(t, r, &kind, t00, tmid);
    int bad = 0;
    if (h != r->hash) {
        cr_log_error("%s face %d res %d,%d premult %d: hash %016llx, reference %016llx", path,
                     r->face, r->u, r->v, r->pm, (unsigned long long)h, (unsigned long long)r->hash);
        bad = 1;
    }
    if (kind.constant != r->cblk || kind.tiled != r->tblk) {
        cr_log_error("%s face %d res %d,%d premult %d: constant/tiled %d/%d, reference %d/%d", path,
                     r->face, r->u, r->v, r->pm, kind.constant, kind.tiled, r->cblk, r->tblk);
        bad = 1;
    }
    int n = in->nchannels < MAXCH ? in->nchannels : MAXCH;
    if (r->n00 != n || r->nmid != n) {
        cr_log_error("%s face %d: reference texels have %d/%d values for %d channels", path, r->face,
                     r->n00, r->nmid, in->nchannels);
        return 1;
    }
    for (int c = 0; c < n; c++)
        if (!close_enough(t00[c], r->t00[c]) || !close_enough(tmid[c], r->tmid[c])) {
            cr_log_error("%s face %d res %d,%d premult %d channel %d: texels %.9g %.9g, reference "
                         "%.9g %.9g", path, r->face, r->u, r->v, r->pm, c, t00[c], tmid[c],
                         r->t00[c], r->tmid[c]);
            bad = 1;
            break;
        }
    return bad;
}

static tu_list all_files(void)
{
    tu_list ref = find_ptx("ptex-reference"), leg = find_ptx("ptex-legacy");
    cr_assert_gt(ref.n, 0, "no .ptx files in ../shared/ptex-reference");
    cr_assert_gt(leg.n, 0, "no .ptx files in ../shared/ptex-legacy");
    for (int i = 0; i < leg.n; i++)
        tu_list_add(&ref, leg.v[i]);
    tu_list_free(&leg);
    return ref;
}

/* --- JSON comparison ----------------------------------------------------------------- */

static const char *jtype(json_type t)
{
    static const char *n[] = {"null", "false", "true", "number", "string", "array", "object"};
    return n[t];
}

/* 0 when got equals want (numbers as doubles, exactly); else a message. */
static int jcmp(const json_value *got, const json_value *want, const char *where, char *msg,
                size_t cap)
{
    char sub[512];
    if (!got) {
        snprintf(msg, cap, "%s: missing", where);
        return 1;
    }
    int bools = (got->type == JSON_TRUE || got->type == JSON_FALSE) &&
                (want->type == JSON_TRUE || want->type == JSON_FALSE);
    if (got->type != want->type && !bools) {
        snprintf(msg, cap, "%s: %s, reference has %s", where, jtype(got->type), jtype(want->type));
        return 1;
    }
    switch (want->type) {
    case JSON_NULL:
        return 0;
    case JSON_TRUE:
    case JSON_FALSE:
        if (got->type != want->type) {
            snprintf(msg, cap, "%s: %s, reference %s", where, jtype(got->type), jtype(want->type));
            return 1;
        }
        return 0;
    case JSON_NUMBER:
        if (got->num == want->num || (isnan(got->num) && isnan(want->num)))
            return 0;
        snprintf(msg, cap, "%s: %.17g, reference %.17g", where, got->num, want->num);
        return 1;
    case JSON_STRING:
        if (got->len == want->len && !memcmp(got->str, want->str, want->len))
            return 0;
        snprintf(msg, cap, "%s: \"%.60s\", reference \"%.60s\"", where, got->str, want->str);
        return 1;
    case JSON_ARRAY:
        if (got->n != want->n) {
            snprintf(msg, cap, "%s: %d elements, reference %d", where, got->n, want->n);
            return 1;
        }
        for (int i = 0; i < want->n; i++) {
            snprintf(sub, sizeof sub, "%s[%d]", where, i);
            if (jcmp(&got->items[i], &want->items[i], sub, msg, cap))
                return 1;
        }
        return 0;
    case JSON_OBJECT:
        if (got->n != want->n) {
            snprintf(msg, cap, "%s: %d members, reference %d", where, got->n, want->n);
            return 1;
        }
        for (int i = 0; i < want->n; i++) {
            snprintf(sub, sizeof sub, "%s.%s", where, want->keys[i]);
            if (jcmp(json_get(got, want->keys[i]), &want->items[i], sub, msg, cap))
                return 1;
        }
        return 0;
    }
    return 0;
}

/* --- the reference readings ------------------------------------------------------------- */

/* Opening a FIFO would wait for a writer that never comes: it is refused
 * as not a regular file at once (the timeout fails a hang). */
Test(ptex_read, a_fifo_is_refused_at_once, .timeout = 10)
{
    char *dir = tu_tmpdir("ptex_fifo"), path[1400];
    snprintf(path, sizeof path, "%s/t.ptx", dir);
    cr_assert_eq(mkfifo(path, 0644), 0);
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    ptx_cache *c;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&o, &c, &e), 0, "%s", e.msg);
    ptx_texture *t = NULL;
    cr_assert_neq(ptx_cache_get(c, path, &t, &e), 0, "a FIFO opened");
    cr_assert(strstr(e.msg, path) && strstr(e.msg, "not a regular file"), "%s", e.msg);
    ptx_cache_free(c);
    unlink(path);
    rmdir(dir);
    free(dir);
}

Test(ptex_read, info_json_matches_the_reference_for_every_file, .timeout = 120)
{
    tu_list files = all_files();
    int bad = 0;
    for (int i = 0; i < files.n; i++) {
        const char *path = files.v[i];
        char *jpath = sidecar(path, ".info.json");
        char err[256];
        json_value *want = json_parse_file(jpath, err, sizeof err);
        cr_assert_not_null(want, "%s: %s", jpath, err);
        char *out = NULL, *errs = NULL;
        int st = tu_run(&out, &errs, "%s info --json '%s'", tu_bin("ptex"), path);
        cr_assert_eq(st, 0, "ptex info --json %s: exit %d: %s", path, st, errs ? errs : "");
        json_value *got = json_parse(out, strlen(out), err, sizeof err);
        cr_assert_not_null(got, "ptex info --json %s printed bad JSON: %s", path, err);
        char msg[1024];
        if (jcmp(got, want, "info", msg, sizeof msg)) {
            cr_log_error("%s: %s", path, msg);
            bad++;
        }
        /* the fields the brief names must be there at all */
        static const char *keys[] = {"meshType", "dataType", "numChannels", "alphaChannel",
                                     "numFaces", "uBorderMode", "vBorderMode", "edgeFilterMode",
                                     "hasEdits", "hasMipMaps", "faces", "meta"};
        for (size_t k = 0; k < sizeof keys / sizeof *keys; k++)
            cr_expect_not_null(json_get(want, keys[k]), "%s lacks %s", jpath, keys[k]);
        cr_expect_eq(json_len(json_get(want, "faces")), (int)json_num(json_get(want, "numFaces"), -1),
                     "%s", jpath);
        json_free(got);
        json_free(want);
        free(out);
        free(errs);
        free(jpath);
    }
    cr_assert_eq(bad, 0, "%d of %d files differ from their info.json", bad, files.n);
    tu_list_free(&files);
}

Test(ptex_read, every_levels_row_hashes_like_the_reference, .timeout = 120)
{
    tu_list files = all_files();
    int bad = 0, rows = 0;
    for (int i = 0; i < files.n; i++) {
        const char *path = files.v[i];
        lvtable lt = read_levels(path);
        warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
        ptx_cache *cs[2] = {new_cache(0, 0, 0, NULL, &w), new_cache(1, 0, 0, NULL, &w)};
        ptx_texture *ts[2] = {open_tex(cs[0], path), open_tex(cs[1], path)};
        int nbad = 0;
        for (int k = 0; k < lt.n; k++) {
            const lvrow *r = &lt.r[k];
            cr_assert(r->pm == 0 || r->pm == 1);
            cr_assert(r->face >= 0 && r->face < ptx_texture_info(ts[0])->nfaces, "%s row %d", path, k);
            nbad += check_row(ts[r->pm], path, r);
            rows++;
        }
        cr_expect_eq(w.n, 0, "%s: %d warnings, first: %s", path, w.n, w.first);
        if (nbad)
            cr_log_error("%s: %d of %d rows differ", path, nbad, lt.n);
        bad += nbad;
        for (int k = 0; k < 2; k++) {
            ptx_texture_release(ts[k]);
            ptx_cache_free(cs[k]);
        }
        free(lt.r);
    }
    cr_assert_eq(bad, 0, "%d of %d levels rows differ", bad, rows);
    tu_list_free(&files);
}

static int row_key_cmp(const void *a, const void *b)
{
    const lvrow *x = a, *y = b;
    if (x->face != y->face)
        return x->face - y->face;
    if (x->pm != y->pm)
        return x->pm - y->pm;
    if (x->u != y->u)
        return x->u - y->u;
    return x->v - y->v;
}

/* The texel (u, v) of a `ptex dump` (rows of constant v, texels two
 * spaces apart, channels by commas) into out; its channel count. */
static int dump_texel(const char *dump, int u, int v, double *out)
{
    const char *line = strchr(dump, '\n'); /* past the # line */
    for (int k = 0; line && k < v; k++)
        line = strchr(line + 1, '\n');
    if (!line)
        return -1;
    const char *t = line + 1;
    for (int k = 0; k < u && t; k++) {
        t = strstr(t, "  ");
        if (t)
            t += 2;
    }
    return t ? parse_floats(t, out) : -1;
}

/* `ptex dump --face F --res U,V` prints, at every full-resolution and
 * reduced level the reference lists (premultiply off), the texels (0, 0)
 * and (u/2, v/2) the public library's getData gave. */
Test(ptex_read, ptex_dump_prints_the_reference_texels, .timeout = 120)
{
    tu_list files = find_ptx("ptex-reference");
    int checked = 0;
    for (int i = 0; i < files.n; i++) {
        const char *path = files.v[i];
        lvtable want = read_levels(path);
        for (int k = 0; k < want.n; k++) {
            const lvrow *r = &want.r[k];
            /* the full resolution of each face, and one reduction */
            if (r->pm || (k > 0 && want.r[k - 1].face == r->face && want.r[k - 1].pm == 0 &&
                          (k < 2 || want.r[k - 2].face == r->face)))
                continue;
            char *out = NULL, *errs = NULL;
            int st = tu_run(&out, &errs, "%s dump '%s' --face %d --res %d,%d", tu_bin("ptex"),
                            path, r->face, r->u, r->v);
            cr_assert_eq(st, 0, "ptex dump %s face %d: exit %d: %s", path, r->face, st, errs);
            double t[MAXCH];
            int n = dump_texel(out, 0, 0, t);
            cr_assert_eq(n, r->n00, "%s face %d res %d,%d: %d channels at (0, 0)", path, r->face,
                         r->u, r->v, n);
            for (int c = 0; c < n; c++)
                cr_assert_float_eq(t[c], r->t00[c], 1e-7, "%s face %d res %d,%d texel 0,0", path,
                                   r->face, r->u, r->v);
            n = dump_texel(out, (1 << r->u) / 2, (1 << r->v) / 2, t);
            cr_assert_eq(n, r->nmid, "%s face %d res %d,%d: %d channels at the middle", path,
                         r->face, r->u, r->v, n);
            for (int c = 0; c < n; c++)
                cr_assert_float_eq(t[c], r->tmid[c], 1e-7, "%s face %d res %d,%d middle texel",
                                   path, r->face, r->u, r->v);
            checked++;
            free(out);
            free(errs);
        }
        free(want.r);
    }
    cr_assert_gt(checked, 100, "only %d dumps checked", checked);
    /* --res is two numbers */
    char *errs = NULL;
    int st = tu_run(NULL, &errs, "%s dump '%s' --face 0 --res 1,2,3", tu_bin("ptex"), files.v[0]);
    cr_assert_eq(st, 2, "--res 1,2,3: exit %d: %s", st, errs);
    free(errs);
    /* finer than the face: said so, not "out of memory" for a 2^18-square buffer */
    st = tu_run(NULL, &errs, "%s dump '%s' --face 0 --res 18,18", tu_bin("ptex"), files.v[0]);
    cr_assert_eq(st, 1, "--res 18,18: exit %d: %s", st, errs);
    cr_assert(strstr(errs, "has no resolution 18,18"), "%s", errs);
    free(errs);
    /* a triangle's reductions are square: 2,3 is none of them */
    st = tu_run(NULL, &errs, "%s dump '%s' --face 0 --res 2,3", tu_bin("ptex"),
                tu_shared("ptex-reference/tetra_tri_f32_rgb_mip.ptx"));
    cr_assert_eq(st, 1, "triangle --res 2,3: exit %d: %s", st, errs);
    cr_assert(strstr(errs, "is a triangle, whose resolutions are square"), "%s", errs);
    free(errs);
    tu_list_free(&files);
}

Test(ptex_read, ptex_levels_prints_the_reference_rows, .timeout = 120)
{
    tu_list files = all_files();
    for (int i = 0; i < files.n; i++) {
        const char *path = files.v[i];
        lvtable want = read_levels(path);
        char *out = NULL, *errs = NULL;
        int st = tu_run(&out, &errs, "%s levels '%s'", tu_bin("ptex"), path);
        cr_assert_eq(st, 0, "ptex levels %s: exit %d: %s", path, st, errs ? errs : "");
        cr_expect(!errs || !*errs, "ptex levels %s wrote to stderr: %s", path, errs);
        lvtable got = parse_levels(out);
        cr_assert_eq(got.n, want.n, "%s: ptex levels printed %d rows, the reference has %d", path,
                     got.n, want.n);
        qsort(got.r, (size_t)got.n, sizeof *got.r, row_key_cmp);
        qsort(want.r, (size_t)want.n, sizeof *want.r, row_key_cmp);
        for (int k = 0; k < want.n; k++) {
            const lvrow *g = &got.r[k], *r = &want.r[k];
            cr_assert_eq(row_key_cmp(g, r), 0, "%s: row set differs at face %d res %d,%d premult %d "
                         "(reference face %d res %d,%d premult %d)", path, g->face, g->u, g->v,
                         g->pm, r->face, r->u, r->v, r->pm);
            cr_assert(g->hash == r->hash && g->cblk == r->cblk && g->tblk == r->tblk,
                      "%s face %d res %d,%d premult %d: printed %016llx %d/%d, reference "
                      "%016llx %d/%d", path, r->face, r->u, r->v, r->pm,
                      (unsigned long long)g->hash, g->cblk, g->tblk, (unsigned long long)r->hash,
                      r->cblk, r->tblk);
            cr_assert(g->n00 == r->n00 && g->nmid == r->nmid, "%s face %d: channel count", path,
                      r->face);
            for (int c = 0; c < r->n00; c++)
                cr_assert(close_enough((float)g->t00[c], r->t00[c]) &&
                          close_enough((float)g->tmid[c], r->tmid[c]),
                          "%s face %d res %d,%d: printed texels differ", path, r->face, r->u, r->v);
        }
        free(got.r);
        free(want.r);
        free(out);
        free(errs);
    }
    tu_list_free(&files);
}

/* --- legacy files ------------------------------------------------------------------------ */

Test(ptex_read, legacy_files_serve_every_face_at_every_resolution, .timeout = 120)
{
    tu_list files = find_ptx("ptex-legacy");
    cr_assert_gt(files.n, 0);
    for (int i = 0; i < files.n; i++) {
        const char *path = files.v[i];
        for (int pm = 0; pm < 2; pm++) {
            warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
            ptx_cache *c = new_cache(pm, 0, 0, NULL, &w);
            ptx_texture *t = open_tex(c, path);
            const ptx_info *in = ptx_texture_info(t);
            cr_assert_eq(in->version, 1, "%s", path);
            cr_assert(in->meshtype == PTX_MESH_TRIANGLE || in->meshtype == PTX_MESH_QUAD, "%s", path);
            cr_assert((unsigned)in->datatype <= PTX_DT_FLOAT, "%s", path);
            cr_assert(in->nchannels >= 1 && in->nchannels <= 64, "%s: %d channels", path,
                      in->nchannels);
            cr_assert(in->alphachan >= -1 && in->alphachan < in->nchannels, "%s: alpha %d", path,
                      in->alphachan);
            cr_assert(in->nfaces >= 1 && in->nfaces < 100000, "%s: %d faces", path, in->nfaces);
            cr_assert(in->nlevels >= 1 && in->nlevels <= 21, "%s: %d levels", path, in->nlevels);
            cr_assert_eq(in->has_mipmaps, in->nlevels > 1, "%s", path);
            cr_assert((unsigned)in->uborder <= 2 && (unsigned)in->vborder <= 2, "%s", path);
            cr_assert((unsigned)in->edgemode <= 1, "%s", path);
            cr_assert_null(ptx_texture_face(t, in->nfaces));
            cr_assert_null(ptx_texture_face(t, -1));
            int ps = pixel_size(t), ncalls = 0;
            for (int f = 0; f < in->nfaces; f++) {
                const ptx_faceinfo *fi = ptx_texture_face(t, f);
                cr_assert(fi->ulog2 >= 0 && fi->ulog2 <= 15 && fi->vlog2 >= 0 && fi->vlog2 <= 15,
                          "%s face %d res %d,%d", path, f, fi->ulog2, fi->vlog2);
                if (in->meshtype == PTX_MESH_TRIANGLE)
                    cr_assert_eq(fi->ulog2, fi->vlog2, "%s: triangle face %d not square", path, f);
                int nsides = in->meshtype == PTX_MESH_TRIANGLE ? 3 : 4;
                for (int k = 0; k < nsides; k++)
                    cr_assert(fi->adjfaces[k] >= -1 && fi->adjfaces[k] < in->nfaces,
                              "%s face %d adjface %d", path, f, fi->adjfaces[k]);
                uint8_t *buf = malloc(((size_t)1 << (fi->ulog2 + fi->vlog2)) * ps);
                for (int u = 0; u <= fi->ulog2; u++)
                    for (int v = 0; v <= fi->vlog2; v++) {
                        ptx_err e;
                        ptx_data_kind kind;
                        int rc = ptx_texture_data(t, f, u, v, buf, 0, &kind, &e);
                        cr_assert_eq(rc, 0, "%s face %d res %d,%d: %s", path, f, u, v, e.msg);
                        ncalls++;
                        if (u == 0 && v == 0) /* 1x1 is the stored average (format 20.9) */
                            cr_assert(!memcmp(buf, ptx_texture_const(t, f), (size_t)ps),
                                      "%s face %d: 1x1 data is not the constant value", path, f);
                        if (fi->flags & PTX_FACE_CONSTANT)
                            cr_assert(kind.constant, "%s: constant face %d", path, f);
                        float px[64];
                        rc = ptx_texture_texel(t, f, (1 << u) - 1, (1 << v) - 1, u, v, 0,
                                               in->nchannels, px, &e);
                        cr_assert_eq(rc, 0, "%s face %d texel: %s", path, f, e.msg);
                        float want[64];
                        ptx_to_float(want, buf + ((size_t)((1 << v) - 1) * (1 << u) + (1 << u) - 1) * ps,
                                     in->datatype, in->nchannels);
                        cr_assert(!memcmp(px, want, sizeof(float) * (size_t)in->nchannels),
                                  "%s face %d res %d,%d: texel differs from data", path, f, u, v);
                    }
                /* one past the face's resolution is refused, not served */
                ptx_err e;
                cr_assert_eq(ptx_texture_data(t, f, fi->ulog2 + 1, fi->vlog2, buf, 0, NULL, &e),
                             PTX_ERANGE, "%s face %d", path, f);
                free(buf);
            }
            cr_assert_gt(ncalls, in->nfaces - 1);
            cr_assert_eq(w.n, 0, "%s premult %d: %d warnings, first: %s", path, pm, w.n, w.first);
            int nm = ptx_meta_count(t);
            for (int k = 0; k < nm; k++) {
                ptx_meta m;
                ptx_err e;
                cr_assert_eq(ptx_meta_get(t, k, &m, &e), 0, "%s meta %d: %s", path, k, e.msg);
                cr_assert(m.key && m.count >= 0 && (unsigned)m.type <= PTX_MT_DOUBLE);
            }
            ptx_texture_release(t);
            ptx_cache_free(c);
        }
    }
    tu_list_free(&files);
}

/* --- the cache ------------------------------------------------------------------------------ */

/* Reference files by decreasing size. */
static tu_list by_size(void)
{
    tu_list l = find_ptx("ptex-reference");
    cr_assert_gt(l.n, 2);
    for (int i = 0; i < l.n; i++)
        for (int j = i + 1; j < l.n; j++)
            if (file_size(l.v[j]) > file_size(l.v[i])) {
                char *s = l.v[i];
                l.v[i] = l.v[j];
                l.v[j] = s;
            }
    return l;
}

static size_t full_face_bytes(ptx_texture *t)
{
    size_t m = 0;
    const ptx_info *in = ptx_texture_info(t);
    for (int f = 0; f < in->nfaces; f++) {
        const ptx_faceinfo *fi = ptx_texture_face(t, f);
        size_t b = ((size_t)1 << (fi->ulog2 + fi->vlog2)) * (size_t)pixel_size(t);
        if (b > m)
            m = b;
    }
    return m;
}

Test(ptex_read, memory_limit_holds_while_streaming_ten_times_over, .timeout = 120)
{
    const size_t max = 256 * 1024, slack = 4096;
    tu_list files = by_size();
    enum { NF = 3 };
    warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
    ptx_cache *c = new_cache(0, max, 0, NULL, &w);
    ptx_texture *ts[NF];
    lvtable lt[NF];
    size_t biggest = 0;
    for (int i = 0; i < NF; i++) {
        ts[i] = open_tex(c, files.v[i]);
        lt[i] = read_levels(files.v[i]);
        size_t b = full_face_bytes(ts[i]);
        biggest = b > biggest ? b : biggest;
    }
    size_t streamed = 0;
    int steps = 0;
    ptx_cache_stats s;
    for (int pass = 0; streamed < 10 * max; pass++) {
        cr_assert_lt(pass, 100, "the rows do not add up to ten times the limit");
        for (int i = 0; i < NF; i++)
            for (int k = 0; k < lt[i].n; k++) {
                const lvrow *r = &lt[i].r[k];
                if (r->pm)
                    continue;
                ptx_data_kind kind;
                uint64_t h = row_hash(ts[i], r, &kind, NULL, NULL);
                cr_assert_eq(h, r->hash, "%s face %d res %d,%d after %zu bytes: wrong data",
                             files.v[i], r->face, r->u, r->v, streamed);
                size_t bytes = ((size_t)1 << (r->u + r->v)) * (size_t)pixel_size(ts[i]);
                const ptx_faceinfo *fi = ptx_texture_face(ts[i], r->face);
                size_t entry = ((size_t)1 << (fi->ulog2 + fi->vlog2)) * (size_t)pixel_size(ts[i]);
                streamed += bytes;
                steps++;
                ptx_cache_stats_get(c, &s);
                cr_assert_leq(s.resident_bytes, max + entry + slack,
                              "step %d (%s face %d res %d,%d): %llu bytes resident, limit %zu + one "
                              "%zu-byte face", steps, files.v[i], r->face, r->u, r->v,
                              (unsigned long long)s.resident_bytes, max, entry);
            }
    }
    ptx_cache_stats_get(c, &s);
    cr_assert_gt(s.evictions, 0, "no evictions after streaming %zu bytes through %zu", streamed, max);
    cr_assert_leq(s.peak_bytes, max + biggest + slack, "peak %llu",
                  (unsigned long long)s.peak_bytes);
    cr_assert_gt(s.misses, (uint64_t)steps / 2, "misses %llu for %d steps",
                 (unsigned long long)s.misses, steps);
    cr_assert_eq(w.n, 0, "%s", w.first);
    cr_log_info("memory limit: %d reads, %zu bytes streamed, %llu evictions, peak %llu", steps,
                streamed, (unsigned long long)s.evictions, (unsigned long long)s.peak_bytes);
    for (int i = 0; i < NF; i++) {
        ptx_texture_release(ts[i]);
        free(lt[i].r);
    }
    ptx_cache_free(c);
    tu_list_free(&files);
}

Test(ptex_read, open_file_limit_closes_and_reopens, .timeout = 120)
{
    tu_list files = find_ptx("ptex-reference");
    enum { NT = 5 };
    cr_assert_geq(files.n, NT);
    warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
    /* a small memory limit too, so that rows keep going back to the files */
    ptx_cache *c = new_cache(0, 64 * 1024, 2, NULL, &w);
    ptx_texture *ts[NT];
    lvtable lt[NT];
    ptx_cache_stats s;
    int maxrows = 0;
    for (int i = 0; i < NT; i++) {
        ts[i] = open_tex(c, files.v[i]);
        lt[i] = read_levels(files.v[i]);
        maxrows = lt[i].n > maxrows ? lt[i].n : maxrows;
        ptx_cache_stats_get(c, &s);
        cr_assert_leq(s.open_files, 2, "%llu files open after opening %d with a limit of 2",
                      (unsigned long long)s.open_files, i + 1);
    }
    for (int k = 0; k < maxrows; k++)
        for (int i = 0; i < NT; i++) {
            if (k >= lt[i].n || lt[i].r[k].pm) /* the cache does not premultiply */
                continue;
            cr_assert_eq(check_row(ts[i], files.v[i], &lt[i].r[k]), 0);
            ptx_cache_stats_get(c, &s);
            cr_assert_leq(s.open_files, 2, "%llu files open, limit 2", (unsigned long long)s.open_files);
        }
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.files_opened, NT);
    cr_assert_gt(s.files_reopened, NT, "only %llu reopens reading %d files round-robin through 2",
                 (unsigned long long)s.files_reopened, NT);
    cr_assert_geq(s.files_closed, s.files_reopened + NT - 2, "closed %llu, reopened %llu",
                  (unsigned long long)s.files_closed, (unsigned long long)s.files_reopened);
    cr_assert_eq(w.n, 0, "%s", w.first);
    cr_log_info("open files: %llu opens, %llu reopens, %llu closes",
                (unsigned long long)s.files_opened, (unsigned long long)s.files_reopened,
                (unsigned long long)s.files_closed);
    for (int i = 0; i < NT; i++) {
        ptx_texture_release(ts[i]);
        free(lt[i].r);
    }
    ptx_cache_free(c);
    tu_list_free(&files);
}

/* Many threads on one cache. */
typedef struct job {
    ptx_texture *t[2][2]; /* [file][premult] */
    lvtable *lt;          /* [2] */
    int seed;
    uint64_t *out[2];     /* per file, per row */
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    for (int fi = 0; fi < 2; fi++) {
        int n = j->lt[fi].n;
        int *order = malloc((size_t)n * sizeof *order);
        for (int k = 0; k < n; k++)
            order[k] = k;
        uint64_t x = 0x9e3779b97f4a7c15ull * (uint64_t)(j->seed + 1);
        for (int k = n - 1; k > 0 && j->seed; k--) {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            int m = (int)(x % (uint64_t)(k + 1));
            int tmp = order[k];
            order[k] = order[m];
            order[m] = tmp;
        }
        for (int k = 0; k < n; k++) {
            const lvrow *r = &j->lt[fi].r[order[k]];
            ptx_data_kind kind;
            j->out[fi][order[k]] = row_hash(j->t[fi][r->pm], r, &kind, NULL, NULL);
        }
        free(order);
    }
    return NULL;
}

Test(ptex_read, threads_get_the_same_data_as_one_thread, .timeout = 180)
{
    tu_list files = by_size();
    /* the largest file and the largest triangle file, both with tiles */
    const char *names[2] = {files.v[0], NULL};
    for (int i = 1; i < files.n && !names[1]; i++)
        if (strstr(files.v[i], "tri"))
            names[1] = files.v[i];
    cr_assert_not_null(names[1]);
    lvtable lt[2] = {read_levels(names[0]), read_levels(names[1])};
    enum { NTH = 4 };
    uint64_t *single[2], *multi[NTH][2];
    for (int round = 0; round < 2; round++) {
        warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
        ptx_cache *c[2] = {new_cache(0, 192 * 1024, 0, NULL, &w), new_cache(1, 192 * 1024, 0, NULL, &w)};
        job jobs[NTH];
        int nth = round == 0 ? 1 : NTH;
        for (int k = 0; k < nth; k++) {
            memset(&jobs[k], 0, sizeof jobs[k]);
            for (int f = 0; f < 2; f++) {
                for (int pm = 0; pm < 2; pm++)
                    jobs[k].t[f][pm] = open_tex(c[pm], names[f]);
                uint64_t *o = calloc((size_t)lt[f].n, sizeof *o);
                jobs[k].out[f] = o;
                if (round == 0)
                    single[f] = o;
                else
                    multi[k][f] = o;
            }
            jobs[k].lt = lt;
            jobs[k].seed = round == 0 ? 0 : k + 1;
        }
        pthread_t th[NTH];
        for (int k = 0; k < nth; k++)
            cr_assert_eq(pthread_create(&th[k], NULL, run_job, &jobs[k]), 0);
        for (int k = 0; k < nth; k++)
            pthread_join(th[k], NULL);
        ptx_cache_stats s;
        ptx_cache_stats_get(c[0], &s);
        cr_assert_gt(s.evictions, 0, "the limit is small enough to evict");
        cr_assert_eq(w.n, 0, "%s", w.first);
        for (int k = 0; k < nth; k++)
            for (int f = 0; f < 2; f++)
                for (int pm = 0; pm < 2; pm++)
                    ptx_texture_release(jobs[k].t[f][pm]);
        ptx_cache_free(c[0]);
        ptx_cache_free(c[1]);
    }
    for (int f = 0; f < 2; f++)
        for (int r = 0; r < lt[f].n; r++) {
            cr_assert_eq(single[f][r], lt[f].r[r].hash, "%s row %d: one thread differs from the "
                         "reference", names[f], r);
            for (int k = 0; k < NTH; k++)
                cr_assert_eq(multi[k][f][r], single[f][r], "%s row %d: thread %d differs", names[f],
                             r, k);
        }
    for (int f = 0; f < 2; f++) {
        free(single[f]);
        for (int k = 0; k < NTH; k++)
            free(multi[k][f]);
        free(lt[f].r);
    }
    tu_list_free(&files);
}

Test(ptex_read, counters_move_as_documented)
{
    const char *path = tu_shared("ptex-reference/cube_u8_rgb_mip.ptx");
    warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
    ptx_cache *c = new_cache(0, 0, 0, NULL, &w);
    ptx_cache_stats s0, s;
    ptx_cache_stats_get(c, &s0);
    cr_assert(s0.files_opened == 0 && s0.read_calls == 0 && s0.hits == 0 && s0.misses == 0 &&
              s0.resident_bytes == 0);
    ptx_texture *t = open_tex(c, path);
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.files_opened, 1);
    cr_assert_eq(s.open_files, 1);
    cr_assert_gt(s.read_calls, 0);
    cr_assert_gt(s.bytes_read, 64);
    cr_assert_lt(s.bytes_read, (uint64_t)file_size(path) / 4,
                 "opening should read only the header and tables, read %llu of %ld bytes",
                 (unsigned long long)s.bytes_read, file_size(path));
    /* the face table and the constant block (no edits in this file) */
    cr_assert_eq(s.blocks_inflated, 2);
    cr_assert(s.hits == 0 && s.misses == 0 && s.resident_bytes == 0);

    /* a second get of the same file opens nothing */
    ptx_texture *t2 = open_tex(c, path);
    cr_assert_eq(t2, t);
    ptx_texture_release(t2);
    ptx_cache_stats_get(c, &s0);
    cr_assert_eq(s0.files_opened, 1);
    cr_assert_eq(s0.read_calls, s.read_calls);

    /* face 0 (32x32, not constant) at full resolution: a miss that reads
     * level 0's face headers and the face block */
    const ptx_faceinfo *fi = ptx_texture_face(t, 0);
    cr_assert(fi->ulog2 == 5 && fi->vlog2 == 5 && !(fi->flags & PTX_FACE_CONSTANT));
    lvrow r = {.face = 0, .u = 5, .v = 5};
    ptx_data_kind kind;
    uint64_t h1 = row_hash(t, &r, &kind, NULL, NULL);
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.misses, 1);
    cr_assert_eq(s.hits, 0);
    cr_assert_eq(s.blocks_inflated, s0.blocks_inflated + 2);
    cr_assert_gt(s.bytes_read, s0.bytes_read);
    cr_assert_gt(s.read_calls, s0.read_calls);
    cr_assert_geq(s.resident_bytes, 32 * 32 * 3);

    /* the same again: a hit, no I/O */
    s0 = s;
    uint64_t h2 = row_hash(t, &r, &kind, NULL, NULL);
    cr_assert_eq(h1, h2);
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.hits, s0.hits + 1);
    cr_assert_eq(s.misses, s0.misses);
    cr_assert(s.read_calls == s0.read_calls && s.bytes_read == s0.bytes_read &&
              s.blocks_inflated == s0.blocks_inflated);

    /* (4,5) is made from the resident full resolution: a miss, a hit, no I/O */
    s0 = s;
    r.u = 4;
    row_hash(t, &r, &kind, NULL, NULL);
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.misses, s0.misses + 1);
    cr_assert_eq(s.hits, s0.hits + 1);
    cr_assert_eq(s.read_calls, s0.read_calls);

    /* (4,4) is stored in level 1: its face headers and the block */
    s0 = s;
    r.v = 4;
    row_hash(t, &r, &kind, NULL, NULL);
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.misses, s0.misses + 1);
    cr_assert_eq(s.blocks_inflated, s0.blocks_inflated + 2);

    /* face 4 is constant: served from the constant block, no I/O */
    cr_assert(ptx_texture_face(t, 4)->flags & PTX_FACE_CONSTANT);
    s0 = s;
    lvrow rc4 = {.face = 4, .u = 4, .v = 4};
    row_hash(t, &rc4, &kind, NULL, NULL);
    cr_assert(kind.constant);
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.misses, s0.misses + 1);
    cr_assert_eq(s.read_calls, s0.read_calls);
    row_hash(t, &rc4, &kind, NULL, NULL);
    ptx_cache_stats_get(c, &s0);
    cr_assert_eq(s0.hits, s.hits + 1);

    cr_assert_eq(s0.evictions, 0);
    cr_assert_geq(s0.peak_bytes, s0.resident_bytes);
    cr_assert_eq(s0.files_reopened, 0);
    cr_assert_eq(s0.files_closed, 0);
    cr_assert_eq(w.n, 0);
    ptx_texture_release(t);
    ptx_cache_free(c);
}

/* --- search path and remembered failures ---------------------------------------------------- */

Test(ptex_read, search_path_finds_relative_names)
{
    warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
    char sp[2048];
    snprintf(sp, sizeof sp, "/nonexistent/dir::%s", tu_shared("ptex-reference"));
    ptx_cache *c = new_cache(0, 0, 0, sp, &w);
    const char *name = "cube_u8_rgb_mip.ptx";
    cr_assert(!tu_exists(name), "run from the project root, where %s is not", name);
    ptx_texture *t = open_tex(c, name);
    cr_assert_eq(ptx_texture_info(t)->nfaces, 6);
    cr_assert(strstr(ptx_texture_path(t), "ptex-reference/cube_u8_rgb_mip.ptx"), "%s",
              ptx_texture_path(t));
    lvtable lt = read_levels(tu_shared("ptex-reference/cube_u8_rgb_mip.ptx"));
    for (int k = 0; k < lt.n; k++)
        if (!lt.r[k].pm)
            cr_assert_eq(check_row(t, name, &lt.r[k]), 0);
    free(lt.r);
    ptx_texture_release(t);
    ptx_cache_free(c);

    /* without the search path the same name is not found */
    c = new_cache(0, 0, 0, NULL, &w);
    ptx_texture *t3 = NULL;
    ptx_err e;
    cr_assert_neq(ptx_cache_get(c, name, &t3, &e), 0);
    cr_assert_null(t3);
    cr_assert(strstr(e.msg, name), "%s", e.msg);
    ptx_cache_free(c);
}

Test(ptex_read, missing_file_fails_by_name_and_is_remembered)
{
    warnings w = {PTHREAD_MUTEX_INITIALIZER, 0, ""};
    char *dir = tu_tmpdir("ptex_missing");
    cr_assert_not_null(dir);
    char path[1400];
    snprintf(path, sizeof path, "%s/later.ptx", dir);
    ptx_cache *c = new_cache(0, 0, 0, dir, &w);
    ptx_texture *t = NULL;
    ptx_err e1, e2;
    memset(&e1, 0, sizeof e1);
    memset(&e2, 0, sizeof e2);
    int rc1 = ptx_cache_get(c, path, &t, &e1);
    cr_assert_neq(rc1, 0);
    cr_assert_null(t);
    cr_assert(strstr(e1.msg, "later.ptx"), "message does not name the file: %s", e1.msg);
    cr_assert_eq(e1.code, rc1);

    /* the file appears (a link to a reference file, read in place); the
     * cache still answers with the remembered failure */
    char target[PATH_MAX];
    cr_assert_not_null(realpath(tu_shared("ptex-reference/cube_u8_rgb_mip.ptx"), target));
    cr_assert_eq(symlink(target, path), 0);
    int rc2 = ptx_cache_get(c, path, &t, &e2);
    cr_assert_eq(rc2, rc1);
    cr_assert_null(t);
    cr_assert_str_eq(e2.msg, e1.msg);
    ptx_cache_stats s;
    ptx_cache_stats_get(c, &s);
    cr_assert_eq(s.files_opened, 0);
    ptx_cache_free(c);

    /* a fresh cache opens it */
    c = new_cache(0, 0, 0, NULL, &w);
    t = open_tex(c, path);
    cr_assert_eq(ptx_texture_info(t)->nfaces, 6);
    ptx_texture_release(t);
    ptx_cache_free(c);
    unlink(path);
    rmdir(dir);
    free(dir);
}
