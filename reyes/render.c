/* render.c: one frame, bucket by bucket, on a pool of threads.
 *
 * Every primitive rectangle the loop meets is a node of a split tree whose
 * root is a Ptex face.  Nodes live in a shared cache, keyed by (object,
 * face, rectangle): the first bucket that needs a node bounds it, decides
 * split or dice, and for a diced node dices, displaces and shades the grid
 * and projects it to raster space.  Later buckets reuse the node, and a
 * split node keeps pointers to its halves so they are found without the
 * cache.  Each diced node knows how many buckets its raster bound touches
 * (`refs`); every bucket that touches it releases it once, and the last
 * one frees its grid, so memory holds only the grids of buckets still to
 * come near the ones being rendered.
 *
 * Determinism: a node's content is a pure function of the node (sample
 * positions, plans and shading never depend on which bucket or thread
 * made them), and within a bucket diced nodes are hidden nearest first,
 * ties in tree order, so the image is the same for any thread count and
 * any bucket order.  Hiding nearest first lets a bucket skip a node that
 * lies wholly behind what it already holds, before dicing or shading it
 * (hide_leaves).  Two threads that race to make the same node both
 * compute it and one copy is dropped.
 *
 * A bucket hides into the samples of its pixels and those around them
 * that its pixel filter weighs (ry_samples_begin_for), so the filter
 * reads across bucket borders.  Which buckets a bound reaches is worked
 * out with a whole-pixel margin at least that wide (`margin`). */
#include "render.h"

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "camera.h"
#include "dice.h"
#include "framebuf.h"
#include "grid.h"
#include "hider.h"
#include "pixfilter.h"
#include "prim.h"
#include "progress.h"
#include "slab.h"

#define NLOCKS 64

typedef struct gnode {
    struct gnode *next;
    uint64_t hash;
    ry_prim key;
    ry_rbound bound;
    atomic_int refs;    /* buckets still to visit; the grid goes at 0 */
    ry_plan plan;
    _Atomic uint64_t rates; /* diced nodes: nu << 32 | nv as diced (node_rates), 0 until known */
    ry_prim kid[2];     /* split nodes: the halves and their bounds */
    ry_rbound kidb[2];
    int kidr[2][4];     /* the buckets each half's bound reaches (bucket_range), kept */
    _Atomic(struct gnode *) kidn[2]; /* the halves' nodes once found (kid_node) */
    ry_mpgrid mp;       /* diced nodes: what the hider needs, once made */
    _Atomic(void *) mem; /* one block holding mp's arrays; NULL until made (make_grid
                          * reads it without the lock) */
    size_t bytes;
} gnode;

typedef struct frame {
    const ry_scene *scene;
    const ry_render_opts *ro;
    const ry_render_env *env;
    ry_options opt;            /* the scene's options with overrides (displays shared) */
    ry_camera cam;
    float shading_rate_override;
    ry_robj *objs;
    int nobjs;
    ry_shader_inst **lights;   /* bound lights, NULL where binding failed */
    ry_shader_inst *default_surface;
    ry_prim *roots;
    ry_rbound *rootb;
    _Atomic(struct gnode *) *rootn; /* the roots' nodes once found (root_node) */
    int nroots;
    int **root_of;             /* [obj][face]: index into roots, -1 if culled */
    int bw, bh, nbx, nby, margin;
    int **broots;              /* per bucket: indices of roots touching it, in order */
    int *nbroots;
    gnode **table;
    size_t tmask;
    ry_slabs *nodes;           /* where nodes and the table come from: all freed with the frame */
    /* a line each: neighbouring locks guard unrelated nodes, and threads
     * taking them must not bounce one line between cores */
    struct { pthread_mutex_t mu; char pad[64 - sizeof(pthread_mutex_t) % 64]; } locks[NLOCKS];
    ry_hider_cfg hcfg;
    ry_pixfilter_kind pf;
    float fw, fh;
    ry_framebuf fb;
    ry_shade_frame sframe;
    int nthreads;              /* workers in the bucket loop */
    atomic_int next_bucket;
    atomic_int failed;
    ry_err first_err;
    pthread_mutex_t err_mu;
    atomic_size_t grid_bytes, peak_bytes;
    atomic_int aov_written[RY_MAX_AOV]; /* a shader output slot some grid wrote */
    ry_progress progress;
} frame;

/* Aligned to a cache line, as workers sit side by side in one array: a
 * worker's counters, written all the time, must not share a line with
 * the next worker's fields. */
typedef struct worker {
    _Alignas(64) frame *f;
    ry_shade_ctx ctx;
    ry_samples *samples;
    ry_pixels px;
    ry_stats st;
    struct gnode **leaves;     /* the current bucket's diced nodes (hide_leaves) */
    uint64_t *order;           /* their leaf_key()s, then room to sort them */
    int nleaves, capleaves;
} worker;

static void fail(frame *f, int code, const char *msg)
{
    pthread_mutex_lock(&f->err_mu);
    if (!atomic_load(&f->failed)) {
        ry_errf(&f->first_err, code, "%s", msg);
        atomic_store(&f->failed, 1);
    }
    pthread_mutex_unlock(&f->err_mu);
}

/* A warning about object `obj`, once a run for each `what`, at the
 * object's request and naming it: "NAME: message". */
