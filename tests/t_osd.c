/* t_osd.c: the OpenSubdiv shim against knowledge that does not come from
 * OpenSubdiv: Ptex adjacency from the reference Ptex files, limit-point
 * stencils of Catmull-Clark computed here, finite differences, continuity
 * across shared edges, and the convex-hull property. */
#include <criterion/criterion.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
#include "obj.h"
#include "osd.h"
#include "testutil.h"

/* --- meshes with OpenSubdiv's tag lines ------------------------------------------------ */

typedef struct tmesh {
    char name[96];
    ry_mesh m;
    int ncre, *cre_n, *cre_v;
    float *cre_s;
    int ncor, *cor_v;
    float *cor_s;
    int nhole, *hole;
    ry_osd_boundary bnd;
    ry_osd *osd;
    double diag;
} tmesh;

/* The regression shapes carry creases, corners, holes and boundary rules
 * in `t` lines, which the OBJ reader (rightly) ignores; read them here so
 * the shim sees the shapes as OpenSubdiv's own harness does. */
static void read_tags(tmesh *t, const char *path)
{
    char *text = tu_read_file(path, NULL);
    cr_assert_not_null(text);
    t->bnd = RY_OSD_BOUNDARY_EDGE_ONLY; /* the harness default, meshes/README.md */
    int cap = 4096;
    t->cre_n = malloc(cap * sizeof(int));
    t->cre_v = malloc(2 * cap * sizeof(int));
    t->cre_s = malloc(cap * sizeof(float));
    t->cor_v = malloc(cap * sizeof(int));
    t->cor_s = malloc(cap * sizeof(float));
    t->hole = malloc(cap * sizeof(int));
    char *save = NULL;
    for (char *line = strtok_r(text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        char tag[64];
        int ni, nf, ns, off;
        if (sscanf(line, "t %63s %d/%d/%d%n", tag, &ni, &nf, &ns, &off) != 4)
            continue;
        char *p = line + off;
        int iv[4096];
        float fv[4096];
        for (int i = 0; i < ni; i++)
            iv[i] = (int)strtol(p, &p, 10);
        for (int i = 0; i < nf; i++)
            fv[i] = strtof(p, &p);
        if (strcmp(tag, "crease") == 0)
            for (int k = 0; k < ni / 2; k++) {
                t->cre_n[t->ncre] = 2;
                t->cre_v[2 * t->ncre] = iv[2 * k], t->cre_v[2 * t->ncre + 1] = iv[2 * k + 1];
                t->cre_s[t->ncre++] = nf == 1 ? fv[0] : fv[k];
            }
        else if (strcmp(tag, "corner") == 0)
            for (int k = 0; k < ni; k++)
                t->cor_v[t->ncor] = iv[k], t->cor_s[t->ncor++] = nf == 1 ? fv[0] : fv[k];
        else if (strcmp(tag, "hole") == 0)
            for (int k = 0; k < ni; k++)
                t->hole[t->nhole++] = iv[k];
        else if (strcmp(tag, "interpolateboundary") == 0)
            t->bnd = iv[0] == 0 ? RY_OSD_BOUNDARY_NONE
                     : iv[0] == 1 ? RY_OSD_BOUNDARY_EDGE_AND_CORNER : RY_OSD_BOUNDARY_EDGE_ONLY;
    }
    free(text);
}

static ry_osd_desc desc_of(const tmesh *t, ry_osd_scheme scheme)
{
    ry_osd_desc d = {0};
    d.scheme = scheme;
    d.boundary = t->bnd;
    d.npoints = t->m.npoints;
    d.P = t->m.P;
    d.nfaces = t->m.nfaces;
    d.nverts = t->m.nverts;
    d.verts = t->m.verts;
    d.ncreases = t->ncre, d.crease_nverts = t->cre_n, d.crease_verts = t->cre_v, d.crease_sharp = t->cre_s;
    d.ncorners = t->ncor, d.corner_verts = t->cor_v, d.corner_sharp = t->cor_s;
    d.nholes = t->nhole, d.holes = t->hole;
    return d;
}

/* Loads ../shared/<rel> and builds its surface. */
static tmesh *tm_load(const char *rel, ry_osd_scheme scheme, int tags)
{
    tmesh *t = calloc(1, sizeof *t);
    snprintf(t->name, sizeof t->name, "%s", rel);
    ry_err e = {0};
    cr_assert_eq(ry_obj_load(tu_shared(rel), &t->m, &e), 0, "%s", e.msg);
    t->bnd = RY_OSD_BOUNDARY_EDGE_AND_CORNER;
    if (tags)
        read_tags(t, tu_shared(rel));
    ry_osd_desc d = desc_of(t, scheme);
    cr_assert_eq(ry_osd_new(&d, &t->osd, &e), 0, "%s: %s", rel, e.msg);
    double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
    for (int i = 0; i < t->m.npoints; i++)
        for (int c = 0; c < 3; c++)
            lo[c] = fmin(lo[c], t->m.P[3 * i + c]), hi[c] = fmax(hi[c], t->m.P[3 * i + c]);
    t->diag = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                   (hi[2] - lo[2]) * (hi[2] - lo[2]));
    return t;
}

static void tm_free(tmesh *t)
{
    ry_osd_free(t->osd);
    ry_mesh_free(&t->m);
    free(t->cre_n), free(t->cre_v), free(t->cre_s), free(t->cor_v), free(t->cor_s), free(t->hole);
    free(t);
}

/* Names from meshes/index.tsv with their Ptex face counts; returns the count. */
static int mesh_names(char names[64][64], int ptex[64])
{
    char *idx = tu_read_file(tu_shared("meshes/index.tsv"), NULL);
    cr_assert_not_null(idx);
    int n = 0;
    char *save = NULL;
    strtok_r(idx, "\n", &save);
    for (char *line; n < 64 && (line = strtok_r(NULL, "\n", &save));) {
        int f, v;
        if (sscanf(line, "%63s %d %d %d", names[n], &f, &v, &ptex[n]) == 4)
            n++;
    }
    free(idx);
    return n;
}

static float frand(unsigned *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (float)((*s >> 8) & 0xFFFFFF) / (float)0x1000000;
}

static double dist3(const float *a, const float *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

static void eval1(const tmesh *t, int p, float u, float v, float P[3], float du[3], float dv[3], float d2[9])
{
    int rc = ry_osd_eval(t->osd, p, 1, &u, &v, P, du, dv, d2);
    cr_assert_eq(rc, 0, "%s: eval ptex %d (%g,%g) rc %d", t->name, p, u, v, rc);
}

/* --- numbering and adjacency ------------------------------------------------------------- */

Test(osd, ptex_counts_follow_the_mesh_index)
{
    char names[64][64];
    int ptex[64], n = mesh_names(names, ptex);
    cr_assert_eq(n, 44);
    for (int i = 0; i < n; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "meshes/%.63s.obj", names[i]);
        tmesh *t = tm_load(rel, RY_OSD_CATMARK, 1);
        cr_expect_eq(ry_osd_num_ptex(t->osd), ptex[i], "%s", names[i]);
        cr_expect_eq(ry_osd_is_triangle(t->osd), 0);
        /* Faces map to consecutive runs: one id per quad, n per n-gon. */
        for (int f = 0, next = 0; f < t->m.nfaces; f++) {
            int nv = t->m.nverts[f], k = nv == 4 ? 1 : nv;
            cr_assert_eq(ry_osd_first_ptex(t->osd, f), next, "%s face %d", names[i], f);
            for (int s = 0; s < k; s++) {
                int face, sub;
                ry_osd_ptex_face(t->osd, next + s, &face, &sub);
                cr_assert(face == f && sub == (k == 1 ? -1 : s), "%s ptex %d", names[i], next + s);
            }
            next += k;
        }
        tm_free(t);
    }
}

/* The adjacency a Ptex writer would store equals what the reference
 * library stored in every reference file (ptex-format.md §18). */
