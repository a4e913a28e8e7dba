/* om_math.c - attitude math; see om_math.h for conventions. */
#include "openmotion/om_math.h"

om_status om_v3_normalize(om_vec3 a, om_real min_norm, om_vec3 *out)
{
    om_real n2, n;
    if (out == NULL) {
        return OM_E_DEGENERATE;
    }
    /* any NaN/Inf component makes n2 NaN/Inf, and so does overflow: one test covers all */
    n2 = om_v3_dot(a, a);
    if (!om_isfinite(n2) || !(n2 > OM_R(0.0))) {
        return OM_E_DEGENERATE;
    }
    n = om_sqrt(n2);
    if (!(n > min_norm)) {
        return OM_E_DEGENERATE;
    }
    *out = om_v3_scale(a, OM_R(1.0) / n);
    return OM_OK;
}

om_quat om_quat_normalize(om_quat q)
{
    om_real n2 = om_quat_dot(q, q);
    om_real n;
    if (!om_isfinite(n2) || !(n2 > OM_REAL_EPS * OM_REAL_EPS)) {
        return om_quat_identity();
    }
    n = OM_R(1.0) / om_sqrt(n2);
    return om_q(q.w * n, q.x * n, q.y * n, q.z * n);
}

om_quat om_quat_canonical(om_quat q)
{
    return q.w < OM_R(0.0) ? om_q(-q.w, -q.x, -q.y, -q.z) : q;
}

om_real om_quat_angle(om_quat a, om_quat b)
{
    om_quat d = om_quat_mul(a, om_quat_conj(b));
    om_real v = om_sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    /* atan2 form keeps full precision for small angles, where acos(|w|) does not */
    return OM_R(2.0) * om_atan2(v, om_fabs(d.w));
}

om_quat om_quat_from_rotvec(om_vec3 rv)
{
    om_real th2 = om_v3_dot(rv, rv);
    om_real th;
    om_real c, s;
    /* float: below 0.1 rad; double: below 1e-3 rad, where the omitted terms are < 1e-23 */
    if (th2 < (OM_REAL_IS_DOUBLE ? OM_R(1e-6) : OM_R(0.01))) {
        /* |th| < 0.1 rad (every gyro step at sane rates): sin(th/2)/th and cos(th/2) by their
         * series to th^4; the first omitted terms are th^6/46080 < 3e-11 (below float's
         * resolution), and no sin/cos call on the hot path */
        s = OM_R(0.5) - th2 * (OM_R(1.0) / OM_R(48.0) - th2 / OM_R(3840.0));
        c = OM_R(1.0) - th2 * (OM_R(0.125) - th2 / OM_R(384.0));
    } else {
        th = om_sqrt(th2);
        s = om_sin(OM_R(0.5) * th) / th;
        c = om_cos(OM_R(0.5) * th);
    }
    return om_q(c, rv.x * s, rv.y * s, rv.z * s);
}

om_vec3 om_quat_to_rotvec(om_quat q)
{
    om_quat c = om_quat_canonical(om_quat_normalize(q));
    om_real v = om_sqrt(c.x * c.x + c.y * c.y + c.z * c.z);
    om_real k;
    if (v < OM_R(1e-6)) {
        k = OM_R(2.0) / (c.w > OM_R(0.0) ? c.w : OM_R(1.0)); /* 2 atan2(v,w)/v -> 2/w */
    } else {
        k = OM_R(2.0) * om_atan2(v, c.w) / v;
    }
    return om_v3(c.x * k, c.y * k, c.z * k);
}

om_quat om_quat_integrate(om_quat q, om_vec3 omega_rad_s, om_real dt_s)
{
    /* qdot = 1/2 q (x) (0, omega): body rate multiplies on the right */
    om_quat dq = om_quat_from_rotvec(om_v3_scale(omega_rad_s, dt_s));
    return om_quat_normalize(om_quat_mul(q, dq));
}

