/* primvar.c: a primitive's variables at grid points (see primvar.h). */
#include "primvar.h"

#include <stdlib.h>
#include <string.h>

int ry_pvars_init(ry_pvars *pv, const ry_object *obj, const ry_osd *osd, ry_err *err)
{
    memset(pv, 0, sizeof *pv);
    const ry_mesh *m = obj->kind == RY_GEOM_MESH ? &obj->u.mesh : NULL;
    const ry_paramlist *prims = ry_object_prims(obj);
    pv->mesh = m;
    /* "N" is read on polygons only: a subdivision surface's and a
     * quadric's own normals are the right ones */
    int want_n = m && m->scheme == RY_SCHEME_BILINEAR;
    /* in ry_pv_which order, so "st" is applied before "s" and "t"; of a
     * name given twice the last counts, as ry_paramlist_find has it */
    for (int k = 0; k < RY_PV_COUNT; k++)
        for (int i = prims->n - 1; i >= 0; i--) {
            const ry_param *p = &prims->p[i];
            if (ry_pvar_which(p) != k || (k == RY_PV_N && !want_n))
                continue;
            ry_pvar *v = &pv->v[pv->n++];
            v->which = (ry_pv_which)k;
            v->klass = p->decl.klass;
            v->width = ry_ptype_size(p->decl.type) * p->decl.arraylen;
            v->data = p->f;
            break;
        }
    if (!pv->n || !m)
        return 0;
    pv->fstart = malloc((size_t)m->nfaces * sizeof *pv->fstart);
    if (!pv->fstart)
        return ry_errf(err, RY_ENOMEM, "out of memory for primitive variables");
    for (int f = 0, c = 0; f < m->nfaces; c += m->nverts[f], f++)
        pv->fstart[f] = c;
    for (int k = 0; k < pv->n; k++) {
        ry_pvar *v = &pv->v[k];
        if (v->klass != RY_PC_VERTEX || m->scheme == RY_SCHEME_BILINEAR)
            continue;
        int rc = ry_osd_primvar_new(osd, v->width, v->data, &v->refined, err);
        if (rc) {
            ry_pvars_release(pv);
            return rc;
        }
    }
    return 0;
}

void ry_pvars_release(ry_pvars *pv)
{
    for (int k = 0; k < pv->n; k++)
        ry_osd_primvar_free(pv->v[k].refined);
    free(pv->fstart);
    memset(pv, 0, sizeof *pv);
}

/* The value at the c-th corner of base face f. */
static const float *corner(const ry_pvars *pv, const ry_pvar *v, int f, int c)
{
    const ry_mesh *m = pv->mesh;
    int n = m->nverts[f];
    int fv = pv->fstart[f] + (c % n + n) % n;
    int at = v->klass == RY_PC_FACEVARYING || v->klass == RY_PC_FACEVERTEX ? fv : m->verts[fv];
    return v->data + (size_t)at * v->width;
}

/* Bilinear (or, on triangles, linear) interpolation from the values q at
 * a face's corners, in ring order (u, v) = (0, 0), (1, 0), (1, 1), (0, 1)
 * (a triangle's three: (0, 0), (1, 0), (0, 1)), n points into out. */
static void interp(float q[4][3], int w, int tri, const float *u, const float *v, int n,
                   float *out)
{
    for (int i = 0; i < n; i++) {
        float s = u[i], t = v[i], wt[4];
        if (tri) {
            wt[0] = 1 - s - t, wt[1] = s, wt[2] = t, wt[3] = 0;
        } else {
            wt[0] = (1 - s) * (1 - t), wt[1] = s * (1 - t), wt[2] = s * t, wt[3] = (1 - s) * t;
        }
        for (int c = 0; c < w; c++)
            out[(size_t)i * w + c] =
                wt[0] * q[0][c] + wt[1] * q[1][c] + wt[2] * q[2][c] + (tri ? 0 : wt[3] * q[3][c]);
    }
}

/* The values at the corners of one Ptex face of a mesh: on an n-gon's
 * subface, the corner, the two edge midpoints and the centroid. */
