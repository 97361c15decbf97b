/* rib_req.c: the request table, and what each request does to the state.
 * SPDX-License-Identifier: Apache-2.0
 *
 * One small handler per request: it decodes its positional arguments and
 * parameter list (rib_param.c) and then changes the options or attributes
 * or calls the graphics-state layer (ri.h).  Options and attributes that
 * the renderer does not use warn once per name; so do requests that are
 * known RenderMan but not implemented, which the table maps to `ignored`.
 * Geometry requests live in rib_geom.c; ReadArchive, IfBegin and
 * MotionBegin are the parser's (rib_parse.c) because they change what is
 * read next. */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "pixfilter.h"
#include "rib_int.h"

/* ------------------------------------------------------------- helpers */

static int oom(ryi_req *q) { return ryi_req_fail(q, NULL, RY_ENOMEM, "out of memory"); }

static int no_args(ryi_req *q) { return ryi_req_done(q); }

/* Parameters that a handler does not read: warn once per name. */
static void warn_unused(ryi_req *q, const char *what, const ry_paramlist *pl)
{
    for (int k = 0; k < pl->n; k++) {
        char detail[200];
        snprintf(detail, sizeof detail, "%s:%s", what, pl->p[k].name);
        ryi_req_warn_once(q, detail, "%s %s: parameter \"%s\" is not supported and is ignored",
                          q->name, what, pl->p[k].name);
    }
}

/* Moves p into pl, replacing a parameter of the same name. */
static int set_param(ry_paramlist *pl, ry_param *p)
{
    for (int k = 0; k < pl->n; k++)
        if (strcmp(pl->p[k].name, p->name) == 0) {
            ry_param_free(&pl->p[k]);
            pl->p[k] = *p;
            memset(p, 0, sizeof *p);
            return 0;
        }
    ry_param *np = realloc(pl->p, (size_t)(pl->n + 1) * sizeof *np);
    if (!np)
        return -1;
    pl->p = np;
    pl->p[pl->n++] = *p;
    memset(p, 0, sizeof *p);
    return 0;
}

static void copy_name(char *dst, size_t n, const char *src)
{
    snprintf(dst, n, "%s", src);
}

/* ---------------------------------------------------------------- blocks */

static int r_version(ryi_req *q)
{
    float v;
    int rc = ryi_req_float(q, "version", &v);
    return rc ? rc : ryi_req_done(q);
}

static int r_frame_begin(ryi_req *q)
{
    int n = 0;
    int rc = ryi_req_int(q, "frame number", &n);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    return ryi_ri_begin(q->ri, &q->loc, RYI_BLK_FRAME, n, q->err);
}

#define BLOCK(fn, blk, begin)                                                                 \
    static int fn(ryi_req *q)                                                                 \
    {                                                                                         \
        int rc = ryi_req_done(q);                                                             \
        if (rc)                                                                               \
            return rc;                                                                        \
        return begin ? ryi_ri_begin(q->ri, &q->loc, blk, 0, q->err)                           \
                     : ryi_ri_end(q->ri, &q->loc, blk, q->err);                               \
    }
BLOCK(r_frame_end, RYI_BLK_FRAME, 0)
BLOCK(r_world_begin, RYI_BLK_WORLD, 1)
BLOCK(r_world_end, RYI_BLK_WORLD, 0)
BLOCK(r_attr_begin, RYI_BLK_ATTR, 1)
BLOCK(r_attr_end, RYI_BLK_ATTR, 0)
BLOCK(r_xform_begin, RYI_BLK_XFORM, 1)
BLOCK(r_xform_end, RYI_BLK_XFORM, 0)
BLOCK(r_resource_end, RYI_BLK_RESOURCE, 0)
BLOCK(r_object_end, RYI_BLK_OBJECT, 0)

/* An object's handle: a number (RIB's own form, kept as its text) or a
 * string (RenderMan 15 and later). */
static int object_handle(ryi_req *q, char *buf, size_t n, const char **out)
{
    const ryi_arg *a = ryi_req_peek(q);
    if (a && a->kind == RYI_ARG_STR)
        return ryi_req_string(q, "object handle", out);
    int h;
    int rc = ryi_req_int(q, "object handle", &h);
    if (rc)
        return rc;
    snprintf(buf, n, "%d", h);
    *out = buf;
    return RY_OK;
}

static int r_object_begin(ryi_req *q)
{
    char buf[32];
    const char *name;
    int rc = object_handle(q, buf, sizeof buf, &name);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    return ryi_ri_object_begin(q->ri, &q->loc, name, q->err);
}

static int r_object_instance(ryi_req *q)
{
    char buf[32];
    const char *name;
    int rc = object_handle(q, buf, sizeof buf, &name);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    return ryi_ri_object_instance(q->ri, &q->loc, name, q->err);
}

static int r_resource_begin(ryi_req *q)
{
    int rc = ryi_req_done(q);
    if (rc)
        return rc;
    return ryi_ri_begin(q->ri, &q->loc, RYI_BLK_RESOURCE, 0, q->err);
}

/* ------------------------------------------------------------ transforms */

static int r_identity(ryi_req *q)
{
    int rc = no_args(q);
    if (!rc)
        ryi_ri_identity(q->ri);
    return rc;
}

