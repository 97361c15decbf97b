/* framebuf.h: the pixels of a frame and the displays that write them.
 *
 * The frame buffer covers the render window (the crop window in pixels).
 * It holds premultiplied RGBA, depth, and every AOV some Display asks for,
 * laid out once per frame as "slots" (name, floats per pixel, offset).  At
 * the end each Display picks its channels, applies exposure and
 * quantization (PNG/TIFF) or writes floats (EXR), and goes out through the
 * image shim. */
#ifndef RY_FRAMEBUF_H
#define RY_FRAMEBUF_H

#include <stdint.h>

#include "camera.h"
#include "err.h"
#include "hider.h"
#include "imgout.h"
#include "log.h"
#include "scene.h"

#define RY_MAX_AOV 32

typedef enum {
    RY_AOV_N, RY_AOV_NG, RY_AOV_P, RY_AOV_U, RY_AOV_V, RY_AOV_S, RY_AOV_T,
    RY_AOV_FACEID, RY_AOV_CS, RY_AOV_OS, RY_AOV_DPDU, RY_AOV_DPDV,
    RY_AOV_OI,     /* the nearest surface's output opacity, not composited */
    RY_AOV_ST,     /* s and t, two floats */
    RY_AOV_SHADER  /* a shader output of that name */
} ry_aov_source;

typedef struct ry_aov_slot {
    char name[32];
    ry_aov_source source;
    int nfloats;
    int offset;   /* into the per-point / per-pixel AOV floats */
    int nearest;  /* take the nearest sample's value instead of filtering (ids) */
} ry_aov_slot;

/* The pixels are kept bucket by bucket: one block per bucket of the
 * render window, made when the bucket is put.  A bucket that is never put
 * (render.c skips those with nothing in them) takes no memory and reads
 * as cleared: colour, alpha and AOVs 0, depth +inf.  Memory the process
 * touches for the first time is what costs on a VM, and most of a frame
 * is often empty. */
typedef struct ry_framebuf {
    int x0, y0, w, h;         /* render window */
    int xres, yres;           /* full image */
    int has_z;                /* a display wants depth */
    int naov;                 /* AOV floats per pixel */
    int bw, bh, nbx, nby;     /* the buckets, so the blocks */
    int stride;               /* floats per pixel in a block: rgba, z if has_z, AOVs */
    float **blk;              /* [nbx * nby]: a bucket's bw x bh pixels, NULL until put */
    struct ry_slabs *slabs;   /* where blocks come from (slab.h) */
    ry_aov_slot slot[RY_MAX_AOV];
    int nslots;
    uint8_t nearest[RY_MAX_AOV * 4]; /* per AOV float: from the slots */
} ry_framebuf;

/* 1 if the Display mode (a comma-separated list) has a part named name. */
int ry_framebuf_mode_has(const char *mode, const char *name);
/* Lays out the AOVs the displays need and allocates the pixels.  A display
 * mode that names an unknown variable becomes a 3-float shader output slot
 * (filled by shaders that write an AOV of that name, zero otherwise).
 * More than RY_MAX_AOV variables across the displays is an error naming
 * the Display that asks for one too many. */
int ry_framebuf_init(ry_framebuf *fb, const ry_camera *cam, const ry_options *opt, int bw, int bh,
                     ry_err *err);
void ry_framebuf_free(ry_framebuf *fb);

/* Copies a finished bucket in: px is one bucket of the bw x bh grid over
 * the render window (any thread; each bucket once).  Returns 0 or
 * RY_ENOMEM. */
int ry_framebuf_put(ry_framebuf *fb, const ry_pixels *px);

/* Writes every display.  `primary_override` replaces the first display's
 * file name (CLI -o), may be NULL.  Returns 0, or the first error (the
 * other displays are still attempted).  The first error's message goes
 * to err for the caller to report (to the log only when err is NULL);
 * later errors are logged.  Up to `threads` threads compress (EXR). */
/* Whether any display is written through OpenImageIO (all but EXR), so
 * the render knows whether to start loading it. */
int ry_framebuf_needs_image_library(const ry_options *opt, const char *primary_override);

/* What can be known wrong about the displays before the frame renders
 * (an unknown compression, a directory that is not there, more channels
 * than PNG or JPEG hold), so a typo does not cost a render; two displays
 * of one file, and variables quantized as colour is, are warnings.  fb is
 * the frame's, laid out by ry_framebuf_init. */
int ry_framebuf_check_displays(const ry_framebuf *fb, const ry_options *opt,
                               const char *primary_override, ry_log *log, ry_err *err);

int ry_framebuf_write(const ry_framebuf *fb, const ry_options *opt, const char *primary_override,
                      const ry_img_meta *meta, int nmeta, int threads, ry_log *log, ry_err *err);

#endif
