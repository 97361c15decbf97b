/* t_ptex_filter.c: the reference and fast Ptex filters against the public
 * library's numbers, against each other, and against properties that
 * hold for reasons of their own.
 *
 * Reference rows: every *.filter.tsv under ../shared/ptex-reference and
 * ../shared/ptex-legacy (found by walking, so held-out files of the same
 * kinds are covered too) is replayed through ptx_filter_eval with both
 * implementations, and once through `ptex eval --impl fast`.  Point rows
 * and rows on neighbourhood-constant faces must match to the bit, the rest
 * within 1e-5; NaN exactly where the library left its NaN pre-fill, and
 * nothing written past nchan.
 *
 * Fast vs reference: random queries of the reference README's kinds
 * (tests/ptex_queries.h) for every file and configuration.  The grid entry
 * point must equal per-point lookups with footprint (du, 0), (0, dv) to the
 * bit.
 *
 * Written textures: a texture whose first channel is the same value on
 * every texel of every face (the second channel varies, so faces are not
 * constant unless written so) must filter to that value for every filter
 * and footprint, on every reference topology; a linear ramp across an edge
 * between a 32x32 and an 8x8 face must filter to the same value on both
 * sides; a box footprint of exactly one texel of level L must return the
 * texel of level L; and a black-border lookup centred outside its face
 * must equal the lookup at the same place on the face that is there. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ptex.h"
#include "ptx_fast.h"
#include "ptx_vexpf.h"
#include "ptex_queries.h"
#include "testutil.h"

/* --- files -------------------------------------------------------------------- */

/* Every *.filter.tsv of both shared sets, sorted; each set must have some. */
static tu_list filter_files(void)
{
    tu_list l = {0};
    tu_find_files(tu_shared("ptex-reference"), ".filter.tsv", &l);
    int nref = l.n;
    tu_find_files(tu_shared("ptex-legacy"), ".filter.tsv", &l);
    cr_assert(nref > 0, "no *.filter.tsv under %s", tu_shared("ptex-reference"));
    cr_assert(l.n > nref, "no *.filter.tsv under %s", tu_shared("ptex-legacy"));
    return l;
}

/* NAME.filter.tsv -> NAME.ptx (malloc'd). */
static char *ptx_of(const char *tsv)
{
    size_t n = strlen(tsv) - strlen(".filter.tsv");
    char *s = malloc(n + 5);
    memcpy(s, tsv, n);
    strcpy(s + n, ".ptx");
    return s;
}

static const char *base_name(const char *p)
{
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

static uint64_t hash_str(const char *s)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (; *s; s++)
        h = (h ^ (uint8_t)*s) * 0x100000001b3ull;
    return h;
}

/* --- textures and filters ------------------------------------------------------- */

static ptx_cache *new_cache(int premult)
{
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.premultiply = premult;
    ptx_cache *c;
    ptx_err e;
    cr_assert_eq(ptx_cache_new(&o, &c, &e), 0, "%s", e.msg);
    return c;
}

#define MAXF (2 * PQ_MAX_CONFIGS)

/* One file opened through a premultiplying cache and one that does not,
 * with filters made on demand per configuration and implementation. */
typedef struct texset {
    ptx_cache *cache[2];
    ptx_texture *tex[2]; /* by premult */
    pq_config cfg[MAXF];
    ptx_filter *flt[MAXF][2];
    int ncfg;
} texset;

static void ts_open(texset *s, const char *path)
{
    memset(s, 0, sizeof *s);
    for (int p = 0; p < 2; p++) {
        ptx_err e;
        s->cache[p] = new_cache(p);
        cr_assert_eq(ptx_cache_get(s->cache[p], path, &s->tex[p], &e), 0, "%s: %s", path, e.msg);
    }
}

static int same_config(const pq_config *a, const pq_config *b)
{
    return a->type == b->type && a->sharpness == b->sharpness && a->lerp == b->lerp &&
           a->noedgeblend == b->noedgeblend && a->premult == b->premult;
}

static ptx_filter *ts_filter(texset *s, const pq_config *c, ptx_filter_impl impl)
{
    int k = 0;
    while (k < s->ncfg && !same_config(&s->cfg[k], c))
        k++;
    if (k == s->ncfg) {
        cr_assert(k < MAXF, "too many configurations");
        s->cfg[s->ncfg++] = *c;
    }
    if (!s->flt[k][impl]) {
        ptx_filter_opts o = pq_opts(c);
        ptx_err e;
        cr_assert_eq(ptx_filter_new(s->tex[c->premult != 0], &o, impl, &s->flt[k][impl], &e), 0,
                     "%s", e.msg);
    }
    return s->flt[k][impl];
}

static void ts_close(texset *s)
{
    for (int k = 0; k < s->ncfg; k++)
        for (int i = 0; i < 2; i++)
            ptx_filter_free(s->flt[k][i]);
    for (int p = 0; p < 2; p++) {
        ptx_texture_release(s->tex[p]);
        ptx_cache_free(s->cache[p]);
    }
}

static void eval_q(ptx_filter *f, float *out, const pq_query *q)
{
    ptx_filter_eval(f, out, q->first, q->nchan, q->face, q->u, q->v, q->uw1, q->vw1, q->uw2, q->vw2,
                    q->width, q->blur);
}

#define NOUT 8 /* result buffer: every query asks for at most 6 channels */

static void fill_nan(float *p, int n)
{
    for (int i = 0; i < n; i++)
        p[i] = NAN;
}

