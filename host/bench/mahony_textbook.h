/* mahony_textbook.h - the speed yardstick of `make bench`: a plain textbook 9D Mahony
 * update (the well-known MahonyAHRSupdate form: normalise acc and mag, reference field
 * from the rotated mag, error = sum of cross products, integral term, first-order
 * quaternion integration, normalisation). No rejection, no timestamps beyond dt, no
 * robustness: it exists only to be timed beside the library's filters. Host only. */
#ifndef OM_MAHONY_TEXTBOOK_H
#define OM_MAHONY_TEXTBOOK_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct om_mahony_textbook {
    float q0, q1, q2, q3;               /* quaternion, scalar first */
    float ix, iy, iz;                   /* integral feedback */
    float two_kp, two_ki;               /* 2 * proportional / integral gain */
} om_mahony_textbook;

void om_mahony_textbook_init(om_mahony_textbook *m, float kp, float ki);
/* gyro rad/s, acc and mag any unit, dt s (the classic signature with dt added) */
void om_mahony_textbook_update(om_mahony_textbook *m, float gx, float gy, float gz, float ax, float ay,
                               float az, float mx, float my, float mz, float dt);

#ifdef __cplusplus
}
#endif
#endif
