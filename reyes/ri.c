/* ri.c: the graphics-state stack and scene building behind the RIB reader.
 * SPDX-License-Identifier: Apache-2.0
 *
 * State.  `opt`, `attrs` and `ctm` are the current options, attributes and
 * transform.  Every block on `stack` holds the CTM from before it began and,
 * except for TransformBegin, a deep copy of the attributes (FRAME blocks
 * also the options and the Option "user" values), so ending a block is
 * "free the current, move the saved copy back".  `scene` exists only between WorldBegin and WorldEnd;
 * `discard` marks a world whose frame the caller filtered out (it is read,
 * but no geometry is built and nothing is handed over).
 *
 * Coordinate systems live in `cs` with the stack depth at which they were
 * named: a ScopedCoordinateSystem goes when its block ends, other names
 * when the enclosing world or frame ends.  Entries named before WorldBegin
 * hold camera-relative matrices (`world` = 0) and are turned into world
 * space through `cam_to_world` when looked up inside a world. */
#include "ri.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct block {
    ryi_blk kind;
    ryi_loc loc;
    ry_attrs attrs;
    ry_mat4 ctm;
    int has_opt;
    ry_options opt;
    ry_paramlist user_opt;
} block;

typedef struct csys {
    char *name;
    ry_mat4 m;
    int world;  /* m is to-world (else to-camera) */
    int depth;  /* stack depth when named */
    int scoped;
} csys;

typedef struct decl {
    char *name;
    ry_pdecl d;
} decl;

typedef struct objdef {
    char *name;
    ry_object *objs; /* kind, u and attrs.object_to_world (relative) only */
    int n, cap;
} objdef;

struct ryi_ri {
    ry_rib_opts opts;
    ry_rib_frame_fn fn;
    void *ud;
    ry_log *log;
    char **pool;
    int npool;
    ry_options opt;
    ry_attrs attrs;
    ry_mat4 ctm;
    ry_mat4 cam_to_world; /* inverse of opt.world_to_camera inside a world */
    int in_world, in_frame, frame;
    block *stack;
    int nstack, capstack;
    decl *decls;
    int ndecls, capdecls;
    int *decl_slots;      /* open addressing over decls: index + 1, 0 = empty */
    int nslots;           /* a power of two, at least twice ndecls */
    ry_paramlist user_opt;
    csys *cs;
    int ncs;
    ry_scene *scene;
    int discard;
    int stop;
    objdef *defs;
    int ndefs, capdefs;
    int recording;        /* the definition being recorded, or -1 */
    int def_attrs;        /* attributes were set while recording */
};

static const char *blk_name(ryi_blk k, int end)
{
    static const char *names[][2] = {{"FrameBegin", "FrameEnd"}, {"WorldBegin", "WorldEnd"},
                                     {"AttributeBegin", "AttributeEnd"},
                                     {"TransformBegin", "TransformEnd"},
                                     {"ResourceBegin", "ResourceEnd"},
                                     {"ObjectBegin", "ObjectEnd"}};
    return names[k][end ? 1 : 0];
}

ryi_ri *ryi_ri_new(const ry_rib_opts *opts, ry_rib_frame_fn fn, void *ud, ry_log *log)
{
    ryi_ri *ri = calloc(1, sizeof *ri);
    if (!ri)
        return NULL;
    if (opts)
        ri->opts = *opts;
    ri->opts.archive_path = NULL; /* the parser keeps its own copy */
    ri->fn = fn;
    ri->ud = ud;
    ri->log = log;
    ry_options_default(&ri->opt);
    ry_attrs_default(&ri->attrs);
    ri->ctm = ry_mat_identity();
    ri->cam_to_world = ry_mat_identity();
    ri->recording = -1;
    return ri;
}

static void objdef_clear(objdef *d)
{
    for (int k = 0; k < d->n; k++)
        ry_geom_free(&d->objs[k]);
    free(d->objs);
    d->objs = NULL;
    d->n = d->cap = 0;
}

static void block_free(block *b)
{
    ry_attrs_free(&b->attrs);
    if (b->has_opt) {
        ry_options_free(&b->opt);
        ry_paramlist_free(&b->user_opt);
    }
}