Test(osd, adjacency_matches_reference_ptex_files)
{
    const char *names[] = {"cube_u8_rgb_mip", "cube_half_rgb_tanvec", "fan5_f32_rgba_mip",
                           "grid4x4_u16_1ch_mip", "grid4x4_half_rgba_black_periodic", "grid4x4_u8_rgb_edits",
                           "mixed_tri_pent_u8_rgba_mip", "mixed_tri_pent_half_1ch_nomip",
                           "tetra_tri_f32_rgb_mip", "icosa_tri_u8_1ch_mip", "icosa_tri_u16_rgba_nomip"};
    for (size_t k = 0; k < sizeof names / sizeof *names; k++) {
        char rel[256], err[256];
        snprintf(rel, sizeof rel, "ptex-reference/%s.info.json", names[k]);
        json_value *j = json_parse_file(tu_shared(rel), err, sizeof err);
        cr_assert_not_null(j, "%s: %s", rel, err);
        int tri = strcmp(json_str(json_get(j, "meshType")), "triangle") == 0;
        snprintf(rel, sizeof rel, "ptex-reference/%s.obj", names[k]);
        tmesh *t = tm_load(rel, tri ? RY_OSD_LOOP : RY_OSD_CATMARK, 0);
        const json_value *faces = json_get(j, "faces");
        cr_assert_eq(ry_osd_num_ptex(t->osd), (int)json_num(json_get(j, "numFaces"), -1), "%s", names[k]);
        cr_assert_eq(json_len(faces), ry_osd_num_ptex(t->osd));
        cr_assert_eq(ry_osd_is_triangle(t->osd), tri);
        for (int p = 0; p < json_len(faces); p++) {
            const json_value *f = json_at(faces, p);
            int af[4], ae[4], face, sub;
            ry_osd_ptex_adjacency(t->osd, p, af, ae);
            ry_osd_ptex_face(t->osd, p, &face, &sub);
            cr_expect_eq(sub >= 0, json_bool(json_get(f, "subface"), -1), "%s face %d subface flag", names[k], p);
            for (int e = 0; e < 4; e++) {
                int rf = (int)json_num(json_at(json_get(f, "adjfaces"), e), -99);
                int re = (int)json_num(json_at(json_get(f, "adjedges"), e), -99);
                cr_expect(af[e] == rf && ae[e] == re, "%s face %d edge %d: got (%d,%d), reference (%d,%d)",
                          names[k], p, e, af[e], ae[e], rf, re);
            }
        }
        tm_free(t);
        json_free(j);
    }
}

/* --- continuity across shared edges ------------------------------------------------------- */

/* The point at t of edge e, walking the face's boundary counter-clockwise. */
static void edge_uv(int tri, int e, double t, float *u, float *v)
{
    double uv[4][2] = {{t, 0}, {1, t}, {1 - t, 1}, {0, 1 - t}};
    double tv[3][2] = {{t, 0}, {1 - t, t}, {0, 1 - t}};
    *u = (float)(tri ? tv[e][0] : uv[e][0]);
    *v = (float)(tri ? tv[e][1] : uv[e][1]);
}

/* Largest gap, relative to the bounding-box diagonal, between the two
 * sides of every edge of every Ptex face, sampled at several points.  A
 * quad edge facing subfaces is split at its middle: the primary subface's
 * edge 3 takes the first half, the next-lower subface's edge 0 the second
 * (ptex-format.md §18.2). */
static double worst_seam(const tmesh *t, int *nedges)
{
    const double ts[] = {0, 0.1, 0.25, 0.4, 0.5, 0.6, 0.77, 0.9, 1};
    int tri = ry_osd_is_triangle(t->osd), ne = tri ? 3 : 4;
    double worst = 0;
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        if (ry_osd_ptex_is_hole(t->osd, p))
            continue;
        int af[4], ae[4], face, sub;
        ry_osd_ptex_adjacency(t->osd, p, af, ae);
        ry_osd_ptex_face(t->osd, p, &face, &sub);
        for (int e = 0; e < ne; e++) {
            int q = af[e];
            if (q < 0 || ry_osd_ptex_is_hole(t->osd, q))
                continue;
            int qface, qsub;
            ry_osd_ptex_face(t->osd, q, &qface, &qsub);
            (*nedges)++;
            for (size_t i = 0; i < sizeof ts / sizeof *ts; i++) {
                double s = ts[i], tq;
                int qq = q, qe = ae[e];
                if ((sub >= 0) == (qsub >= 0)) {
                    tq = 1 - s;
                } else if (sub >= 0) { /* me: subface; neighbour: whole quad */
                    cr_assert(e == 0 || e == 3, "%s: subface %d edge %d faces a quad", t->name, p, e);
                    tq = e == 3 ? (1 - s) / 2 : 1 - s / 2;
                } else { /* me: whole quad; neighbour: primary subface */
                    cr_assert_eq(qe, 3, "%s: quad %d edge %d meets subface %d edge %d", t->name, p, e, q, qe);
                    if (s <= 0.5) {
                        tq = 1 - 2 * s;
                    } else {
                        int n = t->m.nverts[qface];
                        qq = ry_osd_first_ptex(t->osd, qface) + (qsub + n - 1) % n, qe = 0, tq = 2 - 2 * s;
                        int bf[4], be[4];
                        ry_osd_ptex_adjacency(t->osd, qq, bf, be);
                        cr_assert(bf[0] == p && be[0] == e, "%s: secondary subface %d does not point back at %d",
                                  t->name, qq, p);
                    }
                }
                float u0, v0, u1, v1, P0[3], P1[3];
                edge_uv(tri, e, s, &u0, &v0);
                edge_uv(tri, qe, tq, &u1, &v1);
                eval1(t, p, u0, v0, P0, NULL, NULL, NULL);
                eval1(t, qq, u1, v1, P1, NULL, NULL, NULL);
                double g = dist3(P0, P1) / t->diag;
                if (g > worst)
                    worst = g;
                cr_expect(g <= 1e-6, "%s: ptex %d edge %d t=%g vs ptex %d edge %d: gap %g of the diagonal", t->name,
                          p, e, s, qq, qe, g);
            }
        }
    }
    return worst;
}

Test(osd, limit_positions_agree_across_every_shared_edge)
{
    char names[64][64];
    int ptex[64], n = mesh_names(names, ptex), total = 0;
    double worst = 0;
    for (int i = 0; i < n; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "meshes/%.63s.obj", names[i]);
        tmesh *t = tm_load(rel, RY_OSD_CATMARK, 1);
        int edges = 0;
        worst = fmax(worst, worst_seam(t, &edges));
        cr_assert_gt(edges, 0, "%s has no interior edges?", names[i]);
        total += edges;
        tm_free(t);
    }
    cr_assert_gt(total, 10000);
    cr_log_info("%d shared Ptex edges, largest gap %.3g of the bounding-box diagonal", total, worst);
}

Test(osd, loop_and_bilinear_seams)
{
    const char *loop[] = {"ptex-reference/tetra_tri_f32_rgb_mip.obj", "ptex-reference/icosa_tri_u8_1ch_mip.obj"};
    for (int i = 0; i < 2; i++) {
        tmesh *t = tm_load(loop[i], RY_OSD_LOOP, 0);
        int edges = 0;
        worst_seam(t, &edges);
        cr_assert_eq(edges, 3 * t->m.nfaces, "closed triangle mesh: every edge is shared");
        tm_free(t);
    }
    tmesh *t = tm_load("ptex-reference/mixed_tri_pent_u8_rgba_mip.obj", RY_OSD_BILINEAR, 0);
    int edges = 0;
    worst_seam(t, &edges);
    cr_assert_gt(edges, 0);
    tm_free(t);
}

/* --- orientation: corners are limit points of the right vertices ---------------------------- */

/* Catmull-Clark limit of a smooth interior vertex, from scratch: one
 * subdivision step by the textbook rules (face points, edge points, the
 * new vertex point), then the limit stencil of a vertex of valence n in an
 * all-quad mesh: (n^2 V + 4 sum E + sum F) / (n (n + 5)). */
static void cc_limit(const ry_mesh *m, int v, double out[3])
{
    int fs[64], pos[64], nf = 0;
    for (int f = 0, k = 0; f < m->nfaces; k += m->nverts[f], f++)
        for (int i = 0; i < m->nverts[f]; i++)
            if (m->verts[k + i] == v) {
                cr_assert_lt(nf, 64);
                fs[nf] = k, pos[nf++] = (m->nverts[f] << 16) | i;
            }
    double F[64][3], Q[3] = {0}, R[3] = {0}, E[3] = {0}, SF[3] = {0};
    const float *pv = m->P + 3 * v;
    for (int a = 0; a < nf; a++) {
        int n = pos[a] >> 16;
        for (int c = 0; c < 3; c++) {
            F[a][c] = 0;
            for (int i = 0; i < n; i++)
                F[a][c] += m->P[3 * m->verts[fs[a] + i] + c] / n;
            Q[c] += F[a][c] / nf;
            SF[c] += F[a][c];
        }
    }
    /* Edge (v, w) with w after v in face a is shared with the face b that has w before v. */
    for (int a = 0; a < nf; a++) {
        int n = pos[a] >> 16, i = pos[a] & 0xFFFF, w = m->verts[fs[a] + (i + 1) % n], b = -1;
        for (int c2 = 0; c2 < nf; c2++) {
            int n2 = pos[c2] >> 16, i2 = pos[c2] & 0xFFFF;
            if (m->verts[fs[c2] + (i2 + n2 - 1) % n2] == w)
                b = c2;
        }
        cr_assert_geq(b, 0, "vertex %d is not interior", v);
        for (int c = 0; c < 3; c++) {
            double pw = m->P[3 * w + c];
            R[c] += (pv[c] + pw) / 2 / nf;
            E[c] += (pv[c] + pw + F[a][c] + F[b][c]) / 4;
        }
    }
    double n = nf;
    for (int c = 0; c < 3; c++) {
        double V = (Q[c] + 2 * R[c] + (n - 3) * pv[c]) / n;
        out[c] = (n * n * V + 4 * E[c] + SF[c]) / (n * (n + 5));
    }
}

