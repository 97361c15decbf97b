/* bake.c: `reyes bake MESH -o OUT.ptx`: a procedural Ptex texture whose
 * faces are exactly the renderer's Ptex faces of a mesh.
 *
 * The mesh (an OBJ, or a mesh object of a RIB scene's first frame) is
 * built through the OpenSubdiv shim, which also numbers the Ptex faces,
 * flags subfaces of non-quad faces and gives their adjacency, so filters
 * cross edges the way the renderer's faces meet.  Each face gets a
 * resolution, either fixed (--res: N x N for quads and Loop triangles,
 * N/2 x N/2 for subfaces, which cover a quarter of their face's area) or
 * from its size on the limit surface (--density: the mean |dP/du| and
 * |dP/dv| over the face times D, rounded up to a power of two).  Texel
 * values come from a pattern evaluated at texel centres (for triangles,
 * at each micro-triangle's centroid):
 *   checker    per face, in (u, v): --checks N squares a side, or one per
 *              texel when N is 0 (the texel grid itself);
 *   checker3d  3-D cells of size --scale at the limit position: continuous
 *              across faces;
 *   noise      gradient noise (4 octaves) of the limit position / --scale:
 *              continuous across faces;
 *   uv         channel 0 = u, channel 1 = v, others 0 (per face);
 *   faces      a colour per face (constant faces);
 *   constant   --color everywhere.
 * Two-colour patterns use --color where the pattern is 0 (even checker
 * squares) and --color2 where it is 1, blending in between.  Data is
 * quantised to the file type (uint8/uint16 scaled to [0, 1]) and written
 * with ptx_writer_*, with reduction levels unless --mipmaps 0.  The mesh
 * goes into the standard Ptex metadata (PtexFaceVertCounts,
 * PtexFaceVertIndices, PtexVertPositions). */
#include "bake.h"

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "log.h"
#include "obj.h"
#include "osd.h"
#include "prim.h"
#include "ptex.h"
#include "rib.h"
#include "scene.h"

static const char bake_usage[] =
    "usage: reyes bake MESH.obj|SCENE.rib -o OUT.ptx [--pattern NAME]\n"
    "                  [--res N | --density D [--max-res N]] [--type uint8|uint16|half|float]\n"
    "                  [--channels N] [--mipmaps 0|1] [--object NAME] [--checks N]\n"
    "                  [--scale S] [--color A] [--color2 B] [-q]\n"
    "       reyes bake --help\n";

static const char bake_help[] =
    "NAME\n"
    "    reyes bake - write a procedural Ptex texture for a mesh\n"
    "\n"
    "SYNOPSIS\n"
    "    reyes bake MESH.obj|SCENE.rib -o OUT.ptx [options]\n"
    "\n"
    "DESCRIPTION\n"
    "    Writes a Ptex file with one face per Ptex face of the mesh as the\n"
    "    renderer subdivides it (quads one face each, an n-gon n subfaces),\n"
    "    with the adjacency the filters need to cross face edges.  From a\n"
    "    RIB, the mesh is an object of the first frame (SubdivisionMesh,\n"
    "    PointsPolygons, an OBJ archive): the one named by --object\n"
    "    (Attribute \"identifier\" \"name\"), else the first.  3-D patterns\n"
    "    use the object's own space.\n"
    "\n"
    "OPTIONS\n"
    "    -o, --output FILE   the Ptex file to write (directories are made)\n"
    "    --pattern NAME      checker (per face, in u v), checker3d, noise, uv,\n"
    "                        faces, constant (default checker)\n"
    "    --res N             N x N texels per quad face (a power of two; subfaces\n"
    "                        get N/2); default 16\n"
    "    --density D         instead of --res: at least D texels per unit length\n"
    "                        of the limit surface, per face\n"
    "    --max-res N         largest resolution --density may give (a power of\n"
    "                        two; default 4096)\n"
    "    --type T            uint8 (default), uint16, half, float\n"
    "    --channels N        channels (default 3)\n"
    "    --mipmaps 0|1       write reduction levels (default 1)\n"
    "    --object NAME       the RIB object to bake\n"
    "    --checks N          checker: N squares per face side (default 0: one\n"
    "                        per texel)\n"
    "    --scale S           checker3d cell size, noise feature size (default\n"
    "                        1/8 of the mesh's bounding box diagonal)\n"
    "    --color A           first colour, or the constant: one value or one\n"
    "                        per channel, comma-separated (default 1)\n"
    "    --color2 B          second colour (default 0)\n"
    "    -q, --quiet         errors only\n"
    "\n"
    "EXAMPLES\n"
    "    reyes bake scenes/default/default.rib --object roundedcube \\\n"
    "        --pattern checker3d --res 128 --scale 0.5 --color 0.9,0.45,0.15 \\\n"
    "        --color2 0.95,0.85,0.6 -o scenes/default/cube.ptx\n"
    "        (the default scene's texture, as make render bakes it)\n"
    "    reyes bake mesh.obj --pattern checker --checks 0 --res 8 -o grid.ptx\n";

