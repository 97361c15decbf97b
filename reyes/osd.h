/* osd.h: limit surfaces of subdivision meshes, through OpenSubdiv.
 *
 * The one C view of OpenSubdiv (the C++ lives in osd_shim.cpp and nowhere
 * else).  A ry_osd is built once from a face-vertex mesh and is immutable
 * afterwards, so every query below may be called from many threads at once.
 *
 * Parameterisation is per Ptex face, numbered as Far::PtexIndices numbers
 * them (the order Ptex files assume):
 *   - Catmull-Clark / bilinear: a quad is one Ptex face with (0,0), (1,0),
 *     (1,1), (0,1) at its 1st..4th vertex; an n-gon (n != 4) is n
 *     consecutive Ptex subfaces, subface k having (0,0) at vertex k, u toward
 *     the midpoint of edge (k, k+1), v toward the midpoint of edge (k-1, k),
 *     and (1,1) at the face centre.
 *   - Loop: every face is a triangle and one Ptex face, (0,0), (1,0), (0,1)
 *     at its 1st..3rd vertex.
 * Derivatives are with respect to that face's own (u, v) (for subfaces, the
 * subface's u and v: the shim corrects OpenSubdiv 3.5.0, which returns them
 * twice too large there, and which flips the sign of second derivatives on
 * half of the Loop sub-triangles). */
#ifndef RY_OSD_H
#define RY_OSD_H

#include "err.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ry_osd ry_osd;

typedef enum { RY_OSD_CATMARK, RY_OSD_LOOP, RY_OSD_BILINEAR } ry_osd_scheme;
typedef enum {
    RY_OSD_BOUNDARY_NONE,           /* boundary faces are not part of the limit surface */
    RY_OSD_BOUNDARY_EDGE_ONLY,      /* smooth boundary curves, corners smooth */
    RY_OSD_BOUNDARY_EDGE_AND_CORNER /* boundary curves, valence-2 corners sharp */
} ry_osd_boundary;

typedef struct ry_osd_desc {
    ry_osd_scheme scheme;
    ry_osd_boundary boundary;
    int npoints;
    const float *P;          /* [3 * npoints] */
    int nfaces;
    const int *nverts;       /* [nfaces] */
    const int *verts;        /* [sum nverts] */
    int ncreases;            /* crease chains: vertices v0 v1 ... with one sharpness */
    const int *crease_nverts;
    const int *crease_verts;
    const float *crease_sharp;
    int ncorners;
    const int *corner_verts;
    const float *corner_sharp;
    int nholes;
    const int *holes;        /* face indices */
} ry_osd_desc;

/* Builds the surface.  Validates the description first (indices in range,
 * faces of >= 3 vertices, Loop meshes all triangles, sharpness finite) and
 * returns RY_EINVAL with a message naming the face or index otherwise. */
int ry_osd_new(const ry_osd_desc *desc, ry_osd **out, ry_err *err);
void ry_osd_free(ry_osd *osd);

int ry_osd_num_ptex(const ry_osd *osd);
/* 1 if Ptex faces are triangles (Loop), 0 if quads. */
int ry_osd_is_triangle(const ry_osd *osd);
/* First Ptex face of a base face. */
int ry_osd_first_ptex(const ry_osd *osd, int face);
/* Base face and subface index of a Ptex face (subface -1 for a whole quad
 * or a Loop triangle). */
void ry_osd_ptex_face(const ry_osd *osd, int ptex, int *face, int *subface);
/* 1 if the Ptex face is not part of the surface (hole or, with boundary
 * NONE, a boundary face): it has no limit surface to evaluate or render. */
int ry_osd_ptex_is_hole(const ry_osd *osd, int ptex);

/* Ptex adjacency as a Ptex writer stores it (ptex-format.md section 18):
 * adjfaces[e] is the Ptex face across edge e or -1, adjedges[e] that face's
 * edge id for the shared edge (0 where there is no neighbour).  Triangles
 * fill 3 entries and set adjfaces[3] = -1, adjedges[3] = 0. */
void ry_osd_ptex_adjacency(const ry_osd *osd, int ptex, int adjfaces[4], int adjedges[4]);

