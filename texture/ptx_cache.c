/* ptx_cache.c: the shared texture cache (see ptx_int.h for the memory model).
 *
 * One mutex guards the list of textures, the CLOCK ring of resident face
 * data, the retired list, the reader registry and the open-file list.  It
 * is taken on misses, never on hits: a hit is a walk of the face's entry
 * list plus, at most, setting the entry's referenced bit.  Texture opens
 * are serialised by their own mutex so a slow open does not block misses
 * on other textures. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ptx_int.h"

static pthread_mutex_t *open_mu(ptx_cache *c);

typedef struct cache_box {
    ptx_cache c;
    pthread_mutex_t open_mu;
} cache_box;

static pthread_mutex_t *open_mu(ptx_cache *c) { return &((cache_box *)c)->open_mu; }

int ptx_cache_new(const ptx_cache_opts *opts, ptx_cache **out, ptx_err *err)
{
    cache_box *b = calloc(1, sizeof *b);
    if (!b)
        return ptxi_err(err, PTX_ENOMEM, "out of memory for a texture cache");
    ptx_cache *c = &b->c;
    if (opts) {
        size_t n = opts->size && opts->size < sizeof c->opts ? opts->size : sizeof c->opts;
        memcpy(&c->opts, opts, n);
    }
    c->opts.size = sizeof c->opts;
    if (c->opts.max_bytes == 0)
        c->opts.max_bytes = (size_t)256 << 20;
    if (c->opts.max_open_files <= 0)
        c->opts.max_open_files = 100;
    if (opts && opts->search_path) {
        c->search_path = strdup(opts->search_path);
        if (!c->search_path) {
            free(b);
            return ptxi_err(err, PTX_ENOMEM, "out of memory");
        }
    }
    c->opts.search_path = c->search_path;
    pthread_mutex_init(&c->mu, NULL);
    pthread_mutex_init(&b->open_mu, NULL);
    *out = c;
    return 0;
}

void ptx_cache_free(ptx_cache *c)
{
    if (!c)
        return;
    for (ptx_texture *t = c->textures, *n; t; t = n) {
        n = t->next;
        if (t->fd >= 0)
            close(t->fd);
        ptxi_texture_free(t);
    }
    for (ptxi_fdata *r = c->retired, *n; r; r = n) {
        n = r->retired_next;
        ptxi_fd_free(r);
    }
    for (ptxi_reader *r = c->readers, *n; r; r = n) {
        n = r->next;
        free(r);
    }
    free(c->search_path);
    pthread_mutex_destroy(&c->mu);
    pthread_mutex_destroy(open_mu(c));
    free((cache_box *)c);
}

void ptxi_warn(ptx_cache *c, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (c->opts.warn)
        c->opts.warn(c->opts.warn_ud, msg);
    else
        fprintf(stderr, "ptex: warning: %s\n", msg);
}

/* --- readers ------------------------------------------------------------------ */

ptxi_reader *ptxi_reader_join(ptx_cache *c)
{
    ptxi_reader *r = calloc(1, sizeof *r);
    if (!r)
        return NULL;
    pthread_mutex_lock(&c->mu);
    atomic_store(&r->epoch, atomic_load(&c->epoch));
    r->next = c->readers;
    c->readers = r;
    pthread_mutex_unlock(&c->mu);
    return r;
}

static void reclaim(ptx_cache *c);

void ptxi_reader_leave(ptx_cache *c, ptxi_reader *r)
{
    if (!r)
        return;
    pthread_mutex_lock(&c->mu);
    for (ptxi_reader **pp = &c->readers; *pp; pp = &(*pp)->next)
        if (*pp == r) {
            *pp = r->next;
            break;
        }
    c->gone_hits += atomic_load(&r->hits);
    c->gone_misses += atomic_load(&r->misses);
    reclaim(c);
    pthread_mutex_unlock(&c->mu);
    free(r);
}

/* Frees retired entries that no reader can still be looking at. */
static void reclaim(ptx_cache *c)
{
    uint64_t min = UINT64_MAX;
    for (ptxi_reader *r = c->readers; r; r = r->next) {
        uint64_t e = atomic_load_explicit(&r->epoch, memory_order_acquire);
        if (e < min)
            min = e;
    }
    ptxi_fdata **pp = &c->retired;
    while (*pp) {
        ptxi_fdata *fd = *pp;
        if (fd->retired_at < min) {
            *pp = fd->retired_next;
            ptxi_fd_free(fd);
        } else {
            pp = &fd->retired_next;
        }
    }
}

