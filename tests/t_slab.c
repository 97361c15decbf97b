/* t_slab.c: the slab allocator behind split-tree nodes and frame-buffer
 * blocks: zeroed, aligned, disjoint blocks, from any number of threads. */
#include <criterion/criterion.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../reyes/slab.h"

/* Blocks of every size, small to larger than a slab: each zeroed, on a
 * cache line, and not overlapping any other (each is filled with its own
 * byte, and all are checked after the last is made). */
Test(slab, blocks_are_zeroed_aligned_and_disjoint)
{
    ry_slabs *s = ry_slabs_new(64 << 10);
    cr_assert_not_null(s);
    enum { N = 400 };
    unsigned char *b[N];
    size_t len[N];
    for (int i = 0; i < N; i++) {
        len[i] = i == 7 ? (size_t)300 << 10 /* past a slab */ : (size_t)(1 + (i * 37) % 900);
        b[i] = ry_slabs_alloc(s, len[i]);
        cr_assert_not_null(b[i]);
        cr_assert_eq((uintptr_t)b[i] % 64, 0, "block %d not on a cache line", i);
        for (size_t k = 0; k < len[i]; k++)
            cr_assert_eq(b[i][k], 0, "block %d byte %zu not zero", i, k);
        memset(b[i], i & 0xff, len[i]);
    }
    for (int i = 0; i < N; i++)
        for (size_t k = 0; k < len[i]; k++)
            cr_assert_eq(b[i][k], (unsigned char)(i & 0xff), "block %d overwritten at %zu", i, k);
    ry_slabs_free(s);
    ry_slabs_free(NULL);
}

Test(slab, an_impossible_size_is_refused)
{
    ry_slabs *s = ry_slabs_new(1 << 20);
    cr_assert_not_null(s);
    cr_assert_null(ry_slabs_alloc(s, SIZE_MAX - 10));
    cr_assert_not_null(ry_slabs_alloc(s, 100)); /* and it still works */
    ry_slabs_free(s);
}

enum { NTHREADS = 4, NBLOCKS = 500, BLOCK = 200 };

typedef struct {
    ry_slabs *s;
    pthread_barrier_t *start;
    int id;
    int ok;
    unsigned char *mine[NBLOCKS];
} job;

static void *fill(void *arg)
{
    job *j = arg;
    j->ok = 1;
    pthread_barrier_wait(j->start); /* all allocate at the same time */
    for (int i = 0; i < NBLOCKS; i++) {
        j->mine[i] = ry_slabs_alloc(j->s, BLOCK);
        if (!j->mine[i])
            return j->ok = 0, NULL;
        memset(j->mine[i], j->id, BLOCK);
    }
    return NULL;
}

static int by_address(const void *a, const void *b)
{
    uintptr_t x = (uintptr_t) * (unsigned char *const *)a, y = (uintptr_t) * (unsigned char *const *)b;
    return x < y ? -1 : x > y;
}

/* Threads allocating at once never get the same memory: after they are
 * done every block still holds its owner's bytes, and no two of the
 * blocks, sorted by address, overlap. */
Test(slab, threads_get_disjoint_blocks)
{
    ry_slabs *s = ry_slabs_new(16 << 10);
    cr_assert_not_null(s);
    pthread_barrier_t start;
    cr_assert_eq(pthread_barrier_init(&start, NULL, NTHREADS), 0);
    pthread_t th[NTHREADS];
    static job jobs[NTHREADS];
    for (int t = 0; t < NTHREADS; t++) {
        jobs[t] = (job){s, &start, t + 1, 0, {0}};
        cr_assert_eq(pthread_create(&th[t], NULL, fill, &jobs[t]), 0);
    }
    for (int t = 0; t < NTHREADS; t++)
        pthread_join(th[t], NULL);
    pthread_barrier_destroy(&start);
    static unsigned char *all[NTHREADS * NBLOCKS];
    for (int t = 0; t < NTHREADS; t++) {
        cr_assert(jobs[t].ok, "thread %d got no memory", t);
        for (int i = 0; i < NBLOCKS; i++) {
            for (int k = 0; k < BLOCK; k++)
                cr_assert_eq(jobs[t].mine[i][k], t + 1, "thread %d's block %d was written by another",
                             t, i);
            all[t * NBLOCKS + i] = jobs[t].mine[i];
        }
    }
    qsort(all, NTHREADS * NBLOCKS, sizeof *all, by_address);
    for (int i = 1; i < NTHREADS * NBLOCKS; i++)
        cr_assert_geq((uintptr_t)all[i], (uintptr_t)all[i - 1] + BLOCK, "blocks %p and %p overlap",
                      (void *)all[i - 1], (void *)all[i]);
    ry_slabs_free(s);
}

#if defined(__SANITIZE_ADDRESS__)
/* Under AddressSanitizer a write just past a block is caught, as it would
 * be for malloc (the slab poisons what it has not handed out, and a line
 * after each block).  ASan reports it and exits with status 1. */
Test(slab, an_overrun_is_caught_under_asan, .exit_code = 1)
{
    ry_slabs *s = ry_slabs_new(1 << 16);
    cr_assert_not_null(s);
    ry_slabs_alloc(s, 10);
    volatile char *p = ry_slabs_alloc(s, 100);
    cr_assert_not_null((char *)p);
    p[99] = 1; /* the block's own last byte: fine */
    p[100] = 1;
    ry_slabs_free(s);
}
#endif
