/* camera.c: screen window defaults and the raster mapping. */
#include "camera.h"

#include <math.h>

#include "err.h"

/* ceil(res * f) of the crop window rule, where f is a float read from
 * decimal text: 0.3 is stored as 0.300000012, so 90 * 0.3 would come out
 * a hair above 27 and start the window at 28.  A product within the
 * float's own rounding (res * 2^-24) of an integer is taken as that
 * integer.  Neighbouring crop windows share the value of their common
 * edge, so they still tile the image without gaps or overlaps. */
static int crop_edge(int res, float f)
{
    double x = (double)res * f, k = floor(x + 0.5);
    if (fabs(x - k) <= res * (1.0 / 16777216.0))
        return (int)k;
    return (int)ceil(x);
}

int ry_camera_setup(ry_camera *cam, const ry_options *opt, ry_err *err)
{
    cam->xres = opt->xres;
    cam->yres = opt->yres;
    cam->proj = opt->projection;
    cam->near_clip = opt->near_clip;
    cam->far_clip = opt->far_clip;
    if (opt->xres < 1 || opt->yres < 1)
        return ry_errf(err, RY_EINVAL, "image size %dx%d is empty", opt->xres, opt->yres);
    if (opt->screen_set) {
        for (int k = 0; k < 4; k++)
            cam->screen[k] = opt->screen[k];
    } else {
        /* The RenderMan default: [-1, 1] on the shorter side of the frame,
         * whose aspect is FrameAspectRatio, else the image's own. */
        float aspect = opt->frame_aspect > 0
                           ? opt->frame_aspect
                           : (float)opt->xres * opt->pixel_aspect / (float)opt->yres;
        if (aspect >= 1) {
            cam->screen[0] = -aspect; cam->screen[1] = aspect;
            cam->screen[2] = -1; cam->screen[3] = 1;
        } else {
            cam->screen[0] = -1; cam->screen[1] = 1;
            cam->screen[2] = -1 / aspect; cam->screen[3] = 1 / aspect;
        }
    }
    float w = cam->screen[1] - cam->screen[0], h = cam->screen[3] - cam->screen[2];
    if (!(w != 0 && h != 0 && isfinite(w) && isfinite(h)))
        return ry_errf(err, RY_EINVAL, "degenerate ScreenWindow %g %g %g %g", cam->screen[0],
                       cam->screen[1], cam->screen[2], cam->screen[3]);
    float fov = opt->fov > 0 && opt->fov < 180 ? opt->fov : 90;
    cam->inv_tan = 1.0f / tanf(fov * (float)M_PI / 360.0f);
    cam->sx = opt->xres / w;
    cam->ox = -cam->screen[0] * cam->sx;
    cam->sy = -opt->yres / h;
    cam->oy = cam->screen[3] * -cam->sy;
    /* Crop window rule of the RenderMan specification: pixels from
     * ceil(res * min) to ceil(res * max) - 1. */
    cam->x0 = crop_edge(opt->xres, opt->crop[0]);
    cam->x1 = crop_edge(opt->xres, opt->crop[1]);
    cam->y0 = crop_edge(opt->yres, opt->crop[2]);
    cam->y1 = crop_edge(opt->yres, opt->crop[3]);
    if (cam->x0 < 0) cam->x0 = 0;
    if (cam->y0 < 0) cam->y0 = 0;
    if (cam->x1 > opt->xres) cam->x1 = opt->xres;
    if (cam->y1 > opt->yres) cam->y1 = opt->yres;
    if (cam->x0 >= cam->x1 || cam->y0 >= cam->y1)
        return ry_errf(err, RY_EINVAL, "CropWindow %g %g %g %g leaves no pixels", opt->crop[0],
                       opt->crop[1], opt->crop[2], opt->crop[3]);
    return 0;
}
