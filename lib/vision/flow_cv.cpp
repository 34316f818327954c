// flow_cv.cpp - the extern "C" shim over OpenCV's dense optical flows (DIS of the video
// module; DeepFlow, dual TV-L1 and dense RLOF of contrib's optflow). Nothing else of OpenCV
// leaks into the library: grey 8-bit in, float flow out.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/optflow.hpp>
#include <cstring>
#include "flow.h"

extern "C" int cv_flow_dense(int method, const uint8_t *a, const uint8_t *b, int w, int h, int preset, float *flow) {
    try {
        cv::Mat A(h, w, CV_8UC1, const_cast<uint8_t *>(a)), B(h, w, CV_8UC1, const_cast<uint8_t *>(b)), F;
        if (method == FLOW_DIS) {
            int p = preset == 0 ? cv::DISOpticalFlow::PRESET_ULTRAFAST
                  : preset == 1 ? cv::DISOpticalFlow::PRESET_FAST : cv::DISOpticalFlow::PRESET_MEDIUM;
            cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(p);
            if (preset >= 3) dis->setFinestScale(0);   // full-resolution patches
            dis->calc(A, B, F);
        } else if (method == FLOW_DEEPFLOW) {
            cv::optflow::createOptFlow_DeepFlow()->calc(A, B, F);
        } else if (method == FLOW_TVL1) {
            cv::optflow::createOptFlow_DualTVL1()->calc(A, B, F);
        } else if (method == FLOW_RLOF) {              // dense RLOF takes 3-channel images
            cv::Mat A3, B3;
            cv::cvtColor(A, A3, cv::COLOR_GRAY2BGR);
            cv::cvtColor(B, B3, cv::COLOR_GRAY2BGR);
            cv::optflow::calcOpticalFlowDenseRLOF(A3, B3, F);
        } else return -1;
        if (F.type() != CV_32FC2 || F.rows != h || F.cols != w) return -1;
        for (int y = 0; y < h; y++) std::memcpy(flow + (size_t)y * w * 2, F.ptr<float>(y), (size_t)w * 2 * sizeof(float));
        return 0;
    } catch (const std::exception &) {
        return -1;
    }
}