static void mesh_corners(const ry_pvars *pv, const ry_pvar *v, const ry_osd *osd, int ptex,
                         float q[4][3])
{
    int f, sub, w = v->width;
    ry_osd_ptex_face(osd, ptex, &f, &sub);
    if (sub < 0) {
        for (int c = 0; c < (ry_osd_is_triangle(osd) ? 3 : 4); c++)
            memcpy(q[c], corner(pv, v, f, c), (size_t)w * sizeof(float));
        return;
    }
    /* subface sub: (0,0) at vertex sub, u toward the midpoint of edge
     * (sub, sub+1), (1,1) at the centroid, v toward edge (sub-1, sub) */
    int nv = pv->mesh->nverts[f];
    const float *a = corner(pv, v, f, sub), *b = corner(pv, v, f, sub + 1),
                *p = corner(pv, v, f, sub - 1);
    for (int c = 0; c < w; c++) {
        float s = 0;
        for (int k = 0; k < nv; k++)
            s += corner(pv, v, f, k)[c];
        q[0][c] = a[c];
        q[1][c] = 0.5f * (a[c] + b[c]);
        q[2][c] = s / (float)nv;
        q[3][c] = 0.5f * (p[c] + a[c]);
    }
}

static int values(const ry_pvars *pv, const ry_pvar *v, const ry_osd *osd, int ptex,
                  const ry_grid *g, float *out)
{
    int f = 0, sub = -1;
    if (pv->mesh) {
        ry_osd_ptex_face(osd, ptex, &f, &sub);
        if (f < 0)
            return RY_EINVAL;
    }
    switch (v->klass) {
    case RY_PC_CONSTANT:
    case RY_PC_UNIFORM: {
        const float *x = v->data + (v->klass == RY_PC_UNIFORM ? (size_t)f * v->width : 0);
        for (int i = 0; i < g->npts; i++)
            memcpy(out + (size_t)i * v->width, x, (size_t)v->width * sizeof(float));
        return 0;
    }
    default: {
        /* vertex values follow the subdivision rules; on polygons and
         * quadrics, and for the other classes, they are bilinear over the
         * face */
        if (v->klass == RY_PC_VERTEX && v->refined)
            return ry_osd_primvar_eval(osd, v->refined, ptex, g->npts, g->u, g->v, out);
        float q[4][3];
        if (pv->mesh) {
            mesh_corners(pv, v, osd, ptex, q);
        } else {
            /* a quadric's four values are (0,0) (1,0) (0,1) (1,1) */
            static const int ring[4] = {0, 1, 3, 2};
            for (int c = 0; c < 4; c++)
                memcpy(q[c], v->data + (size_t)ring[c] * v->width,
                       (size_t)v->width * sizeof(float));
        }
        interp(q, v->width, pv->mesh && ry_osd_is_triangle(osd), g->u, g->v, g->npts, out);
        return 0;
    }
    }
}

int ry_pvars_apply(const ry_pvars *pv, const ry_osd *osd, int ptex, const ry_mat4 *from_camera,
                   ry_grid *g)
{
    float stack[3 * 289], *buf = NULL;
    for (int k = 0; k < pv->n; k++) {
        const ry_pvar *v = &pv->v[k];
        float *s = v->which == RY_PV_ST || v->which == RY_PV_S ? g->s : NULL;
        float *t = v->which == RY_PV_ST || v->which == RY_PV_T ? g->t : NULL;
        ry_vec3 *c = v->which == RY_PV_CS ? g->Cs : v->which == RY_PV_OS ? g->Os : NULL;
        ry_vec3 *N = v->which == RY_PV_N ? g->N : NULL;
        if (!s && !t && !c && !N)
            continue; /* the shaders do not read it */
        float *out = stack;
        if ((size_t)g->npts * v->width > sizeof stack / sizeof *stack) {
            if (!buf && !(buf = malloc((size_t)g->npts * 3 * sizeof *buf)))
                return RY_ENOMEM;
            out = buf;
        }
        int rc = values(pv, v, osd, ptex, g, out);
        if (rc) {
            free(buf);
            return rc;
        }
        for (int i = 0; i < g->npts; i++) {
            const float *x = out + (size_t)i * v->width;
            if (c)
                c[i] = ry_v3(x[0], x[1], x[2]);
            if (N)
                N[i] = ry_xform_normal(from_camera, ry_v3(x[0], x[1], x[2]));
            if (s)
                s[i] = x[0];
            if (t)
                t[i] = x[v->width - 1]; /* "st": the second; "t": its only one */
        }
    }
    free(buf);
    return 0;
}
