/* shade.c: the shading context, lighting helpers and shader binding.
 *
 * Scratch memory is a chain of chunks that only grows: ry_shade_run resets
 * the fill of every chunk after a grid, so steady-state shading allocates
 * nothing.  Each light's L and Cl for the current grid live in scratch and
 * are computed on first request (light_cache[k].done). */
#include "shade.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "builtin.h"
#include "err.h"
#include "primvar.h"

typedef struct ry_chunk {
    struct ry_chunk *next;
    size_t size, used;
    _Alignas(16) unsigned char data[];
} ry_chunk;

typedef struct ry_light_eval {
    int done, ambient;
    ry_vec3 *L, *Cl;
} ry_light_eval;

void ry_shade_ctx_init(ry_shade_ctx *ctx, const ry_shade_frame *frame)
{
    memset(ctx, 0, sizeof *ctx);
    ctx->frame = frame;
}

void ry_shade_ctx_release(ry_shade_ctx *ctx)
{
    for (ry_chunk *c = ctx->chunks, *n; c; c = n) {
        n = c->next;
        free(c);
    }
    free(ctx->light_cache);
    ry_shade_tex_release(ctx);
    ctx->chunks = NULL;
    ctx->light_cache = NULL;
    ctx->nlight_cache = 0;
}

static void scratch_reset(ry_shade_ctx *ctx)
{
    for (ry_chunk *c = ctx->chunks; c; c = c->next)
        c->used = 0;
}

void *ry_shade_scratch(ry_shade_ctx *ctx, size_t bytes)
{
    bytes = (bytes + 15) & ~(size_t)15;
    for (ry_chunk *c = ctx->chunks; c; c = c->next)
        if (c->size - c->used >= bytes) {
            void *p = c->data + c->used;
            c->used += bytes;
            return p;
        }
    size_t size = bytes > (1u << 20) ? bytes : (1u << 20);
    ry_chunk *c = malloc(sizeof *c + size);
    if (!c) {
        fprintf(stderr, "reyes: out of memory for %zu bytes of shading scratch\n", bytes);
        abort();
    }
    c->size = size;
    c->used = bytes;
    c->next = ctx->chunks;
    ctx->chunks = c;
    return c->data;
}

/* --- lights ---------------------------------------------------------------- */

int ry_shade_nlights(ry_shade_ctx *ctx) { return ctx->obj ? ctx->obj->nlights : 0; }

void ry_light_outputs(ry_shade_ctx *ctx, ry_vec3 **L, ry_vec3 **Cl)
{
    *L = ctx->out_L;
    *Cl = ctx->out_Cl;
}

void ry_light_ambient(ry_shade_ctx *ctx) { ctx->out_ambient = 1; }

int ry_shade_light(ry_shade_ctx *ctx, const ry_grid *g, int k, const ry_vec3 **L,
                   const ry_vec3 **Cl)
{
    ry_light_eval *e = &ctx->light_cache[k];
    if (!e->done) {
        const ry_shader_inst *light = ctx->obj->lights[k];
        e->L = ry_shade_scratch(ctx, (size_t)g->npts * sizeof(ry_vec3));
        e->Cl = ry_shade_scratch(ctx, (size_t)g->npts * sizeof(ry_vec3));
        memset(e->Cl, 0, (size_t)g->npts * sizeof(ry_vec3));
        ctx->out_L = e->L;
        ctx->out_Cl = e->Cl;
        ctx->out_ambient = 0;
        const ry_shader_inst *was = ctx->current;
        ctx->current = light;
        light->cls->shade(light, ctx, (ry_grid *)g);
        ctx->current = was;
        e->ambient = ctx->out_ambient;
        e->done = 1;
    }
    *L = e->L;
    *Cl = e->Cl;
    return e->ambient;
}

void ry_shade_ambient(ry_shade_ctx *ctx, const ry_grid *g, ry_vec3 *out)
{
    for (int k = 0; k < ry_shade_nlights(ctx); k++) {
        const ry_vec3 *L, *Cl;
        if (!ry_shade_light(ctx, g, k, &L, &Cl))
            continue;
        for (int i = 0; i < g->npts; i++)
            out[i] = ry_add(out[i], Cl[i]);
    }
}

