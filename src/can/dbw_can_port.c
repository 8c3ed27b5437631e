/* dbw_can_port.c: SocketCAN CAN_RAW port (see dbw_can_port.h). */
#include "can/dbw_can_port.h"

#include <errno.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

static dbw_status_t fail(struct dbw_can_port *port, struct dbw_error *err, dbw_status_t s,
                         const char *what)
{
    int e = errno;
    if (port->fd >= 0)
        close(port->fd);
    port->fd = -1;
    return dbw_error_set(err, s, "CAN %s: %s: %s", port->ifname, what, strerror(e));
}

dbw_status_t dbw_can_port_open(struct dbw_can_port *port, const char *ifname,
                               const uint32_t *rx_ids, size_t n_ids, struct dbw_error *err)
{
    memset(port, 0, sizeof *port);
    port->fd = -1;
    if (!ifname || !*ifname || strlen(ifname) >= sizeof port->ifname)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "CAN interface name '%s' is empty or too long",
                             ifname ? ifname : "(null)");
    strcpy(port->ifname, ifname);
    if (n_ids > DBW_CAN_PORT_MAX_IDS)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "CAN %s: %zu receive IDs, at most %d", ifname,
                             n_ids, DBW_CAN_PORT_MAX_IDS);
    struct can_filter filters[DBW_CAN_PORT_MAX_IDS];
    for (size_t i = 0; i < n_ids; i++) {
        if (rx_ids[i] > CAN_SFF_MASK)
            return dbw_error_set(err, DBW_E_INVALID_ARG,
                                 "CAN %s: receive ID 0x%x is not a standard 11-bit ID", ifname,
                                 (unsigned)rx_ids[i]);
        filters[i].can_id = rx_ids[i];
        filters[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }

    unsigned ifindex = if_nametoindex(ifname);
    if (ifindex == 0)
        return dbw_error_set(err, DBW_E_NO_DEVICE,
                             "CAN interface '%s' does not exist (create it, e.g. "
                             "'ip link add dev %s type vcan', or check the name)",
                             ifname, ifname);

    port->fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (port->fd < 0)
        return fail(port, err, errno == EAFNOSUPPORT ? DBW_E_NO_DEVICE : DBW_E_IO,
                    "socket(PF_CAN) (does this kernel have CAN support?)");

    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    strcpy(ifr.ifr_name, ifname);
    if (ioctl(port->fd, SIOCGIFFLAGS, &ifr) < 0)
        return fail(port, err, DBW_E_IO, "SIOCGIFFLAGS");
    if (!(ifr.ifr_flags & IFF_UP)) {
        close(port->fd);
        port->fd = -1;
        return dbw_error_set(err, DBW_E_NO_DEVICE,
                             "CAN interface '%s' is down (bring it up: 'ip link set %s up', "
                             "with a bitrate for a real controller)",
                             ifname, ifname);
    }

    if (setsockopt(port->fd, SOL_CAN_RAW, CAN_RAW_FILTER, n_ids ? filters : NULL,
                   (socklen_t)(n_ids * sizeof filters[0])) < 0)
        return fail(port, err, DBW_E_IO, "CAN_RAW_FILTER");
    can_err_mask_t emask = CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_TX_TIMEOUT |
                           CAN_ERR_ACK | CAN_ERR_BUSERROR;
    if (setsockopt(port->fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &emask, sizeof emask) < 0)
        return fail(port, err, DBW_E_IO, "CAN_RAW_ERR_FILTER");
    int one = 1;
    if (setsockopt(port->fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0)
        return fail(port, err, DBW_E_IO, "SO_TIMESTAMPNS");
    if (setsockopt(port->fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0)
        return fail(port, err, DBW_E_IO, "SO_RXQ_OVFL");

    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)ifindex;
    if (bind(port->fd, (struct sockaddr *)&addr, sizeof addr) < 0)
        return fail(port, err, DBW_E_IO, "bind");
    port->bus_state = DBW_CAN_BUS_ACTIVE;
    return DBW_OK;
}

void dbw_can_port_close(struct dbw_can_port *port)
{
    if (port->fd >= 0)
        close(port->fd);
    port->fd = -1;
}

int dbw_can_port_fd(const struct dbw_can_port *port)
{
    return port->fd;
}

static dbw_time_ns ts_ns(const struct timespec *t)
{
    return (dbw_time_ns)t->tv_sec * DBW_NS_PER_S + t->tv_nsec;
}

void dbw_can_port_apply_error(enum dbw_can_bus_state *state, struct dbw_can_port_stats *stats,
                              const struct can_frame *f)
{
    stats->rx_error_frames++;
    canid_t cls = f->can_id & CAN_ERR_MASK;
    if (cls & CAN_ERR_BUSOFF) {
        if (*state != DBW_CAN_BUS_OFF)
            stats->bus_off++;
        *state = DBW_CAN_BUS_OFF;
    }
    if (cls & CAN_ERR_RESTARTED) {
        stats->restarts++;
        *state = DBW_CAN_BUS_ACTIVE;
    }
    if ((cls & CAN_ERR_CRTL) && f->can_dlc > 1) {
        uint8_t c = f->data[1];
        if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
            if (*state != DBW_CAN_BUS_PASSIVE && *state != DBW_CAN_BUS_OFF)
                stats->error_passive++;
            if (*state != DBW_CAN_BUS_OFF)
                *state = DBW_CAN_BUS_PASSIVE;
        } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
            if (*state == DBW_CAN_BUS_ACTIVE)
                stats->error_warning++;
            if (*state == DBW_CAN_BUS_ACTIVE)
                *state = DBW_CAN_BUS_WARNING;
        }
#ifdef CAN_ERR_CRTL_ACTIVE
        if (c & CAN_ERR_CRTL_ACTIVE)
            *state = DBW_CAN_BUS_ACTIVE;
#endif
    }
}

