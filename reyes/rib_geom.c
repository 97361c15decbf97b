/* rib_geom.c: geometry requests, decoded, validated and handed to ri.c.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Every mesh request ends in one ry_mesh that obeys the invariants scene.h
 * promises: every face has >= 3 vertices, every vertex index is in
 * [0, npoints), "P" holds exactly 3 * npoints floats, every other primitive
 * variable holds as many values as its class asks for (constant 1,
 * uniform nfaces, vertex/varying npoints, facevarying/facevertex nindices,
 * times the size of its type), and tag indices point at real vertices and
 * faces.  Anything else is an error naming the file and line, so nothing
 * downstream ever checks again.
 *
 * A "__faceindex" or "faceid" primitive variable that numbers the faces
 * base, base+1, ... (constant, uniform, or facevarying with one value per
 * face repeated at its corners, as Maya's exporter writes it) becomes
 * faceindex_base; any other numbering stays in prims with a warning. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "obj.h"
#include "polytri.h"
#include "primvar.h"
#include "rib_int.h"

static int oom(ryi_req *q) { return ryi_req_fail(q, NULL, RY_ENOMEM, "out of memory"); }

/* Removes the parameter called name from pl into *out; 1 if found. */
static int take_param(ry_paramlist *pl, const char *name, ry_param *out)
{
    for (int k = pl->n - 1; k >= 0; k--)
        if (strcmp(pl->p[k].name, name) == 0) {
            *out = pl->p[k];
            memmove(&pl->p[k], &pl->p[k + 1], (size_t)(pl->n - k - 1) * sizeof *pl->p);
            pl->n--;
            return 1;
        }
    return 0;
}

/* Takes "P" (or "Pw", divided through) out of pl into m->P / m->npoints. */
static int take_points(ryi_req *q, ry_paramlist *pl, ry_mesh *m)
{
    ry_param p;
    if (take_param(pl, "P", &p)) {
        if (p.decl.type != RY_PT_POINT || p.decl.arraylen != 1) {
            ry_param_free(&p);
            return ryi_req_fail(q, NULL, RY_EPARSE, "\"P\" must be declared point");
        }
        m->P = p.f;
        m->npoints = p.count / 3;
        p.f = NULL;
        ry_param_free(&p);
        return RY_OK;
    }
    if (take_param(pl, "Pw", &p)) {
        if (p.decl.type != RY_PT_HPOINT || p.decl.arraylen != 1) {
            ry_param_free(&p);
            return ryi_req_fail(q, NULL, RY_EPARSE, "\"Pw\" must be declared hpoint");
        }
        int n = p.count / 4;
        float *P = malloc((size_t)(n ? n : 1) * 3 * sizeof *P);
        if (!P) {
            ry_param_free(&p);
            return oom(q);
        }
        for (int k = 0; k < n; k++) {
            float w = p.f[4 * k + 3];
            if (w == 0) {
                free(P);
                ry_param_free(&p);
                return ryi_req_fail(q, NULL, RY_EINVAL, "\"Pw\" point %d has w = 0", k);
            }
            for (int j = 0; j < 3; j++)
                P[3 * k + j] = p.f[4 * k + j] / w;
        }
        m->P = P;
        m->npoints = n;
        ry_param_free(&p);
        return RY_OK;
    }
    return ryi_req_fail(q, NULL, RY_EPARSE, "expected a \"P\" parameter with the vertex positions");
}

/* Integer value of a one-number-per-element variable, or -1 if it has no
 * integral value at k. */
static int int_value(const ry_param *p, int k, int *out)
{
    if (p->i) {
        *out = p->i[k];
        return 0;
    }
    return p->f ? ryi_to_int(p->f[k], out) : -1;
}

static void map_faceindex(ryi_req *q, ry_mesh *m)
{
    static const char *names[] = {"__faceindex", "faceid"};
    for (int nk = 0; nk < 2; nk++) {
        const ry_param *p = ry_paramlist_find(&m->prims, names[nk]);
        if (!p || ry_ptype_size(p->decl.type) != 1 || p->decl.arraylen != 1 || p->s)
            continue;
        int base = 0, ok = int_value(p, 0, &base) == 0, v;
        switch (p->decl.klass) {
        case RY_PC_CONSTANT:
            break;
        case RY_PC_UNIFORM:
            for (int f = 0; ok && f < m->nfaces; f++)
                ok = int_value(p, f, &v) == 0 && (long long)v == (long long)base + f;
            break;
        case RY_PC_FACEVARYING:
        case RY_PC_FACEVERTEX:
            for (int f = 0, c = 0; ok && f < m->nfaces; c += m->nverts[f], f++)
                for (int j = 0; ok && j < m->nverts[f]; j++)
                    ok = int_value(p, c + j, &v) == 0 && (long long)v == (long long)base + f;
            break;
        default:
            ok = 0;
        }
        if (!ok) {
            char detail[64];
            snprintf(detail, sizeof detail, "faceindex:%s", names[nk]);
            ryi_req_warn_once(q, detail,
                              "%s: \"%s\" does not number the faces consecutively; kept as a "
                              "primitive variable, Ptex face ids follow the face order",
                              q->name, names[nk]);
            continue;
        }
        m->faceindex_base = base;
        ry_param tmp;
        if (take_param(&m->prims, names[nk], &tmp))
            ry_param_free(&tmp);
        return;
    }
}

/* Every primitive variable of pl holds as many values as its class asks
 * for on a mesh of these sizes; else an error naming it. */