void ryi_ri_free(ryi_ri *ri)
{
    if (!ri)
        return;
    for (int k = 0; k < ri->nstack; k++)
        block_free(&ri->stack[k]);
    free(ri->stack);
    ry_options_free(&ri->opt);
    ry_attrs_free(&ri->attrs);
    for (int k = 0; k < ri->ndecls; k++)
        free(ri->decls[k].name);
    free(ri->decls);
    free(ri->decl_slots);
    ry_paramlist_free(&ri->user_opt);
    for (int k = 0; k < ri->ncs; k++)
        free(ri->cs[k].name);
    free(ri->cs);
    ry_scene_free(ri->scene);
    for (int k = 0; k < ri->ndefs; k++) {
        objdef_clear(&ri->defs[k]);
        free(ri->defs[k].name);
    }
    free(ri->defs);
    for (int k = 0; k < ri->npool; k++)
        free(ri->pool[k]);
    free(ri->pool);
    free(ri);
}

ry_log *ryi_ri_log(ryi_ri *ri) { return ri->log; }
int ryi_ri_stop(const ryi_ri *ri) { return ri->stop; }
int ryi_ri_in_world(const ryi_ri *ri) { return ri->in_world; }
int ryi_ri_frame(const ryi_ri *ri) { return ri->frame; }
int ryi_ri_depth(const ryi_ri *ri) { return ri->nstack; }
const ry_mat4 *ryi_ri_ctm(const ryi_ri *ri) { return &ri->ctm; }
const char *ryi_ri_archive_path(const ryi_ri *ri) { return ri->opt.archive_path; }
ry_attrs *ryi_ri_attrs(ryi_ri *ri)
{
    ri->def_attrs |= ri->recording >= 0; /* said at the ObjectEnd */
    return &ri->attrs;
}

const char *ryi_ri_intern(ryi_ri *ri, const char *file)
{
    for (int k = 0; k < ri->npool; k++)
        if (strcmp(ri->pool[k], file) == 0)
            return ri->pool[k];
    char **np = realloc(ri->pool, (size_t)(ri->npool + 1) * sizeof *np);
    if (!np)
        return NULL;
    ri->pool = np;
    if (!(np[ri->npool] = strdup(file)))
        return NULL;
    return np[ri->npool++];
}

static int oom(const ryi_loc *loc, ry_err *err)
{
    return ry_errf(err, RY_ENOMEM, "%s:%d: out of memory", loc->file, loc->line);
}

int ryi_options_copy(ry_options *dst, const ry_options *src)
{
    *dst = *src;
    dst->shader_path = dst->texture_path = dst->archive_path = NULL;
    dst->displays = NULL;
    dst->ndisplays = 0;
    if ((src->shader_path && !(dst->shader_path = strdup(src->shader_path))) ||
        (src->texture_path && !(dst->texture_path = strdup(src->texture_path))) ||
        (src->archive_path && !(dst->archive_path = strdup(src->archive_path))))
        goto fail;
    if (src->ndisplays > 0) {
        dst->displays = calloc((size_t)src->ndisplays, sizeof *dst->displays);
        if (!dst->displays)
            goto fail;
        for (int k = 0; k < src->ndisplays; k++) {
            const ry_display *s = &src->displays[k];
            ry_display *d = &dst->displays[k];
            dst->ndisplays = k + 1;
            d->loc = s->loc;
            if ((s->name && !(d->name = strdup(s->name))) ||
                (s->type && !(d->type = strdup(s->type))) ||
                (s->mode && !(d->mode = strdup(s->mode))) ||
                ry_paramlist_copy(&d->params, &s->params) != 0)
                goto fail;
        }
    }
    return 0;
fail:
    ry_options_free(dst);
    return -1;
}

ry_options *ryi_ri_options(ryi_ri *ri, const ryi_loc *loc, const char *request)
{
    if (!ri->in_world)
        return &ri->opt;
    char key[96];
    snprintf(key, sizeof key, "rib:option-in-world:%s", request);
    ry_log_warn_once(ri->log, key, loc->file, loc->line, 0,
                     "%s inside WorldBegin/WorldEnd is ignored (options are fixed at WorldBegin)",
                     request);
    return NULL;
}

/* ---------------------------------------------------------------- blocks */

