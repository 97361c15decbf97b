/* t_rib.c: the RIB reader, from tokens to scenes.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Two kinds of tests.  The legacy RIBs in ../shared/ptex-legacy were
 * exported by Maya for RenderMan long before this project: their expected
 * meshes come from the OBJ files beside them (counted here with code that
 * shares nothing with the reader), their camera from the camera position
 * Maya wrote into a user attribute, and everything else from reading the
 * RIB text by eye (the line is quoted in a comment).  The small scenes
 * written inline check one rule each, with values worked out by hand. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

#include "rib.h"
#include "testutil.h"

#define MAXF 8

typedef struct run {
    ry_scene *s[MAXF];
    int n;
    int rc;
    ry_err err;
    char *log;
    int warnings;
    int stop_after; /* callback returns stop_value after this many frames */
    int stop_value;
} run;

static int keep(void *ud, ry_scene *s)
{
    run *r = ud;
    if (r->n < MAXF)
        r->s[r->n++] = s;
    else
        ry_scene_free(s);
    if (r->stop_after && r->n >= r->stop_after)
        return r->stop_value;
    return 0;
}

static void run_free(run *r)
{
    for (int k = 0; k < r->n; k++)
        ry_scene_free(r->s[k]);
    free(r->log);
    memset(r, 0, sizeof *r);
}

/* Reads a file (text == NULL) or a buffer, capturing the log. */
static void read_any(run *r, const char *name, const char *text, size_t len,
                     const ry_rib_opts *o)
{
    size_t loglen = 0;
    char *logbuf = NULL;
    FILE *lf = open_memstream(&logbuf, &loglen);
    cr_assert(lf);
    ry_log *log = ry_log_new(lf, RY_NORMAL);
    cr_assert(log);
    memset(&r->err, 0, sizeof r->err);
    if (text)
        r->rc = ry_rib_read_buffer(name, text, len, o, keep, r, log, &r->err);
    else
        r->rc = ry_rib_read_file(name, o, keep, r, log, &r->err);
    r->warnings = ry_log_warnings(log);
    ry_log_free(log);
    fclose(lf);
    r->log = logbuf;
}

static void read_text(run *r, const char *text) { read_any(r, "t.rib", text, strlen(text), NULL); }
static void read_file(run *r, const char *path) { read_any(r, path, NULL, 0, NULL); }

/* A parameter that must be there: a failed assertion, not a crash. */
static const ry_param *must_find(const ry_paramlist *pl, const char *name)
{
    const ry_param *p = ry_paramlist_find(pl, name);
    cr_assert_not_null(p, "no parameter \"%s\"", name);
    return p;
}

static int count_substr(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

static const ry_object *obj(const run *r, int frame, int k)
{
    cr_assert(frame < r->n, "only %d frames", r->n);
    cr_assert(k < r->s[frame]->nobjects, "only %d objects", r->s[frame]->nobjects);
    return &r->s[frame]->objects[k];
}

static const ry_mesh *mesh(const run *r, int k)
{
    const ry_object *o = obj(r, 0, k);
    cr_assert_eq(o->kind, RY_GEOM_MESH);
    return &o->u.mesh;
}

static void assert_ok(const run *r)
{
    cr_assert_eq(r->rc, 0, "rc %d: %s\nlog:\n%s", r->rc, r->err.msg, r->log ? r->log : "");
}

static void assert_translation(const ry_mat4 *m, float x, float y, float z)
{
    cr_assert_float_eq(m->m[3][0], x, 1e-5);
    cr_assert_float_eq(m->m[3][1], y, 1e-5);
    cr_assert_float_eq(m->m[3][2], z, 1e-5);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            cr_assert_float_eq(m->m[i][j], i == j ? 1.0f : 0.0f, 1e-6);
}

/* The camera's position in world space: the world_to_camera inverse
 * applied to the camera-space origin. */
static ry_vec3 camera_position(const ry_scene *s)
{
    ry_mat4 inv;
    cr_assert_eq(ry_mat_invert(&s->opt.world_to_camera, &inv), 0);
    return ry_xform_point(&inv, ry_v3(0, 0, 0));
}

/* An OBJ counted independently: faces, points, indices and (0-based)
 * face-vertex lists of its "v" and "f" lines. */
typedef struct objcount {
    int nfaces, npoints, nindices;
    int verts[4096];
    int nverts[1024];
    float P[3 * 1024];
} objcount;

static void count_obj(const char *path, objcount *c)
{
    memset(c, 0, sizeof *c);
    char *text = tu_read_file(path, NULL);
    cr_assert(text, "cannot read %s", path);
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        if (line[0] == 'v' && line[1] == ' ') {
            cr_assert(c->npoints < 1024);
            sscanf(line + 2, "%f %f %f", &c->P[3 * c->npoints], &c->P[3 * c->npoints + 1],
                   &c->P[3 * c->npoints + 2]);
            c->npoints++;
        } else if (line[0] == 'f' && line[1] == ' ') {
            int nv = 0;
            for (char *p = line + 1; *p;) {
                while (*p == ' ')
                    p++;
                if (!*p || *p == '\r')
                    break;
                c->verts[c->nindices + nv++] = atoi(p) - 1;
                while (*p && *p != ' ')
                    p++;
            }
            c->nverts[c->nfaces++] = nv;
            c->nindices += nv;
        }
    }
    free(text);
}

/* ================================================ the legacy Maya RIBs */

Test(rib_legacy, bordermodes)
{
    const char *modes[] = {"black", "clamp", "periodic"};
    for (int k = 0; k < 3; k++) {
        char rel[128], want[64];
        snprintf(rel, sizeof rel, "ptex-legacy/bordermodes/%s.rib", modes[k]);
        run r = {0};
        read_file(&r, tu_shared(rel));
        assert_ok(&r);
        /* Nothing in these files is outside what the reader implements
         * but line 4's Display type "it", PRMan's viewer (a file here), and
         * the plane's "N" (line 24), which a subdivision surface does not
         * use; its facevarying "st" is read (s and t of the grid). */
        cr_expect_eq(r.warnings, 2, "%s", r.log);
        cr_expect(strstr(r.log, ".rib:4: warning: Display type \"it\" is not one this renderer "
                                "has"), "%s", r.log);
        cr_expect(strstr(r.log, ".rib:24: warning: primitive variable \"N\" is ignored on a "
                                "subdivision surface") &&
                      !strstr(r.log, "\"st\""),
                  "%s", r.log);
        cr_assert_eq(r.n, 1);
        const ry_options *o = &r.s[0]->opt;
        cr_expect_eq(o->frame, 1);                        /* FrameBegin 1 */
        cr_expect_eq(o->xres, 512);                       /* Format 512 512 1 */
        cr_expect_eq(o->yres, 512);
        cr_expect_eq(o->xsamples, 3);                     /* PixelSamples 3 3 */
        cr_expect_eq(o->projection, RY_PROJ_ORTHOGRAPHIC);
        cr_expect(o->screen_set);                         /* ScreenWindow -.5 .5 -.5 .5 */
        cr_expect_float_eq(o->screen[0], -0.5f, 1e-7);
        cr_expect_float_eq(o->screen[3], 0.5f, 1e-7);
        cr_expect_float_eq(o->near_clip, 0.905669f, 1e-7); /* Clipping 0.905669 1.20561 */
        cr_expect_float_eq(o->far_clip, 1.20561f, 1e-7);
        cr_assert_eq(o->ndisplays, 1);                    /* Display "clamp.tif" "it" "rgba" */
        snprintf(want, sizeof want, "%s.tif", modes[k]);
        cr_expect_str_eq(o->displays[0].name, want);
        cr_expect_str_eq(o->displays[0].type, "it");
        cr_expect_str_eq(o->displays[0].mode, "rgba");
        cr_expect(o->shader_path && strstr(o->shader_path, "bordermodes"), "%s", o->shader_path);
        /* "Scale 1 1 -1" after the ConcatTransform negates its z column. */
        const float w2c[4][4] = {{0.998752f, 0, 0.049945f, 0},
                                 {0, 1, 0, 0},
                                 {0.049945f, 0, -0.998752f, 0},
                                 {0, 0, 1.055641f, 1}};
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++)
                cr_expect_float_eq(o->world_to_camera.m[i][j], w2c[i][j], 1e-6, "[%d][%d]", i, j);
        /* The plane (z = 0) is then 1.0556 in front of the camera: inside
         * the clipping range the file chose for it. */
        ry_vec3 c = ry_xform_point(&o->world_to_camera, ry_v3(0, 0, 0));
        cr_expect(c.z > o->near_clip && c.z < o->far_clip);

        cr_assert_eq(r.s[0]->nobjects, 1);
        const ry_object *ob = obj(&r, 0, 0);
        cr_expect_str_eq(ob->attrs.name, "pPlanez");
        cr_expect_str_eq(ob->attrs.surface.name, "ptextest");
        snprintf(want, sizeof want, "%s.ptx", modes[k]);
        cr_expect_str_eq(ry_param_string(&ob->attrs.surface.params, "mapname", ""), want);
        cr_expect_eq(ob->attrs.reverse_orientation, 1); /* one ReverseOrientation before */
        cr_expect_float_eq(ob->attrs.shading_rate, 2.0f, 0); /* ShadingRate 2 */
        cr_expect_eq(ob->attrs.sides, 2);
        assert_translation(&ob->attrs.object_to_world, 0, 0, 0);
        const ry_mesh *m = &ob->u.mesh;
        cr_expect_eq(m->scheme, RY_SCHEME_CATMARK);
        cr_assert_eq(m->nfaces, 1);
        cr_assert_eq(m->nindices, 4);
        const int verts[4] = {0, 1, 3, 2};
        for (int j = 0; j < 4; j++)
            cr_expect_eq(m->verts[j], verts[j]);
        cr_assert_eq(m->npoints, 4);
        cr_expect_float_eq(m->P[0], -0.5f, 0);
        cr_expect_float_eq(m->P[9], 0.5f, 0);
        cr_expect_float_eq(m->P[10], 0.5f, 0);
        /* ["interpolateboundary"] [0 0]: the bare tag, edges and corners. */
        cr_expect_eq(m->boundary, RY_BOUNDARY_EDGE_AND_CORNER);
        /* "uniform integer faceid" [0] numbers the one face from 0. */
        cr_expect_eq(m->faceindex_base, 0);
        cr_expect_null(ry_paramlist_find(&m->prims, "faceid"));
        const ry_param *st = ry_paramlist_find(&m->prims, "st");
        cr_assert(st);
        cr_expect_eq(st->decl.klass, RY_PC_FACEVARYING);
        cr_expect_eq(st->decl.arraylen, 2);
        cr_assert_eq(st->count, 8);
        cr_expect_float_eq(st->f[0], -0.2f, 1e-7);
        cr_expect_float_eq(st->f[2], 1.2f, 1e-7);
        const ry_param *n = ry_paramlist_find(&m->prims, "N");
        cr_assert(n);
        cr_expect_eq(n->decl.type, RY_PT_NORMAL);
        cr_expect_eq(n->count, 12);
        run_free(&r);
    }
}

Test(rib_legacy, cube)
{
    objcount oc;
    count_obj(tu_shared("ptex-legacy/cube/cube.obj"), &oc);
    run r = {0};
    read_file(&r, tu_shared("ptex-legacy/cube/cube.rib"));
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    const ry_scene *s = r.s[0];
    const ry_options *o = &s->opt;
    cr_expect_eq(o->xres, 1024);
    cr_expect_eq(o->projection, RY_PROJ_PERSPECTIVE);
    cr_expect_float_eq(o->fov, 54.432098f, 1e-5);          /* "fov" [54.432098] */
    cr_expect_str_eq(o->pixel_filter, "separable-catmull-rom"); /* PixelFilter ... 4 4 */
    cr_expect_float_eq(o->filter_width[0], 4.0f, 0);
    cr_expect_eq(o->xsamples, 5);
    cr_expect_eq(o->eyesplits, 3);                         /* Option "limits" "eyesplits" [3] */
    cr_expect_eq(o->bucket_w, 16);
    cr_expect_eq(o->gridsize, 256);
    cr_expect_eq(o->texture_memory, (size_t)32768 * 1024); /* KiB */
    cr_expect_float_eq(o->othreshold[1], 0.99599999f, 1e-7);
    cr_expect_eq(o->jitter, 1);
    cr_expect_eq(o->depthfilter, RY_DEPTH_MIN);
    cr_expect_str_eq(o->displays[0].name, "untitled.0001.tif");
    /* Maya wrote the camera's world position into "xgCamera":
     * "false,-1.840427,-1.551293,4.245284". */
    ry_vec3 cam = camera_position(s);
    cr_expect_float_eq(cam.x, -1.840427f, 1e-4);
    cr_expect_float_eq(cam.y, -1.551293f, 1e-4);
    cr_expect_float_eq(cam.z, 4.245284f, 1e-4);

    /* Named in the world block: _YTOZ is "Rotate -90 1 0 0", which by the
     * right-hand rule about +x turns +y into -z. */
    const ry_coordsys *cs = ry_scene_coordsys(s, "_YTOZ");
    cr_assert(cs);
    ry_vec3 y = ry_xform_vector(&cs->to_world, ry_v3(0, 1, 0));
    cr_expect_float_eq(y.x, 0.0f, 1e-6);
    cr_expect_float_eq(y.y, 0.0f, 1e-6);
    cr_expect_float_eq(y.z, -1.0f, 1e-6);
    /* "CoordSysTransform _YTOZ" then "CoordinateSystem worldspace". */
    const ry_coordsys *ws = ry_scene_coordsys(s, "worldspace");
    cr_assert(ws);
    for (int i = 0; i < 16; i++)
        cr_expect_float_eq(ws->to_world.m[i / 4][i % 4], cs->to_world.m[i / 4][i % 4], 1e-7);
    cr_expect(ry_scene_coordsys(s, "_XTOZ"));

    cr_assert_eq(s->nobjects, 1);
    const ry_object *ob = obj(&r, 0, 0);
    cr_expect_str_eq(ob->attrs.name, "hc_polySurface1Tile0001_xxxxXX");
    cr_expect_str_eq(ob->attrs.surface.name, "ptextest");
    const ry_paramlist *sp = &ob->attrs.surface.params;
    cr_expect_str_eq(ry_param_string(sp, "mapname", ""), "text/cube.ptx");
    cr_expect_str_eq(ry_param_string(sp, "filter", ""), "bspline");
    cr_expect_float_eq(ry_param_float(sp, "width", 0), 10.0f, 0);
    cr_expect_float_eq(ry_param_float(sp, "lerp", 1), 0.0f, 0);
    cr_expect_str_eq(ry_param_string(&ob->attrs.user, "shaderSurf", ""), "true");
    /* ConcatTransform identity, then [-1 0 0 0  0 -1 0 0  0 0 1 0  0 0 0 1]. */
    const ry_mat4 *m2w = &ob->attrs.object_to_world;
    cr_expect_float_eq(m2w->m[0][0], -1.0f, 0);
    cr_expect_float_eq(m2w->m[1][1], -1.0f, 0);
    cr_expect_float_eq(m2w->m[2][2], 1.0f, 0);
    cr_expect_float_eq(m2w->m[3][0], 0.0f, 0);

    const ry_mesh *m = mesh(&r, 0);
    cr_expect_eq(m->scheme, RY_SCHEME_CATMARK);
    cr_expect_eq(oc.nfaces, 72); /* also the face count of text/cube.ptx */
    cr_expect_eq(m->nfaces, oc.nfaces);
    cr_expect_eq(m->npoints, oc.npoints);
    cr_expect_eq(m->nindices, oc.nindices);
    for (int f = 0; f < m->nfaces; f++)
        cr_expect_eq(m->nverts[f], 4);
    /* "facevarying float __faceindex" [0 0 0 0 1 1 1 1 ...]: face f is f. */
    cr_expect_eq(m->faceindex_base, 0);
    cr_expect_null(ry_paramlist_find(&m->prims, "__faceindex"));
    cr_expect_eq(m->boundary, RY_BOUNDARY_NONE); /* no interpolateboundary tag */
    /* ErrorHandler "printonce" is line 50 and not implemented. */
    cr_expect(strstr(r.log, "cube.rib:50: warning: ErrorHandler"), "%s", r.log);
    run_free(&r);
}

