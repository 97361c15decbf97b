/* obj.c: Wavefront OBJ meshes (see obj.h).
 *
 * One pass over the bytes, a line at a time.  `v` lines append points; `f`
 * lines append a face whose vertex references are resolved at once
 * (negative ones count back from the points read so far) but checked
 * against the final point count only at the end, since nothing in the
 * format forbids a face naming a point defined below it; the line of every
 * face is kept for that message.  `vt` and `vn` lines are only counted, so
 * that the faces' references to them are checked the same way.
 * OpenSubdiv's `t` tags (t NAME A/B/C, then A ints, B floats, C strings)
 * give creases (vertex pairs, 0-based), corners, holes (faces, 0-based) and
 * interpolateboundary, checked against the final counts like faces;
 * creasemethod and smoothtriangles have no counterpart in ry_mesh and are
 * skipped, as is everything else (g, o, s, usemtl, mtllib, curves).
 * The input may be arbitrary bytes: every number is range-checked, every
 * count bounded, and nothing is read past len. */
#include "obj.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "textfile.h"

/* Far beyond any real polygon, small enough that sizes never overflow. */
#define OBJ_MAX_FACE_VERTS 65536
#define OBJ_MAX_ITEMS (INT_MAX / 4)

typedef struct ibuf {
    int *a;
    int n, cap;
} ibuf;

typedef struct fbuf {
    float *a;
    int n, cap;
} fbuf;

static int ibuf_push(ibuf *b, int x)
{
    if (b->n == b->cap) {
        int cap = b->cap ? b->cap * 2 : 256;
        if (b->cap >= OBJ_MAX_ITEMS / 2)
            return -1;
        int *a = realloc(b->a, (size_t)cap * sizeof *a);
        if (!a)
            return -1;
        b->a = a, b->cap = cap;
    }
    b->a[b->n++] = x;
    return 0;
}

static int fbuf_push(fbuf *b, float x)
{
    if (b->n == b->cap) {
        int cap = b->cap ? b->cap * 2 : 768;
        if (b->cap >= OBJ_MAX_ITEMS / 2)
            return -1;
        float *a = realloc(b->a, (size_t)cap * sizeof *a);
        if (!a)
            return -1;
        b->a = a, b->cap = cap;
    }
    b->a[b->n++] = x;
    return 0;
}

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/* Next whitespace-separated token of [*p, end); returns its length (0 at end). */
static size_t token(const char **p, const char *end, const char **tok)
{
    const char *s = *p;
    while (s < end && is_space(*s))
        s++;
    const char *t = s;
    while (t < end && !is_space(*t))
        t++;
    *tok = s;
    *p = t;
    return (size_t)(t - s);
}

static int tok_is(const char *t, size_t n, const char *kw) { return n == strlen(kw) && memcmp(t, kw, n) == 0; }

/* A token as a C string in buf (strtod and strtol need one): 0, or -1
 * when it is empty or does not fit. */
static int tok_copy(const char *t, size_t n, char *buf, size_t size)
{
    if (n == 0 || n >= size)
        return -1;
    memcpy(buf, t, n);
    buf[n] = 0;
    return 0;
}

/* A float token, wholly numeric and finite. */
static int parse_float(const char *t, size_t n, float *out)
{
    char buf[64];
    if (tok_copy(t, n, buf, sizeof buf))
        return -1;
    char *e;
    errno = 0;
    double d = strtod(buf, &e);
    if (*e || !isfinite(d) || fabs(d) > 3.4e38)
        return -1;
    *out = (float)d;
    return 0;
}

/* A v, v/vt, v//vn or v/vt/vn reference: ref[0] the vertex, ref[1] and
 * ref[2] the texture coordinate and normal (0 where absent).  Only the
 * vertex is used, but the others must name lines that exist too: a file
 * whose indices run past its data is damaged, whichever part it is. */
static int parse_ref(const char *t, size_t n, long ref[3])
{
    char buf[96];
    if (tok_copy(t, n, buf, sizeof buf))
        return -1;
    char *e;
    errno = 0;
    ref[0] = strtol(buf, &e, 10);
    ref[1] = ref[2] = 0;
    if (e == buf || errno || ref[0] == 0)
        return -1;
    for (int part = 1; part <= 2 && *e == '/'; part++) {
        char *s = e + 1;
        if (*s == '/' || *s == 0) {
            e = s;
            continue;
        }
        ref[part] = strtol(s, &e, 10);
        if (e == s || errno || ref[part] == 0)
            return -1;
    }
    return *e ? -1 : 0;
}

