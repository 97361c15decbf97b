/* slab.h: zeroed blocks carved from large slabs, all freed at once.
 *
 * For what a frame allocates by the thousand and frees only when it ends
 * (split-tree nodes, frame-buffer blocks).  Memory that a process touches
 * for the first time costs a page fault per 4 KB page, and on a virtual
 * machine often a fault in the host as well; slabs of a few megabytes,
 * advised onto huge pages, fault in a few times instead of thousands, and
 * blocks carry no allocator header.  Safe to call from several threads. */
#ifndef RY_SLAB_H
#define RY_SLAB_H

#include <stddef.h>

typedef struct ry_slabs ry_slabs;

/* Slabs of at least slab_bytes each.  NULL when out of memory. */
ry_slabs *ry_slabs_new(size_t slab_bytes);

/* A zeroed block of `bytes`, 64-byte aligned (a cache line: blocks that
 * different threads write never share one).  NULL when out of memory. */
void *ry_slabs_alloc(ry_slabs *s, size_t bytes);

/* Frees every block and the allocator; NULL is fine. */
void ry_slabs_free(ry_slabs *s);

#endif
