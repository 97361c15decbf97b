/* tsan_driver.c: the threaded code under ThreadSanitizer.
 *
 * Criterion's runner cannot start under TSan (its shared arena collides
 * with TSan's address-space layout), so `make TSAN=1 test` runs this plain
 * program instead.  It exercises what is shared between threads:
 *   1. the Ptex cache: 4 threads read and filter the same faces in
 *      different orders through a cache small enough to evict constantly,
 *      while a fifth reads the statistics; every thread's results must
 *      equal a single-threaded pass;
 *   2. the renderer: one frame rendered with 1 and with 3 threads, which
 *      must give identical pixels (and race-free bucket, node-cache and
 *      texture code);
 *   3. a --strict frame that fails on every worker at once.
 * Exit status 0 when everything agreed; TSan itself reports races. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "imgout.h"
#include "ptex.h"
#include "render.h"
#include "rib.h"
#include "shade.h"

#define NTHREADS 4

typedef struct job {
    ptx_cache *cache;
    const char *path;
    int order;
    double sum;     /* of the filter results */
    uint64_t hash;  /* FNV-1a of every face at every square resolution */
    int errors;     /* data reads that failed: each is a difference too */
} job;

static uint64_t fnv(const void *p, size_t n, uint64_t h)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 0x100000001b3ull;
    return h;
}

static void *reader(void *arg)
{
    job *j = arg;
    ptx_texture *t;
    ptx_err e;
    if (ptx_cache_get(j->cache, j->path, &t, &e) != 0) {
        fprintf(stderr, "tsan: %s\n", e.msg);
        j->sum = NAN;
        return NULL;
    }
    const ptx_info *in = ptx_texture_info(t);
    ptx_filter_opts o = {sizeof o, PTX_F_BICUBIC, 1, 0.5f, 0};
    ptx_filter *f;
    if (ptx_filter_new(t, &o, PTX_IMPL_FAST, &f, &e) != 0) {
        j->sum = NAN;
        ptx_texture_release(t);
        return NULL;
    }
    double sum = 0;
    uint64_t h = 0xcbf29ce484222325ull;
    for (int pass = 0; pass < 3; pass++)
        for (int k = 0; k < in->nfaces; k++) {
            int face = j->order ? in->nfaces - 1 - k : k;
            const ptx_faceinfo *fi = ptx_texture_face(t, face);
            int ps = ptx_dtype_size(in->datatype) * in->nchannels;
            for (int r = 0; r <= (fi->ulog2 < fi->vlog2 ? fi->ulog2 : fi->vlog2); r++) {
                size_t n = ((size_t)1 << (fi->ulog2 - r)) * ((size_t)1 << (fi->vlog2 - r)) * ps;
                void *buf = malloc(n);
                if (buf && ptx_texture_data(t, face, fi->ulog2 - r, fi->vlog2 - r, buf, 0, NULL, &e) == 0)
                    h = fnv(buf, n, h);
                else
                    j->errors++;
                free(buf);
            }
            for (int q = 0; q < 64; q++) {
                float res[4] = {0, 0, 0, 0};
                float u = (float)((q * 37 + k) % 64) / 63.0f, v = (float)((q * 11) % 64) / 63.0f;
                ptx_filter_eval(f, res, 0, 4, face, u, v, 0.02f, 0, 0, 0.02f, 1, 0);
                sum += res[0] + res[1] + res[2] + res[3];
            }
        }
    j->sum = sum;
    j->hash = h;
    ptx_filter_free(f);
    ptx_texture_release(t);
    return NULL;
}

static void *stats_reader(void *arg)
{
    ptx_cache *c = arg;
    ptx_cache_stats s;
    for (int i = 0; i < 2000; i++)
        ptx_cache_stats_get(c, &s);
    return NULL;
}

static int cache_test(const char *path)
{
    ptx_cache_opts o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_bytes = 256 << 10; /* evicts constantly */
    o.max_open_files = 2;
    o.premultiply = 1;
    ptx_cache *c;
    ptx_err e;
    if (ptx_cache_new(&o, &c, &e) != 0)
        return 1;
    /* one thread first, in both orders: the sums depend on the order */
    job single[2] = {{c, path, 0, 0, 0, 0}, {c, path, 1, 0, 0, 0}};
    reader(&single[0]);
    reader(&single[1]);
    job jobs[NTHREADS];
    pthread_t th[NTHREADS + 1];
    for (int k = 0; k < NTHREADS; k++) {
        jobs[k] = (job){c, path, k & 1, 0, 0, 0};
        pthread_create(&th[k], NULL, reader, &jobs[k]);
    }
    pthread_create(&th[NTHREADS], NULL, stats_reader, c);
    for (int k = 0; k <= NTHREADS; k++)
        pthread_join(th[k], NULL);
    int bad = 0;
    for (int k = 0; k < NTHREADS; k++)
        if (jobs[k].sum != single[k & 1].sum || jobs[k].hash != single[k & 1].hash ||
            jobs[k].errors || single[k & 1].errors) {
            fprintf(stderr, "tsan: thread %d read %.17g / %016llx (%d errors), one thread %.17g / "
                    "%016llx (%d errors)\n", k, jobs[k].sum, (unsigned long long)jobs[k].hash,
                    jobs[k].errors, single[k & 1].sum, (unsigned long long)single[k & 1].hash,
                    single[k & 1].errors);
            bad = 1;
        }
    ptx_cache_free(c);
    printf("tsan: ptex cache, %d threads on %s: %s\n", NTHREADS, path, bad ? "DIFFERENT" : "same");
    return bad;
}