static int matrix_arg(ryi_req *q, ry_mat4 *m)
{
    float v[16];
    int rc = ryi_req_floats(q, "a 4x4 matrix", 16, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    for (int i = 0; i < 16; i++)
        m->m[i / 4][i % 4] = v[i];
    return RY_OK;
}

static int r_transform(ryi_req *q)
{
    ry_mat4 m;
    int rc = matrix_arg(q, &m);
    if (!rc)
        ryi_ri_set_transform(q->ri, &m);
    return rc;
}

static int r_concat(ryi_req *q)
{
    ry_mat4 m;
    int rc = matrix_arg(q, &m);
    if (!rc)
        ryi_ri_concat(q->ri, &m);
    return rc;
}

static int r_translate(ryi_req *q)
{
    float v[3];
    int rc = ryi_req_floats(q, "dx dy dz", 3, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_mat4 m = ry_mat_translate(v[0], v[1], v[2]);
    ryi_ri_concat(q->ri, &m);
    return RY_OK;
}

static int r_rotate(ryi_req *q)
{
    float v[4];
    int rc = ryi_req_floats(q, "angle dx dy dz", 4, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_mat4 m = ry_mat_rotate(v[0], v[1], v[2], v[3]);
    ryi_ri_concat(q->ri, &m);
    return RY_OK;
}

static int r_scale(ryi_req *q)
{
    float v[3];
    int rc = ryi_req_floats(q, "sx sy sz", 3, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_mat4 m = ry_mat_scale(v[0], v[1], v[2]);
    ryi_ri_concat(q->ri, &m);
    return RY_OK;
}

/* RI Perspective: a projection with the eye at the origin looking down +z,
 * x and y divided by z and scaled by cot(fov/2). */
static int r_perspective(ryi_req *q)
{
    float fov;
    int rc = ryi_req_float(q, "fov", &fov);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    if (!(fov > 0 && fov < 180))
        return ryi_req_fail(q, NULL, RY_EINVAL, "fov must be in (0, 180), got %g", fov);
    float f = (float)(1.0 / tan(fov * M_PI / 360.0));
    ry_mat4 m = {{{f, 0, 0, 0}, {0, f, 0, 0}, {0, 0, 1, 1}, {0, 0, -1, 0}}};
    ryi_ri_concat(q->ri, &m);
    return RY_OK;
}

static int coordsys(ryi_req *q, int scoped)
{
    const char *name;
    int rc = ryi_req_string(q, "name", &name);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    return ryi_ri_coordsys(q->ri, &q->loc, name, scoped, q->err);
}
static int r_coordsys(ryi_req *q) { return coordsys(q, 0); }
static int r_scoped_coordsys(ryi_req *q) { return coordsys(q, 1); }

static int r_coordsys_transform(ryi_req *q)
{
    const char *name;
    int rc = ryi_req_string(q, "name", &name);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    return ryi_ri_coordsys_transform(q->ri, &q->loc, name, q->err);
}

/* --------------------------------------------------------------- camera */

static int r_format(ryi_req *q)
{
    int x, y;
    float a;
    int rc;
    if ((rc = ryi_req_int(q, "xresolution", &x)) || (rc = ryi_req_int(q, "yresolution", &y)) ||
        (rc = ryi_req_float(q, "pixel aspect ratio", &a)) || (rc = ryi_req_done(q)))
        return rc;
    /* the limits of --res: a frame buffer of 2^28 pixels is already 4 GB */
    if (x < 1 || y < 1 || x > 65536 || y > 65536 || (long)x * y > (1L << 28))
        return ryi_req_fail(q, NULL, RY_EINVAL,
                            "resolution %d x %d is out of range (each side 1 to 65536, at most "
                            "2^28 pixels)", x, y);
    if (!(a > 0) && a != -1)
        ry_log_warn(q->log, q->loc.file, q->loc.line, 0,
                    "pixel aspect ratio %g is not positive; using 1", a);
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o) {
        o->xres = x;
        o->yres = y;
        o->pixel_aspect = a > 0 ? a : 1; /* RI: -1 asks for the default */
    }
    return RY_OK;
}

static int r_frame_aspect(ryi_req *q)
{
    float a;
    int rc = ryi_req_float(q, "frame aspect ratio", &a);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    if (!(a > 0))
        return ryi_req_fail(q, NULL, RY_EINVAL, "aspect ratio must be positive, got %g", a);
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o)
        o->frame_aspect = a;
    return RY_OK;
}

static int r_screen_window(ryi_req *q)
{
    float v[4];
    int rc = ryi_req_floats(q, "left right bottom top", 4, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o) {
        memcpy(o->screen, v, sizeof v);
        o->screen_set = 1;
    }
    return RY_OK;
}

static float clamp01(float v) { return v < 0 ? 0 : v > 1 ? 1 : v; }

static int r_crop_window(ryi_req *q)
{
    float v[4];
    int rc = ryi_req_floats(q, "xmin xmax ymin ymax", 4, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    for (int k = 0; k < 4; k++)
        v[k] = clamp01(v[k]);
    if (v[0] > v[1] || v[2] > v[3]) {
        ry_log_warn(q->log, q->loc.file, q->loc.line, 0,
                    "CropWindow %g %g %g %g is empty or reversed and is ignored", v[0], v[1], v[2],
                    v[3]);
        return RY_OK;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o)
        memcpy(o->crop, v, sizeof v);
    return RY_OK;
}

static int r_projection(ryi_req *q)
{
    const char *name;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "projection name", &name);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o) {
        if (strcmp(name, "perspective") == 0) {
            o->projection = RY_PROJ_PERSPECTIVE;
            float fov = ry_param_float(&pl, "fov", o->fov);
            if (!(fov > 0 && fov < 180))
                rc = ryi_req_fail(q, NULL, RY_EINVAL, "fov must be in (0, 180), got %g", fov);
            o->fov = fov;
        } else if (strcmp(name, "orthographic") == 0) {
            o->projection = RY_PROJ_ORTHOGRAPHIC;
        } else {
            char detail[160];
            snprintf(detail, sizeof detail, "projection:%.100s", name);
            ryi_req_warn_once(q, detail, "Projection \"%s\" is not supported; the projection is "
                              "left as it was", name);
        }
        for (int k = 0; k < pl.n; k++)
            if (strcmp(pl.p[k].name, "fov") != 0) {
                char detail[200];
                snprintf(detail, sizeof detail, "param:%s", pl.p[k].name);
                ryi_req_warn_once(q, detail, "Projection: parameter \"%s\" is ignored",
                                  pl.p[k].name);
            }
        ryi_ri_projection_reset(q->ri);
    }
    ry_paramlist_free(&pl);
    return rc;
}

static int r_clipping(ryi_req *q)
{
    float v[2];
    int rc = ryi_req_floats(q, "near far", 2, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    if (!(v[0] > 0 && v[1] > v[0])) {
        ry_log_warn(q->log, q->loc.file, q->loc.line, 0,
                    "Clipping %g %g needs 0 < near < far; ignored", v[0], v[1]);
        return RY_OK;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o) {
        o->near_clip = v[0];
        o->far_clip = v[1];
    }
    return RY_OK;
}

/* The hider takes 1 to 64 samples per axis (as --samples does); a value
 * outside is brought inside. */
static int samples(float v) { return v >= 1 && v <= 64 ? (int)ceilf(v) : v > 64 ? 64 : 1; }

static int r_pixel_samples(ryi_req *q)
{
    float v[2];
    int rc = ryi_req_floats(q, "xsamples ysamples", 2, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (!(v[0] >= 1 && v[0] <= 64 && v[1] >= 1 && v[1] <= 64))
        ry_log_warn(q->log, q->loc.file, q->loc.line, 0,
                    "PixelSamples %g %g is outside 1 to 64 per axis; using %d %d", v[0], v[1],
                    samples(v[0]), samples(v[1]));
    if (o) {
        o->xsamples = samples(v[0]);
        o->ysamples = samples(v[1]);
    }
    return RY_OK;
}

static int r_pixel_filter(ryi_req *q)
{
    const char *name;
    float w[2];
    int rc;
    if ((rc = ryi_req_string(q, "filter name", &name)) ||
        (rc = ryi_req_floats(q, "xwidth ywidth", 2, w)) || (rc = ryi_req_done(q)))
        return rc;
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (!o)
        return RY_OK;
    if (strlen(name) >= sizeof o->pixel_filter)
        return ryi_req_fail(q, NULL, RY_EINVAL, "filter name \"%.60s\" is too long", name);
    /* a filter wider than 64 pixels reads 64^2 pixels of samples for
     * each one: no real scene asks for it, and far beyond, the sizes made
     * from it overflow */
    if (!(w[0] > 0 && w[1] > 0 && w[0] <= 64 && w[1] <= 64))
        return ryi_req_fail(q, NULL, RY_EINVAL, "filter widths must be in (0, 64], got %g %g",
                            w[0], w[1]);
    if (ry_pixfilter_parse(name) == RY_PF_UNKNOWN) {
        ry_log_warn(q->log, q->loc.file, q->loc.line, 0,
                    "unknown PixelFilter \"%s\"; using gaussian 2 2", name);
        name = "gaussian";
        w[0] = w[1] = 2;
    }
    copy_name(o->pixel_filter, sizeof o->pixel_filter, name);
    o->filter_width[0] = w[0];
    o->filter_width[1] = w[1];
    return RY_OK;
}

static int r_exposure(ryi_req *q)
{
    float v[2];
    int rc = ryi_req_floats(q, "gain gamma", 2, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o) {
        o->exposure_gain = v[0];
        o->exposure_gamma = v[1];
    }
    return RY_OK;
}

/* one 0 asks for floats; otherwise a negative one or an empty range
 * would write every pixel as the same value */
static int quantize_ok(float one, float min, float max, float dither)
{
    return one >= 0 && (one == 0 || (min <= max && max >= 0)) && dither >= 0;
}

static int r_quantize(ryi_req *q)
{
    const char *type;
    float v[4];
    int rc;
    if ((rc = ryi_req_string(q, "type", &type)) ||
        (rc = ryi_req_floats(q, "one min max dither", 4, v)) || (rc = ryi_req_done(q)))
        return rc;
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (!o)
        return RY_OK;
    ry_quantize qz = {v[0], v[1], v[2], v[3]};
    if (!quantize_ok(v[0], v[1], v[2], v[3])) {
        ryi_req_warn_once(q, "quantize", "Quantize \"%s\" %g %g %g %g is not a usable "
                          "quantization (one >= 0, min <= max, max >= 0, dither >= 0); ignored",
                          type, v[0], v[1], v[2], v[3]);
        return RY_OK;
    }
    if (strcmp(type, "rgba") == 0)
        o->quant_color = qz;
    else if (strcmp(type, "z") == 0)
        o->quant_depth = qz;
    else {
        char detail[160];
        snprintf(detail, sizeof detail, "type:%.100s", type);
        ryi_req_warn_once(q, detail, "Quantize \"%s\" is not supported (only \"rgba\" and \"z\")",
                          type);
    }
    return RY_OK;
}

/* A Display's own "quantize" [zero one min max] and "dither" [d]
 * (PRMan's, which RenderMan for Maya writes), checked as Quantize is: an
 * unusable one is dropped with a warning, so the frame's Quantize holds.
 * A zero other than 0 is not supported. */
static void display_quantize(ryi_req *q, ry_paramlist *pl)
{
    for (int k = pl->n - 1; k >= 0; k--) {
        ry_param *p = &pl->p[k];
        int quant = !strcmp(p->name, "quantize"), dith = !strcmp(p->name, "dither");
        if (!quant && !dith)
            continue;
        if (p->i && !p->f && p->count <= 4) { /* "integer[4] quantize": kept as floats */
            float *f = malloc(4 * sizeof *f);
            if (f) {
                for (int j = 0; j < p->count; j++)
                    f[j] = (float)p->i[j];
                free(p->i);
                p->i = NULL;
                p->f = f;
            }
        }
        const float *v = p->f;
        int ok = v && p->count == (quant ? 4 : 1);
        if (ok)
            ok = quant ? quantize_ok(v[1], v[2], v[3], 0) : quantize_ok(0, 0, 0, v[0]);
        if (ok && quant && v[0] != 0)
            ryi_req_warn_once(q, "dquantzero", "Display \"quantize\" zero value %g is not "
                              "supported; taken as 0", v[0]);
        if (ok)
            continue;
        ryi_req_warn_once(q, quant ? "dquant" : "ddither",
                          quant ? "Display \"quantize\" wants 4 numbers, zero one min max, with "
                                  "one >= 0, min <= max and max >= 0; ignored"
                                : "Display \"dither\" wants one number >= 0; ignored");
        ry_param_free(p);
        memmove(p, p + 1, (size_t)(pl->n - k - 1) * sizeof *p);
        pl->n--;
    }
}

static int r_display(ryi_req *q)
{
    const char *name, *type, *mode;
    ry_paramlist pl = {0};
    int rc;
    if ((rc = ryi_req_string(q, "name", &name)) || (rc = ryi_req_string(q, "type", &type)) ||
        (rc = ryi_req_string(q, "mode", &mode)) || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (!o) {
        ry_paramlist_free(&pl);
        return RY_OK;
    }
    /* Maya's exports name "it" (PRMan's viewer), others "framebuffer" or
     * a device of their own; here every Display is an image file */
    static const char *const written[] = {"file", "tiff", "openexr", "exr", "png"};
    int known = 0;
    for (size_t k = 0; k < sizeof written / sizeof *written; k++)
        known |= strcasecmp(type, written[k]) == 0;
    if (!known) {
        char detail[160];
        snprintf(detail, sizeof detail, "type:%.100s", type);
        ryi_req_warn_once(q, detail, "Display type \"%s\" is not one this renderer has (it "
                          "writes image files: \"file\", \"tiff\", \"openexr\", \"png\"); the "
                          "image is written as a file, its format chosen by the name's extension",
                          type);
    }
    /* the parameters the writers read; others (a typo) would do nothing
     * in silence.  A viewer's own ("it": dspyParams, merge) are covered by
     * the warning about its type. */
    static const char *const used[] = {"compression", "exrpixeltype", "pixeltype", "quantize",
                                       "dither"};
    for (int k = 0; known && k < pl.n; k++) {
        int is_used = 0;
        for (size_t u = 0; u < sizeof used / sizeof *used; u++)
            is_used |= strcmp(pl.p[k].name, used[u]) == 0;
        if (!is_used) {
            char detail[160];
            snprintf(detail, sizeof detail, "param:%.100s", pl.p[k].name);
            ryi_req_warn_once(q, detail, "Display parameter \"%s\" is not one this renderer "
                              "reads (it reads \"compression\", \"exrpixeltype\" or "
                              "\"pixeltype\", \"quantize\" and \"dither\"); ignored",
                              pl.p[k].name);
        }
    }
    display_quantize(q, &pl);
    int extra = name[0] == '+';
    if (!name[extra] || !*mode) {
        ry_paramlist_free(&pl);
        return ryi_req_fail(q, NULL, RY_EINVAL, "the image needs a %s", *mode ? "name" : "mode");
    }
    if (!extra) { /* a Display without '+' replaces the whole list */
        for (int k = 0; k < o->ndisplays; k++) {
            free(o->displays[k].name);
            free(o->displays[k].type);
            free(o->displays[k].mode);
            ry_paramlist_free(&o->displays[k].params);
        }
        o->ndisplays = 0;
    }
    ry_display *nd = realloc(o->displays, (size_t)(o->ndisplays + 1) * sizeof *nd);
    if (!nd) {
        ry_paramlist_free(&pl);
        return oom(q);
    }
    o->displays = nd;
    ry_display *d = &nd[o->ndisplays++];
    memset(d, 0, sizeof *d);
    d->name = strdup(name + extra);
    d->type = strdup(type);
    d->mode = strdup(mode);
    d->params = pl;
    d->loc.file = q->loc.file;
    d->loc.line = q->loc.line;
    if (!d->name || !d->type || !d->mode)
        return oom(q);
    return RY_OK;
}

static int r_hider(ryi_req *q)
{
    const char *name;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "hider name", &name);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (!o) {
        ry_paramlist_free(&pl);
        return RY_OK;
    }
    if (strcmp(name, "hidden") != 0) {
        char detail[160];
        snprintf(detail, sizeof detail, "name:%.100s", name);
        ryi_req_warn_once(q, detail, "Hider \"%s\" is not supported; \"hidden\" is used", name);
    }
    for (int k = 0; k < pl.n; k++) {
        const ry_param *p = &pl.p[k];
        if (strcmp(p->name, "jitter") == 0) {
            o->jitter = ry_param_int(&pl, "jitter", o->jitter) != 0;
        } else if (strcmp(p->name, "depthfilter") == 0 && p->s) {
            static const char *names[] = {"min", "max", "average", "midpoint"};
            int found = 0;
            for (int j = 0; j < 4; j++)
                if (strcmp(p->s[0], names[j]) == 0) {
                    o->depthfilter = (ry_depthfilter)j;
                    found = 1;
                }
            if (!found)
                ryi_req_warn_once(q, "depthfilter", "Hider: depthfilter \"%s\" is not known; "
                                  "\"min\" is used", p->s[0]);
        } else {
            char detail[200];
            snprintf(detail, sizeof detail, "param:%s", p->name);
            ryi_req_warn_once(q, detail, "Hider: parameter \"%s\" is not supported", p->name);
        }
    }
    ry_paramlist_free(&pl);
    return RY_OK;
}

/* ------------------------------------------------------------- options */

/* Option "searchpath": ':'-separated; "&" is the previous value, "@" the
 * renderer's default places (always searched anyway, so dropped), and a
 * relative entry is taken relative to the directory of the file that sets
 * it, which is what exporters that write "." mean. */
static int set_searchpath(ryi_req *q, char **slot, const char *value)
{
    char dir[1024] = "";
    const char *slash = strrchr(q->loc.file, '/');
    if (slash) {
        size_t n = (size_t)(slash - q->loc.file);
        if (n >= sizeof dir)
            n = sizeof dir - 1;
        memcpy(dir, q->loc.file, n);
        dir[n] = 0;
        if (n == 0)
            strcpy(dir, "/");
    }
    size_t cap = 256, n = 0; /* grows below as pieces are added */
    char *out = malloc(cap);
    if (!out)
        return oom(q);
    out[0] = 0;
    const char *s = value;
    while (1) {
        const char *e = strchr(s, ':');
        size_t len = e ? (size_t)(e - s) : strlen(s);
        const char *piece = NULL;
        char tmp[2048];
        if (len == 1 && s[0] == '&')
            piece = *slot;
        else if (len == 1 && s[0] == '@')
            piece = NULL;
        else if (len > 0) {
            if (s[0] == '/' || !dir[0])
                snprintf(tmp, sizeof tmp, "%.*s", (int)len, s);
            else if (len == 1 && s[0] == '.')
                snprintf(tmp, sizeof tmp, "%s", dir);
            else
                snprintf(tmp, sizeof tmp, "%s/%.*s", dir, (int)len, s);
            piece = tmp;
        }
        if (piece && *piece) {
            size_t pl = strlen(piece);
            if (n + pl + 2 > cap) {
                size_t ncap = 2 * (n + pl + 2);
                char *no = realloc(out, ncap);
                if (!no) {
                    free(out);
                    return oom(q);
                }
                out = no;
                cap = ncap;
            }
            if (n)
                out[n++] = ':';
            memcpy(out + n, piece, pl);
            n += pl;
            out[n] = 0;
        }
        if (!e)
            break;
        s = e + 1;
    }
    free(*slot);
    *slot = n ? out : NULL;
    if (!n)
        free(out);
    return RY_OK;
}

static void option_unsupported(ryi_req *q, const char *cat, const char *name)
{
    char detail[240];
    snprintf(detail, sizeof detail, "%.100s:%.100s", cat, name);
    ryi_req_warn_once(q, detail, "Option \"%s\" \"%s\" is not supported and is ignored", cat,
                      name);
}

static int option_limits(ryi_req *q, ry_options *o, const ry_param *p)
{
    const ry_paramlist one = {(ry_param *)p, 1};
    int v[2];
    if (strcmp(p->name, "bucketsize") == 0 && p->i && p->count >= 2) {
        v[0] = p->i[0];
        v[1] = p->i[1];
        if (v[0] < 1 || v[1] < 1 || v[0] > 4096 || v[1] > 4096)
            return ryi_req_fail(q, NULL, RY_EINVAL, "bucketsize %d %d is out of range", v[0], v[1]);
        o->bucket_w = v[0];
        o->bucket_h = v[1];
    } else if (strcmp(p->name, "gridsize") == 0 && p->i) {
        if (p->i[0] < 1)
            return ryi_req_fail(q, NULL, RY_EINVAL, "gridsize %d must be positive", p->i[0]);
        o->gridsize = p->i[0];
    } else if (strcmp(p->name, "eyesplits") == 0 && p->i) {
        if (p->i[0] < 0)
            return ryi_req_fail(q, NULL, RY_EINVAL, "eyesplits %d must not be negative", p->i[0]);
        /* Pieces out of view are culled at every split (ry_prim_bound), so
         * what is left crossing the eye plane is only where it meets the
         * view, near the eye: the work grows about linearly with n.  The
         * cap is for views where it does not (a surface along the view's
         * own edge). */
        o->eyesplits = p->i[0] > RY_MAX_EYESPLITS ? RY_MAX_EYESPLITS : p->i[0];
        if (p->i[0] > RY_MAX_EYESPLITS)
            ryi_req_warn_once(q, "eyesplits", "eyesplits %d is more than %d; using %d", p->i[0],
                              RY_MAX_EYESPLITS, RY_MAX_EYESPLITS);
    } else if (strcmp(p->name, "texturememory") == 0 && p->i) {
        if (p->i[0] < 0)
            return ryi_req_fail(q, NULL, RY_EINVAL, "texturememory %d must not be negative",
                                p->i[0]);
        o->texture_memory = (size_t)p->i[0] * 1024; /* RIB gives KiB */
    } else if (strcmp(p->name, "othreshold") == 0 && p->f) {
        if (p->count >= 3)
            ry_param_floats(&one, p->name, 3, o->othreshold);
        else
            o->othreshold[0] = o->othreshold[1] = o->othreshold[2] = p->f[0];
    } else {
        option_unsupported(q, "limits", p->name);
    }
    return RY_OK;
}

static int r_option(ryi_req *q)
{
    const char *cat;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "category", &cat);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    for (int k = 0; o && k < pl.n && !rc; k++) {
        ry_param *p = &pl.p[k];
        if (strcmp(cat, "limits") == 0) {
            rc = option_limits(q, o, p);
        } else if (strcmp(cat, "searchpath") == 0 && p->s &&
                   (strcmp(p->name, "shader") == 0 || strcmp(p->name, "texture") == 0 ||
                    strcmp(p->name, "archive") == 0)) {
            char **slot = p->name[0] == 's'   ? &o->shader_path
                          : p->name[0] == 't' ? &o->texture_path
                                              : &o->archive_path;
            rc = set_searchpath(q, slot, p->s[0]);
        } else if (strcmp(cat, "user") == 0) {
            rc = ryi_ri_user_option(q->ri, p, q->err);
        } else {
            option_unsupported(q, cat, p->name);
        }
    }
    ry_paramlist_free(&pl);
    return rc;
}

/* ----------------------------------------------------------- attributes */

static int r_attribute(ryi_req *q)
{
    const char *cat;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "category", &cat);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_attrs *a = ryi_ri_attrs(q->ri);
    for (int k = 0; k < pl.n && !rc; k++) {
        ry_param *p = &pl.p[k];
        if (strcmp(cat, "displacementbound") == 0 && strcmp(p->name, "sphere") == 0 && p->f) {
            a->displacement_bound = p->f[0];
        } else if (strcmp(cat, "displacementbound") == 0 &&
                   strcmp(p->name, "coordinatesystem") == 0 && p->s) {
            free(a->displacement_bound_space);
            a->displacement_bound_space = NULL;
            if (strcmp(p->s[0], "object") != 0 &&
                !(a->displacement_bound_space = strdup(p->s[0])))
                rc = oom(q);
        } else if (strcmp(cat, "visibility") == 0 && strcmp(p->name, "camera") == 0) {
            if ((p->i || p->f) && p->count == 1)
                a->camera_hidden = p->i ? p->i[0] == 0 : p->f[0] == 0;
            else
                ryi_req_warn_once(q, "visibility:camera", "Attribute \"visibility\" \"camera\" "
                                  "wants one integer, 0 or 1; ignored");
        } else if (strcmp(cat, "identifier") == 0 && strcmp(p->name, "name") == 0 && p->s) {
            free(a->name);
            if (!(a->name = strdup(p->s[0])))
                rc = oom(q);
        } else if (strcmp(cat, "user") == 0) {
            if (set_param(&a->user, p) != 0)
                rc = oom(q);
        } else {
            /* Kept for shaders and later renderer features, but nothing
             * reads it yet: say so once. */
            char full[256];
            snprintf(full, sizeof full, "%.120s:%.120s", cat, p->name);
            ryi_req_warn_once(q, full,
                              "Attribute \"%s\" \"%s\" is not interpreted (kept as user attribute "
                              "\"%s\")",
                              cat, p->name, full);
            char *nn = strdup(full);
            if (!nn) {
                rc = oom(q);
                break;
            }
            free(p->name);
            p->name = nn;
            if (set_param(&a->user, p) != 0)
                rc = oom(q);
        }
    }
    ry_paramlist_free(&pl);
    return rc;
}

static int r_sides(ryi_req *q)
{
    int n;
    int rc = ryi_req_int(q, "sides", &n);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    if (n != 1 && n != 2)
        return ryi_req_fail(q, NULL, RY_EINVAL, "expected 1 or 2, got %d", n);
    ryi_ri_attrs(q->ri)->sides = n;
    return RY_OK;
}

static int r_matte(ryi_req *q)
{
    int n;
    int rc = ryi_req_int(q, "onoff", &n);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ryi_ri_attrs(q->ri)->matte = n != 0;
    return RY_OK;
}

static int r_color(ryi_req *q)
{
    float c[3];
    int rc = ryi_req_floats(q, "color", 3, c);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    memcpy(ryi_ri_attrs(q->ri)->color, c, sizeof c);
    return RY_OK;
}

static int r_opacity(ryi_req *q)
{
    float c[3];
    int rc = ryi_req_floats(q, "opacity", 3, c);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    memcpy(ryi_ri_attrs(q->ri)->opacity, c, sizeof c);
    return RY_OK;
}

static int r_shading_rate(ryi_req *q)
{
    float r;
    int rc = ryi_req_float(q, "size", &r);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    if (!(r > 0))
        return ryi_req_fail(q, NULL, RY_EINVAL, "shading rate must be positive, got %g", r);
    if (r < 0.01f) {
        /* as --shading-rate: finer would ask billions of micropolygons */
        ryi_req_warn_once(q, "min", "ShadingRate %g is below 0.01, the finest this renderer "
                          "dices; using 0.01", r);
        r = 0.01f;
    }
    ryi_ri_attrs(q->ri)->shading_rate = r;
    return RY_OK;
}

/* "outside"/"lh" keep the natural orientation and "inside"/"rh" flip it:
 * the handedness of the current space is the renderer's to add. */
static int r_orientation(ryi_req *q)
{
    const char *o;
    int rc = ryi_req_string(q, "orientation", &o);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_attrs *a = ryi_ri_attrs(q->ri);
    if (strcmp(o, "outside") == 0 || strcmp(o, "lh") == 0)
        a->reverse_orientation = 0;
    else if (strcmp(o, "inside") == 0 || strcmp(o, "rh") == 0)
        a->reverse_orientation = 1;
    else
        return ryi_req_fail(q, NULL, RY_EINVAL,
                            "expected \"outside\", \"inside\", \"lh\" or \"rh\", got \"%.60s\"", o);
    return RY_OK;
}

static int r_reverse_orientation(ryi_req *q)
{
    int rc = no_args(q);
    if (!rc)
        ryi_ri_attrs(q->ri)->reverse_orientation ^= 1;
    return rc;
}

static int r_shading_interp(ryi_req *q)
{
    const char *s;
    int rc = ryi_req_string(q, "type", &s);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    ry_attrs *a = ryi_ri_attrs(q->ri);
    if (strcmp(s, "constant") == 0)
        a->interp = RY_INTERP_CONSTANT;
    else if (strcmp(s, "smooth") == 0)
        a->interp = RY_INTERP_SMOOTH;
    else
        return ryi_req_fail(q, NULL, RY_EINVAL, "expected \"constant\" or \"smooth\", got \"%.60s\"",
                            s);
    return RY_OK;
}

/* -------------------------------------------------------------- shaders */

static int shader(ryi_req *q, ry_shader_ref *slot)
{
    const char *name;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "shader name", &name);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    char *nn = strdup(name);
    if (!nn) {
        ry_paramlist_free(&pl);
        return oom(q);
    }
    ry_shader_ref_free(slot);
    slot->name = nn;
    slot->params = pl;
    slot->loc.file = q->loc.file;
    slot->loc.line = q->loc.line;
    slot->shader_to_world = *ryi_ri_ctm(q->ri);
    slot->has_space = 1;
    return RY_OK;
}

