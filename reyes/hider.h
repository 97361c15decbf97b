/* hider.h: stochastic hiding of micropolygons into the samples of one bucket,
 * and the pixel filter that turns those samples into pixels.
 *
 * Samples are jittered on a stratified lattice: pixel (x, y) has xs * ys
 * strata and sample k of it lies in stratum (k % xs, k / xs) at an offset
 * that is a hash of (x, y, k, frame).  Sample positions are therefore a
 * function of the pixel alone: two buckets that both cover a pixel (through
 * the filter margin) see the same samples, which makes bucket edges
 * invisible and the image independent of thread count and bucket order.
 *
 * Each sample keeps its nearest opaque hit (depth, colour, opacity, AOVs)
 * and a list of the transparent hits in front of it; resolving composites
 * the list front to back over the opaque hit.  Ties in depth keep the hit
 * that arrived first; grids arrive in the same order for any thread count. */
#ifndef RY_HIDER_H
#define RY_HIDER_H

/* The most samples one region (a bucket and its filter margin) may hold:
 * some 45 bytes each, so 2^24 is about 750 MB.  ry_samples_begin refuses
 * more, and the render says so before it starts. */
#define RY_MAX_REGION_SAMPLES (1 << 24)

#include <stdint.h>

#include "mathx.h"
#include "pixfilter.h"
#include "scene.h"

typedef struct ry_hider_cfg {
    int xs, ys;               /* samples per pixel in x and y */
    int jitter;               /* 0: sample at stratum centres */
    int frame;                /* decorrelates frames */
    float othreshold;         /* opacity at which a hit is opaque */
    ry_depthfilter depthfilter;
    int naov;                 /* AOV floats per sample */
    const uint8_t *aov_flat;  /* [naov]: 1 = not interpolated across a micropolygon (ids) */
    ry_pixfilter_kind filter; /* pixel filter and its full widths in pixels */
    float xwidth, ywidth;
} ry_hider_cfg;

/* A shaded grid as the hider needs it: raster positions (x, y in pixels, z
 * camera depth), colour and opacity per point, optional AOV floats. */
typedef struct ry_mpgrid {
    int nu, nv;
    const ry_vec3 *R;
    const ry_vec3 *C;
    const ry_vec3 *O;         /* NULL: every point's opacity is exactly (1, 1, 1) */
    const float *aov;         /* [npts * naov] or NULL */
    const float *row_y;       /* [2 * nv]: raster y range of each row of micropolygons, or NULL */
    float x0, x1, y0, y1;     /* raster box of the points (for ry_samples_occluded) */
    float zmin;               /* nearest depth of the points */
    int smooth;               /* ShadingInterpolation smooth (else constant) */
    int matte;
    int cull_back;            /* Sides 1: drop micropolygons facing away */
    int back_sign;            /* raster orientation (+1/-1) that counts as facing away */
    float near_clip, far_clip;
} ry_mpgrid;

typedef struct ry_samples ry_samples;

ry_samples *ry_samples_new(const ry_hider_cfg *cfg);
void ry_samples_free(ry_samples *s);

/* Clears the buffer for a region of pixels [x0, x0+w) x [y0, y0+h) and
 * places its samples.  Returns 0 or RY_ENOMEM. */
int ry_samples_begin(ry_samples *s, int x0, int y0, int w, int h);

/* The same for the samples the pixels [x0, x0+w) x [y0, y0+h) are
 * filtered from: the region grows by the filter's reach, and only the
 * lattice cells the filter weighs are hidden into (the pixels' own, and
 * the part of each margin pixel within reach).  What a bucket uses. */
int ry_samples_begin_for(ry_samples *s, int x0, int y0, int w, int h);

/* Hides every micropolygon of the grid.  Returns the number of sample
 * hits it recorded: samples where it came nearer than what the sample
 * held (opaque or as a transparent fragment).  Grids that ry_samples_occluded
 * culls would record none, so the count does not depend on culling. */
long ry_hide_grid(ry_samples *s, const ry_mpgrid *g);

/* Nonzero if nothing at depth zmin or beyond, anywhere in the raster box
 * [x0, x1] x [y0, y1], could change a sample: 1 when every sample the
 * hider would test for a micropolygon inside the box already holds an
 * opaque hit nearer than zmin (with a margin for the rounding of depth
 * interpolation), 2 when the box holds no sample the hider tests at all.
 * Exact culling, so a primitive may be skipped without changing the
 * image; never 1 under depthfilter midpoint, which also records the hits
 * behind the nearest. */
int ry_samples_occluded(ry_samples *s, float x0, float x1, float y0, float y1, float zmin);

/* Pixels of a bucket, channel planes of w*h floats each. */
typedef struct ry_pixels {
    int x0, y0, w, h;
    float *rgba;   /* [4 * w * h], premultiplied colour and alpha */
    float *z;      /* [w * h], per the depth filter; +inf where nothing was hit; NULL: not wanted */
    float *aov;    /* [naov * w * h], interleaved per pixel */
} ry_pixels;

/* Composites the samples and filters them into the pixels of out (which
 * must lie inside the sample region shrunk by the filter radius).
 * aov_nearest[k] != 0 makes AOV float k take the value of the pixel's
 * nearest sample instead of being filtered (ids).  Where nothing hit a
 * sample the pixels are colour, alpha and AOVs +0 and depth +inf, the
 * values a frame-buffer bucket never put reads as.  Returns 0 or
 * RY_ENOMEM. */
int ry_samples_filter(ry_samples *s, const uint8_t *aov_nearest, ry_pixels *out);

/* The sample position hash, exposed for tests: offsets in [0, 1). */
void ry_sample_jitter(int x, int y, int k, int frame, float *jx, float *jy);

/* The raster position ry_samples_begin gave sample k (stratum k % xs,
 * k / xs) of the region's pixel (px, py), counted from the region's
 * corner: pixel x0 + px + (k % xs + jx) / xs, and the same in y, with
 * (jx, jy) from ry_sample_jitter (or 0.5, 0.5 without jitter). */
void ry_samples_position(const ry_samples *s, int px, int py, int k, float *x, float *y);

#endif