/* A whole decimal int token. */
static int parse_int_tok(const char *t, size_t n, long *out)
{
    char buf[32];
    if (tok_copy(t, n, buf, sizeof buf))
        return -1;
    char *e;
    errno = 0;
    long v = strtol(buf, &e, 10);
    if (*e || errno)
        return -1;
    *out = v;
    return 0;
}

/* The tags kept; each entry's line, for the checks at the end. */
typedef struct obj_tags {
    ibuf crease_v, crease_line; /* vertex pairs, a line per pair */
    fbuf crease_s;              /* a sharpness per pair */
    ibuf corner_v, corner_line;
    fbuf corner_s;
    ibuf holes, hole_line;
    int boundary;               /* -1: no tag */
} obj_tags;

static void tags_free(obj_tags *g)
{
    free(g->crease_v.a); free(g->crease_line.a); free(g->crease_s.a);
    free(g->corner_v.a); free(g->corner_line.a); free(g->corner_s.a);
    free(g->holes.a); free(g->hole_line.a);
}

/* One `t` line, past its "t": crease, corner, hole and interpolateboundary
 * are kept; other tags are read and dropped. */
static int parse_tag(const char *name, int line, const char *s, const char *eol, obj_tags *g,
                     ry_err *err)
{
    const char *t, *tn;
    size_t nn = token(&s, eol, &tn), n = token(&s, eol, &t);
    long cnt[3];
    char buf[48];
    if (nn == 0 || tok_copy(t, n, buf, sizeof buf))
        return ry_errf(err, RY_EPARSE, "%s:%d: a t tag needs a name and INTS/FLOATS/STRINGS",
                       name, line);
    char tail;
    if (sscanf(buf, "%ld/%ld/%ld%c", &cnt[0], &cnt[1], &cnt[2], &tail) != 3 || cnt[0] < 0 ||
        cnt[1] < 0 || cnt[2] < 0 || cnt[0] > OBJ_MAX_FACE_VERTS * 16L ||
        cnt[1] > OBJ_MAX_FACE_VERTS * 16L)
        return ry_errf(err, RY_EPARSE, "%s:%d: bad t tag counts '%s' (want INTS/FLOATS/STRINGS)",
                       name, line, buf);
    int crease = tok_is(tn, nn, "crease"), corner = tok_is(tn, nn, "corner");
    int hole = tok_is(tn, nn, "hole"), bound = tok_is(tn, nn, "interpolateboundary");
    if ((crease && (cnt[0] % 2 || (cnt[1] != 1 && cnt[1] != cnt[0] / 2))) ||
        (corner && cnt[1] != 1 && cnt[1] != cnt[0]) || (bound && cnt[0] < 1))
        return ry_errf(err, RY_EPARSE, "%s:%d: t %.*s %s: the counts do not fit the tag", name,
                       line, (int)nn, tn, buf);
    long first_int = 0;
    for (long k = 0; k < cnt[0]; k++) {
        long v;
        if (!(n = token(&s, eol, &t)) || parse_int_tok(t, n, &v) || v < 0 || v > OBJ_MAX_ITEMS)
            return ry_errf(err, RY_EPARSE, "%s:%d: t %.*s: %ld indices expected, each 0 or more",
                           name, line, (int)nn, tn, cnt[0]);
        if (k == 0)
            first_int = v;
        ibuf *into = crease ? &g->crease_v : corner ? &g->corner_v : hole ? &g->holes : NULL;
        ibuf *lines = crease ? &g->crease_line : corner ? &g->corner_line : &g->hole_line;
        if (into && (ibuf_push(into, (int)v) || ((!crease || k % 2 == 0) && ibuf_push(lines, line))))
            return ry_errf(err, RY_ENOMEM, "%s:%d: too many tags", name, line);
    }
    float sharp = 0;
    for (long k = 0; k < cnt[1]; k++) {
        if (!(n = token(&s, eol, &t)) || parse_float(t, n, &sharp))
            return ry_errf(err, RY_EPARSE, "%s:%d: t %.*s: %ld finite numbers expected", name,
                           line, (int)nn, tn, cnt[1]);
        if ((crease || corner) && cnt[1] > 1 &&
            fbuf_push(crease ? &g->crease_s : &g->corner_s, sharp))
            return ry_errf(err, RY_ENOMEM, "%s:%d: too many tags", name, line);
    }
    /* one sharpness for all the pairs or corners of the tag */
    long each = crease ? cnt[0] / 2 : cnt[0];
    for (long k = 0; (crease || corner) && cnt[1] == 1 && k < each; k++)
        if (fbuf_push(crease ? &g->crease_s : &g->corner_s, sharp))
            return ry_errf(err, RY_ENOMEM, "%s:%d: too many tags", name, line);
    if (bound) {
        if (first_int > 2)
            return ry_errf(err, RY_EPARSE, "%s:%d: interpolateboundary %ld (want 0, 1 or 2)", name,
                           line, first_int);
        g->boundary = first_int == 0   ? RY_BOUNDARY_NONE
                      : first_int == 1 ? RY_BOUNDARY_EDGE_AND_CORNER
                                       : RY_BOUNDARY_EDGE_ONLY;
    }
    return 0; /* strings (creasemethod, smoothtriangles) need no reading */
}

