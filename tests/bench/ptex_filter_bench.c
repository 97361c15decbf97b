/* ptex_filter_bench.c: speed of the Ptex filters on the benchmark of
 * issue 4, and the fast-vs-reference difference on many random queries.
 *
 * Default mode: writes the benchmark texture (1024 faces: a 32 x 32 quad
 * grid with its adjacency, every face 64 x 64 RGB half with mipmaps,
 * texels a smooth function of the position on the grid plus +-3 % noise),
 * then for every filter type measures single-thread, warm-cache lookups
 * per second of the reference and the fast filter on 100,000 queries
 * (70 % axis-aligned footprints of 1-4 texels, 15 % magnified 0.25-1
 * texel, 15 % rotated 4-16 by 1-2 texels) and grid points per second of
 * ptx_filter_grid (16 x 16 grids, 17 x 17 points, at 1-2 texels per
 * micropolygon), each the fastest of 5 timed passes (reference, fast and
 * grid in turn) after one untimed pass.  The table shows the ratios and, beside them, the public Ptex
 * library's figures on the same benchmark from the issue and the targets.
 *
 *   ptex_filter_bench [--file PATH] [--queries N] [--passes P] [--filter NAME]
 *       PATH: where to write the texture (default: a temporary file,
 *       removed at the end).
 *   ptex_filter_bench --compare N [--shared DIR] [FILE.ptx ...]
 *       N random queries (tests/ptex_queries.h, the kinds of the
 *       reference README) per file and configuration, fast vs reference:
 *       the largest absolute difference and NaN disagreements.  Files
 *       default to every *.ptx with a .filter.tsv under DIR/ptex-reference
 *       and DIR/ptex-legacy (DIR: ../shared). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "ptex.h"
#include "../ptex_queries.h"
#include "../testutil.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void die(const char *what, const ptx_err *e)
{
    fprintf(stderr, "ptex_filter_bench: %s: %s\n", what, e ? e->msg : "failed");
    exit(1);
}

/* --- the benchmark texture ----------------------------------------------------- */

#define GRID 32
#define FLOG2 6
#define FRES (1 << FLOG2)

/* Channel c at global position (x, y) in [0, 1]^2, plus per-texel noise. */
static float texel_value(int c, double x, double y, uint64_t h)
{
    static const double fx[3] = {3, 5, 2}, fy[3] = {2, 3, 7}, ph[3] = {0, 1.3, 2.1};
    double s = 0.5 + 0.35 * sin(6.283185307179586 * fx[c] * x + ph[c]) *
                         cos(6.283185307179586 * fy[c] * y - ph[c]);
    pq_rng r = {h};
    return (float)(s + 0.03 * (2.0 * pq_unit(&r) - 1.0));
}

static void write_bench_file(const char *path)
{
    ptx_writer_opts o = {sizeof o, PTX_MESH_QUAD, PTX_DT_HALF, 3, -1, GRID * GRID, 1,
                         PTX_BORDER_CLAMP, PTX_BORDER_CLAMP, PTX_EDGE_NONE};
    ptx_writer *w;
    ptx_err e;
    if (ptx_writer_open(path, &o, &w, &e))
        die(path, &e);
    uint16_t *data = malloc(sizeof(uint16_t) * 3 * FRES * FRES);
    for (int j = 0; j < GRID; j++)
        for (int i = 0; i < GRID; i++) {
            int f = j * GRID + i;
            /* edges 0..3: bottom, right, top, left; each neighbour meets
             * this face with its opposite edge */
            ptx_faceinfo fi = {FLOG2, FLOG2, 0, 0, {-1, -1, -1, -1}};
            int nb[4] = {j > 0 ? f - GRID : -1, i < GRID - 1 ? f + 1 : -1,
                         j < GRID - 1 ? f + GRID : -1, i > 0 ? f - 1 : -1};
            for (int k = 0; k < 4; k++)
                if (nb[k] >= 0) {
                    fi.adjfaces[k] = nb[k];
                    fi.adjedges |= (uint8_t)(((k + 2) & 3) << (2 * k));
                }
            for (int y = 0; y < FRES; y++)
                for (int x = 0; x < FRES; x++)
                    for (int c = 0; c < 3; c++) {
                        double gx = (i + (x + 0.5) / FRES) / GRID, gy = (j + (y + 0.5) / FRES) / GRID;
                        uint64_t h = ((uint64_t)f << 32) ^ ((uint64_t)(y * FRES + x) << 2) ^ (uint64_t)c;
                        data[(y * FRES + x) * 3 + c] = ptx_float_to_half(texel_value(c, gx, gy, h));
                    }
            if (ptx_writer_face(w, f, &fi, data, 0, &e))
                die(path, &e);
        }
    free(data);
    if (ptx_writer_close(w, &e))
        die(path, &e);
}

