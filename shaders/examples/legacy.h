/* legacy.h: the shading of the RenderMan shaders that the Ptex authors'
 * test scenes name (../shared/ptex-legacy), shared by ptextest.c, test.c
 * and uv.c.
 *
 * Those shaders were shading language; what their scenes expect of them
 * is described in ../shared/ptex-legacy/README.md: a lookup
 *     Ptexture(mapname, channel, faceindex, u, v, du, 0, 0, dv,
 *              "width", w, "blur", b, "filter", name, "lerp", l)
 * times the facing ratio clamp(-N.I, 0, 1) of the normalised vectors.
 * Here the lookup is ry_shade_ptex over the grid (the face index is the
 * grid's face id, which includes the mesh's __faceindex; du x dv is the
 * grid's), and
 *     Ci = Os * T * clamp(-normalize(N) . normalize(I), 0, 1),  Oi = Os.
 * The facing ratio is not faceforwarded, as in the originals: a surface
 * seen from its back is black.  "sharpness" applies to the bicubic filter
 * only (0 is the B-spline, the default filter).  A one-channel texture is
 * read as grey; a missing one is magenta (and warns once). */
#ifndef LEGACY_H
#define LEGACY_H

#include <math.h>

#include "shader.h"

enum { LG_MAPNAME, LG_CHANNEL, LG_FILTER, LG_WIDTH, LG_BLUR, LG_SHARPNESS, LG_LERP, LG_N };

#define LEGACY_PARAMS(map_default)                          \
    {"mapname", RY_PT_STRING, 1, {0}, map_default},         \
    {"channel", RY_PT_FLOAT, 1, {0}, NULL},                 \
    {"filter", RY_PT_STRING, 1, {0}, "bspline"},            \
    {"width", RY_PT_FLOAT, 1, {1}, NULL},                   \
    {"blur", RY_PT_FLOAT, 1, {0}, NULL},                    \
    {"sharpness", RY_PT_FLOAT, 1, {0}, NULL},               \
    {"lerp", RY_PT_FLOAT, 1, {0}, NULL}

/* clamp(-N.I, 0, 1) per point, N and I normalised. */
static inline float legacy_facing(const ry_grid *g, int i)
{
    float f = -ry_dot(ry_norm(g->N[i]), ry_norm(g->I[i]));
    return f < 0 ? 0 : f > 1 ? 1 : f;
}

static inline void legacy_ptexture_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    static const float missing[3] = {1, 0, 1};
    ry_ptex_lookup lk;
    lk.filter = inst->val[LG_FILTER].s;
    lk.width = inst->val[LG_WIDTH].f[0];
    lk.blur = inst->val[LG_BLUR].f[0];
    lk.sharpness = inst->val[LG_SHARPNESS].f[0];
    lk.lerp = inst->val[LG_LERP].f[0] != 0;
    lk.firstchan = (int)lroundf(inst->val[LG_CHANNEL].f[0]);
    lk.nchan = -3; /* up to three: a one-channel texture is grey, not an error */
    lk.faceoffset = 0;
    lk.missing = missing;
    float *T = ry_shade_scratch(ctx, (size_t)g->npts * 3 * sizeof *T);
    int got = ry_shade_ptex(ctx, g, inst->val[LG_MAPNAME].s, &lk, T);
    for (int i = 0; i < g->npts; i++) {
        float *t = &T[3 * i];
        if (got == 1)
            t[1] = t[2] = t[0];
        float f = legacy_facing(g, i);
        g->Oi[i] = g->Os[i];
        g->Ci[i] = ry_v3(g->Os[i].x * t[0] * f, g->Os[i].y * t[1] * f, g->Os[i].z * t[2] * f);
    }
}

#endif
