/* prim.c: geometry ops for meshes (through the OpenSubdiv shim) and
 * spheres (analytic), and the per-object geometry set-up. */
#include "prim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "err.h"

/* --- meshes ----------------------------------------------------------------- */

static int mesh_hull(const ry_robj *o, int face, float u0, float u1, float v0, float v1,
                     ry_vec3 *pts, int max)
{
    return ry_osd_hull(o->osd, face, u0, u1, v0, v1, (float *)pts, max);
}

static int mesh_eval(const ry_robj *o, int face, int n, const float *u, const float *v,
                     ry_vec3 *P, ry_vec3 *dPdu, ry_vec3 *dPdv)
{
    return ry_osd_eval(o->osd, face, n, u, v, (float *)P, (float *)dPdu, (float *)dPdv, NULL);
}

static int mesh_eval_grid(const ry_robj *o, int face, int nu, int nv, const float *u,
                          const float *v, ry_vec3 *P, ry_vec3 *dPdu, ry_vec3 *dPdv)
{
    return ry_osd_eval_grid(o->osd, face, nu, nv, u, v, (float *)P, (float *)dPdu, (float *)dPdv);
}

const ry_geom_ops ry_geom_mesh = {"mesh", mesh_hull, mesh_eval, mesh_eval_grid};

/* --- triangle faces as three quads ----------------------------------------------- */

/* Corner c's quad: (0,0) at triangle vertex c, (1,0) at the midpoint of
 * edge c -> c+1, (1,1) at the centroid, (0,1) at the midpoint of edge
 * c-1 -> c; vertices 0, 1, 2 are at (u,v) = (0,0), (1,0), (0,1). */
static void tri_corners(int c, float q[4][2])
{
    static const float V[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    int n = (c + 1) % 3, p = (c + 2) % 3;
    q[0][0] = V[c][0]; q[0][1] = V[c][1];
    q[1][0] = 0.5f * (V[c][0] + V[n][0]); q[1][1] = 0.5f * (V[c][1] + V[n][1]);
    q[2][0] = 1.0f / 3; q[2][1] = 1.0f / 3;
    q[3][0] = 0.5f * (V[c][0] + V[p][0]); q[3][1] = 0.5f * (V[c][1] + V[p][1]);
}

void ry_prim_tri_uv(int corner, float s, float t, float *u, float *v)
{
    float q[4][2];
    tri_corners(corner, q);
    float a = (1 - s) * (1 - t), b = s * (1 - t), c = s * t, d = (1 - s) * t;
    *u = a * q[0][0] + b * q[1][0] + c * q[2][0] + d * q[3][0];
    *v = a * q[0][1] + b * q[1][1] + c * q[2][1] + d * q[3][1];
}

void ry_prim_tri_jac(int corner, float s, float t, float jac[4])
{
    float q[4][2];
    tri_corners(corner, q);
    for (int k = 0; k < 2; k++) {
        /* d/ds and d/dt of the bilinear map */
        jac[k] = (1 - t) * (q[1][k] - q[0][k]) + t * (q[2][k] - q[3][k]);
        jac[2 + k] = (1 - s) * (q[3][k] - q[0][k]) + s * (q[2][k] - q[1][k]);
    }
}

/* The hulls of the triangle's patches that reach the sub-rectangle's
 * part of it: the (u, v) box of its four corners' images (the bilinear
 * map takes the rectangle to the convex quad they span).  A regular
 * triangle is one patch, bounded whole; near an extraordinary vertex the
 * patches are smaller, and the ones the piece does not reach are left
 * out. */
static int tri_hull(const ry_robj *o, int face, float u0, float u1, float v0, float v1,
                    ry_vec3 *pts, int max)
{
    float lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int k = 0; k < 4; k++) {
        float uv[2];
        ry_prim_tri_uv(face % 3, k & 1 ? u1 : u0, k & 2 ? v1 : v0, &uv[0], &uv[1]);
        for (int d = 0; d < 2; d++) {
            lo[d] = fminf(lo[d], uv[d]);
            hi[d] = fmaxf(hi[d], uv[d]);
        }
    }
    return ry_osd_hull(o->osd, face / 3, lo[0], hi[0], lo[1], hi[1], (float *)pts, max);
}