void ry_shade_diffuse(ry_shade_ctx *ctx, const ry_grid *g, const ry_vec3 *Nf, ry_vec3 *out)
{
    for (int k = 0; k < ry_shade_nlights(ctx); k++) {
        const ry_vec3 *L, *Cl;
        if (ry_shade_light(ctx, g, k, &L, &Cl))
            continue;
        for (int i = 0; i < g->npts; i++) {
            float d = ry_dot(Nf[i], L[i]);
            if (d > 0)
                out[i] = ry_add(out[i], ry_scale(Cl[i], d));
        }
    }
}

void ry_shade_specular(ry_shade_ctx *ctx, const ry_grid *g, const ry_vec3 *Nf, const ry_vec3 *V,
                       float roughness, ry_vec3 *out)
{
    float e = 1.0f / (roughness > 1e-4f ? roughness : 1e-4f);
    for (int k = 0; k < ry_shade_nlights(ctx); k++) {
        const ry_vec3 *L, *Cl;
        if (ry_shade_light(ctx, g, k, &L, &Cl))
            continue;
        for (int i = 0; i < g->npts; i++) {
            if (ry_dot(Nf[i], L[i]) <= 0)
                continue;
            ry_vec3 H = ry_norm(ry_add(L[i], V[i]));
            float d = ry_dot(Nf[i], H);
            if (d > 0)
                out[i] = ry_add(out[i], ry_scale(Cl[i], powf(d, e)));
        }
    }
}

void ry_shade_faceforward(const ry_grid *g, ry_vec3 *Nf)
{
    for (int i = 0; i < g->npts; i++) {
        ry_vec3 n = ry_norm(g->N[i]);
        Nf[i] = ry_dot(n, g->I[i]) > 0 ? ry_scale(n, -1) : n;
    }
}

void ry_shade_view(const ry_grid *g, ry_vec3 *V)
{
    for (int i = 0; i < g->npts; i++)
        V[i] = ry_scale(ry_norm(g->I[i]), -1);
}

void ry_shade_calculatenormal(const ry_grid *g, ry_vec3 *out)
{
    int flip = 0;
    if (g->Ng && g->dPdu && g->dPdv)
        for (int i = 0; i < g->npts; i++) {
            ry_vec3 c = ry_cross(g->dPdu[i], g->dPdv[i]);
            float d = ry_dot(c, g->Ng[i]);
            if (d != 0) {
                flip = d < 0;
                break;
            }
        }
    /* the differences of ry_grid_normals_from_P, so a shader sees the
     * normal the renderer will compute */
    ry_grid_lattice_normals(g->P, g->nu, g->nv, flip, out);
}

int ry_shade_space(ry_shade_ctx *ctx, const ry_shader_inst *inst, const char *space,
                   ry_mat4 *to_camera)
{
    const ry_shade_frame *f = ctx->frame;
    if (!strcmp(space, "camera") || !strcmp(space, "current")) {
        *to_camera = ry_mat_identity();
    } else if (!strcmp(space, "world")) {
        *to_camera = f->world_to_camera;
    } else if (!strcmp(space, "object") && ctx->obj) {
        *to_camera = ctx->obj->object_to_camera;
    } else if (!strcmp(space, "shader") && inst) {
        *to_camera = inst->shader_to_camera;
    } else {
        const ry_coordsys *cs = f->scene ? ry_scene_coordsys(f->scene, space) : NULL;
        if (!cs)
            return -1;
        *to_camera = ry_mat_mul(&cs->to_world, &f->world_to_camera);
    }
    return 0;
}

void ry_shade_fail(ry_shade_ctx *ctx, int code, const char *file, int line, const char *fmt, ...)
{
    if (ctx->err.code)
        return; /* the first one stops the frame; later ones add nothing */
    char *m = ctx->err.msg;
    size_t n = sizeof ctx->err.msg;
    int k = file ? (line > 0 ? snprintf(m, n, "%s:%d: ", file, line) : snprintf(m, n, "%s: ", file))
                 : 0;
    if (k < 0 || (size_t)k >= n)
        k = 0;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m + k, n - (size_t)k, fmt, ap);
    va_end(ap);
    ctx->err.code = code;
}