static int check_counts(ryi_req *q, const ry_paramlist *pl, int nfaces, int npoints, int nindices)
{
    for (int k = 0; k < pl->n; k++) {
        const ry_param *p = &pl->p[k];
        long long per = 1;
        switch (p->decl.klass) {
        case RY_PC_CONSTANT: per = 1; break;
        case RY_PC_UNIFORM: per = nfaces; break;
        case RY_PC_VARYING:
        case RY_PC_VERTEX: per = npoints; break;
        default: per = nindices;
        }
        long long elem = (long long)ry_ptype_size(p->decl.type) * p->decl.arraylen;
        char arr[16] = "";
        if (p->decl.arraylen > 1)
            snprintf(arr, sizeof arr, "[%d]", p->decl.arraylen);
        if ((long long)p->count != per * elem)
            return ryi_req_fail(q, NULL, RY_EINVAL,
                                "\"%s\" (%s %s%s) needs %lld x %lld = %lld values, got %d", p->name,
                                ry_pclass_name(p->decl.klass), ry_ptype_name(p->decl.type), arr, per,
                                elem, per * elem, p->count);
    }
    return RY_OK;
}

/* Shaders see "Cs", "Os", "s", "t", "st" and, where n_ignored is NULL,
 * "N" (primvar.c) as grid variables: say so, once a name, when one of
 * these is given but not read, rather than drop a Maya export's data
 * unseen.  n_ignored says why "N" is not read; the face numbering ones
 * are read (map_faceindex).  Any other name is for a shader parameter,
 * which only the binding knows (ry_shader_warn_unused). */
static void warn_unread(ryi_req *q, const ry_paramlist *pl, const char *n_ignored)
{
    for (int k = 0; k < pl->n; k++) {
        const ry_param *p = &pl->p[k];
        const char *name = p->name;
        int which = ry_pvar_which(p);
        if (!strcmp(name, "__faceindex") || !strcmp(name, "faceid") ||
            ry_primvar_for_shaders(p) || (which >= 0 && (which != RY_PV_N || !n_ignored)))
            continue;
        char detail[96];
        snprintf(detail, sizeof detail, "primvar:%.64s:%.12s", name, n_ignored ? n_ignored : "");
        if (which == RY_PV_N) {
            ryi_req_warn_once(q, detail, "primitive variable \"N\" is ignored %s", n_ignored);
            continue;
        }
        static const char *const standard[][2] = {{"Cs", "color"}, {"Os", "color"},
                                                   {"s", "float"}, {"t", "float"},
                                                   {"st", "float[2]"}, {"N", "normal"}};
        const char *want = NULL;
        for (int s = 0; s < 6; s++)
            if (!strcmp(name, standard[s][0]))
                want = standard[s][1];
        if (want)
            ryi_req_warn_once(q, detail, "primitive variable \"%s\" is declared %s%s, not %s, "
                              "and is ignored", name, ry_ptype_name(p->decl.type),
                              p->decl.arraylen > 1 ? "[]" : "", want);
        else
            ryi_req_warn_once(q, detail, "primitive variable \"%s\" is not used on this "
                              "primitive and is ignored", name);
    }
}

/* Checks faces, indices and the value counts of every primitive variable,
 * and moves P and the primitive variables into m (pl is emptied). */
static int finish_mesh(ryi_req *q, ry_mesh *m, ry_paramlist *pl)
{
    int rc = take_points(q, pl, m);
    if (rc)
        return rc;
    for (int f = 0, c = 0; f < m->nfaces; c += m->nverts[f], f++)
        for (int j = 0; j < m->nverts[f]; j++) {
            int v = m->verts[c + j];
            if (v < 0 || v >= m->npoints)
                return ryi_req_fail(q, NULL, RY_EINVAL,
                                    "face %d names vertex %d, outside [0, %d) (the points in \"P\")",
                                    f, v, m->npoints);
        }
    if ((rc = check_counts(q, pl, m->nfaces, m->npoints, m->nindices)) != 0)
        return rc;
    warn_unread(q, pl,
                m->scheme == RY_SCHEME_BILINEAR
                    ? NULL
                    : "on a subdivision surface: shading uses the limit surface's own normal");
    m->prims = *pl;
    *pl = (ry_paramlist){0};
    map_faceindex(q, m);
    return RY_OK;
}

/* nverts/verts checks shared by every polygonal request; the arrays are
 * moved into m. */
static int set_faces(ryi_req *q, ry_mesh *m, int *nverts, int nfaces, int *verts, int nindices)
{
    m->nverts = nverts;
    m->nfaces = nfaces;
    m->verts = verts;
    m->nindices = nindices;
    if (nfaces == 0)
        return ryi_req_fail(q, NULL, RY_EINVAL, "the mesh has no faces");
    long long sum = 0;
    for (int f = 0; f < nfaces; f++) {
        if (nverts[f] < 3)
            return ryi_req_fail(q, NULL, RY_EINVAL, "face %d has %d vertices; at least 3 are needed",
                                f, nverts[f]);
        sum += nverts[f];
    }
    if (sum != nindices)
        return ryi_req_fail(q, NULL, RY_EINVAL,
                            "the face sizes add up to %lld vertices, but %d vertex indices are given",
                            sum, nindices);
    return RY_OK;
}

