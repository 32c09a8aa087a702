/* Exact collision tests of smarpod-pin over N configurations (smarpod_pin.workspace.collisions;
 * the tests are smarpod_pin.workspace.collision_shapes', which the numpy path runs): a broad
 * phase (bounding spheres, axis-aligned boxes), then separating axes for two boxes, closest
 * points for a box and a sphere, distances of spheres, the axis gap of a box and a cylinder.
 * Each pair ends FREE, COLLIDES or UNDECIDED (coal decides); the tables (joints, shapes,
 * pairs, bands) are arrays (CollisionTables), so any shapes of these kinds are tested.
 * The codes (FREE..., KIND_..., JOINT_..., PAIR_...) come from collision_shapes as #define lines.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#define MAX(a, b) ((b) > (a) ? (b) : (a)) /* Python's max(a, b) */
#define MIN(a, b) ((b) < (a) ? (b) : (a)) /* Python's min(a, b) */

static int state(int free_, int collides)
{
    if (free_)
        return FREE;
    if (collides)
        return COLLIDES;
    return UNDECIDED;
}

/* Rotation of the unit quaternion q[k + 3 .. k + 7] = (x, y, z, w), Eigen's formula. */
static void quaternion(const double *q, long k, double *out)
{
    double x = q[k + 3], y = q[k + 4], z = q[k + 5], w = q[k + 6];
    double tx = 2.0 * x, ty = 2.0 * y, tz = 2.0 * z;
    double twx = tx * w, twy = ty * w, twz = tz * w;
    double txx = tx * x, txy = ty * x, txz = tz * x;
    double tyy = ty * y, tyz = tz * y, tzz = tz * z;
    out[0] = 1.0 - (tyy + tzz); out[1] = txy - twz; out[2] = txz + twy;
    out[3] = txy + twz; out[4] = 1.0 - (txx + tzz); out[5] = tyz - twx;
    out[6] = txz - twy; out[7] = tyz + twx; out[8] = 1.0 - (txx + tyy);
}

typedef struct {
    long J, G, P;
    const int64_t *parent, *jtype, *idx_q, *gjoint, *gkind, *first, *second, *pkind, *face_edges;
    const double *axis, *jR, *jt, *gR, *gt, *gsize, *gradius, *gcentre, *band, *edge_start, *edge_end;
} Tables;

/* Joint placements R, t and geometry placements Rg, tg in B at q (as Pinocchio). */
static void placements(const Tables *T, const double *q, double *R, double *t, double *Rg, double *tg)
{
    double Rl[9], tl[3], Rq[9];
    for (int i = 0; i < 3; i++) {
        t[i] = 0.0;
        for (int m = 0; m < 3; m++)
            R[3 * i + m] = i == m ? 1.0 : 0.0;
    }
    for (long j = 1; j < T->J; j++) {
        long k = T->idx_q[j], p = T->parent[j];
        const double *jR = T->jR + 9 * j, *jt = T->jt + 3 * j;
        if (T->jtype[j] == JOINT_PRISMATIC) {
            for (int i = 0; i < 3; i++) {
                tl[i] = jt[i] + T->axis[3 * j + i] * q[k];
                for (int m = 0; m < 3; m++)
                    Rl[3 * i + m] = jR[3 * i + m];
            }
        } else { /* free flyer: (R0 Rq, t0 + R0 tq) */
            quaternion(q, k, Rq);
            for (int i = 0; i < 3; i++) {
                tl[i] = jt[i] + (jR[3 * i] * q[k] + jR[3 * i + 1] * q[k + 1] + jR[3 * i + 2] * q[k + 2]);
                for (int m = 0; m < 3; m++)
                    Rl[3 * i + m] = jR[3 * i] * Rq[m] + jR[3 * i + 1] * Rq[3 + m] + jR[3 * i + 2] * Rq[6 + m];
            }
        }
        const double *Rp = R + 9 * p, *tp = t + 3 * p;
        for (int i = 0; i < 3; i++) {
            t[3 * j + i] = tp[i] + (Rp[3 * i] * tl[0] + Rp[3 * i + 1] * tl[1] + Rp[3 * i + 2] * tl[2]);
            for (int m = 0; m < 3; m++)
                R[9 * j + 3 * i + m] = Rp[3 * i] * Rl[m] + Rp[3 * i + 1] * Rl[3 + m] + Rp[3 * i + 2] * Rl[6 + m];
        }
    }
    for (long g = 0; g < T->G; g++) {
        long j = T->gjoint[g];
        const double *Rj = R + 9 * j, *tj = t + 3 * j, *gR = T->gR + 9 * g, *gt = T->gt + 3 * g;
        for (int i = 0; i < 3; i++) {
            tg[3 * g + i] = tj[i] + (Rj[3 * i] * gt[0] + Rj[3 * i + 1] * gt[1] + Rj[3 * i + 2] * gt[2]);
            for (int m = 0; m < 3; m++)
                Rg[9 * g + 3 * i + m] = Rj[3 * i] * gR[m] + Rj[3 * i + 1] * gR[3 + m] + Rj[3 * i + 2] * gR[6 + m];
        }
    }
}