void ry_shade_warn_once(ry_shade_ctx *ctx, const char *key, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *who = ctx->current ? ctx->current->cls->name : "shader";
    char fullkey[1200];
    snprintf(fullkey, sizeof fullkey, "shader:%s:%s", who, key);
    ry_log_warn_once(ctx->frame->log, fullkey, NULL, 0, 0, "shader \"%s\": %s", who, msg);
}

/* --- running --------------------------------------------------------------- */

/* What runs for an object whose surface could not be bound (an unknown
 * name warns once at binding and leaves no instance). */
static const ry_shader_inst default_surface = {
    &ry_sh_defaultsurface, NULL, NULL, {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}}};

int ry_shade_run(ry_shade_ctx *ctx, const ry_shade_object *obj, const ry_shader_inst *inst,
                 ry_grid *g)
{
    if (!inst)
        inst = &default_surface;
    ctx->obj = obj;
    if (ctx->nlight_cache < obj->nlights) {
        ry_light_eval *lc = realloc(ctx->light_cache, (size_t)obj->nlights * sizeof *lc);
        if (!lc)
            return RY_ENOMEM;
        ctx->light_cache = lc;
        ctx->nlight_cache = obj->nlights;
    }
    for (int k = 0; k < obj->nlights; k++)
        ctx->light_cache[k].done = 0;
    ctx->current = inst;
    inst->cls->shade(inst, ctx, g);
    ctx->current = NULL;
    scratch_reset(ctx);
    return ctx->err.code;
}

/* --- binding --------------------------------------------------------------- */

static const char *kind_name(ry_shader_kind k)
{
    switch (k) {
    case RY_SHADER_SURFACE: return "surface";
    case RY_SHADER_DISPLACEMENT: return "displacement";
    case RY_SHADER_LIGHT: return "light";
    default: return "imager";
    }
}

/* Copies a given RIB value into a declared slot; returns 0 or -1 if the
 * given value cannot be that parameter. */
static int set_value(const ry_sparam_decl *d, const ry_param *p, ry_sval *v)
{
    if (d->type == RY_PT_STRING) {
        /* one: ["a.ptx" "b.ptx"] for a texture name is a mistake too */
        if (!p->s || p->count != 1)
            return -1;
        v->s = p->s[0];
        return 0;
    }
    /* as many values as the parameter has: "Kd" [0.5 0.8] is a mistake,
     * not a 0.5 */
    int want = ry_ptype_size(d->type) * (d->arraylen > 0 ? d->arraylen : 1);
    int n = want > 16 ? 16 : want;
    if (p->f && p->count == want) {
        memcpy(v->f, p->f, (size_t)n * sizeof(float));
        return 0;
    }
    if (p->i && p->count == want) {
        for (int k = 0; k < n; k++)
            v->f[k] = (float)p->i[k];
        return 0;
    }
    /* A single float for a color: RenderMan accepts that for uniform grey. */
    if (p->f && p->count == 1 && d->type == RY_PT_COLOR) {
        v->f[0] = v->f[1] = v->f[2] = p->f[0];
        return 0;
    }
    return -1;
}

/* The parameter of cls called name, or -1. */
static int param_index(const ry_shader_class *cls, const char *name)
{
    for (int k = 0; k < cls->nparams; k++)
        if (strcmp(cls->params[k].name, name) == 0)
            return k;
    return -1;
}

/* Whether a primitive variable of obj can set a shader parameter: one
 * value for the whole object (constant, or uniform on an object of one
 * face), since a parameter here takes one value per binding. */
