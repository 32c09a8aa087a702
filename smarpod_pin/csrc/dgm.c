/* DGM kernels of smarpod-pin: Newton in the passive values, the placement and the pose
 * (smarpod_pin.dgm.solver; the same arithmetic as the Python path, operation for operation:
 * DGMEquations.lines and .coefficients, dgm.newton.newton and .certificate,
 * dgm.placement.result, ResultFrame.pose_of, rotations.matrix; and as the numpy rows of
 * dgm.rows). Compiled without fast-math and FMA contraction (smarpod_pin.cbuild.CFLAGS).
 *
 * The layouts K_* (constants), OUT_* (one output row) and the status codes come from
 * smarpod_pin.dgm.kernel_layout, written before this file as #define lines.
 */
#include <math.h>
#include <stdint.h>

typedef struct {
    double c[9];  /* pair coefficients (|w|^2 - d^2, w.u_i, w.u_j) per pair */
    double uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA;
} Pairs;

/* The three scaled distance errors at (x, y, z) and their max-norm [m]. */
static double errors(const Pairs *g, double x, double y, double z, double *e0, double *e1, double *e2)
{
    const double *c = g->c;
    *e0 = (c[0] + 2.0 * (x * c[1] - y * c[2]) + x * x * g->uA + y * y * g->uB - 2.0 * x * y * g->kAB) * g->iAB;
    *e1 = (c[3] + 2.0 * (y * c[4] - z * c[5]) + y * y * g->uB + z * z * g->uC - 2.0 * y * z * g->kBC) * g->iBC;
    *e2 = (c[6] + 2.0 * (z * c[7] - x * c[8]) + z * z * g->uC + x * x * g->uA - 2.0 * z * x * g->kCA) * g->iCA;
    double err = fabs(*e0);
    if (fabs(*e1) > err)
        err = fabs(*e1);
    if (fabs(*e2) > err)
        err = fabs(*e2);
    return err;
}

/* The six non-zero entries of the Jacobian of the errors at (x, y, z). */
static void jacobian(const Pairs *g, double x, double y, double z, double *a0, double *b0, double *a1,
                     double *b1, double *a2, double *b2)
{
    const double *c = g->c;
    *a0 = 2.0 * (c[1] + x * g->uA - y * g->kAB) * g->iAB;
    *b0 = 2.0 * (-c[2] + y * g->uB - x * g->kAB) * g->iAB;
    *a1 = 2.0 * (c[4] + y * g->uB - z * g->kBC) * g->iBC;
    *b1 = 2.0 * (-c[5] + z * g->uC - y * g->kBC) * g->iBC;
    *a2 = 2.0 * (c[7] + z * g->uC - x * g->kCA) * g->iCA;
    *b2 = 2.0 * (-c[8] + x * g->uA - z * g->kCA) * g->iCA;
}

/* DGMEquations.coefficients of the line origins b (9) into g, with K's constants. */
static void pairs(const double *K, const double *b, Pairs *g)
{
    const double *u = K + K_U;
    double w0 = b[0] - b[3], w1 = b[1] - b[4], w2 = b[2] - b[5]; /* (A, B) */
    g->c[0] = w0 * w0 + w1 * w1 + w2 * w2 - K[K_D2];
    g->c[1] = w0 * u[0] + w1 * u[1] + w2 * u[2];
    g->c[2] = w0 * u[3] + w1 * u[4] + w2 * u[5];
    w0 = b[3] - b[6]; w1 = b[4] - b[7]; w2 = b[5] - b[8]; /* (B, C) */
    g->c[3] = w0 * w0 + w1 * w1 + w2 * w2 - K[K_D2 + 1];
    g->c[4] = w0 * u[3] + w1 * u[4] + w2 * u[5];
    g->c[5] = w0 * u[6] + w1 * u[7] + w2 * u[8];
    w0 = b[6] - b[0]; w1 = b[7] - b[1]; w2 = b[8] - b[2]; /* (C, A) */
    g->c[6] = w0 * w0 + w1 * w1 + w2 * w2 - K[K_D2 + 2];
    g->c[7] = w0 * u[6] + w1 * u[7] + w2 * u[8];
    g->c[8] = w0 * u[0] + w1 * u[1] + w2 * u[2];
    g->uA = K[K_UU]; g->uB = K[K_UU + 1]; g->uC = K[K_UU + 2];
    g->kAB = K[K_UIJ]; g->kBC = K[K_UIJ + 1]; g->kCA = K[K_UIJ + 2];
    g->iAB = K[K_INV2D]; g->iBC = K[K_INV2D + 1]; g->iCA = K[K_INV2D + 2];
}

