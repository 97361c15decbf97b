/* ptex_tool.c: the `ptex` command: inspect, dump, evaluate and benchmark
 * Ptex files with the library in this directory.
 *
 *   ptex info [--json] FILE       header, faces and metadata
 *   ptex levels FILE              data hashes at many resolutions
 *   ptex dump FILE --face N [--res ULOG2,VLOG2]
 *   ptex eval FILE [--impl ref|fast] [--premult 0|1] < queries.tsv
 *   ptex compare FILE [--queries N] [--seed S]
 *   ptex bench FILE [--filter NAME] [--queries N|TSV] [--impl ref|fast|grid] [--threads T]
 *
 * Every error is one line naming the file and what is wrong, exit 1;
 * usage errors exit 2. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ptex.h"
#include "ptex_tool.h"

static const char usage_text[] =
    "usage: ptex info [--json] FILE\n"
    "       ptex levels FILE\n"
    "       ptex dump FILE --face N [--res ULOG2,VLOG2] [--premult 0|1]\n"
    "       ptex eval FILE [--impl ref|fast] [--premult 0|1] < queries.tsv\n"
    "       ptex compare FILE [--queries N] [--seed S]\n"
    "       ptex bench FILE [--filter NAME] [--queries N|TSV] [--impl ref|fast|grid] [--threads T]\n"
    "                  [--passes P]\n"
    "       ptex --help\n";

static const char help_text[] =
    "NAME\n"
    "    ptex - inspect, dump, filter and benchmark Ptex texture files\n"
    "\n"
    "SYNOPSIS\n"
    "    ptex COMMAND FILE [options]\n"
    "\n"
    "COMMANDS\n"
    "    info [--json] FILE\n"
    "        Header values, every face (resolution, adjacent faces and edges,\n"
    "        constant / neighbourhood-constant / subface / edited flags) and\n"
    "        every metadata entry.  --json prints the keys the public Ptex\n"
    "        library's values are recorded with in ../shared/ptex-reference.\n"
    "    levels FILE\n"
    "        For every face, at full resolution, every isotropic reduction,\n"
    "        (u-1,v), (u,v-1), (u-1,v-2) and 1x1, with premultiply off and on:\n"
    "        the FNV-1a 64 hash of the data, its kind and two texels (TSV).\n"
    "    dump FILE --face N [--res ULOG2,VLOG2] [--premult 0|1]\n"
    "        The texels of one face, one row of text each: at full resolution,\n"
    "        or at 2^ULOG2 x 2^VLOG2 (--res 2,3 is 4 x 8 texels).\n"
    "    eval FILE [--impl ref|fast] [--premult 0|1]\n"
    "        Reads filter queries as TSV on standard input (the columns of the\n"
    "        reference *.filter.tsv files; r0..r3 may be absent) and writes\n"
    "        the same rows with r0..r3 computed by this library's filter.\n"
    "        --premult overrides the premult column.  A field that is not\n"
    "        a number (or, for lerp, noedgeblend and premult, not 0 or 1)\n"
    "        stops it at its line; a row naming a face the file does not\n"
    "        have is written with nan, said, and exits 1.\n"
    "    compare FILE [--queries N] [--seed S]\n"
    "        For every filter configuration, the largest and mean absolute\n"
    "        difference between the fast and the reference filter over N\n"
    "        random queries (default 100000).\n"
    "    bench FILE [--filter NAME] [--queries N|TSV] [--impl ref|fast|grid]\n"
    "               [--threads T] [--passes P]\n"
    "        Warm-cache lookups per second (median of P passes, default 5)\n"
    "        with filter NAME (default bicubic): N random lookups of the\n"
    "        benchmark mix of make bench (default 100000: 70% 1-4 texels,\n"
    "        15% 0.25-1, 15% rotated 4-16 by 1-2), or the lookups of a TSV\n"
    "        file with the columns of the reference *.filter.tsv files\n"
    "        (faceid u v uw1 vw1 uw2 vw2 width blur firstchan nchan; the\n"
    "        others are not read).  --impl grid times 16x16 grids at 1-2\n"
    "        texels per micropolygon instead, N/289 of them.  A first line\n"
    "        starting with # says what was run; the last gives the rate.\n"
    "\n"
    "EXIT STATUS\n"
    "    0 success, 1 an error (bad or damaged file), 2 bad usage.  Damage\n"
    "    the reader can read around (a face's data that does not inflate is\n"
    "    read as zeros, damaged metadata as none, a neighbour that does not\n"
    "    exist as a border) is a warning; the command still prints what it\n"
    "    read, and exits 1.\n";

void ptool_fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("ptex: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(1);
}

void ptool_usage(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("ptex: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    fputs(usage_text, stderr);
    va_end(ap);
    exit(2);
}

/* Damage the library reads around (a face filled with zeros, metadata
 * ignored, a neighbour that does not exist) comes as warnings; the command
 * still prints what it read, but exits 1, so a script never takes a
 * damaged file's output for a good one.  One counter for the process. */
