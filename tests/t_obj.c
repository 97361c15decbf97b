/* t_obj.c: the OBJ reader on hand-written cases, every shared OBJ, and garbage. */
#include <criterion/criterion.h>
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "obj.h"
#include "testutil.h"

static int parse(const char *text, ry_mesh *m, ry_err *e)
{
    memset(e, 0, sizeof *e);
    return ry_obj_parse("t.obj", text, strlen(text), m, e);
}

Test(obj, forms_and_ignored_statements)
{
    const char *text = "# a quad and a triangle\r\n"
                       "mtllib x.mtl\n"
                       "o thing\n"
                       "v 0 0 0\nv 1 0 0\nv 1 1 0\r\nv 0 1 0.5\n"
                       "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
                       "g grp\ns 1\nusemtl red\n"
                       "f 1/1/1 2/2/1 3/3/1 4/1/1\n"
                       "  f\t1//1 3//1 4//1   # trailing comment\n"
                       "f 2/1 3/2 4/3\n"
                       "t crease 2/1/0 0 1 2.0\n";
    ry_mesh m;
    ry_err e;
    cr_assert_eq(parse(text, &m, &e), 0, "%s", e.msg);
    cr_assert_eq(m.scheme, RY_SCHEME_CATMARK);
    /* no interpolateboundary tag: OpenSubdiv's regression default */
    cr_assert_eq(m.boundary, RY_BOUNDARY_EDGE_ONLY);
    cr_assert_eq(m.faceindex_base, 0);
    cr_assert_eq(m.npoints, 4);
    cr_assert_eq(m.nfaces, 3);
    cr_assert_eq(m.nindices, 10);
    int nv[] = {4, 3, 3}, vv[] = {0, 1, 2, 3, 0, 2, 3, 1, 2, 3};
    for (int i = 0; i < 3; i++)
        cr_assert_eq(m.nverts[i], nv[i]);
    for (int i = 0; i < 10; i++)
        cr_assert_eq(m.verts[i], vv[i], "index %d", i);
    cr_assert_float_eq(m.P[11], 0.5f, 0);
    /* OpenSubdiv's crease tag: one edge, vertices 0 and 1 (0-based), sharpness 2 */
    cr_assert_eq(m.ncreases, 1);
    cr_assert(m.crease_nverts[0] == 2 && m.crease_verts[0] == 0 && m.crease_verts[1] == 1);
    cr_assert_float_eq(m.crease_sharp[0], 2.0f, 0);
    ry_mesh_free(&m);
}

/* A t tag that does not fit its counts, or names a vertex or face that is
 * not there, is an error at its line; hole, corner and interpolateboundary
 * are kept. */
Test(obj, subdivision_tags_are_read_and_checked)
{
    const char *quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    static const struct { const char *tag, *says; } bad[] = {
        {"t crease 3/1/0 0 1 2 5\n", ":6: t crease 3/1/0: the counts"},
        {"t crease 2/1/0 0 9 5\n", ":6: crease vertex 9 does not exist"},
        {"t corner 1/1/0 7 10\n", ":6: corner vertex 7 does not exist"},
        {"t hole 1/0/0 1\n", ":6: hole face 1 does not exist"},
        {"t interpolateboundary 1/0/0 3\n", ":6: interpolateboundary 3"},
        {"t crease 2/1/0 0 x 5\n", ":6: t crease: 2 indices expected"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        char text[256];
        snprintf(text, sizeof text, "%s%s", quad, bad[k].tag);
        ry_mesh m;
        ry_err e = {0};
        cr_expect_neq(parse(text, &m, &e), 0, "%s", bad[k].tag);
        cr_expect(strstr(e.msg, bad[k].says), "%s -> %s", bad[k].tag, e.msg);
    }
    char text[256];
    snprintf(text, sizeof text, "%st hole 1/0/0 0\nt corner 2/1/0 1 2 4.5\n"
             "t interpolateboundary 1/0/0 0\n", quad);
    ry_mesh m;
    ry_err e = {0};
    cr_assert_eq(parse(text, &m, &e), 0, "%s", e.msg);
    cr_expect(m.nholes == 1 && m.holes[0] == 0);
    cr_expect(m.ncorners == 2 && m.corner_verts[0] == 1 && m.corner_verts[1] == 2 &&
              m.corner_sharp[0] == 4.5f && m.corner_sharp[1] == 4.5f);
    cr_expect_eq(m.boundary, RY_BOUNDARY_NONE);
    ry_mesh_free(&m);
}

Test(obj, negative_indices_count_back_from_the_points_so_far)
{
    /* -1 is the latest point at the time of the face, not at the end. */
    const char *text = "v 0 0 0\nv 1 0 0\nv 1 1 0\n"
                       "f -3 -2 -1\n"
                       "v 5 5 5\nvt 0 0\nvn 0 0 1\n"
                       "f -4/-1/-1 -2 -1\n";
    ry_mesh m;
    ry_err e;
    cr_assert_eq(parse(text, &m, &e), 0, "%s", e.msg);
    int vv[] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++)
        cr_assert_eq(m.verts[i], vv[i], "index %d", i);
    ry_mesh_free(&m);
}