/* tritest.rib and uv.rib share the mesh in tritest_obj.rib, which is the
 * same as tritest.obj: compare point by point and face by face. */
static void check_tritest_mesh(const run *r)
{
    objcount oc;
    count_obj(tu_shared("ptex-legacy/nonquad/tritest.obj"), &oc);
    cr_assert_eq(r->s[0]->nobjects, 1);
    const ry_object *ob = obj(r, 0, 0);
    cr_expect(strstr(ob->loc.file, "tritest_obj.rib"), "%s", ob->loc.file);
    cr_expect_eq(ob->loc.line, 3);
    cr_expect_str_eq(ob->attrs.name, "pPlane2");
    /* ConcatTransform translation (21.230429 0 -3.8245997) plus
     * Translate -1.6054616 0 -2.1016016. */
    assert_translation(&ob->attrs.object_to_world, 21.230429f - 1.6054616f, 0,
                       -3.8245997f - 2.1016016f);
    const ry_mesh *m = &ob->u.mesh;
    cr_assert_eq(m->nfaces, oc.nfaces);
    cr_assert_eq(m->nindices, oc.nindices);
    cr_assert_eq(m->npoints, oc.npoints);
    for (int f = 0; f < m->nfaces; f++)
        cr_expect_eq(m->nverts[f], oc.nverts[f], "face %d", f);
    for (int k = 0; k < m->nindices; k++)
        cr_expect_eq(m->verts[k], oc.verts[k], "index %d", k);
    for (int k = 0; k < 3 * m->npoints; k++)
        cr_expect_float_eq(m->P[k], oc.P[k], 2e-6, "P[%d]", k);
    /* Ptex faces: a quad is one, an n-gon n; pPlane1Unsub.ptx has 21. */
    int nptex = 0;
    for (int f = 0; f < m->nfaces; f++)
        nptex += m->nverts[f] == 4 ? 1 : m->nverts[f];
    cr_expect_eq(nptex, 21);
    /* ["interpolateboundary" "facevaryinginterpolateboundary"] [1 0 1 0] [2 0] */
    cr_expect_eq(m->boundary, RY_BOUNDARY_EDGE_ONLY);
    cr_expect_eq(m->fvar_boundary, 0);
    cr_expect_eq(m->faceindex_base, 0); /* "constant integer __faceindex" [0] */
    cr_expect_eq(m->prims.n, 0);
}

static void check_tritest_camera(const ry_scene *s)
{
    /* "xgCamera" ["false,21.219160,16.512901,-0.596395"] */
    ry_vec3 cam = camera_position(s);
    cr_expect_float_eq(cam.x, 21.219160f, 1e-3);
    cr_expect_float_eq(cam.y, 16.512901f, 1e-3);
    cr_expect_float_eq(cam.z, -0.596395f, 1e-3);
    cr_expect_float_eq(s->opt.fov, 54.432129f, 1e-5);
    cr_expect_str_eq(s->opt.pixel_filter, "mitchell");
    const ry_display *d = &s->opt.displays[0];
    cr_expect_str_eq(d->mode, "rgba");
    /* Declare "originOffset" "constant float[2]", then "originOffset" [0 0]. */
    const ry_param *oo = ry_paramlist_find(&d->params, "originOffset");
    cr_assert(oo);
    cr_expect_eq(oo->decl.arraylen, 2);
    cr_expect_eq(oo->count, 2);
    cr_expect_eq(ry_param_int(&d->params, "merge", -1), 0);
    cr_expect(strstr(ry_param_string(&d->params, "dspyParams", ""), "-port 7000"));
}

Test(rib_legacy, tritest)
{
    run r = {0};
    read_file(&r, tu_shared("ptex-legacy/nonquad/tritest.rib"));
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    check_tritest_mesh(&r);
    check_tritest_camera(r.s[0]);
    /* CropWindow 0.081134 0.630499 0.375367 0.930596 */
    const float crop[4] = {0.081134f, 0.630499f, 0.375367f, 0.930596f};
    for (int k = 0; k < 4; k++)
        cr_expect_float_eq(r.s[0]->opt.crop[k], crop[k], 1e-7);
    const ry_object *ob = obj(&r, 0, 0);
    cr_expect_str_eq(ob->attrs.surface.name, "ptextest");
    const ry_paramlist *sp = &ob->attrs.surface.params;
    cr_expect_str_eq(ry_param_string(sp, "mapname", ""), "test5/pPlane1Unsub.ptx");
    cr_expect_float_eq(ry_param_float(sp, "blur", 0), 0.245f, 1e-7);
    cr_expect_float_eq(ry_param_float(sp, "width", 0), 1.0f, 0);
    cr_expect_float_eq(ry_param_float(sp, "lerp", 0), 1.0f, 0);
    cr_expect_float_eq(ry_param_float(sp, "sharpness", 1), 0.0f, 0);
    run_free(&r);
}

Test(rib_legacy, uv)
{
    run r = {0};
    read_file(&r, tu_shared("ptex-legacy/nonquad/uv.rib"));
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    check_tritest_mesh(&r);
    check_tritest_camera(r.s[0]);
    const ry_object *ob = obj(&r, 0, 0);
    cr_expect_str_eq(ob->attrs.surface.name, "uv"); /* Surface "uv", no parameters */
    cr_expect_eq(ob->attrs.surface.params.n, 0);
    cr_expect_float_eq(r.s[0]->opt.crop[1], 1.0f, 0); /* no CropWindow here */
    run_free(&r);
}

Test(rib_legacy, tritest_obj_alone)
{
    /* The archive on its own has no world block: its mesh is ignored with a
     * warning, and there is no scene. */
    run r = {0};
    read_file(&r, tu_shared("ptex-legacy/nonquad/tritest_obj.rib"));
    assert_ok(&r);
    cr_expect_eq(r.n, 0);
    cr_expect(strstr(r.log, "tritest_obj.rib:3: warning: SubdivisionMesh outside"), "%s", r.log);
    run_free(&r);
}

Test(rib_legacy, triangle)
{
    run r = {0};
    read_file(&r, tu_shared("ptex-legacy/tri/triangle.rib"));
    /* The file reads "sphere.rib", which does not exist, but only in the
     * Else branch of IfBegin "1==1": reading must succeed. */
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    const ry_options *o = &r.s[0]->opt;
    /* The true branch: PixelFilter "mitchell" 4 4 and PixelSamples 5 5 (the
     * Else branch has "box" 1 1 and 1 1). */
    cr_expect_str_eq(o->pixel_filter, "mitchell");
    cr_expect_eq(o->xsamples, 5);
    cr_expect_eq(o->xres, 512);
    cr_assert_eq(r.s[0]->nobjects, 1);
    const ry_object *ob = obj(&r, 0, 0);
    cr_expect_eq(ob->attrs.interp, RY_INTERP_SMOOTH); /* not the Else's "constant" */
    cr_expect_float_eq(ob->attrs.shading_rate, 1.0f, 0); /* not 100 */
    cr_expect_str_eq(ob->attrs.surface.name, "test");
    cr_expect_str_eq(ob->attrs.name, "pPlanePPP_1");
    /* Attribute "displacementbound" "float sphere" [1.0] inside IfBegin. */
    cr_expect_float_eq(ob->attrs.displacement_bound, 1.0f, 0);
    const ry_mesh *m = &ob->u.mesh;
    /* The Else branch of IfBegin "1==0": SubdivisionMesh "loop" [3 x 9]. */
    cr_expect_eq(m->scheme, RY_SCHEME_LOOP);
    cr_expect_eq(m->nfaces, 9); /* tri.ptx has 9 triangle faces */
    cr_expect_eq(m->npoints, 10);
    for (int f = 0; f < m->nfaces; f++)
        cr_expect_eq(m->nverts[f], 3);
    cr_expect_eq(m->boundary, RY_BOUNDARY_EDGE_AND_CORNER); /* [1 0] [1] */
    cr_expect_eq(m->faceindex_base, 0); /* "uniform float __faceindex" [0 1 ... 8] */
    cr_expect_eq(m->prims.n, 0);
    /* The last point, "-0.001346 0.56985098 0". */
    cr_expect_float_eq(m->P[27], -0.001346f, 1e-7);
    cr_expect_float_eq(m->P[28], 0.56985098f, 1e-7);
    run_free(&r);
}

Test(rib, absurd_shading_rates_and_sphere_sweeps_are_clamped_with_a_warning)
{
    /* ShadingRate 1e-30 would ask ~1e30 micropolygons a pixel: 0.01, as
     * --shading-rate's floor; a sweep past a turn is the turn */
    run r = {0};
    read_text(&r, "WorldBegin\nShadingRate 1e-30\nSphere 1 -1 1 1e7\n"
                  "ShadingRate 0.5\nSphere 1 -1 1 -400\nWorldEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_assert_eq(r.s[0]->nobjects, 2);
    cr_expect_float_eq(r.s[0]->objects[0].attrs.shading_rate, 0.01f, 0);
    cr_expect_float_eq(r.s[0]->objects[0].u.sphere.thetamax, 360.0f, 0);
    cr_expect_float_eq(r.s[0]->objects[1].attrs.shading_rate, 0.5f, 0);
    cr_expect_float_eq(r.s[0]->objects[1].u.sphere.thetamax, -360.0f, 0);
    cr_expect(strstr(r.log, "t.rib:2: warning: ShadingRate 1e-30 is below 0.01"), "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:3: warning: Sphere: thetamax 1e+07 is more than a turn"), "%s",
              r.log);
    run_free(&r);
}

/* A Display parameter no writer reads (a misspelt "compression") is a
 * warning at its Display; the ones read are not, nor a viewer's own
 * parameters, which the warning about its type covers. */
Test(rib, display_parameters_nothing_reads_are_a_warning)
{
    run r = {0};
    read_text(&r, "Display \"a.exr\" \"file\" \"rgba\" \"string compresion\" [\"zip\"] "
                  "\"string exrpixeltype\" [\"half\"]\n"
                  "Display \"+b.exr\" \"file\" \"z\" \"string compression\" [\"piz\"]\n"
                  "Display \"+c\" \"it\" \"rgba\" \"int merge\" [0]\nWorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect(strstr(r.log, "t.rib:1: warning: Display parameter \"compresion\""), "%s", r.log);
    cr_expect_eq(count_substr(r.log, "Display parameter"), 1, "%s", r.log);
    run_free(&r);
}

Test(rib, display_types_other_than_files_are_one_warning_each)
{
    /* "it" twice (a '+' display too) and "framebuffer": one warning per
     * type at its first line; the file types, in any case, none */
    run r = {0};
    read_text(&r, "Display \"a.tif\" \"it\" \"rgba\"\n"
                  "Display \"+b.tif\" \"it\" \"z\"\n"
                  "Display \"+c.tif\" \"framebuffer\" \"rgb\"\n"
                  "Display \"+d.tif\" \"TIFF\" \"rgb\"\n"
                  "Display \"+e.exr\" \"openexr\" \"rgb\"\n"
                  "Display \"+f.png\" \"file\" \"rgb\"\n"
                  "WorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.warnings, 2, "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:1: warning: Display type \"it\""), "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:3: warning: Display type \"framebuffer\""), "%s", r.log);
    cr_assert_eq(r.n, 1);
    cr_expect_eq(r.s[0]->opt.ndisplays, 6, "the displays are all kept");
    run_free(&r);
    /* a Display with no name is no image */
    read_text(&r, "Display \"+\" \"file\" \"rgb\"\nWorldBegin\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EINVAL);
    cr_expect(strstr(r.err.msg, "t.rib:1:1: Display: the image needs a name"), "%s", r.err.msg);
    run_free(&r);
}

