/* surfaces.c: the classic RenderMan surfaces: constant, matte, plastic,
 * metal, and the renderer's default surface.
 *
 * Each follows the shading-language original of the RenderMan
 * specification line for line, over the whole grid:
 *   matte:   Ci = Os * Cs * (Ka*ambient() + Kd*diffuse(Nf))
 *   plastic: Ci = Os * (Cs * (Ka*ambient() + Kd*diffuse(Nf))
 *                       + specularcolor * Ks * specular(Nf, V, roughness))
 *   metal:   Ci = Os * Cs * (Ka*ambient() + Ks*specular(Nf, V, roughness))
 * defaultsurface is the facing-ratio look used when no surface is bound:
 *   Ci = Os * Cs * (0.2 + 0.8 * |Nf . V|). */
#include <string.h>

#include "builtin.h"

enum { KA, KD, KS, ROUGH, SPECCOL };

static const ry_sparam_decl matte_params[] = {
    {"Ka", RY_PT_FLOAT, 1, {1}, NULL},
    {"Kd", RY_PT_FLOAT, 1, {1}, NULL},
};
static const ry_sparam_decl plastic_params[] = {
    {"Ka", RY_PT_FLOAT, 1, {1}, NULL},
    {"Kd", RY_PT_FLOAT, 1, {0.5f}, NULL},
    {"Ks", RY_PT_FLOAT, 1, {0.5f}, NULL},
    {"roughness", RY_PT_FLOAT, 1, {0.1f}, NULL},
    {"specularcolor", RY_PT_COLOR, 1, {1, 1, 1}, NULL},
};
static const ry_sparam_decl metal_params[] = {
    {"Ka", RY_PT_FLOAT, 1, {1}, NULL},
    {"Ks", RY_PT_FLOAT, 1, {1}, NULL},
    {"roughness", RY_PT_FLOAT, 1, {0.1f}, NULL},
};

static ry_vec3 mulv(ry_vec3 a, ry_vec3 b) { return ry_v3(a.x * b.x, a.y * b.y, a.z * b.z); }

static ry_vec3 *zeroed(ry_shade_ctx *ctx, int n)
{
    ry_vec3 *v = ry_shade_scratch(ctx, (size_t)n * sizeof *v);
    memset(v, 0, (size_t)n * sizeof *v);
    return v;
}

static void constant_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    for (int i = 0; i < g->npts; i++) {
        g->Oi[i] = g->Os[i];
        g->Ci[i] = mulv(g->Os[i], g->Cs[i]);
    }
}

static void matte_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    float Ka = inst->val[KA].f[0], Kd = inst->val[KD].f[0];
    int n = g->npts;
    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *amb = zeroed(ctx, n), *dif = zeroed(ctx, n);
    ry_shade_faceforward(g, Nf);
    ry_shade_ambient(ctx, g, amb);
    ry_shade_diffuse(ctx, g, Nf, dif);
    for (int i = 0; i < n; i++) {
        ry_vec3 light = ry_add(ry_scale(amb[i], Ka), ry_scale(dif[i], Kd));
        g->Oi[i] = g->Os[i];
        g->Ci[i] = mulv(g->Os[i], mulv(g->Cs[i], light));
    }
}

static void plastic_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    float Ka = inst->val[KA].f[0], Kd = inst->val[KD].f[0], Ks = inst->val[KS].f[0];
    float rough = inst->val[ROUGH].f[0];
    const float *sc = inst->val[SPECCOL].f;
    ry_vec3 spc = ry_v3(sc[0] * Ks, sc[1] * Ks, sc[2] * Ks);
    int n = g->npts;
    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *V = ry_shade_scratch(ctx, (size_t)n * sizeof *V);
    ry_vec3 *amb = zeroed(ctx, n), *dif = zeroed(ctx, n), *spec = zeroed(ctx, n);
    ry_shade_faceforward(g, Nf);
    ry_shade_view(g, V);
    ry_shade_ambient(ctx, g, amb);
    ry_shade_diffuse(ctx, g, Nf, dif);
    ry_shade_specular(ctx, g, Nf, V, rough, spec);
    for (int i = 0; i < n; i++) {
        ry_vec3 d = mulv(g->Cs[i], ry_add(ry_scale(amb[i], Ka), ry_scale(dif[i], Kd)));
        g->Oi[i] = g->Os[i];
        g->Ci[i] = mulv(g->Os[i], ry_add(d, mulv(spc, spec[i])));
    }
}

static void metal_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    float Ka = inst->val[0].f[0], Ks = inst->val[1].f[0], rough = inst->val[2].f[0];
    int n = g->npts;
    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *V = ry_shade_scratch(ctx, (size_t)n * sizeof *V);
    ry_vec3 *amb = zeroed(ctx, n), *spec = zeroed(ctx, n);
    ry_shade_faceforward(g, Nf);
    ry_shade_view(g, V);
    ry_shade_ambient(ctx, g, amb);
    ry_shade_specular(ctx, g, Nf, V, rough, spec);
    for (int i = 0; i < n; i++) {
        ry_vec3 light = ry_add(ry_scale(amb[i], Ka), ry_scale(spec[i], Ks));
        g->Oi[i] = g->Os[i];
        g->Ci[i] = mulv(g->Os[i], mulv(g->Cs[i], light));
    }
}

static void default_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    int n = g->npts;
    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *V = ry_shade_scratch(ctx, (size_t)n * sizeof *V);
    ry_shade_faceforward(g, Nf);
    ry_shade_view(g, V);
    for (int i = 0; i < n; i++) {
        float f = 0.2f + 0.8f * fabsf(ry_dot(Nf[i], V[i]));
        g->Oi[i] = g->Os[i];
        g->Ci[i] = mulv(g->Os[i], ry_scale(g->Cs[i], f));
    }
}

#define LIT (RY_VAR_N | RY_VAR_I | RY_VAR_P | RY_VAR_CS | RY_VAR_OS)
#define OUT (RY_VAR_CI | RY_VAR_OI)

const ry_shader_class ry_sh_constant = {RY_SHADER_ABI, "constant", RY_SHADER_SURFACE,
    RY_VAR_CS | RY_VAR_OS, OUT, NULL, 0, NULL, constant_shade, NULL};
const ry_shader_class ry_sh_matte = {RY_SHADER_ABI, "matte", RY_SHADER_SURFACE, LIT, OUT,
    matte_params, 2, NULL, matte_shade, NULL};
const ry_shader_class ry_sh_plastic = {RY_SHADER_ABI, "plastic", RY_SHADER_SURFACE, LIT, OUT,
    plastic_params, 5, NULL, plastic_shade, NULL};
const ry_shader_class ry_sh_metal = {RY_SHADER_ABI, "metal", RY_SHADER_SURFACE, LIT, OUT,
    metal_params, 3, NULL, metal_shade, NULL};
const ry_shader_class ry_sh_defaultsurface = {RY_SHADER_ABI, "defaultsurface", RY_SHADER_SURFACE,
    LIT, OUT, NULL, 0, NULL, default_shade, NULL};
