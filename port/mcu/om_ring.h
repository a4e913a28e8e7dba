/**
 * @file om_ring.h
 * @brief Interrupt-safe single-producer single-consumer byte ring buffer.
 *
 * One producer (typically the UART receive interrupt) calls om_ring_put()/om_ring_write(); one
 * consumer (the main loop) calls om_ring_read(). No locks: the producer only writes `head`, the
 * consumer only writes `tail`; both are free-running 32-bit counters (count = head - tail, mod
 * 2^32), the storage size is a power of two. Every shared access is volatile and ordered by
 * OM_RING_BARRIER() (a compiler barrier by default, which is enough on single-core Cortex-M;
 * define it to a DMB for multi-core parts). A full ring drops the new byte and counts it.
 * The caller owns the storage: static uint8_t rx_mem[256]; om_ring_init(&rx, rx_mem, 256);
 */
#ifndef OM_RING_H
#define OM_RING_H

#include <stddef.h>
#include <stdint.h>

#include "openmotion/om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifndef OM_RING_BARRIER
#if defined(__GNUC__) || defined(__clang__)
#define OM_RING_BARRIER() __asm__ __volatile__("" ::: "memory")
#else
#define OM_RING_BARRIER() ((void)0)
#endif
#endif

typedef struct om_ring {
    volatile uint8_t *buf;
    uint32_t mask;
    volatile uint32_t head;      /* written by the producer only */
    volatile uint32_t tail;      /* written by the consumer only */
    volatile uint32_t overflows; /* written by the producer only */
} om_ring;

/** @brief Attaches storage of `size` bytes (a power of two, >= 2). @return OM_OK or OM_E_ARG */
om_status om_ring_init(om_ring *r, uint8_t *storage, uint32_t size) OM_WARN_UNUSED;
/** @brief Producer: one byte. @return 1, or 0 if the ring was full (byte dropped, counted) */
int om_ring_put(om_ring *r, uint8_t b);
/** @brief Producer: up to n bytes. @return bytes stored (the rest dropped and counted) */
size_t om_ring_write(om_ring *r, const uint8_t *p, size_t n);
/** @brief Consumer: up to cap bytes. @return bytes read */
size_t om_ring_read(om_ring *r, uint8_t *out, size_t cap);
/** @brief Bytes waiting (either side). */
uint32_t om_ring_count(const om_ring *r);
/** @brief Bytes dropped because the ring was full. */
uint32_t om_ring_overflows(const om_ring *r);

#ifdef __cplusplus
}
#endif
#endif /* OM_RING_H */