static int tri_eval(const ry_robj *o, int face, int n, const float *s, const float *t,
                    ry_vec3 *P, ry_vec3 *dPds, ry_vec3 *dPdt)
{
    int corner = face % 3;
    float ub[256], vb[256];
    ry_vec3 Pu[256], Pv[256];
    for (int i0 = 0; i0 < n; i0 += 256) {
        int m = n - i0 < 256 ? n - i0 : 256;
        for (int i = 0; i < m; i++)
            ry_prim_tri_uv(corner, s[i0 + i], t[i0 + i], &ub[i], &vb[i]);
        int rc = ry_osd_eval(o->osd, face / 3, m, ub, vb, (float *)(P + i0),
                             dPds ? (float *)Pu : NULL, dPds ? (float *)Pv : NULL, NULL);
        if (rc)
            return rc;
        if (!dPds)
            continue;
        for (int i = 0; i < m; i++) {
            float j[4];
            ry_prim_tri_jac(corner, s[i0 + i], t[i0 + i], j);
            dPds[i0 + i] = ry_add(ry_scale(Pu[i], j[0]), ry_scale(Pv[i], j[1]));
            dPdt[i0 + i] = ry_add(ry_scale(Pu[i], j[2]), ry_scale(Pv[i], j[3]));
        }
    }
    return 0;
}

const ry_geom_ops ry_geom_tri = {"triangle mesh", tri_hull, tri_eval, NULL};

/* --- spheres ---------------------------------------------------------------- */

typedef struct sphere_frame {
    float r, phimin, phimax, thetamax; /* radians */
} sphere_frame;

static sphere_frame sphere_of(const ry_robj *o)
{
    const ry_sphere *s = &o->obj->u.sphere;
    sphere_frame f;
    f.r = s->radius;
    float r = fabsf(f.r) > 0 ? fabsf(f.r) : 1;
    f.phimin = s->zmin > -r ? asinf(fmaxf(-1, s->zmin / r)) : -(float)M_PI_2;
    f.phimax = s->zmax < r ? asinf(fminf(1, s->zmax / r)) : (float)M_PI_2;
    f.thetamax = s->thetamax * (float)M_PI / 180;
    return f;
}

static int sphere_eval(const ry_robj *o, int face, int n, const float *u, const float *v,
                       ry_vec3 *P, ry_vec3 *dPdu, ry_vec3 *dPdv)
{
    sphere_frame f = sphere_of(o);
    float dphi = f.phimax - f.phimin;
    for (int i = 0; i < n; i++) {
        float th = u[i] * f.thetamax, ph = f.phimin + v[i] * dphi;
        float ct = cosf(th), st = sinf(th), cp = cosf(ph), sp = sinf(ph);
        P[i] = ry_v3(f.r * ct * cp, f.r * st * cp, f.r * sp);
        /* At a pole the sweep stands still: cos phi is 0 there (or, in
         * float, a tiny number of either sign), and dPdu would be zero or
         * point the wrong way.  Held at a tiny positive value, it keeps
         * the direction it has just inside, so the normal is the pole's. */
        float cpu = fmaxf(cp, 1e-6f);
        if (dPdu)
            dPdu[i] = ry_v3(-f.thetamax * f.r * st * cpu, f.thetamax * f.r * ct * cpu, 0);
        if (dPdv)
            dPdv[i] = ry_v3(-dphi * f.r * ct * sp, -dphi * f.r * st * sp, dphi * f.r * cp);
    }
    return 0;
}

int ry_lattice_box(const ry_robj *o, int face, float u0, float u1, float v0, float v1,
                   float grow, ry_vec3 *pts)
{
    float uu[25], vv[25];
    ry_vec3 P[25];
    for (int j = 0; j < 5; j++)
        for (int i = 0; i < 5; i++) {
            uu[j * 5 + i] = u0 + (u1 - u0) * i / 4;
            vv[j * 5 + i] = v0 + (v1 - v0) * j / 4;
        }
    o->ops->eval(o, face, 25, uu, vv, P, NULL, NULL);
    ry_box3 b = ry_box_empty();
    for (int k = 0; k < 25; k++)
        ry_box_add(&b, P[k]);
    b.lo = ry_sub(b.lo, ry_v3(grow, grow, grow));
    b.hi = ry_add(b.hi, ry_v3(grow, grow, grow));
    for (int k = 0; k < 8; k++)
        pts[k] = ry_v3(k & 1 ? b.hi.x : b.lo.x, k & 2 ? b.hi.y : b.lo.y, k & 4 ? b.hi.z : b.lo.z);
    return 8;
}

