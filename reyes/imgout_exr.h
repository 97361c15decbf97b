/* imgout_exr.h: OpenEXR output without OpenImageIO (see imgout_exr.c for
 * why).  Internal to imgout.c, which picks the writer and owns the
 * temporary name and the rename. */
#ifndef RY_IMGOUT_EXR_H
#define RY_IMGOUT_EXR_H

#include "imgout.h"

/* Writes spec's image to out_path (path names the image in messages),
 * filling rows through fill as ry_img_write_strips does (concurrently when
 * threads > 1) and compressing on up to `threads` threads.  The pixels are float in the buffer; spec->type
 * (RY_PIX_HALF or RY_PIX_FLOAT) is the type in the file. */
/* The OpenEXR compression of that name (none, rle, zips, zip, piz, pxr24,
 * b44, b44a; case ignored), -2 for dwaa and dwab (which OpenEXRCore 3.1
 * reads but cannot write), or -1. */
int ry_exr_compression(const char *name);

int ry_exr_write(const char *path, const char *out_path, const ry_img_spec *spec,
                 ry_img_fill_fn fill, void *ud, int threads, ry_err *err);

#endif
