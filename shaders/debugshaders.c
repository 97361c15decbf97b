/* debugshaders.c: surfaces that show what the renderer and the texture
 * filter see, for seam, winding and filtering problems.
 *
 *   showfaces:  each Ptex face (face id + faceoffset) in its own colour
 *               (ry_id_color), times a facing ratio 0.3 + 0.7 |Nf.V| when
 *               `shade` is 1; points within edgewidth (in the face's u, v)
 *               of u or v = 0 or 1 take edgecolor.
 *   showuv:     Ci = (u, v, 0).
 *   showtexels: the texel grid of the Ptex level the lookup (the block of
 *               ptexparam.h) reads for the grid's du x dv: texel
 *               (tu, tv) = floor(u * 2^ulog2), floor(v * 2^vlog2) at that
 *               level, coloured c = ry_id_color(face) when tu + tv is odd
 *               and c / 2 when even; points within edgewidth (a fraction
 *               of a texel) of a texel edge take edgecolor.  Where the
 *               texture cannot be used (or the mesh is triangular), c / 4.
 *   showlevel:  the level the lookup reads: palette[ulog2] when
 *               ulog2 == vlog2, else the mean of palette[ulog2] and
 *               palette[vlog2]; darkened by half where that is the face's
 *               own resolution (the filter cannot go finer: texels larger
 *               than the footprint).  palette: 0 dark blue, 1 blue, 2 cyan,
 *               3 green, 4 yellow-green, 5 yellow, 6 orange, 7 red,
 *               8 magenta, 9 violet, 10 white, 11+ grey.
 * All write Oi = Os and Ci multiplied by Os.  With "constant" shading
 * interpolation a micropolygon shows its first corner's colour, so at a
 * matching resolution showtexels draws every texel as exactly one
 * micropolygon. */
#include <math.h>

#include "builtin.h"
#include "ptexparam.h"

static ry_vec3 mulv(ry_vec3 a, ry_vec3 b) { return ry_v3(a.x * b.x, a.y * b.y, a.z * b.z); }

static void out_color(ry_grid *g, int i, ry_vec3 c)
{
    g->Oi[i] = g->Os[i];
    g->Ci[i] = mulv(g->Os[i], c);
}

/* --- showfaces ---------------------------------------------------------------- */

enum { SF_FACEOFFSET, SF_EDGEWIDTH, SF_EDGECOLOR, SF_SHADE, SF_N };
static const ry_sparam_decl showfaces_params[] = {
    {"faceoffset", RY_PT_FLOAT, 1, {0}, NULL},
    {"edgewidth", RY_PT_FLOAT, 1, {0.02f}, NULL},
    {"edgecolor", RY_PT_COLOR, 1, {0, 0, 0}, NULL},
    {"shade", RY_PT_FLOAT, 1, {1}, NULL},
};

static int near_edge(float x, float w) { return x < w || x > 1 - w; }

static void showfaces_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    int n = g->npts;
    ry_vec3 base = ry_id_color(g->faceid + (int)lroundf(inst->val[SF_FACEOFFSET].f[0]));
    float ew = inst->val[SF_EDGEWIDTH].f[0];
    const float *ec = inst->val[SF_EDGECOLOR].f;
    int shade = inst->val[SF_SHADE].f[0] != 0;
    ry_vec3 *Nf = ry_shade_scratch(ctx, (size_t)n * sizeof *Nf);
    ry_vec3 *V = ry_shade_scratch(ctx, (size_t)n * sizeof *V);
    if (shade) {
        ry_shade_faceforward(g, Nf);
        ry_shade_view(g, V);
    }
    for (int i = 0; i < n; i++) {
        ry_vec3 c = base;
        if (ew > 0 && (near_edge(g->u[i], ew) || near_edge(g->v[i], ew)))
            c = ry_v3(ec[0], ec[1], ec[2]);
        else if (shade)
            c = ry_scale(c, 0.3f + 0.7f * fabsf(ry_dot(Nf[i], V[i])));
        out_color(g, i, c);
    }
}

/* --- showuv ------------------------------------------------------------------- */

static void showuv_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    for (int i = 0; i < g->npts; i++)
        out_color(g, i, ry_v3(g->u[i], g->v[i], 0));
}

/* --- showtexels, showlevel ---------------------------------------------------------- */

