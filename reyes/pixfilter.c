/* pixfilter.c: the filter functions, in the forms of the RenderMan
 * specification (gaussian exp(-2 (2x/w)^2) per axis; catmull-rom and
 * mitchell as cubics over [-2, 2] scaled to the width; sinc windowed by
 * the width; blackman-harris 4-term over the width). */
#include "pixfilter.h"

#include <math.h>
#include <string.h>

static const struct { const char *name; ry_pixfilter_kind k; } names[] = {
    {"box", RY_PF_BOX}, {"triangle", RY_PF_TRIANGLE}, {"gaussian", RY_PF_GAUSSIAN},
    {"catmull-rom", RY_PF_CATMULLROM}, {"catmullrom", RY_PF_CATMULLROM},
    {"mitchell", RY_PF_MITCHELL}, {"blackman-harris", RY_PF_BLACKMANHARRIS},
    {"sinc", RY_PF_SINC},
    {"RiBoxFilter", RY_PF_BOX}, {"RiTriangleFilter", RY_PF_TRIANGLE},
    {"RiGaussianFilter", RY_PF_GAUSSIAN}, {"RiCatmullRomFilter", RY_PF_CATMULLROM},
    {"RiSincFilter", RY_PF_SINC}, {"RiMitchellFilter", RY_PF_MITCHELL},
    {"RiBlackmanHarrisFilter", RY_PF_BLACKMANHARRIS},
    /* PRMan's names for the separable forms, which Maya exports write
     * (ptex-legacy/cube/cube.rib); every filter here is separable */
    {"separable-box", RY_PF_BOX}, {"separable-triangle", RY_PF_TRIANGLE},
    {"separable-gaussian", RY_PF_GAUSSIAN}, {"separable-catmull-rom", RY_PF_CATMULLROM},
    {"separable-mitchell", RY_PF_MITCHELL}, {"separable-blackman-harris", RY_PF_BLACKMANHARRIS},
    {"separable-sinc", RY_PF_SINC},
};

ry_pixfilter_kind ry_pixfilter_parse(const char *name)
{
    for (size_t k = 0; k < sizeof names / sizeof *names; k++)
        if (strcmp(names[k].name, name) == 0)
            return names[k].k;
    return RY_PF_UNKNOWN;
}

const char *ry_pixfilter_name(ry_pixfilter_kind k)
{
    for (size_t j = 0; j < sizeof names / sizeof *names; j++)
        if (names[j].k == k)
            return names[j].name;
    return "unknown";
}

/* Mitchell-Netravali cubic with parameters B, C on |x| in [0, 2). */
static float cubic(float x, float B, float C)
{
    x = fabsf(x);
    if (x < 1)
        return ((12 - 9 * B - 6 * C) * x * x * x + (-18 + 12 * B + 6 * C) * x * x + (6 - 2 * B)) /
               6;
    if (x < 2)
        return ((-B - 6 * C) * x * x * x + (6 * B + 30 * C) * x * x + (-12 * B - 48 * C) * x +
                (8 * B + 24 * C)) / 6;
    return 0;
}

float ry_pixfilter_1d(ry_pixfilter_kind k, float x, float w)
{
    float h = 0.5f * w;
    if (!(fabsf(x) <= h) || w <= 0)
        return 0;
    float t = x / h; /* -1 .. 1 over the support */
    switch (k) {
    case RY_PF_BOX:
        return 1;
    case RY_PF_TRIANGLE:
        return 1 - fabsf(t);
    case RY_PF_GAUSSIAN:
        /* RiGaussianFilter: exp(-2 * ((2x/w)^2)) on each axis. */
        return expf(-2.0f * t * t);
    case RY_PF_CATMULLROM:
        return cubic(2 * t, 0, 0.5f);
    case RY_PF_MITCHELL:
        return cubic(2 * t, 1.0f / 3, 1.0f / 3);
    case RY_PF_BLACKMANHARRIS: {
        double s = 0.5 * (t + 1); /* 0 .. 1 */
        return (float)(0.35875 - 0.48829 * cos(2 * M_PI * s) + 0.14128 * cos(4 * M_PI * s) -
                       0.01168 * cos(6 * M_PI * s));
    }
    case RY_PF_SINC: {
        if (x == 0)
            return 1;
        double px = M_PI * x;
        /* windowed by a Lanczos lobe over the support */
        double win = t == 0 ? 1 : sin(M_PI * t) / (M_PI * t);
        return (float)(sin(px) / px * win);
    }
    default:
        return 0;
    }
}