Test(obj, forward_references_are_checked_at_the_end)
{
    ry_mesh m;
    ry_err e;
    cr_assert_eq(parse("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", &m, &e), 0, "%s", e.msg);
    ry_mesh_free(&m);
    cr_assert_eq(parse("f 1/2 2/1 3/1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 1\n", &m, &e), 0,
                 "%s", e.msg);
    ry_mesh_free(&m);
    cr_assert_eq(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\nv 2 2 2\nf 1 2 6\n", &m, &e), RY_EINVAL);
    cr_assert(strstr(e.msg, "t.obj:7:") && strstr(e.msg, "6"), "message: %s", e.msg);
    cr_assert_eq(m.nfaces, 0, "failed parse leaves an empty mesh");
}

static void expect_error(const char *text, int code, const char *where)
{
    ry_mesh m;
    ry_err e;
    int rc = parse(text, &m, &e);
    cr_assert_eq(rc, code, "for %s: rc %d (%s)", text, rc, e.msg);
    cr_assert(strstr(e.msg, where), "for %s: message '%s' lacks '%s'", text, e.msg, where);
    cr_assert_eq(m.nfaces, 0);
    cr_assert_null(m.P);
}

Test(obj, errors_name_file_and_line)
{
    expect_error("v 0 0 0\nv 1 0 0\nf 1 2\n", RY_EINVAL, "t.obj:3:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\n# c\nf 1 2 0\n", RY_EPARSE, "t.obj:5:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 -4\n", RY_EINVAL, "t.obj:4:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n", RY_EPARSE, "t.obj:4:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3/x\n", RY_EPARSE, "t.obj:4:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3//1/2\n", RY_EPARSE, "t.obj:4:");
    expect_error("v 0 0\n", RY_EPARSE, "t.obj:1:");
    expect_error("v 0 0 nan\n", RY_EPARSE, "t.obj:1:");
    expect_error("v 0 0 1e999\n", RY_EPARSE, "t.obj:1:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 99999999999999999999\n", RY_EPARSE, "t.obj:4:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 99999999999\n", RY_EINVAL, "t.obj:4:");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 2000000000\n", RY_EINVAL, "t.obj:4:");
    /* texture coordinate and normal references must name lines that exist
     * too (checked at the end for forward references, at once for
     * negative ones), though only the vertices are used */
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/7\n", RY_EINVAL,
                 "t.obj:5: texture coordinate 7 does not exist (there are 1)");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//5 3//1\n", RY_EINVAL,
                 "t.obj:5: normal 5 does not exist (there are 1)");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/1 3/1\n", RY_EINVAL,
                 "t.obj:4: texture coordinate 1 does not exist (there are 0)");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/-2 2/1 3/1\n", RY_EINVAL,
                 "t.obj:5: texture coordinate -2 reaches before the first of 1");
    expect_error("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/0 2/1 3/1\n", RY_EPARSE, "t.obj:5:");
    expect_error("v 0 0 0\n", RY_EPARSE, "no faces");
    expect_error("", RY_EPARSE, "no faces");
}

Test(obj, absurd_face_size_is_refused)
{
    size_t cap = 8 * 70000 + 64, n = 0;
    char *t = malloc(cap);
    n += (size_t)sprintf(t, "v 0 0 0\nf");
    for (int i = 0; i < 70000; i++)
        n += (size_t)sprintf(t + n, " 1");
    ry_mesh m;
    ry_err e = {0};
    cr_assert_eq(ry_obj_parse("big.obj", t, n, &m, &e), RY_ENOMEM, "%s", e.msg);
    cr_assert(strstr(e.msg, "big.obj:2:"), "%s", e.msg);
    free(t);
}

Test(obj, garbage_never_crashes)
{
    /* Random bytes biased toward OBJ tokens; the result only has to be a
     * clean return with a consistent mesh or a message. */
    const char *alpha = "vf/-0123456789. \n#e+tgx\r\t\0";
    unsigned s = 12345;
    char buf[512];
    for (int it = 0; it < 4000; it++) {
        size_t len = (s = s * 1103515245u + 12345u) % sizeof buf;
        for (size_t i = 0; i < len; i++) {
            s = s * 1103515245u + 12345u;
            buf[i] = (s >> 24) % 4 ? alpha[(s >> 16) % 26] : (char)(s >> 8);
        }
        ry_mesh m;
        ry_err e = {0};
        int rc = ry_obj_parse("g.obj", buf, len, &m, &e);
        if (rc == 0) {
            for (int i = 0; i < m.nindices; i++)
                cr_assert(m.verts[i] >= 0 && m.verts[i] < m.npoints);
            ry_mesh_free(&m);
        } else {
            cr_assert(rc < 0 && e.msg[0], "rc %d without message", rc);
        }
    }
}

