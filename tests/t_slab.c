/* t_slab.c: the slab allocator behind split-tree nodes and frame-buffer
 * blocks: zeroed, aligned, disjoint blocks, from any number of threads. */
#include <criterion/criterion.h>
#include <pthread.h>
#include <stdint.h>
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

typedef struct {
    ry_slabs *s;
    int id;
    int ok;
} job;

static void *fill(void *arg)
{
    job *j = arg;
    j->ok = 1;
    unsigned char *mine[500];
    for (int i = 0; i < 500; i++) {
        mine[i] = ry_slabs_alloc(j->s, 200);
        if (!mine[i])
            return j->ok = 0, NULL;
        memset(mine[i], j->id, 200);
    }
    for (int i = 0; i < 500; i++)
        for (int k = 0; k < 200; k++)
            if (mine[i][k] != j->id)
                j->ok = 0;
    return NULL;
}

/* Threads allocating at once never get the same memory. */
Test(slab, threads_get_disjoint_blocks)
{
    ry_slabs *s = ry_slabs_new(16 << 10);
    cr_assert_not_null(s);
    pthread_t th[4];
    job jobs[4];
    for (int t = 0; t < 4; t++) {
        jobs[t] = (job){s, t + 1, 0};
        cr_assert_eq(pthread_create(&th[t], NULL, fill, &jobs[t]), 0);
    }
    for (int t = 0; t < 4; t++) {
        pthread_join(th[t], NULL);
        cr_assert(jobs[t].ok, "thread %d's blocks were written by another", t);
    }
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
