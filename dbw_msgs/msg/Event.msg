# Event.msg: dbw_msgs::msg::dds_::Event_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint8 EV_MODE = 1
uint8 EV_FAULT = 2
uint8 EV_REJECTED = 3
uint8 EV_CONSOLE_LOST = 4
uint8 EV_SECURITY = 5
uint8 EV_INFO = 6
uint8 SEV_INFO = 0
uint8 SEV_WARNING = 1
uint8 SEV_ERROR = 2

int64 stamp_ns
int64 wall_ns
uint32 seq
uint8 severity
uint8 kind
int32 reason_code
string<=255 reason
