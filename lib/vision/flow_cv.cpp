// flow_cv.cpp - the extern "C" shim over OpenCV's DIS optical flow (video module).
// Nothing else of OpenCV leaks into the library: grey 8-bit in, float flow out.
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>
#include <cstring>
#include "flow.h"

extern "C" int cv_flow_dis(const uint8_t *a, const uint8_t *b, int w, int h, int preset, float *flow) {
    try {
        cv::Mat A(h, w, CV_8UC1, const_cast<uint8_t *>(a)), B(h, w, CV_8UC1, const_cast<uint8_t *>(b));
        int p = preset == 0 ? cv::DISOpticalFlow::PRESET_ULTRAFAST
              : preset == 1 ? cv::DISOpticalFlow::PRESET_FAST : cv::DISOpticalFlow::PRESET_MEDIUM;
        cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(p);
        if (preset >= 3) dis->setFinestScale(0);   // full-resolution patches
        cv::Mat F;
        dis->calc(A, B, F);
        if (F.type() != CV_32FC2 || F.rows != h || F.cols != w) return -1;
        for (int y = 0; y < h; y++) std::memcpy(flow + (size_t)y * w * 2, F.ptr<float>(y), (size_t)w * 2 * sizeof(float));
        return 0;
    } catch (const std::exception &) {
        return -1;
    }
}