static void expect_limit(const tmesh *t, int p, float u, float v, int vert)
{
    double L[3];
    float P[3];
    cc_limit(&t->m, vert, L);
    eval1(t, p, u, v, P, NULL, NULL, NULL);
    double d = sqrt((P[0] - L[0]) * (P[0] - L[0]) + (P[1] - L[1]) * (P[1] - L[1]) + (P[2] - L[2]) * (P[2] - L[2]));
    cr_expect(d <= 1e-5 * t->diag, "%s: ptex %d (%g,%g) is %g from the limit of vertex %d", t->name, p, u, v,
              d / t->diag, vert);
}

/* A bumpy 6x6 grid of vertices: the middle face is regular all round, so
 * its corners are the regular limit stencil (1 4 1; 4 16 4; 1 4 1) / 36,
 * which is what cc_limit gives at valence 4.  The middle face is listed
 * starting at its second vertex, so (0,0) must follow the list, not the
 * grid. */
Test(osd, quad_corners_are_limits_of_its_vertices_in_order)
{
    float P[36 * 3];
    int nv[25], vv[100];
    unsigned s = 7;
    for (int j = 0; j < 6; j++)
        for (int i = 0; i < 6; i++) {
            P[3 * (j * 6 + i)] = (float)i + 0.2f * frand(&s);
            P[3 * (j * 6 + i) + 1] = (float)j + 0.2f * frand(&s);
            P[3 * (j * 6 + i) + 2] = frand(&s);
        }
    for (int j = 0, f = 0; j < 5; j++)
        for (int i = 0; i < 5; i++, f++) {
            int q[4] = {j * 6 + i, j * 6 + i + 1, (j + 1) * 6 + i + 1, (j + 1) * 6 + i};
            int r = f == 12 ? 1 : 0;
            nv[f] = 4;
            for (int k = 0; k < 4; k++)
                vv[4 * f + k] = q[(k + r) % 4];
        }
    tmesh t = {.name = "grid", .bnd = RY_OSD_BOUNDARY_EDGE_AND_CORNER};
    t.m.P = P, t.m.npoints = 36, t.m.nfaces = 25, t.m.nverts = nv, t.m.verts = vv, t.diag = 7;
    ry_osd_desc d = desc_of(&t, RY_OSD_CATMARK);
    ry_err e;
    cr_assert_eq(ry_osd_new(&d, &t.osd, &e), 0, "%s", e.msg);
    /* The regular stencil written out, as a check on cc_limit itself. */
    int c = vv[48];
    double L[3], R = 0;
    cc_limit(&t.m, c, L);
    int w[9] = {1, 4, 1, 4, 16, 4, 1, 4, 1};
    for (int dj = -1, k = 0; dj <= 1; dj++)
        for (int di = -1; di <= 1; di++, k++)
            R += w[k] * P[3 * (c + dj * 6 + di) + 2] / 36.0;
    cr_assert_float_eq(L[2], R, 1e-6);
    const float cu[4] = {0, 1, 1, 0}, cv[4] = {0, 0, 1, 1};
    for (int k = 0; k < 4; k++)
        expect_limit(&t, 12, cu[k], cv[k], vv[48 + k]);
    /* u runs from the 1st vertex toward the 2nd. */
    float Pm[3], du[3], dv[3];
    eval1(&t, 12, 0.5f, 0.5f, Pm, du, dv, NULL);
    const float *a = P + 3 * vv[48], *b = P + 3 * vv[49], *z = P + 3 * vv[51];
    cr_assert_gt(du[0] * (b[0] - a[0]) + du[1] * (b[1] - a[1]) + du[2] * (b[2] - a[2]), 0);
    cr_assert_gt(dv[0] * (z[0] - a[0]) + dv[1] * (z[1] - a[1]) + dv[2] * (z[2] - a[2]), 0);
    ry_osd_free(t.osd);
}

/* Closed meshes without tags, so every vertex is smooth and interior:
 * quad corners and subface origins against cc_limit, including
 * extraordinary vertices of valence 3 to 6 and triangle and pentagon
 * subfaces. */
Test(osd, corners_and_subface_origins_are_vertex_limits)
{
    const char *meshes[] = {"meshes/catmark_cube.obj", "meshes/catmark_pyramid.obj",
                            "meshes/catmark_gregory_test8.obj", "meshes/catmark_toroidal_tet.obj",
                            "ptex-reference/cube_u8_rgb_mip.obj"};
    const float cu[4] = {0, 1, 1, 0}, cv[4] = {0, 0, 1, 1};
    int subfaces = 0;
    for (int i = 0; i < 5; i++) {
        tmesh *t = tm_load(meshes[i], RY_OSD_CATMARK, 0);
        for (int f = 0, k = 0; f < t->m.nfaces; k += t->m.nverts[f], f++) {
            int n = t->m.nverts[f], p = ry_osd_first_ptex(t->osd, f);
            if (n == 4)
                for (int c = 0; c < 4; c++)
                    expect_limit(t, p, cu[c], cv[c], t->m.verts[k + c]);
            else
                for (int c = 0; c < n; c++, subfaces++)
                    expect_limit(t, p + c, 0, 0, t->m.verts[k + c]);
        }
        tm_free(t);
    }
    cr_assert_gt(subfaces, 10);
}

/* --- derivatives against finite differences ------------------------------------------------- */

/* Central differences at the centres of 1/64 cells with a step well inside
 * the cell: patches never get smaller than that (isolation level 6), so
 * the stencil stays on one polynomial (or one Gregory patch).  P and its
 * derivatives come back as floats, hence a 2 % tolerance; a factor of 2
 * (the OpenSubdiv 3.5.0 subface bug) is far outside it. */
static void check_derivatives(const tmesh *t, int p, float u, float v, int *checked)
{
    const float h = 1.0f / 512;
    float P[3], du[3], dv[3], d2[9], Pa[3], Pb[3], Da[3], Db[3], Ea[3], Eb[3];
    eval1(t, p, u, v, P, du, dv, d2);
    double scale = 0;
    for (int c = 0; c < 3; c++)
        scale = fmax(scale, fmax(fabs(du[c]), fabs(dv[c])));
    struct {
        const char *what;
        float du, dv;
        int src; /* 0 P, 1 dPdu, 2 dPdv */
        const float *an;
    } cases[] = {{"dPdu", h, 0, 0, du}, {"dPdv", 0, h, 0, dv}, {"Puu", h, 0, 1, d2},
                 {"Puv", 0, h, 1, d2 + 3}, {"Pvu", h, 0, 2, d2 + 3}, {"Pvv", 0, h, 2, d2 + 6}};
    for (int k = 0; k < 6; k++) {
        float *Va = cases[k].src == 0 ? Pa : Da, *Vb = cases[k].src == 0 ? Pb : Db;
        float *outa = cases[k].src == 2 ? Ea : Va, *outb = cases[k].src == 2 ? Eb : Vb;
        eval1(t, p, u + cases[k].du, v + cases[k].dv, cases[k].src == 0 ? Pa : NULL,
              cases[k].src == 1 ? Da : NULL, cases[k].src == 2 ? Ea : NULL, NULL);
        eval1(t, p, u - cases[k].du, v - cases[k].dv, cases[k].src == 0 ? Pb : NULL,
              cases[k].src == 1 ? Db : NULL, cases[k].src == 2 ? Eb : NULL, NULL);
        double err = 0, mag = 0;
        for (int c = 0; c < 3; c++) {
            double fd = (outa[c] - outb[c]) / (2.0 * h);
            err = fmax(err, fabs(fd - cases[k].an[c]));
            mag = fmax(mag, fabs(cases[k].an[c]));
        }
        double tol = 0.02 * mag + (k < 2 ? 1e-3 : 3e-3) * scale;
        cr_expect(err <= tol, "%s: ptex %d (%g,%g) %s off by %g (magnitude %g, tolerance %g)", t->name, p, u, v,
                  cases[k].what, err, mag, tol);
        (*checked)++;
    }
}

static void derivative_sweep(const tmesh *t, unsigned seed, int per_face, int subfaces_only, int *checked)
{
    int tri = ry_osd_is_triangle(t->osd);
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        int face, sub;
        ry_osd_ptex_face(t->osd, p, &face, &sub);
        if (ry_osd_ptex_is_hole(t->osd, p) || (subfaces_only && sub < 0))
            continue;
        for (int k = 0; k < per_face; k++) {
            int i = 1 + (int)(frand(&seed) * 61), j = 1 + (int)(frand(&seed) * 61);
            if (tri && i + j > 61) /* an upright cell: its centroid, away from every cell edge */
                i = 62 - i, j = 62 - j;
            float u = tri ? (i + 1.0f / 3) / 64 : (i + 0.5f) / 64, v = tri ? (j + 1.0f / 3) / 64 : (j + 0.5f) / 64;
            check_derivatives(t, p, u, v, checked);
        }
    }
}

