/* polytri.h: triangles of a planar polygon with holes (RIB GeneralPolygon).
 *
 * The loops are projected onto the plane their outer loop spans most
 * (Newell's normal), each hole is joined to the outer loop by a bridge to
 * a vertex it can see, and the one loop that results is cut into
 * triangles by ear clipping.  Triangles keep the outer loop's orientation. */
#ifndef RY_POLYTRI_H
#define RY_POLYTRI_H

/* Loops beyond this many corners in all are fanned, not clipped: clipping
 * costs up to the cube of the count. */
#define RY_POLYTRI_MAX 8192

/* The corners of nloops loops (outer first, then holes; n[l] corners each)
 * are corner 0, 1, ... of all of them in order, at pts[3 * i].  Writes
 * 3 corner indices a triangle into tri, which must hold 3 * (total + 2 *
 * (nloops - 1)) ints, and returns the number of triangles, or -1 when out
 * of memory.  *clean is 0 when the polygon could not be clipped as given
 * (degenerate, self-intersecting, a hole outside it, or too many corners):
 * what was left is fanned from one corner. */
int ry_polytri(const float *pts, int nloops, const int *n, int *tri, int *clean);

/* 1 when the loop of n corners (pts[3 * i]) is strictly convex in its own
 * plane, so an n-gon's Ptex subfaces from its centroid do not fold. */
int ry_poly_convex(const float *pts, int n);

#endif