static int push(ryi_ri *ri, const ryi_loc *loc, ryi_blk kind, ry_err *err)
{
    if (ri->nstack == ri->capstack) {
        int ncap = ri->capstack ? 2 * ri->capstack : 16;
        block *ns = realloc(ri->stack, (size_t)ncap * sizeof *ns);
        if (!ns)
            return oom(loc, err);
        ri->stack = ns;
        ri->capstack = ncap;
    }
    block *b = &ri->stack[ri->nstack];
    memset(b, 0, sizeof *b);
    b->kind = kind;
    b->loc = *loc;
    b->ctm = ri->ctm;
    /* TransformBegin saves only the transform: attributes (and the lights
     * turned on) set inside it outlive its TransformEnd. */
    if (kind != RYI_BLK_XFORM && ry_attrs_copy(&b->attrs, &ri->attrs) != 0)
        return oom(loc, err);
    if (kind == RYI_BLK_FRAME) {
        b->has_opt = 1;
        if (ryi_options_copy(&b->opt, &ri->opt) != 0) {
            ry_attrs_free(&b->attrs);
            return oom(loc, err);
        }
        if (ry_paramlist_copy(&b->user_opt, &ri->user_opt) != 0) {
            ry_attrs_free(&b->attrs);
            ry_options_free(&b->opt);
            return oom(loc, err);
        }
    }
    ri->nstack++;
    return RY_OK;
}

/* Drops the coordinate systems that die with a block ending at depth d. */
static void drop_coordsys(ryi_ri *ri, int d, ryi_blk kind)
{
    int w = 0;
    for (int k = 0; k < ri->ncs; k++) {
        csys *c = &ri->cs[k];
        int dies = c->depth > d && (c->scoped || kind == RYI_BLK_WORLD || kind == RYI_BLK_FRAME);
        if (dies)
            free(c->name);
        else
            ri->cs[w++] = *c;
    }
    ri->ncs = w;
}

static void pop(ryi_ri *ri)
{
    block *b = &ri->stack[--ri->nstack];
    if (b->kind != RYI_BLK_XFORM) {
        ry_attrs_free(&ri->attrs);
        ri->attrs = b->attrs;
    }
    ri->ctm = b->ctm;
    if (b->kind == RYI_BLK_OBJECT)
        ri->recording = -1;
    if (b->has_opt) {
        ry_options_free(&ri->opt);
        ri->opt = b->opt;
        ry_paramlist_free(&ri->user_opt);
        ri->user_opt = b->user_opt;
    }
    drop_coordsys(ri, ri->nstack, b->kind);
}

static int frame_wanted(const ryi_ri *ri)
{
    int first = ri->opts.frame_first, last = ri->opts.frame_last;
    if (ri->opts.frames_set)
        return ri->frame >= first && ri->frame <= last;
    if (first == 0 && last == 0)
        return 1;
    return ri->frame >= first && (last == 0 || ri->frame <= last);
}

static int add_scene_coordsys(ryi_ri *ri, const char *name, const ry_mat4 *to_world)
{
    ry_scene *s = ri->scene;
    ry_coordsys *nc = realloc(s->coordsys, (size_t)(s->ncoordsys + 1) * sizeof *nc);
    if (!nc)
        return -1;
    s->coordsys = nc;
    if (!(nc[s->ncoordsys].name = strdup(name)))
        return -1;
    nc[s->ncoordsys].to_world = *to_world;
    s->ncoordsys++;
    return 0;
}

static int world_begin(ryi_ri *ri, const ryi_loc *loc, ry_err *err)
{
    ry_scene *s = ry_scene_new();
    if (!s)
        return oom(loc, err);
    ry_options_free(&s->opt);
    if (ryi_options_copy(&s->opt, &ri->opt) != 0) {
        ry_options_default(&s->opt);
        ry_scene_free(s);
        return oom(loc, err);
    }
    s->opt.world_to_camera = ri->ctm;
    s->opt.frame = ri->frame;
    for (int k = 0; k < s->opt.ndisplays; k++)
        s->opt.displays[k].loc.file = ry_scene_intern_file(s, s->opt.displays[k].loc.file);
    if (ry_mat_invert(&ri->ctm, &ri->cam_to_world) != 0) {
        ry_log_warn(ri->log, loc->file, loc->line, 0,
                    "the camera transform at WorldBegin is singular; camera-space names are "
                    "taken as world space");
        ri->cam_to_world = ry_mat_identity();
    }
    int rc = push(ri, loc, RYI_BLK_WORLD, err);
    if (rc) {
        ry_scene_free(s);
        return rc;
    }
    ri->scene = s;
    ri->in_world = 1;
    ri->discard = !frame_wanted(ri);
    ri->ctm = ry_mat_identity();
    for (int k = 0; k < ri->ncs; k++) {
        ry_mat4 w = ri->cs[k].world ? ri->cs[k].m : ry_mat_mul(&ri->cs[k].m, &ri->cam_to_world);
        if (add_scene_coordsys(ri, ri->cs[k].name, &w) != 0)
            return oom(loc, err);
    }
    return RY_OK;
}

