/* stats.h: render statistics.
 *
 * Each worker thread counts into its own ry_stats (no sharing on the hot
 * path); the render merges them at the end.  Times are wall-clock seconds
 * spent in each stage, summed over threads. */
#ifndef RY_STATS_H
#define RY_STATS_H

#include <stdio.h>

#include "err.h"

typedef enum {
    RY_T_PARSE, RY_T_SETUP, RY_T_BOUND, RY_T_DICE, RY_T_DISPLACE, RY_T_SHADE,
    RY_T_HIDE, RY_T_FILTER, RY_T_OUTPUT, RY_T_TOTAL, RY_T_COUNT
} ry_stage;

typedef struct ry_stats {
    double t[RY_T_COUNT];
    long prims;          /* root primitives (Ptex faces) */
    long nodes;          /* primitive rectangles bounded */
    long splits, eyesplits, eye_dropped, culled;
    long grids, micropolygons, shaded_points, sample_hits;
    long occluded;       /* (diced node, bucket) pairs skipped as hidden behind nearer hits */
    long displace_exceeded; /* grid points displaced past the bound */
    long buckets;
    long samples;
    long texture_lookups;
    size_t peak_grid_bytes; /* largest resident shaded-grid memory */
    size_t peak_rss;        /* process peak resident set, bytes */
    int threads;
} ry_stats;

double ry_now(void); /* monotonic seconds */
void ry_stats_add(ry_stats *into, const ry_stats *from);
/* Human summary and JSON; `texture` is extra JSON (an object) or NULL. */
void ry_stats_print(const ry_stats *s, FILE *out);
/* Writes to a temporary name and renames it to path (ry_out_final_path:
 * through a symbolic link, never over a device).  0, or an error naming
 * path. */
int ry_stats_write_json(const ry_stats *s, const char *texture_json, const char *path,
                        ry_err *err);
/* Whether the statistics can be written at path (ry_out_check_destination:
 * a file already there must be one, a JSON object), asked before the
 * frame renders. */
int ry_stats_check_destination(const char *path, ry_err *err);
const char *ry_stage_name(ry_stage st);

#endif