Test(rib_legacy, warnings_name_what_is_ignored)
{
    run r = {0};
    read_file(&r, tu_shared("ptex-legacy/tri/triangle.rib"));
    assert_ok(&r);
    /* Line 36 "GeometricApproximation" and line 66 "ErrorHandler". */
    cr_expect(strstr(r.log, "triangle.rib:36: warning: GeometricApproximation"), "%s", r.log);
    cr_expect(strstr(r.log, "triangle.rib:66: warning: ErrorHandler"), "%s", r.log);
    cr_expect(strstr(r.log, "Option \"trace\" \"maxdepth\""), "%s", r.log);
    cr_expect_eq(count_substr(r.log, "Attribute \"trace\" \"bias\""), 1);
    run_free(&r);
}

/* ====================================================== tokens, syntax */

Test(rib_lex, numbers_and_exponents)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "Attribute \"user\" \"float[9] v\" [1 -2 +3 .5 -.25 1e-3 2.5E2 -7. 6e+1]\n"
                  "Attribute \"user\" \"integer i\" [-12] \"color c\" [0 0.5 1]\n"
                  "Sphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    const ry_paramlist *u = &obj(&r, 0, 0)->attrs.user;
    const ry_param *v = ry_paramlist_find(u, "v");
    cr_assert(v && v->f);
    const float want[9] = {1, -2, 3, 0.5f, -0.25f, 0.001f, 250, -7, 60};
    cr_assert_eq(v->count, 9);
    for (int k = 0; k < 9; k++)
        cr_expect_float_eq(v->f[k], want[k], 1e-7, "v[%d]", k);
    cr_expect_eq(ry_param_int(u, "i", 0), -12);
    cr_expect_eq(must_find(u, "c")->decl.type, RY_PT_COLOR);
    run_free(&r);
}

Test(rib_lex, bad_numbers)
{
    const char *bad[] = {"Color 1.2.3 0 0\n", "Color 1e 0 0\n", "Color 1e999 0 0\n",
                         "Color - 0 0\n", "Color 12abc 0 0\n"};
    for (int k = 0; k < 5; k++) {
        run r = {0};
        read_text(&r, bad[k]);
        cr_expect_eq(r.rc, RY_EPARSE, "%s", bad[k]);
        cr_expect(strstr(r.err.msg, "t.rib:1:7:"), "%s -> %s", bad[k], r.err.msg);
        run_free(&r);
    }
}

Test(rib_lex, strings_and_comments)
{
    run r = {0};
    read_text(&r, "# a comment\n##RenderMan RIB-Structure 1.1\nversion 3.04\n"
                  "WorldBegin # trailing comment\n"
                  "Attribute \"identifier\" \"name\" [\"a\\\"b\\n\\tc\\\\d\\101\"]\n"
                  "Attribute \"user\" \"string s\" \"multi\\\nline\"\n"
                  "Sphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_str_eq(obj(&r, 0, 0)->attrs.name, "a\"b\n\tc\\dA"); /* \101 is 'A' */
    /* A backslash-newline continues the string. */
    cr_expect_str_eq(ry_param_string(&obj(&r, 0, 0)->attrs.user, "s", ""), "multiline");
    cr_expect_eq(r.warnings, 0, "%s", r.log);
    run_free(&r);
}

Test(rib_lex, unterminated_string)
{
    run r = {0};
    read_text(&r, "WorldBegin\nSurface \"plastic\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    /* The string starts at line 2, column 9. */
    cr_expect(strstr(r.err.msg, "t.rib:2:9:"), "%s", r.err.msg);
    cr_expect(strstr(r.err.msg, "unterminated string"), "%s", r.err.msg);
    run_free(&r);
}

/* A NUL would end a name or path early (a shader "ma\0tte" read as "ma"):
 * an error at the string, raw or escaped. */
Test(rib_lex, nul_in_a_string)
{
    static const char raw[] = "WorldBegin\nSurface \"ma\0tte\"\nWorldEnd\n";
    run r = {0};
    read_any(&r, "t.rib", raw, sizeof raw - 1, NULL);
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:2:9:") && strstr(r.err.msg, "NUL"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "WorldBegin\nSurface \"ma\\000tte\"\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:2:9:") && strstr(r.err.msg, "\\0 escape"), "%s",
              r.err.msg);
    run_free(&r);
}

Test(rib_lex, bad_arrays)
{
    struct { const char *text, *where, *what; } cases[] = {
        {"Color [1 [2] 3]\n", "t.rib:1:10:", "expected ']'"},
        {"Color [1 \"a\" 3]\n", "t.rib:1:10:", "expected a number"},
        {"Color [1 2\n", "t.rib:2:1:", "got end of file"},
        {"Color 1 0 0 ]\n", "t.rib:1:13:", "']' without '['"},
        {"Color [1 0 Sphere]\n", "t.rib:1:12:", "got request Sphere"},
    };
    for (int k = 0; k < 5; k++) {
        run r = {0};
        read_text(&r, cases[k].text);
        cr_expect_eq(r.rc, RY_EPARSE, "%s", cases[k].text);
        cr_expect(strstr(r.err.msg, cases[k].where), "%s -> %s", cases[k].text, r.err.msg);
        cr_expect(strstr(r.err.msg, cases[k].what), "%s -> %s", cases[k].text, r.err.msg);
        run_free(&r);
    }
}

Test(rib_lex, value_before_any_request)
{
    run r = {0};
    read_text(&r, "\n  42 WorldBegin\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:2:3: expected a request name, got number 42"), "%s",
              r.err.msg);
    run_free(&r);
}

Test(rib_lex, binary_rib_is_unsupported)
{
    const char bin[] = "WorldBegin\n\x81\x02\x03";
    run r = {0};
    read_any(&r, "b.rib", bin, sizeof bin - 1, NULL);
    cr_expect_eq(r.rc, RY_EUNSUP);
    cr_expect(strstr(r.err.msg, "b.rib:2:1:") && strstr(r.err.msg, "binary"), "%s", r.err.msg);
    run_free(&r);
}

/* A scene file is text: reading stops at its first NUL byte, with an error
 * there and nothing parsed, instead of reading what is not text to its end
 * (an image given by mistake, or /dev/zero, which has none). */
Test(rib_lex, a_file_that_is_not_text_stops_at_its_first_nul)
{
    char *dir = tu_tmpdir("rib_nul");
    cr_assert(dir);
    char path[1300];
    snprintf(path, sizeof path, "%s/f.rib", dir);
    /* a whole frame first, then a NUL in a comment, which the lexer would skip */
    static const char text[] = "Format 8 8 1\nWorldBegin\nSphere 1 -1 1 360\nWorldEnd\n"
                               "# then\0 more";
    cr_assert_eq(tu_write_file(path, text, sizeof text - 1), 0);
    run r = {0};
    read_file(&r, path);
    cr_expect_eq(r.rc, RY_EPARSE);
    char where[1400];
    snprintf(where, sizeof where, "%s:5:7: a NUL byte", path);
    cr_expect(strstr(r.err.msg, where), "%s", r.err.msg);
    cr_expect_eq(r.n, 0, "a frame was parsed from a file that is not text");
    run_free(&r);

    /* a gzip stream has NULs and is read as it is */
    snprintf(path, sizeof path, "%s/g.rib.gz", dir);
    gzFile gz = gzopen(path, "wb");
    cr_assert(gz);
    cr_assert_gt(gzwrite(gz, text, 50), 0);
    cr_assert_eq(gzclose(gz), Z_OK);
    read_file(&r, path);
    assert_ok(&r);
    cr_expect_eq(r.n, 1);
    run_free(&r);

    /* a device without end: an error at once, not memory filled */
    read_file(&r, "/dev/zero");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "/dev/zero:1:1: a NUL byte"), "%s", r.err.msg);
    run_free(&r);
    free(dir);
}

Test(rib_lex, gzip_file)
{
    char *dir = tu_tmpdir("rib_gz");
    cr_assert(dir);
    char path[1300];
    snprintf(path, sizeof path, "%s/scene.rib.gz", dir);
    const char *text = "Format 320 240 1\nWorldBegin\nSphere 2 -2 2 360\nWorldEnd\n";
    gzFile gz = gzopen(path, "wb");
    cr_assert(gz);
    cr_assert_eq(gzwrite(gz, text, (unsigned)strlen(text)), (int)strlen(text));
    cr_assert_eq(gzclose(gz), Z_OK);
    run r = {0};
    read_file(&r, path);
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_expect_eq(r.s[0]->opt.xres, 320);
    cr_expect_eq(r.s[0]->opt.yres, 240);
    const ry_object *o = obj(&r, 0, 0);
    cr_expect_eq(o->kind, RY_GEOM_SPHERE);
    cr_expect_float_eq(o->u.sphere.radius, 2.0f, 0);
    cr_expect_eq(o->loc.line, 3); /* lines count in the inflated text */
    run_free(&r);

    /* Truncated gzip data is an error, not a silent partial scene. */
    size_t len;
    char *bytes = tu_read_file(path, &len);
    cr_assert(bytes && len > 12);
    read_any(&r, "cut.rib.gz", bytes, len - 10, NULL);
    cr_expect_neq(r.rc, 0);
    cr_expect(strstr(r.err.msg, "gzip"), "%s", r.err.msg);
    run_free(&r);
    free(bytes);
    free(dir);
}

/* ============================================================ requests */

Test(rib_req, unknown_request_warns_once)
{
    run r = {0};
    read_text(&r, "Frobnicate 1 [2 3] \"x\"\nWorldBegin\nFrobnicate\nSphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.n, 1);
    cr_expect_eq(r.s[0]->nobjects, 1);
    cr_expect_eq(count_substr(r.log, "Frobnicate"), 1, "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:1:1: warning: unknown request \"Frobnicate\""), "%s", r.log);
    cr_expect_eq(r.warnings, 1);
    run_free(&r);
}

/* With unknown_fails (reyes --strict) a misspelt request stops the read
 * at its place, before the frame it is in is handed over; a request this
 * reader knows but does not implement stays a warning. */
Test(rib_req, unknown_request_is_an_error_when_asked)
{
    ry_rib_opts o;
    memset(&o, 0, sizeof o);
    o.unknown_fails = 1;
    run r = {0};
    /* ArchiveRecord and Shader are RenderMan's, known here though one is
     * a comment and the other not implemented */
    static const char text[] = "ArchiveRecord \"structure\" \"Scene x\"\nShader \"a\" \"b\"\n"
                               "WorldBegin\nErrorHandler \"print\"\nSphre 1 -1 1 360\nWorldEnd\n";
    read_any(&r, "t.rib", text, sizeof text - 1, &o);
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:5:1: unknown request \"Sphre\""), "%s", r.err.msg);
    cr_expect(!strstr(r.log, "ArchiveRecord"), "a comment was a warning: %s", r.log);
    cr_expect_eq(r.n, 0);
    cr_expect(strstr(r.log, "ErrorHandler"), "the known request was not a warning: %s", r.log);
    run_free(&r);
}

Test(rib_req, string_expected)
{
    run r = {0};
    read_text(&r, "WorldBegin\nSurface 3\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:2:9: Surface: expected a string (shader name), got number 3"),
              "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "Option \"searchpath\" \"shader\" [3]\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "\"shader\" is declared string, got numbers"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "Format 640 \"480\" 1\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:1:12: Format: expected an integer (yresolution)"), "%s",
              r.err.msg);
    run_free(&r);
    read_text(&r, "Translate 1 2\nWorldBegin\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "Translate: expected 3 numbers"), "%s", r.err.msg);
    run_free(&r);
}

Test(rib_req, many_declarations_each_keep_their_type_and_redeclaring_replaces)
{
    /* 5000 names (the index grows and rehashes many times), each even one
     * a color and each odd one a float, then every 7th redeclared a point;
     * a Surface uses a sample of them */
    size_t cap = 5000 * 48 + 4096, len = 0;
    char *text = malloc(cap);
    for (int k = 0; k < 5000; k++)
        len += (size_t)snprintf(text + len, cap - len, "Declare \"d%d\" \"uniform %s\"\n", k,
                                k % 2 ? "float" : "color");
    for (int k = 0; k < 5000; k += 7)
        len += (size_t)snprintf(text + len, cap - len, "Declare \"d%d\" \"uniform point\"\n", k);
    len += (size_t)snprintf(text + len, cap - len, "WorldBegin\nSurface \"s\" \"d4996\" [1 2 3] "
                            "\"d4999\" [1] \"d4991\" [1 2 3] \"d0\" [1 2 3]\n"
                            "Sphere 1 -1 1 360\nWorldEnd\n");
    run r = {0};
    read_text(&r, text);
    free(text);
    assert_ok(&r);
    const ry_paramlist *p = &obj(&r, 0, 0)->attrs.surface.params;
    cr_expect_eq(must_find(p, "d4996")->decl.type, RY_PT_COLOR); /* even, 4996 = 7 * 713 + 5 */
    cr_expect_eq(must_find(p, "d4999")->decl.type, RY_PT_FLOAT); /* odd, 7 * 714 + 1 */
    cr_expect_eq(must_find(p, "d4991")->decl.type, RY_PT_POINT); /* 7 * 713 */
    cr_expect_eq(must_find(p, "d0")->decl.type, RY_PT_POINT);
    run_free(&r);
}