/* Newton (dgm.newton.newton) from s = (x, y, z): s, iterations and max|e| into out (5); status. */
static int newton_pairs(const Pairs *g, double floor_, double x, double y, double z, double tol,
                        long max_iter, double *out)
{
    double e0, e1, e2, err = errors(g, x, y, z, &e0, &e1, &e2);
    long it = 0;
    int status = OK;
    while (err > tol) {
        if (it >= max_iter) {
            status = MAX_ITER;
            break;
        }
        it += 1;
        double a0, b0, a1, b1, a2, b2;
        jacobian(g, x, y, z, &a0, &b0, &a1, &b1, &a2, &b2);
        double det = a0 * a1 * a2 + b0 * b1 * b2;
        if (det == 0.0 || !isfinite(det)) {
            status = SINGULAR;
            break;
        }
        double r0 = -e0, r1 = -e1, r2 = -e2;
        double t = r1 * a2 - b1 * r2;
        double dx = (r0 * a1 * a2 - b0 * t) / det;
        double dy = (a0 * t + r0 * b1 * b2) / det;
        double dz = (a0 * a1 * r2 + b0 * b2 * r1 - r0 * a1 * b2) / det;
        double step = fabs(dx);
        if (fabs(dy) > step)
            step = fabs(dy);
        if (fabs(dz) > step)
            step = fabs(dz);
        if (step <= floor_) {
            x = x + dx; y = y + dy; z = z + dz;
            err = errors(g, x, y, z, &e0, &e1, &e2);
            break;
        }
        double merit = e0 * e0 + e1 * e1 + e2 * e2;
        double lam = 1.0, nx = x, ny = y, nz = z, f0 = e0, f1 = e1, f2 = e2, ferr = err;
        int found = 0;
        for (int k = 0; k < 30; k++) {
            nx = x + lam * dx; ny = y + lam * dy; nz = z + lam * dz;
            ferr = errors(g, nx, ny, nz, &f0, &f1, &f2);
            if (f0 * f0 + f1 * f1 + f2 * f2 <= merit) {
                found = 1;
                break;
            }
            lam *= 0.5;
        }
        if (!found) {
            status = LINE_SEARCH;
            break;
        }
        x = nx; y = ny; z = nz; e0 = f0; e1 = f1; e2 = f2; err = ferr;
    }
    out[0] = x; out[1] = y; out[2] = z; out[3] = (double)it; out[4] = err;
    return status;
}

/* dgm.newton.certificate: is the root (x, y, z) provably the nearest real root to (x0, y0, z0)? */
static int certified(const Pairs *g, double lip, double x0, double y0, double z0, double x, double y,
                     double z)
{
    double e0, e1, e2, a0, b0, a1, b1, a2, b2;
    errors(g, x, y, z, &e0, &e1, &e2);
    jacobian(g, x, y, z, &a0, &b0, &a1, &b1, &a2, &b2);
    double det = a0 * a1 * a2 + b0 * b1 * b2;
    if (det == 0.0 || !isfinite(det))
        return 0;
    double m00 = a1 * a2, m01 = -b0 * a2, m02 = b0 * b1;
    double m10 = b1 * b2, m11 = a0 * a2, m12 = -a0 * b1;
    double m20 = -a1 * b2, m21 = b0 * b2, m22 = a0 * a1;
    double t = a0 * a0 + b0 * b0 + a1 * a1 + b1 * b1 + a2 * a2 + b2 * b2;
    double m = (m00 * m00 + m01 * m01 + m02 * m02 + m10 * m10 + m11 * m11 + m12 * m12
                + m20 * m20 + m21 * m21 + m22 * m22);
    double d2 = det * det, lam = 0.0;
    for (int k = 0; k < SIGMA_ITER; k++) {
        double dp = (3.0 * lam - 2.0 * t) * lam + m;
        if (!(dp > 0.0))
            break;
        lam = lam - (((lam - t) * lam + m) * lam - d2) / dp;
    }
    if (!(lam > 0.0))
        return 0;
    double beta = 1.0 / sqrt(lam * (1.0 - CERT_MARGIN));
    double n0 = (m00 * e0 + m01 * e1 + m02 * e2) / det;
    double n1 = (m10 * e0 + m11 * e1 + m12 * e2) / det;
    double n2 = (m20 * e0 + m21 * e1 + m22 * e2) / det;
    double eta = sqrt(n0 * n0 + n1 * n1 + n2 * n2);
    double bl = beta * lip, h = bl * eta;
    if (!(h <= 0.5 * (1.0 - CERT_MARGIN)))
        return 0;
    double root = sqrt(1.0 - 2.0 * h);
    double dx = x - x0, dy = y - y0, dz = z - z0;
    double dist = sqrt(dx * dx + dy * dy + dz * dz);
    return 2.0 * dist + (1.0 - root) / bl < (1.0 + root) / bl * (1.0 - CERT_MARGIN);
}