static int damage_warnings;
static pthread_mutex_t warn_mu = PTHREAD_MUTEX_INITIALIZER; /* bench --threads warns from each */

static void quiet_warn(void *ud, const char *msg)
{
    (void)ud;
    /* commands that open a file twice (premultiplied and not) would say
     * each thing twice, one after the other */
    static char last[1024];
    pthread_mutex_lock(&warn_mu);
    if (strncmp(msg, last, sizeof last - 1) != 0) {
        damage_warnings++; /* counted as printed: the summary says "N above" */
        fprintf(stderr, "ptex: warning: %s\n", msg);
    }
    snprintf(last, sizeof last, "%s", msg);
    pthread_mutex_unlock(&warn_mu);
}

ptx_cache *ptool_cache(int premult)
{
    ptx_cache_opts o = {sizeof o, 0, 0, premult, NULL, quiet_warn, NULL};
    o.max_bytes = (size_t)1 << 30;
    ptx_cache *c;
    ptx_err e;
    if (ptx_cache_new(&o, &c, &e))
        ptool_fail("%s", e.msg);
    return c;
}

ptx_texture *ptool_open(ptx_cache *c, const char *path)
{
    ptx_texture *t;
    ptx_err e;
    if (ptx_cache_get(c, path, &t, &e))
        ptool_fail("%s", e.msg);
    return t;
}

const char *ptool_value(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc)
        ptool_usage("%s needs a value", argv[*i]);
    return argv[++*i];
}

int ptool_int(const char *opt, const char *s, int lo, int hi)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        ptool_usage("bad value \"%s\" for %s", s, opt);
    return (int)v;
}

/* --- info ------------------------------------------------------------------------ */

static void json_string(FILE *o, const char *s, size_t n)
{
    fputc('"', o);
    for (size_t i = 0; i < n; i++) {
        unsigned char ch = (unsigned char)s[i];
        if (ch == '"' || ch == '\\')
            fprintf(o, "\\%c", ch);
        else if (ch == '\n')
            fputs("\\n", o);
        else if (ch == '\t')
            fputs("\\t", o);
        else if (ch < 0x20 || ch >= 0x7f)
            fprintf(o, "\\u%04x", ch);
        else
            fputc(ch, o);
    }
    fputc('"', o);
}

static void meta_value(FILE *o, const ptx_meta *m)
{
    if (m->type == PTX_MT_STRING) {
        const char *s = m->data;
        size_t n = m->count > 0 ? (size_t)m->count : 0;
        if (n && s[n - 1] == 0)
            n--;
        json_string(o, s, strnlen(s, n));
        return;
    }
    fputc('[', o);
    for (int i = 0; i < m->count; i++) {
        if (i)
            fputs(", ", o);
        switch (m->type) {
        case PTX_MT_INT8: fprintf(o, "%d", ((const int8_t *)m->data)[i]); break;
        case PTX_MT_INT16: fprintf(o, "%d", ((const int16_t *)m->data)[i]); break;
        case PTX_MT_INT32: fprintf(o, "%d", ((const int32_t *)m->data)[i]); break;
        case PTX_MT_FLOAT: fprintf(o, "%.9g", ((const float *)m->data)[i]); break;
        default: fprintf(o, "%.17g", ((const double *)m->data)[i]); break;
        }
    }
    fputc(']', o);
}

