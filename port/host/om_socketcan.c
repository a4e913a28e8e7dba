/* om_socketcan.c - SocketCAN back end (Linux AF_CAN raw socket). */
#define _DEFAULT_SOURCE 1
#include "host/om_hostio.h"

#include <errno.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#include "openmotion/om_types.h"

int om_socketcan_open(om_socketcan *s, const char *iface, char *err, size_t errlen)
{
    struct sockaddr_can addr;
    struct ifreq ifr;
    int fd;
    if (!s || !iface) return OM_E_ARG;
    s->fd = -1;
    if (strlen(iface) >= IFNAMSIZ) {
        snprintf(err, errlen, "%s: interface name too long", iface);
        return OM_E_ARG;
    }
    fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        if (errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT)
            snprintf(err, errlen,
                     "SocketCAN is not available: this kernel has no CAN support (socket(AF_CAN): %s); "
                     "load the can and can_raw modules, or use --candump FILE or --usb VID:PID",
                     strerror(errno));
        else
            snprintf(err, errlen, "SocketCAN: socket(AF_CAN): %s", strerror(errno));
        return OM_E_IO;
    }
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, iface, strlen(iface) + 1);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        snprintf(err, errlen, "SocketCAN: no CAN interface '%s' (%s); see `ip link`", iface, strerror(errno));
        close(fd);
        return OM_E_IO;
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        snprintf(err, errlen, "SocketCAN: bind %s: %s", iface, strerror(errno));
        close(fd);
        return OM_E_IO;
    }
    s->fd = fd;
    return OM_OK;
}

int om_socketcan_read(om_socketcan *s, om_can_frame *f, int timeout_ms, char *err, size_t errlen)
{
    struct pollfd p;
    struct can_frame cf;
    ssize_t n;
    int r;
    if (!s || s->fd < 0 || !f) return OM_E_ARG;
    p.fd = s->fd;
    p.events = POLLIN;
    p.revents = 0;
    r = poll(&p, 1, timeout_ms);
    if (r < 0) return errno == EINTR ? 0 : OM_E_IO;
    if (r == 0) return 0;
    n = read(s->fd, &cf, sizeof cf);
    if (n < 0) {
        if (errno == EINTR || errno == EAGAIN) return 0;
        snprintf(err, errlen, "SocketCAN: read: %s (interface down?)", strerror(errno));
        return OM_E_IO;
    }
    memset(f, 0, sizeof *f);
    if ((size_t)n < sizeof cf) { /* short read: report as an impossible DLC so it is counted */
        f->dlc = 0xFF;
        return 1;
    }
    f->flags = (uint8_t)(((cf.can_id & CAN_EFF_FLAG) ? OM_CAN_F_EXT : 0u) |
                         ((cf.can_id & CAN_RTR_FLAG) ? OM_CAN_F_RTR : 0u) |
                         ((cf.can_id & CAN_ERR_FLAG) ? OM_CAN_F_ERR : 0u));
    f->id = (cf.can_id & CAN_EFF_FLAG) ? (cf.can_id & CAN_EFF_MASK) : (cf.can_id & CAN_SFF_MASK);
    f->dlc = cf.can_dlc;
    memcpy(f->data, cf.data, 8);
    return 1;
}

void om_socketcan_close(om_socketcan *s)
{
    if (s && s->fd >= 0) {
        close(s->fd);
        s->fd = -1;
    }
}