/* rotations.triangle_frame: columns e1, e2, n of triangle abc, row-major into f (9). */
static void frame(const double *a, const double *b, const double *c, double *f)
{
    double x0 = b[0] - a[0], x1 = b[1] - a[1], x2 = b[2] - a[2];
    double y0 = c[0] - a[0], y1 = c[1] - a[1], y2 = c[2] - a[2];
    double k = 1.0 / sqrt(x0 * x0 + x1 * x1 + x2 * x2);
    x0 = x0 * k; x1 = x1 * k; x2 = x2 * k;
    double n0 = x1 * y2 - x2 * y1, n1 = x2 * y0 - x0 * y2, n2 = x0 * y1 - x1 * y0;
    k = 1.0 / sqrt(n0 * n0 + n1 * n1 + n2 * n2);
    n0 = n0 * k; n1 = n1 * k; n2 = n2 * k;
    double m0 = n1 * x2 - n2 * x1, m1 = n2 * x0 - n0 * x2, m2 = n0 * x1 - n1 * x0;
    f[0] = x0; f[1] = m0; f[2] = n0; f[3] = x1; f[4] = m1; f[5] = n1; f[6] = x2; f[7] = m2; f[8] = n2;
}

/* dgm.placement.result at passive values s for line origins b: placement, residual, feasibility, mode. */
static void place(const double *K, const double *b, double sA, double sB, double sC, double *out)
{
    const double *u = K + K_U;
    double P[9];
    P[0] = b[0] + sA * u[0]; P[1] = b[1] + sA * u[1]; P[2] = b[2] + sA * u[2];
    P[3] = b[3] + sB * u[3]; P[4] = b[4] + sB * u[4]; P[5] = b[5] + sB * u[5];
    P[6] = b[6] + sC * u[6]; P[7] = b[7] + sC * u[7]; P[8] = b[8] + sC * u[8];
    double f[9], r[9];
    frame(P, P + 3, P + 6, f);
    const double *h = K + K_FH;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * i + j] = f[3 * i] * h[3 * j] + f[3 * i + 1] * h[3 * j + 1] + f[3 * i + 2] * h[3 * j + 2];
    double g0 = K[K_CJ], g1 = K[K_CJ + 1], g2 = K[K_CJ + 2];
    double t[3];
    t[0] = (P[0] + P[3] + P[6]) / 3.0 - (r[0] * g0 + r[1] * g1 + r[2] * g2);
    t[1] = (P[1] + P[4] + P[7]) / 3.0 - (r[3] * g0 + r[4] * g1 + r[5] * g2);
    t[2] = (P[2] + P[5] + P[8]) / 3.0 - (r[6] * g0 + r[7] * g1 + r[8] * g2);
    double res = 0.0;
    for (int i = 0; i < 3; i++) {
        double x = K[K_V + 3 * i], y = K[K_V + 3 * i + 1], z = K[K_V + 3 * i + 2];
        double e0 = r[0] * x + r[1] * y + r[2] * z + t[0] - P[3 * i];
        double e1 = r[3] * x + r[4] * y + r[5] * z + t[1] - P[3 * i + 1];
        double e2 = r[6] * x + r[7] * y + r[8] * z + t[2] - P[3 * i + 2];
        double sq = e0 * e0 + e1 * e1 + e2 * e2;
        if (sq > res)
            res = sq;
    }
    out[OUT_RESIDUAL] = sqrt(res);
    double *R = out + OUT_PLATFORM, *tP = out + OUT_PLATFORM + 9;
    if (K[K_JP_ID] == 1.0) {
        for (int k = 0; k < 9; k++)
            R[k] = r[k];
        tP[0] = t[0]; tP[1] = t[1]; tP[2] = t[2];
    } else {
        const double *jR = K + K_JRP, *jt = K + K_JTP;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++)
                R[3 * i + j] = r[3 * i] * jR[j] + r[3 * i + 1] * jR[3 + j] + r[3 * i + 2] * jR[6 + j];
            tP[i] = r[3 * i] * jt[0] + r[3 * i + 1] * jt[1] + r[3 * i + 2] * jt[2] + t[i];
        }
    }
    const double *hR = K + K_HR;
    double Rzz = R[6] * hR[6] + R[7] * hR[7] + R[8] * hR[8];
    double top = K[K_TOP];
    int feasible = (K[K_PLO] <= sA && sA <= K[K_PHI] && K[K_PLO + 1] <= sB && sB <= K[K_PHI + 1]
                    && K[K_PLO + 2] <= sC && sC <= K[K_PHI + 2] && Rzz >= K[K_COS_TILT] && P[2] > top
                    && P[5] > top && P[8] > top);
    out[OUT_FEASIBLE] = feasible ? 1.0 : 0.0;
    double e0 = tP[0], e1 = tP[1], e2 = tP[2];
    int mode = 0;
    if ((P[0] - e0) * u[0] + (P[1] - e1) * u[1] + (P[2] - e2) * u[2] > 0.0)
        mode += 1;
    if ((P[3] - e0) * u[3] + (P[4] - e1) * u[4] + (P[5] - e2) * u[5] > 0.0)
        mode += 2;
    if ((P[6] - e0) * u[6] + (P[7] - e1) * u[7] + (P[8] - e2) * u[8] > 0.0)
        mode += 4;
    out[OUT_MODE] = (double)mode;
}