/* --- resident entries ------------------------------------------------------------ */

static void ring_insert(ptx_cache *c, ptxi_fdata *fd)
{
    if (!c->ring) {
        fd->rprev = fd->rnext = fd;
        c->ring = fd;
        return;
    }
    /* just behind the hand: visited last */
    ptxi_fdata *h = c->ring;
    fd->rnext = h;
    fd->rprev = h->rprev;
    h->rprev->rnext = fd;
    h->rprev = fd;
}

static void ring_remove(ptx_cache *c, ptxi_fdata *fd)
{
    if (fd->rnext == fd) {
        c->ring = NULL;
    } else {
        fd->rprev->rnext = fd->rnext;
        fd->rnext->rprev = fd->rprev;
        if (c->ring == fd)
            c->ring = fd->rnext;
    }
    fd->rprev = fd->rnext = NULL;
}

static void unlink_entry(ptxi_fdata *fd)
{
    _Atomic(ptxi_fdata *) *nat = &fd->tex->native[fd->faceid];
    if (atomic_load(nat) == fd)
        atomic_store_explicit(nat, NULL, memory_order_release);
    ptxi_fslots *sl = atomic_load(&fd->tex->facedata[fd->faceid]);
    if (!sl)
        return;
    _Atomic(ptxi_fdata *) *slot = &sl->slot[ptxi_slot_of(sl, fd->ulog2, fd->vlog2)];
    if (atomic_load(slot) == fd)
        atomic_store_explicit(slot, NULL, memory_order_release);
}

/* The face's slot table, made on first use (cache mutex held). */
static ptxi_fslots *slots_of(ptx_texture *t, int faceid)
{
    ptxi_fslots *sl = atomic_load(&t->facedata[faceid]);
    if (sl)
        return sl;
    const ptx_faceinfo *fi = &t->faces[faceid];
    int nu = fi->ulog2 + 1, nv = fi->vlog2 + 1;
    sl = calloc(1, sizeof *sl + ((size_t)nu * nv + 2) * sizeof sl->slot[0]);
    if (!sl)
        return NULL;
    sl->nu = nu;
    sl->nv = nv;
    atomic_store_explicit(&t->facedata[faceid], sl, memory_order_release);
    return sl;
}

/* CLOCK: evict until within the limit, sparing `keep`. */
static void evict(ptx_cache *c, const ptxi_fdata *keep)
{
    int evicted = 0;
    size_t guard = 0;
    while (c->resident > c->opts.max_bytes && c->ring && guard++ < (1u << 26)) {
        ptxi_fdata *h = c->ring;
        if (h == keep) {
            if (h->rnext == h)
                break;
            c->ring = h->rnext;
            continue;
        }
        if (atomic_load_explicit(&h->referenced, memory_order_relaxed)) {
            atomic_store_explicit(&h->referenced, 0, memory_order_relaxed);
            c->ring = h->rnext;
            continue;
        }
        ring_remove(c, h);
        unlink_entry(h);
        c->resident -= h->bytes;
        h->retired_at = atomic_load(&c->epoch);
        h->retired_next = c->retired;
        c->retired = h;
        atomic_fetch_add(&c->evictions, 1);
        evicted = 1;
    }
    if (evicted)
        atomic_fetch_add_explicit(&c->epoch, 1, memory_order_release);
}

const ptxi_fdata *ptxi_cache_insert(ptx_texture *t, int faceid, ptxi_fdata *fd)
{
    ptx_cache *c = t->cache;
    pthread_mutex_lock(&c->mu);
    ptxi_fslots *sl = slots_of(t, faceid);
    if (!sl) {
        /* no memory for the table: hand the entry over unshared; it is
         * never freed, which is the lesser evil at that point */
        pthread_mutex_unlock(&c->mu);
        return fd;
    }
    _Atomic(ptxi_fdata *) *slot = &sl->slot[ptxi_slot_of(sl, fd->ulog2, fd->vlog2)];
    ptxi_fdata *e = atomic_load(slot);
    if (e) {
        pthread_mutex_unlock(&c->mu);
        ptxi_fd_free(fd); /* another thread loaded it first */
        return e;
    }
    fd->tex = t;
    fd->faceid = faceid;
    atomic_store_explicit(&fd->referenced, 1, memory_order_relaxed);
    atomic_store_explicit(slot, fd, memory_order_release);
    const ptx_faceinfo *fi = &t->faces[faceid];
    if (fd->ulog2 == fi->ulog2 && fd->vlog2 == fi->vlog2 && !(fi->flags & PTX_FACE_CONSTANT))
        atomic_store_explicit(&t->native[faceid], fd, memory_order_release);
    ring_insert(c, fd);
    c->resident += fd->bytes;
    if (c->resident > c->peak)
        c->peak = c->resident;
    evict(c, fd);
    reclaim(c);
    pthread_mutex_unlock(&c->mu);
    return fd;
}