typedef enum { PAT_CHECKER, PAT_CHECKER3D, PAT_NOISE, PAT_UV, PAT_FACES, PAT_CONSTANT } pattern;
static const char *const pattern_names[] = {"checker", "checker3d", "noise", "uv", "faces",
                                            "constant"};

#define MAXCH 64

typedef struct bake_opts {
    const char *input, *output, *object;
    pattern pat;
    int res;           /* 0: from density */
    float density;
    int maxres;
    ptx_dtype dtype;
    int nchan;
    int mipmaps;
    int checks;
    float scale;       /* 0: automatic */
    float color[2][MAXCH];
    int ncolor[2];          /* values given for each (0: the default) */
    int quiet;
    int given_checks, given_scale, given_maxres; /* options the pattern may not use */
} bake_opts;

/* --- patterns ------------------------------------------------------------------ */

static uint32_t mix32(uint32_t h)
{
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    h *= 0xc2b2ae35u;
    h ^= h >> 16;
    return h;
}

static uint32_t hash3(int x, int y, int z)
{
    return mix32((uint32_t)x * 0x8da6b343u ^ mix32((uint32_t)y * 0xd8163841u ^
                                                   mix32((uint32_t)z * 0xcb1ab31fu)));
}

/* Improved Perlin noise: gradients from the 12 cube edge directions. */
static float grad(uint32_t h, float x, float y, float z)
{
    switch (h % 12) {
    case 0: return x + y;
    case 1: return -x + y;
    case 2: return x - y;
    case 3: return -x - y;
    case 4: return x + z;
    case 5: return -x + z;
    case 6: return x - z;
    case 7: return -x - z;
    case 8: return y + z;
    case 9: return -y + z;
    case 10: return y - z;
    default: return -y - z;
    }
}

static float fade(float t) { return t * t * t * (t * (t * 6 - 15) + 10); }
static float lerpf(float a, float b, float t) { return a + t * (b - a); }

static float noise3(float x, float y, float z)
{
    float fx = floorf(x), fy = floorf(y), fz = floorf(z);
    int X = (int)fx, Y = (int)fy, Z = (int)fz;
    x -= fx;
    y -= fy;
    z -= fz;
    float u = fade(x), v = fade(y), w = fade(z);
    float c[2][2][2];
    for (int k = 0; k < 2; k++)
        for (int j = 0; j < 2; j++)
            for (int i = 0; i < 2; i++)
                c[k][j][i] = grad(hash3(X + i, Y + j, Z + k), x - i, y - j, z - k);
    return lerpf(lerpf(lerpf(c[0][0][0], c[0][0][1], u), lerpf(c[0][1][0], c[0][1][1], u), v),
                 lerpf(lerpf(c[1][0][0], c[1][0][1], u), lerpf(c[1][1][0], c[1][1][1], u), v), w);
}

/* Four octaves mapped to about [0, 1]. */
static float fbm(float x, float y, float z, int channel)
{
    float s = 0, amp = 0.5f, off = 17.31f * (float)channel;
    for (int o = 0; o < 4; o++) {
        s += amp * noise3(x + off, y - off, z + 0.5f * off);
        x *= 2;
        y *= 2;
        z *= 2;
        amp *= 0.5f;
    }
    float r = 0.5f + 0.75f * s;
    return r < 0 ? 0 : r > 1 ? 1 : r;
}

static void face_color(int face, float *out, int nch)
{
    uint32_t h = mix32((uint32_t)face * 0x9e3779b1u);
    for (int c = 0; c < nch; c++)
        out[c] = c < 3 ? 0.2f + 0.8f * (float)((h >> (8 * c)) & 0xff) / 255.0f : 1.0f;
}

/* --- per face ----------------------------------------------------------------------- */

