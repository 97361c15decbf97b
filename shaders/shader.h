/* shader.h: the interface between the renderer and shaders written in C.
 *
 * A shader is a class (name, kind, declared parameters with defaults, the
 * grid variables it reads and writes) plus a function that runs over a
 * whole grid at once.  The renderer binds a class to an object with the
 * parameter values of a RIB Surface/Displacement/LightSource request,
 * then those of the object's primitive variables named like a parameter
 * that have one value for the object; the values of one binding are a
 * ry_shader_inst.
 *
 * Built-in classes are registered in registry.c.  User shaders are shared
 * objects named NAME.so on the shader search path that export
 *
 *     const ry_shader_class ry_shader = { RY_SHADER_ABI, "NAME", ... };
 *
 * and may call every ry_shade_* function below (the reyes binary exports
 * them).  See shaders/examples/ for a complete one.
 *
 * All positions and directions a shader sees are in camera space; a shader
 * transforms its own parameters with ry_shade_xform_* when it needs another
 * space.  Shaders must not keep pointers to grid arrays after returning. */
#ifndef RY_SHADER_H
#define RY_SHADER_H

#include <stdint.h>

#include "grid.h"
#include "mathx.h"
#include "param.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Bumped whenever ry_shader_class, ry_grid, ry_shader_inst or the services
 * change shape, so a shader built against other headers is refused with a
 * message instead of reading the wrong fields.  2: ry_grid.uvjac. */
#define RY_SHADER_ABI 2

typedef enum {
    RY_SHADER_SURFACE,
    RY_SHADER_DISPLACEMENT,
    RY_SHADER_LIGHT,
    RY_SHADER_IMAGER
} ry_shader_kind;

/* A declared parameter.  Floats, colors, points, vectors and normals keep
 * their defaults in dflt (arraylen * element size floats, at most 16);
 * strings in sdflt. */
typedef struct ry_sparam_decl {
    const char *name;
    ry_ptype type;
    int arraylen;   /* 1 for a scalar */
    float dflt[16];
    const char *sdflt;
} ry_sparam_decl;

/* The value of one parameter in one binding. */
typedef struct ry_sval {
    float f[16];
    const char *s; /* borrowed from the request, the object or the default; lives
                    * as long as the binding */
} ry_sval;

typedef struct ry_shader_class ry_shader_class;
typedef struct ry_shader_inst ry_shader_inst;
typedef struct ry_shade_ctx ry_shade_ctx;

struct ry_shader_inst {
    const ry_shader_class *cls;
    ry_sval *val;             /* [cls->nparams], in declaration order */
    void *state;              /* whatever cls->init made; NULL if no init */
    ry_mat4 shader_to_camera; /* "shader" space: the transform at the binding */
};

struct ry_shader_class {
    int abi;                  /* RY_SHADER_ABI */
    const char *name;
    ry_shader_kind kind;
    uint32_t reads;           /* RY_VAR_* the shader reads */
    uint32_t writes;          /* RY_VAR_* it writes */
    const ry_sparam_decl *params;
    int nparams;
    /* Optional: called once per binding; returns 0 or a negative code
     * (the binding then falls back to the default shader, with a warning). */
    int (*init)(ry_shader_inst *inst, ry_shade_ctx *ctx);
    void (*shade)(const ry_shader_inst *inst, ry_shade_ctx *ctx, ry_grid *g);
    void (*release)(ry_shader_inst *inst); /* optional: frees inst->state */
};

/* --- Services for shaders ------------------------------------------------ */

/* Per-grid scratch memory, 16-byte aligned, released after the grid has
 * been shaded.  Never NULL (the renderer aborts the grid on OOM). */
void *ry_shade_scratch(ry_shade_ctx *ctx, size_t bytes);

/* Lighting over the whole grid, from the lights that illuminate the object
 * being shaded.  Nf is the forward-facing shading normal per point; V the
 * unit vector toward the eye (-normalize(I)).  Results are added into out
 * (npts colors), which the caller initialises. */
void ry_shade_ambient(ry_shade_ctx *ctx, const ry_grid *g, ry_vec3 *out);
void ry_shade_diffuse(ry_shade_ctx *ctx, const ry_grid *g, const ry_vec3 *Nf, ry_vec3 *out);
void ry_shade_specular(ry_shade_ctx *ctx, const ry_grid *g, const ry_vec3 *Nf, const ry_vec3 *V,
                       float roughness, ry_vec3 *out);

/* An illuminance loop for shaders that light in their own way: the number
 * of lights, and light k evaluated at the grid's points: L[i] is the unit
 * vector from the point toward the light, Cl[i] the colour arriving.
 * Returns 1 for an ambient light (L undefined), 0 otherwise. */