Test(osd, quad_derivatives_match_finite_differences)
{
    const char *meshes[] = {"meshes/catmark_torus.obj", "meshes/catmark_cube.obj", "meshes/catmark_xord_interior.obj",
                            "meshes/catmark_single_crease.obj", "meshes/catmark_edgecorner.obj",
                            "meshes/catmark_flap.obj"};
    int checked = 0;
    for (int i = 0; i < 6; i++) {
        tmesh *t = tm_load(meshes[i], RY_OSD_CATMARK, 1);
        derivative_sweep(t, 11u + i, 3, 0, &checked);
        tm_free(t);
    }
    cr_assert_gt(checked, 1000);
}

/* Fails if the shim stops correcting OpenSubdiv 3.5.0's subface scaling. */
Test(osd, subface_derivatives_match_finite_differences)
{
    const char *meshes[] = {"meshes/catmark_nonquads.obj", "meshes/catmark_pyramid.obj",
                            "meshes/catmark_gregory_test8.obj", "meshes/catmark_val2_interior.obj",
                            "ptex-reference/mixed_tri_pent_u8_rgba_mip.obj"};
    int checked = 0;
    for (int i = 0; i < 5; i++) {
        tmesh *t = tm_load(meshes[i], RY_OSD_CATMARK, 1);
        derivative_sweep(t, 5u + i, 4, 1, &checked);
        tm_free(t);
    }
    cr_assert_gt(checked, 500);
}

Test(osd, loop_derivatives_match_finite_differences)
{
    const char *meshes[] = {"ptex-reference/tetra_tri_f32_rgb_mip.obj", "ptex-reference/icosa_tri_u8_1ch_mip.obj"};
    int checked = 0;
    for (int i = 0; i < 2; i++) {
        tmesh *t = tm_load(meshes[i], RY_OSD_LOOP, 0);
        derivative_sweep(t, 3u + i, 8, 0, &checked);
        tm_free(t);
    }
    cr_assert_gt(checked, 500);
}

/* A planar mesh has a planar limit surface with the plane's normal. */
Test(osd, planar_mesh_stays_planar)
{
    tmesh *t = tm_load("ptex-reference/grid4x4_u16_1ch_mip.obj", RY_OSD_CATMARK, 0);
    unsigned s = 1;
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++)
        for (int k = 0; k < 10; k++) {
            float P[3], du[3], dv[3];
            eval1(t, p, frand(&s), frand(&s), P, du, dv, NULL);
            cr_assert_float_eq(P[2], t->m.P[2], 1e-6);
            cr_assert_float_eq(du[2], 0, 1e-5);
            cr_assert_float_eq(dv[2], 0, 1e-5);
            cr_assert_gt(du[0] * dv[1] - du[1] * dv[0], 0, "counter-clockwise faces face +z");
        }
    tm_free(t);
}

/* --- hull ------------------------------------------------------------------------------------ */

/* Points evaluated over random rectangles lie in the box of the hull. */
static int check_hull(const tmesh *t, unsigned seed)
{
    int tri = ry_osd_is_triangle(t->osd), cap = 1024, checked = 0;
    float *pts = malloc(3 * sizeof(float) * cap);
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        if (ry_osd_ptex_is_hole(t->osd, p)) {
            cr_assert_eq(ry_osd_hull(t->osd, p, 0, 1, 0, 1, pts, cap), 0);
            continue;
        }
        for (int r = 0; r < 4; r++) {
            float u0 = 0, u1 = 1, v0 = 0, v1 = 1;
            while (r) { /* on triangles, a rectangle that reaches into the face */
                float a = frand(&seed), b = frand(&seed) * (r == 3 ? 0.05f : 1.0f);
                u0 = a * (1 - b), u1 = u0 + b;
                a = frand(&seed), b = frand(&seed) * (r == 3 ? 0.05f : 1.0f);
                v0 = a * (1 - b), v1 = v0 + b;
                if (!tri || u0 + v0 < 0.95f)
                    break;
            }
            int n = ry_osd_hull(t->osd, p, u0, u1, v0, v1, pts, cap);
            if (n > cap) {
                cap = n;
                pts = realloc(pts, 3 * sizeof(float) * cap);
                cr_assert_eq(ry_osd_hull(t->osd, p, u0, u1, v0, v1, pts, cap), n);
            }
            cr_assert_gt(n, 0, "%s: ptex %d has an empty hull", t->name, p);
            float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
            for (int i = 0; i < n; i++)
                for (int c = 0; c < 3; c++)
                    lo[c] = fminf(lo[c], pts[3 * i + c]), hi[c] = fmaxf(hi[c], pts[3 * i + c]);
            double tol = 1e-6 * t->diag;
            for (int j = 0; j <= 6; j++)
                for (int i = 0; i <= 6; i++) {
                    float u = u0 + (u1 - u0) * i / 6, v = v0 + (v1 - v0) * j / 6;
                    if (i > 0 && i < 6 && j > 0 && j < 6) /* jitter inside, keep the border exact */
                        u += (u1 - u0) / 12 * (frand(&seed) - 0.5f), v += (v1 - v0) / 12 * (frand(&seed) - 0.5f);
                    if (tri && u + v > 1)
                        continue;
                    float P[3];
                    eval1(t, p, u, v, P, NULL, NULL, NULL);
                    for (int c = 0; c < 3; c++)
                        cr_expect(P[c] >= lo[c] - tol && P[c] <= hi[c] + tol,
                                  "%s: ptex %d [%g,%g]x[%g,%g] point (%g,%g) axis %d: %g outside [%g,%g]", t->name,
                                  p, u0, u1, v0, v1, u, v, c, P[c], lo[c], hi[c]);
                    checked++;
                }
        }
    }
    free(pts);
    return checked;
}

Test(osd, hull_contains_the_surface_on_every_shape)
{
    char names[64][64];
    int ptex[64], n = mesh_names(names, ptex), checked = 0;
    for (int i = 0; i < n; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "meshes/%.63s.obj", names[i]);
        tmesh *t = tm_load(rel, RY_OSD_CATMARK, 1);
        checked += check_hull(t, 99u + i);
        tm_free(t);
    }
    const char *loop[] = {"ptex-reference/tetra_tri_f32_rgb_mip.obj", "ptex-reference/icosa_tri_u8_1ch_mip.obj"};
    for (int i = 0; i < 2; i++) {
        tmesh *t = tm_load(loop[i], RY_OSD_LOOP, 0);
        checked += check_hull(t, 7u + i);
        tm_free(t);
    }
    tmesh *t = tm_load("ptex-reference/mixed_tri_pent_u8_rgba_mip.obj", RY_OSD_BILINEAR, 0);
    checked += check_hull(t, 3);
    tm_free(t);
    cr_assert_gt(checked, 100000);
}

/* A Loop face's hull over a small rectangle shrinks with the rectangle
 * too: each quartic patch it reaches is cut to the part inside and
 * bounded there (the same polynomial's Bezier net), where it used to be
 * bounded whole.  On the icosahedron every vertex is extraordinary, so a
 * face is several adaptive patches, the largest half the face across:
 * a 1/64 rectangle in the middle reached one of those and was bounded by
 * it, which no eye split could shrink.  Now its hull spans well under a
 * tenth of the face's. */
static double hull_extent(const float *pts, int n)
{
    double ext = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            ext = fmax(ext, dist3(pts + 3 * i, pts + 3 * j));
    return ext;
}

Test(osd, hull_of_part_of_a_loop_face_shrinks_with_it)
{
    tmesh *t = tm_load("ptex-reference/icosa_tri_u8_1ch_mip.obj", RY_OSD_LOOP, 0);
    int cap = 4096;
    float *pts = malloc(3 * sizeof(float) * cap);
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        int n = ry_osd_hull(t->osd, p, 0, 1, 0, 1, pts, cap);
        cr_assert(n > 0 && n <= cap);
        double whole = hull_extent(pts, n);
        n = ry_osd_hull(t->osd, p, 0.3f, 0.3f + 1.0f / 64, 0.3f, 0.3f + 1.0f / 64, pts, cap);
        cr_assert(n > 0 && n <= cap);
        double part = hull_extent(pts, n);
        cr_expect_lt(part, whole / 10, "ptex %d: a 1/64 rectangle's hull spans %g of %g", p, part,
                     whole);
    }
    free(pts);
    tm_free(t);
}

/* On an all-regular mesh every face is one bicubic patch: its hull is 16
 * Bezier points, and over a small rectangle it shrinks with it. */