/* Texel centres of a face at (ulog2, vlog2): for quads the cell centres;
 * for triangles the micro-triangle centroids in the Ptex triangle layout
 * (texel (a, b) with a + b < R is the lower triangle of cell (a, b), the
 * others the upper triangle of cell (R-1-b, R-1-a)).  upper[k] says which. */
static void texel_centres(int tri, int ulog2, int vlog2, float *u, float *v, unsigned char *upper)
{
    int Ru = 1 << ulog2, Rv = 1 << vlog2;
    for (int b = 0; b < Rv; b++)
        for (int a = 0; a < Ru; a++) {
            size_t k = (size_t)b * Ru + a;
            if (!tri) {
                u[k] = ((float)a + 0.5f) / (float)Ru;
                v[k] = ((float)b + 0.5f) / (float)Rv;
                upper[k] = 0;
            } else if (a + b < Ru) {
                u[k] = ((float)a + 1.0f / 3) / (float)Ru;
                v[k] = ((float)b + 1.0f / 3) / (float)Ru;
                upper[k] = 0;
            } else {
                int ui = Ru - 1 - b, vi = Ru - 1 - a;
                u[k] = ((float)ui + 2.0f / 3) / (float)Ru;
                v[k] = ((float)vi + 2.0f / 3) / (float)Ru;
                upper[k] = 1;
            }
        }
}

static int ilog2_ceil(double x, int maxlog2)
{
    int r = 0;
    while (r < maxlog2 && (double)(1 << r) < x * (1 - 1e-6))
        r++;
    return r;
}

/* Resolution from the face's size on the limit surface: mean derivative
 * lengths over a 4x4 lattice (u and v run over [0, 1], so those are the
 * face's lengths along u and v). */
static void density_res(const ry_osd *osd, int face, int tri, float density, int maxlog2,
                        int *ulog2, int *vlog2)
{
    float u[16], v[16], du[48], dv[48];
    for (int j = 0; j < 4; j++)
        for (int i = 0; i < 4; i++) {
            u[j * 4 + i] = ((float)i + 0.5f) / 4;
            v[j * 4 + i] = ((float)j + 0.5f) / 4;
            if (tri && u[j * 4 + i] + v[j * 4 + i] > 1) {
                u[j * 4 + i] = 1 - u[j * 4 + i];
                v[j * 4 + i] = 1 - v[j * 4 + i];
            }
        }
    double lu = 0, lv = 0;
    if (ry_osd_eval(osd, face, 16, u, v, NULL, du, dv, NULL) == 0)
        for (int k = 0; k < 16; k++) {
            lu += sqrt((double)du[3 * k] * du[3 * k] + (double)du[3 * k + 1] * du[3 * k + 1] +
                       (double)du[3 * k + 2] * du[3 * k + 2]) / 16;
            lv += sqrt((double)dv[3 * k] * dv[3 * k] + (double)dv[3 * k + 1] * dv[3 * k + 1] +
                       (double)dv[3 * k + 2] * dv[3 * k + 2]) / 16;
        }
    if (tri)
        lu = lv = 0.5 * (lu + lv); /* triangle faces are square */
    *ulog2 = ilog2_ceil(lu * density, maxlog2);
    *vlog2 = ilog2_ceil(lv * density, maxlog2);
}

static void store(void *dst, ptx_dtype dt, size_t i, float x)
{
    switch (dt) {
    case PTX_DT_UINT8: {
        float c = x < 0 ? 0 : x > 1 ? 1 : x;
        ((uint8_t *)dst)[i] = (uint8_t)lroundf(c * 255.0f);
        break;
    }
    case PTX_DT_UINT16: {
        float c = x < 0 ? 0 : x > 1 ? 1 : x;
        ((uint16_t *)dst)[i] = (uint16_t)lroundf(c * 65535.0f);
        break;
    }
    case PTX_DT_HALF: ((uint16_t *)dst)[i] = ptx_float_to_half(x); break;
    default: ((float *)dst)[i] = x; break;
    }
}

typedef struct face_job {
    const bake_opts *o;
    const ry_osd *osd;
    float scale;
    int tri;
} face_job;

