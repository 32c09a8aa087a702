/* Pose kernels of smarpod-pin: the IGM, the rotule offsets, the Jacobians and the singularity
 * measures of one pose or of N poses (smarpod_pin.compiled; Python: smarpod_pin.igm,
 * smarpod_pin.velocity, smarpod_pin.singularity).
 *
 * Every float operation is the numpy path's, in its order (compiled without fast-math and
 * without FMA contraction: smarpod_pin.cbuild.CFLAGS), so the compiled, numpy and single-pose
 * paths give the same floats (tests/test_batch_kernels.py compares them bitwise). The one
 * exception: the singular values of the measures, by one-sided Jacobi here and by LAPACK in
 * the numpy path (equal to rounding).
 *
 * The robot's constants come in one vector C (LegAffineMaps.kernel_constants): v (9) [m],
 * p0 (9) [m], axes_inv (27), row-major. A pose row is x, y, z [m], rx, ry, rz [rad] read in
 * the convention conv (0 thesis: R = Rx Ry Rz, 1 smaract: R = Rz Ry Rx) about the pivot
 * c = (c0, c1, c2) [m] at home, relative (fixed = 0) or fixed (fixed = 1).
 */
#include <math.h>

#define C_V 0
#define C_P0 9
#define C_M 18

/* One-sided Jacobi: a pair of columns counts as orthogonal when |ai.aj| <= SKIP |ai| |aj|. */
#define JACOBI_SKIP 1e-15
#define JACOBI_MAX_SWEEPS 30

/* smarpod_pin.rotations.matrix_entries into r (9,). */
static void rotation(double rx, double ry, double rz, int conv, double *r)
{
    double cx = cos(rx), sx = sin(rx), cy = cos(ry), sy = sin(ry), cz = cos(rz), sz = sin(rz);
    if (conv == 0) {
        r[0] = cy * cz; r[1] = -(cy * sz); r[2] = sy;
        r[3] = cx * sz + sx * sy * cz; r[4] = cx * cz - sx * sy * sz; r[5] = -(sx * cy);
        r[6] = sx * sz - cx * sy * cz; r[7] = sx * cz + cx * sy * sz; r[8] = cx * cy;
    } else {
        r[0] = cz * cy; r[1] = cz * sy * sx - sz * cx; r[2] = cz * sy * cx + sz * sx;
        r[3] = sz * cy; r[4] = sz * sy * sx + cz * cx; r[5] = sz * sy * cx - cz * sx;
        r[6] = -sy; r[7] = cy * sx; r[8] = cy * cx;
    }
}

/* Rotation r (9,) and translation p (3,) of the pose row P (6,) (smarpod_pin.pose.rigid_motions). */
static void motion(const double *P, int conv, int fixed, double c0, double c1, double c2, double *r,
                   double *p)
{
    rotation(P[3], P[4], P[5], conv, r);
    double x = P[0], y = P[1], z = P[2];
    if (!fixed) {
        p[0] = (c0 + x) - (r[0] * c0 + r[1] * c1 + r[2] * c2);
        p[1] = (c1 + y) - (r[3] * c0 + r[4] * c1 + r[5] * c2);
        p[2] = (c2 + z) - (r[6] * c0 + r[7] * c1 + r[8] * c2);
    } else {
        double u0 = x - c0, u1 = y - c1, u2 = z - c2;
        p[0] = r[0] * u0 + r[1] * u1 + r[2] * u2 + c0;
        p[1] = r[3] * u0 + r[4] * u1 + r[5] * u2 + c1;
        p[2] = r[6] * u0 + r[7] * u1 + r[8] * u2 + c2;
    }
}

/* Rotule offsets h (9,) [m] from the pose's reference point (c + t relative, c fixed). */
static void offsets(const double *C, const double *P, int fixed, double c0, double c1, double c2,
                    const double *r, const double *p, double *h)
{
    double k0 = c0, k1 = c1, k2 = c2;
    if (!fixed) {
        k0 = c0 + P[0]; k1 = c1 + P[1]; k2 = c2 + P[2];
    }
    for (int i = 0; i < 3; i++) {
        double v0 = C[C_V + 3 * i], v1 = C[C_V + 3 * i + 1], v2 = C[C_V + 3 * i + 2];
        h[3 * i] = r[0] * v0 + r[1] * v1 + r[2] * v2 + p[0] - k0;
        h[3 * i + 1] = r[3] * v0 + r[4] * v1 + r[5] * v2 + p[1] - k1;
        h[3 * i + 2] = r[6] * v0 + r[7] * v1 + r[8] * v2 + p[2] - k2;
    }
}

