/* fuzz_csv.c - CSV line decoder: memory safety, no stall, split invariance. */
#include "fuzz_common.h"
#include "om_csvdec.h"

typedef struct {
    uint32_t n, hash;
    om_port_stats st;
} digest;

static void run(const uint8_t *d, size_t n, int chunked, digest *out)
{
    static om_csv_dec dec;
    uint32_t seed = n ? d[0] : 0;
    size_t i = 0;
    om_port_sample s;
    memset(out, 0, sizeof *out);
    FUZZ_REQUIRE(om_csv_init(&dec) == OM_OK);
    while (i < n) {
        size_t c = chunked ? fuzz_chunk(&seed) : n - i;
        if (c > n - i) c = n - i;
        while (c) {
            size_t k = om_csv_push(&dec, d + i, c);
            FUZZ_REQUIRE(k > 0);
            i += k;
            c -= k;
            while (om_csv_pop(&dec, &s)) {
                out->n++;
                out->hash = out->hash * 31u + s.t_us + s.has;
            }
        }
    }
    if (om_csv_finish(&dec, &s)) {
        out->n++;
        out->hash = out->hash * 31u + s.t_us + s.has;
    }
    out->st = dec.st;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    digest a, b;
    run(data, size, 0, &a);
    run(data, size, 1, &b);
    FUZZ_REQUIRE(a.n == b.n && a.hash == b.hash && memcmp(&a.st, &b.st, sizeof a.st) == 0);
    return 0;
}