/* The pattern's value for texel k of a face, all channels. */
static void texel_value(const face_job *j, int face, int a, int b, float u, float v, int upper,
                        const float *P, float *out)
{
    const bake_opts *o = j->o;
    int nch = o->nchan;
    float t = 0;
    switch (o->pat) {
    case PAT_CHECKER:
        if (o->checks > 0)
            t = (float)(((int)floorf(u * (float)o->checks) + (int)floorf(v * (float)o->checks)) & 1);
        else if (j->tri)
            t = (float)((a + b + upper) & 1);
        else
            t = (float)((a + b) & 1);
        break;
    case PAT_CHECKER3D: {
        long s = (long)floorf(P[0] / j->scale) + (long)floorf(P[1] / j->scale) +
                 (long)floorf(P[2] / j->scale);
        t = (float)(s & 1);
        break;
    }
    case PAT_NOISE:
        for (int c = 0; c < nch; c++) {
            float n = fbm(P[0] / j->scale, P[1] / j->scale, P[2] / j->scale, c < 3 ? 0 : c);
            out[c] = lerpf(o->color[0][c], o->color[1][c], n);
        }
        return;
    case PAT_UV:
        for (int c = 0; c < nch; c++)
            out[c] = c == 0 ? u : c == 1 ? v : 0;
        return;
    case PAT_FACES:
        face_color(face, out, nch);
        return;
    case PAT_CONSTANT:
        break;
    }
    for (int c = 0; c < nch; c++)
        out[c] = lerpf(o->color[0][c], o->color[1][c], t);
}

static int bake_face(const face_job *j, ptx_writer *w, int face, ptx_err *err)
{
    const bake_opts *o = j->o;
    int adjf[4], adje[4], base, sub;
    ry_osd_ptex_adjacency(j->osd, face, adjf, adje);
    ry_osd_ptex_face(j->osd, face, &base, &sub);
    ptx_faceinfo fi;
    memset(&fi, 0, sizeof fi);
    int ul, vl;
    if (o->res > 0) {
        int r = 0;
        while ((1 << r) < o->res)
            r++;
        ul = vl = sub >= 0 && r > 0 ? r - 1 : r;
    } else {
        density_res(j->osd, face, j->tri, o->density, ilog2_ceil(o->maxres, 15), &ul, &vl);
    }
    fi.ulog2 = (int8_t)ul;
    fi.vlog2 = (int8_t)vl;
    for (int e = 0; e < 4; e++) {
        fi.adjfaces[e] = adjf[e];
        fi.adjedges |= (uint8_t)((adje[e] & 3) << (2 * e));
    }
    if (sub >= 0)
        fi.flags = PTX_FACE_SUBFACE;
    int nch = o->nchan, es = ptx_dtype_size(o->dtype);
    float px[MAXCH];
    unsigned char pix[MAXCH * 4];
    int hole = ry_osd_ptex_is_hole(j->osd, face);
    if (o->pat == PAT_FACES || o->pat == PAT_CONSTANT || hole) {
        if (o->pat == PAT_FACES && !hole)
            face_color(face, px, nch);
        else
            memcpy(px, o->color[0], (size_t)nch * sizeof(float));
        for (int c = 0; c < nch; c++)
            store(pix, o->dtype, (size_t)c, px[c]);
        return ptx_writer_const_face(w, face, &fi, pix, err);
    }
    size_t nt = (size_t)1 << (ul + vl);
    float *u = malloc(nt * sizeof *u), *v = malloc(nt * sizeof *v);
    float *P = malloc(nt * 3 * sizeof *P);
    unsigned char *upper = malloc(nt);
    unsigned char *data = malloc(nt * (size_t)nch * (size_t)es);
    int rc = 0;
    if (!u || !v || !P || !upper || !data) {
        rc = PTX_ENOMEM;
        snprintf(err->msg, sizeof err->msg, "out of memory for face %d (%zu texels)", face, nt);
        err->code = rc;
        goto done;
    }
    texel_centres(j->tri, ul, vl, u, v, upper);
    int needP = o->pat == PAT_CHECKER3D || o->pat == PAT_NOISE;
    if (needP && ry_osd_eval(j->osd, face, (int)nt, u, v, P, NULL, NULL, NULL) != 0)
        memset(P, 0, nt * 3 * sizeof *P);
    int Ru = 1 << ul;
    for (size_t k = 0; k < nt; k++) {
        int a = (int)(k % (size_t)Ru), b = (int)(k / (size_t)Ru);
        texel_value(j, face, a, b, u[k], v[k], upper[k], &P[3 * k], px);
        for (int c = 0; c < nch; c++)
            store(data, o->dtype, k * (size_t)nch + (size_t)c, px[c]);
    }
    rc = ptx_writer_face(w, face, &fi, data, 0, err);
done:
    free(u);
    free(v);
    free(P);
    free(upper);
    free(data);
    return rc;
}