static int r_surface(ryi_req *q) { return shader(q, &ryi_ri_attrs(q->ri)->surface); }
static int r_displacement(ryi_req *q) { return shader(q, &ryi_ri_attrs(q->ri)->displacement); }

static int r_ignored_shader(ryi_req *q)
{
    const char *name;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "shader name", &name);
    if (!rc)
        rc = ryi_req_params(q, &pl);
    ry_paramlist_free(&pl);
    if (!rc)
        ryi_req_warn_once(q, "request", "%s is not supported; \"%s\" is ignored", q->name, name);
    return rc;
}

static int r_imager(ryi_req *q)
{
    const char *name;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "imager name", &name);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_options *o = ryi_ri_options(q->ri, &q->loc, q->name);
    if (o && strcmp(name, "background") == 0) {
        float c[3] = {0, 0, 0};
        ry_param_floats(&pl, "background", 3, c);
        o->has_background = 1;
        memcpy(o->background, c, sizeof c);
        for (int k = 0; k < pl.n; k++)
            if (strcmp(pl.p[k].name, "background") != 0) {
                char detail[200];
                snprintf(detail, sizeof detail, "param:%s", pl.p[k].name);
                ryi_req_warn_once(q, detail, "Imager \"background\": parameter \"%s\" is ignored",
                                  pl.p[k].name);
            }
    } else if (o) {
        char detail[160];
        snprintf(detail, sizeof detail, "name:%.100s", name);
        ryi_req_warn_once(q, detail, "Imager \"%s\" is not supported (only \"background\")", name);
    }
    ry_paramlist_free(&pl);
    return RY_OK;
}