/* Joint values out (9,) [m] of one pose row (LegAffineMaps.joints). */
static void igm_row(const double *C, const double *P, int conv, int fixed, double c0, double c1,
                    double c2, double *out)
{
    double r[9], p[3];
    motion(P, conv, fixed, c0, c1, c2, r, p);
    for (int i = 0; i < 3; i++) {
        double v0 = C[C_V + 3 * i], v1 = C[C_V + 3 * i + 1], v2 = C[C_V + 3 * i + 2];
        double w0 = r[0] * v0 + r[1] * v1 + r[2] * v2 + p[0] - C[C_P0 + 3 * i];
        double w1 = r[3] * v0 + r[4] * v1 + r[5] * v2 + p[1] - C[C_P0 + 3 * i + 1];
        double w2 = r[6] * v0 + r[7] * v1 + r[8] * v2 + p[2] - C[C_P0 + 3 * i + 2];
        const double *m = C + C_M + 9 * i;
        out[3 * i] = m[0] * w0 + m[1] * w1 + m[2] * w2;
        out[3 * i + 1] = m[3] * w0 + m[4] * w1 + m[5] * w2;
        out[3 * i + 2] = m[6] * w0 + m[7] * w1 + m[8] * w2;
    }
}

/* Joint-rate rows g (3, 3, 6) of one pose row (velocity.joint_rate_matrices). */
static void jacobian_row(const double *C, const double *P, int conv, int fixed, double c0, double c1,
                         double c2, double *g)
{
    double r[9], p[3], h[9];
    motion(P, conv, fixed, c0, c1, c2, r, p);
    offsets(C, P, fixed, c0, c1, c2, r, p, h);
    for (int i = 0; i < 3; i++) {
        double h0 = h[3 * i], h1 = h[3 * i + 1], h2 = h[3 * i + 2];
        for (int k = 0; k < 3; k++) {
            const double *m = C + C_M + 9 * i + 3 * k;
            double *o = g + 18 * i + 6 * k;
            o[0] = m[0]; o[1] = m[1]; o[2] = m[2];
            o[3] = h1 * m[2] - h2 * m[1];
            o[4] = h2 * m[0] - h0 * m[2];
            o[5] = h0 * m[1] - h1 * m[0];
        }
    }
}

void igm_batch(const double *C, const double *P, long n, int conv, int fixed, double c0, double c1,
               double c2, double *out)
{
    for (long k = 0; k < n; k++)
        igm_row(C, P + 6 * k, conv, fixed, c0, c1, c2, out + 9 * k);
}

void igm_one(const double *C, double x, double y, double z, double rx, double ry, double rz, int conv,
             int fixed, double c0, double c1, double c2, double *out)
{
    double P[6] = {x, y, z, rx, ry, rz};
    igm_row(C, P, conv, fixed, c0, c1, c2, out);
}

void offsets_batch(const double *C, const double *P, long n, int conv, int fixed, double c0, double c1,
                   double c2, double *out)
{
    double r[9], p[3];
    for (long k = 0; k < n; k++) {
        motion(P + 6 * k, conv, fixed, c0, c1, c2, r, p);
        offsets(C, P + 6 * k, fixed, c0, c1, c2, r, p, out + 9 * k);
    }
}

void jacobian_batch(const double *C, const double *P, long n, int conv, int fixed, double c0, double c1,
                    double c2, double *out)
{
    for (long k = 0; k < n; k++)
        jacobian_row(C, P + 6 * k, conv, fixed, c0, c1, c2, out + 54 * k);
}

/* The inverse Jacobian J (6, 6) and, if Jp is not NULL, the passive one (3, 6) of one pose row. */
static void split_row(const double *C, const double *P, int conv, int fixed, double c0, double c1, double c2,
                      double *J, double *Jp)
{
    double g[54];
    jacobian_row(C, P, conv, fixed, c0, c1, c2, g);
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < 6; c++) {
            J[12 * i + c] = g[18 * i + c];
            J[12 * i + 6 + c] = g[18 * i + 6 + c];
            if (Jp)
                Jp[6 * i + c] = g[18 * i + 12 + c];
        }
}

void jacobian_one(const double *C, double x, double y, double z, double rx, double ry, double rz,
                  int conv, int fixed, double c0, double c1, double c2, double *J, double *Jp)
{
    double P[6] = {x, y, z, rx, ry, rz};
    split_row(C, P, conv, fixed, c0, c1, c2, J, Jp);
}