static int same_bits(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

/* --- the reference tables --------------------------------------------------------- */

enum { RS_EMPTY, RS_VALUE, RS_NAN };

typedef struct frow {
    pq_config c;
    pq_query q;
    int qid;
    int rs[4];
    float r[4];
    char qclass[40];
    char *prefix; /* the line's fields before r0, for the CLI check */
} frow;

typedef struct ftable {
    frow *rows;
    int n;
} ftable;

enum { C_FILTER, C_SHARP, C_LERP, C_NOEDGE, C_PREMULT, C_QID, C_QCLASS, C_FACE, C_U, C_V, C_UW1,
       C_VW1, C_UW2, C_VW2, C_WIDTH, C_BLUR, C_FIRST, C_NCHAN, C_R0, C_R1, C_R2, C_R3, NCOL };
static const char *const colnames[NCOL] = {
    "filter", "sharpness", "lerp", "noedgeblend", "premult", "qid", "qclass", "faceid", "u", "v",
    "uw1", "vw1", "uw2", "vw2", "width", "blur", "firstchan", "nchan", "r0", "r1", "r2", "r3"};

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

/* Next line of a NUL-terminated buffer, NUL-terminated in place. */
static char *next_line(char **cur)
{
    char *s = *cur;
    if (!*s)
        return NULL;
    char *e = strchr(s, '\n');
    if (e) {
        *e = 0;
        *cur = e + 1;
        if (e > s && e[-1] == '\r')
            e[-1] = 0;
    } else {
        *cur = s + strlen(s);
    }
    return s;
}

static void parse_r(const char *s, int *state, float *val)
{
    if (!*s) {
        *state = RS_EMPTY;
        *val = NAN;
        return;
    }
    char *end;
    *val = strtof(s, &end);
    cr_assert(end != s && *end == 0, "bad result field \"%s\"", s);
    *state = isnan(*val) ? RS_NAN : RS_VALUE;
}

static ftable read_table(const char *path)
{
    ftable t = {0};
    char *text = tu_read_file(path, NULL);
    cr_assert(text, "cannot read %s", path);
    char *cur = text, *line;
    int col[NCOL], header = 0, cap = 0;
    while ((line = next_line(&cur))) {
        if (line[0] == '#' || !line[0])
            continue;
        char *f[64];
        int nf = split_tabs(line, f, 64);
        if (!header) {
            for (int k = 0; k < NCOL; k++) {
                col[k] = -1;
                for (int j = 0; j < nf; j++)
                    if (!strcmp(f[j], colnames[k]))
                        col[k] = j;
                cr_assert(col[k] >= 0, "%s: no column \"%s\"", path, colnames[k]);
            }
            header = 1;
            continue;
        }
        cr_assert(nf > col[C_R3], "%s: a row with %d fields", path, nf);
        if (t.n == cap) {
            cap = cap ? 2 * cap : 1024;
            t.rows = realloc(t.rows, (size_t)cap * sizeof *t.rows);
        }
        frow *w = &t.rows[t.n++];
        memset(w, 0, sizeof *w);
        int ft = ptx_filter_type_parse(f[col[C_FILTER]]);
        cr_assert(ft >= 0, "%s: filter \"%s\"", path, f[col[C_FILTER]]);
        w->c.type = (ptx_filter_type)ft;
        w->c.sharpness = strtof(f[col[C_SHARP]], NULL);
        w->c.lerp = atoi(f[col[C_LERP]]);
        w->c.noedgeblend = atoi(f[col[C_NOEDGE]]);
        w->c.premult = atoi(f[col[C_PREMULT]]);
        w->qid = atoi(f[col[C_QID]]);
        snprintf(w->qclass, sizeof w->qclass, "%s", f[col[C_QCLASS]]);
        w->q.face = atoi(f[col[C_FACE]]);
        float *dst[] = {&w->q.u, &w->q.v, &w->q.uw1, &w->q.vw1, &w->q.uw2, &w->q.vw2, &w->q.width,
                        &w->q.blur};
        for (int k = 0; k < 8; k++)
            *dst[k] = strtof(f[col[C_U + k]], NULL);
        w->q.first = atoi(f[col[C_FIRST]]);
        w->q.nchan = atoi(f[col[C_NCHAN]]);
        cr_assert(w->q.nchan <= 4, "%s: nchan %d", path, w->q.nchan);
        for (int k = 0; k < 4; k++)
            parse_r(f[col[C_R0 + k]], &w->rs[k], &w->r[k]);
        /* the fields before r0 (r0..r3 are the last columns) */
        size_t plen = 0;
        for (int j = 0; j < col[C_R0]; j++)
            plen += strlen(f[j]) + 1;
        w->prefix = malloc(plen + 1);
        w->prefix[0] = 0;
        for (int j = 0; j < col[C_R0]; j++) {
            if (j)
                strcat(w->prefix, "\t");
            strcat(w->prefix, f[j]);
        }
    }
    free(text);
    cr_assert(t.n > 0, "%s: no rows", path);
    return t;
}

static void free_table(ftable *t)
{
    for (int i = 0; i < t->n; i++)
        free(t->rows[i].prefix);
    free(t->rows);
}

/* Checks one evaluation (out[NOUT], pre-filled with NaN) against a row:
 * returns 0, or 1 with the reason in msg. */
static int check_row(const frow *w, const float *out, int exact, char *msg, size_t n)
{
    for (int k = 0; k < NOUT; k++) {
        int st = k < 4 ? w->rs[k] : RS_EMPTY;
        float ref = k < 4 ? w->r[k] : NAN;
        if (st != RS_VALUE) {
            if (!isnan(out[k])) {
                snprintf(msg, n, "r%d = %.9g where the library wrote nothing (%s)", k, out[k],
                         st == RS_NAN ? "nan" : "past nchan");
                return 1;
            }
            continue;
        }
        int bad = exact ? !same_bits(out[k], ref) : !(fabsf(out[k] - ref) <= 1e-5f);
        if (bad) {
            snprintf(msg, n, "r%d = %.9g, reference %.9g (%s)", k, out[k], ref,
                     exact ? "must be exact" : "tolerance 1e-5");
            return 1;
        }
    }
    return 0;
}

/* Exact is required for point rows and on neighbourhood-constant faces. */
static int row_exact(ptx_texture *t, const frow *w)
{
    const ptx_faceinfo *fi = ptx_texture_face(t, w->q.face);
    return w->c.type == PTX_F_POINT || (fi && (fi->flags & PTX_FACE_NBCONSTANT));
}

static const char *const impl_name[2] = {"reference", "fast"};

/* The reference's configuration set is the one pq_configs lists, so the
 * random tests below cover what the library was asked. */
static void check_config_set(const char *path, const ftable *t, int has_alpha)
{
    pq_config want[PQ_MAX_CONFIGS];
    int nw = pq_configs(has_alpha, want), seen[PQ_MAX_CONFIGS] = {0};
    for (int i = 0; i < t->n; i++) {
        int k = 0;
        while (k < nw && !same_config(&want[k], &t->rows[i].c))
            k++;
        char buf[128];
        cr_assert(k < nw, "%s: row %d has configuration %s, not in the README's list", path, i,
                  pq_config_name(&t->rows[i].c, buf, sizeof buf));
        seen[k]++;
    }
    for (int k = 0; k < nw; k++) {
        char buf[128];
        cr_expect(seen[k] > 0, "%s: no rows for %s", path, pq_config_name(&want[k], buf, sizeof buf));
        cr_expect_eq(seen[k], seen[0], "%s: %d rows for %s, %d for point", path, seen[k],
                     pq_config_name(&want[k], buf, sizeof buf), seen[0]);
    }
}

Test(ptex_filter, reference_rows_c_api)
{
    tu_list files = filter_files();
    long total = 0, inexact = 0;
    for (int fi = 0; fi < files.n; fi++) {
        const char *tsv = files.v[fi];
        char *ptx = ptx_of(tsv);
        ftable tab = read_table(tsv);
        texset s;
        ts_open(&s, ptx);
        check_config_set(tsv, &tab, ptx_texture_info(s.tex[1])->alphachan >= 0);
        int fails = 0;
        for (int i = 0; i < tab.n; i++) {
            const frow *w = &tab.rows[i];
            int exact = row_exact(s.tex[1], w);
            for (int impl = 0; impl < 2; impl++) {
                float out[NOUT];
                fill_nan(out, NOUT);
                eval_q(ts_filter(&s, &w->c, (ptx_filter_impl)impl), out, &w->q);
                char msg[256], cfg[128];
                if (check_row(w, out, exact, msg, sizeof msg)) {
                    if (fails++ < 8)
                        cr_log_error("%s qid %d (%s) %s, %s: %s", base_name(tsv), w->qid,
                                     w->qclass, pq_config_name(&w->c, cfg, sizeof cfg),
                                     impl_name[impl], msg);
                } else if (!exact) {
                    for (int k = 0; k < 4; k++)
                        if (w->rs[k] == RS_VALUE && !same_bits(out[k], w->r[k])) {
                            inexact++;
                            break;
                        }
                }
                total++;
            }
        }
        cr_expect_eq(fails, 0, "%s: %d of %d evaluations differ from the library", tsv, fails,
                     2 * tab.n);
        ts_close(&s);
        free_table(&tab);
        free(ptx);
    }
    cr_log_info("reference rows: %ld evaluations in %d files, %ld within 1e-5 but not bit-exact",
                total, files.n, inexact);
    tu_list_free(&files);
}

/* `ptex eval FILE --impl fast < TSV` writes the same rows with the values
 * the C API gives, as %.9g (which reads back to the same float). */
Test(ptex_filter, reference_rows_cli)
{
    tu_list files = filter_files();
    for (int fi = 0; fi < files.n; fi++) {
        const char *tsv = files.v[fi];
        char *ptx = ptx_of(tsv);
        ftable tab = read_table(tsv);
        texset s;
        ts_open(&s, ptx);
        char *out = NULL, *err = NULL;
        int rc = tu_run(&out, &err, "'%s' eval '%s' --impl fast < '%s'", tu_bin("ptex"), ptx, tsv);
        cr_assert_eq(rc, 0, "ptex eval %s: exit %d: %s", ptx, rc, err ? err : "");
        char *cur = out, *line;
        int header = 0, i = 0, fails = 0;
        while ((line = next_line(&cur))) {
            if (line[0] == '#' || !line[0])
                continue;
            char *f[64];
            int nf = split_tabs(line, f, 64);
            cr_assert_geq(nf, 5, "ptex eval %s: a line with %d fields", ptx, nf);
            if (!header) {
                cr_assert_str_eq(f[nf - 4], "r0", "ptex eval %s: header ends %s", ptx, f[nf - 4]);
                header = 1;
                continue;
            }
            cr_assert_lt(i, tab.n, "ptex eval %s: more rows than the input", ptx);
            const frow *w = &tab.rows[i++];
            /* the input's leading fields come back unchanged */
            size_t plen = strlen(w->prefix);
            char *joined = malloc(plen + 2);
            joined[0] = 0;
            for (int j = 0; j < nf - 4; j++) {
                if (j)
                    strncat(joined, "\t", plen + 1 - strlen(joined));
                strncat(joined, f[j], plen + 1 - strlen(joined));
            }
            int same_prefix = !strcmp(joined, w->prefix);
            free(joined);
            float api[NOUT];
            fill_nan(api, NOUT);
            eval_q(ts_filter(&s, &w->c, PTX_IMPL_FAST), api, &w->q);
            char msg[256] = "";
            if (!same_prefix)
                snprintf(msg, sizeof msg, "the leading fields changed");
            for (int k = 0; k < 4 && !msg[0]; k++) {
                int st;
                float v;
                parse_r(f[nf - 4 + k], &st, &v);
                if (st != w->rs[k])
                    snprintf(msg, sizeof msg, "r%d is \"%s\", the reference's is %s", k,
                             f[nf - 4 + k], w->rs[k] == RS_EMPTY ? "empty" : w->rs[k] == RS_NAN ? "nan" : "a value");
                else if (st == RS_VALUE && !same_bits(v, api[k]))
                    snprintf(msg, sizeof msg, "r%d is %s, the C API gives %.9g", k, f[nf - 4 + k],
                             api[k]);
            }
            if (msg[0] && fails++ < 8)
                cr_log_error("ptex eval %s qid %d: %s", base_name(ptx), w->qid, msg);
        }
        cr_expect_eq(i, tab.n, "ptex eval %s: %d rows out, %d in", ptx, i, tab.n);
        cr_expect_eq(fails, 0, "ptex eval %s: %d rows differ", ptx, fails);
        free(out);
        free(err);
        ts_close(&s);
        free_table(&tab);
        free(ptx);
    }
    tu_list_free(&files);
}

/* `ptex eval` on rows it cannot take: a field that is not a number (or a
 * switch that is not 0 or 1) stops it at that line; a face the file does not have is written as the
 * library leaves the result (nan) but said, and the exit status is 1. */
Test(ptex_filter, eval_says_which_rows_it_cannot_take)
{
    tu_list files = filter_files();
    char *ptx = ptx_of(files.v[0]);
    char *dir = tu_tmpdir("evalbad");
    const char *head = "filter\tsharpness\tlerp\tnoedgeblend\tpremult\tfaceid\tu\tv\tuw1\tvw1\tuw2"
                       "\tvw2\twidth\tblur\tfirstchan\tnchan\n";
    const char *good = "box\t0\t0\t0\t1\t0\t0.5\t0.5\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n";
    struct { const char *row, *says; int nan_row; } cases[] = {
        {"box\t0\t0\t0\t1\t99999\t0.5\t0.5\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n",
         "stdin:3: faceid 99999 is not a face of", 1},
        {"box\t0\t0\t0\t1\t0\t0.5\tabc\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n",
         "stdin:3: v \"abc\" is not a finite number", 0},
        {"box\t0\t0\t0\t1\t0\t0.5\n", "stdin:3: 7 fields, no \"v\"", 0},
        /* the configuration's columns too: not read as 0 */
        {"box\tabc\t0\t0\t1\t0\t0.5\t0.5\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n",
         "stdin:3: sharpness \"abc\" is not a finite number", 0},
        {"box\t0\tx\t0\t1\t0\t0.5\t0.5\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n",
         "stdin:3: lerp \"x\" is not a finite number", 0},
        {"box\t0\t0\t2\t1\t0\t0.5\t0.5\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n",
         "stdin:3: noedgeblend \"2\" is not 0 or 1", 0},
        {"box\t0\t0\t0\tyes\t0\t0.5\t0.5\t0.1\t0\t0\t0.1\t1\t0\t0\t1\n",
         "stdin:3: premult \"yes\" is not a finite number", 0},
    };
    for (int k = 0; k < 7; k++) {
        char text[1024], *path = malloc(strlen(dir) + 16);
        snprintf(text, sizeof text, "%s%s%s", head, good, cases[k].row);
        sprintf(path, "%s/q%d.tsv", dir, k);
        cr_assert_eq(tu_write_file(path, text, strlen(text)), 0);
        char *out = NULL, *err = NULL;
        int rc = tu_run(&out, &err, "'%s' eval '%s' < '%s'", tu_bin("ptex"), ptx, path);
        cr_assert_eq(rc, 1, "case %d: exit %d: %s", k, rc, err);
        cr_assert_not_null(strstr(err, cases[k].says), "case %d: \"%s\" not in: %s", k,
                           cases[k].says, err);
        /* the good row is written with a value either way; the bad face's
         * row as nan */
        cr_assert_not_null(strstr(out, "\t0.5\t0.5\t0.1\t"), "case %d: %s", k, out);
        cr_assert_eq(strstr(out, "\tnan\t") != NULL, cases[k].nan_row, "case %d: %s", k, out);
        free(out);
        free(err);
        free(path);
    }
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
    free(ptx);
    tu_list_free(&files);
}

/* `ptex bench FILE --queries TSV` times the lookups of a query file: every
 * row of a reference file (counted here by this file's own reader), with
 * the filter --filter names.  A damaged file is refused before timing,
 * naming the file, the line and what is wrong. */
Test(ptex_filter, bench_replays_the_lookups_of_a_tsv)
{
    tu_list files = filter_files();
    const char *tsv = files.v[0];
    char *ptx = ptx_of(tsv);
    ftable tab = read_table(tsv);
    char *out = NULL, *err = NULL;
    int rc = tu_run(&out, &err, "'%s' bench '%s' --filter box --passes 1 --queries '%s'",
                    tu_bin("ptex"), ptx, tsv);
    cr_assert_eq(rc, 0, "ptex bench %s: exit %d: %s", tsv, rc, err);
    char want[2200];
    snprintf(want, sizeof want, "# %s: %d lookups from %s, filter box, impl fast", ptx, tab.n, tsv);
    cr_assert(!strncmp(out, want, strlen(want)), "want \"%s\", got: %s", want, out);
    const char *last = strstr(out, "\nbox\tfast\t1\t");
    cr_assert_not_null(last, "no result line: %s", out);
    cr_assert_gt(strtod(last + strlen("\nbox\tfast\t1\t"), NULL), 0, "%s", out);
    free(out);
    free(err);

    char *dir = tu_tmpdir("benchtsv");
    const char *head = "faceid\tu\tv\tuw1\tvw1\tuw2\tvw2\twidth\tblur\tfirstchan\tnchan\n";
    const char *row = "0\t0.5\t0.5\t0.01\t0\t0\t0.01\t1\t0\t0\t3\n";
    char bodies[4][512];
    snprintf(bodies[0], sizeof bodies[0], "faceid\tu\tuw1\tvw1\tuw2\tvw2\twidth\tblur\tfirstchan\tnchan\n%s", row);
    snprintf(bodies[1], sizeof bodies[1], "%s%s0\t0.5\tabc\t0.01\t0\t0\t0.01\t1\t0\t0\t3\n", head, row);
    snprintf(bodies[2], sizeof bodies[2], "%s# a comment\n%s99999\t0.5\t0.5\t0.01\t0\t0\t0.01\t1\t0\t0\t3\n", head, row);
    snprintf(bodies[3], sizeof bodies[3], "# only a comment and the header\n%s", head);
    const char *says[4] = {":1: the header has no \"v\" column", ":3: v \"abc\" is not a finite number",
                           ":4: faceid 99999 is not a face", ": no lookups"};
    for (int k = 0; k < 4; k++) {
        char name[40];
        snprintf(name, sizeof name, "bad%d.tsv", k);
        char *path = malloc(strlen(dir) + sizeof name + 2);
        sprintf(path, "%s/%s", dir, name);
        cr_assert_eq(tu_write_file(path, bodies[k], strlen(bodies[k])), 0);
        rc = tu_run(&out, &err, "'%s' bench '%s' --queries '%s'", tu_bin("ptex"), ptx, path);
        cr_assert_eq(rc, 1, "%s: exit %d: %s", name, rc, err);
        char place[600];
        snprintf(place, sizeof place, "%s%s", path, says[k]);
        cr_assert_not_null(strstr(err, place), "%s: \"%s\" not in: %s", name, place, err);
        cr_assert_null(strstr(out, "lookups/s"), "%s: timed anyway: %s", name, out);
        free(out);
        free(err);
        free(path);
    }
    /* the grid path makes its own grids: a usage error, not a silent ignore */
    rc = tu_run(NULL, &err, "'%s' bench '%s' --impl grid --queries '%s'", tu_bin("ptex"), ptx, tsv);
    cr_assert_eq(rc, 2, "exit %d: %s", rc, err);
    free(err);
    tu_run(NULL, NULL, "rm -rf '%s'", dir);
    free(dir);
    free_table(&tab);
    free(ptx);
    tu_list_free(&files);
}

/* --- fast vs reference on random queries ----------------------------------------- */

static long env_long(const char *name, long dflt)
{
    const char *s = getenv(name);
    return s && *s ? strtol(s, NULL, 10) : dflt;
}

/* PTEX_FILTER_QUERIES overrides the count per file and configuration. */
Test(ptex_filter, fast_equals_reference_random)
{
    long nq = env_long("PTEX_FILTER_QUERIES", 10000);
    tu_list files = filter_files();
    double worst = 0;
    for (int fi = 0; fi < files.n; fi++) {
        char *ptx = ptx_of(files.v[fi]);
        texset s;
        ts_open(&s, ptx);
        pq_config cfg[PQ_MAX_CONFIGS];
        int ncfg = pq_configs(ptx_texture_info(s.tex[1])->alphachan >= 0, cfg);
        for (int k = 0; k < ncfg; k++) {
            ptx_filter *fr = ts_filter(&s, &cfg[k], PTX_IMPL_REFERENCE);
            ptx_filter *ff = ts_filter(&s, &cfg[k], PTX_IMPL_FAST);
            pq_rng rng = {hash_str(base_name(ptx)) + (uint64_t)k};
            double maxd = 0;
            long nan_bad = 0, values = 0;
            pq_query bad = {0};
            for (long i = 0; i < nq; i++) {
                pq_query q;
                pq_random(s.tex[cfg[k].premult], &rng, &q);
                float a[NOUT], b[NOUT];
                fill_nan(a, NOUT);
                fill_nan(b, NOUT);
                eval_q(fr, a, &q);
                eval_q(ff, b, &q);
                for (int c = 0; c < NOUT; c++) {
                    if (isnan(a[c]) || isnan(b[c])) {
                        if (isnan(a[c]) != isnan(b[c]) && nan_bad++ == 0)
                            bad = q;
                        continue;
                    }
                    double d = fabs((double)a[c] - (double)b[c]);
                    if (d > maxd) {
                        maxd = d;
                        if (d > 1e-5)
                            bad = q;
                    }
                    values++;
                }
            }
            char buf[128];
            pq_config_name(&cfg[k], buf, sizeof buf);
            cr_expect(maxd <= 1e-5, "%s %s: fast and reference differ by %.3g (face %d u %.9g v %.9g "
                      "uw %.9g %.9g %.9g %.9g width %g blur %g)", ptx, buf, maxd, bad.face, bad.u,
                      bad.v, bad.uw1, bad.vw1, bad.uw2, bad.vw2, bad.width, bad.blur);
            cr_expect_eq(nan_bad, 0, "%s %s: NaN in one implementation only in %ld channels (first: "
                         "face %d u %.9g v %.9g)", ptx, buf, nan_bad, bad.face, bad.u, bad.v);
            cr_expect_gt(values, nq / 2, "%s %s: only %ld values compared", ptx, buf, values);
            if (maxd > worst)
                worst = maxd;
        }
        ts_close(&s);
        free(ptx);
    }
    cr_log_info("fast vs reference: %ld queries per file and configuration, max |diff| %.3g", nq,
                worst);
    tu_list_free(&files);
}

/* --- the grid entry point --------------------------------------------------------- */

/* One random grid as the brief of issue 4 describes shading grids: one
 * face, one du x dv, anywhere on (or partly off) the face. */
static void random_grid(ptx_texture *t, pq_rng *r, ptx_grid_query *g)
{
    const ptx_info *in = ptx_texture_info(t);
    int face = pq_int(r, in->nfaces);
    if (pq_int(r, 3) == 0) { /* favour the largest faces: that is where the tiles are */
        int best = -1;
        for (int f = 0; f < in->nfaces; f++) {
            const ptx_faceinfo *fi = ptx_texture_face(t, f);
            if (fi->ulog2 + fi->vlog2 > best)
                best = fi->ulog2 + fi->vlog2;
        }
        do
            face = pq_int(r, in->nfaces);
        while (ptx_texture_face(t, face)->ulog2 + ptx_texture_face(t, face)->vlog2 != best);
    }
    const ptx_faceinfo *fi = ptx_texture_face(t, face);
    float tu = 1.0f / (float)(1 << fi->ulog2), tv = 1.0f / (float)(1 << fi->vlog2);
    memset(g, 0, sizeof *g);
    g->faceid = face;
    g->nu = pq_int(r, 16) == 0 ? 0 : 1 + pq_int(r, 32);
    g->nv = pq_int(r, 16) == 0 ? 0 : 1 + pq_int(r, 32);
    float tex = pq_range(r, 0.25f, 4);
    g->du = tex * tu * (pq_int(r, 3) == 0 ? pq_range(r, 0.5f, 2) : 1);
    g->dv = tex * tv;
    if (pq_int(r, 10) == 0)
        g->du = -g->du;
    if (pq_int(r, 10) == 0)
        g->dv = -g->dv;
    switch (pq_int(r, 4)) {
    case 0: /* inside the face */
        g->u0 = pq_range(r, 0, 1 - fminf(1, g->nu * fabsf(g->du)));
        g->v0 = pq_range(r, 0, 1 - fminf(1, g->nv * fabsf(g->dv)));
        break;
    case 1: /* across an edge or a corner */
        g->u0 = pq_range(r, -0.5f * g->nu * fabsf(g->du), 1);
        g->v0 = pq_range(r, -0.5f * g->nv * fabsf(g->dv), 1);
        break;
    default: /* anywhere, partly outside [0, 1] */
        g->u0 = pq_range(r, -0.3f, 1.2f);
        g->v0 = pq_range(r, -0.3f, 1.2f);
        break;
    }
    pq_query q;
    pq_rest(r, in->nchannels, &q);
    g->width = q.width;
    g->blur = q.blur;
    g->firstchan = q.first;
    g->nchan = q.nchan;
}

/* PTEX_FILTER_GRIDS overrides the grid count per file. */
Test(ptex_filter, grid_equals_points)
{
    long ngrids = env_long("PTEX_FILTER_GRIDS", 240);
    tu_list files = filter_files();
    size_t cap = 33 * 33 * 8 + 16;
    float *out = malloc(cap * sizeof(float)), *pt = malloc(cap * sizeof(float));
    long points = 0;
    for (int fi = 0; fi < files.n; fi++) {
        char *ptx = ptx_of(files.v[fi]);
        texset s;
        ts_open(&s, ptx);
        const ptx_info *in = ptx_texture_info(s.tex[1]);
        pq_config cfg[PQ_MAX_CONFIGS];
        int ncfg = pq_configs(in->alphachan >= 0, cfg);
        pq_rng rng = {hash_str(base_name(ptx)) ^ 0x6772696400ull};
        int fails = 0;
        for (long gi = 0; gi < ngrids; gi++) {
            pq_config c = cfg[pq_int(&rng, ncfg)];
            if (in->alphachan >= 0 && pq_int(&rng, 4) == 0)
                c.premult = !c.premult;
            ptx_filter_impl impl = pq_int(&rng, 5) == 0 ? PTX_IMPL_REFERENCE : PTX_IMPL_FAST;
            ptx_filter *f = ts_filter(&s, &c, impl);
            ptx_grid_query g;
            random_grid(s.tex[c.premult], &rng, &g);
            int want = g.nchan < in->nchannels - g.firstchan ? g.nchan : in->nchannels - g.firstchan;
            if (want < 0)
                want = 0;
            size_t np = (size_t)(g.nu + 1) * (size_t)(g.nv + 1);
            fill_nan(out, (int)cap);
            fill_nan(pt, (int)cap);
            int nch = ptx_filter_grid(f, &g, out);
            cr_assert_eq(nch, want, "%s: grid returned %d channels for firstchan %d nchan %d", ptx,
                         nch, g.firstchan, g.nchan);
            for (size_t k = np * (size_t)nch; k < cap; k++)
                cr_assert(isnan(out[k]), "%s: the grid wrote past its %zu points", ptx, np);
            for (int j = 0; j <= g.nv; j++)
                for (int i = 0; i <= g.nu; i++) {
                    float u = g.u0 + (float)i * g.du, v = g.v0 + (float)j * g.dv;
                    float *p = pt + ((size_t)j * (g.nu + 1) + i) * nch;
                    ptx_filter_eval(f, p, g.firstchan, nch, g.faceid, u, v, g.du, 0, 0, g.dv,
                                    g.width, g.blur);
                }
            points += (long)np;
            for (size_t p = 0; p < np; p++) {
                if (!memcmp(out + p * nch, pt + p * nch, (size_t)nch * sizeof(float)))
                    continue;
                char buf[128];
                if (fails++ < 8)
                    cr_log_error("%s %s %s: grid face %d %dx%d u0 %.9g v0 %.9g du %.9g dv %.9g "
                                 "width %g blur %g chans %d+%d: point (%zu, %zu) is %.9g, "
                                 "ptx_filter_eval gives %.9g", base_name(ptx),
                                 pq_config_name(&c, buf, sizeof buf), impl_name[impl], g.faceid,
                                 g.nu, g.nv, g.u0, g.v0, g.du, g.dv, g.width, g.blur, g.firstchan,
                                 nch, p % (size_t)(g.nu + 1), p / (size_t)(g.nu + 1),
                                 out[p * nch], pt[p * nch]);
                break;
            }
        }
        cr_expect_eq(fails, 0, "%s: %d of %ld grids differ from per-point lookups", ptx, fails, ngrids);
        ts_close(&s);
        free(ptx);
    }
    cr_log_info("grids: %ld points compared", points);
    free(out);
    free(pt);
    tu_list_free(&files);
}

/* --- kernel helpers ------------------------------------------------------------------ */

/* The kernel builders' inline floor and ceil (ptx_filter_int.h) must be
 * floorf and ceilf exactly, signed zeros included: kernel weights come
 * from them, and the filters promise the reference's bits.  Checked on
 * every 4099th bit pattern, plus every float near the integers where
 * the two differ from truncation. */
static void check_floor_ceil(float x, int *fails)
{
    float f = ptxk_floor(x), c = ptxk_ceil(x), ef = floorf(x), ec = ceilf(x);
    int ok = isnan(x) ? isnan(f) && isnan(c) : same_bits(f, ef) && same_bits(c, ec);
    if (!ok && (*fails)++ < 4)
        cr_log_error("x = %a: floor %a (floorf %a), ceil %a (ceilf %a)", x, f, ef, c, ec);
}

Test(ptex_filter, kernel_floor_and_ceil_are_floorf_and_ceilf)
{
    int fails = 0;
    for (uint64_t b = 0; b < (1ull << 32); b += 4099) {
        uint32_t bits = (uint32_t)b;
        float x;
        memcpy(&x, &bits, 4);
        check_floor_ceil(x, &fails);
    }
    for (int i = -70; i <= 70; i++)
        for (int k = -3; k <= 3; k++) {
            float x = (float)i * 0.5f;
            for (int s = 0; s < (k < 0 ? -k : k); s++)
                x = nextafterf(x, k < 0 ? -INFINITY : INFINITY);
            check_floor_ceil(x, &fails);
        }
    float special[] = {0.0f, -0.0f, INFINITY, -INFINITY, NAN, 0x1p23f, -0x1p23f, 0x1.fffffep22f,
                       -0x1.fffffep22f, 0x1p-149f, -0x1p-149f, 0x1p31f, -0x1p31f};
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++)
        check_floor_ceil(special[i], &fails);
    cr_expect_eq(fails, 0, "%d floats where the helpers differ from floorf/ceilf", fails);
}