/* --- input ------------------------------------------------------------------------------ */

typedef struct input {
    ry_scene *scene;   /* from a RIB: the first frame */
    ry_object objbuf;  /* from an OBJ */
    int have_obj;
    const ry_object *obj;
} input;

static int take_first_frame(void *ud, ry_scene *s)
{
    input *in = ud;
    in->scene = s;
    return 1; /* one frame is all a texture needs */
}

static int ends_with(const char *s, const char *suf)
{
    size_t a = strlen(s), b = strlen(suf);
    if (a < b)
        return 0;
    for (size_t k = 0; k < b; k++) {
        char c = s[a - b + k];
        if (c >= 'A' && c <= 'Z')
            c = (char)(c - 'A' + 'a');
        if (c != suf[k])
            return 0;
    }
    return 1;
}

static int load_input(const bake_opts *o, ry_log *log, input *in)
{
    ry_err err;
    memset(in, 0, sizeof *in);
    if (ends_with(o->input, ".obj")) {
        if (o->object)
            ry_log_warn(log, o->input, 0, 0, "--object is for RIB scenes; an OBJ is one mesh");
        if (ry_obj_load(o->input, &in->objbuf.u.mesh, &err) != 0) {
            ry_log_error(log, NULL, 0, 0, "%s", err.msg);
            return -1;
        }
        in->objbuf.kind = RY_GEOM_MESH;
        ry_attrs_default(&in->objbuf.attrs);
        in->have_obj = 1;
        in->obj = &in->objbuf;
        return 0;
    }
    ry_rib_opts ro;
    memset(&ro, 0, sizeof ro);
    int rc = ry_rib_read_file(o->input, &ro, take_first_frame, in, log, &err);
    if (rc < 0) {
        ry_log_error(log, NULL, 0, 0, "%s", err.msg);
        return -1;
    }
    if (!in->scene) {
        ry_log_error(log, o->input, 0, 0, "no frame (WorldBegin ... WorldEnd) to take a mesh from");
        return -1;
    }
    int nmesh = 0;
    for (int k = 0; k < in->scene->nobjects; k++) {
        const ry_object *ob = &in->scene->objects[k];
        if (ob->kind != RY_GEOM_MESH)
            continue;
        nmesh++;
        int wanted = o->object ? ob->attrs.name && !strcmp(ob->attrs.name, o->object) : 1;
        if (wanted && !in->obj)
            in->obj = ob;
    }
    if (!in->obj) {
        if (o->object)
            ry_log_error(log, o->input, 0, 0, "no mesh named \"%s\" (Attribute \"identifier\" "
                         "\"name\") in the first frame", o->object);
        else
            ry_log_error(log, o->input, 0, 0, "no mesh in the first frame");
        return -1;
    }
    if (!o->object && nmesh > 1)
        ry_log_warn(log, o->input, 0, 0, "%d meshes; baking the first (%s); choose with --object",
                    nmesh, in->obj->attrs.name ? in->obj->attrs.name : "unnamed");
    return 0;
}

static void free_input(input *in)
{
    if (in->have_obj) {
        ry_mesh_free(&in->objbuf.u.mesh);
        ry_attrs_free(&in->objbuf.attrs);
    }
    if (in->scene)
        ry_scene_free(in->scene);
}

/* --- the command -------------------------------------------------------------------------- */

/* Comma-separated values into out, the last repeated to MAXCH; how many
 * were given, or -1. */
static int parse_colour(const char *s, float *out)
{
    int n = 0;
    const char *p = s;
    while (*p && n < MAXCH) {
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (end == p || errno || !isfinite(v))
            return -1;
        out[n++] = (float)v;
        p = end;
        if (*p == ',')
            p++;
        else if (*p)
            return -1;
    }
    if (n == 0)
        return -1;
    if (*p)
        return -1; /* more than MAXCH */
    for (int c = n; c < MAXCH; c++)
        out[c] = out[n - 1];
    return n;
}

static int parse_int_arg(const char *s, int lo, int hi, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        return -1;
    *out = (int)v;
    return 0;
}