static int world_end(ryi_ri *ri, const ryi_loc *loc, ry_err *err)
{
    ry_scene *s = ri->scene;
    /* on: the lights the world's attributes hold at its end (one pass
     * each way, not one scan of them per light) */
    for (int k = 0; k < s->nlights; k++)
        s->lights[k].on = 0;
    for (int j = 0; j < ri->attrs.nlights; j++)
        if (ri->attrs.lights[j] >= 0 && ri->attrs.lights[j] < s->nlights)
            s->lights[ri->attrs.lights[j]].on = 1;
    ri->scene = NULL;
    ri->in_world = 0;
    pop(ri);
    if (ri->discard) {
        ry_scene_free(s);
        return RY_OK;
    }
    if (!ri->fn) {
        ry_scene_free(s);
        return RY_OK;
    }
    int r = ri->fn(ri->ud, s);
    if (r != 0)
        ri->stop = r;
    (void)loc;
    (void)err;
    return RY_OK;
}

int ryi_ri_begin(ryi_ri *ri, const ryi_loc *loc, ryi_blk kind, int frame, ry_err *err)
{
    ryi_loc ob;
    if ((kind == RYI_BLK_FRAME || kind == RYI_BLK_WORLD) && ryi_ri_object_open(ri, &ob))
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: %s inside the object definition begun at %s:%d "
                       "(no ObjectEnd before it)", loc->file, loc->line, loc->col,
                       blk_name(kind, 0), ob.file, ob.line);
    switch (kind) {
    case RYI_BLK_FRAME: {
        if (ri->in_world)
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: FrameBegin inside WorldBegin/WorldEnd",
                           loc->file, loc->line, loc->col);
        if (ri->in_frame)
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: FrameBegin inside another FrameBegin",
                           loc->file, loc->line, loc->col);
        int rc = push(ri, loc, kind, err);
        if (rc)
            return rc;
        ri->in_frame = 1;
        ri->frame = frame;
        return RY_OK;
    }
    case RYI_BLK_WORLD:
        if (ri->in_world)
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: WorldBegin inside another WorldBegin",
                           loc->file, loc->line, loc->col);
        return world_begin(ri, loc, err);
    default:
        return push(ri, loc, kind, err);
    }
}

/* The warning for the n innermost blocks that `what` closes: each named
 * when there are a few, else one line with the innermost and outermost (a
 * generated RIB can leave thousands open). */
static void warn_closed(ryi_ri *ri, const ryi_loc *loc, const char *what, int n)
{
    if (n <= 0)
        return;
    if (n <= 4) {
        for (int k = 0; k < n; k++) {
            const block *b = &ri->stack[ri->nstack - 1 - k];
            ry_log_warn(ri->log, loc->file, loc->line, 0, "%s closes the %s from %s:%d", what,
                        blk_name(b->kind, 0), b->loc.file, b->loc.line);
        }
        return;
    }
    const block *in = &ri->stack[ri->nstack - 1], *out = &ri->stack[ri->nstack - n];
    ry_log_warn(ri->log, loc->file, loc->line, 0,
                "%s closes %d blocks left open: the innermost the %s from %s:%d, the outermost "
                "the %s from %s:%d", what, n, blk_name(in->kind, 0), in->loc.file, in->loc.line,
                blk_name(out->kind, 0), out->loc.file, out->loc.line);
}

