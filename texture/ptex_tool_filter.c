/* ptex_tool_filter.c: `ptex eval`, `ptex compare` and `ptex bench`.
 *
 * eval replays the reference query files: it reads the TSV columns of
 * ../shared/ptex-reference/NAME.filter.tsv from standard input and writes
 * the same rows with r0..r3 computed here.  compare runs random queries of
 * the kinds those files contain through both implementations.  bench
 * measures warm-cache lookups per second. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ptex_tool.h"

/* --- filter configurations ------------------------------------------------------- */

typedef struct config {
    ptx_filter_type type;
    float sharpness;
    int lerp, noedgeblend, premult;
} config;

static const config standard[] = {
    {PTX_F_POINT, 0, 0, 0, 1},      {PTX_F_BILINEAR, 0, 0, 0, 1},   {PTX_F_BOX, 0, 0, 0, 1},
    {PTX_F_GAUSSIAN, 0, 0, 0, 1},   {PTX_F_GAUSSIAN, 0, 1, 0, 1},   {PTX_F_BICUBIC, 0, 0, 0, 1},
    {PTX_F_BICUBIC, 0, 1, 0, 1},    {PTX_F_BICUBIC, 0.5f, 0, 0, 1}, {PTX_F_BICUBIC, 0.5f, 1, 0, 1},
    {PTX_F_BICUBIC, 1, 0, 0, 1},    {PTX_F_BICUBIC, 1, 1, 0, 1},    {PTX_F_BSPLINE, 0, 0, 0, 1},
    {PTX_F_BSPLINE, 0, 1, 0, 1},    {PTX_F_CATMULLROM, 0, 0, 0, 1}, {PTX_F_CATMULLROM, 0, 1, 0, 1},
    {PTX_F_MITCHELL, 0, 0, 0, 1},   {PTX_F_MITCHELL, 0, 1, 0, 1},   {PTX_F_BOX, 0, 0, 1, 1},
    {PTX_F_CATMULLROM, 0, 1, 1, 1},
};
#define NSTANDARD ((int)(sizeof standard / sizeof *standard))

static ptx_filter *make_filter(ptx_texture *t, const config *c, ptx_filter_impl impl)
{
    ptx_filter_opts o = {sizeof o, c->type, c->lerp, c->sharpness, c->noedgeblend};
    ptx_filter *f;
    ptx_err e;
    if (ptx_filter_new(t, &o, impl, &f, &e))
        ptool_fail("%s", e.msg);
    return f;
}

/* --- eval -------------------------------------------------------------------------------- */

enum { C_FILTER, C_SHARP, C_LERP, C_NOEDGE, C_PREMULT, C_FACE, C_U, C_V, C_UW1, C_VW1, C_UW2,
       C_VW2, C_WIDTH, C_BLUR, C_FIRST, C_NCHAN, C_R0, NCOL };
static const char *const colnames[NCOL] = {"filter", "sharpness", "lerp", "noedgeblend", "premult",
    "faceid", "u", "v", "uw1", "vw1", "uw2", "vw2", "width", "blur", "firstchan", "nchan", "r0"};

typedef struct cached_filter {
    config c;
    ptx_filter *f;
} cached_filter;

static int split_tabs(char *line, char **fields, int max)
{
    int n = 0;
    fields[n++] = line;
    for (char *p = line; *p && n < max; p++)
        if (*p == '\t') {
            *p = 0;
            fields[n++] = p + 1;
        }
    return n;
}

/* Finds the named columns of a *.filter.tsv header line: col[k] is the
 * field of colnames[k], or -1.  Columns first..last must be there. */
static void header_columns(char **fields, int nf, int col[NCOL], int first, int last,
                           const char *src, long lineno)
{
    for (int k = 0; k < NCOL; k++) {
        col[k] = -1;
        for (int j = 0; j < nf; j++)
            if (!strcmp(fields[j], colnames[k]))
                col[k] = j;
    }
    for (int k = first; k <= last; k++)
        if (col[k] < 0)
            ptool_fail("%s:%ld: the header has no \"%s\" column", src, lineno, colnames[k]);
}

