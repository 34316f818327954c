// flow_cv.cpp - the extern "C" shim over OpenCV's dense optical flows (DIS of the video
// module; DeepFlow, dual TV-L1 and dense RLOF of contrib's optflow) and its rectified
// semi-global stereo (calib3d). Nothing else of OpenCV leaks into the library: grey 8-bit in,
// float flow out.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/calib3d.hpp>
#include <cmath>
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

// Stereo on the pair rectified with the known poses, as a flow: stereoRectify (COLMAP's
// pixel centres at +0.5 become OpenCV's integer ones), the rectifying remaps, StereoSGBM with
// its left-right check (disp12MaxDiff 1) and speckle filter, and each disparity mapped back
// through the rectifying rotations to the pixel of b it matches. The rectified pair is turned
// (transposed for a vertical baseline, mirrored when a is the right camera) so that SGBM sees
// a left image a and disparities d >= 0 with x_b = x_a - d.
extern "C" int cv_stereo_flow(const uint8_t *a, int wa, int ha, const double ka[4], const uint8_t *b, int wb, int hb,
                              const double kb[4], const double Rab[9], const double tab[3], int max_disp, int block,
                              int speckle, float *flow) {
    try {
        cv::Mat A(ha, wa, CV_8UC1, const_cast<uint8_t *>(a)), B(hb, wb, CV_8UC1, const_cast<uint8_t *>(b));
        cv::Mat K1 = (cv::Mat_<double>(3, 3) << ka[0], 0, ka[2] - 0.5, 0, ka[1], ka[3] - 0.5, 0, 0, 1);
        cv::Mat K2 = (cv::Mat_<double>(3, 3) << kb[0], 0, kb[2] - 0.5, 0, kb[1], kb[3] - 0.5, 0, 0, 1);
        cv::Mat R(3, 3, CV_64F, const_cast<double *>(Rab)), T(3, 1, CV_64F, const_cast<double *>(tab));
        cv::Mat R1, R2, P1, P2, Q, D = cv::Mat::zeros(1, 5, CV_64F);
        cv::Size sz(wa, ha);
        cv::Size rs = sz;               // alpha 1: every pixel of a stays in the rectified image
        cv::stereoRectify(K1, D, K2, D, sz, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 1, rs);
        cv::Mat m1x, m1y, m2x, m2y, Ar, Br, Ma, Mb, ones_a(ha, wa, CV_8UC1, cv::Scalar(255)), ones_b(hb, wb, CV_8UC1, cv::Scalar(255));
        cv::initUndistortRectifyMap(K1, D, R1, P1, rs, CV_32FC1, m1x, m1y);
        cv::initUndistortRectifyMap(K2, D, R2, P2, rs, CV_32FC1, m2x, m2y);
        cv::remap(A, Ar, m1x, m1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
        cv::remap(B, Br, m2x, m2y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
        cv::remap(ones_a, Ma, m1x, m1y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
        cv::remap(ones_b, Mb, m2x, m2y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
        // the baseline's axis and sign: P2 = [Kr | Kr r] with r the offset of b in a's rectified frame
        bool vertical = std::fabs(P2.at<double>(1, 3)) > std::fabs(P2.at<double>(0, 3));
        double off = vertical ? P2.at<double>(1, 3) : P2.at<double>(0, 3);
        bool mirror = off > 0;          // b on the left (or above) of a: x_b = x_a + d
        auto turn = [&](cv::Mat &m) {
            if (vertical) { cv::Mat t; cv::transpose(m, t); m = t; }
            if (mirror) { cv::Mat f; cv::flip(m, f, 1); m = f; }
        };
        turn(Ar); turn(Br); turn(Ma); turn(Mb);
        int W = Ar.cols, H = Ar.rows;
        int nd = ((max_disp + 15) / 16) * 16;
        if (nd < 16) nd = 16;
        // OpenCV's suggested smoothness penalties for one channel, uniqueness 10%, the
        // left-right check at 1 pixel, speckles of up to `speckle` pixels within 2 removed
        cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, nd, block, 8 * block * block, 32 * block * block,
                                                              1, 63, 10, speckle, 2, cv::StereoSGBM::MODE_SGBM);
        // SGBM leaves the first nd columns without a disparity: both images get nd columns of
        // black in front
        cv::Mat Ap, Bp, disp;
        cv::copyMakeBorder(Ar, Ap, 0, 0, nd, 0, cv::BORDER_CONSTANT, 0);
        cv::copyMakeBorder(Br, Bp, 0, 0, nd, 0, cv::BORDER_CONSTANT, 0);
        sgbm->compute(Ap, Bp, disp);                       // CV_16S, 4 fractional bits
        disp = disp(cv::Rect(nd, 0, W, H));
        cv::Mat Kr = P1(cv::Rect(0, 0, 3, 3)).clone(), Kri = Kr.inv(), R2t = R2.t();
        const double *kr = Kri.ptr<double>(), *r1 = R1.ptr<double>(), *r2t = R2t.ptr<double>(), *P = Kr.ptr<double>();
        for (int y = 0; y < ha; y++)
            for (int x = 0; x < wa; x++) {
                float *f = flow + ((size_t)y * wa + x) * 2;
                f[0] = f[1] = NAN;
                // a's pixel -> its rectified pixel (u, v) -> the turned image's (tu, tv)
                double r0 = (x - K1.at<double>(0, 2)) / K1.at<double>(0, 0), r1v = (y - K1.at<double>(1, 2)) / K1.at<double>(1, 1);
                double q[3] = {r1[0] * r0 + r1[1] * r1v + r1[2], r1[3] * r0 + r1[4] * r1v + r1[5], r1[6] * r0 + r1[7] * r1v + r1[8]};
                if (!(q[2] > 0)) continue;
                double u = P[0] * q[0] / q[2] + P[2], v = P[4] * q[1] / q[2] + P[5];
                double tu = vertical ? v : u, tv = vertical ? u : v;
                if (mirror) tu = W - 1 - tu;
                int iu = (int)std::lround(tu), iv = (int)std::lround(tv);
                if (iu < 0 || iv < 0 || iu >= W || iv >= H || !Ma.at<uint8_t>(iv, iu)) continue;
                short ds = disp.at<short>(iv, iu);
                if (ds < 0) continue;                      // no disparity (invalid: minDisparity - 1, x16)
                double d = ds / 16.0, bu = tu - d;
                int ib = (int)std::lround(bu);
                if (ib < 0 || ib >= W || !Mb.at<uint8_t>(iv, ib)) continue;
                // back: the turned right pixel (bu, tv) -> b's rectified pixel -> b's pixel
                double su = mirror ? W - 1 - bu : bu;
                double bu2 = vertical ? tv : su, bv2 = vertical ? su : tv;
                double rr[3] = {kr[0] * bu2 + kr[1] * bv2 + kr[2], kr[3] * bu2 + kr[4] * bv2 + kr[5], 1};
                double p[3] = {r2t[0] * rr[0] + r2t[1] * rr[1] + r2t[2] * rr[2], r2t[3] * rr[0] + r2t[4] * rr[1] + r2t[5] * rr[2],
                               r2t[6] * rr[0] + r2t[7] * rr[1] + r2t[8] * rr[2]};
                if (!(p[2] > 0)) continue;
                double xb = K2.at<double>(0, 0) * p[0] / p[2] + K2.at<double>(0, 2), yb = K2.at<double>(1, 1) * p[1] / p[2] + K2.at<double>(1, 2);
                f[0] = (float)(xb - x);
                f[1] = (float)(yb - y);
            }
        return 0;
    } catch (const std::exception &) {
        return -1;
    }
}
