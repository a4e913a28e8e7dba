/* fuzz_common.h - shared by the libFuzzer targets: derive a chunking from the input and abort
 * when two chunkings of the same bytes disagree (split invariance is fuzzed, not only safety). */
#ifndef OM_FUZZ_COMMON_H
#define OM_FUZZ_COMMON_H
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* chunk sizes from a seed: 1..64 bytes, deterministic */
static inline size_t fuzz_chunk(uint32_t *seed)
{
    *seed = *seed * 1103515245u + 12345u;
    return 1u + (*seed >> 16) % 64u;
}

#define FUZZ_REQUIRE(c) \
    do {                \
        if (!(c)) abort(); \
    } while (0)
#endif