/* One lookup: a row of a query file, or one the benchmark makes. */
typedef struct query {
    int face;
    float u, v, uw1, vw1, uw2, vw2, width, blur;
    int first, nchan;
} query;

/* A number of a TSV field, or a failure naming the place. */
static float tsv_float(const char *f, const char *src, long lineno, const char *col)
{
    char *end;
    float v = strtof(f, &end);
    if (end == f || *end || !isfinite(v))
        ptool_fail("%s:%ld: %s \"%s\" is not a finite number", src, lineno, col, f);
    return v;
}

/* A 0/1 switch of a TSV field (lerp, noedgeblend, premult), or a failure
 * naming the place. */
static int tsv_switch(const char *f, const char *src, long lineno, const char *col)
{
    float v = tsv_float(f, src, lineno, col);
    if (v != 0 && v != 1)
        ptool_fail("%s:%ld: %s \"%s\" is not 0 or 1", src, lineno, col, f);
    return (int)v;
}

/* The lookup a TSV row gives (columns faceid to nchan), its numbers
 * checked: a field that is not a number, or a face or channel that is not
 * a whole number, ends the run at its line.  Whether the face exists is
 * the caller's to judge (eval writes nan, bench refuses). */
static void row_lookup(char **fields, int nf, const int col[NCOL], const char *src, long lineno,
                       query *q)
{
    for (int k = C_FACE; k <= C_NCHAN; k++)
        if (col[k] >= nf)
            ptool_fail("%s:%ld: %d fields, no \"%s\"", src, lineno, nf, colnames[k]);
    float v[C_NCHAN - C_FACE + 1];
    for (int k = C_FACE; k <= C_NCHAN; k++)
        v[k - C_FACE] = tsv_float(fields[col[k]], src, lineno, colnames[k]);
    float face = v[0], first = v[C_FIRST - C_FACE], nchan = v[C_NCHAN - C_FACE];
    if (face != floorf(face) || fabsf(face) > 1e9f || first != floorf(first) || first < 0 ||
        first > 255 || nchan != floorf(nchan) || nchan < 0 || nchan > 1e9f)
        ptool_fail("%s:%ld: faceid %s, firstchan %s, nchan %s: want whole numbers, firstchan "
                   "0-255", src, lineno, fields[col[C_FACE]], fields[col[C_FIRST]],
                   fields[col[C_NCHAN]]);
    /* channels past the texture's are allowed: the filter leaves them
     * unwritten, as the reference files record */
    *q = (query){(int)face, v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], (int)first,
                 nchan > 4 ? 4 : (int)nchan};
}

