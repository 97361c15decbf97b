/* main.c: the reyes command line.
 *
 * Parses the options into a ry_render_opts, reads each scene file (RIB, or
 * an OBJ mesh rendered with a framing camera), renders every frame it
 * hands over and writes its displays.  Exit status: 0 on success (warnings
 * allowed), 1 on any error, 2 on a usage error. */
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "bake.h"
#include "imgout.h"
#include "log.h"
#include "obj.h"
#include "ptex.h"
#include "render.h"
#include "rib.h"
#include "scene.h"
#include "shade.h"
#include "stats.h"

static const char usage_text[] =
    "usage: reyes render [options] FILE.rib|FILE.obj ...\n"
    "       reyes bake MESH.obj|SCENE.rib -o OUT.ptx [options]   (reyes bake --help)\n"
    "       reyes --help | --version\n";

static const char help_text[] =
    "NAME\n"
    "    reyes - a REYES micropolygon renderer with Ptex per-face textures\n"
    "\n"
    "SYNOPSIS\n"
    "    reyes render [options] FILE.rib|FILE.obj ...\n"
    "    reyes bake MESH.obj|SCENE.rib -o OUT.ptx [options]\n"
    "\n"
    "DESCRIPTION\n"
    "    Renders every frame (WorldBegin/WorldEnd block) of each RIB file, in\n"
    "    order, to the images its Display requests name.  RIB may be gzip-\n"
    "    compressed.  An OBJ file is rendered as a Catmull-Clark subdivision\n"
    "    surface (with OpenSubdiv's t tags: crease, corner, hole and\n"
    "    interpolateboundary, edge-only without one, as OpenSubdiv's\n"
    "    regression shapes take it) with a camera that\n"
    "    frames it, a distant and an ambient light,\n"
    "    and the plastic shader (a quick look at a mesh); its image goes to -o\n"
    "    or to NAME.png in the working directory (dir/NAME.obj: NAME.png).\n"
    "\n"
    "    Surfaces are split and diced into grids of micropolygons whose\n"
    "    parameter lines are each Ptex face's own (u, v), shaded by C shaders,\n"
    "    and sampled with jittered stratified samples and a pixel filter.  The\n"
    "    image does not depend on the number of threads.\n"
    "\n"
    "OPTIONS\n"
    "    -o, --output FILE     write the primary display to FILE instead of the\n"
    "                          name in the RIB; '#' runs become the frame number\n"
    "                          (out.####.exr -> out.0001.exr)\n"
    "    --res WxH             image size, replacing Format\n"
    "    --crop X0 X1 Y0 Y1    crop window in [0,1] (as RIB CropWindow); the\n"
    "                          image holds just those pixels, with its origin\n"
    "    --frames A[-B]        render only frames A..B (FrameBegin numbers)\n"
    "    --threads N           worker threads (default: all cores)\n"
    "    --samples N           N x N pixel samples, replacing PixelSamples\n"
    "    --shading-rate R      micropolygon area in pixels, replacing ShadingRate\n"
    "    --bucket WxH          bucket size in pixels (default 16x16)\n"
    "    --shader-path P       directories searched first for NAME.so shaders\n"
    "                          (see SHADERS)\n"
    "    --texture-path P      directories searched first for texture files\n"
    "    --texture-memory MB   texture cache size (default: Option \"limits\"\n"
    "                          \"texturememory\", else 256 MB)\n"
    "    --progress            show progress (a bar on a terminal, 'R90000 NN%'\n"
    "                          lines otherwise)\n"
    "    --stats               print render statistics after each frame\n"
    "    --stats-json FILE     write statistics as JSON ('#' = frame number)\n"
    "    --strict              a texture that cannot be opened or is damaged, or\n"
    "                          a shader that cannot be found or initialised, is\n"
    "                          an error that stops the frame (no image, exit 1)\n"
    "                          instead of a warning (see TEXTURES); so is a\n"
    "                          request no RIB has (a misspelt name), which stops\n"
    "                          the file there.  Requests this renderer knows but\n"
    "                          does not implement stay warnings.\n"
    "    --no-jitter           sample at stratum centres (debugging)\n"
    "    --no-occlusion        hide every grid, even those wholly behind nearer\n"
    "                          opaque surfaces (same image, slower; debugging)\n"
    "    -q, --quiet           errors only\n"
    "    -v, --verbose         a line for each file, frame (time, counts) and\n"
    "                          loaded shader, and the texture cache's counters;\n"
    "                          -v -v: also the --stats summary of each frame\n"
    "    -h, --help            this text\n"
    "    --version             version\n"
    "\n"
    "RIB\n"
    "    The reader takes the requests a Maya or Houdini RIB export uses for\n"
    "    subdivision surfaces: options, transforms, attributes, lights and\n"
    "    shaders, SubdivisionMesh (catmull-clark, loop; creases, corners,\n"
    "    holes, interpolateboundary), Polygon, GeneralPolygon, PointsPolygons,\n"
    "    PointsGeneralPolygons, the quadrics (Sphere, Cylinder, Cone, Disk,\n"
    "    Paraboloid, Hyperboloid, Torus), ObjectBegin and ObjectInstance,\n"
    "    ReadArchive (an archive named *.obj is loaded as a mesh) and\n"
    "    Procedural \"DelayedReadArchive\" (read in place, in an attribute\n"
    "    block of its own).  Polygons with holes are cut into triangles;\n"
    "    other faces keep the n-gon Ptex subfaces Ptex numbers them by (so a\n"
    "    concave one folds, with a warning).\n"
    "    A mesh's primitive variables \"Cs\", \"Os\" (color), \"s\", \"t\" and\n"
    "    \"st\" (float, float[2]) reach shaders in every class: constant,\n"
    "    uniform, varying, facevarying and facevertex (bilinear over the face,\n"
    "    linear over a Loop triangle), vertex (by the subdivision rules); so\n"
    "    does \"N\" on polygons (a subdivision surface keeps its limit normal).\n"
    "    On a quadric they take 1 value (constant, uniform) or 4, at its\n"
    "    (u, v) corners (0,0) (1,0) (0,1) (1,1), bilinear between them.\n"
    "    A variable of any other name sets the object's shader parameter of\n"
    "    that name when it has one value for the object (constant, or\n"
    "    uniform on one face): \"constant string mapname\" gives each mesh\n"
    "    its own Ptex file under one Surface request.  Others are ignored,\n"
    "    with a warning.\n"
    "    Requests and options it does not implement are reported once each as\n"
    "    warnings and rendering goes on; syntax errors stop with\n"
    "    file:line:column.\n"
    "\n"
    "SHADERS\n"
    "    Built in: constant, matte, plastic, metal, defaultsurface; the\n"
    "    lights ambientlight, distantlight, pointlight, spotlight; sinedisp;\n"
    "    ptexcolor and ptexdisp (Ptex colour and displacement); showfaces,\n"
    "    showuv, showtexels, showlevel (diagnostics).  Any other NAME is\n"
    "    NAME.so (shaders/shader.h says how to write one), looked for in\n"
    "    --shader-path, then Option \"searchpath\" \"shader\", then this\n"
    "    build's shader directory (ptextest, test and uv, which the legacy\n"
    "    Ptex scenes use, and stripes); a NAME.so found there comes before\n"
    "    a built-in of that name.\n"
    "\n"
    "TEXTURES\n"
    "    A Ptex file named by a relative path is looked for in each\n"
    "    directory of --texture-path, then of Option \"searchpath\"\n"
    "    \"texture\", then beside the scene file whose Surface or\n"
    "    Displacement names it (as archives are found beside the file that\n"
    "    reads them), then in the working directory; then by its file name\n"
    "    alone in each of those but the last (with a warning).  A\n"
    "    texture that cannot be opened (missing, not Ptex, damaged header) is\n"
    "    a warning, once per file: its lookups give the shader's\n"
    "    \"missingcolor\" (magenta for the ptex shaders) and the render goes\n"
    "    on, so the frame shows where.  A face whose data is damaged reads\n"
    "    as zeros, with one warning.  The exit status stays 0, so read the\n"
    "    warnings before trusting such a frame (-q hides them), or render\n"
    "    with --strict: each of these, a texture with fewer faces or\n"
    "    channels than the mesh's lookups need, and an unknown shader (else the\n"
    "    default surface, with a warning), then stops the frame with an\n"
    "    error naming the file and the request's place, writes no image for\n"
    "    it and makes the exit status 1.\n"
    "\n"
    "IMAGES\n"
    "    Each Display is written when its frame is done, to a file in NAME's\n"
    "    directory that has no name until it is complete (O_TMPFILE; where\n"
    "    the file system has none, NAME.tmp-PID-THREAD.EXT), then put in\n"
    "    place: no image is ever half-written, and a render killed while it\n"
    "    writes, even by SIGKILL, leaves nothing of that image.  A\n"
    "    NAME that is a symbolic link is written where it points; one that\n"
    "    is a device or FIFO is refused before the frame renders.\n"
    "    Every Display is a file: a type other than \"file\", \"tiff\",\n"
    "    \"openexr\" or \"png\" (a viewer such as \"it\" or \"framebuffer\")\n"
    "    is written as one too, with a warning.  The name's extension (.exr,\n"
    "    .tif, .tiff, .png, .jpg, .jpeg) decides the format, so -o out.png\n"
    "    writes PNG whatever the type; in a RIB, a type naming another format\n"
    "    is a warning.  Other names take the type's format, TIFF for \"file\".\n"
    "    OpenEXR (.exr, type \"openexr\"): float, or half with \"string\n"
    "    exrpixeltype\" [\"half\"]; \"string compression\" none, rle, zips,\n"
    "    zip (the default), piz, pxr24, b44 or b44a, checked before the\n"
    "    frame renders; render statistics as reyes:* header attributes.\n"
    "    Imager \"background\" shows through what alpha leaves uncovered\n"
    "    (colour + (1 - alpha) background, before Exposure).\n"
    "    PNG, TIFF and JPEG go through OpenImageIO, quantized per Quantize\n"
    "    with dither, or per the Display's own \"quantize\" [zero one min\n"
    "    max] and \"dither\" [d] (RenderMan for Maya writes these);\n"
    "    \"compression\" is passed to OpenImageIO as is.  PNG holds\n"
    "    colour divided by alpha, as its specification says.\n"
    "    A Display's mode is rgba, or any of r g b a z, \"Ci\" (the colour),\n"
    "    a variable (N, Ng, P, dPdu, dPdv, u, v, s, t, st, faceid, Cs, Os,\n"
    "    Oi) or a shader output (\"color diffuse\", \"float mask\"), and may\n"
    "    list several, separated by commas: \"Ci,a,N\" writes seven channels.\n"
    "    A variable is the nearest surface's at each sample, filtered like\n"
    "    the colour but not composited (Oi of a glass over a wall is the\n"
    "    glass's; faceid is the nearest sample's, unfiltered, and -1 where\n"
    "    no surface is).\n"
    "\n"
    "BAKE\n"
    "    reyes bake writes a procedural Ptex texture (checker, checker3d,\n"
    "    noise, uv, faces, constant) whose faces and adjacency are the Ptex\n"
    "    faces of a mesh as this renderer subdivides it; reyes bake --help\n"
    "    lists its options.\n"
    "\n"
    "ENVIRONMENT\n"
    "    REYES_PLUGIN_DIR   where to look first for reyes_oiio.so, the\n"
    "                       OpenImageIO shim that writes PNG, TIFF and JPEG\n"
    "                       (then the build's lib directory, then ../lib\n"
    "                       beside the executable)\n"
    "    REYES_NO_PRELOAD   when set and not 0, the shim is loaded when the\n"
    "                       first such image is written, not while the frame\n"
    "                       renders (for profilers that cannot follow it)\n"
    "\n"
    "EXIT STATUS\n"
    "    0 success (warnings may have been printed), 1 an error, 2 bad usage.\n"
    "    A failed render never leaves an image that looks complete; the\n"
    "    frames a file finished before a later error in it are kept, each\n"
    "    whole, and the status is still 1.  A scene file that renders no\n"
    "    frame at all is an error (with --frames, only a warning: one file\n"
    "    of a shot may hold none of the frames asked for).\n"
    "\n"
    "EXAMPLES\n"
    "    (from the project root the program is bin/reyes)\n"
    "    reyes render scenes/default/default.rib\n"
    "    reyes render --threads 1 --samples 4 -o test.exr shot.rib\n"
    "    reyes render --frames 10-20 -o shot.####.exr shot.rib\n";

