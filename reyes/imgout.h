/* imgout.h: writing and reading images.
 *
 * OpenEXR files are written through OpenEXRCore (imgout_exr.c), everything
 * else, and every read, through OpenImageIO (the C++ lives in
 * imgout_oiio.cpp).  The caller owns every buffer.  Writes go to
 * "<path>.tmp-<pid>.<ext>" first and are renamed over the final name only
 * after the library has closed the file, so a failed or interrupted write
 * never leaves a file that looks complete.
 *
 * The shim is a shared object (reyes_oiio.so) loaded on first use:
 * OpenImageIO pulls in some 250 libraries whose loading costs about half a
 * second, which would otherwise be paid by every process, including the
 * ones that only print --help or fail on a bad scene.  ry_img_preload
 * starts that loading on a background thread so a render overlaps it;
 * ry_img_needs_library says whether a format needs it at all. */
#ifndef RY_IMGOUT_H
#define RY_IMGOUT_H

#include <stddef.h>

#include "err.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { RY_PIX_UINT8, RY_PIX_UINT16, RY_PIX_HALF, RY_PIX_FLOAT } ry_pixtype;

typedef struct ry_img_meta {
    const char *key;
    const char *value; /* stored as a string attribute */
} ry_img_meta;

typedef struct ry_img_spec {
    int width, height, nchannels;
    /* Full image size and this image's origin within it (crop windows):
     * full_width 0 means the same as width/height and origin 0 0. */
    int full_width, full_height, x_origin, y_origin;
    const char *const *channel_names; /* [nchannels], NULL = R G B A / Y */
    int alpha_channel;                /* -1 = none */
    int z_channel;                    /* -1 = none */
    ry_pixtype type;                  /* type in the file */
    const ry_img_meta *meta;
    int nmeta;
    const char *format;               /* OIIO format name, NULL = from the file extension */
    int threads;                      /* threads that may compress (0 = 1) */
    const char *compression;          /* NULL = the format's default (EXR: zip) */
    /* The colour channels are not multiplied by alpha (PNG's own meaning:
     * divided by it, or composited over an Imager background), so the
     * writer must not divide them. */
    int unassociated;
    float pixel_aspect;               /* width / height of a pixel (Format's); 0 = 1 */
} ry_img_spec;

/* Writes pixels (interleaved, rows top to bottom, nchannels each).  The
 * buffer holds uint8_t for RY_PIX_UINT8, uint16_t for RY_PIX_UINT16 (values
 * already quantized by the caller, so dither and Quantize stay ours) and
 * float for RY_PIX_HALF and RY_PIX_FLOAT. */
int ry_img_write(const char *path, const ry_img_spec *spec, const void *pixels, ry_err *err);

/* Writes in strips of rows, so no copy of the whole image is ever held:
 * fill(ud, y0, nrows, buf) fills rows y0 .. y0+nrows-1 into buf (packed, in
 * the buffer type of ry_img_write) and returns 0.  Same temporary name and
 * rename as ry_img_write.  With spec->threads > 1, fill may be called from
 * several threads at once, for different rows, each with its own buf. */
typedef int (*ry_img_fill_fn)(void *ud, int y0, int nrows, void *buf);
int ry_img_write_strips(const char *path, const ry_img_spec *spec, ry_img_fill_fn fill, void *ud,
                        ry_err *err);

/* Reads an image as float (normalised for integer files).  On success
 * *pixels is malloc'd [w*h*nch] and the caller frees it. */
int ry_img_read(const char *path, int *w, int *h, int *nch, float **pixels, ry_err *err);

/* Starts loading the shim in the background (returns at once); later
 * calls do nothing.  The render calls it once its shaders are loaded. */
void ry_img_preload(void);
/* Waits for that loading to end, if it is under way.  A frame calls it as
 * it ends, so that no process exits (a failed frame, an error in the next
 * one) while another thread is inside dlopen, running the libraries'
 * constructors as exit runs their destructors. */
void ry_img_preload_settle(void);

/* Whether writing `path` as `format` (NULL = from the extension, as in
 * ry_img_spec) loads OpenImageIO. */
int ry_img_needs_library(const char *path, const char *format);

/* Whether `compression` names a compression of that format: for OpenEXR
 * one of none rle zips zip piz pxr24 b44 b44a (0, or an error naming path
 * and listing them; the DWA ones OpenEXRCore 3.1 cannot write); other
 * formats' names are OpenImageIO's to judge when it writes. */
int ry_img_check_compression(const char *path, const char *format, const char *compression,
                             ry_err *err);

/* Whether a file of `kind` ("an image") can be written at `path` at all:
 * its directory exists and takes new files (the temporary file goes
 * there), the name is not a directory, and a file already there is of
 * that kind (fits says so from its first bytes; NULL: any file).  0, or
 * an error naming path and the reason.  Asked before a frame renders, so
 * a mistyped directory does not cost a render; the write itself still
 * reports what only writing finds (a full disk). */
int ry_out_check_destination(const char *path, const char *kind,
                             int (*fits)(const unsigned char *head, size_t n), ry_err *err);
/* ry_out_check_destination for an image: OpenEXR, TIFF, PNG or JPEG. */
int ry_img_check_destination(const char *path, ry_err *err);

/* Where a file named `path` (an image, a statistics file) is really
 * written, into out (n bytes): path itself, or, when path is a symbolic
 * link, the file it names (which may not exist yet), so the link stays
 * and its target is written.
 * A device, FIFO or socket at path (or at the link's end) is refused: the
 * write goes to a temporary file renamed over the final name, which would
 * replace the device (as root, /dev/null) instead of writing to it.  0, or
 * an error naming path. */
int ry_out_final_path(const char *path, char *out, size_t n, ry_err *err);

/* The shim's entry points, as the shared object exports them.  The writer
 * writes to tmp_path and names path in its messages. */
typedef int (*ry_img_write_fn)(const char *path, const char *tmp_path, const ry_img_spec *,
                               ry_img_fill_fn, void *, ry_err *);
typedef int (*ry_img_read_fn)(const char *, int *, int *, int *, float **, ry_err *);

#ifdef __cplusplus
}
#endif

#endif