om_quat om_quat_slerp(om_quat a, om_quat b, om_real t)
{
    om_quat d;
    om_vec3 rv;
    if (om_quat_dot(a, b) < OM_R(0.0)) {
        b = om_q(-b.w, -b.x, -b.y, -b.z);
    }
    d = om_quat_mul(om_quat_conj(a), b);
    rv = om_quat_to_rotvec(d);
    return om_quat_normalize(om_quat_mul(a, om_quat_from_rotvec(om_v3_scale(rv, t))));
}

om_mat3 om_mat3_identity(void)
{
    om_mat3 r = {{{OM_R(1.0), OM_R(0.0), OM_R(0.0)},
                  {OM_R(0.0), OM_R(1.0), OM_R(0.0)},
                  {OM_R(0.0), OM_R(0.0), OM_R(1.0)}}};
    return r;
}

om_mat3 om_mat3_mul(const om_mat3 *a, const om_mat3 *b)
{
    om_mat3 r;
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            r.m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
        }
    }
    return r;
}

om_mat3 om_mat3_transpose(const om_mat3 *a)
{
    om_mat3 r;
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            r.m[i][j] = a->m[j][i];
        }
    }
    return r;
}

om_vec3 om_mat3_mul_vec(const om_mat3 *a, om_vec3 v)
{
    return om_v3(a->m[0][0] * v.x + a->m[0][1] * v.y + a->m[0][2] * v.z,
                 a->m[1][0] * v.x + a->m[1][1] * v.y + a->m[1][2] * v.z,
                 a->m[2][0] * v.x + a->m[2][1] * v.y + a->m[2][2] * v.z);
}

om_mat3 om_mat3_skew(om_vec3 v)
{
    om_mat3 r = {{{OM_R(0.0), -v.z, v.y}, {v.z, OM_R(0.0), -v.x}, {-v.y, v.x, OM_R(0.0)}}};
    return r;
}

