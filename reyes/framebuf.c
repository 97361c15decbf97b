/* framebuf.c: AOV layout, bucket copy-in, and writing the displays.
 *
 * Quantization follows RiQuantize: v' = round(one * v + dither * r) clamped
 * to [min, max], r uniform in [-1, 1) from a hash of (pixel, channel,
 * frame) so the dither is the same for any thread count.  Exposure
 * (gain, gamma) applies to colour before quantization, never to alpha,
 * depth or AOVs. */
#include "framebuf.h"
#include "slab.h"

#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const struct { const char *name; ry_aov_source src; int n; int nearest; } known[] = {
    {"N", RY_AOV_N, 3, 0},         {"Ng", RY_AOV_NG, 3, 0},   {"P", RY_AOV_P, 3, 0},
    {"u", RY_AOV_U, 1, 0},         {"v", RY_AOV_V, 1, 0},     {"s", RY_AOV_S, 1, 0},
    {"t", RY_AOV_T, 1, 0},         {"faceid", RY_AOV_FACEID, 1, 1},
    {"Cs", RY_AOV_CS, 3, 0},       {"Os", RY_AOV_OS, 3, 0},   {"dPdu", RY_AOV_DPDU, 3, 0},
    {"dPdv", RY_AOV_DPDV, 3, 0},   {"Oi", RY_AOV_OI, 3, 0},   {"st", RY_AOV_ST, 2, 0},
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

/* A Display mode is a comma-separated list of parts ("rgba", "Ci,a,z",
 * "rgba,N,P", "color diffuse"): the next one into buf, *p moved past it;
 * 0 at the end. */
static int next_part(const char **p, char *buf, size_t n)
{
    const char *s = *p;
    while (*s == ',' || *s == ' ')
        s++;
    if (!*s)
        return 0;
    const char *e = strchr(s, ',');
    if (!e)
        e = s + strlen(s);
    size_t len = (size_t)(e - s);
    while (len && s[len - 1] == ' ')
        len--;
    if (len >= n)
        len = n - 1;
    memcpy(buf, s, len);
    buf[len] = 0;
    *p = e;
    return 1;
}

/* The beauty channels a part names, as rgbaz letters ("Ci" is RenderMan's
 * name for the colour), or NULL for a variable. */
static const char *beauty_letters(const char *part)
{
    return !strcmp(part, "Ci") ? "rgb" : is_rgbaz(part) ? part : NULL;
}

int ry_framebuf_mode_has(const char *mode, const char *name)
{
    char part[64], n[32];
    int nf;
    for (const char *p = mode; next_part(&p, part, sizeof part);) {
        parse_aov(part, n, &nf);
        if (!strcmp(n, name))
            return 1;
    }
    return 0;
}

/* Adds the variable a mode part names, once; -1 when RY_MAX_AOV are
 * taken already. */
