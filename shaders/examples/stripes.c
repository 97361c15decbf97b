/* stripes.c: an example user shader, and the template for writing one.
 *
 *   Ci = Os * mix(color1, color2, step(0.5, frac(x * frequency)))
 *           * (Ka * ambient() + Kd * diffuse(Nf))
 *
 * where x is the face's own u (direction "u", the default) or v (direction
 * "v"): stripes across every Ptex face, frequency of them per face.  As in
 * the shading language, step(0.5, y) is 0 for y < 0.5 and 1 otherwise.
 *
 * Building.  `make` builds every shaders/examples/NAME.c into
 * build/rel/shaders/NAME.so (build/san/... for SAN=1).  By hand:
 *
 *     cc -std=c11 -O2 -fPIC -shared -Ishaders -Ireyes -Itexture \
 *        shaders/examples/stripes.c -o stripes.so
 *
 * A shader sees only shaders/shader.h (and the grid, maths and parameter
 * headers it includes); the ry_shade_* services it calls live in the reyes
 * binary, which exports them, so the .so links against nothing.
 *
 * Using.  `Surface "stripes" "float frequency" [4]` in a RIB finds
 * stripes.so on the shader search path: the directories of --shader-path,
 * then Option "searchpath" "shader" ["dir:dir"] (relative entries are
 * relative to the RIB file).  A user shader of a built-in's name replaces
 * that built-in for the scenes that find it.  scenes/examples/stripes.rib
 * uses this one:
 *
 *     reyes render --shader-path build/rel/shaders scenes/examples/stripes.rib
 *
 * The rules a shader follows (shader.h says more):
 *   - export one `const ry_shader_class ry_shader` whose name is the file's
 *     name and whose abi is RY_SHADER_ABI;
 *   - declare every parameter with its type and default: the renderer
 *     checks RIB values against them and hands them over in declaration
 *     order as inst->val[k];
 *   - declare in `reads` every grid variable read (the dicer computes only
 *     those; P, Ci, Oi and the face id are always there) and in `writes`
 *     what is written (a surface writes Ci and Oi);
 *   - loop over the whole grid; take temporary arrays from
 *     ry_shade_scratch (freed after the grid) rather than malloc. */
#include <math.h>
#include <string.h>

#include "shader.h"

enum { FREQUENCY, COLOR1, COLOR2, DIRECTION, KA, KD, NPARAMS };

static const ry_sparam_decl params[NPARAMS] = {
    {"frequency", RY_PT_FLOAT, 1, {4}, NULL},
    {"color1", RY_PT_COLOR, 1, {0.9f, 0.9f, 0.85f}, NULL},
    {"color2", RY_PT_COLOR, 1, {0.2f, 0.3f, 0.6f}, NULL},
    {"direction", RY_PT_STRING, 1, {0}, "u"},
    {"Ka", RY_PT_FLOAT, 1, {1}, NULL},
    {"Kd", RY_PT_FLOAT, 1, {1}, NULL},
};

static void shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    int n = g->npts;
    float freq = inst->val[FREQUENCY].f[0];
    const float *c1 = inst->val[COLOR1].f, *c2 = inst->val[COLOR2].f;
    const float *x = strcmp(inst->val[DIRECTION].s, "v") == 0 ? g->v : g->u;
    float Ka = inst->val[KA].f[0], Kd = inst->val[KD].f[0];

    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *amb = ry_shade_scratch(ctx, (size_t)n * sizeof *amb);
    ry_vec3 *dif = ry_shade_scratch(ctx, (size_t)n * sizeof *dif);
    memset(amb, 0, (size_t)n * sizeof *amb); /* the lighting helpers add into these */
    memset(dif, 0, (size_t)n * sizeof *dif);
    ry_shade_faceforward(g, Nf);
    ry_shade_ambient(ctx, g, amb);
    ry_shade_diffuse(ctx, g, Nf, dif);

    for (int i = 0; i < n; i++) {
        float y = x[i] * freq;
        const float *c = y - floorf(y) < 0.5f ? c1 : c2;
        ry_vec3 L = ry_add(ry_scale(amb[i], Ka), ry_scale(dif[i], Kd));
        g->Oi[i] = g->Os[i];
        g->Ci[i] = ry_v3(g->Os[i].x * c[0] * L.x, g->Os[i].y * c[1] * L.y,
                         g->Os[i].z * c[2] * L.z);
    }
}

const ry_shader_class ry_shader = {
    RY_SHADER_ABI, "stripes", RY_SHADER_SURFACE,
    RY_VAR_UV | RY_VAR_N | RY_VAR_I | RY_VAR_OS, /* reads (P: lights read it; always made) */
    RY_VAR_CI | RY_VAR_OI,                       /* writes */
    params, NPARAMS,
    NULL, shade, NULL,                           /* no per-binding state */
};
