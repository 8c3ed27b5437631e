/* dbw_gw.h: dbw-gatewayd, the task set of the paper on Linux driving the
 * vehicle over CAN (DESIGN.md data flow).
 *
 * Threads (all created by dbw_gw_start, before READY), each in its own file
 * of src/gateway/ (the state they share: dbw_gw_internal.h, private):
 *   canrx  (dbw_gw_canrx.c; sporadic, adopts its table priority): epoll on
 *          the CAN port and an eventfd; decodes every frame (E2E, ranges)
 *          and writes the sensor mailboxes with the kernel receive time;
 *          GPS_LATITUDE and GPS_LONGITUDE are paired by COUNTER into one fix.
 *   tau4   (dbw_gw_tasks.c; periodic 20 ms): sensor mailboxes -> dbw_est ->
 *          integrating memory.
 *   tau1   (dbw_gw_tasks.c; periodic 50 ms): integrating memory + crash
 *          sensor -> ctl_kin_stage_step -> kinematic horizon; flags J2 when
 *          the law is out of its speed tolerance; records the run log.
 *   tau8   (dbw_gw_tasks.c; periodic 10 ms): kinematic horizon ->
 *          ctl_dyn_stage_step -> steering command (or the actual angle held,
 *          or nothing).
 *   tau9   (dbw_gw_tasks.c; periodic 20 ms): ctl_spd_stage_step ->
 *          throttle/brake or a speed setpoint (or nothing).
 *   cantx  (dbw_gw_cantx.c; sporadic, every 20 ms): GW_SYSTEM_CMD,
 *          GW_STEERING_CMD, the traction command, every 100 ms GW_HEARTBEAT
 *          and GW_FAULT; a command whose producer's output is older than its
 *          timeout is NOT sent (the PLC watchdog takes over), and the
 *          heartbeat stops when the supervisor's output is stale.
 *   supervisor (dbw_gw_supervisor.c; periodic 100 ms): mode machine
 *          (dbw_gw_mode), faults, J5/J6/J7 posts; marks the watchdog (only
 *          when every periodic task ran since its last period) and the
 *          STATUS= words, which the main thread sends to systemd
 *          (dbw_gw_notify, same file: no socket and no allocation in the
 *          real-time task).
 *   server (dbw_gw_server.c): J2 law redesign (dbw_gw_law), J3 path reload,
 *          J5 run log, J6 start, J7 stop.
 *   operator (dbw_gw_opthread.c; SCHED_OTHER, only with [dds] enabled): owns
 *          the DDS bridge; its callbacks hand the operator's commands, paths
 *          and tunings to the real-time side through dbw_gw_op.c.
 *   main   (dbw_gw.c): create, describe, start, the requests, the log
 *          drain, stop, destroy (gatewayd_main.c's thread).
 * Logs are queued by the RT threads into bounded FIFOs and printed to stderr
 * by the main thread with sd-daemon priority prefixes.
 * Task bodies are plain functions callable without threads (tests). */
#ifndef DBW_GW_H
#define DBW_GW_H

#include <stdbool.h>
#include <stdio.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"
#include "gateway/dbw_gw_config.h"

struct dbw_gw;

/* Load everything the config names (vehicle, path), check the schedule
 * table, build the control stages, the estimator and the first law. No bus,
 * no threads. Reasons name the file/key. */
dbw_status_t dbw_gw_create(struct dbw_gw **out, const struct dbw_gw_config *cfg,
                           struct dbw_error *err);
void dbw_gw_destroy(struct dbw_gw *g);

/* --check-config: print what was found (config dump, vehicle, path, law,
 * schedule table and its report) to f. */
void dbw_gw_describe(const struct dbw_gw *g, FILE *f);

/* Open the CAN port, start the scheduler and the CAN threads. After DBW_OK
 * the task set runs (IDLE). */
dbw_status_t dbw_gw_start(struct dbw_gw *g, struct dbw_error *err);

/* Post J6 (start) or J7 (stop) from the main thread. */
dbw_status_t dbw_gw_request_start(struct dbw_gw *g, struct dbw_error *err);
dbw_status_t dbw_gw_request_stop(struct dbw_gw *g, struct dbw_error *err);
/* Post J3 (reload the [path] file; refused unless stopped). */
dbw_status_t dbw_gw_request_path_reload(struct dbw_gw *g, struct dbw_error *err);

/* Print queued log lines to f (main thread). Returns the number printed. */
int dbw_gw_drain_logs(struct dbw_gw *g, FILE *f);

/* Main thread, in its loop (every 50 ms): sd_notify WATCHDOG=1 when the
 * supervisor marked progress since the last call, STATUS= when the mode,
 * fault or estimator state changed since the last one sent. A main thread
 * that stops calling it lets systemd's watchdog fire, as a stuck supervisor
 * does. */
void dbw_gw_notify(struct dbw_gw *g);

/* The current mode (enum dbw_gw_mode) as last published; true when the
 * vehicle is stopped with the PLCs disabled (IDLE, or a completed SAFE_STOP). */
int dbw_gw_mode_now(struct dbw_gw *g);
bool dbw_gw_is_quiet(struct dbw_gw *g);

/* Stop every thread, then print the per-task statistics (p50/p99/max of
 * execution and response, misses, overruns) to f. Idempotent. */
void dbw_gw_stop(struct dbw_gw *g, FILE *f);

/* Task bodies (the scheduler calls them; tests may call them directly on a
 * gateway created without start: locks are then skipped). */
void dbw_gw_tau4_run(struct dbw_gw *g, dbw_time_ns now);
void dbw_gw_tau1_run(struct dbw_gw *g, dbw_time_ns now);
void dbw_gw_tau8_run(struct dbw_gw *g, dbw_time_ns now);
void dbw_gw_tau9_run(struct dbw_gw *g, dbw_time_ns now);
void dbw_gw_supervisor_run(struct dbw_gw *g, dbw_time_ns now);
/* J3 (the server, posted by SIGHUP or an operator Path; the scheduler runs it
 * only while stopped): the operator's path when one is waiting, else the
 * [path] file again, rebuilt into a spare of the path objects made at create
 * and handed to tau1, which installs it while stopped. A refused path leaves
 * the old one (logged with its reason). Allocates nothing. */
void dbw_gw_j3_run(struct dbw_gw *g);

/* The operator's Path from the DDS bridge (its path callback): checked and
 * queued for J3 (dbw_gw_op_on_path), then J3 posted. Needs [dds] enabled;
 * tests call it on a gateway created without start (J3 is then not posted:
 * they call dbw_gw_j3_run). */
struct dbw_op_path;
dbw_status_t dbw_gw_operator_path(struct dbw_gw *g, const struct dbw_op_path *p,
                                  struct dbw_error *reason);

#endif
