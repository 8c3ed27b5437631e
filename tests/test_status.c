/* test_status.c: the status enum names and the reason formatter. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "common/dbw_status.h"

static void every_status_has_a_distinct_name(void **state)
{
    (void)state;
    for (int i = 0; i < DBW_STATUS_COUNT; i++) {
        const char *a = dbw_status_name((dbw_status_t)i);
        assert_string_not_equal(a, "unknown-status");
        for (int j = 0; j < i; j++)
            assert_string_not_equal(a, dbw_status_name((dbw_status_t)j));
    }
    assert_string_equal(dbw_status_name(DBW_STATUS_COUNT), "unknown-status");
}

static void error_set_formats_reason_and_returns_status(void **state)
{
    (void)state;
    struct dbw_error e;
    assert_status(dbw_error_set(&e, DBW_E_CRC, "frame 0x%03x", 0x101), DBW_E_CRC);
    assert_status(e.status, DBW_E_CRC);
    assert_string_equal(e.msg, "frame 0x101");
    assert_status(dbw_error_set(NULL, DBW_E_RANGE, "x"), DBW_E_RANGE);
}

static void error_set_truncates_long_reasons(void **state)
{
    (void)state;
    struct dbw_error e;
    char big[600];
    memset(big, 'a', sizeof big - 1);
    big[sizeof big - 1] = 0;
    dbw_error_set(&e, DBW_E_PARSE, "%s", big);
    assert_int_equal(strlen(e.msg), sizeof e.msg - 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_status_has_a_distinct_name),
        cmocka_unit_test(error_set_formats_reason_and_returns_status),
        cmocka_unit_test(error_set_truncates_long_reasons),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
