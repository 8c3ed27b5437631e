/* dbw_time.h: time as a plain integer of nanoseconds (CLOCK_MONOTONIC unless
 * a name says otherwise). Pure functions take time as a parameter; only sched/
 * and can/ read clocks. */
#ifndef DBW_TIME_H
#define DBW_TIME_H

#include <stdint.h>

typedef int64_t dbw_time_ns;

#define DBW_NS_PER_MS INT64_C(1000000)
#define DBW_NS_PER_S INT64_C(1000000000)

#endif
