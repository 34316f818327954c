/* loss.h - photometric loss of 3DGS: (1 - l) L1 + l (1 - SSIM), l = 0.2, with its gradient.
 * SSIM (Wang et al. 2004) as the reference computes it: 11x11 Gaussian window, sigma 1.5,
 * zero padding ("same" convolution), C1 = 0.01^2, C2 = 0.03^2, mean over channels and pixels.
 * Images are planar [3,h,w] `real`. */
#ifndef TG_LOSS_H
#define TG_LOSS_H
#include "core.h"

#define SSIM_WIN 11

typedef struct {
    int w, h, threads;
    real win[SSIM_WIN];
    real *mu2, *e22, *tmp, *da, *db, *dc;  /* [3,h,w] scratch */
    double *rowsum;             /* [3h] the SSIM map's row sums */
    int wcap;                   /* widths up to this fit the band buffers */
    real *band;                 /* [threads][SSIM_FIELDS][SSIM_BAND + SSIM_WIN - 1][wcap + ...] */
} LossCtx;

/* the blurs of the training loss run in bands of SSIM_BAND output rows per channel: a thread
 * blurs horizontally the rows its band needs (band + 10 halo rows, kept in cache), then
 * vertically, for up to SSIM_FIELDS images at once, and uses the band's output while it is
 * in cache (the SSIM map, the gradient) */
#define SSIM_BAND 32
#define SSIM_FIELDS 3

int loss_init(LossCtx *l, int w, int h, int threads);
void loss_free(LossCtx *l);

/* Blur with the normalized separable Gaussian window, zero padding; nch planes [h,w]. */
void ssim_blur(const LossCtx *l, const real *in, real *out, int nch);
/* The same blur of nf <= SSIM_FIELDS images [3,h,w] at once, banded: out[f] = G*(a[f] b[f]),
 * or G*a[f] where b[f] is NULL. Equal to ssim_blur of the product image, bit for bit. */
void ssim_blur_fields(const LossCtx *l, int nf, const real *const a[], const real *const b[], real *const out[]);

/* Precomputable statistics of the target image: mu2 = G*y, e22 = G*(y^2); each [3,h,w]. */
void ssim_target_stats(LossCtx *l, const real *gt, real *mu2, real *e22);

/* Mean SSIM of img against gt. If d_img != NULL, ADDS scale * dSSIM/dimg to it.
 * gt_mu/gt_e2 may be NULL (computed here). */
double ssim_forward_backward(LossCtx *l, const real *img, const real *gt, const real *gt_mu,
                             const real *gt_e2, real *d_img, real scale);

/* L1 mean; if d_img != NULL ADDS scale * dL1/dimg (sign / N) */
double l1_forward_backward(int n, const real *img, const real *gt, real *d_img, real scale);

/* The training loss (1-lambda) L1 + lambda (1 - SSIM); writes (not adds) d_img. */
double photometric_loss(LossCtx *l, const real *img, const real *gt, const real *gt_mu,
                        const real *gt_e2, real lambda, real *d_img, double *l1, double *ssim);

/* The depth loss against a target depth map t [npix] (t_p = 0: no target at p):
 * L = lambda / m sum_{t_p > 0} |D_p - A_p t_p| / t_p over the m pixels with a target, where
 * D = sum_i w_i z_i and A = sum_i w_i are the render's depth and alpha: the relative error of
 * the expected depth D / A, weighted by A. If dD and dA [npix] are not NULL, ADDS dL/dD and
 * dL/dA to them (render.h's DepthTerm). Returns L (0 without targets). */
double depth_l1_forward_backward(size_t npix, const real *D, const real *A, const real *t, real lambda, real *dD, real *dA);

/* The depth spread regularizer: with the render's D = sum_i w_i z_i, A = sum_i w_i and
 * S = sum_i w_i z_i^2 per pixel (the blended Gaussians' view-space depths z_i and weights
 * w_i), L = lambda / npix sum_p A_p cv_p^2, where cv^2 = S A / D^2 - 1 >= 0 is the squared
 * coefficient of variation of the depths along the pixel's ray (their variance over their
 * mean squared, by the weights): two layers of equal weight at depths z and 2z give 1/9,
 * a single one 0. Weighted by A, it goes to 0 with a ray's alpha; pixels with A = 0 add 0.
 * Scale-free, so one weight serves every scene. If dD, dA, dS [npix] are not NULL, ADDS
 * dL/dD, dL/dA and dL/dS to them (render.h's DepthTerm). */
double spread_forward_backward(size_t npix, const real *D, const real *A, const real *S, real lambda, real *dD, real *dA,
                               real *dS);

/* The binocular warp loss (Binocular3DGS, Han et al. 2024): V [3,h,w] is the render of a
 * virtual camera, the training camera moved by b along its own x axis; warped back with
 * the training render's expected depth z = D / A, pixel (x, y) takes V at (x - fxb / z, y)
 * (fxb = fx b), linear between the two columns. L = lambda / (3 m) sum over channels and
 * the m pixels with A >= 0.5, z > 0 and the sample inside the row, of |V(x - fxb / z, y) -
 * gt(x, y)|. With dV [3,h,w] (written) and dD, dA [h,w] (added to: the chain through
 * z = D / A) not NULL, its gradients. Returns L (0 when no pixel counts). */