static int add_mesh(ryi_req *q, ry_mesh *m)
{
    ry_object obj;
    memset(&obj, 0, sizeof obj);
    obj.kind = RY_GEOM_MESH;
    obj.u.mesh = *m;
    memset(m, 0, sizeof *m);
    return ryi_ri_add_object(q->ri, &q->loc, &obj, q->err);
}

/* ----------------------------------------------------------- tags */

static int append_ints(int **dst, int *n, const int *src, int k)
{
    if (k == 0)
        return 0;
    int *nd = realloc(*dst, (size_t)(*n + k) * sizeof *nd);
    if (!nd)
        return -1;
    memcpy(nd + *n, src, (size_t)k * sizeof *nd);
    *dst = nd;
    *n += k;
    return 0;
}

static int check_verts(ryi_req *q, const char *tag, const ry_mesh *m, const int *v, int n)
{
    for (int k = 0; k < n; k++)
        if (v[k] < 0 || v[k] >= m->npoints)
            return ryi_req_fail(q, NULL, RY_EINVAL, "tag \"%s\" names vertex %d, outside [0, %d)",
                                tag, v[k], m->npoints);
    return RY_OK;
}

static int apply_tag(ryi_req *q, ry_mesh *m, const char *tag, const int *iv, int ni,
                     const float *fv, int nf)
{
    int rc;
    if (strcmp(tag, "interpolateboundary") == 0) {
        int v = ni > 0 ? iv[0] : 1; /* bare tag: the classic "edges and corners" */
        if (v < 0 || v > 2)
            return ryi_req_fail(q, NULL, RY_EINVAL,
                                "interpolateboundary %d: expected 0, 1 (edges and corners) or 2 "
                                "(edges only)",
                                v);
        m->boundary = v == 0 ? RY_BOUNDARY_NONE : v == 1 ? RY_BOUNDARY_EDGE_AND_CORNER
                                                         : RY_BOUNDARY_EDGE_ONLY;
    } else if (strcmp(tag, "facevaryinginterpolateboundary") == 0) {
        m->fvar_boundary = ni > 0 ? iv[0] : 1;
    } else if (strcmp(tag, "crease") == 0) {
        if ((rc = check_verts(q, tag, m, iv, ni)))
            return rc;
        if (ni < 2 || !(nf == 1 || nf == ni - 1))
            return ryi_req_fail(q, NULL, RY_EINVAL,
                                "crease needs >= 2 vertices and 1 sharpness (or one per edge), got "
                                "%d and %d",
                                ni, nf);
        /* One sharpness per edge: split the chain into its edges.  Sizes
         * are known up front, so each array grows once per tag. */
        int chains = nf == 1 ? 1 : ni - 1, len = nf == 1 ? ni : 2;
        int nv = 0;
        for (int k = 0; k < m->ncreases; k++)
            nv += m->crease_nverts[k];
        int *cv = realloc(m->crease_verts, (size_t)(nv + chains * len) * sizeof *cv);
        if (cv)
            m->crease_verts = cv;
        int *cn = realloc(m->crease_nverts, (size_t)(m->ncreases + chains) * sizeof *cn);
        if (cn)
            m->crease_nverts = cn;
        float *cs = realloc(m->crease_sharp, (size_t)(m->ncreases + chains) * sizeof *cs);
        if (cs)
            m->crease_sharp = cs;
        if (!cv || !cn || !cs)
            return oom(q);
        for (int c = 0; c < chains; c++) {
            memcpy(cv + nv + c * len, iv + (nf == 1 ? 0 : c), (size_t)len * sizeof *cv);
            cn[m->ncreases + c] = len;
            cs[m->ncreases + c] = fv[nf == 1 ? 0 : c];
        }
        m->ncreases += chains;
    } else if (strcmp(tag, "corner") == 0) {
        if ((rc = check_verts(q, tag, m, iv, ni)))
            return rc;
        if (!(nf == ni || (nf == 1 && ni >= 1)))
            return ryi_req_fail(q, NULL, RY_EINVAL,
                                "corner needs one sharpness per vertex (or one for all), got %d "
                                "vertices and %d",
                                ni, nf);
        if (ni == 0)
            return RY_OK;
        int *cv = realloc(m->corner_verts, (size_t)(m->ncorners + ni) * sizeof *cv);
        if (cv)
            m->corner_verts = cv;
        float *cs = realloc(m->corner_sharp, (size_t)(m->ncorners + ni) * sizeof *cs);
        if (cs)
            m->corner_sharp = cs;
        if (!cv || !cs)
            return oom(q);
        for (int k = 0; k < ni; k++) {
            cv[m->ncorners + k] = iv[k];
            cs[m->ncorners + k] = fv[nf == 1 ? 0 : k];
        }
        m->ncorners += ni;
    } else if (strcmp(tag, "hole") == 0) {
        for (int k = 0; k < ni; k++)
            if (iv[k] < 0 || iv[k] >= m->nfaces)
                return ryi_req_fail(q, NULL, RY_EINVAL, "hole names face %d, outside [0, %d)",
                                    iv[k], m->nfaces);
        if (append_ints(&m->holes, &m->nholes, iv, ni) != 0)
            return oom(q);
    } else {
        char detail[160];
        snprintf(detail, sizeof detail, "tag:%.100s", tag);
        ryi_req_warn_once(q, detail, "SubdivisionMesh tag \"%s\" is not supported and is ignored",
                          tag);
    }
    return RY_OK;
}