typedef struct cli {
    ry_render_opts ro;
    ry_rib_opts rib;
    const char *stats_json;
    int print_stats;
    ry_verbosity verbosity;
} cli;

typedef struct run {
    cli *c;
    ry_render_env env;
    int failed;
    int frames;
    const char *file;
    double t_mark;   /* when reading of the current frame started */
    char **prev;     /* the files the previous frame's Displays wrote */
    int nprev;
} run;

static int parse_int(const char *s, int lo, int hi, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        return -1;
    *out = (int)v;
    return 0;
}

static int parse_float(const char *s, float *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return -1;
    *out = (float)v;
    return 0;
}

/* pattern with each run of '#' replaced by the frame number, zero-padded
 * to the run's length (out.####.exr -> out.0001.exr). */
static void frame_name(const char *pattern, int frame, char *out, size_t n)
{
    size_t len = 0;
    out[0] = 0;
    for (const char *p = pattern; *p && len < n;) {
        int w = 0;
        while (p[w] == '#')
            w++;
        int k = w ? snprintf(out + len, n - len, "%0*d", w, frame)
                  : snprintf(out + len, n - len, "%c", *p);
        len += k > 0 ? (size_t)k : 0;
        p += w ? w : 1;
    }
}

static void texture_warning(void *ud, const char *msg)
{
    ry_log_warn((ry_log *)ud, NULL, 0, 0, "%s", msg);
}