void ptx_cache_stats_get(ptx_cache *c, ptx_cache_stats *s)
{
    memset(s, 0, sizeof *s);
    pthread_mutex_lock(&c->mu);
    s->hits = c->gone_hits;
    s->misses = c->gone_misses;
    for (ptxi_reader *r = c->readers; r; r = r->next) {
        s->hits += atomic_load_explicit(&r->hits, memory_order_relaxed);
        s->misses += atomic_load_explicit(&r->misses, memory_order_relaxed);
    }
    s->resident_bytes = c->resident;
    s->peak_bytes = c->peak;
    s->open_files = (uint64_t)c->nopen;
    pthread_mutex_unlock(&c->mu);
    s->files_opened = atomic_load(&c->files_opened);
    s->files_reopened = atomic_load(&c->files_reopened);
    s->files_closed = atomic_load(&c->files_closed);
    s->read_calls = atomic_load(&c->read_calls);
    s->bytes_read = atomic_load(&c->bytes_read);
    s->blocks_inflated = atomic_load(&c->blocks_inflated);
    s->evictions = atomic_load(&c->evictions);
}

/* --- textures ------------------------------------------------------------------- */

static int is_file(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* The path to open: as given if it exists or is absolute, else the first
 * search-path directory that has it. */
static char *resolve(ptx_cache *c, const char *path)
{
    if (path[0] == '/' || is_file(path) || !c->search_path)
        return strdup(path);
    for (const char *d = c->search_path; *d;) {
        const char *e = strchr(d, ':');
        size_t n = e ? (size_t)(e - d) : strlen(d);
        if (n) {
            char *p = malloc(n + strlen(path) + 2);
            if (!p)
                return NULL;
            memcpy(p, d, n);
            p[n] = '/';
            strcpy(p + n + 1, path);
            if (is_file(p))
                return p;
            free(p);
        }
        if (!e)
            break;
        d = e + 1;
    }
    return strdup(path);
}

static ptx_texture *find_texture(ptx_cache *c, const char *path)
{
    for (ptx_texture *t = c->textures; t; t = t->next)
        if (!strcmp(t->path, path))
            return t;
    return NULL;
}

int ptx_cache_get(ptx_cache *c, const char *path, ptx_texture **out, ptx_err *err)
{
    *out = NULL;
    if (!path || !*path)
        return ptxi_err(err, PTX_EINVAL, "empty texture file name");
    char *rp = resolve(c, path);
    if (!rp)
        return ptxi_err(err, PTX_ENOMEM, "out of memory");
    pthread_mutex_lock(open_mu(c));
    pthread_mutex_lock(&c->mu);
    ptx_texture *t = find_texture(c, rp);
    pthread_mutex_unlock(&c->mu);
    if (!t) {
        t = calloc(1, sizeof *t);
        if (!t) {
            pthread_mutex_unlock(open_mu(c));
            free(rp);
            return ptxi_err(err, PTX_ENOMEM, "out of memory");
        }
        t->path = rp;
        rp = NULL;
        if (ptxi_open(c, t, &t->fail) != 0) {
            t->failed = 1;
            /* keep the texture as a remembered failure, without its tables */
            pthread_mutex_lock(&c->mu);
            ptxi_close_fd(c, t);
            pthread_mutex_unlock(&c->mu);
        }
        pthread_mutex_lock(&c->mu);
        t->next = c->textures;
        c->textures = t;
        pthread_mutex_unlock(&c->mu);
    }
    pthread_mutex_unlock(open_mu(c));
    free(rp);
    if (t->failed) {
        if (err)
            *err = t->fail;
        return t->fail.code ? t->fail.code : PTX_EFORMAT;
    }
    atomic_fetch_add(&t->refs, 1);
    *out = t;
    return 0;
}

void ptx_texture_release(ptx_texture *t)
{
    if (t)
        atomic_fetch_sub(&t->refs, 1);
}
