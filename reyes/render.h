/* render.h: rendering one frame of a scene.
 *
 * ry_render_frame takes a frozen ry_scene, applies the command line's
 * overrides, and runs the REYES loop bucket by bucket on a pool of threads:
 * bound -> split or dice -> displace -> shade -> hide -> pixel filter, then
 * writes every Display.  The output depends only on the scene and options,
 * never on the thread count or the order buckets finish in. */
#ifndef RY_RENDER_H
#define RY_RENDER_H

#include "err.h"
#include "log.h"
#include "scene.h"
#include "shade.h"
#include "stats.h"

typedef struct ry_render_opts {
    int threads;            /* 0 = all cores */
    int xres, yres;         /* 0 = the scene's Format */
    int crop_set;
    float crop[4];          /* xmin xmax ymin ymax */
    int samples;            /* 0 = the scene's PixelSamples, else N x N */
    float shading_rate;     /* 0 = the scene's */
    int bucket_w, bucket_h; /* 0 = the scene's */
    const char *output;     /* replaces the primary display's file name */
    const char *shader_path;  /* prepended to the scene's shader search path */
    const char *texture_path; /* prepended to the scene's texture search path */
    size_t texture_memory;  /* 0 = the scene's limit */
    int progress;
    int no_jitter;          /* debug: sample at stratum centres */
    int no_occlusion;       /* debug: hide grids that lie behind nearer opaque hits too */
    int strict;             /* textures that cannot be used and shaders that cannot be
                             * bound are errors, not warnings (ry_shade_frame.strict) */
} ry_render_opts;

typedef struct ry_render_env {
    ry_log *log;
    ry_shader_lib *shaders;
    struct ptx_cache *textures; /* shared across frames, may be NULL */
} ry_render_env;

/* Renders and writes the frame.  Statistics go to stats (zeroed first).
 * Returns 0, or a negative code with a message in err; an image is written
 * only when rendering finished. */
int ry_render_frame(const ry_scene *scene, const ry_render_opts *opts, const ry_render_env *env,
                    ry_stats *stats, ry_err *err);

#endif