/* The fast gaussian's taps use ptxv_expf4, which must give expf's bits
 * for every float (it hands those outside its range to expf): checked on
 * every 97th bit pattern, for each form this CPU can run.  The form the
 * filter picks must be one that matched, and on x86-64 with glibc it must
 * be a vector form, or the check that picks it has stopped recognising
 * the library. */
Test(ptex_filter, vector_expf_gives_the_c_librarys_bits)
{
    int form = ptxv_expf_form();
    cr_log_info("expf form %d (0 libm, 1 plain, 2 fused)", form);
#if defined(__x86_64__) && defined(__GLIBC__)
    cr_expect_neq(form, PTXV_EXPF_LIBM, "no vector form reproduces glibc's expf");
#endif
    int forms[2] = {PTXV_EXPF_PLAIN, PTXV_EXPF_FUSED};
    for (int k = 0; k < 2; k++) {
        int f = forms[k];
        if (f == PTXV_EXPF_FUSED &&
            !(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")))
            continue;
        long bad = 0, bad8 = 0, n = 0;
        for (uint64_t b = 0; b < (1ull << 32); b += 8 * 97) {
            float x[8], got[8], got8[8];
            for (int l = 0; l < 8; l++) {
                uint32_t u = (uint32_t)(b + (uint64_t)l * 31);
                memcpy(&x[l], &u, 4);
            }
            ptxv_expf4(f, x, got);
            ptxv_expf4(f, x + 4, got + 4);
            ptxv_expf8(f, x, got8); /* must be the same bits as the fours */
            for (int l = 0; l < 8; l++, n++) {
                float want = expf(x[l]);
                if (!same_bits(want, got[l]) && bad++ < 3)
                    cr_log_warn("form %d: expf(%a) = %a, vector %a", f, x[l], want, got[l]);
                if (!same_bits(got[l], got8[l]) && bad8++ < 3)
                    cr_log_warn("form %d: expf(%a): 4 lanes %a, 8 lanes %a", f, x[l], got[l],
                                got8[l]);
            }
        }
        cr_log_info("form %d: %ld of %ld floats differ from expf", f, bad, n);
        cr_expect_eq(bad8, 0, "form %d: 8 lanes differ from 4 on %ld floats", f, bad8);
        if (f == form)
            cr_expect_eq(bad, 0, "the chosen form %d differs from expf on %ld floats", f, bad);
    }
}

/* --- instruction sets --------------------------------------------------------------- */

/* The fast filter's texel loops come in scalar, SSE2 and F16C forms
 * (ptx_fast.h), picked by what the CPU has.  Each form does the same
 * multiplies and adds in the same order, so all must give the same bits:
 * checked on random lookups and grids on every reference file and
 * configuration, against the scalar loops. */
Test(ptex_filter, every_instruction_set_gives_the_same_bits)
{
    long nq = env_long("PTEX_FILTER_QUERIES", 10000) / 5;
    int best = ptxf_isa_best();
    cr_log_info("instruction sets up to %d (0 scalar, 1 SSE2, 2 F16C)", best);
    tu_list files = filter_files();
    size_t cap = 33 * 33 * 8;
    float *go = malloc(cap * sizeof(float)), *gs = malloc(cap * sizeof(float));
    long compared = 0;
    for (int fi = 0; fi < files.n; fi++) {
        char *ptx = ptx_of(files.v[fi]);
        texset s[2];
        ts_open(&s[0], ptx);
        ts_open(&s[1], ptx);
        const ptx_info *in = ptx_texture_info(s[0].tex[1]);
        pq_config cfg[PQ_MAX_CONFIGS];
        int ncfg = pq_configs(in->alphachan >= 0, cfg);
        for (int isa = 1; isa <= best; isa++)
            for (int k = 0; k < ncfg; k++) {
                ptx_filter *fs = ts_filter(&s[0], &cfg[k], PTX_IMPL_FAST);
                ptx_filter *fv = ts_filter(&s[1], &cfg[k], PTX_IMPL_FAST);
                ptxf_set_isa(fs, PTXF_ISA_SCALAR);
                ptxf_set_isa(fv, isa);
                pq_rng rng = {hash_str(base_name(ptx)) + (uint64_t)k * 31 + (uint64_t)isa};
                int fails = 0;
                for (long i = 0; i < nq; i++) {
                    pq_query q;
                    pq_random(s[0].tex[cfg[k].premult], &rng, &q);
                    float a[NOUT], b[NOUT];
                    fill_nan(a, NOUT);
                    fill_nan(b, NOUT);
                    eval_q(fs, a, &q);
                    eval_q(fv, b, &q);
                    int c = 0;
                    while (c < NOUT && same_bits(a[c], b[c]))
                        c++;
                    if (c < NOUT && fails++ < 4)
                        cr_log_error("%s config %d isa %d: face %d u %.9g v %.9g: channel %d "
                                     "%.9g vs scalar %.9g", base_name(ptx), k, isa, q.face, q.u,
                                     q.v, c, b[c], a[c]);
                    compared++;
                }
                for (long i = 0; i < nq / 100 && in->meshtype == PTX_MESH_QUAD; i++) {
                    ptx_grid_query g;
                    random_grid(s[0].tex[cfg[k].premult], &rng, &g);
                    fill_nan(go, (int)cap);
                    fill_nan(gs, (int)cap);
                    ptx_filter_grid(fs, &g, gs);
                    ptx_filter_grid(fv, &g, go);
                    if (memcmp(go, gs, cap * sizeof(float)) && fails++ < 4)
                        cr_log_error("%s config %d isa %d: grid on face %d differs", base_name(ptx),
                                     k, isa, g.faceid);
                }
                cr_expect_eq(fails, 0, "%s config %d: instruction set %d differs from the scalar "
                             "loops %d times", base_name(ptx), k, isa, fails);
            }
        ts_close(&s[0]);
        ts_close(&s[1]);
        free(ptx);
    }
    cr_log_info("%ld lookups compared across instruction sets", compared);
    free(go);
    free(gs);
    tu_list_free(&files);
}

/* A one-face quad texture of 2^ul x 2^vl texels at path (clamp borders). */
static void write_one_face(const char *path, ptx_dtype dt, int nc, int ul, int vl, int mipmaps,
                           const void *data)
{
    ptx_writer_opts o = {sizeof o, PTX_MESH_QUAD, dt, nc, -1, 1, mipmaps,
                         PTX_BORDER_CLAMP, PTX_BORDER_CLAMP, PTX_EDGE_NONE};
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    ptx_faceinfo info = {(int8_t)ul, (int8_t)vl, 0, 0, {-1, -1, -1, -1}};
    cr_assert_eq(ptx_writer_face(w, 0, &info, data, 0, &e), 0, "%s", e.msg);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
}

/* Every one of the 65536 halves, as texels of a 2-channel texture, read
 * back through a box footprint of exactly one texel (weight 1, so the
 * result is 0 + the texel's float): each instruction set's conversion must
 * equal ptx_half_to_float, zeros, subnormals, infinities and NaNs
 * included; and so must the point filter's, for 1 and 2 channels. */
Test(ptex_filter, every_half_converts_exactly_on_every_instruction_set)
{
    char *dir = tu_tmpdir("ptex_filter");
    cr_assert(dir);
    char path[1400];
    snprintf(path, sizeof path, "%s/halves.ptx", dir);
    const int UL = 7, VL = 8, W = 1 << UL, H = 1 << VL, NC = 2;
    uint16_t *data = malloc(sizeof(uint16_t) * (size_t)(W * H * NC));
    for (int i = 0; i < W * H * NC; i++)
        data[i] = (uint16_t)i;
    write_one_face(path, PTX_DT_HALF, NC, UL, VL, 0, data);
    texset s;
    ts_open(&s, path);
    pq_config box = {PTX_F_BOX, 0, 0, 0, 0};
    ptx_filter *f = ts_filter(&s, &box, PTX_IMPL_FAST);
    int best = ptxf_isa_best();
    float du = ldexpf(1, -UL), dv = ldexpf(1, -VL);
    for (int isa = 0; isa <= best; isa++) {
        ptxf_set_isa(f, isa);
        int fails = 0;
        for (int j = 0; j < H; j++)
            for (int i = 0; i < W; i++) {
                float got[NC];
                ptx_filter_eval(f, got, 0, NC, 0, ((float)i + 0.5f) * du, ((float)j + 0.5f) * dv,
                                du, 0, 0, dv, 1, 0);
                for (int c = 0; c < NC; c++) {
                    uint16_t h = data[(j * W + i) * NC + c];
                    /* the filter sums into +0, which turns -0 into +0 */
                    float want = 0.0f + ptx_half_to_float(h);
                    int ok = isnan(want) ? isnan(got[c]) : same_bits(got[c], want);
                    if (!ok && fails++ < 4)
                        cr_log_error("isa %d: half 0x%04x reads as %.9g, not %.9g", isa, h, got[c],
                                     want);
                }
            }
        cr_expect_eq(fails, 0, "instruction set %d: %d halves converted wrongly", isa, fails);
    }
    /* the point filter converts the texel itself (no sum: -0 stays -0),
     * with F16C too where the CPU has it */
    pq_config point = {PTX_F_POINT, 0, 0, 0, 0};
    ptx_filter *fp = ts_filter(&s, &point, PTX_IMPL_FAST);
    for (int isa = 0; isa <= best; isa++) {
        ptxf_set_isa(fp, isa);
        int fails = 0;
        for (int j = 0; j < H; j++)
            for (int i = 0; i < W; i++)
                for (int nc = 1; nc <= NC; nc++) {
                    float got[NC];
                    ptx_filter_eval(fp, got, 0, nc, 0, ((float)i + 0.5f) * du,
                                    ((float)j + 0.5f) * dv, 0, 0, 0, 0, 1, 0);
                    for (int c = 0; c < nc; c++) {
                        uint16_t h = data[(j * W + i) * NC + c];
                        float want = ptx_half_to_float(h);
                        int ok = isnan(want) ? isnan(got[c]) : same_bits(got[c], want);
                        if (!ok && fails++ < 4)
                            cr_log_error("point, isa %d, %d channels: half 0x%04x reads as %.9g, "
                                         "not %.9g",
                                         isa, nc, h, got[c], want);
                    }
                }
        cr_expect_eq(fails, 0, "point filter, instruction set %d: %d halves converted wrongly", isa,
                     fails);
    }
    free(data);
    ts_close(&s);
    unlink(path);
    rmdir(dir);
    free(dir);
}

/* --- written textures ------------------------------------------------------------ */

typedef struct wtex {
    ptx_writer_opts o;
    ptx_faceinfo *faces;
} wtex;

static void put_elem(void *dst, ptx_dtype dt, size_t i, float v)
{
    switch (dt) {
    case PTX_DT_UINT8: ((uint8_t *)dst)[i] = (uint8_t)lrintf(v * 255.0f); break;
    case PTX_DT_UINT16: ((uint16_t *)dst)[i] = (uint16_t)lrintf(v * 65535.0f); break;
    case PTX_DT_HALF: ((uint16_t *)dst)[i] = ptx_float_to_half(v); break;
    default: ((float *)dst)[i] = v; break;
    }
}

static float hash_unit(uint64_t x)
{
    pq_rng r = {x};
    return pq_unit(&r);
}

/* Every reference topology, with channel 0 the same value v everywhere
 * (0.5, or 128/255, 32768/65535 for the integer types) and channel 1
 * noise; every fifth face written as a constant.  Weights are normalised
 * by their sum, so every lookup must return v, whatever the kernel, the
 * edges it crosses, the resolutions it meets and the level it reads. */
Test(ptex_filter, uniform_channel_filters_to_itself)
{
    tu_list files = filter_files();
    char *dir = tu_tmpdir("ptex_filter");
    cr_assert(dir);
    long nq = env_long("PTEX_FILTER_UNIFORM_QUERIES", 600);
    double worst = 0;
    for (int fi = 0; fi < files.n; fi++) {
        char *src = ptx_of(files.v[fi]);
        ptx_cache *c0 = new_cache(1);
        ptx_texture *t0;
        ptx_err e;
        cr_assert_eq(ptx_cache_get(c0, src, &t0, &e), 0, "%s", e.msg);
        const ptx_info *in = ptx_texture_info(t0);
        ptx_dtype dt = (ptx_dtype)(fi % 4);
        ptx_writer_opts o = {sizeof o, in->meshtype, dt, 2, -1, in->nfaces, 1,
                             PTX_BORDER_CLAMP, PTX_BORDER_CLAMP, PTX_EDGE_NONE};
        char path[1400];
        snprintf(path, sizeof path, "%s/uniform_%d.ptx", dir, fi);
        ptx_writer *w;
        cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
        int es = ptx_dtype_size(dt);
        for (int f = 0; f < in->nfaces; f++) {
            ptx_faceinfo info = *ptx_texture_face(t0, f);
            info.flags &= PTX_FACE_SUBFACE;
            /* at most 128 texels a side, keeping the aspect ratio (and the
             * squareness of triangles): the topology is what counts here */
            int shift = (info.ulog2 > info.vlog2 ? info.ulog2 : info.vlog2) - 7;
            if (shift > 0) {
                info.ulog2 = (int8_t)(info.ulog2 > shift ? info.ulog2 - shift : 0);
                info.vlog2 = (int8_t)(info.vlog2 > shift ? info.vlog2 - shift : 0);
            }
            size_t n = (size_t)1 << (info.ulog2 + info.vlog2);
            uint8_t *data = malloc(n * 2 * (size_t)es);
            for (size_t i = 0; i < n; i++) {
                put_elem(data, dt, 2 * i, 0.5f);
                put_elem(data, dt, 2 * i + 1, hash_unit(((uint64_t)f << 32) + i));
            }
            if (f % 5 == 2)
                cr_assert_eq(ptx_writer_const_face(w, f, &info, data + 2 * es, &e), 0, "%s", e.msg);
            else
                cr_assert_eq(ptx_writer_face(w, f, &info, data, 0, &e), 0, "%s", e.msg);
            free(data);
        }
        cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
        uint8_t vbits[4];
        put_elem(vbits, dt, 0, 0.5f);
        float v;
        ptx_to_float(&v, vbits, dt, 1);
        int tri = in->meshtype == PTX_MESH_TRIANGLE;
        ptx_texture_release(t0);
        ptx_cache_free(c0);

        texset s;
        ts_open(&s, path);
        pq_config cfg[PQ_MAX_CONFIGS];
        int ncfg = pq_configs(0, cfg);
        pq_rng rng = {hash_str(base_name(src)) ^ 0x756e69ull};
        int fails = 0;
        for (int k = 0; k < ncfg; k++)
            for (int impl = 0; impl < 2; impl++) {
                ptx_filter *f = ts_filter(&s, &cfg[k], (ptx_filter_impl)impl);
                /* kernels without negative lobes keep channel 1 in the data's range */
                int nonneg = tri || cfg[k].type == PTX_F_BOX || cfg[k].type == PTX_F_BILINEAR ||
                             cfg[k].type == PTX_F_GAUSSIAN || cfg[k].type == PTX_F_BSPLINE ||
                             (cfg[k].type == PTX_F_BICUBIC && cfg[k].sharpness == 0);
                for (long i = 0; i < nq; i++) {
                    pq_query q;
                    do /* triangles: the filter finds no texel outside the triangle */
                        pq_random(s.tex[1], &rng, &q);
                    while (tri && !(q.u >= 0 && q.v >= 0 && q.u + q.v <= 1));
                    float out[NOUT];
                    fill_nan(out, NOUT);
                    ptx_filter_eval(f, out, 0, 2, q.face, q.u, q.v, q.uw1, q.vw1, q.uw2, q.vw2,
                                    q.width, q.blur);
                    double d = fabs((double)out[0] - v);
                    if (!(d <= 2e-6)) {
                        char buf[128];
                        if (fails++ < 8)
                            cr_log_error("%s (topology of %s, %s) %s %s: face %d u %.9g v %.9g "
                                         "uw %.9g %.9g %.9g %.9g width %g blur %g: %.9g, not %.9g",
                                         path, base_name(src), ptx_dtype_name(dt),
                                         pq_config_name(&cfg[k], buf, sizeof buf), impl_name[impl],
                                         q.face, q.u, q.v, q.uw1, q.vw1, q.uw2, q.vw2, q.width,
                                         q.blur, out[0], v);
                    } else if (d > worst) {
                        worst = d;
                    }
                    if (nonneg && !(out[1] >= 0 && out[1] <= 1) && fails++ < 8)
                        cr_log_error("%s: channel 1 is %.9g, outside the data's [0, 1]", path,
                                     out[1]);
                }
            }
        cr_expect_eq(fails, 0, "%s (topology of %s): %d lookups missed the uniform value", path,
                     src, fails);
        ts_close(&s);
        unlink(path);
        free(src);
    }
    cr_log_info("uniform channel: largest deviation %.3g", worst);
    rmdir(dir);
    free(dir);
    tu_list_free(&files);
}

/* Three faces in a row: face 0 at 32x32, faces 1 and 2 at 8x8, holding
 * value = A + G*X + H*Y at the texel centres, with X in [0, 3] the
 * position along the row and Y = v. */
#define RAMP_A 0.2f
#define RAMP_G 0.25f
#define RAMP_H 0.1f

static float ramp(float X, float Y) { return RAMP_A + RAMP_G * X + RAMP_H * Y; }

static void write_ramp(const char *path)
{
    ptx_writer_opts o = {sizeof o, PTX_MESH_QUAD, PTX_DT_FLOAT, 1, -1, 3, 1,
                         PTX_BORDER_CLAMP, PTX_BORDER_CLAMP, PTX_EDGE_NONE};
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    for (int f = 0; f < 3; f++) {
        int lg = f == 0 ? 5 : 3, R = 1 << lg;
        /* edges 0..3 = bottom, right, top, left: face f's right edge is
         * face f+1's left edge */
        ptx_faceinfo info = {(int8_t)lg, (int8_t)lg, 0, 0, {-1, -1, -1, -1}};
        if (f < 2) {
            info.adjfaces[1] = f + 1;
            info.adjedges |= (uint8_t)(3 << 2);
        }
        if (f > 0) {
            info.adjfaces[3] = f - 1;
            info.adjedges |= (uint8_t)(1 << 6);
        }
        float *data = malloc(sizeof(float) * (size_t)(R * R));
        for (int j = 0; j < R; j++)
            for (int i = 0; i < R; i++)
                data[j * R + i] =
                    ramp((float)f + ((float)i + 0.5f) / (float)R, ((float)j + 0.5f) / (float)R);
        cr_assert_eq(ptx_writer_face(w, f, &info, data, 0, &e), 0, "%s", e.msg);
        free(data);
    }
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
}

/* Largest |left - right| and largest distance from the ramp, for lookups
 * at u = 1 - eps on face fl and u = eps on face fl + 1 with footprints of
 * 0 to maxw texels of face fl. */
static void edge_gap(ptx_filter *f, int fl, float maxw, pq_rng *rng, float *gap, float *off)
{
    const float eps = 1e-4f;
    *gap = *off = 0;
    for (int i = 0; i < 200; i++) {
        float v = pq_range(rng, 0.45f, 0.55f);
        float w = pq_int(rng, 4) == 0 ? 0 : pq_range(rng, 0, maxw);
        float l = NAN, r = NAN;
        ptx_filter_eval(f, &l, 0, 1, fl, 1 - eps, v, w, 0, 0, w, 1, 0);
        ptx_filter_eval(f, &r, 0, 1, fl + 1, eps, v, w, 0, 0, w, 1, 0);
        float truth = ramp((float)(fl + 1), v);
        float d = fabsf(l - r), o = fmaxf(fabsf(l - truth), fabsf(r - truth));
        if (!(d <= *gap))
            *gap = d;
        if (!(o <= *off))
            *off = o;
    }
}

/* Continuity across edges of a linear ramp, for every filter but point.
 *   - Between the 32x32 and the 8x8 face, the part of a kernel that
 *     crosses to the coarse face is resampled to its texels: about half
 *     the kernel's weight (up to 2/3 of its absolute weight with the
 *     negative lobes of the sharper cubics) moves by up to half a coarse
 *     texel (G/16), so the two sides agree, and sit on the ramp, within
 *     G/24.  Without edge blending (noedgeblend) each side sees only its
 *     own edge texels, 1/64 + 1/16 of a face apart (5G/64), which that
 *     bound tells apart.
 *   - Between the two 8x8 faces nothing is resampled: the sides must
 *     agree to within G/800, far below a texel's step (G/8), which is
 *     what noedgeblend gives there. */
Test(ptex_filter, continuous_across_edges)
{
    char *dir = tu_tmpdir("ptex_filter");
    cr_assert(dir);
    char path[1400];
    snprintf(path, sizeof path, "%s/ramp.ptx", dir);
    write_ramp(path);
    texset s;
    ts_open(&s, path);
    const float mixed = RAMP_G / 24, same = RAMP_G / 800;
    pq_config cfg[PQ_MAX_CONFIGS];
    int ncfg = pq_configs(0, cfg);
    pq_rng rng = {77};
    for (int k = 0; k < ncfg; k++) {
        if (cfg[k].type == PTX_F_POINT)
            continue; /* the point filter reads one texel: no blending to test */
        for (int impl = 0; impl < 2; impl++) {
            ptx_filter *f = ts_filter(&s, &cfg[k], (ptx_filter_impl)impl);
            float gap01, off01, gap12, off12;
            edge_gap(f, 0, 2.0f / 32, &rng, &gap01, &off01);
            edge_gap(f, 1, 1.0f / 8, &rng, &gap12, &off12);
            char buf[128];
            pq_config_name(&cfg[k], buf, sizeof buf);
            cr_log_info("%s %s: 32|8 edge: sides %.3g apart, %.3g off the ramp; 8|8 edge: %.3g, "
                        "%.3g", buf, impl_name[impl], gap01, off01, gap12, off12);
            if (cfg[k].noedgeblend) {
                cr_expect_gt(gap01, mixed, "%s %s: the 32|8 sides agree to %.3g without edge "
                             "blending?", buf, impl_name[impl], gap01);
                cr_expect_gt(gap12, 10 * same, "%s %s: the 8|8 sides agree to %.3g without edge "
                             "blending?", buf, impl_name[impl], gap12);
                continue;
            }
            cr_expect_leq(gap01, mixed, "%s %s: the sides of the 32|8 edge differ by %.3g (bound "
                          "%.3g)", buf, impl_name[impl], gap01, mixed);
            cr_expect_leq(off01, mixed, "%s %s: a side of the 32|8 edge is %.3g off the ramp "
                          "(bound %.3g)", buf, impl_name[impl], off01, mixed);
            cr_expect_leq(gap12, same, "%s %s: the sides of the 8|8 edge differ by %.3g (bound "
                          "%.3g)", buf, impl_name[impl], gap12, same);
        }
    }
    ts_close(&s);
    unlink(path);
    rmdir(dir);
    free(dir);
}

/* A box footprint of exactly one texel of level (Lu, Lv), centred on a
 * texel of that level, covers that texel alone: the lookup must return it
 * (ptx_texture_texel, bit for bit), and it must be the mean of the block
 * of full-resolution texels it stands for. */
Test(ptex_filter, box_footprint_of_one_texel_reads_that_level)
{
    char *dir = tu_tmpdir("ptex_filter");
    cr_assert(dir);
    char path[1400];
    snprintf(path, sizeof path, "%s/levels.ptx", dir);
    const int UL = 6, VL = 5, W = 1 << UL, H = 1 << VL, NC = 3;
    float *data = malloc(sizeof(float) * (size_t)(W * H * NC));
    for (int i = 0; i < W * H * NC; i++)
        data[i] = hash_unit((uint64_t)i * 7919u + 1);
    write_one_face(path, PTX_DT_FLOAT, NC, UL, VL, 1, data);
    ptx_err e;
    texset s;
    ts_open(&s, path);
    pq_config box = {PTX_F_BOX, 0, 0, 0, 1};
    long checked = 0;
    for (int impl = 0; impl < 2; impl++) {
        ptx_filter *f = ts_filter(&s, &box, (ptx_filter_impl)impl);
        for (int lu = 0; lu <= UL; lu++)
            for (int lv = 0; lv <= VL; lv++) {
                int RU = 1 << lu, RV = 1 << lv, bu = W / RU, bv = H / RV;
                float du = ldexpf(1, -lu), dv = ldexpf(1, -lv);
                int fails = 0;
                for (int j = 0; j < RV; j++)
                    for (int i = 0; i < RU; i++) {
                        float u = ((float)i + 0.5f) * du, v = ((float)j + 0.5f) * dv;
                        float got[NC], texel[NC];
                        ptx_filter_eval(f, got, 0, NC, 0, u, v, du, 0, 0, dv, 1, 0);
                        cr_assert_eq(ptx_texture_texel(s.tex[1], 0, i, j, lu, lv, 0, NC, texel, &e),
                                     0, "%s", e.msg);
                        for (int c = 0; c < NC; c++) {
                            double mean = 0;
                            for (int y = j * bv; y < (j + 1) * bv; y++)
                                for (int x = i * bu; x < (i + 1) * bu; x++)
                                    mean += data[(y * W + x) * NC + c];
                            mean /= (double)(bu * bv);
                            if ((!same_bits(got[c], texel[c]) || fabs(got[c] - mean) > 1e-5) &&
                                fails++ < 4)
                                cr_log_error("%s level %dx%d texel (%d, %d) channel %d: lookup "
                                             "%.9g, texel %.9g, block mean %.9g", impl_name[impl],
                                             lu, lv, i, j, c, got[c], texel[c], mean);
                        }
                        checked++;
                    }
                cr_expect_eq(fails, 0, "%s: level %dx%d: %d channels wrong", impl_name[impl], lu, lv,
                             fails);
            }
    }
    cr_expect_eq(checked, 2L * 127 * 63, "checked %ld texels", checked);
    free(data);
    ts_close(&s);
    unlink(path);
    rmdir(dir);
    free(dir);
}

/* With black borders a lookup may be centred outside its face (u, v in
 * (-1, 2)).  On a 3 x 3 grid of faces of one resolution, a lookup on the
 * middle face centred at (X, Y) covers the same texels with the same
 * weights as the lookup on the face that contains (X, Y), centred at its
 * own (X - i, Y - j): the kernels differ only by whole faces.  Positions
 * are multiples of 2^-16 so both centres are exact; footprints reach up
 * to half a face, so kernels run past the neighbour too. */
Test(ptex_filter, black_border_lookup_outside_equals_the_neighbours)
{
    char *dir = tu_tmpdir("ptex_filter");
    cr_assert(dir);
    char path[1400];
    snprintf(path, sizeof path, "%s/black3x3.ptx", dir);
    const int LG = 4, R = 1 << LG, NC = 3;
    ptx_writer_opts o = {sizeof o, PTX_MESH_QUAD, PTX_DT_HALF, NC, -1, 9, 1,
                         PTX_BORDER_BLACK, PTX_BORDER_BLACK, PTX_EDGE_NONE};
    ptx_writer *w;
    ptx_err e;
    cr_assert_eq(ptx_writer_open(path, &o, &w, &e), 0, "%s", e.msg);
    uint16_t *data = malloc(sizeof(uint16_t) * (size_t)(R * R * NC));
    for (int f = 0; f < 9; f++) {
        int i = f % 3, j = f / 3;
        ptx_faceinfo fi = {(int8_t)LG, (int8_t)LG, 0, 0, {-1, -1, -1, -1}};
        int nb[4] = {j > 0 ? f - 3 : -1, i < 2 ? f + 1 : -1, j < 2 ? f + 3 : -1, i > 0 ? f - 1 : -1};
        for (int k = 0; k < 4; k++)
            if (nb[k] >= 0) {
                fi.adjfaces[k] = nb[k];
                fi.adjedges |= (uint8_t)(((k + 2) & 3) << (2 * k));
            }
        for (int t = 0; t < R * R * NC; t++)
            data[t] = ptx_float_to_half(hash_unit(((uint64_t)f << 20) + (uint64_t)t));
        cr_assert_eq(ptx_writer_face(w, f, &fi, data, 0, &e), 0, "%s", e.msg);
    }
    free(data);
    cr_assert_eq(ptx_writer_close(w, &e), 0, "%s", e.msg);
    texset s;
    ts_open(&s, path);
    pq_config cfg[PQ_MAX_CONFIGS];
    int ncfg = pq_configs(0, cfg);
    pq_rng rng = {99};
    for (int k = 0; k < ncfg; k++) {
        if (cfg[k].type == PTX_F_POINT || cfg[k].noedgeblend)
            continue; /* point reads its own face; noedgeblend never leaves it */
        int fails = 0;
        for (int impl = 0; impl < 2; impl++) {
            ptx_filter *f = ts_filter(&s, &cfg[k], (ptx_filter_impl)impl);
            for (int n = 0, tried = 0; n < 400; tried++) {
                /* (X, Y) in (-1, 2)^2 outside face 4's own square, away from
                 * the lines where a whole-face shift is ambiguous (X or Y
                 * whole), so the two lookups are of different faces */
                cr_assert_lt(tried, 100000);
                float X = (float)(pq_int(&rng, 3 << 16) - (1 << 16)) / 65536.0f;
                float Y = (float)(pq_int(&rng, 3 << 16) - (1 << 16)) / 65536.0f;
                if (X <= -1 || Y <= -1 || X == floorf(X) || Y == floorf(Y))
                    continue;
                int fi = (int)floorf(X) + 1, fj = (int)floorf(Y) + 1;
                if (fi == 1 && fj == 1)
                    continue;
                n++;
                float uw = pq_range(&rng, 0, 0.5f), vw = pq_range(&rng, 0, 0.5f);
                float a[NOUT], b[NOUT];
                fill_nan(a, NOUT);
                fill_nan(b, NOUT);
                ptx_filter_eval(f, a, 0, NC, 4, X, Y, uw, 0, 0, vw, 1, 0);
                ptx_filter_eval(f, b, 0, NC, fj * 3 + fi, X - (float)(fi - 1), Y - (float)(fj - 1),
                                uw, 0, 0, vw, 1, 0);
                for (int c = 0; c < NC; c++)
                    if (!(fabsf(a[c] - b[c]) <= 1e-6f)) {
                        char buf[128];
                        if (fails++ < 6)
                            cr_log_error("%s %s: face 4 at (%.9g, %.9g) footprint %.3g x %.3g "
                                         "gives %.9g, face %d at its own (%.9g, %.9g) %.9g",
                                         pq_config_name(&cfg[k], buf, sizeof buf), impl_name[impl],
                                         X, Y, uw, vw, a[c], fj * 3 + fi, X - (float)(fi - 1),
                                         Y - (float)(fj - 1), b[c]);
                        break;
                    }
            }
        }
        char buf[128];
        cr_expect_eq(fails, 0, "%s: %d lookups outside face 4 differ from its neighbours'",
                     pq_config_name(&cfg[k], buf, sizeof buf), fails);
    }
    ts_close(&s);
    unlink(path);
    rmdir(dir);
    free(dir);
}