static void mkparents(const char *path)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s", path);
    for (char *p = tmp + 1; *p; p++)
        if (*p == '/') {
            *p = 0;
            mkdir(tmp, 0777);
            *p = '/';
        }
}

static int write_meta(ptx_writer *w, const ry_mesh *m, ptx_err *err)
{
    if (ptx_writer_meta(w, "PtexFaceVertCounts", PTX_MT_INT32, m->nverts, m->nfaces, err) ||
        ptx_writer_meta(w, "PtexFaceVertIndices", PTX_MT_INT32, m->verts, m->nindices, err) ||
        ptx_writer_meta(w, "PtexVertPositions", PTX_MT_FLOAT, m->P, 3 * m->npoints, err))
        return -1;
    return 0;
}

/* The writer's temporary is an unnamed file the kernel frees however the
 * process ends, where the file system has those (O_TMPFILE).  Elsewhere
 * it has a name, which a bake killed mid-write (SIGINT, SIGTERM, SIGHUP: a
 * farm's kill, ^C) would leave beside the output.  A signal handler can
 * reach only what is global, hence the one piece of global state here:
 * the name to remove, set while the file is open. */
static char tmp_to_remove[4096];

static void remove_and_die(int sig)
{
    if (tmp_to_remove[0])
        unlink(tmp_to_remove);
    signal(sig, SIG_DFL);
    raise(sig);
}

static void remove_on_signal(const char *tmp)
{
    static const int sigs[] = {SIGINT, SIGTERM, SIGHUP};
    if (!tmp) {
        for (int k = 0; k < 3; k++)
            signal(sigs[k], SIG_DFL);
        tmp_to_remove[0] = 0;
        return;
    }
    snprintf(tmp_to_remove, sizeof tmp_to_remove, "%s", tmp);
    for (int k = 0; k < 3; k++)
        signal(sigs[k], remove_and_die);
}

/* -o mesh.obj for -o mesh.ptx would replace the mesh: a file already at
 * the output name must be a Ptex file (which baking again replaces).
 * Returns 0 if the name is fine. */
static int check_output(const bake_opts *o, ry_log *log)
{
    const char *dot = strrchr(o->output, '.');
    if (!dot || strchr(dot, '/') || strcasecmp(dot, ".ptx"))
        ry_log_warn(log, o->output, 0, 0, "the output name does not end in .ptx; a Ptex file "
                    "is written all the same");
    struct stat st;
    if (stat(o->output, &st) != 0 || !S_ISREG(st.st_mode))
        return 0; /* nothing there yet, or what the writer refuses (a FIFO would block here) */
    FILE *f = fopen(o->output, "rb");
    if (!f)
        return 0;
    char head[4];
    size_t got = fread(head, 1, sizeof head, f);
    fclose(f);
    if (got == 0 || (got == 4 && !memcmp(head, "Ptex", 4)))
        return 0;
    ry_log_error(log, o->output, 0, 0, "not replaced: the file there is not a Ptex file (the "
                 "mesh? a scene?); remove it first or write the texture elsewhere");
    return 1;
}