enum { ST_EDGEWIDTH = RY_PP_COUNT, ST_EDGECOLOR, ST_N };
static const ry_sparam_decl showtexels_params[] = {
    RY_PTEX_PARAMS("bspline"),
    {"edgewidth", RY_PT_FLOAT, 1, {0}, NULL},
    {"edgecolor", RY_PT_COLOR, 1, {0, 0, 0}, NULL},
};
static const ry_sparam_decl showlevel_params[] = {RY_PTEX_PARAMS("bspline")};

/* floor(x * 2^lg) clamped to the level's texels, and x's distance to the
 * nearest texel edge in texels. */
static int texel_of(float x, int lg, float *edge)
{
    float R = (float)(1 << lg), p = x * R;
    int t = (int)floorf(p);
    t = t < 0 ? 0 : t > (1 << lg) - 1 ? (1 << lg) - 1 : t;
    float f = p - floorf(p);
    *edge = f < 1 - f ? f : 1 - f;
    return t;
}

static void showtexels_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    ry_ptex_lookup lk = ry_ptex_params(inst, 0, 1, NULL);
    ry_ptex_level lv;
    ry_vec3 c = ry_id_color(g->faceid + lk.faceoffset);
    if (ry_shade_ptex_level(ctx, g, inst->val[RY_PP_MAPNAME].s, &lk, &lv) != 0) {
        for (int i = 0; i < g->npts; i++)
            out_color(g, i, ry_scale(c, 0.25f));
        return;
    }
    float ew = inst->val[ST_EDGEWIDTH].f[0];
    const float *ec = inst->val[ST_EDGECOLOR].f;
    for (int i = 0; i < g->npts; i++) {
        float eu, ev;
        int tu = texel_of(g->u[i], lv.ulog2, &eu), tv = texel_of(g->v[i], lv.vlog2, &ev);
        if (ew > 0 && (eu < ew || ev < ew))
            out_color(g, i, ry_v3(ec[0], ec[1], ec[2]));
        else
            out_color(g, i, (tu + tv) & 1 ? c : ry_scale(c, 0.5f));
    }
}

static const float palette[12][3] = {
    {0, 0, 0.4f}, {0, 0.2f, 1}, {0, 0.8f, 1}, {0, 0.8f, 0}, {0.6f, 0.9f, 0}, {1, 1, 0},
    {1, 0.55f, 0}, {1, 0, 0}, {1, 0, 1}, {0.55f, 0.2f, 1}, {1, 1, 1}, {0.5f, 0.5f, 0.5f},
};

static ry_vec3 level_color(int lg)
{
    const float *p = palette[lg < 0 ? 0 : lg > 11 ? 11 : lg];
    return ry_v3(p[0], p[1], p[2]);
}

static void showlevel_shade(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g)
{
    ry_ptex_lookup lk = ry_ptex_params(inst, 0, 1, NULL);
    ry_ptex_level lv;
    ry_vec3 c = ry_v3(0.1f, 0.1f, 0.1f);
    if (ry_shade_ptex_level(ctx, g, inst->val[RY_PP_MAPNAME].s, &lk, &lv) == 0) {
        c = ry_scale(ry_add(level_color(lv.ulog2), level_color(lv.vlog2)), 0.5f);
        if (lv.ulog2 == lv.face_ulog2 && lv.vlog2 == lv.face_vlog2 && !lv.constant)
            c = ry_scale(c, 0.5f);
    }
    for (int i = 0; i < g->npts; i++)
        out_color(g, i, c);
}

#define OUT (RY_VAR_CI | RY_VAR_OI)
const ry_shader_class ry_sh_showfaces = {RY_SHADER_ABI, "showfaces", RY_SHADER_SURFACE,
    RY_VAR_UV | RY_VAR_N | RY_VAR_I | RY_VAR_OS | RY_VAR_FACEID, OUT, showfaces_params, SF_N,
    NULL, showfaces_shade, NULL};
const ry_shader_class ry_sh_showuv = {RY_SHADER_ABI, "showuv", RY_SHADER_SURFACE,
    RY_VAR_UV | RY_VAR_OS, OUT, NULL, 0, NULL, showuv_shade, NULL};
const ry_shader_class ry_sh_showtexels = {RY_SHADER_ABI, "showtexels", RY_SHADER_SURFACE,
    RY_VAR_UV | RY_VAR_OS | RY_VAR_FACEID, OUT, showtexels_params, ST_N, NULL,
    showtexels_shade, NULL};
const ry_shader_class ry_sh_showlevel = {RY_SHADER_ABI, "showlevel", RY_SHADER_SURFACE,
    RY_VAR_OS | RY_VAR_FACEID, OUT, showlevel_params, RY_PP_COUNT, NULL, showlevel_shade, NULL};
