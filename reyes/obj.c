/* obj.c: Wavefront OBJ meshes (see obj.h).
 *
 * One pass over the bytes, a line at a time.  `v` lines append points; `f`
 * lines append a face whose vertex references are resolved at once
 * (negative ones count back from the points read so far) but checked
 * against the final point count only at the end, since nothing in the
 * format forbids a face naming a point defined below it; the line of every
 * face is kept for that message.  `vt` and `vn` lines are only counted, so
 * that the faces' references to them are checked the same way.  Everything
 * else (g, o, s, usemtl, mtllib, OpenSubdiv's `t` tags, curves) is skipped.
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

/* A float token, wholly numeric and finite. */
static int parse_float(const char *t, size_t n, float *out)
{
    char buf[64];
    if (n == 0 || n >= sizeof buf)
        return -1;
    memcpy(buf, t, n);
    buf[n] = 0;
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
    if (n == 0 || n >= sizeof buf)
        return -1;
    memcpy(buf, t, n);
    buf[n] = 0;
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

int ry_obj_parse(const char *name, const char *data, size_t len, ry_mesh *out, ry_err *err)
{
    memset(out, 0, sizeof *out);
    if (!name)
        name = "<obj>";
    fbuf P = {0};
    /* fmax: per face, the largest vt and vn it names, checked at the end */
    ibuf nverts = {0}, verts = {0}, flines = {0}, fmax = {0};
    int rc = 0, line = 0, nvt = 0, nvn = 0;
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
    free(flines.a);
    free(fmax.a);
    if (rc) {
        free(P.a);
        free(nverts.a);
        free(verts.a);
        return rc;
    }
    out->scheme = RY_SCHEME_CATMARK;
    out->boundary = RY_BOUNDARY_EDGE_AND_CORNER;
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