/* The texture cache is made at the first frame, sized by the command line
 * or by that frame's Option "limits" "texturememory", and shared by every
 * later frame so textures stay loaded across a sequence. */
static int ensure_textures(run *r, const ry_scene *scene)
{
    if (r->env.textures)
        return 0;
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_bytes = r->c->ro.texture_memory ? r->c->ro.texture_memory : scene->opt.texture_memory;
    o.max_open_files = 100;
    o.premultiply = 1;
    o.warn = texture_warning;
    o.warn_ud = r->env.log;
    ptx_err e;
    if (ptx_cache_new(&o, &r->env.textures, &e) != 0) {
        ry_log_error(r->env.log, NULL, 0, 0, "%s", e.msg);
        return -1;
    }
    return 0;
}

static void texture_json(ptx_cache *c, char *buf, size_t n)
{
    ptx_cache_stats s;
    ptx_cache_stats_get(c, &s);
    snprintf(buf, n, "{\"files_opened\": %llu, \"files_reopened\": %llu, \"read_calls\": %llu, "
             "\"bytes_read\": %llu, \"blocks_inflated\": %llu, \"hits\": %llu, \"misses\": %llu, "
             "\"evictions\": %llu, \"resident_bytes\": %llu, \"peak_bytes\": %llu}",
             (unsigned long long)s.files_opened, (unsigned long long)s.files_reopened,
             (unsigned long long)s.read_calls, (unsigned long long)s.bytes_read,
             (unsigned long long)s.blocks_inflated, (unsigned long long)s.hits,
             (unsigned long long)s.misses, (unsigned long long)s.evictions,
             (unsigned long long)s.resident_bytes, (unsigned long long)s.peak_bytes);
}