int ptool_eval(int argc, char **argv)
{
    const char *file = NULL;
    ptx_filter_impl impl = PTX_IMPL_REFERENCE;
    int force_premult = -1;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--impl")) {
            const char *v = ptool_value(argc, argv, &i);
            if (!strcmp(v, "ref"))
                impl = PTX_IMPL_REFERENCE;
            else if (!strcmp(v, "fast"))
                impl = PTX_IMPL_FAST;
            else
                ptool_usage("--impl is ref or fast, not \"%s\"", v);
        } else if (!strcmp(argv[i], "--premult")) {
            force_premult = ptool_int("--premult", ptool_value(argc, argv, &i), 0, 1);
        } else if (argv[i][0] == '-') {
            ptool_usage("unknown option %s for eval", argv[i]);
        } else if (!file) {
            file = argv[i];
        } else {
            ptool_usage("eval takes one file");
        }
    }
    if (!file)
        ptool_usage("eval needs a file");
    ptx_cache *caches[2] = {ptool_cache(0), ptool_cache(1)};
    ptx_texture *tex[2] = {ptool_open(caches[0], file), ptool_open(caches[1], file)};
    cached_filter filters[64];
    int nfilters = 0, bad_rows = 0;
    int col[NCOL];
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    long lineno = 0;
    int have_header = 0, ncols = 0;
    while ((len = getline(&line, &cap, stdin)) > 0) {
        lineno++;
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r'))
            line[--len] = 0;
        if (line[0] == '#' || len == 0) {
            puts(line);
            continue;
        }
        char *copy = strdup(line);
        char *fields[64];
        int nf = split_tabs(copy, fields, 64);
        if (!have_header) {
            header_columns(fields, nf, col, 0, C_R0 - 1, "stdin", lineno);
            have_header = 1;
            ncols = col[C_R0] >= 0 ? col[C_R0] : nf;
            for (int j = 0; j < ncols; j++)
                printf("%s%s", j ? "\t" : "", fields[j]);
            printf("\tr0\tr1\tr2\tr3\n");
            free(copy);
            continue;
        }
        for (int k = 0; k < C_R0; k++)
            if (col[k] >= nf)
                ptool_fail("stdin:%ld: %d fields, no \"%s\" (the header's field %d)", lineno, nf,
                           colnames[k], col[k] + 1);
        config c;
        int ft = ptx_filter_type_parse(fields[col[C_FILTER]]);
        if (ft < 0)
            ptool_fail("stdin:%ld: unknown filter \"%s\"", lineno, fields[col[C_FILTER]]);
        c.type = (ptx_filter_type)ft;
        c.sharpness = tsv_float(fields[col[C_SHARP]], "stdin", lineno, "sharpness");
        c.lerp = tsv_switch(fields[col[C_LERP]], "stdin", lineno, "lerp");
        c.noedgeblend = tsv_switch(fields[col[C_NOEDGE]], "stdin", lineno, "noedgeblend");
        c.premult = force_premult >= 0 ? force_premult
                                       : tsv_switch(fields[col[C_PREMULT]], "stdin", lineno,
                                                    "premult");
        ptx_filter *f = NULL;
        for (int k = 0; k < nfilters; k++)
            if (!memcmp(&filters[k].c, &c, sizeof c))
                f = filters[k].f;
        if (!f) {
            if (nfilters == 64)
                ptool_fail("stdin:%ld: too many filter configurations", lineno);
            f = make_filter(tex[c.premult], &c, impl);
            filters[nfilters].c = c;
            filters[nfilters++].f = f;
        }
        float r[PTX_MAX_TOOL_CHANNELS];
        for (int k = 0; k < PTX_MAX_TOOL_CHANNELS; k++)
            r[k] = NAN;
        /* a lookup the filter cannot make (a face the file does not have)
         * is written as the library leaves it, nan, and said */
        query q;
        row_lookup(fields, nf, col, "stdin", lineno, &q);
        if (q.face < 0 || q.face >= ptx_texture_info(tex[0])->nfaces) {
            if (bad_rows++ < 10)
                fprintf(stderr, "ptex: stdin:%ld: faceid %s is not a face of %s (it has %d); "
                        "the row's values are nan\n", lineno, fields[col[C_FACE]], file,
                        ptx_texture_info(tex[0])->nfaces);
        } else {
            ptx_filter_eval(f, r, q.first, q.nchan, q.face, q.u, q.v, q.uw1, q.vw1, q.uw2, q.vw2,
                            q.width, q.blur);
        }
        for (int j = 0; j < ncols && j < nf; j++)
            printf("%s%s", j ? "\t" : "", fields[j]);
        for (int k = 0; k < 4; k++) {
            if (k < q.nchan)
                printf("\t%.9g", r[k]);
            else
                printf("\t");
        }
        printf("\n");
        free(copy);
    }
    free(line);
    for (int k = 0; k < nfilters; k++)
        ptx_filter_free(filters[k].f);
    for (int k = 0; k < 2; k++) {
        ptx_texture_release(tex[k]);
        ptx_cache_free(caches[k]);
    }
    if (bad_rows) {
        fprintf(stderr, "ptex: eval: %d row%s named faces %s does not have\n", bad_rows,
                bad_rows > 1 ? "s" : "", file);
        return 1;
    }
    return 0;
}

/* --- random queries -------------------------------------------------------------- */