int ry_shade_nlights(ry_shade_ctx *ctx);
int ry_shade_light(ry_shade_ctx *ctx, const ry_grid *g, int k, const ry_vec3 **L,
                   const ry_vec3 **Cl);

/* For light shaders: the arrays to fill for the grid being lit (L: unit
 * vector from the point toward the light; Cl: colour arriving, zeroed
 * beforehand).  An ambient light calls ry_light_ambient and fills only Cl. */
void ry_light_outputs(ry_shade_ctx *ctx, ry_vec3 **L, ry_vec3 **Cl);
void ry_light_ambient(ry_shade_ctx *ctx);

/* Shading helpers. */
void ry_shade_faceforward(const ry_grid *g, ry_vec3 *Nf); /* unit N facing -I */
void ry_shade_view(const ry_grid *g, ry_vec3 *V);          /* -normalize(I) */
/* calculatenormal(P): normals of the grid's current P by differences along
 * the lattice (central inside, one-sided of second order on the border),
 * oriented like the grid's undisplaced normal: the direction of Ng at the
 * first point whose
 * dPdu x dPdv is not degenerate decides the sign for the whole grid
 * (needs P, and Ng, dPdu, dPdv for the orientation; without them the
 * result is oriented as dPdu x dPdv).  Not normalised.  The renderer
 * recomputes N this way after every displacement shader itself; this is
 * for shaders that want the displaced normal before they return. */
void ry_shade_calculatenormal(const ry_grid *g, ry_vec3 *out);

/* Named spaces: "camera"/"current", "world", "object", "shader", "screen"
 * is not supported; a coordinate system from the scene.  Returns 0 and the
 * transform from that space to camera space, or -1 if unknown. */
int ry_shade_space(ry_shade_ctx *ctx, const ry_shader_inst *inst, const char *space,
                   ry_mat4 *to_camera);

/* Ptex lookups over the whole grid, by file name through the renderer's
 * shared texture cache, with the grid's own du x dv as the footprint.  A
 * relative name is looked for as given, then in each texture search-path
 * directory, then by its last component in each of them (with a warning
 * naming the file used: for scenes exported with another folder layout).  out
 * receives npts * nchan floats.  A missing or bad texture fills `missing`
 * (nchan floats, or zeros when NULL) and warns once per file.  Returns the
 * number of channels the file actually has from firstchan (<= nchan), or
 * 0 when the texture could not be used. */
typedef struct ry_ptex_lookup {
    const char *filter;  /* "point" "bilinear" "box" "gaussian" "bicubic" "bspline"
                          * "catmullrom" "mitchell"; NULL = "bspline" */
    float width;         /* footprint scale, 0 = 1 */
    float blur;
    float sharpness;     /* bicubic only */
    int lerp;
    int firstchan;
    int nchan;           /* channels read; -n reads up to n, for a shader that takes a
                          * texture with fewer as it is (one channel as grey): those past
                          * the file's are `missing`, and --strict does not object */
    int faceoffset;      /* added to the grid's face id */
    const float *missing;
} ry_ptex_lookup;
int ry_shade_ptex(ry_shade_ctx *ctx, const ry_grid *g, const char *file, const ry_ptex_lookup *lk,
                  float *out);

/* What a lookup lk over grid g reads: the Ptex level its filter picks for
 * the grid's du x dv (the kernel's resolution on the grid's face, before
 * any crossing into neighbours; see ptx_filter_level) and the face's own
 * stored resolution, both log2 per axis.  constant is 1 when the lookup
 * returns the face's constant value without reading texels (levels 0).
 * Returns 0, or -1 when the texture cannot be used (warned once, as for
 * ry_shade_ptex), the face is out of range, or the mesh is triangular. */
typedef struct ry_ptex_level {
    int ulog2, vlog2;           /* level the filter reads */
    int face_ulog2, face_vlog2; /* the face's stored resolution */
    int constant;
    int subface;                /* the face is a subface of a non-quad face */
} ry_ptex_level;
int ry_shade_ptex_level(ry_shade_ctx *ctx, const ry_grid *g, const char *file,
                        const ry_ptex_lookup *lk, ry_ptex_level *out);

/* Messages, attributed to the shader binding; warn_once drops repeats of key. */
void ry_shade_warn_once(ry_shade_ctx *ctx, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* --- Registry -------------------------------------------------------------- */

/* The built-in class of that name and kind, or NULL. */
const ry_shader_class *ry_shader_builtin(const char *name);

#ifdef __cplusplus
}
#endif

#endif