/* Half-extent [m] of a shape along the axis e_k of B (collision_shapes.extents). */
static double extent(const double *Rg, long kind, const double *size, double radius, int k)
{
    if (kind == KIND_BOX)
        return fabs(Rg[3 * k]) * size[0] + fabs(Rg[3 * k + 1]) * size[1] + fabs(Rg[3 * k + 2]) * size[2];
    if (kind == KIND_CYLINDER) {
        int i = (k + 1) % 3, j = (k + 2) % 3;
        return size[1] * fabs(Rg[3 * k + 2]) + size[0] * sqrt(Rg[3 * i + 2] * Rg[3 * i + 2] + Rg[3 * j + 2] * Rg[3 * j + 2]);
    }
    return radius;
}

/* Lower bound [m] of the distance of shapes a, b: bounding spheres and axis-aligned boxes. */
static double broad(const double *c, const double *ext, const double *radius, long a, long b)
{
    double squared = 0.0, boxes = -INFINITY;
    for (int k = 0; k < 3; k++) {
        double gap = c[3 * a + k] - c[3 * b + k];
        squared += gap * gap;
        boxes = MAX(boxes, fabs(gap) - ext[3 * a + k] - ext[3 * b + k]);
    }
    return MAX(sqrt(squared) - radius[a] - radius[b], boxes);
}

/* State of a box pair by the separating-axis theorem (collision_shapes.box_box). */
static int box_box(const double *Ra, const double *ta, const double *ha, const double *Rb, const double *tb,
                   const double *hb, double band, double ill_conditioned)
{
    double C[3][3], T[3];
    for (int i = 0; i < 3; i++) {
        T[i] = Ra[i] * (tb[0] - ta[0]) + Ra[3 + i] * (tb[1] - ta[1]) + Ra[6 + i] * (tb[2] - ta[2]);
        for (int j = 0; j < 3; j++)
            C[i][j] = Ra[i] * Rb[j] + Ra[3 + i] * Rb[3 + j] + Ra[6 + i] * Rb[6 + j];
    }
    double margin = -INFINITY;
    for (int i = 0; i < 3; i++) {
        double m = fabs(T[i]) - ha[i] - (fabs(C[i][0]) * hb[0] + fabs(C[i][1]) * hb[1] + fabs(C[i][2]) * hb[2]);
        margin = MAX(margin, m);
    }
    for (int j = 0; j < 3; j++) {
        double tj = T[0] * C[0][j] + T[1] * C[1][j] + T[2] * C[2][j];
        double m = fabs(tj) - (ha[0] * fabs(C[0][j]) + ha[1] * fabs(C[1][j]) + ha[2] * fabs(C[2][j])) - hb[j];
        margin = MAX(margin, m);
    }
    if (margin > band)
        return FREE;
    int ill = 0;
    for (int i = 0; i < 3; i++) {
        int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
        for (int j = 0; j < 3; j++) {
            int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
            double s = sqrt(C[i1][j] * C[i1][j] + C[i2][j] * C[i2][j]);
            if (s >= ill_conditioned) {
                double tl = T[i2] * C[i1][j] - T[i1] * C[i2][j];
                double width = (ha[i1] * fabs(C[i2][j]) + ha[i2] * fabs(C[i1][j])
                                + hb[j1] * fabs(C[i][j2]) + hb[j2] * fabs(C[i][j1]));
                margin = MAX(margin, (fabs(tl) - width) / s);
            } else if (s > 0.0) {
                ill = 1;
            }
        }
    }
    return state(margin > band, margin < -band && !ill);
}