typedef struct tags {
    const char *const *names;
    int ntags;
    int *nargs;
    int nnargs;
    int *ints;
    int nints;
    const double *floats;
    int nfloats;
} tags;

static int read_tags(ryi_req *q, tags *t)
{
    int rc;
    const double *fl;
    if ((rc = ryi_req_str_array(q, "tags", &t->names, &t->ntags)) ||
        (rc = ryi_req_int_array(q, "tag argument counts", &t->nargs, &t->nnargs)) ||
        (rc = ryi_req_int_array(q, "tag integer arguments", &t->ints, &t->nints)) ||
        (rc = ryi_req_num_array(q, "tag float arguments", &fl, &t->nfloats)))
        return rc;
    t->floats = fl;
    int per = t->ntags > 0 && t->nnargs == 3 * t->ntags ? 3 : 2;
    if (t->nnargs != per * t->ntags)
        return ryi_req_fail(q, NULL, RY_EPARSE,
                            "expected 2 (or 3) argument counts per tag, got %d for %d tags",
                            t->nnargs, t->ntags);
    if (per == 3) { /* newer RIB: string arguments follow */
        const char *const *sv;
        int ns;
        if ((rc = ryi_req_str_array(q, "tag string arguments", &sv, &ns)))
            return rc;
    }
    long long si = 0, sf = 0;
    for (int k = 0; k < t->ntags; k++) {
        int a = t->nargs[per * k], b = t->nargs[per * k + 1];
        if (a < 0 || b < 0)
            return ryi_req_fail(q, NULL, RY_EPARSE, "tag \"%s\" has a negative argument count",
                                t->names[k]);
        si += a;
        sf += b;
    }
    if (si != t->nints || sf != t->nfloats)
        return ryi_req_fail(q, NULL, RY_EPARSE,
                            "the tag counts ask for %lld integers and %lld floats, but %d and %d "
                            "are given",
                            si, sf, t->nints, t->nfloats);
    return RY_OK;
}

static int apply_tags(ryi_req *q, ry_mesh *m, const tags *t)
{
    int per = t->ntags > 0 && t->nnargs == 3 * t->ntags ? 3 : 2;
    int io = 0, fo = 0;
    for (int k = 0; k < t->ntags; k++) {
        int ni = t->nargs[per * k], nf = t->nargs[per * k + 1];
        float *fv = malloc((size_t)(nf ? nf : 1) * sizeof *fv);
        if (!fv)
            return oom(q);
        for (int j = 0; j < nf; j++) { /* sharpness beyond 1e30 is infinitely sharp anyway */
            double d = t->floats[fo + j];
            fv[j] = d > 1e30 ? 1e30f : d < -1e30 ? -1e30f : (float)d;
        }
        int rc = apply_tag(q, m, t->names[k], t->ints + io, ni, fv, nf);
        free(fv);
        if (rc)
            return rc;
        io += ni;
        fo += nf;
    }
    return RY_OK;
}

/* ------------------------------------------------------------- requests */

/* A crease between vertices that share no edge is ignored by OpenSubdiv;
 * said, once a request, rather than left to look like a crease that is
 * not sharp enough. */
static void warn_crease_gaps(ryi_req *q, const ry_mesh *m)
{
    int chain = 0, a = 0, b = 0, gaps = ry_mesh_crease_gaps(m, &chain, &a, &b);
    if (gaps > 0)
        ryi_req_warn_once(q, "creasegap", "%d crease step%s join%s vertices that share no edge "
                          "(the first: crease %d, vertices %d and %d); %s ignored", gaps,
                          gaps == 1 ? "" : "s", gaps == 1 ? "s" : "", chain, a, b,
                          gaps == 1 ? "it is" : "they are");
}

int ryi_geom_subdivision_mesh(ryi_req *q)
{
    const char *scheme;
    int *nverts = NULL, *verts = NULL, nf = 0, nv = 0;
    tags t;
    memset(&t, 0, sizeof t);
    ry_paramlist pl = {0};
    ry_mesh m;
    memset(&m, 0, sizeof m);
    int rc;
    if ((rc = ryi_req_string(q, "scheme", &scheme)) ||
        (rc = ryi_req_int_array(q, "vertex counts", &nverts, &nf)) ||
        (rc = ryi_req_int_array(q, "vertex indices", &verts, &nv)))
        goto done;
    const ryi_arg *a = ryi_req_peek(q);
    if (a && a->is_array && (a->kind == RYI_ARG_STR || a->n == 0) && (rc = read_tags(q, &t)))
        goto done;
    if ((rc = ryi_req_params(q, &pl)))
        goto done;
    if (strcmp(scheme, "catmull-clark") == 0)
        m.scheme = RY_SCHEME_CATMARK;
    else if (strcmp(scheme, "loop") == 0)
        m.scheme = RY_SCHEME_LOOP;
    else if (strcmp(scheme, "bilinear") == 0)
        m.scheme = RY_SCHEME_BILINEAR;
    else {
        rc = ryi_req_fail(q, &q->args[0], RY_EINVAL,
                          "expected scheme \"catmull-clark\", \"loop\" or \"bilinear\", got \"%.60s\"",
                          scheme);
        goto done;
    }
    rc = set_faces(q, &m, nverts, nf, verts, nv);
    nverts = verts = NULL;
    if (rc)
        goto done;
    if (m.scheme == RY_SCHEME_LOOP)
        for (int f = 0; f < m.nfaces; f++)
            if (m.nverts[f] != 3) {
                rc = ryi_req_fail(q, NULL, RY_EINVAL,
                                  "the loop scheme needs triangles, but face %d has %d vertices", f,
                                  m.nverts[f]);
                goto done;
            }
    if ((rc = finish_mesh(q, &m, &pl)) || (rc = apply_tags(q, &m, &t)))
        goto done;
    warn_crease_gaps(q, &m);
    if (ryi_ri_wants_geometry(q->ri, &q->loc, q->name))
        rc = add_mesh(q, &m);
done:
    free(nverts);
    free(verts);
    free(t.nargs);
    free(t.ints);
    ry_paramlist_free(&pl);
    ry_mesh_free(&m);
    return rc;
}

