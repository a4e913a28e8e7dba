/* om_fw_example.c - example firmware loop (see om_fw.h). Static memory only. */
#include "mcu/om_fw.h"

#include "mcu/om_ring.h"
#include "om_omb.h"
#include "om_wit.h"

#if defined(__has_include)
#if __has_include("openmotion/om_cgo.h")
#define OM_FW_HAVE_CGO 1
#endif
#endif
#ifndef OM_FW_HAVE_CGO
#define OM_FW_HAVE_CGO 0
#endif

#if OM_FW_HAVE_CGO
#include "openmotion/om_cgo.h"
#else
#include "openmotion/om_math.h"
#endif

#ifndef OM_FW_INPUT_WITMOTION
#define OM_FW_INPUT_WITMOTION 0
#endif
#ifndef OM_FW_RX_RING
#define OM_FW_RX_RING 512u /* bytes: 44 ms of 115200 baud */
#endif

static uint8_t s_rx_mem[OM_FW_RX_RING];
static om_ring s_rx;
#if OM_FW_INPUT_WITMOTION
static om_wit_dec s_dec;
#else
static om_omb_dec s_dec;
#endif

/* ---- the filter, behind three small functions ---- */
#if OM_FW_HAVE_CGO
static om_cgo_config s_cfg = OM_CGO_CONFIG_DEFAULT;
static om_cgo s_att;
static om_status fw_filter_init(void) { return om_cgo_init(&s_att, &s_cfg); }
static om_status fw_filter_update(const om_imu_sample *s) { return om_cgo_update(&s_att, s); }
static om_quat fw_filter_quat(void) { return om_cgo_get_quat(&s_att); }
#else
/* no filter header in this build: gyro integration only, so the loop still links and runs */
static om_quat s_q;
static uint32_t s_t;
static uint8_t s_have_t;
static om_status fw_filter_init(void)
{
    s_q = om_quat_identity();
    s_have_t = 0;
    return OM_OK;
}
static om_status fw_filter_update(const om_imu_sample *s)
{
    om_real dt = (om_real)(uint32_t)(s->t_us - s_t) * OM_R(1e-6);
    int ok = s_have_t && dt > OM_R(0.0) && dt < OM_R(0.5) && (s->has & OM_HAS_GYRO);
    s_t = s->t_us;
    s_have_t = 1;
    if (!ok) return OM_E_INPUT;
    s_q = om_quat_integrate(s_q, s->gyro_rad_s, dt);
    return OM_OK;
}
static om_quat fw_filter_quat(void) { return s_q; }
#endif

void om_fw_uart_rx_isr(uint8_t byte) { (void)om_ring_put(&s_rx, byte); }

om_status om_fw_init(void)
{
    om_status st = om_ring_init(&s_rx, s_rx_mem, (uint32_t)sizeof s_rx_mem);
    if (st != OM_OK) return st;
#if OM_FW_INPUT_WITMOTION
    st = om_wit_init(&s_dec, NULL);
#else
    st = om_omb_init(&s_dec, NULL);
#endif
    if (st != OM_OK) return st;
    return fw_filter_init();
}

static void on_sample(const om_port_sample *ps)
{
    om_imu_sample s;
    uint8_t frame[OM_OMB_MAX_FRAME];
    size_t n;
    if (om_port_to_imu(ps, &s) != OM_OK) return;
    (void)fw_filter_update(&s); /* rejections are counted by the filter; the state stays valid */
    n = om_omb_encode_attitude(s.t_us, fw_filter_quat(), (uint8_t)OM_FRAME_NED, 0, frame, sizeof frame);
    if (n) om_fw_uart_send(frame, n);
}

unsigned om_fw_poll(void)
{
    uint8_t chunk[64];
    unsigned samples = 0;
    size_t n;
    while ((n = om_ring_read(&s_rx, chunk, sizeof chunk)) > 0) {
        const uint8_t *p = chunk;
        while (n > 0) {
            om_port_sample ps;
#if OM_FW_INPUT_WITMOTION
            size_t k = om_wit_push(&s_dec, p, n, om_fw_time_us());
            while (om_wit_pop(&s_dec, &ps)) {
                on_sample(&ps);
                samples++;
            }
#else
            om_port_attitude att;
            size_t k = om_omb_push(&s_dec, p, n);
            int ev;
            while ((ev = om_omb_pop(&s_dec, &ps, &att)) != OM_OMB_NONE) {
                if (ev == OM_OMB_SAMPLE) {
                    on_sample(&ps);
                    samples++;
                }
            }
#endif
            p += k;
            n -= k;
        }
    }
    return samples;
}

om_status om_fw_run(void)
{
    om_status st = om_fw_init();
    if (st != OM_OK) return st;
    for (;;) (void)om_fw_poll();
}
