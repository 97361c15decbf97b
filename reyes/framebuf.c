/* framebuf.c: AOV layout, bucket copy-in, and writing the displays.
 *
 * Quantization follows RiQuantize: v' = round(one * v + dither * r) clamped
 * to [min, max], r uniform in [-1, 1) from a hash of (pixel, channel,
 * frame) so the dither is the same for any thread count.  Exposure
 * (gain, gamma) applies to colour before quantization, never to alpha,
 * depth or AOVs. */
#include "framebuf.h"

#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

static const struct { const char *name; ry_aov_source src; int n; int nearest; } known[] = {
    {"N", RY_AOV_N, 3, 0},         {"Ng", RY_AOV_NG, 3, 0},   {"P", RY_AOV_P, 3, 0},
    {"u", RY_AOV_U, 1, 0},         {"v", RY_AOV_V, 1, 0},     {"s", RY_AOV_S, 1, 0},
    {"t", RY_AOV_T, 1, 0},         {"faceid", RY_AOV_FACEID, 1, 1},
    {"Cs", RY_AOV_CS, 3, 0},       {"Os", RY_AOV_OS, 3, 0},   {"dPdu", RY_AOV_DPDU, 3, 0},
    {"dPdv", RY_AOV_DPDV, 3, 0},
};

/* A mode is colour/depth if it is made of the letters r g b a z only. */
static int is_rgbaz(const char *mode)
{
    if (!*mode)
        return 0;
    for (const char *p = mode; *p; p++)
        if (!strchr("rgbaz", *p))
            return 0;
    return 1;
}

/* "varying color diffuse" -> name "diffuse", 3 floats. */
static void parse_aov(const char *mode, char name[32], int *nfloats)
{
    const char *last = mode;
    for (const char *p = mode; *p; p++)
        if (*p == ' ' && p[1] && p[1] != ' ')
            last = p + 1;
    snprintf(name, 32, "%s", last);
    *nfloats = 3;
    if (strstr(mode, "float ") || strstr(mode, "int "))
        *nfloats = 1;
}

static int add_slot(ry_framebuf *fb, const char *mode, ry_log *log)
{
    char name[32];
    int n;
    parse_aov(mode, name, &n);
    for (int k = 0; k < fb->nslots; k++)
        if (strcmp(fb->slot[k].name, name) == 0)
            return 0;
    if (fb->nslots == RY_MAX_AOV) {
        ry_log_warn(log, NULL, 0, 0, "more than %d AOVs; \"%s\" is dropped", RY_MAX_AOV, name);
        return 0;
    }
    ry_aov_slot *s = &fb->slot[fb->nslots];
    memset(s, 0, sizeof *s);
    snprintf(s->name, sizeof s->name, "%s", name);
    s->source = RY_AOV_SHADER;
    s->nfloats = n;
    for (size_t k = 0; k < sizeof known / sizeof *known; k++)
        if (strcmp(known[k].name, name) == 0) {
            s->source = known[k].src;
            s->nfloats = known[k].n;
            s->nearest = known[k].nearest;
        }
    s->offset = fb->naov;
    for (int c = 0; c < s->nfloats; c++)
        fb->nearest[fb->naov + c] = (uint8_t)s->nearest;
    fb->naov += s->nfloats;
    fb->nslots++;
    return 0;
}

/* A pixel plane, zeroed: tens of megabytes for a film frame, first
 * touched bucket by bucket, and buckets with nothing in them never touch
 * theirs.  calloc hands out fresh (already zero) pages without writing
 * them, so untouched parts of the frame cost nothing; huge pages, where
 * the kernel gives them on request, turn thousands of page faults in the
 * touched parts into a few dozen. */
static void *plane_alloc(size_t bytes)
{
    void *p = calloc(1, bytes);
#ifdef MADV_HUGEPAGE
    size_t huge = (size_t)2 << 20;
    if (p && bytes >= 2 * huge) {
        uintptr_t lo = ((uintptr_t)p + huge - 1) / huge * huge;
        uintptr_t hi = ((uintptr_t)p + bytes) / huge * huge;
        madvise((void *)lo, hi - lo, MADV_HUGEPAGE); /* advice only: fine if refused */
    }
#endif
    return p;
}

