# Command.msg: dbw_msgs::msg::dds_::Command_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint8 CMD_START = 1
uint8 CMD_STOP = 2
uint8 CMD_ESTOP = 3
uint8 CMD_SET_SPEED = 4

uint64 command_id
string<=31 issuer
string<=31 vehicle  # the vehicle it is for (its [dds] vehicle; "" on a one-vehicle domain)
uint8 kind
float64 value