/* --- timing ------------------------------------------------------------------------ */

typedef struct bq {
    int face;
    float u, v, uw1, vw1, uw2, vw2;
} bq;

/* The mix; every face is 64 x 64, so a texel is 1/64. */
static void make_queries(bq *q, long n, pq_rng *r)
{
    const float t = 1.0f / FRES;
    for (long i = 0; i < n; i++) {
        bq *b = &q[i];
        memset(b, 0, sizeof *b);
        b->face = pq_int(r, GRID * GRID);
        b->u = pq_unit(r);
        b->v = pq_unit(r);
        float p = pq_unit(r);
        if (p < 0.70f) {
            b->uw1 = pq_range(r, 1, 4) * t;
            b->vw2 = pq_range(r, 1, 4) * t;
        } else if (p < 0.85f) {
            b->uw1 = pq_range(r, 0.25f, 1) * t;
            b->vw2 = pq_range(r, 0.25f, 1) * t;
        } else {
            float a = pq_range(r, 0, 6.2831853f), len = pq_range(r, 4, 16), wid = pq_range(r, 1, 2);
            b->uw1 = cosf(a) * len * t;
            b->vw1 = sinf(a) * len * t;
            b->uw2 = -sinf(a) * wid * t;
            b->vw2 = cosf(a) * wid * t;
        }
    }
}

/* 16 x 16 grids on one face at 1-2 texels per micropolygon, inside it. */
static void make_grids(ptx_grid_query *g, long n, pq_rng *r)
{
    const float t = 1.0f / FRES;
    for (long i = 0; i < n; i++) {
        float d = pq_range(r, 1, 2) * t;
        g[i] = (ptx_grid_query){pq_int(r, GRID * GRID), 16, 16, 0, 0, d, d, 1, 0, 0, 3};
        g[i].u0 = pq_range(r, 0, 1 - 16 * d);
        g[i].v0 = pq_range(r, 0, 1 - 16 * d);
    }
}

static float sink;

/* Points per second of one pass. */
static double pass_lookups(ptx_filter *f, const bq *q, long n)
{
    float r[3] = {0, 0, 0}, s = 0;
    double t0 = now();
    for (long i = 0; i < n; i++) {
        ptx_filter_eval(f, r, 0, 3, q[i].face, q[i].u, q[i].v, q[i].uw1, q[i].vw1, q[i].uw2,
                        q[i].vw2, 1, 0);
        s += r[0];
    }
    double dt = now() - t0;
    sink += s;
    return (double)n / dt;
}

static double pass_grids(ptx_filter *f, const ptx_grid_query *g, long n, float *out)
{
    float s = 0;
    long pts = 0;
    double t0 = now();
    for (long i = 0; i < n; i++) {
        ptx_filter_grid(f, &g[i], out);
        s += out[0];
        pts += (long)(g[i].nu + 1) * (g[i].nv + 1);
    }
    double dt = now() - t0;
    sink += s;
    return (double)pts / dt;
}

/* Reference lookups, fast lookups and fast grid points per second: one
 * untimed pass of each to warm the cache, then `passes` rounds of the
 * three in turn, each keeping its fastest pass.  This VM's speed drifts
 * by up to 2x within seconds; interleaving puts the three under the same
 * drift, and the fastest pass is the least disturbed one (the renderer
 * benchmark keeps its fastest round too). */
