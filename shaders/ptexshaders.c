/* ptexshaders.c: the Ptex surface and displacement built-ins.
 *
 *   ptexcolor: Ci = Os * T * (Ka * ambient() + Kd * diffuse(Nf))
 *              T: three channels of mapname from `channel` (or `firstchan`;
 *              RenderMan's name and ours, give one), a one-channel texture
 *              read as grey; missingcolor where the file cannot be used.
 *   ptexdisp:  P += normalize(N) * (offset + scale * T)
 *              T: one channel of mapname (0 where it cannot be used); the
 *              amount is a distance in shader space (the object's space at
 *              the Displacement request), so a scaled object displaces by
 *              the same amount relative to its size.  The renderer
 *              recomputes N from the displaced P.
 *
 * Both look up the grid's own face with the grid's du x dv as the filter
 * footprint (ry_shade_ptex), so the filter reads the level whose texels are
 * just smaller than a micropolygon. */
#include <string.h>

#include "builtin.h"
#include "ptexparam.h"

enum { PC_CHANNEL = RY_PP_COUNT, PC_FIRSTCHAN, PC_MISSING, PC_KA, PC_KD, PC_N };
enum { PD_CHANNEL = RY_PP_COUNT, PD_SCALE, PD_OFFSET, PD_N };

static const ry_sparam_decl ptexcolor_params[] = {
    RY_PTEX_PARAMS("bspline"),
    {"channel", RY_PT_FLOAT, 1, {0}, NULL},
    {"firstchan", RY_PT_FLOAT, 1, {0}, NULL},
    {"missingcolor", RY_PT_COLOR, 1, {1, 0, 1}, NULL},
    {"Ka", RY_PT_FLOAT, 1, {1}, NULL},
    {"Kd", RY_PT_FLOAT, 1, {1}, NULL},
};
static const ry_sparam_decl ptexdisp_params[] = {
    RY_PTEX_PARAMS("bspline"),
    {"channel", RY_PT_FLOAT, 1, {0}, NULL},
    {"scale", RY_PT_FLOAT, 1, {1}, NULL},
    {"offset", RY_PT_FLOAT, 1, {0}, NULL},
};

static ry_vec3 mulv(ry_vec3 a, ry_vec3 b) { return ry_v3(a.x * b.x, a.y * b.y, a.z * b.z); }

static void ptexcolor_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    int n = g->npts;
    float ch = inst->val[PC_CHANNEL].f[0];
    int first = (int)lroundf(ch != 0 ? ch : inst->val[PC_FIRSTCHAN].f[0]);
    ry_ptex_lookup lk = ry_ptex_params(inst, first, 3, inst->val[PC_MISSING].f);
    float *tex = ry_shade_scratch(ctx, (size_t)n * 3 * sizeof *tex);
    if (ry_shade_ptex(ctx, g, inst->val[RY_PP_MAPNAME].s, &lk, tex) == 1)
        for (int i = 0; i < n; i++)
            tex[3 * i + 1] = tex[3 * i + 2] = tex[3 * i];
    float Ka = inst->val[PC_KA].f[0], Kd = inst->val[PC_KD].f[0];
    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *amb = ry_shade_scratch(ctx, (size_t)n * sizeof *amb);
    ry_vec3 *dif = ry_shade_scratch(ctx, (size_t)n * sizeof *dif);
    memset(amb, 0, (size_t)n * sizeof *amb);
    memset(dif, 0, (size_t)n * sizeof *dif);
    ry_shade_faceforward(g, Nf);
    ry_shade_ambient(ctx, g, amb);
    ry_shade_diffuse(ctx, g, Nf, dif);
    for (int i = 0; i < n; i++) {
        ry_vec3 T = ry_v3(tex[3 * i], tex[3 * i + 1], tex[3 * i + 2]);
        ry_vec3 light = ry_add(ry_scale(amb[i], Ka), ry_scale(dif[i], Kd));
        g->Oi[i] = g->Os[i];
        g->Ci[i] = mulv(g->Os[i], mulv(T, light));
    }
}

static void ptexdisp_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    int n = g->npts;
    static const float zero = 0;
    ry_ptex_lookup lk = ry_ptex_params(inst, (int)lroundf(inst->val[PD_CHANNEL].f[0]), 1, &zero);
    float *tex = ry_shade_scratch(ctx, (size_t)n * sizeof *tex);
    ry_shade_ptex(ctx, g, inst->val[RY_PP_MAPNAME].s, &lk, tex);
    float scale = inst->val[PD_SCALE].f[0], offset = inst->val[PD_OFFSET].f[0];
    /* A camera-space step t along the unit normal covers |inv * n| * t in
     * shader space; divide by that to move the asked shader-space distance. */
    ry_mat4 inv;
    int have_inv = ry_mat_invert(&inst->shader_to_camera, &inv) == 0;
    for (int i = 0; i < n; i++) {
        ry_vec3 nn = ry_norm(g->N[i]);
        float d = offset + scale * tex[i];
        if (have_inv) {
            float l = ry_len(ry_xform_vector(&inv, nn));
            if (l > 0)
                d /= l;
        }
        g->P[i] = ry_add(g->P[i], ry_scale(nn, d));
    }
}

const ry_shader_class ry_sh_ptexcolor = {RY_SHADER_ABI, "ptexcolor", RY_SHADER_SURFACE,
    RY_VAR_N | RY_VAR_I | RY_VAR_OS | RY_VAR_FACEID, RY_VAR_CI | RY_VAR_OI, ptexcolor_params,
    PC_N, NULL, ptexcolor_shade, NULL};
const ry_shader_class ry_sh_ptexdisp = {RY_SHADER_ABI, "ptexdisp", RY_SHADER_DISPLACEMENT,
    RY_VAR_P | RY_VAR_N | RY_VAR_FACEID, RY_VAR_P, ptexdisp_params, PD_N, NULL, ptexdisp_shade,
    NULL};
