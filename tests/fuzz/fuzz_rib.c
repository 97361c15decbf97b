/* fuzz_rib.c: libFuzzer target for the RIB reader.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Feeds arbitrary bytes (plain or gzip RIB) to ry_rib_read_buffer.  Every
 * input must end in a scene list or a clean error: no crash, no leak, no
 * undefined behaviour.  Archives are forbidden so the target never touches
 * the file system, and the log is quiet (its counters still run). */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "rib.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int take(void *ud, ry_scene *s)
{
    int *n = ud;
    /* Touch what a renderer would read first, so bad pointers show. */
    for (int k = 0; k < s->nobjects; k++)
        if (s->objects[k].kind == RY_GEOM_MESH) {
            const ry_mesh *m = &s->objects[k].u.mesh;
            long sum = 0;
            for (int j = 0; j < m->nindices; j++)
                sum += m->verts[j];
            for (int j = 0; j < 3 * m->npoints; j++)
                sum += (long)(m->P[j] != 0);
            *n += (int)(sum & 1);
        }
    (*n)++;
    ry_scene_free(s);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ry_log *log = ry_log_new(stderr, RY_QUIET);
    if (!log)
        return 0;
    ry_rib_opts opts = {0};
    opts.forbid_archives = 1;
    ry_err err;
    int n = 0;
    ry_rib_read_buffer("fuzz.rib", (const char *)data, size, &opts, take, &n, log, &err);
    ry_log_free(log);
    return 0;
}