/* Signed distance [m] of a box and a sphere (collision_shapes.box_sphere). */
static double box_sphere(const double *Ra, const double *ta, const double *ha, const double *c, double r)
{
    double outside = 0.0, depth = INFINITY;
    int inside = 1;
    for (int i = 0; i < 3; i++) {
        double p = Ra[i] * (c[0] - ta[0]) + Ra[3 + i] * (c[1] - ta[1]) + Ra[6 + i] * (c[2] - ta[2]);
        double e = p - MIN(MAX(p, -ha[i]), ha[i]);
        outside += e * e;
        inside = inside && fabs(p) <= ha[i];
        depth = MIN(depth, ha[i] - fabs(p));
    }
    return (inside ? -depth : sqrt(outside)) - r;
}

/* Distance from the origin to the segment [P, Q]. */
static double segment_distance(const double *P, const double *Q)
{
    double ee = 0.0, pe = 0.0;
    for (int i = 0; i < 3; i++) {
        double e = Q[i] - P[i];
        ee += e * e;
        pe += P[i] * e;
    }
    double tau = MIN(MAX(-pe / (ee > 0.0 ? ee : 1.0), 0.0), 1.0);
    double d = 0.0;
    for (int i = 0; i < 3; i++) {
        double x = P[i] + tau * (Q[i] - P[i]);
        d += x * x;
    }
    return sqrt(d);
}