typedef struct frames {
    ry_scene *scene;
} frames;

static int keep(void *ud, ry_scene *s)
{
    ((frames *)ud)->scene = s;
    return 1;
}

/* The first frame of rib, or NULL (said). */
static ry_scene *load_scene(const char *rib, ry_log *log)
{
    frames fr = {NULL};
    ry_err err;
    ry_rib_read_file(rib, NULL, keep, &fr, log, &err);
    if (!fr.scene)
        fprintf(stderr, "tsan: %s: %s\n", rib, err.msg);
    return fr.scene;
}

static int render_test(const char *rib, const char *out1, const char *out3)
{
    ry_log *log = ry_log_new(stderr, RY_QUIET);
    frames fr = {load_scene(rib, log)};
    ry_err err;
    if (!fr.scene) {
        ry_log_free(log);
        return 1;
    }
    ptx_cache_opts co;
    memset(&co, 0, sizeof co);
    co.size = sizeof co;
    co.max_bytes = 1 << 20;
    co.premultiply = 1;
    ptx_cache *tc = NULL;
    if (ptx_cache_new(&co, &tc, NULL) != 0)
        tc = NULL;
    ry_render_env env = {log, ry_shader_lib_new(log), tc};
    ry_render_opts ro;
    memset(&ro, 0, sizeof ro);
    ro.xres = 96;
    ro.yres = 72;
    ry_stats st;
    int bad = 0;
    ro.threads = 1;
    ro.output = out1;
    bad |= ry_render_frame(fr.scene, &ro, &env, &st, &err) != 0;
    ro.threads = 3;
    ro.output = out3;
    bad |= ry_render_frame(fr.scene, &ro, &env, &st, &err) != 0;
    ry_scene_free(fr.scene);
    ry_shader_lib_free(env.shaders);
    ptx_cache_free(tc);
    ry_log_free(log);
    /* pixels, not files: the images carry their render time as metadata */
    int w1, h1, c1, w3, h3, c3;
    float *p1 = NULL, *p3 = NULL;
    if (ry_img_read(out1, &w1, &h1, &c1, &p1, &err) != 0 ||
        ry_img_read(out3, &w3, &h3, &c3, &p3, &err) != 0) {
        fprintf(stderr, "tsan: %s\n", err.msg);
        bad = 1;
    } else {
        bad |= w1 != w3 || h1 != h3 || c1 != c3 ||
               memcmp(p1, p3, (size_t)w1 * h1 * c1 * sizeof(float)) != 0;
    }
    free(p1);
    free(p3);
    printf("tsan: render to %s with 1 and 3 threads: %s\n", strrchr(out1, '.'),
           bad ? "DIFFERENT" : "same");
    return bad;
}

/* --strict with no texture cache: every worker's first lookup is an error
 * (ry_shade_fail), and the frame must stop on all three threads at once
 * without a race on the first error, with that error, and no image. */
static int strict_test(const char *rib, const char *out)
{
    ry_log *log = ry_log_new(stderr, RY_QUIET);
    frames fr = {load_scene(rib, log)};
    ry_err err;
    if (!fr.scene) {
        ry_log_free(log);
        return 1;
    }
    ry_render_env env = {log, ry_shader_lib_new(log), NULL};
    ry_render_opts ro;
    memset(&ro, 0, sizeof ro);
    ro.xres = 96;
    ro.yres = 72;
    ro.threads = 3;
    ro.output = out;
    ro.strict = 1;
    ry_stats st;
    remove(out);
    int rc = ry_render_frame(fr.scene, &ro, &env, &st, &err);
    FILE *f = fopen(out, "rb");
    int bad = rc == 0 || !strstr(err.msg, "--strict") || f != NULL;
    if (f)
        fclose(f);
    ry_scene_free(fr.scene);
    ry_shader_lib_free(env.shaders);
    ry_log_free(log);
    printf("tsan: --strict failure on 3 threads: %s\n", bad ? "WRONG" : "stopped, no image");
    return bad;
}

int main(int argc, char **argv)
{
    const char *ptx = argc > 1 ? argv[1] : "../shared/ptex-reference/fan5_f32_rgba_mip.ptx";
    const char *rib = argc > 2 ? argv[2] : "scenes/default/default.rib";
    const char *dir = argc > 3 ? argv[3] : "/tmp";
    char o1[1024], o3[1024];
    snprintf(o1, sizeof o1, "%s/tsan_1.tif", dir);
    snprintf(o3, sizeof o3, "%s/tsan_3.tif", dir);
    int bad = cache_test(ptx);
    bad |= render_test(rib, o1, o3);
    /* EXR files are compressed on the render's threads (imgout_exr.c) */
    snprintf(o1, sizeof o1, "%s/tsan_1.exr", dir);
    snprintf(o3, sizeof o3, "%s/tsan_3.exr", dir);
    bad |= render_test(rib, o1, o3);
    snprintf(o1, sizeof o1, "%s/tsan_strict.exr", dir);
    bad |= strict_test(rib, o1);
    return bad;
}