int ryi_ri_end(ryi_ri *ri, const ryi_loc *loc, ryi_blk kind, ry_err *err)
{
    /* World and frame ends close forgotten inner blocks with a warning:
     * exporters that miss one AttributeEnd are common enough, and the
     * state the outer block restores is well defined anyway. */
    ryi_loc ob;
    if ((kind == RYI_BLK_WORLD || kind == RYI_BLK_FRAME) && ryi_ri_object_open(ri, &ob))
        /* closing it would draw nothing of what followed it: all of it went
         * into the definition */
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: the body begun here is not closed before the "
                       "%s at %s:%d (no ObjectEnd)", ob.file, ob.line, ob.col, blk_name(kind, 1),
                       loc->file, loc->line);
    int open = 0;
    for (int k = ri->nstack - 1; k >= 0 && !open; k--)
        if (ri->stack[k].kind == kind)
            open = 1;
        else if (ri->stack[k].kind == RYI_BLK_WORLD || ri->stack[k].kind == RYI_BLK_FRAME)
            break;
    if (open && (kind == RYI_BLK_WORLD || kind == RYI_BLK_FRAME)) {
        int n = 0;
        while (n < ri->nstack && ri->stack[ri->nstack - 1 - n].kind != kind &&
               ri->stack[ri->nstack - 1 - n].kind != RYI_BLK_WORLD &&
               ri->stack[ri->nstack - 1 - n].kind != RYI_BLK_FRAME)
            n++;
        warn_closed(ri, loc, blk_name(kind, 1), n);
        while (n-- > 0)
            pop(ri);
    }
    if (ri->nstack == 0 || ri->stack[ri->nstack - 1].kind != kind) {
        if (ri->nstack == 0)
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: %s without a matching %s", loc->file,
                           loc->line, loc->col, blk_name(kind, 1), blk_name(kind, 0));
        block *b = &ri->stack[ri->nstack - 1];
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: expected %s (for the %s at %s:%d), got %s",
                       loc->file, loc->line, loc->col, blk_name(b->kind, 1), blk_name(b->kind, 0),
                       b->loc.file, b->loc.line, blk_name(kind, 1));
    }
    if (kind == RYI_BLK_WORLD)
        return world_end(ri, loc, err);
    if (kind == RYI_BLK_OBJECT && ri->def_attrs)
        ry_log_warn(ri->log, loc->file, loc->line, 0, "attributes set inside the object "
                    "definition begun at %s:%d do not reach its instances, which take those "
                    "current at each ObjectInstance", ri->stack[ri->nstack - 1].loc.file,
                    ri->stack[ri->nstack - 1].loc.line);
    if (kind == RYI_BLK_OBJECT)
        ri->def_attrs = 0;
    pop(ri);
    if (kind == RYI_BLK_FRAME) {
        ri->in_frame = 0;
        ri->frame = 0;
    }
    return RY_OK;
}

int ryi_ri_finish(ryi_ri *ri, const ryi_loc *loc, ry_err *err)
{
    if (ri->in_world) {
        for (int k = ri->nstack - 1; k >= 0; k--)
            if (ri->stack[k].kind == RYI_BLK_WORLD)
                return ry_errf(err, RY_EPARSE,
                               "%s:%d:%d: expected WorldEnd (for the WorldBegin at %s:%d), got end "
                               "of file",
                               loc->file, loc->line, loc->col, ri->stack[k].loc.file,
                               ri->stack[k].loc.line);
    }
    warn_closed(ri, loc, "end of file", ri->nstack);
    while (ri->nstack > 0) {
        if (ri->stack[ri->nstack - 1].kind == RYI_BLK_FRAME)
            ri->in_frame = 0;
        pop(ri);
    }
    return RY_OK;
}

/* ------------------------------------------------------------ transforms */

void ryi_ri_concat(ryi_ri *ri, const ry_mat4 *m) { ri->ctm = ry_mat_mul(m, &ri->ctm); }
void ryi_ri_set_transform(ryi_ri *ri, const ry_mat4 *m) { ri->ctm = *m; }
void ryi_ri_identity(ryi_ri *ri) { ri->ctm = ry_mat_identity(); }
void ryi_ri_projection_reset(ryi_ri *ri)
{
    if (!ri->in_world)
        ri->ctm = ry_mat_identity();
}

int ryi_ri_coordsys(ryi_ri *ri, const ryi_loc *loc, const char *name, int scoped, ry_err *err)
{
    csys *nc = realloc(ri->cs, (size_t)(ri->ncs + 1) * sizeof *nc);
    if (!nc)
        return oom(loc, err);
    ri->cs = nc;
    csys *c = &nc[ri->ncs];
    if (!(c->name = strdup(name)))
        return oom(loc, err);
    c->m = ri->ctm;
    c->world = ri->in_world;
    c->depth = ri->nstack;
    c->scoped = scoped;
    ri->ncs++;
    if (ri->in_world && add_scene_coordsys(ri, name, &ri->ctm) != 0)
        return oom(loc, err);
    return RY_OK;
}