static int bake(const bake_opts *o, ry_log *log)
{
    if (check_output(o, log))
        return 1;
    input in;
    if (load_input(o, log, &in) != 0) {
        free_input(&in);
        return 1;
    }
    ry_robj ro;
    memset(&ro, 0, sizeof ro);
    ry_err err;
    if (ry_robj_geometry(&ro, in.obj, &err) != 0) {
        ry_log_error(log, in.obj->loc.file ? in.obj->loc.file : o->input, in.obj->loc.line, 0,
                     "%s", err.msg);
        ry_robj_release(&ro);
        free_input(&in);
        return 1;
    }
    const ry_mesh *m = &in.obj->u.mesh;
    face_job j = {o, ro.osd, o->scale, ry_osd_is_triangle(ro.osd)};
    if (!(j.scale > 0)) {
        ry_box3 b = ry_box_empty();
        for (int i = 0; i < m->npoints; i++)
            ry_box_add(&b, ry_v3(m->P[3 * i], m->P[3 * i + 1], m->P[3 * i + 2]));
        j.scale = ry_len(ry_sub(b.hi, b.lo)) / 8;
        if (!(j.scale > 0))
            j.scale = 1;
    }
    int nfaces = ry_osd_num_ptex(ro.osd);
    ptx_writer_opts wo;
    memset(&wo, 0, sizeof wo);
    wo.size = sizeof wo;
    wo.meshtype = j.tri ? PTX_MESH_TRIANGLE : PTX_MESH_QUAD;
    wo.datatype = o->dtype;
    wo.nchannels = o->nchan;
    wo.alphachan = -1;
    wo.nfaces = nfaces;
    wo.mipmaps = o->mipmaps;
    wo.uborder = wo.vborder = PTX_BORDER_CLAMP;
    wo.edgemode = PTX_EDGE_NONE;
    mkparents(o->output);
    ptx_writer *w = NULL;
    ptx_err pe;
    int rc = ptx_writer_open(o->output, &wo, &w, &pe);
    if (!rc)
        remove_on_signal(ptx_writer_tmp_path(w));
    for (int f = 0; !rc && f < nfaces; f++)
        rc = bake_face(&j, w, f, &pe);
    if (!rc)
        rc = write_meta(w, m, &pe);
    if (rc) {
        if (w)
            ptx_writer_abort(w);
    } else {
        rc = ptx_writer_close(w, &pe);
    }
    remove_on_signal(NULL); /* renamed into place, or removed */
    if (rc) /* the writer's messages lead with the file's name */
        ry_log_error(log, NULL, 0, 0, "%s", pe.msg);
    else
        ry_log_info(log, "wrote %s: %d %s faces, %s, %s x %d, pattern %s", o->output, nfaces,
                    j.tri ? "triangle" : "quad", o->res ? "fixed resolution" : "by density",
                    ptx_dtype_name(o->dtype), o->nchan, pattern_names[o->pat]);
    if (!rc && m->faceindex_base)
        ry_log_warn(log, o->input, 0, 0, "the mesh numbers its faces from %d (__faceindex); the "
                    "file's faces start at 0, so look it up with faceoffset %d",
                    m->faceindex_base, -m->faceindex_base);
    ry_robj_release(&ro);
    free_input(&in);
    return rc ? 1 : 0;
}

int ry_bake_main(int argc, char **argv)
{
    bake_opts o;
    memset(&o, 0, sizeof o);
    o.pat = PAT_CHECKER;
    o.dtype = PTX_DT_UINT8;
    o.nchan = 3;
    o.mipmaps = 1;
    o.maxres = 4096;
    for (int c = 0; c < MAXCH; c++) {
        o.color[0][c] = 1;
        o.color[1][c] = 0;
    }
#define NEED() do { if (i + 1 >= argc) { fprintf(stderr, "reyes bake: %s needs a value\n%s", a, bake_usage); return 2; } } while (0)
#define BAD() do { fprintf(stderr, "reyes bake: bad value \"%s\" for %s\n%s", argv[i], a, bake_usage); return 2; } while (0)
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(bake_help, stdout);
            return 0;
        } else if (!strcmp(a, "-o") || !strcmp(a, "--output")) {
            NEED();
            o.output = argv[++i];
        } else if (!strcmp(a, "--pattern")) {
            NEED();
            i++;
            int k = 0;
            while (k < 6 && strcmp(pattern_names[k], argv[i]))
                k++;
            if (k == 6)
                BAD();
            o.pat = (pattern)k;
        } else if (!strcmp(a, "--res")) {
            NEED();
            i++;
            if (parse_int_arg(argv[i], 1, 32768, &o.res) || (o.res & (o.res - 1))) {
                fprintf(stderr, "reyes bake: bad value \"%s\" for --res (want a power of two, "
                        "1 to 32768)\n%s", argv[i], bake_usage);
                return 2;
            }
        } else if (!strcmp(a, "--density")) {
            NEED();
            i++;
            char *end;
            o.density = strtof(argv[i], &end);
            if (end == argv[i] || *end || !(o.density > 0) || !isfinite(o.density))
                BAD();
        } else if (!strcmp(a, "--max-res")) {
            NEED();
            i++;
            if (parse_int_arg(argv[i], 1, 32768, &o.maxres) || (o.maxres & (o.maxres - 1))) {
                fprintf(stderr, "reyes bake: bad value \"%s\" for --max-res (want a power of two, "
                        "1 to 32768)\n%s", argv[i], bake_usage);
                return 2;
            }
            o.given_maxres = 1;
        } else if (!strcmp(a, "--type")) {
            NEED();
            i++;
            if (!strcmp(argv[i], "uint8")) o.dtype = PTX_DT_UINT8;
            else if (!strcmp(argv[i], "uint16")) o.dtype = PTX_DT_UINT16;
            else if (!strcmp(argv[i], "half") || !strcmp(argv[i], "float16")) o.dtype = PTX_DT_HALF;
            else if (!strcmp(argv[i], "float") || !strcmp(argv[i], "float32")) o.dtype = PTX_DT_FLOAT;
            else BAD();
        } else if (!strcmp(a, "--channels")) {
            NEED();
            i++;
            if (parse_int_arg(argv[i], 1, MAXCH, &o.nchan))
                BAD();
        } else if (!strcmp(a, "--mipmaps")) {
            NEED();
            i++;
            if (parse_int_arg(argv[i], 0, 1, &o.mipmaps))
                BAD();
        } else if (!strcmp(a, "--object")) {
            NEED();
            o.object = argv[++i];
        } else if (!strcmp(a, "--checks")) {
            NEED();
            i++;
            if (parse_int_arg(argv[i], 0, 1 << 20, &o.checks))
                BAD();
            o.given_checks = 1;
        } else if (!strcmp(a, "--scale")) {
            NEED();
            i++;
            char *end;
            o.scale = strtof(argv[i], &end);
            if (end == argv[i] || *end || !(o.scale > 0) || !isfinite(o.scale))
                BAD();
            o.given_scale = 1;
        } else if (!strcmp(a, "--color") || !strcmp(a, "--color2")) {
            NEED();
            i++;
            if ((o.ncolor[a[7] == '2'] = parse_colour(argv[i], o.color[a[7] == '2'])) < 0)
                BAD();
        } else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) {
            o.quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "reyes bake: unknown option %s\n%s", a, bake_usage);
            return 2;
        } else if (!o.input) {
            o.input = a;
        } else {
            fprintf(stderr, "reyes bake: one mesh at a time (%s and %s)\n%s", o.input, a,
                    bake_usage);
            return 2;
        }
    }