/* The inverse Jacobians out (N, 6, 6) of N pose rows (the actuated rows of jacobian_batch). */
void inverse_jacobian_batch(const double *C, const double *P, long n, int conv, int fixed, double c0,
                            double c1, double c2, double *out)
{
    for (long k = 0; k < n; k++)
        split_row(C, P + 6 * k, conv, fixed, c0, c1, c2, out + 36 * k, 0);
}

/* Singular values of one 6 x 6 A (rotated in place) into sv, by one-sided Jacobi (Hestenes). */
static void singular_values(double A[6][6], double *sv)
{
    const int n = 6;
    for (int sweep = 0; sweep < JACOBI_MAX_SWEEPS; sweep++) {
        int rotated = 0;
        for (int i = 0; i < n - 1; i++)
            for (int j = i + 1; j < n; j++) {
                double a = A[0][i] * A[0][i], b = A[0][j] * A[0][j], g = A[0][i] * A[0][j];
                for (int k = 1; k < n; k++) {
                    a = a + A[k][i] * A[k][i];
                    b = b + A[k][j] * A[k][j];
                    g = g + A[k][i] * A[k][j];
                }
                if (fabs(g) <= JACOBI_SKIP * sqrt(a * b) || g == 0.0)
                    continue;
                rotated = 1;
                double z = (b - a) / (2.0 * g);
                double t = (z >= 0.0 ? 1.0 : -1.0) / (fabs(z) + sqrt(1.0 + z * z));
                double c = 1.0 / sqrt(1.0 + t * t);
                double s = c * t;
                for (int k = 0; k < n; k++) {
                    double x = A[k][i], y = A[k][j];
                    A[k][i] = c * x - s * y;
                    A[k][j] = s * x + c * y;
                }
            }
        if (!rotated)
            break;
    }
    for (int i = 0; i < n; i++) {
        double q = A[0][i] * A[0][i];
        for (int k = 1; k < n; k++)
            q = q + A[k][i] * A[k][i];
        sv[i] = sqrt(q);
    }
}

/* Singularity measures out (N, 3): sigma_min(A_L), sigma_max(J_L), sigma_min(J_L).
 * NR (18,): the slide normals N_ik (3 legs x 2 x 3); inv_length: 1/L [1/m]. */
void measures_batch(const double *C, const double *NR, const double *P, long n, int conv, int fixed,
                    double c0, double c1, double c2, double inv_length, double *out)
{
    double r[9], p[3], h[9], sv[6], A[6][6], J[6][6];
    for (long k = 0; k < n; k++) {
        const double *row = P + 6 * k;
        motion(row, conv, fixed, c0, c1, c2, r, p);
        offsets(C, row, fixed, c0, c1, c2, r, p, h);
        for (int i = 0; i < 3; i++) {
            double h0 = h[3 * i], h1 = h[3 * i + 1], h2 = h[3 * i + 2];
            for (int q = 0; q < 2; q++) {
                int rr = 2 * i + q;
                const double *m = NR + 6 * i + 3 * q;
                A[rr][0] = m[0] * 1.0; A[rr][1] = m[1] * 1.0; A[rr][2] = m[2] * 1.0;
                A[rr][3] = (h1 * m[2] - h2 * m[1]) * inv_length;
                A[rr][4] = (h2 * m[0] - h0 * m[2]) * inv_length;
                A[rr][5] = (h0 * m[1] - h1 * m[0]) * inv_length;
                m = C + C_M + 9 * i + 3 * q;
                J[rr][0] = m[0] * 1.0; J[rr][1] = m[1] * 1.0; J[rr][2] = m[2] * 1.0;
                J[rr][3] = (h1 * m[2] - h2 * m[1]) * inv_length;
                J[rr][4] = (h2 * m[0] - h0 * m[2]) * inv_length;
                J[rr][5] = (h0 * m[1] - h1 * m[0]) * inv_length;
            }
        }
        singular_values(A, sv);
        double lo = sv[0];
        for (int i = 1; i < 6; i++)
            if (sv[i] < lo)
                lo = sv[i];
        out[3 * k] = lo;
        singular_values(J, sv);
        lo = sv[0];
        double hi = sv[0];
        for (int i = 1; i < 6; i++) {
            if (sv[i] < lo)
                lo = sv[i];
            if (sv[i] > hi)
                hi = sv[i];
        }
        out[3 * k + 1] = hi;
        out[3 * k + 2] = lo;
    }
}