int ryi_ri_coordsys_transform(ryi_ri *ri, const ryi_loc *loc, const char *name, ry_err *err)
{
    (void)err;
    if (ri->recording >= 0) {
        /* an absolute transform has no meaning relative to an instance */
        ry_log_warn(ri->log, loc->file, loc->line, 0, "CoordSysTransform \"%s\" inside an object "
                    "definition is ignored", name);
        return RY_OK;
    }
    for (int k = ri->ncs - 1; k >= 0; k--) {
        const csys *c = &ri->cs[k];
        if (strcmp(c->name, name) != 0)
            continue;
        if (c->world == ri->in_world)
            ri->ctm = c->m;
        else /* named in the camera block, used in the world */
            ri->ctm = ry_mat_mul(&c->m, &ri->cam_to_world);
        return RY_OK;
    }
    if (strcmp(name, "camera") == 0) {
        ri->ctm = ri->in_world ? ri->cam_to_world : ry_mat_identity();
        return RY_OK;
    }
    if (strcmp(name, "world") == 0 && ri->in_world) {
        ri->ctm = ry_mat_identity();
        return RY_OK;
    }
    char key[160];
    snprintf(key, sizeof key, "rib:coordsys:%.100s", name);
    ry_log_warn_once(ri->log, key, loc->file, loc->line, loc->col,
                     "CoordSysTransform: unknown coordinate system \"%s\"; the transform is left "
                     "as it was",
                     name);
    return RY_OK;
}

/* ---------------------------------------------------- declarations, user */

/* Declarations are looked up by name for every parameter of every
 * request, and generated scenes declare tens of thousands: a hash index,
 * not a scan (40000 Declares had taken 2 s). */