int ry_framebuf_init(ry_framebuf *fb, const ry_camera *cam, const ry_options *opt, ry_log *log,
                     ry_err *err)
{
    memset(fb, 0, sizeof *fb);
    fb->x0 = cam->x0;
    fb->y0 = cam->y0;
    fb->w = cam->x1 - cam->x0;
    fb->h = cam->y1 - cam->y0;
    fb->xres = cam->xres;
    fb->yres = cam->yres;
    int want_z = 0;
    for (int d = 0; d < opt->ndisplays; d++) {
        const char *mode = opt->displays[d].mode ? opt->displays[d].mode : "rgba";
        if (!is_rgbaz(mode))
            add_slot(fb, mode, log);
        else
            want_z |= strchr(mode, 'z') != NULL;
    }
    size_t np = (size_t)fb->w * fb->h;
    fb->rgba = plane_alloc(np * 4 * sizeof *fb->rgba);
    fb->z = want_z ? plane_alloc(np * sizeof *fb->z) : NULL;
    fb->aov = fb->naov ? plane_alloc(np * fb->naov * sizeof *fb->aov) : NULL;
    if (!fb->rgba || (want_z && !fb->z) || (fb->naov && !fb->aov)) {
        ry_framebuf_free(fb);
        return ry_errf(err, RY_ENOMEM, "out of memory for a %dx%d frame buffer", fb->w, fb->h);
    }
    /* Cleared (colour and AOVs by plane_alloc) to what a bucket with no
     * hits filters to: render.c skips such buckets.  A failed render never
     * shows stale memory either. */
    for (size_t i = 0; fb->z && i < np; i++)
        fb->z[i] = INFINITY;
    return 0;
}

void ry_framebuf_free(ry_framebuf *fb)
{
    free(fb->rgba);
    free(fb->z);
    free(fb->aov);
    fb->rgba = fb->z = fb->aov = NULL;
}

void ry_framebuf_put(ry_framebuf *fb, const ry_pixels *px)
{
    for (int y = 0; y < px->h; y++) {
        int fy = px->y0 + y - fb->y0;
        if (fy < 0 || fy >= fb->h)
            continue;
        for (int x = 0; x < px->w; x++) {
            int fx = px->x0 + x - fb->x0;
            if (fx < 0 || fx >= fb->w)
                continue;
            size_t di = (size_t)fy * fb->w + fx, si = (size_t)y * px->w + x;
            memcpy(&fb->rgba[4 * di], &px->rgba[4 * si], 4 * sizeof(float));
            if (fb->z)
                fb->z[di] = px->z[si];
            if (fb->naov)
                memcpy(&fb->aov[di * fb->naov], &px->aov[si * fb->naov],
                       (size_t)fb->naov * sizeof(float));
        }
    }
}

/* --- writing ------------------------------------------------------------------ */

static uint64_t mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    x ^= x >> 31;
    return x;
}

static float dither_noise(int x, int y, int c, int frame)
{
    uint64_t h = mix64(((uint64_t)(uint32_t)x << 32 | (uint32_t)y) ^
                       mix64((uint64_t)(uint32_t)c << 32 | (uint32_t)frame) ^ 0xd1b54a32d192ed03ull);
    return (float)(h >> 40) * (2.0f / 16777216.0f) - 1.0f;
}

static const char *ext_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(path, '.');
    return dot && (!slash || dot > slash) ? dot + 1 : "";
}

static int ieq(const char *a, const char *b)
{
    for (; *a && *b; a++, b++)
        if (tolower((unsigned char)*a) != tolower((unsigned char)*b))
            return 0;
    return *a == *b;
}

/* The OIIO format for a display, from its type and then its extension. */
static const char *format_of(const ry_display *d, const char *name)
{
    const char *t = d->type ? d->type : "file";
    if (ieq(t, "tiff")) return "tiff";
    if (ieq(t, "openexr") || ieq(t, "exr")) return "openexr";
    if (ieq(t, "png")) return "png";
    const char *e = ext_of(name);
    if (ieq(e, "exr")) return "openexr";
    if (ieq(e, "png")) return "png";
    if (ieq(e, "jpg") || ieq(e, "jpeg")) return "jpeg";
    if (ieq(e, "tif") || ieq(e, "tiff")) return "tiff";
    return "tiff";
}

typedef struct chan {
    char name[40];
    int kind;     /* 0 colour (exposed), 1 alpha, 2 depth, 3 aov */
    int index;    /* rgba index or aov float index */
} chan;

