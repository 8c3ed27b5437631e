# Telemetry.msg: dbw_msgs::msg::dds_::Telemetry_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint8 MODE_IDLE = 0
uint8 MODE_RUNNING = 1
uint8 MODE_STOPPING = 2
uint8 MODE_ESTOP = 3
uint8 MODE_FAULT = 4
uint32 HEALTH_GPS = 1
uint32 HEALTH_COMPASS = 2
uint32 HEALTH_WHEEL_SPEED = 4
uint32 HEALTH_CRASH_SENSOR = 8
uint32 HEALTH_STEER_DRIVE = 16
uint32 HEALTH_THROTTLE = 32
uint32 HEALTH_BRAKE = 64

int64 stamp_ns
builtin_interfaces/Time stamp
uint32 seq
uint8 mode
float64 x_m
float64 y_m
float64 theta_rad
float64 speed_m_s
float64 speed_set_m_s
float64 steer_act_rad
float64 steer_cmd_rad
float64 lateral_err_m
float64 heading_err_rad
uint32 sensor_health
uint32 rej_crc
uint32 rej_counter
uint32 rej_dlc
uint32 rej_unknown_id
uint32 rej_stale
uint32 rej_other
uint32 commands_rejected
uint64 path_id
uint32 path_points
uint64 tuning_id
string<=47 source
# why each PLC last disengaged: its report's DISENGAGE_REASON (can_dbc/minibaja.dbc:
# 0 NONE while engaged, 3 CMD_TIMEOUT, 5 E2E_ERROR, 10 SENDER_CONFLICT, ...)
uint8 steer_disengage_reason
uint8 trac_disengage_reason
string<=31 vehicle  # the vehicle's name ([dds] vehicle; "" on a one-vehicle domain)
uint32 requests_not_for_vehicle  # requests on this vehicle's topics naming another: ignored