/* xorshift64*: deterministic per seed. */
static uint64_t rnd_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}
static float rnd(uint64_t *s) { return (float)((rnd_next(s) >> 40) * (1.0 / 16777216.0)); }
static float rnd_range(uint64_t *s, float a, float b) { return a + (b - a) * rnd(s); }

/* The position and width classes of the reference README. */
static void random_query(ptx_texture *t, uint64_t *s, query *q)
{
    const ptx_info *in = ptx_texture_info(t);
    q->face = (int)(rnd_next(s) % (uint64_t)in->nfaces);
    const ptx_faceinfo *fi = ptx_texture_face(t, q->face);
    float tu = 1.0f / (float)(1 << fi->ulog2), tv = 1.0f / (float)(1 << fi->vlog2);
    switch (rnd_next(s) % 6) {
    case 0: q->u = rnd(s); q->v = rnd(s); break;                              /* any */
    case 1: q->u = rnd_range(s, 0, 4 * tu); q->v = rnd(s); break;             /* edge */
    case 2: q->u = rnd_range(s, 1 - 4 * tu, 1); q->v = rnd_range(s, 1 - 4 * tv, 1); break; /* corner */
    case 3: q->u = (float)(rnd_next(s) & 1); q->v = rnd(s); break;            /* exact */
    case 4: q->u = rnd_range(s, -0.3f, 1.3f); q->v = rnd_range(s, -0.3f, 1.3f); break; /* outside */
    default: q->u = rnd_range(s, 0.2f, 0.8f); q->v = rnd_range(s, 0.2f, 0.8f); break;  /* interior */
    }
    if (rnd_next(s) & 1) {
        float tmp = q->u;
        q->u = q->v;
        q->v = tmp;
    }
    float a = 0, b = 0;
    switch (rnd_next(s) % 8) {
    case 0: a = b = 0; break;
    case 1: a = rnd_range(s, 0.05f, 0.9f) * tu; b = rnd_range(s, 0.05f, 0.9f) * tv; break;
    case 2: a = rnd_range(s, 1, 4) * tu; b = rnd_range(s, 1, 4) * tv; break;
    case 3: a = rnd_range(s, 0.05f, 0.25f); b = rnd_range(s, 0.05f, 0.25f); break;
    case 4: a = rnd_range(s, 0.25f, 1); b = rnd_range(s, 0.25f, 1); break;
    case 5: a = rnd_range(s, 0.8f, 1.2f); b = rnd_range(s, 0.8f, 1.2f); break;
    case 6: a = rnd_range(s, 1, 3); b = rnd_range(s, 1, 3); break;
    default: {
        float ang = rnd_range(s, 0, 6.2831853f), len = rnd_range(s, 2, 30), wid = rnd_range(s, 0.5f, 2);
        q->uw1 = cosf(ang) * len * tu;
        q->vw1 = sinf(ang) * len * tv;
        q->uw2 = -sinf(ang) * wid * tu;
        q->vw2 = cosf(ang) * wid * tv;
        goto rest;
    }
    }
    q->uw1 = a;
    q->vw1 = 0;
    q->uw2 = 0;
    q->vw2 = b;
rest:
    q->width = rnd(s) < 0.12f ? rnd_range(s, 0.5f, 2) : 1;
    q->blur = rnd(s) < 0.12f ? rnd_range(s, 0, 0.05f) : 0;
    if (rnd(s) < 0.25f) {
        q->first = (int)(rnd_next(s) % (uint64_t)in->nchannels);
        q->nchan = 1 + (int)(rnd_next(s) % (uint64_t)in->nchannels);
    } else {
        q->first = 0;
        q->nchan = in->nchannels;
    }
    if (q->nchan > 4)
        q->nchan = 4;
}

/* --- compare ------------------------------------------------------------------------- */