static int channels_of(const ry_framebuf *fb, const char *mode, chan *ch, int max)
{
    int n = 0;
    if (is_rgbaz(mode)) {
        for (const char *p = mode; *p && n < max; p++) {
            chan *c = &ch[n++];
            c->name[0] = (char)toupper((unsigned char)*p);
            c->name[1] = 0;
            c->kind = *p == 'a' ? 1 : *p == 'z' ? 2 : 0;
            c->index = *p == 'r' ? 0 : *p == 'g' ? 1 : *p == 'b' ? 2 : 3;
        }
        return n;
    }
    char name[32];
    int nf;
    parse_aov(mode, name, &nf);
    for (int k = 0; k < fb->nslots; k++) {
        const ry_aov_slot *s = &fb->slot[k];
        if (strcmp(s->name, name) != 0)
            continue;
        static const char *xyz[] = {"x", "y", "z"}, *rgb[] = {"R", "G", "B"};
        int colour = s->source == RY_AOV_CS || s->source == RY_AOV_OS ||
                     (s->source == RY_AOV_SHADER && strstr(mode, "color"));
        for (int c = 0; c < s->nfloats && n < max; c++) {
            chan *h = &ch[n++];
            if (s->nfloats == 1)
                snprintf(h->name, sizeof h->name, "%s", s->name);
            else
                snprintf(h->name, sizeof h->name, "%s.%s", s->name, colour ? rgb[c] : xyz[c]);
            h->kind = 3;
            h->index = s->offset + c;
        }
    }
    return n;
}

/* Rows of one display, converted as they are written. */
typedef struct display_rows {
    const ry_framebuf *fb;
    const ry_options *opt;
    const chan *ch;
    int nch;
    ry_pixtype type;
    ry_quantize q;
} display_rows;

static int fill_rows(void *ud, int y0, int nrows, void *buf)
{
    const display_rows *d = ud;
    const ry_framebuf *fb = d->fb;
    const ry_options *opt = d->opt;
    const chan *ch = d->ch;
    int nch = d->nch;
    ry_quantize q = d->q;
    float gain = opt->exposure_gain, gamma = opt->exposure_gamma;
    /* The usual EXR display, "rgba" with no exposure: the frame buffer's
     * own rows, as they are. */
    int as_stored = (d->type == RY_PIX_FLOAT || d->type == RY_PIX_HALF) && nch == 4 &&
                    gain == 1 && gamma == 1 && !opt->has_background;
    for (int c = 0; c < nch && as_stored; c++)
        as_stored = c < 3 ? ch[c].kind == 0 && ch[c].index == c : ch[c].kind == 1;
    if (as_stored) {
        memcpy(buf, &fb->rgba[(size_t)y0 * fb->w * 4], (size_t)nrows * fb->w * 4 * sizeof(float));
        return 0;
    }
    for (int y = y0; y < y0 + nrows; y++)
        for (int x = 0; x < fb->w; x++) {
            size_t i = (size_t)y * fb->w + x;
            for (int c = 0; c < nch; c++) {
                float v;
                switch (ch[c].kind) {
                case 0:
                    v = fb->rgba[4 * i + ch[c].index];
                    /* Imager "background", then exposure (the RenderMan
                     * order): seen through what alpha leaves uncovered;
                     * alpha itself stays as rendered */
                    if (opt->has_background)
                        v += (1 - fb->rgba[4 * i + 3]) * opt->background[ch[c].index];
                    if (gain != 1 || gamma != 1)
                        v = powf(fmaxf(0, gain * v), 1 / (gamma > 0 ? gamma : 1));
                    break;
                case 1: v = fb->rgba[4 * i + 3]; break;
                case 2: v = fb->z[i] < INFINITY ? fb->z[i] : opt->far_clip; break;
                default: v = fb->aov[i * fb->naov + ch[c].index]; break;
                }
                size_t o = ((size_t)(y - y0) * fb->w + x) * nch + c;
                if (d->type == RY_PIX_FLOAT || d->type == RY_PIX_HALF) {
                    ((float *)buf)[o] = v;
                    continue;
                }
                float r = q.dither != 0 ? q.dither * dither_noise(fb->x0 + x, fb->y0 + y, c, opt->frame) : 0;
                float qv = roundf(q.one * v + r);
                if (qv < q.min) qv = q.min;
                if (qv > q.max) qv = q.max;
                if (d->type == RY_PIX_UINT8)
                    ((uint8_t *)buf)[o] = (uint8_t)fminf(fmaxf(qv, 0), 255);
                else
                    ((uint16_t *)buf)[o] = (uint16_t)fminf(fmaxf(qv, 0), 65535);
            }
        }
    return 0;
}