/* -v: the texture cache so far (it is shared by every frame of the run). */
static void verbose_textures(run *r)
{
    if (ry_log_level(r->env.log) < RY_VERBOSE || !r->env.textures)
        return;
    ptx_cache_stats s;
    ptx_cache_stats_get(r->env.textures, &s);
    if (s.files_opened == 0)
        return;
    ry_log_verbose(r->env.log, "textures so far: %llu file%s opened (%llu reopened), %.1f MB "
                   "read, %llu hits, %llu misses, %llu evictions, %.1f MB at most resident",
                   (unsigned long long)s.files_opened, s.files_opened == 1 ? "" : "s",
                   (unsigned long long)s.files_reopened, s.bytes_read / 1048576.0,
                   (unsigned long long)s.hits, (unsigned long long)s.misses,
                   (unsigned long long)s.evictions, s.peak_bytes / 1048576.0);
}

/* A Display file the previous frame wrote too (a RIB that names one file
 * in every frame, or a "+" display beside -o out.####.exr): that image is
 * lost.  Said once a name; -o's own file is said by on_frame.  Only the
 * previous frame is compared, which is the way such names repeat. */
static void warn_rewritten(run *r, const ry_scene *scene, const char *output)
{
    const ry_options *o = &scene->opt;
    char **now = calloc((size_t)o->ndisplays + 1, sizeof *now);
    int n = 0;
    for (int d = 0; now && d < o->ndisplays; d++) {
        const ry_display *disp = &o->displays[d];
        const char *name = d == 0 && output ? output : disp->name;
        if (!name || !*name)
            continue;
        int again = 0;
        for (int k = 0; k < r->nprev && !again; k++)
            again = !strcmp(r->prev[k], name);
        if (again && !(d == 0 && output)) {
            char key[4200];
            snprintf(key, sizeof key, "rewrite:%s", name);
            ry_log_warn_once(r->env.log, key, disp->loc.file, disp->loc.line, 0,
                             "Display \"%s\": the frame before wrote this file too; each frame "
                             "replaces the last one's image (give each frame its own name)",
                             name);
        }
        if ((now[n] = strdup(name)))
            n++;
    }
    for (int k = 0; k < r->nprev; k++)
        free(r->prev[k]);
    free(r->prev);
    r->prev = now;
    r->nprev = n;
}

