/* dbw_gw_canrx.c: the canrx thread (sporadic, its table priority): epoll on
 * the CAN port and an eventfd, each frame decoded into the sensor mailboxes
 * (see dbw_gw.h). */
#include "gateway/dbw_gw_internal.h"

#include <sys/epoll.h>
#include <unistd.h>

/* ---- canrx ------------------------------------------------------------------ */
void dbw_gw_canrx_frame(struct dbw_gw *g, const struct can_frame *fr, dbw_time_ns t)
{
    dbw_can_any_msg m;
    struct dbw_can_rx_info info;
    dbw_status_t dst = dbw_can_decode(&g->rx, fr, t, &m, sizeof m, &info, NULL);
    if (info.alarm != DBW_CAN_E2E_ALARM_NONE && info.desc) {
        /* a burst of invalid frames or a second sender on an input: the
         * supervisor stops the car with the reason (a single bad frame is
         * only counted) */
        atomic_fetch_add_explicit(info.alarm == DBW_CAN_E2E_ALARM_BURST ? &g->rx_bursts
                                                                        : &g->rx_conflicts,
                                  1, memory_order_relaxed);
        uint32_t none = 0;
        atomic_compare_exchange_strong(
            &g->rx_alarm, &none, ((uint32_t)info.alarm << 8) | (uint32_t)(info.desc->index & 0xFF));
    }
    if (dst != DBW_OK) {
        /* counted per message and reason by the codec; totals for telemetry and the log */
        if (info.reject > DBW_CAN_REJ_NONE && info.reject < DBW_CAN_REJ_COUNT)
            atomic_fetch_add_explicit(&g->rx_rej[info.reject], 1, memory_order_relaxed);
        return;
    }
    /* the generated typed struct and decode functions (compile-time names: a
     * signal renamed in the DBC fails the build, no string lookup per frame) */
#define DEC(msg, field) minibaja_##msg##_##field##_decode(m.msg.field)
    const struct dbw_can_msg_desc *d = info.desc;
    if (d == g->d_steer) {
        struct rep_steer r = {DEC(steering_report, angle_actual),
                              DEC(steering_report, angle_cmd),
                              DEC(steering_report, enabled) > 0.5,
                              DEC(steering_report, override) > 0.5,
                              DEC(steering_report, fault_sensor) > 0.5 ||
                                  DEC(steering_report, fault_drive) > 0.5 ||
                                  DEC(steering_report, fault_power) > 0.5,
                              (int)DEC(steering_report, disengage_reason)};
        dbw_mbox_latest_write(&g->mb_steer, &r, t);
    } else if (d == g->d_trac) {
        struct rep_trac r = {DEC(traction_report, speed),
                             (int)DEC(traction_report, mode),
                             DEC(traction_report, enabled) > 0.5,
                             DEC(traction_report, override) > 0.5,
                             DEC(traction_report, fault_throttle) > 0.5 ||
                                 DEC(traction_report, fault_brake) > 0.5 ||
                                 DEC(traction_report, fault_speed_sensor) > 0.5,
                             (int)DEC(traction_report, disengage_reason)};
        dbw_mbox_latest_write(&g->mb_trac, &r, t);
    } else if (d == g->d_wheel) {
        struct rep_wheel r = {DEC(wheel_speed_report, rear_left),
                              DEC(wheel_speed_report, rear_right)};
        dbw_mbox_latest_write(&g->mb_wheel, &r, t);
    } else if (d == g->d_compass) {
        struct rep_compass r = {DEC(compass_heading, heading), (int)DEC(compass_heading, status)};
        if (r.status != 2) /* FAULT: no reading */
            dbw_mbox_latest_write(&g->mb_compass, &r, t);
    } else if (d == g->d_crash) {
        struct rep_crash r = {DEC(crash_sensor_report, obstacle) > 0.5,
                              (int)DEC(crash_sensor_report, status),
                              DEC(crash_sensor_report, distance)};
        dbw_mbox_latest_write(&g->mb_crash, &r, t);
    } else if (d == g->d_lat) {
        g->lat_have = true;
        g->lat_counter = (int)DEC(gps_latitude, counter);
        g->lat_deg = DEC(gps_latitude, latitude);
        g->lat_hdop = DEC(gps_latitude, hdop);
        g->lat_quality = (int)DEC(gps_latitude, fix_quality);
    } else if (d == g->d_lon) {
        if (g->lat_have && g->lat_counter == (int)DEC(gps_longitude, counter)) {
            struct dbw_est_gps_fix fx = {g->lat_deg, DEC(gps_longitude, longitude), g->lat_hdop,
                                         g->lat_quality, t};
            dbw_mbox_latest_write(&g->mb_gps, &fx, t);
        }
        g->lat_have = false;
    }
#undef DEC
}

void *dbw_gw_canrx_main(void *arg)
{
    struct dbw_gw *g = arg;
    struct dbw_error e;
    if (dbw_sched_adopt_thread(g->sched, DBW_TASK_CANRX, &e) != DBW_OK) {
        snprintf(g->adopt_msg[0], sizeof g->adopt_msg[0], "canrx: %s (runs at normal priority)",
                 e.msg);
        atomic_store(&g->adopt_fail[0], 1);
    }
    int ep = epoll_create1(EPOLL_CLOEXEC);
    struct epoll_event ev = {.events = EPOLLIN, .data.fd = dbw_can_port_fd(&g->port)};
    epoll_ctl(ep, EPOLL_CTL_ADD, ev.data.fd, &ev);
    struct epoll_event ev2 = {.events = EPOLLIN, .data.fd = g->efd};
    epoll_ctl(ep, EPOLL_CTL_ADD, g->efd, &ev2);
    while (atomic_load(&g->run)) {
        struct epoll_event got[2];
        int n = epoll_wait(ep, got, 2, 200);
        if (n <= 0)
            continue;
        dbw_time_ns rel = dbw_sched_now();
        int64_t c0 = thread_cpu_ns();
        for (int k = 0; k < 64; k++) {
            struct can_frame fr;
            dbw_time_ns t;
            enum dbw_can_rx_kind kind;
            dbw_status_t st = dbw_can_port_recv(&g->port, &fr, &t, &kind, NULL);
            if (st != DBW_OK)
                break;
            if (kind == DBW_CAN_RX_DATA)
                dbw_gw_canrx_frame(g, &fr, t);
            else if (g->port.bus_state == DBW_CAN_BUS_OFF)
                atomic_store(&g->bus_off, 1);
        }
        dbw_sched_record_job(g->sched, DBW_TASK_CANRX, rel, rel, dbw_sched_now(),
                             thread_cpu_ns() - c0);
    }
    close(ep);
    dbw_sched_release_thread();
    return NULL;
}
