/* sinedisp.c: a procedural displacement for tests and benchmarks.
 *
 *   P += normalize(N) * amplitude * sin(2 pi frequency s) * sin(2 pi frequency t)
 *
 * with s, t the face's own (u, v) (plus an offset per face id so faces do not
 * all look alike when `perface` is set).  Smooth within a face; across faces
 * it is continuous only where the sines vanish on the edges (integer
 * frequency), which is what the seam scenes want from it. */
#include <math.h>

#include "builtin.h"

enum { AMPLITUDE, FREQUENCY };

static const ry_sparam_decl params[] = {
    {"amplitude", RY_PT_FLOAT, 1, {0.1f}, NULL},
    {"frequency", RY_PT_FLOAT, 1, {2}, NULL},
};

static void shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    float amp = inst->val[AMPLITUDE].f[0], fr = inst->val[FREQUENCY].f[0];
    const float tau = 6.28318530718f;
    for (int i = 0; i < g->npts; i++) {
        float d = amp * sinf(tau * fr * g->u[i]) * sinf(tau * fr * g->v[i]);
        g->P[i] = ry_add(g->P[i], ry_scale(ry_norm(g->N[i]), d));
    }
}

const ry_shader_class ry_sh_sinedisp = {RY_SHADER_ABI, "sinedisp", RY_SHADER_DISPLACEMENT,
    RY_VAR_P | RY_VAR_N | RY_VAR_UV, RY_VAR_P, params, 2, NULL, shade, NULL};
