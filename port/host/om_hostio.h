/**
 * @file om_hostio.h
 * @brief Host back ends of the port layer (Linux/POSIX): serial (termios), SocketCAN, gs_usb over
 *        libusb-1.0. Thin: they move bytes/frames; decoding is in port/om_*.c.
 *
 * Read calls return > 0 (bytes or frames), 0 (timeout or EINTR: check your stop flag), or a
 * negative om_status: OM_E_IO for a device that went away (read returned 0, EIO, POLLHUP) or
 * another I/O error; the message is in err.
 */
#ifndef OM_HOSTIO_H
#define OM_HOSTIO_H

#include <stddef.h>
#include <stdint.h>

#include "om_can.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- serial ------------------------------------------------------------- */
typedef struct om_serial {
    int fd;
} om_serial;

/** @brief 1 if `baud` is a standard rate this system's termios supports. */
int om_serial_baud_ok(long baud);
/** @brief Opens DEV in raw 8N1 mode, no flow control, at `baud`. @return OM_OK, OM_E_ARG, OM_E_IO */
int om_serial_open(om_serial *s, const char *dev, long baud, char *err, size_t errlen);
/** @brief Waits up to timeout_ms for bytes. @return bytes, 0, or OM_E_IO (disconnected/error) */
long om_serial_read(om_serial *s, uint8_t *buf, size_t cap, int timeout_ms, char *err, size_t errlen);
void om_serial_close(om_serial *s);

/* ---- plain file descriptor (files, stdin, pipes) -------------------------- */
/** @brief poll + read on any fd. @return bytes, 0 (timeout/EINTR), -1 at end of file, OM_E_IO */
long om_fd_read(int fd, uint8_t *buf, size_t cap, int timeout_ms, char *err, size_t errlen);

/* ---- SocketCAN ----------------------------------------------------------- */
typedef struct om_socketcan {
    int fd;
} om_socketcan;
/** @brief Opens a raw CAN socket bound to IFACE. On a kernel without CAN support this fails with
 *  a message saying so. @return OM_OK, OM_E_IO */
int om_socketcan_open(om_socketcan *s, const char *iface, char *err, size_t errlen);
/** @brief One frame (t_us = host receive time, CLOCK_MONOTONIC). @return 1, 0, OM_E_IO */
int om_socketcan_read(om_socketcan *s, om_can_frame *f, int timeout_ms, char *err, size_t errlen);
void om_socketcan_close(om_socketcan *s);

/* ---- gs_usb over libusb-1.0 ------------------------------------------------ */
typedef struct om_usb_gs {
    void *ctx;    /* libusb_context* */
    void *handle; /* libusb_device_handle* */
    int claimed;
    int hw_ts;
} om_usb_gs;
/** @brief Finds VID:PID, claims interface 0, runs the gs_usb setup (port/om_gsusb.h) for
 *  `bitrate` on channel 0 and starts it. @return OM_OK, OM_E_IO (no device: message says so) */
int om_usb_gs_open(om_usb_gs *u, uint16_t vid, uint16_t pid, uint32_t bitrate, char *err, size_t errlen);
/** @brief One received frame. @return 1, 0 (timeout), OM_E_IO (unplugged/error) */
int om_usb_gs_read(om_usb_gs *u, om_can_frame *f, int timeout_ms, char *err, size_t errlen);
void om_usb_gs_close(om_usb_gs *u);

/** @brief Monotonic host clock in microseconds, mod 2^32. */
uint32_t om_host_now_us(void);

#ifdef __cplusplus
}
#endif
#endif /* OM_HOSTIO_H */
