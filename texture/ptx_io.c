/* ptx_io.c: reading files under an open-file limit, and zlib.
 *
 * Each texture has its own I/O mutex; reads use pread at absolute offsets.
 * Open descriptors are kept in a most-recently-used list in the cache.
 * When opening one more would pass the limit, the least recently used
 * descriptor whose texture is not reading right now (its I/O mutex can be
 * taken without waiting) is closed; the texture reopens it on its next
 * read and checks that the file still has the size it had.
 * Lock order: texture I/O mutex, then cache mutex. */
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "ptx_int.h"

int ptxi_err(ptx_err *e, int code, const char *fmt, ...)
{
    if (e) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->msg, sizeof e->msg, fmt, ap);
        va_end(ap);
        e->code = code;
    }
    return code;
}

/* --- open-file list (cache mutex held) ------------------------------------- */

static void lru_unlink(ptx_cache *c, ptx_texture *t)
{
    if (t->fd_prev)
        t->fd_prev->fd_next = t->fd_next;
    else if (c->fd_lru == t)
        c->fd_lru = t->fd_next;
    if (t->fd_next)
        t->fd_next->fd_prev = t->fd_prev;
    t->fd_prev = t->fd_next = NULL;
}

static void lru_front(ptx_cache *c, ptx_texture *t)
{
    if (c->fd_lru == t)
        return;
    lru_unlink(c, t);
    t->fd_next = c->fd_lru;
    if (c->fd_lru)
        c->fd_lru->fd_prev = t;
    c->fd_lru = t;
}

void ptxi_close_fd(ptx_cache *c, ptx_texture *t)
{
    if (t->fd >= 0) {
        close(t->fd);
        t->fd = -1;
        c->nopen--;
        atomic_fetch_add(&c->files_closed, 1);
    }
    lru_unlink(c, t);
}

/* Makes room for one more descriptor, never touching `self`. */
static void make_room(ptx_cache *c, ptx_texture *self)
{
    int limit = c->opts.max_open_files > 0 ? c->opts.max_open_files : 100;
    if (c->nopen < limit)
        return;
    ptx_texture *last = c->fd_lru;
    while (last && last->fd_next)
        last = last->fd_next;
    for (ptx_texture *t = last; t && c->nopen >= limit;) {
        ptx_texture *prev = t->fd_prev;
        if (t != self && t->fd >= 0 && pthread_mutex_trylock(&t->io_mu) == 0) {
            ptxi_close_fd(c, t);
            pthread_mutex_unlock(&t->io_mu);
        }
        t = prev;
    }
}

void ptxi_add_fd(ptx_cache *c, ptx_texture *t, int fd)
{
    pthread_mutex_lock(&c->mu);
    make_room(c, t);
    t->fd = fd;
    c->nopen++;
    lru_front(c, t);
    pthread_mutex_unlock(&c->mu);
}

static int ensure_open(ptx_texture *t, ptx_err *err)
{
    ptx_cache *c = t->cache;
    if (t->fd >= 0) {
        pthread_mutex_lock(&c->mu);
        lru_front(c, t);
        pthread_mutex_unlock(&c->mu);
        return 0;
    }
    pthread_mutex_lock(&c->mu);
    make_room(c, t);
    pthread_mutex_unlock(&c->mu);
    int fd = open(t->path, O_RDONLY | O_CLOEXEC | O_NONBLOCK); /* as ptxi_open */
    if (fd < 0)
        return ptxi_err(err, PTX_EIO, "%s: cannot reopen: %s", t->path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || (uint64_t)st.st_size != t->filesize) {
        close(fd);
        return ptxi_err(err, PTX_EIO, "%s: the file changed size since it was opened", t->path);
    }
    pthread_mutex_lock(&c->mu);
    t->fd = fd;
    c->nopen++;
    lru_front(c, t);
    pthread_mutex_unlock(&c->mu);
    atomic_fetch_add(&c->files_reopened, 1);
    return 0;
}

