/* dbw_est_geo.c: WGS-84 geodetic <-> local ENU plane. See dbw_est_geo.h. */
#include "estimation/dbw_est_geo.h"

#include <math.h>

#define WGS84_A 6378137.0
#define WGS84_F (1.0 / 298.257223563)
#define WGS84_E2 (WGS84_F * (2.0 - WGS84_F))
#define DEG (M_PI / 180.0)
#define LOCAL_MAX_M 100000.0

static void geodetic_to_ecef(double lat_rad, double lon_rad, double h_m, double out[3])
{
    double s = sin(lat_rad), c = cos(lat_rad);
    double n = WGS84_A / sqrt(1.0 - WGS84_E2 * s * s);
    out[0] = (n + h_m) * c * cos(lon_rad);
    out[1] = (n + h_m) * c * sin(lon_rad);
    out[2] = (n * (1.0 - WGS84_E2) + h_m) * s;
}

dbw_status_t dbw_est_geo_datum(struct dbw_est_geo_datum *d, double lat_deg, double lon_deg,
                               double h_m, struct dbw_error *err)
{
    if (!d)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "geo datum: NULL");
    if (!isfinite(lat_deg) || lat_deg < -89.0 || lat_deg > 89.0)
        return dbw_error_set(err, DBW_E_RANGE, "datum latitude %g deg outside [-89, 89]", lat_deg);
    if (!isfinite(lon_deg) || lon_deg < -180.0 || lon_deg > 180.0)
        return dbw_error_set(err, DBW_E_RANGE, "datum longitude %g deg outside [-180, 180]",
                             lon_deg);
    if (!isfinite(h_m) || h_m < -1000.0 || h_m > 10000.0)
        return dbw_error_set(err, DBW_E_RANGE, "datum height %g m outside [-1000, 10000]", h_m);
    d->lat0_deg = lat_deg;
    d->lon0_deg = lon_deg;
    d->h0_m = h_m;
    d->sin_lat0 = sin(lat_deg * DEG);
    d->cos_lat0 = cos(lat_deg * DEG);
    d->sin_lon0 = sin(lon_deg * DEG);
    d->cos_lon0 = cos(lon_deg * DEG);
    geodetic_to_ecef(lat_deg * DEG, lon_deg * DEG, h_m, d->ecef0_m);
    double w = sqrt(1.0 - WGS84_E2 * d->sin_lat0 * d->sin_lat0);
    d->n_radius_m = WGS84_A / w + h_m;
    d->m_radius_m = WGS84_A * (1.0 - WGS84_E2) / (w * w * w) + h_m;
    return DBW_OK;
}

/* ENU east/north of (lat, lon, h0) in radians; no checks. */
static void enu(const struct dbw_est_geo_datum *d, double lat_rad, double lon_rad, double *e,
                double *n)
{
    double p[3];
    geodetic_to_ecef(lat_rad, lon_rad, d->h0_m, p);
    double dx = p[0] - d->ecef0_m[0], dy = p[1] - d->ecef0_m[1], dz = p[2] - d->ecef0_m[2];
    *e = -d->sin_lon0 * dx + d->cos_lon0 * dy;
    *n = -d->sin_lat0 * d->cos_lon0 * dx - d->sin_lat0 * d->sin_lon0 * dy + d->cos_lat0 * dz;
}

dbw_status_t dbw_est_geo_to_local(const struct dbw_est_geo_datum *d, double lat_deg, double lon_deg,
                                  double *x_m, double *y_m)
{
    if (!d || !x_m || !y_m || !isfinite(lat_deg) || !isfinite(lon_deg) || fabs(lat_deg) > 90.0 ||
        fabs(lon_deg) > 180.0)
        return DBW_E_INVALID_ARG;
    double e, n;
    enu(d, lat_deg * DEG, lon_deg * DEG, &e, &n);
    if (fabs(e) > LOCAL_MAX_M || fabs(n) > LOCAL_MAX_M)
        return DBW_E_RANGE;
    *x_m = e;
    *y_m = n;
    return DBW_OK;
}

dbw_status_t dbw_est_geo_from_local(const struct dbw_est_geo_datum *d, double x_m, double y_m,
                                    double *lat_deg, double *lon_deg)
{
    if (!d || !lat_deg || !lon_deg || !isfinite(x_m) || !isfinite(y_m))
        return DBW_E_INVALID_ARG;
    if (fabs(x_m) > LOCAL_MAX_M || fabs(y_m) > LOCAL_MAX_M)
        return DBW_E_RANGE;
    /* start from the equirectangular guess, then correct with the local
     * radii of curvature until the forward map reproduces (x, y) */
    double lat = d->lat0_deg * DEG + y_m / d->m_radius_m;
    double lon = d->lon0_deg * DEG + x_m / (d->n_radius_m * d->cos_lat0);
    for (int it = 0; it < 20; it++) {
        double e, n;
        enu(d, lat, lon, &e, &n);
        double re = x_m - e, rn = y_m - n;
        lat += rn / d->m_radius_m;
        lon += re / (d->n_radius_m * cos(lat));
        if (fabs(re) < 1e-7 && fabs(rn) < 1e-7)
            break;
    }
    *lat_deg = lat / DEG;
    *lon_deg = lon / DEG;
    if (*lon_deg > 180.0)
        *lon_deg -= 360.0;
    else if (*lon_deg <= -180.0)
        *lon_deg += 360.0;
    return DBW_OK;
}

double dbw_est_wrap_pi(double a)
{
    if (!isfinite(a))
        return a;
    if (a > M_PI || a <= -M_PI) {
        a = fmod(a + M_PI, 2.0 * M_PI);
        if (a <= 0.0)
            a += 2.0 * M_PI;
        a -= M_PI;
    }
    return a;
}

double dbw_est_compass_to_theta(double heading_deg)
{
    return dbw_est_wrap_pi(M_PI / 2.0 - fmod(heading_deg, 360.0) * DEG);
}

double dbw_est_theta_to_compass(double theta_rad)
{
    double h = fmod(90.0 - theta_rad / DEG, 360.0);
    if (h < 0.0)
        h += 360.0;
    if (h >= 360.0)
        h -= 360.0;
    return h;
}