/* A search-path directory that is not there is most likely a typo that
 * would otherwise show only as a texture or shader not found. */
static void warn_missing_dirs(ry_log *log, const char *option, const char *path)
{
    for (const char *d = path; d && *d;) {
        const char *e = strchr(d, ':');
        size_t n = e ? (size_t)(e - d) : strlen(d);
        char dir[4096];
        struct stat st;
        if (n > 0 && n < sizeof dir) {
            memcpy(dir, d, n);
            dir[n] = 0;
            if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
                ry_log_warn(log, NULL, 0, 0, "%s: %s is not a directory", option, dir);
        }
        if (!e)
            break;
        d = e + 1;
    }
}

static int on_frame(void *ud, ry_scene *scene)
{
    run *r = ud;
    cli *c = r->c;
    r->frames++;
    double parse_time = ry_now() - r->t_mark;
    if (ensure_textures(r, scene) != 0) {
        r->failed = 1;
        ry_scene_free(scene);
        return 1;
    }
    char outname[4096], statsname[4096];
    ry_render_opts ro = c->ro;
    if (ro.output) {
        frame_name(ro.output, scene->opt.frame, outname, sizeof outname);
        ro.output = outname;
    }
    /* without '#' every frame writes the same file: say so once */
    const char *same = ro.output && !strchr(c->ro.output, '#') ? "-o"
                       : c->stats_json && !strchr(c->stats_json, '#') ? "--stats-json" : NULL;
    if (same && r->frames == 2)
        ry_log_warn_once(r->env.log, "same-output", NULL, 0, 0, "%s %s has no '#' for the frame "
                         "number: each frame replaces the last one's file", same,
                         !strcmp(same, "-o") ? c->ro.output : c->stats_json);
    if (scene->opt.ndisplays == 0 && !ro.output) {
        ry_log_warn(r->env.log, r->file, 0, 0, "no Display request; writing ri.tif");
        ro.output = "ri.tif";
    }
    if (scene->opt.ndisplays == 0) {
        ry_display *d = calloc(1, sizeof *d);
        if (d) {
            d->name = strdup(ro.output);
            d->type = strdup("file");
            d->mode = strdup("rgba");
            scene->opt.displays = d;
            scene->opt.ndisplays = 1;
        }
    }
    warn_rewritten(r, scene, ro.output);
    ry_stats st;
    ry_err err;
    if (c->stats_json) { /* a mistyped directory must not cost the render */
        frame_name(c->stats_json, scene->opt.frame, statsname, sizeof statsname);
        if (ry_stats_check_destination(statsname, &err) != 0) {
            /* this frame fails, as a frame whose image cannot be written
             * does; the next, with '#', may name another place */
            ry_log_error(r->env.log, r->file, 0, 0, "frame %d: --stats-json %s", scene->opt.frame,
                         err.msg);
            r->failed = 1;
            ry_scene_free(scene);
            r->t_mark = ry_now();
            return 0;
        }
    }
    int rc = ry_render_frame(scene, &ro, &r->env, &st, &err);
    st.t[RY_T_PARSE] = parse_time;
    if (rc) {
        ry_log_error(r->env.log, r->file, 0, 0, "frame %d: %s", scene->opt.frame, err.msg);
        r->failed = 1;
    } else {
        ry_log_verbose(r->env.log, "%s: frame %d: %.2f s on %d thread%s; %ld grids, %ld "
                       "micropolygons, %ld samples, %ld texture lookups", r->file,
                       scene->opt.frame, st.t[RY_T_TOTAL], st.threads, st.threads == 1 ? "" : "s",
                       st.grids, st.micropolygons, st.samples, st.texture_lookups);
        verbose_textures(r);
        if (c->print_stats || ry_log_level(r->env.log) >= RY_DEBUG)
            ry_stats_print(&st, stderr);
        if (c->stats_json) {
            frame_name(c->stats_json, scene->opt.frame, statsname, sizeof statsname);
            char tj[1024];
            texture_json(r->env.textures, tj, sizeof tj);
            ry_err se;
            if (ry_stats_write_json(&st, tj, statsname, &se) != 0) {
                ry_log_error(r->env.log, NULL, 0, 0, "%s", se.msg);
                r->failed = 1;
            }
        }
    }
    ry_scene_free(scene);
    r->t_mark = ry_now();
    return 0;
}

