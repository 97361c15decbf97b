/* primvar.c: a mesh's primitive variables at grid points (see primvar.h). */
#include "primvar.h"

#include <stdlib.h>
#include <string.h>

int ry_pvars_init(ry_pvars *pv, const ry_mesh *m, const ry_osd *osd, ry_err *err)
{
    memset(pv, 0, sizeof *pv);
    pv->mesh = m;
    /* in ry_pv_which order, so "st" is applied before "s" and "t"; of a
     * name given twice the last counts, as ry_paramlist_find has it */
    for (int k = 0; k < RY_PV_COUNT; k++)
        for (int i = m->prims.n - 1; i >= 0; i--) {
            const ry_param *p = &m->prims.p[i];
            if (ry_pvar_which(p) != k || (k == RY_PV_N && m->scheme != RY_SCHEME_BILINEAR))
                continue;
            ry_pvar *v = &pv->v[pv->n++];
            v->which = (ry_pv_which)k;
            v->klass = p->decl.klass;
            v->width = ry_ptype_size(p->decl.type) * p->decl.arraylen;
            v->data = p->f;
            break;
        }
    if (!pv->n)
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

/* Bilinear (or, on triangles, linear) interpolation over one Ptex face
 * from the values at its corners, n points into out. */
static void corner_interp(const ry_pvars *pv, const ry_pvar *v, const ry_osd *osd, int ptex,
                          const float *u, const float *v_, int n, float *out)
{
    int f, sub, w = v->width;
    ry_osd_ptex_face(osd, ptex, &f, &sub);
    float q[4][3];
    int tri = ry_osd_is_triangle(osd);
    if (sub < 0) {
        for (int c = 0; c < (tri ? 3 : 4); c++)
            memcpy(q[c], corner(pv, v, f, c), (size_t)w * sizeof(float));
    } else {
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
    for (int i = 0; i < n; i++) {
        float s = u[i], t = v_[i], wt[4];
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

static int values(const ry_pvars *pv, const ry_pvar *v, const ry_osd *osd, int ptex,
                  const ry_grid *g, float *out)
{
    int f, sub;
    ry_osd_ptex_face(osd, ptex, &f, &sub);
    if (f < 0)
        return RY_EINVAL;
    switch (v->klass) {
    case RY_PC_CONSTANT:
    case RY_PC_UNIFORM: {
        const float *x = v->data + (v->klass == RY_PC_UNIFORM ? (size_t)f * v->width : 0);
        for (int i = 0; i < g->npts; i++)
            memcpy(out + (size_t)i * v->width, x, (size_t)v->width * sizeof(float));
        return 0;
    }
    default:
        /* vertex values follow the subdivision rules; on polygons, and for
         * the other classes, they are bilinear over the face */
        if (v->klass == RY_PC_VERTEX && v->refined)
            return ry_osd_primvar_eval(osd, v->refined, ptex, g->npts, g->u, g->v, out);
        corner_interp(pv, v, osd, ptex, g->u, g->v, g->npts, out);
        return 0;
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
