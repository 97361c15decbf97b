/* slab.c: see slab.h.  A bump allocator over a list of mapped slabs. */
#include "slab.h"

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>

#define LINE 64

/* Under AddressSanitizer a slab's free part is poisoned and each block
 * unpoisoned as it is handed out, with a poisoned line after it, so an
 * overrun of a block is caught as it would be for malloc. */
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
#define REDZONE LINE
#define POISON(p, n) ASAN_POISON_MEMORY_REGION((p), (n))
#define UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION((p), (n))
#else
#define REDZONE 0
#define POISON(p, n) ((void)(p), (void)(n))
#define UNPOISON(p, n) ((void)(p), (void)(n))
#endif

typedef struct slab {
    struct slab *next;
    size_t size;    /* of the mapping, this header included */
    char *at, *end; /* the free part */
} slab;

struct ry_slabs {
    pthread_mutex_t mu;
    size_t slab_bytes;
    slab *head;
};

ry_slabs *ry_slabs_new(size_t slab_bytes)
{
    ry_slabs *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    pthread_mutex_init(&s->mu, NULL);
    s->slab_bytes = slab_bytes;
    return s;
}

#define HUGE ((size_t)2 << 20)

/* A slab of at least `bytes` after its header, mapped anonymous (so zero,
 * and never touched until written) on a 2 MB boundary and advised onto
 * huge pages: a huge page faults in whole, where the kernel allows it, and
 * the boundary lets every page of the slab be one. */
static slab *slab_new(size_t bytes)
{
    size_t size = (sizeof(slab) + LINE + bytes + HUGE - 1) / HUGE * HUGE;
    if (size < bytes)
        return NULL; /* overflow */
    char *raw = mmap(NULL, size + HUGE, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED)
        return NULL;
    char *base = (char *)(((uintptr_t)raw + HUGE - 1) / HUGE * HUGE);
    /* give back what the alignment did not need */
    if (base > raw)
        munmap(raw, (size_t)(base - raw));
    if (raw + size + HUGE > base + size)
        munmap(base + size, (size_t)(raw + size + HUGE - (base + size)));
#ifdef MADV_HUGEPAGE
    madvise(base, size, MADV_HUGEPAGE); /* advice only: fine if refused */
#endif
    slab *sl = (slab *)(void *)base;
    sl->size = size;
    sl->at = base + (sizeof(slab) + LINE - 1) / LINE * LINE;
    sl->end = base + size;
    POISON(sl->at, (size_t)(sl->end - sl->at));
    return sl;
}

void *ry_slabs_alloc(ry_slabs *s, size_t bytes)
{
    size_t need = (bytes + LINE - 1) / LINE * LINE + REDZONE;
    if (need < bytes)
        return NULL; /* overflow */
    pthread_mutex_lock(&s->mu);
    slab *sl = s->head;
    if (!sl || (size_t)(sl->end - sl->at) < need) {
        slab *ns = slab_new(need > s->slab_bytes ? need : s->slab_bytes);
        if (!ns) {
            pthread_mutex_unlock(&s->mu);
            return NULL;
        }
        ns->next = sl;
        s->head = sl = ns;
    }
    void *p = sl->at;
    sl->at += need;
    UNPOISON(p, bytes);
    pthread_mutex_unlock(&s->mu);
    return p;
}

void ry_slabs_free(ry_slabs *s)
{
    if (!s)
        return;
    for (slab *sl = s->head, *nx; sl; sl = nx) {
        nx = sl->next;
        UNPOISON(sl, sl->size); /* the addresses may be mapped again */
        munmap(sl, sl->size);
    }
    pthread_mutex_destroy(&s->mu);
    free(s);
}