/* Distance [m] from the axis to the box [-h, h]^3 within the slab (collision_shapes.axis_gap). */
static double axis_gap(const Tables *T, const double *h, const double *n, const double *c, double ell)
{
    double W0[12][3], E[12][3], X[12][3], a0[12], da[12], P[3], Q[3];
    int ok[12];
    const double *es = T->edge_start, *ee = T->edge_end;
    double best = INFINITY;
    for (int e = 0; e < 12; e++) {
        double s0 = 0.0, s1 = 0.0;
        for (int i = 0; i < 3; i++) {
            s0 += (es[3 * e + i] * h[i] - c[i]) * n[i];
            s1 += (ee[3 * e + i] * h[i] - c[i]) * n[i];
        }
        a0[e] = s0;
        da[e] = s1 - s0;
        for (int i = 0; i < 3; i++) {
            double d0 = es[3 * e + i] * h[i] - c[i];
            double d1 = ee[3 * e + i] * h[i] - c[i];
            W0[e][i] = d0 - s0 * n[i];
            E[e][i] = (d1 - s1 * n[i]) - W0[e][i];
        }
        double lo, hi;
        if (da[e] != 0.0) {
            double ta = (-ell - s0) / da[e], tb = (ell - s0) / da[e];
            lo = MAX(MIN(ta, tb), 0.0);
            hi = MIN(MAX(ta, tb), 1.0);
        } else if (fabs(s0) <= ell) {
            lo = 0.0; hi = 1.0;
        } else {
            lo = INFINITY; hi = -INFINITY;
        }
        if (lo <= hi) {
            for (int i = 0; i < 3; i++) {
                P[i] = W0[e][i] + lo * E[e][i];
                Q[i] = W0[e][i] + hi * E[e][i];
            }
            best = MIN(best, segment_distance(P, Q));
        }
    }
    for (int side = 0; side < 2; side++) { /* sections of the faces by the slab's planes */
        double plane = side == 0 ? -ell : ell;
        for (int e = 0; e < 12; e++) {
            double tp = (plane - a0[e]) / (da[e] != 0.0 ? da[e] : 1.0);
            ok[e] = da[e] != 0.0 && tp >= 0.0 && tp <= 1.0;
            if (!ok[e])
                tp = 0.0;
            for (int i = 0; i < 3; i++)
                X[e][i] = W0[e][i] + tp * E[e][i];
        }
        for (int f = 0; f < 6; f++) { /* the segment between the first and the last cut edge of each face */
            long e1 = -1, e2 = -1;
            for (int m = 0; m < 4; m++) {
                long fe = T->face_edges[4 * f + m];
                if (ok[fe]) {
                    e2 = fe;
                    if (e1 < 0)
                        e1 = e2;
                }
            }
            if (e1 >= 0)
                best = MIN(best, segment_distance(X[e1], X[e2]));
        }
    }
    double s_lo = -INFINITY, s_hi = INFINITY; /* the axis segment through the box */
    for (int i = 0; i < 3; i++) {
        if (n[i] != 0.0) {
            double u = (-h[i] - c[i]) / n[i], v = (h[i] - c[i]) / n[i];
            s_lo = MAX(s_lo, MIN(u, v));
            s_hi = MIN(s_hi, MAX(u, v));
        } else if (fabs(c[i]) > h[i]) {
            s_lo = INFINITY; s_hi = -INFINITY;
        }
    }
    if (MAX(s_lo, -ell) <= MIN(s_hi, ell))
        return 0.0;
    return best;
}

/* State of a box-cylinder pair with its band [m] (collision_shapes.box_cylinder). */
static int box_cylinder(const Tables *T, const double *Ra, const double *ta, const double *ha, const double *Rc,
                        const double *tc, const double *size, double band)
{
    double r = size[0], ell = size[1], n[3], c[3], he[3];
    for (int i = 0; i < 3; i++) {
        n[i] = Ra[i] * Rc[2] + Ra[3 + i] * Rc[5] + Ra[6 + i] * Rc[8];
        c[i] = Ra[i] * (tc[0] - ta[0]) + Ra[3 + i] * (tc[1] - ta[1]) + Ra[6 + i] * (tc[2] - ta[2]);
    }
    /* quick separating axes: n and the box axes (collision_shapes.slab_margin) */
    double margin = fabs(c[0] * n[0] + c[1] * n[1] + c[2] * n[2])
                    - (fabs(n[0]) * ha[0] + fabs(n[1]) * ha[1] + fabs(n[2]) * ha[2]) - ell;
    for (int k = 0; k < 3; k++) {
        int i = (k + 1) % 3, j = (k + 2) % 3;
        double radial = sqrt(n[i] * n[i] + n[j] * n[j]);
        margin = MAX(margin, fabs(c[k]) - ha[k] - ell * fabs(n[k]) - r * radial);
    }
    if (margin > band)
        return FREE;
    double gap = axis_gap(T, ha, n, c, ell + band);
    if (gap > r + band)
        return FREE;
    for (int i = 0; i < 3; i++)
        he[i] = ha[i] - band;
    if (MIN(MIN(he[0], he[1]), he[2]) > 0.0 && r > band && ell > band
        && axis_gap(T, he, n, c, ell - band) <= r - band)
        return COLLIDES;
    return UNDECIDED;
}

/* States out (N, P) int8 of configurations Q (N, nq) where mask; the others FREE.
 * stop_at_first: a pose's remaining pairs stay FREE after its first COLLIDES. Returns 0, or
 * -1 when its scratch could not be allocated. */