static int one_value(const ry_object *obj, const ry_param *p)
{
    if (p->decl.klass == RY_PC_CONSTANT)
        return 1;
    if (p->decl.klass != RY_PC_UNIFORM)
        return 0;
    if (obj->kind != RY_GEOM_MESH || obj->u.mesh.nfaces == 1)
        return 1;
    /* the same value on every face is one value: a polygon with holes,
     * cut into triangles, repeats its own on each */
    int nf = obj->u.mesh.nfaces, w = p->count / (nf > 0 ? nf : 1);
    for (int f = 1; f < nf; f++)
        for (int c = 0; c < w; c++) {
            int same = p->f   ? p->f[(size_t)f * w + c] == p->f[c]
                       : p->i ? p->i[(size_t)f * w + c] == p->i[c]
                       : p->s ? !strcmp(p->s[(size_t)f * w + c], p->s[c])
                              : 0;
            if (!same)
                return 0;
        }
    return 1;
}

/* Sets the parameters of inst that obj's primitive variables name (the
 * RenderMan rule: a primitive variable overrides the shader parameter of
 * its name), after the request's own values. */
static void set_primvars(ry_shade_ctx *ctx, const ry_shader_ref *ref, const ry_object *obj,
                         ry_shader_inst *inst)
{
    const ry_paramlist *pl = ry_object_prims(obj);
    for (int j = 0; j < pl->n; j++) {
        const ry_param *p = &pl->p[j];
        int k = param_index(inst->cls, p->name);
        if (k < 0 || !one_value(obj, p))
            continue; /* ry_shader_warn_unused says so */
        /* a uniform one: its first face's value (one_value found them equal) */
        ry_param first = *p;
        if (p->decl.klass == RY_PC_UNIFORM && obj->kind == RY_GEOM_MESH && obj->u.mesh.nfaces > 0)
            first.count = p->count / obj->u.mesh.nfaces;
        if (set_value(&inst->cls->params[k], &first, &inst->val[k]) != 0) {
            char key[512];
            snprintf(key, sizeof key, "pvtype:%s:%s", ref->name, p->name);
            ry_log_warn_once(ctx->frame->log, key, obj->loc.file, obj->loc.line, 0,
                             "primitive variable \"%s\" (%d value%s) does not fit shader \"%s\"'s "
                             "parameter of that name (%s%s); ignored",
                             p->name, p->count, p->count == 1 ? "" : "s", ref->name,
                             inst->cls->params[k].arraylen > 1 ? "an array of " : "",
                             ry_ptype_name(inst->cls->params[k].type));
        }
    }
}

void ry_shader_warn_unused(ry_shade_ctx *ctx, const ry_object *obj,
                           const ry_shader_inst *const *insts, int n)
{
    const ry_paramlist *pl = ry_object_prims(obj);
    for (int j = 0; j < pl->n; j++) {
        const ry_param *p = &pl->p[j];
        if (!ry_primvar_for_shaders(p))
            continue;
        int named = 0;
        for (int i = 0; i < n; i++)
            named |= insts[i] && param_index(insts[i]->cls, p->name) >= 0;
        if (named && one_value(obj, p))
            continue;
        char key[512];
        snprintf(key, sizeof key, "pvunused:%s", p->name);
        if (named)
            ry_log_warn_once(ctx->frame->log, key, obj->loc.file, obj->loc.line, 0,
                             "primitive variable \"%s\" is %s and takes a value per face or "
                             "point; a shader parameter takes one value per object, so it is "
                             "ignored", p->name, ry_pclass_name(p->decl.klass));
        else
            ry_log_warn_once(ctx->frame->log, key, obj->loc.file, obj->loc.line, 0,
                             "primitive variable \"%s\" is not a parameter of the object's "
                             "shaders and is ignored", p->name);
    }
}

