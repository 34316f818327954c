// image_oiio.cpp - extern "C" shim over OpenImageIO: read, write, resize. No logic beyond
// format conversion; errors go through tg_err.
#include "image.h"
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <cstdio>
#include <memory>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>
#include <unistd.h>

extern "C" int tg_err(const char *fmt, ...);

using namespace OIIO;

static std::string tmp_name(const char *path) {
    std::string p(path);
    size_t slash = p.find_last_of('/');
    std::string dir = slash == std::string::npos ? "" : p.substr(0, slash + 1);
    std::string base = slash == std::string::npos ? p : p.substr(slash + 1);
    return dir + ".tmp." + std::to_string(getpid()) + "." + base;
}

static int finish(const std::string &tmp, const char *path) {
    if (rename(tmp.c_str(), path) != 0) {
        unlink(tmp.c_str());
        return tg_err("cannot rename '%s' to '%s'", tmp.c_str(), path);
    }
    return 0;
}

extern "C" int image_size(const char *path, int *w, int *h) {
    auto in = ImageInput::open(path);
    if (!in) {
        std::string e = OIIO::geterror();
        return tg_err("cannot read image '%s': %s", path, e.c_str());
    }
    const ImageSpec &s = in->spec();
    *w = s.width; *h = s.height;
    in->close();
    return 0;
}

/* every message the reader and OIIO hold, one line; empty when there is none. A decoder's
 * warning (libjpeg's "Premature end of JPEG file" on a truncated stream, whose pixels are
 * then grey) counts: OIIO leaves it on the reader while read_image returns true. */
static std::string reader_errors(ImageInput *in) {
    std::string e = in ? in->geterror() : std::string();
    std::string g = OIIO::geterror();
    if (!g.empty()) e += (e.empty() ? "" : "; ") + g;
    for (char &c : e) if (c == '\n') c = ' ';
    while (!e.empty() && e.back() == ' ') e.pop_back();
    return e;
}

/* opens path (what names it in messages: "image", "label map"), checks its size and returns
 * the reader; NULL + tg_err on any failure */
static std::unique_ptr<ImageInput> open_checked(const char *path, const char *what) {
    OIIO::geterror();   /* a message left by an earlier call is not this file's */
    ImageSpec config;   /* the values as stored: an alpha channel is not multiplied in */
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = ImageInput::open(path, &config);
    if (!in) {
        std::string e = reader_errors(nullptr);
        tg_err("cannot read %s '%s': %s", what, path, e.empty() ? "unknown format" : e.c_str());
        return nullptr;
    }
    const ImageSpec &s = in->spec();
    if (s.width <= 0 || s.height <= 0 || s.nchannels <= 0 || s.nchannels > 64 || s.depth != 1 ||
        (long long)s.width * s.height > (1LL << 28)) {
        tg_err("cannot read %s '%s': unsupported size %dx%dx%d with %d channels", what, path, s.width, s.height,
               s.depth, s.nchannels);
        return nullptr;
    }
    return in;
}

/* decodes all of subimage 0 as type t into px; any error or warning fails it, naming path */
static int read_all(ImageInput *in, const char *path, const char *what, TypeDesc t, void *px) {
    const ImageSpec &s = in->spec();
    bool ok = in->read_image(0, 0, 0, s.nchannels, t, px);
    std::string e = reader_errors(in);
    if (!ok || !e.empty())
        return tg_err("cannot read %s '%s': %s", what, path, e.empty() ? "decoding failed" : e.c_str());
    return 0;
}

/* all channels of path as float (8/16-bit scaled to [0,1]); NULL + tg_err on any failure */
static float *read_float(const char *path, int *w, int *h, int *nch) {
    auto in = open_checked(path, "image");
    if (!in) return nullptr;
    const ImageSpec &s = in->spec();
    float *all = (float *)malloc((size_t)s.width * s.height * s.nchannels * sizeof(float));
    if (!all) { tg_err("out of memory reading '%s'", path); return nullptr; }
    if (read_all(in.get(), path, "image", TypeDesc::FLOAT, all) < 0) { free(all); return nullptr; }
    *w = s.width; *h = s.height; *nch = s.nchannels;
    return all;
}