static void object_warn_once(frame *f, const char *what, int obj, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void object_warn_once(frame *f, const char *what, int obj, const char *fmt, ...)
{
    char key[64], msg[512];
    snprintf(key, sizeof key, "%s:%d", what, obj);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const ry_object *ob = f->objs[obj].obj;
    ry_log_warn_once(f->env->log, key, ob->loc.file, ob->loc.line, 0, "%s: %s",
                     ob->attrs.name ? ob->attrs.name : "object", msg);
}

/* --- buckets ------------------------------------------------------------------ */

static long floor_div(long a, long b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
static long ceil_div(long a, long b) { return -floor_div(-a, b); }

/* Buckets whose sample region (bucket plus margin) a bound touches:
 * r = {bx0, bx1, by0, by1}, inclusive; empty when bx0 > bx1.  Counting and
 * visiting both use this one function, so the counts are exact. */
static void bucket_range(const frame *f, const ry_rbound *b, int r[4])
{
    if (b->culled) {
        r[0] = r[2] = 1;
        r[1] = r[3] = 0;
        return;
    }
    if (b->crosses_eye) {
        r[0] = r[2] = 0;
        r[1] = f->nbx - 1;
        r[3] = f->nby - 1;
        return;
    }
    double lim = 1e9;
    long px0 = (long)floor(fmax(-lim, fmin(lim, b->x0)));
    long px1 = (long)floor(fmax(-lim, fmin(lim, b->x1)));
    long py0 = (long)floor(fmax(-lim, fmin(lim, b->y0)));
    long py1 = (long)floor(fmax(-lim, fmin(lim, b->y1)));
    long m = f->margin, wx = f->cam.x0, wy = f->cam.y0;
    long bx0 = ceil_div(px0 - wx - m + 1, f->bw) - 1, bx1 = floor_div(px1 - wx + m, f->bw);
    long by0 = ceil_div(py0 - wy - m + 1, f->bh) - 1, by1 = floor_div(py1 - wy + m, f->bh);
    r[0] = (int)(bx0 < 0 ? 0 : bx0);
    r[1] = (int)(bx1 >= f->nbx ? f->nbx - 1 : bx1);
    r[2] = (int)(by0 < 0 ? 0 : by0);
    r[3] = (int)(by1 >= f->nby ? f->nby - 1 : by1);
}

static int bucket_count(const frame *f, const ry_rbound *b)
{
    int r[4];
    bucket_range(f, b, r);
    if (r[0] > r[1] || r[2] > r[3])
        return 0;
    return (r[1] - r[0] + 1) * (r[3] - r[2] + 1);
}

/* --- the node cache ------------------------------------------------------------ */

static uint64_t node_hash(const ry_prim *p)
{
    uint32_t w[6];
    w[0] = (uint32_t)p->obj;
    w[1] = (uint32_t)p->face;
    memcpy(&w[2], &p->u0, 4);
    memcpy(&w[3], &p->u1, 4);
    memcpy(&w[4], &p->v0, 4);
    memcpy(&w[5], &p->v1, 4);
    uint64_t h = 0xcbf29ce484222325ull;
    for (int k = 0; k < 6; k++)
        h = (h ^ w[k]) * 0x100000001b3ull;
    return h ^ (h >> 29);
}

static int same_node(const ry_prim *a, const ry_prim *b)
{
    return a->obj == b->obj && a->face == b->face && a->u0 == b->u0 && a->u1 == b->u1 &&
           a->v0 == b->v0 && a->v1 == b->v1;
}

static gnode *cache_find(frame *f, const ry_prim *p, uint64_t h)
{
    for (gnode *n = f->table[h & f->tmask]; n; n = n->next)
        if (n->hash == h && same_node(&n->key, p))
            return n;
    return NULL;
}

/* Frees the node's grid; the node itself goes with the frame's slabs. */
static void node_free(frame *f, gnode *n)
{
    atomic_fetch_sub(&f->grid_bytes, n->bytes);
    free(n->mem);
    n->mem = NULL;
}

/* Drops one bucket's reference; the last one frees the node's grid.  The
 * node itself (bound, plan) stays for the frame: neighbouring grids ask
 * for its dicing rates when they stitch their edges. */
static void cache_release(frame *f, gnode *n)
{
    if (atomic_fetch_sub(&n->refs, 1) > 1)
        return;
    pthread_mutex_t *mu = &f->locks[n->hash % NLOCKS].mu;
    pthread_mutex_lock(mu);
    void *mem = n->mem;
    size_t bytes = n->bytes;
    n->mem = NULL;
    n->bytes = 0;
    pthread_mutex_unlock(mu);
    if (mem) {
        atomic_fetch_sub(&f->grid_bytes, bytes);
        free(mem);
    }
}

/* --- making nodes ---------------------------------------------------------------- */

static float shading_rate_of(const frame *f, const ry_robj *o)
{
    return f->shading_rate_override > 0 ? f->shading_rate_override : o->obj->attrs.shading_rate;
}

static void stitch(worker *w, const ry_prim *p, const ry_grid *g, ry_vec3 *R);
static gnode *get_node(worker *w, const ry_prim *p, const ry_rbound *b);

/* Copies what the hider needs out of a shaded grid into one block. */
static int keep_grid(worker *w, const ry_robj *o, const ry_prim *p, const ry_grid *g, gnode *n)
{
    frame *f = w->f;
    int np = g->npts, na = f->fb.naov;
    /* Opacity is usually 1 everywhere; then it is not kept (the hider
     * reads a NULL O as that), a third less memory per grid. */
    int unit = 1;
    for (int i = 0; i < np && unit; i++)
        unit = g->Oi[i].x == 1 && g->Oi[i].y == 1 && g->Oi[i].z == 1;
    size_t bytes = (size_t)np * ((unit ? 2 : 3) * sizeof(ry_vec3) + (size_t)na * sizeof(float)) +
                   (size_t)g->nv * 2 * sizeof(float);
    char *mem = malloc(bytes);
    if (!mem)
        return RY_ENOMEM;
    ry_vec3 *R = (ry_vec3 *)mem, *C = R + np, *O = unit ? NULL : C + np;
    float *aov = na ? (float *)(C + (unit ? 1 : 2) * (size_t)np) : NULL;
    float *row_y = (float *)(C + (unit ? 1 : 2) * (size_t)np) + (size_t)np * na;
    for (int i = 0; i < np; i++) {
        R[i] = ry_camera_raster(&f->cam, g->P[i]);
        C[i] = g->Ci[i];
    }
    if (O)
        memcpy(O, g->Oi, (size_t)np * sizeof *O);
    stitch(w, p, g, R);
    /* each row's raster y range, so buckets skip rows they cannot touch */
    int W = g->nu + 1;
    float gx0 = INFINITY, gx1 = -INFINITY, gy0 = INFINITY, gy1 = -INFINITY, gz0 = INFINITY;
    for (int i = 0; i < np; i++) {
        gx0 = ry_minf(gx0, R[i].x); gx1 = ry_maxf(gx1, R[i].x);
        gy0 = ry_minf(gy0, R[i].y); gy1 = ry_maxf(gy1, R[i].y);
        gz0 = ry_minf(gz0, R[i].z);
    }
    for (int j = 0; j < g->nv; j++) {
        float lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < W; i++) {
            float y0 = R[j * W + i].y, y1 = R[(j + 1) * W + i].y;
            lo = ry_minf(lo, ry_minf(y0, y1));
            hi = ry_maxf(hi, ry_maxf(y0, y1));
        }
        row_y[2 * j] = lo;
        row_y[2 * j + 1] = hi;
    }
    for (int s = 0; s < f->fb.nslots; s++) {
        const ry_aov_slot *sl = &f->fb.slot[s];
        /* a shader's output is found by name once a grid, not once a point */
        const ry_aov *a = sl->source == RY_AOV_SHADER ? ry_grid_find_aov(g, sl->name) : NULL;
        if (a)
            atomic_store_explicit(&f->aov_written[s], 1, memory_order_relaxed);
        for (int i = 0; i < np; i++) {
            float *d = &aov[(size_t)i * na + sl->offset];
            const ry_vec3 *vsrc = NULL;
            const float *fsrc = NULL;
            switch (sl->source) {
            case RY_AOV_N: vsrc = g->N; break;
            case RY_AOV_NG: vsrc = g->Ng; break;
            case RY_AOV_P: vsrc = g->P; break;
            case RY_AOV_CS: vsrc = g->Cs; break;
            case RY_AOV_OS: vsrc = g->Os; break;
            case RY_AOV_OI: vsrc = g->Oi; break;
            case RY_AOV_DPDU: vsrc = g->dPdu; break;
            case RY_AOV_DPDV: vsrc = g->dPdv; break;
            case RY_AOV_U: fsrc = g->u; break;
            case RY_AOV_V: fsrc = g->v; break;
            case RY_AOV_S: fsrc = g->s; break;
            case RY_AOV_T: fsrc = g->t; break;
            case RY_AOV_FACEID: d[0] = (float)g->faceid; continue;
            case RY_AOV_ST: d[0] = g->s[i]; d[1] = g->t[i]; continue;
            case RY_AOV_SHADER:
                for (int c = 0; c < sl->nfloats; c++)
                    d[c] = a && c < a->nfloats ? a->data[(size_t)i * a->nfloats + c] : 0;
                continue;
            }
            if (vsrc) {
                ry_vec3 v = vsrc[i];
                if (sl->source == RY_AOV_N || sl->source == RY_AOV_NG)
                    v = ry_norm(v);
                d[0] = v.x; d[1] = v.y; d[2] = v.z;
            } else {
                d[0] = fsrc ? fsrc[i] : 0;
            }
        }
    }
    const ry_attrs *a = &o->obj->attrs;
    n->mem = mem; /* the caller installs or drops it */
    n->bytes = bytes;
    n->mp.nu = g->nu;
    n->mp.nv = g->nv;
    n->mp.R = R;
    n->mp.C = C;
    n->mp.O = O;
    n->mp.aov = aov;
    n->mp.row_y = row_y;
    n->mp.x0 = gx0; n->mp.x1 = gx1; n->mp.y0 = gy0; n->mp.y1 = gy1;
    n->mp.zmin = gz0;
    n->mp.smooth = a->interp == RY_INTERP_SMOOTH;
    n->mp.matte = a->matte;
    n->mp.cull_back = a->sides == 1;
    n->mp.back_sign = o->flip_normals ? 1 : -1;
    n->mp.near_clip = f->cam.near_clip;
    n->mp.far_clip = f->cam.far_clip;
    return 0;
}

static int dice_and_shade(worker *w, const ry_robj *o, const ry_prim *p, const ry_plan *pl,
                          gnode *n)
{
    frame *f = w->f;
    ry_grid g;
    double t0 = ry_now();
    int rc = ry_dice(o, p, &f->cam, pl->nu, pl->nv, o->vars, &g);
    double t1 = ry_now();
    w->st.t[RY_T_DICE] += t1 - t0;
    if (rc)
        return rc;
    if (o->displacement) {
        ry_vec3 *before = malloc((size_t)g.npts * sizeof *before);
        if (!before) {
            ry_grid_free(&g);
            return RY_ENOMEM;
        }
        memcpy(before, g.P, (size_t)g.npts * sizeof *before);
        rc = ry_shade_run(&w->ctx, &o->shade, o->displacement, &g);
        float lim = o->dbound * 1.0001f + 1e-6f;
        long over = 0;
        for (int i = 0; i < g.npts; i++)
            if (ry_len(ry_sub(g.P[i], before[i])) > lim)
                over++;
        free(before);
        if (over) {
            /* parts of the grid may be missing from buckets its bound did not reach */
            w->st.displace_exceeded += over;
            object_warn_once(f, "dbound", p->obj, "displacement moves points past its "
                             "displacement bound (%g); raise Attribute \"displacementbound\" "
                             "\"sphere\"", o->obj->attrs.displacement_bound);
        }
        ry_grid_normals_from_P(&g, o->flip_normals);
        memcpy(g.N, g.Ng, (size_t)g.npts * sizeof *g.N);
        if (g.I && f->cam.proj == RY_PROJ_PERSPECTIVE)
            memcpy(g.I, g.P, (size_t)g.npts * sizeof *g.I);
        double t2 = ry_now();
        w->st.t[RY_T_DISPLACE] += t2 - t1;
        t1 = t2;
    }
    if (!rc)
        rc = ry_shade_run(&w->ctx, &o->shade, o->surface ? o->surface : f->default_surface, &g);
    w->st.t[RY_T_SHADE] += ry_now() - t1;
    if (!rc)
        rc = keep_grid(w, o, p, &g, n);
    ry_grid_free(&g);
    return rc;
}

/* Whether box a is smaller than box b along some axis (by more than
 * rounding). */
static int shrinks(const ry_box3 *a, const ry_box3 *b)
{
    ry_vec3 ea = ry_sub(a->hi, a->lo), eb = ry_sub(b->hi, b->lo);
    return ea.x < eb.x * 0.999f || ea.y < eb.y * 0.999f || ea.z < eb.z * 0.999f;
}

/* Makes the node for p (whose bound is b): its plan and, for a split, the
 * children's bounds.  The grid of a diced node is made when a bucket first
 * needs it (make_grid).  Returns NULL on failure (already reported). */
static gnode *make_node(worker *w, const ry_prim *p, const ry_rbound *b)
{
    frame *f = w->f;
    const ry_robj *o = &f->objs[p->obj];
    /* from slabs: a frame keeps every node it made to its end (tens of
     * thousands for a frame like the torus benchmark's) */
    gnode *n = ry_slabs_alloc(f->nodes, sizeof *n);
    if (!n) {
        fail(f, RY_ENOMEM, "out of memory for a primitive");
        return NULL;
    }
    n->key = *p;
    n->bound = *b;
    atomic_init(&n->refs, bucket_count(f, b));
    atomic_init(&n->kidn[0], NULL);
    atomic_init(&n->kidn[1], NULL);
    atomic_init(&n->rates, 0);
    double t0 = ry_now();
    int rc = ry_prim_plan(o, p, &f->cam, b, shading_rate_of(f, o), f->opt.gridsize,
                          f->opt.eyesplits, &n->plan);
    if (!rc && n->plan.coarse)
        object_warn_once(f, "coarse", p->obj, "part of the object is too large on screen to split "
                         "further; it is diced coarser than the shading rate asks");
    if (rc) {
        n->plan.kind = RY_PLAN_CULL; /* cannot be evaluated: dropped */
    } else if (n->plan.kind == RY_PLAN_SPLIT_U || n->plan.kind == RY_PLAN_SPLIT_V) {
        ry_prim_split(p, n->plan.kind, n->kid);
        for (int k = 0; k < 2; k++) {
            if (b->crosses_eye)
                n->kid[k].eyesplits++;
            if (ry_prim_bound(o, &n->kid[k], &f->cam, (float)f->margin + 1, &n->kidb[k]) != 0) {
                n->kidb[k].culled = 1;
                continue;
            }
            /* An eye split is for bounds that shrink until they no longer
             * reach the eye.  One that does not shrink at all (a piece of
             * a Loop triangle is bounded by the whole patches it reaches)
             * would double the pieces every split for nothing: 8.5 s at
             * 10 eye splits, past a minute at 16.  Such a half is dropped
             * at once (more than the eye split limit marks why). */
            if (b->crosses_eye && n->kidb[k].crosses_eye && !shrinks(&n->kidb[k].cam, &b->cam))
                n->kid[k].eyesplits = f->opt.eyesplits + 1;
            /* A half lies inside its parent: clip to the parent's bound so
             * that no bucket reaches a child without reaching the parent. */
            if (!n->kidb[k].crosses_eye && !b->crosses_eye) {
                ry_rbound *kb = &n->kidb[k];
                kb->x0 = fmaxf(kb->x0, b->x0); kb->x1 = fminf(kb->x1, b->x1);
                kb->y0 = fmaxf(kb->y0, b->y0); kb->y1 = fminf(kb->y1, b->y1);
            }
        }
        /* every bucket that reaches this node asks which halves it
         * reaches: answered once here (four divisions each) */
        for (int k = 0; k < 2; k++) {
            int r[4];
            bucket_range(f, &n->kidb[k], r);
            for (int c = 0; c < 4; c++)
                n->kidr[k][c] = r[c];
        }
    } else if (n->plan.kind == RY_PLAN_EYE_DROP) {
        if (p->eyesplits > f->opt.eyesplits)
            object_warn_once(f, "eyesplit", p->obj, "part of the object crosses the eye plane "
                             "and its bound does not narrow as it is split (a Loop triangle's "
                             "patches are bounded whole); it is not rendered");
        else if (p->eyesplits >= f->opt.eyesplits)
            object_warn_once(f, "eyesplit", p->obj, "part of the object still crosses the eye "
                             "plane after %d eye splits and is not rendered (Option \"limits\" "
                             "\"eyesplits\" [n] splits further, up to %d)", f->opt.eyesplits,
                             RY_MAX_EYESPLITS);
        else
            object_warn_once(f, "eyesplit", p->obj, "part of the object crosses the eye plane "
                             "and is too small in (u, v) to split further; it is not rendered");
    }
    w->st.t[RY_T_BOUND] += ry_now() - t0;
    return n;
}

/* Finds the node for p, making it if no bucket has yet. */
static gnode *get_node(worker *w, const ry_prim *p, const ry_rbound *b)
{
    frame *f = w->f;
    uint64_t h = node_hash(p);
    pthread_mutex_t *mu = &f->locks[h % NLOCKS].mu;
    pthread_mutex_lock(mu);
    gnode *n = cache_find(f, p, h);
    pthread_mutex_unlock(mu);
    if (n)
        return n;
    gnode *made = make_node(w, p, b);
    if (!made)
        return NULL;
    made->hash = h;
    pthread_mutex_lock(mu);
    n = cache_find(f, p, h);
    if (!n) {
        made->next = f->table[h & f->tmask];
        f->table[h & f->tmask] = made;
        n = made;
        made = NULL;
    }
    pthread_mutex_unlock(mu);
    if (made) {
        node_free(f, made); /* another thread made the same node first */
    } else {
        /* counted once per node, by the thread whose copy was kept, so the
         * statistics do not depend on the thread count */
        w->st.nodes++;
        if (n->plan.kind == RY_PLAN_SPLIT_U || n->plan.kind == RY_PLAN_SPLIT_V) {
            w->st.splits++;
            if (b->crosses_eye)
                w->st.eyesplits++;
            w->st.culled += n->kidb[0].culled + n->kidb[1].culled;
        } else if (n->plan.kind == RY_PLAN_EYE_DROP) {
            w->st.eye_dropped++;
        }
    }
    return n;
}

/* The node for p, found through the cache once and then through the
 * pointer kept in *slot (nodes stay for the frame; racing threads store
 * the same node). */
static gnode *kept_node(worker *w, _Atomic(struct gnode *) *slot, const ry_prim *p,
                        const ry_rbound *b)
{
    gnode *n = atomic_load_explicit(slot, memory_order_acquire);
    if (!n) {
        n = get_node(w, p, b);
        if (n)
            atomic_store_explicit(slot, n, memory_order_release);
    }
    return n;
}

/* A split node's half k, and root r. */
static gnode *kid_node(worker *w, gnode *n, int k)
{
    return kept_node(w, &n->kidn[k], &n->kid[k], &n->kidb[k]);
}

static gnode *root_node(worker *w, int r)
{
    frame *f = w->f;
    return kept_node(w, &f->rootn[r], &f->roots[r], &f->rootb[r]);
}

/* --- stitching ------------------------------------------------------------------ */

#define MAX_SEGS 64

/* The diced leaves of the face's split tree that touch the line (u = c if
 * vertical, else v = c) on its `side` (+1: beyond c, -1: before c) within
 * [lo, hi] along it.  Nodes are pure functions of their rectangle, so the
 * walk may make nodes no bucket has reached yet. */
static void node_rates(worker *w, gnode *n, int *nu, int *nv);

static int leaves_along(worker *w, gnode *n, int vertical, float c, int side, float lo, float hi,
                        int steps, ry_edge_seg *segs, int nseg)
{
    const ry_prim *r = &n->key;
    float a0 = vertical ? r->u0 : r->v0, a1 = vertical ? r->u1 : r->v1;
    float b0 = vertical ? r->v0 : r->u0, b1 = vertical ? r->v1 : r->u1;
    int covers = side > 0 ? (a0 <= c && c < a1) : (a0 < c && c <= a1);
    if (!covers || b1 <= lo || b0 >= hi || nseg >= MAX_SEGS)
        return nseg;
    if (n->plan.kind == RY_PLAN_DICE) {
        int k = 0, nu, nv;
        if (steps) {
            node_rates(w, n, &nu, &nv);
            k = vertical ? nv : nu;
        }
        segs[nseg].a = b0;
        segs[nseg].b = b1;
        segs[nseg].step = (b1 - b0) / (float)(k > 0 ? k : 1);
        return nseg + 1;
    }
    if (n->plan.kind != RY_PLAN_SPLIT_U && n->plan.kind != RY_PLAN_SPLIT_V)
        return nseg;
    for (int k = 0; k < 2; k++) {
        if (n->kidb[k].culled)
            continue;
        gnode *kid = kid_node(w, n, k);
        if (kid)
            nseg = leaves_along(w, kid, vertical, c, side, lo, hi, steps, segs, nseg);
    }
    return nseg;
}

/* The diced leaves of Ptex face `face` along its own Ptex edge `edge`
 * within [q0, q1] of its parameter along that edge, appended to segs with
 * the parameter mapped to the caller's by p = alpha q + beta. */
static int leaves_on_edge(worker *w, int obj, int face, int edge, float q0, float q1, float alpha,
                          float beta, int steps, ry_edge_seg *segs, int ns)
{
    frame *f = w->f;
    int root = face >= 0 && face < f->objs[obj].nfaces ? f->root_of[obj][face] : -1;
    gnode *rn = root >= 0 ? root_node(w, root) : NULL;
    if (!rn || !(q1 > q0))
        return ns;
    int vertical = edge == 1 || edge == 3, side = edge == 0 || edge == 3 ? +1 : -1;
    float c = edge == 1 || edge == 2 ? 1.0f : 0.0f;
    int n = leaves_along(w, rn, vertical, c, side, q0, q1, steps, segs, ns);
    for (int k = ns; k < n; k++) {
        float a = alpha * segs[k].a + beta, b = alpha * segs[k].b + beta;
        segs[k].a = a < b ? a : b;
        segs[k].b = a < b ? b : a;
        segs[k].step *= fabsf(alpha);
    }
    return n;
}

/* The same for p in [lo, hi] of the caller: q = (p - beta) / alpha, kept
 * within the neighbour's own [qlo, qhi] part of its edge. */
static int leaves_mapped(worker *w, int obj, int face, int edge, float lo, float hi, float alpha,
                         float beta, float qlo, float qhi, int steps, ry_edge_seg *segs, int ns)
{
    float a = (lo - beta) / alpha, b = (hi - beta) / alpha;
    float q0 = fmaxf(fminf(a, b), qlo), q1 = fminf(fmaxf(a, b), qhi);
    return leaves_on_edge(w, obj, face, edge, q0, q1, alpha, beta, steps, segs, ns);
}

/* The diced leaves of the faces across Ptex edge pe of p's face that
 * touch the shared edge within [lo, hi] of p's parameter along it, in
 * that parameter.  Along a shared edge t runs with the face's own
 * counter-clockwise order (edges 0 and 1 with u or v, 2 and 3 against),
 * and adjacent faces run it in opposite directions (ptex-format.md
 * section 18).  Between two whole faces, or two subfaces, the edges
 * match one to one.  A whole quad's edge meets two subfaces of an n-gon:
 * its first half (t in [0, 1/2]) the primary one's edge 3, at v = 2t, the
 * second the secondary one's edge 0 (across the primary's edge 2), at
 * u = 2 - 2t.  None across a mesh's border. */
static int leaves_across_tri(worker *w, const ry_prim *p, int pe, float lo, float hi, int steps,
                             ry_edge_seg *segs);
static int leaves_across(worker *w, const ry_prim *p, int pe, float lo, float hi, int steps,
                         ry_edge_seg *segs)
{
    frame *f = w->f;
    const ry_robj *o = &f->objs[p->obj];
    if (!o->osd)
        return 0;
    if (o->triangles)
        return leaves_across_tri(w, p, pe, lo, hi, steps, segs);
    int af[4], ae[4], face0, sub0, face1, sub1;
    ry_osd_ptex_adjacency(o->osd, p->face, af, ae);
    int nf = af[pe], ne = ae[pe];
    if (nf < 0 || nf >= o->nfaces || ne < 0 || ne > 3)
        return 0;
    ry_osd_ptex_face(o->osd, p->face, &face0, &sub0);
    ry_osd_ptex_face(o->osd, nf, &face1, &sub1);
    /* p = +-t (+ 1): the caller's parameter from t along its edge pe */
    float sg = pe < 2 ? 1.0f : -1.0f, off = pe < 2 ? 0.0f : 1.0f;
    if ((sub0 < 0) == (sub1 < 0)) {
        /* t' = 1 - t, and q = +-t' (+ 1) along edge ne */
        int flip = (pe < 2) == (ne < 2);
        return leaves_mapped(w, p->obj, nf, ne, lo, hi, flip ? -1.0f : 1.0f, flip ? 1.0f : 0.0f,
                             0, 1, steps, segs, 0);
    }
    if (sub0 < 0) {
        /* whole quad: primary subface nf (v = 2t on its edge 3, so
         * t = q / 2), then the secondary (u = 2 - 2t on edge 0, t = 1 -
         * q / 2) */
        int ns = leaves_mapped(w, p->obj, nf, 3, lo, hi, sg * 0.5f, off, 0, 1, steps, segs, 0);
        int paf[4], pae[4];
        ry_osd_ptex_adjacency(o->osd, nf, paf, pae);
        return leaves_mapped(w, p->obj, paf[2], 0, lo, hi, -sg * 0.5f, off + sg, 0, 1, steps, segs,
                             ns);
    }
    /* a subface against a whole quad: primary when the quad's edge points
     * back at it (then this is its edge 3, t = p / 2), else secondary
     * (edge 0, t = 1 - p / 2); the quad's q = +-t (+ 1) along edge ne */
    int qaf[4], qae[4];
    ry_osd_ptex_adjacency(o->osd, nf, qaf, qae);
    int primary = qaf[ne] == p->face;
    if ((primary && pe != 3) || (!primary && pe != 0))
        return 0; /* not the layout section 18.2 describes */
    float qs = ne < 2 ? 1.0f : -1.0f, qo = ne < 2 ? 0.0f : 1.0f;
    /* p = 2t (primary) or 2 - 2t, t = (q - qo) / qs */
    float alpha = (primary ? 2.0f : -2.0f) / qs;
    float beta = (primary ? 0.0f : 2.0f) - alpha * qo;
    return leaves_mapped(w, p->obj, nf, ne, lo, hi, alpha, beta, 0, 1, steps, segs, 0);
}

/* The same for a Loop triangle's sub-quad (prim.c: corner c's quad runs
 * from vertex c through the midpoint of edge c, the centroid and the
 * midpoint of edge c-1).  Its edge 1 (s = 1) is edge 2 (t = 1) of the
 * next corner's quad and its edge 2 is edge 1 of the previous one, with
 * the same parameter.  Its edge 0 is the first half of triangle edge c
 * and its edge 3 the second half of edge c-1, both with the parameter
 * running away from vertex c.  Across a triangle edge the edge runs the
 * other way (section 18.3), so the first half of one side is the second
 * half of the other: edge 0 meets edge 3 of the quad at corner e'+1 of
 * the face across (e' its id for the edge), edge 3 meets edge 0 of the
 * quad at corner e', and on both sides the parameter runs away from the
 * same mesh vertex, so it is the same. */
static int leaves_across_tri(worker *w, const ry_prim *p, int pe, float lo, float hi, int steps,
                             ry_edge_seg *segs)
{
    const ry_robj *o = &w->f->objs[p->obj];
    int tri = p->face / 3, c = p->face % 3, nface, nedge;
    if (pe == 1 || pe == 2) {
        nface = 3 * tri + (pe == 1 ? (c + 1) % 3 : (c + 2) % 3);
        nedge = pe == 1 ? 2 : 1;
    } else {
        int af[4], ae[4], te = pe == 0 ? c : (c + 2) % 3;
        ry_osd_ptex_adjacency(o->osd, tri, af, ae);
        if (af[te] < 0 || ae[te] < 0 || ae[te] > 2)
            return 0;
        nface = 3 * af[te] + (pe == 0 ? (ae[te] + 1) % 3 : ae[te]);
        nedge = pe == 0 ? 3 : 0;
    }
    return leaves_mapped(w, p->obj, nface, nedge, lo, hi, 1.0f, 0.0f, 0, 1, steps, segs, 0);
}

/* The leaves along edge k of p's rectangle (0 bottom, 1 top, 2 left, 3
 * right), in p's parameter along it (u, or v for 2 and 3): inside the
 * face the face's other leaves, on its boundary those of the face across
 * (leaves_across), whose surface meets this one there.  With `steps` each
 * comes with its rate along the edge, else only its extent. */
static int edge_leaves(worker *w, const ry_prim *p, int k, int steps, ry_edge_seg *segs)
{
    frame *f = w->f;
    int root = f->root_of[p->obj][p->face];
    gnode *rn = root >= 0 ? root_node(w, root) : NULL;
    if (!rn)
        return 0;
    int vertical = k >= 2;
    float c = k == 0 ? p->v0 : k == 1 ? p->v1 : k == 2 ? p->u0 : p->u1;
    float lo = vertical ? p->v0 : p->u0, hi = vertical ? p->v1 : p->u1;
    /* the Ptex edge each grid edge lies on when it is on the face's boundary */
    static const int ptex_edge[4] = {0, 2, 3, 1};
    if (c <= 0.0f || c >= 1.0f)
        return leaves_across(w, p, ptex_edge[k], lo, hi, steps, segs);
    return leaves_along(w, rn, vertical, c, k == 1 || k == 3 ? +1 : -1, lo, hi, steps, segs, 0);
}

/* A diced node's rates as it is diced: its plan's, doubled along u (v)
 * until every corner of a neighbouring leaf inside its bottom or top
 * (left or right) edge is one of its lattice points.  ry_stitch_edge
 * moves the finer side's points of a shared edge onto the coarser side's
 * chords, but never a grid's corners: a neighbour's corner inside one of
 * this grid's segments stayed off its chord, a crack as wide as the
 * surface sags over the segment (a sliver 24 pixels long at ShadingRate
 * 64 on OpenSubdiv's smoothtris0, single samples at ShadingRate 1).  With
 * the corners on the lattice, every T-junction is inside the finer
 * side's edge, where stitching closes it.  A function of which leaves
 * there are, not of their rates, so any thread may work it out; it is
 * kept in the node.  At most 16 times the plan's rate (a neighbour split
 * that much deeper keeps its crack). */
static int on_lattice(float x, float lo, float hi, int n)
{
    float t = (x - lo) / (hi - lo) * (float)n;
    return fabsf(t - roundf(t)) < 1e-3f;
}

static void node_rates(worker *w, gnode *n, int *nu, int *nv)
{
    uint64_t packed = atomic_load_explicit(&n->rates, memory_order_relaxed);
    if (!packed) {
        const ry_prim *p = &n->key;
        int r[2] = {n->plan.nu, n->plan.nv};
        for (int k = 0; k < 4; k++) {
            ry_edge_seg segs[MAX_SEGS];
            int ns = edge_leaves(w, p, k, 0, segs), axis = k >= 2;
            float lo = axis ? p->v0 : p->u0, hi = axis ? p->v1 : p->u1;
            int base = axis ? n->plan.nv : n->plan.nu;
            int cap = base < (1 << 26) ? 16 * base : base;
            for (int s = 0; s < ns; s++)
                for (int e = 0; e < 2; e++) {
                    float x = e ? segs[s].b : segs[s].a;
                    if (x > lo && x < hi)
                        while (r[axis] < cap && !on_lattice(x, lo, hi, r[axis]))
                            r[axis] *= 2;
                }
        }
        packed = (uint64_t)(uint32_t)r[0] << 32 | (uint32_t)r[1];
        atomic_store_explicit(&n->rates, packed, memory_order_relaxed);
    }
    *nu = (int)(packed >> 32);
    *nv = (int)(packed & 0xffffffffu);
}

/* Makes a grid's edges watertight against coarser neighbours
 * (ry_stitch_edge): the finer side of every shared edge moves, so both
 * sides end up with the same effective rate. */
static void stitch(worker *w, const ry_prim *p, const ry_grid *g, ry_vec3 *R)
{
    int W = g->nu + 1;
    struct { int n, first, stride; float lo, step; } e[4] = {
        {g->nu, 0, 1, p->u0, g->du},              /* bottom */
        {g->nu, g->nv * W, 1, p->u0, g->du},      /* top */
        {g->nv, 0, W, p->v0, g->dv},              /* left */
        {g->nv, g->nu, W, p->v0, g->dv},          /* right */
    };
    for (int k = 0; k < 4; k++) {
        ry_edge_seg segs[MAX_SEGS];
        int ns = edge_leaves(w, p, k, 1, segs);
        ry_stitch_edge(R, e[k].first, e[k].stride, e[k].n, e[k].lo, e[k].step, segs, ns);
    }
}

/* The node's shaded grid, made by the first bucket that needs it: made
 * outside the lock (it is a pure function of the node), installed unless
 * another thread got there first.  Returns 1 if there is a grid. */
static int make_grid(worker *w, gnode *n)
{
    frame *f = w->f;
    pthread_mutex_t *mu = &f->locks[n->hash % NLOCKS].mu;
    /* Without the lock: a grid once installed (released below, with mp
     * written first) stays until this bucket's own visit is released, so
     * seeing it here is enough. */
    if (atomic_load_explicit(&n->mem, memory_order_acquire))
        return 1;
    /* key and plan never change once the node is published; the rest of
     * it belongs to whoever installs the grid */
    gnode tmp;
    memset(&tmp, 0, sizeof tmp);
    tmp.key = n->key;
    tmp.plan = n->plan;
    node_rates(w, n, &tmp.plan.nu, &tmp.plan.nv);
    const ry_robj *o = &f->objs[n->key.obj];
    int rc = dice_and_shade(w, o, &n->key, &tmp.plan, &tmp);
    if (rc) {
        char msg[256];
        snprintf(msg, sizeof msg, "cannot dice and shade face %d of object %d (%s)", n->key.face,
                 n->key.obj, rc == RY_ENOMEM ? "out of memory" : "evaluation failed");
        /* a shader's own error (--strict) says what and where */
        fail(f, rc, w->ctx.err.code ? w->ctx.err.msg : msg);
        return 0;
    }
    pthread_mutex_lock(mu);
    int installed = 0;
    if (!atomic_load_explicit(&n->mem, memory_order_relaxed)) {
        n->mp = tmp.mp;
        n->bytes = tmp.bytes;
        atomic_store_explicit(&n->mem, atomic_load_explicit(&tmp.mem, memory_order_relaxed),
                              memory_order_release);
        installed = 1;
    }
    pthread_mutex_unlock(mu);
    if (!installed) {
        free(tmp.mem); /* another thread made the same grid first */
        return 1;
    }
    w->st.grids++;
    w->st.micropolygons += (long)tmp.mp.nu * tmp.mp.nv;
    w->st.shaded_points += (long)(tmp.mp.nu + 1) * (tmp.mp.nv + 1);
    size_t now = atomic_fetch_add(&f->grid_bytes, tmp.bytes) + tmp.bytes;
    size_t peak = atomic_load(&f->peak_bytes);
    while (now > peak && !atomic_compare_exchange_weak(&f->peak_bytes, &peak, now))
        ;
    return 1;
}

/* A diced node's place in its bucket's hiding order, as one integer that
 * sorts as the pair does: the nearest camera depth of its bound, as an
 * unsigned number that orders as the float does, then its tree order
 * (its index among the bucket's leaves), which breaks ties. */
static uint64_t leaf_key(float zmin, int seq)
{
    zmin += 0.0f; /* -0 ties with +0 */
    uint32_t b;
    memcpy(&b, &zmin, sizeof b);
    b = b >> 31 ? ~b : b | 0x80000000u;
    return (uint64_t)b << 32 | (uint32_t)seq;
}

/* Sorts a[0..n) ascending, t having room for n: runs of 8 by insertion,
 * then merged pairwise.  A merge step takes the smaller head with a
 * select, not a branch: which one it is is a coin toss.  (A bucket has a
 * hundred or two leaves; qsort's calls to a comparison took 2% of a frame.) */
static void sort_keys(uint64_t *a, uint64_t *t, int n)
{
    for (int s = 0; s < n; s += 8) {
        int e = s + 8 < n ? s + 8 : n;
        for (int i = s + 1; i < e; i++) {
            uint64_t x = a[i];
            int j = i;
            for (; j > s && a[j - 1] > x; j--)
                a[j] = a[j - 1];
            a[j] = x;
        }
    }
    uint64_t *src = a, *dst = t;
    for (int w = 8; w < n; w *= 2) {
        for (int lo = 0; lo < n; lo += 2 * w) {
            int mid = lo + w < n ? lo + w : n, hi = lo + 2 * w < n ? lo + 2 * w : n;
            int i = lo, j = mid, k = lo;
            while (i < mid && j < hi) {
                uint64_t x = src[i], y = src[j];
                int take_y = y < x;
                dst[k++] = take_y ? y : x;
                j += take_y;
                i += !take_y;
            }
            while (i < mid)
                dst[k++] = src[i++];
            while (j < hi)
                dst[k++] = src[j++];
        }
        uint64_t *sw = src;
        src = dst;
        dst = sw;
    }
    if (src != a)
        memcpy(a, src, (size_t)n * sizeof *a);
}

/* Walks n's split tree within the bucket: diced nodes are queued (and
 * released once hidden or culled).  Split nodes hold no grid, so their
 * visits are not counted. */
static void collect(worker *w, int bx, int by, gnode *n)
{
    frame *f = w->f;
    if (atomic_load(&f->failed))
        return;
    if (n->plan.kind == RY_PLAN_DICE) {
        if (w->nleaves == w->capleaves) {
            int nc = w->capleaves ? 2 * w->capleaves : 256;
            gnode **nl = realloc(w->leaves, (size_t)nc * sizeof *nl);
            if (nl)
                w->leaves = nl;
            uint64_t *no = nl ? realloc(w->order, 2 * (size_t)nc * sizeof *no) : NULL;
            if (!no) {
                fail(f, RY_ENOMEM, "out of memory for a bucket's primitive list");
                cache_release(f, n);
                return;
            }
            w->order = no;
            w->capleaves = nc;
        }
        w->leaves[w->nleaves] = n;
        w->order[w->nleaves] = leaf_key(n->bound.cam.lo.z, w->nleaves);
        w->nleaves++;
        return;
    }
    if (n->plan.kind == RY_PLAN_SPLIT_U || n->plan.kind == RY_PLAN_SPLIT_V) {
        for (int k = 0; k < 2; k++) {
            const int *r = n->kidr[k];
            if (bx < r[0] || bx > r[1] || by < r[2] || by > r[3])
                continue;
            gnode *kid = kid_node(w, n, k);
            if (kid)
                collect(w, bx, by, kid);
        }
    }
}

/* Hides the bucket's diced nodes nearest first, so that a node whose
 * bound lies behind what the bucket already holds is skipped before it is
 * diced or shaded (ry_samples_occluded: exact, the image is the same).
 * The order is a pure function of the nodes, so it is the same for any
 * thread count.
 *
 * A node's bound holds the displacement bound, often much wider than the
 * grid itself; once the grid is made, its own raster box and nearest
 * depth are tested too.  Whether that second test runs depends on no
 * timing (the grid exists by then) and, being exact, it changes nothing
 * counted: hits are samples a micropolygon won. */
/* The time of the stages a bucket's hiding may run inside it. */
static double inner_stages(const worker *w)
{
    return w->st.t[RY_T_BOUND] + w->st.t[RY_T_DICE] + w->st.t[RY_T_DISPLACE] + w->st.t[RY_T_SHADE];
}

static void hide_leaves(worker *w)
{
    frame *f = w->f;
    sort_keys(w->order, w->order + w->capleaves, w->nleaves);
    int cull = !f->ro->no_occlusion, hidden;
    /* Timed as a whole, less the stages timed inside it (making grids
     * dices and shades them, and stitching may bound neighbours' nodes):
     * one clock read per bucket rather than two per grid visit. */
    double t0 = ry_now(), made0 = inner_stages(w);
    for (int k = 0; k < w->nleaves; k++) {
        gnode *n = w->leaves[(uint32_t)w->order[k]];
        const ry_rbound *b = &n->bound;
        if (atomic_load(&f->failed)) {
            /* still released: the node's other buckets free it */
        } else if (cull && (hidden = ry_samples_occluded(w->samples, b->x0, b->x1, b->y0, b->y1,
                                                         b->cam.lo.z)) != 0) {
            w->st.occluded += hidden == 1; /* not when it only misses the bucket's samples */
        } else if (make_grid(w, n)) {
            const ry_mpgrid *mp = &n->mp;
            if (!cull || !ry_samples_occluded(w->samples, mp->x0, mp->x1, mp->y0, mp->y1, mp->zmin))
                w->st.sample_hits += ry_hide_grid(w->samples, mp);
        }
        cache_release(f, n);
    }
    w->st.t[RY_T_HIDE] += ry_now() - t0 - (inner_stages(w) - made0);
    w->nleaves = 0;
}

static void render_bucket(worker *w, int b)
{
    frame *f = w->f;
    int bx = b % f->nbx, by = b / f->nbx;
    int x0 = f->cam.x0 + bx * f->bw, y0 = f->cam.y0 + by * f->bh;
    int x1 = x0 + f->bw < f->cam.x1 ? x0 + f->bw : f->cam.x1;
    int y1 = y0 + f->bh < f->cam.y1 ? y0 + f->bh : f->cam.y1;
    w->st.samples += (long)(x1 - x0) * (y1 - y0) * f->hcfg.xs * f->hcfg.ys;
    for (int k = 0; k < f->nbroots[b]; k++) {
        gnode *n = root_node(w, f->broots[b][k]);
        if (n)
            collect(w, bx, by, n);
    }
    /* A bucket that nothing reaches, or where nothing hits a sample,
     * filters to exactly what a bucket never put reads as (colour,
     * alpha and AOVs 0, ids -1, depth +inf): its samples are never made, let alone
     * filtered.  On the torus most of the frame is such buckets. */
    if (w->nleaves == 0)
        goto done;
    if (ry_samples_begin_for(w->samples, x0, y0, x1 - x0, y1 - y0)) {
        fail(f, RY_ENOMEM, "out of memory for bucket samples");
        return;
    }
    long hits = w->st.sample_hits;
    hide_leaves(w);
    if (atomic_load(&f->failed))
        return;
    if (w->st.sample_hits == hits)
        goto done;
    double t0 = ry_now();
    w->px.x0 = x0;
    w->px.y0 = y0;
    w->px.w = x1 - x0;
    w->px.h = y1 - y0;
    if (ry_samples_filter(w->samples, f->fb.nearest, &w->px) != 0) {
        fail(f, RY_ENOMEM, "out of memory filtering a bucket");
        return;
    }
    if (ry_framebuf_put(&f->fb, &w->px) != 0) {
        fail(f, RY_ENOMEM, "out of memory for the frame buffer");
        return;
    }
    w->st.t[RY_T_FILTER] += ry_now() - t0;
done:
    w->st.buckets++;
    ry_progress_step(&f->progress);
}

static void *worker_main(void *arg)
{
    worker *w = arg;
    frame *f = w->f;
    int nb = f->nbx * f->nby;
    /* Buckets are taken in runs along a row, not one at a time: a node
     * spans a few neighbouring buckets, and threads on neighbouring buckets
     * bounce its cache line (its reference count) between cores.  Half a
     * row per thread keeps them apart (torus, 2 threads: 0.64-0.66 s ->
     * 0.57-0.60 s); the image is the same whatever the order. */
    int nt = f->nthreads > 0 ? f->nthreads : 1;
    int run = f->nbx / (2 * nt);
    if (run < 1)
        run = 1;
    for (;;) {
        int b0 = atomic_fetch_add(&f->next_bucket, run);
        if (b0 >= nb || atomic_load(&f->failed))
            break;
        for (int b = b0; b < b0 + run && b < nb && !atomic_load(&f->failed); b++)
            render_bucket(w, b);
    }
    return NULL;
}

static int worker_init(frame *f, worker *w)
{
    memset(w, 0, sizeof *w);
    w->f = f;
    ry_shade_ctx_init(&w->ctx, &f->sframe);
    w->samples = ry_samples_new(&f->hcfg);
    int bw = f->bw, bh = f->bh, na = f->fb.naov;
    w->px.rgba = malloc((size_t)bw * bh * 4 * sizeof(float));
    w->px.z = f->fb.has_z ? malloc((size_t)bw * bh * sizeof(float)) : NULL;
    w->px.aov = na ? malloc((size_t)bw * bh * na * sizeof(float)) : NULL;
    if (!w->samples || !w->px.rgba || (f->fb.has_z && !w->px.z) || (na && !w->px.aov))
        return RY_ENOMEM;
    return 0;
}

static void worker_release(worker *w)
{
    ry_shade_ctx_release(&w->ctx);
    ry_samples_free(w->samples);
    free(w->leaves);
    free(w->order);
    free(w->px.rgba);
    free(w->px.z);
    free(w->px.aov);
}

/* --- frame set-up ------------------------------------------------------------------ */

static float det3(const ry_mat4 *m)
{
    const float(*a)[4] = m->m;
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

/* An upper bound of how much a linear map can stretch a length. */
static float max_stretch(const ry_mat4 *m)
{
    double s = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            s += (double)m->m[i][j] * m->m[i][j];
    return (float)sqrt(s);
}

#ifndef RY_SHADER_DIR
#define RY_SHADER_DIR "shaders"
#endif

static char *join_path(const char *a, const char *b)
{
    size_t la = a ? strlen(a) : 0, lb = b ? strlen(b) : 0;
    char *r = malloc(la + lb + 2);
    if (!r)
        return NULL;
    r[0] = 0;
    if (la)
        strcpy(r, a);
    if (la && lb)
        strcat(r, ":");
    if (lb)
        strcat(r, b);
    return r;
}

static int setup_objects(frame *f, ry_shade_ctx *ctx, const char *shader_path, ry_err *err)
{
    const ry_scene *sc = f->scene;
    ry_log *log = f->env->log;
    f->nobjs = sc->nobjects;
    f->objs = calloc((size_t)(sc->nobjects ? sc->nobjects : 1), sizeof *f->objs);
    f->lights = calloc((size_t)(sc->nlights ? sc->nlights : 1), sizeof *f->lights);
    if (!f->objs || !f->lights)
        return ry_errf(err, RY_ENOMEM, "out of memory");
    for (int k = 0; k < sc->nlights; k++) {
        const ry_light *l = &sc->lights[k];
        ry_mat4 to_cam = ry_mat_mul(&l->light_to_world, &f->opt.world_to_camera);
        if (ry_shader_bind(ctx, &l->shader, RY_SHADER_LIGHT, &to_cam, shader_path, NULL,
                           &f->lights[k]))
            f->lights[k] = NULL;
    }
    ry_mat4 id = ry_mat_identity();
    ry_shader_ref dflt = {"defaultsurface", {0}, {NULL, 0}, {{{0}}}, 0};
    if (ry_shader_bind(ctx, &dflt, RY_SHADER_SURFACE, &id, NULL, NULL, &f->default_surface))
        return ry_errf(err, RY_EINTERNAL, "the default surface shader is missing");
    for (int k = 0; k < sc->nobjects; k++) {
        const ry_object *ob = &sc->objects[k];
        ry_robj *o = &f->objs[k];
        ry_err e;
        if (ry_robj_geometry(o, ob, &e) != 0) {
            ry_log_error(log, ob->loc.file, ob->loc.line, 0, "%s", e.msg);
            return ry_errf(err, RY_EINVAL, "%s:%d: %s", ob->loc.file ? ob->loc.file : "?",
                           ob->loc.line, e.msg);
        }
        const ry_attrs *a = &ob->attrs;
        o->to_camera = ry_mat_mul(&a->object_to_world, &f->opt.world_to_camera);
        if (ry_mat_invert(&o->to_camera, &o->from_camera) != 0)
            /* flattened (Scale 1 1 0 and the like): a primitive variable "N"
             * goes through unchanged, the one use of this matrix */
            o->from_camera = ry_mat_scale(1, 1, 1);
        o->flip_normals = (det3(&o->to_camera) < 0) != (a->reverse_orientation != 0);
        /* "shader" space: the transform at the Surface or Displacement
         * request (RenderMan's), the object's for a binding without one */
        ry_mat4 surf_space = a->surface.has_space
                                 ? ry_mat_mul(&a->surface.shader_to_world, &f->opt.world_to_camera)
                                 : o->to_camera;
        ry_mat4 disp_space = a->displacement.has_space
                                 ? ry_mat_mul(&a->displacement.shader_to_world,
                                              &f->opt.world_to_camera)
                                 : o->to_camera;
        ry_mat4 dspace = o->to_camera;
        if (a->displacement_bound_space) {
            ry_mat4 m;
            const char *sp = a->displacement_bound_space;
            if (!strcmp(sp, "shader"))
                dspace = disp_space;
            else if (!strcmp(sp, "object"))
                dspace = o->to_camera;
            else if (ry_shade_space(ctx, NULL, sp, &m) == 0)
                dspace = m;
            else
                object_warn_once(f, "dboundspace", k, "displacementbound coordinate system \"%s\" "
                                 "is not one this renderer knows; the bound is taken in object "
                                 "space", sp);
        }

        if (a->surface.name)
            ry_shader_bind(ctx, &a->surface, RY_SHADER_SURFACE, &surf_space, shader_path, ob,
                           &o->surface);
        if (a->displacement.name)
            ry_shader_bind(ctx, &a->displacement, RY_SHADER_DISPLACEMENT, &disp_space,
                           shader_path, ob, &o->displacement);
        const ry_shader_inst *bound[2] = {o->surface, o->displacement};
        ry_shader_warn_unused(ctx, ob, bound, 2);
        /* The bound only matters when something displaces: RIB exports set
         * it on everything. */
        o->dbound = o->displacement && a->displacement_bound > 0
                        ? a->displacement_bound * max_stretch(&dspace)
                        : 0;
        ry_shader_inst **ls = calloc((size_t)(a->nlights ? a->nlights : 1), sizeof *ls);
        if (!ls)
            return ry_errf(err, RY_ENOMEM, "out of memory");
        int nl = 0;
        for (int j = 0; j < a->nlights; j++)
            if (a->lights[j] >= 0 && a->lights[j] < sc->nlights && f->lights[a->lights[j]])
                ls[nl++] = f->lights[a->lights[j]];
        o->shade.attrs = a;
        o->shade.object_to_camera = o->to_camera;
        o->shade.lights = ls;
        o->shade.nlights = nl;
        const ry_shader_inst *surf = o->surface ? o->surface : f->default_surface;
        o->vars = RY_VAR_P | surf->cls->reads | surf->cls->writes;
        if (o->displacement)
            o->vars |= o->displacement->cls->reads | RY_VAR_N | RY_VAR_NG;
        for (int j = 0; j < nl; j++)
            o->vars |= ls[j]->cls->reads;
        for (int s = 0; s < f->fb.nslots; s++) {
            /* faceid, Oi and shader outputs are always there */
            static const uint32_t need[RY_AOV_SHADER + 1] = {
                [RY_AOV_N] = RY_VAR_N,       [RY_AOV_NG] = RY_VAR_NG,     [RY_AOV_P] = RY_VAR_P,
                [RY_AOV_U] = RY_VAR_UV,      [RY_AOV_V] = RY_VAR_UV,      [RY_AOV_S] = RY_VAR_ST,
                [RY_AOV_T] = RY_VAR_ST,      [RY_AOV_CS] = RY_VAR_CS,     [RY_AOV_OS] = RY_VAR_OS,
                [RY_AOV_DPDU] = RY_VAR_DPDU, [RY_AOV_DPDV] = RY_VAR_DPDV, [RY_AOV_ST] = RY_VAR_ST,
            };
            o->vars |= need[f->fb.slot[s].source];
        }
    }
    /* --strict: a shader that could not be bound (or a texture its init
     * opened) stops the frame before it renders */
    if (ctx->err.code)
        return ry_errf(err, ctx->err.code, "%s", ctx->err.msg);
    return 0;
}

static int setup_roots(frame *f, ry_err *err)
{
    long n = 0;
    for (int k = 0; k < f->nobjs; k++)
        n += f->objs[k].nfaces;
    if (n > (1L << 26))
        return ry_errf(err, RY_EINVAL, "%ld faces is more than this renderer takes", n);
    f->roots = calloc((size_t)(n ? n : 1), sizeof *f->roots);
    f->rootb = calloc((size_t)(n ? n : 1), sizeof *f->rootb);
    f->rootn = malloc((size_t)(n ? n : 1) * sizeof *f->rootn);
    for (long r = 0; f->rootn && r < n; r++)
        atomic_init(&f->rootn[r], NULL);
    int nb = f->nbx * f->nby;
    f->nbroots = calloc((size_t)nb, sizeof *f->nbroots);
    f->broots = calloc((size_t)nb, sizeof *f->broots);
    int *cap = calloc((size_t)nb, sizeof *cap);
    if (!f->roots || !f->rootb || !f->rootn || !f->nbroots || !f->broots || !cap) {
        free(cap);
        return ry_errf(err, RY_ENOMEM, "out of memory for %ld primitives", n);
    }
    f->root_of = calloc((size_t)(f->nobjs ? f->nobjs : 1), sizeof *f->root_of);
    if (!f->root_of) {
        free(cap);
        return ry_errf(err, RY_ENOMEM, "out of memory for %ld primitives", n);
    }
    for (int k = 0; k < f->nobjs; k++) {
        f->root_of[k] = malloc((size_t)(f->objs[k].nfaces ? f->objs[k].nfaces : 1) * sizeof(int));
        if (!f->root_of[k]) {
            free(cap);
            return ry_errf(err, RY_ENOMEM, "out of memory for %ld primitives", n);
        }
        for (int face = 0; face < f->objs[k].nfaces; face++)
            f->root_of[k][face] = -1;
    }
    int r = 0;
    for (int k = 0; k < f->nobjs; k++) {
        const ry_robj *o = &f->objs[k];
        /* no rays here: an object the camera does not see is seen by nothing */
        for (int face = 0; face < o->nfaces && !o->obj->attrs.camera_hidden; face++) {
            if (o->osd && ry_osd_ptex_is_hole(o->osd, ry_robj_ptex(o, face)))
                continue;
            ry_prim p = {k, face, 0, 1, 0, 1, 0, 0};
            ry_rbound b;
            if (ry_prim_bound(o, &p, &f->cam, (float)f->margin + 1, &b) != 0 || b.culled)
                continue;
            f->roots[r] = p;
            f->rootb[r] = b;
            f->root_of[k][face] = r;
            int rg[4];
            bucket_range(f, &b, rg);
            for (int by = rg[2]; by <= rg[3]; by++)
                for (int bx = rg[0]; bx <= rg[1]; bx++) {
                    int bi = by * f->nbx + bx;
                    if (f->nbroots[bi] == cap[bi]) {
                        int nc = cap[bi] ? 2 * cap[bi] : 8;
                        int *nl = realloc(f->broots[bi], (size_t)nc * sizeof *nl);
                        if (!nl) {
                            free(cap);
                            return ry_errf(err, RY_ENOMEM, "out of memory for bucket lists");
                        }
                        f->broots[bi] = nl;
                        cap[bi] = nc;
                    }
                    f->broots[bi][f->nbroots[bi]++] = r;
                }
            r++;
        }
    }
    free(cap);
    f->nroots = r;
    return 0;
}

static void frame_release(frame *f)
{
    if (f->table)
        for (size_t k = 0; k <= f->tmask; k++)
            for (gnode *n = f->table[k]; n; n = n->next)
                node_free(f, n);
    ry_slabs_free(f->nodes);
    for (int k = 0; k < NLOCKS; k++)
        pthread_mutex_destroy(&f->locks[k].mu);
    pthread_mutex_destroy(&f->err_mu);
    if (f->broots) {
        for (int b = 0; b < f->nbx * f->nby; b++)
            free(f->broots[b]);
        free(f->broots);
    }
    free(f->nbroots);
    if (f->root_of) {
        for (int k = 0; k < f->nobjs; k++)
            free(f->root_of[k]);
        free(f->root_of);
    }
    free(f->roots);
    free(f->rootb);
    free(f->rootn);
    if (f->objs) {
        for (int k = 0; k < f->nobjs; k++) {
            ry_robj_release(&f->objs[k]);
            ry_shader_inst_free(f->objs[k].surface);
            ry_shader_inst_free(f->objs[k].displacement);
            free((void *)f->objs[k].shade.lights);
        }
        free(f->objs);
    }
    if (f->lights) {
        for (int k = 0; k < f->scene->nlights; k++)
            ry_shader_inst_free(f->lights[k]);
        free(f->lights);
    }
    ry_shader_inst_free(f->default_surface);
    ry_framebuf_free(&f->fb);
}

static int ncores(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1 : n > 256 ? 256 : (int)n;
}

int ry_render_frame(const ry_scene *scene, const ry_render_opts *ro, const ry_render_env *env,
                    ry_stats *stats, ry_err *err)
{
    static const ry_render_opts no_opts;
    if (!ro)
        ro = &no_opts;
    memset(stats, 0, sizeof *stats);
    double t_start = ry_now();
    frame *f = calloc(1, sizeof *f);
    if (!f)
        return ry_errf(err, RY_ENOMEM, "out of memory");
    for (int k = 0; k < NLOCKS; k++)
        pthread_mutex_init(&f->locks[k].mu, NULL);
    pthread_mutex_init(&f->err_mu, NULL);
    f->scene = scene;
    f->ro = ro;
    f->env = env;
    f->opt = scene->opt;
    if (ro->xres > 0 && ro->yres > 0) {
        f->opt.xres = ro->xres;
        f->opt.yres = ro->yres;
    }
    if (ro->crop_set)
        memcpy(f->opt.crop, ro->crop, sizeof f->opt.crop);
    if (ro->samples > 0)
        f->opt.xsamples = f->opt.ysamples = ro->samples;
    if (ro->bucket_w > 0)
        f->opt.bucket_w = ro->bucket_w;
    if (ro->bucket_h > 0)
        f->opt.bucket_h = ro->bucket_h;
    f->shading_rate_override = ro->shading_rate;
    int rc = ry_camera_setup(&f->cam, &f->opt, err);
    if (rc)
        goto done;
    f->pf = ry_pixfilter_parse(f->opt.pixel_filter);
    if (f->pf == RY_PF_UNKNOWN) {
        ry_log_warn(env->log, NULL, 0, 0, "unknown PixelFilter \"%s\"; using gaussian 2 2",
                    f->opt.pixel_filter);
        f->pf = RY_PF_GAUSSIAN;
        f->opt.filter_width[0] = f->opt.filter_width[1] = 2;
    }
    f->fw = f->opt.filter_width[0] > 0 ? f->opt.filter_width[0] : 1;
    f->fh = f->opt.filter_width[1] > 0 ? f->opt.filter_width[1] : 1;
    f->margin = (int)ceilf(0.5f * fmaxf(f->fw, f->fh));
    f->bw = f->opt.bucket_w >= 1 && f->opt.bucket_w <= 1024 ? f->opt.bucket_w : 16;
    f->bh = f->opt.bucket_h >= 1 && f->opt.bucket_h <= 1024 ? f->opt.bucket_h : 16;
    f->nbx = (f->cam.x1 - f->cam.x0 + f->bw - 1) / f->bw;
    f->nby = (f->cam.y1 - f->cam.y0 + f->bh - 1) / f->bh;
    if ((rc = ry_framebuf_init(&f->fb, &f->cam, &f->opt, f->bw, f->bh, err)))
        goto done;
    f->hcfg.xs = f->opt.xsamples > 0 ? f->opt.xsamples : 1;
    f->hcfg.ys = f->opt.ysamples > 0 ? f->opt.ysamples : 1;
    if (f->hcfg.xs > 64 || f->hcfg.ys > 64) {
        rc = ry_errf(err, RY_EINVAL, "PixelSamples %d %d is more than 64 per axis", f->hcfg.xs,
                     f->hcfg.ys);
        goto done;
    }
    /* a bucket's samples, margin included (a bucket larger than the image
     * is only as large as the image) */
    int ebw = f->bw < f->cam.x1 - f->cam.x0 ? f->bw : f->cam.x1 - f->cam.x0;
    int ebh = f->bh < f->cam.y1 - f->cam.y0 ? f->bh : f->cam.y1 - f->cam.y0;
    int64_t region = (int64_t)(ebw + 2 * f->margin) * (ebh + 2 * f->margin) * f->hcfg.xs *
                     f->hcfg.ys;
    if (region > RY_MAX_REGION_SAMPLES) {
        rc = ry_errf(err, RY_EINVAL, "a %dx%d bucket with its %d-pixel filter margin and %dx%d "
                     "samples a pixel holds %lld samples, more than %d: use a smaller bucket "
                     "(--bucket, Option \"limits\" \"bucketsize\") or fewer samples",
                     ebw, ebh, f->margin, f->hcfg.xs, f->hcfg.ys, (long long)region,
                     RY_MAX_REGION_SAMPLES);
        goto done;
    }
    f->hcfg.jitter = f->opt.jitter && !ro->no_jitter;
    f->hcfg.frame = f->opt.frame;
    f->hcfg.othreshold = fminf(f->opt.othreshold[0], fminf(f->opt.othreshold[1], f->opt.othreshold[2]));
    f->hcfg.depthfilter = f->opt.depthfilter;
    f->hcfg.naov = f->fb.naov;
    f->hcfg.aov_flat = f->fb.nearest;
    f->hcfg.filter = f->pf;
    f->hcfg.xwidth = f->fw;
    f->hcfg.ywidth = f->fh;

    f->sframe.scene = scene;
    f->sframe.world_to_camera = f->opt.world_to_camera;
    ry_mat_invert(&f->opt.world_to_camera, &f->sframe.camera_to_world);
    f->sframe.textures = env->textures;
    char *tpath = join_path(ro->texture_path, f->opt.texture_path);
    /* after the command line's and the scene's, the shaders this build
     * makes (shaders/examples: the legacy Ptex scenes' ptextest, stripes) */
    char *upath = join_path(ro->shader_path, f->opt.shader_path);
    char *spath = upath ? join_path(upath, RY_SHADER_DIR) : NULL;
    free(upath);
    f->sframe.texture_path = tpath;
    f->sframe.log = env->log;
    f->sframe.shaders = env->shaders;
    f->sframe.strict = ro->strict;
    ry_shade_ctx setup_ctx;
    ry_shade_ctx_init(&setup_ctx, &f->sframe);
    rc = setup_objects(f, &setup_ctx, spath, err);
    ry_shade_ctx_release(&setup_ctx);
    /* OpenImageIO, when a display needs it, loads while the frame renders.
     * Only now: its loading holds the dynamic loader's lock for a few tenths
     * of a second, which the shaders' dlopen above would otherwise have
     * waited for. */
    if (!rc)
        rc = ry_framebuf_check_displays(&f->fb, &f->opt, ro->output, env->log, err);
    if (!rc && ry_framebuf_needs_image_library(&f->opt, ro->output))
        ry_img_preload();
    size_t tsize = 1u << 18; /* nodes stay for the frame */
    f->nodes = ry_slabs_new((size_t)8 << 20);
    f->table = f->nodes ? ry_slabs_alloc(f->nodes, tsize * sizeof *f->table) : NULL;
    f->tmask = tsize - 1;
    if (!rc && !f->table)
        rc = ry_errf(err, RY_ENOMEM, "out of memory");
    if (!rc)
        rc = setup_roots(f, err);
    stats->t[RY_T_SETUP] = ry_now() - t_start;
    stats->prims = f->nroots;
    if (!rc) {
        int nt = ro->threads > 0 ? ro->threads : ncores();
        int nb = f->nbx * f->nby;
        if (nt > nb)
            nt = nb;
        stats->threads = nt;
        f->nthreads = nt;
        worker *ws = aligned_alloc(_Alignof(worker), (size_t)nt * sizeof *ws);
        if (ws)
            memset(ws, 0, (size_t)nt * sizeof *ws);
        pthread_t *th = calloc((size_t)nt, sizeof *th);
        if (!ws || !th)
            rc = ry_errf(err, RY_ENOMEM, "out of memory");
        ry_progress_init(&f->progress, ro->progress, nb, stderr);
        int started = 0;
        for (int k = 0; !rc && k < nt; k++)
            if (worker_init(f, &ws[k]))
                rc = ry_errf(err, RY_ENOMEM, "out of memory for worker %d", k);
        for (int k = 1; !rc && k < nt; k++) {
            if (pthread_create(&th[k], NULL, worker_main, &ws[k]) != 0)
                break;
            started = k;
        }
        if (!rc)
            worker_main(&ws[0]);
        for (int k = 1; k <= started; k++)
            pthread_join(th[k], NULL);
        if (!rc)
            ry_progress_finish(&f->progress);
        ry_progress_destroy(&f->progress);
        for (int k = 0; ws && k < nt; k++) {
            ws[k].st.texture_lookups += ws[k].ctx.texture_lookups;
            ry_stats_add(stats, &ws[k].st);
            worker_release(&ws[k]);
        }
        free(ws);
        free(th);
        if (!rc && atomic_load(&f->failed)) {
            rc = f->first_err.code ? f->first_err.code : RY_EINTERNAL;
            if (err)
                *err = f->first_err;
        }
        /* a Display of a variable nothing wrote is black: a misspelt mode,
         * or a shader that does not output it */
        for (int k = 0; !rc && k < f->fb.nslots; k++)
            if (f->fb.slot[k].source == RY_AOV_SHADER && !atomic_load(&f->aov_written[k])) {
                const ry_srcloc *at = NULL; /* the Display that asked for it */
                for (int d = 0; !at && d < f->opt.ndisplays; d++)
                    if (f->opt.displays[d].mode &&
                        ry_framebuf_mode_has(f->opt.displays[d].mode, f->fb.slot[k].name))
                        at = &f->opt.displays[d].loc;
                ry_log_warn(env->log, at ? at->file : NULL, at ? at->line : 0, 0,
                            "Display mode \"%s\": no shader wrote it in frame %d, so its "
                            "channels are 0 (not a variable this renderer knows, or an output "
                            "the shaders do not have)", f->fb.slot[k].name, f->opt.frame);
            }
    }
    stats->peak_grid_bytes = atomic_load(&f->peak_bytes);
    if (!rc) {
        double t0 = ry_now();
        stats->t[RY_T_TOTAL] = t0 - t_start;
        char sbuf[8][64];
        snprintf(sbuf[0], 64, "%.3f", stats->t[RY_T_TOTAL]);
        snprintf(sbuf[1], 64, "%ld", stats->micropolygons);
        snprintf(sbuf[2], 64, "%ld", stats->grids);
        snprintf(sbuf[3], 64, "%d", stats->threads);
        snprintf(sbuf[4], 64, "%d %d", f->hcfg.xs, f->hcfg.ys);
        snprintf(sbuf[5], 64, "%s %g %g", ry_pixfilter_name(f->pf), f->fw, f->fh);
        ry_img_meta meta[] = {
            {"Software", "reyes (REYES micropolygon renderer with Ptex)"},
            {"reyes:render_seconds", sbuf[0]}, {"reyes:micropolygons", sbuf[1]},
            {"reyes:grids", sbuf[2]}, {"reyes:threads", sbuf[3]},
            {"reyes:pixel_samples", sbuf[4]}, {"reyes:pixel_filter", sbuf[5]},
        };
        rc = ry_framebuf_write(&f->fb, &f->opt, ro->output, meta, (int)(sizeof meta / sizeof *meta),
                               stats->threads, env->log, err);
        stats->t[RY_T_OUTPUT] = ry_now() - t0;
    }
    stats->t[RY_T_TOTAL] = ry_now() - t_start;
    free(tpath);
    free(spath);
done:
    frame_release(f);
    free(f);
    ry_img_preload_settle(); /* a failed frame may be the process's last act */
    return rc;
}
