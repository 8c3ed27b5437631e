# Path.msg: dbw_msgs::msg::dds_::Path_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint32 PATH_MAX_POINTS = 4096

uint64 command_id
string<=31 issuer
string<=31 vehicle  # the vehicle it is for (its [dds] vehicle; "" on a one-vehicle domain)
Waypoint[<=4096] points