Test(rib_req, declare_and_inline_types)
{
    run r = {0};
    read_text(&r, "Declare \"Kfoo\" \"uniform color\"\n"
                  "Declare \"pair\" \"constant float[2]\"\n"
                  "WorldBegin\n"
                  "Surface \"s\" \"Kfoo\" [1 2 3] \"pair\" [4 5] \"varying normal nn\" [0 0 1]\n"
                  "  \"integer count\" [7] \"string names\" [\"a\" \"b\"] \"Kd\" 0.5\n"
                  "Sphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    const ry_paramlist *p = &obj(&r, 0, 0)->attrs.surface.params;
    const ry_param *k = ry_paramlist_find(p, "Kfoo");
    cr_assert(k);
    cr_expect_eq(k->decl.type, RY_PT_COLOR);
    cr_expect_eq(k->decl.klass, RY_PC_UNIFORM);
    cr_expect_eq(k->count, 3);
    const ry_param *pr = must_find(p, "pair");
    cr_expect_eq(pr->decl.klass, RY_PC_CONSTANT);
    cr_expect_eq(pr->decl.arraylen, 2);
    const ry_param *nn = must_find(p, "nn");
    cr_expect_eq(nn->decl.type, RY_PT_NORMAL);
    cr_expect_eq(nn->decl.klass, RY_PC_VARYING);
    cr_expect(must_find(p, "count")->i);
    cr_expect_eq(must_find(p, "names")->count, 2);
    cr_expect_eq(must_find(p, "Kd")->decl.type, RY_PT_FLOAT); /* standard */
    cr_expect_eq(r.warnings, 0, "%s", r.log);
    run_free(&r);

    /* Wrong kinds are errors that name the parameter. */
    read_text(&r, "WorldBegin\nSurface \"s\" \"string mapname\" [1]\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "\"mapname\" is declared string, got numbers"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "WorldBegin\nSurface \"s\" \"integer n\" [1.5]\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "\"n\" is declared integer, got 1.5"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "WorldBegin\nSurface \"s\" \"color c\" [1 2]\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "\"c\" (color) needs a multiple of 3 values, got 2"), "%s",
              r.err.msg);
    run_free(&r);
    read_text(&r, "Declare \"x\" \"uniform flaot\"\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:1:13: Declare"), "%s", r.err.msg);
    run_free(&r);

    /* An undeclared name is kept, guessed from its values.  On a shader
     * request that is silent: the shader declares its parameters, and
     * binding checks them (t_render.c); elsewhere it is a warning. */
    read_text(&r, "WorldBegin\nSurface \"s\" \"mystery\" [1 2] \"label\" \"x\"\n"
                  "Sphere 1 -1 1 360 \"enigma\" [3]\nWorldEnd\n");
    assert_ok(&r);
    p = &obj(&r, 0, 0)->attrs.surface.params;
    cr_expect_eq(must_find(p, "mystery")->decl.type, RY_PT_FLOAT);
    cr_expect_eq(must_find(p, "label")->decl.type, RY_PT_STRING);
    cr_expect(!strstr(r.log, "\"mystery\"") && !strstr(r.log, "\"label\""), "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:3: warning: Sphere: parameter \"enigma\" is not declared"),
              "%s", r.log);
    run_free(&r);
}

Test(rib_req, attribute_blocks_restore_state)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "Color 1 0 0\nSurface \"outer\"\nTranslate 1 0 0\n"
                  "AttributeBegin\n"
                  "  Color [0 1 0]\n  Surface \"inner\" \"Kd\" 1\n  Translate 0 2 0\n"
                  "  Attribute \"identifier\" \"name\" [\"in\"]\n  Sides 1\n  Matte 1\n"
                  "  Opacity 0.5 0.5 0.5\n  ShadingInterpolation \"constant\"\n"
                  "  Orientation \"inside\"\n"
                  "  Sphere 1 -1 1 360\n"
                  "AttributeEnd\n"
                  "Sphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    const ry_attrs *in = &obj(&r, 0, 0)->attrs, *out = &obj(&r, 0, 1)->attrs;
    cr_expect_float_eq(in->color[1], 1.0f, 0);
    cr_expect_str_eq(in->surface.name, "inner");
    cr_expect_str_eq(in->name, "in");
    cr_expect_eq(in->sides, 1);
    cr_expect_eq(in->matte, 1);
    cr_expect_float_eq(in->opacity[2], 0.5f, 0);
    cr_expect_eq(in->interp, RY_INTERP_CONSTANT);
    cr_expect_eq(in->reverse_orientation, 1);
    assert_translation(&in->object_to_world, 1, 2, 0);
    cr_expect_float_eq(out->color[0], 1.0f, 0);
    cr_expect_float_eq(out->color[1], 0.0f, 0);
    cr_expect_str_eq(out->surface.name, "outer");
    cr_expect_null(out->name);
    cr_expect_eq(out->sides, 2);
    cr_expect_eq(out->matte, 0);
    cr_expect_float_eq(out->opacity[2], 1.0f, 0);
    cr_expect_eq(out->interp, RY_INTERP_SMOOTH);
    cr_expect_eq(out->reverse_orientation, 0);
    assert_translation(&out->object_to_world, 1, 0, 0);
    run_free(&r);
}

Test(rib_req, transform_blocks_restore_only_the_transform)
{
    run r = {0};
    read_text(&r, "WorldBegin\nTranslate 1 0 0\n"
                  "TransformBegin\n  Translate 0 5 0\n  Color 0 0 1\n  Sphere 1 -1 1 360\n"
                  "TransformEnd\nSphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    assert_translation(&obj(&r, 0, 0)->attrs.object_to_world, 1, 5, 0);
    assert_translation(&obj(&r, 0, 1)->attrs.object_to_world, 1, 0, 0);
    /* Color is an attribute: TransformEnd does not restore it. */
    cr_expect_float_eq(obj(&r, 0, 1)->attrs.color[2], 1.0f, 0);
    cr_expect_float_eq(obj(&r, 0, 1)->attrs.color[0], 0.0f, 0);
    run_free(&r);
}

Test(rib_req, transform_order)
{
    /* RenderMan applies the latest transform to the points first: here
     * the point (1,0,0) is rotated to (0,1,0), then moved by (0,0,5). */
    run r = {0};
    read_text(&r, "WorldBegin\nTranslate 0 0 5\nRotate 90 0 0 1\nSphere 1 -1 1 360\n"
                  "Identity\nScale 2 3 4\nSphere 1 -1 1 360\n"
                  "Transform [1 0 0 0 0 1 0 0 0 0 1 0 7 8 9 1]\nSphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    ry_vec3 p = ry_xform_point(&obj(&r, 0, 0)->attrs.object_to_world, ry_v3(1, 0, 0));
    cr_expect_float_eq(p.x, 0.0f, 1e-6);
    cr_expect_float_eq(p.y, 1.0f, 1e-6);
    cr_expect_float_eq(p.z, 5.0f, 1e-6);
    const ry_mat4 *s = &obj(&r, 0, 1)->attrs.object_to_world;
    cr_expect_float_eq(s->m[0][0], 2.0f, 0);
    cr_expect_float_eq(s->m[2][2], 4.0f, 0);
    cr_expect_float_eq(s->m[3][2], 0.0f, 0); /* Identity dropped the Translate */
    assert_translation(&obj(&r, 0, 2)->attrs.object_to_world, 7, 8, 9);
    run_free(&r);
}

Test(rib_req, coordinate_systems)
{
    run r = {0};
    read_text(&r, "CoordinateSystem \"atcam\"\n" /* camera space, before the camera move */
                  "Translate 0 0 10\n"               /* world origin 10 in front */
                  "WorldBegin\n"
                  "TransformBegin\n  Translate 0 0 7\n  CoordinateSystem \"lamp\"\nTransformEnd\n"
                  "Translate 9 9 9\n"
                  "CoordSysTransform \"lamp\"\nSphere 1 -1 1 360\n"
                  "CoordSysTransform \"atcam\"\nSphere 1 -1 1 360\n"
                  "CoordSysTransform \"camera\"\nSphere 1 -1 1 360\n"
                  "AttributeBegin\n  Translate 1 1 1\n  ScopedCoordinateSystem \"tmp\"\n"
                  "  CoordSysTransform \"tmp\"\n  Sphere 1 -1 1 360\nAttributeEnd\n"
                  "CoordSysTransform \"tmp\"\nSphere 1 -1 1 360\n"
                  "WorldEnd\n");
    assert_ok(&r);
    assert_translation(&obj(&r, 0, 0)->attrs.object_to_world, 0, 0, 7);
    /* Camera space: world->camera moves by +10 in z, so back by -10. */
    assert_translation(&obj(&r, 0, 1)->attrs.object_to_world, 0, 0, -10);
    assert_translation(&obj(&r, 0, 2)->attrs.object_to_world, 0, 0, -10);
    /* "tmp" is (1,1,1) from camera space, i.e. (1,1,-9) in world space. */
    assert_translation(&obj(&r, 0, 3)->attrs.object_to_world, 1, 1, -9);
    /* After AttributeEnd "tmp" is gone: a warning, and the transform stays
     * what AttributeEnd restored (camera space). */
    assert_translation(&obj(&r, 0, 4)->attrs.object_to_world, 0, 0, -10);
    cr_expect(strstr(r.log, "t.rib:21:1: warning: CoordSysTransform: unknown coordinate system "
                            "\"tmp\""),
              "%s", r.log);
    const ry_coordsys *lamp = ry_scene_coordsys(r.s[0], "lamp");
    cr_assert(lamp);
    assert_translation(&lamp->to_world, 0, 0, 7);
    const ry_coordsys *atcam = ry_scene_coordsys(r.s[0], "atcam");
    cr_assert(atcam);
    assert_translation(&atcam->to_world, 0, 0, -10);
    run_free(&r);
}

Test(rib_req, camera_options)
{
    run r = {0};
    read_text(&r, "Format 800 600 2\nFrameAspectRatio 1.5\nScreenWindow [-2 2 -1 1]\n"
                  "CropWindow -0.5 0.5 0.25 2\nClipping 0.5 50\n"
                  "Projection \"perspective\" \"fov\" 40\nPixelSamples 2.5 1\n"
                  "PixelFilter \"box\" 1 1\nShadingRate 4\nExposure 1.5 2.2\n"
                  "Quantize \"rgba\" 65535 0 65535 0\nQuantize \"z\" 0 0 0 0\n"
                  "Hider \"hidden\" \"jitter\" [0] \"depthfilter\" \"midpoint\"\n"
                  "Imager \"background\" \"color background\" [0.1 0.2 0.3]\n"
                  "Option \"limits\" \"bucketsize\" [32 8] \"gridsize\" [64] \"othreshold\" [0.5 0.5 0.5]\n"
                  "Option \"searchpath\" \"shader\" [\"/a:/b\"]\n"
                  "Option \"searchpath\" \"shader\" [\"/c:&:@\"] \"texture\" [\"/tex\"]\n"
                  "Display \"a.exr\" \"openexr\" \"rgba\" \"string compression\" \"zip\"\n"
                  "Display \"+z.exr\" \"openexr\" \"z\"\n"
                  "WorldBegin\nFormat 10 10 1\nSphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    const ry_options *o = &r.s[0]->opt;
    cr_expect_eq(o->xres, 800); /* the Format inside the world is ignored */
    cr_expect(strstr(r.log, "t.rib:21: warning: Format inside WorldBegin"), "%s", r.log);
    cr_expect_float_eq(o->pixel_aspect, 2.0f, 0);
    cr_expect_float_eq(o->frame_aspect, 1.5f, 0);
    cr_expect_float_eq(o->screen[0], -2.0f, 0);
    /* CropWindow is clamped to [0, 1]. */
    cr_expect_float_eq(o->crop[0], 0.0f, 0);
    cr_expect_float_eq(o->crop[1], 0.5f, 0);
    cr_expect_float_eq(o->crop[3], 1.0f, 0);
    cr_expect_float_eq(o->near_clip, 0.5f, 0);
    cr_expect_eq(o->projection, RY_PROJ_PERSPECTIVE);
    cr_expect_float_eq(o->fov, 40.0f, 0);
    cr_expect_eq(o->xsamples, 3); /* rounded up */
    cr_expect_eq(o->ysamples, 1);
    cr_expect_str_eq(o->pixel_filter, "box");
    cr_expect_float_eq(obj(&r, 0, 0)->attrs.shading_rate, 4.0f, 0);
    cr_expect_float_eq(o->exposure_gamma, 2.2f, 1e-7);
    cr_expect_float_eq(o->quant_color.one, 65535.0f, 0);
    cr_expect_float_eq(o->quant_depth.one, 0.0f, 0);
    cr_expect_eq(o->jitter, 0);
    cr_expect_eq(o->depthfilter, RY_DEPTH_MIDPOINT);
    cr_expect_eq(o->has_background, 1);
    cr_expect_float_eq(o->background[2], 0.3f, 1e-7);
    cr_expect_eq(o->bucket_w, 32);
    cr_expect_eq(o->bucket_h, 8);
    cr_expect_eq(o->gridsize, 64);
    cr_expect_float_eq(o->othreshold[0], 0.5f, 0);
    cr_expect_str_eq(o->shader_path, "/c:/a:/b"); /* & = previous, @ dropped */
    cr_expect_str_eq(o->texture_path, "/tex");
    cr_assert_eq(o->ndisplays, 2);
    cr_expect_str_eq(o->displays[0].name, "a.exr");
    cr_expect_str_eq(ry_param_string(&o->displays[0].params, "compression", ""), "zip");
    cr_expect_str_eq(o->displays[1].name, "z.exr");
    cr_expect_str_eq(o->displays[1].mode, "z");
    cr_expect_eq(o->displays[1].loc.line, 19);
    run_free(&r);

    /* A Display without '+' starts the list again. */
    read_text(&r, "Display \"a.exr\" \"openexr\" \"rgba\"\nDisplay \"+z.exr\" \"openexr\" \"z\"\n"
                  "Display \"b.tif\" \"tiff\" \"rgb\"\nWorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.s[0]->opt.ndisplays, 1);
    cr_expect_str_eq(r.s[0]->opt.displays[0].name, "b.tif");
    run_free(&r);
}

Test(rib_req, lights_and_illuminate)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "LightSource \"ambientlight\" 1 \"intensity\" 0.25\n"
                  "TransformBegin\nTranslate 0 4 0\n"
                  "LightSource \"spotlight\" \"key\" \"coneangle\" 0.5 \"from\" [0 0 0]\n"
                  "TransformEnd\n"
                  "AttributeBegin\n  Illuminate 1 0\n  Sphere 1 -1 1 360\nAttributeEnd\n"
                  "Sphere 1 -1 1 360\n"
                  "Illuminate \"key\" 0\n"
                  "WorldEnd\n");
    assert_ok(&r);
    const ry_scene *s = r.s[0];
    cr_assert_eq(s->nlights, 2);
    cr_expect_str_eq(s->lights[0].shader.name, "ambientlight");
    cr_expect_eq(s->lights[0].handle, 1);
    cr_expect_float_eq(ry_param_float(&s->lights[0].shader.params, "intensity", 0), 0.25f, 0);
    cr_expect_str_eq(s->lights[1].handle_name, "key");
    assert_translation(&s->lights[1].light_to_world, 0, 4, 0);
    /* Inside the block light 1 is off: only the spot lights the sphere. */
    const ry_attrs *a0 = &obj(&r, 0, 0)->attrs, *a1 = &obj(&r, 0, 1)->attrs;
    cr_assert_eq(a0->nlights, 1);
    cr_expect_eq(a0->lights[0], 1);
    cr_expect_eq(a1->nlights, 2);
    /* At WorldEnd the ambient light is on, the spot was turned off. */
    cr_expect_eq(s->lights[0].on, 1);
    cr_expect_eq(s->lights[1].on, 0);
    run_free(&r);

    /* No handle at all: two arguments are one parameter, not a handle. */
    read_text(&r, "WorldBegin\nLightSource \"ambientlight\" \"intensity\" 0.5\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "expected a light handle"), "%s", r.err.msg);
    run_free(&r);
}

Test(rib_req, attributes_user_and_others)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "Attribute \"displacementbound\" \"sphere\" [0.5] \"coordinatesystem\" [\"shader\"]\n"
                  "Attribute \"user\" \"uniform float passID\" [3]\n"
                  "Attribute \"user\" \"uniform float passID\" [4]\n"
                  "Attribute \"visibility\" \"int camera\" [0]\n"
                  "Attribute \"visibility\" \"int camera\" [1]\n"
                  "Attribute \"visibility\" \"int transmission\" [0]\n"
                  "Attribute \"visibility\" \"int transmission\" [1]\n"
                  "Sphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    const ry_attrs *a = &obj(&r, 0, 0)->attrs;
    cr_expect_float_eq(a->displacement_bound, 0.5f, 0);
    cr_expect_str_eq(a->displacement_bound_space, "shader");
    cr_expect_float_eq(ry_param_float(&a->user, "passID", 0), 4.0f, 0); /* replaced */
    int n = 0;
    for (int k = 0; k < a->user.n; k++)
        n += strcmp(a->user.p[k].name, "passID") == 0;
    cr_expect_eq(n, 1);
    /* camera visibility is interpreted, the last value winning; other
     * visibility (for rays, which this renderer has none of) is kept as a
     * user attribute, with one warning */
    cr_expect_eq(a->camera_hidden, 0);
    cr_expect_eq(count_substr(r.log, "\"camera\""), 0, "%s", r.log);
    cr_expect_eq(ry_param_int(&a->user, "visibility:transmission", -1), 1);
    cr_expect_eq(count_substr(r.log, "Attribute \"visibility\" \"transmission\""), 1, "%s", r.log);
    run_free(&r);
}

Test(rib_req, projection_perspective_and_ignored_requests)
{
    run r = {0};
    read_text(&r, "Translate 1 2 3\nProjection \"perspective\"\n" /* Projection resets the CTM */
                  "Perspective 90\n"
                  "ErrorHandler \"print\"\nErrorHandler \"abort\"\n"
                  "ResourceBegin\nResource \"r\" \"attributes\" \"string operation\" \"save\"\n"
                  "ResourceEnd\n"
                  "WorldBegin\nAtmosphere \"fog\" \"distance\" 2\nSkew 45 0 1 0 1 0 0\n"
                  "Sphere 1 0.5 -0.5 180\nWorldEnd\n");
    assert_ok(&r);
    const ry_mat4 *w = &r.s[0]->opt.world_to_camera;
    /* Perspective 90: cot(45 deg) = 1, so (1, 0, 2) projects to x = 1/2. */
    ry_vec3 p = ry_xform_point(w, ry_v3(1, 0, 2));
    cr_expect_float_eq(p.x, 0.5f, 1e-6);
    cr_expect_float_eq(w->m[3][0], 0.0f, 0); /* the Translate before Projection is gone */
    cr_expect_float_eq(r.s[0]->opt.fov, 90.0f, 0); /* RI default when "fov" is not given */
    cr_expect_eq(count_substr(r.log, "ErrorHandler"), 1, "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:7: warning: Resource is not supported"), "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:10: warning: Atmosphere is not supported; \"fog\""), "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:11: warning: Skew is not supported"), "%s", r.log);
    const ry_sphere *sp = &obj(&r, 0, 0)->u.sphere;
    cr_expect_float_eq(sp->zmin, 0.5f, 0);
    cr_expect_float_eq(sp->zmax, -0.5f, 0);
    cr_expect_float_eq(sp->thetamax, 180.0f, 0);
    run_free(&r);
}

