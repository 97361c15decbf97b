/* prim.h: primitives, the unit the REYES loop bounds, splits and dices.
 *
 * A primitive is a rectangle [u0,u1] x [v0,v1] of one Ptex face's own (u, v)
 * on one object: the root primitive of a face covers [0,1]^2 and splitting
 * halves it, so every rectangle has dyadic corners and the grids diced from
 * neighbouring rectangles share their parameter lines.
 *
 * The geometry behind a face is reached through a small ops table per kind
 * (mesh through the OpenSubdiv shim, sphere analytically), in object space;
 * the renderer transforms to camera space itself.  Ops are const and
 * thread-safe. */
#ifndef RY_PRIM_H
#define RY_PRIM_H

#include <stdint.h>

#include "mathx.h"
#include "osd.h"
#include "primvar.h"
#include "scene.h"
#include "shade.h"

typedef struct ry_robj ry_robj;

typedef struct ry_geom_ops {
    const char *name;
    /* Points whose convex hull holds the surface over the rectangle, object
     * space; returns the count (<= max) or a negative error. */
    int (*hull)(const ry_robj *o, int face, float u0, float u1, float v0, float v1, ry_vec3 *pts,
                int max);
    /* Positions and first derivatives at n parameter pairs, object space.
     * dPdu / dPdv may be NULL.  Returns 0 or a negative error. */
    int (*eval)(const ry_robj *o, int face, int n, const float *u, const float *v, ry_vec3 *P,
                ry_vec3 *dPdu, ry_vec3 *dPdv);
    /* The same on a lattice: columns u[0..nu], rows v[0..nv], points row
     * by row.  May be NULL (the dicer then evaluates point by point). */
    int (*eval_grid)(const ry_robj *o, int face, int nu, int nv, const float *u, const float *v,
                     ry_vec3 *P, ry_vec3 *dPdu, ry_vec3 *dPdv);
} ry_geom_ops;

/* Triangle faces (Loop meshes) are diced as three quads each, one per
 * corner (corner, edge midpoint, centroid, edge midpoint), so grids stay
 * regular lattices; primitive face k*3 + c is corner c of Ptex face k.
 * ry_prim_tri_uv maps a sub-quad's (s, t) to the triangle's (u, v). */
void ry_prim_tri_uv(int corner, float s, float t, float *u, float *v);
/* d(u,v)/d(s,t) of that map at (s, t): dus, dvs, dut, dvt. */
void ry_prim_tri_jac(int corner, float s, float t, float jac[4]);

/* An object as the renderer holds it for one frame. */
struct ry_robj {
    const ry_object *obj;
    const ry_geom_ops *ops;
    ry_osd *osd;             /* meshes */
    int nfaces;              /* primitive faces: Ptex faces, times 3 for triangles */
    int triangles;           /* Ptex faces are triangles (Loop), diced as sub-quads */
    int faceid_offset;       /* added to Ptex ids for texture lookups */
    ry_mat4 to_camera;       /* object to camera */
    ry_mat4 from_camera;     /* its inverse (normals go to camera space by it) */
    int flip_normals;        /* orientation says the normal points the other way */
    float dbound;            /* displacement bound, camera-space units */
    ry_shader_inst *surface;      /* never NULL: the default surface if none bound */
    ry_shader_inst *displacement; /* may be NULL */
    ry_shade_object shade;   /* what shaders see of the object */
    uint32_t vars;           /* grid variables the bound shaders need */
    ry_pvars pv;             /* primitive variables that set Cs, Os, s, t (and N) */
};

typedef struct ry_prim {
    int obj;                 /* index of the ry_robj */
    int face;                /* Ptex face */
    float u0, u1, v0, v1;
    int eyesplits;
    int depth;               /* splits from the root face (ry_prim_split) */
} ry_prim;

extern const ry_geom_ops ry_geom_mesh, ry_geom_tri, ry_geom_sphere, ry_geom_quadric;

/* Hull points for the analytic kinds: the box of a 5 x 5 lattice of the
 * rectangle (through o's own eval) grown by grow on every side, as its 8
 * corners into pts; returns 8.  The caller's grow bounds how far the
 * surface strays from the bilinear patches between lattice points. */
int ry_lattice_box(const ry_robj *o, int face, float u0, float u1, float v0, float v1,
                   float grow, ry_vec3 *pts);

/* The Ptex face a primitive face belongs to. */
static inline int ry_robj_ptex(const ry_robj *o, int face) { return o->triangles ? face / 3 : face; }

/* Prepares the geometry of an object: builds the subdivision surface of a
 * mesh (bilinear for polygons) and its primitive variables.  Fills ops,
 * osd, nfaces, triangles, pv. */
int ry_robj_geometry(ry_robj *o, const ry_object *obj, ry_err *err);
void ry_robj_release(ry_robj *o);

#endif
