# Waypoint.msg: dbw_msgs::msg::dds_::Waypoint_ of src/operator/dbw_msgs.idl (see there for units and meaning).
float64 x_m
float64 y_m
float64 speed_m_s
bool has_speed