/* An OBJ on the command line: a scene that frames the mesh. */
static int render_obj(run *r, const char *path)
{
    ry_err err;
    ry_scene *s = ry_scene_new();
    if (!s)
        return -1;
    ry_object obj;
    memset(&obj, 0, sizeof obj);
    obj.kind = RY_GEOM_MESH;
    if (ry_obj_load(path, &obj.u.mesh, &err) != 0) {
        ry_log_error(r->env.log, NULL, 0, 0, "%s", err.msg);
        ry_scene_free(s);
        return -1;
    }
    ry_attrs_default(&obj.attrs);
    obj.attrs.surface.name = strdup("plastic");
    obj.loc.file = ry_scene_intern_file(s, path);
    ry_box3 b = ry_box_empty();
    const ry_mesh *m = &obj.u.mesh;
    for (int i = 0; i < m->npoints; i++)
        ry_box_add(&b, ry_v3(m->P[3 * i], m->P[3 * i + 1], m->P[3 * i + 2]));
    ry_vec3 c = ry_scale(ry_add(b.lo, b.hi), 0.5f);
    float radius = 0.5f * ry_len(ry_sub(b.hi, b.lo));
    if (!(radius > 0))
        radius = 1;
    /* OBJ is right-handed and usually seen from +z: mirror z into our
     * left-handed camera and stand 3.2 radii back, looking at the centre.
     * A flat mesh lying across z (a ground plane in x-z, a wall in y-z)
     * would be seen edge-on, as nothing: it is turned to face the camera. */
    s->opt.projection = RY_PROJ_PERSPECTIVE;
    s->opt.fov = 40;
    s->opt.xsamples = s->opt.ysamples = 3;
    ry_vec3 ext = ry_sub(b.hi, b.lo);
    ry_mat4 face_camera = ry_mat_identity();
    if (ext.y < 0.02f * radius && ext.z > ext.y)
        face_camera = ry_mat_rotate(90, 1, 0, 0); /* +y toward the camera */
    else if (ext.x < 0.02f * radius && ext.z > ext.x)
        face_camera = ry_mat_rotate(-90, 0, 1, 0); /* +x toward the camera */
    ry_mat4 to_centre = ry_mat_translate(-c.x, -c.y, -c.z), mirror = ry_mat_scale(1, 1, -1);
    ry_mat4 back = ry_mat_translate(0, 0, 3.2f * radius);
    ry_mat4 turned = ry_mat_mul(&to_centre, &face_camera);
    ry_mat4 tm = ry_mat_mul(&turned, &mirror);
    s->opt.world_to_camera = ry_mat_mul(&tm, &back);
    s->opt.near_clip = 0.01f * radius;
    s->lights = calloc(2, sizeof *s->lights);
    if (s->lights) {
        s->nlights = 2;
        /* a key light over the camera's left shoulder, whichever way the
         * mesh was turned: given in camera space (x right, y up, z ahead) */
        s->lights[0].shader.name = strdup("distantlight");
        ry_mat_invert(&s->opt.world_to_camera, &s->lights[0].light_to_world);
        ry_param p = {"from", {RY_PT_POINT, RY_PC_UNIFORM, 1}, 3, (float[]){-1, 1, -2}, NULL, NULL};
        ry_param to = {"to", {RY_PT_POINT, RY_PC_UNIFORM, 1}, 3, (float[]){0, 0, 0}, NULL, NULL};
        ry_paramlist_add(&s->lights[0].shader.params, &p);
        ry_paramlist_add(&s->lights[0].shader.params, &to);
        s->lights[1].shader.name = strdup("ambientlight");
        s->lights[1].light_to_world = ry_mat_identity();
        ry_param q = {"intensity", {RY_PT_FLOAT, RY_PC_UNIFORM, 1}, 1, (float[]){0.15f}, NULL, NULL};
        ry_paramlist_add(&s->lights[1].shader.params, &q);
        obj.attrs.lights = malloc(2 * sizeof(int));
        if (obj.attrs.lights) {
            obj.attrs.lights[0] = 0;
            obj.attrs.lights[1] = 1;
            obj.attrs.nlights = 2;
        }
    }
    /* in the working directory, as a RIB's relative Display names are:
     * the mesh's own directory may be a shared library of models */
    char out[4096];
    const char *base = strrchr(path, '/');
    snprintf(out, sizeof out, "%s", base ? base + 1 : path);
    char *dot = strrchr(out, '.');
    if (dot)
        strcpy(dot, ".png");
    s->opt.displays = calloc(1, sizeof *s->opt.displays);
    if (s->opt.displays) {
        s->opt.ndisplays = 1;
        s->opt.displays[0].name = strdup(out);
        s->opt.displays[0].type = strdup("file");
        s->opt.displays[0].mode = strdup("rgba");
    }
    ry_scene_add_object(s, &obj);
    return on_frame(r, s);
}

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    if (a < b)
        return 0;
    for (size_t k = 0; k < b; k++)
        if (tolower((unsigned char)s[a - b + k]) != suffix[k])
            return 0;
    return 1;
}