int ry_shader_bind(ry_shade_ctx *ctx, const ry_shader_ref *ref, ry_shader_kind kind,
                   const ry_mat4 *shader_to_camera, const char *shader_path,
                   const ry_object *obj, ry_shader_inst **out)
{
    const ry_shade_frame *f = ctx->frame;
    const char *file = ref->loc.file;
    int line = ref->loc.line;
    char key[512];
    *out = NULL;
    const ry_shader_class *cls = ry_shader_lib_find(f->shaders, ref->name, shader_path);
    if (!cls) {
        snprintf(key, sizeof key, "noshader:%s", ref->name);
        if (f->strict) {
            ry_shade_fail(ctx, RY_EINVAL, file, line, "unknown %s shader \"%s\" (not built in, "
                          "no %s.so on the shader path; an error with --strict)", kind_name(kind),
                          ref->name, ref->name);
            return RY_EINVAL;
        }
        ry_log_warn_once(f->log, key, file, line, 0,
                         "unknown %s shader \"%s\" (not built in, no %s.so on the shader path); "
                         "using the default", kind_name(kind), ref->name, ref->name);
        return RY_EINVAL;
    }
    if (cls->kind != kind) {
        snprintf(key, sizeof key, "kind:%s", ref->name);
        if (f->strict) {
            ry_shade_fail(ctx, RY_EINVAL, file, line, "shader \"%s\" is a %s shader, not a %s "
                          "shader (an error with --strict)", ref->name, kind_name(cls->kind),
                          kind_name(kind));
            return RY_EINVAL;
        }
        ry_log_warn_once(f->log, key, file, line, 0,
                         "shader \"%s\" is a %s shader, not a %s shader; using the default",
                         ref->name, kind_name(cls->kind), kind_name(kind));
        return RY_EINVAL;
    }
    ry_shader_inst *inst = calloc(1, sizeof *inst);
    ry_sval *val = calloc((size_t)(cls->nparams > 0 ? cls->nparams : 1), sizeof *val);
    if (!inst || !val) {
        free(inst);
        free(val);
        return RY_ENOMEM;
    }
    inst->cls = cls;
    inst->val = val;
    inst->shader_to_camera = *shader_to_camera;
    for (int k = 0; k < cls->nparams; k++) {
        memcpy(val[k].f, cls->params[k].dflt, sizeof val[k].f);
        val[k].s = cls->params[k].sdflt;
    }
    for (int j = 0; j < ref->params.n; j++) {
        const ry_param *p = &ref->params.p[j];
        int k = param_index(cls, p->name);
        if (k < 0) {
            snprintf(key, sizeof key, "param:%s:%s", ref->name, p->name);
            ry_log_warn_once(f->log, key, file, line, 0,
                             "shader \"%s\" has no parameter \"%s\"; ignored", ref->name, p->name);
            continue;
        }
        if (set_value(&cls->params[k], p, &val[k]) != 0) {
            snprintf(key, sizeof key, "ptype:%s:%s", ref->name, p->name);
            const ry_sparam_decl *d = &cls->params[k];
            int want = d->type == RY_PT_STRING
                           ? 1
                           : ry_ptype_size(d->type) * (d->arraylen > 0 ? d->arraylen : 1);
            ry_log_warn_once(f->log, key, file, line, 0,
                             "shader \"%s\" parameter \"%s\" wants %s%s (%d %s%s), got %d %s%s; "
                             "value ignored", ref->name, p->name,
                             d->arraylen > 1 ? "an array of " : "a ", ry_ptype_name(d->type), want,
                             d->type == RY_PT_STRING ? "string" : "number", want == 1 ? "" : "s",
                             p->count, p->s ? "string" : "number", p->count == 1 ? "" : "s");
        }
    }
    if (obj)
        set_primvars(ctx, ref, obj, inst);
    /* Strings point into ref and obj, which outlive the binding (the
     * scene is frozen for the frame). */
    if (cls->init) {
        ctx->current = inst;
        int rc = cls->init(inst, ctx);
        ctx->current = NULL;
        if (rc != 0) {
            snprintf(key, sizeof key, "init:%s", ref->name);
            if (f->strict)
                ry_shade_fail(ctx, RY_EINVAL, file, line, "shader \"%s\" failed to initialise (an "
                              "error with --strict)", ref->name);
            else
                ry_log_warn_once(f->log, key, file, line, 0,
                                 "shader \"%s\" failed to initialise; using the default",
                                 ref->name);
            free(val);
            free(inst);
            return RY_EINVAL;
        }
    }
    *out = inst;
    return 0;
}

void ry_shader_inst_free(ry_shader_inst *inst)
{
    if (!inst)
        return;
    if (inst->cls->release)
        inst->cls->release(inst);
    free(inst->val);
    free(inst);
}