/* Evaluates n points of one Ptex face at (u[i], v[i]), clamped to the
 * face's domain ([0,1]^2, or the triangle u + v <= 1 for Loop).  Outputs
 * are 3*n floats each; any output pointer may be NULL to skip it.  d2
 * receives three vectors per point (Puu, Puv, Pvv: 9*n floats).  Positions
 * are in the mesh's space.  A point on an edge shared by two faces comes
 * out the same from either side to within a few 1e-7 of the mesh's size,
 * but not always bitwise: evaluate shared points from one canonical face
 * where bits matter.  Returns 0, or
 * RY_EINVAL for a bad ptex id or a hole. */
int ry_osd_eval(const ry_osd *osd, int ptex, int n, const float *u, const float *v, float *P,
                float *dPdu, float *dPdv, float *d2);

/* Evaluates a grid of one Ptex face: the (nu+1) x (nv+1) points (u[i],
 * v[j]), i in 0..nu, j in 0..nv (u has nu+1 entries, v nv+1), point
 * j*(nu+1)+i of each output (3 floats a point; NULL outputs skipped).
 * Clamping, derivative conventions and results are ry_osd_eval's: the
 * two agree to rounding in double before the conversion to float (about
 * one float ulp).  When every point of the grid falls in one regular
 * bicubic patch (the whole of a face away from extraordinary vertices,
 * boundary masks included) the grid is evaluated separably, the u basis
 * once per column and the v basis once per row, several times faster;
 * otherwise (several patches, end caps, Loop or bilinear patches) point
 * by point.  Thread-safe, no allocation.  Returns 0, or RY_EINVAL for a
 * bad ptex id, a hole, nu or nv < 0, or a NULL u or v. */
int ry_osd_eval_grid(const ry_osd *osd, int ptex, int nu, int nv, const float *u, const float *v, float *P,
                     float *dPdu, float *dPdv);
/* 1 if ry_osd_eval_grid with these arguments takes the separable path, 0
 * if it goes point by point or would fail (for tests and statistics). */
int ry_osd_grid_is_separable(const ry_osd *osd, int ptex, int nu, int nv, const float *u, const float *v);

/* Conservative bound of the limit surface over [u0,u1] x [v0,v1] of a Ptex
 * face: points whose convex hull contains that part of the surface (the
 * control points of the patches covering it, restricted to the rectangle
 * where the patch type allows).  Writes at most maxpts points (3 floats
 * each) and returns how many there are in all (call again with a larger
 * buffer if the result exceeds maxpts): 0 for a hole, a negative error for
 * a bad ptex id or an empty rectangle (u0 > u1 or v0 > v1).  Regular
 * patches give the Bezier net of the surface over the part of the
 * rectangle they cover; Loop patches the Bezier net over the whole patch;
 * Gregory end caps their control points. */
int ry_osd_hull(const ry_osd *osd, int ptex, float u0, float u1, float v0, float v1, float *pts,
                int maxpts);

/* Vertex-class primitive variables ("vertex" in RenderMan's sense: values
 * per control point, interpolated by the subdivision rules, as P is).
 * width floats per point, at most RY_OSD_PRIMVAR_MAX.  Built once per
 * variable and immutable, like the surface it belongs to. */
#define RY_OSD_PRIMVAR_MAX 4
typedef struct ry_osd_primvar ry_osd_primvar;
int ry_osd_primvar_new(const ry_osd *osd, int width, const float *data, ry_osd_primvar **out,
                       ry_err *err);
void ry_osd_primvar_free(ry_osd_primvar *pv);
/* The variable's limit values at n points (u[i], v[i]) of one Ptex face,
 * clamped as ry_osd_eval clamps: width floats a point into out.  Returns
 * 0, RY_EINVAL for a bad ptex id or a hole, or RY_EINTERNAL if OpenSubdiv
 * fails. */
int ry_osd_primvar_eval(const ry_osd *osd, const ry_osd_primvar *pv, int ptex, int n,
                        const float *u, const float *v, float *out);

#ifdef __cplusplus
}
#endif

#endif