static int cmd_render(int argc, char **argv)
{
    cli c;
    memset(&c, 0, sizeof c);
    c.verbosity = RY_NORMAL;
    const char **files = calloc((size_t)argc + 1, sizeof *files);
    int nfiles = 0;
    if (!files)
        return 1;
#define NEED(k) do { if (i + (k) >= argc) { fprintf(stderr, "reyes: %s needs %d value%s\n%s", a, (k), (k) > 1 ? "s" : "", usage_text); goto usage; } } while (0)
/* names the value that failed (argv[i]) and what the option takes */
#define BAD(want) do { fprintf(stderr, "reyes: bad value \"%s\" for %s (want %s)\n%s", argv[i], a, (want), usage_text); goto usage; } while (0)
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-o") || !strcmp(a, "--output")) {
            NEED(1);
            c.ro.output = argv[++i];
            if (!*c.ro.output)
                BAD("a file name");
        } else if (!strcmp(a, "--res")) {
            NEED(1);
            int w, h;
            char tail;
            if (sscanf(argv[++i], "%dx%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1 ||
                w > 65536 || h > 65536 || (long)w * h > (1L << 28))
                BAD("WxH, each 1 to 65536, at most 2^28 pixels");
            c.ro.xres = w;
            c.ro.yres = h;
        } else if (!strcmp(a, "--crop")) {
            NEED(4);
            for (int k = 0; k < 4; k++)
                if (parse_float(argv[++i], &c.ro.crop[k]) || c.ro.crop[k] < 0 || c.ro.crop[k] > 1)
                    BAD("X0 X1 Y0 Y1, each in [0, 1]");
            if (c.ro.crop[0] >= c.ro.crop[1] || c.ro.crop[2] >= c.ro.crop[3]) {
                fprintf(stderr,
                        "reyes: bad window for --crop: %s %s %s %s (want X0 < X1 and Y0 < Y1)\n%s",
                        argv[i - 3], argv[i - 2], argv[i - 1], argv[i], usage_text);
                goto usage;
            }
            c.ro.crop_set = 1;
        } else if (!strcmp(a, "--frames")) {
            NEED(1);
            const char *v = argv[++i];
            char *dash = strchr(v, '-');
            char buf[64];
            snprintf(buf, sizeof buf, "%.*s", dash ? (int)(dash - v) : (int)strlen(v), v);
            if (parse_int(buf, 0, INT_MAX, &c.rib.frame_first))
                BAD("A or A-B, 0 <= A <= B");
            c.rib.frame_last = c.rib.frame_first;
            c.rib.frames_set = 1;
            if (dash && parse_int(dash + 1, c.rib.frame_first, INT_MAX, &c.rib.frame_last))
                BAD("A or A-B, 0 <= A <= B");
        } else if (!strcmp(a, "--threads")) {
            NEED(1);
            if (parse_int(argv[++i], 1, 256, &c.ro.threads))
                BAD("1 to 256");
        } else if (!strcmp(a, "--samples")) {
            NEED(1);
            if (parse_int(argv[++i], 1, 64, &c.ro.samples))
                BAD("1 to 64");
        } else if (!strcmp(a, "--shading-rate")) {
            NEED(1);
            if (parse_float(argv[++i], &c.ro.shading_rate) || !(c.ro.shading_rate >= 0.01f) ||
                c.ro.shading_rate > 10000)
                BAD("0.01 to 10000");
        } else if (!strcmp(a, "--bucket")) {
            NEED(1);
            int w, h;
            char tail;
            if (sscanf(argv[++i], "%dx%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1 || w > 1024 ||
                h > 1024)
                BAD("WxH, each 1 to 1024");
            c.ro.bucket_w = w;
            c.ro.bucket_h = h;
        } else if (!strcmp(a, "--shader-path")) {
            NEED(1);
            c.ro.shader_path = argv[++i];
        } else if (!strcmp(a, "--texture-path")) {
            NEED(1);
            c.ro.texture_path = argv[++i];
        } else if (!strcmp(a, "--texture-memory")) {
            NEED(1);
            int mb;
            if (parse_int(argv[++i], 1, 1 << 20, &mb))
                BAD("megabytes, 1 to 1048576");
            c.ro.texture_memory = (size_t)mb << 20;
        } else if (!strcmp(a, "--progress")) {
            c.ro.progress = 1;
        } else if (!strcmp(a, "--stats")) {
            c.print_stats = 1;
        } else if (!strcmp(a, "--stats-json")) {
            NEED(1);
            c.stats_json = argv[++i];
            if (!*c.stats_json)
                BAD("a file name");
        } else if (!strcmp(a, "--no-jitter")) {
            c.ro.no_jitter = 1;
        } else if (!strcmp(a, "--strict")) {
            c.ro.strict = 1;
            c.rib.unknown_fails = 1;
        } else if (!strcmp(a, "--no-occlusion")) {
            c.ro.no_occlusion = 1;
        } else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) {
            c.verbosity = RY_QUIET;
        } else if (!strcmp(a, "-v") || !strcmp(a, "--verbose")) {
            c.verbosity = c.verbosity >= RY_VERBOSE ? RY_DEBUG : RY_VERBOSE;
        } else if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(help_text, stdout);
            free(files);
            return 0;
        } else if (!strcmp(a, "--version")) {
            printf("reyes 0.1\n");
            free(files);
            return 0;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "reyes: unknown option %s\n%s", a, usage_text);
            goto usage;
        } else {
            files[nfiles++] = a;
        }
    }
    if (nfiles == 0) {
        fprintf(stderr, "reyes: no scene file given\n%s", usage_text);
        goto usage;
    }
    run r;
    memset(&r, 0, sizeof r);
    r.c = &c;
    r.env.log = ry_log_new(stderr, c.verbosity);
    r.env.shaders = ry_shader_lib_new(r.env.log);
    if (!r.env.log || !r.env.shaders) {
        fprintf(stderr, "reyes: out of memory\n");
        return 1;
    }
    warn_missing_dirs(r.env.log, "--shader-path", c.ro.shader_path);
    warn_missing_dirs(r.env.log, "--texture-path", c.ro.texture_path);
    for (int k = 0; k < nfiles; k++) {
        r.file = files[k];
        if (ends_with(files[k], ".obj")) {
            r.t_mark = ry_now();
            if (render_obj(&r, files[k]) != 0)
                r.failed = 1;
            continue;
        }
        ry_err err;
        int before = r.frames;
        ry_log_verbose(r.env.log, "reading %s", files[k]);
        r.t_mark = ry_now();
        int rc = ry_rib_read_file(files[k], &c.rib, on_frame, &r, r.env.log, &err);
        if (rc < 0) {
            ry_log_error(r.env.log, NULL, 0, 0, "%s", err.msg);
            r.failed = 1;
        } else if (r.frames == before && c.rib.frames_set) {
            /* one file of a shot may well hold none of the frames asked for */
            ry_log_warn(r.env.log, files[k], 0, 0, "no frame to render (no WorldEnd in the "
                        "--frames range)");
        } else if (r.frames == before) {
            /* a scene that renders nothing is a broken export, not a success */
            ry_log_error(r.env.log, files[k], 0, 0, "no frame to render (no WorldEnd); nothing "
                         "was written");
            r.failed = 1;
        }
    }
    int failed = r.failed || ry_log_errors(r.env.log) > 0;
    ptx_cache_free(r.env.textures);
    for (int k = 0; k < r.nprev; k++)
        free(r.prev[k]);
    free(r.prev);
    ry_shader_lib_free(r.env.shaders);
    ry_log_free(r.env.log);
    free(files);
    return failed ? 1 : 0;
usage:
    free(files);
    return 2;
#undef NEED
#undef BAD
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fputs(usage_text, stderr);
        return 2;
    }
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help") || !strcmp(argv[1], "help")) {
        fputs(help_text, stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("reyes 0.1\n");
        return 0;
    }
    if (!strcmp(argv[1], "render"))
        return cmd_render(argc - 2, argv + 2);
    if (!strcmp(argv[1], "bake"))
        return ry_bake_main(argc - 2, argv + 2);
    fprintf(stderr, "reyes: unknown command \"%s\"\n%s", argv[1], usage_text);
    return 2;
}