static int general_polygons(ryi_req *q, const int *nloops, int np, const int *nverts, int nl,
                            const int *verts, int nv, ry_paramlist *pl_in);

/* Polygons are general polygons of one loop each: every face stays the
 * n-gon Ptex numbers; a concave one (exports do write them, though RIB
 * says they must be convex) is warned about, as its subfaces fold. */
int ryi_geom_points_polygons(ryi_req *q)
{
    int *nverts = NULL, *verts = NULL, *ones = NULL, nf = 0, nv = 0;
    ry_paramlist pl = {0};
    int rc;
    if (!(rc = ryi_req_int_array(q, "vertex counts", &nverts, &nf)) &&
        !(rc = ryi_req_int_array(q, "vertex indices", &verts, &nv)) &&
        !(rc = ryi_req_params(q, &pl))) {
        if (nf == 0)
            rc = ryi_req_fail(q, NULL, RY_EINVAL, "the mesh has no faces");
        else if (!(ones = malloc((size_t)nf * sizeof *ones)))
            rc = oom(q);
        for (int k = 0; !rc && k < nf; k++)
            ones[k] = 1;
        if (!rc)
            rc = general_polygons(q, ones, nf, nverts, nf, verts, nv, &pl);
    }
    free(ones);
    free(nverts);
    free(verts);
    ry_paramlist_free(&pl);
    return rc;
}

/* A copy of p with element k of the result taken from element map[k] of
 * p (n elements of elem scalars): uniform values repeated for the
 * triangles of one polygon, facevarying ones gathered at their corners. */
static int gather(ry_param *p, const int *map, int n, int elem)
{
    size_t cnt = (size_t)n * elem;
    if (p->s) {
        char **s = calloc(cnt ? cnt : 1, sizeof *s);
        if (!s)
            return -1;
        for (size_t k = 0; k < cnt; k++)
            if (!(s[k] = strdup(p->s[(size_t)map[k / elem] * elem + k % elem]))) {
                for (size_t j = 0; j < k; j++)
                    free(s[j]);
                free(s);
                return -1;
            }
        for (int k = 0; k < p->count; k++)
            free(p->s[k]);
        free(p->s);
        p->s = s;
    } else if (p->i) {
        int *v = malloc((cnt ? cnt : 1) * sizeof *v);
        if (!v)
            return -1;
        for (size_t k = 0; k < cnt; k++)
            v[k] = p->i[(size_t)map[k / elem] * elem + k % elem];
        free(p->i);
        p->i = v;
    } else if (p->f) {
        float *v = malloc((cnt ? cnt : 1) * sizeof *v);
        if (!v)
            return -1;
        for (size_t k = 0; k < cnt; k++)
            v[k] = p->f[(size_t)map[k / elem] * elem + k % elem];
        free(p->f);
        p->f = v;
    }
    p->count = (int)cnt;
    return 0;
}

/* Polygons with holes are cut into triangles (polytri.c): their Ptex
 * faces are then the triangles' subfaces.  Polygons without holes stay
 * n-gons, as Ptex numbers them.  Uniform values follow their polygon's
 * triangles, facevarying ones their corners. */
/* The polygons of PointsGeneralPolygons and GeneralPolygon: np polygons
 * of nloops[p] loops each, nl loops of nverts[l] vertices, nv indices in
 * verts, parameters pl (emptied).  The arrays stay the caller's. */
