/* fuzz_omb.c - OpenMotion binary frame decoder: memory safety (ASan/UBSan), no stall, and the same
 * messages and counters whether the input comes in one block or in random small chunks. */
#include "fuzz_common.h"
#include "om_omb.h"

typedef struct {
    uint32_t n, hash;
    om_port_stats st;
} digest;

static void run(const uint8_t *d, size_t n, int chunked, digest *out)
{
    om_omb_dec dec;
    om_omb_config cfg = OM_OMB_CONFIG_DEFAULT;
    uint32_t seed = n ? d[0] : 0;
    size_t i = 0;
    memset(out, 0, sizeof *out);
    cfg.scale[0] = cfg.scale[1] = cfg.scale[2] = OM_R(0.5);
    FUZZ_REQUIRE(om_omb_init(&dec, &cfg) == OM_OK);
    while (i < n) {
        size_t c = chunked ? fuzz_chunk(&seed) : n - i;
        if (c > n - i) c = n - i;
        while (c) {
            size_t k = om_omb_push(&dec, d + i, c);
            om_port_sample s;
            om_port_attitude a;
            int e;
            FUZZ_REQUIRE(k > 0); /* never stalls: after pop() returned NONE there is room */
            i += k;
            c -= k;
            while ((e = om_omb_pop(&dec, &s, &a)) != OM_OMB_NONE) {
                out->n++;
                out->hash = out->hash * 31u + (e == OM_OMB_SAMPLE ? s.t_us + s.has : a.t_us);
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