Test(osd, hull_of_a_regular_patch_is_tight)
{
    tmesh *t = tm_load("meshes/catmark_torus.obj", RY_OSD_CATMARK, 0);
    float pts[3 * 64];
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        cr_assert_eq(ry_osd_hull(t->osd, p, 0, 1, 0, 1, pts, 64), 16);
        cr_assert_eq(ry_osd_hull(t->osd, p, 0.25f, 0.25f + 1.0f / 64, 0.5f, 0.5f + 1.0f / 64, pts, 64), 16);
        double ext = 0;
        for (int i = 0; i < 16; i++)
            for (int j = 0; j < 16; j++)
                ext = fmax(ext, dist3(pts + 3 * i, pts + 3 * j));
        /* The torus faces are about diag/6 across; 1/64 of that with some slack. */
        cr_assert_lt(ext, t->diag / 6 / 64 * 3, "ptex %d: hull of a 1/64 square spans %g", p, ext);
    }
    cr_assert_eq(ry_osd_hull(t->osd, 0, 0, 1, 0, 1, pts, 4), 16, "the count does not depend on the buffer");
    cr_assert_lt(ry_osd_hull(t->osd, -1, 0, 1, 0, 1, pts, 4), 0);
    tm_free(t);
}

/* --- holes, boundaries, bad input ----------------------------------------------------------- */

Test(osd, holes_have_no_surface)
{
    tmesh *t = tm_load("meshes/catmark_hole_test1.obj", RY_OSD_CATMARK, 1);
    cr_assert_eq(t->nhole, 1);
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        int face;
        ry_osd_ptex_face(t->osd, p, &face, NULL);
        float u = 0.5f, v = 0.5f, P[3];
        int hole = face == t->hole[0];
        cr_assert_eq(ry_osd_ptex_is_hole(t->osd, p), hole);
        cr_assert_eq(ry_osd_eval(t->osd, p, 1, &u, &v, P, NULL, NULL, NULL), hole ? RY_EINVAL : 0);
    }
    tm_free(t);
}

/* With boundary NONE a face has no surface when it touches a boundary
 * vertex, unless every boundary edge at that vertex is an infinitely sharp
 * crease: Sdc's VTX_BOUNDARY_NONE documentation says boundary faces are
 * brought back by sharpening their boundary; in 3.5.0 sharp boundary
 * edges do it, a sharp corner tag alone does not (checked below). */
/* Checks which faces boundary "none" drops; returns how many it should. */
static int check_boundary_none(const tmesh *t)
{
    int np = t->m.npoints, *deg = calloc((size_t)np * (size_t)np, sizeof(int)), holes = 0;
    for (int f = 0, k = 0; f < t->m.nfaces; k += t->m.nverts[f], f++)
        for (int i = 0; i < t->m.nverts[f]; i++) {
            int a = t->m.verts[k + i], b = t->m.verts[k + (i + 1) % t->m.nverts[f]];
            deg[a * np + b]++, deg[b * np + a]++;
        }
    for (int f = 0, k = 0; f < t->m.nfaces; k += t->m.nverts[f], f++) {
        int hole = 0;
        for (int i = 0; i < t->m.nverts[f]; i++) {
            int a = t->m.verts[k + i], soft = 0;
            for (int b = 0; b < np; b++)
                if (deg[a * np + b] == 1) {
                    int creased = 0;
                    for (int c = 0; c < t->ncre; c++) {
                        int x = t->cre_v[2 * c], y = t->cre_v[2 * c + 1];
                        creased |= ((x == a && y == b) || (x == b && y == a)) && t->cre_s[c] >= 10;
                    }
                    soft |= !creased;
                }
            hole |= soft;
        }
        cr_expect_eq(ry_osd_ptex_is_hole(t->osd, ry_osd_first_ptex(t->osd, f)), hole, "%s face %d", t->name, f);
        holes += hole;
    }
    free(deg);
    return holes;
}

Test(osd, boundary_none_drops_boundary_faces)
{
    tmesh *t = tm_load("meshes/catmark_edgenone.obj", RY_OSD_CATMARK, 1);
    cr_assert_eq(t->bnd, RY_OSD_BOUNDARY_NONE);
    cr_assert_gt(check_boundary_none(t), 0, "no face was expected to drop: the check saw nothing");
    /* Sharp corners on every boundary vertex change nothing... */
    ry_osd_free(t->osd);
    t->ncor = 0, t->ncre = 0;
    for (int v = 0; v < t->m.npoints; v++)
        if (v % 16 < 4 || v % 16 >= 12 || v % 4 == 0 || v % 4 == 3)
            t->cor_v[t->ncor] = v, t->cor_s[t->ncor++] = 10;
    ry_osd_desc d = desc_of(t, RY_OSD_CATMARK);
    ry_err e;
    cr_assert_eq(ry_osd_new(&d, &t->osd, &e), 0, "%s", e.msg);
    cr_assert_gt(check_boundary_none(t), 0, "corners: no face was expected to drop");
    /* ...while inf-sharp creases on every boundary edge bring every face back. */
    ry_osd_free(t->osd);
    t->ncor = 0;
    for (int f = 0, k = 0; f < t->m.nfaces; k += t->m.nverts[f], f++)
        for (int i = 0; i < 4; i++) {
            int a = t->m.verts[k + i], b = t->m.verts[k + (i + 1) % 4];
            int ba = a % 16 < 4 || a % 16 >= 12 || a % 4 == 0 || a % 4 == 3;
            int bb = b % 16 < 4 || b % 16 >= 12 || b % 4 == 0 || b % 4 == 3;
            if (ba && bb && (a % 4 == b % 4 ? a % 4 == 0 || a % 4 == 3 : a % 16 / 4 == 0 || a % 16 / 4 == 3)) {
                t->cre_n[t->ncre] = 2, t->cre_v[2 * t->ncre] = a, t->cre_v[2 * t->ncre + 1] = b;
                t->cre_s[t->ncre++] = 10;
            }
        }
    cr_assert_eq(t->ncre, 48, "the 48 boundary edges of four 3x3 grids");
    d = desc_of(t, RY_OSD_CATMARK);
    cr_assert_eq(ry_osd_new(&d, &t->osd, &e), 0, "%s", e.msg);
    cr_assert_eq(check_boundary_none(t), 0, "creased: every face was expected back");
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++)
        cr_expect_not(ry_osd_ptex_is_hole(t->osd, p), "sharp boundary brings face %d back", p);
    tm_free(t);
}

static void expect_einval(ry_osd_desc *d, const char *what)
{
    ry_osd *o = (ry_osd *)1;
    ry_err e = {0};
    cr_assert_eq(ry_osd_new(d, &o, &e), RY_EINVAL, "%s", what);
    cr_assert_null(o);
    cr_assert(strstr(e.msg, what), "message '%s' lacks '%s'", e.msg, what);
}

Test(osd, bad_input_is_einval_with_a_message)
{
    float P[5 * 3] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 2, 0};
    int nv[2] = {4, 3}, vv[7] = {0, 1, 2, 3, 1, 4, 2};
    ry_osd_desc d = {.scheme = RY_OSD_CATMARK, .npoints = 5, .P = P, .nfaces = 2, .nverts = nv, .verts = vv};
    ry_osd *o;
    ry_err e;
    cr_assert_eq(ry_osd_new(&d, &o, &e), 0, "%s", e.msg);
    ry_osd_free(o);
    vv[5] = 5;
    expect_einval(&d, "face 1 vertex 1 is 5");
    vv[5] = -1;
    expect_einval(&d, "face 1 vertex 1 is -1");
    vv[5] = 4;
    nv[1] = 2;
    d.nfaces = 2;
    expect_einval(&d, "face 1 has 2 vertices");
    nv[1] = 3;
    d.scheme = RY_OSD_LOOP;
    expect_einval(&d, "Loop needs triangles, face 0");
    d.scheme = RY_OSD_CATMARK;
    int cn[1] = {2}, cv[2] = {0, 1};
    float cs[1] = {NAN};
    d.ncreases = 1, d.crease_nverts = cn, d.crease_verts = cv, d.crease_sharp = cs;
    expect_einval(&d, "crease 0");
    cs[0] = 2;
    cv[1] = 9;
    expect_einval(&d, "crease 0 vertex 9");
    cv[1] = 1;
    int holes[1] = {2};
    d.nholes = 1, d.holes = holes;
    expect_einval(&d, "hole 0 names face 2");
    holes[0] = 1;
    int corners[1] = {7};
    float csharp[1] = {1};
    d.ncorners = 1, d.corner_verts = corners, d.corner_sharp = csharp;
    expect_einval(&d, "corner 0 vertex 7");
    corners[0] = 0;
    P[4] = INFINITY;
    expect_einval(&d, "point 1");
    P[4] = 0;
    cr_assert_eq(ry_osd_new(&d, &o, &e), 0, "creases, corners and holes together: %s", e.msg);
    float u = 0.5f, v = 0.5f, out[3];
    cr_assert_eq(ry_osd_eval(o, 99, 1, &u, &v, out, NULL, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval(o, -1, 1, &u, &v, out, NULL, NULL, NULL), RY_EINVAL);
    ry_osd_free(o);
}

