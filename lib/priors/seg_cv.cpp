// seg_cv.cpp - extern "C" shim over OpenCV: DNN inference of a segmentation network and
// ximgproc graph segmentation. 8-bit RGB in, labels out; everything else is in lib/*.c.
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/segmentation.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <cstring>
#include <string>
#include <vector>
extern "C" {
#include "seg.h"
}

struct SegNet { cv::dnn::Net net; std::string path; };

extern "C" SegNet *seg_net_open(const char *model, const char *config) {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);   // errors come back as messages
    try {
        SegNet *s = new SegNet;
        s->net = cv::dnn::readNet(model, config ? config : "");
        s->path = model;
        if (s->net.empty()) { delete s; tg_err("cannot load network '%s': OpenCV DNN read an empty network", model); return nullptr; }
        s->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
        s->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
        return s;
    } catch (const cv::Exception &e) {
        tg_err("cannot load network '%s': %s", model, e.what());
    } catch (const std::exception &e) {
        tg_err("cannot load network '%s': %s", model, e.what());
    }
    return nullptr;
}

extern "C" void seg_net_close(SegNet *s) { delete s; }

extern "C" int seg_net_run(SegNet *s, const SegNetOpts *o, const uint8_t *rgb, int w, int h, uint16_t *labels, int *n_classes) {
    if (o->in_w <= 0 || o->in_h <= 0 || o->in_w > 8192 || o->in_h > 8192)
        return tg_err("network input size %dx%d is not in 1..8192", o->in_w, o->in_h);
    try {
        cv::Mat img(h, w, CV_8UC3, const_cast<uint8_t *>(rgb));
        // blobFromImage subtracts the mean before swapping the planes: give it in the input's
        // (R, G, B) order whatever order the network takes
        cv::Scalar mean = o->bgr ? cv::Scalar(o->mean[2], o->mean[1], o->mean[0]) : cv::Scalar(o->mean[0], o->mean[1], o->mean[2]);
        cv::Mat blob = cv::dnn::blobFromImage(img, o->scale, cv::Size(o->in_w, o->in_h), mean, o->bgr != 0, false, CV_32F);
        s->net.setInput(blob);
        cv::Mat out = s->net.forward();
        if (out.dims != 4 || out.size[0] != 1 || out.size[1] < 1 || out.size[1] > 4096 || out.type() != CV_32F)
            return tg_err("'%s': expected float class scores of shape (1, C <= 4096, H, W), got %d dimensions", s->path.c_str(), out.dims);
        int C = out.size[1], oh = out.size[2], ow = out.size[3];
        std::vector<float> best((size_t)w * h, -INFINITY);
        cv::Mat up;
        for (int c = 0; c < C; c++) {
            cv::Mat plane(oh, ow, CV_32F, out.ptr<float>(0, c));
            cv::resize(plane, up, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
            for (int y = 0; y < h; y++) {
                const float *p = up.ptr<float>(y);
                for (int x = 0; x < w; x++) {
                    size_t i = (size_t)y * w + x;
                    if (c == 0 || p[x] > best[i]) { best[i] = p[x]; labels[i] = (uint16_t)c; }
                }
            }
        }
        *n_classes = C;
        return 0;
    } catch (const cv::Exception &e) {
        return tg_err("'%s' failed on input %dx%d (is --input-size one this network takes?): %s", s->path.c_str(), o->in_w, o->in_h, e.what());
    } catch (const std::exception &e) {
        return tg_err("'%s' failed on input %dx%d: %s", s->path.c_str(), o->in_w, o->in_h, e.what());
    }
}

extern "C" int seg_graph_segments(const uint8_t *rgb, int w, int h, double sigma, double k, int min_size, int32_t *seg) {
    try {
        cv::Mat img(h, w, CV_8UC3, const_cast<uint8_t *>(rgb)), out;
        auto gs = cv::ximgproc::segmentation::createGraphSegmentation(sigma, (float)k, min_size);
        gs->processImage(img, out);
        if (out.type() != CV_32S || out.rows != h || out.cols != w) return tg_err("graph segmentation returned an unexpected map");
        int n = 0;
        for (int y = 0; y < h; y++) {
            const int32_t *p = out.ptr<int32_t>(y);
            std::memcpy(seg + (size_t)y * w, p, sizeof(int32_t) * w);
            for (int x = 0; x < w; x++) if (p[x] + 1 > n) n = p[x] + 1;
        }
        return n;
    } catch (const cv::Exception &e) {
        return tg_err("graph segmentation failed: %s", e.what());
    }
}
