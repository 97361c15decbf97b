// imgout_oiio.cpp: the C shim over OpenImageIO (see imgout.h).
//
// The only file that includes OpenImageIO headers.  Built as the shared
// object reyes_oiio.so and loaded by imgout.c on first use.  Every entry
// point is extern "C" and catches everything, so no C++ exception crosses
// into C.
#include "imgout.h"

#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <unistd.h>

using namespace OIIO;

static TypeDesc oiio_type(ry_pixtype t)
{
    switch (t) {
    case RY_PIX_UINT8: return TypeDesc::UINT8;
    case RY_PIX_UINT16: return TypeDesc::UINT16;
    case RY_PIX_HALF: return TypeDesc::HALF;
    default: return TypeDesc::FLOAT;
    }
}

static TypeDesc buffer_type(ry_pixtype t)
{
    return t == RY_PIX_HALF ? TypeDesc::FLOAT : oiio_type(t);
}

extern "C" int ry_img_write_strips_oiio(const char *path, const char *tmp,
                                        const ry_img_spec *spec, ry_img_fill_fn fill, void *ud,
                                        ry_err *err);
extern "C" int ry_img_read_oiio(const char *path, int *w, int *h, int *nch, float **pixels,
                                ry_err *err);

static int write_image(const char *path, const char *tmp, const ry_img_spec *spec,
                       ry_img_fill_fn fill, void *ud, ry_err *err)
{
    if (spec->width <= 0 || spec->height <= 0 || spec->nchannels <= 0)
        return ry_errf(err, RY_EINVAL, "%s: bad image size %dx%dx%d", path, spec->width,
                       spec->height, spec->nchannels);
    auto out = ImageOutput::create(spec->format ? std::string(spec->format) : std::string(path));
    if (!out)
        return ry_errf(err, RY_EIO, "%s: cannot write this image format (%s)", path,
                       OIIO::geterror().c_str());
    ImageSpec s(spec->width, spec->height, spec->nchannels, oiio_type(spec->type));
    if (spec->full_width > 0) {
        s.full_width = spec->full_width;
        s.full_height = spec->full_height;
        s.x = spec->x_origin;
        s.y = spec->y_origin;
        s.full_x = s.full_y = 0;
    }
    if (spec->channel_names) {
        s.channelnames.clear();
        for (int c = 0; c < spec->nchannels; c++)
            s.channelnames.push_back(spec->channel_names[c]);
    }
    s.alpha_channel = spec->alpha_channel;
    s.z_channel = spec->z_channel;
    for (int k = 0; k < spec->nmeta; k++)
        s.attribute(spec->meta[k].key, spec->meta[k].value);
    if (spec->compression)
        s.attribute("compression", spec->compression);
    // Without this, OpenImageIO divides a PNG's colour by alpha itself, on
    // the quantized integers: a Quantize "one" other than 255 scaled the
    // colour by 255/one, and low-alpha edges lost most of their bits.
    if (spec->unassociated)
        s.attribute("oiio:UnassociatedAlpha", 1);
    if (spec->pixel_aspect > 0 && spec->pixel_aspect != 1)
        s.attribute("PixelAspectRatio", spec->pixel_aspect);
    if (!out->open(tmp, s))
        return ry_errf(err, RY_EIO, "%s: cannot open for writing: %s", path,
                       out->geterror().c_str());
    // Strips of rows: never a copy of the whole image, on our side or OIIO's.
    const int strip = 64;
    size_t es = buffer_type(spec->type).size();
    size_t rowbytes = (size_t)spec->width * spec->nchannels * es;
    std::unique_ptr<unsigned char[]> buf(new unsigned char[rowbytes * strip]);
    bool ok = true;
    for (int y0 = 0; ok && y0 < spec->height; y0 += strip) {
        int n = spec->height - y0 < strip ? spec->height - y0 : strip;
        if (fill(ud, y0, n, buf.get()) != 0) {
            out->close();
            return ry_errf(err, RY_ENOMEM, "%s: could not prepare rows %d-%d", path, y0, y0 + n - 1);
        }
        ok = out->write_scanlines(s.y + y0, s.y + y0 + n, 0, buffer_type(spec->type), buf.get());
    }
    std::string why = ok ? "" : out->geterror();
    ok = out->close() && ok;
    if (!ok)
        return ry_errf(err, RY_EIO, "%s: write failed: %s", path,
                       why.empty() ? out->geterror().c_str() : why.c_str());
    return 0;
}

extern "C" int ry_img_write_strips_oiio(const char *path, const char *tmp,
                                        const ry_img_spec *spec, ry_img_fill_fn fill, void *ud,
                                        ry_err *err)
{
    try {
        return write_image(path, tmp, spec, fill, ud, err);
    } catch (const std::exception &e) {
        return ry_errf(err, RY_EINTERNAL, "%s: OpenImageIO: %s", path, e.what());
    } catch (...) {
        return ry_errf(err, RY_EINTERNAL, "%s: OpenImageIO failed", path);
    }
}

static int read_image(const char *path, int *w, int *h, int *nch, float **pixels, ry_err *err)
{
    auto in = ImageInput::open(path);
    if (!in)
        return ry_errf(err, RY_EIO, "%s: cannot read image: %s", path, OIIO::geterror().c_str());
    const ImageSpec &s = in->spec();
    size_t n = (size_t)s.width * s.height * s.nchannels;
    if (s.width <= 0 || s.height <= 0 || s.nchannels <= 0 || n > ((size_t)1 << 32))
        return ry_errf(err, RY_EINVAL, "%s: unreasonable image size", path);
    float *buf = (float *)malloc(n * sizeof(float));
    if (!buf)
        return ry_errf(err, RY_ENOMEM, "%s: out of memory", path);
    if (!in->read_image(0, 0, 0, s.nchannels, TypeDesc::FLOAT, buf)) {
        free(buf);
        return ry_errf(err, RY_EIO, "%s: %s", path, in->geterror().c_str());
    }
    *w = s.width;
    *h = s.height;
    *nch = s.nchannels;
    *pixels = buf;
    return 0;
}

extern "C" int ry_img_read_oiio(const char *path, int *w, int *h, int *nch, float **pixels, ry_err *err)
{
    try {
        return read_image(path, w, h, nch, pixels, err);
    } catch (const std::exception &e) {
        return ry_errf(err, RY_EINTERNAL, "%s: OpenImageIO: %s", path, e.what());
    } catch (...) {
        return ry_errf(err, RY_EINTERNAL, "%s: OpenImageIO failed", path);
    }
}