#undef NEED
#undef BAD
    if (!o.input || !o.output) {
        fprintf(stderr, "reyes bake: %s\n%s", !o.input ? "no mesh given" : "no -o OUT.ptx given",
                bake_usage);
        return 2;
    }
    if (o.res && o.density > 0) {
        fprintf(stderr, "reyes bake: --res and --density exclude each other\n%s", bake_usage);
        return 2;
    }
    if (!o.res && !(o.density > 0))
        o.res = 16;
    /* one value is every channel's; more must be one per channel (RGB for
     * an RGBA bake would leave alpha to a guess) */
    for (int k = 0; k < 2; k++)
        if (o.ncolor[k] > 1 && o.ncolor[k] != o.nchan) {
            fprintf(stderr, "reyes bake: --color%s has %d values for %d channel%s (give one "
                    "value, or one per channel)\n%s", k ? "2" : "", o.ncolor[k], o.nchan,
                    o.nchan > 1 ? "s" : "", bake_usage);
            return 2;
        }
    ry_log *log = ry_log_new(stderr, o.quiet ? RY_QUIET : RY_NORMAL);
    if (!log) {
        fprintf(stderr, "reyes bake: out of memory\n");
        return 1;
    }
    /* options this pattern does not read: said, not silently dropped */
    const char *pn = pattern_names[o.pat];
    if (o.given_checks && o.pat != PAT_CHECKER)
        ry_log_warn(log, NULL, 0, 0, "--checks is for --pattern checker; --pattern %s ignores it",
                    pn);
    if (o.given_scale && o.pat != PAT_CHECKER3D && o.pat != PAT_NOISE)
        ry_log_warn(log, NULL, 0, 0, "--scale is for --pattern checker3d and noise; --pattern %s "
                    "ignores it", pn);
    if (o.given_maxres && !(o.density > 0))
        ry_log_warn(log, NULL, 0, 0, "--max-res bounds --density; without --density it is ignored");
    if (o.ncolor[0] && (o.pat == PAT_UV || o.pat == PAT_FACES))
        ry_log_warn(log, NULL, 0, 0, "--pattern %s has its own colours; --color is ignored", pn);
    if (o.ncolor[1] && (o.pat == PAT_UV || o.pat == PAT_FACES || o.pat == PAT_CONSTANT))
        ry_log_warn(log, NULL, 0, 0, "--pattern %s uses no second colour; --color2 is ignored",
                    pn);
    int rc = bake(&o, log);
    ry_log_free(log);
    return rc;
}
