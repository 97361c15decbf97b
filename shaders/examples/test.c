/* test.c: the shader tri/triangle.rib of the legacy Ptex scenes calls
 * "test", with no parameters.  It is taken to be ptextest (legacy.h) with
 * the one texture that scene's folder has for its nine Loop triangles,
 * "tri.ptx", as the default mapname: the original is lost, so this is a
 * guess, written down here as one. */
#include "legacy.h"

static const ry_sparam_decl params[LG_N] = {LEGACY_PARAMS("tri.ptx")};

const ry_shader_class ry_shader = {RY_SHADER_ABI, "test", RY_SHADER_SURFACE,
    RY_VAR_N | RY_VAR_I | RY_VAR_OS | RY_VAR_FACEID, RY_VAR_CI | RY_VAR_OI, params, LG_N,
    NULL, legacy_ptexture_shade, NULL};