/* The lattice box grown by how far the sphere can bulge past the chords
 * between lattice points. */
static int sphere_hull(const ry_robj *o, int face, float u0, float u1, float v0, float v1,
                       ry_vec3 *pts, int max)
{
    if (max < 8)
        return 8;
    sphere_frame f = sphere_of(o);
    float ang = fabsf(u1 - u0) * fabsf(f.thetamax) / 4 + fabsf(v1 - v0) * (f.phimax - f.phimin) / 4;
    float grow = fabsf(f.r) * (1 - cosf(fminf(ang, (float)M_PI) * 0.5f)) * 1.01f + 1e-6f * fabsf(f.r);
    return ry_lattice_box(o, face, u0, u1, v0, v1, grow, pts);
}

const ry_geom_ops ry_geom_sphere = {"sphere", sphere_hull, sphere_eval, NULL};

/* --- set-up ----------------------------------------------------------------- */

int ry_robj_geometry(ry_robj *o, const ry_object *obj, ry_err *err)
{
    o->obj = obj;
    memset(&o->pv, 0, sizeof o->pv);
    if (obj->kind == RY_GEOM_SPHERE || obj->kind == RY_GEOM_QUADRIC) {
        o->ops = obj->kind == RY_GEOM_SPHERE ? &ry_geom_sphere : &ry_geom_quadric;
        o->nfaces = 1;
        o->triangles = 0;
        return ry_pvars_init(&o->pv, obj, NULL, err);
    }
    const ry_mesh *m = &obj->u.mesh;
    ry_osd_desc d;
    memset(&d, 0, sizeof d);
    d.scheme = m->scheme == RY_SCHEME_LOOP       ? RY_OSD_LOOP
               : m->scheme == RY_SCHEME_BILINEAR ? RY_OSD_BILINEAR
                                                 : RY_OSD_CATMARK;
    d.boundary = m->boundary == RY_BOUNDARY_EDGE_ONLY         ? RY_OSD_BOUNDARY_EDGE_ONLY
                 : m->boundary == RY_BOUNDARY_EDGE_AND_CORNER ? RY_OSD_BOUNDARY_EDGE_AND_CORNER
                                                              : RY_OSD_BOUNDARY_NONE;
    if (m->scheme == RY_SCHEME_BILINEAR)
        d.boundary = RY_OSD_BOUNDARY_EDGE_AND_CORNER; /* polygons keep every face */
    d.npoints = m->npoints;
    d.P = m->P;
    d.nfaces = m->nfaces;
    d.nverts = m->nverts;
    d.verts = m->verts;
    d.ncreases = m->ncreases;
    d.crease_nverts = m->crease_nverts;
    d.crease_verts = m->crease_verts;
    d.crease_sharp = m->crease_sharp;
    d.ncorners = m->ncorners;
    d.corner_verts = m->corner_verts;
    d.corner_sharp = m->corner_sharp;
    d.nholes = m->nholes;
    d.holes = m->holes;
    int rc = ry_osd_new(&d, &o->osd, err);
    if (rc)
        return rc;
    o->triangles = ry_osd_is_triangle(o->osd);
    o->ops = o->triangles ? &ry_geom_tri : &ry_geom_mesh;
    o->nfaces = ry_osd_num_ptex(o->osd) * (o->triangles ? 3 : 1);
    o->faceid_offset = m->faceindex_base;
    return ry_pvars_init(&o->pv, obj, o->osd, err);
}

void ry_robj_release(ry_robj *o)
{
    ry_pvars_release(&o->pv);
    if (o->osd)
        ry_osd_free(o->osd);
    o->osd = NULL;
}
