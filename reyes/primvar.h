/* primvar.h: a primitive's variables, interpolated to grid points.
 *
 * The variables shaders read as standard grid variables: "Cs" and "Os"
 * (color), "s" and "t" (float), "st" (float[2]) and, on polygons only,
 * "N" (normal: the shading normal of an undisplaced surface; on a
 * subdivision surface the limit surface's own normal is the right one).  Each class is
 * interpolated as RenderMan defines it, over one Ptex face:
 *   - constant: one value for the mesh; uniform: one per face;
 *   - varying, facevarying, facevertex: bilinear over the face from the
 *     values at its corners (on an n-gon's subface: the corner, the two
 *     edge midpoints and the centroid; on a Loop triangle: linear);
 *   - vertex: by the mesh's own subdivision rules, as P is (through
 *     OpenSubdiv), which for polygons is the bilinear rule above.
 * A quadric is one face: its varying, vertex and facevarying values are
 * its four corners' (scene.h), interpolated bilinearly in (u, v); "N" is
 * not read on it.  Other names are for shader parameters
 * (ry_primvar_for_shaders, shade.c). */
#ifndef RY_PRIMVAR_H
#define RY_PRIMVAR_H

#include <string.h>

#include "err.h"
#include "grid.h"
#include "osd.h"
#include "param.h"
#include "scene.h"

typedef enum { RY_PV_ST, RY_PV_S, RY_PV_T, RY_PV_CS, RY_PV_OS, RY_PV_N, RY_PV_COUNT } ry_pv_which;

typedef struct ry_pvar {
    ry_pv_which which;
    ry_pclass klass;
    int width;                 /* floats a value: 1, 2 or 3 */
    const float *data;         /* the mesh's own array (the scene outlives the frame) */
    ry_osd_primvar *refined;   /* vertex class on a subdivision surface */
} ry_pvar;

typedef struct ry_pvars {
    int n;
    ry_pvar v[RY_PV_COUNT];    /* in the order they are applied: st before s and t */
    const ry_mesh *mesh;       /* NULL for a quadric */
    int *fstart;               /* a mesh's first face-vertex of each face, [nfaces] */
} ry_pvars;

/* Which standard variable p is, or -1 when the renderer does not read it
 * (another name, or a type other than the variable's own).  Inline, so the
 * scene reader can ask without linking the renderer. */
static inline int ry_pvar_which(const ry_param *p)
{
    static const struct {
        const char *name;
        ry_ptype type;
        int arraylen;
    } known[RY_PV_COUNT] = {
        [RY_PV_ST] = {"st", RY_PT_FLOAT, 2}, [RY_PV_S] = {"s", RY_PT_FLOAT, 1},
        [RY_PV_T] = {"t", RY_PT_FLOAT, 1},   [RY_PV_CS] = {"Cs", RY_PT_COLOR, 1},
        [RY_PV_OS] = {"Os", RY_PT_COLOR, 1}, [RY_PV_N] = {"N", RY_PT_NORMAL, 1},
    };
    for (int k = 0; k < RY_PV_COUNT; k++)
        if (!strcmp(p->name, known[k].name))
            return p->f && p->decl.type == known[k].type && p->decl.arraylen == known[k].arraylen
                       ? k
                       : -1;
    return -1;
}

/* Whether p is for shader parameters rather than a grid variable: any
 * name but the standard ones above, "P", "Pw" and the face numbering
 * "__faceindex" and "faceid".  The binding sets a parameter of that name
 * from it (shade.c). */
static inline int ry_primvar_for_shaders(const ry_param *p)
{
    static const char *const grid[] = {"st", "s", "t", "Cs", "Os", "N", "P", "Pw",
                                       "__faceindex", "faceid"};
    for (size_t k = 0; k < sizeof grid / sizeof *grid; k++)
        if (!strcmp(p->name, grid[k]))
            return 0;
    return 1;
}

/* Collects the variables of obj that ry_pvar_which knows ("N" only on a
 * bilinear mesh; the reader has checked their counts).  osd is a mesh's
 * surface (NULL for a quadric).  Returns 0, RY_ENOMEM or an error from
 * OpenSubdiv. */
int ry_pvars_init(ry_pvars *pv, const ry_object *obj, const ry_osd *osd, ry_err *err);
void ry_pvars_release(ry_pvars *pv);

/* Overwrites the grid's Cs, Os, s, t and N (those it has) with the
 * variables' values at its points; normals go to camera space through
 * from_camera, the inverse of the object-to-camera matrix.  g->u and g->v
 * must hold the Ptex face's own (u, v).  Returns 0, RY_ENOMEM, or
 * RY_EINVAL or RY_EINTERNAL for a face OpenSubdiv cannot evaluate. */
int ry_pvars_apply(const ry_pvars *pv, const ry_osd *osd, int ptex, const ry_mat4 *from_camera,
                   ry_grid *g);

#endif