static const char *basename_of(const char *p)
{
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

static int cmd_info(int argc, char **argv)
{
    int json = 0;
    const char *file = NULL;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--json"))
            json = 1;
        else if (argv[i][0] == '-')
            ptool_usage("unknown option %s for info", argv[i]);
        else if (!file)
            file = argv[i];
        else
            ptool_usage("info takes one file");
    }
    if (!file)
        ptool_usage("info needs a file");
    ptx_cache *c = ptool_cache(0);
    ptx_texture *t = ptool_open(c, file);
    const ptx_info *in = ptx_texture_info(t);
    int nmeta = ptx_meta_count(t);
    ptx_meta *metas = calloc((size_t)(nmeta ? nmeta : 1), sizeof *metas);
    /* an entry whose value is damaged is left out with a warning (exit 1),
     * as the reader leaves out a damaged metadata block: the rest is shown */
    int kept = 0;
    for (int k = 0; k < nmeta; k++) {
        ptx_err e;
        if (ptx_meta_get(t, k, &metas[kept], &e) == 0) {
            kept++;
            continue;
        }
        char msg[sizeof e.msg + 64];
        snprintf(msg, sizeof msg, "%s; metadata entry %d is left out", e.msg, k);
        quiet_warn(NULL, msg);
    }
    nmeta = kept;
    FILE *o = stdout;
    const char *mesh = in->meshtype == PTX_MESH_QUAD ? "quad" : "triangle";
    const char *edge = in->edgemode == PTX_EDGE_TANVEC ? "tanvec" : "none";
    if (json) {
        fprintf(o, "{\n  \"file\": ");
        json_string(o, basename_of(file), strlen(basename_of(file)));
        fprintf(o, ",\n  \"meshType\": \"%s\",\n  \"dataType\": \"%s\",\n", mesh,
                ptx_dtype_name(in->datatype));
        fprintf(o, "  \"numChannels\": %d,\n  \"alphaChannel\": %d,\n  \"numFaces\": %d,\n",
                in->nchannels, in->alphachan, in->nfaces);
        fprintf(o, "  \"uBorderMode\": \"%s\",\n  \"vBorderMode\": \"%s\",\n",
                ptx_border_name(in->uborder), ptx_border_name(in->vborder));
        fprintf(o, "  \"edgeFilterMode\": \"%s\",\n  \"hasEdits\": %s,\n  \"hasMipMaps\": %s,\n",
                edge, in->has_edits ? "true" : "false", in->has_mipmaps ? "true" : "false");
        fprintf(o, "  \"faces\": [\n");
        for (int f = 0; f < in->nfaces; f++) {
            const ptx_faceinfo *fi = ptx_texture_face(t, f);
            fprintf(o, "    {\"id\": %d, \"ulog2\": %d, \"vlog2\": %d, \"adjfaces\": [%d, %d, %d, %d], "
                       "\"adjedges\": [%d, %d, %d, %d], \"adjedges_byte\": %d, \"flags\": %d, "
                       "\"constant\": %s, \"nbconstant\": %s, \"subface\": %s, \"hasedits\": %s}%s\n",
                    f, fi->ulog2, fi->vlog2, fi->adjfaces[0], fi->adjfaces[1], fi->adjfaces[2],
                    fi->adjfaces[3], ptx_adjedge(fi, 0), ptx_adjedge(fi, 1), ptx_adjedge(fi, 2),
                    ptx_adjedge(fi, 3), fi->adjedges, fi->flags,
                    fi->flags & PTX_FACE_CONSTANT ? "true" : "false",
                    fi->flags & PTX_FACE_NBCONSTANT ? "true" : "false",
                    fi->flags & PTX_FACE_SUBFACE ? "true" : "false",
                    fi->flags & PTX_FACE_HASEDITS ? "true" : "false", f + 1 < in->nfaces ? "," : "");
        }
        fprintf(o, "  ],\n  \"meta\": [\n");
        for (int k = 0; k < nmeta; k++) {
            fprintf(o, "    {\"key\": ");
            json_string(o, metas[k].key, strlen(metas[k].key));
            fprintf(o, ", \"type\": \"%s\", \"count\": %d, \"value\": ",
                    ptx_meta_type_name(metas[k].type), metas[k].count);
            meta_value(o, &metas[k]);
            fprintf(o, "}%s\n", k + 1 < nmeta ? "," : "");
        }
        fprintf(o, "  ]\n}\n");
    } else {
        fprintf(o, "file            %s\n", file);
        fprintf(o, "format          version %d.%d\n", in->version, in->minorversion);
        fprintf(o, "mesh type       %s\n", mesh);
        fprintf(o, "data type       %s\n", ptx_dtype_name(in->datatype));
        fprintf(o, "channels        %d", in->nchannels);
        if (in->alphachan >= 0 && in->alphachan < in->nchannels)
            fprintf(o, " (alpha is channel %d)", in->alphachan);
        fprintf(o, "\nfaces           %d\nlevels          %d%s\n", in->nfaces, in->nlevels,
                in->has_mipmaps ? " (mipmapped)" : "");
        fprintf(o, "border modes    u %s, v %s\nedge filter     %s\nedits           %s\n",
                ptx_border_name(in->uborder), ptx_border_name(in->vborder), edge,
                in->has_edits ? "yes" : "no");
        fprintf(o, "\n face   res        adjfaces (adjedges)                flags\n");
        for (int f = 0; f < in->nfaces; f++) {
            const ptx_faceinfo *fi = ptx_texture_face(t, f);
            char adj[128];
            snprintf(adj, sizeof adj, "%d(%d) %d(%d) %d(%d) %d(%d)", fi->adjfaces[0],
                     ptx_adjedge(fi, 0), fi->adjfaces[1], ptx_adjedge(fi, 1), fi->adjfaces[2],
                     ptx_adjedge(fi, 2), fi->adjfaces[3], ptx_adjedge(fi, 3));
            fprintf(o, "%5d  %5dx%-5d %-34s %s%s%s%s\n", f, 1 << fi->ulog2, 1 << fi->vlog2, adj,
                    fi->flags & PTX_FACE_CONSTANT ? "constant " : "",
                    fi->flags & PTX_FACE_NBCONSTANT ? "nbconstant " : "",
                    fi->flags & PTX_FACE_SUBFACE ? "subface " : "",
                    fi->flags & PTX_FACE_HASEDITS ? "edited" : "");
        }
        fprintf(o, "\nmetadata        %d entr%s\n", nmeta, nmeta == 1 ? "y" : "ies");
        for (int k = 0; k < nmeta; k++) {
            fprintf(o, "  %-24s %-6s %5d  ", metas[k].key, ptx_meta_type_name(metas[k].type),
                    metas[k].count);
            if (metas[k].type != PTX_MT_STRING && metas[k].count > 8) {
                ptx_meta head = metas[k];
                head.count = 8;
                meta_value(o, &head);
                fprintf(o, " ...");
            } else {
                meta_value(o, &metas[k]);
            }
            fputc('\n', o);
        }
    }
    free(metas);
    ptx_texture_release(t);
    ptx_cache_free(c);
    return 0;
}