static uint32_t name_hash(const char *s)
{
    uint32_t h = 2166136261u;
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

/* The slot of name in the index: its decl's, or the empty one it would take. */
static int decl_slot(const ryi_ri *ri, const char *name)
{
    unsigned mask = (unsigned)ri->nslots - 1, k = name_hash(name) & mask;
    while (ri->decl_slots[k] && strcmp(ri->decls[ri->decl_slots[k] - 1].name, name) != 0)
        k = (k + 1) & mask;
    return (int)k;
}

static int reindex(ryi_ri *ri, int nslots)
{
    int *slots = calloc((size_t)nslots, sizeof *slots);
    if (!slots)
        return -1;
    free(ri->decl_slots);
    ri->decl_slots = slots;
    ri->nslots = nslots;
    for (int k = 0; k < ri->ndecls; k++)
        ri->decl_slots[decl_slot(ri, ri->decls[k].name)] = k + 1;
    return 0;
}

int ryi_ri_declare(ryi_ri *ri, const char *name, const ry_pdecl *d, ry_err *err)
{
    if (ri->nslots < 2 * (ri->ndecls + 1) && reindex(ri, ri->nslots ? 2 * ri->nslots : 64))
        return ry_errf(err, RY_ENOMEM, "out of memory in Declare");
    int slot = decl_slot(ri, name);
    if (ri->decl_slots[slot]) {
        ri->decls[ri->decl_slots[slot] - 1].d = *d;
        return RY_OK;
    }
    if (ri->ndecls == ri->capdecls) {
        int cap = ri->capdecls ? 2 * ri->capdecls : 32;
        decl *nd = realloc(ri->decls, (size_t)cap * sizeof *nd);
        if (!nd)
            return ry_errf(err, RY_ENOMEM, "out of memory in Declare");
        ri->decls = nd;
        ri->capdecls = cap;
    }
    if (!(ri->decls[ri->ndecls].name = strdup(name)))
        return ry_errf(err, RY_ENOMEM, "out of memory in Declare");
    ri->decls[ri->ndecls++].d = *d;
    ri->decl_slots[slot] = ri->ndecls;
    return RY_OK;
}

int ryi_ri_find_decl(const ryi_ri *ri, const char *name, ry_pdecl *out)
{
    if (!ri->nslots)
        return 0;
    int k = ri->decl_slots[decl_slot(ri, name)];
    if (!k)
        return 0;
    *out = ri->decls[k - 1].d;
    return 1;
}

int ryi_ri_user_option(ryi_ri *ri, const ry_param *p, ry_err *err)
{
    if (ry_paramlist_add(&ri->user_opt, p) != 0)
        return ry_errf(err, RY_ENOMEM, "out of memory in Option \"user\"");
    return RY_OK;
}

const ry_param *ryi_ri_user(const ryi_ri *ri, const char *name)
{
    const ry_param *p = ry_paramlist_find(&ri->attrs.user, name);
    return p ? p : ry_paramlist_find(&ri->user_opt, name);
}

/* ---------------------------------------------------------------- lights */

int ryi_ri_light(ryi_ri *ri, const ryi_loc *loc, const char *shader, int handle,
                 const char *handle_name, ry_paramlist *params, ry_err *err)
{
    if (ri->recording >= 0) {
        ry_log_warn(ri->log, loc->file, loc->line, 0, "LightSource \"%s\" inside an object "
                    "definition is ignored (a definition holds geometry only)", shader);
        ry_paramlist_free(params);
        return RY_OK;
    }
    if (!ri->in_world) {
        ry_log_warn(ri->log, loc->file, loc->line, 0,
                    "LightSource \"%s\" outside WorldBegin/WorldEnd is ignored", shader);
        ry_paramlist_free(params);
        return RY_OK;
    }
    ry_scene *s = ri->scene;
    int *nl = realloc(ri->attrs.lights, (size_t)(ri->attrs.nlights + 1) * sizeof *nl);
    if (!nl) {
        ry_paramlist_free(params);
        return oom(loc, err);
    }
    ri->attrs.lights = nl;
    ry_light *ls = realloc(s->lights, (size_t)(s->nlights + 1) * sizeof *ls);
    if (!ls) {
        ry_paramlist_free(params);
        return oom(loc, err);
    }
    s->lights = ls;
    ry_light *l = &ls[s->nlights];
    memset(l, 0, sizeof *l);
    l->shader.name = strdup(shader);
    l->shader.params = *params;
    *params = (ry_paramlist){0};
    l->shader.loc.file = ry_scene_intern_file(s, loc->file);
    l->shader.loc.line = loc->line;
    l->light_to_world = ri->ctm;
    l->handle = handle_name ? s->nlights + 1 : handle;
    l->handle_name = handle_name ? strdup(handle_name) : NULL;
    l->on = 1;
    s->nlights++; /* from here the scene owns it, also on the errors below */
    if (!l->shader.name || (handle_name && !l->handle_name) || !l->shader.loc.file)
        return oom(loc, err);
    ri->attrs.lights[ri->attrs.nlights++] = s->nlights - 1;
    return RY_OK;
}

int ryi_ri_illuminate(ryi_ri *ri, const ryi_loc *loc, int handle, const char *handle_name, int on,
                      ry_err *err)
{
    if (!ri->in_world) {
        ry_log_warn(ri->log, loc->file, loc->line, 0,
                    "Illuminate outside WorldBegin/WorldEnd is ignored");
        return RY_OK;
    }
    const ry_scene *s = ri->scene;
    int idx = -1;
    for (int k = s->nlights - 1; k >= 0 && idx < 0; k--) {
        const ry_light *l = &s->lights[k];
        if (handle_name ? (l->handle_name && strcmp(l->handle_name, handle_name) == 0)
                        : (!l->handle_name && l->handle == handle))
            idx = k;
    }
    if (idx < 0) {
        if (handle_name)
            ry_log_warn(ri->log, loc->file, loc->line, loc->col,
                        "Illuminate: no light with handle \"%s\"", handle_name);
        else
            ry_log_warn(ri->log, loc->file, loc->line, loc->col,
                        "Illuminate: no light with handle %d", handle);
        return RY_OK;
    }
    ry_attrs *a = &ri->attrs;
    int w = 0;
    for (int k = 0; k < a->nlights; k++)
        if (a->lights[k] != idx)
            a->lights[w++] = a->lights[k];
    a->nlights = w;
    if (on) {
        int *nl = realloc(a->lights, (size_t)(a->nlights + 1) * sizeof *nl);
        if (!nl)
            return oom(loc, err);
        a->lights = nl;
        a->lights[a->nlights++] = idx;
    }
    return RY_OK;
}

/* --------------------------------------------------------------- objects */

int ryi_ri_wants_geometry(ryi_ri *ri, const ryi_loc *loc, const char *request)
{
    if (ri->recording >= 0)
        return 1; /* a definition outlives the frame: kept even for a frame not wanted */
    if (!ri->in_world) {
        char key[96];
        snprintf(key, sizeof key, "rib:geometry-outside-world:%s", request);
        ry_log_warn_once(ri->log, key, loc->file, loc->line, 0,
                         "%s outside WorldBegin/WorldEnd is ignored", request);
        return 0;
    }
    return !ri->discard;
}

/* Records obj (moved in) into the definition being recorded. */
static int record_object(ryi_ri *ri, const ryi_loc *loc, ry_object *obj, ry_err *err)
{
    objdef *d = &ri->defs[ri->recording];
    if (d->n == d->cap) {
        int ncap = d->cap ? 2 * d->cap : 4;
        ry_object *no = realloc(d->objs, (size_t)ncap * sizeof *no);
        if (!no) {
            ry_geom_free(obj);
            return oom(loc, err);
        }
        d->objs = no;
        d->cap = ncap;
    }
    ry_object *o = &d->objs[d->n++];
    memset(o, 0, sizeof *o);
    o->kind = obj->kind;
    o->u = obj->u;
    o->attrs.object_to_world = ri->ctm;
    return RY_OK;
}

int ryi_ri_object_begin(ryi_ri *ri, const ryi_loc *loc, const char *name, ry_err *err)
{
    if (ri->recording >= 0)
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: ObjectBegin inside the definition of \"%s\" "
                       "(object definitions do not nest)", loc->file, loc->line, loc->col,
                       ri->defs[ri->recording].name);
    int k = 0;
    while (k < ri->ndefs && strcmp(ri->defs[k].name, name) != 0)
        k++;
    if (k == ri->ndefs) {
        if (ri->ndefs == ri->capdefs) {
            int ncap = ri->capdefs ? 2 * ri->capdefs : 8;
            objdef *nd = realloc(ri->defs, (size_t)ncap * sizeof *nd);
            if (!nd)
                return oom(loc, err);
            ri->defs = nd;
            ri->capdefs = ncap;
        }
        objdef *d = &ri->defs[k];
        memset(d, 0, sizeof *d);
        if (!(d->name = strdup(name)))
            return oom(loc, err);
        ri->ndefs++;
    } else {
        objdef_clear(&ri->defs[k]); /* defined again: the new body replaces the old */
    }
    int rc = push(ri, loc, RYI_BLK_OBJECT, err);
    if (rc)
        return rc;
    ri->ctm = ry_mat_identity();
    ri->recording = k;
    return RY_OK;
}

