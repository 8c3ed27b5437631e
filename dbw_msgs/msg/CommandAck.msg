# CommandAck.msg: dbw_msgs::msg::dds_::CommandAck_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint8 ACK_COMMAND = 1
uint8 ACK_PATH = 2
uint8 ACK_TUNING = 3

uint64 command_id
string<=31 issuer
uint8 topic
bool accepted
int32 reason_code
string<=255 reason