static int general_polygons(ryi_req *q, const int *nloops, int np, const int *nverts, int nl,
                            const int *verts, int nv, ry_paramlist *pl_in)
{
    int *fn = NULL, *fv = NULL, *cmap = NULL, *pmap = NULL, *tri = NULL;
    float *corner = NULL;
    ry_paramlist pl = *pl_in;
    *pl_in = (ry_paramlist){0};
    ry_mesh m;
    memset(&m, 0, sizeof m);
    int rc = RY_OK;
    long long sl = 0, sv = 0;
    for (int k = 0; k < np; k++) {
        if (nloops[k] < 1) {
            rc = ryi_req_fail(q, NULL, RY_EINVAL, "polygon %d has %d loops", k, nloops[k]);
            goto done;
        }
        sl += nloops[k];
    }
    if (sl != nl) {
        rc = ryi_req_fail(q, NULL, RY_EINVAL, "the loop counts add up to %lld, but %d loops are given",
                          sl, nl);
        goto done;
    }
    for (int k = 0; k < nl; k++) {
        if (nverts[k] < 0) {
            rc = ryi_req_fail(q, NULL, RY_EINVAL, "loop %d has %d vertices", k, nverts[k]);
            goto done;
        }
        sv += nverts[k];
    }
    if (sv != nv) {
        rc = ryi_req_fail(q, NULL, RY_EINVAL,
                          "the loop sizes add up to %lld vertices, but %d vertex indices are given",
                          sv, nv);
        goto done;
    }
    /* the positions decide the cut; without usable ones finish_mesh says why */
    const ry_param *P = ry_paramlist_find(&pl, "P");
    int npts = P && P->f && P->decl.type == RY_PT_POINT && P->decl.arraylen == 1 ? P->count / 3 : -1;
    for (int p = 0, li = 0, vi = 0; p < np && npts >= 0; li += nloops[p], p++)
        for (int l = 0; l < nloops[p]; vi += nverts[li + l], l++)
            for (int c = 0; c < nverts[li + l]; c++) {
                int v = verts[vi + c];
                if (v < 0 || v >= npts) {
                    rc = ryi_req_fail(q, NULL, RY_EINVAL, "%s %d%s names vertex %d, outside [0, %d) "
                                      "(the points in \"P\")", nl == np ? "face" : "polygon", p,
                                      l ? " (a hole)" : "", v, npts);
                    goto done;
                }
            }
    /* the values are counted against the polygons as given, before any is
     * cut into triangles */
    if (npts >= 0 && (rc = check_counts(q, &pl, np, npts, nv)) != 0)
        goto done;
    /* at most 3 (corners + 2 holes) corners a polygon: enough for its triangles */
    size_t cap = (size_t)nv + 2 * (size_t)nl + 1;
    fn = malloc(cap * sizeof *fn);
    pmap = malloc(cap * sizeof *pmap);
    fv = malloc(3 * cap * sizeof *fv);
    cmap = malloc(3 * cap * sizeof *cmap);
    tri = malloc(3 * cap * sizeof *tri);
    corner = malloc(3 * (size_t)(nv ? nv : 1) * sizeof *corner);
    if (!fn || !pmap || !fv || !cmap || !tri || !corner) {
        rc = oom(q);
        goto done;
    }
    /* clipping costs about the square of a polygon's corners, and up to
     * the cube: past this budget for the request, polygons stay n-gons */
    long long budget = 200000000;
    int nf = 0, nc = 0, cut = 0, rough = 0, big = 0, folded = 0, empty = 0;
    for (int p = 0, li = 0, vi = 0; p < np; p++) {
        int v0 = vi, total = 0;
        for (int l = 0; l < nloops[p]; l++)
            total += nverts[li + l];
        if (nverts[li] < 3) {
            rc = ryi_req_fail(q, NULL, RY_EINVAL, "%s %d%s has %d vertices; at least 3 are needed",
                              nl == np ? "face" : "polygon", p, nl == np ? "" : "'s outer loop",
                              nverts[li]);
            goto done;
        }
        for (int c = 0; c < total && npts >= 0; c++)
            memcpy(corner + 3 * c, P->f + 3 * (size_t)verts[v0 + c], 3 * sizeof *corner);
        int ntri = -1, clean = 1;
        /* Only holes are cut: Ptex numbers an n-gon's subfaces, and a
         * concave face cut into triangles would move the Ptex ids of every
         * face after it, so a texture made for the mesh would no longer
         * fit.  A concave face keeps its subfaces, which fold. */
        if (npts >= 0 && nloops[p] == 1 && nverts[li] > 3 && !ry_poly_convex(corner, nverts[li]))
            folded++;
        if (npts >= 0 && nloops[p] > 1) {
            budget -= (long long)total * total;
            if (budget < 0 || total > RY_POLYTRI_MAX) {
                big++; /* an n-gon of its outer loop, as if convex */
            } else if ((ntri = ry_polytri(corner, nloops[p], nverts + li, tri, &clean)) < 0) {
                rc = oom(q);
                goto done;
            }
        }
        if (ntri < 0) { /* the outer loop as it is */
            fn[nf] = nverts[li];
            pmap[nf++] = p;
            for (int c = 0; c < nverts[li]; c++)
                cmap[nc++] = v0 + c;
        } else if (ntri == 0) {
            empty++; /* no area at all: nothing to draw */
        } else {
            cut++;
            rough += !clean;
            for (int t = 0; t < ntri; t++) {
                fn[nf] = 3;
                pmap[nf++] = p;
                for (int c = 0; c < 3; c++)
                    cmap[nc++] = v0 + tri[3 * t + c];
            }
        }
        li += nloops[p];
        vi += total;
    }
    for (int c = 0; c < nc; c++)
        fv[c] = verts[cmap[c]];
    /* said once a read: an export has the same kind of polygon throughout */
    if (cut)
        ryi_req_warn_once(q, "cut", "%s: %d polygon%s with holes %s cut into triangles, whose "
                          "subfaces are %s Ptex faces (the faces after %s number on from them)",
                          q->name, cut, cut == 1 ? "" : "s", cut == 1 ? "is" : "are",
                          cut == 1 ? "its" : "their", cut == 1 ? "it" : "them");
    if (folded)
        ryi_req_warn_once(q, "folded", "%s: %d concave face%s %s drawn as Ptex numbers %s, in "
                          "subfaces from the centroid, which fold over each other where the face "
                          "is concave (split it in the model to draw it right)", q->name, folded,
                          folded == 1 ? "" : "s", folded == 1 ? "is" : "are",
                          folded == 1 ? "it" : "them");
    if (empty)
        ryi_req_warn_once(q, "empty", "%s: %d polygon%s with holes and no area %s not drawn",
                          q->name, empty, empty == 1 ? "" : "s", empty == 1 ? "is" : "are");
    if (nf == 0) /* every polygon was empty: nothing to add, and no mistake */
        goto done;
    if (rough)
        ryi_req_warn_once(q, "rough", "%s: %d polygon%s could not be cut cleanly "
                          "(self-intersecting, or a hole crossing %s outline or outside it); the "
                          "rest of %s fanned", q->name, rough, rough == 1 ? "" : "s",
                          rough == 1 ? "its" : "their", rough == 1 ? "it is" : "them are");
    if (big)
        ryi_req_warn_once(q, "big", "%s: %d polygon%s of more than %d corners, or past the "
                          "request's budget for cutting, %s drawn as %s outer loop alone, without "
                          "holes", q->name, big, big == 1 ? "" : "s", RY_POLYTRI_MAX,
                          big == 1 ? "is" : "are", big == 1 ? "its" : "their");
    for (int k = 0; k < pl.n; k++) {
        ry_param *p = &pl.p[k];
        long long elem = (long long)ry_ptype_size(p->decl.type) * p->decl.arraylen;
        int fvar = p->decl.klass == RY_PC_FACEVARYING || p->decl.klass == RY_PC_FACEVERTEX;
        if (p->decl.klass == RY_PC_UNIFORM && p->count == (long long)np * elem)
            rc = gather(p, pmap, nf, (int)elem);
        else if (fvar && p->count == (long long)nv * elem)
            rc = gather(p, cmap, nc, (int)elem);
        /* other counts: finish_mesh reports them against the original sizes */
        if (rc) {
            rc = oom(q);
            goto done;
        }
    }
    m.scheme = RY_SCHEME_BILINEAR;
    m.boundary = RY_BOUNDARY_EDGE_AND_CORNER;
    rc = set_faces(q, &m, fn, nf, fv, nc);
    fn = fv = NULL;
    if (rc || (rc = finish_mesh(q, &m, &pl)))
        goto done;
    if (ryi_ri_wants_geometry(q->ri, &q->loc, q->name))
        rc = add_mesh(q, &m);
done:
    free(fn);
    free(fv);
    free(cmap);
    free(pmap);
    free(tri);
    free(corner);
    ry_paramlist_free(&pl);
    ry_mesh_free(&m);
    return rc;
}

