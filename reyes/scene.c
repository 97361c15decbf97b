/* scene.c: defaults, deep copies and destruction of scene records. */
#include "scene.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

void ry_options_default(ry_options *o)
{
    memset(o, 0, sizeof *o);
    o->xres = 640;
    o->yres = 480;
    o->pixel_aspect = 1;
    o->crop[1] = o->crop[3] = 1;
    o->projection = RY_PROJ_ORTHOGRAPHIC; /* RI default; Projection sets it */
    o->fov = 90;
    o->near_clip = 1e-4f;
    o->far_clip = 1e30f;
    o->xsamples = o->ysamples = 2;
    strcpy(o->pixel_filter, "gaussian");
    o->filter_width[0] = o->filter_width[1] = 2;
    o->exposure_gain = o->exposure_gamma = 1;
    o->quant_color = (ry_quantize){255, 0, 255, 0.5f};
    o->quant_depth = (ry_quantize){0, 0, 0, 0};
    strcpy(o->hider, "hidden");
    o->jitter = 1;
    o->depthfilter = RY_DEPTH_MIN;
    o->othreshold[0] = o->othreshold[1] = o->othreshold[2] = 0.996f;
    o->bucket_w = o->bucket_h = 16;
    o->gridsize = 256;
    /* PRMan's is 10; with out-of-view pieces culled at every split, 16
     * costs little more and leaves far less of a ground plane undrawn
     * near the eye (10 dropped the ground 1.7 to 3.3 units ahead of a
     * camera 1 unit above it) */
    o->eyesplits = 16;
    o->texture_memory = (size_t)256 << 20;
    o->world_to_camera = ry_mat_identity();
}

void ry_attrs_default(ry_attrs *a)
{
    memset(a, 0, sizeof *a);
    a->color[0] = a->color[1] = a->color[2] = 1;
    a->opacity[0] = a->opacity[1] = a->opacity[2] = 1;
    a->shading_rate = 1;
    a->sides = 2;
    a->interp = RY_INTERP_SMOOTH;
    a->object_to_world = ry_mat_identity();
}

static char *dupstr(const char *s) { return s ? strdup(s) : NULL; }

void ry_shader_ref_free(ry_shader_ref *r)
{
    free(r->name);
    ry_paramlist_free(&r->params);
    r->name = NULL;
}

int ry_shader_ref_copy(ry_shader_ref *dst, const ry_shader_ref *src)
{
    *dst = *src;
    dst->name = NULL;
    dst->params.p = NULL;
    dst->params.n = 0;
    if (src->name && !(dst->name = strdup(src->name)))
        return -1;
    if (ry_paramlist_copy(&dst->params, &src->params) != 0) {
        ry_shader_ref_free(dst);
        return -1;
    }
    return 0;
}

int ry_attrs_copy(ry_attrs *dst, const ry_attrs *src)
{
    *dst = *src;
    dst->displacement_bound_space = NULL;
    dst->surface.name = dst->displacement.name = NULL;
    dst->surface.params = dst->displacement.params = (ry_paramlist){0};
    dst->lights = NULL;
    dst->name = NULL;
    dst->user = (ry_paramlist){0};
    if ((src->displacement_bound_space &&
         !(dst->displacement_bound_space = dupstr(src->displacement_bound_space))) ||
        ry_shader_ref_copy(&dst->surface, &src->surface) != 0 ||
        ry_shader_ref_copy(&dst->displacement, &src->displacement) != 0 ||
        (src->name && !(dst->name = dupstr(src->name))) ||
        ry_paramlist_copy(&dst->user, &src->user) != 0)
        goto oom;
    if (src->nlights > 0) {
        dst->lights = malloc((size_t)src->nlights * sizeof *dst->lights);
        if (!dst->lights)
            goto oom;
        memcpy(dst->lights, src->lights, (size_t)src->nlights * sizeof *dst->lights);
    }
    return 0;
oom:
    ry_attrs_free(dst);
    return -1;
}

