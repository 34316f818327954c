// flow_cv.cpp - the extern "C" shim over OpenCV's dense optical flows (DIS of the video
// module; DeepFlow, dual TV-L1 and dense RLOF of contrib's optflow), its rectified
// semi-global stereo (calib3d) and a plane sweep over the known poses (imgproc's warps). Nothing else of OpenCV leaks into the library: grey 8-bit in,
// float flow out.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/calib3d.hpp>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>
#include "flow.h"

extern "C" void cv_threads(int n) {
    if (n > 0) cv::setNumThreads(n);
}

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

// Plane-sweep stereo over the known poses, as a flow: fronto-parallel planes of a's camera at
// inverse depths rho_k = k rho_max / (n - 1), k = 0 (the plane at infinity) .. n - 1. The plane
// n.X = 1 / rho maps a's pixel p to b by the homography H = K_b (R + rho t n^T) K_a^-1; b is
// warped into a's frame by each H and scored by the zero-mean NCC of win x win windows
// (box filters of a, b, a^2, b^2, ab). Per pixel the best plane wins and a parabola through its
// neighbours' scores refines rho by a fraction of a step; peaks at the range's ends, scores
// below min_ncc, windows not wholly inside b, and windows whose grey levels vary by less than
// 1 level (standard deviation) are left out. rho_max is where some pixel of a 9 x 9 grid over
// a moves max_disp pixels from its place at infinity, and n = max_disp + 1: a step moves no
// grid pixel by more than about one pixel (no such rho, as for cameras facing each other:
// no depth from the pair). Unlike rectification this needs no lateral baseline: a forward one
// only shrinks the parallax near the epipole.
extern "C" int cv_sweep_flow(const uint8_t *a, int wa, int ha, const double ka[4], const uint8_t *b, int wb, int hb,
                             const double kb[4], const double Rab[9], const double tab[3], int max_disp, int win,
                             double min_ncc, float *flow) {
    if (max_disp < 2 || win < 3) return -1;
    try {
        cv::Mat A8(ha, wa, CV_8UC1, const_cast<uint8_t *>(a)), B8(hb, wb, CV_8UC1, const_cast<uint8_t *>(b)), A, B;
        A8.convertTo(A, CV_32F, 1.0 / 255);
        B8.convertTo(B, CV_32F, 1.0 / 255);
        cv::Matx33d K1(ka[0], 0, ka[2] - 0.5, 0, ka[1], ka[3] - 0.5, 0, 0, 1), K2(kb[0], 0, kb[2] - 0.5, 0, kb[1], kb[3] - 0.5, 0, 0, 1);
        cv::Matx33d R(Rab), K1i = K1.inv(), M = K2 * R * K1i;   // p -> b at infinity
        cv::Vec3d e = K2 * cv::Vec3d(tab[0], tab[1], tab[2]);   // p -> b: M p + rho e (K1i p has z 1)
        // rho at which grid pixel p has moved D pixels: |x(rho) - x(0)| = rho |m| / (qz (qz + rho ez))
        // with q = M p, m = e_xy qz - q_xy ez, solved for rho
        double D = max_disp, rho_max = INFINITY;
        for (int gy = 0; gy < 9; gy++)
            for (int gx = 0; gx < 9; gx++) {
                cv::Vec3d q = M * cv::Vec3d((wa - 1) * gx / 8.0, (ha - 1) * gy / 8.0, 1);
                if (!(q[2] > 0)) continue;
                double mx = e[0] * q[2] - q[0] * e[2], my = e[1] * q[2] - q[1] * e[2], mn = std::sqrt(mx * mx + my * my);
                double den = mn - D * q[2] * e[2];
                if (den > 0) rho_max = std::min(rho_max, D * q[2] * q[2] / den);
            }
        if (!std::isfinite(rho_max)) {   // no pixel moves max_disp pixels in front of b: no depth from this pair
            for (size_t p = 0; p < (size_t)wa * ha * 2; p++) flow[p] = NAN;
            return 0;
        }
        int n = max_disp + 1;
        double step = rho_max / (n - 1);
        cv::Size bw(win, win);
        cv::Mat ma, maa, A2 = A.mul(A), ones(hb, wb, CV_32F, cv::Scalar(1));
        cv::boxFilter(A, ma, CV_32F, bw, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
        cv::boxFilter(A2, maa, CV_32F, bw, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
        size_t np = (size_t)wa * ha;
        std::vector<float> best(np, -2.f), left(np, -2.f), right(np, -2.f), prev(np, -2.f);
        std::vector<int> bestk(np, -1);
        const float var_min = (float)(1.0 / (255.0 * 255.0));
        cv::Mat Bw, Mw, mb, mbb, mab, mm, tmp;
        for (int k = 0; k < n; k++) {
            double rho = k * step;
            cv::Matx33d H = K2 * (R + rho * cv::Matx33d(0, 0, tab[0], 0, 0, tab[1], 0, 0, tab[2])) * K1i;
            cv::warpPerspective(B, Bw, cv::Mat(H), A.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
            cv::warpPerspective(ones, Mw, cv::Mat(H), A.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
            cv::boxFilter(Bw, mb, CV_32F, bw, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
            tmp = Bw.mul(Bw);
            cv::boxFilter(tmp, mbb, CV_32F, bw, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
            tmp = A.mul(Bw);
            cv::boxFilter(tmp, mab, CV_32F, bw, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
            cv::boxFilter(Mw, mm, CV_32F, bw, cv::Point(-1, -1), true, cv::BORDER_CONSTANT);
            for (int y = 0; y < ha; y++) {
                const float *pa = ma.ptr<float>(y), *paa = maa.ptr<float>(y), *pb = mb.ptr<float>(y), *pbb = mbb.ptr<float>(y),
                            *pab = mab.ptr<float>(y), *pm = mm.ptr<float>(y);
                for (int x = 0; x < wa; x++) {
                    size_t p = (size_t)y * wa + x;
                    float va = paa[x] - pa[x] * pa[x], vb = pbb[x] - pb[x] * pb[x], c = -2.f;
                    if (pm[x] > 0.999f && va > var_min && vb > var_min) c = (pab[x] - pa[x] * pb[x]) / std::sqrt(va * vb);
                    if (c > best[p]) { best[p] = c; bestk[p] = k; left[p] = prev[p]; right[p] = -2.f; }
                    else if (bestk[p] == k - 1) right[p] = c;
                    prev[p] = c;
                }
            }
        }
        for (int y = 0; y < ha; y++)
            for (int x = 0; x < wa; x++) {
                size_t p = (size_t)y * wa + x;
                float *f = flow + p * 2;
                f[0] = f[1] = NAN;
                int k = bestk[p];
                if (k <= 0 || k >= n - 1 || best[p] < min_ncc || left[p] < -1.5f || right[p] < -1.5f) continue;
                double l = left[p], c = best[p], r = right[p], den = l - 2 * c + r, d = den < 0 ? 0.5 * (l - r) / den : 0;
                d = std::max(-0.5, std::min(0.5, d));
                double rho = (k + d) * step;
                cv::Vec3d q = M * cv::Vec3d(x, y, 1) + rho * e;
                if (!(q[2] > 0)) continue;
                f[0] = (float)(q[0] / q[2] - x);
                f[1] = (float)(q[1] / q[2] - y);
            }
        return 0;
    } catch (const std::exception &) {
        return -1;
    }
}