Test(obj, missing_file_is_an_io_error)
{
    ry_mesh m;
    ry_err e = {0};
    cr_assert_eq(ry_obj_load("/nonexistent/x.obj", &m, &e), RY_EIO);
    cr_assert(strstr(e.msg, "/nonexistent/x.obj"), "%s", e.msg);
}

/* An OBJ is text: reading stops at the first NUL byte, with its place. */
Test(obj, a_file_that_is_not_text_is_an_error_at_its_first_nul)
{
    char *dir = tu_tmpdir("obj_nul");
    cr_assert(dir);
    char path[1300];
    snprintf(path, sizeof path, "%s/m.obj", dir);
    static const char text[] = "v 0 0 0\nv 1 0 0\nv\0 1 1 0\nf 1 2 3\n";
    cr_assert_eq(tu_write_file(path, text, sizeof text - 1), 0);
    ry_mesh m;
    ry_err e = {0};
    cr_assert_eq(ry_obj_load(path, &m, &e), RY_EPARSE);
    char where[1400];
    snprintf(where, sizeof where, "%s:3:2: a NUL byte", path);
    cr_expect(strstr(e.msg, where), "%s", e.msg);
    cr_assert_eq(ry_obj_load("/dev/zero", &m, &e), RY_EPARSE);
    cr_expect(strstr(e.msg, "/dev/zero:1:1: a NUL byte"), "%s", e.msg);
    free(dir);
}

/* Every shared mesh loads, with the face and vertex counts of index.tsv. */
Test(obj, every_shared_mesh_loads_with_indexed_counts)
{
    char *idx = tu_read_file(tu_shared("meshes/index.tsv"), NULL);
    cr_assert_not_null(idx);
    int checked = 0;
    char *save = NULL;
    strtok_r(idx, "\n", &save); /* header */
    for (char *line; (line = strtok_r(NULL, "\n", &save));) {
        char name[128];
        int faces, verts;
        cr_assert_eq(sscanf(line, "%127s %d %d", name, &faces, &verts), 3);
        char rel[256];
        snprintf(rel, sizeof rel, "meshes/%s.obj", name);
        ry_mesh m;
        ry_err e = {0};
        cr_assert_eq(ry_obj_load(tu_shared(rel), &m, &e), 0, "%s: %s", name, e.msg);
        cr_expect_eq(m.nfaces, faces, "%s faces", name);
        cr_expect_eq(m.npoints, verts, "%s vertices", name);
        /* the tags: crease_tags (pairs), corner_tags, hole_faces and
         * boundary_interp (edge-only where the file has no tag, as the
         * index says): columns 15, 19, 20, 21 */
        char *col[24] = {0}, *copy = strdup(line), *cs = NULL;
        int ncol = 0;
        for (char *c = strtok_r(copy, "\t", &cs); c && ncol < 24; c = strtok_r(NULL, "\t", &cs))
            col[ncol++] = c;
        cr_assert_geq(ncol, 21, "%s: %d columns", name, ncol);
        cr_expect_eq(m.ncreases, atoi(col[14]), "%s creases", name);
        cr_expect_eq(m.ncorners, atoi(col[18]), "%s corners", name);
        cr_expect_eq(m.nholes, atoi(col[19]), "%s holes", name);
        ry_boundary want = !strcmp(col[20], "none")              ? RY_BOUNDARY_NONE
                           : !strcmp(col[20], "edge-and-corner") ? RY_BOUNDARY_EDGE_AND_CORNER
                                                                 : RY_BOUNDARY_EDGE_ONLY;
        cr_expect_eq(m.boundary, want, "%s boundary %s", name, col[20]);
        /* OpenSubdiv's shapes crease real edges only */
        int chain, va, vb;
        cr_expect_eq(ry_mesh_crease_gaps(&m, &chain, &va, &vb), 0, "%s: crease %d joins %d and %d",
                     name, chain, va, vb);
        free(copy);
        ry_mesh_free(&m);
        checked++;
    }
    free(idx);
    cr_assert_eq(checked, 44);
}

Test(obj, every_reference_mesh_loads)
{
    DIR *d = opendir(tu_shared("ptex-reference"));
    cr_assert_not_null(d);
    int n = 0;
    for (struct dirent *de; (de = readdir(d));) {
        size_t l = strlen(de->d_name);
        if (l < 5 || strcmp(de->d_name + l - 4, ".obj"))
            continue;
        char rel[512];
        snprintf(rel, sizeof rel, "ptex-reference/%s", de->d_name);
        ry_mesh m;
        ry_err e = {0};
        cr_assert_eq(ry_obj_load(tu_shared(rel), &m, &e), 0, "%s: %s", de->d_name, e.msg);
        cr_assert_gt(m.nfaces, 0);
        ry_mesh_free(&m);
        n++;
    }
    closedir(d);
    cr_assert_eq(n, 12);
}