static int add_slot(ry_framebuf *fb, const char *mode)
{
    char name[32];
    int n;
    parse_aov(mode, name, &n);
    for (int k = 0; k < fb->nslots; k++)
        if (strcmp(fb->slot[k].name, name) == 0)
            return 0;
    if (fb->nslots == RY_MAX_AOV)
        return -1;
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

/* Blocks come from slabs of a few megabytes (slab.h): a frame's blocks
 * then fault in a few dozen times, not thousands. */
static float *block_alloc(ry_framebuf *fb)
{
    return ry_slabs_alloc(fb->slabs, (size_t)fb->bw * fb->bh * fb->stride * sizeof(float));
}

int ry_framebuf_init(ry_framebuf *fb, const ry_camera *cam, const ry_options *opt, int bw, int bh,
                     ry_err *err)
{
    memset(fb, 0, sizeof *fb);
    fb->x0 = cam->x0;
    fb->y0 = cam->y0;
    fb->w = cam->x1 - cam->x0;
    fb->h = cam->y1 - cam->y0;
    fb->xres = cam->xres;
    fb->yres = cam->yres;
    for (int d = 0; d < opt->ndisplays; d++) {
        const ry_display *disp = &opt->displays[d];
        const char *mode = disp->mode ? disp->mode : "rgba";
        char part[64];
        for (const char *p = mode; next_part(&p, part, sizeof part);) {
            const char *letters = beauty_letters(part);
            if (letters) {
                fb->has_z |= strchr(letters, 'z') != NULL;
            } else if (add_slot(fb, part) != 0) {
                char where[1100] = "";
                if (disp->loc.file)
                    snprintf(where, sizeof where, "%.1000s:%d: ", disp->loc.file, disp->loc.line);
                return ry_errf(err, RY_EINVAL, "%sDisplay \"%s\": \"%s\" is one output "
                               "variable too many: the displays of a frame may ask for %d",
                               where, disp->name ? disp->name : "", part, RY_MAX_AOV);
            }
        }
    }
    fb->bw = bw > 0 ? bw : 16;
    fb->bh = bh > 0 ? bh : 16;
    fb->nbx = (fb->w + fb->bw - 1) / fb->bw;
    fb->nby = (fb->h + fb->bh - 1) / fb->bh;
    fb->stride = 4 + fb->has_z + fb->naov;
    fb->slabs = ry_slabs_new((size_t)8 << 20);
    fb->blk = calloc((size_t)fb->nbx * fb->nby, sizeof *fb->blk);
    if (!fb->blk || !fb->slabs) {
        ry_framebuf_free(fb);
        return ry_errf(err, RY_ENOMEM, "out of memory for a %dx%d frame buffer", fb->w, fb->h);
    }
    return 0;
}

void ry_framebuf_free(ry_framebuf *fb)
{
    ry_slabs_free(fb->slabs);
    fb->slabs = NULL;
    free(fb->blk);
    fb->blk = NULL;
    fb->stride = 0;
}

int ry_framebuf_put(ry_framebuf *fb, const ry_pixels *px)
{
    int bx = (px->x0 - fb->x0) / fb->bw, by = (px->y0 - fb->y0) / fb->bh;
    if (bx < 0 || by < 0 || bx >= fb->nbx || by >= fb->nby)
        return 0;
    float *b = block_alloc(fb);
    if (!b)
        return RY_ENOMEM;
    int na = fb->naov, st = fb->stride;
    for (int y = 0; y < px->h && y < fb->bh; y++)
        for (int x = 0; x < px->w && x < fb->bw; x++) {
            size_t si = (size_t)y * px->w + x;
            float *d = b + ((size_t)y * fb->bw + x) * st;
            memcpy(d, &px->rgba[4 * si], 4 * sizeof(float));
            if (fb->has_z)
                d[4] = px->z[si];
            if (na)
                memcpy(d + 4 + fb->has_z, &px->aov[si * na], (size_t)na * sizeof(float));
        }
    fb->blk[by * fb->nbx + bx] = b;
    return 0;
}

/* Pixel (x, y) of the render window: its floats in the block, or NULL for
 * a bucket never put (cleared: see ry_framebuf). */
static const float *pixel_at(const ry_framebuf *fb, int x, int y)
{
    const float *b = fb->blk[(y / fb->bh) * fb->nbx + x / fb->bw];
    return b ? b + ((size_t)(y % fb->bh) * fb->bw + x % fb->bw) * fb->stride : NULL;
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

/* The format an image extension names, or NULL. */
static const char *format_of_ext(const char *e)
{
    if (ieq(e, "exr")) return "openexr";
    if (ieq(e, "png")) return "png";
    if (ieq(e, "jpg") || ieq(e, "jpeg")) return "jpeg";
    if (ieq(e, "tif") || ieq(e, "tiff")) return "tiff";
    return NULL;
}

/* The format a Display type names, or NULL ("file", a viewer's). */
static const char *format_of_type(const char *t)
{
    if (!t) return NULL;
    if (ieq(t, "tiff")) return "tiff";
    if (ieq(t, "openexr") || ieq(t, "exr")) return "openexr";
    if (ieq(t, "png")) return "png";
    return NULL;
}

/* A name's image extension decides its format, then the Display type,
 * then TIFF: `-o out.png` on a scene whose Display is "openexr" must not
 * write OpenEXR into out.png (the disagreement is a warning, from
 * ry_framebuf_check_displays). */
static const char *format_of(const ry_display *d, const char *name)
{
    const char *f = format_of_ext(ext_of(name));
    if (!f)
        f = format_of_type(d->type);
    return f ? f : "tiff";
}

/* the most channels a display can have: every variable and r g b a z */
#define MAX_CHANNELS (RY_MAX_AOV * 3 + 5)

typedef struct chan {
    char name[40];
    int kind;     /* 0 colour (exposed), 1 alpha, 2 depth, 3 aov */
    int index;    /* rgba index or aov float index */
} chan;

static int part_channels(const ry_framebuf *fb, const char *mode, chan *ch, int max)
{
    int n = 0;
    const char *letters = beauty_letters(mode);
    if (letters) {
        for (const char *p = letters; *p && n < max; p++) {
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
        int colour = s->source == RY_AOV_CS || s->source == RY_AOV_OS || s->source == RY_AOV_OI ||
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

/* The channels of a whole mode, part after part; a channel named twice
 * ("Ci,Ci", "rgba,a") is kept once, and *dup set. */
static int channels_of(const ry_framebuf *fb, const char *mode, chan *ch, int max, int *dup)
{
    int n = 0;
    char part[64];
    *dup = 0;
    for (const char *p = mode; next_part(&p, part, sizeof part);) {
        chan tmp[MAX_CHANNELS];
        int m = part_channels(fb, part, tmp, MAX_CHANNELS);
        for (int k = 0; k < m && n < max; k++) {
            int seen = 0;
            for (int j = 0; j < n && !seen; j++)
                seen = !strcmp(ch[j].name, tmp[k].name);
            if (seen)
                *dup = 1;
            else
                ch[n++] = tmp[k];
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
    int unassociated; /* divide colour by alpha before exposure and quantizing */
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
    if (as_stored && fb->stride == 4) {
        /* a block's rows as they are, or zeros where no bucket was put */
        for (int y = y0; y < y0 + nrows; y++)
            for (int bx = 0; bx < fb->nbx; bx++) {
                int x = bx * fb->bw, n = fb->w - x < fb->bw ? fb->w - x : fb->bw;
                float *dst = (float *)buf + ((size_t)(y - y0) * fb->w + x) * 4;
                const float *src = pixel_at(fb, x, y);
                if (src)
                    memcpy(dst, src, (size_t)n * 4 * sizeof(float));
                else
                    memset(dst, 0, (size_t)n * 4 * sizeof(float));
            }
        return 0;
    }
    static const float cleared[4] = {0, 0, 0, 0};
    for (int y = y0; y < y0 + nrows; y++)
        for (int x = 0; x < fb->w; x++) {
            const float *p = pixel_at(fb, x, y);
            const float *rgba = p ? p : cleared;
            for (int c = 0; c < nch; c++) {
                float v;
                switch (ch[c].kind) {
                case 0:
                    v = rgba[ch[c].index];
                    /* Imager "background", then exposure (the RenderMan
                     * order): seen through what alpha leaves uncovered;
                     * alpha itself stays as rendered */
                    if (opt->has_background)
                        v += (1 - rgba[3]) * opt->background[ch[c].index];
                    else if (d->unassociated && rgba[3] > 0)
                        v /= rgba[3];
                    if (gain != 1 || gamma != 1)
                        v = powf(fmaxf(0, gain * v), 1 / (gamma > 0 ? gamma : 1));
                    break;
                case 1: v = rgba[3]; break;
                case 2: v = p && p[4] < INFINITY ? p[4] : opt->far_clip; break;
                /* a bucket never put holds nothing: ids (faceid) are -1
                 * there, as the hider leaves them where nothing covers */
                default:
                    v = p ? p[4 + fb->has_z + ch[c].index] : fb->nearest[ch[c].index] ? -1 : 0;
                    break;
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
    chan ch[MAX_CHANNELS];
    int dup;
    int nch = channels_of(fb, mode, ch, MAX_CHANNELS, &dup);
    if (nch == 0)
        return ry_errf(err, RY_EINVAL, "display \"%s\": mode \"%s\" has no channels", name, mode);
    if (dup)
        ry_log_warn(log, d->loc.file ? d->loc.file : name, d->loc.line, 0,
                    "Display \"%s\": mode \"%s\" names a channel twice; it is written once",
                    name, mode);
    const char *fmt = format_of(d, name);
    const char *ext = ext_of(name);
    if (!strcmp(fmt, "tiff") && *ext && !ieq(ext, "tif") && !ieq(ext, "tiff") &&
        !(d->type && ieq(d->type, "tiff")))
        ry_log_warn(log, name, 0, 0,
                    "\"%s\" is not an image extension this renderer knows; writing TIFF (as "
                    "Display type \"file\" does)", ext);
    int is_float_fmt = !strcmp(fmt, "openexr");
    int depth_only = 1, has_depth = 0, first_var = -1;
    for (int c = 0; c < nch; c++) {
        depth_only &= ch[c].kind >= 2;
        has_depth |= ch[c].kind == 2;
        if (ch[c].kind == 3 && first_var < 0)
            first_var = c;
    }
    ry_quantize q = depth_only ? opt->quant_depth : opt->quant_color;
    /* a Display's own "quantize" and "dither" (checked by the reader) */
    const ry_param *dq = ry_paramlist_find(&d->params, "quantize");
    const ry_param *dd = ry_paramlist_find(&d->params, "dither");
    if (dq && dq->f && dq->count == 4)
        q.one = dq->f[1], q.min = dq->f[2], q.max = dq->f[3];
    if (dd && dd->f && dd->count == 1)
        q.dither = dd->f[0];
    if (has_depth && !depth_only && !is_float_fmt && q.one != 0)
        ry_log_warn(log, name, 0, 0, "its z is quantized as colour is, which clamps depth to "
                    "[0, 1]; give z a Display of its own (OpenEXR, or TIFF, which keeps it float)");
    /* (a JPEG keeps three channels, and says so before the render) */
    if (first_var >= 0 && !depth_only && !is_float_fmt && q.one != 0 &&
        !(!strcmp(fmt, "jpeg") && first_var >= 3))
        ry_log_warn(log, name, 0, 0, "its variables (%.*s, ...) are quantized as colour is, "
                    "which clamps them to [0, 1]; give them a Display of their own (OpenEXR, or "
                    "TIFF, which keeps them float)",
                    (int)strcspn(ch[first_var].name, "."), ch[first_var].name);
    ry_pixtype type;
    if (is_float_fmt) {
        const char *pt = ry_param_string(&d->params, "exrpixeltype", NULL);
        if (!pt)
            pt = ry_param_string(&d->params, "pixeltype", NULL);
        type = pt && !strcmp(pt, "half") ? RY_PIX_HALF : RY_PIX_FLOAT;
        if (pt && strcmp(pt, "half") && strcmp(pt, "float"))
            ry_log_warn(log, d->loc.file ? d->loc.file : name, d->loc.line, 0,
                        "Display \"%s\": exrpixeltype \"%s\" is not half or float; writing "
                        "float", name, pt);
    } else if (q.one == 0) {
        if (!strcmp(fmt, "tiff")) {
            type = RY_PIX_FLOAT;
        } else if (!strcmp(fmt, "jpeg")) {
            ry_log_warn(log, name, 0, 0, "JPEG files hold 8-bit integers only; writing them%s",
                        has_depth ? ", which clamps depth to [0, 1] (OpenEXR or TIFF keep it "
                                    "float)" : "");
            q = (ry_quantize){255, 0, 255, 0.5f};
            type = RY_PIX_UINT8;
        } else {
            ry_log_warn(log, name, 0, 0, "%s files cannot hold floats; writing 16-bit integers%s",
                        fmt, has_depth ? ", which clamps depth to [0, 1] (OpenEXR or TIFF keep "
                                         "it float)" : "");
            q = (ry_quantize){65535, 0, 65535, 0};
            type = RY_PIX_UINT16;
        }
    } else {
        type = q.max > 255 || q.one > 255 ? RY_PIX_UINT16 : RY_PIX_UINT8;
        if (!strcmp(fmt, "jpeg") && type == RY_PIX_UINT16) {
            /* what the quantization asks, rescaled to the 8 bits JPEG has */
            ry_log_warn(log, name, 0, 0, "JPEG files hold 8-bit integers only; the quantization "
                        "to %g is written scaled to 255", q.max > q.one ? q.max : q.one);
            float k = 255 / (q.max > q.one ? q.max : q.one);
            q = (ry_quantize){q.one * k, q.min * k, q.max * k, q.dither};
            type = RY_PIX_UINT8;
        }
    }
    const char *names[MAX_CHANNELS];
    int alpha = -1, zc = -1;
    for (int c = 0; c < nch; c++) {
        names[c] = ch[c].name;
        if (ch[c].kind == 1) alpha = c;
        if (ch[c].kind == 2) zc = c;
    }
    /* PNG holds colour not multiplied by alpha.  Dividing here, in float,
     * keeps Quantize's meaning and every bit; over an Imager background
     * the colour is composited already and is stored as it is. */
    int unassociated = !strcmp(fmt, "png") && alpha >= 0;
    display_rows dr = {fb, opt, ch, nch, type, q, unassociated};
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
    spec.pixel_aspect = opt->pixel_aspect;
    spec.alpha_channel = alpha;
    spec.z_channel = zc;
    spec.type = type;
    spec.meta = meta;
    spec.nmeta = nmeta;
    spec.format = fmt;
    spec.threads = threads;
    spec.compression = ry_param_string(&d->params, "compression", NULL);
    spec.unassociated = unassociated;
    return ry_img_write_strips(name, &spec, fill_rows, &dr, err);
}

/* Display d's file name: the CLI's -o for the first, else the RIB's; NULL
 * for a display without one (it writes nothing). */
static const char *display_name(const ry_options *opt, int d, const char *primary_override)
{
    const char *name = d == 0 && primary_override ? primary_override : opt->displays[d].name;
    return name && *name ? name : NULL;
}

int ry_framebuf_needs_image_library(const ry_options *opt, const char *primary_override)
{
    for (int d = 0; d < opt->ndisplays; d++) {
        const char *name = display_name(opt, d, primary_override);
        if (name && ry_img_needs_library(name, format_of(&opt->displays[d], name)))
            return 1;
    }
    return 0;
}

int ry_framebuf_check_displays(const ry_framebuf *fb, const ry_options *opt,
                               const char *primary_override, ry_log *log, ry_err *err)
{
    for (int d = 0; d < opt->ndisplays; d++) {
        const ry_display *disp = &opt->displays[d];
        const char *name = display_name(opt, d, primary_override);
        if (!name)
            continue;
        for (int e = 0; e < d && d < 256; e++) { /* pairs: a frame has a few Displays */
            const char *other = display_name(opt, e, primary_override);
            if (other && !strcmp(other, name)) {
                char key[1100];
                snprintf(key, sizeof key, "samefile:%s", name);
                ry_log_warn_once(log, key, disp->loc.file, disp->loc.line, 0,
                                 "Display \"%s\" (mode \"%s\") names the file an earlier "
                                 "Display writes; the later one replaces it", name,
                                 disp->mode ? disp->mode : "rgba");
                break;
            }
        }
        const char *byext = format_of_ext(ext_of(name)), *bytype = format_of_type(disp->type);
        /* said for a RIB's own name only: -o out.png is how one asks for PNG */
        int from_cli = d == 0 && primary_override;
        if (byext && bytype && strcmp(byext, bytype) && !from_cli) {
            char key[1100];
            snprintf(key, sizeof key, "typeext:%s", name);
            ry_log_warn_once(log, key, disp->loc.file, disp->loc.line, 0,
                             "Display type \"%s\" and the name \"%s\" disagree; writing %s, "
                             "as the name's extension says", disp->type, name,
                             !strcmp(byext, "openexr") ? "OpenEXR"
                             : !strcmp(byext, "png")   ? "PNG"
                             : !strcmp(byext, "jpeg")  ? "JPEG"
                                                       : "TIFF");
        }
        const char *fmt = format_of(disp, name), *mode = disp->mode ? disp->mode : "rgba";
        chan ch[MAX_CHANNELS];
        int dup, nch = channels_of(fb, mode, ch, MAX_CHANNELS, &dup), rc = 0;
        /* what OpenImageIO would refuse only once the frame is rendered (PNG)
         * or cut without a word (JPEG keeps the first three) */
        if (!strcmp(fmt, "png") && nch > 4) {
            rc = ry_errf(err, RY_EINVAL, "Display \"%s\": mode \"%s\" makes %d channels, and "
                         "PNG holds at most 4; write the variables to an OpenEXR or TIFF "
                         "Display of their own", name, mode, nch);
        } else if (!strcmp(fmt, "jpeg") && nch > 3) {
            char key[1100];
            snprintf(key, sizeof key, "jpegchan:%s", name);
            ry_log_warn_once(log, key, disp->loc.file, disp->loc.line, 0,
                             "Display \"%s\": mode \"%s\" makes %d channels, and JPEG holds 3: "
                             "only the first three (%s %s %s) are written", name, mode, nch,
                             ch[0].name, ch[1].name, ch[2].name);
        }
        if (!rc)
            rc = ry_img_check_compression(name, fmt,
                                          ry_param_string(&disp->params, "compression", NULL), err);
        if (!rc)
            rc = ry_img_check_destination(name, err);
        if (rc && err && disp->loc.file && !from_cli) {
            /* the Display request's place first (not for a name -o gave) */
            char m[sizeof err->msg + 1100];
            snprintf(m, sizeof m, "%.1000s:%d: %s", disp->loc.file, disp->loc.line, err->msg);
            size_t n = strlen(m) < sizeof err->msg ? strlen(m) : sizeof err->msg - 1;
            memcpy(err->msg, m, n);
            err->msg[n] = 0;
        }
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
        const char *name = display_name(opt, d, primary_override);
        if (!name)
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
