/* om_ring.c - lock-free SPSC byte ring. */
#include "mcu/om_ring.h"

om_status om_ring_init(om_ring *r, uint8_t *storage, uint32_t size)
{
    if (!r || !storage || size < 2u || (size & (size - 1u)) != 0u || size > 0x80000000u) return OM_E_ARG;
    r->buf = storage;
    r->mask = size - 1u;
    r->head = 0;
    r->tail = 0;
    r->overflows = 0;
    return OM_OK;
}

int om_ring_put(om_ring *r, uint8_t b)
{
    uint32_t h = r->head;
    OM_RING_BARRIER();
    if (h - r->tail > r->mask) { /* full: size bytes waiting */
        r->overflows = r->overflows + 1u;
        return 0;
    }
    r->buf[h & r->mask] = b;
    OM_RING_BARRIER(); /* the byte is stored before the consumer can see the new head */
    r->head = h + 1u;
    return 1;
}

size_t om_ring_write(om_ring *r, const uint8_t *p, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!om_ring_put(r, p[i])) {
            r->overflows = r->overflows + (uint32_t)(n - i - 1u);
            break;
        }
    return i;
}

size_t om_ring_read(om_ring *r, uint8_t *out, size_t cap)
{
    uint32_t t = r->tail, h = r->head, n;
    size_t i;
    OM_RING_BARRIER(); /* read head before the bytes it publishes */
    n = h - t;
    if (n > cap) n = (uint32_t)cap;
    for (i = 0; i < n; i++) out[i] = r->buf[(t + (uint32_t)i) & r->mask];
    OM_RING_BARRIER(); /* bytes copied out before the producer may overwrite them */
    r->tail = t + n;
    return n;
}

uint32_t om_ring_count(const om_ring *r) { return r->head - r->tail; }
uint32_t om_ring_overflows(const om_ring *r) { return r->overflows; }
