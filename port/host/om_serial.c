/* om_serial.c - POSIX serial back end (termios raw mode, poll timeouts) and fd reads. */
#define _DEFAULT_SOURCE 1
#include "host/om_hostio.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "openmotion/om_types.h"

struct baud_map {
    long baud;
    speed_t code;
};
static const struct baud_map bauds[] = {
    {50, B50},         {75, B75},         {110, B110},       {134, B134},       {150, B150},
    {200, B200},       {300, B300},       {600, B600},       {1200, B1200},     {1800, B1800},
    {2400, B2400},     {4800, B4800},     {9600, B9600},     {19200, B19200},   {38400, B38400},
    {57600, B57600},   {115200, B115200}, {230400, B230400},
#ifdef B460800
    {460800, B460800},
#endif
#ifdef B500000
    {500000, B500000},
#endif
#ifdef B576000
    {576000, B576000},
#endif
#ifdef B921600
    {921600, B921600},
#endif
#ifdef B1000000
    {1000000, B1000000},
#endif
#ifdef B1152000
    {1152000, B1152000},
#endif
#ifdef B1500000
    {1500000, B1500000},
#endif
#ifdef B2000000
    {2000000, B2000000},
#endif
#ifdef B2500000
    {2500000, B2500000},
#endif
#ifdef B3000000
    {3000000, B3000000},
#endif
#ifdef B3500000
    {3500000, B3500000},
#endif
#ifdef B4000000
    {4000000, B4000000},
#endif
};

static int baud_code(long baud, speed_t *code)
{
    size_t i;
    for (i = 0; i < sizeof bauds / sizeof bauds[0]; i++) {
        if (bauds[i].baud == baud) {
            *code = bauds[i].code;
            return 1;
        }
    }
    return 0;
}

int om_serial_baud_ok(long baud)
{
    speed_t c;
    return baud_code(baud, &c);
}

int om_serial_open(om_serial *s, const char *dev, long baud, char *err, size_t errlen)
{
    struct termios t;
    speed_t code;
    int fd;
    if (!s || !dev) return OM_E_ARG;
    s->fd = -1;
    if (!baud_code(baud, &code)) {
        snprintf(err, errlen, "%s: unsupported baud rate %ld (standard rates 50..4000000)", dev, baud);
        return OM_E_ARG;
    }
    fd = open(dev, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errlen, "%s: cannot open: %s", dev, strerror(errno));
        return OM_E_IO;
    }
    if (tcgetattr(fd, &t) != 0) {
        snprintf(err, errlen, "%s: not a serial port (tcgetattr: %s)", dev, strerror(errno));
        close(fd);
        return OM_E_IO;
    }
    /* raw mode, as cfmakeraw(): no line editing, no echo, no translation, 8N1, no flow control */
    t.c_iflag &= (tcflag_t) ~(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF | IXANY);
    t.c_oflag &= (tcflag_t)~OPOST;
    t.c_lflag &= (tcflag_t) ~(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= (tcflag_t) ~(CSIZE | PARENB | CSTOPB | CRTSCTS);
    t.c_cflag |= (tcflag_t)(CS8 | CREAD | CLOCAL);
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    if (cfsetispeed(&t, code) != 0 || cfsetospeed(&t, code) != 0 || tcsetattr(fd, TCSANOW, &t) != 0) {
        snprintf(err, errlen, "%s: cannot set %ld baud raw mode: %s", dev, baud, strerror(errno));
        close(fd);
        return OM_E_IO;
    }
    s->fd = fd;
    return OM_OK;
}

long om_fd_read(int fd, uint8_t *buf, size_t cap, int timeout_ms, char *err, size_t errlen)
{
    struct pollfd p;
    ssize_t n;
    int r;
    p.fd = fd;
    p.events = POLLIN;
    p.revents = 0;
    r = poll(&p, 1, timeout_ms);
    if (r < 0) {
        if (errno == EINTR) return 0;
        snprintf(err, errlen, "poll: %s", strerror(errno));
        return OM_E_IO;
    }
    if (r == 0) return 0;
    n = read(fd, buf, cap);
    if (n > 0) return (long)n;
    if (n == 0) return -1;
    if (errno == EINTR || errno == EAGAIN) return 0;
    snprintf(err, errlen, "read: %s", strerror(errno));
    return OM_E_IO;
}

long om_serial_read(om_serial *s, uint8_t *buf, size_t cap, int timeout_ms, char *err, size_t errlen)
{
    struct pollfd p;
    ssize_t n;
    int r;
    if (!s || s->fd < 0) return OM_E_ARG;
    p.fd = s->fd;
    p.events = POLLIN;
    p.revents = 0;
    r = poll(&p, 1, timeout_ms);
    if (r < 0) {
        if (errno == EINTR) return 0;
        snprintf(err, errlen, "poll: %s", strerror(errno));
        return OM_E_IO;
    }
    if (r == 0) return 0;
    n = read(s->fd, buf, cap);
    if (n > 0) return (long)n;
    if (n == 0) {
        snprintf(err, errlen, "device disconnected (read returned end of file)");
        return OM_E_IO;
    }
    if (errno == EINTR || errno == EAGAIN) {
        if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) {
            snprintf(err, errlen, "device disconnected (hang-up)");
            return OM_E_IO;
        }
        return 0;
    }
    if (errno == EIO || errno == ENXIO || errno == ENODEV)
        snprintf(err, errlen, "device disconnected (read: %s)", strerror(errno));
    else
        snprintf(err, errlen, "read: %s", strerror(errno));
    return OM_E_IO;
}

void om_serial_close(om_serial *s)
{
    if (s && s->fd >= 0) {
        close(s->fd);
        s->fd = -1;
    }
}

uint32_t om_host_now_us(void)
{
    struct timespec ts;
    uint64_t us;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
    return (uint32_t)(us & 0xFFFFFFFFu);
}