int ptxi_pread(ptx_texture *t, uint64_t pos, void *buf, size_t len, ptx_err *err)
{
    if (pos > t->filesize || len > t->filesize - pos)
        return ptxi_err(err, PTX_EFORMAT, "%s: a block at offset %llu (+%zu bytes) lies past the "
                        "end of the file (%llu bytes)", t->path, (unsigned long long)pos, len,
                        (unsigned long long)t->filesize);
    int rc = ensure_open(t, err);
    if (rc)
        return rc;
    size_t done = 0;
    while (done < len) {
        ssize_t n = pread(t->fd, (char *)buf + done, len - done, (off_t)(pos + done));
        atomic_fetch_add(&t->cache->read_calls, 1);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return ptxi_err(err, PTX_EIO, "%s: read failed at offset %llu: %s", t->path,
                            (unsigned long long)(pos + done), n < 0 ? strerror(errno) : "end of file");
        done += (size_t)n;
    }
    atomic_fetch_add(&t->cache->bytes_read, len);
    return 0;
}

/* --- zlib ------------------------------------------------------------------------------ */

int ptxi_inflate(const void *in, size_t inlen, void *out, size_t outlen, size_t *got)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    *got = 0;
    if (inflateInit(&zs) != Z_OK)
        return -1;
    zs.next_in = (Bytef *)in;
    zs.avail_in = (uInt)inlen;
    zs.next_out = out;
    zs.avail_out = (uInt)outlen;
    int rc = inflate(&zs, Z_FINISH);
    *got = outlen - zs.avail_out;
    inflateEnd(&zs);
    if (rc == Z_STREAM_END)
        return *got == outlen ? 0 : -2;
    /* the output is full but the stream goes on: the block holds more */
    return (rc == Z_BUF_ERROR || rc == Z_OK) && zs.avail_out == 0 && zs.avail_in > 0 ? -3 : -1;
}

int ptxi_read_zip(ptx_texture *t, uint64_t pos, uint32_t zipsize, void *out, size_t memsize,
                  ptx_err *err)
{
    if (memsize == 0)
        return 0;
    if (zipsize == 0 || memsize > (size_t)zipsize * PTXI_ZLIB_RATIO + 64)
        return ptxi_err(err, PTX_EFORMAT, "%s: a %u-byte compressed block at offset %llu cannot "
                        "hold %zu bytes", t->path, zipsize, (unsigned long long)pos, memsize);
    /* before allocating zipsize bytes: a size read from the file may be absurd */
    if (pos > t->filesize || zipsize > t->filesize - pos)
        return ptxi_err(err, PTX_EFORMAT, "%s: a %u-byte compressed block at offset %llu lies past "
                        "the end of the file (%llu bytes)", t->path, zipsize,
                        (unsigned long long)pos, (unsigned long long)t->filesize);
    void *zip = malloc(zipsize);
    if (!zip)
        return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", t->path);
    int rc = ptxi_pread(t, pos, zip, zipsize, err);
    if (!rc) {
        /* which of the three it is tells damaged data from sizes that do
         * not match (a face count or resolution changed in the header) */
        size_t got;
        int z = ptxi_inflate(zip, zipsize, out, memsize, &got);
        if (z == -2)
            rc = ptxi_err(err, PTX_EFORMAT, "%s: the compressed block at offset %llu inflates to "
                          "%zu bytes where the header's sizes need %zu", t->path,
                          (unsigned long long)pos, got, memsize);
        else if (z == -3)
            rc = ptxi_err(err, PTX_EFORMAT, "%s: the compressed block at offset %llu holds more "
                          "than the %zu bytes the header's sizes give it", t->path,
                          (unsigned long long)pos, memsize);
        else if (z != 0)
            rc = ptxi_err(err, PTX_EFORMAT, "%s: damaged compressed block at offset %llu", t->path,
                          (unsigned long long)pos);
        else
            atomic_fetch_add(&t->cache->blocks_inflated, 1);
    }
    free(zip);
    return rc;
}

uint8_t *ptxi_deflate(const void *in, size_t inlen, int level, size_t *outlen)
{
    uLongf n = compressBound((uLong)inlen);
    uint8_t *out = malloc(n ? n : 1);
    if (!out)
        return NULL;
    if (compress2(out, &n, in, (uLong)inlen, level) != Z_OK) {
        free(out);
        return NULL;
    }
    *outlen = n;
    return out;
}