static int r_declare(ryi_req *q)
{
    const char *name, *decl;
    int rc;
    if ((rc = ryi_req_string(q, "name", &name)) || (rc = ryi_req_string(q, "declaration", &decl)) ||
        (rc = ryi_req_done(q)))
        return rc;
    ry_pdecl d;
    if (ry_pdecl_parse(decl, &d) != 0)
        return ryi_req_fail(q, &q->args[1], RY_EPARSE,
                            "expected a type such as \"uniform float[2]\" for \"%.60s\", got "
                            "\"%.60s\"",
                            name, decl);
    if (!name[0] || strpbrk(name, " \t\n"))
        return ryi_req_fail(q, &q->args[0], RY_EPARSE, "expected a bare name, got \"%.60s\"", name);
    return ryi_ri_declare(q->ri, name, &d, q->err);
}

/* ---------------------------------------------------------------- lights */

/* The handle may be an integer or (RIB 3.3) a string.  A string handle is
 * told from a parameter name by counting: parameters come in pairs, so an
 * odd number of arguments after the shader name starts with a handle. */
static int light_handle(ryi_req *q, int *handle, const char **name)
{
    const ryi_arg *a = ryi_req_peek(q);
    *handle = 0;
    *name = NULL;
    if (a && a->kind == RYI_ARG_NUM && !a->is_array)
        return ryi_req_int(q, "light handle", handle);
    if (a && a->kind == RYI_ARG_STR && a->n == 1 && (q->nargs - q->pos) % 2 == 1)
        return ryi_req_string(q, "light handle", name);
    char d[64];
    return ryi_req_fail(q, a, RY_EPARSE, "expected a light handle (integer or string), got %s",
                        a ? (a->kind == RYI_ARG_STR ? "a parameter list" : "an array")
                          : (snprintf(d, sizeof d, "end of request"), d));
}

