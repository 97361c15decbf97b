/* ptex_read_bench.c: cost of opening a Ptex file and reading its faces.
 *
 * For each file (default: the largest .ptx in ../shared/ptex-reference):
 *   - open: a fresh cache plus ptx_cache_get (header, face table, constant
 *     block, level table, edit index), best and median of the repeats;
 *   - cold read: every face at full resolution through that fresh cache
 *     (every block read and inflated), with the cache counters it moved;
 *   - warm read: the same again through the same cache (all hits).
 * The operating system's page cache is warm after the first repeat, so
 * "cold" means cold for the Ptex cache, not for the disk.  Prints the
 * figures; asserts nothing.
 * Usage: ptex_read_bench [repeats [file.ptx ...]] (default 7 repeats). */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "ptex.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double best(const double *v, int n)
{
    double b = v[0];
    for (int i = 1; i < n; i++)
        b = v[i] < b ? v[i] : b;
    return b;
}

/* The largest .ptx directly in dir, or NULL. */
static char *largest_in(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return NULL;
    char *bestp = NULL;
    long bestsz = -1;
    struct dirent *e;
    while ((e = readdir(d))) {
        size_t n = strlen(e->d_name);
        if (n < 5 || strcmp(e->d_name + n - 4, ".ptx"))
            continue;
        char p[2048];
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        struct stat st;
        if (stat(p, &st) == 0 && st.st_size > bestsz) {
            bestsz = (long)st.st_size;
            free(bestp);
            bestp = strdup(p);
        }
    }
    closedir(d);
    return bestp;
}

static void quiet(void *ud, const char *msg)
{
    (void)ud;
    fprintf(stderr, "warning: %s\n", msg);
}

static ptx_cache *new_cache(void)
{
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_bytes = (size_t)1 << 30;
    o.warn = quiet;
    ptx_cache *c;
    ptx_err e;
    if (ptx_cache_new(&o, &c, &e)) {
        fprintf(stderr, "%s\n", e.msg);
        exit(1);
    }
    return c;
}

/* Reads every face at full resolution; returns the bytes delivered. */
static size_t read_all(ptx_texture *t, uint8_t *buf)
{
    const ptx_info *in = ptx_texture_info(t);
    int ps = ptx_dtype_size(in->datatype) * in->nchannels;
    size_t total = 0;
    for (int f = 0; f < in->nfaces; f++) {
        const ptx_faceinfo *fi = ptx_texture_face(t, f);
        ptx_err e;
        if (ptx_texture_data(t, f, fi->ulog2, fi->vlog2, buf, 0, NULL, &e)) {
            fprintf(stderr, "%s\n", e.msg);
            exit(1);
        }
        total += ((size_t)1 << (fi->ulog2 + fi->vlog2)) * (size_t)ps;
    }
    return total;
}

static void diff(const ptx_cache_stats *a, const ptx_cache_stats *b, const char *what)
{
    printf("    %-5s counters: read_calls %llu, bytes_read %llu, blocks_inflated %llu, hits %llu, "
           "misses %llu, evictions %llu, resident %llu bytes\n", what,
           (unsigned long long)(b->read_calls - a->read_calls),
           (unsigned long long)(b->bytes_read - a->bytes_read),
           (unsigned long long)(b->blocks_inflated - a->blocks_inflated),
           (unsigned long long)(b->hits - a->hits), (unsigned long long)(b->misses - a->misses),
           (unsigned long long)(b->evictions - a->evictions),
           (unsigned long long)b->resident_bytes);
}

static void bench(const char *path, int reps)
{
    double *topen = malloc(sizeof(double) * (size_t)reps);
    double *tcold = malloc(sizeof(double) * (size_t)reps);
    double *twarm = malloc(sizeof(double) * (size_t)reps);
    ptx_cache_stats s0, s1, s2;
    size_t bytes = 0, maxface = 0;
    uint8_t *buf = NULL;
    int nfaces = 0;
    for (int r = 0; r < reps; r++) {
        double t0 = now();
        ptx_cache *c = new_cache();
        ptx_texture *t;
        ptx_err e;
        if (ptx_cache_get(c, path, &t, &e)) {
            fprintf(stderr, "%s\n", e.msg);
            exit(1);
        }
        topen[r] = now() - t0;
        if (!buf) {
            const ptx_info *in = ptx_texture_info(t);
            int ps = ptx_dtype_size(in->datatype) * in->nchannels;
            nfaces = in->nfaces;
            for (int f = 0; f < in->nfaces; f++) {
                const ptx_faceinfo *fi = ptx_texture_face(t, f);
                size_t b = ((size_t)1 << (fi->ulog2 + fi->vlog2)) * (size_t)ps;
                maxface = b > maxface ? b : maxface;
            }
            buf = malloc(maxface);
        }
        ptx_cache_stats_get(c, &s0);
        t0 = now();
        bytes = read_all(t, buf);
        tcold[r] = now() - t0;
        ptx_cache_stats_get(c, &s1);
        t0 = now();
        read_all(t, buf);
        twarm[r] = now() - t0;
        ptx_cache_stats_get(c, &s2);
        ptx_texture_release(t);
        ptx_cache_free(c);
    }
    struct stat st;
    stat(path, &st);
    printf("%s (%lld bytes, %d faces, %zu bytes of full-resolution data)\n", path,
           (long long)st.st_size, nfaces, bytes);
    printf("    open:      best %8.3f ms, median %8.3f ms (%d repeats)\n", 1e3 * best(topen, reps),
           1e3 * median(topen, reps), reps);
    printf("    cold read: best %8.3f ms, median %8.3f ms (%.0f MB/s of texels)\n",
           1e3 * best(tcold, reps), 1e3 * median(tcold, reps), bytes / best(tcold, reps) / 1e6);
    printf("    warm read: best %8.3f ms, median %8.3f ms (%.0f MB/s of texels)\n",
           1e3 * best(twarm, reps), 1e3 * median(twarm, reps), bytes / best(twarm, reps) / 1e6);
    diff(&s0, &s1, "cold");
    diff(&s1, &s2, "warm");
    free(buf);
    free(topen);
    free(tcold);
    free(twarm);
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 7;
    if (reps < 1)
        reps = 1;
    if (argc > 2) {
        for (int i = 2; i < argc; i++)
            bench(argv[i], reps);
        return 0;
    }
    char *p = largest_in("../shared/ptex-reference");
    if (!p) {
        fprintf(stderr, "ptex_read_bench: no .ptx in ../shared/ptex-reference (run from the "
                        "project root, or name files)\n");
        return 1;
    }
    bench(p, reps);
    free(p);
    return 0;
}
