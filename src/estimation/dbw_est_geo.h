/* dbw_est_geo.h: WGS-84 geodetic <-> local tangent plane, and headings.
 *
 * The local frame of the whole project: x east, y north (metres) on the plane
 * tangent to the WGS-84 ellipsoid at a datum (lat0, lon0, h0); theta in rad,
 * counter-clockwise from the x (east) axis, wrapped to (-pi, pi].
 *
 * to_local is the exact ECEF -> ENU rotation of the point (lat, lon, h0) (the
 * up component is dropped: it is the earth's curvature, 8 cm at 1 km);
 * from_local inverts it by a fixed-point iteration to 1e-6 m. Pure functions,
 * no allocation, usable on hot paths. */
#ifndef DBW_EST_GEO_H
#define DBW_EST_GEO_H

#include "common/dbw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The datum with the values derived from it (fill with dbw_est_geo_datum). */
struct dbw_est_geo_datum {
    double lat0_deg, lon0_deg, h0_m;
    double sin_lat0, cos_lat0, sin_lon0, cos_lon0;
    double ecef0_m[3];
    double m_radius_m; /* meridian radius of curvature at the datum (+ h0) */
    double n_radius_m; /* prime-vertical radius of curvature at the datum (+ h0) */
};

/* Set d for the datum (lat_deg in [-89, 89], lon_deg in [-180, 180], h_m in
 * [-1000, 10000], all finite). DBW_E_RANGE with a reason otherwise. */
dbw_status_t dbw_est_geo_datum(struct dbw_est_geo_datum *d, double lat_deg, double lon_deg,
                               double h_m, struct dbw_error *err);

/* (lat, lon) in degrees -> (x east, y north) in metres around d. Returns
 * DBW_E_INVALID_ARG for non-finite or out-of-range input, DBW_E_RANGE for a
 * point more than 100 km from the datum (outside the plane's intended use). */
dbw_status_t dbw_est_geo_to_local(const struct dbw_est_geo_datum *d, double lat_deg, double lon_deg,
                                  double *x_m, double *y_m);

/* Inverse of dbw_est_geo_to_local for |x|, |y| <= 100 km. */
dbw_status_t dbw_est_geo_from_local(const struct dbw_est_geo_datum *d, double x_m, double y_m,
                                    double *lat_deg, double *lon_deg);

/* Wrap an angle to (-pi, pi]. Finite input; NaN passes through. */
double dbw_est_wrap_pi(double a_rad);

/* Compass heading (degrees clockwise from north) -> theta (rad counter-
 * clockwise from east), wrapped to (-pi, pi]: theta = pi/2 - heading. */
double dbw_est_compass_to_theta(double heading_deg);

/* theta (rad counter-clockwise from east) -> compass heading in [0, 360). */
double dbw_est_theta_to_compass(double theta_rad);

#ifdef __cplusplus
}
#endif

#endif