/* ============================================================== meshes */

Test(rib_mesh, tags)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "SubdivisionMesh \"catmull-clark\" [4 4] [0 1 4 3 1 2 5 4]\n"
                  "  [\"crease\" \"crease\" \"corner\" \"hole\" \"interpolateboundary\" \"smoothtriangles\"]\n"
                  "  [3 1 3 2 2 2 1 0 1 0 1 0] [0 1 2 3 4 5 0 2 1 1 1] [2 1 2 4 5]\n"
                  "  \"P\" [0 0 0 1 0 0 2 0 0 0 1 0 1 1 0 2 1 0]\n"
                  "WorldEnd\n");
    assert_ok(&r);
    const ry_mesh *m = mesh(&r, 0);
    /* "crease" 0 1 2 with one sharpness is one chain; "crease" 3 4 5 with
     * two is one crease per edge: 3 creases in all. */
    cr_assert_eq(m->ncreases, 3);
    cr_expect_eq(m->crease_nverts[0], 3);
    cr_expect_eq(m->crease_nverts[1], 2);
    cr_expect_eq(m->crease_verts[3], 3);
    cr_expect_eq(m->crease_verts[4], 4);
    cr_expect_eq(m->crease_verts[5], 4);
    cr_expect_eq(m->crease_verts[6], 5);
    cr_expect_float_eq(m->crease_sharp[0], 2.0f, 0);
    cr_expect_float_eq(m->crease_sharp[2], 2.0f, 0);
    cr_expect_float_eq(m->crease_sharp[1], 1.0f, 0);
    cr_assert_eq(m->ncorners, 2);
    cr_expect_eq(m->corner_verts[1], 2);
    cr_expect_float_eq(m->corner_sharp[1], 5.0f, 0);
    cr_assert_eq(m->nholes, 1);
    cr_expect_eq(m->holes[0], 1);
    cr_expect_eq(m->boundary, RY_BOUNDARY_EDGE_AND_CORNER);
    cr_expect(strstr(r.log, "tag \"smoothtriangles\" is not supported"), "%s", r.log);
    run_free(&r);
}

/* A crease step between vertices that share no edge does nothing in
 * OpenSubdiv: a warning says so, naming the first; a crease along real
 * edges says nothing.  The cube's vertices 0 and 7 are opposite corners. */
Test(rib_mesh, a_crease_between_vertices_that_share_no_edge_is_warned)
{
    static const char cube[] =
        "SubdivisionMesh \"catmull-clark\" [4 4 4 4 4 4] [0 2 3 1  4 5 7 6  0 1 5 4  2 6 7 3  "
        "0 4 6 2  1 3 7 5] [\"crease\"] [%s] [%s] [10] \"P\" [-1 -1 -1  1 -1 -1  -1 1 -1  1 1 -1  "
        "-1 -1 1  1 -1 1  -1 1 1  1 1 1]\n";
    static const struct {
        const char *counts, *verts;
        int warned;
    } cases[] = {{"3 1", "0 1 3", 0}, {"2 1", "0 7", 1}, {"3 1", "0 1 6", 1}};
    for (int k = 0; k < 3; k++) {
        char mesh[1024], text[1200];
        snprintf(mesh, sizeof mesh, cube, cases[k].counts, cases[k].verts);
        snprintf(text, sizeof text, "WorldBegin\n%sWorldEnd\n", mesh);
        run r = {0};
        read_text(&r, text);
        cr_assert_eq(r.rc, 0, "%s", r.err.msg);
        const char *w = strstr(r.log, "share no edge");
        cr_expect_eq(w != NULL, cases[k].warned, "%d: %s", k, r.log);
        if (k == 2)
            cr_expect(strstr(r.log, "vertices 1 and 6"), "%s", r.log);
        run_free(&r);
    }
}

Test(rib_mesh, bad_meshes)
{
    struct { const char *text, *what; } cases[] = {
        {"SubdivisionMesh \"catmull-clark\" [4] [0 1 2 4] \"P\" [0 0 0 1 0 0 1 1 0 0 1 0]",
         "t.rib:2:1: SubdivisionMesh: face 0 names vertex 4, outside [0, 4)"},
        {"SubdivisionMesh \"catmull-clark\" [4 2] [0 1 2 3 0 1] \"P\" [0 0 0 1 0 0 1 1 0 0 1 0]",
         "face 1 has 2 vertices"},
        {"SubdivisionMesh \"catmull-clark\" [4] [0 1 2] \"P\" [0 0 0 1 0 0 1 1 0]",
         "add up to 4 vertices, but 3"},
        {"SubdivisionMesh \"catmull-clark\" [3] [0 1 2] \"P\" [0 0 0 1 0 0 1 1 0] \"N\" [0 0 1]",
         "\"N\" (varying normal) needs 3 x 3 = 9 values, got 3"},
        {"SubdivisionMesh \"loop\" [4] [0 1 2 3] \"P\" [0 0 0 1 0 0 1 1 0 0 1 0]",
         "loop scheme needs triangles"},
        {"SubdivisionMesh \"doo-sabin\" [3] [0 1 2] \"P\" [0 0 0 1 0 0 1 1 0]", "doo-sabin"},
        {"SubdivisionMesh \"catmull-clark\" [3] [0 1 2] [\"crease\"] [2 0] [0 9] [] \"P\" [0 0 0 1 0 0 1 1 0]",
         "names vertex 9"},
        {"SubdivisionMesh \"catmull-clark\" [3] [0 1 2] \"N\" [0 0 1 0 0 1 0 0 1]",
         "expected a \"P\""},
        {"PointsPolygons [3] [0 1 -1] \"P\" [0 0 0 1 0 0 1 1 0]", "names vertex -1"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        char text[512];
        snprintf(text, sizeof text, "WorldBegin\n%s\nWorldEnd\n", cases[k].text);
        run r = {0};
        read_text(&r, text);
        cr_expect_lt(r.rc, 0, "%s", text);
        cr_expect(strstr(r.err.msg, cases[k].what), "%zu: %s", k, r.err.msg);
        cr_expect(strstr(r.err.msg, "t.rib:2:"), "%zu: %s", k, r.err.msg);
        cr_expect_eq(r.n, 0);
        run_free(&r);
    }
}

/* A quadric's primitive variables are counted as on one face with four
 * corners (scene.h): 1 value constant or uniform, 4 for the other
 * classes; a wrong count is an error naming the variable, and the values
 * are kept in order, through an object instance's copy too.  "N" is
 * said to be ignored (the quadric's own normal shades it). */
Test(rib_geom, quadric_primitive_variables_are_kept_and_counted)
{
    run r = {0};
    read_text(&r, "WorldBegin\nObjectBegin 1\n"
                  "Sphere 1 -1 1 360 \"varying color Cs\" [0 0 0  1 0 0  0 1 0  1 1 0]\n"
                  "ObjectEnd\nObjectInstance 1\n"
                  "Torus 1 0.25 0 360 360 \"uniform float s\" [0.5] \"N\" [0 0 1 0 0 1 0 0 1 0 0 1]\n"
                  "WorldEnd\n");
    cr_assert_eq(r.rc, 0, "%s", r.err.msg);
    cr_assert_eq(r.n, 1);
    cr_assert_eq(r.s[0]->nobjects, 2);
    const ry_object *sp = &r.s[0]->objects[0], *to = &r.s[0]->objects[1];
    cr_assert_eq(sp->kind, RY_GEOM_SPHERE);
    const ry_param *cs = ry_paramlist_find(&sp->u.sphere.prims, "Cs");
    cr_assert_not_null(cs);
    cr_expect_eq(cs->decl.klass, RY_PC_VARYING);
    cr_assert_eq(cs->count, 12);
    cr_expect_float_eq(cs->f[3], 1.0f, 0);
    cr_expect_float_eq(cs->f[7], 1.0f, 0);
    cr_assert_eq(to->kind, RY_GEOM_QUADRIC);
    const ry_param *s = ry_paramlist_find(&to->u.quadric.prims, "s");
    cr_assert_not_null(s);
    cr_expect_float_eq(s->f[0], 0.5f, 0);
    cr_expect(strstr(r.log, "\"N\" is ignored on a quadric"), "%s", r.log);
    run_free(&r);

    static const char *bad[] = {
        "Sphere 1 -1 1 360 \"Cs\" [1 0 0]",
        "Cylinder 1 -1 1 360 \"uniform float s\" [1 2 3 4]",
        "Disk 0 1 360 \"facevarying float t\" [1 2 3]",
    };
    static const char *what[] = {
        "\"Cs\" (varying color) needs 4 x 3 = 12 values, got 3",
        "\"s\" (uniform float) needs 1 x 1 = 1 values, got 4",
        "\"t\" (facevarying float) needs 4 x 1 = 4 values, got 3",
    };
    for (int k = 0; k < 3; k++) {
        char text[256];
        snprintf(text, sizeof text, "WorldBegin\n%s\nWorldEnd\n", bad[k]);
        run b = {0};
        read_text(&b, text);
        cr_expect_lt(b.rc, 0, "%s", text);
        cr_expect(strstr(b.err.msg, what[k]), "%d: %s", k, b.err.msg);
        cr_expect(strstr(b.err.msg, "t.rib:2:"), "%d: %s", k, b.err.msg);
        run_free(&b);
    }
}

/* A polygon with a hole is cut into triangles (polytri.c): its
 * facevarying values go with their corners (strings copied, which
 * LeakSanitizer checks under make SAN=1 test) and its uniform ones with
 * each of its triangles; a convex polygon without holes stays as it is. */
Test(rib_mesh, general_polygons_with_holes_are_cut_and_keep_their_values)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "PointsGeneralPolygons [2 1] [4 4 3] [0 1 2 3  4 5 6 7  1 8 2]\n"
                  "  \"P\" [0 0 0  3 0 0  3 3 0  0 3 0  1 1 0  2 1 0  2 2 0  1 2 0  4 1 0]\n"
                  "  \"facevarying float f\" [0 1 2 3 4 5 6 7 8 9 10]\n"
                  "  \"facevarying string tag\" [\"s0\" \"s1\" \"s2\" \"s3\" \"s4\" \"s5\" \"s6\" "
                  "\"s7\" \"s8\" \"s9\" \"s10\"]\n"
                  "  \"uniform float g\" [100 200]\n"
                  "WorldEnd\n");
    assert_ok(&r);
    static const int orig[11] = {0, 1, 2, 3, 4, 5, 6, 7, 1, 8, 2};
    const ry_mesh *m = mesh(&r, 0);
    /* 4 + 4 corners and one hole: 8 triangles; then the triangle */
    cr_assert_eq(m->nfaces, 9);
    cr_assert_eq(m->nindices, 27);
    const ry_param *f = must_find(&m->prims, "f"), *t = must_find(&m->prims, "tag"),
                   *g = must_find(&m->prims, "g");
    cr_assert_eq(f->count, 27);
    cr_assert_eq(t->count, 27);
    cr_assert_eq(g->count, 9);
    for (int k = 0; k < 27; k++) {
        int c = (int)f->f[k];
        cr_assert(c >= 0 && c < 11, "corner %d: value %g", k, f->f[k]);
        cr_expect_eq(m->verts[k], orig[c], "corner %d names vertex %d, its value is corner %d's", k,
                     m->verts[k], c);
        char want[8];
        snprintf(want, sizeof want, "s%d", c);
        cr_expect_str_eq(t->s[k], want, "corner %d", k);
        cr_expect_eq(k < 24, c < 8, "corner %d: a value of the other polygon", k);
    }
    for (int k = 0; k < 9; k++) {
        cr_expect_eq(m->nverts[k], 3);
        cr_expect_float_eq(g->f[k], k < 8 ? 100 : 200, 0, "face %d", k);
    }
    cr_expect(strstr(r.log, "1 polygon with holes is cut into triangles"), "%s", r.log);
    run_free(&r);
}

