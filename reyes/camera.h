/* camera.h: from camera space to raster space.
 *
 * Camera space is RenderMan's: left-handed, x right, y up, z into the
 * screen.  Screen space is the projection (x/z and y/z scaled so that the
 * field of view spans [-1, 1] on the shorter side for perspective); raster
 * space is pixels, x to the right, y down, pixel (i, j) covering [i, i+1) x
 * [j, j+1).  The render window is the crop window in whole pixels. */
#ifndef RY_CAMERA_H
#define RY_CAMERA_H

#include "mathx.h"
#include "err.h"
#include "scene.h"

typedef struct ry_camera {
    int xres, yres;
    int x0, x1, y0, y1;       /* render window in pixels: [x0, x1) x [y0, y1) */
    ry_projection proj;
    float screen[4];          /* left right bottom top */
    float inv_tan;            /* 1 / tan(fov / 2) for perspective */
    float near_clip, far_clip;
    float sx, sy, ox, oy;     /* raster = screen * (sx, sy) + (ox, oy) */
} ry_camera;

/* Fills the camera from the options.  Returns 0, or RY_EINVAL with a message
 * for an empty crop window or a degenerate screen window. */
int ry_camera_setup(ry_camera *cam, const ry_options *opt, ry_err *err);

/* Projects a camera-space point to raster x, y (z is kept as camera depth).
 * Only meaningful for points in front of the eye (z > 0) in perspective. */
static inline ry_vec3 ry_camera_raster(const ry_camera *c, ry_vec3 p)
{
    float x = p.x, y = p.y;
    if (c->proj == RY_PROJ_PERSPECTIVE) {
        float k = c->inv_tan / p.z;
        x *= k;
        y *= k;
    }
    return ry_v3(x * c->sx + c->ox, y * c->sy + c->oy, p.z);
}

#endif