dbw_status_t dbw_can_port_recv(struct dbw_can_port *port, struct can_frame *frame,
                               dbw_time_ns *rx_time, enum dbw_can_rx_kind *kind,
                               struct dbw_error *err)
{
    char ctrl[CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t))];
    struct iovec iov = {.iov_base = frame, .iov_len = sizeof *frame};
    struct msghdr msg = {
        .msg_iov = &iov, .msg_iovlen = 1, .msg_control = ctrl, .msg_controllen = sizeof ctrl};
    ssize_t n = recvmsg(port->fd, &msg, MSG_DONTWAIT);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
            return DBW_E_AGAIN;
        return dbw_error_set(err, DBW_E_IO, "CAN %s: recvmsg: %s", port->ifname, strerror(errno));
    }
    if ((size_t)n != sizeof *frame)
        return dbw_error_set(err, DBW_E_IO, "CAN %s: short read of %zd bytes", port->ifname, n);

    struct timespec mono, real;
    clock_gettime(CLOCK_MONOTONIC, &mono);
    clock_gettime(CLOCK_REALTIME, &real);
    dbw_time_ns t = ts_ns(&mono);
    for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level != SOL_SOCKET)
            continue;
        if (c->cmsg_type == SO_TIMESTAMPNS) {
            struct timespec k;
            memcpy(&k, CMSG_DATA(c), sizeof k);
            /* kernel time is CLOCK_REALTIME: shift into the monotonic domain */
            dbw_time_ns age = ts_ns(&real) - ts_ns(&k);
            if (age >= 0 && age < 10 * DBW_NS_PER_S)
                t -= age;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
            uint32_t drops;
            memcpy(&drops, CMSG_DATA(c), sizeof drops);
            port->stats.rx_dropped_kernel = drops;
        }
    }
    *rx_time = t;
    if (frame->can_id & CAN_ERR_FLAG) {
        dbw_can_port_apply_error(&port->bus_state, &port->stats, frame);
        *kind = DBW_CAN_RX_ERROR;
        return DBW_OK;
    }
    port->stats.rx_frames++;
    *kind = DBW_CAN_RX_DATA;
    return DBW_OK;
}

dbw_status_t dbw_can_port_send(struct dbw_can_port *port, const struct can_frame *frame,
                               struct dbw_error *err)
{
    ssize_t n = send(port->fd, frame, sizeof *frame, MSG_DONTWAIT);
    if (n == (ssize_t)sizeof *frame) {
        port->stats.tx_frames++;
        return DBW_OK;
    }
    if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK)) {
        port->stats.tx_nobufs++;
        return dbw_error_set(err, DBW_E_NOBUFS,
                             "CAN %s: transmit queue full (frame 0x%03x dropped)", port->ifname,
                             (unsigned)(frame->can_id & CAN_SFF_MASK));
    }
    port->stats.tx_errors++;
    return dbw_error_set(err, DBW_E_IO, "CAN %s: send 0x%03x: %s", port->ifname,
                         (unsigned)(frame->can_id & CAN_SFF_MASK),
                         n < 0 ? strerror(errno) : "short write");
}

const char *dbw_can_bus_state_name(enum dbw_can_bus_state s)
{
    switch (s) {
    case DBW_CAN_BUS_ACTIVE: return "error-active";
    case DBW_CAN_BUS_WARNING: return "error-warning";
    case DBW_CAN_BUS_PASSIVE: return "error-passive";
    case DBW_CAN_BUS_OFF: return "bus-off";
    }
    return "unknown";
}
