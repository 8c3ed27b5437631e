/* test_est_geo.c: WGS-84 <-> local plane and heading conventions. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "estimation/dbw_est_geo.h"

#define DEG (M_PI / 180.0)

static void near(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol))
        fail_msg("%s: got %.9f want %.9f (tol %g)", what, got, want, tol);
}

static void known_distances(void **state)
{
    (void)state;
    struct dbw_est_geo_datum d;
    double x, y;
    /* 0.001 deg of latitude and longitude at the equator and at 45 deg:
     * meridian arc 110.574 m / 111.132 m (the tables' 111132.954 - 559.822
     * cos 2phi + 1.175 cos 4phi per degree), longitude a cos(phi) / w */
    assert_status(dbw_est_geo_datum(&d, 0.0, 0.0, 0.0, NULL), DBW_OK);
    assert_status(dbw_est_geo_to_local(&d, 0.001, 0.0, &x, &y), DBW_OK);
    near(x, 0.0, 1e-9, "x of a point due north");
    near(y, 110.5743, 1e-3, "0.001 deg lat at the equator");
    assert_status(dbw_est_geo_to_local(&d, 0.0, 0.001, &x, &y), DBW_OK);
    near(x, 111.3195, 1e-3, "0.001 deg lon at the equator");
    near(y, 0.0, 1e-6, "y of a point due east");

    assert_status(dbw_est_geo_datum(&d, 45.0, 7.0, 0.0, NULL), DBW_OK);
    assert_status(dbw_est_geo_to_local(&d, 45.001, 7.0, &x, &y), DBW_OK);
    double table = (111132.954 - 559.822 * cos(90.0 * DEG) + 1.175 * cos(180.0 * DEG)) * 0.001;
    near(y, table, 2e-3, "0.001 deg lat at 45 deg (table)");
    assert_status(dbw_est_geo_to_local(&d, 45.0, 7.001, &x, &y), DBW_OK);
    near(x, 78.8468, 1e-3, "0.001 deg lon at 45 deg");
    /* the parallel is a small circle: in the tangent plane it bends towards
     * the pole, y = x^2 tan(lat) / (2 N) = 0.49 mm at 79 m east */
    near(y, x * x * tan(45.0 * DEG) / (2.0 * 6388838.29), 1e-6, "parallel's bend");
}

/* ECEF of (lat, lon, 0), written out independently of the module. */
static void ecef(double lat, double lon, double p[3])
{
    const double a = 6378137.0, f = 1.0 / 298.257223563, e2 = f * (2.0 - f);
    double s = sin(lat * DEG), n = a / sqrt(1.0 - e2 * s * s);
    p[0] = n * cos(lat * DEG) * cos(lon * DEG);
    p[1] = n * cos(lat * DEG) * sin(lon * DEG);
    p[2] = n * (1.0 - e2) * s;
}

static void plane_distance_matches_ecef_chord(void **state)
{
    (void)state;
    /* around Florianopolis (UFSC, where the Mini-Baja ran) */
    const double lat0 = -27.6, lon0 = -48.52;
    struct dbw_est_geo_datum d;
    assert_status(dbw_est_geo_datum(&d, lat0, lon0, 0.0, NULL), DBW_OK);
    const double offs[][2] = {
        {0.02, 0.0}, {0.0, 0.02}, {-0.015, 0.02}, {0.01, -0.03}, {0.003, 0.001},
    };
    for (size_t i = 0; i < sizeof offs / sizeof offs[0]; i++) {
        double lat = lat0 + offs[i][0], lon = lon0 + offs[i][1];
        double x, y, p0[3], p1[3];
        assert_status(dbw_est_geo_to_local(&d, lat, lon, &x, &y), DBW_OK);
        ecef(lat0, lon0, p0);
        ecef(lat, lon, p1);
        double chord = sqrt((p1[0] - p0[0]) * (p1[0] - p0[0]) + (p1[1] - p0[1]) * (p1[1] - p0[1]) +
                            (p1[2] - p0[2]) * (p1[2] - p0[2]));
        /* the plane drops the up component u ~ r^2 / (2 R): r = sqrt(c^2 - u^2) */
        double r = hypot(x, y);
        double u = r * r / (2.0 * 6371000.0);
        assert_true(chord < 3500.0);
        near(r, sqrt(chord * chord - u * u), 0.01, "plane distance vs ECEF chord");
    }
}