double warp_l1_forward_backward(int w, int h, const real *V, const real *D, const real *A, const real *gt, double fxb,
                                real lambda, real *dV, real *dD, real *dA);

/* The multi-view photometric loss: another training view o of the scene, as the render's
 * camera sees it. A point z r of the render's camera space (r = ((x + 0.5 - cx) / fx,
 * (y + 0.5 - cy) / fy, 1) at pixel (x, y), z its depth) is M z r + c in o's camera space. */
typedef struct {
    const real *rgb;            /* [3,h,w] o's image */
    int w, h;
    double M[9], c[3];          /* row-major: R_o R^T, t_o - R_o R^T t */
    double fx, fy, cx, cy;      /* o's intrinsics */
} MvView;
/* Pixel p of the render (expected depth z = D / A, counted where A >= 0.5 and z > 0) lands in
 * view o at z_o = (M z r + c)_z > 0.2 and (u, v) = (fx X / z_o + cx - 0.5, fy Y / z_o + cy - 0.5),
 * pixel centres at integers; inside o's pixel centres its colour there is bilinear. r_o(p) =
 * (1/3) sum_c |o(u, v)_c - gt_c(p)|, and the per-pixel minimum over the views that see p
 * (the occlusion rule of self-supervised depth: a pixel hidden in one view is matched in
 * another), truncated at tau (an occluded or unmatched pixel stops pulling): L = lambda /
 * (w h) sum_p min(tau, min_o r_o(p)) over the pixels some view sees (a mean over the render's
 * pixels, those no view sees adding 0). With dD, dA [h,w] not NULL, ADDS dL/dD and dL/dA
 * (the chain through z = D / A and (u, v)). The same value at every thread count. */
double mv_l1_forward_backward(int w, int h, const real *D, const real *A, const real *gt, double fx, double fy,
                              double cx, double cy, const MvView *v, int nv, real tau, real lambda, real *dD, real *dA,
                              int threads);

/* The needle regularizer: per Gaussian with log-scales sorted l1 >= l2 >= l3 (ties by axis
 * order), L = lambda / n sum_i max(0, l1 - l2 - log r). A Gaussian whose longest axis is more
 * than r times its middle one pays for the excess in log units: needles do (in a training
 * view a needle along the ray draws a dot, and a smear in any other view), flat discs and
 * round Gaussians do not. The constant slope pulls an extreme needle as much as a mild
 * one. If d_logscale != NULL, ADDS dL/dl [n,3] (+lambda / n on l1, -lambda / n on l2). Also
 * *count (if not NULL): how many pay. The same value at every thread count. */
double needle_reg(int n, const real *logscale, real lambda, double log_r, real *d_logscale, long *count, int threads);

/* The ray-extent regularizer: per Gaussian i that the camera at campos projects (radius[i] > 0;
 * radius NULL: all), with d the unit ray from campos to its centre, a = d^T Sigma d its
 * variance along the ray and b = sum_j s_j^2 |r_j x d|^2 its variance across it (two
 * directions), L = lambda / n sum_i max(0, 0.5 log(a / (b / 2)) - log rho): a Gaussian whose
 * standard deviation along the ray is more than rho times its mean one across pays for the
 * excess in log units. From the camera it draws a dot or a short stroke, from the side a
 * streak. Depends on the log-scales only: d and the rotation are held (the term reshapes a
 * Gaussian along its own axes, it does not turn or move it); the constant slope pulls an
 * extreme one as much as a mild one. If d_logscale != NULL, ADDS dL/dl [n,3]. Also *count
 * (if not NULL): how many pay. The same value at every thread count. */
double ray_reg(int n, const real *mean, const real *logscale, const real *rot, const int *radius, const real campos[3],
               real lambda, double log_rho, real *d_logscale, long *count, int threads);

/* Opacity entropy (paper Eq. 16): lambda * mean_i H(o_i), H(o) = -[o log o + (1-o) log(1-o)],
 * o = sigmoid(logit). The logs are log-sigmoids of the logit (log o = -softplus(-x),
 * log(1-o) = -softplus(x)), which is what clamping o away from 0 and 1 before the log
 * aims at, without a flat region: value and gradient dH/dx = -x o (1-o) are finite for
 * every finite x (and NaN for a logit of +-inf or NaN). If d_logit != NULL, ADDS
 * lambda * dmean/dlogit. Returns the loss: the same value at any thread count. */
double opacity_entropy(int n, const real *logit, real lambda, real *d_logit, int threads);
/* the gradient alone, of n Gaussians of a set whose mean has weight w = lambda / N: ADDS
 * w dH/dx to d_logit[0..n) (the train step's fused Adam sink calls it per run of rows; the
 * same bits as opacity_entropy's gradient) */
void opacity_entropy_grad(int n, const real *logit, double w, real *d_logit);
#endif