int ryi_geom_points_general_polygons(ryi_req *q)
{
    int *nloops = NULL, *nverts = NULL, *verts = NULL, np = 0, nl = 0, nv = 0;
    ry_paramlist pl = {0};
    int rc;
    if (!(rc = ryi_req_int_array(q, "loop counts", &nloops, &np)) &&
        !(rc = ryi_req_int_array(q, "vertex counts", &nverts, &nl)) &&
        !(rc = ryi_req_int_array(q, "vertex indices", &verts, &nv)) &&
        !(rc = ryi_req_params(q, &pl)))
        rc = general_polygons(q, nloops, np, nverts, nl, verts, nv, &pl);
    free(nloops);
    free(nverts);
    free(verts);
    ry_paramlist_free(&pl);
    return rc;
}

/* One polygon of loops (outer, then holes) over the points of "P" in
 * order, which must be as many as the loops' vertices. */
int ryi_geom_general_polygon(ryi_req *q)
{
    int *nverts = NULL, *verts = NULL, nl = 0;
    ry_paramlist pl = {0};
    int rc;
    if ((rc = ryi_req_int_array(q, "vertex counts", &nverts, &nl)) || (rc = ryi_req_params(q, &pl)))
        goto done;
    long long nv = 0;
    for (int k = 0; k < nl; k++)
        nv += nverts[k] > 0 ? nverts[k] : 0;
    /* "P" first: the loop counts alone are numbers anyone can make large */
    const ry_param *P = ry_paramlist_find(&pl, "P");
    if (!P) {
        rc = ryi_req_fail(q, NULL, RY_EPARSE, "expected a \"P\" parameter with the vertex positions");
        goto done;
    }
    if (P->count / 3 != nv) {
        rc = ryi_req_fail(q, NULL, RY_EINVAL, "the loops have %lld vertices in all, but \"P\" "
                          "holds %d points", nv, P->count / 3);
        goto done;
    }
    if (!(verts = malloc((size_t)(nv ? nv : 1) * sizeof *verts))) {
        rc = oom(q);
        goto done;
    }
    for (int k = 0; k < nv; k++)
        verts[k] = k;
    int one = nl;
    rc = general_polygons(q, &one, 1, nverts, nl, verts, (int)nv, &pl);
done:
    free(nverts);
    free(verts);
    ry_paramlist_free(&pl);
    return rc;
}

int ryi_geom_polygon(ryi_req *q)
{
    ry_paramlist pl = {0};
    int *verts = NULL;
    int rc = ryi_req_params(q, &pl);
    if (rc)
        goto done;
    const ry_param *P = ry_paramlist_find(&pl, "P");
    if (!P) {
        rc = ryi_req_fail(q, NULL, RY_EPARSE, "expected a \"P\" parameter with the vertex positions");
        goto done;
    }
    int n = P->count / 3, one = 1;
    if (!(verts = malloc((size_t)(n ? n : 1) * sizeof *verts))) {
        rc = oom(q);
        goto done;
    }
    for (int k = 0; k < n; k++)
        verts[k] = k;
    rc = general_polygons(q, &one, 1, &n, 1, verts, n, &pl);
done:
    free(verts);
    ry_paramlist_free(&pl);
    return rc;
}

