/* dice.h: bounding, the split-or-dice decision, and dicing into grids.
 *
 * The decision is a pure function of a few measured numbers (ry_plan_in),
 * kept apart from the measuring and from the work so that it can be tested
 * alone.  Dicing rates are powers of two: du = (u1 - u0) / nu with u0, u1
 * dyadic, so every grid point sits on a dyadic parameter value and grids of
 * neighbouring rectangles with equal rates share their edge points. */
#ifndef RY_DICE_H
#define RY_DICE_H

#include "camera.h"
#include "grid.h"
#include "prim.h"

typedef enum {
    RY_PLAN_CULL,     /* outside the view, behind the near plane, or a hole */
    RY_PLAN_DICE,
    RY_PLAN_SPLIT_U,  /* halve in u */
    RY_PLAN_SPLIT_V,
    RY_PLAN_EYE_DROP  /* still crossing the eye plane after the allowed eye splits */
} ry_plan_kind;

typedef struct ry_plan_in {
    float ulen, vlen;     /* raster lengths along u and v, pixels (camera units if crossing the eye plane) */
    float shading_rate;   /* micropolygon area in pixels */
    int gridsize;         /* largest grid in micropolygons */
    int crosses_eye;      /* the bound reaches the eye plane: projection is not usable */
    int eyesplits, max_eyesplits;
    int culled;           /* entirely outside the view or behind the near plane */
    int no_split;         /* it cannot be split again (ry_prim_can_split): dice it within the
                           * grid size, coarser than the rate if need be */
} ry_plan_in;

typedef struct ry_plan {
    ry_plan_kind kind;
    int nu, nv;           /* for RY_PLAN_DICE: powers of two */
    int coarse;           /* diced coarser than the rate asks, as it could not split */
} ry_plan;

/* How deep a face's split tree may go: 2^40 leaves a face at the most.
 * Past it (or where halving a side no longer gives two smaller floats) a
 * primitive is diced as it is: a surface far larger on screen than float
 * (u, v) can resolve would otherwise split without end. */
#define RY_MAX_SPLIT_DEPTH 40

void ry_plan_decide(const ry_plan_in *in, ry_plan *out);

/* Screen-space facts about a primitive. */
typedef struct ry_rbound {
    ry_box3 cam;          /* camera-space box, displacement bound included */
    float x0, x1, y0, y1; /* raster box (valid unless crosses_eye) */
    int crosses_eye;
    int culled;
} ry_rbound;

/* Bounds a primitive; the hull comes from the geometry ops.  Returns 0 or a
 * negative error (the primitive is then dropped). */
int ry_prim_bound(const ry_robj *o, const ry_prim *p, const ry_camera *cam, float margin,
                  ry_rbound *out);

/* Measures the primitive on a small test grid and decides. */
int ry_prim_plan(const ry_robj *o, const ry_prim *p, const ry_camera *cam,
                 const ry_rbound *b, float shading_rate, int gridsize, int max_eyesplits,
                 ry_plan *out);

/* Splits into two halves along u or v. */
void ry_prim_split(const ry_prim *p, ry_plan_kind how, ry_prim kids[2]);
/* 0 when p is RY_MAX_SPLIT_DEPTH splits deep, or either side is too short
 * for its halves to be smaller floats than itself. */
int ry_prim_can_split(const ry_prim *p);

/* Dices the primitive into an nu x nv grid with the variables `vars` (P is
 * always made), in camera space.  N and Ng are oriented by the object's
 * orientation.  Returns 0 or a negative error. */
int ry_dice(const ry_robj *o, const ry_prim *p, const ry_camera *cam, int nu, int nv,
            uint32_t vars, ry_grid *g);

/* Stitching (see render.c): a neighbour's grid edge along one edge line of
 * a grid, parameters [a, b] along the line, diced at `step`. */
typedef struct ry_edge_seg {
    float a, b, step;
} ry_edge_seg;

/* Makes one edge of a grid meet coarser neighbours without T-junction
 * cracks.  The edge's n+1 points are R[first + j*stride] at parameters
 * lo + j*step along the line; segs are the neighbours' edges along it.
 * Rates are powers of two on dyadic rectangles, so a coarser neighbour's
 * points are a subset of this edge's: the points in between are moved onto
 * the straight segments joining them (raster space, where the hider sees
 * the neighbour's edge).  The edge's end points are never moved. */
void ry_stitch_edge(ry_vec3 *R, int first, int stride, int n, float lo, float step,
                    const ry_edge_seg *segs, int nsegs);

#endif
