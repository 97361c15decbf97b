/* ptextest.c: the Ptex lookup times facing ratio that the legacy Ptex test
 * scenes call "ptextest" (nonquad/tritest.rib, cube/cube.rib,
 * the bordermodes RIBs); see legacy.h for what it computes.  Parameters:
 * mapname, channel, filter ("bspline"), width (1), blur (0), sharpness
 * (0), lerp (0). */
#include "legacy.h"

static const ry_sparam_decl params[LG_N] = {LEGACY_PARAMS("")};

const ry_shader_class ry_shader = {RY_SHADER_ABI, "ptextest", RY_SHADER_SURFACE,
    RY_VAR_N | RY_VAR_I | RY_VAR_OS | RY_VAR_FACEID, RY_VAR_CI | RY_VAR_OI, params, LG_N,
    NULL, legacy_ptexture_shade, NULL};