void ry_attrs_free(ry_attrs *a)
{
    free(a->displacement_bound_space);
    ry_shader_ref_free(&a->surface);
    ry_shader_ref_free(&a->displacement);
    free(a->lights);
    free(a->name);
    ry_paramlist_free(&a->user);
    a->displacement_bound_space = NULL;
    a->lights = NULL;
    a->nlights = 0;
    a->name = NULL;
}

void ry_options_free(ry_options *o)
{
    free(o->shader_path);
    free(o->texture_path);
    free(o->archive_path);
    for (int k = 0; k < o->ndisplays; k++) {
        free(o->displays[k].name);
        free(o->displays[k].type);
        free(o->displays[k].mode);
        ry_paramlist_free(&o->displays[k].params);
    }
    free(o->displays);
    o->shader_path = o->texture_path = o->archive_path = NULL;
    o->displays = NULL;
    o->ndisplays = 0;
}

void ry_mesh_free(ry_mesh *m)
{
    free(m->nverts);
    free(m->verts);
    free(m->P);
    free(m->crease_nverts);
    free(m->crease_verts);
    free(m->crease_sharp);
    free(m->corner_verts);
    free(m->corner_sharp);
    free(m->holes);
    ry_paramlist_free(&m->prims);
    memset(m, 0, sizeof *m);
}

/* A copy of n elements of size es, or NULL for none (p NULL or n 0) and
 * *fail set on OOM. */
static void *dup_array(const void *p, size_t n, size_t es, int *fail)
{
    if (!p || n == 0)
        return NULL;
    void *q = malloc(n * es);
    if (!q) {
        *fail = 1;
        return NULL;
    }
    memcpy(q, p, n * es);
    return q;
}