int ryi_ri_object_open(const ryi_ri *ri, ryi_loc *loc)
{
    if (loc)
        *loc = (ryi_loc){"?", 0, 0};
    if (ri->recording < 0)
        return 0;
    for (int k = ri->nstack - 1; loc && k >= 0; k--)
        if (ri->stack[k].kind == RYI_BLK_OBJECT) {
            *loc = ri->stack[k].loc;
            break;
        }
    return 1;
}

int ryi_ri_object_instance(ryi_ri *ri, const ryi_loc *loc, const char *name, ry_err *err)
{
    if (ri->recording >= 0) {
        ry_log_warn(ri->log, loc->file, loc->line, 0, "ObjectInstance \"%s\" inside an object "
                    "definition is ignored (instances do not nest)", name);
        return RY_OK;
    }
    int k = 0;
    while (k < ri->ndefs && strcmp(ri->defs[k].name, name) != 0)
        k++;
    if (k == ri->ndefs) {
        ry_log_warn(ri->log, loc->file, loc->line, 0, "ObjectInstance \"%s\": no object of that "
                    "name is defined; ignored", name);
        return RY_OK;
    }
    if (!ryi_ri_wants_geometry(ri, loc, "ObjectInstance"))
        return RY_OK;
    const objdef *d = &ri->defs[k];
    ry_mat4 ctm = ri->ctm;
    int rc = RY_OK;
    for (int j = 0; j < d->n && !rc; j++) {
        ry_object o;
        memset(&o, 0, sizeof o);
        if (ry_geom_copy(&o, &d->objs[j]) != 0) {
            rc = oom(loc, err);
            break;
        }
        /* the object's own transform first, then the instance's */
        ri->ctm = ry_mat_mul(&d->objs[j].attrs.object_to_world, &ctm);
        rc = ryi_ri_add_object(ri, loc, &o, err);
    }
    ri->ctm = ctm;
    return rc;
}

int ryi_ri_add_object(ryi_ri *ri, const ryi_loc *loc, ry_object *obj, ry_err *err)
{
    if (ri->recording >= 0)
        return record_object(ri, loc, obj, err);
    ry_scene *s = ri->scene;
    if (!s || ri->discard) { /* callers check first; be safe anyway */
        ry_geom_free(obj);
        return RY_OK;
    }
    if (ry_attrs_copy(&obj->attrs, &ri->attrs) != 0) {
        ry_geom_free(obj);
        return oom(loc, err);
    }
    obj->attrs.object_to_world = ri->ctm;
    obj->attrs.surface.loc.file = ry_scene_intern_file(s, obj->attrs.surface.loc.file);
    obj->attrs.displacement.loc.file = ry_scene_intern_file(s, obj->attrs.displacement.loc.file);
    obj->loc.file = ry_scene_intern_file(s, loc->file);
    obj->loc.line = loc->line;
    if (ry_scene_add_object(s, obj) != 0) {
        ry_attrs_free(&obj->attrs);
        ry_geom_free(obj);
        return oom(loc, err);
    }
    return RY_OK;
}