om_real om_mat3_det(const om_mat3 *a)
{
    const om_real(*m)[3] = a->m;
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

om_mat3 om_quat_to_mat(om_quat q)
{
    om_mat3 r;
    om_real w, x, y, z;
    q = om_quat_normalize(q);
    w = q.w; x = q.x; y = q.y; z = q.z;
    r.m[0][0] = OM_R(1.0) - OM_R(2.0) * (y * y + z * z);
    r.m[0][1] = OM_R(2.0) * (x * y - w * z);
    r.m[0][2] = OM_R(2.0) * (x * z + w * y);
    r.m[1][0] = OM_R(2.0) * (x * y + w * z);
    r.m[1][1] = OM_R(1.0) - OM_R(2.0) * (x * x + z * z);
    r.m[1][2] = OM_R(2.0) * (y * z - w * x);
    r.m[2][0] = OM_R(2.0) * (x * z - w * y);
    r.m[2][1] = OM_R(2.0) * (y * z + w * x);
    r.m[2][2] = OM_R(1.0) - OM_R(2.0) * (x * x + y * y);
    return r;
}

om_quat om_quat_from_mat(const om_mat3 *r)
{
    /* Shepperd: pivot on the largest of w^2, x^2, y^2, z^2 so no division is by a small number */
    const om_real(*m)[3] = r->m;
    om_real tr = m[0][0] + m[1][1] + m[2][2];
    om_real s;
    om_quat q;
    if (tr >= m[0][0] && tr >= m[1][1] && tr >= m[2][2]) {
        s = om_sqrt(om_fabs(OM_R(1.0) + tr)) * OM_R(2.0);
        if (!(s > OM_REAL_EPS)) {
            return om_quat_identity();
        }
        q = om_q(OM_R(0.25) * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s);
    } else if (m[0][0] >= m[1][1] && m[0][0] >= m[2][2]) {
        s = om_sqrt(om_fabs(OM_R(1.0) + m[0][0] - m[1][1] - m[2][2])) * OM_R(2.0);
        if (!(s > OM_REAL_EPS)) {
            return om_quat_identity();
        }
        q = om_q((m[2][1] - m[1][2]) / s, OM_R(0.25) * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s);
    } else if (m[1][1] >= m[2][2]) {
        s = om_sqrt(om_fabs(OM_R(1.0) + m[1][1] - m[0][0] - m[2][2])) * OM_R(2.0);
        if (!(s > OM_REAL_EPS)) {
            return om_quat_identity();
        }
        q = om_q((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, OM_R(0.25) * s, (m[1][2] + m[2][1]) / s);
    } else {
        s = om_sqrt(om_fabs(OM_R(1.0) + m[2][2] - m[0][0] - m[1][1])) * OM_R(2.0);
        if (!(s > OM_REAL_EPS)) {
            return om_quat_identity();
        }
        q = om_q((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, OM_R(0.25) * s);
    }
    return om_quat_canonical(om_quat_normalize(q));
}

void om_quat_to_euler(om_quat q, om_real *roll, om_real *pitch, om_real *yaw)
{
    om_mat3 r = om_quat_to_mat(q);
    om_real sp = om_clamp(-r.m[2][0], OM_R(-1.0), OM_R(1.0));
    om_real ro, pi, ya;
    /* below ~0.03 deg from the pole the roll/yaw split is numerically meaningless */
    if (om_fabs(sp) > OM_R(1.0) - OM_R(1e-7) * (OM_REAL_IS_DOUBLE ? OM_R(1.0) : OM_R(10.0))) {
        pi = sp > OM_R(0.0) ? OM_PI / OM_R(2.0) : -OM_PI / OM_R(2.0);
        ro = OM_R(0.0);
        ya = om_atan2(-r.m[0][1], r.m[1][1]);
    } else {
        pi = om_asin(sp);
        ro = om_atan2(r.m[2][1], r.m[2][2]);
        ya = om_atan2(r.m[1][0], r.m[0][0]);
    }
    if (roll != NULL) { *roll = ro; }
    if (pitch != NULL) { *pitch = pi; }
    if (yaw != NULL) { *yaw = ya; }
}

om_quat om_quat_from_euler(om_real roll, om_real pitch, om_real yaw)
{
    om_real cr = om_cos(OM_R(0.5) * roll), sr = om_sin(OM_R(0.5) * roll);
    om_real cp = om_cos(OM_R(0.5) * pitch), sp = om_sin(OM_R(0.5) * pitch);
    om_real cy = om_cos(OM_R(0.5) * yaw), sy = om_sin(OM_R(0.5) * yaw);
    /* qz(yaw) (x) qy(pitch) (x) qx(roll) */
    return om_q(cy * cp * cr + sy * sp * sr,
                cy * cp * sr - sy * sp * cr,
                cy * sp * cr + sy * cp * sr,
                sy * cp * cr - cy * sp * sr);
}

om_vec3 om_quat_to_mrp(om_quat q)
{
    om_quat c = om_quat_canonical(om_quat_normalize(q));
    om_real k = OM_R(1.0) / (OM_R(1.0) + c.w); /* w >= 0 so 1 + w >= 1 */
    return om_v3(c.x * k, c.y * k, c.z * k);
}

om_quat om_quat_from_mrp(om_vec3 p)
{
    om_real p2 = om_v3_dot(p, p);
    om_real k;
    if (!om_isfinite(p2)) {
        return om_quat_identity();
    }
    k = OM_R(1.0) / (OM_R(1.0) + p2);
    return om_q((OM_R(1.0) - p2) * k, OM_R(2.0) * p.x * k, OM_R(2.0) * p.y * k, OM_R(2.0) * p.z * k);
}

/* NED <-> ENU: a 180 deg turn about (1,1,0)/sqrt2 swaps x,y and flips z; it is its own inverse. */
/* NED <-> ENU: (0, h, h, 0) (x) q with h = 1/sqrt(2) (the 180-deg turn about the bisector of
   north and east, its own inverse), written out: h (-(x + y), w + z, w - z, y - x); then the
   canonical sign */
om_quat om_quat_to_ned(om_quat q, om_frame frame)
{
    const om_real h = OM_R(0.70710678118654752);
    om_quat t;
    if (frame != OM_FRAME_ENU) {
        return q;
    }
    t.w = -h * (q.x + q.y);
    t.x = h * (q.w + q.z);
    t.y = h * (q.w - q.z);
    t.z = h * (q.y - q.x);
    return om_quat_canonical(t);
}

om_quat om_quat_from_ned(om_quat q_ned, om_frame frame) { return om_quat_to_ned(q_ned, frame); }

/* (cos(t/2), sin(t/2)) of the angle t = atan2(y, x), without trigonometry: the half angle
   bisects (1, 0) and (x, y)/r, r = |(x, y)|, so it points along (r + x, y); for x < 0 that
   sum cancels, and the same direction is (|y|, (r - x) sgn y) (the two differ by the factor
   (r - x)/|y| > 0). (0, 0) gives (1, 0): angle 0, as atan2(0, 0). */
static void half_angle(om_real x, om_real y, om_real *c, om_real *s)
{
    om_real r = om_sqrt(x * x + y * y), u, v, n;
    if (x >= OM_R(0.0)) {
        u = r + x;
        v = y;
    } else {
        u = om_fabs(y);
        v = y < OM_R(0.0) ? x - r : r - x;
    }
    n = om_sqrt(u * u + v * v);
    if (!(n > OM_R(0.0))) {
        *c = OM_R(1.0);
        *s = OM_R(0.0);
        return;
    }
    *c = u / n;
    *s = v / n;
}

om_status om_quat_from_acc_mag(om_vec3 acc_m_s2, const om_vec3 *mag, om_quat *q_ned)
{
    /* ZYX: R = Rz(yaw) Ry(pitch) Rx(roll), so down in the sensor frame is
       d = -a/|a| = (-sin p, sin r cos p, cos r cos p): roll = atan2(d_y, d_z),
       pitch = atan2(-d_x, rho), rho = |(d_y, d_z)| = cos p. The magnetometer levelled by
       Ry Rx has horizontal part (m_n, m_e), and yaw = atan2(-m_e, m_n) zeroes its east
       component: TRIAD with gravity as the trusted vector, built from half angles (no
       rotation matrix, no atan2). At the pole (rho = 0) roll is 0, as atan2(0, 0). */
    om_real n2, k, dx, dy, dz, rho, cr = OM_R(1.0), sr = OM_R(0.0);
    om_real hrc, hrs, hpc, hps, hyc = OM_R(1.0), hys = OM_R(0.0);
    om_status st = OM_OK;
    om_quat q;
    if (q_ned == NULL) {
        return OM_E_ARG;
    }
    n2 = om_v3_dot(acc_m_s2, acc_m_s2);
    if (!(n2 > OM_R(0.0)) || !om_isfinite(n2)) {
        return OM_E_DEGENERATE; /* zero, NaN, infinite (or overflowing) */
    }
    k = OM_R(-1.0) / om_sqrt(n2);
    dx = acc_m_s2.x * k;
    dy = acc_m_s2.y * k;
    dz = acc_m_s2.z * k;
    rho = om_sqrt(dy * dy + dz * dz);
    if (rho > OM_R(0.0)) {
        cr = dz / rho;
        sr = dy / rho;
    }
    half_angle(dz, dy, &hrc, &hrs);
    half_angle(rho, -dx, &hpc, &hps);
    if (mag != NULL) {
        om_real mx = mag->x, my = mag->y, mz = mag->z;
        om_real mn = rho * mx - dx * (sr * my + cr * mz);
        om_real me = cr * my - sr * mz;
        om_real h2 = mn * mn + me * me, m2 = mx * mx + my * my + mz * mz;
        /* |(m_n, m_e)| = |d x m|: below 1e-3 |m| the field is (nearly) vertical, no heading */
        if (h2 > OM_R(1e-6) * m2 && om_isfinite(m2)) {
            half_angle(mn, -me, &hyc, &hys);
        } else {
            st = OM_PARTIAL;
        }
    }
    /* q = (hyc, 0, 0, hys) (x) (hpc, 0, hps, 0) (x) (hrc, hrs, 0, 0) */
    {
        om_real pw = hpc * hrc, px = hpc * hrs, py = hps * hrc, pz = -hps * hrs;
        q.w = hyc * pw - hys * pz;
        q.x = hyc * px - hys * py;
        q.y = hyc * py + hys * px;
        q.z = hyc * pz + hys * pw;
    }
    *q_ned = om_quat_canonical(q);
    return st;
}

void om_quat_to_paper(om_quat q, om_real qbar[4])
{
    qbar[0] = q.x; qbar[1] = q.y; qbar[2] = q.z; qbar[3] = q.w;
}

om_quat om_quat_from_paper(const om_real qbar[4])
{
    return om_q(qbar[3], qbar[0], qbar[1], qbar[2]);
}

om_mat3 om_paper_attitude_matrix(const om_real qbar[4])
{
    /* eq. 3 as printed: [v x] = [[0, vz, -vy], [-vz, 0, vx], [vy, -vx, 0]] */
    om_real x = qbar[0], y = qbar[1], z = qbar[2], w = qbar[3];
    om_real s = w * w - (x * x + y * y + z * z);
    om_real v[3] = {x, y, z};
    om_mat3 sk = {{{OM_R(0.0), z, -y}, {-z, OM_R(0.0), x}, {y, -x, OM_R(0.0)}}};
    om_mat3 a;
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            a.m[i][j] = (i == j ? s : OM_R(0.0)) + OM_R(2.0) * v[i] * v[j] - OM_R(2.0) * w * sk.m[i][j];
        }
    }
    return a;
}

/* ---- the library's own float kernels (om_math.h, "float kernels") ------------------------
 * Polynomials from Cephes (S. L. Moshier, "Methods and Programs for Mathematical Functions",
 * 1989: sinf/cosf, atanf, expf, logf), evaluated in float; arguments reduced with Cody-Waite
 * splittings of pi/2 and ln 2 (the high parts have trailing zero bits, so k * high is exact
 * for the k that occur). Errors measured against double libm by test_math over dense sweeps. */

/* float <-> its bits, through a union (C99 6.5.2.3: reading another member reinterprets) */
typedef union {
    float f;
    uint32_t u;
} om_fbits;

static float fabs_(float x) { return x < 0.0f ? -x : x; }

/* the float of a bit pattern (NaN, infinities, powers of two) */
static float from_bits(uint32_t u)
{
    om_fbits b;
    b.u = u;
    return b.f;
}

/* nearest integer of v (ties away from zero), |v| < 2^31 */
static int round_(float v) { return (int)(v + (v >= 0.0f ? 0.5f : -0.5f)); }

/* sin(r) and cos(r) for |r| <= pi/4, z = r^2 (Cephes sinf/cosf polynomials) */
static float k_sin(float r, float z)
{
    return r + r * z * (-1.6666654611e-1f + z * (8.3321608736e-3f + z * -1.9515295891e-4f));
}
static float k_cos(float z)
{
    return 1.0f - 0.5f * z + z * z * (4.166664568298827e-2f + z * (-1.388731625493765e-3f + z * 2.443315711809948e-5f));
}

/* a quiet NaN */
static float nan_(void) { return from_bits(0x7fc00000u); }

/* sin (cos_shift 0) or cos (1) of x: x = k pi/2 + r, |r| <= pi/4, with pi/2 in three parts
 * (8 and 11 significant bits, then the rest rounded): k * part is exact for the first two
 * while |k| < 2^13 (|x| < 12868), where the reduced argument is within ~3e-11 (the third
 * product's rounding); above, the second product rounds too: up to 1e-6 below 65536 rad
 * (measured). Beyond 65536 rad (10^4 turns; float resolves x itself only to 2^-7 rad there)
 * whole turns are taken off in float first: a finite value, the same angle for sin and cos,
 * within ulp(x) of the exact one. NaN and Inf give NaN. */
static float sin_cos(float x, int cos_shift)
{
    float fk, r, z, v;
    int k;
    if (!(fabs_(x) < 65536.0f)) {
        float t = x * 1.59154943e-1f; /* turns */
        if (!(fabs_(t) < 3.4e38f)) {
            return nan_(); /* NaN, +-Inf */
        }
        /* from 2^23 turns on, float x is a whole number of turns */
        x = fabs_(t) < 8388608.0f ? (t - (float)(int32_t)t) * 6.28318548f : 0.0f;
    }
    k = round_(x * 6.36619772e-1f); /* 2/pi */
    fk = (float)k;
    r = ((x - fk * 1.5703125f) - fk * 4.837512969970703125e-4f) - fk * 7.549789954891882e-8f;
    z = r * r;
    k += cos_shift;
    v = (k & 1) ? k_cos(z) : k_sin(r, z);
    return (k & 2) ? -v : v;
}

float om_sinf(float x) { return sin_cos(x, 0); }
float om_cosf(float x) { return sin_cos(x, 1); }

static uint32_t sign_(float v)
{
    om_fbits b;
    b.f = v;
    return b.u >> 31;
}

/* square root of a float whatever om_real is: om_sqrt of a float build (VSQRT, om_sqrtf or
   sqrtf), libm's sqrtf in a double one (always hosted) */
#if OM_REAL_IS_DOUBLE
#define sqrt_ sqrtf
#else
#define sqrt_ om_sqrt
#endif

/* sqrt by the restoring bit-by-bit method on the significand (the algorithm of fdlibm's
 * e_sqrtf.c): x = m 2^e, e made even, one result bit per step from 2^24 down, then
 * round-to-nearest-even from the remainder. Exact (correctly rounded) for every float. */
float om_sqrtf(float x)
{
    om_fbits b;
    uint32_t ix, q = 0u, s = 0u, r = 0x01000000u, t;
    int e;
    b.f = x;
    ix = b.u;
    if ((ix & 0x7fffffffu) == 0u) {
        return x; /* +-0 */
    }
    if (ix >= 0x7f800000u) {
        return ix == 0x7f800000u ? x : nan_(); /* +Inf; NaN and every negative */
    }
    e = (int)(ix >> 23);
    if (e == 0) { /* subnormal: normalise */
        while ((ix & 0x00800000u) == 0u) {
            ix <<= 1;
            e--;
        }
        e++;
    }
    e -= 127;
    ix = (ix & 0x007fffffu) | 0x00800000u;
    if (e & 1) {
        ix += ix;
    }
    e = (e - (e & 1)) / 2;
    ix += ix;
    while (r != 0u) {
        t = s + r;
        if (t <= ix) {
            s = t + r;
            ix -= t;
            q += r;
        }
        ix += ix;
        r >>= 1;
    }
    if (ix != 0u) {
        q += q & 1u; /* round to nearest, ties to even */
    }
    return from_bits((q >> 1) + 0x3f000000u + ((uint32_t)e << 23));
}

/* atan2: t = min(|x|, |y|) / max(|x|, |y|) in [0, 1], above tan(pi/8) mapped by
 * t -> (t - 1)/(t + 1) (atan t = pi/4 + atan of that), then Cephes' atanf polynomial on
 * |t| <= tan(pi/8); the octant and the signs as C's atan2 (+-0 included; Inf/Inf is the
 * diagonal) */
float om_atan2f(float y, float x)
{
    float ax = fabs_(x), ay = fabs_(y), t, z, r = 0.0f;
    int steep = ay > ax;
    if (ax != ax || ay != ay) {
        return x + y; /* NaN */
    }
    t = steep ? ax / ay : (ax > 0.0f ? ay / ax : 0.0f);
    if (t != t) {
        t = 1.0f; /* both infinite */
    }
    if (t > 4.14213562e-1f) { /* tan(pi/8) */
        t = (t - 1.0f) / (t + 1.0f);
        r = 7.85398163e-1f;
    }
    z = t * t;
    r += (((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z * t + t;
    if (steep) {
        r = 1.57079637f - r;
    }
    if (sign_(x)) {
        r = 3.14159274f - r;
    }
    return sign_(y) ? -r : r;
}

/* asin x = atan2(x, sqrt(1 - x^2)), acos x = atan2(sqrt(1 - x^2), x); (1 - x)(1 + x) keeps
 * 1 - x^2 accurate near |x| = 1, and is negative (NaN root, NaN result) for |x| > 1 */
float om_asinf(float x) { return om_atan2f(x, sqrt_((1.0f - x) * (1.0f + x))); }
float om_acosf(float x) { return om_atan2f(sqrt_((1.0f - x) * (1.0f + x)), x); }

/* exp: x = n ln2 + r, |r| <= ln2/2 (ln 2 = 0.693359375 - 2.12194440e-4, the first part with
 * 9 significant bits), Cephes' expf polynomial, scaled by 2^n in two steps (each factor a
 * normal float). Results below FLT_MIN (x < -87.3365) are flushed to 0, above FLT_MAX +Inf. */
float om_expf(float x)
{
    float fk, r, p;
    int n, n1;
    if (!(x < 88.7228394f)) {
        return x != x ? x : from_bits(0x7f800000u); /* NaN stays NaN, the rest is +Inf */
    }
    if (!(x > -87.3365479f)) {
        return 0.0f;
    }
    n = round_(x * 1.44269504f);
    fk = (float)n;
    r = (x - fk * 0.693359375f) + fk * 2.12194440e-4f;
    p = (((((1.9875691500e-4f * r + 1.3981999507e-3f) * r + 8.3334519073e-3f) * r + 4.1665795894e-2f) * r +
          1.6666665459e-1f) * r + 5.0000001201e-1f) * (r * r) + r + 1.0f;
    n1 = n / 2;
    return p * from_bits((uint32_t)(n1 + 127) << 23) * from_bits((uint32_t)(n - n1 + 127) << 23);
}

/* log: x = m 2^e with m in [sqrt(1/2), sqrt(2)), Cephes' logf polynomial in m - 1 and
 * e ln 2 in the two parts of exp(); log 0 = -Inf, log of a negative or NaN is NaN */
float om_logf(float x)
{
    om_fbits b;
    float m, z, y, fe;
    int e = 0;
    if (!(x > 0.0f) || !(x < 3.4028235e38f)) {
        if (x == 0.0f) {
            return from_bits(0xff800000u); /* -Inf */
        }
        return x > 0.0f ? x : nan_(); /* +Inf; NaN for x < 0, -Inf and NaN */
    }
    b.f = x;
    if (b.u < 0x00800000u) { /* subnormal: scale by 2^23 */
        b.f = x * 8388608.0f;
        e = -23;
    }
    e += (int)(b.u >> 23) - 126;
    b.u = (b.u & 0x007fffffu) | 0x3f000000u; /* m in [0.5, 1) */
    m = b.f;
    if (m < 7.07106781e-1f) {
        e--;
        m = m + m - 1.0f;
    } else {
        m = m - 1.0f;
    }
    z = m * m;
    y = m * z * ((((((((7.0376836292e-2f * m - 1.1514610310e-1f) * m + 1.1676998740e-1f) * m - 1.2420140846e-1f) * m +
                     1.4249322787e-1f) * m - 1.6668057665e-1f) * m + 2.0000714765e-1f) * m - 2.4999993993e-1f) * m +
                 3.3333331174e-1f);
    fe = (float)e;
    y -= 2.12194440e-4f * fe;
    y -= 0.5f * z;
    return (m + y) + 0.693359375f * fe;
}

/* floor: |x| >= 2^23 is integral already (and NaN/Inf stay) */
float om_floorf(float x)
{
    float t;
    if (!(fabs_(x) < 8388608.0f)) {
        return x;
    }
    t = (float)(int32_t)x;
    return t > x ? t - 1.0f : t;
}
