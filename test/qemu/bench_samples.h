/* bench_samples.h - the emulated benchmark's input (generated into build/qemu/ by
 * gen_samples.py: shared BROAD rows when present, else a synthetic trajectory). */
#ifndef OM_BENCH_SAMPLES_H
#define OM_BENCH_SAMPLES_H
#include "openmotion/om_types.h"
#include "openmotion/om_fix.h"
#ifndef OM_BENCH_N
#define OM_BENCH_N 3000
#endif
extern const char om_bench_source[];
extern const om_imu_sample om_bench_samples[OM_BENCH_N];
extern const om_imu_sample_q31 om_bench_samples_q31[OM_BENCH_N];
#endif
