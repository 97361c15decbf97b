/* ptexparam.h: the Ptex lookup parameters of the texture-reading built-ins.
 *
 * ptexcolor, ptexdisp, showtexels and showlevel all start their parameter
 * lists with this block, in this order, so the RIB names mean the same in
 * each and one function turns them into a ry_ptex_lookup.  RenderMan's
 * Ptexture took lerp as a float; any non-zero value turns it on. */
#ifndef RY_PTEXPARAM_H
#define RY_PTEXPARAM_H

#include <math.h>

#include "shader.h"

enum {
    RY_PP_MAPNAME, RY_PP_FILTER, RY_PP_WIDTH, RY_PP_BLUR, RY_PP_SHARPNESS, RY_PP_LERP,
    RY_PP_FACEOFFSET,
    RY_PP_COUNT /* the index of a shader's first own parameter */
};

#define RY_PTEX_PARAMS(filter_default)                       \
    {"mapname", RY_PT_STRING, 1, {0}, ""},                   \
    {"filter", RY_PT_STRING, 1, {0}, filter_default},        \
    {"width", RY_PT_FLOAT, 1, {1}, NULL},                    \
    {"blur", RY_PT_FLOAT, 1, {0}, NULL},                     \
    {"sharpness", RY_PT_FLOAT, 1, {0}, NULL},                \
    {"lerp", RY_PT_FLOAT, 1, {0}, NULL},                     \
    {"faceoffset", RY_PT_FLOAT, 1, {0}, NULL}

/* The lookup the block describes, for nchan channels from firstchan. */
static inline ry_ptex_lookup ry_ptex_params(const ry_shader_inst *inst, int firstchan, int nchan,
                                            const float *missing)
{
    ry_ptex_lookup lk;
    lk.filter = inst->val[RY_PP_FILTER].s;
    lk.width = inst->val[RY_PP_WIDTH].f[0];
    lk.blur = inst->val[RY_PP_BLUR].f[0];
    lk.sharpness = inst->val[RY_PP_SHARPNESS].f[0];
    lk.lerp = inst->val[RY_PP_LERP].f[0] != 0;
    lk.firstchan = firstchan;
    lk.nchan = nchan;
    /* clamped first: past an int, lroundf's result is undefined, and face
     * ids (below 2^26) plus the offset must not overflow either; a face
     * that far off is out of range, which the lookup says */
    float fo = inst->val[RY_PP_FACEOFFSET].f[0];
    lk.faceoffset = fo > 0x1p30f ? 1 << 30 : fo < -0x1p30f ? -(1 << 30)
                    : fo == fo ? (int)lroundf(fo) : 0;
    lk.missing = missing;
    return lk;
}

/* A colour for an id that tells neighbours apart: a 32-bit mix of the id
 * mapped to channels in [0.25, 1] (never black, so shading stays visible). */
static inline ry_vec3 ry_id_color(int id)
{
    uint32_t h = (uint32_t)id * 0x9e3779b1u;
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    h *= 0xc2b2ae35u;
    h ^= h >> 16;
    return ry_v3(0.25f + 0.75f * (float)(h & 0xff) / 255.0f,
                 0.25f + 0.75f * (float)((h >> 8) & 0xff) / 255.0f,
                 0.25f + 0.75f * (float)((h >> 16) & 0xff) / 255.0f);
}

#endif