static int write_display(const ry_framebuf *fb, const ry_options *opt, const ry_display *d,
                         const char *name, const ry_img_meta *meta, int nmeta, int threads,
                         ry_log *log, ry_err *err)
{
    const char *mode = d->mode ? d->mode : "rgba";
    chan ch[64];
    int nch = channels_of(fb, mode, ch, 64);
    if (nch == 0)
        return ry_errf(err, RY_EINVAL, "display \"%s\": mode \"%s\" has no channels", name, mode);
    const char *fmt = format_of(d, name);
    int is_float_fmt = !strcmp(fmt, "openexr");
    int depth_only = 1;
    for (int c = 0; c < nch; c++)
        depth_only &= ch[c].kind >= 2;
    ry_quantize q = depth_only ? opt->quant_depth : opt->quant_color;
    ry_pixtype type;
    if (is_float_fmt) {
        const char *pt = ry_param_string(&d->params, "exrpixeltype", NULL);
        if (!pt)
            pt = ry_param_string(&d->params, "pixeltype", NULL);
        type = pt && !strcmp(pt, "half") ? RY_PIX_HALF : RY_PIX_FLOAT;
    } else if (q.one == 0) {
        if (!strcmp(fmt, "tiff")) {
            type = RY_PIX_FLOAT;
        } else {
            ry_log_warn(log, name, 0, 0, "%s files cannot hold floats; writing 16-bit integers", fmt);
            q = (ry_quantize){65535, 0, 65535, 0};
            type = RY_PIX_UINT16;
        }
    } else {
        type = q.max > 255 || q.one > 255 ? RY_PIX_UINT16 : RY_PIX_UINT8;
        if (!strcmp(fmt, "jpeg"))
            type = RY_PIX_UINT8;
    }
    display_rows dr = {fb, opt, ch, nch, type, q};
    const char *names[64];
    int alpha = -1, zc = -1;
    for (int c = 0; c < nch; c++) {
        names[c] = ch[c].name;
        if (ch[c].kind == 1) alpha = c;
        if (ch[c].kind == 2) zc = c;
    }
    ry_img_spec spec;
    memset(&spec, 0, sizeof spec);
    spec.width = fb->w;
    spec.height = fb->h;
    spec.nchannels = nch;
    if (fb->w != fb->xres || fb->h != fb->yres) {
        spec.full_width = fb->xres;
        spec.full_height = fb->yres;
        spec.x_origin = fb->x0;
        spec.y_origin = fb->y0;
    }
    spec.channel_names = names;
    spec.alpha_channel = alpha;
    spec.z_channel = zc;
    spec.type = type;
    spec.meta = meta;
    spec.nmeta = nmeta;
    spec.format = fmt;
    spec.threads = threads;
    spec.compression = ry_param_string(&d->params, "compression", NULL);
    return ry_img_write_strips(name, &spec, fill_rows, &dr, err);
}

int ry_framebuf_needs_image_library(const ry_options *opt, const char *primary_override)
{
    for (int d = 0; d < opt->ndisplays; d++) {
        const ry_display *disp = &opt->displays[d];
        const char *name = d == 0 && primary_override ? primary_override : disp->name;
        if (name && *name && ry_img_needs_library(name, format_of(disp, name)))
            return 1;
    }
    return 0;
}

int ry_framebuf_check_displays(const ry_options *opt, const char *primary_override, ry_err *err)
{
    for (int d = 0; d < opt->ndisplays; d++) {
        const ry_display *disp = &opt->displays[d];
        const char *name = d == 0 && primary_override ? primary_override : disp->name;
        if (!name || !*name)
            continue;
        int rc = ry_img_check_compression(name, format_of(disp, name),
                                          ry_param_string(&disp->params, "compression", NULL), err);
        if (rc)
            return rc;
    }
    return 0;
}

int ry_framebuf_write(const ry_framebuf *fb, const ry_options *opt, const char *primary_override,
                      const ry_img_meta *meta, int nmeta, int threads, ry_log *log, ry_err *err)
{
    int first = 0;
    for (int d = 0; d < opt->ndisplays; d++) {
        const ry_display *disp = &opt->displays[d];
        const char *name = d == 0 && primary_override ? primary_override : disp->name;
        if (!name || !*name)
            continue;
        ry_err e;
        int rc = write_display(fb, opt, disp, name, meta, nmeta, threads, log, &e);
        if (rc) {
            /* the first error goes back to the caller, which reports it;
             * later ones are only logged here */
            if (!first && err) {
                first = rc;
                *err = e;
            } else {
                ry_log_error(log, NULL, 0, 0, "%s", e.msg);
                if (!first)
                    first = rc;
            }
        } else {
            ry_log_info(log, "wrote %s", name);
        }
    }
    return first;
}
