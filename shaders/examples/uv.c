/* uv.c: the "uv" shader of the legacy nonquad/uv.rib: each Ptex face's
 * own (u, v) as red and green, times the facing ratio the legacy shaders
 * share (legacy.h):
 *     Ci = Os * (u, v, 0) * clamp(-normalize(N) . normalize(I), 0, 1).
 * (The built-in showuv is the same without the facing ratio.) */
#include "legacy.h"

static void shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    for (int i = 0; i < g->npts; i++) {
        float f = legacy_facing(g, i);
        g->Oi[i] = g->Os[i];
        g->Ci[i] = ry_v3(g->Os[i].x * g->u[i] * f, g->Os[i].y * g->v[i] * f, 0);
    }
}

const ry_shader_class ry_shader = {RY_SHADER_ABI, "uv", RY_SHADER_SURFACE,
    RY_VAR_UV | RY_VAR_N | RY_VAR_I | RY_VAR_OS, RY_VAR_CI | RY_VAR_OI, NULL, 0, NULL, shade,
    NULL};
