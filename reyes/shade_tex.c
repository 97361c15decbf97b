/* shade_tex.c: Ptex lookups for shaders, over whole grids.
 *
 * Each shading context (one per thread) keeps a small table of the
 * textures it has used, with one filter per distinct set of filter
 * options, so a grid's lookup is one table scan and one grid filter call:
 * the fast filter's grid entry point, with the grid's own du x dv as the
 * footprint.  File names are resolved against the frame's texture search
 * path once per context and name (see resolve).  A file that cannot be used fills the
 * missing colour and warns once per file for the whole run. */
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "ptex.h"
#include "shade.h"

typedef struct ry_texslot {
    char *name;            /* as the shader gave it */
    char *scene_dir;       /* the directory it was looked for beside (NULL: none) */
    ptx_filter_opts opts;
    ptx_texture *tex;      /* NULL: the file could not be used */
    ptx_filter *filter;
} ry_texslot;

void ry_shade_tex_release(ry_shade_ctx *ctx)
{
    for (int k = 0; k < ctx->ntex; k++) {
        ptx_filter_free(ctx->tex[k].filter);
        ptx_texture_release(ctx->tex[k].tex);
        free(ctx->tex[k].name);
        free(ctx->tex[k].scene_dir);
    }
    free(ctx->tex);
    ctx->tex = NULL;
    ctx->ntex = 0;
}