/* ResultFrame.pose_of and rotations.matrix into out (OUT_POSE, OUT_POSE_R). */
static void pose(const double *K, double *out, int conv, int fixed, double k0, double k1, double k2)
{
    const double *RP = out + OUT_PLATFORM, *tP = out + OUT_PLATFORM + 9;
    double M[9];
    if (K[K_HOME_ID] == 1.0) {
        for (int k = 0; k < 9; k++)
            M[k] = RP[k];
    } else { /* R = R_P R_h^T */
        const double *hR = K + K_HR;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                M[3 * i + j] = RP[3 * i] * hR[3 * j] + RP[3 * i + 1] * hR[3 * j + 1] + RP[3 * i + 2] * hR[3 * j + 2];
    }
    double e0 = K[K_E0], e1 = K[K_E0 + 1], e2 = K[K_E0 + 2];
    double p0 = tP[0] - (M[0] * e0 + M[1] * e1 + M[2] * e2);
    double p1 = tP[1] - (M[3] * e0 + M[4] * e1 + M[5] * e2);
    double p2 = tP[2] - (M[6] * e0 + M[7] * e1 + M[8] * e2);
    double x, y, z;
    if (!fixed) { /* t = p - c + R c */
        x = p0 - k0 + M[0] * k0 + M[1] * k1 + M[2] * k2;
        y = p1 - k1 + M[3] * k0 + M[4] * k1 + M[5] * k2;
        z = p2 - k2 + M[6] * k0 + M[7] * k1 + M[8] * k2;
    } else { /* t = R^T (p - c) + c */
        double d0 = p0 - k0, d1 = p1 - k1, d2 = p2 - k2;
        x = M[0] * d0 + M[3] * d1 + M[6] * d2 + k0;
        y = M[1] * d0 + M[4] * d1 + M[7] * d2 + k1;
        z = M[2] * d0 + M[5] * d1 + M[8] * d2 + k2;
    }
    double v, rx, rz;
    if (conv == 0) {
        v = M[2];
        rx = atan2(-M[5], M[8]);
    } else {
        v = -M[6];
        rx = atan2(M[7], M[8]);
    }
    v = v < 1.0 ? v : 1.0; /* max(-1, min(1, v)) with Python's NaN semantics */
    v = v > -1.0 ? v : -1.0;
    double ry = asin(v);
    rz = conv == 0 ? atan2(-M[1], M[0]) : atan2(M[3], M[0]);
    double *o = out + OUT_POSE;
    o[0] = x; o[1] = y; o[2] = z; o[3] = rx; o[4] = ry; o[5] = rz;
    double cx = cos(rx), sx = sin(rx), cy = cos(ry), sy = sin(ry), cz = cos(rz), sz = sin(rz);
    double *R = out + OUT_POSE_R;
    if (conv == 0) {
        R[0] = cy * cz; R[1] = -cy * sz; R[2] = sy;
        R[3] = cx * sz + sx * sy * cz; R[4] = cx * cz - sx * sy * sz; R[5] = -sx * cy;
        R[6] = sx * sz - cx * sy * cz; R[7] = sx * cz + cx * sy * sz; R[8] = cx * cy;
    } else {
        R[0] = cz * cy; R[1] = cz * sy * sx - sz * cx; R[2] = cz * sy * cx + sz * sx;
        R[3] = sz * cy; R[4] = sz * sy * sx + cz * cx; R[5] = sz * sy * cx - cz * sx;
        R[6] = -sy; R[7] = cy * sx; R[8] = cy * cx;
    }
}