int pair_states(const double *Q, long N, long nq, const uint8_t *mask, int stop_at_first,
                double ill_conditioned, const double *edge_start, const double *edge_end,
                const int64_t *face_edges, long J, const int64_t *joint_parent, const int64_t *joint_type,
                const double *joint_axis, const int64_t *joint_idx_q, const double *joint_rotation,
                const double *joint_translation, long G, const int64_t *geom_joint, const double *geom_rotation,
                const double *geom_translation, const int64_t *geom_kind, const double *geom_size,
                const double *geom_radius, const double *geom_centre, long P, const int64_t *pair_first,
                const int64_t *pair_second, const int64_t *pair_kind, const double *pair_band, int8_t *out)
{
    Tables T = {J, G, P, joint_parent, joint_type, joint_idx_q, geom_joint, geom_kind, pair_first, pair_second,
                pair_kind, face_edges, joint_axis, joint_rotation, joint_translation, geom_rotation,
                geom_translation, geom_size, geom_radius, geom_centre, pair_band, edge_start, edge_end};
    double *scratch = malloc(sizeof(double) * (size_t)(12 * J + 18 * G + 1));
    if (!scratch)
        return -1;
    double *R = scratch, *t = R + 9 * J, *Rg = t + 3 * J, *tg = Rg + 9 * G, *centre = tg + 3 * G,
           *ext = centre + 3 * G;
    for (long row = 0; row < N; row++) {
        int8_t *o = out + P * row;
        for (long p = 0; p < P; p++)
            o[p] = FREE;
        if (!mask[row])
            continue;
        placements(&T, Q + nq * row, R, t, Rg, tg);
        for (long g = 0; g < G; g++) {
            const double *Rgg = Rg + 9 * g, *gc = geom_centre + 3 * g;
            for (int k = 0; k < 3; k++) {
                centre[3 * g + k] = tg[3 * g + k] + (Rgg[3 * k] * gc[0] + Rgg[3 * k + 1] * gc[1] + Rgg[3 * k + 2] * gc[2]);
                ext[3 * g + k] = extent(Rgg, geom_kind[g], geom_size + 3 * g, geom_radius[g], k);
            }
        }
        for (long p = 0; p < P; p++) {
            long a = pair_first[p], b = pair_second[p];
            double band = pair_band[p];
            if (broad(centre, ext, geom_radius, a, b) > band)
                continue;
            long kind = pair_kind[p];
            int s;
            if (kind == PAIR_BOX_BOX) {
                s = box_box(Rg + 9 * a, tg + 3 * a, geom_size + 3 * a, Rg + 9 * b, tg + 3 * b, geom_size + 3 * b,
                            band, ill_conditioned);
            } else if (kind == PAIR_BOX_CYLINDER) {
                s = box_cylinder(&T, Rg + 9 * a, tg + 3 * a, geom_size + 3 * a, Rg + 9 * b, tg + 3 * b,
                                 geom_size + 3 * b, band);
            } else if (kind == PAIR_BOX_SPHERE) {
                double d = box_sphere(Rg + 9 * a, tg + 3 * a, geom_size + 3 * a, tg + 3 * b, geom_size[3 * b]);
                s = state(d > band, d < -band);
            } else if (kind == PAIR_SPHERE_SPHERE) {
                double d = 0.0;
                for (int k = 0; k < 3; k++)
                    d += (tg[3 * b + k] - tg[3 * a + k]) * (tg[3 * b + k] - tg[3 * a + k]);
                d = sqrt(d) - geom_size[3 * a] - geom_size[3 * b];
                s = state(d > band, d < -band);
            } else {
                s = UNDECIDED;
            }
            o[p] = (int8_t)s;
            if (stop_at_first && s == COLLIDES)
                break;
        }
    }
    free(scratch);
    return 0;
}