int ry_obj_parse(const char *name, const char *data, size_t len, ry_mesh *out, ry_err *err)
{
    memset(out, 0, sizeof *out);
    if (!name)
        name = "<obj>";
    fbuf P = {0};
    /* fmax: per face, the largest vt and vn it names, checked at the end */
    ibuf nverts = {0}, verts = {0}, flines = {0}, fmax = {0};
    int rc = 0, line = 0, nvt = 0, nvn = 0;
    obj_tags tags;
    memset(&tags, 0, sizeof tags);
    tags.boundary = -1;
    const char *p = data, *end = data + (data ? len : 0);
    while (p < end && rc == 0) {
        line++;
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (!eol)
            eol = end;
        if (memchr(p, 0, (size_t)(eol - p))) {
            rc = ry_errf(err, RY_EPARSE, "%s:%d: NUL byte in an OBJ line", name, line);
            break;
        }
        const char *s = p, *t;
        p = eol < end ? eol + 1 : end;
        size_t n = token(&s, eol, &t);
        if (n == 0 || t[0] == '#')
            continue;
        if (tok_is(t, n, "v")) {
            for (int c = 0; c < 3 && rc == 0; c++) {
                float x;
                n = token(&s, eol, &t);
                if (parse_float(t, n, &x))
                    rc = ry_errf(err, RY_EPARSE, "%s:%d: v needs three finite numbers", name, line);
                else if (fbuf_push(&P, x))
                    rc = ry_errf(err, RY_ENOMEM, "%s:%d: too many vertices", name, line);
            }
        } else if (tok_is(t, n, "vt") || tok_is(t, n, "vn")) {
            if (++*(t[1] == 't' ? &nvt : &nvn) > OBJ_MAX_ITEMS)
                rc = ry_errf(err, RY_ENOMEM, "%s:%d: too many %.2s lines", name, line, t);
        } else if (tok_is(t, n, "f")) {
            int count = 0, npts = P.n / 3;
            long most[3] = {0, 0, 0};
            while (rc == 0 && (n = token(&s, eol, &t)) > 0) {
                long ref[3], v;
                if (t[0] == '#')
                    break;
                if (parse_ref(t, n, ref)) {
                    rc = ry_errf(err, RY_EPARSE, "%s:%d: bad vertex reference '%.*s'", name, line,
                                 (int)(n < 40 ? n : 40), t);
                    break;
                }
                v = ref[0];
                const int have[3] = {npts, nvt, nvn};
                static const char *const what[3] = {"vertex", "texture coordinate", "normal"};
                for (int part = 0; part < 3 && rc == 0; part++) {
                    if (ref[part] < 0 && -ref[part] > have[part])
                        rc = ry_errf(err, RY_EINVAL, "%s:%d: %s %ld reaches before the first of %d",
                                     name, line, what[part], ref[part], have[part]);
                    else if (ref[part] > OBJ_MAX_ITEMS)
                        rc = ry_errf(err, RY_EINVAL, "%s:%d: %s index %ld is absurd", name, line,
                                     what[part], ref[part]);
                    else if (ref[part] > most[part])
                        most[part] = ref[part];
                }
                if (rc)
                    break;
                if (++count > OBJ_MAX_FACE_VERTS)
                    rc = ry_errf(err, RY_ENOMEM, "%s:%d: face has more than %d vertices", name, line,
                                 OBJ_MAX_FACE_VERTS);
                else if (ibuf_push(&verts, (int)(v < 0 ? npts + v : v - 1)))
                    rc = ry_errf(err, RY_ENOMEM, "%s:%d: too many face vertices", name, line);
            }
            if (rc == 0 && count < 3)
                rc = ry_errf(err, RY_EINVAL, "%s:%d: face has %d vertices, needs at least 3", name, line, count);
            if (rc == 0 && (ibuf_push(&nverts, count) || ibuf_push(&flines, line) ||
                            ibuf_push(&fmax, (int)most[1]) || ibuf_push(&fmax, (int)most[2])))
                rc = ry_errf(err, RY_ENOMEM, "%s:%d: too many faces", name, line);
        }
        else if (tok_is(t, n, "t")) {
            rc = parse_tag(name, line, s, eol, &tags, err);
        }
        /* Anything else is a statement we do not use. */
    }
    int npts = P.n / 3;
    if (rc == 0 && nverts.n == 0)
        rc = ry_errf(err, RY_EPARSE, "%s: no faces", name);
    for (int f = 0, k = 0; rc == 0 && f < nverts.n; k += nverts.a[f], f++)
        for (int i = 0; i < nverts.a[f]; i++)
            if (verts.a[k + i] >= npts) {
                rc = ry_errf(err, RY_EINVAL, "%s:%d: vertex %d does not exist (there are %d)", name,
                             flines.a[f], verts.a[k + i] + 1, npts);
                break;
            }
    for (int f = 0; rc == 0 && f < nverts.n; f++) {
        if (fmax.a[2 * f] > nvt)
            rc = ry_errf(err, RY_EINVAL, "%s:%d: texture coordinate %d does not exist (there are %d)",
                         name, flines.a[f], fmax.a[2 * f], nvt);
        else if (fmax.a[2 * f + 1] > nvn)
            rc = ry_errf(err, RY_EINVAL, "%s:%d: normal %d does not exist (there are %d)", name,
                         flines.a[f], fmax.a[2 * f + 1], nvn);
    }
    for (int k = 0; rc == 0 && k < tags.crease_v.n; k++)
        if (tags.crease_v.a[k] >= npts)
            rc = ry_errf(err, RY_EINVAL, "%s:%d: crease vertex %d does not exist (there are %d)",
                         name, tags.crease_line.a[k / 2], tags.crease_v.a[k], npts);
    for (int k = 0; rc == 0 && k < tags.corner_v.n; k++)
        if (tags.corner_v.a[k] >= npts)
            rc = ry_errf(err, RY_EINVAL, "%s:%d: corner vertex %d does not exist (there are %d)",
                         name, tags.corner_line.a[k], tags.corner_v.a[k], npts);
    for (int k = 0; rc == 0 && k < tags.holes.n; k++)
        if (tags.holes.a[k] >= nverts.n)
            rc = ry_errf(err, RY_EINVAL, "%s:%d: hole face %d does not exist (there are %d)", name,
                         tags.hole_line.a[k], tags.holes.a[k], nverts.n);
    int npairs = tags.crease_v.n / 2;
    int *chain = rc == 0 && npairs ? malloc((size_t)npairs * sizeof *chain) : NULL;
    if (rc == 0 && npairs && !chain)
        rc = ry_errf(err, RY_ENOMEM, "%s: out of memory for creases", name);
    free(flines.a);
    free(fmax.a);
    if (rc) {
        free(P.a);
        free(nverts.a);
        free(verts.a);
        tags_free(&tags);
        return rc;
    }
    for (int k = 0; k < npairs; k++)
        chain[k] = 2; /* each crease of a tag is one edge */
    out->ncreases = npairs;
    out->crease_nverts = chain;
    out->crease_verts = npairs ? tags.crease_v.a : NULL;
    out->crease_sharp = npairs ? tags.crease_s.a : NULL;
    out->ncorners = tags.corner_v.n;
    out->corner_verts = tags.corner_v.n ? tags.corner_v.a : NULL;
    out->corner_sharp = tags.corner_v.n ? tags.corner_s.a : NULL;
    out->nholes = tags.holes.n;
    out->holes = tags.holes.n ? tags.holes.a : NULL;
    if (!npairs) {
        free(tags.crease_v.a);
        free(tags.crease_s.a);
    }
    if (!tags.corner_v.n) {
        free(tags.corner_v.a);
        free(tags.corner_s.a);
    }
    if (!tags.holes.n)
        free(tags.holes.a);
    free(tags.crease_line.a);
    free(tags.corner_line.a);
    free(tags.hole_line.a);
    out->scheme = RY_SCHEME_CATMARK;
    /* no tag: edge-only, as OpenSubdiv's regression harness (and the
     * shared meshes' index) takes it, so its shapes render as it does */
    out->boundary = tags.boundary >= 0 ? (ry_boundary)tags.boundary : RY_BOUNDARY_EDGE_ONLY;
    out->faceindex_base = 0;
    out->nfaces = nverts.n;
    out->nverts = nverts.a;
    out->nindices = verts.n;
    out->verts = verts.a;
    out->npoints = npts;
    out->P = P.a;
    return 0;
}

int ry_obj_load(const char *path, ry_mesh *out, ry_err *err)
{
    memset(out, 0, sizeof *out);
    size_t n;
    char *buf = ry_text_read(path, NULL, &n, err);
    if (!buf)
        return err ? err->code : RY_EIO;
    int rc = ry_obj_parse(path, buf, n, out, err);
    free(buf);
    return rc;
}