/* A quadric's primitive variables: counted as on a surface of one face
 * and four corners (scene.h), the unread ones warned about.  On an error
 * pl is freed. */
static int quadric_prims(ryi_req *q, ry_paramlist *pl)
{
    int rc = check_counts(q, pl, 1, 4, 4);
    if (rc) {
        ry_paramlist_free(pl);
        return rc;
    }
    warn_unread(q, pl, "on a quadric: shading uses the surface's own normal");
    return RY_OK;
}

int ryi_geom_sphere(ryi_req *q)
{
    float v[4];
    ry_paramlist pl = {0};
    int rc = ryi_req_floats(q, "radius zmin zmax thetamax", 4, v);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    if ((rc = quadric_prims(q, &pl)) != 0)
        return rc;
    if (fabsf(v[3]) > 360) { /* a sweep past a whole turn is the whole turn */
        ryi_req_warn_once(q, "thetamax", "Sphere: thetamax %g is more than a turn; using %g", v[3],
                          v[3] > 0 ? 360.0 : -360.0);
        v[3] = v[3] > 0 ? 360 : -360;
    }
    if (!ryi_ri_wants_geometry(q->ri, &q->loc, q->name)) {
        ry_paramlist_free(&pl);
        return RY_OK;
    }
    ry_object obj;
    memset(&obj, 0, sizeof obj);
    obj.kind = RY_GEOM_SPHERE;
    obj.u.sphere = (ry_sphere){v[0], v[1], v[2], v[3], pl};
    return ryi_ri_add_object(q->ri, &q->loc, &obj, q->err);
}

/* Cylinder, Cone, Disk, Paraboloid, Hyperboloid and Torus: the request's
 * numbers, thetamax last, into one ry_quadric (scene.h has the order). */
int ryi_geom_quadric(ryi_req *q)
{
    static const struct {
        const char *name, *args;
        ry_quadric_kind kind;
        int n;
    } kinds[] = {
        {"Cylinder", "radius zmin zmax thetamax", RY_Q_CYLINDER, 4},
        {"Cone", "height radius thetamax", RY_Q_CONE, 3},
        {"Disk", "height radius thetamax", RY_Q_DISK, 3},
        {"Paraboloid", "rmax zmin zmax thetamax", RY_Q_PARABOLOID, 4},
        {"Hyperboloid", "point1 point2 thetamax", RY_Q_HYPERBOLOID, 7},
        {"Torus", "rmajor rminor phimin phimax thetamax", RY_Q_TORUS, 5},
    };
    int k = 0;
    while (strcmp(kinds[k].name, q->name) != 0)
        k++;
    float v[7];
    ry_paramlist pl = {0};
    int rc = ryi_req_floats(q, kinds[k].args, kinds[k].n, v);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    if ((rc = quadric_prims(q, &pl)) != 0)
        return rc;
    for (int i = 0; i < kinds[k].n; i++)
        if (!isfinite(v[i])) {
            ry_paramlist_free(&pl);
            return ryi_req_fail(q, NULL, RY_EINVAL, "%s: argument %d is not a finite number",
                                q->name, i + 1);
        }
    float *tm = &v[kinds[k].n - 1];
    if (fabsf(*tm) > 360) { /* a sweep past a whole turn is the whole turn */
        ryi_req_warn_once(q, "thetamax", "%s: thetamax %g is more than a turn; using %g", q->name,
                          *tm, *tm > 0 ? 360.0 : -360.0);
        *tm = *tm > 0 ? 360 : -360;
    }
    if (!ryi_ri_wants_geometry(q->ri, &q->loc, q->name)) {
        ry_paramlist_free(&pl);
        return RY_OK;
    }
    ry_object obj;
    memset(&obj, 0, sizeof obj);
    obj.kind = RY_GEOM_QUADRIC;
    obj.u.quadric.prims = pl;
    obj.u.quadric.kind = kinds[k].kind;
    for (int i = 0; i + 1 < kinds[k].n; i++)
        obj.u.quadric.p[i] = v[i];
    obj.u.quadric.thetamax = *tm;
    return ryi_ri_add_object(q->ri, &q->loc, &obj, q->err);
}

int ryi_geom_obj(ryi_ri *ri, const ryi_loc *loc, const char *path, ry_err *err)
{
    if (!ryi_ri_wants_geometry(ri, loc, "ReadArchive"))
        return RY_OK;
    ry_mesh m;
    memset(&m, 0, sizeof m);
    ry_err oerr = {0, ""};
    int rc = ry_obj_load(path, &m, &oerr);
    if (rc)
        return ry_errf(err, rc, "%s:%d: ReadArchive: %s", loc->file, loc->line, oerr.msg);
    int chain = 0, a = 0, b = 0, gaps = ry_mesh_crease_gaps(&m, &chain, &a, &b);
    if (gaps > 0)
        ry_log_warn(ryi_ri_log(ri), loc->file, loc->line, 0,
                    "ReadArchive: %s: %d crease step%s join%s vertices that share no edge (the "
                    "first: crease %d, vertices %d and %d); %s ignored", path, gaps,
                    gaps == 1 ? "" : "s", gaps == 1 ? "s" : "", chain, a, b,
                    gaps == 1 ? "it is" : "they are");
    ry_object obj;
    memset(&obj, 0, sizeof obj);
    obj.kind = RY_GEOM_MESH;
    obj.u.mesh = m;
    return ryi_ri_add_object(ri, loc, &obj, err);
}