/* --- threads --------------------------------------------------------------------------------- */

typedef struct job {
    const tmesh *t;
    float *out;
} job;

static void *eval_all(void *arg)
{
    job *j = arg;
    float u[17 * 17], v[17 * 17];
    for (int k = 0; k < 17 * 17; k++)
        u[k] = (k % 17) / 16.0f, v[k] = (float)(k / 17) / 16.0f;
    for (int p = 0; p < ry_osd_num_ptex(j->t->osd); p++)
        if (ry_osd_eval(j->t->osd, p, 17 * 17, u, v, j->out + (size_t)p * 17 * 17 * 9,
                        j->out + (size_t)p * 17 * 17 * 9 + 17 * 17 * 3, j->out + (size_t)p * 17 * 17 * 9 + 17 * 17 * 6,
                        NULL))
            return arg;
    return NULL;
}

Test(osd, concurrent_evaluation_gives_the_same_bits)
{
    tmesh *t = tm_load("meshes/catmark_car.obj", RY_OSD_CATMARK, 1);
    size_t n = (size_t)ry_osd_num_ptex(t->osd) * 17 * 17 * 9;
    job j[3];
    pthread_t th[2];
    for (int k = 0; k < 3; k++)
        j[k].t = t, j[k].out = calloc(n, sizeof(float));
    cr_assert_null(eval_all(&j[0]));
    for (int k = 0; k < 2; k++)
        pthread_create(&th[k], NULL, eval_all, &j[k + 1]);
    for (int k = 0; k < 2; k++) {
        void *r;
        pthread_join(th[k], &r);
        cr_assert_null(r);
        cr_assert_eq(memcmp(j[0].out, j[k + 1].out, n * sizeof(float)), 0);
    }
    for (int k = 0; k < 3; k++)
        free(j[k].out);
    tm_free(t);
}

/* Arbitrary topology (repeated vertices, edges used three times, faces
 * folded onto each other) builds or fails cleanly, and what builds
 * evaluates and bounds. */
Test(osd, random_topology_never_crashes)
{
    unsigned s = 2024;
    float P[3 * 12];
    for (int i = 0; i < 36; i++)
        P[i] = frand(&s);
    int built = 0, iters = getenv("OSD_FUZZ_ITERS") ? atoi(getenv("OSD_FUZZ_ITERS")) : 300;
    for (int it = 0; it < iters; it++) {
        int nf = 1 + (int)(frand(&s) * 8), nv[8], vv[64], k = 0;
        for (int f = 0; f < nf; f++) {
            nv[f] = 3 + (int)(frand(&s) * 4);
            for (int i = 0; i < nv[f]; i++)
                vv[k++] = (int)(frand(&s) * (it % 2 ? 12 : 6));
        }
        ry_osd_desc d = {.scheme = it % 3 == 0 ? RY_OSD_BILINEAR : RY_OSD_CATMARK,
                         .boundary = (ry_osd_boundary)(it % 3), .npoints = 12, .P = P, .nfaces = nf,
                         .nverts = nv, .verts = vv};
        ry_osd *o;
        ry_err e = {0};
        int rc = ry_osd_new(&d, &o, &e);
        if (rc) {
            cr_assert(rc < 0 && e.msg[0]);
            continue;
        }
        float pts[3 * 256], u[3] = {0, 0.5f, 1}, v[3] = {0.3f, 0.5f, 1}, out[9], du[9], dv[9], d2[27];
        for (int p = 0; p < ry_osd_num_ptex(o); p++) {
            if (ry_osd_ptex_is_hole(o, p))
                continue;
            cr_assert_eq(ry_osd_eval(o, p, 3, u, v, out, du, dv, d2), 0);
            cr_assert_geq(ry_osd_hull(o, p, 0.2f, 0.7f, 0, 1, pts, 256), 0);
        }
        ry_osd_free(o);
        built++;
    }
    cr_assert_gt(built, iters / 2);
}

/* With boundary EDGE_ONLY a valence-2 corner is smooth: the boundary is the
 * cubic B-spline of the boundary polygon, whose limit at a vertex is
 * (prev + 4 v + next) / 6.  OpenSubdiv's legacy sharp-corner patches
 * (on by default) would put the corner at v itself. */
Test(osd, edge_only_corners_are_smooth)
{
    tmesh *t = tm_load("meshes/catmark_flap.obj", RY_OSD_CATMARK, 1);
    cr_assert_eq(t->bnd, RY_OSD_BOUNDARY_EDGE_ONLY);
    const float cu[4] = {0, 1, 1, 0}, cv[4] = {0, 0, 1, 1};
    int corners = 0;
    for (int f = 0; f < t->m.nfaces; f++) {
        const int *q = t->m.verts + 4 * f;
        cr_assert_eq(t->m.nverts[f], 4);
        for (int c = 0; c < 4; c++) {
            int users = 0;
            for (int i = 0; i < t->m.nindices; i++)
                users += t->m.verts[i] == q[c];
            if (users != 1)
                continue;
            const float *a = t->m.P + 3 * q[(c + 3) % 4], *v = t->m.P + 3 * q[c], *b = t->m.P + 3 * q[(c + 1) % 4];
            float P[3], L[3];
            for (int k = 0; k < 3; k++)
                L[k] = (a[k] + 4 * v[k] + b[k]) / 6;
            eval1(t, f, cu[c], cv[c], P, NULL, NULL, NULL);
            cr_expect_lt(dist3(P, L), 1e-5 * t->diag, "face %d corner %d: %g from the smooth limit", f, c,
                         dist3(P, L) / t->diag);
            corners++;
        }
    }
    cr_assert_gt(corners, 0);
    tm_free(t);
}

/* OpenSubdiv fills derivative weights only for whole orders; asking for
 * one output alone must still give it. */
Test(osd, outputs_do_not_depend_on_which_others_are_asked_for)
{
    tmesh *t = tm_load("meshes/catmark_nonquads.obj", RY_OSD_CATMARK, 1);
    float u[5] = {0.1f, 0.3f, 0.5f, 0.7f, 0.93f}, v[5] = {0.2f, 0.9f, 0.5f, 0.05f, 0.6f};
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        float P[15], du[15], dv[15], d2[45], x[45];
        cr_assert_eq(ry_osd_eval(t->osd, p, 5, u, v, P, du, dv, d2), 0);
        cr_assert_eq(ry_osd_eval(t->osd, p, 5, u, v, x, NULL, NULL, NULL), 0);
        cr_assert_eq(memcmp(x, P, sizeof P), 0);
        cr_assert_eq(ry_osd_eval(t->osd, p, 5, u, v, NULL, x, NULL, NULL), 0);
        cr_assert_eq(memcmp(x, du, sizeof du), 0);
        cr_assert_eq(ry_osd_eval(t->osd, p, 5, u, v, NULL, NULL, x, NULL), 0);
        cr_assert_eq(memcmp(x, dv, sizeof dv), 0);
        cr_assert_eq(ry_osd_eval(t->osd, p, 5, u, v, NULL, NULL, NULL, x), 0);
        cr_assert_eq(memcmp(x, d2, sizeof d2), 0);
    }
    tm_free(t);
}

/* --- grids ------------------------------------------------------------------------------------- */

typedef struct gstats {
    long grids, fast, points;
    long fast_sub; /* separable grids on subfaces of non-quads (derivatives halved) */
    double worst; /* largest difference from ry_osd_eval, relative to the diagonal */
} gstats;

/* Evaluates the (nu+1) x (nv+1) grid u = u0 + i du, v = v0 + j dv (last
 * ones exactly u1, v1) with ry_osd_eval_grid and point by point with
 * ry_osd_eval, and compares all three outputs. */