int ptool_compare(int argc, char **argv)
{
    const char *file = NULL;
    long n = 100000;
    uint64_t seed = 1;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--queries"))
            n = ptool_int("--queries", ptool_value(argc, argv, &i), 1, 1 << 30);
        else if (!strcmp(argv[i], "--seed"))
            seed = (uint64_t)ptool_int("--seed", ptool_value(argc, argv, &i), 0, 1 << 30) * 2 + 1;
        else if (argv[i][0] == '-')
            ptool_usage("unknown option %s for compare", argv[i]);
        else if (!file)
            file = argv[i];
        else
            ptool_usage("compare takes one file");
    }
    if (!file)
        ptool_usage("compare needs a file");
    ptx_cache *c = ptool_cache(1);
    ptx_texture *t = ptool_open(c, file);
    printf("# %s: fast vs reference filter, %ld random queries per configuration\n", file, n);
    printf("filter\tsharpness\tlerp\tnoedgeblend\tmax_abs_diff\tmean_abs_diff\tnan_mismatch\n");
    double worst = 0;
    long nan_bad_all = 0;
    for (int k = 0; k < NSTANDARD; k++) {
        ptx_filter *fr = make_filter(t, &standard[k], PTX_IMPL_REFERENCE);
        ptx_filter *ff = make_filter(t, &standard[k], PTX_IMPL_FAST);
        uint64_t s = seed;
        double maxd = 0, sumd = 0;
        long count = 0, nan_bad = 0;
        for (long i = 0; i < n; i++) {
            query q;
            random_query(t, &s, &q);
            float a[4] = {NAN, NAN, NAN, NAN}, b[4] = {NAN, NAN, NAN, NAN};
            ptx_filter_eval(fr, a, q.first, q.nchan, q.face, q.u, q.v, q.uw1, q.vw1, q.uw2, q.vw2,
                            q.width, q.blur);
            ptx_filter_eval(ff, b, q.first, q.nchan, q.face, q.u, q.v, q.uw1, q.vw1, q.uw2, q.vw2,
                            q.width, q.blur);
            for (int ch = 0; ch < q.nchan; ch++) {
                if (isnan(a[ch]) || isnan(b[ch])) {
                    nan_bad += isnan(a[ch]) != isnan(b[ch]);
                    continue;
                }
                double d = fabs((double)a[ch] - (double)b[ch]);
                if (d > maxd)
                    maxd = d;
                sumd += d;
                count++;
            }
        }
        printf("%s\t%g\t%d\t%d\t%.3g\t%.3g\t%ld\n", ptx_filter_type_name(standard[k].type),
               standard[k].sharpness, standard[k].lerp, standard[k].noedgeblend, maxd,
               count ? sumd / count : 0, nan_bad);
        if (maxd > worst)
            worst = maxd;
        nan_bad_all += nan_bad;
        ptx_filter_free(fr);
        ptx_filter_free(ff);
    }
    printf("# largest difference %.3g, NaN mismatches %ld\n", worst, nan_bad_all);
    ptx_texture_release(t);
    ptx_cache_free(c);
    return 0;
}

/* --- bench ---------------------------------------------------------------------------- */

typedef struct bench_job {
    ptx_texture *t;
    const config *cfg;
    ptx_filter_impl impl;
    int grid;
    const query *qs;
    long nq;
    double seconds;
    long points;
    float sink;
} bench_job;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void *bench_run(void *arg)
{
    bench_job *j = arg;
    ptx_filter *f = make_filter(j->t, j->cfg, j->impl);
    float r[4], sink = 0;
    float *gout = malloc(17 * 17 * 4 * sizeof(float));
    /* warm the cache with one pass that is not timed */
    for (int pass = 0; pass < 2; pass++) {
        double t0 = now();
        long pts = 0;
        for (long i = 0; i < j->nq; i++) {
            const query *q = &j->qs[i];
            if (j->grid) {
                ptx_grid_query g = {q->face, 16, 16, q->u, q->v, q->uw1, q->vw2, 1, 0, 0, q->nchan};
                ptx_filter_grid(f, &g, gout);
                sink += gout[0];
                pts += 17 * 17;
            } else {
                ptx_filter_eval(f, r, q->first, q->nchan, q->face, q->u, q->v, q->uw1, q->vw1,
                                q->uw2, q->vw2, q->width, q->blur);
                sink += r[0];
                pts++;
            }
        }
        j->seconds = now() - t0;
        j->points = pts;
    }
    j->sink = sink;
    free(gout);
    ptx_filter_free(f);
    return NULL;
}

