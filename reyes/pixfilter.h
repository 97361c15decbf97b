/* pixfilter.h: reconstruction filters from samples to pixels.
 *
 * Filters are separable, f(x, y) = f1(x, xwidth) * f1(y, ywidth), where x
 * and y are offsets from the pixel centre in pixels and the widths are the
 * full widths of PixelFilter (support [-w/2, w/2]).  Weights are normalised
 * by their sum over the samples actually gathered, as RenderMan does, so a
 * constant image stays constant for every filter. */
#ifndef RY_PIXFILTER_H
#define RY_PIXFILTER_H

typedef enum {
    RY_PF_BOX, RY_PF_TRIANGLE, RY_PF_GAUSSIAN, RY_PF_CATMULLROM, RY_PF_MITCHELL,
    RY_PF_BLACKMANHARRIS, RY_PF_SINC, RY_PF_UNKNOWN
} ry_pixfilter_kind;

/* "box" "triangle" "gaussian" "catmull-rom" "mitchell" "blackman-harris"
 * "sinc" (also the RiXxxFilter and PRMan's "separable-xxx" spellings);
 * RY_PF_UNKNOWN otherwise. */
ry_pixfilter_kind ry_pixfilter_parse(const char *name);
const char *ry_pixfilter_name(ry_pixfilter_kind k);

/* One axis: weight at offset x for full width w (0 outside [-w/2, w/2]). */
float ry_pixfilter_1d(ry_pixfilter_kind k, float x, float w);

#endif