/* GeneralPolygon is one such polygon over the points of "P" in order. */
Test(rib_mesh, general_polygon)
{
    run r = {0};
    read_text(&r, "WorldBegin\nGeneralPolygon [4 3] \"P\" [0 0 0  4 0 0  4 4 0  0 4 0  1 1 0  2 1 0  1 2 0]\n"
                  "  \"uniform color Cs\" [1 0 0]\n"
                  "GeneralPolygon [3] \"P\" [0 0 0  1 0 0  0 1 0]\nWorldEnd\n");
    assert_ok(&r);
    const ry_mesh *m = mesh(&r, 0);
    cr_expect_eq(m->npoints, 7);
    cr_expect_eq(m->nfaces, 7); /* 7 corners, one hole: 7 triangles */
    cr_expect_eq(must_find(&m->prims, "Cs")->count, 21);
    const ry_mesh *t = mesh(&r, 1);
    cr_expect_eq(t->nfaces, 1);
    cr_expect_eq(t->nverts[0], 3);
    run_free(&r);
    read_text(&r, "WorldBegin\nGeneralPolygon [4] \"P\" [0 0 0  1 0 0  1 1 0]\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EINVAL);
    cr_expect(strstr(r.err.msg, "the loops have 4 vertices in all, but \"P\" holds 3 points"), "%s",
              r.err.msg);
    run_free(&r);
}

Test(rib_mesh, polygons)
{
    run r = {0};
    read_text(&r, "WorldBegin\n"
                  "PointsPolygons [3 4] [0 1 2 0 2 3 4] \"P\" [0 0 0 1 0 0 1 1 0 0 1 0 -1 0.5 0]\n"
                  "  \"uniform float faceid\" [5 6] \"facevarying float[2] st\" [0 0 1 0 1 1 0 0 1 1 0 1 0 2]\n"
                  "PointsGeneralPolygons [1 1] [4 3] [0 1 2 3 4 1 2]\n"
                  "  \"P\" [0 0 0 1 0 0 1 1 0 0 1 0 2 2 0] \"facevarying float f\" [0 1 2 3 7 8 9]\n"
                  "Polygon \"P\" [0 0 0 1 0 0 1 1 0 0.5 1.5 0 0 1 0]\n"
                  "WorldEnd\n");
    assert_ok(&r);
    const ry_mesh *pp = mesh(&r, 0);
    cr_expect_eq(pp->scheme, RY_SCHEME_BILINEAR);
    cr_expect_eq(pp->nfaces, 2);
    cr_expect_eq(pp->npoints, 5);
    cr_expect_eq(pp->faceindex_base, 5); /* faceid 5 6: faces numbered from 5 */
    cr_expect_null(ry_paramlist_find(&pp->prims, "faceid"));
    const ry_mesh *gp = mesh(&r, 1);
    /* convex polygons without holes stay as they are: a square, a triangle */
    cr_assert_eq(gp->nfaces, 2);
    cr_expect_eq(gp->nverts[0], 4);
    cr_expect_eq(gp->nverts[1], 3);
    cr_expect_eq(gp->nindices, 7);
    cr_expect_eq(gp->verts[4], 4); /* the second polygon: 4 1 2 */
    const ry_param *f = must_find(&gp->prims, "f");
    cr_assert_eq(f->count, 7);
    cr_expect_float_eq(f->f[3], 3.0f, 0);
    cr_expect_float_eq(f->f[4], 7.0f, 0);
    cr_expect(!strstr(r.log, "cut into triangles"), "%s", r.log);
    const ry_mesh *pg = mesh(&r, 2);
    cr_expect_eq(pg->nfaces, 1);
    cr_expect_eq(pg->nverts[0], 5);
    run_free(&r);
    /* a concave face (an L) keeps its 6 Ptex subfaces, so the faces after
     * it keep their Ptex ids (a cut would move them), and says that it
     * folds; a polygon with a hole and no area draws nothing, and is no
     * error */
    read_text(&r, "WorldBegin\nPointsPolygons [6 3] [0 1 2 3 4 5 1 6 2] \"P\" [0 0 0 2 0 0 2 1 0 1 1 0 "
                  "1 2 0 0 2 0 3 0 0]\n  \"uniform float g\" [1 2]\n"
                  "GeneralPolygon [3 3] \"P\" [0 0 0 0 0 0 1 0 0 0 0 0 0 0 0 0 0 0]\nWorldEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.s[0]->nobjects, 1);
    const ry_mesh *L = mesh(&r, 0);
    cr_expect_eq(L->nfaces, 2);
    cr_expect_eq(L->nverts[0], 6);
    cr_expect_eq(must_find(&L->prims, "g")->count, 2);
    cr_expect(strstr(r.log, "t.rib:2: warning: PointsPolygons: 1 concave face is drawn as Ptex "
                            "numbers it"), "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:4: warning: GeneralPolygon: 1 polygon with holes and no area is "
                            "not drawn"), "%s", r.log);
    run_free(&r);
}

/* "Cs", "Os", "s", "t" and "st" of their own types reach the grids
 * (primvar.c; rendered in t_render.c); one of those names with another
 * type is a warning, once.  Any other name is kept for the shader
 * parameter of that name, which only the binding knows, so the reader
 * says nothing of it (the binding's warning is checked in t_render.c). */
Test(rib_mesh, standard_primvars_are_read_and_wrong_types_warned)
{
    run r = {0};
    read_text(&r, "WorldBegin\nPointsPolygons [4] [0 1 2 3] \"P\" [0 0 0 1 0 0 1 1 0 0 1 0]\n"
                  "  \"varying color Cs\" [1 0 0 0 1 0 0 0 1 1 1 1] \"st\" [0 0 1 0 1 1 0 1]\n"
                  "  \"uniform float Os\" [0.5] \"vertex float bump\" [0 1 2 3]\n"
                  "PointsPolygons [4] [0 1 2 3] \"P\" [0 0 0 1 0 0 1 1 0 0 1 0] \"uniform float Os\" [1]\n"
                  "WorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.warnings, 1, "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:2: warning: primitive variable \"Os\" is declared float, not "
                            "color, and is ignored"), "%s", r.log);
    cr_expect(must_find(&mesh(&r, 0)->prims, "bump")->count == 4);
    cr_expect(!strstr(r.log, "\"Cs\"") && !strstr(r.log, "\"st\""), "%s", r.log);
    run_free(&r);
}

Test(rib_mesh, faceindex_not_consecutive_is_kept)
{
    run r = {0};
    read_text(&r, "WorldBegin\nSubdivisionMesh \"bilinear\" [3 3] [0 1 2 0 2 3]\n"
                  "  \"P\" [0 0 0 1 0 0 1 1 0 0 1 0] \"uniform integer __faceindex\" [4 2]\n"
                  "WorldEnd\n");
    assert_ok(&r);
    const ry_mesh *m = mesh(&r, 0);
    cr_expect_eq(m->scheme, RY_SCHEME_BILINEAR);
    cr_expect_eq(m->faceindex_base, 0);
    const ry_param *fi = ry_paramlist_find(&m->prims, "__faceindex");
    cr_assert(fi);
    cr_expect_eq(fi->i[0], 4);
    cr_expect(strstr(r.log, "does not number the faces consecutively"), "%s", r.log);
    run_free(&r);
}

/* ========================================================== archives */

static char *write_tmp(const char *dir, const char *name, const char *text)
{
    char *path = malloc(1400);
    snprintf(path, 1400, "%s/%s", dir, name);
    cr_assert_eq(tu_write_file(path, text, strlen(text)), 0);
    return path;
}

Test(rib_archive, missing)
{
    run r = {0};
    read_text(&r, "WorldBegin\n  ReadArchive \"no_such_archive_zz.rib\"\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EIO);
    cr_expect(strstr(r.err.msg, "t.rib:2:3: ReadArchive: cannot find archive \"no_such_archive_zz.rib\""),
              "%s", r.err.msg);
    run_free(&r);
}

Test(rib_archive, include_loop)
{
    char *dir = tu_tmpdir("rib_loop");
    free(write_tmp(dir, "b.rib", "\nReadArchive \"a.rib\"\n"));
    char *a = write_tmp(dir, "a.rib", "WorldBegin\nReadArchive \"b.rib\"\nWorldEnd\n");
    run r = {0};
    read_file(&r, a);
    cr_expect_lt(r.rc, 0);
    /* b.rib line 2 tries to reopen a.rib, which is still open. */
    cr_expect(strstr(r.err.msg, "b.rib:2:1: ReadArchive: include loop:"), "%s", r.err.msg);
    cr_expect(strstr(r.err.msg, "a.rib -> "), "%s", r.err.msg);
    cr_expect_eq(r.n, 0);
    run_free(&r);
    free(a);
    free(dir);
}

/* Procedural "DelayedReadArchive" (RenderMan for Maya's geometry) reads
 * its archive in place, inside an attribute block of its own: the
 * archive's transform and colour apply to its sphere and not to the
 * polygon after it.  Other procedurals are a warning; a missing name,
 * or an archive that ends blocks it did not open, is an error at the
 * request. */
Test(rib_archive, delayed_read_archive_reads_in_an_attribute_block)
{
    char *dir = tu_tmpdir("rib_dra");
    free(write_tmp(dir, "geo.rib", "Translate 0 0 5\nColor [0 1 0]\nSphere 1 -1 1 360\n"));
    char *a = write_tmp(dir, "a.rib",
                        "WorldBegin\nColor [1 0 0]\n"
                        "Procedural \"DelayedReadArchive\" [\"geo.rib\"] [-1 1 -1 1 4 6]\n"
                        "Procedural \"RunProgram\" [\"prog\" \"\"] [-1 1 -1 1 -1 1]\n"
                        "Polygon \"P\" [0 0 0  1 0 0  1 1 0]\nWorldEnd\n");
    run r = {0};
    read_file(&r, a);
    cr_assert_eq(r.rc, 0, "%s", r.err.msg);
    cr_assert_eq(r.s[0]->nobjects, 2);
    const ry_object *sp = &r.s[0]->objects[0], *pg = &r.s[0]->objects[1];
    cr_expect_eq(sp->kind, RY_GEOM_SPHERE);
    cr_expect_float_eq(sp->attrs.object_to_world.m[3][2], 5, 0);
    cr_expect_float_eq(sp->attrs.color[1], 1, 0);
    cr_expect_float_eq(pg->attrs.object_to_world.m[3][2], 0, 0);
    cr_expect_float_eq(pg->attrs.color[0], 1, 0);
    cr_expect_float_eq(pg->attrs.color[1], 0, 0);
    cr_expect(strstr(r.log, "a.rib:4: warning: Procedural \"RunProgram\" is not supported"), "%s",
              r.log);
    run_free(&r);
    free(a);

    /* an archive that ends the procedural's block is blamed, not a later line */
    free(write_tmp(dir, "end.rib", "AttributeEnd\n"));
    char *e = write_tmp(dir, "e.rib",
                        "WorldBegin\nAttributeBegin\n"
                        "Procedural \"DelayedReadArchive\" [\"end.rib\"] [-1 1 -1 1 -1 1]\n"
                        "AttributeEnd\nWorldEnd\n");
    run c = {0};
    read_file(&c, e);
    cr_expect_lt(c.rc, 0);
    cr_expect(strstr(c.err.msg, "e.rib:3:1: Procedural: the archive \"end.rib\" of this "
                                "DelayedReadArchive ends blocks it did not open"), "%s", c.err.msg);
    run_free(&c);
    free(e);

    run b = {0};
    read_text(&b, "WorldBegin\nProcedural \"DelayedReadArchive\" [] [0 1 0 1 0 1]\nWorldEnd\n");
    cr_expect_lt(b.rc, 0);
    cr_expect(strstr(b.err.msg, "t.rib:2:1: Procedural: \"DelayedReadArchive\" needs the "
                                "archive's name"), "%s", b.err.msg);
    run_free(&b);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
}

Test(rib_archive, archives_read_in_all_are_capped)
{
    /* f0 reads f1 ten times, f1 reads f2 ten times: 10 + 100 reads; f2
     * reading f3 ten times makes 1110, past a cap of 200 */
    char *dir = tu_tmpdir("rib_fan");
    const char *ten = "ReadArchive \"%s\"\n";
    for (int k = 0; k < 3; k++) {
        char name[16], next[16], text[512] = "";
        snprintf(name, sizeof name, "f%d.rib", k);
        snprintf(next, sizeof next, "f%d.rib", k + 1);
        for (int i = 0; i < 10; i++)
            snprintf(text + strlen(text), sizeof text - strlen(text), ten, next);
        free(write_tmp(dir, name, text));
    }
    char *top = write_tmp(dir, "top.rib", "WorldBegin\nReadArchive \"f0.rib\"\nWorldEnd\n");
    free(write_tmp(dir, "f3.rib", "# empty\n"));
    ry_rib_opts o = {0};
    o.max_archive_reads = 2000;
    run r = {0};
    read_any(&r, top, NULL, 0, &o);
    assert_ok(&r);
    run_free(&r);
    o.max_archive_reads = 200;
    read_any(&r, top, NULL, 0, &o);
    cr_expect_eq(r.rc, RY_EINVAL);
    cr_expect(strstr(r.err.msg, "ReadArchive: more than 200 archives read"), "%s", r.err.msg);
    run_free(&r);
    free(top);
    free(dir);
}

Test(rib_archive, a_body_opened_in_an_archive_must_close_in_it)
{
    /* else the archive's ObjectBegin swallows the rest of the file that
     * read it, which then fails far from the cause */
    char *dir = tu_tmpdir("rib_objarch");
    free(write_tmp(dir, "ob.rib", "\nObjectBegin 1\nSphere 1 -1 1 360\n"));
    char *top = write_tmp(dir, "top.rib", "WorldBegin\nReadArchive \"ob.rib\"\n"
                                          "Sphere 2 -2 2 360\nWorldEnd\n");
    run r = {0};
    read_any(&r, top, NULL, 0, NULL);
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "ob.rib:2:1: the body begun here is not closed before the end of"),
              "%s", r.err.msg);
    run_free(&r);
    /* the same at the end of the scene file itself, and at a WorldEnd
     * (which would have drawn nothing of what followed the ObjectBegin) */
    read_text(&r, "WorldBegin\nObjectBegin 1\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:2:1: the body begun here is not closed before the WorldEnd "
                                "at t.rib:3 (no ObjectEnd)"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "ObjectBegin 1\nSphere 1 -1 1 360\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:1:1: the body begun here is not closed before the end of "
                                "t.rib (no ObjectEnd)"), "%s", r.err.msg);
    run_free(&r);
    free(top);
    free(dir);
}

