# Tuning.msg: dbw_msgs::msg::dds_::Tuning_ of src/operator/dbw_msgs.idl (see there for units and meaning).
uint64 command_id
string<=31 issuer
string<=31 vehicle  # the vehicle it is for (its [dds] vehicle; "" on a one-vehicle domain)
uint32 set_mask
int32 n2_yl
int32 n2_theta
int32 nu
float64 q_y
float64 q_theta
float64 r
float64 lookahead_base_m
float64 lookahead_gain
float64 lookahead_min_m
float64 lookahead_max_m
float64 steer_max_rad
float64 steer_rate_max_rad_s
float64 speed_max_m_s