static void round_trip_within_centimetres(void **state)
{
    (void)state;
    struct dbw_est_geo_datum d;
    const double datums[][2] = {{-27.6, -48.52}, {0.0, 0.0}, {60.0, 179.99}, {-45.0, 170.0}};
    for (size_t k = 0; k < sizeof datums / sizeof datums[0]; k++) {
        assert_status(dbw_est_geo_datum(&d, datums[k][0], datums[k][1], 0.0, NULL), DBW_OK);
        for (double xm = -5000.0; xm <= 5000.0; xm += 1250.0)
            for (double ym = -5000.0; ym <= 5000.0; ym += 1250.0) {
                double lat, lon, x, y;
                assert_status(dbw_est_geo_from_local(&d, xm, ym, &lat, &lon), DBW_OK);
                assert_status(dbw_est_geo_to_local(&d, lat, lon, &x, &y), DBW_OK);
                near(x, xm, 1e-5, "round trip x");
                near(y, ym, 1e-5, "round trip y");
                assert_true(lon > -180.0 && lon <= 180.0);
            }
    }
    /* and from degrees: a point 0.01 deg away comes back to 1e-9 deg */
    assert_status(dbw_est_geo_datum(&d, -27.6, -48.52, 12.0, NULL), DBW_OK);
    double x, y, lat, lon;
    assert_status(dbw_est_geo_to_local(&d, -27.61, -48.51, &x, &y), DBW_OK);
    assert_status(dbw_est_geo_from_local(&d, x, y, &lat, &lon), DBW_OK);
    near(lat, -27.61, 1e-9, "lat back");
    near(lon, -48.51, 1e-9, "lon back");
}

static void bad_input_rejected(void **state)
{
    (void)state;
    struct dbw_est_geo_datum d;
    struct dbw_error e;
    assert_status_err(dbw_est_geo_datum(&d, 95.0, 0.0, 0.0, &e), DBW_E_RANGE, &e);
    assert_status_err(dbw_est_geo_datum(&d, NAN, 0.0, 0.0, &e), DBW_E_RANGE, &e);
    assert_status_err(dbw_est_geo_datum(&d, 10.0, 0.0, 0.0, &e), DBW_OK, &e);
    double x, y;
    assert_status(dbw_est_geo_to_local(&d, NAN, 0.0, &x, &y), DBW_E_INVALID_ARG);
    assert_status(dbw_est_geo_to_local(&d, 11.0, 0.0, &x, &y), DBW_E_RANGE); /* 110 km */
    assert_status(dbw_est_geo_from_local(&d, 2e5, 0.0, &x, &y), DBW_E_RANGE);
}

static void heading_conversion_and_wrap(void **state)
{
    (void)state;
    near(dbw_est_compass_to_theta(0.0), M_PI / 2, 1e-12, "north");
    near(dbw_est_compass_to_theta(90.0), 0.0, 1e-12, "east");
    near(dbw_est_compass_to_theta(180.0), -M_PI / 2, 1e-12, "south");
    near(dbw_est_compass_to_theta(270.0), M_PI, 1e-12, "west is +pi, not -pi");
    near(dbw_est_compass_to_theta(45.0), M_PI / 4, 1e-12, "north-east");
    near(dbw_est_compass_to_theta(-90.0), M_PI, 1e-12, "-90 = west");
    near(dbw_est_compass_to_theta(450.0), 0.0, 1e-12, "450 = east");
    near(dbw_est_theta_to_compass(0.0), 90.0, 1e-12, "east back");
    near(dbw_est_theta_to_compass(M_PI), 270.0, 1e-12, "west back");
    near(dbw_est_theta_to_compass(-M_PI / 2), 180.0, 1e-12, "south back");
    near(dbw_est_theta_to_compass(M_PI / 2), 0.0, 1e-12, "north back");
    for (double h = 0.0; h < 360.0; h += 7.5)
        near(dbw_est_theta_to_compass(dbw_est_compass_to_theta(h)), h, 1e-9, "compass round trip");

    near(dbw_est_wrap_pi(M_PI), M_PI, 0, "pi stays");
    near(dbw_est_wrap_pi(-M_PI), M_PI, 0, "-pi -> pi");
    near(dbw_est_wrap_pi(3 * M_PI), M_PI, 1e-12, "3 pi -> pi");
    near(dbw_est_wrap_pi(-3 * M_PI), M_PI, 1e-12, "-3 pi -> pi");
    near(dbw_est_wrap_pi(2 * M_PI + 0.25), 0.25, 1e-12, "2 pi + 0.25");
    near(dbw_est_wrap_pi(-2 * M_PI - 0.25), -0.25, 1e-12, "-2 pi - 0.25");
    near(dbw_est_wrap_pi(1.0), 1.0, 0, "inside unchanged");
    for (double a = -20.0; a < 20.0; a += 0.37) {
        double w = dbw_est_wrap_pi(a);
        assert_true(w > -M_PI && w <= M_PI);
        near(remainder(w - a, 2 * M_PI), 0.0, 1e-9, "same angle");
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(known_distances),
        cmocka_unit_test(plane_distance_matches_ecef_chord),
        cmocka_unit_test(round_trip_within_centimetres),
        cmocka_unit_test(bad_input_rejected),
        cmocka_unit_test(heading_conversion_and_wrap),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
