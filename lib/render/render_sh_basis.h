/* render_sh_basis.h - the real SH basis of degree <= 3 and its derivatives, written once for
 * any number type: included by render_project.c with SHB_T = real (one Gaussian) and by
 * render_project_v8.c with SHB_T = an 8-float vector (eight Gaussians, GCC vector
 * extensions, where a scalar constant times a vector broadcasts). Define SHB_T, its element
 * type SHB_S (the type of the constants) and SHB_FN before including. Constants and signs are the reference's (sh_utils / forward.cu).
 *
 * SHB_FN(deg, x, y, z, b, db): b[0..(deg+1)^2) = basis at the unit direction (x, y, z);
 * if db != NULL, db[k][a] = d b[k] / d(x, y, z)[a] (all 16 rows written, zero above deg). */
#ifndef SHB_T
#error "define SHB_T and SHB_FN before including render_sh_basis.h"
#endif
static void SHB_FN(int deg, SHB_T x, SHB_T y, SHB_T z, SHB_T b[16], SHB_T db[16][3]) {
    const SHB_S C0 = (SHB_S)0.28209479177387814, C1 = (SHB_S)0.4886025119029199;
    const SHB_S C2[5] = {(SHB_S)1.0925484305920792, (SHB_S)-1.0925484305920792, (SHB_S)0.31539156525252005,
                         (SHB_S)-1.0925484305920792, (SHB_S)0.5462742152960396};
    const SHB_S C3[7] = {(SHB_S)-0.5900435899266435, (SHB_S)2.890611442640554, (SHB_S)-0.4570457994644658,
                         (SHB_S)0.3731763325901154, (SHB_S)-0.4570457994644658, (SHB_S)1.445305721320277,
                         (SHB_S)-0.5900435899266435};
    SHB_T zero = x - x;
    b[0] = zero + C0;
    if (db) for (int k = 0; k < 16; k++) db[k][0] = db[k][1] = db[k][2] = zero;
    if (deg < 1) return;
    b[1] = -C1 * y; b[2] = C1 * z; b[3] = -C1 * x;
    if (db) { db[1][1] = zero - C1; db[2][2] = zero + C1; db[3][0] = zero - C1; }
    if (deg < 2) return;
    SHB_T xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
    b[4] = C2[0] * xy; b[5] = C2[1] * yz; b[6] = C2[2] * (2 * zz - xx - yy);
    b[7] = C2[3] * xz; b[8] = C2[4] * (xx - yy);
    if (db) {
        db[4][0] = C2[0] * y; db[4][1] = C2[0] * x;
        db[5][1] = C2[1] * z; db[5][2] = C2[1] * y;
        db[6][0] = -2 * C2[2] * x; db[6][1] = -2 * C2[2] * y; db[6][2] = 4 * C2[2] * z;
        db[7][0] = C2[3] * z; db[7][2] = C2[3] * x;
        db[8][0] = 2 * C2[4] * x; db[8][1] = -2 * C2[4] * y;
    }
    if (deg < 3) return;
    b[9] = C3[0] * y * (3 * xx - yy);
    b[10] = C3[1] * xy * z;
    b[11] = C3[2] * y * (4 * zz - xx - yy);
    b[12] = C3[3] * z * (2 * zz - 3 * xx - 3 * yy);
    b[13] = C3[4] * x * (4 * zz - xx - yy);
    b[14] = C3[5] * z * (xx - yy);
    b[15] = C3[6] * x * (xx - 3 * yy);
    if (db) {
        db[9][0] = C3[0] * 6 * xy; db[9][1] = C3[0] * (3 * xx - 3 * yy);
        db[10][0] = C3[1] * yz; db[10][1] = C3[1] * xz; db[10][2] = C3[1] * xy;
        db[11][0] = -C3[2] * 2 * xy; db[11][1] = C3[2] * (4 * zz - xx - 3 * yy); db[11][2] = C3[2] * 8 * yz;
        db[12][0] = -C3[3] * 6 * xz; db[12][1] = -C3[3] * 6 * yz; db[12][2] = C3[3] * (6 * zz - 3 * xx - 3 * yy);
        db[13][0] = C3[4] * (4 * zz - 3 * xx - yy); db[13][1] = -C3[4] * 2 * xy; db[13][2] = C3[4] * 8 * xz;
        db[14][0] = C3[5] * 2 * xz; db[14][1] = -C3[5] * 2 * yz; db[14][2] = C3[5] * (xx - yy);
        db[15][0] = C3[6] * (3 * xx - 3 * yy); db[15][1] = -C3[6] * 6 * xy;
    }
}
#undef SHB_T
#undef SHB_S
#undef SHB_FN