static void measure3(ptx_filter *fr, ptx_filter *ff, const bq *q, long nq, const ptx_grid_query *g,
                     long ng, float *out, int passes, double best[3])
{
    best[0] = best[1] = best[2] = 0;
    for (int p = -1; p < passes; p++) {
        double r[3] = {pass_lookups(fr, q, nq), pass_lookups(ff, q, nq),
                       pass_grids(ff, g, ng, out)};
        for (int k = 0; k < 3 && p >= 0; k++)
            if (r[k] > best[k])
                best[k] = r[k];
    }
}

static void cpu_name(char *buf, size_t n)
{
    snprintf(buf, n, "unknown CPU");
    FILE *fp = fopen("/proc/cpuinfo", "r");
    if (!fp)
        return;
    char line[512];
    while (fgets(line, sizeof line, fp))
        if (!strncmp(line, "model name", 10)) {
            char *c = strchr(line, ':');
            if (c) {
                c += 1 + (c[1] == ' ');
                c[strcspn(c, "\n")] = 0;
                snprintf(buf, n, "%s", c);
            }
            break;
        }
    fclose(fp);
}

/* The public library's lookups/s on this benchmark (issue 4), by filter. */
static double public_rate(ptx_filter_type t)
{
    switch (t) {
    case PTX_F_POINT: return 8.9e6;
    case PTX_F_BOX: case PTX_F_BILINEAR: return 2.5e6;
    default: return 1.35e6; /* "1.3-1.4 M/s" for gaussian and the cubics */
    }
}

static int bench(const char *file, long nq, int passes, int only)
{
    char tmpl[] = "/tmp/ptex_filter_bench_XXXXXX";
    char path[1100];
    int temp = !file;
    if (temp) {
        if (!mkdtemp(tmpl)) {
            perror("mkdtemp");
            return 1;
        }
        snprintf(path, sizeof path, "%s/bench.ptx", tmpl);
    } else {
        snprintf(path, sizeof path, "%s", file);
    }
    double t0 = now();
    write_bench_file(path);
    struct stat st;
    stat(path, &st);
    printf("# ptex_filter_bench: %s, %.1f MB, written in %.2f s\n", path, st.st_size / 1e6,
           now() - t0);
    char cpu[256];
    cpu_name(cpu, sizeof cpu);
    printf("# %d faces (a %dx%d quad grid), %dx%d RGB half, mipmapped; %ld queries "
           "(70%% 1-4 texels, 15%% 0.25-1, 15%% rotated 4-16 x 1-2); grids 16x16 (17x17 points) "
           "at 1-2 texels; one thread, warm cache, fastest of %d interleaved passes; %s\n",
           GRID * GRID, GRID, GRID, FRES, FRES, nq, passes, cpu);
    ptx_cache_opts co;
    memset(&co, 0, sizeof co);
    co.size = sizeof co;
    co.premultiply = 1;
    ptx_cache *c;
    ptx_texture *t;
    ptx_err e;
    if (ptx_cache_new(&co, &c, &e) || ptx_cache_get(c, path, &t, &e))
        die(path, &e);
    bq *q = malloc(sizeof *q * (size_t)nq);
    pq_rng r = {2024};
    make_queries(q, nq, &r);
    long ng = (nq + 288) / 289;
    ptx_grid_query *g = malloc(sizeof *g * (size_t)ng);
    make_grids(g, ng, &r);
    float *out = malloc(sizeof(float) * 17 * 17 * 3);
    printf("%-10s %9s %9s %9s %8s %8s | %9s %9s %8s %6s\n", "filter", "ref M/s", "fast M/s",
           "grid M/s", "fast/ref", "grid/ref", "public", "target", "fast/pub", "meets");
    int all_met = 1;
    for (int k = PTX_F_POINT; k <= PTX_F_MITCHELL; k++) {
        if (only >= 0 && k != only)
            continue;
        ptx_filter_opts o = {sizeof o, (ptx_filter_type)k, 0, 0, 0};
        ptx_filter *fr, *ff;
        if (ptx_filter_new(t, &o, PTX_IMPL_REFERENCE, &fr, &e) ||
            ptx_filter_new(t, &o, PTX_IMPL_FAST, &ff, &e))
            die("filter", &e);
        double rate[3];
        measure3(fr, ff, q, nq, g, ng, out, passes, rate);
        double ref = rate[0], fast = rate[1], grid = rate[2];
        double pub = public_rate((ptx_filter_type)k), target = 2 * pub;
        int met = fast >= target && (k != PTX_F_BICUBIC || grid >= 10e6);
        all_met &= met;
        printf("%-10s %9.2f %9.2f %9.2f %8.2f %8.2f | %9.2f %9.2f %8.2f %6s\n",
               ptx_filter_type_name((ptx_filter_type)k), ref / 1e6, fast / 1e6, grid / 1e6,
               fast / ref, grid / ref, pub / 1e6, target / 1e6, fast / pub, met ? "yes" : "NO");
        ptx_filter_free(fr);
        ptx_filter_free(ff);
    }
    printf("# public: the public Ptex library on this benchmark (issue 4: 1.3-1.4 M/s gaussian "
           "and cubics, 2.5 M/s box and bilinear, 8.9 M/s point); target: fast >= 2x public, "
           "and grid >= 10 M points/s for bicubic\n");
    printf("# %s\n", all_met ? "every target met" : "some targets NOT met");
    if (sink == 12345.678f)
        printf("#\n"); /* keeps the results alive */
    free(out);
    free(g);
    free(q);
    ptx_texture_release(t);
    ptx_cache_free(c);
    if (temp) {
        unlink(path);
        rmdir(tmpl);
    }
    return 0;
}

