/* mahony_textbook.c - textbook 9D Mahony AHRS update (see mahony_textbook.h). Written
 * after the widely copied MahonyAHRSupdate(): same operations, plain float, sqrtf for
 * the inverse square root (no bit hack, so -Wpedantic and strict aliasing stay clean). */
#include "bench/mahony_textbook.h"

#include <math.h>

void om_mahony_textbook_init(om_mahony_textbook *m, float kp, float ki)
{
    m->q0 = 1.0f;
    m->q1 = m->q2 = m->q3 = 0.0f;
    m->ix = m->iy = m->iz = 0.0f;
    m->two_kp = 2.0f * kp;
    m->two_ki = 2.0f * ki;
}

static float inv_sqrt(float x) { return 1.0f / sqrtf(x); }

void om_mahony_textbook_update(om_mahony_textbook *m, float gx, float gy, float gz, float ax, float ay,
                               float az, float mx, float my, float mz, float dt)
{
    float q0 = m->q0, q1 = m->q1, q2 = m->q2, q3 = m->q3;
    float recip, q0q0, q0q1, q0q2, q0q3, q1q1, q1q2, q1q3, q2q2, q2q3, q3q3;
    float hx, hy, bx, bz, halfvx, halfvy, halfvz, halfwx, halfwy, halfwz, halfex, halfey, halfez, qa, qb, qc;

    if ((ax == 0.0f && ay == 0.0f && az == 0.0f) || (mx == 0.0f && my == 0.0f && mz == 0.0f)) {
        /* the textbook falls back to its IMU-only update here; the yardstick just integrates */
        gx *= 0.5f * dt; gy *= 0.5f * dt; gz *= 0.5f * dt;
    } else {
        recip = inv_sqrt(ax * ax + ay * ay + az * az);
        ax *= recip; ay *= recip; az *= recip;
        recip = inv_sqrt(mx * mx + my * my + mz * mz);
        mx *= recip; my *= recip; mz *= recip;

        q0q0 = q0 * q0; q0q1 = q0 * q1; q0q2 = q0 * q2; q0q3 = q0 * q3;
        q1q1 = q1 * q1; q1q2 = q1 * q2; q1q3 = q1 * q3;
        q2q2 = q2 * q2; q2q3 = q2 * q3; q3q3 = q3 * q3;

        /* reference direction of the earth's field */
        hx = 2.0f * (mx * (0.5f - q2q2 - q3q3) + my * (q1q2 - q0q3) + mz * (q1q3 + q0q2));
        hy = 2.0f * (mx * (q1q2 + q0q3) + my * (0.5f - q1q1 - q3q3) + mz * (q2q3 - q0q1));
        bx = sqrtf(hx * hx + hy * hy);
        bz = 2.0f * (mx * (q1q3 - q0q2) + my * (q2q3 + q0q1) + mz * (0.5f - q1q1 - q2q2));

        /* estimated directions of gravity and field */
        halfvx = q1q3 - q0q2;
        halfvy = q0q1 + q2q3;
        halfvz = q0q0 - 0.5f + q3q3;
        halfwx = bx * (0.5f - q2q2 - q3q3) + bz * (q1q3 - q0q2);
        halfwy = bx * (q1q2 - q0q3) + bz * (q0q1 + q2q3);
        halfwz = bx * (q0q2 + q1q3) + bz * (0.5f - q1q1 - q2q2);

        /* error: sum of cross products between estimated and measured directions */
        halfex = (ay * halfvz - az * halfvy) + (my * halfwz - mz * halfwy);
        halfey = (az * halfvx - ax * halfvz) + (mz * halfwx - mx * halfwz);
        halfez = (ax * halfvy - ay * halfvx) + (mx * halfwy - my * halfwx);

        if (m->two_ki > 0.0f) {
            m->ix += m->two_ki * halfex * dt;
            m->iy += m->two_ki * halfey * dt;
            m->iz += m->two_ki * halfez * dt;
            gx += m->ix; gy += m->iy; gz += m->iz;
        }
        gx += m->two_kp * halfex;
        gy += m->two_kp * halfey;
        gz += m->two_kp * halfez;
        gx *= 0.5f * dt; gy *= 0.5f * dt; gz *= 0.5f * dt;
    }
    qa = q0; qb = q1; qc = q2;
    q0 += (-qb * gx - qc * gy - q3 * gz);
    q1 += (qa * gx + qc * gz - q3 * gy);
    q2 += (qa * gy - qb * gz + q3 * gx);
    q3 += (qa * gz + qb * gy - qc * gx);
    recip = inv_sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    m->q0 = q0 * recip; m->q1 = q1 * recip; m->q2 = q2 * recip; m->q3 = q3 * recip;
}
