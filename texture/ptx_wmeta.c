/* ptx_wmeta.c: the writer's metadata (format section 13): one entry per
 * key, kept where the key first appeared, and its encoding into the small
 * block, the barrier and the large-metadata section.  Edit records reuse
 * the small-record format for all their items (section 14). */
#include <stdlib.h>
#include <string.h>

#include "ptx_int.h"
#include "ptx_wint.h"

#define META_SMALL_MAX 1024              /* larger values go to large metadata (13.1) */
#define MAX_META_BYTES ((uint32_t)1 << 30)

static const int meta_esize[] = {1, 1, 2, 4, 4, 8};

static int nomem(ptx_writer *w, ptx_err *err)
{
    return ptxi_err(err, PTX_ENOMEM, "%s: out of memory", w->path);
}

int ptx_writer_meta(ptx_writer *w, const char *key, ptx_metatype type, const void *data, int count,
                    ptx_err *err)
{
    if (!w)
        return ptxi_err(err, PTX_EINVAL, "ptx_writer_meta: no writer");
    if (w->failed.code)
        return ptxi_err(err, w->failed.code, "%s", w->failed.msg);
    if (!key || !*key)
        return ptxi_err(err, PTX_EINVAL, "%s: metadata needs a non-empty key", w->path);
    size_t klen = strlen(key);
    /* keysize is a u8 holding length + 1 (13.1) */
    if (klen > 254)
        return ptxi_err(err, PTX_EINVAL, "%s: metadata key \"%.32s...\" has %zu characters; at "
                        "most 254 fit the format", w->path, key, klen);
    if ((unsigned)type > 5)
        return ptxi_err(err, PTX_EINVAL, "%s: metadata \"%s\": bad type %d", w->path, key,
                        (int)type);
    if (count <= 0 || !data)
        return ptxi_err(err, PTX_EINVAL, "%s: metadata \"%s\": no values (count %d)", w->path,
                        key, count);
    if ((uint64_t)count * meta_esize[type] > MAX_META_BYTES)
        return ptxi_err(err, PTX_ERANGE, "%s: metadata \"%s\": %d values are more than 1 GiB",
                        w->path, key, count);
    if (type == PTX_MT_STRING && ((const char *)data)[count - 1] != 0)
        return ptxi_err(err, PTX_EINVAL, "%s: metadata \"%s\": a string's count must include "
                        "its terminating NUL", w->path, key);
    uint32_t size = (uint32_t)count * (uint32_t)meta_esize[type];
    uint8_t *copy = malloc(size);
    if (!copy)
        return nomem(w, err);
    memcpy(copy, data, size);
    /* a key written again keeps its place (13.1) */
    for (int i = 0; i < w->nmeta; i++)
        if (!strcmp(w->meta[i].key, key)) {
            free(w->meta[i].data);
            w->meta[i].data = copy;
            w->meta[i].type = type;
            w->meta[i].size = size;
            return 0;
        }
    ptxw_meta *nm = realloc(w->meta, (size_t)(w->nmeta + 1) * sizeof *nm);
    char *kcopy = strdup(key);
    if (!nm || !kcopy) {
        if (nm)
            w->meta = nm;
        free(kcopy);
        free(copy);
        return nomem(w, err);
    }
    w->meta = nm;
    nm[w->nmeta++] = (ptxw_meta){kcopy, type, copy, size};
    return 0;
}

int ptxw_meta_records(const ptx_writer *w, ptxw_buf *out, long limit, int large)
{
    for (int i = 0; i < w->nmeta; i++) {
        const ptxw_meta *m = &w->meta[i];
        if (limit >= 0 && (m->size > (unsigned long)limit) != large)
            continue;
        size_t ks = strlen(m->key) + 1;
        if (ptxw_put8(out, (uint8_t)ks) || ptxw_put(out, m->key, ks) ||
            ptxw_put8(out, (uint8_t)m->type) || ptxw_put32(out, m->size) ||
            ptxw_put(out, m->data, m->size))
            return -1;
    }
    return 0;
}

/* Sections 13.2 and 13.3: small records, the barrier, large records. */
int ptxw_encode_meta(ptx_writer *w, ptxw_buf *out, uint32_t *zip, uint32_t *mem, uint32_t *lzip,
                     uint32_t *lmem, uint64_t *ldata)
{
    ptxw_buf small = {0}, lhdr = {0}, ldat = {0};
    uint8_t zero[8] = {0};
    int rc = ptxw_meta_records(w, &small, META_SMALL_MAX, 0);
    *zip = *mem = *lzip = *lmem = 0;
    *ldata = 0;
    if (!rc && small.n > UINT32_MAX)
        rc = -1;
    if (!rc && small.n) {
        *mem = (uint32_t)small.n;
        rc = ptxw_zip(out, small.p, small.n, w->zlevel, zip);
    }
    /* always the barrier, even with no metadata: ptx_write.c's opening comment says why */
    if (!rc)
        rc = ptxw_put(out, zero, 8);
    for (int i = 0; !rc && i < w->nmeta; i++) {
        const ptxw_meta *m = &w->meta[i];
        if (m->size <= META_SMALL_MAX)
            continue;
        uint32_t zn;
        size_t ks = strlen(m->key) + 1;
        rc = ptxw_zip(&ldat, m->data, m->size, w->zlevel, &zn);
        if (!rc && (ptxw_put8(&lhdr, (uint8_t)ks) || ptxw_put(&lhdr, m->key, ks) ||
                    ptxw_put8(&lhdr, (uint8_t)m->type) || ptxw_put32(&lhdr, m->size) ||
                    ptxw_put32(&lhdr, zn)))
            rc = -1;
    }
    if (!rc && lhdr.n) {
        *lmem = (uint32_t)lhdr.n;
        *ldata = ldat.n;
        rc = ptxw_zip(out, lhdr.p, lhdr.n, w->zlevel, lzip) || ptxw_put(out, ldat.p, ldat.n);
    }
    free(small.p);
    free(lhdr.p);
    free(ldat.p);
    return rc;
}