/* The benchmark mix of issue 4: 70 % axis-aligned 1-4 texels, 15 % magnified
 * 0.25-1 texel, 15 % rotated 4-16 by 1-2 texels.  For grids, (u, v) is the
 * grid origin and uw1 / vw2 its du / dv at 1-2 texels per micropolygon. */
static void bench_query(ptx_texture *t, uint64_t *s, int grid, query *q)
{
    const ptx_info *in = ptx_texture_info(t);
    memset(q, 0, sizeof *q);
    q->face = (int)(rnd_next(s) % (uint64_t)in->nfaces);
    const ptx_faceinfo *fi = ptx_texture_face(t, q->face);
    float tu = 1.0f / (float)(1 << fi->ulog2), tv = 1.0f / (float)(1 << fi->vlog2);
    q->width = 1;
    q->first = 0;
    q->nchan = in->nchannels < 4 ? in->nchannels : 4;
    if (grid) {
        float d = rnd_range(s, 1, 2);
        q->uw1 = d * tu;
        q->vw2 = d * tv;
        q->u = rnd_range(s, 0, fmaxf(0, 1 - 16 * q->uw1));
        q->v = rnd_range(s, 0, fmaxf(0, 1 - 16 * q->vw2));
        return;
    }
    q->u = rnd(s);
    q->v = rnd(s);
    float p = rnd(s);
    if (p < 0.70f) {
        q->uw1 = rnd_range(s, 1, 4) * tu;
        q->vw2 = rnd_range(s, 1, 4) * tv;
    } else if (p < 0.85f) {
        q->uw1 = rnd_range(s, 0.25f, 1) * tu;
        q->vw2 = rnd_range(s, 0.25f, 1) * tv;
    } else {
        float ang = rnd_range(s, 0, 6.2831853f), len = rnd_range(s, 4, 16), wid = rnd_range(s, 1, 2);
        q->uw1 = cosf(ang) * len * tu;
        q->vw1 = sinf(ang) * len * tv;
        q->uw2 = -sinf(ang) * wid * tu;
        q->vw2 = cosf(ang) * wid * tv;
    }
}

/* The lookups of a TSV with the columns of ../shared/ptex-reference/
 * *.filter.tsv (faceid, u, v, uw1, vw1, uw2, vw2, width, blur, firstchan,
 * nchan; the others are not read), checked against the texture so the
 * timed loop sees only valid lookups. */
