/* fuzz_wit.c - WitMotion decoder: memory safety, no stall, split invariance (sensor-time samples;
 * host-time samples depend on arrival by design, so now_us is constant here). */
#include "fuzz_common.h"
#include "om_wit.h"

typedef struct {
    uint32_t n, hash;
    om_port_stats st;
} digest;

static void run(const uint8_t *d, size_t n, int chunked, digest *out)
{
    static om_wit_dec dec;
    uint32_t seed = n ? d[0] : 0;
    size_t i = 0;
    memset(out, 0, sizeof *out);
    FUZZ_REQUIRE(om_wit_init(&dec, NULL) == OM_OK);
    while (i < n) {
        size_t c = chunked ? fuzz_chunk(&seed) : n - i;
        if (c > n - i) c = n - i;
        while (c) {
            size_t k = om_wit_push(&dec, d + i, c, 1234u);
            om_port_sample s;
            FUZZ_REQUIRE(k > 0);
            i += k;
            c -= k;
            while (om_wit_pop(&dec, &s)) {
                out->n++;
                out->hash = out->hash * 31u + s.t_us + s.has + (uint32_t)s.counts[0][0];
            }
        }
    }
    out->st = dec.st;
    FUZZ_REQUIRE(dec.st.bytes_skipped <= n);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    digest a, b;
    run(data, size, 0, &a);
    run(data, size, 1, &b);
    FUZZ_REQUIRE(a.n == b.n && a.hash == b.hash && memcmp(&a.st, &b.st, sizeof a.st) == 0);
    return 0;
}