/* Line origins b_i = p0_i + a_r,i q_r,i + a_t,i q_t,i (9) of actuators qa (6). */
static void lines(const double *K, const double *qa, double *b)
{
    for (int i = 0; i < 3; i++) {
        double qr = qa[2 * i], qt = qa[2 * i + 1];
        for (int c = 0; c < 3; c++) {
            int k = 3 * i + c;
            b[k] = K[K_P0 + k] + K[K_AR + k] * qr + K[K_AT + k] * qt;
        }
    }
}

/* The joints, placement, residual, feasibility, mode and pose at passive values s into out. */
static void finish(const double *K, const double *qa, const double *b, double sA, double sB, double sC,
                   int conv, int fixed, double k0, double k1, double k2, double *out)
{
    double *j = out + OUT_JOINTS;
    j[0] = qa[0]; j[1] = qa[1]; j[2] = sA;
    j[3] = qa[2]; j[4] = qa[3]; j[5] = sB;
    j[6] = qa[4]; j[7] = qa[5]; j[8] = sC;
    place(K, b, sA, sB, sC, out);
    pose(K, out, conv, fixed, k0, k1, k2);
}

/* The whole warm DGM of actuators qa (6) [m] from passive values (x, y, z) [m] into out (OUT_SIZE). */
int track(const double *K, const double *qa, double x, double y, double z, double tol, long max_iter,
          int check_travel, int conv, int fixed, double k0, double k1, double k2, double *out)
{
    for (int k = 0; k < 6; k++)
        if (!isfinite(qa[k]))
            return NON_FINITE;
    if (check_travel)
        for (int k = 0; k < 6; k++)
            if (qa[k] < K[K_LO + k] || qa[k] > K[K_HI + k])
                return OUT_OF_TRAVEL;
    double b[9], s[5];
    Pairs g;
    lines(K, qa, b);
    pairs(K, b, &g);
    int status = newton_pairs(&g, K[K_FLOOR], x, y, z, tol, max_iter, s);
    out[OUT_ITER] = s[3];
    out[OUT_ERR] = s[4];
    if (status != OK)
        return status;
    double sA = s[0], sB = s[1], sC = s[2];
    out[OUT_CERT] = certified(&g, K[K_LIP], x, y, z, sA, sB, sC) ? 1.0 : 0.0;
    finish(K, qa, b, sA, sB, sC, conv, fixed, k0, k1, k2, out);
    return OK;
}

/* Newton alone from (x, y, z) for line origins b (9): s, iterations, max|e| into out (5); status. */
int newton(const double *K, const double *b, double x, double y, double z, double tol, long max_iter,
           double *out)
{
    Pairs g;
    pairs(K, b, &g);
    return newton_pairs(&g, K[K_FLOOR], x, y, z, tol, max_iter, out);
}

/* The placement, residual, feasibility and mode at passive values s for line origins b, into out. */
void result(const double *K, const double *b, double sA, double sB, double sC, double *out)
{
    place(K, b, sA, sB, sC, out);
}

/* track over n rows: actuators Q (n, 6), starts S0 (n, 3), into out (n, OUT_SIZE) and status (n). */
void track_batch(const double *K, const double *Q, const double *S0, long n, double tol, long max_iter,
                 int conv, int fixed, double k0, double k1, double k2, double *out, int64_t *status)
{
    for (long r = 0; r < n; r++)
        status[r] = track(K, Q + 6 * r, S0[3 * r], S0[3 * r + 1], S0[3 * r + 2], tol, max_iter, 0, conv,
                          fixed, k0, k1, k2, out + OUT_SIZE * r);
}

/* result and the pose over n rows: actuators Q (n, 6), passive values S (n, 3), into out. */
void result_batch(const double *K, const double *Q, const double *S, long n, int conv, int fixed,
                  double k0, double k1, double k2, double *out)
{
    double b[9];
    for (long r = 0; r < n; r++) {
        const double *qa = Q + 6 * r;
        double *o = out + OUT_SIZE * r;
        lines(K, qa, b);
        finish(K, qa, b, S[3 * r], S[3 * r + 1], S[3 * r + 2], conv, fixed, k0, k1, k2, o);
    }
}