/* --- levels --------------------------------------------------------------------------- */

static uint64_t fnv1a64(const uint8_t *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

static void print_texel(FILE *o, const uint8_t *p, const ptx_info *in)
{
    float v[PTX_MAX_TOOL_CHANNELS];
    int n = in->nchannels < PTX_MAX_TOOL_CHANNELS ? in->nchannels : PTX_MAX_TOOL_CHANNELS;
    ptool_to_float(v, p, in->datatype, n);
    for (int c = 0; c < n; c++)
        fprintf(o, "%s%.9g", c ? "," : "", v[c]);
}

static int cmd_levels(int argc, char **argv)
{
    if (argc != 1)
        ptool_usage("levels takes one file");
    const char *file = argv[0];
    ptx_cache *cs[2] = {ptool_cache(0), ptool_cache(1)};
    ptx_texture *ts[2] = {ptool_open(cs[0], file), ptool_open(cs[1], file)};
    const ptx_info *in = ptx_texture_info(ts[0]);
    int ps = ptx_dtype_size(in->datatype) * in->nchannels;
    FILE *o = stdout;
    fprintf(o, "# %s: getData() hashes (FNV-1a 64 over raw native bytes, v-major rows, "
               "interleaved channels)\n", basename_of(file));
    fprintf(o, "faceid\tulog2\tvlog2\tpremult\tconstant_block\ttiled_block\tfnv1a64\ttexel00\ttexel_mid\n");
    for (int f = 0; f < in->nfaces; f++) {
        const ptx_faceinfo *fi = ptx_texture_face(ts[0], f);
        int res[64][2], n = 0;
        int u = fi->ulog2, v = fi->vlog2;
        for (int i = 0; u - i >= 0 && v - i >= 0; i++) {
            res[n][0] = u - i;
            res[n][1] = v - i;
            n++;
        }
        if (in->meshtype == PTX_MESH_QUAD) {
            int extra[4][2] = {{u - 1, v}, {u, v - 1}, {u - 1, v - 2}, {0, 0}};
            for (int k = 0; k < 4; k++) {
                if (extra[k][0] < 0 || extra[k][1] < 0)
                    continue;
                int dup = 0;
                for (int j = 0; j < n; j++)
                    dup |= res[j][0] == extra[k][0] && res[j][1] == extra[k][1];
                if (!dup) {
                    res[n][0] = extra[k][0];
                    res[n][1] = extra[k][1];
                    n++;
                }
            }
        }
        for (int pm = 0; pm < 2; pm++)
            for (int k = 0; k < n; k++) {
                int w = 1 << res[k][0], h = 1 << res[k][1];
                size_t bytes = (size_t)w * h * ps;
                uint8_t *buf = malloc(bytes);
                ptx_data_kind kind;
                ptx_err e;
                if (!buf)
                    ptool_fail("%s: out of memory", file);
                if (ptx_texture_data(ts[pm], f, res[k][0], res[k][1], buf, 0, &kind, &e))
                    ptool_fail("%s", e.msg);
                fprintf(o, "%d\t%d\t%d\t%d\t%d\t%d\t%016llx\t", f, res[k][0], res[k][1], pm,
                        kind.constant, kind.tiled, (unsigned long long)fnv1a64(buf, bytes));
                print_texel(o, buf, in);
                fputc('\t', o);
                print_texel(o, buf + ((size_t)(h / 2) * w + (size_t)(w / 2)) * ps, in);
                fputc('\n', o);
                free(buf);
            }
    }
    for (int k = 0; k < 2; k++) {
        ptx_texture_release(ts[k]);
        ptx_cache_free(cs[k]);
    }
    return 0;
}

/* --- dump -------------------------------------------------------------------------------- */

static int cmd_dump(int argc, char **argv)
{
    const char *file = NULL;
    int face = -1, ru = -1, rv = -1, premult = 0;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--face")) {
            face = ptool_int("--face", ptool_value(argc, argv, &i), 0, 1 << 30);
        } else if (!strcmp(argv[i], "--res")) {
            char tail;
            if (sscanf(ptool_value(argc, argv, &i), "%d,%d%c", &ru, &rv, &tail) != 2 || ru < 0 ||
                rv < 0 || ru > 20 || rv > 20)
                ptool_usage("bad --res \"%s\" (want ULOG2,VLOG2)", argv[i]);
        } else if (!strcmp(argv[i], "--premult")) {
            premult = ptool_int("--premult", ptool_value(argc, argv, &i), 0, 1);
        } else if (argv[i][0] == '-') {
            ptool_usage("unknown option %s for dump", argv[i]);
        } else if (!file) {
            file = argv[i];
        } else {
            ptool_usage("dump takes one file");
        }
    }
    if (!file || face < 0)
        ptool_usage("dump needs a file and --face N");
    ptx_cache *c = ptool_cache(premult);
    ptx_texture *t = ptool_open(c, file);
    const ptx_info *in = ptx_texture_info(t);
    const ptx_faceinfo *fi = ptx_texture_face(t, face);
    if (!fi)
        ptool_fail("%s: no face %d (the file has %d)", file, face, in->nfaces);
    if (ru < 0) {
        ru = fi->ulog2;
        rv = fi->vlog2;
    }
    /* before the buffer: 2^18 x 2^18 texels would be "out of memory" */
    if (ru > fi->ulog2 || rv > fi->vlog2)
        ptool_fail("%s: face %d has no resolution %d,%d (full is %d,%d)", file, face, ru, rv,
                   fi->ulog2, fi->vlog2);
    /* a triangle's texels fill a square; its reductions stay square */
    if (in->meshtype == PTX_MESH_TRIANGLE && ru != rv)
        ptool_fail("%s: face %d is a triangle, whose resolutions are square; %d,%d is not", file,
                   face, ru, rv);
    int w = 1 << ru, h = 1 << rv, ps = ptx_dtype_size(in->datatype) * in->nchannels;
    uint8_t *buf = malloc((size_t)w * h * ps);
    ptx_err e;
    ptx_data_kind kind;
    if (!buf)
        ptool_fail("%s: out of memory", file);
    if (ptx_texture_data(t, face, ru, rv, buf, 0, &kind, &e))
        ptool_fail("%s", e.msg);
    printf("# %s face %d at %dx%d (%s%s), %d channel%s %s, rows of constant v from v = 0\n",
           basename_of(file), face, w, h, kind.constant ? "constant" : "data",
           kind.tiled ? ", tiled" : "", in->nchannels, in->nchannels == 1 ? "" : "s",
           ptx_dtype_name(in->datatype));
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            if (x)
                fputs("  ", stdout);
            print_texel(stdout, buf + ((size_t)y * w + x) * ps, in);
        }
        fputc('\n', stdout);
    }
    free(buf);
    ptx_texture_release(t);
    ptx_cache_free(c);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2)
        ptool_usage("no command");
    const char *cmd = argv[1];
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
        fputs(help_text, stdout);
        return 0;
    }
    if (argc >= 3 && (!strcmp(argv[2], "--help") || !strcmp(argv[2], "-h"))) {
        fputs(help_text, stdout);
        return 0;
    }
    static const struct { const char *name; int (*run)(int, char **); } cmds[] = {
        {"info", cmd_info},         {"levels", cmd_levels},       {"dump", cmd_dump},
        {"eval", ptool_eval},       {"compare", ptool_compare},   {"bench", ptool_bench},
    };
    for (size_t k = 0; k < sizeof cmds / sizeof *cmds; k++)
        if (!strcmp(cmd, cmds[k].name)) {
            int rc = cmds[k].run(argc - 2, argv + 2);
            fflush(stdout);
            if (rc == 0 && damage_warnings) {
                fprintf(stderr, "ptex: %s: the file is damaged (%d warning%s above)\n", cmd,
                        damage_warnings, damage_warnings > 1 ? "s" : "");
                return 1;
            }
            return rc;
        }
    ptool_usage("unknown command \"%s\"", cmd);
    return 2;
}
