/* startup.c - minimal Cortex-M startup for QEMU's mps2-an385 (Cortex-M3) and mps2-an386
 * (Cortex-M4F) boards, running newlib with semihosting (rdimon.specs).
 *
 * The vector table sits at 0x0 (the boards' SSRAM1, where QEMU's ELF loader puts .text).
 * Reset_Handler enables the FPU first when built for one (CPACR CP10/CP11 full access;
 * newlib's start code and any float code would otherwise fault), then enters newlib's
 * _start (rdimon crt0): it zeroes .bss, sets up the heap/stack from semihosting, calls
 * main() and reports the exit through semihosting. .data needs no copy: it is linked at
 * its load address in SSRAM2 (mps2.ld), which the ELF loader fills directly.
 * SysTick is the instruction counter of bench.c (-icount shift=0: deterministic). */
#include <stdint.h>

extern void _start(void);
extern uint32_t __stack_top;
extern char **environ;

/* The tests' environment: OM_TEST_QUICK=1 as in the double and sanitizer variants (loops
 * shortened, every assertion kept): emulated soft-float cores run ~100x slower than the host.
 * environ lives in .data, which the ELF loader fills and crt0 does not touch. */
static char env_quick[] = "OM_TEST_QUICK=1";
static char *env_list[] = {env_quick, 0};

void Reset_Handler(void);
void Default_Handler(void);

void Reset_Handler(void)
{
#if defined(__ARM_FP)
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= (0xFu << 20);
    __asm volatile("dsb\n isb" ::: "memory");
#endif
    environ = env_list;
    _start();
    for (;;) {
    }
}

void Default_Handler(void)
{
    for (;;) {
    }
}

typedef void (*vec_fn)(void);
__attribute__((section(".vectors"), used)) static const vec_fn vectors[16] = {
    (vec_fn)(uintptr_t)&__stack_top, Reset_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, 0, 0, 0, 0,
    Default_Handler, Default_Handler, 0, Default_Handler, Default_Handler};
