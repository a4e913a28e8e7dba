/* bench.c - instructions per update of every filter on an emulated Cortex-M4F
 * (qemu-system-arm -M mps2-an386 -icount shift=0), printed as "<filter> <N> insn/update".
 *
 * With -icount shift=0 QEMU advances virtual time by exactly 1 ns per instruction, and the
 * SysTick (processor clock source) counts that virtual time: counts are deterministic and
 * proportional to instructions. The ratio is calibrated at start on a loop of known length
 * (2 instructions per iteration). Each filter runs over the same OM_BENCH_N samples (its
 * first-sample initialisation included); the cost of the loop itself (a call of an empty
 * function with the same arguments) is subtracted. SysTick is 24-bit: time is read every 64
 * samples and accumulated in 64 bits.
 *
 * A filter is measured when its header exists (the Makefile passes -DOM_BENCH_<NAME>=1), so
 * the harness picks new filters up by itself. */
#include <stdint.h>
#include <stdio.h>
#include "bench_samples.h"
#if OM_BENCH_MAGLAG
#include "openmotion/om_maglag.h"
#endif
/* the yardstick: the host's textbook 9D Mahony update (host/bench/mahony_textbook.c), with
   the dt computation and sample unpacking a filter does, timed the same way */
#include "bench/mahony_textbook.c"
#if OM_BENCH_CGO
#include "openmotion/om_cgo.h"
#endif
#if OM_BENCH_CGO_Q31
#include "openmotion/om_cgo_q31.h"
#endif
#if OM_BENCH_MEKF
#include "openmotion/om_mekf.h"
#endif
#if OM_BENCH_USQUE
#include "openmotion/om_usque.h"
#endif
#if OM_BENCH_REQUEST
#include "openmotion/om_request.h"
#endif
#if OM_BENCH_PF
#include "openmotion/om_pf.h"
#ifndef OM_BENCH_PF_N
#ifdef OM_PF_DEFAULT_N
#define OM_BENCH_PF_N OM_PF_DEFAULT_N
#else
#define OM_BENCH_PF_N 200
#endif
#endif
/* the particle filter costs O(N) per update: a sixth of the samples keeps the run short */
#define OM_BENCH_PF_SAMPLES (OM_BENCH_N / 6)
#endif

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t tick(void) { return SYST_CVR; }
static uint32_t elapsed(uint32_t a, uint32_t b) { return (a - b) & 0xFFFFFFu; } /* counts down */

static void __attribute__((noinline)) spin(uint32_t n)
{
    __asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n)::"cc");
}

static volatile int g_sink;

typedef om_status (*upd_fn)(void *f, const void *s);
static om_status __attribute__((noinline)) empty_update(void *f, const void *s)
{
    (void)f;
    (void)s;
    return OM_OK;
}

/* total ticks of n calls of fn(f, &samples[i]) */
static uint64_t run(upd_fn fn, void *f, const void *samples, size_t stride, unsigned n)
{
    uint64_t total = 0;
    unsigned i = 0;
    while (i < n) {
        unsigned end = i + 64u < n ? i + 64u : n;
        uint32_t t0 = tick();
        for (; i < end; i++) g_sink += (int)fn(f, (const char *)samples + (size_t)i * stride);
        total += elapsed(t0, tick());
    }
    return total;
}

static om_status __attribute__((noinline)) mahony_update(void *p, const void *sp)
{
    static uint32_t t_prev;
    const om_imu_sample *s = (const om_imu_sample *)sp;
    float dt = t_prev != 0u ? (float)(s->t_us - t_prev) * 1e-6f : 0.0f;
    t_prev = s->t_us;
    om_mahony_textbook_update((om_mahony_textbook *)p, s->gyro_rad_s.x, s->gyro_rad_s.y, s->gyro_rad_s.z,
                              s->acc_m_s2.x, s->acc_m_s2.y, s->acc_m_s2.z, s->mag_ut.x, s->mag_ut.y,
                              s->mag_ut.z, dt);
    return OM_OK;
}

#if OM_BENCH_MAGLAG
/* the magnetometer-latency stage compensates the sample in place: on a copy, as a caller
   would on its own sample (the copy is part of the count, ~10 instructions) */
