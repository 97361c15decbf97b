/* shade.h: running shaders over grids (the renderer's side of shader.h).
 *
 * A ry_shade_ctx is per thread and reused grid after grid: it holds the
 * scratch arena, the lights of the object being shaded and a per-grid cache
 * of each light's L and Cl (so a light is evaluated once per grid however
 * many shading helpers ask for it).  Everything it points to that is per
 * frame (scene, camera matrices, texture cache, log) is read-only while
 * rendering, so contexts on different threads never share mutable state
 * except through the texture cache and the log, which are thread-safe. */
#ifndef RY_SHADE_H
#define RY_SHADE_H

#include <stddef.h>

#include "err.h"
#include "grid.h"
#include "log.h"
#include "scene.h"
#include "shader.h"

struct ptx_cache; /* texture/ptex.h; the shading context only passes it on */

/* What stays the same for a whole frame. */
typedef struct ry_shade_frame {
    const ry_scene *scene;
    ry_mat4 world_to_camera, camera_to_world;
    struct ptx_cache *textures; /* may be NULL: lookups then give the missing colour */
    const char *texture_path;   /* search path for texture files, may be NULL */
    ry_log *log;
    struct ry_shader_lib *shaders;
    /* reyes --strict: a texture that cannot be opened or is damaged, and a
     * shader that cannot be bound, stop the frame (ry_shade_fail) instead
     * of warning and rendering with the missing colour or the default */
    int strict;
} ry_shade_frame;

/* What the renderer knows about one object while shading it. */
typedef struct ry_shade_object {
    const ry_attrs *attrs;
    ry_mat4 object_to_camera;
    ry_shader_inst *const *lights; /* bound lights that illuminate it */
    int nlights;
} ry_shade_object;

struct ry_shade_ctx {
    const ry_shade_frame *frame;
    const ry_shade_object *obj;
    const ry_shader_inst *current; /* the binding running now, for messages */
    /* scratch arena: a list of chunks, reset per grid */
    struct ry_chunk *chunks;
    /* per-grid light cache */
    int nlight_cache;
    struct ry_light_eval *light_cache;
    /* textures this thread has looked up: a filter per (file, options) */
    struct ry_texslot *tex;
    int ntex;
    long texture_lookups;
    /* where a light shader writes */
    ry_vec3 *out_L, *out_Cl;
    int out_ambient;
    /* the first problem --strict made an error (ry_shade_fail); err.code
     * is 0 until then */
    ry_err err;
};

/* Records the context's first error, placed at file:line (file may be
 * NULL): ry_shade_run and ry_shader_bind then return err.code, and the
 * caller stops the frame with err.msg. */
void ry_shade_fail(ry_shade_ctx *ctx, int code, const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

void ry_shade_ctx_init(ry_shade_ctx *ctx, const ry_shade_frame *frame);
void ry_shade_ctx_release(ry_shade_ctx *ctx);
/* Releases the context's texture filters (shade_tex.c). */
void ry_shade_tex_release(ry_shade_ctx *ctx);

/* The shader classes of a run: the built-ins plus user shaders (NAME.so on
 * the search path), loaded on first use and kept until ry_shader_lib_free.
 * Thread-safe. */
typedef struct ry_shader_lib ry_shader_lib;
ry_shader_lib *ry_shader_lib_new(ry_log *log);
void ry_shader_lib_free(ry_shader_lib *lib);
/* Finds a class by name: a user shader on `path` (':'-separated) first,
 * then the built-ins.  NULL if neither has it. */
const ry_shader_class *ry_shader_lib_find(ry_shader_lib *lib, const char *name, const char *path);

/* Binds a shader reference to a class and resolves its parameter values:
 * the class's defaults, then the request's values, then those of obj's
 * primitive variables named like a parameter that have one value for the
 * object (constant, or uniform on one face); obj may be NULL.  On an
 * unknown name, a kind mismatch or a failed init it warns once and
 * returns RY_EINVAL; the caller then uses its default.  With the frame's
 * strict set it records the problem with ry_shade_fail instead.
 * shader_to_camera is the transform in force at the request. */
int ry_shader_bind(ry_shade_ctx *ctx, const ry_shader_ref *ref, ry_shader_kind kind,
                   const ry_mat4 *shader_to_camera, const char *shader_path,
                   const ry_object *obj, ry_shader_inst **out);
/* Warns, once a name, about obj's primitive variables meant for shader
 * parameters (ry_primvar_for_shaders) that none of the n bindings took. */
void ry_shader_warn_unused(ry_shade_ctx *ctx, const ry_object *obj,
                           const ry_shader_inst *const *insts, int n);
void ry_shader_inst_free(ry_shader_inst *inst);

/* Runs a surface or displacement shader over the grid of an object; a NULL
 * inst runs the default surface (a binding that failed has warned already).
 * Returns 0, RY_ENOMEM when scratch memory ran out (the grid is then
 * dropped), or the code of an error ry_shade_fail recorded (--strict). */
int ry_shade_run(ry_shade_ctx *ctx, const ry_shade_object *obj, const ry_shader_inst *inst,
                 ry_grid *g);

#endif