int ry_mesh_copy(ry_mesh *dst, const ry_mesh *src)
{
    int fail = 0;
    long ncv = 0;
    for (int c = 0; c < src->ncreases; c++)
        ncv += src->crease_nverts[c];
    *dst = *src;
    dst->nverts = dup_array(src->nverts, (size_t)src->nfaces, sizeof *src->nverts, &fail);
    dst->verts = dup_array(src->verts, (size_t)src->nindices, sizeof *src->verts, &fail);
    dst->P = dup_array(src->P, (size_t)src->npoints * 3, sizeof *src->P, &fail);
    dst->crease_nverts = dup_array(src->crease_nverts, (size_t)src->ncreases,
                                   sizeof *src->crease_nverts, &fail);
    dst->crease_verts = dup_array(src->crease_verts, (size_t)ncv, sizeof *src->crease_verts, &fail);
    dst->crease_sharp = dup_array(src->crease_sharp, (size_t)src->ncreases,
                                  sizeof *src->crease_sharp, &fail);
    dst->corner_verts = dup_array(src->corner_verts, (size_t)src->ncorners,
                                  sizeof *src->corner_verts, &fail);
    dst->corner_sharp = dup_array(src->corner_sharp, (size_t)src->ncorners,
                                  sizeof *src->corner_sharp, &fail);
    dst->holes = dup_array(src->holes, (size_t)src->nholes, sizeof *src->holes, &fail);
    dst->prims = (ry_paramlist){0};
    if (fail || ry_paramlist_copy(&dst->prims, &src->prims) != 0) {
        ry_mesh_free(dst);
        return -1;
    }
    return 0;
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static uint64_t edge_key(int a, int b)
{
    uint32_t lo = (uint32_t)(a < b ? a : b), hi = (uint32_t)(a < b ? b : a);
    return (uint64_t)lo << 32 | hi;
}

int ry_mesh_crease_gaps(const ry_mesh *m, int *chain, int *va, int *vb)
{
    if (m->ncreases == 0)
        return 0;
    uint64_t *e = malloc((size_t)(m->nindices > 0 ? m->nindices : 1) * sizeof *e);
    if (!e)
        return -1;
    int ne = 0;
    for (int f = 0, c = 0; f < m->nfaces; c += m->nverts[f], f++)
        for (int j = 0; j < m->nverts[f]; j++)
            e[ne++] = edge_key(m->verts[c + j], m->verts[c + (j + 1) % m->nverts[f]]);
    qsort(e, (size_t)ne, sizeof *e, cmp_u64);
    int gaps = 0;
    for (int k = 0, at = 0; k < m->ncreases; at += m->crease_nverts[k], k++)
        for (int j = 0; j + 1 < m->crease_nverts[k]; j++) {
            int a = m->crease_verts[at + j], b = m->crease_verts[at + j + 1];
            uint64_t key = edge_key(a, b);
            if (bsearch(&key, e, (size_t)ne, sizeof *e, cmp_u64))
                continue;
            if (!gaps++)
                *chain = k, *va = a, *vb = b;
        }
    free(e);
    return gaps;
}

void ry_geom_free(ry_object *o)
{
    switch (o->kind) {
    case RY_GEOM_MESH: ry_mesh_free(&o->u.mesh); break;
    case RY_GEOM_SPHERE: ry_paramlist_free(&o->u.sphere.prims); break;
    case RY_GEOM_QUADRIC: ry_paramlist_free(&o->u.quadric.prims); break;
    }
}

int ry_geom_copy(ry_object *dst, const ry_object *src)
{
    dst->kind = src->kind;
    dst->u = src->u;
    switch (src->kind) {
    case RY_GEOM_MESH: return ry_mesh_copy(&dst->u.mesh, &src->u.mesh);
    case RY_GEOM_SPHERE:
        dst->u.sphere.prims = (ry_paramlist){0};
        return ry_paramlist_copy(&dst->u.sphere.prims, &src->u.sphere.prims) != 0 ? -1 : 0;
    case RY_GEOM_QUADRIC:
        dst->u.quadric.prims = (ry_paramlist){0};
        return ry_paramlist_copy(&dst->u.quadric.prims, &src->u.quadric.prims) != 0 ? -1 : 0;
    }
    return 0;
}

const ry_paramlist *ry_object_prims(const ry_object *o)
{
    switch (o->kind) {
    case RY_GEOM_SPHERE: return &o->u.sphere.prims;
    case RY_GEOM_QUADRIC: return &o->u.quadric.prims;
    default: return &o->u.mesh.prims;
    }
}

ry_scene *ry_scene_new(void)
{
    ry_scene *s = calloc(1, sizeof *s);
    if (s)
        ry_options_default(&s->opt);
    return s;
}

void ry_scene_free(ry_scene *s)
{
    if (!s)
        return;
    ry_options_free(&s->opt);
    for (int k = 0; k < s->nlights; k++) {
        ry_shader_ref_free(&s->lights[k].shader);
        free(s->lights[k].handle_name);
    }
    free(s->lights);
    for (int k = 0; k < s->nobjects; k++) {
        ry_attrs_free(&s->objects[k].attrs);
        ry_geom_free(&s->objects[k]);
    }
    free(s->objects);
    for (int k = 0; k < s->ncoordsys; k++)
        free(s->coordsys[k].name);
    free(s->coordsys);
    for (int k = 0; k < s->nfiles; k++)
        free(s->files[k]);
    free(s->files);
    free(s);
}

const char *ry_scene_intern_file(ry_scene *s, const char *file)
{
    if (!file)
        return NULL;
    for (int k = 0; k < s->nfiles; k++)
        if (strcmp(s->files[k], file) == 0)
            return s->files[k];
    char **nf = realloc(s->files, (size_t)(s->nfiles + 1) * sizeof *nf);
    if (!nf)
        return NULL;
    s->files = nf;
    if (!(s->files[s->nfiles] = strdup(file)))
        return NULL;
    return s->files[s->nfiles++];
}

int ry_scene_add_object(ry_scene *s, ry_object *obj)
{
    ry_object *no = realloc(s->objects, (size_t)(s->nobjects + 1) * sizeof *no);
    if (!no)
        return -1;
    s->objects = no;
    s->objects[s->nobjects++] = *obj;
    memset(obj, 0, sizeof *obj);
    return 0;
}

const ry_coordsys *ry_scene_coordsys(const ry_scene *s, const char *name)
{
    for (int k = s->ncoordsys - 1; k >= 0; k--)
        if (strcmp(s->coordsys[k].name, name) == 0)
            return &s->coordsys[k];
    return NULL;
}