static void check_grid(const tmesh *t, int p, int nu, int nv, float u0, float u1, float v0, float v1, gstats *st)
{
    size_t n = (size_t)(nu + 1) * (size_t)(nv + 1);
    float *u = malloc(sizeof(float) * (size_t)(nu + 1)), *v = malloc(sizeof(float) * (size_t)(nv + 1));
    float *pu = malloc(sizeof(float) * n), *pv = malloc(sizeof(float) * n);
    float *G = malloc(sizeof(float) * 9 * n), *R = malloc(sizeof(float) * 9 * n);
    float du = nu ? (u1 - u0) / (float)nu : 0, dv = nv ? (v1 - v0) / (float)nv : 0;
    for (int i = 0; i <= nu; i++)
        u[i] = i == nu ? u1 : u0 + (float)i * du;
    for (int j = 0; j <= nv; j++)
        v[j] = j == nv ? v1 : v0 + (float)j * dv;
    for (size_t k = 0; k < n; k++)
        pu[k] = u[k % (size_t)(nu + 1)], pv[k] = v[k / (size_t)(nu + 1)];
    cr_assert_eq(ry_osd_eval_grid(t->osd, p, nu, nv, u, v, G, G + 3 * n, G + 6 * n), 0, "%s: grid on ptex %d",
                 t->name, p);
    cr_assert_eq(ry_osd_eval(t->osd, p, (int)n, pu, pv, R, R + 3 * n, R + 6 * n, NULL), 0);
    double tol = 1e-6 * t->diag;
    for (size_t k = 0; k < 9 * n; k++) {
        double e = fabs((double)G[k] - (double)R[k]);
        st->worst = fmax(st->worst, e / t->diag);
        if (e > tol) {
            size_t q = k % (3 * n) / 3;
            cr_assert_fail("%s: ptex %d %dx%d grid [%g,%g]x[%g,%g]%s: %s at (%g,%g) axis %d is %.9g, pointwise %.9g",
                           t->name, p, nu + 1, nv + 1, u0, u1, v0, v1,
                           ry_osd_grid_is_separable(t->osd, p, nu, nv, u, v) ? " (separable)" : "",
                           k < 3 * n ? "P" : k < 6 * n ? "dPdu" : "dPdv", pu[q], pv[q], (int)(k % 3), G[k], R[k]);
        }
    }
    st->grids++;
    st->points += (long)n;
    int fast = ry_osd_grid_is_separable(t->osd, p, nu, nv, u, v), sub;
    ry_osd_ptex_face(t->osd, p, NULL, &sub);
    st->fast += fast;
    st->fast_sub += fast && sub >= 0;
    free(u), free(v), free(pu), free(pv), free(G), free(R);
}

/* A random parameter interval of one of several kinds: the whole face, a
 * random one, a tiny one (inside the small patches near extraordinary
 * vertices), a dyadic one (ending exactly on a patch edge, which belongs
 * to the next patch), one reaching outside [0,1] (clamped), reversed. */
static void random_span(unsigned *s, float *a, float *b)
{
    int kind = (int)(frand(s) * 6);
    float w = frand(s);
    if (kind == 0) {
        *a = 0, *b = 1;
    } else if (kind == 1 || kind == 2) {
        w = kind == 1 ? w : w * 0.02f;
        *a = frand(s) * (1 - w), *b = *a + w;
    } else if (kind == 3) {
        int d = (int)(frand(s) * 7), k = (int)(frand(s) * (float)(1 << d));
        *a = (float)k / (float)(1 << d), *b = (float)(k + 1) / (float)(1 << d);
    } else if (kind == 4) {
        *a = -0.3f + 0.5f * w, *b = 0.8f + 0.5f * frand(s);
    } else {
        *b = frand(s) * (1 - w), *a = *b + w;
    }
}

static int random_size(unsigned *s)
{
    float r = frand(s);
    return r < 0.05f ? 64 + (int)(frand(s) * 90) : (int)(r * 25); /* now and then past GRID_COLS */
}

static void random_grids(const tmesh *t, unsigned seed, int per_face, gstats *st)
{
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++) {
        if (ry_osd_ptex_is_hole(t->osd, p))
            continue;
        for (int k = 0; k < per_face; k++) {
            float u0, u1, v0, v1;
            random_span(&seed, &u0, &u1);
            random_span(&seed, &v0, &v1);
            int nu = random_size(&seed), nv = random_size(&seed);
            check_grid(t, p, nu, nv, u0, u1, v0, v1, st);
        }
    }
}

Test(osd, grids_match_pointwise_evaluation_on_every_shape)
{
    char names[64][64];
    int ptex[64], n = mesh_names(names, ptex);
    gstats st = {0};
    for (int i = 0; i < n; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "meshes/%.63s.obj", names[i]);
        tmesh *t = tm_load(rel, RY_OSD_CATMARK, 1);
        random_grids(t, 31u + i, 3, &st);
        tm_free(t);
    }
    const char *refs[] = {"cube_half_rgb_tanvec", "cube_u8_rgb_mip", "cube_u8_rgb_nomip", "fan5_f32_rgba_mip",
                          "grid4x4_half_rgba_black_periodic", "grid4x4_u16_1ch_mip", "grid4x4_u8_rgb_edits",
                          "icosa_tri_u16_rgba_nomip", "icosa_tri_u8_1ch_mip", "mixed_tri_pent_half_1ch_nomip",
                          "mixed_tri_pent_u8_rgba_mip", "tetra_tri_f32_rgb_mip"};
    for (size_t i = 0; i < sizeof refs / sizeof *refs; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "ptex-reference/%s.obj", refs[i]);
        int loop = strncmp(refs[i], "icosa", 5) == 0 || strncmp(refs[i], "tetra", 5) == 0;
        tmesh *t = tm_load(rel, loop ? RY_OSD_LOOP : RY_OSD_CATMARK, 0);
        random_grids(t, 77u + (unsigned)i, 8, &st);
        tm_free(t);
    }
    tmesh *t = tm_load("ptex-reference/mixed_tri_pent_u8_rgba_mip.obj", RY_OSD_BILINEAR, 0);
    random_grids(t, 5, 8, &st);
    tm_free(t);
    cr_log_info("%ld grids (%ld points), %ld separable (%ld on subfaces); largest difference %.3g of the diagonal",
                st.grids, st.points, st.fast, st.fast_sub, st.worst);
    cr_assert_gt(st.fast, st.grids / 10, "the separable path is taken");
    cr_assert_gt(st.fast_sub, 0, "on subfaces too");
    cr_assert_lt(st.fast, st.grids, "and so is the pointwise one");
}

/* A 40x30 torus with bumps: every vertex has valence 4, so every face is
 * one regular patch and every grid on it is separable. */
static tmesh *bumpy_torus(int nu, int nv)
{
    tmesh *t = calloc(1, sizeof *t);
    snprintf(t->name, sizeof t->name, "bumpy torus %dx%d", nu, nv);
    ry_mesh *m = &t->m;
    m->npoints = m->nfaces = nu * nv, m->nindices = 4 * nu * nv;
    m->P = malloc(sizeof(float) * 3 * (size_t)m->npoints);
    m->nverts = malloc(sizeof(int) * (size_t)m->nfaces);
    m->verts = malloc(sizeof(int) * (size_t)m->nindices);
    unsigned s = 9;
    for (int j = 0; j < nv; j++)
        for (int i = 0; i < nu; i++) {
            double a = 6.283185307179586 * i / nu, b = 6.283185307179586 * j / nv, r = 1 + 0.2 * frand(&s);
            double R = 3 + r * cos(b);
            float *p = m->P + 3 * (j * nu + i);
            p[0] = (float)(R * cos(a)) + 5, p[1] = (float)(R * sin(a)) - 2, p[2] = (float)(r * sin(b));
            int f = j * nu + i, i1 = (i + 1) % nu, j1 = (j + 1) % nv;
            int q[4] = {j * nu + i, j * nu + i1, j1 * nu + i1, j1 * nu + i};
            m->nverts[f] = 4;
            for (int k = 0; k < 4; k++)
                m->verts[4 * f + k] = q[k];
        }
    t->bnd = RY_OSD_BOUNDARY_EDGE_AND_CORNER;
    ry_osd_desc d = desc_of(t, RY_OSD_CATMARK);
    ry_err e;
    cr_assert_eq(ry_osd_new(&d, &t->osd, &e), 0, "%s", e.msg);
    t->diag = 2 * sqrt(4.2 * 4.2 * 2 + 1.2 * 1.2);
    return t;
}

Test(osd, grids_on_a_regular_torus_are_all_separable)
{
    tmesh *t = bumpy_torus(40, 30);
    gstats st = {0};
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++)
        check_grid(t, p, 16, 16, 0, 1, 0, 1, &st);
    cr_assert_eq(st.fast, st.grids, "every 17x17 grid over a whole regular face");
    random_grids(t, 4, 4, &st);
    cr_assert_eq(st.fast, st.grids, "and every grid inside one");
    tm_free(t);
    t = tm_load("meshes/catmark_torus.obj", RY_OSD_CATMARK, 0);
    random_grids(t, 8, 50, &st);
    cr_assert_eq(st.fast, st.grids);
    cr_log_info("%ld grids on regular tori, all separable; largest difference %.3g of the diagonal", st.grids,
                st.worst);
    tm_free(t);
}

/* An open bumpy n x n grid of quads, with an infinitely sharp crease
 * along row `crease` (none if < 0). */