static int is_file(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* dir/name if that is a file (malloc'd), else NULL; *oom on no memory. */
static char *try_dir(const char *d, size_t n, const char *name, int *oom)
{
    char *p = malloc(n + strlen(name) + 2);
    if (!p) {
        *oom = 1;
        return NULL;
    }
    memcpy(p, d, n);
    p[n] = '/';
    strcpy(p + n + 1, name);
    if (is_file(p))
        return p;
    free(p);
    return NULL;
}

/* A relative name is looked for in each search-path directory, then
 * beside the scene file that bound the shader (scene_dir, as archives are
 * found beside the file that reads them: a scene rendered from elsewhere
 * still finds the textures that ship with it), then in the working
 * directory; then, for a name with directories in it, its last component
 * in each of those directories but the last.  That rule is for scenes
 * exported with another folder layout (the legacy Ptex RIBs name
 * "test5/x.ptx" for a file that ships as "test/x.ptx"); *by_base says it
 * was used, so the caller can say which file it took.  The name as it is
 * when nothing has it (the open then says so).  NULL only on OOM. */
static char *resolve(const char *name, const char *path, const char *scene_dir, int *by_base)
{
    *by_base = 0;
    if (name[0] == '/')
        return strdup(name);
    const char *slash = strrchr(name, '/');
    for (int pass = 0; pass < (slash ? 2 : 1); pass++) {
        const char *want = pass ? slash + 1 : name;
        for (const char *d = path ? path : ""; *d;) {
            const char *e = strchr(d, ':');
            size_t n = e ? (size_t)(e - d) : strlen(d);
            int oom = 0;
            char *p = n ? try_dir(d, n, want, &oom) : NULL;
            if (oom)
                return NULL;
            if (p) {
                *by_base = pass;
                return p;
            }
            if (!e)
                break;
            d = e + 1;
        }
        int oom = 0;
        char *p = scene_dir ? try_dir(scene_dir, strlen(scene_dir), want, &oom) : NULL;
        if (oom || p) {
            *by_base = pass;
            return p;
        }
        if (pass == 0 && is_file(name))
            return strdup(name);
    }
    return strdup(name);
}

/* The directory of a scene file, malloc'd; NULL for none (or no memory:
 * the texture is then looked for without it). */
/* The length of a scene file's directory part; 0 for none (no file, or
 * one in the working directory). */
static size_t scene_dir_len(const char *scene_file)
{
    const char *slash = scene_file ? strrchr(scene_file, '/') : NULL;
    return !slash ? 0 : slash == scene_file ? 1 : (size_t)(slash - scene_file);
}

/* That directory, malloc'd; NULL for none (or no memory: the texture is
 * then looked for without it). */
static char *dir_of_scene(const char *scene_file)
{
    size_t n = scene_dir_len(scene_file);
    char *d = n ? malloc(n + 1) : NULL;
    if (d) {
        memcpy(d, scene_file, n);
        d[n] = 0;
    }
    return d;
}

/* Whether a slot's directory is the first n bytes of scene_file: compared
 * in place, since a lookup runs once a grid. */
static int same_dir(const char *dir, const char *scene_file, size_t n)
{
    return dir ? strlen(dir) == n && !memcmp(dir, scene_file, n) : n == 0;
}

/* Where the running shader was bound (its Surface or Displacement
 * request), so a texture's warning points into the scene; {NULL, 0} for
 * others (lights) or when there is no object. */
static ry_srcloc binding_place(const ry_shade_ctx *ctx)
{
    ry_srcloc none = {NULL, 0};
    if (!ctx->obj || !ctx->obj->attrs || !ctx->current)
        return none;
    switch (ctx->current->cls->kind) {
    case RY_SHADER_SURFACE: return ctx->obj->attrs->surface.loc;
    case RY_SHADER_DISPLACEMENT: return ctx->obj->attrs->displacement.loc;
    default: return none;
    }
}

static ry_texslot *slot_for(ry_shade_ctx *ctx, const char *file, const ptx_filter_opts *o)
{
    /* one name may be two files, beside two scene files */
    ry_srcloc at = binding_place(ctx);
    size_t dlen = scene_dir_len(at.file);
    for (int k = 0; k < ctx->ntex; k++) {
        ry_texslot *s = &ctx->tex[k];
        if (!strcmp(s->name, file) && same_dir(s->scene_dir, at.file, dlen) &&
            s->opts.type == o->type && s->opts.lerp == o->lerp &&
            s->opts.sharpness == o->sharpness && s->opts.noedgeblend == o->noedgeblend)
            return s;
    }
    ry_texslot *nt = realloc(ctx->tex, (size_t)(ctx->ntex + 1) * sizeof *nt);
    if (!nt)
        return NULL;
    char *scene_dir = dir_of_scene(at.file);
    ctx->tex = nt;
    ry_texslot *s = &nt[ctx->ntex];
    memset(s, 0, sizeof *s);
    s->name = strdup(file);
    s->scene_dir = scene_dir;
    if (!s->name) {
        free(scene_dir);
        return NULL;
    }
    s->opts = *o;
    ctx->ntex++;
    const ry_shade_frame *f = ctx->frame;
    char key[2400];
    snprintf(key, sizeof key, "texture:%.1000s:%.1000s", scene_dir ? scene_dir : ".", file);
    if (!f->textures) {
        if (f->strict)
            ry_shade_fail(ctx, RY_EIO, at.file, at.line, "texture \"%s\": no texture cache (an "
                          "error with --strict)", file);
        else
            ry_log_warn_once(f->log, key, at.file, at.line, 0, "texture \"%s\": no texture "
                             "cache; using the missing colour", file);
        return s;
    }
    int by_base;
    char *path = resolve(file, f->texture_path, scene_dir, &by_base);
    ptx_err err;
    char bkey[1200];
    snprintf(bkey, sizeof bkey, "texbase:%s", file);
    if (path && by_base)
        ry_log_warn_once(f->log, bkey, at.file, at.line, 0, "texture \"%s\" is not on the texture "
                         "path; using %s, found by its file name", file, path);
    if (!path || ptx_cache_get(f->textures, path, &s->tex, &err) != 0) {
        if (f->strict)
            ry_shade_fail(ctx, path ? RY_EIO : RY_ENOMEM, at.file, at.line, "texture \"%s\": %s "
                          "(an error with --strict)", file, path ? err.msg : "out of memory");
        else
            ry_log_warn_once(f->log, key, at.file, at.line, 0, "texture \"%s\": %s; using the "
                             "missing colour", file, path ? err.msg : "out of memory");
        s->tex = NULL;
    } else if (ptx_filter_new(s->tex, o, PTX_IMPL_FAST, &s->filter, &err) != 0) {
        if (f->strict)
            ry_shade_fail(ctx, RY_EINVAL, at.file, at.line, "texture \"%s\": %s (an error with "
                          "--strict)", file, err.msg);
        else
            ry_log_warn_once(f->log, key, at.file, at.line, 0, "texture \"%s\": %s", file,
                             err.msg);
        ptx_texture_release(s->tex);
        s->tex = NULL;
    }
    free(path);
    return s;
}

/* With --strict, a texture the cache has read around damage in (a face
 * read as zeros, say; the cache has warned) stops the frame.  Checked
 * after each grid's lookups: the damage may be in a face only now read. */
static void strict_damage_check(ry_shade_ctx *ctx, const ry_texslot *s)
{
    if (!ctx->frame->strict || ctx->err.code || !ptx_texture_damage(s->tex))
        return;
    ry_srcloc at = binding_place(ctx);
    ry_shade_fail(ctx, RY_EIO, at.file, at.line, "texture \"%s\" is damaged (see the warning "
                  "above; an error with --strict)", s->name);
}

/* The channels a lookup reads: nchan, or n for -n (up to n). */
static int lookup_nchan(const ry_ptex_lookup *lk)
{
    return lk->nchan > 0 ? lk->nchan : lk->nchan < 0 ? -lk->nchan : 1;
}

static void fill_missing(const ry_grid *g, const ry_ptex_lookup *lk, int from, float *out)
{
    int n = lookup_nchan(lk);
    for (int i = 0; i < g->npts; i++)
        for (int c = from; c < n; c++)
            out[(size_t)i * n + c] = lk->missing ? lk->missing[c] : 0.0f;
}

/* The filter options of a lookup; an unknown filter name warns once and
 * falls back to bspline. */
static ptx_filter_opts opts_of(ry_shade_ctx *ctx, const ry_ptex_lookup *lk)
{
    ptx_filter_opts o = {sizeof o, PTX_F_BSPLINE, lk->lerp, lk->sharpness, 0};
    if (lk->filter) {
        int t = ptx_filter_type_parse(lk->filter);
        if (t < 0) {
            char key[256];
            snprintf(key, sizeof key, "ptexfilter:%s", lk->filter);
            ry_shade_warn_once(ctx, key, "unknown Ptex filter \"%s\"; using bspline", lk->filter);
        } else {
            o.type = (ptx_filter_type)t;
        }
    }
    return o;
}

int ry_shade_ptex_level(ry_shade_ctx *ctx, const ry_grid *g, const char *file,
                        const ry_ptex_lookup *lk, ry_ptex_level *out)
{
    memset(out, 0, sizeof *out);
    ptx_filter_opts o = opts_of(ctx, lk);
    ry_texslot *s = file && *file ? slot_for(ctx, file, &o) : NULL;
    if (!s || !s->filter)
        return -1;
    int face = g->faceid + lk->faceoffset;
    const ptx_faceinfo *fi = ptx_texture_face(s->tex, face);
    if (!fi)
        return -1;
    int rc = ptx_filter_level(s->filter, face, g->du, g->dv, lk->width > 0 ? lk->width : 1,
                              lk->blur, &out->ulog2, &out->vlog2);
    if (rc < 0)
        return -1;
    out->constant = rc == 1;
    out->face_ulog2 = fi->ulog2;
    out->face_vlog2 = fi->vlog2;
    out->subface = (fi->flags & PTX_FACE_SUBFACE) != 0;
    return 0;
}

int ry_shade_ptex(ry_shade_ctx *ctx, const ry_grid *g, const char *file, const ry_ptex_lookup *lk,
                  float *out)
{
    int nchan = lookup_nchan(lk);
    ptx_filter_opts o = opts_of(ctx, lk);
    ry_texslot *s = file && *file ? slot_for(ctx, file, &o) : NULL;
    if (!s || !s->filter) {
        fill_missing(g, lk, 0, out);
        return 0;
    }
    const ptx_info *in = ptx_texture_info(s->tex);
    int face = g->faceid + lk->faceoffset;
    if (face < 0 || face >= in->nfaces || lk->firstchan >= in->nchannels || lk->firstchan < 0) {
        /* a texture made for another mesh, most likely */
        ry_srcloc at = binding_place(ctx);
        if (ctx->frame->strict) {
            ry_shade_fail(ctx, RY_EINVAL, at.file, at.line, "texture \"%s\" has %d faces and %d "
                          "channels; face %d channel %d is out of range (an error with --strict)",
                          file, in->nfaces, in->nchannels, face, lk->firstchan);
        } else {
            char key[1200];
            snprintf(key, sizeof key, "ptexrange:%s", file);
            ry_log_warn_once(ctx->frame->log, key, at.file, at.line, 0, "texture \"%s\" has %d "
                             "faces and %d channels; face %d channel %d is out of range (missing "
                             "colour used)", file, in->nfaces, in->nchannels, face,
                             lk->firstchan);
        }
        fill_missing(g, lk, 0, out);
        return 0;
    }
    float width = lk->width > 0 ? lk->width : 1;
    int got;
    if (g->triangle && g->u && g->v) {
        /* A triangle's grid is a corner quad mapped into the triangle: its
         * lattice lines are not the face's, so each point is its own
         * lookup, with the lattice steps carried into (u, v) by uvjac. */
        const float *J = g->uvjac;
        int nch = nchan < in->nchannels - lk->firstchan ? nchan : in->nchannels - lk->firstchan;
        for (int i = 0; i < g->npts; i++)
            ptx_filter_eval(s->filter, out + (size_t)i * nch, lk->firstchan, nch, face, g->u[i],
                            g->v[i], J[0] * g->du, J[1] * g->du, J[2] * g->dv, J[3] * g->dv,
                            width, lk->blur);
        got = nch;
    } else {
        ptx_grid_query q = {face, g->nu, g->nv, g->u0, g->v0, g->du, g->dv,
                            width, lk->blur, lk->firstchan, nchan};
        got = ptx_filter_grid(s->filter, &q, out);
    }
    ctx->texture_lookups += g->npts;
    strict_damage_check(ctx, s);
    if (got < nchan && lk->nchan > 0 && ctx->frame->strict && !ctx->err.code) {
        ry_srcloc at = binding_place(ctx);
        ry_shade_fail(ctx, RY_EINVAL, at.file, at.line, "texture \"%s\" has %d channels; the "
                      "shader reads %d from channel %d (an error with --strict)", file,
                      in->nchannels, nchan, lk->firstchan);
    }
    if (got < nchan) {
        /* channels past the file's: the missing colour, laid out per point */
        float *tmp = ry_shade_scratch(ctx, (size_t)g->npts * got * sizeof(float));
        memcpy(tmp, out, (size_t)g->npts * got * sizeof(float));
        for (int i = 0; i < g->npts; i++)
            for (int c = 0; c < nchan; c++)
                out[(size_t)i * nchan + c] =
                    c < got ? tmp[(size_t)i * got + c] : lk->missing ? lk->missing[c] : 0.0f;
    }
    return got;
}