Test(rib, numbers_in_one_request_are_capped)
{
    /* a few hundred kilobytes of gzip can inflate to gigabytes of digits;
     * past the cap (13 here: a triangle's 1 + 3 + 9; 2^27 by default) a
     * request is an error at the number that passes it */
    ry_rib_opts o = {0};
    o.max_request_numbers = 13;
    run r = {0};
    const char *ok = "WorldBegin\nPointsPolygons [3] [0 1 2] \"P\" [0 0 0 1 0 0 0 1 0]\nWorldEnd\n";
    read_any(&r, "t.rib", ok, strlen(ok), &o);
    assert_ok(&r);
    run_free(&r);
    const char *big = "WorldBegin\nPointsPolygons [4] [0 1 2 3]\n"
                      "\"P\" [0 0 0 1 0 0 1 1 0 0 1 0]\nWorldEnd\n";
    read_any(&r, "t.rib", big, strlen(big), &o);
    cr_expect_eq(r.rc, RY_ENOMEM);
    cr_expect(strstr(r.err.msg, "t.rib:3:") && strstr(r.err.msg, "more than 13 numbers in its arrays"), "%s",
              r.err.msg);
    run_free(&r);
    /* strings and separate values are capped too, from the same figure:
     * at 64, 72 strings, 4224 bytes of them, 66 separate values */
    o.max_request_numbers = 64;
    char over[3][6000];
    strcpy(over[0], "Option \"user\" \"string s\" [");
    for (int k = 0; k < 73; k++)
        strcat(over[0], "\"a\" ");
    strcat(over[0], "]\n");
    strcpy(over[1], "Option \"user\" \"string s\" [\"");
    memset(over[1] + strlen(over[1]), 'a', 4300);
    strcpy(over[1] + strlen("Option \"user\" \"string s\" [\"") + 4300, "\"]\n");
    strcpy(over[2], "Attribute");
    for (int k = 0; k < 67; k++)
        strcat(over[2], " \"a\"");
    strcat(over[2], "\n");
    for (int k = 0; k < 3; k++) {
        read_any(&r, "t.rib", over[k], strlen(over[k]), &o);
        cr_expect_eq(r.rc, RY_ENOMEM, "case %d: %s", k, r.err.msg);
        cr_expect(strstr(r.err.msg, "t.rib:1:") && strstr(r.err.msg, "the request is too large"),
                  "case %d: %s", k, r.err.msg);
        run_free(&r);
    }
}

Test(rib_archive, depth_limit_and_relative_names)
{
    char *dir = tu_tmpdir("rib_depth");
    char sub[1400];
    snprintf(sub, sizeof sub, "%s/sub", dir);
    cr_assert_eq(mkdir(sub, 0777), 0);
    /* d0 -> sub/d1 -> (beside it) d2 -> d3: three archives deep. */
    char *d0 = write_tmp(dir, "d0.rib", "WorldBegin\nReadArchive \"sub/d1.rib\"\nWorldEnd\n");
    free(write_tmp(dir, "sub/d1.rib", "ReadArchive \"d2.rib\"\n"));
    free(write_tmp(dir, "sub/d2.rib", "ReadArchive \"d3.rib\"\n"));
    free(write_tmp(dir, "sub/d3.rib", "Sphere 3 -3 3 360\n"));
    ry_rib_opts o = {0};
    o.max_include_depth = 2;
    run r = {0};
    read_any(&r, d0, NULL, 0, &o);
    cr_expect_lt(r.rc, 0);
    cr_expect(strstr(r.err.msg, "d2.rib:1:1: ReadArchive: archives nested deeper than 2"), "%s",
              r.err.msg);
    run_free(&r);
    o.max_include_depth = 3;
    read_any(&r, d0, NULL, 0, &o);
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_expect_float_eq(obj(&r, 0, 0)->u.sphere.radius, 3.0f, 0);
    cr_expect(strstr(obj(&r, 0, 0)->loc.file, "d3.rib"));
    run_free(&r);
    free(d0);
    free(dir);
}

Test(rib_archive, search_path_option)
{
    char *dir = tu_tmpdir("rib_search");
    char lib[1400];
    snprintf(lib, sizeof lib, "%s/lib", dir);
    cr_assert_eq(mkdir(lib, 0777), 0);
    free(write_tmp(dir, "lib/thing.rib", "Sphere 4 -4 4 360\n"));
    free(write_tmp(dir, "lib/other.rib", "Sphere 5 -5 5 360\n"));
    /* "lib" is relative to the directory of main.rib. */
    char *m = write_tmp(dir, "main.rib",
                        "Option \"searchpath\" \"archive\" [\"lib\"]\nWorldBegin\n"
                        "ReadArchive \"thing.rib\"\nReadArchive \"other.rib\"\nWorldEnd\n");
    run r = {0};
    read_file(&r, m);
    assert_ok(&r);
    cr_assert_eq(r.s[0]->nobjects, 2);
    cr_expect_float_eq(obj(&r, 0, 1)->u.sphere.radius, 5.0f, 0);
    run_free(&r);

    /* The caller's archive path is searched too. */
    char *m2 = write_tmp(dir, "main2.rib", "WorldBegin\nReadArchive \"thing.rib\"\nWorldEnd\n");
    ry_rib_opts o = {0};
    o.archive_path = lib;
    read_any(&r, m2, NULL, 0, &o);
    assert_ok(&r);
    cr_expect_float_eq(obj(&r, 0, 0)->u.sphere.radius, 4.0f, 0);
    run_free(&r);
    free(m);
    free(m2);
    free(dir);
}

