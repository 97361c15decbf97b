/* lights.c: the standard RenderMan light sources over a grid.
 *
 * Parameters and formulas are the specification's:
 *   ambientlight: Cl = intensity * lightcolor
 *   distantlight: light travels from `from` to `to`; Cl = intensity * lightcolor
 *   pointlight:   Cl = intensity * lightcolor / d^2           (d: distance)
 *   spotlight:    Cl = intensity * lightcolor * cos^beamdistribution / d^2
 *                      * smoothstep(cos(coneangle), cos(coneangle - conedeltaangle), cos)
 * where cos is the cosine between the spot axis and the direction to the
 * point.  from/to are in shader space (the light's transform). */
#include <math.h>

#include "builtin.h"

enum { INTENSITY, LIGHTCOLOR, FROM, TO, CONEANGLE, CONEDELTA, BEAMDIST };

static const ry_sparam_decl ambient_params[] = {
    {"intensity", RY_PT_FLOAT, 1, {1}, NULL},
    {"lightcolor", RY_PT_COLOR, 1, {1, 1, 1}, NULL},
};
static const ry_sparam_decl distant_params[] = {
    {"intensity", RY_PT_FLOAT, 1, {1}, NULL},
    {"lightcolor", RY_PT_COLOR, 1, {1, 1, 1}, NULL},
    {"from", RY_PT_POINT, 1, {0, 0, 0}, NULL},
    {"to", RY_PT_POINT, 1, {0, 0, 1}, NULL},
};
static const ry_sparam_decl spot_params[] = {
    {"intensity", RY_PT_FLOAT, 1, {1}, NULL},
    {"lightcolor", RY_PT_COLOR, 1, {1, 1, 1}, NULL},
    {"from", RY_PT_POINT, 1, {0, 0, 0}, NULL},
    {"to", RY_PT_POINT, 1, {0, 0, 1}, NULL},
    {"coneangle", RY_PT_FLOAT, 1, {0.523598776f}, NULL},   /* radians(30) */
    {"conedeltaangle", RY_PT_FLOAT, 1, {0.0872664626f}, NULL}, /* radians(5) */
    {"beamdistribution", RY_PT_FLOAT, 1, {2}, NULL},
};

static ry_vec3 color_of(const ry_shader_inst *inst)
{
    float k = inst->val[INTENSITY].f[0];
    const float *c = inst->val[LIGHTCOLOR].f;
    return ry_v3(k * c[0], k * c[1], k * c[2]);
}

static ry_vec3 point_param(const ry_shader_inst *inst, int k)
{
    const float *p = inst->val[k].f;
    return ry_xform_point(&inst->shader_to_camera, ry_v3(p[0], p[1], p[2]));
}

static void ambient_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    ry_vec3 *L, *Cl;
    ry_light_outputs(ctx, &L, &Cl);
    ry_light_ambient(ctx);
    ry_vec3 c = color_of(inst);
    for (int i = 0; i < g->npts; i++)
        Cl[i] = c;
}

static void distant_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    ry_vec3 *L, *Cl;
    ry_light_outputs(ctx, &L, &Cl);
    ry_vec3 dir = ry_norm(ry_sub(point_param(inst, FROM), point_param(inst, TO)));
    ry_vec3 c = color_of(inst);
    for (int i = 0; i < g->npts; i++) {
        L[i] = dir;
        Cl[i] = c;
    }
}

static void point_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    ry_vec3 *L, *Cl;
    ry_light_outputs(ctx, &L, &Cl);
    ry_vec3 from = point_param(inst, FROM), c = color_of(inst);
    for (int i = 0; i < g->npts; i++) {
        ry_vec3 d = ry_sub(from, g->P[i]);
        float d2 = ry_dot(d, d);
        L[i] = ry_norm(d);
        Cl[i] = d2 > 0 ? ry_scale(c, 1.0f / d2) : c;
    }
}

static float smoothstep(float a, float b, float x)
{
    if (x <= a)
        return 0;
    if (x >= b)
        return 1;
    float t = (x - a) / (b - a);
    return t * t * (3 - 2 * t);
}

static void spot_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    ry_vec3 *L, *Cl;
    ry_light_outputs(ctx, &L, &Cl);
    ry_vec3 from = point_param(inst, FROM), to = point_param(inst, TO), c = color_of(inst);
    ry_vec3 axis = ry_norm(ry_sub(to, from));
    float cone = inst->val[CONEANGLE].f[0], delta = inst->val[CONEDELTA].f[0];
    float beam = inst->val[BEAMDIST].f[0];
    float cos_out = cosf(cone), cos_in = cosf(cone - delta);
    for (int i = 0; i < g->npts; i++) {
        ry_vec3 d = ry_sub(g->P[i], from);
        float d2 = ry_dot(d, d);
        float len = sqrtf(d2);
        L[i] = len > 0 ? ry_scale(d, -1.0f / len) : ry_v3(0, 0, 0);
        if (len <= 0) {
            Cl[i] = ry_v3(0, 0, 0);
            continue;
        }
        float cosang = ry_dot(d, axis) / len;
        float atten = cosang > 0 ? powf(cosang, beam) / d2 : 0;
        atten *= smoothstep(cos_out, cos_in, cosang);
        Cl[i] = ry_scale(c, atten);
    }
}

const ry_shader_class ry_sh_ambientlight = {RY_SHADER_ABI, "ambientlight", RY_SHADER_LIGHT, 0, 0,
    ambient_params, 2, NULL, ambient_shade, NULL};
const ry_shader_class ry_sh_distantlight = {RY_SHADER_ABI, "distantlight", RY_SHADER_LIGHT, 0, 0,
    distant_params, 4, NULL, distant_shade, NULL};
const ry_shader_class ry_sh_pointlight = {RY_SHADER_ABI, "pointlight", RY_SHADER_LIGHT,
    RY_VAR_P, 0, distant_params, 3, NULL, point_shade, NULL};
const ry_shader_class ry_sh_spotlight = {RY_SHADER_ABI, "spotlight", RY_SHADER_LIGHT, RY_VAR_P, 0,
    spot_params, 7, NULL, spot_shade, NULL};
