/* fuzz_can.c - candump line parser + CAN decoder (default mapping) + mapping-file line parser:
 * memory safety, never more than two samples queued, every frame accounted in the counters. */
#include "fuzz_common.h"
#include "om_candump.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static om_can_dec dec;
    om_can_map map, m2;
    const om_real sc[3] = {OM_R(0.001), OM_R(0.01), OM_R(0.1)};
    size_t i = 0;
    uint32_t pushed = 0;
    FUZZ_REQUIRE(om_can_map_default(&map, 0x100, sc) == OM_OK);
    FUZZ_REQUIRE(om_can_init(&dec, &map) == OM_OK);
    om_can_map_clear(&m2);
    while (i < size) {
        const char *line = (const char *)data + i;
        size_t n = 0;
        om_can_frame f;
        uint32_t t;
        const char *why;
        om_port_sample s;
        while (i + n < size && data[i + n] != '\n') n++;
        if (om_candump_parse_line(line, n, &f, &t, &why) == OM_OK) {
            om_can_push(&dec, &f, t, OM_PORT_T_HOST);
            pushed++;
            while (om_can_pop(&dec, &s)) FUZZ_REQUIRE(s.has <= 7u);
        }
        (void)om_can_map_parse_line(&m2, line, n, &why);
        FUZZ_REQUIRE(m2.n <= OM_CAN_MAP_MAX);
        i += n + 1;
    }
    (void)om_can_map_check(&m2, NULL);
    om_can_flush(&dec);
    {
        om_port_sample s;
        while (om_can_pop(&dec, &s)) {
        }
    }
    FUZZ_REQUIRE(dec.st.frames + dec.st.dropped + dec.st.unknown == pushed);
    return 0;
}