static tmesh *open_grid(int n, ry_osd_boundary bnd, int crease)
{
    tmesh *t = calloc(1, sizeof *t);
    snprintf(t->name, sizeof t->name, "open grid %d bnd %d crease %d", n, (int)bnd, crease);
    ry_mesh *m = &t->m;
    int nv = n + 1;
    m->npoints = nv * nv, m->nfaces = n * n, m->nindices = 4 * n * n;
    m->P = malloc(sizeof(float) * 3 * (size_t)m->npoints);
    m->nverts = malloc(sizeof(int) * (size_t)m->nfaces);
    m->verts = malloc(sizeof(int) * (size_t)m->nindices);
    unsigned s = 3;
    for (int j = 0; j < nv; j++)
        for (int i = 0; i < nv; i++) {
            float *p = m->P + 3 * (j * nv + i);
            p[0] = (float)i + 0.3f * frand(&s), p[1] = (float)j + 0.3f * frand(&s), p[2] = frand(&s);
        }
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int a = j * nv + i, q[4] = {a, a + 1, a + 1 + nv, a + nv}, f = j * n + i;
            m->nverts[f] = 4;
            for (int k = 0; k < 4; k++)
                m->verts[4 * f + k] = q[k];
        }
    t->bnd = bnd;
    t->cre_n = malloc(sizeof(int) * (size_t)n), t->cre_v = malloc(sizeof(int) * 2 * (size_t)n);
    t->cre_s = malloc(sizeof(float) * (size_t)n);
    if (crease >= 0)
        for (int i = 0; i < n; i++, t->ncre++) {
            t->cre_n[i] = 2, t->cre_v[2 * i] = crease * nv + i, t->cre_v[2 * i + 1] = crease * nv + i + 1;
            t->cre_s[i] = 10;
        }
    ry_osd_desc d = desc_of(t, RY_OSD_CATMARK);
    ry_err e;
    cr_assert_eq(ry_osd_new(&d, &t->osd, &e), 0, "%s", e.msg);
    t->diag = n * 1.5;
    return t;
}

/* Faces on a boundary or along an infinitely sharp crease are regular
 * patches with boundary masks (no control points beyond the edge): they
 * are separable too, and agree with OpenSubdiv's own masked weights. */
Test(osd, grids_on_boundary_and_crease_patches)
{
    const float u[2] = {0, 1}, v[2] = {0, 1};
    gstats st = {0};
    tmesh *t = open_grid(8, RY_OSD_BOUNDARY_EDGE_AND_CORNER, -1);
    for (int p = 0; p < 64; p++)
        cr_expect(ry_osd_grid_is_separable(t->osd, p, 1, 1, u, v), "sharp corners: face %d is one patch", p);
    random_grids(t, 1, 30, &st);
    tm_free(t);
    t = open_grid(8, RY_OSD_BOUNDARY_EDGE_ONLY, -1);
    for (int p = 0; p < 64; p++) { /* smooth valence-2 corners are extraordinary */
        int corner = p == 0 || p == 7 || p == 56 || p == 63;
        cr_expect_eq(ry_osd_grid_is_separable(t->osd, p, 1, 1, u, v), !corner, "smooth corners: face %d", p);
    }
    random_grids(t, 2, 30, &st);
    tm_free(t);
    t = open_grid(8, RY_OSD_BOUNDARY_EDGE_AND_CORNER, 4);
    int along = 0;
    for (int i = 1; i < 7; i++) /* the faces on both sides of the crease, away from its ends */
        along += ry_osd_grid_is_separable(t->osd, 3 * 8 + i, 1, 1, u, v) +
                 ry_osd_grid_is_separable(t->osd, 4 * 8 + i, 1, 1, u, v);
    cr_expect_eq(along, 12, "faces along an inf-sharp crease are regular patches");
    random_grids(t, 3, 30, &st);
    tm_free(t);
    cr_log_info("%ld grids on open grids, %ld separable; largest difference %.3g of the diagonal", st.grids, st.fast,
                st.worst);
}

/* Each output alone comes out as it does with the others, on both paths. */
Test(osd, grid_outputs_do_not_depend_on_which_others_are_asked_for)
{
    tmesh *ts[2] = {bumpy_torus(12, 10), tm_load("meshes/catmark_nonquads.obj", RY_OSD_CATMARK, 1)};
    float u[10], v[7];
    for (int i = 0; i < 10; i++)
        u[i] = 0.05f + 0.1f * (float)i;
    for (int j = 0; j < 7; j++)
        v[j] = 1 - 0.15f * (float)j;
    int paths[2] = {0, 0};
    for (int k = 0; k < 2; k++) {
        for (int p = 0; p < ry_osd_num_ptex(ts[k]->osd); p++) {
            float all[3][3 * 70], one[3 * 70];
            cr_assert_eq(ry_osd_eval_grid(ts[k]->osd, p, 9, 6, u, v, all[0], all[1], all[2]), 0);
            for (int o = 0; o < 3; o++) {
                memset(one, 0, sizeof one);
                cr_assert_eq(ry_osd_eval_grid(ts[k]->osd, p, 9, 6, u, v, o == 0 ? one : NULL, o == 1 ? one : NULL,
                                              o == 2 ? one : NULL),
                             0);
                cr_assert_eq(memcmp(one, all[o], sizeof one), 0, "%s ptex %d output %d", ts[k]->name, p, o);
            }
            paths[ry_osd_grid_is_separable(ts[k]->osd, p, 9, 6, u, v)]++;
        }
        tm_free(ts[k]);
    }
    cr_assert(paths[0] > 0 && paths[1] > 0);
}

Test(osd, bad_grids_are_einval)
{
    tmesh *t = tm_load("meshes/catmark_hole_test1.obj", RY_OSD_CATMARK, 1);
    float u[3] = {0, 0.5f, 1}, v[3] = {0, 0.5f, 1}, P[27];
    int hole = -1, good = -1;
    for (int p = 0; p < ry_osd_num_ptex(t->osd); p++)
        *(ry_osd_ptex_is_hole(t->osd, p) ? &hole : &good) = p;
    cr_assert(hole >= 0 && good >= 0);
    cr_assert_eq(ry_osd_eval_grid(t->osd, good, 2, 2, u, v, P, NULL, NULL), 0);
    cr_assert_eq(ry_osd_eval_grid(t->osd, good, 2, 2, u, v, NULL, NULL, NULL), 0);
    cr_assert_eq(ry_osd_eval_grid(t->osd, hole, 2, 2, u, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval_grid(t->osd, -1, 2, 2, u, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval_grid(t->osd, ry_osd_num_ptex(t->osd), 2, 2, u, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval_grid(t->osd, good, -1, 2, u, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval_grid(t->osd, good, 2, -1, u, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval_grid(t->osd, good, 2, 2, NULL, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_eval_grid(NULL, 0, 2, 2, u, v, P, NULL, NULL), RY_EINVAL);
    cr_assert_eq(ry_osd_grid_is_separable(t->osd, hole, 2, 2, u, v), 0);
    cr_assert_eq(ry_osd_grid_is_separable(t->osd, -1, 2, 2, u, v), 0);
    cr_assert_eq(ry_osd_grid_is_separable(NULL, 0, 2, 2, u, v), 0);
    /* NaN parameters clamp to 0, as in ry_osd_eval. */
    float nu[3] = {NAN, 0.5f, 1}, Q[27], R[3];
    cr_assert_eq(ry_osd_eval_grid(t->osd, good, 2, 2, nu, v, Q, NULL, NULL), 0);
    cr_assert_eq(ry_osd_eval(t->osd, good, 1, nu, v, R, NULL, NULL, NULL), 0);
    cr_assert_eq(memcmp(Q, R, sizeof R), 0);
    tm_free(t);
}

typedef struct gjob {
    const tmesh *t;
    float *out;
} gjob;

static void *grid_all(void *arg)
{
    gjob *j = arg;
    float u[17], v[17];
    for (int k = 0; k < 17; k++)
        u[k] = (float)k / 16, v[k] = (float)k / 16;
    for (int p = 0; p < ry_osd_num_ptex(j->t->osd); p++) {
        float *o = j->out + (size_t)p * 17 * 17 * 9;
        if (ry_osd_eval_grid(j->t->osd, p, 16, 16, u, v, o, o + 17 * 17 * 3, o + 17 * 17 * 6))
            return arg;
    }
    return NULL;
}

Test(osd, concurrent_grids_give_the_same_bits)
{
    tmesh *t = bumpy_torus(40, 30);
    size_t n = (size_t)ry_osd_num_ptex(t->osd) * 17 * 17 * 9;
    gjob j[3];
    pthread_t th[2];
    for (int k = 0; k < 3; k++)
        j[k].t = t, j[k].out = calloc(n, sizeof(float));
    cr_assert_null(grid_all(&j[0]));
    for (int k = 0; k < 2; k++)
        pthread_create(&th[k], NULL, grid_all, &j[k + 1]);
    for (int k = 0; k < 2; k++) {
        void *r;
        pthread_join(th[k], &r);
        cr_assert_null(r);
        cr_assert_eq(memcmp(j[0].out, j[k + 1].out, n * sizeof(float)), 0);
    }
    for (int k = 0; k < 3; k++)
        free(j[k].out);
    tm_free(t);
}
