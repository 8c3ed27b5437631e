/* dbw_est_cfg.h: the [estimation] keys of struct dbw_est_config (tau4), for the
 * daemon's config file and any other file that embeds them.
 *
 *   DBW_EST_CFG_KEYS(T, m, "estimation")
 * expands to the table entries for the struct dbw_est_config member m of the
 * caller's struct T; put it inside a struct dbw_cfg_key array, and call
 * dbw_est_config_check(&cfg.m, err) from the schema's check. Keys (defaults
 * from dbw_est_config_default; the datum keys are required):
 *   datum_lat_deg datum_lon_deg datum_h_m period_s gps_period_s gps_latency_s
 *   gps_timeout_s gps_sigma_m gps_hdop_max gps_quality_min gate_sigma
 *   antenna_fwd_m antenna_left_m compass_offset_deg compass_timeout_s
 *   speed_timeout_s speed_scale dr_along_sigma dr_cross_sigma yaw_rate_tau_s
 * The ranges are those of dbw_est_config_check. */
#ifndef DBW_EST_CFG_H
#define DBW_EST_CFG_H

#include "config/dbw_cfg.h"
#include "estimation/dbw_est.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DBW_EST_CFG_D_(T, m, sec, f, lo, hi, def, doc)                                             \
    DBW_CFG_KEY_DOUBLE(T, m.f, sec, #f, lo, hi, def, doc)

#define DBW_EST_CFG_KEYS(T, m, sec)                                                                \
    DBW_EST_CFG_D_(T, m, sec, datum_lat_deg, -89.0, 89.0, NULL, "local plane origin, deg"),        \
        DBW_EST_CFG_D_(T, m, sec, datum_lon_deg, -180.0, 180.0, NULL, "local plane origin, deg"),  \
        DBW_EST_CFG_D_(T, m, sec, datum_h_m, -1000.0, 10000.0, "0", "datum height, m"),            \
        DBW_EST_CFG_D_(T, m, sec, period_s, 1e-4, 1.0, "0.01", "tau4 period, s"),                  \
        DBW_EST_CFG_D_(T, m, sec, gps_period_s, 1e-3, 10.0, "0.2", "interval between fixes, s"),   \
        DBW_EST_CFG_D_(T, m, sec, gps_latency_s, 0.0, 5.0, "0.1", "age of a fix at reception, s"), \
        DBW_EST_CFG_D_(T, m, sec, gps_timeout_s, 0.01, 60.0, "2",                                  \
                       "dead reckoning limit without an accepted fix, s"),                         \
        DBW_EST_CFG_D_(T, m, sec, gps_sigma_m, 1e-3, 100.0, "0.5",                                 \
                       "fix error per axis at HDOP 1, m (1 sigma)"),                               \
        DBW_EST_CFG_D_(T, m, sec, gps_hdop_max, 0.5, 100.0, "5", "fixes above are rejected"),      \
        DBW_CFG_KEY_INT(T, m.gps_quality_min, sec, "gps_quality_min", 0, 9, "1",                   \
                        "fixes below are rejected (GGA quality, 1 = GPS)"),                        \
        DBW_EST_CFG_D_(T, m, sec, gate_sigma, 1.0, 1e3, "5",                                       \
                       "innovation gate, Mahalanobis distance"),                                   \
        DBW_EST_CFG_D_(T, m, sec, antenna_fwd_m, -10.0, 10.0, "0",                                 \
                       "GPS antenna ahead of the guiding point, m"),                               \
        DBW_EST_CFG_D_(T, m, sec, antenna_left_m, -10.0, 10.0, "0",                                \
                       "GPS antenna left of the guiding point, m"),                                \
        DBW_EST_CFG_D_(T, m, sec, compass_offset_deg, -180.0, 180.0, "0",                          \
                       "added to the compass (declination, mounting), deg"),                       \
        DBW_EST_CFG_D_(T, m, sec, compass_timeout_s, 1e-3, 10.0, "0.3", "compass staleness, s"),   \
        DBW_EST_CFG_D_(T, m, sec, speed_timeout_s, 1e-3, 10.0, "0.3", "wheel speed staleness, s"), \
        DBW_EST_CFG_D_(T, m, sec, speed_scale, 0.5, 2.0, "1", "wheel speed multiplier, -"),        \
        DBW_EST_CFG_D_(T, m, sec, dr_along_sigma, 0.0, 10.0, "0.05",                               \
                       "along-track random walk, m per sqrt(m)"),                                  \
        DBW_EST_CFG_D_(T, m, sec, dr_cross_sigma, 0.0, 10.0, "0.1",                                \
                       "cross-track random walk, m per sqrt(m)"),                                  \
        DBW_EST_CFG_D_(T, m, sec, yaw_rate_tau_s, 0.0, 10.0, "0.1",                                \
                       "low-pass of the heading-difference yaw rate, s")

/* A file holding only [estimation] (the keys above for a bare struct
 * dbw_est_config), its check being dbw_est_config_check. Never NULL. */
const struct dbw_cfg_schema *dbw_est_cfg_schema(void);

#ifdef __cplusplus
}
#endif

#endif
