/* osd_bench.c: cost of the OpenSubdiv shim on a 10k-face surface.
 *
 * Builds a 100x100 Catmull-Clark torus (all regular, closed: 10,000 quads)
 * and a 100x100 open grid with bumps and one pentagon-rich strip (so end
 * caps and subfaces are in the mix), then evaluates P, dPdu and dPdv on a
 * 17x17 lattice (a 16x16 grid) of every Ptex face, as the dicer will.
 * Prints build time and evaluations per second, single-threaded, both
 * point by point (ry_osd_eval) and as whole grids (ry_osd_eval_grid, which
 * is separable on faces that are one regular patch: the count is shown).
 * Usage: osd_bench [repeats [mesh.obj ...]] (default 3 repeats; the best
 * run is reported); OBJ files given are measured too. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "obj.h"
#include "osd.h"

#define TWO_PI 6.283185307179586

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct mesh {
    int npoints, nfaces, nidx;
    float *P;
    int *nverts, *verts;
} mesh;

static void torus(mesh *m, int n)
{
    m->npoints = n * n, m->nfaces = n * n, m->nidx = 4 * n * n;
    m->P = malloc(sizeof(float) * 3 * (size_t)m->npoints);
    m->nverts = malloc(sizeof(int) * (size_t)m->nfaces);
    m->verts = malloc(sizeof(int) * (size_t)m->nidx);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double a = TWO_PI * i / n, b = TWO_PI * j / n, r = 3 + cos(b);
            float *p = m->P + 3 * (j * n + i);
            p[0] = (float)(r * cos(a)), p[1] = (float)(r * sin(a)), p[2] = (float)sin(b);
            int f = j * n + i, i1 = (i + 1) % n, j1 = (j + 1) % n;
            m->nverts[f] = 4;
            int q[4] = {j * n + i, j * n + i1, j1 * n + i1, j1 * n + i};
            for (int k = 0; k < 4; k++)
                m->verts[4 * f + k] = q[k];
        }
}

/* An open bumpy grid in which every 7th quad of row 50 is merged with its
 * right neighbour into a hexagon: extraordinary vertices and subfaces. */
static void grid(mesh *m, int n)
{
    int nv = n + 1;
    m->npoints = nv * nv;
    m->P = malloc(sizeof(float) * 3 * (size_t)m->npoints);
    m->nverts = malloc(sizeof(int) * (size_t)(n * n));
    m->verts = malloc(sizeof(int) * (size_t)(4 * n * n));
    m->nfaces = m->nidx = 0;
    for (int j = 0; j < nv; j++)
        for (int i = 0; i < nv; i++) {
            float *p = m->P + 3 * (j * nv + i);
            p[0] = (float)i, p[1] = (float)j, p[2] = (float)(0.3 * sin(i * 0.7) * cos(j * 0.5));
        }
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int a = j * nv + i;
            if (j == n / 2 && i % 7 == 0 && i + 1 < n) {
                int hex[6] = {a, a + 1, a + 2, a + 2 + nv, a + 1 + nv, a + nv};
                m->nverts[m->nfaces++] = 6;
                for (int k = 0; k < 6; k++)
                    m->verts[m->nidx++] = hex[k];
                i++;
                continue;
            }
            int q[4] = {a, a + 1, a + 1 + nv, a + nv};
            m->nverts[m->nfaces++] = 4;
            for (int k = 0; k < 4; k++)
                m->verts[m->nidx++] = q[k];
        }
}