Test(rib_archive, obj_archive)
{
    /* A ReadArchive of an OBJ is a Catmull-Clark mesh with the attributes
     * and transform of that place: tritest.obj has 17 faces, 25 points. */
    run r = {0};
    char text[512];
    snprintf(text, sizeof text,
             "WorldBegin\nAttributeBegin\nSurface \"ptextest\"\nTranslate 1 2 3\n"
             "ReadArchive \"%s\"\nAttributeEnd\nWorldEnd\n",
             tu_shared("ptex-legacy/nonquad/tritest.obj"));
    read_text(&r, text);
    assert_ok(&r);
    cr_assert_eq(r.s[0]->nobjects, 1);
    const ry_object *o = obj(&r, 0, 0);
    cr_expect_eq(o->kind, RY_GEOM_MESH);
    cr_expect_eq(o->u.mesh.scheme, RY_SCHEME_CATMARK);
    cr_expect_eq(o->u.mesh.nfaces, 17);
    cr_expect_eq(o->u.mesh.npoints, 25);
    cr_expect_str_eq(o->attrs.surface.name, "ptextest");
    assert_translation(&o->attrs.object_to_world, 1, 2, 3);
    cr_expect_eq(o->loc.line, 5);
    run_free(&r);

    /* The extension is matched in any case. */
    char *dir = tu_tmpdir("rib_obj");
    char *q = write_tmp(dir, "quad.OBJ", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    char *m = write_tmp(dir, "m.rib", "WorldBegin\nReadArchive \"quad.OBJ\"\nWorldEnd\n");
    read_file(&r, m);
    assert_ok(&r);
    cr_expect_eq(mesh(&r, 0)->nfaces, 1);
    cr_expect_eq(mesh(&r, 0)->nindices, 4);
    run_free(&r);
    free(q);
    free(m);
    free(dir);
}

/* ====================================================== frames, blocks */

Test(rib_frames, several_frames_restore_options)
{
    const char *text = "Display \"out.exr\" \"openexr\" \"rgba\"\nFormat 200 100 1\n"
                       "FrameBegin 1\nFormat 50 50 1\nColor 1 0 0\nWorldBegin\nSphere 1 -1 1 360\n"
                       "WorldEnd\nFrameEnd\n"
                       "FrameBegin 2\nWorldBegin\nSphere 1 -1 1 360\nWorldEnd\nFrameEnd\n"
                       "FrameBegin 3\nWorldBegin\nWorldEnd\nFrameEnd\n";
    run r = {0};
    read_text(&r, text);
    assert_ok(&r);
    cr_assert_eq(r.n, 3);
    cr_expect_eq(r.s[0]->opt.frame, 1);
    cr_expect_eq(r.s[0]->opt.xres, 50);
    cr_expect_eq(r.s[1]->opt.frame, 2);
    cr_expect_eq(r.s[1]->opt.xres, 200); /* frame 1's Format ended with it */
    cr_expect_str_eq(r.s[1]->opt.displays[0].name, "out.exr");
    cr_expect_float_eq(r.s[0]->objects[0].attrs.color[1], 0.0f, 0);
    cr_expect_float_eq(r.s[1]->objects[0].attrs.color[1], 1.0f, 0); /* attributes too */
    run_free(&r);

    ry_rib_opts o = {0};
    o.frame_first = o.frame_last = 2;
    read_any(&r, "t.rib", text, strlen(text), &o);
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_expect_eq(r.s[0]->opt.frame, 2);
    cr_expect_eq(r.s[0]->nobjects, 1);
    run_free(&r);

    /* frames_set: the range as given, so 0 0 is frame 0 only (a world
     * outside any FrameBegin), not every frame */
    const char *with0 = "WorldBegin\nSphere 1 -1 1 360\nWorldEnd\n"
                        "FrameBegin 2\nWorldBegin\nWorldEnd\nFrameEnd\n";
    ry_rib_opts z = {0};
    z.frames_set = 1;
    read_any(&r, "t.rib", with0, strlen(with0), &z);
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_expect_eq(r.s[0]->opt.frame, 0);
    run_free(&r);

    /* The callback stops reading; its value comes back. */
    r.stop_after = 1;
    r.stop_value = 7;
    read_text(&r, text);
    cr_expect_eq(r.rc, 7);
    cr_expect_eq(r.n, 1);
    run_free(&r);
}

Test(rib_frames, block_errors)
{
    struct { const char *text, *what; } cases[] = {
        {"WorldBegin\nAttributeBegin\nTransformEnd\n",
         "t.rib:3:1: expected AttributeEnd (for the AttributeBegin at t.rib:2), got TransformEnd"},
        {"AttributeEnd\n", "t.rib:1:1: AttributeEnd without a matching AttributeBegin"},
        {"WorldBegin\nSphere 1 -1 1 360\n", "expected WorldEnd (for the WorldBegin at t.rib:1), got end of file"},
        {"WorldBegin\nFrameBegin 1\n", "FrameBegin inside WorldBegin"},
        {"FrameBegin 1\nWorldBegin\nFrameEnd\n", "expected WorldEnd"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        run r = {0};
        read_text(&r, cases[k].text);
        cr_expect_eq(r.rc, RY_EPARSE, "%zu", k);
        cr_expect(strstr(r.err.msg, cases[k].what), "%zu: %s", k, r.err.msg);
        run_free(&r);
    }
    /* A forgotten AttributeEnd is closed by WorldEnd, with a warning. */
    run r = {0};
    read_text(&r, "WorldBegin\nAttributeBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.n, 1);
    cr_expect(strstr(r.log, "WorldEnd closes the AttributeBegin from t.rib:2"), "%s", r.log);
    run_free(&r);
    /* Thousands left open (a generator's bug): one line, not thousands,
     * naming how many and where the innermost and outermost began. */
    size_t n = 5000, len = strlen("AttributeBegin\n");
    char *text = malloc(n * len + 64);
    char *p = text + sprintf(text, "WorldBegin\n");
    for (size_t k = 0; k < n; k++)
        p += sprintf(p, "AttributeBegin\n");
    sprintf(p, "WorldEnd\n");
    read_text(&r, text);
    assert_ok(&r);
    cr_expect_eq(r.warnings, 1, "%d warnings", r.warnings);
    cr_expect(strstr(r.log, "t.rib:5002: warning: WorldEnd closes 5000 blocks left open: the "
                            "innermost the AttributeBegin from t.rib:5001, the outermost the "
                            "AttributeBegin from t.rib:2"),
              "%.300s", r.log);
    run_free(&r);
    free(text);
}

/* Eye splits cost about 2^(n/2) pieces near the eye plane: more than
 * RY_MAX_EYESPLITS would make a frame that never ends, so the option is
 * capped, with a warning at its line; values up to the cap are kept. */
Test(rib_req, eyesplits_are_capped)
{
    run r = {0};
    read_text(&r, "\nOption \"limits\" \"eyesplits\" [100]\nWorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_expect_eq(r.s[0]->opt.eyesplits, RY_MAX_EYESPLITS);
    cr_expect(strstr(r.log, "t.rib:2: warning: eyesplits 100 is more than 32; using 32"), "%s",
              r.log);
    run_free(&r);
    read_text(&r, "Option \"limits\" \"eyesplits\" [32]\nWorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.s[0]->opt.eyesplits, 32);
    cr_expect_eq(r.warnings, 0, "%s", r.log);
    run_free(&r);
}

/* Values that cannot mean what they say are warnings at their line and
 * leave the state as it was: a Quantize with a negative one or an empty
 * range (every pixel would come out the same), a camera visibility that
 * is not one number. */
Test(rib_req, unusable_quantize_and_visibility_are_said_and_ignored)
{
    run r = {0};
    read_text(&r, "Quantize \"rgba\" 255 0 255 0\nQuantize \"rgba\" -1 0 255 0\n"
                  "Quantize \"rgba\" 255 255 0 0\nWorldBegin\n"
                  "Attribute \"visibility\" \"int camera\" [0 1]\nSphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    const ry_options *o = &r.s[0]->opt;
    cr_expect(o->quant_color.one == 255 && o->quant_color.min == 0 && o->quant_color.max == 255 &&
                  o->quant_color.dither == 0, "the first, usable Quantize is kept");
    cr_expect(strstr(r.log, "t.rib:2: warning: Quantize \"rgba\" -1 0 255 0 is not a usable"), "%s",
              r.log);
    cr_expect_eq(obj(&r, 0, 0)->attrs.camera_hidden, 0);
    cr_expect(strstr(r.log, "t.rib:5: warning: Attribute \"visibility\" \"camera\" wants one "
                            "integer"), "%s", r.log);
    run_free(&r);
}

/* Camera values a renderer cannot honour: a resolution beyond --res's
 * limits is an error at its place; samples outside 1-64, a non-positive
 * pixel aspect and an unknown pixel filter are replaced, each with one
 * warning at its line. */
Test(rib_req, out_of_range_camera_values)
{
    run r = {0};
    read_text(&r, "\n\nFormat 1000000 1000000 1\nWorldBegin\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EINVAL);
    cr_expect(strstr(r.err.msg, "t.rib:3:1:") && strstr(r.err.msg, "out of range"), "%s",
              r.err.msg);
    run_free(&r);
    read_text(&r, "\nPixelFilter \"box\" 100 1\nWorldBegin\nWorldEnd\n");
    cr_expect_eq(r.rc, RY_EINVAL);
    cr_expect(strstr(r.err.msg, "t.rib:2:1:") && strstr(r.err.msg, "(0, 64]"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "Format 64 48 0\nPixelSamples 0 100000\nPixelFilter \"nosuch\" 3 3\n"
                  "WorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.warnings, 3, "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:1: warning: pixel aspect ratio 0 is not positive; using 1"),
              "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:2: warning: PixelSamples 0 100000 is outside 1 to 64 per "
                            "axis; using 1 64"),
              "%s", r.log);
    cr_expect(strstr(r.log, "t.rib:3: warning: unknown PixelFilter \"nosuch\"; using gaussian 2 2"),
              "%s", r.log);
    const ry_options *o = &r.s[0]->opt;
    cr_expect(o->pixel_aspect == 1 && o->xsamples == 1 && o->ysamples == 64);
    cr_expect_str_eq(o->pixel_filter, "gaussian");
    cr_expect(o->filter_width[0] == 2 && o->filter_width[1] == 2);
    run_free(&r);
    /* in range: no warning (-1 is RI's "the default aspect") */
    read_text(&r, "Format 64 48 -1\nPixelSamples 64 1\nPixelFilter \"box\" 1 1\n"
                  "WorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.warnings, 0, "%s", r.log);
    run_free(&r);
}

Test(rib_frames, conditionals)
{
    run r = {0};
    read_text(&r, "Option \"user\" \"string pass\" [\"beauty\"] \"float level\" [2]\n"
                  "FrameBegin 4\n"
                  "IfBegin \"$user:pass == 'shadow'\"\n  Format 1 1 1\n"
                  "ElseIf \"$user:level >= 2 && $Frame == 4\"\n  Format 2 2 1\n"
                  "  IfBegin \"!defined(user:nothing)\"\n    PixelSamples 7 7\n  IfEnd\n"
                  "Else\n  Format 3 3 1\n  ReadArchive \"missing.rib\"\nIfEnd\n"
                  "IfBegin \"$user:pass =~ 'bea.*'\"\n  Exposure 2 1\nIfEnd\n"
                  "IfBegin \"1 == 0\"\n  IfBegin \"1\"\n    Exposure 5 1\n  Else\n    Exposure 6 1\n"
                  "  IfEnd\nElse\n  Clipping 1 2\nIfEnd\n"
                  "WorldBegin\nWorldEnd\nFrameEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    const ry_options *o = &r.s[0]->opt;
    cr_expect_eq(o->xres, 2);
    cr_expect_eq(o->xsamples, 7);
    cr_expect_float_eq(o->exposure_gain, 2.0f, 0);
    cr_expect_float_eq(o->near_clip, 1.0f, 0); /* the nested If of a false branch ran nothing */
    run_free(&r);

    read_text(&r, "IfBegin \"1 == \"\nIfEnd\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:1:9: IfBegin: cannot evaluate"), "%s", r.err.msg);
    run_free(&r);
    read_text(&r, "Else\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    run_free(&r);

    /* counted repetition the regex compiler would unroll past 500 pieces is
     * refused before it compiles (glibc took gigabytes and minutes on the
     * first, crashed on the second, and a {0} or empty groups must not
     * hide the cost); within it, as usual */
    static const char *const costly[] = {"(a{100}){200}", "((){255}){255}", "((^){255}){255}",
                                         "((a{255}){255}){255}{0}", "((a?)*){9999}"};
    for (int k = 0; k < 5; k++) {
        char text[128];
        snprintf(text, sizeof text, "IfBegin \"'aaa' =~ '%s'\"\nIfEnd\n", costly[k]);
        read_text(&r, text);
        cr_expect_eq(r.rc, RY_EPARSE, "%s", costly[k]);
        cr_expect(strstr(r.err.msg, "regular expression too large"), "%s: %s", costly[k],
                  r.err.msg);
        run_free(&r);
    }
    read_text(&r, "IfBegin \"'xaab' =~ '^x(a{1,3}|[bc]){2}b$'\"\n  Exposure 3 1\nIfEnd\n"
                  "WorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.n, 1);
    cr_expect_float_eq(r.s[0]->opt.exposure_gain, 3.0f, 0);
    run_free(&r);
}

Test(rib_frames, motion_blocks_use_the_first_sample)
{
    run r = {0};
    read_text(&r, "WorldBegin\nMotionBegin [0 1]\nTranslate 1 0 0\nTranslate 2 0 0\nMotionEnd\n"
                  "ObjectBegin 1\nSphere 9 -9 9 360\nObjectEnd\n"
                  "Sphere 1 -1 1 360\nWorldEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.s[0]->nobjects, 1); /* the ObjectBegin body is a definition, not drawn */
    assert_translation(&obj(&r, 0, 0)->attrs.object_to_world, 1, 0, 0);
    cr_expect(strstr(r.log, "motion blur is not supported"), "%s", r.log);
    run_free(&r);
}

/* ObjectBegin records geometry with its transform relative to the
 * definition; each ObjectInstance adds a copy with the attributes current
 * at the instance and the definition's transform followed by the CTM.
 * Handles are numbers or strings; a definition made before WorldBegin
 * serves every later world; defining a handle again replaces its body. */
Test(rib_req, object_instances)
{
    run r = {0};
    read_text(&r, "ObjectBegin 7\nTranslate 0 0 3\nSphere 1 -1 1 360\nObjectEnd\n"
                  "FrameBegin 1\nWorldBegin\n"
                  "ObjectBegin \"pair\"\nSphere 1 -1 1 360\nTranslate 10 0 0\n"
                  "PointsPolygons [3] [0 1 2] \"P\" [0 0 0 1 0 0 0 1 0] \"Cs\" [1 0 0 0 1 0 0 0 1]\n"
                  "ObjectEnd\n"
                  "Color [0 1 0]\nTranslate 1 0 0\nObjectInstance 7\n"
                  "AttributeBegin\nColor [0 0 1]\nTranslate 0 2 0\nObjectInstance \"pair\"\n"
                  "ObjectInstance \"pair\"\nAttributeEnd\n"
                  "Sphere 5 -5 5 360\nObjectInstance 99\nWorldEnd\nFrameEnd\n"
                  "FrameBegin 2\nWorldBegin\nObjectInstance 7\n"
                  "ObjectBegin 7\nSphere 2 -2 2 360\nObjectEnd\nObjectInstance 7\nWorldEnd\nFrameEnd\n");
    assert_ok(&r);
    cr_assert_eq(r.n, 2);
    /* frame 1: instance 7, the pair twice, the plain sphere */
    cr_assert_eq(r.s[0]->nobjects, 6);
    const ry_object *o = obj(&r, 0, 0);
    cr_expect_eq(o->kind, RY_GEOM_SPHERE);
    cr_expect_float_eq(o->u.sphere.radius, 1, 0);
    assert_translation(&o->attrs.object_to_world, 1, 0, 3); /* its own, then the CTM's */
    cr_expect_float_eq(o->attrs.color[1], 1, 0);
    for (int k = 1; k <= 3; k += 2) {
        const ry_object *s = obj(&r, 0, k), *m = obj(&r, 0, k + 1);
        cr_expect_eq(s->kind, RY_GEOM_SPHERE);
        assert_translation(&s->attrs.object_to_world, 1, 2, 0);
        cr_expect_float_eq(s->attrs.color[2], 1, 0, "the instance's colour");
        cr_assert_eq(m->kind, RY_GEOM_MESH);
        assert_translation(&m->attrs.object_to_world, 11, 2, 0);
        cr_expect_eq(m->u.mesh.nfaces, 1);
        cr_expect(must_find(&m->u.mesh.prims, "Cs")->count == 9, "primitive variables copied");
    }
    cr_expect(obj(&r, 0, 2)->u.mesh.P != obj(&r, 0, 4)->u.mesh.P, "each instance owns its mesh");
    cr_expect_float_eq(obj(&r, 0, 5)->u.sphere.radius, 5, 0);
    cr_expect(strstr(r.log, "t.rib:22: warning: ObjectInstance \"99\": no object of that name is "
                            "defined; ignored"), "%s", r.log);
    /* frame 2: the first definition of 7, then its replacement */
    cr_assert_eq(r.s[1]->nobjects, 2);
    cr_expect_float_eq(obj(&r, 1, 0)->u.sphere.radius, 1, 0);
    cr_expect_float_eq(obj(&r, 1, 1)->u.sphere.radius, 2, 0);
    cr_expect_eq(r.warnings, 1, "%s", r.log);
    run_free(&r);
    /* definitions do not nest */
    read_text(&r, "WorldBegin\nObjectBegin 1\nObjectBegin 2\n");
    cr_expect_eq(r.rc, RY_EPARSE);
    cr_expect(strstr(r.err.msg, "t.rib:3:1: ObjectBegin inside the definition of \"1\""), "%s",
              r.err.msg);
    run_free(&r);
}

/* ================================================== fuzzer findings */

Test(rib_fuzz, empty_array_before_any_number)
{
    /* Found by fuzz_rib: an empty array as the first value of a request
     * used to build a view from a NULL number buffer. */
    run r = {0};
    read_text(&r, "Hider \"hidden\" \"jitter\" [ ] \"depthfilter\" \"max\"\nWorldBegin\nWorldEnd\n");
    assert_ok(&r);
    cr_expect_eq(r.s[0]->opt.jitter, 1); /* the empty value is dropped */
    cr_expect_eq(r.s[0]->opt.depthfilter, RY_DEPTH_MAX);
    cr_expect(strstr(r.log, "\"jitter\" has no values"), "%s", r.log);
    run_free(&r);
}

Test(rib_fuzz, archives_can_be_forbidden)
{
    ry_rib_opts o = {0};
    o.forbid_archives = 1;
    const char *text = "WorldBegin\nReadArchive \"/etc/passwd\"\nWorldEnd\n";
    run r = {0};
    read_any(&r, "t.rib", text, strlen(text), &o);
    cr_expect_eq(r.rc, RY_EINVAL);
    cr_expect(strstr(r.err.msg, "t.rib:2:1: ReadArchive: archives are not allowed"), "%s", r.err.msg);
    run_free(&r);
}
