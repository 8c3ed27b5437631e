# RunSample.msg: dbw_msgs::msg::dds_::RunSample_ of src/operator/dbw_msgs.idl (see there for units and meaning).
int64 t_ns
float64 x_m
float64 y_m
float64 theta_rad
float64 speed_m_s
float64 steer_cmd_rad
float64 steer_act_rad
float64 lateral_err_m