static om_status __attribute__((noinline)) maglag_update(void *p, const void *sp)
{
    om_imu_sample s = *(const om_imu_sample *)sp;
    om_status st = om_maglag_update((om_maglag *)p, &s);
    g_sink += (int)s.mag_ut.x;
    return st;
}
#endif

static double g_insn_per_tick;
static uint64_t g_base;

static void report(const char *name, uint64_t ticks, unsigned n)
{
    double net = (double)(ticks > g_base ? ticks - g_base : 0u) * g_insn_per_tick / (double)n;
    printf("%s %lu insn/update\n", name, (unsigned long)(net + 0.5));
}

#define BENCH_STD(name, lname, UNAME, SAMPLES, STYPE)                                         \
    do {                                                                                       \
        static om_##lname##_config cfg = OM_##UNAME##_CONFIG_DEFAULT;                          \
        static om_##lname f;                                                                   \
        om_status st_ = om_##lname##_init(&f, &cfg);                                          \
        if (st_ != OM_OK) {                                                                    \
            printf("%s: init failed: %s\n", name, om_status_str(st_));                         \
            fails++;                                                                           \
        } else {                                                                               \
            report(name, run((upd_fn)(void (*)(void))om_##lname##_update, &f, SAMPLES,        \
                             sizeof(STYPE), OM_BENCH_N), OM_BENCH_N);                          \
        }                                                                                      \
    } while (0)

int main(void)
{
    int fails = 0;
    uint32_t t0, t1;
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
    t0 = tick();
    spin(1000000u);
    t1 = tick();
    g_insn_per_tick = 2000000.0 / (double)elapsed(t0, t1);
    g_base = run(empty_update, NULL, om_bench_samples, sizeof(om_imu_sample), OM_BENCH_N);
    printf("bench: %d samples, %s; %.2f insn per SysTick count\n", OM_BENCH_N, om_bench_source,
           g_insn_per_tick);
    {
        static om_mahony_textbook m;
        om_mahony_textbook_init(&m, 0.5f, 0.0f);
        report("mahony-textbook", run(mahony_update, &m, om_bench_samples, sizeof(om_imu_sample), OM_BENCH_N),
               OM_BENCH_N);
    }
#if OM_BENCH_CGO
    BENCH_STD("cgo", cgo, CGO, om_bench_samples, om_imu_sample);
#endif
#if OM_BENCH_CGO_Q31
    BENCH_STD("cgo-q", cgo_q31, CGO_Q31, om_bench_samples_q31, om_imu_sample_q31);
#endif
#if OM_BENCH_MEKF
    BENCH_STD("mekf", mekf, MEKF, om_bench_samples, om_imu_sample);
#endif
#if OM_BENCH_USQUE
    BENCH_STD("usque", usque, USQUE, om_bench_samples, om_imu_sample);
#endif
#if OM_BENCH_REQUEST
    BENCH_STD("request", request, REQUEST, om_bench_samples, om_imu_sample);
#endif
#if OM_BENCH_PF
    {
        static om_pf_config cfg = OM_PF_CONFIG_DEFAULT;
        static om_pf f;
        static om_pf_particle parts[OM_BENCH_PF_N];
        if (om_pf_init(&f, &cfg, parts, OM_BENCH_PF_N) != OM_OK) {
            printf("pf: init failed\n");
            fails++;
        } else {
            uint64_t base = g_base;
            g_base = base * OM_BENCH_PF_SAMPLES / OM_BENCH_N;
            report("pf", run((upd_fn)(void (*)(void))om_pf_update, &f, om_bench_samples, sizeof(om_imu_sample),
                             OM_BENCH_PF_SAMPLES), OM_BENCH_PF_SAMPLES);
            g_base = base;
        }
    }
#endif
#if OM_BENCH_MAGLAG
    {
        static const om_maglag_config cfg = OM_MAGLAG_CONFIG_DEFAULT;
        static om_maglag l;
        if (om_maglag_init(&l, &cfg) != OM_OK) {
            printf("maglag: init failed\n");
            fails++;
        } else {
            report("maglag", run(maglag_update, &l, om_bench_samples, sizeof(om_imu_sample), OM_BENCH_N), OM_BENCH_N);
        }
    }
#endif
    printf("test_qemu_bench: %d passed, %d failed\n", fails ? 0 : 1, fails);
    return fails ? 1 : 0;
}