static int run(const char *name, const mesh *m, int repeats)
{
    ry_osd_desc d = {0};
    d.scheme = RY_OSD_CATMARK, d.boundary = RY_OSD_BOUNDARY_EDGE_AND_CORNER;
    d.npoints = m->npoints, d.P = m->P, d.nfaces = m->nfaces, d.nverts = m->nverts, d.verts = m->verts;
    enum { N = 17 * 17 };
    float u[N], v[N], P[3 * N], du[3 * N], dv[3 * N], gu[17];
    for (int k = 0; k < N; k++)
        u[k] = (float)(k % 17) / 16, v[k] = (float)(k / 17) / 16;
    for (int k = 0; k < 17; k++)
        gu[k] = (float)k / 16;
    double best_build = 1e30, best_eval = 1e30, best_grid = 1e30;
    int nptex = 0, nsep = 0;
    double sink = 0;
    for (int r = 0; r < repeats; r++) {
        ry_osd *o;
        ry_err e;
        double t0 = now();
        if (ry_osd_new(&d, &o, &e)) {
            fprintf(stderr, "osd_bench: %s: %s\n", name, e.msg);
            return 1;
        }
        double t1 = now();
        nptex = ry_osd_num_ptex(o);
        for (int p = 0; p < nptex; p++) {
            if (ry_osd_eval(o, p, N, u, v, P, du, dv, NULL)) {
                fprintf(stderr, "osd_bench: %s: eval of ptex %d failed\n", name, p);
                return 1;
            }
            sink += P[3 * (N / 2)] + du[0] + dv[0];
        }
        double t2 = now();
        for (int p = 0; p < nptex; p++) {
            if (ry_osd_eval_grid(o, p, 16, 16, gu, gu, P, du, dv)) {
                fprintf(stderr, "osd_bench: %s: grid of ptex %d failed\n", name, p);
                return 1;
            }
            sink += P[3 * (N / 2)] + du[0] + dv[0];
        }
        double t3 = now();
        nsep = 0;
        for (int p = 0; p < nptex; p++)
            nsep += ry_osd_grid_is_separable(o, p, 16, 16, gu, gu);
        ry_osd_free(o);
        if (t1 - t0 < best_build)
            best_build = t1 - t0;
        if (t2 - t1 < best_eval)
            best_eval = t2 - t1;
        if (t3 - t2 < best_grid)
            best_grid = t3 - t2;
    }
    double evals = (double)nptex * N;
    printf("%-28s faces %6d  ptex %6d  build %8.1f ms\n", name, m->nfaces, nptex, best_build * 1e3);
    printf("  per point  eval %8.1f ms  %6.2f M evals/s  %8.0f grids/s (P+dPdu+dPdv)\n", best_eval * 1e3,
           evals / best_eval * 1e-6, nptex / best_eval);
    printf("  grid       eval %8.1f ms  %6.2f M evals/s  %8.0f grids/s  %.1fx (%d of %d grids separable)%s\n",
           best_grid * 1e3, evals / best_grid * 1e-6, nptex / best_grid, best_eval / best_grid, nsep, nptex,
           sink == 12345 ? "!" : "");
    return 0;
}

int main(int argc, char **argv)
{
    int repeats = argc > 1 ? atoi(argv[1]) : 3;
    if (repeats < 1)
        repeats = 1;
    mesh t, g;
    torus(&t, 100);
    grid(&g, 100);
    printf("osd_bench: best of %d runs, 17x17 points per Ptex face, one thread\n", repeats);
    int rc = run("torus 100x100 (regular)", &t, repeats) || run("grid 100x100 + hexagons", &g, repeats);
    free(t.P), free(t.nverts), free(t.verts);
    free(g.P), free(g.nverts), free(g.verts);
    for (int i = 2; i < argc && !rc; i++) {
        ry_mesh om;
        ry_err e;
        if (ry_obj_load(argv[i], &om, &e)) {
            fprintf(stderr, "osd_bench: %s\n", e.msg);
            return 1;
        }
        mesh m = {om.npoints, om.nfaces, om.nindices, om.P, om.nverts, om.verts};
        const char *base = argv[i];
        for (const char *c = argv[i]; *c; c++)
            if (*c == '/')
                base = c + 1;
        rc = run(base, &m, repeats);
        ry_mesh_free(&om);
    }
    return rc;
}
