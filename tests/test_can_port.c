/* test_can_port.c: SocketCAN port behaviour that needs no CAN interface:
 * argument checks, the missing-interface error, and error-frame accounting.
 * Traffic over real vcan is tested in tests/hil/test_can_vcan.sh. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"
#include <linux/can/error.h>

#include "can/dbw_can_port.h"

static void open_missing_interface_names_it(void **state)
{
    (void)state;
    struct dbw_can_port p;
    struct dbw_error e;
    uint32_t ids[] = {0x100};
    assert_status_err(dbw_can_port_open(&p, "nocan7", ids, 1, &e), DBW_E_NO_DEVICE, &e);
    assert_non_null(strstr(e.msg, "'nocan7' does not exist"));
    assert_int_equal(p.fd, -1);
}

static void open_rejects_extended_ids_and_bad_names(void **state)
{
    (void)state;
    struct dbw_can_port p;
    struct dbw_error e;
    uint32_t ids[] = {0x800};
    assert_status_err(dbw_can_port_open(&p, "lo", ids, 1, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "0x800"));
    assert_status_err(dbw_can_port_open(&p, "", ids, 0, &e), DBW_E_INVALID_ARG, &e);
    assert_int_equal(dbw_can_port_open(&p, "a-name-far-too-long-for-ifnamsiz", ids, 0, &e),
                     DBW_E_INVALID_ARG);
    uint32_t many[DBW_CAN_PORT_MAX_IDS + 1] = {0};
    assert_int_equal(dbw_can_port_open(&p, "lo", many, DBW_CAN_PORT_MAX_IDS + 1, &e),
                     DBW_E_INVALID_ARG);
}

static struct can_frame err_frame(canid_t cls, uint8_t ctrl)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = CAN_ERR_FLAG | cls;
    f.can_dlc = CAN_ERR_DLC;
    f.data[1] = ctrl;
    return f;
}

static void error_frames_walk_the_bus_states(void **state)
{
    (void)state;
    enum dbw_can_bus_state s = DBW_CAN_BUS_ACTIVE;
    struct dbw_can_port_stats st;
    memset(&st, 0, sizeof st);
    struct can_frame f = err_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING);
    dbw_can_port_apply_error(&s, &st, &f);
    assert_int_equal(s, DBW_CAN_BUS_WARNING);
    f = err_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE);
    dbw_can_port_apply_error(&s, &st, &f);
    dbw_can_port_apply_error(&s, &st, &f);
    assert_int_equal(s, DBW_CAN_BUS_PASSIVE);
    assert_int_equal(st.error_passive, 1);
    f = err_frame(CAN_ERR_BUSOFF, 0);
    dbw_can_port_apply_error(&s, &st, &f);
    assert_int_equal(s, DBW_CAN_BUS_OFF);
    assert_string_equal(dbw_can_bus_state_name(s), "bus-off");
    /* a passive report while bus-off does not hide the bus-off */
    f = err_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE);
    dbw_can_port_apply_error(&s, &st, &f);
    assert_int_equal(s, DBW_CAN_BUS_OFF);
    f = err_frame(CAN_ERR_RESTARTED, 0);
    dbw_can_port_apply_error(&s, &st, &f);
    assert_int_equal(s, DBW_CAN_BUS_ACTIVE);
    assert_int_equal(st.bus_off, 1);
    assert_int_equal(st.restarts, 1);
    assert_int_equal(st.error_warning, 1);
    assert_int_equal(st.rx_error_frames, 6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(open_missing_interface_names_it),
        cmocka_unit_test(open_rejects_extended_ids_and_bad_names),
        cmocka_unit_test(error_frames_walk_the_bus_states),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
