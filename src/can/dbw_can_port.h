/* dbw_can_port.h: one SocketCAN CAN_RAW port, non-blocking, for epoll loops.
 *
 * A port is bound to one interface by name, receives exactly the frame IDs it
 * was opened with (kernel CAN_RAW filters) plus controller error frames, carries
 * a kernel receive timestamp on every frame (SO_TIMESTAMPNS, CLOCK_REALTIME
 * domain converted to CLOCK_MONOTONIC at receive), and never blocks: a full
 * transmit queue is counted and reported, never retried in a loop.
 *
 * Only this module (with sched/) reads clocks; it allocates nothing after open. */
#ifndef DBW_CAN_PORT_H
#define DBW_CAN_PORT_H

#include <linux/can.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"

/* Most IDs one port can filter for. */
#define DBW_CAN_PORT_MAX_IDS 64

/* Controller state as seen through error frames. */
enum dbw_can_bus_state {
    DBW_CAN_BUS_ACTIVE = 0, /* error-active: normal */
    DBW_CAN_BUS_WARNING,    /* error counters above the warning level */
    DBW_CAN_BUS_PASSIVE,    /* error-passive */
    DBW_CAN_BUS_OFF,        /* bus-off: the controller no longer transmits */
};

/* Counters of one port; monotonic since open. */
struct dbw_can_port_stats {
    uint64_t rx_frames;         /* data frames received (after kernel filter) */
    uint64_t rx_error_frames;   /* error frames received */
    uint64_t rx_dropped_kernel; /* frames the kernel dropped for this socket (SO_RXQ_OVFL) */
    uint64_t tx_frames;         /* frames handed to the kernel */
    uint64_t tx_nobufs;         /* sends refused: transmit queue full (ENOBUFS/EAGAIN) */
    uint64_t tx_errors;         /* other send failures (ENETDOWN, ...) */
    uint64_t bus_off;           /* bus-off events */
    uint64_t error_passive;     /* transitions to error-passive */
    uint64_t error_warning;     /* transitions to error-warning */
    uint64_t restarts;          /* controller restarts after bus-off */
};

struct dbw_can_port {
    int fd;                           /* -1 when closed */
    char ifname[16];                  /* interface name (IFNAMSIZ) */
    enum dbw_can_bus_state bus_state; /* last state reported by error frames */
    struct dbw_can_port_stats stats;
};

/* What one receive produced. */
enum dbw_can_rx_kind {
    DBW_CAN_RX_DATA = 0, /* a data frame in *frame */
    DBW_CAN_RX_ERROR,    /* an error frame: port->bus_state and stats were updated */
};

/* Open a CAN_RAW socket on interface `ifname`, receiving only the standard
 * (11-bit) IDs in rx_ids[0..n_ids) (n_ids may be 0: receive data from none) and
 * error frames. Fails with DBW_E_NO_DEVICE and a message naming the interface
 * when it does not exist or is down, DBW_E_INVALID_ARG for a bad ID or too
 * many IDs, DBW_E_IO (with errno text) for other socket errors. On failure the
 * port is left closed (fd = -1). */
dbw_status_t dbw_can_port_open(struct dbw_can_port *port, const char *ifname,
                               const uint32_t *rx_ids, size_t n_ids, struct dbw_error *err);

/* Close the port (idempotent). */
void dbw_can_port_close(struct dbw_can_port *port);

/* The socket's file descriptor, for epoll (EPOLLIN). */
int dbw_can_port_fd(const struct dbw_can_port *port);

/* Receive one frame without blocking. DBW_OK: *kind says whether *frame holds a
 * data frame (its kernel timestamp in *rx_time, CLOCK_MONOTONIC ns) or an error
 * frame was consumed (bus state updated). DBW_E_AGAIN: nothing queued.
 * DBW_E_IO: socket error (message in err). Hot path: no allocation. */
dbw_status_t dbw_can_port_recv(struct dbw_can_port *port, struct can_frame *frame,
                               dbw_time_ns *rx_time, enum dbw_can_rx_kind *kind,
                               struct dbw_error *err);

/* Send one classic frame without blocking. DBW_E_NOBUFS when the transmit queue
 * is full (counted in stats.tx_nobufs; the caller drops the frame, the next
 * period sends a fresh one), DBW_E_IO for other failures (counted). Hot path. */
dbw_status_t dbw_can_port_send(struct dbw_can_port *port, const struct can_frame *frame,
                               struct dbw_error *err);

/* Apply one received error frame to a bus state and counters (pure; used by
 * dbw_can_port_recv and by unit tests). */
void dbw_can_port_apply_error(enum dbw_can_bus_state *state, struct dbw_can_port_stats *stats,
                              const struct can_frame *err_frame);

/* Human name of a bus state ("error-active", "bus-off", ...). */
const char *dbw_can_bus_state_name(enum dbw_can_bus_state s);

#endif