static int r_light_source(ryi_req *q)
{
    const char *name, *hname;
    int handle;
    ry_paramlist pl = {0};
    int rc;
    if ((rc = ryi_req_string(q, "shader name", &name)) || (rc = light_handle(q, &handle, &hname)) ||
        (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    return ryi_ri_light(q->ri, &q->loc, name, handle, hname, &pl, q->err);
}

static int r_area_light(ryi_req *q)
{
    ryi_req_warn_once(q, "request", "AreaLightSource is not supported; it is ignored");
    const char *name, *hname;
    int handle;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "shader name", &name);
    if (!rc)
        rc = light_handle(q, &handle, &hname);
    if (!rc)
        rc = ryi_req_params(q, &pl);
    ry_paramlist_free(&pl);
    return rc;
}

static int r_illuminate(ryi_req *q)
{
    int handle = 0, on;
    const char *hname = NULL;
    const ryi_arg *a = ryi_req_peek(q);
    int rc = a && a->kind == RYI_ARG_STR ? ryi_req_string(q, "light handle", &hname)
                                         : ryi_req_int(q, "light handle", &handle);
    if (rc || (rc = ryi_req_int(q, "onoff", &on)) || (rc = ryi_req_done(q)))
        return rc;
    return ryi_ri_illuminate(q->ri, &q->loc, handle, hname, on != 0, q->err);
}

/* ---------------------------------------------------------------- misc */

static int r_read_archive(ryi_req *q)
{
    const char *name;
    ry_paramlist pl = {0};
    int rc = ryi_req_string(q, "archive name", &name);
    if (rc || (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    warn_unused(q, "", &pl);
    ry_paramlist_free(&pl);
    return ryi_parse_archive(q->parser, &q->loc, name, q->err);
}

/* Procedural "DelayedReadArchive" ["file.rib"] [bound]: how RenderMan
 * for Maya writes geometry.  Read in place, as ReadArchive, inside an
 * attribute block of its own (a procedural's contents inherit the state
 * at the request and change nothing after it); the bound only lets a
 * renderer put the reading off, so it is checked and not used.  The
 * other procedurals run programs or load plug-ins, which this renderer
 * does not do. */
static int r_procedural(ryi_req *q)
{
    const char *kind;
    const char *const *args = NULL;
    int nargs = 0, rc;
    float bound[6];
    if ((rc = ryi_req_string(q, "procedural name", &kind)) ||
        (rc = ryi_req_str_array(q, "arguments", &args, &nargs)) ||
        (rc = ryi_req_floats(q, "bound (xmin xmax ymin ymax zmin zmax)", 6, bound)) ||
        (rc = ryi_req_done(q)))
        return rc;
    if (strcmp(kind, "DelayedReadArchive") != 0) {
        char detail[160];
        snprintf(detail, sizeof detail, "procedural:%.100s", kind);
        ryi_req_warn_once(q, detail, "Procedural \"%s\" is not supported (only "
                          "\"DelayedReadArchive\" is); ignored", kind);
        return RY_OK;
    }
    if (nargs < 1 || !args[0][0])
        return ryi_req_fail(q, NULL, RY_EINVAL, "\"DelayedReadArchive\" needs the archive's "
                            "name as its first argument");
    if ((rc = ryi_ri_begin(q->ri, &q->loc, RYI_BLK_ATTR, 0, q->err)) != 0)
        return rc;
    int depth = ryi_ri_depth(q->ri);
    rc = ryi_parse_archive(q->parser, &q->loc, args[0], q->err);
    if (rc)
        return rc;
    if (ryi_ri_depth(q->ri) != depth) /* else the blame would fall on a later line */
        return ryi_req_fail(q, NULL, RY_EPARSE, "the archive \"%s\" of this DelayedReadArchive "
                            "%s blocks it did not open", args[0],
                            ryi_ri_depth(q->ri) < depth ? "ends" : "leaves open");
    return ryi_ri_end(q->ri, &q->loc, RYI_BLK_ATTR, q->err);
}

static int r_resource(ryi_req *q)
{
    const char *name, *type;
    ry_paramlist pl = {0};
    int rc;
    if ((rc = ryi_req_string(q, "name", &name)) || (rc = ryi_req_string(q, "type", &type)) ||
        (rc = ryi_req_params(q, &pl))) {
        ry_paramlist_free(&pl);
        return rc;
    }
    ry_paramlist_free(&pl);
    ryi_req_warn_once(q, "request", "Resource is not supported; \"%s\" (%s) is ignored", name, type);
    return RY_OK;
}

static int r_shutter(ryi_req *q)
{
    float v[2];
    int rc = ryi_req_floats(q, "open close", 2, v);
    if (rc || (rc = ryi_req_done(q)))
        return rc;
    if (v[0] != v[1])
        ryi_req_warn_once(q, "request", "Shutter: motion blur is not supported; the scene is "
                          "rendered at the shutter open time");
    return RY_OK;
}

/* Known requests that have no effect here: arguments are checked for
 * syntax only (the parser did that), then a warning once per name. */
static int r_ignored(ryi_req *q)
{
    ryi_req_warn_once(q, "request", "%s is not supported and is ignored", q->name);
    return RY_OK;
}

/* ArchiveRecord: comments and structure hints ("##RenderMan RIB"); they
 * change nothing, so they are not worth a warning. */
static int r_silent(ryi_req *q)
{
    (void)q;
    return RY_OK;
}

/* ----------------------------------------------------------------- table */

static const struct {
    const char *name;
    ryi_req_fn fn;
} table[] = {
    {"AreaLightSource", r_area_light},
    {"Atmosphere", r_ignored_shader},
    {"Attribute", r_attribute},
    {"AttributeBegin", r_attr_begin},
    {"AttributeEnd", r_attr_end},
    {"Basis", r_ignored},
    {"Bound", r_ignored},
    {"ArchiveRecord", r_silent},
    {"Blobby", r_ignored},
    {"Camera", r_ignored},
    {"Clipping", r_clipping},
    {"ClippingPlane", r_ignored},
    {"Color", r_color},
    {"ColorSamples", r_ignored},
    {"ConcatTransform", r_concat},
    {"Cone", ryi_geom_quadric},
    {"CoordSysTransform", r_coordsys_transform},
    {"CoordinateSystem", r_coordsys},
    {"CropWindow", r_crop_window},
    {"Curves", r_ignored},
    {"Cylinder", ryi_geom_quadric},
    {"Declare", r_declare},
    {"Deformation", r_ignored_shader},
    {"DepthOfField", r_ignored},
    {"Detail", r_ignored},
    {"DetailRange", r_ignored},
    {"Disk", ryi_geom_quadric},
    {"Displacement", r_displacement},
    {"Display", r_display},
    {"DisplayChannel", r_ignored},
    {"EditAttributeBegin", r_ignored},
    {"EditAttributeEnd", r_ignored},
    {"EditBegin", r_ignored},
    {"EditEnd", r_ignored},
    {"EditWorldBegin", r_ignored},
    {"EditWorldEnd", r_ignored},
    {"ErrorHandler", r_ignored},
    {"Exposure", r_exposure},
    {"Exterior", r_ignored_shader},
    {"Format", r_format},
    {"FrameAspectRatio", r_frame_aspect},
    {"FrameBegin", r_frame_begin},
    {"FrameEnd", r_frame_end},
    {"GeneralPolygon", ryi_geom_general_polygon},
    {"GeometricApproximation", r_ignored},
    {"Geometry", r_ignored},
    {"Hider", r_hider},
    {"HierarchicalSubdivisionMesh", r_ignored},
    {"Hyperboloid", ryi_geom_quadric},
    {"Identity", r_identity},
    {"Illuminate", r_illuminate},
    {"Imager", r_imager},
    {"Interior", r_ignored_shader},
    {"LightSource", r_light_source},
    {"MakeBrickMap", r_ignored},
    {"MakeBump", r_ignored},
    {"MakeCubeFaceEnvironment", r_ignored},
    {"MakeLatLongEnvironment", r_ignored},
    {"MakeShadow", r_ignored},
    {"MakeTexture", r_ignored},
    {"Matte", r_matte},
    {"NuPatch", r_ignored},
    {"ObjectBegin", r_object_begin},
    {"ObjectEnd", r_object_end},
    {"ObjectInstance", r_object_instance},
    {"Opacity", r_opacity},
    {"Option", r_option},
    {"Orientation", r_orientation},
    {"Paraboloid", ryi_geom_quadric},
    {"Patch", r_ignored},
    {"PatchMesh", r_ignored},
    {"Perspective", r_perspective},
    {"PixelFilter", r_pixel_filter},
    {"PixelSamples", r_pixel_samples},
    {"PixelVariance", r_ignored},
    {"Points", r_ignored},
    {"PixelSampleImager", r_ignored},
    {"PointsGeneralPolygons", ryi_geom_points_general_polygons},
    {"PointsPolygons", ryi_geom_points_polygons},
    {"Polygon", ryi_geom_polygon},
    {"Procedural", r_procedural},
    {"Projection", r_projection},
    {"Quantize", r_quantize},
    {"ReadArchive", r_read_archive},
    {"RelativeDetail", r_ignored},
    {"Resource", r_resource},
    {"ResourceBegin", r_resource_begin},
    {"ResourceEnd", r_resource_end},
    {"ReverseOrientation", r_reverse_orientation},
    {"Rotate", r_rotate},
    {"Scale", r_scale},
    {"ScopedCoordinateSystem", r_scoped_coordsys},
    {"ScreenWindow", r_screen_window},
    {"ShadingInterpolation", r_shading_interp},
    {"ShadingRate", r_shading_rate},
    {"Shutter", r_shutter},
    {"Shader", r_ignored},
    {"Sides", r_sides},
    {"Skew", r_ignored},
    {"SolidBegin", r_ignored},
    {"SolidEnd", r_ignored},
    {"Sphere", ryi_geom_sphere},
    {"SubdivisionMesh", ryi_geom_subdivision_mesh},
    {"Surface", r_surface},
    {"System", r_ignored},
    {"TextureCoordinates", r_ignored},
    {"Torus", ryi_geom_quadric},
    {"Transform", r_transform},
    {"TransformBegin", r_xform_begin},
    {"TransformEnd", r_xform_end},
    {"Translate", r_translate},
    {"TrimCurve", r_ignored},
    {"WorldBegin", r_world_begin},
    {"WorldEnd", r_world_end},
    {"version", r_version},
};

ryi_req_fn ryi_req_find(const char *name)
{
    /* A linear scan: a hundred short compares per request is noise next to
     * lexing its arguments, and the table needs no order to stay right. */
    for (size_t k = 0; k < sizeof table / sizeof *table; k++)
        if (strcmp(name, table[k].name) == 0)
            return table[k].fn;
    return NULL;
}
