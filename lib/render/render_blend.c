/* render_blend.c - which blend runs: the build's own (8 lanes on x86-64-v3) or, when
 * RenderCtx.blend_lanes asks for 16 and the CPU has AVX-512, the -march=x86-64-v4 copy of
 * render_blend_fwd.c and render_blend_bwd.c (render_blend.h). */
#include "render_blend.h"

#if defined(BLEND_PICK)
int blend_forward_base(RenderCtx *c, int n, const real bg[3], RenderOut *out);
int blend_backward_base(RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz);
int blend_forward_v4(RenderCtx *c, int n, const real bg[3], RenderOut *out);
int blend_backward_v4(RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz);
/* the CPU runs the AVX-512 subset of x86-64-v4 (valgrind's virtual CPU does not) */
static int cpu_v4(void) {
    static int ok = -1;
    if (ok < 0) {
        __builtin_cpu_init();
        ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512cd") &&
             __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
    }
    return ok;
}
int render_blend_lanes(const RenderCtx *c) { return c->blend_lanes == 16 && cpu_v4() ? 16 : VW; }
int blend_forward(RenderCtx *c, int n, const real bg[3], RenderOut *out) {
    return render_blend_lanes(c) == 16 ? blend_forward_v4(c, n, bg, out) : blend_forward_base(c, n, bg, out);
}
int blend_backward(RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz) {
    return render_blend_lanes(c) == 16 ? blend_backward_v4(c, n, bg, d_rgb, dz) : blend_backward_base(c, n, bg, d_rgb, dz);
}
#elif !defined(BLEND_V4)
int render_blend_lanes(const RenderCtx *c) { return VW; }
#endif