/* --- --compare ----------------------------------------------------------------------- */

static uint64_t hash_str(const char *s)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (; *s; s++)
        h = (h ^ (uint8_t)*s) * 0x100000001b3ull;
    return h;
}

/* Without files named: every NAME.ptx that has a NAME.filter.tsv beside
 * it, below the shared reference directories, sorted. */
static int compare(long n, const char *shared, tu_list *files)
{
    if (!files->n) {
        tu_list tsv = {0};
        char d[1100];
        snprintf(d, sizeof d, "%s/ptex-reference", shared);
        tu_find_files(d, ".filter.tsv", &tsv);
        snprintf(d, sizeof d, "%s/ptex-legacy", shared);
        tu_find_files(d, ".filter.tsv", &tsv);
        for (int k = 0; k < tsv.n; k++) {
            size_t len = strlen(tsv.v[k]) - strlen(".filter.tsv");
            char p[2048];
            snprintf(p, sizeof p, "%.*s.ptx", (int)len, tsv.v[k]);
            tu_list_add(files, p);
        }
        tu_list_free(&tsv);
    }
    if (!files->n) {
        fprintf(stderr, "ptex_filter_bench: no reference files under %s\n", shared);
        return 1;
    }
    printf("# fast vs reference filter: %ld random queries per file and configuration "
           "(tests/ptex_queries.h)\n", n);
    printf("file\tconfiguration\tmax_abs_diff\tmean_abs_diff\tnan_mismatch\tvalues\n");
    double worst = 0, t0 = now();
    long nan_all = 0, lookups = 0;
    for (int fi = 0; fi < files->n; fi++) {
        const char *path = files->v[fi];
        const char *base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
        ptx_cache *c[2];
        ptx_texture *t[2];
        ptx_err e;
        for (int p = 0; p < 2; p++) {
            ptx_cache_opts co;
            memset(&co, 0, sizeof co);
            co.size = sizeof co;
            co.premultiply = p;
            if (ptx_cache_new(&co, &c[p], &e) || ptx_cache_get(c[p], path, &t[p], &e))
                die(path, &e);
        }
        pq_config cfg[PQ_MAX_CONFIGS];
        int ncfg = pq_configs(ptx_texture_info(t[1])->alphachan >= 0, cfg);
        double fworst = 0;
        for (int k = 0; k < ncfg; k++) {
            ptx_texture *tx = t[cfg[k].premult != 0];
            ptx_filter_opts o = pq_opts(&cfg[k]);
            ptx_filter *fr, *ff;
            if (ptx_filter_new(tx, &o, PTX_IMPL_REFERENCE, &fr, &e) ||
                ptx_filter_new(tx, &o, PTX_IMPL_FAST, &ff, &e))
                die("filter", &e);
            pq_rng r = {hash_str(base) * 31 + (uint64_t)k + 0x5eed};
            double maxd = 0, sum = 0;
            long nan_bad = 0, values = 0;
            for (long i = 0; i < n; i++) {
                pq_query q;
                pq_random(tx, &r, &q);
                float a[8], b[8];
                for (int j = 0; j < 8; j++)
                    a[j] = b[j] = NAN;
                ptx_filter_eval(fr, a, q.first, q.nchan, q.face, q.u, q.v, q.uw1, q.vw1, q.uw2,
                                q.vw2, q.width, q.blur);
                ptx_filter_eval(ff, b, q.first, q.nchan, q.face, q.u, q.v, q.uw1, q.vw1, q.uw2,
                                q.vw2, q.width, q.blur);
                for (int j = 0; j < 8; j++) {
                    if (isnan(a[j]) || isnan(b[j])) {
                        nan_bad += isnan(a[j]) != isnan(b[j]);
                        continue;
                    }
                    double d = fabs((double)a[j] - (double)b[j]);
                    maxd = d > maxd ? d : maxd;
                    sum += d;
                    values++;
                }
            }
            lookups += 2 * n;
            char name[128];
            printf("%s\t%s\t%.3g\t%.3g\t%ld\t%ld\n", base, pq_config_name(&cfg[k], name, sizeof name),
                   maxd, values ? sum / (double)values : 0.0, nan_bad, values);
            fflush(stdout);
            fworst = maxd > fworst ? maxd : fworst;
            nan_all += nan_bad;
            ptx_filter_free(fr);
            ptx_filter_free(ff);
        }
        worst = fworst > worst ? fworst : worst;
        for (int p = 0; p < 2; p++) {
            ptx_texture_release(t[p]);
            ptx_cache_free(c[p]);
        }
    }
    printf("# %d files: largest |fast - reference| %.3g, NaN mismatches %ld (%ld lookups, %.0f s)\n",
           files->n, worst, nan_all, lookups, now() - t0);
    printf("# %s\n", worst <= 1e-5 && nan_all == 0 ? "within the 1e-5 bound" : "OUTSIDE the 1e-5 bound");
    return worst <= 1e-5 && nan_all == 0 ? 0 : 1;
}