extern "C" float *image_read_rgb(const char *path, int *w, int *h) {
    int iw, ih, nc;
    float *all = read_float(path, &iw, &ih, &nc);
    if (!all) return nullptr;
    size_t n = (size_t)iw * ih;
    float *rgb = (float *)malloc(n * 3 * sizeof(float));
    if (!rgb) { free(all); tg_err("out of memory reading '%s'", path); return nullptr; }
    /* grey (and grey + alpha) to three equal channels; an alpha channel is dropped */
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) rgb[3 * i + c] = all[i * nc + (nc >= 3 ? c : 0)];
    free(all);
    *w = iw; *h = ih;
    return rgb;
}

extern "C" int image_check(const char *path, int *w, int *h) {
    int iw, ih, nc;
    float *all = read_float(path, &iw, &ih, &nc);
    if (!all) return -1;
    free(all);
    *w = iw; *h = ih;
    return 0;
}

extern "C" int image_write(const char *path, int w, int h, int channels, int bits, const void *pixels) {
    std::string tmp = tmp_name(path);
    auto out = ImageOutput::create(path);
    if (!out) return tg_err("cannot write '%s': no writer for this file type", path);
    TypeDesc t = bits == 16 ? TypeDesc::UINT16 : TypeDesc::UINT8;
    ImageSpec spec(w, h, channels, t);
    spec.attribute("oiio:UnassociatedAlpha", 1);   /* written as given, as they are read */
    if (!out->open(tmp, spec) || !out->write_image(t, pixels) || !out->close()) {
        std::string e = out->geterror();
        unlink(tmp.c_str());
        return tg_err("cannot write '%s': %s", path, e.c_str());
    }
    return finish(tmp, path);
}

extern "C" int image_resize_file(const char *src, const char *dst, int w, int h) {
    int iw, ih, nc;
    float *all = read_float(src, &iw, &ih, &nc);   /* ImageBuf::read hides decoder warnings */
    if (!all) return -1;
    ImageBuf in(ImageSpec(iw, ih, nc, TypeDesc::FLOAT), all);
    ROI roi(0, w, 0, h, 0, 1, 0, nc);
    ImageBuf out = ImageBufAlgo::resize(in, "", 0.0f, roi);
    free(all);
    if (out.has_error()) {
        std::string e = out.geterror();
        return tg_err("cannot resize '%s': %s", src, e.c_str());
    }
    std::vector<unsigned char> px((size_t)w * h * nc);
    if (!out.get_pixels(roi, TypeDesc::UINT8, px.data()))
        return tg_err("cannot resize '%s': %s", src, out.geterror().c_str());
    return image_write(dst, w, h, nc, 8, px.data());
}

extern "C" uint16_t *image_read_labels(const char *path, int *w, int *h) {
    auto in = open_checked(path, "label map");
    if (!in) return nullptr;
    const ImageSpec &s = in->spec();
    if (s.nchannels != 1 || (s.format != TypeDesc::UINT16 && s.format != TypeDesc::UINT8)) {
        tg_err("'%s': a label map is one 8- or 16-bit channel (this has %d channels of %s)", path, s.nchannels,
               s.format.c_str());
        return nullptr;
    }
    size_t n = (size_t)s.width * s.height;
    uint16_t *lab = (uint16_t *)malloc(n * sizeof(uint16_t));
    if (!lab) { tg_err("out of memory reading '%s'", path); return nullptr; }
    std::vector<unsigned char> b8(s.format == TypeDesc::UINT8 ? n : 0);
    int rc = s.format == TypeDesc::UINT16 ? read_all(in.get(), path, "label map", TypeDesc::UINT16, lab)
                                          : read_all(in.get(), path, "label map", TypeDesc::UINT8, b8.data());
    if (rc < 0) { free(lab); return nullptr; }
    for (size_t i = 0; i < b8.size(); i++) lab[i] = b8[i];   /* raw values, not rescaled */
    *w = s.width; *h = s.height;
    return lab;
}
