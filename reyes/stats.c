/* stats.c: merging, printing and JSON of render statistics. */
#include "stats.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "imgout.h"

double ry_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

void ry_stats_add(ry_stats *a, const ry_stats *b)
{
    for (int k = 0; k < RY_T_COUNT; k++)
        a->t[k] += b->t[k];
    a->prims += b->prims;
    a->nodes += b->nodes;
    a->splits += b->splits;
    a->eyesplits += b->eyesplits;
    a->eye_dropped += b->eye_dropped;
    a->culled += b->culled;
    a->grids += b->grids;
    a->micropolygons += b->micropolygons;
    a->shaded_points += b->shaded_points;
    a->sample_hits += b->sample_hits;
    a->occluded += b->occluded;
    a->displace_exceeded += b->displace_exceeded;
    a->buckets += b->buckets;
    a->samples += b->samples;
    a->texture_lookups += b->texture_lookups;
    if (b->peak_grid_bytes > a->peak_grid_bytes)
        a->peak_grid_bytes = b->peak_grid_bytes;
}

const char *ry_stage_name(ry_stage st)
{
    static const char *n[] = {"parse", "setup", "bound", "dice", "displace", "shade",
                              "hide", "filter", "output", "total"};
    return (unsigned)st < RY_T_COUNT ? n[st] : "?";
}

static size_t peak_rss(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0)
        return 0;
    return (size_t)ru.ru_maxrss * 1024;
}

void ry_stats_print(const ry_stats *s, FILE *out)
{
    fprintf(out, "render statistics\n");
    fprintf(out, "  time            %.3f s wall (%d thread%s)\n", s->t[RY_T_TOTAL], s->threads,
            s->threads == 1 ? "" : "s");
    fprintf(out, "  stages (s, summed over threads):");
    for (int k = 0; k < RY_T_TOTAL; k++)
        fprintf(out, " %s %.3f", ry_stage_name((ry_stage)k), s->t[k]);
    fprintf(out, "\n");
    fprintf(out, "  primitives      %ld faces, %ld rectangles bounded, %ld splits, %ld culled\n",
            s->prims, s->nodes, s->splits, s->culled);
    if (s->eyesplits || s->eye_dropped)
        fprintf(out, "  eye splits      %ld (%ld dropped)\n", s->eyesplits, s->eye_dropped);
    fprintf(out, "  grids           %ld, %ld micropolygons, %ld points shaded\n", s->grids,
            s->micropolygons, s->shaded_points);
    fprintf(out, "  samples         %ld in %ld buckets, %ld hits\n", s->samples, s->buckets,
            s->sample_hits);
    fprintf(out, "  occlusion       %ld grid visits skipped as hidden\n", s->occluded);
    if (s->displace_exceeded)
        fprintf(out, "  displacement    %ld points past the bound\n", s->displace_exceeded);
    if (s->t[RY_T_TOTAL] > 0)
        fprintf(out, "  rate            %.0f micropolygons/s\n", s->micropolygons / s->t[RY_T_TOTAL]);
    fprintf(out, "  memory          peak grids %.1f MB, peak resident %.1f MB\n",
            s->peak_grid_bytes / 1048576.0, peak_rss() / 1048576.0);
}

static int starts_as_json(const unsigned char *head, size_t n) { return n > 0 && head[0] == '{'; }

int ry_stats_check_destination(const char *path, ry_err *err)
{
    return ry_out_check_destination(path, "a statistics file", starts_as_json, err);
}

int ry_stats_write_json(const ry_stats *s, const char *texture_json, const char *path,
                        ry_err *err)
{
    char final[4096];
    int rc = ry_out_final_path(path, final, sizeof final, err);
    if (rc)
        return rc;
    /* a name of this process's own, beside the final one: a truncated name
     * could be the final name itself, and two renders writing one stats
     * file must not share a temporary */
    char tmp[4200];
    if (snprintf(tmp, sizeof tmp, "%s.tmp-%ld", final, (long)getpid()) >= (int)sizeof tmp)
        return ry_errf(err, RY_EINVAL, "%s: the file name is too long", path);
    FILE *f = fopen(tmp, "w");
    if (!f)
        return ry_errf(err, RY_EIO, "%s: cannot write the statistics: %s", path, strerror(errno));
    fprintf(f, "{\n  \"threads\": %d,\n  \"times\": {", s->threads);
    for (int k = 0; k < RY_T_COUNT; k++)
        fprintf(f, "%s\"%s\": %.6f", k ? ", " : "", ry_stage_name((ry_stage)k), s->t[k]);
    fprintf(f, "},\n");
    fprintf(f, "  \"primitives\": %ld,\n  \"rectangles\": %ld,\n  \"splits\": %ld,\n"
               "  \"eyesplits\": %ld,\n  \"eye_dropped\": %ld,\n  \"culled\": %ld,\n"
               "  \"grids\": %ld,\n  \"micropolygons\": %ld,\n  \"shaded_points\": %ld,\n"
               "  \"samples\": %ld,\n  \"sample_hits\": %ld,\n  \"occluded\": %ld,\n"
               "  \"buckets\": %ld,\n"
               "  \"displacement_exceeded\": %ld,\n  \"texture_lookups\": %ld,\n"
               "  \"peak_grid_bytes\": %zu,\n  \"peak_rss_bytes\": %zu,\n",
            s->prims, s->nodes, s->splits, s->eyesplits, s->eye_dropped, s->culled, s->grids,
            s->micropolygons, s->shaded_points, s->samples, s->sample_hits, s->occluded,
            s->buckets, s->displace_exceeded, s->texture_lookups, s->peak_grid_bytes, peak_rss());
    fprintf(f, "  \"texture\": %s\n}\n", texture_json ? texture_json : "null");
    int bad = ferror(f);
    bad |= fclose(f) != 0;
    if (bad || rename(tmp, final) != 0) {
        remove(tmp);
        return ry_errf(err, RY_EIO, "%s: cannot write the statistics%s", path,
                       bad ? " (a write failed)" : ": cannot rename them into place");
    }
    return 0;
}