static long arg_long(const char *opt, const char *s, long lo, long hi)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (*end || v < lo || v > hi) {
        fprintf(stderr, "ptex_filter_bench: %s wants a number in [%ld, %ld], not \"%s\"\n", opt, lo,
                hi, s);
        exit(2);
    }
    return v;
}

int main(int argc, char **argv)
{
    const char *file = NULL, *shared = "../shared";
    long nq = 100000, ncompare = 0;
    int passes = 5, only = -1;
    tu_list files = {0};
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--file") && i + 1 < argc)
            file = argv[++i];
        else if (!strcmp(argv[i], "--queries") && i + 1 < argc)
            nq = arg_long("--queries", argv[++i], 1, 100000000);
        else if (!strcmp(argv[i], "--passes") && i + 1 < argc)
            passes = (int)arg_long("--passes", argv[++i], 1, 64);
        else if (!strcmp(argv[i], "--filter") && i + 1 < argc) {
            only = ptx_filter_type_parse(argv[++i]);
            if (only < 0) {
                fprintf(stderr, "ptex_filter_bench: unknown filter '%s'\n", argv[i]);
                return 2;
            }
        } else if (!strcmp(argv[i], "--compare") && i + 1 < argc)
            ncompare = arg_long("--compare", argv[++i], 1, 1000000000);
        else if (!strcmp(argv[i], "--shared") && i + 1 < argc)
            shared = argv[++i];
        else if (argv[i][0] != '-' && ncompare)
            tu_list_add(&files, argv[i]);
        else {
            fprintf(stderr, "usage: ptex_filter_bench [--file PATH] [--queries N] [--passes P] [--filter NAME]\n"
                            "       ptex_filter_bench --compare N [--shared DIR] [FILE.ptx ...]\n");
            return 2;
        }
    }
    int rc = ncompare ? compare(ncompare, shared, &files) : bench(file, nq, passes, only);
    tu_list_free(&files);
    return rc;
}