static query *tsv_queries(const char *path, ptx_texture *t, long *n)
{
    FILE *fp = fopen(path, "r");
    if (!fp)
        ptool_fail("%s: cannot open: %s", path, strerror(errno));
    const ptx_info *in = ptx_texture_info(t);
    int col[NCOL], have_header = 0;
    query *qs = NULL;
    long nq = 0, cap = 0, lineno = 0;
    char *line = NULL;
    size_t lcap = 0;
    ssize_t len;
    while ((len = getline(&line, &lcap, fp)) > 0) {
        lineno++;
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r'))
            line[--len] = 0;
        if (line[0] == '#' || len == 0)
            continue;
        char *fields[64];
        int nf = split_tabs(line, fields, 64);
        if (!have_header) {
            header_columns(fields, nf, col, C_FACE, C_NCHAN, path, lineno);
            have_header = 1;
            continue;
        }
        if (nq == cap) {
            cap = cap ? 2 * cap : 1024;
            qs = realloc(qs, (size_t)cap * sizeof *qs);
            if (!qs)
                ptool_fail("%s: out of memory", path);
        }
        query *q = &qs[nq++];
        row_lookup(fields, nf, col, path, lineno, q);
        if (q->face < 0 || q->face >= in->nfaces)
            ptool_fail("%s:%ld: faceid %s is not a face of the texture (it has %d)", path, lineno,
                       fields[col[C_FACE]], in->nfaces);
    }
    free(line);
    fclose(fp);
    if (nq == 0)
        ptool_fail("%s: no lookups (a header line and rows of the *.filter.tsv columns)", path);
    *n = nq;
    return qs;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int ptool_bench(int argc, char **argv)
{
    const char *file = NULL, *filter = "bicubic", *impl_name = "fast", *tsv = NULL;
    long n = 100000;
    int threads = 1, passes = 5;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--filter"))
            filter = ptool_value(argc, argv, &i);
        else if (!strcmp(argv[i], "--queries")) {
            const char *v = ptool_value(argc, argv, &i);
            /* a count of random lookups, or a file of them */
            if (strspn(v, "0123456789") == strlen(v))
                n = ptool_int("--queries", v, 1, 1 << 28);
            else
                tsv = v;
        } else if (!strcmp(argv[i], "--impl"))
            impl_name = ptool_value(argc, argv, &i);
        else if (!strcmp(argv[i], "--threads"))
            threads = ptool_int("--threads", ptool_value(argc, argv, &i), 1, 64);
        else if (!strcmp(argv[i], "--passes"))
            passes = ptool_int("--passes", ptool_value(argc, argv, &i), 1, 100);
        else if (argv[i][0] == '-')
            ptool_usage("unknown option %s for bench", argv[i]);
        else if (!file)
            file = argv[i];
        else
            ptool_usage("bench takes one file");
    }
    if (!file)
        ptool_usage("bench needs a file");
    int ft = ptx_filter_type_parse(filter);
    if (ft < 0)
        ptool_usage("unknown filter \"%s\"", filter);
    ptx_filter_impl impl;
    int grid = 0;
    if (!strcmp(impl_name, "ref"))
        impl = PTX_IMPL_REFERENCE;
    else if (!strcmp(impl_name, "fast"))
        impl = PTX_IMPL_FAST;
    else if (!strcmp(impl_name, "grid"))
        impl = PTX_IMPL_FAST, grid = 1;
    else
        ptool_usage("--impl is ref, fast or grid");
    if (grid && tsv)
        ptool_usage("--impl grid makes its own grids; --queries TSV is for lookups");
    config cfg = {(ptx_filter_type)ft, 0, 0, 0, 1};
    ptx_cache *c = ptool_cache(1);
    ptx_texture *t = ptool_open(c, file);
    long nq = grid ? (n + 288) / 289 : n;
    query *qs;
    if (tsv) {
        qs = tsv_queries(tsv, t, &nq);
    } else {
        qs = malloc((size_t)nq * sizeof *qs);
        uint64_t s = 12345;
        for (long i = 0; i < nq; i++)
            bench_query(t, &s, grid, &qs[i]);
    }
    printf("# %s: %ld %s%s, filter %s, impl %s, %d thread%s, median of %d pass%s\n", file, nq,
           grid ? (nq == 1 ? "random 16x16 grid (289 points each; --queries counts points)"
                           : "random 16x16 grids (289 points each; --queries counts points)")
           : tsv ? "lookups from " : "lookups of the benchmark mix",
           tsv ? tsv : "", filter, impl_name, threads, threads > 1 ? "s" : "", passes,
           passes > 1 ? "es" : "");
    double *rates = malloc((size_t)passes * sizeof *rates);
    for (int p = 0; p < passes; p++) {
        bench_job jobs[64];
        pthread_t th[64];
        for (int k = 0; k < threads; k++) {
            jobs[k] = (bench_job){t, &cfg, impl, grid, qs, nq, 0, 0, 0};
            pthread_create(&th[k], NULL, bench_run, &jobs[k]);
        }
        double total = 0;
        for (int k = 0; k < threads; k++) {
            pthread_join(th[k], NULL);
            total += jobs[k].points / jobs[k].seconds;
        }
        rates[p] = total;
    }
    qsort(rates, (size_t)passes, sizeof *rates, cmp_double);
    printf("%s\t%s\t%d\t%.0f\t%s\n", filter, impl_name, threads, rates[passes / 2],
           grid ? "grid points/s" : "lookups/s");
    free(rates);
    free(qs);
    ptx_texture_release(t);
    ptx_cache_free(c);
    return 0;
}
