/* builtin.h: the built-in shader classes (one file each in shaders/). */
#ifndef RY_BUILTIN_H
#define RY_BUILTIN_H

#include "shader.h"

extern const ry_shader_class ry_sh_constant, ry_sh_matte, ry_sh_plastic, ry_sh_metal;
extern const ry_shader_class ry_sh_defaultsurface;
extern const ry_shader_class ry_sh_ambientlight, ry_sh_distantlight, ry_sh_pointlight,
    ry_sh_spotlight;
extern const ry_shader_class ry_sh_sinedisp;
extern const ry_shader_class ry_sh_ptexcolor, ry_sh_ptexdisp;
extern const ry_shader_class ry_sh_showfaces, ry_sh_showuv, ry_sh_showtexels, ry_sh_showlevel;

#endif
